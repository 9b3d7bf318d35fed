//! The FMI 2.0 common, co-simulation and model-exchange functions with their C signatures. Every body runs
//! under the shared [`crate::ffi_guard`], as the C ABI's do: a component or FMU-state pointer
//! is used only while it is a live handle of this library (a stale or foreign pointer gives
//! `fmi2Error` instead of undefined behaviour), arrays are checked for null, alignment and
//! length, and a panic becomes `fmi2Fatal` with the panic's text logged.
//!
//! Thread safety: any number of instances may be used from any threads at once. One
//! instance serves one thread at a time (FMI 2.0 forbids concurrent calls on it); a call
//! made while another thread is inside a call on the same instance is refused with
//! `fmi2Error` (not logged: the logger belongs to the busy call), never a data race.
#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use std::ffi::{c_char, c_int, CStr, CString};

use super::ffi::*;
use super::instance::{FmuType, Instance, ModelState, Phase};
use super::interface::Interface;
use super::logging::{emit, Category, Log};
use super::saved_state;
use super::variables::VarType;
use crate::ffi_guard::{self, Access, Kind, Lease, Refusal};
use crate::limits::{self, MAX_VALUE_REFERENCES};

/// Largest serialized FMU state accepted (a real one is a few kilobytes).
const MAX_SERIALIZED_STATE_BYTES: usize = 1 << 26;

/// Runs `body` on a live instance. A panic marks the instance fatal: its invariants can no
/// longer be trusted, and only `fmi2FreeInstance` is accepted afterwards.
fn with_instance(c: Fmi2Component, function: &str, body: impl FnOnce(&mut Instance) -> Status) -> c_int {
    let Ok(_lease) = ffi_guard::lease(c, Kind::FmuInstance, Access::Write, "c") else {
        return Status::Error as c_int;
    };
    // SAFETY: `c` is a live `Box<Instance>` made by fmi2Instantiate (checked above), and the
    // write lease makes this the only reference until it is dropped.
    let instance = unsafe { &mut *(c as *mut Instance) };
    if instance.phase() == Phase::Fatal {
        instance.refuse(function, "the instance is in the fatal state; only fmi2FreeInstance is allowed");
        return Status::Error as c_int;
    }
    match ffi_guard::catch(|| body(instance)) {
        Ok(status) => status as c_int,
        Err(text) => {
            let instance = unsafe { &mut *(c as *mut Instance) };
            instance.state.phase = Phase::Fatal;
            let _ = ffi_guard::catch(|| instance.log.log(Status::Fatal, Category::Error, &format!("{function}: internal error ({text}); the instance is unusable")));
            Status::Fatal as c_int
        }
    }
}

/// A C array argument of `n` entries, checked by the guard (NULL allowed for `n` = 0).
unsafe fn slice<'a, T>(ptr: *const T, n: usize, name: &'static str) -> Result<&'a [T], Refusal> {
    ffi_guard::slice(ptr, n, name, MAX_VALUE_REFERENCES)
}

unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, name: &'static str) -> Result<&'a mut [T], Refusal> {
    ffi_guard::slice_mut(ptr, n, name, MAX_VALUE_REFERENCES)
}

