//! The model handle: a planar or a spatial model of any supported size with the workspace
//! its computations fill, and the physics entry points (mass matrix, velocity terms,
//! kinematics, forward dynamics, base energy), written once over the dimension seam.

use std::ffi::{c_char, CStr};

use nalgebra::SVector;
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::Value;

use super::controller::{new_controller, ControllerRun};
use super::dimension::CapiModel;
use super::sim::{new_simulation, SimRun};
use super::status::{check_ptr, guard, hand_out, handle, handle_mut, read_vector, release, store, Fault, FbrmsStatus, Handle};
use crate::error::Error;
use crate::ffi_guard::{self, Kind, Refusal};
use crate::multibody::{self, planar, Coordinates, DataOf, MountFrame, Multibody, State};
use crate::control::Law;
use crate::params::{GainParams, ModelKind, SpatialSystemParams, SystemParams};
use crate::{with_arm_links, with_spatial_model};

/// One model with the workspace its computations fill.
pub(crate) struct ModelWork<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> {
    pub(crate) model: M,
    pub(crate) data: DataOf<M, NB, NT, NM>,
}

impl<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> ModelWork<M, NB, NT, NM> {
    fn new(model: M) -> Self {
        ModelWork { model, data: multibody::Data::new() }
    }
}

/// The sizes of a model as `fbrms_model_dims` reports them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Sizes {
    /// Base coordinates `n_b`.
    pub(crate) base: usize,
    /// Arm joints `n_m`.
    pub(crate) joints: usize,
    /// Task rows `n_t`.
    pub(crate) task: usize,
}

/// What the model functions ask of a model, whatever its kind and size: its sizes, its
/// springs, and each term read from and written to C arrays. The arrays' lengths are the
/// model's constants (`n` coordinates, `n_t` task rows, `n_m` torques, `n_b` base forces),
/// so each implementation checks and copies fixed-size arrays; every output is checked
/// finite before anything is written, and written straight from the workspace.
///
/// # Safety
/// Each pointer must be NULL or point to the number of doubles its C function documents
/// (the pointers are checked for NULL, alignment and finiteness, not for their extent).
pub(crate) trait ModelTerms: Send + Sync {
    fn sizes(&self) -> Sizes;
    /// `K_b` and `D_b`, `n_b x n_b` each, column-major.
    fn springs(&self, stiffness: &mut [f64], damping: &mut [f64]);
    /// `H(q)` into `h`, `n x n`.
    unsafe fn mass_matrix(&mut self, q: *const f64, h: *mut f64) -> Result<(), Fault>;
    /// `C(q, qd)` into `c`, `n`.
    unsafe fn bias_forces(&mut self, q: *const f64, qd: *const f64, c: *mut f64) -> Result<(), Fault>;
    /// The task rows of the tip into `x`, `n_t`.
    unsafe fn end_effector(&mut self, q: *const f64, x: *mut f64) -> Result<(), Fault>;
    /// `J(q)` into `j`, `n_t x n`.
    unsafe fn jacobian(&mut self, q: *const f64, j: *mut f64) -> Result<(), Fault>;
    /// `Jdot(q, qd) qd` into `a`, `n_t`.
    unsafe fn jacobian_dot_qd(&mut self, q: *const f64, qd: *const f64, a: *mut f64) -> Result<(), Fault>;
    /// `qdd` into `qdd`, `n`, on the fixed mount; `f_base` (`n_b`) NULL is zero.
    unsafe fn forward_dynamics(&mut self, q: *const f64, qd: *const f64, tau: *const f64, f_base: *const f64, qdd: *mut f64) -> Result<(), Fault>;
    /// `E_b` on the fixed mount into `energy`.
    unsafe fn base_energy(&mut self, q: *const f64, qd: *const f64, energy: *mut f64) -> Result<(), Fault>;
    /// The gains of the model's scenario run.
    fn scenario_gains(&self) -> GainParams;
    /// A controller for a copy of the model.
    fn new_controller(&self, law: Law, gains: &GainParams) -> Result<Box<dyn ControllerRun>, Fault>;
    /// The model's scenario tracking run (see `fbrms_sim_new`), at `arm_angles` (`n_m`) when given.
    fn new_simulation(&self, law: Law, gains: GainParams, dt: f64, arm_angles: Option<&[f64]>) -> Result<Box<dyn SimRun>, Fault>;
}

