/*
 * AttitudeEstimatorNative.fmu: the estimator's C core (estimator/csrc) behind
 * the FMI 2.0 co-simulation interface, with no Python anywhere.
 *
 * The variables are those of the generated ae_variables.h (fmu_src/c_header.py,
 * from estimator/variables.py): AE_VARIABLES gives each value reference's type,
 * causality, start and allowed values; AE_PARAMETERS the parameter ranges. The
 * behaviour is that of fmu_src/attitude_estimator.py (INTERFACE.md):
 *
 * - exitInitializationMode validates the parameters as estimator/params.py does
 *   (filter first, then every parameter in table order, then the horizontal
 *   component of mag_ref), fills EstEstimatorParams as
 *   EstimatorParamsRecord.of does, and initialises the estimator with the
 *   inputs set so far; a bad parameter returns fmi2Error with a message naming
 *   it and its range, and the instance stays in initialization mode (set a
 *   valid value and exit again, or reset);
 * - doStep(t, h) is est_estimator_step with the inputs set at t; the outputs
 *   after it describe t + h.
 *
 * One heap block per instance (the instance struct) plus the CDEnKF members
 * (ensemble_size x 6 doubles, allocated at instantiate for the start size and
 * grown, if a larger ensemble_size is set, in exitInitializationMode, never in
 * doStep). No globals: instances are independent.
 *
 * FMU states are snapshots of the instance (values, mode, the EstEstimator and
 * a copy of the members); serialized, they start with a magic, a layout version
 * and the sizes they were written with, all checked on deserialize.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#include "ae_guid.h"
#include "ae_variables.h"
#include "online.h"

#define AE_STATE_MAGIC 0x53454e41u /* "AENS" */
#define AE_STATE_LAYOUT 1u         /* bump when AeSnapshot or EstEstimator changes */
#define AE_N_OUTPUTS 14

typedef enum {
    AE_INSTANTIATED,
    AE_INITIALIZATION,
    AE_STEP,
    AE_TERMINATED
} AeMode;

/* What an FMU state holds (and the instance too). */
typedef struct {
    AeMode mode;
    int have_estimator;
    double values[AE_N_VARIABLES]; /* every variable by value reference; Integer/Boolean exact */
    EstEstimator estimator;        /* its X points at the instance's members */
} AeSnapshot;

typedef struct {
    fmi2CallbackFunctions callbacks;
    char *name;
    int logging_on;
    AeSnapshot s;
    double *members;  /* CDEnKF: capacity x 6 */
    int capacity;     /* members allocated */
} AeInstance;

typedef struct {
    uint32_t magic;
    AeSnapshot s;
    double *members; /* n_members x 6, or NULL */
    int n_members;
} AeState;

/* Serialized layout header. */
typedef struct {
    uint32_t magic, layout, est_state_version, n_variables;
    uint64_t snapshot_size;
    int64_t n_members;
} AeStateHeader;

static void ae_log(const AeInstance *c, fmi2Status status, const char *category,
                   const char *format, ...) {
    char message[1024];
    va_list args;
    if (c == NULL || c->callbacks.logger == NULL) return;
    if (!c->logging_on && status == fmi2OK) return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    c->callbacks.logger(c->callbacks.componentEnvironment, c->name, status, category, "%s",
                        message);
}

#define AE_ERROR(c, ...) (ae_log((c), fmi2Error, "logStatusError", __VA_ARGS__), fmi2Error)

static void ae_set_starts(AeInstance *c) {
    unsigned int vr;
    for (vr = 0; vr < AE_N_VARIABLES; ++vr) c->s.values[vr] = AE_VARIABLES[vr].start;
}

/* Enough members for n (outside doStep only). */
static int ae_reserve(AeInstance *c, int n) {
    double *grown;
    if (n <= c->capacity) return 1;
    grown = (double *)calloc((size_t)n * 6u, sizeof(double));
    if (grown == NULL) return 0;
    free(c->members);
    c->members = grown;
    c->capacity = n;
    if (c->s.have_estimator && c->s.estimator.X != NULL) c->s.estimator.X = grown;
    return 1;
}

#define V(name) (c->s.values[AE_VR_##name])

