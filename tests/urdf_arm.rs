//! Arms from URDF files in parameter files: the URDF path and the hand-written file of the
//! same arm give the same parameters and the same run bit for bit, and bad URDF sources are
//! refused by name before any work.

use fbrms::multibody::spatial;
use fbrms::params::spatial::spatial7;
use fbrms::params::urdf::{arm_to_urdf, Pose, DEFAULT_MOUNT_ON_BASE};
use fbrms::params::{AnyRunParams, Scenario};
use fbrms::sim::scenario;
use fbrms::Law;

fn folder(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("fbrms-urdf-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// spatial7's arm as a URDF mounted at the default place.
fn spatial7_urdf() -> String {
    let system = spatial7();
    arm_to_urdf("spatial7", &system.joints, system.tip_offset, &Pose { xyz: DEFAULT_MOUNT_ON_BASE, rpy: [0.0; 3] })
}

#[test]
fn the_urdf_path_and_the_hand_written_file_give_the_same_run_bit_for_bit() {
    let dir = folder("same");
    std::fs::write(dir.join("spatial7.urdf"), spatial7_urdf()).unwrap();
    let from_urdf = r#"{"model": "spatial", "system": {"arm": {"urdf": "spatial7.urdf"}}}"#;
    let (_, urdf_params, report) = AnyRunParams::load_in(Some(from_urdf), None, &dir).unwrap();
    assert_eq!(report, vec!["merged link tip (fixed joint tip_joint on the chain)".to_string()]);
    let (_, hand_params) = AnyRunParams::load(Some(r#"{"model": "spatial"}"#), None).unwrap();
    assert_eq!(urdf_params, hand_params);
    let (AnyRunParams::Spatial(a), AnyRunParams::Spatial(b)) = (urdf_params, hand_params) else { panic!("spatial") };
    let run = |p: &fbrms::RunParams<fbrms::params::spatial::SpatialSystemParams>| {
        let mut sim = scenario::tracking::<spatial::Model<3, 7>, _, _, _>(p, Law::Lqr, scenario::sim_config(p)).unwrap();
        sim.run_until(2.0, |_| {}).unwrap();
        sim.state().q.arm.iter().chain(sim.state().qd.base.iter()).map(|v| v.to_bits()).collect::<Vec<_>>()
    };
    assert_eq!(run(&a), run(&b));
    // The scenario's other defaults come with it: the file chose spatial7.
    assert_eq!(AnyRunParams::load_in(Some(from_urdf), Some(Scenario::Spatial7), &dir).unwrap().0, Scenario::Spatial7);
}

#[test]
fn the_root_links_mass_joins_the_base_body() {
    let dir = folder("root");
    // A root link with 10 kg at its origin, mounted at the default place on the base.
    let text = spatial7_urdf().replace(
        "<link name=\"base_mount\"/>",
        "<link name=\"base_mount\"><inertial><mass value=\"10\"/><inertia ixx=\"0.1\" ixy=\"0\" ixz=\"0\" iyy=\"0.1\" iyz=\"0\" izz=\"0.1\"/></inertial></link>",
    );
    std::fs::write(dir.join("heavy.urdf"), text).unwrap();
    let (_, params, _) = AnyRunParams::load_in(Some(r#"{"model": "spatial", "system": {"arm": {"urdf": "heavy.urdf"}}}"#), None, &dir).unwrap();
    let AnyRunParams::Spatial(p) = params else { panic!("spatial") };
    let base = spatial7().base;
    assert_eq!(p.system.base.mass, base.mass + 10.0);
    // The centre of mass moves toward the mount point (1.006, 0, 0) by the mass ratio.
    let expected = (base.com[0] * base.mass + DEFAULT_MOUNT_ON_BASE[0] * 10.0) / (base.mass + 10.0);
    assert!((p.system.base.com[0] - expected).abs() < 1e-15);
    assert_eq!(p.system.joints, spatial7().joints);
}

#[test]
fn bad_urdf_sources_are_refused_by_name() {
    let dir = folder("bad");
    std::fs::write(dir.join("spatial7.urdf"), spatial7_urdf()).unwrap();
    // A 100 MB file is refused by its size, before it is read (a sparse file: no disk used).
    std::fs::File::create(dir.join("huge.urdf")).unwrap().set_len(100 << 20).unwrap();
    let cases = [
        (r#"{"model": "spatial", "system": {"arm": {"urdf": "missing.urdf"}}}"#, "cannot read URDF"),
        (r#"{"model": "spatial", "system": {"arm": {"urdf": "huge.urdf"}}}"#, "URDF"),
        (r#"{"model": "spatial", "system": {"arm": {"urdf": "spatial7.urdf", "tip": "nope"}}}"#, "no link is named"),
        (r#"{"model": "spatial", "system": {"arm": {"urdf": "spatial7.urdf", "root": "link3", "tip": "link2"}}}"#, "not below the root"),
        (r#"{"model": "spatial", "system": {"arm": {"urdf": "spatial7.urdf", "colour": 1}}}"#, "colour"),
        (r#"{"model": "spatial", "system": {"arm": {"urdf": "spatial7.urdf"}, "joints": []}}"#, "system.joints"),
        (r#"{"system": {"arm": {"urdf": "spatial7.urdf"}}}"#, "needs a spatial file"),
        (r#"{"model": "spatial", "system": {"arm": {"urdf": "spatial7.urdf", "locked": {"joint2": 0.5}}}}"#, "on the chain"),
    ];
    for (text, expected) in cases {
        let err = AnyRunParams::load_in(Some(text), None, &dir).unwrap_err().to_string();
        assert!(err.contains(expected), "{text}: {err}");
        assert!(!err.contains('\n'), "{err}");
    }
}

/// The committed example `examples/params/spatial7_arm.urdf` is spatial7's arm as
/// [`arm_to_urdf`] writes it (regenerate with `FBRMS_BLESS=1 cargo test --release --test
/// urdf_arm`), and `examples/params/spatial7_urdf.json`, which names it, loads to exactly the
/// hand-written spatial7 parameters: the file the step-cost comparison measures.
#[test]
fn the_committed_spatial7_urdf_example_is_spatial7() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/params");
    let urdf = root.join("spatial7_arm.urdf");
    let expected = spatial7_urdf();
    if std::env::var_os("FBRMS_BLESS").is_some() {
        std::fs::write(&urdf, &expected).unwrap();
    }
    let committed = std::fs::read_to_string(&urdf).unwrap();
    assert!(committed == expected, "examples/params/spatial7_arm.urdf is stale: regenerate it with `FBRMS_BLESS=1 cargo test --release --test urdf_arm`");
    let text = std::fs::read_to_string(root.join("spatial7_urdf.json")).unwrap();
    let (scenario, params, _) = AnyRunParams::load_in(Some(&text), None, &root).unwrap();
    assert_eq!(scenario, Scenario::Spatial7);
    assert_eq!(params, Scenario::Spatial7.defaults());
}

#[path = "common/cli.rs"]
mod cli;

use fbrms::params::spatial::{spatial7_initial_arm_angles, JointLimits, JointParams};

/// spatial7's joints with deliberately tight limits around the start posture `q0`, chosen so
/// that each kind of figure is both crossed and not: joint 1 within 0.1 mrad of `q0`, an
/// effort of 1 N m and a rate of 1 mrad/s (NONE's first 3 s of the figure-eight reach 7.2
/// N m and 1.18 mrad/s there, and 2 mrad either side of `q0` was not left);
/// joint 2 none at all; joint 3 loose (10 rad either side, 1000 N m, 100 rad/s: never
/// reached); joint 4 a lower limit 1 rad above `q0` (outside from the first state on, by 1
/// rad at least); joints 5 to 7 an effort of 2 N m only.
fn tight_joints() -> Vec<JointParams> {
    let q0 = spatial7_initial_arm_angles();
    let mut joints = spatial7().joints;
    let set = |l: JointLimits| Some(l);
    joints[0].limits = set(JointLimits { lower: Some(q0[0] - 1e-4), upper: Some(q0[0] + 1e-4), effort: Some(1.0), velocity: Some(0.001) });
    joints[2].limits = set(JointLimits { lower: Some(q0[2] - 10.0), upper: Some(q0[2] + 10.0), effort: Some(1000.0), velocity: Some(100.0) });
    joints[3].limits = set(JointLimits { lower: Some(q0[3] + 1.0), ..JointLimits::default() });
    for j in &mut joints[4..] {
        j.limits = set(JointLimits { effort: Some(2.0), ..JointLimits::default() });
    }
    joints
}

fn spatial7_with(joints: &[JointParams]) -> fbrms::RunParams<fbrms::params::spatial::SpatialSystemParams> {
    let text = format!(r#"{{"model": "spatial", "system": {{"joints": {}}}}}"#, serde_json::to_string(joints).unwrap());
    let (_, params) = AnyRunParams::load(Some(&text), None).unwrap();
    let AnyRunParams::Spatial(p) = params else { panic!("spatial") };
    p
}

#[test]
fn limits_from_the_urdf_and_by_hand_give_the_same_run_and_report_bit_for_bit_and_change_nothing_else() {
    let dir = folder("limits");
    let joints = tight_joints();
    let system = spatial7();
    let urdf = arm_to_urdf("tight", &joints, system.tip_offset, &Pose { xyz: DEFAULT_MOUNT_ON_BASE, rpy: [0.0; 3] });
    // Joint 2 states nothing: continuous without <limit>; joint 4's one-sided range: revolute.
    assert!(urdf.contains("<joint name=\"joint2\" type=\"continuous\">") && urdf.contains("<joint name=\"joint4\" type=\"revolute\">"), "{urdf}");
    std::fs::write(dir.join("tight.urdf"), urdf).unwrap();
    let (_, from_urdf, _) = AnyRunParams::load_in(Some(r#"{"model": "spatial", "system": {"arm": {"urdf": "tight.urdf"}}}"#), None, &dir).unwrap();
    let by_hand = spatial7_with(&joints);
    assert_eq!(from_urdf, AnyRunParams::Spatial(by_hand.clone()));
    assert_eq!(by_hand.system.joints, joints);
    let free = spatial7_with(&spatial7().joints);
    type Sim = fbrms::Simulation<spatial::Model<3, 7>, fbrms::sim::trajectory::FigureEight<3>, 6, 3, 7>;
    let run = |p: &fbrms::RunParams<fbrms::params::spatial::SpatialSystemParams>| -> Sim {
        let mut sim = scenario::tracking::<spatial::Model<3, 7>, _, _, _>(p, Law::Lqr, scenario::sim_config(p)).unwrap();
        sim.run_until(2.0, |_| {}).unwrap();
        sim
    };
    let bits = |sim: &Sim| sim.state().q.arm.iter().chain(sim.state().qd.arm.iter()).chain(sim.state().qd.base.iter()).map(|v| v.to_bits()).collect::<Vec<_>>();
    let AnyRunParams::Spatial(from_urdf) = from_urdf else { panic!("spatial") };
    let (a, b, c) = (run(&from_urdf), run(&by_hand), run(&free));
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.joint_limits(), b.joint_limits());
    // Not enforced: the run is the one without limits, and only the limits' report is added.
    assert_eq!(bits(&a), bits(&c));
    // (Debug: the unused checkpoint slots hold NaN times.)
    assert_eq!(format!("{:?}", a.metrics()), format!("{:?}", c.metrics()));
    assert!(c.joint_limits().is_none() && a.joint_limits().is_some());
    // A saved state carries the report: restored into a fresh run, it continues the same.
    let mut saved = Vec::new();
    a.export_plain(&mut saved);
    let mut restored = scenario::tracking::<spatial::Model<3, 7>, _, _, _>(&by_hand, Law::Lqr, scenario::sim_config(&by_hand)).unwrap();
    restored.import_plain(&mut fbrms::state_io::PlainSource::new(&saved)).unwrap();
    assert_eq!(restored.joint_limits(), a.joint_limits());
}

/// Reads a CSV into its header and numeric rows.
fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    (header, lines.map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect()).collect())
}

/// `fbrms simulate` on a URDF arm with tight limits, every step recorded: metrics.json's
/// `joint_limits` equals, to the bit, the same figures recomputed from the CSV's angles,
/// rates and torques, and the printed block says the same.
#[test]
fn the_joint_limit_report_is_the_recorded_trajectory_s_own_extremes() {
    let dir = cli::scratch("urdf_arm", "limits_report");
    let joints = tight_joints();
    std::fs::write(dir.join("tight.urdf"), arm_to_urdf("tight", &joints, spatial7().tip_offset, &Pose { xyz: DEFAULT_MOUNT_ON_BASE, rpy: [0.0; 3] })).unwrap();
    std::fs::write(dir.join("params.json"), r#"{"model": "spatial", "system": {"arm": {"urdf": "tight.urdf"}}}"#).unwrap();
    let out = dir.join("out");
    let o = cli::fbrms(&["simulate", "--law", "none", "--params", dir.join("params.json").to_str().unwrap(), "--duration", "3", "--output-interval", "0.001", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", cli::stderr(&o));
    let (header, rows) = read_csv(&out.join("none.csv"));
    assert_eq!(rows.len(), 3001);
    let column = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    let report = cli::read_json(&out.join("metrics.json"))["none"]["joint_limits"].as_array().unwrap().clone();
    assert_eq!(report.len(), 7);
    let number = |v: &serde_json::Value| v.as_f64();
    let mut crossed = [0usize; 3];
    for (k, (entry, joint)) in report.iter().zip(&joints).enumerate() {
        let limits = joint.limits.unwrap_or_default();
        let (t, q, qd, tau) = (column("t_s"), column(&format!("q{}_rad", k + 1)), column(&format!("qd{}_rad_per_s", k + 1)), column(&format!("tau{}_Nm", k + 1)));
        let peak_torque = rows.iter().fold(0.0_f64, |m, r| m.max(r[tau].abs()));
        let peak_velocity = rows.iter().fold(0.0_f64, |m, r| m.max(r[qd].abs()));
        let excess = |r: &Vec<f64>| (limits.lower.map_or(0.0, |l| l - r[q])).max(limits.upper.map_or(0.0, |u| r[q] - u));
        let first = rows.iter().find(|r| excess(r) > 0.0).map(|r| r[t]);
        let worst = rows.iter().fold(0.0_f64, |m, r| m.max(excess(r)));
        let name = format!("joint {}", k + 1);
        assert_eq!(entry["joint"], k + 1, "{name}");
        assert_eq!(number(&entry["peak_torque_Nm"]), Some(peak_torque), "{name}");
        assert_eq!(number(&entry["effort_limit_Nm"]), limits.effort, "{name}");
        assert_eq!(number(&entry["effort_ratio"]), limits.effort.map(|e| peak_torque / e), "{name}");
        assert_eq!(entry["effort_crossed"], limits.effort.is_some_and(|e| peak_torque > e), "{name}");
        assert_eq!(number(&entry["lower_limit_rad"]), limits.lower, "{name}");
        assert_eq!(number(&entry["upper_limit_rad"]), limits.upper, "{name}");
        assert_eq!(entry["position_crossed"], first.is_some(), "{name}");
        assert_eq!(number(&entry["first_crossing_s"]), first, "{name}");
        assert_eq!(number(&entry["worst_excess_rad"]), Some(worst), "{name}");
        assert_eq!(number(&entry["peak_velocity_rad_s"]), Some(peak_velocity), "{name}");
        assert_eq!(number(&entry["velocity_limit_rad_s"]), limits.velocity, "{name}");
        assert_eq!(number(&entry["velocity_ratio"]), limits.velocity.map(|v| peak_velocity / v), "{name}");
        assert_eq!(entry["velocity_crossed"], limits.velocity.is_some_and(|v| peak_velocity > v), "{name}");
        crossed[0] += usize::from(limits.effort.is_some_and(|e| peak_torque > e));
        crossed[1] += usize::from(first.is_some());
        crossed[2] += usize::from(limits.velocity.is_some_and(|v| peak_velocity > v));
    }
    // What the limits were chosen to give: joint 4 outside from t = 0 by more than 1 rad,
    // joint 3 never near its limits, joint 2 without any; joint 1 out on all three counts.
    assert_eq!(number(&report[3]["first_crossing_s"]), Some(0.0));
    assert!(number(&report[3]["worst_excess_rad"]).unwrap() >= 1.0);
    assert_eq!((&report[2]["position_crossed"], &report[2]["effort_crossed"], &report[2]["velocity_crossed"]), (&false.into(), &false.into(), &false.into()));
    assert!(report[1]["effort_limit_Nm"].is_null() && report[1]["lower_limit_rad"].is_null() && report[1]["velocity_ratio"].is_null());
    assert_eq!((&report[0]["position_crossed"], &report[0]["effort_crossed"], &report[0]["velocity_crossed"]), (&true.into(), &true.into(), &true.into()), "{:?}", report[0]);
    assert!(crossed.iter().all(|&c| c >= 1), "{crossed:?}");
    // The printed block: a row per joint, joint 4's crossing at 0 s.
    let printed = cli::stdout(&o);
    assert!(printed.contains("Joint limits (reported, not enforced):"), "{printed}");
    assert!(printed.contains("from 0 s, worst"), "{printed}");
}

#[test]
fn bad_limits_are_refused_by_name() {
    let joint = |limits: &str| format!(r#"{{"model": "spatial", "system": {{"joints": [{{"xyz": [1.006, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1], "limits": {limits}}}, {{"xyz": [0, 0, 0], "rpy": [0, 0, 0], "axis": [0, 1, 0], "body": {{"mass": 55.67, "com": [1.04, 0, 0], "inertia": [1.1134, 0, 0, 49.52, 0, 49.52]}}}}, {{"xyz": [2.08, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1], "body": {{"mass": 50, "com": [0.5, 0, 0], "inertia": [1, 0, 0, 10, 0, 10]}}}}], "task": "xyz"}}, "initial_arm_angles": [0, 0.5, 0.5], "gains": {{"joint_damping": [1, 1, 1]}}}}"#);
    // The file loads with good limits (so that each bad case fails on its limit alone).
    AnyRunParams::load(Some(&joint(r#"{"lower": -1, "upper": 1, "effort": 10, "velocity": 2}"#)), None).unwrap();
    AnyRunParams::load(Some(&joint(r#"{"lower": null, "effort": 10}"#)), None).unwrap();
    let cases = [
        (r#"{"lower": 1, "upper": -1}"#, "joints[0].limits.lower"),
        (r#"{"effort": 0}"#, "joints[0].limits.effort"),
        (r#"{"velocity": -2}"#, "joints[0].limits.velocity"),
        (r#"{"upper": 2e6}"#, "joints[0].limits.upper"),
        (r#"{"lowr": 1}"#, "lowr"),
        (r#"{"effort": "big"}"#, "joints[0].limits.effort"),
        (r#"[1, 2]"#, "limits"),
    ];
    for (limits, expected) in cases {
        let err = AnyRunParams::load(Some(&joint(limits)), None).unwrap_err().to_string();
        assert!(err.contains(expected), "{limits}: {err}");
        assert!(!err.contains('\n'), "{err}");
    }
    // Through the Rust API, a NaN is named as well.
    let mut system = spatial7();
    system.joints[5].limits = Some(JointLimits { velocity: Some(f64::NAN), ..JointLimits::default() });
    assert!(system.validate().unwrap_err().to_string().contains("joints[5].limits.velocity"));
    // In a URDF, the <limit> element of the joint is named.
    let dir = folder("bad-limits");
    let good = spatial7_urdf();
    for (limit, expected) in [
        (r#"<limit lower="1" upper="-1" effort="10" velocity="1"/>"#, "urdf <joint name=\"joint3\"> <limit>.lower"),
        (r#"<limit lower="-1" upper="1" effort="0" velocity="1"/>"#, "urdf <joint name=\"joint3\"> <limit>.effort"),
        (r#"<limit effort="10" velocity="-1"/>"#, "urdf <joint name=\"joint3\"> <limit>.velocity"),
    ] {
        let text = good.replacen("<joint name=\"joint3\" type=\"continuous\">", &format!("<joint name=\"joint3\" type=\"revolute\">{limit}"), 1);
        assert_ne!(text, good);
        std::fs::write(dir.join("bad.urdf"), text).unwrap();
        let err = AnyRunParams::load_in(Some(r#"{"model": "spatial", "system": {"arm": {"urdf": "bad.urdf"}}}"#), None, &dir).unwrap_err().to_string();
        assert!(err.contains(expected), "{limit}: {err}");
        assert!(!err.contains('\n'), "{err}");
    }
    // A continuous joint has no position limits: a reversed range on one is not read.
    let text = good.replacen("<joint name=\"joint3\" type=\"continuous\">", "<joint name=\"joint3\" type=\"continuous\"><limit lower=\"1\" upper=\"-1\" effort=\"10\" velocity=\"1\"/>", 1);
    std::fs::write(dir.join("continuous.urdf"), text).unwrap();
    let (_, params, _) = AnyRunParams::load_in(Some(r#"{"model": "spatial", "system": {"arm": {"urdf": "continuous.urdf"}}}"#), None, &dir).unwrap();
    let AnyRunParams::Spatial(p) = params else { panic!("spatial") };
    assert_eq!(p.system.joints[2].limits, Some(JointLimits { lower: None, upper: None, effort: Some(10.0), velocity: Some(1.0) }));
}
