//! The controller: resolved-acceleration tracking with output redefinition (paper eqs
//! 39-43, with the scenario's sign correction) and the null-space laws for the free vector
//! `xi`: the paper's NONE, MBDF (eq 21), BEDP (eq 29) and LQR (eqs 30-38), which each name a
//! base reaction for `[H_bm S]^+` to produce, and COUPLED (beyond the paper), which picks
//! the null-space acceleration itself from an LQR on the whole closed loop.
//!
//! The controller measures `q`, `qd` (base deflection and its rate included) but never the
//! base acceleration: output redefinition `ydd = qdd_m + Gamma qdd_b` removes it.
//!
//! Layout: [`registry`] lists the laws (names, codes, styles, gains); one module per law
//! holds its gains, its state and its step; this module holds what every law shares.

mod bedp;
pub mod coupled;
mod lqr;
mod mbdf;
mod none;
pub mod registry;

use nalgebra::{SMatrix, SVector};

use crate::error::{Error, Result};
use crate::multibody::{base_energy, DataOf, MountFrame, Multibody, TaskFrame, State};
use crate::params::GainParams;
use crate::linalg::redundancy::{reaction_rank, ArmPseudoInverse, ReactionPseudoInverse};
use crate::linalg::care::RiccatiStats;

pub use coupled::{Coupled, CoupledGains, CoupledSystem};
pub use lqr::{BaseRegulator, BaseRegulator3, BaseRegulator6};
pub use registry::{Law, LawInfo, PlotStyle};

/// Desired tip position, velocity and acceleration at one time (m, m/s, m/s^2): what the
/// controller tracks (a [`crate::sim::trajectory::Trajectory`] makes them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskPoint<const NT: usize = 2> {
    pub position: SVector<f64, NT>,
    pub velocity: SVector<f64, NT>,
    pub acceleration: SVector<f64, NT>,
}

impl<const NT: usize> TaskPoint<NT> {
    /// A point held still.
    pub fn at_rest(position: SVector<f64, NT>) -> Self {
        TaskPoint { position, velocity: SVector::zeros(), acceleration: SVector::zeros() }
    }

    pub fn is_finite(&self) -> bool {
        self.position.iter().chain(self.velocity.iter()).chain(self.acceleration.iter()).all(|v| v.is_finite())
    }
}

/// The task-space gains every law uses, in fixed-size form, checked against the arm size.
/// Each law's own gains live with the law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains<const NM: usize> {
    pub kp: f64,
    pub kd: f64,
    pub joint_damping: SVector<f64, NM>,
}

impl<const NM: usize> Gains<NM> {
    /// Checks `params` for an arm of `NM` joints on a base of `base_coordinates`.
    pub fn new(params: &GainParams, base_coordinates: usize) -> Result<Self> {
        params.validate(NM, base_coordinates)?;
        Ok(Gains { kp: params.kp, kd: params.kd, joint_damping: SVector::from_column_slice(&params.joint_damping) })
    }
}

/// Guards of the redundancy resolution and the accuracy of the Riccati solutions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig {
    /// Smallest singular value of `J_m` (m) below which the arm is called singular.
    pub kinematic_floor: f64,
    /// Health of `H_bm S` relative to `||H_bm||` below which the reaction laws refuse to go on.
    pub relative_health_floor: f64,
    /// Directions of `H_bm S` weaker than this fraction of the strongest are dropped (arms of
    /// 4 or more links only; 0 keeps all `min(3, N_m - 2)`, the exact laws).
    pub relative_rank_cutoff: f64,
    /// Relative accuracy of the Riccati solution kept at every update (LQR and COUPLED).
    pub riccati_tolerance: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig { kinematic_floor: 1e-3, relative_health_floor: 5e-3, relative_rank_cutoff: 0.0, riccati_tolerance: 1e-6 }
    }
}

