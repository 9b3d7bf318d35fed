//! The FMI 2.0 common and co-simulation functions with their C signatures. Each body runs
//! inside `catch_unwind`; a component or FMU-state pointer is used only when this library
//! handed it out and has not freed it (a registry of live pointers), so a stale or foreign
//! pointer gives `fmi2Error` instead of undefined behaviour.
#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Mutex, MutexGuard};

use super::ffi::*;
use super::instance::{Instance, ModelState, Phase};
use super::interface::Interface;
use super::logging::{emit, Category, Log};
use super::saved_state;
use super::variables::VarType;

/// Live instances and FMU states (addresses), with the owner of each state.
static INSTANCES: Mutex<Vec<usize>> = Mutex::new(Vec::new());
static STATES: Mutex<Vec<(usize, usize)>> = Mutex::new(Vec::new());

fn lock<T>(m: &'static Mutex<T>) -> MutexGuard<'static, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn is_live_instance(c: Fmi2Component) -> bool {
    !c.is_null() && lock(&INSTANCES).contains(&(c as usize))
}

fn is_live_state(s: Fmi2FmuState) -> bool {
    !s.is_null() && lock(&STATES).iter().any(|(p, _)| *p == s as usize)
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| payload.downcast_ref::<String>().cloned()).unwrap_or_else(|| "unknown panic".into())
}

/// Runs `body` on a live instance. A panic marks the instance fatal: its invariants can no
/// longer be trusted, and only `fmi2FreeInstance` is accepted afterwards.
fn with_instance(c: Fmi2Component, function: &str, body: impl FnOnce(&mut Instance) -> Status) -> c_int {
    if !is_live_instance(c) {
        return Status::Error as c_int;
    }
    // SAFETY: `c` is a live `Box<Instance>` made by fmi2Instantiate (checked above); FMI
    // forbids concurrent calls on one instance, so this is the only reference.
    let instance = unsafe { &mut *(c as *mut Instance) };
    if instance.phase() == Phase::Fatal {
        instance.refuse(function, "the instance is in the fatal state; only fmi2FreeInstance is allowed");
        return Status::Error as c_int;
    }
    match catch_unwind(AssertUnwindSafe(|| body(instance))) {
        Ok(status) => status as c_int,
        Err(payload) => {
            let instance = unsafe { &mut *(c as *mut Instance) };
            instance.state.phase = Phase::Fatal;
            instance.log.log(Status::Fatal, Category::Error, &format!("{function}: internal error ({}); the instance is unusable", panic_text(&*payload)));
            Status::Fatal as c_int
        }
    }
}

/// A slice from a C array; `None` for a null pointer with a non-zero length.
unsafe fn slice<'a, T>(ptr: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if ptr.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(ptr, n))
    }
}

unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if ptr.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(ptr, n))
    }
}

fn is_real(t: &VarType) -> bool {
    matches!(t, VarType::Real)
}

fn is_integer(t: &VarType) -> bool {
    matches!(t, VarType::Enumeration(_))
}

fn is_none(_: &VarType) -> bool {
    false
}

