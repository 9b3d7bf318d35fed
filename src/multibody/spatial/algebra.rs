//! Spatial vectors and inertias, all in world axes and about the world origin.
//!
//! A motion vector (a twist) is `(w, v)`: the angular velocity and the velocity of the
//! body point that passes through the origin. A force vector is `(n, f)`: the moment about
//! the origin and the force. With every quantity about one fixed point, joint axes are
//! just vectors (`s = (a, p x a)` for a revolute joint through `p`), and moving a body
//! rigidly by the twist `d` changes a motion vector `m` it carries by `d x m` and a force
//! `f` by `d x* f` (Featherstone's world-frame formulation).

use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

use nalgebra::{Matrix3, Vector3};

/// A motion or force vector in world axes about the world origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialVector {
    pub angular: Vector3<f64>,
    pub linear: Vector3<f64>,
}

impl Default for SpatialVector {
    fn default() -> Self {
        Self::ZERO
    }
}

impl SpatialVector {
    pub const ZERO: SpatialVector = SpatialVector { angular: Vector3::new(0.0, 0.0, 0.0), linear: Vector3::new(0.0, 0.0, 0.0) };

    #[inline(always)]
    pub fn new(angular: Vector3<f64>, linear: Vector3<f64>) -> Self {
        SpatialVector { angular, linear }
    }

    /// The motion subspace of a revolute joint with unit axis `axis` through `point`.
    #[inline(always)]
    pub fn revolute(axis: Vector3<f64>, point: &Vector3<f64>) -> Self {
        SpatialVector { angular: axis, linear: point.cross(&axis) }
    }

    /// The motion subspace of a prismatic joint along `axis`.
    #[inline(always)]
    pub fn prismatic(axis: Vector3<f64>) -> Self {
        SpatialVector { angular: Vector3::zeros(), linear: axis }
    }

    /// The pairing of a motion with a force (power): `w . n + v . f`.
    #[inline(always)]
    pub fn dot(&self, other: &SpatialVector) -> f64 {
        self.angular.dot(&other.angular) + self.linear.dot(&other.linear)
    }

    /// `self x m` for a motion `m`: `(w x w_m, w x v_m + v x w_m)`.
    #[inline(always)]
    pub fn cross_motion(&self, m: &SpatialVector) -> SpatialVector {
        SpatialVector { angular: self.angular.cross(&m.angular), linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular) }
    }

    /// `self x* f` for a force `f`: `(w x n + v x f, w x f)`.
    #[inline(always)]
    pub fn cross_force(&self, f: &SpatialVector) -> SpatialVector {
        SpatialVector { angular: self.angular.cross(&f.angular) + self.linear.cross(&f.linear), linear: self.angular.cross(&f.linear) }
    }

    /// Velocity (or, for an acceleration, the spatial acceleration's linear part) at the
    /// point `p`: `v + w x p`.
    #[inline(always)]
    pub fn at_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.linear + self.angular.cross(p)
    }

    /// `(n - p x f)`: the moment of a force about the point `p` instead of the origin.
    #[inline(always)]
    pub fn moment_about(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.angular - p.cross(&self.linear)
    }
}

impl Add for SpatialVector {
    type Output = SpatialVector;
    #[inline(always)]
    fn add(self, o: SpatialVector) -> SpatialVector {
        SpatialVector { angular: self.angular + o.angular, linear: self.linear + o.linear }
    }
}

impl Sub for SpatialVector {
    type Output = SpatialVector;
    #[inline(always)]
    fn sub(self, o: SpatialVector) -> SpatialVector {
        SpatialVector { angular: self.angular - o.angular, linear: self.linear - o.linear }
    }
}

impl Neg for SpatialVector {
    type Output = SpatialVector;
    #[inline(always)]
    fn neg(self) -> SpatialVector {
        SpatialVector { angular: -self.angular, linear: -self.linear }
    }
}

impl Mul<f64> for SpatialVector {
    type Output = SpatialVector;
    #[inline(always)]
    fn mul(self, k: f64) -> SpatialVector {
        SpatialVector { angular: self.angular * k, linear: self.linear * k }
    }
}

impl AddAssign for SpatialVector {
    #[inline(always)]
    fn add_assign(&mut self, o: SpatialVector) {
        self.angular += o.angular;
        self.linear += o.linear;
    }
}

