//! The 6-DoF station module (`sim::station6`) against independent truths: energy
//! conservation at RK4's order, the static balance `K s = Q` with `Q` from the wrench's
//! virtual work (finite differences of the mount frame), the wrench's power, the mount's
//! velocity against the time derivative of its pose, and the planar module as its in-plane
//! subcase. Then its FMU's table (the spatial names) and its refusals.

use nalgebra::{Matrix3, Vector3, Vector6};

use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::variables::Causality;
use fbrms::params::spatial::spatial7_run;
use fbrms::params::{MountAt, SpatialStationParams, StationParams};
use fbrms::sim::station::Station;
use fbrms::sim::station6::Station6;

/// A module with every coupling on: CoM off the frame, products of inertia, a mount off the
/// origin and turned.
fn lopsided(damping: [f64; 6]) -> SpatialStationParams {
    SpatialStationParams {
        mass: 4000.0,
        com: [0.3, -0.2, 0.8],
        inertia: [2.5e4, 800.0, -1200.0, 2.2e4, 500.0, 3.0e4],
        stiffness: [8.0e4, 6.0e4, 1.2e5, 4.0e5, 3.5e5, 5.0e5],
        damping,
        mount_at: MountAt { xyz: [0.6, 0.4, 1.1], rpy: [0.2, -0.3, 0.5] },
        initial_pose: [0.0; 6],
    }
}

/// A state with every coordinate and rate moving (rotations of a few tenths of a radian).
fn moving_state(k: usize) -> (Vector6<f64>, Vector6<f64>) {
    let f = k as f64;
    let pose = Vector6::new(0.05 + 0.01 * f, -0.03, 0.02 * f, 0.3 - 0.1 * f, -0.4 + 0.05 * f, 0.6);
    let velocity = Vector6::new(0.1, -0.2 + 0.03 * f, 0.05, 0.4, -0.3, 0.25 * (1.0 + f));
    (pose, velocity)
}

fn rx(a: f64) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, a.cos(), -a.sin(), 0.0, a.sin(), a.cos())
}
fn ry(a: f64) -> Matrix3<f64> {
    Matrix3::new(a.cos(), 0.0, a.sin(), 0.0, 1.0, 0.0, -a.sin(), 0.0, a.cos())
}
fn rz(a: f64) -> Matrix3<f64> {
    Matrix3::new(a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0)
}
/// The test's own `Rx Ry Rz` of a pose's angles.
fn rotation(pose: &Vector6<f64>) -> Matrix3<f64> {
    rx(pose[3]) * ry(pose[4]) * rz(pose[5])
}

/// The small rotation `theta` with `R_plus R_minus^T = exp([theta]x)` (to second order).
fn rotation_between(plus: &Matrix3<f64>, minus: &Matrix3<f64>) -> Vector3<f64> {
    let d = plus * minus.transpose();
    let a = (d - d.transpose()) * 0.5;
    Vector3::new(a[(2, 1)], a[(0, 2)], a[(1, 0)])
}

fn station_at(params: SpatialStationParams, pose: Vector6<f64>, velocity: Vector6<f64>) -> Station6 {
    let mut s = Station6::new(params, 0.0).unwrap();
    s.set_state(pose, velocity).unwrap();
    s
}

fn run(s: &mut Station6, h: f64, steps: usize) {
    for k in 1..=steps {
        s.advance_to(k as f64 * h).unwrap();
    }
}

#[test]
fn the_free_station_conserves_energy_to_rk4s_order() {
    let (pose, velocity) = moving_state(1);
    let mut drifts = Vec::new();
    for h in [0.04f64, 0.02, 0.01] {
        let mut s = station_at(lopsided([0.0; 6]), pose, velocity);
        let e0 = s.energy();
        // The largest deviation over 4 s (a few periods of every mode), not the value at one
        // instant, whose phase makes it jump.
        let mut worst: f64 = 0.0;
        for k in 1..=(4.0 / h).round() as usize {
            s.advance_to(k as f64 * h).unwrap();
            worst = worst.max(((s.energy() - e0) / e0).abs());
        }
        drifts.push(worst);
    }
    let orders: Vec<f64> = drifts.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("largest relative energy deviation over 4 s at h = 40, 20, 10 ms: {drifts:?}, orders {orders:.2?}");
    assert!(drifts[2] < 1e-7, "{drifts:?}");
    for order in orders {
        assert!((3.5..=6.0).contains(&order), "RK4's energy error is of order 4 (5 for the linear part's), got order {order}");
    }
}

