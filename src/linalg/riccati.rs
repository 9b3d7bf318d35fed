//! Continuous algebraic Riccati equation for the base regulator (paper eqs 30-38).
//!
//! Method: Newton-Kleinman. Each iteration solves one Lyapunov equation for the closed
//! loop `A - B K`; it converges quadratically from any stabilizing gain, and the base
//! always has one in closed form (pure damping, `u = g qd_b`), so no Schur or sign-function
//! machinery is needed for a cold start. Along a simulation [`BaseRegulator`] predicts the
//! solution from a Taylor expansion in `H_b` and proves each prediction from its residual
//! (see `regulator.rs`), iterating only when the proof fails.
//!
//! The 6x6 Lyapunov equation of the base's closed loops `[[0, I], [X, Y]]` is solved through
//! 15 unknowns, any other through its 21 unknowns `P_ij, i <= j`, by a fixed-size LU on the
//! stack: for this size that beats Bartels-Stewart, which needs a real Schur form.

use nalgebra::SMatrix;

type Matrix3 = nalgebra::Matrix3<f64>;

use crate::error::{Error, Result};

mod regulator;
pub use regulator::{BaseRegulator, RiccatiStats};

pub type Matrix6 = SMatrix<f64, 6, 6>;
pub type Matrix6x3 = SMatrix<f64, 6, 3>;
pub type Matrix3x6 = SMatrix<f64, 3, 6>;

/// Unknowns of a symmetric 6x6 matrix.
pub(crate) const SYM: usize = 21;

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
pub(crate) const PACKING: ([(usize, usize); SYM], [[usize; 6]; 6]) = packing();

