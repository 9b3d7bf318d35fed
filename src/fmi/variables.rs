//! What one FMU variable is: name, type, causality, unit, range, start value, where its
//! value lives and what it depends on. A kind's table (see `tables`) is a `Vec<Variable>`
//! built from the shared row groups of `rows`; it is the single source of the kind's
//! `modelDescription.xml`, getters and setters, range checks, saved states and
//! documentation. A variable's value reference is its position in the table.

use super::adapter::FmuParams;
use super::signals::Signals;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
    /// A state derivative `der(x)` (Model Exchange): read like an output, never set.
    Local,
}

impl Causality {
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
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

/// The families of inputs, which outputs name as their direct dependencies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    Reference,
    BaseForce,
    Mount,
    MeasuredState,
    Torque,
    /// The station's input: the force the arm's mount puts on it.
    MountForce,
    /// Parameters and outputs: nothing depends on them by group.
    None,
}

type ParamGet = Box<dyn Fn(&FmuParams) -> f64 + Send + Sync>;
type ParamSet = Box<dyn Fn(&mut FmuParams, f64) + Send + Sync>;
type SignalGet = Box<dyn Fn(&Signals) -> f64 + Send + Sync>;
type SignalSet = Box<dyn Fn(&mut Signals, f64) + Send + Sync>;

/// Where a variable's value lives.
pub enum Access {
    Parameter { get: ParamGet, set: ParamSet },
    /// An input (settable) or an output (published by the running model).
    Signal { get: SignalGet, set: SignalSet },
}

/// How an initial unknown depends on the knowns of initialization mode.
#[derive(Debug, Clone)]
pub enum InitialDependencies {
    /// No `dependencies` attribute: depends on every known.
    All,
    /// On exactly these variables (names), possibly none.
    On(Vec<String>),
    /// On every known but these (names): the parameters that do not reach it.
    AllExcept(Vec<String>),
}

/// Which continuous states an output or a state derivative depends on (Model Exchange's
/// `ModelStructure`; meaningless in a table without states).
#[derive(Debug, Clone)]
pub enum StateDependencies {
    All,
    /// On exactly these states (names), possibly none.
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
    /// Parameters and inputs: the start value declared (from the parameters the FMU was built with).
    pub start: Option<f64>,
    pub group: Group,
    pub access: Access,
    /// Outputs: the input groups with direct feedthrough at a communication point
    /// (CS `ModelStructure/Outputs`).
    pub output_dependencies: Vec<Group>,
    /// Outputs: dependencies at initialization (`ModelStructure/InitialUnknowns`).
    pub initial_dependencies: InitialDependencies,
    /// Outputs and state derivatives: the continuous states they depend on (with
    /// `output_dependencies`' inputs, `ModelStructure/Outputs` and `Derivatives`).
    pub state_dependencies: StateDependencies,
    /// A state derivative `der(x)`: the value reference of its state `x`.
    pub derivative_of: Option<u32>,
    /// When set, only these inputs (by name) of `output_dependencies`' groups reach it.
    pub only_inputs: Option<Vec<String>>,
}

impl Variable {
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

    pub fn get_parameter(&self, params: &FmuParams) -> Option<f64> {
        match &self.access {
            Access::Parameter { get, .. } => Some(get(params)),
            Access::Signal { .. } => None,
        }
    }

    pub fn get_signal(&self, signals: &Signals) -> Option<f64> {
        match &self.access {
            Access::Signal { get, .. } => Some(get(signals)),
            Access::Parameter { .. } => None,
        }
    }

    /// The value of a parameter or signal.
    pub fn get(&self, params: &FmuParams, signals: &Signals) -> f64 {
        match &self.access {
            Access::Parameter { get, .. } => get(params),
            Access::Signal { get, .. } => get(signals),
        }
    }

    /// Writes a (checked) value of a parameter or an input.
    pub fn set(&self, params: &mut FmuParams, signals: &mut Signals, v: f64) {
        match &self.access {
            Access::Parameter { set, .. } => set(params, v),
            Access::Signal { set, .. } => set(signals, v),
        }
    }
}

/// A row of a table before it gets its place: the parts every row group spells out.
pub struct Row {
    pub name: String,
    pub unit: &'static str,
    pub description: String,
}

impl Row {
    pub fn new(name: impl Into<String>, unit: &'static str, description: impl Into<String>) -> Self {
        Row { name: name.into(), unit, description: description.into() }
    }
}

/// Accumulates a table; value references are positions, start values come from the
/// parameters and signals the FMU is built with.
pub struct TableBuilder<'a> {
    rows: Vec<Variable>,
    start_params: &'a FmuParams,
    start_signals: &'a Signals,
}

impl<'a> TableBuilder<'a> {
    pub fn new(start_params: &'a FmuParams, start_signals: &'a Signals) -> Self {
        TableBuilder { rows: Vec::new(), start_params, start_signals }
    }