// ---------------------------------------------------------------- common functions

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(c: Fmi2Component, logging_on: Fmi2Boolean, n_categories: usize, categories: *const Fmi2String) -> c_int {
    with_instance(c, "fmi2SetDebugLogging", |inst| {
        let Some(names) = slice(categories, n_categories) else { return inst.refuse("fmi2SetDebugLogging", "categories is NULL") };
        let mut parsed = Vec::with_capacity(names.len());
        for &name in names {
            if name.is_null() {
                return inst.refuse("fmi2SetDebugLogging", "a category name is NULL");
            }
            let text = CStr::from_ptr(name).to_string_lossy();
            match Category::from_name(&text) {
                Some(cat) => parsed.push(cat),
                None => return inst.refuse("fmi2SetDebugLogging", &format!("unknown log category `{text}`")),
            }
        }
        let on = logging_on != FMI2_FALSE;
        if parsed.is_empty() {
            inst.log.set_all(on);
        } else {
            for cat in parsed {
                inst.log.set(cat, on);
            }
        }
        Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: Fmi2String,
    fmu_type: c_int,
    fmu_guid: Fmi2String,
    resource_location: Fmi2String,
    functions: *const CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // The callbacks are valid only during this call: copy them.
        let callbacks = *functions;
        let name = if instance_name.is_null() { None } else { Some(CStr::from_ptr(instance_name).to_owned()) };
        let fail = |text: &str| {
            if let Some(logger) = callbacks.logger {
                let shown = name.clone().unwrap_or_else(|| CString::new("?").expect("no NUL"));
                // SAFETY: the callbacks are the master's, valid during this call.
                unsafe { emit(logger, callbacks.component_environment, &shown, Status::Error, Category::Error, &format!("fmi2Instantiate: {text}")) };
            }
            std::ptr::null_mut()
        };
        let Some(name) = name.clone().filter(|n| !n.as_bytes().is_empty()) else { return fail("instanceName is NULL or empty") };
        if fmu_type != FMI2_CO_SIMULATION {
            return fail(&format!("this FMU supports co-simulation only (fmi2CoSimulation = 1), got fmuType {fmu_type}"));
        }
        if fmu_guid.is_null() {
            return fail("fmuGUID is NULL");
        }
        let given = CStr::from_ptr(fmu_guid).to_string_lossy();
        // The kind and the arm come from the FMU's resources/, whose GUID must be the one given.
        let location = if resource_location.is_null() { None } else { Some(CStr::from_ptr(resource_location).to_string_lossy()) };
        let interface = match Interface::for_instantiation(location.as_deref(), &given) {
            Ok(interface) => interface,
            Err(reason) => return fail(&reason),
        };
        let instance = Instance::new(Log::new(callbacks.logger, callbacks.component_environment, name, logging_on != FMI2_FALSE), interface);
        instance.trace(|| format!("fmi2Instantiate: {} ({} links), GUID {given}", instance.interface().kind.model_identifier(), instance.interface().links()));
        let ptr = Box::into_raw(Box::new(instance));
        lock(&INSTANCES).push(ptr as usize);
        ptr as Fmi2Component
    }));
    result.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let removed = {
            let mut live = lock(&INSTANCES);
            match live.iter().position(|p| *p == c as usize) {
                Some(i) => {
                    live.swap_remove(i);
                    true
                }
                None => false,
            }
        };
        if !removed {
            return;
        }
        let owned: Vec<usize> = {
            let mut states = lock(&STATES);
            let (mine, others): (Vec<_>, Vec<_>) = states.drain(..).partition(|(_, owner)| *owner == c as usize);
            *states = others;
            mine.into_iter().map(|(p, _)| p).collect()
        };
        for p in owned {
            drop(Box::from_raw(p as *mut ModelState));
        }
        drop(Box::from_raw(c as *mut Instance));
    }));
}

#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(c: Fmi2Component, tolerance_defined: Fmi2Boolean, tolerance: f64, start_time: f64, stop_time_defined: Fmi2Boolean, stop_time: f64) -> c_int {
    with_instance(c, "fmi2SetupExperiment", |inst| {
        inst.trace(|| format!("fmi2SetupExperiment(tolerance {tolerance_defined}:{tolerance}, start {start_time}, stop {stop_time_defined}:{stop_time})"));
        inst.setup_experiment((tolerance_defined != FMI2_FALSE).then_some(tolerance), start_time, (stop_time_defined != FMI2_FALSE).then_some(stop_time))
    })
}

#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> c_int {
    with_instance(c, "fmi2EnterInitializationMode", |inst| inst.enter_initialization_mode())
}

#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> c_int {
    with_instance(c, "fmi2ExitInitializationMode", |inst| inst.exit_initialization_mode())
}

#[no_mangle]
pub extern "C" fn fmi2Terminate(c: Fmi2Component) -> c_int {
    with_instance(c, "fmi2Terminate", |inst| inst.terminate())
}

