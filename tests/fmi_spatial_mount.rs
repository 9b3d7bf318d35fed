//! The spatial FMUs' 6-DoF mount port through their C signatures: a mount turned about all
//! three axes, or gliding, with everything relative to it changes no tracking (closed loop
//! and the Gauss-Seidel pair); the mount wrench outputs are the springs' energy gradient
//! with respect to the mount's pose, read off the plant's own energy output.

use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::multibody::spatial::mount::{chain_angles, chain_rotation};
use fbrms::params::spatial::spatial7_run;
use fbrms::params::{RunParams, SpatialSystemParams};
use fbrms::Law;
use nalgebra::{Matrix3, Vector3};

#[path = "common/fmu.rs"]
mod fmu;
use fmu::{resources, state_names_of, torque_names, Fmu, OK};

fn instance(kind: Kind, params: &RunParams<SpatialSystemParams>, label: &str) -> Fmu {
    let interface = Interface::new(kind, params).unwrap();
    Fmu::instantiate(&interface, &resources(&format!("spatial-mount-{label}-{}", kind.name()), kind, params), false)
}

/// The tracking error at every step of the closed loop and of the Gauss-Seidel pair, the
/// mount inputs set once at initialization. Each at the state the step reached: the closed
/// loop publishes the error at the end of its step, the controller the error of the sample
/// it took at the step's start, so the pair's error at the end of step `k` is the controller's
/// output after step `k + 1` (the last step's is not read).
fn tracking_on_a_mount(law: Law, mount: &[(&str, f64)], label: &str, seconds: f64) -> (Vec<f64>, Vec<f64>) {
    let run = spatial7_run();
    let label = format!("{label}-{}", law.name());
    let h = run.dt;
    let steps = (seconds / h).round() as u64;
    let closed = instance(Kind::ClosedLoop, &run, &label).start(mount, &[("controller", law.code())], seconds);
    let controller = instance(Kind::Controller, &run, &label).start(mount, &[("controller", law.code())], seconds);
    let plant = instance(Kind::Plant, &run, &label).start(mount, &[], seconds);
    let (states, torques) = (state_names_of(6, 7), torque_names(7));
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for k in 0..steps {
        let (t, next) = (k as f64 * h, (k + 1) as f64 * h);
        assert_eq!(closed.step(t, next - t), OK, "{label} at {t}: {}", closed.last_message());
        a.push(closed.real("tracking_error"));
        for name in &states {
            assert_eq!(controller.try_set_real(name, plant.real(name)), OK);
        }
        assert_eq!(controller.step(t, next - t), OK, "{label} at {t}: {}", controller.last_message());
        b.push(controller.real("tracking_error"));
        for name in &torques {
            assert_eq!(plant.try_set_real(name, controller.real(name)), OK);
        }
        assert_eq!(plant.step(t, next - t), OK, "{label} at {t}: {}", plant.last_message());
    }
    b.remove(0);
    a.pop();
    (a, b)
}

