//! The cost of initialising the spatial7 closed-loop FMU, per law, in one process: the
//! instrument for the init cost under an instruction counter (whose counts repeat on a
//! shared machine where times do not).
//!
//! ```text
//! cargo build --release --example init_cost
//! valgrind --tool=callgrind --callgrind-out-file=cgi.out target/release/examples/init_cost 20
//! callgrind_annotate --inclusive=yes cgi.out | grep measured_
//! ```
//!
//! Each law's `count` initialisations run inside its own `measured_<law>` function:
//! `fmi2Instantiate`, `fmi2SetupExperiment`, `fmi2EnterInitializationMode`, the law set,
//! `fmi2ExitInitializationMode`, `fmi2FreeInstance` (the first instance, which reads the
//! resources and builds the interface into the process-wide cache, runs before them). A
//! second pair, `measured_exit_<law>`, times `fmi2ExitInitializationMode` alone after a
//! reset (the `init` bench's loop). Without valgrind it prints wall times.

use std::ffi::CString;
use std::hint::black_box;
use std::ptr::null_mut;
use std::time::Instant;

use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{CallbackFunctions, Fmi2Component, FMI2_CO_SIMULATION};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::Law;

struct Fmu {
    guid: CString,
    location: CString,
    law_vr: u32,
}

impl Fmu {
    /// The spatial7 closed-loop FMU, its resources written to a scratch folder.
    fn spatial7() -> Self {
        let run = fbrms::params::spatial::spatial7_run();
        let dir = std::env::temp_dir().join("fbrms-example-init-cost").join("resources");
        std::fs::create_dir_all(&dir).expect("scratch folder");
        std::fs::write(dir.join(fbrms::fmi::resources::RESOURCE_FILE), fbrms::fmi::resources::ResourceFile::new(Kind::ClosedLoop, run.clone()).to_json()).expect("resources file");
        let interface = Interface::new(Kind::ClosedLoop, &run).expect("spatial7 interface");
        let law_vr = interface.by_name("controller").expect("the law's variable").value_reference;
        Fmu { guid: CString::new(interface.guid()).unwrap(), location: CString::new(format!("file://{}", dir.display())).unwrap(), law_vr }
    }

    fn instantiate(&self) -> Fmi2Component {
        let callbacks = CallbackFunctions { logger: None, allocate_memory: None, free_memory: None, step_finished: None, component_environment: null_mut() };
        let c = unsafe { fmi2Instantiate(c"init_cost".as_ptr(), FMI2_CO_SIMULATION, self.guid.as_ptr(), self.location.as_ptr(), &callbacks, 0, 0) };
        assert!(!c.is_null(), "fmi2Instantiate");
        c
    }

    /// Setup, initialization mode, the law; `fmi2ExitInitializationMode` left to the caller.
    fn enter(&self, c: Fmi2Component, law: Law) {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 100.0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(unsafe { fmi2SetInteger(c, &self.law_vr, 1, &law.code()) }, 0);
    }

    /// One whole initialisation, from `fmi2Instantiate` to the end of `fmi2ExitInitializationMode`.
    #[inline(always)]
    fn whole(&self, law: Law) {
        let c = self.instantiate();
        self.enter(c, law);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        unsafe { fmi2FreeInstance(black_box(c)) };
    }

    /// `fmi2ExitInitializationMode` after a reset, as `benches/init.rs` times it.
    #[inline(always)]
    fn exit_after_reset(&self, c: Fmi2Component, law: Law) {
        assert_eq!(fmi2Reset(c), 0);
        self.enter(c, law);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
    }
}

// Each body differs (its tag), so that the linker cannot fold them into one symbol.
macro_rules! measured {
    ($($name:ident = $tag:literal, $law:expr);*) => {
        $(#[inline(never)]
        fn $name(fmu: &Fmu, count: usize) {
            black_box($tag);
            for _ in 0..count {
                fmu.whole($law);
            }
        })*
    };
}
measured!(measured_none = 0, Law::None; measured_lqr = 1, Law::Lqr);

macro_rules! measured_exit {
    ($($name:ident = $tag:literal, $law:expr);*) => {
        $(#[inline(never)]
        fn $name(fmu: &Fmu, c: Fmi2Component, count: usize) {
            black_box($tag);
            for _ in 0..count {
                fmu.exit_after_reset(c, $law);
            }
        })*
    };
}
measured_exit!(measured_exit_none = 2, Law::None; measured_exit_lqr = 3, Law::Lqr);

fn main() {
    let count: usize = std::env::args().nth(1).map_or(20, |a| a.parse().expect("count: a whole number"));
    let fmu = Fmu::spatial7();
    // The first instance fills the interface cache (outside the measured functions).
    fmu.whole(Law::None);
    let timed = |label: &str, f: &dyn Fn()| {
        let t = Instant::now();
        f();
        println!("{label:>12}: {:8.1} us per initialisation", t.elapsed().as_secs_f64() * 1e6 / count as f64);
    };
    timed("whole none", &|| measured_none(&fmu, count));
    timed("whole lqr", &|| measured_lqr(&fmu, count));
    let c = fmu.instantiate();
    timed("exit none", &|| measured_exit_none(&fmu, c, count));
    timed("exit lqr", &|| measured_exit_lqr(&fmu, c, count));
    unsafe { fmi2FreeInstance(c) };
}
