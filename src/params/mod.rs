//! Serializable parameters: the physical system, the controller gains and a whole run.
//! Defaults are the reference scenario (paper Table I and Section V, with the corrections
//! of the scenario specification). Everything is in SI units, angles in radians.
//!
//! A run's parameters are the same for every model but for its system ([`RunParams<S>`]:
//! `S` is [`SystemParams`] for the planar model); a file names its model (`"model":
//! "planar"`), and the fields it leaves out take a scenario's values ([`Scenario`]).

pub mod planar;
pub mod spatial;
pub mod station;
pub mod urdf;

pub use planar::{BodyParams, SystemParams, INITIAL_ARM_ANGLES_DEG};
pub use spatial::SpatialSystemParams;
pub use station::{AnyStationParams, MountAt, SpatialStationParams, StationDescription, StationParams};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::{check_all_finite, check_finite, g, Error, Result};
use crate::limits::{self, Range};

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
    /// BEDP's base damping gain `G = diag(...)`, one entry per base coordinate: N s/m for
    /// translations, N m s/rad for rotations.
    pub energy_gain: Vec<f64>,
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
            energy_gain: vec![1500.0, 1000.0, 500.0],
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
    /// Checks the gains against an arm of `arm_links` joints on a base of `base_coordinates`.
    pub fn validate(&self, arm_links: usize, base_coordinates: usize) -> Result<()> {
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
        if self.energy_gain.len() != base_coordinates {
            return Err(Error::WrongSize { name: "energy_gain".into(), expected: base_coordinates, got: self.energy_gain.len() });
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

/// Which model a parameter file describes: its `model` key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The planar arm on a 3-DoF base (`SystemParams`).
    Planar,
    /// A spatial arm on a 6-DoF base.
    Spatial,
}

impl ModelKind {
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Planar => "planar",
            ModelKind::Spatial => "spatial",
        }
    }
}

/// What a run's parameters need of the system they describe (the planar [`SystemParams`],
/// the spatial system's).
pub trait SystemDescription: Clone + std::fmt::Debug + PartialEq + Serialize + DeserializeOwned + Send + Sync + 'static {
    /// The `model` key of a file describing such a system.
    const MODEL: ModelKind;
    /// Base coordinates `N_b`: the length of a base deflection, of BEDP's gain.
    const BASE_COORDINATES: usize;
    /// Checks every number.
    fn validate(&self) -> Result<()>;
    /// Arm joints `N_m`: the length of the initial angles and of `D_mc`.
    fn arm_joints(&self) -> usize;
    /// Task rows `N_t`.
    fn task_rows(&self) -> usize;
    /// The key under which the system lists its joints, for messages (`links`, `joints`).
    fn joints_key() -> &'static str;
    /// The station module such a system's mount stands on (a run's `station` section):
    /// [`StationParams`] for the planar mount, [`SpatialStationParams`] for the 6-DoF one.
    type Station: StationDescription;
    /// The reference scenario's run around such a system (the type's default run).
    fn scenario() -> RunParams<Self>;
    /// The free-vibration case's start by default: 10 mm along every translation of the
    /// base, 1 mrad about every rotation.
    fn free_vibration_deflection() -> Vec<f64>;
    /// Fills the optional parts that a file's shape is checked against but that this system
    /// leaves out of its JSON (a spatial joint's `limits`), so that their keys are known.
    fn fill_shape_template(&mut self) {}
}

