// The C ABI from C++17, checked against independent computations with Eigen.
//
// Usage: test_capi [REFERENCE_FILE]
//   REFERENCE_FILE: metrics of the pure-Rust scenario runs, written by
//   `cargo run --release --example capi_reference -- SECONDS`; the closed-loop case runs the
//   same number of seconds through fbrms_sim_* and must reproduce them.

#include <fbrms.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "check.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

const char* reference_file = nullptr;

struct Model {
    FbrmsModel* ptr = nullptr;
    size_t nb = 0, nm = 0, nt = 0;
    explicit Model(const char* json = nullptr) {
        FbrmsStatus st = json ? fbrms_model_new_from_json(json, &ptr) : fbrms_model_new_default(&ptr);
        if (st != FBRMS_STATUS_OK) {
            std::printf("model creation failed: %s\n", fbrms_last_error_message());
            std::abort();
        }
        fbrms_model_dims(ptr, &nb, &nm, &nt);
    }
    ~Model() { fbrms_model_free(ptr); }
    Model(const Model&) = delete;
    Model& operator=(const Model&) = delete;
    size_t n() const { return nb + nm; }

    MatrixXd mass(const VectorXd& q) const {
        MatrixXd h(n(), n());
        CHECK_OK(fbrms_model_mass_matrix(ptr, q.data(), h.data()));
        return h;
    }
    VectorXd bias(const VectorXd& q, const VectorXd& qd) const {
        VectorXd c(n());
        CHECK_OK(fbrms_model_bias_forces(ptr, q.data(), qd.data(), c.data()));
        return c;
    }
    VectorXd tip(const VectorXd& q) const {
        VectorXd x(nt);
        CHECK_OK(fbrms_model_end_effector(ptr, q.data(), x.data()));
        return x;
    }
    MatrixXd jacobian(const VectorXd& q) const {
        MatrixXd j(nt, n());
        CHECK_OK(fbrms_model_jacobian(ptr, q.data(), j.data()));
        return j;
    }
    VectorXd jdot_qd(const VectorXd& q, const VectorXd& qd) const {
        VectorXd a(nt);
        CHECK_OK(fbrms_model_jacobian_dot_qd(ptr, q.data(), qd.data(), a.data()));
        return a;
    }
    double base_energy(const VectorXd& q, const VectorXd& qd) const {
        double e = 0.0;
        CHECK_OK(fbrms_model_base_energy(ptr, q.data(), qd.data(), &e));
        return e;
    }
    // K_b and D_b whole, n_b x n_b.
    std::pair<MatrixXd, MatrixXd> springs() const {
        MatrixXd k(nb, nb), d(nb, nb);
        CHECK_OK(fbrms_model_base_spring_matrices(ptr, k.data(), d.data()));
        return {k, d};
    }
    VectorXd forward(const VectorXd& q, const VectorXd& qd, const VectorXd& tau, const double* f) const {
        VectorXd qdd(n());
        CHECK_OK(fbrms_model_forward_dynamics(ptr, q.data(), qd.data(), tau.data(), f, qdd.data()));
        return qdd;
    }
};

// States around the scenario's start, deterministic, velocities non-zero.
std::vector<std::pair<VectorXd, VectorXd>> sample_states(size_t nm, int count) {
    std::vector<std::pair<VectorXd, VectorXd>> out;
    const double start[6] = {-0.344, 0.785, -1.049, 0.3, -0.4, 0.5};
    for (int k = 0; k < count; ++k) {
        VectorXd q(3 + nm), qd(3 + nm);
        q(0) = 0.02 * std::sin(1.3 * k + 0.1);
        q(1) = -0.015 * std::cos(0.7 * k);
        q(2) = 0.004 * std::sin(2.1 * k + 0.5);
        for (size_t i = 0; i < nm; ++i) q(3 + i) = start[i % 6] + 0.25 * std::sin(0.9 * k + 1.7 * i);
        for (size_t i = 0; i < 3 + nm; ++i) qd(i) = 0.2 * std::cos(0.37 * k + 1.1 * i) * (i < 3 ? 0.3 : 1.0);
        out.emplace_back(q, qd);
    }
    return out;
}

// States the closed loop actually visits (the redundancy resolution is healthy there), every
// `every` steps of an MBDF run from rest at `angles`, the base moving.
std::vector<std::pair<VectorXd, VectorXd>> visited_states(FbrmsModel* model, size_t nm, const double* angles, int count, uint64_t every) {
    std::vector<std::pair<VectorXd, VectorXd>> out;
    FbrmsGains g = FBRMS_SIZED(FbrmsGains);
    fbrms_gains_default(&g);
    g.joint_damping_count = nm;
    for (size_t i = 3; i < nm; ++i) g.joint_damping[i] = 80.0;
    FbrmsSim* sim = nullptr;
    CHECK_OK(fbrms_sim_new_with_angles(model, FBRMS_LAW_MBDF, &g, 1e-3, angles, &sim));
    if (!sim) return out;
    for (int k = 0; k < count; ++k) {
        CHECK_OK(fbrms_sim_step(sim, every));
        VectorXd q(3 + nm), qd(3 + nm);
        CHECK_OK(fbrms_sim_state(sim, q.data(), qd.data()));
        out.emplace_back(q, qd);
    }
    fbrms_sim_free(sim);
    return out;
}

const double scenario_angles[3] = {-19.71 * M_PI / 180, 45.0 * M_PI / 180, -60.08 * M_PI / 180};
const double four_link_angles[4] = {-0.3, 0.9, -1.4, -0.8};

const char* four_link_json =
    "{\"links\": [{\"mass\": 50, \"inertia\": 10, \"length\": 1.6, \"com\": 0.8},"
    " {\"mass\": 60, \"inertia\": 12, \"length\": 1.6, \"com\": 0.7},"
    " {\"mass\": 40, \"inertia\": 8, \"length\": 1.2, \"com\": 0.6},"
    " {\"mass\": 200, \"inertia\": 30, \"length\": 0.8, \"com\": 0.4}],"
    " \"base_damping\": [30, 20, 400]}";

