//! The plant conserves energy when nothing acts on it, with RK4's fourth-order drift, and
//! the simulation's RK4 is the textbook one with the torque held over the step.

mod common;

use common::rk4_step;
use fbrms::multibody::planar::{Mount, compute_all_terms, total_energy, Coordinates, Data, Model, State};
use fbrms::multibody::planar;
use fbrms::sim::scenario;
use fbrms::{Law, RunParams, SystemParams};
use nalgebra::{SVector, Vector3};

/// Largest `|E(t) - E(0)| / E(0)` over `duration` of the free plant (tau = 0, D_b = 0).
fn max_energy_drift<const NM: usize>(model: &Model<NM>, start: State<NM>, dt: f64, duration: f64) -> f64 {
    let mut data = Data::new();
    let energy = |data: &mut Data<NM>, s: &State<NM>| {
        compute_all_terms(model, data, s);
        total_energy(model, data, s, &Mount::FIXED)
    };
    let e0 = energy(&mut data, &start);
    let steps = (duration / dt).round() as usize;
    let mut s = start;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        s = rk4_step(model, &mut data, &s, &SVector::zeros(), &Vector3::zeros(), dt);
        worst = worst.max((energy(&mut data, &s) - e0).abs() / e0);
    }
    worst
}

fn deflected_moving_start() -> State<3> {
    State {
        q: Coordinates { base: Vector3::new(0.010, 0.010, 0.001), arm: scenario::initial_arm_angles() },
        qd: Coordinates { base: Vector3::new(0.02, -0.01, 0.003), arm: SVector::from([0.25, -0.4, 0.6]) },
    }
}

#[test]
fn free_plant_conserves_energy_with_fourth_order_drift() {
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    assert!(model.damping.iter().all(|d| *d == 0.0), "the scenario's base has no damping");
    let start = deflected_moving_start();
    let coarse = max_energy_drift(&model, start, 1e-3, 20.0);
    let fine = max_energy_drift(&model, start, 5e-4, 20.0);
    println!("energy drift over 20 s: dt 1 ms {coarse:.3e}, dt 0.5 ms {fine:.3e}, ratio {:.1}", coarse / fine);
    assert!(coarse < 1e-9, "relative energy drift {coarse:e} at dt = 1 ms");
    assert!(coarse / fine >= 16.0, "halving dt shrank the drift only {:.2}-fold", coarse / fine);
}

#[test]
fn free_plant_conserves_energy_for_other_arm_sizes() {
    fn check<const NM: usize>(seed: u64) {
        let model = Model::<NM>::new(&common::made_up_params(NM)).unwrap();
        let mut rng = common::Rng::new(seed);
        let mut start = common::random_state::<NM>(&mut rng);
        // The made-up arms are light and short: slower motion keeps RK4 at 1 ms well resolved.
        start.qd.arm *= 0.1;
        start.qd.base *= 0.1;
        let drift = max_energy_drift(&model, start, 1e-3, 5.0);
        assert!(drift < 1e-9, "{NM} links: relative energy drift {drift:e}");
    }
    check::<2>(5);
    check::<4>(6);
}

/// `Simulation::step` against the textbook RK4 over `forward_dynamics` with the torque the
/// simulation reports holding, for every law and with an external base force.
#[test]
fn simulation_step_is_rk4_with_the_held_torque() {
    let params = RunParams::default();
    for law in Law::ALL {
        let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)).unwrap();
        let model = sim.model().clone();
        let mut data = Data::new();
        for k in 0..300 {
            if k == 150 {
                sim.set_base_force(Vector3::new(40.0, -25.0, 15.0)).unwrap();
                sim.refresh().unwrap();
            }
            let snap = sim.snapshot();
            let (s0, tau, f, t0) = (*snap.state, snap.control.tau, *snap.base_force, snap.time);
            let expected = rk4_step(&model, &mut data, &s0, &tau, &f, params.dt);
            sim.step().unwrap();
            let got = sim.state();
            assert!((sim.time() - (t0 + params.dt)).abs() < 1e-12);
            for (a, b) in [(got.q.base, expected.q.base), (got.qd.base, expected.qd.base)] {
                assert!((a - b).norm() <= 1e-13 + 1e-11 * b.norm(), "{law} step {k}: base {a:?} vs {b:?}");
            }
            for (a, b) in [(got.q.arm, expected.q.arm), (got.qd.arm, expected.qd.arm)] {
                assert!((a - b).norm() <= 1e-13 + 1e-11 * b.norm(), "{law} step {k}: arm {a:?} vs {b:?}");
            }
        }
        // The held torque really is the controller's output at the step's start state.
        let snap = sim.snapshot();
        // COUPLED's output depends on its history (start posture, basis, held gain): a copy of
        // the running controller, evaluated again at the same time, must give the same torque.
        let mut controller = if law == Law::Coupled { sim.controller().clone() } else { fbrms::Controller::new(&model, law, &params.gains, sim.config().controller).unwrap() };
        let mut data = Data::new();
        let out = controller.compute(&model, &mut data, snap.state, snap.reference, snap.time).unwrap();
        // A fresh LQR solves its Riccati equation cold, the running one keeps P within 1e-6.
        let tol = if law == Law::Lqr { 1e-5 } else { 1e-10 };
        assert!((out.tau - snap.control.tau).norm() <= tol * out.tau.norm(), "{law}: held torque is not the control at the state");
    }
}
