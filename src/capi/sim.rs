//! The simulation handle: the scenario's closed-loop tracking run (figure-eight centred on
//! the initial tip, RK4, the torque held over each step) and its metrics in C form.

use nalgebra::SVector;

use super::controller::{law_from_code, FbrmsDiagnostics, FbrmsGains};
use super::dimension::CapiModel;
use super::model::FbrmsModel;
use super::status::{caller_sized, check_ptr, check_sized, emit, guard, hand_out, handle, handle_mut, read_sized, read_vector, release, store, Fault, FbrmsStatus, Handle};
use super::FBRMS_MAX_JOINTS;
use crate::control::Law;
use crate::error::{check_finite, Error};
use crate::ffi_guard::{self, Kind};
use crate::limits;
use crate::params::GainParams;
use crate::sim::metrics::{RunMetrics, MAX_CHECKPOINTS};
use crate::sim::scenario;
use crate::sim::trajectory::FigureEight;
use crate::sim::Simulation;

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
    /// Largest base translation from the mount, m: planar `|(x_b, y_b)|`, spatial `|(x, y, z)|`.
    pub peak_base_translation: f64,
    /// Largest base rotation from the mount, rad: planar `|th_b|`, spatial `|(rx, ry, rz)|`.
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
    pub peak_torque: [f64; FBRMS_MAX_JOINTS],
}

impl FbrmsMetrics {
    pub(crate) fn from_run<const NM: usize>(m: &RunMetrics<NM>) -> Self {
        const { assert!(NM <= FBRMS_MAX_JOINTS) };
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
            peak_torque: [0.0; FBRMS_MAX_JOINTS],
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
        let (c, n) = (self.checkpoint_count.min(FBRMS_MAX_CHECKPOINTS), self.n_m.min(FBRMS_MAX_JOINTS));
        for part in [&scalars[..], &self.checkpoint_time[..c], &self.checkpoint_energy[..c], &self.peak_torque[..n]] {
            ffi_guard::check_output("metrics", part)?;
        }
        Ok(())
    }
}

caller_sized!(FbrmsMetrics);

/// What the simulation functions ask of a simulation, whatever its model's kind and size:
/// each reads and writes the C arrays at its model's sizes (`n_b`, `n = n_b + n_m`, `n_t`).
///
/// # Safety
/// Each pointer must be NULL or point to the number of doubles its C function documents.
pub(crate) trait SimRun: Send + Sync {
    fn step(&mut self, steps: u64) -> Result<(), Fault>;
    unsafe fn set_base_force(&mut self, f_base: *const f64) -> Result<(), Fault>;
    unsafe fn set_mount(&mut self, pose: *const f64, velocity: *const f64) -> Result<(), Fault>;
    unsafe fn mount_force(&self, force: *mut f64) -> Result<(), Fault>;
    fn time(&self) -> f64;
    unsafe fn state(&self, q: *mut f64, qd: *mut f64) -> Result<(), Fault>;
    unsafe fn reference(&self, x_d: *mut f64, xd_d: *mut f64, xdd_d: *mut f64) -> Result<(), Fault>;
    fn metrics(&self) -> FbrmsMetrics;
    fn diagnostics(&self) -> FbrmsDiagnostics;
}

/// The tracking run of a model of any kind and size.
type Tracking<M, const NB: usize, const NT: usize, const NM: usize> = Simulation<M, FigureEight<NT>, NB, NT, NM>;

impl<M: CapiModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> SimRun for Tracking<M, NB, NT, NM> {
    fn step(&mut self, steps: u64) -> Result<(), Fault> {
        for _ in 0..steps {
            Simulation::step(self)?;
        }
        Ok(())
    }

    unsafe fn set_base_force(&mut self, f_base: *const f64) -> Result<(), Fault> {
        let force = read_vector::<NB>(f_base, "f_base (base force)")?;
        Ok(Simulation::set_base_force(self, force)?)
    }

