//! The spatial model against independent computations: `H` from the bodies' kinetic energy,
//! `C` from the Lagrangian identity, `J` and `Jdot qd` from differences of the tip, every
//! tangent from central differences of the terms, energy conservation of the passive
//! plant, SCENARIO-3D's start numbers, `planar6` against the planar model, and the refusal
//! of bad parameters.

use fbrms::multibody::spatial::tangent::{coordinate_tangent, inverse_dynamics_tangent, rate_tangent, terms_tangent, TangentCache, TermsTangent};
use fbrms::multibody::spatial::{
    self, arm_reach, base_energy, compute_all_terms, compute_dynamics_terms, compute_kinematics, compute_mass_matrix, compute_task_terms, compute_velocity_terms, forward_dynamics,
    kinetic_energy, shoulder, total_energy, Coordinates, Data, JointParams, Model,
    Mount, SpatialBodyParams, SpatialSystemParams, State, N_B,
};
use nalgebra::{DMatrix, DVector, Matrix3, SVector, Vector3, Vector6};

/// A small deterministic generator (xorshift64*), so the tests need nothing else.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn vector3(&mut self, scale: f64) -> [f64; 3] {
        [self.uniform(-scale, scale), self.uniform(-scale, scale), self.uniform(-scale, scale)]
    }
}

fn rotation_from(rng: &mut Rng) -> Matrix3<f64> {
    let axis = Vector3::from(rng.vector3(1.0)).normalize();
    nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), rng.uniform(-3.0, 3.0)).into_inner()
}

/// A body with a general (rotated, physical) inertia and an off-axis centre of mass.
fn random_body(rng: &mut Rng) -> SpatialBodyParams {
    let mass = rng.uniform(5.0, 80.0);
    // Principal moments that satisfy the triangle inequality.
    let (a, b) = (rng.uniform(0.5, 5.0), rng.uniform(0.5, 5.0));
    let c = rng.uniform((a - b).abs() + 0.1, a + b);
    let r = rotation_from(rng);
    let i = r * Matrix3::from_diagonal(&Vector3::new(a, b, c)) * r.transpose();
    SpatialBodyParams { mass, com: rng.vector3(0.4), inertia: [i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)]] }
}

/// An arm of `nm` joints with general axes, rotated joint frames, some massless joints, a
/// general base body and full (non-diagonal) base stiffness and damping.
fn random_system(nm: usize, task: &str, seed: u64) -> SpatialSystemParams {
    let mut rng = Rng::new(seed);
    let joints = (0..nm)
        .map(|i| JointParams {
            xyz: { let mut v = rng.vector3(0.5); v[0] += 0.8; v },
            rpy: rng.vector3(1.5),
            axis: rng.vector3(1.0),
            body: if i == 1 { None } else { Some(random_body(&mut rng)) },
            limits: None,
        })
        .collect();
    let spd = |rng: &mut Rng, scale: f64| {
        let m = DMatrix::from_fn(6, 6, |_, _| rng.uniform(-1.0, 1.0));
        let s = (&m * m.transpose()) * scale + DMatrix::identity(6, 6) * scale;
        std::array::from_fn(|r| std::array::from_fn(|c| s[(r, c)]))
    };
    let mut base = random_body(&mut rng);
    base.mass = 300.0;
    SpatialSystemParams {
        base,
        joints,
        tip_offset: rng.vector3(0.6),
        task: task.into(),
        base_stiffness: [1000.0; 6],
        base_damping: [10.0; 6],
        base_stiffness_matrix: Some(spd(&mut rng, 2000.0)),
        base_damping_matrix: Some(spd(&mut rng, 20.0)),
    }
}

fn random_state<const NM: usize>(rng: &mut Rng) -> State<NM> {
    let mut s = State { q: Coordinates::zeros(), qd: Coordinates::zeros() };
    for i in 0..3 {
        s.q.base[i] = rng.uniform(-1.0, 1.0);
        s.q.base[3 + i] = rng.uniform(-1.0, 1.0);
    }
    for i in 0..N_B {
        s.qd.base[i] = rng.uniform(-1.0, 1.0);
    }
    for i in 0..NM {
        s.q.arm[i] = rng.uniform(-3.0, 3.0);
        s.qd.arm[i] = rng.uniform(-1.5, 1.5);
    }
    s
}

fn random_direction<const NM: usize>(rng: &mut Rng) -> Coordinates<NM> {
    let mut c = Coordinates::zeros();
    for i in 0..N_B + NM {
        let v = rng.uniform(-1.0, 1.0);
        if i < N_B {
            c.base[i] = v;
        } else {
            c.arm[i - N_B] = v;
        }
    }
    c
}

fn terms<const NT: usize, const NM: usize>(model: &Model<NT, NM>, state: &State<NM>) -> Data<NT, NM> {
    let mut data = Data::new();
    compute_all_terms(model, &mut data, state);
    data
}

fn full_h<const NT: usize, const NM: usize>(d: &Data<NT, NM>) -> DMatrix<f64> {
    DMatrix::from_fn(N_B + NM, N_B + NM, |r, c| d.mass_matrix_entry(r, c))
}

fn full_c<const NT: usize, const NM: usize>(d: &Data<NT, NM>) -> DVector<f64> {
    DVector::from_iterator(N_B + NM, d.c_b.iter().chain(d.c_m.iter()).copied())
}

fn full_j<const NT: usize, const NM: usize>(d: &Data<NT, NM>) -> DMatrix<f64> {
    DMatrix::from_fn(NT, N_B + NM, |r, c| if c < N_B { d.j_b[(r, c)] } else { d.j_m[(r, c - N_B)] })
}

