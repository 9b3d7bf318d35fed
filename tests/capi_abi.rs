//! The C ABI called from Rust through its `extern "C"` functions, against the core.

use std::ffi::{CStr, CString};
use std::ptr;

use fbrms::capi::*;
use fbrms::multibody::planar;
use fbrms::multibody::planar::{Mount, compute_all_terms, forward_dynamics, Coordinates, Data, Model, State};
use fbrms::sim::scenario;
use fbrms::{Law, RunParams, SystemParams, Trajectory};
use nalgebra::{SVector, Vector3};

fn last_message() -> String {
    unsafe { CStr::from_ptr(fbrms_last_error_message()) }.to_str().unwrap().to_owned()
}

fn default_model() -> *mut FbrmsModel {
    let mut m = ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_default(&mut m) }, FbrmsStatus::Ok);
    assert!(!m.is_null());
    m
}

fn default_gains() -> FbrmsGains {
    let mut g = std::mem::MaybeUninit::new(FbrmsGains::sized());
    assert_eq!(unsafe { fbrms_gains_default(g.as_mut_ptr()) }, FbrmsStatus::Ok);
    unsafe { g.assume_init() }
}

/// A state away from any symmetry, with every velocity non-zero.
fn test_state() -> State<3> {
    State {
        q: Coordinates { base: Vector3::new(0.01, -0.02, 0.003), arm: SVector::from([-0.3, 0.8, -1.0]) },
        qd: Coordinates { base: Vector3::new(0.05, 0.02, -0.01), arm: SVector::from([0.3, -0.2, 0.4]) },
    }
}

fn flat(c: &Coordinates<3>) -> [f64; 6] {
    let mut out = [0.0; 6];
    c.write_to(&mut out);
    out
}

