//! Exact directional derivatives of the planar chain's terms: the tangent of what
//! [`compute_all_terms`](super::compute_all_terms) fills (`tip`, `H`, `C`, `J`,
//! `Jdot qd`, the tip velocity) along a direction `(dq, dqd)` of the state.
//!
//! Forward-mode differentiation written out for the chain, step for step beside
//! [`super`]: every body axis turns with its absolute angle, so
//! `d axis = perp(axis) d angle`, points move with the axes before them, and the Jacobian
//! columns `perp(p - joint)` move with the points. No finite differences: the results are
//! exact to rounding (the tests compare them with central differences of the model).

use nalgebra::{Matrix2x3, Matrix3, SMatrix, SVector, Vector2, Vector3};

use super::{body_rates, perp, point_jacobian, Coordinates, Data, Model, N_B, N_T};

/// The Jacobians of every body's centre of mass at one configuration, computed once and
/// shared by the tangents of all directions.
#[derive(Debug, Clone, Copy)]
pub struct BodyJacobians<const NM: usize> {
    /// Base body first, then link 1..NM: `(J_b part, J_m part)` of the centre of mass.
    pub base: (Matrix2x3<f64>, SMatrix<f64, 2, NM>),
    pub links: [(Matrix2x3<f64>, SMatrix<f64, 2, NM>); NM],
}

impl<const NM: usize> BodyJacobians<NM> {
    /// From `data` after [`compute_all_terms`](super::compute_all_terms).
    pub fn new(data: &Data<NM>) -> Self {
        BodyJacobians { base: point_jacobian(data, data.kinematics.base_com, 0), links: std::array::from_fn(|k| point_jacobian(data, data.kinematics.link_com[k], k + 1)) }
    }
}

/// The derivative of each term of the planar [`Data`] along one direction of the state.
pub type TermsTangent<const NM: usize> = crate::multibody::TermsTangent<N_B, N_T, NM>;

/// Tangents of the positions that [`super::compute_kinematics`] fills.
struct KinematicsTangent<const NM: usize> {
    root: Vector2<f64>,
    base_axis: Vector2<f64>,
    link_axis: [Vector2<f64>; NM],
    joint: [Vector2<f64>; NM],
    base_com: Vector2<f64>,
    link_com: [Vector2<f64>; NM],
    tip: Vector2<f64>,
}

fn kinematics_tangent<const NM: usize>(model: &Model<NM>, data: &Data<NM>, dq: &Coordinates<NM>) -> KinematicsTangent<NM> {
    let root = Vector2::new(dq.base.x, dq.base.y);
    let mut angle = dq.base.z;
    let base_axis = perp(data.kinematics.base_axis) * angle;
    let mut joint = root + base_axis * model.base.length;
    let mut out = KinematicsTangent { root, base_axis, link_axis: [Vector2::zeros(); NM], joint: [Vector2::zeros(); NM], base_com: root + base_axis * model.base.com, link_com: [Vector2::zeros(); NM], tip: Vector2::zeros() };
    for k in 0..NM {
        angle += dq.arm[k];
        let a = perp(data.kinematics.link_axis[k]) * angle;
        out.link_axis[k] = a;
        out.joint[k] = joint;
        out.link_com[k] = joint + a * model.links[k].com;
        joint += a * model.links[k].length;
    }
    out.tip = joint;
    out
}

/// Tangent of [`point_jacobian`] for a point of body `body` moving by `dp`.
fn point_jacobian_tangent<const NM: usize>(k: &KinematicsTangent<NM>, dp: Vector2<f64>, body: usize) -> (Matrix2x3<f64>, SMatrix<f64, 2, NM>) {
    let r = perp(dp - k.root);
    let jb = Matrix2x3::new(0.0, 0.0, r.x, 0.0, 0.0, r.y);
    let mut jm = SMatrix::<f64, 2, NM>::zeros();
    for j in 0..body.min(NM) {
        let c = perp(dp - k.joint[j]);
        jm[(0, j)] = c.x;
        jm[(1, j)] = c.y;
    }
    (jb, jm)
}

