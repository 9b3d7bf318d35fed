//! `fbrms paper`: both cases of the scenario for the four laws, run in parallel, then the
//! tables, metrics.json, the CSV series and the figures.

use std::num::NonZeroUsize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use fbrms::params::{AnyRunParams, SystemDescription};
use fbrms::sim::scenario::{Case, FREE_VIBRATION_DURATION};
use fbrms::{Law, Multibody, RunParams};

use super::progress::Progress;
use super::run::{execute, RunOutput, RunSpec};
use super::typed::{coupled_unavailable, dispatch, TypedJob};
use super::{create_dir, plots, report, CliError, Context};

/// How often the terminal line is redrawn.
const REDRAW_PERIOD: Duration = Duration::from_millis(100);

pub fn run(params: &AnyRunParams, out: &Path) -> Result<(), CliError> {
    create_dir(out)?;
    // The laws that cannot run on this system are left out, with the reason on the first line.
    let mut laws = Law::ALL.to_vec();
    let mut left_out = None;
    if let Some(reason) = coupled_unavailable(params) {
        laws.retain(|l| *l != Law::Coupled);
        left_out = Some(format!("{} left out: {reason}.", Law::Coupled.info().table_label()));
    }
    dispatch(params, Paper { out, laws, left_out })
}

/// The job on the typed run.
struct Paper<'a> {
    out: &'a Path,
    laws: Vec<Law>,
    left_out: Option<String>,
}

impl TypedJob for Paper<'_> {
    type Output = ();

    fn run<M, const NB: usize, const NT: usize, const NM: usize>(self, params: &RunParams<M::Params>) -> Result<(), CliError>
    where
        M: Multibody<NB, NT, NM>,
        M::Params: SystemDescription,
    {
        run_typed::<M, NB, NT, NM>(params, self.out, &jobs(params, &self.laws), self.left_out.as_deref())
    }
}

fn csv_path(out: &Path, spec: &RunSpec) -> PathBuf {
    match spec.case {
        Case::Tracking => out.join(format!("{}.csv", spec.law.name())),
        Case::FreeVibration => out.join(format!("free_vibration_{}.csv", spec.law.name())),
    }
}

fn jobs<S: SystemDescription>(params: &RunParams<S>, laws: &[Law]) -> Vec<RunSpec> {
    let interval = fbrms::sim::recorder::DEFAULT_OUTPUT_INTERVAL;
    let mut jobs = Vec::new();
    for &law in laws {
        jobs.push(RunSpec { case: Case::Tracking, law, duration: params.duration, output_interval: interval });
    }
    for &law in laws {
        jobs.push(RunSpec { case: Case::FreeVibration, law, duration: FREE_VIBRATION_DURATION, output_interval: interval });
    }
    jobs
}

/// Rough cost of a run, to start the longest first so that the threads finish together
/// (the Riccati laws' updates make their steps slower).
fn expected_cost(spec: &RunSpec) -> f64 {
    spec.duration * spec.law.info().relative_step_cost
}

/// How one job ended.
enum Outcome {
    Done(Box<RunOutput>),
    Failed(CliError),
    /// Not started because another run had failed.
    Skipped,
}

