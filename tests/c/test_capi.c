/* The C ABI from strict C99: the header compiles under -std=c99 -pedantic -Werror, and the
 * calls behave (sizes, layout, errors, create/free cycles). Prints "N passed, N failed". */

#include <fbrms.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

/* M_PI is not C99. */
#define PI 3.14159265358979323846
#define DEG (PI / 180.0)

static int passed = 0;
static int failed = 0;

#define CHECK(cond)                                                  \
    do {                                                             \
        if (cond) {                                                  \
            passed++;                                                \
        } else {                                                     \
            failed++;                                                \
            printf("FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond);   \
        }                                                            \
    } while (0)

#define CHECK_OK(call)                                                                              \
    do {                                                                                            \
        FbrmsStatus st_ = (call);                                                                   \
        CHECK(st_ == FBRMS_STATUS_OK);                                                              \
        if (st_ != FBRMS_STATUS_OK) printf("  %s: %s\n", fbrms_status_name(st_), fbrms_last_error_message()); \
    } while (0)

static void test_model(void) {
    FbrmsModel *model = NULL;
    size_t nb = 0, nm = 0, nt = 0, r, c;
    double q[6] = {0.0, 0.0, 0.0, -19.71 * DEG, 45.0 * DEG, -60.08 * DEG};
    double qd[6] = {0.01, -0.02, 0.003, 0.1, -0.2, 0.3};
    double h[36], cvec[6], j[12], x[2], a[2], qdd[6], e = -1.0;
    double tau[3] = {10.0, -5.0, 2.0};

    CHECK_OK(fbrms_model_new_default(&model));
    CHECK_OK(fbrms_model_dims(model, &nb, &nm, &nt));
    CHECK(nb == 3 && nm == 3 && nt == 2);
    CHECK_OK(fbrms_model_mass_matrix(model, q, h));
    for (r = 0; r < 6; ++r) {
        CHECK(h[r * 6 + r] > 0.0);
        for (c = 0; c < 6; ++c) CHECK(h[c * 6 + r] == h[r * 6 + c]);
    }
    /* H_b(0,0) is the whole system's mass. */
    CHECK(fabs(h[0] - (490.35 + 55.67 + 91.93 + 456.53)) < 1e-9);
    CHECK_OK(fbrms_model_end_effector(model, q, x));
    CHECK(fabs(x[0] - 5.5527) < 1e-3 && fabs(x[1] + 0.3048) < 1e-3);
    CHECK_OK(fbrms_model_jacobian(model, q, j));
    /* Column 0 is d(tip)/d(x_b) = (1, 0): the whole arm translates with the base. */
    CHECK(j[0] == 1.0 && j[1] == 0.0 && j[2] == 0.0 && j[3] == 1.0);
    CHECK_OK(fbrms_model_bias_forces(model, q, qd, cvec));
    CHECK_OK(fbrms_model_jacobian_dot_qd(model, q, qd, a));
    CHECK_OK(fbrms_model_forward_dynamics(model, q, qd, tau, NULL, qdd));
    /* H qdd + c = [-K q_b; tau] with q_b = 0: check the arm rows. */
    for (r = 3; r < 6; ++r) {
        double lhs = cvec[r];
        for (c = 0; c < 6; ++c) lhs += h[c * 6 + r] * qdd[c];
        CHECK(fabs(lhs - tau[r - 3]) < 1e-9 * (1.0 + fabs(tau[r - 3])));
    }
    CHECK_OK(fbrms_model_base_energy(model, q, qd, &e));
    CHECK(e > 0.0);
    fbrms_model_free(model);
}

static void test_errors(void) {
    FbrmsModel *model = NULL, *bad = NULL;
    FbrmsController *ctrl = NULL;
    FbrmsGains gains = FBRMS_SIZED(FbrmsGains);
    double q[6] = {0};
    double h[36];

    CHECK_OK(fbrms_model_new_default(&model));
    CHECK(fbrms_model_mass_matrix(model, NULL, h) == FBRMS_STATUS_NULL_POINTER);
    CHECK(strstr(fbrms_last_error_message(), "null pointer") != NULL);
    q[1] = NAN;
    CHECK(fbrms_model_mass_matrix(model, q, h) == FBRMS_STATUS_NON_FINITE);
    CHECK(strstr(fbrms_last_error_message(), "NaN") != NULL);
    CHECK_OK(fbrms_gains_default(&gains));
    CHECK(gains.joint_damping_count == 3 && gains.kp == 200.0);
    CHECK(fbrms_controller_new(model, 42, &gains, &ctrl) == FBRMS_STATUS_BAD_LAW);
    CHECK(ctrl == NULL);
    CHECK(fbrms_model_new_from_json("not json", &bad) == FBRMS_STATUS_JSON);
    CHECK(bad == NULL);
    CHECK(strstr(fbrms_last_error_message(), "JSON") != NULL);
    CHECK(strcmp(fbrms_version(), FBRMS_VERSION_STRING) == 0);
    CHECK(FBRMS_VERSION_MAJOR == 0 && FBRMS_MAX_ARM_LINKS == 6);
    /* The ABI: the loaded library's version is the header's; a struct of another size (a
     * program built against another header) is refused with nothing written. */
    CHECK(fbrms_abi_version() == FBRMS_ABI_VERSION);
    CHECK(gains.struct_size == sizeof gains);
    gains.struct_size = sizeof gains - sizeof(double);
    gains.kp = -1.0;
    CHECK(fbrms_gains_default(&gains) == FBRMS_STATUS_ABI_MISMATCH);
    CHECK(gains.kp == -1.0 && gains.struct_size == sizeof gains - sizeof(double));
    CHECK(strstr(fbrms_last_error_message(), "gains.struct_size") != NULL);
    CHECK(fbrms_controller_new(model, FBRMS_LAW_NONE, &gains, &ctrl) == FBRMS_STATUS_ABI_MISMATCH && ctrl == NULL);
    fbrms_model_free(model);
}

static void test_control_and_sim(void) {
    FbrmsModel *model = NULL;
    FbrmsController *ctrl = NULL;
    FbrmsSim *sim = NULL;
    FbrmsGains gains = FBRMS_SIZED(FbrmsGains);
    FbrmsDiagnostics diag = FBRMS_SIZED(FbrmsDiagnostics);
    FbrmsMetrics metrics = FBRMS_SIZED(FbrmsMetrics);
    double q[6] = {0.0, 0.0, 0.0, -19.71 * DEG, 45.0 * DEG, -60.08 * DEG}, qd[6] = {0}, x[2], zero[2] = {0.0, 0.0};
    double tau[3], t = 0.0, sq[6], sqd[6];
    int law;

    CHECK_OK(fbrms_model_new_default(&model));
    CHECK_OK(fbrms_gains_default(&gains));
    CHECK_OK(fbrms_model_end_effector(model, q, x));
    for (law = FBRMS_LAW_NONE; law <= FBRMS_LAW_COUPLED; ++law) {
        CHECK_OK(fbrms_controller_new(model, law, &gains, &ctrl));
        CHECK(fbrms_controller_diagnostics(ctrl, &diag) == FBRMS_STATUS_NOT_READY);
        CHECK_OK(fbrms_controller_torque(ctrl, q, qd, x, zero, zero, tau));
        CHECK_OK(fbrms_controller_diagnostics(ctrl, &diag));
        CHECK(diag.n_m == 3 && diag.health > 0.0);
        /* At rest on the reference the tracking term vanishes; NONE leaves xi at zero. */
        if (law == FBRMS_LAW_NONE) CHECK(diag.xi[0] == 0.0 && diag.xi[1] == 0.0 && diag.xi[2] == 0.0);
        fbrms_controller_free(ctrl);
        ctrl = NULL;
    }
    CHECK_OK(fbrms_sim_new(model, FBRMS_LAW_LQR, &gains, 1e-3, &sim));
    fbrms_model_free(model);
    CHECK_OK(fbrms_sim_step(sim, 500));
    CHECK_OK(fbrms_sim_time(sim, &t));
    CHECK(t == 0.5);
    CHECK_OK(fbrms_sim_state(sim, sq, sqd));
    CHECK(sq[3] != q[3]);
    CHECK_OK(fbrms_sim_metrics(sim, &metrics));
    CHECK(metrics.samples == 501 && metrics.rms_error > 0.0 && metrics.rms_error < 1e-3);
    CHECK(metrics.checkpoint_count == 2 && metrics.checkpoint_reached[0] == 0);
    fbrms_sim_free(sim);
}

static void test_cycles(void) {
    int i;
    FbrmsGains gains = FBRMS_SIZED(FbrmsGains);
    fbrms_gains_default(&gains);
    for (i = 0; i < 10000; ++i) {
        FbrmsModel *model = NULL;
        FbrmsController *ctrl = NULL;
        if (fbrms_model_new_default(&model) != FBRMS_STATUS_OK ||
            fbrms_controller_new(model, i % 4, &gains, &ctrl) != FBRMS_STATUS_OK) {
            CHECK(0);
        }
        fbrms_controller_free(ctrl);
        fbrms_model_free(model);
    }
    CHECK(i == 10000);
}

int main(void) {
    test_model();
    test_errors();
    test_control_and_sim();
    test_cycles();
    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
