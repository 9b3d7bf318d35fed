//! Property-based hostile input (issue 9): thousands of generated parameter files, C ABI
//! argument sets and FMU value sets. Every call must either succeed with finite outputs or
//! fail with a status and a clear message (one line, compact numbers, short); never panic
//! (a caught panic is `FBRMS_STATUS_PANIC` / `fmi2Fatal`, a failure here), abort or hang.
//!
//! Case counts: 3000 parameter files, 5000 C ABI argument sets, 2000 FMU value sets, 2000
//! edited URDF files (fixed seeds, so a run is reproducible; `PROPTEST_CASES` scales all four). The generators leave
//! out requests that are legal but merely long (a communication step of 1 s to 1e6 s, an
//! FMU step `dt` below 1e-4 s): those are bounded by `limits::MAX_STEPS`, not by this
//! test's patience. Everything else, absurd, out of range or malformed, is in.

use std::ffi::{c_int, CString};
use std::ptr::null_mut;

use fbrms::capi::*;
use fbrms::multibody::planar;
use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{Fmi2FmuState, Status};
use fbrms::fmi::kind::Kind;
use fbrms::sim::scenario;
use fbrms::{Law, RunParams, SystemParams};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use serde_json::Value;

#[path = "common/fmu.rs"]
mod fmu;

/// Cases of each property, scaled by `PROPTEST_CASES` / 1000 when it is set.
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse::<u32>().ok()).map_or(default, |c| (default as u64 * c as u64 / 1000).max(1) as u32)
}

fn runner(cases: u32, seed: u8) -> TestRunner {
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]))
}

/// A library message: one line, under 200 characters, numbers in `%g` form.
fn check_message(message: &str) -> Result<(), TestCaseError> {
    check_text(message, 200, 12)
}

/// An FMU log line: the function's name and context come first (under 300 characters), and
/// time points keep their exact digits (17 significant at most), never a number written out
/// in full.
fn check_log(message: &str) -> Result<(), TestCaseError> {
    check_text(message, 300, 17)
}

fn check_text(message: &str, max: usize, max_digits: usize) -> Result<(), TestCaseError> {
    prop_assert!(!message.is_empty(), "empty message");
    prop_assert!(!message.contains('\n'), "more than one line: {message}");
    prop_assert!(message.chars().count() < max, "{} characters: {message}", message.chars().count());
    for number in message.split(|c: char| !(c.is_ascii_digit() || c == '.')) {
        let significant = number.replace('.', "").trim_start_matches('0').len();
        prop_assert!(significant <= max_digits && number.len() <= 25, "a number printed in full: {message}");
    }
    prop_assert!(!message.contains("panic"), "a panic: {message}");
    Ok(())
}

/// Numbers a hostile caller would try: ordinary ones, edge magnitudes, and (when
/// `non_finite`) NaN and infinities.
fn number(non_finite: bool) -> BoxedStrategy<f64> {
    let edges = prop::sample::select(vec![0.0, -0.0, 1.0, -1.0, 5e-324, 1e-308, 1e-12, 1e-6, 1e6, 1e9, 1e12, 1e15, 1e200, -1e200, 1e308, -1e308, f64::MAX, f64::MIN]);
    let magnitudes = (any::<bool>(), -308i32..308).prop_map(|(negative, e)| if negative { -(10f64.powi(e)) } else { 10f64.powi(e) });
    let specials = prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
    if non_finite {
        prop_oneof![5 => -10.0..10.0f64, 2 => edges, 2 => magnitudes, 1 => specials].boxed()
    } else {
        prop_oneof![5 => -10.0..10.0f64, 2 => edges, 2 => magnitudes].boxed()
    }
}

// ------------------------------------------------------------------ parameter files

/// Edits a JSON document the way a careless or hostile user does.
#[derive(Debug, Clone)]
enum Edit {
    Number(f64),
    Kind(u8),
    UnknownKey,
    Remove,
    Resize(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        6 => number(false).prop_map(Edit::Number),
        2 => (0u8..6).prop_map(Edit::Kind),
        1 => Just(Edit::UnknownKey),
        1 => Just(Edit::Remove),
        1 => (0usize..9).prop_map(Edit::Resize),
    ]
}

