//! The planar mount: the springs' far end as a pose `(x, y, theta)` and a velocity
//! `(vx, vy, omega)` in the inertial frame.

use nalgebra::{Matrix3, SMatrix, Vector2, Vector3};

use super::{State, N_B, N_T};
use crate::error::{Error, Result};
use crate::multibody::{MountFrame, TaskFrame};
use crate::state_io::{PlainSink, PlainSource};

/// The far end of the base springs: the point of a larger structure (a station) the base is
/// mounted on. `pose = (x, y, theta)` and `velocity = (vx, vy, omega)` in the inertial frame,
/// held over a step like every input. The springs act along the mount's own axes on the
/// deflection `q_b - pose`; `q_b` stays the base root's pose in the inertial frame. The
/// default, [`Mount::FIXED`], is the paper's ground: at rest at the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    pub pose: Vector3<f64>,
    pub velocity: Vector3<f64>,
}

impl Default for Mount {
    fn default() -> Self {
        Mount::FIXED
    }
}

impl Mount {
    /// At rest at the origin: the mount frame is the inertial frame.
    pub const FIXED: Mount = Mount { pose: Vector3::new(0.0, 0.0, 0.0), velocity: Vector3::new(0.0, 0.0, 0.0) };

    pub fn is_finite(&self) -> bool {
        self.pose.iter().chain(self.velocity.iter()).all(|v| v.is_finite())
    }

    /// The mount `dt` later, moving on with its velocity (how a plant holds it over a step).
    /// A mount at rest is returned as it is.
    #[inline]
    pub fn moved(&self, dt: f64) -> Mount {
        if self.velocity == Vector3::zeros() {
            *self
        } else {
            Mount { pose: self.pose + self.velocity * dt, velocity: self.velocity }
        }
    }

    /// Rotation of the mount's axes, when they are turned at all. Exactly zero takes no
    /// trigonometry, so the fixed mount reproduces the ground-anchored plant bit for bit.
    #[inline]
    fn rotation(&self) -> Option<(f64, f64)> {
        (self.pose.z != 0.0).then(|| self.pose.z.sin_cos())
    }

    /// `(x, y, th)` in the inertial frame to the mount's axes (the angle is unchanged).
    #[inline]
    pub fn to_mount_axes(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match self.rotation() {
            None => *v,
            Some((s, c)) => Vector3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z),
        }
    }

    /// `(x, y, th)` in the mount's axes to the inertial frame.
    #[inline]
    pub fn to_inertial(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match self.rotation() {
            None => *v,
            Some((s, c)) => Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z),
        }
    }

    /// A matrix over `(x, y, th)` (such as `H_b`) from the inertial axes to the mount's:
    /// `R^T M R` with `R` the mount's rotation.
    pub fn matrix_to_mount_axes(&self, m: &Matrix3<f64>) -> Matrix3<f64> {
        match self.rotation() {
            None => *m,
            Some((s, c)) => {
                let r = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
                r.transpose() * m * r
            }
        }
    }

    /// Deflection of the base root from the mount and its rate, both in the mount's axes.
    /// The rate is the relative velocity turned into those axes (what a damper between the
    /// two points sees).
    #[inline]
    pub fn deflection<const NM: usize>(&self, state: &State<NM>) -> (Vector3<f64>, Vector3<f64>) {
        (self.to_mount_axes(&(state.q.base - self.pose)), self.to_mount_axes(&(state.qd.base - self.velocity)))
    }

    /// A base pose given relative to the mount (deflection in the mount's axes) in the inertial frame.
    pub fn base_pose(&self, deflection: &Vector3<f64>) -> Vector3<f64> {
        self.pose + self.to_inertial(deflection)
    }

    /// A point, velocity and acceleration given in the mount frame (a worksite on the
    /// station) in the inertial frame. The mount's own acceleration is not an input, so the
    /// acceleration holds the rotating frame's Coriolis and centripetal terms only.
    pub fn point_to_inertial(&self, p: &Vector2<f64>, v: &Vector2<f64>, a: &Vector2<f64>) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        if *self == Mount::FIXED {
            return (*p, *v, *a);
        }
        let turn = |u: &Vector2<f64>| {
            let w = self.to_inertial(&Vector3::new(u.x, u.y, 0.0));
            Vector2::new(w.x, w.y)
        };
        let cross = |w: f64, u: &Vector2<f64>| Vector2::new(-w * u.y, w * u.x);
        let omega = self.velocity.z;
        let (rp, rv, ra) = (turn(p), turn(v), turn(a));
        let position = self.pose.xy() + rp;
        let velocity = self.velocity.xy() + cross(omega, &rp) + rv;
        let acceleration = ra + cross(2.0 * omega, &rv) - rp * (omega * omega);
        (position, velocity, acceleration)
    }

    /// The opposite of [`Mount::point_to_inertial`] for a position.
    pub fn point_to_mount(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let w = self.to_mount_axes(&Vector3::new(p.x - self.pose.x, p.y - self.pose.y, 0.0));
        Vector2::new(w.x, w.y)
    }
}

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
    fn velocity(&self, _base: &Vector3<f64>) -> Vector3<f64> {
        self.velocity
    }

    #[inline]
    fn deflection<const NM: usize>(&self, state: &State<NM>) -> (Vector3<f64>, Vector3<f64>) {
        Mount::deflection(self, state)
    }

    #[inline]
    fn inertial_deflection<const NM: usize>(&self, state: &State<NM>) -> (Vector3<f64>, Vector3<f64>) {
        (state.q.base - self.pose, state.qd.base - self.velocity)
    }

    #[inline]
    fn to_inertial(&self, _base: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        Mount::to_inertial(self, v)
    }

    /// The planar deflection is affine in `q_b`: no curvature.
    fn chart_curvature(&self, _base: &Vector3<f64>, _rate: &Vector3<f64>) -> Option<Vector3<f64>> {
        None
    }

    fn rows_to_mount_axes<const C: usize>(&self, _base: &Vector3<f64>, m: &SMatrix<f64, 3, C>) -> SMatrix<f64, 3, C> {
        match self.rotation() {
            None => *m,
            Some(_) => SMatrix::from_fn(|r, c| self.to_mount_axes(&m.column(c).into_owned())[r]),
        }
    }

    fn matrix_to_mount_axes(&self, _base: &Vector3<f64>, m: &Matrix3<f64>) -> Matrix3<f64> {
        Mount::matrix_to_mount_axes(self, m)
    }

    fn base_pose(&self, deflection: &Vector3<f64>) -> Vector3<f64> {
        Mount::base_pose(self, deflection)
    }

    /// Never: turning the plane's mount turns the deflection's axes by a constant rotation.
    fn curves_the_chart(&self) -> bool {
        false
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

impl TaskFrame<N_T> for Mount {
    fn point_to_inertial(&self, _rows: &[usize; N_T], p: &Vector2<f64>, v: &Vector2<f64>, a: &Vector2<f64>) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        Mount::point_to_inertial(self, p, v, a)
    }

    fn point_to_mount(&self, _rows: &[usize; N_T], p: &Vector2<f64>) -> Vector2<f64> {
        Mount::point_to_mount(self, p)
    }

    fn vector_to_mount_axes(&self, _rows: &[usize; N_T], v: &Vector2<f64>) -> Vector2<f64> {
        let w = self.to_mount_axes(&Vector3::new(v.x, v.y, 0.0));
        Vector2::new(w.x, w.y)
    }
}
