//! The planar system: a serial chain `P(x) P(y) R(th_b) [base] R(q1) [link 1] ... R(qN) [link N]`
//! whose base root is held to the ground (or a mount) by springs; the task is the 2-D tip
//! position. `Model<NM>` implements [`Multibody<3, 2, NM>`](super::Multibody).
//!
//! The algorithms are plain functions over `(model, data, q, qd)` (the trait's methods call
//! them), written for the plane: every body turns with its absolute angle, so the mass
//! matrix and the velocity terms come from the centres of mass' Jacobians in closed form.

pub mod mount;
pub mod tangent;

use nalgebra::{Matrix2x3, Matrix3, SMatrix, SVector, Vector2, Vector3};

use super::{BaseAxis, Multibody, TermsTangent, Workspace};
use crate::error::{Error, Result};
use crate::params::{BodyParams, SystemParams};

pub use mount::Mount;
// The generic algorithms, for the planar model's users in one place.
pub use super::{accelerations_from_terms, base_energy, forward_dynamics, kinetic_energy, solve_mass_matrix, total_energy};

/// Base degrees of freedom `N_b`.
pub const N_B: usize = 3;
/// Task dimension `N_t` (tip position in the plane).
pub const N_T: usize = 2;

/// Generalized coordinates of the planar system: base `(x_b, y_b, th_b)`, then the arm.
pub type Coordinates<const NM: usize> = super::Coordinates<N_B, NM>;
/// Position and velocity of the planar system.
pub type State<const NM: usize> = super::State<N_B, NM>;
/// The planar model's workspace.
pub type Data<const NM: usize> = super::Data<Kinematics<NM>, N_B, N_T, NM>;
/// The planar mass matrix factored for several solves (nalgebra's Cholesky factors).
pub type MassMatrixFactor<const NM: usize> = super::CholeskyFactor<N_B, NM>;

/// Constant parameters of one rigid body, checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    pub mass: f64,
    pub inertia: f64,
    pub length: f64,
    pub com: f64,
}

impl From<&BodyParams> for Body {
    fn from(p: &BodyParams) -> Self {
        Body { mass: p.mass, inertia: p.inertia, length: p.length, com: p.com }
    }
}

/// The constant description of the planar system. Build it with [`Model::new`], which validates.
///
/// ```
/// use fbrms::multibody::planar::{compute_kinematics, Data, Model, State};
/// use fbrms::SystemParams;
/// use nalgebra::{Vector2, Vector3};
/// let model: Model<3> = Model::new(&SystemParams::default()).unwrap();
/// let mut data = Data::new();
/// let state = State::at_rest(Vector3::zeros(), fbrms::sim::scenario::initial_arm_angles());
/// compute_kinematics(&model, &mut data, &state.q);
/// let start = Vector2::new(5.5527, -0.3048);
/// assert!((data.tip - start).norm() < 1e-3);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Model<const NM: usize> {
    pub base: Body,
    pub links: [Body; NM],
    /// `K_b` diagonal.
    pub stiffness: Vector3<f64>,
    /// `D_b` diagonal.
    pub damping: Vector3<f64>,
    /// Longest distance from joint 1 to the tip (all links aligned), m.
    pub arm_reach: f64,
    /// Shortest distance from joint 1 to the tip the arm can fold to, m.
    pub arm_inner_reach: f64,
}

impl<const NM: usize> Model<NM> {
    /// Validates the parameters and checks that they describe an arm of `NM` links.
    pub fn new(params: &SystemParams) -> Result<Self> {
        params.validate()?;
        if params.links.len() != NM {
            return Err(Error::WrongSize { name: "links".into(), expected: NM, got: params.links.len() });
        }
        let links: [Body; NM] = std::array::from_fn(|i| Body::from(&params.links[i]));
        let arm_reach: f64 = links.iter().map(|l| l.length).sum();
        let longest = links.iter().map(|l| l.length).fold(0.0, f64::max);
        let arm_inner_reach = (2.0 * longest - arm_reach).max(0.0);
        let model = Model {
            base: Body::from(&params.base),
            links,
            stiffness: Vector3::from(params.base_stiffness),
            damping: Vector3::from(params.base_damping),
            arm_reach,
            arm_inner_reach,
        };
        if !(model.arm_reach.is_finite() && model.arm_reach > 0.0) {
            return Err(Error::NonFinite { name: "arm reach (sum of the link lengths)".into() });
        }
        super::check_usable(&model, "masses, inertias or lengths")?;
        Ok(model)
    }

