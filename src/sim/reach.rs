//! The workspace check before a run: the reference must stay inside the arm's workspace
//! shell around joint 1 (at zero base deflection; an annulus for the planar arm, a spherical
//! shell or its projection for a spatial one, [`Multibody::workspace`]), shrunk by
//! `margin * reach` on both sides, over the whole run.
//!
//! The check is a proof, and its cost does not grow with the run: a trajectory that says
//! when it settles ([`Trajectory::settle_time`]) is checked only up to then, and one with a
//! speed bound ([`Trajectory::speed_bound`]) is checked in continuous time by bisection. The
//! distance `d(t)` from joint 1 changes no faster than the speed bound `v`, so between two
//! samples `a < b` it stays within `(d_a + d_b)/2 +- v (b - a)/2`; an interval whose band
//! fits inside the annulus is proven, any other is split. The figure-eight of the scenario
//! takes 24 samples whatever the duration. A trajectory without a speed bound is
//! sampled at every step `dt` of the run up to its settle time, which costs no more than
//! the run itself and is bounded by [`crate::limits::MAX_STEPS`].

use nalgebra::SVector;

use crate::error::{g, Error, Result};
use crate::limits;
use crate::multibody::Multibody;
use crate::sim::trajectory::Trajectory;

/// Most samples the proof may take. A path needs many only where it grazes the annulus
/// edge; past this it is refused as too close to the edge to be proven reachable.
pub const MAX_SAMPLES: usize = 100_000;

/// Intervals the span is cut into before bisection.
const INITIAL_INTERVALS: usize = 8;

/// The usable shell around joint 1.
#[derive(Debug, Clone, Copy)]
struct Annulus<const NT: usize> {
    shoulder: SVector<f64, NT>,
    inner: f64,
    outer: f64,
}

/// One sample of the path: time, point and distance from joint 1.
#[derive(Debug, Clone, Copy)]
struct Sample<const NT: usize> {
    t: f64,
    point: SVector<f64, NT>,
    d: f64,
}

impl<const NT: usize> Annulus<NT> {
    fn contains(&self, d: f64) -> bool {
        d <= self.outer && d >= self.inner
    }

    fn refusal(&self, s: &Sample<NT>) -> Error {
        let limit = if s.d > self.outer { self.outer } else { self.inner };
        Error::Unreachable { time: s.t, point: s.point.iter().copied().collect(), distance: s.d, limit }
    }
}

/// Refuses a trajectory that leaves the arm's usable workspace at some time of `[t0, t1]`,
/// naming the first unreachable time found (to within `dt`) and the point. `dt` is the
/// run's step, used as the time resolution and to sample trajectories without a speed bound.
pub fn check_reach<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, trajectory: &impl Trajectory<NT>, t0: f64, t1: f64, dt: f64, margin: f64) -> Result<()> {
    check_reach_counted(model, trajectory, t0, t1, dt, margin).map(|_| ())
}

/// [`check_reach`], returning how many samples it took.
pub fn check_reach_counted<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, trajectory: &impl Trajectory<NT>, t0: f64, t1: f64, dt: f64, margin: f64) -> Result<usize> {
    if !(t0.is_finite() && t1.is_finite() && t1 >= t0 && (t1 - t0).is_finite()) {
        return Err(Error::InvalidParameter { name: "reach check span".into(), reason: format!("needs finite t0 <= t1, got [{}, {}] s", g(t0), g(t1)) });
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::InvalidParameter { name: "dt".into(), reason: format!("must be positive and finite, got {}", g(dt)) });
    }
    if !(0.0..0.5).contains(&margin) {
        return Err(Error::InvalidParameter { name: "reach_margin".into(), reason: format!("must be in [0, 0.5), got {}", g(margin)) });
    }
    let workspace = model.workspace();
    let annulus = Annulus { shoulder: workspace.shoulder, inner: workspace.inner_reach + workspace.reach * margin, outer: workspace.reach * (1.0 - margin) };
    // From the settle time on the position is the one at the settle time.
    let end = match trajectory.settle_time() {
        Some(settle) if !settle.is_nan() => t1.min(settle.max(t0)),
        _ => t1,
    };
    let sampler = Sampler { annulus, trajectory, count: 0 };
    match trajectory.speed_bound(t0, end) {
        Some(v) if v.is_finite() && v >= 0.0 => sampler.prove(t0, end, dt),
        _ => sampler.every_step(t0, end, dt),
    }
}