void mass_matrix_is_symmetric_positive_definite() {
    for (const char* json : {static_cast<const char*>(nullptr), four_link_json}) {
        Model m(json);
        for (const auto& s : sample_states(m.nm, 20)) {
            MatrixXd h = m.mass(s.first);
            CHECK((h - h.transpose()).norm() <= 1e-12 * h.norm());
            Eigen::LLT<MatrixXd> llt(h);
            CHECK(llt.info() == Eigen::Success);
            // LLT accepts what it can factor; its factor must also reproduce H.
            MatrixXd l = llt.matrixL();
            CHECK((l * l.transpose() - h).norm() <= 1e-10 * h.norm());
            // Kinetic energy of every velocity is positive.
            CHECK(s.second.dot(h * s.second) > 0.0);
        }
    }
}

void jacobian_matches_finite_differences_of_the_tip() {
    for (const char* json : {static_cast<const char*>(nullptr), four_link_json}) {
        Model m(json);
        for (const auto& s : sample_states(m.nm, 10)) {
            MatrixXd j = m.jacobian(s.first);
            const double h = 1e-6;
            for (size_t k = 0; k < m.n(); ++k) {
                VectorXd qp = s.first, qm = s.first;
                qp(k) += h;
                qm(k) -= h;
                Eigen::Vector2d fd = (m.tip(qp) - m.tip(qm)) / (2 * h);
                CHECK_CLOSE(j(0, k), fd(0), 1e-7, 1e-8);
                CHECK_CLOSE(j(1, k), fd(1), 1e-7, 1e-8);
            }
            // Jdot qd against the finite difference of J along qd.
            const double dt = 1e-6;
            MatrixXd jdot = (m.jacobian(s.first + dt * s.second) - m.jacobian(s.first - dt * s.second)) / (2 * dt);
            Eigen::Vector2d expected = jdot * s.second, got = m.jdot_qd(s.first, s.second);
            CHECK_CLOSE(got(0), expected(0), 1e-6, 1e-8);
            CHECK_CLOSE(got(1), expected(1), 1e-6, 1e-8);
        }
    }
}

void forward_dynamics_solves_the_equations_of_motion() {
    for (const char* json : {static_cast<const char*>(nullptr), four_link_json}) {
        Model m(json);
        double k[3], d[3];
        CHECK_OK(fbrms_model_base_spring(m.ptr, k, d));
        Eigen::Map<Eigen::Vector3d> kb(k), db(d);
        if (json) CHECK(db(2) == 400.0);
        for (const auto& s : sample_states(m.nm, 10)) {
            const VectorXd &q = s.first, &qd = s.second;
            VectorXd tau(m.nm);
            for (size_t i = 0; i < m.nm; ++i) tau(i) = 50.0 * std::sin(1.0 + i);
            const double f[3] = {20.0, -10.0, 5.0};
            MatrixXd h = m.mass(q);
            VectorXd rhs = -m.bias(q, qd);
            rhs.head(3) += Eigen::Vector3d(f[0], f[1], f[2]) - kb.cwiseProduct(q.head(3)) - db.cwiseProduct(qd.head(3));
            rhs.tail(m.nm) += tau;
            VectorXd expected = h.ldlt().solve(rhs);
            VectorXd got = m.forward(q, qd, tau, f);
            CHECK((got - expected).norm() <= 1e-9 * expected.norm());
            // NULL f_base means no external force.
            rhs.head(3) -= Eigen::Vector3d(f[0], f[1], f[2]);
            VectorXd free = m.forward(q, qd, tau, nullptr);
            CHECK((free - h.ldlt().solve(rhs)).norm() <= 1e-9 * free.norm());
        }
        // The velocity terms are quadratic in qd and contain no spring.
        auto s = sample_states(m.nm, 1)[0];
        VectorXd c1 = m.bias(s.first, s.second), c2 = m.bias(s.first, 2.0 * s.second);
        CHECK((c2 - 4.0 * c1).norm() <= 1e-10 * c2.norm());
        CHECK(m.bias(s.first, VectorXd::Zero(m.n())).norm() == 0.0);
    }
}

MatrixXd pinv(const MatrixXd& a) {
    Eigen::CompleteOrthogonalDecomposition<MatrixXd> cod(a.rows(), a.cols());
    cod.setThreshold(1e-10);  // relative: H_bm S has rank n_m - 2, the rest is rounding
    cod.compute(a);
    return cod.pseudoInverse();
}

