//! Exact directional derivatives of the spatial chain's terms: the tangent of what
//! [`compute_all_terms`](super::compute_all_terms) fills (`tip`, `tip_velocity`, `H`, `C`,
//! `J`, `Jdot qd`) along a direction `(dq, dqd)` of the state. Forward-mode
//! differentiation written out; no finite differences.
//!
//! In world axes about the origin, turning joint `k` by `dq_k` moves every body after it
//! rigidly by the twist `s_k dq_k`: the axes `s_i` after it change by `s_k x s_i`, their
//! inertias by `s_k x* I - I s_k x`, a point by `s_k` at the point. Anything built from
//! such moved quantities alone (`s_i . I s_j` with `k <= i <= j`) does not change. Two
//! paths use this:
//! - [`terms_tangent`] for any direction: the rigid displacement `delta_b` of every body is
//!   carried along the chain, with the rates and accelerations of the Newton-Euler pass.
//! - [`coordinate_tangent`] and [`rate_tangent`] for the unit directions a linearisation
//!   asks for (`dq = e_k` or `dqd = e_k`), where most entries are known to vanish and the
//!   rest take one spatial product each. With `v_k`, `a_k` body `k`'s twist and bias
//!   acceleration, `sigma = s_k x v_k` and `beta = s_k x a_k - sigma x v_k`:
//!   - `dH_ij = u_i . F_j` (`i < k <= j`), `u_i . w_j + u_j . w_i` (`i <= j < k`), else 0,
//!     with `u_i = s_i x s_k`, `w_i = I^c_k s_i`, `F_j = I^c_j s_j`;
//!   - `dC_i = -s_i . T_i` (`i >= k`), `s_i . (s_k x* F^ne_k - T_k)` (`i < k`), with
//!     `T_i = sum_{b >= i} I_b beta + Idot_b sigma + sigma x* (I_b v_b)` over the bodies and
//!     `Idot_b` body `b`'s inertia rate at its own twist;
//!   - along `dqd = e_k` the same sums with `(2 sdot_k, s_k)` in place of `(beta, sigma)`
//!     give `dC_i = s_i . T_max(i,k)`.

use nalgebra::{SVector, Vector3};

use super::{Chain, Coordinates, Data, Model, SpatialInertia, SpatialVector, N_B};

/// The derivative of each term of the spatial [`Data`] along one direction of the state.
pub type TermsTangent<const NT: usize, const NM: usize> = crate::multibody::TermsTangent<N_B, NT, NM>;

/// Filling a tangent entry by entry, by chain index (the six base joints first).
trait SetEntries<const NT: usize> {
    fn set_h(&mut self, i: usize, j: usize, v: f64);
    fn set_c(&mut self, i: usize, v: f64);
    fn set_j(&mut self, rows: &[usize; NT], j: usize, col: &Vector3<f64>);
}

impl<const NT: usize, const NM: usize> SetEntries<NT> for TermsTangent<NT, NM> {
    /// Sets `dH_ij` and `dH_ji` (chain indices, `i <= j`).
    #[inline(always)]
    fn set_h(&mut self, i: usize, j: usize, v: f64) {
        if j < N_B {
            self.h_b[(i, j)] = v;
            self.h_b[(j, i)] = v;
        } else if i < N_B {
            self.h_bm[(i, j - N_B)] = v;
        } else {
            self.h_m[(i - N_B, j - N_B)] = v;
            self.h_m[(j - N_B, i - N_B)] = v;
        }
    }

    #[inline(always)]
    fn set_c(&mut self, i: usize, v: f64) {
        if i < N_B {
            self.c_b[i] = v;
        } else {
            self.c_m[i - N_B] = v;
        }
    }

    /// Sets column `j` (chain index) of `dJ` from all three rows of the tip's.
    #[inline(always)]
    fn set_j(&mut self, rows: &[usize; NT], j: usize, col: &Vector3<f64>) {
        for (r, row) in rows.iter().enumerate() {
            if j < N_B {
                self.j_b[(r, j)] = col[*row];
            } else {
                self.j_m[(r, j - N_B)] = col[*row];
            }
        }
    }
}

#[inline(always)]
fn rows<const NT: usize>(rows: &[usize; NT], v: &Vector3<f64>) -> SVector<f64, NT> {
    SVector::from_fn(|r, _| v[rows[r]])
}

