//! The spatial model's 6-DoF mount: the fixed mount reproduces the ground-anchored runs bit
//! for bit; a constant mount pose turned about all three axes, with everything relative to
//! it, changes the runs only by the base chart's curvature (measured here); the forces on
//! base and mount are the spring energy's gradients (central differences over the base's
//! coordinates and over small rigid motions of the mount) and the dampers only dissipate;
//! planar6 on a mount in the plane reproduces the planar mount; bad mounts are refused.

mod common;

use common::Rng;
use fbrms::multibody::spatial::{self, Model, Mount, State};
use fbrms::multibody::{base_energy, planar, Coordinates, MountFrame, Multibody};
use fbrms::params::spatial::{planar6_run, spatial7_run, SpatialSystemParams};
use fbrms::sim::scenario::{self, LoopStart};
use fbrms::sim::trajectory::FigureEight;
use fbrms::sim::Simulation;
use fbrms::{Law, RunParams};
use nalgebra::{Matrix3, Matrix6, SVector, Vector3, Vector6};

type Spatial7 = Model<3, 7>;
type Planar6 = Model<2, 3>;

/// `q` (base, arm) and `qd` (base, arm) and `tau[1]` at t = 2 s of spatial7's tracking case as
/// the plant on `spatial::Ground` (before the 6-DoF mount existed) wrote them in
/// `fbrms paper --scenario spatial7`'s 10 ms CSV series (main at 060cfc5).
const GROUND_ANCHORED_AT_2S: [(Law, [f64; 26], f64); 5] = [
    (Law::None, [-0.0003757631765412385, -0.0012062580153079626, -0.0009489164533897401, -1.3647915081258426e-6, 0.00012320331414329447, -0.0001538248935115744, -0.173900330792008, -0.17506676483620498, 1.0466054465446997, 0.26105690677393917, -0.43486276183253963, -1.5679427801774393, -0.2621754843795976, -0.0003841833707983498, -0.0015180053299858587, -0.0010932861302124035, 3.0186759509303393e-6, 8.159692338958938e-5, -0.0001235470076596684, 0.0007710580985049987, -0.0006312841742084014, -0.0008054296764185804, -0.0009692522337577978, 0.0020398685577650492, 0.00398395828885952, -0.00047596346072040056], -3.753064927993475),
    (Law::Mbdf, [-0.00010169492851360299, -0.0001239909573309729, -0.00013932991651736398, 4.202045864621055e-6, 3.669286245162775e-5, -7.399718643209787e-5, -0.1762493007472848, -0.17402479690467845, 1.0489117125738312, 0.2605559292527728, -0.4333194260231941, -1.5679800142673042, -0.2658169082279725, -0.00015374549415635513, -0.00043090727997162803, -0.00028759799100352615, 7.974898627181637e-7, 3.2701817357151035e-5, -5.45196380987261e-5, -0.002077910345283964, 0.0005885235593341148, 0.0023950304667996135, -0.0014945628171110753, 0.0032408414112480043, 0.004672206124183608, -0.005342845969406169], -1.2762511460546835),
    (Law::Bedp, [-7.792927856267335e-5, -0.00011534253623463941, -0.00012282756782590969, 3.7083267370429463e-6, 3.376384877066864e-5, -7.319050120084622e-5, -0.17627850689943478, -0.1739641603401953, 1.049137009768894, 0.2604737993148484, -0.43367009000900786, -1.5677378766847638, -0.26584219891348443, -0.00011623455203170672, -0.0004091700961773555, -0.0002449200003036318, 8.707612684036168e-7, 3.034522963926356e-5, -5.241043799612332e-5, -0.002160629107089007, 0.0007710351229952296, 0.002866116814139689, -0.0017807178191634018, 0.0025376231038734412, 0.005173216620243931, -0.005461318284866783], -1.1886923459970062),
    // LQR's row re-recorded when its cold 12-state Riccati solve started from the closed-form
    // stabilising gain and ended in one refined Newton step (its solution moved at rounding,
    // 2.3e-14 relative, every proven bound as before; the state at 2 s moves by about 1e-11
    // relative). The row is what the ground-anchored arithmetic gives with that solve; the
    // other laws' rows are still the ground-anchored plant's own.
    (Law::Lqr, [-7.648616011781239e-5, -0.00010265178264548011, -0.00011165747349522723, 3.5166862781922055e-6, 3.191959801582032e-5, -7.12704498880509e-5, -0.1763152557795197, -0.173931281339712, 1.0491388154205459, 0.2604252374652741, -0.43358824178707644, -1.5677822329037345, -0.2659069460810744, -0.00010946907940027145, -0.00038700259845020503, -0.00022057862535053844, 1.0027352963886588e-6, 2.9742734036561888e-5, -5.031006390334247e-5, -0.0022318870910729613, 0.0008548939726891617, 0.002917114084803725, -0.0019178720150262389, 0.0026072552493253626, 0.005146492159605433, -0.005593905762124772], -1.1267902103443825),
    (Law::Coupled, [-0.0004779061502919246, -0.0015910137348098198, -0.0011074065722734572, 2.533127253063601e-6, 0.00010270734235484245, -0.00014841098888413514, -0.17293869900488695, -0.17513991127402098, 1.045280299650876, 0.26107520124657013, -0.435246418818842, -1.5683245061190159, -0.26148231991412085, -0.00026393701514399663, -0.0014788256713494797, -0.0009313898552826111, 3.84489599906836e-6, 5.476933237291804e-5, -7.36618857044014e-5, 0.0012434036992272338, -0.0006180273858728389, -0.0015126370850802482, -0.000782194235547073, 0.0016291423554600857, 0.003597848588651184, -0.00022432924993661698], -3.999397788555129),
];

