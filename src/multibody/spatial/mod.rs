//! The spatial plant: a rigid base on six springs, the joints of a serial chain
//! `PX PY PZ RX RY RZ` from the world origin (five massless intermediate bodies, base body
//! frame `T_b = Trans(x, y, z) Rx(rx) Ry(ry) Rz(rz)`), carrying a serial arm of `NM`
//! revolute joints placed as URDF places them. The task is `NT` rows of the tip's world
//! position.
//!
//! As in the planar model, a [`Model`] holds the constants and a [`Data`] the buffers the
//! algorithms fill; the algorithms are plain functions over `(model, data, q, qd)`, all sizes
//! are fixed at compile time and nothing allocates.
//!
//! Everything is computed in world axes about the world origin ([`algebra`]): joint `i`'s
//! motion subspace is `s_i = (a_i, p_i x a_i)`, composite inertias are sums of compact
//! inertias accumulated from the tip to the base, `H_ij = s_i . (I^c_j s_j)` for `i <= j`
//! (the six base joints share the total composite inertia), and the velocity terms come
//! from recursive Newton-Euler at `qdd = 0`, where joint `i`'s axis moves at
//! `sdot_i = v_(i-1) x s_i`.

pub mod algebra;
pub mod tangent;

pub mod mount;

use std::ops::{Index, IndexMut};

use nalgebra::{Matrix3, Matrix6, SVector, Vector3, Vector6};

pub use algebra::{SpatialInertia, SpatialVector};
use crate::params::spatial as params;
pub use crate::params::spatial::{planar6, planar6_initial_arm_angles, spatial7, spatial7_initial_arm_angles, JointLimits, JointParams, SpatialBodyParams, SpatialSystemParams, PLANAR6_INITIAL_ARM_DEG, SPATIAL7_INITIAL_ARM_DEG};

use super::{BaseAxis, MassMatrixSolver, Multibody, TermsTangent, Workspace};
use crate::error::{Error, Result};

pub use mount::Mount;
// The generic algorithms, for the spatial model's users in one place.
pub use super::{accelerations_from_terms, base_energy, forward_dynamics, kinetic_energy, solve_mass_matrix, total_energy};

/// Base degrees of freedom `N_b`: x, y, z, rx, ry, rz.
pub const N_B: usize = 6;

/// Generalized coordinates of the spatial system: base `(x, y, z, rx, ry, rz)`, then the arm.
pub type Coordinates<const NM: usize> = super::Coordinates<N_B, NM>;
/// Position and velocity of the spatial system.
pub type State<const NM: usize> = super::State<N_B, NM>;
/// The spatial model's workspace: its [`Kinematics`] and the terms.
pub type Data<const NT: usize, const NM: usize> = super::Data<Kinematics<NM>, N_B, NT, NM>;
/// The spatial mass matrix factored for several solves.
pub type MassMatrixFactor<const NM: usize> = super::LdlFactor<N_B, NM>;

/// One value per joint of the whole chain: the six base joints, then the arm's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain<T, const NM: usize> {
    pub base: [T; N_B],
    pub arm: [T; NM],
}

impl<T: Copy, const NM: usize> Chain<T, NM> {
    pub fn filled(value: T) -> Self {
        Chain { base: [value; N_B], arm: [value; NM] }
    }
}

impl<T, const NM: usize> Index<usize> for Chain<T, NM> {
    type Output = T;
    #[inline(always)]
    fn index(&self, i: usize) -> &T {
        if i < N_B {
            &self.base[i]
        } else {
            &self.arm[i - N_B]
        }
    }
}

impl<T, const NM: usize> IndexMut<usize> for Chain<T, NM> {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut T {
        if i < N_B {
            &mut self.base[i]
        } else {
            &mut self.arm[i - N_B]
        }
    }
}

/// Constant parameters of one rigid body, checked: mass, centre of mass and inertia about
/// it, in the body's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
    /// Whether `inertia` is diagonal (then `R I R^T` is a sum of three outer products).
    diagonal: bool,
}

impl From<&SpatialBodyParams> for Body {
    fn from(p: &SpatialBodyParams) -> Self {
        let inertia = p.inertia_matrix();
        Body { mass: p.mass, com: Vector3::from(p.com), inertia, diagonal: inertia == Matrix3::from_diagonal(&inertia.diagonal()) }
    }
}

impl Body {
    fn params(&self) -> SpatialBodyParams {
        let i = &self.inertia;
        SpatialBodyParams { mass: self.mass, com: self.com.into(), inertia: [i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)]] }
    }

    /// The compact spatial inertia about the world origin of this body in the frame
    /// `(rotation, origin)`.
    #[inline(always)]
    fn world_inertia(&self, rotation: &Matrix3<f64>, origin: &Vector3<f64>) -> SpatialInertia {
        let com = origin + rotation * self.com;
        let inertia = if self.diagonal {
            let column = |k: usize| rotation.column(k).into_owned();
            let (c0, c1, c2) = (column(0), column(1), column(2));
            let (i0, i1, i2) = (self.inertia[(0, 0)], self.inertia[(1, 1)], self.inertia[(2, 2)]);
            (c0 * i0) * c0.transpose() + (c1 * i1) * c1.transpose() + (c2 * i2) * c2.transpose()
        } else {
            rotation * self.inertia * rotation.transpose()
        };
        SpatialInertia::from_body(self.mass, &com, &inertia)
    }
}

