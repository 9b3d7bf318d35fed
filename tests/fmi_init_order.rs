//! Masters that initialise the FMUs in their own order (issue 17, item 4): the controller
//! exits initialisation whatever has reached its inputs (a sequential container initialising
//! it before the plant leaves them at zero, a straight arm), shows the sample of the inputs
//! as they stand when it can judge them and zero otherwise, and judges the measured state at
//! each step, a state it cannot judge being `fmi2Discard` with the reason. Every kind exits
//! initialisation with every input at zero; and a Gauss-Seidel run does not depend on the
//! order or on what the controller was shown before its first step, bit for bit.

use fbrms::fmi::exports::{fmi2EnterInitializationMode, fmi2ExitInitializationMode, fmi2GetBooleanStatus, fmi2SetInteger, fmi2SetupExperiment};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::variables::{Causality, VarType};
use fbrms::{Law, RunParams};

#[path = "common/fmu.rs"]
mod fmu;
use fmu::{state_names, torque_names};
use fmu::{resources, Fmu, DISCARD, OK};

const WARNING: i32 = fbrms::fmi::ffi::Status::Warning as i32;

fn instance(kind: Kind, label: &str, logging_on: bool) -> Fmu {
    let params = RunParams::default();
    let interface = Interface::new(kind, &params).unwrap();
    Fmu::instantiate(&interface, &resources(&format!("init-order-{label}-{}", kind.name()), kind, &params), logging_on)
}

/// The names of `fmu`'s real variables of `causality`.
fn names_of(fmu: &Fmu, causality: Causality) -> Vec<String> {
    fmu.interface.variables.iter().filter(|v| v.causality == causality && matches!(v.ty, VarType::Real)).map(|v| v.name.clone()).collect()
}

/// Set up from t = 0 to `stop`, in initialization mode, the integer parameters `ints` set.
fn enter(fmu: &Fmu, ints: &[(&str, i32)], stop: f64) {
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 1, stop), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    fmu.set_ints(ints);
}

/// Every real input of `fmu` set to zero (what a master that has not connected them yet leaves).
fn zero_inputs(fmu: &Fmu) {
    for name in names_of(fmu, Causality::Input) {
        assert_eq!(fmu.try_set_real(&name, 0.0), OK, "{name}: {}", fmu.last_message());
    }
}

fn exit(fmu: &Fmu) -> i32 {
    fmi2ExitInitializationMode(fmu.c)
}

fn terminated(fmu: &Fmu) -> bool {
    let mut value = 0;
    assert_eq!(unsafe { fmi2GetBooleanStatus(fmu.c, 3, &mut value) }, OK, "{}", fmu.last_message());
    value != 0
}

const CONTROLLER_DIAGNOSTICS: [&str; 4] = ["tracking_error", "x_ref", "y_ref", "redundancy_health"];

#[test]
fn the_controller_exits_initialisation_with_its_inputs_at_zero_and_shows_zero_torque() {
    for law in Law::ALL {
        let zeroed = instance(Kind::Controller, &format!("zero-{}", law.name()), true);
        enter(&zeroed, &[("controller", law.code())], 1.0);
        zero_inputs(&zeroed);
        // Initial unknowns can be read in initialization mode too, without an error.
        assert_eq!(zeroed.try_get_real("tau[1]"), (OK, 0.0), "{law}: {}", zeroed.last_message());
        assert_eq!(exit(&zeroed), OK, "{law}: {:?}", zeroed.messages());
        // The state-dependent outputs are zero; the reference does not depend on the state,
        // and is the figure-eight's at t = 0 as the controller at its start values shows it.
        for name in torque_names(3).iter().map(String::as_str).chain(["tracking_error", "redundancy_health"]) {
            assert_eq!(zeroed.real(name).to_bits(), 0.0f64.to_bits(), "{law}: {name}");
        }
        let at_start = instance(Kind::Controller, &format!("start-{}", law.name()), false).start(&[], &[("controller", law.code())], 1.0);
        for name in ["x_ref", "y_ref"] {
            assert_eq!(zeroed.real(name), at_start.real(name), "{law}: {name}");
        }
        assert!(zeroed.real("x_ref").hypot(zeroed.real("y_ref")) > 0.1, "the reference is the figure-eight's, not a zero input");
        // And the master is told why, in the warning category (logging on).
        let sink = zeroed.sink.0.lock().unwrap();
        let warning = sink.iter().find(|(status, _, _)| *status == WARNING).unwrap_or_else(|| panic!("{law}: no warning in {sink:?}"));
        assert_eq!(warning.1, "logStatusWarning");
        assert!(warning.2.contains("kinematic singularity at t = 0"), "{law}: {}", warning.2);
    }
}

