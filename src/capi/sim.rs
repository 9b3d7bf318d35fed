//! The simulation handle: the scenario's closed-loop tracking run (figure-eight centred on
//! the initial tip, RK4, the torque held over each step) and its metrics in C form.

use super::arm::{arm_dispatch, arm_sized_enum};
use super::controller::{law_from_code, FbrmsDiagnostics, FbrmsGains};
use super::model::{ArmModel, FbrmsModel};
use super::status::{caller_sized, check_ptr, check_sized, emit, guard, read_sized, hand_out, handle, handle_mut, read_vector, release, store, Fault, FbrmsStatus, Handle};
use crate::ffi_guard::{self, Kind};
use crate::limits;
use super::FBRMS_MAX_ARM_LINKS;
use crate::control::Law;
use crate::error::{check_finite, Error};
use crate::sim::metrics::{RunMetrics, MAX_CHECKPOINTS};
use crate::multibody::planar::{Mount, N_B};
use crate::params::{GainParams, RunParams};
use crate::sim::scenario;
use crate::sim::PlanarSimulation;
use crate::multibody::planar::Model;
use crate::sim::trajectory::FigureEight;
use crate::with_arm_links;

/// Most steps one `fbrms_sim_step` call runs (about an hour of computing).
pub const FBRMS_MAX_STEPS: u64 = 1_000_000_000;
const _: () = assert!(FBRMS_MAX_STEPS == limits::MAX_STEPS);

/// Most base-energy checkpoints a run reports.
pub const FBRMS_MAX_CHECKPOINTS: usize = 4;
const _: () = assert!(FBRMS_MAX_CHECKPOINTS == MAX_CHECKPOINTS);

/// The scenario's figures of merit over every state reached so far (t = 0 included), SI
/// units. Sized by the caller: `FbrmsMetrics m = FBRMS_SIZED(FbrmsMetrics);` before asking.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FbrmsMetrics {
    /// `sizeof(FbrmsMetrics)` in the caller's header, checked before anything is written.
    pub struct_size: usize,
    /// Number of states sampled (steps + 1).
    pub samples: u64,
    /// Time of the first and the last sample, s.
    pub start_time: f64,
    pub end_time: f64,
    /// RMS of the tracking error `|x - x_d|` over the samples, m.
    pub rms_error: f64,
    /// Largest tracking error, m.
    pub max_error: f64,
    /// Largest base translation `|(x_b, y_b)|`, m.
    pub peak_base_translation: f64,
    /// Largest base rotation `|th_b|`, rad.
    pub peak_base_rotation: f64,
    /// Time integral of the base energy `E_b`, trapezoidal rule, J s.
    pub base_energy_integral: f64,
    /// `E_b` at the last sample, J.
    pub final_base_energy: f64,
    /// Checkpoints in use (the tracking run has two: the end of the figure-eight, 40 s, and 100 s).
    pub checkpoint_count: usize,
    /// Time of each checkpoint, s.
    pub checkpoint_time: [f64; FBRMS_MAX_CHECKPOINTS],
    /// `E_b` at each checkpoint, J; meaningful only where `checkpoint_reached` is 1.
    pub checkpoint_energy: [f64; FBRMS_MAX_CHECKPOINTS],
    /// 1 once a sample landed on the checkpoint, else 0.
    pub checkpoint_reached: [i32; FBRMS_MAX_CHECKPOINTS],
    /// Number of arm joints: entries used in `peak_torque`.
    pub n_m: usize,
    /// Largest `|tau_i|` per joint, N m.
    pub peak_torque: [f64; FBRMS_MAX_ARM_LINKS],
}

impl FbrmsMetrics {
    pub(crate) fn from_run<const NM: usize>(m: &RunMetrics<NM>) -> Self {
        let mut out = FbrmsMetrics {
            struct_size: std::mem::size_of::<Self>(),
            samples: m.samples,
            start_time: m.start_time,
            end_time: m.end_time,
            rms_error: m.rms_error,
            max_error: m.max_error,
            peak_base_translation: m.peak_base_translation,
            peak_base_rotation: m.peak_base_rotation,
            base_energy_integral: m.base_energy_integral,
            final_base_energy: m.final_base_energy,
            checkpoint_count: m.checkpoint_count,
            checkpoint_time: [0.0; FBRMS_MAX_CHECKPOINTS],
            checkpoint_energy: [0.0; FBRMS_MAX_CHECKPOINTS],
            checkpoint_reached: [0; FBRMS_MAX_CHECKPOINTS],
            n_m: NM,
            peak_torque: [0.0; FBRMS_MAX_ARM_LINKS],
        };
        for (i, c) in m.checkpoints[..m.checkpoint_count].iter().enumerate() {
            out.checkpoint_time[i] = c.time;
            if let Some(e) = c.energy {
                out.checkpoint_energy[i] = e;
                out.checkpoint_reached[i] = 1;
            }
        }
        out.peak_torque[..NM].copy_from_slice(m.peak_torque.as_slice());
        out
    }