/* estimator/params.py's _validate on the FMU values: 1 if fine, else logs and 0. */
static int ae_validate(AeInstance *c) {
    unsigned int i;
    double mx, my, mz, norm;
    double code = V(FILTER);
    if (!(code == 1.0 || code == 2.0 || code == 3.0)) {
        ae_log(c, fmi2Error, "logStatusError", "filter must be 1, 2 or 3 (ekf, ukf, enkf), got %d",
               (int)code);
        return 0;
    }
    for (i = 0; i < AE_N_PARAMETERS; ++i) {
        const ae_parameter *p = &AE_PARAMETERS[i];
        const ae_variable *v = &AE_VARIABLES[p->vr];
        double value = c->s.values[p->vr];
        int ok = 1;
        if (v->type == 'B') continue;
        if (!isfinite(value)) ok = 0;
        else if (p->low_open ? !(value > p->low) : !(value >= p->low)) ok = 0;
        else if (p->high_open ? !(value < p->high) : !(value <= p->high)) ok = 0;
        if (!ok) {
            if (v->type == 'I')
                ae_log(c, fmi2Error, "logStatusError", "%s must be %s, got %.0f", p->name,
                       v->valid, value);
            else
                ae_log(c, fmi2Error, "logStatusError", "%s must be %s, got %.17g", p->name,
                       v->valid, value);
            return 0;
        }
    }
    mx = V(MAG_REF_X);
    my = V(MAG_REF_Y);
    mz = V(MAG_REF_Z);
    norm = sqrt(mx * mx + my * my + mz * mz);
    if (V(MAG_REF_FROM_DATA) == 0.0 && !(hypot(mx, my) > 1e-3 * norm)) {
        ae_log(c, fmi2Error, "logStatusError",
               "mag_ref must be a field with a horizontal component (heading is unobservable), "
               "got (%.17g, %.17g, %.17g)", mx, my, mz);
        return 0;
    }
    return 1;
}

/* EstimatorParamsRecord.of (and SupervisionParams.of) from the FMU values. */
static void ae_fill(const AeInstance *c, EstEstimatorParams *p) {
    EstSupervisionParams *s = &p->supervision;
    memset(p, 0, sizeof *p);
    p->filter = (int)V(FILTER);
    p->model.gyro_noise_density = V(GYRO_NOISE_DENSITY);
    p->model.gyro_bias_drift = V(GYRO_BIAS_DRIFT);
    p->max_substep = V(MAX_SUBSTEP);
    p->init_from_data = V(INIT_FROM_DATA) != 0.0;
    p->mag_ref_from_data = V(MAG_REF_FROM_DATA) != 0.0;
    p->attitude0[0] = V(PHI0);
    p->attitude0[1] = V(THETA0);
    p->attitude0[2] = V(PSI0);
    p->bias0[0] = V(BIAS0_X);
    p->bias0[1] = V(BIAS0_Y);
    p->bias0[2] = V(BIAS0_Z);
    p->std_att0 = V(STD_ATT0);
    p->std_bias0 = V(STD_BIAS0);
    p->ensemble_size = (int)V(ENSEMBLE_SIZE);
    p->seed = (uint64_t)V(SEED);
    p->ukf_alpha = V(UKF_ALPHA);
    p->ukf_beta = V(UKF_BETA);
    p->ukf_kappa = V(UKF_KAPPA);
    p->gyro_scale_error = V(GYRO_SCALE_ERROR);
    p->gyro_range = V(GYRO_RANGE);
    p->sensor_delay = V(SENSOR_DELAY);
    s->g = V(G);
    s->gate_timeout = V(GATE_TIMEOUT);
    s->acc_noise_std = V(ACC_NOISE_STD);
    s->acc_gate = V(ACC_GATE);
    s->acc_norm_tolerance = V(ACC_NORM_TOLERANCE);
    s->acc_adapt_time = V(ACC_ADAPT_TIME);
    s->acc_lowpass_time = V(ACC_LOWPASS_TIME);
    s->acc_correlation_time = V(ACC_CORRELATION_TIME);
    s->acc_motion_std = V(ACC_MOTION_STD);
    s->mag_ref[0] = V(MAG_REF_X);
    s->mag_ref[1] = V(MAG_REF_Y);
    s->mag_ref[2] = V(MAG_REF_Z);
    s->mag_noise_std = V(MAG_NOISE_STD);
    s->mag_gate = V(MAG_GATE);
    s->mag_norm_tolerance = V(MAG_NORM_TOLERANCE);
    s->mag_dip_tolerance = V(MAG_DIP_TOLERANCE);
    s->mag_heading_only = V(MAG_HEADING_ONLY) != 0.0;
    s->mag_field_error = V(MAG_FIELD_ERROR);
    s->mag_correlation_time = V(MAG_CORRELATION_TIME);
    s->mag_reject_time_max = V(MAG_REJECT_TIME_MAX);
    s->mag_new_field_time = V(MAG_NEW_FIELD_TIME);
    s->mag_new_field_rate = V(MAG_NEW_FIELD_RATE);
    s->rest_detection = V(REST_DETECTION) != 0.0;
    s->gyro_noise_density = V(GYRO_NOISE_DENSITY);
    s->rest_gyro_threshold = V(REST_GYRO_THRESHOLD);
    s->rest_acc_threshold = V(REST_ACC_THRESHOLD);
    s->rest_time = V(REST_TIME);
    s->rest_rate_std = V(REST_RATE_STD);
}

