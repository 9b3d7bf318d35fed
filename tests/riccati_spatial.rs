//! The one Riccati solver at the spatial sizes: the LQR regulator of a 6-DoF base (12 states,
//! 6 inputs) along smooth paths of its 6x6 mass matrix, against independent solutions and
//! closed-form truths, and the cold solves of coupled-law-sized problems up to 26 states.

mod common;

use common::Rng;
use fbrms::control::BaseRegulator6;
use fbrms::linalg::care::{BaseCare6, Care, CareTracker, RiccatiStats};
use fbrms::linalg::lyapunov::{self, LyapunovOperator, PreparedSchurLyapunov, SchurLyapunov, SecondOrderLyapunov6, SecondOrderOperator};
use fbrms::multibody::spatial;
use fbrms::params::spatial::spatial7_run;
use fbrms::sim::scenario;
use fbrms::Law;
use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3, Vector6};

type Matrix6 = nalgebra::Matrix6<f64>;
type Matrix12 = SMatrix<f64, 12, 12>;

/// The spatial base's stiffness: translations N/m, rotations N m/rad.
fn stiffness() -> Matrix6 {
    Matrix6::from_diagonal(&Vector6::new(1748.0, 751.0, 1000.0, 60000.0, 39321.0, 39321.0))
}

const W: f64 = 1e-3;
const TOLERANCE: f64 = 1e-6;
/// 100 s sampled every millisecond.
const STEPS: usize = 100_000;
const DT: f64 = 1e-3;

fn skew(c: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -c.z, c.y, c.z, 0.0, -c.x, -c.y, c.x, 0.0)
}

/// The 6x6 mass matrix of a rigid body of mass `m`, centre of mass `c` from the base's
/// reference point and inertia `i_c` about `c`, in (translation, rotation) coordinates:
/// `[[m I, -m [c]x], [m [c]x, I_c - m [c]x^2]]`.
fn rigid_body_inertia(m: f64, c: &Vector3<f64>, i_c: &Matrix3<f64>) -> Matrix6 {
    let s = skew(c);
    let mut h = Matrix6::zeros();
    h.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * m));
    h.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-s * m));
    h.fixed_view_mut::<3, 3>(3, 0).copy_from(&(s * m));
    h.fixed_view_mut::<3, 3>(3, 3).copy_from(&(i_c - s * s * m));
    h
}

fn rotation(angles: &Vector3<f64>) -> Matrix3<f64> {
    *nalgebra::Rotation3::from_euler_angles(angles.x, angles.y, angles.z).matrix()
}

/// Two smooth 100 s paths of `H_b` for a spatial base carrying an arm.
#[derive(Clone, Copy, Debug)]
enum Path {
    /// The composite body as the arm moves: 1100 kg, its centre of mass wandering a few
    /// centimetres around half a metre off the reference point, principal inertias of
    /// thousands of kg m^2 varying by 3 % and their axes turning by a few degrees.
    Composite,
    /// Every entry of the composite body's matrix at t = 0 drifting by a few percent
    /// (including the translational block's, which a rigid body keeps at m I).
    Entrywise,
}

fn path_inertia(path: Path, t: f64) -> Matrix6 {
    let tau = std::f64::consts::TAU;
    let wave = |period: f64, phase: f64| (tau * t / period + phase).sin();
    let composite = |t_of: &dyn Fn(f64, f64) -> f64| {
        let c = Vector3::new(0.35, -0.12, 0.48) + Vector3::new(0.03 * t_of(37.0, 0.3), 0.02 * t_of(53.0, 1.1), 0.025 * t_of(29.0, 2.0));
        let principal = Vector3::new(2600.0 * (1.0 + 0.03 * t_of(43.0, 0.7)), 3400.0 * (1.0 + 0.03 * t_of(61.0, 2.3)), 1900.0 * (1.0 + 0.03 * t_of(23.0, 4.1)));
        let axes = rotation(&Vector3::new(0.3, -0.2, 0.5)) * rotation(&Vector3::new(0.05 * t_of(41.0, 0.0), 0.04 * t_of(67.0, 1.0), 0.06 * t_of(31.0, 2.0)));
        rigid_body_inertia(1100.0, &c, &(axes * Matrix3::from_diagonal(&principal) * axes.transpose()))
    };
    match path {
        Path::Composite => composite(&wave),
        Path::Entrywise => {
            let h0 = composite(&|_, _| 0.0);
            let mut rng = Rng::new(2024);
            let scale = Vector6::from_fn(|i, _| h0[(i, i)].sqrt());
            let mut h = h0;
            for (period, phase) in [(47.0, 0.2), (71.0, 1.9), (19.0, 3.3), (97.0, 5.0)] {
                let half = Matrix6::from_fn(|_, _| rng.range(-1.0, 1.0));
                let shape = Matrix6::from_fn(|r, c| (half[(r, c)] + half[(c, r)]) * 0.5 * scale[r] * scale[c]);
                h += shape * (0.012 * wave(period, phase));
            }
            h
        }
    }
}

/// An independent cold solve: Newton-Kleinman from the damping gain with each Lyapunov
/// equation solved by Bartels-Stewart on the real Schur form (not the regulator's
/// second-order solver), to convergence at rounding level.
fn cold_by_schur(h_b: &Matrix6, k: &Matrix6, d: &Matrix6) -> Matrix12 {
    let care = BaseCare6::base(h_b, k, d, W).unwrap();
    care.solve_from_gain::<SchurLyapunov<12>>(&care.base_damping_gain()).unwrap().0
}

