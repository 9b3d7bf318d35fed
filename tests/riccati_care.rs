//! The Riccati solver against the CARE itself and against an independent solver (the matrix
//! sign function of the Hamiltonian), and the accuracy of the P that LQR uses along a run.

mod common;

use common::Rng;
use fbrms::multibody::planar::{compute_kinematics, compute_mass_matrix, Data, Model};
use fbrms::multibody::planar;
use fbrms::control::BaseRegulator3;
use fbrms::linalg::care::BaseCare3;
use fbrms::linalg::lyapunov::{self, SecondOrderLyapunov3};
use fbrms::sim::scenario;
use fbrms::{Law, RunParams, SystemParams};
use nalgebra::{DMatrix, Matrix3, Vector3};

type Matrix6 = nalgebra::Matrix6<f64>;

/// The planar base's cold solve as the LQR makes it: Newton-Kleinman from the damping gain
/// over the second-order Lyapunov solver.
fn solve_care(sys: &BaseCare3) -> fbrms::Result<(Matrix6, usize)> {
    sys.solve_from_gain::<SecondOrderLyapunov3>(&sys.base_damping_gain())
}

/// A, B, Q of the base written out from eqs 31-34, as dense matrices.
fn base_matrices(h_b: &Matrix3<f64>, k: &Matrix3<f64>, d: &Matrix3<f64>) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let h_inv = h_b.try_inverse().unwrap();
    let mut a = DMatrix::zeros(6, 6);
    let mut b = DMatrix::zeros(6, 3);
    let mut q = DMatrix::zeros(6, 6);
    for r in 0..3 {
        a[(r, 3 + r)] = 1.0;
        for c in 0..3 {
            a[(3 + r, c)] = -(h_inv * k)[(r, c)];
            a[(3 + r, 3 + c)] = -(h_inv * d)[(r, c)];
            b[(3 + r, c)] = -h_inv[(r, c)];
            q[(r, c)] = k[(r, c)];
            q[(3 + r, 3 + c)] = h_b[(r, c)];
        }
    }
    (a, b, q)
}

