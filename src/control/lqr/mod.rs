//! LQR on the base state (paper eqs 30-38): the base reaction is driven to
//! `u* = -W^-1 B^T P x_b`, `P` the Riccati solution for the current `H_b`, kept up to date
//! along the run by [`BaseRegulator`] (proven predictions, warm-started Newton-Kleinman),
//! here the planar base's [`BaseRegulator3`].

mod regulator;
pub use regulator::{BaseRegulator, BaseRegulator3, BaseRegulator6};

use nalgebra::{Matrix3, Vector3};

use super::registry::{Law, LawInfo, PlotStyle};
use super::{require_positive_stiffness, ControllerConfig};
use crate::error::Result;
use crate::multibody::Model;
use crate::params::GainParams;

pub const INFO: LawInfo = LawInfo {
    name: "lqr",
    code: 3,
    label: "LQR",
    note: None,
    description: "LQR on the base state: drive the base reaction to -W^-1 B^T P x_b (eqs 30-38)",
    style: PlotStyle { rgb: (0, 0, 0), width: 2, dash: None },
    gains: &["lqr_weight"],
    relative_step_cost: 1.3,
};

/// The LQR's weight and its Riccati solution (made at the first evaluation, at its `H_b`).
#[derive(Debug, Clone)]
pub struct Lqr {
    stiffness: Matrix3<f64>,
    damping: Matrix3<f64>,
    /// `W = w I`, 1/(N^2 s).
    weight: f64,
    tolerance: f64,
    regulator: Option<BaseRegulator3>,
}

impl Lqr {
    pub fn new<const NM: usize>(model: &Model<NM>, gains: &GainParams, config: &ControllerConfig) -> Result<Self> {
        require_positive_stiffness(model, Law::Lqr)?;
        Ok(Lqr { stiffness: model.stiffness_matrix(), damping: model.damping_matrix(), weight: gains.lqr_weight, tolerance: config.riccati_tolerance, regulator: None })
    }

    pub fn regulator(&self) -> Option<&BaseRegulator3> {
        self.regulator.as_ref()
    }

    /// The reaction the LQR asks for, after bringing `P` to `h_b`; `h_b`, the deflection and
    /// its rate and the result all in the mount's axes (the inertial ones on the fixed mount).
    pub fn target(&mut self, h_b: &Matrix3<f64>, deflection: &Vector3<f64>, deflection_rate: &Vector3<f64>) -> Result<Vector3<f64>> {
        let reg = match &mut self.regulator {
            Some(reg) => {
                reg.update(h_b)?;
                reg
            }
            slot @ None => slot.insert(BaseRegulator3::new(h_b, &self.stiffness, &self.damping, self.weight, self.tolerance)?),
        };
        Ok(reg.desired_reaction(deflection, deflection_rate))
    }

    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        out.put_bool(self.regulator.is_some());
        if let Some(reg) = &self.regulator {
            reg.export_plain(out);
        }
    }

    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        self.regulator = if input.take_bool()? { Some(BaseRegulator3::import_plain(input)?) } else { None };
        Ok(())
    }
}
