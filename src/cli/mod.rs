//! The `fbrms` command line: argument definitions and dispatch to one module per job.

mod paper;
mod plots;
mod progress;
mod report;
mod run;
mod simulate;
mod sweep;
mod typed;

use std::fmt;
use std::path::{Path, PathBuf};

use clap::builder::PossibleValue;
use clap::{Parser, Subcommand, ValueEnum};
use fbrms::params::{AnyRunParams, ModelKind, Scenario};
use fbrms::Law;

/// Flexible-base redundant manipulator: simulation and null-space reaction control.
///
/// A 3-link planar arm on a 3-DoF spring base tracks a figure-eight while its spare
/// (null-space) motion shapes the reaction on the base: NONE (baseline), MBDF (zero
/// reaction), BEDP (damping reaction) or LQR (optimal reaction), the paper's laws, or
/// COUPLED (beyond the paper: an LQR on the whole closed loop). Defaults are the reference
/// scenario; `fbrms defaults` prints them as a parameter file. `--scenario spatial7` (a
/// 7-joint arm on a 6-DoF base, a 3-D task) or `--scenario planar6` (the planar arm on that
/// base) takes the spatial scenarios' defaults instead.
#[derive(Debug, Parser)]
#[command(name = "fbrms", version, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the paper's scenario: the 100 s tracking run and the 60 s free vibration, for
    /// every law in parallel (the paper's four and COUPLED); print the comparison tables and
    /// write metrics, CSV series and SVG plots.
    ///
    /// Writes into DIR: metrics.json (keys `none`, `mbdf`, `bedp`, `lqr`, `coupled` for the
    /// tracking run and `free_vibration` for the second case), `<law>.csv` and
    /// `free_vibration_<law>.csv` (10 ms series), and fig3..fig7 and free_vibration_*.svg.
    /// With a --params file whose `duration` is not 100 s, the tracking energy keys are
    /// named by their times as in `simulate`. Exits non-zero, writing no metrics, if any
    /// run fails.
    ///
    /// With a 3-row task (spatial7) Fig. 3 is drawn in three views (fig3_xy_path,
    /// fig3_xz_path, fig3_yz_path) and Figs. 4 and 5 show |(x, y, z)| and |(rx, ry, rz)|. A
    /// law that cannot run on the system (COUPLED on planar6) is left out, said on the first
    /// line.
    Paper {
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "out/paper")]
        out: PathBuf,
        /// Run parameters (JSON, `RunParams`; missing fields take the scenario's values).
        /// The tracking run lasts the file's `duration`; the free vibration always 60 s.
        #[arg(long, value_name = "FILE")]
        params: Option<PathBuf>,
        #[command(flatten)]
        scenario: ScenarioOption,
        #[command(flatten)]
        urdf: UrdfOption,
    },
    /// One run of one law; writes DIR/<law>.csv, DIR/metrics.json and the case's SVG
    /// figures (as `paper` does, for this law alone) and prints the metrics.
    ///
    /// metrics.json is `{"<law>": {...}}` with, for the tracking case, `rms_error_mm`,
    /// `max_error_mm`, `peak_base_translation_mm`, `peak_base_rotation_mrad`,
    /// `base_energy_<T1>s_J`, `base_energy_<T2>s_J`, `base_energy_integral_Js` and
    /// `peak_torque_Nm` (one per joint); T1 is the end of the figure-eight
    /// (min(period, duration), 40 by default) and T2 the duration (100 by default), one key
    /// if they coincide. On a spatial base the peaks are of |(x, y, z)| and |(rx, ry, rz)|.
    /// For the free-vibration case: `base_energy_0s_J`,
    /// `base_energy_40s_J` (when the run reaches 40 s), `base_energy_<duration>s_J` and
    /// `base_energy_integral_Js`. Times print without a trailing `.0` (`10`, `2.5`).
    Simulate {
        /// Null-space law.
        #[arg(long, value_enum)]
        law: LawArg,
        /// Which case of the scenario.
        #[arg(long, value_enum, default_value_t = CaseArg::Tracking)]
        case: CaseArg,
        /// Run parameters (JSON, `RunParams`; missing fields take the scenario's values).
        /// The model and the arm's size (2..=6 planar links, 2..=7 spatial joints) come from
        /// this file.
        #[arg(long, value_name = "FILE")]
        params: Option<PathBuf>,
        #[command(flatten)]
        scenario: ScenarioOption,
        #[command(flatten)]
        urdf: UrdfOption,
        /// Simulated time, s [default: the file's `duration` (100) for tracking, 60 for
        /// the free vibration].
        #[arg(long, value_name = "S")]
        duration: Option<f64>,
        /// Integration step, s [default: the file's `dt` (0.001)].
        #[arg(long, value_name = "S")]
        dt: Option<f64>,
        /// Interval of the CSV rows, s.
        #[arg(long, value_name = "S", default_value_t = fbrms::sim::recorder::DEFAULT_OUTPUT_INTERVAL)]
        output_interval: f64,
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "out/simulate")]
        out: PathBuf,
    },
    /// Many runs over a grid or a seeded Monte Carlo sample of parameters, times the laws,
    /// on every core; one CSV row per run.
    ///
    /// SPEC (JSON): {"laws": ["bedp", "lqr"], "case": "tracking" | "free-vibration",
    /// "params": "FILE" (optional base parameters, relative to the SPEC's folder),
    /// "duration": S (optional), "scenario": "planar" | "spatial7" | "planar6" (optional: the
    /// defaults the base parameters take, chosen by the file's model when not given), and either "grid": {"PATH": [v, ...] | "start:stop:count", ...}
    /// (the product of the values, the first path varying slowest) or "monte_carlo":
    /// {"samples": N, "seed": S, "vary": {"PATH": {"normal": [mean, sd]} | {"uniform": [lo, hi]}
    /// | {"log_uniform": [lo, hi]}, ...}}}. A PATH names a number as `fbrms defaults` prints
    /// it: `system.links[2].mass`, `gains.energy_gain[0]`, `duration`; in a spatial file
    /// `system.joints[1].body.mass`, `trajectory.tilt`.
    ///
    /// Writes into DIR: sweep.csv (columns point, law, each PATH, every metrics.json key of the
    /// case with a list's entries as key[i], status ok|error, error), points.csv, sweep.json
    /// (the SPEC, versions, timing) and SVG figures (a metric against a 1-D grid's parameter, a
    /// heat map per law for a 2-D grid, the empirical CDF for a Monte Carlo). Rows are written as
    /// runs finish: run the same command again after an interruption and only the missing runs
    /// run. A failed run is a row with its message; the command fails only if the SPEC is wrong
    /// or the files cannot be written.
    Sweep {
        /// The sweep's SPEC file (JSON).
        #[arg(value_name = "SPEC")]
        spec: PathBuf,
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "out/sweep")]
        out: PathBuf,
        /// Worker threads [default: all cores].
        #[arg(long, value_name = "N")]
        jobs: Option<usize>,
        /// Run nothing: write DIR/FBRMS.fmu (the closed loop for the SPEC's arm) and
        /// DIR/fmu_plan.json (each point's FMU values, when to read which output and how it
        /// becomes a column), for a runner that holds only the FMU, such as
        /// examples/python/sweep_dask.py. A point the FMU cannot express is refused.
        #[arg(long)]
        fmu_plan: bool,
    },
    /// Print the default run parameters as JSON (a starting point for --params): every
    /// parameter of the scenario, its `model` key included.
    ///
    /// With --urdf: the complete spatial run file of that arm on spatial7's base (the arm as
    /// `system.arm`, `urdf` printed as given: save the file in the current folder, or give the
    /// path relative to where the file will be), with a start posture away from singularities
    /// and joint limits, `D_mc` for the arm's inertia and a figure-eight sized to stay inside
    /// the workspace (checked by the reach proof); the URDF's merged and locked joints and the
    /// choice's figures on stderr.
    Defaults {
        #[command(flatten)]
        scenario: ScenarioOption,
        #[command(flatten)]
        urdf: UrdfOption,
    },
    /// Build the FMI 2.0 co-simulation FMUs into DIR and print their paths: FBRMS.fmu (the
    /// closed loop), FBRMS_Controller.fmu (the sampled-data controller alone: measured state
    /// in, torque out), FBRMS_Plant.fmu (the arm on its base alone: torque in, state out)
    /// and FBRMS_Station.fmu (a station module carrying the mount: mount force in, mount
    /// pose and velocity out; the planar module for a planar arm, the 6-DoF rigid body for
    /// a spatial one).
    ///
    /// All are built for the arm of the parameter file (2..=6 links; variables such as
    /// tau[1..N] sized by it) with the file's values as start values; each FMU's GUID
    /// changes whenever its interface does. A file with a `controller_system` (the
    /// controller's own model) gives the controller FMU that model and the plant FMU
    /// `system`; the closed loop, which has one model, is then not built (said on stderr).
    /// Its `station` section (in the system's own form) gives the station FMU its start
    /// values. A spatial file or scenario (2..=7 joints) gives the spatial arm's FMUs.
    Fmu {
        /// Run parameters (JSON, `RunParams`; missing fields take the scenario's values).
        #[arg(long, value_name = "FILE")]
        params: Option<PathBuf>,
        #[command(flatten)]
        scenario: ScenarioOption,
        /// Start value of the law parameter `controller` of FBRMS.fmu and
        /// FBRMS_Controller.fmu, for masters that cannot set an FMI enumeration (libcosim
        /// ignores them). Default: lqr (none for a 2-link arm).
        #[arg(long, value_enum)]
        law: Option<LawArg>,
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "out/fmu")]
        out: PathBuf,
    },
    /// Install the C library (shared and static), its header and a pkg-config file under a prefix.
    Install {
        /// Installation prefix (gets lib/, include/, lib/pkgconfig/).
        #[arg(long, value_name = "DIR")]
        prefix: PathBuf,
    },
}