static void ae_publish(AeInstance *c) {
    double out[AE_N_OUTPUTS];
    int i;
    est_estimator_output_values(&c->s.estimator, out);
    for (i = 0; i < AE_N_OUTPUTS; ++i) c->s.values[AE_VR_PHI + (unsigned int)i] = out[i];
}

static const char *ae_code_text(int code) {
    switch (code) {
    case EST_BAD_ARGUMENT:
        return "bad argument (a step size that is not finite and > 0, or more than 1e6 "
               "substeps of max_substep)";
    case EST_NOT_POSITIVE_DEFINITE:
        return "a covariance that is not positive definite";
    default:
        return "error";
    }
}

/* ---- FMI 2.0 ---- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn,
                               size_t nCategories, const fmi2String categories[]) {
    AeInstance *c = (AeInstance *)component;
    (void)nCategories;
    (void)categories;
    if (c == NULL) return fmi2Error;
    c->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    AeInstance *c;
    size_t length;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || instanceName == NULL) return NULL;
    if (fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "AttitudeEstimatorNative is co-simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, AE_GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "wrong GUID %s, expected %s",
                              fmuGUID ? fmuGUID : "(null)", AE_GUID);
        return NULL;
    }
    c = (AeInstance *)calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    length = strlen(instanceName);
    c->name = (char *)malloc(length + 1);
    if (c->name == NULL) {
        free(c);
        return NULL;
    }
    memcpy(c->name, instanceName, length + 1);
    c->callbacks = *functions;
    c->logging_on = loggingOn != fmi2False;
    c->s.mode = AE_INSTANTIATED;
    ae_set_starts(c);
    if (!ae_reserve(c, (int)V(ENSEMBLE_SIZE))) {
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component component) {
    AeInstance *c = (AeInstance *)component;
    if (c == NULL) return;
    free(c->members);
    free(c->name);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    AeInstance *c = (AeInstance *)component;
    (void)toleranceDefined;
    (void)tolerance;
    (void)startTime;
    (void)stopTimeDefined;
    (void)stopTime;
    if (c == NULL) return fmi2Error;
    if (c->s.mode != AE_INSTANTIATED)
        return AE_ERROR(c, "fmi2SetupExperiment: only allowed after fmi2Instantiate or fmi2Reset");
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component) {
    AeInstance *c = (AeInstance *)component;
    if (c == NULL) return fmi2Error;
    if (c->s.mode != AE_INSTANTIATED)
        return AE_ERROR(c, "fmi2EnterInitializationMode: only allowed after fmi2Instantiate or "
                           "fmi2Reset");
    c->s.mode = AE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component) {
    AeInstance *c = (AeInstance *)component;
    EstEstimatorParams params;
    double acc[3], mag[3];
    int code, enkf;
    if (c == NULL) return fmi2Error;
    if (c->s.mode != AE_INITIALIZATION)
        return AE_ERROR(c, "fmi2ExitInitializationMode: not in initialization mode");
    if (!ae_validate(c)) return fmi2Error; /* still in initialization mode: fix and retry */
    ae_fill(c, &params);
    enkf = params.filter == EST_FILTER_ENKF;
    if (enkf && !ae_reserve(c, params.ensemble_size))
        return AE_ERROR(c, "fmi2ExitInitializationMode: out of memory for %d members",
                        params.ensemble_size);
    memset(&c->s.estimator, 0, sizeof c->s.estimator);
    code = est_estimator_init(&c->s.estimator, &params, enkf ? c->members : NULL);
    if (code != EST_OK) {
        c->s.have_estimator = 0;
        return AE_ERROR(c, "fmi2ExitInitializationMode: estimator init failed: %s",
                        ae_code_text(code));
    }
    acc[0] = V(ACC_X);
    acc[1] = V(ACC_Y);
    acc[2] = V(ACC_Z);
    mag[0] = V(MAG_X);
    mag[1] = V(MAG_Y);
    mag[2] = V(MAG_Z);
    code = est_estimator_initialize(&c->s.estimator, acc, mag, V(ACC_VALID) != 0.0,
                                    V(MAG_VALID) != 0.0);
    if (code != EST_OK) {
        c->s.have_estimator = 0;
        return AE_ERROR(c, "fmi2ExitInitializationMode: initialisation failed: %s",
                        ae_code_text(code));
    }
    c->s.have_estimator = 1;
    ae_publish(c);
    c->s.mode = AE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component component) {
    AeInstance *c = (AeInstance *)component;
    if (c == NULL) return fmi2Error;
    if (c->s.mode == AE_TERMINATED) return AE_ERROR(c, "fmi2Terminate: already terminated");
    c->s.mode = AE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component component) {
    AeInstance *c = (AeInstance *)component;
    if (c == NULL) return fmi2Error;
    c->s.mode = AE_INSTANTIATED;
    c->s.have_estimator = 0;
    memset(&c->s.estimator, 0, sizeof c->s.estimator);
    ae_set_starts(c);
    return fmi2OK;
}

