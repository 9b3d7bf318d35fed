//! COUPLED (beyond the paper): an LQR on the whole closed loop, self-motion included.
//!
//! Why the paper's laws shake the base: they shape the reaction `H_bm ydd + C_b` of an
//! oscillator whose inertia they take to be `H_b`, while under output redefinition the base
//! obeys `H_c qdd_b + K_b q_b + D_b qd_b = -(H_bm ydd + C_b)` with `H_c = H_b - H_bm Gamma`;
//! and nothing holds the arm's posture, so feeding back the true reaction makes the
//! self-motion unstable. This law instead linearises the real closed loop (plant, torque,
//! task PD, `D_mc`) at the current state with the reference held ([`linearize`]), in the
//! coordinates `z = (q_b, e, phi, qd_b, edot, phidot)` where `e = x - x_d` is the tip error,
//! `phi = N^T (q_m - q_m0)` the self-motion away from the start posture `q_m0` and `N` an
//! orthonormal basis of the null space of `J_m`; it weighs the base energy and a posture
//! anchor, `Q = blockdiag(K_b, 0, q_phi I, H_b, 0, q_phidot I)`, `R = r I`, and applies
//! `xi = N u`, `u = -R^-1 B^T P z`.
//!
//! `N` is kept continuous along a run (the previous basis projected on the new null space
//! and re-orthonormalised), so `phi`, `P` and the gain mean the same from one step to the
//! next. The linearisation and the Riccati solution are refreshed every
//! `coupled_refresh_period` seconds of the controller's clock; in between the gain is held
//! and `z` is evaluated at every step. Sizes: the Riccati problem has `N = 2 (N_b + N_m)`
//! states and `N_m - N_t` inputs, which stable Rust cannot derive from the sizes in a type,
//! so the law stores its matrices padded to the largest system ([`MAX_Z`], [`MAX_U`]) and
//! dispatches once per refresh to the exact fixed-size solver ([`crate::linalg::care`]):
//! padding costs copies, never cubic work.

pub mod linearize;

use nalgebra::{SMatrix, SVector};

use super::registry::{Law, LawInfo, PlotStyle};
use super::{require_positive_stiffness, task_step, ControllerConfig, Evaluation};
use crate::linalg::care::{Care, CareTracker, RiccatiStats};
use crate::error::{Error, Result};
use crate::multibody::{Coordinates, DataOf, MountFrame, Multibody, State, TaskFrame};
use crate::params::GainParams;
use crate::{MAX_ARM_LINKS, MAX_SPATIAL_JOINTS};

pub const INFO: LawInfo = LawInfo {
    name: "coupled",
    code: 4,
    label: "COUPLED",
    note: Some("beyond the paper"),
    description: "LQR on the whole closed loop, self-motion included: the null-space acceleration that minimises base energy with a posture anchor",
    style: PlotStyle { rgb: (150, 40, 190), width: 2, dash: None },
    gains: &["coupled_posture_weight", "coupled_posture_rate_weight", "coupled_input_weight", "coupled_refresh_period", "coupled_feedforward"],
    relative_step_cost: 2.0,
};

/// Largest `z`: `2 (N_b + N_m)` for the largest system (a spatial arm on its 6-DoF base).
pub const MAX_Z: usize = 2 * (6 + MAX_SPATIAL_JOINTS);
/// Largest number of inputs: `N_m - N_t` for the largest system (a spatial arm tracking two rows).
pub const MAX_U: usize = MAX_SPATIAL_JOINTS - 2;

// The planar systems fit as well.
const _: () = assert!(2 * (3 + MAX_ARM_LINKS) <= MAX_Z && MAX_ARM_LINKS - 2 <= MAX_U);

/// The coupled law's own gains (see `GainParams` for their units and defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledGains {
    /// `q_phi`, J/rad^2.
    pub posture_weight: f64,
    /// `q_phidot`, J s^2/rad^2.
    pub posture_rate_weight: f64,
    /// `r`, J s^4/rad^2.
    pub input_weight: f64,
    /// Time between re-linearisations, s (0: at every evaluation).
    pub refresh_period: f64,
    /// Scale of the drift feedforward, 1 the quasi-static optimum, 0 none.
    pub feedforward: f64,
}

