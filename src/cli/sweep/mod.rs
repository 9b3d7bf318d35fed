//! `fbrms sweep SPEC.json`: many runs of the scenario over a grid or a Monte Carlo sample of
//! parameters, times the laws, on every core; one CSV row per run, written as runs finish,
//! so that an interrupted sweep resumes where it stopped.
//!
//! Files in DIR: `sweep.csv` (rows, sorted by point and law once the sweep is complete),
//! `points.csv` (the planned points: what another runner needs to produce the same rows),
//! `sweep.json` (the SPEC, versions, columns and timing) and the figures.

mod fmu_plan;
mod path;
mod plots;
mod spec;
mod table;

use std::collections::HashSet;
use std::fs::OpenOptions;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use fbrms::sim::recorder::DEFAULT_OUTPUT_INTERVAL;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::{json, Value};

use fbrms::params::{AnyRunParams, SystemDescription};
use fbrms::{Multibody, RunParams};

use super::run::{execute, RunOutput, RunSpec, Summary};
use super::typed::{check_law, dispatch, TypedJob};
use super::{create_dir, report, CliError, Context};
use spec::Plan;

/// Most integration steps one run of a sweep may take (a typo'd duration must not hang it).
const MAX_STEPS_PER_RUN: f64 = 1e8;

pub struct Request {
    pub spec: PathBuf,
    pub out: PathBuf,
    /// Worker threads; all cores when `None`.
    pub jobs: Option<usize>,
    /// Plan the sweep for the closed-loop FMU instead of running it (see [`fmu_plan`]).
    pub fmu_plan: bool,
}

/// The fixed columns around the varied paths and the metrics.
const POINT: &str = "point";
const LAW: &str = "law";
const STATUS: &str = "status";
const ERROR: &str = "error";

/// The columns of a plan's rows.
struct Columns {
    paths: Vec<String>,
    metrics: Vec<String>,
}

impl Columns {
    /// Metric columns are the union over the points (a varied duration renames the energy
    /// keys), in order of first appearance; they come from the report code's own keys.
    fn new(plan: &Plan) -> Columns {
        let mut metrics: Vec<String> = Vec::new();
        let mut seen = HashSet::new();
        let mut add = |summary: &Summary| {
            for (name, _) in report::metric_columns(summary) {
                if seen.insert(name.clone()) {
                    metrics.push(name);
                }
            }
        };
        // The keys depend on the run's length and the figure-eight's period (the energy
        // checkpoints) and the arm's size (fixed by the base parameters): only a sweep over the
        // first two needs every point's keys.
        let renames = plan.paths.iter().any(|p| p.text == "duration" || p.text == "trajectory.period");
        let mut any = false;
        for i in 0..if renames { plan.points.len() } else { 0 } {
            if let Ok((params, duration)) = plan.params_at(i) {
                add(&Summary::template(&params, run_spec(plan, plan.laws[0], duration)));
                any = true;
            }
        }
        if !any {
            let params = plan.base_params();
            add(&Summary::template(&params, run_spec(plan, plan.laws[0], plan.run_duration(&params))));
        }
        Columns { paths: plan.paths.iter().map(|p| p.text.clone()).collect(), metrics }
    }

    fn header(&self) -> Vec<String> {
        let mut h = vec![POINT.to_string(), LAW.to_string()];
        h.extend(self.paths.iter().cloned());
        h.extend(self.metrics.iter().cloned());
        h.push(STATUS.into());
        h.push(ERROR.into());
        h
    }
}

/// Refuses a run of more than [`MAX_STEPS_PER_RUN`] steps.
fn check_run_length(params: &AnyRunParams, duration: f64) -> Result<(), String> {
    if duration / params.dt() > MAX_STEPS_PER_RUN {
        return Err(format!("{duration} s at dt = {} s is more than {MAX_STEPS_PER_RUN:e} steps", params.dt()));
    }
    Ok(())
}

fn run_spec(plan: &Plan, law: fbrms::Law, duration: f64) -> RunSpec {
    RunSpec { case: plan.case, law, duration, output_interval: DEFAULT_OUTPUT_INTERVAL }
}

