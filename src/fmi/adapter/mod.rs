//! The model adapters: the FMU's parameters as plain Rust values, and for each kind the
//! running model they build (generic over the arm size) behind one object-safe trait that
//! the generic FMI layer drives. Nothing here knows FMI.
//!
//! - [`closed_loop`]: `Simulation<NM, Reference>` (plant, controller and reference);
//! - [`controller`]: the sampled-data controller alone;
//! - [`plant`]: `Plant<NM>` alone;
//! - [`station`]: `Station` alone (no arm).

pub mod closed_loop;
pub mod controller;
pub mod model;
pub mod plant;
pub mod station;

use nalgebra::SVector;

use crate::control::Law;
use crate::error::{Error, Result};
use crate::params::{AnyRunParams, AnyStationParams, ModelKind, RunParams, SpatialStationParams, StationParams};
use crate::sim::next_grid_point;
use crate::sim::scenario::start_tip;
use crate::state_io::{PlainSink, PlainSource};
use crate::sim::trajectory::{FigureEight, TaskPoint, Trajectory};
use crate::{with_arm_links, with_spatial_model};

use super::kind::Kind;
use super::signals::Signals;

pub use model::FmuModel;

/// Where the task reference comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceSource {
    /// The scenario's figure-eight, centred on the initial tip position.
    FigureEight = 0,
    /// The inputs `x_d, y_d, vx_d, vy_d, ax_d, ay_d` (and `z_d .. az_d` for a 3-row task),
    /// held over each communication step.
    External = 1,
}

impl ReferenceSource {
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(ReferenceSource::FigureEight),
            1 => Some(ReferenceSource::External),
            _ => None,
        }
    }
}

/// The reference a closed loop or a controller follows, over `NT` task rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reference<const NT: usize> {
    FigureEight(FigureEight<NT>),
    External(TaskPoint<NT>),
}

impl<const NT: usize> Trajectory<NT> for Reference<NT> {
    #[inline]
    fn sample(&self, t: f64) -> TaskPoint<NT> {
        match self {
            Reference::FigureEight(f) => f.sample(t),
            Reference::External(p) => *p,
        }
    }

    fn settle_time(&self) -> Option<f64> {
        match self {
            Reference::FigureEight(f) => f.settle_time(),
            Reference::External(_) => Some(f64::NEG_INFINITY),
        }
    }

    fn speed_bound(&self, t0: f64, t1: f64) -> Option<f64> {
        match self {
            Reference::FigureEight(f) => f.speed_bound(t0, t1),
            Reference::External(_) => Some(0.0),
        }
    }
}

impl<const NT: usize> Reference<NT> {
    /// Takes a changed external reference; true when it changed.
    pub fn take_input(&mut self, input: &TaskPoint<NT>) -> bool {
        match self {
            Reference::External(point) if point != input => {
                *point = *input;
                true
            }
            _ => false,
        }
    }

    pub fn export_plain(&self, out: &mut impl PlainSink) {
        match self {
            Reference::FigureEight(f) => {
                out.put(0.0);
                out.put_all(f.center.as_slice());
                out.put_all(&[f.params.amplitude_x, f.params.amplitude_y, f.params.period]);
            }
            Reference::External(p) => {
                out.put(1.0);
                for v in [&p.position, &p.velocity, &p.acceleration] {
                    out.put_all(v.as_slice());
                }
            }
        }
    }

    /// Restores what [`Reference::export_plain`] wrote over a reference of the same source
    /// (the figure's tilt, a parameter, is the current one's).
    pub fn import_plain(&mut self, input: &mut PlainSource) -> Result<()> {
        let corrupt = |reason: &str| Error::InvalidParameter { name: "saved reference".into(), reason: reason.into() };
        let tag = input.take()?;
        let restored = if tag == 0.0 {
            let mut center = [0.0; NT];
            input.take_into(&mut center)?;
            let mut n = [0.0; 3];
            input.take_into(&mut n)?;
            let tilt = match self {
                Reference::FigureEight(f) => f.params.tilt,
                Reference::External(_) => 0.0,
            };
            let params = crate::params::FigureEightParams { amplitude_x: n[0], amplitude_y: n[1], period: n[2], tilt };
            Reference::FigureEight(FigureEight::new(SVector::from(center), params)?)
        } else if tag == 1.0 {
            let mut n = [[0.0; NT]; 3];
            for v in n.iter_mut() {
                input.take_into(v)?;
            }
            let point = TaskPoint { position: SVector::from(n[0]), velocity: SVector::from(n[1]), acceleration: SVector::from(n[2]) };
            if !point.is_finite() {
                return Err(corrupt("the external reference is not finite"));
            }
            Reference::External(point)
        } else {
            return Err(corrupt(&format!("unknown reference kind {tag}")));
        };
        if std::mem::discriminant(&restored) != std::mem::discriminant(self) {
            return Err(corrupt("its kind contradicts the saved reference_source"));
        }
        *self = restored;
        Ok(())
    }
}