// The controller's redundancy resolution and torque, recomputed from the model's terms.
void check_controller(const char* json, int law, bool zero_joint_damping) {
    Model m(json);
    FbrmsGains g = FBRMS_SIZED(FbrmsGains);
    CHECK_OK(fbrms_gains_default(&g));
    g.joint_damping_count = m.nm;
    for (size_t i = 0; i < m.nm; ++i) g.joint_damping[i] = zero_joint_damping ? 0.0 : 100.0 + 30.0 * i;
    FbrmsController* ctrl = nullptr;
    CHECK_OK(fbrms_controller_new(m.ptr, law, &g, &ctrl));
    if (!ctrl) return;
    double k[3], d[3];
    CHECK_OK(fbrms_model_base_spring(m.ptr, k, d));
    const size_t nm = m.nm;
    auto states = visited_states(m.ptr, nm, json ? four_link_angles : scenario_angles, 8, 1500);
    CHECK(states.size() == 8);
    for (const auto& s : states) {
        const VectorXd &q = s.first, &qd = s.second;
        Eigen::Vector2d x = m.tip(q);
        Eigen::Vector2d xd_ref = x + Eigen::Vector2d(0.01, -0.02), vd(0.05, 0.1), ad(-0.3, 0.2);
        VectorXd tau(nm);
        FbrmsDiagnostics diag = FBRMS_SIZED(FbrmsDiagnostics);
        if (fbrms_controller_torque(ctrl, q.data(), qd.data(), xd_ref.data(), vd.data(), ad.data(), tau.data()) != FBRMS_STATUS_OK ||
            fbrms_controller_diagnostics(ctrl, &diag) != FBRMS_STATUS_OK) {
            check::fail(__FILE__, __LINE__, std::string("controller failed: ") + fbrms_last_error_message());
            break;
        }
        CHECK(diag.n_m == nm);

        MatrixXd h = m.mass(q), j = m.jacobian(q);
        VectorXd c = m.bias(q, qd);
        MatrixXd hb = h.topLeftCorner(3, 3), hbm = h.topRightCorner(3, nm), hm = h.bottomRightCorner(nm, nm);
        MatrixXd jb = j.leftCols(3), jm = j.rightCols(nm);
        Eigen::Vector2d xdd_r = ad + g.kd * (vd - j * qd) + g.kp * (xd_ref - x);
        MatrixXd jm_pinv = pinv(jm);
        MatrixXd sel = MatrixXd::Identity(nm, nm) - jm_pinv * jm;
        VectorXd a = jm_pinv * (xdd_r - m.jdot_qd(q, qd));
        Eigen::Vector3d unshaped = hbm * a + c.head(3);
        Eigen::Vector3d target = Eigen::Map<const Eigen::Vector3d>(diag.target_reaction);
        if (law == FBRMS_LAW_MBDF) CHECK(target.isZero(0.0));
        if (law == FBRMS_LAW_BEDP) CHECK((target - Eigen::Vector3d(g.energy_gain[0], g.energy_gain[1], g.energy_gain[2]).cwiseProduct(qd.head(3))).norm() <= 1e-12 * target.norm());
        MatrixXd reaction = hbm * sel;
        VectorXd xi = law == FBRMS_LAW_NONE ? VectorXd::Zero(nm) : VectorXd(pinv(reaction) * (target - unshaped));
        Eigen::Map<const VectorXd> got_xi(diag.xi, nm), got_ydd(diag.ydd, nm);
        CHECK((got_xi - xi).norm() <= 1e-7 * xi.norm() + 1e-12);
        VectorXd ydd = a + sel * xi;
        CHECK((got_ydd - ydd).norm() <= 1e-8 * ydd.norm());
        Eigen::Vector3d predicted = hbm * ydd + c.head(3);
        CHECK((Eigen::Map<const Eigen::Vector3d>(diag.predicted_reaction) - predicted).norm() <= 1e-8 * predicted.norm());
        Eigen::JacobiSVD<MatrixXd> svd(reaction);
        const size_t rank = std::min<size_t>(3, nm - 2);
        CHECK_CLOSE(diag.health, svd.singularValues()(rank - 1), 1e-8, 0.0);

        // Output redefinition (scenario eqs 39-43), in Eigen.
        MatrixXd gamma = jm_pinv * jb;
        MatrixXd mm = (hbm.transpose() - hm * gamma) * (hb - hbm * gamma).inverse();
        Eigen::Vector3d base_load = Eigen::Map<Eigen::Vector3d>(k).cwiseProduct(q.head(3)) + Eigen::Map<Eigen::Vector3d>(d).cwiseProduct(qd.head(3)) + c.head(3);
        VectorXd dmc = Eigen::Map<const VectorXd>(g.joint_damping, nm);
        VectorXd tau_expected = (hm - mm * hbm) * ydd - mm * base_load + c.tail(nm) - dmc.cwiseProduct(qd.tail(nm));
        CHECK((tau - tau_expected).norm() <= 1e-8 * tau_expected.norm());

        if (zero_joint_damping) {
            // Without D_mc the closed loop realizes ydd, hence the reference task acceleration.
            VectorXd qdd = m.forward(q, qd, tau, nullptr);
            Eigen::Vector2d xdd = j * qdd + m.jdot_qd(q, qd);
            CHECK((xdd - xdd_r).norm() <= 1e-7 * xdd_r.norm());
            CHECK((qdd.tail(nm) + gamma * qdd.head(3) - ydd).norm() <= 1e-7 * ydd.norm());
        }
    }
    fbrms_controller_free(ctrl);
}

void controller_null_space_step_matches_eigen() {
    for (int law : {FBRMS_LAW_NONE, FBRMS_LAW_MBDF, FBRMS_LAW_BEDP, FBRMS_LAW_LQR}) {
        check_controller(nullptr, law, false);
        check_controller(nullptr, law, true);
        check_controller(four_link_json, law, false);
    }
}

std::map<std::string, double> read_reference(const char* path) {
    std::map<std::string, double> out;
    std::ifstream in(path);
    std::string law, key;
    double value;
    while (in >> law >> key >> value) out[law + "." + key] = value;
    return out;
}

void closed_loop_equals_the_rust_run() {
    if (!reference_file) {
        check::fail(__FILE__, __LINE__, "no reference file given (see the usage at the top)");
        return;
    }
    auto ref = read_reference(reference_file);
    CHECK(ref.count("all.seconds") == 1);
    const double seconds = ref["all.seconds"];
    const uint64_t steps = static_cast<uint64_t>(std::llround(seconds / 1e-3));
    const char* names[] = {"none", "mbdf", "bedp", "lqr"};
    Model m;
    FbrmsGains g = FBRMS_SIZED(FbrmsGains);
    CHECK_OK(fbrms_gains_default(&g));
    for (int law = 0; law < 4; ++law) {
        FbrmsSim* sim = nullptr;
        CHECK_OK(fbrms_sim_new(m.ptr, law, &g, 1e-3, &sim));
        if (!sim) continue;
        CHECK_OK(fbrms_sim_step(sim, steps));
        FbrmsMetrics mt = FBRMS_SIZED(FbrmsMetrics);
        CHECK_OK(fbrms_sim_metrics(sim, &mt));
        double t = 0;
        CHECK_OK(fbrms_sim_time(sim, &t));
        CHECK_CLOSE(t, seconds, 1e-12, 0.0);
        std::string p = std::string(names[law]) + ".";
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
        for (int i = 0; i < 3; ++i) CHECK_CLOSE(mt.peak_torque[i], ref[p + "peak_torque" + std::to_string(i)], tol, 0.0);
        if (seconds >= 40.0) {
            CHECK(mt.checkpoint_reached[0] == 1);
            CHECK_CLOSE(mt.checkpoint_energy[0], ref[p + "energy_at_40"], tol, 0.0);
        }
        std::printf("  %s: rms %.6f mm, max %.6f mm over %.1f s\n", names[law], mt.rms_error * 1e3, mt.max_error * 1e3, seconds);
        fbrms_sim_free(sim);
    }
}

