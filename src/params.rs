//! Serializable parameters: the physical system, the controller gains and a whole run.
//! Defaults are the reference scenario (paper Table I and Section V, with the corrections
//! of the scenario specification). Everything is in SI units, angles in radians.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::{check_all_finite, check_finite, g, Error, Result};
use crate::limits::{self, Range};

/// One rigid body of the planar chain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyParams {
    /// Mass, kg.
    pub mass: f64,
    /// Moment of inertia about the body's own centre of mass, kg m^2.
    pub inertia: f64,
    /// Distance from the proximal joint to the distal joint (or tip), m.
    pub length: f64,
    /// Distance from the proximal joint to the centre of mass, along the body axis, m.
    pub com: f64,
}

impl BodyParams {
    pub(crate) fn validate(&self, name: impl std::fmt::Display) -> Result<()> {
        for (field, v) in [("mass", self.mass), ("inertia", self.inertia), ("length", self.length), ("com", self.com)] {
            if !v.is_finite() {
                return Err(Error::NonFinite { name: format!("{name}.{field}") });
            }
        }
        for (field, v, range) in [("mass", self.mass, limits::MASS), ("inertia", self.inertia, limits::INERTIA), ("length", self.length, limits::LENGTH)] {
            if v <= 0.0 {
                return Err(Error::InvalidParameter { name: format!("{name}.{field}"), reason: format!("must be positive, got {}", g(v)) });
            }
            range.check(format_args!("{name}.{field}"), v)?;
        }
        if !(0.0..=self.length).contains(&self.com) {
            return Err(Error::InvalidParameter {
                name: format!("{name}.com"),
                reason: format!("centre of mass {} m lies outside the body [0, {}] m", g(self.com), g(self.length)),
            });
        }
        Ok(())
    }
}

/// The physical system: spring base and the arm's links.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SystemParams {
    /// The flexible base body, from its spring-mounted root to the arm's first joint.
    pub base: BodyParams,
    /// The arm's links, proximal first. Their number is `N_m`.
    pub links: Vec<BodyParams>,
    /// Base spring stiffness `K_b = diag(k_x, k_y, k_theta)`: N/m, N/m, N m/rad.
    pub base_stiffness: [f64; 3],
    /// Base viscous damping `D_b = diag(...)`: N s/m, N s/m, N m s/rad.
    pub base_damping: [f64; 3],
}

impl Default for SystemParams {
    fn default() -> Self {
        let body = |mass, inertia, length, com| BodyParams { mass, inertia, length, com };
        SystemParams {
            base: body(490.35, 87.56, 1.006, 0.700),
            links: vec![
                body(55.67, 49.52, 2.080, 1.040),
                body(91.93, 74.91, 2.080, 0.780),
                body(456.53, 80.11, 0.862, 0.475),
            ],
            base_stiffness: [1748.0, 751.0, 39321.0],
            base_damping: [0.0, 0.0, 0.0],
        }
    }
}

impl SystemParams {
    /// Checks every number; `Model::new` calls this.
    pub fn validate(&self) -> Result<()> {
        self.base.validate("base")?;
        if self.links.len() < 2 {
            return Err(Error::InvalidParameter {
                name: "links".into(),
                reason: format!("the arm needs at least 2 links for a 2-D task, got {}", self.links.len()),
            });
        }
        for (i, link) in self.links.iter().enumerate() {
            link.validate(format_args!("links[{i}]"))?;
        }
        check_all_finite("base_stiffness", &self.base_stiffness)?;
        check_all_finite("base_damping", &self.base_damping)?;
        for (name, values) in [("base_stiffness", &self.base_stiffness), ("base_damping", &self.base_damping)] {
            if let Some(v) = values.iter().find(|v| **v < 0.0) {
                return Err(Error::InvalidParameter { name: name.into(), reason: format!("must not be negative, got {}", g(*v)) });
            }
            check_all_in(name, values, limits::COEFFICIENT)?;
        }
        Ok(())
    }

    /// Number of arm joints `N_m`.
    pub fn arm_links(&self) -> usize {
        self.links.len()
    }

    /// Parses JSON as [`RunParams::from_json`] does and validates it.
    pub fn from_json(text: &str) -> Result<Self> {
        let params: SystemParams = parse_json(text)?;
        params.validate()?;
        Ok(params)
    }
}