fn to_dvector<const NM: usize>(c: &Coordinates<NM>) -> DVector<f64> {
    DVector::from_iterator(N_B + NM, c.base.iter().chain(c.arm.iter()).copied())
}

/// `|a - b| / max(|b|, floor)` in the Frobenius norm.
fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>, floor: f64) -> f64 {
    (a - b).norm() / b.norm().max(floor)
}

fn dvec<const N: usize>(v: &SVector<f64, N>) -> DMatrix<f64> {
    DMatrix::from_column_slice(N, 1, v.as_slice())
}

/// A massive body's mass, inertia about its centre of mass (own axes), world centre of mass
/// and world rotation.
type BodyPose = (f64, Matrix3<f64>, Vector3<f64>, Matrix3<f64>);

/// The world pose of every massive body.
fn body_poses<const NT: usize, const NM: usize>(model: &Model<NT, NM>, q: &Coordinates<NM>) -> Vec<BodyPose> {
    let mut data = Data::<NT, NM>::new();
    compute_kinematics(model, &mut data, q);
    let k = &data.kinematics;
    let mut out = vec![(model.base.mass, model.base.inertia, k.base_position + k.base_rotation * model.base.com, k.base_rotation)];
    for (i, j) in model.joints.iter().enumerate() {
        if let Some(b) = &j.body {
            out.push((b.mass, b.inertia, k.joint_position[i] + k.joint_rotation[i] * b.com, k.joint_rotation[i]));
        }
    }
    out
}

/// Kinetic energy summed over the bodies, with each body's velocity and angular velocity
/// from central differences of its pose along `qd`.
fn kinetic_energy_from_bodies<const NT: usize, const NM: usize>(model: &Model<NT, NM>, q: &Coordinates<NM>, qd: &Coordinates<NM>) -> f64 {
    let h = 1e-6;
    let plus = body_poses(model, &q.add_scaled(h, qd));
    let minus = body_poses(model, &q.add_scaled(-h, qd));
    let here = body_poses(model, q);
    let mut t = 0.0;
    for ((p, m), c) in plus.iter().zip(minus.iter()).zip(here.iter()) {
        let v = (p.2 - m.2) / (2.0 * h);
        let rdot = (p.3 - m.3) / (2.0 * h);
        let w_skew = rdot * c.3.transpose();
        let w = Vector3::new(w_skew[(2, 1)] - w_skew[(1, 2)], w_skew[(0, 2)] - w_skew[(2, 0)], w_skew[(1, 0)] - w_skew[(0, 1)]) * 0.5;
        let inertia_world = c.3 * c.1 * c.3.transpose();
        t += 0.5 * c.0 * v.norm_squared() + 0.5 * w.dot(&(inertia_world * w));
    }
    t
}

fn spatial7() -> Model<3, 7> {
    Model::new(&spatial::spatial7()).unwrap()
}

fn planar6() -> Model<2, 3> {
    Model::new(&spatial::planar6()).unwrap()
}

fn general5() -> Model<3, 5> {
    Model::new(&random_system(5, "xyz", 11)).unwrap()
}

fn general4() -> Model<2, 4> {
    Model::new(&random_system(4, "xz", 12)).unwrap()
}

/// Runs `check` on the four test systems.
macro_rules! for_each_system {
    ($check:ident) => {
        $check(&spatial7(), 1);
        $check(&planar6(), 2);
        $check(&general5(), 3);
        $check(&general4(), 4);
    };
}

const STATES: usize = 12;

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    fn check<const NT: usize, const NM: usize>(model: &Model<NT, NM>, seed: u64) {
        let mut rng = Rng::new(seed);
        for _ in 0..STATES {
            let h = full_h(&terms(model, &random_state::<NM>(&mut rng)));
            let asym = (&h - h.transpose()).norm() / h.norm();
            assert!(asym == 0.0, "H not symmetric: {asym:e}");
            let min = h.clone().symmetric_eigen().eigenvalues.min();
            assert!(min > 0.0, "H has eigenvalue {min}");
        }
    }
    for_each_system!(check);
}

/// The separate algorithms, the fused one and `compute_all_terms` give the same numbers;
/// the energies and the column-major writers agree with the dense matrices.
#[test]
fn separate_and_fused_algorithms_agree() {
    fn check<const NT: usize, const NM: usize>(model: &Model<NT, NM>, seed: u64) {
        let mut rng = Rng::new(seed);
        let n = N_B + NM;
        for _ in 0..STATES {
            let s = random_state::<NM>(&mut rng);
            let all = terms(model, &s);
            let mut d = Data::new();
            compute_kinematics(model, &mut d, &s.q);
            compute_velocity_terms(model, &mut d, &s.qd);
            compute_task_terms(model, &mut d, &s.qd);
            compute_mass_matrix(model, &mut d);
            let mut fused = Data::new();
            compute_dynamics_terms(model, &mut fused, &s);
            for (a, b) in term_list(&all).iter().zip(term_list(&d).iter()) {
                assert!(rel(b, a, 1e-300) < 1e-15, "separate calls differ");
            }
            let (a, b) = (term_list(&all), term_list(&fused));
            for i in [0, 2, 3, 4, 5, 6] {
                assert!(rel(&b[i], &a[i], 1e-300) < 1e-15, "fused {} differs", TERM_NAMES[i]);
            }
            let h = full_h(&all);
            let qd = to_dvector(&s.qd);
            let springs = 0.5 * s.q.base.dot(&(model.stiffness * s.q.base));
            let qdb = DVector::from_column_slice(s.qd.base.as_slice());
            let eb = 0.5 * qdb.dot(&(h.view((0, 0), (6, 6)) * &qdb)) + springs;
            assert!((base_energy(model, &all, &s, &Mount::FIXED) - eb).abs() <= 1e-13 * eb);
            let t = 0.5 * qd.dot(&(&h * &qd));
            assert!((kinetic_energy(&all, &s.qd) - t).abs() <= 1e-13 * t);
            assert!((total_energy(model, &all, &s, &Mount::FIXED) - t - springs).abs() <= 1e-13 * (t + springs));
            let mut written = vec![0.0; n * n];
            all.write_mass_matrix(&mut written);
            assert_eq!(DMatrix::from_column_slice(n, n, &written), h);
            let mut written = vec![0.0; NT * n];
            all.write_jacobian(&mut written);
            assert_eq!(DMatrix::from_column_slice(NT, n, &written), full_j(&all));
        }
    }
    for_each_system!(check);
}

