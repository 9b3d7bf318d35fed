//! The spatial scenarios run by the one closed loop: `planar6` (the planar arm on the 6-DoF
//! base) reproduces the planar scenario's figures and never leaves the plane; `spatial7`'s
//! five laws run both cases and COUPLED beats both NONE (base energy during the task) and
//! the paper's LQR (the residual energy after it); the torque law's output redefinition holds
//! for spatial arms exactly as for planar ones; and bad spatial runs are refused by name.

mod common;

use common::Rng;
use fbrms::linalg::redundancy::ArmPseudoInverse;
use fbrms::multibody::spatial;
use fbrms::multibody::{forward_dynamics, planar, Coordinates, DataOf, Multibody, State};
use fbrms::params::spatial::{planar6_run, spatial7_run, SpatialSystemParams};
use fbrms::sim::scenario;
use fbrms::{Controller, ControllerConfig, Error, GainParams, Law, RunMetrics, RunParams, TaskPoint};
use nalgebra::{DMatrix, DVector, SVector};

const PAPER_LAWS: [Law; 4] = [Law::None, Law::Mbdf, Law::Bedp, Law::Lqr];

/// Every figure of a run, for comparison: tracking, base, energies, the integral, torques.
fn figures<const NM: usize>(m: &RunMetrics<NM>, checkpoints: &[f64]) -> Vec<(String, f64)> {
    let mut out = vec![
        ("rms_error".to_string(), m.rms_error),
        ("max_error".into(), m.max_error),
        ("peak_base_translation".into(), m.peak_base_translation),
        ("peak_base_rotation".into(), m.peak_base_rotation),
        ("base_energy_integral".into(), m.base_energy_integral),
    ];
    for t in checkpoints {
        out.push((format!("base_energy_{t}s"), m.base_energy_at(*t).expect("checkpoint reached")));
    }
    out.extend(m.peak_torque.iter().enumerate().map(|(i, v)| (format!("peak_torque[{i}]"), *v)));
    out
}

/// The figures agree to `tolerance` relative.
fn assert_same(what: &str, planar: &[(String, f64)], spatial: &[(String, f64)], tolerance: f64) {
    assert_eq!(planar.len(), spatial.len(), "{what}");
    let mut worst = 0.0_f64;
    for ((name, p), (_, s)) in planar.iter().zip(spatial) {
        let relative = (p - s).abs() / p.abs().max(f64::MIN_POSITIVE);
        assert!(relative <= tolerance, "{what}: {name} is {s:e} on planar6, {p:e} on the planar model ({relative:e} relative)");
        worst = worst.max(relative);
    }
    eprintln!("{what}: planar6 within {worst:.1e} of the planar figures");
}

/// How closely planar6 reproduces a law's planar figures: the issue's 1e-9 for every paper
/// law (the LQR's because planar6's base stays plane-decoupled, so its Riccati equation is
/// solved as two planar ones, the in-plane one on the planar base's arithmetic).
fn agreement(_law: Law) -> f64 {
    1e-9
}

#[test]
fn planar6_reproduces_the_planar_scenario_and_never_leaves_the_plane() {
    let (planar_params, planar6_params) = (RunParams::default(), planar6_run());
    for law in PAPER_LAWS {
        // Tracking, 100 s.
        let mut p = scenario::tracking::<planar::Model<3>, _, _, _>(&planar_params, law, scenario::sim_config(&planar_params)).unwrap();
        p.run_until(planar_params.duration, |_| {}).unwrap();
        let mut s = scenario::tracking::<spatial::Model<2, 3>, _, _, _>(&planar6_params, law, scenario::sim_config(&planar6_params)).unwrap();
        let mut out_of_plane = 0.0_f64;
        s.run_until(planar6_params.duration, |sim| {
            let (q, qd) = (&sim.state().q.base, &sim.state().qd.base);
            for k in [2, 3, 4] {
                out_of_plane = out_of_plane.max(q[k].abs()).max(qd[k].abs());
            }
        })
        .unwrap();
        assert_eq!(out_of_plane, 0.0, "{law}: z, rx, ry left zero");
        if law == Law::Lqr {
            assert!(s.controller().split_riccati_regulators().is_some() && s.controller().spatial_riccati_regulator().is_none(), "planar6's LQR left its split regulators");
        }
        assert_same(&format!("{law} tracking"), &figures(&p.metrics(), &[40.0, 100.0]), &figures(&s.metrics(), &[40.0, 100.0]), agreement(law));

        // Free vibration, 60 s.
        let mut p = scenario::free_vibration::<planar::Model<3>, _, _, _>(&planar_params, law, scenario::sim_config(&planar_params)).unwrap();
        p.run_until(scenario::FREE_VIBRATION_DURATION, |_| {}).unwrap();
        let mut s = scenario::free_vibration::<spatial::Model<2, 3>, _, _, _>(&planar6_params, law, scenario::sim_config(&planar6_params)).unwrap();
        assert_eq!(s.state().q.base.as_slice(), &[0.01, 0.01, 0.0, 0.0, 0.0, 0.001]);
        s.run_until(scenario::FREE_VIBRATION_DURATION, |sim| assert!([2, 3, 4].iter().all(|k| sim.state().q.base[*k] == 0.0))).unwrap();
        let (p, s) = (p.metrics(), s.metrics());
        let energies = |m: &RunMetrics<3>| vec![("E_b(0)".to_string(), m.base_energy_at(0.0).unwrap()), ("E_b(40)".into(), m.base_energy_at(40.0).unwrap()), ("E_b(60)".into(), m.base_energy_at(60.0).unwrap()), ("integral".into(), m.base_energy_integral)];
        assert_same(&format!("{law} free vibration"), &energies(&p), &energies(&s), agreement(law));
    }
}

