//! An FMU's interface: its kind, its start values, its variable table, its
//! `modelDescription.xml` and GUID, all derived from one kind and one set of run
//! parameters. Built once per distinct resources file and cached process-wide, so a master
//! that instantiates the same FMU 100 000 times builds the table once.

use std::sync::{Arc, LazyLock, Mutex};

use crate::control::Law;
use crate::error::{Error, Result};
use crate::params::{AnyRunParams, ModelKind, RunParams};
use crate::{MAX_ARM_LINKS, MAX_SPATIAL_JOINTS};

use super::adapter::{start_signals, FmuParams};
use super::description;
use super::kind::{arm_phrase, station_phrase, Kind};
use super::resources::{directory_of, ResourceFile, RESOURCE_FILE};
use super::signals::Signals;
use super::tables::table;
use super::variables::Variable;

pub struct Interface {
    pub kind: Kind,
    /// Start values of the parameters and the signals (inputs).
    pub params: FmuParams,
    pub signals: Signals,
    pub variables: Vec<Variable>,
    /// Model Exchange's continuous states (the table's state derivatives; 0 without).
    state_count: usize,
    /// By value reference: which continuous state a variable is, or whose derivative.
    state_index: Vec<Option<u16>>,
    derivative_index: Vec<Option<u16>>,
    guid: String,
    xml: String,
}

impl std::fmt::Debug for Interface {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Interface({}, {} {} joints, {})", self.kind.name(), self.params.model().name(), self.links(), self.guid)
    }
}

/// The run parameters of `kind`, with one model of the system: the controller's own
/// (`controller_system`) for the controller, the truth (`system`) for the plant. The closed
/// loop declares one set of system parameters, so it refuses a separate controller model
/// rather than hide it behind them.
fn one_model(kind: Kind, mut run: AnyRunParams) -> Result<AnyRunParams> {
    crate::params::either!(&mut run, r => match (kind, r.controller_system.take()) {
        (Kind::Controller, Some(own)) => r.system = own,
        (Kind::ClosedLoop, Some(_)) => {
            return Err(Error::InvalidParameter {
                name: "controller_system".into(),
                reason: "the closed-loop FMU has one model of the system; for a controller with its own model use FBRMS_Controller.fmu (its model) with FBRMS_Plant.fmu (the truth)".into(),
            })
        }
        _ => {}
    });
    Ok(run)
}

/// A resources file is a few kilobytes; anything past this is not one.
const MAX_RESOURCE_BYTES: u64 = 1 << 20;

