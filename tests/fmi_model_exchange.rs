//! The plant FMU's Model Exchange interface through its C signatures: `fmi2GetDerivatives`
//! is the native forward dynamics bit for bit at random states and inputs for every arm the
//! plant is built for (planar, spatial7, planar6, a URDF arm); the `Derivatives`
//! dependencies the description declares are exactly the knowns that move a derivative; the
//! state machine refuses what FMI 2.0 forbids (wrong state, wrong interface, NULL, wrong
//! sizes, non-finite states), and a state past the divergence bounds is `fmi2Discard` with a
//! logged reason, nothing written.

use std::collections::HashSet;
use std::ffi::c_int;

use fbrms::fmi::adapter::FmuModel;
use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{EventInfo, FMI2_CO_SIMULATION, FMI2_MODEL_EXCHANGE};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::signals::FlatMount;
use fbrms::fmi::variables::Causality;
use fbrms::multibody::{forward_dynamics, planar, spatial, Coordinates, DataOf, State};
use fbrms::params::spatial::{planar6_run, spatial7_run};
use fbrms::params::AnyRunParams;
use fbrms::RunParams;
use nalgebra::SVector;

#[path = "common/fmu.rs"]
mod fmu;
use fmu::{Fmu, DISCARD, ERROR, OK};

#[path = "common/mod.rs"]
#[allow(dead_code)]
mod common;
use common::Rng;

fn ur5() -> AnyRunParams {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/params");
    let text = std::fs::read_to_string(dir.join("ur5.json")).unwrap();
    AnyRunParams::load_in(Some(&text), None, &dir).unwrap().1
}

/// A Model Exchange instance of the plant for `run`, initialized and in continuous-time mode.
fn me_plant(name: &str, run: &AnyRunParams) -> Fmu {
    me_plant_with(name, run, &[])
}

/// As [`me_plant`], with parameters set in initialization mode.
fn me_plant_with(name: &str, run: &AnyRunParams, parameters: &[(String, f64)]) -> Fmu {
    let interface = Interface::new(Kind::Plant, run).unwrap();
    let location = fmu::resources(name, Kind::Plant, run);
    let fmu = Fmu::try_instantiate_as(FMI2_MODEL_EXCHANGE, interface.guid(), Some(&location), true).unwrap();
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    for (name, v) in parameters {
        assert_eq!(fmu.try_set_real(name, *v), OK, "{}", fmu.last_message());
    }
    assert_eq!(fmi2ExitInitializationMode(fmu.c), OK, "{:?}", fmu.messages());
    let mut info = EventInfo { new_discrete_states_needed: 1, terminate_simulation: 1, nominals_of_continuous_states_changed: 1, values_of_continuous_states_changed: 1, next_event_time_defined: 1, next_event_time: 1.0 };
    assert_eq!(unsafe { fmi2NewDiscreteStates(fmu.c, &mut info) }, OK);
    assert_eq!((info.new_discrete_states_needed, info.terminate_simulation, info.next_event_time_defined), (0, 0, 0), "no events");
    assert_eq!(fmi2EnterContinuousTimeMode(fmu.c), OK);
    fmu
}

fn names(fmu: &Fmu, causality: Causality) -> Vec<String> {
    fmu.interface.variables.iter().filter(|v| v.causality == causality).map(|v| v.name.clone()).collect()
}

/// Random inputs of the plant (torque, base force, the mount's pose and velocity), set
/// through `fmi2SetReal`; returned as the native types.
fn random_inputs<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(fmu: &Fmu, rng: &mut Rng) -> (SVector<f64, NM>, SVector<f64, NB>, M::Mount) {
    let l = fmu.interface.params.run.arm_joints();
    assert_eq!(l, NM);
    let tau: SVector<f64, NM> = rng.vector(20.0);
    let force: SVector<f64, NB> = rng.vector(50.0);
    let mut pose: SVector<f64, NB> = rng.vector(0.01);
    let mut velocity: SVector<f64, NB> = rng.vector(0.05);
    if NB == 6 && NT == 2 {
        // A planar task follows a mount turning about the normal of its plane only.
        for i in [3, 4] {
            pose[i] = 0.0;
            velocity[i] = 0.0;
        }
    }
    let inputs = names(fmu, Causality::Input);
    let (tau_names, rest) = inputs.split_at(NM);
    let (force_names, mount_names) = rest.split_at(NB);
    assert!(tau_names.iter().all(|n| n.starts_with("tau[")) && force_names.iter().all(|n| n.starts_with("F_base") || n.starts_with("M_base")));
    let mut flat = FlatMount::default();
    for i in 0..NB {
        flat.pose[i] = pose[i];
        flat.velocity[i] = velocity[i];
        // The mount rows interleave pose and velocity per coordinate.
        assert_eq!(fmu.try_set_real(&mount_names[2 * i], pose[i]), OK, "{}", fmu.last_message());
        assert_eq!(fmu.try_set_real(&mount_names[2 * i + 1], velocity[i]), OK);
        assert_eq!(fmu.try_set_real(&force_names[i], force[i]), OK);
    }
    for (i, n) in tau_names.iter().enumerate() {
        assert_eq!(fmu.try_set_real(n, tau[i]), OK);
    }
    (tau, force, M::mount_from(&flat).unwrap())
}