/* A value reference array of n entries, all of type `type`; `setting`: may they be set now? */
static fmi2Status ae_check(AeInstance *c, const char *function, const fmi2ValueReference vr[],
                           size_t n, const void *values, char type, int setting) {
    size_t i;
    if (n == 0) return fmi2OK;
    if (vr == NULL || values == NULL) return AE_ERROR(c, "%s: NULL array", function);
    for (i = 0; i < n; ++i) {
        const ae_variable *v;
        if (vr[i] >= AE_N_VARIABLES)
            return AE_ERROR(c, "%s: unknown value reference %u", function, vr[i]);
        v = &AE_VARIABLES[vr[i]];
        if (v->type != type)
            return AE_ERROR(c, "%s: %s (value reference %u) is not of this type", function,
                            v->name, vr[i]);
        if (setting) {
            if (v->causality == 'o')
                return AE_ERROR(c, "%s: %s is an output", function, v->name);
            if (v->causality == 'p' && c->s.mode != AE_INSTANTIATED &&
                c->s.mode != AE_INITIALIZATION)
                return AE_ERROR(c, "%s: parameter %s is fixed after initialization", function,
                                v->name);
            if (c->s.mode == AE_TERMINATED)
                return AE_ERROR(c, "%s: the instance is terminated", function);
        }
    }
    return fmi2OK;
}

