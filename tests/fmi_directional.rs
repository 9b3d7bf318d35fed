//! `fmi2GetDirectionalDerivative` of the Model Exchange plant and station through their C
//! signatures, against central differences of `fmi2GetDerivatives` in random directions of
//! every state and every input at random states and inputs, for every arm the plant is built
//! for (planar, spatial7, planar6, the UR5 URDF arm) and for both station modules; the
//! station's derivatives composed into RK4 are its native `advance_to` bit for bit; what
//! the function refuses (the wrong interface or state, a known or unknown it does not
//! have, NULL, a non-finite direction).

use fbrms::fmi::exports::*;
use fbrms::fmi::ffi::{EventInfo, FMI2_CO_SIMULATION, FMI2_MODEL_EXCHANGE};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::variables::{Causality, Variable};
use fbrms::params::spatial::{planar6_run, spatial7_run};
use fbrms::params::{AnyRunParams, AnyStationParams};
use fbrms::sim::station::Station;
use fbrms::sim::station6::Station6;
use fbrms::RunParams;
use nalgebra::{Vector3, Vector6};

#[path = "common/fmu.rs"]
mod fmu;
use fmu::{Fmu, ERROR, OK};

#[path = "common/mod.rs"]
#[allow(dead_code)]
mod common;
use common::Rng;

fn ur5() -> AnyRunParams {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/params");
    let text = std::fs::read_to_string(dir.join("ur5.json")).unwrap();
    AnyRunParams::load_in(Some(&text), None, &dir).unwrap().1
}

/// A Model Exchange instance of `kind` for `run`, initialized and in continuous-time mode.
fn me(kind: Kind, name: &str, run: &AnyRunParams) -> Fmu {
    let interface = Interface::new(kind, run).unwrap();
    let location = fmu::resources(name, kind, run);
    let fmu = Fmu::try_instantiate_as(FMI2_MODEL_EXCHANGE, interface.guid(), Some(&location), true).unwrap();
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), OK, "{:?}", fmu.messages());
    let mut info = EventInfo { new_discrete_states_needed: 0, terminate_simulation: 0, nominals_of_continuous_states_changed: 0, values_of_continuous_states_changed: 0, next_event_time_defined: 0, next_event_time: 0.0 };
    assert_eq!(unsafe { fmi2NewDiscreteStates(fmu.c, &mut info) }, OK);
    assert_eq!(fmi2EnterContinuousTimeMode(fmu.c), OK);
    fmu
}

fn inputs(fmu: &Fmu) -> Vec<&Variable> {
    fmu.interface.variables.iter().filter(|v| v.causality == Causality::Input).collect()
}

fn states(fmu: &Fmu) -> Vec<u32> {
    fmu.interface.variables.iter().filter_map(|v| v.derivative_of).collect()
}

fn derivative_refs(fmu: &Fmu) -> Vec<u32> {
    fmu.interface.variables.iter().filter(|v| v.derivative_of.is_some()).map(|v| v.value_reference).collect()
}

/// Inputs a direction may not move: a planar task's mount turning out of its plane is
/// refused by the model, so on planar6 the mount's rx, ry and their rates stay put.
fn frozen(name: &str, planar_task_on_spatial_base: bool) -> bool {
    planar_task_on_spatial_base && ["mount_rx", "mount_ry", "mount_wx", "mount_wy"].iter().any(|n| name.starts_with(n))
}

fn get_derivatives(fmu: &Fmu, x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut dx = vec![0.0; n];
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), n) }, OK, "{}", fmu.last_message());
    assert_eq!(unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), n) }, OK, "{}", fmu.last_message());
    dx
}

