//! Serializable parameters: the physical system, the controller gains and a whole run.
//! Defaults are the reference scenario (paper Table I and Section V, with the corrections
//! of the scenario specification). Everything is in SI units, angles in radians.

use serde::{Deserialize, Serialize};

use crate::error::{check_all_finite, check_finite, Error, Result};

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
    pub(crate) fn validate(&self, name: &str) -> Result<()> {
        for (field, v) in [("mass", self.mass), ("inertia", self.inertia), ("length", self.length), ("com", self.com)] {
            check_finite(&format!("{name}.{field}"), v)?;
        }
        for (field, v) in [("mass", self.mass), ("inertia", self.inertia), ("length", self.length)] {
            if v <= 0.0 {
                return Err(Error::InvalidParameter {
                    name: format!("{name}.{field}"),
                    reason: format!("must be positive, got {v}"),
                });
            }
        }
        if !(0.0..=self.length).contains(&self.com) {
            return Err(Error::InvalidParameter {
                name: format!("{name}.com"),
                reason: format!("centre of mass {} m lies outside the body [0, {}] m", self.com, self.length),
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
            link.validate(&format!("links[{i}]"))?;
        }
        check_all_finite("base_stiffness", &self.base_stiffness)?;
        check_all_finite("base_damping", &self.base_damping)?;
        for (name, values) in [("base_stiffness", &self.base_stiffness), ("base_damping", &self.base_damping)] {
            if let Some(v) = values.iter().find(|v| **v < 0.0) {
                return Err(Error::InvalidParameter { name: name.into(), reason: format!("must not be negative, got {v}") });
            }
        }
        Ok(())
    }

    /// Number of arm joints `N_m`.
    pub fn arm_links(&self) -> usize {
        self.links.len()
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
            return Err(Error::InvalidParameter { name: "joint_damping".into(), reason: format!("must not be negative, got {v}") });
        }
        if let Some(v) = self.energy_gain.iter().find(|v| **v < 0.0) {
            return Err(Error::InvalidParameter { name: "energy_gain".into(), reason: format!("must not be negative, got {v}") });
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
                return Err(Error::InvalidParameter { name: name.into(), reason: format!("must be {must}, got {v}") });
            }
        }
        for (name, v) in [("coupled_posture_rate_weight", self.coupled_posture_rate_weight), ("coupled_refresh_period", self.coupled_refresh_period)] {
            if v < 0.0 {
                return Err(Error::InvalidParameter { name: name.into(), reason: format!("must not be negative, got {v}") });
            }
        }
        if !(0.0..=1.0).contains(&self.coupled_feedforward) {
            return Err(Error::InvalidParameter { name: "coupled_feedforward".into(), reason: format!("must be in [0, 1], got {}", self.coupled_feedforward) });
        }
        Ok(())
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
}

impl Default for FigureEightParams {
    fn default() -> Self {
        FigureEightParams { amplitude_x: 0.3, amplitude_y: 0.8, period: 40.0 }
    }
}

impl FigureEightParams {
    pub fn validate(&self) -> Result<()> {
        check_finite("amplitude_x", self.amplitude_x)?;
        check_finite("amplitude_y", self.amplitude_y)?;
        check_finite("period", self.period)?;
        if self.period <= 0.0 {
            return Err(Error::InvalidParameter { name: "period".into(), reason: "must be positive".into() });
        }
        Ok(())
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
        }
    }
}

impl RunParams {
    /// Checks all parts and their sizes against each other.
    pub fn validate(&self) -> Result<()> {
        self.system.validate()?;
        let n = self.system.arm_links();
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
            return Err(Error::InvalidParameter { name: "relative_rank_cutoff".into(), reason: format!("must be in [0, 1), got {}", self.relative_rank_cutoff) });
        }
        if !(self.dt > 0.0 && self.dt <= self.duration) {
            return Err(Error::InvalidParameter { name: "dt".into(), reason: format!("must be in (0, duration], got {}", self.dt) });
        }
        Ok(())
    }

    /// Parses JSON and validates it.
    pub fn from_json(text: &str) -> Result<Self> {
        let params: RunParams = serde_json::from_str(text)?;
        params.validate()?;
        Ok(params)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain data always serializes")
    }
}