/// The derivative of every term of `data` (filled by `compute_all_terms` at `(q, qd)`)
/// along `(dq, dqd)`. `jacobians` must be [`BodyJacobians::new`] of the same `data`.
pub fn terms_tangent<const NM: usize>(model: &Model<NM>, data: &Data<NM>, jacobians: &BodyJacobians<NM>, qd: &Coordinates<NM>, dq: &Coordinates<NM>, dqd: &Coordinates<NM>) -> TermsTangent<NM> {
    // A pure velocity direction leaves the configuration, hence H and J, where they are.
    let moves = dq.base.iter().chain(dq.arm.iter()).any(|v| *v != 0.0);
    let kin = kinematics_tangent(model, data, dq);
    let zero = (Matrix2x3::zeros(), SMatrix::<f64, 2, NM>::zeros());
    let (base_t, links_t) = if moves {
        (point_jacobian_tangent(&kin, kin.base_com, 0), std::array::from_fn(|k| point_jacobian_tangent(&kin, kin.link_com[k], k + 1)))
    } else {
        (zero, [zero; NM])
    };
    let bodies = || {
        std::iter::once((model.base.mass, jacobians.base, base_t)).chain((0..NM).map(|k| (model.links[k].mass, jacobians.links[k], links_t[k])))
    };
    let (mut h_b, mut h_bm, mut h_m) = (Matrix3::zeros(), SMatrix::<f64, 3, NM>::zeros(), SMatrix::<f64, NM, NM>::zeros());
    if moves {
        // H = sum m Jv^T Jv (+ constant inertia terms): dH = sum m (Jv^T dJv + dJv^T Jv).
        for (m, (jb, jm), (djb, djm)) in bodies() {
            let xb = jb.transpose() * djb;
            h_b += (xb + xb.transpose()) * m;
            h_bm += (jb.transpose() * djm + djb.transpose() * jm) * m;
            let xm = jm.transpose() * djm;
            h_m += (xm + xm.transpose()) * m;
        }
    }
    // C = sum m Jv^T a, a the centripetal acceleration of the centre of mass, built along the
    // chain as in compute_velocity_terms; its tangent da takes d(axis) and d(w^2) = 2 w dw.
    let (w_base, w_links) = body_rates(qd);
    let (dw_base, dw_links) = body_rates(dqd);
    let (lb, cb) = (model.base.length, model.base.com);
    let (w2, dw2) = (w_base * w_base, 2.0 * w_base * dw_base);
    let mut a_joint = -data.kinematics.base_axis * (lb * w2);
    let mut da_joint = -(kin.base_axis * (lb * w2) + data.kinematics.base_axis * (lb * dw2));
    let base_acceleration = (-data.kinematics.base_axis * (cb * w2), -(kin.base_axis * (cb * w2) + data.kinematics.base_axis * (cb * dw2)));
    let mut link_accelerations = [(Vector2::zeros(), Vector2::zeros()); NM];
    for k in 0..NM {
        let l = &model.links[k];
        let (w2, dw2) = (w_links[k] * w_links[k], 2.0 * w_links[k] * dw_links[k]);
        link_accelerations[k] = (a_joint - data.kinematics.link_axis[k] * (l.com * w2), da_joint - (kin.link_axis[k] * (l.com * w2) + data.kinematics.link_axis[k] * (l.com * dw2)));
        a_joint -= data.kinematics.link_axis[k] * (l.length * w2);
        da_joint -= kin.link_axis[k] * (l.length * w2) + data.kinematics.link_axis[k] * (l.length * dw2);
    }
    let (mut c_b, mut c_m) = (Vector3::zeros(), SVector::<f64, NM>::zeros());
    for ((m, (jb, jm), (djb, djm)), (a, da)) in bodies().zip(std::iter::once(base_acceleration).chain(link_accelerations)) {
        c_b += (jb.transpose() * da + djb.transpose() * a) * m;
        c_m += (jm.transpose() * da + djm.transpose() * a) * m;
    }
    // Task Jacobian at the tip; Jdot qd is the tip's centripetal acceleration, the chain's
    // running sum without the centre-of-mass offsets.
    let (j_b, j_m) = if moves { point_jacobian_tangent(&kin, kin.tip, NM + 1) } else { zero };
    TermsTangent {
        tip: kin.tip,
        tip_velocity: j_b * qd.base + j_m * qd.arm + data.j_b * dqd.base + data.j_m * dqd.arm,
        h_b,
        h_bm,
        h_m,
        c_b,
        c_m,
        j_b,
        j_m,
        jdot_qd: da_joint,
    }
}
