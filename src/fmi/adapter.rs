//! The model adapter: the FMU's parameters and inputs as plain Rust values, and the
//! closed loop `Simulation<3, Reference>` they build. Nothing here knows FMI.

use nalgebra::{Vector2, Vector3};

use crate::control::Law;
use crate::error::{Error, Result};
use crate::model::{Model, Mount};
use crate::params::RunParams;
use crate::scenario::{self, start_tip, LoopStart};
use crate::sim::Simulation;
use crate::trajectory::{FigureEight, TaskPoint, Trajectory};

/// The FMU is built for the scenario's 3-link arm.
pub const ARM_LINKS: usize = 3;

/// Where the task reference comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceSource {
    /// The scenario's figure-eight, centred on the initial tip position.
    FigureEight = 0,
    /// The inputs `x_d, y_d, vx_d, vy_d, ax_d, ay_d`, held over each communication step.
    External = 1,
}

impl ReferenceSource {
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(ReferenceSource::FigureEight),
            1 => Some(ReferenceSource::External),
            _ => None,
        }
    }
}

/// The reference the FMU's simulation follows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reference {
    FigureEight(FigureEight),
    External(TaskPoint),
}

impl Trajectory for Reference {
    #[inline]
    fn sample(&self, t: f64) -> TaskPoint {
        match self {
            Reference::FigureEight(f) => f.sample(t),
            Reference::External(p) => *p,
        }
    }
}

pub type FmuSimulation = Simulation<ARM_LINKS, Reference>;

/// Every parameter of the FMU. `run.duration` is unused (the master sets the time span).
#[derive(Debug, Clone, PartialEq)]
pub struct FmuParams {
    pub run: RunParams,
    pub law: Law,
    pub reference_source: ReferenceSource,
}

impl Default for FmuParams {
    fn default() -> Self {
        FmuParams { run: RunParams::default(), law: Law::Lqr, reference_source: ReferenceSource::FigureEight }
    }
}

/// Every input of the FMU.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FmuInputs {
    /// External task reference (used when `reference_source` is external).
    pub reference: TaskPoint,
    /// External force/torque `(F_x, F_y, M_z)` on the base root.
    pub base_force: Vector3<f64>,
}

impl Default for FmuInputs {
    /// The external reference starts at the default initial tip position, so switching the
    /// source to external without feeding it holds the arm where it is.
    fn default() -> Self {
        FmuInputs { reference: TaskPoint::at_rest(default_start_tip()), base_force: Vector3::zeros() }
    }
}

/// Tip position of the default parameters' initial state.
pub fn default_start_tip() -> Vector2<f64> {
    let params = RunParams::default();
    let model = Model::<ARM_LINKS>::new(&params.system).expect("the default system is valid");
    start_tip(&params, &model)
}

/// Builds the closed loop at `start_time` with the one builder `scenario::closed_loop`, as
/// `scenario::tracking` does for the internal figure-eight (same centre, same reach check
/// over the whole cycle), so an FMU run and a native run take the same steps.
pub fn build_simulation(params: &FmuParams, inputs: &FmuInputs, start_time: f64) -> Result<FmuSimulation> {
    if !start_time.is_finite() {
        return Err(Error::NonFinite { name: "start time".into() });
    }
    let mut run = params.run.clone();
    // RunParams wants a duration of at least one step; the FMU's span is the master's business.
    run.duration = run.dt.max(run.trajectory.period);
    run.validate()?;
    let config = scenario::sim_config(&run);
    let (reference, check_reach_until) = match params.reference_source {
        ReferenceSource::FigureEight => {
            let model = Model::<ARM_LINKS>::new(run.controller_system.as_ref().unwrap_or(&run.system))?;
            let path = Reference::FigureEight(FigureEight::new(start_tip(&run, &model), run.trajectory)?);
            // The figure-eight holds still after its period, so checking up to then covers any run.
            (path, Some(run.trajectory.period.max(start_time + run.dt)))
        }
        ReferenceSource::External => {
            if !inputs.reference.is_finite() {
                return Err(Error::NonFinite { name: "external reference".into() });
            }
            (Reference::External(inputs.reference), None)
        }
    };
    let start = LoopStart { start_time, base_deflection: run.initial_base_deflection, mount: Mount::FIXED, check_reach_until, energy_checkpoints: &[] };
    let mut sim = scenario::closed_loop(&run, params.law, config, reference, start)?;
    // Only a non-zero force re-evaluates the initial state, so a run without one is
    // bitwise the native run.
    if inputs.base_force != Vector3::zeros() {
        sim.set_base_force(inputs.base_force)?;
        sim.refresh()?;
    }
    Ok(sim)
}

/// Hands a changed input to a running simulation (re-evaluated lazily on the next read or step).
pub fn apply_inputs(sim: &mut FmuSimulation, inputs: &FmuInputs) -> Result<()> {
    if let Reference::External(point) = sim.trajectory() {
        if *point != inputs.reference {
            *sim.trajectory_mut() = Reference::External(inputs.reference);
        }
    }
    if *sim.base_force() != inputs.base_force {
        sim.set_base_force(inputs.base_force)?;
    }
    Ok(())
}

/// One communication step from `t` to `t + h`, split into RK4 steps of at most `dt` at
/// times `t + k dt`, the last one landing on `t + h` exactly.
pub fn communication_step(sim: &mut FmuSimulation, t: f64, h: f64) -> Result<()> {
    let dt = sim.config().dt;
    let end = t + h;
    let eps = 1e-9 * dt;
    let mut k: u64 = 1;
    loop {
        let t_next = t + k as f64 * dt;
        if t_next >= end - eps {
            return sim.advance_to(end);
        }
        sim.advance_to(t_next)?;
        k += 1;
    }
}

/// True for the failures that mean the run itself can go no further (the master should stop),
/// as opposed to a misuse of the interface.
pub fn is_run_failure(e: &Error) -> bool {
    matches!(
        e,
        Error::Diverged { .. } | Error::RedundancySingular { .. } | Error::KinematicSingularity { .. } | Error::NotPositiveDefinite { .. } | Error::Riccati { .. }
    )
}
