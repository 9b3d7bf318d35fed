//! Prints the scenario's tracking metrics for the four laws from the pure-Rust core, as
//! `LAW KEY VALUE` lines with round-trip precision: the reference that `tests/cpp/` checks
//! the C ABI's `fbrms_sim_*` run against.
//!
//! `cargo run --release --example capi_reference -- SECONDS` (default 100).

use fbrms::sim::scenario;
use fbrms::multibody::planar;
use fbrms::{Law, RunParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seconds: f64 = std::env::args().nth(1).map_or(Ok(100.0), |s| s.parse())?;
    let steps = (seconds / 1e-3).round() as u64;
    println!("all seconds {seconds:?}");
    for law in Law::ALL {
        let params = RunParams::default();
        let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params))?;
        for _ in 0..steps {
            sim.step()?;
        }
        let m = sim.metrics();
        let name = law.name();
        println!("{name} samples {}", m.samples);
        for (key, value) in [
            ("rms_error", m.rms_error),
            ("max_error", m.max_error),
            ("peak_base_translation", m.peak_base_translation),
            ("peak_base_rotation", m.peak_base_rotation),
            ("base_energy_integral", m.base_energy_integral),
            ("final_base_energy", m.final_base_energy),
        ] {
            println!("{name} {key} {value:?}");
        }
        for (i, t) in m.peak_torque.iter().enumerate() {
            println!("{name} peak_torque{i} {t:?}");
        }
        if let Some(e) = m.base_energy_at(params.trajectory.period) {
            println!("{name} energy_at_40 {e:?}");
        }
    }
    Ok(())
}
