//! One FMU instance of any kind: the FMI 2.0 state machines, co-simulation (§4.2.4) and,
//! for the kinds that provide it, model exchange (§3.2.3), around a kind's running model. Safe Rust only; the C boundary is in `exports`. Which calls each
//! phase allows is one mask per function (as in the Reference FMUs). Every refused call
//! returns `fmi2Error` with a logged reason and leaves the instance as it was; only a
//! failing step changes the phase.

use std::sync::Arc;

mod directional;

use super::adapter::{is_run_failure, start, FmuParams, Running};
use super::ffi::Status;
use super::interface::Interface;
use super::logging::{Category, Log};
use super::signals::Signals;
use super::variables::{Causality, VarType, Variable};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Instantiated = 0,
    InitializationMode = 1,
    StepComplete = 2,
    /// A step returned `fmi2Discard`: the run cannot go on (terminated status is true).
    StepFailed = 3,
    Terminated = 4,
    Error = 5,
    Fatal = 6,
    /// Model Exchange: after initialization and `fmi2EnterEventMode` (the closed loop's
    /// controller samples there at its time events; the plant has none).
    EventMode = 7,
    /// Model Exchange: the master integrates the states.
    ContinuousTimeMode = 8,
}

impl Phase {
    const ALL: [Phase; 9] = [
        Phase::Instantiated,
        Phase::InitializationMode,
        Phase::StepComplete,
        Phase::StepFailed,
        Phase::Terminated,
        Phase::Error,
        Phase::Fatal,
        Phase::EventMode,
        Phase::ContinuousTimeMode,
    ];

    pub fn from_code(code: u64) -> Option<Phase> {
        Phase::ALL.into_iter().find(|p| *p as u64 == code)
    }

    pub fn name(self) -> &'static str {
        match self {
            Phase::Instantiated => "instantiated",
            Phase::InitializationMode => "initialization mode",
            Phase::StepComplete => "step complete",
            Phase::StepFailed => "step failed",
            Phase::Terminated => "terminated",
            Phase::Error => "error",
            Phase::Fatal => "fatal",
            Phase::EventMode => "event mode",
            Phase::ContinuousTimeMode => "continuous-time mode",
        }
    }

    /// The phases only one interface reaches: a saved state of the other cannot be restored.
    fn interface(self) -> Option<FmuType> {
        match self {
            Phase::StepComplete | Phase::StepFailed => Some(FmuType::CoSimulation),
            Phase::EventMode | Phase::ContinuousTimeMode => Some(FmuType::ModelExchange),
            _ => None,
        }
    }
}

/// The interface an instance was instantiated for (`fmi2Type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmuType {
    ModelExchange,
    CoSimulation,
}

impl FmuType {
    pub fn name(self) -> &'static str {
        match self {
            FmuType::ModelExchange => "Model Exchange",
            FmuType::CoSimulation => "Co-Simulation",
        }
    }
}

/// A set of phases: the states in which one function may be called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Phases(u16);

impl Phases {
    pub const fn of(phases: &[Phase]) -> Phases {
        let mut bits = 0u16;
        let mut i = 0;
        while i < phases.len() {
            bits |= 1 << phases[i] as u16;
            i += 1;
        }
        Phases(bits)
    }

    pub fn contains(self, phase: Phase) -> bool {
        self.0 & (1 << phase as u16) != 0
    }

    fn names(self) -> Vec<&'static str> {
        Phase::ALL.into_iter().filter(|p| self.contains(*p)).map(Phase::name).collect()
    }
}

/// The phases each function is allowed in (FMI 2.0 §4.2.4 and §3.2.3, FMI-NOTES.md). One
/// mask serves both interfaces: an instance only ever reaches its own interface's phases
/// (and the interface's own functions are refused on the other's instances before the mask).
pub mod allowed {
    use super::Phase::*;
    use super::Phases;

