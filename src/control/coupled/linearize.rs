//! The whole closed loop (plant, output-redefinition torque, task PD, `D_mc`) linearised at
//! one state with the reference held, analytically: `d qdd = A21 dq + A22 dqd + B_q u`
//! with `xi = N u`, then in the coordinates `z = (q_b, e, phi, qd_b, edot, phidot)`.
//!
//! At `u = 0` the loop's acceleration has a closed form. With `a = J_m^+ (xdd_r - Jdot qd)`,
//! `Gamma = J_m^+ J_b`, `H_c = H_b - H_bm Gamma`, `F_b = K_b q_b + D_b qd_b + C_b` and
//! `h = H_c^-1 (H_bm a + F_b)`, eliminating `qdd_b` from the plant under the torque of
//! [`super::super::Controller::compute`] gives
//! `qdd = [-h; a + Gamma h] + H^-1 [0; -D_mc qd_m]`, and `u` enters through `ydd = a + N u`:
//! `B_q = [-H_c^-1 H_bm N; N + Gamma H_c^-1 H_bm N]`. Its derivative along each coordinate
//! direction comes from the product rule over the tangents of `H`, `C`, `J`, `Jdot qd` and
//! the tip (the model's [`Multibody::terms_tangent`](crate::multibody::Multibody::terms_tangent)) and `d J^+ = dJ^T G^-1 - J^+ dG G^-1`, `G = J_m J_m^T`.
//! No finite differences. On a moving mount the springs act on the deflection from it in the
//! mount's axes, so their stiffness and damping enter as the base coordinates feel them
//! (`J_d^T K_b J_d`, [`Multibody::springs_in_inertial_axes`](crate::multibody::Multibody::springs_in_inertial_axes):
//! `R K_b R^T` in the plane), and the mount itself, held over a step, is a constant of the
//! linearisation. That is exact where the deflection is affine in `q_b`; on a mount that
//! curves the chart (a turned 6-DoF mount) the law hands this module the loop as seen from
//! the mount instead, on the fixed mount (`Coupled::seen_from_the_mount`).

use nalgebra::{SMatrix, SVector};

use super::{CoupledGains, CoupledSystem, MAX_U, MAX_Z};
use crate::control::{task_step, ControllerConfig, Evaluation, Gains};
use crate::error::{Error, Result};
use crate::multibody::{Coordinates, DataOf, MassMatrixSolver, MountFrame, Multibody, State, TermsTangent};
use crate::params::GainParams;
use crate::control::TaskPoint;

/// A `(NB + NM)`-square matrix as its base/arm blocks (`NB + NM` has no type of its own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QBlocks<const NB: usize, const NM: usize> {
    pub bb: SMatrix<f64, NB, NB>,
    pub bm: SMatrix<f64, NB, NM>,
    pub mb: SMatrix<f64, NM, NB>,
    pub mm: SMatrix<f64, NM, NM>,
}

impl<const NB: usize, const NM: usize> QBlocks<NB, NM> {
    pub fn zeros() -> Self {
        QBlocks { bb: SMatrix::zeros(), bm: SMatrix::zeros(), mb: SMatrix::zeros(), mm: SMatrix::zeros() }
    }

    fn set_column(&mut self, j: usize, c: &Coordinates<NB, NM>) {
        if j < NB {
            self.bb.set_column(j, &c.base);
            self.mb.set_column(j, &c.arm);
        } else {
            self.bm.set_column(j - NB, &c.base);
            self.mm.set_column(j - NB, &c.arm);
        }
    }

    pub fn mul(&self, o: &Self) -> Self {
        QBlocks { bb: self.bb * o.bb + self.bm * o.mb, bm: self.bb * o.bm + self.bm * o.mm, mb: self.mb * o.bb + self.mm * o.mb, mm: self.mb * o.bm + self.mm * o.mm }
    }

    /// Entry `(r, c)` of the whole matrix.
    pub fn get(&self, r: usize, c: usize) -> f64 {
        match (r < NB, c < NB) {
            (true, true) => self.bb[(r, c)],
            (true, false) => self.bm[(r, c - NB)],
            (false, true) => self.mb[(r - NB, c)],
            (false, false) => self.mm[(r - NB, c - NB)],
        }
    }

    fn write_into(&self, out: &mut SMatrix<f64, MAX_Z, MAX_Z>, row: usize, col: usize) {
        for r in 0..NB + NM {
            for c in 0..NB + NM {
                out[(row + r, col + c)] = self.get(r, c);
            }
        }
    }
}

/// The closed loop's Jacobians at one state in the joint coordinates `(q, qd)`:
/// `d qdd = a21 dq + a22 dqd + b (u padded to NM entries, the first NM - NT used)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLinearization<const NB: usize, const NM: usize> {
    pub a21: QBlocks<NB, NM>,
    pub a22: QBlocks<NB, NM>,
    /// `B_q`: base rows and arm rows, one column per basis vector.
    pub b_base: SMatrix<f64, NB, NM>,
    pub b_arm: SMatrix<f64, NM, NM>,
    /// The closed loop's acceleration at `u = 0`.
    pub qdd: Coordinates<NB, NM>,
}