/// Controller gains (paper Sections III-IV).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GainParams {
    /// Task position gain, `K_p = kp I`, 1/s^2.
    pub kp: f64,
    /// Task velocity gain, `K_d = kd I`, 1/s.
    pub kd: f64,
    /// Joint-space damping of the self-motion, `D_mc = diag(...)`, N m s/rad, one per joint.
    pub joint_damping: Vec<f64>,
    /// BEDP's base damping gain `G = diag(...)`: N s/m, N s/m, N m s/rad.
    pub energy_gain: [f64; 3],
    /// LQR's reaction weight `W = w I` (eq 33), in 1/(N^2 s) so that `u^T W u` is J/s like the state term.
    pub lqr_weight: f64,
    /// COUPLED's weight `q_phi` on the self-motion's displacement from the start posture,
    /// J/rad^2 (its cost `z^T Q z + r u^T u` is in J, twice the base energy plus the anchor).
    pub coupled_posture_weight: f64,
    /// COUPLED's weight `q_phidot` on the self-motion's rate, J s^2/rad^2.
    pub coupled_posture_rate_weight: f64,
    /// COUPLED's weight `r` on its input, the null-space acceleration `u` (rad/s^2), J s^4/rad^2.
    pub coupled_input_weight: f64,
    /// Time between COUPLED's re-linearisations of the closed loop (and Riccati updates), s;
    /// 0 re-linearises at every evaluation.
    pub coupled_refresh_period: f64,
    /// Scale of COUPLED's feedforward of the reference's drift, dimensionless in [0, 1]: 1 the
    /// quasi-static optimum, 0 the regulator alone.
    pub coupled_feedforward: f64,
}

impl Default for GainParams {
    fn default() -> Self {
        GainParams {
            kp: 200.0,
            kd: 14.14,
            joint_damping: vec![195.0, 130.0, 104.0],
            energy_gain: [1500.0, 1000.0, 500.0],
            lqr_weight: 1e-3,
            coupled_posture_weight: 50.0,
            coupled_posture_rate_weight: 10.0,
            coupled_input_weight: 0.1,
            coupled_refresh_period: 0.02,
            coupled_feedforward: 1.0,
        }
    }
}

impl GainParams {
    /// Checks the gains against an arm of `arm_links` joints.
    pub fn validate(&self, arm_links: usize) -> Result<()> {
        check_finite("kp", self.kp)?;
        check_finite("kd", self.kd)?;
        check_all_finite("joint_damping", &self.joint_damping)?;
        check_all_finite("energy_gain", &self.energy_gain)?;
        check_finite("lqr_weight", self.lqr_weight)?;
        for (name, v) in self.coupled_weights() {
            check_finite(name, v)?;
        }
        if self.kp <= 0.0 || self.kd <= 0.0 {
            return Err(Error::InvalidParameter {
                name: if self.kp <= 0.0 { "kp" } else { "kd" }.into(),
                reason: "task gains must be positive for stable tracking".into(),
            });
        }
        if self.joint_damping.len() != arm_links {
            return Err(Error::WrongSize { name: "joint_damping".into(), expected: arm_links, got: self.joint_damping.len() });
        }
        if let Some(v) = self.joint_damping.iter().find(|v| **v < 0.0) {
            return Err(Error::InvalidParameter { name: "joint_damping".into(), reason: format!("must not be negative, got {}", g(*v)) });
        }
        if let Some(v) = self.energy_gain.iter().find(|v| **v < 0.0) {
            return Err(Error::InvalidParameter { name: "energy_gain".into(), reason: format!("must not be negative, got {}", g(*v)) });
        }
        if self.lqr_weight <= 0.0 {
            return Err(Error::InvalidParameter { name: "lqr_weight".into(), reason: "W must be positive definite".into() });
        }
        // q_phi > 0: the self-motion is a free integrator, which the Riccati solution must see (detectability).
        for (name, v, must) in [
            ("coupled_posture_weight", self.coupled_posture_weight, "positive (the self-motion must be weighted)"),
            ("coupled_input_weight", self.coupled_input_weight, "positive (R must be positive definite)"),
        ] {
            if v <= 0.0 {
                return Err(Error::InvalidParameter { name: name.into(), reason: format!("must be {must}, got {}", g(v)) });
            }
        }
        for (name, v) in [("coupled_posture_rate_weight", self.coupled_posture_rate_weight), ("coupled_refresh_period", self.coupled_refresh_period)] {
            if v < 0.0 {
                return Err(Error::InvalidParameter { name: name.into(), reason: format!("must not be negative, got {}", g(v)) });
            }
        }
        if !(0.0..=1.0).contains(&self.coupled_feedforward) {
            return Err(Error::InvalidParameter { name: "coupled_feedforward".into(), reason: format!("must be in [0, 1], got {}", g(self.coupled_feedforward)) });
        }
        limits::COEFFICIENT.check("kp", self.kp)?;
        limits::COEFFICIENT.check("kd", self.kd)?;
        check_all_in("joint_damping", &self.joint_damping, limits::COEFFICIENT)?;
        check_all_in("energy_gain", &self.energy_gain, limits::COEFFICIENT)?;
        limits::LQR_WEIGHT.check("lqr_weight", self.lqr_weight)?;
        for (name, v) in [
            ("coupled_posture_weight", self.coupled_posture_weight),
            ("coupled_posture_rate_weight", self.coupled_posture_rate_weight),
            ("coupled_input_weight", self.coupled_input_weight),
        ] {
            limits::COEFFICIENT.check(name, v)?;
        }
        limits::TIME.check("coupled_refresh_period", self.coupled_refresh_period.max(limits::TIME.min))
    }

