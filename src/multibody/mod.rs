//! The mechanics: the model of the flexible base and the arm, the algorithms over
//! `(model, data, q, qd)` that fill its workspace, and their exact tangents.
//!
//! **The dimension seam.** What differs between the planar system (a 3-DoF base, links in
//! one plane, a 2-D tip) and the spatial one (a 6-DoF base, any serial chain of revolute
//! joints in 3-D, a tip point or some of its rows) stands behind one trait, [`Multibody`]:
//! the kinematics, the mass matrix, the velocity terms, the task terms, their tangents, the
//! springs and the mount's frame. Everything above (the laws, the plant, the closed loop,
//! metrics, recordings, the builders) is written once over it, sized by three constants:
//! `NB` base coordinates, `NT` task rows and `NM` arm joints. They are const generics, not
//! associated constants, because stable Rust cannot size a type by a trait's constant; a
//! model type fixes them through its impl (`planar::Model<NM>: Multibody<3, 2, NM>`) and the
//! front ends choose one combination at run time, once.
//!
//! As in Pinocchio, a model holds the constants and a [`Data`] the buffers the algorithms
//! fill. The full mass matrix is kept as its blocks `H_b`, `H_bm`, `H_m` (what the laws use);
//! forward dynamics solves by the Schur complement of `H_m`. Nothing here allocates.

pub mod mass;
pub mod planar;
pub mod spatial;

use std::fmt::Debug;

use nalgebra::{SMatrix, SVector};

use crate::error::{Error, Result};

pub use mass::{CholeskyFactor, LdlFactor, MassMatrixSolver};

/// A vector over the generalized coordinates, split into the base part (`NB` coordinates)
/// and the arm part (`q_1..q_NM`). Used for `q`, `qd`, `qdd` and generalized forces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coordinates<const NB: usize, const NM: usize> {
    pub base: SVector<f64, NB>,
    pub arm: SVector<f64, NM>,
}

impl<const NB: usize, const NM: usize> Coordinates<NB, NM> {
    /// Total number of generalized coordinates, `NB + NM`.
    pub const LEN: usize = NB + NM;

    pub fn zeros() -> Self {
        Coordinates { base: SVector::zeros(), arm: SVector::zeros() }
    }

    /// Reads `NB + NM` numbers, base first. Panics on a wrong length: callers check sizes.
    pub fn from_slice(values: &[f64]) -> Self {
        Coordinates { base: SVector::from_column_slice(&values[..NB]), arm: SVector::from_column_slice(&values[NB..NB + NM]) }
    }

    /// Writes `NB + NM` numbers, base first.
    pub fn write_to(&self, out: &mut [f64]) {
        out[..NB].copy_from_slice(self.base.as_slice());
        out[NB..NB + NM].copy_from_slice(self.arm.as_slice());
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

    /// Entry `i` of the whole vector (base coordinates first).
    #[inline]
    pub fn get(&self, i: usize) -> f64 {
        if i < NB {
            self.base[i]
        } else {
            self.arm[i - NB]
        }
    }

    /// The unit vector along coordinate `j` (base coordinates first).
    pub fn unit(j: usize) -> Self {
        let mut unit = Self::zeros();
        if j < NB {
            unit.base[j] = 1.0;
        } else {
            unit.arm[j - NB] = 1.0;
        }
        unit
    }
}

/// Position and velocity of the whole system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<const NB: usize, const NM: usize> {
    pub q: Coordinates<NB, NM>,
    pub qd: Coordinates<NB, NM>,
}

impl<const NB: usize, const NM: usize> State<NB, NM> {
    /// At rest, with the given base deflection and arm angles.
    pub fn at_rest(base: SVector<f64, NB>, arm: SVector<f64, NM>) -> Self {
        State { q: Coordinates { base, arm }, qd: Coordinates::zeros() }
    }

    pub fn is_finite(&self) -> bool {
        self.q.is_finite() && self.qd.is_finite()
    }
}

