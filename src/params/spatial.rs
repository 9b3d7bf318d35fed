//! The parameters of a spatial system in their JSON form, their checks, and the two
//! scenario systems of `SCENARIO-3D`: `spatial7` (7 joints, 3-D task) and `planar6` (the
//! planar 3-link arm on the same 6-DoF base, task (x, y)).
//!
//! Conventions follow URDF: a joint's `xyz` and `rpy` place its frame in its parent's
//! (`R = Rz(yaw) Ry(pitch) Rx(roll)`), it turns about `axis` given in that frame, and its
//! body (URDF's link) is given in the frame after the turn; `inertia` is
//! `[ixx, ixy, ixz, iyy, iyz, izz]` about the centre of mass in that frame.

use nalgebra::{Matrix3, Matrix6, SVector, Vector3};
use serde::{Deserialize, Serialize};

use super::{FigureEightParams, GainParams, ModelKind, RunParams, SystemDescription};
use crate::error::{g, Error, Result};
use crate::limits::{self, Range};

/// A rigid body: mass, centre of mass and inertia about it, in its own frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpatialBodyParams {
    /// kg.
    pub mass: f64,
    /// Centre of mass in the body's frame, m.
    pub com: [f64; 3],
    /// `[ixx, ixy, ixz, iyy, iyz, izz]` about the centre of mass, body axes, kg m^2.
    pub inertia: [f64; 6],
}

impl SpatialBodyParams {
    /// An axisymmetric body about its own x axis, with its centre of mass on that axis (the
    /// scenario's bodies).
    pub fn along_x(mass: f64, com: f64, ixx: f64, iyy_izz: f64) -> Self {
        SpatialBodyParams { mass, com: [com, 0.0, 0.0], inertia: [ixx, 0.0, 0.0, iyy_izz, 0.0, iyy_izz] }
    }

    /// The inertia as a symmetric 3x3 matrix.
    pub fn inertia_matrix(&self) -> Matrix3<f64> {
        let [xx, xy, xz, yy, yz, zz] = self.inertia;
        Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
    }

    /// Checks every number; `name` is the body's path (`base`, `joints[2].body`), formatted
    /// only into an error (validation runs at every FMU initialisation).
    pub fn validate(&self, name: impl std::fmt::Display + Copy) -> Result<()> {
        check_finite_all(format_args!("{name}.mass"), &[self.mass])?;
        check_finite_all(format_args!("{name}.com"), &self.com)?;
        check_finite_all(format_args!("{name}.inertia"), &self.inertia)?;
        if self.mass <= 0.0 {
            return Err(Error::InvalidParameter { name: format!("{name}.mass"), reason: format!("must be positive, got {}", g(self.mass)) });
        }
        limits::MASS.check(format_args!("{name}.mass"), self.mass)?;
        check_magnitudes(format_args!("{name}.com"), &self.com, limits::LENGTH)?;
        // Symmetric by construction; positive definite and in range by its eigenvalues.
        let eigen = self.inertia_matrix().symmetric_eigenvalues();
        let (min, max) = (eigen.min(), eigen.max());
        if min.is_nan() || min <= 0.0 {
            return Err(Error::InvalidParameter { name: format!("{name}.inertia"), reason: format!("must be positive definite, smallest principal moment {} kg m^2", g(min)) });
        }
        for v in [min, max] {
            if !(limits::INERTIA.min..=limits::INERTIA.max).contains(&v) {
                return Err(Error::InvalidParameter {
                    name: format!("{name}.inertia"),
                    reason: format!("principal moment {} is outside [{}, {}] {}", g(v), g(limits::INERTIA.min), g(limits::INERTIA.max), limits::INERTIA.unit),
                });
            }
        }
        Ok(())
    }
}

