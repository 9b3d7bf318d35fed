//! Builds `FBRMS.fmu` around the cdylib cargo built next to this test binary and checks its
//! contents. With `FBRMS_FMU_OUT=DIR` the FMU is left in DIR (the Python tests use it).

use std::io::Read;

use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::package::build_fmus;
use fbrms::fmi::resources::{ResourceFile, RESOURCE_FILE};
use fbrms::sim::station::StationParams;
use fbrms::{Law, RunParams};

fn entry(zip: &mut zip::ZipArchive<std::fs::File>, name: &str) -> Vec<u8> {
    let mut bytes = Vec::new();
    zip.by_name(name).unwrap_or_else(|e| panic!("{name}: {e}")).read_to_end(&mut bytes).unwrap();
    bytes
}

#[test]
fn each_fmu_holds_description_binary_resources_and_documentation() {
    let out = std::env::var_os("FBRMS_FMU_OUT").map(std::path::PathBuf::from).unwrap_or_else(|| std::env::temp_dir().join(format!("fbrms-fmu-test-{}", std::process::id())));
    let built = build_fmus(&out, &RunParams::default(), None).expect("the cdylib is built with the tests");
    assert!(built.skipped.is_empty());
    let paths = built.paths;
    assert_eq!(paths.len(), Kind::ALL.len());
    let mut binaries = Vec::new();
    for (kind, path) in Kind::ALL.into_iter().zip(&paths) {
        let id = kind.model_identifier();
        assert_eq!(path.file_name().unwrap().to_str().unwrap(), format!("{id}.fmu"));
        let mut zip = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
        let interface = Interface::default_of(kind);
        assert_eq!(String::from_utf8(entry(&mut zip, "modelDescription.xml")).unwrap(), interface.model_description_xml());
        let so = entry(&mut zip, &format!("binaries/linux64/{id}.so"));
        assert_eq!(&so[..4], b"\x7fELF");
        binaries.push(so);
        // The resources describe this very interface: the binary rebuilds it and its GUID.
        let resources = entry(&mut zip, &format!("resources/{RESOURCE_FILE}"));
        assert_eq!(ResourceFile::from_json(&resources).unwrap(), ResourceFile::new(kind, RunParams::default()));
        assert_eq!(Interface::from_resource_bytes(&resources).unwrap().guid(), interface.guid());
        let html = String::from_utf8(entry(&mut zip, "documentation/index.html")).unwrap();
        for v in &interface.variables {
            assert!(html.contains(&format!("<code>{}</code>", v.name)), "{id}'s documentation misses {}", v.name);
        }
    }
    assert!(binaries.windows(2).all(|w| w[0] == w[1]), "one binary serves every kind");
    if std::env::var_os("FBRMS_FMU_OUT").is_none() {
        std::fs::remove_dir_all(&out).unwrap();
    }
}

#[test]
fn a_library_from_other_sources_is_recognised() {
    use fbrms::fmi::package::{is_from_these_sources, SOURCE_MARK};
    assert!(is_from_these_sources(format!("\x7fELF...{SOURCE_MARK}...").as_bytes()));
    let (prefix, hash) = SOURCE_MARK.split_once(':').unwrap();
    let flipped: String = hash.chars().map(|c| if c == '0' { '1' } else if c.is_ascii_hexdigit() { '0' } else { c }).collect();
    let other = format!("{prefix}:{flipped}");
    assert_ne!(other, SOURCE_MARK);
    assert!(!is_from_these_sources(format!("\x7fELF...{other}...").as_bytes()), "a foreign mark must not pass");
    assert!(!is_from_these_sources(b"\x7fELF without any mark"));
}

fn description_of(path: &std::path::Path) -> String {
    let mut zip = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    String::from_utf8(entry(&mut zip, "modelDescription.xml")).unwrap()
}