/* fmi2Get<Type> of Real, Integer or Boolean (`type` 'R', 'I', 'B'): all are doubles in values. */
static fmi2Status ae_get(fmi2Component component, const char *function,
                         const fmi2ValueReference vr[], size_t nvr, void *value, char type) {
    AeInstance *c = (AeInstance *)component;
    size_t i;
    if (c == NULL) return fmi2Error;
    if (ae_check(c, function, vr, nvr, value, type, 0) != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        double v = c->s.values[vr[i]];
        if (type == 'R')
            ((fmi2Real *)value)[i] = v;
        else if (type == 'I')
            ((fmi2Integer *)value)[i] = (fmi2Integer)v;
        else
            ((fmi2Boolean *)value)[i] = v != 0.0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

/* fmi2Set<Type>, the same three types, after ae_check's setting checks. */
static fmi2Status ae_set(fmi2Component component, const char *function,
                         const fmi2ValueReference vr[], size_t nvr, const void *value,
                         char type) {
    AeInstance *c = (AeInstance *)component;
    size_t i;
    if (c == NULL) return fmi2Error;
    if (ae_check(c, function, vr, nvr, value, type, 1) != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        double *v = &c->s.values[vr[i]];
        if (type == 'R')
            *v = ((const fmi2Real *)value)[i];
        else if (type == 'I')
            *v = (double)((const fmi2Integer *)value)[i];
        else
            *v = ((const fmi2Boolean *)value)[i] != fmi2False ? 1.0 : 0.0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    return ae_get(component, "fmi2GetReal", vr, nvr, value, 'R');
}

fmi2Status fmi2GetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    return ae_get(component, "fmi2GetInteger", vr, nvr, value, 'I');
}

fmi2Status fmi2GetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    return ae_get(component, "fmi2GetBoolean", vr, nvr, value, 'B');
}

fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    AeInstance *c = (AeInstance *)component;
    if (c == NULL) return fmi2Error;
    return ae_check(c, "fmi2GetString", vr, nvr, value, 'S', 0);
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    return ae_set(component, "fmi2SetReal", vr, nvr, value, 'R');
}

fmi2Status fmi2SetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    return ae_set(component, "fmi2SetInteger", vr, nvr, value, 'I');
}

fmi2Status fmi2SetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    return ae_set(component, "fmi2SetBoolean", vr, nvr, value, 'B');
}

fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    AeInstance *c = (AeInstance *)component;
    if (c == NULL) return fmi2Error;
    return ae_check(c, "fmi2SetString", vr, nvr, value, 'S', 1);
}

/* ---- FMU state ---- */

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    AeInstance *c = (AeInstance *)component;
    AeState *state;
    int n;
    if (c == NULL || FMUstate == NULL) return fmi2Error;
    state = (AeState *)*FMUstate;
    n = c->s.have_estimator && c->s.estimator.X != NULL ? c->s.estimator.params.ensemble_size : 0;
    if (state == NULL || state->magic != AE_STATE_MAGIC || state->n_members != n) {
        if (state != NULL && state->magic != AE_STATE_MAGIC)
            return AE_ERROR(c, "fmi2GetFMUstate: not a state of this FMU");
        if (state != NULL) {
            free(state->members);
            free(state);
        }
        state = (AeState *)calloc(1, sizeof *state);
        if (state == NULL) return AE_ERROR(c, "fmi2GetFMUstate: out of memory");
        state->magic = AE_STATE_MAGIC;
        if (n > 0) {
            state->members = (double *)malloc((size_t)n * 6u * sizeof(double));
            if (state->members == NULL) {
                free(state);
                *FMUstate = NULL;
                return AE_ERROR(c, "fmi2GetFMUstate: out of memory");
            }
        }
        state->n_members = n;
    }
    state->s = c->s;
    state->s.estimator.X = NULL;
    if (n > 0) memcpy(state->members, c->members, (size_t)n * 6u * sizeof(double));
    *FMUstate = state;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate FMUstate) {
    AeInstance *c = (AeInstance *)component;
    const AeState *state = (const AeState *)FMUstate;
    if (c == NULL) return fmi2Error;
    if (state == NULL || state->magic != AE_STATE_MAGIC)
        return AE_ERROR(c, "fmi2SetFMUstate: not a state of this FMU");
    if (!ae_reserve(c, state->n_members)) return AE_ERROR(c, "fmi2SetFMUstate: out of memory");
    c->s = state->s;
    if (state->n_members > 0) {
        memcpy(c->members, state->members, (size_t)state->n_members * 6u * sizeof(double));
        c->s.estimator.X = c->members;
    }
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    AeState *state;
    if (component == NULL || FMUstate == NULL) return fmi2Error;
    state = (AeState *)*FMUstate;
    if (state == NULL) return fmi2OK;
    if (state->magic != AE_STATE_MAGIC)
        return AE_ERROR((AeInstance *)component, "fmi2FreeFMUstate: not a state of this FMU");
    state->magic = 0;
    free(state->members);
    free(state);
    *FMUstate = NULL;
    return fmi2OK;
}

