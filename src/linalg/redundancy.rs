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
