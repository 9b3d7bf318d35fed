//! The sweep SPEC (JSON) and the plan it expands to: the base parameters, the varied paths,
//! the points (grid product or seeded Monte Carlo samples) and the laws. Every error in the
//! SPEC is found here, before any run.

use std::fmt;
use std::path::{Path, PathBuf};

use fbrms::params::{AnyRunParams, Scenario};
use fbrms::sim::scenario::{Case, FREE_VIBRATION_DURATION};
use fbrms::Law;
use serde::de::{MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use serde_json::Value;

use super::path::ParamPath;

/// Most runs (points times laws) one sweep may plan.
pub const MAX_RUNS: usize = 10_000_000;

/// A JSON object's entries in the order written (the columns follow the SPEC's order).
#[derive(Debug, Clone, Default)]
pub struct Ordered(pub Vec<(String, Value)>);

impl<'de> Deserialize<'de> for Ordered {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Ordered;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object of parameter paths")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Ordered, A::Error> {
                let mut entries = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, Value>()? {
                    entries.push((k, v));
                }
                Ok(Ordered(entries))
            }
        }
        d.deserialize_map(V)
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct MonteCarloSpec {
    samples: usize,
    seed: u64,
    vary: Ordered,
}

/// The SPEC as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    laws: Vec<String>,
    #[serde(default)]
    case: Option<String>,
    #[serde(default)]
    params: Option<PathBuf>,
    #[serde(default)]
    scenario: Option<String>,
    #[serde(default)]
    duration: Option<f64>,
    #[serde(default)]
    grid: Option<Ordered>,
    #[serde(default)]
    monte_carlo: Option<MonteCarloSpec>,
}

/// A Monte Carlo distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    Normal { mean: f64, sd: f64 },
    Uniform { lo: f64, hi: f64 },
    LogUniform { lo: f64, hi: f64 },
}

/// How the points were made.
#[derive(Debug, Clone, PartialEq)]
pub enum Design {
    /// The product of each path's values, the first path varying slowest.
    Grid { axes: Vec<Vec<f64>> },
    MonteCarlo { samples: usize, seed: u64, distributions: Vec<Distribution> },
}

/// Everything a sweep runs.
#[derive(Debug, Clone)]
pub struct Plan {
    pub laws: Vec<Law>,
    pub case: Case,
    /// `duration` of the SPEC, if given (else each point's own, or 60 s in free vibration).
    pub duration: Option<f64>,
    /// The scenario whose values the base parameters took (the SPEC's `scenario`, else
    /// chosen by the `params` file's model).
    pub scenario: Scenario,
    /// The base parameters as JSON (defaults, or the SPEC's `params` file).
    pub base: Value,
    pub paths: Vec<ParamPath>,
    pub design: Design,
    /// One value per path for each point.
    pub points: Vec<Vec<f64>>,
}

fn number(v: &Value, what: &str) -> Result<f64, String> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(format!("{what}: expected a finite number, got {v}")),
    }
}

/// `[v, ...]` or `"start:stop:count"` (count evenly spaced values, ends included).
fn grid_values(path: &str, v: &Value) -> Result<Vec<f64>, String> {
    let what = format!("grid `{path}`");
    let values = match v {
        Value::Array(items) => items.iter().map(|x| number(x, &what)).collect::<Result<Vec<_>, _>>()?,
        Value::String(s) => {
            let parts: Vec<&str> = s.split(':').collect();
            let [start, stop, count] = parts[..] else {
                return Err(format!("{what}: \"{s}\" is not \"start:stop:count\""));
            };
            let parse = |t: &str| t.trim().parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| format!("{what}: `{t}` in \"{s}\" is not a finite number"));
            let (start, stop) = (parse(start)?, parse(stop)?);
            let count = count.trim().parse::<usize>().map_err(|_| format!("{what}: the count `{count}` in \"{s}\" is not a whole number"))?;
            if count == 0 || (count == 1 && start != stop) {
                return Err(format!("{what}: \"{s}\" needs a count of at least 2 (or 1 with start = stop)"));
            }
            if count > MAX_RUNS {
                return Err(format!("{what}: {count} values is more than a sweep may run ({MAX_RUNS})"));
            }
            (0..count).map(|i| if i + 1 == count { stop } else { start + (stop - start) * i as f64 / (count - 1) as f64 }).collect()
        }
        other => return Err(format!("{what}: expected a list of numbers or \"start:stop:count\", got {other}")),
    };
    if values.is_empty() {
        return Err(format!("{what}: no values"));
    }
    Ok(values)
}

