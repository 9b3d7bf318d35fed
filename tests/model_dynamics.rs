//! The dynamics terms against independent computations: `H` from the kinetic energy of the
//! bodies, `C` from the Christoffel symbols of `H`, `J` and `Jdot qd` from the tip position.

mod common;

use common::{core_mass_matrix, jacobian, kinetic_energy_from_bodies, made_up_params, mass_matrix, pose, random_state, to_dvector, Rng};
use fbrms::multibody::planar::{compute_all_terms, compute_kinematics, kinetic_energy, Coordinates, Data, Model};
use fbrms::SystemParams;
use nalgebra::{DMatrix, DVector, Vector2};

const STATES: usize = 25;

fn unit<const NM: usize>(i: usize) -> Coordinates<NM> {
    let mut v = DVector::zeros(3 + NM);
    v[i] = 1.0;
    common::from_dvector(&v)
}

/// Cholesky succeeding and symmetry to rounding (an index slip in one block breaks either).
fn check_spd<const NM: usize>(model: &Model<NM>, seed: u64) {
    let mut rng = Rng::new(seed);
    for _ in 0..STATES {
        let s = random_state::<NM>(&mut rng);
        let h = core_mass_matrix(model, &s.q);
        let asym = (&h - h.transpose()).norm() / h.norm();
        assert!(asym < 1e-14, "H not symmetric: {asym:e}");
        let eig = h.clone().symmetric_eigen();
        let min = eig.eigenvalues.min();
        assert!(min > 0.0, "H has eigenvalue {min} at {:?}", s.q);
        assert!(h.clone().cholesky().is_some());
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    check_spd(&Model::<3>::new(&SystemParams::default()).unwrap(), 1);
    check_spd(&Model::<2>::new(&made_up_params(2)).unwrap(), 2);
    check_spd(&Model::<4>::new(&made_up_params(4)).unwrap(), 3);
}

/// `H_ij` is the polarization of the body kinetic energy: exact for a quadratic form, so the
/// only error is the O(eps^2) difference quotient of the centre-of-mass positions.
fn check_hessian_of_kinetic_energy<const NM: usize>(model: &Model<NM>, seed: u64) {
    let mut rng = Rng::new(seed);
    let n = 3 + NM;
    let mut worst: f64 = 0.0;
    for _ in 0..STATES {
        let s = random_state::<NM>(&mut rng);
        let t = |qd: &Coordinates<NM>| kinetic_energy_from_bodies(model, &s.q, qd);
        let mut hess = DMatrix::zeros(n, n);
        for i in 0..n {
            hess[(i, i)] = 2.0 * t(&unit::<NM>(i));
            for j in 0..i {
                let both = unit::<NM>(i).add_scaled(1.0, &unit::<NM>(j));
                let v = t(&both) - t(&unit::<NM>(i)) - t(&unit::<NM>(j));
                hess[(i, j)] = v;
                hess[(j, i)] = v;
            }
        }
        let h = core_mass_matrix(model, &s.q);
        worst = worst.max(common::rel_diff(&h, &hess));
        // The core's own energy must agree with the bodies' energy at the random velocity too.
        let mut data = Data::new();
        compute_all_terms(model, &mut data, &s);
        let t_core = kinetic_energy(&data, &s.qd);
        let t_bodies = t(&s.qd);
        assert!((t_core - t_bodies).abs() <= 1e-8 * t_bodies, "kinetic energy {t_core} vs {t_bodies}");
    }
    assert!(worst < 1e-8, "H differs from the kinetic-energy Hessian by {worst:e} (relative)");
}

#[test]
fn mass_matrix_is_the_hessian_of_kinetic_energy() {
    check_hessian_of_kinetic_energy(&Model::<3>::new(&SystemParams::default()).unwrap(), 10);
    check_hessian_of_kinetic_energy(&Model::<2>::new(&made_up_params(2)).unwrap(), 11);
    check_hessian_of_kinetic_energy(&Model::<4>::new(&made_up_params(4)).unwrap(), 12);
}

/// `C_i = sum_jk (dH_ij/dq_k - 1/2 dH_jk/dq_i) qd_j qd_k` with `dH/dq_k` by central differences.
fn check_christoffel<const NM: usize>(model: &Model<NM>, seed: u64) {
    let mut rng = Rng::new(seed);
    let n = 3 + NM;
    let eps = 1e-6;
    for _ in 0..STATES {
        let s = random_state::<NM>(&mut rng);
        let dh: Vec<DMatrix<f64>> = (0..n)
            .map(|k| {
                let e = unit::<NM>(k);
                (core_mass_matrix(model, &s.q.add_scaled(eps, &e)) - core_mass_matrix(model, &s.q.add_scaled(-eps, &e))) / (2.0 * eps)
            })
            .collect();
        let qd = to_dvector(&s.qd);
        let mut c = DVector::zeros(n);
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    c[i] += (dh[k][(i, j)] - 0.5 * dh[i][(j, k)]) * qd[j] * qd[k];
                }
            }
        }
        let mut data = Data::new();
        compute_all_terms(model, &mut data, &s);
        let core = DVector::from_iterator(n, data.c_b.iter().chain(data.c_m.iter()).copied());
        // Scale: |dH| |qd|^2, the size of the terms that cancel into C.
        let scale = dh.iter().map(|m| m.norm()).fold(0.0, f64::max) * qd.norm_squared();
        let err = (&core - &c).norm();
        assert!(err <= 1e-7 * scale, "C = {core:?} vs Christoffel {c:?} (err {err:e}, scale {scale:e})");
    }
}

