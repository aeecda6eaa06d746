/* A minimal FMI 2.0 co-simulation host in C (no Python in the host itself).
 *
 * usage: host <libpython.so> <unzipped FMU dir> <model identifier> <steps>
 *
 * pythonfmu's binary leaves the Python C API symbols undefined, so a host
 * that is not Python must load libpython with RTLD_GLOBAL first (or the
 * process must be started with LD_PRELOAD=libpython3.11.so).
 * The estimator gets a level, north-facing vehicle with a constant yaw rate;
 * after the steps the program prints "psi=<value> status=<value>".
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

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: host libpython fmu_dir model steps\n");
        return 2;
    }
    if (!dlopen(argv[1], RTLD_NOW | RTLD_GLOBAL)) {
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
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *) =
        symbol(lib, "fmi2GetReal");
    fmi2Status (*get_integer)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Integer *) =
        symbol(lib, "fmi2GetInteger");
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
    /* Value references come from the environment: "gyro_x..mag_z psi status" in order. */
    fmi2ValueReference in[9], psi_vr, status_vr;
    char *refs = getenv("FMU_REFS");
    for (int i = 0; i < 9; ++i) in[i] = (fmi2ValueReference)strtoul(refs, &refs, 10);
    psi_vr = (fmi2ValueReference)strtoul(refs, &refs, 10);
    status_vr = (fmi2ValueReference)strtoul(refs, &refs, 10);

    const fmi2Real h = 0.01, rate = 0.1;
    fmi2Real u[9] = {0, 0, rate, 0, 0, 9.81, 0, 20, -45};
    CHECK(setup(c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(enter(c));
    CHECK(set_real(c, in, 9, u));
    CHECK(exit_(c));
    int steps = atoi(argv[4]);
    for (int k = 0; k < steps; ++k) {
        double psi = rate * k * h; /* body axes of a level vehicle yawed by psi */
        u[6] = 20 * sin(psi);
        u[7] = 20 * cos(psi);
        CHECK(set_real(c, in, 9, u));
        CHECK(do_step(c, k * h, h, 1));
    }
    fmi2Real psi;
    fmi2Integer status;
    CHECK(get_real(c, &psi_vr, 1, &psi));
    CHECK(get_integer(c, &status_vr, 1, &status));
    printf("psi=%.9f status=%d\n", psi, status);
    CHECK(terminate(c));
    free_instance(c);
    fflush(stdout);
    _exit(0);
}
