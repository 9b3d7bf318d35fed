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
        if !(-4..SIGNIFICANT).contains(&exponent) {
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

/// `text` as one line, with every number written with more digits than a double holds (more
/// than [`MOST_DIGITS`] after its leading zeros, as Rust's `{}` writes 1e17 or 1e300) or with
/// more than 7 leading zeros (1e-30) rewritten in exponent form (`1e17`, `1e300`, `1e-30`): for text formatted elsewhere (the FMU's
/// refusals name exact time points, so they keep the shortest round-trip digits rather than
/// `%g`'s six).
pub fn tidy_message(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        let (before, from) = rest.split_at(start);
        out.push_str(before);
        let len = from.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(from.len());
        let (number, after) = from.split_at(len);
        match number.parse::<f64>() {
            Ok(v) if number.len() > MOST_DIGITS + 7 || number.replace('.', "").trim_start_matches('0').len() > MOST_DIGITS => write!(out, "{v:e}").expect("writing to a String cannot fail"),
            _ => out.push_str(number),
        }
        rest = after;
    }
    out.push_str(rest);
    out.chars().map(|c| if c.is_control() { ' ' } else { c }).collect()
}

/// Most digits [`tidy_message`] leaves in a number: what a double's shortest round-trip
/// form can need.
pub const MOST_DIGITS: usize = 17;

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
    Unreachable { time: f64, point: Vec<f64>, distance: f64, limit: f64 },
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
                "redundancy resolution singular at t = {} s: smallest kept singular value of H_bm S {} < floor {} (arms of 4+ links: see relative_rank_cutoff)",
                g(*time),
                g(*health),
                g(*floor)
            ),
            Error::Unreachable { time, point, distance, limit } => {
                let side = if distance < limit { "inside the inner limit" } else { "beyond the reach limit" };
                write!(
                    f,
                    "trajectory unreachable at t = {} s: point ({}) m is {} m from the first joint, {} m {side} {} m",
                    g(*time),
                    point.iter().map(|v| g(*v).to_string()).collect::<Vec<_>>().join(", "),
                    g(*distance),
                    g((distance - limit).abs()),
                    g(*limit)
                )
            }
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
        // Text the callers formatted (names, reasons, causes) may hold a number in full.
        f.write_str(&one_line(&tidy_message(&raw), MAX_MESSAGE_CHARS))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_like_c_percent_g() {
        // Each against what C's printf("%g") prints.
        for (v, c) in [
            (1748.0, "1748"),
            (0.001, "0.001"),
            (1e-5, "1e-05"),
            (1.5e-7, "1.5e-07"),
            (123456.0, "123456"),
            (1234567.0, "1.23457e+06"),
            (1e308, "1e+308"),
            (-1e308, "-1e+308"),
            (f64::MAX, "1.79769e+308"),
            (5e-324, "4.94066e-324"),
            (9.045, "9.045"),
            (0.30000000000000004, "0.3"),
            (-2.5, "-2.5"),
            (99999.95, "99999.9"),
            (999999.5, "1e+06"),
            (0.0001, "0.0001"),
            (0.0, "0"),
        ] {
            assert_eq!(g(v).to_string(), c, "{v:e}");
        }
        assert_eq!(g(f64::NAN).to_string(), "NaN");
        assert_eq!(g(f64::NEG_INFINITY).to_string(), "-inf");
    }

    #[test]
    fn every_message_is_one_line_under_the_cap_whatever_it_carries() {
        let long = "x\ny".repeat(300);
        let extremes = [f64::MAX, -f64::MAX, 5e-324, f64::NAN, f64::INFINITY, 1e300];
        for v in extremes {
            let errors = [
                Error::InvalidParameter { name: long.clone(), reason: long.clone() },
                Error::WrongSize { name: long.clone(), expected: usize::MAX, got: 0 },
                Error::NonFinite { name: long.clone() },
                Error::KinematicSingularity { time: v, sigma_min: v },
                Error::RedundancySingular { time: v, health: v, floor: v },
                Error::Unreachable { time: v, point: vec![v, v, v], distance: v, limit: v },
                Error::Diverged { time: v, cause: long.clone() },
                Error::Riccati { reason: long.clone() },
                Error::NotPositiveDefinite { what: long.clone() },
                Error::Json(long.clone()),
                Error::Io(long.clone()),
                Error::LimitExceeded { what: long.clone(), value: v, limit: v },
            ];
            for e in errors {
                let text = e.to_string();
                assert!(text.chars().count() <= MAX_MESSAGE_CHARS, "{} characters: {text}", text.chars().count());
                assert!(!text.contains('\n'), "{text}");
            }
            // Without long strings, the numbers alone keep a message short and whole.
            let text = Error::Unreachable { time: v, point: vec![v, v, v], distance: v, limit: v }.to_string();
            assert!(!text.ends_with("..."), "{text}");
        }
        // Cut at a character boundary.
        assert_eq!(one_line(&"é".repeat(300), 10), format!("{}...", "é".repeat(7)));
        assert_eq!(one_line("a\tb\r\nc", 100), "a b  c");
    }

    #[test]
    fn logged_text_keeps_exact_numbers_but_not_three_hundred_digits() {
        let full = format!("stop time {} and step {}", 1e300, 0.11341519824463457);
        assert_eq!(tidy_message(&full), "stop time 1e300 and step 0.11341519824463457");
        assert_eq!(tidy_message("t = 1.5, 2\nvr 12"), "t = 1.5, 2 vr 12");
        assert_eq!(tidy_message("version 1.2.3"), "version 1.2.3");
        assert_eq!(tidy_message("Kp = -100000000000000000 and 0.018520863057952846"), "Kp = -1e17 and 0.018520863057952846");
        assert_eq!(tidy_message(&format!("{}", -1e-238)), "-1e-238");
    }
}
