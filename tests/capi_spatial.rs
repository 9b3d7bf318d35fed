//! The C ABI's model functions on spatial models, called from Rust through their
//! `extern "C"` functions: sizes, every term bit for bit against the Rust core at random
//! states, the springs, which text makes which model, hostile input (controllers and
//! simulations of spatial models: tests/capi_spatial_sim.rs).

use std::ffi::{CStr, CString};
use std::ptr;
use std::sync::atomic::{AtomicU64, Ordering};

use fbrms::capi::*;
use fbrms::multibody::spatial::{self, planar6, spatial7, SpatialSystemParams};
use fbrms::multibody::{base_energy, forward_dynamics, Coordinates, Data, DataOf, MountFrame, Multibody, State};
use nalgebra::SVector;

fn last_message() -> String {
    unsafe { CStr::from_ptr(fbrms_last_error_message()) }.to_str().unwrap().to_owned()
}

fn new_model(json: &str) -> Result<*mut FbrmsModel, (FbrmsStatus, String)> {
    let text = CString::new(json).unwrap();
    let mut m = ptr::null_mut();
    match unsafe { fbrms_model_new_from_json(text.as_ptr(), &mut m) } {
        FbrmsStatus::Ok => {
            assert!(!m.is_null());
            Ok(m)
        }
        status => {
            assert!(m.is_null(), "a failed creation hands out no handle");
            Err((status, last_message()))
        }
    }
}

fn model(json: &str) -> *mut FbrmsModel {
    new_model(json).unwrap_or_else(|(status, message)| panic!("{status:?}: {message}"))
}

fn json_of(params: &SpatialSystemParams) -> String {
    serde_json::to_string(params).unwrap()
}

fn dims(m: *const FbrmsModel) -> (usize, usize, usize) {
    let (mut nb, mut nm, mut nt) = (0, 0, 0);
    assert_eq!(unsafe { fbrms_model_dims(m, &mut nb, &mut nm, &mut nt) }, FbrmsStatus::Ok);
    (nb, nm, nt)
}

/// A deterministic stream of uniform numbers (splitmix64).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }

    fn vector(&mut self, len: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..len).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// spatial7 on full symmetric positive definite springs and dampers, its joints turned off
/// the axes (general axes, rotated joint frames), tracking x and z.
fn general_system() -> SpatialSystemParams {
    let mut p = spatial7();
    let k = p.base_stiffness;
    p.base_stiffness_matrix = Some(std::array::from_fn(|r| std::array::from_fn(|c| if r == c { k[r] } else { 10.0 + (r + c) as f64 })));
    p.base_damping_matrix = Some(std::array::from_fn(|r| std::array::from_fn(|c| if r == c { 5.0 + r as f64 } else { 0.5 })));
    for (i, j) in p.joints.iter_mut().enumerate() {
        let t = i as f64;
        j.rpy = [0.3 - 0.1 * t, 0.05 * t, -0.2 + 0.07 * t];
        j.axis = [0.2 * (t - 3.0), 1.0 - 0.1 * t, 0.5];
    }
    p.task = "xz".into();
    p
}