/// One revolute joint of the arm and the body it carries.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointParams {
    /// Origin of the joint frame in the parent frame, m.
    pub xyz: [f64; 3],
    /// Orientation of the joint frame in the parent frame (roll, pitch, yaw), rad.
    pub rpy: [f64; 3],
    /// Rotation axis in the joint frame (normalised on use).
    pub axis: [f64; 3],
    /// The body after the joint, in the joint's frame after its rotation; `null` for none.
    #[serde(default)]
    pub body: Option<SpatialBodyParams>,
    /// The joint's ratings, reported against after a run and never enforced; `None` (left
    /// out of the file) for none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<JointLimits>,
}

/// A joint's limits as URDF's `<limit lower upper effort velocity>` states them; a missing
/// value is no limit of that kind (a continuous joint has no position limits).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimits {
    /// Lowest angle, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<f64>,
    /// Highest angle, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<f64>,
    /// Largest `|tau|`, N m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort: Option<f64>,
    /// Largest `|qd|`, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<f64>,
}

impl JointLimits {
    /// Whether any limit is stated.
    pub fn any(&self) -> bool {
        self.lower.is_some() || self.upper.is_some() || self.effort.is_some() || self.velocity.is_some()
    }

    /// Checks each stated value: finite, angles within [`limits::ANGLE`], `lower <= upper`,
    /// effort and velocity positive. `name` is the limits' path (`joints[2].limits`).
    pub fn validate(&self, name: impl std::fmt::Display + Copy) -> Result<()> {
        for (key, value) in [("lower", self.lower), ("upper", self.upper), ("effort", self.effort), ("velocity", self.velocity)] {
            if let Some(v) = value {
                check_finite_all(format_args!("{name}.{key}"), &[v])?;
            }
        }
        for (key, value) in [("lower", self.lower), ("upper", self.upper)] {
            if let Some(v) = value {
                limits::ANGLE.check(format_args!("{name}.{key}"), v)?;
            }
        }
        if let (Some(lower), Some(upper)) = (self.lower, self.upper) {
            if lower > upper {
                return Err(Error::InvalidParameter { name: format!("{name}.lower"), reason: format!("must not be above upper: lower {} > upper {} rad", g(lower), g(upper)) });
            }
        }
        for (key, value, unit) in [("effort", self.effort, "N m"), ("velocity", self.velocity, "rad/s")] {
            if let Some(v) = value {
                if v <= 0.0 {
                    return Err(Error::InvalidParameter { name: format!("{name}.{key}"), reason: format!("must be positive, got {} {unit} (leave it out for no limit)", g(v)) });
                }
            }
        }
        Ok(())
    }
}

/// The spatial system: a rigid base on six springs (PX PY PZ RX RY RZ from the world
/// origin) and a serial arm of revolute joints, with a task of tip position rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpatialSystemParams {
    /// The base body, in the base frame `Trans(x, y, z) Rx(rx) Ry(ry) Rz(rz)`.
    pub base: SpatialBodyParams,
    /// The arm's joints, proximal first. Their number is `N_m`.
    pub joints: Vec<JointParams>,
    /// The tip in the last joint's frame, m.
    pub tip_offset: [f64; 3],
    /// The tracked rows of the tip's world position: a non-empty ordered subset of "xyz".
    pub task: String,
    /// `K_b` diagonal: N/m (x, y, z), N m/rad (rx, ry, rz).
    pub base_stiffness: [f64; 6],
    /// `D_b` diagonal: N s/m, N m s/rad.
    pub base_damping: [f64; 6],
    /// A full symmetric positive semi-definite `K_b` (rows), overriding `base_stiffness`.
    pub base_stiffness_matrix: Option<[[f64; 6]; 6]>,
    /// A full symmetric positive semi-definite `D_b` (rows), overriding `base_damping`.
    pub base_damping_matrix: Option<[[f64; 6]; 6]>,
}

impl Default for SpatialSystemParams {
    fn default() -> Self {
        spatial7()
    }
}