    /// The parameters the table's start values come from (some row groups are shaped by
    /// them: a spatial file's full matrices, a joint without a body).
    pub fn start_params(&self) -> &'a FmuParams {
        self.start_params
    }

    pub fn finish(self) -> Vec<Variable> {
        self.rows
    }

    fn push(&mut self, row: Row, ty: VarType, causality: Causality, group: Group, (min, max): (Option<f64>, Option<f64>), access: Access) -> &mut Variable {
        let (variability, initial) = match causality {
            Causality::Parameter => (Variability::Fixed, Some(Initial::Exact)),
            Causality::Input => (Variability::Continuous, None),
            Causality::Output | Causality::Local => (Variability::Continuous, Some(Initial::Calculated)),
        };
        let start = match (&access, causality) {
            (Access::Parameter { get, .. }, _) => Some(get(self.start_params)),
            (Access::Signal { get, .. }, Causality::Input) => Some(get(self.start_signals)),
            _ => None,
        };
        let value_reference = u32::try_from(self.rows.len()).expect("tables hold a few hundred rows");
        self.rows.push(Variable {
            name: row.name,
            value_reference,
            ty,
            causality,
            variability,
            initial,
            unit: (!row.unit.is_empty()).then_some(row.unit),
            description: row.description,
            min,
            max,
            start,
            group,
            access,
            output_dependencies: Vec::new(),
            initial_dependencies: InitialDependencies::All,
            state_dependencies: StateDependencies::All,
            derivative_of: None,
            only_inputs: None,
        });
        self.rows.last_mut().expect("just pushed")
    }

    /// An enumeration parameter.
    pub fn enumeration(&mut self, row: Row, ty: &'static EnumType, get: impl Fn(&FmuParams) -> f64 + Send + Sync + 'static, set: impl Fn(&mut FmuParams, f64) + Send + Sync + 'static) {
        self.push(row, VarType::Enumeration(ty), Causality::Parameter, Group::None, (None, None), Access::Parameter { get: Box::new(get), set: Box::new(set) });
    }

    /// A real parameter with an optional range.
    pub fn parameter(&mut self, row: Row, range: (Option<f64>, Option<f64>), get: impl Fn(&FmuParams) -> f64 + Send + Sync + 'static, set: impl Fn(&mut FmuParams, f64) + Send + Sync + 'static) {
        self.push(row, VarType::Real, Causality::Parameter, Group::None, range, Access::Parameter { get: Box::new(get), set: Box::new(set) });
    }

    /// A real input of `group`.
    pub fn input(&mut self, row: Row, group: Group, get: impl Fn(&Signals) -> f64 + Send + Sync + 'static, set: impl Fn(&mut Signals, f64) + Send + Sync + 'static) {
        self.push(row, VarType::Real, Causality::Input, group, (None, None), Access::Signal { get: Box::new(get), set: Box::new(set) });
    }

    /// A real output with direct feedthrough from the input groups `depends_on`.
    pub fn output(&mut self, row: Row, depends_on: &[Group], initial: InitialDependencies, get: impl Fn(&Signals) -> f64 + Send + Sync + 'static) {
        let v = self.push(row, VarType::Real, Causality::Output, Group::None, (None, None), Access::Signal { get: Box::new(get), set: Box::new(|_, _| {}) });
        v.output_dependencies = depends_on.to_vec();
        v.initial_dependencies = initial;
    }

    /// Narrows the row just added to these inputs of its groups (by name).
    pub fn only_on_inputs(&mut self, names: Vec<String>) {
        self.rows.last_mut().expect("a row was added").only_inputs = Some(names);
    }

    /// Gives the output just added its dependencies on the continuous states.
    pub fn depending_on_states(&mut self, states: StateDependencies) {
        self.rows.last_mut().expect("an output was added").state_dependencies = states;
    }

    /// The state derivative `der(state)` of the state variable called `state` (added
    /// before), depending on the input groups `depends_on` and the states `states`.
    pub fn state_derivative(&mut self, row: Row, state: &str, depends_on: &[Group], states: StateDependencies, initial: InitialDependencies, get: impl Fn(&Signals) -> f64 + Send + Sync + 'static) {
        let of = self.rows.iter().find(|v| v.name == state).unwrap_or_else(|| panic!("der({state}) before its state")).value_reference;
        let v = self.push(row, VarType::Real, Causality::Local, Group::None, (None, None), Access::Signal { get: Box::new(get), set: Box::new(|_, _| {}) });
        v.output_dependencies = depends_on.to_vec();
        v.initial_dependencies = initial;
        v.state_dependencies = states;
        v.derivative_of = Some(of);
    }

    /// An input of `group` or an output depending on `depends_on`, by `causality`: the
    /// row groups whose quantity is one kind's input and another's output.
    #[allow(clippy::too_many_arguments)]
    pub fn signal(
        &mut self,
        causality: Causality,
        row: Row,
        group: Group,
        depends_on: &[Group],
        initial: InitialDependencies,
        get: impl Fn(&Signals) -> f64 + Send + Sync + 'static,
        set: impl Fn(&mut Signals, f64) + Send + Sync + 'static,
    ) {
        match causality {
            Causality::Input => self.input(row, group, get, set),
            Causality::Output => self.output(row, depends_on, initial, get),
            Causality::Parameter | Causality::Local => unreachable!("signals are inputs or outputs"),
        }
    }
}