/// Stabilizing CARE solution from the sign function of the Hamiltonian
/// `Z = [[A, -B R^-1 B^T], [-Q, -A^T]]` (Roberts; determinant-scaled Newton iteration):
/// `(sign Z + I) [I; P] = 0`, solved in least squares.
fn care_by_sign_function(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, w: f64) -> DMatrix<f64> {
    let n = a.nrows();
    let g = b * b.transpose() / w;
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    for _ in 0..100 {
        let inv = z.clone().try_inverse().unwrap();
        let c = z.determinant().abs().powf(1.0 / (2 * n) as f64);
        let next = (&z / c + inv * c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if change < 1e-14 {
            break;
        }
    }
    let lhs = {
        let mut m = DMatrix::zeros(2 * n, n);
        m.view_mut((0, 0), (n, n)).copy_from(&z.view((0, n), (n, n)));
        m.view_mut((n, 0), (n, n)).copy_from(&(z.view((n, n), (n, n)) + DMatrix::identity(n, n)));
        m
    };
    let rhs = {
        let mut m = DMatrix::zeros(2 * n, n);
        m.view_mut((0, 0), (n, n)).copy_from(&(-(z.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
        m.view_mut((n, 0), (n, n)).copy_from(&(-z.view((n, 0), (n, n))));
        m
    };
    let p = lhs.svd(true, true).solve(&rhs, 1e-14).unwrap();
    (&p + p.transpose()) * 0.5
}

fn dense6(m: &Matrix6) -> DMatrix<f64> {
    DMatrix::from_column_slice(6, 6, m.as_slice())
}

/// H_b at a few configurations of the scenario's arm.
fn sample_base_inertias(count: usize) -> Vec<Matrix3<f64>> {
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    let mut rng = Rng::new(77);
    (0..count)
        .map(|i| {
            let mut q = fbrms::Coordinates { base: Vector3::zeros(), arm: scenario::initial_arm_angles() };
            if i > 0 {
                q.arm += rng.vector::<3>(1.0);
                q.base = rng.vector(0.02);
            }
            let mut data = Data::new();
            compute_kinematics(&model, &mut data, &q);
            compute_mass_matrix(&model, &mut data);
            data.h_b
        })
        .collect()
}

#[test]
fn care_solution_is_the_stabilizing_one() {
    let k = Matrix3::from_diagonal(&Vector3::new(1748.0, 751.0, 39321.0));
    let (mut worst_residual, mut worst_vs_sign): (f64, f64) = (0.0, 0.0);
    for (i, h_b) in sample_base_inertias(8).iter().enumerate() {
        for d in [Matrix3::zeros(), Matrix3::from_diagonal(&Vector3::new(30.0, 12.0, 400.0))] {
            let w = 1e-3;
            let sys = BaseCare3::base(h_b, &k, &d, w).unwrap();
            let (p, iterations) = solve_care(&sys).unwrap();
            let (a, b, q) = base_matrices(h_b, &k, &d);
            assert!(common::rel_diff(&dense6(&sys.a), &a) < 1e-14 && common::rel_diff(&dense6(&sys.q), &q) < 1e-14);
            let pd = dense6(&p);
            let residual = a.transpose() * &pd + &pd * &a - &pd * &b * b.transpose() * &pd / w + &q;
            let scale = q.norm() + (a.transpose() * &pd).norm();
            worst_residual = worst_residual.max(residual.norm() / scale);
            assert!(residual.norm() < 1e-11 * scale, "state {i}: CARE residual {:e} (scale {scale:e})", residual.norm());
            assert!((&pd - pd.transpose()).norm() < 1e-13 * pd.norm(), "P not symmetric");
            let eig = pd.clone().symmetric_eigen().eigenvalues;
            assert!(eig.min() > 0.0, "P not positive definite: {eig:?}");
            let gain = b.transpose() * &pd / w;
            let lambda = (&a - &b * &gain).complex_eigenvalues();
            let worst = lambda.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
            assert!(worst < 0.0, "A - B K not stable: eigenvalues {lambda:?}");
            let reference = care_by_sign_function(&a, &b, &q, w);
            let err = common::rel_diff(&pd, &reference);
            worst_vs_sign = worst_vs_sign.max(err);
            assert!(err < 1e-10, "state {i}: Newton-Kleinman and sign function differ by {err:e} ({iterations} iterations)");
        }
    }
    println!("CARE: worst relative residual {worst_residual:.2e}, worst difference from the sign-function solution {worst_vs_sign:.2e}");
}

/// The regulator's update policy (reuse, warm Newton steps, cold solve) keeps the promised
/// accuracy for every size of change in H_b, not only the small ones of a smooth run.
#[test]
fn regulator_updates_stay_within_tolerance() {
    let k = Matrix3::from_diagonal(&Vector3::new(1748.0, 751.0, 39321.0));
    let d = Matrix3::zeros();
    let tolerance = 1e-6;
    let inertias = sample_base_inertias(6);
    let mut reg = BaseRegulator3::new(&inertias[0], &k, &d, 1e-3, tolerance).unwrap();
    let mut rng = Rng::new(3);
    let mut worst: f64 = 0.0;
    for step in 0..300 {
        let base = inertias[step % inertias.len()];
        let relative = 10f64.powi(-(step as i32 % 7)) * rng.unit();
        let perturbation = Matrix3::from_fn(|_, _| rng.range(-1.0, 1.0));
        let h_b = base + (perturbation + perturbation.transpose()) * (0.5 * relative * base.norm() / 3.0);
        if h_b.cholesky().is_none() {
            continue;
        }
        reg.update(&h_b).unwrap();
        let (cold, _) = solve_care(&BaseCare3::base(&h_b, &k, &d, 1e-3).unwrap()).unwrap();
        let err = (reg.solution() - cold).norm() / cold.norm();
        worst = worst.max(err);
    }
    println!("regulator updates: worst relative error {worst:.3e}, stats {:?}", reg.stats);
    assert!(worst <= tolerance, "regulator P off by {worst:e}");
    assert!(reg.stats.predictions + reg.stats.warm_iterations > 0);
}

/// Along the full 100 s LQR scenario the P behind every control step is within 1e-6 of a
/// cold solve at that step's H_b, and the bound the regulator proved for it holds.
#[test]
fn lqr_riccati_solution_is_accurate_at_every_step_of_the_scenario() {
    let params = RunParams::default();
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
    let model = sim.model().clone();
    let (k, d, w) = (model.stiffness_matrix(), model.damping_matrix(), params.gains.lqr_weight);
    let mut data = Data::new();
    let mut worst: (f64, f64) = (0.0, 0.0);
    let mut worst_bound: f64 = 0.0;
    let mut check = |sim: &fbrms::PlanarSimulation<3, _>, worst: &mut (f64, f64), worst_bound: &mut f64| {
        compute_kinematics(&model, &mut data, &sim.state().q);
        compute_mass_matrix(&model, &mut data);
        let (cold, _) = solve_care(&BaseCare3::base(&data.h_b, &k, &d, w).unwrap()).unwrap();
        let reg = sim.controller().riccati_regulator().unwrap();
        let err = (reg.solution() - cold).norm() / cold.norm();
        // The proven bound must hold (the cold solve's own error is ~1e-15, far below).
        assert!(err <= reg.error_bound() + 1e-13, "t = {}: error {err:e} above the proven bound {:e}", sim.time(), reg.error_bound());
        *worst_bound = worst_bound.max(reg.error_bound());
        if err > worst.0 {
            *worst = (err, sim.time());
        }
    };
    check(&sim, &mut worst, &mut worst_bound);
    while sim.time() < params.duration - 1e-9 {
        sim.step().unwrap();
        check(&sim, &mut worst, &mut worst_bound);
    }
    let stats = sim.controller().riccati_stats().unwrap();
    println!("LQR 100 s: max relative error of P {:.3e} at t = {:.3} s, largest proven bound {worst_bound:.3e}; {} steps, stats {stats:?}", worst.0, worst.1, sim.steps());
    assert_eq!(sim.steps(), 100_000);
    assert!(worst.0 <= 1e-6 && worst_bound <= 1e-6, "P off by {:e} at t = {} (bound {worst_bound:e})", worst.0, worst.1);
    // Nearly every step must be a proven prediction (99.4 % with the residual references), or
    // the fast path is not what runs.
    assert!(stats.predictions > 50 * (stats.warm_iterations + stats.cold_solves), "{stats:?}");
}

/// The residual bound is a bound: for candidates at many distances from the exact P (random
/// symmetric perturbations from 1e-12 to 1e-5 relative), whenever the regulator proves a
/// bound, the true relative error lies below it, and a candidate far off is never proven.
#[test]
fn residual_bound_holds_for_perturbed_candidates() {
    let k = Matrix3::from_diagonal(&Vector3::new(1748.0, 751.0, 39321.0));
    let mut rng = Rng::new(5);
    let mut proven = 0;
    let mut tightest: f64 = f64::INFINITY;
    for (i, h_b) in sample_base_inertias(6).iter().enumerate() {
        for d in [Matrix3::zeros(), Matrix3::from_diagonal(&Vector3::new(30.0, 12.0, 400.0))] {
            let reg = BaseRegulator3::new(h_b, &k, &d, 1e-3, 1e-6).unwrap();
            let (exact, _) = solve_care(&BaseCare3::base(h_b, &k, &d, 1e-3).unwrap()).unwrap();
            for e in 0..=14 {
                let size = 10f64.powf(-12.0 + 0.5 * e as f64);
                let half = Matrix6::from_fn(|_, _| rng.range(-1.0, 1.0));
                let direction = half + half.transpose();
                let candidate = exact + direction * (size * exact.norm() / direction.norm());
                let err = (candidate - exact).norm() / exact.norm();
                let bound = reg.error_bound_of(&candidate);
                if bound.is_finite() {
                    proven += 1;
                    assert!(err <= bound * (1.0 + 1e-9) + 1e-14, "state {i}: error {err:e} above the bound {bound:e}");
                    tightest = tightest.min(bound / err);
                }
                if err > 1e-6 {
                    assert!(bound.is_nan() || bound > 1e-6, "state {i}: a candidate off by {err:e} was proven within 1e-6");
                }
            }
        }
    }
    println!("residual bound: {proven} candidates proven, bound / true error >= {tightest:.1}");
    assert!(proven >= 60, "the bound proved only {proven} candidates");
}

/// The bound through a residual reference is a bound too, and a tight one where it should be:
/// after an update that took a reference, candidates off the exact `P` along the accepted
/// prediction's error (the direction the reference knows) are proven within the theorem's
/// factors of their true error and far below the plain bound, and candidates off in random
/// directions (which it does not know) are never proven below their true error.
#[test]
fn residual_reference_bound_holds_and_follows_the_true_error() {
    let k = Matrix3::from_diagonal(&Vector3::new(1748.0, 751.0, 39321.0));
    let mut rng = Rng::new(7);
    let (mut aligned, mut random) = (0, 0);
    let mut loosest_aligned: f64 = 0.0;
    for (i, h_b) in sample_base_inertias(6).iter().enumerate() {
        let mut reg = BaseRegulator3::new(h_b, &k, &Matrix3::zeros(), 1e-3, 1e-6).unwrap();
        // Along a straight path in H_b until an update takes a reference and proves its
        // prediction with it (the plain bound having failed).
        let half = Matrix3::from_fn(|_, _| rng.range(-1.0, 1.0));
        let rate = (half + half.transpose()) * (2e-5 * h_b.norm() / 3.0);
        let mut h_b2 = *h_b;
        let mut found = false;
        for step in 1..=2000 {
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
        let (exact, _) = solve_care(&BaseCare3::base(&h_b2, &k, &Matrix3::zeros(), 1e-3).unwrap()).unwrap();
        let off = reg.solution() - exact;
        // The plain bound, from an operator anchored at this very H_b and no reference.
        let fresh = BaseRegulator3::new(&h_b2, &k, &Matrix3::zeros(), 1e-3, 1e-6).unwrap();
        for e in 0..=8 {
            let scale = 10f64.powf(-2.0 + 0.5 * e as f64);
            let half = Matrix6::from_fn(|_, _| rng.range(-1.0, 1.0));
            let direction = half + half.transpose();
            let candidates = [(true, exact + off * scale), (false, exact + direction * (scale * off.norm() / direction.norm()))];
            for (along, candidate) in candidates {
                let err = (candidate - exact).norm() / exact.norm();
                let bound = reg.error_bound_of(&candidate);
                if bound.is_finite() {
                    assert!(err <= bound * (1.0 + 1e-9) + 1e-14, "state {i}: error {err:e} above the bound {bound:e}");
                    // Tightness is asked above the floor of the residual's rounding (~1e-9).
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
    println!("reference bound: {aligned} candidates along the known error proven above 1e-8 (bound / true error <= {loosest_aligned:.2}), {random} in random directions");
    assert!(aligned >= 6, "the reference proved only {aligned} candidates along its direction");
    // At most sqrt(6) (spectral to Frobenius) over 1 - drift, the drift below 0.95 (the plain
    // bound is hundreds of times the true error).
    assert!(loosest_aligned < 6f64.sqrt() * 1.05 / (1.0 - 0.95), "the bound through the reference is {loosest_aligned} times the true error");
}

/// `Ac^T X + X Ac + M = 0` by the Kronecker form `(I (x) Ac^T + Ac^T (x) I) vec X = -vec M`.
fn lyapunov_by_kronecker(ac: &DMatrix<f64>, m: &DMatrix<f64>) -> DMatrix<f64> {
    let n = ac.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let op = eye.kronecker(&ac.transpose()) + ac.transpose().kronecker(&eye);
    let rhs = -DMatrix::from_column_slice(n * n, 1, m.as_slice());
    let x = op.lu().solve(&rhs).unwrap();
    DMatrix::from_column_slice(n, n, x.as_slice())
}

#[test]
fn lyapunov_solver_matches_the_kronecker_form_on_both_paths() {
    let k = Matrix3::from_diagonal(&Vector3::new(1748.0, 751.0, 39321.0));
    let mut rng = Rng::new(91);
    for (i, h_b) in sample_base_inertias(5).iter().enumerate() {
        let sys = BaseCare3::base(h_b, &k, &Matrix3::from_diagonal(&Vector3::new(5.0, 0.0, 50.0)), 1e-3).unwrap();
        let (p, _) = solve_care(&sys).unwrap();
        let m_half = nalgebra::Matrix6::from_fn(|_, _| rng.range(-1.0, 1.0));
        let m = m_half * m_half.transpose() * 100.0;
        // The base's closed loops, [[0, I], [X, Y]] (the fast path), at two gains, and a
        // general stable matrix (Bartels-Stewart's alone).
        let general = nalgebra::Matrix6::from_fn(|r, c| if r == c { -3.0 } else { 0.0 }) + nalgebra::Matrix6::from_fn(|_, _| rng.range(-0.4, 0.4));
        // The second-order solver serves the base's loops and refuses the general one;
        // Bartels-Stewart serves all three.
        for (what, ac, second_order) in [("optimal loop", sys.a - sys.b * sys.gain(&p), true), ("damping loop", sys.a - sys.b * sys.damping_gain(400.0), true), ("general", general, false)] {
            let structured = SecondOrderLyapunov3::from_closed_loop(&ac).map(|op| op.solve(&m).unwrap());
            assert_eq!(structured.is_some(), second_order, "state {i}, {what}");
            for got in structured.into_iter().chain([lyapunov::solve(&ac, &m).unwrap()]) {
                let want = lyapunov_by_kronecker(&dense6(&ac), &dense6(&m));
                let err = common::rel_diff(&dense6(&got), &want);
                assert!(err < 1e-9, "state {i}, {what}: Lyapunov solution off by {err:e}");
                assert!((got - got.transpose()).norm() <= 1e-14 * got.norm());
            }
        }
    }
    // An unstable loop with eigenvalues a + b = 0 has no unique solution: refused, not garbage.
    let mut marginal = nalgebra::Matrix6::zeros();
    marginal.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
    assert!(SecondOrderLyapunov3::from_closed_loop(&marginal).and_then(|op| op.solve(&Matrix6::identity())).is_none());
    assert!(lyapunov::solve(&marginal, &Matrix6::identity()).is_none());
}

/// The real Schur form against nalgebra's eigenvalues, on random matrices, a companion-like
/// non-normal one and the coupled loop's hard case (two close complex pairs of a non-normal
/// matrix, which took 41 Francis steps on one window).
#[test]
fn real_schur_form_agrees_with_nalgebra() {
    fn check<const N: usize>(a: &nalgebra::SMatrix<f64, N, N>) {
        let s = fbrms::linalg::schur::RealSchur::new(a).expect("converges");
        assert!((s.u * s.t * s.u.transpose() - a).norm() <= 1e-12 * a.norm());
        let ours = s.eigenvalues();
        for l in DMatrix::from_column_slice(N, N, a.as_slice()).complex_eigenvalues().iter() {
            let closest = ours.iter().map(|m| (m - l).norm()).fold(f64::INFINITY, f64::min);
            // Both are backward stable: eigenvalues agree to rounding of ||A|| times their conditioning.
            assert!(closest <= 1e-9 * a.norm(), "eigenvalue {l} missing from {ours:?}");
        }
    }
    let mut rng = Rng::new(17);
    for _ in 0..50 {
        check(&nalgebra::SMatrix::<f64, 12, 12>::from_fn(|_, _| rng.range(-1.0, 1.0)));
        check(&nalgebra::SMatrix::<f64, 18, 18>::from_fn(|r, c| rng.range(-1.0, 1.0) * 10f64.powi((r as i32 - c as i32) / 3)));
    }
    check(&nalgebra::SMatrix::<f64, 12, 12>::from_column_slice(&HARD_CLOSED_LOOP));
}

/// Bartels-Stewart on the Schur form against the Kronecker form, on the coupled law's sizes.
#[test]
fn bartels_stewart_lyapunov_matches_the_kronecker_form() {
    let mut rng = Rng::new(23);
    for _ in 0..20 {
        let a = nalgebra::SMatrix::<f64, 14, 14>::from_fn(|r, c| if r == c { -4.0 } else { 0.0 }) + nalgebra::SMatrix::<f64, 14, 14>::from_fn(|_, _| rng.range(-1.0, 1.0));
        let half = nalgebra::SMatrix::<f64, 14, 14>::from_fn(|_, _| rng.range(-1.0, 1.0));
        let m = half * half.transpose();
        let schur = fbrms::linalg::schur::RealSchur::new(&a).unwrap();
        let x = lyapunov::solve_schur(&schur, &m).unwrap();
        let want = lyapunov_by_kronecker(&DMatrix::from_column_slice(14, 14, a.as_slice()), &DMatrix::from_column_slice(14, 14, m.as_slice()));
        let err = common::rel_diff(&DMatrix::from_column_slice(14, 14, x.as_slice()), &want);
        assert!(err < 1e-10, "Lyapunov solution off by {err:e}");
    }
}

/// Along the full 100 s COUPLED scenario, the P behind every refresh's gain is within the
/// promised 1e-8 (a hundredth of the configured tolerance) of the stabilizing solution of that refresh's Riccati equation, found here
/// independently by the sign function on dense matrices.
#[test]
fn coupled_riccati_solution_is_accurate_at_every_refresh_of_the_scenario() {
    let params = RunParams::default();
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Coupled, scenario::sim_config(&params)).unwrap();
    let mut worst: (f64, f64) = (0.0, 0.0);
    let mut checked = 0;
    let mut last = 0;
    let check = |sim: &fbrms::PlanarSimulation<3, _>, worst: &mut (f64, f64)| {
        let law = sim.controller().coupled().unwrap();
        let sys = law.system().unwrap();
        let n = sys.dim;
        let (a, b, q) = (DMatrix::from_fn(n, n, |r, c| sys.a[(r, c)]), DMatrix::from_fn(n, sys.inputs, |r, c| sys.b[(r, c)]), DMatrix::from_fn(n, n, |r, c| sys.q[(r, c)]));
        let reference = care_by_sign_function(&a, &b, &q, sys.r);
        let used = DMatrix::from_fn(n, n, |r, c| law.solution().unwrap()[(r, c)]);
        let err = (&used - &reference).norm() / reference.norm();
        if err > worst.0 {
            *worst = (err, sim.time());
        }
        // And the gain in use is this P's.
        let gain = DMatrix::from_fn(sys.inputs, n, |r, c| law.gain()[(r, c)]);
        assert!((gain - b.transpose() * &used / sys.r).norm() <= 1e-12 * used.norm());
    };
    while sim.time() < params.duration - 1e-9 {
        sim.step().unwrap();
        let refreshes = sim.controller().coupled().unwrap().refreshes();
        if refreshes != last {
            last = refreshes;
            check(&sim, &mut worst);
            checked += 1;
        }
    }
    let stats = sim.controller().riccati_stats().unwrap();
    println!("COUPLED 100 s: {checked} refreshes checked, max relative error of P {:.3e} at t = {:.3} s, stats {stats:?}", worst.0, worst.1);
    assert!(checked >= 4999, "{checked} refreshes");
    assert!(worst.0 <= 1e-8, "P off by {:e} at t = {}", worst.0, worst.1);
}

/// The closed loop `A - B K` of a Newton step inside a coupled-law cold solve (free vibration,
/// q_phi = 2000) whose 4x4 window of two close complex pairs needed 41 Francis steps.
const HARD_CLOSED_LOOP: [f64; 144] = [
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    -9.928590291289087, 115.65097792772433, -172.3990352900546, -0.22327301858915466, 0.004533624563568333, -122.5248908141495,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    -5.418737956088028, 82.04907241497678, -124.61899324518293, -0.008754140002488444, 0.045939395045638376, -89.37321028004193,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    -108.29405304292078, 1948.5762043861107, -2866.244685645652, -0.007964766746883291, 0.04471844992288073, -1958.9660195562708,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    151.83915575398822, 151.2033513273705, -192.4437951427642, -199.77672698141083, -0.004533624563370981, -52.57389964823222,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    -97.60230639753301, -501.5103676308853, 659.7479435569148, 0.00875414000248665, -200.04593939504613, -150.4693049325027,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    -8.32867351611556, 135.8362273950388, -202.07729694183465, -0.1187373063837624, 0.0038424886444775514, -142.60188641458564,
    1.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    4.873516601581239, -84.43598672092573, 125.6111429778926, 0.5916119985300455, 0.18233542644185727, 89.02247375776655,
    0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
    3.6094903970112155, -57.73767083245892, 85.91027195558075, -0.008534265400856618, 0.011543977081196168, 60.692617124810205,
    0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
    -11.243043835999606, 179.39376409473982, -266.90378014992956, 0.14670930771910784, 0.08557698359127193, -188.31058746375584,
    0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
    13.129885727292224, -21.191150977906354, 33.85173826802975, -14.73161199853006, -0.18233542644206782, 29.498670485831404,
    0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
    13.377710611534727, -360.75046585645356, 530.6384633248365, 0.00853426540080956, -14.151543977081879, 331.176628728503,
    0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    -9.10682015610157, 144.894791067714, -215.69121029730616, -0.18977481699942272, -0.3091160757036286, -153.22691754479655,
];
