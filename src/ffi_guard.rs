//! The checks every exported C function makes before it trusts an argument, shared by the
//! C ABI (`capi`) and the FMU (`fmi::exports`) so both faces refuse the same things the same
//! way: null and misaligned pointers, array lengths past the address space or the limits,
//! non-finite numbers in and out, handles that are not live, handles in use by another
//! thread, and panics.
//!
//! **Handles.** Every handle handed to C (a model, controller or simulation of the C ABI,
//! an FMU instance or FMU state) is entered in a registry with its kind, and is dereferenced
//! only while it is in it: a stale, foreign or wrong-kind pointer is refused instead of
//! being undefined behaviour. Each use takes a lease on the handle: any number of readers or
//! one writer at a time. A call that would race with another thread's use of the same
//! handle is refused ("in use by another thread"), never a data race; freeing a handle in
//! use is refused and leaves it valid. Different handles are independent: the registry is
//! split in shards by address, so threads working on their own handles rarely meet on a lock.

use std::any::Any;
use std::collections::HashMap;
use std::fmt;
use std::hash::{BuildHasherDefault, Hasher};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{LazyLock, Mutex, MutexGuard};

/// The kinds of handle handed to C.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Model,
    Controller,
    Simulation,
    FmuInstance,
    FmuState,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Model => "FbrmsModel",
            Kind::Controller => "FbrmsController",
            Kind::Simulation => "FbrmsSim",
            Kind::FmuInstance => "FMU instance",
            Kind::FmuState => "FMU state",
        }
    }
}

/// Why an argument was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    Null(&'static str),
    Misaligned(&'static str),
    /// An array length past what the call may take.
    TooLong { name: &'static str, len: usize, limit: usize },
    NotLive { name: &'static str, kind: Kind },
    Busy { name: &'static str, kind: Kind },
    NonFiniteInput(&'static str),
    /// A computed result is NaN or infinite: the inputs are too extreme for the model.
    NonFiniteOutput(&'static str),
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::Null(name) => write!(f, "`{name}` is a null pointer"),
            Refusal::Misaligned(name) => write!(f, "`{name}` is not aligned to its element type"),
            Refusal::TooLong { name, len, limit } => write!(f, "`{name}` has {} entries, more than the limit of {}", crate::error::g(*len as f64), crate::error::g(*limit as f64)),
            Refusal::NotLive { name, kind } => write!(f, "`{name}` is not a live {} handle (freed, foreign or of another kind)", kind.name()),
            Refusal::Busy { name, kind } => write!(f, "`{name}` ({}) is in use by another thread; a handle serves one thread at a time", kind.name()),
            Refusal::NonFiniteInput(name) => write!(f, "`{name}` is NaN or infinite"),
            Refusal::NonFiniteOutput(name) => write!(f, "output `{name}` is not finite: the inputs are too extreme for the model (nothing was written)"),
        }
    }
}

// ------------------------------------------------------------------ panics

/// The text of a panic payload.
pub fn panic_text(payload: &(dyn Any + Send)) -> String {
    payload.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| payload.downcast_ref::<String>().cloned()).unwrap_or_else(|| "unknown panic payload".into())
}

/// Runs `body`, turning a panic into its text: no unwinding crosses into C.
pub fn catch<R>(body: impl FnOnce() -> R) -> Result<R, String> {
    catch_unwind(AssertUnwindSafe(body)).map_err(|payload| {
        // Even reading the payload must not unwind.
        catch_unwind(AssertUnwindSafe(|| panic_text(&*payload))).unwrap_or_else(|_| "panic while reading a panic".into())
    })
}

// ------------------------------------------------------------------ pointers and arrays

/// Checks a non-null pointer aligned for `T`.
pub fn check_ptr<T>(ptr: *const T, name: &'static str) -> Result<(), Refusal> {
    if ptr.is_null() {
        Err(Refusal::Null(name))
    } else if !ptr.is_aligned() {
        Err(Refusal::Misaligned(name))
    } else {
        Ok(())
    }
}

/// Most entries an array of `T` can have in this address space.
fn address_space_limit<T>() -> usize {
    isize::MAX as usize / std::mem::size_of::<T>().max(1)
}

/// Checks an array argument of `len` entries (NULL allowed when `len` is 0) against the
/// call's own limit and the address space.
fn check_array<T>(ptr: *const T, len: usize, name: &'static str, limit: usize) -> Result<(), Refusal> {
    let limit = limit.min(address_space_limit::<T>());
    if len > limit {
        return Err(Refusal::TooLong { name, len, limit });
    }
    if len == 0 {
        return Ok(());
    }
    check_ptr(ptr, name)
}

/// The `len` entries at `ptr` (empty for `len` 0, whatever `ptr`).
///
/// # Safety
/// If `len > 0` and `ptr` passes the checks, it must point to `len` readable `T`.
pub unsafe fn slice<'a, T>(ptr: *const T, len: usize, name: &'static str, limit: usize) -> Result<&'a [T], Refusal> {
    check_array(ptr, len, name, limit)?;
    Ok(if len == 0 { &[] } else { std::slice::from_raw_parts(ptr, len) })
}

