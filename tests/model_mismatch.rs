//! The controller's own model (`RunParams::controller_system`): the same model given
//! explicitly takes the controller's own-workspace path and must reproduce the shared-
//! workspace run bit for bit; a wrong model changes the torque; sizes are checked.

use fbrms::sim::scenario;
use fbrms::multibody::planar;
use fbrms::{Error, Law, RunParams};

fn state_bits(sim: &fbrms::PlanarSimulation<3, fbrms::sim::trajectory::FigureEight>) -> Vec<u64> {
    let s = sim.state();
    s.q.base.iter().chain(s.q.arm.iter()).chain(s.qd.base.iter()).chain(s.qd.arm.iter()).map(|v| v.to_bits()).collect()
}

#[test]
fn the_plants_model_given_to_the_controller_reproduces_the_shared_run_bitwise() {
    for law in Law::ALL {
        let shared = RunParams { duration: 3.0, ..RunParams::default() };
        let own = RunParams { controller_system: Some(shared.system.clone()), ..shared.clone() };
        let mut a = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&shared, law, scenario::sim_config(&shared)).unwrap();
        let mut b = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&own, law, scenario::sim_config(&own)).unwrap();
        a.run_until(3.0, |_| {}).unwrap();
        b.run_until(3.0, |_| {}).unwrap();
        assert_eq!(state_bits(&a), state_bits(&b), "{law}: the controller's own workspace must compute what the plant's did");
        // Debug text: the unused checkpoint slots hold NaN, which `==` would call different.
        assert_eq!(format!("{:?}", a.metrics()), format!("{:?}", b.metrics()), "{law}");
    }
}

#[test]
fn a_wrong_model_changes_the_torque_and_the_plant_stays_the_truth() {
    let truth = RunParams { duration: 1.0, initial_base_deflection: vec![0.01, 0.0, 0.001], ..RunParams::default() };
    let mut believed = truth.system.clone();
    believed.base_stiffness[0] *= 1.2;
    let wrong = RunParams { controller_system: Some(believed), ..truth.clone() };
    let exact = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&truth, Law::None, scenario::sim_config(&truth)).unwrap();
    let off = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&wrong, Law::None, scenario::sim_config(&wrong)).unwrap();
    // The output-redefinition torque feeds the believed spring load forward.
    let d_tau = (exact.snapshot().control.tau - off.snapshot().control.tau).norm();
    // 20 % of k_x times 10 mm is 3.5 N of believed spring load; through the arm, 0.38 N m.
    assert!(d_tau > 0.1, "a 20 % stiffer belief must change the torque at a deflected start, changed by {d_tau} N m");
    // The metrics use the plant's true base energy; the controller's own estimate differs.
    assert_eq!(exact.snapshot().base_energy, off.snapshot().base_energy);
    assert!(off.snapshot().control.base_energy > off.snapshot().base_energy);
    assert_eq!(off.model().stiffness.x, 1748.0);
    assert_eq!(off.controller_model().stiffness.x, 1748.0 * 1.2);
}

#[test]
fn the_controllers_model_is_checked_like_the_plants() {
    let mut params = RunParams::default();
    let mut believed = params.system.clone();
    believed.links.pop();
    params.controller_system = Some(believed.clone());
    match params.validate() {
        Err(Error::WrongSize { name, expected: 3, got: 2 }) => assert_eq!(name, "controller_system.links"),
        other => panic!("a 2-link controller model for a 3-link plant must be refused, got {other:?}"),
    }
    believed.links.push(fbrms::BodyParams { mass: -1.0, ..params.system.links[2] });
    params.controller_system = Some(believed);
    let e = params.validate().unwrap_err();
    assert!(e.to_string().contains("controller_system.links[2].mass"), "{e}");
    // And it round-trips through a parameter file.
    let text = RunParams { controller_system: Some(RunParams::default().system), ..RunParams::default() }.to_json();
    assert!(RunParams::from_json(&text).unwrap().controller_system.is_some());
    assert!(!RunParams::default().to_json().contains("controller_system"), "absent by default, so old files and defaults stay as they were");
}
