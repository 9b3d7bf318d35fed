//! The controller handle (one null-space law with its gains and its own copy of the model),
//! the C form of the gains and of the per-evaluation diagnostics.

use nalgebra::Vector2;

use super::arm::{arm_dispatch, arm_sized_enum};
use super::model::{ArmModel, FbrmsModel};
use super::status::{caller_sized, check_ptr, check_sized, emit, guard, read_sized, hand_out, handle, handle_mut, read_coordinates, read_vector, release, store, Fault, FbrmsStatus, Handle};
use crate::ffi_guard::{self, Kind};
use super::FBRMS_MAX_ARM_LINKS;
use crate::control::{ControlOutput, ControllerConfig, Law, PlanarController};
use crate::error::Error;
use crate::multibody::planar::{Data, Model, State};
use crate::params::GainParams;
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
/// `fbrms_gains_default` and change fields.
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
    pub joint_damping: [f64; FBRMS_MAX_ARM_LINKS],
    /// Entries of `joint_damping` in use: must equal the model's `n_m`.
    pub joint_damping_count: usize,
    /// BEDP's base damping gain `G = diag(...)`, N s/m, N s/m, N m s/rad (>= 0).
    pub energy_gain: [f64; 3],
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
    pub(crate) fn from_params(p: &GainParams) -> Self {
        let mut joint_damping = [0.0; FBRMS_MAX_ARM_LINKS];
        joint_damping[..p.joint_damping.len()].copy_from_slice(&p.joint_damping);
        // The planar base's three entries (the C library runs planar models).
        let mut energy_gain = [0.0; 3];
        for (out, g) in energy_gain.iter_mut().zip(&p.energy_gain) {
            *out = *g;
        }
        FbrmsGains {
            struct_size: std::mem::size_of::<Self>(),
            kp: p.kp,
            kd: p.kd,
            joint_damping,
            joint_damping_count: p.joint_damping.len(),
            energy_gain,
            lqr_weight: p.lqr_weight,
            coupled_posture_weight: p.coupled_posture_weight,
            coupled_posture_rate_weight: p.coupled_posture_rate_weight,
            coupled_input_weight: p.coupled_input_weight,
            coupled_refresh_period: p.coupled_refresh_period,
            coupled_feedforward: p.coupled_feedforward,
        }
    }

    /// The core's gains; sizes and values are checked where they are used.
    pub(crate) fn to_params(self) -> Result<GainParams, Fault> {
        if self.joint_damping_count > FBRMS_MAX_ARM_LINKS {
            return Err(Error::WrongSize { name: "joint_damping_count".into(), expected: FBRMS_MAX_ARM_LINKS, got: self.joint_damping_count }.into());
        }
        Ok(GainParams {
            kp: self.kp,
            kd: self.kd,
            joint_damping: self.joint_damping[..self.joint_damping_count].to_vec(),
            energy_gain: self.energy_gain.to_vec(),
            lqr_weight: self.lqr_weight,
            coupled_posture_weight: self.coupled_posture_weight,
            coupled_posture_rate_weight: self.coupled_posture_rate_weight,
            coupled_input_weight: self.coupled_input_weight,
            coupled_refresh_period: self.coupled_refresh_period,
            coupled_feedforward: self.coupled_feedforward,
        })
    }
}

