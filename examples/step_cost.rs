//! The cost of full closed-loop steps (control + RK4) of the tracking scenario, per law, in
//! one process: the instrument for step-cost decisions under an instruction counter, whose
//! counts (unlike times on a shared machine) repeat from run to run.
//!
//! ```text
//! cargo build --release --example step_cost
//! valgrind --tool=callgrind --callgrind-out-file=cg.out target/release/examples/step_cost 20000 none lqr
//! callgrind_annotate --inclusive=yes cg.out | grep measured_steps
//! ```
//!
//! Each law's steps run inside its own `measured_steps_<law>` function (the stretch from 5 s
//! on, the bench's), so that the annotation names each law's inclusive instruction count;
//! the set-up (a run to 5 s) lies outside them. Without valgrind it prints wall times.

use std::hint::black_box;
use std::time::Instant;

use fbrms::sim::trajectory::FigureEight;
use fbrms::multibody::planar;
use fbrms::sim::scenario;
use fbrms::{Law, RunParams, PlanarSimulation};

/// Where the measured stretch starts, s (the bench's tracking phase).
const START: f64 = 5.0;

#[inline(never)]
fn steps(sim: &mut PlanarSimulation<3, FigureEight>, count: usize) {
    for _ in 0..count {
        sim.step().expect("scenario step");
    }
    black_box(sim.state());
}

// Each body differs (its tag), so that the linker cannot fold the five into one symbol.
macro_rules! measured {
    ($($name:ident = $tag:literal),*) => {
        $(#[inline(never)]
        fn $name(sim: &mut PlanarSimulation<3, FigureEight>, count: usize) {
            black_box($tag);
            steps(sim, count)
        })*
    };
}
measured!(measured_steps_none = 0, measured_steps_mbdf = 1, measured_steps_bedp = 2, measured_steps_lqr = 3, measured_steps_coupled = 4);

fn main() {
    let mut args = std::env::args().skip(1);
    let usage = "usage: step_cost STEPS LAW [LAW...]";
    let count: usize = args.next().and_then(|s| s.parse().ok()).expect(usage);
    let laws: Vec<Law> = args.map(|name| Law::from_name(&name).unwrap_or_else(|| panic!("unknown law {name}; {usage}"))).collect();
    assert!(!laws.is_empty(), "{usage}");
    let params = RunParams::default();
    for law in laws {
        let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)).expect("scenario");
        sim.run_until(START, |_| {}).expect("run to the measured stretch");
        let run = match law {
            Law::None => measured_steps_none,
            Law::Mbdf => measured_steps_mbdf,
            Law::Bedp => measured_steps_bedp,
            Law::Lqr => measured_steps_lqr,
            Law::Coupled => measured_steps_coupled,
        };
        let before = sim.controller().riccati_stats();
        let t = Instant::now();
        run(&mut sim, count);
        let ns = t.elapsed().as_nanos() as f64 / count as f64;
        // The Riccati updates of the measured stretch alone.
        let stats = match (before, sim.controller().riccati_stats()) {
            (Some(b), Some(a)) => format!(
                ", Riccati over the stretch: {} cold, {} warm, {} operator refreshes, {} predictions, {} residual references",
                a.cold_solves - b.cold_solves,
                a.warm_iterations - b.warm_iterations,
                a.operator_refreshes - b.operator_refreshes,
                a.predictions - b.predictions,
                a.residual_references - b.residual_references
            ),
            _ => String::new(),
        };
        println!("{}: {count} steps from {START} s, {ns:.0} ns/step{stats}", law.name());
    }
}