/// Reads `NB + NM` finite numbers, base first.
///
/// # Safety
/// `ptr`, if not null and aligned, must point to `NB + NM` readable doubles.
pub(crate) unsafe fn read_coordinates<const NB: usize, const NM: usize>(ptr: *const f64, name: &'static str) -> Result<Coordinates<NB, NM>, Fault> {
    Ok(Coordinates::from_slice(ffi_guard::finite_slice(ptr, NB + NM, name)?))
}

/// Writes an output of `len` doubles with `fill`, once `finite` says every value it will
/// write is finite (else nothing is written: a NaN never reaches the caller behind an OK).
/// The inputs have been read by then.
///
/// # Safety
/// `ptr` must have passed [`check_ptr`] and point to `len` writable doubles.
unsafe fn put(ptr: *mut f64, len: usize, name: &'static str, finite: bool, fill: impl FnOnce(&mut [f64])) -> Result<(), Fault> {
    if !finite {
        return Err(Refusal::NonFiniteOutput(name).into());
    }
    fill(ffi_guard::slice_mut(ptr, len, name, usize::MAX)?);
    Ok(())
}

fn all_finite<'a>(values: impl IntoIterator<Item = &'a f64>) -> bool {
    values.into_iter().all(|v| v.is_finite())
}

impl<M: CapiModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> ModelTerms for ModelWork<M, NB, NT, NM> {
    fn sizes(&self) -> Sizes {
        Sizes { base: NB, joints: NM, task: NT }
    }

    fn springs(&self, stiffness: &mut [f64], damping: &mut [f64]) {
        stiffness.copy_from_slice(self.model.stiffness_matrix().as_slice());
        damping.copy_from_slice(self.model.damping_matrix().as_slice());
    }

    unsafe fn mass_matrix(&mut self, q: *const f64, h: *mut f64) -> Result<(), Fault> {
        check_ptr(h, "H")?;
        let q = read_coordinates::<NB, NM>(q, "q")?;
        self.model.compute_kinematics(&mut self.data, &q);
        self.model.compute_mass_matrix(&mut self.data);
        let data = &self.data;
        put(h, (NB + NM) * (NB + NM), "H", data.mass_matrix_is_finite(), |out| data.write_mass_matrix(out))
    }

    unsafe fn bias_forces(&mut self, q: *const f64, qd: *const f64, c: *mut f64) -> Result<(), Fault> {
        check_ptr(c, "c")?;
        let q = read_coordinates::<NB, NM>(q, "q")?;
        let qd = read_coordinates::<NB, NM>(qd, "qd")?;
        self.model.compute_kinematics(&mut self.data, &q);
        self.model.compute_velocity_terms(&mut self.data, &qd);
        let data = &self.data;
        put(c, NB + NM, "c", all_finite(data.c_b.iter().chain(data.c_m.iter())), |out| {
            out[..NB].copy_from_slice(data.c_b.as_slice());
            out[NB..].copy_from_slice(data.c_m.as_slice());
        })
    }

    unsafe fn end_effector(&mut self, q: *const f64, x: *mut f64) -> Result<(), Fault> {
        check_ptr(x, "x")?;
        let q = read_coordinates::<NB, NM>(q, "q")?;
        self.model.compute_kinematics(&mut self.data, &q);
        let tip = &self.data.tip;
        put(x, NT, "x", all_finite(tip.iter()), |out| out.copy_from_slice(tip.as_slice()))
    }

    unsafe fn jacobian(&mut self, q: *const f64, j: *mut f64) -> Result<(), Fault> {
        check_ptr(j, "J")?;
        let q = read_coordinates::<NB, NM>(q, "q")?;
        self.model.compute_kinematics(&mut self.data, &q);
        self.model.compute_task_terms(&mut self.data, &Coordinates::zeros());
        let data = &self.data;
        put(j, NT * (NB + NM), "J", all_finite(data.j_b.iter().chain(data.j_m.iter())), |out| data.write_jacobian(out))
    }