/// What one control evaluation computed. Arrays hold `n_m` used entries. Sized by the
/// caller: `FbrmsDiagnostics d = FBRMS_SIZED(FbrmsDiagnostics);` before asking for it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FbrmsDiagnostics {
    /// `sizeof(FbrmsDiagnostics)` in the caller's header, checked before anything is written.
    pub struct_size: usize,
    /// Number of arm joints `n_m`: entries used in the per-joint arrays.
    pub n_m: usize,
    /// Joint torques `tau`, N m.
    pub tau: [f64; FBRMS_MAX_ARM_LINKS],
    /// The null-space free vector `xi`, rad/s^2 (zero for `FBRMS_LAW_NONE`).
    pub xi: [f64; FBRMS_MAX_ARM_LINKS],
    /// Redefined output acceleration `ydd = J_m^+ (xdd_r - Jdot qd) + S xi`, rad/s^2.
    pub ydd: [f64; FBRMS_MAX_ARM_LINKS],
    /// Reference task acceleration `xdd_r = xdd_d + K_d (xd_d - xd) + K_p (x_d - x)`, m/s^2.
    pub xdd_r: [f64; 2],
    /// Base reaction the law aims for `(F_x, F_y, M_z)`: N, N, N m.
    pub target_reaction: [f64; 3],
    /// Base reaction `H_bm ydd + C_b` the null-space step achieves with this `xi`.
    pub predicted_reaction: [f64; 3],
    /// Smallest kept singular value of `H_bm S`, the health of the redundancy resolution.
    pub health: f64,
    /// `health / ||H_bm||_F`, dimensionless; the reaction laws refuse to go on below their floor.
    pub relative_health: f64,
    /// Smallest singular value of `J_m`, m.
    pub jm_sigma_min: f64,
    /// Tip position `x`, m.
    pub tip: [f64; 2],
    /// Reference position `x_d`, m.
    pub reference: [f64; 2],
    /// Base energy `E_b` at the evaluated state, J.
    pub base_energy: f64,
}

impl FbrmsDiagnostics {
    pub(crate) fn from_output<const NM: usize>(o: &ControlOutput<3, 2, NM>) -> Self {
        let per_joint = |v: &nalgebra::SVector<f64, NM>| {
            let mut a = [0.0; FBRMS_MAX_ARM_LINKS];
            a[..NM].copy_from_slice(v.as_slice());
            a
        };
        let pair = |v: &Vector2<f64>| [v.x, v.y];
        FbrmsDiagnostics {
            struct_size: std::mem::size_of::<Self>(),
            n_m: NM,
            tau: per_joint(&o.tau),
            xi: per_joint(&o.xi),
            ydd: per_joint(&o.ydd),
            xdd_r: pair(&o.xdd_r),
            target_reaction: o.target_reaction.into(),
            predicted_reaction: o.predicted_reaction.into(),
            health: o.health,
            relative_health: o.relative_health,
            jm_sigma_min: o.jm_sigma_min,
            tip: pair(&o.tip),
            reference: pair(&o.reference),
            base_energy: o.base_energy,
        }
    }

    /// Refuses diagnostics with a non-finite number in use.
    pub(crate) fn check_finite(&self) -> Result<(), Fault> {
        let n = self.n_m.min(FBRMS_MAX_ARM_LINKS);
        let scalars = [self.health, self.relative_health, self.jm_sigma_min, self.base_energy];
        for part in [&self.tau[..n], &self.xi[..n], &self.ydd[..n], &self.xdd_r, &self.target_reaction, &self.predicted_reaction, &self.tip, &self.reference, &scalars] {
            ffi_guard::check_output("diagnostics", part)?;
        }
        Ok(())
    }
}

caller_sized!(FbrmsGains, FbrmsDiagnostics);

/// Fills `gains` with the scenario's gains for the 3-link arm: `kp = 200`, `kd = 14.14`,
/// `D_mc = diag(195, 130, 104)` (`joint_damping_count = 3`), `G = diag(1500, 1000, 500)`,
/// `W = 1e-3`, and COUPLED's defaults (see `GainParams`). For another arm size set
/// `joint_damping_count` and the damping values. `gains->struct_size` must be
/// `sizeof(FbrmsGains)` (`FBRMS_SIZED`); any other value is `FBRMS_STATUS_ABI_MISMATCH` with
/// nothing written (a program built against another version's header).
/// Thread-safe.
///
/// # Safety
/// `gains` must be NULL or point to a writable `FbrmsGains` (its `struct_size` readable).
#[no_mangle]
pub unsafe extern "C" fn fbrms_gains_default(gains: *mut FbrmsGains) -> FbrmsStatus {
    guard(|| {
        check_sized(gains, "gains")?;
        store(gains, FbrmsGains::from_params(&GainParams::default()));
        Ok(())
    })
}

