//! The four FMUs one binary serves: what tells them apart outside their variable tables.

use serde::{Deserialize, Serialize};

use crate::control::Law;
use crate::params::ModelKind;

/// Which FMU an instance is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// `FBRMS.fmu`: plant, controller and reference in one closed loop.
    ClosedLoop,
    /// `FBRMS_Controller.fmu`: the sampled-data controller alone (measured state in, torque out).
    Controller,
    /// `FBRMS_Plant.fmu`: the arm on its spring base alone (torque in, state out).
    Plant,
    /// `FBRMS_Station.fmu`: a rigid station module on its own springs carrying the mount
    /// (mount force in, mount pose and velocity out): the other half of the mount port.
    Station,
}

impl Kind {
    pub const ALL: [Kind; 4] = [Kind::ClosedLoop, Kind::Controller, Kind::Plant, Kind::Station];

    /// The `modelIdentifier`: the binary's file name and the FMU's name.
    pub fn model_identifier(self) -> &'static str {
        match self {
            Kind::ClosedLoop => "FBRMS",
            Kind::Controller => "FBRMS_Controller",
            Kind::Plant => "FBRMS_Plant",
            Kind::Station => "FBRMS_Station",
        }
    }

    /// The name in the resources file and in messages.
    pub fn name(self) -> &'static str {
        match self {
            Kind::ClosedLoop => "closed_loop",
            Kind::Controller => "controller",
            Kind::Plant => "plant",
            Kind::Station => "station",
        }
    }

    /// Whether the kind's interface depends on the arm (its size and parameters): every kind
    /// but the station, which knows the arm only through the mount port.
    pub fn has_arm(self) -> bool {
        self != Kind::Station
    }

    /// Whether the kind provides Model Exchange beside Co-Simulation (its table has
    /// continuous states and their `der(..)` variables): the plant, the station and the closed loop.
    pub fn has_model_exchange(self) -> bool {
        matches!(self, Kind::Plant | Kind::Station | Kind::ClosedLoop)
    }

    /// Whether its Model Exchange interface provides `fmi2GetDirectionalDerivative` (exact
    /// tangents of the derivatives): the plant and the station. The closed loop's derivatives
    /// hold a sampled torque whose tangent is not the plant's alone, so it does not offer one.
    pub fn has_directional_derivative(self) -> bool {
        matches!(self, Kind::Plant | Kind::Station)
    }

    /// One sentence for `modelDescription.xml`, for the arm `arm` ([`arm_phrase`]; the
    /// station's the mount's coordinates, [`station_phrase`]).
    pub fn summary(self, arm: &str) -> String {
        match self {
            Kind::ClosedLoop => format!("Flexible-base redundant manipulator ({arm}) under null-space reaction control ({}); Model Exchange: states (q, qd), the sampled-data controller as time events at t_start + k dt, its torque held in between", Law::labels_text()),
            Kind::Controller => format!("Null-space reaction controller ({}) of a {arm}: sampled-data, the torque computed from the inputs at the start of a step is held over it", Law::labels_text()),
            Kind::Plant => format!("Plant of the flexible-base redundant manipulator: a {arm} whose far end is a mount port; Co-Simulation: joint torques, base force and mount held over each step; Model Exchange: states (q, qd), their derivatives from the forward dynamics, every input (the mount's pose too) the master's to set at each time"),
            Kind::Station => format!("Station module for the flexible-base redundant manipulator: a rigid body on springs to the inertial frame ({arm}) carrying the arm's mount; Co-Simulation: the mount force held over each step; Model Exchange: states (q_station, qd_station), their derivatives from its dynamics, the mount force the master's to set at each time"),
        }
    }
}

/// The arm and base an FMU is built for, in words: `3-link planar arm on a 3-DoF spring
/// base`, `7-joint spatial arm on a 6-DoF spring base`.
pub fn arm_phrase(model: ModelKind, joints: usize) -> String {
    match model {
        ModelKind::Planar => format!("{joints}-link planar arm on a 3-DoF spring base"),
        ModelKind::Spatial => format!("{joints}-joint spatial arm on a 6-DoF spring base"),
    }
}

/// The station module's coordinates, in words: `x, y, rotation` (planar), `x, y, z, rx, ry,
/// rz` (the 6-DoF module).
pub fn station_phrase(model: ModelKind) -> &'static str {
    match model {
        ModelKind::Planar => "x, y, rotation",
        ModelKind::Spatial => "x, y, z, rx, ry, rz",
    }
}
