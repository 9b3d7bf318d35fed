//! Speed of the spatial model on spatial7 (13 coordinates): everything the controller needs
//! (`compute_all_terms`), one forward-dynamics stage of the integrator
//! (`compute_dynamics_terms` and the solve), and the tangents a linearisation asks for
//! (all 2 x 13 unit directions, with their shared cache); and the whole closed-loop step of
//! the spatial7 tracking run (control and RK4) per law, beside the planar scenario's NONE
//! step measured in the same process.
//!
//! ```text
//! cargo bench --bench spatial
//! cargo bench --bench spatial -- step/    # the closed-loop steps alone
//! ```
//!
//! After the criterion groups, the step ratios the targets are stated in (LQR / NONE at most
//! 1.4, COUPLED / LQR at most 2) as the best of alternating blocks over the same stretch.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use fbrms::multibody::planar;
use fbrms::params::spatial::spatial7_run;
use fbrms::sim::scenario;
use fbrms::{Law, RunParams};
use fbrms::multibody::spatial::tangent::{coordinate_tangent, rate_tangent, terms_tangent, TangentCache};
use fbrms::multibody::spatial::{self, accelerations_from_terms, compute_all_terms, compute_dynamics_terms, Coordinates, Data, Mount, Model, State, N_B};
use nalgebra::{SVector, Vector6};

#[path = "shared/alternating.rs"]
mod alternating;

/// A moving, deflected state near the start configuration.
fn state() -> State<7> {
    let mut s = State::at_rest(Vector6::new(0.01, -0.004, 0.006, 0.001, -0.0008, 0.0012), spatial::spatial7_initial_arm_angles());
    s.qd.base = Vector6::new(0.02, -0.01, 0.015, 0.003, -0.002, 0.004);
    s.qd.arm = SVector::from([0.2, -0.1, 0.15, 0.1, -0.2, 0.1, 0.05]);
    s
}

fn spatial7(c: &mut Criterion) {
    let model: Model<3, 7> = Model::new(&spatial::spatial7()).unwrap();
    let s = state();
    let mut data = Data::new();
    let tau = SVector::<f64, 7>::from([10.0, -5.0, 3.0, 1.0, -2.0, 0.5, 0.2]);
    let f_base = Vector6::zeros();
    let mut group = c.benchmark_group("spatial7");
    group.bench_function("compute_all_terms", |b| {
        b.iter(|| {
            compute_all_terms(&model, &mut data, black_box(&s));
            black_box(&data.jdot_qd);
        })
    });
    group.bench_function("compute_dynamics_terms", |b| {
        b.iter(|| {
            compute_dynamics_terms(&model, &mut data, black_box(&s));
            black_box(&data.c_m);
        })
    });
    group.bench_function("forward_dynamics_stage", |b| {
        b.iter(|| {
            compute_dynamics_terms(&model, &mut data, black_box(&s));
            black_box(accelerations_from_terms(&model, &data, black_box(&s), &tau, &f_base, &Mount::FIXED).unwrap())
        })
    });
    compute_all_terms(&model, &mut data, &s);
    group.bench_function("tangents_26_unit_directions", |b| {
        b.iter(|| {
            let cache = TangentCache::new(&model, black_box(&data));
            for k in 0..N_B + 7 {
                let t = coordinate_tangent(&model, &data, &cache, k);
                black_box(&t);
                let t = rate_tangent(&model, &data, &cache, k);
                black_box(&t);
            }
        })
    });
    let cache = TangentCache::new(&model, &data);
    let dq = Coordinates::<7>::unit(8);
    let dqd = Coordinates::<7>::unit(3);
    group.bench_function("terms_tangent_one_general_direction", |b| {
        b.iter(|| black_box(terms_tangent(&model, &data, &cache, &s.qd, black_box(&dq), black_box(&dqd))))
    });
    group.finish();
}

/// Steps `count` times from a copy of `start`, restarting from it when the stretch is used
/// up: the tracking phase from 5 s on, whole in every measurement.
macro_rules! step_bench {
    ($group:expr, $name:expr, $start:expr) => {{
        let start = $start;
        let mut sim = start.clone();
        let limit = start.steps() + 30_000;
        $group.bench_function($name, |b| {
            b.iter(|| {
                if sim.steps() >= limit {
                    sim = start.clone();
                }
                sim.step().unwrap();
            })
        });
    }};
}

/// The whole closed-loop step (control at the state, then RK4 with the torque held): the
/// spatial7 tracking run per law, and the planar scenario's NONE step as the baseline in the
/// same process.
fn step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.throughput(Throughput::Elements(1));
    let planar_params = RunParams::default();
    let mut planar_none = scenario::tracking::<planar::Model<3>, _, _, _>(&planar_params, Law::None, scenario::sim_config(&planar_params)).unwrap();
    planar_none.run_until(5.0, |_| {}).unwrap();
    step_bench!(group, "planar/none", planar_none);
    let params = spatial7_run();
    let at_5s = |law| {
        let mut sim = scenario::tracking::<Model<3, 7>, _, _, _>(&params, law, scenario::sim_config(&params)).unwrap();
        sim.run_until(5.0, |_| {}).unwrap();
        sim
    };
    for law in [Law::None, Law::Mbdf, Law::Lqr, Law::Coupled] {
        step_bench!(group, format!("spatial7/{}", law.name()), at_5s(law));
    }
    group.finish();
    step_ratios(&at_5s(Law::None), &at_5s(Law::Lqr), &at_5s(Law::Coupled));
}

/// The spatial7 step ratios, best of alternating blocks of the criterion group's stretch
/// (5 s to 35 s), each law's block run in turn.
fn step_ratios<T: fbrms::Trajectory<3> + Clone>(none: &fbrms::Simulation<Model<3, 7>, T, 6, 3, 7>, lqr: &fbrms::Simulation<Model<3, 7>, T, 6, 3, 7>, coupled: &fbrms::Simulation<Model<3, 7>, T, 6, 3, 7>) {
    const BLOCKS: usize = 15;
    const STEPS: usize = 30_000;
    let [none_ns, lqr_ns, coupled_ns] = alternating::best_ns_per_step(&[none, lqr, coupled], BLOCKS, STEPS)[..] else { unreachable!("three starts") };
    println!(
        "\nspatial7 step (best of {BLOCKS} alternating blocks of the steps from 5 s to 35 s): NONE {none_ns:.0} ns, LQR {lqr_ns:.0} ns, COUPLED {coupled_ns:.0} ns: LQR / NONE = {:.3} (target <= 1.4), COUPLED / LQR = {:.3} (target <= 2)",
        lqr_ns / none_ns,
        coupled_ns / lqr_ns
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    targets = spatial7, step
}
criterion_main!(benches);
