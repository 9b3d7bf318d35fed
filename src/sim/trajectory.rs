//! Task-space references: a small trait and the scenario's figure-eight, a fixed point,
//! and a sampled table (natural cubic spline) for users' own paths. All are sized by the
//! task's rows `NT` (2 for the planar tip, 3 for a spatial one), 2 when not said.

use nalgebra::SVector;

use crate::error::{check_all_finite, Error, Result};
use crate::params::FigureEightParams;

// The point the controller tracks is the controller's type; a trajectory makes them.
pub use crate::control::TaskPoint;

/// A task-space reference. Implementations must be cheap and must not allocate in `sample`.
///
/// The two bounds are optional and let the reach check ([`crate::sim::reach`]) prove the whole
/// path reachable with a bounded number of samples, whatever the run's length; without them
/// it samples every `dt` of the run instead. They must be true bounds, not estimates.
pub trait Trajectory<const NT: usize = 2> {
    fn sample(&self, t: f64) -> TaskPoint<NT>;

    /// A time `T` such that the position is the same at every `t >= T` as at `T` (the
    /// reference holds still from then on), if there is one.
    fn settle_time(&self) -> Option<f64> {
        None
    }

    /// An upper bound of the speed `|velocity|` over `[t0, t1]`, m/s, if known.
    fn speed_bound(&self, _t0: f64, _t1: f64) -> Option<f64> {
        None
    }
}

impl<const NT: usize, T: Trajectory<NT> + ?Sized> Trajectory<NT> for &T {
    fn sample(&self, t: f64) -> TaskPoint<NT> {
        (**self).sample(t)
    }

    fn settle_time(&self) -> Option<f64> {
        (**self).settle_time()
    }

    fn speed_bound(&self, t0: f64, t1: f64) -> Option<f64> {
        (**self).speed_bound(t0, t1)
    }
}

impl<const NT: usize, T: Trajectory<NT> + ?Sized> Trajectory<NT> for Box<T> {
    fn sample(&self, t: f64) -> TaskPoint<NT> {
        (**self).sample(t)
    }

    fn settle_time(&self) -> Option<f64> {
        (**self).settle_time()
    }

    fn speed_bound(&self, t0: f64, t1: f64) -> Option<f64> {
        (**self).speed_bound(t0, t1)
    }
}

/// The scenario's rest-to-rest time scaling `s = 10 u^3 - 15 u^4 + 6 u^5`, `u = t/T`,
/// clamped to `[0, 1]`: returns `(s, ds/dt, d2s/dt2)`.
pub fn quintic_scaling(t: f64, period: f64) -> (f64, f64, f64) {
    if t <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if t >= period {
        return (1.0, 0.0, 0.0);
    }
    let u = t / period;
    let u2 = u * u;
    let s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2);
    let ds = 30.0 * u2 * (1.0 - 2.0 * u + u2) / period;
    let dds = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2) / (period * period);
    (s, ds, dds)
}

/// One cycle of the 1:2 Lissajous figure-eight centred on `center`, then held:
/// `x = x0 + A_x sin(4 pi s) e_x + A_y sin(2 pi s) e_v`, in the plane spanned by `e_x` and
/// `e_v = (0, cos tilt, sin tilt)` (the plane `z = z0` turned about x by `tilt`; a 2-D task
/// has `e_v = (0, 1)` and no tilt).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureEight<const NT: usize = 2> {
    pub center: SVector<f64, NT>,
    pub params: FigureEightParams,
    /// `(cos tilt, sin tilt)`.
    plane: (f64, f64),
}

impl<const NT: usize> FigureEight<NT> {
    pub fn new(center: SVector<f64, NT>, params: FigureEightParams) -> Result<Self> {
        params.validate()?;
        check_all_finite("center", center.as_slice())?;
        if NT < 3 && params.tilt != 0.0 {
            return Err(Error::InvalidParameter { name: "trajectory.tilt".into(), reason: format!("a {NT}-D task has no plane to tilt: must be 0, got {}", crate::error::g(params.tilt)) });
        }
        // Exactly (1, 0) without tilt, so that the plane's points are the plain sums.
        let plane = if params.tilt == 0.0 { (1.0, 0.0) } else { (params.tilt.cos(), params.tilt.sin()) };
        Ok(FigureEight { center, params, plane })
    }

