//! The committed default descriptions (`fmu/modelDescription.xml` of the closed loop and
//! one per other kind) must be exactly what the variable tables generate. Regenerate with
//! `FBRMS_BLESS=1 cargo test --test fmi_description`.

use std::collections::HashSet;

use fbrms::fmi::description::{committed_path, guid_of};
use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::fmi::variables::{Causality, Initial, VarType, Variability};
use fbrms::RunParams;

#[test]
fn committed_model_descriptions_match_the_tables() {
    for kind in Kind::ALL {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(committed_path(kind));
        let interface = Interface::default_of(kind);
        let fresh = interface.model_description_xml();
        if std::env::var_os("FBRMS_BLESS").is_some() {
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, fresh).unwrap();
        }
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(committed == fresh, "{} is stale: regenerate it with FBRMS_BLESS=1 cargo test --test fmi_description", path.display());
    }
}

/// Every kind, for the default arm and for arms of every supported size.
fn interfaces() -> Vec<Interface> {
    let mut all = Vec::new();
    for links in 2..=6 {
        for kind in Kind::ALL {
            all.push(Interface::new(kind, &arm(links)).unwrap());
        }
    }
    all
}

/// The default arm with links added (copies of the middle one) or removed.
fn arm(links: usize) -> RunParams {
    let mut p = RunParams::default();
    p.system.links.resize(links, p.system.links[1]);
    p.gains.joint_damping.resize(links, 130.0);
    p.initial_arm_angles.resize(links, 0.3);
    p
}

#[test]
fn guid_is_in_the_description_and_derived_from_it() {
    for i in interfaces() {
        let (xml, guid) = (i.model_description_xml(), i.guid());
        assert!(xml.contains(&format!("guid=\"{guid}\"")));
        assert_eq!(guid.len(), 38);
        // Hashing the description without its GUID gives the GUID back, so a changed table changes it.
        assert_eq!(guid_of(&xml.replace(guid, "")), guid);
        let renamed = xml.replacen(&format!("name=\"{}\"", i.variables[0].name), "name=\"renamed\"", 1);
        assert_ne!(renamed, xml);
        assert_ne!(guid_of(&renamed.replace(guid, "")), guid);
    }
}

#[test]
fn the_guid_changes_with_the_kind_the_arm_and_any_start_value() {
    let all = interfaces();
    let guids: Vec<String> = all.iter().filter(|i| i.kind.has_arm()).map(|i| i.guid().to_string()).collect();
    assert_eq!(guids.iter().collect::<HashSet<_>>().len(), guids.len(), "kinds and sizes each have their own GUID");
    // The station knows the arm only through the mount port: one interface for every arm,
    // another for another module.
    let station: HashSet<&str> = all.iter().filter(|i| !i.kind.has_arm()).map(|i| i.guid()).collect();
    assert_eq!(station.len(), 1);
    assert!(!guids.iter().any(|g| station.contains(g.as_str())));
    let heavy = RunParams { station: Some(fbrms::sim::station::StationParams { inertia: [8000.0, 8000.0, 6.0e4], ..Default::default() }), ..RunParams::default() };
    let heavy_station = Interface::new(Kind::Station, &heavy).unwrap();
    assert!(!station.contains(heavy_station.guid()));
    assert_eq!(heavy_station.by_name("M_station[3]").unwrap().start, Some(6.0e4));
    assert_eq!(Interface::new(Kind::Plant, &heavy).unwrap().guid(), Interface::default_of(Kind::Plant).guid(), "the station section is the station's alone");
    let default = Interface::default_of(Kind::ClosedLoop);
    assert_eq!(Interface::new(Kind::ClosedLoop, &RunParams::default()).unwrap().guid(), default.guid(), "the GUID is a function of the interface");
    let mut heavier = RunParams::default();
    heavier.system.links[2].mass *= 1.2;
    let other = Interface::new(Kind::ClosedLoop, &heavier).unwrap();
    assert_ne!(other.guid(), default.guid());
    assert_eq!(other.by_name("m_link[3]").unwrap().start, Some(heavier.system.links[2].mass), "the file's values are the start values");
    assert!(other.model_description_xml().contains(&format!("start=\"{}\"", heavier.system.links[2].mass)));
}

