//! The controller handle (one null-space law with its gains and its own copy of the model),
//! the C form of the gains and of the per-evaluation diagnostics.

use nalgebra::SVector;

use super::dimension::CapiModel;
use super::model::{read_coordinates, FbrmsModel};
use super::status::{caller_sized, check_ptr, check_sized, emit, guard, hand_out, handle, handle_mut, read_sized, read_vector, release, store, Fault, FbrmsStatus, Handle};
use super::{FBRMS_MAX_BASE_COORDINATES, FBRMS_MAX_JOINTS, FBRMS_MAX_TASK_ROWS};
use crate::control::{ControlOutput, Controller, Law};
use crate::error::Error;
use crate::ffi_guard::{self, Kind};
use crate::multibody::{DataOf, Multibody, State};
use crate::params::GainParams;
use crate::sim::scenario;
use crate::sim::trajectory::TaskPoint;

/// Law code: no null-space action (`xi = 0`), the baseline.
pub const FBRMS_LAW_NONE: i32 = 0;
/// Law code: minimum base deflection force (paper eq 21).
pub const FBRMS_LAW_MBDF: i32 = 1;
/// Law code: base energy dissipation path (paper eq 29).
pub const FBRMS_LAW_BEDP: i32 = 2;
/// Law code: LQR on the base state (paper eqs 30-38).
pub const FBRMS_LAW_LQR: i32 = 3;
/// Law code: LQR on the whole closed loop, self-motion included (beyond the paper).
pub const FBRMS_LAW_COUPLED: i32 = 4;

// cbindgen needs literals; the registry's codes must be these (and each constant's name its law's).
const _: () = {
    let constants = [(FBRMS_LAW_NONE, Law::None), (FBRMS_LAW_MBDF, Law::Mbdf), (FBRMS_LAW_BEDP, Law::Bedp), (FBRMS_LAW_LQR, Law::Lqr), (FBRMS_LAW_COUPLED, Law::Coupled)];
    assert!(constants.len() == Law::ALL.len(), "one FBRMS_LAW_* constant per law");
    let mut i = 0;
    while i < constants.len() {
        assert!(constants[i].0 == constants[i].1.code());
        i += 1;
    }
};

pub(crate) fn law_from_code(code: i32) -> Result<Law, Fault> {
    Law::from_code(code).ok_or(Fault::BadLaw(code))
}

/// Controller gains, a plain struct the caller sizes: set `struct_size` to
/// `sizeof(FbrmsGains)` (`FbrmsGains gains = FBRMS_SIZED(FbrmsGains);`), fill it with
/// `fbrms_gains_for_model` (the model's scenario gains, planar or spatial) or
/// `fbrms_gains_default` (the planar 3-link scenario's) and change fields.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FbrmsGains {
    /// `sizeof(FbrmsGains)` in the caller's header, checked by every function taking the
    /// struct (`FBRMS_STATUS_ABI_MISMATCH` otherwise, nothing read or written).
    pub struct_size: usize,
    /// Task position gain, `K_p = kp I`, 1/s^2 (> 0).
    pub kp: f64,
    /// Task velocity gain, `K_d = kd I`, 1/s (> 0).
    pub kd: f64,
    /// Joint damping of the self-motion, `D_mc = diag(...)`, N m s/rad (>= 0); the first
    /// `joint_damping_count` entries are used.
    pub joint_damping: [f64; FBRMS_MAX_JOINTS],
    /// Entries of `joint_damping` in use: must equal the model's `n_m`.
    pub joint_damping_count: usize,
    /// BEDP's base damping gain `G = diag(...)` over the base coordinates (>= 0): planar
    /// N s/m, N s/m, N m s/rad; spatial N s/m along x, y, z, N m s/rad about rx, ry, rz. The
    /// first `energy_gain_count` entries are used.
    pub energy_gain: [f64; FBRMS_MAX_BASE_COORDINATES],
    /// Entries of `energy_gain` in use: must equal the model's `n_b` (3 planar, 6 spatial).
    pub energy_gain_count: usize,
    /// LQR's reaction weight `W = w I`, 1/(N^2 s) (> 0).
    pub lqr_weight: f64,
    /// COUPLED's weight on the self-motion's displacement from the start posture, J/rad^2 (> 0).
    pub coupled_posture_weight: f64,
    /// COUPLED's weight on the self-motion's rate, J s^2/rad^2 (>= 0).
    pub coupled_posture_rate_weight: f64,
    /// COUPLED's weight on its input, the null-space acceleration, J s^4/rad^2 (> 0).
    pub coupled_input_weight: f64,
    /// COUPLED's time between re-linearisations, s (>= 0). A controller handle has no clock
    /// and re-linearises at every `fbrms_controller_torque`; simulations use this period.
    pub coupled_refresh_period: f64,
    /// COUPLED's scale of the feedforward of the reference's drift, in [0, 1] (1 by default).
    pub coupled_feedforward: f64,
}