void error_paths_return_status_and_message() {
    Model m;
    VectorXd q = VectorXd::Zero(6), qd = VectorXd::Zero(6);
    MatrixXd h(6, 6);
    auto message_has = [](const char* needle) { return std::strstr(fbrms_last_error_message(), needle) != nullptr; };
    CHECK(fbrms_model_mass_matrix(m.ptr, nullptr, h.data()) == FBRMS_STATUS_NULL_POINTER);
    CHECK(message_has("`q` is a null pointer"));
    CHECK(fbrms_model_mass_matrix(nullptr, q.data(), h.data()) == FBRMS_STATUS_NULL_POINTER);
    CHECK(message_has("`model`"));
    CHECK(fbrms_model_mass_matrix(m.ptr, q.data(), nullptr) == FBRMS_STATUS_NULL_POINTER);
    CHECK(message_has("`H`"));
    CHECK(fbrms_model_new_default(nullptr) == FBRMS_STATUS_NULL_POINTER);
    size_t nb;
    CHECK(fbrms_model_dims(m.ptr, &nb, nullptr, &nb) == FBRMS_STATUS_NULL_POINTER);
    CHECK(message_has("n_m"));

    q(2) = std::nan("");
    CHECK(fbrms_model_mass_matrix(m.ptr, q.data(), h.data()) == FBRMS_STATUS_NON_FINITE);
    CHECK(message_has("NaN or infinite"));
    q(2) = 0.0;
    qd(4) = INFINITY;
    VectorXd c(6), tau = VectorXd::Zero(3);
    CHECK(fbrms_model_bias_forces(m.ptr, q.data(), qd.data(), c.data()) == FBRMS_STATUS_NON_FINITE);
    CHECK(message_has("`qd`"));
    qd(4) = 0.0;
    const double f_nan[3] = {0.0, std::nan(""), 0.0};
    CHECK(fbrms_model_forward_dynamics(m.ptr, q.data(), qd.data(), tau.data(), f_nan, c.data()) == FBRMS_STATUS_NON_FINITE);
    CHECK(message_has("f_base"));
    alignas(double) unsigned char raw[8 * 7];
    CHECK(fbrms_model_mass_matrix(m.ptr, reinterpret_cast<const double*>(raw + 1), h.data()) == FBRMS_STATUS_MISALIGNED_POINTER);

    FbrmsGains g = FBRMS_SIZED(FbrmsGains);
    CHECK_OK(fbrms_gains_default(&g));
    FbrmsController* ctrl = reinterpret_cast<FbrmsController*>(&g);  // must be overwritten with NULL
    CHECK(fbrms_controller_new(m.ptr, FBRMS_LAW_COUPLED + 1, &g, &ctrl) == FBRMS_STATUS_BAD_LAW);
    CHECK(ctrl == nullptr);
    CHECK(message_has("law code 5"));
    CHECK(fbrms_controller_new(m.ptr, -1, &g, &ctrl) == FBRMS_STATUS_BAD_LAW);
    FbrmsSim* sim = nullptr;
    CHECK(fbrms_sim_new(m.ptr, 17, &g, 1e-3, &sim) == FBRMS_STATUS_BAD_LAW);
    g.kp = std::nan("");
    CHECK(fbrms_controller_new(m.ptr, FBRMS_LAW_LQR, &g, &ctrl) == FBRMS_STATUS_NON_FINITE);
    CHECK(message_has("kp"));
    g.kp = -1.0;
    CHECK(fbrms_controller_new(m.ptr, FBRMS_LAW_LQR, &g, &ctrl) == FBRMS_STATUS_INVALID_PARAMETER);
    CHECK_OK(fbrms_gains_default(&g));
    g.joint_damping_count = 99;
    CHECK(fbrms_controller_new(m.ptr, FBRMS_LAW_LQR, &g, &ctrl) == FBRMS_STATUS_WRONG_SIZE);
    CHECK_OK(fbrms_gains_default(&g));
    CHECK(fbrms_sim_new(m.ptr, FBRMS_LAW_LQR, &g, std::nan(""), &sim) == FBRMS_STATUS_NON_FINITE);
    CHECK(sim == nullptr);

    FbrmsModel* bad = nullptr;
    CHECK(fbrms_model_new_from_json("{\"links\": [", &bad) == FBRMS_STATUS_JSON);
    CHECK(bad == nullptr);
    CHECK(message_has("JSON error"));
    CHECK(fbrms_model_new_from_json("{\"lnks\": []}", &bad) == FBRMS_STATUS_JSON);
    CHECK(message_has("lnks"));
    CHECK(fbrms_model_new_from_json("{\"base\": {\"mass\": -1, \"inertia\": 1, \"length\": 1, \"com\": 0.5}}", &bad) == FBRMS_STATUS_INVALID_PARAMETER);
    CHECK(message_has("base.mass"));
    CHECK(fbrms_model_new_from_json("\xff\xfe", &bad) == FBRMS_STATUS_JSON);
    CHECK(message_has("UTF-8"));
    CHECK(fbrms_model_new_from_json(nullptr, &bad) == FBRMS_STATUS_NULL_POINTER);
    const char* eight_links =
        "{\"links\": [" "{\"mass\":1,\"inertia\":1,\"length\":1,\"com\":0.5},{\"mass\":1,\"inertia\":1,\"length\":1,\"com\":0.5},"
        "{\"mass\":1,\"inertia\":1,\"length\":1,\"com\":0.5},{\"mass\":1,\"inertia\":1,\"length\":1,\"com\":0.5},"
        "{\"mass\":1,\"inertia\":1,\"length\":1,\"com\":0.5},{\"mass\":1,\"inertia\":1,\"length\":1,\"com\":0.5},"
        "{\"mass\":1,\"inertia\":1,\"length\":1,\"com\":0.5}]}";
    CHECK(fbrms_model_new_from_json(eight_links, &bad) == FBRMS_STATUS_INVALID_PARAMETER);
    CHECK(message_has("7 links"));

    // A singular arm: fully stretched, J_m loses rank.
    CHECK_OK(fbrms_controller_new(m.ptr, FBRMS_LAW_MBDF, &g, &ctrl));
    FbrmsDiagnostics diag = FBRMS_SIZED(FbrmsDiagnostics);
    CHECK(fbrms_controller_diagnostics(ctrl, &diag) == FBRMS_STATUS_NOT_READY);
    VectorXd stretched = VectorXd::Zero(6);
    const double x_d[2] = {6.0, 0.0}, zero[2] = {0.0, 0.0};
    double t3[3] = {7.0, 7.0, 7.0};
    CHECK(fbrms_controller_torque(ctrl, stretched.data(), qd.data(), x_d, zero, zero, t3) == FBRMS_STATUS_KINEMATIC_SINGULARITY);
    CHECK(message_has("singularity"));
    CHECK(t3[0] == 7.0);
    fbrms_controller_free(ctrl);

    // An unreachable figure-eight is refused before running.
    Model small("{\"links\": [{\"mass\": 50, \"inertia\": 10, \"length\": 1.0, \"com\": 0.5},"
                " {\"mass\": 50, \"inertia\": 10, \"length\": 0.3, \"com\": 0.15},"
                " {\"mass\": 50, \"inertia\": 10, \"length\": 0.2, \"com\": 0.1}]}");
    CHECK(fbrms_sim_new(small.ptr, FBRMS_LAW_LQR, &g, 1e-3, &sim) == FBRMS_STATUS_UNREACHABLE);
    CHECK(message_has("unreachable"));

    CHECK(std::strcmp(fbrms_status_name(FBRMS_STATUS_JSON), "FBRMS_STATUS_JSON") == 0);
    CHECK(std::strcmp(fbrms_status_name(1234), "FBRMS_STATUS_UNKNOWN") == 0);
    CHECK(std::strcmp(fbrms_version(), FBRMS_VERSION_STRING) == 0);
    fbrms_model_free(nullptr);
    fbrms_controller_free(nullptr);
    fbrms_sim_free(nullptr);
}

