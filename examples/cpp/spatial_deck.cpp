// A spatial arm on a moving deck through the C ABI from C++17 with Eigen: the 7-joint arm
// of `fbrms defaults --scenario spatial7`, its mount (the base springs' far end) moved by
// a slow roll and heave given as an Eigen::Isometry3d at every step (what a master coupling
// the arm to a ship, a platform or a station model does), the state and the physics read
// in place through Eigen::Map.
//
//   fbrms defaults --scenario spatial7 | python3 -c 'import json,sys; json.dump(json.load(sys.stdin)["system"], sys.stdout)' > spatial7.json
//   c++ -std=c++17 spatial_deck.cpp $(pkg-config --cflags --libs fbrms eigen3) -o spatial_deck && ./spatial_deck spatial7.json [SECONDS]
//
// For each law it runs the scenario on the fixed ground and on the deck and checks, exiting
// non-zero if not:
//   - the worksite moves with the deck: the reference the controller tracks in inertial axes
//     is the deck's Isometry3d applied to the figure-eight point (given in the mount's frame),
//     to within what holding the mount's velocity over a step moves it off the deck;
//   - the tip the controller measures is the model's end effector at the state read back;
//   - on the deck the tip tracks its worksite within the ground run's worst error plus twice
//     the deck acceleration the law is not told of over K_p (the mount's acceleration is no
//     input: e'' + K_d e' + K_p e = -a_deck, whose steady error is |a_deck| / K_p).

#include <fbrms.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;

void ok(FbrmsStatus status, const char* what) {
    if (status != FBRMS_STATUS_OK)
        throw std::runtime_error(std::string(what) + ": " + fbrms_status_name(status) + ": " + fbrms_last_error_message());
}

void require(bool holds, const std::string& what) {
    if (!holds) throw std::runtime_error("check failed: " + what);
}

// Handles owned by unique_ptr, freed by the library's own functions.
using Model = std::unique_ptr<FbrmsModel, decltype(&fbrms_model_free)>;
using Sim = std::unique_ptr<FbrmsSim, decltype(&fbrms_sim_free)>;

// The mount's pose as fbrms_sim_set_mount takes it, (x, y, z, rx, ry, rz): the frame
// Trans(x, y, z) Rx(rx) Ry(ry) Rz(rz), the convention of the base coordinates q_b. The angles
// are read off the rotation with ry in [-pi/2, pi/2] (Eigen's eulerAngles(0, 1, 2) puts the
// first angle in [0, pi] instead, which turns a small negative roll into angles near pi).
Vector6d pose_of(const Eigen::Isometry3d& mount) {
    const Eigen::Matrix3d r = mount.rotation();
    Vector6d pose;
    pose.head<3>() = mount.translation();
    pose.tail<3>() << std::atan2(-r(1, 2), r(2, 2)), std::asin(std::fmax(-1.0, std::fmin(1.0, r(0, 2)))), std::atan2(-r(0, 1), r(0, 0));
    return pose;
}

// The deck: a roll of `roll` rad about a horizontal axis and a heave of `heave` m, both
// rising as (1 - cos w t) / 2 from rest at t = 0 (where the mount is the ground's).
struct Deck {
    double roll = 4e-3, heave = 8e-3, w = 2.0 * M_PI / 10.0;
    Eigen::Vector3d axis = Eigen::Vector3d(1.0, 0.6, 0.0).normalized();

    double rise(double t) const { return 0.5 * (1.0 - std::cos(w * t)); }
    double rise_rate(double t) const { return 0.5 * w * std::sin(w * t); }
    Eigen::Isometry3d at(double t) const {
        return Eigen::Translation3d(0.0, 0.0, heave * rise(t)) * Eigen::AngleAxisd(roll * rise(t), axis);
    }
    // The mount origin's velocity and the angular velocity, inertial axes (a fixed axis).
    Vector6d velocity(double t) const {
        Vector6d v;
        v << 0.0, 0.0, heave * rise_rate(t), axis * (roll * rise_rate(t));
        return v;
    }
    // The largest acceleration a point within `reach` m of the mount origin gets from the
    // deck: the heave's and the roll's angular acceleration times the reach, plus the
    // centripetal term, at their peaks.
    double peak_acceleration(double reach) const {
        const double rate = 0.5 * w * roll;
        return 0.5 * w * w * heave + (0.5 * w * w * roll + rate * rate) * reach;
    }
};

struct Run {
    FbrmsMetrics metrics = FBRMS_SIZED(FbrmsMetrics);
    double worst_reference_gap = 0.0;  // |reference - deck * x_d|, m
    double worst_tip_gap = 0.0;        // |diagnostics' tip - end effector(q)|, m
    double reach = 0.0;                // the largest |tip - mount origin| seen, m
};

