//! The spatial mount: the springs' far end as a 6-DoF pose and velocity in the inertial
//! frame, in the conventions of the base's own chain.
//!
//! **Conventions.** `pose = (x, y, z, rx, ry, rz)` places the mount frame
//! `T_m = Trans(x, y, z) Rx(rx) Ry(ry) Rz(rz)` exactly as `q_b` places the base frame
//! `T_b`. `velocity = (vx, vy, vz, wx, wy, wz)` is the mount origin's velocity and the mount's
//! angular velocity, **both in inertial axes**. [`Mount::FIXED`] (all zero) is the ground.
//!
//! **Deflection.** The chain coordinates of the relative pose `T_m^-1 T_b`:
//! `d_p = R_m^T (p_b - p_m)` and `d_r` the `Rx Ry Rz` angles of `R_m^T R_b`. Its rate, what
//! the dampers see (as in the planar mount, the relative velocity turned into the mount's
//! axes): `R_m^T (pdot_b - v_m)` and the relative angular velocity `R_m^T (w_b - w_m)` as the
//! chain's angle rates at `d_r` (`E(d_r)^-1`, with `w = E(r) rdot`,
//! `E = [e_x, Rx e_y, Rx Ry e_z]`). For a mount at rest the rate is `J_d qd_b`, the exact rate
//! of `d`, with `J_d = d(d)/d(q_b) = blockdiag(R_m^T, E(d_r)^-1 R_m^T E(r_b))`.
//!
//! A mount whose angles are all exactly zero takes no trigonometry of its own (`d = q_b -
//! (p_m, 0)`, `J_d = I`), so the fixed mount reproduces the ground-anchored arithmetic bit for
//! bit, as the planar mount does for a zero angle.
//!
//! **Range.** The `Rx Ry Rz` chain is singular at `ry = +-pi/2`: a mount tilted past
//! [`crate::limits::MOUNT_TILT`] is refused ([`Mount::check`]), and the deflection's own
//! angles are kept far from it by the divergence bound on the base's rotation.

use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

use super::{base_frame, N_B};
use crate::error::{g, Error, Result};
use super::State;
use crate::multibody::{MountFrame, TaskFrame};
use crate::state_io::{PlainSink, PlainSource};

/// The far end of the spatial base's springs: a point of a larger structure (a station) the
/// base is mounted on, held over a step like every input. See the module's header for the
/// conventions (inertial frame; the velocity's angular part in inertial axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    /// `(x, y, z, rx, ry, rz)`: `T_m = Trans(x, y, z) Rx(rx) Ry(ry) Rz(rz)`, m and rad.
    pub pose: Vector6<f64>,
    /// `(vx, vy, vz, wx, wy, wz)`: the origin's velocity and the angular velocity, both in
    /// inertial axes, m/s and rad/s.
    pub velocity: Vector6<f64>,
}

impl Default for Mount {
    fn default() -> Self {
        Mount::FIXED
    }
}

/// `E(r)^-1` for the chain's angles `r`: angular velocity (inertial axes) to angle rates.
/// Finite for `|ry| < pi/2`.
#[inline]
fn rate_axes_inverse(r: &Vector3<f64>) -> Matrix3<f64> {
    let (sx, cx) = r.x.sin_cos();
    let (sy, cy) = r.y.sin_cos();
    Matrix3::new(1.0, sy * sx / cy, -sy * cx / cy, 0.0, cx, sx, 0.0, -sx / cy, cx / cy)
}

/// `E(r) = [e_x, Rx e_y, Rx Ry e_z]`: angle rates to angular velocity (inertial axes).
#[inline]
fn rate_axes(r: &Vector3<f64>) -> Matrix3<f64> {
    let (sx, cx) = r.x.sin_cos();
    let (sy, cy) = r.y.sin_cos();
    Matrix3::new(1.0, 0.0, sy, 0.0, cx, -sx * cy, 0.0, sx, cx * cy)
}

