//! Where the spatial7 LQR step's time goes between the proven predictions and the rare
//! updates: the tracking run's steps from 5 s to 35 s, each timed and classed by what its
//! Riccati update did (a prediction proven as it stood, one proven after a fresh residual
//! reference, an operator refresh, a Newton step), and each class's cost over a plain step
//! spread over the stretch.
//!
//! ```text
//! cargo run --release --example rare_split
//! ```

use std::time::Instant;

use fbrms::linalg::care::RiccatiStats;
use fbrms::multibody::spatial;
use fbrms::params::spatial::spatial7_run;
use fbrms::sim::scenario;
use fbrms::sim::trajectory::FigureEight;
use fbrms::{Law, Simulation};

const STEPS: usize = 30_000;

fn main() {
    let params = spatial7_run();
    let mut sim = scenario::tracking::<spatial::Model<3, 7>, 6, 3, 7>(&params, Law::Lqr, scenario::sim_config(&params)).expect("scenario");
    sim.run_until(5.0, |_| {}).expect("run to the stretch");
    let stats = |s: &Simulation<spatial::Model<3, 7>, FigureEight<3>, 6, 3, 7>| -> RiccatiStats { s.controller().riccati_stats().expect("the LQR law keeps Riccati stats") };
    let names = ["proven prediction", "fresh reference", "operator refresh", "Newton step"];
    let mut classes = [(0u128, 0usize); 4];
    for _ in 0..STEPS {
        let before = stats(&sim);
        let t = Instant::now();
        sim.step().expect("step");
        let ns = t.elapsed().as_nanos();
        let after = stats(&sim);
        let class = if after.warm_iterations != before.warm_iterations || after.cold_solves != before.cold_solves {
            3
        } else if after.operator_refreshes != before.operator_refreshes {
            2
        } else if after.residual_references != before.residual_references {
            1
        } else {
            0
        };
        classes[class].0 += ns;
        classes[class].1 += 1;
    }
    let plain = classes[0].0 as f64 / classes[0].1 as f64;
    for (name, (total, count)) in names.iter().zip(classes) {
        let mean = total as f64 / count.max(1) as f64;
        println!("{name:18} {count:6} steps, {mean:7.0} ns each, {:5.0} ns over a plain step per step of the stretch", (mean - plain) * count as f64 / STEPS as f64);
    }
}