#[test]
fn tables_are_sized_by_the_arm() {
    for links in 2..=6 {
        let station = Interface::new(Kind::Station, &arm(links)).unwrap();
        assert!(station.by_name("tau[1]").is_none() && station.by_name("q_m[1]").is_none() && station.by_name("m_base").is_none(), "the station has no arm");
        for kind in Kind::ALL.into_iter().filter(|k| k.has_arm()) {
            let i = Interface::new(kind, &arm(links)).unwrap();
            let gains = if kind == Kind::Plant { &[][..] } else { &["D_mc"][..] };
            for name in ["tau", "q_m", "qd_m", "m_link", "q_m_start"].iter().chain(gains) {
                assert!(i.by_name(&format!("{name}[{links}]")).is_some(), "{kind:?} {links} links: no {name}[{links}]");
                assert!(i.by_name(&format!("{name}[{}]", links + 1)).is_none(), "{kind:?} {links} links: {name}[{}]", links + 1);
            }
        }
    }
    assert!(Interface::new(Kind::ClosedLoop, &arm(7)).is_err(), "7 links are refused");
    let mut one = RunParams::default();
    one.system.links.truncate(1);
    assert!(Interface::new(Kind::Controller, &one).is_err());
}

#[test]
fn variables_are_unique_and_legal() {
    for interface in interfaces() {
        let vars = &interface.variables;
        let names: HashSet<&str> = vars.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names.len(), vars.len(), "duplicate names");
        for (i, v) in vars.iter().enumerate() {
            assert_eq!(v.value_reference as usize, i);
            assert!(!v.description.is_empty(), "{} has no description", v.name);
            match v.causality {
                Causality::Parameter => {
                    assert_eq!(v.variability, Variability::Fixed);
                    assert_eq!(v.initial, Some(Initial::Exact));
                    assert!(v.start.is_some_and(f64::is_finite));
                }
                Causality::Input => {
                    assert_eq!(v.variability, Variability::Continuous);
                    assert_eq!(v.initial, None);
                    assert!(v.start.is_some_and(f64::is_finite));
                }
                Causality::Output => {
                    assert_eq!(v.initial, Some(Initial::Calculated));
                    assert!(v.start.is_none());
                }
                Causality::Local => {
                    // Model Exchange's der(x): continuous, calculated, of an output state x.
                    assert_eq!((v.variability, v.initial), (Variability::Continuous, Some(Initial::Calculated)));
                    assert!(v.start.is_none());
                    let state = &vars[v.derivative_of.expect("the only locals are state derivatives") as usize];
                    assert_eq!(v.name, format!("der({})", state.name));
                    assert_eq!(state.causality, Causality::Output);
                }
            }
            assert_eq!(v.derivative_of.is_some(), v.causality == Causality::Local);
            if let VarType::Real = v.ty {
                if v.causality != Causality::Output {
                    assert!(v.unit.is_some(), "{} has no unit", v.name);
                }
            }
            if let Some(start) = v.start {
                assert!(v.check_value(start).is_ok(), "{}'s start value {start} is out of its own range", v.name);
            }
        }
    }
}

fn names_of(kind: Kind, causality: Causality) -> HashSet<String> {
    Interface::default_of(kind).variables.iter().filter(|v| v.causality == causality).map(|v| v.name.clone()).collect()
}

