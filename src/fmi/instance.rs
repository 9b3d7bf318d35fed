//! One FMU instance of any kind: the FMI 2.0 co-simulation state machine (§4.2.4) around a
//! kind's running model. Safe Rust only; the C boundary is in `exports`. Which calls each
//! phase allows is one mask per function (as in the Reference FMUs). Every refused call
//! returns `fmi2Error` with a logged reason and leaves the instance as it was; only a
//! failing step changes the phase.

use std::sync::Arc;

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
}

impl Phase {
    const ALL: [Phase; 7] = [Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete, Phase::StepFailed, Phase::Terminated, Phase::Error, Phase::Fatal];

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
        }
    }
}

/// A set of phases: the states in which one function may be called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Phases(u8);

impl Phases {
    pub const fn of(phases: &[Phase]) -> Phases {
        let mut bits = 0u8;
        let mut i = 0;
        while i < phases.len() {
            bits |= 1 << phases[i] as u8;
            i += 1;
        }
        Phases(bits)
    }

    pub fn contains(self, phase: Phase) -> bool {
        self.0 & (1 << phase as u8) != 0
    }

    fn names(self) -> Vec<&'static str> {
        Phase::ALL.into_iter().filter(|p| self.contains(*p)).map(Phase::name).collect()
    }
}

/// The phases each function is allowed in (FMI 2.0 §4.2.4, FMI-NOTES.md).
pub mod allowed {
    use super::Phase::*;
    use super::Phases;

    pub const SETUP_EXPERIMENT: Phases = Phases::of(&[Instantiated]);
    pub const ENTER_INITIALIZATION: Phases = Phases::of(&[Instantiated]);
    pub const EXIT_INITIALIZATION: Phases = Phases::of(&[InitializationMode]);
    pub const DO_STEP: Phases = Phases::of(&[StepComplete]);
    pub const TERMINATE: Phases = Phases::of(&[StepComplete, StepFailed]);
    pub const RESET: Phases = Phases::of(&[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error]);
    /// Outputs from initialization on; failed and error states for debugging.
    pub const GET: Phases = Phases::of(&[InitializationMode, StepComplete, StepFailed, Terminated, Error]);
    /// Which variables may be set in which of these is `Instance::check_settable`'s business.
    pub const SET: Phases = Phases::of(&[Instantiated, InitializationMode, StepComplete]);
    pub const STATUS: Phases = Phases::of(&[StepComplete, StepFailed, Terminated, Error]);
    pub const GET_FMU_STATE: Phases = Phases::of(&[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error]);
    pub const SET_FMU_STATE: Phases = Phases::of(&[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error]);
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
}

/// Why a call was refused: logged, then returned as `fmi2Error`.
type Refusal = String;

/// Relative tolerance on time points given by the master (they compute `t0 + n h`).
const TIME_TOLERANCE: f64 = 1e-9;

fn time_slack(t: f64) -> f64 {
    TIME_TOLERANCE * t.abs().max(1.0)
}

impl Instance {
    pub fn new(log: Log, interface: Arc<Interface>) -> Self {
        Instance { log, state: ModelState::new(interface) }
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
        start(self.state.interface.kind, &self.state.params, &self.state.signals, self.state.start_time, self.state.stop_time)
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
            self.state.phase = Phase::StepComplete;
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
                any_output |= self.lookup(*vr, accept, kind)?.causality == Causality::Output;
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
            (Phase::StepComplete, Causality::Input) => Ok(()),
            (Phase::StepComplete, Causality::Parameter) => Err(format!("`{}` is a fixed parameter: it can only be set before fmi2ExitInitializationMode", v.name)),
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
            if self.state.phase == Phase::StepComplete {
                if let Some(running) = self.state.running.as_mut() {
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
}