    pub const SETUP_EXPERIMENT: Phases = Phases::of(&[Instantiated]);
    pub const ENTER_INITIALIZATION: Phases = Phases::of(&[Instantiated]);
    pub const EXIT_INITIALIZATION: Phases = Phases::of(&[InitializationMode]);
    pub const DO_STEP: Phases = Phases::of(&[StepComplete]);
    pub const TERMINATE: Phases = Phases::of(&[StepComplete, StepFailed, EventMode, ContinuousTimeMode]);
    pub const RESET: Phases = Phases::of(&[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error, EventMode, ContinuousTimeMode]);
    /// Outputs from initialization on; failed and error states for debugging.
    pub const GET: Phases = Phases::of(&[InitializationMode, StepComplete, StepFailed, Terminated, Error, EventMode, ContinuousTimeMode]);
    /// Which variables may be set in which of these is `Instance::check_settable`'s business.
    pub const SET: Phases = Phases::of(&[Instantiated, InitializationMode, StepComplete, EventMode, ContinuousTimeMode]);
    pub const STATUS: Phases = Phases::of(&[StepComplete, StepFailed, Terminated, Error]);
    pub const GET_FMU_STATE: Phases = Phases::of(&[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error, EventMode, ContinuousTimeMode]);
    pub const SET_FMU_STATE: Phases = Phases::of(&[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error, EventMode, ContinuousTimeMode]);
    // Model Exchange (the Reference FMUs' masks).
    pub const ENTER_EVENT_MODE: Phases = Phases::of(&[EventMode, ContinuousTimeMode]);
    pub const NEW_DISCRETE_STATES: Phases = Phases::of(&[EventMode]);
    pub const ENTER_CONTINUOUS_TIME_MODE: Phases = Phases::of(&[EventMode]);
    pub const COMPLETED_INTEGRATOR_STEP: Phases = Phases::of(&[ContinuousTimeMode]);
    pub const SET_TIME: Phases = Phases::of(&[EventMode, ContinuousTimeMode]);
    pub const SET_CONTINUOUS_STATES: Phases = Phases::of(&[ContinuousTimeMode]);
    pub const GET_EVENT_INDICATORS: Phases = Phases::of(&[InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error]);
    pub const GET_CONTINUOUS_STATES: Phases = GET_EVENT_INDICATORS;
    pub const GET_DERIVATIVES: Phases = GET_EVENT_INDICATORS;
    pub const GET_NOMINALS: Phases = Phases::of(&[Instantiated, EventMode, ContinuousTimeMode, Terminated, Error]);
}

/// What `fmi2NewDiscreteStates` reports (`fmi2EventInfo`): the next time event, if any.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EventInfo {
    pub new_discrete_states_needed: bool,
    pub terminate_simulation: bool,
    pub nominals_changed: bool,
    pub values_changed: bool,
    pub next_event_time: Option<f64>,
}

/// Everything an FMU state saves: the interface it belongs to, the phase, every parameter
/// and signal, the experiment and the whole running model.
#[derive(Clone)]
pub struct ModelState {
    pub interface: Arc<Interface>,
    pub phase: Phase,
    pub params: FmuParams,
    pub signals: Signals,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
    /// Built at `fmi2ExitInitializationMode` (or earlier, to answer reads in initialization mode).
    pub running: Option<Box<dyn Running>>,
    /// The run asked the master to stop (`fmi2GetBooleanStatus(fmi2Terminated)`).
    pub terminated: bool,
}

impl ModelState {
    /// Just instantiated: the interface's start values.
    pub fn new(interface: Arc<Interface>) -> Self {
        ModelState {
            phase: Phase::Instantiated,
            params: interface.params.clone(),
            signals: interface.signals,
            start_time: 0.0,
            stop_time: None,
            tolerance: None,
            running: None,
            terminated: false,
            interface,
        }
    }
}

pub struct Instance {
    pub log: Log,
    pub state: ModelState,
    pub fmu_type: FmuType,
}

/// Why a call was refused: logged, then returned as `fmi2Error`.
type Refusal = String;

/// Relative tolerance on time points given by the master (they compute `t0 + n h`).
const TIME_TOLERANCE: f64 = 1e-9;

