/*
 * A program as it was written and built against the header of main before COUPLED grew
 * FbrmsGains by five weights (tests/abi/old_header/fbrms.h, from commit c648b45), run
 * against today's library: tests/abi/run.sh builds it with -I tests/abi/old_header.
 *
 * It must either run correctly or be refused cleanly at the call that takes an old struct:
 * an error status and message, and no byte of its memory read or written past its struct.
 * Each struct it hands over is the first member of a block whose tail is a canary, and the
 * structs' own bytes are a pattern, so a write past the struct or into a refused struct is
 * seen; the same calls are repeated on heap blocks of exactly the old struct's size, which
 * valgrind (run.sh runs this under it) reports on any access past them.
 *
 * Prints one line per check and exits 0 when all hold. With --expect-overrun (the library
 * of main before the ABI policy) it exits 0 when it saw the library write past the struct,
 * to show that the checks can fail.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fbrms.h"

#if defined(FBRMS_ABI_VERSION) || defined(FBRMS_SIZED)
#error "old_program.c must be built against the old header (-I tests/abi/old_header)"
#endif

enum { CANARY_BYTES = 256 };
static const unsigned char CANARY = 0xA5;
static const unsigned char PATTERN = 0x5A; /* what an uninitialized stack might hold */

static int failures = 0;

static void check(int ok, const char *what) {
    printf("%s: %s\n", ok ? "ok  " : "FAIL", what);
    if (!ok) {
        failures++;
    }
}

static int all_bytes(const void *p, size_t n, unsigned char value) {
    const unsigned char *b = (const unsigned char *)p;
    for (size_t i = 0; i < n; i++) {
        if (b[i] != value) {
            return 0;
        }
    }
    return 1;
}

/* A refusal is clean: not OK, a message, and a name the library knows for the code. */
static int refused_cleanly(FbrmsStatus status) {
    const char *message = fbrms_last_error_message();
    const char *name = fbrms_status_name((int32_t)status);
    printf("      status %d (%s): %s\n", (int)status, name, message);
    return status != FBRMS_STATUS_OK && strstr(message, "struct_size") != NULL &&
           strcmp(name, "FBRMS_STATUS_ABI_MISMATCH") == 0;
}

struct guarded_gains {
    FbrmsGains gains;
    unsigned char canary[CANARY_BYTES];
};

int main(int argc, char **argv) {
    int expect_overrun = argc > 1 && strcmp(argv[1], "--expect-overrun") == 0;
    printf("old header: sizeof(FbrmsGains) = %zu, library %s\n", sizeof(FbrmsGains), fbrms_version());

    /* Opaque handles and plain arrays did not change: these run correctly. */
    FbrmsModel *model = NULL;
    check(fbrms_model_new_default(&model) == FBRMS_STATUS_OK && model != NULL, "fbrms_model_new_default runs");
    size_t n_b = 0, n_m = 0, n_t = 0;
    check(fbrms_model_dims(model, &n_b, &n_m, &n_t) == FBRMS_STATUS_OK && n_b == 3 && n_m == 3 && n_t == 2,
          "fbrms_model_dims gives the planar sizes (3, 3, 2)");
    double q[6] = {0.01, -0.02, 0.03, -0.344, 0.785, -1.049};
    double h[36 + CANARY_BYTES / sizeof(double)];
    memset(h, CANARY, sizeof h);
    int symmetric = fbrms_model_mass_matrix(model, q, h) == FBRMS_STATUS_OK;
    for (int i = 0; i < 6 && symmetric; i++) {
        symmetric = h[i * 6 + i] > 0.0;
        for (int j = 0; j < 6; j++) {
            symmetric = symmetric && h[i * 6 + j] == h[j * 6 + i];
        }
    }
    check(symmetric && all_bytes(h + 36, sizeof h - 36 * sizeof(double), CANARY),
          "fbrms_model_mass_matrix: 6x6, symmetric, positive diagonal, nothing written past it");

    /* fbrms_gains_default on an old FbrmsGains (its bytes a pattern, as on a fresh stack). */
    struct guarded_gains block;
    memset(&block.gains, PATTERN, sizeof block.gains);
    memset(block.canary, CANARY, sizeof block.canary);
    FbrmsStatus status = fbrms_gains_default(&block.gains);
    int overran = !all_bytes(block.canary, sizeof block.canary, CANARY);
    if (expect_overrun) {
        printf("%s: the library before the ABI policy %s past the old FbrmsGains (status %d)\n",
               overran ? "ok  " : "FAIL", overran ? "wrote" : "did not write", (int)status);
        fbrms_model_free(model);
        return overran ? 0 : 1;
    }
    check(refused_cleanly(status), "fbrms_gains_default refuses the old FbrmsGains (patterned)");
    check(all_bytes(&block.gains, sizeof block.gains, PATTERN) && !overran,
          "... and writes neither into it nor past it");

    /* The same, zero-initialized (`FbrmsGains gains = {0};`). */
    memset(&block, 0, sizeof block);
    memset(block.canary, CANARY, sizeof block.canary);
    status = fbrms_gains_default(&block.gains);
    check(refused_cleanly(status), "fbrms_gains_default refuses the old FbrmsGains (zeroed)");
    check(all_bytes(&block.gains, sizeof block.gains, 0) && all_bytes(block.canary, sizeof block.canary, CANARY),
          "... and writes neither into it nor past it");

    /* Gains filled by hand as the old README did, given to the constructors. */
    FbrmsGains hand = {200.0, 14.14, {195.0, 130.0, 104.0, 0.0, 0.0, 0.0}, 3, {1500.0, 1000.0, 500.0}, 1e-3};
    FbrmsSim *sim = (FbrmsSim *)&hand; /* not NULL: the library must set it to NULL */
    status = fbrms_sim_new(model, FBRMS_LAW_LQR, &hand, 1e-3, &sim);
    check(refused_cleanly(status) && sim == NULL, "fbrms_sim_new refuses the old gains, sim set to NULL");
    sim = (FbrmsSim *)&hand;
    double angles[3] = {-0.344, 0.785, -1.049};
    status = fbrms_sim_new_with_angles(model, FBRMS_LAW_BEDP, &hand, 1e-3, angles, &sim);
    check(refused_cleanly(status) && sim == NULL, "fbrms_sim_new_with_angles refuses the old gains");
    FbrmsController *controller = (FbrmsController *)&hand;
    status = fbrms_controller_new(model, FBRMS_LAW_MBDF, &hand, &controller);
    check(refused_cleanly(status) && controller == NULL, "fbrms_controller_new refuses the old gains");

    /* Heap blocks of exactly the old size: valgrind reports any access past them. */
    FbrmsGains *heap = malloc(sizeof *heap);
    if (heap == NULL) {
        return 2;
    }
    memset(heap, PATTERN, sizeof *heap);
    check(refused_cleanly(fbrms_gains_default(heap)) && all_bytes(heap, sizeof *heap, PATTERN),
          "fbrms_gains_default on a heap FbrmsGains of the old size: refused, untouched");
    *heap = hand;
    sim = NULL;
    check(refused_cleanly(fbrms_sim_new(model, FBRMS_LAW_NONE, heap, 1e-3, &sim)) && sim == NULL,
          "fbrms_sim_new on a heap FbrmsGains of the old size: refused");
    free(heap);

    fbrms_model_free(model);
    printf("%s\n", failures == 0 ? "old program: every check holds" : "old program: FAILED");
    return failures == 0 ? 0 : 1;
}
