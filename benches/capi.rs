//! The C ABI's cost per call: each exported function beside the same computation made
//! directly on the core, on the same states (2000 consecutive states of the scenario's LQR
//! run from t = 10 s, walked forward and back). `tests/cpp/bench_capi.cpp` times the same
//! ABI calls from C++ through `libfbrms.so`.
//!
//! ```text
//! cargo bench --bench capi
//! ```

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, Criterion};
use fbrms::capi::*;
use fbrms::multibody::planar;
use fbrms::multibody::planar::{Mount, compute_kinematics, compute_mass_matrix, forward_dynamics, Data, Model, State};
use fbrms::sim::scenario;
use fbrms::{Controller, Law, RunParams, TaskPoint, Trajectory};
use nalgebra::{SVector, Vector3};

struct Recorded {
    state: State<3>,
    reference: TaskPoint,
    q: [f64; 6],
    qd: [f64; 6],
}

fn record(params: &RunParams) -> Vec<Recorded> {
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(params, Law::Lqr, scenario::sim_config(params)).unwrap();
    sim.run_until(10.0, |_| {}).unwrap();
    (0..2000)
        .map(|_| {
            let state = *sim.state();
            let (mut q, mut qd) = ([0.0; 6], [0.0; 6]);
            state.q.write_to(&mut q);
            state.qd.write_to(&mut qd);
            let row = Recorded { state, reference: sim.trajectory().sample(sim.time()), q, qd };
            sim.step().unwrap();
            row
        })
        .collect()
}

fn ping_pong(k: usize, len: usize) -> usize {
    if (k / len) % 2 == 0 {
        k % len
    } else {
        len - 1 - k % len
    }
}

fn abi_overhead(c: &mut Criterion) {
    let params = RunParams::default();
    let states = record(&params);
    let len = states.len();
    let model = Model::<3>::new(&params.system).unwrap();
    let mut data = Data::<3>::new();
    let mut handle = std::ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_default(&mut handle) }, FbrmsStatus::Ok);
    let tau = [100.0, -50.0, 5.0];

    let mut group = c.benchmark_group("mass_matrix");
    let mut h = [0.0; 36];
    let mut k = 0;
    group.bench_function("core", |b| {
        b.iter(|| {
            let s = &states[ping_pong(k, len)];
            k += 1;
            compute_kinematics(&model, &mut data, black_box(&s.state.q));
            compute_mass_matrix(&model, &mut data);
            data.write_mass_matrix(&mut h);
            black_box(&h);
        })
    });
    let mut k = 0;
    group.bench_function("abi", |b| {
        b.iter(|| {
            let s = &states[ping_pong(k, len)];
            k += 1;
            let st = unsafe { fbrms_model_mass_matrix(handle, black_box(s.q.as_ptr()), h.as_mut_ptr()) };
            black_box((st, &h));
        })
    });
    group.finish();

    let mut group = c.benchmark_group("forward_dynamics");
    let mut qdd = [0.0; 6];
    let mut k = 0;
    group.bench_function("core", |b| {
        b.iter(|| {
            let s = &states[ping_pong(k, len)];
            k += 1;
            let acc = forward_dynamics(&model, &mut data, black_box(&s.state), &SVector::from(tau), &Vector3::zeros(), &Mount::FIXED).unwrap();
            acc.write_to(&mut qdd);
            black_box(&qdd);
        })
    });
    let mut k = 0;
    group.bench_function("abi", |b| {
        b.iter(|| {
            let s = &states[ping_pong(k, len)];
            k += 1;
            let st = unsafe { fbrms_model_forward_dynamics(handle, black_box(s.q.as_ptr()), s.qd.as_ptr(), tau.as_ptr(), std::ptr::null(), qdd.as_mut_ptr()) };
            black_box((st, &qdd));
        })
    });
    group.finish();

    let mut group = c.benchmark_group("controller_torque_lqr");
    let mut core = Controller::<3, 2, 3>::new(&model, Law::Lqr, &params.gains, scenario::sim_config(&params).controller).unwrap();
    let mut out = [0.0; 3];
    let mut k = 0;
    group.bench_function("core", |b| {
        b.iter(|| {
            let s = &states[ping_pong(k, len)];
            k += 1;
            let o = core.compute(&model, &mut data, black_box(&s.state), &s.reference, 0.0).unwrap();
            out.copy_from_slice(o.tau.as_slice());
            black_box(&out);
        })
    });
    let mut gains = std::mem::MaybeUninit::new(FbrmsGains::sized());
    assert_eq!(unsafe { fbrms_gains_default(gains.as_mut_ptr()) }, FbrmsStatus::Ok);
    let gains = unsafe { gains.assume_init() };
    let mut ctrl = std::ptr::null_mut();
    assert_eq!(unsafe { fbrms_controller_new(handle, FBRMS_LAW_LQR, &gains, &mut ctrl) }, FbrmsStatus::Ok);
    let mut k = 0;
    group.bench_function("abi", |b| {
        b.iter(|| {
            let s = &states[ping_pong(k, len)];
            k += 1;
            let r = &s.reference;
            let st = unsafe {
                fbrms_controller_torque(ctrl, black_box(s.q.as_ptr()), s.qd.as_ptr(), r.position.as_ptr(), r.velocity.as_ptr(), r.acceleration.as_ptr(), out.as_mut_ptr())
            };
            black_box((st, &out));
        })
    });
    group.finish();
    unsafe {
        fbrms_controller_free(ctrl);
        fbrms_model_free(handle);
    }
}