/// `dE(r)/dt` along the angle rates `rdot`.
#[inline]
fn rate_axes_rate(r: &Vector3<f64>, rdot: &Vector3<f64>) -> Matrix3<f64> {
    let (sx, cx) = r.x.sin_cos();
    let (sy, cy) = r.y.sin_cos();
    let (xd, yd) = (rdot.x, rdot.y);
    Matrix3::new(0.0, 0.0, cy * yd, 0.0, -sx * xd, -cx * cy * xd + sx * sy * yd, 0.0, cx * xd, -sx * cy * xd - cx * sy * yd)
}

/// The `Rx Ry Rz` angles of a rotation matrix, by atan2 forms (robust away from
/// `ry = +-pi/2`; `ry` in `[-pi/2, pi/2]`, `rx`, `rz` in `(-pi, pi]`).
pub fn chain_angles(r: &Matrix3<f64>) -> Vector3<f64> {
    let rx = (-r[(1, 2)]).atan2(r[(2, 2)]);
    let ry = r[(0, 2)].atan2(r[(1, 2)].hypot(r[(2, 2)]));
    let rz = (-r[(0, 1)]).atan2(r[(0, 0)]);
    Vector3::new(rx, ry, rz)
}

/// `Rx(rx) Ry(ry) Rz(rz)`.
pub fn chain_rotation(r: &Vector3<f64>) -> Matrix3<f64> {
    base_frame(r.x, r.y, r.z).0
}

/// `exp([w]x)` by Rodrigues' formula.
fn rotation_exp(w: &Vector3<f64>) -> Matrix3<f64> {
    let angle = w.norm();
    if angle == 0.0 {
        return Matrix3::identity();
    }
    let k = crate::multibody::spatial::algebra::skew(&(w / angle));
    Matrix3::identity() + k * angle.sin() + k * k * (1.0 - angle.cos())
}

/// The angle nearest to `near` among `angle + 2 pi k`: a mount turning on keeps continuous
/// angles instead of jumping at `+-pi`.
fn unwrap_near(angle: f64, near: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    angle + ((near - angle) / tau).round() * tau
}

/// The deflection map's pieces at one base pose on a turned mount.
struct Turn {
    /// `R_m`.
    r_m: Matrix3<f64>,
    /// `d_r`, the angles of `R_m^T R_b`.
    d_r: Vector3<f64>,
    /// `E(d_r)^-1`.
    e_d_inv: Matrix3<f64>,
    /// `E(r_b)`.
    e_b: Matrix3<f64>,
}

impl Turn {
    /// `J_d`'s rotational block `E(d_r)^-1 R_m^T E(r_b)`.
    fn rotational_jacobian(&self) -> Matrix3<f64> {
        self.e_d_inv * self.r_m.tr_mul(&self.e_b)
    }
}

fn head(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

fn tail(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[3], v[4], v[5])
}

