//! The FMUs of spatial arms, through their C signatures: every parameter of the spatial file
//! is a variable, the closed-loop FMU is the native `fbrms simulate` run bit for bit, a
//! Gauss-Seidel controller + plant pair reproduces the closed loop bit for bit for every
//! law over spatial7's 100 s, saved states continue bitwise, and the checks the planar FMUs
//! pass (wrong-state calls, NULLs, NaN, saved states, eight threads bitwise, 100 000
//! instantiations with flat memory, no allocation per step) hold for the spatial kinds, the
//! 6-DoF station module among them.

use std::collections::BTreeMap;

use fbrms::fmi::adapter::FmuParams;
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::variables::Causality;
use fbrms::multibody::spatial;
use fbrms::params::spatial::{planar6_run, spatial7_run};
use fbrms::params::{AnyRunParams, RunParams, SpatialSystemParams};
use fbrms::sim::scenario;
use fbrms::Law;
use serde_json::Value;

#[path = "common/fmu.rs"]
mod fmu;
use fmu::{resources, state_names_of, torque_names, Fmu, ERROR, OK};

fn instance(kind: Kind, params: &RunParams<SpatialSystemParams>, label: &str) -> Fmu {
    let interface = Interface::new(kind, params).unwrap();
    Fmu::instantiate(&interface, &resources(&format!("spatial-{label}-{}", kind.name()), kind, params), false)
}

/// What the checks below drive each kind with, so that its outputs move from the first step:
/// a torque and a base wrench for the plant, a measured joint for the controller, a wrench
/// on every axis for the station (all six coordinates move); the closed loop drives itself.
fn drive(kind: Kind) -> &'static [(&'static str, f64)] {
    match kind {
        Kind::ClosedLoop => &[],
        Kind::Controller => &[("q_m[3]", 1.0)],
        Kind::Plant => &[("tau[2]", 3.0), ("F_base_z", 20.0), ("M_base_x", -5.0)],
        Kind::Station => &[("mount_force_x", 2.0e3), ("mount_force_y", -1.0e3), ("mount_force_z", 3.0e3), ("mount_moment_x", 4.0e3), ("mount_moment_y", -2.0e3), ("mount_moment_z", 5.0e3)],
    }
}

/// Per kind, a fixed parameter (refused after initialization, `INFINITY` refused before) and
/// an output (unreadable before initialization).
fn parameter_and_output(kind: Kind) -> (&'static str, &'static str) {
    match kind {
        Kind::Station => ("q_station_start[4]", "mount_rz"),
        _ => ("q_m_start[4]", "q_m[7]"),
    }
}

/// The law of a kind's instance: the kinds with a controller take it, the others have none.
fn law_setting(kind: Kind, law: Law) -> Vec<(&'static str, i32)> {
    if matches!(kind, Kind::ClosedLoop | Kind::Controller) {
        vec![("controller", law.code())]
    } else {
        vec![]
    }
}

fn output_names(f: &Fmu) -> Vec<String> {
    f.interface.variables.iter().filter(|v| v.causality == Causality::Output).map(|v| v.name.clone()).collect()
}

/// Every number below `value`, by its JSON path.
fn leaves(value: &Value, at: &str, out: &mut BTreeMap<String, f64>) {
    match value {
        Value::Number(n) => {
            out.insert(at.to_string(), n.as_f64().unwrap());
        }
        Value::Array(items) => items.iter().enumerate().for_each(|(i, v)| leaves(v, &format!("{at}[{i}]"), out)),
        Value::Object(map) => map.iter().for_each(|(k, v)| leaves(v, &format!("{at}.{k}"), out)),
        _ => {}
    }
}

/// The JSON paths whose numbers differ between two runs' parameters.
fn changed_paths(a: &FmuParams, b: &FmuParams) -> Vec<String> {
    let (mut x, mut y) = (BTreeMap::new(), BTreeMap::new());
    leaves(&a.run.to_value(), "", &mut x);
    leaves(&b.run.to_value(), "", &mut y);
    x.keys().filter(|k| x[*k].to_bits() != y.get(*k).map_or(u64::MAX, |v| v.to_bits())).cloned().collect()
}

