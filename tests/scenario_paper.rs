//! The scenario's expected outcome as assertions: tracking accuracy, the ordering of the
//! laws' base damping, refusal of an unreachable figure, and divergence reported as an
//! error for a figure just past the edge. The metrics are re-derived here from the states.

use fbrms::multibody::planar::{Mount, base_energy, compute_kinematics, compute_mass_matrix, Data};
use fbrms::multibody::planar;
use fbrms::sim::scenario;
use fbrms::{Error, Law, RunParams, PlanarSimulation, Trajectory};

/// Metrics recomputed from each state the run passes through (not from the core's accumulator).
#[derive(Default, Debug)]
struct Independent {
    samples: u64,
    sum_sq: f64,
    max_error: f64,
    energy_integral: f64,
    last: Option<(f64, f64)>,
    energy_at_40: Option<f64>,
    final_energy: f64,
}

impl Independent {
    fn observe<T: Trajectory>(&mut self, sim: &PlanarSimulation<3, T>, data: &mut Data<3>) {
        let s = sim.state();
        compute_kinematics(sim.model(), data, &s.q);
        compute_mass_matrix(sim.model(), data);
        let error = (data.tip - sim.trajectory().sample(sim.time()).position).norm();
        let e_b = base_energy(sim.model(), data, s, &Mount::FIXED);
        self.samples += 1;
        self.sum_sq += error * error;
        self.max_error = self.max_error.max(error);
        if let Some((t0, e0)) = self.last {
            self.energy_integral += 0.5 * (sim.time() - t0) * (e0 + e_b);
        }
        if (sim.time() - 40.0).abs() < 1e-9 {
            self.energy_at_40 = Some(e_b);
        }
        self.last = Some((sim.time(), e_b));
        self.final_energy = e_b;
    }

