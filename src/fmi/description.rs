//! `modelDescription.xml`, generated from a kind's variable table with quick-xml + serde,
//! and the GUID: a hash of the whole description (with the GUID left out), so it changes
//! exactly when the interface does (kind, arm size, any start value).

use serde::Serialize;

use super::kind::Kind;
use super::logging::Category;
use super::variables::{Causality, EnumType, InitialDependencies, StateDependencies, VarType, Variable};

/// Where the committed copy of a kind's default description lives, relative to the crate root.
pub fn committed_path(kind: Kind) -> &'static str {
    match kind {
        Kind::ClosedLoop => "fmu/modelDescription.xml",
        Kind::Controller => "fmu/FBRMS_Controller/modelDescription.xml",
        Kind::Plant => "fmu/FBRMS_Plant/modelDescription.xml",
        Kind::Station => "fmu/FBRMS_Station/modelDescription.xml",
    }
}

#[derive(Serialize)]
#[serde(rename = "fmiModelDescription")]
struct ModelDescription {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: &'static str,
    #[serde(rename = "@guid")]
    guid: String,
    #[serde(rename = "@description")]
    description: String,
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@generationTool")]
    generation_tool: String,
    #[serde(rename = "@variableNamingConvention")]
    naming: &'static str,
    #[serde(rename = "@numberOfEventIndicators")]
    event_indicators: u32,
    #[serde(rename = "ModelExchange", skip_serializing_if = "Option::is_none")]
    model_exchange: Option<ModelExchange>,
    #[serde(rename = "CoSimulation")]
    co_simulation: CoSimulation,
    #[serde(rename = "UnitDefinitions")]
    units: UnitDefinitions,
    #[serde(rename = "TypeDefinitions", skip_serializing_if = "Option::is_none")]
    types: Option<TypeDefinitions>,
    #[serde(rename = "LogCategories")]
    log_categories: LogCategories,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: DefaultExperiment,
    #[serde(rename = "ModelVariables")]
    model_variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    model_structure: ModelStructure,
}

#[derive(Serialize)]
struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    variable_step: bool,
    #[serde(rename = "@canInterpolateInputs")]
    interpolate_inputs: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: u32,
    #[serde(rename = "@canRunAsynchronuously")]
    asynchronous: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    only_once: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    no_memory_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    get_set_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    serialize_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    directional_derivative: bool,
}

#[derive(Serialize)]
struct ModelExchange {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@completedIntegratorStepNotNeeded")]
    completed_integrator_step_not_needed: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    only_once: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    no_memory_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    get_set_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    serialize_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    directional_derivative: bool,
}

/// The Model Exchange capabilities of the kinds that provide it (the same binary and
/// modelIdentifier as their co-simulation); `fmi2CompletedIntegratorStep` does nothing.
fn model_exchange(kind: Kind) -> Option<ModelExchange> {
    kind.has_model_exchange().then(|| ModelExchange {
        model_identifier: kind.model_identifier(),
        needs_execution_tool: false,
        completed_integrator_step_not_needed: true,
        only_once: false,
        no_memory_functions: true,
        get_set_state: true,
        serialize_state: true,
        directional_derivative: kind.has_directional_derivative(),
    })
}

/// The capabilities the binary implements for every kind; the exported functions answer accordingly.
fn capabilities(kind: Kind) -> CoSimulation {
    CoSimulation {
        model_identifier: kind.model_identifier(),
        needs_execution_tool: false,
        variable_step: true,
        interpolate_inputs: false,
        max_output_derivative_order: 0,
        asynchronous: false,
        only_once: false,
        no_memory_functions: true,
        get_set_state: true,
        serialize_state: true,
        directional_derivative: false,
    }
}

#[derive(Serialize)]
struct UnitDefinitions {
    #[serde(rename = "Unit")]
    units: Vec<Unit>,
}

#[derive(Serialize)]
struct Unit {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "BaseUnit")]
    base: BaseUnit,
}

#[derive(Serialize, Default)]
struct BaseUnit {
    #[serde(rename = "@kg", skip_serializing_if = "is_zero")]
    kg: i32,
    #[serde(rename = "@m", skip_serializing_if = "is_zero")]
    m: i32,
    #[serde(rename = "@s", skip_serializing_if = "is_zero")]
    s: i32,
    #[serde(rename = "@rad", skip_serializing_if = "is_zero")]
    rad: i32,
}

