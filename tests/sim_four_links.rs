//! A 4-link arm: `H_bm S` has rank 2, and its weaker direction can be far weaker than the
//! stronger one. The exact laws then refuse at once (the health floor), while the truncated
//! resolution (`relative_rank_cutoff`) runs the whole scenario with the paper's ordering.

mod common;

use common::FOUR_LINKS;
use fbrms::linalg::redundancy::{reaction_rank, ReactionPseudoInverse};
use fbrms::multibody::planar;
use fbrms::sim::scenario;
use fbrms::{Error, Law, RunParams};
use nalgebra::{Matrix3, SMatrix};

#[test]
fn the_exact_laws_refuse_and_the_truncated_ones_run_the_scenario() {
    let exact = RunParams::from_json(FOUR_LINKS).unwrap();
    for law in [Law::Mbdf, Law::Bedp, Law::Lqr] {
        match scenario::tracking::<planar::Model<4>, 3, 2, 4>(&exact, law, scenario::sim_config(&exact)) {
            Err(Error::RedundancySingular { time, .. }) => assert_eq!(time, 0.0),
            other => panic!("{law}: expected a refusal at t = 0, got {:?}", other.map(|_| ())),
        }
    }
    let truncated = RunParams { relative_rank_cutoff: 0.2, ..exact };
    let mut energy_at_100 = Vec::new();
    for law in [Law::Mbdf, Law::Bedp, Law::Lqr] {
        let mut sim = scenario::tracking::<planar::Model<4>, 3, 2, 4>(&truncated, law, scenario::sim_config(&truncated)).unwrap();
        sim.run_until(truncated.duration, |_| {}).unwrap();
        let m = sim.metrics();
        assert!(m.rms_error < 1e-3, "{law}: RMS {} m", m.rms_error);
        energy_at_100.push(m.base_energy_at(100.0).unwrap());
    }
    let [mbdf, bedp, lqr] = energy_at_100[..] else { unreachable!() };
    assert!(lqr < bedp && bedp < mbdf, "E_b(100 s): MBDF {mbdf}, BEDP {bedp}, LQR {lqr}");
}

#[test]
fn the_cutoff_keeps_the_strong_directions_as_an_exact_pseudo_inverse_of_them() {
    // A = U diag(10, 1, 0) V^T with orthonormal U (3x3) and V (4x3): rank 2, sigma_2 / sigma_1 = 0.1.
    let u = Matrix3::new(0.36, 0.48, -0.8, -0.8, 0.6, 0.0, 0.48, 0.64, 0.6);
    let v = SMatrix::<f64, 4, 3>::new(0.5, 0.5, 0.5, 0.5, -0.5, 0.5, 0.5, 0.5, -0.5, 0.5, -0.5, -0.5);
    let a: SMatrix<f64, 3, 4> = u * Matrix3::from_diagonal(&nalgebra::Vector3::new(10.0, 1.0, 0.0)) * v.transpose();
    let exact = ReactionPseudoInverse::new(&a, reaction_rank(3, 2, 4));
    assert_eq!(exact.kept, 2);
    assert!((exact.health - 1.0).abs() < 1e-12 && (exact.largest - 10.0).abs() < 1e-12);
    let expected_exact = v.column(0) * u.column(0).transpose() / 10.0 + v.column(1) * u.column(1).transpose();
    assert!((exact.pinv - expected_exact).norm() < 1e-12);
    for (cutoff, kept) in [(0.05, 2), (0.2, 1)] {
        let t = ReactionPseudoInverse::truncated(&a, reaction_rank(3, 2, 4), cutoff);
        assert_eq!(t.kept, kept, "cutoff {cutoff}");
        let h = ReactionPseudoInverse::health_only(&a, reaction_rank(3, 2, 4), cutoff);
        assert_eq!((h.health.to_bits(), h.largest.to_bits(), h.kept), (t.health.to_bits(), t.largest.to_bits(), t.kept), "cutoff {cutoff}");
        let expected = if kept == 2 { expected_exact } else { v.column(0) * u.column(0).transpose() / 10.0 };
        assert!((t.pinv - expected).norm() < 1e-12, "cutoff {cutoff}");
    }
}

/// COUPLED needs no pseudo-inverse of `H_bm S`, so it runs the 4-link arm with the exact
/// floor where the reaction laws refuse, its 2-D null space weighted as a whole. On this arm
/// NONE already deflects the base little during the figure (its integral is a third of the
/// 3-link arm's); COUPLED matches it there (within 5 %) and removes the rest after.
#[test]
fn the_coupled_law_runs_the_four_link_arm_without_a_cutoff() {
    let params = RunParams::from_json(FOUR_LINKS).unwrap();
    let mut sim = scenario::tracking::<planar::Model<4>, 3, 2, 4>(&params, Law::Coupled, scenario::sim_config(&params)).unwrap();
    sim.run_until(params.duration, |_| {}).unwrap();
    let m = sim.metrics();
    let mut none = scenario::tracking::<planar::Model<4>, 3, 2, 4>(&params, Law::None, scenario::sim_config(&params)).unwrap();
    none.run_until(params.duration, |_| {}).unwrap();
    let n = none.metrics();
    println!("4 links: COUPLED RMS {:.4} mm, integral {:.3} J s, E_b(100 s) {:.3e} J; NONE integral {:.3} J s", m.rms_error * 1e3, m.base_energy_integral, m.base_energy_at(100.0).unwrap(), n.base_energy_integral);
    assert!(m.rms_error < 1e-3);
    assert!(m.base_energy_integral < 1.05 * n.base_energy_integral && m.base_energy_at(100.0).unwrap() < 1e-3 * n.base_energy_at(100.0).unwrap());
}