/// Everything one closed-loop run needs; `fbrms simulate --params FILE` reads this.
/// `S` is the system's parameters (the planar [`SystemParams`] unless said). Missing
/// fields of a file take the scenario's values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default = "SystemDescription::scenario", bound(serialize = "S: SystemDescription", deserialize = "S: SystemDescription"))]
pub struct RunParams<S: SystemDescription = SystemParams> {
    /// The model the file describes (`planar`, `spatial`): must be `S`'s.
    pub model: ModelKind,
    pub system: S,
    pub gains: GainParams,
    /// Initial arm joint angles, rad (one per joint).
    pub initial_arm_angles: Vec<f64>,
    /// Initial base deflection from the mount, one entry per base coordinate (planar
    /// `(x_b, y_b, th_b)`: m, m, rad; spatial `(x, y, z, rx, ry, rz)`).
    pub initial_base_deflection: Vec<f64>,
    /// The free-vibration case's start: the base's deflection when it is released, one entry
    /// per base coordinate (10 mm along every translation and 1 mrad about every rotation the
    /// arm couples to).
    pub free_vibration_deflection: Vec<f64>,
    pub trajectory: FigureEightParams,
    /// Simulated time, s.
    pub duration: f64,
    /// Integration step, s.
    pub dt: f64,
    /// Arms with more than one redundant direction: drop directions of `H_bm S` weaker than
    /// this fraction of the strongest (0, the default, keeps them all: the exact laws). See
    /// `ControllerConfig`.
    pub relative_rank_cutoff: f64,
    /// Divergence bound on the base's translation from the mount, m: a run whose deflection
    /// exceeds it stops as diverged (the linear springs and the small-deflection picture
    /// mean nothing far beyond the scenario's peaks; a station's mount may deflect more).
    pub max_base_translation: f64,
    /// Divergence bound on the base's rotation from the mount, rad (as `max_base_translation`).
    pub max_base_rotation: f64,
    /// Smallest singular value of `J_m`, m, below which the arm is called kinematically
    /// singular and the run stops: `J_m^+` would amplify the task error without bound.
    pub kinematic_floor: f64,
    /// Smallest health of `H_bm S` (its smallest kept singular value) relative to `||H_bm||`
    /// below which the reaction laws (MBDF, BEDP, LQR) stop: `[H_bm S]^+` would turn
    /// rounding into null-space accelerations.
    pub relative_health_floor: f64,
    /// The controller's own model of the system, when it differs from `system` (model
    /// mismatch: `system` is the plant, the truth). Absent or `null`: the controller knows
    /// the plant exactly. Same number of joints as `system`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller_system: Option<S>,
    /// The station module the arm is mounted on, for the station FMU (`FBRMS_Station.fmu`)
    /// that `fbrms fmu` builds from the same file: its start values, in the system's own form
    /// (`S::Station`: the planar module's per-axis numbers, or the spatial module's rigid body
    /// and mount frame). Absent or `null`: the default 4 t module. Closed-loop runs (`fbrms simulate`, the C library) stand on the
    /// fixed ground and do not read it; a master couples the station through the mount port.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub station: Option<S::Station>,
}

/// The planar scenario (each system's `Default` run is its scenario, [`SystemDescription::scenario`]).
impl Default for RunParams<SystemParams> {
    fn default() -> Self {
        SystemParams::scenario()
    }
}

impl<S: SystemDescription> RunParams<S> {
    /// The scenario's settings around a system: its initial angles, gains and figure, the
    /// base undeflected, 100 s at 1 ms, today's guards.
    pub fn with_system(system: S, initial_arm_angles: Vec<f64>, gains: GainParams, trajectory: FigureEightParams) -> Self {
        let guards = Guards::default();
        RunParams {
            model: S::MODEL,
            initial_base_deflection: vec![0.0; S::BASE_COORDINATES],
            free_vibration_deflection: S::free_vibration_deflection(),
            system,
            gains,
            initial_arm_angles,
            trajectory,
            duration: 100.0,
            dt: 1e-3,
            relative_rank_cutoff: 0.0,
            max_base_translation: guards.max_base_translation,
            max_base_rotation: guards.max_base_rotation,
            kinematic_floor: guards.kinematic_floor,
            relative_health_floor: guards.relative_health_floor,
            controller_system: None,
            station: None,
        }
    }

    /// Arm joints `N_m`.
    pub fn arm_joints(&self) -> usize {
        self.system.arm_joints()
    }