fn distribution(path: &str, v: &Value) -> Result<Distribution, String> {
    let what = format!("monte_carlo.vary `{path}`");
    let form = "{\"normal\": [mean, sd]}, {\"uniform\": [lo, hi]} or {\"log_uniform\": [lo, hi]}";
    let Some((kind, args)) = v.as_object().filter(|o| o.len() == 1).and_then(|o| o.iter().next()) else {
        return Err(format!("{what}: expected one of {form}, got {v}"));
    };
    let pair = match args.as_array().map(|a| a.as_slice()) {
        Some([a, b]) => (number(a, &what)?, number(b, &what)?),
        _ => return Err(format!("{what}: `{kind}` takes two numbers, got {args}")),
    };
    match kind.as_str() {
        "normal" if pair.1 >= 0.0 => Ok(Distribution::Normal { mean: pair.0, sd: pair.1 }),
        "normal" => Err(format!("{what}: the standard deviation {} must not be negative", pair.1)),
        "uniform" if pair.0 <= pair.1 => Ok(Distribution::Uniform { lo: pair.0, hi: pair.1 }),
        "log_uniform" if 0.0 < pair.0 && pair.0 <= pair.1 => Ok(Distribution::LogUniform { lo: pair.0, hi: pair.1 }),
        "uniform" | "log_uniform" => Err(format!("{what}: `{kind}` needs {}lo <= hi, got [{}, {}]", if kind == "log_uniform" { "0 < " } else { "" }, pair.0, pair.1)),
        other => Err(format!("{what}: unknown distribution `{other}` (expected {form})")),
    }
}

/// SplitMix64: small, fast, and simple to reproduce in any language.
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), 53 random bits.
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// One draw: normal by Box-Muller (two uniforms, the cosine branch), the others from one uniform.
    pub fn draw(&mut self, d: Distribution) -> f64 {
        match d {
            Distribution::Normal { mean, sd } => {
                let u1 = 1.0 - self.unit(); // (0, 1]
                let u2 = self.unit();
                mean + sd * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            }
            Distribution::Uniform { lo, hi } => lo + (hi - lo) * self.unit(),
            Distribution::LogUniform { lo, hi } => (lo.ln() + (hi.ln() - lo.ln()) * self.unit()).exp(),
        }
    }
}

fn parse_case(name: Option<&str>) -> Result<Case, String> {
    match name {
        None | Some("tracking") => Ok(Case::Tracking),
        Some("free-vibration" | "free_vibration") => Ok(Case::FreeVibration),
        Some(other) => Err(format!("unknown case `{other}` (expected \"tracking\" or \"free-vibration\")")),
    }
}

