//! Closed-loop simulation: fixed-step RK4 with the control torque held over each step,
//! divergence detection, a workspace check before the run, and the scenario's metrics.
//!
//! Every state the simulation reaches is evaluated once, eagerly: the control at that
//! state and the plant's acceleration under it (which is also RK4's first stage of the
//! next step), so outputs, recording and metrics cost no extra dynamics evaluation.
//! A step is transactional: when it fails, the simulation stays at the last good state.

use nalgebra::{SVector, Vector2, Vector3};

use crate::control::{ControlOutput, Controller, ControllerConfig, Law};
use crate::error::{check_all_finite, g, Error, Result};
use crate::metrics::{MetricsAccumulator, RunMetrics, Sample};
use crate::model::{accelerations_from_terms, forward_dynamics, Coordinates, Data, Model, State};
use crate::params::GainParams;
pub use crate::reach::check_reach;
use crate::trajectory::{TaskPoint, Trajectory};

/// Bounds past which a run is declared diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DivergenceLimits {
    /// Largest base translation `|(x_b, y_b)|`, m.
    pub max_base_translation: f64,
    /// Largest base rotation `|th_b|`, rad.
    pub max_base_rotation: f64,
}

impl Default for DivergenceLimits {
    fn default() -> Self {
        // Four times the scenario's worst peaks (about 0.25 m and 12 mrad, LQR): past these
        // the linear springs and the small-deflection picture no longer mean anything.
        DivergenceLimits { max_base_translation: 1.0, max_base_rotation: 0.05 }
    }
}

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

/// The closed loop of one model, one law and one reference.
#[derive(Debug, Clone)]
pub struct Simulation<const NM: usize, T: Trajectory> {
    model: Model<NM>,
    data: Data<NM>,
    controller: Controller<NM>,
    trajectory: T,
    config: SimConfig,
    state: State<NM>,
    time: f64,
    start_time: f64,
    steps: u64,
    base_force: Vector3<f64>,
    /// Evaluation at the current state: control, reference, plant acceleration.
    control: ControlOutput<NM>,
    reference: TaskPoint,
    qdd: Coordinates<NM>,
    reaction: Vector3<f64>,
    /// Inputs changed since the current state was evaluated.
    stale: bool,
    metrics: MetricsAccumulator<NM>,
}

/// The evaluation of one state: control, reference, plant acceleration and base reaction.
#[derive(Debug, Clone, Copy)]
struct Evaluation<const NM: usize> {
    control: ControlOutput<NM>,
    reference: TaskPoint,
    qdd: Coordinates<NM>,
    reaction: Vector3<f64>,
}

/// Everything the simulation knows at its current time.
#[derive(Debug, Clone, Copy)]
pub struct Snapshot<'a, const NM: usize> {
    pub time: f64,
    pub state: &'a State<NM>,
    pub control: &'a ControlOutput<NM>,
    pub reference: &'a TaskPoint,
    pub qdd: &'a Coordinates<NM>,
    /// Actual base reaction of the arm `F_ext = H_bm qdd_m + C_b` (eq 7).
    pub reaction: Vector3<f64>,
    pub base_force: &'a Vector3<f64>,
}

impl<const NM: usize, T: Trajectory> Simulation<NM, T> {
    /// Builds the loop at `start_time`. Does not check reach (see [`check_reach`] and
    /// [`Simulation::checked`]); fails if the initial state cannot be controlled.
    pub fn new(model: Model<NM>, law: Law, gains: &GainParams, trajectory: T, initial: State<NM>, start_time: f64, config: SimConfig, energy_checkpoints: &[f64]) -> Result<Self> {
        if !initial.is_finite() {
            return Err(Error::NonFinite { name: "initial state".into() });
        }
        if !(config.dt > 0.0 && config.dt.is_finite()) {
            return Err(Error::InvalidParameter { name: "dt".into(), reason: format!("must be positive and finite, got {}", g(config.dt)) });
        }
        let controller = Controller::new(&model, law, gains, config.controller)?;
        let mut sim = Simulation {
            model,
            data: Data::new(),
            controller,
            trajectory,
            config,
            state: initial,
            time: start_time,
            start_time,
            steps: 0,
            base_force: Vector3::zeros(),
            control: ControlOutput::zeros(),
            reference: TaskPoint::at_rest(Vector2::zeros()),
            qdd: Coordinates::zeros(),
            reaction: Vector3::zeros(),
            stale: true,
            metrics: MetricsAccumulator::new(energy_checkpoints, config.dt),
        };
        let evaluation = sim.evaluate(&initial, start_time)?;
        sim.commit_evaluation(evaluation);
        sim.metrics.record(sim.sample());
        Ok(sim)
    }