/// Workspace filled by the algorithms: the model's own kinematic buffers `kinematics` and
/// the terms every law reads. Fields are valid after the call that names them; reading one
/// before is reading stale numbers, which is why the algorithms that need others call them
/// (see [`Multibody::compute_all_terms`]).
#[derive(Debug, Clone)]
pub struct Data<K, const NB: usize, const NT: usize, const NM: usize> {
    /// What the model's kinematics keeps (frames, axes, points).
    pub kinematics: K,
    /// End-effector task position `x` (the tracked rows of the tip), inertial frame.
    pub tip: SVector<f64, NT>,
    /// Tip velocity `J qd`.
    pub tip_velocity: SVector<f64, NT>,
    /// Mass matrix blocks: `H = [[H_b, H_bm], [H_bm^T, H_m]]`.
    pub h_b: SMatrix<f64, NB, NB>,
    pub h_bm: SMatrix<f64, NB, NM>,
    pub h_m: SMatrix<f64, NM, NM>,
    /// Velocity terms `C = [C_b; C_m]` (Coriolis and centrifugal; springs not included).
    pub c_b: SVector<f64, NB>,
    pub c_m: SVector<f64, NM>,
    /// Task Jacobian `J = [J_b J_m]`.
    pub j_b: SMatrix<f64, NT, NB>,
    pub j_m: SMatrix<f64, NT, NM>,
    /// `Jdot qd`.
    pub jdot_qd: SVector<f64, NT>,
}

impl<K: Default, const NB: usize, const NT: usize, const NM: usize> Default for Data<K, NB, NT, NM> {
    fn default() -> Self {
        Self::new()
    }
}

impl<K: Default, const NB: usize, const NT: usize, const NM: usize> Data<K, NB, NT, NM> {
    pub fn new() -> Self {
        Data {
            kinematics: K::default(),
            tip: SVector::zeros(),
            tip_velocity: SVector::zeros(),
            h_b: SMatrix::zeros(),
            h_bm: SMatrix::zeros(),
            h_m: SMatrix::zeros(),
            c_b: SVector::zeros(),
            c_m: SVector::zeros(),
            j_b: SMatrix::zeros(),
            j_m: SMatrix::zeros(),
            jdot_qd: SVector::zeros(),
        }
    }
}

impl<K, const NB: usize, const NT: usize, const NM: usize> Data<K, NB, NT, NM> {
    /// Entry `(r, c)` of the whole mass matrix.
    #[inline]
    pub fn mass_matrix_entry(&self, r: usize, c: usize) -> f64 {
        match (r < NB, c < NB) {
            (true, true) => self.h_b[(r, c)],
            (true, false) => self.h_bm[(r, c - NB)],
            (false, true) => self.h_bm[(c, r - NB)],
            (false, false) => self.h_m[(r - NB, c - NB)],
        }
    }

    /// The full `(NB+NM) x (NB+NM)` mass matrix written column-major into `out`.
    pub fn write_mass_matrix(&self, out: &mut [f64]) {
        let n = NB + NM;
        for c in 0..n {
            for r in 0..n {
                out[c * n + r] = self.mass_matrix_entry(r, c);
            }
        }
    }

    /// The full `NT x (NB+NM)` task Jacobian written column-major into `out`.
    pub fn write_jacobian(&self, out: &mut [f64]) {
        for c in 0..NB {
            for r in 0..NT {
                out[NT * c + r] = self.j_b[(r, c)];
            }
        }
        for c in 0..NM {
            for r in 0..NT {
                out[NT * (NB + c) + r] = self.j_m[(r, c)];
            }
        }
    }

    /// Whether the mass matrix blocks are all finite.
    pub fn mass_matrix_is_finite(&self) -> bool {
        self.h_b.iter().chain(self.h_bm.iter()).chain(self.h_m.iter()).all(|v| v.is_finite())
    }
}

/// The derivative of each term of [`Data`] along one direction of the state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TermsTangent<const NB: usize, const NT: usize, const NM: usize> {
    pub tip: SVector<f64, NT>,
    pub tip_velocity: SVector<f64, NT>,
    pub h_b: SMatrix<f64, NB, NB>,
    pub h_bm: SMatrix<f64, NB, NM>,
    pub h_m: SMatrix<f64, NM, NM>,
    pub c_b: SVector<f64, NB>,
    pub c_m: SVector<f64, NM>,
    pub j_b: SMatrix<f64, NT, NB>,
    pub j_m: SMatrix<f64, NT, NM>,
    pub jdot_qd: SVector<f64, NT>,
}