impl Plan {
    /// Parses and checks a SPEC; `spec_dir` is where a relative `params` file is looked up.
    pub fn from_json(text: &str, spec_dir: &Path) -> Result<Plan, String> {
        let spec: SpecFile = serde_json::from_str(text).map_err(|e| format!("SPEC: {e}"))?;
        if spec.laws.is_empty() {
            return Err("SPEC: `laws` is empty".into());
        }
        let mut laws = Vec::new();
        for name in &spec.laws {
            let law = Law::from_name(name).ok_or_else(|| format!("SPEC: unknown law `{name}` (expected {})", Law::ALL.map(Law::name).join(", ")))?;
            if laws.contains(&law) {
                return Err(format!("SPEC: law `{name}` is listed twice"));
            }
            laws.push(law);
        }
        let case = parse_case(spec.case.as_deref()).map_err(|e| format!("SPEC: {e}"))?;
        if let Some(d) = spec.duration {
            if !(d > 0.0 && d.is_finite()) {
                return Err(format!("SPEC: `duration` must be positive and finite, got {d}"));
            }
        }
        let scenario = match &spec.scenario {
            None => None,
            Some(name) => Some(Scenario::from_name(name).ok_or_else(|| format!("SPEC: unknown scenario `{name}` (expected {})", Scenario::ALL.map(Scenario::name).join(", ")))?),
        };
        let (scenario, base_params) = match &spec.params {
            None => AnyRunParams::load(None, scenario).map_err(|e| format!("SPEC: {e}"))?,
            Some(file) => {
                let path = if file.is_absolute() { file.clone() } else { spec_dir.join(file) };
                let text = std::fs::read_to_string(&path).map_err(|e| format!("SPEC: cannot read parameter file {}: {e}", path.display()))?;
                AnyRunParams::load_in(Some(&text), scenario, path.parent().unwrap_or(std::path::Path::new("."))).map(|(s, p, _)| (s, p)).map_err(|e| format!("SPEC: parameter file {}: {e}", path.display()))?
            }
        };
        let base = base_params.to_value();
        let (entries, design_of): (Vec<(String, Value)>, bool) = match (&spec.grid, &spec.monte_carlo) {
            (Some(g), None) => (g.0.clone(), true),
            (None, Some(mc)) => (mc.vary.0.clone(), false),
            (Some(_), Some(_)) => return Err("SPEC: give either `grid` or `monte_carlo`, not both".into()),
            (None, None) => return Err("SPEC: give a `grid` or a `monte_carlo` to sweep over".into()),
        };
        if entries.is_empty() {
            return Err("SPEC: no parameter paths to vary".into());
        }
        let mut paths = Vec::new();
        for (text, _) in &entries {
            let path = ParamPath::parse(text).map_err(|e| format!("SPEC: {e}"))?;
            path.check(&base).map_err(|e| format!("SPEC: {e}"))?;
            if paths.iter().any(|p: &ParamPath| p.text == path.text) {
                return Err(format!("SPEC: `{text}` is listed twice"));
            }
            paths.push(path);
        }
        let (design, points) = if design_of {
            let axes = entries.iter().map(|(p, v)| grid_values(p, v)).collect::<Result<Vec<_>, _>>().map_err(|e| format!("SPEC: {e}"))?;
            let count = axes.iter().try_fold(1usize, |n, a| n.checked_mul(a.len()).filter(|n| n.saturating_mul(laws.len()) <= MAX_RUNS));
            let Some(count) = count else {
                return Err(format!("SPEC: the grid has more runs than a sweep may run ({MAX_RUNS})"));
            };
            let mut points = Vec::with_capacity(count);
            for i in 0..count {
                let mut rest = i;
                let mut point = vec![0.0; axes.len()];
                for (k, axis) in axes.iter().enumerate().rev() {
                    point[k] = axis[rest % axis.len()];
                    rest /= axis.len();
                }
                points.push(point);
            }
            (Design::Grid { axes }, points)
        } else {
            let mc = spec.monte_carlo.as_ref().expect("matched above");
            if mc.samples == 0 || mc.samples.saturating_mul(laws.len()) > MAX_RUNS {
                return Err(format!("SPEC: monte_carlo.samples must be between 1 and {} for {} laws, got {}", MAX_RUNS / laws.len(), laws.len(), mc.samples));
            }
            let distributions = entries.iter().map(|(p, v)| distribution(p, v)).collect::<Result<Vec<_>, _>>().map_err(|e| format!("SPEC: {e}"))?;
            let mut rng = SplitMix64::new(mc.seed);
            let points = (0..mc.samples).map(|_| distributions.iter().map(|d| rng.draw(*d)).collect()).collect();
            (Design::MonteCarlo { samples: mc.samples, seed: mc.seed, distributions }, points)
        };
        Ok(Plan { laws, case, duration: spec.duration, scenario, base, paths, design, points })
    }