fn is_zero(v: &i32) -> bool {
    *v == 0
}

/// Every unit the table uses, in SI base units `(kg, m, s, rad)`.
const UNITS: [(&str, [i32; 4]); 22] = [
    ("1", [0, 0, 0, 0]),
    ("kg", [1, 0, 0, 0]),
    ("m", [0, 1, 0, 0]),
    ("s", [0, 0, 1, 0]),
    ("rad", [0, 0, 0, 1]),
    ("kg.m2", [1, 2, 0, 0]),
    ("m/s", [0, 1, -1, 0]),
    ("m/s2", [0, 1, -2, 0]),
    ("rad/s", [0, 0, -1, 1]),
    ("1/s", [0, 0, -1, 0]),
    ("1/s2", [0, 0, -2, 0]),
    ("N", [1, 1, -2, 0]),
    ("N.m", [1, 2, -2, 0]),
    ("N/m", [1, 0, -2, 0]),
    ("N.m/rad", [1, 2, -2, -1]),
    ("N.s/m", [1, 0, -1, 0]),
    ("N.m.s/rad", [1, 2, -1, -1]),
    ("1/(N2.s)", [-2, -2, 3, 0]),
    ("J.s", [1, 2, -1, 0]),
    // COUPLED's weights: its cost is in joules.
    ("J/rad2", [1, 2, -2, -2]),
    ("J.s2/rad2", [1, 2, 0, -2]),
    ("J.s4/rad2", [1, 2, 2, -2]),
];
/// The joule, declared apart because it shares its base units with the newton metre.
const JOULE: (&str, [i32; 4]) = ("J", [1, 2, -2, 0]);
/// Units declared only by the tables that use them (Model Exchange's accelerations), so
/// the descriptions, and GUIDs, of the kinds without them stay as they were.
const UNITS_WHEN_USED: [(&str, [i32; 4]); 1] = [("rad/s2", [0, 0, -2, 1])];

fn all_units(variables: &[Variable]) -> impl Iterator<Item = (&'static str, [i32; 4])> + '_ {
    let used = move |(name, _): &(&'static str, [i32; 4])| variables.iter().any(|v| v.unit == Some(*name));
    UNITS.into_iter().chain(std::iter::once(JOULE)).chain(UNITS_WHEN_USED.into_iter().filter(used))
}

#[derive(Serialize)]
struct TypeDefinitions {
    #[serde(rename = "SimpleType")]
    types: Vec<SimpleType>,
}

#[derive(Serialize)]
struct SimpleType {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "Enumeration")]
    enumeration: EnumerationType,
}

#[derive(Serialize)]
struct EnumerationType {
    #[serde(rename = "Item")]
    items: Vec<Item>,
}

#[derive(Serialize)]
struct Item {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@value")]
    value: i32,
    #[serde(rename = "@description")]
    description: &'static str,
}

#[derive(Serialize)]
struct LogCategories {
    #[serde(rename = "Category")]
    categories: Vec<CategoryEntry>,
}

#[derive(Serialize)]
struct CategoryEntry {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
}

#[derive(Serialize)]
struct DefaultExperiment {
    #[serde(rename = "@startTime")]
    start: &'static str,
    #[serde(rename = "@stopTime")]
    stop: &'static str,
    #[serde(rename = "@stepSize")]
    step: &'static str,
}

#[derive(Serialize)]
struct ModelVariables {
    #[serde(rename = "ScalarVariable")]
    variables: Vec<ScalarVariable>,
}

#[derive(Serialize)]
struct ScalarVariable {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@description")]
    description: String,
    #[serde(rename = "@causality")]
    causality: &'static str,
    #[serde(rename = "@variability")]
    variability: &'static str,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    initial: Option<&'static str>,
    #[serde(rename = "Real", skip_serializing_if = "Option::is_none")]
    real: Option<RealAttributes>,
    #[serde(rename = "Enumeration", skip_serializing_if = "Option::is_none")]
    enumeration: Option<EnumerationAttributes>,
}

