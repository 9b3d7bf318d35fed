//! The joint-limit report: over a run, per arm joint, the extremes that the arm's stated
//! limits (URDF's `<limit lower upper effort velocity>`, or a spatial file's `limits`) are
//! judged against. Nothing is enforced: the plant moves as it would without limits, and the
//! report says where, when and by how much a real arm would have been out of its ratings.
//!
//! The positions and rates are those of the states the run reaches (one observation per
//! state, the initial one included), the torque the one held over each step (the run's
//! `peak_torque`, which follows a sample's amended torque as the metrics do).

use nalgebra::SVector;

use crate::params::spatial::JointLimits;

/// What one joint reached against its limits, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimitFigures {
    /// The joint's limits (`None`: no limit of that kind).
    pub limits: JointLimits,
    /// Peak `|tau|`, N m.
    pub peak_torque: f64,
    /// Peak `|qd|`, rad/s.
    pub peak_velocity: f64,
    /// The first time the angle was strictly outside `[lower, upper]`, s.
    pub first_crossing: Option<f64>,
    /// The largest distance of the angle beyond its position limits, rad (0 when never out).
    pub worst_excess: f64,
}

impl JointLimitFigures {
    /// `peak |tau| / effort`, when the joint has an effort limit.
    pub fn effort_ratio(&self) -> Option<f64> {
        self.limits.effort.map(|e| self.peak_torque / e)
    }

    /// `peak |qd| / velocity limit`, when the joint has one.
    pub fn velocity_ratio(&self) -> Option<f64> {
        self.limits.velocity.map(|v| self.peak_velocity / v)
    }

    /// Whether the peak torque was above the effort limit.
    pub fn effort_crossed(&self) -> bool {
        self.limits.effort.is_some_and(|e| self.peak_torque > e)
    }

    /// Whether the angle left `[lower, upper]`.
    pub fn position_crossed(&self) -> bool {
        self.first_crossing.is_some()
    }

    /// Whether the peak rate was above the velocity limit.
    pub fn velocity_crossed(&self) -> bool {
        self.limits.velocity.is_some_and(|v| self.peak_velocity > v)
    }
}

/// The positions and rates of one joint so far.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Extremes {
    peak_velocity: f64,
    first_crossing: Option<f64>,
    worst_excess: f64,
}

/// Watches every state a run reaches against the arm's limits; fixed size, no allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct JointLimitMonitor<const NM: usize> {
    limits: [JointLimits; NM],
    joints: [Extremes; NM],
}

impl<const NM: usize> JointLimitMonitor<NM> {
    pub fn new(limits: [JointLimits; NM]) -> Self {
        JointLimitMonitor { limits, joints: [Extremes::default(); NM] }
    }

    /// Takes the arm's angles `q` and rates `qd` of the state at `time`.
    pub fn observe(&mut self, time: f64, q: &SVector<f64, NM>, qd: &SVector<f64, NM>) {
        for (k, (joint, limits)) in self.joints.iter_mut().zip(&self.limits).enumerate() {
            joint.peak_velocity = joint.peak_velocity.max(qd[k].abs());
            let below = limits.lower.map_or(0.0, |lower| lower - q[k]);
            let above = limits.upper.map_or(0.0, |upper| q[k] - upper);
            let excess = below.max(above);
            if excess > 0.0 {
                joint.first_crossing.get_or_insert(time);
                joint.worst_excess = joint.worst_excess.max(excess);
            }
        }
    }

    /// The figures so far, with the run's peak torques.
    pub fn figures(&self, peak_torque: &SVector<f64, NM>) -> [JointLimitFigures; NM] {
        std::array::from_fn(|k| {
            let j = &self.joints[k];
            JointLimitFigures { limits: self.limits[k], peak_torque: peak_torque[k], peak_velocity: j.peak_velocity, first_crossing: j.first_crossing, worst_excess: j.worst_excess }
        })
    }

    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        for j in &self.joints {
            out.put(j.peak_velocity);
            out.put_bool(j.first_crossing.is_some());
            out.put(j.first_crossing.unwrap_or(0.0));
            out.put(j.worst_excess);
        }
    }

    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> crate::error::Result<()> {
        for j in self.joints.iter_mut() {
            j.peak_velocity = input.take()?;
            let crossed = input.take_bool()?;
            let first = input.take()?;
            j.first_crossing = crossed.then_some(first);
            j.worst_excess = input.take()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossings_are_strict_and_the_first_time_is_kept() {
        let limits = [
            JointLimits { lower: Some(-1.0), upper: Some(1.0), effort: Some(10.0), velocity: Some(2.0) },
            JointLimits { lower: None, upper: Some(0.5), effort: None, velocity: None },
        ];
        let mut m = JointLimitMonitor::new(limits);
        let v = |a: f64, b: f64| SVector::<f64, 2>::new(a, b);
        m.observe(0.0, &v(1.0, 0.5), &v(2.0, -1.0));
        m.observe(0.1, &v(-1.25, 0.75), &v(-0.5, 3.0));
        m.observe(0.2, &v(-1.5, -100.0), &v(0.0, 0.0));
        m.observe(0.3, &v(0.0, 0.6), &v(0.0, 0.0));
        let f = m.figures(&v(12.0, 4.0));
        // At the limit is not beyond it: joint 1 first leaves at 0.1 s, worst 0.5 below.
        assert_eq!(f[0].first_crossing, Some(0.1));
        assert_eq!(f[0].worst_excess, 0.5);
        assert_eq!(f[0].peak_velocity, 2.0);
        assert!(!f[0].velocity_crossed() && f[0].effort_crossed());
        assert_eq!(f[0].effort_ratio(), Some(1.2));
        assert_eq!(f[0].velocity_ratio(), Some(1.0));
        // No lower limit: -100 is not a crossing; above 0.5 from 0.1 s, worst 0.25.
        assert_eq!(f[1].first_crossing, Some(0.1));
        assert_eq!(f[1].worst_excess, 0.75 - 0.5);
        assert_eq!(f[1].peak_velocity, 3.0);
        assert!(!f[1].velocity_crossed() && !f[1].effort_crossed());
        assert_eq!((f[1].effort_ratio(), f[1].velocity_ratio()), (None, None));
    }
}