#[test]
fn on_a_valid_state_the_controller_shows_its_sample_the_closed_loops_initial_torque() {
    // The closed loop starts with its base deflected; the controller is shown that state in
    // initialisation. Its outputs then are the torque the closed loop holds over its first
    // step, and the ones its own first step computes (on the controller itself, not on the
    // copy initialisation used).
    for law in Law::ALL {
        let label = format!("valid-{}", law.name());
        let closed = instance(Kind::ClosedLoop, &label, false).start(&[("q_b_start[1]", 0.01), ("q_b_start[3]", -0.003)], &[("controller", law.code())], 1.0);
        let controller = instance(Kind::Controller, &label, true);
        enter(&controller, &[("controller", law.code())], 1.0);
        for name in state_names(3) {
            assert_eq!(controller.try_set_real(&name, closed.real(&name)), OK);
        }
        assert_eq!(exit(&controller), OK, "{law}: {:?}", controller.messages());
        let torques = torque_names(3);
        let names: Vec<&str> = torques.iter().map(String::as_str).chain(CONTROLLER_DIAGNOSTICS).collect();
        let shown = controller.bits(&names);
        assert_eq!(shown, closed.bits(&names), "{law}: {names:?}");
        assert!(controller.real("tau[1]").abs() > 1.0, "{law}: a real torque, not zero: {}", controller.real("tau[1]"));
        assert!(controller.real("redundancy_health") > 0.0, "{law}");
        assert!(controller.sink.0.lock().unwrap().iter().all(|(status, _, _)| *status != WARNING), "{law}: nothing to warn about: {:?}", controller.messages());
        assert_eq!(controller.step(0.0, 1e-3), OK);
        assert_eq!(controller.bits(&names), shown, "{law}: the first step's sample is the one shown");
    }
}

/// The controller initialised at `state` (values by name over the start values), then
/// stepped once without any other input: `fmi2Discard` with the reason in the log, the
/// outputs finite, the run over.
fn first_step_discards(label: &str, law: Law, state: &[(&str, f64)]) {
    let controller = instance(Kind::Controller, &format!("discard-{label}-{}", law.name()), false);
    enter(&controller, &[("controller", law.code())], 1.0);
    controller.set_reals(state);
    assert_eq!(exit(&controller), OK, "{label} {law}: {:?}", controller.messages());
    assert_eq!(controller.step(0.0, 1e-3), DISCARD, "{label} {law}: {:?}", controller.messages());
    let sink = controller.sink.0.lock().unwrap();
    let (status, category, text) = sink.last().expect("the discard is logged").clone();
    drop(sink);
    assert_eq!((status, category.as_str()), (DISCARD, "logStatusDiscard"), "{label} {law}");
    assert!(text.contains("fmi2DoStep") && text.contains("kinematic singularity at t = 0"), "{label} {law}: {text}");
    assert!(terminated(&controller), "{label} {law}: the master is asked to stop");
    for name in names_of(&controller, Causality::Output) {
        let (status, value) = controller.try_get_real(&name);
        assert_eq!(status, OK, "{label} {law}: {name}: {}", controller.last_message());
        assert!(value.is_finite(), "{label} {law}: {name} = {value}");
    }
    assert_eq!(controller.real("tau[1]"), 0.0, "{label} {law}: the zero torque of initialisation is held");
    // The run cannot go on.
    assert_ne!(controller.step(1e-3, 1e-3), OK);
}

