//! The plant alone: `Plant<NM>` from the one builder `scenario::plant`. Its inputs (joint
//! torques, base force, the mount's velocity) are held over each communication step, which
//! is split into RK4 steps of at most `dt`, and the mount's pose moves on with its velocity
//! (first-order hold); an input set at a communication point re-evaluates the outputs there
//! (the reaction and the mount force feel it at once, the state does not).

use crate::error::{Error, Result};
use crate::multibody::planar::{Model, Mount};
use crate::multibody::MountFrame;
use crate::sim::plant::{PlanarPlant, PlantInputs};
use crate::sim::scenario;
use crate::state_io::PlainSource;

use super::super::signals::{FlatState, Signals};
use super::{split_step, FmuParams, Running};

#[derive(Debug, Clone)]
pub struct PlantRun<const NM: usize> {
    plant: PlanarPlant<NM>,
    dt: f64,
    /// The mount inputs as last taken: the plant moves the pose on with the velocity, so
    /// only a changed input is handed over (an unchanged one would pull the mount back).
    applied_mount: Mount,
}

impl<const NM: usize> PlantRun<NM> {
    pub fn start(params: &FmuParams, signals: &Signals, start_time: f64) -> Result<Self> {
        let run = params.validated_run()?;
        let config = scenario::sim_config(&run);
        let mut plant = scenario::plant::<Model<NM>, 3, 2, NM>(&run, start_time, &signals.mount, &config)?;
        plant.set_inputs(PlantInputs { tau: signals.torque(), base_force: signals.base_force, mount: signals.mount })?;
        plant.outputs()?;
        Ok(PlantRun { plant, dt: run.dt, applied_mount: signals.mount })
    }
}

impl<const NM: usize> Running for PlantRun<NM> {
    fn time(&self) -> f64 {
        self.plant.time()
    }

    fn consume(&mut self, signals: &Signals) -> Result<()> {
        let mount = if signals.mount != self.applied_mount { signals.mount } else { self.plant.inputs().mount };
        self.plant.set_inputs(PlantInputs { tau: signals.torque(), base_force: signals.base_force, mount })?;
        self.applied_mount = signals.mount;
        Ok(())
    }

    fn publish(&mut self, signals: &mut Signals) -> Result<()> {
        let outputs = *self.plant.outputs()?;
        signals.state = FlatState::from_state(self.plant.state());
        signals.tip = outputs.tip;
        signals.base_energy = outputs.base_energy;
        signals.mechanical_energy = outputs.mechanical_energy;
        signals.reaction = outputs.reaction;
        signals.mount_force = self.plant.mount_force();
        Ok(())
    }

    fn communication_step(&mut self, t: f64, h: f64) -> Result<()> {
        let plant = &mut self.plant;
        split_step(t, t, h, self.dt, |t_next| plant.advance_to(t_next))
    }

    fn export_plain(&self, out: &mut Vec<f64>) {
        self.applied_mount.export_plain(out);
        self.plant.export_plain(out);
    }

    fn import_plain(&mut self, input: &mut PlainSource) -> Result<()> {
        self.applied_mount = Mount::import_plain(input)?;
        self.plant.import_plain(input)?;
        if !self.plant.state().is_finite() || !self.plant.time().is_finite() {
            return Err(Error::NonFinite { name: "saved plant state".into() });
        }
        self.plant.inputs().check_finite()
    }

    fn clone_box(&self) -> Box<dyn Running> {
        Box::new(self.clone())
    }
}