#[test]
fn dims_and_physics_match_the_core() {
    let m = default_model();
    let (mut nb, mut nm, mut nt) = (0usize, 0usize, 0usize);
    assert_eq!(unsafe { fbrms_model_dims(m, &mut nb, &mut nm, &mut nt) }, FbrmsStatus::Ok);
    assert_eq!((nb, nm, nt), (3, 3, 2));

    let model: Model<3> = Model::new(&SystemParams::default()).unwrap();
    let mut data = Data::new();
    let s = test_state();
    compute_all_terms(&model, &mut data, &s);
    let (q, qd) = (flat(&s.q), flat(&s.qd));

    let mut h = [0.0; 36];
    assert_eq!(unsafe { fbrms_model_mass_matrix(m, q.as_ptr(), h.as_mut_ptr()) }, FbrmsStatus::Ok);
    let mut expected_h = [0.0; 36];
    data.write_mass_matrix(&mut expected_h);
    assert_eq!(h, expected_h);
    // Column-major and symmetric: H[r + 6c] == H[c + 6r], and H_bm sits below the diagonal block.
    assert_eq!(h[3], data.h_bm[(0, 0)]);
    assert_eq!(h[3 * 6], data.h_bm[(0, 0)]);

    let mut c = [0.0; 6];
    assert_eq!(unsafe { fbrms_model_bias_forces(m, q.as_ptr(), qd.as_ptr(), c.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(&c[..3], data.c_b.as_slice());
    assert_eq!(&c[3..], data.c_m.as_slice());

    let mut j = [0.0; 12];
    assert_eq!(unsafe { fbrms_model_jacobian(m, q.as_ptr(), j.as_mut_ptr()) }, FbrmsStatus::Ok);
    let mut expected_j = [0.0; 12];
    data.write_jacobian(&mut expected_j);
    assert_eq!(j, expected_j);

    let mut x = [0.0; 2];
    assert_eq!(unsafe { fbrms_model_end_effector(m, q.as_ptr(), x.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(x, [data.tip.x, data.tip.y]);

    let mut a = [0.0; 2];
    assert_eq!(unsafe { fbrms_model_jacobian_dot_qd(m, q.as_ptr(), qd.as_ptr(), a.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(a, [data.jdot_qd.x, data.jdot_qd.y]);

    let tau = [10.0, -20.0, 5.0];
    let f = [1.0, 2.0, -3.0];
    let mut qdd = [0.0; 6];
    assert_eq!(unsafe { fbrms_model_forward_dynamics(m, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), f.as_ptr(), qdd.as_mut_ptr()) }, FbrmsStatus::Ok);
    let expected = forward_dynamics(&model, &mut data, &s, &SVector::from(tau), &Vector3::from(f), &Mount::FIXED).unwrap();
    assert_eq!(qdd, flat(&expected));
    // NULL f_base is a zero force, which must change the answer here.
    let mut qdd0 = [0.0; 6];
    assert_eq!(unsafe { fbrms_model_forward_dynamics(m, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), ptr::null(), qdd0.as_mut_ptr()) }, FbrmsStatus::Ok);
    let expected0 = forward_dynamics(&model, &mut data, &s, &SVector::from(tau), &Vector3::zeros(), &Mount::FIXED).unwrap();
    assert_eq!(qdd0, flat(&expected0));
    assert_ne!(qdd0, qdd);

    let mut e = 0.0;
    assert_eq!(unsafe { fbrms_model_base_energy(m, q.as_ptr(), qd.as_ptr(), &mut e) }, FbrmsStatus::Ok);
    compute_all_terms(&model, &mut data, &s);
    assert_eq!(e, fbrms::multibody::base_energy(&model, &data, &s, &Mount::FIXED));
    unsafe { fbrms_model_free(m) };
}

#[test]
fn error_paths_return_their_status_and_message() {
    let m = default_model();
    let q = flat(&test_state().q);
    let mut h = [0.0; 36];
    assert_eq!(unsafe { fbrms_model_mass_matrix(m, ptr::null(), h.as_mut_ptr()) }, FbrmsStatus::NullPointer);
    assert!(last_message().contains("`q`"), "{}", last_message());
    assert_eq!(unsafe { fbrms_model_mass_matrix(ptr::null_mut(), q.as_ptr(), h.as_mut_ptr()) }, FbrmsStatus::NullPointer);
    assert!(last_message().contains("model"));
    let mut bad = q;
    bad[4] = f64::NAN;
    assert_eq!(unsafe { fbrms_model_mass_matrix(m, bad.as_ptr(), h.as_mut_ptr()) }, FbrmsStatus::NonFinite);
    assert!(last_message().contains("NaN or infinite"), "{}", last_message());
    assert_eq!(h, [0.0; 36], "a refused call must not write its output");

    let mut out = ptr::null_mut();
    let json = CString::new("{\"links\": [").unwrap();
    assert_eq!(unsafe { fbrms_model_new_from_json(json.as_ptr(), &mut out) }, FbrmsStatus::Json);
    assert!(out.is_null());
    assert!(last_message().starts_with("JSON error"), "{}", last_message());
    let json = CString::new("{\"base_stiffness\": [1, -2, 3]}").unwrap();
    assert_eq!(unsafe { fbrms_model_new_from_json(json.as_ptr(), &mut out) }, FbrmsStatus::InvalidParameter);
    assert!(last_message().contains("base_stiffness"));

    let gains = default_gains();
    let mut ctrl = ptr::null_mut();
    assert_eq!(unsafe { fbrms_controller_new(m, 7, &gains, &mut ctrl) }, FbrmsStatus::BadLaw);
    assert!(last_message().contains("law code 7") && last_message().contains("FBRMS_LAW_COUPLED (4)"), "{}", last_message());
    let mut bad = gains;
    bad.coupled_input_weight = 0.0;
    assert_eq!(unsafe { fbrms_controller_new(m, FBRMS_LAW_COUPLED, &bad, &mut ctrl) }, FbrmsStatus::InvalidParameter);
    assert!(last_message().contains("coupled_input_weight"), "{}", last_message());
    let mut short = gains;
    short.joint_damping_count = 2;
    assert_eq!(unsafe { fbrms_controller_new(m, FBRMS_LAW_LQR, &short, &mut ctrl) }, FbrmsStatus::WrongSize);
    assert!(ctrl.is_null());

    assert_eq!(unsafe { fbrms_controller_new(m, FBRMS_LAW_MBDF, &gains, &mut ctrl) }, FbrmsStatus::Ok);
    let mut d = std::mem::MaybeUninit::new(FbrmsDiagnostics::sized());
    assert_eq!(unsafe { fbrms_controller_diagnostics(ctrl, d.as_mut_ptr()) }, FbrmsStatus::NotReady);
    unsafe { fbrms_controller_free(ctrl) };

    let mut sim = ptr::null_mut();
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_LQR, &gains, f64::INFINITY, &mut sim) }, FbrmsStatus::NonFinite);
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_LQR, &gains, -1e-3, &mut sim) }, FbrmsStatus::InvalidParameter);
    assert!(sim.is_null());
    let name = unsafe { CStr::from_ptr(fbrms_status_name(FbrmsStatus::Diverged as i32)) };
    assert_eq!(name.to_str().unwrap(), "FBRMS_STATUS_DIVERGED");
    unsafe { fbrms_model_free(m) };
    // Freeing NULL is allowed.
    unsafe { fbrms_model_free(ptr::null_mut()) };
}

#[test]
fn controller_torque_is_the_core_controller() {
    let m = default_model();
    let gains = default_gains();
    let model: Model<3> = Model::new(&SystemParams::default()).unwrap();
    let mut data = Data::new();
    let s = test_state();
    let (q, qd) = (flat(&s.q), flat(&s.qd));
    let (xd, vd, ad) = ([5.5, -0.3], [0.1, 0.05], [-0.2, 0.3]);
    for law in Law::ALL {
        let mut ctrl = ptr::null_mut();
        assert_eq!(unsafe { fbrms_controller_new(m, law.code(), &gains, &mut ctrl) }, FbrmsStatus::Ok);
        let mut core = fbrms::Controller::<3, 2, 3>::new(&model, law, &fbrms::GainParams::default(), Default::default()).unwrap();
        let reference = fbrms::TaskPoint { position: xd.into(), velocity: vd.into(), acceleration: ad.into() };
        // Twice: the LQR's second call starts from the first call's Riccati solution (COUPLED's
        // handle re-linearises at every call, at the same state here, and must agree).
        for _ in 0..2 {
            let mut tau = [0.0; 3];
            let status = unsafe { fbrms_controller_torque(ctrl, q.as_ptr(), qd.as_ptr(), xd.as_ptr(), vd.as_ptr(), ad.as_ptr(), tau.as_mut_ptr()) };
            assert_eq!(status, FbrmsStatus::Ok, "{law}: {}", last_message());
            let out = core.compute(&model, &mut data, &s, &reference, 0.0).unwrap();
            assert_eq!(tau.as_slice(), out.tau.as_slice(), "{law}");
            let mut d = std::mem::MaybeUninit::new(FbrmsDiagnostics::sized());
            assert_eq!(unsafe { fbrms_controller_diagnostics(ctrl, d.as_mut_ptr()) }, FbrmsStatus::Ok);
            let d = unsafe { d.assume_init() };
            assert_eq!(d.n_m, 3);
            assert_eq!(&d.xi[..3], out.xi.as_slice());
            assert_eq!(d.health, out.health);
            assert_eq!(d.predicted_reaction[..3], <[f64; 3]>::from(out.predicted_reaction));
        }
        unsafe { fbrms_controller_free(ctrl) };
    }
    unsafe { fbrms_model_free(m) };
}

fn abi_run(law: Law, steps: u64) -> FbrmsMetrics {
    let m = default_model();
    let gains = default_gains();
    let mut sim = ptr::null_mut();
    assert_eq!(unsafe { fbrms_sim_new(m, law.code(), &gains, 1e-3, &mut sim) }, FbrmsStatus::Ok, "{}", last_message());
    unsafe { fbrms_model_free(m) }; // the simulation keeps its own copy
    assert_eq!(unsafe { fbrms_sim_step(sim, steps) }, FbrmsStatus::Ok, "{}", last_message());
    let mut t = 0.0;
    assert_eq!(unsafe { fbrms_sim_time(sim, &mut t) }, FbrmsStatus::Ok);
    assert_eq!(t, steps as f64 * 1e-3);
    let mut metrics = std::mem::MaybeUninit::new(FbrmsMetrics::sized());
    assert_eq!(unsafe { fbrms_sim_metrics(sim, metrics.as_mut_ptr()) }, FbrmsStatus::Ok);
    unsafe { fbrms_sim_free(sim) };
    unsafe { metrics.assume_init() }
}

#[test]
fn simulation_equals_the_rust_scenario_run() {
    let steps = 3000;
    for law in [Law::None, Law::Lqr, Law::Coupled] {
        let abi = abi_run(law, steps);
        let params = RunParams::default();
        let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)).unwrap();
        for _ in 0..steps {
            sim.step().unwrap();
        }
        let rust = sim.metrics();
        assert_eq!(abi.samples, steps + 1);
        assert_eq!(abi.samples, rust.samples);
        assert_eq!(abi.rms_error, rust.rms_error, "{law}");
        assert_eq!(abi.max_error, rust.max_error);
        assert_eq!(abi.peak_base_translation, rust.peak_base_translation);
        assert_eq!(abi.peak_base_rotation, rust.peak_base_rotation);
        assert_eq!(abi.base_energy_integral, rust.base_energy_integral);
        assert_eq!(&abi.peak_torque[..3], rust.peak_torque.as_slice());
        assert_eq!(abi.checkpoint_count, 2);
        assert_eq!(abi.checkpoint_time[..2], [40.0, 100.0]);
        assert_eq!(abi.checkpoint_reached[..2], [0, 0], "3 s reach neither 40 s nor 100 s");
    }
}