#[derive(Serialize)]
struct RealAttributes {
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    unit: Option<&'static str>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<String>,
    /// A state derivative's state (1-based index in `ModelVariables`).
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    derivative: Option<usize>,
}

#[derive(Serialize)]
struct EnumerationAttributes {
    #[serde(rename = "@declaredType")]
    declared_type: &'static str,
    #[serde(rename = "@start")]
    start: i32,
}

#[derive(Serialize)]
struct ModelStructure {
    #[serde(rename = "Outputs")]
    outputs: Unknowns,
    #[serde(rename = "Derivatives", skip_serializing_if = "Option::is_none")]
    derivatives: Option<Unknowns>,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: Unknowns,
}

#[derive(Serialize)]
struct Unknowns {
    #[serde(rename = "Unknown")]
    unknowns: Vec<Unknown>,
}

#[derive(Serialize)]
struct Unknown {
    #[serde(rename = "@index")]
    index: usize,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
}

/// Shortest text that parses back to the same `f64`.
fn number(v: f64) -> String {
    format!("{v}")
}

fn scalar_variable(v: &Variable) -> ScalarVariable {
    let (real, enumeration) = match v.ty {
        VarType::Real => (
            Some(RealAttributes { unit: v.unit, min: v.min.map(number), max: v.max.map(number), start: v.start.map(number), derivative: v.derivative_of.map(|vr| vr as usize + 1) }),
            None,
        ),
        VarType::Enumeration(e) => (None, Some(EnumerationAttributes { declared_type: e.name, start: v.start.expect("enumerations are parameters") as i32 })),
    };
    ScalarVariable {
        name: v.name.clone(),
        value_reference: v.value_reference,
        description: v.description.clone(),
        causality: v.causality.name(),
        variability: v.variability.name(),
        initial: v.initial.map(|i| i.name()),
        real,
        enumeration,
    }
}

/// 1-based position in `ModelVariables` of the variable called `name`.
fn index_of(variables: &[Variable], name: &str) -> usize {
    variables.iter().position(|v| v.name == name).unwrap_or_else(|| panic!("dependency on unknown variable `{name}`")) + 1
}

fn index_list(mut indices: Vec<usize>) -> String {
    indices.sort_unstable();
    indices.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" ")
}

fn model_structure(variables: &[Variable]) -> ModelStructure {
    let numbered = || variables.iter().enumerate().map(|(i, v)| (i + 1, v));
    let outputs: Vec<(usize, &Variable)> = numbered().filter(|(_, v)| v.causality == Causality::Output).collect();
    let derivatives: Vec<(usize, &Variable)> = numbered().filter(|(_, v)| v.derivative_of.is_some()).collect();
    // The continuous states (Model Exchange): the variables a derivative names.
    let states: Vec<usize> = derivatives.iter().map(|(_, v)| v.derivative_of.expect("filtered") as usize + 1).collect();
    // The knowns an unknown depends on: the inputs of the groups it names and, in a table
    // with continuous states, the states it names.
    let dependencies = |v: &Variable| {
        let mut knowns: Vec<usize> = numbered().filter(|(_, i)| i.causality == Causality::Input && v.output_dependencies.contains(&i.group) && v.only_inputs.as_ref().map_or(true, |names| names.contains(&i.name))).map(|(k, _)| k).collect();
        match &v.state_dependencies {
            StateDependencies::All => knowns.extend(&states),
            StateDependencies::On(names) => knowns.extend(names.iter().map(|n| index_of(variables, n)).filter(|k| states.contains(k))),
        }
        index_list(knowns)
    };
    // The knowns of initialization mode: the parameters (all `initial="exact"`) and the inputs.
    let initial_knowns = || numbered().filter(|(_, v)| matches!(v.causality, Causality::Parameter | Causality::Input)).map(|(k, _)| k);
    let initial_dependencies = |v: &Variable| match &v.initial_dependencies {
        InitialDependencies::All => None,
        InitialDependencies::On(names) => Some(index_list(names.iter().map(|n| index_of(variables, n)).collect())),
        InitialDependencies::AllExcept(names) => {
            let excluded: Vec<usize> = names.iter().map(|n| index_of(variables, n)).collect();
            Some(index_list(initial_knowns().filter(|k| !excluded.contains(k)).collect()))
        }
    };
    // Every output and every state derivative is `initial="calculated"`, so each is an
    // initial unknown (the states are outputs), in the order of their indices.
    let mut initial: Vec<(usize, &Variable)> = outputs.iter().chain(&derivatives).copied().collect();
    initial.sort_by_key(|(i, _)| *i);
    ModelStructure {
        outputs: Unknowns { unknowns: outputs.iter().map(|(i, v)| Unknown { index: *i, dependencies: Some(dependencies(v)) }).collect() },
        derivatives: (!derivatives.is_empty()).then(|| Unknowns { unknowns: derivatives.iter().map(|(i, v)| Unknown { index: *i, dependencies: Some(dependencies(v)) }).collect() }),
        initial_unknowns: Unknowns { unknowns: initial.iter().map(|(i, v)| Unknown { index: *i, dependencies: initial_dependencies(v) }).collect() },
    }
}