/// A run that records nothing: its summary is a row.
struct Unrecorded {
    spec: RunSpec,
}

impl TypedJob for Unrecorded {
    type Output = RunOutput;

    fn run<M, const NB: usize, const NT: usize, const NM: usize>(self, params: &RunParams<M::Params>) -> Result<RunOutput, CliError>
    where
        M: Multibody<NB, NT, NM>,
        M::Params: SystemDescription,
    {
        execute::<M, NB, NT, NM>(params, self.spec, None, |_| {})
    }
}

/// One run of point `i` under `law`, as its CSV fields. Never fails: a failure is a row.
fn run_row(plan: &Plan, columns: &Columns, i: usize, law: fbrms::Law) -> Vec<String> {
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> Result<Vec<(String, f64)>, String> {
        let (params, duration) = plan.params_at(i)?;
        check_run_length(&params, duration)?;
        let spec = run_spec(plan, law, duration);
        check_law(&params, law).map_err(|e| format!("{}: {}", spec.label(), e.0))?;
        let output = dispatch(&params, Unrecorded { spec }).map_err(|e| e.0)?;
        Ok(report::metric_columns(&output.summary))
    }));
    let mut row = vec![i.to_string(), law.name().to_string()];
    row.extend(plan.points[i].iter().map(|v| table::number(*v)));
    match outcome {
        Ok(Ok(metrics)) => {
            row.extend(columns.metrics.iter().map(|c| metrics.iter().find(|(name, _)| name == c).map(|(_, v)| table::number(*v)).unwrap_or_default()));
            row.extend(["ok".to_string(), String::new()]);
        }
        Ok(Err(message)) => {
            row.extend(columns.metrics.iter().map(|_| String::new()));
            row.extend(["error".to_string(), message]);
        }
        Err(panic) => {
            let what = panic.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| panic.downcast_ref::<String>().cloned()).unwrap_or_default();
            row.extend(columns.metrics.iter().map(|_| String::new()));
            row.extend(["error".to_string(), format!("internal error (please report): {what}")]);
        }
    }
    row
}

/// A row already in sweep.csv: its point and law, checked against the plan.
fn row_key(plan: &Plan, columns: &Columns, fields: &[String]) -> Result<(usize, usize), String> {
    if fields.len() != columns.header().len() {
        return Err(format!("a row has {} fields, the header {}", fields.len(), columns.header().len()));
    }
    let point: usize = fields[0].parse().map_err(|_| format!("point `{}` is not a number", fields[0]))?;
    let law = plan.laws.iter().position(|l| l.name() == fields[1]).ok_or_else(|| format!("law `{}` is not in the SPEC", fields[1]))?;
    let planned = plan.points.get(point).ok_or_else(|| format!("point {point} is not in the SPEC's {} points", plan.points.len()))?;
    let written: Vec<String> = planned.iter().map(|v| table::number(*v)).collect();
    if fields[2..2 + planned.len()] != written[..] {
        return Err(format!("point {point} has values {:?} here, the SPEC gives {:?}", &fields[2..2 + planned.len()], written));
    }
    Ok((point, law))
}

/// Reads the rows a previous invocation left, dropping a last line cut off mid-write.
fn existing_rows(plan: &Plan, columns: &Columns, csv: &Path) -> Result<Vec<(usize, usize, String)>, CliError> {
    if !csv.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(csv).context(|| format!("cannot read {}", csv.display()))?;
    let complete = match text.rfind('\n') {
        Some(end) => &text[..=end],
        None => "",
    };
    let mut lines = complete.lines();
    let header = table::line(&columns.header());
    match lines.next() {
        None => return Ok(Vec::new()),
        Some(h) if h == header => {}
        Some(_) => return Err(CliError(format!("{} belongs to another sweep (its columns differ from this SPEC's); use another --out or remove it", csv.display()))),
    }
    let mut rows = Vec::new();
    let mut seen = HashSet::new();
    for (n, line) in lines.enumerate() {
        let fields = table::split(line).map_err(|e| CliError(format!("{} line {}: {e}", csv.display(), n + 2)))?;
        let (point, law) = row_key(plan, columns, &fields).map_err(|e| CliError(format!("{} line {}: {e}; it belongs to another sweep (use another --out or remove it)", csv.display(), n + 2)))?;
        if seen.insert((point, law)) {
            rows.push((point, law, line.to_string()));
        }
    }
    if complete.len() != text.len() {
        // Keep the complete rows only, so that appending starts on a fresh line.
        std::fs::write(csv, complete).context(|| format!("cannot rewrite {}", csv.display()))?;
    }
    Ok(rows)
}

