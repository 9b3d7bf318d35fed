//! `fbrms sweep SPEC --fmu-plan`: the sweep for a runner that holds only the closed-loop FMU
//! (`examples/python/sweep_dask.py`, fmpy in Dask workers). Writes `DIR/FBRMS.fmu` for the
//! SPEC's arm and `DIR/fmu_plan.json`: for every point the FMU values that make its run
//! (parameters, the case's reference and inputs), when to read which output, and how each
//! output becomes a `sweep.csv` column. The runner needs no knowledge of `RunParams`, the
//! cases or the metric keys, so its rows are `fbrms sweep`'s.
//!
//! Every point is checked before it is planned: its FMU values, written into the base
//! parameters through the FMU's own setters, must give back the point's `RunParams`
//! exactly. A SPEC that varies something the FMU cannot express (the controller's own model,
//! say) is refused with the path, instead of running something else.

use std::collections::BTreeMap;
use std::path::Path;

use fbrms::fmi::adapter::{FmuParams, ReferenceSource};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::resources::ResourceFile;
use fbrms::fmi::variables::{Causality, VarType};
use fbrms::multibody::planar::{Model, Mount};
use fbrms::sim::scenario::{self, Case};
use fbrms::params::AnyRunParams;
use fbrms::RunParams;
use serde_json::{json, Value};

use super::super::report::{self, MetricSource};
use super::super::run::Summary;
use super::spec::Plan;
use super::{run_spec, table as csv, write_json, Columns};
use crate::cli::CliError;

/// The FMU parameter that selects the law (an enumeration, set as an integer).
const LAW_VARIABLE: &str = "controller";
/// The enumeration that selects the reference.
const REFERENCE_SOURCE_VARIABLE: &str = "reference_source";

/// The values of the real parameters of `fmu`'s table (the closed loop's, for an arm of
/// `params`' size) in `params`, by name.
fn real_parameters(fmu: &Interface, params: &FmuParams) -> BTreeMap<String, f64> {
    fmu.variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter && matches!(v.ty, VarType::Real))
        .filter_map(|v| Some((v.name.clone(), v.get_parameter(params)?)))
        .collect()
}

/// The first field where two JSON values differ, as a path (`gains.kp`, `system.links[2].mass`).
fn first_difference(a: &Value, b: &Value, at: &str) -> Option<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            x.keys().chain(y.keys()).find_map(|k| first_difference(x.get(k).unwrap_or(&Value::Null), y.get(k).unwrap_or(&Value::Null), &if at.is_empty() { k.clone() } else { format!("{at}.{k}") }))
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x.iter().zip(y).enumerate().find_map(|(i, (p, q))| first_difference(p, q, &format!("{at}[{i}]"))),
        _ if a == b => None,
        _ => Some(at.to_string()),
    }
}

/// What the closed-loop FMU cannot hold of a run: the run's length (the master's stop time)
/// and the station (another FMU).
fn fmu_view(run: &AnyRunParams) -> Value {
    let mut run = run.clone();
    run.set_duration(0.0);
    run.take_station();
    run.to_value()
}

/// The FMU values of point `params` after checking that they express it completely; `fmu`
/// is the closed-loop FMU of the base parameters.
fn point_parameters(fmu: &Interface, params: &RunParams) -> Result<BTreeMap<String, f64>, String> {
    if params.controller_system.is_some() {
        return Err("`controller_system` (the controller's own model) is not a parameter of the closed-loop FMU, which has one system; sweep it with `fbrms sweep`, or couple the controller and plant FMUs".into());
    }
    let values = real_parameters(fmu, &FmuParams::from_run(params.clone()));
    // Written into the base through the FMU's own setters, the values must give the point back.
    let mut rebuilt = fmu.params.clone();
    let mut scratch = fmu.signals;
    for v in &fmu.variables {
        if let Some(x) = values.get(&v.name) {
            v.set(&mut rebuilt, &mut scratch, *x);
        }
    }
    match first_difference(&fmu_view(&rebuilt.run), &fmu_view(&params.clone().into()), "") {
        None => Ok(values),
        Some(path) => Err(format!("`{path}` is not a parameter of the closed-loop FMU: the FMU cannot run this point (use `fbrms sweep`)")),
    }
}

