//! The controller alone, as a sampled-data system: a communication step from `t` to `t + h`
//! computes the torque from the measured state and the reference at `t` (the inputs set
//! before the step) and holds it over the step. FMI 2.0 forbids reading outputs after
//! setting inputs without a step in between (§4.2.4), so this is the only causal reading;
//! a Gauss-Seidel master that steps the controller before the plant reproduces the closed
//! loop exactly, whose torque is also computed at `t` and held over `[t, t + h]`.

use crate::control::{ControlOutput, PlanarController};
use crate::error::{Error, Result};
use crate::multibody::planar::{Data, Model, Mount, State};
use crate::multibody::MountFrame;
use crate::sim::scenario::sim_config;
use crate::sim::{check_reach, SimConfig};
use crate::state_io::{PlainSink, PlainSource};
use crate::sim::trajectory::{TaskPoint, Trajectory};

use super::super::signals::Signals;
use super::{figure_eight, reach_check_end, FmuParams, Reference, ReferenceSource, Running};

#[derive(Debug, Clone)]
pub struct ControllerRun<const NM: usize> {
    /// The controller's own model of the system (may differ from the plant's).
    model: Model<NM>,
    data: Data<NM>,
    controller: PlanarController<NM>,
    reference: Reference,
    /// The measured state, as last set.
    measured: State<NM>,
    /// The measured mount as last set, at `mount_time`: its pose moves on with its velocity
    /// (as the plant moves it), so a mount set once and gliding is measured where it is.
    mount: Mount,
    mount_time: f64,
    /// The FMU's time: the end of the last step (the start time before the first).
    time: f64,
    /// When the held output was computed.
    sample_time: f64,
    /// The inputs changed since the held output was computed.
    stale: bool,
    output: ControlOutput<3, 2, NM>,
    /// The reference of the held output as the trajectory gives it (mount frame).
    sampled_reference: TaskPoint,
}

impl<const NM: usize> ControllerRun<NM> {
    pub fn start(params: &FmuParams, signals: &Signals, start_time: f64, stop_time: Option<f64>) -> Result<Self> {
        let run = params.validated_run()?;
        let model = Model::<NM>::new(&run.system)?;
        let config = sim_config(&run);
        let reference = match params.reference_source {
            ReferenceSource::FigureEight => {
                let path = figure_eight(&run, &model)?;
                // The controller has no integration step; the reach is checked every millisecond.
                let dt = SimConfig::default().dt;
                check_reach(&model, &path, start_time, reach_check_end(&run, start_time, stop_time, dt), dt, config.reach_margin)?;
                path
            }
            ReferenceSource::External => {
                if !signals.reference.is_finite() {
                    return Err(Error::NonFinite { name: "external reference".into() });
                }
                Reference::External(signals.reference)
            }
        };
        let controller = PlanarController::new(&model, params.law, &run.gains, config.controller)?;
        let mut run = ControllerRun {
            model,
            data: Data::new(),
            controller,
            reference,
            measured: signals.state.to_state(),
            mount: signals.mount,
            mount_time: start_time,
            time: start_time,
            sample_time: start_time,
            stale: true,
            output: ControlOutput::zeros(),
            sampled_reference: signals.reference,
        };
        run.sample(start_time)?;
        Ok(run)
    }

    /// Computes the torque from the current inputs at `t`.
    fn sample(&mut self, t: f64) -> Result<()> {
        let reference = self.reference.sample(t);
        let mount = self.mount.moved(t - self.mount_time);
        self.output = *self.controller.compute_on(&self.model, &mut self.data, &self.measured, &mount, &reference, t)?;
        self.sampled_reference = reference;
        self.sample_time = t;
        self.stale = false;
        Ok(())
    }
}

impl<const NM: usize> Running for ControllerRun<NM> {
    fn time(&self) -> f64 {
        self.time
    }

    fn consume(&mut self, signals: &Signals) -> Result<()> {
        self.stale |= self.reference.take_input(&signals.reference);
        let measured = signals.state.to_state::<NM>();
        if measured != self.measured {
            if !measured.is_finite() {
                return Err(Error::NonFinite { name: "measured state".into() });
            }
            self.measured = measured;
            self.stale = true;
        }
        if signals.mount != self.mount {
            if !signals.mount.is_finite() {
                return Err(Error::NonFinite { name: "mount".into() });
            }
            self.mount = signals.mount;
            self.mount_time = self.time;
            self.stale = true;
        }
        Ok(())
    }

    /// The held output: no input set after the step reaches it before the next step.
    fn publish(&mut self, signals: &mut Signals) -> Result<()> {
        signals.set_torque(&self.output.tau);
        signals.reference_position = self.sampled_reference.position;
        signals.tracking_error = self.output.tracking_error();
        signals.redundancy_health = self.output.relative_health;
        Ok(())
    }

    fn communication_step(&mut self, t: f64, h: f64) -> Result<()> {
        // The output computed at initialization is reused for the first step when nothing
        // changed since, so the controller evaluates each sample once (as the closed loop).
        if self.stale || self.sample_time != t {
            self.sample(t)?;
        }
        self.time = t + h;
        Ok(())
    }

    fn export_plain(&self, out: &mut Vec<f64>) {
        self.reference.export_plain(out);
        for c in [&self.measured.q, &self.measured.qd] {
            out.put_all(c.base.as_slice());
            out.put_all(c.arm.as_slice());
        }
        self.mount.export_plain(out);
        out.put(self.mount_time);
        for v in [&self.sampled_reference.position, &self.sampled_reference.velocity, &self.sampled_reference.acceleration] {
            out.put_all(v.as_slice());
        }
        out.put(self.time);
        out.put(self.sample_time);
        out.put_bool(self.stale);
        self.output.export_plain(out);
        self.controller.export_plain(out);
    }

    fn import_plain(&mut self, input: &mut PlainSource) -> Result<()> {
        self.reference.import_plain(input)?;
        for c in [&mut self.measured.q, &mut self.measured.qd] {
            input.take_into(c.base.as_mut_slice())?;
            input.take_into(c.arm.as_mut_slice())?;
        }
        self.mount = Mount::import_plain(input)?;
        self.mount_time = input.take()?;
        for v in [&mut self.sampled_reference.position, &mut self.sampled_reference.velocity, &mut self.sampled_reference.acceleration] {
            input.take_into(v.as_mut_slice())?;
        }
        self.time = input.take()?;
        self.sample_time = input.take()?;
        self.stale = input.take_bool()?;
        self.output.import_plain(input)?;
        self.controller.import_plain(input)?;
        if !self.measured.is_finite() || !self.sampled_reference.is_finite() || !self.mount_time.is_finite() || !self.time.is_finite() || !self.sample_time.is_finite() {
            return Err(Error::NonFinite { name: "saved controller state".into() });
        }
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn Running> {
        Box::new(self.clone())
    }
}
