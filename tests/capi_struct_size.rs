//! The caller-sized structs of the C ABI: every function taking `FbrmsGains`,
//! `FbrmsDiagnostics` or `FbrmsMetrics` reads `struct_size` first and, unless it is this
//! library's `sizeof`, returns `FBRMS_STATUS_ABI_MISMATCH` with a message naming the
//! argument, both sizes and the remedy, and reads or writes nothing else of the block.
//! (`tests/abi/run.sh` runs a C program built against the old header against the library.)

use std::ffi::CStr;
use std::mem::size_of;
use std::ptr;

use fbrms::capi::*;

fn last_message() -> String {
    unsafe { CStr::from_ptr(fbrms_last_error_message()) }.to_str().unwrap().to_owned()
}

const PATTERN: u8 = 0x5A;

/// A block of `T`'s size plus a tail, 8-aligned, filled with a pattern, its first word `size`.
struct Block {
    words: Vec<u64>,
}

impl Block {
    fn new<T>(size: usize) -> Self {
        let mut words = vec![u64::from_ne_bytes([PATTERN; 8]); size_of::<T>() / 8 + 32];
        words[0] = size as u64;
        Block { words }
    }
    fn ptr<T>(&mut self) -> *mut T {
        self.words.as_mut_ptr().cast()
    }
    /// Every byte after the leading `struct_size` is still the pattern.
    fn untouched(&self) -> bool {
        self.words[1..].iter().all(|w| w.to_ne_bytes() == [PATTERN; 8])
    }
}

/// The sizes a program of another header could hand over: none, the struct before it grew
/// (FbrmsGains of c648b45 had 104 bytes), one word short or long, garbage.
fn wrong_sizes<T>() -> [usize; 6] {
    [0, 104, size_of::<T>() - 8, size_of::<T>() + 8, 0x5A5A_5A5A_5A5A_5A5A, usize::MAX]
}

fn assert_refused(status: FbrmsStatus, argument: &str, type_name: &str, got: usize, expected: usize) {
    assert_eq!(status, FbrmsStatus::AbiMismatch, "{argument} with struct_size {got}");
    let message = last_message();
    let wanted = format!("{argument}.struct_size is {got}, but {type_name} of this library (ABI {FBRMS_ABI_VERSION}) has {expected} bytes");
    assert!(message.starts_with(&wanted), "{message}");
    assert!(message.contains("FBRMS_SIZED") && message.chars().count() < 200, "{message}");
    assert_eq!(unsafe { CStr::from_ptr(fbrms_status_name(status as i32)) }.to_str().unwrap(), "FBRMS_STATUS_ABI_MISMATCH");
}

fn model() -> *mut FbrmsModel {
    let mut m = ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_default(&mut m) }, FbrmsStatus::Ok);
    m
}

fn gains() -> FbrmsGains {
    let mut g = FbrmsGains::sized();
    assert_eq!(unsafe { fbrms_gains_default(&mut g) }, FbrmsStatus::Ok);
    g
}

#[test]
fn sized_structs_start_with_their_size_and_are_filled_with_it() {
    for (offset, size, got) in [
        (std::mem::offset_of!(FbrmsGains, struct_size), size_of::<FbrmsGains>(), FbrmsGains::sized().struct_size),
        (std::mem::offset_of!(FbrmsDiagnostics, struct_size), size_of::<FbrmsDiagnostics>(), FbrmsDiagnostics::sized().struct_size),
        (std::mem::offset_of!(FbrmsMetrics, struct_size), size_of::<FbrmsMetrics>(), FbrmsMetrics::sized().struct_size),
    ] {
        assert_eq!((offset, got), (0, size));
    }
    // ABI 1's layout was COUPLED's five weights and struct_size on top of the 104 bytes of
    // c648b45: 152 bytes. ABI 2 (spatial arms) adds a seventh joint damping, three base
    // gains and energy_gain_count.
    assert_eq!(size_of::<FbrmsGains>(), 104 + 5 * 8 + 8 + 8 + 3 * 8 + 8);
    // Every caller-sized struct of ABI 1 (sizes as tests/abi/v1_header/fbrms.h laid them
    // out) differs in size from ABI 2's, so a program of ABI 1 is refused at its first call
    // with any of them.
    for (v1, v2) in [(152, size_of::<FbrmsGains>()), (288, size_of::<FbrmsDiagnostics>()), (224, size_of::<FbrmsMetrics>())] {
        assert_ne!(v1, v2);
    }
    let g = gains();
    assert_eq!(g.struct_size, size_of::<FbrmsGains>());
    assert_eq!((g.kp, g.joint_damping_count, g.lqr_weight), (200.0, 3, 1e-3));
    assert_eq!(fbrms_abi_version(), FBRMS_ABI_VERSION);
}

#[test]
fn gains_default_refuses_another_size_and_writes_nothing() {
    for size in wrong_sizes::<FbrmsGains>() {
        let mut block = Block::new::<FbrmsGains>(size);
        let status = unsafe { fbrms_gains_default(block.ptr()) };
        assert_refused(status, "gains", "FbrmsGains", size, size_of::<FbrmsGains>());
        assert!(block.untouched() && block.words[0] == size as u64, "struct_size {size}: the block was written");
    }
}

