//! Helpers shared by the integration tests: a deterministic PRNG, made-up valid models of
//! other arm sizes, random states, an independent forward kinematics, a reference RK4 and a
//! few dense-matrix conversions. Each test binary uses a different subset.
#![allow(dead_code)]

use fbrms::multibody::planar::{Mount, compute_mass_matrix, forward_dynamics, Coordinates, Data, Model, State};
use fbrms::params::{BodyParams, SystemParams};
use nalgebra::{DMatrix, DVector, SVector, Vector2, Vector3};

/// SplitMix64: tiny, deterministic, good enough to spread test points.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    pub fn vector<const N: usize>(&mut self, half_width: f64) -> SVector<f64, N> {
        SVector::from_fn(|_, _| self.range(-half_width, half_width))
    }
}

/// Made-up but physical parameters for an arm of `n` links (masses, inertias and lengths
/// all different, so that no symmetry hides an index bug).
pub fn made_up_params(n: usize) -> SystemParams {
    let links = (0..n)
        .map(|i| {
            let length = 1.1 + 0.37 * i as f64;
            BodyParams { mass: 20.0 + 13.0 * i as f64, inertia: 3.0 + 2.5 * i as f64, length, com: length * (0.35 + 0.1 * i as f64) }
        })
        .collect();
    SystemParams {
        base: BodyParams { mass: 310.0, inertia: 41.0, length: 0.8, com: 0.3 },
        links,
        base_stiffness: [1200.0, 900.0, 6000.0],
        base_damping: [0.0, 0.0, 0.0],
    }
}

/// A state with base deflections of a few centimetres / tens of mrad, arbitrary arm angles
/// and velocities of order one.
pub fn random_state<const NM: usize>(rng: &mut Rng) -> State<NM> {
    State {
        q: Coordinates { base: Vector3::new(rng.range(-0.05, 0.05), rng.range(-0.05, 0.05), rng.range(-0.05, 0.05)), arm: rng.vector(std::f64::consts::PI) },
        qd: Coordinates { base: rng.vector(0.5), arm: rng.vector(1.0) },
    }
}

/// All `3 + NM` coordinates as one dense vector, base first.
pub fn to_dvector<const NM: usize>(c: &Coordinates<NM>) -> DVector<f64> {
    DVector::from_iterator(3 + NM, c.base.iter().chain(c.arm.iter()).copied())
}

pub fn from_dvector<const NM: usize>(v: &DVector<f64>) -> Coordinates<NM> {
    Coordinates::from_slice(v.as_slice())
}

/// The full mass matrix from the blocks in `data`, via the core's column-major writer.
pub fn mass_matrix<const NM: usize>(data: &Data<NM>) -> DMatrix<f64> {
    let n = 3 + NM;
    let mut buf = vec![0.0; n * n];
    data.write_mass_matrix(&mut buf);
    DMatrix::from_column_slice(n, n, &buf)
}

/// The full `2 x (3+NM)` task Jacobian from `data`.
pub fn jacobian<const NM: usize>(data: &Data<NM>) -> DMatrix<f64> {
    let mut buf = vec![0.0; 2 * (3 + NM)];
    data.write_jacobian(&mut buf);
    DMatrix::from_column_slice(2, 3 + NM, &buf)
}

/// Mass matrix at `q` from the core.
pub fn core_mass_matrix<const NM: usize>(model: &Model<NM>, q: &Coordinates<NM>) -> DMatrix<f64> {
    let mut data = Data::new();
    fbrms::multibody::planar::compute_kinematics(model, &mut data, q);
    compute_mass_matrix(model, &mut data);
    mass_matrix(&data)
}

/// Where each body is, computed here from the chain's definition (not the core's code):
/// centres of mass, absolute body angles, and the tip.
pub struct Pose {
    pub com: Vec<Vector2<f64>>,
    pub angle: Vec<f64>,
    pub tip: Vector2<f64>,
}

