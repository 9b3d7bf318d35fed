//! The plant on its own: the model, its state, fixed-step RK4 and the inputs it holds over
//! each step (joint torques, an external base force, the mount's pose and velocity).
//! Nothing here knows of a controller: the closed loop ([`crate::sim::Simulation`]) and the
//! plant FMU both drive it through [`Plant::set_inputs`] and [`Plant::advance_to`].
//!
//! Outputs at the current state (tip, base energy, the arm's reaction on the base) are
//! evaluated once, lazily, after a step or an input change; the mount force, a function of
//! the state and the mount alone, when it is asked for.

use nalgebra::SVector;

use crate::error::{check_all_finite, g, Error, Result};
use crate::multibody::{accelerations_from_terms, base_energy, forward_dynamics, forward_dynamics_tangent, total_energy, Coordinates, DataOf, DynamicsDirection, MassMatrixSolver, MountFrame, Multibody, State};

/// Bounds past which a run is declared diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DivergenceLimits {
    /// Largest base translation relative to the mount, m (`|(x_b, y_b)|` in the plane,
    /// `|(x, y, z)|` in space).
    pub max_base_translation: f64,
    /// Largest base rotation relative to the mount, rad (`|th_b|` in the plane,
    /// `|(rx, ry, rz)|` in space).
    pub max_base_rotation: f64,
}

impl Default for DivergenceLimits {
    fn default() -> Self {
        // Four times the scenario's worst peaks (about 0.25 m and 12 mrad, LQR): past these
        // the linear springs and the small-deflection picture no longer mean anything.
        DivergenceLimits { max_base_translation: 1.0, max_base_rotation: 0.05 }
    }
}

/// What the plant holds over a step: joint torques, an external generalized force on the
/// base and the mount (of type `Mt`, the model's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantInputs<Mt, const NB: usize, const NM: usize> {
    /// Joint torques, N m.
    pub tau: SVector<f64, NM>,
    /// External generalized force on the base (planar: `(F_x, F_y, M_z)` on the base root,
    /// inertial frame).
    pub base_force: SVector<f64, NB>,
    /// The springs' far end.
    pub mount: Mt,
}

impl<Mt: MountFrame<NB>, const NB: usize, const NM: usize> Default for PlantInputs<Mt, NB, NM> {
    fn default() -> Self {
        PlantInputs { tau: SVector::zeros(), base_force: SVector::zeros(), mount: Mt::FIXED }
    }
}

impl<Mt: MountFrame<NB>, const NB: usize, const NM: usize> PlantInputs<Mt, NB, NM> {
    pub fn check_finite(&self) -> Result<()> {
        check_all_finite("tau", self.tau.as_slice())?;
        check_all_finite("base force", self.base_force.as_slice())?;
        if !self.mount.is_finite() {
            return Err(Error::NonFinite { name: "mount pose or velocity".into() });
        }
        Ok(())
    }
}

/// The plant's outputs at its current state under its current inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOutputs<const NB: usize, const NT: usize, const NM: usize> {
    /// Accelerations `qdd` (also RK4's first stage of the next step).
    pub qdd: Coordinates<NB, NM>,
    /// Tip (task) position, inertial frame, m.
    pub tip: SVector<f64, NT>,
    /// Base energy relative to the mount, J (see [`crate::multibody::base_energy`]).
    pub base_energy: f64,
    /// Mechanical energy of arm and base, J: kinetic in the inertial frame plus the base
    /// springs' (see [`crate::multibody::total_energy`]). The power the mount and the inputs put
    /// in changes it; a station coupled through the mount adds its own to conserve the sum.
    pub mechanical_energy: f64,
    /// Reaction of the arm on the base, `F_ext = H_bm qdd_m + C_b` (eq 7).
    pub reaction: SVector<f64, NB>,
}

impl<const NB: usize, const NT: usize, const NM: usize> PlantOutputs<NB, NT, NM> {
    fn zeros() -> Self {
        PlantOutputs { qdd: Coordinates::zeros(), tip: SVector::zeros(), base_energy: 0.0, mechanical_energy: 0.0, reaction: SVector::zeros() }
    }
}

