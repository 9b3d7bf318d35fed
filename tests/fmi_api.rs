//! Drives the exported `fmi2*` functions through their C signatures, as a master would:
//! the state machine, wrong use of every kind, native equivalence, FMU states.

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

use fbrms::fmi::exports::*;
use fbrms::multibody::planar;
use fbrms::fmi::ffi::{Fmi2FmuState, FMI2_CO_SIMULATION, FMI2_LAST_SUCCESSFUL_TIME, FMI2_MODEL_EXCHANGE, FMI2_TERMINATED};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::sim::scenario;
use fbrms::{Law, RunParams};

#[path = "common/fmu.rs"]
mod fmu;
use fmu::{callbacks, Fmu, Sink, DISCARD, ERROR, OK};

/// The closed loop, instantiated by its GUID.
fn closed_loop(logging_on: bool) -> Fmu {
    Fmu::default_of(Kind::ClosedLoop, logging_on)
}

/// The closed loop started with these parameters and inputs.
fn started(reals: &[(&str, f64)], ints: &[(&str, i32)], stop: f64) -> Fmu {
    closed_loop(false).start(reals, ints, stop)
}

fn outputs(f: &Fmu) -> Vec<u64> {
    f.bits(&OUTPUTS)
}

const OUTPUTS: [&str; 16] = ["q_b[1]", "q_b[2]", "q_b[3]", "q_m[1]", "q_m[2]", "q_m[3]", "qd_b[1]", "qd_m[3]", "x_E", "y_E", "tracking_error", "F_ext[1]", "base_energy", "base_energy_integral", "tau[1]", "redundancy_health"];

