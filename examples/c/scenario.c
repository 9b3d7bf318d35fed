/* The reference scenario through the C ABI: the figure-eight tracked by the four null-space
 * laws, with the scenario's metrics printed per law.
 *
 *   cc scenario.c $(pkg-config --cflags --libs fbrms) -o scenario && ./scenario [SECONDS]
 */

#include <fbrms.h>

#include <stdio.h>
#include <stdlib.h>

static int report(FbrmsStatus status, const char *what) {
    if (status != FBRMS_STATUS_OK) {
        fprintf(stderr, "%s failed: %s: %s\n", what, fbrms_status_name(status), fbrms_last_error_message());
        return 1;
    }
    return 0;
}

int main(int argc, char **argv) {
    const double dt = 1e-3;
    const double seconds = argc > 1 ? atof(argv[1]) : 100.0;
    const char *names[] = {"NONE", "MBDF", "BEDP", "LQR", "COUPLED"};
    FbrmsModel *model = NULL;
    FbrmsGains gains = FBRMS_SIZED(FbrmsGains);
    int law, failures = 0;

    if (!(seconds > 0.0)) {
        fprintf(stderr, "usage: %s [SECONDS > 0]\n", argv[0]);
        return 2;
    }
    if (report(fbrms_model_new_default(&model), "fbrms_model_new_default") ||
        report(fbrms_gains_default(&gains), "fbrms_gains_default")) {
        return 1;
    }
    printf("fbrms %s: scenario tracking over %.1f s, dt = %g s\n", fbrms_version(), seconds, dt);
    printf("%-7s %10s %10s %12s %12s %12s %12s %12s\n", "law", "rms mm", "max mm", "base mm", "base mrad",
           "E_b(40) J", "E_b(end) J", "int E_b J s");
    for (law = FBRMS_LAW_NONE; law <= FBRMS_LAW_COUPLED; ++law) {
        FbrmsSim *sim = NULL;
        FbrmsMetrics m = FBRMS_SIZED(FbrmsMetrics);
        if (report(fbrms_sim_new(model, law, &gains, dt, &sim), "fbrms_sim_new")) {
            failures++;
            continue;
        }
        /* Stepping in chunks lets a caller interleave its own work; the result is the same. */
        {
            unsigned long long steps = (unsigned long long)(seconds / dt + 0.5), done = 0;
            FbrmsStatus status = FBRMS_STATUS_OK;
            while (done < steps && status == FBRMS_STATUS_OK) {
                unsigned long long chunk = steps - done < 1000 ? steps - done : 1000;
                status = fbrms_sim_step(sim, chunk);
                done += chunk;
            }
            failures += report(status, "fbrms_sim_step");
        }
        if (!report(fbrms_sim_metrics(sim, &m), "fbrms_sim_metrics")) {
            printf("%-7s %10.4f %10.4f %12.3f %12.4f ", names[law], m.rms_error * 1e3, m.max_error * 1e3,
                   m.peak_base_translation * 1e3, m.peak_base_rotation * 1e3);
            if (m.checkpoint_reached[0]) {
                printf("%12.5f ", m.checkpoint_energy[0]);
            } else {
                printf("%12s ", "-");
            }
            printf("%12.5f %12.4f\n", m.final_base_energy, m.base_energy_integral);
        }
        fbrms_sim_free(sim);
    }
    fbrms_model_free(model);
    return failures == 0 ? 0 : 1;
}
