//! `--scenario planar|spatial7|planar6` and spatial parameter files, run as a user would:
//! the defaults each scenario prints and reads back, the scenario a partial file's missing
//! fields take, the model/scenario mismatch refused, a spatial run's CSV columns, metrics
//! and figures, a spatial sweep, planar6 against the planar scenario, and the laws and
//! commands a spatial system cannot have yet. Runs of a second or two keep this fast.

use std::path::{Path, PathBuf};

use serde_json::Value;

#[path = "common/cli.rs"]
mod cli;
use cli::*;

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

fn header(csv: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(csv).unwrap_or_else(|e| panic!("{}: {e}", csv.display()));
    text.lines().next().unwrap().split(',').map(String::from).collect()
}

fn rows(csv: &Path) -> usize {
    std::fs::read_to_string(csv).unwrap().lines().count() - 1
}

fn simulate(args: &[&str], out: &Path) -> std::process::Output {
    let mut all = vec!["simulate"];
    all.extend_from_slice(args);
    all.extend(["--out", out.to_str().unwrap()]);
    fbrms(&all)
}

/// The run's CSV and metrics.json, as bytes.
fn outputs(dir: &Path, law: &str) -> (Vec<u8>, Vec<u8>) {
    (std::fs::read(dir.join(format!("{law}.csv"))).unwrap(), std::fs::read(dir.join("metrics.json")).unwrap())
}

/// Today's tracking keys for a 2 s run (the figure-eight's end and the run's coincide).
const TRACKING_KEYS: [&str; 7] = ["rms_error_mm", "max_error_mm", "peak_base_translation_mm", "peak_base_rotation_mrad", "base_energy_2s_J", "base_energy_integral_Js", "peak_torque_Nm"];

#[test]
fn each_scenario_prints_complete_defaults_that_read_back_to_the_same_run() {
    for (scenario, joints) in [("spatial7", 7), ("planar6", 3)] {
        let dir = scratch("cli_scenario", &format!("defaults_{scenario}"));
        let o = fbrms(&["defaults", "--scenario", scenario]);
        assert!(o.status.success(), "{}", stderr(&o));
        let json: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(json["model"], "spatial");
        assert_eq!(json["system"]["joints"].as_array().unwrap().len(), joints);
        // The trajectory keeps the planar keys and adds the plane's tilt.
        assert_eq!(sorted_keys(&json["trajectory"]), sorted(&["amplitude_x", "amplitude_y", "period", "tilt"]));
        let tilt = json["trajectory"]["tilt"].as_f64().unwrap();
        match scenario {
            "spatial7" => assert!((tilt - 30f64.to_radians()).abs() < 1e-15 && json["system"]["task"] == "xyz"),
            _ => assert!(tilt == 0.0 && json["system"]["task"] == "xy"),
        }
        assert_eq!(json["gains"]["energy_gain"].as_array().unwrap().len(), 6);
        assert_eq!(json["initial_base_deflection"].as_array().unwrap().len(), 6);

        // The printed file, read back over either scenario's defaults, is the scenario's run.
        let file = write(&dir, "defaults.json", &stdout(&o));
        let from_file = dir.join("file");
        let o = simulate(&["--law", "none", "--params", &file, "--scenario", scenario, "--duration", "0.2"], &from_file);
        assert!(o.status.success(), "{}", stderr(&o));
        let by_name = dir.join("named");
        let o = simulate(&["--law", "none", "--scenario", scenario, "--duration", "0.2"], &by_name);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(outputs(&from_file, "none") == outputs(&by_name, "none"), "{scenario}: the printed defaults run differently");
        // Complete: without --scenario (spatial7's defaults for a spatial file) it is the same run.
        let no_scenario = dir.join("no_scenario");
        let o = simulate(&["--law", "none", "--params", &file, "--duration", "0.2"], &no_scenario);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(outputs(&no_scenario, "none") == outputs(&by_name, "none"), "{scenario}: the printed defaults are not complete");
    }
    // Without --scenario, today's planar file.
    let json: Value = serde_json::from_slice(&fbrms(&["defaults"]).stdout).unwrap();
    assert_eq!((json["model"].as_str(), json["system"]["links"].as_array().unwrap().len()), (Some("planar"), 3));
}