/// `H_ij` by polarization of the bodies' kinetic energy: exact for a quadratic form, so the
/// only error is the difference quotient of the body poses.
#[test]
fn mass_matrix_is_the_hessian_of_the_bodies_kinetic_energy() {
    fn check<const NT: usize, const NM: usize>(model: &Model<NT, NM>, seed: u64) {
        let mut rng = Rng::new(seed);
        let n = N_B + NM;
        let mut worst: f64 = 0.0;
        for _ in 0..4 {
            let s = random_state::<NM>(&mut rng);
            let t = |qd: &Coordinates<NM>| kinetic_energy_from_bodies(model, &s.q, qd);
            let mut hess = DMatrix::zeros(n, n);
            for i in 0..n {
                let ei = Coordinates::unit(i);
                hess[(i, i)] = 2.0 * t(&ei);
                for j in 0..i {
                    let ej = Coordinates::unit(j);
                    let v = t(&ei.add_scaled(1.0, &ej)) - t(&ei) - t(&ej);
                    hess[(i, j)] = v;
                    hess[(j, i)] = v;
                }
            }
            let data = terms(model, &s);
            worst = worst.max(rel(&full_h(&data), &hess, 0.0));
            // And the kinetic energy at the state's own rates.
            let e = kinetic_energy(&data, &s.qd);
            worst = worst.max((e - t(&s.qd)).abs() / e);
        }
        eprintln!("H against the bodies' kinetic energy (N_m = {NM}): {worst:e}");
        assert!(worst < 1e-8, "H against the bodies' kinetic energy: {worst:e}");
    }
    for_each_system!(check);
}

/// `C = Hdot qd - d/dq (1/2 qd^T H qd)`, both by central differences of `H`.
#[test]
fn velocity_terms_satisfy_the_lagrangian_identity() {
    fn check<const NT: usize, const NM: usize>(model: &Model<NT, NM>, seed: u64) {
        let mut rng = Rng::new(seed);
        let n = N_B + NM;
        let eps = 1e-5;
        let mut worst: f64 = 0.0;
        for _ in 0..STATES {
            let s = random_state::<NM>(&mut rng);
            let h_at = |q: &Coordinates<NM>| full_h(&terms(model, &State { q: *q, qd: s.qd }));
            let qd = to_dvector(&s.qd);
            let hdot = (h_at(&s.q.add_scaled(eps, &s.qd)) - h_at(&s.q.add_scaled(-eps, &s.qd))) / (2.0 * eps);
            let mut grad = DVector::zeros(n);
            for i in 0..n {
                let e = Coordinates::unit(i);
                let tp = 0.5 * qd.dot(&(h_at(&s.q.add_scaled(eps, &e)) * &qd));
                let tm = 0.5 * qd.dot(&(h_at(&s.q.add_scaled(-eps, &e)) * &qd));
                grad[i] = (tp - tm) / (2.0 * eps);
            }
            let expected = hdot * &qd - grad;
            let c = full_c(&terms(model, &s));
            worst = worst.max((&c - &expected).norm() / expected.norm());
        }
        eprintln!("C against the Lagrangian identity (N_m = {NM}): {worst:e}");
        assert!(worst < 1e-7, "C against the Lagrangian identity: {worst:e}");
    }
    for_each_system!(check);
}

/// `J` by central differences of the tip, `Jdot qd` by the tip's second difference along
/// `qd` (five points), the tip velocity as `J qd`.
#[test]
fn task_terms_match_differences_of_the_tip() {
    fn check<const NT: usize, const NM: usize>(model: &Model<NT, NM>, seed: u64) {
        let mut rng = Rng::new(seed);
        let n = N_B + NM;
        let (mut worst_j, mut worst_jdot, mut worst_v): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for _ in 0..STATES {
            let s = random_state::<NM>(&mut rng);
            let tip = |q: &Coordinates<NM>| dvec(&terms(model, &State { q: *q, qd: s.qd }).tip);
            let data = terms(model, &s);
            let eps = 1e-6;
            let mut j = DMatrix::zeros(NT, n);
            for i in 0..n {
                let e = Coordinates::unit(i);
                j.set_column(i, &((tip(&s.q.add_scaled(eps, &e)) - tip(&s.q.add_scaled(-eps, &e))) / (2.0 * eps)).column(0));
            }
            worst_j = worst_j.max(rel(&full_j(&data), &j, 0.0));
            let h = 1e-3;
            let at = |k: f64| tip(&s.q.add_scaled(k * h, &s.qd));
            let second = (-at(2.0) + at(1.0) * 16.0 - at(0.0) * 30.0 + at(-1.0) * 16.0 - at(-2.0)) / (12.0 * h * h);
            worst_jdot = worst_jdot.max(rel(&dvec(&data.jdot_qd), &second, 1e-3));
            let jqd: DMatrix<f64> = DMatrix::from_column_slice(NT, 1, (full_j(&data) * to_dvector(&s.qd)).as_slice());
            worst_v = worst_v.max(rel(&dvec(&data.tip_velocity), &jqd, 0.0));
        }
        eprintln!("N_m = {NM}: J {worst_j:e}, Jdot qd {worst_jdot:e}, tip velocity {worst_v:e}");
        assert!(worst_j < 1e-8, "J: {worst_j:e}");
        assert!(worst_jdot < 1e-6, "Jdot qd: {worst_jdot:e}");
        assert!(worst_v < 1e-13, "tip velocity: {worst_v:e}");
    }
    for_each_system!(check);
}