#[test]
fn constructors_refuse_gains_of_another_size_and_hand_out_null() {
    let m = model();
    let angles = [-0.344, 0.785, -1.049];
    for size in wrong_sizes::<FbrmsGains>() {
        let mut block = Block::new::<FbrmsGains>(size);
        let mut sim = 8usize as *mut FbrmsSim;
        let status = unsafe { fbrms_sim_new(m, FBRMS_LAW_LQR, block.ptr(), 1e-3, &mut sim) };
        assert_refused(status, "gains", "FbrmsGains", size, size_of::<FbrmsGains>());
        assert!(sim.is_null());
        let mut sim = 8usize as *mut FbrmsSim;
        let status = unsafe { fbrms_sim_new_with_angles(m, FBRMS_LAW_BEDP, block.ptr(), 1e-3, angles.as_ptr(), &mut sim) };
        assert_refused(status, "gains", "FbrmsGains", size, size_of::<FbrmsGains>());
        assert!(sim.is_null());
        let mut controller = 8usize as *mut FbrmsController;
        let status = unsafe { fbrms_controller_new(m, FBRMS_LAW_MBDF, block.ptr(), &mut controller) };
        assert_refused(status, "gains", "FbrmsGains", size, size_of::<FbrmsGains>());
        assert!(controller.is_null());
        assert!(block.untouched());
    }
    // The right size with the same values goes through.
    let g = gains();
    let mut sim = ptr::null_mut();
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_LQR, &g, 1e-3, &mut sim) }, FbrmsStatus::Ok);
    unsafe { fbrms_sim_free(sim) };
    unsafe { fbrms_model_free(m) };
}

#[test]
fn outputs_refuse_another_size_and_write_nothing() {
    let m = model();
    let g = gains();
    let mut sim = ptr::null_mut();
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_MBDF, &g, 1e-3, &mut sim) }, FbrmsStatus::Ok);
    assert_eq!(unsafe { fbrms_sim_step(sim, 10) }, FbrmsStatus::Ok);
    let mut controller = ptr::null_mut();
    assert_eq!(unsafe { fbrms_controller_new(m, FBRMS_LAW_MBDF, &g, &mut controller) }, FbrmsStatus::Ok);
    let (q, zero) = ([0.01, -0.01, 0.001, -0.344, 0.785, -1.049], [0.0; 6]);
    let x_d = [1.0, 1.0];
    let mut tau = [0.0; 3];
    assert_eq!(
        unsafe { fbrms_controller_torque(controller, q.as_ptr(), zero.as_ptr(), x_d.as_ptr(), zero.as_ptr(), zero.as_ptr(), tau.as_mut_ptr()) },
        FbrmsStatus::Ok
    );
    for size in wrong_sizes::<FbrmsMetrics>() {
        let mut block = Block::new::<FbrmsMetrics>(size);
        let status = unsafe { fbrms_sim_metrics(sim, block.ptr()) };
        assert_refused(status, "metrics", "FbrmsMetrics", size, size_of::<FbrmsMetrics>());
        assert!(block.untouched());
    }
    for size in wrong_sizes::<FbrmsDiagnostics>() {
        let mut block = Block::new::<FbrmsDiagnostics>(size);
        let status = unsafe { fbrms_sim_diagnostics(sim, block.ptr()) };
        assert_refused(status, "diagnostics", "FbrmsDiagnostics", size, size_of::<FbrmsDiagnostics>());
        assert!(block.untouched());
        let status = unsafe { fbrms_controller_diagnostics(controller, block.ptr()) };
        assert_refused(status, "diagnostics", "FbrmsDiagnostics", size, size_of::<FbrmsDiagnostics>());
        assert!(block.untouched());
    }
    // The right sizes are filled, struct_size kept, nothing written past the struct.
    let mut block = Block::new::<FbrmsMetrics>(size_of::<FbrmsMetrics>());
    assert_eq!(unsafe { fbrms_sim_metrics(sim, block.ptr()) }, FbrmsStatus::Ok);
    let metrics: FbrmsMetrics = unsafe { block.ptr::<FbrmsMetrics>().read() };
    assert_eq!((metrics.struct_size, metrics.samples, metrics.n_m), (size_of::<FbrmsMetrics>(), 11, 3));
    let tail = &block.words[size_of::<FbrmsMetrics>() / 8..];
    assert!(tail.iter().all(|w| w.to_ne_bytes() == [PATTERN; 8]), "written past FbrmsMetrics");
    let mut d = FbrmsDiagnostics::sized();
    assert_eq!(unsafe { fbrms_controller_diagnostics(controller, &mut d) }, FbrmsStatus::Ok);
    assert_eq!((d.struct_size, d.n_m, d.tau), (size_of::<FbrmsDiagnostics>(), 3, [tau[0], tau[1], tau[2], 0.0, 0.0, 0.0, 0.0]));
    unsafe {
        fbrms_controller_free(controller);
        fbrms_sim_free(sim);
        fbrms_model_free(m);
    }
}

#[test]
fn a_null_struct_is_still_a_null_pointer() {
    assert_eq!(unsafe { fbrms_gains_default(ptr::null_mut()) }, FbrmsStatus::NullPointer);
    assert!(last_message().contains("gains"), "{}", last_message());
}