/// Initial arm angles of `spatial7`, deg.
pub const SPATIAL7_INITIAL_ARM_DEG: [f64; 7] = [-10.0, -10.0, 60.0, 15.0, -25.0, -90.0, -15.0];
/// Initial arm angles of `planar6`, deg (the planar scenario's).
pub const PLANAR6_INITIAL_ARM_DEG: [f64; 3] = [-19.71, 45.0, -60.08];

/// `spatial7`'s initial arm angles, rad.
pub fn spatial7_initial_arm_angles() -> SVector<f64, 7> {
    SVector::from(SPATIAL7_INITIAL_ARM_DEG.map(f64::to_radians))
}

/// `planar6`'s initial arm angles, rad.
pub fn planar6_initial_arm_angles() -> SVector<f64, 3> {
    SVector::from(PLANAR6_INITIAL_ARM_DEG.map(f64::to_radians))
}

const BASE_STIFFNESS_3D: [f64; 6] = [1748.0, 751.0, 1000.0, 60000.0, 39321.0, 39321.0];

fn base_body() -> SpatialBodyParams {
    SpatialBodyParams::along_x(490.35, 0.700, 92.41, 87.56)
}

fn joint(d: f64, axis: [f64; 3], body: Option<SpatialBodyParams>) -> JointParams {
    JointParams { xyz: [d, 0.0, 0.0], rpy: [0.0; 3], axis, body, limits: None }
}

const Y: [f64; 3] = [0.0, 1.0, 0.0];
const Z: [f64; 3] = [0.0, 0.0, 1.0];

/// The 7-joint arm on the 6-DoF base, as SCENARIO-3D's table gives it.
pub fn spatial7() -> SpatialSystemParams {
    let body = SpatialBodyParams::along_x;
    SpatialSystemParams {
        base: base_body(),
        joints: vec![
            joint(1.006, Z, None),
            joint(0.0, Y, Some(body(55.67, 1.040, 1.1134, 49.52))),
            joint(2.080, Z, None),
            joint(0.0, Y, Some(body(68.9475, 0.520, 1.37895, 42.199947))),
            joint(1.040, Z, Some(body(22.9825, 0.520, 0.45965, 14.066649))),
            joint(1.040, Z, None),
            joint(0.0, Y, Some(body(456.53, 0.475, 36.5224, 80.11))),
        ],
        tip_offset: [0.862, 0.0, 0.0],
        task: "xyz".into(),
        base_stiffness: BASE_STIFFNESS_3D,
        base_damping: [0.0; 6],
        base_stiffness_matrix: None,
        base_damping_matrix: None,
    }
}

/// The paper's planar 3-link arm (Table I, with SCENARIO-3D's axial inertias) on the same
/// 6-DoF base, joints on z, task (x, y).
pub fn planar6() -> SpatialSystemParams {
    let body = SpatialBodyParams::along_x;
    SpatialSystemParams {
        base: base_body(),
        joints: vec![
            joint(1.006, Z, Some(body(55.67, 1.040, 1.1134, 49.52))),
            // Link 2 whole: Ixx = m r^2 / 2 with r = 0.2 m, as its two pieces in spatial7.
            joint(2.080, Z, Some(body(91.93, 0.780, 91.93 * 0.2 * 0.2 / 2.0, 74.91))),
            joint(2.080, Z, Some(body(456.53, 0.475, 36.5224, 80.11))),
        ],
        tip_offset: [0.862, 0.0, 0.0],
        task: "xy".into(),
        base_stiffness: BASE_STIFFNESS_3D,
        base_damping: [0.0; 6],
        base_stiffness_matrix: None,
        base_damping_matrix: None,
    }
}