/// The closed loop at `u = 0` linearised at the evaluation's state. `basis` holds the
/// null-space basis `N` in its first `NM - NT` columns, zeros after.
pub(crate) fn joint_linearization<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(e: &Evaluation<M, NB, NT, NM>, basis: &SMatrix<f64, NM, NM>) -> Result<JointLinearization<NB, NM>> {
    let (model, data, state) = (e.model, e.data, e.state);
    let singular = || Error::Diverged { time: e.time, cause: "H_b - H_bm Gamma is singular".into() };
    let jp = e.arm.pinv;
    let gram_inv = jp.transpose() * jp; // (J_m J_m^T)^-1, since J_m^+ = J_m^T (J_m J_m^T)^-1
    let r = e.xdd_r - data.jdot_qd;
    let a = e.task_acceleration;
    let gamma = jp * data.j_b;
    let hc_inv = (data.h_b - data.h_bm * gamma).try_inverse().ok_or_else(singular)?;
    let f_b = model.base_spring_force(state, e.mount) + data.c_b;
    let (stiffness, damping_b) = model.springs_in_inertial_axes(state, e.mount);
    let h = hc_inv * (data.h_bm * a + f_b);
    let mass = M::MassFactor::factor(data)?;
    let damping = |qd_arm: &SVector<f64, NM>| -e.gains.joint_damping.component_mul(qd_arm);
    let y = mass.solve(&Coordinates { base: SVector::zeros(), arm: damping(&state.qd.arm) });
    let cache = model.tangent_cache(data);

    // The loop's acceleration moved along (dq, dqd), from the terms' tangent `t` that way.
    let tangent = |t: &TermsTangent<NB, NT, NM>, dq: &Coordinates<NB, NM>, dqd: &Coordinates<NB, NM>| -> Coordinates<NB, NM> {
        let d_gram = t.j_m * data.j_m.transpose() + data.j_m * t.j_m.transpose();
        let d_jp = t.j_m.transpose() * gram_inv - jp * d_gram * gram_inv;
        let d_r = -(t.tip_velocity * e.gains.kd) - t.tip * e.gains.kp - t.jdot_qd;
        let d_a = d_jp * r + jp * d_r;
        let d_gamma = d_jp * data.j_b + jp * t.j_b;
        let d_hc = t.h_b - t.h_bm * gamma - data.h_bm * d_gamma;
        let d_f_b = stiffness * dq.base + damping_b * dqd.base + t.c_b;
        let d_h = hc_inv * (t.h_bm * a + data.h_bm * d_a + d_f_b - d_hc * h);
        // y = H^-1 [0; -D_mc qd_m]: dy = H^-1 ([0; -D_mc dqd_m] - dH y).
        let dh_y = Coordinates { base: t.h_b * y.base + t.h_bm * y.arm, arm: t.h_bm.transpose() * y.base + t.h_m * y.arm };
        let d_y = mass.solve(&Coordinates { base: -dh_y.base, arm: damping(&dqd.arm) - dh_y.arm });
        Coordinates { base: d_y.base - d_h, arm: d_a + d_gamma * h + gamma * d_h + d_y.arm }
    };

    let qdd = Coordinates { base: y.base - h, arm: a + gamma * h + y.arm };
    let mut out = JointLinearization { a21: QBlocks::zeros(), a22: QBlocks::zeros(), b_base: SMatrix::zeros(), b_arm: SMatrix::zeros(), qdd };
    let zero = Coordinates::<NB, NM>::zeros();
    for j in 0..NB + NM {
        let unit = Coordinates::unit(j);
        out.a21.set_column(j, &tangent(&model.coordinate_tangent(data, &cache, &state.qd, j), &unit, &zero));
        out.a22.set_column(j, &tangent(&model.rate_tangent(data, &cache, &state.qd, j), &zero, &unit));
    }
    let reaction = hc_inv * data.h_bm * basis;
    out.b_base = -reaction;
    out.b_arm = basis + gamma * reaction;
    Ok(out)
}

/// [`joint_linearization`] and the change of coordinates [`task_coordinates`] at `state`
/// tracking `reference`, for analysis and tests: fills `data` with the terms at `state`.
/// `basis` as in [`joint_linearization`].
pub fn closed_loop_jacobians<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(
    model: &M,
    data: &mut DataOf<M, NB, NT, NM>,
    state: &State<NB, NM>,
    reference: &TaskPoint<NT>,
    gains: &GainParams,
    basis: &SMatrix<f64, NM, NM>,
) -> Result<(JointLinearization<NB, NM>, QBlocks<NB, NM>, QBlocks<NB, NM>)> {
    let task_gains = Gains::new(gains, NB)?;
    model.compute_all_terms(data, state);
    let (xdd_r, arm, a) = task_step(data, reference, &task_gains, ControllerConfig::default().kinematic_floor, 0.0)?;
    let mount = M::Mount::FIXED;
    let (deflection, deflection_rate) = mount.deflection(state);
    let e = Evaluation { model, data, state, mount: &mount, deflection, deflection_rate, reference, local_reference: reference, time: 0.0, gains: &task_gains, arm: &arm, xdd_r, task_acceleration: a };
    let (t, t_inv) = task_coordinates(&e, basis);
    Ok((joint_linearization(&e, basis)?, t, t_inv))
}