impl<const NB: usize, const NT: usize, const NM: usize> TermsTangent<NB, NT, NM> {
    pub fn zeros() -> Self {
        TermsTangent {
            tip: SVector::zeros(),
            tip_velocity: SVector::zeros(),
            h_b: SMatrix::zeros(),
            h_bm: SMatrix::zeros(),
            h_m: SMatrix::zeros(),
            c_b: SVector::zeros(),
            c_m: SVector::zeros(),
            j_b: SMatrix::zeros(),
            j_m: SMatrix::zeros(),
            jdot_qd: SVector::zeros(),
        }
    }
}

/// The arm's usable workspace in task space as the reach check sees it: every reachable
/// task point lies between `inner_reach` and `reach` from `shoulder` (at zero base
/// deflection), so a reference outside that shell is unreachable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace<const NT: usize> {
    /// The task rows of the first joint's position.
    pub shoulder: SVector<f64, NT>,
    /// Largest distance from the shoulder to the tip, m.
    pub reach: f64,
    /// Smallest distance the arm can fold to, m (0 where no bound is known).
    pub inner_reach: f64,
}

/// One base coordinate as the front ends name it: `x` (m), `th` (rad).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BaseAxis {
    pub name: &'static str,
    /// A rotation (rad) rather than a translation (m).
    pub rotation: bool,
    /// The column of the arm's reaction on this coordinate, with its unit (`F_ext_x_N`).
    pub reaction: &'static str,
}

/// The springs' far end: the point of a larger structure (a station) the base is mounted
/// on, as each dimension describes it. The default, `FIXED`, is the paper's ground.
pub trait MountFrame<const NB: usize>: Copy + Debug + PartialEq + Default + Send + Sync + 'static {
    /// At rest at the origin: the mount frame is the inertial frame.
    const FIXED: Self;

    fn is_finite(&self) -> bool;

    /// The mount `dt` later, moving on with its velocity (how a plant holds it over a step).
    fn moved(&self, dt: f64) -> Self;

    /// The base coordinates' rates of a base at pose `base` (its `q_b`) moving with the mount
    /// (at rest relative to it, as the dampers see it). For a rotating 6-DoF mount they
    /// depend on the base's orientation; the planar mount's do not.
    fn velocity(&self, base: &SVector<f64, NB>) -> SVector<f64, NB>;

    /// Deflection of the base from the mount and its rate, both in the mount's axes: the
    /// springs' frame, where BEDP's `G` and the LQR's base model act.
    fn deflection<const NM: usize>(&self, state: &State<NB, NM>) -> (SVector<f64, NB>, SVector<f64, NB>);

    /// Deflection of the base from the mount and its rate as base coordinates (inertial
    /// axes): `q_b - pose` in the plane; for the 6-DoF mount `J_d^-1` of the deflection and
    /// of its rate, which equal `q_b`'s displacement and `qd_b - velocity` to first order.
    fn inertial_deflection<const NM: usize>(&self, state: &State<NB, NM>) -> (SVector<f64, NB>, SVector<f64, NB>);

    /// A generalized force on the deflection (given in the mount's axes) as one on the base
    /// coordinates at pose `base`: `J_d^T v`, `J_d = d(deflection)/d(q_b)` (the plane's
    /// rotation; the identity on the fixed mount).
    fn to_inertial(&self, base: &SVector<f64, NB>, v: &SVector<f64, NB>) -> SVector<f64, NB>;

    /// `J_d^-1 (Jdot_d qd_b)` at pose `base` and rate `rate` with the mount held still: how
    /// the base coordinates' acceleration differs from the deflection's turned back
    /// (`qdd_b = J_d^-1 d'' - ` this); `None` where the deflection is affine in `q_b` (the
    /// plane, a 6-DoF mount with zero angles). The reaction laws use it to pose the base's
    /// reaction in the deflection's own coordinates.
    fn chart_curvature(&self, base: &SVector<f64, NB>, rate: &SVector<f64, NB>) -> Option<SVector<f64, NB>>;

    /// Generalized forces on the base coordinates at pose `base` (the columns of `m`, such as
    /// `H_bm`'s) as forces on the deflection (the mount's axes): `J_d^-T m`.
    fn rows_to_mount_axes<const C: usize>(&self, base: &SVector<f64, NB>, m: &SMatrix<f64, NB, C>) -> SMatrix<f64, NB, C>;

    /// A matrix over the base coordinates (such as `H_b`) at pose `base` as one over the
    /// deflection (the mount's axes): `J_d^-T M J_d^-1`.
    fn matrix_to_mount_axes(&self, base: &SVector<f64, NB>, m: &SMatrix<f64, NB, NB>) -> SMatrix<f64, NB, NB>;

    /// A base pose given relative to the mount (a deflection in its axes) in the inertial frame.
    fn base_pose(&self, deflection: &SVector<f64, NB>) -> SVector<f64, NB>;

    /// Whether the deflection is a curved chart of the base coordinates on this mount, now or
    /// along a step: `J_d` depends on `q_b` (a 6-DoF mount turned, or turning, out of its
    /// zero angles). A linearisation in `q_b` is then not the one in the deflection carried
    /// over by a constant map (the chart's curvature adds terms of the order of the
    /// deflection and its rate), so the coupled law linearises the loop as seen from the
    /// mount instead. `false` where the deflection is affine in `q_b` (the plane, a 6-DoF
    /// mount at zero angles and not turning).
    fn curves_the_chart(&self) -> bool;

    /// Its numbers, for saved states.
    fn export_plain(&self, out: &mut impl crate::state_io::PlainSink);

    /// What [`MountFrame::export_plain`] wrote; refuses numbers that are not finite.
    fn import_plain(input: &mut crate::state_io::PlainSource) -> Result<Self>;
}

