//! The spatial station module: one rigid body (mass, centre of mass, 3x3 inertia about it)
//! on springs and dampers to the inertial frame, carrying the arm's 6-DoF mount at a frame of
//! it. The other half of a spatial plant's mount port: it takes the wrench the base springs
//! put on the mount and gives the mount frame's pose and velocity. RK4 with the wrench held
//! over each step, like the planar module ([`crate::sim::station`]).
//!
//! Coordinates: the chain `s = (x, y, z, rx, ry, rz)`, the body frame
//! `Trans(x, y, z) Rx(rx) Ry(ry) Rz(rz)` (q_b's convention); springs `1/2 s^T K s` and
//! dampers `D sdot` act on `s`, diagonal. No gravity (the springs' rest pose is the
//! equilibrium, as for the planar module).
//!
//! Dynamics: Newton-Euler about the body frame's origin in body axes, with the constant 6x6
//! body inertia `M6 = [[m 1, -m [c]x], [m [c]x, I_O]]` (its inverse computed once), then
//! mapped to the chain: `pdd = R a_O`, `rdd = E^-1 (wdot - beta)`, where `w = E(r) rdot` is
//! the body-axes angular velocity of the Rx Ry Rz chain and `beta` its rate terms. This is
//! Lagrange's equation in `s` exactly (the generalized forces `Q = (R F, E^T M)` of a body
//! wrench `(F, M)`, both maps invertible away from `ry = +-pi/2`), but it never forms the
//! orientation-dependent mass matrix `J^T M6 J` nor its Christoffel terms: one constant 6x6
//! product, one 3x3 inverse of `E`.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::error::{check_all_finite, g, Error, Result};
use crate::multibody::spatial::algebra::{rotation_rpy, skew};
use crate::params::station::STATION_SINGULARITY_COS;

pub use crate::params::SpatialStationParams;

/// The mount frame as the port gives it: its origin and the Rx Ry Rz angles of its
/// orientation in the inertial frame, the origin's velocity and the angular velocity in
/// inertial axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MountMotion {
    pub pose: Vector6<f64>,
    pub velocity: Vector6<f64>,
}

/// The spatial station's state and the wrench it holds over a step.
#[derive(Debug, Clone, PartialEq)]
pub struct Station6 {
    params: SpatialStationParams,
    /// `M6^-1` (body axes, about the body origin; order: linear, angular).
    inverse_inertia: Matrix6<f64>,
    /// `M6` itself, for the kinetic energy.
    inertia: Matrix6<f64>,
    /// The mount frame in the body frame.
    mount_offset: Vector3<f64>,
    mount_rotation: Matrix3<f64>,
    /// Whether the mount frame is turned from the body frame (if not, its angles are the body's).
    mount_turned: bool,
    pose: Vector6<f64>,
    velocity: Vector6<f64>,
    time: f64,
    /// The mount's wrench on the module: force, inertial axes; moment about the mount
    /// origin, inertial axes. Held over a step.
    wrench: Vector6<f64>,
}

/// `Rx(a) Ry(b) Rz(c)`.
fn chain_rotation(r: &Vector3<f64>) -> Matrix3<f64> {
    let (sa, ca) = r.x.sin_cos();
    let (sb, cb) = r.y.sin_cos();
    let (sc, cc) = r.z.sin_cos();
    Matrix3::new(cb * cc, -cb * sc, sb, ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb, sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb)
}

/// The body-axes rate map of the Rx Ry Rz chain, `w_body = E(r) rdot`; `det E = cos ry`.
pub fn body_rate_map(r: &Vector3<f64>) -> Matrix3<f64> {
    let (sb, cb) = r.y.sin_cos();
    let (sc, cc) = r.z.sin_cos();
    Matrix3::new(cc * cb, sc, 0.0, -sc * cb, cc, 0.0, sb, 0.0, 1.0)
}