/// The rows of the tip position a task string names: a non-empty ordered subset of "xyz".
pub fn task_rows(task: &str) -> Result<Vec<usize>> {
    let bad = || Error::InvalidParameter { name: "task".into(), reason: format!("must be a non-empty ordered subset of \"xyz\" (such as \"xyz\" or \"xy\"), got {task:?}") };
    let mut rows = Vec::with_capacity(3);
    for c in task.chars() {
        let row = match c {
            'x' => 0,
            'y' => 1,
            'z' => 2,
            _ => return Err(bad()),
        };
        if rows.last().is_some_and(|last| *last >= row) {
            return Err(bad());
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(bad());
    }
    Ok(rows)
}

fn check_finite_all(name: impl std::fmt::Display, values: &[f64]) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite { name: name.to_string() })
    }
}

/// Refuses an entry whose magnitude exceeds `range.max`.
fn check_magnitudes(name: impl std::fmt::Display, values: &[f64], range: Range) -> Result<()> {
    for (i, v) in values.iter().enumerate() {
        if v.abs() > range.max {
            return Err(Error::InvalidParameter { name: format!("{name}[{i}]"), reason: format!("magnitude {} exceeds {} {}", g(v.abs()), g(range.max), range.unit) });
        }
    }
    Ok(())
}

/// The unit vector along `axis`, or an error naming `name` for a zero or non-finite one.
pub(crate) fn unit_axis(name: impl std::fmt::Display + Copy, axis: &[f64; 3]) -> Result<Vector3<f64>> {
    check_finite_all(name, axis)?;
    let v = Vector3::from(*axis);
    // Scaled by the largest entry first, so neither tiny nor huge entries under- or overflow.
    let scale = v.amax();
    let u = if scale > 0.0 { v / scale } else { v };
    let norm = u.norm();
    if !(norm > 0.0 && norm.is_finite()) {
        return Err(Error::InvalidParameter { name: name.to_string(), reason: format!("must be a non-zero direction, got ({}, {}, {})", g(axis[0]), g(axis[1]), g(axis[2])) });
    }
    Ok(u / norm)
}

/// A checked symmetric positive semi-definite 6x6 matrix from its rows.
fn check_psd_matrix(name: impl std::fmt::Display + Copy, rows: &[[f64; 6]; 6]) -> Result<Matrix6<f64>> {
    check_finite_all(name, rows.as_flattened())?;
    for (r, row) in rows.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            if v.abs() > limits::COEFFICIENT.max {
                return Err(Error::InvalidParameter { name: format!("{name}[{r}][{c}]"), reason: format!("magnitude {} exceeds {} {}", g(v.abs()), g(limits::COEFFICIENT.max), limits::COEFFICIENT.unit) });
            }
            if c > r && v != rows[c][r] {
                return Err(Error::InvalidParameter { name: name.to_string(), reason: format!("must be symmetric: [{r}][{c}] = {} but [{c}][{r}] = {}", g(v), g(rows[c][r])) });
            }
        }
    }
    let m = Matrix6::from_fn(|r, c| rows[r][c]);
    let eigen = m.symmetric_eigenvalues();
    let scale = eigen.amax();
    if eigen.min() < -1e-12 * scale {
        return Err(Error::InvalidParameter { name: name.to_string(), reason: format!("must be positive semi-definite, smallest eigenvalue {}", g(eigen.min())) });
    }
    Ok(m)
}

fn check_diagonal(name: impl std::fmt::Display + Copy, values: &[f64; 6]) -> Result<()> {
    check_finite_all(name, values)?;
    for (i, v) in values.iter().enumerate() {
        if *v < 0.0 {
            return Err(Error::InvalidParameter { name: format!("{name}[{i}]"), reason: format!("must not be negative, got {}", g(*v)) });
        }
        limits::COEFFICIENT.check(format_args!("{name}[{i}]"), *v)?;
    }
    Ok(())
}