impl CoupledGains {
    pub fn new(g: &GainParams) -> Self {
        CoupledGains { posture_weight: g.coupled_posture_weight, posture_rate_weight: g.coupled_posture_rate_weight, input_weight: g.coupled_input_weight, refresh_period: g.coupled_refresh_period, feedforward: g.coupled_feedforward }
    }
}

/// The coupled law's Riccati problem at one state: `zdot = A z + B u`, cost
/// `z^T Q z + r u^T u`, in the leading `dim x dim` (and `dim x inputs`) blocks of padded matrices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledSystem {
    /// `2 (N_b + N_m)`.
    pub dim: usize,
    /// `N_m - N_t`.
    pub inputs: usize,
    pub a: SMatrix<f64, MAX_Z, MAX_Z>,
    pub b: SMatrix<f64, MAX_Z, MAX_U>,
    pub q: SMatrix<f64, MAX_Z, MAX_Z>,
    pub r: f64,
    /// `c` in `zdot = A z + B u + c`, exact at the linearisation's state: what the reference's
    /// motion does to the loop that `A z` does not explain (zero in the upper half).
    pub drift: SVector<f64, MAX_Z>,
}

impl CoupledSystem {
    fn zeros() -> Self {
        CoupledSystem { dim: 0, inputs: 0, a: SMatrix::zeros(), b: SMatrix::zeros(), q: SMatrix::zeros(), r: 0.0, drift: SVector::zeros() }
    }

    /// The exact-size problem; `N`, `U` must be `dim`, `inputs`.
    fn care<const N: usize, const U: usize>(&self) -> Care<N, U> {
        Care { a: self.a.fixed_view::<N, N>(0, 0).into_owned(), b: self.b.fixed_view::<N, U>(0, 0).into_owned(), q: self.q.fixed_view::<N, N>(0, 0).into_owned(), r: self.r }
    }
}

/// The Riccati tracker at the exact size of the arm's problem (one per law, inside its box:
/// the variants' sizes do not matter).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum SizedTracker {
    Z12(CareTracker<12>),
    Z14(CareTracker<14>),
    Z16(CareTracker<16>),
    Z18(CareTracker<18>),
    Z20(CareTracker<20>),
    Z22(CareTracker<22>),
    Z24(CareTracker<24>),
    Z26(CareTracker<26>),
}

/// Runs `$body` with `$n`, `$u`, `$n2` the problem's size, inputs and Hamiltonian size for a
/// problem of `$dim` states and `$inputs` inputs, and `$variant` the matching
/// [`SizedTracker`] constructor.
macro_rules! with_problem_size {
    ($dim:expr, $inputs:expr, $n:ident, $u:ident, $n2:ident, $variant:ident => $body:expr) => {
        // Planar arms of 3..=6 links (N = 2 (3 + N_m), U = N_m - 2), spatial arms of
        // 4..=7 joints tracking a point (N = 2 (6 + N_m), U = N_m - 3) and of 3..=7
        // tracking two rows (U = N_m - 2).
        with_problem_size!(@arms ($dim, $inputs), $n, $u, $n2, $variant, $body,
            (12, 1, 24, Z12), (14, 2, 28, Z14), (16, 3, 32, Z16), (18, 4, 36, Z18),
            (20, 1, 40, Z20), (22, 2, 44, Z22), (24, 3, 48, Z24), (26, 4, 52, Z26),
            (18, 1, 36, Z18), (20, 2, 40, Z20), (22, 3, 44, Z22), (24, 4, 48, Z24), (26, 5, 52, Z26))
    };
    (@arms $size:expr, $n:ident, $u:ident, $n2:ident, $variant:ident, $body:expr, $(($nv:literal, $uv:literal, $n2v:literal, $v:ident)),*) => {
        match $size {
            $(($nv, $uv) => {
                const $n: usize = $nv;
                const $u: usize = $uv;
                const $n2: usize = $n2v;
                use SizedTracker::$v as $variant;
                $body
            })*
            (n, u) => Err(Error::InvalidParameter { name: "links".into(), reason: format!("the coupled law has no solver for {n} states and {u} inputs") }),
        }
    };
}

