//! The one builder of closed loops and plants from [`RunParams`], and the reference
//! scenario's two cases built with it (defaults = the scenario).

use nalgebra::SVector;

use crate::control::{ControllerConfig, Law};
use crate::error::{Error, Result};
use crate::multibody::{self, MountFrame, Multibody, State};
use crate::params::{RunParams, SystemDescription, INITIAL_ARM_ANGLES_DEG};
use crate::sim::plant::DivergenceLimits;
use crate::sim::plant::Plant;
use crate::sim::trajectory::{FigureEight, HoldPoint, Trajectory};
use crate::sim::{check_reach, LoopParts, SimConfig, Simulation};

/// Base deflection that starts the planar free-vibration case: 10 mm, 10 mm, 1 mrad.
pub const FREE_VIBRATION_DEFLECTION: [f64; 3] = [0.010, 0.010, 0.001];


/// Length of the free-vibration case, s.
pub const FREE_VIBRATION_DURATION: f64 = 60.0;

/// The scenario's initial arm angles in radians.
pub fn initial_arm_angles() -> SVector<f64, 3> {
    SVector::from(INITIAL_ARM_ANGLES_DEG.map(f64::to_radians))
}

/// Which of the scenario's two cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Case {
    /// The figure-eight over `duration` (100 s): 40 s of tracking, then the hold.
    Tracking,
    /// The base released from a deflection while the tip holds still, 60 s.
    FreeVibration,
}

impl Case {
    pub const ALL: [Case; 2] = [Case::Tracking, Case::FreeVibration];

    pub fn name(self) -> &'static str {
        match self {
            Case::Tracking => "tracking",
            Case::FreeVibration => "free_vibration",
        }
    }
}

/// The sim configuration a run uses: its `dt`, its guards (divergence bounds and the
/// controller's floors) and rank cut-off, the defaults otherwise.
pub fn sim_config<S: SystemDescription>(params: &RunParams<S>) -> SimConfig {
    let defaults = SimConfig::default();
    let guards = params.guards();
    SimConfig {
        dt: params.dt,
        limits: DivergenceLimits { max_base_translation: guards.max_base_translation, max_base_rotation: guards.max_base_rotation },
        controller: ControllerConfig { relative_rank_cutoff: params.relative_rank_cutoff, kinematic_floor: guards.kinematic_floor, relative_health_floor: guards.relative_health_floor, ..defaults.controller },
        ..defaults
    }
}

/// The initial state of `params` on `mount`: at rest relative to the mount (the base moving
/// with the mount's velocity), the base deflected from it by `base_deflection` (in the
/// mount's axes), the arm at its initial angles.
///
/// Checked: the deflection has one entry per base coordinate and the angles one per joint.
pub fn initial_state<S: SystemDescription, Mt: MountFrame<NB>, const NB: usize, const NM: usize>(params: &RunParams<S>, base_deflection: &[f64], mount: &Mt) -> Result<State<NB, NM>> {
    if base_deflection.len() != NB {
        return Err(Error::WrongSize { name: "initial_base_deflection".into(), expected: NB, got: base_deflection.len() });
    }
    if params.initial_arm_angles.len() != NM {
        return Err(Error::WrongSize { name: "initial_arm_angles".into(), expected: NM, got: params.initial_arm_angles.len() });
    }
    let mut state = State::at_rest(mount.base_pose(&SVector::from_column_slice(base_deflection)), SVector::from_column_slice(&params.initial_arm_angles));
    state.qd.base = mount.velocity(&state.q.base);
    Ok(state)
}

/// Tip (task) position of a state by forward kinematics.
pub fn tip_position<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, state: &State<NB, NM>) -> SVector<f64, NT> {
    multibody::tip_position(model, &state.q)
}

/// Tip position at the initial arm angles with the base undeflected on the fixed mount: the
/// figure-eight's centre, in the mount's frame.
pub fn start_tip<S: SystemDescription, M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<S>, model: &M) -> Result<SVector<f64, NT>> {
    Ok(tip_position(model, &initial_state::<S, M::Mount, NB, NM>(params, &[0.0; NB], &M::Mount::FIXED)?))
}

/// Refuses a start posture at which the arm is kinematically singular (as the controller's
/// model sees it, the base undeflected), naming the parameter, before any other work: the
/// run's first evaluation would stop there.
pub fn check_start_posture<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, params: &RunParams<M::Params>, kinematic_floor: f64) -> Result<()>
where
    M::Params: SystemDescription,
{
    let start = initial_state::<M::Params, M::Mount, NB, NM>(params, &[0.0; NB], &M::Mount::FIXED)?;
    let mut data = crate::multibody::DataOf::<M, NB, NT, NM>::new();
    model.compute_kinematics(&mut data, &start.q);
    model.compute_task_terms(&mut data, &start.qd);
    let sigma_min = crate::linalg::redundancy::ArmPseudoInverse::new(&data.j_m, 0.0).map_or(0.0, |a| a.sigma_min);
    // Written so that a NaN is refused too.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(sigma_min > kinematic_floor) {
        return Err(Error::InvalidParameter {
            name: "initial_arm_angles".into(),
            reason: format!("the start posture is kinematically singular: smallest singular value of J_m {} m, below kinematic_floor {} m", crate::error::g(sigma_min), crate::error::g(kinematic_floor)),
        });
    }
    Ok(())
}

