//! The coupled law against independent truths: its analytic tangents and linearisation
//! against central differences of the model and of the real closed loop (controller and
//! plant), the closed loop's eigenvalues at the start from the model, the continuity of
//! its null-space basis, its feedforward against the static optimum it claims to reach, and
//! a saved run continuing bitwise.

mod common;

use common::{made_up_params, Rng, FOUR_LINKS};
use fbrms::linalg::care::Care;
use fbrms::multibody::planar;
use fbrms::control::coupled::linearize::closed_loop_jacobians;
use fbrms::multibody::planar::{compute_all_terms, forward_dynamics, Coordinates, Data, Model, Mount, State};
use fbrms::multibody::planar::tangent::{terms_tangent, BodyJacobians};
use fbrms::sim::scenario;
use fbrms::{Controller, ControllerConfig, GainParams, Law, RunParams, SystemParams, TaskPoint, Trajectory};
use nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector3};

fn dm<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

/// The ten terms `compute_all_terms` fills (or their tangents) as one vector, in that order.
fn flatten(parts: [&[f64]; 10]) -> DVector<f64> {
    DVector::from_iterator(parts.iter().map(|p| p.len()).sum(), parts.iter().flat_map(|p| p.iter().copied()))
}

fn terms_vector<const NM: usize>(d: &Data<NM>) -> DVector<f64> {
    flatten([d.tip.as_slice(), d.tip_velocity.as_slice(), d.h_b.as_slice(), d.h_bm.as_slice(), d.h_m.as_slice(), d.c_b.as_slice(), d.c_m.as_slice(), d.j_b.as_slice(), d.j_m.as_slice(), d.jdot_qd.as_slice()])
}

fn tangent_vector<const NM: usize>(t: &fbrms::multibody::planar::tangent::TermsTangent<NM>) -> DVector<f64> {
    flatten([t.tip.as_slice(), t.tip_velocity.as_slice(), t.h_b.as_slice(), t.h_bm.as_slice(), t.h_m.as_slice(), t.c_b.as_slice(), t.c_m.as_slice(), t.j_b.as_slice(), t.j_m.as_slice(), t.jdot_qd.as_slice()])
}

fn shifted<const NM: usize>(s: &State<NM>, dq: &Coordinates<NM>, dqd: &Coordinates<NM>, h: f64) -> State<NM> {
    State { q: s.q.add_scaled(h, dq), qd: s.qd.add_scaled(h, dqd) }
}

fn check_tangents<const NM: usize>(model: &Model<NM>, seed: u64) {
    let mut rng = Rng::new(seed);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let s = common::random_state::<NM>(&mut rng);
        let mut data = Data::new();
        compute_all_terms(model, &mut data, &s);
        let jacobians = BodyJacobians::new(&data);
        let zero = Coordinates::zeros();
        let random = |rng: &mut Rng| Coordinates { base: rng.vector(1.0), arm: rng.vector(1.0) };
        for (dq, dqd) in [(random(&mut rng), zero), (zero, random(&mut rng)), (random(&mut rng), random(&mut rng))] {
            let exact = tangent_vector(&terms_tangent(model, &data, &jacobians, &s.qd, &dq, &dqd));
            let h = 1e-5;
            let mut plus = Data::new();
            let mut minus = Data::new();
            compute_all_terms(model, &mut plus, &shifted(&s, &dq, &dqd, h));
            compute_all_terms(model, &mut minus, &shifted(&s, &dq, &dqd, -h));
            let fd = (terms_vector(&plus) - terms_vector(&minus)) / (2.0 * h);
            let err = (&exact - &fd).norm() / fd.norm().max(1.0);
            worst = worst.max(err);
            assert!(err < 1e-7, "{NM} links: tangent off by {err:e}");
        }
    }
    println!("{NM} links: worst relative difference of the tangents from central differences {worst:.2e}");
}

#[test]
fn chain_tangents_match_central_differences_of_the_model() {
    check_tangents(&Model::<3>::new(&SystemParams::default()).unwrap(), 1);
    check_tangents(&Model::<4>::new(&made_up_params(4)).unwrap(), 2);
    check_tangents(&Model::<6>::new(&made_up_params(6)).unwrap(), 3);
}

