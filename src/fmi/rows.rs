//! The row groups every kind's table is made of, each written once: a name, a unit and a
//! description appear here and nowhere else. A group that is an input of one kind and an
//! output of another (the state, the torque) takes the causality as an argument.

use crate::control::Law;

use super::adapter::ReferenceSource;
use super::variables::{Causality, Group, InitialDependencies, Row, TableBuilder, LAW_TYPE, REFERENCE_SOURCE_TYPE};

/// The base's three axes, with the units of a position, rate, force, stiffness and damping on each.
const BASE_AXES: [&str; 3] = ["x", "y", "rotation"];
const BASE_POSITION_UNITS: [&str; 3] = ["m", "m", "rad"];
const BASE_RATE_UNITS: [&str; 3] = ["m/s", "m/s", "rad/s"];
const BASE_FORCE_UNITS: [&str; 3] = ["N", "N", "N.m"];
const BASE_STIFFNESS_UNITS: [&str; 3] = ["N/m", "N/m", "N.m/rad"];
const BASE_DAMPING_UNITS: [&str; 3] = ["N.s/m", "N.s/m", "N.m.s/rad"];

/// The initial arm angles' name, which the joint-angle outputs' initial dependencies cite.
const Q_M_START: &str = "q_m_start";
/// The station's initial pose's name, which its mount outputs' initial dependencies cite.
const Q_STATION_START: &str = "q_station_start";

/// The closed loop's outputs a sweep reads its figures of merit from (see
/// [`run_metrics`], [`base_energy`] and [`base_energy_integral`]); a runner names them.
pub mod metric_outputs {
    pub const RMS_TRACKING_ERROR: &str = "rms_tracking_error";
    pub const MAX_TRACKING_ERROR: &str = "max_tracking_error";
    pub const PEAK_BASE_TRANSLATION: &str = "peak_base_translation";
    pub const PEAK_BASE_ROTATION: &str = "peak_base_rotation";
    /// Indexed: `peak_tau[1]` ..
    pub const PEAK_TAU: &str = "peak_tau";
    pub const BASE_ENERGY: &str = "base_energy";
    pub const BASE_ENERGY_INTEGRAL: &str = "base_energy_integral";
}

/// `name[i + 1]`: the FMI structured name of component `i`.
pub fn indexed(name: &str, i: usize) -> String {
    format!("{name}[{}]", i + 1)
}

const NON_NEGATIVE: (Option<f64>, Option<f64>) = (Some(0.0), None);
const ANY: (Option<f64>, Option<f64>) = (None, None);

pub fn law(b: &mut TableBuilder) {
    b.enumeration(
        Row::new("controller", "", format!("Null-space reaction-control law: {}", Law::codes_text())),
        &LAW_TYPE,
        |p| p.law.code() as f64,
        |p, v| p.law = Law::from_code(v as i32).expect("checked against the items"),
    );
}

pub fn reference_source(b: &mut TableBuilder) {
    b.enumeration(
        Row::new("reference_source", "", "End-effector reference: internal figure_eight (0) or the external inputs x_d..ay_d (1)"),
        &REFERENCE_SOURCE_TYPE,
        |p| p.reference_source as i32 as f64,
        |p, v| p.reference_source = ReferenceSource::from_code(v as i32).expect("checked against the items"),
    );
}