    /// Like [`Simulation::new`], after checking that the trajectory stays reachable up to `end_time`.
    #[allow(clippy::too_many_arguments)]
    pub fn checked(model: Model<NM>, law: Law, gains: &GainParams, trajectory: T, initial: State<NM>, start_time: f64, end_time: f64, config: SimConfig, energy_checkpoints: &[f64]) -> Result<Self> {
        check_reach(&model, &trajectory, start_time, end_time, config.dt, config.reach_margin)?;
        Self::new(model, law, gains, trajectory, initial, start_time, config, energy_checkpoints)
    }

    fn evaluate(&mut self, state: &State<NM>, time: f64) -> Result<Evaluation<NM>> {
        let reference = self.trajectory.sample(time);
        if !reference.is_finite() {
            return Err(Error::NonFinite { name: format!("reference at t = {}", g(time)) });
        }
        let control = *self.controller.compute(&self.model, &mut self.data, state, &reference, time)?;
        // The controller just filled `data` with H and C at `state`.
        let qdd = accelerations_from_terms(&self.model, &self.data, state, &control.tau, &self.base_force)?;
        if !qdd.is_finite() {
            return Err(Error::Diverged { time, cause: "non-finite acceleration".into() });
        }
        // F_ext = H_bm qdd_m + C_b (eq 7).
        let reaction = self.data.h_bm * qdd.arm + self.data.c_b;
        Ok(Evaluation { control, reference, qdd, reaction })
    }

    fn commit_evaluation(&mut self, e: Evaluation<NM>) {
        self.control = e.control;
        self.reference = e.reference;
        self.qdd = e.qdd;
        self.reaction = e.reaction;
        self.stale = false;
    }

    fn sample(&self) -> Sample<NM> {
        Sample {
            time: self.time,
            tracking_error: self.control.tracking_error(),
            base_translation: self.state.q.base.xy().norm(),
            base_rotation: self.state.q.base.z.abs(),
            base_energy: self.control.base_energy,
            tau: self.control.tau,
        }
    }

    /// Re-evaluates the current state after an input changed (reference or base force).
    pub fn refresh(&mut self) -> Result<()> {
        if self.stale {
            let state = self.state;
            let evaluation = self.evaluate(&state, self.time)?;
            self.commit_evaluation(evaluation);
            self.metrics.amend(self.sample());
        }
        Ok(())
    }

    fn derivative(&mut self, s: &State<NM>, tau: &SVector<f64, NM>) -> Result<Coordinates<NM>> {
        forward_dynamics(&self.model, &mut self.data, s, tau, &self.base_force)
    }