    /// Refuses metrics with a non-finite number in use.
    pub(crate) fn check_finite(&self) -> Result<(), Fault> {
        let scalars = [self.start_time, self.end_time, self.rms_error, self.max_error, self.peak_base_translation, self.peak_base_rotation, self.base_energy_integral, self.final_base_energy];
        let (c, n) = (self.checkpoint_count.min(FBRMS_MAX_CHECKPOINTS), self.n_m.min(FBRMS_MAX_ARM_LINKS));
        for part in [&scalars[..], &self.checkpoint_time[..c], &self.checkpoint_energy[..c], &self.peak_torque[..n]] {
            ffi_guard::check_output("metrics", part)?;
        }
        Ok(())
    }
}

caller_sized!(FbrmsMetrics);

type Tracking<const NM: usize> = PlanarSimulation<NM, FigureEight>;

arm_sized_enum!(
    /// A tracking simulation of any supported arm size.
    ArmSim of Tracking
);

/// Opaque handle to a closed-loop simulation. Create with `fbrms_sim_new` or
/// `fbrms_sim_new_with_angles`, free with `fbrms_sim_free`. One thread per handle at a time;
/// different handles are independent.
pub struct FbrmsSim {
    arm: ArmSim,
}

impl Handle for FbrmsSim {
    const KIND: Kind = Kind::Simulation;
}

fn new_sim(model: &ArmModel, law: Law, gains: GainParams, dt: f64, arm_angles: Option<Vec<f64>>) -> Result<FbrmsSim, Fault> {
    check_finite("dt", dt)?;
    let defaults = RunParams::default();
    let params = RunParams {
        system: model.params(),
        gains,
        initial_arm_angles: arm_angles.unwrap_or(defaults.initial_arm_angles.clone()),
        dt,
        ..defaults
    };
    let n = params.system.arm_links();
    let arm = with_arm_links!(n, NM => scenario::tracking::<Model<NM>, 3, 2, NM>(&params, law, scenario::sim_config(&params)).map(ArmSim::from))?;
    Ok(FbrmsSim { arm })
}

/// Creates the scenario's tracking run for a 3-link model: at rest at the scenario's initial
/// angles `(-19.71, 45, -60.08)` deg with the base undeflected, tracking one figure-eight
/// (`A_x = 0.3 m`, `A_y = 0.8 m`, 40 s) centred on the initial tip, then holding it. The
/// reach is checked over the scenario's 100 s; base-energy checkpoints at 40 s and 100 s.
/// `law`: an `FBRMS_LAW_*` code; `gains` as for `fbrms_controller_new`; `dt`: the RK4 step, s
/// (the scenario uses 1e-3). For other arm sizes use `fbrms_sim_new_with_angles`
/// (`FBRMS_STATUS_WRONG_SIZE` here). A spatial model is refused with
/// `FBRMS_STATUS_INVALID_PARAMETER`: spatial simulations are not available through the C
/// library yet.
///
/// `sim` (out): a new handle for `fbrms_sim_free`, NULL on failure. The model and gains are
/// copied. Thread-safe given distinct out-pointers and no concurrent use of `model`.
///
/// # Safety
/// `model` a live handle or NULL; `gains` NULL or readable; `sim` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_new(model: *const FbrmsModel, law: i32, gains: *const FbrmsGains, dt: f64, sim: *mut *mut FbrmsSim) -> FbrmsStatus {
    guard(|| {
        check_ptr(sim, "sim")?;
        store(sim, std::ptr::null_mut());
        let m = handle(model, "model")?;
        let planar = m.planar()?;
        let gains = read_sized(gains, "gains")?.to_params()?;
        let law = law_from_code(law)?;
        if planar.links() != 3 {
            return Err(Error::WrongSize { name: "model links (fbrms_sim_new has initial angles for 3; use fbrms_sim_new_with_angles)".into(), expected: 3, got: planar.links() }.into());
        }
        hand_out(sim, new_sim(planar, law, gains, dt, None)?);
        Ok(())
    })
}