/// An orthonormal basis of the null space of `J_m` from its SVD, in the first `NM - 2`
/// columns (the layout the law uses).
fn svd_null_basis<const NM: usize>(data: &Data<NM>) -> SMatrix<f64, NM, NM> {
    let j = dm(&data.j_m);
    let svd = (j.transpose() * &j).symmetric_eigen();
    let mut order: Vec<usize> = (0..NM).collect();
    order.sort_by(|&a, &b| svd.eigenvalues[a].total_cmp(&svd.eigenvalues[b]));
    let mut basis = SMatrix::<f64, NM, NM>::zeros();
    for (k, &i) in order.iter().take(NM - 2).enumerate() {
        for r in 0..NM {
            basis[(r, k)] = svd.eigenvectors[(r, i)];
        }
    }
    basis
}

/// The plant's acceleration under the output-redefinition torque with the free vector `xi`,
/// written out from the scenario's formulas here: NONE's torque plus `(H_m - M H_bm) S xi`.
fn closed_loop_acceleration<const NM: usize>(model: &Model<NM>, state: &State<NM>, reference: &TaskPoint, gains: &GainParams, xi: &SVector<f64, NM>) -> DVector<f64> {
    let mut data = Data::new();
    let mut none = Controller::new(model, Law::None, gains, ControllerConfig::default()).unwrap();
    let tau0 = none.compute(model, &mut data, state, reference, 0.0).unwrap().tau;
    let (jb, jm) = (dm(&data.j_b), dm(&data.j_m));
    let pinv = jm.clone().pseudo_inverse(1e-12).unwrap();
    let gamma = &pinv * &jb;
    let (hb, hbm, hm) = (dm(&data.h_b), dm(&data.h_bm), dm(&data.h_m));
    let m = (hbm.transpose() - &hm * &gamma) * (&hb - &hbm * &gamma).try_inverse().unwrap();
    let s = DMatrix::identity(NM, NM) - &pinv * &jm;
    let tau = DVector::from_column_slice(tau0.as_slice()) + (&hm - &m * &hbm) * s * DVector::from_column_slice(xi.as_slice());
    let qdd = forward_dynamics(model, &mut data, state, &SVector::from_column_slice(tau.as_slice()), &Vector3::zeros(), &Mount::FIXED).unwrap();
    common::to_dvector(&qdd)
}

fn unit<const NM: usize>(j: usize) -> Coordinates<NM> {
    let mut c = Coordinates::zeros();
    if j < 3 {
        c.base[j] = 1.0;
    } else {
        c.arm[j - 3] = 1.0;
    }
    c
}

