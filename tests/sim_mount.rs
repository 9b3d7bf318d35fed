//! The plant apart from the closed loop, and the mount port: the fixed mount reproduces the
//! ground-anchored runs bit for bit, a constant mount pose with everything expressed relative
//! to it changes nothing, the mount force is the spring energy's gradient, and a plant on a
//! moving station exchanges energy with it without loss (to the co-simulation's order).

use fbrms::multibody::planar::{compute_kinematics, compute_mass_matrix, kinetic_energy, Data, Model, Mount, State};
use fbrms::multibody::planar;
use fbrms::sim::scenario::{self, LoopStart};
use fbrms::sim::trajectory::FigureEight;
use fbrms::sim::station::{Station, StationParams};
use fbrms::{Law, PlanarPlant, PlantInputs, RunParams, SimConfig};
use nalgebra::{SVector, Vector3};

/// `q`, `qd` and `tau[2]` at t = 2 s of the tracking case as the ground-anchored plant (before
/// the mount existed) wrote them in its 10 ms CSV series (shortest round-trip decimals). The
/// LQR row pins the Riccati regulator's decisions as well: it was recorded anew on the fixed
/// mount when the regulator's proof changed (the residual-reference bound of issue 10, whose
/// P differs from the earlier regulator's within the 1e-6 both prove, moving the state at
/// 2 s by 4e-10 relative); the other laws' rows still compare with the ground-anchored plant.
const GROUND_ANCHORED_AT_2S: [(Law, [f64; 12], f64); 4] = [
    (
        Law::None,
        [
            -0.001468168171408087, -0.0028427960330550794, -0.00039607607792359074, -0.3405813505789076, 0.7816661350663408, -1.0416187472154688, -0.00132104008288494,
            -0.0036910530586613693, -0.00019585685392514363, 0.0042121202282416744, -0.004840528420512967, 0.00935175287611905,
        ],
        5.451363113216673,
    ),
    (
        Law::Mbdf,
        [
            -0.00040852937480592206, -0.00012093459457847186, -0.00013177019942087418, -0.34622207431622687, 0.7881566766491898, -1.035122761992481, -0.0006022476151340393,
            -0.0005787708656816368, -9.619092402644307e-5, -0.0027732852718914975, 0.0033247824577362453, 0.019008981057097765,
        ],
        3.0551919709278827,
    ),
    (
        Law::Bedp,
        [
            -0.00040160268130089567, -0.00010721476251423277, -0.0001284975343317285, -0.34625281138058567, 0.78818981758905, -1.035092204727604, -0.0005891480074981223,
            -0.0005471293128831203, -9.373620573492798e-5, -0.00283423928028164, 0.003394856335951199, 0.01907844331858506,
        ],
        3.023325484282056,
    ),
    (
        Law::Lqr,
        [
            -0.0003945419451754489, -8.999958118488802e-5, -0.000124970605456024, -0.3462933437509922, 0.7882341021513719, -1.0350466182035736, -0.0005799030547875609,
            -0.0005197684897380126, -9.06438004860675e-5, -0.0028963734119225397, 0.0034647826939005395, 0.019156724011443093,
        ],
        2.9893058388957874,
    ),
];

fn short_run(duration: f64) -> RunParams {
    RunParams { duration, ..RunParams::default() }
}

#[test]
fn the_fixed_mount_reproduces_the_ground_anchored_runs_bitwise() {
    for (law, expected, tau2) in GROUND_ANCHORED_AT_2S {
        let params = short_run(2.0);
        let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)).unwrap();
        sim.run_until(2.0, |_| {}).unwrap();
        let s = sim.state();
        let got: Vec<f64> = s.q.base.iter().chain(s.q.arm.iter()).chain(s.qd.base.iter()).chain(s.qd.arm.iter()).copied().collect();
        for (i, (g, e)) in got.iter().zip(expected).enumerate() {
            assert_eq!(g.to_bits(), e.to_bits(), "{law}: coordinate {i} is {g:e}, the ground-anchored run had {e:e}");
        }
        assert_eq!(sim.snapshot().control.tau[1].to_bits(), tau2.to_bits(), "{law}: tau[2]");
    }
}