#[test]
fn a_parameter_file_sizes_every_fmu_and_a_controller_model_goes_to_the_controller() {
    let out = std::env::temp_dir().join(format!("fbrms-fmu-params-{}", std::process::id()));
    let four = RunParams::from_json(include_str!("../examples/params/four_links.json")).unwrap();
    let built = build_fmus(&out.join("four"), &four, None).unwrap();
    assert_eq!(built.paths.len(), Kind::ALL.len());
    for (kind, path) in Kind::ALL.into_iter().zip(&built.paths) {
        let xml = description_of(path);
        assert_eq!(xml, Interface::new(kind, &four).unwrap().model_description_xml());
        // The station knows the arm only through the mount port.
        assert_eq!(xml.contains("name=\"tau[4]\"") && !xml.contains("name=\"tau[5]\""), kind.has_arm(), "{kind:?}");
    }
    // Model mismatch: the controller FMU carries the controller's model, the plant the truth,
    // and the closed loop (one model) is not built, with the reason.
    let mut mismatch = RunParams::default();
    let mut own = mismatch.system.clone();
    own.links[2].mass *= 1.2;
    mismatch.controller_system = Some(own.clone());
    let built = build_fmus(&out.join("mismatch"), &mismatch, None).unwrap();
    assert_eq!(built.skipped.len(), 1);
    let (kind, reason) = &built.skipped[0];
    assert_eq!(*kind, Kind::ClosedLoop);
    assert!(reason.to_string().contains("controller_system"), "{reason}");
    let start = |path: &std::path::Path| {
        let xml = description_of(path);
        let at = xml.find("name=\"m_link[3]\"").unwrap();
        let start = &xml[at..][xml[at..].find("start=\"").unwrap() + 7..];
        start[..start.find('"').unwrap()].parse::<f64>().unwrap()
    };
    let [controller, plant] = [&built.paths[0], &built.paths[1]];
    assert!(controller.ends_with("FBRMS_Controller.fmu") && plant.ends_with("FBRMS_Plant.fmu"));
    assert_eq!(start(controller), own.links[2].mass);
    assert_eq!(start(plant), mismatch.system.links[2].mass);
    std::fs::remove_dir_all(&out).unwrap();
}

/// The start value `start="..."` of the variable `name` in a description.
fn start_of(xml: &str, name: &str) -> String {
    let at = xml.find(&format!("name=\"{name}\"")).unwrap_or_else(|| panic!("no {name}"));
    let start = &xml[at..][xml[at..].find("start=\"").unwrap() + 7..];
    start[..start.find('"').unwrap()].to_string()
}

#[test]
fn a_start_law_and_a_station_section_reach_their_fmus() {
    let out = std::env::temp_dir().join(format!("fbrms-fmu-law-{}", std::process::id()));
    let mut params = RunParams::default();
    let station = StationParams { inertia: [6000.0, 6500.0, 4.0e4], initial_pose: [0.01, 0.0, -0.002], ..StationParams::default() };
    params.station = Some(station);
    let built = build_fmus(&out, &params, Some(Law::None)).unwrap();
    assert!(built.skipped.is_empty());
    for (kind, path) in Kind::ALL.into_iter().zip(&built.paths) {
        let xml = description_of(path);
        let interface = Interface::with_law(kind, &params, Some(Law::None)).unwrap();
        assert_eq!(xml, interface.model_description_xml(), "{kind:?}");
        let mut zip = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
        let resources = entry(&mut zip, &format!("resources/{RESOURCE_FILE}"));
        assert_eq!(Interface::from_resource_bytes(&resources).unwrap().guid(), interface.guid(), "{kind:?}: the resources rebuild this interface");
        match kind {
            // The law's enumeration starts at none (0), and the GUID says so.
            Kind::ClosedLoop | Kind::Controller => {
                assert_eq!(start_of(&xml, "controller"), "0", "{kind:?}");
                assert_ne!(interface.guid(), Interface::new(kind, &params).unwrap().guid());
            }
            Kind::Plant => assert_eq!(interface.guid(), Interface::new(kind, &params).unwrap().guid(), "the plant has no law"),
            Kind::Station => {
                assert_eq!(start_of(&xml, "M_station[2]"), "6500");
                assert_eq!(start_of(&xml, "q_station_start[3]"), "-0.002");
                assert_ne!(interface.guid(), Interface::default_of(kind).guid());
            }
        }
    }
    // A law the arm cannot run is refused for the kinds with a law, with the reason.
    let mut two = RunParams::default();
    two.system.links.truncate(2);
    two.gains.joint_damping.truncate(2);
    two.initial_arm_angles.truncate(2);
    let built = build_fmus(&out.join("two"), &two, Some(Law::Lqr)).unwrap();
    let skipped: Vec<Kind> = built.skipped.iter().map(|(k, _)| *k).collect();
    assert_eq!(skipped, [Kind::ClosedLoop, Kind::Controller]);
    assert!(built.skipped[0].1.to_string().contains("redundant arm"), "{}", built.skipped[0].1);
    std::fs::remove_dir_all(&out).unwrap();
}
