//! The symmetric eigen-decomposition at any size the crate uses, on nalgebra's fixed-size
//! solver. nalgebra asks its dimension for a type-level number (`ToTypenum`), which a const
//! generic size does not provide, so the size is matched once here against the concrete
//! ones: the same solver, the same numbers, for code that is generic over the size.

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
}