#[test]
fn the_fixed_mount_reproduces_the_ground_anchored_spatial_runs_bitwise() {
    for (law, expected, tau2) in GROUND_ANCHORED_AT_2S {
        let params = RunParams { duration: 2.0, ..spatial7_run() };
        let mut sim = scenario::tracking::<Spatial7, 6, 3, 7>(&params, law, scenario::sim_config(&params)).unwrap();
        sim.run_until(2.0, |_| {}).unwrap();
        let s = sim.state();
        let got: Vec<f64> = s.q.base.iter().chain(s.q.arm.iter()).chain(s.qd.base.iter()).chain(s.qd.arm.iter()).copied().collect();
        for (i, (g, e)) in got.iter().zip(expected).enumerate() {
            assert_eq!(g.to_bits(), e.to_bits(), "{law}: coordinate {i} is {g:e}, the ground-anchored run had {e:e}");
        }
        assert_eq!(sim.snapshot().control.tau[1].to_bits(), tau2.to_bits(), "{law}: tau[2]");
    }
}

const DEFLECTION: [f64; 6] = [0.001, -0.0008, 0.0006, 0.0002, -0.00015, 0.0001];

/// spatial7's tracking case on `mount`, the initial deflection and the figure-eight relative to it.
fn tracking_on(mount: Mount, law: Law, params: &RunParams<SpatialSystemParams>) -> Simulation<Spatial7, FigureEight<3>, 6, 3, 7> {
    let model = Spatial7::new(&params.system).unwrap();
    let trajectory = FigureEight::new(scenario::start_tip(params, &model).unwrap(), params.trajectory).unwrap();
    let start = LoopStart { start_time: 0.0, base_deflection: &DEFLECTION, mount, check_reach_until: Some(params.duration), energy_checkpoints: &[] };
    scenario::closed_loop(params, law, scenario::sim_config(params), trajectory, start).unwrap()
}

/// The largest differences over the run between the fixed-mount run and the one on `mount`
/// (read relative to its mount): tracking error (m), deflection + its rate + arm angles, and
/// the base energy (relative to its largest value).
fn worst_differences(mount: Mount, law: Law, params: &RunParams<SpatialSystemParams>) -> [f64; 3] {
    let mut ground = tracking_on(Mount::FIXED, law, params);
    let mut mounted = tracking_on(mount, law, params);
    let (mut worst, mut peak_energy) = ([0.0f64; 3], 0.0f64);
    while ground.time() < params.duration - 1e-9 {
        ground.step().unwrap();
        mounted.step().unwrap();
        let (g, m) = (ground.snapshot(), mounted.snapshot());
        let (deflection, rate) = m.mount.deflection(m.state);
        worst[0] = worst[0].max((g.control.tracking_error() - m.control.tracking_error()).abs());
        worst[1] = worst[1].max((deflection - g.state.q.base).norm() + (rate - g.state.qd.base).norm() + (m.state.q.arm - g.state.q.arm).norm());
        worst[2] = worst[2].max((g.base_energy - m.base_energy).abs());
        peak_energy = peak_energy.max(g.base_energy);
    }
    worst[2] /= peak_energy;
    worst
}

const TURNED: [f64; 6] = [0.7, -0.4, 0.3, 0.2, -0.3, 0.5];

#[test]
fn a_constant_turned_mount_with_everything_relative_to_it_changes_nothing() {
    // No gravity: the system turned and shifted as a whole moves the same way relative to
    // its mount. NONE's torque is the physical one (it eliminates the base's acceleration
    // from the equations of motion, whatever the coordinates). The reaction laws pose their
    // least squares on the deflection, with the reaction as the deflection's coordinates
    // have it: `J_d^-T` of the base's, less the chart's curvature term (`J_d` depends on `q_b`
    // once the mount is turned; without that term MBDF's tracking error moved by 2.8e-7 m).
    // COUPLED linearises the loop as seen from the mount (the base at its deflection on the
    // fixed mount); linearised in `q_b` on the curved chart, which adds the chart's
    // curvature and the springs' geometric term `(dJ_d/dq_b)^T K_b d`, its gain moved with
    // the mount's orientation: tracking error 5.3e-7 m, deflection 6.6e-4, E_b 1.9e-2
    // relative over these 5 s. All five are the same to rounding and RK4 in another chart.
    let params = RunParams { duration: 5.0, ..spatial7_run() };
    let mount = Mount::new(Vector6::from(TURNED), Vector6::zeros());
    for law in Law::ALL {
        let worst = worst_differences(mount, law, &params);
        println!("turned mount, {law}: |d tracking error| {:.1e} m, |d deflection| {:.1e}, relative d E_b {:.1e}", worst[0], worst[1], worst[2]);
        assert!(worst[0] < 1e-12, "{law}: tracking error differs by {:e} m", worst[0]);
        assert!(worst[1] < 1e-9, "{law}: deflection, rate or arm angles differ by {:e}", worst[1]);
        assert!(worst[2] < 1e-9, "{law}: base energy differs by {:e} relative", worst[2]);
    }
}