/// How the mount carries task points: a reference given in the mount's frame (a worksite
/// that moves with the station) and its inertial counterpart. `rows` are the task's rows of
/// the tip's position (0 = x, 1 = y, 2 = z; [`Multibody::task_rows`]).
pub trait TaskFrame<const NT: usize> {
    /// A task point, velocity and acceleration given in the mount frame in the inertial
    /// frame. The mount's own acceleration is not an input, so the acceleration holds the
    /// moving frame's terms only.
    fn point_to_inertial(&self, rows: &[usize; NT], p: &SVector<f64, NT>, v: &SVector<f64, NT>, a: &SVector<f64, NT>) -> (SVector<f64, NT>, SVector<f64, NT>, SVector<f64, NT>);

    /// The opposite of [`TaskFrame::point_to_inertial`] for a position.
    fn point_to_mount(&self, rows: &[usize; NT], p: &SVector<f64, NT>) -> SVector<f64, NT>;

    /// A task vector (a difference of points, a velocity) in inertial axes turned into the
    /// mount's axes: `R_m^T v` on the rows.
    fn vector_to_mount_axes(&self, rows: &[usize; NT], v: &SVector<f64, NT>) -> SVector<f64, NT>;
}

/// One model of the flexible-base system: its constants and the algorithms over them. See
/// the module's header for the seam it is.
pub trait Multibody<const NB: usize, const NT: usize, const NM: usize>: Clone + Debug + PartialEq + Send + Sync + Sized + 'static {
    /// The kinematic buffers of [`Data`].
    type Kinematics: Clone + Debug + Default + Send + Sync + 'static;
    /// The springs' far end.
    type Mount: MountFrame<NB> + TaskFrame<NT>;
    /// The parameter set the model is built from.
    type Params: Clone + Debug + PartialEq;
    /// What the tangents of all directions at one configuration share.
    type TangentCache;
    /// How the model factors its mass matrix for solves.
    type MassFactor: MassMatrixSolver<NB, NM>;
    /// Whether the laws that only report the health of `H_bm S` take its eigenvalues from
    /// the crate's compact routine ([`crate::linalg::eigen::symmetric_eigenvalues_ql`], the
    /// same figures to rounding, at about half the cost) rather than nalgebra's, whose bits
    /// the planar model's published runs are pinned to.
    const COMPACT_HEALTH_EIGENVALUES: bool = false;

    /// Validates `params` and builds the model (an arm of `NM` joints, `NT` task rows).
    fn from_params(params: &Self::Params) -> Result<Self>;

    /// The parameters this model was built from.
    fn params(&self) -> Self::Params;

    /// The arm joints' stated limits (a missing one: none of that kind), when the arm states
    /// any; the run reports against them and never enforces them. The planar arm has none.
    fn joint_limits(&self) -> Option<[crate::params::spatial::JointLimits; NM]> {
        None
    }

    /// The base coordinates as the front ends name them.
    fn base_axes() -> [BaseAxis; NB];

    /// The task rows' names (`x`, `y`, `z`).
    fn task_axes(&self) -> [&'static str; NT];

    /// The task rows as indices of the tip's position (0 = x, 1 = y, 2 = z).
    fn task_rows(&self) -> [usize; NT];

    /// Refuses a mount this model cannot stand on or carry its task with (the mount's
    /// numbers' finiteness is checked before). The planar mount takes any finite pose; the
    /// 6-DoF mount refuses a tilt near its chain's singularity and, for a task of fewer than
    /// three rows, a mount turned or turning out of the tracked rows' span.
    fn check_mount(&self, _mount: &Self::Mount) -> Result<()> {
        Ok(())
    }

    /// Positions, frames and the tip at configuration `q`.
    fn compute_kinematics(&self, data: &mut Data<Self::Kinematics, NB, NT, NM>, q: &Coordinates<NB, NM>);

    /// `H_b`, `H_bm`, `H_m` at the configuration of the last kinematics.
    fn compute_mass_matrix(&self, data: &mut Data<Self::Kinematics, NB, NT, NM>);

    /// `C(q, qd)` at the configuration of the last kinematics.
    fn compute_velocity_terms(&self, data: &mut Data<Self::Kinematics, NB, NT, NM>, qd: &Coordinates<NB, NM>);

    /// `J`, `Jdot qd` and the tip velocity at the configuration of the last kinematics.
    fn compute_task_terms(&self, data: &mut Data<Self::Kinematics, NB, NT, NM>, qd: &Coordinates<NB, NM>);

    /// Kinematics, `H` and `C`: what forward dynamics needs (an integrator's stage).
    fn compute_dynamics_terms(&self, data: &mut Data<Self::Kinematics, NB, NT, NM>, state: &State<NB, NM>) {
        self.compute_kinematics(data, &state.q);
        self.compute_mass_matrix(data);
        self.compute_velocity_terms(data, &state.qd);
    }

    /// Kinematics, `H`, `C`, `J` and `Jdot qd`: everything the controller needs, in one call.
    fn compute_all_terms(&self, data: &mut Data<Self::Kinematics, NB, NT, NM>, state: &State<NB, NM>) {
        self.compute_kinematics(data, &state.q);
        self.compute_mass_matrix(data);
        self.compute_velocity_terms(data, &state.qd);
        self.compute_task_terms(data, &state.qd);
    }

    /// What the tangents at `data`'s configuration share (after `compute_all_terms`).
    fn tangent_cache(&self, data: &Data<Self::Kinematics, NB, NT, NM>) -> Self::TangentCache;

    /// The derivative of every term of `data` (filled by `compute_all_terms` at `(q, qd)`)
    /// along `(dq, dqd)`.
    fn terms_tangent(&self, data: &Data<Self::Kinematics, NB, NT, NM>, cache: &Self::TangentCache, qd: &Coordinates<NB, NM>, dq: &Coordinates<NB, NM>, dqd: &Coordinates<NB, NM>) -> TermsTangent<NB, NT, NM>;

    /// `d(H qdd + C)` along `(dq, dqd)` at fixed `qdd` (the tangent of inverse dynamics), with
    /// `data` as [`Multibody::compute_dynamics_terms`] left it at `(q, qd)`. By default from
    /// [`Multibody::terms_tangent`]; a model may differentiate its Newton-Euler pass directly.
    fn inverse_dynamics_tangent(&self, data: &Data<Self::Kinematics, NB, NT, NM>, qd: &Coordinates<NB, NM>, qdd: &Coordinates<NB, NM>, dq: &Coordinates<NB, NM>, dqd: &Coordinates<NB, NM>) -> Coordinates<NB, NM> {
        let cache = self.tangent_cache(data);
        let t = self.terms_tangent(data, &cache, qd, dq, dqd);
        Coordinates { base: t.c_b + t.h_b * qdd.base + t.h_bm * qdd.arm, arm: t.c_m + t.h_bm.transpose() * qdd.base + t.h_m * qdd.arm }
    }

    /// [`Multibody::terms_tangent`] along coordinate `j` of `q` (`dq = e_j`, `dqd = 0`), the
    /// columns a linearisation asks for: a model may compute them faster than a general direction.
    fn coordinate_tangent(&self, data: &Data<Self::Kinematics, NB, NT, NM>, cache: &Self::TangentCache, qd: &Coordinates<NB, NM>, j: usize) -> TermsTangent<NB, NT, NM> {
        self.terms_tangent(data, cache, qd, &Coordinates::unit(j), &Coordinates::zeros())
    }

    /// [`Multibody::terms_tangent`] along coordinate `j` of `qd` (`dq = 0`, `dqd = e_j`).
    fn rate_tangent(&self, data: &Data<Self::Kinematics, NB, NT, NM>, cache: &Self::TangentCache, qd: &Coordinates<NB, NM>, j: usize) -> TermsTangent<NB, NT, NM> {
        self.terms_tangent(data, cache, qd, &Coordinates::zeros(), &Coordinates::unit(j))
    }

    /// `K_b` as a matrix over the springs' (the mount's) axes.
    fn stiffness_matrix(&self) -> SMatrix<f64, NB, NB>;

    /// `D_b` as a matrix over the springs' axes.
    fn damping_matrix(&self) -> SMatrix<f64, NB, NB>;

    /// Whether `K_b` is positive definite (the Riccati laws weigh the base's deflection with it).
    fn stiffness_is_positive_definite(&self) -> bool;

    /// `K_b` and `D_b` as the base's coordinates feel them at `state` on `mount`:
    /// `J_d^T K_b J_d` and `J_d^T D_b J_d` (exact in the plane, where the deflection is affine
    /// in `q_b`; for the 6-DoF mount the curvature of the deflection's angles, the load times
    /// `d J_d / d q_b`, first order in the deflection, is neglected).
    fn springs_in_inertial_axes(&self, state: &State<NB, NM>, mount: &Self::Mount) -> (SMatrix<f64, NB, NB>, SMatrix<f64, NB, NB>);

    /// The load `K_b d + D_b d'` of the springs and dampers on the deflection `d` from the
    /// mount, in the inertial frame: the generalized force they exert on the base is its negative.
    fn base_spring_force(&self, state: &State<NB, NM>, mount: &Self::Mount) -> SVector<f64, NB>;

    /// The exact tangent of [`Multibody::base_spring_force`] along the base's `(dq_b, dqd_b)`
    /// and the mount's pose and velocity (`dmount`'s fields, read as a direction).
    fn base_spring_force_tangent(&self, state: &State<NB, NM>, mount: &Self::Mount, dq_b: &SVector<f64, NB>, dqd_b: &SVector<f64, NB>, dmount: &Self::Mount) -> SVector<f64, NB>;

    /// Spring energy `1/2 d^T K_b d` of the deflection `d` from the mount.
    fn spring_energy(&self, state: &State<NB, NM>, mount: &Self::Mount) -> f64;

    /// What the springs and dampers put on the mount, in the inertial frame: planar
    /// `(F_x, F_y, M_z)`, spatial `(F, M)` with the moment about the mount's origin.
    fn mount_reaction(&self, state: &State<NB, NM>, mount: &Self::Mount) -> SVector<f64, NB>;

    /// The size of a deflection (in the mount's axes): its translation (m) and its rotation
    /// (rad), what the metrics report and the divergence bounds limit.
    fn deflection_size(deflection: &SVector<f64, NB>) -> (f64, f64);

    /// The usable workspace for the reach check.
    fn workspace(&self) -> Workspace<NT>;
}