fn random_state<const NB: usize, const NM: usize>(rng: &mut Rng, start: &[f64]) -> State<NB, NM> {
    let mut s = State { q: Coordinates { base: rng.vector(0.02), arm: rng.vector(0.8) }, qd: Coordinates { base: rng.vector(0.1), arm: rng.vector(0.5) } };
    for i in 0..NM {
        s.q.arm[i] += start[i];
    }
    s
}

fn flat_state<const NB: usize, const NM: usize>(s: &State<NB, NM>) -> Vec<f64> {
    s.q.base.iter().chain(&s.q.arm).chain(&s.qd.base).chain(&s.qd.arm).copied().collect()
}

/// `fmi2GetDerivatives` against `forward_dynamics` on the model built natively from the same
/// parameters, at 25 random states and inputs, bit for bit.
fn derivatives_match_native<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(label: &str, run: AnyRunParams) {
    let fmu = me_plant(label, &run);
    let n = 2 * (NB + NM);
    assert_eq!(fmu.interface.state_count(), n, "{label}");
    let native_run = M::run_params(run.clone()).unwrap();
    let model = M::from_params(&native_run.system).unwrap();
    let mut data = DataOf::<M, NB, NT, NM>::new();
    let mut rng = Rng::new(0x5eed ^ n as u64);
    let (mut x0, mut dx) = (vec![0.0; n], vec![0.0; n]);
    assert_eq!(unsafe { fmi2GetContinuousStates(fmu.c, x0.as_mut_ptr(), n) }, OK);
    for k in 0..25 {
        let (tau, force, mount) = random_inputs::<M, NB, NT, NM>(&fmu, &mut rng);
        let state = random_state::<NB, NM>(&mut rng, &native_run.initial_arm_angles);
        let x = flat_state(&state);
        assert_eq!(fmi2SetTime(fmu.c, 0.01 * f64::from(k)), OK);
        assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), n) }, OK, "{}", fmu.last_message());
        assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), n) }, OK, "{label}: {}", fmu.last_message());
        let qdd = forward_dynamics(&model, &mut data, &state, &tau, &force, &mount).unwrap();
        let native: Vec<f64> = state.qd.base.iter().chain(&state.qd.arm).chain(&qdd.base).chain(&qdd.arm).copied().collect();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&dx), bits(&native), "{label}, state {k}");
        let mut back = vec![0.0; n];
        assert_eq!(unsafe { fmi2GetContinuousStates(fmu.c, back.as_mut_ptr(), n) }, OK);
        assert_eq!(bits(&back), bits(&x));
        // The der(..) variables read the same numbers.
        let der_names: Vec<String> = fmu.interface.variables.iter().filter(|v| v.derivative_of.is_some()).map(|v| v.name.clone()).collect();
        assert_eq!(der_names.len(), n);
        for (i, name) in der_names.iter().enumerate() {
            assert_eq!(fmu.real(name).to_bits(), dx[i].to_bits(), "{label} {name}");
        }
    }
    assert!(x0.iter().all(|v| v.is_finite()));
}

