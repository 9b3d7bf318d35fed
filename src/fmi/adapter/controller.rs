//! The controller alone, as a sampled-data system: a communication step from `t` to `t + h`
//! computes the torque from the measured state and the reference at `t` (the inputs set
//! before the step) and holds it over the step. FMI 2.0 forbids reading outputs after
//! setting inputs without a step in between (§4.2.4), so this is the only causal reading;
//! a Gauss-Seidel master that steps the controller before the plant reproduces the closed
//! loop exactly, whose torque is also computed at `t` and held over `[t, t + h]`.

use crate::control::{ControlOutput, Controller};
use crate::error::{Error, Result};
use crate::multibody::{DataOf, MountFrame, State};
use crate::sim::scenario::sim_config;
use crate::sim::{check_reach, SimConfig};
use crate::state_io::{PlainSink, PlainSource};
use crate::sim::trajectory::{TaskPoint, Trajectory};

use super::super::signals::{flat, Signals};
use super::{figure_eight, is_run_failure, judge_external_reach, reach_check_end, FmuModel, FmuParams, Reference, ReferenceSource, Running};

#[derive(Debug, Clone)]
pub struct ControllerRun<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> {
    /// The controller's own model of the system (may differ from the plant's).
    model: M,
    data: DataOf<M, NB, NT, NM>,
    controller: Controller<NB, NT, NM>,
    reference: Reference<NT>,
    /// The measured state, as last set.
    measured: State<NB, NM>,
    /// The measured mount at the FMU's time: set from the inputs when they change, and moved
    /// on with its velocity at each step as the plant moves its own (one `moved` per step:
    /// the plant's own steps at `h = dt`), so a mount set once and moving is measured where
    /// the plant has it, to the bit.
    mount: M::Mount,
    /// The mount inputs as last taken (an unchanged input must not pull the mount back).
    applied_mount: M::Mount,
    /// The FMU's time: the end of the last step (the start time before the first).
    time: f64,
    /// When the held output was computed.
    sample_time: f64,
    output: ControlOutput<NB, NT, NM>,
    /// The reach margin an external reference is judged with at each sample.
    reach_margin: f64,
    /// The reference of the held output as the trajectory gives it (mount frame).
    sampled_reference: TaskPoint<NT>,
    /// Why the inputs at initialisation could not be judged, when they could not.
    unjudged_at_start: Option<String>,
}

impl<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> ControllerRun<M, NB, NT, NM> {
    pub fn start(params: &FmuParams, signals: &Signals, start_time: f64, stop_time: Option<f64>) -> Result<Self> {
        let run = params.validated_run_of::<M, NB, NT, NM>()?;
        let model = M::from_params(&run.system)?;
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
                Reference::External(signals.reference.to_point())
            }
        };
        let controller = Controller::new(&model, params.law, &run.gains, config.controller)?;
        let mut run = ControllerRun {
            model,
            data: DataOf::<M, NB, NT, NM>::new(),
            controller,
            reference,
            measured: signals.state.to_state(),
            mount: M::mount_from(&signals.mount)?,
            applied_mount: M::mount_from(&signals.mount)?,
            time: start_time,
            sample_time: start_time,
            output: ControlOutput::zeros(),
            sampled_reference: reference.sample(start_time),
            unjudged_at_start: None,
            reach_margin: config.reach_margin,
        };
        run.preview(start_time)?;
        Ok(run)
    }

    /// The outputs initialisation shows: the sample at the start time of the inputs as they
    /// stand (their start values unless the master set them), computed on a copy of the
    /// controller and taken again by the first step on the inputs set by then, so that the
    /// law's memory (the LQR's warm start, COUPLED's linearisation) holds that step's sample
    /// alone, whatever was set before. A master may initialise the controller before anything has reached
    /// its inputs (a sequential container initialising in list order leaves them at zero,
    /// a straight arm): a state the controller cannot judge (singular, out of reach) gives
    /// zero torque, tracking error and health here, and the first step judges the state
    /// the master has set by then (`fmi2Discard` with the reason if it is still such a
    /// state). Only what does not depend on the inputs is refused here: the parameters and
    /// the internal reference's reach (checked in `start`).
    fn preview(&mut self, t: f64) -> Result<()> {
        match self.sample_by(By::CopyOfLaw, t) {
            Err(e) if is_run_failure(&e) => {
                self.output = ControlOutput::zeros();
                self.sampled_reference = self.reference.sample(t);
                self.sample_time = t;
                self.unjudged_at_start = Some(e.to_string());
                Ok(())
            }
            other => other,
        }
    }

    /// Computes the torque from the current inputs at `t`.
    fn sample(&mut self, t: f64) -> Result<()> {
        self.sample_by(By::OwnLaw, t)
    }

    /// The sample at `t` of the inputs as they stand, by the run's own law or by a copy of
    /// it (a preview leaves the law's memory as it was); the held output and its time
    /// change only when it succeeds.
    fn sample_by(&mut self, by: By, t: f64) -> Result<()> {
        judge_external_reach(&self.model, &self.reference, t, self.reach_margin)?;
        let reference = self.reference.sample(t);
        let mount = self.mount;
        let mut copy;
        let controller = match by {
            By::OwnLaw => &mut self.controller,
            By::CopyOfLaw => {
                copy = self.controller.clone();
                &mut copy
            }
        };
        self.output = *controller.compute_on(&self.model, &mut self.data, &self.measured, &mount, &reference, t)?;
        self.sampled_reference = reference;
        self.sample_time = t;
        Ok(())
    }
}

