//! Arms from URDF files on the command line: `--urdf` as the short form of a run file,
//! `defaults --urdf` printing that file (the committed examples are its output), the two
//! public example arms (Franka panda, UR5) through the five laws, and bad input refused in
//! one line.

use std::path::{Path, PathBuf};

use fbrms::multibody::{Coordinates, DataOf, Multibody};
use fbrms::params::urdf::{read_urdf_file, UrdfLimits};
use fbrms::params::{AnyRunParams, SpatialSystemParams};
use fbrms::sim::arm_task::LIMIT_MARGIN;
use fbrms::sim::scenario;
use fbrms::sim::trajectory::FigureEight;
use fbrms::{Law, RunParams};

#[path = "common/cli.rs"]
mod cli;
use cli::*;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/params")
}

/// The example arms: file, URDF (relative to the examples), tip link, joints.
const ARMS: [(&str, &str, &str, usize); 2] = [("panda.json", "panda/panda.urdf", "panda_hand_tcp", 7), ("ur5.json", "ur5/ur5_robot.urdf", "tool0", 6)];

fn fbrms_in(dir: &Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_fbrms")).current_dir(dir).args(args).output().expect("the fbrms binary runs")
}

fn spatial(params: AnyRunParams) -> RunParams<SpatialSystemParams> {
    match params {
        AnyRunParams::Spatial(p) => p,
        AnyRunParams::Planar(_) => panic!("a URDF arm is spatial"),
    }
}

fn load_example(file: &str) -> (RunParams<SpatialSystemParams>, Vec<String>) {
    let text = std::fs::read_to_string(examples().join(file)).unwrap();
    let (_, params, report) = AnyRunParams::load_in(Some(&text), None, &examples()).unwrap();
    (spatial(params), report)
}

fn chain_limits(urdf: &str, tip: &str, joints: usize) -> Vec<UrdfLimits> {
    let robot = read_urdf_file(&examples().join(urdf)).unwrap();
    let selection = fbrms::params::urdf::ArmSelection { root: None, tip: Some(tip.into()), tip_offset: [0.0; 3], locked: Default::default(), mount_on_base: fbrms::params::urdf::Pose { xyz: fbrms::params::urdf::DEFAULT_MOUNT_ON_BASE, rpy: [0.0; 3] } };
    let arm = fbrms::params::urdf::arm_from_urdf(&robot, &selection).unwrap();
    assert_eq!(arm.limits.len(), joints);
    arm.limits
}

/// The committed example files are what `defaults --urdf` prints for their URDFs, in their
/// folder: the proposal is deterministic and the examples are reproducible.
#[test]
fn the_examples_are_what_defaults_urdf_prints() {
    for (file, urdf, tip, _) in ARMS {
        let o = fbrms_in(&examples(), &["defaults", "--urdf", urdf, "--tip", tip]);
        assert!(o.status.success(), "{}", stderr(&o));
        let printed = stdout(&o);
        let committed = std::fs::read_to_string(examples().join(file)).unwrap();
        assert_eq!(printed, committed, "{file} is not what `fbrms defaults --urdf {urdf} --tip {tip}` prints");
        // The URDF's report and the choice's figures on stderr, one line each.
        let err = stderr(&o);
        assert!(err.lines().any(|l| l.starts_with("start posture: smallest singular value of J_m")), "{err}");
        assert!(err.lines().any(|l| l.starts_with("merged link ")), "{err}");
    }
}