#[test]
fn a_mount_gliding_at_constant_velocity_changes_nothing() {
    // Galilean invariance: the plant moves the mount's pose on with its velocity in each step.
    let params = RunParams { duration: 5.0, ..spatial7_run() };
    let gliding = Mount::new(Vector6::new(0.2, -0.1, 0.05, 0.0, 0.0, 0.0), Vector6::new(0.05, -0.03, 0.02, 0.0, 0.0, 0.0));
    for law in Law::ALL {
        let worst = worst_differences(gliding, law, &params);
        println!("gliding mount, {law}: differences {:.1e} {:.1e} {:.1e}", worst[0], worst[1], worst[2]);
        assert!(worst[0] < 1e-11 && worst[1] < 1e-9 && worst[2] < 1e-8, "{law}: differences {worst:?}");
    }
    // The turned mount gliding too.
    let turned_gliding = Mount::new(Vector6::from(TURNED), Vector6::new(0.05, -0.03, 0.02, 0.0, 0.0, 0.0));
    let worst = worst_differences(turned_gliding, Law::Bedp, &params);
    println!("turned gliding mount, BEDP: differences {:.1e} {:.1e} {:.1e}", worst[0], worst[1], worst[2]);
    assert!(worst[0] < 1e-12 && worst[1] < 1e-9 && worst[2] < 1e-9, "differences {worst:?}");
}

#[test]
fn a_turning_mount_brings_its_frames_forces_and_they_are_reported() {
    // A mount turning at a constant rate is no inertial frame: the base and the arm feel
    // centrifugal and Coriolis forces, and the reference (fixed in the mount's frame) moves
    // in the inertial one. The run stays controlled; its difference from the fixed mount is
    // of the order of those forces, not of rounding.
    let params = RunParams { duration: 5.0, ..spatial7_run() };
    let w = Vector3::new(0.01, -0.02, 0.03);
    let turning = Mount::new(Vector6::from(TURNED), Vector6::new(0.0, 0.0, 0.0, w.x, w.y, w.z));
    for law in Law::ALL {
        let worst = worst_differences(turning, law, &params);
        println!("turning mount |w| = {:.3} rad/s, {law}: |d tracking error| {:.1e} m, |d deflection| {:.1e}, relative d E_b {:.1e}", w.norm(), worst[0], worst[1], worst[2]);
        assert!(worst[0] < 1e-4, "{law}: the turning mount's tracking error differs by {:e} m", worst[0]);
        assert!(worst[0] > 1e-12, "{law}: a rotating frame cannot be invisible");
    }
    let mut sim = tracking_on(turning, Law::Lqr, &params);
    sim.run_until(5.0, |_| {}).unwrap();
    // The mount turned on about its fixed axis by |w| t.
    let start = chain(&Vector3::new(TURNED[3], TURNED[4], TURNED[5]));
    let end = chain(&sim.mount().angles());
    let turned = end * start.transpose();
    let angle = ((turned.trace() - 1.0) / 2.0).acos();
    assert!((angle - 5.0 * w.norm()).abs() < 1e-12, "turned by {angle}");
    assert!((turned * w - w).norm() < 1e-12, "about w");
}

#[test]
fn on_a_turning_mount_the_torque_law_is_exact_at_the_plants_accelerations() {
    // What a turning mount leaves of the invariance in continuous time: the controller's
    // model takes the mount's velocity into the springs and dampers and the base's bias
    // forces are the plant's C(q, qd) at the inertial rates, so the plant under the law's
    // torque (D_mc = 0, the one term the torque adds on purpose) gives
    // `qdd_m + Gamma qdd_b = ydd` and `J qdd + Jdot qd = xdd_r`; and `xdd_r` carries the
    // reference's true inertial acceleration on the moving frame (its Coriolis and
    // centripetal terms, against second differences of the point the mount carries). So
    // the inertial tracking error obeys `e'' + K_d e' + K_p e = 0` whatever the mount does.
    let params = spatial7_run();
    let model = Spatial7::new(&params.system).unwrap();
    let gains = fbrms::GainParams { joint_damping: vec![0.0; 7], ..params.gains.clone() };
    let config = fbrms::ControllerConfig { relative_health_floor: 0.0, ..fbrms::ControllerConfig::default() };
    let rows = model.task_rows();
    let mut rng = Rng::new(21);
    let (mut worst_identity, mut worst_reference) = (0.0f64, 0.0f64);
    for _ in 0..10 {
        let w = Vector3::from_fn(|_, _| rng.range(-0.3, 0.3));
        let mount = Mount::new(Vector6::new(0.3, -0.2, 0.1, rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), rng.range(-3.0, 3.0)), Vector6::new(0.05, -0.03, 0.02, w.x, w.y, w.z));
        let base = mount.base_pose(&Vector6::from_fn(|_, _| rng.range(-0.003, 0.003)));
        let arm = SVector::<f64, 7>::from_iterator(params.initial_arm_angles.iter().map(|a| a + rng.range(-0.2, 0.2)));
        let qd = Coordinates { base: mount.velocity(&base) + Vector6::from_fn(|_, _| rng.range(-0.02, 0.02)), arm: SVector::from_fn(|_, _| rng.range(-0.2, 0.2)) };
        let state = State { q: Coordinates { base, arm }, qd };
        let mut data = spatial::Data::<3, 7>::new();
        model.compute_all_terms(&mut data, &state);
        let local = fbrms::TaskPoint { position: mount.point_to_mount(&rows, &data.tip) + rng.vector::<3>(0.01), velocity: rng.vector::<3>(0.05), acceleration: rng.vector::<3>(0.1) };
        for law in Law::ALL {
            let mut controller = fbrms::Controller::new(&model, law, &gains, config).unwrap();
            let out = *controller.compute_on(&model, &mut data, &state, &mount, &local, 0.0).unwrap();
            let mut plant = spatial::Data::<3, 7>::new();
            let qdd = fbrms::multibody::forward_dynamics(&model, &mut plant, &state, &out.tau, &Vector6::zeros(), &mount).unwrap();
            let gamma = fbrms::linalg::redundancy::ArmPseudoInverse::new(&data.j_m, 0.0).unwrap().pinv * data.j_b;
            let redefined = qdd.arm + gamma * qdd.base;
            let xdd = data.j_b * qdd.base + data.j_m * qdd.arm + data.jdot_qd;
            let error = ((redefined - out.ydd).norm() / (1.0 + out.ydd.norm())).max((xdd - out.xdd_r).norm() / (1.0 + out.xdd_r.norm()));
            worst_identity = worst_identity.max(error);
            assert!(error < 1e-10, "{law}: the output redefinition misses by {error:e} on a turning mount");
        }
        // The reference point carried by the mount, p_m(t) + R_m(t) p(t), its velocity and
        // acceleration by central differences along the mount moving on.
        let carried = |t: f64| {
            let p = local.position + local.velocity * t + local.acceleration * (0.5 * t * t);
            fbrms::multibody::TaskFrame::point_to_inertial(&mount.moved(t), &rows, &p, &SVector::zeros(), &SVector::zeros()).0
        };
        let (_, v, a) = fbrms::multibody::TaskFrame::point_to_inertial(&mount, &rows, &local.position, &local.velocity, &local.acceleration);
        let h = 1e-3;
        let (numeric_v, numeric_a) = ((carried(h) - carried(-h)) / (2.0 * h), (carried(h) - carried(0.0) * 2.0 + carried(-h)) / (h * h));
        let error = ((numeric_v - v).norm() / (1.0 + v.norm())).max((numeric_a - a).norm() / (1.0 + a.norm()));
        worst_reference = worst_reference.max(error);
        assert!(error < 1e-6, "the carried reference's rate or acceleration is off by {error:e}");
    }
    println!("turning mounts: output redefinition exact to {worst_identity:.1e}, the carried reference's acceleration to {worst_reference:.1e}");
}

