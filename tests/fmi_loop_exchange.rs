//! The closed loop's Model Exchange interface (`FBRMS.fmu`) through its C signatures: the
//! sampled-data controller as time events at `t_start + k dt`, exactly; the torque held
//! between them is the controller's output at the event and the derivatives there are the
//! plant's under that torque (the plant FMU's, bit for bit); a fixed-step RK4 master of ours
//! at the co-simulation's `dt`, landing on the events, reproduces the co-simulation closed
//! loop bit for bit (same samples, same RK4 stages in the same order) for the five laws,
//! planar and spatial7, outputs and metrics included; the state machine refuses what FMI 2.0
//! forbids (wrong state, NULL, NaN).

use std::ffi::c_int;

use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{EventInfo, FMI2_CO_SIMULATION, FMI2_MODEL_EXCHANGE};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::variables::Causality;
use fbrms::params::spatial::spatial7_run;
use fbrms::params::AnyRunParams;
use fbrms::RunParams;

#[path = "common/fmu.rs"]
mod fmu;
use fmu::{Fmu, ERROR, OK};

const LAWS: [(&str, i32); 5] = [("NONE", 0), ("MBDF", 1), ("BEDP", 2), ("LQR", 3), ("COUPLED", 4)];

fn empty_info() -> EventInfo {
    EventInfo { new_discrete_states_needed: 1, terminate_simulation: 1, nominals_of_continuous_states_changed: 1, values_of_continuous_states_changed: 1, next_event_time_defined: 0, next_event_time: f64::NAN }
}

/// `fmi2NewDiscreteStates` once: OK, nothing more needed, no termination; the next event time.
fn event(fmu: &Fmu) -> f64 {
    let mut info = empty_info();
    assert_eq!(unsafe { fmi2NewDiscreteStates(fmu.c, &mut info) }, OK, "{}", fmu.last_message());
    assert_eq!((info.new_discrete_states_needed, info.terminate_simulation, info.next_event_time_defined), (0, 0, 1));
    assert_eq!((info.nominals_of_continuous_states_changed, info.values_of_continuous_states_changed), (0, 0), "the states are the master's");
    info.next_event_time
}

/// An instance of the closed loop for `run` and `law` of interface `fmu_type`, initialized at
/// `t0` (stop `t1`); a Model Exchange one is left in continuous-time mode after the first
/// event iteration, whose next event time is returned.
fn closed_loop(name: &str, run: &AnyRunParams, fmu_type: c_int, law: i32, t0: f64, t1: f64) -> (Fmu, f64) {
    let interface = Interface::new(Kind::ClosedLoop, run).unwrap();
    let location = fmu::resources(name, Kind::ClosedLoop, run);
    let fmu = Fmu::try_instantiate_as(fmu_type, interface.guid(), Some(&location), true).unwrap();
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, t0, 1, t1), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    fmu.set_ints(&[("controller", law)]);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), OK, "{:?}", fmu.messages());
    let mut next = f64::NAN;
    if fmu_type == FMI2_MODEL_EXCHANGE {
        next = event(&fmu);
        assert_eq!(fmi2EnterContinuousTimeMode(fmu.c), OK);
    }
    (fmu, next)
}

fn get_states(fmu: &Fmu, n: usize) -> Vec<f64> {
    let mut x = vec![f64::NAN; n];
    assert_eq!(unsafe { fmi2GetContinuousStates(fmu.c, x.as_mut_ptr(), n) }, OK, "{}", fmu.last_message());
    x
}

fn derivatives_at(fmu: &Fmu, t: f64, x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut dx = vec![f64::NAN; n];
    assert_eq!(fmi2SetTime(fmu.c, t), OK);
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), n) }, OK, "{}", fmu.last_message());
    assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), n) }, OK, "t = {t}: {}", fmu.last_message());
    dx
}