fn dense<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

/// Stabilizing CARE solution from the sign function of the Hamiltonian on dense matrices
/// (Roberts; determinant-scaled Newton iteration), `(sign Z + I) [I; P] = 0` in least squares.
fn care_by_sign_function(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: f64) -> DMatrix<f64> {
    let n = a.nrows();
    let g = b * b.transpose() / r;
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    for _ in 0..100 {
        let lu = z.clone().lu();
        let c = lu.determinant().abs().powf(1.0 / (2 * n) as f64);
        let inv = lu.try_inverse().unwrap();
        let next = (&z / c + inv * c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if change < 1e-14 {
            break;
        }
    }
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(z.view((n, n), (n, n)) + DMatrix::identity(n, n)));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(z.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-z.view((n, 0), (n, n))));
    let p = lhs.svd(true, true).solve(&rhs, 1e-14).unwrap();
    (&p + p.transpose()) * 0.5
}

/// One dense Newton-Kleinman step from `p`, its Lyapunov equation solved through the
/// Kronecker form `(I (x) Ac^T + Ac^T (x) I) vec X = -vec M` (no Schur form involved).
fn newton_step_by_kronecker(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: f64, p: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let k = b.transpose() * p / r;
    let ac = a - b * &k;
    let m = q + k.transpose() * &k * r;
    let eye = DMatrix::<f64>::identity(n, n);
    let op = eye.kronecker(&ac.transpose()) + ac.transpose().kronecker(&eye);
    let x = op.lu().solve(&-DMatrix::from_column_slice(n * n, 1, m.as_slice())).unwrap();
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
    (&x + x.transpose()) * 0.5
}

/// `||A^T P + P A - P B R^-1 B^T P + Q||_F` relative to the size of its terms, the largest
/// real part of the eigenvalues of `A - B R^-1 B^T P`, and the smallest eigenvalue of `P`.
fn check_solution(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: f64, p: &DMatrix<f64>) -> (f64, f64, f64) {
    let ap = a.transpose() * p;
    let pb = p * b;
    let residual = &ap + ap.transpose() - &pb * pb.transpose() / r + q;
    let scale = q.norm() + 2.0 * ap.norm() + (&pb * pb.transpose()).norm() / r;
    let closed = a - b * (b.transpose() * p / r);
    let abscissa = closed.complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
    let smallest = p.clone().symmetric_eigen().eigenvalues.min();
    (residual.norm() / scale, abscissa, smallest)
}

/// Along both 100 s paths, sampled every millisecond, each update's P is within its proven
/// bound of an independent cold solve at that `H_b`, the bound is at most the tolerance, and
/// predictions serve nearly every update.
#[test]
fn spatial_regulator_is_within_its_proven_bound_along_smooth_paths() {
    let (k, d) = (stiffness(), Matrix6::zeros());
    for path in [Path::Composite, Path::Entrywise] {
        let h0 = path_inertia(path, 0.0);
        let mut reg = BaseRegulator6::new(&h0, &k, &d, W, TOLERANCE).unwrap();
        let (mut worst, mut worst_at, mut worst_bound, mut tightest): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, f64::INFINITY);
        let mut worst_vs_sign: f64 = 0.0;
        for step in 1..=STEPS {
            let t = step as f64 * DT;
            let h_b = path_inertia(path, t);
            reg.update(&h_b).unwrap();
            let truth = cold_by_schur(&h_b, &k, &d);
            let err = (reg.solution() - truth).norm() / truth.norm();
            let bound = reg.error_bound();
            // The independent solve's own error is ~1e-15, far below.
            assert!(err <= bound + 1e-13, "{path:?}, t = {t}: error {err:e} above the proven bound {bound:e}");
            assert!(bound <= TOLERANCE, "{path:?}, t = {t}: bound {bound:e}");
            if err > worst {
                (worst, worst_at) = (err, t);
            }
            worst_bound = worst_bound.max(bound);
            if err > 1e-9 {
                tightest = tightest.min(bound / err);
            }
            // Now and then, the independent solve against the sign function's (dense, here).
            if step % 5000 == 0 {
                let care = BaseCare6::base(&h_b, &k, &d, W).unwrap();
                let sign = care_by_sign_function(&dense(&care.a), &dense(&care.b), &dense(&care.q), W);
                worst_vs_sign = worst_vs_sign.max(common::rel_diff(&dense(&truth), &sign));
            }
        }
        let s = reg.stats;
        println!(
            "{path:?}: {STEPS} updates, largest true relative error {worst:.3e} at t = {worst_at:.3} s, largest proven bound {worst_bound:.3e}, \
             bound / true error >= {tightest:.2} (errors above 1e-9), cold vs sign function {worst_vs_sign:.1e}; stats {s:?}"
        );
        assert!(worst_vs_sign < 1e-10, "{path:?}: the independent solves disagree by {worst_vs_sign:e}");
        // Predictions do most of the work: at least 99 % of the updates, and 50 per Newton step.
        assert!(s.predictions as f64 >= 0.99 * STEPS as f64, "{path:?}: {s:?}");
        assert!(s.predictions > 50 * (s.warm_iterations + s.cold_solves), "{path:?}: {s:?}");
        assert_eq!(s.cold_solves, 1, "{path:?}: only the first solve is cold: {s:?}");
    }
}