#[test]
fn every_number_of_the_spatial_system_is_one_parameter_of_the_fmu() {
    // spatial7 gives diagonal springs; a file with full matrices gets their 36 entries each.
    let mut full = spatial7_run();
    let k = full.system.base_stiffness;
    full.system.base_stiffness_matrix = Some(std::array::from_fn(|i| std::array::from_fn(|j| if i == j { k[i] } else { 0.0 })));
    for (label, run) in [("spatial7", spatial7_run()), ("planar6", planar6_run()), ("full K_b", full)] {
        let interface = Interface::new(Kind::Plant, &run).unwrap();
        let mut reached = BTreeMap::new();
        for v in interface.variables.iter().filter(|v| v.causality == Causality::Parameter) {
            let mut params = interface.params.clone();
            let mut signals = interface.signals;
            let start = v.get(&params, &signals);
            assert!(start.is_finite(), "{label}: {} starts at {start}", v.name);
            v.set(&mut params, &mut signals, start + 0.125);
            let changed = changed_paths(&interface.params, &params);
            assert_eq!(changed.len(), 1, "{label}: {} must set exactly one number of the run, set {changed:?}", v.name);
            assert_eq!(v.get(&params, &signals), start + 0.125, "{label}: {} reads back what it set", v.name);
            assert!(reached.insert(changed[0].clone(), v.name.clone()).is_none(), "{label}: two variables set {}", changed[0]);
        }
        // Every number of the system section is reached (the task string is the FMU's shape).
        let mut system = BTreeMap::new();
        leaves(&interface.params.run.to_value()["system"], ".system", &mut system);
        // (A full matrix overrides its diagonal form, which the model then never reads.)
        let overridden = |k: &str| label == "full K_b" && k.starts_with(".system.base_stiffness[");
        let missing: Vec<_> = system.keys().filter(|k| !reached.contains_key(*k) && !overridden(k)).collect();
        assert!(missing.is_empty(), "{label}: numbers of the system with no FMU parameter: {missing:?}");
        println!("{label}: {} parameters, {} numbers of the system", reached.len(), system.len());
    }
}

#[test]
fn the_spatial_tables_are_sized_by_the_model() {
    let interface = Interface::new(Kind::ClosedLoop, &spatial7_run()).unwrap();
    let names: Vec<&str> = interface.variables.iter().map(|v| v.name.as_str()).collect();
    for name in state_names_of(6, 7).iter().chain(&torque_names(7)) {
        assert!(names.contains(&name.as_str()), "{name}");
    }
    for name in ["x_E", "y_E", "z_E", "x_ref", "y_ref", "z_ref", "x_d", "z_d", "vz_d", "az_d", "F_base_z", "M_base_x", "M_base_y", "M_base_z", "G[6]", "peak_tau[7]", "tilt", "joint[7].axis[3]", "base.inertia[6]", "tip_offset[3]"] {
        assert!(names.contains(&name), "{name}");
    }
    for absent in ["q_b[7]", "tau[8]", "q_m[8]", "I_link[1]", "mount_theta"] {
        assert!(!names.contains(&absent), "{absent}");
    }
    // planar6 tracks (x, y): no z rows.
    let planar6 = Interface::new(Kind::Controller, &planar6_run()).unwrap();
    assert!(planar6.by_name("y_ref").is_some() && planar6.by_name("z_ref").is_none() && planar6.by_name("z_d").is_none());
    assert!(planar6.model_description_xml().contains("3-joint spatial arm on a 6-DoF spring base"));
    // The station follows the system: the 6-DoF module, its own GUID.
    let station = Interface::new(Kind::Station, &spatial7_run()).unwrap();
    assert!(station.by_name("mount_rz").is_some() && station.by_name("mount_moment_x").is_some() && station.by_name("mount_theta").is_none() && station.by_name("M_station[1]").is_none());
    assert_ne!(station.guid(), Interface::default_of(Kind::Station).guid());
    // Each interface has its own GUID: another arm, another kind.
    let plant = Interface::new(Kind::Plant, &spatial7_run()).unwrap();
    let plant6 = Interface::new(Kind::Plant, &planar6_run()).unwrap();
    assert_ne!(plant.guid(), plant6.guid());
    assert_ne!(plant.guid(), interface.guid());
}

