//! Speed of the core: the dynamics terms, one control evaluation per law, one closed-loop
//! RK4 step per law, and the whole 100 s scenario per law.
//!
//! ```text
//! cargo bench --bench core            # all
//! cargo bench --bench core -- step/   # one group
//! ```
//!
//! Control and step benches run over states of a real scenario run, so that LQR's Riccati
//! update sees the configuration drift it sees in a simulation (a fixed state would let it
//! reuse its solution every time and look faster than it is).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use fbrms::multibody::planar::{compute_all_terms, Data, Model, State};
use fbrms::multibody::planar;
use fbrms::sim::trajectory::FigureEight;
use fbrms::sim::scenario;
use fbrms::{Controller, Law, RunParams, PlanarSimulation, TaskPoint, Trajectory};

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

/// LQR step / NONE step as the best of alternating blocks over the same stretch of the run:
/// on a shared machine, sequential criterion groups can see different loads, and a ratio of
/// two minima taken side by side is the robust figure.
fn step_ratio(params: &RunParams) {
    const BLOCKS: usize = 15;
    // The step group's stretch, 5 s to 35 s of the tracking phase, whole in every block.
    const STEPS: usize = 30_000;
    let none = simulation_at(params, Law::None, 5.0);
    let lqr = simulation_at(params, Law::Lqr, 5.0);
    let (mut none_ns, mut lqr_ns) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..BLOCKS {
        for (start, best) in [(&none, &mut none_ns), (&lqr, &mut lqr_ns)] {
            let mut sim = start.clone();
            let t = std::time::Instant::now();
            for _ in 0..STEPS {
                sim.step().unwrap();
            }
            *best = best.min(t.elapsed().as_nanos() as f64 / STEPS as f64);
            black_box(sim.state());
        }
    }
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

criterion_group!(benches, dynamics_terms, control, step, whole_scenario);
criterion_main!(benches);