/// The inputs a plant of model `M` holds.
pub type InputsOf<M, const NB: usize, const NT: usize, const NM: usize> = PlantInputs<<M as Multibody<NB, NT, NM>>::Mount, NB, NM>;

/// One plant: model, workspace, state, time, held inputs and the outputs at the state.
#[derive(Debug, Clone)]
pub struct Plant<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> {
    model: M,
    data: DataOf<M, NB, NT, NM>,
    state: State<NB, NM>,
    time: f64,
    inputs: InputsOf<M, NB, NT, NM>,
    limits: DivergenceLimits,
    outputs: PlantOutputs<NB, NT, NM>,
    /// The inputs or the state changed since `outputs` were evaluated.
    stale: bool,
    /// While `stale`: `forward_dynamics` has filled the workspace at the current state and
    /// inputs and `pending_qdd` holds its accelerations (Model Exchange evaluates only those;
    /// the outputs are completed from them when asked, without a second evaluation).
    accelerations_fresh: bool,
    pending_qdd: Coordinates<NB, NM>,
}

/// The planar system's plant (arm of `NM` links).
pub type PlanarPlant<const NM: usize> = Plant<crate::multibody::planar::Model<NM>, 3, 2, NM>;

impl<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> Plant<M, NB, NT, NM> {
    /// The plant at `time` in `initial`, with zero torque and force on the fixed mount.
    pub fn new(model: M, initial: State<NB, NM>, time: f64, limits: DivergenceLimits) -> Result<Self> {
        if !initial.is_finite() {
            return Err(Error::NonFinite { name: "initial state".into() });
        }
        if !time.is_finite() {
            return Err(Error::NonFinite { name: "start time".into() });
        }
        Ok(Plant {
            model,
            data: DataOf::<M, NB, NT, NM>::new(),
            state: initial,
            time,
            inputs: PlantInputs::default(),
            limits,
            outputs: PlantOutputs::zeros(),
            stale: true,
            accelerations_fresh: false,
            pending_qdd: Coordinates::zeros(),
        })
    }

    pub fn model(&self) -> &M {
        &self.model
    }