#[test]
fn the_first_step_judges_the_measured_state_a_singular_one_is_discarded_with_the_reason() {
    for law in Law::ALL {
        // Never connected: every state input still zero, the arm straight (at its full reach).
        let zero: Vec<(String, f64)> = state_names(3).into_iter().map(|n| (n, 0.0)).collect();
        let zero: Vec<(&str, f64)> = zero.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        first_step_discards("straight", law, &zero);
        // Folded back on itself: the joints on one line again, at the inner edge of the reach.
        first_step_discards("folded", law, &[("q_m[1]", 0.3), ("q_m[2]", std::f64::consts::PI), ("q_m[3]", 0.0)]);
    }
}

#[test]
fn a_state_set_before_the_first_step_is_judged_there_not_at_initialisation() {
    // Initialised on a singular state, the controller steps on the valid state the master
    // sets before the first step, and the reverse: valid at initialisation, singular at
    // the first step, is discarded.
    let controller = instance(Kind::Controller, "judged-late", false);
    enter(&controller, &[], 1.0);
    zero_inputs(&controller);
    assert_eq!(exit(&controller), OK, "{:?}", controller.messages());
    let closed = instance(Kind::ClosedLoop, "judged-late", false).start(&[], &[], 1.0);
    for name in state_names(3) {
        assert_eq!(controller.try_set_real(&name, closed.real(&name)), OK);
    }
    assert_eq!(controller.step(0.0, 1e-3), OK, "{}", controller.last_message());
    assert_eq!(controller.real("tau[1]").to_bits(), closed.real("tau[1]").to_bits());

    let valid_first = instance(Kind::Controller, "singular-late", false).start(&[("q_b[1]", 0.01)], &[], 1.0);
    assert!(valid_first.real("tau[1]") != 0.0 && valid_first.real("redundancy_health") > 0.0);
    for name in state_names(3) {
        assert_eq!(valid_first.try_set_real(&name, 0.0), OK);
    }
    assert_eq!(valid_first.step(0.0, 1e-3), DISCARD, "{:?}", valid_first.messages());
    assert!(valid_first.last_message().contains("kinematic singularity at t = 0"), "{}", valid_first.last_message());
}

#[test]
fn every_kind_exits_initialisation_with_every_input_at_zero() {
    // (kind, law, reference source): the audit of initialisation judging inputs it has not
    // been given. The plant and the station start from their parameters; the closed loop
    // too, its external reference (zero here: the shoulder) judged by its controller at
    // each step as any reference is.
    let cases: [(Kind, Option<(i32, i32)>); 8] = [
        (Kind::ClosedLoop, Some((Law::Lqr.code(), 0))),
        (Kind::ClosedLoop, Some((Law::Lqr.code(), 1))),
        (Kind::ClosedLoop, Some((Law::None.code(), 1))),
        (Kind::Controller, Some((Law::Lqr.code(), 0))),
        (Kind::Controller, Some((Law::Lqr.code(), 1))),
        (Kind::Controller, Some((Law::Coupled.code(), 1))),
        (Kind::Plant, None),
        (Kind::Station, None),
    ];
    for (i, (kind, law_and_source)) in cases.into_iter().enumerate() {
        let fmu = instance(kind, &format!("every-{i}"), false);
        enter(&fmu, &[], 1.0);
        if let Some((law, source)) = law_and_source {
            let vrs = [fmu.vr("controller"), fmu.vr("reference_source")];
            assert_eq!(unsafe { fmi2SetInteger(fmu.c, vrs.as_ptr(), 2, [law, source].as_ptr()) }, OK);
        }
        zero_inputs(&fmu);
        assert_eq!(exit(&fmu), OK, "{kind:?} {law_and_source:?}: {:?}", fmu.messages());
        for name in names_of(&fmu, Causality::Output) {
            let (status, value) = fmu.try_get_real(&name);
            assert!(status == OK && value.is_finite(), "{kind:?} {law_and_source:?}: {name} = {value}: {}", fmu.last_message());
        }
    }
}