#[test]
fn forward_dynamics_solves_the_equations_of_motion() {
    fn check<const NT: usize, const NM: usize>(model: &Model<NT, NM>, seed: u64) {
        let mut rng = Rng::new(seed);
        let mut worst: f64 = 0.0;
        for _ in 0..STATES {
            let s = random_state::<NM>(&mut rng);
            let tau = SVector::<f64, NM>::from_fn(|_, _| rng.uniform(-100.0, 100.0));
            let f_base = Vector6::from_fn(|_, _| rng.uniform(-100.0, 100.0));
            let mut data = Data::new();
            let qdd = forward_dynamics(model, &mut data, &s, &tau, &f_base, &Mount::FIXED).unwrap();
            let springs = model.stiffness * s.q.base + model.damping * s.qd.base;
            let rhs = to_dvector(&Coordinates { base: f_base - springs, arm: tau }) - full_c(&data);
            let expected = full_h(&data).lu().solve(&rhs).unwrap();
            worst = worst.max((to_dvector(&qdd) - &expected).norm() / expected.norm());
        }
        eprintln!("forward dynamics against H \\ rhs (N_m = {NM}): {worst:e}");
        assert!(worst < 1e-12, "forward dynamics against H \\ rhs: {worst:e}");
    }
    for_each_system!(check);
}

/// The terms of `data` in a list of matrices, in the order of [`tangent_list`].
fn term_list<const NT: usize, const NM: usize>(d: &Data<NT, NM>) -> [DMatrix<f64>; 10] {
    let m = |x: &[f64], r: usize| DMatrix::from_column_slice(r, x.len() / r, x);
    [
        m(d.tip.as_slice(), NT),
        m(d.tip_velocity.as_slice(), NT),
        m(d.h_b.as_slice(), 6),
        m(d.h_bm.as_slice(), 6),
        m(d.h_m.as_slice(), NM),
        m(d.c_b.as_slice(), 6),
        m(d.c_m.as_slice(), NM),
        m(d.j_b.as_slice(), NT),
        m(d.j_m.as_slice(), NT),
        m(d.jdot_qd.as_slice(), NT),
    ]
}

fn tangent_list<const NT: usize, const NM: usize>(t: &TermsTangent<NT, NM>) -> [DMatrix<f64>; 10] {
    let m = |x: &[f64], r: usize| DMatrix::from_column_slice(r, x.len() / r, x);
    [
        m(t.tip.as_slice(), NT),
        m(t.tip_velocity.as_slice(), NT),
        m(t.h_b.as_slice(), 6),
        m(t.h_bm.as_slice(), 6),
        m(t.h_m.as_slice(), NM),
        m(t.c_b.as_slice(), 6),
        m(t.c_m.as_slice(), NM),
        m(t.j_b.as_slice(), NT),
        m(t.j_m.as_slice(), NT),
        m(t.jdot_qd.as_slice(), NT),
    ]
}

const TERM_NAMES: [&str; 10] = ["tip", "tip_velocity", "h_b", "h_bm", "h_m", "c_b", "c_m", "j_b", "j_m", "jdot_qd"];

/// Central differences of every term along `(dq, dqd)`.
fn difference_tangent<const NT: usize, const NM: usize>(model: &Model<NT, NM>, s: &State<NM>, dq: &Coordinates<NM>, dqd: &Coordinates<NM>) -> [DMatrix<f64>; 10] {
    let eps = 1e-5;
    let plus = term_list(&terms(model, &State { q: s.q.add_scaled(eps, dq), qd: s.qd.add_scaled(eps, dqd) }));
    let minus = term_list(&terms(model, &State { q: s.q.add_scaled(-eps, dq), qd: s.qd.add_scaled(-eps, dqd) }));
    std::array::from_fn(|i| (&plus[i] - &minus[i]) / (2.0 * eps))
}

/// Largest relative error per term; each term's error is relative to the larger of its
/// tangent's norm and the term's own norm (a tangent that vanishes is measured on the
/// term's scale).
fn compare(analytic: &[DMatrix<f64>; 10], expected: &[DMatrix<f64>; 10], here: &[DMatrix<f64>; 10], worst: &mut [f64; 10]) {
    for i in 0..10 {
        let scale = expected[i].norm().max(here[i].norm()).max(1e-300);
        worst[i] = worst[i].max((&analytic[i] - &expected[i]).norm() / scale);
    }
}