/// The `len` writable entries at `ptr`.
///
/// # Safety
/// If `len > 0` and `ptr` passes the checks, it must point to `len` writable `T`, not
/// aliased by any live reference.
pub unsafe fn slice_mut<'a, T>(ptr: *mut T, len: usize, name: &'static str, limit: usize) -> Result<&'a mut [T], Refusal> {
    check_array(ptr, len, name, limit)?;
    Ok(if len == 0 { &mut [] } else { std::slice::from_raw_parts_mut(ptr, len) })
}

/// The `len` finite numbers at `ptr`.
///
/// # Safety
/// As [`slice`].
pub unsafe fn finite_slice<'a>(ptr: *const f64, len: usize, name: &'static str) -> Result<&'a [f64], Refusal> {
    let values = slice(ptr, len, name, usize::MAX)?;
    if values.iter().all(|v| v.is_finite()) {
        Ok(values)
    } else {
        Err(Refusal::NonFiniteInput(name))
    }
}

/// Refuses a computed result with a non-finite entry, before anything is written.
pub fn check_output(name: &'static str, values: &[f64]) -> Result<(), Refusal> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Refusal::NonFiniteOutput(name))
    }
}

/// Copies `values` to `ptr` once they are all finite; on a refusal nothing is written.
///
/// # Safety
/// `ptr` must point to `values.len()` writable doubles (it is checked for null and alignment).
pub unsafe fn write_finite(ptr: *mut f64, name: &'static str, values: &[f64]) -> Result<(), Refusal> {
    check_ptr(ptr, name)?;
    check_output(name, values)?;
    std::ptr::copy_nonoverlapping(values.as_ptr(), ptr, values.len());
    Ok(())
}

// ------------------------------------------------------------------ live handles

/// Fibonacci hashing of an address: one multiply, good spread of aligned pointers.
#[derive(Default)]
struct AddressHasher(u64);

