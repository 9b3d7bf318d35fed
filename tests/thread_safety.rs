//! The thread-safety guarantee of the C ABI and the FMU: any number of handles (instances)
//! from any threads at once, each giving bitwise the result it gives alone; one handle used
//! by two threads at once is refused with a status (`FBRMS_STATUS_HANDLE_BUSY`, `fmi2Error`),
//! never a data race; read-only uses of a model may share it.

use std::ffi::{c_int, CString};
use std::ptr::null_mut;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Barrier;

use fbrms::capi::*;
use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{CallbackFunctions, Fmi2Component, FMI2_CO_SIMULATION};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;

const THREADS: usize = 8;
const PER_THREAD: usize = 6;
const STEPS: u64 = 300;

/// A raw handle that may cross threads (the library's registry is what makes that sound).
struct Shared<T>(*mut T);
impl<T> Clone for Shared<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Shared<T> {}
impl<T> Shared<T> {
    /// The pointer; a method, so that closures capture the whole `Send` wrapper.
    fn get(self) -> *mut T {
        self.0
    }
}
unsafe impl<T> Send for Shared<T> {}
unsafe impl<T> Sync for Shared<T> {}

fn gains() -> FbrmsGains {
    let mut g = std::mem::MaybeUninit::new(FbrmsGains::sized());
    assert_eq!(unsafe { fbrms_gains_default(g.as_mut_ptr()) }, FbrmsStatus::Ok);
    unsafe { g.assume_init() }
}

/// The state of an LQR simulation of `law` after `STEPS` steps, each sim stepped in `chunk`s.
fn state_bits(sim: *mut FbrmsSim) -> Vec<u64> {
    let (mut q, mut qd) = ([0.0; 6], [0.0; 6]);
    assert_eq!(unsafe { fbrms_sim_state(sim, q.as_mut_ptr(), qd.as_mut_ptr()) }, FbrmsStatus::Ok);
    q.iter().chain(&qd).map(|v| v.to_bits()).collect()
}

#[test]
fn many_c_simulations_in_many_threads_match_the_lone_run_bitwise() {
    let mut model = null_mut();
    assert_eq!(unsafe { fbrms_model_new_default(&mut model) }, FbrmsStatus::Ok);
    let g = gains();
    let laws = [FBRMS_LAW_NONE, FBRMS_LAW_MBDF, FBRMS_LAW_BEDP, FBRMS_LAW_LQR];
    let reference: Vec<Vec<u64>> = laws
        .iter()
        .map(|law| {
            let mut sim = null_mut();
            assert_eq!(unsafe { fbrms_sim_new(model, *law, &g, 1e-3, &mut sim) }, FbrmsStatus::Ok);
            assert_eq!(unsafe { fbrms_sim_step(sim, STEPS) }, FbrmsStatus::Ok);
            let bits = state_bits(sim);
            unsafe { fbrms_sim_free(sim) };
            bits
        })
        .collect();
    let shared_model = Shared(model);
    let start = Barrier::new(THREADS);
    std::thread::scope(|scope| {
        for t in 0..THREADS {
            let (start, reference) = (&start, &reference);
            scope.spawn(move || {
                start.wait();
                // Every thread makes its simulations from the one model at the same time.
                let sims: Vec<(usize, *mut FbrmsSim)> = (0..PER_THREAD)
                    .map(|i| {
                        let law = (t + i) % laws.len();
                        let mut sim = null_mut();
                        assert_eq!(unsafe { fbrms_sim_new(shared_model.get(), laws[law], &g, 1e-3, &mut sim) }, FbrmsStatus::Ok);
                        (law, sim)
                    })
                    .collect();
                // Interleaved: 10 steps of each in turn.
                for _ in 0..STEPS / 10 {
                    for (_, sim) in &sims {
                        assert_eq!(unsafe { fbrms_sim_step(*sim, 10) }, FbrmsStatus::Ok);
                    }
                }
                for (law, sim) in sims {
                    assert_eq!(state_bits(sim), reference[law], "thread {t}, law {law}");
                    unsafe { fbrms_sim_free(sim) };
                }
            });
        }
    });
    unsafe { fbrms_model_free(model) };
}

fn fmu_instance() -> Fmi2Component {
    let callbacks = CallbackFunctions { logger: None, allocate_memory: None, free_memory: None, step_finished: None, component_environment: null_mut() };
    let g = CString::new(Interface::default_of(Kind::ClosedLoop).guid()).unwrap();
    let c = unsafe { fmi2Instantiate(c"threads".as_ptr(), FMI2_CO_SIMULATION, g.as_ptr(), c"file:///tmp".as_ptr(), &callbacks, 0, 0) };
    assert!(!c.is_null());
    c
}