/// One revolute joint of the arm: its placement in the parent frame, its unit axis in its
/// own frame, the body it carries, and constants derived from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint {
    pub xyz: Vector3<f64>,
    pub rpy: Vector3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    pub body: Option<Body>,
    /// `R(rpy)`.
    pub placement: Matrix3<f64>,
    /// The axis in the parent frame, `R(rpy) axis`.
    axis_in_parent: Vector3<f64>,
    /// `R(rpy) Rot(axis, q) = cos q * rot_cos + sin q * rot_sin + rot_const` (Rodrigues).
    rot_cos: Matrix3<f64>,
    rot_sin: Matrix3<f64>,
    rot_const: Matrix3<f64>,
    /// `Some((k, a, b, sign))` when `rpy = 0` and the axis is `sign e_k`: the turn then mixes
    /// the parent rotation's columns `a = k+1` and `b = k+2` (cyclic), and the world axis is
    /// its column `k`.
    aligned: Option<(usize, usize, usize, f64)>,
    /// Whether `xyz` is not zero.
    offset: bool,
}

impl Joint {
    fn new(p: &JointParams, name: &str) -> Result<Self> {
        let axis = params::unit_axis(name, &p.axis)?;
        let rpy = Vector3::from(p.rpy);
        let placement = algebra::rotation_rpy(&rpy);
        let axis_in_parent = placement * axis;
        let rot_const = axis_in_parent * axis.transpose();
        Ok(Joint {
            xyz: Vector3::from(p.xyz),
            rpy,
            axis,
            body: p.body.as_ref().map(Body::from),
            placement,
            axis_in_parent,
            rot_cos: placement - rot_const,
            rot_sin: placement * algebra::skew(&axis),
            rot_const,
            aligned: if rpy == Vector3::zeros() {
                (0..3).find(|k| axis[*k].abs() == 1.0 && axis[(k + 1) % 3] == 0.0 && axis[(k + 2) % 3] == 0.0).map(|k| (k, (k + 1) % 3, (k + 2) % 3, axis[k]))
            } else {
                None
            },
            offset: p.xyz != [0.0; 3],
        })
    }

    /// The joint's world axis and the rotation of its frame after a turn by `q`, from the
    /// parent frame's rotation.
    #[inline(always)]
    fn turn(&self, rotation: &mut Matrix3<f64>, q: f64) -> Vector3<f64> {
        match self.aligned {
            Some((k, a, b, sign)) => {
                let (s, c) = algebra::sin_cos(q);
                let s = s * sign;
                let (ca, cb) = (rotation.column(a).into_owned(), rotation.column(b).into_owned());
                rotation.set_column(a, &(ca * c + cb * s));
                rotation.set_column(b, &(cb * c - ca * s));
                rotation.column(k) * sign
            }
            None => {
                let axis = *rotation * self.axis_in_parent;
                *rotation *= self.rotation(q);
                axis
            }
        }
    }

    /// The rotation of the joint frame after its turn by `q`, in the parent frame.
    #[inline(always)]
    fn rotation(&self, q: f64) -> Matrix3<f64> {
        let (s, c) = algebra::sin_cos(q);
        self.rot_cos * c + self.rot_sin * s + self.rot_const
    }
}

/// The constant description of the system. Build it with [`Model::new`], which validates.
///
/// ```
/// use fbrms::multibody::spatial::{self, compute_kinematics, Data, Model, State};
/// use nalgebra::{Vector3, Vector6};
/// let model: Model<3, 7> = Model::new(&spatial::spatial7()).unwrap();
/// let mut data = Data::new();
/// let state = State::at_rest(Vector6::zeros(), spatial::spatial7_initial_arm_angles());
/// compute_kinematics(&model, &mut data, &state.q);
/// let p0 = Vector3::new(4.995258808, 0.126214047, 0.479126548);
/// assert!((data.tip - p0).norm() < 1e-8);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Model<const NT: usize, const NM: usize> {
    pub base: Body,
    pub joints: [Joint; NM],
    /// The tip in the last joint's frame.
    pub tip_offset: Vector3<f64>,
    /// The rows (0 = x, 1 = y, 2 = z) of the tip's world position that make the task.
    pub task_rows: [usize; NT],
    /// `K_b`.
    pub stiffness: Matrix6<f64>,
    /// `D_b`.
    pub damping: Matrix6<f64>,
    /// The diagonals of `K_b` and `D_b` when both are diagonal (the springs' fast path).
    diagonal_springs: Option<(Vector6<f64>, Vector6<f64>)>,
    /// Each joint's stated limits, as the parameters give them (reported on, never enforced;
    /// no term of the dynamics reads them).
    pub limits: [Option<params::JointLimits>; NM],
}