/// The closed-loop FMU's run against the native one (`fbrms simulate`'s), step by step.
fn closed_loop_is_native(law: Law, seconds: f64) {
    let run = RunParams { duration: seconds, ..spatial7_run() };
    let f = instance(Kind::ClosedLoop, &run, &format!("native-{}", law.name())).start(&[], &[("controller", law.code())], seconds);
    let mut sim = scenario::tracking::<spatial::Model<3, 7>, 6, 3, 7>(&run, law, scenario::sim_config(&run)).unwrap();
    let h = run.dt;
    for k in 0..(seconds / h).round() as u64 {
        let t = k as f64 * h;
        assert_eq!(f.step(t, (k + 1) as f64 * h - t), OK, "{law} at {t}: {}", f.last_message());
        sim.step().unwrap();
        let snap = sim.snapshot();
        let native = [snap.control.tracking_error(), snap.state.q.base[0], snap.state.q.base[5], snap.state.q.arm[6], snap.control.tau[0], snap.base_energy];
        let from_fmu = [f.real("tracking_error"), f.real("q_b[1]"), f.real("q_b[6]"), f.real("q_m[7]"), f.real("tau[1]"), f.real("base_energy")];
        for (a, b) in native.iter().zip(&from_fmu) {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1e-3), "{law} at step {k}: native {native:?}, FMU {from_fmu:?}");
        }
    }
    let m = sim.metrics();
    let figures = [(m.rms_error, "rms_tracking_error"), (m.max_error, "max_tracking_error"), (m.peak_base_translation, "peak_base_translation"), (m.peak_base_rotation, "peak_base_rotation"), (m.base_energy_integral, "base_energy_integral"), (m.peak_torque[6], "peak_tau[7]")];
    for (native, name) in figures {
        assert_eq!(native.to_bits(), f.real(name).to_bits(), "{law}: {name} native {native}, FMU {}", f.real(name));
    }
    println!("{law}: {seconds} s, RMS error {:.4e} m, E_b integral {:.4e} J s: the FMU's equal to the bit", m.rms_error, m.base_energy_integral);
}

#[test]
fn the_spatial_closed_loop_fmu_is_the_native_run() {
    for law in Law::ALL {
        closed_loop_is_native(law, 10.0);
    }
}

/// The Gauss-Seidel pair (controller stepped first, the plant with the torque just read)
/// against the closed-loop FMU for `seconds`, every output compared bitwise at every point.
fn gauss_seidel_is_the_closed_loop(run: &RunParams<SpatialSystemParams>, law: Law, label: &str, seconds: f64) {
    let (base, joints) = (6, run.system.joints.len());
    let closed = instance(Kind::ClosedLoop, run, label).start(&[], &[("controller", law.code())], seconds);
    let controller = instance(Kind::Controller, run, label).start(&[], &[("controller", law.code())], seconds);
    let plant = instance(Kind::Plant, run, label).start(&[], &[], seconds);
    let states = state_names_of(base, joints);
    let torques = torque_names(joints);
    let task: Vec<&str> = if run.system.task == "xyz" { vec!["x", "y", "z"] } else { vec!["x", "y"] };
    let mut plant_outputs: Vec<String> = states.clone();
    plant_outputs.extend(task.iter().map(|a| format!("{a}_E")));
    plant_outputs.extend((1..=base).map(|i| format!("F_ext[{i}]")));
    plant_outputs.extend(["base_energy", "mount_force_x", "mount_force_z", "mount_moment_x", "mount_moment_z"].map(String::from));
    let mut controller_outputs: Vec<String> = torques.clone();
    controller_outputs.extend(task.iter().map(|a| format!("{a}_ref")));
    controller_outputs.extend(["tracking_error", "redundancy_health"].map(String::from));
    let h = run.dt;
    for k in 0..(seconds / h).round() as u64 {
        let (t, next) = (k as f64 * h, (k + 1) as f64 * h);
        for name in &states {
            assert_eq!(controller.try_set_real(name, plant.real(name)), OK);
        }
        assert_eq!(controller.step(t, next - t), OK, "{label} {law} at {t}: {}", controller.last_message());
        for name in &torques {
            assert_eq!(plant.try_set_real(name, controller.real(name)), OK);
        }
        for (fmu, names) in [(&plant, &plant_outputs), (&controller, &controller_outputs)] {
            for name in names {
                assert_eq!(fmu.real(name).to_bits(), closed.real(name).to_bits(), "{label} {law} step {k}: {name} {} against the closed loop's {}", fmu.real(name), closed.real(name));
            }
        }
        assert_eq!(plant.step(t, next - t), OK, "{}", plant.last_message());
        assert_eq!(closed.step(t, next - t), OK, "{}", closed.last_message());
    }
}

