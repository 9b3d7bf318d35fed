//! The FMU layer's cost: one `fmi2DoStep` of 1 ms (one RK4 step, LQR) through the C
//! signature beside the native `Simulation::step`, on the same 1000 consecutive states of
//! the scenario from t = 10 s; and the whole 100 s run both ways. The overhead ratio is
//! printed at the end (target: under 10 %).
//!
//! Then the split pair against the closed loop in the same Gauss-Seidel master (through the
//! C signatures, reading the state every step in both): per simulated second, controller
//! and plant FMUs (get the plant's state, set it on the controller, step it, get its
//! torque, set it on the plant, step it) against the closed-loop FMU (step, get the state).
//! The ratio is printed (target: under 2).
//!
//! ```text
//! cargo bench --bench fmu                   # everything
//! cargo bench --bench fmu -- "split pair"   # the pair's criterion group (its ratio is printed anyway)
//! ```
//!
//! Model Exchange: one `fmi2SetContinuousStates` + `fmi2GetDerivatives` (what a solver pays
//! per evaluation: a new state each time) against one RK4 stage of the native plant
//! (`forward_dynamics` at the same states, the stage's vector sums left out), for the planar
//! plant and spatial7's, best of alternating blocks; the ratio is printed (target: at most
//! 1.3). `FBRMS_BENCH_RUN=derivatives` runs this part alone.
//!
//! Timings on a shared machine are noisy; instruction counts are not. With
//! `FBRMS_BENCH_RUN=native` (or `adapted`: the FMU's simulation type stepped natively,
//! `fmu`, `closed_master` or `pair_master`) the bench binary makes one 100 s LQR run that
//! way and exits, for `perf stat -e instructions:u target/release/deps/fmu-*`.

use std::ffi::CString;
use std::hint::black_box;
use std::ptr::null_mut;
use std::time::{Duration, Instant};

use criterion::{criterion_group, Criterion};
use fbrms::fmi::adapter::closed_loop::ClosedLoopRun;
use fbrms::multibody::planar;
use fbrms::fmi::adapter::FmuParams;
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{CallbackFunctions, Fmi2Component, Fmi2FmuState, FMI2_CO_SIMULATION, FMI2_MODEL_EXCHANGE};
use fbrms::sim::scenario;
use fbrms::{Law, RunParams};

const STEPS: u64 = 1000;
const START: f64 = 10.0;
const DT: f64 = 1e-3;

/// The default FMU of `kind` (found by its GUID), initialized at t = 0, LQR where it has a law.
fn instantiate_kind(kind: Kind) -> Fmi2Component {
    let interface = Interface::default_of(kind);
    let callbacks = CallbackFunctions { logger: None, allocate_memory: None, free_memory: None, step_finished: None, component_environment: null_mut() };
    let g = CString::new(interface.guid()).unwrap();
    let c = unsafe { fmi2Instantiate(c"bench".as_ptr(), FMI2_CO_SIMULATION, g.as_ptr(), c"file:///tmp".as_ptr(), &callbacks, 0, 0) };
    assert!(!c.is_null());
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(c), 0);
    if let Some(law) = interface.by_name("controller") {
        assert_eq!(unsafe { fmi2SetInteger(c, &law.value_reference, 1, &Law::Lqr.code()) }, 0);
    }
    assert_eq!(fmi2ExitInitializationMode(c), 0);
    c
}

fn instantiate() -> Fmi2Component {
    instantiate_kind(Kind::ClosedLoop)
}

/// The value references of `names` in the default FMU of `kind`.
fn refs(kind: Kind, names: &[String]) -> Vec<u32> {
    let interface = Interface::default_of(kind);
    names.iter().map(|n| interface.by_name(n).unwrap_or_else(|| panic!("{kind:?} has no {n}")).value_reference).collect()
}

/// The state outputs the master reads every step (the plant's, which the controller takes).
fn state_names() -> Vec<String> {
    ["q_b", "q_m", "qd_b", "qd_m"].iter().flat_map(|q| (1..=3).map(move |i| format!("{q}[{i}]"))).collect()
}

/// One Gauss-Seidel master step of a set-up, through the C signatures.
trait MasterStep {
    fn step(&mut self, k: u64);
    fn components(&self) -> Vec<Fmi2Component>;
}

