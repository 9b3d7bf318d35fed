//! The plant alone: `Plant<M, ..>` from the one builder `scenario::plant`. Its inputs (joint
//! torques, base force, the mount's velocity) are held over each communication step, which
//! is split into RK4 steps of at most `dt`, and the mount's pose moves on with its velocity
//! (first-order hold); an input set at a communication point re-evaluates the outputs there
//! (the reaction and the mount force feel it at once, the state does not).
//!
//! The start state is relative to the mount: the base at `q_b_start` from the mount, moving
//! with it. Until the plant has moved (its first step, or in Model Exchange the master's
//! first `fmi2SetContinuousStates`) a changed mount input has the instance build the plant
//! again on the new mount ([`Running::start_follows`]), so a master that initialises the
//! plant before the station's mount output has reached it starts from the same state as one
//! that initialises it after.

use crate::error::{Error, Result};
use crate::multibody::MountFrame;
use crate::sim::plant::{Plant, PlantInputs};
use crate::sim::scenario;
use crate::state_io::PlainSource;

use super::super::signals::{flat, head, FlatState, Signals};
use super::{continuous_state, pair_state, put_pair, split_step, Continuous, FmuModel, FmuParams, Running};
use crate::multibody::{DynamicsDirection, State};

#[derive(Debug, Clone)]
pub struct PlantRun<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> {
    plant: Plant<M, NB, NT, NM>,
    dt: f64,
    /// The mount inputs as last taken: the plant moves the pose on with the velocity, so
    /// only a changed input is handed over (an unchanged one would pull the mount back).
    applied_mount: M::Mount,
    /// The plant has moved from its start state (a step, or a state set by the master):
    /// a mount input no longer places it.
    moved: bool,
}

impl<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> PlantRun<M, NB, NT, NM> {
    pub fn start(params: &FmuParams, signals: &Signals, start_time: f64) -> Result<Self> {
        let run = params.validated_run_of::<M, NB, NT, NM>()?;
        let config = scenario::sim_config(&run);
        let mount = M::mount_from(&signals.mount)?;
        let mut plant = scenario::plant::<M, NB, NT, NM>(&run, start_time, &mount, &config)?;
        plant.set_inputs(PlantInputs { tau: signals.torque(), base_force: head(&signals.base_force), mount })?;
        plant.outputs()?;
        Ok(PlantRun { plant, dt: run.dt, applied_mount: mount, moved: false })
    }
}

impl<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> Running for PlantRun<M, NB, NT, NM> {
    fn time(&self) -> f64 {
        self.plant.time()
    }

    fn consume(&mut self, signals: &Signals) -> Result<()> {
        let changed = signals.mount != M::mount_to(&self.applied_mount);
        let applied = if changed { M::mount_from(&signals.mount)? } else { self.applied_mount };
        let mount = if changed { applied } else { self.plant.inputs().mount };
        self.plant.set_inputs(PlantInputs { tau: signals.torque(), base_force: head(&signals.base_force), mount })?;
        self.applied_mount = applied;
        Ok(())
    }

    fn publish(&mut self, signals: &mut Signals) -> Result<()> {
        let outputs = *self.plant.outputs()?;
        let state = *self.plant.state();
        signals.state = FlatState::from_state(&state);
        signals.derivative = FlatState::from_state(&State { q: state.qd, qd: outputs.qdd });
        signals.tip = flat(&outputs.tip);
        signals.base_energy = outputs.base_energy;
        signals.mechanical_energy = outputs.mechanical_energy;
        signals.reaction = flat(&outputs.reaction);
        signals.mount_force = flat(&self.plant.mount_force());
        Ok(())
    }

    fn communication_step(&mut self, t: f64, h: f64) -> Result<()> {
        let plant = &mut self.plant;
        split_step(t, t, h, self.dt, |t_next| plant.advance_to(t_next))?;
        self.moved = true;
        Ok(())
    }

    fn export_plain(&self, out: &mut Vec<f64>) {
        self.applied_mount.export_plain(out);
        crate::state_io::PlainSink::put_bool(out, self.moved);
        self.plant.export_plain(out);
    }

    fn import_plain(&mut self, input: &mut PlainSource) -> Result<()> {
        self.applied_mount = M::Mount::import_plain(input)?;
        self.moved = input.take_bool()?;
        self.plant.import_plain(input)?;
        if !self.plant.state().is_finite() || !self.plant.time().is_finite() {
            return Err(Error::NonFinite { name: "saved plant state".into() });
        }
        self.plant.inputs().check_finite()
    }

    fn clone_box(&self) -> Box<dyn Running> {
        Box::new(self.clone())
    }

    fn continuous(&mut self) -> Option<&mut dyn Continuous> {
        Some(self)
    }

    /// Another mount than the plant was built on, before it moved: the start state is
    /// relative to the mount.
    fn start_follows(&self, signals: &Signals) -> bool {
        !self.moved && signals.mount != M::mount_to(&self.applied_mount)
    }
}

/// Model Exchange: the plant's state `(q, qd)` and its derivative `(qd, qdd)` from
/// `forward_dynamics` under the inputs as the master set them. The mount is an input like
/// the others: its pose is not moved on with its velocity (there is no step to move it
/// over); a master integrating plant and station together sets both at each evaluation.
impl<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> Continuous for PlantRun<M, NB, NT, NM> {
    fn state_count(&self) -> usize {
        2 * (NB + NM)
    }

    fn set_time(&mut self, t: f64) -> Result<()> {
        self.plant.set_time(t)
    }

    fn states(&self, x: &mut [f64]) {
        let s = self.plant.state();
        put_pair(&s.q, &s.qd, x);
    }

    fn set_states(&mut self, x: &[f64]) -> Result<()> {
        self.plant.set_state(continuous_state(x)?)?;
        self.moved = true;
        Ok(())
    }

    fn derivatives(&mut self, dx: &mut [f64]) -> Result<()> {
        let qdd = self.plant.accelerations()?;
        put_pair(&self.plant.state().qd, &qdd, dx);
        Ok(())
    }

    /// `d(qd, qdd)`: the rates' direction itself, and the forward dynamics' exact tangent
    /// along the state's and the inputs' (torque, base force, the mount's pose and velocity).
    fn directional_derivatives(&mut self, dx: &[f64], du: &Signals, ddx: &mut [f64]) -> Result<()> {
        let state = pair_state::<NB, NM>(dx);
        let direction = DynamicsDirection { state, tau: du.torque(), base_force: head(&du.base_force), mount: M::mount_from(&du.mount)? };
        let dqdd = self.plant.acceleration_tangent(&direction)?;
        put_pair(&state.qd, &dqdd, ddx);
        Ok(())
    }
}
