//! The row groups every kind's table is made of, each written once: a name, a unit and a
//! description appear here and nowhere else. A group that is an input of one kind and an
//! output of another (the state, the torque) takes the causality as an argument.

use crate::control::Law;
use crate::params::{AnyRunParams, AnyStationParams, ModelKind};

use super::adapter::{FmuParams, ReferenceSource};
use super::variables::{Causality, Group, InitialDependencies, Row, StateDependencies, TableBuilder, LAW_TYPE, REFERENCE_SOURCE_TYPE};

/// The names and units of one dimension's base coordinates, as the rows spell them.
pub struct BaseNames {
    /// Each coordinate's name in descriptions.
    pub axes: &'static [&'static str],
    pub position_units: &'static [&'static str],
    pub rate_units: &'static [&'static str],
    pub force_units: &'static [&'static str],
    pub stiffness_units: &'static [&'static str],
    pub damping_units: &'static [&'static str],
    /// The mount port's pose and velocity inputs, and its force outputs.
    pub mount_pose: &'static [&'static str],
    pub mount_rate: &'static [&'static str],
    pub mount_force: &'static [&'static str],
    /// The external base force inputs.
    pub base_force: &'static [&'static str],
}

/// The planar base `(x, y, theta)`.
pub const PLANAR_BASE: BaseNames = BaseNames {
    axes: &["x", "y", "rotation"],
    position_units: &["m", "m", "rad"],
    rate_units: &["m/s", "m/s", "rad/s"],
    force_units: &["N", "N", "N.m"],
    stiffness_units: &["N/m", "N/m", "N.m/rad"],
    damping_units: &["N.s/m", "N.s/m", "N.m.s/rad"],
    mount_pose: &["mount_x", "mount_y", "mount_theta"],
    mount_rate: &["mount_vx", "mount_vy", "mount_omega"],
    mount_force: &["mount_force_x", "mount_force_y", "mount_moment_z"],
    base_force: &["F_base_x", "F_base_y", "M_base_z"],
};

/// The spatial base `(x, y, z, rx, ry, rz)`: the PX PY PZ RX RY RZ chain's coordinates.
pub const SPATIAL_BASE: BaseNames = BaseNames {
    axes: &["x", "y", "z", "rx", "ry", "rz"],
    position_units: &["m", "m", "m", "rad", "rad", "rad"],
    rate_units: &["m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"],
    force_units: &["N", "N", "N", "N.m", "N.m", "N.m"],
    stiffness_units: &["N/m", "N/m", "N/m", "N.m/rad", "N.m/rad", "N.m/rad"],
    damping_units: &["N.s/m", "N.s/m", "N.s/m", "N.m.s/rad", "N.m.s/rad", "N.m.s/rad"],
    mount_pose: &["mount_x", "mount_y", "mount_z", "mount_rx", "mount_ry", "mount_rz"],
    mount_rate: &["mount_vx", "mount_vy", "mount_vz", "mount_wx", "mount_wy", "mount_wz"],
    mount_force: &["mount_force_x", "mount_force_y", "mount_force_z", "mount_moment_x", "mount_moment_y", "mount_moment_z"],
    base_force: &["F_base_x", "F_base_y", "F_base_z", "M_base_x", "M_base_y", "M_base_z"],
};

/// The sizes and names a kind's table is built for: the model's dimension, its joints and
/// its task rows.
pub struct Layout {
    pub model: ModelKind,
    pub joints: usize,
    pub base: &'static BaseNames,
    /// The tracked rows of the tip position, as `x`, `y`, `z`.
    pub task: Vec<&'static str>,
}

impl Layout {
    pub fn of(params: &FmuParams) -> Layout {
        match &params.run {
            AnyRunParams::Planar(run) => Layout { model: ModelKind::Planar, joints: run.system.arm_links(), base: &PLANAR_BASE, task: vec!["x", "y"] },
            AnyRunParams::Spatial(run) => {
                let rows = crate::params::spatial::task_rows(&run.system.task).unwrap_or_default();
                Layout { model: ModelKind::Spatial, joints: run.system.joints.len(), base: &SPATIAL_BASE, task: rows.iter().map(|&r| ["x", "y", "z"][r]).collect() }
            }
        }
    }

    /// Base coordinates `N_b`.
    pub fn base_coordinates(&self) -> usize {
        self.base.axes.len()
    }

    fn planar(&self) -> bool {
        self.model == ModelKind::Planar
    }
}

/// Reads a planar run's parameter (a planar table is only ever built over planar parameters).
fn planar_get(p: &FmuParams, get: impl Fn(&crate::params::RunParams) -> f64) -> f64 {
    match &p.run {
        AnyRunParams::Planar(run) => get(run),
        AnyRunParams::Spatial(_) => f64::NAN,
    }
}

fn planar_set(p: &mut FmuParams, set: impl FnOnce(&mut crate::params::RunParams)) {
    if let AnyRunParams::Planar(run) = &mut p.run {
        set(run)
    }
}

type SpatialRun = crate::params::RunParams<crate::params::SpatialSystemParams>;

fn spatial_get(p: &FmuParams, get: impl Fn(&SpatialRun) -> f64) -> f64 {
    match &p.run {
        AnyRunParams::Spatial(run) => get(run),
        AnyRunParams::Planar(_) => f64::NAN,
    }
}

fn spatial_set(p: &mut FmuParams, set: impl FnOnce(&mut SpatialRun)) {
    if let AnyRunParams::Spatial(run) = &mut p.run {
        set(run)
    }
}

/// `$run`'s field path on the run parameters of either model, as a getter and a setter.
macro_rules! either_field {
    ($($path:tt)+) => {
        (
            move |p: &FmuParams| crate::params::either!(&p.run, r => r.$($path)+),
            move |p: &mut FmuParams, v: f64| crate::params::either!(&mut p.run, r => r.$($path)+ = v),
        )
    };
}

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

pub fn reference_source(b: &mut TableBuilder, l: &Layout) {
    let inputs = reference_input_names(l).iter().map(|(name, _)| name.clone()).collect::<Vec<_>>().join(", ");
    let description = match l.planar() {
        true => "End-effector reference: internal figure_eight (0) or the external inputs x_d..ay_d (1)".to_string(),
        false => format!("End-effector reference: internal figure_eight (0) or the external inputs {inputs} (1)"),
    };
    b.enumeration(
        Row::new("reference_source", "", description),
        &REFERENCE_SOURCE_TYPE,
        |p| p.reference_source as i32 as f64,
        |p, v| p.reference_source = ReferenceSource::from_code(v as i32).expect("checked against the items"),
    );
}

