//! The plant: a planar serial chain `P(x) P(y) R(th_b) [base] R(q1) [link 1] ... R(qN) [link N]`
//! whose base root is held to the ground by springs.
//!
//! As in Pinocchio, a [`Model`] holds the constants and a [`Data`] the buffers that the
//! algorithms fill; the algorithms are plain functions over `(model, data, q, qd)`. All
//! sizes are fixed at compile time by the number of arm links `NM`, so nothing here
//! allocates. The base always has 3 DoF and the task is the 2-D tip position.

pub mod tangent;

use nalgebra::{Matrix2x3, Matrix3, SMatrix, SVector, Vector2, Vector3};

use crate::error::{Error, Result};
use crate::params::{BodyParams, SystemParams};

/// Base degrees of freedom `N_b`.
pub const N_B: usize = 3;
/// Task dimension `N_t` (tip position in the plane).
pub const N_T: usize = 2;

/// A vector over the generalized coordinates, split into the base part `(x_b, y_b, th_b)`
/// and the arm part `(q_1..q_NM)`. Used for `q`, `qd`, `qdd` and generalized forces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coordinates<const NM: usize> {
    pub base: Vector3<f64>,
    pub arm: SVector<f64, NM>,
}

impl<const NM: usize> Coordinates<NM> {
    /// Total number of generalized coordinates, `3 + NM`.
    pub const LEN: usize = N_B + NM;

    pub fn zeros() -> Self {
        Coordinates { base: Vector3::zeros(), arm: SVector::zeros() }
    }

    /// Reads `3 + NM` numbers, base first. Panics on a wrong length: callers check sizes.
    pub fn from_slice(values: &[f64]) -> Self {
        Coordinates { base: Vector3::from_column_slice(&values[..N_B]), arm: SVector::from_column_slice(&values[N_B..N_B + NM]) }
    }

    /// Writes `3 + NM` numbers, base first.
    pub fn write_to(&self, out: &mut [f64]) {
        out[..N_B].copy_from_slice(self.base.as_slice());
        out[N_B..N_B + NM].copy_from_slice(self.arm.as_slice());
    }

    pub fn is_finite(&self) -> bool {
        self.base.iter().chain(self.arm.iter()).all(|v| v.is_finite())
    }

    /// `self + k * other`, the building block of the integrators.
    #[inline]
    pub fn add_scaled(&self, k: f64, other: &Self) -> Self {
        Coordinates { base: self.base + other.base * k, arm: self.arm + other.arm * k }
    }

    pub fn dot(&self, other: &Self) -> f64 {
        self.base.dot(&other.base) + self.arm.dot(&other.arm)
    }
}

/// Position and velocity of the whole system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<const NM: usize> {
    pub q: Coordinates<NM>,
    pub qd: Coordinates<NM>,
}

impl<const NM: usize> State<NM> {
    /// At rest, with the given base deflection and arm angles.
    pub fn at_rest(base: Vector3<f64>, arm: SVector<f64, NM>) -> Self {
        State { q: Coordinates { base, arm }, qd: Coordinates::zeros() }
    }

    pub fn is_finite(&self) -> bool {
        self.q.is_finite() && self.qd.is_finite()
    }
}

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

