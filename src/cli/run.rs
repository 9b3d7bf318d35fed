//! One run of one case and law: simulate, record, write its CSV, and reduce it to the
//! arm-size-independent summary and trace that tables, JSON and plots use.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use fbrms::sim::joint_limits::JointLimitFigures;
use fbrms::sim::recorder::Recorder;
use fbrms::sim::scenario::{self, Case};
use fbrms::params::AnyRunParams;
use fbrms::sim::trajectory::Trajectory;
use fbrms::params::SystemDescription;
use fbrms::{Law, Multibody, RunMetrics, RunParams, Simulation};

use super::{CliError, Context};

/// Time after which the free vibration's middle checkpoint is reported, s (the scenario's 40 s).
const FREE_VIBRATION_MIDPOINT: f64 = 40.0;

/// What to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSpec {
    pub case: Case,
    pub law: Law,
    /// Simulated time, s.
    pub duration: f64,
    /// CSV row interval, s.
    pub output_interval: f64,
}

impl RunSpec {
    /// `case/law`, how runs are named in messages.
    pub fn label(&self) -> String {
        format!("{}/{}", self.case.name(), self.law.name())
    }

    /// Times at which the base energy is reported: the end of the figure-eight (of
    /// `period`) and of the run when tracking; 0, 40 s (if reached) and the end in free
    /// vibration.
    pub fn energy_checkpoints(&self, period: f64) -> Vec<f64> {
        let mut times = match self.case {
            Case::Tracking => vec![period.min(self.duration), self.duration],
            Case::FreeVibration => vec![0.0, FREE_VIBRATION_MIDPOINT, self.duration],
        };
        times.retain(|t| *t <= self.duration);
        times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        times
    }
}

/// A run's figures of merit, SI units, any arm size.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub spec: RunSpec,
    pub rms_error: f64,
    pub max_error: f64,
    pub peak_base_translation: f64,
    pub peak_base_rotation: f64,
    /// `(t, E_b(t))` at the checkpoints, s and J.
    pub base_energy_at: Vec<(f64, f64)>,
    /// `integral E_b dt` over the run, J s.
    pub base_energy_integral: f64,
    /// Peak `|tau_i|` per joint, N m.
    pub peak_torque: Vec<f64>,
    /// Per joint, the run against the arm's stated limits; `None` for an arm without limits
    /// (the planar arms, spatial files that state none).
    pub joint_limits: Option<Vec<JointLimitFigures>>,
}

impl Summary {
    /// A summary of zeros with the shape `spec` gives for `params` (its keys, checkpoints and
    /// joints): what a run's metrics will be called before it runs.
    pub fn template(params: &AnyRunParams, spec: RunSpec) -> Summary {
        Summary {
            spec,
            rms_error: 0.0,
            max_error: 0.0,
            peak_base_translation: 0.0,
            peak_base_rotation: 0.0,
            base_energy_at: spec.energy_checkpoints(params.trajectory().period).into_iter().map(|t| (t, 0.0)).collect(),
            base_energy_integral: 0.0,
            peak_torque: vec![0.0; params.arm_joints()],
            joint_limits: None,
        }
    }
}

/// How a run's model names its task rows and base coordinates, for the plots.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Axes {
    /// The task rows (`x`, `y`, and `z` for a 3-row task).
    pub task: Vec<&'static str>,
    /// The base's translations (`x`, `y`[, `z`]).
    pub base_translation: Vec<&'static str>,
    /// The base's rotations (`th`; `rx`, `ry`, `rz`).
    pub base_rotation: Vec<&'static str>,
}

/// The recorded series the plots need, SI units.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    pub axes: Axes,
    pub time: Vec<f64>,
    /// The tip's task rows (those of `axes.task`, the rest zero).
    pub tip: Vec<[f64; 3]>,
    pub reference: Vec<[f64; 3]>,
    pub tracking_error: Vec<f64>,
    /// `|(x, y[, z])|` of the base deflection, m.
    pub base_translation: Vec<f64>,
    /// The base's rotation deflection, rad: signed for a base with one rotation (the
    /// planar `th_b`), the norm of its rotations otherwise.
    pub base_rotation: Vec<f64>,
    pub base_energy: Vec<f64>,
    pub base_energy_integral: Vec<f64>,
}

#[derive(Debug, Clone)]
pub struct RunOutput {
    pub summary: Summary,
    pub trace: Trace,
}

/// Runs `spec` with an arm of `NM` links and calls `progress` with the completed fraction
/// after every step. With a `csv_path` it records the run, writes the CSV there after the run
/// and returns the trace; without one (sweeps) it records nothing and the trace is empty.
pub fn execute<M, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<M::Params>, spec: RunSpec, csv_path: Option<&Path>, progress: impl FnMut(f64)) -> Result<RunOutput, CliError>
where
    M: Multibody<NB, NT, NM>,
    M::Params: SystemDescription,
{
    let run = || -> Result<RunOutput, CliError> {
        match spec.case {
            Case::Tracking => {
                let params = RunParams { duration: spec.duration, ..params.clone() };
                let sim = scenario::tracking::<M, NB, NT, NM>(&params, spec.law, scenario::sim_config(&params))?;
                simulate_and_record(sim, &params, spec, csv_path, progress)
            }
            // The scenario fixes 60 s; a longer hold of a constant point stays reachable.
            Case::FreeVibration => {
                let sim = scenario::free_vibration::<M, NB, NT, NM>(params, spec.law, scenario::sim_config(params))?;
                simulate_and_record(sim, params, spec, csv_path, progress)
            }
        }
    };
    run().map_err(|e| CliError(format!("{}: {e}", spec.label())))
}