#[test]
fn different_handles_run_on_different_threads_at_once() {
    let serial = abi_run(Law::Lqr, 500);
    let threads: Vec<_> = (0..4).map(|_| std::thread::spawn(|| abi_run(Law::Lqr, 500))).collect();
    for t in threads {
        assert_eq!(t.join().unwrap(), serial);
    }
}

#[test]
fn other_arm_sizes_work_through_json() {
    let link = |length: f64| format!("{{\"mass\": 50.0, \"inertia\": 10.0, \"length\": {length}, \"com\": {}}}", length / 2.0);
    let json = format!("{{\"links\": [{}, {}, {}, {}]}}", link(1.6), link(1.6), link(1.2), link(0.8));
    let json = CString::new(json).unwrap();
    let mut m = ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_from_json(json.as_ptr(), &mut m) }, FbrmsStatus::Ok, "{}", last_message());
    let (mut nb, mut nm, mut nt) = (0, 0, 0);
    assert_eq!(unsafe { fbrms_model_dims(m, &mut nb, &mut nm, &mut nt) }, FbrmsStatus::Ok);
    assert_eq!(nm, 4);
    let mut gains = default_gains();
    let mut sim = ptr::null_mut();
    // fbrms_sim_new knows initial angles for 3 links only.
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_MBDF, &gains, 1e-3, &mut sim) }, FbrmsStatus::WrongSize);
    gains.joint_damping[3] = 80.0;
    gains.joint_damping_count = 4;
    let angles = [-0.3, 0.9, -0.9, 0.4];
    assert_eq!(unsafe { fbrms_sim_new_with_angles(m, FBRMS_LAW_MBDF, &gains, 1e-3, angles.as_ptr(), &mut sim) }, FbrmsStatus::Ok, "{}", last_message());
    assert_eq!(unsafe { fbrms_sim_step(sim, 200) }, FbrmsStatus::Ok, "{}", last_message());
    let (mut q, mut qd) = ([0.0; 7], [0.0; 7]);
    assert_eq!(unsafe { fbrms_sim_state(sim, q.as_mut_ptr(), qd.as_mut_ptr()) }, FbrmsStatus::Ok);
    let mut metrics = std::mem::MaybeUninit::new(FbrmsMetrics::sized());
    assert_eq!(unsafe { fbrms_sim_metrics(sim, metrics.as_mut_ptr()) }, FbrmsStatus::Ok);
    let metrics = unsafe { metrics.assume_init() };
    assert_eq!(metrics.n_m, 4);
    assert!(metrics.max_error < 1e-3, "4-link arm tracks: max error {} m", metrics.max_error);
    assert!(q.iter().chain(qd.iter()).all(|v| v.is_finite()));
    assert!((q[3] - angles[0]).abs() < 0.1 && q[3] != angles[0], "the arm moved a little");
    unsafe { fbrms_sim_free(sim) };
    unsafe { fbrms_model_free(m) };
}

