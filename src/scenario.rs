//! The reference scenario's two cases, built from [`RunParams`] (defaults = the scenario).

use nalgebra::{SVector, Vector3};

use crate::control::{ControllerConfig, Law};
use crate::error::Result;
use crate::model::{compute_kinematics, Data, Model, State};
use crate::params::{RunParams, INITIAL_ARM_ANGLES_DEG};
use crate::sim::{SimConfig, Simulation};
use crate::trajectory::{FigureEight, HoldPoint};

/// Base deflection that starts the free-vibration case: 10 mm, 10 mm, 1 mrad.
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

/// The sim configuration a run uses: defaults with the run's `dt`.
pub fn sim_config(params: &RunParams) -> SimConfig {
    let defaults = SimConfig::default();
    SimConfig { dt: params.dt, controller: ControllerConfig { relative_rank_cutoff: params.relative_rank_cutoff, ..defaults.controller }, ..defaults }
}

fn initial_state<const NM: usize>(params: &RunParams, base: [f64; 3]) -> State<NM> {
    State::at_rest(Vector3::from(base), SVector::from_column_slice(&params.initial_arm_angles))
}

/// Tip position of a state by forward kinematics.
pub fn tip_position<const NM: usize>(model: &Model<NM>, state: &State<NM>) -> nalgebra::Vector2<f64> {
    let mut data = Data::new();
    compute_kinematics(model, &mut data, &state.q);
    data.tip
}

/// The tracking case: the figure-eight centred on the initial tip position, reach checked
/// over the whole run, base energy recorded at the end of the cycle and of the run.
pub fn tracking<const NM: usize>(params: &RunParams, law: Law, config: SimConfig) -> Result<Simulation<NM, FigureEight>> {
    params.validate()?;
    let model = Model::<NM>::new(&params.system)?;
    let initial = initial_state::<NM>(params, params.initial_base_deflection);
    let center = tip_position(&model, &State::at_rest(Vector3::zeros(), initial.q.arm));
    let trajectory = FigureEight::new(center, params.trajectory)?;
    let checkpoints = [params.trajectory.period.min(params.duration), params.duration];
    Simulation::checked(model, law, &params.gains, trajectory, initial, 0.0, params.duration, config, &checkpoints)
}

/// The free-vibration case: base deflected by [`FREE_VIBRATION_DEFLECTION`], tip held at its
/// initial position for [`FREE_VIBRATION_DURATION`].
pub fn free_vibration<const NM: usize>(params: &RunParams, law: Law, config: SimConfig) -> Result<Simulation<NM, HoldPoint>> {
    params.validate()?;
    let model = Model::<NM>::new(&params.system)?;
    let initial = initial_state::<NM>(params, FREE_VIBRATION_DEFLECTION);
    let hold = HoldPoint(tip_position(&model, &initial));
    let checkpoints = [0.0, 40.0, FREE_VIBRATION_DURATION];
    Simulation::checked(model, law, &params.gains, hold, initial, 0.0, FREE_VIBRATION_DURATION, config, &checkpoints)
}
