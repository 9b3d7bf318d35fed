//! Continuous algebraic Riccati equation for the base regulator (paper eqs 30-38).
//!
//! Method: Newton-Kleinman. Each iteration solves one Lyapunov equation for the closed
//! loop `A - B K`; it converges quadratically from any stabilizing gain, and the base
//! always has one in closed form (pure damping, `u = g qd_b`), so no Schur or sign-function
//! machinery is needed for a cold start. Along a simulation `H_b` drifts slowly, so the
//! previous solution is an excellent warm start: one iteration usually brings the error
//! from ~1e-5 to far below 1e-10. Because the error of a near-solution is `L^-1(residual)`
//! (L the closed-loop Lyapunov operator), the residual at the new `H_b`, scaled by a
//! measured norm of `L^-1`, tells when no iteration is needed at all.
//!
//! The 6x6 Lyapunov equation is solved through its 21 unknowns `P_ij, i <= j`, a fixed-size
//! LU on the stack: for this size that beats Bartels-Stewart, which needs a real Schur form.

use nalgebra::{SMatrix, Vector3};

type Matrix3 = nalgebra::Matrix3<f64>;

use crate::error::{Error, Result};

pub type Matrix6 = SMatrix<f64, 6, 6>;
pub type Matrix6x3 = SMatrix<f64, 6, 3>;
pub type Matrix3x6 = SMatrix<f64, 3, 6>;

const SYM: usize = 21;

/// `(i, j)` with `i <= j` for each packed unknown, and the packed index of any `(i, j)`.
const fn packing() -> ([(usize, usize); SYM], [[usize; 6]; 6]) {
    let mut pairs = [(0, 0); SYM];
    let mut index = [[0; 6]; 6];
    let mut n = 0;
    let mut i = 0;
    while i < 6 {
        let mut j = i;
        while j < 6 {
            pairs[n] = (i, j);
            index[i][j] = n;
            index[j][i] = n;
            n += 1;
            j += 1;
        }
        i += 1;
    }
    (pairs, index)
}
const PACKING: ([(usize, usize); SYM], [[usize; 6]; 6]) = packing();