    pub fn stiffness_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&self.stiffness)
    }

    pub fn damping_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&self.damping)
    }

    /// The parameters this model was built from.
    pub fn params(&self) -> SystemParams {
        let body = |b: &Body| BodyParams { mass: b.mass, inertia: b.inertia, length: b.length, com: b.com };
        SystemParams {
            base: body(&self.base),
            links: self.links.iter().map(body).collect(),
            base_stiffness: self.stiffness.into(),
            base_damping: self.damping.into(),
        }
    }

    /// Spring and damper load on the base, `K_b d + D_b d'` with `d` the deflection from
    /// the mount in the mount's axes, turned into the inertial frame: the generalized force
    /// the springs exert on the base is its negative. For the fixed mount this is
    /// `K_b q_b + D_b qd_b`, the paper's ground.
    #[inline]
    pub fn base_spring_force(&self, state: &State<NM>, mount: &Mount) -> Vector3<f64> {
        let (d, d_rate) = mount.deflection(state);
        mount.to_inertial(&(self.stiffness.component_mul(&d) + self.damping.component_mul(&d_rate)))
    }

    /// The exact tangent of [`Model::base_spring_force`], `R (K R^T e + D R^T r)` with
    /// `e = q_b - pose`, `r = qd_b - velocity` and `R` the mount's rotation (xy block), along
    /// `(dq_b, dqd_b)` and the mount's `(dpose, dvelocity)`: `dR = R S dtheta_m`,
    /// `S = [[0, -1], [1, 0]]` on the xy block.
    pub fn base_spring_force_tangent(&self, state: &State<NM>, mount: &Mount, dq_b: &Vector3<f64>, dqd_b: &Vector3<f64>, dmount: &Mount) -> Vector3<f64> {
        let (e, r) = (state.q.base - mount.pose, state.qd.base - mount.velocity);
        let (s, c) = mount.pose.z.sin_cos();
        let turn = |v: &Vector3<f64>| Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z);
        let back = |v: &Vector3<f64>| Vector3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z);
        let spin = |v: &Vector3<f64>| Vector3::new(-v.y, v.x, 0.0);
        let load = |e: &Vector3<f64>, r: &Vector3<f64>| self.stiffness.component_mul(&back(e)) + self.damping.component_mul(&back(r));
        let direct = turn(&load(&(dq_b - dmount.pose), &(dqd_b - dmount.velocity)));
        // d(R^T v) = -S R^T v dtheta, d(R w) = R S w dtheta (S commutes with the xy rotation).
        let turned = turn(&spin(&load(&e, &r))) - turn(&(self.stiffness.component_mul(&spin(&back(&e))) + self.damping.component_mul(&spin(&back(&r)))));
        direct + turned * dmount.pose.z
    }

    /// Spring energy `1/2 d^T K_b d` of the deflection `d` from the mount.
    #[inline]
    pub fn spring_energy(&self, state: &State<NM>, mount: &Mount) -> f64 {
        let (d, _) = mount.deflection(state);
        0.5 * d.dot(&self.stiffness.component_mul(&d))
    }

    /// What the springs and dampers put on the mount, `(F_x, F_y, M_z)` in the inertial
    /// frame: the opposite of their force on the base, and a moment. Besides the torsional
    /// spring's `k_th d_th + d_th d_th'`, the translational springs turn with the mount, so a
    /// deflection off their axes twists it: `-dV/dtheta_mount = -(k_x - k_y) d_x d_y`
    /// (the dampers' frame is taken to turn without such a moment).
    pub fn mount_reaction(&self, state: &State<NM>, mount: &Mount) -> Vector3<f64> {
        let (d, _) = mount.deflection(state);
        let load = self.base_spring_force(state, mount);
        let twist = -(self.stiffness.x - self.stiffness.y) * d.x * d.y;
        Vector3::new(load.x, load.y, load.z + twist)
    }
}