/// The constant description of the system. Build it with [`Model::new`], which validates.
///
/// ```
/// use fbrms::{Model, Data, SystemParams, State};
/// use nalgebra::{Vector3, Vector2};
/// let model: Model<3> = Model::new(&SystemParams::default()).unwrap();
/// let mut data = Data::new();
/// let state = State::at_rest(Vector3::zeros(), fbrms::sim::scenario::initial_arm_angles());
/// fbrms::multibody::compute_kinematics(&model, &mut data, &state.q);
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
        model.check_usable()?;
        Ok(model)
    }

    /// Refuses numbers that are each in range but together give an unusable plant: the
    /// mass matrix at `q = 0` must be finite and positive definite with pivots no smaller
    /// than [`Model::MIN_RELATIVE_PIVOT`] of its largest diagonal entry (else forward
    /// dynamics would divide by rounding noise), and the reach finite.
    fn check_usable(&self) -> Result<()> {
        if !(self.arm_reach.is_finite() && self.arm_reach > 0.0) {
            return Err(Error::NonFinite { name: "arm reach (sum of the link lengths)".into() });
        }
        let mut data = Data::new();
        compute_kinematics(self, &mut data, &Coordinates::zeros());
        compute_mass_matrix(self, &mut data);
        if !data.h_b.iter().chain(data.h_bm.iter()).chain(data.h_m.iter()).all(|v| v.is_finite()) {
            return Err(Error::NonFinite { name: "mass matrix at q = 0".into() });
        }
        let not_pd = || Error::NotPositiveDefinite { what: "mass matrix at q = 0 (masses and inertias)".into() };
        let chol_m = data.h_m.cholesky().ok_or_else(not_pd)?;
        let schur = data.h_b - data.h_bm * chol_m.solve(&data.h_bm.transpose());
        let chol_s = schur.cholesky().ok_or_else(not_pd)?;
        let largest = data.h_b.diagonal().iter().chain(data.h_m.diagonal().iter()).fold(0.0_f64, |a, v| a.max(*v));
        let smallest_pivot = chol_m.l_dirty().diagonal().iter().chain(chol_s.l_dirty().diagonal().iter()).fold(f64::INFINITY, |a, v| a.min(v * v));
        if smallest_pivot.is_nan() || smallest_pivot < Self::MIN_RELATIVE_PIVOT * largest {
            return Err(Error::InvalidParameter {
                name: "system".into(),
                reason: format!("mass matrix at q = 0 is numerically singular (pivot {} against diagonal {}): masses, inertias or lengths too far apart", crate::error::g(smallest_pivot), crate::error::g(largest)),
            });
        }
        Ok(())
    }

    /// Smallest Cholesky pivot of the mass matrix, relative to its largest diagonal entry,
    /// that [`Model::new`] accepts (about the reciprocal of the condition number).
    pub const MIN_RELATIVE_PIVOT: f64 = 1e-14;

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

/// The far end of the base springs: the point of a larger structure (a station) the base is
/// mounted on. `pose = (x, y, theta)` and `velocity = (vx, vy, omega)` in the inertial frame,
/// held over a step like every input. The springs act along the mount's own axes on the
/// deflection `q_b - pose`; `q_b` stays the base root's pose in the inertial frame. The
/// default, [`Mount::FIXED`], is the paper's ground: at rest at the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    pub pose: Vector3<f64>,
    pub velocity: Vector3<f64>,
}

impl Default for Mount {
    fn default() -> Self {
        Mount::FIXED
    }
}

impl Mount {
    /// At rest at the origin: the mount frame is the inertial frame.
    pub const FIXED: Mount = Mount { pose: Vector3::new(0.0, 0.0, 0.0), velocity: Vector3::new(0.0, 0.0, 0.0) };

    pub fn is_finite(&self) -> bool {
        self.pose.iter().chain(self.velocity.iter()).all(|v| v.is_finite())
    }

    /// The mount `dt` later, moving on with its velocity (how a plant holds it over a step).
    /// A mount at rest is returned as it is.
    #[inline]
    pub fn moved(&self, dt: f64) -> Mount {
        if self.velocity == Vector3::zeros() {
            *self
        } else {
            Mount { pose: self.pose + self.velocity * dt, velocity: self.velocity }
        }
    }

    /// Rotation of the mount's axes, when they are turned at all. Exactly zero takes no
    /// trigonometry, so the fixed mount reproduces the ground-anchored plant bit for bit.
    #[inline]
    fn rotation(&self) -> Option<(f64, f64)> {
        (self.pose.z != 0.0).then(|| self.pose.z.sin_cos())
    }

