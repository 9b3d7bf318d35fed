//! The station FMU through its C signatures: it steps as the native `Station` does, plant
//! and station FMUs coupled by a Jacobi master are the native coupling bit for bit, the
//! plant's `mechanical_energy` is the energy of its state outputs computed apart, and bad
//! parameters and inputs are refused with the reason.

use nalgebra::Vector3;

use fbrms::fmi::interface::Interface;
use fbrms::multibody::planar;
use fbrms::fmi::kind::Kind;
use fbrms::multibody::planar::{compute_kinematics, compute_mass_matrix, kinetic_energy, Data, Model, Mount, State};
use fbrms::sim::plant::PlantInputs;
use fbrms::sim::station::{Station, StationParams};
use fbrms::sim::scenario;
use fbrms::{RunParams};

#[path = "common/fmu.rs"]
mod fmu;
use fmu::{Fmu, ERROR, OK};

const POSE: [&str; 3] = ["mount_x", "mount_y", "mount_theta"];
const VELOCITY: [&str; 3] = ["mount_vx", "mount_vy", "mount_omega"];
const FORCE: [&str; 3] = ["mount_force_x", "mount_force_y", "mount_moment_z"];
const START_POSE: [f64; 3] = [0.004, -0.002, 0.0008];

fn station_start() -> Vec<(String, f64)> {
    (0..3).map(|i| (format!("q_station_start[{}]", i + 1), START_POSE[i])).collect()
}

fn as_refs(values: &[(String, f64)]) -> Vec<(&str, f64)> {
    values.iter().map(|(n, v)| (n.as_str(), *v)).collect()
}

/// The mount outputs of a station FMU.
fn mount_of(f: &Fmu) -> Mount {
    Mount { pose: Vector3::from(POSE.map(|n| f.real(n))), velocity: Vector3::from(VELOCITY.map(|n| f.real(n))) }
}

#[test]
fn the_station_fmu_steps_as_the_native_station() {
    let f = Fmu::default_of(Kind::Station, false);
    assert_eq!(fbrms::fmi::exports::fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 1, 1.0), OK);
    assert_eq!(fbrms::fmi::exports::fmi2EnterInitializationMode(f.c), OK);
    f.set_reals(&as_refs(&station_start()));
    // The initial unknowns follow the parameters set in initialization mode.
    assert_eq!(mount_of(&f).pose, Vector3::from(START_POSE));
    assert_eq!(mount_of(&f).velocity, Vector3::zeros());
    assert_eq!(fbrms::fmi::exports::fmi2ExitInitializationMode(f.c), OK);
    let mut native = Station::new(StationParams { initial_pose: START_POSE, ..StationParams::default() }, 0.0).unwrap();
    assert_eq!(f.real("station_energy"), native.energy());
    // Communication steps of 2.5 ms over internal steps of at most dt = 1 ms: 1, 1, 0.5 ms.
    let (h, dt) = (2.5e-3, 1e-3);
    for k in 0..200u32 {
        let t = f64::from(k) * h;
        let force = Vector3::new(300.0 * (0.7 * t).sin(), -150.0 + 40.0 * t, 80.0 * (1.3 * t).cos());
        for (name, v) in FORCE.iter().zip(force.iter()) {
            assert_eq!(f.try_set_real(name, *v), OK);
        }
        let t_next = f64::from(k + 1) * h;
        assert_eq!(f.step(t, t_next - t), OK, "{}", f.last_message());
        native.set_force(force).unwrap();
        for end in [t + dt, t + 2.0 * dt, t_next] {
            native.advance_to(end).unwrap();
        }
        assert_eq!(mount_of(&f), native.mount(), "at {t_next} s");
        assert_eq!(f.real("station_energy"), native.energy());
    }
    assert!(native.pose().norm() > 1e-3, "the force moved the station: {:?}", native.pose());
}

/// Energy of a plant state computed apart from the FMU: kinetic from the mass matrix of the
/// configuration plus the base springs' on the mount.
fn energy_of(model: &Model<3>, state: &State<3>, mount: &Mount) -> f64 {
    let mut data = Data::new();
    compute_kinematics(model, &mut data, &state.q);
    compute_mass_matrix(model, &mut data);
    kinetic_energy(&data, &state.qd) + model.spring_energy(state, mount)
}