/// Runs every job on at most `available_parallelism` threads; outcomes in job order.
fn run_all<M, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<M::Params>, out: &Path, jobs: &[RunSpec]) -> Vec<Outcome>
where
    M: Multibody<NB, NT, NM>,
    M::Params: SystemDescription,
{
    let threads = std::thread::available_parallelism().map(NonZeroUsize::get).unwrap_or(1).min(jobs.len());
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by(|a, b| expected_cost(&jobs[*b]).total_cmp(&expected_cost(&jobs[*a])));
    let progress = Progress::new(jobs.iter().map(RunSpec::label).collect(), threads);
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let mut outcomes: Vec<Option<Outcome>> = jobs.iter().map(|_| None).collect();
    let (sender, receiver) = mpsc::channel();
    std::thread::scope(|scope| {
        for _ in 0..threads {
            let sender = sender.clone();
            let (order, next, progress) = (&order, &next, &progress);
            let failed = &failed;
            scope.spawn(move || {
                while let Some(&job) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let spec = jobs[job];
                    let started = Instant::now();
                    // The command fails as a whole once one run has failed: start no more.
                    let outcome = if failed.load(Ordering::Relaxed) {
                        Outcome::Skipped
                    } else {
                        match execute::<M, NB, NT, NM>(params, spec, Some(&csv_path(out, &spec)), |f| progress.set(job, f)) {
                            Ok(output) => Outcome::Done(Box::new(output)),
                            Err(e) => {
                                failed.store(true, Ordering::Relaxed);
                                Outcome::Failed(e)
                            }
                        }
                    };
                    if sender.send((job, outcome, started.elapsed())).is_err() {
                        break;
                    }
                }
            });
        }
        drop(sender);
        loop {
            match receiver.recv_timeout(REDRAW_PERIOD) {
                Ok((job, outcome, elapsed)) => {
                    let how = match outcome {
                        Outcome::Done(_) => "finished",
                        Outcome::Failed(_) => "failed",
                        Outcome::Skipped => "skipped",
                    };
                    progress.ended(job, elapsed, how);
                    outcomes[job] = Some(outcome);
                }
                Err(mpsc::RecvTimeoutError::Timeout) => progress.redraw(),
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    });
    progress.close();
    outcomes.into_iter().zip(jobs).map(|(o, spec)| o.unwrap_or_else(|| Outcome::Failed(CliError(format!("{}: the worker thread stopped without a result", spec.label()))))).collect()
}

fn run_typed<M, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<M::Params>, out: &Path, jobs: &[RunSpec], left_out: Option<&str>) -> Result<(), CliError>
where
    M: Multibody<NB, NT, NM>,
    M::Params: SystemDescription,
{
    let mut outputs = Vec::new();
    let mut failures = 0;
    let mut skipped = Vec::new();
    for (outcome, spec) in run_all::<M, NB, NT, NM>(params, out, jobs).into_iter().zip(jobs) {
        match outcome {
            Outcome::Done(output) => outputs.push(*output),
            Outcome::Failed(e) => {
                eprintln!("error: {e}");
                failures += 1;
            }
            Outcome::Skipped => skipped.push(spec.label()),
        }
    }
    if failures > 0 || !skipped.is_empty() {
        if !skipped.is_empty() {
            eprintln!("not run after the failure: {}", skipped.join(", "));
        }
        return Err(CliError(format!("{failures} of {} runs failed; no metrics or plots written", jobs.len())));
    }
    let (tracking, free_vibration): (Vec<&RunOutput>, Vec<&RunOutput>) = outputs.iter().partition(|o| o.summary.spec.case == Case::Tracking);
    let summaries = |runs: &[&RunOutput]| runs.iter().map(|o| o.summary.clone()).collect::<Vec<_>>();
    let (tracking_summaries, free_summaries) = (summaries(&tracking), summaries(&free_vibration));

    if let Some(line) = left_out {
        println!("{line}");
        println!();
    }
    println!("Tracking: figure-eight {} s{}, then hold; {} s at dt = {} s, {}", params.trajectory.period, tilt_phrase(params.trajectory.tilt), params.duration, params.dt, arm_phrase::<M, NB, NT, NM>(params)?);
    print!("{}", report::tracking_table(&tracking_summaries));
    println!();
    println!("Free vibration: base released from {}, tip held; {FREE_VIBRATION_DURATION} s", deflection_phrase::<M, NB, NT, NM>(&params.free_vibration_deflection));
    print!("{}", report::free_vibration_table(&free_summaries));
    println!();

    let metrics_path = out.join("metrics.json");
    let json = serde_json::to_string_pretty(&report::paper_json(&tracking_summaries, &free_summaries)).expect("JSON values always serialize");
    std::fs::write(&metrics_path, json + "\n").context(|| format!("cannot write {}", metrics_path.display()))?;
    let figures = plots::paper_figures(out, &tracking, &free_vibration)?;

    println!("wrote into {}:", out.display());
    println!("  metrics.json");
    for spec in jobs {
        println!("  {}", csv_path(out, spec).file_name().unwrap_or_default().to_string_lossy());
    }
    for figure in figures {
        println!("  {}", figure.file_name().unwrap_or_default().to_string_lossy());
    }
    Ok(())
}

/// The arm as the headings name it: `3 links` for the planar arm, `7 joints on a 6-DoF base,
/// task (x, y, z)` for a spatial one.
pub fn arm_phrase<M: Multibody<NB, NT, NM, Params: SystemDescription>, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<M::Params>) -> Result<String, CliError> {
    if NB == 3 {
        return Ok(format!("{NM} links"));
    }
    let task = M::from_params(&params.system)?.task_axes();
    Ok(format!("{NM} joints on a {NB}-DoF base, task ({})", task.join(", ")))
}

/// ` in a plane tilted 30 deg about x` for a tilted figure, nothing for the plane z = z0.
pub fn tilt_phrase(tilt: f64) -> String {
    if tilt == 0.0 {
        String::new()
    } else {
        format!(" in a plane tilted {} deg about x", (tilt.to_degrees() * 1e6).round() / 1e6)
    }
}

/// The free vibration's start, `(10 mm, 10 mm, 1 mrad)` on the planar base.
fn deflection_phrase<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(deflection: &[f64]) -> String {
    let axes = M::base_axes();
    let parts: Vec<String> = deflection.iter().zip(&axes).map(|(d, a)| if a.rotation { format!("{} mrad", d * 1e3) } else { format!("{} mm", d * 1e3) }).collect();
    format!("({})", parts.join(", "))
}