/// Solves `Ac^T X + X Ac + M = 0` for symmetric `X`; `None` when `Ac` has eigenvalues
/// `a + b = 0` (the operator is singular, e.g. `Ac` not stable).
pub fn solve_lyapunov(ac: &Matrix6, m: &Matrix6) -> Option<Matrix6> {
    let top_is_integrator = (0..3).all(|r| (0..6).all(|c| ac[(r, c)] == if c == r + 3 { 1.0 } else { 0.0 }));
    if top_is_integrator {
        return solve_lyapunov_second_order(ac, m);
    }
    let (pairs, index) = &PACKING;
    let mut op = [[0.0; SYM]; SYM];
    let mut x = [0.0; SYM];
    for (row, &(i, j)) in pairs.iter().enumerate() {
        for k in 0..6 {
            op[row][index[k][j]] += ac[(k, i)];
            op[row][index[i][k]] += ac[(k, j)];
        }
        x[row] = -m[(i, j)];
    }
    if !solve_in_place(&mut op, &mut x) {
        return None;
    }
    let mut out = Matrix6::zeros();
    for (n, &(i, j)) in pairs.iter().enumerate() {
        out[(i, j)] = x[n];
        out[(j, i)] = x[n];
    }
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// [`solve_lyapunov`] for the base's closed loop `Ac = [[0, I], [X, Y]]` (any gain keeps the
/// top block row, because `B`'s is zero). With `P = [[P11, P12], [P12^T, P22]]` the blocks read
/// `X^T P12^T + P12 X + M11 = 0`, `P12 + P12^T + Y^T P22 + P22 Y + M22 = 0` and
/// `P11 = -(X^T P22 + P12 Y + M12)`, which must be symmetric. That leaves 15 unknowns (`P12`,
/// `P22`) instead of 21: the elimination, the LQR step's hot spot, costs a third.
fn solve_lyapunov_second_order(ac: &Matrix6, m: &Matrix6) -> Option<Matrix6> {
    const N: usize = 15;
    // Unknowns: P12[a][b] at 3a + b, then P22 packed over a <= b.
    const fn p22(a: usize, b: usize) -> usize {
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        9 + [[0, 1, 2], [1, 3, 4], [2, 4, 5]][a][b]
    }
    const fn p12(a: usize, b: usize) -> usize {
        3 * a + b
    }
    let x = |r: usize, c: usize| ac[(3 + r, c)];
    let y = |r: usize, c: usize| ac[(3 + r, 3 + c)];
    let mut op = [[0.0; N]; N];
    let mut rhs = [0.0; N];
    let mut row = 0;
    for a in 0..3 {
        for b in a..3 {
            // (1,1) block.
            for c in 0..3 {
                op[row][p12(b, c)] += x(c, a);
                op[row][p12(a, c)] += x(c, b);
            }
            rhs[row] = -m[(a, b)];
            // (2,2) block.
            let r2 = row + 6;
            op[r2][p12(a, b)] += 1.0;
            op[r2][p12(b, a)] += 1.0;
            for c in 0..3 {
                op[r2][p22(c, b)] += y(c, a);
                op[r2][p22(a, c)] += y(c, b);
            }
            rhs[r2] = -m[(3 + a, 3 + b)];
            row += 1;
        }
    }
    // Symmetry of P11: the antisymmetric part of X^T P22 + P12 Y + M12 vanishes.
    let mut r3 = 12;
    for a in 0..3 {
        for b in a + 1..3 {
            for c in 0..3 {
                op[r3][p22(c, b)] += x(c, a);
                op[r3][p12(a, c)] += y(c, b);
                op[r3][p22(c, a)] -= x(c, b);
                op[r3][p12(b, c)] -= y(c, a);
            }
            rhs[r3] = -(m[(a, 3 + b)] - m[(b, 3 + a)]);
            r3 += 1;
        }
    }
    if !solve_in_place(&mut op, &mut rhs) {
        return None;
    }
    let mut out = Matrix6::zeros();
    for a in 0..3 {
        for b in 0..3 {
            out[(a, 3 + b)] = rhs[p12(a, b)];
            out[(3 + b, a)] = rhs[p12(a, b)];
            out[(3 + a, 3 + b)] = rhs[p22(a, b)];
        }
    }
    let p12m = out.fixed_view::<3, 3>(0, 3).into_owned();
    let p22m = out.fixed_view::<3, 3>(3, 3).into_owned();
    let xm = ac.fixed_view::<3, 3>(3, 0);
    let ym = ac.fixed_view::<3, 3>(3, 3);
    let e = -(xm.transpose() * p22m + p12m * ym + m.fixed_view::<3, 3>(0, 3));
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&((e + e.transpose()) * 0.5));
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Solves `a x = b` by Gaussian elimination with partial pivoting, overwriting both; `false`
/// when a pivot vanishes (or is NaN). Row-major on the stack: nalgebra's generic LU spent
/// most of the LQR step's time on copies and permutation bookkeeping at this size (profiled).
fn solve_in_place<const N: usize>(a: &mut [[f64; N]; N], b: &mut [f64; N]) -> bool {
    for k in 0..N {
        let mut pivot_row = k;
        let mut largest = a[k][k].abs();
        for (i, row) in a.iter().enumerate().skip(k + 1) {
            if row[k].abs() > largest {
                largest = row[k].abs();
                pivot_row = i;
            }
        }
        if largest.is_nan() || largest == 0.0 {
            return false;
        }
        a.swap(k, pivot_row);
        b.swap(k, pivot_row);
        let (done, rest) = a.split_at_mut(k + 1);
        let pivot = &done[k];
        for (offset, row) in rest.iter_mut().enumerate() {
            let factor = row[k] / pivot[k];
            if factor != 0.0 {
                for j in k + 1..N {
                    row[j] -= factor * pivot[j];
                }
                b[k + 1 + offset] -= factor * b[k];
            }
        }
    }
    for k in (0..N).rev() {
        let mut sum = b[k];
        for j in k + 1..N {
            sum -= a[k][j] * b[j];
        }
        b[k] = sum / a[k][k];
    }
    true
}

/// The base's linear model at one configuration: `xdot = A x + B u`, cost `x^T Q x + u^T R u`.
#[derive(Debug, Clone, Copy)]
pub struct BaseSystem {
    pub a: Matrix6,
    pub b: Matrix6x3,
    pub q: Matrix6,
    /// `R = w I`.
    pub w: f64,
    /// `H_b^-1`.
    pub h_inv: Matrix3,
}

impl BaseSystem {
    /// `A = [[0, I], [-H^-1 K, -H^-1 D]]`, `B = [0; -H^-1]`, `Q = blockdiag(K, H)` (eqs 31-34).
    pub fn new(h_b: &Matrix3, stiffness: &Matrix3, damping: &Matrix3, w: f64) -> Option<Self> {
        let h_inv = h_b.cholesky()?.inverse();
        let mut a = Matrix6::zeros();
        a.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
        a.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-h_inv * stiffness));
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-h_inv * damping));
        let mut b = Matrix6x3::zeros();
        b.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-h_inv));
        let mut q = Matrix6::zeros();
        q.fixed_view_mut::<3, 3>(0, 0).copy_from(stiffness);
        q.fixed_view_mut::<3, 3>(3, 3).copy_from(h_b);
        Some(BaseSystem { a, b, q, w, h_inv })
    }

    /// Optimal gain `K = R^-1 B^T P`.
    pub fn gain(&self, p: &Matrix6) -> Matrix3x6 {
        self.b.transpose() * p / self.w
    }

    /// `A^T P + P A - P B R^-1 B^T P + Q`.
    pub fn residual(&self, p: &Matrix6) -> Matrix6 {
        let pb = p * self.b;
        self.a.transpose() * p + p * self.a - pb * pb.transpose() / self.w + self.q
    }

    /// One Newton-Kleinman step from gain `k`: the `P` of the Lyapunov equation of `A - B K`.
    pub fn newton_step(&self, k: &Matrix3x6) -> Option<Matrix6> {
        let ac = self.a - self.b * k;
        let m = self.q + k.transpose() * k * self.w;
        solve_lyapunov(&ac, &m)
    }

    /// A stabilizing gain for any configuration: pure damping `u = g qd_b`.
    pub fn damping_gain(&self, g: f64) -> Matrix3x6 {
        let mut k = Matrix3x6::zeros();
        k.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-Matrix3::identity() * g));
        k
    }
}