/// `simulate --urdf` is the short form of `simulate --params` on the printed file: the same
/// CSV and metrics, byte for byte.
#[test]
fn simulate_urdf_is_the_printed_file_run_by_params() {
    let (_, urdf, tip, _) = ARMS[1];
    let dir = scratch("cli_urdf", "short_form");
    let (short, long) = (dir.join("short"), dir.join("long"));
    let args = |out: &Path| vec!["simulate".to_string(), "--law".into(), "lqr".into(), "--duration".into(), "0.5".into(), "--out".into(), out.to_string_lossy().into_owned()];
    let mut with_urdf = args(&short);
    with_urdf.extend(["--urdf".into(), urdf.into(), "--tip".into(), tip.into()]);
    let o = fbrms_in(&examples(), &with_urdf.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("merged link tool0"), "the URDF report goes to stderr: {}", stderr(&o));
    let mut with_params = args(&long);
    with_params.extend(["--params".into(), "ur5.json".into()]);
    let o = fbrms_in(&examples(), &with_params.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["lqr.csv", "metrics.json"] {
        assert_eq!(std::fs::read(short.join(name)).unwrap(), std::fs::read(long.join(name)).unwrap(), "{name}");
    }
    // A file that names no arm lays over the URDF's run: here a shorter step.
    let overrides = dir.join("dt.json");
    std::fs::write(&overrides, r#"{"model": "spatial", "dt": 0.0005}"#).unwrap();
    let o = fbrms_in(&examples(), &["defaults", "--urdf", urdf, "--tip", tip]);
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let out = dir.join("over");
    let o = fbrms_in(&examples(), &["simulate", "--law", "none", "--duration", "0.01", "--urdf", urdf, "--tip", tip, "--params", overrides.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("at dt = 0.0005 s"), "{}", stdout(&o));
    assert_eq!(printed["dt"], 0.001);
}

/// The proposal's promises on each example: the start posture inside the URDF limits less
/// the margin, away from the kinematic singularity (`J_m`'s smallest singular value from
/// nalgebra's SVD, far above the floor) and from the reaction laws' (`H_bm S`), `D_mc` one
/// per joint and positive, the figure inside the workspace by the reach proof.
#[test]
fn the_proposed_start_posture_and_figure_keep_their_promises() {
    for (file, urdf, tip, joints) in ARMS {
        let (params, report) = load_example(file);
        assert!(!report.is_empty(), "{file}: the URDF's merged links are reported");
        assert_eq!(params.initial_arm_angles.len(), joints);
        assert_eq!(params.gains.joint_damping.len(), joints);
        assert!(params.gains.joint_damping.iter().all(|d| *d > 0.0 && d.is_finite()), "{file}: {:?}", params.gains.joint_damping);
        for (i, (q, l)) in params.initial_arm_angles.iter().zip(chain_limits(urdf, tip, joints)).enumerate() {
            let (lo, hi) = if l.lower.is_finite() { (l.lower, l.upper) } else { (-std::f64::consts::PI, std::f64::consts::PI) };
            let m = LIMIT_MARGIN * (hi - lo) - 1e-12;
            assert!(*q >= lo + m && *q <= hi - m, "{file}: joint {i} at {q} rad, limits [{lo}, {hi}]");
        }
        let (sigma_min, reach) = fbrms::with_spatial_model!(3, joints, M => M::from_params(&params.system).map(|model| posture_checks::<M, 6, _, _>(&model, &params))).unwrap();
        assert!(sigma_min > 50.0 * params.kinematic_floor, "{file}: smallest singular value of J_m {sigma_min} m");
        reach.unwrap_or_else(|e| panic!("{file}: the reach proof refuses the proposed figure: {e}"));
        assert!(params.trajectory.amplitude_x > 0.0 && params.trajectory.amplitude_y > params.trajectory.amplitude_x);
    }
}

/// `J_m`'s smallest singular value at the start posture (nalgebra's SVD, independent of the
/// proposal's Gram-matrix route) and the reach proof of the file's figure over its run.
fn posture_checks<M, const NB: usize, const NT: usize, const NM: usize>(model: &M, params: &RunParams<SpatialSystemParams>) -> (f64, Result<(), fbrms::Error>)
where
    M: Multibody<NB, NT, NM, Params = SpatialSystemParams>,
{
    let mut data = DataOf::<M, NB, NT, NM>::new();
    let q = Coordinates { base: nalgebra::SVector::zeros(), arm: nalgebra::SVector::from_column_slice(&params.initial_arm_angles) };
    model.compute_kinematics(&mut data, &q);
    model.compute_task_terms(&mut data, &Coordinates::zeros());
    let sigma_min = nalgebra::DMatrix::from_column_slice(NT, NM, data.j_m.as_slice()).svd(false, false).singular_values.min();
    let config = scenario::sim_config(params);
    let reach = FigureEight::new(scenario::start_tip(params, model).unwrap(), params.trajectory).and_then(|f| fbrms::sim::check_reach(model, &f, 0.0, params.duration, config.dt, config.reach_margin));
    (sigma_min, reach)
}

/// Each example through the five laws for 3 s (the figure-eight under way): every figure
/// finite, the tip within 0.1 mm of the reference, the base barely moved, the joints inside
/// their URDF limits.
#[test]
fn the_example_arms_run_the_five_laws() {
    for (file, urdf, tip, joints) in ARMS {
        let (params, _) = load_example(file);
        let limits = chain_limits(urdf, tip, joints);
        for law in Law::ALL {
            let outcome = fbrms::with_spatial_model!(3, joints, M => Ok(run_briefly::<M, 6, _, _>(&params, law, &limits))).unwrap();
            let (max_error, peak_translation, energy) = outcome.unwrap_or_else(|e| panic!("{file} {}: {e}", law.name()));
            assert!(max_error.is_finite() && max_error < 1e-4, "{file} {}: max tracking error {max_error} m", law.name());
            assert!(peak_translation.is_finite() && peak_translation < 1e-3, "{file} {}: base translation {peak_translation} m", law.name());
            assert!(energy.is_finite() && energy >= 0.0, "{file} {}: E_b {energy}", law.name());
        }
    }
}

fn run_briefly<M, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<SpatialSystemParams>, law: Law, limits: &[UrdfLimits]) -> Result<(f64, f64, f64), String>
where
    M: Multibody<NB, NT, NM, Params = SpatialSystemParams>,
{
    let mut sim = scenario::tracking::<M, NB, NT, NM>(params, law, scenario::sim_config(params)).map_err(|e| e.to_string())?;
    let (mut max_error, mut peak_translation, mut inside) = (0.0_f64, 0.0_f64, true);
    sim.run_until(3.0, |s| {
        max_error = max_error.max(s.snapshot().control.tracking_error());
        peak_translation = peak_translation.max(s.state().q.base.fixed_rows::<3>(0).norm());
        inside &= s.state().q.arm.iter().zip(limits).all(|(q, l)| *q >= l.lower && *q <= l.upper);
    })
    .map_err(|e| e.to_string())?;
    if !inside {
        return Err("a joint left its URDF limits".into());
    }
    let energy = sim.plant().last_outputs().base_energy;
    Ok((max_error, peak_translation, energy))
}

#[test]
fn bad_urdf_input_is_a_one_line_error() {
    let dir = scratch("cli_urdf", "bad");
    let arm_file = dir.join("with_arm.json");
    std::fs::write(&arm_file, r#"{"model": "spatial", "system": {"arm": {"urdf": "x.urdf"}}}"#).unwrap();
    let planar_file = dir.join("planar.json");
    std::fs::write(&planar_file, r#"{"duration": 5}"#).unwrap();
    let out = dir.join("out");
    let (_, urdf, tip, _) = ARMS[0];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["simulate", "--law", "none", "--urdf", "missing.urdf", "--tip", "x"], "missing.urdf: No such file"),
        (vec!["defaults", "--urdf", "missing.urdf"], "missing.urdf: No such file"),
        (vec!["simulate", "--law", "none", "--urdf", urdf, "--tip", "panda_nose"], "no link is named"),
        (vec!["defaults", "--urdf", urdf], "name the tip"),
        (vec!["simulate", "--law", "none", "--urdf", urdf, "--tip", tip, "--scenario", "planar"], "cannot go with --scenario planar"),
        (vec!["paper", "--urdf", urdf, "--tip", tip, "--scenario", "planar6"], "cannot go with --scenario planar6"),
        (vec!["simulate", "--law", "none", "--urdf", urdf, "--tip", tip, "--params", arm_file.to_str().unwrap()], "already names an arm (system.arm)"),
        (vec!["simulate", "--law", "none", "--urdf", urdf, "--tip", tip, "--params", planar_file.to_str().unwrap()], "describes a planar model"),
        (vec!["simulate", "--law", "none", "--urdf", urdf, "--tip", tip, "--tip-offset", "0,0.1"], "--tip-offset needs 3 numbers"),
        (vec!["simulate", "--law", "none", "--urdf", urdf, "--tip", tip, "--tip-offset", "0,nan,0.1"], "--tip-offset must be finite"),
    ];
    for (mut args, expected) in cases {
        if args[0] != "defaults" {
            args.extend(["--out", out.to_str().unwrap()]);
        }
        let o = fbrms_in(&examples(), &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
    }
    // --tip without --urdf is a usage error (clap's, several lines, exit 1).
    let o = fbrms_in(&examples(), &["simulate", "--law", "none", "--tip", tip]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--urdf"), "{}", stderr(&o));
}

/// An arm the proposal cannot place is refused in one line: three parallel z joints have no
/// null space for the reaction laws and cannot move the tip along z.
#[test]
fn an_arm_without_a_usable_posture_is_refused_in_one_line() {
    let dir = scratch("cli_urdf", "unplaceable");
    let system = fbrms::params::spatial::planar6();
    std::fs::write(dir.join("planar3.urdf"), fbrms::params::urdf::arm_to_urdf("planar3", &system.joints, system.tip_offset, &fbrms::params::urdf::Pose::default())).unwrap();
    let o = fbrms_in(&dir, &["defaults", "--urdf", "planar3.urdf"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("--urdf planar3.urdf") && err.contains("no start posture"), "{err}");
    assert_eq!(err.trim_end().lines().filter(|l| l.starts_with("error")).count(), 1, "{err}");
}
