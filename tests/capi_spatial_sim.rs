//! The C ABI's simulations and controllers on spatial models, called from Rust through their
//! `extern "C"` functions: the simulation equals `scenario::tracking` of the same run built
//! natively, bit for bit, for the five laws (state, metrics, diagnostics, reference); a
//! controller handle fed the simulation's states gives the simulation's torques; the 6-DoF
//! mount port against the native setter and the mount force against the spring law written
//! out; bad input refused with a clear status and message.

use std::ffi::{CStr, CString};
use std::ptr;

use fbrms::capi::*;
use fbrms::control::Law;
use fbrms::multibody::spatial::{self, planar6, spatial7, SpatialSystemParams};
use fbrms::params::spatial::{planar6_run, spatial7_run};
use fbrms::params::RunParams;
use fbrms::sim::scenario;

fn last_message() -> String {
    unsafe { CStr::from_ptr(fbrms_last_error_message()) }.to_str().unwrap().to_owned()
}

fn model(params: &SpatialSystemParams) -> *mut FbrmsModel {
    let text = CString::new(serde_json::to_string(params).unwrap()).unwrap();
    let mut m = ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_from_json(text.as_ptr(), &mut m) }, FbrmsStatus::Ok, "{}", last_message());
    m
}

fn gains_for(m: *const FbrmsModel) -> FbrmsGains {
    let mut g = FbrmsGains::sized();
    assert_eq!(unsafe { fbrms_gains_for_model(m, &mut g) }, FbrmsStatus::Ok, "{}", last_message());
    g
}

fn new_sim(m: *const FbrmsModel, law: i32, gains: &FbrmsGains) -> *mut FbrmsSim {
    let mut sim = ptr::null_mut();
    assert_eq!(unsafe { fbrms_sim_new(m, law, gains, 1e-3, &mut sim) }, FbrmsStatus::Ok, "{}", last_message());
    sim
}

fn sim_state(sim: *const FbrmsSim, n: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
    assert_eq!(unsafe { fbrms_sim_state(sim, q.as_mut_ptr(), qd.as_mut_ptr()) }, FbrmsStatus::Ok);
    (q, qd)
}

const LAWS: [(i32, Law); 5] = [(FBRMS_LAW_NONE, Law::None), (FBRMS_LAW_MBDF, Law::Mbdf), (FBRMS_LAW_BEDP, Law::Bedp), (FBRMS_LAW_LQR, Law::Lqr), (FBRMS_LAW_COUPLED, Law::Coupled)];