/// The closed loop alone: step, then read the state (as the pair's master does).
struct ClosedLoopMaster {
    c: Fmi2Component,
    state: Vec<u32>,
    values: Vec<f64>,
}

impl ClosedLoopMaster {
    fn new() -> Self {
        let state = refs(Kind::ClosedLoop, &state_names());
        ClosedLoopMaster { c: instantiate(), values: vec![0.0; state.len()], state }
    }
}

impl MasterStep for ClosedLoopMaster {
    fn step(&mut self, k: u64) {
        let t = k as f64 * DT;
        assert_eq!(fmi2DoStep(self.c, t, (k + 1) as f64 * DT - t, 1), 0);
        assert_eq!(unsafe { fmi2GetReal(self.c, self.state.as_ptr(), self.state.len(), self.values.as_mut_ptr()) }, 0);
    }

    fn components(&self) -> Vec<Fmi2Component> {
        vec![self.c]
    }
}

/// Controller and plant: the plant's state to the controller, its step, its torque to the
/// plant, the plant's step.
struct PairMaster {
    controller: Fmi2Component,
    plant: Fmi2Component,
    state_out: Vec<u32>,
    state_in: Vec<u32>,
    tau_out: Vec<u32>,
    tau_in: Vec<u32>,
    state: Vec<f64>,
    tau: Vec<f64>,
}

impl PairMaster {
    fn new() -> Self {
        let torques: Vec<String> = (1..=3).map(|i| format!("tau[{i}]")).collect();
        let (state_out, state_in) = (refs(Kind::Plant, &state_names()), refs(Kind::Controller, &state_names()));
        PairMaster {
            controller: instantiate_kind(Kind::Controller),
            plant: instantiate_kind(Kind::Plant),
            state: vec![0.0; state_out.len()],
            tau: vec![0.0; torques.len()],
            state_out,
            state_in,
            tau_out: refs(Kind::Controller, &torques),
            tau_in: refs(Kind::Plant, &torques),
        }
    }
}

impl MasterStep for PairMaster {
    fn step(&mut self, k: u64) {
        let (t, h) = (k as f64 * DT, (k + 1) as f64 * DT - k as f64 * DT);
        unsafe {
            assert_eq!(fmi2GetReal(self.plant, self.state_out.as_ptr(), self.state_out.len(), self.state.as_mut_ptr()), 0);
            assert_eq!(fmi2SetReal(self.controller, self.state_in.as_ptr(), self.state_in.len(), self.state.as_ptr()), 0);
            assert_eq!(fmi2DoStep(self.controller, t, h, 1), 0);
            assert_eq!(fmi2GetReal(self.controller, self.tau_out.as_ptr(), self.tau_out.len(), self.tau.as_mut_ptr()), 0);
            assert_eq!(fmi2SetReal(self.plant, self.tau_in.as_ptr(), self.tau_in.len(), self.tau.as_ptr()), 0);
        }
        assert_eq!(fmi2DoStep(self.plant, t, h, 1), 0);
    }

    fn components(&self) -> Vec<Fmi2Component> {
        vec![self.controller, self.plant]
    }
}

/// A set-up brought to `k0` steps, with its FMU states saved there so blocks can restart.
struct Prepared<M: MasterStep> {
    master: M,
    saved: Vec<Fmi2FmuState>,
}

impl<M: MasterStep> Prepared<M> {
    fn new(mut master: M, k0: u64) -> Self {
        for k in 0..k0 {
            master.step(k);
        }
        let saved = master
            .components()
            .iter()
            .map(|c| {
                let mut s: Fmi2FmuState = null_mut();
                assert_eq!(unsafe { fmi2GetFMUstate(*c, &mut s) }, 0);
                s
            })
            .collect();
        Prepared { master, saved }
    }

    /// Restores the saved states and times `steps` master steps from `k0`.
    fn block(&mut self, k0: u64, steps: u64) -> Duration {
        for (c, s) in self.master.components().iter().zip(&self.saved) {
            assert_eq!(unsafe { fmi2SetFMUstate(*c, *s) }, 0);
        }
        let t = Instant::now();
        for k in k0..k0 + steps {
            self.master.step(k);
        }
        t.elapsed()
    }

    fn free(mut self) {
        for (c, s) in self.master.components().iter().zip(self.saved.iter_mut()) {
            unsafe {
                fmi2FreeFMUstate(*c, s);
                fmi2FreeInstance(*c);
            }
        }
    }
}