#[test]
fn a_gauss_seidel_pair_reproduces_the_spatial_closed_loop_bitwise_over_100_s() {
    for law in Law::ALL {
        gauss_seidel_is_the_closed_loop(&spatial7_run(), law, &format!("gs7-{}", law.name()), 100.0);
    }
    gauss_seidel_is_the_closed_loop(&planar6_run(), Law::Lqr, "gs6-lqr", 5.0);
}

#[test]
fn spatial_saved_states_continue_bitwise() {
    let run = spatial7_run();
    for kind in Kind::ALL {
        let f = instance(kind, &run, "saved").start(&[], &law_setting(kind, Law::Coupled), 5.0);
        let outputs = output_names(&f);
        let names: Vec<&str> = outputs.iter().map(String::as_str).collect();
        f.set_reals(drive(kind));
        f.run(0.0, 0.2, 1e-3);
        let saved = f.get_state();
        f.run(0.2, 0.3, 1e-3);
        let first = f.bits(&names);
        assert_eq!(unsafe { fbrms::fmi::exports::fmi2SetFMUstate(f.c, saved) }, OK, "{}", f.last_message());
        f.run(0.2, 0.3, 1e-3);
        assert_eq!(f.bits(&names), first, "{kind:?}: the continuation after a restore is bitwise the same");
        // Serialized into a fresh instance of the same FMU.
        let blob = f.serialize(saved);
        let g = instance(kind, &run, "saved").start(&[], &[], 5.0);
        let mut restored = std::ptr::null_mut();
        assert_eq!(unsafe { fbrms::fmi::exports::fmi2DeSerializeFMUstate(g.c, blob.as_ptr(), blob.len(), &mut restored) }, OK, "{}", g.last_message());
        assert_eq!(unsafe { fbrms::fmi::exports::fmi2SetFMUstate(g.c, restored) }, OK);
        g.run(0.2, 0.3, 1e-3);
        assert_eq!(g.bits(&names), first, "{kind:?}: another instance continues bitwise the same");
        // The planar FMU of the same kind refuses the spatial blob.
        let planar = Fmu::default_of(kind, false).start(&[], &[], 5.0);
        let mut foreign = std::ptr::null_mut();
        assert_eq!(unsafe { fbrms::fmi::exports::fmi2DeSerializeFMUstate(planar.c, blob.as_ptr(), blob.len(), &mut foreign) }, ERROR);
        // Another spatial kind refuses both the blob and the live state; junk is no state.
        let other = instance(Kind::ALL.into_iter().find(|k| *k != kind).unwrap(), &run, "saved").start(&[], &[], 5.0);
        assert_eq!(unsafe { fbrms::fmi::exports::fmi2DeSerializeFMUstate(other.c, blob.as_ptr(), blob.len(), &mut foreign) }, ERROR);
        assert!(other.last_message().contains("GUID"), "{}", other.last_message());
        assert_eq!(unsafe { fbrms::fmi::exports::fmi2SetFMUstate(other.c, saved) }, ERROR);
        assert!(other.last_message().contains("belongs to another FMU"), "{}", other.last_message());
        let junk = vec![7 as std::ffi::c_char; blob.len()];
        assert_eq!(unsafe { fbrms::fmi::exports::fmi2DeSerializeFMUstate(g.c, junk.as_ptr(), junk.len(), &mut foreign) }, ERROR);
        assert!(foreign.is_null());
        let (mut saved, mut restored) = (saved, restored);
        unsafe {
            assert_eq!(fbrms::fmi::exports::fmi2FreeFMUstate(g.c, &mut restored), OK);
            assert_eq!(fbrms::fmi::exports::fmi2FreeFMUstate(f.c, &mut saved), OK);
        }
    }
}

