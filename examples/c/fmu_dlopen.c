/* Embeds the FBRMS FMU the way a C system tool does: reads modelDescription.xml for the GUID,
 * the model identifier and the value references it needs (by variable name), dlopens the
 * platform binary and drives it through the fmi2 functions (co-simulation). It links
 * neither libfbrms nor FMI headers: the few FMI 2.0 types it needs are declared here.
 *
 *   fbrms fmu --out out/fmu && mkdir -p out/fmu/x && (cd out/fmu/x && unzip -o ../FBRMS.fmu)
 *   cc -std=c99 -D_POSIX_C_SOURCE=200809L fmu_dlopen.c -ldl -o fmu_dlopen
 *   ./fmu_dlopen out/fmu/x [SECONDS]
 *
 * Runs the LQR law over the figure-eight and exits non-zero if anything fails or the
 * tracking error leaves the millimetre range. */

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h). */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef const char *(*GetVersion)(void);
typedef fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*ComponentCall)(fmi2Component);
typedef fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Integer *);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef void (*FreeInstance)(fmi2Component);

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s %d %s] ", instance ? instance : "?", (int)status, category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    char *text;
    long size;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return NULL;
    }
    text = malloc((size_t)size + 1);
    if (text && fread(text, 1, (size_t)size, f) != (size_t)size) {
        free(text);
        text = NULL;
    }
    if (text) text[size] = '\0';
    fclose(f);
    return text;
}

/* Copies the value of attribute `name` found at or after `from` (within its element) into `out`. */
static int attribute(const char *from, const char *name, char *out, size_t size) {
    char key[64];
    const char *start, *end, *element_end = strchr(from, '>');
    size_t len;
    snprintf(key, sizeof key, " %s=\"", name);
    start = strstr(from, key);
    if (!start || (element_end && start > element_end)) return 0;
    start += strlen(key);
    end = strchr(start, '"');
    if (!end) return 0;
    len = (size_t)(end - start);
    if (len + 1 > size) return 0;
    memcpy(out, start, len);
    out[len] = '\0';
    return 1;
}

/* The value reference of the ScalarVariable called `name`. */
static int value_reference(const char *xml, const char *name, fmi2ValueReference *vr) {
    char key[128], value[32];
    const char *at;
    snprintf(key, sizeof key, "<ScalarVariable name=\"%s\"", name);
    at = strstr(xml, key);
    if (!at || !attribute(at, "valueReference", value, sizeof value)) {
        fprintf(stderr, "variable %s not found in modelDescription.xml\n", name);
        return 0;
    }
    *vr = (fmi2ValueReference)strtoul(value, NULL, 10);
    return 1;
}

/* ISO C has no conversion from void * to a function pointer; POSIX's dlsym idiom writes the
 * function pointer's bytes instead. */
#define LOAD(fn, name) (*(void **)(&(fn)) = symbol(lib, (name)))

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) fprintf(stderr, "missing symbol %s\n", name);
    return f;
}

int main(int argc, char **argv) {
    char path[4096], guid[128], identifier[128], resources[4200];
    const char *outputs[] = {"x_E", "y_E", "tracking_error", "base_energy", "base_energy_integral", "q_b[1]", "q_b[2]", "q_b[3]"};
    enum { N_OUT = sizeof outputs / sizeof outputs[0] };
    fmi2ValueReference vr_out[N_OUT], vr_law;
    fmi2Real values[N_OUT], max_error = 0.0;
    const fmi2Integer lqr = 3;
    const double seconds = argc > 2 ? atof(argv[2]) : 10.0, h = 1e-3;
    long steps, k;
    char *xml;
    void *lib;
    int i, ok = 1;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c;

    if (argc < 2 || !(seconds > 0.0)) {
        fprintf(stderr, "usage: %s UNPACKED_FMU_DIR [SECONDS]\n", argv[0]);
        return 2;
    }
    snprintf(path, sizeof path, "%s/modelDescription.xml", argv[1]);
    xml = read_file(path);
    if (!xml) {
        fprintf(stderr, "cannot read %s\n", path);
        return 1;
    }
    if (!attribute(strstr(xml, "<fmiModelDescription"), "guid", guid, sizeof guid) ||
        !strstr(xml, "<CoSimulation") || !attribute(strstr(xml, "<CoSimulation"), "modelIdentifier", identifier, sizeof identifier)) {
        fprintf(stderr, "modelDescription.xml lacks a GUID or a CoSimulation model identifier\n");
        free(xml);
        return 1;
    }
    ok = value_reference(xml, "controller", &vr_law);
    for (i = 0; i < N_OUT; ++i) ok = ok && value_reference(xml, outputs[i], &vr_out[i]);
    free(xml);
    if (!ok) return 1;

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], identifier);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    {
        GetVersion get_version;
        Instantiate instantiate;
        SetupExperiment setup;
        ComponentCall enter_init;
        ComponentCall exit_init;
        ComponentCall terminate;
        SetInteger set_integer;
        GetReal get_real;
        DoStep do_step;
        FreeInstance free_instance;
        LOAD(get_version, "fmi2GetVersion");
        LOAD(instantiate, "fmi2Instantiate");
        LOAD(setup, "fmi2SetupExperiment");
        LOAD(enter_init, "fmi2EnterInitializationMode");
        LOAD(exit_init, "fmi2ExitInitializationMode");
        LOAD(terminate, "fmi2Terminate");
        LOAD(set_integer, "fmi2SetInteger");
        LOAD(get_real, "fmi2GetReal");
        LOAD(do_step, "fmi2DoStep");
        LOAD(free_instance, "fmi2FreeInstance");
        if (!get_version || !instantiate || !setup || !enter_init || !exit_init || !terminate || !set_integer || !get_real ||
            !do_step || !free_instance) {
            dlclose(lib);
            return 1;
        }
        printf("%s: FMI %s, model %s, GUID %s\n", path, get_version(), identifier, guid);
        snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
        c = instantiate("fbrms", fmi2CoSimulation, guid, resources, &callbacks, 0, 0);
        if (!c) {
            fprintf(stderr, "fmi2Instantiate failed\n");
            dlclose(lib);
            return 1;
        }
        ok = set_integer(c, &vr_law, 1, &lqr) == fmi2OK && setup(c, 0, 0.0, 0.0, 1, seconds) == fmi2OK &&
             enter_init(c) == fmi2OK && exit_init(c) == fmi2OK;
        steps = (long)(seconds / h + 0.5);
        /* Communication points k h, never accumulated. */
        for (k = 0; ok && k < steps; ++k) {
            ok = do_step(c, (double)k * h, h, 1) == fmi2OK && get_real(c, vr_out, N_OUT, values) == fmi2OK;
            if (ok && values[2] > max_error) max_error = values[2];
        }
        if (ok) {
            printf("LQR after %.1f s: tip (%.4f, %.4f) m, max tracking error %.4f mm, E_b %.5f J, int E_b %.4f J s\n", seconds,
                   values[0], values[1], max_error * 1e3, values[3], values[4]);
            printf("base deflection (%.3e m, %.3e m, %.3e rad)\n", values[5], values[6], values[7]);
        } else {
            fprintf(stderr, "the FMU refused a call at step %ld\n", k);
        }
        ok = terminate(c) == fmi2OK && ok;
        free_instance(c);
    }
    dlclose(lib);
    if (ok && !(max_error > 0.0 && max_error < 2e-3)) {
        fprintf(stderr, "tracking error %.3e m is out of the expected range\n", max_error);
        ok = 0;
    }
    return ok ? 0 : 1;
}
