//! The model handle: the core's `Model` and `Data` for the arm size chosen at run time, and
//! the physics entry points (mass matrix, velocity terms, kinematics, forward dynamics).

use std::ffi::{c_char, CStr};

use nalgebra::Vector3;

use super::arm::{arm_dispatch, arm_sized_enum};
use super::status::{check_ptr, emit, guard, hand_out, handle, handle_mut, read_coordinates, read_vector, release, store, Fault, FbrmsStatus, Handle};
use crate::ffi_guard::{self, Kind};
use crate::multibody::planar::{self as core, Data, Model, Mount, State, N_B, N_T};
use crate::params::SystemParams;
use crate::with_arm_links;

/// One model with the workspace its computations fill.
pub(crate) struct ModelWork<const NM: usize> {
    pub(crate) model: Model<NM>,
    pub(crate) data: Data<NM>,
}

arm_sized_enum!(
    /// A [`ModelWork`] of any supported arm size.
    ArmModel of ModelWork
);

/// Opaque handle to a system model: the base, the arm's links and the base springs, plus a
/// workspace. Create with `fbrms_model_new_default` or `fbrms_model_new_from_json`, free with
/// `fbrms_model_free`. The computing functions write into the workspace: a call on a model
/// that another thread is using at that moment is refused with `FBRMS_STATUS_HANDLE_BUSY`.
/// Functions that only read it (`fbrms_model_dims`, `fbrms_model_base_spring`, and making
/// controllers and simulations from it) may share it between threads. Different handles
/// are independent.
pub struct FbrmsModel {
    pub(crate) arm: ArmModel,
}

impl Handle for FbrmsModel {
    const KIND: Kind = Kind::Model;
}

impl FbrmsModel {
    pub(crate) fn from_params(params: &SystemParams) -> Result<Self, Fault> {
        params.validate()?;
        let arm = with_arm_links!(params.arm_links(), NM => {
            Model::<NM>::new(params).map(|model| ArmModel::from(ModelWork { model, data: Data::new() }))
        })?;
        Ok(FbrmsModel { arm })
    }

    pub(crate) fn arm_links(&self) -> usize {
        arm_dispatch!(ArmModel, &self.arm, w => w.model.links.len())
    }

    pub(crate) fn params(&self) -> SystemParams {
        arm_dispatch!(ArmModel, &self.arm, w => w.model.params())
    }
}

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

/// Creates a model from the JSON of the library's `SystemParams`: an object with `base`
/// (`{"mass": kg, "inertia": kg m^2 about the CoM, "length": m, "com": m from the proximal
/// joint}`), `links` (an array of 2 to `FBRMS_MAX_ARM_LINKS` such bodies, proximal first),
/// `base_stiffness` (`[N/m, N/m, N m/rad]`) and `base_damping` (`[N s/m, N s/m, N m s/rad]`).
/// Missing fields take the scenario's values; unknown fields (at any depth) and arrays where
/// an object is meant are refused, named by their path (`links[1].mas`). Each number must be
/// in its documented range (masses 1e-6..1e9 kg, inertias 1e-12..1e12 kg m^2, lengths
/// 1e-4..1e4 m, springs and dampers 0..1e12) and the mass matrix at q = 0 usable.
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
        let params = SystemParams::from_json(text)?;
        hand_out(model, FbrmsModel::from_params(&params)?);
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

/// The model's sizes: `n_b` base coordinates (3: x_b, y_b, th_b), `n_m` arm joints, `n_t`
/// task coordinates (2: the tip's x, y). The generalized coordinates `q` have `n = n_b + n_m`
/// entries, base first. All three out-pointers are required.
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
        store(n_b, N_B);
        store(n_m, m.arm_links());
        store(n_t, N_T);
        Ok(())
    })
}

/// The base springs: `stiffness[3]` = diagonal of `K_b` (N/m, N/m, N m/rad) and
/// `damping[3]` = diagonal of `D_b` (N s/m, N s/m, N m s/rad).
///
/// # Safety
/// `model` must be NULL or a live handle; `stiffness`, `damping` NULL or 3 writable doubles each.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_base_spring(model: *const FbrmsModel, stiffness: *mut f64, damping: *mut f64) -> FbrmsStatus {
    guard(|| {
        let m = handle(model, "model")?;
        check_ptr(stiffness, "stiffness")?;
        check_ptr(damping, "damping")?;
        let p = m.params();
        ffi_guard::write_finite(stiffness, "stiffness", &p.base_stiffness)?;
        ffi_guard::write_finite(damping, "damping", &p.base_damping)?;
        Ok(())
    })
}