/// As `fbrms_sim_new`, for any planar arm size, starting at rest at `arm_angles` (`n_m`
/// joint angles, rad, relative, counter-clockwise positive) with the base undeflected. A
/// spatial model is refused as by `fbrms_sim_new`.
///
/// # Safety
/// As `fbrms_sim_new`; `arm_angles` NULL or `n_m` readable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_new_with_angles(
    model: *const FbrmsModel,
    law: i32,
    gains: *const FbrmsGains,
    dt: f64,
    arm_angles: *const f64,
    sim: *mut *mut FbrmsSim,
) -> FbrmsStatus {
    guard(|| {
        check_ptr(sim, "sim")?;
        store(sim, std::ptr::null_mut());
        let m = handle(model, "model")?;
        let planar = m.planar()?;
        let gains = read_sized(gains, "gains")?.to_params()?;
        let law = law_from_code(law)?;
        let angles = ffi_guard::finite_slice(arm_angles, planar.links(), "arm_angles")?.to_vec();
        hand_out(sim, new_sim(planar, law, gains, dt, Some(angles))?);
        Ok(())
    })
}

/// Advances the run by `steps` steps of `dt` (times are `k dt`, never accumulated), at most
/// `FBRMS_MAX_STEPS` (1e9) per call (`FBRMS_STATUS_LIMIT_EXCEEDED` past it, before any step).
/// Stops at the first failure (divergence, singularity...) and returns its status; the
/// simulation then stays at the last good state, with metrics up to it.
/// One thread per handle at a time.
///
/// # Safety
/// `sim` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_step(sim: *mut FbrmsSim, steps: u64) -> FbrmsStatus {
    guard(|| {
        let mut s = handle_mut(sim, "sim")?;
        limits::check_count("fbrms_sim_step: steps in one call", steps, FBRMS_MAX_STEPS)?;
        arm_dispatch!(ArmSim, &mut s.arm, run => {
            for _ in 0..steps {
                run.step()?;
            }
        });
        Ok(())
    })
}

/// Applies an external force/torque `f_base = (F_x N, F_y N, M_z N m)` (3 doubles, world
/// frame, at the base root where the springs attach) from the next step on, held until
/// changed: how a larger structural simulation couples its motion to this base. The
/// controller does not know it (it only sees its effect on the state). A non-finite entry
/// is refused with `FBRMS_STATUS_NON_FINITE` and the force in use is kept.
///
/// # Safety
/// `sim` a live handle or NULL; `f_base` NULL or 3 readable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_set_base_force(sim: *mut FbrmsSim, f_base: *const f64) -> FbrmsStatus {
    guard(|| {
        let mut s = handle_mut(sim, "sim")?;
        let force = read_vector::<3>(f_base, "f_base (base force)")?;
        arm_dispatch!(ArmSim, &mut s.arm, run => run.set_base_force(force))?;
        Ok(())
    })
}

/// Moves the far end of the base springs (the point of a larger structure, a station, that
/// the base is mounted on) to `pose = (x m, y m, theta rad)` with velocity
/// `velocity = (vx m/s, vy m/s, omega rad/s)`, inertial frame, from the next step on until
/// changed: the velocity is held and the pose moves on with it (a master sets both at each
/// communication point; a mount gliding steadily needs setting once). The
/// springs act along the mount's own axes on the base's deflection from it; the controller
/// measures the mount, tracks its reference in the mount's frame (a worksite that moves with
/// the station) and damps the deflection; `q_b` in `fbrms_sim_state` stays the base root's
/// pose in the inertial frame. Both zero (the default) is the paper's fixed ground, bit for
/// bit. A non-finite entry is refused with `FBRMS_STATUS_NON_FINITE` and the mount in use is
/// kept.
///
/// # Safety
/// `sim` a live handle or NULL; `pose` and `velocity` NULL or 3 readable doubles each.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_set_mount(sim: *mut FbrmsSim, pose: *const f64, velocity: *const f64) -> FbrmsStatus {
    guard(|| {
        let mut s = handle_mut(sim, "sim")?;
        let pose = read_vector::<3>(pose, "pose (mount pose)")?;
        let velocity = read_vector::<3>(velocity, "velocity (mount velocity)")?;
        arm_dispatch!(ArmSim, &mut s.arm, run => run.set_mount(Mount { pose, velocity }))?;
        Ok(())
    })
}

/// What the base springs and dampers put on the mount at the current state,
/// `(F_x N, F_y N, M_z N m)` in the inertial frame: the force to apply to the station's
/// structure. It depends on the state and the mount only (no algebraic loop).
///
/// # Safety
/// `sim` a live handle or NULL; `force` NULL or 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_mount_force(sim: *const FbrmsSim, force: *mut f64) -> FbrmsStatus {
    guard(|| {
        let s = handle(sim, "sim")?;
        check_ptr(force, "force")?;
        let value = arm_dispatch!(ArmSim, &s.arm, run => run.mount_force());
        ffi_guard::write_finite(force, "force", value.as_slice())?;
        Ok(())
    })
}

