//! The references: figure-eight derivatives against finite differences of its position,
//! its rest-to-rest timing and geometry, and the sampled table's spline accuracy.

use fbrms::sim::trajectory::{quintic_scaling, FigureEight, HoldPoint, SampledTrajectory};
use fbrms::{Error, FigureEightParams, TaskPoint, Trajectory};
use nalgebra::Vector2;

fn figure() -> FigureEight {
    FigureEight::new(Vector2::new(5.5527, -0.3048), FigureEightParams::default()).unwrap()
}

/// Central differences of position and velocity at `t` against the analytic derivatives.
fn check_derivatives(path: &impl Trajectory, t: f64, h: f64, tol_v: f64, tol_a: f64) {
    let (before, at, after) = (path.sample(t - h), path.sample(t), path.sample(t + h));
    let v_fd = (after.position - before.position) / (2.0 * h);
    let a_fd = (after.velocity - before.velocity) / (2.0 * h);
    let a_fd2 = (after.position - at.position * 2.0 + before.position) / (h * h);
    assert!((at.velocity - v_fd).norm() <= tol_v, "t = {t}: velocity {:?} vs {:?}", at.velocity, v_fd);
    assert!((at.acceleration - a_fd).norm() <= tol_a, "t = {t}: acceleration {:?} vs {:?}", at.acceleration, a_fd);
    assert!((at.acceleration - a_fd2).norm() <= 10.0 * tol_a, "t = {t}: acceleration {:?} vs second difference {:?}", at.acceleration, a_fd2);
}

#[test]
fn figure_eight_derivatives_match_finite_differences() {
    let path = figure();
    // The third derivative peaks near 0.06 m/s^3, so h = 1e-3 s leaves O(h^2) errors near 1e-8.
    for k in 1..400 {
        let t = k as f64 * 0.1;
        if (t - 40.0).abs() < 2e-3 {
            continue;
        }
        check_derivatives(&path, t, 1e-3, 1e-7, 1e-7);
    }
}

#[test]
fn quintic_scaling_is_rest_to_rest_and_symmetric() {
    let period = 40.0;
    assert_eq!(quintic_scaling(0.0, period), (0.0, 0.0, 0.0));
    assert_eq!(quintic_scaling(period, period), (1.0, 0.0, 0.0));
    assert_eq!(quintic_scaling(-1.0, period), (0.0, 0.0, 0.0));
    assert_eq!(quintic_scaling(55.0, period), (1.0, 0.0, 0.0));
    let (s, _, dds) = quintic_scaling(period / 2.0, period);
    assert!((s - 0.5).abs() < 1e-15 && dds.abs() < 1e-15);
    // Continuous at both ends: velocity and acceleration vanish as t -> 0 and t -> T.
    for eps in [1e-3, 1e-4] {
        let (_, v0, a0) = quintic_scaling(eps, period);
        let (_, v1, a1) = quintic_scaling(period - eps, period);
        assert!(v0 < 1e-6 && v1 < 1e-6 && a0.abs() < 1e-4 && a1.abs() < 1e-4);
    }
    // Monotone, and s(t) + s(T - t) = 1.
    let mut last = 0.0;
    for k in 0..=400 {
        let t = k as f64 * 0.1;
        let (s, v, _) = quintic_scaling(t, period);
        assert!(s >= last && v >= 0.0);
        assert!((s + quintic_scaling(period - t, period).0 - 1.0).abs() < 1e-14);
        last = s;
    }
}

#[test]
fn figure_eight_starts_and_ends_at_rest_at_its_centre_and_crosses_it_halfway() {
    let path = figure();
    let c = path.center;
    for t in [0.0, 40.0, 41.0, 100.0] {
        let p = path.sample(t);
        assert!((p.position - c).norm() < 1e-12, "t = {t}: {:?}", p.position);
        assert_eq!(p.velocity, Vector2::zeros());
        assert_eq!(p.acceleration, Vector2::zeros());
    }
    let mid = path.sample(20.0);
    assert!((mid.position - c).norm() < 1e-12, "not at the centre at s = 1/2: {:?}", mid.position);
    assert!(mid.velocity.norm() > 0.1, "passes the crossing moving");
    // Spans exactly 2 A_x by 2 A_y, with the x lobes twice as frequent as y.
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let mut x_sign_changes = 0;
    let mut last_dx: f64 = 0.0;
    for k in 0..=400_000 {
        let p = path.sample(k as f64 * 1e-4).position - c;
        xmin = xmin.min(p.x);
        xmax = xmax.max(p.x);
        ymin = ymin.min(p.y);
        ymax = ymax.max(p.y);
        if p.x.abs() > 1e-9 {
            if last_dx != 0.0 && (p.x > 0.0) != (last_dx > 0.0) {
                x_sign_changes += 1;
            }
            last_dx = p.x;
        }
    }
    for (got, want) in [(xmax, 0.3), (-xmin, 0.3), (ymax, 0.8), (-ymin, 0.8)] {
        assert!((got - want).abs() < 1e-6, "extent {got} vs {want}");
    }
    assert_eq!(x_sign_changes, 3, "x should cross the centre line 3 times inside the cycle (sin 4 pi s)");
}