/// `x + c k`, as `Coordinates::add_scaled` computes it (`x + k * c`).
fn axpy(x: &[f64], c: f64, k: &[f64]) -> Vec<f64> {
    x.iter().zip(k).map(|(x, k)| x + k * c).collect()
}

/// One classical RK4 step of the Model Exchange closed loop from `t` to `t1` (the stages in
/// the order and with the arithmetic of `Plant::integrate`), then the time event at `t1`;
/// `observe` sees each stage's derivatives. Returns the next event time.
fn rk4_step(fmu: &Fmu, t: f64, t1: f64, x: &mut Vec<f64>, mut observe: impl FnMut(&[f64], &[f64])) -> f64 {
    let h = t1 - t;
    let k1 = derivatives_at(fmu, t, x);
    observe(x, &k1);
    let s2 = axpy(x, 0.5 * h, &k1);
    let k2 = derivatives_at(fmu, t + 0.5 * h, &s2);
    observe(&s2, &k2);
    let s3 = axpy(x, 0.5 * h, &k2);
    let k3 = derivatives_at(fmu, t + 0.5 * h, &s3);
    observe(&s3, &k3);
    let s4 = axpy(x, h, &k3);
    let k4 = derivatives_at(fmu, t1, &s4);
    observe(&s4, &k4);
    let w = h / 6.0;
    let next: Vec<f64> = (0..x.len()).map(|i| x[i] + k1[i] * w + k2[i] * (2.0 * w) + k3[i] * (2.0 * w) + k4[i] * w).collect();
    assert_eq!(fmi2SetTime(fmu.c, t1), OK);
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, next.as_ptr(), next.len()) }, OK);
    let (mut enter, mut terminate) = (1, 1);
    assert_eq!(unsafe { fmi2CompletedIntegratorStep(fmu.c, 1, &mut enter, &mut terminate) }, OK);
    assert_eq!((enter, terminate), (0, 0), "time events are announced by nextEventTime, not here");
    assert_eq!(fmi2EnterEventMode(fmu.c), OK);
    let next_event = event(fmu);
    // A second iteration at the same event changes nothing.
    let tau = fmu.bits(&torque_refs(fmu).iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(event(fmu).to_bits(), next_event.to_bits());
    assert_eq!(fmu.bits(&torque_refs(fmu).iter().map(String::as_str).collect::<Vec<_>>()), tau);
    assert_eq!(fmi2EnterContinuousTimeMode(fmu.c), OK);
    *x = next;
    next_event
}

fn torque_refs(fmu: &Fmu) -> Vec<String> {
    fmu.interface.variables.iter().filter(|v| v.causality == Causality::Output && v.name.starts_with("tau[")).map(|v| v.name.clone()).collect()
}

fn output_names(fmu: &Fmu) -> Vec<String> {
    fmu.interface.variables.iter().filter(|v| v.causality == Causality::Output).map(|v| v.name.clone()).collect()
}