#[test]
fn spatial7_runs_every_law_and_coupled_beats_none_during_the_task_and_lqr_after_it() {
    let params = spatial7_run();
    let mut integral = std::collections::BTreeMap::new();
    let mut residual = std::collections::BTreeMap::new();
    for law in Law::ALL {
        let mut sim = scenario::tracking::<spatial::Model<3, 7>, _, _, _>(&params, law, scenario::sim_config(&params)).unwrap();
        let mut task_integral = 0.0;
        let mut last = (0.0, sim.plant().last_outputs().base_energy);
        sim.run_until(params.duration, |s| {
            let e = s.plant().last_outputs().base_energy;
            if s.time() <= params.trajectory.period + 1e-9 {
                task_integral += 0.5 * (s.time() - last.0) * (e + last.1);
            }
            last = (s.time(), e);
        })
        .unwrap();
        let m = sim.metrics();
        assert!(m.max_error < 2e-3, "{law}: max tracking error {} m", m.max_error);
        integral.insert(law.name(), task_integral);
        residual.insert(law.name(), m.base_energy_at(100.0).unwrap());

        let mut sim = scenario::free_vibration::<spatial::Model<3, 7>, _, _, _>(&params, law, scenario::sim_config(&params)).unwrap();
        sim.run_until(scenario::FREE_VIBRATION_DURATION, |_| {}).unwrap();
        let m = sim.metrics();
        assert!(m.base_energy_at(60.0).unwrap() < m.base_energy_at(0.0).unwrap(), "{law}: the free vibration gained energy");
    }
    assert!(integral["coupled"] < integral["none"], "COUPLED's base energy integral over the task {} J s is not below NONE's {}", integral["coupled"], integral["none"]);
    assert!(residual["coupled"] < residual["lqr"], "COUPLED's E_b(100 s) {:e} J is not below the LQR's {:e}", residual["coupled"], residual["lqr"]);
}

/// A 6-joint arm with general axes and turned joint frames (no axis along a frame axis).
fn general_arm() -> SpatialSystemParams {
    let text = r#"{
        "joints": [
            {"xyz": [0.9, 0.1, -0.05], "rpy": [0.2, -0.1, 0.3], "axis": [0.1, 0.3, 1.0], "body": null},
            {"xyz": [0.05, 0.0, 0.1], "rpy": [-0.4, 0.2, 0.1], "axis": [0.2, 1.0, -0.1], "body": {"mass": 40.0, "com": [0.8, 0.05, 0.0], "inertia": [1.0, 0.05, 0.0, 30.0, 0.1, 29.0]}},
            {"xyz": [1.7, 0.0, 0.05], "rpy": [0.1, 0.3, -0.2], "axis": [1.0, -0.2, 0.3], "body": {"mass": 30.0, "com": [0.6, 0.0, 0.02], "inertia": [0.8, 0.0, 0.02, 12.0, 0.0, 12.5]}},
            {"xyz": [0.9, 0.05, 0.0], "rpy": [0.0, -0.3, 0.4], "axis": [0.0, 1.0, 0.2], "body": {"mass": 20.0, "com": [0.5, 0.0, 0.0], "inertia": [0.4, 0.0, 0.0, 5.0, 0.0, 5.0]}},
            {"xyz": [0.8, 0.0, -0.05], "rpy": [0.3, 0.0, 0.1], "axis": [0.3, 0.1, 1.0], "body": {"mass": 10.0, "com": [0.3, 0.0, 0.0], "inertia": [0.2, 0.0, 0.0, 1.0, 0.0, 1.1]}},
            {"xyz": [0.4, 0.0, 0.0], "rpy": [-0.2, 0.1, 0.0], "axis": [1.0, 0.1, 0.1], "body": {"mass": 80.0, "com": [0.2, 0.0, 0.0], "inertia": [4.0, 0.0, 0.0, 6.0, 0.0, 6.0]}}
        ],
        "tip_offset": [0.5, 0.05, 0.0]
    }"#;
    SpatialSystemParams::from_json(text).unwrap()
}