/// Criterion's view of one simulated second of each set-up, then the best of many
/// alternating blocks, robust to a loaded machine; returns (closed loop, pair) ns per step.
fn split_pair(c: &mut Criterion) -> (f64, f64) {
    let k0 = (START / DT).round() as u64;
    let mut closed = Prepared::new(ClosedLoopMaster::new(), k0);
    let mut pair = Prepared::new(PairMaster::new(), k0);
    let mut group = c.benchmark_group("split pair: one simulated second (1000 Gauss-Seidel steps of 1 ms from t = 10 s), LQR");
    group.sample_size(10);
    group.bench_function("closed loop FMU", |b| b.iter_custom(|iters| (0..iters).map(|_| closed.block(k0, STEPS)).sum()));
    group.bench_function("controller + plant FMUs", |b| b.iter_custom(|iters| (0..iters).map(|_| pair.block(k0, STEPS)).sum()));
    group.finish();
    let (mut closed_ns, mut pair_ns) = (f64::INFINITY, f64::INFINITY);
    let per_step = |d: Duration| d.as_nanos() as f64 / STEPS as f64;
    // Which goes first alternates, so neither always runs in the other's wake.
    for i in 0..60 {
        if i % 2 == 0 {
            closed_ns = closed_ns.min(per_step(closed.block(k0, STEPS)));
            pair_ns = pair_ns.min(per_step(pair.block(k0, STEPS)));
        } else {
            pair_ns = pair_ns.min(per_step(pair.block(k0, STEPS)));
            closed_ns = closed_ns.min(per_step(closed.block(k0, STEPS)));
        }
    }
    closed.free();
    pair.free();
    (closed_ns, pair_ns)
}

/// Steps the FMU from `k0` to `k1` (1 ms steps at `t = k dt`, as a master computes them).
fn fmu_steps(c: Fmi2Component, k0: u64, k1: u64) {
    for k in k0..k1 {
        let t = k as f64 * DT;
        assert_eq!(fmi2DoStep(c, t, (k + 1) as f64 * DT - t, 1), 0);
    }
}

fn per_step(c: &mut Criterion) {
    let params = RunParams::default();
    let mut native = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
    native.run_until(START, |_| {}).unwrap();
    let fmu = instantiate();
    let k0 = (START / DT).round() as u64;
    fmu_steps(fmu, 0, k0);
    let mut saved: Fmi2FmuState = null_mut();
    assert_eq!(unsafe { fmi2GetFMUstate(fmu, &mut saved) }, 0);

    let mut group = c.benchmark_group("one 1 ms step, LQR");
    group.measurement_time(Duration::from_secs(10));
    group.bench_function("native Simulation::step", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters.div_ceil(STEPS) {
                let mut sim = native.clone();
                let t = Instant::now();
                for _ in 0..STEPS {
                    sim.step().unwrap();
                }
                total += t.elapsed();
                black_box(sim.state());
            }
            total.mul_f64(iters as f64 / (iters.div_ceil(STEPS) * STEPS) as f64)
        })
    });
    group.bench_function("fmi2DoStep", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters.div_ceil(STEPS) {
                assert_eq!(unsafe { fmi2SetFMUstate(fmu, saved) }, 0);
                let t = Instant::now();
                fmu_steps(fmu, k0, k0 + STEPS);
                total += t.elapsed();
            }
            total.mul_f64(iters as f64 / (iters.div_ceil(STEPS) * STEPS) as f64)
        })
    });
    group.finish();

    // Alternating blocks from the same state, best of many: robust to a loaded machine.
    // The adapter's own simulation type, stepped natively, separates the cost of the
    // reference enum from the cost of the FMI layer.
    let mut adapted = ClosedLoopRun::<fbrms::multibody::planar::Model<3>, 3, 2, 3>::start(&FmuParams::default(), &Interface::default_of(Kind::ClosedLoop).signals, 0.0, None).unwrap().sim;
    adapted.run_until(START, |_| {}).unwrap();
    let (mut native_ns, mut adapted_ns, mut fmu_ns) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for _ in 0..200 {
        let mut sim = adapted.clone();
        let t = Instant::now();
        for _ in 0..STEPS {
            sim.step().unwrap();
        }
        adapted_ns = adapted_ns.min(t.elapsed().as_nanos() as f64 / STEPS as f64);
        black_box(sim.state());
        let mut sim = native.clone();
        let t = Instant::now();
        for _ in 0..STEPS {
            sim.step().unwrap();
        }
        native_ns = native_ns.min(t.elapsed().as_nanos() as f64 / STEPS as f64);
        black_box(sim.state());
        assert_eq!(unsafe { fmi2SetFMUstate(fmu, saved) }, 0);
        let t = Instant::now();
        fmu_steps(fmu, k0, k0 + STEPS);
        fmu_ns = fmu_ns.min(t.elapsed().as_nanos() as f64 / STEPS as f64);
    }
    unsafe {
        fmi2FreeFMUstate(fmu, &mut saved);
        fmi2FreeInstance(fmu);
    }
    println!("\nper 1 ms LQR step (best of 200 alternating blocks of 1000 steps from t = 10 s): native {native_ns:.0} ns, native PlanarSimulation<3, Reference> {adapted_ns:.0} ns, fmi2DoStep {fmu_ns:.0} ns: FMU overhead {:+.1} % over the native step, {:+.1} % over the same simulation type", 100.0 * (fmu_ns / native_ns - 1.0), 100.0 * (fmu_ns / adapted_ns - 1.0));
}

