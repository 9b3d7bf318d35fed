//! The model adapter: the FMU's parameters and inputs as plain Rust values, and the
//! closed loop `Simulation<3, Reference>` they build. Nothing here knows FMI.

use nalgebra::{Vector2, Vector3};

use crate::control::Law;
use crate::error::{Error, Result};
use crate::model::{Model, State};
use crate::params::RunParams;
use crate::scenario::tip_position;
use crate::sim::{SimConfig, Simulation};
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

    fn settle_time(&self) -> Option<f64> {
        match self {
            Reference::FigureEight(f) => f.settle_time(),
            Reference::External(_) => Some(f64::NEG_INFINITY),
        }
    }

    fn speed_bound(&self, t0: f64, t1: f64) -> Option<f64> {
        match self {
            Reference::FigureEight(f) => f.speed_bound(t0, t1),
            Reference::External(_) => Some(0.0),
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
    tip_position(&model, &initial_state(&params, false))
}

fn initial_state(run: &RunParams, with_base_deflection: bool) -> State<ARM_LINKS> {
    let base = if with_base_deflection { Vector3::from(run.initial_base_deflection) } else { Vector3::zeros() };
    State::at_rest(base, nalgebra::SVector::from_column_slice(&run.initial_arm_angles))
}

/// Builds the closed loop at `start_time`, as `scenario::tracking` does for the internal
/// figure-eight (same centre, same reach check over the whole cycle), so an FMU run and a
/// native run take the same steps.
pub fn build_simulation(params: &FmuParams, inputs: &FmuInputs, start_time: f64) -> Result<FmuSimulation> {
    if !start_time.is_finite() {
        return Err(Error::NonFinite { name: "start time".into() });
    }
    let mut run = params.run.clone();
    // RunParams wants a duration of at least one step; the FMU's span is the master's business.
    run.duration = run.dt.max(run.trajectory.period);
    run.validate()?;
    let model = Model::<ARM_LINKS>::new(&run.system)?;
    let initial = initial_state(&run, true);
    let config = SimConfig { dt: run.dt, ..SimConfig::default() };
    let mut sim = match params.reference_source {
        ReferenceSource::FigureEight => {
            let center = tip_position(&model, &initial_state(&run, false));
            let path = Reference::FigureEight(FigureEight::new(center, run.trajectory)?);
            // The figure-eight holds still after its period, so checking up to then covers any run.
            let check_end = run.trajectory.period.max(start_time + run.dt);
            Simulation::checked(model, params.law, &run.gains, path, initial, start_time, check_end, config, &[])?
        }
        ReferenceSource::External => {
            if !inputs.reference.is_finite() {
                return Err(Error::NonFinite { name: "external reference".into() });
            }
            Simulation::new(model, params.law, &run.gains, Reference::External(inputs.reference), initial, start_time, config, &[])?
        }
    };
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
