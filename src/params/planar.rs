//! The planar system's parameters: the base body and the links of the planar chain, and
//! the springs on `(x_b, y_b, th_b)` (paper Table I by default).

use serde::{Deserialize, Serialize};

use super::{check_all_in, parse_json, FigureEightParams, GainParams, ModelKind, RunParams, SystemDescription};
use crate::error::{check_all_finite, g, Error, Result};
use crate::limits;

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


impl SystemDescription for SystemParams {
    type Station = crate::params::StationParams;
    const MODEL: ModelKind = ModelKind::Planar;
    const BASE_COORDINATES: usize = 3;

    fn validate(&self) -> Result<()> {
        SystemParams::validate(self)
    }

    fn arm_joints(&self) -> usize {
        self.links.len()
    }

    fn task_rows(&self) -> usize {
        2
    }

    fn joints_key() -> &'static str {
        "links"
    }

    fn free_vibration_deflection() -> Vec<f64> {
        vec![0.010, 0.010, 0.001]
    }

    fn scenario() -> RunParams<SystemParams> {
        RunParams::with_system(SystemParams::default(), INITIAL_ARM_ANGLES_DEG.iter().map(|d| d.to_radians()).collect(), GainParams::default(), FigureEightParams::default())
    }
}

/// The scenario's initial arm angles, deg (the paper prints +19.71 for q1; only -19.71
/// reproduces its start point).
pub const INITIAL_ARM_ANGLES_DEG: [f64; 3] = [-19.71, 45.0, -60.08];