impl FbrmsGains {
    /// The C form of the core's gains; more entries than the arrays hold is refused.
    pub(crate) fn from_params(p: &GainParams) -> Result<Self, Fault> {
        let (mut joint_damping, mut energy_gain) = ([0.0; FBRMS_MAX_JOINTS], [0.0; FBRMS_MAX_BASE_COORDINATES]);
        copy_counted(&mut joint_damping, &p.joint_damping, "joint_damping")?;
        copy_counted(&mut energy_gain, &p.energy_gain, "energy_gain")?;
        Ok(FbrmsGains {
            struct_size: std::mem::size_of::<Self>(),
            kp: p.kp,
            kd: p.kd,
            joint_damping,
            joint_damping_count: p.joint_damping.len(),
            energy_gain,
            energy_gain_count: p.energy_gain.len(),
            lqr_weight: p.lqr_weight,
            coupled_posture_weight: p.coupled_posture_weight,
            coupled_posture_rate_weight: p.coupled_posture_rate_weight,
            coupled_input_weight: p.coupled_input_weight,
            coupled_refresh_period: p.coupled_refresh_period,
            coupled_feedforward: p.coupled_feedforward,
        })
    }

    /// The core's gains; sizes and values are checked where they are used (against the model).
    pub(crate) fn to_params(self) -> Result<GainParams, Fault> {
        for (name, count, max) in [("joint_damping_count", self.joint_damping_count, FBRMS_MAX_JOINTS), ("energy_gain_count", self.energy_gain_count, FBRMS_MAX_BASE_COORDINATES)] {
            if count > max {
                return Err(Error::WrongSize { name: format!("{name} (at most FBRMS_MAX_JOINTS joints and FBRMS_MAX_BASE_COORDINATES base coordinates)"), expected: max, got: count }.into());
            }
        }
        Ok(GainParams {
            kp: self.kp,
            kd: self.kd,
            joint_damping: self.joint_damping[..self.joint_damping_count].to_vec(),
            energy_gain: self.energy_gain[..self.energy_gain_count].to_vec(),
            lqr_weight: self.lqr_weight,
            coupled_posture_weight: self.coupled_posture_weight,
            coupled_posture_rate_weight: self.coupled_posture_rate_weight,
            coupled_input_weight: self.coupled_input_weight,
            coupled_refresh_period: self.coupled_refresh_period,
            coupled_feedforward: self.coupled_feedforward,
        })
    }
}

fn copy_counted(out: &mut [f64], values: &[f64], name: &str) -> Result<(), Fault> {
    if values.len() > out.len() {
        return Err(Error::WrongSize { name: name.into(), expected: out.len(), got: values.len() }.into());
    }
    out[..values.len()].copy_from_slice(values);
    Ok(())
}