/// The simulated time, s, into `time`.
///
/// # Safety
/// `sim` a live handle or NULL; `time` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_time(sim: *const FbrmsSim, time: *mut f64) -> FbrmsStatus {
    guard(|| {
        let s = handle(sim, "sim")?;
        check_ptr(time, "time")?;
        ffi_guard::write_finite(time, "time", &[arm_dispatch!(ArmSim, &s.arm, run => run.time())])?;
        Ok(())
    })
}

/// The current state: `q` and `qd` (out), `n = n_b + n_m` doubles each, base first.
///
/// # Safety
/// `sim` a live handle or NULL; `q`, `qd` NULL or `n` writable doubles each.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_state(sim: *const FbrmsSim, q: *mut f64, qd: *mut f64) -> FbrmsStatus {
    guard(|| {
        let s = handle(sim, "sim")?;
        check_ptr(q, "q")?;
        check_ptr(qd, "qd")?;
        arm_dispatch!(ArmSim, &s.arm, run => {
            let n = N_B + run.model().links.len();
            let state = run.state();
            // Both checked before either is written.
            ffi_guard::check_output("qd", &{ let mut v = [0.0; N_B + FBRMS_MAX_ARM_LINKS]; state.qd.write_to(&mut v); v }[..n])?;
            emit(q, n, "q", |out| state.q.write_to(out))?;
            emit(qd, n, "qd", |out| state.qd.write_to(out))
        })
    })
}

/// The reference at the current time: `x_d` (m), `xd_d` (m/s), `xdd_d` (m/s^2), 2 doubles
/// each (out) — what the simulation's controller tracks now, e.g. to drive a separate
/// `FbrmsController` alongside it.
///
/// # Safety
/// `sim` a live handle or NULL; the arrays NULL or 2 writable doubles each.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_reference(sim: *const FbrmsSim, x_d: *mut f64, xd_d: *mut f64, xdd_d: *mut f64) -> FbrmsStatus {
    guard(|| {
        let s = handle(sim, "sim")?;
        check_ptr(x_d, "x_d")?;
        check_ptr(xd_d, "xd_d")?;
        check_ptr(xdd_d, "xdd_d")?;
        let reference = arm_dispatch!(ArmSim, &s.arm, run => *run.snapshot().reference);
        if !reference.is_finite() {
            return Err(ffi_guard::Refusal::NonFiniteOutput("reference").into());
        }
        ffi_guard::write_finite(x_d, "x_d", reference.position.as_slice())?;
        ffi_guard::write_finite(xd_d, "xd_d", reference.velocity.as_slice())?;
        ffi_guard::write_finite(xdd_d, "xdd_d", reference.acceleration.as_slice())?;
        Ok(())
    })
}

/// The run's metrics so far (see `FbrmsMetrics`), over every state from t = 0 to now.
///
/// # Safety
/// `sim` a live handle or NULL; `metrics` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_metrics(sim: *const FbrmsSim, metrics: *mut FbrmsMetrics) -> FbrmsStatus {
    guard(|| {
        let s = handle(sim, "sim")?;
        check_sized(metrics, "metrics")?;
        let m = arm_dispatch!(ArmSim, &s.arm, run => FbrmsMetrics::from_run(&run.metrics()));
        m.check_finite()?;
        store(metrics, m);
        Ok(())
    })
}

/// The controller's diagnostics at the current state (see `FbrmsDiagnostics`).
///
/// # Safety
/// `sim` a live handle or NULL; `diagnostics` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_diagnostics(sim: *const FbrmsSim, diagnostics: *mut FbrmsDiagnostics) -> FbrmsStatus {
    guard(|| {
        let s = handle(sim, "sim")?;
        check_sized(diagnostics, "diagnostics")?;
        let d = arm_dispatch!(ArmSim, &s.arm, run => FbrmsDiagnostics::from_output(run.snapshot().control));
        d.check_finite()?;
        store(diagnostics, d);
        Ok(())
    })
}

/// Releases a simulation handle. NULL is ignored. The handle must not be used afterwards.
///
/// # Safety
/// `sim` must be NULL or a live handle from `fbrms_sim_new*`, freed only once.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_free(sim: *mut FbrmsSim) {
    release(sim, "sim");
}
