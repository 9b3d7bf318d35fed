//! The closed loop: a [`Plant`] (fixed-step RK4, inputs held over each step) under a
//! [`Controller`] that samples it at every step, the reference it tracks, a workspace check
//! before the run, and the scenario's metrics.
//!
//! Every state the simulation reaches is evaluated once, eagerly: the control at that
//! state and the plant's acceleration under it (which is also RK4's first stage of the
//! next step), so outputs, recording and metrics cost no extra dynamics evaluation; when
//! the controller uses the plant's own model, the plant reuses the `H` and `C` it computed.
//! A step is transactional: when it fails, the simulation stays at the last good state.

use nalgebra::SVector;

use crate::control::{ControlOutput, Controller, ControllerConfig, Law};
use crate::error::{check_all_finite, g, Error, Result};
use crate::multibody::{Coordinates, DataOf, MountFrame, Multibody, State};
use crate::params::GainParams;
use crate::sim::joint_limits::{JointLimitFigures, JointLimitMonitor};
use crate::sim::metrics::{MetricsAccumulator, RunMetrics, Sample};
use crate::sim::plant::Plant;
pub use crate::sim::reach::check_reach;
use crate::sim::trajectory::{TaskPoint, Trajectory};

pub use crate::sim::plant::DivergenceLimits;

/// How a simulation runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Integration step, s.
    pub dt: f64,
    pub limits: DivergenceLimits,
    pub controller: ControllerConfig,
    /// Fraction of the arm's reach kept free when checking a trajectory.
    pub reach_margin: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig { dt: 1e-3, limits: DivergenceLimits::default(), controller: ControllerConfig::default(), reach_margin: 0.01 }
    }
}

/// The controller's own model of the system, when it differs from the plant's (model
/// mismatch): the controller then fills its own workspace.
#[derive(Debug, Clone)]
struct ControllerModel<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> {
    model: M,
    data: DataOf<M, NB, NT, NM>,
}

/// Everything [`Simulation::build`] needs. The plant's model is the truth; the controller
/// uses `controller_model` when given, else the plant's.
#[derive(Debug, Clone)]
pub struct LoopParts<'a, M: Multibody<NB, NT, NM>, T: Trajectory<NT>, const NB: usize, const NT: usize, const NM: usize> {
    pub plant_model: M,
    pub controller_model: Option<M>,
    pub law: Law,
    pub gains: &'a GainParams,
    pub trajectory: T,
    pub initial: State<NB, NM>,
    pub start_time: f64,
    pub mount: M::Mount,
    pub config: SimConfig,
    pub energy_checkpoints: &'a [f64],
}

/// The closed loop: a [`Plant`], a [`Controller`] sampling it at every step and holding
/// its torque over the step, and the reference the controller tracks (in the mount's
/// frame). The torque is computed from the state at the start of each step.
#[derive(Debug, Clone)]
pub struct Simulation<M: Multibody<NB, NT, NM>, T: Trajectory<NT>, const NB: usize, const NT: usize, const NM: usize> {
    plant: Plant<M, NB, NT, NM>,
    controller: Controller<NB, NT, NM>,
    controller_model: Option<Box<ControllerModel<M, NB, NT, NM>>>,
    trajectory: T,
    config: SimConfig,
    start_time: f64,
    steps: u64,
    /// Evaluation at the current state: control and reference (the plant keeps the rest).
    control: ControlOutput<NB, NT, NM>,
    reference: TaskPoint<NT>,
    /// Inputs changed since the current state was evaluated.
    stale: bool,
    metrics: MetricsAccumulator<NM>,
    /// The plant's arm against its stated limits, when it states any.
    joint_limits: Option<JointLimitMonitor<NM>>,
}

/// The planar system's closed loop (arm of `NM` links) following `T`.
pub type PlanarSimulation<const NM: usize, T> = Simulation<crate::multibody::planar::Model<NM>, T, 3, 2, NM>;