pub fn pose<const NM: usize>(model: &Model<NM>, q: &Coordinates<NM>) -> Pose {
    let bodies = std::iter::once(&model.base).chain(model.links.iter());
    let mut origin = Vector2::new(q.base[0], q.base[1]);
    let mut angle = 0.0;
    let mut com = Vec::new();
    let mut angles = Vec::new();
    for (i, b) in bodies.enumerate() {
        angle += if i == 0 { q.base[2] } else { q.arm[i - 1] };
        let dir = Vector2::new(angle.cos(), angle.sin());
        com.push(origin + dir * b.com);
        angles.push(angle);
        origin += dir * b.length;
    }
    Pose { com, angle: angles, tip: origin }
}

/// Kinetic energy from body velocities, by central differences of the pose along `qd`
/// (exact for the angles, which are linear in `q`; O(eps^2) for the centres of mass).
pub fn kinetic_energy_from_bodies<const NM: usize>(model: &Model<NM>, q: &Coordinates<NM>, qd: &Coordinates<NM>) -> f64 {
    let eps = 1e-5;
    let plus = pose(model, &q.add_scaled(eps, qd));
    let minus = pose(model, &q.add_scaled(-eps, qd));
    let bodies: Vec<_> = std::iter::once(&model.base).chain(model.links.iter()).collect();
    let mut t = 0.0;
    for (i, b) in bodies.iter().enumerate() {
        let v = (plus.com[i] - minus.com[i]) / (2.0 * eps);
        let w = (plus.angle[i] - minus.angle[i]) / (2.0 * eps);
        t += 0.5 * b.mass * v.norm_squared() + 0.5 * b.inertia * w * w;
    }
    t
}

/// Classical RK4 over the core's `forward_dynamics`, torque and base force held, written
/// out in the textbook form (independent of `Simulation`'s arrangement of the stages).
pub fn rk4_step<const NM: usize>(model: &Model<NM>, data: &mut Data<NM>, s: &State<NM>, tau: &SVector<f64, NM>, f_base: &Vector3<f64>, h: f64) -> State<NM> {
    let mut f = |x: &State<NM>| -> (Coordinates<NM>, Coordinates<NM>) { (x.qd, forward_dynamics(model, data, x, tau, f_base, &Mount::FIXED).expect("plant evaluates")) };
    let shift = |x: &State<NM>, k: &(Coordinates<NM>, Coordinates<NM>), c: f64| State { q: x.q.add_scaled(c, &k.0), qd: x.qd.add_scaled(c, &k.1) };
    let k1 = f(s);
    let k2 = f(&shift(s, &k1, h / 2.0));
    let k3 = f(&shift(s, &k2, h / 2.0));
    let k4 = f(&shift(s, &k3, h));
    let combine = |a: &Coordinates<NM>, b: &Coordinates<NM>, c: &Coordinates<NM>, d: &Coordinates<NM>| {
        let mut sum = *a;
        sum = sum.add_scaled(2.0, b);
        sum = sum.add_scaled(2.0, c);
        sum.add_scaled(1.0, d)
    };
    let dq = combine(&k1.0, &k2.0, &k3.0, &k4.0);
    let dqd = combine(&k1.1, &k2.1, &k3.1, &k4.1);
    State { q: s.q.add_scaled(h / 6.0, &dq), qd: s.qd.add_scaled(h / 6.0, &dqd) }
}

/// Relative difference of two matrices in the Frobenius norm.
pub fn rel_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
}

/// The scenario's arm with link 2 split in two halves, folded enough for the figure-eight.
pub const FOUR_LINKS: &str = r#"{
  "system": {"links": [
      {"mass": 55.67, "inertia": 49.52, "length": 2.08, "com": 1.04},
      {"mass": 91.93, "inertia": 74.91, "length": 1.04, "com": 0.52},
      {"mass": 91.93, "inertia": 74.91, "length": 1.04, "com": 0.39},
      {"mass": 456.53, "inertia": 80.11, "length": 0.862, "com": 0.475}]},
  "gains": {"joint_damping": [195.0, 130.0, 130.0, 104.0]},
  "initial_arm_angles": [-0.8, 1.2, 0.3, -1.2]}"#;