/// The C simulation of `system` against the native tracking run of `run` (the scenario the
/// C library is documented to take for it) over `steps` steps, compared every `every`.
fn c_equals_native<const NT: usize, const NM: usize>(system: SpatialSystemParams, run: RunParams<SpatialSystemParams>, law_code: i32, law: Law, steps: u64, every: u64) {
    let m = model(&system);
    let gains = gains_for(m);
    let run = RunParams { system, ..run };
    let native_gains = gains.to_params_for_test();
    assert_eq!(native_gains, run.gains, "fbrms_gains_for_model gives the scenario's gains");
    let sim = new_sim(m, law_code, &gains);
    let mut native = scenario::tracking::<spatial::Model<NT, NM>, 6, NT, NM>(&run, law, scenario::sim_config(&run)).unwrap();
    let n = 6 + NM;
    for k in 0..=steps / every {
        let (q, qd) = sim_state(sim, n);
        let state = native.state();
        let (mut nq, mut nqd) = (vec![0.0; n], vec![0.0; n]);
        state.q.write_to(&mut nq);
        state.qd.write_to(&mut nqd);
        assert_eq!((q, qd), (nq, nqd), "{law} state after {} steps", k * every);
        let mut t = f64::NAN;
        assert_eq!(unsafe { fbrms_sim_time(sim, &mut t) }, FbrmsStatus::Ok);
        assert_eq!(t, native.time());
        let mut d = FbrmsDiagnostics::sized();
        assert_eq!(unsafe { fbrms_sim_diagnostics(sim, &mut d) }, FbrmsStatus::Ok);
        let o = native.snapshot().control;
        assert_eq!((d.n_b, d.n_m, d.n_t), (6, NM, NT));
        assert_eq!(&d.tau[..NM], o.tau.as_slice(), "{law} tau");
        assert_eq!(&d.xi[..NM], o.xi.as_slice());
        assert_eq!(&d.target_reaction[..6], o.target_reaction.as_slice());
        assert_eq!(&d.predicted_reaction[..6], o.predicted_reaction.as_slice());
        assert_eq!(&d.tip[..NT], o.tip.as_slice());
        assert_eq!(&d.xdd_r[..NT], o.xdd_r.as_slice());
        assert_eq!((d.health, d.base_energy), (o.health, o.base_energy));
        assert!(d.tau[NM..].iter().chain(&d.tip[NT..]).all(|v| *v == 0.0), "unused entries are zero");
        let (mut x, mut v, mut a) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        assert_eq!(unsafe { fbrms_sim_reference(sim, x.as_mut_ptr(), v.as_mut_ptr(), a.as_mut_ptr()) }, FbrmsStatus::Ok);
        let r = native.snapshot().reference;
        assert_eq!((&x[..NT], &v[..NT], &a[..NT]), (r.position.as_slice(), r.velocity.as_slice(), r.acceleration.as_slice()));
        if k * every < steps {
            assert_eq!(unsafe { fbrms_sim_step(sim, every) }, FbrmsStatus::Ok, "{law}: {}", last_message());
            for _ in 0..every {
                native.step().unwrap();
            }
        }
    }
    let mut metrics = FbrmsMetrics::sized();
    assert_eq!(unsafe { fbrms_sim_metrics(sim, &mut metrics) }, FbrmsStatus::Ok);
    let r = native.metrics();
    assert_eq!(metrics.samples, steps + 1);
    assert_eq!(
        [metrics.rms_error, metrics.max_error, metrics.peak_base_translation, metrics.peak_base_rotation, metrics.base_energy_integral, metrics.final_base_energy],
        [r.rms_error, r.max_error, r.peak_base_translation, r.peak_base_rotation, r.base_energy_integral, r.final_base_energy],
        "{law} metrics"
    );
    assert_eq!(metrics.n_m, NM);
    assert_eq!(&metrics.peak_torque[..NM], r.peak_torque.as_slice());
    assert_eq!(&metrics.checkpoint_time[..2], &[40.0, 100.0]);
    assert!(metrics.rms_error > 0.0 && metrics.base_energy_integral > 0.0, "the run moved: {metrics:?}");
    unsafe {
        fbrms_sim_free(sim);
        fbrms_model_free(m);
    }
}

/// `FbrmsGains::to_params` is crate-private: the same conversion written out.
trait ToParams {
    fn to_params_for_test(&self) -> fbrms::params::GainParams;
}

impl ToParams for FbrmsGains {
    fn to_params_for_test(&self) -> fbrms::params::GainParams {
        fbrms::params::GainParams {
            kp: self.kp,
            kd: self.kd,
            joint_damping: self.joint_damping[..self.joint_damping_count].to_vec(),
            energy_gain: self.energy_gain[..self.energy_gain_count].to_vec(),
            lqr_weight: self.lqr_weight,
            coupled_posture_weight: self.coupled_posture_weight,
            coupled_posture_rate_weight: self.coupled_posture_rate_weight,
            coupled_input_weight: self.coupled_input_weight,
            coupled_refresh_period: self.coupled_refresh_period,
            coupled_feedforward: self.coupled_feedforward,
        }
    }
}

#[test]
fn spatial7_simulation_equals_the_native_run_bit_for_bit_for_the_five_laws() {
    for (code, law) in LAWS {
        c_equals_native::<3, 7>(spatial7(), spatial7_run(), code, law, 3000, 500);
    }
}

#[test]
fn planar6_takes_its_own_scenario_and_equals_the_native_run() {
    for (code, law) in [LAWS[0], LAWS[3]] {
        c_equals_native::<2, 3>(planar6(), planar6_run(), code, law, 1000, 500);
    }
}

#[test]
fn a_two_row_spatial_task_runs_through_the_same_functions() {
    let mut system = spatial7();
    system.task = "xz".into();
    // The documented run: spatial7's, its figure untilted in the task's plane.
    let mut run = spatial7_run();
    run.trajectory.tilt = 0.0;
    c_equals_native::<2, 7>(system, run, FBRMS_LAW_BEDP, Law::Bedp, 500, 250);
}

