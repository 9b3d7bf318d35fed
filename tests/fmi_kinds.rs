//! The generic FMI layer over every kind and arm size, through the C signatures: the kind
//! and arm read from resources/ and checked against the GUID, the fallback without
//! resources, resource URIs, one state machine and one get/set for all kinds, saved states
//! per kind, and the controller kind against the closed loop (two paths to one torque).

use std::ffi::c_char;
use std::ptr::null_mut;
use std::sync::Arc;

use fbrms::fmi::exports::*;
use fbrms::multibody::planar;
use fbrms::fmi::ffi::Fmi2FmuState;
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::resources::{directory_of, RESOURCE_FILE};
use fbrms::sim::station::StationParams;
use fbrms::sim::scenario;
use fbrms::{Law, RunParams};

#[path = "common/fmu.rs"]
mod fmu;
use fmu::state_names;
use fmu::{resources, Fmu, ERROR, OK};

const FOUR_LINKS: &str = include_str!("../examples/params/four_links.json");

fn four_links() -> RunParams {
    RunParams::from_json(FOUR_LINKS).unwrap()
}

fn other(kind: Kind) -> Kind {
    Kind::ALL.into_iter().find(|k| *k != kind).unwrap()
}

/// Parameters that give `kind` another interface than the default: the 4-link arm, or for
/// the station (which knows no arm) a heavier module.
fn not_default(kind: Kind) -> RunParams {
    let mut params = four_links();
    if !kind.has_arm() {
        params.station = Some(StationParams { inertia: [5000.0, 5000.0, 3.0e4], ..StationParams::default() });
    }
    params
}

/// A real parameter of each kind and its default value.
fn parameter_of(kind: Kind) -> (&'static str, f64) {
    match kind {
        Kind::Station => ("M_station[1]", 4000.0),
        _ => ("m_base", 490.35),
    }
}

#[test]
fn each_kind_is_served_from_its_resources_and_only_under_its_guid() {
    for (label, params) in [("default", RunParams::default()), ("four", four_links())] {
        for kind in Kind::ALL {
            let location = resources(&format!("{label}-{}", kind.name()), kind, &params);
            let interface = Interface::new(kind, &params).unwrap();
            let f = Fmu::instantiate(&interface, &location, false);
            assert_eq!(f.interface.kind, kind);
            assert_eq!(f.interface.links(), params.system.arm_links());
            // Another kind's GUID, or the default arm's GUID with these resources, is refused.
            let wrong = Interface::new(other(kind), &params).unwrap();
            let refusal = Fmu::try_instantiate(wrong.guid(), Some(&location), false).err().expect("another kind's GUID is refused");
            assert!(refusal.contains("does not match") && refusal.contains(kind.model_identifier()), "{refusal}");
            if label == "four" && kind.has_arm() {
                let refusal = Fmu::try_instantiate(Interface::default_of(kind).guid(), Some(&location), false).err().expect("the 3-link GUID is refused for a 4-link FMU");
                assert!(refusal.contains("4 links"), "{refusal}");
            } else if label == "four" {
                // The station knows no arm: the 4-link file describes the default station.
                assert_eq!(interface.guid(), Interface::default_of(kind).guid());
            }
        }
    }
}

#[test]
fn without_readable_resources_the_default_of_the_given_guid_is_served() {
    for kind in Kind::ALL {
        let guid = Interface::default_of(kind).guid().to_string();
        for location in [None, Some("file:///no/such/directory"), Some("http://example.com/resources"), Some("relative/path")] {
            let f = Fmu::try_instantiate(&guid, location, false).unwrap_or_else(|m| panic!("{kind:?} at {location:?}: {m}"));
            assert!(Arc::ptr_eq(&f.interface, &Interface::default_of(kind)));
            f.start(&[], &[], 1.0).run(0.0, 0.01, 1e-3);
        }
        // A non-default GUID has nothing to fall back on.
        let four = Interface::new(kind, &not_default(kind)).unwrap();
        let refusal = Fmu::try_instantiate(four.guid(), Some("file:///no/such/directory"), false).err().expect("refused");
        assert!(refusal.contains("cannot read") && refusal.contains("none of the default"), "{refusal}");
        let refusal = Fmu::try_instantiate(four.guid(), None, false).err().expect("refused");
        assert!(refusal.contains("no resource location"), "{refusal}");
    }
}