fn whole_run(c: &mut Criterion) {
    let params = RunParams::default();
    let mut group = c.benchmark_group("100 s LQR run");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));
    group.bench_function("native run_until", |b| {
        b.iter(|| {
            let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
            sim.run_until(100.0, |_| {}).unwrap();
            black_box(sim.metrics())
        })
    });
    group.bench_function("fmi2DoStep x 100000", |b| {
        b.iter(|| {
            let fmu = instantiate();
            fmu_steps(fmu, 0, 100_000);
            unsafe { fmi2FreeInstance(fmu) };
        })
    });
    group.finish();
}

/// The best of six alternating 100 s runs each way: on a shared machine, alternating
/// keeps both sides under the same load, and the minimum is the least disturbed.
fn alternating_whole_runs() -> (f64, f64) {
    let params = RunParams::default();
    let (mut native, mut fmu) = (f64::INFINITY, f64::INFINITY);
    let run_native = || {
        let t = Instant::now();
        let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
        sim.run_until(100.0, |_| {}).unwrap();
        black_box(sim.metrics());
        t.elapsed().as_secs_f64()
    };
    let run_fmu = || {
        let t = Instant::now();
        let c = instantiate();
        fmu_steps(c, 0, 100_000);
        unsafe { fmi2FreeInstance(c) };
        t.elapsed().as_secs_f64()
    };
    // Which goes first alternates too, so neither always runs in the other's wake.
    for i in 0..6 {
        if i % 2 == 0 {
            native = native.min(run_native());
            fmu = fmu.min(run_fmu());
        } else {
            fmu = fmu.min(run_fmu());
            native = native.min(run_native());
        }
    }
    (native, fmu)
}

/// A plant Model Exchange instance for `run`, in continuous-time mode, its resources in a
/// scratch directory.
fn me_plant(run: &fbrms::params::AnyRunParams) -> Fmi2Component {
    let interface = Interface::new(Kind::Plant, run).unwrap();
    let dir = std::env::temp_dir().join(format!("fbrms-bench-me-{}-{}", std::process::id(), run.arm_joints())).join("resources");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(fbrms::fmi::resources::RESOURCE_FILE), fbrms::fmi::resources::ResourceFile::new(Kind::Plant, run.clone()).to_json()).unwrap();
    let location = CString::new(format!("file://{}", dir.display())).unwrap();
    let callbacks = CallbackFunctions { logger: None, allocate_memory: None, free_memory: None, step_finished: None, component_environment: null_mut() };
    let g = CString::new(interface.guid()).unwrap();
    let c = unsafe { fmi2Instantiate(c"bench-me".as_ptr(), FMI2_MODEL_EXCHANGE, g.as_ptr(), location.as_ptr(), &callbacks, 0, 0) };
    assert!(!c.is_null());
    assert_eq!(fmi2EnterInitializationMode(c), 0);
    assert_eq!(fmi2ExitInitializationMode(c), 0);
    assert_eq!(fmi2EnterContinuousTimeMode(c), 0);
    c
}

