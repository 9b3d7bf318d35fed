//! A master's per-step calls (set inputs, fmi2DoStep, get outputs) allocate nothing, for
//! every kind of FMU; nor do a Model Exchange master's per-evaluation calls on the plant
//! (set time, states and inputs, get derivatives and outputs, completed integrator step).

use std::ffi::CString;
use std::ptr::null_mut;

use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{CallbackFunctions, FMI2_CO_SIMULATION, FMI2_MODEL_EXCHANGE};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::variables::Causality;

#[path = "common/counting_allocator.rs"]
mod counting_allocator;
use counting_allocator::allocations_in;

#[test]
fn per_step_calls_allocate_nothing() {
    // (kind, law, reference source): the plant and the station have neither.
    let cases = [(Kind::ClosedLoop, Some((3, 0))), (Kind::ClosedLoop, Some((2, 1))), (Kind::Controller, Some((3, 0))), (Kind::Controller, Some((2, 1))), (Kind::Plant, None), (Kind::Station, None)];
    for (kind, law_and_source) in cases {
        let interface = Interface::default_of(kind);
        let vrs = |causality: Causality| -> Vec<u32> { interface.variables.iter().filter(|v| v.causality == causality).map(|v| v.value_reference).collect() };
        let callbacks = CallbackFunctions { logger: None, allocate_memory: None, free_memory: None, step_finished: None, component_environment: null_mut() };
        let g = CString::new(interface.guid()).unwrap();
        let c = unsafe { fmi2Instantiate(c"alloc".as_ptr(), FMI2_CO_SIMULATION, g.as_ptr(), c"file:///tmp".as_ptr(), &callbacks, 0, 0) };
        assert!(!c.is_null());
        if let Some((law, source)) = law_and_source {
            let ints = [interface.by_name("controller").unwrap().value_reference, interface.by_name("reference_source").unwrap().value_reference];
            assert_eq!(unsafe { fmi2SetInteger(c, ints.as_ptr(), 2, [law, source].as_ptr()) }, 0);
        }
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        let (inputs, outputs) = (vrs(Causality::Input), vrs(Causality::Output));
        let mut start = vec![0.0; inputs.len()];
        unsafe { fmi2GetReal(c, inputs.as_ptr(), inputs.len(), start.as_mut_ptr()) };
        let mut input_values = start.clone();
        let mut output_values = vec![0.0; outputs.len()];
        let mut status = 0;
        let (count, ()) = allocations_in(|| {
            for k in 0..200u32 {
                let t = f64::from(k) * 1e-3;
                // Every input changes every step, a little.
                for (v, s) in input_values.iter_mut().zip(&start) {
                    *v = s + 1e-6 * f64::from(k % 7);
                }
                status |= unsafe { fmi2SetReal(c, inputs.as_ptr(), inputs.len(), input_values.as_ptr()) };
                status |= fmi2DoStep(c, t, f64::from(k + 1) * 1e-3 - t, 1);
                status |= unsafe { fmi2GetReal(c, outputs.as_ptr(), outputs.len(), output_values.as_mut_ptr()) };
            }
        });
        assert_eq!(status, 0);
        assert_eq!(count, 0, "{kind:?} {law_and_source:?}: {count} allocations in 200 steps");
        unsafe { fmi2FreeInstance(c) };
    }
}

#[test]
fn model_exchange_evaluations_allocate_nothing() {
    for kind in [Kind::Plant, Kind::Station] {
        model_exchange_evaluations_of(kind);
    }
}