impl Hasher for AddressHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(*b)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }

    fn write_usize(&mut self, v: usize) {
        self.0 = (v as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

#[derive(Debug)]
struct Entry {
    kind: Kind,
    readers: u32,
    writer: bool,
    /// Handles owned by this one, freed with it (an FMU instance's states).
    children: Vec<usize>,
    /// The owner's address, 0 for none.
    owner: usize,
}

type Shard = Mutex<HashMap<usize, Entry, BuildHasherDefault<AddressHasher>>>;

const SHARDS: usize = 64;

static REGISTRY: LazyLock<[Shard; SHARDS]> = LazyLock::new(|| std::array::from_fn(|_| Mutex::new(HashMap::default())));

fn shard(addr: usize) -> MutexGuard<'static, HashMap<usize, Entry, BuildHasherDefault<AddressHasher>>> {
    // Heap blocks are at least 16-byte aligned: skip the always-zero bits.
    let index = ((addr >> 4) ^ (addr >> 10)) % SHARDS;
    // A panic never happens while a shard is locked (plain map operations), but a poisoned
    // lock still holds a consistent map.
    REGISTRY[index].lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Enters a new handle; `owner` (or NULL) frees it with itself.
pub fn register<T>(ptr: *const T, kind: Kind, owner: *const std::ffi::c_void) {
    let (addr, owner) = (ptr as usize, owner as usize);
    shard(addr).insert(addr, Entry { kind, readers: 0, writer: false, children: Vec::new(), owner });
    if owner != 0 {
        if let Some(entry) = shard(owner).get_mut(&owner) {
            entry.children.push(addr);
        }
    }
}

/// Whether `ptr` is a live handle of `kind` (in use or not).
#[cfg(test)]
pub fn is_live<T>(ptr: *const T, kind: Kind) -> bool {
    let addr = ptr as usize;
    addr != 0 && shard(addr).get(&addr).is_some_and(|e| e.kind == kind)
}

/// Takes `ptr` out of the registry, so that the caller may free it: refused when it is not
/// a live handle of `kind` or is in use. Returns the handles it owned (for
/// [`release_children`]).
pub fn unregister<T>(ptr: *const T, kind: Kind, name: &'static str) -> Result<Vec<usize>, Refusal> {
    let addr = ptr as usize;
    if addr == 0 {
        return Err(Refusal::Null(name));
    }
    let removed = {
        let mut map = shard(addr);
        match map.get(&addr) {
            Some(e) if e.kind != kind => return Err(Refusal::NotLive { name, kind }),
            Some(e) if e.writer || e.readers > 0 => return Err(Refusal::Busy { name, kind }),
            Some(_) => map.remove(&addr).expect("present above"),
            None => return Err(Refusal::NotLive { name, kind }),
        }
    };
    if removed.owner != 0 {
        if let Some(entry) = shard(removed.owner).get_mut(&removed.owner) {
            entry.children.retain(|c| *c != addr);
        }
    }
    Ok(removed.children)
}

/// Takes the children of an unregistered owner out of the registry and returns those the
/// caller must now free; a child in use by another thread is left live (and leaked).
pub fn release_children(children: Vec<usize>) -> Vec<usize> {
    children
        .into_iter()
        .filter(|addr| {
            let mut map = shard(*addr);
            match map.get(addr) {
                Some(e) if !e.writer && e.readers == 0 => map.remove(addr).is_some(),
                _ => false,
            }
        })
        .collect()
}

/// Read or write use of a handle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    Read,
    Write,
}

/// A use of a live handle: while it exists the handle cannot be freed, and no other thread
/// can write it (or, for a write lease, use it at all). Released on drop, unwinding included.
#[derive(Debug)]
pub struct Lease {
    addr: usize,
    access: Access,
}

/// Leases the handle at `ptr`, of `kind`, for `access`.
pub fn lease<T>(ptr: *const T, kind: Kind, access: Access, name: &'static str) -> Result<Lease, Refusal> {
    let addr = ptr as usize;
    if addr == 0 {
        return Err(Refusal::Null(name));
    }
    let mut map = shard(addr);
    let entry = map.get_mut(&addr).filter(|e| e.kind == kind).ok_or(Refusal::NotLive { name, kind })?;
    match access {
        Access::Read if !entry.writer => entry.readers += 1,
        Access::Write if !entry.writer && entry.readers == 0 => entry.writer = true,
        _ => return Err(Refusal::Busy { name, kind }),
    }
    Ok(Lease { addr, access })
}

impl Drop for Lease {
    fn drop(&mut self) {
        if let Some(entry) = shard(self.addr).get_mut(&self.addr) {
            match self.access {
                Access::Read => entry.readers = entry.readers.saturating_sub(1),
                Access::Write => entry.writer = false,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn handles_are_used_only_while_live_and_by_one_writer_or_many_readers() {
        let a = Box::into_raw(Box::new(1u64));
        assert!(matches!(lease(a, Kind::Model, Access::Read, "a"), Err(Refusal::NotLive { .. })));
        register(a, Kind::Model, std::ptr::null());
        assert!(matches!(lease(a, Kind::Simulation, Access::Read, "a"), Err(Refusal::NotLive { .. })), "wrong kind");
        {
            let r1 = lease(a, Kind::Model, Access::Read, "a").unwrap();
            let _r2 = lease(a, Kind::Model, Access::Read, "a").unwrap();
            assert!(matches!(lease(a, Kind::Model, Access::Write, "a"), Err(Refusal::Busy { .. })));
            assert!(matches!(unregister(a, Kind::Model, "a"), Err(Refusal::Busy { .. })));
            drop(r1);
        }
        {
            let _w = lease(a, Kind::Model, Access::Write, "a").unwrap();
            assert!(matches!(lease(a, Kind::Model, Access::Read, "a"), Err(Refusal::Busy { .. })));
        }
        unregister(a, Kind::Model, "a").unwrap();
        assert!(matches!(unregister(a, Kind::Model, "a"), Err(Refusal::NotLive { .. })), "a double free is refused");
        assert!(!is_live(a, Kind::Model));
        drop(unsafe { Box::from_raw(a) });
    }

    #[test]
    fn children_are_freed_with_their_owner_unless_in_use() {
        let owner = Box::into_raw(Box::new(0u64));
        let kids: Vec<*mut u64> = (0..3).map(|i| Box::into_raw(Box::new(i))).collect();
        register(owner, Kind::FmuInstance, std::ptr::null());
        for k in &kids {
            register(*k, Kind::FmuState, owner.cast());
        }
        unregister(kids[0], Kind::FmuState, "s").unwrap();
        let busy = lease(kids[2], Kind::FmuState, Access::Read, "s").unwrap();
        let list = unregister(owner, Kind::FmuInstance, "c").unwrap();
        assert_eq!(list, vec![kids[1] as usize, kids[2] as usize]);
        assert_eq!(release_children(list), vec![kids[1] as usize]);
        assert!(is_live(kids[2], Kind::FmuState), "a child in use stays live");
        drop(busy);
        unregister(kids[2], Kind::FmuState, "s").unwrap();
        for p in kids.into_iter().chain([owner]) {
            drop(unsafe { Box::from_raw(p) });
        }
    }

    #[test]
    fn arrays_are_checked_for_null_alignment_length_and_finiteness() {
        let values = [1.0, 2.0, f64::NAN];
        unsafe {
            assert_eq!(slice::<f64>(std::ptr::null(), 0, "v", 10).unwrap().len(), 0);
            assert_eq!(slice::<f64>(std::ptr::null(), 1, "v", 10), Err(Refusal::Null("v")));
            assert!(matches!(slice(values.as_ptr(), 11, "v", 10), Err(Refusal::TooLong { .. })));
            assert!(matches!(slice(values.as_ptr(), usize::MAX, "v", usize::MAX), Err(Refusal::TooLong { .. })), "past the address space");
            let misaligned = (values.as_ptr() as *const u8).add(1) as *const f64;
            assert_eq!(slice(misaligned, 1, "v", 10), Err(Refusal::Misaligned("v")));
            assert_eq!(finite_slice(values.as_ptr(), 2, "v").unwrap(), &[1.0, 2.0]);
            assert_eq!(finite_slice(values.as_ptr(), 3, "v"), Err(Refusal::NonFiniteInput("v")));
            let mut out = [0.0; 3];
            assert_eq!(write_finite(out.as_mut_ptr(), "out", &values), Err(Refusal::NonFiniteOutput("out")));
            assert_eq!(out, [0.0; 3], "nothing written on a refusal");
            write_finite(out.as_mut_ptr(), "out", &values[..2]).unwrap();
            assert_eq!(out, [1.0, 2.0, 0.0]);
        }
    }

    #[test]
    fn panics_become_their_text() {
        assert_eq!(catch(|| 3), Ok(3));
        assert_eq!(catch(|| -> i32 { panic!("boom {}", 7) }), Err("boom 7".into()));
        assert_eq!(catch(|| -> i32 { std::panic::panic_any(5u8) }), Err("unknown panic payload".into()));
    }
}
