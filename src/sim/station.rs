//! A small station for the embedding examples: one rigid module (a few tonnes) on its own
//! springs to the inertial frame, carrying the arm's mount. It takes the force the base
//! springs put on the mount and gives the mount's pose and velocity: the other half of the
//! plant's mount port. RK4 with the force held over each step, like the plant.

use nalgebra::Vector3;

use crate::error::{check_all_finite, Error, Result};
use crate::multibody::planar::Mount;

// The parameters live with the others (a run's file has a `station` section); named here too.
pub use crate::params::StationParams;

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

    /// Model Exchange: takes the master's time (the dynamics are autonomous; nothing moves).
    pub fn set_time(&mut self, time: f64) -> Result<()> {
        if !time.is_finite() {
            return Err(Error::NonFinite { name: "time".into() });
        }
        self.time = time;
        Ok(())
    }

    /// Model Exchange: takes the master's state, checked.
    pub fn set_state(&mut self, pose: Vector3<f64>, velocity: Vector3<f64>) -> Result<()> {
        check_all_finite("station pose", pose.as_slice())?;
        check_all_finite("station velocity", velocity.as_slice())?;
        self.pose = pose;
        self.velocity = velocity;
        Ok(())
    }

    /// The acceleration at the current state with the held force: what each RK4 stage of
    /// [`Station::advance_to`] evaluates.
    pub fn acceleration_now(&self) -> Vector3<f64> {
        self.acceleration(&self.pose, &self.velocity)
    }

    /// Its exact tangent along `(dpose, dvelocity, dforce)` (the dynamics are linear).
    pub fn acceleration_tangent(&self, dpose: &Vector3<f64>, dvelocity: &Vector3<f64>, dforce: &Vector3<f64>) -> Vector3<f64> {
        let p = &self.params;
        (dforce - Vector3::from(p.stiffness).component_mul(dpose) - Vector3::from(p.damping).component_mul(dvelocity)).component_div(&Vector3::from(p.inertia))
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

/// Plain-number export/import of the station's evolving part (pose, velocity, time, held
/// force), so a saved station continues bitwise.
impl Station {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        out.put_all(self.pose.as_slice());
        out.put_all(self.velocity.as_slice());
        out.put(self.time);
        out.put_all(self.force.as_slice());
    }

    /// Restores what [`Station::export_plain`] wrote; refuses non-finite numbers and leaves
    /// the station as it was on any error.
    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        let mut restored = self.clone();
        input.take_into(restored.pose.as_mut_slice())?;
        input.take_into(restored.velocity.as_mut_slice())?;
        restored.time = input.take()?;
        input.take_into(restored.force.as_mut_slice())?;
        if !(restored.pose.iter().chain(restored.velocity.iter()).chain(restored.force.iter()).all(|v| v.is_finite()) && restored.time.is_finite()) {
            return Err(Error::NonFinite { name: "saved station state".into() });
        }
        *self = restored;
        Ok(())
    }
}