/// The RK4 master over the Model Exchange closed loop against the co-simulation closed loop
/// stepped at its `dt`, `steps` steps from `t0`: every output bit for bit at every step, the
/// event times `t0 + k dt` exactly.
fn rk4_master_is_the_cosimulation(label: &str, run: AnyRunParams, law: i32, t0: f64, steps: u32) {
    let dt = run.dt();
    let t_end = t0 + f64::from(steps + 1) * dt;
    let (me, first_event) = closed_loop(&format!("{label}-me"), &run, FMI2_MODEL_EXCHANGE, law, t0, t_end);
    let (cs, _) = closed_loop(&format!("{label}-cs"), &run, FMI2_CO_SIMULATION, law, t0, t_end);
    assert_eq!(first_event.to_bits(), (t0 + dt).to_bits(), "{label}: the first event after the start's sample");
    let n = me.interface.state_count();
    let outputs = output_names(&me);
    let names: Vec<&str> = outputs.iter().map(String::as_str).collect();
    assert_eq!(me.bits(&names), cs.bits(&names), "{label}: at the start");
    let mut x = get_states(&me, n);
    for k in 0..steps {
        let t = t0 + f64::from(k) * dt;
        let t1 = t0 + f64::from(k + 1) * dt;
        let tau_held = me.bits(&torque_refs(&me).iter().map(String::as_str).collect::<Vec<_>>());
        let next_event = rk4_step(&me, t, t1, &mut x, |_, _| {
            // Between events the torque is the one the last event computed.
            assert_eq!(me.bits(&torque_refs(&me).iter().map(String::as_str).collect::<Vec<_>>()), tau_held, "{label}: the torque moved between events");
        });
        assert_eq!(next_event.to_bits(), (t0 + f64::from(k + 2) * dt).to_bits(), "{label}: event after step {k}");
        assert_eq!(cs.step(t, t1 - t), OK, "{label}: {}", cs.last_message());
        let (a, b) = (me.bits(&names), cs.bits(&names));
        if a != b {
            let diff: Vec<String> = names.iter().zip(a.iter().zip(&b)).filter(|(_, (a, b))| a != b).map(|(n, (a, b))| format!("{n}: {} vs {}", f64::from_bits(*a), f64::from_bits(*b))).collect();
            panic!("{label}, step {k}: Model Exchange and Co-Simulation differ: {diff:?}");
        }
    }
    // The metrics moved (the comparison above is not of two idle runs).
    assert!(me.real("base_energy_integral") > 0.0 && me.real("rms_tracking_error") >= 0.0, "{label}");
}

#[test]
fn rk4_master_reproduces_the_cosimulation_bit_for_bit_planar() {
    for (name, law) in LAWS {
        rk4_master_is_the_cosimulation(&format!("loop-planar-{name}"), RunParams::default().into(), law, 0.0, 400);
    }
    // Off a zero start: the grid is anchored at the start.
    rk4_master_is_the_cosimulation("loop-planar-t0", RunParams::default().into(), 3, 0.37, 100);
}

#[test]
fn rk4_master_reproduces_the_cosimulation_bit_for_bit_spatial7() {
    for (name, law) in LAWS {
        rk4_master_is_the_cosimulation(&format!("loop-spatial7-{name}"), spatial7_run().into(), law, 0.0, 60);
    }
}

/// Between events the derivatives are the plant's under the held torque: the plant FMU's
/// Model Exchange, given that torque as its input, returns the same bits at the same states.
#[test]
fn derivatives_between_events_are_the_plants_under_the_held_torque() {
    let run: AnyRunParams = RunParams::default().into();
    let dt = run.dt();
    let (me, _) = closed_loop("loop-held", &run, FMI2_MODEL_EXCHANGE, 4, 0.0, 1.0);
    let plant_interface = Interface::new(Kind::Plant, &run).unwrap();
    let location = fmu::resources("loop-held-plant", Kind::Plant, &run);
    let plant = Fmu::try_instantiate_as(FMI2_MODEL_EXCHANGE, plant_interface.guid(), Some(&location), true).unwrap();
    assert_eq!(fmi2SetupExperiment(plant.c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi2EnterInitializationMode(plant.c), OK);
    assert_eq!(fmi2ExitInitializationMode(plant.c), OK);
    assert_eq!(unsafe { fmi2NewDiscreteStates(plant.c, &mut empty_info()) }, OK);
    assert_eq!(fmi2EnterContinuousTimeMode(plant.c), OK);
    let n = me.interface.state_count();
    assert_eq!(plant.interface.state_count(), n);
    let mut x = get_states(&me, n);
    let taus = torque_refs(&me);
    let mut changed = 0;
    for k in 0..50u32 {
        let (t, t1) = (f64::from(k) * dt, f64::from(k + 1) * dt);
        let tau: Vec<f64> = taus.iter().map(|name| me.real(name)).collect();
        for (name, v) in taus.iter().zip(&tau) {
            assert_eq!(plant.try_set_real(name, *v), OK);
        }
        rk4_step(&me, t, t1, &mut x, |state, dx| {
            let mut dp = vec![f64::NAN; n];
            assert_eq!(unsafe { fmi2SetContinuousStates(plant.c, state.as_ptr(), n) }, OK);
            assert_eq!(unsafe { fmi2GetDerivatives(plant.c, dp.as_mut_ptr(), n) }, OK);
            assert_eq!(dp.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), dx.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), "step {k}");
        });
        let after: Vec<f64> = taus.iter().map(|name| me.real(name)).collect();
        changed += usize::from(after != tau);
    }
    assert!(changed >= 45, "the events recompute the torque: it changed at {changed} of 50");
}

