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
//! the tip ([`crate::multibody::planar::tangent`]) and `d J^+ = dJ^T G^-1 - J^+ dG G^-1`, `G = J_m J_m^T`.
//! No finite differences. On a moving mount the springs act on the deflection `q_b - pose`
//! in the mount's axes, so their stiffness and damping enter turned into the inertial axes
//! (`R K_b R^T`), and the mount itself, held over a step, is a constant of the linearisation.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::{CoupledGains, CoupledSystem, MAX_U, MAX_Z};
use crate::control::{task_step, ControllerConfig, Evaluation, Gains};
use crate::error::{Error, Result};
use crate::multibody::{compute_all_terms, Coordinates, Data, MassMatrixFactor, Model, Mount, State};
use crate::params::GainParams;
use crate::sim::trajectory::TaskPoint;
use crate::multibody::planar::tangent::{terms_tangent, BodyJacobians};

/// A diagonal matrix of the springs' frame (such as `K_b`) in the inertial axes, `R D R^T`
/// with `R` the mount's rotation: the springs' stiffness as the base's inertial coordinates feel it.
fn inertial_axes(mount: &Mount, diagonal: &Vector3<f64>) -> Matrix3<f64> {
    let column = |c: usize| mount.to_inertial(&diagonal.component_mul(&mount.to_mount_axes(&Vector3::ith(c, 1.0))));
    Matrix3::from_columns(&[column(0), column(1), column(2)])
}

/// A `(3 + NM)`-square matrix as its base/arm blocks (`3 + NM` has no type of its own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QBlocks<const NM: usize> {
    pub bb: Matrix3<f64>,
    pub bm: SMatrix<f64, 3, NM>,
    pub mb: SMatrix<f64, NM, 3>,
    pub mm: SMatrix<f64, NM, NM>,
}

impl<const NM: usize> QBlocks<NM> {
    pub fn zeros() -> Self {
        QBlocks { bb: Matrix3::zeros(), bm: SMatrix::zeros(), mb: SMatrix::zeros(), mm: SMatrix::zeros() }
    }

    fn set_column(&mut self, j: usize, c: &Coordinates<NM>) {
        if j < 3 {
            self.bb.set_column(j, &c.base);
            self.mb.set_column(j, &c.arm);
        } else {
            self.bm.set_column(j - 3, &c.base);
            self.mm.set_column(j - 3, &c.arm);
        }
    }

    pub fn mul(&self, o: &Self) -> Self {
        QBlocks { bb: self.bb * o.bb + self.bm * o.mb, bm: self.bb * o.bm + self.bm * o.mm, mb: self.mb * o.bb + self.mm * o.mb, mm: self.mb * o.bm + self.mm * o.mm }
    }

    /// Entry `(r, c)` of the whole matrix.
    pub fn get(&self, r: usize, c: usize) -> f64 {
        match (r < 3, c < 3) {
            (true, true) => self.bb[(r, c)],
            (true, false) => self.bm[(r, c - 3)],
            (false, true) => self.mb[(r - 3, c)],
            (false, false) => self.mm[(r - 3, c - 3)],
        }
    }

    fn write_into(&self, out: &mut SMatrix<f64, MAX_Z, MAX_Z>, row: usize, col: usize) {
        for r in 0..3 + NM {
            for c in 0..3 + NM {
                out[(row + r, col + c)] = self.get(r, c);
            }
        }
    }
}

/// The closed loop's Jacobians at one state in the joint coordinates `(q, qd)`:
/// `d qdd = a21 dq + a22 dqd + b (u padded to NM entries, the first NM - 2 used)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLinearization<const NM: usize> {
    pub a21: QBlocks<NM>,
    pub a22: QBlocks<NM>,
    /// `B_q`: base rows and arm rows, one column per basis vector.
    pub b_base: SMatrix<f64, 3, NM>,
    pub b_arm: SMatrix<f64, NM, NM>,
    /// The closed loop's acceleration at `u = 0`.
    pub qdd: Coordinates<NM>,
}