void error_messages_are_per_thread() {
    Model m;
    CHECK(fbrms_model_mass_matrix(m.ptr, nullptr, nullptr) == FBRMS_STATUS_NULL_POINTER);
    std::string other;
    std::thread t([&] {
        other = fbrms_last_error_message();
        fbrms_controller_new(nullptr, 0, nullptr, nullptr);
    });
    t.join();
    CHECK(other.empty());
    CHECK(std::strstr(fbrms_last_error_message(), "`H`") != nullptr);
}

void create_free_cycles() {
    FbrmsGains g = FBRMS_SIZED(FbrmsGains);
    CHECK_OK(fbrms_gains_default(&g));
    for (int i = 0; i < 10000; ++i) {
        FbrmsModel* m = nullptr;
        CHECK_OK(i % 2 ? fbrms_model_new_default(&m) : fbrms_model_new_from_json(four_link_json, &m));
        if (i % 2) {
            FbrmsController* c = nullptr;
            CHECK_OK(fbrms_controller_new(m, i % 4, &g, &c));
            fbrms_controller_free(c);
            if (i % 10 == 1) {
                FbrmsSim* s = nullptr;
                // A coarse step keeps the reach check of the 100 s run cheap.
                CHECK_OK(fbrms_sim_new(m, i % 4, &g, 0.05, &s));
                fbrms_sim_free(s);
            }
        }
        // Failed creations must not leak either.
        FbrmsModel* bad = nullptr;
        CHECK(fbrms_model_new_from_json("{\"links\": 3}", &bad) == FBRMS_STATUS_JSON);
        fbrms_model_free(m);
    }
}

void handles_run_on_threads_at_once() {
    auto run = [](double* rms) {
        FbrmsModel* m = nullptr;
        fbrms_model_new_default(&m);
        FbrmsGains g = FBRMS_SIZED(FbrmsGains);
        fbrms_gains_default(&g);
        FbrmsSim* s = nullptr;
        fbrms_sim_new(m, FBRMS_LAW_LQR, &g, 1e-3, &s);
        fbrms_model_free(m);
        FbrmsMetrics mt = FBRMS_SIZED(FbrmsMetrics);
        *rms = (s && fbrms_sim_step(s, 300) == FBRMS_STATUS_OK && fbrms_sim_metrics(s, &mt) == FBRMS_STATUS_OK) ? mt.rms_error : -1.0;
        fbrms_sim_free(s);
    };
    double serial;
    run(&serial);
    CHECK(serial > 0.0);
    double results[4];
    std::vector<std::thread> threads;
    for (double& r : results) threads.emplace_back(run, &r);
    for (auto& t : threads) t.join();
    for (double r : results) CHECK(r == serial);
}