#[test]
fn a_partial_spatial_file_takes_the_values_of_its_scenario() {
    let dir = scratch("cli_scenario", "partial");
    let file = write(&dir, "partial.json", r#"{"model": "spatial", "gains": {"kp": 150}}"#);
    for (scenario, joints, tip_z) in [(None, 7, true), (Some("spatial7"), 7, true), (Some("planar6"), 3, false)] {
        let out = dir.join(scenario.unwrap_or("default"));
        let mut args = vec!["--law", "bedp", "--params", file.as_str(), "--duration", "0.2"];
        args.extend(scenario.iter().flat_map(|s| ["--scenario", *s]));
        let o = simulate(&args, &out);
        assert!(o.status.success(), "{scenario:?}: {}", stderr(&o));
        let header = header(&out.join("bedp.csv"));
        assert!(header.contains(&format!("q{joints}_rad")) && !header.contains(&format!("q{}_rad", joints + 1)), "{scenario:?}: {header:?}");
        assert_eq!(header.contains(&"tip_z_m".to_string()), tip_z, "{scenario:?}");
        // Only kp differs from the scenario's own run.
        let name = scenario.unwrap_or("spatial7");
        let mut full: Value = serde_json::from_slice(&fbrms(&["defaults", "--scenario", name]).stdout).unwrap();
        full["gains"]["kp"] = 150.into();
        let full_file = write(&dir, &format!("full_{name}.json"), &full.to_string());
        let reference = dir.join(format!("{}_full", scenario.unwrap_or("default")));
        let o = simulate(&["--law", "bedp", "--params", &full_file, "--scenario", name, "--duration", "0.2"], &reference);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(outputs(&out, "bedp") == outputs(&reference, "bedp"), "{scenario:?}: the partial file is not the scenario with kp = 150");
    }
}

#[test]
fn a_file_whose_model_is_not_the_scenarios_is_refused_naming_both() {
    let dir = scratch("cli_scenario", "mismatch");
    let planar = write(&dir, "planar.json", r#"{"duration": 1}"#);
    let spatial = write(&dir, "spatial.json", r#"{"model": "spatial", "duration": 1}"#);
    for (file, scenario, model) in [(&planar, "spatial7", "planar"), (&planar, "planar6", "planar"), (&spatial, "planar", "spatial")] {
        for command in ["simulate", "paper"] {
            let out = dir.join("out");
            let mut args = vec![command, "--params", file.as_str(), "--scenario", scenario, "--out", out.to_str().unwrap()];
            if command == "simulate" {
                args.extend(["--law", "none"]);
            }
            let o = fbrms(&args);
            assert_eq!(o.status.code(), Some(1), "{command} {file} {scenario}");
            let err = stderr(&o);
            assert_eq!(err.lines().count(), 1, "{err}");
            assert!(err.starts_with("error: ") && err.contains(&format!("describes a {model} model")) && err.contains(&format!("--scenario {scenario}")), "{err}");
            assert!(!out.join("metrics.json").exists());
        }
    }
    // A model that is neither.
    let bad = write(&dir, "bad.json", r#"{"model": "spherical"}"#);
    let o = simulate(&["--law", "none", "--params", &bad], &dir.join("out"));
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("model") && stderr(&o).contains("spherical"), "{}", stderr(&o));
}

#[test]
fn a_spatial7_run_writes_the_spatial_columns_todays_metrics_and_three_path_views() {
    let dir = scratch("cli_scenario", "spatial7");
    let o = simulate(&["--scenario", "spatial7", "--law", "none", "--duration", "2"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("7 joints on a 6-DoF base, task (x, y, z)"), "{}", stdout(&o));
    let header = header(&dir.join("none.csv"));
    let mut expected: Vec<String> = ["t_s", "x_b_m", "y_b_m", "z_b_m", "rx_b_rad", "ry_b_rad", "rz_b_rad"].map(String::from).to_vec();
    expected.extend((1..=7).map(|i| format!("q{i}_rad")));
    expected.extend(["xd_b_m_per_s", "yd_b_m_per_s", "zd_b_m_per_s", "rxd_b_rad_per_s", "ryd_b_rad_per_s", "rzd_b_rad_per_s"].map(String::from));
    expected.extend((1..=7).map(|i| format!("qd{i}_rad_per_s")));
    expected.extend(["tip_x_m", "tip_y_m", "tip_z_m", "ref_x_m", "ref_y_m", "ref_z_m", "err_x_m", "err_y_m", "err_z_m", "err_norm_m"].map(String::from));
    expected.extend(["F_ext_x_N", "F_ext_y_N", "F_ext_z_N", "M_ext_rx_Nm", "M_ext_ry_Nm", "M_ext_rz_Nm", "E_b_J", "E_b_integral_Js"].map(String::from));
    expected.extend((1..=7).map(|i| format!("tau{i}_Nm")));
    assert_eq!(header, expected);
    assert_eq!(rows(&dir.join("none.csv")), 201);

    let json = read_json(&dir.join("metrics.json"));
    assert_eq!(sorted_keys(&json), ["none"]);
    let m = &json["none"];
    assert_eq!(sorted_keys(m), sorted(&TRACKING_KEYS));
    assert_eq!(m["peak_torque_Nm"].as_array().unwrap().len(), 7);
    // The peaks are of |(x, y, z)| and |(rx, ry, rz)|, in mm and mrad: the CSV's largest norms.
    let text = std::fs::read_to_string(dir.join("none.csv")).unwrap();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (mut translation, mut rotation) = (0f64, 0f64);
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let norm = |names: [&str; 3]| names.iter().map(|n| v[col(n)].powi(2)).sum::<f64>().sqrt();
        translation = translation.max(norm(["x_b_m", "y_b_m", "z_b_m"]));
        rotation = rotation.max(norm(["rx_b_rad", "ry_b_rad", "rz_b_rad"]));
    }
    let (peak_t, peak_r) = (m["peak_base_translation_mm"].as_f64().unwrap(), m["peak_base_rotation_mrad"].as_f64().unwrap());
    assert!(translation * 1e3 <= peak_t * (1.0 + 1e-9) && translation * 1e3 > 0.95 * peak_t, "{translation} m against {peak_t} mm");
    assert!(rotation * 1e3 <= peak_r * (1.0 + 1e-9) && rotation * 1e3 > 0.95 * peak_r, "{rotation} rad against {peak_r} mrad");

    for (figure, title) in [
        ("fig3_xy_path", "X-Y plane"),
        ("fig3_xz_path", "X-Z plane"),
        ("fig3_yz_path", "Y-Z plane"),
        ("fig4_base_translation", "|(x, y, z)|"),
        ("fig5_base_rotation", "|(rx, ry, rz)|"),
        ("fig6_base_energy", "E_b"),
        ("fig7_base_energy_integral", "integral"),
    ] {
        let svg = std::fs::read_to_string(dir.join(format!("{figure}.svg"))).unwrap_or_else(|e| panic!("{figure}: {e}"));
        assert!(svg.starts_with("<svg") && svg.contains(title), "{figure} lacks {title}");
    }
}

#[test]
fn the_spatial_free_vibration_starts_from_every_axis_planar6_from_its_plane() {
    let dir = scratch("cli_scenario", "free");
    // E_b(0) is the springs' energy alone: 10 mm along each translation, 1 mrad about each
    // rotation of spatial7's base; planar6's arm cannot reach z, rx, ry, so only x, y, rz.
    let k = [1748.0, 751.0, 1000.0, 60000.0, 39321.0, 39321.0];
    let d = [0.01, 0.01, 0.01, 0.001, 0.001, 0.001];
    let every: f64 = (0..6).map(|i| 0.5 * k[i] * d[i] * d[i]).sum();
    let in_plane: f64 = [0, 1, 5].iter().map(|&i| 0.5 * k[i] * d[i] * d[i]).sum();
    for (scenario, expected) in [("spatial7", every), ("planar6", in_plane)] {
        let out = dir.join(scenario);
        let o = simulate(&["--scenario", scenario, "--law", "lqr", "--case", "free-vibration", "--duration", "0.5"], &out);
        assert!(o.status.success(), "{}", stderr(&o));
        let e0 = read_json(&out.join("metrics.json"))["lqr"]["base_energy_0s_J"].as_f64().unwrap();
        assert!((e0 - expected).abs() < 1e-12, "{scenario}: {e0} J, expected {expected}");
    }
}

/// The metrics of two runs agree to `tolerance` (relative), key by key.
fn assert_close(a: &Value, b: &Value, tolerance: f64, what: &str) {
    assert_eq!(sorted_keys(a), sorted_keys(b), "{what}");
    for key in sorted_keys(a) {
        let (x, y) = (&a[&key], &b[&key]);
        let pairs: Vec<(f64, f64)> = match (x.as_array(), y.as_array()) {
            (Some(p), Some(q)) => p.iter().zip(q).map(|(p, q)| (p.as_f64().unwrap(), q.as_f64().unwrap())).collect(),
            _ => vec![(x.as_f64().unwrap(), y.as_f64().unwrap())],
        };
        for (p, q) in pairs {
            assert!((p - q).abs() <= tolerance * q.abs().max(1e-300), "{what} {key}: {p} against {q}");
        }
    }
}

#[test]
fn planar6_reproduces_the_planar_scenario_and_cannot_run_coupled() {
    let dir = scratch("cli_scenario", "planar6");
    for case in ["tracking", "free-vibration"] {
        for law in ["mbdf", "lqr"] {
            let run = |scenario: &str| -> Value {
                let out = dir.join(format!("{scenario}_{case}_{law}"));
                let o = simulate(&["--scenario", scenario, "--law", law, "--case", case, "--duration", "2"], &out);
                assert!(o.status.success(), "{}", stderr(&o));
                read_json(&out.join("metrics.json"))[law].clone()
            };
            // The same figures as the planar arm on its 3-DoF base (SCENARIO-3D's check); the
            // LQR's 6-axis regulator solves to its own tolerance.
            assert_close(&run("planar6"), &run("planar"), 1e-6, &format!("{case}/{law}"));
        }
    }
    let o = simulate(&["--scenario", "planar6", "--law", "coupled", "--duration", "1"], &dir.join("coupled"));
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("COUPLED cannot run") && err.contains("not stabilizable") && err.contains("z, rx and ry"), "{err}");
    assert!(!dir.join("coupled").join("metrics.json").exists());
}

/// The paper job on planar6: the four paper laws, COUPLED left out on one line. The free
/// vibration's 4 x 60 s make this a few seconds of CPU in release.
#[test]
#[cfg_attr(debug_assertions, ignore = "simulates 4 x 60 s; run with --release")]
fn paper_on_planar6_runs_the_four_paper_laws_and_says_why_coupled_is_left_out() {
    let dir = scratch("cli_scenario", "paper_planar6");
    let params = write(&dir, "short.json", r#"{"model": "spatial", "duration": 1}"#);
    let out = dir.join("out");
    let o = fbrms(&["paper", "--scenario", "planar6", "--params", &params, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let first = text.lines().next().unwrap();
    assert!(first.starts_with("COUPLED (beyond the paper) left out: ") && first.contains("not stabilizable"), "{first}");
    assert!(text.contains("3 joints on a 6-DoF base, task (x, y)"), "{text}");
    assert!(text.contains("base released from (10 mm, 10 mm, 0 mm, 0 mrad, 0 mrad, 1 mrad)"), "{text}");
    let json = read_json(&out.join("metrics.json"));
    assert_eq!(sorted_keys(&json), sorted(&["none", "mbdf", "bedp", "lqr", "free_vibration"]));
    assert_eq!(sorted_keys(&json["free_vibration"]), sorted(&["none", "mbdf", "bedp", "lqr"]));
    assert!(!out.join("coupled.csv").exists());
    // A 2-row task: Fig. 3 in its one plane, as the planar case.
    assert!(out.join("fig3_xy_path.svg").exists() && !out.join("fig3_xz_path.svg").exists());
}

#[test]
fn a_spatial_sweep_runs_over_spatial_paths() {
    let dir = scratch("cli_scenario", "sweep");
    let spec = PathBuf::from(write(&dir, "spec.json", r#"{"laws": ["bedp"], "scenario": "spatial7", "duration": 0.3, "grid": {"system.joints[1].body.mass": [50, 60]}}"#));
    let out = dir.join("out");
    let o = fbrms(&["sweep", spec.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = text.lines();
    let header = fields(lines.next().unwrap());
    let rows: Vec<Vec<String>> = lines.map(fields).collect();
    assert_eq!(header[..3], ["point", "law", "system.joints[1].body.mass"]);
    assert!(header.contains(&"peak_torque_Nm[6]".to_string()) && header.contains(&"base_energy_0.3s_J".to_string()), "{header:?}");
    assert_eq!(rows.len(), 2);
    let status = header.iter().position(|h| h == "status").unwrap();
    assert!(rows.iter().all(|r| r[status] == "ok"), "{rows:?}");

    // The first point's row is `simulate`'s run of that point.
    let mut params: Value = serde_json::from_slice(&fbrms(&["defaults", "--scenario", "spatial7"]).stdout).unwrap();
    params["system"]["joints"][1]["body"]["mass"] = 50.into();
    let file = write(&dir, "point0.json", &params.to_string());
    let single = dir.join("single");
    let o = simulate(&["--law", "bedp", "--params", &file, "--duration", "0.3"], &single);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = &read_json(&single.join("metrics.json"))["bedp"];
    let column = header.iter().position(|h| h == "base_energy_integral_Js").unwrap();
    assert_eq!(rows[0][column].parse::<f64>().unwrap(), m["base_energy_integral_Js"].as_f64().unwrap());

    // A planar base file under a spatial scenario is refused before any run.
    let planar = write(&dir, "planar.json", r#"{"duration": 1}"#);
    let bad = PathBuf::from(write(&dir, "bad.json", &format!(r#"{{"laws": ["none"], "scenario": "spatial7", "params": {planar:?}, "grid": {{"gains.kp": [1]}}}}"#)));
    let o = fbrms(&["sweep", bad.to_str().unwrap(), "--out", dir.join("bad").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("planar model") && stderr(&o).contains("spatial7"), "{}", stderr(&o));
}

#[test]
fn the_four_fmus_of_a_spatial_scenario_or_file_are_built() {
    let dir = scratch("cli_scenario", "fmu");
    let spatial = write(&dir, "spatial.json", r#"{"model": "spatial"}"#);
    for (i, args) in [vec!["--scenario", "spatial7"], vec!["--scenario", "planar6"], vec!["--params", spatial.as_str()]].into_iter().enumerate() {
        let out = dir.join(format!("out{i}"));
        let mut all = vec!["fmu", "--out", out.to_str().unwrap()];
        all.extend(args.iter().copied());
        let o = fbrms(&all);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        // The station module follows the system: the 6-DoF one for a spatial arm.
        for id in ["FBRMS", "FBRMS_Controller", "FBRMS_Plant", "FBRMS_Station"] {
            assert!(out.join(format!("{id}.fmu")).is_file(), "{args:?}: {id}.fmu");
        }
        assert!(!stderr(&o).contains("not built"), "{}", stderr(&o));
    }
}
