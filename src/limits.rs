//! The documented bounds on what one request may ask for and on the magnitudes of the
//! physical parameters. Every entry point (Rust API, CLI, C ABI, FMU) checks them before the
//! work starts, so no request hangs, aborts on memory or overflows into NaN; a refusal names
//! the limit ([`Error::LimitExceeded`] or [`Error::InvalidParameter`]).
//!
//! The magnitude ranges are wide (several decades around any real manipulator) and chosen so
//! that the mass matrix and the velocity terms cannot overflow at a sane state: with masses
//! up to 1e9 kg and 6 links of up to 1e4 m, `H` stays below 1e19.

use std::fmt;

use crate::error::{g, Error, Result};

/// Most RK4 steps one request may run: a run's `duration / dt`, one `fbrms_sim_step` call,
/// one `fmi2DoStep`. At 3-7 us a step that is one to two hours of computing.
pub const MAX_STEPS: u64 = 1_000_000_000;

/// Most rows a [`crate::sim::recorder::Recorder`] holds (planned span / output interval + 1):
/// about 200 MB for the 3-link arm.
pub const MAX_RECORDED_ROWS: u64 = 1_000_000;

/// Most value references one `fmi2Get*` / `fmi2Set*` call may pass.
pub const MAX_VALUE_REFERENCES: usize = 1 << 20;

/// An inclusive range of a physical quantity, with its unit for messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub min: f64,
    pub max: f64,
    pub unit: &'static str,
}

/// Body mass, kg.
pub const MASS: Range = Range { min: 1e-6, max: 1e9, unit: "kg" };
/// Body moment of inertia about its centre of mass, kg m^2.
pub const INERTIA: Range = Range { min: 1e-12, max: 1e12, unit: "kg m^2" };
/// Body length (and figure-eight amplitude magnitude), m.
pub const LENGTH: Range = Range { min: 1e-4, max: 1e4, unit: "m" };
/// Base spring stiffness and damping, gains `kp`, `kd`, `D_mc`, `G` (their own SI units).
pub const COEFFICIENT: Range = Range { min: 0.0, max: 1e12, unit: "(SI)" };
/// The LQR's reaction weight `w`, 1/(N^2 s).
pub const LQR_WEIGHT: Range = Range { min: 1e-12, max: 1e12, unit: "1/(N^2 s)" };
/// Magnitude of an initial joint angle, rad (beyond it `sin`/`cos` lose sub-nanoradian resolution).
pub const ANGLE: Range = Range { min: -1e6, max: 1e6, unit: "rad" };
/// Magnitude of an initial base deflection entry, m or rad.
pub const DEFLECTION: Range = Range { min: -1e6, max: 1e6, unit: "m or rad" };
/// The tilt `ry` of a spatial mount, rad: the base's `Rx Ry Rz` chain is singular at
/// `ry = +-pi/2` (its RX and RZ axes align), so a mount tilted that far would carry the base
/// into it; 1.4 rad (80 degrees) leaves the base's own rotation room to swing.
pub const MOUNT_TILT: Range = Range { min: -1.4, max: 1.4, unit: "rad" };
/// Durations, periods and steps, s.
pub const TIME: Range = Range { min: 1e-9, max: 1e9, unit: "s" };

impl Range {
    /// Refuses `value` outside the range, naming `name` (formatted only then), the value and
    /// the range.
    pub fn check(&self, name: impl fmt::Display, value: f64) -> Result<()> {
        if value.is_nan() {
            return Err(Error::NonFinite { name: name.to_string() });
        }
        if value < self.min || value > self.max {
            return Err(Error::InvalidParameter { name: name.to_string(), reason: format!("{} is outside [{}, {}] {}", g(value), g(self.min), g(self.max), self.unit) });
        }
        Ok(())
    }
}

/// Steps a span of `span` seconds takes at `dt` (the last one shortened), refused past
/// [`MAX_STEPS`]. `what` names the request in the message.
pub fn check_steps(what: &str, span: f64, dt: f64) -> Result<u64> {
    if !(span.is_finite() && dt.is_finite() && dt > 0.0 && span >= 0.0) {
        return Err(Error::InvalidParameter { name: what.into(), reason: format!("needs a finite span >= 0 and a step > 0, got {} s at dt = {} s", g(span), g(dt)) });
    }
    let steps = (span / dt).ceil();
    if steps > MAX_STEPS as f64 {
        return Err(Error::LimitExceeded { what: format!("{what}: RK4 steps ({} s at dt = {} s)", g(span), g(dt)), value: steps, limit: MAX_STEPS as f64 });
    }
    Ok(steps as u64)
}

/// Refuses a count past `limit`, naming it.
pub fn check_count(what: &str, count: u64, limit: u64) -> Result<()> {
    if count > limit {
        return Err(Error::LimitExceeded { what: what.into(), value: count as f64, limit: limit as f64 });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_refuse_outside_values_naming_the_range() {
        MASS.check("m", 1.0).unwrap();
        MASS.check("m", MASS.max).unwrap();
        let e = MASS.check("base.mass", 1e308).unwrap_err().to_string();
        assert_eq!(e, "invalid parameter `base.mass`: 1e+308 is outside [1e-06, 1e+09] kg");
        assert!(matches!(MASS.check("m", f64::NAN), Err(Error::NonFinite { .. })));
        assert!(ANGLE.check("q", -2e6).is_err());
    }

    #[test]
    fn step_counts_are_bounded_before_any_work() {
        assert_eq!(check_steps("run", 1.0, 1e-3).unwrap(), 1000);
        assert_eq!(check_steps("run", 1.0005, 1e-3).unwrap(), 1001);
        let e = check_steps("run", 1e9, 1e-3).unwrap_err();
        assert!(matches!(e, Error::LimitExceeded { .. }));
        assert_eq!(e.to_string(), "run: RK4 steps (1e+09 s at dt = 0.001 s): 1e+12 exceeds the limit of 1e+09");
        assert!(matches!(check_steps("run", 1e308, 1e-3), Err(Error::LimitExceeded { .. })));
        assert!(check_steps("run", 1.0, 0.0).is_err());
        assert!(check_steps("run", f64::INFINITY, 1e-3).is_err());
        assert!(check_count("rows", 10, 9).is_err());
        check_count("rows", 9, 9).unwrap();
    }
}