/// The [`Data`] of model type `M`.
pub type DataOf<M, const NB: usize, const NT: usize, const NM: usize> = Data<<M as Multibody<NB, NT, NM>>::Kinematics, NB, NT, NM>;

/// Solves `H qdd = rhs` with the blocks in `data`, by the model's factorisation of the mass
/// matrix (fixed-size, so nothing allocates).
pub fn solve_mass_matrix<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(data: &DataOf<M, NB, NT, NM>, rhs: &Coordinates<NB, NM>) -> Result<Coordinates<NB, NM>> {
    Ok(M::MassFactor::factor(data)?.solve(rhs))
}

/// Smallest Cholesky pivot of the mass matrix, relative to its largest diagonal entry,
/// that a model accepts (about the reciprocal of the condition number).
pub const MIN_RELATIVE_PIVOT: f64 = 1e-14;

/// Refuses numbers that are each in range but together give an unusable plant: the mass
/// matrix at `q = 0` must be finite and positive definite with pivots no smaller than
/// [`MIN_RELATIVE_PIVOT`] of its largest diagonal entry (else forward dynamics would divide
/// by rounding noise). `what` names the parameters in the messages.
pub fn check_usable<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, what: &str) -> Result<()> {
    let mut data = Data::<M::Kinematics, NB, NT, NM>::new();
    model.compute_kinematics(&mut data, &Coordinates::zeros());
    model.compute_mass_matrix(&mut data);
    if !data.mass_matrix_is_finite() {
        return Err(Error::NonFinite { name: "mass matrix at q = 0".into() });
    }
    let not_pd = || Error::NotPositiveDefinite { what: format!("mass matrix at q = 0 ({what})") };
    let factor = M::MassFactor::factor(&data).map_err(|_| not_pd())?;
    let largest = data.h_b.diagonal().iter().chain(data.h_m.diagonal().iter()).fold(0.0_f64, |a, v| a.max(*v));
    let smallest_pivot = factor.smallest_pivot();
    if smallest_pivot.is_nan() || smallest_pivot < MIN_RELATIVE_PIVOT * largest {
        return Err(Error::InvalidParameter {
            name: "system".into(),
            reason: format!("mass matrix at q = 0 is numerically singular (pivot {} against diagonal {}): {what} too far apart", crate::error::g(smallest_pivot), crate::error::g(largest)),
        });
    }
    Ok(())
}