/// On the real spatial7 closed loop (not a synthetic path): at sampled steps of its first
/// 3 s, and at every step where the regulator refreshed its anchor or took a Newton step,
/// the regulator's P is within its proven bound of an independent cold solve at the `H_b`
/// of that step, and the bound is within the tolerance.
#[test]
fn spatial7_closed_loop_regulator_is_within_its_proven_bound() {
    let params = spatial7_run();
    let mut sim = scenario::tracking::<spatial::Model<3, 7>, _, _, _>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
    let (mut checked, mut worst, mut tightest): (usize, f64, f64) = (0, 0.0, f64::INFINITY);
    let mut last = None;
    for step in 1..=3000 {
        sim.step().unwrap();
        let reg = sim.controller().spatial_riccati_regulator().expect("the LQR law holds a spatial regulator");
        let stats = reg.stats;
        let eventful = last.is_some_and(|l: RiccatiStats| (l.cold_solves, l.warm_iterations, l.operator_refreshes, l.residual_references) != (stats.cold_solves, stats.warm_iterations, stats.operator_refreshes, stats.residual_references));
        last = Some(stats);
        if step % 10 != 0 && !eventful {
            continue;
        }
        let (h_b, k, d, w) = reg.problem();
        let care = BaseCare6::base(h_b, k, d, w).unwrap();
        let truth = care.solve_from_gain::<SchurLyapunov<12>>(&care.base_damping_gain()).unwrap().0;
        let err = (reg.solution() - truth).norm() / truth.norm();
        let bound = reg.error_bound();
        assert!(bound <= TOLERANCE, "step {step}: bound {bound:e}");
        // The independent solve's own error (and its problem's rounding, H_b^-1 by another
        // factorization) is ~1e-14, far below.
        assert!(err <= bound + 1e-12, "step {step}: error {err:e} above the proven bound {bound:e}");
        checked += 1;
        worst = worst.max(err);
        if err > 1e-9 {
            tightest = tightest.min(bound / err);
        }
    }
    let stats = last.unwrap();
    println!("spatial7 closed loop: {checked} updates checked, largest true error {worst:.3e}, bound / true error >= {tightest:.2}; stats {stats:?}");
    assert!(checked >= 300 && stats.warm_iterations + stats.operator_refreshes > 0, "the run exercised too little: {checked} checks, {stats:?}");
}

/// The prepared Bartels-Stewart solver of the spatial anchors against the general one, for
/// the equation and its adjoint, on closed loops with real and complex eigenvalues; refactored
/// in place it gives the bits of a fresh factorization, as does the 57-unknown solver.
#[test]
fn prepared_schur_solver_matches_bartels_stewart_and_its_adjoint() {
    let mut rng = Rng::new(11);
    let mut reused = PreparedSchurLyapunov::<12>::unfactored();
    let mut reused57 = <SecondOrderLyapunov6 as SecondOrderOperator<6, 12>>::unfactored();
    for case in 0..12 {
        // Damped second-order loops; the first few overdamped (real eigenvalues).
        let stiff = Matrix6::from_fn(|r, c| if r == c { -(2.0 + 3.0 * rng.unit()) } else { 0.4 * rng.range(-1.0, 1.0) });
        let damp = 1.0 + if case < 4 { 6.0 } else { 0.5 * case as f64 };
        let y = Matrix6::from_fn(|r, c| if r == c { -damp } else { 0.2 * rng.range(-1.0, 1.0) });
        let mut ac = Matrix12::zeros();
        ac.fixed_view_mut::<6, 6>(0, 6).copy_from(&Matrix6::identity());
        ac.fixed_view_mut::<6, 6>(6, 0).copy_from(&stiff);
        ac.fixed_view_mut::<6, 6>(6, 6).copy_from(&y);
        let half = Matrix12::from_fn(|_, _| rng.range(-1.0, 1.0));
        let m = half * half.transpose() + Matrix12::identity();
        let op = <PreparedSchurLyapunov<12> as LyapunovOperator<12>>::factor(&ac).unwrap();
        let x = op.solve(&m).unwrap();
        let general = lyapunov::solve(&ac, &m).unwrap();
        assert!((x - general).norm() <= 1e-11 * general.norm(), "case {case}: {:e}", (x - general).norm() / general.norm());
        assert!((ac.transpose() * x + x * ac + m).norm() <= 1e-11 * m.norm() * ac.norm(), "case {case}: residual");
        let adjoint = op.solve_adjoint(&m).unwrap();
        let general_adjoint = lyapunov::solve(&ac.transpose(), &m).unwrap();
        assert!((adjoint - general_adjoint).norm() <= 1e-11 * general_adjoint.norm(), "case {case}: adjoint {:e}", (adjoint - general_adjoint).norm() / general_adjoint.norm());
        assert!(x.transpose() == x && adjoint.transpose() == adjoint, "case {case}: not exactly symmetric");
        assert!(SecondOrderOperator::<6, 12>::refactor(&mut reused, &stiff, &y));
        assert_eq!(reused.solve(&m).unwrap().as_slice(), x.as_slice(), "case {case}: refactored in place");
        assert!(SecondOrderOperator::<6, 12>::refactor(&mut reused57, &stiff, &y));
        assert_eq!(reused57.solve(&m).unwrap().as_slice(), SecondOrderLyapunov6::new(&stiff, &y).unwrap().solve(&m).unwrap().as_slice(), "case {case}: 57 unknowns refactored in place");
    }
}

