//! Stepping and sampling: times on the `start + k dt` grid, `run_until` landing exactly on
//! its end, other step sizes converging, `advance_to` taking any step, and the energy
//! checkpoints of the metrics.

use fbrms::sim::trajectory::HoldPoint;
use fbrms::sim::scenario;
use fbrms::{GainParams, Law, PlanarSimulation, SimConfig, Simulation, SystemParams};
use fbrms::multibody::planar::State;
use nalgebra::Vector3;

fn free_vibration_sim(law: Law, dt: f64, checkpoints: &[f64]) -> PlanarSimulation<3, HoldPoint> {
    let model = fbrms::multibody::planar::Model::<3>::new(&SystemParams::default()).unwrap();
    let initial = State::at_rest(Vector3::from(scenario::FREE_VIBRATION_DEFLECTION), scenario::initial_arm_angles());
    let hold = HoldPoint(scenario::tip_position(&model, &initial));
    Simulation::new(model, law, &GainParams::default(), hold, initial, 2.0, SimConfig { dt, ..SimConfig::default() }, checkpoints).unwrap()
}

#[test]
fn run_until_lands_on_its_end_and_samples_every_state() {
    let mut sim = free_vibration_sim(Law::Bedp, 1e-3, &[2.5, 3.0005, 7.0]);
    let mut observed = 0;
    sim.run_until(3.0005, |_| observed += 1).unwrap();
    assert_eq!(sim.time(), 3.0005);
    assert_eq!(observed, 1001, "1000 full steps and one half step");
    let m = sim.metrics();
    assert_eq!(m.samples, 1002, "the start state is sampled too");
    assert_eq!((m.start_time, m.end_time), (2.0, 3.0005));
    assert!(m.base_energy_at(2.5).is_some() && m.base_energy_at(3.0005).is_some());
    assert_eq!(m.base_energy_at(7.0), None, "a checkpoint not reached yet has no value");
    assert_eq!(m.base_energy_at(2.7), None, "only requested times are recorded");
    // Times stay on the grid: after many steps no drift accumulates.
    let mut sim = free_vibration_sim(Law::Mbdf, 1e-3, &[]);
    for _ in 0..5000 {
        sim.step().unwrap();
    }
    assert!((sim.time() - 7.0).abs() < 1e-12, "time {}", sim.time());
}

#[test]
fn the_sampled_loop_converges_as_dt_shrinks_and_advance_to_takes_any_step() {
    // The same 0.4 s of closed loop at several steps, against a run at a much finer one.
    let end = 2.4;
    let run = |h: f64| {
        let mut sim = free_vibration_sim(Law::Lqr, h, &[]);
        sim.run_until(end, |_| {}).unwrap();
        *sim.state()
    };
    let reference = run(1.25e-4);
    let err = |s: State<3>| (s.q.base - reference.q.base).norm() + (s.q.arm - reference.q.arm).norm();
    let (e1, e2) = (err(run(2e-3)), err(run(1e-3)));
    println!("held-torque loop: error at dt 2 ms {e1:.3e}, 1 ms {e2:.3e}, ratio {:.1}", e1 / e2);
    // The torque is a zero-order hold, so the closed loop as a whole is first order in dt.
    assert!(e1 / e2 > 1.7, "error fell only {:.2}-fold per halving", e1 / e2);

    // advance_to with uneven steps reaches the same time exactly.
    let mut sim = free_vibration_sim(Law::None, 1e-3, &[]);
    for t in [2.0003, 2.0011, 2.0020, 2.0031] {
        sim.advance_to(t).unwrap();
        assert_eq!(sim.time(), t);
    }
    assert_eq!(sim.steps(), 4);
}

#[test]
fn run_until_refuses_a_run_past_the_step_limit_before_starting_it() {
    let mut sim = free_vibration_sim(Law::Lqr, 1e-3, &[]);
    let before = *sim.state();
    match sim.run_until(1e308, |_| {}) {
        Err(fbrms::Error::LimitExceeded { .. }) => {}
        other => panic!("a run of 1e308 s must be refused up front, got {other:?}"),
    }
    assert_eq!(sim.time(), 2.0, "nothing was stepped");
    assert_eq!(*sim.state(), before);
    // An ordinary run on the same simulation still goes.
    sim.run_until(2.01, |_| {}).unwrap();
}