#[test]
fn tangents_match_central_differences_of_the_terms() {
    fn check<const NT: usize, const NM: usize>(model: &Model<NT, NM>, seed: u64) {
        let mut rng = Rng::new(seed);
        let mut worst_general = [0.0; 10];
        let mut worst_unit = [0.0; 10];
        let mut worst_agree = [0.0; 10];
        for _ in 0..6 {
            let s = random_state::<NM>(&mut rng);
            let data = terms(model, &s);
            let here = term_list(&data);
            let cache = TangentCache::new(model, &data);
            // Random directions in q, in qd, and in both.
            for kind in 0..3 {
                let dq = if kind != 1 { random_direction::<NM>(&mut rng) } else { Coordinates::zeros() };
                let dqd = if kind != 0 { random_direction::<NM>(&mut rng) } else { Coordinates::zeros() };
                let t = tangent_list(&terms_tangent(model, &data, &cache, &s.qd, &dq, &dqd));
                compare(&t, &difference_tangent(model, &s, &dq, &dqd), &here, &mut worst_general);
            }
            // Every unit direction, by the fast path, against differences and the general path.
            for k in 0..N_B + NM {
                let e = Coordinates::unit(k);
                let zero = Coordinates::zeros();
                for (fast, dq, dqd) in [(coordinate_tangent(model, &data, &cache, k), e, zero), (rate_tangent(model, &data, &cache, k), zero, e)] {
                    let fast = tangent_list(&fast);
                    compare(&fast, &difference_tangent(model, &s, &dq, &dqd), &here, &mut worst_unit);
                    compare(&fast, &tangent_list(&terms_tangent(model, &data, &cache, &s.qd, &dq, &dqd)), &here, &mut worst_agree);
                }
            }
        }
        let f = |a: &[f64; 10]| a.iter().map(|v| format!("{v:.1e}")).collect::<Vec<_>>().join(" ");
        eprintln!("N_m = {NM} tangents ({}):\n  general {}\n  unit {}\n  unit vs general {}", TERM_NAMES.join(" "), f(&worst_general), f(&worst_unit), f(&worst_agree));
        for i in 0..10 {
            assert!(worst_general[i] < 1e-7, "general tangent of {}: {:e}", TERM_NAMES[i], worst_general[i]);
            assert!(worst_unit[i] < 1e-7, "unit tangent of {}: {:e}", TERM_NAMES[i], worst_unit[i]);
            assert!(worst_agree[i] < 1e-12, "unit and general tangents of {} differ: {:e}", TERM_NAMES[i], worst_agree[i]);
        }
    }
    for_each_system!(check);
}

/// The O(n) tangent of inverse dynamics `H(q) qdd + C(q, qd)` (what the Model Exchange
/// directional derivative uses) against two independent truths: central differences of
/// `H qdd + C` and `dH qdd + dC` from the general terms tangent.
#[test]
fn inverse_dynamics_tangent_matches_differences_and_the_terms_tangent() {
    fn check<const NT: usize, const NM: usize>(model: &Model<NT, NM>, seed: u64) {
        let inverse = |s: &State<NM>, qdd: &DVector<f64>| {
            let d = terms(model, s);
            full_h(&d) * qdd + full_c(&d)
        };
        let mut rng = Rng::new(seed);
        let (mut worst_difference, mut worst_agree) = (0.0f64, 0.0f64);
        for _ in 0..6 {
            let s = random_state::<NM>(&mut rng);
            let qdd = random_direction::<NM>(&mut rng);
            let data = terms(model, &s);
            let cache = TangentCache::new(model, &data);
            for kind in 0..3 {
                let dq = if kind != 1 { random_direction::<NM>(&mut rng) } else { Coordinates::zeros() };
                let dqd = if kind != 0 { random_direction::<NM>(&mut rng) } else { Coordinates::zeros() };
                let fast = to_dvector(&inverse_dynamics_tangent(model, &data, &s.qd, &qdd, &dq, &dqd));
                let t = terms_tangent(model, &data, &cache, &s.qd, &dq, &dqd);
                let general = to_dvector(&Coordinates { base: t.c_b + t.h_b * qdd.base + t.h_bm * qdd.arm, arm: t.c_m + t.h_bm.transpose() * qdd.base + t.h_m * qdd.arm });
                let h = 1e-6;
                let shifted = |sign: f64| State { q: s.q.add_scaled(sign * h, &dq), qd: s.qd.add_scaled(sign * h, &dqd) };
                let difference = (inverse(&shifted(1.0), &to_dvector(&qdd)) - inverse(&shifted(-1.0), &to_dvector(&qdd))) / (2.0 * h);
                let scale = inverse(&s, &to_dvector(&qdd)).norm().max(difference.norm()).max(1.0);
                worst_difference = worst_difference.max((&fast - &difference).norm() / scale);
                worst_agree = worst_agree.max((&fast - &general).norm() / general.norm().max(1e-300));
            }
        }
        eprintln!("N_m = {NM}: inverse dynamics tangent vs differences {worst_difference:.1e}, vs dH qdd + dC {worst_agree:.1e}");
        assert!(worst_difference < 1e-7, "inverse dynamics tangent vs central differences: {worst_difference:e}");
        assert!(worst_agree < 1e-12, "inverse dynamics tangent vs dH qdd + dC: {worst_agree:e}");
    }
    for_each_system!(check);
}

fn rk4_step<const NT: usize, const NM: usize>(model: &Model<NT, NM>, data: &mut Data<NT, NM>, s: &State<NM>, dt: f64) -> State<NM> {
    let tau = SVector::<f64, NM>::zeros();
    let f = Vector6::zeros();
    let mut deriv = |x: &State<NM>| (x.qd, forward_dynamics(model, data, x, &tau, &f, &Mount::FIXED).unwrap());
    let (k1q, k1v) = deriv(s);
    let s2 = State { q: s.q.add_scaled(0.5 * dt, &k1q), qd: s.qd.add_scaled(0.5 * dt, &k1v) };
    let (k2q, k2v) = deriv(&s2);
    let s3 = State { q: s.q.add_scaled(0.5 * dt, &k2q), qd: s.qd.add_scaled(0.5 * dt, &k2v) };
    let (k3q, k3v) = deriv(&s3);
    let s4 = State { q: s.q.add_scaled(dt, &k3q), qd: s.qd.add_scaled(dt, &k3v) };
    let (k4q, k4v) = deriv(&s4);
    let comb = |a: &Coordinates<NM>, b: &Coordinates<NM>, c: &Coordinates<NM>, d: &Coordinates<NM>| a.add_scaled(2.0, b).add_scaled(2.0, c).add_scaled(1.0, d);
    State { q: s.q.add_scaled(dt / 6.0, &comb(&k1q, &k2q, &k3q, &k4q)), qd: s.qd.add_scaled(dt / 6.0, &comb(&k1v, &k2v, &k3v, &k4v)) }
}