#[test]
fn every_kind_has_its_interface_under_the_shared_names() {
    let closed = Interface::default_of(Kind::ClosedLoop);
    for required in ["controller", "Kp", "Kd", "D_mc[1]", "D_mc[3]", "G[1]", "G[3]", "W", "K_b[1]", "D_b[3]", "A_x", "A_y", "T_traj", "reference_source", "dt", "relative_rank_cutoff", "x_d", "y_d", "vx_d", "vy_d", "ax_d", "ay_d", "F_base_x", "F_base_y", "M_base_z", "q_b[1]", "q_m[3]", "qd_b[1]", "qd_m[3]", "x_E", "y_E", "x_ref", "y_ref", "tracking_error", "F_ext[1]", "F_ext[3]", "base_energy", "base_energy_integral", "tau[1]", "tau[3]", "redundancy_health"] {
        assert!(closed.by_name(required).is_some(), "closed loop: missing variable {required}");
    }
    // The controller measures what the closed loop outputs as its state, and commands its torque.
    let state: HashSet<String> = ["q_b", "qd_b"].iter().flat_map(|n| (1..=3).map(move |i| format!("{n}[{i}]"))).chain(["q_m", "qd_m"].iter().flat_map(|n| (1..=3).map(move |i| format!("{n}[{i}]")))).collect();
    let controller_inputs = names_of(Kind::Controller, Causality::Input);
    assert!(state.is_subset(&controller_inputs) && state.is_subset(&names_of(Kind::ClosedLoop, Causality::Output)));
    let controller_outputs = names_of(Kind::Controller, Causality::Output);
    for name in ["tau[1]", "tau[2]", "tau[3]", "x_ref", "y_ref", "tracking_error", "redundancy_health"] {
        assert!(controller_outputs.contains(name), "controller: missing output {name}");
    }
    // Its own model of the system goes by the closed loop's parameter names.
    let controller_params = names_of(Kind::Controller, Causality::Parameter);
    for name in ["controller", "Kp", "W", "K_b[1]", "D_b[3]", "m_base", "m_link[3]", "lc_link[2]", "relative_rank_cutoff", "A_x", "q_m_start[1]"] {
        assert!(controller_params.contains(name), "controller: missing parameter {name}");
    }
    assert!(controller_params.is_subset(&names_of(Kind::ClosedLoop, Causality::Parameter)));
    // The plant takes the torque and the mount, and outputs the state under the same names.
    let mount: Vec<String> = ["mount_x", "mount_y", "mount_theta", "mount_vx", "mount_vy", "mount_omega"].map(String::from).to_vec();
    let mount_force: Vec<String> = ["mount_force_x", "mount_force_y", "mount_moment_z"].map(String::from).to_vec();
    let plant_inputs = names_of(Kind::Plant, Causality::Input);
    let plant_outputs = names_of(Kind::Plant, Causality::Output);
    for name in ["tau[1]", "tau[3]", "F_base_x", "F_base_y", "M_base_z"].map(String::from).iter().chain(&mount) {
        assert!(plant_inputs.contains(name), "plant: missing input {name}");
    }
    assert!(state.is_subset(&plant_outputs));
    for name in ["x_E", "y_E", "base_energy", "F_ext[1]", "F_ext[3]"].map(String::from).iter().chain(&mount_force) {
        assert!(plant_outputs.contains(name), "plant: missing output {name}");
    }
    assert!(names_of(Kind::Plant, Causality::Parameter).is_subset(&names_of(Kind::ClosedLoop, Causality::Parameter)));
    // The closed loop gains the whole port, the controller measures the mount.
    assert!(mount.iter().all(|m| names_of(Kind::ClosedLoop, Causality::Input).contains(m) && controller_inputs.contains(m)));
    assert!(mount_force.iter().all(|m| names_of(Kind::ClosedLoop, Causality::Output).contains(m)));
    // The station is the port's other half: the mount force in, the mount out, under the same names.
    let station_inputs = names_of(Kind::Station, Causality::Input);
    let station_outputs = names_of(Kind::Station, Causality::Output);
    assert_eq!(station_inputs, mount_force.iter().cloned().collect::<HashSet<_>>());
    // Its own coordinates and rates are outputs too: its continuous states (Model Exchange).
    let station_states = ["q_station[1]", "q_station[2]", "q_station[3]", "qd_station[1]", "qd_station[2]", "qd_station[3]"].map(String::from);
    assert_eq!(station_outputs, mount.iter().cloned().chain(["station_energy".to_string()]).chain(station_states).collect::<HashSet<_>>());
    assert!(plant_outputs.contains("mechanical_energy"));
    for name in ["M_station[1]", "M_station[3]", "K_station[2]", "D_station[3]", "q_station_start[1]", "dt"] {
        assert!(names_of(Kind::Station, Causality::Parameter).contains(name), "station: missing parameter {name}");
    }
    // The same name means the same unit and description in every kind.
    for kind in Kind::ALL {
        for v in &Interface::default_of(kind).variables {
            if let Some(c) = closed.by_name(&v.name) {
                assert_eq!((c.unit, &c.description), (v.unit, &v.description), "{}", v.name);
            }
        }
    }
}