/// `$body` with `$t` the tracker of whichever size `$tracker` holds.
macro_rules! with_tracker {
    ($tracker:expr, $t:ident => $body:expr) => {
        match $tracker {
            SizedTracker::Z12($t) => $body,
            SizedTracker::Z14($t) => $body,
            SizedTracker::Z16($t) => $body,
            SizedTracker::Z18($t) => $body,
            SizedTracker::Z20($t) => $body,
            SizedTracker::Z22($t) => $body,
            SizedTracker::Z24($t) => $body,
            SizedTracker::Z26($t) => $body,
        }
    };
}

impl SizedTracker {
    fn stats(&self) -> RiccatiStats {
        with_tracker!(self, t => t.stats)
    }

    fn spectral_abscissa(&self) -> f64 {
        with_tracker!(self, t => t.spectral_abscissa())
    }

    fn padded_solution(&self) -> SMatrix<f64, MAX_Z, MAX_Z> {
        with_tracker!(self, t => {
            let p = t.solution();
            let mut out = SMatrix::<f64, MAX_Z, MAX_Z>::zeros();
            out.view_mut((0, 0), (p.nrows(), p.ncols())).copy_from(p);
            out
        })
    }
}

/// Brings the tracker in `slot` to the solution of `sys` (a cold solve if there is none)
/// and returns the gain `K = R^-1 B^T P` and the feedforward of `sys.drift` (times
/// `feedforward_scale`), padded. On an error the slot is left empty, so the next refresh
/// starts cold.
fn solve_riccati(slot: &mut Option<SizedTracker>, sys: &CoupledSystem, tolerance: f64, extrapolation: f64, feedforward_scale: f64) -> Result<(SMatrix<f64, MAX_U, MAX_Z>, SVector<f64, MAX_U>)> {
    with_problem_size!(sys.dim, sys.inputs, N, U, N2, Variant => {
        let care = sys.care::<N, U>();
        let tracker = match slot.take() {
            Some(Variant(mut t)) => {
                t.update::<U, N2>(&care, extrapolation)?;
                t
            }
            _ => CareTracker::new::<U, N2>(&care, tolerance)?,
        };
        let mut gain = SMatrix::<f64, MAX_U, MAX_Z>::zeros();
        let k = care.gain(tracker.solution());
        gain.fixed_view_mut::<U, N>(0, 0).copy_from(&k);
        let mut feedforward = SVector::<f64, MAX_U>::zeros();
        if feedforward_scale != 0.0 {
            let drift = sys.drift.fixed_rows::<N>(0).into_owned();
            let u = care.disturbance_feedforward(tracker.solution(), &k, &drift).ok_or_else(|| Error::Riccati { reason: "coupled law: the closed loop A - B K is singular, no feedforward".into() })?;
            feedforward.fixed_rows_mut::<U>(0).copy_from(&(u * feedforward_scale));
        }
        *slot = Some(Variant(tracker));
        Ok((gain, feedforward))
    })
}

/// The coupled law's gains and state.
#[derive(Debug, Clone)]
pub struct Coupled<const NB: usize, const NT: usize, const NM: usize> {
    gains: CoupledGains,
    tolerance: f64,
    /// Orthonormal basis of the null space of `J_m` in the first `NM - NT` columns, zeros after.
    basis: Option<SMatrix<f64, NM, NM>>,
    /// `q_m0`, the arm angles at the first evaluation: the posture `phi` measures from.
    anchor: Option<SVector<f64, NM>>,
    /// Controller time of the last re-linearisation and of the one before.
    last_refresh: Option<f64>,
    previous_refresh: Option<f64>,
    refreshes: u64,
    /// The last linearisation.
    system: CoupledSystem,
    /// `K = R^-1 B^T P` in the first `NM - NT` rows.
    gain: SMatrix<f64, MAX_U, MAX_Z>,
    /// `u_ff = R^-1 B^T (A - B K)^-T P c`, held like the gain.
    feedforward: SVector<f64, MAX_U>,
    riccati: Option<SizedTracker>,
}