#[test]
fn bad_inputs_to_the_spatial_fmus_are_refused_with_the_reason() {
    let run = spatial7_run();
    let plant = instance(Kind::Plant, &run, "bad").start(&[], &[], 1.0);
    assert_eq!(plant.try_set_real("tau[7]", f64::NAN), ERROR);
    assert!(plant.last_message().contains("finite"), "{}", plant.last_message());
    // A mount tilted onto the chain's singularity is refused when it is set, nothing moved.
    let before = plant.real("q_b[1]");
    assert_eq!(plant.try_set_real("mount_ry", 1.55), ERROR);
    assert!(plant.last_message().contains("mount"), "{}", plant.last_message());
    assert_eq!(plant.try_set_real("mount_vz", f64::NAN), ERROR);
    assert_eq!(plant.step(0.0, 1e-3), OK, "{}", plant.last_message());
    assert_eq!(plant.real("q_b[1]"), before, "at rest on the fixed mount");
    // planar6 tracks (x, y): a mount turned out of that plane cannot carry its reference.
    let planar6 = instance(Kind::Plant, &planar6_run(), "bad6").start(&[], &[], 1.0);
    assert_eq!(planar6.try_set_real("mount_rz", 0.3), OK, "a turn about z keeps the plane");
    assert_eq!(planar6.try_set_real("mount_rx", 0.3), ERROR);
    assert!(planar6.last_message().contains("span"), "{}", planar6.last_message());
    // A spatial file of an unsupported size is refused when the interface is built.
    let mut eight = spatial7_run();
    eight.system.joints.push(eight.system.joints[6].clone());
    eight.initial_arm_angles.push(0.0);
    eight.gains.joint_damping.push(0.0);
    let err = Interface::new(Kind::Plant, &AnyRunParams::Spatial(eight)).unwrap_err().to_string();
    assert!(err.contains("8 joints"), "{err}");
    // The station: a non-finite wrench is refused and changes nothing, the mount is its output.
    let station = instance(Kind::Station, &run, "bad").start(&[], &[], 1.0);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(station.try_set_real("mount_moment_y", bad), ERROR);
        assert!(station.last_message().contains("finite"), "{}", station.last_message());
    }
    assert_eq!(station.real("mount_moment_y"), 0.0);
    assert_eq!(station.try_set_real("mount_rz", 0.1), ERROR, "the mount is the station's output");
    assert_eq!(station.step(0.0, 1e-3), OK, "{}", station.last_message());
    for name in ["mount_x", "mount_z", "mount_rx", "mount_rz", "mount_wy", "station_energy"] {
        assert_eq!(station.real(name), 0.0, "{name}: at rest, unloaded");
    }
    // A station started on its chain's singularity (ry = pi/2), or with a negative spring,
    // is refused at initialization with the reason.
    for (parameter, value, named) in [("q_station_start[5]", 1.5707, "singularity"), ("K_station[4]", -1.0, "minimum")] {
        let s = instance(Kind::Station, &run, "bad");
        assert_eq!(fbrms::fmi::exports::fmi2EnterInitializationMode(s.c), OK);
        let refused = s.try_set_real(parameter, value) == ERROR || fbrms::fmi::exports::fmi2ExitInitializationMode(s.c) == ERROR;
        assert!(refused && s.last_message().contains(named), "{parameter} = {value}: {}", s.last_message());
    }
}

