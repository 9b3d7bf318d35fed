//! Status codes, the thread-local error message, and the C ABI's side of the shared
//! [`crate::ffi_guard`]: the panic guard, pointer and finiteness checks in and out, and the
//! live-handle registry that every exported function goes through.

use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::ops::{Deref, DerefMut};
use std::panic::{catch_unwind, AssertUnwindSafe};

use nalgebra::SVector;

use crate::error::Error;
use crate::ffi_guard::{self, Access, Kind, Lease, Refusal};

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
    /// An input number is NaN or infinite, or a result would be (the inputs are too extreme
    /// for the model); nothing is written then.
    NonFinite = 3,
    /// A parameter is out of its valid range, or a handle is of a kind the function does not
    /// serve (a spatial model given to a controller or a simulation).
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
    /// A handle argument is not a live handle of its type (already freed, never made by this
    /// library, or a handle of another type); nothing was done.
    InvalidHandle = 17,
    /// A handle is in use by another thread right now (a handle serves one thread at a time;
    /// read-only uses may share it). Nothing was done: retry, or give each thread its own.
    HandleBusy = 18,
    /// The request would take more work or memory than the library's documented limit
    /// (e.g. more than 1e9 steps in one call); nothing was done.
    LimitExceeded = 19,
    /// A struct's `struct_size` is not the size this library gives that struct: the program
    /// was built against another version's `fbrms.h` (or did not set `struct_size`; see
    /// `FBRMS_SIZED`). Nothing was read or written: rebuild against this library's header.
    AbiMismatch = 20,
}

impl FbrmsStatus {
    /// Every status, in code order.
    pub const ALL: [FbrmsStatus; 21] = [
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
        FbrmsStatus::InvalidHandle,
        FbrmsStatus::HandleBusy,
        FbrmsStatus::LimitExceeded,
        FbrmsStatus::AbiMismatch,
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
            FbrmsStatus::InvalidHandle => "FBRMS_STATUS_INVALID_HANDLE\0",
            FbrmsStatus::HandleBusy => "FBRMS_STATUS_HANDLE_BUSY\0",
            FbrmsStatus::LimitExceeded => "FBRMS_STATUS_LIMIT_EXCEEDED\0",
            FbrmsStatus::AbiMismatch => "FBRMS_STATUS_ABI_MISMATCH\0",
        }
    }
}

/// Why an ABI call failed: the core's errors plus the failures only a C caller can cause.
#[derive(Debug)]
pub(crate) enum Fault {
    Guard(Refusal),
    BadLaw(i32),
    Json(String),
    NotReady(&'static str),
    /// A caller-sized struct whose `struct_size` is not this library's size of it.
    StructSize { argument: &'static str, type_name: &'static str, got: usize, expected: usize },
    Core(Error),
    Panic(String),
}

impl From<Error> for Fault {
    fn from(e: Error) -> Self {
        Fault::Core(e)
    }
}

impl From<Refusal> for Fault {
    fn from(r: Refusal) -> Self {
        Fault::Guard(r)
    }
}

impl Fault {
    fn status(&self) -> FbrmsStatus {
        match self {
            Fault::Guard(r) => match r {
                Refusal::Null(_) => FbrmsStatus::NullPointer,
                Refusal::Misaligned(_) => FbrmsStatus::MisalignedPointer,
                Refusal::TooLong { .. } => FbrmsStatus::LimitExceeded,
                Refusal::NotLive { .. } => FbrmsStatus::InvalidHandle,
                Refusal::Busy { .. } => FbrmsStatus::HandleBusy,
                Refusal::NonFiniteInput(_) | Refusal::NonFiniteOutput(_) => FbrmsStatus::NonFinite,
            },
            Fault::BadLaw(_) => FbrmsStatus::BadLaw,
            Fault::Json(_) => FbrmsStatus::Json,
            Fault::NotReady(_) => FbrmsStatus::NotReady,
            Fault::StructSize { .. } => FbrmsStatus::AbiMismatch,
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
                Error::LimitExceeded { .. } => FbrmsStatus::LimitExceeded,
            },
        }
    }