/// One law's controller with its own model copy and workspace.
pub(crate) struct ControllerWork<const NM: usize> {
    model: Model<NM>,
    data: Data<NM>,
    controller: PlanarController<NM>,
    evaluated: bool,
}

arm_sized_enum!(
    /// A [`ControllerWork`] of any supported arm size.
    ArmController of ControllerWork
);

/// Opaque handle to a controller: one null-space law, its gains, the LQR's Riccati state and
/// a copy of the model it was made for. Create with `fbrms_controller_new`, free with
/// `fbrms_controller_free`. One thread per handle at a time; different handles are independent.
pub struct FbrmsController {
    arm: ArmController,
}

impl Handle for FbrmsController {
    const KIND: Kind = Kind::Controller;
}

fn new_work<const NM: usize>(model: &Model<NM>, law: Law, gains: &GainParams) -> crate::Result<ControllerWork<NM>> {
    // The handle is called without a time: the coupled law re-linearises at every call.
    gains.validate(NM, 3)?;
    let gains = GainParams { coupled_refresh_period: 0.0, ..gains.clone() };
    let controller = PlanarController::new(model, law, &gains, ControllerConfig::default())?;
    Ok(ControllerWork { model: model.clone(), data: Data::new(), controller, evaluated: false })
}

/// Creates a controller for `model` with null-space law `law` (`FBRMS_LAW_NONE`, `_MBDF`,
/// `_BEDP`, `_LQR` or `_COUPLED`) and `gains` (`joint_damping_count` must equal the model's
/// `n_m`). The other laws than NONE need `n_m >= 3`; LQR and COUPLED need every base
/// stiffness positive. COUPLED re-linearises at every call here (the handle has no clock).
/// A spatial model is refused with `FBRMS_STATUS_INVALID_PARAMETER`: spatial controllers are
/// not available through the C library yet.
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
        let planar = m.planar()?;
        let gains = read_sized(gains, "gains")?.to_params()?;
        let law = law_from_code(law)?;
        let arm = arm_dispatch!(ArmModel, planar, w => new_work(&w.model, law, &gains).map(ArmController::from))?;
        hand_out(controller, FbrmsController { arm });
        Ok(())
    })
}

/// Joint torques `tau` (`n_m` doubles, N m) that make the tip track the reference
/// `x_d` (m), `xd_d` (m/s), `xdd_d` (m/s^2) — 2 doubles each — from the measured state
/// `q`, `qd` (`n` doubles each; base deflection and rate included, base acceleration never
/// needed). The LQR law re-solves its Riccati equation as `H_b(q)` changes, warm-started from
/// the previous call. Read what else was computed with `fbrms_controller_diagnostics`.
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
    guard(|| arm_dispatch!(ArmController, &mut handle_mut(controller, "controller")?.arm, w => torque(w, q, qd, x_d, xd_d, xdd_d, tau)))
}

unsafe fn torque<const NM: usize>(
    w: &mut ControllerWork<NM>,
    q: *const f64,
    qd: *const f64,
    x_d: *const f64,
    xd_d: *const f64,
    xdd_d: *const f64,
    tau: *mut f64,
) -> Result<(), Fault> {
    check_ptr(tau, "tau")?;
    let state = State { q: read_coordinates::<NM>(q, "q")?, qd: read_coordinates::<NM>(qd, "qd")? };
    let reference = TaskPoint {
        position: read_vector::<2>(x_d, "x_d")?,
        velocity: read_vector::<2>(xd_d, "xd_d")?,
        acceleration: read_vector::<2>(xdd_d, "xdd_d")?,
    };
    // A failed evaluation may leave a half-written output behind: diagnostics must not show it.
    w.evaluated = false;
    let out = w.controller.compute(&w.model, &mut w.data, &state, &reference, 0.0)?;
    emit(tau, NM, "tau", |t| t.copy_from_slice(out.tau.as_slice()))?;
    w.evaluated = true;
    Ok(())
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
        let d = arm_dispatch!(ArmController, &c.arm, w => {
            if !w.evaluated {
                return Err(Fault::NotReady("no torque has been computed successfully on this controller yet"));
            }
            FbrmsDiagnostics::from_output(w.controller.output())
        });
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
