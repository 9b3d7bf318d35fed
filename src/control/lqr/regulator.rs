//! The LQR's Riccati solution kept along a run, proven within its tolerance at every update,
//! for a base of `M` coordinates (`N = 2 M` states, `M` inputs): the planar base's `M = 3`
//! ([`BaseRegulator3`]) and the spatial base's `M = 6` ([`BaseRegulator6`]).
//!
//! `P(H_b)` is smooth, and a run moves `H_b` a little per step (P by about 1e-5 relative per
//! millisecond in the scenario, ten times the tolerance). An *expansion* is made at a
//! Newton-Kleinman step at some `H_b0`: its `P0`, the derivative `dP/dH_b` along the
//! `M (M + 1) / 2` symmetric unit directions of `H_b` (one back-substitution each with the
//! step's factored Lyapunov operator) and the change of that derivative since the previous
//! expansion (the curvature along the path). Each update predicts
//! `P0 + P'[dH] + P''[dH, dH] / 2` for the cost of one small matrix-vector product and
//! accepts it only when the bound below proves it within the tolerance; otherwise a Newton
//! step from the prediction makes a new expansion, and a cold solve is the last resort.
//!
//! The bound (in the manner of Sun's residual bounds for the CARE). For a candidate `P~` with
//! residual `R = A^T P~ + P~ A - P~ G P~ + Q` (`G = B W^-1 B^T`) and closed loop
//! `Ac~ = A - G P~`, the error `E = P~ - P` obeys `R = L~(E) + E G E`, `L~(X) = Ac~^T X + X Ac~`.
//! The regulator holds the factored operator `L0` of some nearby stable closed loop `Ac0`
//! (the *anchor*), with `L~ = L0 + D` and `D(X) = dA^T X + X dA`, `dA = Ac~ - Ac0`, so that
//! `E = L0^-1(R) - L0^-1(D(E) + E G E)`. In one norm on symmetric matrices (below) let
//! `s0 >= ||L0^-1||`, `d >= ||L0^-1 D||` (the *drift*), `g >= ||G||_2` and
//! `b >= ||L0^-1(R)||`. If `d < 1` and `(1 - d)^2 > 4 s0 g b`, the map
//! `X -> L0^-1(R - D(X) - X G X)` takes the ball of radius
//! `rho = 2 b / (1 - d + sqrt((1 - d)^2 - 4 s0 g b))` into itself and contracts it (ratio
//! `d + 2 s0 g rho < 1`, as `||X G Y|| <= g ||X||_2 ||Y||` and `||X||_2 <= ||X||`); its fixed
//! point `E^` solves the CARE at `P~ - E^`, whose closed loop `Ac0 + dA + G E^` joins `Ac0`
//! by a path along which `||L0^-1 (L - L0)|| < 1`, so no eigenvalue crosses the imaginary
//! axis: it is the stabilizing solution, `E = E^` and `||E|| <= rho`.
//!
//! The norm. `L0^-1` is `Phi(Z) = int e^{Ac0^T t} Z e^{Ac0 t} dt`, monotone in `Z`, so in
//! the spectral norm `||Phi|| = ||Phi(I)||_2` exactly, and `Phi(I)` is one more
//! back-substitution (its positive definiteness also proves `Ac0` stable). The planar
//! regulator works in the spectral norm with the crude drift `d = 2 s0 ||dA||_F` and
//! `||E||_F <= sqrt(N) rho`; its recorded runs pin that. Other sizes work in the Frobenius
//! norm, where `s0 = sqrt(||Phi(I)|| ||Phi*(I)||)` and a sharp drift from the adjoint's
//! `Phi*(I)` hold (see [`Operator`]) and `rho` bounds `||E||_F` itself: on spatial7 the
//! errors are nearly of rank one, so `sqrt(N)` was pure loss, and the sharp drift is a
//! twentieth of the crude one, so that an anchor lasts twenty times longer.
//!
//! `b`: `s0 ||R||` always holds but is loose by a factor of hundreds, for the residuals of
//! predictions lie far from `L0^-1`'s worst direction. Tighter, from a *residual reference*:
//! a residual `R_ref` of an earlier candidate with `L0^-1(R_ref)` solved (one
//! back-substitution, its own error bounded through its residual) gives, by linearity and
//! for any `c`, `||L0^-1(R)|| <= |c| ||L0^-1(R_ref)|| + s0 ||R - c R_ref||`; with `c` the
//! projection of `R` on `R_ref`, the second term stays small while the predictions' error
//! keeps its shape, and `b` follows `||L0^-1(R)||` (the error's first-order part) within a
//! few percent: the bound is then about `1 / (1 - d)` times the true error (`sqrt(N)` times
//! that in the spectral norm), against hundreds of times with `s0 ||R||`. A reference is
//! taken when the bound fails, and dropped with its anchor. The computed residual's rounding
//! (`ROUNDING_ALLOWANCE` per unit of its terms' sizes) adds `s0` times its size to `b`; the
//! computed closed loop's rounding enters the sharp drift likewise.
//!
//! The anchor: factored at a Newton step's closed loop, or anew when the drift reaches
//! `MAX_OPERATOR_DRIFT`, then ahead of the candidate along the closed loop's path
//! (`ANCHOR_LEAD`), so that the drift first shrinks and lasts longer before the next
//! factorization.
//!
//! Sizes: stable Rust cannot compute `2 M` or `M (M + 1) / 2` in types, so the regulator
//! takes them as const parameters (`N = 2 M`, `D = M (M + 1) / 2` directions of `H_b`,
//! `S = N (N + 1) / 2` packed entries of `P`), checked at compile time, and its Lyapunov
//! solver as a type ([`SecondOrderOperator`]); the aliases name the two sizes. The index
//! tables (packing, directions, packed index) are computed by const fns for any `M`.
//!
//! The planar regulator's arithmetic and decisions are pinned bit for bit by recorded runs.
//! Other sizes differ in eight places, each for speed at `M = 6` and none weakening what is
//! proven: a cold solve from the closed form gain ([`BaseRegulator::cold`]), the Frobenius
//! proof with the sharp drift (above), Bartels-Stewart on the closed loop's Schur form for
//! the operator ([`BaseRegulator6`]), the prediction's curvature kept along the path in one
//! column instead of one per direction ([`Expansion`]), sums in
//! interleaved partial sums ([`sequential_sums`]), a proof that fails only for the
//! anchor's drift taking an operator refresh before a Newton step
//! ([`BaseRegulator::REFRESH_BEFORE_NEWTON`]), a pair of residual references (the bound
//! through the residual's projection on both, [`ReferencePair`]), and a Newton step that
//! skips the derivatives along directions in which `H_b` did not move ([`Expansion`]'s
//! `solved`).

use nalgebra::{Matrix3, SMatrix, SVector};

use crate::error::{Error, Result};
use crate::linalg::care::{Care, RiccatiStats};
use crate::linalg::lyapunov::{PreparedSchurLyapunov, SecondOrderLyapunov3, SecondOrderOperator};

type Square<const K: usize> = SMatrix<f64, K, K>;

/// Newton steps tried before a cold solve.
const MAX_WARM_ITERATIONS: usize = 8;
/// The relative change at which a cold solve from the closed form gain stops, the refined
/// Newton step that makes the expansion following (see [`BaseRegulator::cold`]).
const COLD_POLISHED_CHANGE: f64 = 1e-3;
/// Largest `2 s0 ||Ac~ - Ac0||` for which a candidate is judged against the factored operator.
const MAX_OPERATOR_DRIFT: f64 = 0.95;
/// How far ahead a refreshed operator is anchored, as a fraction of the closed loop's change
/// since the previous anchor.
const ANCHOR_LEAD: f64 = 0.85;
/// Largest drift of an operator anchored ahead from the closed loop it is made for.
const MAX_LEAD_DRIFT: f64 = 0.9;
/// For the sizes that refresh the operator before a Newton step (see
/// [`BaseRegulator::REFRESH_BEFORE_NEWTON`]): the fraction of the tolerance within which a
/// candidate must prove with a fresh operator (no drift) for a refresh to be tried.
const REFRESH_HOPE: f64 = 0.25;
/// Multiple of the unit roundoff allowed for the rounding of a computed residual (and of the
/// Lyapunov solve behind the operator's inverse norm), per unit of the terms' sizes.
const ROUNDING_ALLOWANCE: f64 = 64.0 * f64::EPSILON;

/// Inverse of a symmetric 3x3 matrix, `None` unless it is positive definite (leading minors).
fn spd_inverse3(h: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let c00 = h[(1, 1)] * h[(2, 2)] - h[(1, 2)] * h[(1, 2)];
    let c01 = h[(0, 2)] * h[(1, 2)] - h[(0, 1)] * h[(2, 2)];
    let c02 = h[(0, 1)] * h[(1, 2)] - h[(0, 2)] * h[(1, 1)];
    let det = h[(0, 0)] * c00 + h[(0, 1)] * c01 + h[(0, 2)] * c02;
    let minor2 = h[(0, 0)] * h[(1, 1)] - h[(0, 1)] * h[(0, 1)];
    if !(h[(0, 0)] > 0.0 && minor2 > 0.0 && det > 0.0) {
        return None;
    }
    let c11 = h[(0, 0)] * h[(2, 2)] - h[(0, 2)] * h[(0, 2)];
    let c12 = h[(0, 1)] * h[(0, 2)] - h[(0, 0)] * h[(1, 2)];
    let inv = Matrix3::new(c00, c01, c02, c01, c11, c12, c02, c12, minor2) / det;
    inv.as_slice().iter().all(|v| v.is_finite()).then_some(inv)
}