// The mount port against an independent statement of the spring law in Eigen: the springs
// turn with the mount (K in the mount's axes, R K R^T in the inertial frame), the torsional
// spring on the angle difference, and the twist -(k_x - k_y) d_x d_y of off-axis deflection.
void mount_force_is_the_turned_spring_law() {
    Model m;
    FbrmsGains g = FBRMS_SIZED(FbrmsGains);
    CHECK_OK(fbrms_gains_default(&g));
    FbrmsSim* sim = nullptr;
    CHECK_OK(fbrms_sim_new(m.ptr, FBRMS_LAW_BEDP, &g, 1e-3, &sim));
    const double pose[3] = {0.015, -0.01, 0.02}, velocity[3] = {0.0, 0.0, 0.0};
    CHECK_OK(fbrms_sim_set_mount(sim, pose, velocity));
    CHECK_OK(fbrms_sim_step(sim, 400));
    VectorXd q(6), qd(6);
    CHECK_OK(fbrms_sim_state(sim, q.data(), qd.data()));
    double force[3];
    CHECK_OK(fbrms_sim_mount_force(sim, force));
    const Eigen::Rotation2Dd r(pose[2]);
    const Eigen::Vector2d d = r.inverse() * (q.head<2>() - Eigen::Vector2d(pose[0], pose[1]));
    const Eigen::Matrix2d k = Eigen::Vector2d(1748.0, 751.0).asDiagonal();
    const Eigen::Vector2d f = r.toRotationMatrix() * k * d;
    const double moment = 39321.0 * (q[2] - pose[2]) - (1748.0 - 751.0) * d.x() * d.y();
    CHECK(check::close(force[0], f.x(), 1e-12, 1e-12));
    CHECK(check::close(force[1], f.y(), 1e-12, 1e-12));
    CHECK(check::close(force[2], moment, 1e-12, 1e-12));
    const double bad[3] = {0.0, std::nan(""), 0.0};
    CHECK(fbrms_sim_set_mount(sim, bad, velocity) == FBRMS_STATUS_NON_FINITE);
    CHECK(fbrms_sim_mount_force(sim, nullptr) == FBRMS_STATUS_NULL_POINTER);
    fbrms_sim_free(sim);
}

// ------------------------------------------------------------------ spatial models

// spatial7, the 7-joint arm on the 6-DoF base, written out in full.
const char* spatial7_json = R"({
  "model": "spatial",
  "base": {"mass": 490.35, "com": [0.7, 0, 0], "inertia": [92.41, 0, 0, 87.56, 0, 87.56]},
  "joints": [
    {"xyz": [1.006, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1], "body": null},
    {"xyz": [0, 0, 0], "rpy": [0, 0, 0], "axis": [0, 1, 0], "body": {"mass": 55.67, "com": [1.04, 0, 0], "inertia": [1.1134, 0, 0, 49.52, 0, 49.52]}},
    {"xyz": [2.08, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1], "body": null},
    {"xyz": [0, 0, 0], "rpy": [0, 0, 0], "axis": [0, 1, 0], "body": {"mass": 68.9475, "com": [0.52, 0, 0], "inertia": [1.37895, 0, 0, 42.199947, 0, 42.199947]}},
    {"xyz": [1.04, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1], "body": {"mass": 22.9825, "com": [0.52, 0, 0], "inertia": [0.45965, 0, 0, 14.066649, 0, 14.066649]}},
    {"xyz": [1.04, 0, 0], "rpy": [0, 0, 0], "axis": [0, 0, 1], "body": null},
    {"xyz": [0, 0, 0], "rpy": [0, 0, 0], "axis": [0, 1, 0], "body": {"mass": 456.53, "com": [0.475, 0, 0], "inertia": [36.5224, 0, 0, 80.11, 0, 80.11]}}
  ],
  "tip_offset": [0.862, 0, 0],
  "task": "xyz",
  "base_stiffness": [1748, 751, 1000, 60000, 39321, 39321],
  "base_damping": [0, 0, 0, 0, 0, 0]
})";

// A 4-joint arm with general axes and rotated joint frames on full (coupled) springs and
// dampers, tracking x and z; the base is spatial7's.
const char* general4_json = R"({
  "joints": [
    {"xyz": [0.8, 0.1, 0.2], "rpy": [0.3, -0.2, 0.5], "axis": [0.2, 0.9, 0.4], "body": {"mass": 40, "com": [0.4, 0.05, -0.02], "inertia": [2, 0.1, 0, 3, 0.2, 2.5]}},
    {"xyz": [1.2, 0, 0.1], "rpy": [-0.4, 0.1, 0.2], "axis": [1, 0.3, -0.2], "body": null},
    {"xyz": [0.9, -0.1, 0], "rpy": [0.1, 0.6, -0.3], "axis": [0, 0.5, 1], "body": {"mass": 25, "com": [0.3, 0, 0.05], "inertia": [1, 0, 0.05, 1.5, 0, 1.2]}},
    {"xyz": [0.7, 0.2, -0.1], "rpy": [0, 0, 0.4], "axis": [0.3, -0.4, 0.8], "body": {"mass": 60, "com": [0.2, 0.02, 0], "inertia": [3, 0.2, 0.1, 2.5, 0, 2]}}
  ],
  "tip_offset": [0.3, 0.1, -0.2],
  "task": "xz",
  "base_stiffness_matrix": [[2000, 100, 0, 0, 50, 0], [100, 1500, 0, 20, 0, 0], [0, 0, 1800, 0, 0, 30],
                            [0, 20, 0, 50000, 500, 0], [50, 0, 0, 500, 40000, 0], [0, 0, 30, 0, 0, 30000]],
  "base_damping_matrix": [[20, 1, 0, 0, 0, 0], [1, 15, 0, 0, 0, 0], [0, 0, 18, 0, 0, 0.5],
                          [0, 0, 0, 200, 2, 0], [0, 0, 0, 2, 150, 0], [0, 0, 0.5, 0, 0, 100]]
})";