fn vr(name: &str) -> u32 {
    Interface::default_of(Kind::ClosedLoop).by_name(name).unwrap_or_else(|| panic!("no variable {name}")).value_reference
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn version_and_platform() {
    assert_eq!(unsafe { CStr::from_ptr(fmi2GetVersion()) }.to_str().unwrap(), "2.0");
    assert_eq!(unsafe { CStr::from_ptr(fmi2GetTypesPlatform()) }.to_str().unwrap(), "default");
}

#[test]
fn instantiate_checks_its_arguments() {
    let sink = Box::new(Sink(Mutex::new(Vec::new())));
    let callbacks = callbacks(&sink);
    let name = c"x".as_ptr();
    let good = CString::new(Interface::default_of(Kind::ClosedLoop).guid()).unwrap();
    unsafe {
        assert!(fmi2Instantiate(name, FMI2_CO_SIMULATION, good.as_ptr(), null(), null(), 0, 0).is_null(), "NULL callbacks");
        assert!(fmi2Instantiate(name, FMI2_CO_SIMULATION, c"{00000000-0000-0000-0000-000000000000}".as_ptr(), null(), &callbacks, 0, 0).is_null());
        assert!(sink.0.lock().unwrap().last().unwrap().2.contains("GUID"), "a GUID mismatch is logged");
        // The controller has no continuous states: no Model Exchange.
        let controller = CString::new(Interface::default_of(Kind::Controller).guid()).unwrap();
        assert!(fmi2Instantiate(name, FMI2_MODEL_EXCHANGE, controller.as_ptr(), null(), &callbacks, 0, 0).is_null());
        assert!(fmi2Instantiate(null(), FMI2_CO_SIMULATION, good.as_ptr(), null(), &callbacks, 0, 0).is_null());
        assert!(fmi2Instantiate(name, FMI2_CO_SIMULATION, null(), null(), &callbacks, 0, 0).is_null());
        let c = fmi2Instantiate(name, FMI2_CO_SIMULATION, good.as_ptr(), null(), &callbacks, 0, 0);
        assert!(!c.is_null());
        fmi2FreeInstance(c);
        // A freed (or never issued) component is refused, not dereferenced.
        assert_eq!(fmi2EnterInitializationMode(c), ERROR);
        assert_eq!(fmi2EnterInitializationMode(null_mut()), ERROR);
        assert_eq!(fmi2EnterInitializationMode(&sink as *const _ as *mut c_void), ERROR);
        fmi2FreeInstance(c); // twice: ignored
    }
}

#[test]
fn every_call_out_of_order_is_refused_and_harmless() {
    let f = closed_loop(true);
    let c = f.c;
    let mut v = 0.0;
    let x = vr("x_E");
    // Instantiated.
    assert_eq!(fmi2ExitInitializationMode(c), ERROR);
    assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), ERROR);
    assert_eq!(fmi2Terminate(c), ERROR);
    assert_eq!(unsafe { fmi2GetReal(c, &x, 1, &mut v) }, ERROR);
    assert!(f.last_message().contains("not allowed in state instantiated"), "{}", f.last_message());
    assert_eq!(fmi2SetupExperiment(c, 1, -1.0, 0.0, 0, 0.0), ERROR, "negative tolerance");
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 5.0, 1, 1.0), ERROR, "stop before start");
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 1.0), OK);
    assert_eq!(fmi2EnterInitializationMode(c), OK);
    // Initialization mode.
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), ERROR);
    assert_eq!(fmi2EnterInitializationMode(c), ERROR);
    assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), ERROR);
    assert_eq!(fmi2Terminate(c), ERROR);
    assert_eq!(f.try_set_real("x_E", 1.0), ERROR, "outputs are never set");
    assert_eq!(fmi2ExitInitializationMode(c), OK);
    // Step complete.
    assert_eq!(fmi2EnterInitializationMode(c), ERROR);
    assert_eq!(fmi2ExitInitializationMode(c), ERROR);
    assert_eq!(f.try_set_real("Kp", 100.0), ERROR, "fixed parameters are frozen");
    assert!(f.last_message().contains("fixed parameter"));
    assert_eq!(f.real("Kp"), 200.0);
    assert_eq!(f.try_set_real("F_base_x", 1.0), OK, "inputs may change");
    assert_eq!(fmi2DoStep(c, 0.5, 1e-3, 1), ERROR, "wrong communication point");
    assert_eq!(fmi2DoStep(c, 0.0, 0.0, 1), ERROR, "zero step");
    assert_eq!(fmi2DoStep(c, 0.0, -1e-3, 1), ERROR, "negative step");
    assert_eq!(fmi2DoStep(c, 0.0, f64::NAN, 1), ERROR, "NaN step");
    assert_eq!(fmi2DoStep(c, 0.0, 2.0, 1), ERROR, "past the stop time");
    assert_eq!(fmi2CancelStep(c), ERROR);
    assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), OK, "the refusals left the instance usable");
    assert_eq!(fmi2Terminate(c), OK);
    // Terminated.
    assert_eq!(fmi2DoStep(c, 1e-3, 1e-3, 1), ERROR);
    assert_eq!(fmi2Terminate(c), ERROR);
    assert_eq!(f.try_set_real("F_base_x", 2.0), ERROR);
    assert!(f.real("x_E").is_finite(), "outputs stay readable after termination");
    assert_eq!(fmi2Reset(c), OK);
    // Back to instantiated, with the start values.
    assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), ERROR);
    assert_eq!(fmi2EnterInitializationMode(c), OK);
    assert_eq!(fmi2ExitInitializationMode(c), OK);
    assert_eq!(f.real("F_base_x"), 0.0);
    f.run(0.0, 0.01, 1e-3);
}

