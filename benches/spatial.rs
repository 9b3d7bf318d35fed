//! Speed of the spatial model on spatial7 (13 coordinates): everything the controller needs
//! (`compute_all_terms`), one forward-dynamics stage of the integrator
//! (`compute_dynamics_terms` and the solve), and the tangents a linearisation asks for
//! (all 2 x 13 unit directions, with their shared cache).
//!
//! ```text
//! cargo bench --bench spatial
//! ```

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use fbrms::multibody::spatial::tangent::{coordinate_tangent, rate_tangent, terms_tangent, TangentCache};
use fbrms::multibody::spatial::{self, accelerations_from_terms, compute_all_terms, compute_dynamics_terms, Coordinates, Data, Ground, Model, State, N_B};
use nalgebra::{SVector, Vector6};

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
            black_box(accelerations_from_terms(&model, &data, black_box(&s), &tau, &f_base, &Ground).unwrap())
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

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    targets = spatial7
}
criterion_main!(benches);