/// A master that integrates past an event (it should not) has the sample taken at its own
/// time; an event iteration between events changes nothing and announces the same event.
#[test]
fn event_iteration_between_events_and_past_an_event() {
    let run: AnyRunParams = RunParams::default().into();
    let dt = run.dt();
    let (me, first) = closed_loop("loop-between", &run, FMI2_MODEL_EXCHANGE, 3, 0.0, 1.0);
    let n = me.interface.state_count();
    let taus = torque_refs(&me);
    let names: Vec<&str> = taus.iter().map(String::as_str).collect();
    let tau0 = me.bits(&names);
    let x = get_states(&me, n);
    // Half way: a step event of the master's own; nothing is due.
    assert_eq!(fmi2SetTime(me.c, 0.5 * dt), OK);
    assert_eq!(fmi2EnterEventMode(me.c), OK);
    assert_eq!(event(&me).to_bits(), first.to_bits());
    assert_eq!(me.bits(&names), tau0);
    assert_eq!(fmi2EnterContinuousTimeMode(me.c), OK);
    // Past the event at dt (and short of 2 dt): sampled at 1.5 dt, next event 2 dt.
    let mut moved = x.clone();
    moved[3] += 1e-3;
    assert_eq!(fmi2SetTime(me.c, 1.5 * dt), OK);
    assert_eq!(unsafe { fmi2SetContinuousStates(me.c, moved.as_ptr(), n) }, OK);
    assert_eq!(fmi2EnterEventMode(me.c), OK);
    assert_eq!(event(&me).to_bits(), (2.0 * dt).to_bits());
    assert_ne!(me.bits(&names), tau0, "the torque is recomputed at the late event");
}