    unsafe fn jacobian_dot_qd(&mut self, q: *const f64, qd: *const f64, a: *mut f64) -> Result<(), Fault> {
        check_ptr(a, "a")?;
        let q = read_coordinates::<NB, NM>(q, "q")?;
        let qd = read_coordinates::<NB, NM>(qd, "qd")?;
        self.model.compute_kinematics(&mut self.data, &q);
        self.model.compute_task_terms(&mut self.data, &qd);
        let jdot_qd = &self.data.jdot_qd;
        put(a, NT, "a", all_finite(jdot_qd.iter()), |out| out.copy_from_slice(jdot_qd.as_slice()))
    }

    unsafe fn forward_dynamics(&mut self, q: *const f64, qd: *const f64, tau: *const f64, f_base: *const f64, qdd: *mut f64) -> Result<(), Fault> {
        check_ptr(qdd, "qdd")?;
        let state = State { q: read_coordinates::<NB, NM>(q, "q")?, qd: read_coordinates::<NB, NM>(qd, "qd")? };
        let tau = read_vector::<NM>(tau, "tau")?;
        let f_base = if f_base.is_null() { SVector::zeros() } else { read_vector::<NB>(f_base, "f_base")? };
        let acc = multibody::forward_dynamics(&self.model, &mut self.data, &state, &tau, &f_base, &M::Mount::FIXED)?;
        put(qdd, NB + NM, "qdd", acc.is_finite(), |out| acc.write_to(out))
    }

    unsafe fn base_energy(&mut self, q: *const f64, qd: *const f64, energy: *mut f64) -> Result<(), Fault> {
        check_ptr(energy, "energy")?;
        let state = State { q: read_coordinates::<NB, NM>(q, "q")?, qd: read_coordinates::<NB, NM>(qd, "qd")? };
        self.model.compute_kinematics(&mut self.data, &state.q);
        self.model.compute_mass_matrix(&mut self.data);
        let value = multibody::base_energy(&self.model, &self.data, &state, &M::Mount::FIXED);
        Ok(ffi_guard::write_finite(energy, "energy", &[value])?)
    }

    fn scenario_gains(&self) -> GainParams {
        M::scenario_run(self.model.params()).gains
    }

    fn new_controller(&self, law: Law, gains: &GainParams) -> Result<Box<dyn ControllerRun>, Fault> {
        new_controller(&self.model, law, gains)
    }

    fn new_simulation(&self, law: Law, gains: GainParams, dt: f64, arm_angles: Option<&[f64]>) -> Result<Box<dyn SimRun>, Fault> {
        new_simulation(&self.model, law, gains, dt, arm_angles)
    }
}

/// Opaque handle to a system model with a workspace: a planar arm on a 3-DoF base (the
/// links, the base and its springs) or a spatial arm on a 6-DoF base (its joints, the base
/// and its springs). Create with `fbrms_model_new_default` or `fbrms_model_new_from_json`,
/// free with `fbrms_model_free`; `fbrms_model_dims` tells the sizes of its arrays. The
/// computing functions write into the workspace: a call on a model that another thread is
/// using at that moment is refused with `FBRMS_STATUS_HANDLE_BUSY`. Functions that only read
/// it (`fbrms_model_dims`, `fbrms_model_base_spring`, `fbrms_model_base_spring_matrices`,
/// `fbrms_gains_for_model`, and making controllers and simulations from it) may share it
/// between threads. Different handles are independent.
pub struct FbrmsModel {
    /// The model, planar or spatial, of any supported size: every function goes through
    /// its [`ModelTerms`], written once over the dimension seam.
    terms: Box<dyn ModelTerms>,
}

impl Handle for FbrmsModel {
    const KIND: Kind = Kind::Model;
}

impl FbrmsModel {
    pub(crate) fn from_params(params: &SystemParams) -> Result<Self, Fault> {
        params.validate()?;
        let terms = with_arm_links!(params.arm_links(), NM => {
            planar::Model::<NM>::new(params).map(|model| Box::new(ModelWork::new(model)) as Box<dyn ModelTerms>)
        })?;
        Ok(FbrmsModel { terms })
    }

    fn from_spatial_params(params: &SpatialSystemParams) -> Result<Self, Fault> {
        params.validate()?;
        let terms = with_spatial_model!(params.task_len(), params.arm_joints(), M => {
            M::new(params).map(|model| Box::new(ModelWork::new(model)) as Box<dyn ModelTerms>)
        })?;
        Ok(FbrmsModel { terms })
    }