/// Every parameter of every kind. The run's `duration` is unused (the master sets the time span).
#[derive(Debug, Clone, PartialEq)]
pub struct FmuParams {
    /// The run's parameters (planar or spatial), without its `station` section (taken into `station`).
    pub run: AnyRunParams,
    pub law: Law,
    pub reference_source: ReferenceSource,
    /// The station module (the station kind's parameters), of the run's dimension.
    pub station: AnyStationParams,
}

impl FmuParams {
    /// The FMU's parameters for a run's: LQR (NONE for an arm without redundancy), the
    /// internal figure-eight, the run's station or the default module.
    pub fn from_run(run: impl Into<AnyRunParams>) -> Self {
        let mut run = run.into();
        let law = if run.arm_joints() > run.task_rows() { Law::Lqr } else { Law::None };
        let station = run.take_station().unwrap_or(match run.model() {
            ModelKind::Planar => AnyStationParams::Planar(StationParams::default()),
            ModelKind::Spatial => AnyStationParams::Spatial(SpatialStationParams::default()),
        });
        FmuParams { run, law, reference_source: ReferenceSource::FigureEight, station }
    }

    /// The arm's joints (links of a planar arm).
    pub fn links(&self) -> usize {
        self.run.arm_joints()
    }

    pub fn model(&self) -> ModelKind {
        self.run.model()
    }

    /// The run parameters a model is built from: validated with the station's, with a
    /// duration RunParams accepts (the FMU's span is the master's business).
    pub fn validated_run(&self) -> Result<AnyRunParams> {
        let run = self.spanned_run();
        run.validate()?;
        self.station.validate()?;
        Ok(run)
    }

    /// The run parameters with a duration RunParams accepts, not validated.
    fn spanned_run(&self) -> AnyRunParams {
        let mut run = self.run.clone();
        let (dt, period) = (run.dt(), run.trajectory().period);
        run.set_duration(dt.max(period));
        run
    }

    /// [`FmuParams::validated_run_of`] for a builder that validates the run itself
    /// ([`crate::sim::scenario::closed_loop_from`]): only the station's are validated here.
    pub fn run_of<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(&self) -> Result<RunParams<M::Params>> {
        let run = self.spanned_run();
        self.station.validate()?;
        M::run_params(run)
    }

    /// [`FmuParams::validated_run`] as the run parameters of model type `M`.
    pub fn validated_run_of<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(&self) -> Result<RunParams<M::Params>> {
        M::run_params(self.validated_run()?)
    }
}

impl Default for FmuParams {
    fn default() -> Self {
        FmuParams::from_run(RunParams::default())
    }
}

/// `$body` with the type `$model` and the consts `$nb`, `$nt`, `$nm` set to the model the
/// FMU's parameters describe: the one place where an FMU's model and sizes become types.
macro_rules! with_fmu_model {
    ($params:expr, $model:ident, $nb:ident, $nt:ident, $nm:ident => $body:expr) => {
        match &$params.run {
            AnyRunParams::Planar(run) => with_arm_links!(run.system.arm_links(), NM_ => {
                #[allow(dead_code)]
                type $model = crate::multibody::planar::Model<NM_>;
                const $nb: usize = 3;
                const $nt: usize = 2;
                const $nm: usize = NM_;
                $body
            }),
            AnyRunParams::Spatial(run) => with_spatial_model!(crate::params::SystemDescription::task_rows(&run.system), run.system.joints.len(), Model_ => {
                #[allow(dead_code)]
                type $model = Model_;
                const $nb: usize = 6;
                const $nt: usize = <Model_ as model::SpatialSizes>::NT;
                const $nm: usize = <Model_ as model::SpatialSizes>::NM;
                $body
            }),
        }
    };
}


/// The start values of the signals for these parameters (see [`Signals::start`]): the
/// measured state at the initial state on the fixed mount, the reference held at the
/// figure-eight's centre (the controller's idea of the tip there).
pub fn start_signals(params: &FmuParams) -> Result<Signals> {
    with_fmu_model!(params, M, NB, NT, NM => start_signals_of::<M, NB, NT, NM>(params))
}

fn start_signals_of<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(params: &FmuParams) -> Result<Signals> {
    let run = params.validated_run_of::<M, NB, NT, NM>()?;
    let controller_model = M::from_params(run.controller_system.as_ref().unwrap_or(&run.system))?;
    let initial = crate::sim::scenario::initial_state::<_, M::Mount, NB, NM>(&run, &run.initial_base_deflection, &<M::Mount as crate::multibody::MountFrame<NB>>::FIXED)?;
    Ok(Signals::start(super::signals::FlatState::from_state(&initial), start_tip(&run, &controller_model)?))
}

