//! Recording while simulating allocates nothing: the recorder's rows are reserved up
//! front. Same counting allocator as `alloc_free.rs` (per thread, switched on around the
//! code under test), in its own binary because a global allocator is per binary.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use fbrms::recorder::Recorder;
use fbrms::{scenario, Law, RunParams};

struct Counting;

thread_local! {
    static ACTIVE: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn note_allocation() {
    // try_with: the allocator can run while thread-locals are being torn down.
    let _ = ACTIVE.try_with(|active| {
        if active.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations_in<R>(f: impl FnOnce() -> R) -> (u64, R) {
    COUNT.with(|c| c.set(0));
    ACTIVE.with(|a| a.set(true));
    let r = f();
    ACTIVE.with(|a| a.set(false));
    (COUNT.with(|c| c.get()), r)
}

#[test]
fn the_counter_sees_allocations() {
    let (n, v) = allocations_in(|| vec![1.0f64; 100]);
    assert!(n >= 1 && v.len() == 100, "the counting allocator is blind");
}

#[test]
fn recording_a_run_allocates_nothing() {
    let params = RunParams { duration: 3.0, ..RunParams::default() };
    for law in Law::ALL {
        let mut sim = scenario::tracking::<3>(&params, law, scenario::sim_config(&params)).unwrap();
        let mut recorder = Recorder::<3>::new(0.0, params.duration, 0.01).unwrap();
        let mut progress = 0.0;
        let (n, result) = allocations_in(|| {
            recorder.observe(&sim);
            sim.run_until(params.duration, |s| {
                recorder.observe(s);
                progress = s.time() / params.duration;
            })
        });
        result.unwrap();
        assert_eq!(n, 0, "{law}: {n} allocations while recording");
        assert_eq!(recorder.rows().len(), 301);
        assert_eq!(progress, 1.0);
    }
}