/* A deserialized state that the estimator can run on (the bytes may come from anywhere). */
static int ae_consistent(const AeState *state) {
    const EstEstimatorParams *p = &state->s.estimator.params;
    int filter_ok, enkf, mode = (int)state->s.mode;
    if (mode < (int)AE_INSTANTIATED || mode > (int)AE_TERMINATED) return 0;
    if (state->s.have_estimator != 0 && state->s.have_estimator != 1) return 0;
    if (!state->s.have_estimator) return state->n_members == 0;
    filter_ok = p->filter == EST_FILTER_EKF || p->filter == EST_FILTER_UKF ||
                p->filter == EST_FILTER_ENKF;
    enkf = p->filter == EST_FILTER_ENKF;
    if (!filter_ok || !(isfinite(p->max_substep) && p->max_substep > 0.0)) return 0;
    if (enkf) return p->ensemble_size >= 2 && state->n_members == p->ensemble_size;
    return state->n_members == 0;
}

static size_t ae_serialized_size(const AeState *state) {
    return sizeof(AeStateHeader) + sizeof(AeSnapshot) +
           (size_t)state->n_members * 6u * sizeof(double);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate FMUstate,
                                      size_t *size) {
    const AeState *state = (const AeState *)FMUstate;
    if (component == NULL || size == NULL) return fmi2Error;
    if (state == NULL || state->magic != AE_STATE_MAGIC)
        return AE_ERROR((AeInstance *)component, "fmi2SerializedFMUstateSize: not a state of "
                                                 "this FMU");
    *size = ae_serialized_size(state);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    AeInstance *c = (AeInstance *)component;
    const AeState *state = (const AeState *)FMUstate;
    AeStateHeader header;
    char *out = (char *)serializedState;
    if (c == NULL) return fmi2Error;
    if (state == NULL || state->magic != AE_STATE_MAGIC)
        return AE_ERROR(c, "fmi2SerializeFMUstate: not a state of this FMU");
    if (serializedState == NULL || size < ae_serialized_size(state))
        return AE_ERROR(c, "fmi2SerializeFMUstate: buffer of %lu bytes, %lu needed",
                        (unsigned long)size, (unsigned long)ae_serialized_size(state));
    memset(&header, 0, sizeof header);
    header.magic = AE_STATE_MAGIC;
    header.layout = AE_STATE_LAYOUT;
    header.est_state_version = EST_STATE_VERSION;
    header.n_variables = AE_N_VARIABLES;
    header.snapshot_size = sizeof(AeSnapshot);
    header.n_members = state->n_members;
    memcpy(out, &header, sizeof header);
    memcpy(out + sizeof header, &state->s, sizeof state->s);
    if (state->n_members > 0)
        memcpy(out + sizeof header + sizeof state->s, state->members,
               (size_t)state->n_members * 6u * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    AeInstance *c = (AeInstance *)component;
    AeStateHeader header;
    AeState *state;
    const char *in = (const char *)serializedState;
    if (c == NULL || FMUstate == NULL) return fmi2Error;
    if (serializedState == NULL || size < sizeof header)
        return AE_ERROR(c, "fmi2DeSerializeFMUstate: %lu bytes are no state of this FMU",
                        (unsigned long)size);
    memcpy(&header, in, sizeof header);
    if (header.magic != AE_STATE_MAGIC)
        return AE_ERROR(c, "fmi2DeSerializeFMUstate: not a state of AttitudeEstimatorNative");
    if (header.layout != AE_STATE_LAYOUT || header.est_state_version != EST_STATE_VERSION ||
        header.n_variables != AE_N_VARIABLES || header.snapshot_size != sizeof(AeSnapshot))
        return AE_ERROR(c, "fmi2DeSerializeFMUstate: state layout %u (estimator state %u, %u "
                           "variables, %lu bytes) written by another version; this one reads "
                           "layout %u (estimator state %u, %u variables, %lu bytes)",
                        header.layout, header.est_state_version, header.n_variables,
                        (unsigned long)header.snapshot_size, AE_STATE_LAYOUT, EST_STATE_VERSION,
                        AE_N_VARIABLES, (unsigned long)sizeof(AeSnapshot));
    if (header.n_members < 0 || header.n_members > EST_MAX_MEMBERS ||
        size != sizeof header + sizeof(AeSnapshot) + (size_t)header.n_members * 6u * sizeof(double))
        return AE_ERROR(c, "fmi2DeSerializeFMUstate: size %lu does not fit its header",
                        (unsigned long)size);
    state = (AeState *)calloc(1, sizeof *state);
    if (state == NULL) return AE_ERROR(c, "fmi2DeSerializeFMUstate: out of memory");
    state->magic = AE_STATE_MAGIC;
    state->n_members = (int)header.n_members;
    memcpy(&state->s, in + sizeof header, sizeof state->s);
    state->s.estimator.X = NULL;
    if (state->n_members > 0) {
        state->members = (double *)malloc((size_t)state->n_members * 6u * sizeof(double));
        if (state->members == NULL) {
            free(state);
            return AE_ERROR(c, "fmi2DeSerializeFMUstate: out of memory");
        }
        memcpy(state->members, in + sizeof header + sizeof(AeSnapshot),
               (size_t)state->n_members * 6u * sizeof(double));
    }
    if (!ae_consistent(state)) {
        free(state->members);
        free(state);
        return AE_ERROR(c, "fmi2DeSerializeFMUstate: inconsistent state");
    }
    *FMUstate = state;
    return fmi2OK;
}

/* ---- not supported ---- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component,
                                        const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    if (component == NULL) return fmi2Error;
    return AE_ERROR((AeInstance *)component, "fmi2GetDirectionalDerivative is not supported");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    if (component == NULL) return fmi2Error;
    return AE_ERROR((AeInstance *)component, "fmi2SetRealInputDerivatives is not supported");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    if (component == NULL) return fmi2Error;
    return AE_ERROR((AeInstance *)component, "fmi2GetRealOutputDerivatives is not supported");
}

fmi2Status fmi2CancelStep(fmi2Component component) {
    if (component == NULL) return fmi2Error;
    return AE_ERROR((AeInstance *)component, "fmi2CancelStep: doStep never runs asynchronously");
}

/* ---- the step ---- */

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    AeInstance *c = (AeInstance *)component;
    double gyro[3], acc[3], mag[3];
    int code;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL) return fmi2Error;
    if (c->s.mode != AE_STEP || !c->s.have_estimator)
        return AE_ERROR(c, "fmi2DoStep before fmi2ExitInitializationMode");
    gyro[0] = V(GYRO_X);
    gyro[1] = V(GYRO_Y);
    gyro[2] = V(GYRO_Z);
    acc[0] = V(ACC_X);
    acc[1] = V(ACC_Y);
    acc[2] = V(ACC_Z);
    mag[0] = V(MAG_X);
    mag[1] = V(MAG_Y);
    mag[2] = V(MAG_Z);
    code = est_estimator_step(&c->s.estimator, gyro, acc, mag, communicationStepSize,
                              V(ACC_VALID) != 0.0, V(MAG_VALID) != 0.0);
    if (code != EST_OK)
        return AE_ERROR(c, "fmi2DoStep(%.17g, %.17g): %s", currentCommunicationPoint,
                        communicationStepSize, ae_code_text(code));
    ae_publish(c);
    return fmi2OK;
}

/* fmi2Get*Status: doStep is synchronous, so there is no pending status. */
static fmi2Status ae_no_status(fmi2Component component) {
    return component == NULL ? fmi2Error : fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return ae_no_status(component);
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value) {
    (void)s;
    (void)value;
    return ae_no_status(component);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Integer *value) {
    (void)s;
    (void)value;
    return ae_no_status(component);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Boolean *value) {
    (void)s;
    (void)value;
    return ae_no_status(component);
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s,
                               fmi2String *value) {
    (void)s;
    (void)value;
    return ae_no_status(component);
}