#[test]
fn a_constant_wrench_deflects_the_station_to_k_s_equal_q() {
    // Damped near critically on every coordinate, so the station settles.
    let params = lopsided([3.0e4, 3.0e4, 3.0e4, 2.0e5, 2.0e5, 2.0e5]);
    let mut s = Station6::new(params, 0.0).unwrap();
    let wrench = Vector6::new(2.0e3, -1.5e3, 3.0e3, 4.0e3, -2.0e3, 5.0e3);
    s.set_wrench(wrench).unwrap();
    run(&mut s, 0.01, 6000);
    assert!(s.velocity().norm() < 1e-10, "settled: {}", s.velocity().norm());
    // Q from the wrench's virtual work at the settled pose: the mount frame's origin and
    // orientation moved along each coordinate (central differences), the force on the
    // origin, the moment on the rotation.
    let base = *s.pose();
    let (f, m) = (wrench.fixed_rows::<3>(0).into_owned(), wrench.fixed_rows::<3>(3).into_owned());
    let eps = 1e-6;
    let mut q = Vector6::zeros();
    for i in 0..6 {
        let mut plus = base;
        plus[i] += eps;
        let mut minus = base;
        minus[i] -= eps;
        let mount = |pose: Vector6<f64>| {
            let mut probe = Station6::new(params, 0.0).unwrap();
            probe.set_state(pose, Vector6::zeros()).unwrap();
            probe.mount().pose
        };
        let (mp, mm) = (mount(plus), mount(minus));
        let dp = (mp.fixed_rows::<3>(0) - mm.fixed_rows::<3>(0)) / (2.0 * eps);
        let dtheta = rotation_between(&rotation(&mp), &rotation(&mm)) / (2.0 * eps);
        q[i] = f.dot(&dp) + m.dot(&dtheta);
    }
    let ks = Vector6::from(params.stiffness).component_mul(&base);
    eprintln!("static deflection s = {:?}, K s = {:?}, Q = {:?}", base.as_slice(), ks.as_slice(), q.as_slice());
    assert!((ks - q).norm() < 1e-6 * q.norm(), "K s {ks} against Q {q}");
    assert!((ks - s.generalized_force()).norm() < 1e-9 * q.norm(), "the module's own Q");
}

#[test]
fn the_energy_rate_is_the_wrenchs_power_less_the_dampers() {
    let damping = [2.0e3, 1.0e3, 3.0e3, 1.0e4, 2.0e4, 5.0e3];
    for k in 0..4 {
        let (pose, velocity) = moving_state(k);
        let mut s = station_at(lopsided(damping), pose, velocity);
        let wrench = Vector6::new(1.0e3 * (k as f64 - 1.5), 2.0e3, -1.2e3, 3.0e3, -4.0e3 + 1.0e3 * k as f64, 2.5e3);
        s.set_wrench(wrench).unwrap();
        // Central differences: the error goes as h^2 (1e-9 of the power at 10 us).
        let h = 1e-5;
        let e0 = s.energy();
        s.advance_to(h).unwrap();
        let mount = s.mount();
        let sd = *s.velocity();
        let power = wrench.fixed_rows::<3>(0).dot(&mount.velocity.fixed_rows::<3>(0)) + wrench.fixed_rows::<3>(3).dot(&mount.velocity.fixed_rows::<3>(3)) - sd.dot(&Vector6::from(damping).component_mul(&sd));
        s.advance_to(2.0 * h).unwrap();
        let rate = (s.energy() - e0) / (2.0 * h);
        assert!((rate - power).abs() < 1e-7 * power.abs().max(1.0), "state {k}: dE/dt {rate} against the power {power}");
    }
}