#[no_mangle]
pub extern "C" fn fmi2Reset(c: Fmi2Component) -> c_int {
    with_instance(c, "fmi2Reset", |inst| inst.reset())
}

// ---------------------------------------------------------------- get and set

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *mut Fmi2Real) -> c_int {
    with_instance(c, "fmi2GetReal", |inst| {
        let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else { return inst.refuse("fmi2GetReal", "vr or value is NULL") };
        inst.get_values("fmi2GetReal", vrs, is_real, "Real", |i, v| out[i] = v)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *mut Fmi2Integer) -> c_int {
    with_instance(c, "fmi2GetInteger", |inst| {
        let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else { return inst.refuse("fmi2GetInteger", "vr or value is NULL") };
        inst.get_values("fmi2GetInteger", vrs, is_integer, "Integer or Enumeration", |i, v| out[i] = v as Fmi2Integer)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *mut Fmi2Boolean) -> c_int {
    with_instance(c, "fmi2GetBoolean", |inst| {
        let (Some(vrs), Some(_)) = (slice(vr, nvr), slice_mut(value, nvr)) else { return inst.refuse("fmi2GetBoolean", "vr or value is NULL") };
        inst.get_values("fmi2GetBoolean", vrs, is_none, "Boolean (this FMU has none)", |_, _| {})
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *mut Fmi2String) -> c_int {
    with_instance(c, "fmi2GetString", |inst| {
        let (Some(vrs), Some(_)) = (slice(vr, nvr), slice_mut(value, nvr)) else { return inst.refuse("fmi2GetString", "vr or value is NULL") };
        inst.get_values("fmi2GetString", vrs, is_none, "String (this FMU has none)", |_, _| {})
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *const Fmi2Real) -> c_int {
    with_instance(c, "fmi2SetReal", |inst| {
        let (Some(vrs), Some(values)) = (slice(vr, nvr), slice(value, nvr)) else { return inst.refuse("fmi2SetReal", "vr or value is NULL") };
        inst.trace(|| format!("fmi2SetReal({vrs:?}, {values:?})"));
        inst.set_values("fmi2SetReal", vrs, values, is_real, "Real")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *const Fmi2Integer) -> c_int {
    with_instance(c, "fmi2SetInteger", |inst| {
        let (Some(vrs), Some(values)) = (slice(vr, nvr), slice(value, nvr)) else { return inst.refuse("fmi2SetInteger", "vr or value is NULL") };
        let values: Vec<f64> = values.iter().map(|v| f64::from(*v)).collect();
        inst.set_values("fmi2SetInteger", vrs, &values, is_integer, "Integer or Enumeration")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *const Fmi2Boolean) -> c_int {
    with_instance(c, "fmi2SetBoolean", |inst| {
        let (Some(vrs), Some(values)) = (slice(vr, nvr), slice(value, nvr)) else { return inst.refuse("fmi2SetBoolean", "vr or value is NULL") };
        let values: Vec<f64> = values.iter().map(|v| f64::from(*v)).collect();
        inst.set_values("fmi2SetBoolean", vrs, &values, is_none, "Boolean (this FMU has none)")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *const Fmi2String) -> c_int {
    with_instance(c, "fmi2SetString", |inst| {
        let (Some(vrs), Some(_)) = (slice(vr, nvr), slice(value, nvr)) else { return inst.refuse("fmi2SetString", "vr or value is NULL") };
        inst.set_values("fmi2SetString", vrs, &vec![0.0; vrs.len()], is_none, "String (this FMU has none)")
    })
}

// ---------------------------------------------------------------- FMU state

/// Stores `state` in `*slot`: into the FMU state already there (which must be live), or a new one owned by `owner`.
unsafe fn store_state(inst: &Instance, function: &str, owner: Fmi2Component, slot: *mut Fmi2FmuState, state: ModelState) -> Status {
    if slot.is_null() {
        return inst.refuse(function, "the FMUstate pointer is NULL");
    }
    let existing = *slot;
    if existing.is_null() {
        let ptr = Box::into_raw(Box::new(state));
        lock(&STATES).push((ptr as usize, owner as usize));
        *slot = ptr as Fmi2FmuState;
    } else if is_live_state(existing) {
        *(existing as *mut ModelState) = state;
    } else {
        return inst.refuse(function, "*FMUstate is neither NULL nor a live FMU state of this FMU");
    }
    Status::Ok
}

fn saved<'a>(inst: &Instance, function: &str, s: Fmi2FmuState) -> Result<&'a ModelState, Status> {
    if is_live_state(s) {
        // SAFETY: live states are `Box<ModelState>` made by this module.
        Ok(unsafe { &*(s as *const ModelState) })
    } else {
        Err(inst.refuse(function, "FMUstate is NULL or not a live FMU state of this FMU"))
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> c_int {
    with_instance(c, "fmi2GetFMUstate", |inst| match inst.saved() {
        Ok(saved) => store_state(inst, "fmi2GetFMUstate", c, state, saved),
        Err(status) => status,
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> c_int {
    with_instance(c, "fmi2SetFMUstate", |inst| match saved(inst, "fmi2SetFMUstate", state) {
        Ok(s) => inst.restore(s),
        Err(status) => status,
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> c_int {
    with_instance(c, "fmi2FreeFMUstate", |inst| {
        if state.is_null() {
            return inst.refuse("fmi2FreeFMUstate", "the FMUstate pointer is NULL");
        }
        let s = *state;
        if s.is_null() {
            return Status::Ok;
        }
        let removed = {
            let mut states = lock(&STATES);
            states.iter().position(|(p, _)| *p == s as usize).map(|i| states.swap_remove(i))
        };
        if removed.is_none() {
            return inst.refuse("fmi2FreeFMUstate", "not a live FMU state of this FMU");
        }
        drop(Box::from_raw(s as *mut ModelState));
        *state = std::ptr::null_mut();
        Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Fmi2Component, state: Fmi2FmuState, size: *mut usize) -> c_int {
    with_instance(c, "fmi2SerializedFMUstateSize", |inst| {
        if size.is_null() {
            return inst.refuse("fmi2SerializedFMUstateSize", "size is NULL");
        }
        match saved(inst, "fmi2SerializedFMUstateSize", state) {
            Ok(s) => {
                *size = saved_state::serialize(s).len();
                Status::Ok
            }
            Err(status) => status,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(c: Fmi2Component, state: Fmi2FmuState, bytes: *mut Fmi2Byte, size: usize) -> c_int {
    with_instance(c, "fmi2SerializeFMUstate", |inst| {
        let s = match saved(inst, "fmi2SerializeFMUstate", state) {
            Ok(s) => s,
            Err(status) => return status,
        };
        let blob = saved_state::serialize(s);
        if bytes.is_null() || size < blob.len() {
            return inst.refuse("fmi2SerializeFMUstate", &format!("needs a buffer of {} bytes (see fmi2SerializedFMUstateSize), got {size} at {bytes:?}", blob.len()));
        }
        std::ptr::copy_nonoverlapping(blob.as_ptr(), bytes as *mut u8, blob.len());
        Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: Fmi2Component, bytes: *const Fmi2Byte, size: usize, state: *mut Fmi2FmuState) -> c_int {
    with_instance(c, "fmi2DeSerializeFMUstate", |inst| {
        let Some(blob) = slice(bytes as *const u8, size) else { return inst.refuse("fmi2DeSerializeFMUstate", "serializedState is NULL") };
        match saved_state::deserialize(inst.interface(), blob) {
            Ok(s) => store_state(inst, "fmi2DeSerializeFMUstate", c, state, s),
            Err(reason) => inst.refuse("fmi2DeSerializeFMUstate", &format!("refused: {reason}")),
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _v_unknown: *const Fmi2ValueReference,
    _n_unknown: usize,
    _v_known: *const Fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const Fmi2Real,
    _dv_unknown: *mut Fmi2Real,
) -> c_int {
    with_instance(c, "fmi2GetDirectionalDerivative", |inst| inst.refuse("fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative=\"false\")"))
}

// ---------------------------------------------------------------- co-simulation

#[no_mangle]
pub extern "C" fn fmi2SetRealInputDerivatives(c: Fmi2Component, _vr: *const Fmi2ValueReference, _nvr: usize, _order: *const Fmi2Integer, _value: *const Fmi2Real) -> c_int {
    with_instance(c, "fmi2SetRealInputDerivatives", |inst| inst.refuse("fmi2SetRealInputDerivatives", "inputs are held, not interpolated (canInterpolateInputs=\"false\")"))
}

#[no_mangle]
pub extern "C" fn fmi2GetRealOutputDerivatives(c: Fmi2Component, _vr: *const Fmi2ValueReference, _nvr: usize, _order: *const Fmi2Integer, _value: *mut Fmi2Real) -> c_int {
    with_instance(c, "fmi2GetRealOutputDerivatives", |inst| inst.refuse("fmi2GetRealOutputDerivatives", "no output derivatives (maxOutputDerivativeOrder=\"0\")"))
}

#[no_mangle]
pub extern "C" fn fmi2DoStep(c: Fmi2Component, current_communication_point: f64, communication_step_size: f64, _no_set_fmu_state_prior: Fmi2Boolean) -> c_int {
    with_instance(c, "fmi2DoStep", |inst| {
        inst.trace(|| format!("fmi2DoStep(t = {current_communication_point}, h = {communication_step_size})"));
        inst.do_step(current_communication_point, communication_step_size)
    })
}

#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: Fmi2Component) -> c_int {
    with_instance(c, "fmi2CancelStep", |inst| inst.refuse("fmi2CancelStep", "steps run synchronously (canRunAsynchronuously=\"false\"); there is none to cancel"))
}

/// The status kinds that only make sense for asynchronous steps, which this FMU never runs.
fn no_pending_step(inst: &Instance, function: &str) -> Status {
    inst.log.log(Status::Discard, Category::Discard, &format!("{function}: no asynchronous step exists, so this status is not available"));
    Status::Discard
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: Fmi2Component, _kind: c_int, value: *mut c_int) -> c_int {
    with_instance(c, "fmi2GetStatus", |inst| if value.is_null() { inst.refuse("fmi2GetStatus", "value is NULL") } else { no_pending_step(inst, "fmi2GetStatus") })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Real) -> c_int {
    with_instance(c, "fmi2GetRealStatus", |inst| {
        if value.is_null() {
            return inst.refuse("fmi2GetRealStatus", "value is NULL");
        }
        if kind != FMI2_LAST_SUCCESSFUL_TIME {
            return no_pending_step(inst, "fmi2GetRealStatus");
        }
        match inst.last_successful_time() {
            Ok(t) => {
                *value = t;
                Status::Ok
            }
            Err(status) => status,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Fmi2Component, _kind: c_int, value: *mut Fmi2Integer) -> c_int {
    with_instance(c, "fmi2GetIntegerStatus", |inst| if value.is_null() { inst.refuse("fmi2GetIntegerStatus", "value is NULL") } else { no_pending_step(inst, "fmi2GetIntegerStatus") })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Boolean) -> c_int {
    with_instance(c, "fmi2GetBooleanStatus", |inst| {
        if value.is_null() {
            return inst.refuse("fmi2GetBooleanStatus", "value is NULL");
        }
        if kind != FMI2_TERMINATED {
            return no_pending_step(inst, "fmi2GetBooleanStatus");
        }
        match inst.terminated_status() {
            Ok(t) => {
                *value = if t { FMI2_TRUE } else { FMI2_FALSE };
                Status::Ok
            }
            Err(status) => status,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: Fmi2Component, _kind: c_int, value: *mut Fmi2String) -> c_int {
    with_instance(c, "fmi2GetStringStatus", |inst| if value.is_null() { inst.refuse("fmi2GetStringStatus", "value is NULL") } else { no_pending_step(inst, "fmi2GetStringStatus") })
}
