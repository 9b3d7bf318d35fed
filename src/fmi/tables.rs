//! Each kind's variable table: a list of the shared row groups of `rows`, sized by the arm.

use super::adapter::FmuParams;
use super::kind::Kind;
use super::rows::{self, Layout};
use super::signals::Signals;
use super::variables::{Causality, Group, TableBuilder, Variable};

/// What a controller is set up with: its law, where its reference comes from, its gains
/// and its model of the system.
fn controller_parameters(b: &mut TableBuilder, l: &Layout) {
    rows::law(b);
    rows::reference_source(b, l);
    rows::gains(b, l);
    rows::system(b, l);
}

/// The table of `kind` for an arm of `params`' size (the station's has no arm), start values
/// from `params` and `signals`.
pub fn table(kind: Kind, params: &FmuParams, signals: &Signals) -> Vec<Variable> {
    let l = &Layout::of(params);
    let mut b = TableBuilder::new(params, signals);
    match kind {
        Kind::ClosedLoop => {
            controller_parameters(&mut b, l);
            rows::initial_arm(&mut b, l);
            rows::initial_base(&mut b, l);
            rows::figure_eight(&mut b, l);
            rows::step_size(&mut b);
            rows::reference_inputs(&mut b, l);
            rows::base_force_inputs(&mut b, l);
            rows::mount(&mut b, l, Causality::Input);
            // The closed loop re-evaluates its current state when an input changes: the
            // reference (in the mount's frame) and the measured mount feed through to the
            // torque, everything to the reaction, the mount to what is relative to it.
            rows::state(&mut b, l, Causality::Output);
            rows::tip(&mut b, l);
            rows::tracking(&mut b, l, &[Group::Reference, Group::Mount]);
            rows::reaction(&mut b, l, &[Group::Reference, Group::BaseForce, Group::Mount]);
            rows::base_energy(&mut b, &[Group::Mount]);
            rows::base_energy_integral(&mut b, &[Group::Mount]);
            rows::torque(&mut b, l, Causality::Output, &[Group::Reference, Group::Mount]);
            rows::redundancy_health(&mut b, l);
            rows::mount_force(&mut b, l, Causality::Output, &[Group::Mount]);
            rows::run_metrics(&mut b, l, &[Group::Reference, Group::Mount], &[Group::Mount]);
            rows::floors(&mut b);
            rows::divergence_bounds(&mut b);
            // Model Exchange (appended last, so the co-simulation interface's value references stay).
            rows::closed_loop_state_derivatives(&mut b, l);
        }
        Kind::Controller => {
            // Its own model of the system goes by the closed loop's names.
            controller_parameters(&mut b, l);
            rows::initial_arm(&mut b, l);
            rows::figure_eight(&mut b, l);
            rows::state(&mut b, l, Causality::Input);
            rows::reference_inputs(&mut b, l);
            rows::mount(&mut b, l, Causality::Input);
            // Sampled-data: every output is held over the step that computed it, so no
            // input set at a communication point reaches an output before the next step.
            rows::torque(&mut b, l, Causality::Output, &[]);
            rows::tracking(&mut b, l, &[]);
            rows::redundancy_health(&mut b, l);
            rows::floors(&mut b);
        }
        Kind::Plant => {
            rows::system(&mut b, l);
            rows::initial_arm(&mut b, l);
            rows::initial_base(&mut b, l);
            rows::step_size(&mut b);
            rows::torque(&mut b, l, Causality::Input, &[]);
            rows::base_force_inputs(&mut b, l);
            rows::mount(&mut b, l, Causality::Input);
            // The outputs are re-evaluated when an input changes: the state has no direct
            // feedthrough, the reaction feels every input, what is relative to the mount the mount.
            rows::state(&mut b, l, Causality::Output);
            rows::tip(&mut b, l);
            rows::reaction(&mut b, l, &[Group::Torque, Group::BaseForce, Group::Mount]);
            rows::base_energy(&mut b, &[Group::Mount]);
            rows::mount_force(&mut b, l, Causality::Output, &[Group::Mount]);
            rows::mechanical_energy(&mut b, &[Group::Mount]);
            rows::divergence_bounds(&mut b);
            // Model Exchange (appended last, so the co-simulation interface's value references stay).
            rows::state_derivatives(&mut b, l);
        }
        Kind::Station => {
            rows::station(&mut b, l);
            rows::step_size(&mut b);
            rows::mount_force(&mut b, l, Causality::Input, &[]);
            // Its outputs are its state and its energy: nothing feeds through.
            rows::mount(&mut b, l, Causality::Output);
            rows::station_energy(&mut b);
            // Model Exchange (appended last, so the co-simulation interface's value references stay).
            rows::station_states(&mut b, l);
            rows::station_derivatives(&mut b, l);
        }
    }
    b.finish()
}