/// The controller's gains and its redundancy resolution's rank cut-off.
pub fn gains(b: &mut TableBuilder, links: usize) {
    b.parameter(Row::new("Kp", "1/s2", "Task position gain, K_p = Kp I (eq 41)"), NON_NEGATIVE, |p| p.run.gains.kp, |p, v| p.run.gains.kp = v);
    b.parameter(Row::new("Kd", "1/s", "Task velocity gain, K_d = Kd I (eq 41)"), NON_NEGATIVE, |p| p.run.gains.kd, |p, v| p.run.gains.kd = v);
    for i in 0..links {
        let row = Row::new(indexed("D_mc", i), "N.m.s/rad", format!("Joint damping of the self-motion, joint {} (D_mc, eq 42)", i + 1));
        b.parameter(row, NON_NEGATIVE, move |p| p.run.gains.joint_damping[i], move |p, v| p.run.gains.joint_damping[i] = v);
    }
    for i in 0..3 {
        let row = Row::new(indexed("G", i), BASE_DAMPING_UNITS[i], format!("BEDP base damping gain, {} axis (G, eq 29)", BASE_AXES[i]));
        b.parameter(row, NON_NEGATIVE, move |p| p.run.gains.energy_gain[i], move |p, v| p.run.gains.energy_gain[i] = v);
    }
    b.parameter(Row::new("W", "1/(N2.s)", "LQR weight of the base reaction, W = W I (eq 33); its third axis weighs N m^2 alike"), NON_NEGATIVE, |p| p.run.gains.lqr_weight, |p, v| p.run.gains.lqr_weight = v);
    b.parameter(
        Row::new("q_phi", "J/rad2", "COUPLED weight on the self-motion's displacement from the start posture (its cost is in J, twice the base energy plus this anchor)"),
        NON_NEGATIVE,
        |p| p.run.gains.coupled_posture_weight,
        |p, v| p.run.gains.coupled_posture_weight = v,
    );
    b.parameter(Row::new("q_phidot", "J.s2/rad2", "COUPLED weight on the self-motion's rate"), NON_NEGATIVE, |p| p.run.gains.coupled_posture_rate_weight, |p, v| p.run.gains.coupled_posture_rate_weight = v);
    b.parameter(
        Row::new("r_u", "J.s4/rad2", "COUPLED weight on its input, the null-space acceleration (positive)"),
        NON_NEGATIVE,
        |p| p.run.gains.coupled_input_weight,
        |p, v| p.run.gains.coupled_input_weight = v,
    );
    b.parameter(
        Row::new("coupled_refresh_period", "s", "Time between COUPLED's re-linearisations of the closed loop and Riccati updates (0: at every evaluation)"),
        NON_NEGATIVE,
        |p| p.run.gains.coupled_refresh_period,
        |p, v| p.run.gains.coupled_refresh_period = v,
    );
    b.parameter(
        Row::new("coupled_feedforward", "1", "Scale of COUPLED's feedforward of the reference's drift: 1 the quasi-static optimum, 0 the regulator alone"),
        (Some(0.0), Some(1.0)),
        |p| p.run.gains.coupled_feedforward,
        |p, v| p.run.gains.coupled_feedforward = v,
    );
    b.parameter(
        Row::new("relative_rank_cutoff", "1", "Arms of 4 or more links: directions of H_bm S weaker than this fraction of the strongest are dropped (0 keeps them all: the exact laws; below 1)"),
        (Some(0.0), Some(1.0)),
        |p| p.run.relative_rank_cutoff,
        |p, v| p.run.relative_rank_cutoff = v,
    );
}

/// The controller's floors: where it calls the arm or the redundancy resolution singular.
/// (Appended after the other rows, so that the value references of the rows older FMUs had
/// keep their numbers.)
pub fn floors(b: &mut TableBuilder) {
    b.parameter(
        Row::new("kinematic_floor", "m", "Smallest singular value of J_m below which the arm is called kinematically singular and the run stops"),
        NON_NEGATIVE,
        |p| p.run.kinematic_floor,
        |p, v| p.run.kinematic_floor = v,
    );
    b.parameter(
        Row::new("relative_health_floor", "1", "Smallest health of H_bm S relative to ||H_bm|| below which the reaction laws stop (below 1)"),
        (Some(0.0), Some(1.0)),
        |p| p.run.relative_health_floor,
        |p, v| p.run.relative_health_floor = v,
    );
}

/// The plant's divergence bounds (appended last, as [`floors`]).
pub fn divergence_bounds(b: &mut TableBuilder) {
    b.parameter(
        Row::new("max_base_translation", "m", "Divergence bound on the base's translation from the mount: beyond it the run stops as diverged"),
        NON_NEGATIVE,
        |p| p.run.max_base_translation,
        |p, v| p.run.max_base_translation = v,
    );
    b.parameter(
        Row::new("max_base_rotation", "rad", "Divergence bound on the base's rotation from the mount: beyond it the run stops as diverged"),
        NON_NEGATIVE,
        |p| p.run.max_base_rotation,
        |p, v| p.run.max_base_rotation = v,
    );
}