fn set_inputs(fmu: &Fmu, names: &[String], values: &[f64]) {
    for (n, v) in names.iter().zip(values) {
        assert_eq!(fmu.try_set_real(n, *v), OK, "{n}: {}", fmu.last_message());
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}

/// At `points` random states and inputs (from `random_point`), in a random direction of
/// every state and input: the directional derivative of every `der(..)` against the
/// central difference of `fmi2GetDerivatives` with step `h` along it. Returns the largest
/// relative difference `|dd - fd|_inf / |fd|_inf`.
fn check_against_central_differences(label: &str, fmu: &Fmu, random_point: &mut dyn FnMut(&mut Rng) -> (Vec<f64>, Vec<f64>), input_scale: &[f64], points: usize, seed: u64) -> f64 {
    let n = fmu.interface.state_count();
    let input_names: Vec<String> = inputs(fmu).iter().map(|v| v.name.clone()).collect();
    let input_refs: Vec<u32> = inputs(fmu).iter().map(|v| v.value_reference).collect();
    let planar6 = fmu.interface.params.run.task_rows() == 2 && fmu.interface.params.model() == fbrms::params::ModelKind::Spatial;
    let (state_refs, der_refs) = (states(fmu), derivative_refs(fmu));
    assert_eq!((state_refs.len(), der_refs.len()), (n, n));
    let mut rng = Rng::new(seed);
    let mut worst: f64 = 0.0;
    for k in 0..points {
        let (x, u) = random_point(&mut rng);
        set_inputs(fmu, &input_names, &u);
        let dx: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        let du: Vec<f64> = input_names.iter().zip(input_scale).map(|(name, s)| if frozen(name, planar6) { 0.0 } else { s * rng.range(-1.0, 1.0) }).collect();
        // The tangent at (x, u).
        get_derivatives(fmu, &x);
        let knowns: Vec<u32> = state_refs.iter().chain(&input_refs).copied().collect();
        let seed: Vec<f64> = dx.iter().chain(&du).copied().collect();
        let mut tangent = vec![f64::NAN; n];
        let status = unsafe { fmi2GetDirectionalDerivative(fmu.c, der_refs.as_ptr(), n, knowns.as_ptr(), knowns.len(), seed.as_ptr(), tangent.as_mut_ptr()) };
        assert_eq!(status, OK, "{label}: {}", fmu.last_message());
        // Central differences, Richardson-extrapolated over h and h/2 (fourth order).
        let along = |t: f64| {
            let y: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a + t * b).collect();
            let v: Vec<f64> = u.iter().zip(&du).map(|(a, b)| a + t * b).collect();
            set_inputs(fmu, &input_names, &v);
            get_derivatives(fmu, &y)
        };
        let h = 1e-4;
        let central = |h: f64| -> Vec<f64> { along(h).iter().zip(along(-h)).map(|(a, b)| (a - b) / (2.0 * h)).collect() };
        let (c1, c2) = (central(h), central(h / 2.0));
        let fd: Vec<f64> = c1.iter().zip(&c2).map(|(a, b)| (4.0 * b - a) / 3.0).collect();
        set_inputs(fmu, &input_names, &u);
        let diff: Vec<f64> = tangent.iter().zip(&fd).map(|(a, b)| a - b).collect();
        let relative = inf_norm(&diff) / inf_norm(&fd);
        assert!(inf_norm(&fd) > 0.0, "{label}: a direction that moves nothing");
        assert!(relative < 1e-7, "{label}, point {k}: relative difference {relative:.3e}\n  tangent {tangent:?}\n  central {fd:?}");
        worst = worst.max(relative);
        // der(q) = qd: its tangent is the rates' direction, exactly.
        for i in 0..n / 2 {
            assert_eq!(tangent[i], dx[n / 2 + i], "{label}: der of position state {i}");
        }
    }
    worst
}

/// A random plant state near the start (arm at its start angles) and random inputs.
fn plant_point(fmu: &Fmu) -> impl FnMut(&mut Rng) -> (Vec<f64>, Vec<f64>) + '_ {
    let nm = fmu.interface.params.run.arm_joints();
    let nb = if fmu.interface.params.model() == fbrms::params::ModelKind::Planar { 3 } else { 6 };
    let start: Vec<f64> = (0..nm).map(|i| fmu.real(&format!("q_m_start[{}]", i + 1))).collect();
    let planar6 = nb == 6 && fmu.interface.params.run.task_rows() == 2;
    move |rng: &mut Rng| {
        let mut x = Vec::new();
        x.extend((0..nb).map(|_| rng.range(-0.02, 0.02)));
        x.extend((0..nm).map(|i| start[i] + rng.range(-0.8, 0.8)));
        x.extend((0..nb).map(|_| rng.range(-0.1, 0.1)));
        x.extend((0..nm).map(|_| rng.range(-0.5, 0.5)));
        let u: Vec<f64> = inputs(fmu)
            .iter()
            .map(|v| {
                let name = v.name.as_str();
                if frozen(name, planar6) {
                    0.0
                } else if name.starts_with("tau") {
                    rng.range(-20.0, 20.0)
                } else if name.starts_with("F_base") || name.starts_with("M_base") {
                    rng.range(-50.0, 50.0)
                } else if name.starts_with("mount_v") || name.starts_with("mount_w") || name.starts_with("mount_omega") {
                    rng.range(-0.05, 0.05)
                } else {
                    rng.range(-0.01, 0.01)
                }
            })
            .collect();
        (x, u)
    }
}