/// The plan of point `i`: its FMU values and when to read what, or why it cannot run.
fn plan_point(plan: &Plan, fmu: &Interface, base_values: &BTreeMap<String, f64>, metric_sets: &mut Vec<Vec<MetricSource>>, i: usize) -> Value {
    let values: Vec<String> = plan.points[i].iter().map(|v| csv::number(*v)).collect();
    let mut planned = || -> Result<Value, String> {
        let (any, duration) = plan.params_at(i)?;
        super::check_run_length(&any, duration)?;
        let AnyRunParams::Planar(params) = any.clone() else { return Err("the closed-loop FMU has the planar model only".into()) };
        if params.system.arm_links() != fmu.links() {
            return Err("a point cannot change the arm's number of links".into());
        }
        let mut reals = point_parameters(fmu, &params)?;
        let mut inputs = BTreeMap::new();
        let reference = match plan.case {
            Case::Tracking => ReferenceSource::FigureEight,
            Case::FreeVibration => {
                // The case's own start: the base deflected, the tip held where it starts.
                for (k, d) in params.free_vibration_deflection.iter().enumerate() {
                    reals.insert(fbrms::fmi::rows::indexed("q_b_start", k), *d);
                }
                let hold = fbrms::with_arm_links!(params.system.arm_links(), NM => {
                    Model::<NM>::new(&params.system).and_then(|model| Ok(scenario::tip_position(&model, &scenario::initial_state::<_, Mount, 3, NM>(&params, &params.free_vibration_deflection, &Mount::FIXED)?)))
                })
                .map_err(|e| e.to_string())?;
                inputs.insert("x_d".to_string(), hold.x);
                inputs.insert("y_d".to_string(), hold.y);
                ReferenceSource::External
            }
        };
        let spec = run_spec(plan, plan.laws[0], duration);
        let sources = report::metric_sources(&Summary::template(&any, spec));
        let set = metric_sets.iter().position(|s| *s == sources).unwrap_or_else(|| {
            metric_sets.push(sources);
            metric_sets.len() - 1
        });
        let mut checkpoints: Vec<f64> = spec.energy_checkpoints(params.trajectory.period);
        checkpoints.push(duration);
        checkpoints.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        // Only the values that differ from the base's are listed per point.
        let changed: BTreeMap<&String, f64> = reals.iter().filter(|(k, v)| base_values.get(*k) != Some(*v)).map(|(k, v)| (k, *v)).collect();
        Ok(json!({
            "stop_time": duration,
            "read_at": checkpoints,
            "reals": changed,
            "integers": {REFERENCE_SOURCE_VARIABLE: reference as i32},
            "inputs": inputs,
            "metric_set": set,
        }))
    };
    match planned() {
        Ok(Value::Object(mut entry)) => {
            entry.insert("point".into(), json!(i));
            entry.insert("values".into(), json!(values));
            Value::Object(entry)
        }
        Ok(_) => unreachable!("a plan entry is an object"),
        Err(message) => json!({"point": i, "values": values, "error": message}),
    }
}

/// Writes `out/FBRMS.fmu` and `out/fmu_plan.json`; runs nothing.
pub(super) fn write(plan: &Plan, columns: &Columns, spec_value: &Value, versions: &Value, out: &Path) -> Result<(), CliError> {
    let AnyRunParams::Planar(base) = plan.base_params() else {
        return Err(CliError(format!("--fmu-plan: the closed-loop FMU is built for the planar model only (spatial FMUs are future work); this SPEC's scenario is {}", plan.scenario)));
    };
    // The FMU has one system: a base with a controller model gives the FMU its plant's.
    let base = RunParams { controller_system: None, ..base };
    let interface = Interface::new(Kind::ClosedLoop, &base).map_err(|e| CliError(format!("the closed-loop FMU for the SPEC's base parameters: {e}")))?;
    let library = fbrms::fmi::package::find_library()?;
    let fmu = fbrms::fmi::package::build_fmu_from(&library, out, &interface, &ResourceFile::new(Kind::ClosedLoop, base))?;
    let base_values = real_parameters(&interface, &interface.params);
    let mut metric_sets = Vec::new();
    let points: Vec<Value> = (0..plan.points.len()).map(|i| plan_point(plan, &interface, &base_values, &mut metric_sets, i)).collect();
    let laws: Vec<Value> = plan.laws.iter().map(|l| json!({"name": l.name(), "code": l.code()})).collect();
    let document = json!({
        "spec": spec_value,
        "versions": versions,
        "fmu": fmu.file_name().map(|n| n.to_string_lossy().into_owned()),
        "guid": interface.guid(),
        // As the SPEC spells it.
        "case": match plan.case {
            Case::Tracking => "tracking",
            Case::FreeVibration => "free-vibration",
        },
        "columns": columns.header(),
        "paths": columns.paths,
        "laws": laws,
        "law_variable": LAW_VARIABLE,
        "base_reals": base_values,
        "metric_sets": metric_sets,
        "points": points,
    });
    write_json(&out.join("fmu_plan.json"), &document)?;
    let refused = points.iter().filter(|p| p.get("error").is_some()).count();
    println!("planned {} runs ({} points x {} laws, {refused} points refused) for {} in {}", plan.runs(), plan.points.len(), plan.laws.len(), fmu.display(), out.join("fmu_plan.json").display());
    Ok(())
}
