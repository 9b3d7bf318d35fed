// The C ABI's spatial simulations and controllers from C++17 with Eigen: the 7-joint arm of
// `fbrms defaults --scenario spatial7` (its `system`), stepped through fbrms_sim_*, checked
// against the pure-Rust run and against the model functions.
//
// Usage: test_spatial SYSTEM_JSON REFERENCE_FILE
//   SYSTEM_JSON: the `system` object of `fbrms defaults --scenario spatial7`;
//   REFERENCE_FILE: `cargo run --release --example capi_reference -- SECONDS spatial7`, the
//   same run's metrics from the Rust core: the simulation runs as many seconds and must
//   reproduce them.

#include <fbrms.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "check.hpp"

using Eigen::Map;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

std::string system_json;
const char* reference_file = nullptr;

struct Model {
    FbrmsModel* ptr = nullptr;
    size_t nb = 0, nm = 0, nt = 0;
    explicit Model(const std::string& json) {
        if (fbrms_model_new_from_json(json.c_str(), &ptr) != FBRMS_STATUS_OK) {
            std::printf("model creation failed: %s\n", fbrms_last_error_message());
            std::abort();
        }
        fbrms_model_dims(ptr, &nb, &nm, &nt);
    }
    ~Model() { fbrms_model_free(ptr); }
    Model(const Model&) = delete;
    Model& operator=(const Model&) = delete;
    size_t n() const { return nb + nm; }
};

struct Sim {
    FbrmsSim* ptr = nullptr;
    Sim(const Model& m, int law, const FbrmsGains& g) { CHECK_OK(fbrms_sim_new(m.ptr, law, &g, 1e-3, &ptr)); }
    ~Sim() { fbrms_sim_free(ptr); }
    Sim(const Sim&) = delete;
    Sim& operator=(const Sim&) = delete;
};

FbrmsGains gains_for(const Model& m) {
    FbrmsGains g = FBRMS_SIZED(FbrmsGains);
    CHECK_OK(fbrms_gains_for_model(m.ptr, &g));
    return g;
}

// The pose (x, y, z, rx, ry, rz) of a rigid transform in q_b's convention,
// Trans(x, y, z) Rx(rx) Ry(ry) Rz(rz): the XYZ Euler angles of its rotation with ry in
// [-pi/2, pi/2] (Eigen's eulerAngles(0, 1, 2) puts rx in [0, pi], so a small negative roll
// would come out near (pi, pi, -pi)).
Eigen::Matrix<double, 6, 1> pose_of(const Eigen::Isometry3d& mount) {
    const Eigen::Matrix3d r = mount.rotation();
    Eigen::Matrix<double, 6, 1> pose;
    pose.head<3>() = mount.translation();
    pose.tail<3>() << std::atan2(-r(1, 2), r(2, 2)), std::asin(std::fmax(-1.0, std::fmin(1.0, r(0, 2)))), std::atan2(-r(0, 1), r(0, 0));
    return pose;
}

std::map<std::string, double> read_reference(const char* path) {
    std::map<std::string, double> out;
    std::ifstream in(path);
    std::string law, key;
    double value;
    while (in >> law >> key >> value) out[law + "." + key] = value;
    return out;
}

void sizes_come_from_the_model() {
    Model m(system_json);
    CHECK(m.nb == 6 && m.nm == 7 && m.nt == 3);
    CHECK(m.nm <= FBRMS_MAX_JOINTS && m.nb <= FBRMS_MAX_BASE_COORDINATES && m.nt <= FBRMS_MAX_TASK_ROWS);
    FbrmsGains g = gains_for(m);
    CHECK(g.joint_damping_count == m.nm && g.energy_gain_count == m.nb);
    Sim sim(m, FBRMS_LAW_LQR, g);
    FbrmsDiagnostics d = FBRMS_SIZED(FbrmsDiagnostics);
    CHECK_OK(fbrms_sim_diagnostics(sim.ptr, &d));
    CHECK(d.n_b == 6 && d.n_m == 7 && d.n_t == 3);
}