/// The prepared solver's spectral abscissa against nalgebra's eigenvalues, and the cold
/// Newton-Kleinman of the spatial regulator in one workspace refactored in place
/// ([`Care::solve_from_gain_in`]) against the general Bartels-Stewart steps: the same
/// iterations to the same `P` from the closed form gain, and a gain that destabilizes the
/// base refused by both.
#[test]
fn newton_kleinman_in_a_workspace_matches_bartels_stewart_steps() {
    let mut rng = Rng::new(23);
    for case in 0..10 {
        let stiff = Matrix6::from_fn(|r, c| if r == c { -(2.0 + 3.0 * rng.unit()) } else { 0.4 * rng.range(-1.0, 1.0) });
        let damp = 1.0 + if case < 3 { 6.0 } else { 0.5 * case as f64 };
        let y = Matrix6::from_fn(|r, c| if r == c { -damp } else { 0.2 * rng.range(-1.0, 1.0) });
        let mut ac = Matrix12::zeros();
        ac.fixed_view_mut::<6, 6>(0, 6).copy_from(&Matrix6::identity());
        ac.fixed_view_mut::<6, 6>(6, 0).copy_from(&stiff);
        ac.fixed_view_mut::<6, 6>(6, 6).copy_from(&y);
        let abscissa = ac.complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
        let prepared = <PreparedSchurLyapunov<12> as LyapunovOperator<12>>::factor(&ac).unwrap();
        assert!(abscissa < 0.0 && (prepared.spectral_abscissa() - abscissa).abs() <= 1e-9 * abscissa.abs(), "case {case}: abscissa {} against {abscissa}", prepared.spectral_abscissa());
    }
    let mut workspace = PreparedSchurLyapunov::<12>::unfactored();
    for (i, h_b) in sample_inertias().into_iter().enumerate() {
        for d in [Matrix6::zeros(), Matrix6::from_diagonal(&Vector6::new(30.0, 12.0, 20.0, 900.0, 400.0, 400.0))] {
            let care = BaseCare6::base(&h_b, &stiffness(), &d, W).unwrap();
            let k0 = care.base_closed_form_gain(&d).unwrap();
            let (general, _) = care.solve_from_gain_to::<SchurLyapunov<12>>(&k0, 1e-14).unwrap();
            let (in_place, _) = care.solve_from_gain_in(&k0, 1e-14, &mut workspace).unwrap();
            let diff = (in_place - general).norm() / general.norm();
            assert!(diff < 1e-12, "inertia {i}: {diff:e}");
            let residual = care.residual(&in_place).norm() / in_place.norm();
            assert!(residual < 1e-12, "inertia {i}: relative residual {residual:e}");
            // To the regulator's change of 1e-3, far above rounding: the same iterations and
            // the same P up to rounding.
            let (general, n_general) = care.solve_from_gain_to::<SchurLyapunov<12>>(&k0, 1e-3).unwrap();
            let (in_place, n_in_place) = care.solve_from_gain_in(&k0, 1e-3, &mut workspace).unwrap();
            let diff = (in_place - general).norm() / general.norm();
            assert!(diff < 1e-12 && n_in_place == n_general, "inertia {i}: {diff:e}, {n_in_place} against {n_general} iterations");
            // Damping gain -1000 against the base's damping of at most 900: negative net
            // damping, an unstable closed loop.
            let destabilizing = care.damping_gain(-1000.0);
            assert!(care.solve_from_gain_in(&destabilizing, 1e-14, &mut workspace).is_err(), "inertia {i}: an unstable closed loop was solved");
            assert!(care.solve_from_gain_to::<SchurLyapunov<12>>(&destabilizing, 1e-14).is_err(), "inertia {i}");
        }
    }
}

/// A sample of `H_b` along both paths.
fn sample_inertias() -> Vec<Matrix6> {
    [Path::Composite, Path::Entrywise].into_iter().flat_map(|path| [0.0, 31.0, 77.0].map(|t| path_inertia(path, t))).collect()
}