/// Everything one control evaluation computed, for diagnostics, recording and outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput<const NB: usize, const NT: usize, const NM: usize> {
    /// Joint torques `tau`, N m.
    pub tau: SVector<f64, NM>,
    /// The free vector `xi` (rad/s^2).
    pub xi: SVector<f64, NM>,
    /// Redefined output acceleration `ydd = J_m^+ (xdd_r - Jdot qd) + S xi`.
    pub ydd: SVector<f64, NM>,
    /// Reference task acceleration `xdd_r` (eq 41).
    pub xdd_r: SVector<f64, NT>,
    /// Base reaction the law aims for (zero for MBDF). NONE and COUPLED aim for none and
    /// report the reaction they produce.
    pub target_reaction: SVector<f64, NB>,
    /// Reaction `H_bm ydd + C_b` that the null-space step shapes (eq 20).
    pub predicted_reaction: SVector<f64, NB>,
    /// Smallest kept singular value of `H_bm S`: the health figure of the redundancy resolution.
    pub health: f64,
    /// `health / ||H_bm||_F`, the dimensionless figure the floor applies to.
    pub relative_health: f64,
    /// Smallest singular value of `J_m`, m.
    pub jm_sigma_min: f64,
    /// Tip position and reference position, m.
    pub tip: SVector<f64, NT>,
    pub reference: SVector<f64, NT>,
    /// Base energy `E_b` at this state, J.
    pub base_energy: f64,
}

impl<const NB: usize, const NT: usize, const NM: usize> ControlOutput<NB, NT, NM> {
    pub(crate) fn zeros() -> Self {
        ControlOutput {
            tau: SVector::zeros(),
            xi: SVector::zeros(),
            ydd: SVector::zeros(),
            xdd_r: SVector::zeros(),
            target_reaction: SVector::zeros(),
            predicted_reaction: SVector::zeros(),
            health: 0.0,
            relative_health: 0.0,
            jm_sigma_min: 0.0,
            tip: SVector::zeros(),
            reference: SVector::zeros(),
            base_energy: 0.0,
        }
    }

    /// Tracking error norm `|x - x_d|`, m.
    pub fn tracking_error(&self) -> f64 {
        (self.tip - self.reference).norm()
    }
}

/// What the laws see of one evaluation: the state, the dynamics terms at it (in `data`) and
/// the task-space step every law shares.
pub(crate) struct Evaluation<'a, M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> {
    pub model: &'a M,
    pub data: &'a DataOf<M, NB, NT, NM>,
    pub state: &'a State<NB, NM>,
    /// The springs' far end, measured.
    pub mount: &'a M::Mount,
    /// The base's deflection from the mount and its rate, in the mount's axes (the springs'
    /// frame, where BEDP's `G` and the LQR's base model are diagonal).
    pub deflection: SVector<f64, NB>,
    pub deflection_rate: SVector<f64, NB>,
    /// The reference in the inertial frame.
    pub reference: &'a TaskPoint<NT>,
    /// The reference as given, in the mount's frame.
    pub local_reference: &'a TaskPoint<NT>,
    pub time: f64,
    pub gains: &'a Gains<NM>,
    pub arm: &'a ArmPseudoInverse<NT, NM>,
    /// Reference task acceleration `xdd_r`.
    pub xdd_r: SVector<f64, NT>,
    /// `J_m^+ (xdd_r - Jdot qd)`, the task part of `ydd`.
    pub task_acceleration: SVector<f64, NM>,
}

/// The task-space step every law shares, from `data` filled at the state: the reference task
/// acceleration `xdd_r` (eq 41), `J_m^+` with `S`, and `a = J_m^+ (xdd_r - Jdot qd)`.
pub(crate) fn task_step<K, const NB: usize, const NT: usize, const NM: usize>(data: &crate::multibody::Data<K, NB, NT, NM>, reference: &TaskPoint<NT>, g: &Gains<NM>, kinematic_floor: f64, time: f64) -> Result<(SVector<f64, NT>, ArmPseudoInverse<NT, NM>, SVector<f64, NM>)> {
    let xdd_r = reference.acceleration + (reference.velocity - data.tip_velocity) * g.kd + (reference.position - data.tip) * g.kp;
    let arm = ArmPseudoInverse::new(&data.j_m, kinematic_floor)
        .ok_or_else(|| Error::KinematicSingularity { time, sigma_min: ArmPseudoInverse::new(&data.j_m, 0.0).map_or(0.0, |a| a.sigma_min) })?;
    let a = arm.pinv * (xdd_r - data.jdot_qd);
    Ok((xdd_r, arm, a))
}