/// Everything the simulation knows at its current time.
#[derive(Debug, Clone, Copy)]
pub struct Snapshot<'a, Mt, const NB: usize, const NT: usize, const NM: usize> {
    pub time: f64,
    pub state: &'a State<NB, NM>,
    pub control: &'a ControlOutput<NB, NT, NM>,
    /// The reference as the trajectory gives it (mount frame); `control.reference` is the
    /// same point in the inertial frame.
    pub reference: &'a TaskPoint<NT>,
    pub qdd: &'a Coordinates<NB, NM>,
    /// Actual base reaction of the arm `F_ext = H_bm qdd_m + C_b` (eq 7).
    pub reaction: SVector<f64, NB>,
    pub base_force: &'a SVector<f64, NB>,
    pub mount: &'a Mt,
    /// The plant's base energy relative to the mount, J.
    pub base_energy: f64,
}

impl<M: Multibody<NB, NT, NM>, T: Trajectory<NT>, const NB: usize, const NT: usize, const NM: usize> Simulation<M, T, NB, NT, NM> {
    /// Builds the loop at `start_time` on the fixed mount, the controller using the plant's
    /// model. Does not check reach (see [`check_reach`] and [`Simulation::checked`]); fails
    /// if the initial state cannot be controlled.
    #[allow(clippy::too_many_arguments)]
    pub fn new(model: M, law: Law, gains: &GainParams, trajectory: T, initial: State<NB, NM>, start_time: f64, config: SimConfig, energy_checkpoints: &[f64]) -> Result<Self> {
        Self::build(LoopParts { plant_model: model, controller_model: None, law, gains, trajectory, initial, start_time, mount: M::Mount::FIXED, config, energy_checkpoints })
    }

    /// Builds the loop from its parts. Does not check reach.
    pub fn build(parts: LoopParts<'_, M, T, NB, NT, NM>) -> Result<Self> {
        let LoopParts { plant_model, controller_model, law, gains, trajectory, initial, start_time, mount, config, energy_checkpoints } = parts;
        if !initial.is_finite() {
            return Err(Error::NonFinite { name: "initial state".into() });
        }
        if !(config.dt > 0.0 && config.dt.is_finite()) {
            return Err(Error::InvalidParameter { name: "dt".into(), reason: format!("must be positive and finite, got {}", g(config.dt)) });
        }
        let controller = Controller::new(controller_model.as_ref().unwrap_or(&plant_model), law, gains, config.controller)?;
        let joint_limits = plant_model.joint_limits().map(JointLimitMonitor::new);
        let mut plant = Plant::new(plant_model, initial, start_time, config.limits)?;
        plant.set_mount(mount)?;
        let mut sim = Simulation {
            plant,
            controller,
            controller_model: controller_model.map(|model| Box::new(ControllerModel { model, data: DataOf::<M, NB, NT, NM>::new() })),
            trajectory,
            config,
            start_time,
            steps: 0,
            control: ControlOutput::zeros(),
            reference: TaskPoint::at_rest(SVector::zeros()),
            stale: true,
            metrics: MetricsAccumulator::new(energy_checkpoints, config.dt),
            joint_limits,
        };
        sim.evaluate_and_commit(initial, start_time)?;
        sim.metrics.record(sim.sample());
        sim.observe_joint_limits();
        Ok(sim)
    }

    /// Like [`Simulation::new`], after checking that the trajectory stays reachable up to `end_time`.
    #[allow(clippy::too_many_arguments)]
    pub fn checked(model: M, law: Law, gains: &GainParams, trajectory: T, initial: State<NB, NM>, start_time: f64, end_time: f64, config: SimConfig, energy_checkpoints: &[f64]) -> Result<Self> {
        check_reach(&model, &trajectory, start_time, end_time, config.dt, config.reach_margin)?;
        Self::new(model, law, gains, trajectory, initial, start_time, config, energy_checkpoints)
    }