/// The controller's gains and its redundancy resolution's rank cut-off.
pub fn gains(b: &mut TableBuilder, l: &Layout) {
    let (get, set) = either_field!(gains.kp);
    b.parameter(Row::new("Kp", "1/s2", "Task position gain, K_p = Kp I (eq 41)"), NON_NEGATIVE, get, set);
    let (get, set) = either_field!(gains.kd);
    b.parameter(Row::new("Kd", "1/s", "Task velocity gain, K_d = Kd I (eq 41)"), NON_NEGATIVE, get, set);
    for i in 0..l.joints {
        let row = Row::new(indexed("D_mc", i), "N.m.s/rad", format!("Joint damping of the self-motion, joint {} (D_mc, eq 42)", i + 1));
        let (get, set) = either_field!(gains.joint_damping[i]);
        b.parameter(row, NON_NEGATIVE, get, set);
    }
    for i in 0..l.base_coordinates() {
        let row = Row::new(indexed("G", i), l.base.damping_units[i], format!("BEDP base damping gain, {} axis (G, eq 29)", l.base.axes[i]));
        let (get, set) = either_field!(gains.energy_gain[i]);
        b.parameter(row, NON_NEGATIVE, get, set);
    }
    let w = match l.planar() {
        true => "LQR weight of the base reaction, W = W I (eq 33); its third axis weighs N m^2 alike",
        false => "LQR weight of the base reaction, W = W I (eq 33); its rotation axes weigh N m^2 alike",
    };
    let (get, set) = either_field!(gains.lqr_weight);
    b.parameter(Row::new("W", "1/(N2.s)", w), NON_NEGATIVE, get, set);
    let (get, set) = either_field!(gains.coupled_posture_weight);
    b.parameter(Row::new("q_phi", "J/rad2", "COUPLED weight on the self-motion's displacement from the start posture (its cost is in J, twice the base energy plus this anchor)"), NON_NEGATIVE, get, set);
    let (get, set) = either_field!(gains.coupled_posture_rate_weight);
    b.parameter(Row::new("q_phidot", "J.s2/rad2", "COUPLED weight on the self-motion's rate"), NON_NEGATIVE, get, set);
    let (get, set) = either_field!(gains.coupled_input_weight);
    b.parameter(Row::new("r_u", "J.s4/rad2", "COUPLED weight on its input, the null-space acceleration (positive)"), NON_NEGATIVE, get, set);
    let (get, set) = either_field!(gains.coupled_refresh_period);
    b.parameter(Row::new("coupled_refresh_period", "s", "Time between COUPLED's re-linearisations of the closed loop and Riccati updates (0: at every evaluation)"), NON_NEGATIVE, get, set);
    let (get, set) = either_field!(gains.coupled_feedforward);
    b.parameter(Row::new("coupled_feedforward", "1", "Scale of COUPLED's feedforward of the reference's drift: 1 the quasi-static optimum, 0 the regulator alone"), (Some(0.0), Some(1.0)), get, set);
    let cutoff = match l.planar() {
        true => "Arms of 4 or more links: directions of H_bm S weaker than this fraction of the strongest are dropped (0 keeps them all: the exact laws; below 1)",
        false => "Arms with more than one redundant direction: directions of H_bm S weaker than this fraction of the strongest are dropped (0 keeps them all: the exact laws; below 1)",
    };
    let (get, set) = either_field!(relative_rank_cutoff);
    b.parameter(Row::new("relative_rank_cutoff", "1", cutoff), (Some(0.0), Some(1.0)), get, set);
}

/// The controller's floors: where it calls the arm or the redundancy resolution singular.
/// (Appended after the other rows, so that the value references of the rows older FMUs had
/// keep their numbers.)
pub fn floors(b: &mut TableBuilder) {
    let (get, set) = either_field!(kinematic_floor);
    b.parameter(Row::new("kinematic_floor", "m", "Smallest singular value of J_m below which the arm is called kinematically singular and the run stops"), NON_NEGATIVE, get, set);
    let (get, set) = either_field!(relative_health_floor);
    b.parameter(Row::new("relative_health_floor", "1", "Smallest health of H_bm S relative to ||H_bm|| below which the reaction laws stop (below 1)"), (Some(0.0), Some(1.0)), get, set);
}

/// The plant's divergence bounds (appended last, as [`floors`]).
pub fn divergence_bounds(b: &mut TableBuilder) {
    let (get, set) = either_field!(max_base_translation);
    b.parameter(Row::new("max_base_translation", "m", "Divergence bound on the base's translation from the mount: beyond it the run stops as diverged"), NON_NEGATIVE, get, set);
    let (get, set) = either_field!(max_base_rotation);
    b.parameter(Row::new("max_base_rotation", "rad", "Divergence bound on the base's rotation from the mount: beyond it the run stops as diverged"), NON_NEGATIVE, get, set);
}

/// The physical system: base springs and dampers, the base body and the links (planar) or
/// joints (spatial).
pub fn system(b: &mut TableBuilder, l: &Layout) {
    match l.planar() {
        true => planar_system(b, l.joints),
        false => spatial_system(b, l),
    }
}