/// A controller handle fed each state and reference of the simulation returns the torque the
/// simulation applied, bit for bit (the same law state advanced through the same states).
/// COUPLED's warm start continues its Riccati solution's drift over the time since the last
/// refresh, which the clockless handle does not have: equal to its CARE tolerance.
#[test]
fn controller_torque_equals_the_simulations() {
    let m = model(&spatial7());
    for (code, law) in LAWS {
        let mut gains = gains_for(m);
        // The handle re-linearises COUPLED at every call; so does a simulation with period 0.
        gains.coupled_refresh_period = 0.0;
        let sim = new_sim(m, code, &gains);
        let mut ctrl = ptr::null_mut();
        assert_eq!(unsafe { fbrms_controller_new(m, code, &gains, &mut ctrl) }, FbrmsStatus::Ok, "{}", last_message());
        for step in 0..150 {
            let (q, qd) = sim_state(sim, 13);
            let (mut x, mut v, mut a) = ([0.0; 3], [0.0; 3], [0.0; 3]);
            assert_eq!(unsafe { fbrms_sim_reference(sim, x.as_mut_ptr(), v.as_mut_ptr(), a.as_mut_ptr()) }, FbrmsStatus::Ok);
            let mut tau = [f64::NAN; 7];
            assert_eq!(unsafe { fbrms_controller_torque(ctrl, q.as_ptr(), qd.as_ptr(), x.as_ptr(), v.as_ptr(), a.as_ptr(), tau.as_mut_ptr()) }, FbrmsStatus::Ok, "{}", last_message());
            let (mut dc, mut ds) = (FbrmsDiagnostics::sized(), FbrmsDiagnostics::sized());
            assert_eq!(unsafe { fbrms_controller_diagnostics(ctrl, &mut dc) }, FbrmsStatus::Ok);
            assert_eq!(unsafe { fbrms_sim_diagnostics(sim, &mut ds) }, FbrmsStatus::Ok);
            if law == Law::Coupled {
                let scale = ds.tau[..7].iter().fold(0.0f64, |m, t| m.max(t.abs()));
                let worst = tau.iter().zip(&ds.tau[..7]).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(worst <= 1e-9 * scale, "{law} at step {step}: {worst} N m of {scale}");
            } else {
                assert_eq!(tau, ds.tau[..7], "{law} at step {step}");
                assert_eq!(dc, ds, "{law} at step {step}: every diagnostic");
            }
            assert_eq!(unsafe { fbrms_sim_step(sim, 1) }, FbrmsStatus::Ok);
        }
        unsafe {
            fbrms_controller_free(ctrl);
            fbrms_sim_free(sim);
        }
    }
    unsafe { fbrms_model_free(m) };
}

