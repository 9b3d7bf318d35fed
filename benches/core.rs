//! Speed of the core: the dynamics terms, one control evaluation per law, one closed-loop
//! RK4 step per law, the whole 100 s scenario per law, and the spatial base's LQR regulator.
//!
//! ```text
//! cargo bench --bench core            # all
//! cargo bench --bench core -- step/   # one group
//! cargo bench --bench core -- riccati6/
//! ```
//!
//! Control and step benches run over states of a real scenario run, so that LQR's Riccati
//! update sees the configuration drift it sees in a simulation (a fixed state would let it
//! reuse its solution every time and look faster than it is).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use fbrms::control::BaseRegulator6;
use fbrms::multibody::planar::{compute_all_terms, Data, Model, State};
use fbrms::multibody::planar;
use fbrms::sim::trajectory::FigureEight;
use fbrms::sim::scenario;
use fbrms::{Controller, Law, RunParams, PlanarSimulation, TaskPoint, Trajectory};

#[path = "shared/alternating.rs"]
mod alternating;

/// `count` consecutive (state, reference, time) of the LQR tracking run from `from` seconds on.
fn recorded_states(params: &RunParams, from: f64, count: usize) -> Vec<(State<3>, TaskPoint, f64)> {
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(params, Law::Lqr, scenario::sim_config(params)).unwrap();
    sim.run_until(from, |_| {}).unwrap();
    (0..count)
        .map(|_| {
            let row = (*sim.state(), sim.trajectory().sample(sim.time()), sim.time());
            sim.step().unwrap();
            row
        })
        .collect()
}

fn dynamics_terms(c: &mut Criterion) {
    let params = RunParams::default();
    let model = Model::<3>::new(&params.system).unwrap();
    let (state, ..) = recorded_states(&params, 10.0, 1)[0];
    let mut data = Data::new();
    c.bench_function("terms/compute_all_terms", |b| {
        b.iter(|| {
            compute_all_terms(&model, &mut data, black_box(&state));
            black_box(&data.h_b);
        })
    });
}

fn control(c: &mut Criterion) {
    let params = RunParams::default();
    let model = Model::<3>::new(&params.system).unwrap();
    let states = recorded_states(&params, 10.0, 2000);
    let mut group = c.benchmark_group("control");
    group.throughput(Throughput::Elements(1));
    for law in Law::ALL {
        let mut ctl = Controller::new(&model, law, &params.gains, scenario::sim_config(&params).controller).unwrap();
        let mut data = Data::new();
        let mut k = 0;
        group.bench_function(law.name(), |b| {
            b.iter(|| {
                // Forward through the recording and back, so consecutive calls stay one step apart.
                let i = if (k / states.len()) % 2 == 0 { k % states.len() } else { states.len() - 1 - k % states.len() };
                k += 1;
                let (s, r, t) = &states[i];
                black_box(ctl.compute(&model, &mut data, s, r, *t).unwrap().tau)
            })
        });
    }
    group.finish();
}

fn simulation_at(params: &RunParams, law: Law, t: f64) -> PlanarSimulation<3, FigureEight> {
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(params, law, scenario::sim_config(params)).unwrap();
    sim.run_until(t, |_| {}).unwrap();
    sim
}

fn step(c: &mut Criterion) {
    let params = RunParams::default();
    let mut group = c.benchmark_group("step");
    group.throughput(Throughput::Elements(1));
    for law in Law::ALL {
        // Steps through the tracking phase (5 s to 35 s), restarting from a saved copy.
        let start = simulation_at(&params, law, 5.0);
        let mut sim = start.clone();
        let limit = start.steps() + 30_000;
        group.bench_function(law.name(), |b| {
            b.iter(|| {
                if sim.steps() >= limit {
                    sim = start.clone();
                }
                sim.step().unwrap();
            })
        });
    }
    group.finish();
    step_ratio(&params);
}

/// LQR step / NONE step as the best of alternating blocks over the same stretch of the run
/// (see `shared/alternating.rs`).
fn step_ratio(params: &RunParams) {
    const BLOCKS: usize = 15;
    // The step group's stretch, 5 s to 35 s of the tracking phase, whole in every block.
    const STEPS: usize = 30_000;
    let none = simulation_at(params, Law::None, 5.0);
    let lqr = simulation_at(params, Law::Lqr, 5.0);
    let [none_ns, lqr_ns] = alternating::best_ns_per_step(&[&none, &lqr], BLOCKS, STEPS)[..] else { unreachable!("two starts") };
    println!("\nstep ratio (best of {BLOCKS} alternating blocks of the steps from 5 s to 35 s): NONE {none_ns:.0} ns, LQR {lqr_ns:.0} ns, LQR / NONE = {:.3}", lqr_ns / none_ns);
}

