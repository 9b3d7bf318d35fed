//! NONE, the baseline (not in the paper): `xi = 0`, so only the joint damping `D_mc` acts on
//! the self-motion and the base feels whatever reaction the task motion makes.

use super::registry::{LawInfo, PlotStyle};

pub const INFO: LawInfo = LawInfo {
    name: "none",
    code: 0,
    label: "NONE",
    note: None,
    description: "no null-space control: only the joint damping D_mc acts on the self-motion",
    style: PlotStyle { rgb: (140, 140, 140), width: 2, dash: None },
    gains: &[],
    relative_step_cost: 1.0,
};
