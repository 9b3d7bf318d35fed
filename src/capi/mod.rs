//! C ABI: a thin adapter over the core, declared in `include/fbrms.h` (generated from this
//! module by cbindgen; `tests/capi_header.rs` keeps the committed header in sync).
//!
//! Conventions: every function returns an [`FbrmsStatus`] (0 = success) and leaves the
//! reason of a failure in the thread-local `fbrms_last_error_message()`; pointers are
//! checked, non-finite inputs refused, and no panic crosses the boundary. Arrays are
//! `double`, matrices column-major, sized by `fbrms_model_dims`. A model is planar (3 base
//! coordinates, 2 task rows) or spatial (6 base coordinates, 2 or 3 task rows): the model,
//! controller and simulation functions serve both over the dimension seam, every array
//! sized by the model. Handles are opaque and
//! checked against the live-handle registry of [`crate::ffi_guard`] (shared with the FMU):
//! different handles from any threads at once; one handle used by two threads at once is
//! refused with `FBRMS_STATUS_HANDLE_BUSY`; outputs are checked finite before they are written.

pub mod controller;
mod dimension;
pub mod install;
pub mod model;
pub mod sim;
pub mod status;

use std::ffi::c_char;

pub use controller::*;
pub use model::*;
pub use sim::*;
pub use status::FbrmsStatus;

/// Largest number of arm links a planar model may have.
pub const FBRMS_MAX_ARM_LINKS: usize = 6;
const _: () = assert!(FBRMS_MAX_ARM_LINKS == crate::MAX_ARM_LINKS);

/// Largest number of arm joints a spatial model may have: its arrays hold up to
/// `6 + FBRMS_MAX_SPATIAL_JOINTS` coordinates.
pub const FBRMS_MAX_SPATIAL_JOINTS: usize = 7;
const _: () = assert!(FBRMS_MAX_SPATIAL_JOINTS == crate::MAX_SPATIAL_JOINTS);

/// Largest number of arm joints of any model, planar or spatial: sizes the per-joint arrays
/// of the structs (`FbrmsGains`, `FbrmsDiagnostics`, `FbrmsMetrics`).
pub const FBRMS_MAX_JOINTS: usize = 7;
const _: () = assert!(FBRMS_MAX_JOINTS >= FBRMS_MAX_ARM_LINKS && FBRMS_MAX_JOINTS >= FBRMS_MAX_SPATIAL_JOINTS);

/// Largest number of base coordinates `n_b` (the spatial base's six; planar 3): sizes the
/// structs' base arrays.
pub const FBRMS_MAX_BASE_COORDINATES: usize = 6;
const _: () = assert!(FBRMS_MAX_BASE_COORDINATES == crate::multibody::spatial::N_B);

/// Largest number of task rows `n_t` (a spatial tip's x, y, z; planar 2): sizes the
/// structs' task arrays.
pub const FBRMS_MAX_TASK_ROWS: usize = 3;

/// Major version of the library this header belongs to.
pub const FBRMS_VERSION_MAJOR: u32 = 0;
/// Minor version of the library this header belongs to.
pub const FBRMS_VERSION_MINOR: u32 = 1;
/// Patch version of the library this header belongs to.
pub const FBRMS_VERSION_PATCH: u32 = 0;
/// Version of the library this header belongs to, as text. cbindgen cannot emit string
/// constants: `cbindgen.toml` writes the macro, and `tests/capi_header.rs` checks it.
pub const FBRMS_VERSION_STRING: &str = "0.1.0";

/// Version of the C ABI this header describes; the library's SONAME is
/// `libfbrms.so.FBRMS_ABI_VERSION`. Raised with every change that a program built against
/// the previous header could not survive (a struct changed, a function removed or its
/// parameters changed), and only then: see the ABI policy in the header's introduction.
/// `build.rs` reads it from here for the SONAME, and `tests/abi/check.sh` holds the
/// exported ABI to the baseline of this version.
pub const FBRMS_ABI_VERSION: u32 = 2;

const VERSION_NUL: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");

/// Version of the library actually loaded, `"MAJOR.MINOR.PATCH"`: compare with
/// `FBRMS_VERSION_STRING` to detect a header/library mismatch. Static storage, never freed.
/// Thread-safe.
#[no_mangle]
pub extern "C" fn fbrms_version() -> *const c_char {
    VERSION_NUL.as_ptr().cast()
}

/// `FBRMS_ABI_VERSION` of the library actually loaded: a program may check at start-up that
/// it equals the `FBRMS_ABI_VERSION` of the header it was built with (the loader already
/// refuses a library of another ABI through the SONAME, unless the program loads it by
/// another path). Thread-safe.
#[no_mangle]
pub extern "C" fn fbrms_abi_version() -> u32 {
    FBRMS_ABI_VERSION
}

/// The reason of the last failed call on the calling thread, NUL-terminated UTF-8; `""`
/// before any failure. Successful calls leave it unchanged. Owned by the library: valid
/// until the next failing call on this thread; copy it to keep it. Thread-safe (one message
/// per thread).
#[no_mangle]
pub extern "C" fn fbrms_last_error_message() -> *const c_char {
    status::last_error_ptr()
}

/// The enumerator name of a status code (`"FBRMS_STATUS_NULL_POINTER"`...), or
/// `"FBRMS_STATUS_UNKNOWN"` for a code this library does not define. Static storage.
/// Thread-safe.
#[no_mangle]
pub extern "C" fn fbrms_status_name(status: i32) -> *const c_char {
    let name = usize::try_from(status).ok().and_then(|i| FbrmsStatus::ALL.get(i)).map_or("FBRMS_STATUS_UNKNOWN\0", |s| s.c_name());
    name.as_ptr().cast()
}