#[test]
fn null_pointers_bad_references_and_bad_values_are_refused_without_change() {
    let f = started(&[], &[], 10.0);
    let c = f.c;
    let kp = vr("Kp");
    let mut out = [0.0; 2];
    unsafe {
        assert_eq!(fmi2GetReal(c, null(), 1, out.as_mut_ptr()), ERROR);
        assert_eq!(fmi2GetReal(c, &kp, 1, null_mut()), ERROR);
        assert_eq!(fmi2GetReal(c, null(), 0, null_mut()), OK, "nothing asked, nothing read");
        assert_eq!(fmi2SetReal(c, &kp, 1, null()), ERROR);
        assert_eq!(fmi2GetReal(c, &9999, 1, out.as_mut_ptr()), ERROR);
        assert!(f.last_message().contains("9999"));
        let controller = vr("controller");
        assert_eq!(fmi2GetReal(c, &controller, 1, out.as_mut_ptr()), ERROR, "an enumeration is not Real");
        let mut law = -1;
        assert_eq!(fmi2GetInteger(c, &controller, 1, &mut law), OK);
        assert_eq!(law, Law::Lqr.code());
        assert_eq!(fmi2GetInteger(c, &kp, 1, &mut law), ERROR, "a Real is not an Integer");
        let mut b = 0;
        assert_eq!(fmi2GetBoolean(c, &kp, 1, &mut b), ERROR);
        let mut s: *const c_char = null();
        assert_eq!(fmi2GetString(c, &kp, 1, &mut s), ERROR);
        assert_eq!(fmi2GetFMUstate(c, null_mut()), ERROR);
        assert_eq!(fmi2SetFMUstate(c, null_mut()), ERROR);
        assert_eq!(fmi2SetFMUstate(c, &kp as *const u32 as *mut c_void), ERROR, "a foreign pointer is not a state");
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(c, null_mut(), &mut size), ERROR);
        assert_eq!(fmi2GetBooleanStatus(c, FMI2_TERMINATED, null_mut()), ERROR);
    }
    // Non-finite inputs are refused and leave the input as it was.
    assert_eq!(f.try_set_real("F_base_x", 3.0), OK);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(f.try_set_real("F_base_x", bad), ERROR);
        assert_eq!(f.real("F_base_x"), 3.0);
    }
    assert!(f.last_message().contains("finite"));
    // All or nothing: one bad value in a batch changes none.
    let vrs = [vr("F_base_x"), vr("F_base_y")];
    let values = [5.0, f64::NAN];
    assert_eq!(unsafe { fmi2SetReal(c, vrs.as_ptr(), 2, values.as_ptr()) }, ERROR);
    assert_eq!(f.real("F_base_x"), 3.0);
    f.run(0.0, 0.01, 1e-3);
}

#[test]
fn parameters_out_of_range_are_refused_before_and_at_initialization() {
    let f = closed_loop(false);
    assert_eq!(f.try_set_real("m_base", -1.0), ERROR);
    assert_eq!(f.try_set_real("dt", f64::NAN), ERROR);
    let controller = vr("controller");
    assert_eq!(unsafe { fmi2SetInteger(f.c, &controller, 1, &7) }, ERROR);
    assert_eq!(unsafe { fmi2SetInteger(f.c, &controller, 1, &-1) }, ERROR);
    // Relations between parameters are checked when the simulation is built.
    assert_eq!(f.try_set_real("lc_link[1]", 3.0), OK);
    assert_eq!(fmi2EnterInitializationMode(f.c), OK);
    assert_eq!(fmi2ExitInitializationMode(f.c), ERROR);
    assert!(f.last_message().contains("centre of mass"), "{}", f.last_message());
    assert_eq!(f.try_set_real("lc_link[1]", 1.04), OK, "still in initialization mode: fixable");
    // A figure-eight that leaves the workspace is refused.
    assert_eq!(f.try_set_real("A_x", 0.5), OK);
    assert_eq!(f.try_set_real("A_y", 1.0), OK);
    assert_eq!(fmi2ExitInitializationMode(f.c), ERROR);
    assert!(f.last_message().contains("unreachable"), "{}", f.last_message());
    f.set_reals(&[("A_x", 0.3), ("A_y", 0.8)]);
    assert_eq!(fmi2ExitInitializationMode(f.c), OK);
}