/// What one control evaluation computed, for a planar or a spatial model: the per-joint
/// arrays hold `n_m` used entries, the task arrays `n_t`, the base arrays `n_b` (the rest
/// is zero). Sized by the caller: `FbrmsDiagnostics d = FBRMS_SIZED(FbrmsDiagnostics);`
/// before asking for it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FbrmsDiagnostics {
    /// `sizeof(FbrmsDiagnostics)` in the caller's header, checked before anything is written.
    pub struct_size: usize,
    /// Number of base coordinates `n_b`: entries used in `target_reaction`, `predicted_reaction`.
    pub n_b: usize,
    /// Number of arm joints `n_m`: entries used in the per-joint arrays.
    pub n_m: usize,
    /// Number of task rows `n_t`: entries used in `xdd_r`, `tip`, `reference`.
    pub n_t: usize,
    /// Joint torques `tau`, N m.
    pub tau: [f64; FBRMS_MAX_JOINTS],
    /// The null-space free vector `xi`, rad/s^2 (zero for `FBRMS_LAW_NONE`).
    pub xi: [f64; FBRMS_MAX_JOINTS],
    /// Redefined output acceleration `ydd = J_m^+ (xdd_r - Jdot qd) + S xi`, rad/s^2.
    pub ydd: [f64; FBRMS_MAX_JOINTS],
    /// Reference task acceleration `xdd_r = xdd_d + K_d (xd_d - xd) + K_p (x_d - x)`, m/s^2.
    pub xdd_r: [f64; FBRMS_MAX_TASK_ROWS],
    /// Base reaction the law aims for, a generalized force on the base coordinates: planar
    /// `(F_x, F_y, M_z)` N, N, N m; spatial `(F_x, F_y, F_z, M_rx, M_ry, M_rz)` (as the
    /// `f_base` of `fbrms_model_forward_dynamics`).
    pub target_reaction: [f64; FBRMS_MAX_BASE_COORDINATES],
    /// Base reaction `H_bm ydd + C_b` the null-space step achieves with this `xi`.
    pub predicted_reaction: [f64; FBRMS_MAX_BASE_COORDINATES],
    /// Smallest kept singular value of `H_bm S`, the health of the redundancy resolution.
    pub health: f64,
    /// `health / ||H_bm||_F`, dimensionless; the reaction laws refuse to go on below their floor.
    pub relative_health: f64,
    /// Smallest singular value of `J_m`, m.
    pub jm_sigma_min: f64,
    /// Tip position `x` (the task rows), m.
    pub tip: [f64; FBRMS_MAX_TASK_ROWS],
    /// Reference position `x_d`, m.
    pub reference: [f64; FBRMS_MAX_TASK_ROWS],
    /// Base energy `E_b` at the evaluated state, J.
    pub base_energy: f64,
}

/// `v` at the front of an array of `N` entries, zero after it.
fn padded<const N: usize, const K: usize>(v: &SVector<f64, K>) -> [f64; N] {
    let mut a = [0.0; N];
    a[..K].copy_from_slice(v.as_slice());
    a
}

impl FbrmsDiagnostics {
    pub(crate) fn from_output<const NB: usize, const NT: usize, const NM: usize>(o: &ControlOutput<NB, NT, NM>) -> Self {
        const { assert!(NB <= FBRMS_MAX_BASE_COORDINATES && NT <= FBRMS_MAX_TASK_ROWS && NM <= FBRMS_MAX_JOINTS) };
        FbrmsDiagnostics {
            struct_size: std::mem::size_of::<Self>(),
            n_b: NB,
            n_m: NM,
            n_t: NT,
            tau: padded(&o.tau),
            xi: padded(&o.xi),
            ydd: padded(&o.ydd),
            xdd_r: padded(&o.xdd_r),
            target_reaction: padded(&o.target_reaction),
            predicted_reaction: padded(&o.predicted_reaction),
            health: o.health,
            relative_health: o.relative_health,
            jm_sigma_min: o.jm_sigma_min,
            tip: padded(&o.tip),
            reference: padded(&o.reference),
            base_energy: o.base_energy,
        }
    }

    /// Refuses diagnostics with a non-finite number in use.
    pub(crate) fn check_finite(&self) -> Result<(), Fault> {
        let (b, m, t) = (self.n_b.min(FBRMS_MAX_BASE_COORDINATES), self.n_m.min(FBRMS_MAX_JOINTS), self.n_t.min(FBRMS_MAX_TASK_ROWS));
        let scalars = [self.health, self.relative_health, self.jm_sigma_min, self.base_energy];
        for part in [&self.tau[..m], &self.xi[..m], &self.ydd[..m], &self.xdd_r[..t], &self.target_reaction[..b], &self.predicted_reaction[..b], &self.tip[..t], &self.reference[..t], &scalars] {
            ffi_guard::check_output("diagnostics", part)?;
        }
        Ok(())
    }
}

caller_sized!(FbrmsGains, FbrmsDiagnostics);

/// Fills `gains` with the planar scenario's gains for the 3-link arm: `kp = 200`,
/// `kd = 14.14`, `D_mc = diag(195, 130, 104)` (`joint_damping_count = 3`),
/// `G = diag(1500, 1000, 500)` (`energy_gain_count = 3`), `W = 1e-3`, and COUPLED's defaults
/// (see `GainParams`). For another model use `fbrms_gains_for_model`, or set the counts and
/// values. `gains->struct_size` must be `sizeof(FbrmsGains)` (`FBRMS_SIZED`); any other
/// value is `FBRMS_STATUS_ABI_MISMATCH` with nothing written (a program built against
/// another version's header). Thread-safe.
///
/// # Safety
/// `gains` must be NULL or point to a writable `FbrmsGains` (its `struct_size` readable).
#[no_mangle]
pub unsafe extern "C" fn fbrms_gains_default(gains: *mut FbrmsGains) -> FbrmsStatus {
    guard(|| {
        check_sized(gains, "gains")?;
        store(gains, FbrmsGains::from_params(&GainParams::default())?);
        Ok(())
    })
}

