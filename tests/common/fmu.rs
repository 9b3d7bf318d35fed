//! A small master over the exported `fmi2*` functions, for the FMU tests: instances of any
//! kind (from resources written to a scratch directory, or the default by GUID alone), a
//! logger that records every message, get/set by name and stepping. Included with
//! `#[path = "common/fmu.rs"] mod fmu;`.
#![allow(dead_code)]

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::PathBuf;
use std::ptr::null_mut;
use std::sync::{Arc, Mutex};

use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{CallbackFunctions, Fmi2Component, Fmi2FmuState, Logger, Status, FMI2_CO_SIMULATION};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::resources::{ResourceFile, RESOURCE_FILE};
use fbrms::params::AnyRunParams;

pub const OK: c_int = Status::Ok as c_int;
pub const ERROR: c_int = Status::Error as c_int;
pub const DISCARD: c_int = Status::Discard as c_int;

/// Messages logged: (status, category, text). The environment pointer names the sink.
pub struct Sink(pub Mutex<Vec<(c_int, String, String)>>);

/// The logger's fixed arguments, which is all an FMU passes besides the one `%s` argument.
/// Stable Rust cannot define a C-variadic function; on x86-64 System V (the only target of
/// this FMU) a non-variadic callee with the same leading integer/pointer arguments receives
/// them identically, so the test logger is declared with the `%s` argument spelled out.
extern "C" fn record(env: *mut c_void, _name: *const c_char, status: c_int, category: *const c_char, format: *const c_char, text: *const c_char) {
    unsafe {
        assert_eq!(CStr::from_ptr(format).to_str().unwrap(), "%s", "the message must never be the format");
        let sink = &*(env as *const Sink);
        sink.0.lock().unwrap().push((status, CStr::from_ptr(category).to_string_lossy().into_owned(), CStr::from_ptr(text).to_string_lossy().into_owned()));
    }
}

pub fn logger() -> Logger {
    type Fixed = extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, *const c_char);
    // SAFETY: see `record`; both are the C calling convention with the same leading arguments.
    unsafe { std::mem::transmute::<Fixed, Logger>(record as Fixed) }
}

pub fn callbacks(sink: &Sink) -> CallbackFunctions {
    CallbackFunctions { logger: Some(logger()), allocate_memory: None, free_memory: None, step_finished: None, component_environment: sink as *const Sink as *mut c_void }
}

/// Writes the resources of `kind` for `params` into a fresh `<tmp>/<name>/resources` and
/// returns the location a master would pass (a `file://` URI without trailing slash).
pub fn resources<R: Clone + Into<AnyRunParams>>(name: &str, kind: Kind, params: &R) -> String {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fmu-resources").join(name).join("resources");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(RESOURCE_FILE), ResourceFile::new(kind, params.clone()).to_json()).unwrap();
    format!("file://{}", dir.display())
}

pub struct Fmu {
    pub c: Fmi2Component,
    pub sink: Box<Sink>,
    pub interface: Arc<Interface>,
}

impl Fmu {
    /// `fmi2Instantiate` with this GUID and resource location: the instance, or the last logged message.
    pub fn try_instantiate(guid: &str, location: Option<&str>, logging_on: bool) -> Result<Fmu, String> {
        Fmu::try_instantiate_as(FMI2_CO_SIMULATION, guid, location, logging_on)
    }

    /// As [`Fmu::try_instantiate`], for the interface `fmu_type` (`fmi2ModelExchange` or `fmi2CoSimulation`).
    pub fn try_instantiate_as(fmu_type: c_int, guid: &str, location: Option<&str>, logging_on: bool) -> Result<Fmu, String> {
        let sink = Box::new(Sink(Mutex::new(Vec::new())));
        let callbacks = callbacks(&sink);
        let g = CString::new(guid).unwrap();
        let loc = location.map(|l| CString::new(l).unwrap());
        let c = unsafe { fmi2Instantiate(c"test".as_ptr(), fmu_type, g.as_ptr(), loc.as_ref().map_or(std::ptr::null(), |l| l.as_ptr()), &callbacks, 0, logging_on as c_int) };
        let last = sink.0.lock().unwrap().last().map(|m| m.2.clone()).unwrap_or_default();
        if c.is_null() {
            return Err(last);
        }
        let interface = match location.and_then(fbrms::fmi::resources::directory_of).map(|d| std::fs::read(d.join(RESOURCE_FILE))) {
            Some(Ok(bytes)) => Interface::from_resource_bytes(&bytes).unwrap(),
            _ => Kind::ALL.iter().map(|k| Interface::default_of(*k)).find(|i| i.guid() == guid).unwrap(),
        };
        Ok(Fmu { c, sink, interface })
    }

    /// An instance of `interface`, its resources at `location`.
    pub fn instantiate(interface: &Interface, location: &str, logging_on: bool) -> Fmu {
        Fmu::try_instantiate(interface.guid(), Some(location), logging_on).unwrap_or_else(|m| panic!("instantiate: {m}"))
    }