/// The `dependencies` attribute of each output in `ModelStructure/Outputs`, by name.
fn output_dependencies(interface: &Interface) -> Vec<(String, String)> {
    let xml = interface.model_description_xml();
    let section = &xml[xml.find("<Outputs>").unwrap()..xml.find("</Outputs>").unwrap()];
    section
        .split("<Unknown ")
        .skip(1)
        .map(|u| {
            let attr = |name: &str| {
                let start = u.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                u[start..start + u[start..].find('"').unwrap()].to_string()
            };
            let index: usize = attr("index").parse().unwrap();
            (interface.variables[index - 1].name.clone(), attr("dependencies"))
        })
        .collect()
}

/// The names of the inputs an output's `dependencies` cite.
fn cited(interface: &Interface, deps: &str) -> HashSet<String> {
    cited_of(interface, deps, Causality::Input)
}

/// The names of the knowns of `causality` (inputs, or the states: outputs) that `deps` cite.
fn cited_of(interface: &Interface, deps: &str, causality: Causality) -> HashSet<String> {
    deps.split_whitespace().map(|i| &interface.variables[i.parse::<usize>().unwrap() - 1]).filter(|v| v.causality == causality).map(|v| v.name.clone()).collect()
}

#[test]
fn output_dependencies_say_what_feeds_through() {
    for kind in [Kind::ClosedLoop, Kind::Plant] {
        let interface = Interface::default_of(kind);
        for (name, deps) in output_dependencies(&interface) {
            let cited = cited(&interface, &deps);
            let has = |input: &str| cited.contains(input);
            let n = name.as_str();
            if n.starts_with('q') || n == "x_E" || n == "y_E" || n == "redundancy_health" {
                assert!(cited.is_empty(), "{kind:?} {n}: {cited:?}");
            } else if n.starts_with("base_energy") || n.starts_with("mount_") || n == "mechanical_energy" || n.starts_with("peak_base_") {
                assert!(has("mount_x") && has("mount_omega") && !has("x_d") && !has("F_base_x"), "{kind:?} {n}: {cited:?}");
            } else if n.starts_with("tau") || n.ends_with("_ref") || n == "tracking_error" || n.ends_with("_tracking_error") || n.starts_with("peak_tau") {
                // The run's figures of merit include the latest state's entry, which an
                // input changed at the communication point amends like the outputs it summarises.
                assert!(has("x_d") && has("mount_theta") && !has("F_base_x"), "{kind:?} {n}: {cited:?}");
            } else if n.starts_with("F_ext") {
                let driven = if kind == Kind::Plant { has("tau[3]") } else { has("ay_d") };
                assert!(driven && has("F_base_x") && has("mount_vy"), "{kind:?} {n}: {cited:?}");
            } else {
                panic!("unexpected output {n}");
            }
            // Model Exchange's knowns include the states: a state output depends on itself,
            // the tip on the positions, everything else on every state; the closed loop's
            // controller outputs on the states their event sample reads (the tracking error,
            // its figures and the health the positions, the base's peaks its pose, the
            // reference none).
            let states = cited_of(&interface, &deps, Causality::Output);
            let positions = states.len() == 6 && states.iter().all(|s| s.starts_with("q_"));
            match kind {
                _ if n.starts_with("q") => assert_eq!(states, HashSet::from([n.to_string()])),
                _ if n.ends_with("_E") => assert!(positions, "{n}: {states:?}"),
                Kind::ClosedLoop if n.ends_with("tracking_error") || n == "redundancy_health" => assert!(positions, "{n}: {states:?}"),
                Kind::ClosedLoop if n.starts_with("peak_base_") => assert!(states.len() == 3 && states.iter().all(|s| s.starts_with("q_b")), "{n}: {states:?}"),
                Kind::ClosedLoop if n.ends_with("_ref") => assert!(states.is_empty(), "{n}: {states:?}"),
                _ => assert_eq!(states.len(), 12, "{n}: {states:?}"),
            }
        }
    }
    // The plant, the station and the closed loop have Model Exchange (the plant and the
    // station with directional derivatives); the controller's description knows nothing of it.
    for kind in Kind::ALL {
        let xml = Interface::default_of(kind).model_description_xml().to_string();
        let me = matches!(kind, Kind::Plant | Kind::Station | Kind::ClosedLoop);
        let directional = matches!(kind, Kind::Plant | Kind::Station);
        assert_eq!(kind.has_model_exchange(), me, "{kind:?}");
        assert_eq!(xml.contains(&format!("<ModelExchange modelIdentifier=\"{}\"", kind.model_identifier())), me, "{kind:?}");
        assert_eq!(xml.contains("<Derivatives>"), me, "{kind:?}");
        assert_eq!(xml.contains("rad/s2"), me, "{kind:?}");
        let me_part = xml.find("<ModelExchange").map(|i| &xml[i..i + xml[i..].find('>').unwrap()]);
        assert_eq!(me_part.map(|p| p.contains("providesDirectionalDerivative=\"true\"")), me.then_some(directional), "{kind:?}");
        let cs_part = &xml[xml.find("<CoSimulation").unwrap()..];
        assert!(cs_part[..cs_part.find('>').unwrap()].contains("providesDirectionalDerivative=\"false\""), "{kind:?}: Co-Simulation has no directional derivatives");
    }
    // The station's outputs depend on the states they read: its own coordinate (and rate)
    // in the plane; the 6-DoF mount on the angles too.
    let station = Interface::default_of(Kind::Station);
    for (n, deps) in output_dependencies(&station) {
        let states = cited_of(&station, &deps, Causality::Output);
        let expected: HashSet<String> = match n.as_str() {
            "mount_x" | "q_station[1]" => ["q_station[1]"].map(String::from).into(),
            "mount_y" | "q_station[2]" => ["q_station[2]"].map(String::from).into(),
            "mount_theta" | "q_station[3]" => ["q_station[3]"].map(String::from).into(),
            "mount_vx" | "qd_station[1]" => ["qd_station[1]"].map(String::from).into(),
            "mount_vy" | "qd_station[2]" => ["qd_station[2]"].map(String::from).into(),
            "mount_omega" | "qd_station[3]" => ["qd_station[3]"].map(String::from).into(),
            "station_energy" => station.variables.iter().filter_map(|v| v.derivative_of).map(|vr| station.variables[vr as usize].name.clone()).collect(),
            other => panic!("unexpected station output {other}"),
        };
        assert_eq!(states, expected, "station {n}");
    }
    // Sampled-data: no input set at a communication point reaches a controller output; the
    // station's outputs are its state and energy.
    for kind in [Kind::Controller, Kind::Station] {
        let interface = Interface::default_of(kind);
        let deps = output_dependencies(&interface);
        assert_eq!(deps.len(), names_of(kind, Causality::Output).len());
        // No input; the station's (Model Exchange) name the states they read, checked above.
        assert!(deps.iter().all(|(_, d)| cited(&interface, d).is_empty()), "{kind:?}: {deps:?}");
        assert_eq!(deps.iter().all(|(_, d)| d.is_empty()), kind == Kind::Controller, "{kind:?}: {deps:?}");
    }
}

#[test]
fn model_structure_lists_every_output_in_order() {
    for interface in interfaces() {
        let xml = interface.model_description_xml();
        let outputs: Vec<usize> = interface.variables.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output).map(|(i, _)| i + 1).collect();
        let section = |tag: &str| {
            let start = xml.find(&format!("<{tag}>")).unwrap();
            let end = xml.find(&format!("</{tag}>")).unwrap();
            xml[start..end].matches("index=\"").count()
        };
        let derivatives = interface.variables.iter().filter(|v| v.derivative_of.is_some()).count();
        assert_eq!(derivatives, interface.state_count());
        assert_eq!(derivatives > 0, interface.kind.has_model_exchange());
        assert_eq!(section("Outputs"), outputs.len());
        // The state derivatives are initial unknowns too (initial="calculated").
        assert_eq!(section("InitialUnknowns"), outputs.len() + derivatives);
        let body = &xml[xml.find("<Outputs>").unwrap()..];
        let mut last = 0;
        for chunk in body.split("index=\"").skip(1).take(outputs.len()) {
            let index: usize = chunk[..chunk.find('"').unwrap()].parse().unwrap();
            assert!(index > last, "indices must ascend");
            assert!(outputs.contains(&index));
            last = index;
        }
    }
}
