//! The continuous algebraic Riccati equation `A^T P + P A - P B R^-1 B^T P + Q = 0` for `N`
//! states and `U` inputs, `R = r I`: one solver for every problem of the crate, the LQR's
//! on the base (`N = 2 M`, `U = M`, `M` = 3 planar or 6 spatial, built by [`Care::base`])
//! and the coupled law's (`N = 2 (3 + N_m)`, 12 to 18 today, 26 for a spatial base with a
//! seven-link arm).
//!
//! Method: Newton-Kleinman. Each step solves one Lyapunov equation for the closed loop
//! `A - B K` through a [`LyapunovOperator`] of the caller's choice: Bartels-Stewart on the
//! real Schur form ([`SchurLyapunov`], any closed loop) or the second-order solver of the
//! base's loops `[[0, I], [X, Y]]` ([`crate::linalg::lyapunov::SecondOrderLyapunov`]). It converges quadratically
//! from any stabilizing gain. A cold start needs one: the base always has one in closed form
//! (pure damping, [`Care::base_damping_gain`], [`Care::solve_from_gain`], or nearer the
//! optimum, the scalar base's optimum written with matrix square roots,
//! [`Care::base_closed_form_gain`]); the coupled loop
//! does not (its self-motion is a free integrator), so its gain comes from the matrix sign
//! function of the Hamiltonian, then Newton polishes it ([`Care::solve_cold`]). Along a run
//! the previous `P` is the warm start: one Newton step per re-linearisation, sometimes none
//! ([`CareTracker::update`]); the LQR keeps its `P` by proven predictions instead
//! ([`crate::control::BaseRegulator`]). Everything is fixed-size on the stack.

use nalgebra::{SMatrix, SVector};

use crate::error::{Error, Result};
use crate::linalg::lyapunov::{solve_quasi_triangular, LyapunovOperator, PreparedSchurLyapunov, SchurLyapunov};
use crate::linalg::schur::RealSchur;

/// How a tracked Riccati solution was kept up to date: counts over the tracker's life.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RiccatiStats {
    /// Solves from scratch (the first update, and any the warm path could not serve).
    pub cold_solves: u64,
    /// Newton-Kleinman steps from a warm start (for the LQR regulator, each making a new expansion).
    pub warm_iterations: u64,
    /// Factorizations of the Lyapunov operator alone, at a proven prediction's closed loop
    /// (the LQR regulator).
    pub operator_refreshes: u64,
    /// Updates served without a Newton step (a proven prediction, or the previous `P` reused).
    pub predictions: u64,
    /// Residual references taken (the LQR regulator: a back-substitution each).
    pub residual_references: u64,
}

/// Two trackers' counts together (a split base's two halves, or a regulator that took over).
impl std::ops::Add for RiccatiStats {
    type Output = RiccatiStats;
    fn add(self, other: RiccatiStats) -> RiccatiStats {
        RiccatiStats {
            cold_solves: self.cold_solves + other.cold_solves,
            warm_iterations: self.warm_iterations + other.warm_iterations,
            operator_refreshes: self.operator_refreshes + other.operator_refreshes,
            predictions: self.predictions + other.predictions,
            residual_references: self.residual_references + other.residual_references,
        }
    }
}

/// The inverse of `m` and `ln |det m|`, by Gauss-Jordan elimination with partial pivoting;
/// `None` when a pivot vanishes. (nalgebra's LU needs typenum dimensions for a generic size.)
fn invert<const M: usize>(m: &SMatrix<f64, M, M>) -> Option<(SMatrix<f64, M, M>, f64)> {
    let mut a = *m;
    let mut inv = SMatrix::<f64, M, M>::identity();
    let mut log_det = 0.0;
    for k in 0..M {
        let pivot = (k..M).max_by(|&r, &s| a[(r, k)].abs().total_cmp(&a[(s, k)].abs()))?;
        let p = a[(pivot, k)];
        if p.is_nan() || p == 0.0 {
            return None;
        }
        a.swap_rows(k, pivot);
        inv.swap_rows(k, pivot);
        log_det += p.abs().ln();
        let scale = 1.0 / p;
        for c in 0..M {
            a[(k, c)] *= scale;
            inv[(k, c)] *= scale;
        }
        for r in 0..M {
            let f = a[(r, k)];
            if r != k && f != 0.0 {
                for c in 0..M {
                    a[(r, c)] -= f * a[(k, c)];
                    inv[(r, c)] -= f * inv[(k, c)];
                }
            }
        }
    }
    inv.as_slice().iter().all(|v| v.is_finite()).then_some((inv, log_det))
}