/// No torque, no damping, no gravity: the total energy is a constant of the motion, and
/// RK4 at 1 ms keeps it to well under 1e-9 over 20 s.
#[test]
fn passive_plant_keeps_its_energy() {
    let model = spatial7();
    let mut data = Data::new();
    let mut s = State::at_rest(Vector6::new(0.01, 0.01, 0.01, 0.001, 0.001, 0.001), spatial::spatial7_initial_arm_angles());
    s.qd.arm = SVector::from([0.2, -0.1, 0.15, 0.1, -0.2, 0.1, 0.05]);
    let energy = |data: &mut Data<3, 7>, s: &State<7>| {
        compute_dynamics_terms(&model, data, s);
        total_energy(&model, data, s, &Mount::FIXED)
    };
    let e0 = energy(&mut data, &s);
    let mut drift: f64 = 0.0;
    for _ in 0..20_000 {
        s = rk4_step(&model, &mut data, &s, 1e-3);
        drift = drift.max((energy(&mut data, &s) - e0).abs() / e0);
    }
    assert!(s.q.arm.iter().zip(spatial::spatial7_initial_arm_angles().iter()).any(|(a, b)| (a - b).abs() > 0.5), "the arm moved");
    eprintln!("relative energy drift over 20 s: {drift:e} (E0 = {e0} J)");
    assert!(drift < 1e-9, "relative energy drift {drift:e}");
}

fn singular_values_sorted(m: DMatrix<f64>) -> Vec<f64> {
    let mut s: Vec<f64> = m.svd(false, false).singular_values.iter().copied().collect();
    s.sort_by(|a, b| b.partial_cmp(a).unwrap());
    s
}

/// SCENARIO-3D's numbers at spatial7's start configuration.
#[test]
fn spatial7_start_configuration_matches_the_scenario() {
    let model = spatial7();
    let s = State::at_rest(Vector6::zeros(), spatial::spatial7_initial_arm_angles());
    let data = terms(&model, &s);
    let p0 = Vector3::new(4.995258808, 0.126214047, 0.479126548);
    assert!((data.tip - p0).amax() < 1e-9, "p0 = {}", data.tip);
    assert_eq!(shoulder(&model), Vector3::new(1.006, 0.0, 0.0));
    assert!((arm_reach(&model) - 5.022).abs() < 1e-12);
    assert!(((data.tip - shoulder(&model)).norm() - 4.020).abs() < 5e-4);

    let jm = DMatrix::from_column_slice(3, 7, data.j_m.as_slice());
    let sv = singular_values_sorted(jm.clone());
    for (got, want) in sv.iter().zip([4.662, 4.340, 0.933]) {
        assert!((got - want).abs() < 5e-4, "singular values of J_m {sv:?}");
    }
    let det = (&jm * jm.transpose()).determinant().sqrt();
    assert!((det - 18.87).abs() < 5e-3, "sqrt det J_m J_m^T = {det}");

    // H_bm S with S = I - J_m^+ J_m.
    let pinv = jm.transpose() * (&jm * jm.transpose()).try_inverse().unwrap();
    let null = DMatrix::identity(7, 7) - &pinv * &jm;
    let hbm = DMatrix::from_column_slice(6, 7, data.h_bm.as_slice());
    let sv = singular_values_sorted(hbm * null);
    for (got, want) in sv.iter().zip([1134.0, 526.8, 73.38, 47.28]) {
        assert!((got - want).abs() < 5e-4 * want, "singular values of H_bm S {sv:?}");
    }
    assert!(sv[4] < 1e-12 * sv[0] && sv[5] < 1e-12 * sv[0], "H_bm S has rank 4: {sv:?}");

    // Locked arm: the base's modes from K_b and H_b.
    let hb = DMatrix::from_column_slice(6, 6, data.h_b.as_slice());
    let kb = DMatrix::from_column_slice(6, 6, model.stiffness.as_slice());
    let l_inv = hb.cholesky().unwrap().l().try_inverse().unwrap();
    let mut modes: Vec<f64> = (&l_inv * kb * l_inv.transpose()).symmetric_eigen().eigenvalues.iter().map(|v| v.sqrt()).collect();
    modes.sort_by(|a, b| a.partial_cmp(b).unwrap());
    for (got, want) in modes.iter().zip([0.77, 0.87, 1.26, 3.18, 3.27, 16.96]) {
        assert!((got - want).abs() < 5e-3, "base modes {modes:?}");
    }
}