    /// The parameters of point `i`, validated, and the run's duration.
    pub fn params_at(&self, i: usize) -> Result<(AnyRunParams, f64), String> {
        let mut v = self.base.clone();
        for (path, &x) in self.paths.iter().zip(&self.points[i]) {
            path.set(&mut v, x)?;
        }
        let mut params = AnyRunParams::from_value(self.scenario.model(), v).map_err(|e| e.to_string())?;
        let duration = self.run_duration(&params);
        if self.case == Case::Tracking {
            params.set_duration(duration);
        }
        params.validate().map_err(|e| e.to_string())?;
        if params.dt() > duration {
            return Err(format!("the step dt = {} s is longer than the run ({duration} s)", params.dt()));
        }
        Ok((params, duration))
    }

    /// The base parameters (those of the SPEC's file or scenario), typed.
    pub fn base_params(&self) -> AnyRunParams {
        AnyRunParams::from_value(self.scenario.model(), self.base.clone()).expect("the base was written from parameters of its model")
    }

    /// How long a run with `params` lasts: the SPEC's `duration`, else the parameters' own
    /// (tracking) or the scenario's 60 s (free vibration).
    pub fn run_duration(&self, params: &AnyRunParams) -> f64 {
        match self.case {
            Case::Tracking => self.duration.unwrap_or(params.duration()),
            Case::FreeVibration => self.duration.unwrap_or(FREE_VIBRATION_DURATION),
        }
    }

