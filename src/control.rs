//! The controller: resolved-acceleration tracking with output redefinition (paper eqs
//! 39-43, with the scenario's sign correction) and the four null-space laws for the free
//! vector `xi` (NONE, MBDF eq 21, BEDP eq 29, LQR eqs 30-38).
//!
//! The controller measures `q`, `qd` (base deflection and its rate included) but never the
//! base acceleration: output redefinition `ydd = qdd_m + Gamma qdd_b` removes it.

use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::{base_energy, compute_all_terms, Data, Model, Mount, State};
use crate::params::GainParams;
use crate::redundancy::{reaction_rank, ArmPseudoInverse, ReactionPseudoInverse};
use crate::riccati::{BaseRegulator, RiccatiStats};
use crate::trajectory::TaskPoint;

/// The null-space law that picks `xi`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Law {
    /// Baseline, not in the paper: `xi = 0`; only `D_mc` acts on the self-motion.
    None,
    /// Minimum base deflection force/torque: drive `F_ext` to zero (eq 21).
    Mbdf,
    /// Base energy dissipation path: drive `F_ext` to `+G qd_b` (eq 29, sign corrected).
    Bedp,
    /// LQR on the base state: drive `F_ext` to `u* = -W^-1 B^T P x_b` (eqs 35-38).
    Lqr,
}

impl Law {
    pub const ALL: [Law; 4] = [Law::None, Law::Mbdf, Law::Bedp, Law::Lqr];

    /// Lower-case name, as used in files, the CLI and the FMU's enumeration.
    pub fn name(self) -> &'static str {
        match self {
            Law::None => "none",
            Law::Mbdf => "mbdf",
            Law::Bedp => "bedp",
            Law::Lqr => "lqr",
        }
    }

    pub fn from_name(name: &str) -> Option<Law> {
        Law::ALL.into_iter().find(|l| l.name().eq_ignore_ascii_case(name))
    }

    /// 0..=3 in the order of [`Law::ALL`] (the FMU's and the C ABI's integer code).
    pub fn code(self) -> i32 {
        self as i32
    }

    pub fn from_code(code: i32) -> Option<Law> {
        usize::try_from(code).ok().and_then(|i| Law::ALL.get(i).copied())
    }
}

impl std::fmt::Display for Law {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Gains in fixed-size form, checked against the arm size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains<const NM: usize> {
    pub kp: f64,
    pub kd: f64,
    pub joint_damping: SVector<f64, NM>,
    pub energy_gain: Vector3<f64>,
    pub lqr_weight: f64,
}

impl<const NM: usize> Gains<NM> {
    pub fn new(params: &GainParams) -> Result<Self> {
        params.validate(NM)?;
        Ok(Gains {
            kp: params.kp,
            kd: params.kd,
            joint_damping: SVector::from_column_slice(&params.joint_damping),
            energy_gain: Vector3::from(params.energy_gain),
            lqr_weight: params.lqr_weight,
        })
    }
}

/// Guards of the redundancy resolution and the accuracy of the LQR's Riccati solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig {
    /// Smallest singular value of `J_m` (m) below which the arm is called singular.
    pub kinematic_floor: f64,
    /// Health of `H_bm S` relative to `||H_bm||` below which the reaction laws refuse to go on.
    pub relative_health_floor: f64,
    /// Directions of `H_bm S` weaker than this fraction of the strongest are dropped (arms of
    /// 4 or more links only; 0 keeps all `min(3, N_m - 2)`, the exact laws).
    pub relative_rank_cutoff: f64,
    /// Relative accuracy of the Riccati solution kept at every control step.
    pub riccati_tolerance: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig { kinematic_floor: 1e-3, relative_health_floor: 5e-3, relative_rank_cutoff: 0.0, riccati_tolerance: 1e-6 }
    }
}