fn check_linearization<const NM: usize>(model: &Model<NM>, arm: SVector<f64, NM>, gains: &GainParams, seed: u64) {
    let mut rng = Rng::new(seed);
    let n = 3 + NM;
    let mut worst: f64 = 0.0;
    for _ in 0..6 {
        let state = State {
            q: Coordinates { base: rng.vector(0.03), arm: arm + rng.vector::<NM>(0.2) },
            qd: Coordinates { base: rng.vector(0.05), arm: rng.vector(0.3) },
        };
        let mut data = Data::new();
        compute_all_terms(model, &mut data, &state);
        let reference = TaskPoint { position: data.tip + rng.vector::<2>(0.003), velocity: rng.vector::<2>(0.1), acceleration: rng.vector::<2>(0.2) };
        let basis = svd_null_basis(&data);
        let (lin, t, t_inv) = closed_loop_jacobians(model, &mut data, &state, &reference, gains, &basis).unwrap();
        let zero_xi = SVector::<f64, NM>::zeros();
        // Central differences of the real loop along every coordinate, positions and rates.
        let h = 1e-6;
        let mut a21 = DMatrix::zeros(n, n);
        let mut a22 = DMatrix::zeros(n, n);
        for j in 0..n {
            let e = unit::<NM>(j);
            let zero = Coordinates::zeros();
            for (out, dq, dqd) in [(&mut a21, e, zero), (&mut a22, zero, e)] {
                let plus = closed_loop_acceleration(model, &shifted(&state, &dq, &dqd, h), &reference, gains, &zero_xi);
                let minus = closed_loop_acceleration(model, &shifted(&state, &dq, &dqd, -h), &reference, gains, &zero_xi);
                out.set_column(j, &((plus - minus) / (2.0 * h)));
            }
        }
        let blocks = |b: &fbrms::control::coupled::linearize::QBlocks<3, NM>| DMatrix::from_fn(n, n, |r, c| b.get(r, c));
        for (name, exact, fd) in [("A21", blocks(&lin.a21), a21), ("A22", blocks(&lin.a22), a22)] {
            let err = (&exact - &fd).norm() / fd.norm();
            worst = worst.max(err);
            assert!(err < 1e-6, "{NM} links: {name} off by {err:e}");
        }
        // B: the loop is affine in u (xi = N u), so a difference of one unit is exact to rounding.
        for k in 0..NM - 2 {
            let xi = basis.column(k).into_owned();
            let db = (closed_loop_acceleration(model, &state, &reference, gains, &xi) - closed_loop_acceleration(model, &state, &reference, gains, &(-xi))) / 2.0;
            let exact = DVector::from_iterator(n, lin.b_base.column(k).iter().chain(lin.b_arm.column(k).iter()).copied());
            let err = (&exact - &db).norm() / db.norm();
            assert!(err < 1e-9, "{NM} links: B column {k} off by {err:e}");
        }
        // The change of coordinates: T^-1 inverts T, and T's rows are (I, 0), (J_b, J_m), (0, N^T).
        let (td, tid) = (blocks(&t), blocks(&t_inv));
        assert!((&td * &tid - DMatrix::identity(n, n)).norm() < 1e-10);
        let mut expected = DMatrix::zeros(n, n);
        expected.view_mut((0, 0), (3, 3)).fill_with_identity();
        expected.view_mut((3, 0), (2, 3)).copy_from(&dm(&data.j_b));
        expected.view_mut((3, 3), (2, NM)).copy_from(&dm(&data.j_m));
        expected.view_mut((5, 3), (NM - 2, NM)).copy_from(&dm(&basis).columns(0, NM - 2).transpose());
        assert!((td - expected).norm() < 1e-12);
    }
    println!("{NM} links: worst relative difference of the loop's Jacobians from central differences {worst:.2e}");
}

#[test]
fn closed_loop_jacobians_match_central_differences_of_controller_and_plant() {
    let model = Model::<3>::new(&SystemParams::default()).unwrap();
    check_linearization(&model, scenario::initial_arm_angles(), &GainParams::default(), 11);
    let model = Model::<4>::new(&made_up_params(4)).unwrap();
    let gains = GainParams { joint_damping: vec![120.0, 90.0, 60.0, 30.0], ..GainParams::default() };
    check_linearization(&model, SVector::from([-0.3, 0.7, -0.6, 0.5]), &gains, 12);
}

