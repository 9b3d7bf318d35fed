/*
 * A small library with fbrms's kind of ABI (a caller-sized struct, a status enum, an opaque
 * handle) that tests/abi/run.sh builds in several variants to show what tests/abi/check.sh
 * decides: the variant GROWN appends a field to FixtureGains (as COUPLED appended five to
 * FbrmsGains), REMOVED drops a function, ADDED adds one and a status code; the SONAME
 * (libfixture.so.N) is given on the command line.
 */
#include <stddef.h>

typedef enum {
    FIXTURE_STATUS_OK = 0,
    FIXTURE_STATUS_ABI_MISMATCH = 1,
#ifdef ADDED
    FIXTURE_STATUS_NEW = 2,
#endif
} FixtureStatus;

typedef struct {
    size_t struct_size;
    double kp;
    double kd;
#ifdef GROWN
    double coupled_weight;
#endif
} FixtureGains;

typedef struct FixtureModel FixtureModel;
struct FixtureModel {
    double mass;
};

static FixtureModel the_model = {1.0};

FixtureStatus fixture_gains_default(FixtureGains *gains) {
    if (gains->struct_size != sizeof *gains) {
        return FIXTURE_STATUS_ABI_MISMATCH;
    }
    gains->kp = 200.0;
    gains->kd = 14.14;
    return FIXTURE_STATUS_OK;
}

FixtureModel *fixture_model(void) { return &the_model; }

#ifndef REMOVED
double fixture_model_mass(const FixtureModel *model) { return model->mass; }
#endif

#ifdef ADDED
double fixture_model_weight(const FixtureModel *model) { return 9.81 * model->mass; }
#endif
