//! The closed loop: `Simulation<M, Reference<NT>, ..>` from the one builder `scenario::closed_loop_from`,
//! as `scenario::tracking` builds it for the internal figure-eight (same centre, same reach
//! check, same configuration), so an FMU run and a native run take the same steps.
//!
//! Model Exchange: the sampled-data controller as time events at `t_start + k dt` (the
//! grid the co-simulation steps on): at each one `fmi2NewDiscreteStates` samples the
//! plant's state the master reached, recomputes the torque, holds it until the next event
//! and folds the sample into the metrics (the co-simulation's samples, so the metrics are
//! the same figures); in between the master integrates the plant's `(q, qd)` under the
//! held torque, the base force and the mount it sets. The controller's outputs (torque,
//! tip, reference, tracking error, health, metrics) are those of the last event; the
//! plant's (state, reaction, base energy, mount force, `der(..)`) follow the state.
//!
//! The start is relative to the mount and to the external reference: until the loop has
//! moved (its first step, a state set by a Model Exchange master, or a sample after the
//! start) a changed mount or reference input has the instance build the loop again from
//! the inputs as they stand ([`Running::start_follows`]), so a master that initialises the
//! loop before a station's mount output (or a reference source's output) has reached it
//! runs bitwise as one that initialises it after.

use crate::error::{Error, Result};
use crate::multibody::MountFrame;
use crate::sim::scenario::{self, LoopStart};
use crate::sim::Simulation;
use crate::state_io::PlainSource;

use super::super::signals::{flat, head, FlatState, RunMetricSignals, Signals};
use super::{continuous_state, figure_eight, judge_external_reach, put_pair, reach_check_end, split_step, Continuous, FmuModel, FmuParams, Reference, ReferenceSource, Running};
use crate::multibody::State;

#[derive(Debug, Clone)]
pub struct ClosedLoopRun<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> {
    pub sim: Simulation<M, Reference<NT>, NB, NT, NM>,
    /// The mount inputs as last taken: the plant moves the pose on with the velocity, so
    /// only a changed input is handed over (an unchanged one would pull the mount back).
    applied_mount: M::Mount,
    /// Model Exchange: the controller samples at time events only (see the module's header).
    model_exchange: bool,
    /// Model Exchange: the grid index `k` of the last sample (`t_start + k dt`); the build's
    /// sample at the start is 0.
    sampled: u64,
    /// The loop has moved from its start: an input no longer places it.
    moved: bool,
}

impl<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> ClosedLoopRun<M, NB, NT, NM> {
    pub fn start(params: &FmuParams, signals: &Signals, start_time: f64, stop_time: Option<f64>) -> Result<Self> {
        // The one builder validates the run and builds each model once (the figure-eight is
        // centred through its controller model).
        let run = params.run_of::<M, NB, NT, NM>()?;
        let config = scenario::sim_config(&run);
        let check_reach_until = match params.reference_source {
            ReferenceSource::FigureEight => Some(reach_check_end(&run, start_time, stop_time, run.dt)),
            ReferenceSource::External => {
                if !signals.reference.is_finite() {
                    return Err(Error::NonFinite { name: "external reference".into() });
                }
                None
            }
        };
        let reference = |model: &M| match params.reference_source {
            ReferenceSource::FigureEight => figure_eight(&run, model),
            ReferenceSource::External => Ok(Reference::External(signals.reference.to_point())),
        };
        let mount = M::mount_from(&signals.mount)?;
        let start = LoopStart { start_time, base_deflection: &run.initial_base_deflection, mount, check_reach_until, energy_checkpoints: &[] };
        let mut sim = scenario::closed_loop_from::<M, _, NB, NT, NM>(&run, params.law, config, reference, start)?;
        // Only a non-zero force re-evaluates the initial state, so a run without one is
        // bitwise the native run.
        let base_force = head::<NB>(&signals.base_force);
        if base_force != nalgebra::SVector::<f64, NB>::zeros() {
            sim.set_base_force(base_force)?;
            sim.refresh()?;
        }
        Ok(ClosedLoopRun { sim, applied_mount: mount, model_exchange: false, sampled: 0, moved: false })
    }

    /// The external reference, held over the step from `t`, inside the arm's reach (the
    /// controller's model, as the internal reference's proof at initialisation).
    fn judge_reference(&self, t: f64) -> Result<()> {
        judge_external_reach(self.sim.controller_model(), self.sim.trajectory(), t, self.sim.config().reach_margin)
    }

    /// The time of the grid point `k`, from the anchor (never accumulated): the points
    /// `split_step` and `Simulation::step` land on.
    fn grid_time(&self, k: u64) -> f64 {
        self.sim.start_time() + k as f64 * self.sim.config().dt
    }
}

impl<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> Running for ClosedLoopRun<M, NB, NT, NM> {
    fn time(&self) -> f64 {
        self.sim.time()
    }

    fn consume(&mut self, signals: &Signals) -> Result<()> {
        let mut reference = *self.sim.trajectory();
        if reference.take_input(&signals.reference.to_point()) {
            *self.sim.trajectory_mut() = reference;
        }
        self.sim.set_base_force(head(&signals.base_force))?;
        if signals.mount != M::mount_to(&self.applied_mount) {
            let mount = M::mount_from(&signals.mount)?;
            self.sim.set_mount(mount)?;
            self.applied_mount = mount;
        }
        Ok(())
    }