/// The null-space laws as command-line values: names and help from the laws' registry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct LawArg(Law);

const LAW_ARGS: [LawArg; Law::ALL.len()] = {
    let mut args = [LawArg(Law::None); Law::ALL.len()];
    let mut i = 0;
    while i < args.len() {
        args[i] = LawArg(Law::ALL[i]);
        i += 1;
    }
    args
};

impl ValueEnum for LawArg {
    fn value_variants<'a>() -> &'a [Self] {
        &LAW_ARGS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        let info = self.0.info();
        let help = match info.gains {
            [] => info.description.to_string(),
            gains => format!("{} (gains: {})", info.description, gains.join(", ")),
        };
        Some(PossibleValue::new(info.name).help(help))
    }
}

/// `--scenario`: the scenario whose values a parameter file's missing fields take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::Args)]
struct ScenarioOption {
    /// The scenario [default: planar, or spatial7 for a --params file of the spatial model].
    /// A --params file's model must be the scenario's.
    #[arg(long, value_enum, value_name = "SCENARIO")]
    scenario: Option<ScenarioArg>,
}

impl ScenarioOption {
    fn get(self) -> Option<Scenario> {
        self.scenario.map(|s| s.0)
    }
}

/// The scenarios as command-line values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct ScenarioArg(Scenario);

