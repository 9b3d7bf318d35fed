//! The committed `fmu/modelDescription.xml` must be exactly what the variable table
//! generates. Regenerate with `FBRMS_BLESS=1 cargo test --test fmi_description`.

use std::collections::HashSet;

use fbrms::fmi::description::{guid, guid_of, model_description_xml, COMMITTED_PATH};
use fbrms::fmi::variables::{variables, Causality, Initial, VarType, Variability};

#[test]
fn committed_model_description_matches_the_table() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(COMMITTED_PATH);
    let fresh = model_description_xml();
    if std::env::var_os("FBRMS_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, fresh).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(committed == fresh, "{} is stale: regenerate it with FBRMS_BLESS=1 cargo test --test fmi_description", path.display());
}

#[test]
fn guid_is_in_the_description_and_derived_from_it() {
    let xml = model_description_xml();
    assert!(xml.contains(&format!("guid=\"{}\"", guid())));
    assert_eq!(guid().len(), 38);
    // Hashing the description without its GUID gives the GUID back, so a changed table changes it.
    assert_eq!(guid_of(&xml.replace(guid(), "")), guid());
    assert_ne!(guid_of(&xml.replacen("Kp", "Kq", 1).replace(guid(), "")), guid());
}

#[test]
fn variables_are_unique_and_legal() {
    let vars = variables();
    let names: HashSet<&str> = vars.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names.len(), vars.len(), "duplicate names");
    for (i, v) in vars.iter().enumerate() {
        assert_eq!(v.value_reference as usize, i);
        assert!(!v.description.is_empty(), "{} has no description", v.name);
        match v.causality {
            Causality::Parameter => {
                assert_eq!(v.variability, Variability::Fixed);
                assert_eq!(v.initial, Some(Initial::Exact));
                assert!(v.start().is_some_and(f64::is_finite));
            }
            Causality::Input => {
                assert_eq!(v.variability, Variability::Continuous);
                assert_eq!(v.initial, None);
                assert!(v.start().is_some_and(f64::is_finite));
            }
            Causality::Output => {
                assert_eq!(v.initial, Some(Initial::Calculated));
                assert!(v.start().is_none());
            }
        }
        if let VarType::Real = v.ty {
            if v.causality != Causality::Output {
                assert!(v.unit.is_some(), "{} has no unit", v.name);
            }
        }
        if let Some(start) = v.start() {
            assert!(v.check_value(start).is_ok(), "{}'s start value {start} is out of its own range", v.name);
        }
    }
    for required in ["controller", "Kp", "Kd", "D_mc[1]", "D_mc[3]", "G[1]", "G[3]", "W", "K_b[1]", "D_b[3]", "A_x", "A_y", "T_traj", "reference_source", "dt", "x_d", "y_d", "vx_d", "vy_d", "ax_d", "ay_d", "F_base_x", "F_base_y", "M_base_z", "q_b[1]", "q_m[3]", "qd_b[1]", "qd_m[3]", "x_E", "y_E", "x_ref", "y_ref", "tracking_error", "F_ext[1]", "F_ext[3]", "base_energy", "base_energy_integral", "tau[1]", "tau[3]", "redundancy_health"] {
        assert!(names.contains(required), "missing variable {required}");
    }
}

#[test]
fn model_structure_lists_every_output_in_order() {
    let xml = model_description_xml();
    let outputs: Vec<usize> = variables().iter().enumerate().filter(|(_, v)| v.causality == Causality::Output).map(|(i, _)| i + 1).collect();
    let section = |tag: &str| {
        let start = xml.find(&format!("<{tag}>")).unwrap();
        let end = xml.find(&format!("</{tag}>")).unwrap();
        xml[start..end].matches("index=\"").count()
    };
    assert_eq!(section("Outputs"), outputs.len());
    assert_eq!(section("InitialUnknowns"), outputs.len());
    let body = &xml[xml.find("<Outputs>").unwrap()..];
    let mut last = 0;
    for chunk in body.split("index=\"").skip(1).take(outputs.len()) {
        let index: usize = chunk[..chunk.find('"').unwrap()].parse().unwrap();
        assert!(index > last, "indices must ascend");
        assert!(outputs.contains(&index));
        last = index;
    }
}