/// Inverse of a symmetric `M x M` matrix, `None` unless it is positive definite: by
/// cofactors for `M = 3`, else `L^-T L^-1` from the Cholesky factor `H = L L^T` (on plain
/// arrays: nalgebra's generic decomposition cost a third of the spatial update), exactly
/// symmetric.
#[inline(always)]
fn spd_inverse<const M: usize>(h: &Square<M>) -> Option<Square<M>> {
    if M == 3 {
        let inv = spd_inverse3(&h.fixed_view::<3, 3>(0, 0).into_owned())?;
        return Some(Square::<M>::from_fn(|r, c| inv[(r, c)]));
    }
    // L row by row, lower triangle.
    let mut l = [[0.0; M]; M];
    for j in 0..M {
        let mut d = h[(j, j)];
        for v in &l[j][..j] {
            d -= v * v;
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        l[j][j] = d.sqrt();
        // Reciprocals: a chain of divisions was most of this inverse's time.
        let reciprocal = 1.0 / l[j][j];
        let row_j = l[j];
        for i in j + 1..M {
            let mut s = h[(i, j)];
            for (a, b) in l[i][..j].iter().zip(&row_j[..j]) {
                s -= a * b;
            }
            l[i][j] = s * reciprocal;
        }
    }
    // L^-1, lower triangle, by forward substitution.
    let mut li = [[0.0; M]; M];
    for i in 0..M {
        li[i][i] = 1.0 / l[i][i];
        for j in 0..i {
            let mut s = 0.0;
            for k in j..i {
                s -= l[i][k] * li[k][j];
            }
            li[i][j] = s * li[i][i];
        }
    }
    // (L^-T L^-1)_ij = sum_{k >= max(i, j)} li_ki li_kj, the same sum for (j, i): the upper
    // triangle, mirrored.
    let mut inv = Square::<M>::zeros();
    for j in 0..M {
        for i in 0..=j {
            let v: f64 = (j..M).map(|k| li[k][i] * li[k][j]).sum();
            inv[(i, j)] = v;
            inv[(j, i)] = v;
        }
    }
    inv.as_slice().iter().all(|v| v.is_finite()).then_some(inv)
}

/// The symmetric unit directions of an `M x M` `H_b`: `E_aa` for each `a`, then `E_ab + E_ba`
/// for `a < b` row by row (`D = M (M + 1) / 2` of them).
const fn directions<const M: usize, const D: usize>() -> [(usize, usize); D] {
    let mut out = [(0, 0); D];
    let mut n = 0;
    let mut i = 0;
    while i < M {
        out[n] = (i, i);
        n += 1;
        i += 1;
    }
    let mut i = 0;
    while i < M {
        let mut j = i + 1;
        while j < M {
            out[n] = (i, j);
            n += 1;
            j += 1;
        }
        i += 1;
    }
    out
}

/// `(i, j)` with `i <= j` for each of the `S = N (N + 1) / 2` packed entries of a symmetric
/// `N x N` matrix (row by row), and the packed index of any `(i, j)`.
const fn packing<const N: usize, const S: usize>() -> ([(usize, usize); S], [[usize; N]; N]) {
    let mut pairs = [(0, 0); S];
    let mut index = [[0; N]; N];
    let mut n = 0;
    let mut i = 0;
    while i < N {
        let mut j = i;
        while j < N {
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

/// The blocks of the base model at one `H_b`: `A = [[0, I], [F, Dm]]`, `G = [[0, 0], [0, Hi2]]`,
/// `Q = blockdiag(K, H_b)`.
#[derive(Debug, Clone, Copy)]
struct BaseBlocks<const M: usize, const N: usize> {
    h_b: Square<M>,
    h_inv: Square<M>,
    /// `-H_b^-1 K`.
    f: Square<M>,
    /// `-H_b^-1 D`.
    dm: Square<M>,
    /// `D != 0`: without damping the terms of `Dm` are skipped.
    damped: bool,
    /// Stiffness and damping diagonal (and the base not planar): `F` and `Dm` scale columns.
    diagonal: bool,
    /// `H_b^-1 H_b^-1 / w`.
    hi2: Square<M>,
    /// `||A||_F`, `||Q||_F` and `g = ||G||_F`, the sizes behind the residual's rounding.
    a_norm: f64,
    q_norm: f64,
    g: f64,
    /// `||K||_F^2`.
    stiffness_norm_sq: f64,
}

impl<const M: usize, const N: usize> BaseBlocks<M, N> {
    fn new(h_b: &Square<M>, stiffness: &Square<M>, damping: &Square<M>, w: f64) -> Result<Self> {
        let zero = Square::<M>::zeros();
        let damped = damping.as_slice().iter().any(|v| *v != 0.0);
        let stiffness_norm_sq = norm_squared::<M>(stiffness.as_slice());
        // Off the planar base (whose runs pin nalgebra's product order), diagonal stiffness and
        // damping scale H_b^-1's columns instead of multiplying it.
        let off_diagonal = |m: &Square<M>| (0..M).any(|c| (0..M).any(|r| r != c && m[(r, c)] != 0.0));
        let diagonal = M != 3 && !off_diagonal(stiffness) && !off_diagonal(damping);
        let mut blocks = BaseBlocks { h_b: zero, h_inv: zero, f: zero, dm: zero, damped, diagonal, hi2: zero, a_norm: 0.0, q_norm: 0.0, g: 0.0, stiffness_norm_sq };
        blocks.renew(h_b, stiffness, damping, w)?;
        Ok(blocks)
    }

    /// The blocks at a new `h_b`, in place (the stiffness, damping and `w` those of
    /// [`Self::new`]); unchanged on an error.
    #[inline(always)]
    fn renew(&mut self, h_b: &Square<M>, stiffness: &Square<M>, damping: &Square<M>, w: f64) -> Result<()> {
        // Symmetric up to rounding (a rotation into the mount's axes leaves ~1e-16 of skew).
        let h_b = symmetric_part(h_b);
        let h_inv = spd_inverse(&h_b).ok_or_else(|| Error::NotPositiveDefinite { what: "base mass matrix H_b".into() })?;
        let minus_h_inv = neg(&h_inv);
        // -h_inv * damping, -h_inv * stiffness, h_inv * h_inv / w.
        if self.damped {
            self.dm = if self.diagonal { scale_columns(&minus_h_inv, damping) } else { mul(&minus_h_inv, damping) };
        }
        self.f = if self.diagonal { scale_columns(&minus_h_inv, stiffness) } else { mul(&minus_h_inv, stiffness) };
        self.hi2 = mul(&h_inv, &h_inv);
        if sequential_sums(M) {
            for v in self.hi2.as_mut_slice() {
                *v /= w;
            }
        } else {
            // One division instead of M^2 (the planar base's recorded runs pin the quotients).
            let inverse_w = 1.0 / w;
            for v in self.hi2.as_mut_slice() {
                *v *= inverse_w;
            }
        }
        // Undamped, Dm is zero and adds exactly nothing.
        let dm_norm_sq = if self.damped { norm_squared::<M>(self.dm.as_slice()) } else { 0.0 };
        self.a_norm = (M as f64 + norm_squared::<M>(self.f.as_slice()) + dm_norm_sq).sqrt();
        self.q_norm = (self.stiffness_norm_sq + norm_squared::<M>(h_b.as_slice())).sqrt();
        self.g = norm_squared::<M>(self.hi2.as_slice()).sqrt();
        self.h_b = h_b;
        self.h_inv = h_inv;
        Ok(())
    }

    /// Lower block row `[X, Y]` of the closed loop `A - G P`.
    fn closed_loop(&self, p: &Square<N>) -> (Square<M>, Square<M>) {
        self.closed_loop_of(&block(p, M, 0), &block(p, M, M))
    }

    /// [`Self::closed_loop`] from `P`'s blocks `P21`, `P22`:
    /// `(F - Hi2 P21, Dm + (-Hi2) P22)` (without `Dm` undamped).
    #[inline(always)]
    fn closed_loop_of(&self, p21: &Square<M>, p22: &Square<M>) -> (Square<M>, Square<M>) {
        let y = mul(&neg(&self.hi2), p22);
        (sub(&self.f, &mul(&self.hi2, p21)), if self.damped { add(&self.dm, &y) } else { y })
    }

    /// `R = A^T P + P A - P G P + Q = Ac^T P + P A + Q` in blocks `(R11, R12, R22)` and the
    /// closed loop `Ac`'s lower block row, sharing their products (the hot path).
    #[inline(always)]
    fn residual_and_closed_loop(&self, stiffness: &Square<M>, p: &Square<N>) -> ([Square<M>; 3], Square<M>, Square<M>) {
        let (p11, p12, p21, p22) = (block(p, 0, 0), block(p, 0, M), block(p, M, 0), block(p, M, M));
        let (x, y) = self.closed_loop_of(&p21, &p22);
        if M != 3 {
            // The diagonal blocks are kept by their symmetric parts, and sym(B^T) = sym(B):
            // sym(x^T P21 + P12 F) = sym((x + F)^T P21), sym(y^T P22 + P22 Dm) =
            // sym((y + Dm)^T P22), one product each instead of two (the planar base keeps its
            // pinned sums).
            let r11 = symmetric_part(&add(&mul(&transposed(&add(&x, &self.f)), &p21), stiffness));
            let mut r12 = add(&mul(&transposed(&x), &p22), &p11);
            let y_dm = if self.damped {
                r12 = add(&r12, &mul(&p12, &self.dm));
                add(&y, &self.dm)
            } else {
                y
            };
            let r22 = symmetric_part(&add(&add(&mul(&transposed(&y_dm), &p22), &add(&p12, &p21)), &self.h_b));
            return ([r11, r12, r22], x, y);
        }
        let (xt, yt) = (transposed(&x), transposed(&y));
        // x^T P21 + P12 F + K, x^T P22 + P11, y^T P22 + P12 + P21 + H_b.
        let r11 = add(&add(&mul(&xt, &p21), &mul(&p12, &self.f)), stiffness);
        let mut r12 = add(&mul(&xt, &p22), &p11);
        let mut r22 = add(&add(&add(&mul(&yt, &p22), &p12), &p21), &self.h_b);
        if self.damped {
            r12 = add(&r12, &mul(&p12, &self.dm));
            r22 = add(&r22, &mul(&p22, &self.dm));
        }
        // The exact residual of a symmetric P is symmetric: the diagonal blocks' skew parts are rounding.
        ([symmetric_part(&r11), r12, symmetric_part(&r22)], x, y)
    }
}

/// Frobenius norm of the symmetric matrix with blocks `(11, 12, 22)`.
fn blocks_norm<const M: usize>(r: &[Square<M>; 3]) -> f64 {
    blocks_dot(r, r).sqrt()
}

/// Frobenius inner product of two symmetric matrices given by their blocks `(11, 12, 22)`.
#[inline(always)]
fn blocks_dot<const M: usize>(a: &[Square<M>; 3], b: &[Square<M>; 3]) -> f64 {
    dot::<M>(a[0].as_slice(), b[0].as_slice()) + 2.0 * dot::<M>(a[1].as_slice(), b[1].as_slice()) + dot::<M>(a[2].as_slice(), b[2].as_slice())
}

/// Whether the sums of a base of size `M` run sequentially, as nalgebra's `dot` and `Sum`
/// (the planar base: its recorded runs pin those bits), or in four interleaved partial sums
/// (any other size: at `M = 6` the sequential sums' chains of dependent additions took a
/// quarter of the update's time; interleaved, their rounding is no worse).
const fn sequential_sums(m: usize) -> bool {
    m == 3
}

/// `sum a_i b_i` over equally long slices, summed as [`sequential_sums`] says for `M`.
#[inline(always)]
fn dot<const M: usize>(a: &[f64], b: &[f64]) -> f64 {
    if sequential_sums(M) {
        return a.iter().zip(b).map(|(x, y)| x * y).sum();
    }
    let mut lanes = [-0.0; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = a4.remainder().iter().zip(b4.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in a4.zip(b4) {
        for l in 0..4 {
            lanes[l] += x[l] * y[l];
        }
    }
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + tail
}

/// `||a||^2` of a slice, summed as [`sequential_sums`] says for `M`.
#[inline(always)]
fn norm_squared<const M: usize>(a: &[f64]) -> f64 {
    dot::<M>(a, a)
}

// The hot path's small-matrix arithmetic on plain column arrays. Each kernel performs the
// operations of the nalgebra expression named in its comment in the same order, hence gives
// the same bits: a product accumulates `a_ik b_kj` over `k` in order from the first product
// (as nalgebra's `gemm` on static sizes), elementwise operations are elementwise, and sums
// of squares start as `Sum` does, at -0.0. nalgebra's generic iteration cost half the
// spatial update's time.

/// `a * b`.
#[inline(always)]
fn mul<const R: usize, const K: usize, const C: usize>(a: &SMatrix<f64, R, K>, b: &SMatrix<f64, K, C>) -> SMatrix<f64, R, C> {
    let (a, b) = (&a.data.0, &b.data.0);
    let mut out = [[0.0; R]; C];
    for j in 0..C {
        let mut column = [0.0; R];
        for i in 0..R {
            column[i] = a[0][i] * b[j][0];
        }
        for k in 1..K {
            let bkj = b[j][k];
            for i in 0..R {
                column[i] += a[k][i] * bkj;
            }
        }
        out[j] = column;
    }
    SMatrix::from_data(nalgebra::ArrayStorage(out))
}

/// `a * diag(d)` for diagonal `d`: column `j` of `a` times `d_jj`.
#[inline(always)]
fn scale_columns<const M: usize>(a: &Square<M>, d: &Square<M>) -> Square<M> {
    let mut out = *a;
    for (j, column) in out.data.0.iter_mut().enumerate() {
        let djj = d.data.0[j][j];
        for v in column.iter_mut() {
            *v *= djj;
        }
    }
    out
}

/// `||V C||_F^2` for `V` of `M x N` by columns and `C` lower triangular `N x N` by columns:
/// column `j` of `V C` is `sum_{k >= j} C_kj v_k`, accumulated in pairs of rows (two lanes
/// each, so that the sums run in vector registers).
#[inline(always)]
fn lower_product_norm_squared<const M: usize, const N: usize>(v: &[[f64; M]; N], c: &[[f64; N]; N]) -> f64 {
    if M % 2 != 0 {
        let mut sum = 0.0;
        for j in 0..N {
            let mut column = [0.0; M];
            for k in j..N {
                for i in 0..M {
                    column[i] += v[k][i] * c[j][k];
                }
            }
            sum += column.iter().map(|x| x * x).sum::<f64>();
        }
        return sum;
    }
    const P: usize = 8;
    assert!(M <= 2 * P);
    let pairs = M / 2;
    let mut squares = [[0.0; 2]; P];
    for j in 0..N {
        let mut column = [[0.0; 2]; P];
        for k in j..N {
            let c_kj = c[j][k];
            for q in 0..pairs {
                for l in 0..2 {
                    column[q][l] += v[k][2 * q + l] * c_kj;
                }
            }
        }
        for q in 0..pairs {
            for l in 0..2 {
                squares[q][l] += column[q][l] * column[q][l];
            }
        }
    }
    squares[..pairs].iter().map(|s| s[0] + s[1]).sum()
}

/// `a.transpose()`.
#[inline(always)]
fn transposed<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>) -> SMatrix<f64, C, R> {
    SMatrix::<f64, C, R>::from_fn(|r, c| a.data.0[r][c])
}

/// The `M x M` block of `p` at `(row, column)`, copied.
#[inline(always)]
fn block<const M: usize, const N: usize>(p: &Square<N>, row: usize, column: usize) -> Square<M> {
    let mut out = Square::<M>::zeros();
    for (o, source) in out.data.0.iter_mut().zip(&p.data.0[column..column + M]) {
        o.copy_from_slice(&source[row..row + M]);
    }
    out
}

/// `a + b` (also for `a += b`).
#[inline(always)]
fn add<const M: usize>(a: &Square<M>, b: &Square<M>) -> Square<M> {
    let mut out = *a;
    for (o, y) in out.as_mut_slice().iter_mut().zip(b.as_slice()) {
        *o += y;
    }
    out
}

/// `a - b`.
#[inline(always)]
fn sub<const M: usize>(a: &Square<M>, b: &Square<M>) -> Square<M> {
    let mut out = *a;
    for (o, y) in out.as_mut_slice().iter_mut().zip(b.as_slice()) {
        *o -= y;
    }
    out
}

/// `-a`.
#[inline(always)]
fn neg<const M: usize>(a: &Square<M>) -> Square<M> {
    let mut out = *a;
    for o in out.as_mut_slice() {
        *o = -*o;
    }
    out
}

/// `(a + a.transpose()) * 0.5`.
#[inline(always)]
fn symmetric_part<const M: usize>(a: &Square<M>) -> Square<M> {
    Square::<M>::from_fn(|r, c| (a.data.0[c][r] + a.data.0[r][c]) * 0.5)
}

/// `norm_squared(&(a - b))`.
#[inline(always)]
fn distance_squared<const M: usize>(a: &Square<M>, b: &Square<M>) -> f64 {
    let d = sub(a, b);
    norm_squared::<M>(d.as_slice())
}

/// `Ac^T X + X Ac + M` in blocks `(11, 12, 22)` for `Ac = [[0, I], [x, y]]` and symmetric `X`, `M`.
fn lyapunov_residual<const M: usize, const N: usize>(x: &Square<M>, y: &Square<M>, xi: &Square<N>, m: &Square<N>) -> [Square<M>; 3] {
    // Ac^T X = [[x^T X21, x^T X22], [X11 + y^T X21, X12 + y^T X22]].
    if M != 3 {
        // The same sums on the kernels (nalgebra's products of views took most of the check
        // of a residual reference); the planar base keeps its pinned nalgebra expression.
        let (x11, x12, x21, x22) = (block::<M, N>(xi, 0, 0), block::<M, N>(xi, 0, M), block::<M, N>(xi, M, 0), block::<M, N>(xi, M, M));
        let (xt, yt) = (transposed(x), transposed(y));
        let (a11, a12) = (mul(&xt, &x21), mul(&xt, &x22));
        let (a21, a22) = (add(&x11, &mul(&yt, &x21)), add(&x12, &mul(&yt, &x22)));
        let (m11, m12, m22) = (block::<M, N>(m, 0, 0), block::<M, N>(m, 0, M), block::<M, N>(m, M, M));
        return [add(&add(&a11, &transposed(&a11)), &m11), add(&add(&a12, &transposed(&a21)), &m12), add(&add(&a22, &transposed(&a22)), &m22)];
    }
    let (x11, x12) = (xi.fixed_view::<M, M>(0, 0), xi.fixed_view::<M, M>(0, M));
    let (x21, x22) = (xi.fixed_view::<M, M>(M, 0), xi.fixed_view::<M, M>(M, M));
    let a11 = x.transpose() * x21;
    let a12 = x.transpose() * x22;
    let a21 = x11 + y.transpose() * x21;
    let a22 = x12 + y.transpose() * x22;
    [a11 + a11.transpose() + m.fixed_view::<M, M>(0, 0), a12 + a21.transpose() + m.fixed_view::<M, M>(0, M), a22 + a22.transpose() + m.fixed_view::<M, M>(M, M)]
}

/// `Ac X + X Ac^T + M` in blocks `(11, 12, 22)` for `Ac = [[0, I], [x, y]]` and symmetric
/// `X`, `M` (the adjoint equation's residual).
fn adjoint_lyapunov_residual<const M: usize, const N: usize>(x: &Square<M>, y: &Square<M>, xi: &Square<N>, m: &Square<N>) -> [Square<M>; 3] {
    // Ac X = [[X21, X22], [x X11 + y X21, x X12 + y X22]], X Ac^T its transpose.
    if M != 3 {
        // On the kernels, as in lyapunov_residual.
        let (x11, x12, x22) = (block::<M, N>(xi, 0, 0), block::<M, N>(xi, 0, M), block::<M, N>(xi, M, M));
        let (xt, yt) = (transposed(x), transposed(y));
        let z = add(&mul(x, &x12), &mul(y, &x22));
        let (m11, m12, m22) = (block::<M, N>(m, 0, 0), block::<M, N>(m, 0, M), block::<M, N>(m, M, M));
        let r12 = add(&add(&add(&x22, &mul(&x11, &xt)), &mul(&x12, &yt)), &m12);
        return [add(&add(&x12, &transposed(&x12)), &m11), r12, add(&add(&z, &transposed(&z)), &m22)];
    }
    let (x11, x12, x22) = (xi.fixed_view::<M, M>(0, 0), xi.fixed_view::<M, M>(0, M), xi.fixed_view::<M, M>(M, M));
    let z = x * x12 + y * x22;
    [x12 + x12.transpose() + m.fixed_view::<M, M>(0, 0), x22 + x11 * x.transpose() + x12 * y.transpose() + m.fixed_view::<M, M>(0, M), z + z.transpose() + m.fixed_view::<M, M>(M, M)]
}

/// The factored Lyapunov operator of one closed loop `Ac0 = [[0, I], [X0, Y0]]` and proven
/// bounds on its inverse, factored in place (see [`BaseRegulator`]'s slots).
///
/// `L0^-1` is `Phi(Z) = int e^{Ac0^T t} Z e^{Ac0 t} dt`; `Pi = Phi(I)` gives `s0 >= ||Phi||`
/// (spectral norm). Off the planar base the proof works in the Frobenius norm, with the
/// adjoint's `Gamma = Phi*(I) = int e^{Ac0 t} e^{Ac0^T t} dt` too (one solve of the adjoint
/// equation): writing `Phi(Z) = int K^T Z K`, `K = e^{Ac0 t}`, Cauchy-Schwarz on
/// `<W, Phi(Z)> = int <K W, Z K>` gives `||Phi||_F <= sqrt(||Pi|| ||Gamma||)`, and on the
/// two halves of `D(X) = dA^T X + X dA`
/// `||Phi D||_F <= sqrt(||Phi(dA^T dA)|| ||Gamma||) + sqrt(||Pi|| ||dA Gamma dA^T||)
///            <= sqrt(t) (sqrt(||Gamma||) + sqrt(||Pi||))`,
/// `t = tr(dA Gamma dA^T)` (both norms are of positive semidefinite matrices of trace `t`).
/// For the closed loops here `t` is far below `||Gamma|| ||dA||_F^2`, the crude drift's: the
/// closed loop moves in the directions the slow modes barely see (on spatial7 the drift is
/// a twentieth of `2 s0 ||dA||_F`, so that an anchor lasts twenty times longer).
#[derive(Debug, Clone)]
struct Operator<const M: usize, const N: usize, Op> {
    closed_loop: (Square<M>, Square<M>),
    lyapunov: Op,
    /// `s0 >= ||L0^-1||` (spectral norm).
    inverse_norm: f64,
    /// The bound on `||L0^-1||` in the norm of the proof: `s0` (spectral, the planar base),
    /// else `sqrt(s0 g0) >= ||L0^-1||_F`.
    scale: f64,
    /// Off the planar base: `g0 >= ||Gamma||_2` of the exact `Gamma`, and a factor `C` (lower
    /// triangular, by columns) with `Gamma <= C C^T + cover I`, `||C||_F^2`.
    adjoint_norm: f64,
    adjoint_factor: [[f64; N]; N],
    adjoint_cover: f64,
    adjoint_factor_sq: f64,
    /// Off the planar base: where the sharp drift was last evaluated, from which the next
    /// candidate's drift is first bounded more cheaply (see [`Operator::drift_near`]). The
    /// anchor itself to begin with.
    drift_point: DriftPoint<M, N>,
}

/// A closed loop at which the sharp drift was evaluated: its offset `V1` from the anchor (as
/// computed), `||V1||_F^2`, `||V1||_F` and the sharp root there, a bound on `F(V1)` (see
/// [`Operator::drift_near`]).
#[derive(Debug, Clone, Copy)]
struct DriftPoint<const M: usize, const N: usize> {
    offset: [[f64; M]; N],
    norm_sq: f64,
    norm: f64,
    root: f64,
}

impl<const M: usize, const N: usize> DriftPoint<M, N> {
    /// The anchor: offset zero, `f = 0` exactly.
    fn anchor() -> Self {
        DriftPoint { offset: [[0.0; M]; N], norm_sq: 0.0, norm: 0.0, root: 0.0 }
    }
}

impl<const M: usize, const N: usize, Op: SecondOrderOperator<M, N>> Operator<M, N, Op> {
    /// Whether the proof works in the Frobenius norm with the sharp drift (every size but the
    /// planar base's, whose recorded runs pin the spectral proof and the crude drift).
    const FROBENIUS: bool = M != 3;

    /// Storage for [`Self::refactor`], not factored yet.
    fn unfactored() -> Self {
        Operator { closed_loop: (Square::<M>::zeros(), Square::<M>::zeros()), lyapunov: Op::unfactored(), inverse_norm: f64::INFINITY, scale: f64::INFINITY, adjoint_norm: f64::INFINITY, adjoint_factor: [[0.0; N]; N], adjoint_cover: f64::INFINITY, adjoint_factor_sq: f64::INFINITY, drift_point: DriftPoint::anchor() }
    }

    crate::linalg::isa::avx2_twin! {
        /// Factors the operator of `[[0, I], [x, y]]` in place; `false` (the slot then unusable)
        /// unless `Ac0` is proven stable.
        fn refactor(&mut self, x: &Square<M>, y: &Square<M>) -> bool = refactor_avx2 / refactor_inline(self, x, y)
    }

    /// [`Self::refactor`]'s body, inlined into each of its compiled copies.
    #[inline(always)]
    fn refactor_inline(&mut self, x: &Square<M>, y: &Square<M>) -> bool {
        if !self.lyapunov.refactor(x, y) {
            return false;
        }
        self.closed_loop = (*x, *y);
        self.drift_point = DriftPoint::anchor();
        // ||L0^-1|| = ||X||_2 for L0(X) + I = 0, bounded above through the computed X's
        // residual rho: ||X_true|| <= ||X|| + ||L0^-1|| rho. X positive definite (with
        // rho < 1/2) proves Ac0 stable.
        let Some(xi) = self.lyapunov.solve(&Square::<N>::identity()) else { return false };
        if xi.cholesky().is_none() {
            return false;
        }
        let ac_norm = (M as f64 + x.norm_squared() + y.norm_squared()).sqrt();
        let rho = blocks_norm(&lyapunov_residual(x, y, &xi, &Square::<N>::identity())) + ROUNDING_ALLOWANCE * (2.0 * ac_norm * xi.norm() + (N as f64).sqrt());
        // For symmetric X, ||X||_2^2 = ||X^2||_2 <= ||X^2||_F.
        let xi_norm = if Self::FROBENIUS { mul(&xi, &xi).norm().sqrt() } else { (xi * xi).norm().sqrt() };
        if !(rho < 0.5) {
            return false;
        }
        self.inverse_norm = xi_norm / (1.0 - rho);
        self.scale = self.inverse_norm;
        if Self::FROBENIUS {
            // Gamma likewise: Gamma_true - Gamma = Phi*(residual), and ||Phi*|| = ||Gamma_true||.
            let Some(gamma) = self.lyapunov.solve_adjoint(&Square::<N>::identity()) else { return false };
            let gamma_fro = gamma.norm();
            let rho = blocks_norm(&adjoint_lyapunov_residual(x, y, &gamma, &Square::<N>::identity())) + ROUNDING_ALLOWANCE * (2.0 * ac_norm * gamma_fro + (N as f64).sqrt());
            if !(rho < 0.5) {
                return false;
            }
            // On the kernel (the same sums as nalgebra's product, cheaper), as C C^T below.
            self.adjoint_norm = mul(&gamma, &gamma).norm().sqrt() / (1.0 - rho);
            // Its Cholesky factor C: Gamma_true <= C C^T + cover I with cover the computed
            // Gamma's error, C C^T's distance from it and that product's rounding.
            let Some(cholesky) = gamma.cholesky() else { return false };
            let c = cholesky.l();
            let c_sq = c.norm_squared();
            self.adjoint_cover = self.adjoint_norm * rho + (gamma - mul(&c, &transposed(&c))).norm() + ROUNDING_ALLOWANCE * (gamma_fro + 2.0 * c_sq);
            self.adjoint_factor = c.data.0;
            self.adjoint_factor_sq = c_sq;
            self.scale = (self.inverse_norm * self.adjoint_norm).sqrt() * (1.0 + ROUNDING_ALLOWANCE);
            if !self.scale.is_finite() {
                return false;
            }
        }
        true
    }

    crate::linalg::isa::avx2_twin! {
        /// The reference of the residual blocks `r` (symmetric): `L0^-1(R)` solved, and a proven
        /// bound on its norm (the proof's).
        fn reference(&self, r: &[Square<M>; 3]) -> Option<ResidualReference<M, N>> = reference_avx2 / reference_inline(self, r)
    }

    /// [`Self::reference`]'s body, inlined into each of its compiled copies.
    #[inline(always)]
    fn reference_inline(&self, r: &[Square<M>; 3]) -> Option<ResidualReference<M, N>> {
        let mut minus_r = Square::<N>::zeros();
        minus_r.fixed_view_mut::<M, M>(0, 0).copy_from(&-r[0]);
        minus_r.fixed_view_mut::<M, M>(0, M).copy_from(&-r[1]);
        minus_r.fixed_view_mut::<M, M>(M, 0).copy_from(&-r[1].transpose());
        minus_r.fixed_view_mut::<M, M>(M, M).copy_from(&-r[2]);
        // solve(m) is the X of L0(X) + m = 0, so image = L0^-1(R) up to the solve's error,
        // which is L0^-1 of its residual: at most scale rho (either norm).
        let image = self.lyapunov.solve(&minus_r)?;
        let (x, y) = &self.closed_loop;
        let ac_norm = (M as f64 + x.norm_squared() + y.norm_squared()).sqrt();
        let image_fro = image.norm();
        let r_norm = blocks_norm(r);
        let rho = blocks_norm(&lyapunov_residual(x, y, &image, &minus_r)) + ROUNDING_ALLOWANCE * (2.0 * ac_norm * image_fro + r_norm);
        let image_error = self.scale * rho;
        let image_norm = (image_fro + image_error) * (1.0 + ROUNDING_ALLOWANCE);
        let norm_sq = r_norm * r_norm;
        (image_norm.is_finite() && norm_sq > 0.0 && norm_sq.is_finite()).then_some(ResidualReference { residual: *r, norm_sq, image_norm, image, image_sq: image_fro * image_fro, image_error })
    }

    /// A proven bound on `||L0^-1(R)||` (the proof's norm) for the (symmetric, computed)
    /// residual blocks `r` of Frobenius norm `r_norm`: `scale ||R||`, or through `reference`
    /// when that is tighter.
    #[inline(always)]
    fn image_bound(&self, r: &[Square<M>; 3], r_norm: f64, reference: Option<&ResidualReference<M, N>>, pair: Option<&ReferencePair<M, N>>) -> f64 {
        let plain = self.scale * r_norm;
        let Some(reference) = reference else { return plain };
        if let (true, Some(pair)) = (Self::FROBENIUS, pair) {
            let through_pair = self.image_bound_through_pair(r, r_norm, reference, pair);
            // NaN falls back to the plain bound.
            return if through_pair < plain { through_pair } else { plain };
        }
        // L0^-1(R) = c L0^-1(R_ref) + L0^-1(R - c R_ref) for any c; the projection's makes the rest small.
        let dot = blocks_dot(r, &reference.residual);
        let c = dot / reference.norm_sq;
        let rest_norm = if Self::FROBENIUS {
            // ||R - c R_ref||^2 = ||R||^2 - 2 c <R, R_ref> + c^2 ||R_ref||^2 from the sums at
            // hand, each sum's rounding within the allowance of its terms' sizes (the
            // cancellation is what the rest is; its error is the allowance's).
            let rest_sq = r_norm * r_norm - 2.0 * c * dot + c * c * reference.norm_sq;
            let r_ref = r_norm * reference.norm_sq.sqrt();
            (rest_sq.max(0.0) + ROUNDING_ALLOWANCE * (r_norm * r_norm + 2.0 * c.abs() * r_ref + c * c * reference.norm_sq)).sqrt()
        } else {
            // r - reference * c, blockwise.
            let rest: [Square<M>; 3] = std::array::from_fn(|b| {
                let mut out = r[b];
                for (o, v) in out.as_mut_slice().iter_mut().zip(reference.residual[b].as_slice()) {
                    *o -= v * c;
                }
                out
            });
            blocks_norm(&rest) + ROUNDING_ALLOWANCE * (r_norm + c.abs() * reference.norm_sq.sqrt())
        };
        let through_reference = c.abs() * reference.image_norm + self.scale * rest_norm;
        // NaN falls back to the plain bound.
        if through_reference < plain {
            through_reference
        } else {
            plain
        }
    }

    /// [`Self::image_bound`] through a pair of references (Frobenius): for any `c1`, `c2`,
    /// `L0^-1(R) = c1 L0^-1(R_old) + c2 L0^-1(R_new) + L0^-1(R - c1 R_old - c2 R_new)`, so
    /// `||L0^-1(R)|| <= ||c1 I^_old + c2 I^_new|| + |c1| e_old + |c2| e_new + s0 ||R - c1 R_old - c2 R_new||`,
    /// the first norm and the rest's from their Gram entries (each sum's rounding within the
    /// allowance of its terms' sizes, as for one reference), `c` the least-squares projection
    /// of `R` on the pair's span (the newer reference alone when the two are nearly parallel).
    #[inline(always)]
    fn image_bound_through_pair(&self, r: &[Square<M>; 3], r_norm: f64, newer: &ResidualReference<M, N>, pair: &ReferencePair<M, N>) -> f64 {
        let older = &pair.older;
        let (d_old, d_new) = (blocks_dot(r, &older.residual), blocks_dot(r, &newer.residual));
        let (a, b, c) = (older.norm_sq, pair.residual_dot, newer.norm_sq);
        let det = a * c - b * b;
        let (c_old, c_new) = if det > 1e-9 * a * c { ((c * d_old - b * d_new) / det, (a * d_new - b * d_old) / det) } else { (0.0, d_new / c) };
        let (n_old, n_new) = (a.sqrt(), c.sqrt());
        let rest_sq = r_norm * r_norm - 2.0 * (c_old * d_old + c_new * d_new) + (c_old * c_old * a + 2.0 * c_old * c_new * b + c_new * c_new * c);
        let spanned = c_old.abs() * n_old + c_new.abs() * n_new;
        let rest_norm = (rest_sq.max(0.0) + ROUNDING_ALLOWANCE * (r_norm * r_norm + 2.0 * r_norm * spanned + spanned * spanned)).sqrt();
        let image_sq = c_old * c_old * older.image_sq + 2.0 * c_old * c_new * pair.image_dot + c_new * c_new * newer.image_sq;
        let image_size = c_old.abs() * older.image_sq.sqrt() + c_new.abs() * newer.image_sq.sqrt();
        let image = (image_sq.max(0.0) + ROUNDING_ALLOWANCE * image_size * image_size).sqrt() + c_old.abs() * older.image_error + c_new.abs() * newer.image_error;
        image * (1.0 + ROUNDING_ALLOWANCE) + self.scale * rest_norm
    }

    /// A bound on `||L0^-1 D||` in the proof's norm, `D(X) = dA^T X + X dA` for the closed
    /// loop `(x, y)` (computed within `closed_loop_rounding` of the exact one, Frobenius):
    /// the planar base's `2 s0 ||Ac - Ac0||_F`, else the sharp drift of [`Operator`]'s header.
    fn drift(&self, x: &Square<M>, y: &Square<M>, closed_loop_rounding: f64) -> f64 {
        if !Self::FROBENIUS {
            return 2.0 * self.inverse_norm * (distance_squared(x, &self.closed_loop.0) + distance_squared(y, &self.closed_loop.1)).sqrt();
        }
        self.drift_of_root(self.sharp_root(x, y, closed_loop_rounding))
    }

    /// `V = [x - x0, y - y0]` by columns (those of `x - x0`, then of `y - y0`): the closed
    /// loop's offset from the anchor, `dA = [0; V]`.
    #[inline(always)]
    fn offset(&self, x: &Square<M>, y: &Square<M>) -> [[f64; M]; N] {
        let (x0, y0) = (&self.closed_loop.0.data.0, &self.closed_loop.1.data.0);
        let mut v = [[0.0; M]; N];
        for c in 0..M {
            for r in 0..M {
                v[c][r] = x.data.0[c][r] - x0[c][r];
                v[M + c][r] = y.data.0[c][r] - y0[c][r];
            }
        }
        v
    }

    /// A bound on `sqrt(t)` for the closed loop `(x, y)` (the sharp drift's).
    fn sharp_root(&self, x: &Square<M>, y: &Square<M>, closed_loop_rounding: f64) -> f64 {
        let v = self.offset(x, y);
        self.sharp_root_of(&v, norm_squared::<M>(v.as_flattened()), closed_loop_rounding)
    }

    /// [`Self::sharp_root`] from the computed offset `v` and its `||v||_F^2`, `v_sq`.
    fn sharp_root_of(&self, v: &[[f64; M]; N], v_sq: f64, closed_loop_rounding: f64) -> f64 {
        // t = tr(V Gamma V^T) <= ||V C||_F^2 + cover ||V||_F^2. Column j of V C is
        // sum_{k >= j} C_kj v_k over V's columns v_k.
        let vc_sq = lower_product_norm_squared(v, &self.adjoint_factor);
        // The sums' rounding; the exact V within closed_loop_rounding plus V's own rounding of
        // the computed one moves ||V C||_F by at most that times ||C||_F.
        let v_rounding = closed_loop_rounding + ROUNDING_ALLOWANCE * v_sq.sqrt();
        (vc_sq + ROUNDING_ALLOWANCE * v_sq * self.adjoint_factor_sq).sqrt() + v_rounding * self.adjoint_factor_sq.sqrt() + self.adjoint_cover.sqrt() * (v_sq.sqrt() + v_rounding)
    }

    /// The sharp drift from a bound `root` on `sqrt(t)`.
    fn drift_of_root(&self, root: f64) -> f64 {
        (self.inverse_norm.sqrt() + self.adjoint_norm.sqrt()) * root * (1.0 + ROUNDING_ALLOWANCE)
    }

    /// Off the planar base, a cheaper bound on the sharp drift of the closed loop `(x, y)`
    /// (computed within `closed_loop_rounding`), from the drift point.
    ///
    /// The sharp root is `F(V)` plus the closed loop's rounding times `||C||_F + sqrt(cover)`,
    /// `F(V) = sqrt(||V C||_F^2 + a ||V||_F^2 ||C||_F^2) + a ||V||_F ||C||_F + (1 + a) sqrt(cover) ||V||_F`
    /// (`a` the allowance) `>= sqrt(t)`: a norm of `V`, with `F(W) <= k ||W||_F` for
    /// `k = sqrt(g0 + cover + a ||C||_F^2) + a ||C||_F + (1 + a) sqrt(cover)` (as
    /// `||C||_2^2 <= g0 + cover`: `C C^T <= Gamma + cover I`, `||Gamma||_2 <= g0`). For any
    /// `beta`, `F(V) <= |beta| F(V1) + k ||V - beta V1||_F`, and the drift point's root bounds
    /// `F(V1)`; the rounding is added as the sharp root adds it, so that this bound is never
    /// below the sharp one (a prediction it proves the sharp drift proves too: which of the
    /// two proved it changes the reported bound only, never the run).
    /// With `beta` the projection of `V` on `V1` the rest is what the closed loop moved off
    /// the line through the anchor and `V1`, small while it moves along that line, as it does
    /// between nearby drift points: far tighter than `beta = 1` (the closed loop's whole step
    /// times `k`, some twenty times the sharp drift's measure of that step).
    #[inline(always)]
    fn drift_near(&self, x: &Square<M>, y: &Square<M>, closed_loop_rounding: f64) -> f64 {
        let point = &self.drift_point;
        let v = self.offset(x, y);
        let beta = if point.norm_sq > 0.0 { dot::<M>(v.as_flattened(), point.offset.as_flattened()) / point.norm_sq } else { 0.0 };
        let mut rest = v;
        for (r, v1) in rest.as_flattened_mut().iter_mut().zip(point.offset.as_flattened()) {
            *r -= beta * v1;
        }
        let rest_norm = norm_squared::<M>(rest.as_flattened()).sqrt();
        // The computed rest is within two roundings of v - beta v1 (entrywise, and
        // ||v|| <= ||rest|| + |beta| ||v1||), its norm within the allowance.
        let rest_bound = rest_norm * (1.0 + ROUNDING_ALLOWANCE) + ROUNDING_ALLOWANCE * (rest_norm + 2.0 * beta.abs() * point.norm);
        let (c_sq, cover) = (self.adjoint_factor_sq, self.adjoint_cover);
        let k = (self.adjoint_norm + cover + ROUNDING_ALLOWANCE * c_sq).sqrt() + ROUNDING_ALLOWANCE * c_sq.sqrt() + (1.0 + ROUNDING_ALLOWANCE) * cover.sqrt();
        // The exact closed loop within closed_loop_rounding, as the sharp root takes it.
        let rounding = closed_loop_rounding * (self.adjoint_factor_sq.sqrt() + self.adjoint_cover.sqrt());
        self.drift_of_root(beta.abs() * point.root + rest_bound * k + rounding)
    }

    /// [`Self::drift`] off the planar base, making `(x, y)` the drift point.
    fn drift_and_mark(&mut self, x: &Square<M>, y: &Square<M>, closed_loop_rounding: f64) -> f64 {
        let offset = self.offset(x, y);
        let norm_sq = norm_squared::<M>(offset.as_flattened());
        let root = self.sharp_root_of(&offset, norm_sq, closed_loop_rounding);
        self.drift_point = DriftPoint { offset, norm_sq, norm: norm_sq.sqrt(), root };
        self.drift_of_root(root)
    }
}

/// A residual `R_ref` (symmetric, in blocks `(11, 12, 22)`) whose image under the anchor
/// operator's inverse is known: `||L0^-1(R_ref)||_2 <= image_norm`. Residuals of later
/// predictions are mostly a multiple of it, so the bound on their image follows that of
/// `R_ref` instead of the operator's worst direction (see the module's header).
#[derive(Debug, Clone, Copy)]
struct ResidualReference<const M: usize, const N: usize> {
    residual: [Square<M>; 3],
    /// `||R_ref||_F^2`.
    norm_sq: f64,
    image_norm: f64,
    /// Off the planar base, for a pair of references ([`ReferencePair`]): the computed image
    /// `I^ ~ L0^-1(R_ref)`, `||I^||_F^2` and the bound `e >= ||L0^-1(R_ref) - I^||_F`.
    image: Square<N>,
    image_sq: f64,
    image_error: f64,
}

/// Off the planar base, the reference before the current one (same operator), with the
/// Gram entries between the two: `<R_old, R_new>` and `<I^_old, I^_new>`. A residual is
/// bounded through both (its projection on their span, see [`Operator::image_bound`]):
/// the predictions' residuals turn slowly in a plane more than they keep one direction,
/// so that a pair serves several times as long as the newer reference alone.
#[derive(Debug, Clone, Copy)]
struct ReferencePair<const M: usize, const N: usize> {
    older: ResidualReference<M, N>,
    residual_dot: f64,
    image_dot: f64,
}

/// `P` about `H_b0` to second order along the path. The coefficients are columns of packed
/// symmetric `N x N` matrices (`S` entries each): `terms`, `dP/dH_b` along the `D`
/// [`directions`]; `curvature`, the change of each since the previous expansion.
///
/// The second-order term `P''[dH, dH] / 2` is taken along the path, `dH = a delta + r`. The
/// planar regulator keeps `a P''[delta, dH] / 2`, one curvature column per direction (its
/// recorded runs pin that arithmetic); larger bases keep `a^2 P''[delta, delta] / 2` through
/// the one column `along = P''[delta, delta]` (the part dropped, `a P''[delta, r] / 2`, is of
/// third order on a smooth path), which halves the prediction's cost at `M = 6`.
#[derive(Debug, Clone, Copy)]
struct Expansion<const M: usize, const N: usize, const D: usize, const S: usize> {
    h_b: Square<M>,
    p: Square<N>,
    terms: SMatrix<f64, S, D>,
    /// Approximates `P''[delta, .]` along each direction.
    curvature: SMatrix<f64, S, D>,
    /// `curvature` applied to `delta` (packed), for `M != 3`; derived, not saved.
    along: [f64; S],
    /// `H_b0` less the previous expansion's.
    delta: Square<M>,
    /// Whether each direction's derivative was solved: off the planar base, a Newton step
    /// skips the directions along which `H_b` did not move since the previous expansion
    /// (a spatial base's translational block, its total mass, never moves: 6 of the 21
    /// solves), their columns zero, and a cold expansion skips that block
    /// ([`Expansion::presumed_constant`]); a prediction that would need one takes a Newton step.
    solved: [bool; D],
    /// `||delta||_F^2` (derived, not saved): each prediction's projection on `delta` needs it.
    delta_sq: f64,
}

impl<const M: usize, const N: usize, const D: usize, const S: usize> Expansion<M, N, D, S> {
    const DIRECTIONS: [(usize, usize); D] = directions::<M, D>();
    const PACKING: ([(usize, usize); S], [[usize; N]; N]) = packing::<N, S>();
    /// One curvature column per direction (the planar regulator), else one along the path.
    const PER_DIRECTION_CURVATURE: bool = M == 3;

    /// `curvature` applied to `delta`: `sum_k delta_k curvature_k` over the directions'
    /// coordinates of `delta` (zeros where [`Self::PER_DIRECTION_CURVATURE`]).
    fn along_path(curvature: &SMatrix<f64, S, D>, delta: &Square<M>) -> [f64; S] {
        let mut along = [0.0; S];
        if !Self::PER_DIRECTION_CURVATURE {
            for (column, &(i, j)) in curvature.data.0.iter().zip(&Self::DIRECTIONS) {
                let coefficient = delta[(i, j)];
                for n in 0..S {
                    along[n] += coefficient * column[n];
                }
            }
        }
        along
    }

    /// Storage for [`Self::renew`].
    fn zeroed() -> Self {
        Expansion { h_b: Square::<M>::zeros(), p: Square::<N>::zeros(), terms: SMatrix::<f64, S, D>::zeros(), curvature: SMatrix::<f64, S, D>::zeros(), along: [0.0; S], delta: Square::<M>::zeros(), solved: [true; D], delta_sq: 0.0 }
    }

    /// The expansion at the solution `p` of `b`, in place, with `op` the operator of (nearly)
    /// `p`'s closed loop and `previous` the expansion before; `false` (the slot then
    /// unusable) if a solve fails.
    fn renew<Op: SecondOrderOperator<M, N>>(&mut self, b: &BaseBlocks<M, N>, op: &Operator<M, N, Op>, p: &Square<N>, previous: Option<&Self>) -> bool {
        // With W = P[:, M..] H^-1 dH, the residual's derivative along dH at fixed P is
        // dR = -(W Ac_low + Ac_low^T W^T) + blockdiag(0, dH), Ac_low = [F, Dm] - Hi2 P[M.., :]
        // the closed loop's lower block row (from dA = [0; -H^-1 dH [F, Dm]] and
        // dG = -(H^-1 dH Hi2 + Hi2 dH H^-1) in A^T P + P A - P G P + Q).
        let (x, y) = b.closed_loop(p);
        let mut ac_low = SMatrix::<f64, M, N>::zeros();
        ac_low.fixed_view_mut::<M, M>(0, 0).copy_from(&x);
        ac_low.fixed_view_mut::<M, M>(0, M).copy_from(&y);
        // W = V dH with V = P[:, M..] H^-1: dH's unit entries pick V's columns, so that
        // W Ac_low is one or two outer products.
        let v = p.fixed_view::<N, M>(0, M) * b.h_inv;
        let mut derivatives = [Square::<N>::zeros(); D];
        for (derivative, &(i, j)) in derivatives.iter_mut().zip(&Self::DIRECTIONS) {
            let mut dh = Square::<M>::zeros();
            dh[(i, j)] = 1.0;
            dh[(j, i)] = 1.0;
            let mut w_ac = v.column(j) * ac_low.row(i);
            if i != j {
                w_ac += v.column(i) * ac_low.row(j);
            }
            *derivative = -(w_ac + w_ac.transpose());
            let mut lower_right = derivative.fixed_view_mut::<M, M>(M, M);
            lower_right += dh;
        }
        // Linearized CARE: L(dP) + dR = 0, for all directions at once.
        if !op.lyapunov.solve_many_in_place(&mut derivatives) {
            return false;
        }
        self.solved = [true; D];
        self.finish(b, p, previous, &derivatives)
    }

    crate::linalg::isa::avx2_twin! {
        /// [`Self::renew`] for a solver with a basis of its own (`U`, [`SecondOrderOperator::HAS_BASIS`]):
        /// each direction's `dR` is a sum of symmetrized outer products, which enter the basis
        /// through `U^T` of their few vectors instead of a congruence with `U` each.
        fn renew_in_basis[Op: SecondOrderOperator<M, N>](&mut self, b: &BaseBlocks<M, N>, op: &Operator<M, N, Op>, p: &Square<N>, previous: Option<&Self>, presume_constant: bool) -> bool = renew_in_basis_avx2 / renew_in_basis_inline(self, b, op, p, previous, presume_constant)
    }

    /// [`Self::renew_in_basis`]'s body, inlined into each of its compiled copies.
    #[inline(always)]
    fn renew_in_basis_inline<Op: SecondOrderOperator<M, N>>(&mut self, b: &BaseBlocks<M, N>, op: &Operator<M, N, Op>, p: &Square<N>, previous: Option<&Self>, presume_constant: bool) -> bool {
        let solver = &op.lyapunov;
        let (x, y) = b.closed_loop(p);
        // The closed loop's lower block rows r_i = [x_i., y_i.] and V = P[:, M..] H^-1's
        // columns, in the basis; e_{M+i} in the basis is row M + i of U, U^T's column.
        let rows: [[f64; N]; M] = std::array::from_fn(|i| solver.basis_vector(&std::array::from_fn(|c| if c < M { x[(i, c)] } else { y[(i, c - M)] })));
        let v = p.fixed_view::<N, M>(0, M) * b.h_inv;
        let vs: [[f64; N]; M] = std::array::from_fn(|j| solver.basis_vector(&std::array::from_fn(|r| v[(r, j)])));
        let units: [[f64; N]; M] = std::array::from_fn(|i| solver.basis_vector(&std::array::from_fn(|r| if r == M + i { 1.0 } else { 0.0 })));
        let mut derivatives = [Square::<N>::zeros(); D];
        let solved = Self::directions_to_solve(&b.h_b, previous, presume_constant);
        for ((derivative, &(i, j)), _) in derivatives.iter_mut().zip(&Self::DIRECTIONS).zip(&solved).filter(|(_, &solve)| solve) {
            // dR = -(v_j r_i^T + r_i v_j^T) [- (v_i r_j^T + r_j v_i^T)] + (e_i e_j^T + e_j e_i^T) / (1 + [i = j]).
            let mut c = [[0.0; N]; N];
            let unit_scale = if i == j { 0.5 } else { 1.0 };
            for col in 0..N {
                let (vj, ri, ui, uj) = (vs[j][col], rows[i][col], units[i][col] * unit_scale, units[j][col]);
                let (vi, rj) = (vs[i][col], rows[j][col]);
                for r in 0..N {
                    let mut e = -(vs[j][r] * ri + rows[i][r] * vj) + (units[i][r] * unit_scale * uj + units[j][r] * ui);
                    if i != j {
                        e -= vs[i][r] * rj + rows[j][r] * vi;
                    }
                    c[col][r] = e;
                }
            }
            match solver.solve_in_basis(&c) {
                Some(dp) => *derivative = dp,
                None => return false,
            }
        }
        self.solved = solved;
        self.finish(b, p, previous, &derivatives)
    }

    /// The directions whose derivative an expansion at `h_b` after `previous` solves: all on
    /// the planar base (its recorded runs pin the arithmetic); else those along which `h_b`
    /// moved since the previous expansion (those the previous one solved when it is at the
    /// same `h_b`, another iteration there), and without a previous expansion all, or all but
    /// those of [`Self::presumed_constant`] if `presume_constant`.
    fn directions_to_solve(h_b: &Square<M>, previous: Option<&Self>, presume_constant: bool) -> [bool; D] {
        match previous {
            _ if M == 3 => [true; D],
            None if !presume_constant => [true; D],
            Some(prev) => {
                if prev.h_b == *h_b {
                    prev.solved
                } else {
                    std::array::from_fn(|k| h_b[Self::DIRECTIONS[k]] != prev.h_b[Self::DIRECTIONS[k]])
                }
            }
            None => std::array::from_fn(|k| !Self::presumed_constant(Self::DIRECTIONS[k])),
        }
    }

    /// Whether the entry `(i, j)` of a spatial base's `H_b` is presumed not to move: its
    /// translational block, the total mass times the identity for every posture of a
    /// multibody model. A cold expansion of a regulator made to presume it
    /// ([`BaseRegulator::new_in_presuming`], the LQR law's) skips those derivatives (6 of the
    /// 21 solves); should such an entry move after all, [`Self::covers`] refuses the
    /// prediction and a Newton step solves them, so nothing proven rests on the presumption.
    const fn presumed_constant((i, j): (usize, usize)) -> bool {
        M == 6 && i < 3 && j < 3
    }

    /// Whether the expansion's prediction at `h_b` has every derivative it needs: `h_b`
    /// equals `H_b0` along each direction not solved.
    #[inline(always)]
    fn covers(&self, h_b: &Square<M>) -> bool {
        M == 3 || self.solved.iter().zip(&Self::DIRECTIONS).all(|(&solved, &ij)| solved || h_b[ij] == self.h_b[ij])
    }

    /// The rest of [`Self::renew`] from the derivatives `dP` along the directions.
    #[inline(always)]
    fn finish(&mut self, b: &BaseBlocks<M, N>, p: &Square<N>, previous: Option<&Self>, derivatives: &[Square<N>; D]) -> bool {
        // Packed row by row over the upper triangle, (r, c) for c >= r.
        for (column, dp) in self.terms.data.0.iter_mut().zip(derivatives) {
            let mut entries = column.iter_mut();
            for r in 0..N {
                // The shorter iterator first: zip asks it before taking an entry.
                for (dp_column, entry) in dp.data.0[r..].iter().zip(entries.by_ref()) {
                    *entry = dp_column[r];
                }
            }
        }
        match previous {
            // Another iteration at the same H_b keeps the curvature seen on the way there.
            Some(prev) if prev.h_b == b.h_b => {
                self.delta = prev.delta;
                self.curvature = prev.curvature;
            }
            Some(prev) => {
                self.delta = b.h_b - prev.h_b;
                for ((o, t), q) in self.curvature.as_mut_slice().iter_mut().zip(self.terms.as_slice()).zip(prev.terms.as_slice()) {
                    *o = t - q;
                }
            }
            None => {
                self.delta = Square::<M>::zeros();
                self.curvature.fill(0.0);
            }
        }
        self.along = Self::along_path(&self.curvature, &self.delta);
        self.delta_sq = norm_squared::<M>(self.delta.as_slice());
        self.h_b = b.h_b;
        self.p = *p;
        true
    }

    /// `P0 + P'[dH] + P''[dH, dH] / 2`, the second derivative taken along the path: with
    /// `dH = a delta + (the rest)`, `P''[dH, dH] ~ a P''[delta, dH]`.
    #[inline(always)]
    fn predict(&self, h_b: &Square<M>) -> Square<N> {
        let dh = sub(h_b, &self.h_b);
        let delta_sq = self.delta_sq;
        let half_a = if delta_sq > 0.0 { 0.5 * dot::<M>(dh.as_slice(), self.delta.as_slice()) / delta_sq } else { 0.0 };
        let c: [f64; D] = std::array::from_fn(|k| dh[Self::DIRECTIONS[k]]);
        // The packed step over the terms' contiguous columns, with fixed bounds throughout
        // (the hot path: nalgebra's general product, iterators and a branchy unpacking cost
        // four times this), a block of entries at a time held in registers across the
        // columns. Columns of a zero coefficient are skipped (a base's translational block,
        // its total mass, stays constant): the step starts at +0 and a sum of two numbers
        // is -0 only when both are, so adding their +-0 products would change no bit.
        let mut step = [0.0; S];
        accumulate_columns(&mut step, &self.terms.data.0, &c, 1.0);
        if Self::PER_DIRECTION_CURVATURE {
            accumulate_columns(&mut step, &self.curvature.data.0, &c, half_a);
        } else {
            // a^2 / 2 with a = 2 half_a.
            let coefficient = 2.0 * half_a * half_a;
            for (entry, along) in step.iter_mut().zip(&self.along) {
                *entry += coefficient * along;
            }
        }
        let mut p = self.p;
        if M == 3 {
            for (column, indices) in p.data.0.iter_mut().zip(&Self::PACKING.1) {
                for (entry, &index) in column.iter_mut().zip(indices) {
                    *entry += step[index];
                }
            }
        } else {
            // The packed row i (entries (i, i..N)) is column i's lower part; P0 is exactly
            // symmetric, so the upper part is its mirror (the same sums).
            let columns = &mut p.data.0;
            let mut start = 0;
            for i in 0..N {
                let row = &step[start..start + N - i];
                for (entry, s) in columns[i][i..].iter_mut().zip(row) {
                    *entry += s;
                }
                start += N - i;
            }
            for j in 0..N {
                for i in 0..j {
                    columns[j][i] = columns[i][j];
                }
            }
        }
        p
    }
}

/// `step[n] += (scale * coefficients[k]) * columns[k][n]` for each `n`, over `k` in order
/// (`scale * c` with `scale = 1` is `c`), skipping the columns of zero coefficients, a block
/// of `step` at a time.
#[inline(always)]
fn accumulate_columns<const S: usize, const D: usize>(step: &mut [f64; S], columns: &[[f64; S]; D], coefficients: &[f64; D], scale: f64) {
    const BLOCK: usize = 8;
    let mut active = [(0usize, 0.0f64); D];
    let mut count = 0;
    for (k, &c) in coefficients.iter().enumerate() {
        if c != 0.0 {
            active[count] = (k, scale * c);
            count += 1;
        }
    }
    let active = &active[..count];
    let mut start = 0;
    while start + BLOCK <= S {
        let mut block: [f64; BLOCK] = step[start..start + BLOCK].try_into().expect("a block of BLOCK entries");
        for &(k, c) in active {
            let column: &[f64; BLOCK] = columns[k][start..start + BLOCK].try_into().expect("a block of BLOCK entries");
            for i in 0..BLOCK {
                block[i] += c * column[i];
            }
        }
        step[start..start + BLOCK].copy_from_slice(&block);
        start += BLOCK;
    }
    for &(k, c) in active {
        for n in start..S {
            step[n] += c * columns[k][n];
        }
    }
}

/// The bound of the module's header on `||P~ - P||_F / ||P||_F` (`P` of `N x N`) from
/// `s0 >= ||L0^-1||`, `drift >= s0 ||L~ - L0||`, `g >= ||G||`, `image >= ||L0^-1(R)||` and
/// `p_norm = ||P~||_F`; infinite when the theorem does not apply.
fn relative_error_bound<const N: usize>(s0: f64, drift: f64, g: f64, image: f64, p_norm: f64, frobenius: bool) -> f64 {
    let contraction = 1.0 - drift;
    let discriminant = contraction * contraction - 4.0 * s0 * g * image;
    // NaN fails too.
    if !(contraction > 0.0 && discriminant > 0.0) {
        return f64::INFINITY;
    }
    // The ball's radius in the proof's norm; a spectral radius bounds the Frobenius error
    // times sqrt(N).
    let radius = 2.0 * image / (contraction + discriminant.sqrt());
    let error = if frobenius { radius } else { (N as f64).sqrt() * 2.0 * image / (contraction + discriminant.sqrt()) };
    if error.is_nan() || error >= p_norm {
        return f64::INFINITY;
    }
    error / (p_norm - error)
}

/// The LQR's Riccati solution tracked along a run: updated as `H_b` (`M x M`) changes, each
/// update proven within `tolerance` (relative, Frobenius norm) of the exact solution, its
/// Lyapunov operators solved by `Op`. The derived sizes `N = 2 M`, `D = M (M + 1) / 2` and
/// `S = N (N + 1) / 2` are checked at compile time: use [`BaseRegulator3`] or
/// [`BaseRegulator6`].
///
/// The operator and the expansion live in boxed slots, each with a spare: a refresh or a
/// Newton step builds into the spare in place and swaps it in on success (the spatial base's
/// operator and expansion are 20 KB and 26 KB, whose moves by value once cost a quarter of
/// its update), and a failure leaves the current ones as they were.
#[derive(Debug, Clone)]
pub struct BaseRegulator<const M: usize, const N: usize, const D: usize, const S: usize, Op> {
    stiffness: Square<M>,
    damping: Square<M>,
    w: f64,
    /// Relative accuracy of `P` proven at every update.
    tolerance: f64,
    blocks: BaseBlocks<M, N>,
    p: Square<N>,
    /// The proven bound on `P`'s relative error.
    error_bound: f64,
    operator: Box<Operator<M, N, Op>>,
    spare_operator: Box<Operator<M, N, Op>>,
    /// The residual whose image under `operator`'s inverse is known (dropped with the operator).
    reference: Option<ResidualReference<M, N>>,
    /// Off the planar base, the reference before `reference` and its Gram entries with it.
    pair: Option<ReferencePair<M, N>>,
    expansion: Box<Expansion<M, N, D, S>>,
    spare_expansion: Box<Expansion<M, N, D, S>>,
    /// Whether a cold expansion presumes `H_b`'s translational block constant (see
    /// [`Expansion::presumed_constant`]); not saved (a restored regulator's cold solves
    /// follow an expansion, which they do not need it for).
    presume_constant: bool,
    pub stats: RiccatiStats,
}

/// The boxed slots a regulator keeps its operators and expansions in, allocated apart from
/// the regulator ([`RegulatorSlots::new`]) so that an owner can allocate them when it is
/// made and solve its first Riccati equation, inside a step, without allocating.
#[derive(Debug, Clone)]
pub struct RegulatorSlots<const M: usize, const N: usize, const D: usize, const S: usize, Op> {
    operator: Box<Operator<M, N, Op>>,
    spare_operator: Box<Operator<M, N, Op>>,
    expansion: Box<Expansion<M, N, D, S>>,
    spare_expansion: Box<Expansion<M, N, D, S>>,
}

impl<const M: usize, const N: usize, const D: usize, const S: usize, Op: SecondOrderOperator<M, N>> RegulatorSlots<M, N, D, S, Op> {
    pub fn new() -> Self {
        RegulatorSlots { operator: Box::new(Operator::unfactored()), spare_operator: Box::new(Operator::unfactored()), expansion: Box::new(Expansion::zeroed()), spare_expansion: Box::new(Expansion::zeroed()) }
    }
}

impl<const M: usize, const N: usize, const D: usize, const S: usize, Op: SecondOrderOperator<M, N>> Default for RegulatorSlots<M, N, D, S, Op> {
    fn default() -> Self {
        Self::new()
    }
}

/// The planar base's regulator: `H_b` 3x3, `P` 6x6, the 15-unknown second-order solver.
pub type BaseRegulator3 = BaseRegulator<3, 6, 6, 21, SecondOrderLyapunov3>;
/// [`BaseRegulator3`]'s slots.
pub type RegulatorSlots3 = RegulatorSlots<3, 6, 6, 21, SecondOrderLyapunov3>;
/// The spatial base's regulator: `H_b` 6x6, `P` 12x12, Bartels-Stewart on the closed loop's
/// Schur form (a factorization costs half the 57-unknown elimination's, and it solves the
/// adjoint equation that the sharp drift needs).
pub type BaseRegulator6 = BaseRegulator<6, 12, 21, 78, PreparedSchurLyapunov<12>>;
/// [`BaseRegulator6`]'s slots.
pub type RegulatorSlots6 = RegulatorSlots<6, 12, 21, 78, PreparedSchurLyapunov<12>>;

/// What the bound takes from a candidate but the drift: `s0`, `g`, the bound on the image of
/// its residual, `||P~||_F` and the bound on its closed loop's rounding.
#[derive(Clone, Copy)]
struct Evidence {
    s0: f64,
    g: f64,
    image: f64,
    p_norm: f64,
    closed_loop_rounding: f64,
}

/// The outcome of judging a candidate.
enum Verdict {
    Proven(f64),
    /// The operator is too far from the candidate's closed loop to judge it.
    Drifted,
    /// The bound exceeds the tolerance, or cannot be formed.
    Unproven,
}

impl<const M: usize, const N: usize, const D: usize, const S: usize, Op: SecondOrderOperator<M, N>> BaseRegulator<M, N, D, S, Op> {
    /// Whether a candidate the drifted operator cannot prove, but a fresh one would within
    /// [`REFRESH_HOPE`] of the tolerance, takes an operator refresh (one factorization)
    /// before a Newton step (a factorization and `D + 2` solves, and a new expansion). The
    /// planar regulator refreshes only once the drift reaches [`MAX_OPERATOR_DRIFT`] (its
    /// recorded runs pin those decisions); on the spatial base a refresh serves most of the
    /// failed proofs at a small part of a Newton step's cost.
    const REFRESH_BEFORE_NEWTON: bool = M != 3;

    /// Whether a cold solve starts from the closed form gain (see [`Self::cold`]); the planar
    /// regulator keeps the damping gain, whose bits its recorded runs pin.
    const CLOSED_FORM_START: bool = M != 3;

    /// Compile-time check of the derived sizes (evaluated where a regulator is made).
    const SIZES: () = assert!(M > 0 && N == 2 * M && D == M * (M + 1) / 2 && S == N * (N + 1) / 2, "BaseRegulator<M, N, D, S, _> needs N = 2 M, D = M (M + 1) / 2 and S = N (N + 1) / 2");

    /// A regulator at `blocks` in `slots` (nothing factored, nothing proven).
    fn unsolved(slots: RegulatorSlots<M, N, D, S, Op>, blocks: BaseBlocks<M, N>, stiffness: &Square<M>, damping: &Square<M>, w: f64, tolerance: f64) -> Self {
        let () = Self::SIZES;
        let RegulatorSlots { operator, spare_operator, expansion, spare_expansion } = slots;
        BaseRegulator {
            stiffness: *stiffness,
            damping: *damping,
            w,
            tolerance,
            blocks,
            p: Square::<N>::zeros(),
            error_bound: f64::INFINITY,
            operator,
            spare_operator,
            reference: None,
            pair: None,
            expansion,
            spare_expansion,
            presume_constant: false,
            stats: RiccatiStats::default(),
        }
    }

    /// Solves cold at `h_b`. `tolerance` is the relative accuracy of `P` kept at every update.
    pub fn new(h_b: &Square<M>, stiffness: &Square<M>, damping: &Square<M>, w: f64, tolerance: f64) -> Result<Self> {
        Self::new_in(RegulatorSlots::new(), h_b, stiffness, damping, w, tolerance)
    }

    /// [`BaseRegulator::new`] in slots allocated before: allocates nothing.
    pub fn new_in(slots: RegulatorSlots<M, N, D, S, Op>, h_b: &Square<M>, stiffness: &Square<M>, damping: &Square<M>, w: f64, tolerance: f64) -> Result<Self> {
        Self::new_in_with(slots, h_b, stiffness, damping, w, tolerance, false)
    }

    /// [`BaseRegulator::new_in`] for the `H_b` of a multibody model, whose translational
    /// block (the total mass) never moves: its cold expansion skips those derivatives
    /// ([`Expansion::presumed_constant`]; a spatial base's 6 of 21 solves, on spatial7 about
    /// 0.1 M instructions of its initialisation). Proven as any other: a prediction that finds
    /// the block moved takes a Newton step.
    pub fn new_in_presuming(slots: RegulatorSlots<M, N, D, S, Op>, h_b: &Square<M>, stiffness: &Square<M>, damping: &Square<M>, w: f64, tolerance: f64) -> Result<Self> {
        Self::new_in_with(slots, h_b, stiffness, damping, w, tolerance, true)
    }

    #[allow(clippy::too_many_arguments)]
    fn new_in_with(slots: RegulatorSlots<M, N, D, S, Op>, h_b: &Square<M>, stiffness: &Square<M>, damping: &Square<M>, w: f64, tolerance: f64, presume_constant: bool) -> Result<Self> {
        let blocks = BaseBlocks::new(h_b, stiffness, damping, w)?;
        let mut reg = Self::unsolved(slots, blocks, stiffness, damping, w, tolerance);
        reg.presume_constant = presume_constant;
        reg.cold(false)?;
        reg.p = reg.expansion.p;
        reg.stats.cold_solves += 1;
        if reg.accept_expansion().is_err() {
            // Not proven (a problem on which the cold solve's refined step fell short of the
            // tolerance): Newton steps from it, as an update's.
            let p = reg.expansion.p;
            reg.newton_from(&p)?;
        }
        Ok(reg)
    }

    /// Drops the references (of an operator replaced).
    fn drop_references(&mut self) {
        self.reference = None;
        self.pair = None;
    }

    /// Makes `reference` the current one; off the planar base the one it replaces becomes
    /// the pair's older one.
    fn take_reference(&mut self, reference: ResidualReference<M, N>) {
        self.pair = match (Operator::<M, N, Op>::FROBENIUS, self.reference.take()) {
            (true, Some(older)) => Some(ReferencePair { residual_dot: blocks_dot(&older.residual, &reference.residual), image_dot: dot::<M>(older.image.as_slice(), reference.image.as_slice()), older }),
            _ => None,
        };
        self.reference = Some(reference);
    }

    /// Makes the spare operator that of `[[0, I], [x, y]]` and swaps it in; `false` (nothing
    /// changed) unless it proves stable.
    fn refactor_operator(&mut self, x: &Square<M>, y: &Square<M>) -> bool {
        if !self.spare_operator.refactor(x, y) {
            return false;
        }
        std::mem::swap(&mut self.operator, &mut self.spare_operator);
        self.drop_references();
        true
    }

    /// A Newton-Kleinman step from `from` at the current blocks: the factored operator of
    /// `from`'s closed loop and the expansion at the step's result (after the current one if
    /// `chained`), swapped in. `false` (nothing changed) when `from` is not provably
    /// stabilizing or a solve fails.
    fn newton_step(&mut self, from: &Square<N>, chained: bool) -> bool {
        self.newton_step_refined(from, chained, false)
    }

    /// [`Self::newton_step`], its result corrected once more through the same factored
    /// operator if `refine`: `P + L0^-1(R(P))` (`L0` of `from`'s closed loop, `R` the
    /// residual), whose error is that of `P` times the operator's relative distance from
    /// `P`'s own (the change from `from` to `P`): the cold solve's last step from a change of
    /// 1e-3 (see [`Self::cold`]) then lands at rounding for one solve instead of a
    /// Newton-Kleinman step.
    fn newton_step_refined(&mut self, from: &Square<N>, chained: bool, refine: bool) -> bool {
        let b = &self.blocks;
        let (x, y) = b.closed_loop(from);
        if !self.spare_operator.refactor(&x, &y) {
            return false;
        }
        // Ac^T P + P Ac + Q + K^T W K = 0, with K^T W K = P G P.
        let p12_g = from.fixed_view::<M, M>(0, M) * b.hi2;
        let p22 = from.fixed_view::<M, M>(M, M);
        let mut m = Square::<N>::zeros();
        m.fixed_view_mut::<M, M>(0, 0).copy_from(&(self.stiffness + p12_g * from.fixed_view::<M, M>(M, 0)));
        let m12 = p12_g * p22;
        m.fixed_view_mut::<M, M>(0, M).copy_from(&m12);
        m.fixed_view_mut::<M, M>(M, 0).copy_from(&m12.transpose());
        m.fixed_view_mut::<M, M>(M, M).copy_from(&(b.h_b + p22 * b.hi2 * p22));
        let Some(mut p) = self.spare_operator.lyapunov.solve(&m) else { return false };
        if refine {
            let (r, _, _) = b.residual_and_closed_loop(&self.stiffness, &p);
            let mut residual = Square::<N>::zeros();
            residual.fixed_view_mut::<M, M>(0, 0).copy_from(&r[0]);
            residual.fixed_view_mut::<M, M>(0, M).copy_from(&r[1]);
            residual.fixed_view_mut::<M, M>(M, 0).copy_from(&r[1].transpose());
            residual.fixed_view_mut::<M, M>(M, M).copy_from(&r[2]);
            // Both terms exactly symmetric, so is their sum.
            let Some(correction) = self.spare_operator.lyapunov.solve(&residual) else { return false };
            p += correction;
        }
        let previous = if chained { Some(&*self.expansion) } else { None };
        let renewed = if Op::HAS_BASIS { self.spare_expansion.renew_in_basis(b, &self.spare_operator, &p, previous, self.presume_constant) } else { self.spare_expansion.renew(b, &self.spare_operator, &p, previous) };
        if !renewed {
            return false;
        }
        std::mem::swap(&mut self.operator, &mut self.spare_operator);
        std::mem::swap(&mut self.expansion, &mut self.spare_expansion);
        self.drop_references();
        true
    }

    /// A cold solve at the current blocks (Newton-Kleinman, [`Care::solve_from_gain`]) and
    /// one more Newton step from it, for the operator and expansion (after the current one if
    /// `chained`). The planar base starts from the damping gain, its steps solved by `Op`, to
    /// a change of 1e-14 (its recorded runs pin those bits); the other sizes from the closed
    /// form gain ([`Care::base_closed_form_gain`]), by Bartels-Stewart on the closed loop's
    /// Schur form ([`Care::solve_from_gain_in`], on the prepared solver's kernels), to a change of 1e-3 (an error of the order of 1e-6), which the
    /// step after squares and its refinement ([`Self::newton_step_refined`]) takes to
    /// rounding. On spatial7: 4 steps and that one, against 13 and one from the damping
    /// gain, and 5 and one before the refinement; the damping gain serves if the closed form
    /// does not.
    fn cold(&mut self, chained: bool) -> Result<()> {
        let b = &self.blocks;
        let care = Care::<N, M>::base(&b.h_b, &self.stiffness, &self.damping, self.w).ok_or_else(|| Error::NotPositiveDefinite { what: "base mass matrix H_b".into() })?;
        let closed_form = if Self::CLOSED_FORM_START {
            // One workspace refactored in place for every step (a prepared solver returned by
            // value from each step moved its 22 KB several times over).
            let mut workspace = PreparedSchurLyapunov::<N>::unfactored();
            care.base_closed_form_gain(&self.damping).and_then(|k0| care.solve_from_gain_in(&k0, COLD_POLISHED_CHANGE, &mut workspace).ok())
        } else {
            None
        };
        let (p, refine) = match closed_form {
            Some((p, _)) => (p, true),
            None => (care.solve_from_gain::<Op>(&care.base_damping_gain())?.0, false),
        };
        if !self.newton_step_refined(&p, chained, refine) {
            return Err(Error::Riccati { reason: "the converged closed loop is not provably stable".into() });
        }
        Ok(())
    }

    /// Judges candidate `p` at the current `H_b` against the current operator.
    fn judge(&self, p: &Square<N>) -> Verdict {
        let (blocks, x, y) = self.blocks.residual_and_closed_loop(&self.stiffness, p);
        self.judge_residual(p, &blocks, &x, &y)
    }

    /// [`Self::judge`] given `p`'s residual blocks and closed loop.
    fn judge_residual(&self, p: &Square<N>, blocks: &[Square<M>; 3], x: &Square<M>, y: &Square<M>) -> Verdict {
        let evidence = self.evidence(p, blocks);
        self.verdict(&evidence, self.operator.drift(x, y, evidence.closed_loop_rounding))
    }

    /// [`Self::judge_residual`] for the update's prediction: off the planar base the drift
    /// is first bounded from the drift point ([`Operator::drift_near`]), and evaluated (the
    /// candidate then the new drift point) only when that bound does not prove the candidate.
    #[inline(always)]
    fn judge_prediction(&mut self, p: &Square<N>, blocks: &[Square<M>; 3], x: &Square<M>, y: &Square<M>) -> Verdict {
        let evidence = self.evidence(p, blocks);
        if !Operator::<M, N, Op>::FROBENIUS {
            return self.verdict(&evidence, self.operator.drift(x, y, evidence.closed_loop_rounding));
        }
        let near = self.verdict(&evidence, self.operator.drift_near(x, y, evidence.closed_loop_rounding));
        if let Verdict::Proven(_) = near {
            return near;
        }
        let drift = self.operator.drift_and_mark(x, y, evidence.closed_loop_rounding);
        self.verdict(&evidence, drift)
    }

    /// What the bound takes from candidate `p` with residual blocks `blocks`, but the drift.
    #[inline(always)]
    fn evidence(&self, p: &Square<N>, blocks: &[Square<M>; 3]) -> Evidence {
        let b = &self.blocks;
        let residual = blocks_norm(blocks);
        let (a_norm, q_norm, g) = (b.a_norm, b.q_norm, b.g);
        let p_norm = norm_squared::<M>(p.as_slice()).sqrt();
        // The computed residual is within `rounding` of the exact one, whose image is then
        // within scale rounding of the computed one's.
        let rounding = ROUNDING_ALLOWANCE * (2.0 * a_norm * p_norm + g * p_norm * p_norm + q_norm);
        // The computed closed loop x = F - Hi2 P21, y = Dm - Hi2 P22 is within this of the
        // exact one (Frobenius; ||x|| + ||y|| <= 2 ||A|| + 2 ||G|| ||P||).
        let closed_loop_rounding = ROUNDING_ALLOWANCE * (2.0 * a_norm + 4.0 * g * p_norm);
        let s0 = self.operator.scale;
        let image = self.operator.image_bound(blocks, residual, self.reference.as_ref(), self.pair.as_ref()) + s0 * rounding;
        Evidence { s0, g, image, p_norm, closed_loop_rounding }
    }

    /// The verdict on the evidence with the operator's drift `drift`.
    #[inline(always)]
    fn verdict(&self, e: &Evidence, drift: f64) -> Verdict {
        let frobenius = Operator::<M, N, Op>::FROBENIUS;
        let Evidence { s0, g, image, p_norm, .. } = *e;
        if drift.is_nan() || drift >= MAX_OPERATOR_DRIFT {
            // Worth a new factorization only if the candidate would prove with it (the inverse
            // and the image change little between nearby closed loops; half the tolerance
            // allows for that).
            let hopeful = relative_error_bound::<N>(s0, 0.0, g, image, p_norm, frobenius);
            return if hopeful <= 0.5 * self.tolerance { Verdict::Drifted } else { Verdict::Unproven };
        }
        let bound = relative_error_bound::<N>(s0, drift, g, image, p_norm, frobenius);
        if bound <= self.tolerance {
            Verdict::Proven(bound)
        } else if Self::REFRESH_BEFORE_NEWTON && relative_error_bound::<N>(s0, 0.0, g, image, p_norm, frobenius) <= REFRESH_HOPE * self.tolerance {
            Verdict::Drifted
        } else {
            Verdict::Unproven
        }
    }

    /// A new operator for the closed loop `(x, y)` reached: anchored ahead of it along the way
    /// the closed loop came since the last anchor, so that the drift first shrinks and lasts
    /// longer before the next factorization; at `(x, y)` itself when that one does not prove
    /// stable or starts too far. `false` when neither proves stable.
    fn refresh_operator(&mut self, x: &Square<M>, y: &Square<M>) -> bool {
        let (x0, y0) = &self.operator.closed_loop;
        let (xa, ya) = (x + (x - x0) * ANCHOR_LEAD, y + (y - y0) * ANCHOR_LEAD);
        let ahead = self.spare_operator.refactor(&xa, &ya) && self.spare_operator.drift(x, y, 0.0) < MAX_LEAD_DRIFT;
        if ahead {
            std::mem::swap(&mut self.operator, &mut self.spare_operator);
            self.drop_references();
        } else if !self.refactor_operator(x, y) {
            return false;
        }
        self.stats.operator_refreshes += 1;
        true
    }

    /// Judges `p`, first factoring the operator at `p`'s closed loop if the current one drifted.
    fn prove(&mut self, p: &Square<N>) -> Option<f64> {
        match self.judge(p) {
            Verdict::Proven(bound) => Some(bound),
            Verdict::Unproven => None,
            Verdict::Drifted => {
                let (x, y) = self.blocks.closed_loop(p);
                if !self.refactor_operator(&x, &y) {
                    return None;
                }
                self.stats.operator_refreshes += 1;
                match self.judge(p) {
                    Verdict::Proven(bound) => Some(bound),
                    _ => None,
                }
            }
        }
    }

    /// Takes the expansion's `P` when it is proven within the tolerance.
    fn accept_expansion(&mut self) -> Result<()> {
        let p = self.expansion.p;
        match self.prove(&p) {
            Some(bound) => {
                self.p = p;
                self.error_bound = bound;
                Ok(())
            }
            None => Err(Error::Riccati { reason: format!("the solution cannot be proven within the tolerance {:e}", self.tolerance) }),
        }
    }

    crate::linalg::isa::avx2_twin! {
        /// Brings `P` to the Riccati solution at `h_b`, proven within the tolerance, as cheaply
        /// as it can: the expansion's prediction, else warm Newton steps from it, else a cold solve.
        pub fn update(&mut self, h_b: &Square<M>) -> Result<()> = update_avx2 / update_inline(self, h_b)
    }

    /// [`Self::update`]'s body, inlined into each of its compiled copies.
    #[inline(always)]
    fn update_inline(&mut self, h_b: &Square<M>) -> Result<()> {
        self.blocks.renew(h_b, &self.stiffness, &self.damping, self.w)?;
        let predicted = self.expansion.predict(h_b);
        if !self.expansion.covers(h_b) {
            return self.newton_from(&predicted);
        }
        let (r, x, y) = self.blocks.residual_and_closed_loop(&self.stiffness, &predicted);
        match self.judge_prediction(&predicted, &r, &x, &y) {
            Verdict::Proven(bound) => {
                self.p = predicted;
                self.error_bound = bound;
                self.stats.predictions += 1;
                Ok(())
            }
            verdict => self.update_unproven(verdict, &predicted, &r, &x, &y),
        }
    }

    crate::linalg::isa::avx2_twin! {
        /// [`Self::update`] once the prediction `predicted` (residual blocks `r`, closed loop
        /// `(x, y)`) did not prove with the current operator and reference: a fresh reference,
        /// after an operator refresh if the verdict is `Drifted`, else Newton steps. Out of
        /// line, so that the proven path stays small.
        #[cold]
        #[inline(never)]
        fn update_unproven(&mut self, verdict: Verdict, predicted: &Square<N>, r: &[Square<M>; 3], x: &Square<M>, y: &Square<M>) -> Result<()> = update_unproven_avx2 / update_unproven_inline(self, verdict, predicted, r, x, y)
    }

    /// [`Self::update_unproven`]'s body, inlined into each of its compiled copies.
    #[inline(always)]
    fn update_unproven_inline(&mut self, verdict: Verdict, predicted: &Square<N>, r: &[Square<M>; 3], x: &Square<M>, y: &Square<M>) -> Result<()> {
        let operator_ready = match verdict {
            Verdict::Drifted => self.refresh_operator(x, y),
            _ => true,
        };
        // The residual's image through the factored operator: a new reference for the bound,
        // with which the prediction itself may prove.
        if operator_ready {
            if let Some(reference) = self.operator.reference(r) {
                self.take_reference(reference);
                self.stats.residual_references += 1;
                if let Verdict::Proven(bound) = self.judge_residual(predicted, r, x, y) {
                    self.p = *predicted;
                    self.error_bound = bound;
                    self.stats.predictions += 1;
                    return Ok(());
                }
            }
        }
        self.newton_from(predicted)
    }

    /// Newton-Kleinman steps from `predicted` at the current blocks, each renewing the
    /// expansion, until one is proven; a cold solve if none is.
    #[cold]
    #[inline(never)]
    fn newton_from(&mut self, predicted: &Square<N>) -> Result<()> {
        let mut from = *predicted;
        for _ in 0..MAX_WARM_ITERATIONS {
            if !self.newton_step(&from, true) {
                break;
            }
            self.stats.warm_iterations += 1;
            from = self.expansion.p;
            if self.accept_expansion().is_ok() {
                return Ok(());
            }
        }
        self.cold(true)?;
        self.stats.cold_solves += 1;
        self.accept_expansion()
    }

    /// The current solution `P`.
    pub fn solution(&self) -> &Square<N> {
        &self.p
    }

    /// The proven bound on the current `P`'s error relative to the exact solution (Frobenius).
    pub fn error_bound(&self) -> f64 {
        self.error_bound
    }

    /// The problem the current `P` solves: `H_b` as last updated (its symmetric part), the
    /// stiffness, the damping and `w` (for independent checks).
    pub fn problem(&self) -> (&Square<M>, &Square<M>, &Square<M>, f64) {
        (&self.blocks.h_b, &self.stiffness, &self.damping, self.w)
    }

    /// The bound the regulator proves for a candidate `p` at the current `H_b` with its
    /// current operator (infinite when it can prove none within the tolerance).
    pub fn error_bound_of(&self, p: &Square<N>) -> f64 {
        match self.judge(p) {
            Verdict::Proven(bound) => bound,
            _ => f64::INFINITY,
        }
    }

    /// Desired base reaction `u* = -W^-1 B^T P x_b = W^-1 H_b^-1 (P_21 q_b + P_22 qd_b)` (eq 35).
    pub fn desired_reaction(&self, q_b: &SVector<f64, M>, qd_b: &SVector<f64, M>) -> SVector<f64, M> {
        let p21 = self.p.fixed_view::<M, M>(M, 0);
        let p22 = self.p.fixed_view::<M, M>(M, M);
        self.blocks.h_inv * (p21 * q_b + p22 * qd_b) / self.w
    }
}

/// Plain-number export/import of the regulator, for saved simulation states. The operator is
/// saved as its closed loop and factored again on import, bitwise the same.
impl<const M: usize, const N: usize, const D: usize, const S: usize, Op: SecondOrderOperator<M, N>> BaseRegulator<M, N, D, S, Op> {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        out.put_all(self.stiffness.as_slice());
        out.put_all(self.damping.as_slice());
        out.put(self.w);
        out.put(self.tolerance);
        out.put_all(self.blocks.h_b.as_slice());
        out.put_all(self.p.as_slice());
        out.put(self.error_bound);
        out.put_all(self.operator.closed_loop.0.as_slice());
        out.put_all(self.operator.closed_loop.1.as_slice());
        let e = &self.expansion;
        // The terms, then the curvature: the columns of one packed `S x 2D` table.
        for m in [e.h_b.as_slice(), e.p.as_slice(), e.terms.as_slice(), e.curvature.as_slice(), e.delta.as_slice()] {
            out.put_all(m);
        }
        // Off the planar base (whose saved states keep their layout), the directions solved.
        if M != 3 {
            for &solved in &e.solved {
                out.put_bool(solved);
            }
        }
        for n in [self.stats.cold_solves, self.stats.warm_iterations, self.stats.operator_refreshes, self.stats.predictions, self.stats.residual_references] {
            out.put_u64(n);
        }
        out.put_bool(self.reference.is_some());
        if let Some(reference) = &self.reference {
            Self::export_reference(reference, out);
        }
        // Off the planar base (whose saved states keep their layout), the pair's older reference.
        if M != 3 {
            out.put_bool(self.pair.is_some());
            if let Some(pair) = &self.pair {
                Self::export_reference(&pair.older, out);
                out.put(pair.residual_dot);
                out.put(pair.image_dot);
            }
        }
    }

    fn export_reference(reference: &ResidualReference<M, N>, out: &mut impl crate::state_io::PlainSink) {
        for block in &reference.residual {
            out.put_all(block.as_slice());
        }
        out.put(reference.norm_sq);
        out.put(reference.image_norm);
        if M != 3 {
            out.put_all(reference.image.as_slice());
            out.put(reference.image_sq);
            out.put(reference.image_error);
        }
    }

    fn import_reference(input: &mut crate::state_io::PlainSource) -> Result<ResidualReference<M, N>> {
        let mut residual = [Square::<M>::zeros(); 3];
        for block in &mut residual {
            input.take_into(block.as_mut_slice())?;
        }
        let (norm_sq, image_norm) = (input.take()?, input.take()?);
        let mut reference = ResidualReference { residual, norm_sq, image_norm, image: Square::<N>::zeros(), image_sq: 0.0, image_error: 0.0 };
        if M != 3 {
            input.take_into(reference.image.as_mut_slice())?;
            reference.image_sq = input.take()?;
            reference.image_error = input.take()?;
        }
        Ok(reference)
    }

    /// Rebuilds a regulator from [`BaseRegulator::export_plain`]'s numbers.
    pub fn import_plain(input: &mut crate::state_io::PlainSource) -> Result<Self> {
        let () = Self::SIZES;
        let mut stiffness = Square::<M>::zeros();
        let mut damping = Square::<M>::zeros();
        input.take_into(stiffness.as_mut_slice())?;
        input.take_into(damping.as_mut_slice())?;
        let w = input.take()?;
        let tolerance = input.take()?;
        let mut h_b = Square::<M>::zeros();
        input.take_into(h_b.as_mut_slice())?;
        let mut p = Square::<N>::zeros();
        input.take_into(p.as_mut_slice())?;
        let error_bound = input.take()?;
        let (mut x, mut y) = (Square::<M>::zeros(), Square::<M>::zeros());
        input.take_into(x.as_mut_slice())?;
        input.take_into(y.as_mut_slice())?;
        let mut e = Box::new(Expansion::<M, N, D, S>::zeroed());
        input.take_into(e.h_b.as_mut_slice())?;
        input.take_into(e.p.as_mut_slice())?;
        input.take_into(e.terms.as_mut_slice())?;
        input.take_into(e.curvature.as_mut_slice())?;
        input.take_into(e.delta.as_mut_slice())?;
        if M != 3 {
            for solved in &mut e.solved {
                *solved = input.take_bool()?;
            }
        }
        e.along = Expansion::<M, N, D, S>::along_path(&e.curvature, &e.delta);
        e.delta_sq = norm_squared::<M>(e.delta.as_slice());
        let stats = RiccatiStats {
            cold_solves: input.take_u64()?,
            warm_iterations: input.take_u64()?,
            operator_refreshes: input.take_u64()?,
            predictions: input.take_u64()?,
            residual_references: input.take_u64()?,
        };
        let reference = if input.take_bool()? { Some(Self::import_reference(input)?) } else { None };
        let pair = if M != 3 && input.take_bool()? {
            let older = Self::import_reference(input)?;
            Some(ReferencePair { older, residual_dot: input.take()?, image_dot: input.take()? })
        } else {
            None
        };
        let blocks = BaseBlocks::new(&h_b, &stiffness, &damping, w)?;
        let mut reg = Self::unsolved(RegulatorSlots::new(), blocks, &stiffness, &damping, w, tolerance);
        if !reg.operator.refactor(&x, &y) {
            return Err(Error::InvalidParameter { name: "saved state".into(), reason: "the LQR regulator's closed loop is not stable".into() });
        }
        reg.p = p;
        reg.error_bound = error_bound;
        reg.reference = reference;
        reg.pair = pair;
        reg.expansion = e;
        reg.stats = stats;
        Ok(reg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_tables_follow_the_planar_orders() {
        assert_eq!(directions::<3, 6>(), [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]);
        let six = directions::<6, 21>();
        assert_eq!(&six[..7], &[(0, 0), (1, 1), (2, 2), (3, 3), (4, 4), (5, 5), (0, 1)]);
        assert_eq!(six[20], (4, 5));
        let (pairs, index) = packing::<6, 21>();
        assert_eq!(&pairs[..7], &[(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (0, 5), (1, 1)]);
        assert_eq!((index[5][5], index[3][1], index[1][3]), (20, 8, 8));
        let (pairs, index) = packing::<12, 78>();
        assert_eq!((pairs[77], index[11][11], index[0][11], index[11][0]), ((11, 11), 77, 11, 11));
    }

    /// A stable spatial closed loop `[[0, I], [x, y]]` moved along a curved path by `t`.
    fn spatial_closed_loop(t: f64) -> (Square<6>, Square<6>) {
        let (mut x, mut y) = (Square::<6>::zeros(), Square::<6>::zeros());
        for i in 0..6 {
            x[(i, i)] = -(1.0 + i as f64);
            y[(i, i)] = -(0.6 + 0.1 * i as f64);
            for j in 0..6 {
                let a = ((i * 7 + j * 3) % 5) as f64 - 2.0;
                let b = ((i * 2 + j * 5) % 7) as f64 - 3.0;
                x[(i, j)] += 0.05 * a * t + 0.4 * b * t * t;
                y[(i, j)] += 0.03 * b * t - 0.2 * a * t * t;
            }
        }
        (x, y)
    }

    /// The bound from the drift point is a bound on the same quantity as the sharp drift:
    /// never below it (nor below the drift of the computed `Gamma` itself), and close to it
    /// while the closed loop moves along a line through the anchor.
    #[test]
    fn drift_near_never_below_the_sharp_drift() {
        let (x0, y0) = spatial_closed_loop(0.0);
        let mut op = Operator::<6, 12, PreparedSchurLyapunov<12>>::unfactored();
        assert!(op.refactor(&x0, &y0));
        let gamma = op.lyapunov.solve_adjoint(&Square::<12>::identity()).expect("the adjoint solve");
        let mut worst_after_mark: f64 = 0.0;
        for step in 1..=400 {
            let (x, y) = spatial_closed_loop(step as f64 * 2e-3);
            for rounding in [0.0, 1e-13, 1e-9] {
                let sharp = op.drift(&x, &y, rounding);
                let near = op.drift_near(&x, &y, rounding);
                // t = tr(V Gamma V^T) directly.
                let v = op.offset(&x, &y);
                let mut v_full = SMatrix::<f64, 6, 12>::zeros();
                for (c, column) in v.iter().enumerate() {
                    for (r, value) in column.iter().enumerate() {
                        v_full[(r, c)] = *value;
                    }
                }
                let t = (v_full * gamma * v_full.transpose()).trace();
                let direct = (op.inverse_norm.sqrt() + op.adjoint_norm.sqrt()) * t.max(0.0).sqrt();
                assert!(near >= sharp, "step {step}: near {near:e} below the sharp drift {sharp:e}");
                assert!(sharp >= direct, "step {step}: sharp {sharp:e} below the direct drift {direct:e}");
                if rounding == 0.0 && step % 10 == 1 && step > 100 {
                    worst_after_mark = worst_after_mark.max(near / sharp);
                }
            }
            if step % 10 == 0 {
                let sharp = op.drift(&x, &y, 0.0);
                assert_eq!(op.drift_and_mark(&x, &y, 0.0), sharp);
                // At the drift point itself the bound is the sharp one, up to its rounding.
                let near = op.drift_near(&x, &y, 0.0);
                assert!(near >= sharp && near <= sharp * (1.0 + 1e-9), "{near:e} vs {sharp:e}");
            }
        }
        // One step past a drift point on the curved path, within a few percent of the sharp
        // drift (0.73 % when written).
        println!("near / sharp one step past a drift point: up to {worst_after_mark}");
        assert!(worst_after_mark < 1.05, "near / sharp up to {worst_after_mark}");
    }

    /// The bound through a pair of references is a bound: never below `||L0^-1(R)||_F` of
    /// the residual solved directly, for residuals on and off the pair's span, and, for
    /// residuals that turn in that span, far tighter than the newer reference alone.
    #[test]
    fn a_pair_of_references_bounds_the_image() {
        let (x0, y0) = spatial_closed_loop(0.0);
        let mut op = Operator::<6, 12, PreparedSchurLyapunov<12>>::unfactored();
        assert!(op.refactor(&x0, &y0));
        let symmetric = |seed: usize| Square::<6>::from_fn(|i, j| (((i + j) * 7 + seed * 3 + i * j) % 11) as f64 - 5.0);
        let any = |seed: usize| Square::<6>::from_fn(|i, j| ((i * 5 + j * 3 + seed) % 7) as f64 - 3.0);
        // R(t) = A + t B + t^2 C / 100: on the pair's span up to the small C. (Written, the pair
        // bounded within 5 % of the image, the newer reference alone within 2-4.3 times.)
        let residual = |t: f64| -> [Square<6>; 3] { [symmetric(1) + symmetric(2) * t + symmetric(3) * (0.01 * t * t), any(1) + any(2) * t + any(3) * (0.01 * t * t), symmetric(4) + symmetric(5) * t + symmetric(6) * (0.01 * t * t)] };
        let (older, newer) = (op.reference(&residual(0.0)).unwrap(), op.reference(&residual(1.0)).unwrap());
        let pair = ReferencePair { residual_dot: blocks_dot(&older.residual, &newer.residual), image_dot: dot::<6>(older.image.as_slice(), newer.image.as_slice()), older };
        for t in [-1.0, 0.0, 0.5, 1.0, 2.0, 4.0] {
            let r = residual(t);
            let r_norm = blocks_norm(&r);
            let mut minus_r = Square::<12>::zeros();
            minus_r.fixed_view_mut::<6, 6>(0, 0).copy_from(&-r[0]);
            minus_r.fixed_view_mut::<6, 6>(0, 6).copy_from(&-r[1]);
            minus_r.fixed_view_mut::<6, 6>(6, 0).copy_from(&-r[1].transpose());
            minus_r.fixed_view_mut::<6, 6>(6, 6).copy_from(&-r[2]);
            let image = op.lyapunov.solve(&minus_r).unwrap().norm();
            let through_pair = op.image_bound(&r, r_norm, Some(&newer), Some(&pair));
            let through_newer = op.image_bound(&r, r_norm, Some(&newer), None);
            println!("t {t}: image {image:e}, pair {through_pair:e}, newer {through_newer:e}, plain {:e}", op.scale * r_norm);
            assert!(through_pair >= image, "t {t}: the pair's bound {through_pair:e} below the image {image:e}");
            assert!(through_pair <= 1.2 * image, "t {t}: the pair's bound {through_pair:e} loose against the image {image:e}");
            if t != 1.0 {
                assert!(through_pair < 0.6 * through_newer, "t {t}: the pair {through_pair:e} against the newer reference alone {through_newer:e}");
            }
        }
    }

    /// The expansion built in the solver's own basis (outer products entering through `U^T`
    /// of their vectors) has the derivatives of the one built by congruences, up to rounding,
    /// damped or not.
    #[test]
    fn expansion_in_the_solver_basis_matches_the_congruences() {
        let mut h_b = Square::<6>::identity() * 3.0;
        for i in 0..6 {
            for j in 0..6 {
                h_b[(i, j)] += 0.05 * (((i + 2 * j) % 5) as f64 - 2.0) + 0.05 * (((j + 2 * i) % 5) as f64 - 2.0);
            }
        }
        let k = Square::<6>::from_fn(|i, j| if i == j { 100.0 + 10.0 * i as f64 } else { 0.0 });
        for d in [Square::<6>::zeros(), k * 0.01] {
            let b = BaseBlocks::<6, 12>::new(&h_b, &k, &d, 0.5).unwrap();
            let care = Care::<12, 6>::base(&h_b, &k, &d, 0.5).unwrap();
            let (p, _) = care.solve_from_gain::<PreparedSchurLyapunov<12>>(&care.base_damping_gain()).unwrap();
            let (x, y) = b.closed_loop(&p);
            let mut op = Operator::<6, 12, PreparedSchurLyapunov<12>>::unfactored();
            assert!(op.refactor(&x, &y));
            let (mut by_congruence, mut in_basis) = (Expansion::<6, 12, 21, 78>::zeroed(), Expansion::<6, 12, 21, 78>::zeroed());
            assert!(by_congruence.renew(&b, &op, &p, None));
            assert!(in_basis.renew_in_basis(&b, &op, &p, None, false));
            let difference = (by_congruence.terms - in_basis.terms).norm() / by_congruence.terms.norm();
            assert!(difference < 1e-12, "damping {}: the derivatives differ by {difference:e}", d[(0, 0)]);
            assert_eq!(by_congruence.p, in_basis.p);
        }
    }
}
