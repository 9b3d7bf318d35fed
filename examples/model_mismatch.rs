//! How the null-space laws degrade when the controller's model of the system is wrong: the
//! plant is the reference scenario, the controller believes the base springs `K_b` or the
//! last link's mass (the payload link) 20 % off. Runs the 100 s tracking case for every law
//! and case on all cores and prints a table (the README's).
//!
//! ```text
//! cargo run --release --example model_mismatch [-- --duration S]
//! ```

use fbrms::sim::scenario;
use fbrms::multibody::planar;
use fbrms::{Law, RunParams, SystemParams};

/// One way of being wrong: a name and what the controller believes instead of the truth.
struct Belief {
    name: &'static str,
    change: fn(&mut SystemParams),
}

const BELIEFS: [Belief; 5] = [
    Belief { name: "exact model", change: |_| {} },
    Belief { name: "K_b -20 %", change: |s| s.base_stiffness.iter_mut().for_each(|k| *k *= 0.8) },
    Belief { name: "K_b +20 %", change: |s| s.base_stiffness.iter_mut().for_each(|k| *k *= 1.2) },
    Belief { name: "m_link[last] -20 %", change: |s| s.links.last_mut().expect("an arm has links").mass *= 0.8 },
    Belief { name: "m_link[last] +20 %", change: |s| s.links.last_mut().expect("an arm has links").mass *= 1.2 },
];

fn run(law: Law, belief: &Belief, duration: f64) -> Result<fbrms::RunMetrics<3>, fbrms::Error> {
    let mut params = RunParams { duration, ..RunParams::default() };
    let mut believed = params.system.clone();
    (belief.change)(&mut believed);
    params.controller_system = Some(believed);
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params))?;
    sim.run_until(duration, |_| {})?;
    Ok(sim.metrics())
}

/// A stopped run in a few words: when, and which guard stopped it.
fn stop_reason(e: &fbrms::Error) -> String {
    match e {
        fbrms::Error::RedundancySingular { time, .. } => format!("stops at {time:.2} s: H_bm S loses rank (health floor)"),
        fbrms::Error::Diverged { time, cause } => format!("diverges at {time:.2} s ({cause})"),
        other => format!("stops: {other}"),
    }
}

fn main() {
    let mut duration = 100.0;
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--duration") {
        duration = args.get(i + 1).and_then(|v| v.parse().ok()).filter(|d: &f64| *d > 0.0 && d.is_finite()).unwrap_or_else(|| {
            eprintln!("--duration needs a positive number of seconds");
            std::process::exit(2)
        });
    }
    let cases: Vec<(Law, &Belief)> = BELIEFS.iter().flat_map(|b| Law::ALL.into_iter().map(move |l| (l, b))).collect();
    // Every run is independent: spread them over the cores, results in the table's order.
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<Option<Result<fbrms::RunMetrics<3>, fbrms::Error>>> = (0..cases.len()).map(|_| None).collect();
    let slots: Vec<std::sync::Mutex<&mut Option<_>>> = results.iter_mut().map(std::sync::Mutex::new).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((law, belief)) = cases.get(i) else { break };
                **slots[i].lock().expect("no worker panics") = Some(run(*law, belief, duration));
            });
        }
    });
    drop(slots);

    println!("Model mismatch: plant = the reference scenario, the controller's model off as named; tracking, {duration} s");
    println!("{:<20} {:<5} {:>10} {:>10} {:>14} {:>12} {:>18}", "controller believes", "law", "RMS err mm", "max err mm", "base transl mm", "E_b(end) J", "int E_b J s");
    for ((law, belief), result) in cases.iter().zip(results) {
        match result.expect("every case ran") {
            Ok(m) => println!(
                "{:<20} {:<5} {:>10.4} {:>10.4} {:>14.1} {:>12.3e} {:>18.1}",
                belief.name,
                law.name().to_uppercase(),
                m.rms_error * 1e3,
                m.max_error * 1e3,
                m.peak_base_translation * 1e3,
                m.final_base_energy,
                m.base_energy_integral
            ),
            Err(e) => println!("{:<20} {:<5} {}", belief.name, law.name().to_uppercase(), stop_reason(&e)),
        }
    }
}