/// How a master brings the controller and the plant out of initialisation.
#[derive(Clone, Copy, Debug)]
enum Order {
    /// The plant first, its state outputs set on the controller before the controller exits
    /// initialisation (what the controller's start values amount to).
    PlantFirst,
    /// The controller first, with every input at zero (nothing connected yet), then the plant.
    ControllerFirstAtZero,
    /// The controller first, shown a valid state that is not the plant's (a deflected base
    /// moving), then the plant: the first step must not remember it.
    ControllerFirstElsewhere,
}

/// The Gauss-Seidel pair under `law` initialised in `order`, run for `seconds` at 1 ms: at
/// every communication point once the controller has stepped, the bits of every plant
/// output and every controller output.
fn gauss_seidel_run(law: Law, order: Order, seconds: f64) -> Vec<Vec<u64>> {
    let label = format!("gs-{order:?}-{}", law.name());
    let controller = instance(Kind::Controller, &label, false);
    let plant = instance(Kind::Plant, &label, false);
    let (states, torques) = (state_names(3), torque_names(3));
    let law_parameter = [("controller", law.code())];
    match order {
        Order::PlantFirst => {
            enter(&plant, &[], seconds);
            assert_eq!(exit(&plant), OK);
            enter(&controller, &law_parameter, seconds);
            for name in &states {
                assert_eq!(controller.try_set_real(name, plant.real(name)), OK);
            }
            assert_eq!(exit(&controller), OK, "{:?}", controller.messages());
        }
        Order::ControllerFirstAtZero | Order::ControllerFirstElsewhere => {
            enter(&controller, &law_parameter, seconds);
            zero_inputs(&controller);
            if let Order::ControllerFirstElsewhere = order {
                controller.set_reals(&[("q_b[1]", 0.01), ("q_b[3]", -0.004), ("qd_b[2]", 0.03), ("q_m[1]", 1.0), ("q_m[2]", -0.8), ("q_m[3]", 0.6), ("qd_m[1]", 0.2)]);
            }
            assert_eq!(exit(&controller), OK, "{:?}", controller.messages());
            if let Order::ControllerFirstElsewhere = order {
                assert!(controller.real("tau[1]") != 0.0, "a valid state: its sample is shown");
            }
            enter(&plant, &[], seconds);
            zero_inputs(&plant);
            assert_eq!(exit(&plant), OK);
        }
    }
    let outputs: Vec<(&Fmu, Vec<String>)> = vec![(&plant, names_of(&plant, Causality::Output)), (&controller, names_of(&controller, Causality::Output))];
    let mut series = Vec::new();
    let h = 1e-3;
    for k in 0..(seconds / h).round() as u64 {
        let (t, next) = (k as f64 * h, (k + 1) as f64 * h);
        for name in &states {
            assert_eq!(controller.try_set_real(name, plant.real(name)), OK);
        }
        assert_eq!(controller.step(t, next - t), OK, "{law} {order:?} step {k}: {}", controller.last_message());
        for name in &torques {
            assert_eq!(plant.try_set_real(name, controller.real(name)), OK);
        }
        series.push(outputs.iter().flat_map(|(fmu, names)| names.iter().map(|n| fmu.real(n).to_bits())).collect());
        assert_eq!(plant.step(t, next - t), OK, "{law} {order:?} step {k}: {}", plant.last_message());
    }
    series.push(names_of(&plant, Causality::Output).iter().map(|n| plant.real(n).to_bits()).collect());
    series
}