/// How a law acts on the null space.
pub(crate) enum Action<const NB: usize, const NM: usize> {
    /// Leave it alone: `xi = 0`.
    Nothing,
    /// Make the base reaction `H_bm ydd + C_b` this one, given in the mount's axes (a
    /// generalized force on the deflection; least squares there, through `[H_bm S]^+` in
    /// those axes, so that the solution does not depend on where the mount stands).
    Reaction(SVector<f64, NB>),
    /// This null-space acceleration `xi` (already in the null space of `J_m`).
    NullSpace(SVector<f64, NM>),
}

/// Each law's gains and state (one per controller: the variants' sizes do not matter; COUPLED's
/// kilobytes are boxed so that the others stay small).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum LawState<const NB: usize, const NT: usize, const NM: usize> {
    None,
    Mbdf,
    Bedp(bedp::Bedp<NB>),
    Lqr(lqr::Lqr<NB>),
    Coupled(Box<Coupled<NB, NT, NM>>),
}

impl<const NB: usize, const NT: usize, const NM: usize> LawState<NB, NT, NM> {
    fn new<M: Multibody<NB, NT, NM>>(law: Law, model: &M, gains: &GainParams, config: &ControllerConfig) -> Result<Self> {
        Ok(match law {
            Law::None => LawState::None,
            Law::Mbdf => LawState::Mbdf,
            Law::Bedp => LawState::Bedp(bedp::Bedp::new(gains)?),
            Law::Lqr => LawState::Lqr(lqr::Lqr::new(model, gains, config)?),
            Law::Coupled => LawState::Coupled(Box::new(Coupled::new(model, gains, config)?)),
        })
    }

    /// Whether the law answers with a base reaction (and so needs `[H_bm S]^+`).
    fn acts_through_reaction(&self) -> bool {
        matches!(self, LawState::Mbdf | LawState::Bedp(_) | LawState::Lqr(_))
    }

    fn act<M: Multibody<NB, NT, NM>>(&mut self, e: &Evaluation<M, NB, NT, NM>) -> Result<Action<NB, NM>> {
        Ok(match self {
            LawState::None => Action::Nothing,
            LawState::Mbdf => Action::Reaction(mbdf::target()),
            LawState::Bedp(law) => Action::Reaction(law.target(&e.deflection_rate)),
            LawState::Lqr(law) => {
                let h_b = e.mount.matrix_to_mount_axes(&e.state.q.base, &e.data.h_b);
                Action::Reaction(law.target(&h_b, &e.deflection, &e.deflection_rate)?)
            }
            LawState::Coupled(law) => Action::NullSpace(law.xi(e)?),
        })
    }
}

/// One null-space law with its gains and state, and the tracking controller around it.
#[derive(Debug, Clone)]
pub struct Controller<const NB: usize, const NT: usize, const NM: usize> {
    law: Law,
    gains: Gains<NM>,
    config: ControllerConfig,
    state: LawState<NB, NT, NM>,
    output: ControlOutput<NB, NT, NM>,
}

/// The controller of the planar system (arm of `NM` links).
pub type PlanarController<const NM: usize> = Controller<3, 2, NM>;

