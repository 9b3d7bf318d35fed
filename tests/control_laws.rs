//! Redundancy resolution and the four null-space laws against independent computations:
//! SVD pseudo-inverses, brute-force minimisation over the null space, least-squares
//! orthogonality, and the closed loop `xdd = xdd_r` through the plant's own dynamics.

mod common;

use common::{jacobian, made_up_params, to_dvector, Rng};
use fbrms::multibody::planar::{Mount, compute_all_terms, forward_dynamics, Coordinates, Data, Model, State};
use fbrms::linalg::redundancy::{reaction_rank, ArmPseudoInverse, ReactionPseudoInverse};
use fbrms::sim::scenario;
use fbrms::{Controller, ControllerConfig, Error, GainParams, Law, SystemParams, TaskPoint};
use nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector2, Vector3};

fn dm<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

fn dv<const R: usize>(v: &SVector<f64, R>) -> DVector<f64> {
    DVector::from_column_slice(v.as_slice())
}

/// A state near a configuration where the arm is well conditioned, with a reference a few
/// millimetres off the tip so that every term of `xdd_r` is active.
fn state_near<const NM: usize>(rng: &mut Rng, arm: &SVector<f64, NM>, spread: f64) -> State<NM> {
    State {
        q: Coordinates { base: Vector3::new(rng.range(-0.02, 0.02), rng.range(-0.02, 0.02), rng.range(-0.005, 0.005)), arm: arm + rng.vector::<NM>(spread) },
        qd: Coordinates { base: rng.vector(0.05), arm: rng.vector(0.3) },
    }
}

fn reference_near<const NM: usize>(rng: &mut Rng, model: &Model<NM>, s: &State<NM>) -> TaskPoint {
    let mut data = Data::new();
    fbrms::multibody::planar::compute_kinematics(model, &mut data, &s.q);
    TaskPoint { position: data.tip + rng.vector::<2>(0.005), velocity: rng.vector::<2>(0.1), acceleration: rng.vector::<2>(0.2) }
}

/// The 4-link made-up arm keeps a rank-2 H_bm S whose second singular value is small
/// relative to ||H_bm|| in most poses; the laws' algebra is exact there too.
fn config<const NM: usize>() -> ControllerConfig {
    if NM == 3 {
        ControllerConfig::default()
    } else {
        ControllerConfig { relative_health_floor: 1e-5, ..ControllerConfig::default() }
    }
}

fn four_link_gains() -> GainParams {
    GainParams { joint_damping: vec![120.0, 90.0, 60.0, 30.0], ..GainParams::default() }
}

/// An arm pose of the 4-link made-up model away from singularities.
fn four_link_pose() -> SVector<f64, 4> {
    SVector::from([-0.3, 0.7, -0.6, 0.5])
}

fn check_arm_pseudo_inverse<const NM: usize>(model: &Model<NM>, seed: u64) {
    let mut rng = Rng::new(seed);
    for _ in 0..30 {
        let s = common::random_state::<NM>(&mut rng);
        let mut data = Data::new();
        compute_all_terms(model, &mut data, &s);
        let jm = dm(&data.j_m);
        let svd = jm.clone().svd(false, false);
        let sigma_min = svd.singular_values.min();
        let Some(arm) = ArmPseudoInverse::new(&data.j_m, 1e-3) else {
            assert!(sigma_min <= 1e-3 * (1.0 + 1e-9), "refused a regular J_m (sigma_min {sigma_min})");
            continue;
        };
        assert!((arm.sigma_min - sigma_min).abs() < 1e-10 * sigma_min.max(1.0), "sigma_min {} vs SVD {}", arm.sigma_min, sigma_min);
        let pinv_svd = jm.clone().pseudo_inverse(1e-12).unwrap();
        assert!(common::rel_diff(&dm(&arm.pinv), &pinv_svd) < 1e-9);
        let s_mat = dm(&arm.projector);
        let scale = 1.0 + jm.norm();
        assert!((&jm * &s_mat).norm() < 1e-12 * scale, "J_m S = {}", (&jm * &s_mat).norm());
        assert!((&s_mat - s_mat.transpose()).norm() < 1e-13);
        assert!((&s_mat * &s_mat - &s_mat).norm() < 1e-12);
        // Rank of S is the null-space dimension NM - 2: its trace counts it.
        assert!((s_mat.trace() - (NM as f64 - 2.0)).abs() < 1e-10);
    }
}

