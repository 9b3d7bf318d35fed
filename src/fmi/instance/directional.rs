//! `fmi2GetDirectionalDerivative` for Model Exchange: the exact tangent of the state
//! derivatives (and of the states as outputs) along a direction of the states and the
//! inputs, from the running model's [`Continuous::directional_derivatives`]. The knowns are
//! continuous states and real inputs; the unknowns are `der(..)` variables and state
//! outputs. Nothing here allocates unless a call is refused.

use super::super::adapter::{is_run_failure, Continuous};
use super::super::ffi::Status;
use super::super::logging::Category;
use super::super::signals::{Signals, MAX_BASE, MAX_JOINTS};
use super::super::interface::Interface;
use super::super::variables::{Access, Causality, VarType};
use super::{allowed, FmuType, Instance, Refusal};

/// The most continuous states of any kind (a state and its rate per coordinate).
const MAX_STATES: usize = 2 * (MAX_BASE + MAX_JOINTS);

/// The record of input directions every kind's inputs write into: all zero.
fn zero_signals() -> Signals {
    Signals::start(Default::default(), nalgebra::SVector::<f64, 1>::zeros())
}

/// Where a value reference sits among the continuous states.
enum Role {
    /// `der(x_k)`.
    Derivative(usize),
    /// The state `x_k` itself.
    State(usize),
    /// A real input.
    Input,
    Other,
}

fn role(interface: &Interface, vr: u32) -> Role {
    if let Some(k) = interface.derivative_index(vr) {
        return Role::Derivative(k);
    }
    if let Some(k) = interface.state_index(vr) {
        return Role::State(k);
    }
    match interface.by_reference(vr) {
        Some(v) if v.causality == Causality::Input && matches!(v.ty, VarType::Real) => Role::Input,
        _ => Role::Other,
    }
}

impl Instance {
    /// `dv_unknown = (d unknowns / d knowns) dv_known` at the current time, states and inputs
    /// (Model Exchange; refused in Co-Simulation). A state the model cannot go on from is
    /// `fmi2Discard` with the reason logged, as for `fmi2GetDerivatives`; nothing is written
    /// unless the call succeeds.
    pub fn get_directional_derivative(&mut self, unknowns: &[u32], knowns: &[u32], dv_known: &[f64], dv_unknown: &mut [f64]) -> Status {
        const FUNCTION: &str = "fmi2GetDirectionalDerivative";
        let checked = (|| -> Result<(), Refusal> {
            self.require_type(FmuType::ModelExchange)?;
            self.require(allowed::GET_DERIVATIVES)?;
            if !self.state.interface.kind.has_directional_derivative() {
                return Err("not provided by this FMU (providesDirectionalDerivative=\"false\")".into());
            }
            let interface = &self.state.interface;
            for (i, vr) in knowns.iter().enumerate() {
                if matches!(role(interface, *vr), Role::Derivative(_) | Role::Other) {
                    return Err(format!("vKnown_ref[{i}] = {vr} is neither a continuous state nor a real input"));
                }
                if !dv_known[i].is_finite() {
                    return Err(format!("dvKnown[{i}] = {} is not finite", dv_known[i]));
                }
            }
            for (i, vr) in unknowns.iter().enumerate() {
                if matches!(role(interface, *vr), Role::Input | Role::Other) {
                    return Err(format!("vUnknown_ref[{i}] = {vr} is neither a state derivative der(..) nor a continuous state"));
                }
            }
            Ok(())
        })();
        if let Err(reason) = checked {
            return self.refuse(FUNCTION, &reason);
        }
        let n = self.state_count();
        let (mut dx, mut ddx) = ([0.0; MAX_STATES], [0.0; MAX_STATES]);
        let mut du = zero_signals();
        let interface = self.state.interface.clone();
        for (vr, dv) in knowns.iter().zip(dv_known) {
            match role(&interface, *vr) {
                Role::State(k) => dx[k] += dv,
                Role::Input => {
                    if let Access::Signal { get, set } = &interface.variables[*vr as usize].access {
                        let sum = get(&du) + dv;
                        set(&mut du, sum);
                    }
                }
                Role::Derivative(_) | Role::Other => unreachable!("checked above"),
            }
        }
        let time = self.state.running.as_ref().map_or(self.state.start_time, |r| r.time());
        let evaluated = match self.continuous() {
            Ok(model) => Continuous::directional_derivatives(model, &dx[..n], &du, &mut ddx[..n]),
            Err(reason) => return self.refuse(FUNCTION, &reason),
        };
        match evaluated {
            Ok(()) => {
                for (out, vr) in dv_unknown.iter_mut().zip(unknowns) {
                    *out = match role(&interface, *vr) {
                        Role::Derivative(k) => ddx[k],
                        Role::State(k) => dx[k],
                        Role::Input | Role::Other => unreachable!("checked above"),
                    };
                }
                Status::Ok
            }
            Err(e) if is_run_failure(&e) => {
                self.log.log(Status::Discard, Category::Discard, &format!("{FUNCTION}: no derivatives at t = {time}: {e}"));
                Status::Discard
            }
            Err(e) => self.refuse(FUNCTION, &e.to_string()),
        }
    }
}
