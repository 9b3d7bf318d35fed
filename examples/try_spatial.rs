use fbrms::multibody::spatial;
use fbrms::params::spatial::{planar6_run, spatial7_run};
use fbrms::sim::scenario;
use fbrms::Law;
use std::time::Instant;
fn main() {
    let which = std::env::args().nth(1).unwrap_or("spatial7".into());
    let only = std::env::var("LAW").ok().and_then(|l| Law::from_name(&l));
    for law in Law::ALL.into_iter().filter(|l| only.map_or(true, |o| o == *l)) {
        let t0 = Instant::now();
        if which == "spatial7" {
            let mut p = spatial7_run();
            let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
            if let Some(v) = env("QPHI") { p.gains.coupled_posture_weight = v; }
            if let Some(v) = env("QPHID") { p.gains.coupled_posture_rate_weight = v; }
            if let Some(v) = env("RU") { p.gains.coupled_input_weight = v; }
            if let Some(v) = env("FF") { p.gains.coupled_feedforward = v; }
            if let Some(v) = env("REFRESH") { p.gains.coupled_refresh_period = v; }
            p.duration = std::env::var("DURATION").ok().and_then(|v| v.parse().ok()).unwrap_or(p.duration);
            p.relative_health_floor = std::env::var("FLOOR").ok().and_then(|v| v.parse().ok()).unwrap_or(p.relative_health_floor);
            let mut minh = f64::INFINITY;
            let r = scenario::tracking::<spatial::Model<3, 7>, _, _, _>(&p, law, scenario::sim_config(&p)).and_then(|mut s| { s.run_until(p.duration, |s| { minh = minh.min(s.snapshot().control.relative_health); })?; println!("  stats {:?}", s.controller().riccati_stats()); Ok(s.metrics()) });
            println!("  min relative health {minh:e}");
            match r { Ok(m) => println!("{law}: rms {:.4} mm max {:.4} mm transl {:.3} mm rot {:.3} mrad Eb40 {:?} Eb100 {:?} int {:.4} tau {:?}  {:.2}s", m.rms_error*1e3, m.max_error*1e3, m.peak_base_translation*1e3, m.peak_base_rotation*1e3, m.base_energy_at(40.0), m.base_energy_at(100.0), m.base_energy_integral, m.peak_torque.as_slice().iter().map(|v| (v*10.0).round()/10.0).collect::<Vec<_>>(), t0.elapsed().as_secs_f64()), Err(e) => println!("{law}: {e}  {:.2}s", t0.elapsed().as_secs_f64()) }
        } else {
            let p = planar6_run();
            let r = scenario::tracking::<spatial::Model<2, 3>, _, _, _>(&p, law, scenario::sim_config(&p)).and_then(|mut s| { s.run_until(p.duration, |_| {})?; Ok(s.metrics()) });
            match r { Ok(m) => println!("{law}: rms {:.6e} max {:.6e} transl {:.6e} rot {:.6e} Eb40 {:?} Eb100 {:?} int {:.6e} {:.2}s", m.rms_error, m.max_error, m.peak_base_translation, m.peak_base_rotation, m.base_energy_at(40.0), m.base_energy_at(100.0), m.base_energy_integral, t0.elapsed().as_secs_f64()), Err(e) => println!("{law}: {e}") }
        }
    }
}