/// The physical system: base springs and dampers, the base body and the links.
pub fn system(b: &mut TableBuilder, links: usize) {
    for i in 0..3 {
        let row = Row::new(indexed("K_b", i), BASE_STIFFNESS_UNITS[i], format!("Base spring stiffness, {} axis", BASE_AXES[i]));
        b.parameter(row, NON_NEGATIVE, move |p| p.run.system.base_stiffness[i], move |p, v| p.run.system.base_stiffness[i] = v);
    }
    for i in 0..3 {
        let row = Row::new(indexed("D_b", i), BASE_DAMPING_UNITS[i], format!("Base viscous damping, {} axis", BASE_AXES[i]));
        b.parameter(row, NON_NEGATIVE, move |p| p.run.system.base_damping[i], move |p, v| p.run.system.base_damping[i] = v);
    }
    b.parameter(Row::new("m_base", "kg", "Mass of the base body"), NON_NEGATIVE, |p| p.run.system.base.mass, |p, v| p.run.system.base.mass = v);
    b.parameter(Row::new("I_base", "kg.m2", "Moment of inertia of the base body about its centre of mass"), NON_NEGATIVE, |p| p.run.system.base.inertia, |p, v| p.run.system.base.inertia = v);
    b.parameter(Row::new("l_base", "m", "Length of the base body, from its spring-mounted root to joint 1"), NON_NEGATIVE, |p| p.run.system.base.length, |p, v| p.run.system.base.length = v);
    b.parameter(Row::new("lc_base", "m", "Distance from the base root to the base body's centre of mass"), NON_NEGATIVE, |p| p.run.system.base.com, |p, v| p.run.system.base.com = v);
    for i in 0..links {
        let n = i + 1;
        let last = if n == links { " (the last link: joint to tip)" } else { "" };
        b.parameter(Row::new(indexed("m_link", i), "kg", format!("Mass of link {n}")), NON_NEGATIVE, move |p| p.run.system.links[i].mass, move |p, v| p.run.system.links[i].mass = v);
        b.parameter(Row::new(indexed("I_link", i), "kg.m2", format!("Moment of inertia of link {n} about its centre of mass")), NON_NEGATIVE, move |p| p.run.system.links[i].inertia, move |p, v| p.run.system.links[i].inertia = v);
        b.parameter(Row::new(indexed("l_link", i), "m", format!("Length of link {n}, joint to joint{last}")), NON_NEGATIVE, move |p| p.run.system.links[i].length, move |p, v| p.run.system.links[i].length = v);
        b.parameter(Row::new(indexed("lc_link", i), "m", format!("Distance from joint {n} to the centre of mass of link {n}")), NON_NEGATIVE, move |p| p.run.system.links[i].com, move |p, v| p.run.system.links[i].com = v);
    }
}

/// The initial arm angles (also the internal figure-eight's centre, through the tip there).
pub fn initial_arm(b: &mut TableBuilder, links: usize) {
    for i in 0..links {
        let row = Row::new(indexed(Q_M_START, i), "rad", format!("Initial angle of joint {} relative to the previous body", i + 1));
        b.parameter(row, ANY, move |p| p.run.initial_arm_angles[i], move |p, v| p.run.initial_arm_angles[i] = v);
    }
}

pub fn initial_base(b: &mut TableBuilder) {
    for i in 0..3 {
        let row = Row::new(indexed("q_b_start", i), BASE_POSITION_UNITS[i], format!("Initial base deflection from the mount, {} axis (mount axes)", BASE_AXES[i]));
        b.parameter(row, ANY, move |p| p.run.initial_base_deflection[i], move |p, v| p.run.initial_base_deflection[i] = v);
    }
}

/// The internal reference.
pub fn figure_eight(b: &mut TableBuilder) {
    b.parameter(Row::new("A_x", "m", "Figure-eight half-width in x (internal reference)"), ANY, |p| p.run.trajectory.amplitude_x, |p, v| p.run.trajectory.amplitude_x = v);
    b.parameter(Row::new("A_y", "m", "Figure-eight half-height in y (internal reference)"), ANY, |p| p.run.trajectory.amplitude_y, |p, v| p.run.trajectory.amplitude_y = v);
    b.parameter(Row::new("T_traj", "s", "Duration of the figure-eight's one cycle; the point is held afterwards"), NON_NEGATIVE, |p| p.run.trajectory.period, |p, v| p.run.trajectory.period = v);
}

pub fn step_size(b: &mut TableBuilder) {
    b.parameter(Row::new("dt", "s", "Largest internal RK4 step; a communication step is split into steps of dt, the last one shorter"), NON_NEGATIVE, |p| p.run.dt, |p, v| p.run.dt = v);
}

