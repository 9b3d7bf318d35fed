//! A logger for driving the FMU through its C signatures in tests: it records every
//! message an instance logs, per instance (the environment pointer names the sink).
#![allow(dead_code)]

use std::ffi::{c_char, c_int, c_void, CStr};
use std::sync::Mutex;

use fbrms::fmi::ffi::Logger;

/// Messages logged: (status, category, text).
pub struct Sink(pub Mutex<Vec<(c_int, String, String)>>);

impl Sink {
    pub fn new() -> Box<Sink> {
        Box::new(Sink(Mutex::new(Vec::new())))
    }

    /// The environment pointer to hand to `fmi2Instantiate`.
    pub fn env(&self) -> *mut c_void {
        self as *const Sink as *mut c_void
    }

    pub fn count(&self) -> usize {
        self.0.lock().unwrap().len()
    }

    pub fn texts(&self) -> Vec<String> {
        self.0.lock().unwrap().iter().map(|(_, _, t)| t.clone()).collect()
    }
}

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