/// Everything one control evaluation computed, for diagnostics, recording and outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput<const NM: usize> {
    /// Joint torques `tau`, N m.
    pub tau: SVector<f64, NM>,
    /// The free vector `xi` (rad/s^2).
    pub xi: SVector<f64, NM>,
    /// Redefined output acceleration `ydd = J_m^+ (xdd_r - Jdot qd) + S xi`.
    pub ydd: SVector<f64, NM>,
    /// Reference task acceleration `xdd_r` (eq 41).
    pub xdd_r: Vector2<f64>,
    /// Base reaction the law aims for (zero for MBDF; NONE aims for nothing and reports the reaction it leaves).
    pub target_reaction: Vector3<f64>,
    /// Reaction `H_bm ydd + C_b` that the null-space step shapes (eq 20).
    pub predicted_reaction: Vector3<f64>,
    /// Smallest kept singular value of `H_bm S`: the health figure of the redundancy resolution.
    pub health: f64,
    /// `health / ||H_bm||_F`, the dimensionless figure the floor applies to.
    pub relative_health: f64,
    /// Smallest singular value of `J_m`, m.
    pub jm_sigma_min: f64,
    /// Tip position and reference position, m.
    pub tip: Vector2<f64>,
    pub reference: Vector2<f64>,
    /// Base energy `E_b` at this state, J.
    pub base_energy: f64,
}

impl<const NM: usize> ControlOutput<NM> {
    pub(crate) fn zeros() -> Self {
        ControlOutput {
            tau: SVector::zeros(),
            xi: SVector::zeros(),
            ydd: SVector::zeros(),
            xdd_r: Vector2::zeros(),
            target_reaction: Vector3::zeros(),
            predicted_reaction: Vector3::zeros(),
            health: 0.0,
            relative_health: 0.0,
            jm_sigma_min: 0.0,
            tip: Vector2::zeros(),
            reference: Vector2::zeros(),
            base_energy: 0.0,
        }
    }

    /// Tracking error norm `|x - x_d|`, m.
    pub fn tracking_error(&self) -> f64 {
        (self.tip - self.reference).norm()
    }
}

/// One null-space law with its gains and state (the LQR's Riccati solution).
#[derive(Debug, Clone)]
pub struct Controller<const NM: usize> {
    law: Law,
    gains: Gains<NM>,
    config: ControllerConfig,
    stiffness: Matrix3<f64>,
    damping: Matrix3<f64>,
    regulator: Option<BaseRegulator>,
    output: ControlOutput<NM>,
}