impl SpatialSystemParams {
    /// Checks every number (before any work); `Model::new` calls this.
    pub fn validate(&self) -> Result<()> {
        self.base.validate("base")?;
        let rows = task_rows(&self.task)?;
        if self.joints.len() < rows.len() {
            return Err(Error::InvalidParameter {
                name: "joints".into(),
                reason: format!("a task of {} rows needs at least {} joints, got {}", rows.len(), rows.len(), self.joints.len()),
            });
        }
        for (i, j) in self.joints.iter().enumerate() {
            // The paths are formatted only into an error.
            check_finite_all(format_args!("joints[{i}].xyz"), &j.xyz)?;
            check_magnitudes(format_args!("joints[{i}].xyz"), &j.xyz, limits::LENGTH)?;
            check_finite_all(format_args!("joints[{i}].rpy"), &j.rpy)?;
            check_magnitudes(format_args!("joints[{i}].rpy"), &j.rpy, limits::ANGLE)?;
            unit_axis(format_args!("joints[{i}].axis"), &j.axis)?;
            if let Some(body) = &j.body {
                body.validate(format_args!("joints[{i}].body"))?;
            }
            if let Some(l) = &j.limits {
                l.validate(format_args!("joints[{i}].limits"))?;
            }
        }
        check_finite_all("tip_offset", &self.tip_offset)?;
        check_magnitudes("tip_offset", &self.tip_offset, limits::LENGTH)?;
        check_diagonal("base_stiffness", &self.base_stiffness)?;
        check_diagonal("base_damping", &self.base_damping)?;
        if let Some(m) = &self.base_stiffness_matrix {
            check_psd_matrix("base_stiffness_matrix", m)?;
        }
        if let Some(m) = &self.base_damping_matrix {
            check_psd_matrix("base_damping_matrix", m)?;
        }
        Ok(())
    }

    /// Number of arm joints `N_m`.
    pub fn arm_joints(&self) -> usize {
        self.joints.len()
    }

    /// Number of task rows `N_t` (0 for an invalid task string).
    pub fn task_len(&self) -> usize {
        task_rows(&self.task).map(|r| r.len()).unwrap_or(0)
    }

    /// `K_b`: the full matrix when given, else the diagonal.
    pub fn stiffness_matrix(&self) -> Matrix6<f64> {
        full_or_diagonal(&self.base_stiffness_matrix, &self.base_stiffness)
    }

    /// `D_b`: the full matrix when given, else the diagonal.
    pub fn damping_matrix(&self) -> Matrix6<f64> {
        full_or_diagonal(&self.base_damping_matrix, &self.base_damping)
    }

    /// Parses JSON as [`super::RunParams::from_json_over`] does (unknown fields refused,
    /// missing ones spatial7's) and validates it.
    pub fn from_json(text: &str) -> Result<Self> {
        let mut template = SpatialSystemParams::default();
        template.fill_shape_template();
        template.base_stiffness_matrix = Some([[0.0; 6]; 6]);
        template.base_damping_matrix = Some([[0.0; 6]; 6]);
        let params: SpatialSystemParams = super::parse_json_over(text, &template, &SpatialSystemParams::default())?;
        params.validate()?;
        Ok(params)
    }
}

fn full_or_diagonal(full: &Option<[[f64; 6]; 6]>, diagonal: &[f64; 6]) -> Matrix6<f64> {
    match full {
        Some(rows) => Matrix6::from_fn(|r, c| rows[r][c]),
        None => Matrix6::from_diagonal(&nalgebra::Vector6::from(*diagonal)),
    }
}

impl SystemDescription for SpatialSystemParams {
    type Station = crate::params::SpatialStationParams;
    const MODEL: ModelKind = ModelKind::Spatial;
    const BASE_COORDINATES: usize = 6;

    fn validate(&self) -> Result<()> {
        SpatialSystemParams::validate(self)
    }

    fn arm_joints(&self) -> usize {
        self.joints.len()
    }

    fn task_rows(&self) -> usize {
        self.task_len()
    }

