//! FMI 2.0 co-simulation layer.

pub mod package;
