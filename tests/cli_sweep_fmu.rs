//! `fbrms sweep --fmu-plan`: a runner that holds only the closed-loop FMU and the plan
//! (what `examples/python/sweep_dask.py` does in Dask workers) reproduces `fbrms sweep`'s
//! rows. Here the runner is this test, over the exported `fmi2*` functions in-process: one
//! instance reset between runs, one `fmi2DoStep` to each energy checkpoint and to the end.
//! The rows are compared as text, so the figures are equal bit for bit. Points the FMU
//! cannot express are refused in the plan with the path.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use fbrms::fmi::exports::{fmi2DoStep, fmi2EnterInitializationMode, fmi2ExitInitializationMode, fmi2Reset, fmi2SetupExperiment};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::RunParams;
use serde_json::Value;

#[path = "common/cli.rs"]
mod cli;
#[path = "common/fmu.rs"]
mod fmu;
use cli::*;
use fmu::{resources, Fmu, OK};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `fbrms sweep`'s number format: shortest round trip, exponent form outside [1e-5, 1e15).
fn number(v: f64) -> String {
    if v == 0.0 || (1e-5..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The native sweep's rows and the FMU plan of the same SPEC.
fn native_and_plan(group: &str, spec_text: &str) -> (Vec<String>, Vec<Vec<String>>, Value, PathBuf) {
    let dir = scratch("cli_sweep_fmu", group);
    let spec = write(&dir, "spec.json", spec_text);
    let native = dir.join("native");
    let o = fbrms(&["sweep", spec.to_str().unwrap(), "--out", native.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let planned = dir.join("plan");
    let o = fbrms(&["sweep", spec.to_str().unwrap(), "--out", planned.to_str().unwrap(), "--fmu-plan"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("planned"), "{}", stdout(&o));
    assert!(planned.join("FBRMS.fmu").is_file());
    assert!(!planned.join("sweep.csv").exists(), "planning runs nothing");
    let text = std::fs::read_to_string(native.join("sweep.csv")).unwrap();
    let mut lines = text.lines();
    let header = fields(lines.next().unwrap());
    (header, lines.map(fields).collect(), read_json(&planned.join("fmu_plan.json")), dir)
}

/// Runs the plan's runs on one closed-loop instance of `base` (reset between runs), as the
/// Dask runner does: the rows it writes, without the error rows' messages.
fn run_plan(plan: &Value, base: &RunParams, label: &str) -> Vec<Vec<String>> {
    let interface = Interface::new(Kind::ClosedLoop, base).unwrap();
    assert_eq!(plan["guid"].as_str().unwrap(), interface.guid(), "the plan names the FMU it was made for");
    let fmu = Fmu::instantiate(&interface, &resources(&format!("sweep-fmu-{label}"), Kind::ClosedLoop, base), false);
    let columns: Vec<String> = plan["columns"].as_array().unwrap().iter().map(|c| c.as_str().unwrap().to_string()).collect();
    let metric_columns = &columns[2 + plan["paths"].as_array().unwrap().len()..columns.len() - 2];
    let mut rows = Vec::new();
    let mut fresh = true;
    for point in plan["points"].as_array().unwrap() {
        for law in plan["laws"].as_array().unwrap() {
            let mut row = vec![point["point"].to_string(), law["name"].as_str().unwrap().to_string()];
            row.extend(point["values"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()));
            if point.get("error").is_some() {
                row.extend(metric_columns.iter().map(|_| String::new()));
                row.push("error".into());
                rows.push(row);
                continue;
            }
            if !fresh {
                assert_eq!(fmi2Reset(fmu.c), OK);
            }
            fresh = false;
            let stop = point["stop_time"].as_f64().unwrap();
            assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 1, stop), OK);
            assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
            let mut reals: BTreeMap<String, f64> = plan["base_reals"].as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_f64().unwrap())).collect();
            reals.extend(point["reals"].as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_f64().unwrap())));
            reals.extend(point["inputs"].as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_f64().unwrap())));
            for (name, v) in &reals {
                assert_eq!(fmu.try_set_real(name, *v), OK, "{name}: {}", fmu.last_message());
            }
            let mut ints = vec![(plan["law_variable"].as_str().unwrap().to_string(), law["code"].as_i64().unwrap() as i32)];
            ints.extend(point["integers"].as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_i64().unwrap() as i32)));
            fmu.set_ints(&ints.iter().map(|(k, v)| (k.as_str(), *v)).collect::<Vec<_>>());
            let status = fmi2ExitInitializationMode(fmu.c);
            let sources = plan["metric_sets"][point["metric_set"].as_u64().unwrap() as usize].as_array().unwrap();
            let mut readings: Vec<(f64, BTreeMap<String, f64>)> = Vec::new();
            let mut t = 0.0;
            let mut ok = status == OK;
            for at in point["read_at"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()) {
                if !ok {
                    break;
                }
                if at > t {
                    ok = fmi2DoStep(fmu.c, t, at - t, 1) == OK;
                    t = at;
                }
                if ok {
                    readings.push((at, sources.iter().map(|s| s["output"].as_str().unwrap()).map(|o| (o.to_string(), fmu.real(o))).collect()));
                }
            }
            if ok {
                let end = readings.last().unwrap().0;
                let value = |column: &str| -> Option<f64> {
                    let s = sources.iter().find(|s| s["column"] == column)?;
                    let at = s["at"].as_f64().unwrap_or(end);
                    let reading = &readings.iter().find(|(t, _)| *t == at).unwrap().1;
                    Some(reading[s["output"].as_str().unwrap()] * s["scale"].as_f64().unwrap())
                };
                row.extend(metric_columns.iter().map(|c| value(c).map(number).unwrap_or_default()));
                row.push("ok".into());
            } else {
                row.extend(metric_columns.iter().map(|_| String::new()));
                row.push("error".into());
            }
            rows.push(row);
        }
    }
    rows
}

