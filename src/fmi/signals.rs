//! Every signal of every FMU kind in one flat, fixed-size, `Copy` record. A kind's table
//! reads and writes the fields it has; a field is an input in one kind and an output in
//! another (the state is the plant's output and the controller's input, the torque the
//! other way round, the mount the station's output and the plant's input, the mount force
//! the other way round), so one row group serves both roles under one name.

use nalgebra::{SVector, Vector2, Vector3};

use crate::multibody::planar::{Mount, State};
use crate::sim::trajectory::TaskPoint;
use crate::MAX_ARM_LINKS;

/// A state `(q_b, q_m, qd_b, qd_m)` with room for the largest arm; entries past the arm's
/// links stay zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatState {
    pub q_b: Vector3<f64>,
    pub q_m: [f64; MAX_ARM_LINKS],
    pub qd_b: Vector3<f64>,
    pub qd_m: [f64; MAX_ARM_LINKS],
}

impl Default for FlatState {
    fn default() -> Self {
        FlatState { q_b: Vector3::zeros(), q_m: [0.0; MAX_ARM_LINKS], qd_b: Vector3::zeros(), qd_m: [0.0; MAX_ARM_LINKS] }
    }
}

impl FlatState {
    pub fn from_state<const NM: usize>(s: &State<NM>) -> Self {
        let mut flat = FlatState { q_b: s.q.base, qd_b: s.qd.base, ..FlatState::default() };
        flat.q_m[..NM].copy_from_slice(s.q.arm.as_slice());
        flat.qd_m[..NM].copy_from_slice(s.qd.arm.as_slice());
        flat
    }

    pub fn to_state<const NM: usize>(&self) -> State<NM> {
        let mut s = State::at_rest(self.q_b, SVector::from_column_slice(&self.q_m[..NM]));
        s.qd.base = self.qd_b;
        s.qd.arm = SVector::from_column_slice(&self.qd_m[..NM]);
        s
    }
}

/// The closed loop's running figures of merit (SI units), as [`crate::RunMetrics`] holds them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunMetricSignals {
    pub rms_error: f64,
    pub max_error: f64,
    pub peak_base_translation: f64,
    pub peak_base_rotation: f64,
    pub peak_tau: [f64; MAX_ARM_LINKS],
}

impl RunMetricSignals {
    pub fn from_metrics<const NM: usize>(m: &crate::RunMetrics<NM>) -> Self {
        let mut peak_tau = [0.0; MAX_ARM_LINKS];
        peak_tau[..NM].copy_from_slice(m.peak_torque.as_slice());
        RunMetricSignals { rms_error: m.rms_error, max_error: m.max_error, peak_base_translation: m.peak_base_translation, peak_base_rotation: m.peak_base_rotation, peak_tau }
    }
}

/// Every input and output value of every kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signals {
    /// External tip reference `x_d .. ay_d` (input).
    pub reference: TaskPoint,
    /// External force/torque on the base root `F_base_x, F_base_y, M_base_z` (input).
    pub base_force: Vector3<f64>,
    /// The springs' far end `mount_x .. mount_omega` (input; the controller's measurement;
    /// the station's output).
    pub mount: Mount,
    /// The state: output of the closed loop and the plant, the controller's measurement input.
    pub state: FlatState,
    /// Joint torques: output of the closed loop and the controller, the plant's input.
    pub tau: [f64; MAX_ARM_LINKS],
    /// Tip position `x_E, y_E` (output).
    pub tip: Vector2<f64>,
    /// The reference position in use `x_ref, y_ref` (output).
    pub reference_position: Vector2<f64>,
    pub tracking_error: f64,
    /// Reaction of the arm on the base `F_ext` (output).
    pub reaction: Vector3<f64>,
    pub base_energy: f64,
    pub base_energy_integral: f64,
    /// The closed loop's figures of merit since the start (outputs): what `fbrms simulate`
    /// reports, so a sweep can run on the FMU alone.
    pub run_metrics: RunMetricSignals,
    /// The plant's kinetic plus spring energy (output).
    pub mechanical_energy: f64,
    /// The station module's kinetic plus spring energy (output).
    pub station_energy: f64,
    pub redundancy_health: f64,
    /// What the springs and dampers put on the mount `mount_force_x, mount_force_y,
    /// mount_moment_z` (output; the station's input).
    pub mount_force: Vector3<f64>,
}

impl Signals {
    /// The start values: the reference held at the initial tip, the measured state at the
    /// initial state, no torque, no force, the fixed mount, no mount force; outputs zero
    /// until a model publishes them.
    pub fn start(initial: FlatState, initial_tip: Vector2<f64>) -> Self {
        Signals {
            reference: TaskPoint::at_rest(initial_tip),
            base_force: Vector3::zeros(),
            mount: Mount::FIXED,
            state: initial,
            tau: [0.0; MAX_ARM_LINKS],
            tip: Vector2::zeros(),
            reference_position: Vector2::zeros(),
            tracking_error: 0.0,
            reaction: Vector3::zeros(),
            base_energy: 0.0,
            base_energy_integral: 0.0,
            run_metrics: RunMetricSignals::default(),
            mechanical_energy: 0.0,
            station_energy: 0.0,
            redundancy_health: 0.0,
            mount_force: Vector3::zeros(),
        }
    }

    /// The first `NM` torques as a vector.
    pub fn torque<const NM: usize>(&self) -> SVector<f64, NM> {
        SVector::from_column_slice(&self.tau[..NM])
    }

    pub fn set_torque<const NM: usize>(&mut self, tau: &SVector<f64, NM>) {
        self.tau[..NM].copy_from_slice(tau.as_slice());
    }
}
