//! The scenario's figures of merit, accumulated sample by sample without allocating.

use nalgebra::SVector;

/// Most energy checkpoints one run can report.
pub const MAX_CHECKPOINTS: usize = 4;

/// What is measured at one integration step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<const NM: usize> {
    pub time: f64,
    /// `|x - x_d|`, m.
    pub tracking_error: f64,
    /// `|(x_b, y_b)|`, m.
    pub base_translation: f64,
    /// `|th_b|`, rad.
    pub base_rotation: f64,
    /// `E_b`, J.
    pub base_energy: f64,
    pub tau: SVector<f64, NM>,
}

/// Base energy at a requested time (`None` until a sample lands within half a step of it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyCheckpoint {
    pub time: f64,
    pub energy: Option<f64>,
}

/// Results of a run so far, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunMetrics<const NM: usize> {
    pub samples: u64,
    pub start_time: f64,
    pub end_time: f64,
    pub rms_error: f64,
    pub max_error: f64,
    pub peak_base_translation: f64,
    pub peak_base_rotation: f64,
    /// `integral E_b dt` by the trapezoidal rule over the samples, J s.
    pub base_energy_integral: f64,
    pub final_base_energy: f64,
    pub checkpoints: [EnergyCheckpoint; MAX_CHECKPOINTS],
    pub checkpoint_count: usize,
    /// Peak `|tau_i|` per joint, N m.
    pub peak_torque: SVector<f64, NM>,
}

impl<const NM: usize> RunMetrics<NM> {
    /// The base energy recorded at checkpoint time `t`, if one was requested and reached.
    pub fn base_energy_at(&self, t: f64) -> Option<f64> {
        self.checkpoints[..self.checkpoint_count].iter().find(|c| (c.time - t).abs() < 1e-9).and_then(|c| c.energy)
    }
}

/// Folds samples into [`RunMetrics`]. The latest sample is kept apart until the next one
/// arrives, so that it can still be amended (a master that changes an input at a
/// communication point changes the torque of the state already sampled there).
#[derive(Debug, Clone)]
pub struct MetricsAccumulator<const NM: usize> {
    folded: RunMetrics<NM>,
    sum_squared_error: f64,
    pending: Option<Sample<NM>>,
    /// Half the integration step: how close a sample must be to a checkpoint.
    checkpoint_tolerance: f64,
}

impl<const NM: usize> MetricsAccumulator<NM> {
    /// `checkpoints`: times at which to record the base energy (at most [`MAX_CHECKPOINTS`],
    /// extra ones are ignored); `dt`: the integration step.
    pub fn new(checkpoints: &[f64], dt: f64) -> Self {
        let count = checkpoints.len().min(MAX_CHECKPOINTS);
        let mut slots = [EnergyCheckpoint { time: f64::NAN, energy: None }; MAX_CHECKPOINTS];
        for (slot, &t) in slots.iter_mut().zip(checkpoints) {
            slot.time = t;
        }
        MetricsAccumulator {
            folded: RunMetrics {
                samples: 0,
                start_time: f64::NAN,
                end_time: f64::NAN,
                rms_error: 0.0,
                max_error: 0.0,
                peak_base_translation: 0.0,
                peak_base_rotation: 0.0,
                base_energy_integral: 0.0,
                final_base_energy: 0.0,
                checkpoints: slots,
                checkpoint_count: count,
                peak_torque: SVector::zeros(),
            },
            sum_squared_error: 0.0,
            pending: None,
            checkpoint_tolerance: 0.5 * dt * (1.0 + 1e-9),
        }
    }

    /// Adds the sample of a new state.
    pub fn record(&mut self, sample: Sample<NM>) {
        if let Some(previous) = self.pending.replace(sample) {
            Self::fold(&mut self.folded, &mut self.sum_squared_error, &previous, self.checkpoint_tolerance, Some(&sample));
        }
    }

    /// Replaces the latest sample (same state, new inputs).
    pub fn amend(&mut self, sample: Sample<NM>) {
        self.pending = Some(sample);
    }