/// The largest change of the tracking error over 3 s of spatial7 from the fixed mount to
/// `mount` (compared at the same times, every millisecond), with the controller's period
/// `dt`, the arm's joint damping `D_mc` as the run has it or zero; and the fixed mount's peak error.
fn tracking_change(law: Law, mount: Mount, dt: f64, joint_damping: bool) -> (f64, f64) {
    let mut params = RunParams { duration: 3.0, dt, ..spatial7_run() };
    if !joint_damping {
        params.gains.joint_damping = vec![0.0; 7];
    }
    let run = |mount: Mount| {
        let model = Spatial7::new(&params.system).unwrap();
        let trajectory = FigureEight::new(scenario::start_tip(&params, &model).unwrap(), params.trajectory).unwrap();
        let start = LoopStart { start_time: 0.0, base_deflection: &params.initial_base_deflection, mount, check_reach_until: None, energy_checkpoints: &[] };
        let mut sim: Simulation<Spatial7, FigureEight<3>, 6, 3, 7> = scenario::closed_loop(&params, law, scenario::sim_config(&params), trajectory, start).unwrap();
        let mut errors = Vec::new();
        for k in 1..=(params.duration / dt).round() as u64 {
            sim.step().unwrap();
            if k % (1e-3 / dt).round() as u64 == 0 {
                errors.push(sim.snapshot().control.tracking_error());
            }
        }
        errors
    };
    let (fixed, moving) = (run(Mount::FIXED), run(mount));
    let change = fixed.iter().zip(&moving).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    (change, fixed.iter().cloned().fold(0.0, f64::max))
}

#[test]
fn a_turning_mount_changes_the_tracking_only_through_d_mc_and_the_sampling() {
    // What invariance a mount turning at constant angular velocity leaves (the FMUs' case:
    // w = (0.01, -0.005, 0.02) rad/s from zero angles). The torque law is exact on it (the
    // test above), so in continuous time the inertial error obeys `e'' + K_d e' + K_p e = f`,
    // `f` the tip acceleration of D_mc's torque `-D_mc qd_m`. Without D_mc, f = 0: the error
    // is the held torque's alone (the fixed mount's peak 8.2e-9, 4.1e-9, 2.1e-9 m at 1, 0.5,
    // 0.25 ms) and so is its change, which halves with dt. With D_mc, the rotating frame's
    // forces move the base and the arm's joint rates relative to the mount, D_mc's torque on
    // them differs, and the change is that of the continuous-time loop, the same at every dt:
    //
    //   largest tracking-error change over 3 s, m   dt = 1 ms    0.5 ms     0.25 ms
    //   NONE, D_mc as the run has it (peak 1.9e-5)   2.281e-6    2.286e-6   2.288e-6
    //   NONE, D_mc = 0                               1.231e-9    6.236e-10  3.144e-10
    //   LQR,  D_mc as the run has it (peak 4.0e-5)   1.467e-5    1.467e-5   1.467e-5
    //   LQR,  D_mc = 0                               1.069e-10   5.397e-11  2.713e-11
    let turning = Mount::new(Vector6::zeros(), Vector6::new(0.0, 0.0, 0.0, 0.01, -0.005, 0.02));
    for law in [Law::None, Law::Lqr] {
        for joint_damping in [true, false] {
            let changes: Vec<(f64, f64)> = [1e-3, 5e-4, 2.5e-4].iter().map(|dt| tracking_change(law, turning, *dt, joint_damping)).collect();
            println!("{law}, D_mc {}: tracking-error change {:.3e} {:.3e} {:.3e} m at dt = 1, 0.5, 0.25 ms (fixed mount's peak {:.2e} m)", if joint_damping { "on" } else { "off" }, changes[0].0, changes[1].0, changes[2].0, changes[0].1);
            for pair in changes.windows(2) {
                let ratio = pair[0].0 / pair[1].0;
                if joint_damping {
                    assert!((ratio - 1.0).abs() < 0.01 && pair[1].0 > 1e-6, "{law}: with D_mc the change is the continuous loop's, not the sampling's: {changes:?}");
                } else {
                    assert!((ratio - 2.0).abs() < 0.1, "{law}: without D_mc the change is the sampling's, first order in dt: {changes:?}");
                }
            }
        }
    }
}