impl<const NT: usize, const NM: usize> Model<NT, NM> {
    /// Validates the parameters and checks that they describe an arm of `NM` joints with a
    /// task of `NT` rows and a usable mass matrix.
    pub fn new(params: &SpatialSystemParams) -> Result<Self> {
        params.validate()?;
        if params.joints.len() != NM {
            return Err(Error::WrongSize { name: "joints".into(), expected: NM, got: params.joints.len() });
        }
        let rows = params::task_rows(&params.task)?;
        if rows.len() != NT {
            return Err(Error::WrongSize { name: "task".into(), expected: NT, got: rows.len() });
        }
        let mut joints = [Joint::new(&params.joints[0], "joints[0].axis")?; NM];
        for (i, j) in joints.iter_mut().enumerate().skip(1) {
            *j = Joint::new(&params.joints[i], &format!("joints[{i}].axis"))?;
        }
        let model = Model {
            base: Body::from(&params.base),
            joints,
            tip_offset: Vector3::from(params.tip_offset),
            task_rows: std::array::from_fn(|r| rows[r]),
            stiffness: params.stiffness_matrix(),
            damping: params.damping_matrix(),
            diagonal_springs: (params.base_stiffness_matrix.is_none() && params.base_damping_matrix.is_none()).then(|| (params.base_stiffness.into(), params.base_damping.into())),
            limits: std::array::from_fn(|i| params.joints[i].limits),
        };
        model.check_usable()?;
        Ok(model)
    }

    /// Refuses numbers that are each in range but together give an unusable plant, as the
    /// planar model does: the mass matrix at `q = 0` must be finite and positive definite
    /// with pivots no smaller than [`Model::MIN_RELATIVE_PIVOT`] of its largest diagonal
    /// entry, and the reach finite and positive.
    fn check_usable(&self) -> Result<()> {
        let reach = arm_reach(self);
        if !(reach.is_finite() && reach > 0.0) {
            return Err(Error::InvalidParameter { name: "joints".into(), reason: format!("arm reach (offsets after joint 1 and the tip offset) must be positive, got {}", crate::error::g(reach)) });
        }
        let mut data = Data::<NT, NM>::new();
        compute_kinematics(self, &mut data, &Coordinates::zeros());
        compute_mass_matrix(self, &mut data);
        if !data.h_b.iter().chain(data.h_bm.iter()).chain(data.h_m.iter()).all(|v| v.is_finite()) {
            return Err(Error::NonFinite { name: "mass matrix at q = 0".into() });
        }
        let singular = |detail: String| Error::InvalidParameter { name: "joints".into(), reason: format!("the mass matrix at q = 0 is {detail}: a joint moves no mass, two joints move alike, or masses and inertias are too far apart") };
        let factor = MassMatrixFactor::<NM>::factor(&data).map_err(|_| singular("not positive definite".into()))?;
        let largest = data.h_b.diagonal().iter().chain(data.h_m.diagonal().iter()).fold(0.0_f64, |a, v| a.max(*v));
        let smallest_pivot = factor.smallest_pivot();
        if smallest_pivot.is_nan() || smallest_pivot < Self::MIN_RELATIVE_PIVOT * largest {
            return Err(singular(format!("numerically singular (pivot {} against diagonal {})", crate::error::g(smallest_pivot), crate::error::g(largest))));
        }
        Ok(())
    }

    /// Smallest Cholesky pivot of the mass matrix, relative to its largest diagonal entry,
    /// that [`Model::new`] accepts.
    pub const MIN_RELATIVE_PIVOT: f64 = 1e-14;

    /// The parameters this model was built from (axes normalised; a diagonal `K_b` or `D_b`
    /// as its diagonal, a full one as its matrix).
    pub fn params(&self) -> SpatialSystemParams {
        let matrix = |m: &Matrix6<f64>| -> ([f64; 6], Option<[[f64; 6]; 6]>) {
            let diagonal: [f64; 6] = m.diagonal().into();
            let full = (*m != Matrix6::from_diagonal(&m.diagonal())).then(|| std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)])));
            (diagonal, full)
        };
        let (base_stiffness, base_stiffness_matrix) = matrix(&self.stiffness);
        let (base_damping, base_damping_matrix) = matrix(&self.damping);
        SpatialSystemParams {
            base: self.base.params(),
            joints: self.joints.iter().zip(&self.limits).map(|(j, limits)| JointParams { xyz: j.xyz.into(), rpy: j.rpy.into(), axis: j.axis.into(), body: j.body.as_ref().map(Body::params), limits: *limits }).collect(),
            tip_offset: self.tip_offset.into(),
            task: self.task_rows.iter().map(|r| ['x', 'y', 'z'][*r]).collect(),
            base_stiffness,
            base_damping,
            base_stiffness_matrix,
            base_damping_matrix,
        }
    }

    /// `K_b d + D_b d'` on the deflection `d` from `mount` and its rate (the mount's axes).
    #[inline]
    fn spring_load(&self, d: &Vector6<f64>, rate: &Vector6<f64>) -> Vector6<f64> {
        match &self.diagonal_springs {
            Some((k, c)) => k.component_mul(d) + c.component_mul(rate),
            None => self.stiffness * d + self.damping * rate,
        }
    }

    /// `J_d^T (K_b d + D_b d')`, `d` the deflection from `mount` and `J_d` its Jacobian in
    /// `q_b`: the generalized force the springs and dampers exert on the base is its negative.
    /// On the fixed mount `K_b q_b + D_b qd_b`.
    #[inline]
    pub fn base_spring_force(&self, state: &State<NM>, mount: &Mount) -> Vector6<f64> {
        let (d, rate) = mount.deflection(state);
        mount.to_inertial(&state.q.base, &self.spring_load(&d, &rate))
    }

    /// Spring energy `1/2 d^T K_b d` of the deflection `d` from `mount`.
    #[inline]
    pub fn spring_energy(&self, state: &State<NM>, mount: &Mount) -> f64 {
        let (d, _) = mount.deflection(state);
        0.5 * d.dot(&(self.stiffness * d))
    }

    /// What the springs and dampers put on the mount: `(F, M)`, the force and the moment
    /// about the mount's origin, both in inertial axes (see [`Mount`]'s header: the force
    /// `R_m (K d + D d')_p`; the moment the rotational load turned into the mount's angular
    /// coordinates, `R_m E(d_r)^-T (K d + D d')_r`, and the translational springs' twist
    /// `R_m (d_p x (K d)_p)`, together `-dV/d(mount pose)` for the springs).
    pub fn mount_reaction(&self, state: &State<NM>, mount: &Mount) -> Vector6<f64> {
        let (d, rate) = mount.deflection(state);
        let springs = self.stiffness * d;
        mount.wrench(&state.q.base, &d, &springs, &self.spring_load(&d, &rate))
    }
}