/// The residual bound is a bound at the spatial size: for candidates at many distances from
/// the exact P, whenever the regulator proves a bound the true error lies below it, and a
/// candidate off by more than the tolerance is never proven within it.
#[test]
fn spatial_residual_bound_holds_for_perturbed_candidates() {
    let k = stiffness();
    let mut rng = Rng::new(5);
    let (mut proven, mut tightest) = (0, f64::INFINITY);
    for (i, h_b) in sample_inertias().iter().enumerate() {
        for d in [Matrix6::zeros(), Matrix6::from_diagonal(&Vector6::new(30.0, 12.0, 20.0, 900.0, 400.0, 400.0))] {
            let reg = BaseRegulator6::new(h_b, &k, &d, W, TOLERANCE).unwrap();
            let exact = cold_by_schur(h_b, &k, &d);
            for e in 0..=14 {
                let size = 10f64.powf(-12.0 + 0.5 * e as f64);
                let half = Matrix12::from_fn(|_, _| rng.range(-1.0, 1.0));
                let direction = half + half.transpose();
                let candidate = exact + direction * (size * exact.norm() / direction.norm());
                let err = (candidate - exact).norm() / exact.norm();
                let bound = reg.error_bound_of(&candidate);
                if bound.is_finite() {
                    proven += 1;
                    assert!(err <= bound * (1.0 + 1e-9) + 1e-14, "state {i}: error {err:e} above the bound {bound:e}");
                    tightest = tightest.min(bound / err);
                }
                if err > TOLERANCE {
                    assert!(bound.is_nan() || bound > TOLERANCE, "state {i}: a candidate off by {err:e} was proven within the tolerance");
                }
            }
        }
    }
    println!("spatial residual bound: {proven} candidates proven, bound / true error >= {tightest:.1}");
    assert!(proven >= 60, "the bound proved only {proven} candidates");
}

/// The bound through a residual reference is a bound and follows the true error within the
/// theorem's factors (`sqrt(12) / (1 - drift)`, the drift below 0.95) along the direction it
/// knows, far below the plain bound; candidates in random directions are never proven below
/// their true error.
#[test]
fn spatial_residual_reference_bound_holds_and_follows_the_true_error() {
    let k = stiffness();
    let d = Matrix6::zeros();
    let mut rng = Rng::new(7);
    let (mut aligned, mut random, mut found_count) = (0, 0, 0);
    let mut loosest_aligned: f64 = 0.0;
    for (i, h_b) in sample_inertias().iter().enumerate() {
        let mut reg = BaseRegulator6::new(h_b, &k, &d, W, TOLERANCE).unwrap();
        // Along a straight path in H_b until an update takes a reference and proves its
        // prediction with it (the plain bound having failed).
        let half = Matrix6::from_fn(|_, _| rng.range(-1.0, 1.0));
        let rate = (half + half.transpose()) * (2e-5 * h_b.norm() / 6.0);
        let mut h_b2 = *h_b;
        let mut found = false;
        for step in 1..=4000 {
            h_b2 = h_b + rate * step as f64;
            let before = reg.stats;
            reg.update(&h_b2).unwrap();
            if reg.stats.residual_references > before.residual_references && reg.stats.predictions > before.predictions {
                found = true;
                break;
            }
        }
        if !found {
            continue;
        }
        found_count += 1;
        let exact = cold_by_schur(&h_b2, &k, &d);
        let off = reg.solution() - exact;
        // The plain bound, from an operator anchored at this very H_b and no reference.
        let fresh = BaseRegulator6::new(&h_b2, &k, &d, W, TOLERANCE).unwrap();
        for e in 0..=8 {
            let scale = 10f64.powf(-2.0 + 0.5 * e as f64);
            let half = Matrix12::from_fn(|_, _| rng.range(-1.0, 1.0));
            let direction = half + half.transpose();
            let candidates = [(true, exact + off * scale), (false, exact + direction * (scale * off.norm() / direction.norm()))];
            for (along, candidate) in candidates {
                let err = (candidate - exact).norm() / exact.norm();
                let bound = reg.error_bound_of(&candidate);
                if bound.is_finite() {
                    assert!(err <= bound * (1.0 + 1e-9) + 1e-14, "state {i}: error {err:e} above the bound {bound:e}");
                    // Tightness is asked above the floor of the residual's rounding.
                    if along && err >= 1e-8 {
                        aligned += 1;
                        loosest_aligned = loosest_aligned.max(bound / err);
                        let plain = fresh.error_bound_of(&candidate);
                        assert!(plain.is_infinite() || 5.0 * bound < plain, "state {i}: the reference's bound {bound:e} is no tighter than the plain one {plain:e}");
                    } else if !along {
                        random += 1;
                    }
                }
            }
        }
    }
    println!("spatial reference bound: {found_count} paths took a reference, {aligned} candidates along the known error proven above 1e-8 (bound / true error <= {loosest_aligned:.2}), {random} in random directions");
    assert!(found_count >= 4 && aligned >= 6, "the reference proved only {aligned} candidates along its direction ({found_count} paths)");
    assert!(loosest_aligned < 12f64.sqrt() * 1.05 / (1.0 - 0.95), "the bound through the reference is {loosest_aligned} times the true error");
}

/// One axis of a decoupled base (`h qdd + k q = -u`, cost `k q^2 + h qd^2 + w u^2`) in closed
/// form: `P = [[p1, p2], [p2, p3]]` with `g = 1 / (h^2 w)`, `a = k / h`,
/// `g p2^2 + 2 a p2 - k = 0`, `g p3^2 = 2 p2 + h`, `p1 = (a + g p2) p3`; the stabilizing root
/// has `a + g p2 = sqrt(a^2 + g k) > 0` and `p3 > 0`.
fn axis_solution(h: f64, k: f64, w: f64) -> (f64, f64, f64) {
    let (g, a) = (1.0 / (h * h * w), k / h);
    let root = (a * a + g * k).sqrt();
    let p2 = k / (a + root);
    let p3 = ((2.0 * p2 + h) / g).sqrt();
    (root * p3, p2, p3)
}

