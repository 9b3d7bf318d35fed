//! `fbrms sweep`, run as a user would: rows against `fbrms simulate`'s metrics.json for the
//! same point, the same file whatever --jobs, resuming keeps the rows already written, failed
//! runs as rows, and SPEC errors refused before any run. Runs of 0.3 s keep this fast.

use std::path::{Path, PathBuf};

use serde_json::Value;

#[path = "common/cli.rs"]
mod cli;
use cli::*;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn sweep(spec: &Path, out: &Path, jobs: Option<&str>) -> std::process::Output {
    let mut args = vec!["sweep", spec.to_str().unwrap(), "--out", out.to_str().unwrap()];
    if let Some(j) = jobs {
        args.extend(["--jobs", j]);
    }
    fbrms(&args)
}

fn rows(csv: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header = fields(lines.next().unwrap());
    (header, lines.map(fields).collect())
}

const GRID: &str = r#"{"laws": ["bedp", "lqr"], "duration": 0.3,
    "grid": {"gains.kp": [150, 250], "system.links[2].mass": "400:500:3"}}"#;

#[test]
fn grid_rows_equal_simulate_for_the_same_point() {
    let dir = scratch("cli_sweep", "grid");
    let spec = write(&dir, "spec.json", GRID);
    let out = dir.join("out");
    let o = sweep(&spec, &out, Some("2"));
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, rows) = rows(&out.join("sweep.csv"));
    assert_eq!(header[..4], ["point", "law", "gains.kp", "system.links[2].mass"]);
    assert_eq!(header[header.len() - 2..], ["status", "error"]);
    assert_eq!(rows.len(), 12, "6 points x 2 laws");
    // Sorted by point, then law in the SPEC's order; the grid's first path varies slowest.
    assert_eq!((rows[0][0].as_str(), rows[0][1].as_str(), rows[1][1].as_str()), ("0", "bedp", "lqr"));
    assert_eq!((rows[2][2].as_str(), rows[2][3].as_str()), ("150", "450"));
    assert_eq!((rows[6][2].as_str(), rows[6][3].as_str()), ("250", "400"));

    // Point 4 (kp 250, mass 450) under LQR, run by `simulate`: the same numbers under the same keys.
    let row = rows.iter().find(|r| r[0] == "4" && r[1] == "lqr").unwrap();
    assert_eq!(row[header.len() - 2], "ok");
    let mut params: Value = serde_json::from_str(&stdout(&fbrms(&["defaults"]))).unwrap();
    params["gains"]["kp"] = 250.0.into();
    params["system"]["links"][2]["mass"] = 450.0.into();
    let params_file = write(&dir, "point4.json", &params.to_string());
    let single = dir.join("single");
    let o = fbrms(&["simulate", "--law", "lqr", "--params", params_file.to_str().unwrap(), "--duration", "0.3", "--out", single.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let metrics = &read_json(&single.join("metrics.json"))["lqr"];
    let mut expected = Vec::new();
    for (key, value) in metrics.as_object().unwrap() {
        match value {
            Value::Array(a) => expected.extend(a.iter().enumerate().map(|(i, v)| (format!("{key}[{i}]"), v.as_f64().unwrap()))),
            v => expected.push((key.clone(), v.as_f64().unwrap())),
        }
    }
    let metric_columns = &header[4..header.len() - 2];
    assert_eq!(metric_columns.len(), expected.len(), "{metric_columns:?} vs {expected:?}");
    for (key, want) in expected {
        let c = header.iter().position(|h| *h == key).unwrap_or_else(|| panic!("no column {key}"));
        let got: f64 = row[c].parse().unwrap();
        assert!((got - want).abs() <= 1e-12 * want.abs(), "{key}: sweep {got} vs simulate {want}");
    }
    // A heat map per law and metric for the 2-D grid, and the points and the SPEC kept.
    assert!(out.join("heatmap_lqr_rms_error_mm.svg").exists() && out.join("heatmap_bedp_base_energy_integral_Js.svg").exists());
    assert_eq!(std::fs::read_to_string(out.join("points.csv")).unwrap().lines().count(), 7);
    let summary = read_json(&out.join("sweep.json"));
    assert_eq!(summary["status"], "complete");
    assert_eq!(summary["spec"]["grid"]["system.links[2].mass"], "400:500:3");
    assert_eq!(summary["versions"]["fbrms"], env!("CARGO_PKG_VERSION"));
}

#[test]
fn the_same_spec_gives_the_same_file_whatever_jobs() {
    let dir = scratch("cli_sweep", "jobs");
    let spec = write(&dir, "spec.json", &GRID.replace("\"400:500:3\"", "[400, 500]"));
    let (one, two) = (dir.join("one"), dir.join("two"));
    assert!(sweep(&spec, &one, Some("1")).status.success());
    assert!(sweep(&spec, &two, Some("3")).status.success());
    let a = std::fs::read_to_string(one.join("sweep.csv")).unwrap();
    assert_eq!(a, std::fs::read_to_string(two.join("sweep.csv")).unwrap());
    assert_eq!(a.lines().count(), 9);
}

#[test]
fn an_interrupted_sweep_resumes_keeping_the_rows_written() {
    let dir = scratch("cli_sweep", "resume");
    let spec = write(&dir, "spec.json", GRID);
    let (full, partial) = (dir.join("full"), dir.join("partial"));
    assert!(sweep(&spec, &full, None).status.success());
    let complete = std::fs::read_to_string(full.join("sweep.csv")).unwrap();

    // An interruption: the header, three rows, and a fourth cut off mid-write. One kept row is
    // marked, to see that it is kept and not re-run.
    std::fs::create_dir_all(&partial).unwrap();
    std::fs::copy(full.join("sweep.json"), partial.join("sweep.json")).unwrap();
    let lines: Vec<&str> = complete.lines().collect();
    let mut kept = fields(lines[2]);
    kept[4] = "12345".into();
    let marked = kept.join(",");
    let cut = &lines[4][..lines[4].len() / 2];
    std::fs::write(partial.join("sweep.csv"), format!("{}\n{}\n{marked}\n{}\n{cut}", lines[0], lines[1], lines[3])).unwrap();
    let o = sweep(&spec, &partial, None);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("12 runs (9 this time, 3 kept from before)"), "{}", stdout(&o));
    let resumed = std::fs::read_to_string(partial.join("sweep.csv")).unwrap();
    assert_eq!(resumed.lines().count(), 13);
    assert!(resumed.contains(&marked), "the kept row was re-run");
    assert_eq!(resumed.replace(&marked, lines[2]), complete);

    // A complete sweep run again runs nothing; another SPEC in the same folder is refused.
    let o = sweep(&spec, &full, None);
    assert!(stdout(&o).contains("(0 this time, 12 kept from before)"), "{}", stdout(&o));
    let other = write(&dir, "other.json", &GRID.replace("[150, 250]", "[150, 260]"));
    let o = sweep(&other, &full, None);
    assert!(!o.status.success() && stderr(&o).contains("holds another sweep"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(full.join("sweep.csv")).unwrap(), complete);
}

#[test]
fn a_failed_run_is_a_row_with_its_reason() {
    let dir = scratch("cli_sweep", "failed");
    let spec = write(&dir, "spec.json", r#"{"laws": ["lqr"], "duration": 0.3, "grid": {"system.links[2].mass": [450, -1]}}"#);
    let out = dir.join("out");
    let o = sweep(&spec, &out, None);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("1 failed"), "{}", stdout(&o));
    let (header, rows) = rows(&out.join("sweep.csv"));
    let (status, error) = (header.len() - 2, header.len() - 1);
    assert_eq!((rows[0][status].as_str(), rows[0][error].as_str()), ("ok", ""));
    assert_eq!(rows[1][status], "error");
    assert!(rows[1][error].contains("links[2].mass") && rows[1][error].contains("positive"), "{}", rows[1][error]);
    assert!(rows[1][3..status].iter().all(String::is_empty));
}

/// A field the sweep code never names (the controller's own model, present once a parameter
/// file gives it) is sweepable as any other.
#[test]
fn fields_of_the_parameter_file_are_sweepable_unchanged() {
    let dir = scratch("cli_sweep", "controller_model");
    let mut params: Value = serde_json::from_str(&stdout(&fbrms(&["defaults"]))).unwrap();
    params["controller_system"] = params["system"].clone();
    write(&dir, "mismatch.json", &params.to_string());
    let spec = write(&dir, "spec.json", r#"{"laws": ["lqr"], "params": "mismatch.json", "duration": 0.3,
        "grid": {"controller_system.links[2].mass": [456.53, 400]}}"#);
    let out = dir.join("out");
    let o = sweep(&spec, &out, None);
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, swept) = rows(&out.join("sweep.csv"));
    let torque = header.iter().position(|h| h == "peak_torque_Nm[0]").unwrap();
    assert!(swept.iter().all(|r| r[header.len() - 2] == "ok"));
    // The believed payload changes the torques; at the true mass the run is the exact one.
    assert_ne!(swept[0][torque], swept[1][torque]);
    let exact = write(&dir, "exact.json", r#"{"laws": ["lqr"], "duration": 0.3, "grid": {"system.links[2].mass": [456.53]}}"#);
    let exact_out = dir.join("exact");
    assert!(sweep(&exact, &exact_out, None).status.success());
    let (_, exact_rows) = rows(&exact_out.join("sweep.csv"));
    assert_eq!(swept[0][torque..], exact_rows[0][torque..]);
    // Without the file the path names nothing, and says so.
    let bare = write(&dir, "bare.json", r#"{"laws": ["lqr"], "grid": {"controller_system.links[2].mass": [400]}}"#);
    let o = sweep(&bare, &dir.join("bare"), None);
    assert!(!o.status.success() && stderr(&o).contains("has no field `controller_system`"), "{}", stderr(&o));
}

#[test]
fn free_vibration_rows_carry_that_case_s_keys() {
    let dir = scratch("cli_sweep", "free_vibration");
    let spec = write(&dir, "spec.json", r#"{"laws": ["bedp"], "case": "free-vibration", "duration": 0.5, "grid": {"gains.energy_gain[2]": [250, 500]}}"#);
    let out = dir.join("out");
    let o = sweep(&spec, &out, None);
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, rows) = rows(&out.join("sweep.csv"));
    assert_eq!(header[3..header.len() - 2], ["base_energy_0.5s_J", "base_energy_0s_J", "base_energy_integral_Js"]);
    for row in &rows {
        assert_eq!(row[header.len() - 2], "ok");
        assert!(row[3..header.len() - 2].iter().all(|v| v.parse::<f64>().is_ok_and(|v| v > 0.0)), "{row:?}");
    }
    // The released base starts with the same energy whatever the gain.
    assert_eq!(rows[0][4], rows[1][4]);
}

#[test]
fn monte_carlo_samples_are_seeded_and_plotted_as_a_cdf() {
    let dir = scratch("cli_sweep", "monte_carlo");
    let text = r#"{"laws": ["none", "lqr"], "duration": 0.3, "monte_carlo": {"samples": 5, "seed": 11,
        "vary": {"system.base_stiffness[0]": {"normal": [1748, 175]}, "system.links[2].mass": {"uniform": [400, 500]}}}}"#;
    let spec = write(&dir, "spec.json", text);
    let out = dir.join("out");
    assert!(sweep(&spec, &out, None).status.success());
    let (_, rows) = rows(&out.join("sweep.csv"));
    assert_eq!(rows.len(), 10);
    let masses: Vec<f64> = rows.iter().map(|r| r[3].parse().unwrap()).collect();
    assert!(masses.iter().all(|m| (400.0..500.0).contains(m)));
    assert!(masses.windows(2).step_by(2).all(|w| w[0] == w[1]), "both laws run the same sample");
    assert!(out.join("cdf_rms_error_mm.svg").exists());
    // Same seed, same samples; another seed, others.
    let again = dir.join("again");
    assert!(sweep(&spec, &again, None).status.success());
    assert_eq!(std::fs::read_to_string(out.join("points.csv")).unwrap(), std::fs::read_to_string(again.join("points.csv")).unwrap());
    let reseeded = write(&dir, "reseeded.json", &text.replace("\"seed\": 11", "\"seed\": 12"));
    let other = dir.join("other");
    assert!(sweep(&reseeded, &other, None).status.success());
    assert_ne!(std::fs::read_to_string(out.join("points.csv")).unwrap(), std::fs::read_to_string(other.join("points.csv")).unwrap());
}