/// The closed loop at `u = 0` linearised at the evaluation's state. `basis` holds the
/// null-space basis `N` in its first `NM - 2` columns, zeros after.
pub(crate) fn joint_linearization<const NM: usize>(e: &Evaluation<NM>, basis: &SMatrix<f64, NM, NM>) -> Result<JointLinearization<NM>> {
    let (model, data, state) = (e.model, e.data, e.state);
    let singular = || Error::Diverged { time: e.time, cause: "H_b - H_bm Gamma is singular".into() };
    let jp = e.arm.pinv;
    let gram_inv = jp.transpose() * jp; // (J_m J_m^T)^-1, since J_m^+ = J_m^T (J_m J_m^T)^-1
    let r = e.xdd_r - data.jdot_qd;
    let a = e.task_acceleration;
    let gamma = jp * data.j_b;
    let hc_inv = (data.h_b - data.h_bm * gamma).try_inverse().ok_or_else(singular)?;
    let f_b = model.base_spring_force(state, e.mount) + data.c_b;
    let (stiffness, damping_b) = (inertial_axes(e.mount, &model.stiffness), inertial_axes(e.mount, &model.damping));
    let h = hc_inv * (data.h_bm * a + f_b);
    let mass = MassMatrixFactor::new(data)?;
    let damping = |qd_arm: &SVector<f64, NM>| -e.gains.joint_damping.component_mul(qd_arm);
    let y = mass.solve(&Coordinates { base: Vector3::zeros(), arm: damping(&state.qd.arm) });
    let jacobians = BodyJacobians::new(data);

    let tangent = |dq: &Coordinates<NM>, dqd: &Coordinates<NM>| -> Coordinates<NM> {
        let t = terms_tangent(model, data, &jacobians, &state.qd, dq, dqd);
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
    let zero = Coordinates::<NM>::zeros();
    for j in 0..3 + NM {
        let mut unit = zero;
        if j < 3 {
            unit.base[j] = 1.0;
        } else {
            unit.arm[j - 3] = 1.0;
        }
        out.a21.set_column(j, &tangent(&unit, &zero));
        out.a22.set_column(j, &tangent(&zero, &unit));
    }
    let reaction = hc_inv * data.h_bm * basis;
    out.b_base = -reaction;
    out.b_arm = basis + gamma * reaction;
    Ok(out)
}

/// [`joint_linearization`] and the change of coordinates [`task_coordinates`] at `state`
/// tracking `reference`, for analysis and tests: fills `data` with the terms at `state`.
/// `basis` as in [`joint_linearization`].
pub fn closed_loop_jacobians<const NM: usize>(
    model: &Model<NM>,
    data: &mut Data<NM>,
    state: &State<NM>,
    reference: &TaskPoint,
    gains: &GainParams,
    basis: &SMatrix<f64, NM, NM>,
) -> Result<(JointLinearization<NM>, QBlocks<NM>, QBlocks<NM>)> {
    let task_gains = Gains::new(gains)?;
    compute_all_terms(model, data, state);
    let (xdd_r, arm, a) = task_step(data, reference, &task_gains, ControllerConfig::default().kinematic_floor, 0.0)?;
    let mount = Mount::FIXED;
    let (deflection, deflection_rate) = mount.deflection(state);
    let e = Evaluation { model, data, state, mount: &mount, deflection, deflection_rate, reference, time: 0.0, gains: &task_gains, arm: &arm, xdd_r, task_acceleration: a };
    let (t, t_inv) = task_coordinates(&e, basis);
    Ok((joint_linearization(&e, basis)?, t, t_inv))
}

/// The change of coordinates `z_q = Tq q`, `Tq = [[I, 0], [J_b, J_m], [0, N^T]]` (so
/// `z_q = (q_b, e, phi)` to first order), and its inverse `[[I, 0], [-Gamma, [J_m^+ N]]]`.
pub(crate) fn task_coordinates<const NM: usize>(e: &Evaluation<NM>, basis: &SMatrix<f64, NM, NM>) -> (QBlocks<NM>, QBlocks<NM>) {
    let mut forward = QBlocks::zeros();
    forward.bb = Matrix3::identity();
    let mut inverse = forward;
    for c in 0..3 {
        forward.mb[(0, c)] = e.data.j_b[(0, c)];
        forward.mb[(1, c)] = e.data.j_b[(1, c)];
    }
    for c in 0..NM {
        forward.mm[(0, c)] = e.data.j_m[(0, c)];
        forward.mm[(1, c)] = e.data.j_m[(1, c)];
        for k in 0..NM - 2 {
            forward.mm[(2 + k, c)] = basis[(c, k)];
        }
    }
    inverse.mb = -(e.arm.pinv * e.data.j_b);
    for r in 0..NM {
        inverse.mm[(r, 0)] = e.arm.pinv[(r, 0)];
        inverse.mm[(r, 1)] = e.arm.pinv[(r, 1)];
        for k in 0..NM - 2 {
            inverse.mm[(r, 2 + k)] = basis[(r, k)];
        }
    }
    (forward, inverse)
}

/// The Riccati problem of the coupled law at the evaluation's state: `A_z = T A T^-1`,
/// `B_z = T B`, `T = blockdiag(Tq, Tq)`, `Q = blockdiag(K_b, 0, q_phi I, H_b, 0, q_phidot I)`,
/// `R = r I`, and the drift `c` that makes `zdot = A_z z + B_z u + c` exact at `z` (the
/// evaluation's coordinates).
pub(crate) fn coupled_system<const NM: usize>(e: &Evaluation<NM>, basis: &SMatrix<f64, NM, NM>, gains: &CoupledGains, z: &SVector<f64, MAX_Z>) -> Result<CoupledSystem> {
    let lin = joint_linearization(e, basis)?;
    let (t, t_inv) = task_coordinates(e, basis);
    let f = t.mul(&lin.a21).mul(&t_inv);
    let g = t.mul(&lin.a22).mul(&t_inv);
    let nq = 3 + NM;
    let inputs = NM - 2;
    let mut sys = CoupledSystem { dim: 2 * nq, inputs, a: SMatrix::zeros(), b: SMatrix::zeros(), q: SMatrix::zeros(), r: gains.input_weight, drift: SVector::zeros() };
    for i in 0..nq {
        sys.a[(i, nq + i)] = 1.0;
    }
    f.write_into(&mut sys.a, nq, 0);
    g.write_into(&mut sys.a, nq, nq);
    // B_z's lower half: Tq B_q, base rows unchanged.
    let b_arm = t.mb * lin.b_base + t.mm * lin.b_arm;
    for k in 0..inputs.min(MAX_U) {
        for r in 0..3 {
            sys.b[(nq + r, k)] = lin.b_base[(r, k)];
        }
        for r in 0..NM {
            sys.b[(nq + 3 + r, k)] = b_arm[(r, k)];
        }
    }
    let stiffness = inertial_axes(e.mount, &e.model.stiffness);
    for i in 0..3 {
        for j in 0..3 {
            sys.q[(i, j)] = stiffness[(i, j)];
            sys.q[(nq + i, nq + j)] = e.data.h_b[(i, j)];
        }
    }
    // Drift: the z-acceleration of the loop at u = 0 less what A_z explains,
    // c = zdd_0 - F z_q - G zdot_q (zero in the upper half, where zdot_q is part of z):
    // mostly the reaction of the reference's own acceleration on the base and the self-motion.
    let tip_acceleration = e.data.j_b * lin.qdd.base + e.data.j_m * lin.qdd.arm + e.data.jdot_qd - e.reference.acceleration;
    let mut zdd = SVector::<f64, MAX_Z>::zeros();
    zdd.fixed_rows_mut::<3>(0).copy_from(&lin.qdd.base);
    zdd.fixed_rows_mut::<2>(3).copy_from(&tip_acceleration);
    for k in 0..inputs {
        zdd[5 + k] = basis.column(k).dot(&lin.qdd.arm);
    }
    for r in 0..nq {
        sys.drift[nq + r] = zdd[r] - (0..2 * nq).map(|c| sys.a[(nq + r, c)] * z[c]).sum::<f64>();
    }
    for k in 0..inputs {
        sys.q[(5 + k, 5 + k)] = gains.posture_weight;
        sys.q[(nq + 5 + k, nq + 5 + k)] = gains.posture_rate_weight;
    }
    Ok(sys)
}