    /// Evaluates the controller at `next` (time `time`), then the plant under its torque, and
    /// takes both; on an error nothing changes.
    fn evaluate_and_commit(&mut self, next: State<NB, NM>, time: f64) -> Result<()> {
        let reference = self.trajectory.sample(time);
        if !reference.is_finite() {
            return Err(Error::NonFinite { name: format!("reference at t = {}", g(time)) });
        }
        let mount = self.plant.mount_at(time);
        let control = match self.controller_model.as_deref_mut() {
            Some(own) => *self.controller.compute_on(&own.model, &mut own.data, &next, &mount, &reference, time)?,
            None => {
                // The controller fills the plant's workspace with H and C at `next`, which the
                // plant's accelerations then reuse.
                let (model, data) = self.plant.model_and_workspace();
                *self.controller.compute_on(model, data, &next, &mount, &reference, time)?
            }
        };
        self.plant.commit_evaluated(next, time, control.tau, self.controller_model.is_none())?;
        self.control = control;
        self.reference = reference;
        self.stale = false;
        Ok(())
    }

    fn sample(&self) -> Sample<NM> {
        let outputs = self.plant.last_outputs();
        let (deflection, _) = self.plant.inputs().mount.deflection(self.plant.state());
        let (base_translation, base_rotation) = M::deflection_size(&deflection);
        Sample {
            time: self.plant.time(),
            tracking_error: self.control.tracking_error(),
            base_translation,
            base_rotation,
            base_energy: outputs.base_energy,
            tau: self.control.tau,
        }
    }

    /// The new state's angles and rates against the arm's limits (the torque is the metrics').
    fn observe_joint_limits(&mut self) {
        if let Some(monitor) = self.joint_limits.as_mut() {
            let state = self.plant.state();
            monitor.observe(self.plant.time(), &state.q.arm, &state.qd.arm);
        }
    }

    /// Re-evaluates the current state after an input changed (reference, base force or mount).
    pub fn refresh(&mut self) -> Result<()> {
        if self.stale {
            let (state, time) = (*self.plant.state(), self.plant.time());
            self.evaluate_and_commit(state, time)?;
            self.metrics.amend(self.sample());
        }
        Ok(())
    }