/// `m x = b` by Gaussian elimination with partial pivoting; `None` when a pivot vanishes.
fn solve_linear<const M: usize>(m: &SMatrix<f64, M, M>, b: &SVector<f64, M>) -> Option<SVector<f64, M>> {
    let (mut a, mut x) = (*m, *b);
    for k in 0..M {
        let pivot = (k..M).max_by(|&r, &s| a[(r, k)].abs().total_cmp(&a[(s, k)].abs()))?;
        let largest = a[(pivot, k)].abs();
        if largest.is_nan() || largest == 0.0 {
            return None;
        }
        a.swap_rows(k, pivot);
        x.swap_rows(k, pivot);
        for r in k + 1..M {
            let f = a[(r, k)] / a[(k, k)];
            if f != 0.0 {
                for c in k..M {
                    a[(r, c)] -= f * a[(k, c)];
                }
                x[r] -= f * x[k];
            }
        }
    }
    for k in (0..M).rev() {
        let s: f64 = (k + 1..M).map(|c| a[(k, c)] * x[c]).sum();
        x[k] = (x[k] - s) / a[(k, k)];
    }
    x.as_slice().iter().all(|v| v.is_finite()).then_some(x)
}

/// One linear-quadratic problem: `xdot = A x + B u`, cost `x^T Q x + r u^T u`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Care<const N: usize, const U: usize> {
    pub a: SMatrix<f64, N, N>,
    pub b: SMatrix<f64, N, U>,
    pub q: SMatrix<f64, N, N>,
    pub r: f64,
}

/// The closed loop of one Newton step: its Schur form and the sensitivity of its Lyapunov operator.
#[derive(Debug, Clone, Copy)]
pub struct NewtonStep<const N: usize> {
    /// The solution of the Lyapunov equation of `A - B K`: the next `P`.
    pub p: SMatrix<f64, N, N>,
    /// `A - B K` in real Schur form.
    pub closed_loop: RealSchur<N>,
    /// `||L^-1(I)||_F`, `L(X) = (A - B K)^T X + X (A - B K)`: how far a residual puts `P` from the
    /// solution. `-L^-1` is a positive map, so its norm is attained at the identity. `None`
    /// when the step was asked not to measure it (one more triangular solve).
    pub sensitivity: Option<f64>,
}

impl<const N: usize, const U: usize> Care<N, U> {
    /// Optimal gain `K = R^-1 B^T P`.
    pub fn gain(&self, p: &SMatrix<f64, N, N>) -> SMatrix<f64, U, N> {
        self.b.transpose() * p / self.r
    }

    /// `A^T P + P A - P B R^-1 B^T P + Q`.
    pub fn residual(&self, p: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
        let ap = self.a.transpose() * p;
        let pb = p * self.b;
        ap + ap.transpose() - pb * pb.transpose() / self.r + self.q
    }

    /// The feedforward of a drift `c` in `xdot = A x + B u + c`: `u_ff = R^-1 B^T (A - B K)^-T P c`,
    /// with `P` the Riccati solution and `K` its gain. It comes from the value function
    /// `x^T P x + 2 s^T x` of the affine problem: stationarity in `x` gives
    /// `(A - B K)^T s + P c = 0`, and `u = -R^-1 B^T (P x + s) = -K x + u_ff`. Optimal for a
    /// constant `c`; for a slowly varying one it is the quasi-static answer. `None` if
    /// `A - B K` is singular.
    pub fn disturbance_feedforward(&self, p: &SMatrix<f64, N, N>, k: &SMatrix<f64, U, N>, c: &SVector<f64, N>) -> Option<SVector<f64, U>> {
        let s = solve_linear(&(self.a - self.b * k).transpose(), &(p * c))?;
        Some(self.b.transpose() * s / self.r)
    }