/// Best time per call over `reps` batches of `calls`, ns: under a loaded machine the minimum
/// is the figure least disturbed by other processes.
fn best_ns(reps: usize, calls: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut best = f64::INFINITY;
    let mut k = 0;
    for _ in 0..reps {
        let t0 = Instant::now();
        for _ in 0..calls {
            f(k);
            k += 1;
        }
        best = best.min(t0.elapsed().as_nanos() as f64 / calls as f64);
    }
    best
}

/// Core and ABI timed in alternating batches, so that both see the same machine load.
fn interleaved_overhead() {
    let params = RunParams::default();
    let states = record(&params);
    let len = states.len();
    let model = Model::<3>::new(&params.system).unwrap();
    let mut data = Data::<3>::new();
    let mut handle = std::ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_default(&mut handle) }, FbrmsStatus::Ok);
    let mut gains = std::mem::MaybeUninit::new(FbrmsGains::sized());
    assert_eq!(unsafe { fbrms_gains_default(gains.as_mut_ptr()) }, FbrmsStatus::Ok);
    let gains = unsafe { gains.assume_init() };
    let mut ctrl = std::ptr::null_mut();
    assert_eq!(unsafe { fbrms_controller_new(handle, FBRMS_LAW_LQR, &gains, &mut ctrl) }, FbrmsStatus::Ok);
    let mut core_ctrl = Controller::<3, 2, 3>::new(&model, Law::Lqr, &params.gains, scenario::sim_config(&params).controller).unwrap();
    let tau = [100.0, -50.0, 5.0];
    let (mut h, mut qdd, mut out) = ([0.0; 36], [0.0; 6], [0.0; 3]);
    let (mut best_core, mut best_abi) = ([f64::INFINITY; 3], [f64::INFINITY; 3]);
    // Many short batches: on a loaded machine some of them run undisturbed.
    for _ in 0..300 {
        let c = [
            best_ns(1, 2_000, |k| {
                compute_kinematics(&model, &mut data, black_box(&states[ping_pong(k, len)].state.q));
                compute_mass_matrix(&model, &mut data);
                data.write_mass_matrix(&mut h);
                black_box(&h);
            }),
            best_ns(1, 2_000, |k| {
                let acc = forward_dynamics(&model, &mut data, black_box(&states[ping_pong(k, len)].state), &SVector::from(tau), &Vector3::zeros(), &Mount::FIXED).unwrap();
                acc.write_to(&mut qdd);
                black_box(&qdd);
            }),
            best_ns(1, 200, |k| {
                let s = &states[ping_pong(k, len)];
                let o = core_ctrl.compute(&model, &mut data, black_box(&s.state), &s.reference, 0.0).unwrap();
                out.copy_from_slice(o.tau.as_slice());
                black_box(&out);
            }),
        ];
        let a = [
            best_ns(1, 2_000, |k| {
                let st = unsafe { fbrms_model_mass_matrix(handle, black_box(states[ping_pong(k, len)].q.as_ptr()), h.as_mut_ptr()) };
                black_box((st, &h));
            }),
            best_ns(1, 2_000, |k| {
                let s = &states[ping_pong(k, len)];
                let st = unsafe { fbrms_model_forward_dynamics(handle, black_box(s.q.as_ptr()), s.qd.as_ptr(), tau.as_ptr(), std::ptr::null(), qdd.as_mut_ptr()) };
                black_box((st, &qdd));
            }),
            best_ns(1, 200, |k| {
                let s = &states[ping_pong(k, len)];
                let r = &s.reference;
                let st = unsafe {
                    fbrms_controller_torque(ctrl, black_box(s.q.as_ptr()), s.qd.as_ptr(), r.position.as_ptr(), r.velocity.as_ptr(), r.acceleration.as_ptr(), out.as_mut_ptr())
                };
                black_box((st, &out));
            }),
        ];
        for i in 0..3 {
            best_core[i] = best_core[i].min(c[i]);
            best_abi[i] = best_abi[i].min(a[i]);
        }
    }
    println!("\ninterleaved, best batch (ns per call):      core      abi   overhead");
    for (i, name) in ["mass_matrix", "forward_dynamics", "controller_torque (LQR)"].iter().enumerate() {
        println!("  {name:<40} {:8.1} {:8.1} {:+9.1} %", best_core[i], best_abi[i], 100.0 * (best_abi[i] / best_core[i] - 1.0));
    }
    unsafe {
        fbrms_controller_free(ctrl);
        fbrms_model_free(handle);
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    targets = abi_overhead
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    // `cargo test --benches` runs this binary with `--bench` absent: skip the long report then.
    if std::env::args().any(|a| a == "--bench") {
        interleaved_overhead();
    }
}