#[test]
fn a_step_after_landing_between_grid_points_goes_back_to_the_grid() {
    let params = short_run(1.0);
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Bedp, scenario::sim_config(&params)).unwrap();
    sim.run_until(0.0105, |_| {}).unwrap();
    assert_eq!(sim.time(), 0.0105);
    let mut previous = sim.time();
    for k in 11..=14 {
        sim.step().unwrap();
        let expected = k as f64 * 1e-3;
        assert!((sim.time() - expected).abs() < 1e-15, "step to {} instead of the grid point {expected}", sim.time());
        assert!(sim.time() - previous <= 1e-3 + 1e-15, "a step of {} s is longer than dt", sim.time() - previous);
        previous = sim.time();
    }
}

/// The tracking case with the figure-eight on a mount held at `mount`, everything (initial
/// deflection, reference) relative to it.
fn tracking_on(mount: Mount, law: Law, params: &RunParams) -> fbrms::PlanarSimulation<3, FigureEight> {
    let model = Model::<3>::new(&params.system).unwrap();
    let trajectory = FigureEight::new(scenario::start_tip(params, &model).unwrap(), params.trajectory).unwrap();
    let start = LoopStart { start_time: 0.0, base_deflection: &[0.004, -0.003, 0.0005], mount, check_reach_until: Some(params.duration), energy_checkpoints: &[] };
    scenario::closed_loop(params, law, scenario::sim_config(params), trajectory, start).unwrap()
}

/// Steps the ground-anchored run and the run on `mount` side by side for `params.duration`
/// and returns the largest differences of (tracking error, deflection + its rate + arm
/// angles, relative base energy), the mounted run's read relative to its mount.
fn worst_differences(mount: Mount, law: Law, params: &RunParams) -> ([f64; 3], fbrms::PlanarSimulation<3, FigureEight>, fbrms::PlanarSimulation<3, FigureEight>) {
    let mut ground = tracking_on(Mount::FIXED, law, params);
    let mut mounted = tracking_on(mount, law, params);
    let mut worst = [0.0f64; 3];
    while ground.time() < params.duration - 1e-9 {
        ground.step().unwrap();
        mounted.step().unwrap();
        let (g, m) = (ground.snapshot(), mounted.snapshot());
        let (deflection, rate) = m.mount.deflection(m.state);
        worst[0] = worst[0].max((g.control.tracking_error() - m.control.tracking_error()).abs());
        worst[1] = worst[1].max((deflection - g.state.q.base).norm() + (rate - g.state.qd.base).norm() + (m.state.q.arm - g.state.q.arm).norm());
        worst[2] = worst[2].max((g.base_energy - m.base_energy).abs() / g.base_energy.max(1e-12));
    }
    (worst, ground, mounted)
}

#[test]
fn a_constant_mount_pose_with_everything_relative_to_it_changes_nothing() {
    // No gravity: a plant turned and shifted as a whole, springs, reference and all, moves
    // the same way relative to its mount. Checked every step for every law.
    let params = short_run(5.0);
    let offset = Mount { pose: Vector3::new(0.7, -0.4, 0.3), velocity: Vector3::zeros() };
    for law in Law::ALL {
        let (worst, ground, shifted) = worst_differences(offset, law, &params);
        println!("{law}: |d tracking error| {:.1e} m, |d deflection| {:.1e}, relative d E_b {:.1e}", worst[0], worst[1], worst[2]);
        assert!(worst[0] < 1e-10, "{law}: tracking error differs by {:e} m", worst[0]);
        assert!(worst[1] < 1e-9, "{law}: deflection, rate or arm angles differ by {:e}", worst[1]);
        assert!(worst[2] < 1e-7, "{law}: base energy differs by {:e} relative", worst[2]);
        // And the run on the shifted mount is not trivially the same one: its tip is elsewhere.
        assert!((ground.snapshot().control.tip - shifted.snapshot().control.tip).norm() > 0.5);
    }
}