/// Which law a sample runs: the run's own, or a copy of it.
#[derive(Clone, Copy)]
enum By {
    OwnLaw,
    CopyOfLaw,
}

impl<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> Running for ControllerRun<M, NB, NT, NM> {
    fn time(&self) -> f64 {
        self.time
    }

    fn consume(&mut self, signals: &Signals) -> Result<()> {
        self.reference.take_input(&signals.reference.to_point());
        let measured = signals.state.to_state::<NB, NM>();
        if measured != self.measured {
            if !measured.is_finite() {
                return Err(Error::NonFinite { name: "measured state".into() });
            }
            self.measured = measured;
        }
        if signals.mount != M::mount_to(&self.applied_mount) {
            let mount = M::mount_from(&signals.mount)?;
            self.mount = mount;
            self.applied_mount = mount;
        }
        Ok(())
    }

    /// The held output: no input set after the step reaches it before the next step.
    fn publish(&mut self, signals: &mut Signals) -> Result<()> {
        signals.set_torque(&self.output.tau);
        signals.reference_position = flat(&self.sampled_reference.position);
        signals.tracking_error = self.output.tracking_error();
        signals.redundancy_health = self.output.relative_health;
        Ok(())
    }

    fn communication_step(&mut self, t: f64, h: f64) -> Result<()> {
        // Every step samples at its start, the first one too (initialisation's output is a
        // preview, see `preview`); a failed sample leaves the held output and the time as they were.
        self.sample(t)?;
        self.mount = self.mount.moved(h);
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
        self.applied_mount.export_plain(out);
        for v in [&self.sampled_reference.position, &self.sampled_reference.velocity, &self.sampled_reference.acceleration] {
            out.put_all(v.as_slice());
        }
        out.put(self.time);
        out.put(self.sample_time);
        self.output.export_plain(out);
        self.controller.export_plain(out);
    }

    fn import_plain(&mut self, input: &mut PlainSource) -> Result<()> {
        self.reference.import_plain(input)?;
        for c in [&mut self.measured.q, &mut self.measured.qd] {
            input.take_into(c.base.as_mut_slice())?;
            input.take_into(c.arm.as_mut_slice())?;
        }
        self.mount = M::Mount::import_plain(input)?;
        self.applied_mount = M::Mount::import_plain(input)?;
        for v in [&mut self.sampled_reference.position, &mut self.sampled_reference.velocity, &mut self.sampled_reference.acceleration] {
            input.take_into(v.as_mut_slice())?;
        }
        self.time = input.take()?;
        self.sample_time = input.take()?;
        self.output.import_plain(input)?;
        self.controller.import_plain(input)?;
        if !self.measured.is_finite() || !self.sampled_reference.is_finite() || !self.time.is_finite() || !self.sample_time.is_finite() {
            return Err(Error::NonFinite { name: "saved controller state".into() });
        }
        Ok(())
    }

    fn initialisation_note(&self) -> Option<&str> {
        self.unjudged_at_start.as_deref()
    }

    fn clone_box(&self) -> Box<dyn Running> {
        Box::new(self.clone())
    }
}