fn whole_scenario(c: &mut Criterion) {
    let params = RunParams::default();
    let mut group = c.benchmark_group("scenario_100s");
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(4));
    group.throughput(Throughput::Elements(100_000));
    for law in Law::ALL {
        group.bench_function(law.name(), |b| {
            b.iter_batched(
                || scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)).unwrap(),
                |mut sim| {
                    sim.run_until(params.duration, |_| {}).unwrap();
                    black_box(sim.metrics().rms_error)
                },
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

/// A 100 s path of the spatial base's 6x6 `H_b` sampled every millisecond: a composite body
/// of 1100 kg whose centre of mass wanders a few centimetres around half a metre off the
/// reference point, principal inertias of thousands of kg m^2 varying by 3 % and axes turning
/// by a few degrees (the path of the spatial regulator's test).
fn spatial_inertia_path() -> Vec<nalgebra::Matrix6<f64>> {
    use nalgebra::{Matrix3, Rotation3, Vector3};
    let tau = std::f64::consts::TAU;
    (0..=100_000)
        .map(|step| {
            let t = step as f64 * 1e-3;
            let wave = |period: f64, phase: f64| (tau * t / period + phase).sin();
            let c = Vector3::new(0.35, -0.12, 0.48) + Vector3::new(0.03 * wave(37.0, 0.3), 0.02 * wave(53.0, 1.1), 0.025 * wave(29.0, 2.0));
            let principal = Vector3::new(2600.0 * (1.0 + 0.03 * wave(43.0, 0.7)), 3400.0 * (1.0 + 0.03 * wave(61.0, 2.3)), 1900.0 * (1.0 + 0.03 * wave(23.0, 4.1)));
            let axes = Rotation3::from_euler_angles(0.3, -0.2, 0.5).matrix() * Rotation3::from_euler_angles(0.05 * wave(41.0, 0.0), 0.04 * wave(67.0, 1.0), 0.06 * wave(31.0, 2.0)).matrix();
            let i_c = axes * Matrix3::from_diagonal(&principal) * axes.transpose();
            let m = 1100.0;
            let s = Matrix3::new(0.0, -c.z, c.y, c.z, 0.0, -c.x, -c.y, c.x, 0.0);
            let mut h = nalgebra::Matrix6::zeros();
            h.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * m));
            h.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-s * m));
            h.fixed_view_mut::<3, 3>(3, 0).copy_from(&(s * m));
            h.fixed_view_mut::<3, 3>(3, 3).copy_from(&(i_c - s * s * m));
            h
        })
        .collect()
}

/// The spatial base's LQR regulator (12 states, 6 inputs): an update per millisecond along
/// [`spatial_inertia_path`] (amortized: the path is walked in order, so refreshes, residual
/// references and Newton steps come at their rate), and a cold solve.
fn riccati6(c: &mut Criterion) {
    let path = spatial_inertia_path();
    let k = nalgebra::Matrix6::from_diagonal(&nalgebra::Vector6::new(1748.0, 751.0, 1000.0, 60000.0, 39321.0, 39321.0));
    let d = nalgebra::Matrix6::zeros();
    let start = BaseRegulator6::new(&path[0], &k, &d, 1e-3, 1e-6).unwrap();
    let mut group = c.benchmark_group("riccati6");
    group.throughput(Throughput::Elements(1));
    let mut reg = start.clone();
    let mut i = 1;
    group.bench_function("update", |b| {
        b.iter(|| {
            if i == path.len() {
                reg = start.clone();
                i = 1;
            }
            reg.update(black_box(&path[i])).unwrap();
            i += 1;
        })
    });
    group.bench_function("cold", |b| b.iter(|| black_box(BaseRegulator6::new(black_box(&path[50_000]), &k, &d, 1e-3, 1e-6).unwrap().error_bound())));
    group.finish();
    // The whole path, best of three walks: the amortized figure with every refresh in it.
    let mut best = f64::INFINITY;
    let mut stats = start.stats;
    for _ in 0..3 {
        let mut reg = start.clone();
        let t = std::time::Instant::now();
        for h in &path[1..] {
            reg.update(h).unwrap();
        }
        best = best.min(t.elapsed().as_nanos() as f64 / (path.len() - 1) as f64);
        stats = reg.stats;
    }
    println!("\nriccati6 along the 100 s path (best of 3 walks of {} updates): {best:.0} ns per update; {stats:?}", path.len() - 1);
}

criterion_group!(benches, dynamics_terms, control, step, whole_scenario, riccati6);
criterion_main!(benches);
