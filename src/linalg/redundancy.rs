//! Redundancy resolution: the pseudo-inverse of `J_m`, the null-space projector `S`, and the
//! rank-cut pseudo-inverse of `H_bm S` with its health figure.
//!
//! `H_bm S` is `NB x NM` of rank `r = min(NB, NM - NT)` by construction (S has rank `NM - NT`),
//! so its remaining singular values are rounding noise. The policy is explicit: keep the
//! `r` largest singular values, drop the rest, and report the smallest kept one as the
//! health figure. A relative floor on it turns a collapse into an error instead of a
//! pseudo-inverse that amplifies noise. For arms of 4 or more links (`r >= 2`) an optional
//! relative cut-off also drops real but weak directions (`sigma_i < cutoff * sigma_1`): a
//! truncated SVD, which trades exact optimality for null-space accelerations that stay bounded.

use nalgebra::{Matrix2, SMatrix};

use super::eigen::{symmetric_eigen, symmetric_eigenvalues, symmetric_eigenvalues_ql};

/// Pseudo-inverse of the `NT x NM` arm Jacobian, exact (`J_m J_m^T` inverted in closed
/// form for a 2-D task, by its Cholesky factor otherwise), and the smallest singular value
/// of `J_m` that guards it.
#[derive(Debug, Clone, Copy)]
pub struct ArmPseudoInverse<const NT: usize, const NM: usize> {
    /// `J_m^+ = J_m^T (J_m J_m^T)^-1`, `NM x NT`.
    pub pinv: SMatrix<f64, NM, NT>,
    /// Null-space projector `S = I - J_m^+ J_m`, symmetric and idempotent.
    pub projector: SMatrix<f64, NM, NM>,
    /// Smallest singular value of `J_m`, m.
    pub sigma_min: f64,
}

impl<const NT: usize, const NM: usize> ArmPseudoInverse<NT, NM> {
    /// `None` when the smallest singular value of `J_m` is below `sigma_floor` (kinematic singularity).
    pub fn new(j_m: &SMatrix<f64, NT, NM>, sigma_floor: f64) -> Option<Self> {
        let gram: SMatrix<f64, NT, NT> = j_m * j_m.transpose();
        let (sigma_min, inv) = if NT == 2 { Self::gram_inverse_2(&gram)? } else { Self::gram_inverse(&gram)? };
        // Written so that a NaN fails the test too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(sigma_min > sigma_floor) {
            return None;
        }
        let pinv = j_m.transpose() * inv;
        let projector = SMatrix::<f64, NM, NM>::identity() - pinv * j_m;
        Some(ArmPseudoInverse { pinv, projector, sigma_min })
    }

    /// The 2x2 Gram matrix: its eigenvalues and inverse in closed form.
    fn gram_inverse_2(gram: &SMatrix<f64, NT, NT>) -> Option<(f64, SMatrix<f64, NT, NT>)> {
        let half_trace = 0.5 * (gram[(0, 0)] + gram[(1, 1)]);
        let det = gram[(0, 0)] * gram[(1, 1)] - gram[(0, 1)] * gram[(1, 0)];
        let disc = (half_trace * half_trace - det).max(0.0).sqrt();
        let lambda_min = det / (half_trace + disc); // stable form of half_trace - disc
        let sigma_min = lambda_min.max(0.0).sqrt();
        let inv = Matrix2::new(gram[(1, 1)], -gram[(0, 1)], -gram[(1, 0)], gram[(0, 0)]) / det;
        Some((sigma_min, SMatrix::from_column_slice(inv.as_slice())))
    }

    /// A larger Gram matrix (a spatial task's): its smallest eigenvalue by the crate's
    /// compact eigenvalue routine (the floor judges it before the inverse is used, and it is
    /// reported; nothing else depends on it, so its rounding reaches no trajectory), the
    /// inverse by Cholesky.
    fn gram_inverse(gram: &SMatrix<f64, NT, NT>) -> Option<(f64, SMatrix<f64, NT, NT>)> {
        let lambda_min = symmetric_eigenvalues_ql(gram).iter().fold(f64::INFINITY, |a, v| a.min(*v));
        let sigma_min = if lambda_min.is_nan() { f64::NAN } else { lambda_min.max(0.0).sqrt() };
        let inv = gram.cholesky().map_or_else(|| SMatrix::from_element(f64::NAN), |c| c.inverse());
        Some((sigma_min, inv))
    }
}