/// Reads a resources file, refusing one too large to be one before reading it.
fn read_bounded(path: &std::path::Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?.take(MAX_RESOURCE_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_RESOURCE_BYTES {
        return Err(std::io::Error::other(format!("larger than {MAX_RESOURCE_BYTES} bytes: not an FBRMS resources file")));
    }
    Ok(bytes)
}

impl Interface {
    /// The interface of `kind` for the arm and start values of `run`, the law's start value
    /// the default one (see [`FmuParams::from_run`]).
    pub fn new<R: Clone + Into<AnyRunParams>>(kind: Kind, run: &R) -> Result<Interface> {
        Interface::with_law(kind, run, None)
    }

    /// The interface of `kind` for the arm and start values of `run`, with `law` (when given)
    /// as the start value of the law parameter `controller` of the kinds that have it:
    /// masters that cannot set an FMI enumeration (libcosim ignores them) choose it here.
    pub fn with_law<R: Clone + Into<AnyRunParams>>(kind: Kind, run: &R, law: Option<Law>) -> Result<Interface> {
        let run: AnyRunParams = run.clone().into();
        let (model, joints, rows) = (run.model(), run.arm_joints(), run.task_rows());
        let (smallest, largest) = match model {
            ModelKind::Planar => (2, MAX_ARM_LINKS),
            ModelKind::Spatial => (rows.max(2), MAX_SPATIAL_JOINTS),
        };
        if !(smallest..=largest).contains(&joints) {
            let what = if model == ModelKind::Planar { "links" } else { "joints" };
            return Err(Error::InvalidParameter { name: what.into(), reason: format!("{} arms of {joints} {what} are not supported ({smallest}..={largest})", model.name()) });
        }
        let mut params = FmuParams::from_run(one_model(kind, run)?);
        if let Some(law) = law {
            if law != Law::None && joints <= rows && matches!(kind, Kind::ClosedLoop | Kind::Controller) {
                return Err(Error::InvalidParameter { name: "law".into(), reason: format!("{law} needs a redundant arm (more joints than task rows), this one has {joints} for {rows}") });
            }
            params.law = law;
        }
        let signals = start_signals(&params)?;
        let variables = table(kind, &params, &signals);
        // The station knows no arm, only the mount's coordinates.
        let phrase = if kind == Kind::Station { station_phrase(model).to_string() } else { arm_phrase(model, joints) };
        let (guid, xml) = description::generate(kind, &phrase, &variables);
        let state_count = variables.iter().filter(|v| v.derivative_of.is_some()).count();
        let (mut state_index, mut derivative_index) = (vec![None; variables.len()], vec![None; variables.len()]);
        for (k, d) in variables.iter().filter(|v| v.derivative_of.is_some()).enumerate() {
            derivative_index[d.value_reference as usize] = Some(k as u16);
            state_index[d.derivative_of.expect("filtered") as usize] = Some(k as u16);
        }
        Ok(Interface { kind, params, signals, variables, state_count, state_index, derivative_index, guid, xml })
    }

    /// The interface of `kind` with the reference scenario's 3-link arm (cached).
    pub fn default_of(kind: Kind) -> Arc<Interface> {
        static DEFAULTS: LazyLock<Vec<Arc<Interface>>> =
            LazyLock::new(|| Kind::ALL.iter().map(|k| Arc::new(Interface::new(*k, &RunParams::default()).expect("the defaults are valid"))).collect());
        DEFAULTS[Kind::ALL.iter().position(|k| *k == kind).expect("every kind is in ALL")].clone()
    }

    pub fn links(&self) -> usize {
        self.params.links()
    }

    /// What the FMU is, for messages: its model identifier and, for the kinds with an arm, its size.
    pub fn label(&self) -> String {
        match (self.kind.has_arm(), self.params.model()) {
            (true, ModelKind::Planar) => format!("{} FMU ({} links)", self.kind.model_identifier(), self.links()),
            (true, ModelKind::Spatial) => format!("{} FMU ({}-joint spatial arm)", self.kind.model_identifier(), self.links()),
            (false, _) => format!("{} FMU", self.kind.model_identifier()),
        }
    }

    /// The continuous state (its index in `fmi2GetContinuousStates`' order) the variable
    /// `vr` is, if any.
    pub fn state_index(&self, vr: u32) -> Option<usize> {
        self.state_index.get(vr as usize).copied().flatten().map(usize::from)
    }

    /// The continuous state whose derivative `der(..)` the variable `vr` is, if any.
    pub fn derivative_index(&self, vr: u32) -> Option<usize> {
        self.derivative_index.get(vr as usize).copied().flatten().map(usize::from)
    }

    /// The number of continuous states (Model Exchange); 0 for a kind without.
    pub fn state_count(&self) -> usize {
        self.state_count
    }

    /// The GUID the binary accepts for this interface.
    pub fn guid(&self) -> &str {
        &self.guid
    }

    /// The full `modelDescription.xml` text.
    pub fn model_description_xml(&self) -> &str {
        &self.xml
    }

    /// The variable with value reference `vr`.
    pub fn by_reference(&self, vr: u32) -> Option<&Variable> {
        self.variables.get(vr as usize)
    }

    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The interface a resources file describes (cached by the file's bytes).
    pub fn from_resource_bytes(bytes: &[u8]) -> Result<Arc<Interface>> {
        /// Distinct FMUs kept; past this the oldest is dropped (its instances keep their copy).
        const CAPACITY: usize = 64;
        static BUILT: Mutex<Vec<(Vec<u8>, Arc<Interface>)>> = Mutex::new(Vec::new());
        let lock = || BUILT.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some((_, interface)) = lock().iter().find(|(key, _)| key == bytes) {
            return Ok(interface.clone());
        }
        let file = ResourceFile::from_json(bytes)?;
        let interface = Arc::new(Interface::with_law(file.kind, &file.params, file.law)?);
        let mut built = lock();
        if built.len() >= CAPACITY {
            built.remove(0);
        }
        built.push((bytes.to_vec(), interface.clone()));
        Ok(interface)
    }

    /// The interface `fmi2Instantiate` serves for a resource location and a GUID: the one
    /// the FMU's resources describe, or, when there are none to read, the default of the
    /// kind whose GUID was given (FMUs built without resources, masters passing no location).
    /// The reason when it refuses.
    pub fn for_instantiation(resource_location: Option<&str>, guid: &str) -> std::result::Result<Arc<Interface>, String> {
        let file = resource_location.and_then(directory_of).map(|dir| dir.join(RESOURCE_FILE));
        let unreadable = match file.as_deref().map(|f| (f, read_bounded(f))) {
            Some((path, Ok(bytes))) => {
                let interface = Interface::from_resource_bytes(&bytes).map_err(|e| format!("the FMU's {} is not valid: {e}", path.display()))?;
                return if interface.guid() == guid {
                    Ok(interface)
                } else {
                    Err(format!(
                        "GUID {guid} does not match the {} that {} describes, GUID {}: the modelDescription.xml belongs to another FMU or build",
                        interface.label(),
                        path.display(),
                        interface.guid()
                    ))
                };
            }
            Some((path, Err(e))) => format!("cannot read {}: {e}", path.display()),
            None => match resource_location {
                None => "no resource location was given".to_string(),
                Some(location) => format!("the resource location `{location}` is not a local file URI"),
            },
        };
        Kind::ALL.iter().map(|k| Interface::default_of(*k)).find(|d| d.guid() == guid).ok_or_else(|| {
            format!(
                "{unreadable}, and GUID {guid} is none of the default 3-link FMUs' ({}); a modelDescription.xml from another build or an FMU whose resources/ are missing",
                Kind::ALL.iter().map(|k| format!("{} {}", k.model_identifier(), Interface::default_of(*k).guid())).collect::<Vec<_>>().join(", ")
            )
        })
    }
}