fn plant_state(f: &Fmu) -> State<3> {
    let read = |q: &str, n: usize| -> Vec<f64> { (1..=n).map(|i| f.real(&format!("{q}[{i}]"))).collect() };
    let mut s = State::at_rest(Vector3::from_column_slice(&read("q_b", 3)), nalgebra::SVector::from_column_slice(&read("q_m", 3)));
    s.qd.base = Vector3::from_column_slice(&read("qd_b", 3));
    s.qd.arm = nalgebra::SVector::from_column_slice(&read("qd_m", 3));
    s
}

#[test]
fn plant_and_station_fmus_under_a_jacobi_master_are_the_native_coupling() {
    // The arm passive (no torque), no damping, base and station released from a deflection.
    let deflection = [0.01, 0.01, 0.001];
    let plant_start: Vec<(String, f64)> = (0..3).map(|i| (format!("q_b_start[{}]", i + 1), deflection[i])).collect();
    let plant = Fmu::default_of(Kind::Plant, false);
    let station = Fmu::default_of(Kind::Station, false);
    for f in [&plant, &station] {
        assert_eq!(fbrms::fmi::exports::fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 1, 2.0), OK);
        assert_eq!(fbrms::fmi::exports::fmi2EnterInitializationMode(f.c), OK);
    }
    plant.set_reals(&as_refs(&plant_start));
    station.set_reals(&as_refs(&station_start()));
    // Initialization: the mount where the station starts, the station feeling the plant's force there.
    let exchange_mount = || {
        let mount = mount_of(&station);
        for (names, values) in [(POSE, mount.pose), (VELOCITY, mount.velocity)] {
            for (name, v) in names.iter().zip(values.iter()) {
                assert_eq!(plant.try_set_real(name, *v), OK);
            }
        }
    };
    let read_force = || Vector3::from(FORCE.map(|n| plant.real(n)));
    let set_force = |force: Vector3<f64>| {
        for (name, v) in FORCE.iter().zip(force.iter()) {
            assert_eq!(station.try_set_real(name, *v), OK);
        }
    };
    exchange_mount();
    set_force(read_force());
    for f in [&plant, &station] {
        assert_eq!(fbrms::fmi::exports::fmi2ExitInitializationMode(f.c), OK, "{}", f.last_message());
    }

    // The same coupling natively, the same exchange in the same order.
    let params = RunParams { initial_base_deflection: deflection.to_vec(), ..RunParams::default() };
    let config = scenario::sim_config(&params);
    let mut native_station = Station::new(StationParams { initial_pose: START_POSE, ..StationParams::default() }, 0.0).unwrap();
    let mut native_plant = scenario::plant::<planar::Model<3>, 3, 2, 3>(&params, 0.0, &native_station.mount(), &config).unwrap();
    native_station.set_force(native_plant.mount_force()).unwrap();
    let model = Model::<3>::new(&params.system).unwrap();

    let h = 4e-3;
    for k in 0..250u32 {
        let t = f64::from(k) * h;
        let t_next = f64::from(k + 1) * h;
        if k > 0 {
            // Jacobi, as libcosim: both read the outputs of t, then both inputs are set.
            let force = read_force();
            exchange_mount();
            set_force(force);
            let force = native_plant.mount_force();
            native_plant.set_inputs(PlantInputs { mount: native_station.mount(), ..*native_plant.inputs() }).unwrap();
            native_station.set_force(force).unwrap();
        }
        assert_eq!(plant.step(t, t_next - t), OK, "{}", plant.last_message());
        assert_eq!(station.step(t, t_next - t), OK, "{}", station.last_message());
        for j in 1..=4 {
            native_plant.advance_to(if j == 4 { t_next } else { t + f64::from(j) * 1e-3 }).unwrap();
        }
        for j in 1..=4 {
            native_station.advance_to(if j == 4 { t_next } else { t + f64::from(j) * 1e-3 }).unwrap();
        }
        let state = plant_state(&plant);
        assert_eq!(state, *native_plant.state(), "plant at {t_next} s");
        assert_eq!(mount_of(&station), native_station.mount(), "station at {t_next} s");
        // The plant's energy output is its state's energy on the mount it holds.
        let held = native_plant.mount_at(t_next);
        let apart = energy_of(&model, &state, &held);
        assert!((plant.real("mechanical_energy") - apart).abs() <= 1e-12 * apart, "{} against {apart}", plant.real("mechanical_energy"));
    }
    assert!((mount_of(&station).pose - Vector3::from(START_POSE)).norm() > 1e-4, "the station moved");
}