/// Rank of `H_bm S` for a base of `nb` coordinates, a task of `nt` rows and an arm of `nm`
/// joints: `min(nb, nm - nt)`.
pub const fn reaction_rank(nb: usize, nt: usize, nm: usize) -> usize {
    let r = nm.saturating_sub(nt);
    if r < nb {
        r
    } else {
        nb
    }
}

/// Rank-cut pseudo-inverse of `A = H_bm S` (`NB x NM`).
#[derive(Debug, Clone, Copy)]
pub struct ReactionPseudoInverse<const NB: usize, const NM: usize> {
    /// `[H_bm S]^+`, `NM x NB`.
    pub pinv: SMatrix<f64, NM, NB>,
    /// Smallest kept singular value of `H_bm S` (kg m or kg m^2): the health figure.
    /// Zero for an arm without redundancy.
    pub health: f64,
    /// Largest singular value of `H_bm S`; `health / largest` is the conditioning of the resolution.
    pub largest: f64,
    /// Number of singular directions kept (at most the rank).
    pub kept: usize,
}

impl<const NB: usize, const NM: usize> ReactionPseudoInverse<NB, NM> {
    /// `A^+ = A^T U_r diag(1/sigma_i^2) U_r^T` from the eigen-decomposition of the
    /// symmetric `A A^T = U diag(sigma_i^2) U^T`, keeping the `rank` largest (the rank of
    /// `H_bm S`, see [`reaction_rank`]).
    pub fn new(a: &SMatrix<f64, NB, NM>, rank: usize) -> Self {
        Self::truncated(a, rank, 0.0)
    }

    /// As [`ReactionPseudoInverse::new`], also dropping the kept directions whose singular
    /// value is below `relative_cutoff * sigma_1` (the largest is always kept).
    pub fn truncated(a: &SMatrix<f64, NB, NM>, rank: usize, relative_cutoff: f64) -> Self {
        if rank == 0 {
            return ReactionPseudoInverse { pinv: SMatrix::zeros(), health: 0.0, largest: 0.0, kept: 0 };
        }
        let gram: SMatrix<f64, NB, NB> = a * a.transpose();
        let (eigenvalues, eigenvectors) = symmetric_eigen(&gram);
        let kept = Kept::new(&eigenvalues, rank, relative_cutoff);
        let mut core = SMatrix::<f64, NB, NB>::zeros();
        for &i in kept.order.iter().take(kept.count) {
            let lambda = eigenvalues[i];
            if lambda > 0.0 {
                let u = eigenvectors.column(i);
                core += u * u.transpose() / lambda;
            }
        }
        ReactionPseudoInverse { pinv: a.transpose() * core, health: kept.health, largest: kept.largest, kept: kept.count }
    }

    /// The health figures of [`ReactionPseudoInverse::truncated`] alone (`pinv` left zero),
    /// from the eigenvalues without the eigenvectors: for the laws that do not act through
    /// the base reaction, which report the health but never invert. The same figures, bit
    /// for bit (nalgebra's eigenvalue iteration does not depend on the vectors it may keep).
    pub fn health_only(a: &SMatrix<f64, NB, NM>, rank: usize, relative_cutoff: f64) -> Self {
        if rank == 0 {
            return ReactionPseudoInverse { pinv: SMatrix::zeros(), health: 0.0, largest: 0.0, kept: 0 };
        }
        let gram: SMatrix<f64, NB, NB> = a * a.transpose();
        let kept = Kept::new(&symmetric_eigenvalues(&gram), rank, relative_cutoff);
        ReactionPseudoInverse { pinv: SMatrix::zeros(), health: kept.health, largest: kept.largest, kept: kept.count }
    }

    /// As [`ReactionPseudoInverse::health_only`], with the eigenvalues from the crate's
    /// compact routine ([`symmetric_eigenvalues_ql`]): the same figures to rounding (not
    /// bit for bit), at about half the cost, for a model whose runs are not pinned to
    /// nalgebra's bits (see [`crate::multibody::Multibody::COMPACT_HEALTH_EIGENVALUES`]).
    pub fn health_only_compact(a: &SMatrix<f64, NB, NM>, rank: usize, relative_cutoff: f64) -> Self {
        if rank == 0 {
            return ReactionPseudoInverse { pinv: SMatrix::zeros(), health: 0.0, largest: 0.0, kept: 0 };
        }
        // `A A^T`'s lower triangle, all the routine reads.
        let mut gram = SMatrix::<f64, NB, NB>::zeros();
        for c in 0..NB {
            for r in c..NB {
                gram[(r, c)] = a.row(r).dot(&a.row(c));
            }
        }
        let kept = Kept::new(&symmetric_eigenvalues_ql(&gram), rank, relative_cutoff);
        ReactionPseudoInverse { pinv: SMatrix::zeros(), health: kept.health, largest: kept.largest, kept: kept.count }
    }
}

