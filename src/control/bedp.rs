//! BEDP, base energy dissipation path (paper eq 29, sign corrected as in the scenario): the
//! base reaction is driven to `+G qd_b`, which removes base energy at the rate `qd_b^T G qd_b`.

use nalgebra::Vector3;

use super::registry::{LawInfo, PlotStyle};
use crate::params::GainParams;

pub const INFO: LawInfo = LawInfo {
    name: "bedp",
    code: 2,
    label: "BEDP",
    note: None,
    description: "base energy dissipation path: drive the base reaction to G qd_b (eq 29)",
    style: PlotStyle { rgb: (210, 30, 30), width: 2, dash: Some((10, 6)) },
    gains: &["energy_gain"],
    relative_step_cost: 1.0,
};

/// BEDP's gain `G = diag(...)`: N s/m, N s/m, N m s/rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bedp {
    pub energy_gain: Vector3<f64>,
}

impl Bedp {
    /// From checked gains.
    pub fn new(gains: &GainParams) -> Self {
        Bedp { energy_gain: Vector3::from(gains.energy_gain) }
    }

    /// The reaction BEDP asks for, `G d'`, `d'` the deflection rate in the mount's axes (`qd_b`
    /// on the fixed mount); the result is in the same axes.
    pub fn target(&self, deflection_rate: &Vector3<f64>) -> Vector3<f64> {
        self.energy_gain.component_mul(deflection_rate)
    }
}