#[test]
fn initial_unknowns_are_readable_in_initialization_mode() {
    let f = closed_loop(false);
    assert_eq!(fmi2EnterInitializationMode(f.c), OK);
    let x0 = f.real("x_E");
    assert!((x0 - 5.5527).abs() < 1e-3 && (f.real("y_E") + 0.3048).abs() < 1e-3);
    f.set_reals(&[("q_m_start[3]", -1.0)]);
    assert!((f.real("x_E") - x0).abs() > 1e-3, "a start value changes the initial unknowns");
    assert_eq!(f.real("q_m[3]"), -1.0);
}

fn native(law: Law, duration: f64) -> fbrms::PlanarSimulation<3, fbrms::sim::trajectory::FigureEight> {
    let params = RunParams { duration, ..RunParams::default() };
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)).unwrap();
    sim.run_until(duration, |_| {}).unwrap();
    sim
}

#[test]
fn the_fmu_reproduces_the_native_run() {
    for law in Law::ALL {
        let sim = native(law, 2.0);
        // 1 ms communication steps, and 10 ms ones split into ten internal steps.
        for h in [1e-3, 1e-2] {
            let f = started(&[], &[("controller", law.code())], 2.0);
            f.run(0.0, 2.0, h);
            let s = sim.state();
            let snap = sim.snapshot();
            let pairs = [
                (f.real("q_b[1]"), s.q.base.x),
                (f.real("q_b[3]"), s.q.base.z),
                (f.real("q_m[2]"), s.q.arm[1]),
                (f.real("qd_b[2]"), s.qd.base.y),
                (f.real("tracking_error"), snap.control.tracking_error()),
                (f.real("base_energy"), snap.control.base_energy),
                (f.real("base_energy_integral"), sim.base_energy_integral()),
                (f.real("tau[1]"), snap.control.tau[0]),
                (f.real("F_ext[3]"), snap.reaction.z),
            ];
            for (i, (a, b)) in pairs.iter().enumerate() {
                assert!(rel(*a, *b) < 1e-9, "{law} h = {h}: output {i}: FMU {a} native {b}");
            }
        }
    }
}

#[test]
fn uneven_communication_steps_land_exactly_on_their_end() {
    let f = started(&[], &[], 1.0);
    // 2.5 ms = two 1 ms steps and one of 0.5 ms.
    let mut t = 0.0;
    for _ in 0..40 {
        assert_eq!(fmi2DoStep(f.c, t, 2.5e-3, 1), OK);
        t += 2.5e-3;
        let mut last = 0.0;
        assert_eq!(unsafe { fmi2GetRealStatus(f.c, FMI2_LAST_SUCCESSFUL_TIME, &mut last) }, OK);
        assert_eq!(last, t, "the FMU's time is exactly t + h");
    }
    let sim = native(Law::Lqr, 0.1);
    assert!(rel(f.real("q_b[1]"), sim.state().q.base.x) < 1e-3, "a half step changes the run only a little");
}