#[test]
fn velocity_terms_are_the_christoffel_form_of_h() {
    check_christoffel(&Model::<3>::new(&SystemParams::default()).unwrap(), 20);
    check_christoffel(&Model::<2>::new(&made_up_params(2)).unwrap(), 21);
    check_christoffel(&Model::<4>::new(&made_up_params(4)).unwrap(), 22);
}

fn core_tip<const NM: usize>(model: &Model<NM>, q: &Coordinates<NM>) -> Vector2<f64> {
    let mut data = Data::new();
    compute_kinematics(model, &mut data, q);
    data.tip
}

/// Kinematics against the chain written out in the test, then `J` by central differences
/// and `Jdot qd` as the second directional derivative of the tip along `qd`.
fn check_task_terms<const NM: usize>(model: &Model<NM>, seed: u64) {
    let mut rng = Rng::new(seed);
    let n = 3 + NM;
    for _ in 0..STATES {
        let s = random_state::<NM>(&mut rng);
        let mut data = Data::new();
        compute_all_terms(model, &mut data, &s);
        let p = pose(model, &s.q);
        assert!((data.tip - p.tip).norm() < 1e-12, "tip {:?} vs {:?}", data.tip, p.tip);
        assert!((data.kinematics.base_com - p.com[0]).norm() < 1e-12);
        for k in 0..NM {
            assert!((data.kinematics.link_com[k] - p.com[k + 1]).norm() < 1e-12, "link {k} centre of mass");
        }

        let eps = 1e-6;
        let mut j_fd = DMatrix::zeros(2, n);
        for k in 0..n {
            let e = unit::<NM>(k);
            let d = (core_tip(model, &s.q.add_scaled(eps, &e)) - core_tip(model, &s.q.add_scaled(-eps, &e))) / (2.0 * eps);
            j_fd[(0, k)] = d.x;
            j_fd[(1, k)] = d.y;
        }
        let j = jacobian(&data);
        let err = common::rel_diff(&j, &j_fd);
        assert!(err < 1e-8, "J differs from finite differences by {err:e}");

        let v = &j * to_dvector(&s.qd);
        assert!((data.tip_velocity - Vector2::new(v[0], v[1])).norm() < 1e-12 * (1.0 + v.norm()));

        let h = 3e-4;
        let second = (core_tip(model, &s.q.add_scaled(h, &s.qd)) - core_tip(model, &s.q) * 2.0 + core_tip(model, &s.q.add_scaled(-h, &s.qd))) / (h * h);
        let err = (data.jdot_qd - second).norm();
        let scale = to_dvector(&s.qd).norm_squared() * model.arm_reach;
        assert!(err < 1e-6 * scale, "Jdot qd {:?} vs second difference {:?}", data.jdot_qd, second);
    }
}

#[test]
fn jacobian_and_jdot_qd_match_finite_differences_of_the_tip() {
    check_task_terms(&Model::<3>::new(&SystemParams::default()).unwrap(), 30);
    check_task_terms(&Model::<2>::new(&made_up_params(2)).unwrap(), 31);
    check_task_terms(&Model::<4>::new(&made_up_params(4)).unwrap(), 32);
}

#[test]
fn mass_matrix_writer_places_the_blocks() {
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    let s = random_state::<3>(&mut Rng::new(40));
    let mut data = Data::new();
    compute_all_terms(&model, &mut data, &s);
    let h = mass_matrix(&data);
    for r in 0..3 {
        for c in 0..3 {
            assert_eq!(h[(r, c)], data.h_b[(r, c)]);
            assert_eq!(h[(r, 3 + c)], data.h_bm[(r, c)]);
            assert_eq!(h[(3 + c, r)], data.h_bm[(r, c)]);
            assert_eq!(h[(3 + r, 3 + c)], data.h_m[(r, c)]);
        }
    }
}