#[test]
fn broken_resources_are_refused_with_the_reason() {
    let guid = Interface::default_of(Kind::ClosedLoop).guid().to_string();
    let location = resources("broken", Kind::ClosedLoop, &RunParams::default());
    let file = directory_of(&location).unwrap().join(RESOURCE_FILE);
    let good = std::fs::read_to_string(&file).unwrap();
    let cases = [
        ("not json".to_string(), "not valid"),
        (good.replace("\"format\": 1", "\"format\": 2"), "format 2"),
        (good.replace("\"closed_loop\"", "\"observer\""), "not valid"),
        (good.replace("\"mass\": 490.35", "\"mass\": -1.0"), "must be positive"),
    ];
    for (text, reason) in cases {
        std::fs::write(&file, &text).unwrap();
        let refusal = Fmu::try_instantiate(&guid, Some(&location), false).err().unwrap_or_else(|| panic!("accepted: {text}"));
        assert!(refusal.contains(reason), "{reason}: {refusal}");
    }
    // A file too large to be a resources file is not read (nor held in memory).
    std::fs::write(&file, vec![b' '; 2 << 20]).unwrap();
    let four = Interface::new(Kind::ClosedLoop, &four_links()).unwrap();
    let refusal = Fmu::try_instantiate(four.guid(), Some(&location), false).err().expect("refused");
    assert!(refusal.contains("larger than"), "{refusal}");
}

#[test]
fn resource_locations_are_decoded_as_file_uris() {
    let p = |s: &str| directory_of(s).map(|p| p.to_string_lossy().into_owned());
    assert_eq!(p("file:///tmp/x/resources").as_deref(), Some("/tmp/x/resources"));
    assert_eq!(p("file:///tmp/x/resources/").as_deref(), Some("/tmp/x/resources/"));
    assert_eq!(p("file://localhost/tmp/x").as_deref(), Some("/tmp/x"));
    assert_eq!(p("file:/tmp/x").as_deref(), Some("/tmp/x"));
    assert_eq!(p("/tmp/x").as_deref(), Some("/tmp/x"));
    assert_eq!(p("file:///tmp/a%20b/%C3%A9t%c3%a9").as_deref(), Some("/tmp/a b/été"));
    for bad in ["file://server/share", "http://x/y", "file:///tmp/%zz", "file:///tmp/%4", "file:///tmp/%00x", "relative", "file:relative", ""] {
        assert_eq!(p(bad), None, "{bad}");
    }
    // End to end: a percent-encoded directory name with a space, with and without the slash.
    let location = resources("with space é", Kind::Controller, &four_links());
    let dir = location.strip_prefix("file://").unwrap();
    let encoded: String = dir.bytes().map(|b| if b.is_ascii_alphanumeric() || b"/-_.".contains(&b) { (b as char).to_string() } else { format!("%{b:02X}") }).collect();
    let interface = Interface::new(Kind::Controller, &four_links()).unwrap();
    for uri in [format!("file://{encoded}"), format!("file://{encoded}/")] {
        assert!(uri.contains("%20"));
        Fmu::instantiate(&interface, &uri, false);
    }
}

#[test]
fn the_interface_is_built_once_per_resources_file() {
    let location = resources("cached", Kind::Controller, &four_links());
    let bytes = std::fs::read(directory_of(&location).unwrap().join(RESOURCE_FILE)).unwrap();
    let a = Interface::from_resource_bytes(&bytes).unwrap();
    let interface = Interface::new(Kind::Controller, &four_links()).unwrap();
    let instances: Vec<Fmu> = (0..50).map(|_| Fmu::instantiate(&interface, &location, false)).collect();
    assert!(instances.iter().all(|f| Arc::ptr_eq(&f.interface, &a)), "every instance shares the cached table");
}

/// An output of each kind that moves from the first steps on, and the input that moves it.
fn moving_output(kind: Kind) -> (&'static str, Option<(&'static str, f64)>) {
    match kind {
        Kind::ClosedLoop => ("q_b[1]", None),
        Kind::Controller => ("tau[1]", None),
        Kind::Plant => ("qd_m[1]", Some(("tau[1]", 50.0))),
        Kind::Station => ("mount_vx", Some(("mount_force_x", 500.0))),
    }
}