fn write_points(plan: &Plan, columns: &Columns, path: &Path) -> Result<(), CliError> {
    let mut text = table::line(&[vec![POINT.to_string()], columns.paths.clone()].concat());
    text.push('\n');
    for (i, p) in plan.points.iter().enumerate() {
        let fields: Vec<String> = std::iter::once(i.to_string()).chain(p.iter().map(|v| table::number(*v))).collect();
        text.push_str(&table::line(&fields));
        text.push('\n');
    }
    std::fs::write(path, text).context(|| format!("cannot write {}", path.display()))
}

fn write_json(path: &Path, value: &Value) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(value).expect("JSON values always serialize") + "\n";
    std::fs::write(path, text).context(|| format!("cannot write {}", path.display()))
}

fn progress_bar(runs: usize) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(runs as u64);
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {per_sec}, {eta} left {msg}") {
        bar.set_style(style);
    }
    bar
}

pub fn run(request: Request) -> Result<(), CliError> {
    let started = Instant::now();
    let text = std::fs::read_to_string(&request.spec).context(|| format!("cannot read SPEC {}", request.spec.display()))?;
    let spec_dir = request.spec.parent().map(Path::to_path_buf).unwrap_or_default();
    let plan = Plan::from_json(&text, &spec_dir).map_err(|e| CliError(format!("{}: {e}", request.spec.display())))?;
    let spec_value: Value = serde_json::from_str(&text).context(|| format!("SPEC {}", request.spec.display()))?;
    let jobs = match request.jobs {
        Some(0) => return Err(CliError("--jobs must be at least 1".into())),
        Some(n) => n,
        None => std::thread::available_parallelism().map(usize::from).unwrap_or(1),
    };
    let columns = Columns::new(&plan);
    let header = columns.header();
    let out = &request.out;
    create_dir(out)?;
    let versions = json!({"fbrms": env!("CARGO_PKG_VERSION"), "source_hash": env!("FBRMS_SOURCE_HASH")});
    if request.fmu_plan {
        write_points(&plan, &columns, &out.join("points.csv"))?;
        return fmu_plan::write(&plan, &columns, &spec_value, &versions, out);
    }
    let (csv_path, json_path) = (out.join("sweep.csv"), out.join("sweep.json"));
    let mut previous_complete = false;
    if json_path.exists() && csv_path.exists() {
        let previous: Value = serde_json::from_str(&std::fs::read_to_string(&json_path).context(|| format!("cannot read {}", json_path.display()))?).unwrap_or(Value::Null);
        if previous.get("spec") != Some(&spec_value) {
            return Err(CliError(format!("{} holds another sweep (its SPEC differs); use another --out or remove it", out.display())));
        }
        previous_complete = previous.get("status") == Some(&json!("complete"));
    }
    let done = existing_rows(&plan, &columns, &csv_path)?;
    let done_keys: HashSet<(usize, usize)> = done.iter().map(|(p, l, _)| (*p, *l)).collect();
    let todo: Vec<(usize, usize)> = (0..plan.points.len()).flat_map(|p| (0..plan.laws.len()).map(move |l| (p, l))).filter(|k| !done_keys.contains(k)).collect();
    // A complete sweep run again (another runner's, such as sweep_dask.py's) only gets its
    // figures drawn: its sweep.json describes the runs and is kept.
    let keep_json = previous_complete && todo.is_empty();
    write_points(&plan, &columns, &out.join("points.csv"))?;
    if !keep_json {
        write_json(&json_path, &json!({"spec": spec_value, "versions": versions, "columns": header, "status": "running", "runs": plan.runs()}))?;
    }

    let mut writer = BufWriter::new(OpenOptions::new().create(true).append(true).open(&csv_path).context(|| format!("cannot open {}", csv_path.display()))?);
    if done.is_empty() && std::fs::metadata(&csv_path).map(|m| m.len() == 0).unwrap_or(true) {
        writeln!(writer, "{}", table::line(&header)).and_then(|_| writer.flush()).context(|| format!("cannot write {}", csv_path.display()))?;
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().map_err(|e| CliError(format!("cannot start {jobs} worker threads: {e}")))?;
    let bar = progress_bar(todo.len());
    let stop = AtomicBool::new(false);
    let (sender, receiver) = mpsc::channel::<(Vec<String>, f64)>();
    let mut run_seconds = 0.0;
    let mut write_error = None;
    std::thread::scope(|scope| {
        let (plan, columns, todo, stop) = (&plan, &columns, &todo, &stop);
        scope.spawn(move || {
            pool.install(|| {
                todo.par_iter().for_each_with(sender, |sender, &(point, law)| {
                    if stop.load(Ordering::Relaxed) {
                        return;
                    }
                    let t = Instant::now();
                    let row = run_row(plan, columns, point, plan.laws[law]);
                    let _ = sender.send((row, t.elapsed().as_secs_f64()));
                })
            })
        });
        for (row, seconds) in receiver {
            run_seconds += seconds;
            if write_error.is_none() {
                if let Err(e) = writeln!(writer, "{}", table::line(&row)).and_then(|_| writer.flush()) {
                    write_error = Some(CliError(format!("cannot write {}: {e} (the rows written so far are kept; run the same command again to resume)", csv_path.display())));
                    stop.store(true, Ordering::Relaxed);
                }
            }
            bar.inc(1);
        }
    });
    bar.finish_and_clear();
    drop(writer);
    if let Some(e) = write_error {
        return Err(e);
    }

    // Complete: the rows sorted by point and law, so that the file is the same whatever --jobs.
    let mut rows = existing_rows(&plan, &columns, &csv_path)?;
    rows.sort_by_key(|(p, l, _)| (*p, *l));
    if rows.len() != plan.runs() {
        return Err(CliError(format!("{} has {} rows after the sweep, {} planned", csv_path.display(), rows.len(), plan.runs())));
    }
    let mut sorted = table::line(&header) + "\n";
    for (_, _, line) in &rows {
        sorted.push_str(line);
        sorted.push('\n');
    }
    let tmp = out.join("sweep.csv.tmp");
    std::fs::write(&tmp, sorted).and_then(|_| std::fs::rename(&tmp, &csv_path)).context(|| format!("cannot write {}", csv_path.display()))?;
    let parsed: Vec<Vec<String>> = rows.iter().filter_map(|(_, _, line)| table::split(line).ok()).collect();
    let failed = parsed.iter().filter(|r| r[header.len() - 2] != "ok").count();
    let wall = started.elapsed().as_secs_f64();
    let figures = plots::write(out, &plan, &columns.paths, &columns.metrics, &parsed)?;
    let timing = json!({
        "wall_s": wall, "jobs": jobs, "runs_this_invocation": todo.len(), "runs_resumed": done.len(),
        "run_seconds_sum": run_seconds,
        // Busy time of the workers over their available time (an upper bound on the parallel
        // efficiency; the true one compares against a run on one core).
        "worker_busy_fraction": if wall > 0.0 && !todo.is_empty() { run_seconds / (wall * jobs as f64) } else { 0.0 },
    });
    if !keep_json {
        write_json(&json_path, &json!({"spec": spec_value, "versions": versions, "columns": header, "status": "complete", "runs": plan.runs(), "failed_runs": failed, "timing": timing}))?;
    }
    println!(
        "{} runs ({} this time, {} kept from before), {} failed, in {wall:.2} s on {jobs} threads; wrote into {}: sweep.csv, points.csv, sweep.json and {} figures",
        plan.runs(),
        todo.len(),
        done.len(),
        failed,
        out.display(),
        figures.len()
    );
    Ok(())
}
