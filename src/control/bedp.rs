//! BEDP, base energy dissipation path (paper eq 29, sign corrected as in the scenario): the
//! base reaction is driven to `+G qd_b`, which removes base energy at the rate `qd_b^T G qd_b`.

use nalgebra::SVector;

use super::registry::{LawInfo, PlotStyle};
use crate::error::{Error, Result};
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

/// BEDP's gain `G = diag(...)`, one entry per base coordinate: N s/m for translations,
/// N m s/rad for rotations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bedp<const NB: usize> {
    pub energy_gain: SVector<f64, NB>,
}

impl<const NB: usize> Bedp<NB> {
    /// From checked gains; their `energy_gain` must have one entry per base coordinate.
    pub fn new(gains: &GainParams) -> Result<Self> {
        if gains.energy_gain.len() != NB {
            return Err(Error::WrongSize { name: "energy_gain".into(), expected: NB, got: gains.energy_gain.len() });
        }
        Ok(Bedp { energy_gain: SVector::from_column_slice(&gains.energy_gain) })
    }

    /// The reaction BEDP asks for, `G d'`, `d'` the deflection rate in the mount's axes (`qd_b`
    /// on the fixed mount); the result is in the same axes.
    pub fn target(&self, deflection_rate: &SVector<f64, NB>) -> SVector<f64, NB> {
        self.energy_gain.component_mul(deflection_rate)
    }
}
