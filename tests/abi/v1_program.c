/*
 * A program as it was written and built against the header of ABI 1 (the last before the
 * C library served spatial arms: tests/abi/v1_header/fbrms.h, main at 046b9b3), run against
 * today's library: tests/abi/run.sh builds it with -I tests/abi/v1_header.
 *
 * It follows ABI 1's documentation: FBRMS_SIZED structs, a start-up check of
 * fbrms_abi_version(). Reached through the unversioned libfbrms.so link (a program built
 * against libfbrms.so.1 is refused by the loader before it runs: the SONAME is
 * libfbrms.so.2), it must be refused cleanly at its first call with each sized struct: an
 * error status naming the size, and no byte written into or past the struct (canaries; the
 * same calls on heap blocks of exactly ABI 1's sizes run under valgrind).
 *
 * Prints one line per check and exits 0 when all hold.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fbrms.h"

#if !defined(FBRMS_ABI_VERSION) || FBRMS_ABI_VERSION != 1
#error "v1_program.c must be built against ABI 1's header (-I tests/abi/v1_header)"
#endif

enum { CANARY_BYTES = 256 };
static const unsigned char CANARY = 0xA5;
static const unsigned char PATTERN = 0x5A;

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

static int refused_cleanly(FbrmsStatus status) {
    const char *message = fbrms_last_error_message();
    printf("      status %d (%s): %s\n", (int)status, fbrms_status_name((int32_t)status), message);
    return status == FBRMS_STATUS_ABI_MISMATCH && strstr(message, "struct_size") != NULL;
}

/* A struct of ABI 1 followed by a canary, its own bytes a pattern after FBRMS_SIZED. */
#define GUARDED(T) struct { T value; unsigned char canary[CANARY_BYTES]; }
#define PREPARE(block, T)                                   \
    do {                                                    \
        memset(&(block).value, PATTERN, sizeof(T));         \
        (block).value.struct_size = sizeof(T);              \
        memset((block).canary, CANARY, CANARY_BYTES);       \
    } while (0)
#define UNTOUCHED(block, T)                                                        \
    (all_bytes((const unsigned char *)&(block).value + sizeof(size_t), sizeof(T) - sizeof(size_t), PATTERN) && \
     (block).value.struct_size == sizeof(T) && all_bytes((block).canary, CANARY_BYTES, CANARY))

int main(void) {
    printf("ABI 1 header: sizeof FbrmsGains %zu, FbrmsDiagnostics %zu, FbrmsMetrics %zu; library %s, ABI %u\n",
           sizeof(FbrmsGains), sizeof(FbrmsDiagnostics), sizeof(FbrmsMetrics), fbrms_version(), fbrms_abi_version());
    /* The start-up check ABI 1's header documents sees the mismatch. */
    check(fbrms_abi_version() != FBRMS_ABI_VERSION, "fbrms_abi_version() differs from the header's FBRMS_ABI_VERSION (1)");

    /* Opaque handles and plain arrays: these run. */
    FbrmsModel *model = NULL;
    check(fbrms_model_new_default(&model) == FBRMS_STATUS_OK && model != NULL, "fbrms_model_new_default runs");

    GUARDED(FbrmsGains) gains;
    PREPARE(gains, FbrmsGains);
    check(refused_cleanly(fbrms_gains_default(&gains.value)) && UNTOUCHED(gains, FbrmsGains),
          "fbrms_gains_default refuses ABI 1's FbrmsGains, nothing written into or past it");

    /* Gains filled by hand after FBRMS_SIZED, as ABI 1's README showed. */
    FbrmsGains hand = FBRMS_SIZED(FbrmsGains);
    hand.kp = 200.0;
    hand.kd = 14.14;
    hand.joint_damping[0] = 195.0;
    hand.joint_damping[1] = 130.0;
    hand.joint_damping[2] = 104.0;
    hand.joint_damping_count = 3;
    hand.energy_gain[0] = 1500.0;
    hand.energy_gain[1] = 1000.0;
    hand.energy_gain[2] = 500.0;
    hand.lqr_weight = 1e-3;
    FbrmsSim *sim = (FbrmsSim *)&hand; /* not NULL: the library must set it to NULL */
    check(refused_cleanly(fbrms_sim_new(model, FBRMS_LAW_LQR, &hand, 1e-3, &sim)) && sim == NULL,
          "fbrms_sim_new refuses ABI 1's gains, sim set to NULL");
    FbrmsController *controller = (FbrmsController *)&hand;
    check(refused_cleanly(fbrms_controller_new(model, FBRMS_LAW_BEDP, &hand, &controller)) && controller == NULL,
          "fbrms_controller_new refuses ABI 1's gains, controller set to NULL");

    /* Heap blocks of exactly ABI 1's sizes: valgrind reports any access past them. */
    FbrmsGains *heap_gains = malloc(sizeof *heap_gains);
    if (heap_gains == NULL) {
        return 2;
    }
    *heap_gains = hand;
    check(refused_cleanly(fbrms_gains_default(heap_gains)) && heap_gains->kp == 200.0,
          "fbrms_gains_default on a heap FbrmsGains of ABI 1's size: refused, untouched");
    sim = NULL;
    check(refused_cleanly(fbrms_sim_new(model, FBRMS_LAW_NONE, heap_gains, 1e-3, &sim)) && sim == NULL,
          "fbrms_sim_new on a heap FbrmsGains of ABI 1's size: refused");
    /* It cannot make a simulation or a controller, so it never reaches the functions that
     * fill FbrmsDiagnostics and FbrmsMetrics; their ABI 1 sizes differ from ABI 2's too
     * (tests/capi_struct_size.rs refuses every other size of them). */
    check(sizeof(FbrmsDiagnostics) != 400 && sizeof(FbrmsMetrics) != 232,
          "ABI 1's FbrmsDiagnostics and FbrmsMetrics differ in size from ABI 2's (400, 232 bytes)");
    free(heap_gains);

    fbrms_model_free(model);
    printf("%s\n", failures == 0 ? "ABI 1 program: every check holds" : "ABI 1 program: FAILED");
    return failures == 0 ? 0 : 1;
}