#[test]
fn one_state_machine_serves_every_kind() {
    for kind in Kind::ALL {
        let f = Fmu::default_of(kind, true);
        let c = f.c;
        let (out, drive) = moving_output(kind);
        // Instantiated.
        assert_eq!(fmi2ExitInitializationMode(c), ERROR);
        assert_eq!(f.step(0.0, 1e-3), ERROR);
        assert_eq!(fmi2Terminate(c), ERROR);
        assert_eq!(f.try_get_real(out).0, ERROR);
        assert!(f.last_message().contains("not allowed in state instantiated"), "{}", f.last_message());
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 1.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        // Initialization mode: outputs readable, not settable.
        assert!(f.real(out).is_finite());
        assert_eq!(f.try_set_real(out, 1.0), ERROR);
        assert_eq!(f.step(0.0, 1e-3), ERROR);
        assert_eq!(fmi2ExitInitializationMode(c), OK);
        // Step complete: parameters frozen, inputs settable.
        let (parameter, _) = parameter_of(kind);
        assert_eq!(f.try_set_real(parameter, 500.0), ERROR);
        assert!(f.last_message().contains("fixed parameter"));
        let input = f.interface.variables.iter().find(|v| v.causality == fbrms::fmi::variables::Causality::Input).unwrap().name.clone();
        let start = f.real(&input);
        assert_eq!(f.try_set_real(&input, start), OK);
        assert_eq!(f.step(0.5, 1e-3), ERROR, "wrong communication point");
        assert_eq!(f.step(0.0, 2.0), ERROR, "past the stop time");
        if let Some((input, value)) = drive {
            f.set_reals(&[(input, value)]);
        }
        let before = f.real(out);
        f.run(0.0, 0.05, 1e-3);
        assert_ne!(f.real(out), before, "{kind:?}: {out} moves");
        assert_eq!(fmi2Terminate(c), OK);
        assert_eq!(f.step(0.05, 1e-3), ERROR);
        assert!(f.real(out).is_finite(), "outputs stay readable after termination");
        assert_eq!(fmi2Reset(c), OK);
        assert_eq!(f.step(0.0, 1e-3), ERROR, "reset goes back to instantiated");
        assert_eq!(f.try_get_real(parameter).0, ERROR);
    }
}

#[test]
fn get_and_set_check_types_references_and_values_for_every_kind() {
    for kind in Kind::ALL {
        let f = Fmu::default_of(kind, false).start(&[], &[], 1.0);
        let c = f.c;
        let mass = f.vr(parameter_of(kind).0);
        let mut law = -1;
        unsafe {
            let mut v = 0.0;
            if matches!(kind, Kind::ClosedLoop | Kind::Controller) {
                let controller = f.vr("controller");
                assert_eq!(fmi2GetInteger(c, &controller, 1, &mut law), OK);
                assert_eq!(law, Law::Lqr.code());
                assert_eq!(fmi2GetReal(c, &controller, 1, &mut v), ERROR, "an enumeration is not Real");
            }
            assert_eq!(fmi2GetInteger(c, &mass, 1, &mut law), ERROR, "a Real is not an Integer");
            let beyond = f.interface.variables.len() as u32;
            assert_eq!(fmi2GetReal(c, &beyond, 1, &mut v), ERROR);
            assert!(f.last_message().contains(&beyond.to_string()));
        }
        let inputs: Vec<String> = f.interface.variables.iter().filter(|v| v.causality == fbrms::fmi::variables::Causality::Input).map(|v| v.name.clone()).take(2).collect();
        let vrs = [f.vr(&inputs[0]), f.vr(&inputs[1])];
        let before = [f.real(&inputs[0]), f.real(&inputs[1])];
        assert_eq!(unsafe { fmi2SetReal(c, vrs.as_ptr(), 2, [before[0] + 1e-3, f64::NAN].as_ptr()) }, ERROR, "all or nothing");
        assert_eq!([f.real(&inputs[0]), f.real(&inputs[1])], before);
        assert_eq!(f.try_set_real(&inputs[0], before[0] + 1e-3), OK);
        assert_eq!(f.real(&inputs[0]), before[0] + 1e-3);
    }
}

fn restore(f: &Fmu, s: Fmi2FmuState) -> i32 {
    unsafe { fmi2SetFMUstate(f.c, s) }
}