    /// `(x, y, th)` in the inertial frame to the mount's axes (the angle is unchanged).
    #[inline]
    pub fn to_mount_axes(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match self.rotation() {
            None => *v,
            Some((s, c)) => Vector3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z),
        }
    }

    /// `(x, y, th)` in the mount's axes to the inertial frame.
    #[inline]
    pub fn to_inertial(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match self.rotation() {
            None => *v,
            Some((s, c)) => Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z),
        }
    }

    /// A matrix over `(x, y, th)` (such as `H_b`) from the inertial axes to the mount's:
    /// `R^T M R` with `R` the mount's rotation.
    pub fn matrix_to_mount_axes(&self, m: &Matrix3<f64>) -> Matrix3<f64> {
        match self.rotation() {
            None => *m,
            Some((s, c)) => {
                let r = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
                r.transpose() * m * r
            }
        }
    }

    /// Deflection of the base root from the mount and its rate, both in the mount's axes.
    /// The rate is the relative velocity turned into those axes (what a damper between the
    /// two points sees).
    #[inline]
    pub fn deflection<const NM: usize>(&self, state: &State<NM>) -> (Vector3<f64>, Vector3<f64>) {
        (self.to_mount_axes(&(state.q.base - self.pose)), self.to_mount_axes(&(state.qd.base - self.velocity)))
    }

    /// A base pose given relative to the mount (deflection in the mount's axes) in the inertial frame.
    pub fn base_pose(&self, deflection: &Vector3<f64>) -> Vector3<f64> {
        self.pose + self.to_inertial(deflection)
    }

    /// A point, velocity and acceleration given in the mount frame (a worksite on the
    /// station) in the inertial frame. The mount's own acceleration is not an input, so the
    /// acceleration holds the rotating frame's Coriolis and centripetal terms only.
    pub fn point_to_inertial(&self, p: &Vector2<f64>, v: &Vector2<f64>, a: &Vector2<f64>) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        if *self == Mount::FIXED {
            return (*p, *v, *a);
        }
        let turn = |u: &Vector2<f64>| {
            let w = self.to_inertial(&Vector3::new(u.x, u.y, 0.0));
            Vector2::new(w.x, w.y)
        };
        let cross = |w: f64, u: &Vector2<f64>| Vector2::new(-w * u.y, w * u.x);
        let omega = self.velocity.z;
        let (rp, rv, ra) = (turn(p), turn(v), turn(a));
        let position = self.pose.xy() + rp;
        let velocity = self.velocity.xy() + cross(omega, &rp) + rv;
        let acceleration = ra + cross(2.0 * omega, &rv) - rp * (omega * omega);
        (position, velocity, acceleration)
    }

    /// The opposite of [`Mount::point_to_inertial`] for a position.
    pub fn point_to_mount(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let w = self.to_mount_axes(&Vector3::new(p.x - self.pose.x, p.y - self.pose.y, 0.0));
        Vector2::new(w.x, w.y)
    }
}

/// Workspace filled by the algorithms below. Fields are valid after the call that names
/// them; reading one before is reading stale numbers, which is why the algorithms that
/// need others call them (see [`compute_all_terms`]).
#[derive(Debug, Clone)]
pub struct Data<const NM: usize> {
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
    /// End-effector position `x = (x_E, y_E)`.
    pub tip: Vector2<f64>,
    /// Mass matrix blocks: `H = [[H_b, H_bm], [H_bm^T, H_m]]`.
    pub h_b: Matrix3<f64>,
    pub h_bm: SMatrix<f64, 3, NM>,
    pub h_m: SMatrix<f64, NM, NM>,
    /// Velocity terms `C = [C_b; C_m]` (Coriolis and centrifugal; springs not included).
    pub c_b: Vector3<f64>,
    pub c_m: SVector<f64, NM>,
    /// Task Jacobian `J = [J_b J_m]`.
    pub j_b: Matrix2x3<f64>,
    pub j_m: SMatrix<f64, 2, NM>,
    /// `Jdot qd`.
    pub jdot_qd: Vector2<f64>,
    /// Tip velocity `J qd`.
    pub tip_velocity: Vector2<f64>,
}

impl<const NM: usize> Default for Data<NM> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const NM: usize> Data<NM> {
    pub fn new() -> Self {
        Data {
            root: Vector2::zeros(),
            base_axis: Vector2::x(),
            link_axis: [Vector2::x(); NM],
            joint: [Vector2::zeros(); NM],
            base_com: Vector2::zeros(),
            link_com: [Vector2::zeros(); NM],
            tip: Vector2::zeros(),
            h_b: Matrix3::zeros(),
            h_bm: SMatrix::zeros(),
            h_m: SMatrix::zeros(),
            c_b: Vector3::zeros(),
            c_m: SVector::zeros(),
            j_b: Matrix2x3::zeros(),
            j_m: SMatrix::zeros(),
            jdot_qd: Vector2::zeros(),
            tip_velocity: Vector2::zeros(),
        }
    }

    /// The full `(3+NM) x (3+NM)` mass matrix written column-major into `out`.
    pub fn write_mass_matrix(&self, out: &mut [f64]) {
        let n = N_B + NM;
        for c in 0..n {
            for r in 0..n {
                out[c * n + r] = match (r < N_B, c < N_B) {
                    (true, true) => self.h_b[(r, c)],
                    (true, false) => self.h_bm[(r, c - N_B)],
                    (false, true) => self.h_bm[(c, r - N_B)],
                    (false, false) => self.h_m[(r - N_B, c - N_B)],
                };
            }
        }
    }