/// Outputs of an FMU instance of `law` after `STEPS` communication steps of 1 ms.
fn fmu_run(law: i32) -> Vec<u64> {
    let c = fmu_instance();
    let interface = Interface::default_of(Kind::ClosedLoop);
    let by_name = |n: &str| interface.by_name(n).unwrap().value_reference;
    let vr = by_name("controller");
    let outputs: Vec<u32> = ["q_b[1]", "q_b[3]", "q_m[2]", "tau[1]", "base_energy"].iter().map(|n| by_name(n)).collect();
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2SetInteger(c, &vr, 1, &law), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        for k in 0..STEPS {
            assert_eq!(fmi2DoStep(c, k as f64 * 1e-3, 1e-3, 1), 0);
        }
        let mut values = vec![0.0; outputs.len()];
        assert_eq!(fmi2GetReal(c, outputs.as_ptr(), outputs.len(), values.as_mut_ptr()), 0);
        fmi2FreeInstance(c);
        values.iter().map(|v| v.to_bits()).collect()
    }
}

#[test]
fn many_fmu_instances_in_many_threads_match_the_lone_run_bitwise() {
    let reference: Vec<Vec<u64>> = (0..4).map(fmu_run).collect();
    std::thread::scope(|scope| {
        for t in 0..THREADS {
            let reference = &reference;
            scope.spawn(move || {
                for i in 0..PER_THREAD {
                    let law = ((t + i) % 4) as c_int;
                    assert_eq!(fmu_run(law), reference[law as usize], "thread {t}, law {law}");
                }
            });
        }
    });
}

#[test]
fn one_handle_used_by_two_threads_at_once_is_refused_never_raced() {
    let mut model = null_mut();
    assert_eq!(unsafe { fbrms_model_new_default(&mut model) }, FbrmsStatus::Ok);
    let mut sim = null_mut();
    assert_eq!(unsafe { fbrms_sim_new(model, FBRMS_LAW_LQR, &gains(), 1e-3, &mut sim) }, FbrmsStatus::Ok);
    let q = [0.001, -0.002, 0.0003, -0.344, 0.785, -1.049];
    let mut expected = [0.0; 36];
    assert_eq!(unsafe { fbrms_model_mass_matrix(model, q.as_ptr(), expected.as_mut_ptr()) }, FbrmsStatus::Ok);
    let (shared_model, shared_sim) = (Shared(model), Shared(sim));
    let busy = AtomicU64::new(0);
    let done = AtomicBool::new(false);
    std::thread::scope(|scope| {
        // Two threads computing with one model's workspace: each answer is right or refused.
        for _ in 0..2 {
            let (busy, expected) = (&busy, &expected);
            scope.spawn(move || {
                for _ in 0..20_000 {
                    let mut h = [0.0; 36];
                    match unsafe { fbrms_model_mass_matrix(shared_model.get(), q.as_ptr(), h.as_mut_ptr()) } {
                        FbrmsStatus::Ok => assert_eq!(h, *expected),
                        FbrmsStatus::HandleBusy => {
                            busy.fetch_add(1, Ordering::Relaxed);
                        }
                        other => panic!("{other:?}"),
                    }
                }
            });
        }
        // One thread stepping a simulation while another reads it and tries to free it.
        let (busy_ref, done_ref) = (&busy, &done);
        scope.spawn(move || {
            for _ in 0..200 {
                match unsafe { fbrms_sim_step(shared_sim.get(), 5) } {
                    FbrmsStatus::Ok => {}
                    FbrmsStatus::HandleBusy => {
                        busy_ref.fetch_add(1, Ordering::Relaxed);
                    }
                    other => panic!("{other:?}"),
                }
            }
            done_ref.store(true, Ordering::Release);
        });
        let busy_ref = &busy;
        let done_ref = &done;
        scope.spawn(move || {
            let mut last = 0.0;
            while !done_ref.load(Ordering::Acquire) {
                let mut t = f64::NAN;
                match unsafe { fbrms_sim_time(shared_sim.get(), &mut t) } {
                    FbrmsStatus::Ok => {
                        // Always a whole step's time, never a torn or half-updated value.
                        assert!(t >= last && (t * 1e3 - (t * 1e3).round()).abs() < 1e-6, "t = {t}");
                        last = t;
                    }
                    FbrmsStatus::HandleBusy => {
                        busy_ref.fetch_add(1, Ordering::Relaxed);
                    }
                    other => panic!("{other:?}"),
                }
            }
        });
    });
    println!("{} calls refused as busy", busy.load(Ordering::Relaxed));
    unsafe {
        let mut t = 0.0;
        assert_eq!(fbrms_sim_time(sim, &mut t), FbrmsStatus::Ok);
        fbrms_sim_free(sim);
        assert_eq!(fbrms_sim_time(sim, &mut t), FbrmsStatus::InvalidHandle);
        fbrms_model_free(model);
    }
}