/// Mass matrix `H(q)`, symmetric positive definite, `n x n` column-major, `n = n_b + n_m`:
/// `H = [[H_b, H_bm], [H_bm^T, H_m]]`, kg, kg m, kg m^2 by block.
///
/// `q`: `n` finite coordinates (m, m, rad, then the joint angles, rad). `H` (out): `n * n`
/// doubles. The handle's workspace is used: one thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; `q` NULL or `n` readable doubles; `H` NULL or `n*n` writable ones.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_mass_matrix(model: *mut FbrmsModel, q: *const f64, h: *mut f64) -> FbrmsStatus {
    guard(|| arm_dispatch!(ArmModel, &mut handle_mut(model, "model")?.arm, w => mass_matrix(w, q, h)))
}

unsafe fn mass_matrix<const NM: usize>(w: &mut ModelWork<NM>, q: *const f64, h: *mut f64) -> Result<(), Fault> {
    check_ptr(h, "H")?;
    let q = read_coordinates::<NM>(q, "q")?;
    core::compute_kinematics(&w.model, &mut w.data, &q);
    core::compute_mass_matrix(&w.model, &mut w.data);
    let n = N_B + NM;
    emit(h, n * n, "H", |out| w.data.write_mass_matrix(out))
}

/// Velocity terms `C(q, qd)` of `H qdd + C + [K_b q_b + D_b qd_b; 0] = [f_base; tau]`:
/// Coriolis and centrifugal forces only, no springs, no damping. `n` entries
/// (N, N, N m, then N m per joint).
///
/// `q`, `qd`: `n` finite numbers each (positions; rates in m/s and rad/s). `c` (out): `n` doubles.
/// One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; arrays NULL or of `n` doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_bias_forces(model: *mut FbrmsModel, q: *const f64, qd: *const f64, c: *mut f64) -> FbrmsStatus {
    guard(|| arm_dispatch!(ArmModel, &mut handle_mut(model, "model")?.arm, w => bias_forces(w, q, qd, c)))
}

unsafe fn bias_forces<const NM: usize>(w: &mut ModelWork<NM>, q: *const f64, qd: *const f64, c: *mut f64) -> Result<(), Fault> {
    check_ptr(c, "c")?;
    let q = read_coordinates::<NM>(q, "q")?;
    let qd = read_coordinates::<NM>(qd, "qd")?;
    core::compute_kinematics(&w.model, &mut w.data, &q);
    core::compute_velocity_terms(&w.model, &mut w.data, &qd);
    emit(c, N_B + NM, "c", |out| {
        out[..N_B].copy_from_slice(w.data.c_b.as_slice());
        out[N_B..].copy_from_slice(w.data.c_m.as_slice());
    })
}

/// End-effector position `x = (x_E, y_E)`, m, world frame.
///
/// `q`: `n` finite coordinates. `x` (out): 2 doubles. One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; `q` NULL or `n` doubles; `x` NULL or 2 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_end_effector(model: *mut FbrmsModel, q: *const f64, x: *mut f64) -> FbrmsStatus {
    guard(|| arm_dispatch!(ArmModel, &mut handle_mut(model, "model")?.arm, w => end_effector(w, q, x)))
}

unsafe fn end_effector<const NM: usize>(w: &mut ModelWork<NM>, q: *const f64, x: *mut f64) -> Result<(), Fault> {
    check_ptr(x, "x")?;
    let q = read_coordinates::<NM>(q, "q")?;
    core::compute_kinematics(&w.model, &mut w.data, &q);
    emit(x, N_T, "x", |out| out.copy_from_slice(w.data.tip.as_slice()))
}

/// Task Jacobian `J = dx/dq = [J_b J_m]`, `n_t x n` = `2 x n` column-major (column `k` is
/// the tip velocity per unit rate of coordinate `k`).
///
/// `q`: `n` finite coordinates. `J` (out): `2 n` doubles. One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; `q` NULL or `n` doubles; `J` NULL or `2 n` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_jacobian(model: *mut FbrmsModel, q: *const f64, j: *mut f64) -> FbrmsStatus {
    guard(|| arm_dispatch!(ArmModel, &mut handle_mut(model, "model")?.arm, w => jacobian(w, q, j)))
}