    fn fold(m: &mut RunMetrics<NM>, sum_sq: &mut f64, s: &Sample<NM>, tol: f64, next: Option<&Sample<NM>>) {
        if m.samples == 0 {
            m.start_time = s.time;
        }
        m.samples += 1;
        m.end_time = s.time;
        *sum_sq += s.tracking_error * s.tracking_error;
        m.rms_error = (*sum_sq / m.samples as f64).sqrt();
        m.max_error = m.max_error.max(s.tracking_error);
        m.peak_base_translation = m.peak_base_translation.max(s.base_translation);
        m.peak_base_rotation = m.peak_base_rotation.max(s.base_rotation);
        m.final_base_energy = s.base_energy;
        for c in m.checkpoints[..m.checkpoint_count].iter_mut() {
            if (s.time - c.time).abs() <= tol {
                c.energy = Some(s.base_energy);
            }
        }
        for (peak, t) in m.peak_torque.iter_mut().zip(s.tau.iter()) {
            *peak = peak.max(t.abs());
        }
        if let Some(n) = next {
            m.base_energy_integral += 0.5 * (n.time - s.time) * (n.base_energy + s.base_energy);
        }
    }

    /// Metrics over every sample so far, the latest included.
    pub fn metrics(&self) -> RunMetrics<NM> {
        let mut m = self.folded;
        let mut sum_sq = self.sum_squared_error;
        if let Some(p) = &self.pending {
            Self::fold(&mut m, &mut sum_sq, p, self.checkpoint_tolerance, None);
        }
        m
    }
}

/// Plain-number export/import of the accumulator, for saved simulation states.
impl<const NM: usize> MetricsAccumulator<NM> {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        let m = &self.folded;
        out.put_u64(m.samples);
        out.put_all(&[m.start_time, m.end_time, m.rms_error, m.max_error, m.peak_base_translation, m.peak_base_rotation, m.base_energy_integral, m.final_base_energy]);
        for c in &m.checkpoints {
            out.put(c.time);
            out.put_bool(c.energy.is_some());
            out.put(c.energy.unwrap_or(0.0));
        }
        out.put_u64(m.checkpoint_count as u64);
        out.put_all(m.peak_torque.as_slice());
        out.put(self.sum_squared_error);
        out.put_bool(self.pending.is_some());
        let p = self.pending.unwrap_or(Sample { time: 0.0, tracking_error: 0.0, base_translation: 0.0, base_rotation: 0.0, base_energy: 0.0, tau: SVector::zeros() });
        out.put_all(&[p.time, p.tracking_error, p.base_translation, p.base_rotation, p.base_energy]);
        out.put_all(p.tau.as_slice());
        out.put(self.checkpoint_tolerance);
    }

    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> crate::error::Result<()> {
        let m = &mut self.folded;
        m.samples = input.take_u64()?;
        let mut scalars = [0.0; 8];
        input.take_into(&mut scalars)?;
        [m.start_time, m.end_time, m.rms_error, m.max_error, m.peak_base_translation, m.peak_base_rotation, m.base_energy_integral, m.final_base_energy] = scalars;
        for c in m.checkpoints.iter_mut() {
            c.time = input.take()?;
            let present = input.take_bool()?;
            let energy = input.take()?;
            c.energy = present.then_some(energy);
        }
        let count = input.take_u64()?;
        m.checkpoint_count = usize::try_from(count).ok().filter(|c| *c <= MAX_CHECKPOINTS).ok_or_else(|| crate::error::Error::InvalidParameter {
            name: "saved state".into(),
            reason: format!("{count} energy checkpoints, at most {MAX_CHECKPOINTS}"),
        })?;
        input.take_into(m.peak_torque.as_mut_slice())?;
        self.sum_squared_error = input.take()?;
        let present = input.take_bool()?;
        let mut s = [0.0; 5];
        input.take_into(&mut s)?;
        let mut tau = SVector::<f64, NM>::zeros();
        input.take_into(tau.as_mut_slice())?;
        self.pending = present.then_some(Sample { time: s[0], tracking_error: s[1], base_translation: s[2], base_rotation: s[3], base_energy: s[4], tau });
        self.checkpoint_tolerance = input.take()?;
        Ok(())
    }
}