#[test]
fn hold_point_is_at_rest() {
    let p = HoldPoint(Vector2::new(1.0, 2.0)).sample(7.0);
    assert_eq!(p, TaskPoint::at_rest(Vector2::new(1.0, 2.0)));
}

#[test]
fn sampled_trajectory_reproduces_a_smooth_path_within_spline_accuracy() {
    let f = |t: f64| Vector2::new((0.7 * t).sin(), 0.5 * (1.3 * t).cos());
    let df = |t: f64| Vector2::new(0.7 * (0.7 * t).cos(), -0.65 * (1.3 * t).sin());
    let ddf = |t: f64| Vector2::new(-0.49 * (0.7 * t).sin(), -0.845 * (1.3 * t).cos());
    let errors = |h: f64| {
        let n = (8.0 / h).round() as usize;
        let times: Vec<f64> = (0..=n).map(|i| i as f64 * h).collect();
        let points = times.iter().map(|&t| f(t)).collect();
        let table = SampledTrajectory::new(times.clone(), points).unwrap();
        for &t in &times {
            assert!((table.sample(t).position - f(t)).norm() < 1e-12, "knot {t} not reproduced");
        }
        // Away from the natural ends (zero curvature forced there), over many off-knot times.
        let (mut ep, mut ev, mut ea): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for k in 0..=2000 {
            let t = 2.0 + 4.0 * k as f64 / 2000.0 + 0.37 * h;
            let s = table.sample(t);
            ep = ep.max((s.position - f(t)).norm());
            ev = ev.max((s.velocity - df(t)).norm());
            ea = ea.max((s.acceleration - ddf(t)).norm());
        }
        (ep, ev, ea)
    };
    let (p1, v1, a1) = errors(0.1);
    let (p2, v2, a2) = errors(0.05);
    println!("spline errors h=0.1: {p1:.2e} {v1:.2e} {a1:.2e}; h=0.05: {p2:.2e} {v2:.2e} {a2:.2e}");
    // Cubic spline orders: h^4 in position, h^3 in velocity, h^2 in acceleration.
    assert!(p1 < 1e-5 && v1 < 1e-4 && a1 < 1e-2);
    assert!(p1 / p2 > 10.0, "position error shrank only {:.1}-fold", p1 / p2);
    assert!(v1 / v2 > 5.0, "velocity error shrank only {:.1}-fold", v1 / v2);
    assert!(a1 / a2 > 3.0, "acceleration error shrank only {:.1}-fold", a1 / a2);
    // Its own derivatives are consistent with its positions.
    let table = SampledTrajectory::new((0..=80).map(|i| i as f64 * 0.1).collect(), (0..=80).map(|i| f(i as f64 * 0.1)).collect()).unwrap();
    for k in 1..70 {
        check_derivatives(&table, 0.5 + k as f64 * 0.1 + 0.013, 1e-4, 1e-7, 1e-5);
    }
}

#[test]
fn sampled_trajectory_holds_at_the_ends_and_refuses_bad_tables() {
    let table = SampledTrajectory::new(vec![1.0, 2.0, 4.0], vec![Vector2::new(0.0, 1.0), Vector2::new(1.0, 1.0), Vector2::new(2.0, 0.0)]).unwrap();
    assert_eq!(table.sample(0.0), TaskPoint::at_rest(Vector2::new(0.0, 1.0)));
    assert_eq!(table.sample(9.0), TaskPoint::at_rest(Vector2::new(2.0, 0.0)));
    // Two points: a straight line.
    let line = SampledTrajectory::new(vec![0.0, 2.0], vec![Vector2::new(0.0, 0.0), Vector2::new(2.0, 4.0)]).unwrap();
    let mid = line.sample(0.5);
    assert!((mid.position - Vector2::new(0.5, 1.0)).norm() < 1e-15 && (mid.velocity - Vector2::new(1.0, 2.0)).norm() < 1e-15);

    let p = |n: usize| vec![Vector2::new(0.0, 0.0); n];
    assert!(matches!(SampledTrajectory::new(vec![0.0, 1.0], p(3)), Err(Error::WrongSize { .. })));
    assert!(matches!(SampledTrajectory::new(vec![0.0], p(1)), Err(Error::InvalidParameter { .. })));
    assert!(matches!(SampledTrajectory::new(vec![0.0, 1.0, 1.0], p(3)), Err(Error::InvalidParameter { .. })));
    assert!(matches!(SampledTrajectory::new(vec![0.0, 2.0, 1.0], p(3)), Err(Error::InvalidParameter { .. })));
    assert!(matches!(SampledTrajectory::new(vec![0.0, f64::NAN], p(2)), Err(Error::NonFinite { .. })));
    assert!(matches!(SampledTrajectory::new(vec![0.0, 1.0], vec![Vector2::new(0.0, 0.0), Vector2::new(f64::INFINITY, 0.0)]), Err(Error::NonFinite { .. })));
    assert!(matches!(FigureEight::new(Vector2::new(f64::NAN, 0.0), FigureEightParams::default()), Err(Error::NonFinite { .. })));
}