    pub(crate) fn terms(&self) -> &dyn ModelTerms {
        self.terms.as_ref()
    }

    fn terms_mut(&mut self) -> &mut dyn ModelTerms {
        self.terms.as_mut()
    }
}

// ------------------------------------------------------------------ which model a text describes

fn json_fault(message: String) -> Fault {
    Error::Json(message).into()
}

/// Reads a text to its end refusing a key given twice in any object (as the parameter types'
/// own parsing does), keeping nothing.
struct NoDuplicateKeys;

impl<'de> Deserialize<'de> for NoDuplicateKeys {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(NoDuplicateKeys)
    }
}

impl<'de> Visitor<'de> for NoDuplicateKeys {
    type Value = NoDuplicateKeys;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("JSON")
    }

    fn visit_bool<E>(self, _: bool) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_str<E>(self, _: &str) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_unit<E>(self) -> Result<Self, E> {
        Ok(self)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self, A::Error> {
        while seq.next_element::<NoDuplicateKeys>()?.is_some() {}
        Ok(self)
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self, A::Error> {
        let mut keys = std::collections::HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            if !keys.insert(key.clone()) {
                return Err(de::Error::custom(format_args!("duplicate field `{key}`")));
            }
            map.next_value::<NoDuplicateKeys>()?;
        }
        Ok(self)
    }
}

/// The parameters a model file describes: a spatial system when it has `joints` or says
/// `"model": "spatial"`, a planar one otherwise (`links`, `"model": "planar"`, or neither:
/// then every field missing takes the planar scenario's value, as it always has). Anything
/// that is both is refused, naming the fields.
enum SystemText {
    Planar(SystemParams),
    Spatial(SpatialSystemParams),
}

fn parse_system(text: &str) -> Result<SystemText, Fault> {
    let value: Value = serde_json::from_str(text).map_err(Error::from)?;
    // Not an object: the planar parser refuses it with its message.
    let Value::Object(fields) = &value else { return Ok(SystemText::Planar(SystemParams::from_json(text)?)) };
    let declared = match fields.get("model") {
        None => None,
        Some(Value::String(name)) if name == ModelKind::Planar.name() => Some(ModelKind::Planar),
        Some(Value::String(name)) if name == ModelKind::Spatial.name() => Some(ModelKind::Spatial),
        Some(other) => return Err(json_fault(format!("`model` must be \"planar\" or \"spatial\", got {other}"))),
    };
    // An arm from a URDF (relative to the working directory) is a spatial arm.
    let (links, joints) = (fields.contains_key("links"), fields.contains_key("joints") || fields.contains_key("arm"));
    let kind = match (declared, links, joints) {
        (_, true, true) => return Err(json_fault("the system has both `links` (a planar arm) and `joints` (a spatial arm): give one".into())),
        (Some(ModelKind::Planar), _, true) => return Err(json_fault("`joints` describes a spatial arm but `model` is \"planar\" (a planar arm has `links`)".into())),
        (Some(ModelKind::Spatial), true, _) => return Err(json_fault("`links` describes a planar arm but `model` is \"spatial\" (a spatial arm has `joints`)".into())),
        (Some(kind), _, _) => kind,
        (None, _, true) => ModelKind::Spatial,
        (None, _, false) => ModelKind::Planar,
    };
    // The parameter types know no `model` key: hand them the text without it (shortest
    // round-trip numbers, read back as the same doubles; duplicated keys refused first, as
    // re-serializing would drop them).
    let stripped;
    let text = if fields.contains_key("arm") {
        serde_json::from_str::<NoDuplicateKeys>(text).map_err(Error::from)?;
        let mut value = value;
        if let Value::Object(fields) = &mut value {
            fields.remove("model");
            crate::params::urdf::expand_arm(fields, "", std::path::Path::new("."))?;
        }
        stripped = value.to_string();
        stripped.as_str()
    } else if declared.is_some() {
        serde_json::from_str::<NoDuplicateKeys>(text).map_err(Error::from)?;
        let mut value = value;
        if let Value::Object(fields) = &mut value {
            fields.remove("model");
        }
        stripped = value.to_string();
        stripped.as_str()
    } else {
        text
    };
    Ok(match kind {
        ModelKind::Planar => SystemText::Planar(SystemParams::from_json(text)?),
        ModelKind::Spatial => SystemText::Spatial(SpatialSystemParams::from_json(text)?),
    })
}