fn plant_scales(fmu: &Fmu) -> Vec<f64> {
    inputs(fmu).iter().map(|v| if v.name.starts_with("tau") || v.name.starts_with("F_base") || v.name.starts_with("M_base") { 10.0 } else { 0.1 }).collect()
}

#[test]
fn the_plants_directional_derivatives_are_the_central_differences_of_its_derivatives() {
    let runs: [(&str, AnyRunParams); 4] = [("dd-planar", RunParams::default().into()), ("dd-spatial7", spatial7_run().into()), ("dd-planar6", planar6_run().into()), ("dd-ur5", ur5())];
    for (label, run) in runs {
        let fmu = me(Kind::Plant, label, &run);
        let scales = plant_scales(&fmu);
        let mut point = plant_point(&fmu);
        let worst = check_against_central_differences(label, &fmu, &mut point, &scales, 20, 0xd1ec ^ label.len() as u64);
        println!("{label}: largest relative difference {worst:.2e} over 20 random states, inputs and directions");
    }
}

/// The plant on a turned and turning spatial mount (the deflection's curved chart): the
/// springs' tangent in the mount's pose and velocity holds there too.
#[test]
fn the_spatial_plants_tangent_holds_on_a_turned_mount() {
    let run: AnyRunParams = spatial7_run().into();
    let fmu = me(Kind::Plant, "dd-turned", &run);
    let scales = plant_scales(&fmu);
    let mut random = plant_point(&fmu);
    let pose_names = ["mount_x", "mount_y", "mount_z", "mount_rx", "mount_ry", "mount_rz"];
    let mut point = |rng: &mut Rng| {
        let (mut x, mut u) = random(rng);
        for (v, value) in inputs(&fmu).iter().zip(u.iter_mut()) {
            if v.name.starts_with("mount_r") {
                *value = rng.range(-0.6, 0.6);
            } else if v.name.starts_with("mount_w") {
                *value = rng.range(-0.5, 0.5);
            }
            // The base stays near the turned mount (its deflection inside the bounds).
            if let Some(i) = pose_names.iter().position(|n| *n == v.name) {
                x[i] += *value;
            }
        }
        (x, u)
    };
    let worst = check_against_central_differences("dd-turned", &fmu, &mut point, &scales, 20, 77);
    println!("spatial7 on a turned mount: largest relative difference {worst:.2e}");
}

fn station_point(nb: usize) -> impl FnMut(&mut Rng) -> (Vec<f64>, Vec<f64>) {
    move |rng: &mut Rng| {
        let mut x: Vec<f64> = (0..nb).map(|_| rng.range(-0.3, 0.3)).collect();
        x.extend((0..nb).map(|_| rng.range(-0.5, 0.5)));
        let u = (0..nb).map(|_| rng.range(-2000.0, 2000.0)).collect();
        (x, u)
    }
}

#[test]
fn the_stations_directional_derivatives_are_the_central_differences_of_its_derivatives() {
    for (label, run, nb) in [("dd-station", AnyRunParams::from(RunParams::default()), 3), ("dd-station6", spatial7_run().into(), 6)] {
        let fmu = me(Kind::Station, label, &run);
        assert_eq!(fmu.interface.state_count(), 2 * nb);
        let scales = vec![500.0; nb];
        let worst = check_against_central_differences(label, &fmu, &mut station_point(nb), &scales, 25, 5);
        println!("{label}: largest relative difference {worst:.2e} over 25 random states, forces and directions");
    }
}