#[test]
fn bad_station_parameters_and_inputs_are_refused_with_the_reason() {
    let f = Fmu::default_of(Kind::Station, false);
    assert_eq!(fbrms::fmi::exports::fmi2EnterInitializationMode(f.c), OK);
    assert_eq!(f.try_set_real("K_station[1]", -1.0), ERROR, "a negative stiffness is out of range");
    assert!(f.last_message().contains("below its minimum"), "{}", f.last_message());
    f.set_reals(&[("M_station[2]", 0.0)]);
    assert_eq!(fbrms::fmi::exports::fmi2ExitInitializationMode(f.c), ERROR);
    assert!(f.last_message().contains("station.inertia") && f.last_message().contains("positive"), "{}", f.last_message());
    // Absurd magnitudes are refused by the documented limits of `fbrms::limits`.
    let h = Fmu::default_of(Kind::Station, false);
    assert_eq!(fbrms::fmi::exports::fmi2EnterInitializationMode(h.c), OK);
    h.set_reals(&[("M_station[1]", 1e12)]);
    assert_eq!(fbrms::fmi::exports::fmi2ExitInitializationMode(h.c), ERROR);
    assert!(h.last_message().contains("station.inertia[0]") && h.last_message().contains("outside"), "{}", h.last_message());
    let g = Fmu::default_of(Kind::Station, false).start(&[], &[], 1.0);
    for bad in [f64::NAN, f64::INFINITY] {
        assert_eq!(g.try_set_real("mount_force_y", bad), ERROR);
        assert!(g.last_message().contains("finite"), "{}", g.last_message());
    }
    assert_eq!(g.try_set_real("mount_x", 1.0), ERROR, "the mount is the station's output");
    assert_eq!(g.step(0.0, 1e-3), OK, "a refused input changes nothing");
    assert_eq!(mount_of(&g), Mount::FIXED);
    // The station section of a parameter file is checked like the rest of it.
    let bad = RunParams { station: Some(StationParams { damping: [0.0, -5.0, 0.0], ..StationParams::default() }), ..RunParams::default() };
    let refusal = Interface::new(Kind::Station, &bad).unwrap_err().to_string();
    assert!(refusal.contains("station.damping"), "{refusal}");
}

#[test]
fn a_parameter_file_carries_the_station_section_and_names_its_mistakes() {
    let params = RunParams::from_json(r#"{"station": {"inertia": [5000, 5500, 3.5e4], "initial_pose": [0.01, 0, 0]}}"#).unwrap();
    let station = params.station.unwrap();
    assert_eq!(station.inertia, [5000.0, 5500.0, 3.5e4]);
    assert_eq!(station.stiffness, StationParams::default().stiffness, "missing fields take the default module's");
    let interface = Interface::new(Kind::Station, &params).unwrap();
    assert_eq!(interface.by_name("M_station[2]").unwrap().start, Some(5500.0));
    assert_eq!(interface.by_name("q_station_start[1]").unwrap().start, Some(0.01));
    for (text, named) in [(r#"{"station": {"mass": 1}}"#, "mass"), (r#"{"station": {"inertia": [1, 1]}}"#, "length 3"), (r#"{"station": {"inertia": [0, 1, 1]}}"#, "station.inertia")] {
        let refusal = RunParams::from_json(text).unwrap_err().to_string();
        assert!(refusal.contains(named), "{text}: {refusal}");
    }
}