/// Joint accelerations of the plant: `H qdd = [f_base - K_b d - D_b d'; tau] - C`, with `d`
/// the base's deflection from the `mount` (`q_b` itself for the fixed mount). `f_base` is an
/// external generalized force on the base (planar: `(F_x, F_y, M_z)` at its root, inertial
/// frame). Fills `data` with kinematics, `H` and `C` (not `J`).
pub fn forward_dynamics<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(
    model: &M,
    data: &mut DataOf<M, NB, NT, NM>,
    state: &State<NB, NM>,
    tau: &SVector<f64, NM>,
    f_base: &SVector<f64, NB>,
    mount: &M::Mount,
) -> Result<Coordinates<NB, NM>> {
    // A NaN here would otherwise surface as a misleading "not positive definite".
    if !(state.is_finite() && tau.iter().chain(f_base.iter()).all(|v| v.is_finite()) && mount.is_finite()) {
        return Err(Error::NonFinite { name: "plant state or input".into() });
    }
    model.compute_dynamics_terms(data, state);
    accelerations_from_terms(model, data, state, tau, f_base, mount)
}

/// The second half of [`forward_dynamics`]: `data` must already hold `H` and `C` at
/// `state` (e.g. after the controller's `compute_all_terms`), so they are not recomputed.
pub fn accelerations_from_terms<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(
    model: &M,
    data: &DataOf<M, NB, NT, NM>,
    state: &State<NB, NM>,
    tau: &SVector<f64, NM>,
    f_base: &SVector<f64, NB>,
    mount: &M::Mount,
) -> Result<Coordinates<NB, NM>> {
    let rhs = Coordinates { base: f_base - model.base_spring_force(state, mount) - data.c_b, arm: tau - data.c_m };
    solve_mass_matrix::<M, NB, NT, NM>(data, &rhs)
}