/// ns per evaluation (best of 200 alternating blocks of 1000 states): the native RK4 stage
/// and the FMU's, on the same states near the start posture under a torque.
fn derivative_cost<M: fbrms::fmi::adapter::FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(c: &mut Criterion, label: &str, run: fbrms::params::AnyRunParams) -> (f64, f64) {
    use fbrms::multibody::{forward_dynamics, Coordinates, DataOf, MountFrame, State};
    let native_run = M::run_params(run.clone()).unwrap();
    let model = M::from_params(&native_run.system).unwrap();
    let mut data = DataOf::<M, NB, NT, NM>::new();
    let fmu = me_plant(&run);
    let n = 2 * (NB + NM);
    let mut x0 = vec![0.0; n];
    assert_eq!(unsafe { fmi2GetContinuousStates(fmu, x0.as_mut_ptr(), n) }, 0);
    let tau = nalgebra::SVector::<f64, NM>::from_element(1.0);
    let torque: Vec<u32> = (1..=NM).map(|i| Interface::new(Kind::Plant, &run).unwrap().by_name(&format!("tau[{i}]")).unwrap().value_reference).collect();
    assert_eq!(unsafe { fmi2SetReal(fmu, torque.as_ptr(), NM, tau.as_slice().as_ptr()) }, 0);
    let (force, mount) = (nalgebra::SVector::<f64, NB>::zeros(), <M::Mount as MountFrame<NB>>::FIXED);
    // Deterministic small perturbations of the start state.
    let flats: Vec<Vec<f64>> = (0..STEPS).map(|k| x0.iter().enumerate().map(|(i, v)| v + 1e-3 * (((k as usize * 7 + i * 13) % 17) as f64 - 8.0) / 8.0).collect()).collect();
    let states: Vec<State<NB, NM>> = flats
        .iter()
        .map(|x| {
            let part = |v: &[f64]| Coordinates { base: nalgebra::SVector::from_column_slice(&v[..NB]), arm: nalgebra::SVector::from_column_slice(&v[NB..NB + NM]) };
            State { q: part(&x[..NB + NM]), qd: part(&x[NB + NM..]) }
        })
        .collect();
    let mut dx = vec![0.0; n];
    let native_block = |data: &mut DataOf<M, NB, NT, NM>| {
        for s in &states {
            black_box(forward_dynamics(&model, data, black_box(s), &tau, &force, &mount).unwrap());
        }
    };
    let fmu_block = |dx: &mut [f64]| {
        for x in &flats {
            assert_eq!(unsafe { fmi2SetContinuousStates(fmu, x.as_ptr(), n) }, 0);
            assert_eq!(unsafe { fmi2GetDerivatives(fmu, dx.as_mut_ptr(), n) }, 0);
            black_box(&dx);
        }
    };
    let mut group = c.benchmark_group(format!("one derivative evaluation, {label} plant"));
    group.measurement_time(Duration::from_secs(5));
    group.bench_function("native RK4 stage (forward_dynamics)", |b| b.iter(|| native_block(&mut data)));
    group.bench_function("fmi2SetContinuousStates + fmi2GetDerivatives", |b| b.iter(|| fmu_block(&mut dx)));
    group.finish();
    let (mut native_ns, mut fmu_ns) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..200 {
        let t = Instant::now();
        native_block(&mut data);
        native_ns = native_ns.min(t.elapsed().as_nanos() as f64 / STEPS as f64);
        let t = Instant::now();
        fmu_block(&mut dx);
        fmu_ns = fmu_ns.min(t.elapsed().as_nanos() as f64 / STEPS as f64);
    }
    // One directional derivative of every der(..) along every state and input at once (a
    // new state each time, so it evaluates the accelerations too), against one derivative
    // evaluation at the same states.
    let interface = Interface::new(Kind::Plant, &run).unwrap();
    let der: Vec<u32> = interface.variables.iter().filter(|v| v.derivative_of.is_some()).map(|v| v.value_reference).collect();
    let knowns: Vec<u32> = interface.variables.iter().filter_map(|v| v.derivative_of).chain(interface.variables.iter().filter(|v| v.causality == fbrms::fmi::variables::Causality::Input).map(|v| v.value_reference)).collect();
    let seed: Vec<f64> = (0..knowns.len()).map(|i| (((i * 5) % 11) as f64 - 5.0) / 5.0).collect();
    let mut tangent = vec![0.0; n];
    let directional_block = |tangent: &mut [f64]| {
        for x in &flats {
            assert_eq!(unsafe { fmi2SetContinuousStates(fmu, x.as_ptr(), n) }, 0);
            assert_eq!(unsafe { fmi2GetDirectionalDerivative(fmu, der.as_ptr(), n, knowns.as_ptr(), knowns.len(), seed.as_ptr(), tangent.as_mut_ptr()) }, 0);
            black_box(&tangent);
        }
    };
    let mut directional_ns = f64::INFINITY;
    let mut derivative_ns = f64::INFINITY;
    for _ in 0..200 {
        let t = Instant::now();
        fmu_block(&mut dx);
        derivative_ns = derivative_ns.min(t.elapsed().as_nanos() as f64 / STEPS as f64);
        let t = Instant::now();
        directional_block(&mut tangent);
        directional_ns = directional_ns.min(t.elapsed().as_nanos() as f64 / STEPS as f64);
    }
    unsafe { fmi2FreeInstance(fmu) };
    println!("\none derivative evaluation, {label} plant (best of 200 alternating blocks of {STEPS} states): native RK4 stage {native_ns:.0} ns, fmi2SetContinuousStates + fmi2GetDerivatives {fmu_ns:.0} ns: ratio {:.2} (target <= 1.3)", fmu_ns / native_ns);
    println!(
        "one directional derivative, {label} plant (every der(..) along all {} states and inputs; best of 200 alternating blocks of {STEPS} states): fmi2SetContinuousStates + fmi2GetDirectionalDerivative {directional_ns:.0} ns, fmi2SetContinuousStates + fmi2GetDerivatives {derivative_ns:.0} ns: ratio {:.2} (target <= 3)",
        knowns.len(),
        directional_ns / derivative_ns
    );
    (native_ns, fmu_ns)
}

