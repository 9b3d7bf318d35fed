//! The one error type of the library. Every fallible call returns it; the C ABI and the
//! FMI layer translate it into their own status codes and messages.
//!
//! Every message is one line of at most [`MAX_MESSAGE_CHARS`] characters, its numbers in
//! the compact form of [`g`] (C's `%g`): a user's 1e308 prints as `1e+308`, not as 309 digits.

use std::fmt::{self, Write as _};

/// Longest message an [`Error`] displays, in characters (longer text is cut with `...`).
pub const MAX_MESSAGE_CHARS: usize = 199;

/// A number in the compact form of C's `%g` (6 significant digits, exponent form below
/// 1e-4 and from 1e6 on, no trailing zeros): `1748`, `0.001`, `1.5e-07`, `1e+308`, `NaN`,
/// `inf`. Every number in an error message goes through this.
pub fn g(value: f64) -> G {
    G(value)
}

/// See [`g`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct G(pub f64);

impl fmt::Display for G {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const SIGNIFICANT: i32 = 6;
        let v = self.0;
        if v.is_nan() {
            return f.write_str("NaN");
        }
        if v.is_infinite() {
            return f.write_str(if v > 0.0 { "inf" } else { "-inf" });
        }
        if v == 0.0 {
            return f.write_str(if v.is_sign_negative() { "-0" } else { "0" });
        }
        // The decimal exponent after rounding to SIGNIFICANT digits, as %g decides it.
        let rounded = format!("{:.*e}", (SIGNIFICANT - 1) as usize, v);
        let (mantissa, exponent) = rounded.split_once('e').expect("exponent form has an e");
        let exponent: i32 = exponent.parse().expect("exponent form has an integer exponent");
        if exponent < -4 || exponent >= SIGNIFICANT {
            let mantissa = trim_zeros(mantissa);
            write!(f, "{mantissa}e{}{:02}", if exponent < 0 { '-' } else { '+' }, exponent.abs())
        } else {
            let decimals = (SIGNIFICANT - 1 - exponent).max(0) as usize;
            f.write_str(trim_zeros(&format!("{v:.decimals$}")))
        }
    }
}

fn trim_zeros(text: &str) -> &str {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        text
    }
}

/// `text` as one line (line breaks and tabs become spaces) of at most `max` characters.
pub fn one_line(text: &str, max: usize) -> String {
    let mut out = String::with_capacity(text.len().min(4 * max));
    for (count, c) in text.chars().enumerate() {
        if count == max {
            // Cut at a character boundary, leaving room for the mark.
            let keep: String = out.chars().take(max.saturating_sub(3)).collect();
            return keep + "...";
        }
        out.push(if c.is_control() { ' ' } else { c });
    }
    out
}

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
    /// A request would take more work or memory than the documented limit allows
    /// (see [`crate::limits`]); refused before it starts.
    LimitExceeded { what: String, value: f64, limit: f64 },
}

impl Error {
    /// The message before it is made one line and capped.
    fn write_raw(&self, f: &mut String) -> fmt::Result {
        match self {
            Error::InvalidParameter { name, reason } => write!(f, "invalid parameter `{name}`: {reason}"),
            Error::WrongSize { name, expected, got } => write!(f, "`{name}` has {got} entries, expected {expected}"),
            Error::NonFinite { name } => write!(f, "`{name}` is NaN or infinite"),
            Error::KinematicSingularity { time, sigma_min } => {
                write!(f, "kinematic singularity at t = {} s: smallest singular value of J_m is {} m", g(*time), g(*sigma_min))
            }
            Error::RedundancySingular { time, health, floor } => write!(
                f,
                "redundancy resolution singular at t = {} s: smallest kept singular value of H_bm S {} < floor {} (4+ links: relative_rank_cutoff 0.2 drops weak directions)",
                g(*time),
                g(*health),
                g(*floor)
            ),
            Error::Unreachable { time, point, distance, limit } => write!(
                f,
                "trajectory unreachable at t = {} s: point ({}, {}) m is {} m from the first joint, past the usable limit {} m (reach less margin)",
                g(*time),
                g(point[0]),
                g(point[1]),
                g(*distance),
                g(*limit)
            ),
            Error::Diverged { time, cause } => write!(f, "simulation diverged at t = {} s: {cause}", g(*time)),
            Error::Riccati { reason } => write!(f, "Riccati solver failed: {reason}"),
            Error::NotPositiveDefinite { what } => write!(f, "{what} is not positive definite"),
            Error::Json(msg) => write!(f, "JSON error: {msg}"),
            Error::Io(msg) => write!(f, "I/O error: {msg}"),
            Error::LimitExceeded { what, value, limit } => write!(f, "{what}: {} exceeds the limit of {}", g(*value), g(*limit)),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut raw = String::new();
        self.write_raw(&mut raw)?;
        f.write_str(&one_line(&raw, MAX_MESSAGE_CHARS))
    }
}

impl std::error::Error for Error {}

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
