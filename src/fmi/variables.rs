//! The FMU's variables: one table, the single source of truth. `modelDescription.xml`, the
//! getters and setters, range checks, saved states and the documentation all read it.
//! A variable's value reference is its position in the table.

use std::sync::LazyLock;

use crate::control::Law;

use super::adapter::{FmuInputs, FmuParams, FmuSimulation, ReferenceSource, ARM_LINKS};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
}

impl Causality {
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Continuous,
}

impl Variability {
    pub fn name(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Continuous => "continuous",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Calculated,
}

impl Initial {
    pub fn name(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Calculated => "calculated",
        }
    }
}

/// An enumeration type: its name and its items `(name, description)`, valued 0, 1, ...
#[derive(Debug)]
pub struct EnumType {
    pub name: &'static str,
    pub description: &'static str,
    pub items: &'static [(&'static str, &'static str)],
}

/// The laws' registry ([`crate::control::registry`]) is the source of the items.
pub static LAW_TYPE: EnumType = EnumType { name: "Law", description: "Null-space reaction-control law", items: &crate::control::registry::ENUMERATION_ITEMS };

pub static REFERENCE_SOURCE_TYPE: EnumType = EnumType {
    name: "ReferenceSource",
    description: "Where the end-effector reference comes from",
    items: &[
        ("figure_eight", "the internal figure-eight (A_x, A_y, T_traj) centred on the initial tip position"),
        ("external", "the inputs x_d, y_d, vx_d, vy_d, ax_d, ay_d"),
    ],
};

#[derive(Debug, Clone, Copy)]
pub enum VarType {
    Real,
    Enumeration(&'static EnumType),
}

type ParamGet = Box<dyn Fn(&FmuParams) -> f64 + Send + Sync>;
type ParamSet = Box<dyn Fn(&mut FmuParams, f64) + Send + Sync>;
type InputGet = Box<dyn Fn(&FmuInputs) -> f64 + Send + Sync>;
type InputSet = Box<dyn Fn(&mut FmuInputs, f64) + Send + Sync>;
type OutputGet = Box<dyn Fn(&FmuSimulation) -> f64 + Send + Sync>;

/// Where a variable's value lives.
pub enum Access {
    Parameter { get: ParamGet, set: ParamSet },
    Input { get: InputGet, set: InputSet },
    /// Computed from the simulation's current (refreshed) state.
    Output(OutputGet),
}

/// How an initial unknown depends on the knowns of initialization mode.
#[derive(Debug, Clone)]
pub enum InitialDependencies {
    /// No `dependencies` attribute: depends on every known.
    All,
    /// On exactly these variables (names), possibly none.
    On(Vec<String>),
}

pub struct Variable {
    pub name: String,
    pub value_reference: u32,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub unit: Option<&'static str>,
    pub description: String,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub access: Access,
    /// For outputs: the inputs with direct feedthrough to it (CS `ModelStructure/Outputs`).
    pub output_dependencies: Vec<&'static str>,
    /// For outputs: dependencies at initialization (`ModelStructure/InitialUnknowns`).
    pub initial_dependencies: InitialDependencies,
}

impl Variable {
    /// The declared start value (parameters and inputs), from the library's defaults.
    pub fn start(&self) -> Option<f64> {
        match &self.access {
            Access::Parameter { get, .. } => Some(get(&FmuParams::default())),
            Access::Input { get, .. } => Some(get(&FmuInputs::default())),
            Access::Output(_) => None,
        }
    }

    /// Checks a value against the type and the declared range; the reason when it fails.
    pub fn check_value(&self, v: f64) -> Result<(), String> {
        if !v.is_finite() {
            return Err(format!("`{}` cannot be set to {v}: values must be finite", self.name));
        }
        if let VarType::Enumeration(e) = self.ty {
            if v.fract() != 0.0 || v < 0.0 || v >= e.items.len() as f64 {
                return Err(format!("`{}` = {v} is not an item of {} (0..={})", self.name, e.name, e.items.len() - 1));
            }
        }
        if let Some(min) = self.min {
            if v < min {
                return Err(format!("`{}` = {v} is below its minimum {min}", self.name));
            }
        }
        if let Some(max) = self.max {
            if v > max {
                return Err(format!("`{}` = {v} is above its maximum {max}", self.name));
            }
        }
        Ok(())
    }
}

/// Accumulates the table; value references are positions.
struct Builder(Vec<Variable>);

impl Builder {
    #[allow(clippy::too_many_arguments)]
    fn push(&mut self, name: String, ty: VarType, causality: Causality, unit: Option<&'static str>, description: String, min: Option<f64>, max: Option<f64>, access: Access) {
        let (variability, initial) = match causality {
            Causality::Parameter => (Variability::Fixed, Some(Initial::Exact)),
            Causality::Input => (Variability::Continuous, None),
            Causality::Output => (Variability::Continuous, Some(Initial::Calculated)),
        };
        let value_reference = self.0.len() as u32;
        self.0.push(Variable {
            name,
            value_reference,
            ty,
            causality,
            variability,
            initial,
            unit,
            description,
            min,
            max,
            access,
            output_dependencies: Vec::new(),
            initial_dependencies: InitialDependencies::All,
        });
    }