fn derivatives(c: &mut Criterion) {
    derivative_cost::<planar::Model<3>, 3, 2, 3>(c, "planar", RunParams::default().into());
    derivative_cost::<fbrms::multibody::spatial::Model<3, 7>, 6, 3, 7>(c, "spatial7", fbrms::params::spatial::spatial7_run().into());
}

fn benches(c: &mut Criterion) {
    derivatives(c);
    let (closed_ns, pair_ns) = split_pair(c);
    per_step(c);
    whole_run(c);
    let (native_run, fmu_run) = alternating_whole_runs();
    println!("100 s LQR run (best of 6, alternating): native {:.3} s, 100000 x fmi2DoStep {:.3} s, FMU overhead {:+.1} %", native_run, fmu_run, 100.0 * (fmu_run / native_run - 1.0));
    println!(
        "one simulated second in a Gauss-Seidel master, LQR (best of 60 alternating blocks of 1000 steps from t = 10 s): closed-loop FMU {:.3} ms, controller + plant FMUs {:.3} ms: ratio {:.2}",
        closed_ns * 1e-3,
        pair_ns * 1e-3,
        pair_ns / closed_ns
    );
}

fn one_run(kind: &str) {
    match kind {
        "derivatives" => derivatives(&mut Criterion::default()),
        "native" => {
            let params = RunParams::default();
            let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
            sim.run_until(100.0, |_| {}).unwrap();
            black_box(sim.metrics());
        }
        "adapted" => {
            let mut sim = ClosedLoopRun::<fbrms::multibody::planar::Model<3>, 3, 2, 3>::start(&FmuParams::default(), &Interface::default_of(Kind::ClosedLoop).signals, 0.0, None).unwrap().sim;
            sim.run_until(100.0, |_| {}).unwrap();
            black_box(sim.metrics());
        }
        "fmu" => {
            let c = instantiate();
            fmu_steps(c, 0, 100_000);
            unsafe { fmi2FreeInstance(c) };
        }
        "closed_master" => Prepared::new(ClosedLoopMaster::new(), 100_000).free(),
        "pair_master" => Prepared::new(PairMaster::new(), 100_000).free(),
        other => panic!("FBRMS_BENCH_RUN must be derivatives, native, adapted, fmu, closed_master or pair_master, got {other}"),
    }
}

criterion_group!(fmu_benches, benches);

fn main() {
    if let Ok(kind) = std::env::var("FBRMS_BENCH_RUN") {
        one_run(&kind);
        return;
    }
    fmu_benches();
    Criterion::default().configure_from_args().final_summary();
}