/// COUPLED keeps its `P` a hundred times tighter than the configured Riccati tolerance (1e-8
/// by default). Whether a refresh takes one Newton step or two is a threshold decision, and
/// a loose threshold lets rounding (the same instants reached by other sums, as an FMU that
/// splits communication steps does) change `P` by up to the tolerance; at 1e-8 that stays
/// below the outputs' 1e-9 agreement, for a quarter more Newton steps.
const TOLERANCE_FACTOR: f64 = 1e-2;

/// Longest continuation of `P`'s drift, in units of the last refresh interval: beyond it the
/// drift seen says little about the next one.
const MAX_EXTRAPOLATION: f64 = 2.0;

/// Projected length below which the previous basis vector no longer continues into the new
/// null space (a jump, not a step): the basis is then rebuilt and the Riccati solution cold.
const CONTINUATION_FLOOR: f64 = 0.5;

impl<const NB: usize, const NT: usize, const NM: usize> Coupled<NB, NT, NM> {
    pub fn new<M: Multibody<NB, NT, NM>>(model: &M, gains: &GainParams, config: &ControllerConfig) -> Result<Self> {
        require_positive_stiffness(model, Law::Coupled)?;
        let (dim, inputs) = (2 * (NB + NM), NM.saturating_sub(NT));
        let solvable: Result<()> = with_problem_size!(dim, inputs, N, U, N2, Variant => {
            let _ = (N, U, N2, Variant);
            Ok(())
        });
        let largest = if NB == 3 { MAX_ARM_LINKS } else { MAX_SPATIAL_JOINTS };
        let joints = if NB == 3 { "links" } else { "joints" };
        solvable.map_err(|_| Error::InvalidParameter { name: "links".into(), reason: format!("the coupled law runs arms of {} to {largest} {joints}, not {NM}", NT + 1) })?;
        Ok(Coupled {
            gains: CoupledGains::new(gains),
            tolerance: config.riccati_tolerance * TOLERANCE_FACTOR,
            basis: None,
            anchor: None,
            last_refresh: None,
            previous_refresh: None,
            refreshes: 0,
            system: CoupledSystem::zeros(),
            gain: SMatrix::zeros(),
            feedforward: SVector::zeros(),
            riccati: None,
        })
    }

    pub fn gains(&self) -> &CoupledGains {
        &self.gains
    }

    /// The null-space basis in use (first `NM - NT` columns).
    pub fn basis(&self) -> Option<&SMatrix<f64, NM, NM>> {
        self.basis.as_ref()
    }

    pub fn anchor(&self) -> Option<&SVector<f64, NM>> {
        self.anchor.as_ref()
    }

    /// The last linearisation (None before the first evaluation).
    pub fn system(&self) -> Option<&CoupledSystem> {
        self.riccati.as_ref().map(|_| &self.system)
    }

    /// The Riccati solution of the last linearisation, padded like [`CoupledSystem`].
    pub fn solution(&self) -> Option<SMatrix<f64, MAX_Z, MAX_Z>> {
        self.riccati.as_ref().map(SizedTracker::padded_solution)
    }

    /// The gain `K` in use, `u = u_ff - K z` (first `NM - NT` rows, first `dim` columns).
    pub fn gain(&self) -> &SMatrix<f64, MAX_U, MAX_Z> {
        &self.gain
    }

    /// The drift feedforward `u_ff` in use (first `NM - NT` entries).
    pub fn feedforward(&self) -> &SVector<f64, MAX_U> {
        &self.feedforward
    }

    /// Re-linearisations so far.
    pub fn refreshes(&self) -> u64 {
        self.refreshes
    }

    pub fn riccati_stats(&self) -> Option<RiccatiStats> {
        self.riccati.as_ref().map(SizedTracker::stats)
    }