// ---- independent rotations for the finite differences ----

fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}
fn chain(r: &Vector3<f64>) -> Matrix3<f64> {
    rx(r.x) * ry(r.y) * rz(r.z)
}
/// The `Rx Ry Rz` angles of `m` (away from `ry = +-pi/2`).
fn angles(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new((-m[(1, 2)]).atan2(m[(2, 2)]), m[(0, 2)].asin(), (-m[(0, 1)]).atan2(m[(0, 0)]))
}
/// A rotation by the vector `v` (axis times angle), from its own series-free formula.
fn rotation(v: &Vector3<f64>) -> Matrix3<f64> {
    let a = v.norm();
    if a == 0.0 {
        return Matrix3::identity();
    }
    let k = v / a;
    let kx = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
    Matrix3::identity() * a.cos() + kx * a.sin() + k * k.transpose() * (1.0 - a.cos())
}

/// spatial7 with full (coupled) `K_b` and `D_b` matrices.
fn coupled_springs() -> Spatial7 {
    let mut system = spatial7_run().system;
    let mut rng = Rng::new(11);
    let full = |diagonal: [f64; 6], rng: &mut Rng| {
        let mut m = Matrix6::from_diagonal(&Vector6::from(diagonal));
        for r in 0..6 {
            for c in 0..r {
                let v = rng.range(-0.2, 0.2) * (diagonal[r] * diagonal[c]).sqrt();
                m[(r, c)] = v;
                m[(c, r)] = v;
            }
        }
        std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
    };
    system.base_stiffness_matrix = Some(full(system.base_stiffness, &mut rng));
    system.base_damping_matrix = Some(full([400.0, 300.0, 350.0, 500.0, 450.0, 600.0], &mut rng));
    Model::new(&system).unwrap()
}

fn random_state(rng: &mut Rng, mount: &Mount) -> State<7> {
    let d = Vector6::from_fn(|i, _| if i < 3 { rng.range(-0.05, 0.05) } else { rng.range(-0.04, 0.04) });
    let base = mount.base_pose(&d);
    State { q: Coordinates { base, arm: SVector::from_fn(|_, _| rng.range(-2.0, 2.0)) }, qd: Coordinates { base: Vector6::from_fn(|_, _| rng.range(-0.5, 0.5)), arm: SVector::from_fn(|_, _| rng.range(-1.0, 1.0)) } }
}

fn random_mount(rng: &mut Rng) -> Mount {
    Mount::new(Vector6::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-3.0, 3.0), rng.range(-1.2, 1.2), rng.range(-3.0, 3.0)), Vector6::zeros())
}

#[test]
fn the_forces_on_base_and_mount_are_the_spring_energy_gradients() {
    let model = coupled_springs();
    let mut rng = Rng::new(3);
    let h = 1e-6;
    let mut worst: [f64; 2] = [0.0; 2];
    for _ in 0..20 {
        let mount = random_mount(&mut rng);
        let mut state = random_state(&mut rng, &mount);
        // At rest relative to the (resting) mount: the dampers are silent.
        state.qd.base = Vector6::zeros();
        let energy = |s: &State<7>, m: &Mount| model.spring_energy(s, m);
        let load = model.base_spring_force(&state, &mount);
        for i in 0..6 {
            let (mut up, mut down) = (state, state);
            up.q.base[i] += h;
            down.q.base[i] -= h;
            let gradient = (energy(&up, &mount) - energy(&down, &mount)) / (2.0 * h);
            let error = (load[i] - gradient).abs() / (1.0 + gradient.abs());
            worst[0] = worst[0].max(error);
            assert!(error < 1e-6, "base coordinate {i}: load {} against dV/dq_b {gradient}", load[i]);
        }
        // The mount moved rigidly: translated along, or turned about, an inertial axis.
        let wrench = model.mount_reaction(&state, &mount);
        let r_m = chain(&mount.angles());
        for i in 0..6 {
            let shifted = |step: f64| {
                let mut pose = mount.pose;
                if i < 3 {
                    pose[i] += step;
                } else {
                    let a = angles(&(rotation(&(Vector3::ith(i - 3, 1.0) * step)) * r_m));
                    pose.fixed_rows_mut::<3>(3).copy_from(&a);
                }
                Mount::new(pose, Vector6::zeros())
            };
            let expected = -(energy(&state, &shifted(h)) - energy(&state, &shifted(-h))) / (2.0 * h);
            let error = (wrench[i] - expected).abs() / (1.0 + expected.abs());
            worst[1] = worst[1].max(error);
            assert!(error < 1e-6, "mount {}: wrench {} against -dV/d(mount) {expected}", ["Fx", "Fy", "Fz", "Mx", "My", "Mz"][i], wrench[i]);
        }
        // The force on the mount is the opposite of the translational force on the base.
        assert!((wrench.fixed_rows::<3>(0) - load.fixed_rows::<3>(0)).norm() < 1e-9 * (1.0 + load.norm()));
    }
    println!("worst relative errors: base load {:.1e}, mount wrench {:.1e}", worst[0], worst[1]);
}

