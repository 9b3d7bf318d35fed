//! The cost of full closed-loop steps (control + RK4) of the tracking scenario, per law, in
//! one process: the instrument for step-cost decisions under an instruction counter, whose
//! counts (unlike times on a shared machine) repeat from run to run.
//!
//! ```text
//! cargo build --release --example step_cost
//! valgrind --tool=callgrind --callgrind-out-file=cg.out target/release/examples/step_cost 20000 none lqr
//! valgrind --tool=callgrind --callgrind-out-file=cg7.out target/release/examples/step_cost --scenario spatial7 5000 none lqr coupled
//! valgrind --tool=callgrind --callgrind-out-file=cgu.out target/release/examples/step_cost --scenario spatial7 --params examples/params/spatial7_urdf.json 5000 lqr
//! callgrind_annotate --inclusive=yes cg.out | grep measured_
//! ```
//!
//! With `--params FILE` (a spatial file of a 7-joint arm, its URDF found beside it) the
//! file's run is measured too, in `measured_file_<law>`, next to the scenario's: the URDF
//! twin of spatial7 costs what the hand-written arm costs, instruction for instruction.
//!
//! Each law's steps run inside its own `measured_<scenario>_<law>` function (the stretch from
//! 5 s on, the bench's), so that the annotation names each law's inclusive instruction count;
//! the set-up (a run to 5 s) lies outside them. Without valgrind it prints wall times.

use std::hint::black_box;
use std::time::Instant;

use fbrms::multibody::{planar, spatial, Multibody};
use fbrms::params::spatial::spatial7_run;
use fbrms::params::{AnyRunParams, Scenario};
use fbrms::sim::scenario;
use fbrms::sim::trajectory::Trajectory;
use fbrms::{Law, RunParams, Simulation};

/// Where the measured stretch starts, s (the bench's tracking phase).
const START: f64 = 5.0;

#[inline(always)]
fn steps<M: Multibody<NB, NT, NM>, T: Trajectory<NT>, const NB: usize, const NT: usize, const NM: usize>(sim: &mut Simulation<M, T, NB, NT, NM>, count: usize) {
    for _ in 0..count {
        sim.step().expect("scenario step");
    }
    black_box(sim.state());
}

// Each body differs (its tag), so that the linker cannot fold them into one symbol.
macro_rules! measured {
    ($($name:ident = $tag:literal),*) => {
        $(#[inline(never)]
        fn $name<M: Multibody<NB, NT, NM>, T: Trajectory<NT>, const NB: usize, const NT: usize, const NM: usize>(sim: &mut Simulation<M, T, NB, NT, NM>, count: usize) {
            black_box($tag);
            steps(sim, count)
        })*
    };
}
measured!(
    measured_planar_none = 0, measured_planar_mbdf = 1, measured_planar_bedp = 2, measured_planar_lqr = 3, measured_planar_coupled = 4,
    measured_spatial7_none = 10, measured_spatial7_mbdf = 11, measured_spatial7_bedp = 12, measured_spatial7_lqr = 13, measured_spatial7_coupled = 14,
    measured_file_none = 20, measured_file_mbdf = 21, measured_file_bedp = 22, measured_file_lqr = 23, measured_file_coupled = 24
);

/// Runs `law`'s stretch with `run` and prints its wall time and Riccati bookkeeping.
fn measure<M: Multibody<NB, NT, NM>, T: Trajectory<NT>, const NB: usize, const NT: usize, const NM: usize>(mut sim: Simulation<M, T, NB, NT, NM>, law: Law, count: usize, run: fn(&mut Simulation<M, T, NB, NT, NM>, usize)) {
    sim.run_until(START, |_| {}).expect("run to the measured stretch");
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

fn main() {
    let mut args = std::env::args().skip(1).peekable();
    let usage = "usage: step_cost [--scenario planar|spatial7] [--params FILE] STEPS LAW [LAW...]";
    let mut scenario_name = "planar".to_string();
    let mut file: Option<std::path::PathBuf> = None;
    while let Some(flag) = args.next_if(|a| a.starts_with("--")) {
        let value = args.next().expect(usage);
        match flag.as_str() {
            "--scenario" => scenario_name = value,
            "--params" => file = Some(value.into()),
            other => panic!("unknown option {other}; {usage}"),
        }
    }
    // The file's parameters are read (and its URDF parsed) here, outside every measured stretch.
    let file_params = file.map(|path| {
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let folder = path.parent().unwrap_or(std::path::Path::new("."));
        match AnyRunParams::load_in(Some(&text), Some(Scenario::Spatial7), folder).unwrap_or_else(|e| panic!("{}: {e}", path.display())) {
            (_, AnyRunParams::Spatial(p), _) => p,
            _ => unreachable!("loaded over spatial7"),
        }
    });
    let count: usize = args.next().and_then(|s| s.parse().ok()).expect(usage);
    let laws: Vec<Law> = args.map(|name| Law::from_name(&name).unwrap_or_else(|| panic!("unknown law {name}; {usage}"))).collect();
    assert!(!laws.is_empty(), "{usage}");
    for law in laws {
        match scenario_name.as_str() {
            "planar" => {
                let params = RunParams::default();
                let sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)).expect("scenario");
                let run = match law {
                    Law::None => measured_planar_none,
                    Law::Mbdf => measured_planar_mbdf,
                    Law::Bedp => measured_planar_bedp,
                    Law::Lqr => measured_planar_lqr,
                    Law::Coupled => measured_planar_coupled,
                };
                measure(sim, law, count, run);
            }
            "spatial7" => {
                let params = spatial7_run();
                let sim = scenario::tracking::<spatial::Model<3, 7>, 6, 3, 7>(&params, law, scenario::sim_config(&params)).expect("scenario");
                let run = match law {
                    Law::None => measured_spatial7_none,
                    Law::Mbdf => measured_spatial7_mbdf,
                    Law::Bedp => measured_spatial7_bedp,
                    Law::Lqr => measured_spatial7_lqr,
                    Law::Coupled => measured_spatial7_coupled,
                };
                measure(sim, law, count, run);
            }
            other => panic!("unknown scenario {other}; {usage}"),
        }
        if let Some(params) = &file_params {
            let sim = scenario::tracking::<spatial::Model<3, 7>, 6, 3, 7>(params, law, scenario::sim_config(params)).expect("the file's scenario (a 7-joint arm)");
            let run = match law {
                Law::None => measured_file_none,
                Law::Mbdf => measured_file_mbdf,
                Law::Bedp => measured_file_bedp,
                Law::Lqr => measured_file_lqr,
                Law::Coupled => measured_file_coupled,
            };
            print!("file ");
            measure(sim, law, count, run);
        }
    }
}