#[test]
fn arm_pseudo_inverse_and_projector() {
    check_arm_pseudo_inverse(&Model::<3>::new(&SystemParams::default()).unwrap(), 1);
    check_arm_pseudo_inverse(&Model::<2>::new(&made_up_params(2)).unwrap(), 2);
    check_arm_pseudo_inverse(&Model::<4>::new(&made_up_params(4)).unwrap(), 3);
}

#[test]
fn reaction_pseudo_inverse_cuts_the_rank_and_reports_health() {
    let mut rng = Rng::new(4);
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    let arm0 = scenario::initial_arm_angles();
    for _ in 0..20 {
        let s = state_near(&mut rng, &arm0, 0.4);
        let mut data = Data::new();
        compute_all_terms(&model, &mut data, &s);
        let arm = ArmPseudoInverse::new(&data.j_m, 0.0).unwrap();
        let a = data.h_bm * arm.projector;
        let r = ReactionPseudoInverse::new(&a, reaction_rank(3, 2, 3));
        let sv = dm(&a).svd(false, false).singular_values;
        let mut sorted: Vec<f64> = sv.iter().copied().collect();
        sorted.sort_by(|x, y| y.total_cmp(x));
        // Rank 1 for three links: the one non-zero singular value is the health figure.
        assert!((r.health - sorted[0]).abs() < 1e-9 * sorted[0]);
        assert!(sorted[1] < 1e-9 * sorted[0]);
        // A rank-1 matrix sigma u v^T has the pseudo-inverse v u^T / sigma = A^T / sigma^2.
        // (nalgebra's SVD pseudo_inverse was 10 % off here, so it is not the reference.)
        let rank_one = dm(&a).transpose() / (sorted[0] * sorted[0]);
        let err = common::rel_diff(&dm(&r.pinv), &rank_one);
        assert!(err < 1e-8, "rank-cut pseudo-inverse differs from the SVD one by {err:e}; sv {sorted:?}");
        // The health-only path (laws that do not invert) reports the same figures, bit for bit.
        let h = ReactionPseudoInverse::health_only(&a, reaction_rank(3, 2, 3), 0.0);
        assert_eq!((h.health.to_bits(), h.largest.to_bits(), h.kept), (r.health.to_bits(), r.largest.to_bits(), r.kept));
    }
}

/// Null-space basis by SVD (independent of the core's closed-form pseudo-inverse).
fn null_projector(jm: &DMatrix<f64>) -> DMatrix<f64> {
    let n = jm.ncols();
    DMatrix::identity(n, n) - jm.clone().pseudo_inverse(1e-12).unwrap() * jm
}

/// Minimum of a convex function of one variable: a grid, then golden sections in the best cell.
fn minimise_1d(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> (f64, f64) {
    let n = 4000;
    let step = (hi - lo) / n as f64;
    let best = (0..=n).map(|i| lo + i as f64 * step).min_by(|a, b| f(*a).total_cmp(&f(*b))).unwrap();
    let (mut a, mut b) = (best - step, best + step);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c) < f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let x = 0.5 * (a + b);
    (x, f(x))
}

/// What the laws' outputs must satisfy whatever xi is: feasibility of ydd and the reaction it predicts.
fn check_common<const NM: usize>(model: &Model<NM>, data: &Data<NM>, s: &State<NM>, reference: &TaskPoint, out: &fbrms::ControlOutput<3, 2, NM>, gains: &GainParams) {
    let xdd_r = reference.acceleration + (reference.velocity - data.j_b * s.qd.base - data.j_m * s.qd.arm) * gains.kd + (reference.position - data.tip) * gains.kp;
    assert!((out.xdd_r - xdd_r).norm() < 1e-10 * (1.0 + xdd_r.norm()), "xdd_r {:?} vs {:?}", out.xdd_r, xdd_r);
    let feasible = data.j_m * out.ydd - (out.xdd_r - data.jdot_qd);
    assert!(feasible.norm() < 1e-9 * (1.0 + out.ydd.norm()), "J_m ydd misses xdd_r - Jdot qd by {}", feasible.norm());
    let predicted = data.h_bm * out.ydd + data.c_b;
    assert!((out.predicted_reaction - predicted).norm() < 1e-9 * (1.0 + predicted.norm()));
    let _ = model;
}