/// Fills `gains` with the gains of the scenario `fbrms_sim_new` runs for `model`: for a
/// planar model those of `fbrms_gains_default` (`joint_damping_count = 3`: set it and the
/// values for another arm size); for a spatial one its scenario's (`spatial7`'s, or
/// `planar6`'s for planar6's system): `D_mc` for 7 or 3 joints, BEDP's 6-axis `G`
/// (`energy_gain_count = 6`), and spatial7's firmer COUPLED posture weight (1000) and
/// refresh period (0.05 s). Sized as for `fbrms_gains_default`. Thread-safe given no
/// concurrent change of `model`.
///
/// # Safety
/// `model` a live handle or NULL; `gains` NULL or a writable `FbrmsGains`.
#[no_mangle]
pub unsafe extern "C" fn fbrms_gains_for_model(model: *const FbrmsModel, gains: *mut FbrmsGains) -> FbrmsStatus {
    guard(|| {
        let m = handle(model, "model")?;
        check_sized(gains, "gains")?;
        store(gains, FbrmsGains::from_params(&m.terms().scenario_gains())?);
        Ok(())
    })
}

/// One law's controller with its own model copy and workspace, for any model type.
pub(crate) struct ControllerWork<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> {
    model: M,
    data: DataOf<M, NB, NT, NM>,
    controller: Controller<NB, NT, NM>,
    evaluated: bool,
}

/// What the controller functions ask of a controller, whatever its model's kind and size.
pub(crate) trait ControllerRun: Send + Sync {
    /// `tau` (`n_m`) from `q`, `qd` (`n` each) and the reference (`n_t` each).
    ///
    /// # Safety
    /// The pointers NULL or of those sizes.
    unsafe fn torque(&mut self, q: *const f64, qd: *const f64, x_d: *const f64, xd_d: *const f64, xdd_d: *const f64, tau: *mut f64) -> Result<(), Fault>;
    /// The last successful evaluation's diagnostics.
    fn diagnostics(&self) -> Result<FbrmsDiagnostics, Fault>;
}

/// A controller for `model` (copied): the gains checked against its sizes, the controller's
/// floors those of the model's scenario run (as its simulations), and COUPLED re-linearised
/// at every call (the handle has no clock).
pub(crate) fn new_controller<M: CapiModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, law: Law, gains: &GainParams) -> Result<Box<dyn ControllerRun>, Fault> {
    gains.validate(NM, NB)?;
    let gains = GainParams { coupled_refresh_period: 0.0, ..gains.clone() };
    let config = scenario::sim_config(&M::scenario_run(model.params())).controller;
    let controller = Controller::new(model, law, &gains, config)?;
    Ok(Box::new(ControllerWork::<M, NB, NT, NM> { model: model.clone(), data: DataOf::<M, NB, NT, NM>::new(), controller, evaluated: false }))
}

impl<M: CapiModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> ControllerRun for ControllerWork<M, NB, NT, NM> {
    unsafe fn torque(&mut self, q: *const f64, qd: *const f64, x_d: *const f64, xd_d: *const f64, xdd_d: *const f64, tau: *mut f64) -> Result<(), Fault> {
        check_ptr(tau, "tau")?;
        let state = State { q: read_coordinates::<NB, NM>(q, "q")?, qd: read_coordinates::<NB, NM>(qd, "qd")? };
        let reference = TaskPoint {
            position: read_vector::<NT>(x_d, "x_d")?,
            velocity: read_vector::<NT>(xd_d, "xd_d")?,
            acceleration: read_vector::<NT>(xdd_d, "xdd_d")?,
        };
        // A failed evaluation may leave a half-written output behind: diagnostics must not show it.
        self.evaluated = false;
        let out = self.controller.compute(&self.model, &mut self.data, &state, &reference, 0.0)?;
        emit(tau, NM, "tau", |t| t.copy_from_slice(out.tau.as_slice()))?;
        self.evaluated = true;
        Ok(())
    }

    fn diagnostics(&self) -> Result<FbrmsDiagnostics, Fault> {
        if !self.evaluated {
            return Err(Fault::NotReady("no torque has been computed successfully on this controller yet"));
        }
        Ok(FbrmsDiagnostics::from_output(self.controller.output()))
    }
}