/// How [`closed_loop`] starts a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopStart<'a, Mt> {
    pub start_time: f64,
    /// Initial base deflection from the mount (mount axes), one entry per base coordinate.
    pub base_deflection: &'a [f64],
    /// The mount at the start (held until changed).
    pub mount: Mt,
    /// Check that the reference stays reachable over `[start_time, check_reach_until]`.
    pub check_reach_until: Option<f64>,
    pub energy_checkpoints: &'a [f64],
}

/// The one builder of closed loops (CLI, C ABI, FMU and the scenario's cases): the plant
/// from `params.system`, the controller from `params.controller_system` when it is given
/// (model mismatch) else the same, `reference` in the mount's frame.
pub fn closed_loop<M, T, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<M::Params>, law: Law, config: SimConfig, reference: T, start: LoopStart<'_, M::Mount>) -> Result<Simulation<M, T, NB, NT, NM>>
where
    M: Multibody<NB, NT, NM>,
    M::Params: SystemDescription,
    T: Trajectory<NT>,
{
    closed_loop_from(params, law, config, |_: &M| Ok(reference), start)
}

/// [`closed_loop`] with the reference made by `reference` from the controller's model, once
/// the builder has it: a reference centred on the controller's idea of the tip needs no model
/// of its own, so the parameters are validated and each model built once per run (a spatial7
/// model costs about 65 000 instructions).
pub fn closed_loop_from<M, T, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<M::Params>, law: Law, config: SimConfig, reference: impl FnOnce(&M) -> Result<T>, start: LoopStart<'_, M::Mount>) -> Result<Simulation<M, T, NB, NT, NM>>
where
    M: Multibody<NB, NT, NM>,
    M::Params: SystemDescription,
    T: Trajectory<NT>,
{
    params.validate()?;
    let plant_model = M::from_params(&params.system)?;
    let controller_model = params.controller_system.as_ref().map(M::from_params).transpose()?;
    let reference = reference(controller_model.as_ref().unwrap_or(&plant_model))?;
    check_start_posture(controller_model.as_ref().unwrap_or(&plant_model), params, config.controller.kinematic_floor)?;
    if let Some(until) = start.check_reach_until {
        // The controller aims the arm; its own idea of the arm's reach is the one that matters.
        check_reach(controller_model.as_ref().unwrap_or(&plant_model), &reference, start.start_time, until, config.dt, config.reach_margin)?;
    }
    plant_model.check_mount(&start.mount)?;
    let initial = initial_state::<M::Params, M::Mount, NB, NM>(params, start.base_deflection, &start.mount)?;
    Simulation::build(LoopParts {
        plant_model,
        controller_model,
        law,
        gains: &params.gains,
        trajectory: reference,
        initial,
        start_time: start.start_time,
        mount: start.mount,
        config,
        energy_checkpoints: start.energy_checkpoints,
    })
}

/// The plant of `params` alone (no controller) at `start_time`, on `mount`.
pub fn plant<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<M::Params>, start_time: f64, mount: &M::Mount, config: &SimConfig) -> Result<Plant<M, NB, NT, NM>>
where
    M::Params: SystemDescription,
{
    params.validate()?;
    let model = M::from_params(&params.system)?;
    if !mount.is_finite() {
        return Err(Error::NonFinite { name: "mount pose or velocity".into() });
    }
    model.check_mount(mount)?;
    let initial = initial_state::<M::Params, M::Mount, NB, NM>(params, &params.initial_base_deflection, mount)?;
    let mut plant = Plant::new(model, initial, start_time, config.limits)?;
    plant.set_mount(*mount)?;
    Ok(plant)
}

/// The tracking case: the figure-eight centred on the initial tip position, reach checked
/// over the whole run, base energy recorded at the end of the cycle and of the run.
pub fn tracking<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<M::Params>, law: Law, config: SimConfig) -> Result<Simulation<M, FigureEight<NT>, NB, NT, NM>>
where
    M::Params: SystemDescription,
{
    let checkpoints = [params.trajectory.period.min(params.duration), params.duration];
    let start = LoopStart { start_time: 0.0, base_deflection: &params.initial_base_deflection, mount: M::Mount::FIXED, check_reach_until: Some(params.duration), energy_checkpoints: &checkpoints };
    closed_loop_from(params, law, config, |model: &M| FigureEight::new(start_tip(params, model)?, params.trajectory), start)
}

/// The free-vibration case: base deflected by the run's `free_vibration_deflection`
/// ([`FREE_VIBRATION_DEFLECTION`] for the planar scenario), tip held at its initial position
/// for [`FREE_VIBRATION_DURATION`].
pub fn free_vibration<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<M::Params>, law: Law, config: SimConfig) -> Result<Simulation<M, HoldPoint<NT>, NB, NT, NM>>
where
    M::Params: SystemDescription,
{
    let deflection = &params.free_vibration_deflection[..];
    let hold = |model: &M| Ok(HoldPoint(tip_position(model, &initial_state::<M::Params, M::Mount, NB, NM>(params, deflection, &M::Mount::FIXED)?)));
    let checkpoints = [0.0, 40.0, FREE_VIBRATION_DURATION];
    let start = LoopStart { start_time: 0.0, base_deflection: deflection, mount: M::Mount::FIXED, check_reach_until: Some(FREE_VIBRATION_DURATION), energy_checkpoints: &checkpoints };
    closed_loop_from(params, law, config, hold, start)
}
