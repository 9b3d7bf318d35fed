//! The controller and plant FMUs coupled by a master through their C signatures: a
//! Gauss-Seidel master reproduces the closed loop bitwise, a Jacobi master delays each
//! torque by one communication step (an error first order in the step), the mount force is
//! the spring law of the state outputs, and a constant mount offset changes no tracking.

use fbrms::fmi::interface::Interface;
use fbrms::fmi::kind::Kind;
use fbrms::{Law, RunParams};

#[path = "common/fmu.rs"]
mod fmu;
use fmu::{state_names, torque_names};
use fmu::{resources, Fmu, OK};

fn four_links() -> RunParams {
    RunParams::from_json(include_str!("../examples/params/four_links.json")).unwrap()
}

fn instance(kind: Kind, params: &RunParams, label: &str) -> Fmu {
    let interface = Interface::new(kind, params).unwrap();
    Fmu::instantiate(&interface, &resources(&format!("split-{label}-{}", kind.name()), kind, params), false)
}

fn connect(from: &Fmu, to: &Fmu, names: &[String]) {
    for name in names {
        assert_eq!(to.try_set_real(name, from.real(name)), OK, "{name}: {}", to.last_message());
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Master {
    /// The controller steps first and the plant steps with the torque just computed.
    GaussSeidel,
    /// Both step at once on the outputs of the last communication point.
    Jacobi,
}

/// Controller and plant of `params` under `law`, the mount `mount` given to both, run for
/// `seconds` at steps of `h`; `observe(k, controller, plant)` at every communication point
/// after the inputs are set (before the steps).
struct Pair {
    controller: Fmu,
    plant: Fmu,
    states: Vec<String>,
    torques: Vec<String>,
}

impl Pair {
    fn new(params: &RunParams, law: Law, label: &str, mount: &[(&str, f64)], seconds: f64) -> Pair {
        let n = params.system.arm_links();
        let controller = instance(Kind::Controller, params, label).start(mount, &[("controller", law.code())], seconds);
        let plant = instance(Kind::Plant, params, label).start(mount, &[], seconds);
        Pair { controller, plant, states: state_names(n), torques: torque_names(n) }
    }

    fn run(&self, master: Master, seconds: f64, h: f64, mut observe: impl FnMut(u64, &Fmu, &Fmu)) {
        for k in 0..(seconds / h).round() as u64 {
            let (t, next) = (k as f64 * h, (k + 1) as f64 * h);
            match master {
                Master::GaussSeidel => {
                    connect(&self.plant, &self.controller, &self.states);
                    assert_eq!(self.controller.step(t, next - t), OK, "{}", self.controller.last_message());
                    connect(&self.controller, &self.plant, &self.torques);
                }
                Master::Jacobi => {
                    connect(&self.controller, &self.plant, &self.torques);
                    connect(&self.plant, &self.controller, &self.states);
                    assert_eq!(self.controller.step(t, next - t), OK, "{}", self.controller.last_message());
                }
            }
            observe(k, &self.controller, &self.plant);
            assert_eq!(self.plant.step(t, next - t), OK, "{}", self.plant.last_message());
        }
    }
}

/// The closed loop's values of `names` and the pair's, at every communication point, once
/// the torque over the coming step is known to both.
fn gauss_seidel_against_closed_loop(params: &RunParams, law: Law, label: &str, seconds: f64) {
    let h = 1e-3;
    let closed = instance(Kind::ClosedLoop, params, label).start(&[], &[("controller", law.code())], seconds);
    let pair = Pair::new(params, law, label, &[], seconds);
    let plant_outputs: Vec<String> = pair.states.iter().cloned().chain(["x_E", "y_E", "base_energy", "F_ext[1]", "F_ext[2]", "F_ext[3]", "mount_force_x", "mount_moment_z"].map(String::from)).collect();
    let controller_outputs: Vec<String> = pair.torques.iter().cloned().chain(["tracking_error", "x_ref", "y_ref", "redundancy_health"].map(String::from)).collect();
    pair.run(Master::GaussSeidel, seconds, h, |k, controller, plant| {
        for (fmu, names) in [(plant, &plant_outputs), (controller, &controller_outputs)] {
            for name in names {
                assert_eq!(fmu.real(name).to_bits(), closed.real(name).to_bits(), "{label} {law} step {k}: {name} {} against the closed loop's {}", fmu.real(name), closed.real(name));
            }
        }
        let t = k as f64 * h;
        assert_eq!(closed.step(t, (k + 1) as f64 * h - t), OK);
    });
}

#[test]
fn a_gauss_seidel_master_reproduces_the_closed_loop_bitwise() {
    for law in Law::ALL {
        gauss_seidel_against_closed_loop(&RunParams::default(), law, &format!("three-{}", law.name()), 2.0);
    }
    for law in [Law::Bedp, Law::Lqr] {
        gauss_seidel_against_closed_loop(&four_links(), law, &format!("four-{}", law.name()), 1.0);
    }
}

/// Largest |q_b| difference between the Gauss-Seidel and the Jacobi runs over `seconds`.
fn jacobi_departure(h: f64, seconds: f64) -> f64 {
    let params = RunParams { dt: h, ..RunParams::default() };
    let label = format!("jacobi-{}", (h * 1e6).round());
    let runs: Vec<Vec<f64>> = [Master::GaussSeidel, Master::Jacobi]
        .into_iter()
        .map(|master| {
            let pair = Pair::new(&params, Law::Lqr, &format!("{label}-{master:?}"), &[], seconds);
            let mut series = Vec::new();
            pair.run(master, seconds, h, |_, _, plant| series.extend(["q_b[1]", "q_b[2]"].map(|n| plant.real(n))));
            series
        })
        .collect();
    runs[0].iter().zip(&runs[1]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

#[test]
fn a_jacobi_master_delays_the_torque_by_one_step_an_error_first_order_in_the_step() {
    let (coarse, fine) = (jacobi_departure(2e-3, 4.0), jacobi_departure(1e-3, 4.0));
    assert!(fine > 0.0, "the delay changes the run");
    let order = (coarse / fine).log2();
    eprintln!("Jacobi departure from Gauss-Seidel over 4 s: {coarse:e} m at 2 ms, {fine:e} m at 1 ms: order {order}");
    assert!((0.8..1.2).contains(&order), "departure {coarse:e} m at 2 ms, {fine:e} m at 1 ms: order {order}");
}

#[test]
fn the_mount_force_is_the_spring_law_of_the_state_outputs() {
    let (k, d) = ([1748.0, 751.0, 39321.0], [40.0, 25.0, 300.0]);
    let params = RunParams { system: fbrms::SystemParams { base_damping: d, ..Default::default() }, ..RunParams::default() };
    let mount = [("mount_x", 0.02), ("mount_y", -0.01), ("mount_theta", 0.03), ("mount_vx", 0.004), ("mount_vy", 0.002), ("mount_omega", -0.001)];
    let plant = instance(Kind::Plant, &params, "mount-law").start(&mount, &[], 2.0);
    plant.set_reals(&[("tau[1]", 40.0), ("tau[2]", -25.0), ("F_base_x", 30.0)]);
    for step in 0..200 {
        let t = step as f64 * 1e-3;
        assert_eq!(plant.step(t, (step + 1) as f64 * 1e-3 - t), OK);
        let q: Vec<f64> = ["q_b[1]", "q_b[2]", "q_b[3]"].map(|n| plant.real(n)).to_vec();
        let qd: Vec<f64> = ["qd_b[1]", "qd_b[2]", "qd_b[3]"].map(|n| plant.real(n)).to_vec();
        // The mount set at t = 0 has moved on with its velocity since.
        let v: Vec<f64> = mount[3..].iter().map(|m| m.1).collect();
        let p: Vec<f64> = mount[..3].iter().zip(&v).map(|(m, v)| m.1 + v * (step + 1) as f64 * 1e-3).collect();
        // Deflection and its rate in the mount's axes; the springs along those axes.
        let (s, c) = p[2].sin_cos();
        let axes = |x: f64, y: f64| (c * x + s * y, -s * x + c * y);
        let (dx, dy) = axes(q[0] - p[0], q[1] - p[1]);
        let (dvx, dvy) = axes(qd[0] - v[0], qd[1] - v[1]);
        let load = [k[0] * dx + d[0] * dvx, k[1] * dy + d[1] * dvy, k[2] * (q[2] - p[2]) + d[2] * (qd[2] - v[2])];
        let expected = [c * load[0] - s * load[1], s * load[0] + c * load[1], load[2] - (k[0] - k[1]) * dx * dy];
        for (name, e) in ["mount_force_x", "mount_force_y", "mount_moment_z"].iter().zip(expected) {
            let got = plant.real(name);
            assert!((got - e).abs() <= 1e-12 * e.abs().max(1.0), "step {step}: {name} {got} against the spring law's {e}");
        }
    }
}

/// The tracking error of the closed loop and of the Gauss-Seidel pair over `seconds`, the
/// mount inputs set once at initialization; and where the base root ends (x).
fn tracking_on_a_mount(law: Law, mount: &[(&str, f64)], label: &str, seconds: f64) -> (Vec<f64>, Vec<f64>, f64) {
    let steps = (seconds / 1e-3).round() as u64;
    let label = format!("mount-{label}-{}", law.name());
    let f = instance(Kind::ClosedLoop, &RunParams::default(), &label).start(mount, &[("controller", law.code())], seconds);
    let mut closed_loop = Vec::new();
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        assert_eq!(f.step(t, (k + 1) as f64 * 1e-3 - t), OK);
        closed_loop.push(f.real("tracking_error"));
    }
    let mut split = Vec::new();
    let pair = Pair::new(&RunParams::default(), law, &label, mount, seconds);
    pair.run(Master::GaussSeidel, seconds, 1e-3, |_, controller, _| split.push(controller.real("tracking_error")));
    // Bitwise on a mount at rest; a gliding one is measured by the controller FMU as set pose
    // plus velocity times time, by the closed loop's controller where its plant moved it.
    let (a, b) = (pair.plant.real("q_b[1]"), f.real("q_b[1]"));
    assert!((a - b).abs() <= 1e-12 * b.abs(), "the pair's plant ends at {a}, the closed loop's at {b}");
    (closed_loop, split, f.real("q_b[1]"))
}

#[test]
fn a_mount_offset_or_glide_with_everything_relative_to_it_changes_no_tracking() {
    let seconds = 3.0;
    // A constant offset; and a mount set once gliding at constant velocity, whose pose the
    // FMUs move on with it (the master never sets it again, only the torque and state).
    type Case<'a> = (&'a str, &'a [(&'a str, f64)], f64);
    let cases: [Case; 2] = [("offset", &[("mount_x", 0.4), ("mount_y", -0.3), ("mount_theta", 0.05)], 0.4), ("glide", &[("mount_vx", 0.02), ("mount_vy", -0.01)], 0.02 * seconds)];
    for law in [Law::None, Law::Lqr] {
        let (fixed, fixed_split, fixed_x) = tracking_on_a_mount(law, &[], "fixed", seconds);
        assert!(fixed.iter().any(|e| *e > 1e-5), "the figure-eight is tracked with some error");
        for (label, mount, shift) in cases {
            let (moved, moved_split, moved_x) = tracking_on_a_mount(law, mount, label, seconds);
            let worst = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(worst(&fixed, &moved) < 1e-12, "{law} {label}: closed loop {}", worst(&fixed, &moved));
            assert!(worst(&fixed_split, &moved_split) < 1e-12, "{law} {label}: controller and plant {}", worst(&fixed_split, &moved_split));
            // The base did move with the mount: the inputs are no no-op.
            assert!((moved_x - fixed_x - shift).abs() < 0.02 * shift.abs().max(0.1), "{law} {label}: q_b[1] {moved_x} against {fixed_x} + {shift}");
        }
    }
}