/// A diagonal matrix of the springs' frame (such as `K_b`) in the inertial axes, `R D R^T`
/// with `R` the mount's rotation: the springs' stiffness as the base's inertial coordinates feel it.
fn inertial_axes(mount: &Mount, diagonal: &Vector3<f64>) -> Matrix3<f64> {
    let column = |c: usize| mount.to_inertial(&diagonal.component_mul(&mount.to_mount_axes(&Vector3::ith(c, 1.0))));
    Matrix3::from_columns(&[column(0), column(1), column(2)])
}

impl<const NM: usize> Multibody<N_B, N_T, NM> for Model<NM> {
    type Kinematics = Kinematics<NM>;
    type Mount = Mount;
    type Params = SystemParams;
    type TangentCache = tangent::BodyJacobians<NM>;
    type MassFactor = super::CholeskyFactor<N_B, NM>;

    fn from_params(params: &SystemParams) -> Result<Self> {
        Model::new(params)
    }

    fn params(&self) -> SystemParams {
        Model::params(self)
    }

    fn base_axes() -> [BaseAxis; N_B] {
        // The reaction's columns keep the names the planar CSV always had (a moment about z).
        [
            BaseAxis { name: "x", rotation: false, reaction: "F_ext_x_N" },
            BaseAxis { name: "y", rotation: false, reaction: "F_ext_y_N" },
            BaseAxis { name: "th", rotation: true, reaction: "F_ext_z_Nm" },
        ]
    }

    fn task_axes(&self) -> [&'static str; N_T] {
        ["x", "y"]
    }

    fn task_rows(&self) -> [usize; N_T] {
        [0, 1]
    }

    #[inline]
    fn compute_kinematics(&self, data: &mut Data<NM>, q: &Coordinates<NM>) {
        compute_kinematics(self, data, q)
    }

    #[inline]
    fn compute_mass_matrix(&self, data: &mut Data<NM>) {
        compute_mass_matrix(self, data)
    }

    #[inline]
    fn compute_velocity_terms(&self, data: &mut Data<NM>, qd: &Coordinates<NM>) {
        compute_velocity_terms(self, data, qd)
    }

    #[inline]
    fn compute_task_terms(&self, data: &mut Data<NM>, qd: &Coordinates<NM>) {
        compute_task_terms(self, data, qd)
    }

    fn tangent_cache(&self, data: &Data<NM>) -> tangent::BodyJacobians<NM> {
        tangent::BodyJacobians::new(data)
    }

    fn terms_tangent(&self, data: &Data<NM>, cache: &tangent::BodyJacobians<NM>, qd: &Coordinates<NM>, dq: &Coordinates<NM>, dqd: &Coordinates<NM>) -> TermsTangent<N_B, N_T, NM> {
        tangent::terms_tangent(self, data, cache, qd, dq, dqd)
    }

    fn stiffness_matrix(&self) -> Matrix3<f64> {
        Model::stiffness_matrix(self)
    }

    fn damping_matrix(&self) -> Matrix3<f64> {
        Model::damping_matrix(self)
    }

    fn stiffness_is_positive_definite(&self) -> bool {
        self.stiffness.iter().all(|k| *k > 0.0)
    }

    fn springs_in_inertial_axes(&self, _state: &State<NM>, mount: &Mount) -> (Matrix3<f64>, Matrix3<f64>) {
        (inertial_axes(mount, &self.stiffness), inertial_axes(mount, &self.damping))
    }

    #[inline]
    fn base_spring_force(&self, state: &State<NM>, mount: &Mount) -> Vector3<f64> {
        Model::base_spring_force(self, state, mount)
    }

    fn base_spring_force_tangent(&self, state: &State<NM>, mount: &Mount, dq_b: &Vector3<f64>, dqd_b: &Vector3<f64>, dmount: &Mount) -> Vector3<f64> {
        Model::base_spring_force_tangent(self, state, mount, dq_b, dqd_b, dmount)
    }

    #[inline]
    fn spring_energy(&self, state: &State<NM>, mount: &Mount) -> f64 {
        Model::spring_energy(self, state, mount)
    }

    fn mount_reaction(&self, state: &State<NM>, mount: &Mount) -> Vector3<f64> {
        Model::mount_reaction(self, state, mount)
    }

