/* A minimal FMI 2.0 co-simulation host in C (no Python in the host itself).
 *
 * usage: host <libpython.so | none> <unzipped FMU dir> <model identifier> <steps>
 *
 * pythonfmu's binary leaves the Python C API symbols undefined, so a host
 * that is not Python must load libpython with RTLD_GLOBAL first (or the
 * process must be started with LD_PRELOAD=libpython3.11.so). A native FMU
 * (AttitudeEstimatorNative) needs nothing of the kind: pass "none".
 * The estimator gets a level, north-facing vehicle with a constant yaw rate.
 * The value references come from the environment: FMU_INPUTS (gyro_x .. mag_z,
 * 9 of them), FMU_REALS (the Real outputs to print, at most 32) and
 * FMU_STATUS. After initialization and after every doStep the program prints
 * one line: the Real outputs with %.17g (they read back to the same double),
 * then status; line k is the output at time k * h.
 *
 * The program ends with _exit(): pythonfmu 0.7.0's library destructor
 * (finalizePythonInterpreter) reads an object that the C++ exit handlers have
 * already freed (valgrind: "Invalid read ... in finalizePythonInterpreter"),
 * which aborts a normal exit() now and then with "free(): corrupted unsorted
 * chunks" (exit status 134), depending on the heap layout. All FMI calls are
 * complete by then; skipping the exit handlers avoids the crash.
 */
#define _DEFAULT_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>
#include <unistd.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef int fmi2Status;
typedef void (*logger_t)(void *, const char *, fmi2Status, const char *, const char *, ...);
typedef struct {
    logger_t logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static void logger(void *env, const char *instance, fmi2Status status, const char *category,
                   const char *message, ...) {
    va_list args;
    (void)env;
    va_start(args, message);
    fprintf(stderr, "[%d] %s %s: ", status, instance, category);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(3);
    }
    return f;
}

#define CHECK(call)                                               \
    do {                                                          \
        fmi2Status s_ = (call);                                   \
        if (s_ != 0) {                                            \
            fprintf(stderr, "%s returned %d\n", #call, s_);       \
            return 4;                                             \
        }                                                         \
    } while (0)

typedef fmi2Status (*get_real_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*get_integer_t)(fmi2Component, const fmi2ValueReference *, size_t,
                                    fmi2Integer *);

/* One line: the Real outputs (%.17g: every double reads back exactly), then the status. */
static fmi2Status print_outputs(fmi2Component c, get_real_t get_real, get_integer_t get_integer,
                                const fmi2ValueReference *out, size_t n_out,
                                fmi2ValueReference status_vr) {
    fmi2Real values[32];
    fmi2Integer status;
    fmi2Status s = get_real(c, out, n_out, values);
    if (s == 0) s = get_integer(c, &status_vr, 1, &status);
    if (s != 0) return s;
    for (size_t i = 0; i < n_out; ++i) printf("%.17g ", values[i]);
    printf("%d\n", status);
    return 0;
}

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: host libpython fmu_dir model steps\n");
        return 2;
    }
    if (strcmp(argv[1], "none") != 0 && !dlopen(argv[1], RTLD_NOW | RTLD_GLOBAL)) {
        fprintf(stderr, "cannot load %s: %s\n", argv[1], dlerror());
        return 2;
    }
    char path[4096], uri[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[2], argv[3]);
    snprintf(uri, sizeof uri, "file://%s/resources", argv[2]);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
        return 2;
    }
    fmi2Component (*instantiate)(const char *, int, const char *, const char *,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean) =
        symbol(lib, "fmi2Instantiate");
    fmi2Status (*setup)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real) =
        symbol(lib, "fmi2SetupExperiment");
    fmi2Status (*enter)(fmi2Component) = symbol(lib, "fmi2EnterInitializationMode");
    fmi2Status (*exit_)(fmi2Component) = symbol(lib, "fmi2ExitInitializationMode");
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *) =
        symbol(lib, "fmi2SetReal");
    get_real_t get_real = symbol(lib, "fmi2GetReal");
    get_integer_t get_integer = symbol(lib, "fmi2GetInteger");
    fmi2Status (*do_step)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) =
        symbol(lib, "fmi2DoStep");
    fmi2Status (*terminate)(fmi2Component) = symbol(lib, "fmi2Terminate");
    void (*free_instance)(fmi2Component) = symbol(lib, "fmi2FreeInstance");

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("c_host", 1, getenv("FMU_GUID"), uri, &callbacks, 0, 1);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 4;
    }
    fmi2ValueReference in[9], out[32], status_vr;
    char *refs = getenv("FMU_INPUTS"), *end;
    for (int i = 0; i < 9; ++i) in[i] = (fmi2ValueReference)strtoul(refs, &refs, 10);
    size_t n_out = 0;
    refs = getenv("FMU_REALS");
    for (unsigned long r = strtoul(refs, &end, 10); end != refs && n_out < 32;
         refs = end, r = strtoul(refs, &end, 10))
        out[n_out++] = (fmi2ValueReference)r;
    status_vr = (fmi2ValueReference)strtoul(getenv("FMU_STATUS"), NULL, 10);

    const fmi2Real h = 0.01, rate = 0.1;
    fmi2Real u[9] = {0, 0, rate, 0, 0, 9.81, 0, 20, -45};
    CHECK(setup(c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(enter(c));
    CHECK(set_real(c, in, 9, u));
    CHECK(exit_(c));
    CHECK(print_outputs(c, get_real, get_integer, out, n_out, status_vr));
    int steps = atoi(argv[4]);
    for (int k = 0; k < steps; ++k) {
        double psi = rate * k * h; /* body axes of a level vehicle yawed by psi */
        u[6] = 20 * sin(psi);
        u[7] = 20 * cos(psi);
        CHECK(set_real(c, in, 9, u));
        CHECK(do_step(c, k * h, h, 1));
        CHECK(print_outputs(c, get_real, get_integer, out, n_out, status_vr));
    }
    CHECK(terminate(c));
    free_instance(c);
    fflush(stdout);
    _exit(0);
}