/// A direction of the plant's state and inputs: the knowns of a directional derivative of
/// the forward dynamics (`dmount`'s pose and velocity read as a direction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsDirection<Mt, const NB: usize, const NM: usize> {
    pub state: State<NB, NM>,
    pub tau: SVector<f64, NM>,
    pub base_force: SVector<f64, NB>,
    pub mount: Mt,
}

/// The exact directional derivative of [`forward_dynamics`] at `state` (with `qdd` its
/// accelerations there) along `direction`: from `H qdd + C = [f_base - S; tau]`,
/// `d qdd = H^-1 ([d f_base - dS; d tau] - d(H qdd + C))`, with `d(H qdd + C)` the chain's
/// [`Multibody::inverse_dynamics_tangent`] and `dS` [`Multibody::base_spring_force_tangent`]. `data`
/// must hold the kinematics, `H` and `C` at `state` ([`Multibody::compute_dynamics_terms`]) and `factor` its mass
/// matrix's factorisation. No finite differences, nothing allocated.
pub fn forward_dynamics_tangent<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(
    model: &M,
    data: &DataOf<M, NB, NT, NM>,
    factor: &M::MassFactor,
    state: &State<NB, NM>,
    mount: &M::Mount,
    qdd: &Coordinates<NB, NM>,
    direction: &DynamicsDirection<M::Mount, NB, NM>,
) -> Coordinates<NB, NM> {
    let d_inverse = model.inverse_dynamics_tangent(data, &state.qd, qdd, &direction.state.q, &direction.state.qd);
    let d_springs = model.base_spring_force_tangent(state, mount, &direction.state.q.base, &direction.state.qd.base, &direction.mount);
    factor.solve(&Coordinates { base: direction.base_force - d_springs - d_inverse.base, arm: direction.tau - d_inverse.arm })
}