    pub fn runs(&self) -> usize {
        self.points.len() * self.laws.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(text: &str) -> Result<Plan, String> {
        Plan::from_json(text, Path::new("."))
    }

    #[test]
    fn grid_is_the_product_in_spec_order_first_path_slowest() {
        let p = plan(r#"{"laws": ["bedp", "lqr"], "grid": {"gains.kp": [100, 200], "gains.lqr_weight": "1e-4:3e-4:3"}}"#).unwrap();
        assert_eq!(p.paths.iter().map(|p| p.text.as_str()).collect::<Vec<_>>(), ["gains.kp", "gains.lqr_weight"]);
        assert_eq!(p.points.len(), 6);
        assert_eq!(p.points[0], [100.0, 1e-4]);
        assert_eq!(p.points[2], [100.0, 3e-4]);
        assert_eq!(p.points[3], [200.0, 1e-4]);
        assert!((p.points[1][1] - 2e-4).abs() < 1e-18);
        assert_eq!(p.runs(), 12);
        let (params, duration) = p.params_at(4).unwrap();
        let fbrms::params::AnyRunParams::Planar(params) = params else { panic!("a planar SPEC gives planar points") };
        assert_eq!((params.gains.kp, duration), (200.0, 100.0));
    }

    #[test]
    fn monte_carlo_is_seeded_and_follows_its_distributions() {
        let text = r#"{"laws": ["lqr"], "monte_carlo": {"samples": 4000, "seed": 7, "vary": {
            "system.base_stiffness[0]": {"normal": [1748, 175]}, "system.links[2].mass": {"uniform": [400, 500]},
            "gains.lqr_weight": {"log_uniform": [1e-4, 1e-2]}}}}"#;
        let (a, b) = (plan(text).unwrap(), plan(text).unwrap());
        assert_eq!(a.points, b.points);
        let n = a.points.len() as f64;
        let mean = |k: usize| a.points.iter().map(|p| p[k]).sum::<f64>() / n;
        let sd0 = (a.points.iter().map(|p| (p[0] - 1748.0).powi(2)).sum::<f64>() / n).sqrt();
        assert!((mean(0) - 1748.0).abs() < 4.0 * 175.0 / n.sqrt() && (sd0 / 175.0 - 1.0).abs() < 0.05, "{} {sd0}", mean(0));
        assert!(a.points.iter().all(|p| (400.0..500.0).contains(&p[1]) && (1e-4..=1e-2).contains(&p[2])));
        // log-uniform: the log's mean is the middle decade.
        let log_mean = a.points.iter().map(|p| p[2].log10()).sum::<f64>() / n;
        assert!((log_mean + 3.0).abs() < 0.05, "{log_mean}");
        let other = plan(&text.replace("\"seed\": 7", "\"seed\": 8")).unwrap();
        assert_ne!(a.points, other.points);
    }

    #[test]
    fn spec_errors_are_refused_with_the_reason() {
        let err = |t: &str| plan(t).unwrap_err();
        assert!(err(r#"{"laws": ["lqr"], "grid": {"gains.kpp": [1]}}"#).contains("has no field `kpp`"));
        assert!(err(r#"{"laws": ["lqr"], "grid": {"gains.energy_gain": [1]}}"#).contains("list of 3 numbers"));
        assert!(err(r#"{"laws": ["lqrr"], "grid": {"gains.kp": [1]}}"#).contains("unknown law"));
        assert!(err(r#"{"laws": ["lqr"], "grid": {"gains.kp": ["a"]}}"#).contains("expected a finite number"));
        assert!(err(r#"{"laws": ["lqr"], "grid": {"gains.kp": "1:2"}}"#).contains("start:stop:count"));
        assert!(err(r#"{"laws": ["lqr"], "grid": {"gains.kp": "1:2:1"}}"#).contains("at least 2"));
        assert!(err(r#"{"laws": ["lqr"], "grid": {"gains.kp": "1:2:99999999999"}}"#).contains("more"));
        assert!(err(r#"{"laws": ["lqr"], "grid": {"gains.kp": [1]}, "monte_carlo": {"samples": 1, "seed": 1, "vary": {}}}"#).contains("not both"));
        assert!(err(r#"{"laws": ["lqr"], "monte_carlo": {"samples": 5, "seed": 1, "vary": {"gains.kp": {"normal": [1, -1]}}}}"#).contains("must not be negative"));
        assert!(err(r#"{"laws": ["lqr"], "monte_carlo": {"samples": 5, "seed": 1, "vary": {"gains.kp": {"log_uniform": [0, 1]}}}}"#).contains("0 < lo <= hi"));
        assert!(err(r#"{"laws": ["lqr"], "monte_carlo": {"samples": 5, "seed": 1, "vary": {"gains.kp": {"beta": [1, 2]}}}}"#).contains("unknown distribution"));
        assert!(err(r#"{"laws": ["lqr"], "grid": {"gains.kp": [1]}, "extra": 1}"#).contains("unknown field"));
        assert!(err(r#"{"laws": ["lqr"], "grid": {"gains.kp": [1]}, "duration": -1}"#).contains("positive"));
    }

    #[test]
    fn a_spatial_scenario_sweeps_paths_into_its_file() {
        let p = plan(r#"{"laws": ["bedp"], "scenario": "spatial7", "grid": {"system.joints[1].body.mass": [50, 60], "gains.energy_gain[3]": [1500], "trajectory.tilt": [0.2]}}"#).unwrap();
        assert_eq!(p.scenario, Scenario::Spatial7);
        let (AnyRunParams::Spatial(params), _) = p.params_at(1).unwrap() else { panic!("a spatial SPEC gives spatial points") };
        assert_eq!(params.system.joints[1].body.unwrap().mass, 60.0);
        assert_eq!((params.gains.energy_gain[3], params.trajectory.tilt), (1500.0, 0.2));
        // Everything else is spatial7's.
        assert_eq!(params.system.joints[3], fbrms::params::spatial::spatial7().joints[3]);
        let p = plan(r#"{"laws": ["lqr"], "scenario": "planar6", "grid": {"gains.kp": [100]}}"#).unwrap();
        assert_eq!(p.params_at(0).unwrap().0.arm_joints(), 3);
        let err = |t: &str| plan(t).unwrap_err();
        assert!(err(r#"{"laws": ["lqr"], "scenario": "spatial7", "grid": {"system.links[2].mass": [1]}}"#).contains("has no field `links`"));
        assert!(err(r#"{"laws": ["lqr"], "scenario": "spatial7", "grid": {"gains.energy_gain[6]": [1]}}"#).contains("index 6 is past the end"));
        assert!(err(r#"{"laws": ["lqr"], "scenario": "spatial8", "grid": {"gains.kp": [1]}}"#).contains("unknown scenario `spatial8`"));
    }

    #[test]
    fn a_point_with_invalid_parameters_is_an_error_of_that_point_only() {
        let p = plan(r#"{"laws": ["lqr"], "grid": {"system.links[2].mass": [450, -1]}}"#).unwrap();
        assert!(p.params_at(0).is_ok());
        assert!(p.params_at(1).unwrap_err().contains("mass"));
    }
}
