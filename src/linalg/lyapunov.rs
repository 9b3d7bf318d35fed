//! Lyapunov equations `Ac^T X + X Ac + M = 0` (symmetric `M`, `X`) for the Newton-Kleinman
//! steps of [`crate::linalg::care`], by two solvers behind one interface
//! ([`LyapunovOperator`]):
//!
//! - [`SchurLyapunov`], any stable `Ac` of `N` states: Bartels-Stewart on its real Schur form
//!   ([`RealSchur`]), `O(N^3)`. The coupled law's closed loops (12 to 26 states).
//! - [`SecondOrderLyapunov`], the closed loops `[[0, I], [X, Y]]` of a second-order system
//!   of half size `M` whose input acts on the rates alone (the base's, `M` = 3 planar or 6
//!   spatial): the block structure leaves `M^2 + M (M + 1) / 2` unknowns instead of
//!   `M (2 M + 1)`, eliminated once by a fixed-size LU ([`LuFactors`]) on the stack, after
//!   which every right-hand side costs a back-substitution. For these sizes that beats
//!   Bartels-Stewart, which needs a Schur form first, and the LQR regulator solves many
//!   right-hand sides per factorization.
//! - [`PreparedSchurLyapunov`], Bartels-Stewart with each block pair's small system inverted
//!   once per Schur form, for many right-hand sides, and the adjoint equation
//!   `Ac X + X Ac^T + M = 0` on the same form. The spatial base's anchors: at 12 states a
//!   Schur form costs half the 57-unknown elimination, and the regulator's sharp drift needs
//!   the adjoint.
//!
//! [`SecondOrderOperator`] is what the LQR regulator asks of its solver: the base's loops
//! factored again in place as they move.
//!
//! Everything is fixed-size on the stack: the solvers run inside control steps, where
//! nothing may allocate.

use nalgebra::SMatrix;

use crate::linalg::schur::RealSchur;

/// The Lyapunov operator `L(X) = Ac^T X + X Ac` of one closed loop, prepared once for many
/// right-hand sides.
pub trait LyapunovOperator<const N: usize>: Sized {
    /// Prepares the operator of `closed_loop`; `None` when this solver cannot (its structure
    /// is not the solver's, the operator is singular, or the solver requires a stable loop
    /// and this one is not).
    fn factor(closed_loop: &SMatrix<f64, N, N>) -> Option<Self>;

