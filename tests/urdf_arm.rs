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