    /// Checks all parts and their sizes against each other.
    pub fn validate(&self) -> Result<()> {
        if self.model != S::MODEL {
            return Err(Error::InvalidParameter { name: "model".into(), reason: format!("these parameters describe a {} model, not a {} one", S::MODEL.name(), self.model.name()) });
        }
        self.system.validate()?;
        let n = self.system.arm_joints();
        if let Some(own) = &self.controller_system {
            own.validate().map_err(|e| e.within("controller_system"))?;
            if own.arm_joints() != n {
                return Err(Error::WrongSize { name: format!("controller_system.{}", S::joints_key()), expected: n, got: own.arm_joints() });
            }
            if own.task_rows() != self.system.task_rows() {
                return Err(Error::WrongSize { name: "controller_system.task".into(), expected: self.system.task_rows(), got: own.task_rows() });
            }
        }
        if let Some(station) = &self.station {
            station.validate()?;
        }
        self.gains.validate(n, S::BASE_COORDINATES)?;
        if self.initial_arm_angles.len() != n {
            return Err(Error::WrongSize { name: "initial_arm_angles".into(), expected: n, got: self.initial_arm_angles.len() });
        }
        for (name, deflection) in [("initial_base_deflection", &self.initial_base_deflection), ("free_vibration_deflection", &self.free_vibration_deflection)] {
            if deflection.len() != S::BASE_COORDINATES {
                return Err(Error::WrongSize { name: name.into(), expected: S::BASE_COORDINATES, got: deflection.len() });
            }
            check_all_finite(name, deflection)?;
            check_all_in(name, deflection, limits::DEFLECTION)?;
        }
        check_all_finite("initial_arm_angles", &self.initial_arm_angles)?;
        self.trajectory.validate()?;
        if self.system.task_rows() < 3 && self.trajectory.tilt != 0.0 {
            return Err(Error::InvalidParameter { name: "trajectory.tilt".into(), reason: format!("a {}-row task has no plane to tilt: must be 0, got {}", self.system.task_rows(), g(self.trajectory.tilt)) });
        }
        check_finite("duration", self.duration)?;
        check_finite("dt", self.dt)?;
        if self.duration <= 0.0 {
            return Err(Error::InvalidParameter { name: "duration".into(), reason: "must be positive".into() });
        }
        if !(self.relative_rank_cutoff >= 0.0 && self.relative_rank_cutoff < 1.0) {
            return Err(Error::InvalidParameter { name: "relative_rank_cutoff".into(), reason: format!("must be in [0, 1), got {}", g(self.relative_rank_cutoff)) });
        }
        self.guards().validate()?;
        if !(self.dt > 0.0 && self.dt <= self.duration) {
            return Err(Error::InvalidParameter { name: "dt".into(), reason: format!("must be in (0, duration], got {}", g(self.dt)) });
        }
        check_all_in("initial_arm_angles", &self.initial_arm_angles, limits::ANGLE)?;
        limits::TIME.check("duration", self.duration)?;
        limits::TIME.check("dt", self.dt)?;
        limits::check_steps("duration", self.duration, self.dt).map(|_| ())
    }

    /// The run's guards: its divergence bounds and the controller's floors.
    pub fn guards(&self) -> Guards {
        Guards { max_base_translation: self.max_base_translation, max_base_rotation: self.max_base_rotation, kinematic_floor: self.kinematic_floor, relative_health_floor: self.relative_health_floor }
    }

    /// Parses JSON (objects where the parameters have objects, no unknown field at any
    /// depth) over `defaults`, whose values the fields the text leaves out take, and
    /// validates the result.
    pub fn from_json_over(text: &str, defaults: &Self) -> Result<Self> {
        // The shape with every optional part present, so that those are checked too.
        let mut template = defaults.clone();
        template.controller_system.get_or_insert_with(|| defaults.system.clone());
        template.system.fill_shape_template();
        if let Some(system) = template.controller_system.as_mut() {
            system.fill_shape_template();
        }
        template.station.get_or_insert_with(S::Station::default);
        let params: Self = parse_json_over(text, &template, defaults)?;
        params.validate()?;
        Ok(params)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain data always serializes")
    }
}

impl RunParams<SystemParams> {
    /// Parses a planar file over the planar scenario's defaults (see [`RunParams::from_json_over`]).
    pub fn from_json(text: &str) -> Result<Self> {
        Self::from_json_over(text, &RunParams::default())
    }
}

/// The guards of a run, with what each protects (see the fields of [`RunParams`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guards {
    pub max_base_translation: f64,
    pub max_base_rotation: f64,
    pub kinematic_floor: f64,
    pub relative_health_floor: f64,
}

