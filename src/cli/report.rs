//! The one place where run summaries become user-facing numbers: the metrics.json key
//! names (read by other tools, so keep them exact) and the printed tables. Converts the
//! library's SI figures to mm and mrad here and nowhere else.

use serde_json::{Map, Value};

use super::run::Summary;
use fbrms::sim::joint_limits::JointLimitFigures;
use fbrms::sim::scenario::Case;

const MM_PER_M: f64 = 1e3;
const MRAD_PER_RAD: f64 = 1e3;

/// Key of the paper's free-vibration object in metrics.json.
pub const FREE_VIBRATION_KEY: &str = "free_vibration";

/// A checkpoint time as it appears in key names: `40`, `100`, `2.5`.
pub fn seconds_label(t: f64) -> String {
    if t.fract() == 0.0 && t.abs() < 1e15 {
        format!("{}", t as i64)
    } else {
        format!("{t}")
    }
}

/// `base_energy_<t>s_J`.
pub fn energy_key(t: f64) -> String {
    format!("base_energy_{}s_J", seconds_label(t))
}

fn number(v: f64) -> Value {
    // Summaries are checked finite before they get here; from_f64 only fails on NaN/inf.
    serde_json::Number::from_f64(v).map(Value::Number).unwrap_or(Value::Null)
}

/// One metrics.json key of a run: its unit's scale from SI, and for each of its values (one,
/// or a list's entries) the SI figure and the closed-loop FMU output that reports it, read at
/// an energy checkpoint (`Some(t)`) or at the run's end.
struct Metric {
    key: String,
    scale: f64,
    listed: bool,
    values: Vec<(f64, String, Option<f64>)>,
}

/// Every metric of the run `s`, tracking keys or free-vibration keys by its case, sorted by
/// key (the order of metrics.json and of the sweep's columns): the one list that the JSON,
/// the columns and the FMU sources are all read from.
fn metrics(s: &Summary) -> Vec<Metric> {
    use fbrms::fmi::rows::{indexed, metric_outputs as out};
    let one = |key: &str, scale: f64, si: f64, output: &str, at: Option<f64>| Metric { key: key.to_string(), scale, listed: false, values: vec![(si, output.to_string(), at)] };
    let mut list = Vec::new();
    if s.spec.case == Case::Tracking {
        list.push(one("rms_error_mm", MM_PER_M, s.rms_error, out::RMS_TRACKING_ERROR, None));
        list.push(one("max_error_mm", MM_PER_M, s.max_error, out::MAX_TRACKING_ERROR, None));
        list.push(one("peak_base_translation_mm", MM_PER_M, s.peak_base_translation, out::PEAK_BASE_TRANSLATION, None));
        list.push(one("peak_base_rotation_mrad", MRAD_PER_RAD, s.peak_base_rotation, out::PEAK_BASE_ROTATION, None));
        let torques = s.peak_torque.iter().enumerate().map(|(i, &v)| (v, indexed(out::PEAK_TAU, i), None)).collect();
        list.push(Metric { key: "peak_torque_Nm".into(), scale: 1.0, listed: true, values: torques });
    }
    for &(t, e) in &s.base_energy_at {
        list.push(one(&energy_key(t), 1.0, e, out::BASE_ENERGY, Some(t)));
    }
    list.push(one("base_energy_integral_Js", 1.0, s.base_energy_integral, out::BASE_ENERGY_INTEGRAL, None));
    list.sort_by(|a, b| a.key.cmp(&b.key));
    list
}

impl Metric {
    /// `(column, value, source)` per value: the key, or `key[i]` for a list's entries.
    fn columns(self) -> impl Iterator<Item = (String, f64, String, Option<f64>)> {
        let (key, scale, listed) = (self.key, self.scale, self.listed);
        self.values.into_iter().enumerate().map(move |(i, (si, output, at))| (if listed { format!("{key}[{i}]") } else { key.clone() }, si * scale, output, at))
    }
}

/// Key of the joint-limit report in a run's metrics (only for an arm that states limits).
pub const JOINT_LIMITS_KEY: &str = "joint_limits";

/// The metrics object of one run: tracking keys or free-vibration keys by its case, and
/// `joint_limits` for an arm that states limits.
pub fn summary_json(s: &Summary) -> Value {
    let mut object: Map<String, Value> = metrics(s)
        .into_iter()
        .map(|m| {
            let value = if m.listed { Value::Array(m.values.iter().map(|(si, _, _)| number(si * m.scale)).collect()) } else { number(m.values[0].0 * m.scale) };
            (m.key, value)
        })
        .collect();
    if let Some(joints) = &s.joint_limits {
        object.insert(JOINT_LIMITS_KEY.into(), Value::Array(joints.iter().enumerate().map(|(i, j)| joint_limit_json(i, j)).collect()));
    }
    Value::Object(object)
}

