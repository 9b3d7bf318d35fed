// Nanoseconds per call through the C ABI, for comparison with `cargo bench --bench capi`
// (the same calls on the same states made in Rust, directly on the core).
//
// States: 2000 consecutive states of the scenario's LQR run from t = 10 s, with their
// references, walked forward and back so that consecutive calls stay one step apart (the
// LQR's warm-started Riccati update then sees the drift it sees in a simulation).

#include <fbrms.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

namespace {

struct Recorded {
    double q[6], qd[6], x_d[2], xd_d[2], xdd_d[2];
};

std::vector<Recorded> record() {
    FbrmsModel* m = nullptr;
    fbrms_model_new_default(&m);
    FbrmsGains g = FBRMS_SIZED(FbrmsGains);
    fbrms_gains_default(&g);
    FbrmsSim* sim = nullptr;
    if (fbrms_sim_new(m, FBRMS_LAW_LQR, &g, 1e-3, &sim) != FBRMS_STATUS_OK || fbrms_sim_step(sim, 10000) != FBRMS_STATUS_OK) {
        std::fprintf(stderr, "recording failed: %s\n", fbrms_last_error_message());
        std::exit(1);
    }
    std::vector<Recorded> out(2000);
    for (auto& r : out) {
        fbrms_sim_state(sim, r.q, r.qd);
        fbrms_sim_reference(sim, r.x_d, r.xd_d, r.xdd_d);
        fbrms_sim_step(sim, 1);
    }
    fbrms_sim_free(sim);
    fbrms_model_free(m);
    return out;
}

size_t ping_pong(size_t k, size_t len) {
    return (k / len) % 2 == 0 ? k % len : len - 1 - k % len;
}

// Best time per call over many short batches, ns: on a loaded machine some batches run
// undisturbed (the same statistic as the interleaved report of `cargo bench --bench capi`).
template <class F>
double ns_per_call(F&& call, size_t calls_per_batch) {
    size_t k = 0;
    for (size_t i = 0; i < 10 * calls_per_batch; ++i) call(k++);  // warm-up
    double best = 1e300;
    for (int batch = 0; batch < 300; ++batch) {
        auto t0 = std::chrono::steady_clock::now();
        for (size_t i = 0; i < calls_per_batch; ++i) call(k++);
        auto t1 = std::chrono::steady_clock::now();
        best = std::min(best, std::chrono::duration<double, std::nano>(t1 - t0).count() / calls_per_batch);
    }
    return best;
}

volatile double sink;

}  // namespace

int main() {
    const auto states = record();
    const size_t len = states.size();
    FbrmsModel* m = nullptr;
    fbrms_model_new_default(&m);
    FbrmsGains g = FBRMS_SIZED(FbrmsGains);
    fbrms_gains_default(&g);
    FbrmsController* lqr = nullptr;
    fbrms_controller_new(m, FBRMS_LAW_LQR, &g, &lqr);
    int failures = 0;

    double h[36];
    const double t_mass = ns_per_call([&](size_t k) {
        failures += fbrms_model_mass_matrix(m, states[ping_pong(k, len)].q, h) != FBRMS_STATUS_OK;
        sink = h[7];
    }, 2000);
    double qdd[6];
    const double tau0[3] = {100.0, -50.0, 5.0};
    const double t_fd = ns_per_call([&](size_t k) {
        const auto& s = states[ping_pong(k, len)];
        failures += fbrms_model_forward_dynamics(m, s.q, s.qd, tau0, nullptr, qdd) != FBRMS_STATUS_OK;
        sink = qdd[4];
    }, 2000);
    double tau[3];
    const double t_lqr = ns_per_call([&](size_t k) {
        const auto& s = states[ping_pong(k, len)];
        failures += fbrms_controller_torque(lqr, s.q, s.qd, s.x_d, s.xd_d, s.xdd_d, tau) != FBRMS_STATUS_OK;
        sink = tau[1];
    }, 200);
    fbrms_controller_free(lqr);
    fbrms_model_free(m);
    if (failures) {
        std::fprintf(stderr, "%d calls failed\n", failures);
        return 1;
    }
    std::printf("C++ through the C ABI, ns per call (best of 300 batches):\n");
    std::printf("  fbrms_model_mass_matrix       %8.1f\n", t_mass);
    std::printf("  fbrms_model_forward_dynamics  %8.1f\n", t_fd);
    std::printf("  fbrms_controller_torque (LQR) %8.1f\n", t_lqr);
    return 0;
}
