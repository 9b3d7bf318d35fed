//! The closed loop: `Simulation<M, Reference<NT>, ..>` from the one builder `scenario::closed_loop_from`,
//! as `scenario::tracking` builds it for the internal figure-eight (same centre, same reach
//! check, same configuration), so an FMU run and a native run take the same steps.

use crate::error::{Error, Result};
use crate::multibody::MountFrame;
use crate::sim::scenario::{self, LoopStart};
use crate::sim::Simulation;
use crate::state_io::PlainSource;

use super::super::signals::{flat, head, FlatState, RunMetricSignals, Signals};
use super::{figure_eight, reach_check_end, split_step, FmuModel, FmuParams, Reference, ReferenceSource, Running};

#[derive(Debug, Clone)]
pub struct ClosedLoopRun<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> {
    pub sim: Simulation<M, Reference<NT>, NB, NT, NM>,
    /// The mount inputs as last taken: the plant moves the pose on with the velocity, so
    /// only a changed input is handed over (an unchanged one would pull the mount back).
    applied_mount: M::Mount,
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
        Ok(ClosedLoopRun { sim, applied_mount: mount })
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
        self.sim.refresh()?;
        let metrics = self.sim.metrics();
        let snap = self.sim.snapshot();
        signals.state = FlatState::from_state(snap.state);
        signals.tip = flat(&snap.control.tip);
        signals.reference_position = flat(&snap.reference.position);
        signals.tracking_error = snap.control.tracking_error();
        signals.reaction = flat(&snap.reaction);
        signals.base_energy = snap.base_energy;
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
        let (grid_start, dt) = (self.sim.start_time(), self.sim.config().dt);
        split_step(grid_start, t, h, dt, |t_next| self.sim.advance_to(t_next))
    }

    fn export_plain(&self, out: &mut Vec<f64>) {
        self.sim.trajectory().export_plain(out);
        self.applied_mount.export_plain(out);
        self.sim.export_plain(out);
    }

    fn import_plain(&mut self, input: &mut PlainSource) -> Result<()> {
        let mut reference = *self.sim.trajectory();
        reference.import_plain(input)?;
        *self.sim.trajectory_mut() = reference;
        self.applied_mount = M::Mount::import_plain(input)?;
        self.sim.import_plain(input)?;
        if !self.sim.state().is_finite() || !self.sim.time().is_finite() {
            return Err(Error::NonFinite { name: "saved simulation state".into() });
        }
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn Running> {
        Box::new(self.clone())
    }
}