    /// Largest real part of the eigenvalues of `A - B K` at the last Riccati update, 1/s.
    pub fn spectral_abscissa(&self) -> Option<f64> {
        self.riccati.as_ref().map(SizedTracker::spectral_abscissa)
    }

    /// Continues the basis into the null space of the current `J_m` (projector `s`); rebuilds
    /// it when there is none or it does not continue. Returns whether it was rebuilt.
    fn update_basis(&mut self, s: &SMatrix<f64, NM, NM>) -> bool {
        if let Some(previous) = &self.basis {
            let mut next = s * previous;
            if orthonormalize_columns(&mut next, NM - NT, CONTINUATION_FLOOR) {
                self.basis = Some(next);
                return false;
            }
        }
        self.basis = Some(null_space_basis(s, NM - NT));
        true
    }

    /// `z = (q_b, e, phi, qd_b, edot, phidot)` at the evaluation, padded; `q_b` and `qd_b` are
    /// the deflection from the mount and its rate, in the inertial axes (`q_b` itself on the
    /// fixed mount). On a mount that curves the chart, the loop as seen from the mount
    /// ([`Coupled::seen_from_the_mount`]): the deflection and its rate as they are, the tip's
    /// error and its rate in the mount's frame (the tip's velocity less what a base moving
    /// with the mount gives it, `J_b` times [`MountFrame::velocity`], turned into the mount's
    /// axes: the rate the loop seen from the mount has).
    fn coordinates<M: Multibody<NB, NT, NM>>(&self, e: &Evaluation<M, NB, NT, NM>, basis: &SMatrix<f64, NM, NM>, anchor: &SVector<f64, NM>) -> SVector<f64, MAX_Z> {
        let nq = NB + NM;
        let mut z = SVector::<f64, MAX_Z>::zeros();
        let posture = e.state.q.arm - anchor;
        let (error, error_rate, (deflection, rate)) = if e.mount.curves_the_chart() {
            let rows = e.model.task_rows();
            let carried = e.data.j_b * e.mount.velocity(&e.state.q.base);
            (
                e.mount.point_to_mount(&rows, &e.data.tip) - e.local_reference.position,
                e.mount.vector_to_mount_axes(&rows, &(e.data.tip_velocity - carried)) - e.local_reference.velocity,
                (e.deflection, e.deflection_rate),
            )
        } else {
            (e.data.tip - e.reference.position, e.data.tip_velocity - e.reference.velocity, e.mount.inertial_deflection(e.state))
        };
        for i in 0..NB {
            z[i] = deflection[i];
            z[nq + i] = rate[i];
        }
        for i in 0..NT {
            z[NB + i] = error[i];
            z[nq + NB + i] = error_rate[i];
        }
        for k in 0..NM - NT {
            z[NB + NT + k] = basis.column(k).dot(&posture);
            z[nq + NB + NT + k] = basis.column(k).dot(&e.state.qd.arm);
        }
        z
    }