impl<const NB: usize, const NM: usize> ReactionPseudoInverse<NB, NM> {
    /// [`ReactionPseudoInverse::truncated`] for `A = H_bm S` through a basis of the arm's null
    /// space instead of `A A^T`'s eigenvectors: with `N` (`NM x r`, orthonormal, from a
    /// Householder QR of `J_m^T`) `S = N N^T`, so `A = B N^T` with `B = H_bm N` of full column
    /// rank and `A^+ = N (B^T B)^-1 B^T` (a Cholesky factor of an `r x r` matrix). The health
    /// figures are `A A^T`'s eigenvalues as [`ReactionPseudoInverse::health_only_compact`]
    /// takes them. `None` when the cut-off drops a direction or `B^T B` is not positive
    /// definite: the caller takes the eigen-decomposition then. Equal to `truncated` to
    /// rounding, not bit for bit.
    pub fn through_null_basis<const NT: usize>(h_bm: &SMatrix<f64, NB, NM>, j_m: &SMatrix<f64, NT, NM>, s: &SMatrix<f64, NM, NM>, rank: usize, relative_cutoff: f64) -> Option<Self> {
        let r = NM.checked_sub(NT)?;
        if r == 0 || r != rank || r > NB {
            return None;
        }
        let health = Self::health_only_compact(&(h_bm * s), rank, relative_cutoff);
        if health.kept != rank {
            return None;
        }
        // Householder QR of J_m^T (NM x NT): reflectors v_k (from row k on) with beta_k.
        let mut w = [[0.0_f64; NM]; NT];
        for k in 0..NT {
            for i in 0..NM {
                w[k][i] = j_m[(k, i)];
            }
        }
        let mut v = [[0.0_f64; NM]; NT];
        let mut beta = [0.0_f64; NT];
        for k in 0..NT {
            let norm = (k..NM).map(|i| w[k][i] * w[k][i]).sum::<f64>().sqrt();
            if !(norm > 0.0) {
                return None;
            }
            let alpha = if w[k][k] > 0.0 { -norm } else { norm };
            for i in k..NM {
                v[k][i] = w[k][i];
            }
            v[k][k] -= alpha;
            let vv: f64 = (k..NM).map(|i| v[k][i] * v[k][i]).sum();
            beta[k] = 2.0 / vv;
            // Apply to the later columns of J_m^T.
            for c in k + 1..NT {
                let dot: f64 = (k..NM).map(|i| v[k][i] * w[c][i]).sum();
                for i in k..NM {
                    w[c][i] -= beta[k] * dot * v[k][i];
                }
            }
        }
        // N's columns: Q e_j for j = NT..NM, Q = H_0 H_1 ... H_(NT-1).
        let mut n = [[0.0_f64; NM]; NM];
        for c in 0..r {
            let col = &mut n[c];
            col[NT + c] = 1.0;
            for k in (0..NT).rev() {
                let dot: f64 = (k..NM).map(|i| v[k][i] * col[i]).sum();
                for i in k..NM {
                    col[i] -= beta[k] * dot * v[k][i];
                }
            }
        }
        // B = H_bm N (NB x r, by columns) and G = B^T B's Cholesky factor L (lower).
        let mut b = [[0.0_f64; NB]; NM];
        for c in 0..r {
            for row in 0..NB {
                b[c][row] = (0..NM).map(|i| h_bm[(row, i)] * n[c][i]).sum();
            }
        }
        let mut l = [[0.0_f64; NM]; NM];
        for i in 0..r {
            for j in 0..=i {
                let mut sum: f64 = (0..NB).map(|row| b[i][row] * b[j][row]).sum();
                for k in 0..j {
                    sum -= l[i][k] * l[j][k];
                }
                if i == j {
                    if !(sum > 0.0) {
                        return None;
                    }
                    l[i][i] = sum.sqrt();
                } else {
                    l[i][j] = sum / l[j][j];
                }
            }
        }
        // X = G^-1 B^T (r x NB) by the two triangular solves, column by column of B^T; then
        // A^+ = N X.
        let mut pinv = SMatrix::<f64, NM, NB>::zeros();
        for col in 0..NB {
            let mut y = [0.0_f64; NM];
            for i in 0..r {
                let mut sum = b[i][col];
                for k in 0..i {
                    sum -= l[i][k] * y[k];
                }
                y[i] = sum / l[i][i];
            }
            for i in (0..r).rev() {
                let mut sum = y[i];
                for k in i + 1..r {
                    sum -= l[k][i] * y[k];
                }
                y[i] = sum / l[i][i];
            }
            for row in 0..NM {
                pinv[(row, col)] = (0..r).map(|c| n[c][row] * y[c]).sum();
            }
        }
        Some(ReactionPseudoInverse { pinv, ..health })
    }
}