#[test]
fn derivatives_are_the_native_forward_dynamics_bit_for_bit() {
    derivatives_match_native::<planar::Model<3>, 3, 2, 3>("me-planar", RunParams::default().into());
    derivatives_match_native::<spatial::Model<3, 7>, 6, 3, 7>("me-spatial7", spatial7_run().into());
    derivatives_match_native::<spatial::Model<2, 3>, 6, 2, 3>("me-planar6", planar6_run().into());
    let ur5 = ur5();
    assert_eq!((ur5.arm_joints(), ur5.task_rows()), (6, 3));
    derivatives_match_native::<spatial::Model<3, 6>, 6, 3, 6>("me-ur5", ur5);
}

/// The `dependencies` of each `ModelStructure/Derivatives` entry, as the names they cite.
fn declared(interface: &Interface) -> Vec<(String, HashSet<String>)> {
    let xml = interface.model_description_xml();
    let section = &xml[xml.find("<Derivatives>").unwrap()..xml.find("</Derivatives>").unwrap()];
    section
        .split("<Unknown ")
        .skip(1)
        .map(|u| {
            let attr = |name: &str| {
                let start = u.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                u[start..start + u[start..].find('"').unwrap()].to_string()
            };
            let index: usize = attr("index").parse().unwrap();
            let cited = attr("dependencies").split_whitespace().map(|i| interface.variables[i.parse::<usize>().unwrap() - 1].name.clone()).collect();
            (interface.variables[index - 1].name.clone(), cited)
        })
        .collect()
}

/// Which derivatives move when one known (a state or an input) moves a little, at a random
/// state and inputs: never one the declared dependencies leave out, and, with damping on
/// every base coordinate (a parameter the master may set, so the structure must allow for
/// it: the default planar base has none, and then no translational rate reaches an
/// acceleration), exactly the ones they name.
fn dependencies_are_exact<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(label: &str, run: AnyRunParams) {
    let diagonal_damping = |fmu: &Fmu| -> Vec<(String, f64)> {
        (1..=NB).map(|i| [format!("D_b[{i}]"), format!("D_b[{i},{i}]")]).filter_map(|names| names.into_iter().find(|n| fmu.interface.by_name(n).is_some())).map(|n| (n, 150.0)).collect()
    };
    let probe = me_plant(label, &run);
    let damping = diagonal_damping(&probe);
    assert_eq!(damping.len(), NB, "{label}: {damping:?}");
    for (damped, parameters) in [(false, vec![]), (true, damping)] {
        dependencies_hold::<M, NB, NT, NM>(&format!("{label}{}", if damped { "-damped" } else { "" }), &run, &parameters, damped);
    }
}

fn dependencies_hold<M: FmuModel<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(label: &str, run: &AnyRunParams, parameters: &[(String, f64)], exact: bool) {
    let run = run.clone();
    let fmu = me_plant_with(label, &run, parameters);
    let n = 2 * (NB + NM);
    let declared = declared(&fmu.interface);
    assert_eq!(declared.len(), n);
    let mut rng = Rng::new(17);
    random_inputs::<M, NB, NT, NM>(&fmu, &mut rng);
    let native_run = M::run_params(run).unwrap();
    let x = flat_state(&random_state::<NB, NM>(&mut rng, &native_run.initial_arm_angles));
    let derivatives = |x: &[f64]| {
        let mut dx = vec![0.0; n];
        assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), n) }, OK);
        assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), n) }, OK, "{}", fmu.last_message());
        dx
    };
    let base = derivatives(&x);
    let states: Vec<String> = fmu.interface.variables.iter().filter_map(|v| v.derivative_of).map(|vr| fmu.interface.variables[vr as usize].name.clone()).collect();
    let moved_by = |dx: &[f64]| -> Vec<bool> { dx.iter().zip(&base).map(|(a, b)| a != b).collect() };
    let mut knowns: Vec<(String, Vec<bool>)> = Vec::new();
    for (i, name) in states.iter().enumerate() {
        let mut y = x.clone();
        y[i] += 1e-6;
        knowns.push((name.clone(), moved_by(&derivatives(&y))));
    }
    derivatives(&x);
    for name in names(&fmu, Causality::Input) {
        let v = fmu.real(&name);
        assert_eq!(fmu.try_set_real(&name, v + 1e-6), OK);
        let mut dx = vec![0.0; n];
        assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), n) }, OK);
        knowns.push((name.clone(), moved_by(&dx)));
        assert_eq!(fmu.try_set_real(&name, v), OK);
    }
    for (k, (derivative, cited)) in declared.iter().enumerate() {
        let moving: HashSet<String> = knowns.iter().filter(|(_, moved)| moved[k]).map(|(name, _)| name.clone()).collect();
        assert!(moving.is_subset(cited), "{label}: {derivative} moves with {:?}, which it does not declare", moving.difference(cited).collect::<Vec<_>>());
        if exact {
            assert_eq!(&moving, cited, "{label}: {derivative}'s declared dependencies against what moves it");
        }
    }
}