    fn coupled_weights(&self) -> [(&'static str, f64); 5] {
        [
            ("coupled_feedforward", self.coupled_feedforward),
            ("coupled_posture_weight", self.coupled_posture_weight),
            ("coupled_posture_rate_weight", self.coupled_posture_rate_weight),
            ("coupled_input_weight", self.coupled_input_weight),
            ("coupled_refresh_period", self.coupled_refresh_period),
        ]
    }
}

/// Refuses the first entry of `values` outside `range`, naming the array and the index.
fn check_all_in(name: &str, values: &[f64], range: Range) -> Result<()> {
    for (i, v) in values.iter().enumerate() {
        range.check(format_args!("{name}[{i}]"), *v)?;
    }
    Ok(())
}

/// The figure-eight task of the scenario: a 1:2 Lissajous curve centred on the start point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FigureEightParams {
    /// Half-width in x, m.
    pub amplitude_x: f64,
    /// Half-height in y, m.
    pub amplitude_y: f64,
    /// Duration of the one cycle, s; the point is held afterwards.
    pub period: f64,
    /// A spatial task's plane of the figure: the plane `z = z0` through the start point
    /// turned about x by this angle, rad (x stays along the figure's width). Zero for a
    /// 2-D task.
    pub tilt: f64,
}

impl Default for FigureEightParams {
    fn default() -> Self {
        FigureEightParams { amplitude_x: 0.3, amplitude_y: 0.8, period: 40.0, tilt: 0.0 }
    }
}

impl FigureEightParams {
    pub fn validate(&self) -> Result<()> {
        check_finite("amplitude_x", self.amplitude_x)?;
        check_finite("amplitude_y", self.amplitude_y)?;
        check_finite("period", self.period)?;
        check_finite("tilt", self.tilt)?;
        if self.period <= 0.0 {
            return Err(Error::InvalidParameter { name: "period".into(), reason: "must be positive".into() });
        }
        let amplitude = Range { min: -limits::LENGTH.max, ..limits::LENGTH };
        amplitude.check("amplitude_x", self.amplitude_x)?;
        amplitude.check("amplitude_y", self.amplitude_y)?;
        Range { min: -std::f64::consts::PI, max: std::f64::consts::PI, unit: "rad" }.check("tilt", self.tilt)?;
        limits::TIME.check("period", self.period)
    }
}

/// Everything one closed-loop run needs; `fbrms simulate --params FILE` reads this.
/// Missing fields take the scenario's values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunParams {
    pub system: SystemParams,
    pub gains: GainParams,
    /// Initial arm joint angles, rad (one per link).
    pub initial_arm_angles: Vec<f64>,
    /// Initial base deflection `(x_b, y_b, th_b)`: m, m, rad.
    pub initial_base_deflection: [f64; 3],
    pub trajectory: FigureEightParams,
    /// Simulated time, s.
    pub duration: f64,
    /// Integration step, s.
    pub dt: f64,
    /// Arms of 4 or more links: drop directions of `H_bm S` weaker than this fraction of the
    /// strongest (0, the default, keeps them all: the exact laws). See `ControllerConfig`.
    pub relative_rank_cutoff: f64,
    /// The controller's own model of the system, when it differs from `system` (model
    /// mismatch: `system` is the plant, the truth). Absent or `null`: the controller knows
    /// the plant exactly. Same number of links as `system`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller_system: Option<SystemParams>,
    /// The station module the arm is mounted on, for the station FMU (`FBRMS_Station.fmu`)
    /// that `fbrms fmu` builds from the same file: its start values. Absent or `null`: the
    /// default 4 t module. Closed-loop runs (`fbrms simulate`, the C library) stand on the
    /// fixed ground and do not read it; a master couples the station through the mount port.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub station: Option<StationParams>,
}

