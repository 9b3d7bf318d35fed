//! Non-finite inputs give errors, not panics or NaN numbers; a failed step leaves the
//! simulation exactly where it was; divergence is detected and named.

use fbrms::multibody::planar::{Mount, forward_dynamics, Coordinates, Data, Model, State};
use fbrms::sim::trajectory::{FigureEight, HoldPoint};
use fbrms::sim::scenario;
use fbrms::{Controller, ControllerConfig, Error, GainParams, Law, RunParams, SimConfig, PlanarSimulation, Simulation, SystemParams, TaskPoint, Trajectory};
use nalgebra::{SVector, Vector3};

fn model() -> Model<3> {
    Model::new(&SystemParams::default()).unwrap()
}

fn start() -> State<3> {
    State::at_rest(Vector3::zeros(), scenario::initial_arm_angles())
}

/// Every coordinate of a good state replaced in turn by NaN or infinity.
fn poisoned_states() -> Vec<State<3>> {
    let mut out = Vec::new();
    for bad in [f64::NAN, f64::INFINITY] {
        for i in 0..12 {
            let mut values = [0.0; 12];
            start().q.write_to(&mut values[..6]);
            start().qd.write_to(&mut values[6..]);
            values[i] = bad;
            out.push(State { q: Coordinates::from_slice(&values[..6]), qd: Coordinates::from_slice(&values[6..]) });
        }
    }
    out
}

#[test]
fn controller_refuses_non_finite_states_and_references() {
    let model = model();
    for law in Law::ALL {
        let mut ctl = Controller::new(&model, law, &GainParams::default(), ControllerConfig::default()).unwrap();
        let mut data = Data::new();
        let tip = scenario::tip_position(&model, &start());
        for s in poisoned_states() {
            let r = ctl.compute(&model, &mut data, &s, &TaskPoint::at_rest(tip), 0.0).copied();
            assert!(matches!(r, Err(Error::NonFinite { .. })), "{law}: state {s:?} gave {r:?}");
        }
        let mut bad_ref = TaskPoint::at_rest(tip);
        bad_ref.velocity.y = f64::NAN;
        let r = ctl.compute(&model, &mut data, &start(), &bad_ref, 0.0).copied();
        assert!(matches!(r, Err(Error::NonFinite { .. })), "{law}: NaN reference gave {r:?}");
        // And the controller still works after refusing.
        ctl.compute(&model, &mut data, &start(), &TaskPoint::at_rest(tip), 0.0).unwrap();
    }
}

#[test]
fn plant_refuses_non_finite_states_and_inputs() {
    let model = model();
    let mut data = Data::new();
    for s in poisoned_states() {
        let r = forward_dynamics(&model, &mut data, &s, &SVector::zeros(), &Vector3::zeros(), &Mount::FIXED);
        assert!(matches!(r, Err(Error::NonFinite { .. })), "state {s:?} gave {r:?}");
    }
    let r = forward_dynamics(&model, &mut data, &start(), &SVector::from([0.0, f64::NAN, 0.0]), &Vector3::zeros(), &Mount::FIXED);
    assert!(matches!(r, Err(Error::NonFinite { .. })), "NaN torque gave {r:?}");
    let r = forward_dynamics(&model, &mut data, &start(), &SVector::zeros(), &Vector3::new(f64::INFINITY, 0.0, 0.0), &Mount::FIXED);
    assert!(matches!(r, Err(Error::NonFinite { .. })), "infinite base force gave {r:?}");
}

#[test]
fn simulation_refuses_a_non_finite_initial_state_and_bad_settings() {
    let model = model();
    let hold = HoldPoint(scenario::tip_position(&model, &start()));
    for s in poisoned_states() {
        let r = Simulation::new(model.clone(), Law::Lqr, &GainParams::default(), hold, s, 0.0, SimConfig::default(), &[]);
        assert!(matches!(r, Err(Error::NonFinite { .. })), "initial {s:?} accepted");
    }
    for dt in [0.0, -1e-3, f64::NAN] {
        let config = SimConfig { dt, ..SimConfig::default() };
        let r = Simulation::new(model.clone(), Law::None, &GainParams::default(), hold, start(), 0.0, config, &[]);
        assert!(matches!(r, Err(Error::InvalidParameter { .. })), "dt {dt} accepted");
    }
    let mut sim = Simulation::new(model, Law::Mbdf, &GainParams::default(), hold, start(), 0.0, SimConfig::default(), &[]).unwrap();
    let before = *sim.state();
    assert!(matches!(sim.set_base_force(Vector3::new(0.0, f64::NAN, 0.0)), Err(Error::NonFinite { .. })));
    assert_eq!(*sim.base_force(), Vector3::zeros());
    sim.set_base_force(Vector3::new(10.0, 0.0, 0.0)).unwrap();
    sim.step().unwrap();
    assert_ne!(*sim.state(), before);
}