fn planar_system(b: &mut TableBuilder, links: usize) {
    let base = &PLANAR_BASE;
    for i in 0..3 {
        let row = Row::new(indexed("K_b", i), base.stiffness_units[i], format!("Base spring stiffness, {} axis", base.axes[i]));
        b.parameter(row, NON_NEGATIVE, move |p| planar_get(p, |r| r.system.base_stiffness[i]), move |p, v| planar_set(p, |r| r.system.base_stiffness[i] = v));
    }
    for i in 0..3 {
        let row = Row::new(indexed("D_b", i), base.damping_units[i], format!("Base viscous damping, {} axis", base.axes[i]));
        b.parameter(row, NON_NEGATIVE, move |p| planar_get(p, |r| r.system.base_damping[i]), move |p, v| planar_set(p, |r| r.system.base_damping[i] = v));
    }
    b.parameter(Row::new("m_base", "kg", "Mass of the base body"), NON_NEGATIVE, |p| planar_get(p, |r| r.system.base.mass), |p, v| planar_set(p, |r| r.system.base.mass = v));
    b.parameter(Row::new("I_base", "kg.m2", "Moment of inertia of the base body about its centre of mass"), NON_NEGATIVE, |p| planar_get(p, |r| r.system.base.inertia), |p, v| planar_set(p, |r| r.system.base.inertia = v));
    b.parameter(Row::new("l_base", "m", "Length of the base body, from its spring-mounted root to joint 1"), NON_NEGATIVE, |p| planar_get(p, |r| r.system.base.length), |p, v| planar_set(p, |r| r.system.base.length = v));
    b.parameter(Row::new("lc_base", "m", "Distance from the base root to the base body's centre of mass"), NON_NEGATIVE, |p| planar_get(p, |r| r.system.base.com), |p, v| planar_set(p, |r| r.system.base.com = v));
    for i in 0..links {
        let n = i + 1;
        let last = if n == links { " (the last link: joint to tip)" } else { "" };
        b.parameter(Row::new(indexed("m_link", i), "kg", format!("Mass of link {n}")), NON_NEGATIVE, move |p| planar_get(p, |r| r.system.links[i].mass), move |p, v| planar_set(p, |r| r.system.links[i].mass = v));
        b.parameter(Row::new(indexed("I_link", i), "kg.m2", format!("Moment of inertia of link {n} about its centre of mass")), NON_NEGATIVE, move |p| planar_get(p, |r| r.system.links[i].inertia), move |p, v| planar_set(p, |r| r.system.links[i].inertia = v));
        b.parameter(Row::new(indexed("l_link", i), "m", format!("Length of link {n}, joint to joint{last}")), NON_NEGATIVE, move |p| planar_get(p, |r| r.system.links[i].length), move |p, v| planar_set(p, |r| r.system.links[i].length = v));
        b.parameter(Row::new(indexed("lc_link", i), "m", format!("Distance from joint {n} to the centre of mass of link {n}")), NON_NEGATIVE, move |p| planar_get(p, |r| r.system.links[i].com), move |p, v| planar_set(p, |r| r.system.links[i].com = v));
    }
}

/// The inertia's six entries as the spatial file orders them.
const INERTIA_ENTRIES: [&str; 6] = ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"];
const XYZ: [&str; 3] = ["x", "y", "z"];

/// Which body of the spatial system a row reaches.
#[derive(Clone, Copy)]
enum Body {
    Base,
    /// The body joint `j` (0-based) moves.
    Joint(usize),
}

type SpatialBody = crate::params::spatial::SpatialBodyParams;

impl Body {
    fn of(self, run: &SpatialRun) -> Option<&SpatialBody> {
        match self {
            Body::Base => Some(&run.system.base),
            Body::Joint(j) => run.system.joints.get(j)?.body.as_ref(),
        }
    }

    fn of_mut(self, run: &mut SpatialRun) -> Option<&mut SpatialBody> {
        match self {
            Body::Base => Some(&mut run.system.base),
            Body::Joint(j) => run.system.joints.get_mut(j)?.body.as_mut(),
        }
    }

    fn get(self, p: &FmuParams, f: impl Fn(&SpatialBody) -> f64) -> f64 {
        spatial_get(p, |r| self.of(r).map_or(f64::NAN, &f))
    }

    fn set(self, p: &mut FmuParams, f: impl FnOnce(&mut SpatialBody)) {
        spatial_set(p, |r| {
            if let Some(body) = self.of_mut(r) {
                f(body)
            }
        })
    }
}

/// A spatial body's rows under `prefix` (`base`, `joint[2].body`): mass, centre of mass and
/// inertia about it, in the body's frame.
fn spatial_body(b: &mut TableBuilder, prefix: &str, what: &str, body: Body) {
    b.parameter(Row::new(format!("{prefix}.mass"), "kg", format!("Mass of {what}")), NON_NEGATIVE, move |p| body.get(p, |b| b.mass), move |p, v| body.set(p, |b| b.mass = v));
    for k in 0..3 {
        let row = Row::new(format!("{prefix}.com[{}]", k + 1), "m", format!("Centre of mass of {what}, {} in its frame", XYZ[k]));
        b.parameter(row, ANY, move |p| body.get(p, |b| b.com[k]), move |p, v| body.set(p, |b| b.com[k] = v));
    }
    for k in 0..6 {
        let range = if matches!(k, 0 | 3 | 5) { NON_NEGATIVE } else { ANY };
        let row = Row::new(format!("{prefix}.inertia[{}]", k + 1), "kg.m2", format!("Inertia of {what} about its centre of mass, {} (body axes)", INERTIA_ENTRIES[k]));
        b.parameter(row, range, move |p| body.get(p, |b| b.inertia[k]), move |p, v| body.set(p, |b| b.inertia[k] = v));
    }
}

/// The base's full 6x6 matrices, where a file gives them.
#[derive(Clone, Copy)]
enum BaseMatrix {
    Stiffness,
    Damping,
}

impl BaseMatrix {
    fn of(self, run: &SpatialRun) -> Option<&[[f64; 6]; 6]> {
        match self {
            BaseMatrix::Stiffness => run.system.base_stiffness_matrix.as_ref(),
            BaseMatrix::Damping => run.system.base_damping_matrix.as_ref(),
        }
    }

    fn of_mut(self, run: &mut SpatialRun) -> Option<&mut [[f64; 6]; 6]> {
        match self {
            BaseMatrix::Stiffness => run.system.base_stiffness_matrix.as_mut(),
            BaseMatrix::Damping => run.system.base_damping_matrix.as_mut(),
        }
    }
}

