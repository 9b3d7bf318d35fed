//! One FMU instance: the FMI 2.0 co-simulation state machine (§4.2.4) around the model
//! adapter. Safe Rust only; the C boundary is in `exports`. Every refused call returns
//! `fmi2Error` with a logged reason and leaves the instance as it was (as the Reference
//! FMUs do); only a failing step changes the phase.

use super::adapter::{apply_inputs, build_simulation, communication_step, is_run_failure, FmuInputs, FmuParams, FmuSimulation};
use super::ffi::Status;
use super::logging::{Category, Log};
use super::variables::{by_reference, Access, Causality, VarType, Variable};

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
    pub fn from_code(code: u64) -> Option<Phase> {
        Some(match code {
            0 => Phase::Instantiated,
            1 => Phase::InitializationMode,
            2 => Phase::StepComplete,
            3 => Phase::StepFailed,
            4 => Phase::Terminated,
            5 => Phase::Error,
            6 => Phase::Fatal,
            _ => return None,
        })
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

/// Everything an FMU state saves: the phase, every parameter and input, the experiment
/// and the whole simulation (LQR cache and metrics included, via `Simulation: Clone`).
#[derive(Debug, Clone)]
pub struct ModelState {
    pub phase: Phase,
    pub params: FmuParams,
    pub inputs: FmuInputs,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
    /// Built at `fmi2ExitInitializationMode` (or earlier, to answer reads in initialization mode).
    pub sim: Option<FmuSimulation>,
    /// The run asked the master to stop (`fmi2GetBooleanStatus(fmi2Terminated)`).
    pub terminated: bool,
}

impl Default for ModelState {
    fn default() -> Self {
        ModelState { phase: Phase::Instantiated, params: FmuParams::default(), inputs: FmuInputs::default(), start_time: 0.0, stop_time: None, tolerance: None, sim: None, terminated: false }
    }
}

pub struct Instance {
    pub log: Log,
    pub state: ModelState,
}

/// Why a call was refused: logged, then returned as `fmi2Error`.
type Refusal = String;

const GET_PHASES: [Phase; 5] = [Phase::InitializationMode, Phase::StepComplete, Phase::StepFailed, Phase::Terminated, Phase::Error];

/// Relative tolerance on time points given by the master (they compute `t0 + n h`).
const TIME_TOLERANCE: f64 = 1e-9;

fn time_slack(t: f64) -> f64 {
    TIME_TOLERANCE * t.abs().max(1.0)
}

impl Instance {
    pub fn new(log: Log) -> Self {
        Instance { log, state: ModelState::default() }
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

    fn require(&self, allowed: &[Phase]) -> Result<(), Refusal> {
        if allowed.contains(&self.state.phase) {
            Ok(())
        } else {
            let names: Vec<&str> = allowed.iter().map(|p| p.name()).collect();
            Err(format!("not allowed in state {} (allowed in: {})", self.state.phase.name(), names.join(", ")))
        }
    }

    pub fn phase(&self) -> Phase {
        self.state.phase
    }

    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        let result = (|| {
            self.require(&[Phase::Instantiated])?;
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
            self.state.sim = None;
            Ok(Status::Ok)
        })();
        self.finish("fmi2SetupExperiment", result)
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        let result = self.require(&[Phase::Instantiated]).map(|_| {
            self.state.phase = Phase::InitializationMode;
            Status::Ok
        });
        self.finish("fmi2EnterInitializationMode", result)
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        let result = (|| {
            self.require(&[Phase::InitializationMode])?;
            // Always built afresh, so the run does not depend on what was read during initialization.
            let sim = build_simulation(&self.state.params, &self.state.inputs, self.state.start_time).map_err(|e| format!("cannot start the simulation: {e}"))?;
            self.state.sim = Some(sim);
            self.state.phase = Phase::StepComplete;
            Ok(Status::Ok)
        })();
        self.finish("fmi2ExitInitializationMode", result)
    }

    pub fn terminate(&mut self) -> Status {
        let result = self.require(&[Phase::StepComplete, Phase::StepFailed]).map(|_| {
            self.state.phase = Phase::Terminated;
            Status::Ok
        });
        self.finish("fmi2Terminate", result)
    }

    pub fn reset(&mut self) -> Status {
        let result = self.require(&[Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete, Phase::StepFailed, Phase::Terminated, Phase::Error]).map(|_| {
            self.state = ModelState::default();
            Status::Ok
        });
        self.finish("fmi2Reset", result)
    }

    /// The simulation at the current time with its inputs applied, built on demand in
    /// initialization mode so that initial unknowns can be read.
    fn current_simulation(&mut self) -> Result<&FmuSimulation, Refusal> {
        if self.state.sim.is_none() {
            if self.state.phase != Phase::InitializationMode {
                return Err("no simulation exists in this state".into());
            }
            let sim = build_simulation(&self.state.params, &self.state.inputs, self.state.start_time).map_err(|e| format!("cannot evaluate the initial state: {e}"))?;
            self.state.sim = Some(sim);
        }
        let sim = self.state.sim.as_mut().expect("built above");
        sim.refresh().map_err(|e| format!("cannot evaluate the current state after an input change: {e}"))?;
        Ok(sim)
    }

    fn lookup(&self, vr: u32, accept: fn(&VarType) -> bool, kind: &str) -> Result<&'static Variable, Refusal> {
        let v = by_reference(vr).ok_or_else(|| format!("value reference {vr} does not exist"))?;
        if !accept(&v.ty) {
            return Err(format!("value reference {vr} (`{}`) is not of type {kind}", v.name));
        }
        Ok(v)
    }

    /// Reads the variables `vrs` of a type `accept`s into `out` (same length). Allocates
    /// nothing unless it refuses, since masters call it at every communication point.
    pub fn get_values(&mut self, function: &str, vrs: &[u32], accept: fn(&VarType) -> bool, kind: &str, mut out: impl FnMut(usize, f64)) -> Status {
        let result = (|| {
            self.require(&GET_PHASES)?;
            for vr in vrs {
                self.lookup(*vr, accept, kind)?;
            }
            for (i, vr) in vrs.iter().enumerate() {
                let v = by_reference(*vr).expect("looked up above");
                let value = match &v.access {
                    Access::Parameter { get, .. } => get(&self.state.params),
                    Access::Input { get, .. } => get(&self.state.inputs),
                    Access::Output(get) => get(self.current_simulation()?),
                };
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
            self.require(&[Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete])?;
            let mut any_parameter = false;
            for (vr, value) in vrs.iter().zip(values) {
                let v = self.lookup(*vr, accept, kind)?;
                self.check_settable(v)?;
                v.check_value(*value)?;
                any_parameter |= v.causality == Causality::Parameter;
            }
            let mut params = any_parameter.then(|| self.state.params.clone());
            let mut inputs = self.state.inputs;
            for (vr, value) in vrs.iter().zip(values) {
                match &by_reference(*vr).expect("looked up above").access {
                    Access::Parameter { set, .. } => set(params.as_mut().expect("cloned when a parameter is set"), *value),
                    Access::Input { set, .. } => set(&mut inputs, *value),
                    Access::Output(_) => unreachable!("refused above"),
                }
            }
            if any_parameter {
                // Only before initialization ends (checked above): a preview no longer holds.
                self.state.sim = None;
            } else if let Some(sim) = self.state.sim.as_mut() {
                apply_inputs(sim, &inputs).map_err(|e| e.to_string())?;
            }
            if let Some(params) = params {
                self.state.params = params;
            }
            self.state.inputs = inputs;
            Ok(Status::Ok)
        })();
        self.finish(function, result)
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        let checked = (|| {
            self.require(&[Phase::StepComplete])?;
            if !(t.is_finite() && h.is_finite() && h > 0.0) {
                return Err(format!("needs a finite time and a positive finite step, got t = {t}, h = {h}"));
            }
            let sim = self.state.sim.as_ref().ok_or("no simulation (internal error)")?;
            if (t - sim.time()).abs() > time_slack(t) {
                return Err(format!("the communication point {t} is not the FMU's time {}", sim.time()));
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
        let sim = self.state.sim.as_mut().expect("checked above");
        match communication_step(sim, t, h) {
            Ok(()) => Status::Ok,
            Err(e) if is_run_failure(&e) => {
                self.state.phase = Phase::StepFailed;
                self.state.terminated = true;
                self.log.log(Status::Discard, Category::Discard, &format!("fmi2DoStep: the run cannot go on from t = {}: {e}", sim.time()));
                Status::Discard
            }
            Err(e) => {
                self.state.phase = Phase::Error;
                self.refuse("fmi2DoStep", &e.to_string())
            }
        }
    }

    pub fn terminated_status(&self) -> Result<bool, Status> {
        self.require(&[Phase::StepComplete, Phase::StepFailed, Phase::Terminated, Phase::Error]).map(|_| self.state.terminated).map_err(|r| self.refuse("fmi2GetBooleanStatus", &r))
    }

    pub fn last_successful_time(&self) -> Result<f64, Status> {
        self.require(&[Phase::StepComplete, Phase::StepFailed, Phase::Terminated, Phase::Error])
            .and_then(|_| self.state.sim.as_ref().map(|s| s.time()).ok_or_else(|| "no simulation".to_string()))
            .map_err(|r| self.refuse("fmi2GetRealStatus", &r))
    }
}