/// Largest relative error of the output redefinition over random states: with `D_mc = 0`
/// the plant under the law's torque gives `qdd_m + Gamma qdd_b = ydd` and `J qdd + Jdot qd = xdd_r`.
fn redefinition_error<M: Multibody<6, NT, NM>, const NT: usize, const NM: usize>(model: &M, gains: &GainParams, pose: &SVector<f64, NM>, law: Law, seed: u64) -> (f64, usize) {
    let mut rng = Rng::new(seed);
    let (mut worst, mut checked) = (0.0_f64, 0);
    let config = ControllerConfig { relative_health_floor: 0.0, ..ControllerConfig::default() };
    for _ in 0..20 {
        let state = State {
            q: Coordinates { base: rng.vector::<6>(0.01), arm: pose + rng.vector::<NM>(0.2) },
            qd: Coordinates { base: rng.vector::<6>(0.02), arm: rng.vector::<NM>(0.2) },
        };
        let mut data = DataOf::<M, 6, NT, NM>::new();
        model.compute_all_terms(&mut data, &state);
        let reference = TaskPoint { position: data.tip + rng.vector::<NT>(0.01), velocity: rng.vector::<NT>(0.05), acceleration: rng.vector::<NT>(0.1) };
        let mut controller = Controller::new(model, law, gains, config).unwrap();
        let out = match controller.compute(model, &mut data, &state, &reference, 0.0) {
            Ok(out) => *out,
            Err(Error::KinematicSingularity { .. }) => continue,
            Err(e) => panic!("{law}: {e}"),
        };
        let mut plant = DataOf::<M, 6, NT, NM>::new();
        let qdd = forward_dynamics(model, &mut plant, &state, &out.tau, &SVector::zeros(), &M::Mount::default()).unwrap();
        let gamma = ArmPseudoInverse::new(&data.j_m, 0.0).unwrap().pinv * data.j_b;
        let redefined = qdd.arm + gamma * qdd.base;
        let xdd = data.j_b * qdd.base + data.j_m * qdd.arm + data.jdot_qd;
        let scale = |v: f64| 1.0 + v;
        worst = worst.max((redefined - out.ydd).norm() / scale(out.ydd.norm())).max((xdd - out.xdd_r).norm() / scale(out.xdd_r.norm()));
        checked += 1;
    }
    (worst, checked)
}

#[test]
fn the_output_redefinition_holds_for_spatial_arms() {
    let spatial7 = spatial::Model::<3, 7>::new(&spatial::spatial7()).unwrap();
    let undamped7 = GainParams { joint_damping: vec![0.0; 7], ..spatial7_run().gains };
    let general = spatial::Model::<3, 6>::new(&general_arm()).unwrap();
    let undamped6 = GainParams { joint_damping: vec![0.0; 6], ..undamped7.clone() };
    let pose6 = SVector::<f64, 6>::from([0.3, -0.4, 0.8, -0.6, 0.5, 0.3]);
    for (k, law) in Law::ALL.into_iter().enumerate() {
        let (err, n) = redefinition_error(&spatial7, &undamped7, &spatial::spatial7_initial_arm_angles(), law, 40 + k as u64);
        assert!(n >= 15 && err < 1e-10, "{law}, spatial7: relative error {err:e} over {n} states");
        let (err, n) = redefinition_error(&general, &undamped6, &pose6, law, 50 + k as u64);
        assert!(n >= 15 && err < 1e-10, "{law}, general 6-joint arm: relative error {err:e} over {n} states");
    }
    // The check sees a torque that does not redefine the output: D_mc's term alone breaks it.
    let (err, _) = redefinition_error(&spatial7, &spatial7_run().gains, &spatial::spatial7_initial_arm_angles(), Law::None, 40);
    assert!(err > 1e-6, "joint damping left no trace ({err:e}): the check is blind");
}

fn refusal(params: &RunParams<SpatialSystemParams>) -> Error {
    match scenario::tracking::<spatial::Model<3, 7>, _, _, _>(params, Law::Lqr, scenario::sim_config(params)) {
        Err(e) => e,
        Ok(_) => panic!("accepted"),
    }
}

fn assert_names(e: &Error, field: &str) {
    let text = e.to_string();
    assert!(text.contains(field), "the message does not name `{field}`: {text}");
    assert!(!text.contains('\n') && text.chars().count() < 200, "not one short line: {text}");
}