/// One joint's entry of `joint_limits`: SI units, `null` where the joint states no such
/// limit (and for `first_crossing_s` when the angle never left its range).
fn joint_limit_json(index: usize, j: &JointLimitFigures) -> Value {
    let optional = |v: Option<f64>| v.map_or(Value::Null, number);
    let entries = [
        ("joint", Value::from(index + 1)),
        ("peak_torque_Nm", number(j.peak_torque)),
        ("effort_limit_Nm", optional(j.limits.effort)),
        ("effort_ratio", optional(j.effort_ratio())),
        ("effort_crossed", Value::Bool(j.effort_crossed())),
        ("lower_limit_rad", optional(j.limits.lower)),
        ("upper_limit_rad", optional(j.limits.upper)),
        ("position_crossed", Value::Bool(j.position_crossed())),
        ("first_crossing_s", optional(j.first_crossing)),
        ("worst_excess_rad", number(j.worst_excess)),
        ("peak_velocity_rad_s", number(j.peak_velocity)),
        ("velocity_limit_rad_s", optional(j.limits.velocity)),
        ("velocity_ratio", optional(j.velocity_ratio())),
        ("velocity_crossed", Value::Bool(j.velocity_crossed())),
    ];
    Value::Object(entries.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
}

/// The printed block of the joint-limit report: one row per joint, `-` where the joint
/// states no such limit; nothing for an arm without limits.
pub fn joint_limits_table(s: &Summary) -> Option<String> {
    let joints = s.joint_limits.as_ref()?;
    let header: Vec<String> = ["joint", "peak |tau| N m", "effort N m", "|tau|/effort", "range rad", "outside the range", "peak |qd| rad/s", "limit rad/s", "|qd|/limit"].map(String::from).to_vec();
    let or_dash = |v: Option<f64>| v.map_or("-".to_string(), significant);
    let ratio = |r: Option<f64>, crossed: bool| r.map_or("-".to_string(), |r| if crossed { format!("{} over", significant(r)) } else { significant(r) });
    let rows: Vec<Vec<String>> = joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let range = match (j.limits.lower, j.limits.upper) {
                (None, None) => "-".to_string(),
                (lower, upper) => format!("{} .. {}", lower.map_or("-inf".into(), significant), upper.map_or("inf".into(), significant)),
            };
            let outside = match j.first_crossing {
                None => if range == "-" { "-".to_string() } else { "no".to_string() },
                Some(t) => format!("from {} s, worst {} rad", significant(t), significant(j.worst_excess)),
            };
            vec![
                format!("{}", i + 1),
                // Significant digits: a light arm's torques are far below 0.1 N m.
                significant(j.peak_torque),
                or_dash(j.limits.effort),
                ratio(j.effort_ratio(), j.effort_crossed()),
                range,
                outside,
                significant(j.peak_velocity),
                or_dash(j.limits.velocity),
                ratio(j.velocity_ratio(), j.velocity_crossed()),
            ]
        })
        .collect();
    Some(format!("Joint limits (reported, not enforced):\n{}", table(&header, &rows)))
}

/// The metrics of one run as flat `(column, value)` pairs: the metrics.json keys in their
/// order there, a list's entries as `key[i]` (the sweep's CSV columns).
pub fn metric_columns(s: &Summary) -> Vec<(String, f64)> {
    metrics(s).into_iter().flat_map(Metric::columns).map(|(column, value, _, _)| (column, value)).collect()
}

/// Where one metric column comes from in the closed-loop FMU (`FBRMS.fmu`): the output
/// `output` read at time `at` (an energy checkpoint; `None`: at the run's end), times `scale`
/// (the unit conversion [`summary_json`] applies), so that a runner holding only the FMU
/// (`examples/python/sweep_dask.py`) produces the columns of [`metric_columns`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MetricSource {
    pub column: String,
    pub output: String,
    pub scale: f64,
    pub at: Option<f64>,
}

/// The sources of [`metric_columns`]' columns for a run of `s`'s shape, in the same order.
pub fn metric_sources(s: &Summary) -> Vec<MetricSource> {
    metrics(s)
        .into_iter()
        .flat_map(|m| {
            let scale = m.scale;
            m.columns().map(move |(column, _, output, at)| MetricSource { column, output, scale, at })
        })
        .collect()
}

/// `{"<law>": {...}}` for the given runs.
pub fn laws_json(summaries: &[Summary]) -> Map<String, Value> {
    summaries.iter().map(|s| (s.spec.law.name().to_string(), summary_json(s))).collect()
}