impl<const NM: usize> Controller<NM> {
    pub fn new(model: &Model<NM>, law: Law, gains: &GainParams, config: ControllerConfig) -> Result<Self> {
        let gains = Gains::new(gains)?;
        if law != Law::None && reaction_rank(NM) == 0 {
            return Err(Error::InvalidParameter {
                name: "law".into(),
                reason: format!("{law} needs a redundant arm (more than 2 links), this one has {NM}"),
            });
        }
        if law == Law::Lqr && model.stiffness.iter().any(|k| *k <= 0.0) {
            return Err(Error::InvalidParameter {
                name: "base_stiffness".into(),
                reason: "the LQR law needs every base stiffness positive (Q must be positive definite)".into(),
            });
        }
        for (name, v) in [("kinematic_floor", config.kinematic_floor), ("relative_health_floor", config.relative_health_floor)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidParameter { name: name.into(), reason: format!("must be finite and non-negative, got {}", crate::error::g(v)) });
            }
        }
        if !(config.relative_rank_cutoff >= 0.0 && config.relative_rank_cutoff < 1.0) {
            return Err(Error::InvalidParameter { name: "relative_rank_cutoff".into(), reason: format!("must be in [0, 1), got {}", crate::error::g(config.relative_rank_cutoff)) });
        }
        if !(config.riccati_tolerance > 0.0 && config.riccati_tolerance < 1.0) {
            return Err(Error::InvalidParameter { name: "riccati_tolerance".into(), reason: "must be in (0, 1)".into() });
        }
        Ok(Controller {
            law,
            gains,
            config,
            stiffness: model.stiffness_matrix(),
            damping: model.damping_matrix(),
            regulator: None,
            output: ControlOutput::zeros(),
        })
    }

    pub fn law(&self) -> Law {
        self.law
    }

    pub fn gains(&self) -> &Gains<NM> {
        &self.gains
    }

    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The last evaluation's results.
    pub fn output(&self) -> &ControlOutput<NM> {
        &self.output
    }

    /// The LQR's Riccati bookkeeping (None before the first LQR evaluation or for other laws).
    pub fn riccati_stats(&self) -> Option<RiccatiStats> {
        self.regulator.as_ref().map(|r| r.stats)
    }

    /// The LQR's current Riccati solution.
    pub fn riccati_regulator(&self) -> Option<&BaseRegulator> {
        self.regulator.as_ref()
    }

    /// Torques for `state` tracking `reference` on the fixed mount (the paper's ground).
    /// Fills `data` with every dynamics term at `state`. `time` is only used to name the
    /// moment in an error.
    pub fn compute(&mut self, model: &Model<NM>, data: &mut Data<NM>, state: &State<NM>, reference: &TaskPoint, time: f64) -> Result<&ControlOutput<NM>> {
        self.compute_on(model, data, state, &Mount::FIXED, reference, time)
    }

    /// Torques for `state` on a measured `mount`, tracking `reference` given in the mount's
    /// frame (a worksite that moves with the station). The laws act on the base's deflection
    /// from the mount and its rate relative to it; the reported tip and reference are in the
    /// inertial frame.
    pub fn compute_on(&mut self, model: &Model<NM>, data: &mut Data<NM>, state: &State<NM>, mount: &Mount, reference: &TaskPoint, time: f64) -> Result<&ControlOutput<NM>> {
        // Checked first: a NaN would otherwise surface as a misleading kinematic singularity.
        if !state.is_finite() {
            return Err(Error::NonFinite { name: format!("state at t = {}", crate::error::g(time)) });
        }
        if !reference.is_finite() {
            return Err(Error::NonFinite { name: format!("reference at t = {}", crate::error::g(time)) });
        }
        if !mount.is_finite() {
            return Err(Error::NonFinite { name: format!("mount at t = {time}") });
        }
        let (position, velocity, acceleration) = mount.point_to_inertial(&reference.position, &reference.velocity, &reference.acceleration);
        let reference = &TaskPoint { position, velocity, acceleration };
        // The base's deflection from the mount and its rate, in the mount's axes: the frame
        // of the springs, where BEDP's G and the LQR's base model are diagonal.
        let (deflection, deflection_rate) = mount.deflection(state);
        compute_all_terms(model, data, state);
        let g = &self.gains;
        let xdd_r = reference.acceleration + (reference.velocity - data.tip_velocity) * g.kd + (reference.position - data.tip) * g.kp;

        let arm = ArmPseudoInverse::new(&data.j_m, self.config.kinematic_floor).ok_or_else(|| Error::KinematicSingularity {
            time,
            sigma_min: ArmPseudoInverse::new(&data.j_m, 0.0).map_or(0.0, |a| a.sigma_min),
        })?;
        let s = &arm.projector;
        let a = arm.pinv * (xdd_r - data.jdot_qd);
        let reaction = ReactionPseudoInverse::truncated(&(data.h_bm * s), self.config.relative_rank_cutoff);
        let h_bm_norm = data.h_bm.norm();
        let relative_health = if h_bm_norm > 0.0 { reaction.health / h_bm_norm } else { 0.0 };
        let unshaped = data.h_bm * a + data.c_b;

        let target = match self.law {
            Law::None => unshaped,
            Law::Mbdf => Vector3::zeros(),
            Law::Bedp => mount.to_inertial(&g.energy_gain.component_mul(&deflection_rate)),
            Law::Lqr => {
                let h_b = mount.matrix_to_mount_axes(&data.h_b);
                let reg = match &mut self.regulator {
                    Some(reg) => {
                        reg.update(&h_b)?;
                        reg
                    }
                    slot @ None => slot.insert(BaseRegulator::new(&h_b, &self.stiffness, &self.damping, g.lqr_weight, self.config.riccati_tolerance)?),
                };
                mount.to_inertial(&reg.desired_reaction(&deflection, &deflection_rate))
            }
        };
        let xi = if self.law == Law::None {
            SVector::zeros()
        } else {
            if !(relative_health >= self.config.relative_health_floor) {
                return Err(Error::RedundancySingular { time, health: reaction.health, floor: self.config.relative_health_floor * h_bm_norm });
            }
            reaction.pinv * (target - unshaped)
        };
        let ydd = a + s * xi;

        // Output redefinition: eliminate qdd_b from the plant with qdd_m = ydd - Gamma qdd_b.
        let gamma: SMatrix<f64, NM, 3> = arm.pinv * data.j_b;
        let coupled = data.h_b - data.h_bm * gamma;
        let coupled_inv = coupled.try_inverse().ok_or_else(|| Error::Diverged { time, cause: "H_b - H_bm Gamma is singular".into() })?;
        let m: SMatrix<f64, NM, 3> = (data.h_bm.transpose() - data.h_m * gamma) * coupled_inv;
        let base_load = model.base_spring_force(state, mount) + data.c_b;
        let tau = (data.h_m - m * data.h_bm) * ydd - m * base_load + data.c_m - g.joint_damping.component_mul(&state.qd.arm);

        self.output = ControlOutput {
            tau,
            xi,
            ydd,
            xdd_r,
            target_reaction: target,
            predicted_reaction: data.h_bm * ydd + data.c_b,
            health: reaction.health,
            relative_health,
            jm_sigma_min: arm.sigma_min,
            tip: data.tip,
            reference: reference.position,
            base_energy: base_energy(model, data, state, mount),
        };
        if !self.output.tau.iter().all(|v| v.is_finite()) {
            return Err(Error::Diverged { time, cause: "non-finite joint torque".into() });
        }
        Ok(&self.output)
    }
}