pub fn reference_inputs(b: &mut TableBuilder) {
    let g = Group::Reference;
    b.input(Row::new("x_d", "m", "External reference: desired tip x position"), g, |s| s.reference.position.x, |s, v| s.reference.position.x = v);
    b.input(Row::new("y_d", "m", "External reference: desired tip y position"), g, |s| s.reference.position.y, |s, v| s.reference.position.y = v);
    b.input(Row::new("vx_d", "m/s", "External reference: desired tip x velocity"), g, |s| s.reference.velocity.x, |s, v| s.reference.velocity.x = v);
    b.input(Row::new("vy_d", "m/s", "External reference: desired tip y velocity"), g, |s| s.reference.velocity.y, |s, v| s.reference.velocity.y = v);
    b.input(Row::new("ax_d", "m/s2", "External reference: desired tip x acceleration"), g, |s| s.reference.acceleration.x, |s, v| s.reference.acceleration.x = v);
    b.input(Row::new("ay_d", "m/s2", "External reference: desired tip y acceleration"), g, |s| s.reference.acceleration.y, |s, v| s.reference.acceleration.y = v);
}

pub fn base_force_inputs(b: &mut TableBuilder) {
    let g = Group::BaseForce;
    b.input(Row::new("F_base_x", "N", "External force on the base root, x, world frame"), g, |s| s.base_force.x, |s, v| s.base_force.x = v);
    b.input(Row::new("F_base_y", "N", "External force on the base root, y, world frame"), g, |s| s.base_force.y, |s, v| s.base_force.y = v);
    b.input(Row::new("M_base_z", "N.m", "External torque on the base about z"), g, |s| s.base_force.z, |s, v| s.base_force.z = v);
}

/// The mount port's pose and velocity, inertial frame: the plant's and the closed loop's
/// inputs (the base springs' far end; the controller's measurement), where the velocity is
/// held over a step and the pose moves on with it (first-order hold), or the station's
/// outputs (states: no input feeds them through; at initialization the pose is
/// `q_station_start`, at rest).
pub fn mount(b: &mut TableBuilder, causality: Causality) {
    let g = Group::Mount;
    for i in 0..3 {
        let (axis, rate) = [("x", "vx"), ("y", "vy"), ("theta", "omega")][i];
        let what = ["x position", "y position", "rotation"][i];
        let pose = Row::new(format!("mount_{axis}"), BASE_POSITION_UNITS[i], format!("Mount (the base springs' far end, a point of the station), {what}, inertial frame"));
        b.signal(causality, pose, g, &[], InitialDependencies::On(vec![indexed(Q_STATION_START, i)]), move |s| s.mount.pose[i], move |s, v| s.mount.pose[i] = v);
        let velocity = Row::new(format!("mount_{rate}"), BASE_RATE_UNITS[i], format!("Mount velocity, {what} rate, inertial frame (an input's is held over a step, the pose moving on with it)"));
        b.signal(causality, velocity, g, &[], InitialDependencies::On(vec![]), move |s| s.mount.velocity[i], move |s, v| s.mount.velocity[i] = v);
    }
}

/// What the springs and dampers put on the mount: the port's outputs (fed through from the
/// input groups `depends_on`), or the station's input (held over a step).
pub fn mount_force(b: &mut TableBuilder, causality: Causality, depends_on: &[Group]) {
    for (i, name) in ["mount_force_x", "mount_force_y", "mount_moment_z"].into_iter().enumerate() {
        let row = Row::new(name, BASE_FORCE_UNITS[i], format!("What the base springs and dampers put on the mount, {} axis, inertial frame (the moment includes the twist of off-axis translational springs)", BASE_AXES[i]));
        b.signal(causality, row, Group::MountForce, depends_on, InitialDependencies::All, move |s| s.mount_force[i], move |s, v| s.mount_force[i] = v);
    }
}

