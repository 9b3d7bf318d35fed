//! `fbrms simulate`: one run of one law and case, any supported model and arm size.

use std::path::Path;

use fbrms::error::g;
use fbrms::params::{AnyRunParams, SystemDescription};
use fbrms::sim::scenario::{Case, FREE_VIBRATION_DURATION};
use fbrms::{Law, Multibody, RunParams};

use super::run::{execute, RunSpec};
use super::typed::{check_law, dispatch, TypedJob};
use super::{create_dir, paper, plots, report, CliError, Context};

#[derive(Debug, Clone, Copy)]
pub struct Request {
    pub law: Law,
    pub case: Case,
    /// Overrides the case's duration, s.
    pub duration: Option<f64>,
    pub output_interval: f64,
}

pub fn run(mut params: AnyRunParams, request: Request, out: &Path) -> Result<(), CliError> {
    let duration = request.duration.unwrap_or(match request.case {
        Case::Tracking => params.duration(),
        Case::FreeVibration => FREE_VIBRATION_DURATION,
    });
    if !(duration > 0.0 && duration.is_finite()) {
        return Err(CliError(format!("--duration must be positive and finite, got {}", g(duration))));
    }
    let dt = params.dt();
    if !(dt > 0.0 && dt <= duration) {
        return Err(CliError(format!("the step dt = {} s must be positive and no longer than the run ({} s)", g(dt), g(duration))));
    }
    if !(request.output_interval > 0.0 && request.output_interval.is_finite()) {
        return Err(CliError(format!("--output-interval must be positive and finite, got {}", g(request.output_interval))));
    }
    // Both bounds before any work: the run's steps and the rows it would record.
    fbrms::limits::check_steps("--duration", duration, dt)?;
    fbrms::sim::recorder::planned_rows(0.0, duration, request.output_interval)?;
    if request.case == Case::Tracking {
        params.set_duration(duration);
    }
    params.validate()?;
    check_law(&params, request.law).map_err(|e| CliError(format!("{}: {e}", request.law.name())))?;
    create_dir(out)?;
    let spec = RunSpec { case: request.case, law: request.law, duration, output_interval: request.output_interval };
    dispatch(&params, Simulate { spec, out })
}

/// The job on the typed run.
struct Simulate<'a> {
    spec: RunSpec,
    out: &'a Path,
}

impl TypedJob for Simulate<'_> {
    type Output = ();

    fn run<M, const NB: usize, const NT: usize, const NM: usize>(self, params: &RunParams<M::Params>) -> Result<(), CliError>
    where
        M: Multibody<NB, NT, NM>,
        M::Params: SystemDescription,
    {
        let Simulate { spec, out } = self;
        let csv_path = out.join(format!("{}.csv", spec.law.name()));
        let output = execute::<M, NB, NT, NM>(params, spec, Some(&csv_path), |_| {})?;
        let summaries = [output.summary.clone()];
        let (duration, arm) = (spec.duration, paper::arm_phrase::<M, NB, NT, NM>(params)?);
        match spec.case {
            Case::Tracking => {
                println!("Tracking, {arm}, {duration} s at dt = {} s", params.dt);
                print!("{}", report::tracking_table(&summaries));
            }
            Case::FreeVibration => {
                println!("Free vibration, {arm}, {duration} s at dt = {} s", params.dt);
                print!("{}", report::free_vibration_table(&summaries));
            }
        }
        if let Some(block) = report::joint_limits_table(&output.summary) {
            print!("{block}");
        }
        let metrics_path = out.join("metrics.json");
        let json = serde_json::to_string_pretty(&serde_json::Value::Object(report::laws_json(&summaries))).expect("JSON values always serialize");
        std::fs::write(&metrics_path, json + "\n").context(|| format!("cannot write {}", metrics_path.display()))?;
        let figures = match spec.case {
            Case::Tracking => plots::paper_figures(out, &[&output], &[])?,
            Case::FreeVibration => plots::paper_figures(out, &[], &[&output])?,
        };
        println!("wrote into {}: {}, metrics.json and {} figures", out.display(), csv_path.file_name().unwrap_or_default().to_string_lossy(), figures.len());
        Ok(())
    }
}