    unsafe fn set_mount(&mut self, pose: *const f64, velocity: *const f64) -> Result<(), Fault> {
        let pose = read_vector::<NB>(pose, "pose (mount pose)")?;
        let velocity = read_vector::<NB>(velocity, "velocity (mount velocity)")?;
        Ok(Simulation::set_mount(self, M::mount_from(pose, velocity)?)?)
    }

    unsafe fn mount_force(&self, force: *mut f64) -> Result<(), Fault> {
        check_ptr(force, "force")?;
        let value: SVector<f64, NB> = Simulation::mount_force(self);
        Ok(ffi_guard::write_finite(force, "force", value.as_slice())?)
    }

    fn time(&self) -> f64 {
        Simulation::time(self)
    }

    unsafe fn state(&self, q: *mut f64, qd: *mut f64) -> Result<(), Fault> {
        check_ptr(q, "q")?;
        check_ptr(qd, "qd")?;
        let state = Simulation::state(self);
        // Both checked before either is written.
        if !state.qd.is_finite() {
            return Err(ffi_guard::Refusal::NonFiniteOutput("qd").into());
        }
        emit(q, NB + NM, "q", |out| state.q.write_to(out))?;
        emit(qd, NB + NM, "qd", |out| state.qd.write_to(out))
    }

    unsafe fn reference(&self, x_d: *mut f64, xd_d: *mut f64, xdd_d: *mut f64) -> Result<(), Fault> {
        check_ptr(x_d, "x_d")?;
        check_ptr(xd_d, "xd_d")?;
        check_ptr(xdd_d, "xdd_d")?;
        let reference = *self.snapshot().reference;
        if !reference.is_finite() {
            return Err(ffi_guard::Refusal::NonFiniteOutput("reference").into());
        }
        ffi_guard::write_finite(x_d, "x_d", reference.position.as_slice())?;
        ffi_guard::write_finite(xd_d, "xd_d", reference.velocity.as_slice())?;
        ffi_guard::write_finite(xdd_d, "xdd_d", reference.acceleration.as_slice())?;
        Ok(())
    }

    fn metrics(&self) -> FbrmsMetrics {
        FbrmsMetrics::from_run(&Simulation::metrics(self))
    }

    fn diagnostics(&self) -> FbrmsDiagnostics {
        FbrmsDiagnostics::from_output(self.snapshot().control)
    }
}

/// The tracking run of the model's scenario (see `fbrms_sim_new`) with the caller's law,
/// gains and step, at the scenario's initial angles or `arm_angles`.
pub(crate) fn new_simulation<M: CapiModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(
    model: &M,
    law: Law,
    gains: GainParams,
    dt: f64,
    arm_angles: Option<&[f64]>,
) -> Result<Box<dyn SimRun>, Fault> {
    let scenario = M::scenario_run(model.params());
    let initial_arm_angles = match arm_angles {
        Some(angles) => angles.to_vec(),
        None if scenario.initial_arm_angles.len() == NM => scenario.initial_arm_angles.clone(),
        None => {
            return Err(Error::WrongSize {
                name: "model joints (fbrms_sim_new has its scenario's initial angles for this many; use fbrms_sim_new_with_angles)".into(),
                expected: scenario.initial_arm_angles.len(),
                got: NM,
            }
            .into())
        }
    };
    check_finite("dt", dt)?;
    let params = crate::params::RunParams { gains, initial_arm_angles, dt, ..scenario };
    let sim = scenario::tracking::<M, NB, NT, NM>(&params, law, scenario::sim_config(&params))?;
    Ok(Box::new(sim))
}

/// Opaque handle to a closed-loop simulation of a planar or a spatial model. Create with
/// `fbrms_sim_new` or `fbrms_sim_new_with_angles`, free with `fbrms_sim_free`. One thread
/// per handle at a time; different handles are independent.
pub struct FbrmsSim {
    run: Box<dyn SimRun>,
}

impl Handle for FbrmsSim {
    const KIND: Kind = Kind::Simulation;
}