/// The station module: inertia, springs and dampers to the inertial frame, initial pose.
pub fn station(b: &mut TableBuilder) {
    const INERTIA_UNITS: [&str; 3] = ["kg", "kg", "kg.m2"];
    const INERTIA_WHAT: [&str; 3] = ["its mass", "its mass", "its moment of inertia about z"];
    for i in 0..3 {
        let row = Row::new(indexed("M_station", i), INERTIA_UNITS[i], format!("Station module's inertia on the {} axis: {}", BASE_AXES[i], INERTIA_WHAT[i]));
        b.parameter(row, NON_NEGATIVE, move |p| p.station.inertia[i], move |p, v| p.station.inertia[i] = v);
    }
    for i in 0..3 {
        let row = Row::new(indexed("K_station", i), BASE_STIFFNESS_UNITS[i], format!("Stiffness of the station module's springs to the inertial frame, {} axis", BASE_AXES[i]));
        b.parameter(row, NON_NEGATIVE, move |p| p.station.stiffness[i], move |p, v| p.station.stiffness[i] = v);
    }
    for i in 0..3 {
        let row = Row::new(indexed("D_station", i), BASE_DAMPING_UNITS[i], format!("Viscous damping of the station module to the inertial frame, {} axis", BASE_AXES[i]));
        b.parameter(row, NON_NEGATIVE, move |p| p.station.damping[i], move |p, v| p.station.damping[i] = v);
    }
    for i in 0..3 {
        let row = Row::new(indexed(Q_STATION_START, i), BASE_POSITION_UNITS[i], format!("Initial pose of the station module (the mount), {} axis, inertial frame; it starts at rest", BASE_AXES[i]));
        b.parameter(row, ANY, move |p| p.station.initial_pose[i], move |p, v| p.station.initial_pose[i] = v);
    }
}

/// The station module's energy, a function of its state alone.
pub fn station_energy(b: &mut TableBuilder) {
    let row = Row::new("station_energy", "J", "Station module's energy: kinetic plus its springs' (with the plant's mechanical_energy, the coupled system's energy)");
    b.output(row, &[], InitialDependencies::All, |s| s.station_energy);
}

/// The plant's mechanical energy, which depends on the mount through its springs.
pub fn mechanical_energy(b: &mut TableBuilder, depends_on: &[Group]) {
    let row = Row::new("mechanical_energy", "J", "Mechanical energy of arm and base: kinetic in the inertial frame plus the base springs' (the torques, the base force and a moving mount put power in)");
    b.output(row, depends_on, InitialDependencies::All, |s| s.mechanical_energy);
}

/// The state `q_b, q_m, qd_b, qd_m`: the plant's (and the closed loop's) outputs, which have
/// no direct feedthrough, or the controller's measurement inputs, under the same names. At
/// initialization the base's pose is its deflection from the mount (`q_b_start` and the
/// mount inputs), the arm at `q_m_start`, everything at rest.
pub fn state(b: &mut TableBuilder, links: usize, causality: Causality) {
    let g = Group::MeasuredState;
    let on = |names: Vec<String>| InitialDependencies::On(names);
    for i in 0..3 {
        let row = Row::new(indexed("q_b", i), BASE_POSITION_UNITS[i], format!("Base root pose, {} axis, inertial frame (the deflection on the fixed mount)", BASE_AXES[i]));
        b.signal(causality, row, g, &[], InitialDependencies::All, move |s| s.state.q_b[i], move |s, v| s.state.q_b[i] = v);
    }
    for i in 0..links {
        let row = Row::new(indexed("q_m", i), "rad", format!("Angle of joint {}", i + 1));
        b.signal(causality, row, g, &[], on(vec![indexed(Q_M_START, i)]), move |s| s.state.q_m[i], move |s, v| s.state.q_m[i] = v);
    }
    for i in 0..3 {
        let row = Row::new(indexed("qd_b", i), BASE_RATE_UNITS[i], format!("Base root velocity, {} axis, inertial frame", BASE_AXES[i]));
        b.signal(causality, row, g, &[], on(vec![]), move |s| s.state.qd_b[i], move |s, v| s.state.qd_b[i] = v);
    }
    for i in 0..links {
        let row = Row::new(indexed("qd_m", i), "rad/s", format!("Rate of joint {}", i + 1));
        b.signal(causality, row, g, &[], on(vec![]), move |s| s.state.qd_m[i], move |s, v| s.state.qd_m[i] = v);
    }
}

pub fn tip(b: &mut TableBuilder) {
    b.output(Row::new("x_E", "m", "End-effector (tip) x position, inertial frame"), &[], InitialDependencies::All, |s| s.tip.x);
    b.output(Row::new("y_E", "m", "End-effector (tip) y position, inertial frame"), &[], InitialDependencies::All, |s| s.tip.y);
}