#[test]
fn a_master_that_initialises_the_controller_first_runs_the_gauss_seidel_scenario_bit_for_bit() {
    let seconds = 3.0;
    for law in Law::ALL {
        let today = gauss_seidel_run(law, Order::PlantFirst, seconds);
        assert_eq!(today.len(), 3001);
        // The run moves: the torque and the base do not sit at their first values.
        assert!(today.iter().any(|row| row != &today[0]), "{law}");
        for order in [Order::ControllerFirstAtZero, Order::ControllerFirstElsewhere] {
            let other = gauss_seidel_run(law, order, seconds);
            let first_difference = today.iter().zip(&other).position(|(a, b)| a != b);
            assert_eq!(first_difference, None, "{law} {order:?}: the runs part at communication point {first_difference:?}");
        }
    }
}

/// How a master brings the plant and the station out of initialisation.
#[derive(Clone, Copy, Debug)]
enum PairOrder {
    /// The station first, its mount outputs set on the plant before the plant exits.
    StationFirst,
    /// The plant first with every input at zero (the station's mount not connected yet).
    PlantFirstAtZero,
}

/// The plant and a station module that starts displaced (the mount away from the inertial
/// origin and turned) under a Gauss-Seidel master at 1 ms initialised in `order`: the bits of
/// every output of both at every communication point.
fn plant_station_run(kind: Kind, ints: &[(&str, i32)], order: PairOrder, seconds: f64) -> Vec<Vec<u64>> {
    let label = format!("pair-{order:?}-{}-{ints:?}", kind.name());
    let plant = instance(kind, &label, false);
    let station = instance(Kind::Station, &label, false);
    let displaced = [("q_station_start[1]", 0.05), ("q_station_start[2]", -0.03), ("q_station_start[3]", 0.01)];
    let mount: Vec<String> = names_of(&station, Causality::Output).into_iter().filter(|n| n.starts_with("mount_")).collect();
    assert_eq!(mount.len(), 6, "{mount:?}");
    let force: Vec<String> = names_of(&station, Causality::Input);
    let enter_station = || {
        enter(&station, &[], seconds);
        station.set_reals(&displaced);
        assert_eq!(exit(&station), OK, "{:?}", station.messages());
    };
    match order {
        PairOrder::StationFirst => {
            enter_station();
            enter(&plant, ints, seconds);
            for name in &mount {
                assert_eq!(plant.try_set_real(name, station.real(name)), OK);
            }
            assert_eq!(exit(&plant), OK);
        }
        PairOrder::PlantFirstAtZero => {
            enter(&plant, ints, seconds);
            zero_inputs(&plant);
            assert_eq!(exit(&plant), OK);
            enter_station();
        }
    }
    let outputs: Vec<(&Fmu, Vec<String>)> = vec![(&plant, names_of(&plant, Causality::Output)), (&station, names_of(&station, Causality::Output))];
    let mut series = Vec::new();
    let h = 1e-3;
    for k in 0..(seconds / h).round() as u64 {
        let (t, next) = (k as f64 * h, (k + 1) as f64 * h);
        for name in &mount {
            assert_eq!(plant.try_set_real(name, station.real(name)), OK);
        }
        for name in &force {
            assert_eq!(station.try_set_real(name, plant.real(name)), OK);
        }
        series.push(outputs.iter().flat_map(|(fmu, names)| names.iter().map(|n| fmu.real(n).to_bits())).collect());
        assert_eq!(plant.step(t, next - t), OK, "{order:?} step {k}: {}", plant.last_message());
        assert_eq!(station.step(t, next - t), OK, "{order:?} step {k}: {}", station.last_message());
    }
    series
}