/// The scenario's initial arm angles, deg (the paper prints +19.71 for q1; only -19.71
/// reproduces its start point).
pub const INITIAL_ARM_ANGLES_DEG: [f64; 3] = [-19.71, 45.0, -60.08];

impl Default for RunParams {
    fn default() -> Self {
        RunParams {
            system: SystemParams::default(),
            gains: GainParams::default(),
            initial_arm_angles: INITIAL_ARM_ANGLES_DEG.iter().map(|d| d.to_radians()).collect(),
            initial_base_deflection: [0.0; 3],
            trajectory: FigureEightParams::default(),
            duration: 100.0,
            dt: 1e-3,
            relative_rank_cutoff: 0.0,
            controller_system: None,
            station: None,
        }
    }
}

impl RunParams {
    /// Checks all parts and their sizes against each other.
    pub fn validate(&self) -> Result<()> {
        self.system.validate()?;
        let n = self.system.arm_links();
        if let Some(own) = &self.controller_system {
            own.validate().map_err(|e| e.within("controller_system"))?;
            if own.arm_links() != n {
                return Err(Error::WrongSize { name: "controller_system.links".into(), expected: n, got: own.arm_links() });
            }
        }
        if let Some(station) = &self.station {
            station.validate()?;
        }
        self.gains.validate(n)?;
        if self.initial_arm_angles.len() != n {
            return Err(Error::WrongSize { name: "initial_arm_angles".into(), expected: n, got: self.initial_arm_angles.len() });
        }
        check_all_finite("initial_arm_angles", &self.initial_arm_angles)?;
        check_all_finite("initial_base_deflection", &self.initial_base_deflection)?;
        self.trajectory.validate()?;
        check_finite("duration", self.duration)?;
        check_finite("dt", self.dt)?;
        if self.duration <= 0.0 {
            return Err(Error::InvalidParameter { name: "duration".into(), reason: "must be positive".into() });
        }
        if !(self.relative_rank_cutoff >= 0.0 && self.relative_rank_cutoff < 1.0) {
            return Err(Error::InvalidParameter { name: "relative_rank_cutoff".into(), reason: format!("must be in [0, 1), got {}", g(self.relative_rank_cutoff)) });
        }
        if !(self.dt > 0.0 && self.dt <= self.duration) {
            return Err(Error::InvalidParameter { name: "dt".into(), reason: format!("must be in (0, duration], got {}", g(self.dt)) });
        }
        check_all_in("initial_arm_angles", &self.initial_arm_angles, limits::ANGLE)?;
        check_all_in("initial_base_deflection", &self.initial_base_deflection, limits::DEFLECTION)?;
        limits::TIME.check("duration", self.duration)?;
        limits::TIME.check("dt", self.dt)?;
        limits::check_steps("duration", self.duration, self.dt).map(|_| ())
    }

    /// Parses JSON (objects where the parameters have objects, no unknown field at any
    /// depth) and validates it.
    pub fn from_json(text: &str) -> Result<Self> {
        // The shape with every optional part present, so that those are checked too.
        let template = RunParams { controller_system: Some(SystemParams::default()), station: Some(StationParams::default()), ..RunParams::default() };
        let params: RunParams = parse_json_shaped(text, &template)?;
        params.validate()?;
        Ok(params)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain data always serializes")
    }
}

/// Parses JSON into a parameter type, stricter than serde's derive: a JSON array is refused
/// where the type has an object (the derive would read `[]` as all defaults and `{"system":
/// [...]}` positionally), and every unknown field, wrong kind of value or bad array entry is
/// named by its path (`system.links[1].mas`). The shape is that of `T::default()` serialized,
/// so it follows the types without a second description of them.
pub fn parse_json<T: Serialize + DeserializeOwned + Default>(text: &str) -> Result<T> {
    parse_json_shaped(text, &T::default())
}

