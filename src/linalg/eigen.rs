//! The symmetric eigen-decomposition at any size the crate uses, on nalgebra's fixed-size
//! solver. nalgebra asks its dimension for a type-level number (`ToTypenum`), which a const
//! generic size does not provide, so the size is matched once here against the concrete
//! ones: the same solver, the same numbers, for code that is generic over the size.
//!
//! For eigenvalues that are only judged against a floor and reported (the health figures a
//! spatial run computes every step), [`symmetric_eigenvalues_ql`] is the crate's own
//! routine at about half the cost: equal to nalgebra's to rounding, not bit for bit.

use nalgebra::{SMatrix, SVector, SymmetricEigen};

/// The largest size served.
pub const MAX_SIZE: usize = 8;

/// Eigenvalues (unordered) and orthonormal eigenvectors (as columns) of the symmetric `m`,
/// by nalgebra's `SymmetricEigen` at the concrete size `N` (1 to [`MAX_SIZE`]); NaN entries
/// for any other size, which no caller asks for.
pub fn symmetric_eigen<const N: usize>(m: &SMatrix<f64, N, N>) -> (SVector<f64, N>, SMatrix<f64, N, N>) {
    macro_rules! at_sizes {
        ($($n:literal),*) => {
            match N {
                $($n => {
                    let eig = SymmetricEigen::new(SMatrix::<f64, $n, $n>::from_column_slice(m.as_slice()));
                    (SVector::from_column_slice(eig.eigenvalues.as_slice()), SMatrix::from_column_slice(eig.eigenvectors.as_slice()))
                })*
                _ => (SVector::from_element(f64::NAN), SMatrix::from_element(f64::NAN)),
            }
        };
    }
    at_sizes!(1, 2, 3, 4, 5, 6, 7, 8)
}

/// The eigenvalues alone (unordered); see [`symmetric_eigen`].
pub fn symmetric_eigenvalues<const N: usize>(m: &SMatrix<f64, N, N>) -> SVector<f64, N> {
    macro_rules! at_sizes {
        ($($n:literal),*) => {
            match N {
                $($n => SVector::from_column_slice(SMatrix::<f64, $n, $n>::from_column_slice(m.as_slice()).symmetric_eigenvalues().as_slice()),)*
                _ => SVector::from_element(f64::NAN),
            }
        };
    }
    at_sizes!(1, 2, 3, 4, 5, 6, 7, 8)
}

/// The eigenvalues alone (unordered) of the symmetric `m` (read from its lower triangle),
/// by the crate's own fixed-size routine: Householder reduction to tridiagonal form, then
/// the implicit QL iteration with Wilkinson shifts, neither accumulating vectors. Backward
/// stable as nalgebra's [`symmetric_eigenvalues`] (the two agree to rounding, relative to
/// the largest magnitude), at about half its cost at the crate's sizes: nalgebra's
/// generic reduction and its shifted QR, written for the vectors too, carry their overhead
/// into an eigenvalues-only call. NaN entries for a matrix with a NaN or infinite entry.
pub fn symmetric_eigenvalues_ql<const N: usize>(m: &SMatrix<f64, N, N>) -> SVector<f64, N> {
    let mut a = [[0.0_f64; N]; N];
    let mut largest = 0.0_f64;
    for c in 0..N {
        for r in c..N {
            let v = m[(r, c)];
            a[r][c] = v;
            // Written so that a NaN entry makes `largest` NaN.
            if !(v.abs() <= largest) {
                largest = v.abs();
            }
        }
    }
    if largest == 0.0 {
        return SVector::zeros();
    }
    if !largest.is_finite() {
        return SVector::from_element(f64::NAN);
    }
    // Scaled by a power of two (exact) so that no square of an entry over- or underflows
    // below: sqrt(f^2 + g^2) can then stand in for hypot, several times cheaper.
    let scale = 2.0_f64.powi(-(largest.log2().round() as i32));
    for c in 0..N {
        for r in c..N {
            a[r][c] *= scale;
        }
    }
    // Off-diagonal: e[k] couples k and k + 1; e[N - 1] stays zero.
    let mut e = [0.0_f64; N];
    tridiagonalize(&mut a, &mut e);
    let mut d: [f64; N] = std::array::from_fn(|k| a[k][k]);
    if !implicit_ql(&mut d, &mut e) {
        return SVector::from_element(f64::NAN);
    }
    SVector::from_fn(|k, _| d[k] / scale)
}

/// Reduces the symmetric `a` (lower triangle) to the tridiagonal `T = Q^T a Q` by Householder
/// reflections: `T`'s diagonal is left on `a`'s, its off-diagonal in `e` (`e[k] = T_(k+1, k)`).
#[inline(always)]
fn tridiagonalize<const N: usize>(a: &mut [[f64; N]; N], e: &mut [f64; N]) {
    for k in 0..N.saturating_sub(2) {
        // The reflection `P = 1 - v v^T / h` that takes `x = a[k+1.., k]` to `alpha e_1`.
        let x0 = a[k + 1][k];
        let tail: f64 = (k + 2..N).map(|i| a[i][k] * a[i][k]).sum();
        if tail == 0.0 {
            e[k] = x0;
            continue;
        }
        let norm = (x0 * x0 + tail).sqrt();
        let alpha = if x0 > 0.0 { -norm } else { norm };
        let mut v = [0.0_f64; N];
        v[k + 1] = x0 - alpha;
        for i in k + 2..N {
            v[i] = a[i][k];
        }
        // h = v^T v / 2 = norm^2 - x0 alpha (no cancellation: alpha and x0 have opposite signs).
        let h = norm * norm - x0 * alpha;
        // p = a22 v / h, w = p - (v^T p / 2h) v; then a22 -= v w^T + w v^T.
        let mut p = [0.0_f64; N];
        for i in k + 1..N {
            let mut s = 0.0;
            for j in k + 1..N {
                let aij = if j <= i { a[i][j] } else { a[j][i] };
                s += aij * v[j];
            }
            p[i] = s / h;
        }
        let vp: f64 = (k + 1..N).map(|i| v[i] * p[i]).sum();
        let half = 0.5 * vp / h;
        for i in k + 1..N {
            p[i] -= half * v[i];
        }
        for i in k + 1..N {
            for j in k + 1..=i {
                a[i][j] -= v[i] * p[j] + p[i] * v[j];
            }
        }
        e[k] = alpha;
    }
    if N >= 2 {
        e[N - 2] = a[N - 1][N - 2];
    }
}

