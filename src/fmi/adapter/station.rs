//! The station alone: a rigid module on its own springs (`Station`, planar, or `Station6`,
//! the 6-DoF one, following the run's dimension) with the force or wrench the arm's mount
//! puts on it as its input, held over each communication step, which is split into RK4 steps
//! of at most `dt`; its outputs are where the mount is (pose and velocity) and its energy.
//! They are states, so no input reaches them before a step: with the plant's mount force
//! depending on the mount and the plant's state only, the coupled pair has no algebraic loop.

use nalgebra::SVector;

use crate::error::{Error, Result};
use crate::params::AnyStationParams;
use crate::sim::station::Station;
use crate::sim::station6::Station6;
use crate::state_io::PlainSource;

use super::super::signals::{flat, head, FlatMount, Signals};
use super::model::planar_mount_flat;
use super::{split_step, Continuous, FmuParams, Running};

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
                signals.station = FlatMount { pose: flat::<3, 6>(s.pose()), velocity: flat::<3, 6>(s.velocity()) };
                signals.station_derivative = FlatMount { pose: flat::<3, 6>(s.velocity()), velocity: flat::<3, 6>(&s.acceleration_now()) };
            }
            Module::Spatial(s) => {
                let mount = s.mount();
                signals.mount = FlatMount { pose: flat::<6, 6>(&mount.pose), velocity: flat::<6, 6>(&mount.velocity) };
                signals.station_energy = s.energy();
                signals.station = FlatMount { pose: flat::<6, 6>(s.pose()), velocity: flat::<6, 6>(s.velocity()) };
                signals.station_derivative = FlatMount { pose: flat::<6, 6>(s.velocity()), velocity: flat::<6, 6>(&s.acceleration_now()?) };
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

    fn continuous(&mut self) -> Option<&mut dyn Continuous> {
        Some(self)
    }
}

/// Copies the first `out.len()` values of `values` into `out` when all are finite: no
/// non-finite number leaves as a derivative.
fn take_finite(values: &[f64], out: &mut [f64]) -> Result<()> {
    let values = &values[..out.len()];
    if !values.iter().all(|v| v.is_finite()) {
        return Err(Error::Diverged { time: f64::NAN, cause: "non-finite station acceleration".into() });
    }
    out.copy_from_slice(values);
    Ok(())
}

/// Writes `(a, b)` into `out` (`2 N` entries).
fn put_pair<const N: usize>(a: &SVector<f64, N>, b: &SVector<f64, N>, out: &mut [f64]) {
    out[..N].copy_from_slice(a.as_slice());
    out[N..2 * N].copy_from_slice(b.as_slice());
}

/// Model Exchange: the module's state `(s, sdot)` and its derivative `(sdot, sddot)` from
/// the same acceleration every RK4 stage of its co-simulation evaluates, under the mount
/// force (wrench) as the master set it.
impl Continuous for StationRun {
    fn state_count(&self) -> usize {
        match &self.module {
            Module::Planar(_) => 6,
            Module::Spatial(_) => 12,
        }
    }

    fn set_time(&mut self, t: f64) -> Result<()> {
        match &mut self.module {
            Module::Planar(s) => s.set_time(t),
            Module::Spatial(s) => s.set_time(t),
        }
    }

    fn states(&self, x: &mut [f64]) {
        match &self.module {
            Module::Planar(s) => put_pair(s.pose(), s.velocity(), x),
            Module::Spatial(s) => put_pair(s.pose(), s.velocity(), x),
        }
    }

    fn set_states(&mut self, x: &[f64]) -> Result<()> {
        let n = self.state_count();
        if x.len() != n {
            return Err(Error::InvalidParameter { name: "continuous states".into(), reason: format!("{} values for {n} states", x.len()) });
        }
        match &mut self.module {
            Module::Planar(s) => s.set_state(head::<3>(&x[..3]), head::<3>(&x[3..])),
            Module::Spatial(s) => s.set_state(head::<6>(&x[..6]), head::<6>(&x[6..])),
        }
    }

    fn derivatives(&mut self, dx: &mut [f64]) -> Result<()> {
        // Written only when whole and finite (a refused evaluation leaves `dx` alone).
        let mut out = [0.0; 12];
        match &self.module {
            Module::Planar(s) => put_pair(s.velocity(), &s.acceleration_now(), &mut out),
            Module::Spatial(s) => put_pair(s.velocity(), &s.acceleration_now()?, &mut out),
        }
        take_finite(&out, dx)
    }

    fn directional_derivatives(&mut self, dx: &[f64], du: &Signals, ddx: &mut [f64]) -> Result<()> {
        let mut out = [0.0; 12];
        match &self.module {
            Module::Planar(s) => {
                let (ds, dsd) = (head::<3>(&dx[..3]), head::<3>(&dx[3..]));
                put_pair(&dsd, &s.acceleration_tangent(&ds, &dsd, &head::<3>(&du.mount_force)), &mut out)
            }
            Module::Spatial(s) => {
                let (ds, dsd) = (head::<6>(&dx[..6]), head::<6>(&dx[6..]));
                put_pair(&dsd, &s.acceleration_tangent(&ds, &dsd, &head::<6>(&du.mount_force))?, &mut out)
            }
        }
        take_finite(&out, ddx)
    }
}
