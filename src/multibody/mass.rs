//! Solving with the mass matrix `H = [[H_b, H_bm], [H_bm^T, H_m]]`, kept as its blocks: by
//! the Schur complement of `H_m`, with two fixed-size factorisations of the two diagonal
//! blocks. A model names the one it uses ([`super::Multibody::MassFactor`]): the planar
//! model keeps nalgebra's Cholesky factors (its published runs are pinned to their bits),
//! the spatial model the square-root-free [`LdlFactor`], about twice as fast at its sizes.

use std::fmt::Debug;

use nalgebra::{SMatrix, SVector};

use super::{Coordinates, Data};
use crate::error::{Error, Result};

/// A factorisation of `H` for several solves at one configuration.
pub trait MassMatrixSolver<const NB: usize, const NM: usize>: Clone + Debug + Sized {
    /// Factors the blocks in `data`; refuses a mass matrix that is not positive definite.
    fn factor<K, const NT: usize>(data: &Data<K, NB, NT, NM>) -> Result<Self>;

    /// `H^-1 rhs`.
    fn solve(&self, rhs: &Coordinates<NB, NM>) -> Coordinates<NB, NM>;

    /// The smallest pivot of the factorisation (the square of a Cholesky factor's smallest
    /// diagonal entry), for the usability check of a new model.
    fn smallest_pivot(&self) -> f64;
}

/// `H` by the Schur complement of `H_m`, both blocks by nalgebra's Cholesky factorisation.
#[derive(Debug, Clone)]
pub struct CholeskyFactor<const NB: usize, const NM: usize> {
    chol_m: nalgebra::Cholesky<f64, nalgebra::Const<NM>>,
    /// `H_m^-1 H_bm^T`.
    hm_inv_hbm_t: SMatrix<f64, NM, NB>,
    chol_s: nalgebra::Cholesky<f64, nalgebra::Const<NB>>,
    h_bm: SMatrix<f64, NB, NM>,
}

impl<const NB: usize, const NM: usize> MassMatrixSolver<NB, NM> for CholeskyFactor<NB, NM> {
    fn factor<K, const NT: usize>(data: &Data<K, NB, NT, NM>) -> Result<Self> {
        let chol_m = data.h_m.cholesky().ok_or_else(|| Error::NotPositiveDefinite { what: "arm mass matrix H_m".into() })?;
        let hm_inv_hbm_t = chol_m.solve(&data.h_bm.transpose());
        let schur = data.h_b - data.h_bm * hm_inv_hbm_t;
        let chol_s = schur.cholesky().ok_or_else(|| Error::NotPositiveDefinite { what: "base Schur complement of H".into() })?;
        Ok(CholeskyFactor { chol_m, hm_inv_hbm_t, chol_s, h_bm: data.h_bm })
    }

    fn solve(&self, rhs: &Coordinates<NB, NM>) -> Coordinates<NB, NM> {
        let z = self.chol_m.solve(&rhs.arm); // H_m^-1 r_m
        let qdd_b = self.chol_s.solve(&(rhs.base - self.h_bm * z));
        let qdd_m = z - self.hm_inv_hbm_t * qdd_b;
        Coordinates { base: qdd_b, arm: qdd_m }
    }

    fn smallest_pivot(&self) -> f64 {
        self.chol_m.l_dirty().diagonal().iter().chain(self.chol_s.l_dirty().diagonal().iter()).fold(f64::INFINITY, |a, v| a.min(v * v))
    }
}

/// `H` factored with the arm first, `H = L D L^T` with `L = [[L_m, 0], [X, L_s]]` unit lower
/// triangular: `L_m D_m L_m^T = H_m`, `X = Y D_m^-1` with `Y = H_bm L_m^-T`, and
/// `L_s D_s L_s^T = H_b - Y D_m^-1 Y^T`, the Schur complement of `H_m`. Both factors are
/// Cholesky factors of fixed size in their square-root-free form (`L sqrt(D)`), so nothing
/// allocates and no pivot waits on a square root.
#[derive(Debug, Clone)]
pub struct LdlFactor<const NB: usize, const NM: usize> {
    arm: Ldl<NM>,
    /// `Y = H_bm L_m^-T`.
    y: SMatrix<f64, NB, NM>,
    base: Ldl<NB>,
}

/// `A = L D L^T` with `L` unit lower triangular (its strict lower triangle; the rest of the
/// matrix holds stale numbers) and `D` diagonal, kept with its reciprocals.
#[derive(Debug, Clone, Copy)]
struct Ldl<const N: usize> {
    l: SMatrix<f64, N, N>,
    d: SVector<f64, N>,
    inv_d: SVector<f64, N>,
}