/// One RK4 step composed from the station FMU's `fmi2GetDerivatives` with the mount force
/// held is the native module's `advance_to` bit for bit, for the planar and the 6-DoF one:
/// the derivatives are the native dynamics, in the states' order.
#[test]
fn the_stations_derivatives_are_its_native_dynamics_bit_for_bit() {
    fn rk4(fmu: &Fmu, x0: &[f64], h: f64) -> Vec<f64> {
        let n = x0.len();
        let stage = |x: &[f64]| get_derivatives(fmu, x);
        let add = |x: &[f64], k: &[f64], s: f64| -> Vec<f64> { x.iter().zip(k).map(|(a, b)| a + b * s).collect() };
        let k1 = stage(x0);
        let k2 = stage(&add(x0, &k1, h / 2.0));
        let k3 = stage(&add(x0, &k2, h / 2.0));
        let k4 = stage(&add(x0, &k3, h));
        (0..n).map(|i| x0[i] + (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]) * (h / 6.0)).collect()
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut rng = Rng::new(99);
    for (label, run) in [("bit-station", AnyRunParams::from(RunParams::default())), ("bit-station6", spatial7_run().into())] {
        let fmu = me(Kind::Station, label, &run);
        let n = fmu.interface.state_count();
        let names: Vec<String> = inputs(&fmu).iter().map(|v| v.name.clone()).collect();
        for k in 0..10 {
            let (x, u) = station_point(n / 2)(&mut rng);
            set_inputs(&fmu, &names, &u);
            let h = 0.008;
            let composed = rk4(&fmu, &x, h);
            let native = match &fmu.interface.params.station {
                AnyStationParams::Planar(p) => {
                    let mut s = Station::new(*p, 0.0).unwrap();
                    s.set_state(Vector3::from_column_slice(&x[..3]), Vector3::from_column_slice(&x[3..])).unwrap();
                    s.set_force(Vector3::from_column_slice(&u)).unwrap();
                    s.advance_to(h).unwrap();
                    s.pose().iter().chain(s.velocity().iter()).copied().collect::<Vec<_>>()
                }
                AnyStationParams::Spatial(p) => {
                    let mut s = Station6::new(*p, 0.0).unwrap();
                    s.set_state(Vector6::from_column_slice(&x[..6]), Vector6::from_column_slice(&x[6..])).unwrap();
                    s.set_wrench(Vector6::from_column_slice(&u)).unwrap();
                    s.advance_to(h).unwrap();
                    s.pose().iter().chain(s.velocity().iter()).copied().collect::<Vec<_>>()
                }
            };
            assert_eq!(bits(&composed), bits(&native), "{label}, point {k}");
            // The state outputs and der(..) read what the ODE functions give.
            let dx = get_derivatives(&fmu, &x);
            for (i, vr) in derivative_refs(&fmu).iter().enumerate() {
                let name = &fmu.interface.variables[*vr as usize].name;
                assert_eq!(fmu.real(name).to_bits(), dx[i].to_bits(), "{label} {name}");
            }
            for (i, vr) in states(&fmu).iter().enumerate() {
                let name = &fmu.interface.variables[*vr as usize].name;
                assert_eq!(fmu.real(name).to_bits(), x[i].to_bits(), "{label} {name}");
            }
        }
    }
}

/// A subset of knowns and unknowns picks the matching entries of the full tangent; a state
/// as an unknown is its own direction.
#[test]
fn a_subset_of_knowns_and_unknowns_is_the_matching_part_of_the_full_tangent() {
    let fmu = me(Kind::Plant, "dd-subset", &RunParams::default().into());
    let n = fmu.interface.state_count();
    let (state_refs, der_refs) = (states(&fmu), derivative_refs(&fmu));
    let tau1 = fmu.vr("tau[1]");
    let x: Vec<f64> = (0..n).map(|i| 0.01 * i as f64).collect();
    get_derivatives(&fmu, &x);
    // Along tau[1] alone: the column of d(qdd)/d(tau_1).
    let mut column = vec![0.0; n];
    assert_eq!(unsafe { fmi2GetDirectionalDerivative(fmu.c, der_refs.as_ptr(), n, &tau1, 1, &1.0, column.as_mut_ptr()) }, OK, "{}", fmu.last_message());
    assert!(column[..n / 2].iter().all(|v| *v == 0.0), "a torque does not move der(q)");
    assert!(column[n / 2..].iter().all(|v| *v != 0.0), "H^-1 couples every acceleration");
    // Unknowns in another order, with a state among them.
    let unknowns = [der_refs[n - 1], state_refs[2], der_refs[n / 2]];
    let mut picked = [f64::NAN; 3];
    assert_eq!(unsafe { fmi2GetDirectionalDerivative(fmu.c, unknowns.as_ptr(), 3, &tau1, 1, &2.0, picked.as_mut_ptr()) }, OK);
    assert_eq!(picked, [2.0 * column[n - 1], 0.0, 2.0 * column[n / 2]]);
    // A known named twice adds up.
    let twice = [tau1, tau1];
    let mut summed = [f64::NAN; 1];
    assert_eq!(unsafe { fmi2GetDirectionalDerivative(fmu.c, &der_refs[n - 1], 1, twice.as_ptr(), 2, [0.5, 1.5].as_ptr(), summed.as_mut_ptr()) }, OK);
    assert_eq!(summed[0], 2.0 * column[n - 1]);
}