fn join(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

impl Mount {
    /// At rest at the origin: the mount frame is the inertial frame.
    pub const FIXED: Mount = Mount { pose: Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), velocity: Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0) };

    pub fn new(pose: Vector6<f64>, velocity: Vector6<f64>) -> Mount {
        Mount { pose, velocity }
    }

    pub fn is_finite(&self) -> bool {
        self.pose.iter().chain(self.velocity.iter()).all(|v| v.is_finite())
    }

    /// The origin `p_m`.
    pub fn position(&self) -> Vector3<f64> {
        head(&self.pose)
    }

    /// The angles `(rx, ry, rz)`.
    pub fn angles(&self) -> Vector3<f64> {
        tail(&self.pose)
    }

    /// `v_m`, inertial axes.
    pub fn linear_velocity(&self) -> Vector3<f64> {
        head(&self.velocity)
    }

    /// `w_m`, inertial axes.
    pub fn angular_velocity(&self) -> Vector3<f64> {
        tail(&self.velocity)
    }

    /// `R_m`, when the mount is turned at all: exactly zero angles take no trigonometry.
    #[inline]
    pub fn rotation(&self) -> Option<Matrix3<f64>> {
        let r = self.angles();
        (r != Vector3::zeros()).then(|| chain_rotation(&r))
    }

    /// Refuses a mount the model cannot stand on: non-finite numbers, a tilt `|ry|` past
    /// [`crate::limits::MOUNT_TILT`] (the `Rx Ry Rz` chain's singularity at `+-pi/2`), and,
    /// for a task of fewer than three rows, a mount turned or turning out of the tracked
    /// rows' span (a reference given in the mount's frame would then need the rows the task
    /// does not hold: rows `(x, y)` allow rotations about z only).
    pub fn check(&self, task_rows: &[usize]) -> Result<()> {
        if !self.is_finite() {
            return Err(Error::NonFinite { name: "mount pose or velocity".into() });
        }
        crate::limits::MOUNT_TILT.check("mount pose ry", self.pose[4])?;
        if task_rows.len() < 3 {
            // No allocation: this runs at every controller evaluation.
            let untracked = || (0..3).filter(|r| !task_rows.contains(r));
            let names = |rows: &[usize]| rows.iter().map(|r| ["x", "y", "z"][*r]).collect::<Vec<_>>().join(", ");
            let w = self.angular_velocity();
            let rotation = self.rotation().unwrap_or_else(Matrix3::identity);
            for &t in task_rows {
                let turned = w.cross(&Vector3::ith(t, 1.0));
                for u in untracked() {
                    let (tilt, turning) = (rotation[(t, u)].abs().max(rotation[(u, t)].abs()), turned[u].abs());
                    if tilt > MOUNT_PLANE_TOLERANCE || turning > MOUNT_PLANE_TOLERANCE * (1.0 + w.norm()) {
                        return Err(Error::InvalidParameter {
                            name: "mount".into(),
                            reason: format!(
                                "a task of rows ({}) cannot follow a mount turned ({}) or turning ({} rad/s) out of their span; only rotations about the axis normal to it",
                                names(task_rows),
                                g(tilt),
                                g(turning)
                            ),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// The mount `dt` later, moving on with its velocity: `p + v dt`, and the rotation
    /// integrated exactly for a constant angular velocity, `R(t + dt) = exp([w]x dt) R(t)`,
    /// its angles taken nearest to the previous ones. A mount at rest is returned as it is.
    pub fn moved(&self, dt: f64) -> Mount {
        if self.velocity == Vector6::zeros() {
            return *self;
        }
        let position = self.position() + self.linear_velocity() * dt;
        let w = self.angular_velocity();
        let angles = if w == Vector3::zeros() {
            self.angles()
        } else {
            let previous = self.angles();
            let turned = rotation_exp(&(w * dt)) * self.rotation().unwrap_or_else(Matrix3::identity);
            let a = chain_angles(&turned);
            Vector3::new(unwrap_near(a.x, previous.x), a.y, unwrap_near(a.z, previous.z))
        };
        Mount { pose: join(&position, &angles), velocity: self.velocity }
    }

    /// The rotation pieces at base pose `q_b`, for a turned mount.
    fn turn(&self, r_m: Matrix3<f64>, q_b: &Vector6<f64>) -> Turn {
        let r_b = tail(q_b);
        let (rotation_b, e_b) = base_frame(r_b.x, r_b.y, r_b.z);
        let d_r = chain_angles(&r_m.tr_mul(&rotation_b));
        Turn { r_m, d_r, e_d_inv: rate_axes_inverse(&d_r), e_b }
    }

    /// Deflection of the base from the mount and its rate, both in the mount's axes (see the
    /// module's header).
    #[inline]
    pub fn deflection<const NM: usize>(&self, state: &State<NM>) -> (Vector6<f64>, Vector6<f64>) {
        if *self == Mount::FIXED {
            return (state.q.base, state.qd.base);
        }
        let (q, qd) = (&state.q.base, &state.qd.base);
        let (p, v) = (head(q) - self.position(), head(qd) - self.linear_velocity());
        let w_m = self.angular_velocity();
        match self.rotation() {
            None => {
                let rate = if w_m == Vector3::zeros() { tail(qd) } else { tail(qd) - rate_axes_inverse(&tail(q)) * w_m };
                (join(&p, &tail(q)), join(&v, &rate))
            }
            Some(r_m) => {
                let turn = self.turn(r_m, q);
                let w_rel = turn.e_b * tail(qd) - w_m;
                (join(&r_m.tr_mul(&p), &turn.d_r), join(&r_m.tr_mul(&v), &(turn.e_d_inv * r_m.tr_mul(&w_rel))))
            }
        }
    }

    /// `J_d = d(d)/d(q_b)` at base pose `q_b`, or `None` where it is the identity (a mount
    /// with zero angles).
    pub fn deflection_jacobian(&self, q_b: &Vector6<f64>) -> Option<Matrix6<f64>> {
        let r_m = self.rotation()?;
        let rot = self.turn(r_m, q_b).rotational_jacobian();
        let mut j = Matrix6::zeros();
        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&r_m.transpose());
        j.fixed_view_mut::<3, 3>(3, 3).copy_from(&rot);
        Some(j)
    }

    /// `J_d^-1` at base pose `q_b` (`None`: the identity).
    fn deflection_jacobian_inverse(&self, q_b: &Vector6<f64>) -> Option<Matrix6<f64>> {
        let r_m = self.rotation()?;
        let turn = self.turn(r_m, q_b);
        // (E(d)^-1 R_m^T E(r_b))^-1 = E(r_b)^-1 R_m E(d).
        let rot = rate_axes_inverse(&tail(q_b)) * r_m * rate_axes(&turn.d_r);
        let mut j = Matrix6::zeros();
        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&r_m);
        j.fixed_view_mut::<3, 3>(3, 3).copy_from(&rot);
        Some(j)
    }

    /// The curvature of the deflection's chart along the base's rate, `J_d^-1 (Jdot_d qd_b)`
    /// with the mount held still (`Jdot_d qd_b` is the deflection's acceleration when `q_b`
    /// moves at a constant rate), or `None` where `J_d` is constant (a mount with zero
    /// angles: the deflection is then `q_b` shifted). A base acceleration `qdd_b` is the
    /// deflection's `J_d^-1 d'' - ` this.
    pub fn chart_curvature(&self, q_b: &Vector6<f64>, qd_b: &Vector6<f64>) -> Option<Vector6<f64>> {
        let r_m = self.rotation()?;
        let turn = self.turn(r_m, q_b);
        let (r_b, rd_b) = (tail(q_b), tail(qd_b));
        let d_rate = turn.e_d_inv * r_m.tr_mul(&(turn.e_b * rd_b));
        // d/dt (E(d)^-1 R_m^T E(r_b) rd_b) at constant rd_b, through d(E^-1) = -E^-1 dE E^-1.
        let curvature = turn.e_d_inv * (r_m.tr_mul(&(rate_axes_rate(&r_b, &rd_b) * rd_b)) - rate_axes_rate(&turn.d_r, &d_rate) * d_rate);
        let back = rate_axes_inverse(&r_b) * r_m * rate_axes(&turn.d_r) * curvature;
        Some(join(&Vector3::zeros(), &back))
    }

    /// A generalized force given on the deflection (the mount's axes) as one on `q_b`: `J_d^T v`.
    #[inline]
    pub fn to_inertial(&self, q_b: &Vector6<f64>, v: &Vector6<f64>) -> Vector6<f64> {
        match self.rotation() {
            None => *v,
            Some(r_m) => {
                let rot = self.turn(r_m, q_b).rotational_jacobian();
                join(&(r_m * head(v)), &rot.tr_mul(&tail(v)))
            }
        }
    }

    /// Generalized forces on `q_b` (the columns of `m`) as forces on the deflection: `J_d^-T m`.
    pub fn rows_to_mount_axes<const C: usize>(&self, q_b: &Vector6<f64>, m: &SMatrix<f64, 6, C>) -> SMatrix<f64, 6, C> {
        match self.deflection_jacobian_inverse(q_b) {
            None => *m,
            Some(j_inv) => j_inv.transpose() * m,
        }
    }

    /// A matrix over `q_b` (such as `H_b`) as one over the deflection: `J_d^-T M J_d^-1`.
    pub fn matrix_to_mount_axes(&self, q_b: &Vector6<f64>, m: &Matrix6<f64>) -> Matrix6<f64> {
        match self.deflection_jacobian_inverse(q_b) {
            None => *m,
            Some(j_inv) => {
                let out = j_inv.transpose() * m * j_inv;
                // Symmetric matrices stay exactly symmetric.
                if m == &m.transpose() {
                    (out + out.transpose()) * 0.5
                } else {
                    out
                }
            }
        }
    }

    /// The base coordinates' rates of a base at pose `q_b` moving with the mount, as the
    /// dampers see it (at rest relative to it): `(v_m, E(r_b)^-1 w_m)`. As in the planar
    /// mount, the origin's velocity carries no `w_m x (p_b - p_m)` term.
    #[inline]
    pub fn base_velocity(&self, q_b: &Vector6<f64>) -> Vector6<f64> {
        let w_m = self.angular_velocity();
        let rate = if w_m == Vector3::zeros() { Vector3::zeros() } else { rate_axes_inverse(&tail(q_b)) * w_m };
        join(&self.linear_velocity(), &rate)
    }

    /// The deflection and its rate as base coordinates (inertial axes): `J_d^-1 d` and
    /// `J_d^-1 d' = qd_b - ` [`Mount::base_velocity`], equal to `d` and `d'` to first order in
    /// `q_b` (what the coupled law's linearisation takes them for).
    pub fn inertial_deflection<const NM: usize>(&self, state: &State<NM>) -> (Vector6<f64>, Vector6<f64>) {
        let (d, rate) = self.deflection(state);
        match self.deflection_jacobian_inverse(&state.q.base) {
            None => (d, rate),
            Some(j_inv) => (j_inv * d, j_inv * rate),
        }
    }

    /// A base pose given relative to the mount (a deflection in its axes) in the inertial
    /// frame: `T_b = T_m T(d)`.
    pub fn base_pose(&self, deflection: &Vector6<f64>) -> Vector6<f64> {
        if *self == Mount::FIXED {
            return *deflection;
        }
        match self.rotation() {
            None => join(&(self.position() + head(deflection)), &tail(deflection)),
            Some(r_m) => join(&(self.position() + r_m * head(deflection)), &chain_angles(&(r_m * chain_rotation(&tail(deflection))))),
        }
    }

    /// The generalized force `J_d^T L` a load `L = K d + D d'` on the deflection puts on `q_b`,
    /// and the wrench it puts on the mount: `(F, M)`, force and moment about the mount's
    /// origin, both in inertial axes. `F = R_m L_p`; `M = R_m (d_p x S_p) + R_m E(d_r)^-T L_r`,
    /// `S = K d` the springs' part: turning the mount turns the translational springs' axes,
    /// which twists it (`-dV/d(rotation)`); the dampers' translational force is taken to
    /// act through the mount's origin, as in the planar mount.
    pub(crate) fn wrench(&self, q_b: &Vector6<f64>, deflection: &Vector6<f64>, springs: &Vector6<f64>, load: &Vector6<f64>) -> Vector6<f64> {
        let (l_p, l_r, s_p, d_p) = (head(load), tail(load), head(springs), head(deflection));
        let twist = d_p.cross(&s_p);
        match self.rotation() {
            None => {
                let e_inv = rate_axes_inverse(&tail(q_b));
                join(&l_p, &(twist + e_inv.tr_mul(&l_r)))
            }
            Some(r_m) => {
                let turn = self.turn(r_m, q_b);
                join(&(r_m * l_p), &(r_m * (twist + turn.e_d_inv.tr_mul(&l_r))))
            }
        }
    }

    /// The exact tangent of the springs' and dampers' generalized force on `q_b`,
    /// `J_d^T L(d, d')` with `L` the linear `load` map, along the base's `(dq_b, dqd_b)` and the
    /// mount's `(dpose, dvelocity)` (`dmount`'s fields). Written from the deflection's
    /// definition: with `R_d = R_m^T R_b`, a change of the angles turns `R_m` by
    /// `dth_m = E(r_m) dr_m` (inertial axes) and `R_b` by `dth_b = E(r_b) dr_b`, so `R_d` turns by
    /// `R_m^T (dth_b - dth_m)` in the mount's axes and `d(d_r) = E(d_r)^-1` of that; every
    /// `E^-1` moves by `-E^-1 dE E^-1`. One formula for every mount (zero angles are
    /// `R_m = I`, `d_r = r_b`, which the fast paths of [`Mount::deflection`] reproduce).
    pub fn spring_force_tangent(&self, q_b: &Vector6<f64>, qd_b: &Vector6<f64>, dq_b: &Vector6<f64>, dqd_b: &Vector6<f64>, dmount: &Mount, load: impl Fn(&Vector6<f64>, &Vector6<f64>) -> Vector6<f64>) -> Vector6<f64> {
        let (r_m, r_b) = (self.angles(), tail(q_b));
        let rot_m = chain_rotation(&r_m);
        let (rot_b, e_b) = base_frame(r_b.x, r_b.y, r_b.z);
        let rot_d = rot_m.tr_mul(&rot_b);
        let d_r = chain_angles(&rot_d);
        let e_d_inv = rate_axes_inverse(&d_r);
        let (rel_p, rel_v) = (head(q_b) - self.position(), head(qd_b) - self.linear_velocity());
        let w_rel = e_b * tail(qd_b) - self.angular_velocity();
        // The deflection, its rate and the load at the state (as `deflection` computes them).
        let d = join(&rot_m.tr_mul(&rel_p), &d_r);
        let rate_r = e_d_inv * rot_m.tr_mul(&w_rel);
        let rate = join(&rot_m.tr_mul(&rel_v), &rate_r);
        let l = load(&d, &rate);
        // Their tangents.
        let dth_m = rate_axes(&r_m) * tail(&dmount.pose);
        let (dr_b, drd_b) = (tail(dq_b), tail(dqd_b));
        let dth_b = e_b * dr_b;
        let dd_p = rot_m.tr_mul(&(head(dq_b) - head(&dmount.pose) - dth_m.cross(&rel_p)));
        let dd_r = e_d_inv * rot_m.tr_mul(&(dth_b - dth_m));
        let drate_p = rot_m.tr_mul(&(head(dqd_b) - head(&dmount.velocity) - dth_m.cross(&rel_v)));
        let dw_rel = rate_axes_rate(&r_b, &dr_b) * tail(qd_b) + e_b * drd_b - tail(&dmount.velocity);
        let d_omega = rot_m.tr_mul(&(dw_rel - dth_m.cross(&w_rel)));
        let drate_r = e_d_inv * (d_omega - rate_axes_rate(&d_r, &dd_r) * rate_r);
        let dl = load(&join(&dd_p, &dd_r), &join(&drate_p, &drate_r));
        // F = (R_m L_p, E_b^T R_m E_d^-T L_r).
        let (l_p, l_r) = (head(&l), tail(&l));
        let u = e_d_inv.tr_mul(&l_r);
        let rm_u = rot_m * u;
        let df_p = dth_m.cross(&(rot_m * l_p)) + rot_m * head(&dl);
        let du = e_d_inv.tr_mul(&(tail(&dl) - rate_axes_rate(&d_r, &dd_r).tr_mul(&u)));
        let df_r = rate_axes_rate(&r_b, &dr_b).tr_mul(&rm_u) + e_b.tr_mul(&(dth_m.cross(&rm_u))) + e_b.tr_mul(&(rot_m * du));
        join(&df_p, &df_r)
    }

    /// A task point, velocity and acceleration given in the mount frame (a worksite on the
    /// station) in the inertial frame, rows `rows` of the 3-D point (the others zero, which
    /// [`Mount::check`] makes harmless). The mount's own acceleration is not an input, so the
    /// acceleration holds the rotating frame's Coriolis and centripetal terms only.
    pub fn point_to_inertial<const NT: usize>(&self, rows: &[usize; NT], p: &SVector<f64, NT>, v: &SVector<f64, NT>, a: &SVector<f64, NT>) -> (SVector<f64, NT>, SVector<f64, NT>, SVector<f64, NT>) {
        if *self == Mount::FIXED {
            return (*p, *v, *a);
        }
        let embed = |u: &SVector<f64, NT>| {
            let mut out = Vector3::zeros();
            for (i, r) in rows.iter().enumerate() {
                out[*r] = u[i];
            }
            out
        };
        let pick = |u: &Vector3<f64>| SVector::<f64, NT>::from_fn(|i, _| u[rows[i]]);
        let turn = |u: Vector3<f64>| match self.rotation() {
            None => u,
            Some(r_m) => r_m * u,
        };
        let (rp, rv, ra) = (turn(embed(p)), turn(embed(v)), turn(embed(a)));
        let w = self.angular_velocity();
        let position = self.position() + rp;
        let velocity = self.linear_velocity() + w.cross(&rp) + rv;
        let acceleration = ra + (w * 2.0).cross(&rv) + w.cross(&w.cross(&rp));
        (pick(&position), pick(&velocity), pick(&acceleration))
    }

    /// A task vector in inertial axes (rows `rows` of a 3-D vector, the others zero) in the
    /// mount's axes: `R_m^T v`.
    pub fn vector_to_mount_axes<const NT: usize>(&self, rows: &[usize; NT], v: &SVector<f64, NT>) -> SVector<f64, NT> {
        let Some(r_m) = self.rotation() else {
            return *v;
        };
        let mut embedded = Vector3::zeros();
        for (i, r) in rows.iter().enumerate() {
            embedded[*r] = v[i];
        }
        let back = r_m.tr_mul(&embedded);
        SVector::from_fn(|i, _| back[rows[i]])
    }

    /// The opposite of [`Mount::point_to_inertial`] for a position.
    pub fn point_to_mount<const NT: usize>(&self, rows: &[usize; NT], p: &SVector<f64, NT>) -> SVector<f64, NT> {
        let mut relative = Vector3::zeros();
        for (i, r) in rows.iter().enumerate() {
            relative[*r] = p[i] - self.pose[*r];
        }
        let back = match self.rotation() {
            None => relative,
            Some(r_m) => r_m.tr_mul(&relative),
        };
        SVector::from_fn(|i, _| back[rows[i]])
    }
}

/// How far a mount of a task of fewer than three rows may lean out of the rows' span (the
/// rotation's cross entries, the angular velocity's share relative to `1 + |w|`): rounding.
pub const MOUNT_PLANE_TOLERANCE: f64 = 1e-12;

impl MountFrame<N_B> for Mount {
    const FIXED: Mount = Mount::FIXED;

    fn is_finite(&self) -> bool {
        Mount::is_finite(self)
    }

    #[inline]
    fn moved(&self, dt: f64) -> Mount {
        Mount::moved(self, dt)
    }

    #[inline]
    fn velocity(&self, base: &Vector6<f64>) -> Vector6<f64> {
        self.base_velocity(base)
    }

    #[inline]
    fn deflection<const NM: usize>(&self, state: &State<NM>) -> (Vector6<f64>, Vector6<f64>) {
        Mount::deflection(self, state)
    }

    fn inertial_deflection<const NM: usize>(&self, state: &State<NM>) -> (Vector6<f64>, Vector6<f64>) {
        Mount::inertial_deflection(self, state)
    }

    #[inline]
    fn to_inertial(&self, base: &Vector6<f64>, v: &Vector6<f64>) -> Vector6<f64> {
        Mount::to_inertial(self, base, v)
    }

    fn rows_to_mount_axes<const C: usize>(&self, base: &Vector6<f64>, m: &SMatrix<f64, 6, C>) -> SMatrix<f64, 6, C> {
        Mount::rows_to_mount_axes(self, base, m)
    }

    #[inline]
    fn chart_curvature(&self, base: &Vector6<f64>, rate: &Vector6<f64>) -> Option<Vector6<f64>> {
        Mount::chart_curvature(self, base, rate)
    }

    fn matrix_to_mount_axes(&self, base: &Vector6<f64>, m: &Matrix6<f64>) -> Matrix6<f64> {
        Mount::matrix_to_mount_axes(self, base, m)
    }

    fn base_pose(&self, deflection: &Vector6<f64>) -> Vector6<f64> {
        Mount::base_pose(self, deflection)
    }

    fn curves_the_chart(&self) -> bool {
        self.angles() != Vector3::zeros() || self.angular_velocity() != Vector3::zeros()
    }

    fn export_plain(&self, out: &mut impl PlainSink) {
        out.put_all(self.pose.as_slice());
        out.put_all(self.velocity.as_slice());
    }

    fn import_plain(input: &mut PlainSource) -> Result<Mount> {
        let mut mount = Mount::FIXED;
        input.take_into(mount.pose.as_mut_slice())?;
        input.take_into(mount.velocity.as_mut_slice())?;
        if !mount.is_finite() {
            return Err(Error::NonFinite { name: "saved mount".into() });
        }
        Ok(mount)
    }
}

impl<const NT: usize> TaskFrame<NT> for Mount {
    #[inline]
    fn point_to_inertial(&self, rows: &[usize; NT], p: &SVector<f64, NT>, v: &SVector<f64, NT>, a: &SVector<f64, NT>) -> (SVector<f64, NT>, SVector<f64, NT>, SVector<f64, NT>) {
        Mount::point_to_inertial(self, rows, p, v, a)
    }

    fn point_to_mount(&self, rows: &[usize; NT], p: &SVector<f64, NT>) -> SVector<f64, NT> {
        Mount::point_to_mount(self, rows, p)
    }

    fn vector_to_mount_axes(&self, rows: &[usize; NT], v: &SVector<f64, NT>) -> SVector<f64, NT> {
        Mount::vector_to_mount_axes(self, rows, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_axes_and_their_inverse_and_the_angles_round_trip() {
        for r in [Vector3::new(0.3, -0.7, 2.9), Vector3::new(-2.5, 1.2, -0.4), Vector3::new(0.0, 0.0, 0.6)] {
            assert!((rate_axes(&r) * rate_axes_inverse(&r) - Matrix3::identity()).norm() < 1e-14);
            assert!((chain_angles(&chain_rotation(&r)) - r).norm() < 1e-14);
        }
        let w = Vector3::new(0.2, -0.5, 0.9);
        let exp = rotation_exp(&w);
        assert!((exp * exp.transpose() - Matrix3::identity()).norm() < 1e-15);
        assert!((exp * w - w).norm() < 1e-15, "the axis stays put");
    }
}