    /// One Newton-Kleinman step from the gain `k`: the `P` of the Lyapunov equation
    /// `(A - B K)^T P + P (A - B K) + Q + K^T R K = 0`, solved by `S`, and `S`'s operator of
    /// the closed loop (for more right-hand sides). `None` when `S` cannot factor the closed
    /// loop (for [`SchurLyapunov`]: it is not stable) or the solution is not finite.
    pub fn newton_step_over<S: LyapunovOperator<N>>(&self, k: &SMatrix<f64, U, N>) -> Option<(SMatrix<f64, N, N>, S)> {
        let closed = self.a - self.b * k;
        let operator = S::factor(&closed)?;
        let m = self.q + k.transpose() * k * self.r;
        let next = operator.solve(&m)?;
        Some((next, operator))
    }

    /// One Newton-Kleinman step from `p` by Bartels-Stewart, measuring the sensitivity if
    /// `measure`: `None` if `A - B K(p)` is not stable or its Schur form does not converge.
    pub fn newton_step(&self, p: &SMatrix<f64, N, N>, measure: bool) -> Option<NewtonStep<N>> {
        let k = self.gain(p);
        let (next, operator) = self.newton_step_over::<SchurLyapunov<N>>(&k)?;
        let schur = operator.schur;
        let sensitivity = if measure { Some(solve_quasi_triangular(&schur.t, &SMatrix::identity())?.norm()) } else { None };
        Some(NewtonStep { p: next, closed_loop: schur, sensitivity })
    }

    /// Cold solve by Newton-Kleinman from the stabilizing gain `k0`, each step's Lyapunov
    /// equation solved by `S`, to convergence (a relative change below 1e-14, or below 1e-10
    /// and no longer shrinking: rounding noise). Returns `P` and the iterations used.
    pub fn solve_from_gain<S: LyapunovOperator<N>>(&self, k0: &SMatrix<f64, U, N>) -> Result<(SMatrix<f64, N, N>, usize)> {
        self.solve_from_gain_to::<S>(k0, 1e-14)
    }

    /// [`Care::solve_from_gain`] stopped at a relative change below `converged` (or below
    /// 1e-10 and no longer shrinking), for a caller that polishes with a Newton step of its
    /// own: from a change `c` the next step's error is of the order of `c^2` (quadratic
    /// convergence), so such a step from a change of 1e-6 lands at rounding.
    pub fn solve_from_gain_to<S: LyapunovOperator<N>>(&self, k0: &SMatrix<f64, U, N>, converged: f64) -> Result<(SMatrix<f64, N, N>, usize)> {
        self.newton_kleinman(k0, converged, |k| self.newton_step_over::<S>(k).map(|(p, _)| p))
    }

    /// [`Care::solve_from_gain_to`] with each step's Lyapunov equation solved by
    /// Bartels-Stewart in `workspace`, factored again in place at each closed loop (which its
    /// Schur form must show stable, as [`SchurLyapunov`]'s does), on the prepared solver's
    /// fixed-size kernels: for one right-hand side per closed loop, without the solver moved
    /// by value from each step. The LQR regulator's cold solve off the planar base (whose
    /// recorded runs, and the coupled law's, pin [`SchurLyapunov`]'s bits).
    pub fn solve_from_gain_in(&self, k0: &SMatrix<f64, U, N>, converged: f64, workspace: &mut PreparedSchurLyapunov<N>) -> Result<(SMatrix<f64, N, N>, usize)> {
        self.newton_kleinman(k0, converged, |k| {
            let closed = self.a - self.b * k;
            // NaN fails too.
            if !(workspace.refactor_closed_loop(&closed) && workspace.spectral_abscissa() < 0.0) {
                return None;
            }
            workspace.solve(&(self.q + k.transpose() * k * self.r))
        })
    }

