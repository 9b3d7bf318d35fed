//! A small station for the embedding examples: one rigid module (a few tonnes) on its own
//! springs to the inertial frame, carrying the arm's mount. It takes the force the base
//! springs put on the mount and gives the mount's pose and velocity: the other half of the
//! plant's mount port. RK4 with the force held over each step, like the plant.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{check_all_finite, Error, Result};
use crate::model::Mount;

/// The station module's constants, per axis `(x, y, theta)`.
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
            return Err(Error::InvalidParameter { name: "station.inertia".into(), reason: format!("must be positive, got {}", crate::error::g(*v)) });
        }
        for (name, values) in [("stiffness", &self.stiffness), ("damping", &self.damping)] {
            if let Some(v) = values.iter().find(|v| **v < 0.0) {
                return Err(Error::InvalidParameter { name: format!("station.{name}"), reason: format!("must not be negative, got {}", crate::error::g(*v)) });
            }
        }
        Ok(())
    }
}

/// The station's state and the force it holds over a step.
#[derive(Debug, Clone, PartialEq)]
pub struct Station {
    params: StationParams,
    pose: Vector3<f64>,
    velocity: Vector3<f64>,
    time: f64,
    /// Force and moment on the module from the mount, held over a step.
    force: Vector3<f64>,
}

impl Station {
    pub fn new(params: StationParams, time: f64) -> Result<Self> {
        params.validate()?;
        if !time.is_finite() {
            return Err(Error::NonFinite { name: "start time".into() });
        }
        Ok(Station { params, pose: Vector3::from(params.initial_pose), velocity: Vector3::zeros(), time, force: Vector3::zeros() })
    }

    pub fn params(&self) -> &StationParams {
        &self.params
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn pose(&self) -> &Vector3<f64> {
        &self.pose
    }

    pub fn velocity(&self) -> &Vector3<f64> {
        &self.velocity
    }

    /// Where the arm's mount is: the module's pose and velocity.
    pub fn mount(&self) -> Mount {
        Mount { pose: self.pose, velocity: self.velocity }
    }

    pub fn force(&self) -> &Vector3<f64> {
        &self.force
    }

    /// The force and moment the arm's mount puts on the module (the plant's mount force),
    /// held from now on.
    pub fn set_force(&mut self, force: Vector3<f64>) -> Result<()> {
        check_all_finite("station force", force.as_slice())?;
        self.force = force;
        Ok(())
    }

    fn acceleration(&self, pose: &Vector3<f64>, velocity: &Vector3<f64>) -> Vector3<f64> {
        let p = &self.params;
        (self.force - Vector3::from(p.stiffness).component_mul(pose) - Vector3::from(p.damping).component_mul(velocity)).component_div(&Vector3::from(p.inertia))
    }

    /// One RK4 step to `t_next` with the force held. An error leaves the station as it was.
    pub fn advance_to(&mut self, t_next: f64) -> Result<()> {
        let h = t_next - self.time;
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::InvalidParameter { name: "t_next".into(), reason: format!("must be after the current time {}, got {t_next}", self.time) });
        }
        let (p0, v0) = (self.pose, self.velocity);
        let k1 = (v0, self.acceleration(&p0, &v0));
        let s2 = (p0 + k1.0 * (h / 2.0), v0 + k1.1 * (h / 2.0));
        let k2 = (s2.1, self.acceleration(&s2.0, &s2.1));
        let s3 = (p0 + k2.0 * (h / 2.0), v0 + k2.1 * (h / 2.0));
        let k3 = (s3.1, self.acceleration(&s3.0, &s3.1));
        let s4 = (p0 + k3.0 * h, v0 + k3.1 * h);
        let k4 = (s4.1, self.acceleration(&s4.0, &s4.1));
        let pose = p0 + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (h / 6.0);
        let velocity = v0 + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (h / 6.0);
        if !(pose.iter().chain(velocity.iter()).all(|v| v.is_finite())) {
            return Err(Error::Diverged { time: t_next, cause: "non-finite station state".into() });
        }
        self.pose = pose;
        self.velocity = velocity;
        self.time = t_next;
        Ok(())
    }

    /// Kinetic plus spring energy of the module, J.
    pub fn energy(&self) -> f64 {
        let p = &self.params;
        0.5 * self.velocity.dot(&Vector3::from(p.inertia).component_mul(&self.velocity)) + 0.5 * self.pose.dot(&Vector3::from(p.stiffness).component_mul(&self.pose))
    }
}