// ------------------------------------------------------------------ the C functions

/// Creates the scenario's model (paper Table I: 3 links, `K_b = diag(1748, 751, 39321)`,
/// no base damping).
///
/// `model` (out): receives a new handle, to be released with `fbrms_model_free`; set to NULL
/// on failure. Thread-safe.
///
/// # Safety
/// `model` must be NULL or point to writable storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_new_default(model: *mut *mut FbrmsModel) -> FbrmsStatus {
    guard(|| {
        check_ptr(model, "model")?;
        store(model, std::ptr::null_mut());
        hand_out(model, FbrmsModel::from_params(&SystemParams::default())?);
        Ok(())
    })
}

/// Creates a model from JSON text describing a planar or a spatial system.
///
/// **Planar** (the library's `SystemParams`): an object with `base` (`{"mass": kg,
/// "inertia": kg m^2 about the CoM, "length": m, "com": m from the proximal joint}`), `links`
/// (an array of 2 to `FBRMS_MAX_ARM_LINKS` such bodies, proximal first), `base_stiffness`
/// (`[N/m, N/m, N m/rad]`) and `base_damping` (`[N s/m, N s/m, N m s/rad]`). Missing fields
/// take the planar scenario's values.
///
/// **Spatial** (`SpatialSystemParams`): a rigid base on six springs, the joints
/// `x, y, z, rx, ry, rz` from the world origin (base frame `Trans(x, y, z) Rx(rx) Ry(ry)
/// Rz(rz)`), carrying a serial arm of revolute joints placed as URDF places them: `base`
/// (`{"mass": kg, "com": [3] m, "inertia": [ixx, ixy, ixz, iyy, iyz, izz] kg m^2 about the
/// CoM}`, base frame), `joints` (an array of `{"xyz": [3] m, "rpy": [3] rad, "axis": [3],
/// "body": a body as the base's, in the frame after the turn, or null}`, proximal first),
/// `tip_offset` (`[3]` m in the last joint's frame), `task` (the tracked rows of the tip's
/// world position: "xyz" or "xy", "xz", "yz"), `base_stiffness` and `base_damping` (the
/// diagonals of `K_b`, `D_b`: N/m, N m/rad; N s/m, N m s/rad), and optionally
/// `base_stiffness_matrix` / `base_damping_matrix` (full symmetric positive semi-definite
/// 6x6, as rows, overriding the diagonals). A task of 2 rows takes 2 to
/// `FBRMS_MAX_SPATIAL_JOINTS` joints, one of 3 rows 3 to `FBRMS_MAX_SPATIAL_JOINTS`.
/// Missing fields take the 7-joint scenario system's (`spatial7`) values. Instead of `joints`
/// and `tip_offset`, `arm` may take the arm from a URDF file: `{"urdf": PATH, "root": LINK,
/// "tip": LINK, "tip_offset": [x, y, z], "locked": {JOINT: position}, "mount_on_base":
/// {"xyz": [..], "rpy": [..]}}` (PATH relative to the working directory; the root link's mass
/// joins `base`, fixed joints merge, joints off the chain lock at zero or their position).
///
/// Which one: a text with `joints` or `arm` is spatial, one with `links` (or neither) planar; a
/// `"model": "planar"` or `"model": "spatial"` key, if present, says so explicitly. A text
/// with both `links` and `joints`, a `model` that contradicts them or names another model is
/// refused (`FBRMS_STATUS_JSON`, the fields named). Unknown fields (at any depth), duplicated
/// keys and arrays where an object is meant are refused, named by their path
/// (`links[1].mas`). Each number must be in its documented range (masses 1e-6..1e9 kg,
/// inertias 1e-12..1e12 kg m^2, lengths 1e-4..1e4 m, springs and dampers 0..1e12) and the
/// mass matrix at q = 0 usable.
///
/// `json`: NUL-terminated UTF-8 text, read only during the call. `model` (out): a new handle
/// for `fbrms_model_free`, NULL on failure. Fails with `FBRMS_STATUS_JSON` on malformed text,
/// `FBRMS_STATUS_INVALID_PARAMETER` / `FBRMS_STATUS_NON_FINITE` / `FBRMS_STATUS_NOT_POSITIVE_DEFINITE`
/// on bad numbers. Thread-safe.
///
/// # Safety
/// `json` must be NULL or a NUL-terminated string; `model` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_new_from_json(json: *const c_char, model: *mut *mut FbrmsModel) -> FbrmsStatus {
    guard(|| {
        check_ptr(model, "model")?;
        store(model, std::ptr::null_mut());
        check_ptr(json, "json")?;
        let text = CStr::from_ptr(json).to_str().map_err(|e| Fault::Json(format!("the text is not UTF-8: {e}")))?;
        let handle = match parse_system(text)? {
            SystemText::Planar(params) => FbrmsModel::from_params(&params)?,
            SystemText::Spatial(params) => FbrmsModel::from_spatial_params(&params)?,
        };
        hand_out(model, handle);
        Ok(())
    })
}