/// The change of coordinates `z_q = Tq q`, `Tq = [[I, 0], [J_b, J_m], [0, N^T]]` (so
/// `z_q = (q_b, e, phi)` to first order), and its inverse `[[I, 0], [-Gamma, [J_m^+ N]]]`.
pub(crate) fn task_coordinates<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(e: &Evaluation<M, NB, NT, NM>, basis: &SMatrix<f64, NM, NM>) -> (QBlocks<NB, NM>, QBlocks<NB, NM>) {
    let mut forward = QBlocks::zeros();
    forward.bb = SMatrix::identity();
    let mut inverse = forward;
    for c in 0..NB {
        for r in 0..NT {
            forward.mb[(r, c)] = e.data.j_b[(r, c)];
        }
    }
    for c in 0..NM {
        for r in 0..NT {
            forward.mm[(r, c)] = e.data.j_m[(r, c)];
        }
        for k in 0..NM - NT {
            forward.mm[(NT + k, c)] = basis[(c, k)];
        }
    }
    inverse.mb = -(e.arm.pinv * e.data.j_b);
    for r in 0..NM {
        for c in 0..NT {
            inverse.mm[(r, c)] = e.arm.pinv[(r, c)];
        }
        for k in 0..NM - NT {
            inverse.mm[(r, NT + k)] = basis[(r, k)];
        }
    }
    (forward, inverse)
}

/// The Riccati problem of the coupled law at the evaluation's state: `A_z = T A T^-1`,
/// `B_z = T B`, `T = blockdiag(Tq, Tq)`, `Q = blockdiag(K_b, 0, q_phi I, H_b, 0, q_phidot I)`,
/// `R = r I`, and the drift `c` that makes `zdot = A_z z + B_z u + c` exact at `z` (the
/// evaluation's coordinates).
pub(crate) fn coupled_system<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(e: &Evaluation<M, NB, NT, NM>, basis: &SMatrix<f64, NM, NM>, gains: &CoupledGains, z: &SVector<f64, MAX_Z>) -> Result<CoupledSystem> {
    let lin = joint_linearization(e, basis)?;
    let (t, t_inv) = task_coordinates(e, basis);
    let f = t.mul(&lin.a21).mul(&t_inv);
    let g = t.mul(&lin.a22).mul(&t_inv);
    let nq = NB + NM;
    let inputs = NM - NT;
    let mut sys = CoupledSystem { dim: 2 * nq, inputs, a: SMatrix::zeros(), b: SMatrix::zeros(), q: SMatrix::zeros(), r: gains.input_weight, drift: SVector::zeros() };
    for i in 0..nq {
        sys.a[(i, nq + i)] = 1.0;
    }
    f.write_into(&mut sys.a, nq, 0);
    g.write_into(&mut sys.a, nq, nq);
    // B_z's lower half: Tq B_q, base rows unchanged.
    let b_arm = t.mb * lin.b_base + t.mm * lin.b_arm;
    for k in 0..inputs.min(MAX_U) {
        for r in 0..NB {
            sys.b[(nq + r, k)] = lin.b_base[(r, k)];
        }
        for r in 0..NM {
            sys.b[(nq + NB + r, k)] = b_arm[(r, k)];
        }
    }
    let (stiffness, _) = e.model.springs_in_inertial_axes(e.state, e.mount);
    for i in 0..NB {
        for j in 0..NB {
            sys.q[(i, j)] = stiffness[(i, j)];
            sys.q[(nq + i, nq + j)] = e.data.h_b[(i, j)];
        }
    }
    // Drift: the z-acceleration of the loop at u = 0 less what A_z explains,
    // c = zdd_0 - F z_q - G zdot_q (zero in the upper half, where zdot_q is part of z):
    // mostly the reaction of the reference's own acceleration on the base and the self-motion.
    let tip_acceleration = e.data.j_b * lin.qdd.base + e.data.j_m * lin.qdd.arm + e.data.jdot_qd - e.reference.acceleration;
    let mut zdd = SVector::<f64, MAX_Z>::zeros();
    zdd.fixed_rows_mut::<NB>(0).copy_from(&lin.qdd.base);
    zdd.fixed_rows_mut::<NT>(NB).copy_from(&tip_acceleration);
    for k in 0..inputs {
        zdd[NB + NT + k] = basis.column(k).dot(&lin.qdd.arm);
    }
    for r in 0..nq {
        sys.drift[nq + r] = zdd[r] - (0..2 * nq).map(|c| sys.a[(nq + r, c)] * z[c]).sum::<f64>();
    }
    for k in 0..inputs {
        let i = NB + NT + k;
        sys.q[(i, i)] = gains.posture_weight;
        sys.q[(nq + i, nq + i)] = gains.posture_rate_weight;
    }
    Ok(sys)
}
