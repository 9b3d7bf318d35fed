//! Status codes, the thread-local error message, the panic guard and the pointer checks that
//! every exported function goes through.

use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use nalgebra::SVector;

use crate::error::Error;
use crate::model::{Coordinates, N_B};

/// Outcome of a call: `FBRMS_STATUS_OK` (0) or the kind of failure. The reason, in words, is
/// in `fbrms_last_error_message()` on the calling thread.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FbrmsStatus {
    /// Success.
    Ok = 0,
    /// A required pointer argument is NULL.
    NullPointer = 1,
    /// A `double` array is not aligned to `double`.
    MisalignedPointer = 2,
    /// An input number is NaN or infinite.
    NonFinite = 3,
    /// A parameter is out of its valid range.
    InvalidParameter = 4,
    /// An array has the wrong number of entries (e.g. gains for another arm size).
    WrongSize = 5,
    /// `law` is not one of the `FBRMS_LAW_*` codes.
    BadLaw = 6,
    /// The JSON text could not be parsed, is not UTF-8, or does not describe a system.
    Json = 7,
    /// The arm Jacobian `J_m` lost rank.
    KinematicSingularity = 8,
    /// `H_bm S` collapsed: the null-space motion can no longer shape the base reaction.
    RedundancySingular = 9,
    /// The trajectory leaves the arm's workspace.
    Unreachable = 10,
    /// The simulation or the control blew up.
    Diverged = 11,
    /// The LQR's Riccati solver did not converge.
    Riccati = 12,
    /// A mass matrix is not positive definite.
    NotPositiveDefinite = 13,
    /// File system error.
    Io = 14,
    /// The data asked for does not exist yet (diagnostics before the first torque).
    NotReady = 15,
    /// A bug: the library panicked. The handle involved should be freed.
    Panic = 16,
}

impl FbrmsStatus {
    /// Every status, in code order.
    pub const ALL: [FbrmsStatus; 17] = [
        FbrmsStatus::Ok,
        FbrmsStatus::NullPointer,
        FbrmsStatus::MisalignedPointer,
        FbrmsStatus::NonFinite,
        FbrmsStatus::InvalidParameter,
        FbrmsStatus::WrongSize,
        FbrmsStatus::BadLaw,
        FbrmsStatus::Json,
        FbrmsStatus::KinematicSingularity,
        FbrmsStatus::RedundancySingular,
        FbrmsStatus::Unreachable,
        FbrmsStatus::Diverged,
        FbrmsStatus::Riccati,
        FbrmsStatus::NotPositiveDefinite,
        FbrmsStatus::Io,
        FbrmsStatus::NotReady,
        FbrmsStatus::Panic,
    ];

    /// The header's name of the status, NUL-terminated.
    pub(crate) fn c_name(self) -> &'static str {
        match self {
            FbrmsStatus::Ok => "FBRMS_STATUS_OK\0",
            FbrmsStatus::NullPointer => "FBRMS_STATUS_NULL_POINTER\0",
            FbrmsStatus::MisalignedPointer => "FBRMS_STATUS_MISALIGNED_POINTER\0",
            FbrmsStatus::NonFinite => "FBRMS_STATUS_NON_FINITE\0",
            FbrmsStatus::InvalidParameter => "FBRMS_STATUS_INVALID_PARAMETER\0",
            FbrmsStatus::WrongSize => "FBRMS_STATUS_WRONG_SIZE\0",
            FbrmsStatus::BadLaw => "FBRMS_STATUS_BAD_LAW\0",
            FbrmsStatus::Json => "FBRMS_STATUS_JSON\0",
            FbrmsStatus::KinematicSingularity => "FBRMS_STATUS_KINEMATIC_SINGULARITY\0",
            FbrmsStatus::RedundancySingular => "FBRMS_STATUS_REDUNDANCY_SINGULAR\0",
            FbrmsStatus::Unreachable => "FBRMS_STATUS_UNREACHABLE\0",
            FbrmsStatus::Diverged => "FBRMS_STATUS_DIVERGED\0",
            FbrmsStatus::Riccati => "FBRMS_STATUS_RICCATI\0",
            FbrmsStatus::NotPositiveDefinite => "FBRMS_STATUS_NOT_POSITIVE_DEFINITE\0",
            FbrmsStatus::Io => "FBRMS_STATUS_IO\0",
            FbrmsStatus::NotReady => "FBRMS_STATUS_NOT_READY\0",
            FbrmsStatus::Panic => "FBRMS_STATUS_PANIC\0",
        }
    }
}