    fn rms(&self) -> f64 {
        (self.sum_sq / self.samples as f64).sqrt()
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

#[test]
fn tracking_run_meets_the_expected_outcome() {
    let params = RunParams::default();
    let results: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = Law::ALL
            .into_iter()
            .map(|law| {
                let params = &params;
                scope.spawn(move || {
                    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(params, law, scenario::sim_config(params)).unwrap();
                    let mut data = Data::new();
                    let mut ind = Independent::default();
                    ind.observe(&sim, &mut data);
                    sim.run_until(params.duration, |s| ind.observe(s, &mut data)).unwrap();
                    (law, sim.metrics(), ind, sim.time())
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    println!("law   rms_mm  max_mm  peak_xy_mm  peak_th_mrad  Eb40_J     Eb100_J    intEb_Js");
    for (law, m, ..) in &results {
        println!(
            "{:5} {:.4}  {:.4}  {:9.3}  {:11.4}  {:.3e}  {:.3e}  {:.4}",
            law.name(),
            m.rms_error * 1e3,
            m.max_error * 1e3,
            m.peak_base_translation * 1e3,
            m.peak_base_rotation * 1e3,
            m.base_energy_at(40.0).unwrap(),
            m.base_energy_at(100.0).unwrap(),
            m.base_energy_integral
        );
    }
    for (law, m, ind, end) in &results {
        assert!((end - 100.0).abs() < 1e-9);
        assert_eq!(m.samples, 100_001, "{law}: t = 0 and every step are sampled");
        assert_eq!(ind.samples, m.samples);
        assert!(close(m.rms_error, ind.rms(), 1e-9), "{law}: rms {} vs recomputed {}", m.rms_error, ind.rms());
        assert!(close(m.max_error, ind.max_error, 1e-9));
        assert!(close(m.base_energy_integral, ind.energy_integral, 1e-9), "{law}: integral {} vs {}", m.base_energy_integral, ind.energy_integral);
        assert!(close(m.base_energy_at(40.0).unwrap(), ind.energy_at_40.unwrap(), 1e-12));
        assert!(close(m.base_energy_at(100.0).unwrap(), ind.final_energy, 1e-12));
        if *law != Law::None {
            assert!(m.rms_error < 1e-3, "{law}: RMS tracking error {} mm", m.rms_error * 1e3);
            // The figure moves the base by centimetres; a run that barely deflects it is not this scenario.
            assert!(m.peak_base_translation > 1e-3, "{law}: peak base translation {} m", m.peak_base_translation);
        }
    }
    let eb100 = |law: Law| results.iter().find(|r| r.0 == law).unwrap().1.base_energy_at(100.0).unwrap();
    assert!(eb100(Law::Lqr) < eb100(Law::Bedp) && eb100(Law::Lqr) < eb100(Law::Mbdf), "LQR does not leave the least base energy at 100 s");
}

#[test]
fn free_vibration_damping_orders_lqr_bedp_mbdf() {
    let params = RunParams::default();
    let results: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = Law::ALL
            .into_iter()
            .map(|law| {
                let params = &params;
                scope.spawn(move || {
                    let mut sim = scenario::free_vibration::<planar::Model<3>, 3, 2, 3>(params, law, scenario::sim_config(params)).unwrap();
                    sim.run_until(scenario::FREE_VIBRATION_DURATION, |_| {}).unwrap();
                    (law, sim.metrics())
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    println!("law   Eb0_J      Eb40_J     Eb60_J     intEb_Js");
    for (law, m) in &results {
        println!("{:5} {:.4e} {:.4e} {:.4e} {:.4}", law.name(), m.base_energy_at(0.0).unwrap(), m.base_energy_at(40.0).unwrap(), m.base_energy_at(60.0).unwrap(), m.base_energy_integral);
    }
    let get = |law: Law| results.iter().find(|r| r.0 == law).unwrap().1;
    // Spring energy of the initial deflection: 1/2 (k_x 0.01^2 + k_y 0.01^2 + k_th 0.001^2).
    let e0 = 0.5 * (1748.0 * 1e-4 + 751.0 * 1e-4 + 39321.0 * 1e-6);
    for law in Law::ALL {
        assert!(close(get(law).base_energy_at(0.0).unwrap(), e0, 1e-12), "{law}: E_b(0)");
    }
    let (lqr, bedp, mbdf) = (get(Law::Lqr), get(Law::Bedp), get(Law::Mbdf));
    let at60 = |m: &fbrms::RunMetrics<3>| m.base_energy_at(60.0).unwrap();
    assert!(at60(&lqr) < at60(&bedp) && at60(&bedp) < at60(&mbdf), "E_b(60): LQR {} BEDP {} MBDF {}", at60(&lqr), at60(&bedp), at60(&mbdf));
    assert!(lqr.base_energy_integral < bedp.base_energy_integral && bedp.base_energy_integral < mbdf.base_energy_integral);
    // The damping laws remove most of the energy in a minute.
    assert!(at60(&lqr) < 0.1 * e0 && at60(&bedp) < 0.5 * e0, "LQR {} BEDP {} of {e0}", at60(&lqr), at60(&bedp));
}

#[test]
fn a_figure_outside_the_workspace_is_refused_before_the_run() {
    let mut params = RunParams::default();
    params.trajectory.amplitude_x = 0.5;
    params.trajectory.amplitude_y = 1.0;
    for law in Law::ALL {
        match scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)) {
            Err(Error::Unreachable { time, distance, limit, point }) => {
                println!("{law}: unreachable at t = {time:.3} s, point {point:?}, {distance:.4} m > {limit:.4} m");
                assert!((8.0..10.0).contains(&time), "{law}: first unreachable time {time} s");
                assert!(distance > limit);
            }
            Err(e) => panic!("{law}: expected Unreachable, got {e:?}"),
            Ok(_) => panic!("{law}: the run was accepted"),
        }
    }
}

#[test]
fn a_figure_ten_percent_larger_stops_the_reaction_laws_with_an_error() {
    let mut params = RunParams::default();
    params.trajectory.amplitude_x = 0.33;
    params.trajectory.amplitude_y = 0.88;
    let results: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = [Law::Mbdf, Law::Bedp, Law::Lqr]
            .into_iter()
            .map(|law| {
                let params = &params;
                scope.spawn(move || {
                    // Reachable: the refusal must come from the run, not from the reach check.
                    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(params, law, scenario::sim_config(params)).unwrap();
                    let outcome = sim.run_until(params.duration, |_| {});
                    // Without the health floor the same run really blows up: the guard names a
                    // divergence that is coming, it does not stop a healthy run.
                    let mut unguarded = scenario::sim_config(params);
                    unguarded.controller.relative_health_floor = 0.0;
                    let mut sim2 = scenario::tracking::<planar::Model<3>, 3, 2, 3>(params, law, unguarded).unwrap();
                    let blow_up = sim2.run_until(params.duration, |_| {});
                    assert!(matches!(blow_up, Err(Error::Diverged { .. })), "{law}: without the floor: {blow_up:?}");
                    println!("{law}: without the health floor: {}", blow_up.unwrap_err());
                    (law, outcome, sim.time(), sim.state().is_finite())
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (law, outcome, stopped_at, finite) in results {
        println!("{law}: {outcome:?}, stopped at t = {stopped_at:.3} s");
        match outcome {
            Err(Error::Diverged { time, .. }) | Err(Error::RedundancySingular { time, .. }) => {
                assert!((time - stopped_at).abs() < 2e-3, "{law}: error names {time}, stopped at {stopped_at}");
            }
            other => panic!("{law}: expected divergence or a singular redundancy resolution, got {other:?}"),
        }
        assert!(finite, "{law}: the simulation kept a non-finite state");
    }
}

/// COUPLED (beyond the paper) on the reference scenario: the figures the issue asks for.
#[test]
fn coupled_law_shakes_the_base_less_than_doing_nothing() {
    let params = RunParams::default();
    let run = |law: Law| {
        let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)).unwrap();
        sim.run_until(params.duration, |_| {}).unwrap();
        sim.metrics()
    };
    let (coupled, none) = std::thread::scope(|s| {
        let c = s.spawn(|| run(Law::Coupled));
        let n = s.spawn(|| run(Law::None));
        (c.join().unwrap(), n.join().unwrap())
    });
    println!(
        "COUPLED: RMS {:.4} mm, peak base translation {:.2} mm (NONE {:.2}), integral of E_b {:.3} J s (NONE {:.3}), E_b(100 s) {:.3e} J",
        coupled.rms_error * 1e3,
        coupled.peak_base_translation * 1e3,
        none.peak_base_translation * 1e3,
        coupled.base_energy_integral,
        none.base_energy_integral,
        coupled.base_energy_at(100.0).unwrap()
    );
    assert!(coupled.rms_error <= 0.2e-3, "RMS {} mm", coupled.rms_error * 1e3);
    assert!(coupled.peak_base_translation < none.peak_base_translation && coupled.peak_base_translation <= 0.060, "peak {} mm", coupled.peak_base_translation * 1e3);
    assert!(coupled.base_energy_integral <= 30.0, "integral {} J s", coupled.base_energy_integral);
    assert!(coupled.base_energy_at(100.0).unwrap() <= 1e-9);

    let mut free = scenario::free_vibration::<planar::Model<3>, 3, 2, 3>(&params, Law::Coupled, scenario::sim_config(&params)).unwrap();
    free.run_until(scenario::FREE_VIBRATION_DURATION, |_| {}).unwrap();
    let m = free.metrics();
    println!("COUPLED free vibration: integral of E_b {:.4} J s, E_b(60 s) {:.3e} J", m.base_energy_integral, m.base_energy_at(60.0).unwrap());
    assert!(m.base_energy_integral <= 0.7, "free vibration integral {} J s", m.base_energy_integral);
}

/// The figure 10 % larger, on which the paper's laws stop: COUPLED runs it to the end, tracking
/// well and leaving less base energy than NONE.
#[test]
fn coupled_law_runs_the_figure_ten_percent_larger() {
    let mut params = RunParams::default();
    params.trajectory.amplitude_x = 0.33;
    params.trajectory.amplitude_y = 0.88;
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Coupled, scenario::sim_config(&params)).unwrap();
    sim.run_until(params.duration, |_| {}).unwrap();
    let m = sim.metrics();
    let mut none = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::None, scenario::sim_config(&params)).unwrap();
    none.run_until(params.duration, |_| {}).unwrap();
    println!(
        "10 % larger figure: COUPLED RMS {:.4} mm, peak {:.2} mm, integral {:.3} J s, peak torque {:.1?} N m (NONE integral {:.3} J s)",
        m.rms_error * 1e3,
        m.peak_base_translation * 1e3,
        m.base_energy_integral,
        m.peak_torque.as_slice(),
        none.metrics().base_energy_integral
    );
    assert_eq!(m.samples, 100_001);
    assert!(m.rms_error < 0.3e-3 && m.base_energy_integral < none.metrics().base_energy_integral);
    assert!(m.peak_torque.iter().all(|t| *t < 400.0), "a torque spike: {:?}", m.peak_torque);
}