/// Releases a model handle. NULL is ignored. Controllers and simulations made from it keep
/// their own copy and stay valid. The handle must not be used afterwards; a pointer that is
/// not a live model (already freed, say) or one in use by another thread is left alone, with
/// the reason in `fbrms_last_error_message()`.
///
/// # Safety
/// `model` must be NULL or a live handle from `fbrms_model_new_*`, freed only once.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_free(model: *mut FbrmsModel) {
    release(model, "model");
}

/// The model's sizes: `n_b` base coordinates, `n_m` arm joints, `n_t` task coordinates. The
/// generalized coordinates `q` have `n = n_b + n_m` entries, base first. All three
/// out-pointers are required.
///
/// - Planar: `n_b = 3` (x_b, y_b, th_b: m, m, rad), `n_m` = 2..`FBRMS_MAX_ARM_LINKS` links,
///   `n_t = 2` (the tip's x, y).
/// - Spatial: `n_b = 6` (x, y, z: m; rx, ry, rz: rad), `n_m` = 2..`FBRMS_MAX_SPATIAL_JOINTS`
///   joints, `n_t` = 2 or 3 (the rows of the tip's world position its `task` names).
///
/// # Safety
/// `model` must be NULL or a live handle; the out-pointers NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_dims(model: *const FbrmsModel, n_b: *mut usize, n_m: *mut usize, n_t: *mut usize) -> FbrmsStatus {
    guard(|| {
        let m = handle(model, "model")?;
        check_ptr(n_b, "n_b")?;
        check_ptr(n_m, "n_m")?;
        check_ptr(n_t, "n_t")?;
        let sizes = m.terms().sizes();
        store(n_b, sizes.base);
        store(n_m, sizes.joints);
        store(n_t, sizes.task);
        Ok(())
    })
}

/// The full `K_b` and `D_b` of a model, `n_b x n_b` column-major each.
fn spring_matrices(terms: &dyn ModelTerms) -> ([f64; MAX_BASE * MAX_BASE], [f64; MAX_BASE * MAX_BASE], usize) {
    let nb = terms.sizes().base;
    let (mut k, mut d) = ([0.0; MAX_BASE * MAX_BASE], [0.0; MAX_BASE * MAX_BASE]);
    terms.springs(&mut k[..nb * nb], &mut d[..nb * nb]);
    (k, d, nb)
}

/// Most base coordinates a model has (the spatial base's six).
const MAX_BASE: usize = crate::multibody::spatial::N_B;

