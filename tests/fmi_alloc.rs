//! A master's per-step calls (set inputs, fmi2DoStep, get outputs) allocate nothing.

use std::ffi::CString;
use std::ptr::null_mut;

use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{CallbackFunctions, FMI2_CO_SIMULATION};
use fbrms::fmi::variables::Causality;

#[path = "common/counting_allocator.rs"]
mod counting_allocator;
use counting_allocator::allocations_in;

#[test]
fn per_step_calls_allocate_nothing() {
    for (law, source) in [(3, 0), (2, 1)] {
        let callbacks = CallbackFunctions { logger: None, allocate_memory: None, free_memory: None, step_finished: None, component_environment: null_mut() };
        let g = CString::new(Interface::default_of(Kind::ClosedLoop).guid()).unwrap();
        let c = unsafe { fmi2Instantiate(c"alloc".as_ptr(), FMI2_CO_SIMULATION, g.as_ptr(), c"file:///tmp".as_ptr(), &callbacks, 0, 0) };
        let ints = [Interface::default_of(Kind::ClosedLoop).by_name("controller").unwrap().value_reference, Interface::default_of(Kind::ClosedLoop).by_name("reference_source").unwrap().value_reference];
        unsafe {
            assert_eq!(fmi2SetInteger(c, ints.as_ptr(), 2, [law, source].as_ptr()), 0);
            assert_eq!(fmi2EnterInitializationMode(c), 0);
            assert_eq!(fmi2ExitInitializationMode(c), 0);
        }
        let inputs: Vec<u32> = Interface::default_of(Kind::ClosedLoop).variables.iter().filter(|v| v.causality == Causality::Input).map(|v| v.value_reference).collect();
        let outputs: Vec<u32> = Interface::default_of(Kind::ClosedLoop).variables.iter().filter(|v| v.causality == Causality::Output).map(|v| v.value_reference).collect();
        let mut input_values: Vec<f64> = inputs.iter().map(|_| 0.0).collect();
        let mut output_values = vec![0.0; outputs.len()];
        unsafe { fmi2GetReal(c, inputs.as_ptr(), inputs.len(), input_values.as_mut_ptr()) };
        let mut status = 0;
        let (count, ()) = allocations_in(|| {
            for k in 0..200u32 {
                let t = f64::from(k) * 1e-3;
                input_values[6] = 0.1 * f64::from(k % 7); // F_base_x changes every step
                input_values[0] += 1e-6; // so does x_d
                status |= unsafe { fmi2SetReal(c, inputs.as_ptr(), inputs.len(), input_values.as_ptr()) };
                status |= fmi2DoStep(c, t, f64::from(k + 1) * 1e-3 - t, 1);
                status |= unsafe { fmi2GetReal(c, outputs.as_ptr(), outputs.len(), output_values.as_mut_ptr()) };
            }
        });
        assert_eq!(status, 0);
        assert_eq!(count, 0, "law {law}, reference source {source}: {count} allocations in 200 steps");
        unsafe { fmi2FreeInstance(c) };
    }
}
