//! The laws' registry is the one source of every front end's list of laws: the FMU's
//! enumeration, the C header's constants and bad-law message, the CLI's `--law` values and
//! the parameter file's gains, checked here against the registry (not against a copy of it).

#[path = "common/cli.rs"]
mod cli;

use std::collections::HashSet;

use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::{GainParams, Law};

#[test]
fn codes_are_positions_and_names_round_trip() {
    let mut names = HashSet::new();
    for (i, law) in Law::ALL.iter().enumerate() {
        let info = law.info();
        assert_eq!(info.code, i as i32);
        assert_eq!(Law::from_code(info.code), Some(*law));
        assert_eq!(Law::from_name(info.name), Some(*law));
        assert_eq!(Law::from_name(&info.name.to_uppercase()), Some(*law));
        assert_eq!(serde_json::to_string(law).unwrap(), format!("\"{}\"", info.name), "files name laws as the registry does");
        assert!(names.insert(info.name));
        assert!(!info.description.is_empty() && !info.label.is_empty());
    }
    assert_eq!(Law::from_code(Law::ALL.len() as i32), None);
    assert_eq!(Law::from_code(-1), None);
    assert_eq!(Law::Coupled.info().table_label(), "COUPLED (beyond the paper)");
    assert_eq!(Law::Lqr.info().table_label(), "LQR");
}

#[test]
fn every_gain_a_law_names_is_a_parameter_file_key() {
    let keys: HashSet<String> = serde_json::to_value(GainParams::default()).unwrap().as_object().unwrap().keys().cloned().collect();
    let mut read: HashSet<&str> = ["kp", "kd", "joint_damping"].into_iter().collect();
    for law in Law::ALL {
        for gain in law.info().gains {
            assert!(keys.contains(*gain), "{law} names the gain {gain}, which GainParams does not have");
            read.insert(gain);
        }
    }
    for key in &keys {
        assert!(read.contains(key.as_str()), "no law reads the gain {key}");
    }
}

#[test]
fn the_fmus_enumerate_the_registry() {
    for kind in [Kind::ClosedLoop, Kind::Controller] {
        let interface = Interface::default_of(kind);
        let xml = interface.model_description_xml();
        let start = xml.find("<SimpleType name=\"Law\"").unwrap_or_else(|| panic!("{kind:?} has no Law type"));
        let block = &xml[start..start + xml[start..].find("</SimpleType>").unwrap()];
        for law in Law::ALL {
            let info = law.info();
            let item = format!("<Item name=\"{}\" value=\"{}\" description=\"{}\"/>", info.name, info.code, info.description);
            assert!(block.contains(&item), "{kind:?} lacks {item}");
        }
        assert_eq!(block.matches("<Item name=").count(), Law::ALL.len(), "{kind:?}: one item per law");
    }
}

#[test]
fn the_c_header_has_one_constant_per_law_and_the_bad_law_message_names_them() {
    let header = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/include/fbrms.h")).unwrap();
    for law in Law::ALL {
        let define = format!("#define FBRMS_LAW_{} {}", law.name().to_uppercase(), law.code());
        assert!(header.contains(&define), "include/fbrms.h lacks `{define}`");
    }
    assert_eq!(header.matches("#define FBRMS_LAW_").count(), Law::ALL.len());
    let gains = unsafe {
        let mut g = std::mem::MaybeUninit::new(fbrms::capi::FbrmsGains::sized());
        fbrms::capi::fbrms_gains_default(g.as_mut_ptr());
        g.assume_init()
    };
    let mut model = std::ptr::null_mut();
    assert_eq!(unsafe { fbrms::capi::fbrms_model_new_default(&mut model) }, fbrms::capi::FbrmsStatus::Ok);
    let mut ctrl = std::ptr::null_mut();
    assert_eq!(unsafe { fbrms::capi::fbrms_controller_new(model, 99, &gains, &mut ctrl) }, fbrms::capi::FbrmsStatus::BadLaw);
    let message = unsafe { std::ffi::CStr::from_ptr(fbrms::capi::fbrms_last_error_message()) }.to_string_lossy().into_owned();
    for law in Law::ALL {
        assert!(message.contains(&format!("FBRMS_LAW_{} ({})", law.name().to_uppercase(), law.code())), "{message}");
    }
    unsafe { fbrms::capi::fbrms_model_free(model) };
}

#[test]
fn the_cli_offers_every_law_with_its_description() {
    let o = cli::fbrms(&["simulate", "--help"]);
    let help = cli::stdout(&o);
    for law in Law::ALL {
        assert!(help.contains(law.name()) && help.contains(law.info().description), "simulate --help lacks {law}: {help}");
    }
    let o = cli::fbrms(&["simulate", "--law", "nonsense"]);
    let err = cli::stderr(&o);
    for law in Law::ALL {
        assert!(err.contains(law.name()), "the refusal does not offer {law}: {err}");
    }
}