/// The paper job's metrics.json: tracking runs keyed by law, free vibration under its own key.
pub fn paper_json(tracking: &[Summary], free_vibration: &[Summary]) -> Value {
    let mut root = laws_json(tracking);
    root.insert(FREE_VIBRATION_KEY.into(), Value::Object(laws_json(free_vibration)));
    Value::Object(root)
}

/// About four significant digits, switching to exponent form for very small or large values.
fn significant(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let magnitude = v.abs().log10().floor();
    if (-3.0..5.0).contains(&magnitude) {
        let decimals = (3.0 - magnitude).max(0.0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// Right-aligned columns under a header, the first column left-aligned.
fn table(header: &[String], rows: &[Vec<String>]) -> String {
    let widths: Vec<usize> = (0..header.len()).map(|c| rows.iter().map(|r| r[c].len()).chain([header[c].len()]).max().unwrap_or(0)).collect();
    let line = |cells: &[String]| -> String {
        let parts: Vec<String> = cells.iter().enumerate().map(|(c, cell)| if c == 0 { format!("{cell:<w$}", w = widths[c]) } else { format!("{cell:>w$}", w = widths[c]) }).collect();
        parts.join("  ").trim_end().to_string()
    };
    let mut out = line(header);
    out.push('\n');
    out.push_str(&"-".repeat(widths.iter().sum::<usize>() + 2 * (widths.len() - 1)));
    out.push('\n');
    for r in rows {
        out.push_str(&line(r));
        out.push('\n');
    }
    out
}

fn energy_headers(s: &Summary) -> Vec<String> {
    s.base_energy_at.iter().map(|(t, _)| format!("E_b({} s) J", seconds_label(*t))).collect()
}

/// The tracking comparison: one row per law.
pub fn tracking_table(summaries: &[Summary]) -> String {
    let Some(first) = summaries.first() else { return String::new() };
    let mut header: Vec<String> = ["law", "RMS err mm", "max err mm", "base transl mm", "base rot mrad"].map(String::from).to_vec();
    header.extend(energy_headers(first));
    header.push(format!("int E_b 0-{} s J s", seconds_label(first.spec.duration)));
    header.push("peak |tau| N m".into());
    let rows: Vec<Vec<String>> = summaries
        .iter()
        .map(|s| {
            let mut row = vec![
                s.spec.law.info().table_label(),
                format!("{:.4}", s.rms_error * MM_PER_M),
                format!("{:.4}", s.max_error * MM_PER_M),
                significant(s.peak_base_translation * MM_PER_M),
                significant(s.peak_base_rotation * MRAD_PER_RAD),
            ];
            row.extend(s.base_energy_at.iter().map(|(_, e)| significant(*e)));
            row.push(significant(s.base_energy_integral));
            row.push(s.peak_torque.iter().map(|t| format!("{t:.1}")).collect::<Vec<_>>().join(" / "));
            row
        })
        .collect();
    table(&header, &rows)
}

/// The free-vibration comparison: base energy at the checkpoints and its integral.
pub fn free_vibration_table(summaries: &[Summary]) -> String {
    let Some(first) = summaries.first() else { return String::new() };
    let mut header = vec!["law".to_string()];
    header.extend(energy_headers(first));
    header.push(format!("int E_b 0-{} s J s", seconds_label(first.spec.duration)));
    let rows: Vec<Vec<String>> = summaries
        .iter()
        .map(|s| {
            let mut row = vec![s.spec.law.info().table_label()];
            row.extend(s.base_energy_at.iter().map(|(_, e)| significant(*e)));
            row.push(significant(s.base_energy_integral));
            row
        })
        .collect();
    table(&header, &rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::run::RunSpec;
    use fbrms::Law;

    fn summary(case: Case, checkpoints: &[(f64, f64)]) -> Summary {
        Summary {
            spec: RunSpec { case, law: Law::Lqr, duration: checkpoints.last().unwrap().0, output_interval: 0.01 },
            rms_error: 0.000322,
            max_error: 0.001,
            peak_base_translation: 0.25,
            peak_base_rotation: 0.012,
            base_energy_at: checkpoints.to_vec(),
            base_energy_integral: 12.5,
            peak_torque: vec![100.0, 50.0, 25.0],
            joint_limits: None,
        }
    }

    #[test]
    fn tracking_keys_are_exact_and_converted_to_mm_and_mrad() {
        let v = summary_json(&summary(Case::Tracking, &[(40.0, 1.0), (100.0, 0.5)]));
        let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
        let mut expected =
            ["rms_error_mm", "max_error_mm", "peak_base_translation_mm", "peak_base_rotation_mrad", "base_energy_40s_J", "base_energy_100s_J", "base_energy_integral_Js", "peak_torque_Nm"];
        expected.sort();
        assert_eq!(keys, expected);
        assert!((v["rms_error_mm"].as_f64().unwrap() - 0.322).abs() < 1e-12);
        assert!((v["peak_base_rotation_mrad"].as_f64().unwrap() - 12.0).abs() < 1e-12);
        assert_eq!(v["peak_torque_Nm"].as_array().unwrap().len(), 3);
    }

    #[test]
    fn every_metric_column_has_an_fmu_source_in_the_same_order() {
        for s in [summary(Case::Tracking, &[(40.0, 1.0), (100.0, 0.5)]), summary(Case::Tracking, &[(2.5, 1.0)]), summary(Case::FreeVibration, &[(0.0, 2.0), (40.0, 1.0), (60.0, 0.5)])] {
            let columns: Vec<String> = metric_columns(&s).into_iter().map(|(c, _)| c).collect();
            let sources = metric_sources(&s);
            assert_eq!(sources.iter().map(|m| m.column.clone()).collect::<Vec<_>>(), columns);
            for m in &sources {
                let value = metric_columns(&s).into_iter().find(|(c, _)| *c == m.column).unwrap().1;
                // The summary's SI figure the source reads, scaled, is the column's value.
                let si = match m.output.as_str() {
                    "rms_tracking_error" => s.rms_error,
                    "max_tracking_error" => s.max_error,
                    "peak_base_translation" => s.peak_base_translation,
                    "peak_base_rotation" => s.peak_base_rotation,
                    "base_energy_integral" => s.base_energy_integral,
                    "base_energy" => s.base_energy_at.iter().find(|(t, _)| Some(*t) == m.at).unwrap().1,
                    tau => s.peak_torque[tau.trim_start_matches("peak_tau[").trim_end_matches(']').parse::<usize>().unwrap() - 1],
                };
                assert_eq!(si * m.scale, value, "{}", m.column);
            }
        }
    }

    #[test]
    fn free_vibration_keys_and_fractional_times() {
        let v = summary_json(&summary(Case::FreeVibration, &[(0.0, 2.0), (2.5, 1.0)]));
        let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
        assert_eq!(keys, ["base_energy_0s_J", "base_energy_2.5s_J", "base_energy_integral_Js"]);
    }

    #[test]
    fn joint_limits_are_listed_per_joint_with_null_for_no_limit() {
        use fbrms::params::spatial::JointLimits;
        let mut s = summary(Case::Tracking, &[(40.0, 1.0), (100.0, 0.5)]);
        assert!(joint_limits_table(&s).is_none());
        let limited = JointLimits { lower: Some(-1.0), upper: Some(1.0), effort: Some(80.0), velocity: Some(2.0) };
        s.joint_limits = Some(vec![
            JointLimitFigures { limits: limited, peak_torque: 100.0, peak_velocity: 1.0, first_crossing: Some(2.5), worst_excess: 0.25 },
            JointLimitFigures { limits: JointLimits::default(), peak_torque: 50.0, peak_velocity: 3.0, first_crossing: None, worst_excess: 0.0 },
        ]);
        let v = summary_json(&s);
        let joints = v[JOINT_LIMITS_KEY].as_array().unwrap();
        assert_eq!(joints[0]["joint"], 1);
        assert_eq!(joints[0]["effort_ratio"].as_f64(), Some(1.25));
        assert_eq!(joints[0]["effort_crossed"], true);
        assert_eq!(joints[0]["first_crossing_s"].as_f64(), Some(2.5));
        assert_eq!(joints[0]["velocity_crossed"], false);
        assert!(joints[1]["effort_limit_Nm"].is_null() && joints[1]["effort_ratio"].is_null() && joints[1]["first_crossing_s"].is_null());
        assert_eq!(joints[1]["position_crossed"], false);
        let table = joint_limits_table(&s).unwrap();
        assert!(table.contains("1.250 over") && table.contains("from 2.500 s, worst 0.2500 rad"), "{table}");
        // The other keys are those of a run without limits.
        let mut plain = summary_json(&summary(Case::Tracking, &[(40.0, 1.0), (100.0, 0.5)]));
        plain.as_object_mut().unwrap().insert(JOINT_LIMITS_KEY.into(), v[JOINT_LIMITS_KEY].clone());
        assert_eq!(plain, v);
    }

    #[test]
    fn significant_digits() {
        assert_eq!(significant(0.0), "0");
        assert_eq!(significant(12.3456), "12.35");
        assert_eq!(significant(0.0123456), "0.01235");
        assert_eq!(significant(1234567.0), "1.235e6");
    }
}