/// Joint 1's origin in the world at `q = 0` (the base frame is the world frame there).
pub fn shoulder<const NT: usize, const NM: usize>(model: &Model<NT, NM>) -> Vector3<f64> {
    model.joints[0].xyz
}

/// An upper bound of the tip's distance from joint 1's origin: the sum of the
/// joint-to-joint offsets after joint 1 and of the tip offset.
pub fn arm_reach<const NT: usize, const NM: usize>(model: &Model<NT, NM>) -> f64 {
    model.joints.iter().skip(1).map(|j| j.xyz.norm()).sum::<f64>() + model.tip_offset.norm()
}

/// The per-body quantities the algorithms compute and share, in world axes about the world
/// origin. Chain index `k < 6` is base joint `k` (PX PY PZ RX RY RZ; the body after RZ is the
/// base body), `6 + i` arm joint `i`. Each group is valid after the call that fills it.
#[derive(Debug, Clone)]
pub struct Kinematics<const NM: usize> {
    // [`compute_kinematics`]
    /// Base frame origin `(x, y, z)` and rotation `Rx Ry Rz`.
    pub base_position: Vector3<f64>,
    pub base_rotation: Matrix3<f64>,
    /// The axes of the base's RX, RY, RZ joints (columns), in world axes.
    pub base_axes: Matrix3<f64>,
    /// Arm joint frames after their rotation: origin and rotation.
    pub joint_position: [Vector3<f64>; NM],
    pub joint_rotation: [Matrix3<f64>; NM],
    /// The tip's world position (all three rows).
    pub tip_position: Vector3<f64>,
    /// Motion subspace `s_k` of every joint.
    pub axes: Chain<SpatialVector, NM>,
    /// Inertias of the base body and of each arm body (zero for a massless one).
    pub base_inertia: SpatialInertia,
    pub body_inertia: [SpatialInertia; NM],
    // [`compute_mass_matrix`]
    /// Composite inertia of the bodies from arm joint `i` on, and of the whole system.
    pub composite: [SpatialInertia; NM],
    pub total_inertia: SpatialInertia,
    /// `I^c_i s_i` for each arm joint.
    pub composite_force: [SpatialVector; NM],
    // [`compute_velocity_terms`], [`compute_task_terms`]
    /// Twist of the body after each joint, and its acceleration at `qdd = 0`.
    pub velocity: Chain<SpatialVector, NM>,
    pub bias: Chain<SpatialVector, NM>,
    /// `sdot_k = v_(k-1) x s_k`, the rate of each joint's axis.
    pub axis_rate: Chain<SpatialVector, NM>,
    // [`compute_velocity_terms`]
    /// Momentum `I v` and Newton-Euler force `I a + v x* I v` of the base body and of each
    /// arm body (zero for a massless one).
    pub base_momentum: SpatialVector,
    pub base_body_force: SpatialVector,
    pub momentum: [SpatialVector; NM],
    pub body_force: [SpatialVector; NM],
    /// Force transmitted by arm joint `i` (the sum over the bodies from it on), and by the base joints.
    pub joint_force: [SpatialVector; NM],
    pub base_force: SpatialVector,
}

impl<const NM: usize> Kinematics<NM> {
    pub fn new() -> Self {
        let z = SpatialVector::ZERO;
        Kinematics {
            base_position: Vector3::zeros(),
            base_rotation: Matrix3::identity(),
            base_axes: Matrix3::identity(),
            joint_position: [Vector3::zeros(); NM],
            joint_rotation: [Matrix3::identity(); NM],
            tip_position: Vector3::zeros(),
            axes: Chain::filled(z),
            base_inertia: SpatialInertia::ZERO,
            body_inertia: [SpatialInertia::ZERO; NM],
            composite: [SpatialInertia::ZERO; NM],
            total_inertia: SpatialInertia::ZERO,
            composite_force: [z; NM],
            velocity: Chain::filled(z),
            bias: Chain::filled(z),
            axis_rate: Chain::filled(z),
            base_momentum: z,
            base_body_force: z,
            momentum: [z; NM],
            body_force: [z; NM],
            joint_force: [z; NM],
            base_force: z,
        }
    }
}