impl<const N: usize> Ldl<N> {
    /// Factors the symmetric matrix `a` (read from its lower triangle); `None` if a pivot
    /// is not positive (not positive definite, or NaN).
    #[inline(always)]
    fn new(mut a: SMatrix<f64, N, N>) -> Option<Self> {
        let mut d = SVector::<f64, N>::zeros();
        let mut inv_d = SVector::<f64, N>::zeros();
        let mut w = SVector::<f64, N>::zeros();
        for j in 0..N {
            // w_k = L_jk D_k.
            let mut pivot = a[(j, j)];
            for k in 0..j {
                w[k] = a[(j, k)] * d[k];
                pivot -= a[(j, k)] * w[k];
            }
            if pivot.is_nan() || pivot <= 0.0 {
                return None;
            }
            d[j] = pivot;
            let inv = 1.0 / pivot;
            inv_d[j] = inv;
            for i in j + 1..N {
                let mut v = a[(i, j)];
                for k in 0..j {
                    v -= a[(i, k)] * w[k];
                }
                a[(i, j)] = v * inv;
            }
        }
        Some(Ldl { l: a, d, inv_d })
    }

    /// `L^-1 b`.
    #[inline(always)]
    fn forward(&self, b: &mut SVector<f64, N>) {
        for i in 1..N {
            let mut v = b[i];
            for k in 0..i {
                v -= self.l[(i, k)] * b[k];
            }
            b[i] = v;
        }
    }

    /// `L^-T b`.
    #[inline(always)]
    fn backward(&self, b: &mut SVector<f64, N>) {
        for i in (0..N.saturating_sub(1)).rev() {
            let mut v = b[i];
            for k in i + 1..N {
                v -= self.l[(k, i)] * b[k];
            }
            b[i] = v;
        }
    }

    /// `A^-1 b`.
    #[inline(always)]
    fn solve(&self, b: &mut SVector<f64, N>) {
        self.forward(b);
        b.component_mul_assign(&self.inv_d);
        self.backward(b);
    }
}

impl<const NB: usize, const NM: usize> MassMatrixSolver<NB, NM> for LdlFactor<NB, NM> {
    #[inline(always)]
    fn factor<K, const NT: usize>(data: &Data<K, NB, NT, NM>) -> Result<Self> {
        let arm = Ldl::new(data.h_m).ok_or_else(|| Error::NotPositiveDefinite { what: "arm mass matrix H_m".into() })?;
        // Y L_m^T = H_bm, one column of Y at a time, all base rows together.
        let mut y = data.h_bm;
        for i in 1..NM {
            let mut column = y.column(i).into_owned();
            for k in 0..i {
                column -= y.column(k) * arm.l[(i, k)];
            }
            y.set_column(i, &column);
        }
        // H_b - Y D_m^-1 Y^T, lower triangle only (the factorisation reads no more).
        let mut schur = data.h_b;
        for c in 0..NB {
            let mut yc = SVector::<f64, NM>::zeros();
            for k in 0..NM {
                yc[k] = y[(c, k)] * arm.inv_d[k];
            }
            for r in c..NB {
                let mut v = schur[(r, c)];
                for k in 0..NM {
                    v -= y[(r, k)] * yc[k];
                }
                schur[(r, c)] = v;
            }
        }
        let base = Ldl::new(schur).ok_or_else(|| Error::NotPositiveDefinite { what: "base Schur complement of H".into() })?;
        Ok(LdlFactor { arm, y, base })
    }

    #[inline(always)]
    fn solve(&self, rhs: &Coordinates<NB, NM>) -> Coordinates<NB, NM> {
        // Forward with [[L_m, 0], [X, L_s]], X = Y D_m^-1; scale by D^-1; back with the transpose.
        let mut u_m = rhs.arm;
        self.arm.forward(&mut u_m);
        let v_m = u_m.component_mul(&self.arm.inv_d);
        let mut x_b = rhs.base - self.y * v_m;
        self.base.solve(&mut x_b);
        let mut x_m = (u_m - self.y.tr_mul(&x_b)).component_mul(&self.arm.inv_d);
        self.arm.backward(&mut x_m);
        Coordinates { base: x_b, arm: x_m }
    }

    fn smallest_pivot(&self) -> f64 {
        self.arm.d.min().min(self.base.d.min())
    }
}