    /// One RK4 step to `t_next` (any `t_next > time`), the torque held from the current state.
    pub fn advance_to(&mut self, t_next: f64) -> Result<()> {
        let h = t_next - self.time;
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::InvalidParameter { name: "t_next".into(), reason: format!("must be after the current time {}, got {t_next}", self.time) });
        }
        self.refresh()?;
        let x0 = self.state;
        let tau = self.control.tau;
        let stage = |k_q: &Coordinates<NM>, k_qd: &Coordinates<NM>, c: f64| State { q: x0.q.add_scaled(c, k_q), qd: x0.qd.add_scaled(c, k_qd) };
        let (k1q, k1v) = (x0.qd, self.qdd);
        let s2 = stage(&k1q, &k1v, 0.5 * h);
        let k2v = self.derivative(&s2, &tau)?;
        let s3 = stage(&s2.qd, &k2v, 0.5 * h);
        let k3v = self.derivative(&s3, &tau)?;
        let s4 = stage(&s3.qd, &k3v, h);
        let k4v = self.derivative(&s4, &tau)?;
        let w = h / 6.0;
        let next = State {
            q: x0.q.add_scaled(w, &k1q).add_scaled(2.0 * w, &s2.qd).add_scaled(2.0 * w, &s3.qd).add_scaled(w, &s4.qd),
            qd: x0.qd.add_scaled(w, &k1v).add_scaled(2.0 * w, &k2v).add_scaled(2.0 * w, &k3v).add_scaled(w, &k4v),
        };
        self.check_limits(&next, t_next)?;
        let evaluation = self.evaluate(&next, t_next)?;
        self.state = next;
        self.time = t_next;
        self.steps += 1;
        self.commit_evaluation(evaluation);
        self.metrics.record(self.sample());
        Ok(())
    }

    fn check_limits(&self, s: &State<NM>, time: f64) -> Result<()> {
        if !s.is_finite() {
            return Err(Error::Diverged { time, cause: "non-finite state".into() });
        }
        let translation = s.q.base.xy().norm();
        if translation > self.config.limits.max_base_translation {
            return Err(Error::Diverged { time, cause: format!("base translation {} m exceeds the bound {} m", g(translation), g(self.config.limits.max_base_translation)) });
        }
        let rotation = s.q.base.z.abs();
        if rotation > self.config.limits.max_base_rotation {
            return Err(Error::Diverged { time, cause: format!("base rotation {} rad exceeds the bound {} rad", g(rotation), g(self.config.limits.max_base_rotation)) });
        }
        Ok(())
    }

    /// One step of the configured `dt`; times are `start + k dt`, never accumulated.
    pub fn step(&mut self) -> Result<()> {
        let t_next = self.start_time + (self.steps + 1) as f64 * self.config.dt;
        self.advance_to(t_next)
    }

    /// Steps until `end_time` (the last step shortened to land on it exactly), calling
    /// `observe` after every step.
    pub fn run_until(&mut self, end_time: f64, mut observe: impl FnMut(&Self)) -> Result<()> {
        let eps = 1e-9 * self.config.dt;
        while self.time < end_time - eps {
            let t_next = self.start_time + (self.steps + 1) as f64 * self.config.dt;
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
        self.time
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn state(&self) -> &State<NM> {
        &self.state
    }

    pub fn model(&self) -> &Model<NM> {
        &self.model
    }

    pub fn controller(&self) -> &Controller<NM> {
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

    /// External force/torque `(F_x, F_y, M_z)` on the base root, held until changed.
    pub fn set_base_force(&mut self, force: Vector3<f64>) -> Result<()> {
        check_all_finite("base force", force.as_slice())?;
        self.base_force = force;
        self.stale = true;
        Ok(())
    }

    pub fn base_force(&self) -> &Vector3<f64> {
        &self.base_force
    }

    /// The current state with its evaluation. Call [`Simulation::refresh`] first after changing an input.
    pub fn snapshot(&self) -> Snapshot<'_, NM> {
        Snapshot {
            time: self.time,
            state: &self.state,
            control: &self.control,
            reference: &self.reference,
            qdd: &self.qdd,
            reaction: self.reaction,
            base_force: &self.base_force,
        }
    }

    /// Metrics over every state reached so far, the current one included.
    pub fn metrics(&self) -> RunMetrics<NM> {
        self.metrics.metrics()
    }

    /// Running `integral E_b dt` up to the current time, J s.
    pub fn base_energy_integral(&self) -> f64 {
        self.metrics.metrics().base_energy_integral
    }
}


/// Plain-number export/import of everything that evolves during a run (state, time, step
/// count, inputs, the current evaluation, the controller's memory and the metrics), so a
/// saved run continues bitwise. The model, law, gains, config and trajectory are not
/// included: restore into a simulation built from the same parameters, trajectory set first.
impl<const NM: usize, T: Trajectory> Simulation<NM, T> {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        for c in [&self.state.q, &self.state.qd, &self.qdd] {
            out.put_all(c.base.as_slice());
            out.put_all(c.arm.as_slice());
        }
        out.put(self.time);
        out.put(self.start_time);
        out.put_u64(self.steps);
        out.put_all(self.base_force.as_slice());
        self.control.export_plain(out);
        for v in [&self.reference.position, &self.reference.velocity, &self.reference.acceleration] {
            out.put_all(v.as_slice());
        }
        out.put_all(self.reaction.as_slice());
        out.put_bool(self.stale);
        self.controller.export_plain(out);
        self.metrics.export_plain(out);
    }

    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        for c in [&mut self.state.q, &mut self.state.qd, &mut self.qdd] {
            input.take_into(c.base.as_mut_slice())?;
            input.take_into(c.arm.as_mut_slice())?;
        }
        self.time = input.take()?;
        self.start_time = input.take()?;
        self.steps = input.take_u64()?;
        input.take_into(self.base_force.as_mut_slice())?;
        self.control.import_plain(input)?;
        for v in [&mut self.reference.position, &mut self.reference.velocity, &mut self.reference.acceleration] {
            input.take_into(v.as_mut_slice())?;
        }
        input.take_into(self.reaction.as_mut_slice())?;
        self.stale = input.take_bool()?;
        self.controller.import_plain(input)?;
        self.metrics.import_plain(input)
    }
}
