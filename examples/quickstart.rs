//! Build the scenario's default model, run the LQR law for 10 s through the library API,
//! and print the metrics. Start here.
//!
//! ```text
//! cargo run --release --example quickstart
//! ```

use fbrms::sim::scenario::{initial_arm_angles, tip_position};
use fbrms::sim::trajectory::FigureEight;
use fbrms::multibody::planar::{Model, State};
use fbrms::{FigureEightParams, GainParams, Law, SimConfig, Simulation, SystemParams};
use nalgebra::Vector3;

fn main() -> Result<(), fbrms::Error> {
    // The plant: the paper's 3-link arm on its 3-DoF spring base.
    let model: Model<3> = Model::new(&SystemParams::default())?;

    // Start at rest; the figure-eight is centred on the initial tip position.
    let initial = State::at_rest(Vector3::zeros(), initial_arm_angles());
    let path = FigureEight::new(tip_position(&model, &initial), FigureEightParams::default())?;

    // LQR null-space law with the paper's gains, RK4 at 1 ms; record the base energy at 10 s.
    let duration = 10.0;
    let config = SimConfig::default();
    let mut sim = Simulation::checked(model, Law::Lqr, &GainParams::default(), path, initial, 0.0, duration, config, &[duration])?;
    sim.run_until(duration, |_| {})?;

    let m = sim.metrics();
    println!("LQR, {} s, {} samples", duration, m.samples);
    println!("  RMS tracking error     {:.4} mm", m.rms_error * 1e3);
    println!("  max tracking error     {:.4} mm", m.max_error * 1e3);
    println!("  peak base translation  {:.4} mm", m.peak_base_translation * 1e3);
    println!("  peak base rotation     {:.4} mrad", m.peak_base_rotation * 1e3);
    println!("  base energy at {duration} s   {:.6} J", m.base_energy_at(duration).unwrap_or(f64::NAN));
    println!("  integral of E_b        {:.6} J s", m.base_energy_integral);
    println!("  peak |tau|             {:.2?} N m", m.peak_torque.as_slice());
    if let Some(stats) = sim.controller().riccati_stats() {
        println!("  Riccati: {} cold solves, {} warm Newton steps, {} proven predictions", stats.cold_solves, stats.warm_iterations, stats.predictions);
    }
    Ok(())
}
