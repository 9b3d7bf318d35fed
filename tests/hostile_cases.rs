//! The hostile inputs of issue 9, each refused with a clear message (one line, numbers in
//! compact form, under 200 characters) before any work is done: through the CLI, the Rust
//! API, the C ABI and the FMU. `cargo test --release --test hostile_cases -- --nocapture`
//! prints every message.

use std::ffi::CString;
use std::ptr::{null, null_mut};

use fbrms::capi::*;
use fbrms::fmi::exports::*;
use fbrms::fmi::kind::Kind;
use fbrms::{Error, RunParams, SystemParams};

#[path = "common/cli.rs"]
mod cli;
#[path = "common/fmu.rs"]
mod fmu;
use cli::{fbrms, scratch, stderr};

/// A message the way users get it: one line, short, no long digit runs.
fn assert_clear(message: &str) {
    println!("  {message}");
    assert!(!message.is_empty(), "empty message");
    assert!(!message.contains('\n'), "more than one line: {message}");
    assert!(message.chars().count() < 200, "{} characters: {message}", message.chars().count());
    let longest_digits = message.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap_or(0);
    assert!(longest_digits <= 12, "a number printed in full: {message}");
}

fn cli_error(case: &str, json: &str, extra: &[&str]) -> String {
    let dir = scratch("hostile_cases", case);
    let params = dir.join("params.json");
    std::fs::write(&params, json).unwrap();
    let out = dir.join("out");
    let mut args = vec!["simulate", "--law", "lqr", "--params", params.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = fbrms(&args);
    assert_eq!(o.status.code(), Some(1), "{case}: accepted");
    assert!(!out.join("metrics.json").exists(), "{case}: wrote results");
    let err = stderr(&o).trim_end().to_string();
    // The CLI adds the file name; the library's part is what must be clear.
    let message = err.rsplit_once("params.json: ").map_or(err.clone(), |(_, m)| m.to_string());
    println!("{case}:");
    assert_clear(&message);
    message
}

#[test]
fn long_durations_are_refused_before_the_run_instead_of_hanging() {
    let m = cli_error("duration_1e9", r#"{"duration": 1e9}"#, &[]);
    assert!(m.contains("exceeds the limit of 1e+09"), "{m}");
    let m = cli_error("duration_1e308", r#"{"duration": 1e308}"#, &[]);
    assert!(m.contains("duration") && m.contains("1e+308"), "{m}");
    // Through the Rust API too.
    assert!(matches!(RunParams::from_json(r#"{"duration": 1e9}"#), Err(Error::LimitExceeded { .. })));
}

#[test]
fn recordings_past_the_row_limit_are_refused_instead_of_aborting() {
    let m = cli_error("output_interval_1e-9", "{}", &["--duration", "100", "--output-interval", "1e-9"]);
    assert!(m.contains("recorded rows") && m.contains("exceeds the limit of 1e+06"), "{m}");
    // A long run at a coarse step: few steps, but 1e8 rows at 10 ms.
    let m = cli_error("coarse_dt_long_run", r#"{"duration": 1e6, "dt": 100}"#, &[]);
    assert!(m.contains("recorded rows"), "{m}");
}

#[test]
fn absurd_finite_parameters_are_refused_naming_the_range() {
    for (case, json, named) in [
        ("length_1e308", r#"{"system": {"links": [{"mass": 55.67, "inertia": 49.52, "length": 1e308, "com": 1.04}, {"mass": 1, "inertia": 1, "length": 2, "com": 1}, {"mass": 1, "inertia": 1, "length": 1, "com": 0.5}]}}"#, "links[0].length"),
        ("mass_1e308", r#"{"system": {"base": {"mass": 1e308, "inertia": 87.56, "length": 1.006, "com": 0.7}}}"#, "base.mass"),
        ("angle_1e308", r#"{"initial_arm_angles": [1e308, 0.7, -1.0]}"#, "initial_arm_angles[0]"),
        ("kp_1e308", r#"{"gains": {"kp": 1e308}}"#, "kp"),
        ("mass_ratio", r#"{"system": {"base": {"mass": 1e9, "inertia": 1e12, "length": 1.006, "com": 0.7}, "links": [{"mass": 1e-6, "inertia": 1e-12, "length": 2.08, "com": 1.04}, {"mass": 1e-6, "inertia": 1e-12, "length": 2.08, "com": 0.78}, {"mass": 1e-6, "inertia": 1e-12, "length": 0.862, "com": 0.475}]}}"#, "system"),
    ] {
        let m = cli_error(case, json, &[]);
        assert!(m.contains(named), "{case}: {m}");
    }
}

#[test]
fn arrays_where_objects_are_meant_and_unknown_fields_are_refused_with_their_path() {
    for (case, json, named) in [
        ("top_level_array", "[]", "the top level must be an object, got an array"),
        ("system_array", r#"{"system": [{"mass": 1, "inertia": 1, "length": 1, "com": 0.5}, []]}"#, "`system` must be an object, got an array"),
        ("link_array", r#"{"system": {"links": [[55.67, 49.52, 2.08, 1.04], {}, {}]}}"#, "`system.links[0]` must be an object"),
        ("unknown_deep", r#"{"system": {"links": [{}, {"mas": 3}, {}]}}"#, "`system.links[1]` has unknown field `mas`"),
        ("unknown_gain", r#"{"gains": {"kp": 1, "k_p": 2}}"#, "`gains` has unknown field `k_p`"),
        ("number_as_string", r#"{"trajectory": {"period": "40"}}"#, "`trajectory.period` must be a number, got a string"),
        ("duplicate", r#"{"dt": 0.001, "dt": 0.002}"#, "duplicate field `dt`"),
        ("optional_part_array", r#"{"controller_system": []}"#, "`controller_system` must be an object, got an array"),
        ("optional_part_unknown", r#"{"controller_system": {"base": {"mas": 1}}}"#, "`controller_system.base` has unknown field `mas`"),
    ] {
        let m = cli_error(case, json, &[]);
        assert!(m.contains(named), "{case}: {m}");
    }
    // The C ABI's JSON string goes through the same parser.
    for json in ["[]", r#"{"links": [[1, 1, 1, 0.5], [1, 1, 1, 0.5]]}"#, r#"{"base": {"mass": 1, "weight": 2}}"#] {
        let text = CString::new(json).unwrap();
        let mut model = null_mut();
        assert_eq!(unsafe { fbrms_model_new_from_json(text.as_ptr(), &mut model) }, FbrmsStatus::Json, "{json}");
        assert!(model.is_null());
        assert_clear(&last_message());
    }
}

fn last_message() -> String {
    unsafe { std::ffi::CStr::from_ptr(fbrms_last_error_message()) }.to_string_lossy().into_owned()
}

#[test]
fn c_abi_results_that_overflow_are_a_status_never_ok_with_nan() {
    let mut model = null_mut();
    assert_eq!(unsafe { fbrms_model_new_default(&mut model) }, FbrmsStatus::Ok);
    let q = [0.0, 0.0, 0.0, -0.344, 0.785, -1.049];
    let zero = [0.0; 6];
    let (mut h, mut c, mut qdd) = ([7.0; 36], [7.0; 6], [7.0; 6]);
    unsafe {
        // A base moved 1e308 m gives a finite mass matrix (it depends on differences of
        // positions only): an answer, not an error.
        let far = [1e308, -1e308, 0.3, -0.344, 0.785, -1.049];
        assert_eq!(fbrms_model_mass_matrix(model, far.as_ptr(), h.as_mut_ptr()), FbrmsStatus::Ok);
        assert!(h.iter().all(|v| v.is_finite()));
        // Joint angles of 1e308 add up to an infinite absolute angle: a status, nothing written.
        let spun = [0.0, 0.0, 1e308, 1e308, 1e308, 1e308];
        h = [7.0; 36];
        assert_eq!(fbrms_model_mass_matrix(model, spun.as_ptr(), h.as_mut_ptr()), FbrmsStatus::NonFinite);
        assert_eq!(h, [7.0; 36], "nothing written");
        println!("mass matrix at angles of 1e308:");
        assert_clear(&last_message());
        // Rates of 1e200 make the velocity terms overflow: a status, nothing written.
        let fast = [0.0, 0.0, 0.0, 1e200, 1e200, 1e200];
        assert_eq!(fbrms_model_bias_forces(model, q.as_ptr(), fast.as_ptr(), c.as_mut_ptr()), FbrmsStatus::NonFinite);
        assert_eq!(c, [7.0; 6], "nothing written");
        println!("bias forces at qd = 1e200:");
        assert_clear(&last_message());
        assert!(last_message().contains("`c`"));
        assert_eq!(fbrms_model_forward_dynamics(model, q.as_ptr(), fast.as_ptr(), zero.as_ptr(), null(), qdd.as_mut_ptr()), FbrmsStatus::NonFinite);
        let tau = [1e308, -1e308, 1e308];
        assert_eq!(fbrms_model_forward_dynamics(model, q.as_ptr(), zero.as_ptr(), tau.as_ptr(), null(), qdd.as_mut_ptr()), FbrmsStatus::NonFinite);
        println!("forward dynamics at tau = 1e308:");
        assert_clear(&last_message());
        assert_eq!(qdd, [7.0; 6], "nothing written");
        let mut energy = 7.0;
        assert_eq!(fbrms_model_base_energy(model, q.as_ptr(), [0.0, 0.0, 0.0, 0.0, 0.0, 0.0].as_ptr(), &mut energy), FbrmsStatus::Ok);
        assert_eq!(fbrms_model_base_energy(model, [1e200, 0.0, 0.0, 0.0, 0.0, 0.0].as_ptr(), zero.as_ptr(), &mut energy), FbrmsStatus::NonFinite);
        // A model of absurd numbers is refused at creation.
        let json = CString::new(r#"{"base": {"mass": 1e308, "inertia": 1, "length": 1, "com": 0.5}}"#).unwrap();
        let mut bad = null_mut();
        assert_eq!(fbrms_model_new_from_json(json.as_ptr(), &mut bad), FbrmsStatus::InvalidParameter);
        println!("model with a base of 1e308 kg:");
        assert_clear(&last_message());
        // More steps in one call than the limit: refused before the first step.
        let mut gains = std::mem::MaybeUninit::new(FbrmsGains::sized());
        assert_eq!(fbrms_gains_default(gains.as_mut_ptr()), FbrmsStatus::Ok);
        let mut sim = null_mut();
        assert_eq!(fbrms_sim_new(model, FBRMS_LAW_NONE, gains.as_ptr(), 1e-3, &mut sim), FbrmsStatus::Ok);
        assert_eq!(fbrms_sim_step(sim, u64::MAX), FbrmsStatus::LimitExceeded);
        println!("fbrms_sim_step(u64::MAX):");
        assert_clear(&last_message());
        let mut t = 1.0;
        assert_eq!(fbrms_sim_time(sim, &mut t), FbrmsStatus::Ok);
        assert_eq!(t, 0.0);
        fbrms_sim_free(sim);
        // A freed handle is refused, not dereferenced; so is a handle of another type.
        assert_eq!(fbrms_sim_time(sim, &mut t), FbrmsStatus::InvalidHandle);
        println!("a freed simulation:");
        assert_clear(&last_message());
        assert_eq!(fbrms_model_mass_matrix(sim.cast(), q.as_ptr(), h.as_mut_ptr()), FbrmsStatus::InvalidHandle);
        fbrms_sim_free(sim); // twice: refused, recorded, harmless
        assert!(last_message().contains("not a live FbrmsSim"), "{}", last_message());
        fbrms_model_free(model);
    }
}

#[test]
fn messages_print_numbers_compactly() {
    let p = SystemParams { base_stiffness: [1748.0, -1e308, 1.0], ..SystemParams::default() };
    let m = p.validate().unwrap_err().to_string();
    assert_clear(&m);
    assert!(m.contains("-1e+308"), "{m}");
}

#[test]
fn the_fmu_refuses_absurd_values_and_huge_steps_with_a_logged_reason() {
    let f = fmu::Fmu::default_of(Kind::ClosedLoop, false);
    let c = f.c;
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmu::OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmu::OK);
        let mass = f.vr("m_base");
        let huge = 1e308;
        assert_eq!(fmi2SetReal(c, &mass, 1, &huge), fmu::OK, "in the declared range of the variable");
        assert_eq!(fmi2ExitInitializationMode(c), fmu::ERROR);
        println!("FMU with m_base = 1e308:");
        assert_clear(&f.last_message());
        let normal = 490.35;
        assert_eq!(fmi2SetReal(c, &mass, 1, &normal), fmu::OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmu::OK);
        // No stop time was set: a 1e300 s communication step would be 1e303 RK4 steps.
        assert_eq!(fmi2DoStep(c, 0.0, 1e300, 1), fmu::ERROR);
        println!("fmi2DoStep(h = 1e300):");
        assert_clear(&f.last_message());
        // More value references than any call may pass: refused before reading them.
        let mut out = 0.0;
        assert_eq!(fmi2GetReal(c, &mass, usize::MAX, &mut out), fmu::ERROR);
        println!("fmi2GetReal(nvr = usize::MAX):");
        assert_clear(&f.last_message());
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), fmu::OK, "still usable");
    }
}