#[test]
fn saved_states_continue_bitwise_and_stay_with_their_kind() {
    let outputs = |kind: Kind| -> Vec<String> { Interface::default_of(kind).variables.iter().filter(|v| v.causality == fbrms::fmi::variables::Causality::Output).map(|v| v.name.clone()).collect() };
    for kind in Kind::ALL {
        let names = outputs(kind);
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let drive: Vec<(&str, f64)> = moving_output(kind).1.into_iter().collect();
        let f = Fmu::default_of(kind, false).start(&drive, &[], 5.0);
        f.run(0.0, 0.2, 1e-3);
        let mut saved = f.get_state();
        f.run(0.2, 0.3, 1e-3);
        let first = f.bits(&names);
        assert_eq!(restore(&f, saved), OK);
        f.run(0.2, 0.3, 1e-3);
        assert_eq!(f.bits(&names), first, "{kind:?}: the continuation after a restore is bitwise the same");
        // Serialized into another instance of the same FMU with other parameters.
        let blob = f.serialize(saved);
        let (parameter, default) = parameter_of(kind);
        let g = Fmu::default_of(kind, false).start(&[(parameter, 500.0)], &[], 5.0);
        let mut restored: Fmi2FmuState = null_mut();
        assert_eq!(unsafe { fmi2DeSerializeFMUstate(g.c, blob.as_ptr(), blob.len(), &mut restored) }, OK, "{}", g.last_message());
        assert_eq!(restore(&g, restored), OK);
        assert_eq!(g.real(parameter), default, "the parameters travel with the state");
        g.run(0.2, 0.3, 1e-3);
        assert_eq!(g.bits(&names), first, "{kind:?}: another instance continues bitwise the same");
        // Another kind's instance refuses both the blob and the live state.
        let h = Fmu::default_of(other(kind), false).start(&[], &[], 5.0);
        let mut foreign: Fmi2FmuState = null_mut();
        assert_eq!(unsafe { fmi2DeSerializeFMUstate(h.c, blob.as_ptr(), blob.len(), &mut foreign) }, ERROR);
        assert!(h.last_message().contains("GUID"), "{}", h.last_message());
        assert!(foreign.is_null());
        assert_eq!(restore(&h, saved), ERROR);
        assert!(h.last_message().contains("belongs to another FMU"), "{}", h.last_message());
        // An instance of the same kind with another interface (a 4-link arm, another
        // station) refuses the blob.
        let four = Interface::new(kind, &not_default(kind)).unwrap();
        let k = Fmu::instantiate(&four, &resources(&format!("saved-{}", kind.name()), kind, &not_default(kind)), false).start(&[], &[], 5.0);
        assert_eq!(unsafe { fmi2DeSerializeFMUstate(k.c, blob.as_ptr(), blob.len(), &mut foreign) }, ERROR);
        let junk = vec![7 as c_char; blob.len()];
        assert_eq!(unsafe { fmi2DeSerializeFMUstate(g.c, junk.as_ptr(), junk.len(), &mut foreign) }, ERROR);
        unsafe {
            assert_eq!(fmi2FreeFMUstate(g.c, &mut restored), OK);
            assert_eq!(fmi2FreeFMUstate(f.c, &mut saved), OK);
        }
    }
}

/// Runs the closed loop and, beside it, the controller fed the closed loop's state at each
/// communication point: the controller's torque over each step must be the one the closed
/// loop holds over it (computed at the step's start), and so must the diagnostics.
fn controller_matches_closed_loop(params: &RunParams, label: &str, law: Law, seconds: f64) {
    let location = |kind: Kind| resources(&format!("{label}-{}-{}", law.name(), kind.name()), kind, params);
    let closed = Fmu::instantiate(&Interface::new(Kind::ClosedLoop, params).unwrap(), &location(Kind::ClosedLoop), false).start(&[], &[("controller", law.code())], seconds);
    let controller = Fmu::instantiate(&Interface::new(Kind::Controller, params).unwrap(), &location(Kind::Controller), false).start(&[], &[("controller", law.code())], seconds);
    let n = params.system.arm_links();
    let states = state_names(n);
    let torques: Vec<String> = (1..=n).map(|i| format!("tau[{i}]")).collect();
    let h = 1e-3;
    let mut worst: f64 = 0.0;
    for k in 0..(seconds / h).round() as u64 {
        let t = k as f64 * h;
        for name in &states {
            assert_eq!(controller.try_set_real(name, closed.real(name)), OK);
        }
        assert_eq!(controller.step(t, (k + 1) as f64 * h - t), OK, "{}", controller.last_message());
        for name in torques.iter().map(String::as_str).chain(["tracking_error", "x_ref", "y_ref", "redundancy_health"]) {
            let (a, b) = (controller.real(name), closed.real(name));
            worst = worst.max((a - b).abs() / b.abs().max(1e-300));
        }
        assert_eq!(closed.step(t, (k + 1) as f64 * h - t), OK);
    }
    assert!(worst <= 1e-12, "{label} {law}: largest relative difference {worst:e}");
}

