//! LQR on the base state (paper eqs 30-38): the base reaction is driven to
//! `u* = -W^-1 B^T P x_b`, `P` the Riccati solution for the current `H_b`, kept up to date
//! along the run by [`BaseRegulator`] (proven predictions, warm-started Newton-Kleinman).

use nalgebra::{Matrix3, SMatrix, SVector};

use super::registry::{Law, LawInfo, PlotStyle};
use super::{require_positive_stiffness, ControllerConfig};
use crate::error::{Error, Result};
use crate::linalg::riccati::BaseRegulator;
use crate::multibody::Multibody;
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

/// The LQR's weight and its Riccati solution (made at the first evaluation, at its `H_b`),
/// for a base of `NB` coordinates.
#[derive(Debug, Clone)]
pub struct Lqr<const NB: usize> {
    stiffness: Matrix3<f64>,
    damping: Matrix3<f64>,
    /// `W = w I`, 1/(N^2 s).
    weight: f64,
    tolerance: f64,
    regulator: Option<BaseRegulator>,
}

/// `m` as the 3x3 matrix it is when `NB` is 3 (the regulator's size).
fn as_3x3<const NB: usize>(m: &SMatrix<f64, NB, NB>) -> Matrix3<f64> {
    Matrix3::from_column_slice(m.as_slice())
}

impl<const NB: usize> Lqr<NB> {
    pub fn new<M: Multibody<NB, NT, NM>, const NT: usize, const NM: usize>(model: &M, gains: &GainParams, config: &ControllerConfig) -> Result<Self> {
        require_positive_stiffness(model, Law::Lqr)?;
        if NB != 3 {
            return Err(Error::InvalidParameter { name: "law".into(), reason: format!("the LQR law's regulator runs bases of 3 coordinates, not {NB}") });
        }
        Ok(Lqr { stiffness: as_3x3(&model.stiffness_matrix()), damping: as_3x3(&model.damping_matrix()), weight: gains.lqr_weight, tolerance: config.riccati_tolerance, regulator: None })
    }

    pub fn regulator(&self) -> Option<&BaseRegulator> {
        self.regulator.as_ref()
    }

    /// The reaction the LQR asks for, after bringing `P` to `h_b`; `h_b`, the deflection and
    /// its rate and the result all in the mount's axes (the inertial ones on the fixed mount).
    pub fn target(&mut self, h_b: &SMatrix<f64, NB, NB>, deflection: &SVector<f64, NB>, deflection_rate: &SVector<f64, NB>) -> Result<SVector<f64, NB>> {
        let h_b = &as_3x3(h_b);
        let reg = match &mut self.regulator {
            Some(reg) => {
                reg.update(h_b)?;
                reg
            }
            slot @ None => slot.insert(BaseRegulator::new(h_b, &self.stiffness, &self.damping, self.weight, self.tolerance)?),
        };
        let reaction = reg.desired_reaction(&nalgebra::Vector3::from_column_slice(deflection.as_slice()), &nalgebra::Vector3::from_column_slice(deflection_rate.as_slice()));
        Ok(SVector::from_column_slice(reaction.as_slice()))
    }

    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        out.put_bool(self.regulator.is_some());
        if let Some(reg) = &self.regulator {
            reg.export_plain(out);
        }
    }

    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        self.regulator = if input.take_bool()? { Some(BaseRegulator::import_plain(input)?) } else { None };
        Ok(())
    }
}
