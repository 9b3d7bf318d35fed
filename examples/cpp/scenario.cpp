// The reference scenario through the C ABI from C++, with Eigen::Map over the arrays the
// library fills (column-major, like Eigen's default).
//
//   c++ -std=c++17 scenario.cpp $(pkg-config --cflags --libs fbrms eigen3) -o scenario && ./scenario [SECONDS]

#include <fbrms.h>

#include <Eigen/Dense>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

void ok(FbrmsStatus status, const char* what) {
    if (status != FBRMS_STATUS_OK)
        throw std::runtime_error(std::string(what) + ": " + fbrms_status_name(status) + ": " + fbrms_last_error_message());
}

// Handles owned by unique_ptr, freed by the library's own functions.
using Model = std::unique_ptr<FbrmsModel, decltype(&fbrms_model_free)>;
using Sim = std::unique_ptr<FbrmsSim, decltype(&fbrms_sim_free)>;

}  // namespace

int main(int argc, char** argv) try {
    const double dt = 1e-3;
    const double seconds = argc > 1 ? std::atof(argv[1]) : 100.0;
    if (!(seconds > 0.0)) throw std::runtime_error("usage: scenario [SECONDS > 0]");
    FbrmsModel* raw_model = nullptr;
    ok(fbrms_model_new_default(&raw_model), "fbrms_model_new_default");
    Model model(raw_model, &fbrms_model_free);
    size_t nb, nm, nt;
    ok(fbrms_model_dims(model.get(), &nb, &nm, &nt), "fbrms_model_dims");
    const Eigen::Index n = static_cast<Eigen::Index>(nb + nm);
    FbrmsGains gains = FBRMS_SIZED(FbrmsGains);
    ok(fbrms_gains_default(&gains), "fbrms_gains_default");

    std::printf("fbrms %s: scenario tracking over %.1f s through the C ABI\n", fbrms_version(), seconds);
    const char* names[] = {"NONE", "MBDF", "BEDP", "LQR", "COUPLED"};
    for (int law = FBRMS_LAW_NONE; law <= FBRMS_LAW_COUPLED; ++law) {
        FbrmsSim* raw_sim = nullptr;
        ok(fbrms_sim_new(model.get(), law, &gains, dt, &raw_sim), "fbrms_sim_new");
        Sim sim(raw_sim, &fbrms_sim_free);
        ok(fbrms_sim_step(sim.get(), static_cast<uint64_t>(seconds / dt + 0.5)), "fbrms_sim_step");
        FbrmsMetrics m = FBRMS_SIZED(FbrmsMetrics);
        ok(fbrms_sim_metrics(sim.get(), &m), "fbrms_sim_metrics");

        // The final state and the physics there, viewed in place as Eigen objects.
        std::vector<double> q(n), qd(n), h(n * n);
        ok(fbrms_sim_state(sim.get(), q.data(), qd.data()), "fbrms_sim_state");
        Eigen::Map<const Eigen::VectorXd> qv(q.data(), n), qdv(qd.data(), n);
        ok(fbrms_model_mass_matrix(model.get(), q.data(), h.data()), "fbrms_model_mass_matrix");
        Eigen::Map<const Eigen::MatrixXd> hm(h.data(), n, n);
        const double kinetic = 0.5 * qdv.dot(hm * qdv);
        Eigen::Map<const Eigen::VectorXd> peak_tau(m.peak_torque, static_cast<Eigen::Index>(m.n_m));

        std::printf("%-4s rms %.4f mm, max %.4f mm, base %.3f mm / %.4f mrad, int E_b %.4f J s, final kinetic %.3e J\n",
                    names[law], m.rms_error * 1e3, m.max_error * 1e3, m.peak_base_translation * 1e3,
                    m.peak_base_rotation * 1e3, m.base_energy_integral, kinetic);
        std::printf("     q_b(end) = [% .3e % .3e % .3e], peak |tau| = [%.1f %.1f %.1f] N m\n", qv(0), qv(1), qv(2),
                    peak_tau(0), peak_tau(1), peak_tau(2));
    }
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
}
