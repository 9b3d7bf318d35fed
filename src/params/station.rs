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

/// Where the mount is on the spatial station module: a frame of the module's body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MountAt {
    /// The mount frame's origin in the module's body frame, m.
    pub xyz: [f64; 3],
    /// Its orientation in the module's body frame (roll, pitch, yaw: URDF's `origin`
    /// convention, `Rz(yaw) Ry(pitch) Rx(roll)`), rad.
    pub rpy: [f64; 3],
}

impl Default for MountAt {
    /// At the module's own frame.
    fn default() -> Self {
        MountAt { xyz: [0.0; 3], rpy: [0.0; 3] }
    }
}

/// The spatial station module (`crate::sim::station6`): one rigid body on springs and dampers
/// to the inertial frame acting on its six chain coordinates `s = (x, y, z, rx, ry, rz)` (the
/// frame `Trans(x, y, z) Rx(rx) Ry(ry) Rz(rz)`, q_b's convention), carrying the mount at
/// `mount_at`. No gravity: the springs' rest pose is the equilibrium, as for the planar module.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpatialStationParams {
    /// The module's mass, kg.
    pub mass: f64,
    /// Its centre of mass in its body frame, m.
    pub com: [f64; 3],
    /// `[ixx, ixy, ixz, iyy, iyz, izz]` about the centre of mass, body axes, kg m^2 (as a
    /// spatial file's bodies).
    pub inertia: [f64; 6],
    /// Springs to the inertial frame on `s`, diagonal: N/m (x, y, z), N m/rad (rx, ry, rz).
    pub stiffness: [f64; 6],
    /// Viscous dampers on `sdot`, diagonal: N s/m, N m s/rad.
    pub damping: [f64; 6],
    /// The mount frame on the module.
    pub mount_at: MountAt,
    /// Initial chain coordinates `s`, m and rad, at rest.
    pub initial_pose: [f64; 6],
}

impl Default for SpatialStationParams {
    /// The planar module made spatial: 4 t with its centre of mass at its frame's origin,
    /// `(2.5e4, 2.5e4, 3e4)` kg m^2 principal moments, and springs that keep the planar
    /// module's in-plane modes (0.71 Hz x, 0.62 Hz y, 0.65 Hz rz) and put heave at 0.87 Hz
    /// (1.2e5 N/m) and the two tilts at 0.64 Hz (4e5 N m/rad); no damping; the mount at the
    /// module's frame.
    fn default() -> Self {
        SpatialStationParams {
            mass: 4000.0,
            com: [0.0; 3],
            inertia: [2.5e4, 0.0, 0.0, 2.5e4, 0.0, 3.0e4],
            stiffness: [8.0e4, 6.0e4, 1.2e5, 4.0e5, 4.0e5, 5.0e5],
            damping: [0.0; 6],
            mount_at: MountAt::default(),
            initial_pose: [0.0; 6],
        }
    }
}

/// How far from the chain's singularity `ry = +-pi/2` the module's coordinates may come:
/// `|cos ry|` at least this (0.08 degrees from it), where the rate map's inverse gains 1e3.
pub const STATION_SINGULARITY_COS: f64 = 1e-3;

impl SpatialStationParams {
    pub fn body(&self) -> crate::params::spatial::SpatialBodyParams {
        crate::params::spatial::SpatialBodyParams { mass: self.mass, com: self.com, inertia: self.inertia }
    }

    pub fn validate(&self) -> Result<()> {
        self.body().validate("station")?;
        for (name, values) in [("stiffness", &self.stiffness), ("damping", &self.damping), ("initial_pose", &self.initial_pose)] {
            check_all_finite(&format!("station.{name}"), values)?;
        }
        check_all_finite("station.mount_at.xyz", &self.mount_at.xyz)?;
        check_all_finite("station.mount_at.rpy", &self.mount_at.rpy)?;
        for (name, values) in [("stiffness", &self.stiffness), ("damping", &self.damping)] {
            if let Some(v) = values.iter().find(|v| **v < 0.0) {
                return Err(Error::InvalidParameter { name: format!("station.{name}"), reason: format!("must not be negative, got {}", g(*v)) });
            }
            for (i, v) in values.iter().enumerate() {
                limits::COEFFICIENT.check(format_args!("station.{name}[{i}]"), *v)?;
            }
        }
        for (i, v) in self.initial_pose.iter().enumerate() {
            limits::DEFLECTION.check(format_args!("station.initial_pose[{i}]"), *v)?;
        }
        for (i, v) in self.mount_at.xyz.iter().enumerate() {
            if v.abs() > limits::LENGTH.max {
                return Err(Error::InvalidParameter { name: format!("station.mount_at.xyz[{i}]"), reason: format!("magnitude {} exceeds {} m", g(v.abs()), g(limits::LENGTH.max)) });
            }
        }
        for (i, v) in self.mount_at.rpy.iter().enumerate() {
            limits::ANGLE.check(format_args!("station.mount_at.rpy[{i}]"), *v)?;
        }
        let ry = self.initial_pose[4];
        if ry.cos().abs() < STATION_SINGULARITY_COS {
            return Err(Error::InvalidParameter {
                name: "station.initial_pose[4]".into(),
                reason: format!("ry = {} rad is at the chain's singularity ry = +-pi/2 (|cos ry| below {})", g(ry), g(STATION_SINGULARITY_COS)),
            });
        }
        Ok(())
    }
}

/// What a run's `station` section is for its system: the planar module or the spatial one.
pub trait StationDescription: Clone + Copy + std::fmt::Debug + PartialEq + Default + Serialize + serde::de::DeserializeOwned + Send + Sync + 'static {
    fn validate(&self) -> Result<()>;
    fn into_any(self) -> AnyStationParams;
}

impl StationDescription for StationParams {
    fn validate(&self) -> Result<()> {
        StationParams::validate(self)
    }

    fn into_any(self) -> AnyStationParams {
        AnyStationParams::Planar(self)
    }
}

impl StationDescription for SpatialStationParams {
    fn validate(&self) -> Result<()> {
        SpatialStationParams::validate(self)
    }

    fn into_any(self) -> AnyStationParams {
        AnyStationParams::Spatial(self)
    }
}

/// A station module of either dimension (the station FMU's parameters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyStationParams {
    Planar(StationParams),
    Spatial(SpatialStationParams),
}

impl AnyStationParams {
    pub fn validate(&self) -> Result<()> {
        match self {
            AnyStationParams::Planar(s) => s.validate(),
            AnyStationParams::Spatial(s) => s.validate(),
        }
    }
}