    #[inline]
    fn deflection_size(deflection: &Vector3<f64>) -> (f64, f64) {
        (deflection.xy().norm(), deflection.z.abs())
    }

    fn workspace(&self) -> Workspace<N_T> {
        Workspace { shoulder: Vector2::new(self.base.length, 0.0), reach: self.arm_reach, inner_reach: self.arm_inner_reach }
    }
}

/// The planar chain's kinematic buffers, filled by [`compute_kinematics`].
#[derive(Debug, Clone)]
pub struct Kinematics<const NM: usize> {
    /// Base root position `(x_b, y_b)`.
    pub root: Vector2<f64>,
    /// Unit axis of the base body.
    pub base_axis: Vector2<f64>,
    /// Unit axis of each link.
    pub link_axis: [Vector2<f64>; NM],
    /// Position of joint `k` (the proximal joint of link `k`).
    pub joint: [Vector2<f64>; NM],
    pub base_com: Vector2<f64>,
    pub link_com: [Vector2<f64>; NM],
}

impl<const NM: usize> Default for Kinematics<NM> {
    fn default() -> Self {
        Kinematics { root: Vector2::zeros(), base_axis: Vector2::x(), link_axis: [Vector2::x(); NM], joint: [Vector2::zeros(); NM], base_com: Vector2::zeros(), link_com: [Vector2::zeros(); NM] }
    }
}