#[test]
fn the_declared_derivative_dependencies_are_exact() {
    dependencies_are_exact::<planar::Model<3>, 3, 2, 3>("dep-planar", RunParams::default().into());
    dependencies_are_exact::<spatial::Model<3, 7>, 6, 3, 7>("dep-spatial7", spatial7_run().into());
}

#[test]
fn a_state_past_the_divergence_bounds_is_discarded_with_its_reason() {
    let fmu = me_plant("me-diverged", &RunParams::default().into());
    let n = fmu.interface.state_count();
    let mut x = vec![0.0; n];
    assert_eq!(unsafe { fmi2GetContinuousStates(fmu.c, x.as_mut_ptr(), n) }, OK);
    x[0] = 2.0; // 2 m of base translation, the bound is 1 m.
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), n) }, OK);
    let mut dx = vec![f64::NAN; n];
    assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), n) }, DISCARD);
    assert!(fmu.last_message().contains("base translation 2 m exceeds the bound 1 m"), "{}", fmu.last_message());
    assert!(dx.iter().all(|v| v.is_nan()), "nothing is written on a discard");
    // The master may go back: a good state evaluates again.
    x[0] = 0.0;
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), n) }, OK);
    assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), n) }, OK);
    assert!(dx.iter().all(|v| v.is_finite()));
    // A non-finite state is refused, the states left as they were.
    let mut bad = x.clone();
    bad[3] = f64::NAN;
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, bad.as_ptr(), n) }, ERROR);
    assert!(fmu.last_message().contains("x[3] = NaN"), "{}", fmu.last_message());
    let mut back = vec![0.0; n];
    assert_eq!(unsafe { fmi2GetContinuousStates(fmu.c, back.as_mut_ptr(), n) }, OK);
    assert_eq!(back, x);
}