/// What the tangents of every direction share at one state: computed once from `data`
/// after [`compute_all_terms`](super::compute_all_terms).
#[derive(Debug, Clone)]
pub struct TangentCache<const NM: usize> {
    /// `I^c_k s_k` for every joint (the base joints' composite is the whole system).
    pub inertia_force: Chain<SpatialVector, NM>,
    /// Newton-Euler force through every joint.
    pub joint_force: Chain<SpatialVector, NM>,
    /// Every column of `d tip / dq`, all three rows.
    pub tip_jacobian: Chain<Vector3<f64>, NM>,
    /// The tip velocity due to the joints up to each one, `v_k` at the tip.
    pub tip_velocity_upto: Chain<Vector3<f64>, NM>,
    /// Inertia rate of the base body and of each arm body at its own twist (zero if massless).
    pub base_inertia_rate: SpatialInertia,
    pub inertia_rate: [SpatialInertia; NM],
    /// The tip's velocity and classical acceleration at `qdd = 0`, all three rows.
    pub tip_velocity: Vector3<f64>,
    pub tip_acceleration: Vector3<f64>,
}

impl<const NM: usize> TangentCache<NM> {
    /// From `data` after [`compute_all_terms`](super::compute_all_terms) at the state.
    pub fn new<const NT: usize>(model: &Model<NT, NM>, data: &Data<NT, NM>) -> Self {
        let k = &data.kinematics;
        let tip = k.tip_position;
        let mut cache = TangentCache {
            inertia_force: Chain::filled(SpatialVector::ZERO),
            joint_force: Chain::filled(SpatialVector::ZERO),
            tip_jacobian: Chain::filled(Vector3::zeros()),
            tip_velocity_upto: Chain::filled(Vector3::zeros()),
            base_inertia_rate: k.base_inertia.rate(&k.velocity.base[5]),
            inertia_rate: [SpatialInertia::ZERO; NM],
            tip_velocity: Vector3::zeros(),
            tip_acceleration: Vector3::zeros(),
        };
        for b in 0..N_B {
            cache.inertia_force.base[b] = k.total_inertia.apply(&k.axes.base[b]);
            cache.joint_force.base[b] = k.base_force;
        }
        for i in 0..NM {
            cache.inertia_force.arm[i] = k.composite_force[i];
            cache.joint_force.arm[i] = k.joint_force[i];
            if model.joints[i].body.is_some() {
                cache.inertia_rate[i] = k.body_inertia[i].rate(&k.velocity.arm[i]);
            }
        }
        for j in 0..N_B + NM {
            cache.tip_jacobian[j] = k.axes[j].at_point(&tip);
            cache.tip_velocity_upto[j] = k.velocity[j].at_point(&tip);
        }
        let v = &k.velocity.arm[NM - 1];
        cache.tip_velocity = v.at_point(&tip);
        cache.tip_acceleration = k.bias.arm[NM - 1].at_point(&tip) + v.angular.cross(&cache.tip_velocity);
        cache
    }
}

/// Body `i` of the chain (the body after joint `i`) if it has mass: inertia, inertia rate,
/// momentum.
#[inline(always)]
fn massive<'a, const NT: usize, const NM: usize>(
    model: &Model<NT, NM>,
    data: &'a Data<NT, NM>,
    cache: &'a TangentCache<NM>,
    i: usize,
) -> Option<(&'a SpatialInertia, &'a SpatialInertia, &'a SpatialVector)> {
    // `body` has one only for the base body (N_B - 1) and the arm's (N_B on).
    body(model, data, i).map(|(inertia, momentum)| (inertia, if i == N_B - 1 { &cache.base_inertia_rate } else { &cache.inertia_rate[i - N_B] }, momentum))
}

/// Composite inertia of the bodies after joint `i` (chain index).
#[inline(always)]
fn composite<const NT: usize, const NM: usize>(data: &Data<NT, NM>, i: usize) -> &SpatialInertia {
    if i < N_B {
        &data.kinematics.total_inertia
    } else {
        &data.kinematics.composite[i - N_B]
    }
}

/// `dC` from the sums `T_i = sum_{b >= i} I_b x + Idot_b y + y x* p_b` for `i >= k`:
/// `dC_i = sign s_i . T_i` there, and `dC_i = s_i . (extra + sign T_k)` for `i < k`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn velocity_terms_tangent<const NT: usize, const NM: usize>(
    model: &Model<NT, NM>,
    data: &Data<NT, NM>,
    cache: &TangentCache<NM>,
    out: &mut TermsTangent<NT, NM>,
    k: usize,
    x: &SpatialVector,
    y: &SpatialVector,
    sign: f64,
    extra: &SpatialVector,
) {
    let axes = &data.kinematics.axes;
    let mut acc = SpatialVector::ZERO;
    for i in (k..N_B + NM).rev() {
        if let Some((inertia, rate, momentum)) = massive(model, data, cache, i) {
            acc += inertia.apply(x) + rate.apply(y) + y.cross_force(momentum);
        }
        out.set_c(i, sign * axes[i].dot(&acc));
    }
    let g = *extra + acc * sign;
    for i in 0..k {
        out.set_c(i, axes[i].dot(&g));
    }
}