#[path = "common/counting_allocator.rs"]
mod counting_allocator;

/// Every input, the mount's included.
fn varying_inputs(f: &Fmu) -> Vec<u32> {
    f.interface.variables.iter().filter(|v| v.causality == Causality::Input).map(|v| v.value_reference).collect()
}

#[test]
fn spatial_per_step_calls_allocate_nothing() {
    let run = spatial7_run();
    // (the plant and the station have no law: theirs is None's row)
    for (kind, law) in [(Kind::ClosedLoop, Law::Lqr), (Kind::ClosedLoop, Law::Coupled), (Kind::Controller, Law::Lqr), (Kind::Plant, Law::None), (Kind::Station, Law::None)] {
        let f = instance(kind, &run, "alloc").start(&[], &law_setting(kind, law), 10.0);
        let inputs = varying_inputs(&f);
        let outputs: Vec<u32> = f.interface.variables.iter().filter(|v| v.causality == Causality::Output).map(|v| v.value_reference).collect();
        let mut start = vec![0.0; inputs.len()];
        unsafe { fbrms::fmi::exports::fmi2GetReal(f.c, inputs.as_ptr(), inputs.len(), start.as_mut_ptr()) };
        let mut values = start.clone();
        let mut output_values = vec![0.0; outputs.len()];
        let mut status = 0;
        let (count, ()) = counting_allocator::allocations_in(|| {
            for k in 0..200u32 {
                let t = f64::from(k) * 1e-3;
                for (v, s) in values.iter_mut().zip(&start) {
                    *v = s + 1e-6 * f64::from(k % 7);
                }
                status |= unsafe { fbrms::fmi::exports::fmi2SetReal(f.c, inputs.as_ptr(), inputs.len(), values.as_ptr()) };
                status |= f.step(t, f64::from(k + 1) * 1e-3 - t);
                status |= unsafe { fbrms::fmi::exports::fmi2GetReal(f.c, outputs.as_ptr(), outputs.len(), output_values.as_mut_ptr()) };
            }
        });
        assert_eq!(status, OK, "{kind:?} {law}: {}", f.last_message());
        assert_eq!(count, 0, "{kind:?} {law}: {count} allocations in 200 steps");
    }
}

/// Every output of a spatial7 instance after 200 steps of 1 ms, driven by `drive`, its
/// resources at `location`.
fn spatial_run_bits(interface: &Interface, location: &str, ints: &[(&str, i32)], kind: Kind) -> Vec<u64> {
    let f = Fmu::instantiate(interface, location, false).start(drive(kind), ints, 1.0);
    f.run(0.0, 0.2, 1e-3);
    let names = output_names(&f);
    f.bits(&names.iter().map(String::as_str).collect::<Vec<_>>())
}

#[test]
fn spatial_instances_in_eight_threads_match_the_lone_run_bitwise() {
    let run = spatial7_run();
    // The closed loop under every law, and the station module.
    let mut cases: Vec<(Kind, Vec<(&str, i32)>)> = Law::ALL.iter().map(|l| (Kind::ClosedLoop, law_setting(Kind::ClosedLoop, *l))).collect();
    cases.push((Kind::Station, vec![]));
    let setups: Vec<(Interface, String)> = cases.iter().map(|(kind, _)| (Interface::new(*kind, &run).unwrap(), resources(&format!("spatial-threads-{}", kind.name()), *kind, &run))).collect();
    let bits = |k: usize| spatial_run_bits(&setups[k].0, &setups[k].1, &cases[k].1, cases[k].0);
    let reference: Vec<Vec<u64>> = (0..cases.len()).map(bits).collect();
    std::thread::scope(|scope| {
        for t in 0..8 {
            let (reference, bits, cases) = (&reference, &bits, &cases);
            scope.spawn(move || {
                for i in 0..3 {
                    let k = (t + i) % cases.len();
                    assert_eq!(bits(k), reference[k], "thread {t}, {:?} {:?}", cases[k].0, cases[k].1);
                }
            });
        }
    });
}