#[test]
fn a_mount_moving_steadily_changes_nothing_either() {
    // Galilean invariance: a mount gliding at constant velocity (the plant moves its pose on
    // with that velocity inside each step) carries the whole run along unchanged.
    let params = short_run(5.0);
    let gliding = Mount { pose: Vector3::new(0.2, -0.1, 0.0), velocity: Vector3::new(0.05, -0.03, 0.0) };
    for law in Law::ALL {
        let (worst, _, moving) = worst_differences(gliding, law, &params);
        let travelled = (moving.mount().pose - gliding.pose).norm();
        println!("{law}: mount travelled {travelled:.3} m; differences {worst:.1?}");
        assert!((travelled - 5.0 * gliding.velocity.norm()).abs() < 1e-9, "the mount must glide on with its velocity");
        assert!(worst[0] < 1e-10 && worst[1] < 1e-9 && worst[2] < 1e-7, "{law}: differences {worst:?}");
    }
}

fn sample_state(k: f64) -> State<3> {
    State {
        q: fbrms::Coordinates { base: Vector3::new(0.02 * k.sin(), -0.015 * (2.0 * k).cos(), 0.004 * k), arm: SVector::from([-0.3 + 0.1 * k, 0.8, -1.0]) },
        qd: fbrms::Coordinates { base: Vector3::new(0.1, -0.2 * k, 0.03), arm: SVector::from([0.2, -0.1, 0.3 * k]) },
    }
}

#[test]
fn the_forces_on_base_and_mount_are_the_spring_energy_gradients() {
    let model = Model::<3>::new(&fbrms::SystemParams::default()).unwrap();
    let h = 1e-6;
    for k in [0.3, 1.1, -0.7] {
        let state = sample_state(k);
        let mount = Mount { pose: Vector3::new(0.01 * k, 0.03, 0.2 * k), velocity: Vector3::zeros() };
        let energy = |s: &State<3>, m: &Mount| model.spring_energy(s, m);
        for axis in 0..3 {
            // On the mount: minus the gradient with respect to the mount's pose.
            let (mut up, mut down) = (mount, mount);
            up.pose[axis] += h;
            down.pose[axis] -= h;
            let on_mount = -(energy(&state, &up) - energy(&state, &down)) / (2.0 * h);
            let got = model.mount_reaction(&state, &mount)[axis];
            assert!((got - on_mount).abs() < 1e-5 * (1.0 + on_mount.abs()), "mount axis {axis}: {got} vs -dV/dpose {on_mount}");
            // On the base: the load is the gradient with respect to the base's pose (velocity
            // relative to the mount zero, so the dampers are silent).
            let mut still = state;
            still.qd.base = mount.velocity;
            let (mut up, mut down) = (still, still);
            up.q.base[axis] += h;
            down.q.base[axis] -= h;
            let on_base = (energy(&up, &mount) - energy(&down, &mount)) / (2.0 * h);
            let load = model.base_spring_force(&still, &mount)[axis];
            assert!((load - on_base).abs() < 1e-5 * (1.0 + on_base.abs()), "base axis {axis}: {load} vs dV/dq_b {on_base}");
        }
    }
}

#[test]
fn dampers_act_on_the_rate_relative_to_the_mount_and_only_dissipate() {
    let system = fbrms::SystemParams { base_damping: [300.0, 200.0, 900.0], ..fbrms::SystemParams::default() };
    let damped = Model::<3>::new(&system).unwrap();
    let undamped = Model::<3>::new(&fbrms::SystemParams::default()).unwrap();
    for k in [0.3, 1.1, -0.7] {
        let state = sample_state(k);
        let mount = Mount { pose: Vector3::new(0.01, -0.02, 0.4 * k), velocity: Vector3::new(0.05, -0.1 * k, 0.02) };
        let damping = damped.base_spring_force(&state, &mount) - undamped.base_spring_force(&state, &mount);
        let relative = state.qd.base - mount.velocity;
        assert!(damping.dot(&relative) > 0.0, "the dampers must take power out of the relative motion");
        // Moving base and mount together leaves the dampers silent.
        let mut together = state;
        together.qd.base = mount.velocity;
        assert!((damped.base_spring_force(&together, &mount) - undamped.base_spring_force(&together, &mount)).norm() < 1e-12);
    }
}