#[test]
fn mbdf_minimises_the_reaction_over_the_one_dimensional_null_space() {
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    let gains = GainParams::default();
    let mut rng = Rng::new(5);
    let arm0 = scenario::initial_arm_angles();
    let mut checked = 0;
    for _ in 0..25 {
        let s = state_near(&mut rng, &arm0, 0.4);
        let reference = reference_near(&mut rng, &model, &s);
        let mut ctl = Controller::new(&model, Law::Mbdf, &gains, config::<3>()).unwrap();
        let mut data = Data::new();
        let out = match ctl.compute(&model, &mut data, &s, &reference, 0.0) {
            Ok(out) => *out,
            Err(Error::RedundancySingular { .. }) => continue,
            Err(e) => panic!("{e}"),
        };
        check_common(&model, &data, &s, &reference, &out, &gains);
        // Null vector of the 2x3 J_m: the cross product of its rows.
        let r0 = Vector3::new(data.j_m[(0, 0)], data.j_m[(0, 1)], data.j_m[(0, 2)]);
        let r1 = Vector3::new(data.j_m[(1, 0)], data.j_m[(1, 1)], data.j_m[(1, 2)]);
        let n = r0.cross(&r1).normalize();
        let ydd0 = dm(&data.j_m).pseudo_inverse(1e-12).unwrap() * dv(&(out.xdd_r - data.jdot_qd));
        let ydd0 = Vector3::new(ydd0[0], ydd0[1], ydd0[2]);
        let reaction = |alpha: f64| (data.h_bm * (ydd0 + n * alpha) + data.c_b).norm();
        let span = 10.0 * (1.0 + out.ydd.norm());
        let (alpha_min, brute) = minimise_1d(reaction, -span, span);
        let got = out.predicted_reaction.norm();
        assert!(got <= brute * (1.0 + 1e-9) + 1e-9, "MBDF reaction {got} above the brute-force minimum {brute}");
        // ... and it is the minimiser, not just any point below it.
        let alpha_got = n.dot(&(out.ydd - ydd0));
        assert!((alpha_got - alpha_min).abs() < 1e-6 * (1.0 + alpha_min.abs()), "alpha {alpha_got} vs {alpha_min}");
        checked += 1;
    }
    assert!(checked >= 20, "only {checked} states were usable");
}

#[test]
fn mbdf_beats_random_null_space_choices_for_four_links() {
    let model = Model::<4>::new(&made_up_params(4)).unwrap();
    let gains = four_link_gains();
    let mut rng = Rng::new(6);
    let mut checked = 0;
    for _ in 0..25 {
        let s = state_near(&mut rng, &four_link_pose(), 0.3);
        let reference = reference_near(&mut rng, &model, &s);
        let mut ctl = Controller::new(&model, Law::Mbdf, &gains, config::<4>()).unwrap();
        let mut data = Data::new();
        let out = match ctl.compute(&model, &mut data, &s, &reference, 0.0) {
            Ok(out) => *out,
            Err(Error::RedundancySingular { .. }) => continue,
            Err(e) => panic!("{e}"),
        };
        check_common(&model, &data, &s, &reference, &out, &gains);
        let s_ind = null_projector(&dm(&data.j_m));
        let best = out.predicted_reaction.norm();
        for k in 0..400 {
            let magnitude = 10f64.powi(k % 5 - 3) * (1.0 + out.ydd.norm());
            let z = DVector::from_fn(4, |_, _| rng.range(-1.0, 1.0)) * magnitude;
            let v = &s_ind * z;
            let other = (data.h_bm * (out.ydd + SVector::<f64, 4>::from_column_slice(v.as_slice())) + data.c_b).norm();
            assert!(other >= best * (1.0 - 1e-12) - 1e-12, "null-space choice gives {other} < MBDF's {best}");
        }
        checked += 1;
    }
    assert!(checked >= 20, "only {checked} states were usable");
}