/// The tangent of every term along `dq = e_k`, `dqd = 0` (`k` a chain index: base
/// coordinates first). `cache` must be [`TangentCache::new`] of the same `data`.
pub fn coordinate_tangent<const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &Data<NT, NM>, cache: &TangentCache<NM>, k: usize) -> TermsTangent<NT, NM> {
    let n = N_B + NM;
    let kin = &data.kinematics;
    let axes = &kin.axes;
    let s_k = axes[k];
    let mut out = TermsTangent::zeros();

    // H: only pairs with i < k change. For i <= j < k only the bodies after joint k move,
    // so dH_ij = s_i . (dI^c_k s_j) with dI^c_k the composite's rate along s_k; for
    // i < k <= j, s_j and I^c_j move rigidly and dH_ij = (s_i x s_k) . I^c_j s_j.
    if k > 0 && s_k.angular != Vector3::zeros() {
        let rate = composite(data, k).rate(&s_k);
        let p = &kin.base_position;
        if k >= N_B {
            // The base block at once, as H_b is built.
            out.h_b = super::base_block(&rate, p, &kin.base_axes);
            for j in N_B..k {
                let f = rate.apply(&axes[j]);
                let n = kin.base_axes.tr_mul(&f.moment_about(p));
                for r in 0..3 {
                    out.h_bm[(r, j - N_B)] = f.linear[r];
                    out.h_bm[(3 + r, j - N_B)] = n[r];
                }
                for i in N_B..=j {
                    out.set_h(i, j, axes[i].dot(&f));
                }
            }
        } else {
            for j in 0..k {
                let f = rate.apply(&axes[j]);
                for i in 0..=j {
                    out.set_h(i, j, axes[i].dot(&f));
                }
            }
        }
        let mut u = Chain::<SpatialVector, NM>::filled(SpatialVector::ZERO);
        for i in 0..k {
            u[i] = axes[i].cross_motion(&s_k);
        }
        for j in k..n {
            let f = &cache.inertia_force[j];
            for i in 0..k {
                out.set_h(i, j, u[i].dot(f));
            }
        }
    }

    // C.
    let v_k = &kin.velocity[k];
    let sigma = s_k.cross_motion(v_k);
    let beta = s_k.cross_motion(&kin.bias[k]) - sigma.cross_motion(v_k);
    velocity_terms_tangent(model, data, cache, &mut out, k, &beta, &sigma, -1.0, &s_k.cross_force(&cache.joint_force[k]));

    // J, the tip and its velocity and acceleration.
    let rows_ = &model.task_rows;
    let jk = cache.tip_jacobian[k];
    let a_k = s_k.angular;
    for j in 0..n {
        let col = if j <= k { axes[j].angular.cross(&jk) } else { a_k.cross(&cache.tip_jacobian[j]) };
        out.set_j(rows_, j, &col);
    }
    out.tip = rows(rows_, &jk);
    let tip_velocity = v_k.angular.cross(&jk) + a_k.cross(&(cache.tip_velocity - cache.tip_velocity_upto[k]));
    out.tip_velocity = rows(rows_, &tip_velocity);
    let tip = &kin.tip_position;
    let v_last = &kin.velocity.arm[NM - 1];
    let acceleration = a_k.cross(&cache.tip_acceleration)
        - (beta + sigma.cross_motion(v_last)).at_point(tip)
        - sigma.angular.cross(&cache.tip_velocity)
        - v_last.angular.cross(&sigma.at_point(tip));
    out.jdot_qd = rows(rows_, &acceleration);
    out
}

/// The tangent of every term along `dq = 0`, `dqd = e_k` (`k` a chain index). `H`, `J` and
/// the tip do not depend on the rates: their tangents are zero.
pub fn rate_tangent<const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &Data<NT, NM>, cache: &TangentCache<NM>, k: usize) -> TermsTangent<NT, NM> {
    let kin = &data.kinematics;
    let s_k = kin.axes[k];
    let mut out = TermsTangent::zeros();
    let twice_rate = kin.axis_rate[k] * 2.0;
    velocity_terms_tangent(model, data, cache, &mut out, k, &twice_rate, &s_k, 1.0, &SpatialVector::ZERO);
    let rows_ = &model.task_rows;
    let jk = cache.tip_jacobian[k];
    out.tip_velocity = rows(rows_, &jk);
    let v_last = &kin.velocity.arm[NM - 1];
    let acceleration = (twice_rate + s_k.cross_motion(v_last)).at_point(&kin.tip_position) + s_k.angular.cross(&cache.tip_velocity) + v_last.angular.cross(&jk);
    out.jdot_qd = rows(rows_, &acceleration);
    out
}