fn time_slack(t: f64) -> f64 {
    TIME_TOLERANCE * t.abs().max(1.0)
}

impl Instance {
    /// An instance of `interface` for `fmu_type`, which the interface must provide
    /// (checked by `fmi2Instantiate`).
    pub fn new(log: Log, interface: Arc<Interface>, fmu_type: FmuType) -> Self {
        Instance { log, state: ModelState::new(interface), fmu_type }
    }

    pub fn interface(&self) -> &Arc<Interface> {
        &self.state.interface
    }

    /// Logs and returns `fmi2Error`.
    pub fn refuse(&self, function: &str, reason: &str) -> Status {
        self.log.log(Status::Error, Category::Error, &format!("{function}: {reason}"));
        Status::Error
    }

    /// Logs a call in the verbose category, formatting only when it is enabled.
    pub fn trace(&self, text: impl FnOnce() -> String) {
        if self.log.is_enabled(Category::Calls) {
            self.log.log(Status::Ok, Category::Calls, &text());
        }
    }

    fn finish(&self, function: &str, result: Result<Status, Refusal>) -> Status {
        match result {
            Ok(status) => status,
            Err(reason) => self.refuse(function, &reason),
        }
    }

    fn require(&self, allowed: Phases) -> Result<(), Refusal> {
        if allowed.contains(self.state.phase) {
            Ok(())
        } else {
            Err(format!("not allowed in state {} (allowed in: {})", self.state.phase.name(), allowed.names().join(", ")))
        }
    }