/// The reference in use and the tracking error, fed through from the external reference `depends_on`.
pub fn tracking(b: &mut TableBuilder, depends_on: &[Group]) {
    b.output(Row::new("x_ref", "m", "Reference tip x position in use, mount frame (internal figure-eight or x_d)"), depends_on, InitialDependencies::All, |s| s.reference_position.x);
    b.output(Row::new("y_ref", "m", "Reference tip y position in use, mount frame (internal figure-eight or y_d)"), depends_on, InitialDependencies::All, |s| s.reference_position.y);
    b.output(Row::new("tracking_error", "m", "Tracking error norm |x - x_d| (the reference carried with the mount)"), depends_on, InitialDependencies::All, |s| s.tracking_error);
}

pub fn reaction(b: &mut TableBuilder, depends_on: &[Group]) {
    for i in 0..3 {
        let row = Row::new(indexed("F_ext", i), BASE_FORCE_UNITS[i], format!("Reaction of the arm on the base, F_ext = H_bm qdd_m + C_b (eq 7), {} axis", BASE_AXES[i]));
        b.output(row, depends_on, InitialDependencies::All, move |s| s.reaction[i]);
    }
}

/// The base energy relative to the mount, which feeds it through `depends_on`.
pub fn base_energy(b: &mut TableBuilder, depends_on: &[Group]) {
    let row = Row::new(metric_outputs::BASE_ENERGY, "J", "Base energy E_b = 1/2 qd_b^T H_b qd_b + 1/2 q_b^T K_b q_b (eq 25), of the deflection and rate relative to the mount");
    b.output(row, depends_on, InitialDependencies::All, |s| s.base_energy);
}

pub fn base_energy_integral(b: &mut TableBuilder, depends_on: &[Group]) {
    b.output(Row::new(metric_outputs::BASE_ENERGY_INTEGRAL, "J.s", "Time integral of E_b since the start (trapezoidal over the internal steps)"), depends_on, InitialDependencies::All, |s| s.base_energy_integral);
}

/// The joint torques: the controller's (and the closed loop's) output, or the plant's input.
pub fn torque(b: &mut TableBuilder, links: usize, causality: Causality, depends_on: &[Group]) {
    for i in 0..links {
        let row = Row::new(indexed("tau", i), "N.m", format!("Torque of joint {} commanded by the controller", i + 1));
        b.signal(causality, row, Group::Torque, depends_on, InitialDependencies::All, move |s| s.tau[i], move |s, v| s.tau[i] = v);
    }
}

pub fn redundancy_health(b: &mut TableBuilder) {
    b.output(
        Row::new("redundancy_health", "", "Health of the redundancy resolution: smallest kept singular value of H_bm S over ||H_bm||_F (dimensionless); the reaction laws stop below 5e-3"),
        &[],
        InitialDependencies::All,
        |s| s.redundancy_health,
    );
}

/// The closed loop's figures of merit over its internal steps since the start, the start
/// included: what `fbrms simulate` reports (in SI units), so that a sweep needs only the
/// FMU. The latest state's entry feels an input changed at the communication point as the
/// output it summarises does: the tracking error and the torque the reference
/// (`tracking_depends_on`), the base's deflection the mount (`deflection_depends_on`).
pub fn run_metrics(b: &mut TableBuilder, links: usize, tracking_depends_on: &[Group], deflection_depends_on: &[Group]) {
    use metric_outputs::*;
    let all = || InitialDependencies::All;
    b.output(Row::new(RMS_TRACKING_ERROR, "m", "RMS of the tracking error |x - x_d| over the internal steps since the start"), tracking_depends_on, all(), |s| s.run_metrics.rms_error);
    b.output(Row::new(MAX_TRACKING_ERROR, "m", "Largest tracking error |x - x_d| since the start"), tracking_depends_on, all(), |s| s.run_metrics.max_error);
    b.output(Row::new(PEAK_BASE_TRANSLATION, "m", "Largest base translation |(x_b, y_b)| from the mount since the start"), deflection_depends_on, all(), |s| s.run_metrics.peak_base_translation);
    b.output(Row::new(PEAK_BASE_ROTATION, "rad", "Largest base rotation |theta_b| from the mount since the start"), deflection_depends_on, all(), |s| s.run_metrics.peak_base_rotation);
    for i in 0..links {
        let row = Row::new(indexed(PEAK_TAU, i), "N.m", format!("Largest |torque| of joint {} since the start", i + 1));
        b.output(row, tracking_depends_on, all(), move |s| s.run_metrics.peak_tau[i]);
    }
}