    fn publish(&mut self, signals: &mut Signals) -> Result<()> {
        // Model Exchange: the controller's outputs stay those of the last event, the plant's
        // are evaluated at the master's state under the held torque.
        let plant = if self.model_exchange { Some(*self.sim.plant_outputs()?) } else { self.sim.refresh().map(|_| None)? };
        let metrics = self.sim.metrics();
        let snap = self.sim.snapshot();
        let (reaction, base_energy, qdd) = plant.map_or((snap.reaction, snap.base_energy, *snap.qdd), |o| (o.reaction, o.base_energy, o.qdd));
        signals.state = FlatState::from_state(snap.state);
        signals.derivative = FlatState::from_state(&State { q: snap.state.qd, qd: qdd });
        signals.tip = flat(&snap.control.tip);
        signals.reference_position = flat(&snap.reference.position);
        signals.tracking_error = snap.control.tracking_error();
        signals.reaction = flat(&reaction);
        signals.base_energy = base_energy;
        signals.base_energy_integral = metrics.base_energy_integral;
        signals.run_metrics = RunMetricSignals::from_metrics(&metrics);
        signals.set_torque(&snap.control.tau);
        signals.redundancy_health = snap.control.relative_health;
        signals.mount_force = flat(&self.sim.mount_force());
        Ok(())
    }

    fn communication_step(&mut self, t: f64, h: f64) -> Result<()> {
        // On the run's own grid, so that a sweep's few long steps (to each energy
        // checkpoint) take the steps of `fbrms simulate`'s one run.
        self.judge_reference(t)?;
        let (grid_start, dt) = (self.sim.start_time(), self.sim.config().dt);
        split_step(grid_start, t, h, dt, |t_next| self.sim.advance_to(t_next))?;
        self.moved = true;
        Ok(())
    }

    fn export_plain(&self, out: &mut Vec<f64>) {
        self.sim.trajectory().export_plain(out);
        self.applied_mount.export_plain(out);
        crate::state_io::PlainSink::put_bool(out, self.model_exchange);
        crate::state_io::PlainSink::put_u64(out, self.sampled);
        crate::state_io::PlainSink::put_bool(out, self.moved);
        self.sim.export_plain(out);
    }

    fn import_plain(&mut self, input: &mut PlainSource) -> Result<()> {
        let mut reference = *self.sim.trajectory();
        reference.import_plain(input)?;
        *self.sim.trajectory_mut() = reference;
        self.applied_mount = M::Mount::import_plain(input)?;
        self.model_exchange = input.take_bool()?;
        self.sampled = input.take_u64()?;
        self.moved = input.take_bool()?;
        self.sim.import_plain(input)?;
        if !self.sim.state().is_finite() || !self.sim.time().is_finite() {
            return Err(Error::NonFinite { name: "saved simulation state".into() });
        }
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn Running> {
        Box::new(self.clone())
    }

    fn continuous(&mut self) -> Option<&mut dyn Continuous> {
        Some(self)
    }

    fn use_model_exchange(&mut self) {
        self.model_exchange = true;
    }

    /// Another mount or external reference than the loop was built on, before it moved.
    fn start_follows(&self, signals: &Signals) -> bool {
        let mut reference = *self.sim.trajectory();
        !self.moved && (signals.mount != M::mount_to(&self.applied_mount) || reference.take_input(&signals.reference.to_point()))
    }
}

/// Model Exchange: the plant's `(q, qd)` under the torque held since the last time event;
/// the events at `t_start + k dt` sample the controller.
impl<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> Continuous for ClosedLoopRun<M, NB, NT, NM> {
    fn state_count(&self) -> usize {
        2 * (NB + NM)
    }

    fn set_time(&mut self, t: f64) -> Result<()> {
        self.sim.set_plant_time(t)
    }

    fn states(&self, x: &mut [f64]) {
        let s = self.sim.state();
        put_pair(&s.q, &s.qd, x);
    }

    fn set_states(&mut self, x: &[f64]) -> Result<()> {
        self.sim.set_plant_state(continuous_state(x)?)?;
        self.moved = true;
        Ok(())
    }

    fn derivatives(&mut self, dx: &mut [f64]) -> Result<()> {
        let qdd = self.sim.plant_accelerations()?;
        put_pair(&self.sim.state().qd, &qdd, dx);
        Ok(())
    }

    /// The time event `k` is due once the master's time is within `1e-9 dt` of
    /// `t_start + k dt` (the tolerance of the co-simulation's grid); a master that went past
    /// it has the sample taken at its own time. At the time of the last sample an input
    /// changed since (the reference, the base force, the mount) re-samples there, as a
    /// co-simulation step's start does.
    fn event_update(&mut self) -> Result<Option<f64>> {
        let dt = self.sim.config().dt;
        let t = self.sim.time();
        let eps = 1e-9 * dt;
        let due = ((t - self.sim.start_time() + eps) / dt).floor();
        if due > self.sampled as f64 {
            // Bounded by the time being finite; `as` saturates.
            let k = due as u64;
            self.judge_reference(t)?;
            self.sim.sample_now()?;
            self.sampled = k;
            self.moved = true;
        } else if (t - self.grid_time(self.sampled)).abs() <= eps {
            self.sim.refresh()?;
        }
        Ok(Some(self.grid_time(self.sampled + 1)))
    }
}