    /// `a e_x + b e_v`.
    #[inline]
    fn in_plane(&self, a: f64, b: f64) -> SVector<f64, NT> {
        let mut v = SVector::zeros();
        v[0] = a;
        if NT > 2 {
            v[1] = b * self.plane.0;
            v[2] = b * self.plane.1;
        } else {
            v[1] = b;
        }
        v
    }
}

impl<const NT: usize> Trajectory<NT> for FigureEight<NT> {
    fn sample(&self, t: f64) -> TaskPoint<NT> {
        use std::f64::consts::PI;
        let (s, ds, dds) = quintic_scaling(t, self.params.period);
        let axis = |amplitude: f64, omega: f64| {
            let (sin, cos) = (omega * s).sin_cos();
            (amplitude * sin, amplitude * omega * cos * ds, amplitude * omega * (cos * dds - omega * sin * ds * ds))
        };
        let (x, xd, xdd) = axis(self.params.amplitude_x, 4.0 * PI);
        let (y, yd, ydd) = axis(self.params.amplitude_y, 2.0 * PI);
        TaskPoint {
            position: self.center + self.in_plane(x, y),
            velocity: self.in_plane(xd, yd),
            acceleration: self.in_plane(xdd, ydd),
        }
    }

    /// The cycle ends at `period` (and nothing moves before 0).
    fn settle_time(&self) -> Option<f64> {
        Some(self.params.period)
    }

    /// `|dx/ds| <= 4 pi |A_x|`, `|dy/ds| <= 2 pi |A_y|`, times the largest `ds/dt` over the
    /// interval: `30 u^2 (1 - u)^2 / T` rises to its peak at `u = 1/2` and falls after, so
    /// over `[u0, u1]` it is largest at the point of the interval closest to `1/2`.
    fn speed_bound(&self, t0: f64, t1: f64) -> Option<f64> {
        use std::f64::consts::PI;
        if t0.is_nan() || t1.is_nan() {
            return None;
        }
        let period = self.params.period;
        let u0 = (t0.min(t1) / period).clamp(0.0, 1.0);
        let u1 = (t0.max(t1) / period).clamp(0.0, 1.0);
        let u = 0.5_f64.clamp(u0, u1);
        let ds_max = 30.0 * u * u * (1.0 - u) * (1.0 - u) / period;
        let path_speed = (4.0 * PI * self.params.amplitude_x).hypot(2.0 * PI * self.params.amplitude_y);
        Some(path_speed * ds_max)
    }
}

/// A fixed point (the free-vibration case).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldPoint<const NT: usize = 2>(pub SVector<f64, NT>);

impl<const NT: usize> Trajectory<NT> for HoldPoint<NT> {
    fn sample(&self, _t: f64) -> TaskPoint<NT> {
        TaskPoint::at_rest(self.0)
    }

    fn settle_time(&self) -> Option<f64> {
        Some(f64::NEG_INFINITY)
    }

    fn speed_bound(&self, _t0: f64, _t1: f64) -> Option<f64> {
        Some(0.0)
    }
}

/// A reference given as a table of times and positions, interpolated by a natural cubic
/// spline per axis (continuous velocity and acceleration), held at the ends.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledTrajectory<const NT: usize = 2> {
    times: Vec<f64>,
    points: Vec<SVector<f64, NT>>,
    /// Second derivatives at the knots.
    curvature: Vec<SVector<f64, NT>>,
}