impl SubAssign for SpatialVector {
    #[inline(always)]
    fn sub_assign(&mut self, o: SpatialVector) {
        self.angular -= o.angular;
        self.linear -= o.linear;
    }
}

/// A rigid body's spatial inertia about the world origin in compact form: mass `m`, first
/// moment `h = m c` (`c` the centre of mass) and rotational inertia about the origin
/// `I_O = I_c + m (|c|^2 1 - c c^T)`. Sums of these are composite inertias. The same form
/// with zero mass holds an inertia's rate of change ([`SpatialInertia::rate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialInertia {
    pub mass: f64,
    pub first_moment: Vector3<f64>,
    pub rotational: Matrix3<f64>,
}

impl Default for SpatialInertia {
    fn default() -> Self {
        Self::ZERO
    }
}

impl SpatialInertia {
    pub const ZERO: SpatialInertia = SpatialInertia { mass: 0.0, first_moment: Vector3::new(0.0, 0.0, 0.0), rotational: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) };

    /// A body of mass `mass` with its centre of mass at `com` and inertia `inertia_com`
    /// about it, both in world axes.
    #[inline(always)]
    pub fn from_body(mass: f64, com: &Vector3<f64>, inertia_com: &Matrix3<f64>) -> Self {
        let h = com * mass;
        let mut rotational = inertia_com - h * com.transpose();
        let d = h.dot(com);
        rotational[(0, 0)] += d;
        rotational[(1, 1)] += d;
        rotational[(2, 2)] += d;
        SpatialInertia { mass, first_moment: h, rotational }
    }

    /// The momentum (a force vector) of a body moving with the twist `v`:
    /// `(I_O w + h x v, m v + w x h)`.
    #[inline(always)]
    pub fn apply(&self, v: &SpatialVector) -> SpatialVector {
        SpatialVector {
            angular: self.rotational * v.angular + self.first_moment.cross(&v.linear),
            linear: v.linear * self.mass + v.angular.cross(&self.first_moment),
        }
    }

    /// The rate of change of this inertia when its body moves with the twist `d`,
    /// `d x* I - I d x`, in the same compact form (its mass part is zero):
    /// `h' = w x h + m v`, `I_O' = [w]x I_O - I_O [w]x - ([v]x [h]x + [h]x [v]x)`.
    #[inline(always)]
    pub fn rate(&self, d: &SpatialVector) -> SpatialInertia {
        let w = &d.angular;
        let v = &d.linear;
        let h = &self.first_moment;
        // X = [w]x I_O, column by column; [w]x I_O - I_O [w]x = X + X^T as I_O is symmetric.
        let i = &self.rotational;
        let x = Matrix3::from_columns(&[w.cross(&i.column(0).into_owned()), w.cross(&i.column(1).into_owned()), w.cross(&i.column(2).into_owned())]);
        let hv = h * v.transpose();
        let mut rotational = x + x.transpose() - hv - hv.transpose();
        let d2 = 2.0 * v.dot(h);
        rotational[(0, 0)] += d2;
        rotational[(1, 1)] += d2;
        rotational[(2, 2)] += d2;
        SpatialInertia { mass: 0.0, first_moment: w.cross(h) + v * self.mass, rotational }
    }
}

impl Add for SpatialInertia {
    type Output = SpatialInertia;
    #[inline(always)]
    fn add(self, o: SpatialInertia) -> SpatialInertia {
        SpatialInertia { mass: self.mass + o.mass, first_moment: self.first_moment + o.first_moment, rotational: self.rotational + o.rotational }
    }
}

impl AddAssign for SpatialInertia {
    #[inline(always)]
    fn add_assign(&mut self, o: SpatialInertia) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.rotational += o.rotational;
    }
}

/// `R(rpy) = Rz(yaw) Ry(pitch) Rx(roll)`, URDF's `origin` convention.
pub fn rotation_rpy(rpy: &Vector3<f64>) -> Matrix3<f64> {
    let (sr, cr) = rpy.x.sin_cos();
    let (sp, cp) = rpy.y.sin_cos();
    let (sy, cy) = rpy.z.sin_cos();
    Matrix3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}

/// The skew matrix `[v]x` with `[v]x u = v x u`.
#[inline(always)]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}