    /// Newton-Kleinman from `k0` with `step` taking a gain to the next `P` (`None` when its
    /// closed loop is not stable or the solve fails), to a relative change below `converged`
    /// (or below 1e-10 and no longer shrinking).
    fn newton_kleinman(&self, k0: &SMatrix<f64, U, N>, converged: f64, mut step: impl FnMut(&SMatrix<f64, U, N>) -> Option<SMatrix<f64, N, N>>) -> Result<(SMatrix<f64, N, N>, usize)> {
        let mut k = *k0;
        let mut p = SMatrix::<f64, N, N>::zeros();
        let mut last_change = f64::INFINITY;
        for iteration in 1..=100 {
            let next = step(&k).ok_or_else(|| Error::Riccati { reason: "closed loop lost stability during Newton-Kleinman".into() })?;
            let change = (next - p).norm() / next.norm();
            p = next;
            k = self.gain(&p);
            // Quadratic convergence: once the change is small and stops shrinking, it is rounding
            // noise (which can sit above 1e-14 for a badly scaled H_b) and P is converged.
            if change < converged || (change < 1e-10 && change >= last_change) {
                return Ok((p, iteration));
            }
            last_change = change;
        }
        Err(Error::Riccati { reason: "Newton-Kleinman did not converge in 100 iterations".into() })
    }

    /// The stabilizing solution from the sign function of the Hamiltonian
    /// `Z = [[A, -B B^T / r], [-Q, -A^T]]` (determinant-scaled Newton iteration on `Z`, of
    /// size `N2 = 2 N`), `(sign Z + I) [I; P] = 0` in least squares, then Newton-Kleinman to
    /// full accuracy. Returns the last Newton step.
    pub fn solve_cold<const N2: usize>(&self) -> Result<NewtonStep<N>> {
        assert_eq!(N2, 2 * N, "the Hamiltonian is 2N x 2N");
        let fail = |reason: &str| Error::Riccati { reason: format!("cold solve by the sign function: {reason}") };
        let mut z = SMatrix::<f64, N2, N2>::zeros();
        let g = self.b * self.b.transpose() / self.r;
        z.fixed_view_mut::<N, N>(0, 0).copy_from(&self.a);
        z.fixed_view_mut::<N, N>(0, N).copy_from(&(-g));
        z.fixed_view_mut::<N, N>(N, 0).copy_from(&(-self.q));
        z.fixed_view_mut::<N, N>(N, N).copy_from(&(-self.a.transpose()));
        let mut last_change = f64::INFINITY;
        let mut converged = false;
        for _ in 0..100 {
            let (inverse, log_det) = invert(&z).ok_or_else(|| fail("the Hamiltonian has eigenvalues on the imaginary axis (not stabilizable or not detectable)"))?;
            let c = (log_det / N2 as f64).exp();
            let next = (z / c + inverse * c) * 0.5;
            let change = (next - z).norm() / next.norm();
            z = next;
            if !change.is_finite() {
                return Err(fail("the sign iteration diverged"));
            }
            if change < 1e-13 || (change < 1e-9 && change >= last_change) {
                converged = true;
                break;
            }
            last_change = change;
        }
        if !converged {
            return Err(fail("the sign iteration did not converge in 100 steps"));
        }
        // [S12; S22 + I] P = -[S11 + I; S21], by its normal equations (Newton below restores full accuracy).
        let s11 = z.fixed_view::<N, N>(0, 0) + SMatrix::<f64, N, N>::identity();
        let s12 = z.fixed_view::<N, N>(0, N).into_owned();
        let s21 = z.fixed_view::<N, N>(N, 0).into_owned();
        let s22 = z.fixed_view::<N, N>(N, N) + SMatrix::<f64, N, N>::identity();
        let normal = s12.transpose() * s12 + s22.transpose() * s22;
        let rhs = -(s12.transpose() * s11 + s22.transpose() * s21);
        let p = normal.cholesky().ok_or_else(|| fail("the sign function's invariant subspace is singular"))?.solve(&rhs);
        let mut p = (p + p.transpose()) * 0.5;
        let mut last_change = f64::INFINITY;
        for _ in 0..50 {
            let step = self.newton_step(&p, true).ok_or_else(|| fail("the closed loop of the sign-function solution is not stable"))?;
            let change = (step.p - p).norm() / step.p.norm();
            p = step.p;
            // Quadratic convergence: a small change that stops shrinking is rounding noise, which
            // sits near 1e-9 when P spans many decades (a weakly controllable base mode).
            if change < 1e-14 || (change < 1e-7 && change >= last_change) {
                return Ok(step);
            }
            last_change = change;
        }
        Err(fail("Newton-Kleinman did not converge in 50 steps after the sign function"))
    }
}