impl<const NM: usize> Default for Kinematics<NM> {
    fn default() -> Self {
        Self::new()
    }
}

/// `R = Rx(rx) Ry(ry) Rz(rz)` and the world axes of the RX, RY, RZ joints (columns).
#[inline(always)]
pub(crate) fn base_frame(rx: f64, ry: f64, rz: f64) -> (Matrix3<f64>, Matrix3<f64>) {
    let (sx, cx) = algebra::sin_cos(rx);
    let (sy, cy) = algebra::sin_cos(ry);
    let (sz, cz) = algebra::sin_cos(rz);
    let rotation = Matrix3::new(
        cy * cz,
        -cy * sz,
        sy,
        sx * sy * cz + cx * sz,
        -sx * sy * sz + cx * cz,
        -sx * cy,
        -cx * sy * cz + sx * sz,
        cx * sy * sz + sx * cz,
        cx * cy,
    );
    // RX turns about the world x axis, RY about Rx e_y, RZ about Rx Ry e_z = R e_z.
    let axes = Matrix3::new(1.0, 0.0, sy, 0.0, cx, -sx * cy, 0.0, sx, cx * cy);
    (rotation, axes)
}

/// Positions, frames, joint axes and body inertias at configuration `q`; fills `tip`.
pub fn compute_kinematics<const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &mut Data<NT, NM>, q: &Coordinates<NM>) {
    forward_pass::<false, NT, NM>(model, data, q, &Coordinates::zeros());
}

/// The pass from the base to the tip: frames, axes and body inertias at `q`, and with
/// `MOTION` the twists, bias accelerations and axis rates at `qd` (as [`compute_motion`]).
#[inline(always)]
fn forward_pass<const MOTION: bool, const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &mut Data<NT, NM>, q: &Coordinates<NM>, qd: &Coordinates<NM>) {
    let k = &mut data.kinematics;
    let p = Vector3::new(q.base[0], q.base[1], q.base[2]);
    let (mut rotation, axes) = base_frame(q.base[3], q.base[4], q.base[5]);
    k.base_position = p;
    k.base_rotation = rotation;
    k.base_axes = axes;
    for r in 0..3 {
        k.axes.base[r] = SpatialVector::prismatic(Vector3::ith(r, 1.0));
        k.axes.base[3 + r] = SpatialVector::revolute(axes.column(r).into_owned(), &p);
    }
    k.base_inertia = model.base.world_inertia(&rotation, &p);
    let (mut v, mut a) = (SpatialVector::ZERO, SpatialVector::ZERO);
    if MOTION {
        base_motion(k, qd, &mut v, &mut a);
    }
    let mut origin = p;
    for (i, joint) in model.joints.iter().enumerate() {
        if joint.offset {
            origin += rotation * joint.xyz;
        }
        let axis = joint.turn(&mut rotation, q.arm[i]);
        k.joint_position[i] = origin;
        k.joint_rotation[i] = rotation;
        let s = SpatialVector::revolute(axis, &origin);
        k.axes.arm[i] = s;
        k.body_inertia[i] = match &joint.body {
            Some(body) => body.world_inertia(&rotation, &origin),
            None => SpatialInertia::ZERO,
        };
        if MOTION {
            let sd = v.cross_motion(&s);
            a += sd * qd.arm[i];
            v += s * qd.arm[i];
            k.axis_rate.arm[i] = sd;
            k.velocity.arm[i] = v;
            k.bias.arm[i] = a;
        }
    }
    k.tip_position = origin + rotation * model.tip_offset;
    data.tip = SVector::from_fn(|r, _| k.tip_position[model.task_rows[r]]);
}

/// The mass matrix blocks `H_b`, `H_bm`, `H_m` at the configuration of the last
/// [`compute_kinematics`], by composite rigid bodies.
pub fn compute_mass_matrix<const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &mut Data<NT, NM>) {
    backward_pass::<true, false, NT, NM>(model, data);
}