fn spatial_system(b: &mut TableBuilder, l: &Layout) {
    let base = &SPATIAL_BASE;
    // Full matrices where the file gives them, else the diagonal (the file's own form).
    let (stiffness_matrix, damping_matrix) = match b.start_params().run {
        AnyRunParams::Spatial(ref run) => (run.system.base_stiffness_matrix.is_some(), run.system.base_damping_matrix.is_some()),
        AnyRunParams::Planar(_) => (false, false),
    };
    match stiffness_matrix {
        false => {
            for i in 0..6 {
                let row = Row::new(indexed("K_b", i), base.stiffness_units[i], format!("Base spring stiffness, {} axis (K_b diagonal)", base.axes[i]));
                b.parameter(row, NON_NEGATIVE, move |p| spatial_get(p, |r| r.system.base_stiffness[i]), move |p, v| spatial_set(p, |r| r.system.base_stiffness[i] = v));
            }
        }
        true => matrix_rows(b, "K_b", "Base spring stiffness K_b (symmetric positive semi-definite: set (i, j) and (j, i) alike; N/m, N or N.m/rad by block)", "", BaseMatrix::Stiffness),
    }
    match damping_matrix {
        false => {
            for i in 0..6 {
                let row = Row::new(indexed("D_b", i), base.damping_units[i], format!("Base viscous damping, {} axis (D_b diagonal)", base.axes[i]));
                b.parameter(row, NON_NEGATIVE, move |p| spatial_get(p, |r| r.system.base_damping[i]), move |p, v| spatial_set(p, |r| r.system.base_damping[i] = v));
            }
        }
        true => matrix_rows(b, "D_b", "Base viscous damping D_b (symmetric positive semi-definite: set (i, j) and (j, i) alike; N.s/m, N.s or N.m.s/rad by block)", "", BaseMatrix::Damping),
    }
    spatial_body(b, "base", "the base body (base frame Trans(x, y, z) Rx Ry Rz)", Body::Base);
    for j in 0..l.joints {
        let n = j + 1;
        for k in 0..3 {
            b.parameter(
                Row::new(format!("joint[{n}].xyz[{}]", k + 1), "m", format!("Joint {n}'s origin in its parent's frame, {} (URDF origin xyz)", XYZ[k])),
                ANY,
                move |p| spatial_get(p, |r| r.system.joints[j].xyz[k]),
                move |p, v| spatial_set(p, |r| r.system.joints[j].xyz[k] = v),
            );
        }
        for k in 0..3 {
            b.parameter(
                Row::new(format!("joint[{n}].rpy[{}]", k + 1), "rad", format!("Joint {n}'s frame rotation from its parent's, {} (URDF origin rpy)", ["roll", "pitch", "yaw"][k])),
                ANY,
                move |p| spatial_get(p, |r| r.system.joints[j].rpy[k]),
                move |p, v| spatial_set(p, |r| r.system.joints[j].rpy[k] = v),
            );
        }
        for k in 0..3 {
            b.parameter(
                Row::new(format!("joint[{n}].axis[{}]", k + 1), "1", format!("Joint {n}'s rotation axis in its frame, {} (normalised when the model is built)", XYZ[k])),
                ANY,
                move |p| spatial_get(p, |r| r.system.joints[j].axis[k]),
                move |p, v| spatial_set(p, |r| r.system.joints[j].axis[k] = v),
            );
        }
        let has_body = match b.start_params().run {
            AnyRunParams::Spatial(ref run) => run.system.joints.get(j).is_some_and(|joint| joint.body.is_some()),
            AnyRunParams::Planar(_) => false,
        };
        if has_body {
            spatial_body(b, &format!("joint[{n}].body"), &format!("the body joint {n} moves"), Body::Joint(j));
        }
    }
    for k in 0..3 {
        b.parameter(
            Row::new(indexed("tip_offset", k), "m", format!("The tip in the last joint's frame, {}", XYZ[k])),
            ANY,
            move |p| spatial_get(p, |r| r.system.tip_offset[k]),
            move |p, v| spatial_set(p, |r| r.system.tip_offset[k] = v),
        );
    }
}

/// A 6x6 matrix of the base as `name[i,j]` rows.
fn matrix_rows(b: &mut TableBuilder, name: &str, what: &str, unit: &'static str, matrix: BaseMatrix) {
    for i in 0..6 {
        for j in 0..6 {
            b.parameter(
                Row::new(format!("{name}[{},{}]", i + 1, j + 1), unit, format!("{what}, row {}, column {}", SPATIAL_BASE.axes[i], SPATIAL_BASE.axes[j])),
                ANY,
                move |p| spatial_get(p, |r| matrix.of(r).map_or(f64::NAN, |m| m[i][j])),
                move |p, v| {
                    spatial_set(p, |r| {
                        if let Some(m) = matrix.of_mut(r) {
                            m[i][j] = v
                        }
                    })
                },
            );
        }
    }
}

/// The initial arm angles (also the internal figure-eight's centre, through the tip there).
pub fn initial_arm(b: &mut TableBuilder, l: &Layout) {
    for i in 0..l.joints {
        let row = Row::new(indexed(Q_M_START, i), "rad", format!("Initial angle of joint {} relative to the previous body", i + 1));
        let (get, set) = either_field!(initial_arm_angles[i]);
        b.parameter(row, ANY, get, set);
    }
}

pub fn initial_base(b: &mut TableBuilder, l: &Layout) {
    for i in 0..l.base_coordinates() {
        let row = Row::new(indexed("q_b_start", i), l.base.position_units[i], format!("Initial base deflection from the mount, {} axis (mount axes)", l.base.axes[i]));
        let (get, set) = either_field!(initial_base_deflection[i]);
        b.parameter(row, ANY, get, set);
    }
}

/// The internal reference.
pub fn figure_eight(b: &mut TableBuilder, l: &Layout) {
    let (get, set) = either_field!(trajectory.amplitude_x);
    b.parameter(Row::new("A_x", "m", "Figure-eight half-width in x (internal reference)"), ANY, get, set);
    let (get, set) = either_field!(trajectory.amplitude_y);
    b.parameter(Row::new("A_y", "m", "Figure-eight half-height in y (internal reference)"), ANY, get, set);
    let (get, set) = either_field!(trajectory.period);
    b.parameter(Row::new("T_traj", "s", "Duration of the figure-eight's one cycle; the point is held afterwards"), NON_NEGATIVE, get, set);
    if !l.planar() {
        let (get, set) = either_field!(trajectory.tilt);
        b.parameter(Row::new("tilt", "rad", "Tilt of the figure-eight's plane about the x axis (0: the xy plane; a 3-row task only)"), ANY, get, set);
    }
}

pub fn step_size(b: &mut TableBuilder) {
    let (get, set) = either_field!(dt);
    b.parameter(Row::new("dt", "s", "Largest internal RK4 step; a communication step is split into steps of dt, the last one shorter"), NON_NEGATIVE, get, set);
}

/// The external reference's quantities: name prefix and unit.
const REFERENCE_QUANTITIES: [(&str, &str); 3] = [("", "m"), ("v", "m/s"), ("a", "m/s2")];

/// The external reference's input names and units, in table order: positions, velocities,
/// accelerations of each task row.
fn reference_input_names(l: &Layout) -> Vec<(String, &'static str)> {
    let mut names = Vec::new();
    for (prefix, unit) in REFERENCE_QUANTITIES {
        for axis in &l.task {
            names.push((format!("{prefix}{axis}_d"), unit));
        }
    }
    names
}