    /// One RK4 step to `t_next` (any `t_next > time`), the torque held from the current state.
    pub fn advance_to(&mut self, t_next: f64) -> Result<()> {
        let h = t_next - self.plant.time();
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::InvalidParameter { name: "t_next".into(), reason: format!("must be after the current time {}, got {t_next}", self.plant.time()) });
        }
        self.refresh()?;
        let next = self.plant.integrate(h)?;
        self.evaluate_and_commit(next, t_next)?;
        self.steps += 1;
        self.metrics.record(self.sample());
        self.observe_joint_limits();
        Ok(())
    }

    /// Model Exchange: takes `state` as the plant's current one, set by a master that
    /// integrates the plant between the controller's samples; the torque stays held (the
    /// controller samples only at [`Simulation::sample_now`]).
    pub fn set_plant_state(&mut self, state: State<NB, NM>) -> Result<()> {
        self.plant.set_state(state)
    }

    /// Model Exchange: the master's time (moves nothing: the mount is the master's input).
    pub fn set_plant_time(&mut self, time: f64) -> Result<()> {
        self.plant.set_time(time)
    }

    /// Model Exchange: the plant's accelerations at its current state under the held torque
    /// and the current base force and mount ([`Plant::accelerations`]).
    pub fn plant_accelerations(&mut self) -> Result<Coordinates<NB, NM>> {
        self.plant.accelerations()
    }

    /// Model Exchange: the plant's outputs at its current state under the held torque.
    pub fn plant_outputs(&mut self) -> Result<&crate::sim::plant::PlantOutputs<NB, NT, NM>> {
        self.plant.outputs()
    }

    /// Model Exchange: the controller's sample at the current time and state (a time event):
    /// what [`Simulation::advance_to`] does at the state its step reached, the state here
    /// being the master's. The torque is recomputed and held, the sample enters the metrics.
    /// On an error nothing changes.
    pub fn sample_now(&mut self) -> Result<()> {
        let (state, time) = (*self.plant.state(), self.plant.time());
        self.evaluate_and_commit(state, time)?;
        self.steps += 1;
        self.metrics.record(self.sample());
        self.observe_joint_limits();
        Ok(())
    }

    /// The first point of the grid `start + k dt` after the current time. A run that landed
    /// between grid points (see [`Simulation::run_until`]) goes back onto the grid with a
    /// shorter step: no step is ever longer than `dt`.
    fn next_grid_time(&self) -> f64 {
        next_grid_point(self.start_time, self.plant.time(), self.config.dt)
    }

    /// One step to the next point of the grid `start + k dt`; times are never accumulated.
    pub fn step(&mut self) -> Result<()> {
        let t_next = self.next_grid_time();
        self.advance_to(t_next)
    }

    /// Steps along the grid until `end_time` (the last step shortened to land on it exactly),
    /// calling `observe` after every step.
    /// The run's work is bounded before it starts: more than [`crate::limits::MAX_STEPS`]
    /// steps are refused with [`Error::LimitExceeded`].
    pub fn run_until(&mut self, end_time: f64, mut observe: impl FnMut(&Self)) -> Result<()> {
        crate::limits::check_steps("run_until", (end_time - self.plant.time()).max(0.0), self.config.dt)?;
        let eps = 1e-9 * self.config.dt;
        while self.plant.time() < end_time - eps {
            let t_next = self.next_grid_time();
            if t_next > end_time + eps {
                self.advance_to(end_time)?;
            } else {
                self.advance_to(t_next)?;
            }
            observe(self);
        }
        Ok(())
    }

    pub fn time(&self) -> f64 {
        self.plant.time()
    }

    /// Where the run started: the anchor of its step grid `start + k dt`.
    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn state(&self) -> &State<NB, NM> {
        self.plant.state()
    }

    /// The plant's model (the truth).
    pub fn model(&self) -> &M {
        self.plant.model()
    }

    /// The controller's model: its own when it was given one, else the plant's.
    pub fn controller_model(&self) -> &M {
        self.controller_model.as_ref().map_or(self.plant.model(), |own| &own.model)
    }

    pub fn plant(&self) -> &Plant<M, NB, NT, NM> {
        &self.plant
    }

    pub fn controller(&self) -> &Controller<NB, NT, NM> {
        &self.controller
    }

    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    pub fn trajectory(&self) -> &T {
        &self.trajectory
    }

    /// Changes the reference (e.g. an external input); the current state is re-evaluated
    /// before the next step or read.
    pub fn trajectory_mut(&mut self) -> &mut T {
        self.stale = true;
        &mut self.trajectory
    }

    /// External generalized force on the base (planar: `(F_x, F_y, M_z)` on the base root),
    /// held until changed.
    pub fn set_base_force(&mut self, force: SVector<f64, NB>) -> Result<()> {
        check_all_finite("base force", force.as_slice())?;
        if force != self.plant.inputs().base_force {
            self.plant.set_base_force(force)?;
            self.stale = true;
        }
        Ok(())
    }

    pub fn base_force(&self) -> &SVector<f64, NB> {
        &self.plant.inputs().base_force
    }

    /// The mount's pose and velocity, held until changed; both the plant and the controller
    /// (which measures it) see it.
    pub fn set_mount(&mut self, mount: M::Mount) -> Result<()> {
        if mount != self.plant.inputs().mount {
            self.plant.set_mount(mount)?;
            self.stale = true;
        }
        Ok(())
    }

    pub fn mount(&self) -> &M::Mount {
        &self.plant.inputs().mount
    }

    /// What the springs and dampers put on the mount at the current state (planar: `(F_x, F_y, M_z)`;
    /// spatial: force and moment about the mount's origin, both in inertial axes).
    pub fn mount_force(&self) -> SVector<f64, NB> {
        self.plant.mount_force()
    }

    /// The current state with its evaluation. Call [`Simulation::refresh`] first after changing an input.
    pub fn snapshot(&self) -> Snapshot<'_, M::Mount, NB, NT, NM> {
        let outputs = self.plant.last_outputs();
        Snapshot {
            time: self.plant.time(),
            state: self.plant.state(),
            control: &self.control,
            reference: &self.reference,
            qdd: &outputs.qdd,
            reaction: outputs.reaction,
            base_force: &self.plant.inputs().base_force,
            mount: &self.plant.inputs().mount,
            base_energy: outputs.base_energy,
        }
    }

    /// Metrics over every state reached so far, the current one included.
    pub fn metrics(&self) -> RunMetrics<NM> {
        self.metrics.metrics()
    }

    /// Per joint, what the run reached against the arm's stated limits (peak torque, angles,
    /// peak rate) over every state so far, the current one included; `None` for an arm that
    /// states no limits.
    pub fn joint_limits(&self) -> Option<[JointLimitFigures; NM]> {
        self.joint_limits.as_ref().map(|monitor| monitor.figures(&self.metrics.metrics().peak_torque))
    }

    /// Running `integral E_b dt` up to the current time, J s.
    pub fn base_energy_integral(&self) -> f64 {
        self.metrics.metrics().base_energy_integral
    }
}


