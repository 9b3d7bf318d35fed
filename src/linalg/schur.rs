//! Real Schur form `A = U T U^T` of a small square matrix: Householder reduction to
//! Hessenberg form, then Francis double-shift QR (Golub and Van Loan, Algorithms 7.4.2 and
//! 7.5.2) with the orthogonal `U` accumulated. `T` is quasi-upper-triangular: 1x1 blocks
//! for real eigenvalues, 2x2 blocks only for complex pairs (2x2 blocks with real
//! eigenvalues are split by a rotation), and every entry below them exactly zero.
//!
//! Fixed-size and on the stack: the coupled law's Lyapunov solves (Bartels-Stewart) run on
//! it inside a control step, where nothing may allocate. nalgebra's `Schur` is not used
//! because it leaves real 2x2 blocks standing and gives no control over its iteration limit
//! at this level; the test suite checks this routine against nalgebra's eigenvalues.

use nalgebra::{Complex, SMatrix};

/// `A = U T U^T` with `U` orthogonal and `T` quasi-upper-triangular.
#[derive(Debug, Clone, Copy)]
pub struct RealSchur<const N: usize> {
    pub u: SMatrix<f64, N, N>,
    pub t: SMatrix<f64, N, N>,
}

impl<const N: usize> RealSchur<N> {
    /// Most Francis steps spent on one eigenvalue (or pair) before giving up: LAPACK dlahqr's
    /// `30 max(10, N)`. Close pairs of a non-normal matrix (the coupled loop has them) can
    /// take forty steps before the shifts settle on one of them.
    const MAX_STEPS_PER_EIGENVALUE: usize = 30 * if N > 10 { N } else { 10 };

    crate::linalg::isa::avx2_twin! {
        /// `None` if `a` has a non-finite entry or the QR iteration does not converge.
        pub fn new(a: &SMatrix<f64, N, N>) -> Option<Self> = new_avx2 / new_inline(a)
    }

    /// [`Self::new`]'s body, inlined into each of its compiled copies.
    #[inline(always)]
    fn new_inline(a: &SMatrix<f64, N, N>) -> Option<Self> {
        if !a.as_slice().iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut s = RealSchur { u: SMatrix::identity(), t: *a };
        s.reduce_to_hessenberg();
        s.francis_qr()?;
        Some(s)
    }

    /// Householder reflections `H_k` with `T = H_k T H_k`, `U = U H_k`, zeroing column `k` below the subdiagonal.
    #[inline(always)]
    fn reduce_to_hessenberg(&mut self) {
        let t = &mut self.t;
        let mut v = [0.0; N];
        for k in 0..N.saturating_sub(2) {
            let tail: f64 = (k + 2..N).map(|i| t[(i, k)] * t[(i, k)]).sum();
            if tail == 0.0 {
                continue;
            }
            let x0 = t[(k + 1, k)];
            let norm = (x0 * x0 + tail).sqrt();
            let beta = if x0 >= 0.0 { -norm } else { norm };
            v[k + 1] = x0 - beta;
            for i in k + 2..N {
                v[i] = t[(i, k)];
            }
            let scale = 2.0 / (v[k + 1] * v[k + 1] + tail);
            for column in t.data.0[k..].iter_mut() {
                let f = scale * v[k + 1..].iter().zip(&column[k + 1..]).map(|(vi, ti)| vi * ti).sum::<f64>();
                for (ti, vi) in column[k + 1..].iter_mut().zip(&v[k + 1..]) {
                    *ti -= f * vi;
                }
            }
            for m in [&mut *t, &mut self.u] {
                // Row r's sum over i in order, for all rows at once (columns are contiguous).
                let columns = &mut m.data.0;
                let mut f = [-0.0; N];
                for (column, &vi) in columns[k + 1..].iter().zip(&v[k + 1..]) {
                    for (fr, &m_ri) in f.iter_mut().zip(column.iter()) {
                        *fr += m_ri * vi;
                    }
                }
                for fr in f.iter_mut() {
                    *fr *= scale;
                }
                for (column, &vi) in columns[k + 1..].iter_mut().zip(&v[k + 1..]) {
                    for (m_ri, &fr) in column.iter_mut().zip(&f) {
                        *m_ri -= fr * vi;
                    }
                }
            }
            t[(k + 1, k)] = beta;
            for i in k + 2..N {
                t[(i, k)] = 0.0;
            }
        }
    }

