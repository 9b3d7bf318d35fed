//! The mechanics: the model of the flexible base and the arm, the algorithms over
//! `(model, data, q, qd)` that fill its workspace, and their exact tangents.

pub mod planar;
pub mod spatial;

pub use planar::*;
