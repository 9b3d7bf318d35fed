//! The one error type of the library. Every fallible call returns it; the C ABI and the
//! FMI layer translate it into their own status codes and messages.

use std::fmt;

/// What went wrong, with enough context to act on it.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A parameter is out of its valid range (non-positive mass, CoM outside its link...).
    InvalidParameter { name: String, reason: String },
    /// An array has the wrong number of entries.
    WrongSize { name: String, expected: usize, got: usize },
    /// A NaN or infinite number where a finite one is required.
    NonFinite { name: String },
    /// The arm Jacobian `J_m` lost rank: the tip cannot move in some task direction.
    KinematicSingularity { time: f64, sigma_min: f64 },
    /// `H_bm S` collapsed: the null-space motion can no longer shape the base reaction.
    RedundancySingular { time: f64, health: f64, floor: f64 },
    /// The trajectory leaves the arm's workspace (with the configured margin).
    Unreachable { time: f64, point: [f64; 2], distance: f64, limit: f64 },
    /// The simulation blew up; `cause` says how.
    Diverged { time: f64, cause: String },
    /// The Riccati solver did not converge.
    Riccati { reason: String },
    /// The mass matrix is not positive definite (non-physical parameters or state).
    NotPositiveDefinite { what: String },
    /// JSON could not be parsed or written.
    Json(String),
    /// File system error (CLI and packaging).
    Io(String),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidParameter { name, reason } => write!(f, "invalid parameter `{name}`: {reason}"),
            Error::WrongSize { name, expected, got } => {
                write!(f, "`{name}` has {got} entries, expected {expected}")
            }
            Error::NonFinite { name } => write!(f, "`{name}` is NaN or infinite"),
            Error::KinematicSingularity { time, sigma_min } => write!(
                f,
                "kinematic singularity at t = {time:.4} s: smallest singular value of J_m is {sigma_min:.3e} m"
            ),
            Error::RedundancySingular { time, health, floor } => write!(
                f,
                "redundancy resolution singular at t = {time:.4} s: smallest retained singular value of H_bm S is {health:.3e}, below the floor {floor:.3e} (for arms of 4 or more links, a relative_rank_cutoff such as 0.2 drops weak directions instead)"
            ),
            Error::Unreachable { time, point, distance, limit } => write!(
                f,
                "trajectory unreachable at t = {time:.4} s: point ({:.4}, {:.4}) m is {distance:.6} m from the first joint, past the usable limit of {limit:.6} m (the reach less its margin)",
                point[0], point[1]
            ),
            Error::Diverged { time, cause } => write!(f, "simulation diverged at t = {time:.4} s: {cause}"),
            Error::Riccati { reason } => write!(f, "Riccati solver failed: {reason}"),
            Error::NotPositiveDefinite { what } => write!(f, "{what} is not positive definite"),
            Error::Json(msg) => write!(f, "JSON error: {msg}"),
            Error::Io(msg) => write!(f, "I/O error: {msg}"),
        }
    }
}

impl std::error::Error for Error {}

impl Error {
    /// The same error with the parameter it names placed under `prefix` (`links[0].mass`
    /// becomes `controller_system.links[0].mass`), for a parameter set checked inside another.
    pub fn within(self, prefix: &str) -> Self {
        match self {
            Error::InvalidParameter { name, reason } => Error::InvalidParameter { name: format!("{prefix}.{name}"), reason },
            Error::WrongSize { name, expected, got } => Error::WrongSize { name: format!("{prefix}.{name}"), expected, got },
            Error::NonFinite { name } => Error::NonFinite { name: format!("{prefix}.{name}") },
            other => other,
        }
    }
}

impl From<serde_json::Error> for Error {
    fn from(e: serde_json::Error) -> Self {
        Error::Json(e.to_string())
    }
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Io(e.to_string())
    }
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Refuses a non-finite number, naming it.
pub(crate) fn check_finite(name: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinite { name: name.to_string() })
    }
}

/// Refuses a slice with any non-finite entry, naming the slice.
pub(crate) fn check_all_finite(name: &str, values: &[f64]) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite { name: name.to_string() })
    }
}