impl<const NB: usize, const NT: usize, const NM: usize> Controller<NB, NT, NM> {
    pub fn new<M: Multibody<NB, NT, NM>>(model: &M, law: Law, gains: &GainParams, config: ControllerConfig) -> Result<Self> {
        let task_gains = Gains::new(gains, NB)?;
        if law != Law::None && reaction_rank(NB, NT, NM) == 0 {
            let joints = if NT == 2 { "links" } else { "joints" };
            return Err(Error::InvalidParameter {
                name: "law".into(),
                reason: format!("{law} needs a redundant arm (more than {NT} {joints}), this one has {NM}"),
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
        let state = LawState::new(law, model, gains, &config)?;
        Ok(Controller { law, gains: task_gains, config, state, output: ControlOutput::zeros() })
    }

    pub fn law(&self) -> Law {
        self.law
    }

    /// The task-space gains (each law's own gains live with the law).
    pub fn gains(&self) -> &Gains<NM> {
        &self.gains
    }

    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The last evaluation's results.
    pub fn output(&self) -> &ControlOutput<NB, NT, NM> {
        &self.output
    }

    /// The LQR's Riccati bookkeeping (None before the first LQR evaluation or for other laws).
    pub fn riccati_stats(&self) -> Option<RiccatiStats> {
        match &self.state {
            LawState::Lqr(law) => law.stats(),
            LawState::Coupled(law) => law.riccati_stats(),
            _ => None,
        }
    }

    /// The LQR's current Riccati solution on a planar base.
    pub fn riccati_regulator(&self) -> Option<&BaseRegulator3> {
        match &self.state {
            LawState::Lqr(law) => law.regulator(),
            _ => None,
        }
    }

    /// The LQR's current Riccati solution on a spatial base.
    pub fn spatial_riccati_regulator(&self) -> Option<&BaseRegulator6> {
        match &self.state {
            LawState::Lqr(law) => law.spatial_regulator(),
            _ => None,
        }
    }

    /// The LQR's two regulators on a spatial base kept in its plane (in-plane, out-of-plane).
    pub fn split_riccati_regulators(&self) -> Option<&[BaseRegulator3; 2]> {
        match &self.state {
            LawState::Lqr(law) => law.split_regulators(),
            _ => None,
        }
    }

    /// The coupled law's state (linearisation, Riccati solution, null-space basis).
    pub fn coupled(&self) -> Option<&Coupled<NB, NT, NM>> {
        match &self.state {
            LawState::Coupled(law) => Some(law),
            _ => None,
        }
    }

    /// Torques for `state` tracking `reference` on the fixed mount (the paper's ground).
    /// Fills `data` with every dynamics term at `state`. `time` names the moment in an error
    /// and schedules the coupled law's re-linearisation.
    pub fn compute<M: Multibody<NB, NT, NM>>(&mut self, model: &M, data: &mut DataOf<M, NB, NT, NM>, state: &State<NB, NM>, reference: &TaskPoint<NT>, time: f64) -> Result<&ControlOutput<NB, NT, NM>> {
        self.compute_on(model, data, state, &M::Mount::FIXED, reference, time)
    }

    /// Torques for `state` on a measured `mount`, tracking `reference` given in the mount's
    /// frame (a worksite that moves with the station). The laws act on the base's deflection
    /// from the mount and its rate relative to it; the reported tip and reference are in the
    /// inertial frame.
    pub fn compute_on<M: Multibody<NB, NT, NM>>(&mut self, model: &M, data: &mut DataOf<M, NB, NT, NM>, state: &State<NB, NM>, mount: &M::Mount, reference: &TaskPoint<NT>, time: f64) -> Result<&ControlOutput<NB, NT, NM>> {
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
        model.check_mount(mount)?;
        let local_reference = reference;
        let (position, velocity, acceleration) = mount.point_to_inertial(&model.task_rows(), &reference.position, &reference.velocity, &reference.acceleration);
        let reference = &TaskPoint { position, velocity, acceleration };
        // The base's deflection from the mount and its rate, in the mount's axes: the frame
        // of the springs, where BEDP's G and the LQR's base model are diagonal.
        let (deflection, deflection_rate) = mount.deflection(state);
        model.compute_all_terms(data, state);
        let g = &self.gains;
        let (xdd_r, arm, a) = task_step(data, reference, g, self.config.kinematic_floor, time)?;
        let s = &arm.projector;
        // The laws that shape the reaction invert H_bm S, posed in the mount's axes (on the
        // deflection: `J_d^-T H_bm`, the identity on the fixed mount); the others only report
        // its health.
        let h_bm = mount.rows_to_mount_axes(&state.q.base, &data.h_bm);
        let h_bm_s = h_bm * s;
        let (rank, cutoff) = (reaction_rank(NB, NT, NM), self.config.relative_rank_cutoff);
        let reaction = if self.state.acts_through_reaction() {
            let basis = if M::COMPACT_HEALTH_EIGENVALUES { ReactionPseudoInverse::through_null_basis(&h_bm, &data.j_m, s, rank, cutoff) } else { None };
            basis.unwrap_or_else(|| ReactionPseudoInverse::truncated(&h_bm_s, rank, cutoff))
        } else if M::COMPACT_HEALTH_EIGENVALUES {
            ReactionPseudoInverse::health_only_compact(&h_bm_s, rank, cutoff)
        } else {
            ReactionPseudoInverse::health_only(&h_bm_s, rank, cutoff)
        };
        let h_bm_norm = h_bm.norm();
        let relative_health = if h_bm_norm > 0.0 { reaction.health / h_bm_norm } else { 0.0 };

        let evaluation = Evaluation { model, data, state, mount, deflection, deflection_rate, reference, local_reference, time, gains: g, arm: &arm, xdd_r, task_acceleration: a };
        let (xi, target) = match self.state.act(&evaluation)? {
            Action::Nothing => (SVector::zeros(), None),
            Action::Reaction(target) => {
                if relative_health.is_nan() || relative_health < self.config.relative_health_floor {
                    return Err(Error::RedundancySingular { time, health: reaction.health, floor: self.config.relative_health_floor * h_bm_norm });
                }
                // The reaction `H_bm ydd + C_b` as the deflection's coordinates have it,
                // `J_d^-T (F - (H_b - H_bm Gamma) g)`, `g = J_d^-1 Jdot_d qd_b` (their velocity
                // terms gain `H_b g`, their `Jdot qd` `J_b g`, so `ydd` loses `Gamma g`), so that
                // a mount turned and held still changes nothing.
                let mut load = data.h_bm * a + data.c_b;
                if let Some(g) = mount.chart_curvature(&state.q.base, &state.qd.base) {
                    load -= (data.h_b - data.h_bm * (arm.pinv * data.j_b)) * g;
                }
                let unshaped = mount.rows_to_mount_axes(&state.q.base, &load);
                (reaction.pinv * (target - unshaped), Some(mount.to_inertial(&state.q.base, &target)))
            }
            Action::NullSpace(xi) => (xi, None),
        };
        let ydd = a + s * xi;
        let predicted_reaction = data.h_bm * ydd + data.c_b;

        // Output redefinition: eliminate qdd_b from the plant with qdd_m = ydd - Gamma qdd_b.
        let gamma: SMatrix<f64, NM, NB> = arm.pinv * data.j_b;
        let coupled = data.h_b - data.h_bm * gamma;
        let coupled_inv = coupled.try_inverse().ok_or_else(|| Error::Diverged { time, cause: "H_b - H_bm Gamma is singular".into() })?;
        let m: SMatrix<f64, NM, NB> = (data.h_bm.transpose() - data.h_m * gamma) * coupled_inv;
        let base_load = model.base_spring_force(state, mount) + data.c_b;
        let tau = (data.h_m - m * data.h_bm) * ydd - m * base_load + data.c_m - g.joint_damping.component_mul(&state.qd.arm);

        self.output = ControlOutput {
            tau,
            xi,
            ydd,
            xdd_r,
            target_reaction: target.unwrap_or(predicted_reaction),
            predicted_reaction,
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
/// (the last output and the law's state), for saved simulation states.
impl<const NB: usize, const NT: usize, const NM: usize> ControlOutput<NB, NT, NM> {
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

impl<const NB: usize, const NT: usize, const NM: usize> Controller<NB, NT, NM> {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        self.output.export_plain(out);
        match &self.state {
            LawState::None | LawState::Mbdf | LawState::Bedp(_) => {}
            LawState::Lqr(law) => law.export_plain(out),
            LawState::Coupled(law) => law.export_plain(out),
        }
    }

    /// Restores what [`Controller::export_plain`] wrote into a controller built with the same law and gains.
    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        self.output.import_plain(input)?;
        match &mut self.state {
            LawState::None | LawState::Mbdf | LawState::Bedp(_) => Ok(()),
            LawState::Lqr(law) => law.import_plain(input),
            LawState::Coupled(law) => law.import_plain(input),
        }
    }
}

/// The stiffness check the two Riccati laws share: `Q` weighs `K_b`, so it must be positive definite.
pub(crate) fn require_positive_stiffness<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, law: Law) -> Result<()> {
    if !model.stiffness_is_positive_definite() {
        return Err(Error::InvalidParameter {
            name: "base_stiffness".into(),
            reason: format!("the {} law needs a positive definite base stiffness (Q must be positive definite)", law.info().label),
        });
    }
    Ok(())
}