    /// Francis double-shift QR on the Hessenberg `T`, deflating from the bottom.
    #[inline(always)]
    fn francis_qr(&mut self) -> Option<()> {
        if N == 0 {
            return Some(());
        }
        let norm = self.t.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let mut hi = N - 1;
        let mut steps = 0;
        while hi > 0 {
            // The lowest `l` with a negligible T[l, l-1]: the active window is l..=hi.
            let mut l = hi;
            while l > 0 {
                let mut scale = self.t[(l - 1, l - 1)].abs() + self.t[(l, l)].abs();
                if scale == 0.0 {
                    scale = norm;
                }
                if self.t[(l, l - 1)].abs() <= f64::EPSILON * scale {
                    self.t[(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            if l == hi {
                hi -= 1;
                steps = 0;
            } else if l + 1 == hi {
                self.split_real_pair(l);
                hi = hi.saturating_sub(2);
                steps = 0;
            } else {
                steps += 1;
                if steps > Self::MAX_STEPS_PER_EIGENVALUE {
                    return None;
                }
                self.francis_step(l, hi, steps);
            }
        }
        Some(())
    }

    /// One implicit double-shift step on the window `l..=hi` (at least 3x3), applied to the
    /// whole of `T` and to `U`. Exceptional shifts at the 10th and 20th step break cycles.
    #[inline(always)]
    fn francis_step(&mut self, l: usize, hi: usize, steps: usize) {
        let t = &mut self.t;
        let (trace, det) = if steps % 10 == 0 {
            // LAPACK dlahqr's exceptional shift.
            let s = t[(hi, hi - 1)].abs() + t[(hi - 1, hi - 2)].abs();
            let h11 = 0.75 * s + t[(hi, hi)];
            (2.0 * h11, h11 * h11 + 0.4375 * s * s)
        } else {
            (t[(hi - 1, hi - 1)] + t[(hi, hi)], t[(hi - 1, hi - 1)] * t[(hi, hi)] - t[(hi - 1, hi)] * t[(hi, hi - 1)])
        };
        // First column of (T - s1 I)(T - s2 I), nonzero in its first three entries only.
        let mut x = t[(l, l)] * t[(l, l)] + t[(l, l + 1)] * t[(l + 1, l)] - trace * t[(l, l)] + det;
        let mut y = t[(l + 1, l)] * (t[(l, l)] + t[(l + 1, l + 1)] - trace);
        let mut z = t[(l + 1, l)] * t[(l + 2, l + 1)];
        for k in l..=hi - 2 {
            if let Some((v1, v2, tau)) = householder3(x, y, z) {
                let first_column = if k > l { k - 1 } else { l };
                for column in t.data.0[first_column..].iter_mut() {
                    let s = tau * (column[k] + v1 * column[k + 1] + v2 * column[k + 2]);
                    column[k] -= s;
                    column[k + 1] -= s * v1;
                    column[k + 2] -= s * v2;
                }
                let last_row = (k + 3).min(hi);
                for (m, rows) in [(&mut *t, last_row + 1), (&mut self.u, N)] {
                    let (a, b, c) = three_columns(&mut m.data.0, k);
                    for ((ar, br), cr) in a[..rows].iter_mut().zip(&mut b[..rows]).zip(&mut c[..rows]) {
                        let s = tau * (*ar + v1 * *br + v2 * *cr);
                        *ar -= s;
                        *br -= s * v1;
                        *cr -= s * v2;
                    }
                }
                if k > l {
                    t[(k + 1, k - 1)] = 0.0;
                    t[(k + 2, k - 1)] = 0.0;
                }
            }
            x = t[(k + 1, k)];
            y = t[(k + 2, k)];
            if k + 3 <= hi {
                z = t[(k + 3, k)];
            }
        }
        // The bulge's last two rows: a rotation zeroing T[hi, hi-2].
        let r = (x * x + y * y).sqrt();
        if r > 0.0 {
            let (c, s) = (x / r, y / r);
            rotate_rows(t, hi - 1, hi, c, s, hi - 2);
            rotate_columns(t, hi - 1, hi, c, s, hi + 1);
            rotate_columns(&mut self.u, hi - 1, hi, c, s, N);
            t[(hi, hi - 2)] = 0.0;
        }
    }

    /// Makes a converged 2x2 block at `m, m+1` upper triangular if its eigenvalues are real
    /// (a rotation onto an eigenvector, as LAPACK's dlanv2), so that 2x2 blocks mean complex pairs.
    #[inline(always)]
    fn split_real_pair(&mut self, m: usize) {
        let t = &mut self.t;
        let (a, b, c, d) = (t[(m, m)], t[(m, m + 1)], t[(m + 1, m)], t[(m + 1, m + 1)]);
        if c == 0.0 {
            return;
        }
        let p = 0.5 * (a - d);
        let disc = p * p + b * c;
        if disc < 0.0 {
            return;
        }
        // Eigenvector (z, c) of the eigenvalue d + z, z = p + sign(p) sqrt(disc): no cancellation.
        let z = p + disc.sqrt().copysign(p);
        let r = (z * z + c * c).sqrt();
        let (cs, sn) = (z / r, c / r);
        rotate_rows(t, m, m + 1, cs, sn, m);
        rotate_columns(t, m, m + 1, cs, sn, m + 2);
        rotate_columns(&mut self.u, m, m + 1, cs, sn, N);
        t[(m + 1, m)] = 0.0;
    }

    /// The diagonal blocks of `T` as `(first index, size 1 or 2)`, top to bottom.
    pub fn blocks(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let mut i = 0;
        std::iter::from_fn(move || {
            if i >= N {
                return None;
            }
            let size = if i + 1 < N && self.t[(i + 1, i)] != 0.0 { 2 } else { 1 };
            let block = (i, size);
            i += size;
            Some(block)
        })
    }

    /// The eigenvalues, in the order of the blocks of `T`.
    pub fn eigenvalues(&self) -> [Complex<f64>; N] {
        let mut out = [Complex::new(0.0, 0.0); N];
        for (i, size) in self.blocks() {
            if size == 1 {
                out[i] = Complex::new(self.t[(i, i)], 0.0);
            } else {
                let (a, b, c, d) = (self.t[(i, i)], self.t[(i, i + 1)], self.t[(i + 1, i)], self.t[(i + 1, i + 1)]);
                let mean = 0.5 * (a + d);
                let imag = (-(0.25 * (a - d) * (a - d) + b * c)).max(0.0).sqrt();
                out[i] = Complex::new(mean, imag);
                out[i + 1] = Complex::new(mean, -imag);
            }
        }
        out
    }

    /// Largest real part of the eigenvalues (the spectral abscissa); negative means stable.
    pub fn spectral_abscissa(&self) -> f64 {
        self.eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max)
    }
}

/// A reflector `I - tau v v^T`, `v = (1, v1, v2)`, mapping `(x, y, z)` onto the first axis
/// (LAPACK's dlarfg); `None` when `(y, z)` is already zero.
fn householder3(x: f64, y: f64, z: f64) -> Option<(f64, f64, f64)> {
    // sqrt, not hypot: hypot's overflow care costs a tenth of a coupled step, and the
    // matrices here are far from 1e150.
    let tail2 = y * y + z * z;
    if tail2 == 0.0 {
        return None;
    }
    let beta = -(x * x + tail2).sqrt().copysign(x);
    let tau = (beta - x) / beta;
    let scale = 1.0 / (x - beta);
    Some((y * scale, z * scale, tau))
}

/// Rows `i`, `j` of `m` <- `[c s; -s c]` times them, from column `from` on.
#[inline(always)]
fn rotate_rows<const N: usize>(m: &mut SMatrix<f64, N, N>, i: usize, j: usize, c: f64, s: f64, from: usize) {
    for column in m.data.0[from..].iter_mut() {
        let (a, b) = (column[i], column[j]);
        column[i] = c * a + s * b;
        column[j] = c * b - s * a;
    }
}

/// Columns `i`, `j` (`i < j`) of `m` <- them times `[c -s; s c]`, rows `0..rows`.
#[inline(always)]
fn rotate_columns<const N: usize>(m: &mut SMatrix<f64, N, N>, i: usize, j: usize, c: f64, s: f64, rows: usize) {
    let (left, right) = m.data.0.split_at_mut(j);
    for (a, b) in left[i][..rows].iter_mut().zip(&mut right[0][..rows]) {
        let (x, y) = (*a, *b);
        *a = c * x + s * y;
        *b = c * y - s * x;
    }
}

/// Columns `k`, `k + 1` and `k + 2` of a matrix by columns, mutably.
fn three_columns<const N: usize>(columns: &mut [[f64; N]; N], k: usize) -> (&mut [f64; N], &mut [f64; N], &mut [f64; N]) {
    let (a, rest) = columns[k..].split_first_mut().expect("column k");
    let (b, rest) = rest.split_first_mut().expect("column k + 1");
    (a, b, &mut rest[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check<const N: usize>(a: &SMatrix<f64, N, N>) -> RealSchur<N> {
        let s = RealSchur::new(a).expect("converges");
        let scale = a.norm().max(1.0);
        assert!((s.u * s.t * s.u.transpose() - a).norm() < 1e-13 * scale, "U T U^T != A");
        assert!((s.u.transpose() * s.u - SMatrix::<f64, N, N>::identity()).norm() < 1e-13, "U not orthogonal");
        for r in 0..N {
            for c in 0..r.saturating_sub(1) {
                assert_eq!(s.t[(r, c)], 0.0, "T[{r},{c}] below the subdiagonal");
            }
        }
        for (i, size) in s.blocks() {
            if size == 2 {
                let (a, b, c, d) = (s.t[(i, i)], s.t[(i, i + 1)], s.t[(i + 1, i)], s.t[(i + 1, i + 1)]);
                assert!(0.25 * (a - d) * (a - d) + b * c < 0.0, "a 2x2 block with real eigenvalues");
            }
        }
        s
    }

    #[test]
    fn small_cases() {
        // Rotation generator: eigenvalues +-2i, one 2x2 block.
        let s = check(&SMatrix::<f64, 2, 2>::new(0.0, 2.0, -2.0, 0.0));
        assert_eq!(s.blocks().count(), 1);
        // Real pair in a 2x2 block gets split.
        let s = check(&SMatrix::<f64, 2, 2>::new(1.0, 2.0, 3.0, 4.0));
        let mut re: Vec<f64> = s.eigenvalues().iter().map(|l| l.re).collect();
        re.sort_by(f64::total_cmp);
        let root = 33f64.sqrt();
        assert!((re[0] - (5.0 - root) / 2.0).abs() < 1e-14 && (re[1] - (5.0 + root) / 2.0).abs() < 1e-14);
        // Already triangular, and zero.
        check(&SMatrix::<f64, 3, 3>::new(1.0, 2.0, 3.0, 0.0, 4.0, 5.0, 0.0, 0.0, 6.0));
        check(&SMatrix::<f64, 4, 4>::zeros());
        assert!(RealSchur::new(&SMatrix::<f64, 3, 3>::from_element(f64::NAN)).is_none());
    }

    #[test]
    fn companion_matrix_of_known_roots() {
        // Roots -1, -2, -3 and -0.5 +- 4i: x^5 coefficients by expansion.
        let roots = [Complex::new(-1.0, 0.0), Complex::new(-2.0, 0.0), Complex::new(-3.0, 0.0), Complex::new(-0.5, 4.0), Complex::new(-0.5, -4.0)];
        let mut poly = vec![Complex::new(1.0, 0.0)];
        for r in roots {
            let mut next = vec![Complex::new(0.0, 0.0); poly.len() + 1];
            for (i, c) in poly.iter().enumerate() {
                next[i] += *c;
                next[i + 1] -= *c * r;
            }
            poly = next;
        }
        let mut a = SMatrix::<f64, 5, 5>::zeros();
        for c in 0..5 {
            a[(0, c)] = -poly[c + 1].re;
        }
        for r in 1..5 {
            a[(r, r - 1)] = 1.0;
        }
        let s = check(&a);
        for r in roots {
            let closest = s.eigenvalues().iter().map(|l| (l - r).norm()).fold(f64::INFINITY, f64::min);
            assert!(closest < 1e-10, "root {r} missing: {:?}", s.eigenvalues());
        }
    }
}
