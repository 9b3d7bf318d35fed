//! Builds `FBRMS.fmu` around the cdylib cargo built next to this test binary and checks its
//! contents. With `FBRMS_FMU_OUT=DIR` the FMU is left in DIR (the Python tests use it).

use std::io::Read;

use fbrms::fmi::description::model_description_xml;
use fbrms::fmi::package::build_fmu;

#[test]
fn the_fmu_holds_description_binary_and_documentation() {
    let out = std::env::var_os("FBRMS_FMU_OUT").map(std::path::PathBuf::from).unwrap_or_else(|| std::env::temp_dir().join(format!("fbrms-fmu-test-{}", std::process::id())));
    let path = build_fmu(&out).expect("the cdylib is built with the tests");
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&path).unwrap()).unwrap();
    let mut text = String::new();
    zip.by_name("modelDescription.xml").unwrap().read_to_string(&mut text).unwrap();
    assert_eq!(text, model_description_xml());
    let mut so = Vec::new();
    zip.by_name("binaries/linux64/FBRMS.so").unwrap().read_to_end(&mut so).unwrap();
    assert_eq!(&so[..4], b"\x7fELF");
    let mut html = String::new();
    zip.by_name("documentation/index.html").unwrap().read_to_string(&mut html).unwrap();
    for name in ["tracking_error", "base_energy_integral", "F_base_x", "controller"] {
        assert!(html.contains(&format!("<code>{name}</code>")), "documentation misses {name}");
    }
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
