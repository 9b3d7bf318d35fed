//! Every kind of invalid parameter is refused with the documented `Error` variant naming
//! the culprit, and JSON round-trips.

use fbrms::multibody::planar::Model;
use fbrms::{Controller, ControllerConfig, Error, GainParams, Law, RunParams, SystemParams};

fn invalid_name(r: fbrms::Result<()>) -> String {
    match r {
        Err(Error::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

fn non_finite_name(r: fbrms::Result<()>) -> String {
    match r {
        Err(Error::NonFinite { name }) => name,
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

fn system(edit: impl FnOnce(&mut SystemParams)) -> SystemParams {
    let mut p = SystemParams::default();
    edit(&mut p);
    p
}

#[test]
fn defaults_are_valid() {
    SystemParams::default().validate().unwrap();
    GainParams::default().validate(3, 3).unwrap();
    RunParams::default().validate().unwrap();
    Model::<3>::new(&SystemParams::default()).unwrap();
}

#[test]
fn non_positive_or_non_finite_body_numbers_are_refused() {
    for bad in [0.0, -1.0] {
        assert_eq!(invalid_name(system(|p| p.base.mass = bad).validate()), "base.mass");
        assert_eq!(invalid_name(system(|p| p.links[1].inertia = bad).validate()), "links[1].inertia");
        assert_eq!(invalid_name(system(|p| p.links[2].length = bad).validate()), "links[2].length");
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(non_finite_name(system(|p| p.base.mass = bad).validate()), "base.mass");
        assert_eq!(non_finite_name(system(|p| p.links[0].com = bad).validate()), "links[0].com");
        assert_eq!(non_finite_name(system(|p| p.base.inertia = bad).validate()), "base.inertia");
    }
    // Model::new validates too: the same error reaches users who skip validate().
    assert!(matches!(Model::<3>::new(&system(|p| p.links[0].mass = -3.0)), Err(Error::InvalidParameter { .. })));
}

#[test]
fn centre_of_mass_outside_its_link_is_refused() {
    assert_eq!(invalid_name(system(|p| p.links[2].com = p.links[2].length + 1e-6).validate()), "links[2].com");
    assert_eq!(invalid_name(system(|p| p.base.com = -0.01).validate()), "base.com");
    // The ends of the body are allowed.
    system(|p| p.links[1].com = p.links[1].length).validate().unwrap();
    system(|p| p.links[1].com = 0.0).validate().unwrap();
}

#[test]
fn negative_or_non_finite_springs_and_dampers_are_refused() {
    assert_eq!(invalid_name(system(|p| p.base_stiffness[1] = -1.0).validate()), "base_stiffness");
    assert_eq!(invalid_name(system(|p| p.base_damping[2] = -0.5).validate()), "base_damping");
    assert_eq!(non_finite_name(system(|p| p.base_stiffness[0] = f64::NAN).validate()), "base_stiffness");
    assert_eq!(non_finite_name(system(|p| p.base_damping[0] = f64::INFINITY).validate()), "base_damping");
    // Zero is physical (no spring); the LQR law alone needs every stiffness positive.
    let soft = system(|p| p.base_stiffness[2] = 0.0);
    let model = Model::<3>::new(&soft).unwrap();
    Controller::new(&model, Law::Bedp, &GainParams::default(), ControllerConfig::default()).unwrap();
    let err = Controller::new(&model, Law::Lqr, &GainParams::default(), ControllerConfig::default()).unwrap_err();
    assert!(matches!(err, Error::InvalidParameter { ref name, .. } if name == "base_stiffness"), "{err:?}");
}

#[test]
fn wrong_sizes_are_refused() {
    assert_eq!(invalid_name(system(|p| p.links.truncate(1)).validate()), "links");
    let four = system(|p| p.links.push(p.links[0]));
    four.validate().unwrap();
    assert_eq!(Model::<3>::new(&four).unwrap_err(), Error::WrongSize { name: "links".into(), expected: 3, got: 4 });
    Model::<4>::new(&four).unwrap();

    let gains = GainParams { joint_damping: vec![1.0, 2.0], ..GainParams::default() };
    assert_eq!(gains.validate(3, 3).unwrap_err(), Error::WrongSize { name: "joint_damping".into(), expected: 3, got: 2 });
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    assert!(matches!(Controller::new(&model, Law::Mbdf, &gains, ControllerConfig::default()), Err(Error::WrongSize { .. })));

    let run = RunParams { initial_arm_angles: vec![0.1, 0.2], ..RunParams::default() };
    assert_eq!(run.validate().unwrap_err(), Error::WrongSize { name: "initial_arm_angles".into(), expected: 3, got: 2 });
    let run = RunParams { initial_arm_angles: vec![0.1, 0.2, 0.3, 0.4], ..RunParams::default() };
    assert!(matches!(run.validate(), Err(Error::WrongSize { got: 4, .. })));
}

#[test]
fn bad_gains_and_run_settings_are_refused() {
    let g = |edit: fn(&mut GainParams)| {
        let mut p = GainParams::default();
        edit(&mut p);
        p.validate(3, 3)
    };
    assert_eq!(invalid_name(g(|p| p.kp = 0.0)), "kp");
    assert_eq!(invalid_name(g(|p| p.kd = -1.0)), "kd");
    assert_eq!(invalid_name(g(|p| p.joint_damping[1] = -1.0)), "joint_damping");
    assert_eq!(invalid_name(g(|p| p.energy_gain[0] = -1.0)), "energy_gain");
    assert_eq!(invalid_name(g(|p| p.lqr_weight = 0.0)), "lqr_weight");
    assert_eq!(invalid_name(g(|p| p.coupled_posture_weight = 0.0)), "coupled_posture_weight");
    assert_eq!(invalid_name(g(|p| p.coupled_posture_rate_weight = -1.0)), "coupled_posture_rate_weight");
    assert_eq!(invalid_name(g(|p| p.coupled_input_weight = 0.0)), "coupled_input_weight");
    assert_eq!(invalid_name(g(|p| p.coupled_refresh_period = -0.01)), "coupled_refresh_period");
    assert_eq!(invalid_name(g(|p| p.coupled_feedforward = 1.5)), "coupled_feedforward");
    assert_eq!(non_finite_name(g(|p| p.coupled_input_weight = f64::NAN)), "coupled_input_weight");
    assert_eq!(non_finite_name(g(|p| p.coupled_refresh_period = f64::INFINITY)), "coupled_refresh_period");
    assert_eq!(non_finite_name(g(|p| p.kp = f64::NAN)), "kp");
    assert_eq!(non_finite_name(g(|p| p.joint_damping[2] = f64::NAN)), "joint_damping");

    let r = |edit: fn(&mut RunParams)| {
        let mut p = RunParams::default();
        edit(&mut p);
        p.validate()
    };
    assert_eq!(invalid_name(r(|p| p.dt = 0.0)), "dt");
    assert_eq!(invalid_name(r(|p| p.dt = 200.0)), "dt");
    assert_eq!(invalid_name(r(|p| p.duration = -1.0)), "duration");
    assert_eq!(invalid_name(r(|p| p.trajectory.period = 0.0)), "period");
    assert_eq!(non_finite_name(r(|p| p.initial_arm_angles[0] = f64::NAN)), "initial_arm_angles");
    assert_eq!(non_finite_name(r(|p| p.initial_base_deflection[2] = f64::INFINITY)), "initial_base_deflection");
    assert_eq!(non_finite_name(r(|p| p.trajectory.amplitude_x = f64::NAN)), "amplitude_x");
    // The system part is checked from RunParams as well.
    assert_eq!(invalid_name(r(|p| p.system.links[0].mass = 0.0)), "links[0].mass");
}

#[test]
fn json_round_trips_and_bad_json_is_refused() {
    let mut p = RunParams::default();
    p.system.links[1].mass = 77.25;
    p.gains.energy_gain = vec![1.0, 2.0, 3.0];
    p.duration = 12.5;
    let text = p.to_json();
    assert_eq!(RunParams::from_json(&text).unwrap(), p);

    // Missing fields take the scenario's values.
    let partial = RunParams::from_json(r#"{"duration": 10.0, "gains": {"kp": 150.0}}"#).unwrap();
    assert_eq!(partial.duration, 10.0);
    assert_eq!(partial.gains.kp, 150.0);
    assert_eq!(partial.gains.kd, GainParams::default().kd);
    assert_eq!(partial.system, SystemParams::default());
    // A file written before COUPLED's gains existed still loads, with their defaults.
    let old = RunParams::from_json(r#"{"gains": {"kp": 200.0, "kd": 14.14, "joint_damping": [195.0, 130.0, 104.0], "energy_gain": [1500.0, 1000.0, 500.0], "lqr_weight": 0.001}}"#).unwrap();
    assert_eq!(old.gains, GainParams::default());

    for bad in ["{", "", "[1, 2]", r#"{"duration": "long"}"#, r#"{"durration": 10.0}"#, r#"{"system": {"base": {"mass": 1.0}}}"#] {
        assert!(matches!(RunParams::from_json(bad), Err(Error::Json(_))), "accepted {bad:?}");
    }
    // Well-formed JSON with a bad number is a parameter error, not a parse error.
    let negative = text.replacen("77.25", "-77.25", 1);
    assert_eq!(invalid_name(RunParams::from_json(&negative).map(|_| ())), "links[1].mass");
    let short = r#"{"initial_arm_angles": [0.1, 0.2]}"#;
    assert!(matches!(RunParams::from_json(short), Err(Error::WrongSize { .. })));
}