/// Cold solves against truths that need no other solver: a base whose mass and stiffness
/// share principal axes decouples into six scalar problems solved in closed form (here with
/// the axes turned by a rotation of the six coordinates, so that nothing is diagonal); and
/// on the paths' coupled `H_b`, the residual vanishes, P is positive definite and the closed
/// loop stable.
#[test]
fn spatial_cold_solves_match_closed_form_truths() {
    let mut rng = Rng::new(11);
    for case in 0..6 {
        let h = Vector6::from_fn(|i, _| if i < 3 { 1100.0 } else { 1900.0 + 600.0 * i as f64 } * rng.range(0.8, 1.2));
        let kd = Vector6::new(1748.0, 751.0, 1000.0, 60000.0, 39321.0, 39321.0).map(|v| v * rng.range(0.5, 2.0));
        // A rotation of the coordinates (identity for the first case): H = R diag(h) R^T.
        let r = if case == 0 { Matrix6::identity() } else { Matrix6::from_fn(|_, _| rng.range(-1.0, 1.0)).qr().q() };
        let h_b = r * Matrix6::from_diagonal(&h) * r.transpose();
        let k = r * Matrix6::from_diagonal(&kd) * r.transpose();
        let (h_b, k) = ((h_b + h_b.transpose()) * 0.5, (k + k.transpose()) * 0.5);
        let mut truth_modal = Matrix12::zeros();
        for i in 0..6 {
            let (p1, p2, p3) = axis_solution(h[i], kd[i], W);
            truth_modal[(i, i)] = p1;
            truth_modal[(i, 6 + i)] = p2;
            truth_modal[(6 + i, i)] = p2;
            truth_modal[(6 + i, 6 + i)] = p3;
        }
        let mut t = Matrix12::zeros();
        t.fixed_view_mut::<6, 6>(0, 0).copy_from(&r);
        t.fixed_view_mut::<6, 6>(6, 6).copy_from(&r);
        let truth = t * truth_modal * t.transpose();
        let care = BaseCare6::base(&h_b, &k, &Matrix6::zeros(), W).unwrap();
        let (newton, iterations) = care.solve_from_gain::<SecondOrderLyapunov6>(&care.base_damping_gain()).unwrap();
        let regulator = BaseRegulator6::new(&h_b, &k, &Matrix6::zeros(), W, TOLERANCE).unwrap();
        let sign = care.solve_cold::<24>().unwrap().p;
        for (what, p, allowed) in [("Newton-Kleinman", newton, 1e-12), ("regulator", *regulator.solution(), 1e-12), ("sign function", sign, 1e-10)] {
            let err = (p - truth).norm() / truth.norm();
            assert!(err < allowed, "case {case}, {what}: off the closed form by {err:e} ({iterations} Newton iterations)");
        }
        assert!((regulator.solution() - truth).norm() / truth.norm() <= regulator.error_bound() + 1e-13);
    }
    for h_b in sample_inertias() {
        for d in [Matrix6::zeros(), Matrix6::from_diagonal(&Vector6::new(30.0, 12.0, 20.0, 900.0, 400.0, 400.0))] {
            let care = BaseCare6::base(&h_b, &stiffness(), &d, W).unwrap();
            let (p, _) = care.solve_from_gain::<SecondOrderLyapunov6>(&care.base_damping_gain()).unwrap();
            let (residual, abscissa, smallest) = check_solution(&dense(&care.a), &dense(&care.b), &dense(&care.q), W, &dense(&p));
            assert!(residual < 1e-13 && abscissa < 0.0 && smallest > 0.0, "residual {residual:e}, abscissa {abscissa}, smallest eigenvalue of P {smallest:e}");
            assert!((p - p.transpose()).norm() <= 1e-14 * p.norm());
        }
    }
}

/// A random problem of the coupled law's kind with `N = 2 n` states and `U` inputs: a
/// second-order system `Mq qdd + C qd + K q = F u` (mass SPD, stiffness with a zero
/// eigenvalue, the self-motion's free integrator, light damping) in `(q, qd)`, and when
/// `hidden`, the last coordinate pair replaced by a damped oscillator that no input reaches
/// (stabilizable, not controllable), all seen through a random change of coordinates.
fn coupled_like<const N: usize, const U: usize>(rng: &mut Rng, hidden: bool) -> Care<N, U> {
    let n = N / 2;
    let mh = DMatrix::from_fn(n, n, |_, _| rng.range(-1.0, 1.0));
    let mass = &mh * mh.transpose() + DMatrix::identity(n, n) * n as f64;
    let kh = DMatrix::from_fn(n, n - 1, |_, _| rng.range(-1.0, 1.0));
    let stiff = &kh * kh.transpose() * 50.0;
    let damping = DMatrix::identity(n, n) * 0.3;
    let force = DMatrix::from_fn(n, U, |_, _| rng.range(-1.0, 1.0));
    let mass_inv = mass.clone().try_inverse().unwrap();
    let mut a = DMatrix::zeros(N, N);
    a.view_mut((0, n), (n, n)).copy_from(&DMatrix::identity(n, n));
    a.view_mut((n, 0), (n, n)).copy_from(&(-&mass_inv * &stiff));
    a.view_mut((n, n), (n, n)).copy_from(&(-&mass_inv * &damping));
    let mut b = DMatrix::zeros(N, U);
    b.view_mut((n, 0), (n, U)).copy_from(&(&mass_inv * &force));
    if hidden {
        // States n - 1 and N - 1 become an isolated oscillator of 2 rad/s, damping ratio 0.1.
        for i in [n - 1, N - 1] {
            a.row_mut(i).fill(0.0);
            a.column_mut(i).fill(0.0);
            b.row_mut(i).fill(0.0);
        }
        a[(n - 1, N - 1)] = 1.0;
        a[(N - 1, n - 1)] = -4.0;
        a[(N - 1, N - 1)] = -0.4;
    }
    let s = DMatrix::identity(N, N) + DMatrix::from_fn(N, N, |_, _| rng.range(-0.3, 0.3)) / (N as f64).sqrt();
    let s_inv = s.clone().try_inverse().unwrap();
    let a = &s * a * &s_inv;
    let b = &s * b;
    let qh = DMatrix::from_fn(N, N, |_, _| rng.range(-1.0, 1.0));
    let q = &qh * qh.transpose() / N as f64 + DMatrix::identity(N, N) * 0.1;
    Care { a: SMatrix::from_column_slice(a.as_slice()), b: SMatrix::from_column_slice(b.as_slice()), q: SMatrix::from_column_slice(q.as_slice()), r: rng.range(0.05, 2.0) }
}