    /// The message, one line and capped like the core's.
    fn message(&self) -> String {
        let text = match self {
            Fault::Guard(r) => r.to_string(),
            Fault::BadLaw(code) => {
                let codes: Vec<String> = crate::control::Law::ALL.iter().map(|l| format!("FBRMS_LAW_{} ({})", l.name().to_uppercase(), l.code())).collect();
                format!("law code {code} is not one of {}", codes.join(", "))
            }
            Fault::Json(msg) => format!("JSON error: {msg}"),
            Fault::NotReady(what) => what.to_string(),
            Fault::StructSize { argument, type_name, got, expected } => format!(
                "{argument}.struct_size is {got}, but {type_name} of this library (ABI {abi}) has {expected} bytes: \
                 set it to sizeof({type_name}) (FBRMS_SIZED), or rebuild against this library's fbrms.h",
                abi = super::FBRMS_ABI_VERSION
            ),
            Fault::Core(e) => return e.to_string(),
            Fault::Panic(msg) => format!("internal error (panic): {msg}"),
        };
        crate::error::one_line(&text, crate::error::MAX_MESSAGE_CHARS)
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
    let fault = match ffi_guard::catch(body) {
        Ok(Ok(())) => return FbrmsStatus::Ok,
        Ok(Err(fault)) => fault,
        Err(text) => Fault::Panic(text),
    };
    let status = fault.status();
    // Even recording the message must not unwind into C.
    let _ = catch_unwind(AssertUnwindSafe(|| set_last_error(fault.message())));
    status
}

/// Checks a non-null, aligned pointer.
pub(crate) fn check_ptr<T>(ptr: *const T, name: &'static str) -> Result<(), Fault> {
    Ok(ffi_guard::check_ptr(ptr, name)?)
}

/// Reads `N` finite numbers.
///
/// # Safety
/// `ptr`, if not null and aligned, must point to `N` readable doubles.
pub(crate) unsafe fn read_vector<const N: usize>(ptr: *const f64, name: &'static str) -> Result<SVector<f64, N>, Fault> {
    Ok(SVector::from_column_slice(ffi_guard::finite_slice(ptr, N, name)?))
}

/// Most doubles one output array of a controller or a simulation holds (the coordinates of
/// the largest model; the model functions write theirs straight from the workspace).
pub(crate) const MAX_OUTPUT: usize = super::FBRMS_MAX_BASE_COORDINATES + super::FBRMS_MAX_JOINTS;

/// Computes an output of `len` doubles with `fill` into a stack buffer and copies it to
/// `ptr` only when every entry is finite: a NaN never reaches the caller behind an OK.
///
/// # Safety
/// `ptr` must be NULL or point to `len` writable doubles.
pub(crate) unsafe fn emit(ptr: *mut f64, len: usize, name: &'static str, fill: impl FnOnce(&mut [f64])) -> Result<(), Fault> {
    let mut buffer = [0.0; MAX_OUTPUT];
    let values = &mut buffer[..len];
    fill(values);
    Ok(ffi_guard::write_finite(ptr, name, values)?)
}

/// Writes a value through a checked out-pointer.
///
/// # Safety
/// `ptr` must have passed [`check_ptr`] and point to a writable `T`.
pub(crate) unsafe fn store<T>(ptr: *mut T, value: T) {
    ptr.write(value);
}

/// A struct the caller sizes (`FbrmsGains`, `FbrmsDiagnostics`, `FbrmsMetrics`): its first
/// field, `struct_size`, holds the `sizeof` of the header the caller was compiled with. The
/// library reads that field first and touches nothing else of the struct unless it is this
/// library's size, so that a program built against another version's header (a struct
/// grown or shrunk since, or from before `struct_size` existed) is refused instead of
/// having its memory read or written past its struct.
///
/// # Safety
/// Implementors are `#[repr(C)]`, start with `struct_size: usize`, and are at least 8 bytes
/// in every version of the header (every earlier layout of them starts with an 8-byte field,
/// so reading the leading `usize` stays inside the caller's struct whatever its version).
pub(crate) unsafe trait CallerSized: Copy {
    /// The C name, for messages.
    const TYPE_NAME: &'static str;
}

/// Checks `ptr` (non-null, aligned) and that its `struct_size` is `size_of::<T>()`.
///
/// # Safety
/// `ptr`, if not null and aligned, must point to at least one readable `usize`.
pub(crate) unsafe fn check_sized<T: CallerSized>(ptr: *const T, name: &'static str) -> Result<(), Fault> {
    check_ptr(ptr, name)?;
    // Only the leading field: the caller's struct may be shorter than this library's.
    let got = ptr.cast::<usize>().read();
    let expected = std::mem::size_of::<T>();
    if got != expected {
        return Err(Fault::StructSize { argument: name, type_name: T::TYPE_NAME, got, expected });
    }
    Ok(())
}

/// Copies a caller-sized struct argument (such as `FbrmsGains`) out of a checked pointer.
///
/// # Safety
/// `ptr`, if not null and aligned, must point to a readable `usize`, and to a readable,
/// initialized `T` when that `usize` is `size_of::<T>()`.
pub(crate) unsafe fn read_sized<T: CallerSized>(ptr: *const T, name: &'static str) -> Result<T, Fault> {
    check_sized(ptr, name)?;
    Ok(ptr.read())
}

/// Implements [`CallerSized`] and `sized()`, the zeroed value with `struct_size` set (what
/// `FBRMS_SIZED(T)` gives a C caller), for `#[repr(C)]` structs whose first field is
/// `struct_size` and which derive `Default`.
macro_rules! caller_sized {
    ($($t:ident),* $(,)?) => {$(
        // SAFETY: `$t` is #[repr(C)] with `struct_size: usize` first (checked below), and it
        // and its earlier layouts are larger than 8 bytes.
        unsafe impl $crate::capi::status::CallerSized for $t {
            const TYPE_NAME: &'static str = stringify!($t);
        }
        const _: () = assert!(std::mem::offset_of!($t, struct_size) == 0 && std::mem::size_of::<$t>() > 8);
        impl $t {
            /// Zeroed, with `struct_size = sizeof`: what the library's functions take (in C,
            /// `FBRMS_SIZED(T)`).
            pub fn sized() -> Self {
                $t { struct_size: std::mem::size_of::<$t>(), ..Default::default() }
            }
        }
    )*};
}
pub(crate) use caller_sized;

/// A C ABI handle type, with its kind in the registry.
pub(crate) trait Handle {
    const KIND: Kind;
}

/// The object behind a handle, shared for reading while this lives.
pub(crate) struct Shared<'a, T> {
    value: &'a T,
    _lease: Lease,
}