    /// The full `2 x (3+NM)` task Jacobian written column-major into `out`.
    pub fn write_jacobian(&self, out: &mut [f64]) {
        for c in 0..N_B {
            out[2 * c] = self.j_b[(0, c)];
            out[2 * c + 1] = self.j_b[(1, c)];
        }
        for c in 0..NM {
            out[2 * (N_B + c)] = self.j_m[(0, c)];
            out[2 * (N_B + c) + 1] = self.j_m[(1, c)];
        }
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
    data.root = Vector2::new(q.base.x, q.base.y);
    let mut angle = q.base.z;
    data.base_axis = axis(angle);
    data.base_com = data.root + data.base_axis * model.base.com;
    let mut joint = data.root + data.base_axis * model.base.length;
    for k in 0..NM {
        angle += q.arm[k];
        let a = axis(angle);
        data.link_axis[k] = a;
        data.joint[k] = joint;
        data.link_com[k] = joint + a * model.links[k].com;
        joint += a * model.links[k].length;
    }
    data.tip = joint;
}

/// Jacobian of a point `p` on body `body` (0 = base, k+1 = link k): base part and arm part.
#[inline]
pub(crate) fn point_jacobian<const NM: usize>(data: &Data<NM>, p: Vector2<f64>, body: usize) -> (Matrix2x3<f64>, SMatrix<f64, 2, NM>) {
    let r = perp(p - data.root);
    let jb = Matrix2x3::new(1.0, 0.0, r.x, 0.0, 1.0, r.y);
    let mut jm = SMatrix::<f64, 2, NM>::zeros();
    for k in 0..body.min(NM) {
        let c = perp(p - data.joint[k]);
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
        let (b, com) = if body == 0 { (&model.base, data.base_com) } else { (&model.links[body - 1], data.link_com[body - 1]) };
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
    let mut a_joint = -data.base_axis * (model.base.length * w_base * w_base);
    let a_base_com = -data.base_axis * (model.base.com * w_base * w_base);
    let (jb, _) = point_jacobian(data, data.base_com, 0);
    let mut c_b = jb.transpose() * a_base_com * model.base.mass;
    let mut c_m = SVector::<f64, NM>::zeros();
    // One index walks four per-link arrays (links, rates, axes, centres) along the chain.
    #[allow(clippy::needless_range_loop)]
    for k in 0..NM {
        let l = &model.links[k];
        let w2 = w_links[k] * w_links[k];
        let a_com = a_joint - data.link_axis[k] * (l.com * w2);
        let (jb, jm) = point_jacobian(data, data.link_com[k], k + 1);
        c_b += jb.transpose() * a_com * l.mass;
        c_m += jm.transpose() * a_com * l.mass;
        a_joint -= data.link_axis[k] * (l.length * w2);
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
    let mut a = -data.base_axis * (model.base.length * w_base * w_base);
    #[allow(clippy::needless_range_loop)]
    for k in 0..NM {
        a -= data.link_axis[k] * (model.links[k].length * w_links[k] * w_links[k]);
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

/// Solves `H qdd = rhs` with the blocks in `data`, by the Schur complement of `H_m`
/// (both Cholesky factors are of fixed size, so nothing allocates).
pub fn solve_mass_matrix<const NM: usize>(data: &Data<NM>, rhs: &Coordinates<NM>) -> Result<Coordinates<NM>> {
    Ok(MassMatrixFactor::new(data)?.solve(rhs))
}

/// `H` factored by the Schur complement of `H_m`, for several solves at one configuration.
#[derive(Debug, Clone)]
pub struct MassMatrixFactor<const NM: usize> {
    chol_m: nalgebra::Cholesky<f64, nalgebra::Const<NM>>,
    /// `H_m^-1 H_bm^T`.
    hm_inv_hbm_t: SMatrix<f64, NM, 3>,
    chol_s: nalgebra::Cholesky<f64, nalgebra::U3>,
    h_bm: SMatrix<f64, 3, NM>,
}

impl<const NM: usize> MassMatrixFactor<NM> {
    /// Factors the blocks in `data`; refuses a mass matrix that is not positive definite.
    pub fn new(data: &Data<NM>) -> Result<Self> {
        let chol_m = data.h_m.cholesky().ok_or_else(|| Error::NotPositiveDefinite { what: "arm mass matrix H_m".into() })?;
        let hm_inv_hbm_t = chol_m.solve(&data.h_bm.transpose());
        let schur = data.h_b - data.h_bm * hm_inv_hbm_t;
        let chol_s = schur.cholesky().ok_or_else(|| Error::NotPositiveDefinite { what: "base Schur complement of H".into() })?;
        Ok(MassMatrixFactor { chol_m, hm_inv_hbm_t, chol_s, h_bm: data.h_bm })
    }

    /// `H^-1 rhs`.
    pub fn solve(&self, rhs: &Coordinates<NM>) -> Coordinates<NM> {
        let z = self.chol_m.solve(&rhs.arm); // H_m^-1 r_m
        let qdd_b = self.chol_s.solve(&(rhs.base - self.h_bm * z));
        let qdd_m = z - self.hm_inv_hbm_t * qdd_b;
        Coordinates { base: qdd_b, arm: qdd_m }
    }
}

/// Joint accelerations of the plant: `H qdd = [f_base - K_b d - D_b d'; tau] - C`, with `d`
/// the base's deflection from the `mount` (`q_b` itself for [`Mount::FIXED`]).
/// `f_base` is an external force/torque `(F_x, F_y, M_z)` on the base at its root, world
/// frame. Fills `data` with kinematics, `H` and `C` (not `J`).
pub fn forward_dynamics<const NM: usize>(
    model: &Model<NM>,
    data: &mut Data<NM>,
    state: &State<NM>,
    tau: &SVector<f64, NM>,
    f_base: &Vector3<f64>,
    mount: &Mount,
) -> Result<Coordinates<NM>> {
    // A NaN here would otherwise surface as a misleading "not positive definite".
    if !(state.is_finite() && tau.iter().chain(f_base.iter()).all(|v| v.is_finite()) && mount.is_finite()) {
        return Err(Error::NonFinite { name: "plant state or input".into() });
    }
    compute_kinematics(model, data, &state.q);
    compute_mass_matrix(model, data);
    compute_velocity_terms(model, data, &state.qd);
    accelerations_from_terms(model, data, state, tau, f_base, mount)
}

/// The second half of [`forward_dynamics`]: `data` must already hold `H` and `C` at
/// `state` (e.g. after the controller's [`compute_all_terms`]), so they are not recomputed.
pub fn accelerations_from_terms<const NM: usize>(
    model: &Model<NM>,
    data: &Data<NM>,
    state: &State<NM>,
    tau: &SVector<f64, NM>,
    f_base: &Vector3<f64>,
    mount: &Mount,
) -> Result<Coordinates<NM>> {
    let rhs = Coordinates { base: f_base - model.base_spring_force(state, mount) - data.c_b, arm: tau - data.c_m };
    solve_mass_matrix(data, &rhs)
}

/// Base energy `E_b = 1/2 qd_b^T H_b qd_b + 1/2 q_b^T K_b q_b` (eq 25), with `H_b` from
/// `data` (current configuration). On a moving mount it is the energy of the base's
/// vibration relative to the mount: `qd_b` is the rate relative to the mount and `q_b` the
/// deflection from it (for [`Mount::FIXED`], the paper's `E_b` exactly).
pub fn base_energy<const NM: usize>(model: &Model<NM>, data: &Data<NM>, state: &State<NM>, mount: &Mount) -> f64 {
    let rate = state.qd.base - mount.velocity;
    0.5 * rate.dot(&(data.h_b * rate)) + model.spring_energy(state, mount)
}

/// Kinetic energy `1/2 qd^T H qd`, with `H` from `data`.
pub fn kinetic_energy<const NM: usize>(data: &Data<NM>, qd: &Coordinates<NM>) -> f64 {
    0.5 * (qd.base.dot(&(data.h_b * qd.base)) + 2.0 * qd.base.dot(&(data.h_bm * qd.arm)) + qd.arm.dot(&(data.h_m * qd.arm)))
}

/// Kinetic (inertial frame) plus spring energy of the whole system.
pub fn total_energy<const NM: usize>(model: &Model<NM>, data: &Data<NM>, state: &State<NM>, mount: &Mount) -> f64 {
    kinetic_energy(data, &state.qd) + model.spring_energy(state, mount)
}