fn enum_type(e: &'static EnumType) -> SimpleType {
    SimpleType {
        name: e.name,
        description: e.description,
        enumeration: EnumerationType { items: e.items.iter().enumerate().map(|(i, (name, description))| Item { name, value: i as i32, description }).collect() },
    }
}

/// The enumeration types the table uses, once each, in order of first use.
fn enum_types(variables: &[Variable]) -> Option<TypeDefinitions> {
    let mut types: Vec<&'static EnumType> = Vec::new();
    for v in variables {
        if let VarType::Enumeration(e) = v.ty {
            if !types.iter().any(|t| std::ptr::eq(*t, e)) {
                types.push(e);
            }
        }
    }
    (!types.is_empty()).then(|| TypeDefinitions { types: types.into_iter().map(enum_type).collect() })
}

fn description_with_guid(kind: Kind, arm: &str, variables: &[Variable], guid: String) -> ModelDescription {
    ModelDescription {
        fmi_version: "2.0",
        model_name: kind.model_identifier(),
        guid,
        description: kind.summary(arm),
        version: env!("CARGO_PKG_VERSION"),
        generation_tool: format!("fbrms {}", env!("CARGO_PKG_VERSION")),
        naming: "structured",
        event_indicators: 0,
        model_exchange: model_exchange(kind),
        co_simulation: capabilities(kind),
        units: UnitDefinitions {
            units: all_units(variables).map(|(name, [kg, m, s, rad])| Unit { name, base: BaseUnit { kg, m, s, rad } }).collect(),
        },
        types: enum_types(variables),
        log_categories: LogCategories { categories: Category::ALL.iter().map(|c| CategoryEntry { name: c.name(), description: c.description() }).collect() },
        default_experiment: DefaultExperiment { start: "0", stop: "100", step: "0.001" },
        model_variables: ModelVariables { variables: variables.iter().map(scalar_variable).collect() },
        model_structure: model_structure(variables),
    }
}

fn render(d: &ModelDescription) -> String {
    let mut body = String::new();
    let mut ser = quick_xml::se::Serializer::new(&mut body);
    ser.indent(' ', 2);
    d.serialize(ser).expect("the description is plain data");
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{body}\n")
}

/// FNV-1a, 64 bit, from a given offset basis: stable across platforms and releases.
pub fn fnv1a(bytes: &[u8], basis: u64) -> u64 {
    bytes.iter().fold(basis, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// The GUID of a description text (rendered with an empty GUID).
pub fn guid_of(text: &str) -> String {
    let a = fnv1a(text.as_bytes(), 0xcbf2_9ce4_8422_2325);
    let b = fnv1a(text.as_bytes(), a ^ 0x9e37_79b9_7f4a_7c15);
    let hex = format!("{a:016x}{b:016x}");
    format!("{{{}-{}-{}-{}-{}}}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32])
}

/// The GUID and the `modelDescription.xml` text of a kind's table.
pub fn generate(kind: Kind, arm: &str, variables: &[Variable]) -> (String, String) {
    let guid = guid_of(&render(&description_with_guid(kind, arm, variables, String::new())));
    let xml = render(&description_with_guid(kind, arm, variables, guid.clone()));
    (guid, xml)
}
