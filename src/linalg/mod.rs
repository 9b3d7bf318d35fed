//! Linear algebra the laws stand on: the redundancy resolution's pseudo-inverses, the real
//! Schur form, and the Riccati equations of the two LQR laws.

pub mod care;
pub mod eigen;
pub mod redundancy;
pub mod riccati;
pub mod schur;