    /// The symmetric `X` with `Ac^T X + X Ac + m = 0`; `None` if it is not finite.
    fn solve(&self, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>>;
}

/// Solves `A^T X + X A + M = 0` for symmetric `M` given `A = U T U^T` (Bartels-Stewart:
/// `T^T Y + Y T = -U^T M U` block by block, `X = U Y U^T`). `None` when `A` has eigenvalues
/// with `a + b = 0` (the operator is singular).
pub fn solve_schur<const N: usize>(schur: &RealSchur<N>, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    let c = schur.u.transpose() * m * schur.u;
    let y = solve_quasi_triangular(&schur.t, &c)?;
    let x = schur.u * y * schur.u.transpose();
    let x = (x + x.transpose()) * 0.5;
    x.as_slice().iter().all(|v| v.is_finite()).then_some(x)
}

/// Solves `Ac^T X + X Ac + M = 0` for any `Ac` (stable or not) whose operator is regular,
/// by Bartels-Stewart; `None` when the Schur form does not converge or the operator is
/// singular (eigenvalues `a + b = 0`).
pub fn solve<const N: usize>(ac: &SMatrix<f64, N, N>, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    solve_schur(&RealSchur::new(ac)?, m)
}

/// `T^T Y + Y T + C = 0` for quasi-upper-triangular `T` (blocks as in [`RealSchur::blocks`])
/// and symmetric `C`; `Y` is symmetric, so only the blocks on and above the diagonal are solved.
pub fn solve_quasi_triangular<const N: usize>(t: &SMatrix<f64, N, N>, c: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    let mut blocks = [(0usize, 0usize); N];
    let mut count = 0;
    let mut i = 0;
    while i < N {
        let size = if i + 1 < N && t[(i + 1, i)] != 0.0 { 2 } else { 1 };
        blocks[count] = (i, size);
        count += 1;
        i += size;
    }
    let mut y = SMatrix::<f64, N, N>::zeros();
    for bi in 0..count {
        let (is, isz) = blocks[bi];
        for &(js, jsz) in &blocks[bi..count] {
            // Right-hand side: -C_ij - sum_{r < is} T_ri^T Y_rj - sum_{r < js} Y_ir T_rj.
            let mut rhs = [[0.0; 2]; 2];
            for (a, row) in rhs.iter_mut().enumerate().take(isz) {
                for (b, entry) in row.iter_mut().enumerate().take(jsz) {
                    let (i, j) = (is + a, js + b);
                    let earlier_rows: f64 = (0..is).map(|r| t[(r, i)] * y[(r, j)]).sum();
                    let earlier_columns: f64 = (0..js).map(|r| y[(i, r)] * t[(r, j)]).sum();
                    *entry = -c[(i, j)] - earlier_rows - earlier_columns;
                }
            }
            let block = solve_small_sylvester(t, (is, isz), (js, jsz), rhs)?;
            for a in 0..isz {
                for b in 0..jsz {
                    y[(is + a, js + b)] = block[a][b];
                    y[(js + b, is + a)] = block[a][b];
                }
            }
        }
    }
    Some(y)
}

/// `T_ii^T Y + Y T_jj = rhs` for one block pair (at most 2x2 unknowns), by Gaussian
/// elimination with partial pivoting on its Kronecker form.
fn solve_small_sylvester<const N: usize>(t: &SMatrix<f64, N, N>, (is, isz): (usize, usize), (js, jsz): (usize, usize), rhs: [[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let n = isz * jsz;
    let mut op = [[0.0; 4]; 4];
    let mut x = [0.0; 4];
    for a in 0..isz {
        for b in 0..jsz {
            let row = a * jsz + b;
            x[row] = rhs[a][b];
            for p in 0..isz {
                op[row][p * jsz + b] += t[(is + p, is + a)];
            }
            for q in 0..jsz {
                op[row][a * jsz + q] += t[(js + q, js + b)];
            }
        }
    }
    for k in 0..n {
        let pivot = (k..n).max_by(|&r, &s| op[r][k].abs().total_cmp(&op[s][k].abs()))?;
        let largest = op[pivot][k].abs();
        if largest.is_nan() || largest == 0.0 {
            return None;
        }
        op.swap(k, pivot);
        x.swap(k, pivot);
        let pivot_row = op[k];
        for r in k + 1..n {
            let f = op[r][k] / pivot_row[k];
            for (entry, p) in op[r].iter_mut().zip(pivot_row).skip(k).take(n - k) {
                *entry -= f * p;
            }
            x[r] -= f * x[k];
        }
    }
    for k in (0..n).rev() {
        let mut s = x[k];
        for c in k + 1..n {
            s -= op[k][c] * x[c];
        }
        x[k] = s / op[k][k];
    }
    let mut out = [[0.0; 2]; 2];
    for a in 0..isz {
        for b in 0..jsz {
            out[a][b] = x[a * jsz + b];
        }
    }
    Some(out)
}

/// Bartels-Stewart's operator: the closed loop's real Schur form, for a closed loop proven
/// stable (spectral abscissa below zero) by it.
#[derive(Debug, Clone, Copy)]
pub struct SchurLyapunov<const N: usize> {
    pub schur: RealSchur<N>,
}

impl<const N: usize> LyapunovOperator<N> for SchurLyapunov<N> {
    /// `None` unless the Schur form converges and shows `closed_loop` stable.
    fn factor(closed_loop: &SMatrix<f64, N, N>) -> Option<Self> {
        let schur = RealSchur::new(closed_loop)?;
        let abscissa = schur.spectral_abscissa();
        if abscissa.is_nan() || abscissa >= 0.0 {
            return None;
        }
        Some(SchurLyapunov { schur })
    }

    fn solve(&self, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
        solve_schur(&self.schur, m)
    }
}

/// A Lyapunov operator of the base's closed loops `Ac = [[0, I], [X, Y]]` (`M x M` blocks,
/// `N = 2 M` states), kept in one place and factored again there as the loop moves, for many
/// right-hand sides per factorization (the LQR regulator's anchors and Newton steps).
pub trait SecondOrderOperator<const M: usize, const N: usize>: LyapunovOperator<N> + Clone {
    /// Storage for [`Self::refactor`], not factored yet.
    fn unfactored() -> Self;

    /// Factors the operator of `[[0, I], [x, y]]` in place; `false` when this solver cannot
    /// (the factors are then unusable until the next success).
    fn refactor(&mut self, x: &SMatrix<f64, M, M>, y: &SMatrix<f64, M, M>) -> bool;

    /// Overwrites each of the `K` right-hand sides `m` with its `X` (`Ac^T X + X Ac + m = 0`);
    /// `false` if any is not finite.
    fn solve_many_in_place<const K: usize>(&self, ms: &mut [SMatrix<f64, N, N>; K]) -> bool;

    /// The symmetric `X` with `Ac X + X Ac^T + m = 0`, the adjoint equation; `None` when this
    /// solver has none or `X` is not finite.
    fn solve_adjoint(&self, _m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
        None
    }

    /// Whether the solver works in an orthogonal basis `U` of its own ([`Self::basis_vector`],
    /// [`Self::solve_in_basis`]): a right-hand side of low rank then enters it for a few
    /// vector products instead of the congruence `U^T M U`.
    const HAS_BASIS: bool = false;

    /// `U^T v` (only where [`Self::HAS_BASIS`]).
    fn basis_vector(&self, _v: &[f64; N]) -> [f64; N] {
        unreachable!("the solver has no basis of its own")
    }

    /// The `X` of `Ac^T X + X Ac + M = 0` given `c = U^T M U` by columns (symmetric; only
    /// where [`Self::HAS_BASIS`]); `None` if it is not finite.
    fn solve_in_basis(&self, _c: &[[f64; N]; N]) -> Option<SMatrix<f64, N, N>> {
        unreachable!("the solver has no basis of its own")
    }
}

impl<const M: usize, const N: usize, const L: usize> SecondOrderOperator<M, N> for SecondOrderLyapunov<M, N, L> {
    fn unfactored() -> Self {
        SecondOrderLyapunov::unfactored()
    }

    fn refactor(&mut self, x: &SMatrix<f64, M, M>, y: &SMatrix<f64, M, M>) -> bool {
        SecondOrderLyapunov::refactor(self, x, y)
    }

    fn solve_many_in_place<const K: usize>(&self, ms: &mut [SMatrix<f64, N, N>; K]) -> bool {
        match self.solve_many(ms) {
            Some(xs) => {
                *ms = xs;
                true
            }
            None => false,
        }
    }
}

/// Bartels-Stewart prepared for many right-hand sides on one closed loop `Ac = U T U^T`:
/// the inverse of each block pair's small Sylvester operator `Y -> T_II^T Y + Y T_JJ` (at
/// most 4 x 4) is computed with the Schur form, so that a solve costs the congruences with
/// `U` and one substitution sweep. It also solves the adjoint equation
/// `Ac X + X Ac^T + M = 0` on the same form (`T Y + Y T^T`, whose block operators are the
/// transposes of those), and refactors in place.
///
/// On the spatial base's 12-state loops a factorization costs about half the 57-unknown
/// elimination of [`SecondOrderLyapunov6`], a solve about as much as its back-substitution.
#[derive(Debug, Clone)]
pub struct PreparedSchurLyapunov<const N: usize> {
    /// `U`, `U^T` and `T`, by columns (`u[c][r]` is `U[(r, c)]`).
    u: [[f64; N]; N],
    ut: [[f64; N]; N],
    t: [[f64; N]; N],
    /// The diagonal blocks of `T`, `(first index, size)`, `count` of them.
    blocks: [(usize, usize); N],
    count: usize,
    /// For blocks `I <= J`, `[I][J]`: the inverse of `Y -> T_II^T Y + Y T_JJ` on `Y`'s
    /// entries `(a, b)` in the slots `2 a + b` (row-major 4 x 4; the slots of a 1 x 1 block's
    /// missing row or column hold zeros).
    pair_inverse: [[[[f64; 4]; 4]; N]; N],
}

/// The inverse of the Kronecker form of `Y -> A Y + Y B` for `A` of `p x p`, `B` of `q x q`
/// (`p, q <= 2`) on `Y`'s entries `(a, b)` in the slots `2 a + b`, by Gauss-Jordan
/// elimination with partial pivoting; the unused slots' rows and columns are zero. `None`
/// when singular.
#[inline(always)]
fn small_sylvester_inverse(a: &[[f64; 2]; 2], p: usize, b: &[[f64; 2]; 2], q: usize) -> Option<[[f64; 4]; 4]> {
    // The unused slots carry the identity through the elimination.
    let mut k = [[0.0; 4]; 4];
    let mut used = [false; 4];
    for i in 0..p {
        for j in 0..q {
            let row = 2 * i + j;
            used[row] = true;
            for c in 0..p {
                k[row][2 * c + j] += a[i][c];
            }
            for d in 0..q {
                k[row][2 * i + d] += b[d][j];
            }
        }
    }
    let mut inv = [[0.0; 4]; 4];
    for i in 0..4 {
        inv[i][i] = 1.0;
        if !used[i] {
            k[i][i] = 1.0;
        }
    }
    for col in 0..4 {
        let mut pivot = col;
        for r in col + 1..4 {
            if k[r][col].abs() > k[pivot][col].abs() {
                pivot = r;
            }
        }
        let largest = k[pivot][col].abs();
        if largest.is_nan() || largest == 0.0 {
            return None;
        }
        k.swap(col, pivot);
        inv.swap(col, pivot);
        let scale = 1.0 / k[col][col];
        for c in 0..4 {
            k[col][c] *= scale;
            inv[col][c] *= scale;
        }
        for r in 0..4 {
            if r != col {
                let f = k[r][col];
                for c in 0..4 {
                    k[r][c] -= f * k[col][c];
                    inv[r][c] -= f * inv[col][c];
                }
            }
        }
    }
    for i in 0..4 {
        if !used[i] {
            inv[i] = [0.0; 4];
            for row in inv.iter_mut() {
                row[i] = 0.0;
            }
        }
    }
    inv.iter().flatten().all(|v| v.is_finite()).then_some(inv)
}

impl<const N: usize> PreparedSchurLyapunov<N> {
    /// Storage for [`Self::refactor_closed_loop`], not factored yet.
    pub fn unfactored() -> Self {
        PreparedSchurLyapunov { u: [[0.0; N]; N], ut: [[0.0; N]; N], t: [[0.0; N]; N], blocks: [(0, 0); N], count: 0, pair_inverse: [[[[0.0; 4]; 4]; N]; N] }
    }

    crate::linalg::isa::avx2_twin! {
        /// Prepares the operator of `ac` in place; `false` when its Schur form does not converge
        /// or the operator is singular (two eigenvalues with `a + b = 0`).
        pub fn refactor_closed_loop(&mut self, ac: &SMatrix<f64, N, N>) -> bool = refactor_closed_loop_avx2 / refactor_closed_loop_inline(self, ac)
    }

    /// [`Self::refactor_closed_loop`]'s body, inlined into each of its compiled copies.
    #[inline(always)]
    fn refactor_closed_loop_inline(&mut self, ac: &SMatrix<f64, N, N>) -> bool {
        let Some(schur) = RealSchur::new(ac) else { return false };
        self.u = schur.u.data.0;
        self.ut = schur.u.transpose().data.0;
        self.t = schur.t.data.0;
        self.count = 0;
        for block in schur.blocks() {
            self.blocks[self.count] = block;
            self.count += 1;
        }
        for bi in 0..self.count {
            let a = self.diagonal_block(bi, true);
            let p = self.blocks[bi].1;
            for bj in bi..self.count {
                let b = self.diagonal_block(bj, false);
                match small_sylvester_inverse(&a, p, &b, self.blocks[bj].1) {
                    Some(inverse) => self.pair_inverse[bi][bj] = inverse,
                    None => return false,
                }
            }
        }
        true
    }

    /// The diagonal block `T_II` of block `i` (transposed if `transpose`) in a 2 x 2 array.
    fn diagonal_block(&self, i: usize, transpose: bool) -> [[f64; 2]; 2] {
        let (start, size) = self.blocks[i];
        let mut out = [[0.0; 2]; 2];
        for (r, row) in out.iter_mut().enumerate().take(size) {
            for (c, entry) in row.iter_mut().enumerate().take(size) {
                // t[c][r] is T[(r, c)].
                *entry = if transpose { self.t[start + r][start + c] } else { self.t[start + c][start + r] };
            }
        }
        out
    }

    /// `a b` for matrices by columns.
    #[inline(always)]
    fn product(a: &[[f64; N]; N], b: &[[f64; N]; N]) -> [[f64; N]; N] {
        let mut out = [[0.0; N]; N];
        for (oj, bj) in out.iter_mut().zip(b) {
            for (ak, &bkj) in a.iter().zip(bj) {
                for (o, v) in oj.iter_mut().zip(ak) {
                    *o += v * bkj;
                }
            }
        }
        out
    }

    /// `a b` on and above the diagonal, each entry summed as in [`Self::product`]: column
    /// `j` in rows `0..=j` rounded up to whole blocks of four (fixed lengths keep the sums
    /// in vector registers; a row range of varying length cost more than the whole product).
    #[inline(always)]
    fn product_upper(a: &[[f64; N]; N], b: &[[f64; N]; N]) -> [[f64; N]; N] {
        const BLOCK: usize = 4;
        if N % BLOCK != 0 {
            return Self::product(a, b);
        }
        let mut out = [[0.0; N]; N];
        for (j, (oj, bj)) in out.iter_mut().zip(b).enumerate() {
            for start in (0..=j / BLOCK).map(|c| c * BLOCK) {
                let mut block = [0.0; BLOCK];
                for (ak, &bkj) in a.iter().zip(bj) {
                    for i in 0..BLOCK {
                        block[i] += ak[start + i] * bkj;
                    }
                }
                oj[start..start + BLOCK].copy_from_slice(&block);
            }
        }
        out
    }

    /// `U^T m U` (symmetric `m`), by columns, exactly symmetric (the upper triangle mirrored,
    /// so that the lower one is not computed).
    #[inline(always)]
    fn to_schur_basis(&self, m: &[[f64; N]; N]) -> [[f64; N]; N] {
        let mut c = Self::product_upper(&self.ut, &Self::product(m, &self.u));
        mirror_upper(&mut c);
        c
    }

    /// `U y U^T` (symmetric `y`), exactly symmetric (likewise).
    #[inline(always)]
    fn from_schur_basis(&self, y: &[[f64; N]; N]) -> SMatrix<f64, N, N> {
        let mut x = Self::product_upper(&Self::product(&self.u, y), &self.ut);
        mirror_upper(&mut x);
        SMatrix::from_data(nalgebra::ArrayStorage(x))
    }

    /// `T^T Y + Y T + c = 0` (`T^T Y + Y T^T + c` if `adjoint`... see [`Self::solve_triangular_adjoint`]) for symmetric `c` (by columns) with the prepared block inverses.
    #[inline(always)]
    fn solve_triangular(&self, c: &[[f64; N]; N]) -> [[f64; N]; N] {
        let t = &self.t;
        let mut y = [[0.0; N]; N];
        for bi in 0..self.count {
            let (is, isz) = self.blocks[bi];
            let (i0, i1) = (is, is + isz - 1);
            for bj in bi..self.count {
                let (js, jsz) = self.blocks[bj];
                let (j0, j1) = (js, js + jsz - 1);
                // -C_ij - sum_{r < is} T[r, i] Y[r, j] - sum_{r < js} Y[r, i] T[r, j] (Y
                // symmetric) for the block's (up to) four entries at once.
                let mut s = [0.0; 4];
                block_dots(&mut s, (&t[i0], &t[i1]), (&y[j0], &y[j1]), is);
                block_dots(&mut s, (&y[i0], &y[i1]), (&t[j0], &t[j1]), js);
                let rhs = [-c[j0][i0] - s[0], -c[j1][i0] - s[1], -c[j0][i1] - s[2], -c[j1][i1] - s[3]];
                let inverse = &self.pair_inverse[bi][bj];
                let mut v = [0.0; 4];
                for (vk, row) in v.iter_mut().zip(inverse) {
                    *vk = row[0] * rhs[0] + row[1] * rhs[1] + row[2] * rhs[2] + row[3] * rhs[3];
                }
                // Slot 2 a + b is entry (i0 + a, j0 + b); a 1 x 1 block writes its one entry last.
                for (slot, &(a, b)) in [(0usize, 0usize), (0, 1), (1, 0), (1, 1)].iter().enumerate().rev() {
                    if a < isz && b < jsz {
                        let (i, j) = (is + a, js + b);
                        y[j][i] = v[slot];
                        y[i][j] = v[slot];
                    }
                }
            }
        }
        y
    }

    /// `T Y + Y T^T + c = 0` for symmetric `c` (by columns), from the last block up; the
    /// block operators `Y -> T_II Y + Y T_JJ^T` are the transposes of the prepared ones.
    #[inline(always)]
    fn solve_triangular_adjoint(&self, c: &[[f64; N]; N]) -> [[f64; N]; N] {
        let t = &self.t;
        let mut y = [[0.0; N]; N];
        for bi in (0..self.count).rev() {
            let (is, isz) = self.blocks[bi];
            for bj in (bi..self.count).rev() {
                let (js, jsz) = self.blocks[bj];
                // -C_ij - sum_{r >= is + isz} T[i, r] Y[r, j] - sum_{r >= js + jsz} Y[i, r] T[j, r].
                let mut rhs = [0.0; 4];
                for a in 0..isz {
                    for b in 0..jsz {
                        let (i, j) = (is + a, js + b);
                        let mut v = -c[j][i];
                        for r in is + isz..N {
                            v -= t[r][i] * y[j][r];
                        }
                        for r in js + jsz..N {
                            v -= y[r][i] * t[r][j];
                        }
                        rhs[2 * a + b] = v;
                    }
                }
                let inverse = &self.pair_inverse[bi][bj];
                for a in 0..isz {
                    for b in 0..jsz {
                        let slot = 2 * a + b;
                        let v = inverse[0][slot] * rhs[0] + inverse[1][slot] * rhs[1] + inverse[2][slot] * rhs[2] + inverse[3][slot] * rhs[3];
                        let (i, j) = (is + a, js + b);
                        y[j][i] = v;
                        y[i][j] = v;
                    }
                }
            }
        }
        y
    }

    /// `U^T m U` as [`Self::to_schur_basis`] gives it, for `m = I` without its first product
    /// (`I U` is `U`).
    #[inline(always)]
    fn in_schur_basis(&self, m: &SMatrix<f64, N, N>) -> [[f64; N]; N] {
        if *m == SMatrix::<f64, N, N>::identity() {
            let mut c = Self::product_upper(&self.ut, &self.u);
            mirror_upper(&mut c);
            return c;
        }
        self.to_schur_basis(&m.data.0)
    }

    crate::linalg::isa::avx2_twin! {
        /// The symmetric `X` with `Ac^T X + X Ac + m = 0`; `None` if it is not finite.
        pub fn solve(&self, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> = solve_avx2 / solve_inline(self, m)
    }

    /// [`Self::solve`]'s body, inlined into each of its compiled copies.
    #[inline(always)]
    fn solve_inline(&self, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
        let c = self.in_schur_basis(m);
        let x = self.from_schur_basis(&self.solve_triangular(&c));
        x.as_slice().iter().all(|v| v.is_finite()).then_some(x)
    }

    crate::linalg::isa::avx2_twin! {
        /// The symmetric `X` with `Ac X + X Ac^T + m = 0`; `None` if it is not finite.
        pub fn solve_adjoint(&self, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> = solve_adjoint_avx2 / solve_adjoint_inline(self, m)
    }

    /// [`Self::solve_adjoint`]'s body, inlined into each of its compiled copies.
    #[inline(always)]
    fn solve_adjoint_inline(&self, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
        let c = self.in_schur_basis(m);
        let x = self.from_schur_basis(&self.solve_triangular_adjoint(&c));
        x.as_slice().iter().all(|v| v.is_finite()).then_some(x)
    }

    crate::linalg::isa::avx2_twin! {
        /// The symmetric `X = U X~ U^T` with `T^T X~ + X~ T + c = 0` in the Schur basis (`c` by
        /// columns); `None` if it is not finite.
        fn solve_in_schur_basis(&self, c: &[[f64; N]; N]) -> Option<SMatrix<f64, N, N>> = solve_in_schur_basis_avx2 / solve_in_schur_basis_inline(self, c)
    }

    /// [`Self::solve_in_schur_basis`]'s body, inlined into each of its compiled copies.
    #[inline(always)]
    fn solve_in_schur_basis_inline(&self, c: &[[f64; N]; N]) -> Option<SMatrix<f64, N, N>> {
        let x = self.from_schur_basis(&self.solve_triangular(c));
        x.as_slice().iter().all(|v| v.is_finite()).then_some(x)
    }
}

/// `s[2 a + b] += sum_{r < n} p_a[r] q_b[r]` for the pairs of columns `p`, `q`, in two
/// interleaved partial sums (paired lanes).
#[inline(always)]
fn block_dots<const N: usize>(s: &mut [f64; 4], p: (&[f64; N], &[f64; N]), q: (&[f64; N], &[f64; N]), n: usize) {
    let mut lanes = [[0.0; 2]; 4];
    let mut r = 0;
    while r + 2 <= n {
        for l in 0..2 {
            let (pa, pb, qa, qb) = (p.0[r + l], p.1[r + l], q.0[r + l], q.1[r + l]);
            lanes[0][l] += pa * qa;
            lanes[1][l] += pa * qb;
            lanes[2][l] += pb * qa;
            lanes[3][l] += pb * qb;
        }
        r += 2;
    }
    for (o, lane) in s.iter_mut().zip(&lanes) {
        *o += lane[0] + lane[1];
    }
    if r < n {
        let (pa, pb, qa, qb) = (p.0[r], p.1[r], q.0[r], q.1[r]);
        s[0] += pa * qa;
        s[1] += pa * qb;
        s[2] += pb * qa;
        s[3] += pb * qb;
    }
}

/// Copies the upper triangle of a matrix by columns (`m[j][i]`, `i <= j`) onto the lower.
#[inline(always)]
fn mirror_upper<const N: usize>(m: &mut [[f64; N]; N]) {
    for j in 0..N {
        for i in 0..j {
            m[i][j] = m[j][i];
        }
    }
}

impl<const N: usize> LyapunovOperator<N> for PreparedSchurLyapunov<N> {
    /// `None` unless the Schur form converges and the operator is regular. It does not prove
    /// the loop stable (a caller that needs it proves it, as the regulator does through the
    /// positive definite `L^-1(I)`).
    fn factor(closed_loop: &SMatrix<f64, N, N>) -> Option<Self> {
        let mut op = Self::unfactored();
        op.refactor_closed_loop(closed_loop).then_some(op)
    }

    fn solve(&self, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
        PreparedSchurLyapunov::solve(self, m)
    }
}

impl<const N: usize> PreparedSchurLyapunov<N> {
    /// Largest real part of the eigenvalues of the factored closed loop (those of `T`'s
    /// diagonal blocks: a 2 x 2 block holds a complex pair of real part its mean diagonal).
    pub fn spectral_abscissa(&self) -> f64 {
        let mut abscissa = f64::NEG_INFINITY;
        for &(i, size) in &self.blocks[..self.count] {
            let re = if size == 1 { self.t[i][i] } else { 0.5 * (self.t[i][i] + self.t[i + 1][i + 1]) };
            abscissa = abscissa.max(re);
        }
        abscissa
    }
}

impl<const M: usize, const N: usize> SecondOrderOperator<M, N> for PreparedSchurLyapunov<N> {
    fn unfactored() -> Self {
        PreparedSchurLyapunov::unfactored()
    }

    fn refactor(&mut self, x: &SMatrix<f64, M, M>, y: &SMatrix<f64, M, M>) -> bool {
        const { assert!(N == 2 * M, "a second-order loop of M x M blocks has N = 2 M states") };
        let mut ac = SMatrix::<f64, N, N>::zeros();
        for i in 0..M {
            ac[(i, M + i)] = 1.0;
        }
        ac.fixed_view_mut::<M, M>(M, 0).copy_from(x);
        ac.fixed_view_mut::<M, M>(M, M).copy_from(y);
        self.refactor_closed_loop(&ac)
    }

    fn solve_many_in_place<const K: usize>(&self, ms: &mut [SMatrix<f64, N, N>; K]) -> bool {
        for m in ms.iter_mut() {
            match self.solve(m) {
                Some(x) => *m = x,
                None => return false,
            }
        }
        true
    }

    fn solve_adjoint(&self, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
        PreparedSchurLyapunov::solve_adjoint(self, m)
    }

    const HAS_BASIS: bool = true;

    fn basis_vector(&self, v: &[f64; N]) -> [f64; N] {
        // U^T v = sum_k v_k U^T[:, k].
        let mut out = [0.0; N];
        for (column, &vk) in self.ut.iter().zip(v) {
            for (o, c) in out.iter_mut().zip(column) {
                *o += c * vk;
            }
        }
        out
    }

    fn solve_in_basis(&self, c: &[[f64; N]; N]) -> Option<SMatrix<f64, N, N>> {
        self.solve_in_schur_basis(c)
    }
}

/// The packed index of `(a, b)` over the pairs `a <= b` of an `M x M` symmetric matrix in
/// row-major order (`(0, 0), (0, 1), .., (0, M-1), (1, 1), ..`), the same for `(b, a)`.
pub const fn upper_packing<const M: usize>() -> [[usize; M]; M] {
    let mut index = [[0; M]; M];
    let mut n = 0;
    let mut a = 0;
    while a < M {
        let mut b = a;
        while b < M {
            index[a][b] = n;
            index[b][a] = n;
            n += 1;
            b += 1;
        }
        a += 1;
    }
    index
}

/// The Lyapunov operator of a second-order closed loop `Ac = [[0, I], [X, Y]]` with `M x M`
/// blocks (`N = 2 M` states: any gain keeps the top block row when the input acts on the
/// rates alone, as the base's does), factored once so that many right-hand sides cost only
/// a back-substitution each (the LQR regulator solves `M (M + 1) / 2 + 2` per factorization).
///
/// With `P = [[P11, P12], [P12^T, P22]]` the blocks of `Ac^T P + P Ac + M = 0` read
/// `X^T P12^T + P12 X + M11 = 0`, `P12 + P12^T + Y^T P22 + P22 Y + M22 = 0` and
/// `P11 = -(X^T P22 + P12 Y + M12)`, which must be symmetric. That leaves `L = M^2 + M (M + 1) / 2`
/// unknowns (`P12` row by row, then `P22` packed by [`upper_packing`]) instead of
/// `M (2 M + 1)`: for `M = 3`, 15 instead of 21, the elimination costing a third.
///
/// `N` and `L` follow from `M` (stable Rust cannot compute them in types); a mismatch fails
/// to compile. [`SecondOrderLyapunov3`] and [`SecondOrderLyapunov6`] name the two base sizes.
#[derive(Debug, Clone, Copy)]
pub struct SecondOrderLyapunov<const M: usize, const N: usize, const L: usize> {
    lu: LuFactors<L>,
    x: SMatrix<f64, M, M>,
    y: SMatrix<f64, M, M>,
}

/// The planar base's closed loops: 6 states, 15 unknowns.
pub type SecondOrderLyapunov3 = SecondOrderLyapunov<3, 6, 15>;
/// The spatial base's closed loops: 12 states, 57 unknowns.
pub type SecondOrderLyapunov6 = SecondOrderLyapunov<6, 12, 57>;

impl<const M: usize, const N: usize, const L: usize> SecondOrderLyapunov<M, N, L> {
    /// Compile-time check of the derived sizes (evaluated where the type is used).
    const SIZES: () = assert!(N == 2 * M && L == M * M + M * (M + 1) / 2, "SecondOrderLyapunov<M, N, L> needs N = 2 M and L = M^2 + M (M + 1) / 2");
    /// Unknowns of `P22`, and rows of each of the (1,1) and (2,2) blocks.
    const PACKED: usize = M * (M + 1) / 2;
    const UPPER: [[usize; M]; M] = upper_packing::<M>();

    fn p22(a: usize, b: usize) -> usize {
        M * M + Self::UPPER[a][b]
    }

    const fn p12(a: usize, b: usize) -> usize {
        M * a + b
    }

    /// Factors the operator of `[[0, I], [x, y]]`; `None` when it is singular.
    pub fn new(x: &SMatrix<f64, M, M>, y: &SMatrix<f64, M, M>) -> Option<Self> {
        let mut op = Self::unfactored();
        op.refactor(x, y).then_some(op)
    }

    /// Storage for [`Self::refactor`] (its operator is not factored).
    pub fn unfactored() -> Self {
        let () = Self::SIZES;
        SecondOrderLyapunov { lu: LuFactors { lu: [[0.0; L]; L], pivots: [0; L] }, x: SMatrix::zeros(), y: SMatrix::zeros() }
    }

    /// Factors the operator of `[[0, I], [x, y]]` in place (the arithmetic of [`Self::new`],
    /// without moving the factors); `false` when it is singular, the factors then unusable.
    pub fn refactor(&mut self, x: &SMatrix<f64, M, M>, y: &SMatrix<f64, M, M>) -> bool {
        let () = Self::SIZES;
        let (p12, p22) = (Self::p12, Self::p22);
        let op = &mut self.lu.lu;
        for row in op.iter_mut() {
            *row = [0.0; L];
        }
        let mut row = 0;
        for a in 0..M {
            for b in a..M {
                // (1,1) block.
                for c in 0..M {
                    op[row][p12(b, c)] += x[(c, a)];
                    op[row][p12(a, c)] += x[(c, b)];
                }
                // (2,2) block.
                let r2 = row + Self::PACKED;
                op[r2][p12(a, b)] += 1.0;
                op[r2][p12(b, a)] += 1.0;
                for c in 0..M {
                    op[r2][p22(c, b)] += y[(c, a)];
                    op[r2][p22(a, c)] += y[(c, b)];
                }
                row += 1;
            }
        }
        // Symmetry of P11: the antisymmetric part of X^T P22 + P12 Y + M12 vanishes.
        let mut r3 = 2 * Self::PACKED;
        for a in 0..M {
            for b in a + 1..M {
                for c in 0..M {
                    op[r3][p22(c, b)] += x[(c, a)];
                    op[r3][p12(a, c)] += y[(c, b)];
                    op[r3][p22(c, a)] -= x[(c, b)];
                    op[r3][p12(b, c)] -= y[(c, a)];
                }
                r3 += 1;
            }
        }
        self.x = *x;
        self.y = *y;
        self.lu.factor()
    }

    /// The operator of `closed_loop` if its top block row is exactly `[0, I]`, else `None`
    /// (as when it is singular).
    pub fn from_closed_loop(closed_loop: &SMatrix<f64, N, N>) -> Option<Self> {
        let () = Self::SIZES;
        let top_is_integrator = (0..M).all(|r| (0..N).all(|c| closed_loop[(r, c)] == if c == r + M { 1.0 } else { 0.0 }));
        if !top_is_integrator {
            return None;
        }
        let x = closed_loop.fixed_view::<M, M>(M, 0).into_owned();
        let y = closed_loop.fixed_view::<M, M>(M, M).into_owned();
        Self::new(&x, &y)
    }

    /// The closed loop's lower block row `(X, Y)`.
    pub fn closed_loop(&self) -> (&SMatrix<f64, M, M>, &SMatrix<f64, M, M>) {
        (&self.x, &self.y)
    }

    /// The symmetric `P` with `Ac^T P + P Ac + m = 0`; `None` if it is not finite.
    pub fn solve(&self, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
        let mut rhs = Self::right_hand_side(m);
        self.lu.solve(&mut rhs);
        self.assemble(&rhs, m)
    }

    /// [`Self::solve`] for `K` right-hand sides at once, each with the same arithmetic as
    /// alone (so the same bits); the substitutions run over all of them in lockstep, which
    /// keeps the processor busy where one alone waits on its running sums. `None` if any
    /// solution is not finite.
    pub fn solve_many<const K: usize>(&self, ms: &[SMatrix<f64, N, N>; K]) -> Option<[SMatrix<f64, N, N>; K]> {
        let mut rhs = [[0.0; K]; L];
        for (r, m) in ms.iter().enumerate() {
            for (row, value) in rhs.iter_mut().zip(Self::right_hand_side(m)) {
                row[r] = value;
            }
        }
        self.lu.solve_many(&mut rhs);
        let mut out = [SMatrix::<f64, N, N>::zeros(); K];
        for (r, (o, m)) in out.iter_mut().zip(ms).enumerate() {
            let column: [f64; L] = std::array::from_fn(|i| rhs[i][r]);
            *o = self.assemble(&column, m)?;
        }
        Some(out)
    }

    /// The unknowns' right-hand side for `m`.
    fn right_hand_side(m: &SMatrix<f64, N, N>) -> [f64; L] {
        let mut rhs = [0.0; L];
        let mut row = 0;
        for a in 0..M {
            for b in a..M {
                rhs[row] = -m[(a, b)];
                rhs[row + Self::PACKED] = -m[(M + a, M + b)];
                row += 1;
            }
        }
        let mut r3 = 2 * Self::PACKED;
        for a in 0..M {
            for b in a + 1..M {
                rhs[r3] = -(m[(a, M + b)] - m[(b, M + a)]);
                r3 += 1;
            }
        }
        rhs
    }

    /// `P` from the solved unknowns `rhs` of `m`; `None` if it is not finite.
    fn assemble(&self, rhs: &[f64; L], m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
        let (p12, p22) = (Self::p12, Self::p22);
        let mut out = SMatrix::<f64, N, N>::zeros();
        for a in 0..M {
            for b in 0..M {
                out[(a, M + b)] = rhs[p12(a, b)];
                out[(M + b, a)] = rhs[p12(a, b)];
                out[(M + a, M + b)] = rhs[p22(a, b)];
            }
        }
        let p12m = out.fixed_view::<M, M>(0, M).into_owned();
        let p22m = out.fixed_view::<M, M>(M, M).into_owned();
        let e = -(self.x.transpose() * p22m + p12m * self.y + m.fixed_view::<M, M>(0, M));
        out.fixed_view_mut::<M, M>(0, 0).copy_from(&((e + e.transpose()) * 0.5));
        out.as_slice().iter().all(|v| v.is_finite()).then_some(out)
    }
}

impl<const M: usize, const N: usize, const L: usize> LyapunovOperator<N> for SecondOrderLyapunov<M, N, L> {
    /// `None` unless `closed_loop` is `[[0, I], [X, Y]]` with a regular operator. It does not
    /// prove the loop stable: Newton-Kleinman from a stabilizing gain stays stabilizing.
    fn factor(closed_loop: &SMatrix<f64, N, N>) -> Option<Self> {
        Self::from_closed_loop(closed_loop)
    }

    fn solve(&self, m: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
        SecondOrderLyapunov::solve(self, m)
    }
}

/// `P A = L U` by Gaussian elimination with partial pivoting, for many right-hand sides.
/// Row-major on the stack: nalgebra's generic LU spent most of the LQR step's time on copies
/// and permutation bookkeeping at this size (profiled).
#[derive(Debug, Clone, Copy)]
pub struct LuFactors<const N: usize> {
    /// `U` on and above the diagonal, the multipliers of `L` below it (rows in pivoted order).
    lu: [[f64; N]; N],
    /// Row exchanged with row `k` at step `k`.
    pivots: [usize; N],
}

impl<const N: usize> LuFactors<N> {
    /// `None` when a pivot vanishes (or is NaN).
    pub fn new(a: [[f64; N]; N]) -> Option<Self> {
        let mut factors = LuFactors { lu: a, pivots: [0; N] };
        factors.factor().then_some(factors)
    }

    /// Factors the matrix held in `lu` in place; `false` when a pivot vanishes (or is NaN).
    fn factor(&mut self) -> bool {
        let (a, pivots) = (&mut self.lu, &mut self.pivots);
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
        true
    }

    /// Overwrites the `K` right-hand sides `b[.][r]` with `A^-1 b[.][r]`, each by the same
    /// operations in the same order as [`Self::solve`] (the same bits), in lockstep.
    pub fn solve_many<const K: usize>(&self, b: &mut [[f64; K]; N]) {
        for (k, &p) in self.pivots.iter().enumerate() {
            b.swap(k, p);
        }
        for k in 0..N {
            let (done, rest) = b.split_at_mut(k + 1);
            let bk = done[k];
            for (bi, row) in rest.iter_mut().zip(&self.lu[k + 1..]) {
                let l = row[k];
                for (x, y) in bi.iter_mut().zip(&bk) {
                    *x -= l * y;
                }
            }
        }
        for k in (0..N).rev() {
            let row = &self.lu[k];
            // The running sums start as `Sum` does, at -0.0.
            let mut sums = [-0.0; K];
            for (u, bj) in row[k + 1..].iter().zip(&b[k + 1..]) {
                for (s, x) in sums.iter_mut().zip(bj) {
                    *s += u * x;
                }
            }
            for (x, s) in b[k].iter_mut().zip(&sums) {
                *x = (*x - s) / row[k];
            }
        }
    }

    /// Overwrites `b` with `A^-1 b`.
    pub fn solve(&self, b: &mut [f64; N]) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upper_packing_orders_pairs_row_by_row() {
        assert_eq!(upper_packing::<3>(), [[0, 1, 2], [1, 3, 4], [2, 4, 5]]);
        let six = upper_packing::<6>();
        assert_eq!(six[0], [0, 1, 2, 3, 4, 5]);
        assert_eq!((six[1][1], six[2][2], six[5][5], six[4][5], six[5][4]), (6, 11, 20, 19, 19));
    }

    /// The structured solver against Bartels-Stewart on a damped second-order loop of each size.
    fn structured_matches_schur<const M: usize, const N: usize, const L: usize>() {
        let x = SMatrix::<f64, M, M>::from_fn(|r, c| if r == c { -4.0 - r as f64 } else { 0.3 * ((r * 7 + c * 3) % 5) as f64 - 0.6 });
        let y = SMatrix::<f64, M, M>::from_fn(|r, c| if r == c { -2.0 } else { 0.1 * ((r + 2 * c) % 3) as f64 - 0.1 });
        let mut ac = SMatrix::<f64, N, N>::zeros();
        ac.fixed_view_mut::<M, M>(0, M).copy_from(&SMatrix::<f64, M, M>::identity());
        ac.fixed_view_mut::<M, M>(M, 0).copy_from(&x);
        ac.fixed_view_mut::<M, M>(M, M).copy_from(&y);
        let half = SMatrix::<f64, N, N>::from_fn(|r, c| ((r * 5 + c * 11) % 7) as f64 - 3.0);
        let m = half * half.transpose() + SMatrix::<f64, N, N>::identity();
        let structured = SecondOrderLyapunov::<M, N, L>::from_closed_loop(&ac).unwrap().solve(&m).unwrap();
        let general = solve(&ac, &m).unwrap();
        assert!((structured - general).norm() <= 1e-11 * general.norm(), "M = {M}: {:e}", (structured - general).norm() / general.norm());
        assert!(SecondOrderLyapunov::<M, N, L>::from_closed_loop(&(ac + SMatrix::<f64, N, N>::identity())).is_none());
        // Many right-hand sides at once: bit for bit the single solves.
        let op = SecondOrderLyapunov::<M, N, L>::from_closed_loop(&ac).unwrap();
        let ms: [SMatrix<f64, N, N>; 3] = std::array::from_fn(|i| m * (i as f64 - 0.5) + SMatrix::<f64, N, N>::from_fn(|r, c| ((r * c + i) % 4) as f64));
        let many = op.solve_many(&ms).unwrap();
        for (one, m) in many.iter().zip(&ms) {
            assert_eq!(one.as_slice(), op.solve(m).unwrap().as_slice());
        }
    }

    #[test]
    fn structured_solver_matches_bartels_stewart() {
        structured_matches_schur::<3, 6, 15>();
        structured_matches_schur::<6, 12, 57>();
        structured_matches_schur::<2, 4, 7>();
    }
}