/// The closed loop of the running law (gain and feedforward held, as between refreshes)
/// linearised by central differences of controller and plant at the start of the scenario:
/// its eigenvalues, from nalgebra, all in the left half plane, and the same as those of the
/// law's own `A_z - B_z K` (a similar matrix, from its own Schur form).
#[test]
fn closed_loop_eigenvalues_at_the_start_are_stable() {
    let params = RunParams::default();
    let sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Coupled, scenario::sim_config(&params)).unwrap();
    let (model, start) = (sim.model().clone(), *sim.state());
    let reference = sim.trajectory().sample(0.0);
    let running = sim.controller().clone();
    let derivative = |x: &DVector<f64>| -> DVector<f64> {
        let s = State { q: Coordinates::from_slice(&x.as_slice()[..6]), qd: Coordinates::from_slice(&x.as_slice()[6..]) };
        let mut controller = running.clone();
        let mut data = Data::new();
        let tau = controller.compute(&model, &mut data, &s, &reference, 0.0).unwrap().tau;
        let qdd = forward_dynamics(&model, &mut data, &s, &tau, &Vector3::zeros(), &Mount::FIXED).unwrap();
        DVector::from_iterator(12, s.qd.base.iter().chain(s.qd.arm.iter()).chain(qdd.base.iter()).chain(qdd.arm.iter()).copied())
    };
    let x0 = DVector::from_iterator(12, start.q.base.iter().chain(start.q.arm.iter()).chain(start.qd.base.iter()).chain(start.qd.arm.iter()).copied());
    let mut jac = DMatrix::zeros(12, 12);
    let h = 1e-7;
    for j in 0..12 {
        let mut plus = x0.clone();
        let mut minus = x0.clone();
        plus[j] += h;
        minus[j] -= h;
        jac.set_column(j, &((derivative(&plus) - derivative(&minus)) / (2.0 * h)));
    }
    let mut eig: Vec<nalgebra::Complex<f64>> = jac.complex_eigenvalues().iter().copied().collect();
    eig.sort_by(|a, b| b.re.total_cmp(&a.re));
    println!("closed-loop eigenvalues at the start (from the model): {}", eig.iter().map(|l| format!("{:.4}{:+.4}i", l.re, l.im)).collect::<Vec<_>>().join(", "));
    println!("slowest {:.4}{:+.4}i, fastest {:.1}", eig[0].re, eig[0].im, eig[11].re);
    assert!(eig.iter().all(|l| l.re < 0.0), "an eigenvalue in the right half plane: {eig:?}");
    // The law's own closed loop, A_z - B_z K, is similar to this one at the start.
    let c = running.coupled().unwrap();
    let sys = c.system().unwrap();
    let a_z = sys.a.fixed_view::<12, 12>(0, 0) - sys.b.fixed_view::<12, 1>(0, 0) * c.gain().fixed_view::<1, 12>(0, 0);
    let own = fbrms::linalg::schur::RealSchur::new(&a_z.into_owned()).unwrap().eigenvalues();
    for l in &eig {
        let closest = own.iter().map(|m| (m - l).norm()).fold(f64::INFINITY, f64::min);
        assert!(closest < 1e-4 * l.norm().max(1.0), "eigenvalue {l} of the loop is not one of the law's: {own:?}");
    }
    assert!((c.spectral_abscissa().unwrap() - eig[0].re).abs() < 1e-3, "the law reports a spectral abscissa of {}", c.spectral_abscissa().unwrap());
}

fn check_basis_along_a_run<const NM: usize>(params: &RunParams, steps: usize) {
    let mut sim = scenario::tracking::<planar::Model<NM>, 3, 2, NM>(params, Law::Coupled, scenario::sim_config(params)).unwrap();
    let mut previous: Option<SMatrix<f64, NM, NM>> = None;
    let mut data = Data::new();
    let mut closest: f64 = 1.0;
    for _ in 0..steps {
        sim.step().unwrap();
        let basis = *sim.controller().coupled().unwrap().basis().unwrap();
        compute_all_terms(sim.model(), &mut data, sim.state());
        let n = basis.columns(0, NM - 2).into_owned();
        assert!((n.transpose() * &n - DMatrix::identity(NM - 2, NM - 2)).norm() < 1e-12, "not orthonormal");
        assert!((data.j_m * &n).norm() < 1e-10 * data.j_m.norm(), "not in the null space of J_m");
        assert!(basis.columns(NM - 2, 2).norm() == 0.0, "padding columns must stay zero");
        if let Some(p) = previous {
            // Continuity: consecutive bases are nearly the same frame (no sign flips, no swaps).
            let overlap = p.columns(0, NM - 2).transpose() * &n;
            let smallest = overlap.diagonal().min();
            closest = closest.min(smallest);
            assert!(smallest > 0.999, "the basis jumped: overlap {overlap}");
        }
        previous = Some(basis);
    }
    println!("{NM} links: smallest overlap of consecutive bases {closest:.6}");
}

#[test]
fn the_null_space_basis_is_orthonormal_and_continuous() {
    let params = RunParams { duration: 20.0, ..RunParams::default() };
    check_basis_along_a_run::<3>(&params, 20_000);
    let four: RunParams = RunParams::from_json(FOUR_LINKS).unwrap();
    check_basis_along_a_run::<4>(&RunParams { duration: 10.0, ..four }, 10_000);
}