#[test]
fn bad_spatial_runs_are_refused_by_name_before_any_work() {
    let good = spatial7_run();
    // A zero or non-finite axis, an inertia that is not symmetric positive definite.
    let mut p = good.clone();
    p.system.joints[2].axis = [0.0; 3];
    assert_names(&refusal(&p), "joints[2].axis");
    p.system.joints[2].axis = [f64::NAN, 0.0, 1.0];
    assert_names(&refusal(&p), "joints[2].axis");
    let mut p = good.clone();
    p.system.joints[1].body.as_mut().unwrap().inertia = [1.0, 0.0, 0.0, 1.0, 0.0, -1.0];
    assert_names(&refusal(&p), "joints[1].body.inertia");
    let mut p = good.clone();
    p.system.joints[3].body.as_mut().unwrap().inertia = [1.0, 2.0, 0.0, 1.0, 0.0, 1.0];
    assert_names(&refusal(&p), "joints[3].body.inertia");
    // A chain shorter than the task.
    let mut p = good.clone();
    p.system.joints.truncate(2);
    let e = p.validate().unwrap_err();
    assert_names(&e, "joints");
    // A singular start posture (the arm stretched along x cannot move its tip along x).
    let mut p = good.clone();
    p.initial_arm_angles = vec![0.0; 7];
    assert_names(&refusal(&p), "initial_arm_angles");
    // A figure out of reach.
    let mut p = good.clone();
    p.trajectory.amplitude_y = 4.0;
    assert!(matches!(refusal(&p), Error::Unreachable { .. }));
    // The task's tilt on a 2-row task.
    let mut p = planar6_run();
    p.trajectory.tilt = 0.1;
    assert_names(&p.validate().unwrap_err(), "trajectory.tilt");
    // Wrong sizes of the base's vectors.
    let mut p = good.clone();
    p.initial_base_deflection = vec![0.0; 3];
    assert_names(&p.validate().unwrap_err(), "initial_base_deflection");
    let mut p = good;
    p.gains.energy_gain = vec![1.0; 3];
    assert_names(&p.validate().unwrap_err(), "energy_gain");
}

#[test]
fn a_spatial_parameter_file_takes_the_missing_fields_from_its_scenario() {
    let partial = r#"{"model": "spatial", "duration": 5.0, "gains": {"kp": 150.0}}"#;
    let p = RunParams::<SpatialSystemParams>::from_json_over(partial, &spatial7_run()).unwrap();
    assert_eq!((p.duration, p.gains.kp), (5.0, 150.0));
    assert_eq!(p.system, spatial::spatial7());
    assert_eq!(p.gains.joint_damping, spatial7_run().gains.joint_damping);
    let p = RunParams::<SpatialSystemParams>::from_json_over(partial, &planar6_run()).unwrap();
    assert_eq!(p.system, spatial::planar6());
    // A planar file is not a spatial one.
    let e = RunParams::<SpatialSystemParams>::from_json_over(r#"{"model": "planar"}"#, &spatial7_run()).unwrap_err();
    assert_names(&e, "model");
    // The defaults read back to themselves.
    let text = spatial7_run().to_json();
    assert_eq!(RunParams::<SpatialSystemParams>::from_json_over(&text, &planar6_run()).unwrap(), spatial7_run());
    let _ = DMatrix::<f64>::zeros(1, 1);
    let _ = DVector::<f64>::zeros(1);
}

/// A saved spatial run continues bit for bit in a fresh simulation: the LQR's 12-state
/// regulator (spatial7), its split pair (planar6) and COUPLED's memory round-trip through
/// the plain-number state.
#[test]
fn a_saved_spatial_run_continues_bit_for_bit() {
    macro_rules! round_trip {
        ($model:ty, $nm:literal, $params:expr, $law:expr) => {{
            let (params, law) = ($params, $law);
            let build = || scenario::tracking::<$model, _, _, _>(&params, law, scenario::sim_config(&params)).unwrap();
            let mut original = build();
            original.run_until(2.0, |_| {}).unwrap();
            let mut saved = Vec::new();
            original.export_plain(&mut saved);
            let mut restored = build();
            restored.import_plain(&mut fbrms::state_io::PlainSource::new(&saved)).unwrap();
            original.run_until(3.0, |_| {}).unwrap();
            restored.run_until(3.0, |_| {}).unwrap();
            let bits = |s: &State<6, $nm>| s.q.base.iter().chain(s.q.arm.iter()).chain(s.qd.base.iter()).chain(s.qd.arm.iter()).map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(original.state()), bits(restored.state()), "{law}: the restored run left the original");
            assert_eq!(format!("{:?}", original.metrics()), format!("{:?}", restored.metrics()), "{law}");
        }};
    }
    round_trip!(spatial::Model<3, 7>, 7, spatial7_run(), Law::Lqr);
    round_trip!(spatial::Model<3, 7>, 7, spatial7_run(), Law::Coupled);
    round_trip!(spatial::Model<2, 3>, 3, planar6_run(), Law::Lqr);
}