/// Base energy `E_b = 1/2 qd_b^T H_b qd_b + 1/2 q_b^T K_b q_b` (eq 25), with `H_b` from
/// `data` (current configuration). On a moving mount it is the energy of the base's
/// vibration relative to the mount: `qd_b` is the rate relative to the mount and `q_b` the
/// deflection from it (for the fixed mount, the paper's `E_b` exactly).
pub fn base_energy<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, data: &DataOf<M, NB, NT, NM>, state: &State<NB, NM>, mount: &M::Mount) -> f64 {
    let rate = state.qd.base - mount.velocity(&state.q.base);
    0.5 * rate.dot(&(data.h_b * rate)) + model.spring_energy(state, mount)
}

/// Kinetic energy `1/2 qd^T H qd`, with `H` from `data`.
pub fn kinetic_energy<K, const NB: usize, const NT: usize, const NM: usize>(data: &Data<K, NB, NT, NM>, qd: &Coordinates<NB, NM>) -> f64 {
    0.5 * (qd.base.dot(&(data.h_b * qd.base)) + 2.0 * qd.base.dot(&(data.h_bm * qd.arm)) + qd.arm.dot(&(data.h_m * qd.arm)))
}

/// Kinetic (inertial frame) plus spring energy of the whole system.
pub fn total_energy<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, data: &DataOf<M, NB, NT, NM>, state: &State<NB, NM>, mount: &M::Mount) -> f64 {
    kinetic_energy(data, &state.qd) + model.spring_energy(state, mount)
}

/// The tip's task position at configuration `q` by forward kinematics (a fresh workspace).
pub fn tip_position<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M, q: &Coordinates<NB, NM>) -> SVector<f64, NT> {
    let mut data = Data::<M::Kinematics, NB, NT, NM>::new();
    model.compute_kinematics(&mut data, q);
    data.tip
}