/// Plain-number export/import of the evolving part of [`ControlOutput`] and [`Controller`]
/// (the last output and the LQR's Riccati solution), for saved simulation states.
impl<const NM: usize> ControlOutput<NM> {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        for v in [self.tau.as_slice(), self.xi.as_slice(), self.ydd.as_slice()] {
            out.put_all(v);
        }
        for v in [self.xdd_r.as_slice(), self.target_reaction.as_slice(), self.predicted_reaction.as_slice()] {
            out.put_all(v);
        }
        out.put_all(&[self.health, self.relative_health, self.jm_sigma_min]);
        out.put_all(self.tip.as_slice());
        out.put_all(self.reference.as_slice());
        out.put(self.base_energy);
    }

    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        input.take_into(self.tau.as_mut_slice())?;
        input.take_into(self.xi.as_mut_slice())?;
        input.take_into(self.ydd.as_mut_slice())?;
        input.take_into(self.xdd_r.as_mut_slice())?;
        input.take_into(self.target_reaction.as_mut_slice())?;
        input.take_into(self.predicted_reaction.as_mut_slice())?;
        self.health = input.take()?;
        self.relative_health = input.take()?;
        self.jm_sigma_min = input.take()?;
        input.take_into(self.tip.as_mut_slice())?;
        input.take_into(self.reference.as_mut_slice())?;
        self.base_energy = input.take()?;
        Ok(())
    }
}

impl<const NM: usize> Controller<NM> {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        self.output.export_plain(out);
        out.put_bool(self.regulator.is_some());
        if let Some(reg) = &self.regulator {
            reg.export_plain(out);
        }
    }

    /// Restores what [`Controller::export_plain`] wrote into a controller built with the same law and gains.
    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        self.output.import_plain(input)?;
        self.regulator = if input.take_bool()? { Some(BaseRegulator::import_plain(input)?) } else { None };
        Ok(())
    }
}