fn relative_change(new: &Matrix6, old: &Matrix6) -> f64 {
    (new - old).norm() / new.norm()
}

/// Cold solve by Newton-Kleinman from the damping gain. Returns `P` and the iterations used.
pub fn solve_care(sys: &BaseSystem) -> Result<(Matrix6, usize)> {
    // Any g > 0 stabilizes; one on the scale of the optimum (sqrt(K H) per axis) keeps the
    // iteration count low.
    let g = (sys.q.fixed_view::<3, 3>(0, 0).trace() * sys.q.fixed_view::<3, 3>(3, 3).trace()).sqrt().max(1e-12);
    let mut k = sys.damping_gain(g);
    let mut p = Matrix6::zeros();
    let mut last_change = f64::INFINITY;
    for iteration in 1..=100 {
        let next = sys.newton_step(&k).ok_or_else(|| Error::Riccati { reason: "closed loop lost stability during Newton-Kleinman".into() })?;
        let change = relative_change(&next, &p);
        p = next;
        k = sys.gain(&p);
        // Quadratic convergence: once the change is small and stops shrinking, it is rounding
        // noise (which can sit above 1e-14 for a badly scaled H_b) and P is converged.
        if change < 1e-14 || (change < 1e-10 && change >= last_change) {
            return Ok((p, iteration));
        }
        last_change = change;
    }
    Err(Error::Riccati { reason: "Newton-Kleinman did not converge in 100 iterations".into() })
}

/// How the regulator's `P` was kept up to date: counts over the regulator's life.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RiccatiStats {
    pub cold_solves: u64,
    pub warm_iterations: u64,
    pub reuses: u64,
}

/// The LQR's Riccati solution tracked along a run: re-solved as `H_b` changes.
#[derive(Debug, Clone)]
pub struct BaseRegulator {
    stiffness: Matrix3,
    damping: Matrix3,
    w: f64,
    p: Matrix6,
    sys: BaseSystem,
    /// Measured `||dP|| / ||residual||`: how far a residual puts `P` from the solution.
    sensitivity: f64,
    /// Relative accuracy of `P` guaranteed at every update.
    tolerance: f64,
    pub stats: RiccatiStats,
}

/// Safety factor between the estimated error and the promised tolerance.
const ESTIMATE_MARGIN: f64 = 10.0;

impl BaseRegulator {
    /// Solves cold at `h_b`. `tolerance` is the relative accuracy of `P` kept at every update.
    pub fn new(h_b: &Matrix3, stiffness: &Matrix3, damping: &Matrix3, w: f64, tolerance: f64) -> Result<Self> {
        let sys = BaseSystem::new(h_b, stiffness, damping, w).ok_or_else(|| Error::NotPositiveDefinite { what: "base mass matrix H_b".into() })?;
        let mut reg = BaseRegulator {
            stiffness: *stiffness,
            damping: *damping,
            w,
            p: Matrix6::zeros(),
            sys,
            sensitivity: f64::INFINITY,
            tolerance,
            stats: RiccatiStats::default(),
        };
        reg.cold_solve()?;
        Ok(reg)
    }

    fn cold_solve(&mut self) -> Result<()> {
        let (p, _) = solve_care(&self.sys)?;
        self.p = p;
        self.stats.cold_solves += 1;
        self.measure_sensitivity();
        Ok(())
    }