/// Opaque handle to a controller: one null-space law, its gains, the LQR's Riccati state and
/// a copy of the model it was made for (planar or spatial). Create with
/// `fbrms_controller_new`, free with `fbrms_controller_free`. One thread per handle at a
/// time; different handles are independent.
pub struct FbrmsController {
    run: Box<dyn ControllerRun>,
}

impl Handle for FbrmsController {
    const KIND: Kind = Kind::Controller;
}

/// Creates a controller for `model` (planar or spatial) with null-space law `law`
/// (`FBRMS_LAW_NONE`, `_MBDF`, `_BEDP`, `_LQR` or `_COUPLED`) and `gains`
/// (`joint_damping_count` must equal the model's `n_m`, `energy_gain_count` its `n_b`:
/// `fbrms_gains_for_model` fills them). The other laws than NONE need a redundant arm,
/// `n_m > n_t` (`FBRMS_STATUS_INVALID_PARAMETER` otherwise, naming the law); LQR and COUPLED
/// need every base stiffness positive. COUPLED re-linearises at every call here (the handle
/// has no clock). The controller's floors (kinematic, redundancy health) are those of the
/// model's scenario, as in `fbrms_sim_new`.
///
/// `controller` (out): a new handle for `fbrms_controller_free`, NULL on failure. The model
/// and gains are copied: they may be changed or freed afterwards. Thread-safe given
/// distinct `controller` out-pointers and no concurrent use of `model`.
///
/// # Safety
/// `model` a live handle or NULL; `gains` NULL or readable; `controller` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fbrms_controller_new(model: *const FbrmsModel, law: i32, gains: *const FbrmsGains, controller: *mut *mut FbrmsController) -> FbrmsStatus {
    guard(|| {
        check_ptr(controller, "controller")?;
        store(controller, std::ptr::null_mut());
        let m = handle(model, "model")?;
        let gains = read_sized(gains, "gains")?.to_params()?;
        let law = law_from_code(law)?;
        let run = m.terms().new_controller(law, &gains)?;
        hand_out(controller, FbrmsController { run });
        Ok(())
    })
}

/// Joint torques `tau` (`n_m` doubles, N m) that make the tip track the reference
/// `x_d` (m), `xd_d` (m/s), `xdd_d` (m/s^2) — `n_t` doubles each (2 planar; the task's
/// rows spatial), world frame — from the measured state `q`, `qd` (`n = n_b + n_m` doubles
/// each; base deflection and rate included, base acceleration never needed). The LQR law
/// re-solves its Riccati equation as `H_b(q)` changes, warm-started from the previous call.
/// Read what else was computed with `fbrms_controller_diagnostics`.
///
/// Fails with `FBRMS_STATUS_KINEMATIC_SINGULARITY` or `FBRMS_STATUS_REDUNDANCY_SINGULAR` when
/// the state leaves the resolvable region; `tau` is then left unchanged.
/// One thread per handle at a time.
///
/// # Safety
/// `controller` a live handle or NULL; arrays NULL or of the sizes above.
#[no_mangle]
pub unsafe extern "C" fn fbrms_controller_torque(
    controller: *mut FbrmsController,
    q: *const f64,
    qd: *const f64,
    x_d: *const f64,
    xd_d: *const f64,
    xdd_d: *const f64,
    tau: *mut f64,
) -> FbrmsStatus {
    guard(|| handle_mut(controller, "controller")?.run.torque(q, qd, x_d, xd_d, xdd_d, tau))
}

/// Diagnostics of the last successful `fbrms_controller_torque` on this handle: `xi`, the
/// target and predicted base reactions, the health figure of the redundancy resolution...
/// (see `FbrmsDiagnostics`). `FBRMS_STATUS_NOT_READY` before the first successful call.
///
/// # Safety
/// `controller` a live handle or NULL; `diagnostics` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fbrms_controller_diagnostics(controller: *const FbrmsController, diagnostics: *mut FbrmsDiagnostics) -> FbrmsStatus {
    guard(|| {
        let c = handle(controller, "controller")?;
        check_sized(diagnostics, "diagnostics")?;
        let d = c.run.diagnostics()?;
        d.check_finite()?;
        store(diagnostics, d);
        Ok(())
    })
}

/// Releases a controller handle. NULL is ignored. The handle must not be used afterwards (a
/// pointer that is not a live controller, or one in use by another thread, is left alone).
///
/// # Safety
/// `controller` must be NULL or a live handle from `fbrms_controller_new`, freed only once.
#[no_mangle]
pub unsafe extern "C" fn fbrms_controller_free(controller: *mut FbrmsController) {
    release(controller, "controller");
}