    pub fn phase(&self) -> Phase {
        self.state.phase
    }

    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        let result = (|| {
            self.require(allowed::SETUP_EXPERIMENT)?;
            if let Some(tol) = tolerance {
                if !(tol.is_finite() && tol > 0.0) {
                    return Err(format!("tolerance must be positive and finite, got {tol}"));
                }
            }
            if !start.is_finite() {
                return Err(format!("start time must be finite, got {start}"));
            }
            if let Some(stop) = stop {
                if !(stop.is_finite() && stop >= start) {
                    return Err(format!("stop time must be finite and not before the start time {start}, got {stop}"));
                }
            }
            self.state.tolerance = tolerance;
            self.state.start_time = start;
            self.state.stop_time = stop;
            self.state.running = None;
            Ok(Status::Ok)
        })();
        self.finish("fmi2SetupExperiment", result)
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        let result = self.require(allowed::ENTER_INITIALIZATION).map(|_| {
            self.state.phase = Phase::InitializationMode;
            Status::Ok
        });
        self.finish("fmi2EnterInitializationMode", result)
    }

    fn build(&self) -> Result<Box<dyn Running>, crate::Error> {
        self.build_from(&self.state.signals)
    }

    /// The model built from the parameters and `signals`, as initialisation builds it.
    fn build_from(&self, signals: &super::signals::Signals) -> Result<Box<dyn Running>, crate::Error> {
        let mut running = start(self.state.interface.kind, &self.state.params, signals, self.state.start_time, self.state.stop_time)?;
        if self.fmu_type == FmuType::ModelExchange {
            running.use_model_exchange();
        }
        Ok(running)
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        let result = (|| {
            self.require(allowed::EXIT_INITIALIZATION)?;
            // Always built afresh, so the run does not depend on what was read during initialization.
            let running = self.build().map_err(|e| format!("cannot start the simulation: {e}"))?;
            if let Some(note) = running.initialisation_note() {
                self.log.log(Status::Warning, Category::Warning, &format!("fmi2ExitInitializationMode: the measured state at t = {} cannot be judged ({note}): the outputs are zero until the first fmi2DoStep samples the inputs set by then", self.state.start_time));
            }
            self.state.running = Some(running);
            self.state.phase = match self.fmu_type {
                FmuType::CoSimulation => Phase::StepComplete,
                FmuType::ModelExchange => Phase::EventMode,
            };
            Ok(Status::Ok)
        })();
        self.finish("fmi2ExitInitializationMode", result)
    }

    pub fn terminate(&mut self) -> Status {
        let result = self.require(allowed::TERMINATE).map(|_| {
            self.state.phase = Phase::Terminated;
            Status::Ok
        });
        self.finish("fmi2Terminate", result)
    }

    pub fn reset(&mut self) -> Status {
        let result = self.require(allowed::RESET).map(|_| {
            self.state = ModelState::new(self.state.interface.clone());
            Status::Ok
        });
        self.finish("fmi2Reset", result)
    }

    /// Publishes the running model's outputs into the signals, building a preview first in
    /// initialization mode so that initial unknowns can be read.
    fn publish_outputs(&mut self) -> Result<(), Refusal> {
        if self.state.running.is_none() {
            if self.state.phase != Phase::InitializationMode {
                return Err("no simulation exists in this state".into());
            }
            let preview = self.build().map_err(|e| format!("cannot evaluate the initial state: {e}"))?;
            self.state.running = Some(preview);
        }
        let running = self.state.running.as_mut().expect("built above");
        running.publish(&mut self.state.signals).map_err(|e| format!("cannot evaluate the current state after an input change: {e}"))
    }

    fn lookup(&self, vr: u32, accept: fn(&VarType) -> bool, kind: &str) -> Result<&Variable, Refusal> {
        let v = self.state.interface.by_reference(vr).ok_or_else(|| format!("value reference {vr} does not exist"))?;
        if !accept(&v.ty) {
            return Err(format!("value reference {vr} (`{}`) is not of type {kind}", v.name));
        }
        Ok(v)
    }

    /// Reads the variables `vrs` of a type `accept`s into `out` (same length). Allocates
    /// nothing unless it refuses, since masters call it at every communication point.
    pub fn get_values(&mut self, function: &str, vrs: &[u32], accept: fn(&VarType) -> bool, kind: &str, mut out: impl FnMut(usize, f64)) -> Status {
        let result = (|| {
            self.require(allowed::GET)?;
            let mut any_output = false;
            for vr in vrs {
                any_output |= matches!(self.lookup(*vr, accept, kind)?.causality, Causality::Output | Causality::Local);
            }
            if any_output {
                self.publish_outputs()?;
            }
            let interface = &self.state.interface;
            for (i, vr) in vrs.iter().enumerate() {
                let v = interface.by_reference(*vr).expect("looked up above");
                let value = v.get(&self.state.params, &self.state.signals);
                if !value.is_finite() {
                    return Err(format!("`{}` evaluates to {value}; refusing to report a non-finite output", v.name));
                }
                out(i, value);
            }
            Ok(Status::Ok)
        })();
        self.finish(function, result)
    }

    fn check_settable(&self, v: &Variable) -> Result<(), Refusal> {
        match (self.state.phase, v.causality) {
            (_, Causality::Output) => Err(format!("`{}` is an output and cannot be set", v.name)),
            (Phase::Instantiated | Phase::InitializationMode, _) => Ok(()),
            (_, Causality::Local) => Err(format!("`{}` is a state derivative and cannot be set", v.name)),
            (Phase::StepComplete | Phase::EventMode | Phase::ContinuousTimeMode, Causality::Input) => Ok(()),
            (Phase::StepComplete | Phase::EventMode | Phase::ContinuousTimeMode, Causality::Parameter) => Err(format!("`{}` is a fixed parameter: it can only be set before fmi2ExitInitializationMode", v.name)),
            (phase, _) => Err(format!("`{}` cannot be set in state {}", v.name, phase.name())),
        }
    }

    /// Sets the variables `vrs` to `values`, all or none: every value is checked first.
    /// Setting inputs allocates nothing (masters do it at every communication point).
    pub fn set_values(&mut self, function: &str, vrs: &[u32], values: &[f64], accept: fn(&VarType) -> bool, kind: &str) -> Status {
        let result = (|| {
            self.require(allowed::SET)?;
            let mut any_parameter = false;
            for (vr, value) in vrs.iter().zip(values) {
                let v = self.lookup(*vr, accept, kind)?;
                self.check_settable(v)?;
                v.check_value(*value)?;
                any_parameter |= v.causality == Causality::Parameter;
            }
            let mut params = any_parameter.then(|| self.state.params.clone());
            let mut signals = self.state.signals;
            let interface = self.state.interface.clone();
            for (vr, value) in vrs.iter().zip(values) {
                let v = interface.by_reference(*vr).expect("looked up above");
                match params.as_mut() {
                    Some(params) => v.set(params, &mut signals, *value),
                    None => v.set(&mut self.state.params, &mut signals, *value),
                }
            }
            if matches!(self.state.phase, Phase::StepComplete | Phase::EventMode | Phase::ContinuousTimeMode) {
                if self.state.running.as_ref().is_some_and(|running| running.start_follows(&signals)) {
                    // Not moved yet, and an input its start was placed on changed: built
                    // again from the inputs as they stand (on an error the model stays).
                    self.state.running = Some(self.build_from(&signals).map_err(|e| e.to_string())?);
                } else if let Some(running) = self.state.running.as_mut() {
                    running.consume(&signals).map_err(|e| e.to_string())?;
                }
            } else {
                // Before initialization ends a preview no longer holds: rebuilt when read.
                self.state.running = None;
            }
            if let Some(params) = params {
                self.state.params = params;
            }
            self.state.signals = signals;
            Ok(Status::Ok)
        })();
        self.finish(function, result)
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        let checked = (|| {
            self.require_type(FmuType::CoSimulation)?;
            self.require(allowed::DO_STEP)?;
            if !(t.is_finite() && h.is_finite() && h > 0.0) {
                return Err(format!("needs a finite time and a positive finite step, got t = {t}, h = {h}"));
            }
            let running = self.state.running.as_ref().ok_or("no simulation (internal error)")?;
            if (t - running.time()).abs() > time_slack(t) {
                return Err(format!("the communication point {t} is not the FMU's time {}", running.time()));
            }
            if let Some(stop) = self.state.stop_time {
                if t + h > stop + time_slack(stop) {
                    return Err(format!("the step to {} goes past the stop time {stop}", t + h));
                }
            }
            Ok(())
        })();
        if let Err(reason) = checked {
            return self.refuse("fmi2DoStep", &reason);
        }
        let running = self.state.running.as_mut().expect("checked above");
        match running.communication_step(t, h) {
            Ok(()) => Status::Ok,
            Err(e) if is_run_failure(&e) => {
                self.state.phase = Phase::StepFailed;
                self.state.terminated = true;
                self.log.log(Status::Discard, Category::Discard, &format!("fmi2DoStep: the run cannot go on from t = {}: {e}", running.time()));
                Status::Discard
            }
            Err(e) => {
                self.state.phase = Phase::Error;
                self.refuse("fmi2DoStep", &e.to_string())
            }
        }
    }

    /// `fmi2GetFMUstate`: a copy of everything.
    pub fn saved(&self) -> Result<ModelState, Status> {
        self.require(allowed::GET_FMU_STATE).map(|_| self.state.clone()).map_err(|r| self.refuse("fmi2GetFMUstate", &r))
    }

    /// `fmi2SetFMUstate`: only a state of this same FMU (kind, arm and start values).
    pub fn restore(&mut self, saved: &ModelState) -> Status {
        let result = (|| {
            self.require(allowed::SET_FMU_STATE)?;
            if let Some(other) = saved.phase.interface().filter(|t| *t != self.fmu_type) {
                return Err(format!("the FMU state was saved by a {} instance (state {}); this instance is {}", other.name(), saved.phase.name(), self.fmu_type.name()));
            }
            if saved.interface.guid() != self.state.interface.guid() {
                return Err(format!(
                    "the FMU state belongs to another FMU ({}, GUID {}); this instance is {}, GUID {}",
                    saved.interface.kind.model_identifier(),
                    saved.interface.guid(),
                    self.state.interface.kind.model_identifier(),
                    self.state.interface.guid()
                ));
            }
            self.state = saved.clone();
            Ok(Status::Ok)
        })();
        self.finish("fmi2SetFMUstate", result)
    }

    pub fn terminated_status(&self) -> Result<bool, Status> {
        self.require(allowed::STATUS).map(|_| self.state.terminated).map_err(|r| self.refuse("fmi2GetBooleanStatus", &r))
    }

    pub fn last_successful_time(&self) -> Result<f64, Status> {
        self.require(allowed::STATUS)
            .and_then(|_| self.state.running.as_ref().map(|s| s.time()).ok_or_else(|| "no simulation".to_string()))
            .map_err(|r| self.refuse("fmi2GetRealStatus", &r))
    }

    // ------------------------------------------------------------ Model Exchange

    /// Refuses a function of the other interface.
    pub fn require_type(&self, fmu_type: FmuType) -> Result<(), Refusal> {
        if self.fmu_type == fmu_type {
            Ok(())
        } else {
            Err(format!("a {} function; this instance was instantiated for {}", fmu_type.name(), self.fmu_type.name()))
        }
    }

    fn require_me(&self, allowed: Phases) -> Result<(), Refusal> {
        self.require_type(FmuType::ModelExchange)?;
        self.require(allowed)
    }

    /// The number of continuous states: the table's state derivatives.
    pub fn state_count(&self) -> usize {
        self.state.interface.state_count()
    }

    fn check_count(&self, n: usize, what: &str) -> Result<(), Refusal> {
        let expected = self.state_count();
        if n == expected {
            Ok(())
        } else {
            Err(format!("{what} has {n} entries; this FMU has {expected} continuous states"))
        }
    }

    /// The running model as an ODE, a preview built in initialization mode (as for outputs).
    fn continuous(&mut self) -> Result<&mut dyn super::adapter::Continuous, Refusal> {
        if self.state.running.is_none() {
            if self.state.phase != Phase::InitializationMode {
                return Err("no simulation exists in this state".into());
            }
            let preview = self.build().map_err(|e| format!("cannot evaluate the initial state: {e}"))?;
            self.state.running = Some(preview);
        }
        self.state.running.as_mut().expect("built above").continuous().ok_or_else(|| "this kind has no continuous states (internal error)".to_string())
    }

    fn me_call(&mut self, function: &str, allowed: Phases, body: impl FnOnce(&mut Self) -> Result<Status, Refusal>) -> Status {
        let result = self.require_me(allowed).and_then(|_| body(self));
        self.finish(function, result)
    }

    pub fn enter_event_mode(&mut self) -> Status {
        self.me_call("fmi2EnterEventMode", allowed::ENTER_EVENT_MODE, |inst| {
            inst.state.phase = Phase::EventMode;
            Ok(Status::Ok)
        })
    }

    /// The model's discrete update at the current time (the closed loop's controller
    /// samples at its time events `t_start + k dt`) and its next time event; the plant has
    /// none. A run that cannot go on from the event (a singular state the controller cannot
    /// judge) asks the master to terminate (`terminateSimulation`, `fmi2Warning`, the reason logged).
    pub fn new_discrete_states(&mut self, info: &mut EventInfo) -> Status {
        self.me_call("fmi2NewDiscreteStates", allowed::NEW_DISCRETE_STATES, |inst| {
            let time = inst.state.running.as_ref().map_or(inst.state.start_time, |r| r.time());
            *info = EventInfo::default();
            match inst.continuous()?.event_update() {
                Ok(next) => {
                    info.next_event_time = next;
                    Ok(Status::Ok)
                }
                Err(e) if is_run_failure(&e) => {
                    inst.state.terminated = true;
                    info.terminate_simulation = true;
                    inst.log.log(Status::Warning, Category::Warning, &format!("fmi2NewDiscreteStates: the run cannot go on from t = {time}: {e}"));
                    Ok(Status::Warning)
                }
                Err(e) => Err(e.to_string()),
            }
        })
    }

    pub fn enter_continuous_time_mode(&mut self) -> Status {
        self.me_call("fmi2EnterContinuousTimeMode", allowed::ENTER_CONTINUOUS_TIME_MODE, |inst| {
            inst.state.phase = Phase::ContinuousTimeMode;
            Ok(Status::Ok)
        })
    }

    /// Returns (enter event mode, terminate simulation): never either (no step events: the
    /// closed loop's time events are announced by `nextEventTime`; the divergence bounds are
    /// judged by `fmi2GetDerivatives`).
    pub fn completed_integrator_step(&mut self) -> Result<(bool, bool), Status> {
        match self.me_call("fmi2CompletedIntegratorStep", allowed::COMPLETED_INTEGRATOR_STEP, |_| Ok(Status::Ok)) {
            Status::Ok => Ok((false, false)),
            refused => Err(refused),
        }
    }

    pub fn set_time(&mut self, t: f64) -> Status {
        self.me_call("fmi2SetTime", allowed::SET_TIME, |inst| {
            if !t.is_finite() {
                return Err(format!("time must be finite, got {t}"));
            }
            inst.continuous()?.set_time(t).map_err(|e| e.to_string())?;
            Ok(Status::Ok)
        })
    }

    /// All or nothing: a non-finite entry is refused with the states left as they were.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Status {
        self.me_call("fmi2SetContinuousStates", allowed::SET_CONTINUOUS_STATES, |inst| {
            inst.check_count(x.len(), "x")?;
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                return Err(format!("x[{i}] = {}: states must be finite", x[i]));
            }
            inst.continuous()?.set_states(x).map_err(|e| e.to_string())?;
            Ok(Status::Ok)
        })
    }

    pub fn get_continuous_states(&mut self, x: &mut [f64]) -> Status {
        self.me_call("fmi2GetContinuousStates", allowed::GET_CONTINUOUS_STATES, |inst| {
            inst.check_count(x.len(), "x")?;
            inst.continuous()?.states(x);
            Ok(Status::Ok)
        })
    }

    /// The derivatives at the current time, states and inputs. A state the model cannot go
    /// on from (past the divergence bounds, a singular mass matrix) is `fmi2Discard` with
    /// the reason logged and nothing written (a variable-step solver may retry a smaller
    /// step); other failures are `fmi2Error`. Never a non-finite value behind `fmi2OK`.
    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> Status {
        let result = self.require_me(allowed::GET_DERIVATIVES).and_then(|_| self.check_count(dx.len(), "derivatives"));
        if let Err(reason) = result {
            return self.refuse("fmi2GetDerivatives", &reason);
        }
        let time = self.state.running.as_ref().map_or(self.state.start_time, |r| r.time());
        let evaluated = match self.continuous() {
            Ok(model) => model.derivatives(dx),
            Err(reason) => return self.refuse("fmi2GetDerivatives", &reason),
        };
        match evaluated {
            Ok(()) => Status::Ok,
            Err(e) if is_run_failure(&e) => {
                self.log.log(Status::Discard, Category::Discard, &format!("fmi2GetDerivatives: no derivatives at t = {time}: {e}"));
                Status::Discard
            }
            Err(e) => self.refuse("fmi2GetDerivatives", &e.to_string()),
        }
    }

    /// Nominal values of the states: 1 (the FMI default; the states are angles, small
    /// deflections in metres and their rates).
    pub fn get_nominals(&mut self, x: &mut [f64]) -> Status {
        self.me_call("fmi2GetNominalsOfContinuousStates", allowed::GET_NOMINALS, |inst| {
            inst.check_count(x.len(), "x_nominal")?;
            x.fill(1.0);
            Ok(Status::Ok)
        })
    }

    /// This FMU has no event indicators: only `ni = 0` is accepted.
    pub fn get_event_indicators(&mut self, ni: usize) -> Status {
        self.me_call("fmi2GetEventIndicators", allowed::GET_EVENT_INDICATORS, |_| {
            if ni != 0 {
                return Err(format!("this FMU has no event indicators (numberOfEventIndicators=\"0\"), {ni} were asked for"));
            }
            Ok(Status::Ok)
        })
    }
}