#[test]
fn the_mounts_velocity_is_the_rate_of_its_pose() {
    for k in 0..4 {
        let (pose, velocity) = moving_state(k);
        let mut s = station_at(lopsided([0.0; 6]), pose, velocity);
        s.set_wrench(Vector6::new(500.0, -300.0, 800.0, 1.0e3, 2.0e3, -1.5e3)).unwrap();
        let h = 1e-4;
        let before = s.mount().pose;
        s.advance_to(h).unwrap();
        let now = s.mount();
        s.advance_to(2.0 * h).unwrap();
        let after = s.mount().pose;
        let v = (after.fixed_rows::<3>(0) - before.fixed_rows::<3>(0)) / (2.0 * h);
        let w = rotation_between(&rotation(&after), &rotation(&before)) / (2.0 * h);
        let (v_out, w_out) = (now.velocity.fixed_rows::<3>(0).into_owned(), now.velocity.fixed_rows::<3>(3).into_owned());
        assert!((v - v_out).norm() < 1e-7 * v_out.norm().max(1.0), "state {k}: origin velocity {v_out} against the pose's rate {v}");
        assert!((w - w_out).norm() < 1e-7 * w_out.norm().max(1.0), "state {k}: angular velocity {w_out} against the orientation's rate {w}");
        // The pose's frame is the test's Rx Ry Rz of its angles: the module's body frame turned by mount_at.
        let body = rotation(s.pose());
        let rpy = lopsided([0.0; 6]).mount_at.rpy;
        let turn = rz(rpy[2]) * ry(rpy[1]) * rx(rpy[0]);
        assert!((rotation(&after) - body * turn).norm() < 1e-12);
    }
}

#[test]
fn in_plane_the_station_is_the_planar_module() {
    let planar = StationParams { inertia: [4000.0, 4000.0, 3.0e4], stiffness: [8.0e4, 6.0e4, 5.0e5], damping: [300.0, 200.0, 1.0e3], initial_pose: [0.02, -0.01, 0.05] };
    let spatial = SpatialStationParams {
        mass: 4000.0,
        com: [0.0; 3],
        inertia: [2.5e4, 0.0, 0.0, 2.2e4, 0.0, 3.0e4],
        stiffness: [8.0e4, 6.0e4, 1.2e5, 4.0e5, 4.0e5, 5.0e5],
        damping: [300.0, 200.0, 50.0, 70.0, 90.0, 1.0e3],
        mount_at: MountAt::default(),
        initial_pose: [0.02, -0.01, 0.0, 0.0, 0.0, 0.05],
    };
    let (mut a, mut b) = (Station::new(planar, 0.0).unwrap(), Station6::new(spatial, 0.0).unwrap());
    let mut worst: f64 = 0.0;
    for k in 1..=5000 {
        let t = k as f64 * 1e-3;
        let f = Vector3::new(1.0e3 * (3.0 * t).sin(), -800.0 * t.cos(), 2.0e3 * (0.7 * t).sin());
        a.set_force(f).unwrap();
        b.set_wrench(Vector6::new(f.x, f.y, 0.0, 0.0, 0.0, f.z)).unwrap();
        a.advance_to(t).unwrap();
        b.advance_to(t).unwrap();
        let (pm, sm) = (a.mount(), b.mount());
        for (i, j) in [(0, 0), (1, 1), (2, 5)] {
            worst = worst.max((pm.pose[i] - sm.pose[j]).abs() / 0.1).max((pm.velocity[i] - sm.velocity[j]).abs() / 0.1);
        }
        for j in [2, 3, 4] {
            assert_eq!((sm.pose[j], sm.velocity[j]), (0.0, 0.0), "out of the plane nothing moves");
        }
        assert!((a.energy() - b.energy()).abs() <= 1e-12 * a.energy().max(1.0));
    }
    eprintln!("in-plane: largest difference from the planar module over 5 s, relative to 0.1: {worst:.2e}");
    assert!(worst < 1e-12, "{worst}");
}

#[test]
fn the_station_refuses_the_chain_singularity_and_non_finite_input() {
    let mut params = SpatialStationParams::default();
    params.initial_pose[4] = std::f64::consts::FRAC_PI_2;
    let e = Station6::new(params, 0.0).unwrap_err().to_string();
    assert!(e.contains("singularity"), "{e}");
    let mut s = Station6::new(SpatialStationParams::default(), 0.0).unwrap();
    assert!(s.set_wrench(Vector6::new(f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0)).is_err());
    // Driven into the singularity: the step fails, the last good state stays.
    assert!(s.set_state(Vector6::new(0.0, 0.0, 0.0, 0.0, 1.5705, 0.0), Vector6::zeros()).is_err());
    s.set_state(Vector6::new(0.0, 0.0, 0.0, 0.0, 1.569, 0.0), Vector6::new(0.0, 0.0, 0.0, 0.0, 0.2, 0.0)).unwrap();
    let before = s.clone();
    let e = s.advance_to(0.01).unwrap_err().to_string();
    assert!(e.contains("singularity"), "{e}");
    assert_eq!(s, before);
    // Stepped over it at once: refused too.
    s.set_state(Vector6::new(0.0, 0.0, 0.0, 0.0, 1.5, 0.0), Vector6::new(0.0, 0.0, 0.0, 0.0, 30.0, 0.0)).unwrap();
    let before = s.clone();
    assert!(s.advance_to(0.01).unwrap_err().to_string().contains("singularity"));
    assert_eq!(s, before);
    for bad in [SpatialStationParams { mass: 0.0, ..Default::default() }, SpatialStationParams { stiffness: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0], ..Default::default() }, SpatialStationParams { com: [f64::NAN, 0.0, 0.0], ..Default::default() }] {
        assert!(Station6::new(bad, 0.0).is_err(), "{bad:?}");
    }
}

