//! MBDF, minimum base deflection force (paper eq 21): the null-space step drives the base
//! reaction `H_bm ydd + C_b` to zero, as far as `[H_bm S]^+` reaches.

use nalgebra::SVector;

use super::registry::{LawInfo, PlotStyle};

pub const INFO: LawInfo = LawInfo {
    name: "mbdf",
    code: 1,
    label: "MBDF",
    note: None,
    description: "minimum base deflection force: drive the base reaction to zero (paper eq 21)",
    style: PlotStyle { rgb: (20, 60, 220), width: 2, dash: Some((2, 4)) },
    gains: &[],
    relative_step_cost: 1.0,
};

/// The reaction MBDF asks for.
pub fn target<const NB: usize>() -> SVector<f64, NB> {
    SVector::zeros()
}