/// The inertial-axes rate map of the Rx Ry Rz chain, `w = R(r) E(r) rdot`: the angles'
/// rates to the angular velocity the port gives.
pub fn inertial_rate_map(r: &Vector3<f64>) -> Matrix3<f64> {
    chain_rotation(r) * body_rate_map(r)
}

/// The Rx Ry Rz angles of a rotation (`ry` in `[-pi/2, pi/2]`, the others in `(-pi, pi]`).
pub fn chain_angles(r: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new((-r[(1, 2)]).atan2(r[(2, 2)]), r[(0, 2)].clamp(-1.0, 1.0).asin(), (-r[(0, 1)]).atan2(r[(0, 0)]))
}

/// The refusal near the chain's singularity.
fn singular(ry: f64) -> Error {
    Error::Diverged { time: f64::NAN, cause: format!("station at ry = {} rad, the chain singularity ry = +-pi/2 (|cos ry| below {})", g(ry), g(STATION_SINGULARITY_COS)) }
}

impl Station6 {
    pub fn new(params: SpatialStationParams, time: f64) -> Result<Self> {
        params.validate()?;
        if !time.is_finite() {
            return Err(Error::NonFinite { name: "start time".into() });
        }
        let body = params.body();
        let c = Vector3::from(body.com);
        let m = body.mass;
        let cx = skew(&c);
        // I_O = I_c + m [c]x^T [c]x: the inertia about the body origin.
        let inertia_origin = body.inertia_matrix() - cx * cx * m;
        let mut inertia = Matrix6::zeros();
        inertia.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * m));
        inertia.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-cx * m));
        inertia.fixed_view_mut::<3, 3>(3, 0).copy_from(&(cx * m));
        inertia.fixed_view_mut::<3, 3>(3, 3).copy_from(&inertia_origin);
        let inverse_inertia = inertia.cholesky().map(|ch| ch.inverse()).ok_or_else(|| Error::InvalidParameter { name: "station.inertia".into(), reason: "the module's 6x6 inertia is not positive definite".into() })?;
        let rpy = Vector3::from(params.mount_at.rpy);
        Ok(Station6 {
            params,
            inverse_inertia,
            inertia,
            mount_offset: Vector3::from(params.mount_at.xyz),
            mount_rotation: rotation_rpy(&rpy),
            mount_turned: rpy != Vector3::zeros(),
            pose: Vector6::from(params.initial_pose),
            velocity: Vector6::zeros(),
            time,
            wrench: Vector6::zeros(),
        })
    }

    pub fn params(&self) -> &SpatialStationParams {
        &self.params
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// The chain coordinates `s`.
    pub fn pose(&self) -> &Vector6<f64> {
        &self.pose
    }

    /// Their rates `sdot`.
    pub fn velocity(&self) -> &Vector6<f64> {
        &self.velocity
    }

    /// The wrench held (force, inertial axes; moment about the mount origin, inertial axes).
    pub fn wrench(&self) -> &Vector6<f64> {
        &self.wrench
    }

    /// Sets the state directly (tests, a master's restart): `s` and `sdot`, checked.
    pub fn set_state(&mut self, pose: Vector6<f64>, velocity: Vector6<f64>) -> Result<()> {
        check_all_finite("station pose", pose.as_slice())?;
        check_all_finite("station velocity", velocity.as_slice())?;
        if pose[4].cos().abs() < STATION_SINGULARITY_COS {
            return Err(singular(pose[4]));
        }
        self.pose = pose;
        self.velocity = velocity;
        Ok(())
    }

    /// The wrench the arm's mount puts on the module (the plant's mount force), held from now on.
    pub fn set_wrench(&mut self, wrench: Vector6<f64>) -> Result<()> {
        check_all_finite("station wrench", wrench.as_slice())?;
        self.wrench = wrench;
        Ok(())
    }

    /// `(sdot, sddot)` at a state with the held wrench.
    fn acceleration(&self, s: &Vector6<f64>, sd: &Vector6<f64>) -> Result<Vector6<f64>> {
        let p = &self.params;
        let r = s.fixed_rows::<3>(3).into_owned();
        let rd = sd.fixed_rows::<3>(3).into_owned();
        if r.y.cos().abs() < STATION_SINGULARITY_COS {
            return Err(singular(r.y));
        }
        let rot = chain_rotation(&r);
        let e = body_rate_map(&r);
        let e_inv = e.try_inverse().ok_or_else(|| singular(r.y))?;
        let w = e * rd;
        // The chain's rate terms, joint by joint (X then Y then Z), in each joint's frame:
        // the rotated parent rate crossed with the joint's own.
        let (sb, cb) = r.y.sin_cos();
        let (sc, cc) = r.z.sin_cos();
        let w1_in_y = Vector3::new(cb * rd.x, 0.0, sb * rd.x); // Ry^T (rx_dot ex)
        let bias_y = w1_in_y.cross(&(Vector3::y() * rd.y));
        let rz_t = |v: &Vector3<f64>| Vector3::new(cc * v.x + sc * v.y, -sc * v.x + cc * v.y, v.z);
        let w2_in_z = rz_t(&(w1_in_y + Vector3::y() * rd.y));
        let beta = rz_t(&bias_y) + w2_in_z.cross(&(Vector3::z() * rd.z));
        // Generalized spring and damper forces on s, to a body wrench about the origin.
        let q = -(Vector6::from(p.stiffness).component_mul(s) + Vector6::from(p.damping).component_mul(sd));
        let force_w = self.wrench.fixed_rows::<3>(0).into_owned();
        let moment_w = self.wrench.fixed_rows::<3>(3).into_owned();
        let force_b = rot.transpose() * (q.fixed_rows::<3>(0) + force_w);
        let moment_b = e_inv.transpose() * q.fixed_rows::<3>(3) + rot.transpose() * moment_w + self.mount_offset.cross(&(rot.transpose() * force_w));
        // Newton-Euler's velocity terms: m w x (w x c) and w x I_O w.
        let body = p.body();
        let c = Vector3::from(body.com);
        let i_o = self.inertia.fixed_view::<3, 3>(3, 3).into_owned();
        let mut rhs = Vector6::zeros();
        rhs.fixed_rows_mut::<3>(0).copy_from(&(force_b - w.cross(&w.cross(&c)) * body.mass));
        rhs.fixed_rows_mut::<3>(3).copy_from(&(moment_b - w.cross(&(i_o * w))));
        let a = self.inverse_inertia * rhs;
        let mut sdd = Vector6::zeros();
        sdd.fixed_rows_mut::<3>(0).copy_from(&(rot * a.fixed_rows::<3>(0)));
        sdd.fixed_rows_mut::<3>(3).copy_from(&(e_inv * (a.fixed_rows::<3>(3) - beta)));
        Ok(sdd)
    }

    /// Model Exchange: takes the master's time (the dynamics are autonomous; nothing moves).
    pub fn set_time(&mut self, time: f64) -> Result<()> {
        if !time.is_finite() {
            return Err(Error::NonFinite { name: "time".into() });
        }
        self.time = time;
        Ok(())
    }

    /// The accelerations `sddot` at the current state with the held wrench: what each RK4
    /// stage of [`Station6::advance_to`] evaluates.
    pub fn acceleration_now(&self) -> Result<Vector6<f64>> {
        self.acceleration(&self.pose, &self.velocity)
    }

    /// The exact tangent of [`Station6::acceleration_now`] along `(ds, dsdot, dwrench)`,
    /// forward-mode through every line of the Newton-Euler map: the rotation turns by
    /// `R [E ds_r]x` (body axes), `E^-1` by `-E^-1 dE E^-1`, the rate terms by the product rule.
    pub fn acceleration_tangent(&self, ds: &Vector6<f64>, dsd: &Vector6<f64>, dwrench: &Vector6<f64>) -> Result<Vector6<f64>> {
        let p = &self.params;
        let (s, sd) = (&self.pose, &self.velocity);
        let r = s.fixed_rows::<3>(3).into_owned();
        let rd = sd.fixed_rows::<3>(3).into_owned();
        if r.y.cos().abs() < STATION_SINGULARITY_COS {
            return Err(singular(r.y));
        }
        let (dr, drd) = (ds.fixed_rows::<3>(3).into_owned(), dsd.fixed_rows::<3>(3).into_owned());
        let rot = chain_rotation(&r);
        let e = body_rate_map(&r);
        let e_inv = e.try_inverse().ok_or_else(|| singular(r.y))?;
        let (sb, cb) = r.y.sin_cos();
        let (sc, cc) = r.z.sin_cos();
        // dE along dr (E depends on ry, rz).
        let de = Matrix3::new(-cc * sb * dr.y - sc * cb * dr.z, cc * dr.z, 0.0, sc * sb * dr.y - cc * cb * dr.z, -sc * dr.z, 0.0, cb * dr.y, 0.0, 0.0);
        let de_inv = -(e_inv * de * e_inv);
        let dth = e * dr; // body axes
        let w = e * rd;
        let dw = de * rd + e * drd;
        // The rate terms and their tangent.
        let y = Vector3::y();
        let w1 = Vector3::new(cb * rd.x, 0.0, sb * rd.x);
        let dw1 = Vector3::new(-sb * dr.y * rd.x + cb * drd.x, 0.0, cb * dr.y * rd.x + sb * drd.x);
        let bias_y = w1.cross(&(y * rd.y));
        let dbias_y = dw1.cross(&(y * rd.y)) + w1.cross(&(y * drd.y));
        let rz_t = |v: &Vector3<f64>| Vector3::new(cc * v.x + sc * v.y, -sc * v.x + cc * v.y, v.z);
        let rz_t_rate = |v: &Vector3<f64>| Vector3::new(-sc * v.x + cc * v.y, -cc * v.x - sc * v.y, 0.0) * dr.z;
        let w2 = rz_t(&(w1 + y * rd.y));
        let dw2 = rz_t_rate(&(w1 + y * rd.y)) + rz_t(&(dw1 + y * drd.y));
        let beta = rz_t(&bias_y) + w2.cross(&(Vector3::z() * rd.z));
        let dbeta = rz_t_rate(&bias_y) + rz_t(&dbias_y) + dw2.cross(&(Vector3::z() * rd.z)) + w2.cross(&(Vector3::z() * drd.z));
        // Generalized spring and damper forces and the wrench, to a body wrench.
        let (k, d) = (Vector6::from(p.stiffness), Vector6::from(p.damping));
        let q = -(k.component_mul(s) + d.component_mul(sd));
        let dq = -(k.component_mul(ds) + d.component_mul(dsd));
        let (q_p, q_r, dq_p, dq_r) = (q.fixed_rows::<3>(0).into_owned(), q.fixed_rows::<3>(3).into_owned(), dq.fixed_rows::<3>(0).into_owned(), dq.fixed_rows::<3>(3).into_owned());
        let (force_w, moment_w) = (self.wrench.fixed_rows::<3>(0).into_owned(), self.wrench.fixed_rows::<3>(3).into_owned());
        let (dforce_w, dmoment_w) = (dwrench.fixed_rows::<3>(0).into_owned(), dwrench.fixed_rows::<3>(3).into_owned());
        // d(R^T v) = -dth x (R^T v) + R^T dv.
        let turn_back = |v: &Vector3<f64>, dv: &Vector3<f64>| -dth.cross(&rot.tr_mul(v)) + rot.tr_mul(dv);
        let dforce_b = turn_back(&(q_p + force_w), &(dq_p + dforce_w));
        let dmoment_b = de_inv.tr_mul(&q_r) + e_inv.tr_mul(&dq_r) + turn_back(&moment_w, &dmoment_w) + self.mount_offset.cross(&turn_back(&force_w, &dforce_w));
        let body = p.body();
        let c = Vector3::from(body.com);
        let i_o = self.inertia.fixed_view::<3, 3>(3, 3).into_owned();
        let force_b = rot.tr_mul(&(q_p + force_w));
        let moment_b = e_inv.tr_mul(&q_r) + rot.tr_mul(&moment_w) + self.mount_offset.cross(&rot.tr_mul(&force_w));
        let mut rhs = Vector6::zeros();
        rhs.fixed_rows_mut::<3>(0).copy_from(&(force_b - w.cross(&w.cross(&c)) * body.mass));
        rhs.fixed_rows_mut::<3>(3).copy_from(&(moment_b - w.cross(&(i_o * w))));
        let mut drhs = Vector6::zeros();
        drhs.fixed_rows_mut::<3>(0).copy_from(&(dforce_b - (dw.cross(&w.cross(&c)) + w.cross(&dw.cross(&c))) * body.mass));
        drhs.fixed_rows_mut::<3>(3).copy_from(&(dmoment_b - dw.cross(&(i_o * w)) - w.cross(&(i_o * dw))));
        let a = self.inverse_inertia * rhs;
        let da = self.inverse_inertia * drhs;
        let (a_lin, a_ang, da_lin, da_ang) = (a.fixed_rows::<3>(0).into_owned(), a.fixed_rows::<3>(3).into_owned(), da.fixed_rows::<3>(0).into_owned(), da.fixed_rows::<3>(3).into_owned());
        let mut dsdd = Vector6::zeros();
        dsdd.fixed_rows_mut::<3>(0).copy_from(&(rot * (dth.cross(&a_lin) + da_lin)));
        dsdd.fixed_rows_mut::<3>(3).copy_from(&(de_inv * (a_ang - beta) + e_inv * (da_ang - dbeta)));
        Ok(dsdd)
    }

    /// One RK4 step to `t_next` with the wrench held. An error leaves the station as it was.
    pub fn advance_to(&mut self, t_next: f64) -> Result<()> {
        let h = t_next - self.time;
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::InvalidParameter { name: "t_next".into(), reason: format!("must be after the current time {}, got {t_next}", self.time) });
        }
        let at = |e: Error| match e {
            Error::Diverged { cause, .. } => Error::Diverged { time: t_next, cause },
            other => other,
        };
        let (p0, v0) = (self.pose, self.velocity);
        let k1 = (v0, self.acceleration(&p0, &v0).map_err(at)?);
        let s2 = (p0 + k1.0 * (h / 2.0), v0 + k1.1 * (h / 2.0));
        let k2 = (s2.1, self.acceleration(&s2.0, &s2.1).map_err(at)?);
        let s3 = (p0 + k2.0 * (h / 2.0), v0 + k2.1 * (h / 2.0));
        let k3 = (s3.1, self.acceleration(&s3.0, &s3.1).map_err(at)?);
        let s4 = (p0 + k3.0 * h, v0 + k3.1 * h);
        let k4 = (s4.1, self.acceleration(&s4.0, &s4.1).map_err(at)?);
        let pose = p0 + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (h / 6.0);
        let velocity = v0 + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (h / 6.0);
        if !(pose.iter().chain(velocity.iter()).all(|v| v.is_finite())) {
            return Err(Error::Diverged { time: t_next, cause: "non-finite station state".into() });
        }
        // Through the singularity within one step (cos ry changed sign): refused as well.
        if pose[4].cos().abs() < STATION_SINGULARITY_COS || pose[4].cos().signum() != p0[4].cos().signum() {
            return Err(at(singular(pose[4])));
        }
        self.pose = pose;
        self.velocity = velocity;
        self.time = t_next;
        Ok(())
    }

    /// The body's twist in body axes at its origin: `(R^T pdot, E rdot)`.
    fn body_twist(&self) -> Vector6<f64> {
        let r = self.pose.fixed_rows::<3>(3).into_owned();
        let rot = chain_rotation(&r);
        let mut v = Vector6::zeros();
        v.fixed_rows_mut::<3>(0).copy_from(&(rot.transpose() * self.velocity.fixed_rows::<3>(0)));
        v.fixed_rows_mut::<3>(3).copy_from(&(body_rate_map(&r) * self.velocity.fixed_rows::<3>(3)));
        v
    }

    /// Kinetic plus spring energy of the module, J.
    pub fn energy(&self) -> f64 {
        let v = self.body_twist();
        0.5 * v.dot(&(self.inertia * v)) + 0.5 * self.pose.dot(&Vector6::from(self.params.stiffness).component_mul(&self.pose))
    }

    /// Where the arm's mount is: the mount frame's origin and Rx Ry Rz angles, the origin's
    /// velocity and the angular velocity, inertial axes. Unturned (`mount_at.rpy` zero), the
    /// mount's angles are the module's own coordinates, unwrapped.
    pub fn mount(&self) -> MountMotion {
        let r = self.pose.fixed_rows::<3>(3).into_owned();
        let rot = chain_rotation(&r);
        let offset = rot * self.mount_offset;
        let w = rot * (body_rate_map(&r) * self.velocity.fixed_rows::<3>(3));
        let angles = if self.mount_turned { chain_angles(&(rot * self.mount_rotation)) } else { r };
        let mut pose = Vector6::zeros();
        pose.fixed_rows_mut::<3>(0).copy_from(&(self.pose.fixed_rows::<3>(0) + offset));
        pose.fixed_rows_mut::<3>(3).copy_from(&angles);
        let mut velocity = Vector6::zeros();
        velocity.fixed_rows_mut::<3>(0).copy_from(&(self.velocity.fixed_rows::<3>(0) + w.cross(&offset)));
        velocity.fixed_rows_mut::<3>(3).copy_from(&w);
        MountMotion { pose, velocity }
    }

    /// The generalized force on `s` of the held wrench (what `K s` balances at rest).
    pub fn generalized_force(&self) -> Vector6<f64> {
        let r = self.pose.fixed_rows::<3>(3).into_owned();
        let rot = chain_rotation(&r);
        let force_w = self.wrench.fixed_rows::<3>(0).into_owned();
        // The moment about the body origin, inertial axes; its work on the inertial angular
        // velocity R E rdot.
        let moment_o = self.wrench.fixed_rows::<3>(3) + (rot * self.mount_offset).cross(&force_w);
        let mut q = Vector6::zeros();
        q.fixed_rows_mut::<3>(0).copy_from(&force_w);
        q.fixed_rows_mut::<3>(3).copy_from(&(inertial_rate_map(&r).transpose() * moment_o));
        q
    }
}

/// Plain-number export/import of the station's evolving part (pose, velocity, time, held
/// wrench), so a saved station continues bitwise.
impl Station6 {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        out.put_all(self.pose.as_slice());
        out.put_all(self.velocity.as_slice());
        out.put(self.time);
        out.put_all(self.wrench.as_slice());
    }

    /// Restores what [`Station6::export_plain`] wrote; refuses non-finite numbers and a pose
    /// at the chain's singularity, and leaves the station as it was on any error.
    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        let mut restored = self.clone();
        input.take_into(restored.pose.as_mut_slice())?;
        input.take_into(restored.velocity.as_mut_slice())?;
        restored.time = input.take()?;
        input.take_into(restored.wrench.as_mut_slice())?;
        if !(restored.pose.iter().chain(restored.velocity.iter()).chain(restored.wrench.iter()).all(|v| v.is_finite()) && restored.time.is_finite()) {
            return Err(Error::NonFinite { name: "saved station state".into() });
        }
        if restored.pose[4].cos().abs() < STATION_SINGULARITY_COS {
            return Err(Error::InvalidParameter { name: "saved station state".into(), reason: format!("ry = {} rad is at the chain's singularity", g(restored.pose[4])) });
        }
        *self = restored;
        Ok(())
    }
}