/// Every term of the C functions against the core's `compute_all_terms`, `forward_dynamics`
/// and `base_energy` at `count` random states, bit for bit.
fn terms_equal_the_core<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(core: &M, m: *mut FbrmsModel, seed: u64, count: usize) {
    assert_eq!(dims(m), (NB, NM, NT));
    let n = NB + NM;
    let mut data: DataOf<M, NB, NT, NM> = Data::new();
    let mut rng = Rng(seed);
    for _ in 0..count {
        let mut q = rng.vector(n, -0.5, 0.5);
        for v in &mut q[NB..] {
            *v *= 2.0 * std::f64::consts::PI;
        }
        let qd = rng.vector(n, -1.5, 1.5);
        let tau = rng.vector(NM, -100.0, 100.0);
        let f_base = rng.vector(NB, -100.0, 100.0);
        let state = State { q: Coordinates::<NB, NM>::from_slice(&q), qd: Coordinates::from_slice(&qd) };
        core.compute_all_terms(&mut data, &state);

        let (mut h, mut expected_h) = (vec![0.0; n * n], vec![0.0; n * n]);
        assert_eq!(unsafe { fbrms_model_mass_matrix(m, q.as_ptr(), h.as_mut_ptr()) }, FbrmsStatus::Ok);
        data.write_mass_matrix(&mut expected_h);
        assert_eq!(h, expected_h, "H");
        // Column-major: entry (0, NB) (H_bm's first) sits at column NB.
        assert_eq!(h[NB * n], data.h_bm[(0, 0)]);

        let mut c = vec![0.0; n];
        assert_eq!(unsafe { fbrms_model_bias_forces(m, q.as_ptr(), qd.as_ptr(), c.as_mut_ptr()) }, FbrmsStatus::Ok);
        assert_eq!(&c[..NB], data.c_b.as_slice(), "C_b");
        assert_eq!(&c[NB..], data.c_m.as_slice(), "C_m");

        let mut x = vec![0.0; NT];
        assert_eq!(unsafe { fbrms_model_end_effector(m, q.as_ptr(), x.as_mut_ptr()) }, FbrmsStatus::Ok);
        assert_eq!(x, data.tip.as_slice(), "tip");

        let (mut j, mut expected_j) = (vec![0.0; NT * n], vec![0.0; NT * n]);
        assert_eq!(unsafe { fbrms_model_jacobian(m, q.as_ptr(), j.as_mut_ptr()) }, FbrmsStatus::Ok);
        data.write_jacobian(&mut expected_j);
        assert_eq!(j, expected_j, "J");
        assert_eq!(j[NT * NB], data.j_m[(0, 0)], "column-major: J_m's first column after n_b of J_b");

        let mut a = vec![0.0; NT];
        assert_eq!(unsafe { fbrms_model_jacobian_dot_qd(m, q.as_ptr(), qd.as_ptr(), a.as_mut_ptr()) }, FbrmsStatus::Ok);
        assert_eq!(a, data.jdot_qd.as_slice(), "Jdot qd");

        let mut e = 0.0;
        assert_eq!(unsafe { fbrms_model_base_energy(m, q.as_ptr(), qd.as_ptr(), &mut e) }, FbrmsStatus::Ok);
        assert_eq!(e, base_energy(core, &data, &state, &<M::Mount as MountFrame<NB>>::FIXED), "E_b");

        let mut qdd = vec![0.0; n];
        assert_eq!(unsafe { fbrms_model_forward_dynamics(m, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), f_base.as_ptr(), qdd.as_mut_ptr()) }, FbrmsStatus::Ok);
        let expected = forward_dynamics(core, &mut data, &state, &SVector::from_column_slice(&tau), &SVector::from_column_slice(&f_base), &<M::Mount as MountFrame<NB>>::FIXED).unwrap();
        let mut flat = vec![0.0; n];
        expected.write_to(&mut flat);
        assert_eq!(qdd, flat, "qdd");
        // NULL f_base is a zero generalized force on the base.
        assert_eq!(unsafe { fbrms_model_forward_dynamics(m, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), ptr::null(), qdd.as_mut_ptr()) }, FbrmsStatus::Ok);
        let expected = forward_dynamics(core, &mut data, &state, &SVector::from_column_slice(&tau), &SVector::zeros(), &<M::Mount as MountFrame<NB>>::FIXED).unwrap();
        expected.write_to(&mut flat);
        assert_eq!(qdd, flat, "qdd without f_base");
    }
}

#[test]
fn spatial_terms_equal_the_core_bit_for_bit() {
    let m = model(&json_of(&spatial7()));
    assert_eq!(dims(m), (6, 7, 3));
    terms_equal_the_core(&spatial::Model::<3, 7>::new(&spatial7()).unwrap(), m, 7, 50);
    unsafe { fbrms_model_free(m) };

    let m = model(&json_of(&planar6()));
    assert_eq!(dims(m), (6, 3, 2));
    terms_equal_the_core(&spatial::Model::<2, 3>::new(&planar6()).unwrap(), m, 6, 50);
    unsafe { fbrms_model_free(m) };

    let general = general_system();
    let m = model(&json_of(&general));
    terms_equal_the_core(&spatial::Model::<2, 7>::new(&general).unwrap(), m, 27, 50);
    unsafe { fbrms_model_free(m) };
}