unsafe fn jacobian<const NM: usize>(w: &mut ModelWork<NM>, q: *const f64, j: *mut f64) -> Result<(), Fault> {
    check_ptr(j, "J")?;
    let q = read_coordinates::<NM>(q, "q")?;
    let qd = core::Coordinates::zeros();
    core::compute_kinematics(&w.model, &mut w.data, &q);
    core::compute_task_terms(&w.model, &mut w.data, &qd);
    emit(j, N_T * (N_B + NM), "J", |out| w.data.write_jacobian(out))
}

/// `Jdot(q, qd) qd`, the tip acceleration at zero `qdd`, m/s^2 (2 doubles).
///
/// `q`, `qd`: `n` finite numbers each. `a` (out): 2 doubles. One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; `q`, `qd` NULL or `n` doubles; `a` NULL or 2 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_jacobian_dot_qd(model: *mut FbrmsModel, q: *const f64, qd: *const f64, a: *mut f64) -> FbrmsStatus {
    guard(|| arm_dispatch!(ArmModel, &mut handle_mut(model, "model")?.arm, w => jacobian_dot_qd(w, q, qd, a)))
}

unsafe fn jacobian_dot_qd<const NM: usize>(w: &mut ModelWork<NM>, q: *const f64, qd: *const f64, a: *mut f64) -> Result<(), Fault> {
    check_ptr(a, "a")?;
    let q = read_coordinates::<NM>(q, "q")?;
    let qd = read_coordinates::<NM>(qd, "qd")?;
    core::compute_kinematics(&w.model, &mut w.data, &q);
    core::compute_task_terms(&w.model, &mut w.data, &qd);
    emit(a, N_T, "a", |out| out.copy_from_slice(w.data.jdot_qd.as_slice()))
}

/// Forward dynamics: `qdd` solving `H qdd = [f_base - K_b q_b - D_b qd_b; tau] - C(q, qd)`.
///
/// `q`, `qd`: `n` finite numbers each. `tau`: `n_m` joint torques, N m. `f_base`: external
/// force/torque on the base root `(F_x, F_y, M_z)` in N, N, N m, world frame; NULL means zero.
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
    guard(|| arm_dispatch!(ArmModel, &mut handle_mut(model, "model")?.arm, w => forward_dynamics(w, q, qd, tau, f_base, qdd)))
}

unsafe fn forward_dynamics<const NM: usize>(
    w: &mut ModelWork<NM>,
    q: *const f64,
    qd: *const f64,
    tau: *const f64,
    f_base: *const f64,
    qdd: *mut f64,
) -> Result<(), Fault> {
    check_ptr(qdd, "qdd")?;
    let state = State { q: read_coordinates::<NM>(q, "q")?, qd: read_coordinates::<NM>(qd, "qd")? };
    let tau = read_vector::<NM>(tau, "tau")?;
    let f_base = if f_base.is_null() { Vector3::zeros() } else { read_vector::<3>(f_base, "f_base")? };
    let acc = core::forward_dynamics(&w.model, &mut w.data, &state, &tau, &f_base, &Mount::FIXED)?;
    emit(qdd, N_B + NM, "qdd", |out| acc.write_to(out))
}

/// Base energy `E_b = 1/2 qd_b^T H_b(q) qd_b + 1/2 q_b^T K_b q_b`, J (paper eq 25).
///
/// `q`, `qd`: `n` finite numbers each. `energy` (out): one double. One thread per handle at a time.
///
/// # Safety
/// `model` a live handle or NULL; `q`, `qd` NULL or `n` doubles; `energy` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fbrms_model_base_energy(model: *mut FbrmsModel, q: *const f64, qd: *const f64, energy: *mut f64) -> FbrmsStatus {
    guard(|| arm_dispatch!(ArmModel, &mut handle_mut(model, "model")?.arm, w => base_energy(w, q, qd, energy)))
}

unsafe fn base_energy<const NM: usize>(w: &mut ModelWork<NM>, q: *const f64, qd: *const f64, energy: *mut f64) -> Result<(), Fault> {
    check_ptr(energy, "energy")?;
    let state = State { q: read_coordinates::<NM>(q, "q")?, qd: read_coordinates::<NM>(qd, "qd")? };
    core::compute_kinematics(&w.model, &mut w.data, &state.q);
    core::compute_mass_matrix(&w.model, &mut w.data);
    Ok(ffi_guard::write_finite(energy, "energy", &[core::base_energy(&w.model, &w.data, &state, &Mount::FIXED)])?)
}