#[test]
fn simulation_reports_its_reference_state_and_diagnostics() {
    let m = default_model();
    let gains = default_gains();
    let mut sim = ptr::null_mut();
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_BEDP, &gains, 1e-3, &mut sim) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_step(sim, 1234) }, FbrmsStatus::Ok);
    let params = RunParams::default();
    let mut rust = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Bedp, scenario::sim_config(&params)).unwrap();
    for _ in 0..1234 {
        rust.step().unwrap();
    }
    let expected = rust.trajectory().sample(1.234);
    let (mut x, mut v, mut a) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    assert_eq!(unsafe { fbrms_sim_reference(sim, x.as_mut_ptr(), v.as_mut_ptr(), a.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!((x, v, a), (expected.position.into(), expected.velocity.into(), expected.acceleration.into()));
    assert!(v != [0.0; 2], "the figure-eight is moving at 1.234 s");
    let (mut q, mut qd) = ([0.0; 6], [0.0; 6]);
    assert_eq!(unsafe { fbrms_sim_state(sim, q.as_mut_ptr(), qd.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(q, flat(&rust.state().q));
    assert_eq!(qd, flat(&rust.state().qd));
    let mut d = std::mem::MaybeUninit::new(FbrmsDiagnostics::sized());
    assert_eq!(unsafe { fbrms_sim_diagnostics(sim, d.as_mut_ptr()) }, FbrmsStatus::Ok);
    let d = unsafe { d.assume_init() };
    let control = rust.snapshot().control;
    assert_eq!(&d.tau[..3], control.tau.as_slice());
    assert_eq!(d.health, control.health);
    assert_eq!(d.reference[..2], x);
    // A NULL output refuses the call without touching the others.
    assert_eq!(unsafe { fbrms_sim_reference(sim, x.as_mut_ptr(), ptr::null_mut(), a.as_mut_ptr()) }, FbrmsStatus::NullPointer);
    assert!(last_message().contains("xd_d"));
    unsafe { fbrms_sim_free(sim) };
    unsafe { fbrms_model_free(m) };
}

#[test]
fn a_failed_step_keeps_the_last_good_state() {
    // A 4-link arm whose self-motion under MBDF drifts until H_bm S collapses, a little after 3.1 s.
    let json = CString::new(
        "{\"links\": [{\"mass\": 50, \"inertia\": 10, \"length\": 1.6, \"com\": 0.8}, {\"mass\": 60, \"inertia\": 12, \"length\": 1.6, \"com\": 0.7}, \
         {\"mass\": 40, \"inertia\": 8, \"length\": 1.2, \"com\": 0.6}, {\"mass\": 200, \"inertia\": 30, \"length\": 0.8, \"com\": 0.4}]}",
    )
    .unwrap();
    let mut m = ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_from_json(json.as_ptr(), &mut m) }, FbrmsStatus::Ok, "{}", last_message());
    let mut gains = default_gains();
    gains.joint_damping[3] = 80.0;
    gains.joint_damping_count = 4;
    let angles = [-0.6, 0.4, 0.9, 0.4];
    let mut sim = ptr::null_mut();
    assert_eq!(unsafe { fbrms_sim_new_with_angles(m, FBRMS_LAW_MBDF, &gains, 1e-3, angles.as_ptr(), &mut sim) }, FbrmsStatus::Ok, "{}", last_message());
    assert_eq!(unsafe { fbrms_sim_step(sim, 10_000) }, FbrmsStatus::RedundancySingular);
    let message = last_message();
    assert!(message.starts_with("redundancy resolution singular at t = 3.1"), "{message}");
    let mut t = 0.0;
    assert_eq!(unsafe { fbrms_sim_time(sim, &mut t) }, FbrmsStatus::Ok);
    assert!(t > 3.0 && t < 3.2, "stopped at {t} s");
    let (mut q, mut qd) = ([0.0; 7], [0.0; 7]);
    assert_eq!(unsafe { fbrms_sim_state(sim, q.as_mut_ptr(), qd.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert!(q.iter().chain(&qd).all(|v| v.is_finite()));
    let mut metrics = std::mem::MaybeUninit::new(FbrmsMetrics::sized());
    assert_eq!(unsafe { fbrms_sim_metrics(sim, metrics.as_mut_ptr()) }, FbrmsStatus::Ok);
    let metrics = unsafe { metrics.assume_init() };
    assert_eq!(metrics.end_time, t);
    assert_eq!(metrics.samples, (t / 1e-3).round() as u64 + 1);
    // The simulation stays at the last good state: the next step fails the same way.
    assert_eq!(unsafe { fbrms_sim_step(sim, 1) }, FbrmsStatus::RedundancySingular);
    let mut t2 = 0.0;
    assert_eq!(unsafe { fbrms_sim_time(sim, &mut t2) }, FbrmsStatus::Ok);
    assert_eq!(t2, t);
    unsafe { fbrms_sim_free(sim) };
    unsafe { fbrms_model_free(m) };
}

#[test]
fn a_base_force_through_the_abi_drives_the_core_simulation_alike() {
    let force = [40.0, -25.0, 6.0];
    let steps = 2000;
    let m = default_model();
    let gains = default_gains();
    let mut sim = ptr::null_mut();
    assert_eq!(unsafe { fbrms_sim_new(m, Law::Lqr.code(), &gains, 1e-3, &mut sim) }, FbrmsStatus::Ok, "{}", last_message());
    unsafe { fbrms_model_free(m) };
    assert_eq!(unsafe { fbrms_sim_set_base_force(sim, ptr::null()) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_set_base_force(ptr::null_mut(), force.as_ptr()) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_set_base_force(sim, [f64::NAN, 0.0, 0.0].as_ptr()) }, FbrmsStatus::NonFinite);
    assert!(last_message().contains("force"), "{}", last_message());
    assert_eq!(unsafe { fbrms_sim_set_base_force(sim, force.as_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_step(sim, steps) }, FbrmsStatus::Ok, "{}", last_message());
    let (mut q, mut qd) = ([0.0; 6], [0.0; 6]);
    assert_eq!(unsafe { fbrms_sim_state(sim, q.as_mut_ptr(), qd.as_mut_ptr()) }, FbrmsStatus::Ok);
    unsafe { fbrms_sim_free(sim) };

    let params = RunParams::default();
    let mut forced = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
    forced.set_base_force(Vector3::from(force)).unwrap();
    let mut free = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
    for _ in 0..steps {
        forced.step().unwrap();
        free.step().unwrap();
    }
    assert_eq!(q, flat(&forced.state().q), "the refused NaN force must not have been applied");
    assert_eq!(qd, flat(&forced.state().qd));
    // The force really acts: after 2 s the base has moved measurably off the unforced run.
    let dx = (forced.state().q.base - free.state().q.base).xy().norm();
    assert!(dx > 1e-4, "base moved only {dx} m off the unforced run");
}

#[test]
fn a_mount_through_the_abi_drives_the_core_simulation_alike() {
    let pose = [0.02, -0.01, 0.003];
    let velocity = [0.05, 0.02, -0.004];
    let steps = 1500;
    let m = default_model();
    let gains = default_gains();
    let mut sim = ptr::null_mut();
    assert_eq!(unsafe { fbrms_sim_new(m, Law::Bedp.code(), &gains, 1e-3, &mut sim) }, FbrmsStatus::Ok, "{}", last_message());
    unsafe { fbrms_model_free(m) };
    let mut force = [0.0; 3];
    assert_eq!(unsafe { fbrms_sim_mount_force(sim, force.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(force, [0.0; 3], "at rest on the fixed mount the springs are slack");
    assert_eq!(unsafe { fbrms_sim_set_mount(sim, ptr::null(), velocity.as_ptr()) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_set_mount(sim, pose.as_ptr(), ptr::null()) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_set_mount(ptr::null_mut(), pose.as_ptr(), velocity.as_ptr()) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_set_mount(sim, [0.0, f64::INFINITY, 0.0].as_ptr(), velocity.as_ptr()) }, FbrmsStatus::NonFinite);
    assert!(last_message().contains("mount"), "{}", last_message());
    assert_eq!(unsafe { fbrms_sim_mount_force(sim, ptr::null_mut()) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_set_mount(sim, pose.as_ptr(), velocity.as_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_step(sim, steps) }, FbrmsStatus::Ok, "{}", last_message());
    let (mut q, mut qd) = ([0.0; 6], [0.0; 6]);
    assert_eq!(unsafe { fbrms_sim_state(sim, q.as_mut_ptr(), qd.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_mount_force(sim, force.as_mut_ptr()) }, FbrmsStatus::Ok);
    unsafe { fbrms_sim_free(sim) };

    let params = RunParams::default();
    let mount = fbrms::multibody::planar::Mount { pose: Vector3::from(pose), velocity: Vector3::from(velocity) };
    let mut core = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Bedp, scenario::sim_config(&params)).unwrap();
    core.set_mount(mount).unwrap();
    for _ in 0..steps {
        core.step().unwrap();
    }
    assert_eq!(q, flat(&core.state().q), "the refused infinite mount must not have been applied");
    assert_eq!(qd, flat(&core.state().qd));
    // The mount glided on with its velocity (set once, never updated) for the 1.5 s.
    let mount = *core.mount();
    assert!((mount.pose - Vector3::from(pose) - Vector3::from(velocity) * 1.5).norm() < 1e-12, "{:?}", mount.pose);
    // The springs' pull on the mount is the spring law at the state the ABI reported.
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    let deflection = Vector3::from_column_slice(&q[..3]) - mount.pose;
    let (s, c) = mount.pose.z.sin_cos();
    let local = Vector3::new(c * deflection.x + s * deflection.y, -s * deflection.x + c * deflection.y, deflection.z);
    let k = model.stiffness;
    let spring = Vector3::new(c * k.x * local.x - s * k.y * local.y, s * k.x * local.x + c * k.y * local.y, k.z * local.z - (k.x - k.y) * local.x * local.y);
    assert!((Vector3::from(force) - spring).norm() < 1e-9 * spring.norm(), "mount force {force:?} vs the spring law {spring:?}");
}