/// The plant's start state is relative to the mount as it first knows it: a master that
/// initialises the plant before the station's mount output has reached it runs the pair to
/// the same bits as one that initialises the station first; the base starts at its start
/// deflection from the displaced mount.
#[test]
fn a_master_that_initialises_the_plant_before_the_station_runs_the_pair_bit_for_bit() {
    let seconds = 1.0;
    let today = plant_station_run(Kind::Plant, &[], PairOrder::StationFirst, seconds);
    let other = plant_station_run(Kind::Plant, &[], PairOrder::PlantFirstAtZero, seconds);
    assert_eq!(today.len(), 1000);
    assert!(today.iter().any(|row| row != &today[0]), "the pair moves");
    let first_difference = today.iter().zip(&other).position(|(a, b)| a != b);
    assert_eq!(first_difference, None, "the orders part at communication point {first_difference:?}");
    // The base starts on the displaced mount (q_b_start is zero: the base at the mount).
    let plant = instance(Kind::Plant, "pair-start", false);
    enter(&plant, &[], seconds);
    zero_inputs(&plant);
    assert_eq!(exit(&plant), OK);
    assert_eq!(plant.real("q_b[1]"), 0.0);
    for (name, v) in [("mount_x", 0.05), ("mount_y", -0.03), ("mount_theta", 0.01)] {
        assert_eq!(plant.try_set_real(name, v), OK);
    }
    assert_eq!((plant.real("q_b[1]"), plant.real("q_b[2]"), plant.real("q_b[3]")), (0.05, -0.03, 0.01), "placed on the mount before the first step");
    assert_eq!(plant.real("base_energy"), 0.0, "no deflection");
    assert_eq!(plant.step(0.0, 1e-3), OK);
    let moved_to = plant.real("q_b[1]");
    assert_eq!(plant.try_set_real("mount_x", 0.0), OK);
    assert_eq!(plant.real("q_b[1]").to_bits(), moved_to.to_bits(), "the state stays");
    assert!(plant.real("base_energy") > 0.0, "after the first step the mount moves the springs' far end, not the base");
}

/// The closed loop on the displaced station, as the plant: its start (the base at its start
/// deflection from the mount, the figure-eight centred on the tip in the mount's frame, the
/// controller's first sample and memory) is built on the mount as it stands before the
/// first step, so initialising the loop before the station's mount output has reached it
/// runs to the same bits, for the laws with memory (LQR's Riccati tracker, COUPLED's
/// null-space basis) and without.
#[test]
fn a_master_that_initialises_the_closed_loop_before_the_station_runs_it_bit_for_bit() {
    // Short: the start is what the orders could part on (the displaced light station swings
    // the tracking loop's base past its rotation bound after about 0.19 s).
    let seconds = 0.15;
    for law in [Law::None, Law::Mbdf, Law::Lqr, Law::Coupled] {
        let ints = [("controller", law.code())];
        let today = plant_station_run(Kind::ClosedLoop, &ints, PairOrder::StationFirst, seconds);
        let other = plant_station_run(Kind::ClosedLoop, &ints, PairOrder::PlantFirstAtZero, seconds);
        assert_eq!(today.len(), 150);
        assert!(today.iter().any(|row| row != &today[0]), "the loop moves");
        let first_difference = today.iter().zip(&other).position(|(a, b)| a != b);
        assert_eq!(first_difference, None, "{}: the orders part at communication point {first_difference:?}", law.name());
    }
    // After the first step a mount input moves the springs' far end, not the loop's start.
    let lp = instance(Kind::ClosedLoop, "loop-start", false);
    enter(&lp, &[], seconds);
    zero_inputs(&lp);
    assert_eq!(exit(&lp), OK);
    let tip_at_zero = (lp.real("x_E"), lp.real("y_E"));
    for (name, v) in [("mount_x", 0.05), ("mount_y", -0.03), ("mount_theta", 0.01)] {
        assert_eq!(lp.try_set_real(name, v), OK);
    }
    assert_eq!((lp.real("q_b[1]"), lp.real("q_b[2]"), lp.real("q_b[3]")), (0.05, -0.03, 0.01), "placed on the mount before the first step");
    assert_eq!(lp.real("base_energy"), 0.0, "no deflection");
    assert!((lp.real("x_E") - tip_at_zero.0).abs() > 0.01, "the tip moved with the mount");
    assert!(lp.real("tracking_error") < 1e-12, "the reference moved with it: {}", lp.real("tracking_error"));
    assert_eq!(lp.step(0.0, 1e-3), OK);
    let moved_to = lp.real("q_b[1]");
    assert_eq!(lp.try_set_real("mount_x", 0.0), OK);
    assert_eq!(lp.real("q_b[1]").to_bits(), moved_to.to_bits(), "the state stays");
    assert!(lp.real("base_energy") > 0.0, "after the first step the mount moves the springs' far end");
}