/// The pass from the tip to the base. With `MASS`: composite inertias, `I^c_j s_j` and `H`
/// (`H_ij = s_i . I^c_j s_j` for `i <= j`). With `FORCES`: the bodies' momenta and
/// Newton-Euler forces from the motion of [`compute_motion`], summed into the joint
/// forces, and `C = S^T F`.
#[inline(always)]
fn backward_pass<const MASS: bool, const FORCES: bool, const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &mut Data<NT, NM>) {
    let k = &mut data.kinematics;
    let p = k.base_position;
    let axes = k.base_axes;
    let mut composite = SpatialInertia::ZERO;
    let mut force = SpatialVector::ZERO;
    for j in (0..NM).rev() {
        let s = k.axes.arm[j];
        if model.joints[j].body.is_some() {
            if MASS {
                composite += k.body_inertia[j];
            }
            if FORCES {
                let (momentum, f) = body_force(&k.body_inertia[j], &k.velocity.arm[j], &k.bias.arm[j]);
                k.momentum[j] = momentum;
                k.body_force[j] = f;
                force += f;
            }
        } else if FORCES {
            k.momentum[j] = SpatialVector::ZERO;
            k.body_force[j] = SpatialVector::ZERO;
        }
        if MASS {
            k.composite[j] = composite;
            let f = composite.apply(&s);
            k.composite_force[j] = f;
            for i in 0..=j {
                let v = k.axes.arm[i].dot(&f);
                data.h_m[(i, j)] = v;
                data.h_m[(j, i)] = v;
            }
            // Base rows: the prismatic joints take the force, the rotational ones its
            // moment about the base origin along their axes.
            let n = axes.tr_mul(&f.moment_about(&p));
            for r in 0..3 {
                data.h_bm[(r, j)] = f.linear[r];
                data.h_bm[(3 + r, j)] = n[r];
            }
        }
        if FORCES {
            k.joint_force[j] = force;
            data.c_m[j] = s.dot(&force);
        }
    }
    if MASS {
        k.total_inertia = composite + k.base_inertia;
        data.h_b = base_block(&k.total_inertia, &p, &axes);
    }
    if FORCES {
        let (momentum, f) = body_force(&k.base_inertia, &k.velocity.base[5], &k.bias.base[5]);
        k.base_momentum = momentum;
        k.base_body_force = f;
        force += f;
        k.base_force = force;
        let n = axes.tr_mul(&force.moment_about(&p));
        data.c_b = Vector6::new(force.linear.x, force.linear.y, force.linear.z, n.x, n.y, n.z);
    }
}

/// `S_b^T I S_b` for the base joints, with the inertia `I` moved to the base origin `p`
/// (mass `m`, first moment `h' = h - m p`, rotational `I_p`) and `A` the rotation axes:
/// `[[m 1, -[h']x A], [A^T [h']x, A^T I_p A]]`.
#[inline(always)]
pub(crate) fn base_block(inertia: &SpatialInertia, p: &Vector3<f64>, axes: &Matrix3<f64>) -> Matrix6<f64> {
    let m = inertia.mass;
    let h = inertia.first_moment;
    let hp = h - p * m;
    // I_p = I_O + [p]x [h]x + [h]x [p]x - m [p]x [p]x.
    let hpt = h * p.transpose();
    let mut i_p = inertia.rotational + hpt + hpt.transpose() - p * p.transpose() * m;
    let d = m * p.norm_squared() - 2.0 * p.dot(&h);
    i_p[(0, 0)] += d;
    i_p[(1, 1)] += d;
    i_p[(2, 2)] += d;
    let coupling = -(algebra::skew(&hp) * axes);
    let rot = axes.transpose() * i_p * axes;
    let mut out = Matrix6::zeros();
    for r in 0..3 {
        out[(r, r)] = m;
        for c in 0..3 {
            out[(r, 3 + c)] = coupling[(r, c)];
            out[(3 + c, r)] = coupling[(r, c)];
            // Upper triangle mirrored: exactly symmetric.
            out[(3 + r, 3 + c)] = rot[(r.min(c), r.max(c))];
        }
    }
    out
}

/// Twists and accelerations at `qdd = 0` of every body, and the axis rates, forward along
/// the chain, at the configuration of the last [`compute_kinematics`].
fn compute_motion<const NM: usize>(k: &mut Kinematics<NM>, qd: &Coordinates<NM>) {
    let (mut v, mut a) = (SpatialVector::ZERO, SpatialVector::ZERO);
    base_motion(k, qd, &mut v, &mut a);
    for i in 0..NM {
        let s = k.axes.arm[i];
        let sd = v.cross_motion(&s);
        a += sd * qd.arm[i];
        v += s * qd.arm[i];
        k.axis_rate.arm[i] = sd;
        k.velocity.arm[i] = v;
        k.bias.arm[i] = a;
    }
}

/// The motion through the six base joints, leaving in `v` and `a` the base body's twist and
/// bias acceleration.
#[inline(always)]
fn base_motion<const NM: usize>(k: &mut Kinematics<NM>, qd: &Coordinates<NM>, v: &mut SpatialVector, a: &mut SpatialVector) {
    // The translations move along fixed axes: no axis rate, no bias acceleration.
    for r in 0..3 {
        v.linear[r] = qd.base[r];
        k.velocity.base[r] = *v;
        k.bias.base[r] = SpatialVector::ZERO;
        k.axis_rate.base[r] = SpatialVector::ZERO;
    }
    for r in 3..6 {
        let s = k.axes.base[r];
        let sd = v.cross_motion(&s);
        *a += sd * qd.base[r];
        *v += s * qd.base[r];
        k.axis_rate.base[r] = sd;
        k.velocity.base[r] = *v;
        k.bias.base[r] = *a;
    }
}