/// Creates the scenario's tracking run for `model`: at rest at the scenario's initial
/// angles with the base undeflected, tracking one figure-eight centred on the initial tip,
/// then holding it, with the scenario's guards; the reach is checked over the scenario's
/// 100 s; base-energy checkpoints at the end of the figure (40 s) and at 100 s. The same run
/// as `fbrms simulate` of a parameter file holding this system and these gains and `dt`.
///
/// - Planar: the paper's scenario, initial angles `(-19.71, 45, -60.08)` deg (3 links; other
///   arm sizes need `fbrms_sim_new_with_angles`: `FBRMS_STATUS_WRONG_SIZE` here), the
///   figure-eight `A_x = 0.3 m`, `A_y = 0.8 m`, 40 s in the x-y plane.
/// - Spatial: `spatial7`'s run (7 joints at its start posture; the half-size figure-eight,
///   `A_x = 0.15 m`, `A_y = 0.4 m`, 40 s, in the plane turned 30 deg about x), or
///   `planar6`'s for planar6's system (the planar scenario's arm, angles and figure on the
///   6-DoF base); another joint count needs `fbrms_sim_new_with_angles`.
///
/// `law`: an `FBRMS_LAW_*` code; `gains` as for `fbrms_controller_new` (the scenario's from
/// `fbrms_gains_for_model`); `dt`: the RK4 step, s (the scenarios use 1e-3).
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
        let gains = read_sized(gains, "gains")?.to_params()?;
        let law = law_from_code(law)?;
        let run = m.terms().new_simulation(law, gains, dt, None)?;
        hand_out(sim, FbrmsSim { run });
        Ok(())
    })
}

/// As `fbrms_sim_new`, for any arm size, starting at rest at `arm_angles` (`n_m` joint
/// angles, rad: planar relative, counter-clockwise positive; spatial the joints' angles
/// about their axes) with the base undeflected.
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
        let gains = read_sized(gains, "gains")?.to_params()?;
        let law = law_from_code(law)?;
        let terms = m.terms();
        let angles = ffi_guard::finite_slice(arm_angles, terms.sizes().joints, "arm_angles")?;
        let run = terms.new_simulation(law, gains, dt, Some(angles))?;
        hand_out(sim, FbrmsSim { run });
        Ok(())
    })
}

/// Advances the run by `steps` steps of `dt` (times are `k dt`, never accumulated), at most
/// `FBRMS_MAX_STEPS` (1e9) per call (`FBRMS_STATUS_LIMIT_EXCEEDED` past it, before any step).
/// Stops at the first failure (divergence, singularity...) and returns its status; the
/// simulation then stays at the last good state, with metrics up to it. Allocates nothing.
/// One thread per handle at a time.
///
/// # Safety
/// `sim` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_step(sim: *mut FbrmsSim, steps: u64) -> FbrmsStatus {
    guard(|| {
        let mut s = handle_mut(sim, "sim")?;
        limits::check_count("fbrms_sim_step: steps in one call", steps, FBRMS_MAX_STEPS)?;
        s.run.step(steps)
    })
}

/// Applies an external generalized force `f_base` on the base coordinates (`n_b` doubles)
/// from the next step on, held until changed: how a larger structural simulation couples
/// its motion to this base. Planar: `(F_x N, F_y N, M_z N m)`, world frame, at the base
/// root where the springs attach. Spatial: `(F_x, F_y, F_z, M_rx, M_ry, M_rz)` as the
/// `f_base` of `fbrms_model_forward_dynamics`. The controller does not know it (it only sees
/// its effect on the state). A non-finite entry is refused with `FBRMS_STATUS_NON_FINITE`
/// and the force in use is kept.
///
/// # Safety
/// `sim` a live handle or NULL; `f_base` NULL or `n_b` readable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_set_base_force(sim: *mut FbrmsSim, f_base: *const f64) -> FbrmsStatus {
    guard(|| handle_mut(sim, "sim")?.run.set_base_force(f_base))
}

