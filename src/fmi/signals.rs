//! Every signal of every FMU kind in one flat, fixed-size, `Copy` record. A kind's table
//! reads and writes the fields it has; a field is an input in one kind and an output in
//! another (the state is the plant's output and the controller's input, the torque the
//! other way round, the mount the station's output and the plant's input, the mount force
//! the other way round), so one row group serves both roles under one name.
//!
//! The record has room for the largest model of either dimension: base fields hold the
//! model's base coordinates in its own order (planar `(x, y, theta)`, spatial
//! `(x, y, z, rx, ry, rz)`), task fields the model's task rows; entries past the model's
//! sizes stay zero. The adapters convert between this record and the sized types once per
//! communication point.

use nalgebra::SVector;

use crate::multibody::State;
use crate::sim::trajectory::TaskPoint;
use crate::{MAX_ARM_LINKS, MAX_SPATIAL_JOINTS};

/// Base coordinates of the largest model (the spatial base's six).
pub const MAX_BASE: usize = 6;
/// Joints of the largest arm of either dimension.
pub const MAX_JOINTS: usize = if MAX_ARM_LINKS > MAX_SPATIAL_JOINTS { MAX_ARM_LINKS } else { MAX_SPATIAL_JOINTS };
/// Task rows of the largest task (the spatial tip's x, y, z).
pub const MAX_TASK: usize = 3;

/// The first `N` entries of a flat field as a vector.
#[inline]
pub fn head<const N: usize>(flat: &[f64]) -> SVector<f64, N> {
    SVector::from_column_slice(&flat[..N])
}

/// A flat field holding `v` in its first entries, zero past them.
#[inline]
pub fn flat<const N: usize, const CAP: usize>(v: &SVector<f64, N>) -> [f64; CAP] {
    let mut out = [0.0; CAP];
    out[..N].copy_from_slice(v.as_slice());
    out
}

/// A state `(q_b, q_m, qd_b, qd_m)` with room for the largest model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlatState {
    pub q_b: [f64; MAX_BASE],
    pub q_m: [f64; MAX_JOINTS],
    pub qd_b: [f64; MAX_BASE],
    pub qd_m: [f64; MAX_JOINTS],
}

impl FlatState {
    pub fn from_state<const NB: usize, const NM: usize>(s: &State<NB, NM>) -> Self {
        FlatState { q_b: flat(&s.q.base), q_m: flat(&s.q.arm), qd_b: flat(&s.qd.base), qd_m: flat(&s.qd.arm) }
    }

    pub fn to_state<const NB: usize, const NM: usize>(&self) -> State<NB, NM> {
        let mut s = State::at_rest(head(&self.q_b), head(&self.q_m));
        s.qd.base = head(&self.qd_b);
        s.qd.arm = head(&self.qd_m);
        s
    }
}

/// The mount port's numbers: pose and velocity in the model's base coordinates' order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlatMount {
    pub pose: [f64; MAX_BASE],
    pub velocity: [f64; MAX_BASE],
}

/// A task point (position, velocity, acceleration) with room for the largest task.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlatTaskPoint {
    pub position: [f64; MAX_TASK],
    pub velocity: [f64; MAX_TASK],
    pub acceleration: [f64; MAX_TASK],
}

impl FlatTaskPoint {
    pub fn from_point<const NT: usize>(p: &TaskPoint<NT>) -> Self {
        FlatTaskPoint { position: flat(&p.position), velocity: flat(&p.velocity), acceleration: flat(&p.acceleration) }
    }

    pub fn to_point<const NT: usize>(&self) -> TaskPoint<NT> {
        TaskPoint { position: head(&self.position), velocity: head(&self.velocity), acceleration: head(&self.acceleration) }
    }

    pub fn is_finite(&self) -> bool {
        self.position.iter().chain(&self.velocity).chain(&self.acceleration).all(|v| v.is_finite())
    }
}

/// The closed loop's running figures of merit (SI units), as [`crate::RunMetrics`] holds them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunMetricSignals {
    pub rms_error: f64,
    pub max_error: f64,
    pub peak_base_translation: f64,
    pub peak_base_rotation: f64,
    pub peak_tau: [f64; MAX_JOINTS],
}