fn simulate_and_record<M: Multibody<NB, NT, NM>, S: SystemDescription, T: Trajectory<NT>, const NB: usize, const NT: usize, const NM: usize>(mut sim: Simulation<M, T, NB, NT, NM>, params: &RunParams<S>, spec: RunSpec, csv_path: Option<&Path>, mut progress: impl FnMut(f64)) -> Result<RunOutput, CliError> {
    let Some(csv_path) = csv_path else {
        sim.run_until(spec.duration, |s| progress(s.time() / spec.duration))?;
        return Ok(RunOutput { summary: summarize(&sim.metrics(), sim.joint_limits(), params, spec)?, trace: Trace::default() });
    };
    let mut recorder = Recorder::new(sim.model(), 0.0, spec.duration, spec.output_interval)?;
    recorder.observe(&sim);
    sim.run_until(spec.duration, |s| {
        recorder.observe(s);
        progress(s.time() / spec.duration);
    })?;
    if recorder.dropped() > 0 {
        return Err(CliError(format!("recorder overflow: {} rows past the planned {} s were dropped", recorder.dropped(), spec.duration)));
    }
    let file = File::create(csv_path).context(|| format!("cannot create {}", csv_path.display()))?;
    recorder.write_csv(BufWriter::new(file)).context(|| format!("cannot write {}", csv_path.display()))?;
    let summary = summarize(&sim.metrics(), sim.joint_limits(), params, spec)?;
    Ok(RunOutput { summary, trace: trace::<M, NB, NT, NM>(sim.model(), &recorder) })
}

fn summarize<S: SystemDescription, const NM: usize>(m: &RunMetrics<NM>, joint_limits: Option<[JointLimitFigures; NM]>, params: &RunParams<S>, spec: RunSpec) -> Result<Summary, CliError> {
    let mut base_energy_at = Vec::new();
    for t in spec.energy_checkpoints(params.trajectory.period) {
        let at_end = (t - m.end_time).abs() < 1e-9;
        let energy = m.base_energy_at(t).or(at_end.then_some(m.final_base_energy));
        match energy {
            Some(e) => base_energy_at.push((t, e)),
            None => return Err(CliError(format!("no sample of the base energy at t = {t} s (run ended at {} s)", m.end_time))),
        }
    }
    let summary = Summary {
        spec,
        rms_error: m.rms_error,
        max_error: m.max_error,
        peak_base_translation: m.peak_base_translation,
        peak_base_rotation: m.peak_base_rotation,
        base_energy_at,
        base_energy_integral: m.base_energy_integral,
        peak_torque: m.peak_torque.iter().copied().collect(),
        joint_limits: joint_limits.map(|figures| figures.to_vec()),
    };
    // A run that ends cleanly but reports non-finite figures must not pass for a result.
    let finite = [summary.rms_error, summary.max_error, summary.peak_base_translation, summary.peak_base_rotation, summary.base_energy_integral]
        .iter()
        .chain(summary.base_energy_at.iter().map(|(_, e)| e))
        .chain(summary.peak_torque.iter())
        .chain(summary.joint_limits.iter().flatten().flat_map(|j| [&j.peak_velocity, &j.worst_excess]))
        .all(|v| v.is_finite());
    if !finite {
        return Err(CliError("metrics are not finite".into()));
    }
    Ok(summary)
}

fn trace<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, recorder: &Recorder<NB, NT, NM>) -> Trace {
    let rows = recorder.rows();
    let base = M::base_axes();
    let axes = Axes {
        task: model.task_axes().to_vec(),
        base_translation: base.iter().filter(|a| !a.rotation).map(|a| a.name).collect(),
        base_rotation: base.iter().filter(|a| a.rotation).map(|a| a.name).collect(),
    };
    // One rotation (the planar th_b) is plotted signed; several by their norm.
    let signed_rotation = base.iter().position(|a| a.rotation).filter(|_| axes.base_rotation.len() == 1);
    let rows3 = |v: &nalgebra::SVector<f64, NT>| std::array::from_fn(|i| if i < NT { v[i] } else { 0.0 });
    let mut t = Trace { axes, ..Trace::default() };
    for r in rows {
        t.time.push(r.time);
        t.tip.push(rows3(&r.tip));
        t.reference.push(rows3(&r.reference));
        t.tracking_error.push(r.error().norm());
        // The runs stand on the fixed mount: the base coordinates are the deflection.
        let (translation, rotation) = M::deflection_size(&r.state.q.base);
        t.base_translation.push(translation);
        t.base_rotation.push(signed_rotation.map_or(rotation, |k| r.state.q.base[k]));
        t.base_energy.push(r.base_energy);
        t.base_energy_integral.push(r.base_energy_integral);
    }
    t
}