pub fn reference_inputs(b: &mut TableBuilder, l: &Layout) {
    let g = Group::Reference;
    let what = ["position", "velocity", "acceleration"];
    let rows = l.task.len();
    // The planar order interleaves the rows of each quantity: x_d, y_d, vx_d, vy_d, ax_d, ay_d.
    for (i, (name, unit)) in reference_input_names(l).into_iter().enumerate() {
        let (q, k) = (i / rows, i % rows);
        let row = Row::new(name, unit, format!("External reference: desired tip {} {}", l.task[k], what[q]));
        match q {
            0 => b.input(row, g, move |s| s.reference.position[k], move |s, v| s.reference.position[k] = v),
            1 => b.input(row, g, move |s| s.reference.velocity[k], move |s, v| s.reference.velocity[k] = v),
            _ => b.input(row, g, move |s| s.reference.acceleration[k], move |s, v| s.reference.acceleration[k] = v),
        }
    }
}

pub fn base_force_inputs(b: &mut TableBuilder, l: &Layout) {
    let g = Group::BaseForce;
    for i in 0..l.base_coordinates() {
        let description = match (l.planar(), i) {
            (true, 0) => "External force on the base root, x, world frame".to_string(),
            (true, 1) => "External force on the base root, y, world frame".to_string(),
            (true, _) => "External torque on the base about z".to_string(),
            (false, 0..=2) => format!("External force on the base root, {}, world frame", XYZ[i]),
            (false, _) => format!("External moment on the base about its {} joint's axis (a generalized force on q_b[{}]; the world {} axis at q_b = 0)", ["RX", "RY", "RZ"][i - 3], i + 1, XYZ[i - 3]),
        };
        b.input(Row::new(l.base.base_force[i], l.base.force_units[i], description), g, move |s| s.base_force[i], move |s, v| s.base_force[i] = v);
    }
}

/// The mount port's pose and velocity, inertial frame: the plant's and the closed loop's
/// inputs (the base springs' far end; the controller's measurement), where the velocity is
/// held over a step and the pose moves on with it (first-order hold), or the station's
/// outputs (states: no input feeds them through; at initialization the pose is
/// `q_station_start`, at rest).
pub fn mount(b: &mut TableBuilder, l: &Layout, causality: Causality) {
    let g = Group::Mount;
    for i in 0..l.base_coordinates() {
        let (pose_text, rate_text) = match l.planar() {
            true => {
                let what = ["x position", "y position", "rotation"][i];
                (
                    format!("Mount (the base springs' far end, a point of the station), {what}, inertial frame"),
                    format!("Mount velocity, {what} rate, inertial frame (an input's is held over a step, the pose moving on with it)"),
                )
            }
            false if i < 3 => (
                format!("Mount (the base springs' far end, a frame of the station), origin's {} position, inertial frame", XYZ[i]),
                format!("Mount origin's velocity, {}, inertial axes (an input's is held over a step, the pose moving on with it)", XYZ[i]),
            ),
            false => (
                format!("Mount orientation, angle {} of Rx(rx) Ry(ry) Rz(rz) as q_b's, inertial frame", l.base.axes[i]),
                format!("Mount angular velocity about the inertial {} axis (an input's is held over a step, the orientation turned on with it exactly)", XYZ[i - 3]),
            ),
        };
        let pose = Row::new(l.base.mount_pose[i], l.base.position_units[i], pose_text);
        b.signal(causality, pose, g, &[], InitialDependencies::On(vec![indexed(Q_STATION_START, i)]), move |s| s.mount.pose[i], move |s, v| s.mount.pose[i] = v);
        if causality == Causality::Output {
            b.depending_on_states(StateDependencies::On(mount_state_dependencies(l, i, false)));
        }
        let velocity = Row::new(l.base.mount_rate[i], l.base.rate_units[i], rate_text);
        b.signal(causality, velocity, g, &[], InitialDependencies::On(vec![]), move |s| s.mount.velocity[i], move |s, v| s.mount.velocity[i] = v);
        if causality == Causality::Output {
            b.depending_on_states(StateDependencies::On(mount_state_dependencies(l, i, true)));
        }
    }
}

/// The station's states the mount output `i` (its pose, or its velocity when `rate`) reads:
/// the planar module's coordinate `i` (or its rate); for the 6-DoF module the mount frame's
/// origin is the body's plus its offset turned by the angles, its angles the body's turned
/// by the mount's rotation, its velocity the body's plus `w x offset`, `w = R E(r) rdot`.
fn mount_state_dependencies(l: &Layout, i: usize, rate: bool) -> Vec<String> {
    let q = |k: usize| indexed(STATION_STATE, k);
    let qd = |k: usize| indexed(STATION_RATE, k);
    match (l.planar(), rate) {
        (true, false) => vec![q(i)],
        (true, true) => vec![qd(i)],
        (false, false) => (i < 3).then(|| q(i)).into_iter().chain((3..6).map(q)).collect(),
        (false, true) => (i < 3).then(|| qd(i)).into_iter().chain((3..6).map(q)).chain((3..6).map(qd)).collect(),
    }
}

const STATION_STATE: &str = "q_station";
const STATION_RATE: &str = "qd_station";

/// The station module's own coordinates and rates, its continuous states for Model
/// Exchange (outputs, each depending on itself): the planar module's `(x, y, theta)`, the
/// 6-DoF module's chain coordinates `(x, y, z, rx, ry, rz)`. At initialization the pose is
/// `q_station_start`, the rates zero.
pub fn station_states(b: &mut TableBuilder, l: &Layout) {
    let chain = if l.planar() { "" } else { " (PX PY PZ RX RY RZ chain coordinate)" };
    for i in 0..l.base_coordinates() {
        let row = Row::new(indexed(STATION_STATE, i), l.base.position_units[i], format!("Station module's pose, {} axis, inertial frame{chain}", l.base.axes[i]));
        b.output(row, &[], InitialDependencies::On(vec![indexed(Q_STATION_START, i)]), move |s| s.station.pose[i]);
        b.depending_on_states(StateDependencies::On(vec![indexed(STATION_STATE, i)]));
    }
    for i in 0..l.base_coordinates() {
        let row = Row::new(indexed(STATION_RATE, i), l.base.rate_units[i], format!("Station module's rate of q_station[{}], {} axis", i + 1, l.base.axes[i]));
        b.output(row, &[], InitialDependencies::On(vec![]), move |s| s.station.velocity[i]);
        b.depending_on_states(StateDependencies::On(vec![indexed(STATION_RATE, i)]));
    }
}

