//! The station alone: `Station` (a rigid module on its own springs) with the force the
//! arm's mount puts on it as its input, held over each communication step, which is split
//! into RK4 steps of at most `dt`; its outputs are where the mount is (the module's pose and
//! velocity) and its energy. They are states, so no input reaches them before a step: with
//! the plant's mount force depending on the mount and the plant's state only, the coupled
//! pair has no algebraic loop.

use crate::error::Result;
use crate::state_io::PlainSource;
use crate::sim::station::Station;

use super::super::signals::{head, Signals};
use super::model::planar_mount_flat;
use super::{split_step, FmuParams, Running};

#[derive(Debug, Clone)]
pub struct StationRun {
    station: Station,
    dt: f64,
}

impl StationRun {
    pub fn start(params: &FmuParams, signals: &Signals, start_time: f64) -> Result<Self> {
        let run = params.validated_run()?;
        let mut station = Station::new(params.station, start_time)?;
        station.set_force(head(&signals.mount_force))?;
        Ok(StationRun { station, dt: run.dt() })
    }
}

impl Running for StationRun {
    fn time(&self) -> f64 {
        self.station.time()
    }

    fn consume(&mut self, signals: &Signals) -> Result<()> {
        self.station.set_force(head(&signals.mount_force))
    }

    fn publish(&mut self, signals: &mut Signals) -> Result<()> {
        signals.mount = planar_mount_flat(&self.station.mount());
        signals.station_energy = self.station.energy();
        Ok(())
    }

    fn communication_step(&mut self, t: f64, h: f64) -> Result<()> {
        let station = &mut self.station;
        split_step(t, t, h, self.dt, |t_next| station.advance_to(t_next))
    }

    fn export_plain(&self, out: &mut Vec<f64>) {
        self.station.export_plain(out);
    }

    fn import_plain(&mut self, input: &mut PlainSource) -> Result<()> {
        self.station.import_plain(input)
    }

    fn clone_box(&self) -> Box<dyn Running> {
        Box::new(self.clone())
    }
}
