//! Redundancy resolution: the pseudo-inverse of `J_m`, the null-space projector `S`, and the
//! rank-cut pseudo-inverse of `H_bm S` with its health figure.
//!
//! `H_bm S` is `3 x NM` of rank `r = min(3, NM - 2)` by construction (S has rank `NM - 2`),
//! so its remaining singular values are rounding noise. The policy is explicit: keep the
//! `r` largest singular values, drop the rest, and report the smallest kept one as the
//! health figure. A relative floor on it turns a collapse into an error instead of a
//! pseudo-inverse that amplifies noise. For arms of 4 or more links (`r >= 2`) an optional
//! relative cut-off also drops real but weak directions (`sigma_i < cutoff * sigma_1`): a
//! truncated SVD, which trades exact optimality for null-space accelerations that stay bounded.

use nalgebra::{Matrix2, Matrix3, SMatrix, SymmetricEigen};

use crate::multibody::N_T;

/// Pseudo-inverse of the `2 x NM` arm Jacobian, exact (`J_m J_m^T` inverted in closed
/// form), and the smallest singular value of `J_m` that guards it.
#[derive(Debug, Clone, Copy)]
pub struct ArmPseudoInverse<const NM: usize> {
    /// `J_m^+ = J_m^T (J_m J_m^T)^-1`, `NM x 2`.
    pub pinv: SMatrix<f64, NM, 2>,
    /// Null-space projector `S = I - J_m^+ J_m`, symmetric and idempotent.
    pub projector: SMatrix<f64, NM, NM>,
    /// Smallest singular value of `J_m`, m.
    pub sigma_min: f64,
}

impl<const NM: usize> ArmPseudoInverse<NM> {
    /// `None` when the smallest singular value of `J_m` is below `sigma_floor` (kinematic singularity).
    pub fn new(j_m: &SMatrix<f64, 2, NM>, sigma_floor: f64) -> Option<Self> {
        let gram: Matrix2<f64> = j_m * j_m.transpose();
        // Eigenvalues of the symmetric 2x2 Gram matrix in closed form.
        let half_trace = 0.5 * (gram[(0, 0)] + gram[(1, 1)]);
        let det = gram[(0, 0)] * gram[(1, 1)] - gram[(0, 1)] * gram[(1, 0)];
        let disc = (half_trace * half_trace - det).max(0.0).sqrt();
        let lambda_min = det / (half_trace + disc); // stable form of half_trace - disc
        let sigma_min = lambda_min.max(0.0).sqrt();
        // Written so that a NaN fails the test too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(sigma_min > sigma_floor) {
            return None;
        }
        let inv = Matrix2::new(gram[(1, 1)], -gram[(0, 1)], -gram[(1, 0)], gram[(0, 0)]) / det;
        let pinv = j_m.transpose() * inv;
        let projector = SMatrix::<f64, NM, NM>::identity() - pinv * j_m;
        Some(ArmPseudoInverse { pinv, projector, sigma_min })
    }
}

/// Rank of `H_bm S` for an arm of `NM` links: `min(3, NM - N_t)`.
pub const fn reaction_rank(nm: usize) -> usize {
    let r = nm.saturating_sub(N_T);
    if r < 3 {
        r
    } else {
        3
    }
}

/// Rank-cut pseudo-inverse of `A = H_bm S` (`3 x NM`).
#[derive(Debug, Clone, Copy)]
pub struct ReactionPseudoInverse<const NM: usize> {
    /// `[H_bm S]^+`, `NM x 3`.
    pub pinv: SMatrix<f64, NM, 3>,
    /// Smallest kept singular value of `H_bm S` (kg m or kg m^2): the health figure.
    /// Zero for an arm without redundancy.
    pub health: f64,
    /// Largest singular value of `H_bm S`; `health / largest` is the conditioning of the resolution.
    pub largest: f64,
    /// Number of singular directions kept (at most `min(3, NM - 2)`).
    pub kept: usize,
}

impl<const NM: usize> ReactionPseudoInverse<NM> {
    /// `A^+ = A^T U_r diag(1/sigma_i^2) U_r^T` from the eigen-decomposition of the
    /// symmetric 3x3 `A A^T = U diag(sigma_i^2) U^T`, keeping the `r` largest.
    pub fn new(a: &SMatrix<f64, 3, NM>) -> Self {
        Self::truncated(a, 0.0)
    }

    /// As [`ReactionPseudoInverse::new`], also dropping the kept directions whose singular
    /// value is below `relative_cutoff * sigma_1` (the largest is always kept).
    pub fn truncated(a: &SMatrix<f64, 3, NM>, relative_cutoff: f64) -> Self {
        let rank = reaction_rank(NM);
        if rank == 0 {
            return ReactionPseudoInverse { pinv: SMatrix::zeros(), health: 0.0, largest: 0.0, kept: 0 };
        }
        let gram: Matrix3<f64> = a * a.transpose();
        let eig = SymmetricEigen::new(gram);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
        let largest_eigenvalue = eig.eigenvalues[order[0]];
        let threshold = relative_cutoff * relative_cutoff * largest_eigenvalue;
        let mut core = Matrix3::zeros();
        let mut kept = 0;
        for (n, &i) in order.iter().take(rank).enumerate() {
            let lambda = eig.eigenvalues[i];
            if n > 0 && lambda < threshold {
                break;
            }
            if lambda > 0.0 {
                let u = eig.eigenvectors.column(i);
                core += u * u.transpose() / lambda;
            }
            kept += 1;
        }
        let health = eig.eigenvalues[order[kept - 1]].max(0.0).sqrt();
        let largest = largest_eigenvalue.max(0.0).sqrt();
        ReactionPseudoInverse { pinv: a.transpose() * core, health, largest, kept }
    }
}
