//! No heap allocation in the per-step paths. A counting global allocator (this binary
//! only) counts allocations made on the current thread while counting is switched on, so
//! the test harness's own threads do not disturb the count.


use fbrms::multibody::planar::{Mount, compute_all_terms, forward_dynamics, Data, Model, State};
use fbrms::multibody::planar;
use fbrms::sim::scenario;
use fbrms::{Controller, ControllerConfig, GainParams, Law, RunParams, SystemParams, TaskPoint};
use nalgebra::{SVector, Vector3};

#[path = "common/counting_allocator.rs"]
mod counting_allocator;
use counting_allocator::allocations_in;

#[test]
fn the_counter_sees_allocations() {
    let (n, v) = allocations_in(|| vec![1.0f64; 100]);
    assert!(n >= 1 && v.len() == 100, "the counting allocator is blind");
    let (n, _) = allocations_in(|| 2 + 2);
    assert_eq!(n, 0);
}

#[test]
fn simulation_steps_allocate_nothing() {
    let params = RunParams::default();
    for law in Law::ALL {
        let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)).unwrap();
        sim.step().unwrap();
        let (n, result) = allocations_in(|| {
            for _ in 0..1000 {
                sim.step()?;
            }
            let m = sim.metrics();
            Ok::<_, fbrms::Error>(m.rms_error)
        });
        result.unwrap();
        assert_eq!(n, 0, "{law}: {n} allocations in 1000 steps");
        // Inputs changing between steps (an FMU master's pattern) allocate nothing either.
        let (n, result) = allocations_in(|| {
            for k in 0..100 {
                sim.set_base_force(Vector3::new(k as f64, 0.0, 0.0))?;
                sim.refresh()?;
                sim.step()?;
            }
            Ok::<_, fbrms::Error>(())
        });
        result.unwrap();
        assert_eq!(n, 0, "{law}: {n} allocations with changing inputs");
    }
}

#[test]
fn spatial_simulation_steps_allocate_nothing() {
    let params = fbrms::params::spatial::spatial7_run();
    for law in Law::ALL {
        let mut sim = scenario::tracking::<fbrms::multibody::spatial::Model<3, 7>, _, _, _>(&params, law, scenario::sim_config(&params)).unwrap();
        // Past the first steps (the Riccati laws' first solves, the coupled law's first refreshes).
        for _ in 0..50 {
            sim.step().unwrap();
        }
        let (n, result) = allocations_in(|| {
            for _ in 0..500 {
                sim.step()?;
            }
            Ok::<_, fbrms::Error>(sim.metrics().rms_error)
        });
        result.unwrap();
        assert_eq!(n, 0, "{law}: {n} allocations in 500 spatial steps");
    }
}

/// On a moving 6-DoF mount (turned about all three axes, gliding and turning), the steps
/// allocate nothing either: spatial7 (three task rows) and planar6 (rows x, y, whose mount
/// check runs at every evaluation), every law, the mount changed between steps as an FMU
/// master would.
#[test]
fn spatial_steps_on_a_moving_mount_allocate_nothing() {
    use fbrms::multibody::spatial::{Model, Mount};
    use fbrms::sim::scenario::LoopStart;
    use fbrms::sim::trajectory::FigureEight;
    use nalgebra::Vector6;
    fn check<const NT: usize, const NM: usize>(params: &RunParams<fbrms::params::spatial::SpatialSystemParams>, mount: Mount, law: Law) {
        let model = Model::<NT, NM>::new(&params.system).unwrap();
        let trajectory = FigureEight::new(scenario::start_tip(params, &model).unwrap(), params.trajectory).unwrap();
        let start = LoopStart { start_time: 0.0, base_deflection: &[0.0; 6], mount, check_reach_until: None, energy_checkpoints: &[] };
        let mut sim: fbrms::Simulation<Model<NT, NM>, FigureEight<NT>, 6, NT, NM> = scenario::closed_loop(params, law, scenario::sim_config(params), trajectory, start).unwrap();
        for _ in 0..50 {
            sim.step().unwrap();
        }
        let (n, result) = allocations_in(|| {
            for k in 0..300 {
                if k % 100 == 50 {
                    let mut next = *sim.mount();
                    next.velocity[0] += 1e-3;
                    sim.set_mount(next)?;
                    sim.refresh()?;
                }
                sim.step()?;
            }
            Ok::<_, fbrms::Error>((sim.metrics().rms_error, sim.mount_force()))
        });
        result.unwrap();
        assert_eq!(n, 0, "{law}, {NT} task rows: {n} allocations in 300 steps on a moving mount");
    }
    let spatial7 = fbrms::params::spatial::spatial7_run();
    let planar6 = fbrms::params::spatial::planar6_run();
    for law in Law::ALL {
        check::<3, 7>(&spatial7, Mount::new(Vector6::new(0.7, -0.4, 0.3, 0.2, -0.3, 0.5), Vector6::new(0.05, -0.03, 0.02, 0.01, -0.02, 0.03)), law);
        if law != Law::Coupled {
            check::<2, 3>(&planar6, Mount::new(Vector6::new(0.7, -0.4, 0.3, 0.0, 0.0, 0.5), Vector6::new(0.05, -0.03, 0.0, 0.0, 0.0, 0.03)), law);
        }
    }
}