    /// One extra Newton step from the converged `P` measures `L^-1` along the residual's direction.
    fn measure_sensitivity(&mut self) {
        // Perturb along a direction that H_b drift produces: the residual of P for a slightly scaled H_b.
        let probe = BaseSystem::new(&(self.sys.q.fixed_view::<3, 3>(3, 3) * (1.0 + 1e-4)), &self.stiffness, &self.damping, self.w);
        if let Some(probe) = probe {
            let res = probe.residual(&self.p).norm();
            if let Some(next) = probe.newton_step(&probe.gain(&self.p)) {
                if res > 0.0 {
                    self.sensitivity = (next - self.p).norm() / res;
                }
            }
        }
    }

    /// Brings `P` to the Riccati solution at `h_b` within the tolerance, as cheaply as it can:
    /// reuse when the residual proves it close enough, else warm Newton steps, else a cold solve.
    pub fn update(&mut self, h_b: &Matrix3) -> Result<()> {
        self.sys = BaseSystem::new(h_b, &self.stiffness, &self.damping, self.w).ok_or_else(|| Error::NotPositiveDefinite { what: "base mass matrix H_b".into() })?;
        let target = self.tolerance / ESTIMATE_MARGIN;
        let mut res = self.sys.residual(&self.p).norm();
        if self.sensitivity * res <= target * self.p.norm() {
            self.stats.reuses += 1;
            return Ok(());
        }
        for _ in 0..8 {
            let Some(next) = self.sys.newton_step(&self.sys.gain(&self.p)) else { break };
            self.stats.warm_iterations += 1;
            let step = (next - self.p).norm();
            if res > 0.0 {
                self.sensitivity = step / res;
            }
            self.p = next;
            res = self.sys.residual(&self.p).norm();
            if self.sensitivity * res <= target * self.p.norm() {
                return Ok(());
            }
        }
        self.cold_solve()
    }

    /// The current solution `P`.
    pub fn solution(&self) -> &Matrix6 {
        &self.p
    }

    pub fn system(&self) -> &BaseSystem {
        &self.sys
    }

    /// Desired base reaction `u* = -W^-1 B^T P x_b = W^-1 H_b^-1 (P_21 q_b + P_22 qd_b)` (eq 35).
    pub fn desired_reaction(&self, q_b: &Vector3<f64>, qd_b: &Vector3<f64>) -> Vector3<f64> {
        let p21 = self.p.fixed_view::<3, 3>(3, 0);
        let p22 = self.p.fixed_view::<3, 3>(3, 3);
        self.sys.h_inv * (p21 * q_b + p22 * qd_b) / self.w
    }
}

/// Plain-number export/import of the regulator, for saved simulation states.
impl BaseRegulator {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        out.put_all(self.stiffness.as_slice());
        out.put_all(self.damping.as_slice());
        out.put(self.w);
        out.put_all(self.p.as_slice());
        out.put_all(self.sys.a.as_slice());
        out.put_all(self.sys.b.as_slice());
        out.put_all(self.sys.q.as_slice());
        out.put(self.sys.w);
        out.put_all(self.sys.h_inv.as_slice());
        out.put(self.sensitivity);
        out.put(self.tolerance);
        out.put_u64(self.stats.cold_solves);
        out.put_u64(self.stats.warm_iterations);
        out.put_u64(self.stats.reuses);
    }

    /// Rebuilds a regulator from [`BaseRegulator::export_plain`]'s numbers.
    pub fn import_plain(input: &mut crate::state_io::PlainSource) -> Result<Self> {
        let mut reg = BaseRegulator {
            stiffness: Matrix3::zeros(),
            damping: Matrix3::zeros(),
            w: 0.0,
            p: Matrix6::zeros(),
            sys: BaseSystem { a: Matrix6::zeros(), b: Matrix6x3::zeros(), q: Matrix6::zeros(), w: 0.0, h_inv: Matrix3::zeros() },
            sensitivity: 0.0,
            tolerance: 0.0,
            stats: RiccatiStats::default(),
        };
        input.take_into(reg.stiffness.as_mut_slice())?;
        input.take_into(reg.damping.as_mut_slice())?;
        reg.w = input.take()?;
        input.take_into(reg.p.as_mut_slice())?;
        input.take_into(reg.sys.a.as_mut_slice())?;
        input.take_into(reg.sys.b.as_mut_slice())?;
        input.take_into(reg.sys.q.as_mut_slice())?;
        reg.sys.w = input.take()?;
        input.take_into(reg.sys.h_inv.as_mut_slice())?;
        reg.sensitivity = input.take()?;
        reg.tolerance = input.take()?;
        reg.stats = RiccatiStats { cold_solves: input.take_u64()?, warm_iterations: input.take_u64()?, reuses: input.take_u64()? };
        Ok(reg)
    }
}