/// The in-plane perpendicular `z x v`: the velocity of a point at `v` from a joint turning at 1 rad/s.
#[inline]
pub(crate) fn perp(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

#[inline]
fn axis(angle: f64) -> Vector2<f64> {
    let (s, c) = angle.sin_cos();
    Vector2::new(c, s)
}

/// Positions and body axes at configuration `q`. Fills `root`, the axes, `joint`, the
/// centres of mass and `tip`.
pub fn compute_kinematics<const NM: usize>(model: &Model<NM>, data: &mut Data<NM>, q: &Coordinates<NM>) {
    data.kinematics.root = Vector2::new(q.base.x, q.base.y);
    let mut angle = q.base.z;
    data.kinematics.base_axis = axis(angle);
    data.kinematics.base_com = data.kinematics.root + data.kinematics.base_axis * model.base.com;
    let mut joint = data.kinematics.root + data.kinematics.base_axis * model.base.length;
    for k in 0..NM {
        angle += q.arm[k];
        let a = axis(angle);
        data.kinematics.link_axis[k] = a;
        data.kinematics.joint[k] = joint;
        data.kinematics.link_com[k] = joint + a * model.links[k].com;
        joint += a * model.links[k].length;
    }
    data.tip = joint;
}

/// Jacobian of a point `p` on body `body` (0 = base, k+1 = link k): base part and arm part.
#[inline]
pub(crate) fn point_jacobian<const NM: usize>(data: &Data<NM>, p: Vector2<f64>, body: usize) -> (Matrix2x3<f64>, SMatrix<f64, 2, NM>) {
    let r = perp(p - data.kinematics.root);
    let jb = Matrix2x3::new(1.0, 0.0, r.x, 0.0, 1.0, r.y);
    let mut jm = SMatrix::<f64, 2, NM>::zeros();
    for k in 0..body.min(NM) {
        let c = perp(p - data.kinematics.joint[k]);
        jm[(0, k)] = c.x;
        jm[(1, k)] = c.y;
    }
    (jb, jm)
}

/// The mass matrix blocks `H_b`, `H_bm`, `H_m` at the configuration of the last
/// [`compute_kinematics`]. `H = sum_i m_i Jv_i^T Jv_i + I_i w_i w_i^T` over the bodies, with
/// `Jv_i` the Jacobian of body i's centre of mass and `w_i` its (constant) angular one.
pub fn compute_mass_matrix<const NM: usize>(model: &Model<NM>, data: &mut Data<NM>) {
    let mut h_b = Matrix3::zeros();
    let mut h_bm = SMatrix::<f64, 3, NM>::zeros();
    let mut h_m = SMatrix::<f64, NM, NM>::zeros();
    let mut inertia_sum = 0.0;
    for body in 0..=NM {
        let (b, com) = if body == 0 { (&model.base, data.kinematics.base_com) } else { (&model.links[body - 1], data.kinematics.link_com[body - 1]) };
        let (jb, jm) = point_jacobian(data, com, body);
        h_b += jb.transpose() * jb * b.mass;
        h_bm += jb.transpose() * jm * b.mass;
        h_m += jm.transpose() * jm * b.mass;
        // Angular part: body `body` turns with th_b and joints 1..=body.
        inertia_sum += b.inertia;
        for k in 0..body {
            h_bm[(2, k)] += b.inertia;
            for l in 0..body {
                h_m[(k, l)] += b.inertia;
            }
        }
    }
    h_b[(2, 2)] += inertia_sum;
    data.h_b = h_b;
    data.h_bm = h_bm;
    data.h_m = h_m;
}

/// Absolute angular rates of the base body and of each link.
#[inline]
pub(crate) fn body_rates<const NM: usize>(qd: &Coordinates<NM>) -> (f64, [f64; NM]) {
    let mut w = qd.base.z;
    let base = w;
    let links = std::array::from_fn(|k| {
        w += qd.arm[k];
        w
    });
    (base, links)
}

/// The velocity terms `C(q, qd)` at the configuration of the last [`compute_kinematics`].
/// In a planar chain the angular velocities are linear in `qd` with constant coefficients,
/// so `C = sum_i m_i Jv_i^T (Jvdot_i qd)`, the centripetal accelerations of the centres of mass.
pub fn compute_velocity_terms<const NM: usize>(model: &Model<NM>, data: &mut Data<NM>, qd: &Coordinates<NM>) {
    let (w_base, w_links) = body_rates(qd);
    // Centripetal acceleration accumulated along the chain up to the current body's proximal joint.
    let mut a_joint = -data.kinematics.base_axis * (model.base.length * w_base * w_base);
    let a_base_com = -data.kinematics.base_axis * (model.base.com * w_base * w_base);
    let (jb, _) = point_jacobian(data, data.kinematics.base_com, 0);
    let mut c_b = jb.transpose() * a_base_com * model.base.mass;
    let mut c_m = SVector::<f64, NM>::zeros();
    // One index walks four per-link arrays (links, rates, axes, centres) along the chain.
    #[allow(clippy::needless_range_loop)]
    for k in 0..NM {
        let l = &model.links[k];
        let w2 = w_links[k] * w_links[k];
        let a_com = a_joint - data.kinematics.link_axis[k] * (l.com * w2);
        let (jb, jm) = point_jacobian(data, data.kinematics.link_com[k], k + 1);
        c_b += jb.transpose() * a_com * l.mass;
        c_m += jm.transpose() * a_com * l.mass;
        a_joint -= data.kinematics.link_axis[k] * (l.length * w2);
    }
    data.c_b = c_b;
    data.c_m = c_m;
}

/// The task Jacobian `J = [J_b J_m]`, `Jdot qd` and the tip velocity at the configuration
/// of the last [`compute_kinematics`].
pub fn compute_task_terms<const NM: usize>(model: &Model<NM>, data: &mut Data<NM>, qd: &Coordinates<NM>) {
    let (jb, jm) = point_jacobian(data, data.tip, NM + 1);
    data.j_b = jb;
    data.j_m = jm;
    let (w_base, w_links) = body_rates(qd);
    let mut a = -data.kinematics.base_axis * (model.base.length * w_base * w_base);
    #[allow(clippy::needless_range_loop)]
    for k in 0..NM {
        a -= data.kinematics.link_axis[k] * (model.links[k].length * w_links[k] * w_links[k]);
    }
    data.jdot_qd = a;
    data.tip_velocity = jb * qd.base + jm * qd.arm;
}

/// Kinematics, `H`, `C`, `J` and `Jdot qd`: everything the controller needs, in one call.
pub fn compute_all_terms<const NM: usize>(model: &Model<NM>, data: &mut Data<NM>, state: &State<NM>) {
    compute_kinematics(model, data, &state.q);
    compute_mass_matrix(model, data);
    compute_velocity_terms(model, data, &state.qd);
    compute_task_terms(model, data, &state.qd);
}