#[test]
fn planar_models_keep_their_sizes_and_terms() {
    let mut m = ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_default(&mut m) }, FbrmsStatus::Ok);
    terms_equal_the_core(&fbrms::multibody::planar::Model::<3>::new(&fbrms::SystemParams::default()).unwrap(), m, 3, 20);
    unsafe { fbrms_model_free(m) };
    let link = r#"{"mass": 50, "inertia": 10, "length": 1.2, "com": 0.6}"#;
    let json = format!(r#"{{"model": "planar", "links": [{link}, {link}, {link}, {link}, {link}]}}"#);
    let m = model(&json);
    let params = fbrms::SystemParams::from_json(&format!(r#"{{"links": [{link}, {link}, {link}, {link}, {link}]}}"#)).unwrap();
    terms_equal_the_core(&fbrms::multibody::planar::Model::<5>::new(&params).unwrap(), m, 5, 20);
    unsafe { fbrms_model_free(m) };
}

#[test]
fn the_text_tells_planar_from_spatial() {
    // A `model` key alone: every field the scenario's of that model.
    for (json, sizes) in [(r#"{"model": "spatial"}"#, (6, 7, 3)), (r#"{"model": "planar"}"#, (3, 3, 2)), ("{}", (3, 3, 2)), (r#"{"joints": [{"xyz": [1, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1]}, {"xyz": [1, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1], "body": {"mass": 10, "com": [0.5, 0, 0], "inertia": [1, 0, 0, 1, 0, 1]}}], "task": "xy"}"#, (6, 2, 2))] {
        let m = model(json);
        assert_eq!(dims(m), sizes, "{json}");
        unsafe { fbrms_model_free(m) };
    }
    // `{"model": "spatial"}` is spatial7 itself, bit for bit.
    let (a, b) = (model(r#"{"model": "spatial"}"#), model(&json_of(&spatial7())));
    let q: Vec<f64> = (0..13).map(|i| 0.1 * i as f64 - 0.4).collect();
    let (mut ha, mut hb) = ([0.0; 169], [1.0; 169]);
    unsafe {
        assert_eq!(fbrms_model_mass_matrix(a, q.as_ptr(), ha.as_mut_ptr()), FbrmsStatus::Ok);
        assert_eq!(fbrms_model_mass_matrix(b, q.as_ptr(), hb.as_mut_ptr()), FbrmsStatus::Ok);
        fbrms_model_free(a);
        fbrms_model_free(b);
    }
    assert_eq!(ha, hb);
    // A `model` key over a full spatial file changes nothing.
    let mut tagged: serde_json::Value = serde_json::to_value(general_system()).unwrap();
    tagged["model"] = "spatial".into();
    let (a, b) = (model(&tagged.to_string()), model(&json_of(&general_system())));
    let (mut ka, mut kb) = ([0.0; 36], [1.0; 36]);
    let (mut da, mut db) = ([0.0; 36], [1.0; 36]);
    let (mut xa, mut xb) = ([0.0; 2], [1.0; 2]);
    unsafe {
        assert_eq!(fbrms_model_base_spring_matrices(a, ka.as_mut_ptr(), da.as_mut_ptr()), FbrmsStatus::Ok);
        assert_eq!(fbrms_model_base_spring_matrices(b, kb.as_mut_ptr(), db.as_mut_ptr()), FbrmsStatus::Ok);
        assert_eq!(fbrms_model_end_effector(a, q.as_ptr(), xa.as_mut_ptr()), FbrmsStatus::Ok);
        assert_eq!(fbrms_model_end_effector(b, q.as_ptr(), xb.as_mut_ptr()), FbrmsStatus::Ok);
        fbrms_model_free(a);
        fbrms_model_free(b);
    }
    assert_eq!((ka, da, xa), (kb, db, xb));

    // What is neither, or both, is refused in one line naming the fields.
    let spatial_joint = r#"{"xyz": [1, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1]}"#;
    let planar_link = r#"{"mass": 50, "inertia": 10, "length": 1.2, "com": 0.6}"#;
    for (json, status, named) in [
        (format!(r#"{{"links": [{planar_link}, {planar_link}], "joints": [{spatial_joint}, {spatial_joint}]}}"#), FbrmsStatus::Json, "both `links`"),
        (format!(r#"{{"model": "planar", "joints": [{spatial_joint}, {spatial_joint}]}}"#), FbrmsStatus::Json, "`joints` describes a spatial arm but `model` is \"planar\""),
        (format!(r#"{{"model": "spatial", "links": [{planar_link}, {planar_link}]}}"#), FbrmsStatus::Json, "`links` describes a planar arm but `model` is \"spatial\""),
        (r#"{"model": "cartesian"}"#.into(), FbrmsStatus::Json, "`model` must be \"planar\" or \"spatial\", got \"cartesian\""),
        (r#"{"model": 3}"#.into(), FbrmsStatus::Json, "`model` must be \"planar\" or \"spatial\", got 3"),
        (r#"{"model": "spatial", "task": "xy", "task": "xyz"}"#.into(), FbrmsStatus::Json, "duplicate field `task`"),
        (r#"{"model": "spatial", "base": {"mass": 1, "mass": 2}}"#.into(), FbrmsStatus::Json, "duplicate field `mass`"),
        (r#"{"joints": [], "task": "xy", "task": "xyz"}"#.into(), FbrmsStatus::Json, "duplicate field `task`"),
        (r#"{"joints": [{"xyz": [1, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1], "bdy": null}]}"#.into(), FbrmsStatus::Json, "`joints[0]` has unknown field `bdy`"),
        (r#"{"joints": [{"xyz": [1, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1]}]}"#.into(), FbrmsStatus::Json, "JSON error"),
        (r#"{"model": "spatial", "base": {"mass": -1, "com": [0, 0, 0], "inertia": [1, 0, 0, 1, 0, 1]}}"#.into(), FbrmsStatus::InvalidParameter, "`base.mass`"),
        // A spatial body is given whole (as the parameter type asks).
        (r#"{"model": "spatial", "base": {"mass": 100}}"#.into(), FbrmsStatus::Json, "missing field `com`"),
        (r#"{"model": "spatial", "base_stiffness": [1, 1, 1, 1, 1, -1]}"#.into(), FbrmsStatus::InvalidParameter, "`base_stiffness[5]`"),
        (r#"{"model": "spatial", "task": "zx"}"#.into(), FbrmsStatus::InvalidParameter, "`task`"),
        (r#"{"model": "spatial", "joints": [{"xyz": [1, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 0]}, {"xyz": [1, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1]}, {"xyz": [1, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1]}]}"#.into(), FbrmsStatus::InvalidParameter, "`joints[0].axis`"),
        (format!(r#"{{"joints": [{}]}}"#, vec![spatial_joint; 8].join(", ")), FbrmsStatus::InvalidParameter, "`joints`: spatial arms of 8 joints"),
        (format!(r#"{{"joints": [{spatial_joint}, {spatial_joint}], "task": "x"}}"#), FbrmsStatus::InvalidParameter, "`joints`: spatial arms of 2 joints tracking 1 rows"),
    ] {
        let (got, message) = new_model(&json).map(|m| unsafe { fbrms_model_free(m) }).expect_err(&json);
        assert_eq!(got, status, "{json}: {message}");
        assert!(message.contains(named), "{json}: {message}");
        assert!(!message.contains('\n') && message.len() < 200, "{message}");
    }
}

#[test]
fn springs_diagonal_or_whole() {
    let m = model(&json_of(&spatial7()));
    let (mut k, mut d) = ([f64::NAN; 6], [f64::NAN; 6]);
    assert_eq!(unsafe { fbrms_model_base_spring(m, k.as_mut_ptr(), d.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!((k, d), (spatial7().base_stiffness, spatial7().base_damping));
    let (mut kk, mut dd) = ([f64::NAN; 36], [f64::NAN; 36]);
    assert_eq!(unsafe { fbrms_model_base_spring_matrices(m, kk.as_mut_ptr(), dd.as_mut_ptr()) }, FbrmsStatus::Ok);
    for c in 0..6 {
        for r in 0..6 {
            assert_eq!(kk[6 * c + r], if r == c { k[r] } else { 0.0 });
            assert_eq!(dd[6 * c + r], 0.0);
        }
    }
    unsafe { fbrms_model_free(m) };

    // Full matrices: whole through the matrices' function; the diagonals' refuses, writing nothing.
    let general = general_system();
    let m = model(&json_of(&general));
    let (mut k, mut d) = ([-1.0; 6], [-1.0; 6]);
    assert_eq!(unsafe { fbrms_model_base_spring(m, k.as_mut_ptr(), d.as_mut_ptr()) }, FbrmsStatus::WrongSize);
    assert!(last_message().contains("fbrms_model_base_spring_matrices"), "{}", last_message());
    assert_eq!((k, d), ([-1.0; 6], [-1.0; 6]));
    assert_eq!(unsafe { fbrms_model_base_spring_matrices(m, kk.as_mut_ptr(), dd.as_mut_ptr()) }, FbrmsStatus::Ok);
    let (full_k, full_d) = (general.base_stiffness_matrix.unwrap(), general.base_damping_matrix.unwrap());
    for c in 0..6 {
        for r in 0..6 {
            assert_eq!(kk[6 * c + r], full_k[r][c]);
            assert_eq!(dd[6 * c + r], full_d[r][c]);
        }
    }
    assert_eq!(unsafe { fbrms_model_base_spring_matrices(m, ptr::null_mut(), dd.as_mut_ptr()) }, FbrmsStatus::NullPointer);
    unsafe { fbrms_model_free(m) };
    // Only the damping full: refused as well (its diagonal would misstate D_b).
    let mut damped = spatial7();
    damped.base_damping_matrix = general.base_damping_matrix;
    let m = model(&json_of(&damped));
    assert_eq!(unsafe { fbrms_model_base_spring(m, k.as_mut_ptr(), d.as_mut_ptr()) }, FbrmsStatus::WrongSize);
    assert!(last_message().contains("D_b"), "{}", last_message());
    unsafe { fbrms_model_free(m) };

    // Planar: 3x3 diagonal, the diagonal as fbrms_model_base_spring gives it.
    let mut m = ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_default(&mut m) }, FbrmsStatus::Ok);
    let (mut k3, mut d3, mut kk3, mut dd3) = ([0.0; 3], [0.0; 3], [f64::NAN; 9], [f64::NAN; 9]);
    assert_eq!(unsafe { fbrms_model_base_spring(m, k3.as_mut_ptr(), d3.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(k3, [1748.0, 751.0, 39321.0]);
    assert_eq!(unsafe { fbrms_model_base_spring_matrices(m, kk3.as_mut_ptr(), dd3.as_mut_ptr()) }, FbrmsStatus::Ok);
    assert_eq!(kk3, [1748.0, 0.0, 0.0, 0.0, 751.0, 0.0, 0.0, 0.0, 39321.0]);
    assert_eq!(dd3, [0.0; 9]);
    unsafe { fbrms_model_free(m) };
}

#[test]
fn hostile_input_is_refused_and_nothing_written() {
    let m = model(&json_of(&spatial7()));
    let n = 13;
    let q: Vec<f64> = (0..n).map(|i| 0.05 * i as f64).collect();
    let qd: Vec<f64> = (0..n).map(|i| 0.1 - 0.02 * i as f64).collect();
    let tau = [1.0; 7];
    let mut h = vec![-7.0; n * n];
    unsafe {
        assert_eq!(fbrms_model_mass_matrix(m, ptr::null(), h.as_mut_ptr()), FbrmsStatus::NullPointer);
        assert!(last_message().contains("`q`"), "{}", last_message());
        assert_eq!(fbrms_model_mass_matrix(m, q.as_ptr(), ptr::null_mut()), FbrmsStatus::NullPointer);
        assert_eq!(fbrms_model_mass_matrix(ptr::null_mut(), q.as_ptr(), h.as_mut_ptr()), FbrmsStatus::NullPointer);
        // The last coordinate (joint 7) is read: a NaN there is seen.
        let mut bad = q.clone();
        bad[12] = f64::NAN;
        assert_eq!(fbrms_model_mass_matrix(m, bad.as_ptr(), h.as_mut_ptr()), FbrmsStatus::NonFinite);
        assert_eq!(fbrms_model_jacobian(m, bad.as_ptr(), h.as_mut_ptr()), FbrmsStatus::NonFinite);
        let mut c = vec![-7.0; n];
        assert_eq!(fbrms_model_bias_forces(m, q.as_ptr(), bad.as_ptr(), c.as_mut_ptr()), FbrmsStatus::NonFinite);
        assert!(last_message().contains("`qd`"), "{}", last_message());
        // Misaligned arrays.
        let raw = [0.0f64; 20];
        let misaligned = (raw.as_ptr() as *const u8).add(1) as *const f64;
        assert_eq!(fbrms_model_end_effector(m, misaligned, c.as_mut_ptr()), FbrmsStatus::MisalignedPointer);
        // f_base: six entries read, the sixth checked.
        let mut f = [0.0; 6];
        f[5] = f64::INFINITY;
        assert_eq!(fbrms_model_forward_dynamics(m, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), f.as_ptr(), c.as_mut_ptr()), FbrmsStatus::NonFinite);
        assert!(last_message().contains("f_base"), "{}", last_message());
        let mut t = tau;
        t[6] = f64::NAN;
        assert_eq!(fbrms_model_forward_dynamics(m, q.as_ptr(), qd.as_ptr(), t.as_ptr(), ptr::null(), c.as_mut_ptr()), FbrmsStatus::NonFinite);
        assert!(last_message().contains("tau"), "{}", last_message());
        // Results that overflow are a status, never OK with a NaN or infinity written.
        let mut fast = qd.clone();
        fast[4] = 1e300;
        assert_eq!(fbrms_model_bias_forces(m, q.as_ptr(), fast.as_ptr(), c.as_mut_ptr()), FbrmsStatus::NonFinite);
        assert_eq!(fbrms_model_forward_dynamics(m, q.as_ptr(), fast.as_ptr(), tau.as_ptr(), ptr::null(), c.as_mut_ptr()), FbrmsStatus::NonFinite);
        let mut far = q.clone();
        far[0] = 1e200;
        let mut e = -7.0;
        assert_eq!(fbrms_model_base_energy(m, far.as_ptr(), qd.as_ptr(), &mut e), FbrmsStatus::NonFinite);
        assert_eq!(e, -7.0);
        assert!(h.iter().chain(&c).all(|v| *v == -7.0), "a refused call writes nothing");
        let (mut nb, mut nm) = (0, 0);
        assert_eq!(fbrms_model_dims(m, &mut nb, &mut nm, ptr::null_mut()), FbrmsStatus::NullPointer);
        fbrms_model_free(m);
        // A freed handle is refused, not used.
        assert_eq!(fbrms_model_mass_matrix(m, q.as_ptr(), h.as_mut_ptr()), FbrmsStatus::InvalidHandle);
        let mut nt = 0;
        assert_eq!(fbrms_model_dims(m, &mut nb, &mut nm, &mut nt), FbrmsStatus::InvalidHandle);
    }
    // Text that is not UTF-8, or NULL.
    let mut out = ptr::null_mut();
    let bytes = b"{\"model\": \"spatial\xff\"}\0";
    assert_eq!(unsafe { fbrms_model_new_from_json(bytes.as_ptr().cast(), &mut out) }, FbrmsStatus::Json);
    assert_eq!(unsafe { fbrms_model_new_from_json(ptr::null(), &mut out) }, FbrmsStatus::NullPointer);
    assert!(out.is_null());
}

#[derive(Clone, Copy)]
struct Shared(*mut FbrmsModel);
unsafe impl Send for Shared {}
unsafe impl Sync for Shared {}
impl Shared {
    fn get(self) -> *mut FbrmsModel {
        self.0
    }
}

#[test]
fn one_spatial_handle_on_two_threads_is_right_or_busy() {
    let m = model(&json_of(&spatial7()));
    let q: Vec<f64> = (0..13).map(|i| 0.03 * i as f64 - 0.1).collect();
    let mut expected = vec![0.0; 169];
    assert_eq!(unsafe { fbrms_model_mass_matrix(m, q.as_ptr(), expected.as_mut_ptr()) }, FbrmsStatus::Ok);
    let shared = Shared(m);
    let busy = AtomicU64::new(0);
    std::thread::scope(|scope| {
        for _ in 0..2 {
            let (busy, expected, q) = (&busy, &expected, &q);
            scope.spawn(move || {
                for _ in 0..5000 {
                    let mut h = vec![0.0; 169];
                    match unsafe { fbrms_model_mass_matrix(shared.get(), q.as_ptr(), h.as_mut_ptr()) } {
                        FbrmsStatus::Ok => assert_eq!(&h, expected),
                        FbrmsStatus::HandleBusy => {
                            busy.fetch_add(1, Ordering::Relaxed);
                        }
                        other => panic!("{other:?}: {}", last_message()),
                    }
                }
            });
        }
    });
    println!("{} calls refused as busy", busy.load(Ordering::Relaxed));
    unsafe { fbrms_model_free(m) };
}