impl<const NT: usize> SampledTrajectory<NT> {
    /// At least two samples, strictly increasing finite times, finite positions.
    pub fn new(times: Vec<f64>, points: Vec<SVector<f64, NT>>) -> Result<Self> {
        if times.len() != points.len() {
            return Err(Error::WrongSize { name: "points".into(), expected: times.len(), got: points.len() });
        }
        if times.len() < 2 {
            return Err(Error::InvalidParameter { name: "times".into(), reason: "a sampled trajectory needs at least two samples".into() });
        }
        check_all_finite("times", &times)?;
        for p in &points {
            check_all_finite("points", p.as_slice())?;
        }
        if times.windows(2).any(|w| w[1] <= w[0]) {
            return Err(Error::InvalidParameter { name: "times".into(), reason: "must be strictly increasing".into() });
        }
        let curvature = natural_spline_curvature(&times, &points);
        Ok(SampledTrajectory { times, points, curvature })
    }
}

/// Solves the tridiagonal system of a natural cubic spline (Thomas algorithm).
fn natural_spline_curvature<const NT: usize>(t: &[f64], p: &[SVector<f64, NT>]) -> Vec<SVector<f64, NT>> {
    let n = t.len();
    let mut m = vec![SVector::zeros(); n];
    if n < 3 {
        return m;
    }
    let mut diag = vec![0.0; n];
    let mut rhs = vec![SVector::zeros(); n];
    let mut upper = vec![0.0; n];
    for i in 1..n - 1 {
        let h0 = t[i] - t[i - 1];
        let h1 = t[i + 1] - t[i];
        let lower = h0 / 6.0;
        let mut d = (h0 + h1) / 3.0;
        let mut r = (p[i + 1] - p[i]) / h1 - (p[i] - p[i - 1]) / h0;
        if i > 1 {
            let w = lower / diag[i - 1];
            d -= w * upper[i - 1];
            r -= rhs[i - 1] * w;
        }
        diag[i] = d;
        upper[i] = h1 / 6.0;
        rhs[i] = r;
    }
    for i in (1..n - 1).rev() {
        let next = if i + 1 < n - 1 { m[i + 1] * upper[i] } else { SVector::zeros() };
        m[i] = (rhs[i] - next) / diag[i];
    }
    m
}

impl<const NT: usize> Trajectory<NT> for SampledTrajectory<NT> {
    fn sample(&self, t: f64) -> TaskPoint<NT> {
        let n = self.times.len();
        if t <= self.times[0] {
            return TaskPoint::at_rest(self.points[0]);
        }
        if t >= self.times[n - 1] {
            return TaskPoint::at_rest(self.points[n - 1]);
        }
        let i = self.times.partition_point(|&ti| ti <= t) - 1;
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        let h = t1 - t0;
        let (a, b) = ((t1 - t) / h, (t - t0) / h);
        let (p0, p1, m0, m1) = (self.points[i], self.points[i + 1], self.curvature[i], self.curvature[i + 1]);
        let position = p0 * a + p1 * b + (m0 * (a * a * a - a) + m1 * (b * b * b - b)) * (h * h / 6.0);
        let velocity = (p1 - p0) / h + (m1 * (3.0 * b * b - 1.0) - m0 * (3.0 * a * a - 1.0)) * (h / 6.0);
        let acceleration = m0 * a + m1 * b;
        TaskPoint { position, velocity, acceleration }
    }

    fn settle_time(&self) -> Option<f64> {
        self.times.last().copied()
    }

    /// Per segment, from the velocity formula above with `|3 b^2 - 1|, |3 a^2 - 1| <= 2`:
    /// `|v| <= |p1 - p0| / h + (|m0| + |m1|) h / 3`; the largest over the segments met.
    fn speed_bound(&self, t0: f64, t1: f64) -> Option<f64> {
        let (t0, t1) = (t0.min(t1), t0.max(t1));
        let first = self.times.partition_point(|&ti| ti <= t0).saturating_sub(1);
        let last = self.times.partition_point(|&ti| ti < t1).min(self.times.len() - 1);
        let mut bound: f64 = 0.0;
        for i in first..last {
            let h = self.times[i + 1] - self.times[i];
            let chord = (self.points[i + 1] - self.points[i]).norm() / h;
            bound = bound.max(chord + (self.curvature[i].norm() + self.curvature[i + 1].norm()) * h / 3.0);
        }
        Some(bound)
    }
}