    fn param(&mut self, name: impl Into<String>, unit: &'static str, description: impl Into<String>, min: Option<f64>, get: impl Fn(&FmuParams) -> f64 + Send + Sync + 'static, set: impl Fn(&mut FmuParams, f64) + Send + Sync + 'static) {
        let unit = (!unit.is_empty()).then_some(unit);
        self.push(name.into(), VarType::Real, Causality::Parameter, unit, description.into(), min, None, Access::Parameter { get: Box::new(get), set: Box::new(set) });
    }

    fn input(&mut self, name: &str, unit: &'static str, description: &str, get: impl Fn(&FmuInputs) -> f64 + Send + Sync + 'static, set: impl Fn(&mut FmuInputs, f64) + Send + Sync + 'static) {
        self.push(name.into(), VarType::Real, Causality::Input, Some(unit), description.into(), None, None, Access::Input { get: Box::new(get), set: Box::new(set) });
    }

    fn output(&mut self, name: impl Into<String>, unit: &'static str, description: impl Into<String>, depends_on: &[&'static str], initial: InitialDependencies, get: impl Fn(&FmuSimulation) -> f64 + Send + Sync + 'static) {
        let unit = (!unit.is_empty()).then_some(unit);
        self.push(name.into(), VarType::Real, Causality::Output, unit, description.into(), None, None, Access::Output(Box::new(get)));
        let v = self.0.last_mut().expect("just pushed");
        v.output_dependencies = depends_on.to_vec();
        v.initial_dependencies = initial;
    }
}

const REFERENCE_INPUTS: [&str; 6] = ["x_d", "y_d", "vx_d", "vy_d", "ax_d", "ay_d"];
const ALL_INPUTS: [&str; 9] = ["x_d", "y_d", "vx_d", "vy_d", "ax_d", "ay_d", "F_base_x", "F_base_y", "M_base_z"];
const BASE_AXES: [&str; 3] = ["x", "y", "rotation"];