/// The base's problem (paper eqs 30-38): `M = U` base coordinates, `N = 2 M` states
/// `x_b = (q_b, qd_b)`, the base reaction as input.
impl<const N: usize, const U: usize> Care<N, U> {
    /// Compile-time check that the problem has the base's shape.
    const BASE_SIZES: () = assert!(N == 2 * U, "the base's problem has N = 2 M states for M inputs");

    /// `A = [[0, I], [-H^-1 K, -H^-1 D]]`, `B = [0; -H^-1]`, `Q = blockdiag(K, H)`, `R = w I`
    /// (eqs 31-34), for the base's mass matrix `h_b`, stiffness and damping; `None` unless
    /// `h_b` is positive definite.
    pub fn base(h_b: &SMatrix<f64, U, U>, stiffness: &SMatrix<f64, U, U>, damping: &SMatrix<f64, U, U>, w: f64) -> Option<Self> {
        let () = Self::BASE_SIZES;
        let h_inv = h_b.cholesky()?.inverse();
        let mut a = SMatrix::<f64, N, N>::zeros();
        a.fixed_view_mut::<U, U>(0, U).copy_from(&SMatrix::<f64, U, U>::identity());
        a.fixed_view_mut::<U, U>(U, 0).copy_from(&(-h_inv * stiffness));
        a.fixed_view_mut::<U, U>(U, U).copy_from(&(-h_inv * damping));
        let mut b = SMatrix::<f64, N, U>::zeros();
        b.fixed_view_mut::<U, U>(U, 0).copy_from(&(-h_inv));
        let mut q = SMatrix::<f64, N, N>::zeros();
        q.fixed_view_mut::<U, U>(0, 0).copy_from(stiffness);
        q.fixed_view_mut::<U, U>(U, U).copy_from(h_b);
        Some(Care { a, b, q, r: w })
    }

    /// A stabilizing gain of the base for any configuration: pure damping `u = g qd_b`, `g > 0`.
    pub fn damping_gain(&self, g: f64) -> SMatrix<f64, U, N> {
        let () = Self::BASE_SIZES;
        let mut k = SMatrix::<f64, U, N>::zeros();
        k.fixed_view_mut::<U, U>(0, U).copy_from(&(-SMatrix::<f64, U, U>::identity() * g));
        k
    }

    /// The damping gain on the scale of the optimum (`sqrt(K H)` per axis, from `Q`'s
    /// blocks), which keeps the Newton-Kleinman iterations from it few (any `g > 0` stabilizes).
    pub fn base_damping_gain(&self) -> SMatrix<f64, U, N> {
        let () = Self::BASE_SIZES;
        let g = (self.q.fixed_view::<U, U>(0, 0).trace() * self.q.fixed_view::<U, U>(U, U).trace()).sqrt().max(1e-12);
        self.damping_gain(g)
    }