/// In-plane states of planar6 against the planar model: the (x, y, rz) and arm blocks equal
/// it, and nothing couples the plane to z, rx, ry.
#[test]
fn planar6_reproduces_the_planar_model() {
    use fbrms::multibody::planar;
    let model = planar6();
    let flat = planar::Model::<3>::new(&fbrms::SystemParams::default()).unwrap();
    let mut rng = Rng::new(7);
    let plane = [0, 1, 5];
    let out_of_plane = [2, 3, 4];
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        let mut s = State::<3> { q: Coordinates::zeros(), qd: Coordinates::zeros() };
        let mut p = planar::State::<3> { q: planar::Coordinates::zeros(), qd: planar::Coordinates::zeros() };
        for (r, i) in plane.iter().enumerate() {
            s.q.base[*i] = rng.uniform(-0.5, 0.5);
            s.qd.base[*i] = rng.uniform(-1.0, 1.0);
            p.q.base[r] = s.q.base[*i];
            p.qd.base[r] = s.qd.base[*i];
        }
        for i in 0..3 {
            s.q.arm[i] = rng.uniform(-3.0, 3.0);
            s.qd.arm[i] = rng.uniform(-1.5, 1.5);
            p.q.arm[i] = s.q.arm[i];
            p.qd.arm[i] = s.qd.arm[i];
        }
        let d = terms(&model, &s);
        let mut pd = planar::Data::<3>::new();
        planar::compute_all_terms(&flat, &mut pd, &p);
        let h = full_h(&d);
        let ph = DMatrix::from_fn(6, 6, |r, c| {
            let mut m = [0.0; 36];
            pd.write_mass_matrix(&mut m);
            m[c * 6 + r]
        });
        // Coordinates of the planar model in the spatial one's order: x, y, rz, q1..q3.
        let index = [0, 1, 5, 6, 7, 8];
        let hs = DMatrix::from_fn(6, 6, |r, c| h[(index[r], index[c])]);
        worst = worst.max(rel(&hs, &ph, 0.0));
        let c = full_c(&d);
        let pc = DMatrix::from_iterator(6, 1, pd.c_b.iter().chain(pd.c_m.iter()).copied());
        worst = worst.max(rel(&DMatrix::from_fn(6, 1, |r, _| c[index[r]]), &pc, 1e-300));
        let j = full_j(&d);
        let mut pj = [0.0; 12];
        pd.write_jacobian(&mut pj);
        worst = worst.max(rel(&DMatrix::from_fn(2, 6, |r, col| j[(r, index[col])]), &DMatrix::from_column_slice(2, 6, &pj), 0.0));
        worst = worst.max(rel(&dvec(&d.jdot_qd), &DMatrix::from_column_slice(2, 1, pd.jdot_qd.as_slice()), 1e-300));
        worst = worst.max(rel(&dvec(&d.tip), &DMatrix::from_column_slice(2, 1, pd.tip.as_slice()), 0.0));
        // Exact decoupling, and no out-of-plane acceleration at all.
        for o in out_of_plane {
            for i in plane.iter().chain([6, 7, 8].iter()) {
                assert_eq!(h[(o, *i)], 0.0, "H[{o}][{i}]");
            }
            assert_eq!(c[o], 0.0, "C[{o}]");
        }
        let tau = SVector::<f64, 3>::from_fn(|_, _| rng.uniform(-100.0, 100.0));
        let mut f_base = Vector6::zeros();
        for i in plane {
            f_base[i] = rng.uniform(-100.0, 100.0);
        }
        let mut data = Data::new();
        let qdd = forward_dynamics(&model, &mut data, &s, &tau, &f_base, &Mount::FIXED).unwrap();
        for o in out_of_plane {
            assert_eq!(qdd.base[o], 0.0, "out-of-plane acceleration {o}: {}", qdd.base[o]);
        }
    }
    eprintln!("planar6 against the planar model: {worst:e}");
    assert!(worst < 1e-12, "planar6 against the planar model: {worst:e}");

    // A whole second of free motion stays exactly in the plane.
    let mut data = Data::new();
    let mut s = State::at_rest(Vector6::new(0.01, 0.01, 0.0, 0.0, 0.0, 0.001), spatial::planar6_initial_arm_angles());
    s.qd.arm = SVector::from([0.3, -0.2, 0.4]);
    for _ in 0..1000 {
        s = rk4_step(&model, &mut data, &s, 1e-3);
    }
    for o in out_of_plane {
        assert_eq!((s.q.base[o], s.qd.base[o]), (0.0, 0.0));
    }
}

/// The parameters' JSON form, round trips, and the brief's example.
#[test]
fn parameters_read_and_write_their_json_form() {
    let p = spatial::spatial7();
    assert_eq!(SpatialSystemParams::default(), p);
    let text = serde_json::to_string_pretty(&p).unwrap();
    assert_eq!(SpatialSystemParams::from_json(&text).unwrap(), p);
    let example = r#"{
      "base": {"mass": 490.35, "com": [0.7, 0, 0], "inertia": [92.41, 0, 0, 87.56, 0, 87.56]},
      "joints": [
        {"xyz": [1.006, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1], "body": null},
        {"xyz": [0, 0, 0], "rpy": [0, 0, 0], "axis": [0, 1, 0], "body": {"mass": 55.67, "com": [1.04, 0, 0], "inertia": [1.1134, 0, 0, 49.52, 0, 49.52]}}
      ],
      "tip_offset": [0.862, 0, 0],
      "task": "xyz",
      "base_stiffness": [1748, 751, 1000, 60000, 39321, 39321],
      "base_damping": [0, 0, 0, 0, 0, 0],
      "base_stiffness_matrix": null,
      "base_damping_matrix": null
    }"#;
    // Two joints cannot carry a 3-D task: parsed here, not validated.
    let e: SpatialSystemParams = serde_json::from_str(example).unwrap();
    assert_eq!(e.joints[..], p.joints[..2]);
    assert_eq!((e.base, e.tip_offset, e.base_stiffness), (p.base, p.tip_offset, p.base_stiffness));
    // A model gives back its parameters.
    assert_eq!(spatial7().params(), p);
    let general = random_system(5, "xyz", 11);
    let back = general5().params();
    assert_eq!(back.base_stiffness_matrix, general.base_stiffness_matrix);
    assert_eq!(back.base_damping_matrix, general.base_damping_matrix);
    let again = Model::<3, 5>::new(&back).unwrap().params();
    assert_eq!((&again.base, &again.tip_offset, &again.task), (&general.base, &general.tip_offset, &general.task));
    for (a, g) in again.joints.iter().zip(&general.joints) {
        assert_eq!((a.xyz, a.rpy, a.body), (g.xyz, g.rpy, g.body));
        // Axes come back normalised.
        assert!((Vector3::from(a.axis) - Vector3::from(g.axis).normalize()).norm() < 1e-15);
    }
}