// The closed loop's metrics after N steps equal the Rust core's run of the same scenario.
void metrics_equal_the_rust_run() {
    auto ref = read_reference(reference_file);
    CHECK(ref.count("all.seconds") == 1);
    const double seconds = ref["all.seconds"];
    const uint64_t steps = static_cast<uint64_t>(std::llround(seconds / 1e-3));
    const char* names[] = {"none", "mbdf", "bedp", "lqr", "coupled"};
    Model m(system_json);
    FbrmsGains g = gains_for(m);
    for (int law = 0; law < 5; ++law) {
        Sim sim(m, law, g);
        if (!sim.ptr) continue;
        CHECK_OK(fbrms_sim_step(sim.ptr, steps));
        FbrmsMetrics mt = FBRMS_SIZED(FbrmsMetrics);
        CHECK_OK(fbrms_sim_metrics(sim.ptr, &mt));
        const std::string p = std::string(names[law]) + ".";
        CHECK(ref.count(p + "rms_error") == 1);
        CHECK(mt.samples == static_cast<uint64_t>(ref[p + "samples"]));
        // The same code on the same machine: equal to the last printed digit.
        const double tol = 1e-15;
        CHECK_CLOSE(mt.rms_error, ref[p + "rms_error"], tol, 0.0);
        CHECK_CLOSE(mt.max_error, ref[p + "max_error"], tol, 0.0);
        CHECK_CLOSE(mt.peak_base_translation, ref[p + "peak_base_translation"], tol, 0.0);
        CHECK_CLOSE(mt.peak_base_rotation, ref[p + "peak_base_rotation"], tol, 0.0);
        CHECK_CLOSE(mt.base_energy_integral, ref[p + "base_energy_integral"], tol, 0.0);
        CHECK_CLOSE(mt.final_base_energy, ref[p + "final_base_energy"], tol, 0.0);
        CHECK(mt.n_m == 7);
        for (size_t i = 0; i < mt.n_m; ++i) CHECK_CLOSE(mt.peak_torque[i], ref[p + "peak_torque" + std::to_string(i)], tol, 0.0);
        std::printf("  %s: rms %.6f mm, max %.6f mm, peak base translation %.4f mm over %.1f s\n", names[law], mt.rms_error * 1e3,
                    mt.max_error * 1e3, mt.peak_base_translation * 1e3, seconds);
    }
}

// At every sampled state the model functions, fed the simulation's state and torque, give
// the acceleration the controller commanded: the tip's J qdd + Jdot qd (the base's
// acceleration included) is xdd_r = xdd_d + K_d (xd_d - J qd) + K_p (x_d - x), so the error
// e = x_d - x obeys e'' + K_d e' + K_p e = 0 at each sample (the torque is held over a
// step: between samples it holds to the step's order). The torque identity holds with
// D_mc = 0: the self-motion's damping -D_mc qd_m is added to the torque on top of it.
void closed_loop_error_dynamics_hold() {
    Model m(system_json);
    const size_t n = m.n();
    FbrmsGains g = gains_for(m);
    for (size_t i = 0; i < g.joint_damping_count; ++i) g.joint_damping[i] = 0.0;
    for (int law : {FBRMS_LAW_NONE, FBRMS_LAW_BEDP, FBRMS_LAW_LQR}) {
        Sim sim(m, law, g);
        if (!sim.ptr) continue;
        double worst_task = 0.0;
        for (int sample = 0; sample < 20; ++sample) {
            CHECK_OK(fbrms_sim_step(sim.ptr, 50));
            double q[FBRMS_MAX_BASE_COORDINATES + FBRMS_MAX_JOINTS], qd[FBRMS_MAX_BASE_COORDINATES + FBRMS_MAX_JOINTS];
            CHECK_OK(fbrms_sim_state(sim.ptr, q, qd));
            Map<const VectorXd> qv(q, n), qdv(qd, n);
            double xd[3], vd[3], ad[3];
            CHECK_OK(fbrms_sim_reference(sim.ptr, xd, vd, ad));
            FbrmsDiagnostics d = FBRMS_SIZED(FbrmsDiagnostics);
            CHECK_OK(fbrms_sim_diagnostics(sim.ptr, &d));
            Map<const VectorXd> tau(d.tau, m.nm), xdd_r(d.xdd_r, m.nt);

            VectorXd qdd(n), x(m.nt), jdot_qd(m.nt);
            MatrixXd jac(m.nt, n);
            CHECK_OK(fbrms_model_forward_dynamics(m.ptr, q, qd, tau.data(), nullptr, qdd.data()));
            CHECK_OK(fbrms_model_end_effector(m.ptr, q, x.data()));
            CHECK_OK(fbrms_model_jacobian(m.ptr, q, jac.data()));
            CHECK_OK(fbrms_model_jacobian_dot_qd(m.ptr, q, qd, jdot_qd.data()));
            const VectorXd tip_acc = jac * qdd + jdot_qd;
            const VectorXd tip_vel = jac * qdv;
            const VectorXd expected = Map<const VectorXd>(ad, 3) + g.kd * (Map<const VectorXd>(vd, 3) - tip_vel) + g.kp * (Map<const VectorXd>(xd, 3) - x);
            CHECK((Map<const VectorXd>(d.tip, 3) - x).norm() == 0.0);
            CHECK((xdd_r - expected).norm() <= 1e-12 * (1.0 + expected.norm()));
            worst_task = std::fmax(worst_task, (tip_acc - xdd_r).norm() / (1.0 + xdd_r.norm()));
            (void)qv;
        }
        CHECK(worst_task <= 1e-9);
        std::printf("  law %d: |J qdd + Jdot qd - xdd_r| <= %.1e (relative) at 20 samples\n", law, worst_task);
    }
}