/// The first point of the grid `grid_start + k dt` after `time` (a point within `1e-9 dt` of
/// `time` counts as reached). Times are computed from the anchor, never accumulated: the
/// simulation and the FMU's communication steps (`fmi::adapter::split_step`) step on the
/// same points.
pub(crate) fn next_grid_point(grid_start: f64, time: f64, dt: f64) -> f64 {
    let eps = 1e-9 * dt;
    let k = ((time - grid_start) / dt).floor() + 1.0;
    let t = grid_start + k * dt;
    if t <= time + eps {
        grid_start + (k + 1.0) * dt
    } else {
        t
    }
}

/// Plain-number export/import of everything that evolves during a run (state, time, step
/// count, inputs, the current evaluation, the controller's memory and the metrics), so a
/// saved run continues bitwise. The model, law, gains, config and trajectory are not
/// included: restore into a simulation built from the same parameters, trajectory set first.
impl<M: Multibody<NB, NT, NM>, T: Trajectory<NT>, const NB: usize, const NT: usize, const NM: usize> Simulation<M, T, NB, NT, NM> {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        self.plant.export_plain(out);
        out.put(self.start_time);
        out.put_u64(self.steps);
        self.control.export_plain(out);
        for v in [&self.reference.position, &self.reference.velocity, &self.reference.acceleration] {
            out.put_all(v.as_slice());
        }
        out.put_bool(self.stale);
        self.controller.export_plain(out);
        self.metrics.export_plain(out);
        // Only an arm with limits has these numbers: the planar arm's saved states keep their layout.
        if let Some(monitor) = &self.joint_limits {
            monitor.export_plain(out);
        }
    }

    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        self.plant.import_plain(input)?;
        self.start_time = input.take()?;
        self.steps = input.take_u64()?;
        self.control.import_plain(input)?;
        for v in [&mut self.reference.position, &mut self.reference.velocity, &mut self.reference.acceleration] {
            input.take_into(v.as_mut_slice())?;
        }
        self.stale = input.take_bool()?;
        self.controller.import_plain(input)?;
        self.metrics.import_plain(input)?;
        if let Some(monitor) = self.joint_limits.as_mut() {
            monitor.import_plain(input)?;
        }
        Ok(())
    }
}