    pub fn state(&self) -> &State<NB, NM> {
        &self.state
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn inputs(&self) -> &InputsOf<M, NB, NT, NM> {
        &self.inputs
    }

    pub fn limits(&self) -> &DivergenceLimits {
        &self.limits
    }

    /// Holds new inputs from the current time on (all checked before any is taken).
    pub fn set_inputs(&mut self, inputs: InputsOf<M, NB, NT, NM>) -> Result<()> {
        inputs.check_finite()?;
        if inputs.mount != self.inputs.mount {
            self.model.check_mount(&inputs.mount)?;
        }
        if inputs != self.inputs {
            self.inputs = inputs;
            self.mark_stale();
        }
        Ok(())
    }

    pub fn set_torque(&mut self, tau: SVector<f64, NM>) -> Result<()> {
        self.set_inputs(PlantInputs { tau, ..self.inputs })
    }

    pub fn set_base_force(&mut self, base_force: SVector<f64, NB>) -> Result<()> {
        self.set_inputs(PlantInputs { base_force, ..self.inputs })
    }

    pub fn set_mount(&mut self, mount: M::Mount) -> Result<()> {
        self.set_inputs(PlantInputs { mount, ..self.inputs })
    }

    /// The outputs at the current state, evaluated if an input or the state changed.
    pub fn outputs(&mut self) -> Result<&PlantOutputs<NB, NT, NM>> {
        if self.stale {
            let qdd = if self.accelerations_fresh {
                self.pending_qdd
            } else {
                forward_dynamics(&self.model, &mut self.data, &self.state, &self.inputs.tau, &self.inputs.base_force, &self.inputs.mount)?
            };
            self.commit_outputs(qdd, self.time)?;
        }
        Ok(&self.outputs)
    }

    fn mark_stale(&mut self) {
        self.stale = true;
        self.accelerations_fresh = false;
    }

    /// Model Exchange: takes `state` as the current one, set by a master that integrates the
    /// plant itself (no step: torque, base force and mount stay as they are set, the mount's
    /// pose included; a master moves it by setting it).
    pub fn set_state(&mut self, state: State<NB, NM>) -> Result<()> {
        if !state.is_finite() {
            return Err(Error::NonFinite { name: "continuous states".into() });
        }
        if state != self.state {
            self.state = state;
            self.mark_stale();
        }
        Ok(())
    }

    /// Model Exchange: the master's time. The dynamics do not depend on it (the inputs are
    /// the master's to hold or interpolate), so it moves nothing, the mount included.
    pub fn set_time(&mut self, time: f64) -> Result<()> {
        if !time.is_finite() {
            return Err(Error::NonFinite { name: "time".into() });
        }
        self.time = time;
        Ok(())
    }

    /// Model Exchange: the accelerations `qdd` at the current state under the current inputs,
    /// `forward_dynamics` alone (one RK4 stage's work; the outputs' energies and reaction are
    /// left for when they are asked). A state past the divergence bounds is refused
    /// (`Diverged`), as are non-finite accelerations, so no NaN leaves as a derivative.
    pub fn accelerations(&mut self) -> Result<Coordinates<NB, NM>> {
        self.check_limits(&self.state, &self.inputs.mount, self.time)?;
        if !self.stale {
            return Ok(self.outputs.qdd);
        }
        if !self.accelerations_fresh {
            let qdd = forward_dynamics(&self.model, &mut self.data, &self.state, &self.inputs.tau, &self.inputs.base_force, &self.inputs.mount)?;
            if !qdd.is_finite() {
                return Err(Error::Diverged { time: self.time, cause: "non-finite acceleration".into() });
            }
            self.pending_qdd = qdd;
            self.accelerations_fresh = true;
        }
        Ok(self.pending_qdd)
    }

    /// Model Exchange: the exact directional derivative of [`Plant::accelerations`] along
    /// `direction` (of the state and the inputs), from the chain's tangents
    /// ([`forward_dynamics_tangent`]); refused as [`Plant::accelerations`] is. Fills the
    /// workspace with every term at the current state (the accelerations, when not already
    /// evaluated, come from the same terms).
    pub fn acceleration_tangent(&mut self, direction: &DynamicsDirection<M::Mount, NB, NM>) -> Result<Coordinates<NB, NM>> {
        self.check_limits(&self.state, &self.inputs.mount, self.time)?;
        if !(direction.state.is_finite() && direction.tau.iter().chain(direction.base_force.iter()).all(|v| v.is_finite()) && direction.mount.is_finite()) {
            return Err(Error::NonFinite { name: "direction".into() });
        }
        // Kinematics, H and C: what the tangents read (J and Jdot qd are not needed).
        self.model.compute_dynamics_terms(&mut self.data, &self.state);
        let factor = M::MassFactor::factor(&self.data)?;
        let qdd = if !self.stale {
            self.outputs.qdd
        } else if self.accelerations_fresh {
            self.pending_qdd
        } else {
            let rhs = Coordinates { base: self.inputs.base_force - self.model.base_spring_force(&self.state, &self.inputs.mount) - self.data.c_b, arm: self.inputs.tau - self.data.c_m };
            let qdd = factor.solve(&rhs);
            if !qdd.is_finite() {
                return Err(Error::Diverged { time: self.time, cause: "non-finite acceleration".into() });
            }
            self.pending_qdd = qdd;
            self.accelerations_fresh = true;
            qdd
        };
        let dqdd = forward_dynamics_tangent(&self.model, &self.data, &factor, &self.state, &self.inputs.mount, &qdd, direction);
        if !dqdd.is_finite() {
            return Err(Error::Diverged { time: self.time, cause: "non-finite acceleration tangent".into() });
        }
        Ok(dqdd)
    }

    /// What the springs and dampers put on the mount at the current state (see
    /// [`Multibody::mount_reaction`]): a function of the state and the mount only, computed when asked.
    pub fn mount_force(&self) -> SVector<f64, NB> {
        self.model.mount_reaction(&self.state, &self.inputs.mount)
    }

    /// The outputs of the last evaluation, without evaluating (they may predate an input change).
    pub fn last_outputs(&self) -> &PlantOutputs<NB, NT, NM> {
        &self.outputs
    }

    /// Whether [`Plant::last_outputs`] belong to the current state and inputs.
    pub fn is_evaluated(&self) -> bool {
        !self.stale
    }

    /// For a controller whose model is this plant's: the model and workspace, to be filled at
    /// `state` (see [`Plant::commit_evaluated`]), so the plant does not compute `H` and `C` again.
    pub(crate) fn model_and_workspace(&mut self) -> (&M, &mut DataOf<M, NB, NT, NM>) {
        // The caller overwrites the workspace: pending accelerations no longer match it.
        self.accelerations_fresh = false;
        (&self.model, &mut self.data)
    }

    /// Takes `next` as the state at `time` and `tau` as the held torque, after evaluating
    /// the outputs there; on an error nothing is taken. `terms_in_workspace`: a controller
    /// with this plant's model has just filled the workspace at `next`, so `H` and `C` are
    /// not computed again.
    pub(crate) fn commit_evaluated(&mut self, next: State<NB, NM>, time: f64, tau: SVector<f64, NM>, terms_in_workspace: bool) -> Result<()> {
        check_all_finite("tau", tau.as_slice())?;
        let base_force = self.inputs.base_force;
        let mount = self.mount_at(time);
        let qdd = if terms_in_workspace {
            accelerations_from_terms(&self.model, &self.data, &next, &tau, &base_force, &mount)?
        } else {
            forward_dynamics(&self.model, &mut self.data, &next, &tau, &base_force, &mount)?
        };
        let outputs = self.evaluate_outputs(&next, &mount, qdd, time)?;
        self.state = next;
        self.time = time;
        self.inputs.tau = tau;
        self.inputs.mount = mount;
        self.outputs = outputs;
        self.stale = false;
        self.accelerations_fresh = false;
        Ok(())
    }

    fn commit_outputs(&mut self, qdd: Coordinates<NB, NM>, time: f64) -> Result<()> {
        self.outputs = self.evaluate_outputs(&self.state, &self.inputs.mount, qdd, time)?;
        self.stale = false;
        self.accelerations_fresh = false;
        Ok(())
    }

    /// The outputs at `state` from its accelerations and the terms in the workspace.
    fn evaluate_outputs(&self, state: &State<NB, NM>, mount: &M::Mount, qdd: Coordinates<NB, NM>, time: f64) -> Result<PlantOutputs<NB, NT, NM>> {
        if !qdd.is_finite() {
            return Err(Error::Diverged { time, cause: "non-finite acceleration".into() });
        }
        Ok(PlantOutputs {
            qdd,
            tip: self.data.tip,
            base_energy: base_energy(&self.model, &self.data, state, mount),
            mechanical_energy: total_energy(&self.model, &self.data, state, mount),
            // F_ext = H_bm qdd_m + C_b (eq 7).
            reaction: self.data.h_bm * qdd.arm + self.data.c_b,
        })
    }

    /// The mount at `time` (from the current time on): its pose moves on with its velocity.
    pub fn mount_at(&self, time: f64) -> M::Mount {
        self.inputs.mount.moved(time - self.time)
    }

    /// The state one RK4 step of `h` ahead with the inputs held, not taken: the first stage
    /// is the current evaluation. Torque, base force and the mount's velocity are held; the
    /// mount's pose moves with that velocity inside the step (a first-order hold, so a mount
    /// moving steadily is followed exactly). Checked against the divergence limits.
    pub fn integrate(&mut self, h: f64) -> Result<State<NB, NM>> {
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::InvalidParameter { name: "step".into(), reason: format!("must be positive and finite, got {}", g(h)) });
        }
        let k1v = self.outputs()?.qdd;
        let x0 = self.state;
        let PlantInputs { tau, base_force, mount } = self.inputs;
        let (mount_half, mount_end) = (mount.moved(0.5 * h), mount.moved(h));
        let (model, data) = (&self.model, &mut self.data);
        let mut derivative = |s: &State<NB, NM>, mount: &M::Mount| forward_dynamics(model, data, s, &tau, &base_force, mount);
        let stage = |k_q: &Coordinates<NB, NM>, k_qd: &Coordinates<NB, NM>, c: f64| State { q: x0.q.add_scaled(c, k_q), qd: x0.qd.add_scaled(c, k_qd) };
        let k1q = x0.qd;
        let s2 = stage(&k1q, &k1v, 0.5 * h);
        let k2v = derivative(&s2, &mount_half)?;
        let s3 = stage(&s2.qd, &k2v, 0.5 * h);
        let k3v = derivative(&s3, &mount_half)?;
        let s4 = stage(&s3.qd, &k3v, h);
        let k4v = derivative(&s4, &mount_end)?;
        let w = h / 6.0;
        let next = State {
            q: x0.q.add_scaled(w, &k1q).add_scaled(2.0 * w, &s2.qd).add_scaled(2.0 * w, &s3.qd).add_scaled(w, &s4.qd),
            qd: x0.qd.add_scaled(w, &k1v).add_scaled(2.0 * w, &k2v).add_scaled(2.0 * w, &k3v).add_scaled(w, &k4v),
        };
        self.check_limits(&next, &mount_end, self.time + h)?;
        Ok(next)
    }

    /// Takes `next` (from [`Plant::integrate`]) as the state at `time`; outputs are evaluated lazily.
    pub fn commit(&mut self, next: State<NB, NM>, time: f64) {
        self.inputs.mount = self.mount_at(time);
        self.state = next;
        self.time = time;
        self.mark_stale();
    }

    /// One RK4 step to `t_next` with the inputs held. An error leaves the plant as it was.
    pub fn advance_to(&mut self, t_next: f64) -> Result<()> {
        let next = self.integrate(t_next - self.time)?;
        self.commit(next, t_next);
        Ok(())
    }

    fn check_limits(&self, s: &State<NB, NM>, mount: &M::Mount, time: f64) -> Result<()> {
        if !s.is_finite() {
            return Err(Error::Diverged { time, cause: "non-finite state".into() });
        }
        // A mount turning on with its held velocity may leave the range it was accepted in.
        if mount != &self.inputs.mount {
            self.model.check_mount(mount).map_err(|e| Error::Diverged { time, cause: format!("the moving mount: {e}") })?;
        }
        let (deflection, _) = mount.deflection(s);
        let (translation, rotation) = M::deflection_size(&deflection);
        if translation > self.limits.max_base_translation {
            return Err(Error::Diverged { time, cause: format!("base translation {} m exceeds the bound {} m", g(translation), g(self.limits.max_base_translation)) });
        }
        if rotation > self.limits.max_base_rotation {
            return Err(Error::Diverged { time, cause: format!("base rotation {} rad exceeds the bound {} rad", g(rotation), g(self.limits.max_base_rotation)) });
        }
        Ok(())
    }
}