/// Momentum and Newton-Euler force of one body.
#[inline(always)]
fn body_force(inertia: &SpatialInertia, v: &SpatialVector, a: &SpatialVector) -> (SpatialVector, SpatialVector) {
    let momentum = inertia.apply(v);
    (momentum, inertia.apply(a) + v.cross_force(&momentum))
}

/// The velocity terms `C(q, qd)` (at `qdd = 0`, no springs, no gravity) at the
/// configuration of the last [`compute_kinematics`], by recursive Newton-Euler.
pub fn compute_velocity_terms<const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &mut Data<NT, NM>, qd: &Coordinates<NM>) {
    compute_motion(&mut data.kinematics, qd);
    backward_pass::<false, true, NT, NM>(model, data);
}

/// `J`, `Jdot qd` and the tip velocity from the motion of [`compute_motion`].
fn task_terms_from_motion<const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &mut Data<NT, NM>) {
    let k = &data.kinematics;
    let tip = k.tip_position;
    let from_base = tip - k.base_position;
    for c in 0..3 {
        let rot = k.base_axes.column(c).cross(&from_base);
        for (r, row) in model.task_rows.iter().enumerate() {
            data.j_b[(r, c)] = if *row == c { 1.0 } else { 0.0 };
            data.j_b[(r, 3 + c)] = rot[*row];
        }
    }
    for i in 0..NM {
        let col = k.axes.arm[i].angular.cross(&(tip - k.joint_position[i]));
        for (r, row) in model.task_rows.iter().enumerate() {
            data.j_m[(r, i)] = col[*row];
        }
    }
    let v = &k.velocity.arm[NM - 1];
    let a = &k.bias.arm[NM - 1];
    let velocity = v.at_point(&tip);
    let acceleration = a.at_point(&tip) + v.angular.cross(&velocity);
    data.tip_velocity = SVector::from_fn(|r, _| velocity[model.task_rows[r]]);
    data.jdot_qd = SVector::from_fn(|r, _| acceleration[model.task_rows[r]]);
}

/// The task Jacobian `J = [J_b J_m]` (the task rows of `d tip / dq`), `Jdot qd` and the tip
/// velocity at the configuration of the last [`compute_kinematics`].
pub fn compute_task_terms<const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &mut Data<NT, NM>, qd: &Coordinates<NM>) {
    compute_motion(&mut data.kinematics, qd);
    task_terms_from_motion(model, data);
}

/// Kinematics, `H` and `C`: what an integrator stage needs, in one pass over the chain.
pub fn compute_dynamics_terms<const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &mut Data<NT, NM>, state: &State<NM>) {
    forward_pass::<true, NT, NM>(model, data, &state.q, &state.qd);
    backward_pass::<true, true, NT, NM>(model, data);
}

/// Kinematics, `H`, `C`, `J` and `Jdot qd`: everything the controller needs, in one call.
pub fn compute_all_terms<const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &mut Data<NT, NM>, state: &State<NM>) {
    compute_dynamics_terms(model, data, state);
    task_terms_from_motion(model, data);
}

impl<const NT: usize, const NM: usize> Multibody<N_B, NT, NM> for Model<NT, NM> {
    type Kinematics = Kinematics<NM>;
    type Mount = Mount;
    type Params = SpatialSystemParams;
    type TangentCache = tangent::TangentCache<NM>;
    type MassFactor = MassMatrixFactor<NM>;
    const COMPACT_HEALTH_EIGENVALUES: bool = true;

    fn from_params(params: &SpatialSystemParams) -> Result<Self> {
        Model::new(params)
    }

    fn params(&self) -> SpatialSystemParams {
        Model::params(self)
    }

    fn joint_limits(&self) -> Option<[params::JointLimits; NM]> {
        self.limits.iter().any(|l| l.is_some_and(|l| l.any())).then(|| self.limits.map(|l| l.unwrap_or_default()))
    }

    fn base_axes() -> [BaseAxis; N_B] {
        // Generalized forces on the chain's coordinates: forces along x, y, z and the
        // moments about the RX, RY, RZ joints' axes.
        [
            BaseAxis { name: "x", rotation: false, reaction: "F_ext_x_N" },
            BaseAxis { name: "y", rotation: false, reaction: "F_ext_y_N" },
            BaseAxis { name: "z", rotation: false, reaction: "F_ext_z_N" },
            BaseAxis { name: "rx", rotation: true, reaction: "M_ext_rx_Nm" },
            BaseAxis { name: "ry", rotation: true, reaction: "M_ext_ry_Nm" },
            BaseAxis { name: "rz", rotation: true, reaction: "M_ext_rz_Nm" },
        ]
    }

    fn task_axes(&self) -> [&'static str; NT] {
        self.task_rows.map(|r| ["x", "y", "z"][r])
    }

    fn task_rows(&self) -> [usize; NT] {
        self.task_rows
    }

    fn check_mount(&self, mount: &Mount) -> Result<()> {
        if *mount == Mount::FIXED {
            return Ok(());
        }
        mount.check(&self.task_rows)
    }

    #[inline]
    fn compute_kinematics(&self, data: &mut Data<NT, NM>, q: &Coordinates<NM>) {
        compute_kinematics(self, data, q)
    }

    #[inline]
    fn compute_mass_matrix(&self, data: &mut Data<NT, NM>) {
        compute_mass_matrix(self, data)
    }