/// The station's state derivatives for Model Exchange, in the order of its states:
/// `der(q_station) = qd_station`, each on its own rate; `der(qd_station)` its dynamics under
/// the mount force the master sets: the planar module's axes are uncoupled (coordinate `i`,
/// its rate and the force's entry `i`), the 6-DoF module's Newton-Euler map couples every
/// state and every entry of the wrench. At initialization the rates start at rest; the
/// accelerations depend on every known but the step size.
pub fn station_derivatives(b: &mut TableBuilder, l: &Layout) {
    let n = l.base_coordinates();
    for i in 0..n {
        let row = Row::new(format!("der({})", indexed(STATION_STATE, i)), l.base.rate_units[i], format!("Derivative of q_station[{}]: the station module's rate, {} axis", i + 1, l.base.axes[i]));
        b.state_derivative(row, &indexed(STATION_STATE, i), &[], StateDependencies::On(vec![indexed(STATION_RATE, i)]), InitialDependencies::On(vec![]), move |s| s.station_derivative.pose[i]);
    }
    let acceleration_units: &[&str] = if l.planar() { &["m/s2", "m/s2", "rad/s2"] } else { &["m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2"] };
    for i in 0..n {
        let row = Row::new(format!("der({})", indexed(STATION_RATE, i)), acceleration_units[i], format!("Derivative of qd_station[{}]: the station module's acceleration, {} axis", i + 1, l.base.axes[i]));
        let states = match l.planar() {
            true => StateDependencies::On(vec![indexed(STATION_STATE, i), indexed(STATION_RATE, i)]),
            false => StateDependencies::All,
        };
        b.state_derivative(row, &indexed(STATION_RATE, i), &[Group::MountForce], states, InitialDependencies::AllExcept(vec!["dt".to_string()]), move |s| s.station_derivative.velocity[i]);
        if l.planar() {
            b.only_on_inputs(vec![l.base.mount_force[i].to_string()]);
        }
    }
}

/// What the springs and dampers put on the mount: the port's outputs (fed through from the
/// input groups `depends_on`), or the station's input (held over a step).
pub fn mount_force(b: &mut TableBuilder, l: &Layout, causality: Causality, depends_on: &[Group]) {
    for i in 0..l.base_coordinates() {
        let description = match (l.planar(), i) {
            (true, _) => format!("What the base springs and dampers put on the mount, {} axis, inertial frame (the moment includes the twist of off-axis translational springs)", l.base.axes[i]),
            (false, 0..=2) => format!("Force the base springs and dampers put on the mount, {}, inertial axes", XYZ[i]),
            (false, _) => format!("Moment the base springs and dampers put on the mount about its origin, {}, inertial axes", XYZ[i - 3]),
        };
        let row = Row::new(l.base.mount_force[i], l.base.force_units[i], description);
        b.signal(causality, row, Group::MountForce, depends_on, InitialDependencies::All, move |s| s.mount_force[i], move |s, v| s.mount_force[i] = v);
    }
}

/// A planar station's parameter (a planar station's rows are only ever built over one).
fn planar_station_get(p: &FmuParams, get: impl Fn(&crate::params::StationParams) -> f64) -> f64 {
    match &p.station {
        AnyStationParams::Planar(s) => get(s),
        AnyStationParams::Spatial(_) => f64::NAN,
    }
}

fn planar_station_set(p: &mut FmuParams, set: impl FnOnce(&mut crate::params::StationParams)) {
    if let AnyStationParams::Planar(s) = &mut p.station {
        set(s)
    }
}

fn spatial_station_get(p: &FmuParams, get: impl Fn(&crate::params::SpatialStationParams) -> f64) -> f64 {
    match &p.station {
        AnyStationParams::Spatial(s) => get(s),
        AnyStationParams::Planar(_) => f64::NAN,
    }
}

fn spatial_station_set(p: &mut FmuParams, set: impl FnOnce(&mut crate::params::SpatialStationParams)) {
    if let AnyStationParams::Spatial(s) = &mut p.station {
        set(s)
    }
}

/// The station module: inertia, springs and dampers to the inertial frame, initial pose
/// (and for the spatial module, where on it the mount is).
pub fn station(b: &mut TableBuilder, l: &Layout) {
    match l.planar() {
        true => planar_station(b),
        false => spatial_station(b),
    }
}

fn planar_station(b: &mut TableBuilder) {
    const INERTIA_UNITS: [&str; 3] = ["kg", "kg", "kg.m2"];
    const INERTIA_WHAT: [&str; 3] = ["its mass", "its mass", "its moment of inertia about z"];
    let base = &PLANAR_BASE;
    for i in 0..3 {
        let row = Row::new(indexed("M_station", i), INERTIA_UNITS[i], format!("Station module's inertia on the {} axis: {}", base.axes[i], INERTIA_WHAT[i]));
        b.parameter(row, NON_NEGATIVE, move |p| planar_station_get(p, |s| s.inertia[i]), move |p, v| planar_station_set(p, |s| s.inertia[i] = v));
    }
    for i in 0..3 {
        let row = Row::new(indexed("K_station", i), base.stiffness_units[i], format!("Stiffness of the station module's springs to the inertial frame, {} axis", base.axes[i]));
        b.parameter(row, NON_NEGATIVE, move |p| planar_station_get(p, |s| s.stiffness[i]), move |p, v| planar_station_set(p, |s| s.stiffness[i] = v));
    }
    for i in 0..3 {
        let row = Row::new(indexed("D_station", i), base.damping_units[i], format!("Viscous damping of the station module to the inertial frame, {} axis", base.axes[i]));
        b.parameter(row, NON_NEGATIVE, move |p| planar_station_get(p, |s| s.damping[i]), move |p, v| planar_station_set(p, |s| s.damping[i] = v));
    }
    for i in 0..3 {
        let row = Row::new(indexed(Q_STATION_START, i), base.position_units[i], format!("Initial pose of the station module (the mount), {} axis, inertial frame; it starts at rest", base.axes[i]));
        b.parameter(row, ANY, move |p| planar_station_get(p, |s| s.initial_pose[i]), move |p, v| planar_station_set(p, |s| s.initial_pose[i] = v));
    }
}