/// `predicted - target` orthogonal to range(H_bm S): the normal equations of the least squares.
fn assert_least_squares<const NM: usize>(data: &Data<NM>, out: &fbrms::ControlOutput<3, 2, NM>, target: &Vector3<f64>, what: &str) {
    let a = dm(&data.h_bm) * null_projector(&dm(&data.j_m));
    let residual = dv(&(out.predicted_reaction - target));
    let normal = a.transpose() * &residual;
    let scale = a.norm() * (out.predicted_reaction.norm() + target.norm() + data.c_b.norm());
    assert!(normal.norm() <= 1e-10 * scale, "{what}: (H_bm S)^T (predicted - target) = {:e}, scale {scale:e}", normal.norm());
}

fn check_reaction_law<const NM: usize>(model: &Model<NM>, gains: &GainParams, pose: &SVector<f64, NM>, law: Law, seed: u64) {
    let mut rng = Rng::new(seed);
    let mut checked = 0;
    for _ in 0..25 {
        let s = state_near(&mut rng, pose, 0.3);
        let reference = reference_near(&mut rng, model, &s);
        let mut ctl = Controller::new(model, law, gains, config::<NM>()).unwrap();
        let mut data = Data::new();
        let out = match ctl.compute(model, &mut data, &s, &reference, 0.0) {
            Ok(out) => *out,
            Err(Error::RedundancySingular { .. }) => continue,
            Err(e) => panic!("{e}"),
        };
        check_common(model, &data, &s, &reference, &out, gains);
        let target = match law {
            Law::Bedp => Vector3::from_column_slice(&gains.energy_gain).component_mul(&s.qd.base),
            Law::Lqr => {
                // u* = -W^-1 B^T P x_b with B = [0; -H_b^-1], from the regulator's P.
                let p = ctl.riccati_regulator().unwrap().solution();
                let h_inv = data.h_b.try_inverse().unwrap();
                let mut x = SVector::<f64, 6>::zeros();
                x.fixed_rows_mut::<3>(0).copy_from(&s.q.base);
                x.fixed_rows_mut::<3>(3).copy_from(&s.qd.base);
                let bt_p_x = -h_inv * (p * x).fixed_rows::<3>(3);
                -bt_p_x / gains.lqr_weight
            }
            _ => unreachable!(),
        };
        assert!((out.target_reaction - target).norm() <= 1e-9 * (1.0 + target.norm()), "{law}: target {:?} vs {:?}", out.target_reaction, target);
        assert_least_squares(&data, &out, &target, law.name());
        // No null-space choice gets closer to the target.
        let s_ind = null_projector(&dm(&data.j_m));
        let best = (out.predicted_reaction - target).norm();
        for _ in 0..100 {
            let v = &s_ind * DVector::from_fn(NM, |_, _| rng.range(-1.0, 1.0)) * (1.0 + out.ydd.norm());
            let other = (data.h_bm * (out.ydd + SVector::<f64, NM>::from_column_slice(v.as_slice())) + data.c_b - target).norm();
            assert!(other >= best * (1.0 - 1e-12) - 1e-12);
        }
        checked += 1;
    }
    assert!(checked >= 20, "{law}: only {checked} states were usable");
}

#[test]
fn bedp_reaction_approaches_plus_g_qd_b_in_least_squares() {
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    check_reaction_law(&model, &GainParams::default(), &scenario::initial_arm_angles(), Law::Bedp, 7);
    let model4 = Model::<4>::new(&made_up_params(4)).unwrap();
    check_reaction_law(&model4, &four_link_gains(), &four_link_pose(), Law::Bedp, 8);
}