/// Largest drift of the total energy of plant plus station over `duration`, exchanging the
/// mount pose and force every `macro_step` (both held over it, a Jacobi exchange).
fn station_energy_drift(macro_step: f64, duration: f64) -> f64 {
    let params = RunParams::default();
    let config = SimConfig::default();
    let mut station = Station::new(StationParams { initial_pose: [0.004, -0.002, 0.0008], ..StationParams::default() }, 0.0).unwrap();
    let mount = station.mount();
    let mut plant: PlanarPlant<3> = scenario::plant(&RunParams { initial_base_deflection: vec![0.01, 0.01, 0.001], ..params }, 0.0, &mount, &config).unwrap();
    let mut data = Data::new();
    let mut total = |plant: &PlanarPlant<3>, station: &Station| {
        let s = plant.state();
        compute_kinematics(plant.model(), &mut data, &s.q);
        compute_mass_matrix(plant.model(), &mut data);
        kinetic_energy(&data, &s.qd) + plant.model().spring_energy(s, &plant.inputs().mount) + station.energy()
    };
    let e0 = total(&plant, &station);
    let mut worst: f64 = 0.0;
    let steps = (duration / macro_step).round() as usize;
    let substeps = (macro_step / config.dt).round().max(1.0) as usize;
    for n in 0..steps {
        let t = n as f64 * macro_step;
        plant.set_inputs(PlantInputs { mount: station.mount(), ..*plant.inputs() }).unwrap();
        station.set_force(plant.mount_force()).unwrap();
        for k in 1..=substeps {
            plant.advance_to(t + macro_step * k as f64 / substeps as f64).unwrap();
        }
        station.advance_to(t + macro_step).unwrap();
        // The energy is counted at communication points, with the mount where the station is.
        plant.set_inputs(PlantInputs { mount: station.mount(), ..*plant.inputs() }).unwrap();
        worst = worst.max((total(&plant, &station) - e0).abs() / e0);
    }
    worst
}

#[test]
fn a_plant_on_a_moving_station_exchanges_energy_without_loss_to_first_order_in_the_step() {
    // Passive arm (zero torque), no damping anywhere: the only energy error is the exchange's
    // zero-order hold, first order in the communication step.
    let drifts: Vec<f64> = [8e-3, 4e-3, 2e-3].iter().map(|&h| station_energy_drift(h, 4.0)).collect();
    let orders: Vec<f64> = drifts.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    println!("relative energy drift at H = 8, 4, 2 ms: {drifts:?}; observed orders {orders:.2?}");
    for order in &orders {
        assert!((0.8..1.3).contains(order), "the exchange error should halve with the step, orders {orders:?}");
    }
    assert!(drifts[2] < 2e-3, "at 2 ms the energy drifts by {:e} of itself", drifts[2]);
}

#[test]
fn the_station_alone_conserves_energy_to_rk4s_order() {
    let drift = |h: f64| {
        let mut station = Station::new(StationParams { initial_pose: [0.01, -0.02, 0.003], ..StationParams::default() }, 0.0).unwrap();
        let e0 = station.energy();
        let steps = (5.0 / h).round() as usize;
        for k in 1..=steps {
            station.advance_to(k as f64 * h).unwrap();
        }
        (station.energy() - e0).abs() / e0
    };
    let (coarse, fine) = (drift(0.02), drift(0.01));
    let order = (coarse / fine).log2();
    println!("station energy drift over 5 s: {coarse:.3e} at 20 ms, {fine:.3e} at 10 ms, order {order:.2}");
    assert!(order > 3.5, "RK4 loses energy at fourth order or better (its energy error for an oscillator is of order 5), observed {order}");
    assert!(Station::new(StationParams { inertia: [0.0, 1.0, 1.0], ..StationParams::default() }, 0.0).is_err());
    let mut station = Station::new(StationParams::default(), 0.0).unwrap();
    assert!(station.set_force(Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    assert!(station.advance_to(0.0).is_err(), "a step must go forward");
}