#[test]
fn dampers_act_on_the_exact_deflection_rate_of_a_resting_mount_and_only_dissipate() {
    let model = coupled_springs();
    let mut undamped_system = model.params();
    undamped_system.base_damping = [0.0; 6];
    undamped_system.base_damping_matrix = None;
    let undamped = Spatial7::new(&undamped_system).unwrap();
    let mut rng = Rng::new(5);
    let h = 1e-6;
    for _ in 0..20 {
        let mount = random_mount(&mut rng);
        let state = random_state(&mut rng, &mount);
        // The rate the dampers see is the deflection's rate along qd_b.
        let (_, rate) = mount.deflection(&state);
        let along = |t: f64| {
            let mut s = state;
            s.q.base += state.qd.base * t;
            mount.deflection(&s).0
        };
        let numeric = (along(h) - along(-h)) / (2.0 * h);
        assert!((numeric - rate).norm() < 1e-7 * (1.0 + rate.norm()), "rate {rate} against d(deflection)/dt {numeric}");
        // The chart's curvature: the deflection's acceleration at a constant base rate.
        let h2 = 1e-4;
        let second = (along(h2) - along(0.0) * 2.0 + along(-h2)) / (h2 * h2);
        let j = mount.deflection_jacobian(&state.q.base).unwrap();
        let curvature = j * mount.chart_curvature(&state.q.base, &state.qd.base).unwrap();
        assert!((second - curvature).norm() < 1e-5 * (1.0 + curvature.norm()), "curvature {curvature} against d''(t) {second}");
        let damping = model.base_spring_force(&state, &mount) - undamped.base_spring_force(&state, &mount);
        let power = -damping.dot(&state.qd.base);
        assert!(power < 0.0, "the dampers put {power} W in");
        assert!((power + rate.dot(&(model.damping * rate))).abs() < 1e-9 * power.abs(), "power {power} is not -d'^T D d'");
    }
}

#[test]
fn on_a_moving_mount_the_rates_are_relative_and_the_base_moving_with_it_is_silent() {
    let model = coupled_springs();
    let mut rng = Rng::new(9);
    for _ in 0..10 {
        let mut mount = random_mount(&mut rng);
        mount.velocity = Vector6::from_fn(|_, _| rng.range(-0.5, 0.5));
        let mut state = random_state(&mut rng, &mount);
        let (d, rate) = mount.deflection(&state);
        // The rotational rate is the exact rate of d_r with both frames moving (the mount
        // turned on exactly with its angular velocity over a short time).
        let h = 1e-6;
        let along = |t: f64| {
            let mut s = state;
            s.q.base += state.qd.base * t;
            mount.moved(t).deflection(&s).0
        };
        let numeric = (along(h) - along(-h)) / (2.0 * h);
        assert!((numeric.fixed_rows::<3>(3) - rate.fixed_rows::<3>(3)).norm() < 1e-7, "rotational rate {} against {}", rate.fixed_rows::<3>(3), numeric.fixed_rows::<3>(3));
        // The translational rate: the relative velocity in the mount's axes.
        let r_m = chain(&mount.angles());
        let relative = state.qd.base.fixed_rows::<3>(0) - mount.velocity.fixed_rows::<3>(0);
        assert!((rate.fixed_rows::<3>(0) - r_m.transpose() * relative).norm() < 1e-14);
        // A base moving with the mount: no damper force, E_b holds the springs alone.
        state.qd.base = mount.velocity(&state.q.base);
        let (_, still) = mount.deflection(&state);
        assert!(still.norm() < 1e-14, "rate {still} of a base moving with the mount");
        let mut data = spatial::Data::<3, 7>::new();
        model.compute_all_terms(&mut data, &state);
        let eb = base_energy(&model, &data, &state, &mount);
        assert!((eb - 0.5 * d.dot(&(model.stiffness * d))).abs() < 1e-12 * eb);
        // COUPLED's inertial deflection maps back to the deflection through J_d.
        let (inertial, inertial_rate) = mount.inertial_deflection(&state);
        let j = mount.deflection_jacobian(&state.q.base).unwrap();
        assert!((j * inertial - d).norm() < 1e-14 && inertial_rate.norm() < 1e-14);
    }
}