/// Resident memory, bytes (Linux).
fn resident_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap();
    statm.split_whitespace().nth(1).unwrap().parse::<u64>().unwrap() * 4096
}

#[test]
fn a_hundred_thousand_spatial_instantiations_keep_memory_flat() {
    let run = spatial7_run();
    for kind in [Kind::ClosedLoop, Kind::Station] {
        let interface = Interface::new(kind, &run).unwrap();
        let location = resources(&format!("spatial-many-{}", kind.name()), kind, &run);
        let cycle = || {
            let f = Fmu::instantiate(&interface, &location, false);
            drop(f);
        };
        for _ in 0..2_000 {
            cycle();
        }
        let before = resident_bytes();
        for _ in 0..100_000 {
            cycle();
        }
        let growth = resident_bytes() as i64 - before as i64;
        println!("100 000 instantiations of the spatial7 {}: resident memory {:+} KiB", kind.name(), growth / 1024);
        assert!(growth < 1 << 20, "{kind:?}: resident memory grew by {growth} bytes");
    }
}

#[test]
fn calls_out_of_order_null_pointers_and_nan_are_refused_by_the_spatial_fmus_too() {
    use fbrms::fmi::exports::*;
    use std::ptr::{null, null_mut};
    let run = spatial7_run();
    for kind in Kind::ALL {
        let f = Fmu::instantiate(&Interface::new(kind, &run).unwrap(), &resources(&format!("spatial-order-{}", kind.name()), kind, &run), true);
        let c = f.c;
        let (parameter, output) = parameter_and_output(kind);
        let input = f.interface.variables.iter().find(|v| v.causality == Causality::Input).unwrap().name.clone();
        let vr = f.vr(output);
        let mut v = 0.0;
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), ERROR);
        assert_eq!(unsafe { fmi2GetReal(c, &vr, 1, &mut v) }, ERROR);
        assert_eq!(unsafe { fmi2GetReal(c, &vr, 1, null_mut()) }, ERROR);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 1.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), ERROR);
        assert_eq!(f.try_set_real(parameter, f64::INFINITY), ERROR);
        assert_eq!(f.try_set_real(&input, f64::NAN), ERROR, "{kind:?} {input}");
        assert_eq!(fmi2ExitInitializationMode(c), OK, "{}", f.last_message());
        assert_eq!(f.try_set_real(parameter, 0.1), ERROR, "fixed parameters are frozen");
        assert_eq!(fmi2DoStep(c, 0.5, 1e-3, 1), ERROR, "wrong communication point");
        assert_eq!(fmi2DoStep(c, 0.0, 2.0, 1), ERROR, "past the stop time");
        // NULL pointers, foreign pointers and non-finite values: refused, nothing changed.
        let before = f.real(&input);
        let mut size = 0usize;
        unsafe {
            assert_eq!(fmi2GetReal(c, null(), 1, &mut v), ERROR);
            assert_eq!(fmi2GetReal(c, null(), 0, null_mut()), OK, "nothing asked, nothing read");
            assert_eq!(fmi2SetReal(c, &f.vr(&input), 1, null()), ERROR);
            assert_eq!(fmi2GetFMUstate(c, null_mut()), ERROR);
            assert_eq!(fmi2SetFMUstate(c, null_mut()), ERROR);
            assert_eq!(fmi2SetFMUstate(c, &vr as *const u32 as *mut std::ffi::c_void), ERROR, "a foreign pointer is not a state");
            assert_eq!(fmi2SerializedFMUstateSize(c, null_mut(), &mut size), ERROR);
        }
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(f.try_set_real(&input, bad), ERROR);
        }
        assert_eq!(f.real(&input).to_bits(), before.to_bits());
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), OK, "the refusals left the instance usable: {}", f.last_message());
        assert!(f.real(output).is_finite());
        assert_eq!(fmi2Terminate(c), OK);
        assert_eq!(fmi2DoStep(c, 1e-3, 1e-3, 1), ERROR);
        assert_eq!(fmi2Reset(c), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        assert_eq!(fmi2ExitInitializationMode(c), OK);
    }
}