/// One point of the reference at time `t` (an external reference, given sample by sample:
/// no path to prove) against the same shell as [`check_reach`]:
/// [`Error::Unreachable`] naming it when it lies outside.
pub fn check_point_reach<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, point: &SVector<f64, NT>, t: f64, margin: f64) -> Result<()> {
    if !point.iter().all(|v| v.is_finite()) {
        return Err(Error::NonFinite { name: format!("reference position at t = {} s", g(t)) });
    }
    let workspace = model.workspace();
    let annulus = Annulus { shoulder: workspace.shoulder, inner: workspace.inner_reach + workspace.reach * margin, outer: workspace.reach * (1.0 - margin) };
    let sample = Sample { t, point: *point, d: (point - annulus.shoulder).norm() };
    if annulus.contains(sample.d) {
        Ok(())
    } else {
        Err(annulus.refusal(&sample))
    }
}

struct Sampler<'a, const NT: usize, T: Trajectory<NT>> {
    annulus: Annulus<NT>,
    trajectory: &'a T,
    count: usize,
}

impl<const NT: usize, T: Trajectory<NT>> Sampler<'_, NT, T> {
    fn sample(&mut self, t: f64) -> Result<Sample<NT>> {
        self.count += 1;
        let point = self.trajectory.sample(t).position;
        if !point.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite { name: format!("reference position at t = {} s", g(t)) });
        }
        Ok(Sample { t, point, d: (point - self.annulus.shoulder).norm() })
    }

    /// The old way, for trajectories without a speed bound: every step time of the run.
    fn every_step(mut self, t0: f64, end: f64, dt: f64) -> Result<usize> {
        let steps = limits::check_steps("reach check of a trajectory without a speed bound", end - t0, dt)?;
        for k in 0..=steps {
            let s = self.sample((t0 + k as f64 * dt).min(end))?;
            if !self.annulus.contains(s.d) {
                return Err(self.annulus.refusal(&s));
            }
        }
        Ok(self.count)
    }

    /// Bisection with the speed bound, left to right, so the first refusal found is the
    /// earliest sample outside; it is then narrowed to within `dt`.
    fn prove(mut self, t0: f64, end: f64, dt: f64) -> Result<usize> {
        let first = self.sample(t0)?;
        if !self.annulus.contains(first.d) {
            return Err(self.annulus.refusal(&first));
        }
        if end <= t0 {
            return Ok(self.count);
        }
        let mut nodes = Vec::with_capacity(INITIAL_INTERVALS + 1);
        nodes.push(first);
        for k in 1..=INITIAL_INTERVALS {
            let t = if k == INITIAL_INTERVALS { end } else { t0 + (end - t0) * k as f64 / INITIAL_INTERVALS as f64 };
            nodes.push(self.sample(t)?);
        }
        // Pending intervals, the earliest on top.
        let mut stack: Vec<(Sample<NT>, Sample<NT>)> = nodes.windows(2).rev().map(|w| (w[0], w[1])).collect();
        let mut outside: Option<Sample<NT>> = nodes.iter().find(|s| !self.annulus.contains(s.d)).copied();
        if let Some(bad) = outside {
            stack.retain(|(a, _)| a.t < bad.t);
        }
        let mut closest_unproven: Option<(f64, Sample<NT>)> = None;
        while let Some((a, b)) = stack.pop() {
            if outside.is_some_and(|bad| a.t >= bad.t) {
                continue;
            }
            let v = self.trajectory.speed_bound(a.t, b.t).filter(|v| v.is_finite() && *v >= 0.0).unwrap_or(f64::INFINITY);
            let centre = 0.5 * (a.d + b.d);
            let spread = 0.5 * v * (b.t - a.t);
            if centre + spread <= self.annulus.outer && centre - spread >= self.annulus.inner {
                continue;
            }
            let mid_t = 0.5 * (a.t + b.t);
            let splittable = mid_t > a.t && mid_t < b.t;
            if outside.is_some() && (b.t - a.t <= dt || !splittable) {
                // Already refused; this only narrows the time, to within a step.
                continue;
            }
            if !splittable || self.count >= MAX_SAMPLES {
                let gap = (self.annulus.outer - a.d.max(b.d)).min(a.d.min(b.d) - self.annulus.inner);
                if closest_unproven.map_or(true, |(best, _)| gap < best) {
                    closest_unproven = Some((gap, a));
                }
                if outside.is_none() {
                    break;
                }
                continue;
            }
            let m = self.sample(mid_t)?;
            if self.annulus.contains(m.d) {
                stack.push((m, b));
                stack.push((a, m));
            } else {
                // Everything after `m` is moot: only an earlier exit could matter now.
                outside = Some(m);
                stack.clear();
                stack.push((a, m));
            }
        }
        if let Some(bad) = outside {
            return Err(self.annulus.refusal(&bad));
        }
        if let Some((gap, near)) = closest_unproven {
            return Err(Error::InvalidParameter {
                name: "trajectory".into(),
                reason: format!("passes within {} m of the usable workspace's edge near t = {} s: too close to prove reachable in {MAX_SAMPLES} samples", g(gap.max(0.0)), g(near.t)),
            });
        }
        Ok(self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::planar::Model;
    use crate::params::{FigureEightParams, SystemParams};
    use nalgebra::Vector2;
    use crate::sim::scenario;
    use crate::sim::trajectory::{FigureEight, HoldPoint, SampledTrajectory, TaskPoint};
    use nalgebra::Vector3;

    fn model() -> Model<3> {
        Model::new(&SystemParams::default()).unwrap()
    }

    fn figure_eight(scale_x: f64, scale_y: f64) -> FigureEight {
        let m = model();
        let center = scenario::tip_position(&m, &crate::multibody::State::at_rest(Vector3::zeros(), scenario::initial_arm_angles()));
        let d = FigureEightParams::default();
        FigureEight::new(center, FigureEightParams { amplitude_x: d.amplitude_x * scale_x, amplitude_y: d.amplitude_y * scale_y, ..d }).unwrap()
    }

    /// The independent truth: every `dt`, as the check was before it was bounded.
    fn dense_first_exit(path: &impl Trajectory, t0: f64, t1: f64, dt: f64, margin: f64) -> Option<f64> {
        let m = model();
        let shoulder = Vector2::new(m.base.length, 0.0);
        let (inner, outer) = (m.arm_inner_reach + m.arm_reach * margin, m.arm_reach * (1.0 - margin));
        let steps = ((t1 - t0) / dt).ceil() as u64;
        (0..=steps).map(|k| (t0 + k as f64 * dt).min(t1)).find(|t| {
            let d = (path.sample(*t).position - shoulder).norm();
            !(d <= outer && d >= inner)
        })
    }

    /// Hides a trajectory's bounds, to force the dense way.
    struct Unbounded<T>(T);
    impl<T: Trajectory> Trajectory for Unbounded<T> {
        fn sample(&self, t: f64) -> TaskPoint {
            self.0.sample(t)
        }
    }

    #[test]
    fn the_scenario_is_proven_with_few_samples_whatever_the_duration() {
        let path = figure_eight(1.0, 1.0);
        let counts: Vec<usize> = [40.0, 100.0, 1e9, 1e308].iter().map(|t1| check_reach_counted(&model(), &path, 0.0, *t1, 1e-3, 0.01).unwrap()).collect();
        assert!(counts.iter().all(|c| *c == counts[0]), "{counts:?}");
        assert!(counts[0] < 100, "{counts:?}");
        // The dense way agrees (100 000 samples).
        assert_eq!(dense_first_exit(&path, 0.0, 100.0, 1e-3, 0.01), None);
    }

    #[test]
    fn verdicts_and_exit_times_agree_with_sampling_every_step() {
        let dt = 1e-3;
        for scale in [0.5, 0.9, 1.0, 1.1, 1.2, 1.25, 1.3, 1.5, 2.0] {
            for (sx, sy) in [(scale, 1.0), (1.0, scale), (scale, scale), (1.667, 1.25)] {
                let path = figure_eight(sx, sy);
                let dense = dense_first_exit(&path, 0.0, 40.0, dt, 0.01);
                match (check_reach(&model(), &path, 0.0, 100.0, dt, 0.01), dense) {
                    (Ok(()), None) => {}
                    (Err(Error::Unreachable { time, .. }), Some(first)) => {
                        // The proof looks between the steps too: it names the exit to within a step.
                        assert!((time - first).abs() <= 2.0 * dt, "scale ({sx}, {sy}): exit at {time}, dense {first}");
                    }
                    (proof, dense) => panic!("scale ({sx}, {sy}): proof {proof:?}, dense {dense:?}"),
                }
            }
        }
    }

    /// Within reach except a smooth excursion of a few milliseconds far outside at `at`.
    struct Excursion {
        at: f64,
        width: f64,
    }
    impl Trajectory for Excursion {
        fn sample(&self, t: f64) -> TaskPoint {
            let u = (t - self.at) / self.width;
            TaskPoint::at_rest(Vector2::new(4.0 + 5.0 * (-u * u).exp(), 0.0))
        }
        /// `|d/dt 5 exp(-u^2)| = 10 |u| exp(-u^2) / width` rises in `|u|` up to `1/sqrt 2`
        /// and falls after: largest at the `|u|` of the interval closest to `1/sqrt 2`.
        fn speed_bound(&self, t0: f64, t1: f64) -> Option<f64> {
            let (u0, u1) = ((t0 - self.at) / self.width, (t1 - self.at) / self.width);
            let (lo, hi) = if u0 <= 0.0 && u1 >= 0.0 { (0.0, u0.abs().max(u1.abs())) } else { (u0.abs().min(u1.abs()), u0.abs().max(u1.abs())) };
            let u = std::f64::consts::FRAC_1_SQRT_2.clamp(lo, hi);
            Some(10.0 * u * (-u * u).exp() / self.width)
        }
    }

    #[test]
    fn a_short_excursion_between_samples_is_caught() {
        // A fixed grid of a few hundred samples over 1000 s would miss a 5 ms excursion; the
        // proof cannot, since its speed bound forbids the gaps it would need.
        let path = Excursion { at: 612.3, width: 2e-3 };
        match check_reach(&model(), &path, 0.0, 1000.0, 1e-3, 0.01) {
            Err(Error::Unreachable { time, .. }) => assert!((612.29..=612.31).contains(&time), "at {time}"),
            other => panic!("missed the excursion: {other:?}"),
        }
        // A segment held still is proven with a handful of samples, however long the run.
        let still = SampledTrajectory::new(vec![0.0, 1000.0], vec![Vector2::new(4.0, 0.0); 2]).unwrap();
        let n = check_reach_counted(&model(), &still, 0.0, 1e6, 1e-3, 0.01).unwrap();
        assert!(n < 20, "{n}");
    }

    #[test]
    fn trajectories_without_bounds_are_sampled_every_step_within_the_step_limit() {
        let path = Unbounded(figure_eight(1.7, 1.25));
        let dense = dense_first_exit(&path, 0.0, 40.0, 1e-3, 0.01).unwrap();
        match check_reach(&model(), &path, 0.0, 40.0, 1e-3, 0.01) {
            Err(Error::Unreachable { time, .. }) => assert_eq!(time, dense),
            other => panic!("{other:?}"),
        }
        let e = check_reach(&model(), &Unbounded(figure_eight(1.0, 1.0)), 0.0, 1e308, 1e-3, 0.01).unwrap_err();
        assert!(matches!(e, Error::LimitExceeded { .. }), "{e}");
        assert!(e.to_string().len() < 200, "{e}");
    }

    #[test]
    fn a_path_grazing_the_edge_is_refused_as_unprovable_not_accepted() {
        // A circle around joint 1 exactly on the outer limit, run at constant speed.
        let m = model();
        let outer = m.arm_reach * 0.99;
        struct Circle(f64, f64);
        impl Trajectory for Circle {
            fn sample(&self, t: f64) -> TaskPoint {
                let (s, c) = (t * 0.1).sin_cos();
                TaskPoint::at_rest(Vector2::new(self.1 + self.0 * c, self.0 * s))
            }
            fn speed_bound(&self, _: f64, _: f64) -> Option<f64> {
                Some(0.1 * self.0)
            }
        }
        let e = check_reach(&m, &Circle(outer - 1e-9, m.base.length), 0.0, 100.0, 1e-3, 0.01).unwrap_err();
        assert!(e.to_string().contains("too close to prove reachable"), "{e}");
        // A millimetre inside, it is proven.
        check_reach(&m, &Circle(outer - 1e-3, m.base.length), 0.0, 100.0, 1e-3, 0.01).unwrap();
    }

    #[test]
    fn speed_bounds_are_bounds() {
        let path = figure_eight(1.3, 0.7);
        let times = vec![0.0, 1.0, 2.5, 3.0, 7.0];
        let points = vec![Vector2::new(1.0, 2.0), Vector2::new(1.5, 2.2), Vector2::new(0.7, 2.0), Vector2::new(0.9, 1.0), Vector2::new(1.0, 1.0)];
        let spline = SampledTrajectory::new(times, points).unwrap();
        for (t0, t1) in [(-5.0, 0.5), (0.0, 40.0), (3.0, 4.0), (19.0, 21.0), (25.0, 39.9), (39.0, 50.0), (0.2, 0.3), (2.4, 2.6), (6.9, 9.0)] {
            for (name, bound, speed) in [
                ("figure-eight", path.speed_bound(t0, t1).unwrap(), (0..=1000).map(|k| path.sample(t0 + (t1 - t0) * k as f64 / 1000.0).velocity.norm()).fold(0.0, f64::max)),
                ("spline", spline.speed_bound(t0, t1).unwrap(), (0..=1000).map(|k| spline.sample(t0 + (t1 - t0) * k as f64 / 1000.0).velocity.norm()).fold(0.0, f64::max)),
            ] {
                assert!(speed <= bound * (1.0 + 1e-12), "{name} [{t0}, {t1}]: speed {speed} above its bound {bound}");
            }
        }
        assert_eq!(HoldPoint(Vector2::new(4.0, 0.0)).speed_bound(0.0, 1.0), Some(0.0));
    }

    #[test]
    fn bad_spans_and_non_finite_points_are_refused() {
        let path = figure_eight(1.0, 1.0);
        assert!(check_reach(&model(), &path, 1.0, 0.0, 1e-3, 0.01).is_err());
        assert!(check_reach(&model(), &path, 0.0, f64::NAN, 1e-3, 0.01).is_err());
        assert!(check_reach(&model(), &path, 0.0, 1.0, 0.0, 0.01).is_err());
        assert!(check_reach(&model(), &HoldPoint(Vector2::new(f64::NAN, 0.0)), 0.0, 1.0, 1e-3, 0.01).is_err());
    }
}