/// Which eigenvalues of `A A^T` the truncation keeps: the `rank` largest, less those below
/// `cutoff^2` of the largest (but the largest itself).
struct Kept<const NB: usize> {
    /// Indices by decreasing eigenvalue.
    order: [usize; NB],
    count: usize,
    health: f64,
    largest: f64,
}

impl<const NB: usize> Kept<NB> {
    fn new(eigenvalues: &nalgebra::SVector<f64, NB>, rank: usize, relative_cutoff: f64) -> Self {
        let mut order: [usize; NB] = std::array::from_fn(|i| i);
        order.sort_by(|&i, &j| eigenvalues[j].total_cmp(&eigenvalues[i]));
        let largest_eigenvalue = eigenvalues[order[0]];
        let threshold = relative_cutoff * relative_cutoff * largest_eigenvalue;
        let mut count = 0;
        for (n, &i) in order.iter().take(rank).enumerate() {
            if n > 0 && eigenvalues[i] < threshold {
                break;
            }
            count += 1;
        }
        Kept { order, count, health: eigenvalues[order[count - 1]].max(0.0).sqrt(), largest: largest_eigenvalue.max(0.0).sqrt() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The null-space basis path gives the eigen-decomposition's pseudo-inverse and health
    /// figures to rounding, for random 6 x 7 `H_bm` and 3 x 7 `J_m` (spatial7's sizes), and
    /// satisfies the Moore-Penrose conditions `A A^+ A = A`, `A^+ A A^+ = A^+`.
    #[test]
    fn the_null_basis_pseudo_inverse_is_the_truncated_one() {
        let mut seed = 12345u64;
        let mut uniform = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..200 {
            let h_bm = SMatrix::<f64, 6, 7>::from_fn(|_, _| 100.0 * uniform());
            let j_m = SMatrix::<f64, 3, 7>::from_fn(|_, _| uniform());
            let arm = ArmPseudoInverse::new(&j_m, 1e-6).unwrap();
            let a = h_bm * arm.projector;
            let truth = ReactionPseudoInverse::truncated(&a, 4, 0.0);
            let basis = ReactionPseudoInverse::through_null_basis(&h_bm, &j_m, &arm.projector, 4, 0.0).unwrap();
            let scale = truth.pinv.norm();
            assert!((basis.pinv - truth.pinv).norm() <= 1e-9 * scale, "{:e}", (basis.pinv - truth.pinv).norm() / scale);
            assert!((basis.health - truth.health).abs() <= 1e-12 * truth.largest && (basis.largest - truth.largest).abs() <= 1e-12 * truth.largest);
            assert_eq!(basis.kept, 4);
            assert!((a * basis.pinv * a - a).norm() <= 1e-10 * a.norm());
            assert!((basis.pinv * a * basis.pinv - basis.pinv).norm() <= 1e-9 * scale);
        }
        // A cut-off that drops a direction leaves the decision to the eigen path.
        let h_bm = SMatrix::<f64, 6, 7>::from_fn(|r, c| if r == c { [1.0, 1.0, 1.0, 1e-3, 1.0, 1.0][r] } else { 0.0 });
        let j_m = SMatrix::<f64, 3, 7>::from_fn(|r, c| if c == r + 4 { 1.0 } else { 0.0 });
        let s = ArmPseudoInverse::new(&j_m, 1e-6).unwrap().projector;
        assert!(ReactionPseudoInverse::through_null_basis(&h_bm, &j_m, &s, 4, 0.1).is_none());
    }
}
