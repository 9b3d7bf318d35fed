//! The station module's parameters (the embedding examples' rigid module on springs).

use serde::{Deserialize, Serialize};

use crate::error::{check_all_finite, g, Error, Result};
use crate::limits;

/// A station module for the embedding examples (`crate::sim::station`): its constants, per axis
/// `(x, y, theta)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StationParams {
    /// Mass in x and y, kg, and moment of inertia about z, kg m^2.
    pub inertia: [f64; 3],
    /// Springs to the inertial frame: N/m, N/m, N m/rad.
    pub stiffness: [f64; 3],
    /// Viscous dampers to the inertial frame: N s/m, N s/m, N m s/rad.
    pub damping: [f64; 3],
    /// Initial pose `(x, y, theta)`, m and rad, at rest.
    pub initial_pose: [f64; 3],
}

impl Default for StationParams {
    /// A 4 t module, 3e4 kg m^2 about z, on springs that put its own modes at 0.71 Hz (x),
    /// 0.62 Hz (y) and 0.65 Hz (rotation); no damping, so energy exchanges are visible.
    fn default() -> Self {
        StationParams { inertia: [4000.0, 4000.0, 3.0e4], stiffness: [8.0e4, 6.0e4, 5.0e5], damping: [0.0; 3], initial_pose: [0.0; 3] }
    }
}

impl StationParams {
    pub fn validate(&self) -> Result<()> {
        for (name, values) in [("inertia", &self.inertia), ("stiffness", &self.stiffness), ("damping", &self.damping), ("initial_pose", &self.initial_pose)] {
            check_all_finite(&format!("station.{name}"), values)?;
        }
        if let Some(v) = self.inertia.iter().find(|v| **v <= 0.0) {
            return Err(Error::InvalidParameter { name: "station.inertia".into(), reason: format!("must be positive, got {}", g(*v)) });
        }
        for (name, values) in [("stiffness", &self.stiffness), ("damping", &self.damping)] {
            if let Some(v) = values.iter().find(|v| **v < 0.0) {
                return Err(Error::InvalidParameter { name: format!("station.{name}"), reason: format!("must not be negative, got {}", g(*v)) });
            }
        }
        // The documented magnitudes (see `limits`), as for the arm's bodies and springs.
        for i in 0..3 {
            let inertia = if i < 2 { limits::MASS } else { limits::INERTIA };
            inertia.check(format_args!("station.inertia[{i}]"), self.inertia[i])?;
            limits::COEFFICIENT.check(format_args!("station.stiffness[{i}]"), self.stiffness[i])?;
            limits::COEFFICIENT.check(format_args!("station.damping[{i}]"), self.damping[i])?;
            limits::DEFLECTION.check(format_args!("station.initial_pose[{i}]"), self.initial_pose[i])?;
        }
        Ok(())
    }
}