/// The end of the span over which the internal figure-eight must be reachable: its period
/// (it holds still afterwards, so that covers any run), or the stop time when earlier (the
/// FMU refuses to step past it), at least one step.
/// An external reference is an input: its reach is judged at each sample
/// ([`check_point_reach`], a run failure), an internal one's proven at initialisation.
pub fn judge_external_reach<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, reference: &Reference<NT>, t: f64, margin: f64) -> Result<()> {
    match reference {
        Reference::External(point) => crate::sim::reach::check_point_reach(model, &point.position, t, margin),
        Reference::FigureEight(_) => Ok(()),
    }
}

pub fn reach_check_end<S: crate::params::SystemDescription>(run: &RunParams<S>, start_time: f64, stop_time: Option<f64>, dt: f64) -> f64 {
    let end = stop_time.map_or(run.trajectory.period, |stop| stop.min(run.trajectory.period));
    end.max(start_time + dt)
}

/// The internal figure-eight: centred on the tip at the initial arm angles as `model` (the
/// controller's) sees it, in the mount's frame.
pub fn figure_eight<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(run: &RunParams<M::Params>, model: &M) -> Result<Reference<NT>> {
    Ok(Reference::FigureEight(FigureEight::new(start_tip(run, model)?, run.trajectory)?))
}

/// A kind's model while it runs, whatever the arm size: what the generic FMI layer needs.
pub trait Running: Send {
    /// The model's time: the end of the last communication step.
    fn time(&self) -> f64;
    /// Takes the current inputs (re-evaluated lazily when they changed).
    fn consume(&mut self, signals: &Signals) -> Result<()>;
    /// Writes the outputs at the current time into `signals`.
    fn publish(&mut self, signals: &mut Signals) -> Result<()>;
    /// One communication step from `t` (the model's time) to `t + h`.
    fn communication_step(&mut self, t: f64, h: f64) -> Result<()>;
    /// Everything that evolves, as plain numbers (see [`crate::state_io`]).
    fn export_plain(&self, out: &mut Vec<f64>);
    /// Restores what `export_plain` wrote into a model built from the same parameters and inputs.
    fn import_plain(&mut self, input: &mut PlainSource) -> Result<()>;
    /// Why the outputs at the end of initialisation are not those of the inputs as they
    /// stood (a measured state the controller could not judge yet), for the log.
    fn initialisation_note(&self) -> Option<&str> {
        None
    }
    fn clone_box(&self) -> Box<dyn Running>;
    /// The model as an ODE for Model Exchange, for the kinds that provide it (the plant,
    /// the closed loop).
    fn continuous(&mut self) -> Option<&mut dyn Continuous> {
        None
    }
    /// Called once on a model built for a Model Exchange instance, before any other call:
    /// a kind whose outputs differ between the interfaces (the closed loop's controller
    /// samples only at its time events) switches here.
    fn use_model_exchange(&mut self) {}
    /// Whether the model has not moved from its start (no step, no state set by a Model
    /// Exchange master, no sample after the start) and `signals` change an input its start
    /// is placed on (the mount, an external reference): the instance then builds it again
    /// from them, so a master may set those inputs after initialisation and before the
    /// first step, in any order, and run as if it had set them before.
    fn start_follows(&self, _signals: &Signals) -> bool {
        false
    }
}

/// Writes `(a.base, a.arm, b.base, b.arm)` into `out` (`2 (NB + NM)` entries): a state
/// `(q, qd)` or its derivative `(qd, qdd)` in the continuous states' order.
pub(super) fn put_pair<const NB: usize, const NM: usize>(a: &crate::multibody::Coordinates<NB, NM>, b: &crate::multibody::Coordinates<NB, NM>, out: &mut [f64]) {
    let n = NB + NM;
    out[..NB].copy_from_slice(a.base.as_slice());
    out[NB..n].copy_from_slice(a.arm.as_slice());
    out[n..n + NB].copy_from_slice(b.base.as_slice());
    out[n + NB..2 * n].copy_from_slice(b.arm.as_slice());
}

/// The state `(q, qd)` (or a direction of it) from the first `2 (NB + NM)` entries of `x`,
/// in the continuous states' order.
pub(super) fn pair_state<const NB: usize, const NM: usize>(x: &[f64]) -> crate::multibody::State<NB, NM> {
    let n = NB + NM;
    let coordinates = |v: &[f64]| crate::multibody::Coordinates { base: SVector::from_column_slice(&v[..NB]), arm: SVector::from_column_slice(&v[NB..n]) };
    crate::multibody::State { q: coordinates(&x[..n]), qd: coordinates(&x[n..2 * n]) }
}