/// Why an ABI call failed: the core's errors plus the failures only a C caller can cause.
#[derive(Debug)]
pub(crate) enum Fault {
    Null(&'static str),
    Misaligned(&'static str),
    BadLaw(i32),
    Json(String),
    NotReady(&'static str),
    Core(Error),
    Panic(String),
}

impl From<Error> for Fault {
    fn from(e: Error) -> Self {
        Fault::Core(e)
    }
}

impl Fault {
    fn status(&self) -> FbrmsStatus {
        match self {
            Fault::Null(_) => FbrmsStatus::NullPointer,
            Fault::Misaligned(_) => FbrmsStatus::MisalignedPointer,
            Fault::BadLaw(_) => FbrmsStatus::BadLaw,
            Fault::Json(_) => FbrmsStatus::Json,
            Fault::NotReady(_) => FbrmsStatus::NotReady,
            Fault::Panic(_) => FbrmsStatus::Panic,
            Fault::Core(e) => match e {
                Error::InvalidParameter { .. } => FbrmsStatus::InvalidParameter,
                Error::WrongSize { .. } => FbrmsStatus::WrongSize,
                Error::NonFinite { .. } => FbrmsStatus::NonFinite,
                Error::KinematicSingularity { .. } => FbrmsStatus::KinematicSingularity,
                Error::RedundancySingular { .. } => FbrmsStatus::RedundancySingular,
                Error::Unreachable { .. } => FbrmsStatus::Unreachable,
                Error::Diverged { .. } => FbrmsStatus::Diverged,
                Error::Riccati { .. } => FbrmsStatus::Riccati,
                Error::NotPositiveDefinite { .. } => FbrmsStatus::NotPositiveDefinite,
                Error::Json(_) => FbrmsStatus::Json,
                Error::Io(_) => FbrmsStatus::Io,
            },
        }
    }

    fn message(&self) -> String {
        match self {
            Fault::Null(name) => format!("`{name}` is a null pointer"),
            Fault::Misaligned(name) => format!("`{name}` is not aligned to double"),
            Fault::BadLaw(code) => {
                let codes: Vec<String> = crate::control::Law::ALL.iter().map(|l| format!("FBRMS_LAW_{} ({})", l.name().to_uppercase(), l.code())).collect();
                format!("law code {code} is not one of {}", codes.join(", "))
            }
            Fault::Json(msg) => format!("JSON error: {msg}"),
            Fault::NotReady(what) => what.to_string(),
            Fault::Core(e) => e.to_string(),
            Fault::Panic(msg) => format!("internal error (panic): {msg}"),
        }
    }
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: String) {
    // An interior NUL would cut the message short; replace it rather than lose the message.
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|slot| *slot.borrow_mut() = text);
}

/// Pointer to the calling thread's last message, valid until the next failing call on it.
pub(crate) fn last_error_ptr() -> *const c_char {
    // The CString lives in the thread-local until replaced, so the pointer outlives this borrow.
    // During thread teardown the slot may be gone: answer "" rather than panic into C.
    catch_unwind(|| LAST_ERROR.try_with(|slot| slot.borrow().as_ptr()).ok())
        .ok()
        .flatten()
        .unwrap_or(c"".as_ptr())
}

/// Runs an ABI body: converts its fault into a status and message, and stops any panic here.
pub(crate) fn guard(body: impl FnOnce() -> Result<(), Fault>) -> FbrmsStatus {
    let fault = match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => return FbrmsStatus::Ok,
        Ok(Err(fault)) => fault,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic payload".into());
            Fault::Panic(msg)
        }
    };
    let status = fault.status();
    // Even recording the message must not unwind into C.
    let _ = catch_unwind(AssertUnwindSafe(|| set_last_error(fault.message())));
    status
}

/// Checks a non-null, aligned pointer.
pub(crate) fn check_ptr<T>(ptr: *const T, name: &'static str) -> Result<(), Fault> {
    if ptr.is_null() {
        Err(Fault::Null(name))
    } else if !ptr.is_aligned() {
        Err(Fault::Misaligned(name))
    } else {
        Ok(())
    }
}

/// Reads `3 + NM` finite numbers, base first.
///
/// # Safety
/// `ptr`, if not null and aligned, must point to `3 + NM` readable doubles.
pub(crate) unsafe fn read_coordinates<const NM: usize>(ptr: *const f64, name: &'static str) -> Result<Coordinates<NM>, Fault> {
    check_ptr(ptr, name)?;
    let values = std::slice::from_raw_parts(ptr, N_B + NM);
    if !values.iter().all(|v| v.is_finite()) {
        return Err(Error::NonFinite { name: name.into() }.into());
    }
    Ok(Coordinates::from_slice(values))
}

