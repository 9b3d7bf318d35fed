//! The `fbrms` binary's `simulate`, `defaults` and error paths, run as a user would.
//! Short simulated durations keep these fast in debug builds too.

use std::path::Path;

use serde_json::Value;

#[path = "common/cli.rs"]
mod cli;
use cli::*;

fn write_params(dir: &Path, json: &str) -> String {
    let path = dir.join("params.json");
    std::fs::write(&path, json).unwrap();
    path.to_string_lossy().into_owned()
}

/// Parses a CSV into its header and numeric rows.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap_or_else(|_| panic!("not a number: {v}"))).collect()).collect();
    (header, rows)
}

#[test]
fn tracking_metrics_have_exactly_the_keys_named_by_checkpoint_times() {
    let dir = scratch("cli_simulate", "keys");
    // A small 2 s figure-eight in a 3 s run: checkpoints at the end of the cycle and of the
    // run, as 40 s and 100 s are in the scenario.
    let params = write_params(&dir, r#"{"trajectory": {"amplitude_x": 0.002, "amplitude_y": 0.005, "period": 2.0}}"#);
    let out = dir.join("out");
    let o = fbrms(&["simulate", "--law", "lqr", "--params", &params, "--duration", "3", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json = read_json(&out.join("metrics.json"));
    assert_eq!(sorted_keys(&json), ["lqr"]);
    let m = &json["lqr"];
    assert_eq!(
        sorted_keys(m),
        sorted(&["rms_error_mm", "max_error_mm", "peak_base_translation_mm", "peak_base_rotation_mrad", "base_energy_2s_J", "base_energy_3s_J", "base_energy_integral_Js", "peak_torque_Nm"])
    );
    for key in sorted_keys(m).iter().filter(|k| *k != "peak_torque_Nm") {
        let v = m[key].as_f64().unwrap_or_else(|| panic!("{key} is not a number"));
        assert!(v.is_finite() && v >= 0.0, "{key} = {v}");
    }
    assert_eq!(m["peak_torque_Nm"].as_array().unwrap().len(), 3);
    // The CLI converts to mm: the library's error is well under a millimetre, so in mm it
    // must be above a micrometre's worth and below one.
    let rms = m["rms_error_mm"].as_f64().unwrap();
    assert!(rms > 1e-6 && rms < 1.0, "rms_error_mm = {rms}");
    assert!(m["max_error_mm"].as_f64().unwrap() >= rms);
    // The printed table carries the same number.
    assert!(stdout(&o).contains(&format!("{rms:.4}")), "{}", stdout(&o));
}

#[test]
fn csv_has_the_header_and_a_row_every_10_ms() {
    let dir = scratch("cli_simulate", "csv");
    let o = fbrms(&["simulate", "--law", "bedp", "--duration", "2", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, rows) = read_csv(&dir.join("bedp.csv"));
    let expected_header = [
        "t_s",
        "x_b_m",
        "y_b_m",
        "th_b_rad",
        "q1_rad",
        "q2_rad",
        "q3_rad",
        "xd_b_m_per_s",
        "yd_b_m_per_s",
        "thd_b_rad_per_s",
        "qd1_rad_per_s",
        "qd2_rad_per_s",
        "qd3_rad_per_s",
        "tip_x_m",
        "tip_y_m",
        "ref_x_m",
        "ref_y_m",
        "err_x_m",
        "err_y_m",
        "err_norm_m",
        "F_ext_x_N",
        "F_ext_y_N",
        "F_ext_z_Nm",
        "E_b_J",
        "E_b_integral_Js",
        "tau1_Nm",
        "tau2_Nm",
        "tau3_Nm",
    ];
    assert_eq!(header, expected_header);
    assert_eq!(rows.len(), 201, "0, 0.01, ..., 2.00 s");
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), header.len());
        assert!((row[col("t_s")] - k as f64 * 0.01).abs() < 1e-9, "row {k} at t = {}", row[col("t_s")]);
        let e = (row[col("err_x_m")].powi(2) + row[col("err_y_m")].powi(2)).sqrt();
        assert!((e - row[col("err_norm_m")]).abs() < 1e-15);
        assert!((row[col("tip_x_m")] - row[col("ref_x_m")] - row[col("err_x_m")]).abs() < 1e-12);
    }
    // The running integral of E_b rises monotonically and ends at the reported value.
    let integral: Vec<f64> = rows.iter().map(|r| r[col("E_b_integral_Js")]).collect();
    assert!(integral.windows(2).all(|w| w[1] >= w[0]));
    let json = read_json(&dir.join("metrics.json"));
    let reported = json["bedp"]["base_energy_integral_Js"].as_f64().unwrap();
    assert!((integral.last().unwrap() - reported).abs() <= 1e-12 * reported.max(1.0));
    // The robot starts at rest at the reference.
    assert_eq!(rows[0][col("E_b_J")], 0.0);
    assert_eq!(rows[0][col("err_norm_m")], 0.0);
}

#[test]
fn free_vibration_case_reports_energy_at_start_and_end() {
    let dir = scratch("cli_simulate", "free");
    let o = fbrms(&["simulate", "--law", "lqr", "--case", "free-vibration", "--duration", "1.5", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json = read_json(&dir.join("metrics.json"));
    let m = &json["lqr"];
    assert_eq!(sorted_keys(m), sorted(&["base_energy_0s_J", "base_energy_1.5s_J", "base_energy_integral_Js"]));
    // Released from 10 mm, 10 mm, 1 mrad at rest: E_b(0) is the spring energy alone.
    let spring = 0.5 * (1748.0 * 0.01f64.powi(2) + 751.0 * 0.01f64.powi(2) + 39321.0 * 0.001f64.powi(2));
    assert!((m["base_energy_0s_J"].as_f64().unwrap() - spring).abs() < 1e-12);
    let (_, rows) = read_csv(&dir.join("lqr.csv"));
    assert_eq!(rows.len(), 151);
}

#[test]
fn a_bad_parameter_file_is_a_clear_error_with_exit_code_1() {
    let dir = scratch("cli_simulate", "bad");
    let cases = [
        (r#"{"gains": {"kp": -1.0}}"#, "kp"),
        (r#"{"sytem": {}}"#, "sytem"),
        (r#"{"system": {"links": [{"mass": 1.0, "inertia": 1.0, "length": 1.0, "com": 2.0}, {"mass": 1.0, "inertia": 1.0, "length": 1.0, "com": 0.5}]}}"#, "links[0].com"),
        ("{ not json", "JSON"),
    ];
    for (json, named) in cases {
        let params = write_params(&dir, json);
        let o = fbrms(&["simulate", "--law", "mbdf", "--params", &params, "--duration", "0.1", "--out", dir.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{json}");
        let err = stderr(&o);
        assert!(err.starts_with("error: "), "{err}");
        assert!(err.contains("params.json") && err.contains(named), "{json}: {err}");
        assert!(!dir.join("metrics.json").exists());
    }
    let o = fbrms(&["simulate", "--law", "mbdf", "--params", dir.join("missing.json").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("missing.json"), "{}", stderr(&o));
    let o = fbrms(&["simulate", "--law", "nonsense"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nonsense"));
}

#[test]
fn an_unreachable_trajectory_fails_naming_the_time_and_writes_no_metrics() {
    let dir = scratch("cli_simulate", "unreachable");
    let params = write_params(&dir, r#"{"trajectory": {"amplitude_x": 0.5, "amplitude_y": 1.0}}"#);
    let out = dir.join("out");
    let o = fbrms(&["simulate", "--law", "lqr", "--params", &params, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    let at = err.find("unreachable at t = ").unwrap_or_else(|| panic!("{err}")) + "unreachable at t = ".len();
    let time: f64 = err[at..].split_whitespace().next().unwrap().parse().unwrap();
    // The figure leaves the workspace on its way to the first lobe, near 10 s.
    assert!(time > 5.0 && time < 15.0, "t = {time}");
    assert!(!out.join("metrics.json").exists());
    assert!(!out.join("lqr.csv").exists());
    assert!(!stdout(&o).contains("RMS"), "no table from a failed run: {}", stdout(&o));
}

const FOUR_LINKS: &str = r#"{
  "system": {
    "links": [
      {"mass": 55.67, "inertia": 49.52, "length": 2.08, "com": 1.04},
      {"mass": 600.0, "inertia": 60.0, "length": 1.04, "com": 0.52},
      {"mass": 600.0, "inertia": 60.0, "length": 1.04, "com": 0.52},
      {"mass": 456.53, "inertia": 80.11, "length": 0.862, "com": 0.475}
    ]
  },
  "gains": {"joint_damping": [195.0, 130.0, 130.0, 104.0]},
  "initial_arm_angles": [-0.2, 0.6, 0.6, 0.6]
}"#;

#[test]
fn a_four_link_arm_from_the_parameter_file_runs() {
    let dir = scratch("cli_simulate", "four");
    let params = write_params(&dir, FOUR_LINKS);
    for law in ["none", "lqr", "coupled"] {
        let o = fbrms(&["simulate", "--law", law, "--params", &params, "--duration", "1", "--out", dir.to_str().unwrap()]);
        assert!(o.status.success(), "{law}: {}", stderr(&o));
        assert!(stdout(&o).contains("4 links"));
        let json = read_json(&dir.join("metrics.json"));
        assert_eq!(json[law]["peak_torque_Nm"].as_array().unwrap().len(), 4);
        let (header, rows) = read_csv(&dir.join(format!("{law}.csv")));
        assert_eq!(header.len(), 1 + 7 + 7 + 7 + 3 + 2 + 4);
        assert!(header.contains(&"q4_rad".to_string()) && header.contains(&"tau4_Nm".to_string()));
        assert_eq!(rows.len(), 101);
    }
}

#[test]
fn defaults_print_a_parameter_file_that_reads_back() {
    let dir = scratch("cli_simulate", "defaults");
    let o = fbrms(&["defaults"]);
    assert!(o.status.success());
    let json: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(json["system"]["links"].as_array().unwrap().len(), 3);
    assert_eq!(json["dt"].as_f64(), Some(0.001));
    let params = write_params(&dir, &stdout(&o));
    let o = fbrms(&["simulate", "--law", "none", "--params", &params, "--duration", "0.05", "--dt", "0.005", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("dt = 0.005"));
    let (_, rows) = read_csv(&dir.join("none.csv"));
    assert_eq!(rows.len(), 6);
}

#[test]
fn help_documents_every_command() {
    let o = fbrms(&["--help"]);
    assert!(o.status.success());
    let help = stdout(&o);
    for command in ["paper", "simulate", "defaults", "fmu", "install"] {
        assert!(help.contains(command), "{command} missing from --help");
    }
    let o = fbrms(&["simulate", "--help"]);
    let help = stdout(&o);
    for option in ["--law", "--case", "--params", "--duration", "--dt", "--out", "base_energy_integral_Js"] {
        assert!(help.contains(option), "{option} missing from simulate --help");
    }
}