impl Default for Guards {
    /// The bounds at four times the planar scenario's worst peaks (about 0.25 m and 12 mrad,
    /// LQR); the floors where the planar scenario's singular runs stop.
    fn default() -> Self {
        Guards { max_base_translation: 1.0, max_base_rotation: 0.05, kinematic_floor: 1e-3, relative_health_floor: 5e-3 }
    }
}

impl Guards {
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("max_base_translation", self.max_base_translation), ("max_base_rotation", self.max_base_rotation)] {
            check_finite(name, v)?;
            if v <= 0.0 {
                return Err(Error::InvalidParameter { name: name.into(), reason: format!("must be positive, got {}", g(v)) });
            }
        }
        limits::DEFLECTION.check("max_base_translation", self.max_base_translation)?;
        limits::DEFLECTION.check("max_base_rotation", self.max_base_rotation)?;
        for (name, v) in [("kinematic_floor", self.kinematic_floor), ("relative_health_floor", self.relative_health_floor)] {
            check_finite(name, v)?;
            if v < 0.0 {
                return Err(Error::InvalidParameter { name: name.into(), reason: format!("must not be negative, got {}", g(v)) });
            }
        }
        limits::LENGTH.check("kinematic_floor", self.kinematic_floor.max(limits::LENGTH.min))?;
        if self.relative_health_floor >= 1.0 {
            return Err(Error::InvalidParameter { name: "relative_health_floor".into(), reason: format!("must be below 1 (a fraction of ||H_bm||), got {}", g(self.relative_health_floor)) });
        }
        Ok(())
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

/// [`parse_json_shaped`] whose missing fields take the values of `defaults` instead of the
/// type's `Default`: the text's objects are laid over the defaults' (recursively; an array,
/// a number or a `null` replaces what it meets), so a file can change one field of a
/// scenario that is not the type's default. The text is also parsed as the type itself, so
/// that what the type refuses (a body missing a field, a duplicated key) is refused here too.
pub fn parse_json_over<T: Serialize + DeserializeOwned>(text: &str, template: &T, defaults: &T) -> Result<T> {
    let given: Value = serde_json::from_str(text)?;
    let shape = serde_json::to_value(template).expect("plain data always serializes");
    check_shape(&shape, &given, &mut String::new())?;
    serde_json::from_str::<T>(text)?;
    let mut merged = serde_json::to_value(defaults).expect("plain data always serializes");
    lay_over(&mut merged, given);
    Ok(serde_json::from_value(merged)?)
}

/// `given`'s fields over `base`'s, objects merged field by field, anything else replaced.
pub(crate) fn lay_over(base: &mut Value, given: Value) {
    match (base, given) {
        (Value::Object(fields), Value::Object(entries)) => {
            for (key, value) in entries {
                match fields.get_mut(&key) {
                    Some(field) if value.is_object() && field.is_object() => lay_over(field, value),
                    _ => {
                        fields.insert(key, value);
                    }
                }
            }
        }
        (base, given) => *base = given,
    }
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

/// The scenarios whose values a parameter file's missing fields take (`fbrms --scenario`,
/// a sweep SPEC's `scenario`): the paper's planar case and the two of SCENARIO-3D.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scenario {
    /// The paper's planar 3-link arm on a 3-DoF base ([`RunParams::default`]).
    Planar,
    /// The 7-joint spatial arm on a 6-DoF base, task (x, y, z) ([`spatial::spatial7_run`]).
    Spatial7,
    /// The paper's planar arm on the same 6-DoF base, task (x, y): the check against the
    /// planar scenario ([`spatial::planar6_run`]).
    Planar6,
}

impl Scenario {
    pub const ALL: [Scenario; 3] = [Scenario::Planar, Scenario::Spatial7, Scenario::Planar6];