#[test]
fn a_saved_station_continues_bitwise() {
    let (pose, velocity) = moving_state(2);
    let mut s = station_at(lopsided([1.0e3; 6]), pose, velocity);
    s.set_wrench(Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0) * 100.0).unwrap();
    run(&mut s, 1e-3, 10);
    let mut saved = Vec::new();
    s.export_plain(&mut saved);
    let mut copy = Station6::new(lopsided([1.0e3; 6]), 0.0).unwrap();
    copy.import_plain(&mut fbrms::state_io::PlainSource::new(&saved)).unwrap();
    for k in 11..=20 {
        s.advance_to(k as f64 * 1e-3).unwrap();
        copy.advance_to(k as f64 * 1e-3).unwrap();
    }
    assert_eq!(s, copy);
}

#[test]
fn the_spatial_station_fmu_has_the_6_dof_port() {
    let interface = Interface::new(Kind::Station, &spatial7_run()).unwrap();
    let names = |c: Causality| interface.variables.iter().filter(|v| v.causality == c).map(|v| v.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(Causality::Input), ["mount_force_x", "mount_force_y", "mount_force_z", "mount_moment_x", "mount_moment_y", "mount_moment_z"]);
    assert_eq!(
        names(Causality::Output),
        ["mount_x", "mount_vx", "mount_y", "mount_vy", "mount_z", "mount_vz", "mount_rx", "mount_wx", "mount_ry", "mount_wy", "mount_rz", "mount_wz", "station_energy"]
            .iter()
            .map(|n| n.to_string())
            // Its continuous states for Model Exchange, after the co-simulation outputs.
            .chain((1..=6).map(|i| format!("q_station[{i}]")))
            .chain((1..=6).map(|i| format!("qd_station[{i}]")))
            .collect::<Vec<_>>()
    );
    let parameters = names(Causality::Parameter);
    for name in ["station.mass", "station.com[3]", "station.inertia[6]", "K_station[6]", "D_station[6]", "station.mount_at.xyz[3]", "station.mount_at.rpy[3]", "q_station_start[6]", "dt"] {
        assert!(parameters.iter().any(|p| p == name), "{name} in {parameters:?}");
    }
    // The plant takes in what the station gives out, by name.
    let plant = Interface::new(Kind::Plant, &spatial7_run()).unwrap();
    for v in interface.variables.iter().filter(|v| v.causality == Causality::Output && v.name.starts_with("mount_")) {
        assert_eq!(plant.by_name(&v.name).map(|p| p.causality), Some(Causality::Input), "{}", v.name);
    }
    for v in interface.variables.iter().filter(|v| v.causality == Causality::Input) {
        assert_eq!(plant.by_name(&v.name).map(|p| p.causality), Some(Causality::Output), "{}", v.name);
    }
    assert!(interface.model_description_xml().contains("(x, y, z, rx, ry, rz)"));
    // A spatial file's station section, in its own form.
    let mut run = spatial7_run();
    run.station = Some(SpatialStationParams { mass: 4321.5, ..Default::default() });
    assert_ne!(Interface::new(Kind::Station, &run).unwrap().guid(), interface.guid());
    let text = run.to_json();
    let back = fbrms::RunParams::<fbrms::params::SpatialSystemParams>::from_json_over(&text, &spatial7_run()).unwrap();
    assert_eq!(back.station, run.station);
    let bad = text.replace("\"mass\": 4321.5", "\"mass\": -1.0");
    assert!(bad != text && fbrms::RunParams::<fbrms::params::SpatialSystemParams>::from_json_over(&bad, &spatial7_run()).unwrap_err().to_string().contains("station.mass"));
}