#[test]
fn fmu_state_restores_bitwise_and_serializes_into_another_instance() {
    let f = started(&[], &[], 5.0);
    f.run(0.0, 1.0, 1e-3);
    let mut saved: Fmi2FmuState = null_mut();
    assert_eq!(unsafe { fmi2GetFMUstate(f.c, &mut saved) }, OK);
    f.run(1.0, 1.5, 1e-3);
    let first = outputs(&f);
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, saved) }, OK);
    assert_ne!(f.real("base_energy_integral").to_bits(), first[13], "restored to 1 s");
    f.run(1.0, 1.5, 1e-3);
    assert_eq!(outputs(&f), first, "the continuation after a restore is bitwise the same");

    // Serialize the 1 s state; deserialize into a fresh instance with other parameters.
    let mut size = 0usize;
    assert_eq!(unsafe { fmi2SerializedFMUstateSize(f.c, saved, &mut size) }, OK);
    let mut blob = vec![0 as c_char; size];
    assert_eq!(unsafe { fmi2SerializeFMUstate(f.c, saved, blob.as_mut_ptr(), size) }, OK);
    assert_eq!(unsafe { fmi2SerializeFMUstate(f.c, saved, blob.as_mut_ptr(), size - 1) }, ERROR, "buffer too small");
    let g = started(&[("Kp", 50.0)], &[("controller", 0)], 3.0);
    g.run(0.0, 0.2, 1e-3);
    let mut restored: Fmi2FmuState = null_mut();
    // Foreign, truncated and altered blobs are refused and leave the instance as it was.
    let before = outputs(&g);
    let junk = vec![7 as c_char; size];
    assert_eq!(unsafe { fmi2DeSerializeFMUstate(g.c, junk.as_ptr(), size, &mut restored) }, ERROR);
    assert!(g.last_message().contains("magic"));
    assert_eq!(unsafe { fmi2DeSerializeFMUstate(g.c, blob.as_ptr(), size - 9, &mut restored) }, ERROR);
    let mut altered = blob.clone();
    altered[size / 2] ^= 1;
    assert_eq!(unsafe { fmi2DeSerializeFMUstate(g.c, altered.as_ptr(), size, &mut restored) }, ERROR);
    assert!(g.last_message().contains("checksum"), "{}", g.last_message());
    assert!(restored.is_null());
    assert_eq!(outputs(&g), before);
    assert_eq!(unsafe { fmi2DeSerializeFMUstate(g.c, blob.as_ptr(), size, &mut restored) }, OK, "{}", g.last_message());
    assert_eq!(unsafe { fmi2SetFMUstate(g.c, restored) }, OK);
    assert_eq!(g.real("Kp"), 200.0, "the parameters travel with the state");
    g.run(1.0, 1.5, 1e-3);
    assert_eq!(outputs(&g), first, "another instance continues bitwise the same");
    unsafe {
        assert_eq!(fmi2FreeFMUstate(g.c, &mut restored), OK);
        assert!(restored.is_null());
        assert_eq!(fmi2FreeFMUstate(f.c, &mut saved), OK);
        assert_eq!(fmi2SetFMUstate(f.c, saved), ERROR, "a freed state is refused");
    }
}

#[test]
fn instances_are_independent() {
    let a = started(&[], &[("controller", 3)], 1.0);
    let b = started(&[("F_base_x", 50.0)], &[("controller", 1)], 1.0);
    let alone = started(&[], &[("controller", 3)], 1.0);
    for k in 0..200 {
        let t = k as f64 * 1e-3;
        assert_eq!(fmi2DoStep(a.c, t, 1e-3, 1), OK);
        assert_eq!(fmi2DoStep(b.c, t, 1e-3, 1), OK);
        assert_eq!(fmi2DoStep(alone.c, t, 1e-3, 1), OK);
    }
    assert_eq!(outputs(&a), outputs(&alone));
    assert_ne!(outputs(&a), outputs(&b));
}

#[test]
fn an_external_base_force_acts_as_on_the_plant_alone() {
    let f = started(&[("F_base_x", 40.0), ("M_base_z", -15.0)], &[("controller", 2)], 1.0);
    f.run(0.0, 0.5, 1e-3);
    let params = RunParams { duration: 0.5, ..RunParams::default() };
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Bedp, scenario::sim_config(&params)).unwrap();
    sim.set_base_force(nalgebra::Vector3::new(40.0, 0.0, -15.0)).unwrap();
    sim.run_until(0.5, |_| {}).unwrap();
    assert!(rel(f.real("q_b[1]"), sim.state().q.base.x) < 1e-9);
    assert!(rel(f.real("q_b[3]"), sim.state().q.base.z) < 1e-9);
    let free = native(Law::Bedp, 0.5);
    assert!((f.real("q_b[1]") - free.state().q.base.x).abs() > 1e-4, "the force moved the base");
}

