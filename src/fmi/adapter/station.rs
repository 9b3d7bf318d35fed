//! The station alone: a rigid module on its own springs (`Station`, planar, or `Station6`,
//! the 6-DoF one, following the run's dimension) with the force or wrench the arm's mount
//! puts on it as its input, held over each communication step, which is split into RK4 steps
//! of at most `dt`; its outputs are where the mount is (pose and velocity) and its energy.
//! They are states, so no input reaches them before a step: with the plant's mount force
//! depending on the mount and the plant's state only, the coupled pair has no algebraic loop.

use crate::error::Result;
use crate::params::AnyStationParams;
use crate::sim::station::Station;
use crate::sim::station6::Station6;
use crate::state_io::PlainSource;

use super::super::signals::{flat, head, FlatMount, Signals};
use super::model::planar_mount_flat;
use super::{split_step, FmuParams, Running};

/// The module of the run's dimension.
#[derive(Debug, Clone)]
enum Module {
    Planar(Station),
    Spatial(Station6),
}

#[derive(Debug, Clone)]
pub struct StationRun {
    module: Module,
    dt: f64,
}

impl StationRun {
    pub fn start(params: &FmuParams, signals: &Signals, start_time: f64) -> Result<Self> {
        let run = params.validated_run()?;
        let module = match params.station {
            AnyStationParams::Planar(p) => Module::Planar(Station::new(p, start_time)?),
            AnyStationParams::Spatial(p) => Module::Spatial(Station6::new(p, start_time)?),
        };
        let mut station = StationRun { module, dt: run.dt() };
        station.consume(signals)?;
        Ok(station)
    }
}

impl Running for StationRun {
    fn time(&self) -> f64 {
        match &self.module {
            Module::Planar(s) => s.time(),
            Module::Spatial(s) => s.time(),
        }
    }

    fn consume(&mut self, signals: &Signals) -> Result<()> {
        match &mut self.module {
            Module::Planar(s) => s.set_force(head(&signals.mount_force)),
            Module::Spatial(s) => s.set_wrench(head::<6>(&signals.mount_force)),
        }
    }

    fn publish(&mut self, signals: &mut Signals) -> Result<()> {
        match &self.module {
            Module::Planar(s) => {
                signals.mount = planar_mount_flat(&s.mount());
                signals.station_energy = s.energy();
            }
            Module::Spatial(s) => {
                let mount = s.mount();
                signals.mount = FlatMount { pose: flat::<6, 6>(&mount.pose), velocity: flat::<6, 6>(&mount.velocity) };
                signals.station_energy = s.energy();
            }
        }
        Ok(())
    }

    fn communication_step(&mut self, t: f64, h: f64) -> Result<()> {
        match &mut self.module {
            Module::Planar(s) => split_step(t, t, h, self.dt, |t_next| s.advance_to(t_next)),
            Module::Spatial(s) => split_step(t, t, h, self.dt, |t_next| s.advance_to(t_next)),
        }
    }

    fn export_plain(&self, out: &mut Vec<f64>) {
        match &self.module {
            Module::Planar(s) => s.export_plain(out),
            Module::Spatial(s) => s.export_plain(out),
        }
    }

    fn import_plain(&mut self, input: &mut PlainSource) -> Result<()> {
        match &mut self.module {
            Module::Planar(s) => s.import_plain(input),
            Module::Spatial(s) => s.import_plain(input),
        }
    }

    fn clone_box(&self) -> Box<dyn Running> {
        Box::new(self.clone())
    }
}