/// Reads `N` finite numbers.
///
/// # Safety
/// `ptr`, if not null and aligned, must point to `N` readable doubles.
pub(crate) unsafe fn read_vector<const N: usize>(ptr: *const f64, name: &'static str) -> Result<SVector<f64, N>, Fault> {
    check_ptr(ptr, name)?;
    let values = std::slice::from_raw_parts(ptr, N);
    if !values.iter().all(|v| v.is_finite()) {
        return Err(Error::NonFinite { name: name.into() }.into());
    }
    Ok(SVector::from_column_slice(values))
}

/// The output array at `ptr`, once every input has been copied out (so that an output
/// overlapping an input is never aliased by a live reference).
///
/// # Safety
/// `ptr` must have passed [`check_ptr`] and point to `len` writable doubles.
pub(crate) unsafe fn output<'a>(ptr: *mut f64, len: usize) -> &'a mut [f64] {
    std::slice::from_raw_parts_mut(ptr, len)
}

/// Writes a value through a checked out-pointer.
///
/// # Safety
/// `ptr` must have passed [`check_ptr`] and point to a writable `T`.
pub(crate) unsafe fn store<T>(ptr: *mut T, value: T) {
    ptr.write(value);
}

/// The object behind a handle, for reading.
///
/// # Safety
/// `ptr`, if not null, must be a live handle of this type from this library.
pub(crate) unsafe fn handle<'a, T>(ptr: *const T, name: &'static str) -> Result<&'a T, Fault> {
    check_ptr(ptr, name)?;
    Ok(&*ptr)
}

/// The object behind a handle, for changing.
///
/// # Safety
/// `ptr`, if not null, must be a live handle of this type, used by no other thread now.
pub(crate) unsafe fn handle_mut<'a, T>(ptr: *mut T, name: &'static str) -> Result<&'a mut T, Fault> {
    check_ptr(ptr, name)?;
    Ok(&mut *ptr)
}

/// Hands a new object to C through `out`.
///
/// # Safety
/// `out` must have passed [`check_ptr`].
pub(crate) unsafe fn hand_out<T>(out: *mut *mut T, value: T) {
    store(out, Box::into_raw(Box::new(value)));
}

/// Takes back and drops an object handed out by [`hand_out`]; NULL is ignored.
///
/// # Safety
/// `ptr` must be NULL or a live handle of this type, not used afterwards.
pub(crate) unsafe fn release<T>(ptr: *mut T) {
    if !ptr.is_null() {
        // A panicking destructor must not unwind into C; there is nothing to report it to.
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(ptr))));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CStr;

    #[test]
    fn a_panic_becomes_a_status_and_a_message() {
        let status = guard(|| panic!("deliberate test panic"));
        assert_eq!(status, FbrmsStatus::Panic);
        let message = unsafe { CStr::from_ptr(last_error_ptr()) }.to_str().unwrap().to_owned();
        assert!(message.contains("deliberate test panic"), "{message}");
    }

    #[test]
    fn every_core_error_maps_to_its_own_status() {
        let errors = [
            Error::InvalidParameter { name: "a".into(), reason: "b".into() },
            Error::WrongSize { name: "a".into(), expected: 1, got: 2 },
            Error::NonFinite { name: "a".into() },
            Error::KinematicSingularity { time: 0.0, sigma_min: 0.0 },
            Error::RedundancySingular { time: 0.0, health: 0.0, floor: 1.0 },
            Error::Unreachable { time: 0.0, point: [0.0, 0.0], distance: 1.0, limit: 0.5 },
            Error::Diverged { time: 0.0, cause: "x".into() },
            Error::Riccati { reason: "x".into() },
            Error::NotPositiveDefinite { what: "x".into() },
            Error::Json("x".into()),
            Error::Io("x".into()),
        ];
        let mut seen: Vec<FbrmsStatus> = errors.into_iter().map(|e| Fault::Core(e).status()).collect();
        seen.extend([Fault::Null("p"), Fault::Misaligned("p"), Fault::BadLaw(9), Fault::Json("x".into()), Fault::NotReady("x"), Fault::Panic("x".into())].iter().map(Fault::status));
        assert!(!seen.contains(&FbrmsStatus::Ok));
        let mut codes: Vec<i32> = seen.iter().map(|s| *s as i32).collect();
        codes.sort();
        codes.dedup();
        // Json is reachable both from the core and from the ABI's own parsing: one code.
        assert_eq!(codes.len(), seen.len() - 1);
        for (i, s) in FbrmsStatus::ALL.iter().enumerate() {
            assert_eq!(*s as usize, i);
            assert!(s.c_name().ends_with('\0'));
        }
    }
}