/// The eigenvalues of the symmetric tridiagonal matrix with diagonal `d` and off-diagonal
/// `e` (`e[N - 1]` zero), left in `d`, by the implicit QL iteration with Wilkinson shifts
/// (`tqli` of Numerical Recipes without the vectors). `false` if an eigenvalue takes more
/// than 30 sweeps, which finite entries never need.
#[inline(always)]
fn implicit_ql<const N: usize>(d: &mut [f64; N], e: &mut [f64; N]) -> bool {
    for l in 0..N {
        let mut sweeps = 0;
        loop {
            // The first negligible off-diagonal entry at or after l splits the matrix there.
            let mut m = l;
            while m + 1 < N {
                let dd = d[m].abs() + d[m + 1].abs();
                if e[m].abs() <= f64::EPSILON * dd {
                    break;
                }
                m += 1;
            }
            if m == l {
                break;
            }
            sweeps += 1;
            if sweeps > 30 {
                return false;
            }
            let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            let r = (g * g + 1.0).sqrt();
            g = d[m] - d[l] + e[l] / (g + r.copysign(g));
            let (mut s, mut c, mut p) = (1.0_f64, 1.0_f64, 0.0_f64);
            let mut deflated = false;
            for i in (l..m).rev() {
                let f = s * e[i];
                let b = c * e[i];
                let r = (f * f + g * g).sqrt();
                e[i + 1] = r;
                if r == 0.0 {
                    // Underflow: the matrix splits at i + 1; recover and start again.
                    d[i + 1] -= p;
                    e[m] = 0.0;
                    deflated = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                let t = (d[i] - g) * s + 2.0 * c * b;
                p = s * t;
                d[i + 1] = g + p;
                g = c * t - b;
            }
            if deflated {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = 0.0;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decomposes_at_every_size_and_reassembles() {
        fn check<const N: usize>() {
            let m = SMatrix::<f64, N, N>::from_fn(|r, c| 1.0 / (1.0 + r as f64 + c as f64) + if r == c { 2.0 } else { 0.0 });
            let (values, vectors) = symmetric_eigen(&m);
            let back = vectors * SMatrix::from_diagonal(&values) * vectors.transpose();
            assert!((back - m).norm() < 1e-12 * m.norm(), "size {N}");
            let alone = symmetric_eigenvalues(&m);
            assert!((alone.sum() - m.trace()).abs() < 1e-12, "size {N}");
        }
        check::<1>();
        check::<2>();
        check::<3>();
        check::<6>();
        check::<8>();
        assert!(symmetric_eigen(&SMatrix::<f64, 9, 9>::identity()).0[0].is_nan());
    }

    /// The compact routine agrees with nalgebra's to rounding, on full-rank, rank-deficient
    /// (a Gram matrix `A A^T` of rank 4, as the spatial health's), diagonal and zero matrices.
    #[test]
    fn compact_eigenvalues_agree_with_nalgebra() {
        fn sorted<const N: usize>(v: SVector<f64, N>) -> Vec<f64> {
            let mut v: Vec<f64> = v.iter().copied().collect();
            v.sort_by(f64::total_cmp);
            v
        }
        fn check<const N: usize>(m: &SMatrix<f64, N, N>) {
            let (ours, theirs) = (sorted(symmetric_eigenvalues_ql(m)), sorted(symmetric_eigenvalues(m)));
            let size = theirs.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            for (a, b) in ours.iter().zip(&theirs) {
                assert!((a - b).abs() <= 1e-14 * size.max(f64::MIN_POSITIVE), "size {N}: {ours:?} against {theirs:?}");
            }
        }
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            2.0 * ((state >> 11) as f64 / (1u64 << 53) as f64) - 1.0
        };
        for _ in 0..200 {
            let a = SMatrix::<f64, 6, 4>::from_fn(|_, _| 100.0 * next());
            check(&(a * a.transpose()));
            let b = SMatrix::<f64, 6, 6>::from_fn(|_, _| next());
            check(&(b + b.transpose()));
            let c = SMatrix::<f64, 3, 3>::from_fn(|_, _| 1e-3 * next());
            check(&(c * c.transpose()));
        }
        check(&SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from_fn(|i, _| i as f64 - 2.0)));
        check(&SMatrix::<f64, 6, 6>::zeros());
        check(&SMatrix::<f64, 1, 1>::new(-3.0));
        check(&SMatrix::<f64, 2, 2>::new(2.0, 1.0, 1.0, 2.0));
        assert!(symmetric_eigenvalues_ql(&SMatrix::<f64, 3, 3>::from_element(f64::NAN))[0].is_nan());
    }
}