/// An arm that states limits is watched against them at every state, without allocating.
#[test]
fn spatial_steps_watching_joint_limits_allocate_nothing() {
    let mut params = fbrms::params::spatial::spatial7_run();
    for j in &mut params.system.joints {
        j.limits = Some(fbrms::params::spatial::JointLimits { lower: Some(-0.5), upper: Some(0.5), effort: Some(10.0), velocity: Some(0.1) });
    }
    let mut sim = scenario::tracking::<fbrms::multibody::spatial::Model<3, 7>, _, _, _>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
    for _ in 0..50 {
        sim.step().unwrap();
    }
    let (n, result) = allocations_in(|| {
        for _ in 0..500 {
            sim.step()?;
        }
        Ok::<_, fbrms::Error>(sim.joint_limits())
    });
    let figures = result.unwrap().expect("the arm states limits");
    assert_eq!(n, 0, "{n} allocations in 500 spatial steps with joint limits");
    // Joint 3 starts at 60 deg, above its 0.5 rad limit: the monitor did watch.
    assert_eq!(figures[2].first_crossing, Some(0.0));
}

#[test]
fn control_and_plant_evaluations_allocate_nothing() {
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    let state = State {
        q: fbrms::Coordinates { base: Vector3::new(0.01, -0.01, 0.001), arm: scenario::initial_arm_angles() },
        qd: fbrms::Coordinates { base: Vector3::new(0.01, 0.02, -0.001), arm: SVector::from([0.1, -0.2, 0.05]) },
    };
    let reference = TaskPoint::at_rest(scenario::tip_position(&model, &state) + nalgebra::Vector2::new(0.001, 0.0));
    for law in Law::ALL {
        let mut ctl = Controller::new(&model, law, &GainParams::default(), ControllerConfig::default()).unwrap();
        let mut data = Data::new();
        // The first evaluation solves the Riccati equations cold (LQR, COUPLED's sign function).
        let (n, result) = allocations_in(|| ctl.compute(&model, &mut data, &state, &reference, 0.0).map(|_| ()));
        result.unwrap();
        assert_eq!(n, 0, "{law}: {n} allocations in the first (cold) evaluation");
        let (n, result) = allocations_in(|| {
            let mut s = state;
            for k in 0..1000 {
                // Different states, so that the Riccati updates really iterate, and a clock, so
                // that COUPLED re-linearises on its period.
                s.q.arm[1] = state.q.arm[1] + 1e-4 * k as f64;
                let tau = ctl.compute(&model, &mut data, &s, &reference, 1e-3 * k as f64)?.tau;
                forward_dynamics(&model, &mut data, &s, &tau, &Vector3::zeros(), &Mount::FIXED)?;
                compute_all_terms(&model, &mut data, &s);
            }
            Ok::<_, fbrms::Error>(())
        });
        result.unwrap();
        assert_eq!(n, 0, "{law}: {n} allocations in 1000 control + plant evaluations");
        if let Some(coupled) = ctl.coupled() {
            assert!(coupled.refreshes() >= 40 && coupled.riccati_stats().unwrap().warm_iterations > 0, "the COUPLED path under test never re-solved: {:?}", coupled.riccati_stats());
        }
    }
    let stats = {
        let mut ctl = Controller::new(&model, Law::Lqr, &GainParams::default(), ControllerConfig::default()).unwrap();
        let mut data = Data::new();
        let mut s = state;
        for k in 0..100 {
            s.q.arm[1] = state.q.arm[1] + 1e-4 * k as f64;
            ctl.compute(&model, &mut data, &s, &reference, 0.0).unwrap();
        }
        ctl.riccati_stats().unwrap()
    };
    assert!(stats.warm_iterations > 0 && stats.predictions > 0, "the LQR path under test did not take both its branches: {stats:?}");
}