    pub fn name(self) -> &'static str {
        match self {
            Scenario::Planar => "planar",
            Scenario::Spatial7 => "spatial7",
            Scenario::Planar6 => "planar6",
        }
    }

    pub fn from_name(name: &str) -> Option<Scenario> {
        Scenario::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The model its runs describe.
    pub fn model(self) -> ModelKind {
        match self {
            Scenario::Planar => ModelKind::Planar,
            Scenario::Spatial7 | Scenario::Planar6 => ModelKind::Spatial,
        }
    }

    /// The scenario a file of `model` takes its missing fields from when none is named: the
    /// planar one, or spatial7 for a spatial file.
    pub fn default_for(model: ModelKind) -> Scenario {
        match model {
            ModelKind::Planar => Scenario::Planar,
            ModelKind::Spatial => Scenario::Spatial7,
        }
    }

    /// The scenario's run: its every parameter.
    pub fn defaults(self) -> AnyRunParams {
        match self {
            Scenario::Planar => AnyRunParams::Planar(RunParams::default()),
            Scenario::Spatial7 => AnyRunParams::Spatial(spatial::spatial7_run()),
            Scenario::Planar6 => AnyRunParams::Spatial(spatial::planar6_run()),
        }
    }
}

impl std::fmt::Display for Scenario {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A run's parameters for any model: what a parameter file holds before its sizes become
/// types (`with_arm_links!`, `with_spatial_model!`).
#[derive(Debug, Clone, PartialEq)]
pub enum AnyRunParams {
    Planar(RunParams<SystemParams>),
    Spatial(RunParams<SpatialSystemParams>),
}

/// `$body` with `$p` bound to the parameters of either model.
macro_rules! either {
    ($any:expr, $p:ident => $body:expr) => {
        match $any {
            $crate::params::AnyRunParams::Planar($p) => $body,
            $crate::params::AnyRunParams::Spatial($p) => $body,
        }
    };
}
pub(crate) use either;

impl From<RunParams<SystemParams>> for AnyRunParams {
    fn from(run: RunParams<SystemParams>) -> Self {
        AnyRunParams::Planar(run)
    }
}

impl From<RunParams<SpatialSystemParams>> for AnyRunParams {
    fn from(run: RunParams<SpatialSystemParams>) -> Self {
        AnyRunParams::Spatial(run)
    }
}

/// As the run's own JSON (which names its model).
impl Serialize for AnyRunParams {
    fn serialize<Se: serde::Serializer>(&self, serializer: Se) -> std::result::Result<Se::Ok, Se::Error> {
        either!(self, p => p.serialize(serializer))
    }
}

/// By its `model` key (`planar` when it has none), every field present or defaulted by the
/// model's type (`RunParams`' own rules).
impl<'de> Deserialize<'de> for AnyRunParams {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        let value = Value::deserialize(deserializer)?;
        let model = match value.get("model") {
            None | Some(Value::Null) => ModelKind::Planar,
            Some(model) => serde_json::from_value(model.clone()).map_err(serde::de::Error::custom)?,
        };
        AnyRunParams::from_value(model, value).map_err(serde::de::Error::custom)
    }
}

impl AnyRunParams {
    /// The `model` key of a parameter file's text (`planar` when it has none), without
    /// parsing the rest.
    pub fn model_of(text: &str) -> Result<ModelKind> {
        let given: Value = serde_json::from_str(text)?;
        match given.get("model") {
            None | Some(Value::Null) => Ok(ModelKind::Planar),
            Some(model) => serde_json::from_value(model.clone()).map_err(|_| Error::InvalidParameter { name: "model".into(), reason: format!("must be \"planar\" or \"spatial\", got {model}") }),
        }
    }

    /// The one loader of parameter files: `text` (a file's contents, or none) parsed over
    /// the defaults of `scenario`, with the scenario it was read over. A file without a
    /// `model` key is planar; with a `scenario` the file's model must be the scenario's,
    /// without one the file's model picks it ([`Scenario::default_for`]). Validated.
    pub fn load(text: Option<&str>, scenario: Option<Scenario>) -> Result<(Scenario, AnyRunParams)> {
        Self::load_in(text, scenario, std::path::Path::new(".")).map(|(scenario, params, _)| (scenario, params))
    }

    /// [`AnyRunParams::load`] for a file in `folder`, where its `system.arm` URDF (if it has
    /// one) is found; with the URDF's report (one line per locked or merged joint).
    pub fn load_in(text: Option<&str>, scenario: Option<Scenario>, folder: &std::path::Path) -> Result<(Scenario, AnyRunParams, Vec<String>)> {
        let Some(text) = text else {
            let scenario = scenario.unwrap_or(Scenario::Planar);
            return Ok((scenario, scenario.defaults(), Vec::new()));
        };
        let (text, report) = urdf_arm_expanded(text, folder)?;
        let (scenario, params) = Self::load_expanded(&text, scenario)?;
        Ok((scenario, params, report))
    }