/// [`parse_json`] with the shape of `template` (give optional parts a value, so that their
/// shape is checked as well; `null` is left to serde wherever it is given).
pub fn parse_json_shaped<T: Serialize + DeserializeOwned>(text: &str, template: &T) -> Result<T> {
    let given: Value = serde_json::from_str(text)?;
    let template = serde_json::to_value(template).expect("plain data always serializes");
    check_shape(&template, &given, &mut String::new())?;
    // Parsed again from the text (not the tree), so that a duplicated key is still refused.
    Ok(serde_json::from_str(text)?)
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn shape_error(path: &str, what: String) -> Error {
    let place = if path.is_empty() { "the top level".to_string() } else { format!("`{path}`") };
    Error::Json(format!("{place} {what}"))
}

fn check_shape(template: &Value, given: &Value, path: &mut String) -> Result<()> {
    if given.is_null() {
        return Ok(());
    }
    match template {
        Value::Object(fields) => {
            let Value::Object(entries) = given else { return Err(shape_error(path, format!("must be an object, got {}", kind_of(given)))) };
            for (key, value) in entries {
                let Some(field) = fields.get(key) else {
                    let known: Vec<&str> = fields.keys().map(String::as_str).collect();
                    return Err(shape_error(path, format!("has unknown field `{key}` (known: {})", known.join(", "))));
                };
                let len = path.len();
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(key);
                check_shape(field, value, path)?;
                path.truncate(len);
            }
            Ok(())
        }
        Value::Array(items) => {
            let Value::Array(entries) = given else { return Err(shape_error(path, format!("must be an array, got {}", kind_of(given)))) };
            if let Some(item) = items.first() {
                for (i, entry) in entries.iter().enumerate() {
                    let len = path.len();
                    path.push_str(&format!("[{i}]"));
                    check_shape(item, entry, path)?;
                    path.truncate(len);
                }
            }
            Ok(())
        }
        Value::Number(_) if !given.is_number() => Err(shape_error(path, format!("must be a number, got {}", kind_of(given)))),
        Value::Bool(_) if !given.is_boolean() => Err(shape_error(path, format!("must be a boolean, got {}", kind_of(given)))),
        Value::String(_) if !given.is_string() => Err(shape_error(path, format!("must be a string, got {}", kind_of(given)))),
        _ => Ok(()),
    }
}

/// A station module for the embedding examples (`crate::sim::station`): its constants, per axis
/// `(x, y, theta)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StationParams {
    /// Mass in x and y, kg, and moment of inertia about z, kg m^2.
    pub inertia: [f64; 3],
    /// Springs to the inertial frame: N/m, N/m, N m/rad.
    pub stiffness: [f64; 3],
    /// Viscous dampers to the inertial frame: N s/m, N s/m, N m s/rad.
    pub damping: [f64; 3],
    /// Initial pose `(x, y, theta)`, m and rad, at rest.
    pub initial_pose: [f64; 3],
}

impl Default for StationParams {
    /// A 4 t module, 3e4 kg m^2 about z, on springs that put its own modes at 0.71 Hz (x),
    /// 0.62 Hz (y) and 0.65 Hz (rotation); no damping, so energy exchanges are visible.
    fn default() -> Self {
        StationParams { inertia: [4000.0, 4000.0, 3.0e4], stiffness: [8.0e4, 6.0e4, 5.0e5], damping: [0.0; 3], initial_pose: [0.0; 3] }
    }
}

impl StationParams {
    pub fn validate(&self) -> Result<()> {
        for (name, values) in [("inertia", &self.inertia), ("stiffness", &self.stiffness), ("damping", &self.damping), ("initial_pose", &self.initial_pose)] {
            check_all_finite(&format!("station.{name}"), values)?;
        }
        if let Some(v) = self.inertia.iter().find(|v| **v <= 0.0) {
            return Err(Error::InvalidParameter { name: "station.inertia".into(), reason: format!("must be positive, got {}", g(*v)) });
        }
        for (name, values) in [("stiffness", &self.stiffness), ("damping", &self.damping)] {
            if let Some(v) = values.iter().find(|v| **v < 0.0) {
                return Err(Error::InvalidParameter { name: format!("station.{name}"), reason: format!("must not be negative, got {}", g(*v)) });
            }
        }
        // The documented magnitudes (see `limits`), as for the arm's bodies and springs.
        for i in 0..3 {
            let inertia = if i < 2 { limits::MASS } else { limits::INERTIA };
            inertia.check(format_args!("station.inertia[{i}]"), self.inertia[i])?;
            limits::COEFFICIENT.check(format_args!("station.stiffness[{i}]"), self.stiffness[i])?;
            limits::COEFFICIENT.check(format_args!("station.damping[{i}]"), self.damping[i])?;
            limits::DEFLECTION.check(format_args!("station.initial_pose[{i}]"), self.initial_pose[i])?;
        }
        Ok(())
    }
}