// The mount port takes the mount as an Eigen::Isometry3d's pose: the identity (the ground)
// is the run unchanged, bit for bit; a mount moved by p, unturned and at rest, pulls on the
// springs with K_t (p_b - p) + D_t pdot_b (the translational rows, diagonal springs); a turned
// mount is taken, one tilted past the chain's limit refused with the mount in use kept.
void mount_port_and_force() {
    Model m(system_json);
    FbrmsGains g = gains_for(m);
    Sim sim(m, FBRMS_LAW_LQR, g), reference(m, FBRMS_LAW_LQR, g);
    const Eigen::Matrix<double, 6, 1> still = Eigen::Matrix<double, 6, 1>::Zero();
    Eigen::Matrix<double, 6, 1> pose = pose_of(Eigen::Isometry3d::Identity());
    CHECK(pose.norm() == 0.0);
    CHECK_OK(fbrms_sim_set_mount(sim.ptr, pose.data(), still.data()));
    CHECK_OK(fbrms_sim_step(sim.ptr, 200));
    CHECK_OK(fbrms_sim_step(reference.ptr, 200));
    double q[13], qd[13], qr[13], qdr[13];
    CHECK_OK(fbrms_sim_state(sim.ptr, q, qd));
    CHECK_OK(fbrms_sim_state(reference.ptr, qr, qdr));
    CHECK(std::memcmp(q, qr, sizeof q) == 0 && std::memcmp(qd, qdr, sizeof qd) == 0);

    const Eigen::Vector3d p(0.004, -0.003, 0.002);
    Eigen::Matrix<double, 6, 1> moved = pose_of(Eigen::Isometry3d(Eigen::Translation3d(p)));
    CHECK_OK(fbrms_sim_set_mount(sim.ptr, moved.data(), still.data()));
    MatrixXd k(6, 6), d(6, 6);
    CHECK_OK(fbrms_model_base_spring_matrices(m.ptr, k.data(), d.data()));
    const Eigen::Vector3d expected = k.topLeftCorner(3, 3) * (Map<const Eigen::Vector3d>(q) - p) + d.topLeftCorner(3, 3) * Map<const Eigen::Vector3d>(qd);
    VectorXd force(6);
    CHECK_OK(fbrms_sim_mount_force(sim.ptr, force.data()));
    CHECK((force.head<3>() - expected).norm() <= 1e-12 * expected.norm());
    CHECK(expected.norm() > 1.0);

    Eigen::Isometry3d turned = Eigen::Translation3d(0.0, 0.0, 0.001) * Eigen::AngleAxisd(0.002, Eigen::Vector3d(1.0, 2.0, 3.0).normalized());
    Eigen::Matrix<double, 6, 1> turned_pose = pose_of(turned);
    CHECK_OK(fbrms_sim_set_mount(sim.ptr, turned_pose.data(), still.data()));
    CHECK_OK(fbrms_sim_step(sim.ptr, 100));
    Eigen::Isometry3d tilted(Eigen::AngleAxisd(1.5, Eigen::Vector3d::UnitY()));
    Eigen::Matrix<double, 6, 1> tilted_pose = pose_of(tilted);
    CHECK(fbrms_sim_set_mount(sim.ptr, tilted_pose.data(), still.data()) == FBRMS_STATUS_INVALID_PARAMETER);
    CHECK(std::strstr(fbrms_last_error_message(), "ry") != nullptr);
    CHECK_OK(fbrms_sim_step(sim.ptr, 10));
}