    #[inline]
    fn compute_velocity_terms(&self, data: &mut Data<NT, NM>, qd: &Coordinates<NM>) {
        compute_velocity_terms(self, data, qd)
    }

    #[inline]
    fn compute_task_terms(&self, data: &mut Data<NT, NM>, qd: &Coordinates<NM>) {
        compute_task_terms(self, data, qd)
    }

    #[inline]
    fn compute_dynamics_terms(&self, data: &mut Data<NT, NM>, state: &State<NM>) {
        compute_dynamics_terms(self, data, state)
    }

    #[inline]
    fn compute_all_terms(&self, data: &mut Data<NT, NM>, state: &State<NM>) {
        compute_all_terms(self, data, state)
    }

    fn tangent_cache(&self, data: &Data<NT, NM>) -> tangent::TangentCache<NM> {
        tangent::TangentCache::new(self, data)
    }

    fn terms_tangent(&self, data: &Data<NT, NM>, cache: &tangent::TangentCache<NM>, qd: &Coordinates<NM>, dq: &Coordinates<NM>, dqd: &Coordinates<NM>) -> TermsTangent<N_B, NT, NM> {
        tangent::terms_tangent(self, data, cache, qd, dq, dqd)
    }

    fn inverse_dynamics_tangent(&self, data: &Data<NT, NM>, qd: &Coordinates<NM>, qdd: &Coordinates<NM>, dq: &Coordinates<NM>, dqd: &Coordinates<NM>) -> Coordinates<NM> {
        tangent::inverse_dynamics_tangent(self, data, qd, qdd, dq, dqd)
    }

    fn coordinate_tangent(&self, data: &Data<NT, NM>, cache: &tangent::TangentCache<NM>, _qd: &Coordinates<NM>, j: usize) -> TermsTangent<N_B, NT, NM> {
        tangent::coordinate_tangent(self, data, cache, j)
    }

    fn rate_tangent(&self, data: &Data<NT, NM>, cache: &tangent::TangentCache<NM>, _qd: &Coordinates<NM>, j: usize) -> TermsTangent<N_B, NT, NM> {
        tangent::rate_tangent(self, data, cache, j)
    }

    fn stiffness_matrix(&self) -> Matrix6<f64> {
        self.stiffness
    }

    fn damping_matrix(&self) -> Matrix6<f64> {
        self.damping
    }

    fn stiffness_is_positive_definite(&self) -> bool {
        self.stiffness.cholesky().is_some()
    }

    fn springs_in_inertial_axes(&self, state: &State<NM>, mount: &Mount) -> (Matrix6<f64>, Matrix6<f64>) {
        match mount.deflection_jacobian(&state.q.base) {
            None => (self.stiffness, self.damping),
            Some(j) => {
                let congruent = |m: &Matrix6<f64>| {
                    let out = j.transpose() * m * j;
                    (out + out.transpose()) * 0.5
                };
                (congruent(&self.stiffness), congruent(&self.damping))
            }
        }
    }

    #[inline]
    fn base_spring_force(&self, state: &State<NM>, mount: &Mount) -> Vector6<f64> {
        Model::base_spring_force(self, state, mount)
    }

    fn base_spring_force_tangent(&self, state: &State<NM>, mount: &Mount, dq_b: &Vector6<f64>, dqd_b: &Vector6<f64>, dmount: &Mount) -> Vector6<f64> {
        mount.spring_force_tangent(&state.q.base, &state.qd.base, dq_b, dqd_b, dmount, |d, rate| self.spring_load(d, rate))
    }

    #[inline]
    fn spring_energy(&self, state: &State<NM>, mount: &Mount) -> f64 {
        Model::spring_energy(self, state, mount)
    }

    fn mount_reaction(&self, state: &State<NM>, mount: &Mount) -> Vector6<f64> {
        Model::mount_reaction(self, state, mount)
    }

    #[inline]
    fn deflection_size(deflection: &Vector6<f64>) -> (f64, f64) {
        (deflection.fixed_rows::<3>(0).norm(), deflection.fixed_rows::<3>(3).norm())
    }

    fn workspace(&self) -> Workspace<NT> {
        let shoulder = shoulder(self);
        // A projection onto fewer rows keeps the outer bound but loses the inner one.
        let inner_reach = if NT == 3 { arm_inner_reach(self) } else { 0.0 };
        Workspace { shoulder: SVector::from_fn(|r, _| shoulder[self.task_rows[r]]), reach: arm_reach(self), inner_reach }
    }
}

/// A lower bound of the tip's distance from joint 1's origin: the chain of joint origins
/// (and the tip) has fixed segment lengths, so the tip is no closer than the longest segment
/// less all the others.
pub fn arm_inner_reach<const NT: usize, const NM: usize>(model: &Model<NT, NM>) -> f64 {
    let segments = model.joints.iter().skip(1).map(|j| j.xyz.norm()).chain(std::iter::once(model.tip_offset.norm()));
    let (longest, total) = segments.fold((0.0_f64, 0.0), |(l, t), s| (l.max(s), t + s));
    (2.0 * longest - total).max(0.0)
}