/// The derivative of every term of `data` (filled by `compute_all_terms` at `(q, qd)`)
/// along any direction `(dq, dqd)`. `cache` must be [`TangentCache::new`] of the same
/// `data`. For unit directions [`coordinate_tangent`] and [`rate_tangent`] are faster.
pub fn terms_tangent<const NT: usize, const NM: usize>(
    model: &Model<NT, NM>,
    data: &Data<NT, NM>,
    cache: &TangentCache<NM>,
    qd: &Coordinates<NM>,
    dq: &Coordinates<NM>,
    dqd: &Coordinates<NM>,
) -> TermsTangent<NT, NM> {
    let n = N_B + NM;
    let kin = &data.kinematics;
    let axes = &kin.axes;
    // A pure rate direction leaves the configuration, hence H, J and the tip, where they are.
    let moves = dq.base.iter().chain(dq.arm.iter()).any(|v| *v != 0.0);
    let zero = SpatialVector::ZERO;

    // Forward: each axis moves with its parent body's displacement; rates and bias
    // accelerations as in the Newton-Euler pass, differentiated.
    let mut d_axis = Chain::<SpatialVector, NM>::filled(zero);
    let mut displacement = Chain::<SpatialVector, NM>::filled(zero);
    let mut d_velocity = Chain::<SpatialVector, NM>::filled(zero);
    let mut d_bias = Chain::<SpatialVector, NM>::filled(zero);
    let (mut delta, mut dv, mut da) = (zero, zero, zero);
    for j in 0..n {
        let s = &axes[j];
        let ds = delta.cross_motion(s);
        let v_parent = if j == 0 { zero } else { kin.velocity[j - 1] };
        let d_rate = dv.cross_motion(s) + v_parent.cross_motion(&ds);
        da += d_rate * qd.get(j) + kin.axis_rate[j] * dqd.get(j);
        dv += ds * qd.get(j) + *s * dqd.get(j);
        delta += *s * dq.get(j);
        d_axis[j] = ds;
        displacement[j] = delta;
        d_velocity[j] = dv;
        d_bias[j] = da;
    }

    // Backward: body inertias, momenta and forces, summed into composites.
    let mut out = TermsTangent::zeros();
    let mut d_composite = SpatialInertia::ZERO;
    let mut d_force = zero;
    let mut d_inertia_force = Chain::<SpatialVector, NM>::filled(zero);
    for j in (0..n).rev() {
        if let Some((inertia, _, momentum)) = massive(model, data, cache, j) {
            let d_inertia = inertia.rate(&displacement[j]);
            let (v, a) = (&kin.velocity[j], &kin.bias[j]);
            let d_momentum = d_inertia.apply(v) + inertia.apply(&d_velocity[j]);
            d_force += d_inertia.apply(a) + inertia.apply(&d_bias[j]) + d_velocity[j].cross_force(momentum) + v.cross_force(&d_momentum);
            d_composite += d_inertia;
        }
        if moves {
            d_inertia_force[j] = d_composite.apply(&axes[j]) + composite(data, j).apply(&d_axis[j]);
        }
        out.set_c(j, d_axis[j].dot(&cache.joint_force[j]) + axes[j].dot(&d_force));
    }

    let tip = &kin.tip_position;
    let v_last = &kin.velocity.arm[NM - 1];
    let mut d_tip = Vector3::zeros();
    if moves {
        for j in 0..n {
            for i in 0..=j {
                out.set_h(i, j, d_axis[i].dot(&cache.inertia_force[j]) + axes[i].dot(&d_inertia_force[j]));
            }
        }
        d_tip = displacement[n - 1].at_point(tip);
        for j in 0..n {
            out.set_j(&model.task_rows, j, &(d_axis[j].at_point(tip) + axes[j].angular.cross(&d_tip)));
        }
    }
    let (dv_last, da_last) = (&d_velocity[n - 1], &d_bias[n - 1]);
    let d_tip_velocity = dv_last.at_point(tip) + v_last.angular.cross(&d_tip);
    let d_acceleration = da_last.at_point(tip) + kin.bias.arm[NM - 1].angular.cross(&d_tip) + dv_last.angular.cross(&cache.tip_velocity) + v_last.angular.cross(&d_tip_velocity);
    out.tip = rows(&model.task_rows, &d_tip);
    out.tip_velocity = rows(&model.task_rows, &d_tip_velocity);
    out.jdot_qd = rows(&model.task_rows, &d_acceleration);
    out
}