#[test]
fn bad_calls_are_refused_with_a_message_and_nothing_written() {
    let run: AnyRunParams = RunParams::default().into();
    let fmu = me(Kind::Plant, "dd-refused", &run);
    let n = fmu.interface.state_count();
    let der_refs = derivative_refs(&fmu);
    let tau1 = fmu.vr("tau[1]");
    let mut out = [f64::NAN; 1];
    let call = |unknowns: &[u32], knowns: &[u32], seed: &[f64], out: &mut [f64]| unsafe { fmi2GetDirectionalDerivative(fmu.c, unknowns.as_ptr(), unknowns.len(), knowns.as_ptr(), knowns.len(), seed.as_ptr(), out.as_mut_ptr()) };
    // A parameter as a known, an input as an unknown, a value reference past the table.
    assert_eq!(call(&der_refs[..1], &[fmu.vr("m_base")], &[1.0], &mut out), ERROR);
    assert!(fmu.last_message().contains("neither a continuous state nor a real input"), "{}", fmu.last_message());
    assert_eq!(call(&[tau1], &[tau1], &[1.0], &mut out), ERROR);
    assert!(fmu.last_message().contains("neither a state derivative der(..) nor a continuous state"), "{}", fmu.last_message());
    assert_eq!(call(&der_refs[..1], &[1_000_000], &[1.0], &mut out), ERROR);
    // A non-finite direction.
    assert_eq!(call(&der_refs[..1], &[tau1], &[f64::NAN], &mut out), ERROR);
    assert!(fmu.last_message().contains("dvKnown[0] = NaN is not finite"), "{}", fmu.last_message());
    // NULL arrays with entries.
    assert_eq!(unsafe { fmi2GetDirectionalDerivative(fmu.c, std::ptr::null(), 1, &tau1, 1, &1.0, out.as_mut_ptr()) }, ERROR);
    assert_eq!(unsafe { fmi2GetDirectionalDerivative(fmu.c, der_refs.as_ptr(), 1, &tau1, 1, std::ptr::null(), out.as_mut_ptr()) }, ERROR);
    assert_eq!(unsafe { fmi2GetDirectionalDerivative(fmu.c, der_refs.as_ptr(), 1, &tau1, 1, &1.0, std::ptr::null_mut()) }, ERROR);
    assert!(out[0].is_nan(), "nothing written on a refusal");
    // A co-simulation instance does not provide it.
    let interface = Interface::new(Kind::Plant, &run).unwrap();
    let cs = Fmu::try_instantiate_as(FMI2_CO_SIMULATION, interface.guid(), Some(&fmu::resources("dd-cs", Kind::Plant, &run)), true).unwrap();
    assert_eq!(unsafe { fmi2GetDirectionalDerivative(cs.c, der_refs.as_ptr(), 1, &tau1, 1, &1.0, out.as_mut_ptr()) }, ERROR);
    assert!(cs.last_message().contains("a Model Exchange function"), "{}", cs.last_message());
    // Not before initialization.
    let early = Fmu::try_instantiate_as(FMI2_MODEL_EXCHANGE, interface.guid(), Some(&fmu::resources("dd-early", Kind::Plant, &run)), true).unwrap();
    assert_eq!(unsafe { fmi2GetDirectionalDerivative(early.c, der_refs.as_ptr(), 1, &tau1, 1, &1.0, out.as_mut_ptr()) }, ERROR);
    assert!(early.last_message().contains("not allowed in state instantiated"), "{}", early.last_message());
    assert!(out[0].is_nan());
    // Past the divergence bounds: fmi2Discard, as fmi2GetDerivatives.
    let mut x = vec![0.0; n];
    x[0] = 2.0;
    assert_eq!(unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), n) }, OK);
    assert_eq!(call(&der_refs[..1], &[tau1], &[1.0], &mut out), fmu::DISCARD);
    assert!(fmu.last_message().contains("exceeds the bound"), "{}", fmu.last_message());
    assert!(out[0].is_nan());
}