#[test]
fn the_controller_computes_the_closed_loops_torques() {
    for law in Law::ALL {
        controller_matches_closed_loop(&RunParams::default(), "three", law, 2.0);
    }
    for law in [Law::Mbdf, Law::Lqr] {
        controller_matches_closed_loop(&four_links(), "four", law, 1.0);
    }
}

#[test]
fn the_controller_holds_its_output_over_a_step_and_follows_its_inputs_at_initialization() {
    let f = Fmu::default_of(Kind::Controller, false);
    assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi2EnterInitializationMode(f.c), OK);
    let at_rest = f.real("tau[1]");
    // Initial unknowns depend on the inputs set in initialization mode.
    f.set_reals(&[("q_b[1]", 0.01)]);
    let deflected = f.real("tau[1]");
    assert_ne!(deflected, at_rest);
    assert_eq!(fmi2ExitInitializationMode(f.c), OK);
    assert_eq!(f.real("tau[1]"), deflected);
    // In step mode an input set at a communication point reaches the output only after the next step.
    assert_eq!(f.step(0.0, 1e-3), OK);
    let held = f.real("tau[1]");
    f.set_reals(&[("qd_b[1]", 0.05)]);
    assert_eq!(f.real("tau[1]"), held, "sampled-data: no feedthrough");
    assert_eq!(f.step(1e-3, 1e-3), OK);
    assert_ne!(f.real("tau[1]"), held);
    // The controller's own model is a parameter set: a wrong K_b changes the torque for one state.
    let g = Fmu::default_of(Kind::Controller, false).start(&[("K_b[1]", 1.2 * 1748.0), ("q_b[1]", 0.01)], &[], 1.0);
    assert_ne!(g.real("tau[1]"), deflected, "model mismatch changes the law");
}

#[test]
fn the_four_link_closed_loop_from_a_parameter_file_is_the_native_run() {
    let params = four_links();
    let interface = Interface::new(Kind::ClosedLoop, &params).unwrap();
    assert_eq!(interface.by_name("relative_rank_cutoff").unwrap().start, Some(0.2), "the file's cut-off is the start value");
    let f = Fmu::instantiate(&interface, &resources("four-native", Kind::ClosedLoop, &params), false).start(&[], &[("controller", Law::Bedp.code())], 1.0);
    f.run(0.0, 1.0, 1e-3);
    let run = RunParams { duration: 1.0, ..params.clone() };
    let mut sim = scenario::tracking::<planar::Model<4>, 3, 2, 4>(&run, Law::Bedp, scenario::sim_config(&run)).unwrap();
    sim.run_until(1.0, |_| {}).unwrap();
    for (i, name) in ["q_m[1]", "q_m[2]", "q_m[3]", "q_m[4]"].iter().enumerate() {
        assert_eq!(f.real(name), sim.state().q.arm[i], "{name}");
    }
    assert_eq!(f.real("q_b[2]"), sim.state().q.base.y);
    assert_eq!(f.real("tau[4]"), sim.snapshot().control.tau[3]);
    // Without the cut-off the exact laws refuse at once, as natively.
    let g = Fmu::instantiate(&interface, &resources("four-exact", Kind::ClosedLoop, &params), false);
    assert_eq!(fmi2EnterInitializationMode(g.c), OK);
    g.set_reals(&[("relative_rank_cutoff", 0.0)]);
    assert_eq!(fmi2ExitInitializationMode(g.c), ERROR);
    assert!(g.last_message().contains("redundancy resolution singular"), "{}", g.last_message());
}