/// The base springs' diagonals: `stiffness[n_b]` = diagonal of `K_b` and `damping[n_b]` =
/// diagonal of `D_b`, in the order of the base coordinates.
///
/// - Planar: 3 doubles each, N/m, N/m, N m/rad and N s/m, N s/m, N m s/rad (the planar
///   springs are always diagonal).
/// - Spatial: 6 doubles each, N/m along x, y, z then N m/rad about rx, ry, rz (N s/m, N m s/rad
///   for `D_b`), when both `K_b` and `D_b` are diagonal. A spatial model given a full
///   `base_stiffness_matrix` or `base_damping_matrix` with off-diagonal entries is refused
///   here with `FBRMS_STATUS_WRONG_SIZE` and nothing written: a diagonal would misstate it;
///   read it whole with `fbrms_model_base_spring_matrices`.
///
/// # Safety
/// `model` must be NULL or a live handle; `stiffness`, `damping` NULL or `n_b` writable doubles each.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_base_spring(model: *const FbrmsModel, stiffness: *mut f64, damping: *mut f64) -> FbrmsStatus {
    guard(|| {
        let m = handle(model, "model")?;
        check_ptr(stiffness, "stiffness")?;
        check_ptr(damping, "damping")?;
        let (k, d, nb) = spring_matrices(m.terms());
        let diagonal = |full: &[f64]| -> [f64; MAX_BASE] { std::array::from_fn(|i| if i < nb { full[i * nb + i] } else { 0.0 }) };
        for (name, full) in [("stiffness (K_b is a full matrix: fbrms_model_base_spring_matrices reads it)", &k), ("damping (D_b is a full matrix: fbrms_model_base_spring_matrices reads it)", &d)] {
            let off_diagonal = (0..nb).any(|c| (0..nb).any(|r| r != c && full[c * nb + r] != 0.0));
            if off_diagonal {
                return Err(Error::WrongSize { name: name.into(), expected: nb * nb, got: nb }.into());
            }
        }
        ffi_guard::write_finite(stiffness, "stiffness", &diagonal(&k)[..nb])?;
        ffi_guard::write_finite(damping, "damping", &diagonal(&d)[..nb])?;
        Ok(())
    })
}

/// The base springs whole: `stiffness` = `K_b` and `damping` = `D_b`, each `n_b x n_b`
/// column-major, over the base coordinates (what the springs and dampers put on the base is
/// `-(K_b q_b + D_b qd_b)`, the model standing on its fixed mount).
///
/// - Planar: 3x3, diagonal (N/m, N/m, N m/rad; N s/m, N s/m, N m s/rad).
/// - Spatial: 6x6 over x, y, z, rx, ry, rz, symmetric positive semi-definite: the file's
///   `base_stiffness` / `base_damping` as a diagonal, or its full `base_stiffness_matrix` /
///   `base_damping_matrix` (N/m between translations, N m/rad between rotations, N across;
///   `D_b` the same times s).
///
/// # Safety
/// `model` must be NULL or a live handle; `stiffness`, `damping` NULL or `n_b * n_b` writable doubles each.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_base_spring_matrices(model: *const FbrmsModel, stiffness: *mut f64, damping: *mut f64) -> FbrmsStatus {
    guard(|| {
        let m = handle(model, "model")?;
        check_ptr(stiffness, "stiffness")?;
        check_ptr(damping, "damping")?;
        let (k, d, nb) = spring_matrices(m.terms());
        ffi_guard::check_output("damping", &d[..nb * nb])?;
        ffi_guard::write_finite(stiffness, "stiffness", &k[..nb * nb])?;
        ffi_guard::write_finite(damping, "damping", &d[..nb * nb])?;
        Ok(())
    })
}

/// Mass matrix `H(q)`, symmetric positive definite, `n x n` column-major, `n = n_b + n_m`:
/// `H = [[H_b, H_bm], [H_bm^T, H_m]]`.
///
/// - Planar: `n = 3 + n_m`; kg, kg m, kg m^2 by block.
/// - Spatial: `n = 6 + n_m`; kg, kg m, kg m^2 by the coordinates' kinds (translations x, y,
///   z; rotations rx, ry, rz and the joints).
///
/// `q`: `n` finite coordinates (base first: m and rad; then the joint angles, rad). `H`
/// (out): `n * n` doubles. The handle's workspace is used: one thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; `q` NULL or `n` readable doubles; `H` NULL or `n*n` writable ones.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_mass_matrix(model: *mut FbrmsModel, q: *const f64, h: *mut f64) -> FbrmsStatus {
    guard(|| handle_mut(model, "model")?.terms_mut().mass_matrix(q, h))
}

/// Velocity terms `C(q, qd)` of `H qdd + C + [K_b q_b + D_b qd_b; 0] = [f_base; tau]`:
/// Coriolis and centrifugal forces only, no springs, no damping, no gravity. `n` entries,
/// base first.
///
/// - Planar: N, N, N m, then N m per joint.
/// - Spatial: N along x, y, z; N m about the rx, ry, rz joints' axes; then N m per joint.
///
/// `q`, `qd`: `n` finite numbers each (positions; rates in m/s and rad/s). `c` (out): `n` doubles.
/// One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; arrays NULL or of `n` doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_bias_forces(model: *mut FbrmsModel, q: *const f64, qd: *const f64, c: *mut f64) -> FbrmsStatus {
    guard(|| handle_mut(model, "model")?.terms_mut().bias_forces(q, qd, c))
}