// States of a spatial model, deterministic: the base a little deflected, the joints far
// around, every rate non-zero.
std::vector<std::pair<VectorXd, VectorXd>> spatial_states(size_t nm, int count) {
    std::vector<std::pair<VectorXd, VectorXd>> out;
    const double start[7] = {-0.17, -0.17, 1.05, 0.26, -0.44, -1.57, -0.26};
    for (int k = 0; k < count; ++k) {
        VectorXd q(6 + nm), qd(6 + nm);
        for (size_t i = 0; i < 6; ++i) q(i) = (i < 3 ? 0.03 : 0.02) * std::sin(1.3 * k + 0.7 * i + 0.1);
        for (size_t i = 0; i < nm; ++i) q(6 + i) = start[i % 7] + 0.6 * std::sin(0.9 * k + 1.7 * i);
        for (size_t i = 0; i < 6 + nm; ++i) qd(i) = 0.4 * std::cos(0.37 * k + 1.1 * i) * (i < 6 ? 0.3 : 1.0);
        out.emplace_back(q, qd);
    }
    return out;
}

void spatial_model_sizes_and_mass_matrix() {
    Model m(spatial7_json);
    CHECK(m.nb == 6 && m.nm == 7 && m.nt == 3);
    // All defaults is spatial7 itself: the same H, bit for bit.
    Model defaults("{\"model\": \"spatial\"}");
    Model general(general4_json);
    CHECK(general.nb == 6 && general.nm == 4 && general.nt == 2);
    for (const auto& s : spatial_states(m.nm, 20)) {
        // Mapped straight from the library's column-major array.
        std::vector<double> raw(m.n() * m.n());
        CHECK_OK(fbrms_model_mass_matrix(m.ptr, s.first.data(), raw.data()));
        Eigen::Map<const MatrixXd> h(raw.data(), m.n(), m.n());
        CHECK(h == defaults.mass(s.first));
        CHECK(h == h.transpose());
        Eigen::LLT<MatrixXd> llt(h);
        CHECK(llt.info() == Eigen::Success);
        MatrixXd l = llt.matrixL();
        CHECK((l * l.transpose() - h).norm() <= 1e-10 * h.norm());
        CHECK(s.second.dot(h * s.second) > 0.0);
        // H_b(0,0) .. (2,2) is the whole system's mass, whatever the posture.
        const double mass = 490.35 + 55.67 + 68.9475 + 22.9825 + 456.53;
        for (int i = 0; i < 3; ++i) CHECK_CLOSE(h(i, i), mass, 1e-14, 0.0);
    }
    for (const auto& s : spatial_states(general.nm, 20)) {
        MatrixXd h = general.mass(s.first);
        CHECK(h == h.transpose());
        CHECK(Eigen::LLT<MatrixXd>(h).info() == Eigen::Success);
    }
}

void spatial_jacobian_matches_finite_differences_of_the_tip() {
    for (const char* json : {spatial7_json, general4_json}) {
        Model m(json);
        for (const auto& s : spatial_states(m.nm, 10)) {
            MatrixXd j = m.jacobian(s.first);
            CHECK(j.rows() == static_cast<Eigen::Index>(m.nt) && j.cols() == static_cast<Eigen::Index>(m.n()));
            const double h = 1e-6;
            for (size_t k = 0; k < m.n(); ++k) {
                VectorXd qp = s.first, qm = s.first;
                qp(k) += h;
                qm(k) -= h;
                VectorXd fd = (m.tip(qp) - m.tip(qm)) / (2 * h);
                for (size_t r = 0; r < m.nt; ++r) CHECK_CLOSE(j(r, k), fd(r), 1e-7, 1e-8);
            }
            // Translating the base moves the tip alike: J_b's first three columns select the task's rows.
            const std::vector<size_t> rows = m.nt == 3 ? std::vector<size_t>{0, 1, 2} : std::vector<size_t>{0, 2};
            for (size_t r = 0; r < m.nt; ++r)
                for (size_t c = 0; c < 3; ++c) CHECK(j(r, c) == (rows[r] == c ? 1.0 : 0.0));
            const double dt = 1e-6;
            MatrixXd jdot = (m.jacobian(s.first + dt * s.second) - m.jacobian(s.first - dt * s.second)) / (2 * dt);
            VectorXd expected = jdot * s.second, got = m.jdot_qd(s.first, s.second);
            for (size_t r = 0; r < m.nt; ++r) CHECK_CLOSE(got(r), expected(r), 1e-6, 1e-8);
        }
    }
}

void spatial_forward_dynamics_solves_the_equations_of_motion() {
    for (const char* json : {spatial7_json, general4_json}) {
        Model m(json);
        auto springs = m.springs();
        const MatrixXd &kb = springs.first, &db = springs.second;
        CHECK(kb == kb.transpose() && db == db.transpose());
        if (json == spatial7_json) {
            double k[6], d[6];
            CHECK_OK(fbrms_model_base_spring(m.ptr, k, d));
            CHECK(kb == MatrixXd(Eigen::Map<const VectorXd>(k, 6).asDiagonal()));
            CHECK(db.isZero(0.0));
        } else {
            CHECK(kb(0, 1) == 100.0 && kb(4, 0) == 50.0 && db(5, 2) == 0.5);
            double k[6] = {-1, -1, -1, -1, -1, -1}, d[6];
            CHECK(fbrms_model_base_spring(m.ptr, k, d) == FBRMS_STATUS_WRONG_SIZE);
            CHECK(k[0] == -1.0);
        }
        for (const auto& s : spatial_states(m.nm, 10)) {
            const VectorXd &q = s.first, &qd = s.second;
            VectorXd tau(m.nm);
            for (size_t i = 0; i < m.nm; ++i) tau(i) = 50.0 * std::sin(1.0 + i);
            const double f[6] = {20.0, -10.0, 5.0, 3.0, -2.0, 1.5};
            MatrixXd h = m.mass(q);
            VectorXd rhs = -m.bias(q, qd);
            rhs.head(6) += Eigen::Map<const VectorXd>(f, 6) - kb * q.head(6) - db * qd.head(6);
            rhs.tail(m.nm) += tau;
            VectorXd expected = h.llt().solve(rhs);
            VectorXd got = m.forward(q, qd, tau, f);
            CHECK((got - expected).norm() <= 1e-9 * expected.norm());
            rhs.head(6) -= Eigen::Map<const VectorXd>(f, 6);
            VectorXd free = m.forward(q, qd, tau, nullptr);
            CHECK((free - h.llt().solve(rhs)).norm() <= 1e-9 * free.norm());
            // E_b from H_b and K_b.
            const double e = 0.5 * qd.head(6).dot(h.topLeftCorner(6, 6) * qd.head(6)) + 0.5 * q.head(6).dot(kb * q.head(6));
            CHECK_CLOSE(m.base_energy(q, qd), e, 1e-12, 0.0);
        }
        auto s = spatial_states(m.nm, 1)[0];
        VectorXd c1 = m.bias(s.first, s.second), c2 = m.bias(s.first, 2.0 * s.second);
        CHECK((c2 - 4.0 * c1).norm() <= 1e-10 * c2.norm());
        CHECK(m.bias(s.first, VectorXd::Zero(m.n())).norm() == 0.0);
    }
}

