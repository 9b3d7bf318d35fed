//! Prints a scenario's tracking metrics for every law from the pure-Rust core, as
//! `LAW KEY VALUE` lines with round-trip precision: the reference that `tests/cpp/` checks
//! the C ABI's `fbrms_sim_*` run against.
//!
//! `cargo run --release --example capi_reference -- SECONDS [SCENARIO]` (default 100 s of
//! the planar scenario; SCENARIO `spatial7` for the 7-joint spatial arm, the run
//! `fbrms_sim_new` makes of a model from `fbrms defaults --scenario spatial7`'s `system`).

use fbrms::multibody::{planar, spatial, Multibody};
use fbrms::params::{spatial::spatial7_run, SystemDescription};
use fbrms::sim::scenario;
use fbrms::{Law, RunParams};

fn print_law<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<M::Params>, law: Law, steps: u64) -> Result<(), Box<dyn std::error::Error>>
where
    M::Params: SystemDescription,
{
    let mut sim = scenario::tracking::<M, NB, NT, NM>(params, law, scenario::sim_config(params))?;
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
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seconds: f64 = std::env::args().nth(1).map_or(Ok(100.0), |s| s.parse())?;
    let scenario = std::env::args().nth(2).unwrap_or_else(|| "planar".into());
    let steps = (seconds / 1e-3).round() as u64;
    println!("all seconds {seconds:?}");
    for law in Law::ALL {
        match scenario.as_str() {
            "planar" => print_law::<planar::Model<3>, 3, 2, 3>(&RunParams::default(), law, steps)?,
            "spatial7" => print_law::<spatial::Model<3, 7>, 6, 3, 7>(&spatial7_run(), law, steps)?,
            other => return Err(format!("unknown scenario {other} (planar or spatial7)").into()),
        }
    }
    Ok(())
}
