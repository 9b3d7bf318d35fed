//! `fbrms paper`: the full scenario job, its metrics.json, series and figures, and its
//! refusal to report anything when a run fails.

use std::path::Path;

use serde_json::Value;

#[path = "common/cli.rs"]
mod cli;
use cli::*;

const LAWS: [&str; 5] = ["none", "mbdf", "bedp", "lqr", "coupled"];

fn csv_rows(path: &Path) -> (String, usize) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    (header, lines.count())
}

/// The whole scenario: 5 x 100 s tracking plus 5 x 60 s free vibration, about 2 s of CPU in
/// release. A debug build simulates some thirty times slower, so there it is left out.
#[test]
#[cfg_attr(debug_assertions, ignore = "simulates 800 s; run with --release")]
fn paper_writes_exact_metrics_series_and_figures() {
    let out = scratch("cli_paper", "full");
    let o = fbrms(&["paper", "--out", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let json: Value = serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let mut top: Vec<&str> = LAWS.to_vec();
    top.push("free_vibration");
    assert_eq!(sorted_keys(&json), sorted(&top));
    let tracking_keys =
        sorted(&["rms_error_mm", "max_error_mm", "peak_base_translation_mm", "peak_base_rotation_mrad", "base_energy_40s_J", "base_energy_100s_J", "base_energy_integral_Js", "peak_torque_Nm"]);
    let free_keys = sorted(&["base_energy_0s_J", "base_energy_40s_J", "base_energy_60s_J", "base_energy_integral_Js"]);
    assert_eq!(sorted_keys(&json["free_vibration"]), sorted(&LAWS));
    for law in LAWS {
        let m = &json[law];
        assert_eq!(sorted_keys(m), tracking_keys, "{law}");
        assert_eq!(m["peak_torque_Nm"].as_array().unwrap().len(), 3);
        // The scenario's claim, which the numbers must bear out for every law: tracking well under 1 mm RMS.
        let rms = m["rms_error_mm"].as_f64().unwrap();
        assert!(rms > 0.0 && rms < 1.0, "{law}: {rms} mm");
        assert_eq!(sorted_keys(&json["free_vibration"][law]), free_keys, "{law}");
        // Every law starts the free vibration from the same deflection at rest.
        assert_eq!(json["free_vibration"][law]["base_energy_0s_J"], json["free_vibration"]["none"]["base_energy_0s_J"]);
        // The table prints that law's RMS error as written to the file.
        assert!(stdout.contains(&format!("{rms:.4}")), "{law}: {stdout}");

        let (header, rows) = csv_rows(&out.join(format!("{law}.csv")));
        assert!(header.starts_with("t_s,x_b_m,y_b_m,th_b_rad"));
        assert_eq!(rows, 10_001, "{law}: 0..=100 s every 10 ms");
        let (_, rows) = csv_rows(&out.join(format!("free_vibration_{law}.csv")));
        assert_eq!(rows, 6_001, "{law}: 0..=60 s every 10 ms");
    }
    for figure in ["fig3_xy_path", "fig4_base_translation", "fig5_base_rotation", "fig6_base_energy", "fig7_base_energy_integral", "free_vibration_base_energy", "free_vibration_base_energy_integral"]
    {
        let svg = std::fs::read_to_string(out.join(format!("{figure}.svg"))).unwrap_or_else(|e| panic!("{figure}: {e}"));
        assert!(svg.starts_with("<svg"), "{figure}");
        for label in ["MBDF", "BEDP", "LQR", "NONE", "COUPLED"] {
            assert!(svg.contains(label), "{figure} lacks the legend entry {label}");
        }
        assert!(svg.matches("<polyline").count() >= 5, "{figure} has too few curves");
    }
    // The planar headings as they always read; every law runs, so none is left out.
    assert!(stdout.starts_with("Tracking: figure-eight 40 s, then hold; 100 s at dt = 0.001 s, 3 links\n"), "{stdout}");
    assert!(stdout.contains("\nFree vibration: base released from (10 mm, 10 mm, 1 mrad), tip held; 60 s\n"), "{stdout}");
    assert!(!stdout.contains("left out"));
    // A 2-row task has Fig. 3 in its one plane.
    assert!(!out.join("fig3_xz_path.svg").exists() && !out.join("fig3_yz_path.svg").exists());
    for heading in ["Tracking", "Free vibration", "NONE", "MBDF", "BEDP", "LQR", "COUPLED (beyond the paper)", "metrics.json"] {
        assert!(stdout.contains(heading), "{heading} missing from the output");
    }
}

#[test]
fn paper_fails_as_a_whole_when_a_run_fails_and_reports_nothing() {
    let out = scratch("cli_paper", "unreachable");
    let params = out.join("params.json");
    std::fs::write(&params, r#"{"trajectory": {"amplitude_x": 0.5, "amplitude_y": 1.0}}"#).unwrap();
    let o = fbrms(&["paper", "--params", params.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("unreachable at t = "), "{stderr}");
    assert!(stderr.lines().last().unwrap().starts_with("error: "), "{stderr}");
    assert!(!out.join("metrics.json").exists());
    assert!(!out.join("fig4_base_translation.svg").exists());
    assert!(o.stdout.is_empty(), "a failed job prints no table: {}", String::from_utf8_lossy(&o.stdout));
}