void spatial_models_refuse_planar_gains_and_hostile_input() {
    Model m(spatial7_json);
    FbrmsGains g = FBRMS_SIZED(FbrmsGains);
    CHECK_OK(fbrms_gains_default(&g));
    auto message_has = [](const char* needle) { return std::strstr(fbrms_last_error_message(), needle) != nullptr; };
    // Controllers and simulations serve it (tests/cpp/test_spatial.cpp); the planar 3-link
    // gains do not fit its 7 joints and 6 base coordinates, and say so.
    FbrmsController* ctrl = reinterpret_cast<FbrmsController*>(&g);
    CHECK(fbrms_controller_new(m.ptr, FBRMS_LAW_LQR, &g, &ctrl) == FBRMS_STATUS_WRONG_SIZE);
    CHECK(ctrl == nullptr && message_has("joint_damping"));
    FbrmsSim* sim = reinterpret_cast<FbrmsSim*>(&g);
    CHECK(fbrms_sim_new(m.ptr, FBRMS_LAW_BEDP, &g, 1e-3, &sim) == FBRMS_STATUS_WRONG_SIZE);
    CHECK(sim == nullptr && message_has("joint_damping"));
    const double angles[7] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7};
    g.joint_damping_count = 7;
    CHECK(fbrms_sim_new_with_angles(m.ptr, FBRMS_LAW_MBDF, &g, 1e-3, angles, &sim) == FBRMS_STATUS_WRONG_SIZE);
    CHECK(sim == nullptr && message_has("energy_gain"));
    // The text's kind is checked: both arms at once is no system.
    FbrmsModel* bad = nullptr;
    CHECK(fbrms_model_new_from_json("{\"links\": [], \"joints\": []}", &bad) == FBRMS_STATUS_JSON);
    CHECK(bad == nullptr && message_has("both `links`"));
    CHECK(fbrms_model_new_from_json("{\"model\": \"spatial\", \"joints\": [{\"xyz\": [1, 0, 0], \"rpy\": [0, 0, 0], \"axis\": [0, 0, 0]}, {\"xyz\": [1, 0, 0], \"rpy\": [0, 0, 0], \"axis\": [0, 0, 1]}], \"task\": \"xy\"}", &bad) == FBRMS_STATUS_INVALID_PARAMETER);
    CHECK(message_has("joints[0].axis"));
    // Hostile numbers stay refused, nothing written.
    VectorXd q = VectorXd::Zero(13), qd = VectorXd::Zero(13);
    q(12) = std::nan("");
    std::vector<double> h(169, -3.0);
    CHECK(fbrms_model_mass_matrix(m.ptr, q.data(), h.data()) == FBRMS_STATUS_NON_FINITE);
    CHECK(h[0] == -3.0 && h[168] == -3.0);
    q(12) = 0.0;
    const double f_inf[6] = {0, 0, 0, 0, 0, INFINITY};
    VectorXd tau = VectorXd::Zero(7), qdd(13);
    CHECK(fbrms_model_forward_dynamics(m.ptr, q.data(), qd.data(), tau.data(), f_inf, qdd.data()) == FBRMS_STATUS_NON_FINITE);
    CHECK(message_has("f_base"));
}

}  // namespace

int main(int argc, char** argv) {
    if (argc > 1) reference_file = argv[1];
    std::printf("fbrms %s (header %s)\n", fbrms_version(), FBRMS_VERSION_STRING);
    return check::run({
        {"mass matrix is symmetric positive definite (Eigen::LLT)", mass_matrix_is_symmetric_positive_definite},
        {"Jacobian and Jdot qd match finite differences", jacobian_matches_finite_differences_of_the_tip},
        {"forward dynamics solves H qdd = tau - c - K q - D qd", forward_dynamics_solves_the_equations_of_motion},
        {"controller null-space step and torque match Eigen (COD pseudo-inverse)", controller_null_space_step_matches_eigen},
        {"closed loop through fbrms_sim_* equals the Rust run", closed_loop_equals_the_rust_run},
        {"error paths return their status and message", error_paths_return_status_and_message},
        {"error messages are per thread", error_messages_are_per_thread},
        {"10000 create/free cycles", create_free_cycles},
        {"different handles on different threads", handles_run_on_threads_at_once},
        {"mount force is the turned spring law (Eigen::Rotation2D)", mount_force_is_the_turned_spring_law},
        {"spatial: sizes, H symmetric positive definite (Eigen::Map, LLT)", spatial_model_sizes_and_mass_matrix},
        {"spatial: Jacobian and Jdot qd match finite differences", spatial_jacobian_matches_finite_differences_of_the_tip},
        {"spatial: forward dynamics = H \\ (tau - C - K_b q_b - D_b qd_b), E_b", spatial_forward_dynamics_solves_the_equations_of_motion},
        {"spatial: planar gains refused by size, hostile input refused", spatial_models_refuse_planar_gains_and_hostile_input},
    });
}