/// 200 stages of an implicit solver (time, states, inputs, derivatives, outputs, the
/// Jacobian-vector product over every state and input) allocate nothing.
fn model_exchange_evaluations_of(kind: Kind) {
    let interface = Interface::default_of(kind);
    let n = interface.state_count();
    let vrs = |causality: Causality| -> Vec<u32> { interface.variables.iter().filter(|v| v.causality == causality).map(|v| v.value_reference).collect() };
    let callbacks = CallbackFunctions { logger: None, allocate_memory: None, free_memory: None, step_finished: None, component_environment: null_mut() };
    let g = CString::new(interface.guid()).unwrap();
    let c = unsafe { fmi2Instantiate(c"alloc-me".as_ptr(), FMI2_MODEL_EXCHANGE, g.as_ptr(), c"file:///tmp".as_ptr(), &callbacks, 0, 0) };
    assert!(!c.is_null());
    assert_eq!(fmi2EnterInitializationMode(c), 0);
    assert_eq!(fmi2ExitInitializationMode(c), 0);
    assert_eq!(fmi2EnterContinuousTimeMode(c), 0);
    let (inputs, outputs) = (vrs(Causality::Input), vrs(Causality::Output));
    let mut start = vec![0.0; inputs.len()];
    unsafe { fmi2GetReal(c, inputs.as_ptr(), inputs.len(), start.as_mut_ptr()) };
    let mut input_values = start.clone();
    let mut output_values = vec![0.0; outputs.len()];
    let mut x0 = vec![0.0; n];
    unsafe { fmi2GetContinuousStates(c, x0.as_mut_ptr(), n) };
    let (mut x, mut dx) = (x0.clone(), vec![0.0; n]);
    let (mut enter, mut terminate) = (0, 0);
    let mut status = 0;
    let der: Vec<u32> = interface.variables.iter().filter(|v| v.derivative_of.is_some()).map(|v| v.value_reference).collect();
    let knowns: Vec<u32> = interface.variables.iter().filter_map(|v| v.derivative_of).chain(inputs.iter().copied()).collect();
    let seed: Vec<f64> = (0..knowns.len()).map(|i| 0.1 + 0.01 * i as f64).collect();
    let mut tangent = vec![0.0; n];
    let (count, ()) = allocations_in(|| {
        for k in 0..200u32 {
            // What an explicit solver does per stage: time, states, (inputs), derivatives.
            status |= fmi2SetTime(c, f64::from(k) * 1e-4);
            for (i, v) in x.iter_mut().enumerate() {
                *v = x0[i] + 1e-5 * f64::from((k + i as u32) % 5);
            }
            status |= unsafe { fmi2SetContinuousStates(c, x.as_ptr(), n) };
            for (v, s) in input_values.iter_mut().zip(&start) {
                *v = s + 1e-6 * f64::from(k % 7);
            }
            status |= unsafe { fmi2SetReal(c, inputs.as_ptr(), inputs.len(), input_values.as_ptr()) };
            status |= unsafe { fmi2GetDerivatives(c, dx.as_mut_ptr(), n) };
            status |= unsafe { fmi2GetDirectionalDerivative(c, der.as_ptr(), n, knowns.as_ptr(), knowns.len(), seed.as_ptr(), tangent.as_mut_ptr()) };
            status |= unsafe { fmi2GetReal(c, outputs.as_ptr(), outputs.len(), output_values.as_mut_ptr()) };
            status |= unsafe { fmi2CompletedIntegratorStep(c, 1, &mut enter, &mut terminate) };
        }
    });
    assert_eq!(status, 0, "{kind:?}");
    assert!(dx.iter().chain(&tangent).all(|v| v.is_finite()));
    assert!(tangent.iter().any(|v| *v != 0.0));
    assert_eq!(count, 0, "{kind:?}: {count} allocations in 200 Model Exchange evaluations");
    unsafe { fmi2FreeInstance(c) };
}