/// Cold solves by the sign function at the coupled law's sizes, up to the spatial base with
/// a seven-link arm (26 states, 5 inputs): residual at rounding level, P positive definite,
/// the closed loop stable (checked densely, apart from the solver), the same P as a dense
/// solve's (sign function and Kronecker-form Newton steps), and a tracker kept along a slow
/// drift of the problem.
#[test]
fn cold_solves_at_coupled_sizes_up_to_26_states() {
    fn check<const N: usize, const U: usize, const N2: usize>(seed: u64) {
        let mut rng = Rng::new(seed);
        for hidden in [false, true] {
            let care = coupled_like::<N, U>(&mut rng, hidden);
            let step = care.solve_cold::<N2>().unwrap_or_else(|e| panic!("N = {N}, U = {U}, hidden = {hidden}: {e}"));
            let (a, b, q, p) = (dense(&care.a), dense(&care.b), dense(&care.q), dense(&step.p));
            let (residual, abscissa, smallest) = check_solution(&a, &b, &q, care.r, &p);
            // The dense sign function's P, polished by two dense Newton steps (the sign
            // function alone leaves ~1e-8 where P spans several decades).
            let mut dense_p = care_by_sign_function(&a, &b, &q, care.r);
            for _ in 0..2 {
                dense_p = newton_step_by_kronecker(&a, &b, &q, care.r, &dense_p);
            }
            let vs_dense = common::rel_diff(&p, &dense_p);
            println!("N = {N}, U = {U}, hidden mode {hidden}: residual {residual:.1e}, closed-loop abscissa {abscissa:.3}, smallest eigenvalue of P {smallest:.2e}, vs the dense solve {vs_dense:.1e}");
            assert!(residual < 1e-12, "N = {N}: residual {residual:e}");
            assert!(abscissa < 0.0 && step.closed_loop.spectral_abscissa() < 0.0, "N = {N}: closed loop not stable ({abscissa})");
            assert!(smallest > 0.0, "N = {N}: P not positive definite");
            assert!(vs_dense < 1e-10, "N = {N}: differs from the dense solve by {vs_dense:e}");
            if hidden {
                // The hidden oscillator's eigenvalues -0.2 +- 1.99i stay in the closed loop.
                let lambda = step.closed_loop.eigenvalues();
                assert!(lambda.iter().any(|l| (l - nalgebra::Complex::new(-0.2, (4.0f64 - 0.04).sqrt())).norm() < 1e-8), "N = {N}: the uncontrollable mode moved");
            }
            // A tracker along a slow drift of A: every update within its tolerance of a cold solve.
            let mut tracker = CareTracker::<N>::new::<U, N2>(&care, 1e-8).unwrap();
            let drift = SMatrix::<f64, N, N>::from_fn(|_, _| rng.range(-1.0, 1.0)) * (1e-4 * care.a.norm() / N as f64);
            let mut moved = care;
            for _ in 0..20 {
                moved.a += drift;
                tracker.update::<U, N2>(&moved, 1.0).unwrap();
                let cold = moved.solve_cold::<N2>().unwrap().p;
                let err = (tracker.solution() - cold).norm() / cold.norm();
                assert!(err < 1e-8, "N = {N}: tracker off by {err:e}");
            }
        }
    }
    check::<12, 1, 24>(1);
    check::<18, 4, 36>(2);
    check::<22, 3, 44>(3);
    check::<26, 5, 52>(4);
    check::<26, 2, 52>(5);
}