/// Plain-number export/import of the plant's evolving part (state, time, inputs, the
/// outputs and whether they are current), so a saved plant continues bitwise.
impl<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> Plant<M, NB, NT, NM> {
    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        for c in [&self.state.q, &self.state.qd, &self.outputs.qdd] {
            out.put_all(c.base.as_slice());
            out.put_all(c.arm.as_slice());
        }
        out.put(self.time);
        out.put_all(self.inputs.tau.as_slice());
        out.put_all(self.inputs.base_force.as_slice());
        self.inputs.mount.export_plain(out);
        out.put_all(self.outputs.tip.as_slice());
        out.put(self.outputs.base_energy);
        out.put(self.outputs.mechanical_energy);
        out.put_all(self.outputs.reaction.as_slice());
        out.put_bool(self.stale);
    }

    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        for c in [&mut self.state.q, &mut self.state.qd, &mut self.outputs.qdd] {
            input.take_into(c.base.as_mut_slice())?;
            input.take_into(c.arm.as_mut_slice())?;
        }
        self.time = input.take()?;
        input.take_into(self.inputs.tau.as_mut_slice())?;
        input.take_into(self.inputs.base_force.as_mut_slice())?;
        self.inputs.mount = M::Mount::import_plain(input)?;
        self.model.check_mount(&self.inputs.mount)?;
        input.take_into(self.outputs.tip.as_mut_slice())?;
        self.outputs.base_energy = input.take()?;
        self.outputs.mechanical_energy = input.take()?;
        input.take_into(self.outputs.reaction.as_mut_slice())?;
        self.stale = input.take_bool()?;
        self.accelerations_fresh = false;
        Ok(())
    }
}