impl RunMetricSignals {
    pub fn from_metrics<const NM: usize>(m: &crate::RunMetrics<NM>) -> Self {
        RunMetricSignals { rms_error: m.rms_error, max_error: m.max_error, peak_base_translation: m.peak_base_translation, peak_base_rotation: m.peak_base_rotation, peak_tau: flat(&m.peak_torque) }
    }
}

/// Every input and output value of every kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signals {
    /// External tip reference `x_d .. az_d` (input), the model's task rows.
    pub reference: FlatTaskPoint,
    /// External generalized force on the base's coordinates `F_base_*`, `M_base_*` (input).
    pub base_force: [f64; MAX_BASE],
    /// The springs' far end, pose and velocity (input; the controller's measurement; the
    /// station's output).
    pub mount: FlatMount,
    /// The state: output of the closed loop and the plant, the controller's measurement input.
    pub state: FlatState,
    /// The state's derivative `(qd, qdd)` in the state's layout (the plant's `der(..)`
    /// locals, Model Exchange).
    pub derivative: FlatState,
    /// Joint torques: output of the closed loop and the controller, the plant's input.
    pub tau: [f64; MAX_JOINTS],
    /// Tip position, the task rows `x_E ..` (output).
    pub tip: [f64; MAX_TASK],
    /// The reference position in use `x_ref ..` (output).
    pub reference_position: [f64; MAX_TASK],
    pub tracking_error: f64,
    /// Reaction of the arm on the base `F_ext` (output).
    pub reaction: [f64; MAX_BASE],
    pub base_energy: f64,
    pub base_energy_integral: f64,
    /// The closed loop's figures of merit since the start (outputs): what `fbrms simulate`
    /// reports, so a sweep can run on the FMU alone.
    pub run_metrics: RunMetricSignals,
    /// The plant's kinetic plus spring energy (output).
    pub mechanical_energy: f64,
    /// The station module's kinetic plus spring energy (output).
    pub station_energy: f64,
    /// The station module's own coordinates and rates (its continuous states, outputs):
    /// planar `(x, y, theta)`, the 6-DoF module's chain `(x, y, z, rx, ry, rz)`.
    pub station: FlatMount,
    /// Their derivatives `(rates, accelerations)` (the station's `der(..)` locals).
    pub station_derivative: FlatMount,
    pub redundancy_health: f64,
    /// What the springs and dampers put on the mount `mount_force_*`, `mount_moment_*`
    /// (output; the station's input).
    pub mount_force: [f64; MAX_BASE],
}

impl Signals {
    /// The start values: the reference held at the initial tip, the measured state at the
    /// initial state, no torque, no force, the fixed mount, no mount force; outputs zero
    /// until a model publishes them.
    pub fn start<const NT: usize>(initial: FlatState, initial_tip: SVector<f64, NT>) -> Self {
        Signals {
            reference: FlatTaskPoint::from_point(&TaskPoint::at_rest(initial_tip)),
            base_force: [0.0; MAX_BASE],
            mount: FlatMount::default(),
            state: initial,
            derivative: FlatState::default(),
            tau: [0.0; MAX_JOINTS],
            tip: [0.0; MAX_TASK],
            reference_position: [0.0; MAX_TASK],
            tracking_error: 0.0,
            reaction: [0.0; MAX_BASE],
            base_energy: 0.0,
            base_energy_integral: 0.0,
            run_metrics: RunMetricSignals::default(),
            mechanical_energy: 0.0,
            station_energy: 0.0,
            station: FlatMount::default(),
            station_derivative: FlatMount::default(),
            redundancy_health: 0.0,
            mount_force: [0.0; MAX_BASE],
        }
    }

    /// The first `NM` torques as a vector.
    pub fn torque<const NM: usize>(&self) -> SVector<f64, NM> {
        head(&self.tau)
    }

    pub fn set_torque<const NM: usize>(&mut self, tau: &SVector<f64, NM>) {
        self.tau = flat(tau);
    }
}