/// Every node of a document, as paths.
fn paths(v: &Value, prefix: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    out.push(prefix.clone());
    match v {
        Value::Object(m) => {
            for (k, child) in m {
                prefix.push(Value::String(k.clone()));
                paths(child, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                prefix.push(Value::from(i));
                paths(child, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn node<'a>(root: &'a mut Value, path: &[Value]) -> Option<&'a mut Value> {
    path.iter().try_fold(root, |v, key| match key {
        Value::String(k) => v.get_mut(k.as_str()),
        Value::Number(i) => v.get_mut(i.as_u64()? as usize),
        _ => None,
    })
}

fn apply(root: &mut Value, path: &[Value], edit: &Edit) {
    let Some(target) = node(root, path) else { return };
    match edit {
        Edit::Number(x) => *target = serde_json::Number::from_f64(*x).map_or(Value::Null, Value::Number),
        Edit::Kind(k) => {
            *target = match k {
                0 => Value::String("12".into()),
                1 => Value::Bool(true),
                2 => Value::Null,
                3 => Value::Array(vec![]),
                4 => Value::Object(Default::default()),
                _ => serde_json::json!([1.0, 2.0, 3.0]),
            }
        }
        Edit::UnknownKey => {
            if let Value::Object(m) = target {
                m.insert("unexpected".into(), Value::from(1.0));
            } else {
                *target = serde_json::json!({"unexpected": 1});
            }
        }
        Edit::Remove => {
            if let (Some((last, parent_path)), true) = (path.split_last(), !path.is_empty()) {
                if let Some(parent) = node(root, parent_path) {
                    match (parent, last) {
                        (Value::Object(m), Value::String(k)) => {
                            m.remove(k);
                        }
                        (Value::Array(a), Value::Number(i)) => {
                            a.remove(i.as_u64().unwrap_or(0) as usize);
                        }
                        _ => {}
                    }
                }
            }
        }
        Edit::Resize(n) => {
            if let Value::Array(a) = target {
                let filler = a.first().cloned().unwrap_or(Value::from(1.0));
                a.resize(*n, filler);
            }
        }
    }
}

/// A parameter document: the defaults with up to four edits at random nodes (as an index
/// into the node list), then written as text.
fn edited_document(template: Value) -> impl Strategy<Value = String> {
    let mut all = Vec::new();
    paths(&template, &mut Vec::new(), &mut all);
    let count = all.len();
    prop::collection::vec((0..count, edit()), 0..5).prop_map(move |edits| {
        let mut doc = template.clone();
        for (i, e) in &edits {
            // Paths may go stale after an earlier edit: `apply` skips those.
            apply(&mut doc, &all[*i], e);
        }
        doc.to_string()
    })
}

#[test]
fn parameter_files_run_with_finite_results_or_are_refused_clearly() {
    let template = serde_json::to_value(RunParams::default()).unwrap();
    let law = prop::sample::select(Law::ALL.to_vec());
    let interval = number(true);
    let accepted = std::cell::Cell::new(0u32);
    runner(cases(3000), 1)
        .run(&(edited_document(template), law, interval), |(text, law, interval)| {
            match RunParams::from_json(&text) {
                Err(e) => check_message(&e.to_string())?,
                Ok(p) => {
                    accepted.set(accepted.get() + 1);
                    // A short stretch of the run the file describes (20 steps at most).
                    let p = RunParams { duration: p.duration.min(20.0 * p.dt), ..p };
                    let outcome: fbrms::Result<Vec<f64>> = fbrms::with_arm_links!(p.system.arm_links(), NM => {
                        scenario::tracking::<planar::Model<NM>, 3, 2, NM>(&p, law, scenario::sim_config(&p)).and_then(|mut sim| {
                            sim.run_until(p.duration, |_| {})?;
                            let m = sim.metrics();
                            let s = sim.state();
                            let mut v = vec![m.rms_error, m.max_error, m.base_energy_integral, m.final_base_energy, sim.time()];
                            v.extend(s.q.base.iter().chain(s.q.arm.iter()).chain(s.qd.base.iter()).chain(s.qd.arm.iter()).copied());
                            Ok(v)
                        })
                    });
                    match outcome {
                        Ok(values) => prop_assert!(values.iter().all(|v| v.is_finite()), "{text}: non-finite results {values:?}"),
                        Err(e) => check_message(&e.to_string())?,
                    }
                }
            }
            match fbrms::sim::recorder::planned_rows(0.0, 100.0, interval) {
                Ok(rows) => prop_assert!(rows as u64 <= fbrms::limits::MAX_RECORDED_ROWS),
                Err(e) => check_message(&e.to_string())?,
            }
            Ok(())
        })
        .unwrap();
    // The generator must also reach the runs, not only the refusals.
    let accepted = accepted.get();
    println!("parameter files: {accepted} of {} valid and run", cases(3000));
    assert!(accepted > 100, "only {accepted} files were valid");
}

// ------------------------------------------------------------------ C ABI

/// How a pointer argument is passed.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pass {
    Valid,
    Null,
    Misaligned,
}

fn pass() -> impl Strategy<Value = Pass> {
    prop_oneof![12 => Just(Pass::Valid), 1 => Just(Pass::Null), 1 => Just(Pass::Misaligned)]
}

/// An aligned or deliberately misaligned array of doubles.
struct Buffer {
    bytes: Vec<u64>,
    pass: Pass,
}

impl Buffer {
    fn new(values: &[f64], pass: Pass) -> Buffer {
        let mut bytes = vec![0u64; values.len() + 2];
        for (b, v) in bytes.iter_mut().zip(values) {
            *b = v.to_bits();
        }
        Buffer { bytes, pass }
    }

    fn out(len: usize, pass: Pass) -> Buffer {
        Buffer::new(&vec![f64::NAN; len], pass)
    }

    fn ptr(&mut self) -> *mut f64 {
        match self.pass {
            Pass::Valid => self.bytes.as_mut_ptr().cast(),
            Pass::Null => null_mut(),
            Pass::Misaligned => unsafe { self.bytes.as_mut_ptr().cast::<u8>().add(1).cast() },
        }
    }

    fn values(&self, len: usize) -> Vec<f64> {
        self.bytes[..len].iter().map(|b| f64::from_bits(*b)).collect()
    }
}

fn last_message() -> String {
    unsafe { std::ffi::CStr::from_ptr(fbrms_last_error_message()) }.to_string_lossy().into_owned()
}

/// The rule for every C call: OK with finite outputs, or a failure status with a message.
fn check_call(call: &str, status: FbrmsStatus, outputs: &[f64]) -> Result<(), TestCaseError> {
    prop_assert_ne!(status, FbrmsStatus::Panic, "{}: {}", call, last_message());
    if status == FbrmsStatus::Ok {
        prop_assert!(outputs.iter().all(|v| v.is_finite()), "{call}: OK with non-finite outputs {outputs:?}");
    } else {
        check_message(&last_message())?;
    }
    Ok(())
}

#[derive(Debug, Clone)]
struct AbiCase {
    system: Option<String>,
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Vec<f64>,
    f_base: Vec<f64>,
    passes: Vec<Pass>,
    law: i32,
    /// Per gain: `None` keeps the default, so that most sets reach the simulation.
    gains: Vec<Option<f64>>,
    damping_count: usize,
    dt: f64,
    steps: u64,
}

fn abi_case() -> impl Strategy<Value = AbiCase> {
    let system = prop_oneof![2 => Just(None), 1 => edited_document(serde_json::to_value(SystemParams::default()).unwrap()).prop_map(Some)];
    let vector = |n| prop::collection::vec(number(true), n);
    let dt = prop_oneof![4 => 1e-4..0.05f64, 1 => number(true)];
    let steps = prop_oneof![6 => 0u64..30, 1 => Just(u64::MAX), 1 => Just(fbrms::limits::MAX_STEPS + 1)];
    (system, vector(9), vector(9), vector(6), vector(3), prop::collection::vec(pass(), 24), prop_oneof![3 => 0i32..4, 1 => -2i32..8], prop::collection::vec(prop::option::weighted(0.15, number(true)), 12), 0usize..9, dt, steps).prop_map(
        |(system, q, qd, tau, f_base, passes, law, gains, damping_count, dt, steps)| AbiCase { system, q, qd, tau, f_base, passes, law, gains, damping_count, dt, steps },
    )
}

/// The generated ways of passing pointers, handed out in turn.
struct Passes<'a>(std::iter::Cycle<std::iter::Copied<std::slice::Iter<'a, Pass>>>);

impl Passes<'_> {
    fn next(&mut self) -> Pass {
        self.0.next().unwrap_or(Pass::Valid)
    }

    /// An input array of `len` entries from `values` (padded with zeros).
    fn input(&mut self, values: &[f64], len: usize) -> Buffer {
        let mut v = values.to_vec();
        v.resize(len, 0.0);
        Buffer::new(&v, self.next())
    }

    fn output(&mut self, len: usize) -> Buffer {
        Buffer::out(len, self.next())
    }
}

/// One argument set through every C function; `Ok` when every call kept the rule.
fn run_abi_case(case: &AbiCase, ok_sims: &std::cell::Cell<u32>) -> Result<(), TestCaseError> {
    let mut pass = Passes(case.passes.iter().copied().cycle());
    let mut model = null_mut();
    unsafe {
        match &case.system {
            Some(json) => {
                let text = CString::new(json.as_str()).unwrap();
                let status = fbrms_model_new_from_json(text.as_ptr(), &mut model);
                check_call("fbrms_model_new_from_json", status, &[])?;
                if status != FbrmsStatus::Ok {
                    prop_assert!(model.is_null());
                    prop_assert_eq!(fbrms_model_new_default(&mut model), FbrmsStatus::Ok);
                }
            }
            None => prop_assert_eq!(fbrms_model_new_default(&mut model), FbrmsStatus::Ok),
        }
        let (mut n_b, mut n_m, mut n_t) = (0, 0, 0);
        prop_assert_eq!(fbrms_model_dims(model, &mut n_b, &mut n_m, &mut n_t), FbrmsStatus::Ok);
        let n = n_b + n_m;
        let (mut q, mut qd, mut tau, mut f) = (pass.input(&case.q, n), pass.input(&case.qd, n), pass.input(&case.tau, n_m), pass.input(&case.f_base, 3));
        let (mut h, mut c, mut x, mut j) = (pass.output(n * n), pass.output(n), pass.output(2), pass.output(2 * n));
        let (mut a, mut qdd, mut e) = (pass.output(2), pass.output(n), pass.output(1));
        let status = fbrms_model_mass_matrix(model, q.ptr(), h.ptr());
        check_call("fbrms_model_mass_matrix", status, &h.values(n * n))?;
        let status = fbrms_model_bias_forces(model, q.ptr(), qd.ptr(), c.ptr());
        check_call("fbrms_model_bias_forces", status, &c.values(n))?;
        let status = fbrms_model_end_effector(model, q.ptr(), x.ptr());
        check_call("fbrms_model_end_effector", status, &x.values(2))?;
        let status = fbrms_model_jacobian(model, q.ptr(), j.ptr());
        check_call("fbrms_model_jacobian", status, &j.values(2 * n))?;
        let status = fbrms_model_jacobian_dot_qd(model, q.ptr(), qd.ptr(), a.ptr());
        check_call("fbrms_model_jacobian_dot_qd", status, &a.values(2))?;
        let status = fbrms_model_forward_dynamics(model, q.ptr(), qd.ptr(), tau.ptr(), f.ptr(), qdd.ptr());
        check_call("fbrms_model_forward_dynamics", status, &qdd.values(n))?;
        let status = fbrms_model_base_energy(model, q.ptr(), qd.ptr(), e.ptr().cast());
        check_call("fbrms_model_base_energy", status, &e.values(1))?;

        // Gains from the generated numbers, the law code as given.
        let mut gains = std::mem::MaybeUninit::new(FbrmsGains::sized());
        prop_assert_eq!(fbrms_gains_default(gains.as_mut_ptr()), FbrmsStatus::Ok);
        let mut gains: FbrmsGains = gains.assume_init();
        let g = &case.gains;
        let mut fields = [&mut gains.kp, &mut gains.kd];
        for (field, value) in fields.iter_mut().zip(g) {
            if let Some(v) = value {
                **field = *v;
            }
        }
        for (i, value) in g[2..8].iter().enumerate() {
            gains.joint_damping[i] = value.unwrap_or(if i < n_m { 100.0 } else { 0.0 });
        }
        for (i, value) in g[8..11].iter().enumerate() {
            gains.energy_gain[i] = value.unwrap_or(gains.energy_gain[i]);
        }
        gains.lqr_weight = g[11].unwrap_or(gains.lqr_weight);
        gains.joint_damping_count = if g[0].is_some() { case.damping_count } else { n_m };
        let mut controller = null_mut();
        let status = fbrms_controller_new(model, case.law, &gains, &mut controller);
        check_call("fbrms_controller_new", status, &[])?;
        if status == FbrmsStatus::Ok {
            let mut x_d = pass.input(&case.f_base[..2], 2);
            let (mut v0, mut a0, mut torque) = (Buffer::new(&[0.0, 0.0], Pass::Valid), Buffer::new(&[0.0, 0.0], Pass::Valid), pass.output(n_m));
            let status = fbrms_controller_torque(controller, q.ptr(), qd.ptr(), x_d.ptr(), v0.ptr(), a0.ptr(), torque.ptr());
            check_call("fbrms_controller_torque", status, &torque.values(n_m))?;
            let mut diagnostics = std::mem::MaybeUninit::new(FbrmsDiagnostics::sized());
            let status = fbrms_controller_diagnostics(controller, diagnostics.as_mut_ptr());
            check_call("fbrms_controller_diagnostics", status, &[])?;
            fbrms_controller_free(controller);
            // Freed: refused, not dereferenced.
            prop_assert_eq!(fbrms_controller_torque(controller, q.ptr(), qd.ptr(), x_d.ptr(), v0.ptr(), a0.ptr(), torque.ptr()), FbrmsStatus::InvalidHandle);
        } else {
            prop_assert!(controller.is_null());
        }

        let mut sim = null_mut();
        let angles = &case.q[3..3 + n_m.min(6)];
        let status = if n_m == 3 && case.steps % 2 == 0 { fbrms_sim_new(model, case.law, &gains, case.dt, &mut sim) } else { fbrms_sim_new_with_angles(model, case.law, &gains, case.dt, angles.as_ptr(), &mut sim) };
        check_call("fbrms_sim_new", status, &[])?;
        if status == FbrmsStatus::Ok {
            ok_sims.set(ok_sims.get() + 1);
            let status = fbrms_sim_set_base_force(sim, f.ptr());
            check_call("fbrms_sim_set_base_force", status, &[])?;
            let status = fbrms_sim_step(sim, case.steps);
            check_call("fbrms_sim_step", status, &[])?;
            if case.steps > fbrms::limits::MAX_STEPS {
                prop_assert_eq!(status, FbrmsStatus::LimitExceeded);
            }
            let mut t = f64::NAN;
            let status = fbrms_sim_time(sim, &mut t);
            check_call("fbrms_sim_time", status, &[t])?;
            let (mut sq, mut sqd) = (Buffer::out(n, Pass::Valid), Buffer::out(n, Pass::Valid));
            let status = fbrms_sim_state(sim, sq.ptr(), sqd.ptr());
            check_call("fbrms_sim_state", status, &[sq.values(n), sqd.values(n)].concat())?;
            let (mut r0, mut r1, mut r2) = (Buffer::out(2, Pass::Valid), Buffer::out(2, Pass::Valid), Buffer::out(2, Pass::Valid));
            let status = fbrms_sim_reference(sim, r0.ptr(), r1.ptr(), r2.ptr());
            check_call("fbrms_sim_reference", status, &[r0.values(2), r1.values(2), r2.values(2)].concat())?;
            let mut metrics = std::mem::MaybeUninit::new(FbrmsMetrics::sized());
            let status = fbrms_sim_metrics(sim, metrics.as_mut_ptr());
            check_call("fbrms_sim_metrics", status, &[])?;
            if status == FbrmsStatus::Ok {
                let m = metrics.assume_init();
                check_call("fbrms_sim_metrics", status, &[m.rms_error, m.max_error, m.base_energy_integral, m.final_base_energy, m.end_time])?;
            }
            let mut diagnostics = std::mem::MaybeUninit::new(FbrmsDiagnostics::sized());
            let status = fbrms_sim_diagnostics(sim, diagnostics.as_mut_ptr());
            check_call("fbrms_sim_diagnostics", status, &[])?;
            // A simulation is not a model.
            prop_assert_eq!(fbrms_model_mass_matrix(sim.cast(), q.ptr(), h.ptr()), FbrmsStatus::InvalidHandle);
            fbrms_sim_free(sim);
        }
        fbrms_model_free(model);
        prop_assert_eq!(fbrms_model_dims(model, &mut n_b, &mut n_m, &mut n_t), FbrmsStatus::InvalidHandle);
    }
    Ok(())
}

#[test]
fn c_abi_calls_succeed_with_finite_outputs_or_fail_with_a_status_and_message() {
    let (count, ok_sims) = (std::cell::Cell::new(0u32), std::cell::Cell::new(0u32));
    runner(cases(5000), 2)
        .run(&abi_case(), |case| {
            count.set(count.get() + 1);
            run_abi_case(&case, &ok_sims)
        })
        .unwrap();
    println!("C ABI: {} argument sets, {} with a simulation that started", count.get(), ok_sims.get());
    assert!(ok_sims.get() > 100, "the generator must reach the simulations too");
}

// ------------------------------------------------------------------ FMU

/// The FMU's variables from its model description: (name, value reference, causality, is enumeration).
fn fmu_variables() -> Vec<(String, u32, String, bool)> {
    let xml = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fmu/modelDescription.xml")).unwrap();
    let attr = |text: &str, key: &str| text.split(&format!(" {key}=\"")).nth(1).and_then(|r| r.split('"').next()).map(str::to_string);
    xml.split("<ScalarVariable").skip(1).map(|block| (attr(block, "name").unwrap(), attr(block, "valueReference").unwrap().parse().unwrap(), attr(block, "causality").unwrap(), block.contains("<Enumeration"))).collect()
}

#[derive(Debug, Clone)]
struct FmuCase {
    /// (index into the settable variables, value), before initialization.
    parameters: Vec<(usize, f64)>,
    start: f64,
    stop: Option<f64>,
    /// Each step: inputs to set, then the step size.
    steps: Vec<(Vec<(usize, f64)>, f64)>,
    save_restore: bool,
}

/// Step sizes: ordinary ones and hostile ones, but none legal and merely long (see the header).
fn step_size() -> impl Strategy<Value = f64> {
    prop_oneof![8 => 1e-4..0.05f64, 1 => prop::sample::select(vec![0.0, -1e-3, 1e-300, 1e10, 1e300, f64::NAN, f64::INFINITY, -f64::INFINITY, f64::MIN_POSITIVE])]
}

/// Parameter values: hostile numbers, except that `dt` (settable as any other) stays at a
/// size that keeps a step short.
fn fmu_case(settable: usize, inputs: usize) -> impl Strategy<Value = FmuCase> {
    let value = prop_oneof![3 => number(true), 1 => 0.0..5.0f64];
    let parameters = prop::collection::vec((0..settable, value.clone()), 0..7);
    let start = prop_oneof![4 => Just(0.0), 1 => number(true)];
    let stop = prop_oneof![2 => Just(None), 1 => number(true).prop_map(Some)];
    let steps = prop::collection::vec((prop::collection::vec((0..inputs, value), 0..3), step_size()), 0..7);
    (parameters, start, stop, steps, any::<bool>()).prop_map(|(parameters, start, stop, steps, save_restore)| FmuCase { parameters, start, stop, steps, save_restore })
}

/// The rule for every FMI call: OK, or a failure with a new logged message; never fatal.
fn check_fmi(f: &fmu::Fmu, call: &str, status: c_int, logged_before: usize) -> Result<bool, TestCaseError> {
    prop_assert_ne!(status, Status::Fatal as c_int, "{}: fatal: {:?}", call, f.messages().last());
    if status == Status::Ok as c_int {
        return Ok(true);
    }
    let messages = f.messages();
    prop_assert!(messages.len() > logged_before, "{call}: status {status} without a message");
    check_log(messages.last().unwrap())?;
    Ok(false)
}

#[test]
fn fmu_calls_succeed_with_finite_outputs_or_fail_with_a_logged_reason() {
    let vars = fmu_variables();
    let settable: Vec<(u32, bool, String)> = vars.iter().filter(|v| v.2 == "parameter" || v.2 == "input").map(|v| (v.1, v.3, v.0.clone())).collect();
    let inputs: Vec<(u32, bool, String)> = vars.iter().filter(|v| v.2 == "input").map(|v| (v.1, v.3, v.0.clone())).collect();
    let outputs: Vec<u32> = vars.iter().filter(|v| v.2 == "output").map(|v| v.1).collect();
    assert!(settable.len() > 40 && outputs.len() > 20, "model description read");
    let (count, started, steps) = (std::cell::Cell::new(0u32), std::cell::Cell::new(0u32), std::cell::Cell::new(0u32));
    runner(cases(2000), 3)
        .run(&fmu_case(settable.len(), inputs.len()), |case| {
            count.set(count.get() + 1);
            let run = fmu::Fmu::default_of(Kind::ClosedLoop, false);
            let c = run.c;
            let logged = || run.messages().len();
            let set = |vr: u32, is_enum: bool, name: &str, value: f64| -> Result<(), TestCaseError> {
                let before = logged();
                // `dt` below 1e-4 s would make the generated steps long, not hostile.
                let value = if name == "dt" && value.is_finite() && value > 0.0 { value.max(1e-4) } else { value };
                let status = if is_enum { unsafe { fmi2SetInteger(c, &vr, 1, &(value as c_int)) } } else { unsafe { fmi2SetReal(c, &vr, 1, &value) } };
                check_fmi(&run, "fmi2Set*", status, before).map(|_| ())
            };
            unsafe {
                let before = logged();
                let status = fmi2SetupExperiment(c, 0, 0.0, case.start, case.stop.is_some() as c_int, case.stop.unwrap_or(0.0));
                check_fmi(&run, "fmi2SetupExperiment", status, before)?;
                prop_assert_eq!(fmi2EnterInitializationMode(c), 0);
                for (i, value) in &case.parameters {
                    let (vr, is_enum, name) = &settable[*i];
                    set(*vr, *is_enum, name, *value)?;
                }
                let before = logged();
                if !check_fmi(&run, "fmi2ExitInitializationMode", fmi2ExitInitializationMode(c), before)? {
                    return Ok(());
                }
                started.set(started.get() + 1);
                let mut saved: Fmi2FmuState = null_mut();
                let mut t = if case.start.is_finite() { case.start } else { 0.0 };
                for (k, (values, h)) in case.steps.iter().enumerate() {
                    for (i, value) in values {
                        let (vr, is_enum, name) = &inputs[*i];
                        set(*vr, *is_enum, name, *value)?;
                    }
                    if case.save_restore && k == 1 {
                        prop_assert_eq!(fmi2GetFMUstate(c, &mut saved), 0);
                    }
                    let before = logged();
                    let status = fmi2DoStep(c, t, *h, 1);
                    let ok = check_fmi(&run, "fmi2DoStep", status, before)?;
                    steps.set(steps.get() + ok as u32);
                    let mut values = vec![f64::NAN; outputs.len()];
                    let before = logged();
                    let status = fmi2GetReal(c, outputs.as_ptr(), outputs.len(), values.as_mut_ptr());
                    if check_fmi(&run, "fmi2GetReal", status, before)? {
                        prop_assert!(values.iter().all(|v| v.is_finite()), "fmi2GetReal: OK with non-finite outputs {values:?}");
                    }
                    if !ok {
                        break;
                    }
                    t += h;
                }
                if !saved.is_null() {
                    prop_assert_eq!(fmi2SetFMUstate(c, saved), 0);
                    let stale = saved;
                    prop_assert_eq!(fmi2FreeFMUstate(c, &mut saved), 0);
                    // Freed: refused, not dereferenced.
                    prop_assert_eq!(fmi2SetFMUstate(c, stale), Status::Error as c_int);
                }
            }
            Ok(())
        })
        .unwrap();
    println!("FMU: {} value sets, {} initialized, {} communication steps done", count.get(), started.get(), steps.get());
    assert!(started.get() > 100 && steps.get() > 300, "the generator must reach the steps too");
}

// ------------------------------------------------------------------ URDF files

/// An edit of a URDF's text: cut a span, or put a hostile token at a position.
#[derive(Debug, Clone)]
enum TextEdit {
    Cut(usize, usize),
    Insert(usize, &'static str),
}

const URDF_TOKENS: &[&str] = &["<", ">", "\"", "/>", "nan", "-1", "1e400", "0", "-0", "inf", "</link>", "</joint>", "<link name=\"link2\"/>", "<joint name=\"j\" type=\"floating\"><parent link=\"link1\"/><child link=\"link1\"/></joint>", "<inertial>", "&amp;", "&bogus;", "\u{0}", "é", " 1 2 3 4 "];

fn text_edits() -> impl Strategy<Value = Vec<TextEdit>> {
    let edit = prop_oneof![(any::<usize>(), 0usize..40).prop_map(|(at, len)| TextEdit::Cut(at, len)), (any::<usize>(), prop::sample::select(URDF_TOKENS)).prop_map(|(at, t)| TextEdit::Insert(at, t)),];
    prop::collection::vec(edit, 1..4)
}

/// `text` with `edits`, each position taken modulo the text's length at a char boundary.
fn edited_text(text: &str, edits: &[TextEdit]) -> String {
    let mut out = text.to_string();
    let boundary = |s: &str, at: usize| {
        let mut at = at % (s.len() + 1);
        while !s.is_char_boundary(at) {
            at -= 1;
        }
        at
    };
    for e in edits {
        match e {
            TextEdit::Cut(at, len) => {
                let start = boundary(&out, *at);
                let end = boundary(&out, (start + len).min(out.len()));
                out.replace_range(start..end.max(start), "");
            }
            TextEdit::Insert(at, token) => {
                let at = boundary(&out, *at);
                out.insert_str(at, token);
            }
        }
    }
    out
}

#[test]
fn urdf_files_load_as_valid_arms_or_are_refused_clearly() {
    use fbrms::params::spatial::spatial7;
    use fbrms::params::urdf::{arm_from_urdf, arm_to_urdf, parse_urdf, ArmSelection, Pose};
    let system = spatial7();
    let text = arm_to_urdf("spatial7", &system.joints, system.tip_offset, &Pose::default());
    let selection = ArmSelection { root: None, tip: None, tip_offset: [0.0; 3], locked: Default::default(), mount_on_base: Pose::default() };
    let loaded = std::cell::Cell::new(0u32);
    runner(cases(2000), 4)
        .run(&text_edits(), |edits| {
            let edited = edited_text(&text, &edits);
            match parse_urdf(&edited).and_then(|robot| arm_from_urdf(&robot, &selection)) {
                Err(e) => check_message(&e.to_string())?,
                Ok(arm) => {
                    loaded.set(loaded.get() + 1);
                    // What loads is a spatial system the model's own checks judge.
                    let params = fbrms::params::spatial::SpatialSystemParams { joints: arm.joints, tip_offset: arm.tip_offset, ..spatial7() };
                    if let Err(e) = params.validate() {
                        check_message(&e.to_string())?;
                    }
                }
            }
            Ok(())
        })
        .unwrap();
    println!("URDF files: {} of {} loaded", loaded.get(), cases(2000));
    assert!(loaded.get() > 50, "only {} edited files loaded", loaded.get());
}