    /// Runs `f` on the evaluation of the loop as seen from the evaluation's mount: the base at
    /// its deflection, moving at its deflection's rate, on the fixed mount, the reference as
    /// given (in the mount's frame). Without gravity a system turned and shifted as a whole
    /// moves the same way relative to its mount, so for a mount at rest or gliding this is
    /// the same loop in the mount's frame, and its linearisation is the one the fixed mount
    /// has at the same deflection, to rounding; linearised in `q_b` on a turned mount, the
    /// deflection's curved chart (`J_d` depending on `q_b`) would add the chart's curvature
    /// and the springs' geometric term `(dJ_d/dq_b)^T K_b d`, of the order of the deflection,
    /// and the gain would change with the mount's orientation (spatial7's tracking error by
    /// 9.6e-11 m over 3 s through the FMUs, by 5.3e-7 m over 5 s on a mount turned further,
    /// against under 5e-15 m seen from the mount). A turning mount's frame
    /// forces are left out, as the linearisation on any moving mount leaves out the mount's
    /// motion. One more evaluation of the terms at each refresh, on turned or turning mounts only.
    fn seen_from_the_mount<M: Multibody<NB, NT, NM>, R>(e: &Evaluation<M, NB, NT, NM>, f: impl FnOnce(&Evaluation<M, NB, NT, NM>) -> Result<R>) -> Result<R> {
        let state = State { q: Coordinates { base: e.deflection, arm: e.state.q.arm }, qd: Coordinates { base: e.deflection_rate, arm: e.state.qd.arm } };
        let mut data = DataOf::<M, NB, NT, NM>::new();
        e.model.compute_all_terms(&mut data, &state);
        // The measured evaluation passed the kinematic floor; J_m seen from the mount is R_m^T
        // J_m, of the same singular values, so no floor is applied again.
        let (xdd_r, arm, task_acceleration) = task_step(&data, e.local_reference, e.gains, 0.0, e.time)?;
        let fixed = M::Mount::FIXED;
        let seen = Evaluation {
            model: e.model,
            data: &data,
            state: &state,
            mount: &fixed,
            deflection: e.deflection,
            deflection_rate: e.deflection_rate,
            reference: e.local_reference,
            local_reference: e.local_reference,
            time: e.time,
            gains: e.gains,
            arm: &arm,
            xdd_r,
            task_acceleration,
        };
        f(&seen)
    }

    /// The null-space acceleration `xi = N u`, `u = u_ff - K z`, re-linearising when due.
    pub(crate) fn xi<M: Multibody<NB, NT, NM>>(&mut self, e: &Evaluation<M, NB, NT, NM>) -> Result<SVector<f64, NM>> {
        if self.update_basis(&e.arm.projector) {
            // A new basis changes the meaning of z: the held gain and P no longer apply.
            self.riccati = None;
            self.last_refresh = None;
            self.previous_refresh = None;
        }
        let basis = self.basis.unwrap_or_else(SMatrix::zeros);
        let anchor = *self.anchor.get_or_insert(e.state.q.arm);
        // Due when the clock moved by a period either way (a restored state may go back), or
        // cannot tell (a NaN time); the margin keeps `k dt` grids from missing by rounding.
        let due = self.last_refresh.map_or(true, |t| {
            let moved = (e.time - t).abs();
            moved.is_nan() || moved >= self.gains.refresh_period * (1.0 - 1e-9)
        });
        if due {
            let system = if e.mount.curves_the_chart() {
                Self::seen_from_the_mount(e, |seen| {
                    let z = self.coordinates(seen, &basis, &anchor);
                    linearize::coupled_system(seen, &basis, &self.gains, &z)
                })?
            } else {
                let z = self.coordinates(e, &basis, &anchor);
                linearize::coupled_system(e, &basis, &self.gains, &z)?
            };
            // Continue P's drift when the last two refreshes went forward in time (not after a jump or a restart).
            // A regular schedule continues it by exactly one interval: times that reach the same
            // instant by other sums (an FMU's split communication steps) give the same P.
            let extrapolation = match (self.previous_refresh, self.last_refresh) {
                (Some(t0), Some(t1)) if t1 > t0 && e.time > t1 => {
                    let ratio = (e.time - t1) / (t1 - t0);
                    if (ratio - 1.0).abs() < 1e-6 {
                        1.0
                    } else {
                        ratio
                    }
                }
                _ => 0.0,
            };
            (self.gain, self.feedforward) = solve_riccati(&mut self.riccati, &system, self.tolerance, extrapolation.min(MAX_EXTRAPOLATION), self.gains.feedforward)?;
            self.system = system;
            self.previous_refresh = self.last_refresh;
            self.last_refresh = Some(e.time);
            self.refreshes += 1;
        }
        let z = self.coordinates(e, &basis, &anchor);
        let u = self.feedforward - self.gain * z;
        let mut xi = SVector::<f64, NM>::zeros();
        for k in 0..NM - NT {
            xi += basis.column(k) * u[k];
        }
        Ok(xi)
    }

    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        out.put_bool(self.basis.is_some());
        out.put_all(self.basis.unwrap_or_else(SMatrix::zeros).as_slice());
        out.put_bool(self.anchor.is_some());
        out.put_all(self.anchor.unwrap_or_else(SVector::zeros).as_slice());
        for t in [self.last_refresh, self.previous_refresh] {
            out.put_bool(t.is_some());
            out.put(t.unwrap_or(0.0));
        }
        out.put_u64(self.refreshes);
        out.put_all(self.system.a.as_slice());
        out.put_all(self.system.b.as_slice());
        out.put_all(self.system.q.as_slice());
        out.put(self.system.r);
        out.put_all(self.system.drift.as_slice());
        out.put_all(self.gain.as_slice());
        out.put_all(self.feedforward.as_slice());
        out.put_bool(self.riccati.is_some());
        if let Some(tracker) = &self.riccati {
            with_tracker!(tracker, t => t.export_plain(out));
        }
    }

    /// Restores what [`Coupled::export_plain`] wrote, into a law made for the same arm.
    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        let mut basis = SMatrix::<f64, NM, NM>::zeros();
        let has_basis = input.take_bool()?;
        input.take_into(basis.as_mut_slice())?;
        self.basis = has_basis.then_some(basis);
        let mut anchor = SVector::<f64, NM>::zeros();
        let has_anchor = input.take_bool()?;
        input.take_into(anchor.as_mut_slice())?;
        self.anchor = has_anchor.then_some(anchor);
        for slot in [&mut self.last_refresh, &mut self.previous_refresh] {
            let known = input.take_bool()?;
            let t = input.take()?;
            *slot = known.then_some(t);
        }
        self.refreshes = input.take_u64()?;
        let mut system = CoupledSystem { dim: 2 * (NB + NM), inputs: NM - NT, ..CoupledSystem::zeros() };
        input.take_into(system.a.as_mut_slice())?;
        input.take_into(system.b.as_mut_slice())?;
        input.take_into(system.q.as_mut_slice())?;
        system.r = input.take()?;
        input.take_into(system.drift.as_mut_slice())?;
        self.system = system;
        input.take_into(self.gain.as_mut_slice())?;
        input.take_into(self.feedforward.as_mut_slice())?;
        self.riccati = if input.take_bool()? {
            Some(with_problem_size!(2 * (NB + NM), NM - NT, N, U, N2, Variant => {
                let _ = (U, N2);
                Ok::<_, Error>(Variant(CareTracker::<N>::import_plain(input)?))
            })?)
        } else {
            None
        };
        Ok(())
    }
}