/// The 6-DoF module: a rigid body on springs on its chain coordinates `s = (x, y, z, rx, ry, rz)`.
fn spatial_station(b: &mut TableBuilder) {
    let base = &SPATIAL_BASE;
    b.parameter(Row::new("station.mass", "kg", "Mass of the station module"), NON_NEGATIVE, |p| spatial_station_get(p, |s| s.mass), |p, v| spatial_station_set(p, |s| s.mass = v));
    for k in 0..3 {
        let row = Row::new(format!("station.com[{}]", k + 1), "m", format!("Centre of mass of the station module, {} in its body frame", XYZ[k]));
        b.parameter(row, ANY, move |p| spatial_station_get(p, |s| s.com[k]), move |p, v| spatial_station_set(p, |s| s.com[k] = v));
    }
    for k in 0..6 {
        let range = if matches!(k, 0 | 3 | 5) { NON_NEGATIVE } else { ANY };
        let row = Row::new(format!("station.inertia[{}]", k + 1), "kg.m2", format!("Inertia of the station module about its centre of mass, {} (body axes)", INERTIA_ENTRIES[k]));
        b.parameter(row, range, move |p| spatial_station_get(p, |s| s.inertia[k]), move |p, v| spatial_station_set(p, |s| s.inertia[k] = v));
    }
    for i in 0..6 {
        let row = Row::new(indexed("K_station", i), base.stiffness_units[i], format!("Stiffness of the station module's springs to the inertial frame on its chain coordinate {} (Trans(x, y, z) Rx Ry Rz)", base.axes[i]));
        b.parameter(row, NON_NEGATIVE, move |p| spatial_station_get(p, |s| s.stiffness[i]), move |p, v| spatial_station_set(p, |s| s.stiffness[i] = v));
    }
    for i in 0..6 {
        let row = Row::new(indexed("D_station", i), base.damping_units[i], format!("Viscous damping of the station module to the inertial frame on the rate of its chain coordinate {}", base.axes[i]));
        b.parameter(row, NON_NEGATIVE, move |p| spatial_station_get(p, |s| s.damping[i]), move |p, v| spatial_station_set(p, |s| s.damping[i] = v));
    }
    for k in 0..3 {
        let row = Row::new(format!("station.mount_at.xyz[{}]", k + 1), "m", format!("The mount frame's origin in the station module's body frame, {}", XYZ[k]));
        b.parameter(row, ANY, move |p| spatial_station_get(p, |s| s.mount_at.xyz[k]), move |p, v| spatial_station_set(p, |s| s.mount_at.xyz[k] = v));
    }
    for k in 0..3 {
        let row = Row::new(format!("station.mount_at.rpy[{}]", k + 1), "rad", format!("The mount frame's rotation from the station module's body frame, {} (URDF origin rpy)", ["roll", "pitch", "yaw"][k]));
        b.parameter(row, ANY, move |p| spatial_station_get(p, |s| s.mount_at.rpy[k]), move |p, v| spatial_station_set(p, |s| s.mount_at.rpy[k] = v));
    }
    for i in 0..6 {
        let row = Row::new(indexed(Q_STATION_START, i), base.position_units[i], format!("Initial chain coordinate {} of the station module, inertial frame; it starts at rest", base.axes[i]));
        b.parameter(row, ANY, move |p| spatial_station_get(p, |s| s.initial_pose[i]), move |p, v| spatial_station_set(p, |s| s.initial_pose[i] = v));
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
pub fn state(b: &mut TableBuilder, l: &Layout, causality: Causality) {
    let g = Group::MeasuredState;
    let on = |names: Vec<String>| InitialDependencies::On(names);
    let chain = if l.planar() { "" } else { " (PX PY PZ RX RY RZ chain coordinate)" };
    // As outputs they are the continuous states themselves (Model Exchange): each depends on itself.
    let own = |b: &mut TableBuilder, name: String| {
        if causality == Causality::Output {
            b.depending_on_states(StateDependencies::On(vec![name]));
        }
    };
    for i in 0..l.base_coordinates() {
        let row = Row::new(indexed("q_b", i), l.base.position_units[i], format!("Base root pose, {} axis, inertial frame (the deflection on the fixed mount){chain}", l.base.axes[i]));
        b.signal(causality, row, g, &[], InitialDependencies::All, move |s| s.state.q_b[i], move |s, v| s.state.q_b[i] = v);
        own(b, indexed("q_b", i));
    }
    for i in 0..l.joints {
        let row = Row::new(indexed("q_m", i), "rad", format!("Angle of joint {}", i + 1));
        b.signal(causality, row, g, &[], on(vec![indexed(Q_M_START, i)]), move |s| s.state.q_m[i], move |s, v| s.state.q_m[i] = v);
        own(b, indexed("q_m", i));
    }
    for i in 0..l.base_coordinates() {
        let row = Row::new(indexed("qd_b", i), l.base.rate_units[i], format!("Base root velocity, {} axis, inertial frame{chain}", l.base.axes[i]));
        b.signal(causality, row, g, &[], on(vec![]), move |s| s.state.qd_b[i], move |s, v| s.state.qd_b[i] = v);
        own(b, indexed("qd_b", i));
    }
    for i in 0..l.joints {
        let row = Row::new(indexed("qd_m", i), "rad/s", format!("Rate of joint {}", i + 1));
        b.signal(causality, row, g, &[], on(vec![]), move |s| s.state.qd_m[i], move |s, v| s.state.qd_m[i] = v);
        own(b, indexed("qd_m", i));
    }
}

/// The names of the position states `q_b, q_m`.
fn position_states(l: &Layout) -> Vec<String> {
    (0..l.base_coordinates()).map(|i| indexed("q_b", i)).chain((0..l.joints).map(|i| indexed("q_m", i))).collect()
}

/// The plant's state derivatives for Model Exchange, `der(q_b[i]) .. der(qd_m[j])` in the
/// order of the states (which is the order of `fmi2GetContinuousStates`): `der(q) = qd`
/// depends on its rate alone; `der(qd) = qdd`, the forward dynamics, on every state and on
/// the torque, the base force and the mount (springs and dampers act on the deflection and
/// its rate; the inverse mass matrix couples every coordinate). At initialization the
/// rates start at rest (no dependency), the accelerations depend on every known but the
/// step size and the divergence bounds, which do not reach them.
pub fn state_derivatives(b: &mut TableBuilder, l: &Layout) {
    let unreached = || InitialDependencies::AllExcept(["dt", "max_base_translation", "max_base_rotation"].map(String::from).to_vec());
    state_derivatives_on(b, l, &[Group::Torque, Group::BaseForce, Group::Mount], unreached);
}

/// The closed loop's state derivatives: as the plant's, the torque being the controller's
/// discrete state, recomputed at each time event from the state, the reference and the
/// mount (so `der(qd)` depends on the reference through the event); at initialization on
/// every known (the initial torque reads the law, its gains, the reference and the step).
pub fn closed_loop_state_derivatives(b: &mut TableBuilder, l: &Layout) {
    state_derivatives_on(b, l, &[Group::Reference, Group::BaseForce, Group::Mount], || InitialDependencies::All);
}

fn state_derivatives_on(b: &mut TableBuilder, l: &Layout, inputs: &[Group], unreached: impl Fn() -> InitialDependencies) {
    for i in 0..l.base_coordinates() {
        let row = Row::new(format!("der({})", indexed("q_b", i)), l.base.rate_units[i], format!("Derivative of q_b[{}]: the base root's velocity, {} axis", i + 1, l.base.axes[i]));
        b.state_derivative(row, &indexed("q_b", i), &[], StateDependencies::On(vec![indexed("qd_b", i)]), InitialDependencies::On(vec![]), move |s| s.derivative.q_b[i]);
    }
    for i in 0..l.joints {
        let row = Row::new(format!("der({})", indexed("q_m", i)), "rad/s", format!("Derivative of q_m[{}]: the rate of joint {}", i + 1, i + 1));
        b.state_derivative(row, &indexed("q_m", i), &[], StateDependencies::On(vec![indexed("qd_m", i)]), InitialDependencies::On(vec![]), move |s| s.derivative.q_m[i]);
    }
    let acceleration_units: &[&str] = if l.planar() { &["m/s2", "m/s2", "rad/s2"] } else { &["m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2"] };
    for i in 0..l.base_coordinates() {
        let row = Row::new(format!("der({})", indexed("qd_b", i)), acceleration_units[i], format!("Derivative of qd_b[{}]: the base root's acceleration, {} axis (forward dynamics)", i + 1, l.base.axes[i]));
        b.state_derivative(row, &indexed("qd_b", i), inputs, StateDependencies::All, unreached(), move |s| s.derivative.qd_b[i]);
    }
    for i in 0..l.joints {
        let row = Row::new(format!("der({})", indexed("qd_m", i)), "rad/s2", format!("Derivative of qd_m[{}]: the acceleration of joint {} (forward dynamics)", i + 1, i + 1));
        b.state_derivative(row, &indexed("qd_m", i), inputs, StateDependencies::All, unreached(), move |s| s.derivative.qd_m[i]);
    }
}

pub fn tip(b: &mut TableBuilder, l: &Layout) {
    for (k, axis) in l.task.iter().enumerate() {
        b.output(Row::new(format!("{axis}_E"), "m", format!("End-effector (tip) {axis} position, inertial frame")), &[], InitialDependencies::All, move |s| s.tip[k]);
        b.depending_on_states(StateDependencies::On(position_states(l)));
    }
}

/// The reference in use and the tracking error, fed through from the external reference `depends_on`.
pub fn tracking(b: &mut TableBuilder, l: &Layout, depends_on: &[Group]) {
    for (k, axis) in l.task.iter().enumerate() {
        let row = Row::new(format!("{axis}_ref"), "m", format!("Reference tip {axis} position in use, mount frame (internal figure-eight or {axis}_d)"));
        b.output(row, depends_on, InitialDependencies::All, move |s| s.reference_position[k]);
        b.depending_on_states(StateDependencies::On(vec![]));
    }
    b.output(Row::new("tracking_error", "m", "Tracking error norm |x - x_d| (the reference carried with the mount)"), depends_on, InitialDependencies::All, |s| s.tracking_error);
    b.depending_on_states(StateDependencies::On(position_states(l)));
}

pub fn reaction(b: &mut TableBuilder, l: &Layout, depends_on: &[Group]) {
    for i in 0..l.base_coordinates() {
        let row = Row::new(indexed("F_ext", i), l.base.force_units[i], format!("Reaction of the arm on the base, F_ext = H_bm qdd_m + C_b (eq 7), {} axis", l.base.axes[i]));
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
pub fn torque(b: &mut TableBuilder, l: &Layout, causality: Causality, depends_on: &[Group]) {
    for i in 0..l.joints {
        let row = Row::new(indexed("tau", i), "N.m", format!("Torque of joint {} commanded by the controller", i + 1));
        b.signal(causality, row, Group::Torque, depends_on, InitialDependencies::All, move |s| s.tau[i], move |s, v| s.tau[i] = v);
    }
}

pub fn redundancy_health(b: &mut TableBuilder, l: &Layout) {
    b.output(
        Row::new("redundancy_health", "", "Health of the redundancy resolution: smallest kept singular value of H_bm S over ||H_bm||_F (dimensionless); the reaction laws stop below 5e-3"),
        &[],
        InitialDependencies::All,
        |s| s.redundancy_health,
    );
    // H_bm and the null-space basis S are functions of the positions.
    b.depending_on_states(StateDependencies::On(position_states(l)));
}

/// The closed loop's figures of merit over its internal steps since the start, the start
/// included: what `fbrms simulate` reports (in SI units), so that a sweep needs only the
/// FMU. The latest state's entry feels an input changed at the communication point as the
/// output it summarises does: the tracking error and the torque the reference
/// (`tracking_depends_on`), the base's deflection the mount (`deflection_depends_on`).
pub fn run_metrics(b: &mut TableBuilder, l: &Layout, tracking_depends_on: &[Group], deflection_depends_on: &[Group]) {
    use metric_outputs::*;
    let all = || InitialDependencies::All;
    let (translation, rotation) = match l.planar() {
        true => ("|(x_b, y_b)|", "|theta_b|"),
        false => ("|(x, y, z)|", "|(rx, ry, rz)|"),
    };
    // Model Exchange: each figure takes its latest sample at a time event, from the
    // tracking error (the positions), the deflection (the base's pose) or the torque (all).
    let base_pose = || StateDependencies::On((0..l.base_coordinates()).map(|i| indexed("q_b", i)).collect());
    b.output(Row::new(RMS_TRACKING_ERROR, "m", "RMS of the tracking error |x - x_d| over the internal steps since the start"), tracking_depends_on, all(), |s| s.run_metrics.rms_error);
    b.depending_on_states(StateDependencies::On(position_states(l)));
    b.output(Row::new(MAX_TRACKING_ERROR, "m", "Largest tracking error |x - x_d| since the start"), tracking_depends_on, all(), |s| s.run_metrics.max_error);
    b.depending_on_states(StateDependencies::On(position_states(l)));
    b.output(Row::new(PEAK_BASE_TRANSLATION, "m", format!("Largest base translation {translation} from the mount since the start")), deflection_depends_on, all(), |s| s.run_metrics.peak_base_translation);
    b.depending_on_states(base_pose());
    b.output(Row::new(PEAK_BASE_ROTATION, "rad", format!("Largest base rotation {rotation} from the mount since the start")), deflection_depends_on, all(), |s| s.run_metrics.peak_base_rotation);
    b.depending_on_states(base_pose());
    for i in 0..l.joints {
        let row = Row::new(indexed(PEAK_TAU, i), "N.m", format!("Largest |torque| of joint {} since the start", i + 1));
        b.output(row, tracking_depends_on, all(), move |s| s.run_metrics.peak_tau[i]);
    }
}