#[test]
fn spec_errors_are_refused_before_any_run() {
    let dir = scratch("cli_sweep", "errors");
    for (text, message) in [
        (r#"{"laws": ["lqr"], "grid": {"system.links[2].mas": [1]}}"#, "has no field `mas`"),
        (r#"{"laws": ["lqr"], "grid": {"system.links[7].mass": [1]}}"#, "index 7 is past the end"),
        (r#"{"laws": ["lqr"], "grid": {"gains.joint_damping": [1]}}"#, "list of 3 numbers"),
        (r#"{"laws": ["lqr"], "grid": {"gains.kp": "a:b:c"}}"#, "not a finite number"),
        (r#"{"laws": ["lqr"], "monte_carlo": {"samples": 0, "seed": 1, "vary": {"gains.kp": {"uniform": [1, 2]}}}}"#, "samples must be between 1"),
        (r#"{"laws": ["lqr"], "grid": {"gains.kp": [1]}, "params": "missing.json"}"#, "cannot read parameter file"),
        (r#"{"laws": ["lqr"], "grid": {"gains.kp": [1]}"#, "SPEC"),
    ] {
        let spec = write(&dir, "spec.json", text);
        let out = dir.join("out");
        let o = sweep(&spec, &out, None);
        assert!(!o.status.success(), "{text} was accepted");
        assert!(stderr(&o).contains(message), "{text}: {}", stderr(&o));
        assert!(!out.join("sweep.csv").exists(), "{text}: a run started");
    }
    let o = sweep(&write(&dir, "ok.json", GRID), &dir.join("out"), Some("0"));
    assert!(!o.status.success() && stderr(&o).contains("--jobs must be at least 1"));
}