/// The closed form gain of a cold start ([`Care::base_closed_form_gain`]): where `H_b` and
/// `K_b` share principal axes (turned so that nothing is diagonal) it is the optimal gain of
/// the closed-form solution; on the coupled bases of the paths, with and without damping,
/// it stabilizes (the closed loop's eigenvalues, by nalgebra's Schur form) and
/// Newton-Kleinman from it reaches the solution from the damping gain in fewer steps.
#[test]
fn closed_form_gain_is_optimal_on_shared_axes_and_stabilizes_coupled_bases() {
    let mut rng = Rng::new(5);
    for case in 0..4 {
        let h = Vector6::from_fn(|i, _| if i < 3 { 1100.0 } else { 1900.0 + 600.0 * i as f64 } * rng.range(0.8, 1.2));
        let kd = Vector6::new(1748.0, 751.0, 1000.0, 60000.0, 39321.0, 39321.0).map(|v| v * rng.range(0.5, 2.0));
        let r = if case == 0 { Matrix6::identity() } else { Matrix6::from_fn(|_, _| rng.range(-1.0, 1.0)).qr().q() };
        let h_b = r * Matrix6::from_diagonal(&h) * r.transpose();
        let k = r * Matrix6::from_diagonal(&kd) * r.transpose();
        let (h_b, k) = ((h_b + h_b.transpose()) * 0.5, (k + k.transpose()) * 0.5);
        let mut truth_modal = Matrix12::zeros();
        for i in 0..6 {
            let (p1, p2, p3) = axis_solution(h[i], kd[i], W);
            truth_modal[(i, i)] = p1;
            truth_modal[(i, 6 + i)] = p2;
            truth_modal[(6 + i, i)] = p2;
            truth_modal[(6 + i, 6 + i)] = p3;
        }
        let mut t = Matrix12::zeros();
        t.fixed_view_mut::<6, 6>(0, 0).copy_from(&r);
        t.fixed_view_mut::<6, 6>(6, 6).copy_from(&r);
        let care = BaseCare6::base(&h_b, &k, &Matrix6::zeros(), W).unwrap();
        let optimal = care.gain(&(t * truth_modal * t.transpose()));
        let gain = care.base_closed_form_gain(&Matrix6::zeros()).unwrap();
        let err = (gain - optimal).norm() / optimal.norm();
        assert!(err < 1e-9, "case {case}: the closed form gain is off the optimum by {err:e}");
    }
    let spatial7 = {
        let run = spatial7_run();
        let sim = scenario::tracking::<spatial::Model<3, 7>, 6, 3, 7>(&run, Law::Lqr, scenario::sim_config(&run)).unwrap();
        *sim.controller().spatial_riccati_regulator().unwrap().problem().0
    };
    for (index, h_b) in sample_inertias().into_iter().chain([spatial7]).enumerate() {
        for d in [Matrix6::zeros(), Matrix6::from_diagonal(&Vector6::new(30.0, 12.0, 20.0, 900.0, 400.0, 400.0))] {
            let care = BaseCare6::base(&h_b, &stiffness(), &d, W).unwrap();
            let gain = care.base_closed_form_gain(&d).unwrap();
            let closed = dense(&(care.a - care.b * gain));
            let abscissa = closed.complex_eigenvalues().iter().map(|e| e.re).fold(f64::NEG_INFINITY, f64::max);
            assert!(abscissa < 0.0, "base {index}: the closed form gain leaves an eigenvalue at {abscissa}");
            let (from_damping, damping_steps) = care.solve_from_gain::<SchurLyapunov<12>>(&care.base_damping_gain()).unwrap();
            let (from_closed_form, closed_form_steps) = care.solve_from_gain::<SchurLyapunov<12>>(&gain).unwrap();
            let diff = (from_closed_form - from_damping).norm() / from_damping.norm();
            assert!(diff < 1e-12, "base {index}: the two starts' solutions differ by {diff:e}");
            assert!(closed_form_steps < damping_steps, "base {index}: {closed_form_steps} steps from the closed form gain, {damping_steps} from the damping gain");
            eprintln!("base {index}, damping {}: {closed_form_steps} Newton-Kleinman steps from the closed form gain, {damping_steps} from the damping gain", d[(0, 0)]);
        }
    }
}

/// The regulator's cold solve at spatial7's initial `H_b` (from the closed form gain) leaves
/// the residual at rounding, as the solve from the damping gain with one more Newton step
/// (the regulator's former path, here through the public solver) does, and both agree.
#[test]
fn spatial7_cold_solve_keeps_its_residual_at_rounding() {
    let run = spatial7_run();
    let sim = scenario::tracking::<spatial::Model<3, 7>, 6, 3, 7>(&run, Law::Lqr, scenario::sim_config(&run)).unwrap();
    let (h_b, k, d, w) = sim.controller().spatial_riccati_regulator().unwrap().problem();
    let regulator = BaseRegulator6::new(h_b, k, d, w, TOLERANCE).unwrap();
    let care = BaseCare6::base(h_b, k, d, w).unwrap();
    let (from_damping, _) = care.solve_from_gain::<PreparedSchurLyapunov<12>>(&care.base_damping_gain()).unwrap();
    let (former, _) = care.newton_step_over::<PreparedSchurLyapunov<12>>(&care.gain(&from_damping)).unwrap();
    let relative_residual = |p: &Matrix12| care.residual(p).norm() / p.norm();
    let (now, then) = (relative_residual(regulator.solution()), relative_residual(&former));
    let diff = (regulator.solution() - former).norm() / former.norm();
    eprintln!("spatial7 cold solve: relative residual {now:e} (damping-gain path {then:e}), difference {diff:e}, proven bound {:e}", regulator.error_bound());
    assert!(now < 1e-13 && then < 1e-13 && diff < 1e-12, "residuals {now:e}, {then:e}, difference {diff:e}");
}