/// The FMU runner's rows equal the native sweep's, field by field (the error message aside).
fn assert_same_rows(header: &[String], native: &[Vec<String>], fmu: &[Vec<String>]) {
    assert_eq!(native.len(), fmu.len());
    for (n, f) in native.iter().zip(fmu) {
        assert_eq!(n[..n.len() - 1], f[..], "row of point {} law {} differs:\n{header:?}", n[0], n[1]);
    }
}

#[test]
fn fmu_runs_of_a_grid_give_the_native_rows_bit_for_bit_for_every_law() {
    // Every law, a gain, a mass, and a COUPLED weight only the FMU's new parameters carry;
    // the figure-eight ends at 6 s inside the 7 s runs, so both energy checkpoints count.
    let spec = r#"{"laws": ["none", "mbdf", "bedp", "lqr", "coupled"], "duration": 7,
        "params": "base.json",
        "grid": {"gains.kp": [150, 250], "system.links[2].mass": [420], "gains.coupled_posture_weight": [20, 80]}}"#;
    let dir = scratch("cli_sweep_fmu", "base");
    // A small, fast figure-eight (the scenario's 0.3 x 0.8 m in 6 s would throw the base).
    let base = RunParams { trajectory: fbrms::params::FigureEightParams { amplitude_x: 0.03, amplitude_y: 0.08, period: 6.0, ..Default::default() }, ..RunParams::default() };
    std::fs::write(dir.join("base.json"), base.to_json()).unwrap();
    let spec = spec.replace("base.json", dir.join("base.json").to_str().unwrap());
    let (header, native, plan, _) = native_and_plan("grid", &spec);
    assert!(header.contains(&"base_energy_6s_J".to_string()) && header.contains(&"base_energy_7s_J".to_string()), "{header:?}");
    assert!(native.iter().all(|r| r[r.len() - 2] == "ok"), "{native:?}");
    let rows = run_plan(&plan, &base, "grid");
    assert_same_rows(&header, &native, &rows);
    // The plan lists per point only what differs from the base.
    let point = &plan["points"][3];
    assert_eq!(point["reals"]["Kp"], 250.0);
    assert_eq!(point["reals"]["m_link[3]"], 420.0);
    assert_eq!(point["reals"]["q_phi"], 80.0);
}

#[test]
fn fmu_runs_of_the_free_vibration_and_a_monte_carlo_give_the_native_rows() {
    let spec = r#"{"laws": ["bedp", "lqr"], "case": "free-vibration", "duration": 1.5,
        "monte_carlo": {"samples": 3, "seed": 7, "vary": {"system.base_stiffness[0]": {"normal": [1748, 175]}, "gains.energy_gain[1]": {"log_uniform": [300, 3000]}}}}"#;
    let (header, native, plan, _) = native_and_plan("free-vibration", spec);
    assert_eq!(plan["case"], "free-vibration");
    assert!(header.contains(&"base_energy_0s_J".to_string()), "{header:?}");
    // The case's start is in the plan: the base deflected, the tip held where it starts.
    assert_eq!(plan["points"][0]["reals"]["q_b_start[1]"], 0.01);
    assert_eq!(plan["points"][0]["integers"]["reference_source"], 1);
    let rows = run_plan(&plan, &RunParams::default(), "free-vibration");
    assert_same_rows(&header, &native, &rows);
}

#[test]
fn a_failing_point_is_an_error_row_on_both_runners() {
    // An amplitude beyond reach within the run is refused when the run starts (natively and
    // in fmi2ExitInitializationMode); a negative mass is refused in the plan.
    let spec = r#"{"laws": ["lqr"], "duration": 5, "grid": {"trajectory.period": [6], "trajectory.amplitude_y": [0.08], "trajectory.amplitude_x": [0.03, 2.5], "system.links[2].mass": [456.53, -1]}}"#;
    let (header, native, plan, _) = native_and_plan("failing", spec);
    let status: Vec<&str> = native.iter().map(|r| r[r.len() - 2].as_str()).collect();
    assert_eq!(status, ["ok", "error", "error", "error"], "{native:?}");
    assert!(plan["points"][1]["error"].as_str().unwrap().contains("mass"), "{}", plan["points"][1]);
    assert!(plan["points"][2].get("error").is_none(), "the reach is the run's to check");
    let rows = run_plan(&plan, &RunParams::default(), "failing");
    assert_same_rows(&header, &native, &rows);
}

#[test]
fn what_the_fmu_cannot_express_is_refused_in_the_plan_with_its_path() {
    // The controller's own model is not a parameter of the closed-loop FMU.
    let dir = scratch("cli_sweep_fmu", "mismatch");
    let base = RunParams { controller_system: Some(RunParams::default().system), ..RunParams::default() };
    std::fs::write(dir.join("mismatch.json"), base.to_json()).unwrap();
    let spec = format!(r#"{{"laws": ["lqr"], "duration": 0.2, "params": "{}", "grid": {{"controller_system.base_stiffness[0]": [1600, 1900]}}}}"#, dir.join("mismatch.json").display());
    let spec = write(&dir, "spec.json", &spec);
    let o = fbrms(&["sweep", spec.to_str().unwrap(), "--out", dir.join("plan").to_str().unwrap(), "--fmu-plan"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan = read_json(&dir.join("plan").join("fmu_plan.json"));
    for point in plan["points"].as_array().unwrap() {
        assert!(point["error"].as_str().unwrap().contains("controller_system"), "{point}");
    }
    assert!(stdout(&o).contains("2 points refused"), "{}", stdout(&o));
}