fn build() -> Vec<Variable> {
    let mut b = Builder(Vec::new());
    b.push(
        "controller".into(),
        VarType::Enumeration(&LAW_TYPE),
        Causality::Parameter,
        None,
        format!("Null-space reaction-control law: {}", Law::codes_text()),
        None,
        None,
        Access::Parameter { get: Box::new(|p| p.law.code() as f64), set: Box::new(|p, v| p.law = Law::from_code(v as i32).expect("checked against the items")) },
    );
    b.push(
        "reference_source".into(),
        VarType::Enumeration(&REFERENCE_SOURCE_TYPE),
        Causality::Parameter,
        None,
        "End-effector reference: internal figure_eight (0) or the external inputs x_d..ay_d (1)".into(),
        None,
        None,
        Access::Parameter {
            get: Box::new(|p| p.reference_source as i32 as f64),
            set: Box::new(|p, v| p.reference_source = ReferenceSource::from_code(v as i32).expect("checked against the items")),
        },
    );

    // Controller gains.
    b.param("Kp", "1/s2", "Task position gain, K_p = Kp I (eq 41)", Some(0.0), |p| p.run.gains.kp, |p, v| p.run.gains.kp = v);
    b.param("Kd", "1/s", "Task velocity gain, K_d = Kd I (eq 41)", Some(0.0), |p| p.run.gains.kd, |p, v| p.run.gains.kd = v);
    for i in 0..ARM_LINKS {
        b.param(format!("D_mc[{}]", i + 1), "N.m.s/rad", format!("Joint damping of the self-motion, joint {} (D_mc, eq 42)", i + 1), Some(0.0), move |p| p.run.gains.joint_damping[i], move |p, v| p.run.gains.joint_damping[i] = v);
    }
    for (i, unit) in ["N.s/m", "N.s/m", "N.m.s/rad"].into_iter().enumerate() {
        b.param(format!("G[{}]", i + 1), unit, format!("BEDP base damping gain, {} axis (G, eq 29)", BASE_AXES[i]), Some(0.0), move |p| p.run.gains.energy_gain[i], move |p, v| p.run.gains.energy_gain[i] = v);
    }
    b.param("W", "1/(N2.s)", "LQR weight of the base reaction, W = W I (eq 33); its third axis weighs N m^2 alike", Some(0.0), |p| p.run.gains.lqr_weight, |p, v| p.run.gains.lqr_weight = v);

    // Base springs and dampers.
    for (i, unit) in ["N/m", "N/m", "N.m/rad"].into_iter().enumerate() {
        b.param(format!("K_b[{}]", i + 1), unit, format!("Base spring stiffness, {} axis", BASE_AXES[i]), Some(0.0), move |p| p.run.system.base_stiffness[i], move |p, v| p.run.system.base_stiffness[i] = v);
    }
    for (i, unit) in ["N.s/m", "N.s/m", "N.m.s/rad"].into_iter().enumerate() {
        b.param(format!("D_b[{}]", i + 1), unit, format!("Base viscous damping, {} axis", BASE_AXES[i]), Some(0.0), move |p| p.run.system.base_damping[i], move |p, v| p.run.system.base_damping[i] = v);
    }

    // Bodies.
    b.param("m_base", "kg", "Mass of the base body", Some(0.0), |p| p.run.system.base.mass, |p, v| p.run.system.base.mass = v);
    b.param("I_base", "kg.m2", "Moment of inertia of the base body about its centre of mass", Some(0.0), |p| p.run.system.base.inertia, |p, v| p.run.system.base.inertia = v);
    b.param("l_base", "m", "Length of the base body, from its spring-mounted root to joint 1", Some(0.0), |p| p.run.system.base.length, |p, v| p.run.system.base.length = v);
    b.param("lc_base", "m", "Distance from the base root to the base body's centre of mass", Some(0.0), |p| p.run.system.base.com, |p, v| p.run.system.base.com = v);
    for i in 0..ARM_LINKS {
        let n = i + 1;
        b.param(format!("m_link[{n}]"), "kg", format!("Mass of link {n}"), Some(0.0), move |p| p.run.system.links[i].mass, move |p, v| p.run.system.links[i].mass = v);
        b.param(format!("I_link[{n}]"), "kg.m2", format!("Moment of inertia of link {n} about its centre of mass"), Some(0.0), move |p| p.run.system.links[i].inertia, move |p, v| p.run.system.links[i].inertia = v);
        b.param(format!("l_link[{n}]"), "m", format!("Length of link {n}, joint to joint (link 3: joint to tip)"), Some(0.0), move |p| p.run.system.links[i].length, move |p, v| p.run.system.links[i].length = v);
        b.param(format!("lc_link[{n}]"), "m", format!("Distance from joint {n} to the centre of mass of link {n}"), Some(0.0), move |p| p.run.system.links[i].com, move |p, v| p.run.system.links[i].com = v);
    }

    // Initial state.
    for i in 0..ARM_LINKS {
        b.param(format!("q_m_start[{}]", i + 1), "rad", format!("Initial angle of joint {} relative to the previous body", i + 1), None, move |p| p.run.initial_arm_angles[i], move |p, v| p.run.initial_arm_angles[i] = v);
    }
    for (i, unit) in ["m", "m", "rad"].into_iter().enumerate() {
        b.param(format!("q_b_start[{}]", i + 1), unit, format!("Initial base deflection, {} axis", BASE_AXES[i]), None, move |p| p.run.initial_base_deflection[i], move |p, v| p.run.initial_base_deflection[i] = v);
    }

    // Internal reference and integration.
    b.param("A_x", "m", "Figure-eight half-width in x (internal reference)", None, |p| p.run.trajectory.amplitude_x, |p, v| p.run.trajectory.amplitude_x = v);
    b.param("A_y", "m", "Figure-eight half-height in y (internal reference)", None, |p| p.run.trajectory.amplitude_y, |p, v| p.run.trajectory.amplitude_y = v);
    b.param("T_traj", "s", "Duration of the figure-eight's one cycle; the point is held afterwards", Some(0.0), |p| p.run.trajectory.period, |p, v| p.run.trajectory.period = v);
    b.param("dt", "s", "Largest internal RK4 step; a communication step is split into steps of dt, the last one shorter", Some(0.0), |p| p.run.dt, |p, v| p.run.dt = v);

    // Inputs.
    b.input("x_d", "m", "External reference: desired tip x position", |u| u.reference.position.x, |u, v| u.reference.position.x = v);
    b.input("y_d", "m", "External reference: desired tip y position", |u| u.reference.position.y, |u, v| u.reference.position.y = v);
    b.input("vx_d", "m/s", "External reference: desired tip x velocity", |u| u.reference.velocity.x, |u, v| u.reference.velocity.x = v);
    b.input("vy_d", "m/s", "External reference: desired tip y velocity", |u| u.reference.velocity.y, |u, v| u.reference.velocity.y = v);
    b.input("ax_d", "m/s2", "External reference: desired tip x acceleration", |u| u.reference.acceleration.x, |u, v| u.reference.acceleration.x = v);
    b.input("ay_d", "m/s2", "External reference: desired tip y acceleration", |u| u.reference.acceleration.y, |u, v| u.reference.acceleration.y = v);
    b.input("F_base_x", "N", "External force on the base root, x, world frame", |u| u.base_force.x, |u, v| u.base_force.x = v);
    b.input("F_base_y", "N", "External force on the base root, y, world frame", |u| u.base_force.y, |u, v| u.base_force.y = v);
    b.input("M_base_z", "N.m", "External torque on the base about z", |u| u.base_force.z, |u, v| u.base_force.z = v);

    // Outputs. Positions and rates have no direct feedthrough from the inputs.
    let on = |names: Vec<String>| InitialDependencies::On(names);
    for (i, unit) in ["m", "m", "rad"].into_iter().enumerate() {
        b.output(format!("q_b[{}]", i + 1), unit, format!("Base deflection, {} axis", BASE_AXES[i]), &[], on(vec![format!("q_b_start[{}]", i + 1)]), move |s| s.state().q.base[i]);
    }
    for i in 0..ARM_LINKS {
        b.output(format!("q_m[{}]", i + 1), "rad", format!("Angle of joint {}", i + 1), &[], on(vec![format!("q_m_start[{}]", i + 1)]), move |s| s.state().q.arm[i]);
    }
    for (i, unit) in ["m/s", "m/s", "rad/s"].into_iter().enumerate() {
        b.output(format!("qd_b[{}]", i + 1), unit, format!("Base deflection rate, {} axis", BASE_AXES[i]), &[], on(vec![]), move |s| s.state().qd.base[i]);
    }
    for i in 0..ARM_LINKS {
        b.output(format!("qd_m[{}]", i + 1), "rad/s", format!("Rate of joint {}", i + 1), &[], on(vec![]), move |s| s.state().qd.arm[i]);
    }
    b.output("x_E", "m", "End-effector (tip) x position", &[], InitialDependencies::All, |s| s.snapshot().control.tip.x);
    b.output("y_E", "m", "End-effector (tip) y position", &[], InitialDependencies::All, |s| s.snapshot().control.tip.y);
    b.output("x_ref", "m", "Reference tip x position in use (internal figure-eight or x_d)", &["x_d"], InitialDependencies::All, |s| s.snapshot().reference.position.x);
    b.output("y_ref", "m", "Reference tip y position in use (internal figure-eight or y_d)", &["y_d"], InitialDependencies::All, |s| s.snapshot().reference.position.y);
    b.output("tracking_error", "m", "Tracking error norm |x - x_d|", &["x_d", "y_d"], InitialDependencies::All, |s| s.snapshot().control.tracking_error());
    for (i, unit) in ["N", "N", "N.m"].into_iter().enumerate() {
        b.output(format!("F_ext[{}]", i + 1), unit, format!("Reaction of the arm on the base, F_ext = H_bm qdd_m + C_b (eq 7), {} axis", BASE_AXES[i]), &ALL_INPUTS, InitialDependencies::All, move |s| s.snapshot().reaction[i]);
    }
    b.output("base_energy", "J", "Base energy E_b = 1/2 qd_b^T H_b qd_b + 1/2 q_b^T K_b q_b (eq 25)", &[], InitialDependencies::All, |s| s.snapshot().control.base_energy);
    b.output("base_energy_integral", "J.s", "Time integral of E_b since the start (trapezoidal over the internal steps)", &[], InitialDependencies::All, |s| s.base_energy_integral());
    for i in 0..ARM_LINKS {
        b.output(format!("tau[{}]", i + 1), "N.m", format!("Torque of joint {} commanded by the controller", i + 1), &REFERENCE_INPUTS, InitialDependencies::All, move |s| s.snapshot().control.tau[i]);
    }
    b.output(
        "redundancy_health",
        "",
        "Health of the redundancy resolution: smallest kept singular value of H_bm S over ||H_bm||_F (dimensionless); the reaction laws stop below 5e-3",
        &[],
        InitialDependencies::All,
        |s| s.snapshot().control.relative_health,
    );
    b.0
}

/// The table, built once.
pub static VARIABLES: LazyLock<Vec<Variable>> = LazyLock::new(build);

pub fn variables() -> &'static [Variable] {
    &VARIABLES
}

/// The variable with value reference `vr`.
pub fn by_reference(vr: u32) -> Option<&'static Variable> {
    variables().get(vr as usize)
}

pub fn by_name(name: &str) -> Option<&'static Variable> {
    variables().iter().find(|v| v.name == name)
}