    /// The default FMU of `kind`, found by its GUID alone (no resources at the location).
    pub fn default_of(kind: Kind, logging_on: bool) -> Fmu {
        Fmu::try_instantiate(Interface::default_of(kind).guid(), Some("file:///tmp"), logging_on).unwrap_or_else(|m| panic!("instantiate: {m}"))
    }

    /// Parameters and inputs set in initialization mode, initialized at t = 0 with stop time `stop`.
    pub fn start(self, reals: &[(&str, f64)], ints: &[(&str, i32)], stop: f64) -> Fmu {
        assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 1, stop), OK);
        assert_eq!(fmi2EnterInitializationMode(self.c), OK);
        self.set_reals(reals);
        self.set_ints(ints);
        assert_eq!(fmi2ExitInitializationMode(self.c), OK, "{:?}", self.messages());
        self
    }

    pub fn vr(&self, name: &str) -> u32 {
        self.interface.by_name(name).unwrap_or_else(|| panic!("{:?} has no variable {name}", self.interface)).value_reference
    }

    pub fn messages(&self) -> Vec<String> {
        self.sink.0.lock().unwrap().iter().map(|(_, _, t)| t.clone()).collect()
    }

    pub fn last_message(&self) -> String {
        self.messages().last().cloned().unwrap_or_default()
    }

    pub fn set_reals(&self, values: &[(&str, f64)]) {
        for (name, v) in values {
            assert_eq!(self.try_set_real(name, *v), OK, "setting {name}: {}", self.last_message());
        }
    }

    pub fn set_ints(&self, values: &[(&str, i32)]) {
        for (name, v) in values {
            let vr = self.vr(name);
            assert_eq!(unsafe { fmi2SetInteger(self.c, &vr, 1, v) }, OK, "{}", self.last_message());
        }
    }

    pub fn try_set_real(&self, name: &str, v: f64) -> c_int {
        let vr = self.vr(name);
        unsafe { fmi2SetReal(self.c, &vr, 1, &v) }
    }

    pub fn try_get_real(&self, name: &str) -> (c_int, f64) {
        let vr = self.vr(name);
        let mut v = f64::NAN;
        let status = unsafe { fmi2GetReal(self.c, &vr, 1, &mut v) };
        (status, v)
    }

    pub fn real(&self, name: &str) -> f64 {
        let (status, v) = self.try_get_real(name);
        assert_eq!(status, OK, "reading {name}: {}", self.last_message());
        v
    }

    /// The bit patterns of these outputs, for bitwise comparisons.
    pub fn bits(&self, names: &[&str]) -> Vec<u64> {
        names.iter().map(|n| self.real(n).to_bits()).collect()
    }

    pub fn step(&self, t: f64, h: f64) -> c_int {
        fmi2DoStep(self.c, t, h, 1)
    }

    /// Steps of `h` from `t0` to `t1`, times `t0 + n h` as fmpy computes them.
    pub fn run(&self, t0: f64, t1: f64, h: f64) {
        let n = ((t1 - t0) / h).round() as u64;
        for k in 0..n {
            let t = t0 + k as f64 * h;
            let next = t0 + (k + 1) as f64 * h;
            assert_eq!(self.step(t, next - t), OK, "step at {t}: {}", self.last_message());
        }
    }

    pub fn get_state(&self) -> Fmi2FmuState {
        let mut s: Fmi2FmuState = null_mut();
        assert_eq!(unsafe { fmi2GetFMUstate(self.c, &mut s) }, OK, "{}", self.last_message());
        s
    }

    pub fn serialize(&self, state: Fmi2FmuState) -> Vec<c_char> {
        let mut size = 0usize;
        assert_eq!(unsafe { fmi2SerializedFMUstateSize(self.c, state, &mut size) }, OK);
        let mut blob = vec![0 as c_char; size];
        assert_eq!(unsafe { fmi2SerializeFMUstate(self.c, state, blob.as_mut_ptr(), size) }, OK);
        blob
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

/// The planar FMUs' state variables `q_b[1..3]`, `q_m[1..links]`, `qd_b[1..3]`,
/// `qd_m[1..links]`: the plant's and the closed loop's outputs, the controller's inputs.
pub fn state_names(links: usize) -> Vec<String> {
    state_names_of(3, links)
}

/// The state variables of a model of `base` base coordinates and `joints` joints.
pub fn state_names_of(base: usize, joints: usize) -> Vec<String> {
    let mut names = Vec::new();
    for (q, n) in [("q_b", base), ("q_m", joints), ("qd_b", base), ("qd_m", joints)] {
        names.extend((1..=n).map(|i| format!("{q}[{i}]")));
    }
    names
}

/// The torque variables `tau[1..links]`.
pub fn torque_names(links: usize) -> Vec<String> {
    (1..=links).map(|i| format!("tau[{i}]")).collect()
}