    /// [`AnyRunParams::load`] of a file's text whose URDF arm (if any) is already expanded.
    fn load_expanded(text: &str, scenario: Option<Scenario>) -> Result<(Scenario, AnyRunParams)> {
        let model = Self::model_of(text)?;
        let scenario = match scenario {
            Some(s) if s.model() != model => {
                let how = if serde_json::from_str::<Value>(text).ok().and_then(|v| v.get("model").cloned()).is_none() { " (it has no `model` key)" } else { "" };
                return Err(Error::InvalidParameter {
                    name: "model".into(),
                    reason: format!("the file describes a {} model{how}, but scenario {s} is a {} one", model.name(), s.model().name()),
                });
            }
            Some(s) => s,
            None => Scenario::default_for(model),
        };
        let params = match scenario.defaults() {
            AnyRunParams::Planar(defaults) => AnyRunParams::Planar(RunParams::from_json_over(text, &defaults)?),
            AnyRunParams::Spatial(defaults) => AnyRunParams::Spatial(RunParams::from_json_over(text, &defaults)?),
        };
        Ok((scenario, params))
    }

    /// Parameters from their complete JSON form (as [`AnyRunParams::to_value`] writes them)
    /// for a model: what a sweep's point is after its paths are set. Not validated.
    pub fn from_value(model: ModelKind, value: Value) -> Result<AnyRunParams> {
        Ok(match model {
            ModelKind::Planar => AnyRunParams::Planar(serde_json::from_value(value)?),
            ModelKind::Spatial => AnyRunParams::Spatial(serde_json::from_value(value)?),
        })
    }

    pub fn model(&self) -> ModelKind {
        either!(self, p => p.model)
    }

    pub fn validate(&self) -> Result<()> {
        either!(self, p => p.validate())
    }

    pub fn to_json(&self) -> String {
        either!(self, p => p.to_json())
    }

    pub fn to_value(&self) -> Value {
        either!(self, p => serde_json::to_value(p).expect("plain data always serializes"))
    }

    /// Arm joints `N_m`.
    pub fn arm_joints(&self) -> usize {
        either!(self, p => p.system.arm_joints())
    }

    /// Task rows `N_t`.
    pub fn task_rows(&self) -> usize {
        either!(self, p => p.system.task_rows())
    }

    pub fn duration(&self) -> f64 {
        either!(self, p => p.duration)
    }

    pub fn set_duration(&mut self, duration: f64) {
        either!(self, p => p.duration = duration)
    }

    /// The `station` section, taken out (the station FMU's parameters, not the run's).
    pub fn take_station(&mut self) -> Option<AnyStationParams> {
        either!(self, p => p.station.take().map(StationDescription::into_any))
    }

    pub fn dt(&self) -> f64 {
        either!(self, p => p.dt)
    }

    pub fn set_dt(&mut self, dt: f64) {
        either!(self, p => p.dt = dt)
    }

    pub fn trajectory(&self) -> &FigureEightParams {
        either!(self, p => &p.trajectory)
    }
}

/// A spatial run file's `system.arm` URDF made into the arm it describes
/// ([`urdf::expand_arm`]). Other files unchanged.
fn urdf_arm_expanded(text: &str, folder: &std::path::Path) -> Result<(String, Vec<String>)> {
    let mut given: Value = serde_json::from_str(text)?;
    let has_arm = given.get("system").and_then(|s| s.get("arm")).is_some();
    if !has_arm {
        return Ok((text.to_string(), Vec::new()));
    }
    if model_key(&given) != Some(ModelKind::Spatial) {
        return Err(Error::InvalidParameter { name: "system.arm".into(), reason: "an arm from a URDF needs a spatial file (\"model\": \"spatial\")".into() });
    }
    let system = given["system"].as_object_mut().ok_or_else(|| Error::Json("`system` must be an object".into()))?;
    let report = urdf::expand_arm(system, "system.", folder)?;
    Ok((given.to_string(), report))
}

fn model_key(v: &Value) -> Option<ModelKind> {
    serde_json::from_value(v.get("model")?.clone()).ok()
}
