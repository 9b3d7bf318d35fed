//! Linear algebra the laws stand on: the redundancy resolution's pseudo-inverses, the real
//! Schur form, the Lyapunov solvers and the one Riccati solver of the LQR and coupled laws.

pub mod care;
pub mod eigen;
pub mod isa;
pub mod lyapunov;
pub mod redundancy;
pub mod schur;