    /// A stabilizing gain of the base near the optimum, for the base's damping `damping`: the
    /// LQR's closed form were `H`, `K` and `D` to commute. A scalar base `h qdd + d qd + k q = -u`
    /// has the optimal `u = k_p q + k_d qd` with `k + k_p = sqrt(k^2 + k / w)` and
    /// `d + k_d = sqrt(d^2 + h / w + 2 h k_p)`; here those are symmetric matrix square roots,
    /// `K + K_p = (K^2 + K / w)^(1/2)` and `D + K_d = (D^T D + H / w + H K_p + K_p H)^(1/2)`.
    /// Whatever `H` is, that feedback adds to the base a symmetric positive definite stiffness
    /// and damping, so that the closed loop's energy `(qd^T H qd + q^T (K + K_p) q) / 2` decays
    /// and the gain stabilizes. On spatial7's base Newton-Kleinman from it takes 5 steps to a
    /// change of 1e-6 and 10 to rounding, against 13 from [`Care::base_damping_gain`] (the
    /// linear phase from the overdamped start: its `g` is tens of times the optimal rate gain). It
    /// is the optimal gain where `H`, `K` and `D` commute. `None` when a square root's
    /// argument is not positive definite (the damping gain then serves).
    pub fn base_closed_form_gain(&self, damping: &SMatrix<f64, U, U>) -> Option<SMatrix<f64, U, N>> {
        let () = Self::BASE_SIZES;
        let stiffness = self.q.fixed_view::<U, U>(0, 0).into_owned();
        let h = self.q.fixed_view::<U, U>(U, U).into_owned();
        let w = self.r;
        let kp = spd_sqrt(&(stiffness * stiffness + stiffness / w))? - stiffness;
        let kd = spd_sqrt(&(damping.transpose() * damping + h / w + h * kp + kp * h))? - damping;
        let mut k = SMatrix::<f64, U, N>::zeros();
        k.fixed_view_mut::<U, U>(0, 0).copy_from(&(-kp));
        k.fixed_view_mut::<U, U>(0, U).copy_from(&(-kd));
        k.as_slice().iter().all(|v| v.is_finite()).then_some(k)
    }
}

/// The symmetric positive definite square root of the symmetric part of `m`; `None` unless
/// `m` is positive definite (and finite).
fn spd_sqrt<const M: usize>(m: &SMatrix<f64, M, M>) -> Option<SMatrix<f64, M, M>> {
    let (values, vectors) = crate::linalg::eigen::symmetric_eigen(&((m + m.transpose()) * 0.5));
    let positive = values.iter().all(|&v| v.is_finite() && v > 0.0);
    positive.then(|| vectors * SMatrix::<f64, M, M>::from_diagonal(&values.map(f64::sqrt)) * vectors.transpose())
}

/// The planar base's problem: 6 states, 3 inputs.
pub type BaseCare3 = Care<6, 3>;
/// The spatial base's problem: 12 states, 6 inputs.
pub type BaseCare6 = Care<12, 6>;

/// Safety factor between the estimated error and the promised tolerance.
const ESTIMATE_MARGIN: f64 = 10.0;

/// Newton steps between measurements of the sensitivity (each costs a triangular Lyapunov
/// solve, a third of the step's own); the test along the coupled scenario checks the
/// accuracy this keeps.
pub const SENSITIVITY_INTERVAL: u64 = 8;

/// A Riccati solution kept up to date as its problem drifts along a run.
#[derive(Debug, Clone, Copy)]
pub struct CareTracker<const N: usize> {
    p: SMatrix<f64, N, N>,
    /// `P` before the last update, for the extrapolated warm start.
    previous: SMatrix<f64, N, N>,
    /// `||L^-1(I)||_F` of a recent Newton step's closed loop, measured every
    /// [`SENSITIVITY_INTERVAL`] steps: it drifts with the loop far slower than `P` does.
    sensitivity: f64,
    /// Newton steps since the sensitivity was measured.
    unmeasured_steps: u64,
    /// Largest real part of the closed-loop eigenvalues at the last Newton step.
    spectral_abscissa: f64,
    tolerance: f64,
    pub stats: RiccatiStats,
}

impl<const N: usize> CareTracker<N> {
    /// Solves `care` cold; `tolerance` is the relative accuracy (Frobenius) kept at every update.
    pub fn new<const U: usize, const N2: usize>(care: &Care<N, U>, tolerance: f64) -> Result<Self> {
        let mut tracker = CareTracker { p: SMatrix::zeros(), previous: SMatrix::zeros(), sensitivity: f64::INFINITY, unmeasured_steps: 0, spectral_abscissa: 0.0, tolerance, stats: RiccatiStats::default() };
        tracker.cold_solve::<U, N2>(care)?;
        Ok(tracker)
    }