/// End-effector position `x`, m, world frame: `n_t` doubles.
///
/// - Planar: `(x_E, y_E)`.
/// - Spatial: the rows of the tip's world position the model's `task` names (`(x, y, z)`
///   for "xyz", `(x, y)` for "xy").
///
/// `q`: `n` finite coordinates. `x` (out): `n_t` doubles. One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; `q` NULL or `n` doubles; `x` NULL or `n_t` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_end_effector(model: *mut FbrmsModel, q: *const f64, x: *mut f64) -> FbrmsStatus {
    guard(|| handle_mut(model, "model")?.terms_mut().end_effector(q, x))
}

/// Task Jacobian `J = dx/dq = [J_b J_m]`, `n_t x n` column-major (column `k` is the tip
/// velocity per unit rate of coordinate `k`, the rows those of `fbrms_model_end_effector`).
///
/// - Planar: `2 x (3 + n_m)`.
/// - Spatial: `n_t x (6 + n_m)`; the rx, ry, rz columns are per unit rate of those joints
///   (about their own axes, not the world's).
///
/// `q`: `n` finite coordinates. `J` (out): `n_t * n` doubles. One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; `q` NULL or `n` doubles; `J` NULL or `n_t * n` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_jacobian(model: *mut FbrmsModel, q: *const f64, j: *mut f64) -> FbrmsStatus {
    guard(|| handle_mut(model, "model")?.terms_mut().jacobian(q, j))
}

/// `Jdot(q, qd) qd`, the tip acceleration at zero `qdd`, m/s^2: `n_t` doubles (2 for a
/// planar model, the task's rows for a spatial one).
///
/// `q`, `qd`: `n` finite numbers each. `a` (out): `n_t` doubles. One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; `q`, `qd` NULL or `n` doubles; `a` NULL or `n_t` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_jacobian_dot_qd(model: *mut FbrmsModel, q: *const f64, qd: *const f64, a: *mut f64) -> FbrmsStatus {
    guard(|| handle_mut(model, "model")?.terms_mut().jacobian_dot_qd(q, qd, a))
}

/// Forward dynamics: `qdd` solving `H qdd = [f_base - K_b q_b - D_b qd_b; tau] - C(q, qd)`,
/// the springs' far end fixed (the ground).
///
/// `q`, `qd`: `n` finite numbers each. `tau`: `n_m` joint torques, N m. `f_base`: `n_b`
/// numbers, an external generalized force on the base coordinates; NULL means zero.
/// - Planar: `(F_x, F_y, M_z)` on the base root, N, N, N m, world frame.
/// - Spatial: `(F_x, F_y, F_z, M_rx, M_ry, M_rz)`: forces along the world x, y, z (N) and
///   moments about the rx, ry, rz joints' axes (N m; the rx axis is the world x, ry's is
///   turned by rx, rz's by rx and ry), the generalized forces of those coordinates.
///
/// `qdd` (out): `n` accelerations (m/s^2, rad/s^2). One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; arrays NULL or of the sizes above.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_forward_dynamics(
    model: *mut FbrmsModel,
    q: *const f64,
    qd: *const f64,
    tau: *const f64,
    f_base: *const f64,
    qdd: *mut f64,
) -> FbrmsStatus {
    guard(|| handle_mut(model, "model")?.terms_mut().forward_dynamics(q, qd, tau, f_base, qdd))
}

/// Base energy `E_b = 1/2 qd_b^T H_b(q) qd_b + 1/2 q_b^T K_b q_b`, J (paper eq 25), over the
/// `n_b` base coordinates (3 planar, 6 spatial), the springs' far end fixed.
///
/// `q`, `qd`: `n` finite numbers each. `energy` (out): one double. One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; `q`, `qd` NULL or `n` doubles; `energy` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_base_energy(model: *mut FbrmsModel, q: *const f64, qd: *const f64, energy: *mut f64) -> FbrmsStatus {
    guard(|| handle_mut(model, "model")?.terms_mut().base_energy(q, qd, energy))
}