/// The closed loop's Model Exchange: per stage (time, states, inputs, derivatives, outputs)
/// and per time event (event mode, the controller's sample in fmi2NewDiscreteStates,
/// continuous-time mode) nothing is allocated, for every law.
#[test]
fn closed_loop_model_exchange_evaluations_and_events_allocate_nothing() {
    use fbrms::fmi::ffi::EventInfo;
    let interface = Interface::default_of(Kind::ClosedLoop);
    let n = interface.state_count();
    let vrs = |causality: Causality| -> Vec<u32> { interface.variables.iter().filter(|v| v.causality == causality).map(|v| v.value_reference).collect() };
    for law in 0..5 {
        let callbacks = CallbackFunctions { logger: None, allocate_memory: None, free_memory: None, step_finished: None, component_environment: null_mut() };
        let g = CString::new(interface.guid()).unwrap();
        let c = unsafe { fmi2Instantiate(c"alloc-loop-me".as_ptr(), FMI2_MODEL_EXCHANGE, g.as_ptr(), c"file:///tmp".as_ptr(), &callbacks, 0, 0) };
        assert!(!c.is_null());
        let law_vr = interface.by_name("controller").unwrap().value_reference;
        assert_eq!(unsafe { fmi2SetInteger(c, &law_vr, 1, &law) }, 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        let mut info = EventInfo { new_discrete_states_needed: 0, terminate_simulation: 0, nominals_of_continuous_states_changed: 0, values_of_continuous_states_changed: 0, next_event_time_defined: 0, next_event_time: 0.0 };
        assert_eq!(unsafe { fmi2NewDiscreteStates(c, &mut info) }, 0);
        assert_eq!(fmi2EnterContinuousTimeMode(c), 0);
        let (inputs, outputs) = (vrs(Causality::Input), vrs(Causality::Output));
        let mut start = vec![0.0; inputs.len()];
        unsafe { fmi2GetReal(c, inputs.as_ptr(), inputs.len(), start.as_mut_ptr()) };
        let mut input_values = start.clone();
        let mut output_values = vec![0.0; outputs.len()];
        let mut x = vec![0.0; n];
        unsafe { fmi2GetContinuousStates(c, x.as_mut_ptr(), n) };
        let mut dx = vec![0.0; n];
        let (mut enter, mut terminate) = (0, 0);
        let mut status = 0;
        let mut events = 0;
        let (count, ()) = allocations_in(|| {
            // Explicit Euler at 1e-4 s with an event every 10 steps (dt = 1e-3 s).
            for k in 0..300u32 {
                status |= fmi2SetTime(c, f64::from(k) * 1e-4);
                status |= unsafe { fmi2SetContinuousStates(c, x.as_ptr(), n) };
                for (v, s) in input_values.iter_mut().zip(&start) {
                    *v = s + 1e-7 * f64::from(k % 3);
                }
                status |= unsafe { fmi2SetReal(c, inputs.as_ptr(), inputs.len(), input_values.as_ptr()) };
                status |= unsafe { fmi2GetDerivatives(c, dx.as_mut_ptr(), n) };
                status |= unsafe { fmi2GetReal(c, outputs.as_ptr(), outputs.len(), output_values.as_mut_ptr()) };
                for (xi, di) in x.iter_mut().zip(&dx) {
                    *xi += 1e-4 * di;
                }
                status |= unsafe { fmi2CompletedIntegratorStep(c, 1, &mut enter, &mut terminate) };
                let t1 = f64::from(k + 1) * 1e-4;
                if info.next_event_time_defined != 0 && t1 >= info.next_event_time - 1e-12 {
                    status |= fmi2SetTime(c, info.next_event_time);
                    status |= unsafe { fmi2SetContinuousStates(c, x.as_ptr(), n) };
                    status |= fmi2EnterEventMode(c);
                    status |= unsafe { fmi2NewDiscreteStates(c, &mut info) };
                    status |= fmi2EnterContinuousTimeMode(c);
                    events += 1;
                }
            }
        });
        assert_eq!(status, 0, "law {law}");
        assert!(events >= 29 && info.terminate_simulation == 0, "law {law}: {events} events");
        assert_eq!(count, 0, "law {law}: {count} allocations in 300 Model Exchange evaluations and {events} events");
        unsafe { fmi2FreeInstance(c) };
    }
}