impl<T> Deref for Shared<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.value
    }
}

/// The object behind a handle, held for changing while this lives.
pub(crate) struct Exclusive<'a, T> {
    value: &'a mut T,
    _lease: Lease,
}

impl<T> Deref for Exclusive<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.value
    }
}

impl<T> DerefMut for Exclusive<'_, T> {
    fn deref_mut(&mut self) -> &mut T {
        self.value
    }
}

/// The object behind a handle, for reading: refused unless `ptr` is a live handle of this
/// type that no thread is changing.
///
/// # Safety
/// None beyond the C contract: any pointer value is checked against the registry.
pub(crate) unsafe fn handle<'a, T: Handle>(ptr: *const T, name: &'static str) -> Result<Shared<'a, T>, Fault> {
    let lease = ffi_guard::lease(ptr, T::KIND, Access::Read, name)?;
    Ok(Shared { value: &*ptr, _lease: lease })
}

/// The object behind a handle, for changing: refused unless `ptr` is a live handle of this
/// type that no other thread is using.
///
/// # Safety
/// As [`handle`].
pub(crate) unsafe fn handle_mut<'a, T: Handle>(ptr: *mut T, name: &'static str) -> Result<Exclusive<'a, T>, Fault> {
    let lease = ffi_guard::lease(ptr, T::KIND, Access::Write, name)?;
    Ok(Exclusive { value: &mut *ptr, _lease: lease })
}

/// Hands a new object to C through `out`, entering it in the registry.
///
/// # Safety
/// `out` must have passed [`check_ptr`].
pub(crate) unsafe fn hand_out<T: Handle>(out: *mut *mut T, value: T) {
    let ptr = Box::into_raw(Box::new(value));
    ffi_guard::register(ptr, T::KIND, std::ptr::null());
    store(out, ptr);
}

/// Takes back and drops an object handed out by [`hand_out`]; NULL is ignored. A pointer
/// that is not a live handle of this type, or one in use by another thread, is left alone
/// and the reason recorded as the thread's last error.
///
/// # Safety
/// None beyond the C contract: any pointer value is checked against the registry.
pub(crate) unsafe fn release<T: Handle>(ptr: *mut T, name: &'static str) {
    if ptr.is_null() {
        return;
    }
    let _ = guard(|| {
        ffi_guard::unregister(ptr, T::KIND, name)?;
        drop(Box::from_raw(ptr));
        Ok(())
    });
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
            Error::Unreachable { time: 0.0, point: vec![0.0, 0.0], distance: 1.0, limit: 0.5 },
            Error::Diverged { time: 0.0, cause: "x".into() },
            Error::Riccati { reason: "x".into() },
            Error::NotPositiveDefinite { what: "x".into() },
            Error::Json("x".into()),
            Error::Io("x".into()),
            Error::LimitExceeded { what: "x".into(), value: 2.0, limit: 1.0 },
        ];
        let mut seen: Vec<FbrmsStatus> = errors.into_iter().map(|e| Fault::Core(e).status()).collect();
        seen.extend(
            [
                Fault::Guard(Refusal::Null("p")),
                Fault::Guard(Refusal::Misaligned("p")),
                Fault::Guard(Refusal::NotLive { name: "p", kind: Kind::Model }),
                Fault::Guard(Refusal::Busy { name: "p", kind: Kind::Model }),
                Fault::BadLaw(9),
                Fault::Json("x".into()),
                Fault::NotReady("x"),
                Fault::Panic("x".into()),
                Fault::StructSize { argument: "gains", type_name: "FbrmsGains", got: 104, expected: 152 },
            ]
            .iter()
            .map(Fault::status),
        );
        assert!(!seen.contains(&FbrmsStatus::Ok));
        let mut codes: Vec<i32> = seen.iter().map(|s| *s as i32).collect();
        codes.sort();
        codes.dedup();
        // Json is reachable both from the core and from the ABI's own parsing: one code.
        assert_eq!(codes.len(), seen.len() - 1);
        assert_eq!(codes.len(), FbrmsStatus::ALL.len() - 1, "every failure status is reachable");
        // Input and output non-finiteness share a code; an array past its limit is a limit.
        assert_eq!(Fault::Guard(Refusal::NonFiniteOutput("H")).status(), FbrmsStatus::NonFinite);
        assert_eq!(Fault::Guard(Refusal::TooLong { name: "v", len: 2, limit: 1 }).status(), FbrmsStatus::LimitExceeded);
        for (i, s) in FbrmsStatus::ALL.iter().enumerate() {
            assert_eq!(*s as usize, i);
            assert!(s.c_name().ends_with('\0'));
        }
    }
}