#[test]
fn the_state_machine_refuses_what_fmi_forbids() {
    let plant = Interface::default_of(Kind::Plant);
    let n = plant.state_count();
    let run: AnyRunParams = RunParams::default().into();
    assert_eq!(n, 12);
    // Only the kinds with continuous states provide Model Exchange (the plant, the station,
    // the closed loop: tests/fmi_loop_exchange.rs); the controller has none.
    assert!(!Kind::Controller.has_model_exchange());
    for kind in Kind::ALL.into_iter().filter(|k| !k.has_model_exchange()) {
        let guid = Interface::default_of(kind).guid().to_string();
        let refused = Fmu::try_instantiate_as(FMI2_MODEL_EXCHANGE, &guid, Some("file:///tmp"), true).err().unwrap();
        assert!(refused.contains("provides Co-Simulation only"), "{refused}");
    }
    assert!(Fmu::try_instantiate_as(7, plant.guid(), Some("file:///tmp"), true).is_err());

    let fmu = Fmu::try_instantiate_as(FMI2_MODEL_EXCHANGE, plant.guid(), Some(&fmu::resources("me-states", Kind::Plant, &run)), true).unwrap();
    let mut x = vec![0.0; n];
    let mut ok_nominals = vec![0.0; n];
    assert_eq!(unsafe { fmi2GetNominalsOfContinuousStates(fmu.c, ok_nominals.as_mut_ptr(), n) }, OK, "allowed when instantiated");
    assert!(ok_nominals.iter().all(|v| *v == 1.0));
    assert_eq!(unsafe { fmi2GetContinuousStates(fmu.c, x.as_mut_ptr(), n) }, ERROR, "not before initialization");
    assert_eq!(fmi2SetTime(fmu.c, 0.0), ERROR);
    assert!(fmu.last_message().contains("not allowed in state instantiated"), "{}", fmu.last_message());
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    // In initialization mode the initial states and derivatives can be read.
    assert_eq!(unsafe { fmi2GetContinuousStates(fmu.c, x.as_mut_ptr(), n) }, OK, "{}", fmu.last_message());
    assert_eq!(x[4], RunParams::default().initial_arm_angles[1], "q_m[2] starts at q_m_start[2]");
    let mut dx = vec![0.0; n];
    assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), n) }, OK);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
    // Event mode: states cannot be set, the co-simulation step does not exist.
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), n) }, ERROR);
    assert!(fmu.last_message().contains("not allowed in state event mode"), "{}", fmu.last_message());
    assert_eq!(fmi2DoStep(fmu.c, 0.0, 1e-3, 1), ERROR);
    assert!(fmu.last_message().contains("a Co-Simulation function; this instance was instantiated for Model Exchange"), "{}", fmu.last_message());
    assert_eq!(fmi2CompletedIntegratorStep_checked(&fmu), ERROR, "only in continuous-time mode");
    assert_eq!(fmi2EnterContinuousTimeMode(fmu.c), OK);
    // NULL pointers and wrong sizes.
    assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, std::ptr::null_mut(), n) }, ERROR);
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, std::ptr::null(), n) }, ERROR);
    assert_eq!(unsafe { fmi2GetContinuousStates(fmu.c, x.as_mut_ptr(), n - 1) }, ERROR);
    assert!(fmu.last_message().contains("this FMU has 12 continuous states"), "{}", fmu.last_message());
    assert_eq!(unsafe { fmi2NewDiscreteStates(fmu.c, std::ptr::null_mut()) }, ERROR);
    assert_eq!(unsafe { fmi2CompletedIntegratorStep(fmu.c, 1, std::ptr::null_mut(), std::ptr::null_mut()) }, ERROR);
    // No event indicators: 0 asked (any pointer, NULL too) is fine, more is refused.
    assert_eq!(unsafe { fmi2GetEventIndicators(fmu.c, std::ptr::null_mut(), 0) }, OK);
    let mut z = [0.0; 1];
    assert_eq!(unsafe { fmi2GetEventIndicators(fmu.c, z.as_mut_ptr(), 1) }, ERROR);
    assert_eq!(fmi2CompletedIntegratorStep_checked(&fmu), OK);
    assert_eq!(fmi2SetTime(fmu.c, f64::NAN), ERROR);
    assert!(fmu.last_message().contains("time must be finite"), "{}", fmu.last_message());
    // Parameters stay fixed, der(..) is never set, inputs are.
    assert_eq!(fmu.try_set_real("m_base", 1.0), ERROR);
    assert_eq!(fmu.try_set_real("der(qd_m[1])", 1.0), ERROR);
    assert!(fmu.last_message().contains("state derivative"), "{}", fmu.last_message());
    assert_eq!(fmu.try_set_real("tau[1]", 1.0), OK);
    // A saved state of this instance restores here, not into a co-simulation instance.
    let saved = fmu.get_state();
    let cs = Fmu::try_instantiate_as(FMI2_CO_SIMULATION, plant.guid(), Some(&fmu::resources("me-states-cs", Kind::Plant, &run)), true).unwrap();
    assert_eq!(unsafe { fmi2SetFMUstate(cs.c, saved) }, ERROR);
    assert!(cs.last_message().contains("saved by a Model Exchange instance"), "{}", cs.last_message());
    assert_eq!(unsafe { fmi2SetFMUstate(fmu.c, saved) }, OK);
    // Model Exchange functions on a co-simulation instance.
    assert_eq!(unsafe { fmi2GetNominalsOfContinuousStates(cs.c, x.as_mut_ptr(), n) }, ERROR);
    assert!(cs.last_message().contains("a Model Exchange function; this instance was instantiated for Co-Simulation"), "{}", cs.last_message());
    let mut saved = saved;
    assert_eq!(unsafe { fmi2FreeFMUstate(fmu.c, &mut saved) }, OK);
    assert_eq!(fmi2EnterEventMode(fmu.c), OK);
    assert_eq!(fmi2Terminate(fmu.c), OK);
    assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), n) }, OK, "readable after terminating");
    assert_eq!(fmi2SetTime(fmu.c, 1.0), ERROR);
}

#[allow(non_snake_case)]
fn fmi2CompletedIntegratorStep_checked(fmu: &Fmu) -> c_int {
    let (mut enter, mut terminate) = (7, 7);
    let status = unsafe { fmi2CompletedIntegratorStep(fmu.c, 1, &mut enter, &mut terminate) };
    if status == OK {
        assert_eq!((enter, terminate), (0, 0));
    }
    status
}