/// The feedforward's claim: under a constant drift `c`, the loop `u = u_ff - K x` settles
/// where `x^T Q x + u^T R u` is least among all equilibria `A x + B u + c = 0` (the static
/// optimum, solved here from its KKT system).
#[test]
fn feedforward_settles_at_the_static_optimum() {
    let mut rng = Rng::new(5);
    for _ in 0..5 {
        // A damped second-order system with two inputs, like the coupled law's.
        let mut a = SMatrix::<f64, 6, 6>::zeros();
        a.fixed_view_mut::<3, 3>(0, 3).fill_with_identity();
        let stiffness = SMatrix::<f64, 3, 3>::from_fn(|_, _| rng.range(-1.0, 1.0));
        a.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-(stiffness * stiffness.transpose() + SMatrix::<f64, 3, 3>::identity())));
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-SMatrix::<f64, 3, 3>::identity() * 0.1));
        let b = SMatrix::<f64, 6, 2>::from_fn(|r, _| if r >= 3 { rng.range(-1.0, 1.0) } else { 0.0 });
        let qh = SMatrix::<f64, 6, 6>::from_fn(|_, _| rng.range(-1.0, 1.0));
        let care = Care { a, b, q: qh * qh.transpose() + SMatrix::<f64, 6, 6>::identity(), r: 0.3 };
        let c = SVector::<f64, 6>::from_fn(|_, _| rng.range(-1.0, 1.0));
        let p = care.solve_cold::<12>().unwrap().p;
        let k = care.gain(&p);
        let u_ff = care.disturbance_feedforward(&p, &k, &c).unwrap();
        // The loop's equilibrium: (A - B K) x + B u_ff + c = 0.
        let x = -(a - b * k).try_inverse().unwrap() * (b * u_ff + c);
        let u = u_ff - k * x;
        // KKT of min x^T Q x + u^T R u s.t. A x + B u + c = 0: [2Q 0 A^T; 0 2R B^T; A B 0].
        let mut kkt = DMatrix::zeros(14, 14);
        kkt.view_mut((0, 0), (6, 6)).copy_from(&dm(&(care.q * 2.0)));
        kkt.view_mut((6, 6), (2, 2)).copy_from(&(DMatrix::identity(2, 2) * 2.0 * care.r));
        kkt.view_mut((0, 8), (6, 6)).copy_from(&dm(&a.transpose()));
        kkt.view_mut((6, 8), (2, 6)).copy_from(&dm(&b.transpose()));
        kkt.view_mut((8, 0), (6, 6)).copy_from(&dm(&a));
        kkt.view_mut((8, 6), (6, 2)).copy_from(&dm(&b));
        let mut rhs = DVector::zeros(14);
        rhs.rows_mut(8, 6).copy_from(&(-DVector::from_column_slice(c.as_slice())));
        let optimum = kkt.lu().solve(&rhs).unwrap();
        let err = (optimum.rows(0, 6) - DVector::from_column_slice(x.as_slice())).norm() + (optimum.rows(6, 2) - DVector::from_column_slice(u.as_slice())).norm();
        assert!(err < 1e-9 * optimum.norm(), "the loop settles {err:e} away from the static optimum");
    }
}

/// A run saved at 1 s and restored into another simulation built from the same parameters
/// continues bitwise as the original (the law's basis, anchor, gains and Riccati state travel).
#[test]
fn a_saved_run_continues_bitwise() {
    let params = RunParams { duration: 3.0, ..RunParams::default() };
    let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Coupled, scenario::sim_config(&params)).unwrap();
    sim.run_until(1.0, |_| {}).unwrap();
    let mut saved = Vec::new();
    sim.export_plain(&mut saved);
    sim.run_until(2.0, |_| {}).unwrap();
    let mut other = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, Law::Coupled, scenario::sim_config(&params)).unwrap();
    other.run_until(0.3, |_| {}).unwrap();
    other.import_plain(&mut fbrms::state_io::PlainSource::new(&saved)).unwrap();
    other.run_until(2.0, |_| {}).unwrap();
    assert_eq!(format!("{:?}", sim.state()), format!("{:?}", other.state()));
    assert_eq!(format!("{:?}", sim.controller().output()), format!("{:?}", other.controller().output()));
    assert_eq!(sim.metrics().base_energy_integral.to_bits(), other.metrics().base_energy_integral.to_bits());
}
