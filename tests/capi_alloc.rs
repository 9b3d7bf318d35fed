//! The per-call paths of the C ABI allocate nothing on success: a counting global allocator
//! watches `fbrms_model_*` (planar and spatial models), `fbrms_controller_torque` (every
//! law) and `fbrms_sim_step`, on planar and spatial models.

use std::ptr;

use fbrms::capi::*;

#[path = "common/counting_allocator.rs"]
mod counting_allocator;
use counting_allocator::allocations_in;

#[test]
fn per_call_paths_do_not_allocate() {
    let mut m = ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_default(&mut m) }, FbrmsStatus::Ok);
    let mut gains = std::mem::MaybeUninit::new(FbrmsGains::sized());
    assert_eq!(unsafe { fbrms_gains_default(gains.as_mut_ptr()) }, FbrmsStatus::Ok);
    let gains = unsafe { gains.assume_init() };
    let q = [0.01, -0.01, 0.001, -0.344, 0.785, -1.049];
    let qd = [0.02, 0.01, -0.003, 0.1, -0.2, 0.3];
    let tau = [10.0, 5.0, -1.0];
    let (mut h, mut c, mut j, mut x, mut a, mut qdd, mut e) = ([0.0; 36], [0.0; 6], [0.0; 12], [0.0; 2], [0.0; 2], [0.0; 6], 0.0);
    let (n, ()) = allocations_in(|| unsafe {
        for _ in 0..100 {
            assert_eq!(fbrms_model_mass_matrix(m, q.as_ptr(), h.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_bias_forces(m, q.as_ptr(), qd.as_ptr(), c.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_jacobian(m, q.as_ptr(), j.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_end_effector(m, q.as_ptr(), x.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_jacobian_dot_qd(m, q.as_ptr(), qd.as_ptr(), a.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_forward_dynamics(m, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), ptr::null(), qdd.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_base_energy(m, q.as_ptr(), qd.as_ptr(), &mut e), FbrmsStatus::Ok);
        }
    });
    assert_eq!(n, 0, "model functions allocated {n} times");

    for law in [FBRMS_LAW_NONE, FBRMS_LAW_MBDF, FBRMS_LAW_BEDP, FBRMS_LAW_LQR, FBRMS_LAW_COUPLED] {
        let mut ctrl = ptr::null_mut();
        assert_eq!(unsafe { fbrms_controller_new(m, law, &gains, &mut ctrl) }, FbrmsStatus::Ok);
        let (x_d, v, acc) = (x, [0.01, 0.0], [0.0, 0.02]);
        let mut out = [0.0; 3];
        let mut diag = std::mem::MaybeUninit::new(FbrmsDiagnostics::sized());
        // The first LQR or COUPLED call solves its Riccati equation from scratch; count the updates after it.
        assert_eq!(unsafe { fbrms_controller_torque(ctrl, q.as_ptr(), qd.as_ptr(), x_d.as_ptr(), v.as_ptr(), acc.as_ptr(), out.as_mut_ptr()) }, FbrmsStatus::Ok);
        let (n, ()) = allocations_in(|| unsafe {
            let mut qk = q;
            for k in 0..100 {
                qk[3] = q[3] + 1e-4 * k as f64; // drift so that LQR's H_b changes
                assert_eq!(fbrms_controller_torque(ctrl, qk.as_ptr(), qd.as_ptr(), x_d.as_ptr(), v.as_ptr(), acc.as_ptr(), out.as_mut_ptr()), FbrmsStatus::Ok);
                assert_eq!(fbrms_controller_diagnostics(ctrl, diag.as_mut_ptr()), FbrmsStatus::Ok);
            }
        });
        assert_eq!(n, 0, "law {law}: fbrms_controller_torque allocated {n} times");
        unsafe { fbrms_controller_free(ctrl) };
    }

    let mut sim = ptr::null_mut();
    assert_eq!(unsafe { fbrms_sim_new(m, FBRMS_LAW_LQR, &gains, 1e-3, &mut sim) }, FbrmsStatus::Ok);
    let mut metrics = std::mem::MaybeUninit::new(FbrmsMetrics::sized());
    let mut t = 0.0;
    let (n, ()) = allocations_in(|| unsafe {
        assert_eq!(fbrms_sim_step(sim, 2000), FbrmsStatus::Ok);
        assert_eq!(fbrms_sim_metrics(sim, metrics.as_mut_ptr()), FbrmsStatus::Ok);
        assert_eq!(fbrms_sim_time(sim, &mut t), FbrmsStatus::Ok);
    });
    assert_eq!(n, 0, "fbrms_sim_step allocated {n} times");
    assert_eq!(t, 2.0);
    unsafe {
        fbrms_sim_free(sim);
        fbrms_model_free(m);
    }
}

#[test]
fn spatial_model_calls_do_not_allocate() {
    let json = std::ffi::CString::new(serde_json::to_string(&fbrms::multibody::spatial::spatial7()).unwrap()).unwrap();
    let mut m = ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_from_json(json.as_ptr(), &mut m) }, FbrmsStatus::Ok);
    let q: Vec<f64> = (0..13).map(|i| 0.05 * i as f64 - 0.2).collect();
    let qd: Vec<f64> = (0..13).map(|i| 0.3 - 0.04 * i as f64).collect();
    let (tau, f) = ([5.0; 7], [1.0, -2.0, 3.0, -4.0, 5.0, -6.0]);
    let (mut h, mut c, mut j, mut x, mut a, mut qdd, mut e) = ([0.0; 169], [0.0; 13], [0.0; 39], [0.0; 3], [0.0; 3], [0.0; 13], 0.0);
    let (mut k, mut d, mut kk, mut dd) = ([0.0; 6], [0.0; 6], [0.0; 36], [0.0; 36]);
    let (mut nb, mut nm, mut nt) = (0, 0, 0);
    let (n, ()) = allocations_in(|| unsafe {
        for _ in 0..100 {
            assert_eq!(fbrms_model_dims(m, &mut nb, &mut nm, &mut nt), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_base_spring(m, k.as_mut_ptr(), d.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_base_spring_matrices(m, kk.as_mut_ptr(), dd.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_mass_matrix(m, q.as_ptr(), h.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_bias_forces(m, q.as_ptr(), qd.as_ptr(), c.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_jacobian(m, q.as_ptr(), j.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_end_effector(m, q.as_ptr(), x.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_jacobian_dot_qd(m, q.as_ptr(), qd.as_ptr(), a.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_forward_dynamics(m, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), f.as_ptr(), qdd.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_model_base_energy(m, q.as_ptr(), qd.as_ptr(), &mut e), FbrmsStatus::Ok);
        }
    });
    assert_eq!(n, 0, "spatial model functions allocated {n} times");
    unsafe { fbrms_model_free(m) };
}

#[test]
fn spatial_simulation_steps_and_controller_calls_do_not_allocate() {
    let json = std::ffi::CString::new(serde_json::to_string(&fbrms::multibody::spatial::spatial7()).unwrap()).unwrap();
    let mut m = ptr::null_mut();
    assert_eq!(unsafe { fbrms_model_new_from_json(json.as_ptr(), &mut m) }, FbrmsStatus::Ok);
    let mut gains = FbrmsGains::sized();
    assert_eq!(unsafe { fbrms_gains_for_model(m, &mut gains) }, FbrmsStatus::Ok);
    for law in [FBRMS_LAW_NONE, FBRMS_LAW_MBDF, FBRMS_LAW_BEDP, FBRMS_LAW_LQR, FBRMS_LAW_COUPLED] {
        let mut sim = ptr::null_mut();
        assert_eq!(unsafe { fbrms_sim_new(m, law, &gains, 1e-3, &mut sim) }, FbrmsStatus::Ok);
        let (mut q, mut qd, mut x, mut v, mut a, mut force) = ([0.0; 13], [0.0; 13], [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 6]);
        let (mut metrics, mut diag) = (FbrmsMetrics::sized(), FbrmsDiagnostics::sized());
        let zero = [0.0; 6];
        // The first step solves LQR's and COUPLED's Riccati equations from scratch; count after it.
        assert_eq!(unsafe { fbrms_sim_step(sim, 1) }, FbrmsStatus::Ok);
        let (n, ()) = allocations_in(|| unsafe {
            // 200 ms: COUPLED re-linearises four times (every 50 ms).
            assert_eq!(fbrms_sim_step(sim, 200), FbrmsStatus::Ok);
            assert_eq!(fbrms_sim_set_mount(sim, zero.as_ptr(), zero.as_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_sim_set_base_force(sim, zero.as_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_sim_mount_force(sim, force.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_sim_state(sim, q.as_mut_ptr(), qd.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_sim_reference(sim, x.as_mut_ptr(), v.as_mut_ptr(), a.as_mut_ptr()), FbrmsStatus::Ok);
            assert_eq!(fbrms_sim_metrics(sim, &mut metrics), FbrmsStatus::Ok);
            assert_eq!(fbrms_sim_diagnostics(sim, &mut diag), FbrmsStatus::Ok);
        });
        assert_eq!(n, 0, "law {law}: the spatial simulation's calls allocated {n} times");
        unsafe { fbrms_sim_free(sim) };

        let mut ctrl = ptr::null_mut();
        assert_eq!(unsafe { fbrms_controller_new(m, law, &gains, &mut ctrl) }, FbrmsStatus::Ok);
        let mut tau = [0.0; 7];
        assert_eq!(unsafe { fbrms_controller_torque(ctrl, q.as_ptr(), qd.as_ptr(), x.as_ptr(), v.as_ptr(), a.as_ptr(), tau.as_mut_ptr()) }, FbrmsStatus::Ok);
        let (n, ()) = allocations_in(|| unsafe {
            let mut qk = q;
            for k in 0..50 {
                qk[8] = q[8] + 1e-4 * k as f64;
                assert_eq!(fbrms_controller_torque(ctrl, qk.as_ptr(), qd.as_ptr(), x.as_ptr(), v.as_ptr(), a.as_ptr(), tau.as_mut_ptr()), FbrmsStatus::Ok);
            }
        });
        assert_eq!(n, 0, "law {law}: the spatial fbrms_controller_torque allocated {n} times");
        unsafe { fbrms_controller_free(ctrl) };
    }
    unsafe { fbrms_model_free(m) };
}