/// Moves the far end of the base springs (the point of a larger structure, a station, that
/// the base is mounted on) to `pose` with velocity `velocity`, `n_b` doubles each, inertial
/// frame, from the next step on until changed: the velocity is held and the pose moves on
/// with it (a master sets both at each communication point; a mount gliding steadily needs
/// setting once). The springs act along the mount's own axes on the base's deflection from
/// it; the controller measures the mount, tracks its reference in the mount's frame (a
/// worksite that moves with the station) and damps the deflection; `q_b` in
/// `fbrms_sim_state` stays the base root's pose in the inertial frame. Both zero (the
/// default) is the paper's fixed ground, bit for bit. A non-finite entry is refused with
/// `FBRMS_STATUS_NON_FINITE` and the mount in use is kept.
///
/// - Planar: `pose = (x m, y m, theta rad)`, `velocity = (vx m/s, vy m/s, omega rad/s)`.
/// - Spatial: `pose = (x, y, z m, rx, ry, rz rad)` placing the mount frame
///   `Trans(x, y, z) Rx(rx) Ry(ry) Rz(rz)` as `q_b` places the base's, `velocity = (vx, vy,
///   vz m/s, wx, wy, wz rad/s)`: the mount origin's velocity and the mount's angular
///   velocity, both in inertial axes (the rotation integrated exactly over a step). A mount
///   tilted past `|ry| = 1.4 rad` (the chain's singularity is at pi/2), or, for a task of 2
///   rows, turned or turning out of the tracked rows' plane, is refused with
///   `FBRMS_STATUS_INVALID_PARAMETER` and the mount in use kept.
///
/// # Safety
/// `sim` a live handle or NULL; `pose` and `velocity` NULL or `n_b` readable doubles each.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_set_mount(sim: *mut FbrmsSim, pose: *const f64, velocity: *const f64) -> FbrmsStatus {
    guard(|| handle_mut(sim, "sim")?.run.set_mount(pose, velocity))
}

/// What the base springs and dampers put on the mount at the current state, `n_b` doubles:
/// the force to apply to the station's structure. Planar: `(F_x N, F_y N, M_z N m)` in the
/// inertial frame. Spatial: the force `(F_x, F_y, F_z)` N and the moment `(M_x, M_y, M_z)`
/// N m about the mount's origin, inertial axes (on the fixed ground, all zero, the springs'
/// `K_b q_b + D_b qd_b` over the base coordinates). It depends on the state and the mount
/// only (no algebraic loop).
///
/// # Safety
/// `sim` a live handle or NULL; `force` NULL or `n_b` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_mount_force(sim: *const FbrmsSim, force: *mut f64) -> FbrmsStatus {
    guard(|| handle(sim, "sim")?.run.mount_force(force))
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
        ffi_guard::write_finite(time, "time", &[s.run.time()])?;
        Ok(())
    })
}

/// The current state: `q` and `qd` (out), `n = n_b + n_m` doubles each, base first.
///
/// # Safety
/// `sim` a live handle or NULL; `q`, `qd` NULL or `n` writable doubles each.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_state(sim: *const FbrmsSim, q: *mut f64, qd: *mut f64) -> FbrmsStatus {
    guard(|| handle(sim, "sim")?.run.state(q, qd))
}

/// The reference at the current time: `x_d` (m), `xd_d` (m/s), `xdd_d` (m/s^2), `n_t`
/// doubles each (out) — what the simulation's controller tracks now, e.g. to drive a
/// separate `FbrmsController` alongside it.
///
/// # Safety
/// `sim` a live handle or NULL; the arrays NULL or `n_t` writable doubles each.
#[no_mangle]
pub unsafe extern "C" fn fbrms_sim_reference(sim: *const FbrmsSim, x_d: *mut f64, xd_d: *mut f64, xdd_d: *mut f64) -> FbrmsStatus {
    guard(|| handle(sim, "sim")?.run.reference(x_d, xd_d, xdd_d))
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
        let m = s.run.metrics();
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
        let d = s.run.diagnostics();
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