Run run(FbrmsModel* model, int law, const FbrmsGains& gains, double dt, uint64_t steps, const Deck* deck) {
    size_t nb, nm, nt;
    ok(fbrms_model_dims(model, &nb, &nm, &nt), "fbrms_model_dims");
    const Eigen::Index n = static_cast<Eigen::Index>(nb + nm);
    FbrmsSim* raw = nullptr;
    ok(fbrms_sim_new(model, law, &gains, dt, &raw), "fbrms_sim_new");
    Sim sim(raw, &fbrms_sim_free);
    Run out;
    Eigen::VectorXd q(n), qd(n), tip(nt);
    Eigen::Vector3d x_d, xd_d, xdd_d;
    for (uint64_t k = 0; k < steps; ++k) {
        const double t = static_cast<double>(k) * dt;
        const Eigen::Isometry3d mount = deck ? deck->at(t) : Eigen::Isometry3d::Identity();
        if (deck) {
            const Vector6d pose = pose_of(mount), velocity = deck->velocity(t);
            ok(fbrms_sim_set_mount(sim.get(), pose.data(), velocity.data()), "fbrms_sim_set_mount");
        }
        if (k % 50 == 0) {
            // The state, the reference (mount frame) and what the controller sees (inertial).
            ok(fbrms_sim_state(sim.get(), q.data(), qd.data()), "fbrms_sim_state");
            ok(fbrms_sim_reference(sim.get(), x_d.data(), xd_d.data(), xdd_d.data()), "fbrms_sim_reference");
            FbrmsDiagnostics d = FBRMS_SIZED(FbrmsDiagnostics);
            ok(fbrms_sim_diagnostics(sim.get(), &d), "fbrms_sim_diagnostics");
            ok(fbrms_model_end_effector(model, q.data(), tip.data()), "fbrms_model_end_effector");
            Eigen::Map<const Eigen::Vector3d> seen_reference(d.reference), seen_tip(d.tip);
            out.worst_reference_gap = std::fmax(out.worst_reference_gap, (seen_reference - mount * x_d).norm());
            out.worst_tip_gap = std::fmax(out.worst_tip_gap, (seen_tip - tip.head<3>()).norm());
            out.reach = std::fmax(out.reach, (tip.head<3>() - mount.translation()).norm());
        }
        ok(fbrms_sim_step(sim.get(), 1), "fbrms_sim_step");
    }
    ok(fbrms_sim_metrics(sim.get(), &out.metrics), "fbrms_sim_metrics");
    return out;
}

std::string read_file(const char* path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(std::string("cannot read ") + path);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
}

}  // namespace

int main(int argc, char** argv) try {
    if (argc < 2) throw std::runtime_error("usage: spatial_deck SYSTEM_JSON [SECONDS > 0]");
    const double dt = 1e-3;
    const double seconds = argc > 2 ? std::atof(argv[2]) : 20.0;
    if (!(seconds > 0.0)) throw std::runtime_error("usage: spatial_deck SYSTEM_JSON [SECONDS > 0]");
    const uint64_t steps = static_cast<uint64_t>(std::llround(seconds / dt));
    FbrmsModel* raw_model = nullptr;
    ok(fbrms_model_new_from_json(read_file(argv[1]).c_str(), &raw_model), "fbrms_model_new_from_json");
    Model model(raw_model, &fbrms_model_free);
    size_t nb, nm, nt;
    ok(fbrms_model_dims(model.get(), &nb, &nm, &nt), "fbrms_model_dims");
    require(nb == 6 && nt == 3, "a spatial model tracking the tip's x, y and z");
    FbrmsGains gains = FBRMS_SIZED(FbrmsGains);
    ok(fbrms_gains_for_model(model.get(), &gains), "fbrms_gains_for_model");
    const Deck deck;

    std::printf("fbrms %s: %zu-joint spatial arm, %.1f s on the ground and on a deck rolling %.1f mrad and heaving %.1f mm every %.0f s\n",
                fbrms_version(), nm, seconds, deck.roll * 1e3, deck.heave * 1e3, 2.0 * M_PI / deck.w);
    const char* names[] = {"NONE", "MBDF", "BEDP", "LQR", "COUPLED"};
    for (int law = FBRMS_LAW_NONE; law <= FBRMS_LAW_COUPLED; ++law) {
        const Run ground = run(model.get(), law, gains, dt, steps, nullptr);
        const Run moving = run(model.get(), law, gains, dt, steps, &deck);
        const double bound = ground.metrics.max_error + 2.0 * deck.peak_acceleration(moving.reach) / gains.kp;
        std::printf("%-7s ground: rms %.9f mm, max %.9f mm, base %.4f mrad\n", names[law], ground.metrics.rms_error * 1e3,
                    ground.metrics.max_error * 1e3, ground.metrics.peak_base_rotation * 1e3);
        std::printf("%-7s deck:   rms %.9f mm, max %.9f mm (bound %.4f mm), base %.4f mrad from the mount; worksite off the deck's Isometry3d by %.1e m (held %.1e)\n",
                    names[law], moving.metrics.rms_error * 1e3, moving.metrics.max_error * 1e3, bound * 1e3,
                    moving.metrics.peak_base_rotation * 1e3, moving.worst_reference_gap, deck.peak_acceleration(moving.reach) * dt * dt);
        // Over a step the simulation holds the mount's velocity and moves its pose on with it,
        // so the mount it holds departs from the deck by under a dt^2 / 2 at a point of the arm.
        const double held = deck.peak_acceleration(moving.reach) * dt * dt;
        require(ground.worst_reference_gap <= 1e-12 && moving.worst_reference_gap <= held, "the reference is the deck's Isometry3d applied to the figure-eight point");
        require(ground.worst_tip_gap <= 1e-12 && moving.worst_tip_gap <= 1e-12, "the controller's tip is the end effector at the state");
        require(moving.metrics.max_error <= bound, "the tip tracks its worksite on the deck within the bound");
    }
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
}