/// An external reference is an input like the measured state: the controller and the
/// closed loop exit initialisation whatever it is (at zero, or beyond reach), and each
/// sample judges it, one out of reach being `fmi2Discard` naming the point; a reachable
/// one set before the first step runs.
#[test]
fn an_external_reference_is_judged_at_each_sample_not_at_initialisation() {
    let external = [("reference_source", 1)];
    let beyond = [("x_d", 9.0), ("y_d", 0.0)];
    let discards = |fmu: &Fmu, what: &str| {
        assert_eq!(fmu.step(0.0, 1e-3), DISCARD, "{what}: {:?}", fmu.messages());
        let text = fmu.last_message();
        assert!(text.contains("fmi2DoStep") && text.contains("trajectory unreachable at t = 0 s") && text.contains("(9, 0) m"), "{what}: {text}");
        assert!(terminated(fmu), "{what}");
        for name in names_of(fmu, Causality::Output) {
            assert!(fmu.real(&name).is_finite(), "{what}: {name}");
        }
    };
    // Every input at zero, then beyond reach.
    for kind in [Kind::ClosedLoop, Kind::Controller] {
        let fmu = instance(kind, "external-zero", false);
        enter(&fmu, &external, 1.0);
        zero_inputs(&fmu);
        assert_eq!(exit(&fmu), OK, "{}: {:?}", kind.name(), fmu.messages());
        let fmu = instance(kind, "external-beyond", false);
        enter(&fmu, &external, 1.0);
        fmu.set_reals(&beyond);
        assert_eq!(exit(&fmu), OK, "{}: {:?}", kind.name(), fmu.messages());
        discards(&fmu, kind.name());
    }
    // The controller measuring the closed loop's start: initialised on the reference beyond
    // reach it shows zero torque; the loop's own reference set before the first step runs,
    // to the closed loop's torque.
    let closed = instance(Kind::ClosedLoop, "external-reachable", false).start(&[], &[], 1.0);
    let controller = instance(Kind::Controller, "external-late", false);
    enter(&controller, &external, 1.0);
    for name in state_names(3) {
        assert_eq!(controller.try_set_real(&name, closed.real(&name)), OK);
    }
    controller.set_reals(&beyond);
    assert_eq!(exit(&controller), OK, "{:?}", controller.messages());
    assert_eq!((controller.real("tau[1]"), controller.real("redundancy_health")), (0.0, 0.0), "a reference out of reach cannot be judged: zero torque and health");
    let (x, y) = (closed.real("x_ref"), closed.real("y_ref"));
    controller.set_reals(&[("x_d", x), ("y_d", y)]);
    assert_eq!(controller.step(0.0, 1e-3), OK, "{}", controller.last_message());
    assert!(controller.real("redundancy_health") > 0.0 && controller.real("tracking_error") < 1e-12, "judged, on the reference");
    // The closed loop initialised beyond reach runs once the reference is back in reach
    // before its first step.
    let lp = instance(Kind::ClosedLoop, "external-back", false);
    enter(&lp, &external, 1.0);
    lp.set_reals(&beyond);
    assert_eq!(exit(&lp), OK);
    lp.set_reals(&[("x_d", x), ("y_d", y)]);
    assert_eq!(lp.step(0.0, 1e-3), OK, "{}", lp.last_message());
    // And one that leaves the reach later is discarded at that sample.
    lp.set_reals(&beyond);
    assert_eq!(lp.step(1e-3, 1e-3), DISCARD);
    assert!(lp.last_message().contains("trajectory unreachable at t = 0.001 s"), "{}", lp.last_message());
}