/// The figure-eight until `bad_from`, NaN after: the step that reaches it must fail.
#[derive(Clone, Copy)]
struct PoisonedAfter {
    path: FigureEight,
    bad_from: f64,
}

impl Trajectory for PoisonedAfter {
    fn sample(&self, t: f64) -> TaskPoint {
        let mut p = self.path.sample(t);
        if t >= self.bad_from {
            p.position.x = f64::NAN;
        }
        p
    }
}

/// The observable state of a simulation, to compare before and after a failed step.
fn fingerprint<T: Trajectory>(sim: &PlanarSimulation<3, T>) -> String {
    let snap = sim.snapshot();
    format!("{:?} {:?} {:?} {:?} {:?} {} {:?} {:?}", snap.time, snap.state, snap.control, snap.qdd, snap.reaction, sim.steps(), sim.metrics(), sim.controller().riccati_regulator().map(|r| *r.solution()))
}

#[test]
fn a_failed_step_leaves_the_simulation_unchanged() {
    let params = RunParams::default();
    let model = model();
    for law in Law::ALL {
        let path = FigureEight::new(scenario::tip_position(&model, &start()), params.trajectory).unwrap();
        let poisoned = PoisonedAfter { path, bad_from: 0.0505 };
        let mut sim = Simulation::new(model.clone(), law, &params.gains, poisoned, start(), 0.0, SimConfig::default(), &[0.05]).unwrap();
        for _ in 0..50 {
            sim.step().unwrap();
        }
        let before = fingerprint(&sim);
        let err = sim.step().unwrap_err();
        assert!(matches!(err, Error::NonFinite { .. }), "{law}: {err:?}");
        assert_eq!(fingerprint(&sim), before, "{law}: the failed step changed the simulation");
        // Failing again is the same failure from the same place.
        assert_eq!(sim.step().unwrap_err(), err);
        assert_eq!(fingerprint(&sim), before);
        // Going backwards is refused without a change.
        assert!(matches!(sim.advance_to(sim.time() - 1e-3), Err(Error::InvalidParameter { .. })));
        assert_eq!(fingerprint(&sim), before);
        // Fixing the input lets the run go on from the same state.
        sim.trajectory_mut().bad_from = f64::INFINITY;
        sim.step().unwrap();
        assert_eq!(sim.steps(), 51);
    }
}

#[test]
fn divergence_is_detected_and_leaves_the_last_good_state() {
    let model = model();
    let hold = HoldPoint(scenario::tip_position(&model, &start()));
    let mut sim = Simulation::new(model, Law::Bedp, &GainParams::default(), hold, start(), 0.0, SimConfig::default(), &[]).unwrap();
    // A 1 MN shove on the base: it passes the 1 m bound within a few steps.
    sim.set_base_force(Vector3::new(1e6, 0.0, 0.0)).unwrap();
    let mut failure = None;
    for _ in 0..1000 {
        let before = fingerprint(&sim);
        match sim.step() {
            Ok(()) => {}
            Err(e) => {
                assert_eq!(fingerprint(&sim), before);
                failure = Some((e, sim.time()));
                break;
            }
        }
    }
    let (err, t) = failure.expect("a 1 MN force did not make the run diverge");
    match &err {
        Error::Diverged { time, cause } => {
            assert!(cause.contains("exceeds the bound"), "cause {cause}");
            assert!((time - (t + 1e-3)).abs() < 1e-9, "error names t = {time}, last good state at {t}");
        }
        other => panic!("expected Diverged, got {other:?}"),
    }
    assert!(sim.state().q.base.xy().norm() <= 1.0);
}