#[test]
fn planar6_on_a_mount_in_its_plane_reproduces_the_planar_mount() {
    let mut system = planar6_run().system;
    system.base_damping = [300.0, 200.0, 50.0, 60.0, 70.0, 900.0];
    let model = Planar6::new(&system).unwrap();
    let plane = [0, 1, 5];
    let flat_system = fbrms::SystemParams { base_stiffness: plane.map(|i| system.base_stiffness[i]), base_damping: plane.map(|i| system.base_damping[i]), ..fbrms::SystemParams::default() };
    let flat = planar::Model::<3>::new(&flat_system).unwrap();
    let mut rng = Rng::new(13);
    let mut worst: f64 = 0.0;
    let mut compare = |what: &str, spatial: &[f64], planar: &[f64]| {
        for (s, p) in spatial.iter().zip(planar) {
            let error = (s - p).abs() / (1.0 + p.abs());
            worst = worst.max(error);
            assert!(error < 1e-12, "{what}: {spatial:?} on planar6, {planar:?} on the planar model");
        }
    };
    for _ in 0..50 {
        let (x, y, th) = (rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-3.0, 3.0));
        let (vx, vy, w) = (rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), rng.range(-0.5, 0.5));
        let mount = Mount::new(Vector6::new(x, y, 0.0, 0.0, 0.0, th), Vector6::new(vx, vy, 0.0, 0.0, 0.0, w));
        let flat_mount = planar::Mount { pose: Vector3::new(x, y, th), velocity: Vector3::new(vx, vy, w) };
        model.check_mount(&mount).unwrap();
        let mut s = State::<3> { q: Coordinates::zeros(), qd: Coordinates::zeros() };
        let mut p = planar::State::<3> { q: planar::Coordinates::zeros(), qd: planar::Coordinates::zeros() };
        let d = Vector3::new(rng.range(-0.05, 0.05), rng.range(-0.05, 0.05), rng.range(-0.04, 0.04));
        p.q.base = flat_mount.base_pose(&d);
        for (r, i) in plane.iter().enumerate() {
            s.q.base[*i] = p.q.base[r];
            p.qd.base[r] = rng.range(-1.0, 1.0);
            s.qd.base[*i] = p.qd.base[r];
        }
        for i in 0..3 {
            p.q.arm[i] = rng.range(-3.0, 3.0);
            p.qd.arm[i] = rng.range(-1.5, 1.5);
        }
        s.q.arm = p.q.arm;
        s.qd.arm = p.qd.arm;
        let in_plane = |v: &Vector6<f64>| plane.map(|i| v[i]);
        let (sd, srate) = mount.deflection(&s);
        let (pd, prate) = flat_mount.deflection(&p);
        compare("deflection", &in_plane(&sd), pd.as_slice());
        compare("deflection rate", &in_plane(&srate), prate.as_slice());
        compare("spring force", &in_plane(&model.base_spring_force(&s, &mount)), flat.base_spring_force(&p, &flat_mount).as_slice());
        compare("mount reaction", &in_plane(&model.mount_reaction(&s, &mount)), flat.mount_reaction(&p, &flat_mount).as_slice());
        compare("base pose", &in_plane(&mount.base_pose(&Vector6::new(d.x, d.y, 0.0, 0.0, 0.0, d.z))), p.q.base.as_slice());
        let (mut sdata, mut pdata) = (spatial::Data::<2, 3>::new(), planar::Data::<3>::new());
        model.compute_all_terms(&mut sdata, &s);
        planar::compute_all_terms(&flat, &mut pdata, &p);
        compare("E_b", &[base_energy(&model, &sdata, &s, &mount)], &[base_energy(&flat, &pdata, &p, &flat_mount)]);
        // The reference carried by the mount, velocity and acceleration with the frame's terms.
        let (rp, rv, ra) = (SVector::<f64, 2>::new(0.3, -0.2), SVector::<f64, 2>::new(0.1, 0.05), SVector::<f64, 2>::new(-0.2, 0.4));
        let (a, b, c) = fbrms::multibody::TaskFrame::point_to_inertial(&mount, &[0, 1], &rp, &rv, &ra);
        let (e, f, g) = flat_mount.point_to_inertial(&rp, &rv, &ra);
        compare("reference", &[a.x, a.y, b.x, b.y, c.x, c.y], &[e.x, e.y, f.x, f.y, g.x, g.y]);
        // Nothing leaves the plane.
        for o in [2, 3, 4] {
            assert!(model.base_spring_force(&s, &mount)[o].abs() < 1e-12 && model.mount_reaction(&s, &mount)[o].abs() < 1e-12 && sd[o].abs() < 1e-15);
        }
        // The mount moved on the same way.
        let (later, flat_later) = (mount.moved(0.37), flat_mount.moved(0.37));
        compare("moved mount", &in_plane(&later.pose), flat_later.pose.as_slice());
    }
    println!("planar6 on a planar mount against the planar model: worst {worst:.1e}");
}