    fn joints_key() -> &'static str {
        "joints"
    }

    fn free_vibration_deflection() -> Vec<f64> {
        vec![0.010, 0.010, 0.010, 0.001, 0.001, 0.001]
    }

    fn scenario() -> RunParams<SpatialSystemParams> {
        spatial7_run()
    }

    fn fill_shape_template(&mut self) {
        if let Some(first) = self.joints.first_mut() {
            first.limits = Some(JointLimits { lower: Some(0.0), upper: Some(0.0), effort: Some(0.0), velocity: Some(0.0) });
        }
    }
}

/// spatial7's run (SCENARIO-3D): the arm at its start posture, `K_p = 200`, `K_d = 14.14`,
/// `D_mc` the paper's per joint group, BEDP's 6-axis `G`, `W = 1e-3`, and the half-size
/// figure-eight in the plane through the start point turned 30 deg about x.
pub fn spatial7_run() -> RunParams<SpatialSystemParams> {
    // COUPLED's posture anchor, firmer than the planar arm's 50 J/rad^2: the spatial arm's
    // four null-space directions left loose put more energy into the base during the
    // figure-eight than NONE does (4.45 against 4.18 J s over 0-40 s); anchored at 1000 the
    // law stays below NONE through the task and takes the residual vibration out after it.
    // Its linearisation is refreshed every 50 ms, not the planar 20 ms: the 26-state Riccati
    // update is most of the step's cost, and the slow spatial modes (0.8-17 rad/s) leave the
    // figures within 0.1 % of the 20 ms ones (0-40 s integral 4.1695 against 4.1667 J s,
    // NONE's 4.1821; E_b(100 s) 5.2e-14 against 5.0e-14 J).
    let gains = GainParams {
        joint_damping: vec![195.0, 195.0, 130.0, 130.0, 130.0, 104.0, 104.0],
        energy_gain: SPATIAL_ENERGY_GAIN.to_vec(),
        coupled_posture_weight: 1000.0,
        coupled_refresh_period: 0.05,
        ..GainParams::default()
    };
    let trajectory = FigureEightParams { amplitude_x: 0.15, amplitude_y: 0.4, period: 40.0, tilt: 30f64.to_radians() };
    let mut run = RunParams::with_system(spatial7(), SPATIAL7_INITIAL_ARM_DEG.iter().map(|d| d.to_radians()).collect(), gains, trajectory);
    // The health of H_bm S relative to ||H_bm||_F: the 6 x 7 H_bm's Frobenius norm stands
    // farther above its 4th singular value than the planar 3 x 3's above its 1st, so the
    // floor is the planar one's tenth. Along the five laws' runs the figure stays above
    // 1.5e-3 (the scenario's "4th singular value above 2e-2 of the largest").
    run.relative_health_floor = 5e-4;
    run
}

/// planar6's run (SCENARIO-3D): the planar scenario's arm, angles, `D_mc` and figure-eight
/// on the 6-DoF base with its `K_b`, `G` and `W`. Its free vibration starts from the planar
/// case's deflection (x, y, rz): the planar arm couples to no other coordinate, which stay 0.
pub fn planar6_run() -> RunParams<SpatialSystemParams> {
    let gains = GainParams { energy_gain: SPATIAL_ENERGY_GAIN.to_vec(), ..GainParams::default() };
    let mut run = RunParams::with_system(planar6(), PLANAR6_INITIAL_ARM_DEG.iter().map(|d| d.to_radians()).collect(), gains, FigureEightParams::default());
    run.free_vibration_deflection = vec![0.010, 0.010, 0.0, 0.0, 0.0, 0.001];
    run
}

/// BEDP's `G` on the 6-DoF base: N s/m (x, y, z), N m s/rad (rx, ry, rz). The in-plane
/// entries are the paper's; g_z the smaller translational one, g_rx large enough to damp the
/// base's roll (SCENARIO-3D).
pub const SPATIAL_ENERGY_GAIN: [f64; 6] = [1500.0, 1000.0, 1000.0, 1500.0, 500.0, 500.0];