/// The mount port: the zero mount is the ground, bit for bit; a turned, gliding mount set
/// through the C function is the native `Simulation::set_mount` of the same
/// `spatial::Mount`, bit for bit; a mount past the chain's tilt limit is refused, the mount
/// in use kept. The mount force's translational rows are the spring law written out from
/// the model's own spring matrices (`K_t (p_b - p_m) + D_t pdot_b` for an unturned mount at
/// rest, diagonal springs).
#[test]
fn the_mount_port() {
    let mut system = spatial7();
    system.base_damping = [40.0, 30.0, 20.0, 10.0, 5.0, 2.5];
    let m = model(&system);
    let gains = gains_for(m);
    let (sim, reference) = (new_sim(m, FBRMS_LAW_LQR, &gains), new_sim(m, FBRMS_LAW_LQR, &gains));
    let zero = [0.0; 6];
    assert_eq!(unsafe { fbrms_sim_set_mount(sim, zero.as_ptr(), zero.as_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_step(sim, 300) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_step(reference, 300) }, FbrmsStatus::Ok);
    assert_eq!(sim_state(sim, 13), sim_state(reference, 13), "the zero mount is the ground, bit for bit");

    // An unturned mount at rest, moved by p: the springs' force on it, written out.
    let p = [0.004, -0.003, 0.002];
    let shifted = [p[0], p[1], p[2], 0.0, 0.0, 0.0];
    assert_eq!(unsafe { fbrms_sim_set_mount(sim, shifted.as_ptr(), zero.as_ptr()) }, FbrmsStatus::Ok);
    let (mut k, mut d) = ([0.0; 36], [0.0; 36]);
    assert_eq!(unsafe { fbrms_model_base_spring_matrices(m, k.as_mut_ptr(), d.as_mut_ptr()) }, FbrmsStatus::Ok);
    let (q, qd) = sim_state(sim, 13);
    let mut force = [0.0; 6];
    assert_eq!(unsafe { fbrms_sim_mount_force(sim, force.as_mut_ptr()) }, FbrmsStatus::Ok);
    for i in 0..3 {
        let expected = k[i * 6 + i] * (q[i] - p[i]) + d[i * 6 + i] * qd[i];
        assert!((force[i] - expected).abs() <= 1e-12 * expected.abs().max(1.0), "mount force {i}: {} against {expected}", force[i]);
        assert!(expected.abs() > 1.0, "the springs are stretched: {expected} N");
    }

    // A turned, gliding mount: the C port and the native setter run the same loop.
    let mut native = scenario::tracking::<spatial::Model<3, 7>, 6, 3, 7>(&RunParams { system: system.clone(), ..spatial7_run() }, Law::Lqr, scenario::sim_config(&RunParams { system, ..spatial7_run() })).unwrap();
    let fresh = new_sim(m, FBRMS_LAW_LQR, &gains);
    let pose = [0.001, -0.0005, 0.0015, 0.002, -0.003, 0.0025];
    let velocity = [1e-4, 2e-4, -1e-4, 2e-4, -1e-4, 3e-4];
    assert_eq!(unsafe { fbrms_sim_set_mount(fresh, pose.as_ptr(), velocity.as_ptr()) }, FbrmsStatus::Ok, "{}", last_message());
    native.set_mount(spatial::Mount { pose: pose.into(), velocity: velocity.into() }).unwrap();
    assert_eq!(unsafe { fbrms_sim_step(fresh, 300) }, FbrmsStatus::Ok, "{}", last_message());
    for _ in 0..300 {
        native.step().unwrap();
    }
    let (mut nq, mut nqd) = (vec![0.0; 13], vec![0.0; 13]);
    native.state().q.write_to(&mut nq);
    native.state().qd.write_to(&mut nqd);
    assert_eq!(sim_state(fresh, 13), (nq.clone(), nqd.clone()), "the turned gliding mount, bit for bit");
    assert_eq!(unsafe { fbrms_sim_mount_force(fresh, force.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(force, <[f64; 6]>::from(native.mount_force()));

    // Refused, the mount in use kept: tilted past the chain's limit, NaN, NULL.
    let tilted = [0.0, 0.0, 0.0, 0.0, 1.5, 0.0];
    assert_eq!(unsafe { fbrms_sim_set_mount(fresh, tilted.as_ptr(), zero.as_ptr()) }, FbrmsStatus::InvalidParameter);
    assert!(last_message().contains("ry"), "{}", last_message());
    let nan = [0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(unsafe { fbrms_sim_set_mount(fresh, zero.as_ptr(), nan.as_ptr()) }, FbrmsStatus::NonFinite);
    assert_eq!(unsafe { fbrms_sim_set_mount(fresh, ptr::null(), zero.as_ptr()) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_mount_force(fresh, ptr::null_mut()) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_step(fresh, 10) }, FbrmsStatus::Ok);
    for _ in 0..10 {
        native.step().unwrap();
    }
    native.state().q.write_to(&mut nq);
    native.state().qd.write_to(&mut nqd);
    assert_eq!(sim_state(fresh, 13), (nq, nqd), "refused mounts left the run as it was");

    // A base force of six entries acts (M_rz turns the base about rz).
    let f = [0.0, 0.0, 0.0, 0.0, 0.0, 50.0];
    assert_eq!(unsafe { fbrms_sim_set_mount(sim, zero.as_ptr(), zero.as_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_set_base_force(sim, f.as_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_step(sim, 10) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_step(reference, 10) }, FbrmsStatus::Ok);
    assert_ne!(sim_state(sim, 13).1[5], sim_state(reference, 13).1[5], "M_rz turns the base about rz");
    unsafe {
        fbrms_sim_free(sim);
        fbrms_sim_free(fresh);
        fbrms_sim_free(reference);
        fbrms_model_free(m);
    }
}

#[test]
fn bad_input_is_refused_with_a_clear_status_and_message() {
    let m = model(&spatial7());
    let gains = gains_for(m);
    let mut sim = 1usize as *mut FbrmsSim;
    let mut ctrl = 1usize as *mut FbrmsController;

    // The planar 3-link gains on the 7-joint arm: the sizes are named.
    let mut planar = FbrmsGains::sized();
    assert_eq!(unsafe { fbrms_gains_default(&mut planar) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_LQR, &planar, 1e-3, &mut sim) }, FbrmsStatus::WrongSize);
    assert!(sim.is_null() && last_message().contains("joint_damping"), "{}", last_message());
    let mut wrong_base = gains;
    wrong_base.energy_gain_count = 3;
    assert_eq!(unsafe { fbrms_controller_new(m, FBRMS_LAW_BEDP, &wrong_base, &mut ctrl) }, FbrmsStatus::WrongSize);
    assert!(ctrl.is_null() && last_message().contains("energy_gain"), "{}", last_message());
    let mut too_many = gains;
    too_many.energy_gain_count = 7;
    assert_eq!(unsafe { fbrms_controller_new(m, FBRMS_LAW_BEDP, &too_many, &mut ctrl) }, FbrmsStatus::WrongSize);

    // NULL, NaN, a law that does not exist.
    assert_eq!(unsafe { fbrms_sim_new(ptr::null(), FBRMS_LAW_LQR, &gains, 1e-3, &mut sim) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_LQR, ptr::null(), 1e-3, &mut sim) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_LQR, &gains, 1e-3, ptr::null_mut()) }, FbrmsStatus::NullPointer);
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_LQR, &gains, f64::NAN, &mut sim) }, FbrmsStatus::NonFinite);
    assert!(last_message().contains("dt"), "{}", last_message());
    assert_eq!(unsafe { fbrms_sim_new(m, 99, &gains, 1e-3, &mut sim) }, FbrmsStatus::BadLaw);
    assert!(last_message().contains("FBRMS_LAW_COUPLED"), "{}", last_message());
    let mut angles = [0.1; 7];
    angles[4] = f64::INFINITY;
    assert_eq!(unsafe { fbrms_sim_new_with_angles(m, FBRMS_LAW_NONE, &gains, 1e-3, angles.as_ptr(), &mut sim) }, FbrmsStatus::NonFinite);
    assert!(last_message().contains("arm_angles"), "{}", last_message());
    assert_eq!(unsafe { fbrms_sim_new_with_angles(m, FBRMS_LAW_NONE, &gains, 1e-3, ptr::null(), &mut sim) }, FbrmsStatus::NullPointer);
    assert!(sim.is_null());
    let mut tau = [0.0; 7];
    let (q, x) = ([0.0; 13], [0.0; 3]);
    assert_eq!(unsafe { fbrms_controller_new(m, FBRMS_LAW_MBDF, &gains, &mut ctrl) }, FbrmsStatus::Ok);
    let mut d = FbrmsDiagnostics::sized();
    assert_eq!(unsafe { fbrms_controller_diagnostics(ctrl, &mut d) }, FbrmsStatus::NotReady);
    let mut nan_q = q;
    nan_q[9] = f64::NAN;
    assert_eq!(unsafe { fbrms_controller_torque(ctrl, nan_q.as_ptr(), q.as_ptr(), x.as_ptr(), x.as_ptr(), x.as_ptr(), tau.as_mut_ptr()) }, FbrmsStatus::NonFinite);
    assert_eq!(unsafe { fbrms_controller_torque(ctrl, q.as_ptr(), q.as_ptr(), ptr::null(), x.as_ptr(), x.as_ptr(), tau.as_mut_ptr()) }, FbrmsStatus::NullPointer);
    unsafe { fbrms_controller_free(ctrl) };

    // A diagnostics struct of another size (another header's) is refused, nothing written.
    let mut small = FbrmsDiagnostics::sized();
    small.struct_size -= 8;
    let s = new_sim(m, FBRMS_LAW_NONE, &gains);
    assert_eq!(unsafe { fbrms_sim_diagnostics(s, &mut small) }, FbrmsStatus::AbiMismatch);
    assert_eq!(small.n_m, 0);
    unsafe { fbrms_sim_free(s) };

    // A non-redundant arm (planar6's first 2 joints, 2 task rows): the reaction laws are
    // refused by name; NONE runs, but fbrms_sim_new has no initial angles for 2 joints.
    let mut two = planar6();
    two.joints.truncate(2);
    let m3 = model(&two);
    let mut g3 = gains_for(m3);
    g3.joint_damping_count = 2;
    for law in [FBRMS_LAW_MBDF, FBRMS_LAW_BEDP, FBRMS_LAW_LQR, FBRMS_LAW_COUPLED] {
        assert_eq!(unsafe { fbrms_controller_new(m3, law, &g3, &mut ctrl) }, FbrmsStatus::InvalidParameter);
        assert!(ctrl.is_null() && last_message().contains("needs a redundant arm"), "{}", last_message());
    }
    assert_eq!(unsafe { fbrms_controller_new(m3, FBRMS_LAW_NONE, &g3, &mut ctrl) }, FbrmsStatus::Ok);
    unsafe { fbrms_controller_free(ctrl) };
    assert_eq!(unsafe { fbrms_sim_new(m3, FBRMS_LAW_NONE, &g3, 1e-3, &mut sim) }, FbrmsStatus::WrongSize);
    assert!(sim.is_null() && last_message().contains("fbrms_sim_new_with_angles"), "{}", last_message());
    unsafe {
        fbrms_model_free(m3);
        fbrms_model_free(m);
    }
}
