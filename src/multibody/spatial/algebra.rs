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

/// `(sin x, cos x)` with one shared argument reduction: fdlibm's kernels (under 1 ulp on
/// `|r| <= pi/4`) after a Cody-Waite reduction by `pi/2` in two parts, exact for the
/// quadrant count up to `|x| <= 1e5`; larger or non-finite arguments go to the standard
/// library. About a quarter of the cost of `f64::sin_cos`, which saves and restores the
/// floating-point environment on every call.
#[inline(always)]
// fdlibm's constants as it prints them: each is exactly the double of its published hex pattern.
#[allow(clippy::excessive_precision)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // pi/2 = PIO2_1 + PIO2_1T, PIO2_1 with 33 significant bits (so n * PIO2_1 is exact).
    const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
    const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
    const S1: f64 = -1.666_666_666_666_663_243_48e-01;
    const S2: f64 = 8.333_333_333_322_489_461_24e-03;
    const S3: f64 = -1.984_126_982_985_794_931_34e-04;
    const S4: f64 = 2.755_731_370_707_006_767_89e-06;
    const S5: f64 = -2.505_076_025_340_686_341_95e-08;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    const C1: f64 = 4.166_666_666_666_660_190_37e-02;
    const C2: f64 = -1.388_888_888_887_410_957_49e-03;
    const C3: f64 = 2.480_158_728_947_672_941_78e-05;
    const C4: f64 = -2.755_731_435_139_066_330_35e-07;
    const C5: f64 = 2.087_572_321_298_174_827_90e-09;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    if x.is_nan() || x.abs() > 1e5 {
        return x.sin_cos();
    }
    // The nearest quadrant count as fdlibm takes it, by truncating `x 2/pi +- 1/2` (one
    // conversion instruction; `f64::round` is a library call on the baseline target).
    let n = (x * std::f64::consts::FRAC_2_PI + 0.5_f64.copysign(x)) as i64 as f64;
    let r = (x - n * PIO2_1) - n * PIO2_1T;
    let z = r * r;
    let w = z * z;
    let sr = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let s = r + z * r * (S1 + z * sr);
    let cr = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let c = one_minus + (((1.0 - one_minus) - hz) + z * cr);
    match (n as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Within an ulp or so of the standard library's, over small, medium and large
    /// arguments, and exact at 0.
    #[test]
    fn sin_cos_matches_the_standard_library() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let mut state = 0x1234_5678_9abc_def1_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for scale in [1e-8, 1e-3, 0.5, 1.0, 4.0, 10.0, 100.0, 1e4, 1e5, 1e7] {
            for _ in 0..20_000 {
                let x = (2.0 * next() - 1.0) * scale;
                let (s, c) = sin_cos(x);
                let (s0, c0) = x.sin_cos();
                assert!((s - s0).abs() <= 2.3e-16 && (c - c0).abs() <= 2.3e-16, "sin_cos({x:e}) = ({s:e}, {c:e}) against ({s0:e}, {c0:e})");
            }
        }
        for x in [f64::NAN, f64::INFINITY, -f64::INFINITY] {
            assert!(sin_cos(x).0.is_nan() && sin_cos(x).1.is_nan());
        }
        for k in -8..=8 {
            let x = k as f64 * std::f64::consts::FRAC_PI_4;
            let ((s, c), (s0, c0)) = (sin_cos(x), x.sin_cos());
            assert!((s - s0).abs() <= 2.3e-16 && (c - c0).abs() <= 2.3e-16, "{x}");
        }
    }
}