const SCENARIO_ARGS: [ScenarioArg; Scenario::ALL.len()] = [ScenarioArg(Scenario::ALL[0]), ScenarioArg(Scenario::ALL[1]), ScenarioArg(Scenario::ALL[2])];

impl ValueEnum for ScenarioArg {
    fn value_variants<'a>() -> &'a [Self] {
        &SCENARIO_ARGS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        let help = match self.0 {
            Scenario::Planar => "the paper's 3-link planar arm on a 3-DoF base",
            Scenario::Spatial7 => "a 7-joint spatial arm on a 6-DoF base, task (x, y, z), the figure-eight in a tilted plane",
            Scenario::Planar6 => "the paper's planar arm on the 6-DoF base, task (x, y): the check against planar",
        };
        Some(PossibleValue::new(self.0.name()).help(help))
    }
}

/// `--urdf` and its arm: the short form of a spatial run file whose `system.arm` is that URDF.
#[derive(Debug, Clone, PartialEq, clap::Args)]
struct UrdfOption {
    /// An arm from a URDF file (relative to the current folder), on spatial7's base: the run
    /// `fbrms defaults --urdf PATH` prints (its start posture, `D_mc` and figure-eight chosen
    /// for the arm, spatial7's values for everything else). With --params, the file's fields
    /// (which must not name an arm) lay over that run.
    #[arg(long, value_name = "PATH")]
    urdf: Option<PathBuf>,
    /// The URDF link mounted on the base [default: the URDF's root link].
    #[arg(long, value_name = "LINK", requires = "urdf")]
    root: Option<String>,
    /// The URDF link carrying the tip [default: the only leaf below the root].
    #[arg(long, value_name = "LINK", requires = "urdf")]
    tip: Option<String>,
    /// The tip in the tip link's frame, m [default: 0,0,0].
    #[arg(long, value_name = "X,Y,Z", requires = "urdf", value_delimiter = ',', allow_hyphen_values = true)]
    tip_offset: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum CaseArg {
    /// The figure-eight (40 s), then holding the point.
    Tracking,
    /// The base released from a 10 mm, 10 mm, 1 mrad deflection, tip held still (a spatial
    /// base: 10 mm along and 1 mrad about each axis; under an arm that moves in the base's
    /// plane, planar6, its in-plane part).
    FreeVibration,
}

/// A failure of a command, already worded for the user.
#[derive(Debug)]
pub struct CliError(pub String);

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl From<fbrms::Error> for CliError {
    fn from(e: fbrms::Error) -> Self {
        CliError(e.to_string())
    }
}

/// Adds what was being done to an error.
trait Context<T> {
    fn context(self, what: impl FnOnce() -> String) -> Result<T, CliError>;
}

impl<T, E: fmt::Display> Context<T> for Result<T, E> {
    fn context(self, what: impl FnOnce() -> String) -> Result<T, CliError> {
        self.map_err(|e| CliError(format!("{}: {e}", what())))
    }
}

/// Reads and validates a parameter file over the scenario's defaults (the file's model
/// picks the scenario when none is given), or the scenario's defaults without one.
fn load_params(path: Option<&Path>, scenario: Option<Scenario>) -> Result<AnyRunParams, CliError> {
    let Some(path) = path else { return Ok(AnyRunParams::load(None, scenario)?.1) };
    let text = std::fs::read_to_string(path).context(|| format!("cannot read parameter file {}", path.display()))?;
    // The file's model against the scenario, naming the option that chose it.
    if let (Ok(model), Some(s)) = (AnyRunParams::model_of(&text), scenario) {
        if model != s.model() {
            let keyless = serde_json::from_str::<serde_json::Value>(&text).ok().is_some_and(|v| v.get("model").is_none());
            let how = if keyless { " (it has no `model` key)" } else { "" };
            return Err(CliError(format!("parameter file {} describes a {} model{how}, but --scenario {s} is a {} one", path.display(), model.name(), s.model().name())));
        }
    }
    let folder = path.parent().unwrap_or(Path::new("."));
    let (_, params, report) = AnyRunParams::load_in(Some(&text), scenario, folder).context(|| format!("parameter file {}", path.display()))?;
    // What the URDF arm's loading locked and merged, one line each.
    for line in report {
        eprintln!("{line}");
    }
    Ok(params)
}

/// The run of `--urdf` (see [`UrdfOption`]) over a parameter file that names no arm, with
/// its complete file; the URDF's report and the proposal's figures on stderr.
fn load_urdf_run(urdf: &UrdfOption, path: &Path, params: Option<&Path>, scenario: Option<Scenario>) -> Result<fbrms::sim::arm_task::UrdfRun, CliError> {
    if let Some(s) = scenario.filter(|s| *s != Scenario::Spatial7) {
        let what = if s.model() == ModelKind::Planar { "the planar model has no URDF arms" } else { "it has its own arm" };
        return Err(CliError(format!("--urdf puts the arm on spatial7's base: it cannot go with --scenario {s} ({what})")));
    }
    let overrides = match params {
        None => None,
        Some(file) => {
            let text = std::fs::read_to_string(file).context(|| format!("cannot read parameter file {}", file.display()))?;
            let model = AnyRunParams::model_of(&text).context(|| format!("parameter file {}", file.display()))?;
            if model != ModelKind::Spatial {
                return Err(CliError(format!("parameter file {} describes a {} model, but --urdf gives a spatial arm (give the file \"model\": \"spatial\")", file.display(), model.name())));
            }
            let value: serde_json::Value = serde_json::from_str(&text).context(|| format!("parameter file {}", file.display()))?;
            if let Some(key) = ["arm", "joints", "tip_offset"].into_iter().find(|k| value.get("system").and_then(|s| s.get(k)).is_some()) {
                return Err(CliError(format!("parameter file {} already names an arm (system.{key}): give --urdf or the file's arm, not both", file.display())));
            }
            Some(value)
        }
    };
    let tip_offset = match urdf.tip_offset.as_deref() {
        None => [0.0; 3],
        Some(&[x, y, z]) if [x, y, z].iter().all(|v| v.is_finite()) => [x, y, z],
        Some(&[_, _, _]) => return Err(CliError("--tip-offset must be finite".into())),
        Some(v) => return Err(CliError(format!("--tip-offset needs 3 numbers x,y,z, got {}", v.len()))),
    };
    let mut source = serde_json::json!({"urdf": path.to_string_lossy(), "tip_offset": tip_offset});
    if let Some(root) = &urdf.root {
        source["root"] = root.as_str().into();
    }
    if let Some(tip) = &urdf.tip {
        source["tip"] = tip.as_str().into();
    }
    let source: fbrms::params::urdf::UrdfArmSource = serde_json::from_value(source).context(|| format!("--urdf {}", path.display()))?;
    let run = fbrms::sim::arm_task::urdf_run(&source, Path::new("."), overrides.as_ref()).context(|| format!("--urdf {}", path.display()))?;
    for line in &run.report {
        eprintln!("{line}");
    }
    eprintln!("{}", run.task.summary());
    Ok(run)
}

/// The run's parameters from `--params`, `--scenario` and `--urdf`.
fn load_run(params: Option<&Path>, scenario: Option<Scenario>, urdf: &UrdfOption) -> Result<AnyRunParams, CliError> {
    match &urdf.urdf {
        None => load_params(params, scenario),
        Some(path) => Ok(load_urdf_run(urdf, path, params, scenario)?.params),
    }
}

fn create_dir(dir: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir).context(|| format!("cannot create output directory {}", dir.display()))
}

pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Paper { out, params, scenario, urdf } => paper::run(&load_run(params.as_deref(), scenario.get(), &urdf)?, &out),
        Command::Simulate { law, case, params, scenario, urdf, duration, dt, output_interval, out } => {
            let mut params = load_run(params.as_deref(), scenario.get(), &urdf)?;
            if let Some(dt) = dt {
                params.set_dt(dt);
            }
            let case = match case {
                CaseArg::Tracking => fbrms::sim::scenario::Case::Tracking,
                CaseArg::FreeVibration => fbrms::sim::scenario::Case::FreeVibration,
            };
            let request = simulate::Request { law: law.0, case, duration, output_interval };
            simulate::run(params, request, &out)
        }
        Command::Sweep { spec, out, jobs, fmu_plan } => sweep::run(sweep::Request { spec, out, jobs, fmu_plan }),
        Command::Defaults { scenario, urdf } => {
            match &urdf.urdf {
                None => println!("{}", scenario.get().unwrap_or(Scenario::Planar).defaults().to_json()),
                Some(path) => println!("{}", serde_json::to_string_pretty(&load_urdf_run(&urdf, path, None, scenario.get())?.file).expect("JSON values always serialize")),
            }
            Ok(())
        }
        Command::Fmu { params, scenario, law, out } => {
            let params = load_params(params.as_deref(), scenario.get())?;
            create_dir(&out)?;
            let built = fbrms::fmi::package::build_fmus(&out, &params, law.map(|l| l.0))?;
            for path in &built.paths {
                println!("{}", path.display());
            }
            for (kind, reason) in &built.skipped {
                eprintln!("{}.fmu not built: {reason}", kind.model_identifier());
            }
            Ok(())
        }
        Command::Install { prefix } => {
            fbrms::capi::install::install(&prefix)?;
            println!("installed under {}", prefix.display());
            Ok(())
        }
    }
}