/// Solves `Ac^T X + X Ac + M = 0` for symmetric `X`; `None` when `Ac` has eigenvalues
/// `a + b = 0` (the operator is singular, e.g. `Ac` not stable).
pub fn solve_lyapunov(ac: &Matrix6, m: &Matrix6) -> Option<Matrix6> {
    let top_is_integrator = (0..3).all(|r| (0..6).all(|c| ac[(r, c)] == if c == r + 3 { 1.0 } else { 0.0 }));
    if top_is_integrator {
        let x = ac.fixed_view::<3, 3>(3, 0).into_owned();
        let y = ac.fixed_view::<3, 3>(3, 3).into_owned();
        return SecondOrderLyapunov::new(&x, &y)?.solve(m);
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
    LuFactors::new(op)?.solve(&mut x);
    let mut out = Matrix6::zeros();
    for (n, &(i, j)) in pairs.iter().enumerate() {
        out[(i, j)] = x[n];
        out[(j, i)] = x[n];
    }
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Unknowns of [`SecondOrderLyapunov`]: `P12` (9) and `P22` packed over `a <= b` (6).
const SECOND_ORDER_UNKNOWNS: usize = 15;

/// The Lyapunov operator of the base's closed loop `Ac = [[0, I], [X, Y]]` (any gain keeps the
/// top block row, because `B`'s is zero), factored once so that many right-hand sides cost
/// only a back-substitution each (the LQR regulator solves eight per factorization).
///
/// With `P = [[P11, P12], [P12^T, P22]]` the blocks of `Ac^T P + P Ac + M = 0` read
/// `X^T P12^T + P12 X + M11 = 0`, `P12 + P12^T + Y^T P22 + P22 Y + M22 = 0` and
/// `P11 = -(X^T P22 + P12 Y + M12)`, which must be symmetric. That leaves 15 unknowns (`P12`,
/// `P22`) instead of 21: the elimination costs a third.
#[derive(Debug, Clone, Copy)]
pub struct SecondOrderLyapunov {
    lu: LuFactors<SECOND_ORDER_UNKNOWNS>,
    x: Matrix3,
    y: Matrix3,
}

impl SecondOrderLyapunov {
    const fn p22(a: usize, b: usize) -> usize {
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        9 + [[0, 1, 2], [1, 3, 4], [2, 4, 5]][a][b]
    }

    const fn p12(a: usize, b: usize) -> usize {
        3 * a + b
    }

    /// Factors the operator of `[[0, I], [x, y]]`; `None` when it is singular.
    pub fn new(x: &Matrix3, y: &Matrix3) -> Option<Self> {
        let (p12, p22) = (Self::p12, Self::p22);
        let mut op = [[0.0; SECOND_ORDER_UNKNOWNS]; SECOND_ORDER_UNKNOWNS];
        let mut row = 0;
        for a in 0..3 {
            for b in a..3 {
                // (1,1) block.
                for c in 0..3 {
                    op[row][p12(b, c)] += x[(c, a)];
                    op[row][p12(a, c)] += x[(c, b)];
                }
                // (2,2) block.
                let r2 = row + 6;
                op[r2][p12(a, b)] += 1.0;
                op[r2][p12(b, a)] += 1.0;
                for c in 0..3 {
                    op[r2][p22(c, b)] += y[(c, a)];
                    op[r2][p22(a, c)] += y[(c, b)];
                }
                row += 1;
            }
        }
        // Symmetry of P11: the antisymmetric part of X^T P22 + P12 Y + M12 vanishes.
        let mut r3 = 12;
        for a in 0..3 {
            for b in a + 1..3 {
                for c in 0..3 {
                    op[r3][p22(c, b)] += x[(c, a)];
                    op[r3][p12(a, c)] += y[(c, b)];
                    op[r3][p22(c, a)] -= x[(c, b)];
                    op[r3][p12(b, c)] -= y[(c, a)];
                }
                r3 += 1;
            }
        }
        Some(SecondOrderLyapunov { lu: LuFactors::new(op)?, x: *x, y: *y })
    }

    /// The symmetric `P` with `Ac^T P + P Ac + m = 0`; `None` if it is not finite.
    pub fn solve(&self, m: &Matrix6) -> Option<Matrix6> {
        let (p12, p22) = (Self::p12, Self::p22);
        let mut rhs = [0.0; SECOND_ORDER_UNKNOWNS];
        let mut row = 0;
        for a in 0..3 {
            for b in a..3 {
                rhs[row] = -m[(a, b)];
                rhs[row + 6] = -m[(3 + a, 3 + b)];
                row += 1;
            }
        }
        let mut r3 = 12;
        for a in 0..3 {
            for b in a + 1..3 {
                rhs[r3] = -(m[(a, 3 + b)] - m[(b, 3 + a)]);
                r3 += 1;
            }
        }
        self.lu.solve(&mut rhs);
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
        let e = -(self.x.transpose() * p22m + p12m * self.y + m.fixed_view::<3, 3>(0, 3));
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&((e + e.transpose()) * 0.5));
        out.iter().all(|v| v.is_finite()).then_some(out)
    }
}

/// `P A = L U` by Gaussian elimination with partial pivoting, for many right-hand sides.
/// Row-major on the stack: nalgebra's generic LU spent most of the LQR step's time on copies
/// and permutation bookkeeping at this size (profiled).
#[derive(Debug, Clone, Copy)]
struct LuFactors<const N: usize> {
    /// `U` on and above the diagonal, the multipliers of `L` below it (rows in pivoted order).
    lu: [[f64; N]; N],
    /// Row exchanged with row `k` at step `k`.
    pivots: [usize; N],
}

impl<const N: usize> LuFactors<N> {
    /// `None` when a pivot vanishes (or is NaN).
    fn new(mut a: [[f64; N]; N]) -> Option<Self> {
        let mut pivots = [0; N];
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
                return None;
            }
            pivots[k] = pivot_row;
            a.swap(k, pivot_row);
            let (done, rest) = a.split_at_mut(k + 1);
            let pivot = &done[k];
            for row in rest.iter_mut() {
                let factor = row[k] / pivot[k];
                row[k] = factor;
                if factor != 0.0 {
                    for (r, p) in row[k + 1..].iter_mut().zip(&pivot[k + 1..]) {
                        *r -= factor * p;
                    }
                }
            }
        }
        Some(LuFactors { lu: a, pivots })
    }

    /// Overwrites `b` with `A^-1 b`.
    fn solve(&self, b: &mut [f64; N]) {
        for (k, &p) in self.pivots.iter().enumerate() {
            b.swap(k, p);
        }
        for k in 0..N {
            let (done, rest) = b.split_at_mut(k + 1);
            let bk = done[k];
            for (bi, row) in rest.iter_mut().zip(&self.lu[k + 1..]) {
                *bi -= row[k] * bk;
            }
        }
        for k in (0..N).rev() {
            let row = &self.lu[k];
            let sum = b[k] - row[k + 1..].iter().zip(&b[k + 1..]).map(|(a, x)| a * x).sum::<f64>();
            b[k] = sum / row[k];
        }
    }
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