/// What FMI 2.0 forbids is refused, the instance left as it was.
#[test]
fn wrong_state_null_and_non_finite_calls_are_refused() {
    let run: AnyRunParams = RunParams::default().into();
    let interface = Interface::new(Kind::ClosedLoop, &run).unwrap();
    let location = fmu::resources("loop-refusals", Kind::ClosedLoop, &run);
    let fmu = Fmu::try_instantiate_as(FMI2_MODEL_EXCHANGE, interface.guid(), Some(&location), true).unwrap();
    let n = interface.state_count();
    assert_eq!(n, 2 * (3 + 3));
    let mut info = empty_info();
    assert_eq!(unsafe { fmi2NewDiscreteStates(fmu.c, &mut info) }, ERROR, "not before initialization");
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    assert_eq!(unsafe { fmi2NewDiscreteStates(fmu.c, &mut info) }, ERROR, "not in initialization mode");
    assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
    // Event mode.
    let x = get_states(&fmu, n);
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), n) }, ERROR, "states are set in continuous-time mode only");
    assert_eq!(fmi2DoStep(fmu.c, 0.0, 1e-3, 1), ERROR, "a Co-Simulation function");
    assert_eq!(unsafe { fmi2NewDiscreteStates(fmu.c, std::ptr::null_mut()) }, ERROR);
    let first = event(&fmu);
    assert_eq!(first, 1e-3);
    assert_eq!(fmi2EnterContinuousTimeMode(fmu.c), OK);
    assert_eq!(unsafe { fmi2NewDiscreteStates(fmu.c, &mut info) }, ERROR, "only in event mode");
    assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, std::ptr::null_mut(), n) }, ERROR);
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, std::ptr::null(), n) }, ERROR);
    let mut short = vec![0.0; n - 1];
    assert_eq!(unsafe { fmi2GetContinuousStates(fmu.c, short.as_mut_ptr(), n - 1) }, ERROR);
    let mut bad = x.clone();
    bad[2] = f64::NAN;
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, bad.as_ptr(), n) }, ERROR);
    bad[2] = f64::INFINITY;
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, bad.as_ptr(), n) }, ERROR);
    assert_eq!(get_states(&fmu, n), x, "a refused state leaves the states as they were");
    assert_eq!(fmi2SetTime(fmu.c, f64::NAN), ERROR);
    assert_eq!(fmu.try_set_real("x_d", f64::NAN), ERROR);
    assert_eq!(fmu.try_set_real("der(qd_m[1])", 1.0), ERROR);
    assert_eq!(fmu.try_set_real("Kp", 1.0), ERROR, "a parameter after initialization");
    let mut z = [0.0];
    assert_eq!(unsafe { fmi2GetEventIndicators(fmu.c, z.as_mut_ptr(), 1) }, ERROR, "no event indicators");
    // A state past the divergence bounds: no derivatives (Discard), nothing written.
    let mut far = x.clone();
    far[0] = 5.0;
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, far.as_ptr(), n) }, OK);
    let mut dx = vec![7.0; n];
    assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), n) }, fmu::DISCARD);
    assert!(dx.iter().all(|v| *v == 7.0));
    // An event there: the controller cannot judge it; the master is asked to terminate.
    assert_eq!(fmi2SetTime(fmu.c, first), OK);
    assert_eq!(fmi2EnterEventMode(fmu.c), OK);
    let mut info = empty_info();
    let status = unsafe { fmi2NewDiscreteStates(fmu.c, &mut info) };
    assert!(status == OK || status == fbrms::fmi::ffi::Status::Warning as c_int, "{status}");
    assert_eq!(fmi2Terminate(fmu.c), OK);
}

/// An input set at an event's time after its sample (here the mount) samples again
/// there, as a co-simulation step's start re-evaluates: the torque equals the co-simulation
/// closed loop's with the same mount set at the same communication point, bit for bit.
#[test]
fn an_input_set_at_the_event_samples_again_as_the_cosimulation_does() {
    let run: AnyRunParams = RunParams::default().into();
    let dt = run.dt();
    let (me, _) = closed_loop("loop-resample-me", &run, FMI2_MODEL_EXCHANGE, 3, 0.0, 1.0);
    let (cs, _) = closed_loop("loop-resample-cs", &run, FMI2_CO_SIMULATION, 3, 0.0, 1.0);
    let n = me.interface.state_count();
    let mut x = get_states(&me, n);
    rk4_step(&me, 0.0, dt, &mut x, |_, _| {});
    assert_eq!(cs.step(0.0, dt), OK);
    let taus = torque_refs(&me);
    let names: Vec<&str> = taus.iter().map(String::as_str).collect();
    let before = me.bits(&names);
    assert_eq!(before, cs.bits(&names));
    assert_eq!(fmi2EnterEventMode(me.c), OK);
    assert_eq!(me.try_set_real("mount_x", 0.01), OK);
    assert_eq!(me.bits(&names), before, "held until the event iteration");
    assert_eq!(event(&me).to_bits(), (2.0 * dt).to_bits());
    assert_eq!(cs.try_set_real("mount_x", 0.01), OK);
    assert_ne!(me.bits(&names), before, "sampled again on the moved mount");
    assert_eq!(me.bits(&names), cs.bits(&names));
}