/// Whether the two series are the same to the bit.
fn bitwise(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

fn worst(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn a_turned_or_gliding_spatial_mount_with_everything_relative_to_it_changes_no_tracking() {
    let seconds = 3.0;
    let turned: &[(&str, f64)] = &[("mount_x", 0.4), ("mount_y", -0.3), ("mount_z", 0.2), ("mount_rx", 0.1), ("mount_ry", -0.15), ("mount_rz", 0.2)];
    let gliding: &[(&str, f64)] = &[("mount_vx", 0.02), ("mount_vy", -0.01), ("mount_vz", 0.015)];
    for law in Law::ALL {
        let (fixed, fixed_pair) = tracking_on_a_mount(law, &[], "fixed", seconds);
        assert!(fixed.iter().any(|e| *e > 1e-6), "{law}: the figure-eight is tracked with some error");
        assert!(bitwise(&fixed, &fixed_pair), "{law}: the pair must reproduce the closed loop to the bit");
        for (label, mount) in [("turned", turned), ("gliding", gliding)] {
            let (closed, pair) = tracking_on_a_mount(law, mount, label, seconds);
            println!("{law} {label}: largest tracking-error change {:.1e} m (closed loop), {:.1e} m (pair)", worst(&fixed, &closed), worst(&fixed_pair, &pair));
            // COUPLED too: on a turned mount it linearises the loop as seen from the mount
            // (before, linearised in q_b on the deflection's curved chart, its gain moved with
            // the mount's orientation and its tracking by 9.6e-11 m).
            assert!(worst(&fixed, &closed) < 1e-12, "{law} {label}: closed loop {:e}", worst(&fixed, &closed));
            assert!(bitwise(&closed, &pair), "{law} {label}: the pair must reproduce the closed loop to the bit");
        }
    }
}

#[test]
fn a_steadily_turning_mount_changes_the_tracking_only_by_the_rotating_frames_forces() {
    // A frame turning at constant angular velocity is not inertial: the springs' far end
    // carries the base round, centrifugal and Coriolis forces act on it and change its
    // deflection and the arm's joint rates, on which D_mc's torque acts (the one term of the
    // torque law that is not the exact resolved acceleration; `tests/spatial_mount.rs` shows
    // the rest exact on a turning mount and the change dt-independent with D_mc, of first
    // order in dt without it). The tracking error stays of its own size.
    let seconds = 3.0;
    let turning: &[(&str, f64)] = &[("mount_wx", 0.01), ("mount_wy", -0.005), ("mount_wz", 0.02)];
    for law in [Law::None, Law::Lqr] {
        let (fixed, _) = tracking_on_a_mount(law, &[], "fixed-turning", seconds);
        let (closed, pair) = tracking_on_a_mount(law, turning, "turning", seconds);
        let peak = fixed.iter().cloned().fold(0.0, f64::max);
        println!("{law} turning: largest tracking-error change {:.2e} m against a peak error of {:.2e} m; closed loop and pair differ by {:.1e} m", worst(&fixed, &closed), peak, worst(&closed, &pair));
        assert!(worst(&fixed, &closed) < peak, "{law}: {:e} against {peak:e}", worst(&fixed, &closed));
        // To the bit, as on every other mount: the controller FMU moves its measured mount on
        // exactly as the plant moves its own (the 1.3e-8 m seen before was the pair's error
        // read one step early, the controller's output being its sample at the step's start).
        assert!(bitwise(&closed, &pair), "{law}: the pair must reproduce the closed loop on a turning mount: {:e}", worst(&closed, &pair));
    }
}

/// The mount inputs for a pose `(p, R)`.
fn pose_inputs(p: &Vector3<f64>, r: &Matrix3<f64>) -> [(&'static str, f64); 6] {
    let a = chain_angles(r);
    [("mount_x", p.x), ("mount_y", p.y), ("mount_z", p.z), ("mount_rx", a.x), ("mount_ry", a.y), ("mount_rz", a.z)]
}

fn rotation_about(axis: usize, angle: f64) -> Matrix3<f64> {
    nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(Vector3::ith(axis, 1.0)), angle).into_inner()
}

#[test]
fn the_spatial_mount_wrench_is_the_springs_energy_gradient_in_the_mounts_pose() {
    // Undamped springs, the base deflected in all six coordinates from a turned mount, at
    // rest: the kinetic energy does not depend on the mount, so the plant's
    // mechanical_energy is V(q_b, mount) up to a constant, and the wrench on the mount is
    // -dV/d(mount pose): the force by shifting the mount, the moment (about its origin,
    // inertial axes) by turning it about each inertial axis through its origin.
    let run = spatial7_run();
    let p0 = Vector3::new(0.3, -0.2, 0.1);
    let r0 = chain_rotation(&Vector3::new(0.2, -0.3, 0.25));
    let mut start: Vec<(String, f64)> = (1..=6).map(|i| (format!("D_b[{i}]"), 0.0)).collect();
    for (i, d) in [0.004, -0.003, 0.002, 0.001, -0.002, 0.0015].into_iter().enumerate() {
        start.push((format!("q_b_start[{}]", i + 1), d));
    }
    start.extend(pose_inputs(&p0, &r0).map(|(n, v)| (n.to_string(), v)));
    let start: Vec<(&str, f64)> = start.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let plant = instance(Kind::Plant, &run, "gradient").start(&start, &[], 1.0);
    // Until its first step the plant's start state is placed on the mount as it is set (so
    // that the order a master initialises plant and station in does not matter): one step of
    // 1 ns (the base moves by ~1e-18 m) and the mount inputs move only the springs' far end.
    assert_eq!(plant.step(0.0, 1e-9), fmu::OK, "{}", plant.last_message());
    let wrench: Vec<f64> = ["mount_force_x", "mount_force_y", "mount_force_z", "mount_moment_x", "mount_moment_y", "mount_moment_z"].iter().map(|n| plant.real(n)).collect();
    assert!(wrench.iter().all(|w| w.is_finite()) && wrench.iter().any(|w| w.abs() > 1.0), "{wrench:?}");
    let energy_at = |p: &Vector3<f64>, r: &Matrix3<f64>| {
        plant.set_reals(&pose_inputs(p, r));
        plant.real("mechanical_energy")
    };
    let delta = 1e-6;
    for i in 0..3 {
        let e = Vector3::ith(i, delta);
        let gradient = (energy_at(&(p0 + e), &r0) - energy_at(&(p0 - e), &r0)) / (2.0 * delta);
        assert!((wrench[i] + gradient).abs() <= 1e-6 * wrench[i].abs().max(1.0), "force {i}: {} against -dV/dp {}", wrench[i], -gradient);
        let turned = |angle: f64| energy_at(&p0, &(rotation_about(i, angle) * r0));
        let gradient = (turned(delta) - turned(-delta)) / (2.0 * delta);
        assert!((wrench[3 + i] + gradient).abs() <= 1e-6 * wrench[3 + i].abs().max(1.0), "moment {i}: {} against -dV/dtheta {}", wrench[3 + i], -gradient);
    }
}