// A controller handle fed the simulation's state and reference returns its torque.
void controller_follows_the_simulation() {
    Model m(system_json);
    FbrmsGains g = gains_for(m);
    Sim sim(m, FBRMS_LAW_BEDP, g);
    FbrmsController* ctrl = nullptr;
    CHECK_OK(fbrms_controller_new(m.ptr, FBRMS_LAW_BEDP, &g, &ctrl));
    for (int k = 0; k < 100; ++k) {
        double q[13], qd[13], xd[3], vd[3], ad[3], tau[7];
        CHECK_OK(fbrms_sim_state(sim.ptr, q, qd));
        CHECK_OK(fbrms_sim_reference(sim.ptr, xd, vd, ad));
        CHECK_OK(fbrms_controller_torque(ctrl, q, qd, xd, vd, ad, tau));
        FbrmsDiagnostics d = FBRMS_SIZED(FbrmsDiagnostics);
        CHECK_OK(fbrms_sim_diagnostics(sim.ptr, &d));
        CHECK(std::memcmp(tau, d.tau, sizeof tau) == 0);
        CHECK_OK(fbrms_sim_step(sim.ptr, 1));
    }
    fbrms_controller_free(ctrl);
}

void errors_are_statuses() {
    Model m(system_json);
    FbrmsGains planar = FBRMS_SIZED(FbrmsGains);
    CHECK_OK(fbrms_gains_default(&planar));
    FbrmsSim* sim = reinterpret_cast<FbrmsSim*>(&planar);
    CHECK(fbrms_sim_new(m.ptr, FBRMS_LAW_LQR, &planar, 1e-3, &sim) == FBRMS_STATUS_WRONG_SIZE && sim == nullptr);
    CHECK(std::strstr(fbrms_last_error_message(), "joint_damping") != nullptr);
    FbrmsGains g = gains_for(m);
    CHECK(fbrms_sim_new(m.ptr, FBRMS_LAW_LQR, &g, std::nan(""), &sim) == FBRMS_STATUS_NON_FINITE);
    CHECK(fbrms_sim_new(m.ptr, 42, &g, 1e-3, &sim) == FBRMS_STATUS_BAD_LAW);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 3) {
        std::printf("usage: %s SYSTEM_JSON REFERENCE_FILE\n", argv[0]);
        return 2;
    }
    std::ifstream in(argv[1]);
    std::stringstream text;
    text << in.rdbuf();
    system_json = text.str();
    reference_file = argv[2];
    return check::run({
        {"sizes come from the model (6, 7, 3)", sizes_come_from_the_model},
        {"spatial7's metrics equal the Rust run's, five laws", metrics_equal_the_rust_run},
        {"closed-loop error dynamics e'' + Kd e' + Kp e = 0 hold at each sample (D_mc = 0)", closed_loop_error_dynamics_hold},
        {"mount port (Eigen::Isometry3d): ground bitwise, spring law of a moved mount, tilt limit", mount_port_and_force},
        {"a controller handle follows the simulation's torques", controller_follows_the_simulation},
        {"errors are statuses with messages", errors_are_statuses},
    });
}