#[test]
fn planar6_runs_on_a_turned_gliding_mount_as_the_planar_model_does() {
    // The whole closed loop: planar6 and the planar model on corresponding mounts.
    let (planar_params, planar6_params) = (RunParams { duration: 3.0, ..RunParams::default() }, RunParams { duration: 3.0, ..planar6_run() });
    let flat_mount = planar::Mount { pose: Vector3::new(0.3, -0.2, 0.4), velocity: Vector3::new(0.02, 0.01, 0.0) };
    let mount = Mount::new(Vector6::new(0.3, -0.2, 0.0, 0.0, 0.0, 0.4), Vector6::new(0.02, 0.01, 0.0, 0.0, 0.0, 0.0));
    for law in [Law::None, Law::Mbdf, Law::Bedp, Law::Lqr] {
        let flat_model = planar::Model::<3>::new(&planar_params.system).unwrap();
        let model = Planar6::new(&planar6_params.system).unwrap();
        let flat_trajectory = FigureEight::new(scenario::start_tip(&planar_params, &flat_model).unwrap(), planar_params.trajectory).unwrap();
        let trajectory = FigureEight::new(scenario::start_tip(&planar6_params, &model).unwrap(), planar6_params.trajectory).unwrap();
        let flat_start = LoopStart { start_time: 0.0, base_deflection: &[0.004, -0.003, 0.0005], mount: flat_mount, check_reach_until: None, energy_checkpoints: &[] };
        let start = LoopStart { start_time: 0.0, base_deflection: &[0.004, -0.003, 0.0, 0.0, 0.0, 0.0005], mount, check_reach_until: None, energy_checkpoints: &[] };
        let mut a: fbrms::PlanarSimulation<3, FigureEight> = scenario::closed_loop(&planar_params, law, scenario::sim_config(&planar_params), flat_trajectory, flat_start).unwrap();
        let mut b: Simulation<Planar6, FigureEight<2>, 6, 2, 3> = scenario::closed_loop(&planar6_params, law, scenario::sim_config(&planar6_params), trajectory, start).unwrap();
        let mut worst: f64 = 0.0;
        while a.time() < 3.0 - 1e-9 {
            a.step().unwrap();
            b.step().unwrap();
            let (sa, sb) = (a.snapshot(), b.snapshot());
            worst = worst.max((sa.control.tracking_error() - sb.control.tracking_error()).abs());
            worst = worst.max((sa.base_energy - sb.base_energy).abs() / sa.base_energy.max(1e-9));
        }
        println!("planar6 on a turned gliding mount, {law}: worst difference {worst:.1e}");
        assert!(worst < 1e-9, "{law}: planar6 and the planar model differ by {worst:e}");
    }
}

#[test]
fn bad_mounts_are_refused_with_an_error() {
    let params = RunParams { duration: 1.0, ..spatial7_run() };
    let config = scenario::sim_config(&params);
    let tilted = Mount::new(Vector6::new(0.0, 0.0, 0.0, 0.1, 1.55, 0.0), Vector6::zeros());
    let nan = Mount::new(Vector6::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0), Vector6::zeros());
    let nan_rate = Mount::new(Vector6::zeros(), Vector6::new(0.0, 0.0, 0.0, 0.0, f64::INFINITY, 0.0));
    let mut plant = scenario::plant::<Spatial7, 6, 3, 7>(&params, 0.0, &Mount::FIXED, &config).unwrap();
    for bad in [tilted, nan, nan_rate] {
        let e = plant.set_mount(bad).unwrap_err().to_string();
        println!("refused: {e}");
        assert!(e.contains("mount"), "{e}");
        assert!(scenario::plant::<Spatial7, 6, 3, 7>(&params, 0.0, &bad, &config).is_err());
        let model = Spatial7::new(&params.system).unwrap();
        let trajectory = FigureEight::new(scenario::start_tip(&params, &model).unwrap(), params.trajectory).unwrap();
        let start = LoopStart { start_time: 0.0, base_deflection: &DEFLECTION, mount: bad, check_reach_until: None, energy_checkpoints: &[] };
        assert!(scenario::closed_loop::<Spatial7, _, 6, 3, 7>(&params, Law::Bedp, config, trajectory, start).is_err());
    }
    assert_eq!(*plant.inputs(), fbrms::PlantInputs::default(), "a refused mount leaves the inputs as they were");
    let mut sim = tracking_on(Mount::FIXED, Law::Bedp, &params);
    assert!(sim.set_mount(tilted).is_err());
    // A mount turning past the range during a run stops it with an error, no NaN.
    let tipping = Mount::new(Vector6::new(0.0, 0.0, 0.0, 0.0, 1.39, 0.0), Vector6::new(0.0, 0.0, 0.0, 0.0, 0.5, 0.0));
    let mut sim = tracking_on(tipping, Law::Bedp, &params);
    let e = sim.run_until(1.0, |_| {}).unwrap_err().to_string();
    println!("stopped: {e}");
    assert!(e.contains("mount") && sim.time() < 0.03 && sim.state().is_finite(), "{e} at {}", sim.time());
    // A task of rows (x, y) follows rotations about z only.
    let planar6_params = RunParams { duration: 1.0, ..planar6_run() };
    let planar6 = Planar6::new(&planar6_params.system).unwrap();
    assert!(planar6.check_mount(&Mount::new(Vector6::new(0.5, 0.2, 0.1, 0.0, 0.0, 2.0), Vector6::new(0.1, 0.0, 0.3, 0.0, 0.0, 0.4))).is_ok());
    for bad in [Mount::new(Vector6::new(0.0, 0.0, 0.0, 0.1, 0.0, 0.0), Vector6::zeros()), Mount::new(Vector6::zeros(), Vector6::new(0.0, 0.0, 0.0, 0.0, 0.2, 0.0))] {
        let e = planar6.check_mount(&bad).unwrap_err().to_string();
        println!("refused for planar6: {e}");
        assert!(e.contains("rows (x, y)"), "{e}");
        let mut plant = scenario::plant::<Planar6, 6, 2, 3>(&planar6_params, 0.0, &Mount::FIXED, &scenario::sim_config(&planar6_params)).unwrap();
        assert!(plant.set_mount(bad).is_err());
    }
    // A saved mount that is not finite is refused.
    let mut numbers = Vec::new();
    MountFrame::export_plain(&nan, &mut numbers);
    assert_eq!(numbers.len(), 12);
    assert!(<Mount as MountFrame<6>>::import_plain(&mut fbrms::state_io::PlainSource::new(&numbers)).is_err());
}