/// Both array arguments, or the refusal of the first bad one (logged).
fn both<A, B>(inst: &Instance, function: &str, a: Result<A, Refusal>, b: Result<B, Refusal>) -> Result<(A, B), Status> {
    match (a, b) {
        (Ok(a), Ok(b)) => Ok((a, b)),
        (Err(r), _) | (_, Err(r)) => Err(inst.refuse(function, &r.to_string())),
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
        let names = match slice(categories, n_categories, "categories") {
            Ok(names) => names,
            Err(r) => return inst.refuse("fmi2SetDebugLogging", &r.to_string()),
        };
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
    let result = ffi_guard::catch(|| {
        if functions.is_null() || !functions.is_aligned() {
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
        let fmu_type = match fmu_type {
            FMI2_CO_SIMULATION => FmuType::CoSimulation,
            FMI2_MODEL_EXCHANGE => FmuType::ModelExchange,
            other => return fail(&format!("fmuType {other} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)")),
        };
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
        if fmu_type == FmuType::ModelExchange && !interface.kind.has_model_exchange() {
            return fail(&format!("{} provides Co-Simulation only (fmi2CoSimulation = 1), not Model Exchange", interface.label()));
        }
        let instance = Instance::new(Log::new(callbacks.logger, callbacks.component_environment, name, logging_on != FMI2_FALSE), interface, fmu_type);
        instance.trace(|| format!("fmi2Instantiate: {} for {}, GUID {given}", instance.interface().label(), fmu_type.name()));
        let ptr = Box::into_raw(Box::new(instance));
        ffi_guard::register(ptr, Kind::FmuInstance, std::ptr::null());
        ptr as Fmi2Component
    });
    result.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    let _ = ffi_guard::catch(|| {
        // Not live (already freed, foreign) or in use by another thread: leave it alone.
        let Ok(states) = ffi_guard::unregister(c, Kind::FmuInstance, "c") else { return };
        for p in ffi_guard::release_children(states) {
            drop(Box::from_raw(p as *mut ModelState));
        }
        drop(Box::from_raw(c as *mut Instance));
    });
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
        let (vrs, out) = match both(inst, "fmi2GetReal", slice(vr, nvr, "vr"), slice_mut(value, nvr, "value")) {
            Ok(pair) => pair,
            Err(status) => return status,
        };
        inst.get_values("fmi2GetReal", vrs, is_real, "Real", |i, v| out[i] = v)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *mut Fmi2Integer) -> c_int {
    with_instance(c, "fmi2GetInteger", |inst| {
        let (vrs, out) = match both(inst, "fmi2GetInteger", slice(vr, nvr, "vr"), slice_mut(value, nvr, "value")) {
            Ok(pair) => pair,
            Err(status) => return status,
        };
        inst.get_values("fmi2GetInteger", vrs, is_integer, "Integer or Enumeration", |i, v| out[i] = v as Fmi2Integer)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *mut Fmi2Boolean) -> c_int {
    with_instance(c, "fmi2GetBoolean", |inst| {
        let (vrs, _) = match both(inst, "fmi2GetBoolean", slice(vr, nvr, "vr"), slice_mut(value, nvr, "value")) {
            Ok(pair) => pair,
            Err(status) => return status,
        };
        inst.get_values("fmi2GetBoolean", vrs, is_none, "Boolean (this FMU has none)", |_, _| {})
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *mut Fmi2String) -> c_int {
    with_instance(c, "fmi2GetString", |inst| {
        let (vrs, _) = match both(inst, "fmi2GetString", slice(vr, nvr, "vr"), slice_mut(value, nvr, "value")) {
            Ok(pair) => pair,
            Err(status) => return status,
        };
        inst.get_values("fmi2GetString", vrs, is_none, "String (this FMU has none)", |_, _| {})
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *const Fmi2Real) -> c_int {
    with_instance(c, "fmi2SetReal", |inst| {
        let (vrs, values) = match both(inst, "fmi2SetReal", slice(vr, nvr, "vr"), slice(value, nvr, "value")) {
            Ok(pair) => pair,
            Err(status) => return status,
        };
        inst.trace(|| format!("fmi2SetReal({vrs:?}, {values:?})"));
        inst.set_values("fmi2SetReal", vrs, values, is_real, "Real")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *const Fmi2Integer) -> c_int {
    with_instance(c, "fmi2SetInteger", |inst| {
        let (vrs, values) = match both(inst, "fmi2SetInteger", slice(vr, nvr, "vr"), slice(value, nvr, "value")) {
            Ok(pair) => pair,
            Err(status) => return status,
        };
        let values: Vec<f64> = values.iter().map(|v| f64::from(*v)).collect();
        inst.set_values("fmi2SetInteger", vrs, &values, is_integer, "Integer or Enumeration")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *const Fmi2Boolean) -> c_int {
    with_instance(c, "fmi2SetBoolean", |inst| {
        let (vrs, values) = match both(inst, "fmi2SetBoolean", slice(vr, nvr, "vr"), slice(value, nvr, "value")) {
            Ok(pair) => pair,
            Err(status) => return status,
        };
        let values: Vec<f64> = values.iter().map(|v| f64::from(*v)).collect();
        inst.set_values("fmi2SetBoolean", vrs, &values, is_none, "Boolean (this FMU has none)")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: *const Fmi2String) -> c_int {
    with_instance(c, "fmi2SetString", |inst| {
        let (vrs, _) = match both(inst, "fmi2SetString", slice(vr, nvr, "vr"), slice(value, nvr, "value")) {
            Ok(pair) => pair,
            Err(status) => return status,
        };
        inst.set_values("fmi2SetString", vrs, &vec![0.0; vrs.len()], is_none, "String (this FMU has none)")
    })
}

// ---------------------------------------------------------------- FMU state

/// Stores `state` in `*slot`: into the FMU state already there (which must be live), or a new one owned by `owner`.
unsafe fn store_state(inst: &Instance, function: &str, owner: Fmi2Component, slot: *mut Fmi2FmuState, state: ModelState) -> Status {
    if let Err(r) = ffi_guard::check_ptr(slot, "FMUstate") {
        return inst.refuse(function, &r.to_string());
    }
    let existing = *slot;
    if existing.is_null() {
        let ptr = Box::into_raw(Box::new(state));
        ffi_guard::register(ptr, Kind::FmuState, owner);
        *slot = ptr as Fmi2FmuState;
        return Status::Ok;
    }
    match ffi_guard::lease(existing, Kind::FmuState, Access::Write, "*FMUstate") {
        Ok(_lease) => {
            *(existing as *mut ModelState) = state;
            Status::Ok
        }
        Err(r) => inst.refuse(function, &format!("{r}; pass NULL in *FMUstate for a new state")),
    }
}

/// A live FMU state, leased for reading while the lease lives.
fn saved<'a>(inst: &Instance, function: &str, s: Fmi2FmuState) -> Result<(Lease, &'a ModelState), Status> {
    match ffi_guard::lease(s, Kind::FmuState, Access::Read, "FMUstate") {
        // SAFETY: live FMU states are `Box<ModelState>` made by this module; the lease keeps it alive.
        Ok(lease) => Ok((lease, unsafe { &*(s as *const ModelState) })),
        Err(r) => Err(inst.refuse(function, &r.to_string())),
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
        Ok((_lease, s)) => inst.restore(s),
        Err(status) => status,
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> c_int {
    with_instance(c, "fmi2FreeFMUstate", |inst| {
        if let Err(r) = ffi_guard::check_ptr(state, "FMUstate") {
            return inst.refuse("fmi2FreeFMUstate", &r.to_string());
        }
        let s = *state;
        if s.is_null() {
            return Status::Ok;
        }
        if let Err(r) = ffi_guard::unregister(s, Kind::FmuState, "*FMUstate") {
            return inst.refuse("fmi2FreeFMUstate", &r.to_string());
        }
        drop(Box::from_raw(s as *mut ModelState));
        *state = std::ptr::null_mut();
        Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Fmi2Component, state: Fmi2FmuState, size: *mut usize) -> c_int {
    with_instance(c, "fmi2SerializedFMUstateSize", |inst| {
        if let Err(r) = ffi_guard::check_ptr(size, "size") {
            return inst.refuse("fmi2SerializedFMUstateSize", &r.to_string());
        }
        match saved(inst, "fmi2SerializedFMUstateSize", state) {
            Ok((_lease, s)) => {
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
        let (_lease, s) = match saved(inst, "fmi2SerializeFMUstate", state) {
            Ok(pair) => pair,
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
        let blob = match ffi_guard::slice(bytes as *const u8, size, "serializedState", MAX_SERIALIZED_STATE_BYTES) {
            Ok(blob) => blob,
            Err(r) => return inst.refuse("fmi2DeSerializeFMUstate", &r.to_string()),
        };
        match saved_state::deserialize(inst.interface(), blob) {
            Ok(s) => store_state(inst, "fmi2DeSerializeFMUstate", c, state, s),
            Err(reason) => inst.refuse("fmi2DeSerializeFMUstate", &format!("refused: {reason}")),
        }
    })
}

/// # Safety
/// `v_unknown` and `dv_unknown` must hold `n_unknown` entries, `v_known` and `dv_known`
/// `n_known` (checked for NULL and alignment, not for length).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    v_unknown: *const Fmi2ValueReference,
    n_unknown: usize,
    v_known: *const Fmi2ValueReference,
    n_known: usize,
    dv_known: *const Fmi2Real,
    dv_unknown: *mut Fmi2Real,
) -> c_int {
    const F: &str = "fmi2GetDirectionalDerivative";
    with_instance(c, F, |inst| {
        // SAFETY: the caller's arrays, checked for NULL and alignment by `slice`/`slice_mut`.
        let knowns = both(inst, F, slice(v_known, n_known, "vKnown_ref"), slice(dv_known, n_known, "dvKnown"));
        let unknowns = both(inst, F, slice(v_unknown, n_unknown, "vUnknown_ref"), slice_mut(dv_unknown, n_unknown, "dvUnknown"));
        match (knowns, unknowns) {
            (Ok((vk, dk)), Ok((vu, du))) => inst.get_directional_derivative(vu, vk, dk, du),
            (Err(status), _) | (_, Err(status)) => status,
        }
    })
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
        if communication_step_size.is_finite() && communication_step_size > 0.0 {
            if let Err(e) = limits::check_steps("communication step", communication_step_size, inst.state.params.run.dt()) {
                return inst.refuse("fmi2DoStep", &e.to_string());
            }
        }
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
    with_instance(c, "fmi2GetStatus", |inst| if let Err(r) = ffi_guard::check_ptr(value, "value") { inst.refuse("fmi2GetStatus", &r.to_string()) } else { no_pending_step(inst, "fmi2GetStatus") })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Real) -> c_int {
    with_instance(c, "fmi2GetRealStatus", |inst| {
        if let Err(r) = ffi_guard::check_ptr(value, "value") {
            return inst.refuse("fmi2GetRealStatus", &r.to_string());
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
    with_instance(c, "fmi2GetIntegerStatus", |inst| if let Err(r) = ffi_guard::check_ptr(value, "value") { inst.refuse("fmi2GetIntegerStatus", &r.to_string()) } else { no_pending_step(inst, "fmi2GetIntegerStatus") })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Boolean) -> c_int {
    with_instance(c, "fmi2GetBooleanStatus", |inst| {
        if let Err(r) = ffi_guard::check_ptr(value, "value") {
            return inst.refuse("fmi2GetBooleanStatus", &r.to_string());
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
    with_instance(c, "fmi2GetStringStatus", |inst| if let Err(r) = ffi_guard::check_ptr(value, "value") { inst.refuse("fmi2GetStringStatus", &r.to_string()) } else { no_pending_step(inst, "fmi2GetStringStatus") })
}

// ---------------------------------------------------------------- model exchange

#[no_mangle]
pub extern "C" fn fmi2EnterEventMode(c: Fmi2Component) -> c_int {
    with_instance(c, "fmi2EnterEventMode", |inst| inst.enter_event_mode())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(c: Fmi2Component, event_info: *mut EventInfo) -> c_int {
    with_instance(c, "fmi2NewDiscreteStates", |inst| {
        if let Err(r) = ffi_guard::check_ptr(event_info, "fmi2eventInfo") {
            return inst.refuse("fmi2NewDiscreteStates", &r.to_string());
        }
        let mut info = super::instance::EventInfo::default();
        let status = inst.new_discrete_states(&mut info);
        if status == Status::Ok {
            let flag = |b: bool| if b { FMI2_TRUE } else { FMI2_FALSE };
            *event_info = EventInfo {
                new_discrete_states_needed: flag(info.new_discrete_states_needed),
                terminate_simulation: flag(info.terminate_simulation),
                nominals_of_continuous_states_changed: flag(info.nominals_changed),
                values_of_continuous_states_changed: flag(info.values_changed),
                next_event_time_defined: flag(info.next_event_time.is_some()),
                next_event_time: info.next_event_time.unwrap_or(0.0),
            };
        }
        status
    })
}

#[no_mangle]
pub extern "C" fn fmi2EnterContinuousTimeMode(c: Fmi2Component) -> c_int {
    with_instance(c, "fmi2EnterContinuousTimeMode", |inst| inst.enter_continuous_time_mode())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(c: Fmi2Component, _no_set_fmu_state_prior: Fmi2Boolean, enter_event_mode: *mut Fmi2Boolean, terminate_simulation: *mut Fmi2Boolean) -> c_int {
    with_instance(c, "fmi2CompletedIntegratorStep", |inst| {
        let pointers = ffi_guard::check_ptr(enter_event_mode, "enterEventMode").and_then(|_| ffi_guard::check_ptr(terminate_simulation, "terminateSimulation"));
        if let Err(r) = pointers {
            return inst.refuse("fmi2CompletedIntegratorStep", &r.to_string());
        }
        match inst.completed_integrator_step() {
            Ok((enter, terminate)) => {
                *enter_event_mode = if enter { FMI2_TRUE } else { FMI2_FALSE };
                *terminate_simulation = if terminate { FMI2_TRUE } else { FMI2_FALSE };
                Status::Ok
            }
            Err(status) => status,
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetTime(c: Fmi2Component, time: Fmi2Real) -> c_int {
    with_instance(c, "fmi2SetTime", |inst| inst.set_time(time))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(c: Fmi2Component, x: *const Fmi2Real, nx: usize) -> c_int {
    with_instance(c, "fmi2SetContinuousStates", |inst| match slice(x, nx, "x") {
        Ok(x) => inst.set_continuous_states(x),
        Err(r) => inst.refuse("fmi2SetContinuousStates", &r.to_string()),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(c: Fmi2Component, x: *mut Fmi2Real, nx: usize) -> c_int {
    with_instance(c, "fmi2GetContinuousStates", |inst| match slice_mut(x, nx, "x") {
        Ok(x) => inst.get_continuous_states(x),
        Err(r) => inst.refuse("fmi2GetContinuousStates", &r.to_string()),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(c: Fmi2Component, derivatives: *mut Fmi2Real, nx: usize) -> c_int {
    with_instance(c, "fmi2GetDerivatives", |inst| match slice_mut(derivatives, nx, "derivatives") {
        Ok(dx) => inst.get_derivatives(dx),
        Err(r) => inst.refuse("fmi2GetDerivatives", &r.to_string()),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(c: Fmi2Component, x_nominal: *mut Fmi2Real, nx: usize) -> c_int {
    with_instance(c, "fmi2GetNominalsOfContinuousStates", |inst| match slice_mut(x_nominal, nx, "x_nominal") {
        Ok(x) => inst.get_nominals(x),
        Err(r) => inst.refuse("fmi2GetNominalsOfContinuousStates", &r.to_string()),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(c: Fmi2Component, event_indicators: *mut Fmi2Real, ni: usize) -> c_int {
    with_instance(c, "fmi2GetEventIndicators", |inst| match slice_mut(event_indicators, ni, "eventIndicators") {
        Ok(_) => inst.get_event_indicators(ni),
        Err(r) => inst.refuse("fmi2GetEventIndicators", &r.to_string()),
    })
}
