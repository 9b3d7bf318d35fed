//! Cost of starting a run, the Monte Carlo user's loop: `fmi2Reset`, set the law,
//! `fmi2EnterInitializationMode`, then the timed `fmi2ExitInitializationMode` (which builds
//! the closed loop: model, reach check, controller, first evaluation); and the same for the
//! C ABI's `fbrms_sim_new`. Target: under 50 us per initialisation.
//!
//! ```text
//! cargo bench --bench init -- --warm-up-time 1 --measurement-time 3
//! ```
//!
//! Only exported C functions are called (and the GUID), so the same file, with the GUID
//! taken as that tree did, builds against an older tree and gives the before/after ratio.

use std::ffi::CString;
use std::hint::black_box;
use std::ptr::null_mut;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use fbrms::capi::*;
use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{CallbackFunctions, Fmi2Component, FMI2_CO_SIMULATION};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::Law;

fn instantiate() -> Fmi2Component {
    instantiate_at(Interface::default_of(Kind::ClosedLoop).guid(), "file:///tmp")
}

fn instantiate_at(guid: &str, location: &str) -> Fmi2Component {
    let callbacks = CallbackFunctions { logger: None, allocate_memory: None, free_memory: None, step_finished: None, component_environment: null_mut() };
    let g = CString::new(guid).unwrap();
    let l = CString::new(location).unwrap();
    let c = unsafe { fmi2Instantiate(c"bench".as_ptr(), FMI2_CO_SIMULATION, g.as_ptr(), l.as_ptr(), &callbacks, 0, 0) };
    assert!(!c.is_null());
    c
}

/// The spatial7 closed-loop FMU: its resources written to a scratch folder.
fn instantiate_spatial7() -> Fmi2Component {
    let run = fbrms::params::spatial::spatial7_run();
    let dir = std::env::temp_dir().join("fbrms-bench-init-spatial7").join("resources");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(fbrms::fmi::resources::RESOURCE_FILE), fbrms::fmi::resources::ResourceFile::new(Kind::ClosedLoop, run.clone()).to_json()).unwrap();
    instantiate_at(Interface::new(Kind::ClosedLoop, &run).unwrap().guid(), &format!("file://{}", dir.display()))
}

/// Resets `c` and brings it into initialization mode with law `law` (untimed).
fn prepare(c: Fmi2Component, law: Law) {
    // The law's value reference is the same in every closed-loop table (the first row).
    let vr = Interface::default_of(Kind::ClosedLoop).by_name("controller").unwrap().value_reference;
    unsafe {
        assert_eq!(fmi2Reset(c), 0);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 100.0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2SetInteger(c, &vr, 1, &law.code()), 0);
    }
}

fn fmu_init(c: &mut Criterion) {
    let fmu = instantiate();
    let mut group = c.benchmark_group("init");
    for law in [Law::None, Law::Lqr] {
        group.bench_function(format!("fmi2ExitInitializationMode/{}", law.name()), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    prepare(fmu, law);
                    let t = Instant::now();
                    let status = fmi2ExitInitializationMode(fmu);
                    total += t.elapsed();
                    assert_eq!(status, 0);
                }
                total
            })
        });
    }
    unsafe { fmi2FreeInstance(fmu) };
    // The spatial arm's (issue target: an LQR instance in under 100 us).
    let fmu = instantiate_spatial7();
    for law in [Law::None, Law::Lqr] {
        group.bench_function(format!("fmi2ExitInitializationMode/spatial7/{}", law.name()), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    prepare(fmu, law);
                    let t = Instant::now();
                    let status = fmi2ExitInitializationMode(fmu);
                    total += t.elapsed();
                    assert_eq!(status, 0);
                }
                total
            })
        });
    }
    unsafe { fmi2FreeInstance(fmu) };

    let mut model: *mut FbrmsModel = null_mut();
    let mut gains = std::mem::MaybeUninit::new(FbrmsGains::sized());
    unsafe {
        assert_eq!(fbrms_model_new_default(&mut model), FbrmsStatus::Ok);
        assert_eq!(fbrms_gains_default(gains.as_mut_ptr()), FbrmsStatus::Ok);
    }
    let gains = unsafe { gains.assume_init() };
    for (law, code) in [(Law::None, FBRMS_LAW_NONE), (Law::Lqr, FBRMS_LAW_LQR)] {
        group.bench_function(format!("fbrms_sim_new/{}", law.name()), |b| {
            b.iter(|| {
                let mut sim: *mut FbrmsSim = null_mut();
                assert_eq!(unsafe { fbrms_sim_new(model, code, &gains, 1e-3, &mut sim) }, FbrmsStatus::Ok);
                unsafe { fbrms_sim_free(black_box(sim)) };
            })
        });
    }
    unsafe { fbrms_model_free(model) };
    group.finish();
}

criterion_group!(benches, fmu_init);
criterion_main!(benches);