#[test]
fn lqr_reaction_approaches_u_star_in_least_squares() {
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    check_reaction_law(&model, &GainParams::default(), &scenario::initial_arm_angles(), Law::Lqr, 9);
    let model4 = Model::<4>::new(&made_up_params(4)).unwrap();
    check_reaction_law(&model4, &four_link_gains(), &four_link_pose(), Law::Lqr, 10);
}

#[test]
fn none_leaves_xi_zero_and_reports_the_unshaped_reaction() {
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    let gains = GainParams::default();
    let mut rng = Rng::new(11);
    for _ in 0..10 {
        let s = state_near(&mut rng, &scenario::initial_arm_angles(), 0.4);
        let reference = reference_near(&mut rng, &model, &s);
        let mut ctl = Controller::new(&model, Law::None, &gains, config::<3>()).unwrap();
        let mut data = Data::new();
        let out = *ctl.compute(&model, &mut data, &s, &reference, 0.0).unwrap();
        check_common(&model, &data, &s, &reference, &out, &gains);
        assert_eq!(out.xi, SVector::<f64, 3>::zeros());
        // xi = 0 leaves the minimum-norm joint acceleration.
        let ydd0 = dm(&data.j_m).pseudo_inverse(1e-12).unwrap() * dv(&(out.xdd_r - data.jdot_qd));
        assert!((dv(&out.ydd) - &ydd0).norm() < 1e-9 * (1.0 + ydd0.norm()));
    }
}

/// Largest `|J qdd + Jdot qd - xdd_r|` relative to the size of the terms, over random states.
fn closed_loop_task_error<const NM: usize>(model: &Model<NM>, gains: &GainParams, pose: &SVector<f64, NM>, law: Law, seed: u64) -> (f64, usize) {
    let mut rng = Rng::new(seed);
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for _ in 0..25 {
        let s = state_near(&mut rng, pose, 0.3);
        let reference = reference_near(&mut rng, model, &s);
        let mut ctl = Controller::new(model, law, gains, config::<NM>()).unwrap();
        let mut data = Data::new();
        let out = match ctl.compute(model, &mut data, &s, &reference, 0.0) {
            Ok(out) => *out,
            Err(Error::RedundancySingular { .. }) => continue,
            Err(e) => panic!("{e}"),
        };
        let j = jacobian(&data);
        let jdot_qd = data.jdot_qd;
        let mut plant = Data::new();
        let qdd = forward_dynamics(model, &mut plant, &s, &out.tau, &Vector3::zeros(), &Mount::FIXED).unwrap();
        let jqdd = &j * to_dvector(&qdd);
        let xdd = Vector2::new(jqdd[0], jqdd[1]) + jdot_qd;
        let scale = j.norm() * to_dvector(&qdd).norm() + jdot_qd.norm() + out.xdd_r.norm();
        worst = worst.max((xdd - out.xdd_r).norm() / scale);
        checked += 1;
    }
    (worst, checked)
}

#[test]
fn without_joint_damping_the_closed_loop_gives_xdd_r() {
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    let undamped = GainParams { joint_damping: vec![0.0; 3], ..GainParams::default() };
    let model4 = Model::<4>::new(&made_up_params(4)).unwrap();
    let undamped4 = GainParams { joint_damping: vec![0.0; 4], ..four_link_gains() };
    for (k, law) in Law::ALL.into_iter().enumerate() {
        let (err, n) = closed_loop_task_error(&model, &undamped, &scenario::initial_arm_angles(), law, 20 + k as u64);
        assert!(n >= 20 && err < 1e-12, "{law}, 3 links: relative task error {err:e} over {n} states");
        let (err, n) = closed_loop_task_error(&model4, &undamped4, &four_link_pose(), law, 30 + k as u64);
        assert!(n >= 20 && err < 1e-12, "{law}, 4 links: relative task error {err:e} over {n} states");
    }
    // The check can see a wrong torque: D_mc's term alone, which the loop does not cancel, shows up.
    let (err, _) = closed_loop_task_error(&model, &GainParams::default(), &scenario::initial_arm_angles(), Law::Mbdf, 20);
    assert!(err > 1e-6, "joint damping left no trace in xdd ({err:e}): the check is blind");
}