/// Body `i` of the chain (chain index) if it has mass: its inertia and momentum, as the
/// Newton-Euler pass left them.
#[inline(always)]
fn body<'a, const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &'a Data<NT, NM>, i: usize) -> Option<(&'a SpatialInertia, &'a SpatialVector)> {
    let k = &data.kinematics;
    if i == N_B - 1 {
        Some((&k.base_inertia, &k.base_momentum))
    } else if i >= N_B && model.joints[i - N_B].body.is_some() {
        Some((&k.body_inertia[i - N_B], &k.momentum[i - N_B]))
    } else {
        None
    }
}

/// `d(H qdd + C)` along `(dq, dqd)` at fixed `qdd`: the tangent of inverse dynamics, what
/// forward dynamics' tangent needs (`d qdd = H^-1 (d rhs - d(H qdd + C))`). One
/// differentiated Newton-Euler pass with the accelerations included, O(n): no `dH` (O(n^2)
/// dot products and a matrix product with `qdd`), no `J` or tip tangents, no
/// [`TangentCache`]. `data` must hold the kinematics, `H` and `C` at `(q, qd)`
/// ([`compute_dynamics_terms`](super::compute_dynamics_terms)). Equal to
/// `dH qdd + dC` of [`terms_tangent`] up to rounding (asserted in the tests).
pub fn inverse_dynamics_tangent<const NT: usize, const NM: usize>(
    model: &Model<NT, NM>,
    data: &Data<NT, NM>,
    qd: &Coordinates<NM>,
    qdd: &Coordinates<NM>,
    dq: &Coordinates<NM>,
    dqd: &Coordinates<NM>,
) -> Coordinates<NM> {
    let n = N_B + NM;
    let kin = &data.kinematics;
    let axes = &kin.axes;
    let zero = SpatialVector::ZERO;

    // Forward: as in `terms_tangent`, plus the joints' accelerations `sum s_l qdd_l` up to
    // each body and their tangent `sum ds_l qdd_l`.
    let mut d_axis = Chain::<SpatialVector, NM>::filled(zero);
    let mut displacement = Chain::<SpatialVector, NM>::filled(zero);
    let mut d_velocity = Chain::<SpatialVector, NM>::filled(zero);
    let mut joint_acceleration = Chain::<SpatialVector, NM>::filled(zero);
    let mut d_acceleration = Chain::<SpatialVector, NM>::filled(zero);
    let (mut delta, mut dv, mut da, mut a) = (zero, zero, zero, zero);
    for j in 0..n {
        let s = &axes[j];
        let ds = delta.cross_motion(s);
        let v_parent = if j == 0 { zero } else { kin.velocity[j - 1] };
        let d_rate = dv.cross_motion(s) + v_parent.cross_motion(&ds);
        let qdd_j = qdd.get(j);
        da += d_rate * qd.get(j) + kin.axis_rate[j] * dqd.get(j) + ds * qdd_j;
        a += *s * qdd_j;
        dv += ds * qd.get(j) + *s * dqd.get(j);
        delta += *s * dq.get(j);
        d_axis[j] = ds;
        displacement[j] = delta;
        d_velocity[j] = dv;
        joint_acceleration[j] = a;
        d_acceleration[j] = da;
    }

    // Backward: each joint's force with the accelerations in (`joint_force` plus the
    // bodies' `I a_qdd`) and its tangent.
    let mut out = Coordinates::<NM>::zeros();
    let (mut d_force, mut force_of_qdd) = (zero, zero);
    for j in (0..n).rev() {
        if let Some((inertia, momentum)) = body(model, data, j) {
            let d_inertia = inertia.rate(&displacement[j]);
            let v = &kin.velocity[j];
            let d_momentum = d_inertia.apply(v) + inertia.apply(&d_velocity[j]);
            let force_part = inertia.apply(&joint_acceleration[j]);
            d_force += d_inertia.apply(&(joint_acceleration[j] + kin.bias[j])) + inertia.apply(&d_acceleration[j]) + d_velocity[j].cross_force(momentum) + v.cross_force(&d_momentum);
            force_of_qdd += force_part;
        }
        let joint_force = if j < N_B { kin.base_force } else { kin.joint_force[j - N_B] };
        let value = d_axis[j].dot(&(joint_force + force_of_qdd)) + axes[j].dot(&d_force);
        if j < N_B {
            out.base[j] = value;
        } else {
            out.arm[j - N_B] = value;
        }
    }
    out
}