    fn accept(&mut self, step: &NewtonStep<N>) {
        self.p = step.p;
        match step.sensitivity {
            Some(s) => {
                self.sensitivity = s;
                self.unmeasured_steps = 0;
            }
            None => self.unmeasured_steps += 1,
        }
        self.spectral_abscissa = step.closed_loop.spectral_abscissa();
    }

    fn due_for_measurement(&self) -> bool {
        self.unmeasured_steps + 1 >= SENSITIVITY_INTERVAL
    }

    fn cold_solve<const U: usize, const N2: usize>(&mut self, care: &Care<N, U>) -> Result<()> {
        let step = care.solve_cold::<N2>()?;
        self.accept(&step);
        self.previous = self.p;
        self.stats.cold_solves += 1;
        Ok(())
    }

    /// Brings `P` to the solution of `care` within the tolerance: reuse when the residual
    /// proves it close enough (`||P - P*|| <~ ||L^-1|| ||residual||`), else warm Newton steps,
    /// else a cold solve. The warm start is `P + extrapolation (P - P_previous)`, the drift of
    /// the last update continued (`extrapolation` = this update's time step over the last one;
    /// 0 starts from `P`): a smooth drift then leaves one Newton step an error of the order of
    /// the drift's second difference squared.
    pub fn update<const U: usize, const N2: usize>(&mut self, care: &Care<N, U>, extrapolation: f64) -> Result<()> {
        let target = self.tolerance / ESTIMATE_MARGIN;
        let current = self.p;
        let accurate = |p: &SMatrix<f64, N, N>, sensitivity: f64| sensitivity * care.residual(p).norm() <= target * p.norm();
        if accurate(&current, self.sensitivity) {
            self.stats.predictions += 1;
            self.previous = current;
            return Ok(());
        }
        let predicted = current + (current - self.previous) * extrapolation;
        let mut start = predicted;
        for attempt in 0..8 {
            let measure = self.due_for_measurement();
            let step = match care.newton_step(&start, measure) {
                Some(step) => step,
                // The prediction overshot into a gain that does not stabilize: start from P instead.
                None if attempt == 0 && extrapolation != 0.0 => match care.newton_step(&current, measure) {
                    Some(step) => step,
                    None => break,
                },
                None => break,
            };
            self.stats.warm_iterations += 1;
            self.accept(&step);
            start = step.p;
            if accurate(&self.p, self.sensitivity) {
                self.previous = current;
                return Ok(());
            }
        }
        self.previous = current;
        self.cold_solve::<U, N2>(care)
    }

    pub fn solution(&self) -> &SMatrix<f64, N, N> {
        &self.p
    }

    /// Largest real part of the eigenvalues of `A - B K` at the last Newton step, 1/s.
    pub fn spectral_abscissa(&self) -> f64 {
        self.spectral_abscissa
    }

    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        out.put_all(self.p.as_slice());
        out.put_all(self.previous.as_slice());
        out.put_all(&[self.sensitivity, self.spectral_abscissa, self.tolerance]);
        out.put_u64(self.unmeasured_steps);
        out.put_u64(self.stats.cold_solves);
        out.put_u64(self.stats.warm_iterations);
        out.put_u64(self.stats.predictions);
    }

    pub fn import_plain(input: &mut crate::state_io::PlainSource) -> Result<Self> {
        let mut p = SMatrix::<f64, N, N>::zeros();
        input.take_into(p.as_mut_slice())?;
        let mut previous = SMatrix::<f64, N, N>::zeros();
        input.take_into(previous.as_mut_slice())?;
        let (sensitivity, spectral_abscissa, tolerance) = (input.take()?, input.take()?, input.take()?);
        let unmeasured_steps = input.take_u64()?;
        let stats = RiccatiStats { cold_solves: input.take_u64()?, warm_iterations: input.take_u64()?, predictions: input.take_u64()?, ..RiccatiStats::default() };
        Ok(CareTracker { p, previous, sensitivity, unmeasured_steps, spectral_abscissa, tolerance, stats })
    }
}