#[test]
fn a_run_that_cannot_go_on_is_discarded_with_finite_outputs() {
    // An external reference 3 m beyond reach: the first step judges it out of reach.
    let f = started(&[("x_d", 9.0), ("y_d", 0.0)], &[("reference_source", 1), ("controller", 3)], 20.0);
    let mut status = OK;
    let mut t = 0.0;
    while status == OK && t < 20.0 {
        status = fmi2DoStep(f.c, t, 1e-2, 1);
        t += 1e-2;
    }
    assert_eq!(status, DISCARD, "the run must stop");
    assert!(f.last_message().contains("cannot go on") && f.last_message().contains("trajectory unreachable at t = 0 s"), "{}", f.last_message());
    let mut terminated = 0;
    assert_eq!(unsafe { fmi2GetBooleanStatus(f.c, FMI2_TERMINATED, &mut terminated) }, OK);
    assert_eq!(terminated, 1);
    let mut last = f64::NAN;
    assert_eq!(unsafe { fmi2GetRealStatus(f.c, FMI2_LAST_SUCCESSFUL_TIME, &mut last) }, OK);
    assert!(last < t);
    for name in OUTPUTS {
        assert!(f.real(name).is_finite(), "{name} must not be NaN");
    }
    assert_eq!(fmi2DoStep(f.c, t, 1e-2, 1), ERROR, "no step after a failed one");
    assert_eq!(fmi2Terminate(f.c), OK);
}

#[test]
fn logging_honours_the_categories() {
    let f = closed_loop(true);
    let kp = vr("Kp");
    let mut v = 0.0;
    let count = |f: &Fmu| f.sink.0.lock().unwrap().len();
    unsafe {
        assert!(f.messages()[0].contains("fmi2Instantiate"), "logging on at instantiation traces the calls");
        assert_eq!(fmi2SetDebugLogging(f.c, 0, 0, null()), OK);
        let n = count(&f);
        assert_eq!(fmi2GetReal(f.c, &kp, 1, &mut v), ERROR);
        assert_eq!(count(&f), n, "logging off: silent");
        let cats = [c"logStatusError".as_ptr()];
        assert_eq!(fmi2SetDebugLogging(f.c, 1, 1, cats.as_ptr()), OK);
        assert_eq!(fmi2GetReal(f.c, &kp, 1, &mut v), ERROR);
        let (status, category, text) = f.sink.0.lock().unwrap().last().cloned().unwrap();
        assert_eq!((status, category.as_str()), (ERROR, "logStatusError"));
        assert!(text.contains("fmi2GetReal"));
        let n = count(&f);
        assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(count(&f), n, "logCalls stays off");
        let bad = [c"noSuchCategory".as_ptr()];
        assert_eq!(fmi2SetDebugLogging(f.c, 1, 1, bad.as_ptr()), ERROR);
        assert_eq!(fmi2SetDebugLogging(f.c, 1, 1, null()), ERROR);
        // A message with printf directives reaches the logger as text.
        assert_eq!(f.try_set_real("x_E", 0.0), ERROR);
    }
    assert!(f.messages().iter().all(|m| !m.is_empty()));
}

#[test]
fn unsupported_capabilities_answer_as_declared() {
    let f = started(&[], &[], 1.0);
    let vr = vr("x_d");
    let order = 1;
    let value = 0.0;
    let mut out = 0.0;
    let mut status = 0;
    unsafe {
        assert_eq!(fmi2SetRealInputDerivatives(f.c, &vr, 1, &order, &value), ERROR);
        assert_eq!(fmi2GetRealOutputDerivatives(f.c, &vr, 1, &order, &mut out), ERROR);
        assert_eq!(fmi2GetDirectionalDerivative(f.c, &vr, 1, &vr, 1, &value, &mut out), ERROR);
        assert_eq!(fmi2GetStatus(f.c, 0, &mut status), DISCARD);
        let mut terminated = 1;
        assert_eq!(fmi2GetBooleanStatus(f.c, FMI2_TERMINATED, &mut terminated), OK);
        assert_eq!(terminated, 0);
    }
}