/// Modified Gram-Schmidt on the first `count` columns of `m`, in place; `false` if a column's
/// remaining length falls below `floor` (the columns were not independent enough).
fn orthonormalize_columns<const NM: usize>(m: &mut SMatrix<f64, NM, NM>, count: usize, floor: f64) -> bool {
    for j in 0..count {
        for i in 0..j {
            let projection = m.column(i).dot(&m.column(j));
            let done = m.column(i).into_owned();
            m.column_mut(j).axpy(-projection, &done, 1.0);
        }
        let norm = m.column(j).norm();
        if norm.is_nan() || norm < floor {
            return false;
        }
        m.column_mut(j).unscale_mut(norm);
    }
    true
}

/// An orthonormal basis of the range of the projector `s` (of rank `rank`): Gram-Schmidt over
/// its columns, longest remaining first; zeros after the first `rank` columns.
fn null_space_basis<const NM: usize>(s: &SMatrix<f64, NM, NM>, rank: usize) -> SMatrix<f64, NM, NM> {
    let mut remaining = *s;
    let mut basis = SMatrix::<f64, NM, NM>::zeros();
    for k in 0..rank {
        let (best, _) = (0..NM).map(|c| (c, remaining.column(c).norm())).fold((0, -1.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        let v = remaining.column(best).normalize();
        basis.set_column(k, &v);
        for c in 0..NM {
            let projection = v.dot(&remaining.column(c));
            remaining.column_mut(c).axpy(-projection, &v, 1.0);
        }
    }
    basis
}