/// The master's continuous states as `(q, qd)`, refused unless there are exactly `2 (NB + NM)`.
pub(super) fn continuous_state<const NB: usize, const NM: usize>(x: &[f64]) -> Result<crate::multibody::State<NB, NM>> {
    let n = NB + NM;
    if x.len() != 2 * n {
        return Err(Error::InvalidParameter { name: "continuous states".into(), reason: format!("{} values for {} states", x.len(), 2 * n) });
    }
    Ok(pair_state(x))
}

/// A running model as the ODE `x' = f(x, u)` a Model Exchange master integrates: the
/// continuous states, their derivatives from the model's dynamics, no integrator of its own.
/// The order of the states is the table's (`rows::state_derivatives`): `q_b, q_m, qd_b, qd_m`.
/// Callers pass slices of exactly [`Continuous::state_count`] entries. Nothing here
/// allocates unless it fails.
pub trait Continuous {
    fn state_count(&self) -> usize;
    /// The master's time (the dynamics are autonomous: the inputs are held by the master).
    fn set_time(&mut self, t: f64) -> Result<()>;
    fn states(&self, x: &mut [f64]);
    fn set_states(&mut self, x: &[f64]) -> Result<()>;
    /// `dx/dt` at the current time, state and inputs; an error rather than a non-finite value.
    fn derivatives(&mut self, dx: &mut [f64]) -> Result<()>;
    /// `fmi2NewDiscreteStates` at the current time: updates the discrete states that are
    /// due (a time event reached) and returns the next time event, if any. A model without
    /// events (the plant) has none.
    fn event_update(&mut self) -> Result<Option<f64>> {
        Ok(None)
    }

    /// The exact directional derivative of `dx/dt` at the current time, state and inputs
    /// along the state direction `dx` and the inputs' direction `du` (the input fields of a
    /// [`Signals`] record; the others are not read), into `ddx`; an error rather than a
    /// non-finite value. Refused unless the model provides it.
    fn directional_derivatives(&mut self, _dx: &[f64], _du: &Signals, _ddx: &mut [f64]) -> Result<()> {
        Err(Error::InvalidParameter { name: "directional derivative".into(), reason: "not provided by this model".into() })
    }
}

impl Clone for Box<dyn Running> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// Builds the running model of `kind` at `start_time`: the one place where the run-time
/// arm size becomes a type. `stop_time` (when the master defined it) bounds what the run can
/// reach, and so the span over which the internal reference is checked to be reachable.
pub fn start(kind: Kind, params: &FmuParams, signals: &Signals, start_time: f64, stop_time: Option<f64>) -> Result<Box<dyn Running>> {
    if !start_time.is_finite() {
        return Err(Error::NonFinite { name: "start time".into() });
    }
    with_fmu_model!(params, M, NB, NT, NM => match kind {
        Kind::ClosedLoop => closed_loop::ClosedLoopRun::<M, NB, NT, NM>::start(params, signals, start_time, stop_time).map(|r| Box::new(r) as Box<dyn Running>),
        Kind::Controller => controller::ControllerRun::<M, NB, NT, NM>::start(params, signals, start_time, stop_time).map(|r| Box::new(r) as Box<dyn Running>),
        Kind::Plant => plant::PlantRun::<M, NB, NT, NM>::start(params, signals, start_time).map(|r| Box::new(r) as Box<dyn Running>),
        // Knows no arm: the same model for every arm size.
        Kind::Station => station::StationRun::start(params, signals, start_time).map(|r| Box::new(r) as Box<dyn Running>),
    })
}

/// Steps from `t` to `t + h` along the grid `grid_start + k dt` (the grid points strictly
/// inside the step, then `t + h` exactly); `advance_to` takes one step to the time it is
/// given. With the grid anchored at the run's start, a run split into communication steps
/// that end on grid points takes exactly the steps of one run to the end
/// ([`crate::Simulation::run_until`]'s); anchored at `t`, the step is cut into `dt` pieces
/// from its own start.
pub fn split_step(grid_start: f64, t: f64, h: f64, dt: f64, mut advance_to: impl FnMut(f64) -> Result<()>) -> Result<()> {
    let end = t + h;
    let eps = 1e-9 * dt;
    let mut t_next = next_grid_point(grid_start, t, dt);
    while t_next < end - eps {
        advance_to(t_next)?;
        t_next = next_grid_point(grid_start, t_next, dt);
    }
    advance_to(end)
}

/// True for the failures that mean the run itself can go no further (the master should stop),
/// as opposed to a misuse of the interface.
pub fn is_run_failure(e: &Error) -> bool {
    matches!(
        e,
        Error::Diverged { .. }
            | Error::RedundancySingular { .. }
            | Error::KinematicSingularity { .. }
            | Error::NotPositiveDefinite { .. }
            | Error::Riccati { .. }
            // An external reference sampled out of reach (see `check_point_reach`); the
            // internal one's reach is proven at initialisation, before any run.
            | Error::Unreachable { .. }
    )
}