/// Each bad input is refused with one line that names the field, without a panic.
#[test]
fn bad_parameters_are_refused_naming_the_field() {
    type Edit = Box<dyn Fn(&mut SpatialSystemParams)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("joints[2].axis", Box::new(|p| p.joints[2].axis = [0.0, 0.0, 0.0])),
        ("joints[1].axis", Box::new(|p| p.joints[1].axis = [f64::NAN, 0.0, 1.0])),
        ("joints[3].axis", Box::new(|p| p.joints[3].axis = [f64::INFINITY, 0.0, 1.0])),
        ("joints[4].body.inertia", Box::new(|p| p.joints[4].body.as_mut().unwrap().inertia = [1.0, 2.0, 0.0, 1.0, 0.0, 1.0])),
        ("joints[6].body.inertia", Box::new(|p| p.joints[6].body.as_mut().unwrap().inertia[5] = -1.0)),
        ("joints[1].body.mass", Box::new(|p| p.joints[1].body.as_mut().unwrap().mass = 0.0)),
        ("joints[1].body.mass", Box::new(|p| p.joints[1].body.as_mut().unwrap().mass = 1e12)),
        ("joints[1].body.com", Box::new(|p| p.joints[1].body.as_mut().unwrap().com[1] = f64::NAN)),
        ("joints[0].xyz[0]", Box::new(|p| p.joints[0].xyz[0] = 1e9)),
        ("joints[5].rpy", Box::new(|p| p.joints[5].rpy[2] = f64::NEG_INFINITY)),
        ("base.mass", Box::new(|p| p.base.mass = -1.0)),
        ("base.inertia", Box::new(|p| p.base.inertia = [1e13, 0.0, 0.0, 1e13, 0.0, 1e13])),
        ("tip_offset", Box::new(|p| p.tip_offset[2] = f64::NAN)),
        ("task", Box::new(|p| p.task = "yx".into())),
        ("task", Box::new(|p| p.task = "".into())),
        ("task", Box::new(|p| p.task = "xyzz".into())),
        ("task", Box::new(|p| p.task = "xw".into())),
        ("joints", Box::new(|p| p.joints.truncate(2))),
        ("base_stiffness[3]", Box::new(|p| p.base_stiffness[3] = -5.0)),
        ("base_damping[0]", Box::new(|p| p.base_damping[0] = 1e13)),
        ("base_stiffness_matrix", Box::new(|p| p.base_stiffness_matrix = Some({
            let mut m = [[0.0; 6]; 6];
            m[0][1] = 1.0;
            m
        }))),
        ("base_damping_matrix", Box::new(|p| p.base_damping_matrix = Some({
            let mut m = [[0.0; 6]; 6];
            m[0][1] = 1.0;
            m[1][0] = 1.0;
            m
        }))),
        ("base_stiffness_matrix", Box::new(|p| p.base_stiffness_matrix = Some([[f64::NAN; 6]; 6]))),
        // A chain whose last joint moves nothing.
        ("joints", Box::new(|p| {
            p.joints[6].body = None;
            p.tip_offset = [0.0, 0.0, 0.0];
        })),
    ];
    for (field, edit) in cases {
        let mut p = spatial::spatial7();
        edit(&mut p);
        let e = std::panic::catch_unwind(|| Model::<3, 7>::new(&p)).expect("no panic");
        let e = match e {
            Ok(_) => panic!("{field}: accepted"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(&format!("`{field}`")), "{field}: {e}");
        assert!(!e.contains('\n') && e.chars().count() < 200, "{e}");
    }
    // Too few joints for the task, checked before the sizes.
    let mut p = spatial::spatial7();
    p.joints.truncate(2);
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("`joints`") && e.contains("at least 3"), "{e}");
    // Sizes that do not match the model's.
    let e = Model::<3, 6>::new(&spatial::spatial7()).unwrap_err().to_string();
    assert!(e.contains("`joints`"), "{e}");
    let e = Model::<3, 3>::new(&spatial::planar6()).unwrap_err().to_string();
    assert!(e.contains("`task`"), "{e}");
    // JSON: unknown fields and wrong shapes.
    for text in [r#"{"bas": {}}"#, r#"{"joints": [{"xyz": [0, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1], "mass": 1}]}"#, r#"{"tip_offset": [1, 2]}"#] {
        let e = SpatialSystemParams::from_json(text).unwrap_err().to_string();
        assert!(!e.contains('\n'), "{e}");
    }
    // A non-finite state is refused, not reported as an indefinite mass matrix.
    let model = spatial7();
    let mut s = State::at_rest(Vector6::zeros(), spatial::spatial7_initial_arm_angles());
    s.qd.arm[2] = f64::NAN;
    let e = forward_dynamics(&model, &mut Data::new(), &s, &SVector::zeros(), &Vector6::zeros(), &Mount::FIXED).unwrap_err();
    assert!(e.to_string().contains("NaN"), "{e}");
}
