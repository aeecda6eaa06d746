/*
 * Sensor supervision in C99: the compiled twins of estimator/supervision/
 * (averaging.py, gate.py, screening.py, accelerometer.py, magnetometer.py,
 * rest.py, recovery.py).
 *
 * The Python modules are the specification. Each function here names the Python
 * function or method it mirrors and repeats its operations in the same order
 * (products numpy hands to BLAS are summed in index order, `x ** 2` is pow(x, 2),
 * Python's min/max keep their first argument on ties and NaN), so both agree to
 * a few units in the last place per operation; tests/test_supervision_core.py
 * drives both with the same sequences.
 *
 * One struct per state dataclass, with the same field names (so ccore.to_plain /
 * ccore.fill and estimator.records.to_dict / from_dict exchange them), and
 * EstSupervisionParams for the EstimatorParams fields the supervisors read.
 * Where a Python method takes `estimate: AttitudeFilter`, the C takes what it
 * reads of it: the mean x[6] and/or the covariance P[36] (6 x 6 row-major, as
 * EstGaussian.P). A returned Measurement is an EstMeasurement (model.h), filled
 * completely (unused entries zero); a Decision is an EstDecision. Status bits
 * are the values of estimator/status.py.
 *
 * Units: angles rad, rates rad/s, specific force m/s^2, field in the
 * magnetometer's unit (uT), times s. Ground frame ENU, vectors of samples in
 * body axes, x = [phi, theta, psi, beta_x, beta_y, beta_z].
 *
 * C99, libm only; no allocation and no globals; pointers must not be NULL
 * unless documented.
 */
#ifndef EST_SUPERVISION_H
#define EST_SUPERVISION_H

#include <stdbool.h>
#include <stddef.h>

#include "model.h"

/* ---- estimator/status.py: Status ---- */
#define EST_STATUS_ACC_REJECTED 1
#define EST_STATUS_MAG_REJECTED 2
#define EST_STATUS_INPUT_NOT_FINITE 4
#define EST_STATUS_NEAR_SINGULARITY 8
#define EST_STATUS_REINITIALIZED 16
#define EST_STATUS_ACC_GATED 32
#define EST_STATUS_MAG_GATED 64
#define EST_STATUS_MAG_DISTURBED 128
#define EST_STATUS_SAMPLE_ZERO 256
#define EST_STATUS_MAG_NO_REFERENCE 512
#define EST_STATUS_GATE_TIMEOUT 1024
#define EST_STATUS_REST 2048
#define EST_STATUS_MAG_NEW_FIELD 4096
#define EST_STATUS_ACC_NORM 8192
#define EST_STATUS_GYRO_SATURATED 16384

/* ---- module constants (the Python name in brackets) ---- */
#define EST_ACC_MEAN_TIME 10.0          /* s [accelerometer.MEAN_TIME] */
#define EST_ACC_ALONG_RATIO_MAX 1e6     /* [accelerometer.ALONG_RATIO_MAX] */
#define EST_MAG_CURRENT_TIME 0.05       /* s [magnetometer.CURRENT_TIME] */
#define EST_MAG_UNDISTURBED_TIME 0.5    /* s [magnetometer.UNDISTURBED_TIME] */
#define EST_MAG_REFERENCE_TIME 20.0     /* s [magnetometer.REFERENCE_TIME] */
#define EST_MAG_REJECTION_INFLATION 4.0 /* 1 [magnetometer.REJECTION_INFLATION] */
#define EST_MAG_NORM_LOWPASS_TIME 0.5   /* s [magnetometer.NORM_LOWPASS_TIME] */
#define EST_MAG_FIELD_ERROR_TIME 3.0    /* s [magnetometer.FIELD_ERROR_TIME] */
#define EST_MAG_DIP_AXIS_MIN 1e-6       /* [magnetometer.DIP_AXIS_MIN] */
#define EST_REST_LOWPASS_TIME 0.5       /* s [rest.LOWPASS_TIME] */
#define EST_PLAUSIBLE_ACC 0.1           /* 1 [recovery.PLAUSIBLE_ACC] */
#define EST_PLAUSIBLE_FIELD 0.1         /* 1 [recovery.PLAUSIBLE_FIELD] */
#define EST_HEADING_MIN_NORM 1e-3       /* 1 [measurements.Heading.from_direction] */

/* The EstimatorParams fields the supervisors read (estimator/params.py). */
typedef struct {
    double g;                    /* m/s^2, gravity magnitude */
    double gate_timeout;         /* s, chi-square gates' timeout (0: soft gates) */
    double acc_noise_std;        /* m/s^2, accelerometer one-sample sigma */
    double acc_gate;             /* 1, chi-square threshold on the accelerometer NIS (0: off) */
    double acc_norm_tolerance;   /* m/s^2, largest | |acc| - g | (0: off) */
    double acc_adapt_time;       /* s, averaging time of the acceleration variance (0: off) */
    double acc_lowpass_time;     /* s, low-pass in the gyro-propagated frame (0: off) */
    double acc_correlation_time; /* s, correlation time of the vehicle's acceleration */
    double acc_motion_std;       /* m/s^2, prior one-sample sigma of that acceleration */
    double mag_ref[3];           /* uT, ENU, the field m_g (initial reference) */
    double mag_noise_std;        /* uT, magnetometer one-sample sigma */
    double mag_gate;             /* 1, chi-square threshold on the magnetometer NIS (0: off) */
    double mag_norm_tolerance;   /* 1, relative norm tolerance of the disturbance test (0: off) */
    double mag_dip_tolerance;    /* rad, dip tolerance of the disturbance test (0: off) */
    bool mag_heading_only;       /* Heading pseudo-measurements instead of FieldDirection */
    double mag_field_error;      /* rad, smallest one-sigma of the field direction */
    double mag_correlation_time; /* s, correlation time of the field direction error */
    double mag_reject_time_max;  /* s, longest rejection of a disturbed field */
    double mag_new_field_time;   /* s, rotation time before a consistent new field is taken */
    double mag_new_field_rate;   /* rad/s, rate above which that time counts */
    bool rest_detection;         /* rest detection and zero-rate updates */
    double gyro_noise_density;   /* rad/s/sqrt(Hz) */
    double rest_gyro_threshold;  /* rad/s */
    double rest_acc_threshold;   /* m/s^2 */
    double rest_time;            /* s */
    double rest_rate_std;        /* rad/s */
} EstSupervisionParams;

/* gate.GateState */
typedef struct {
    double rejected_time; /* s rejected without a break */
} EstGateState;

/* gate.Decision */
typedef struct {
    bool use;         /* use the sample */
    double inflation; /* factor on its noise */
    int status;       /* Status bits */
} EstDecision;

/* accelerometer.AccelerometerState */
typedef struct {
    bool started;
    double age;            /* s the low-pass has taken samples since its (re)start */
    double frame[3][3];    /* gyro-propagated frame: its own axes to current body axes */
    double stages[2][3];   /* low-pass stages of the specific force, frame axes (m/s^2) */
    double lag[2][3][3];   /* per stage: age integral of the rotations to now (s, body axes) */
    double lag_offset[2][3]; /* per stage: that of the bias estimates used (rad, body axes) */
    double frame_mean[3];  /* slow mean of the filtered specific force, frame axes (m/s^2) */
    double norm_mean;      /* slow mean of its norm (m/s^2), started at g */
    double across_variance; /* acceleration variance per axis across the force (m/s^2)^2 */
    double along_variance; /* acceleration variance along the force (m/s^2)^2 */
    double norm_variance;  /* average squared deviation of the norm (m/s^2)^2 */
    EstGateState gate;
} EstAccelerometerState;

/* magnetometer.FieldReference */
typedef struct {
    double n[3];      /* unit direction, ENU */
    double norm;      /* uT */
    double test_norm; /* uT, what the disturbance test compares with */
    double test_dip;  /* rad, positive downwards */
} EstFieldReference;

/* magnetometer.MagnetometerState */
typedef struct {
    EstFieldReference reference;
    bool started;
    double norm_dip[2];            /* the sample's norm (uT) and dip (rad), low-passed */
    bool disturbed;
    double undisturbed_time;       /* s */
    double reject_time;            /* s */
    double candidate_norm;         /* uT of the candidate new field (-1: none) */
    double candidate_dip;          /* rad */
    double candidate_direction[3]; /* mean direction in estimated ground axes */
    double candidate_time;         /* s */
    double norm_deviation;         /* relative deviation of the norm, low-passed */
    double field_variance;         /* average of norm_deviation^2 */
    double dip_deviation;          /* rad, deviation of the dip from the reference's, low-passed */
    double dip_variance;           /* rad^2, average of dip_deviation^2 */
    EstGateState gate;
} EstMagnetometerState;

/* rest.RestState */
typedef struct {
    bool started;
    double gyro_stages[2][3]; /* rad/s */
    double acc_stages[2][3];  /* m/s^2 */
    double still_time;        /* s looking still without a break */
} EstRestState;

/* recovery.RecoveryState */
typedef struct {
    double lost_time; /* s both sensors disagreed */
} EstRecoveryState;

/* sizeof of the records: the loader checks them against its ctypes mirrors. */
size_t est_supervision_params_size(void);
size_t est_gate_state_size(void);
size_t est_decision_size(void);
size_t est_accelerometer_state_size(void);
size_t est_field_reference_size(void);
size_t est_magnetometer_state_size(void);
size_t est_rest_state_size(void);
size_t est_recovery_state_size(void);

/* ---- averaging.py ---- */

/*
 * lowpass_step: advance the 2 x n stages (row-major, in place) by one sample
 * x[n] with time constant tau (s; <= 0: k = 1) over dt (s); returns stages + n
 * (the second stage, the filter's output).
 */
double *est_lowpass_step(int n, double *stages, const double *x, double tau, double dt);

/* average_step: value + (1 - exp(-dt / tau)) (x - value), or x for tau <= 0. */
double est_average_step(double value, double x, double tau, double dt);

/* white_equivalent: max(1, 2 tau / dt). */
double est_white_equivalent(double tau, double dt);

/* lowpassed_correlation_time: 2 (T + tau)^2 / (T + 2 tau) with T = tau_lowpass / 2;
 * 0 if T + tau <= 0. */
double est_lowpassed_correlation_time(double tau, double tau_lowpass);

/* ---- gate.py ---- */

/* chi_square_gate: nis against threshold (<= 0: off) with the timeout (s); gated is the
 * sensor's cause bit (EST_STATUS_ACC_GATED or EST_STATUS_MAG_GATED). */
EstDecision est_chi_square_gate(EstGateState *state, double nis, double threshold,
                                double timeout, double dt, int gated);

/* ---- screening.py ---- */

/* usable: whether the 3-vector sample can be used; *status gets the bits that say why not. */
bool est_usable(const double sample[3], bool valid, int rejected, int *status);

/* ---- accelerometer.py: AccelerometerSupervisor ---- */

/* AccelerometerSupervisor.__init__: AccelerometerState(norm_mean=params.g). */
void est_accelerometer_init(EstAccelerometerState *state, const EstSupervisionParams *params);

/*
 * AccelerometerSupervisor.measurement: the gravity measurement of acc (m/s^2,
 * body axes) over dt (s), with the covariance P of the estimate before this
 * sample's update. Returns true and fills *out (EST_GRAVITY) when there is
 * one, false when None (*out untouched then); *status gets the bits
 * either way.
 */
bool est_accelerometer_measurement(const EstSupervisionParams *params,
                                   EstAccelerometerState *state, const double acc[3],
                                   double dt, const double P[36], EstMeasurement *out,
                                   int *status);

/*
 * AccelerometerSupervisor.direction_variance: what the vehicle's acceleration
 * turns the filtered force by (rad^2 per axis), sigma_perp^2 / g^2.
 */
double est_accelerometer_direction_variance(const EstSupervisionParams *params,
                                            const EstAccelerometerState *state);

/*
 * AccelerometerSupervisor.disagrees with the estimate (x, P): *disagrees, and
 * the NIS it tested into *nis (NULL: not wanted; 0 when acc_gate <= 0).
 * Returns EST_OK, or EST_NOT_POSITIVE_DEFINITE when the 3 x 3 S is singular
 * (numpy.linalg.solve raises LinAlgError there) and the outputs are untouched.
 */
int est_accelerometer_disagrees(const EstSupervisionParams *params,
                                const EstAccelerometerState *state, const double acc[3],
                                const double x[6], const double P[36], bool *disagrees,
                                double *nis);

/* AccelerometerSupervisor.gate: the chi-square gate on the accelerometer's NIS. */
EstDecision est_accelerometer_gate(const EstSupervisionParams *params,
                                   EstAccelerometerState *state, double nis, double dt);

/* AccelerometerSupervisor.restart: a fresh state keeping norm_mean and gate. */
void est_accelerometer_restart(EstAccelerometerState *state);

/* AccelerometerSupervisor.advance: frame <- rotation frame (rotation 3 x 3 row-major), and the
 * lag stages with it, aged by dt (s) at the bias estimate bias (rad/s). */
void est_accelerometer_advance(EstAccelerometerState *state, const double rotation[9],
                               const double bias[3], double dt);

/* ---- magnetometer.py: FieldReference, MagnetometerSupervisor ---- */

/* FieldReference.of: the reference of the field m_g (ENU). */
void est_field_reference_of(const double m_g[3], EstFieldReference *out);

/* MagnetometerSupervisor.__init__: MagnetometerState(reference=FieldReference.of(mag_ref)). */
void est_magnetometer_init(EstMagnetometerState *state, const EstSupervisionParams *params);

/* MagnetometerSupervisor.restart: a fresh state keeping the reference. */
void est_magnetometer_restart(EstMagnetometerState *state);

/* MagnetometerSupervisor.set_reference: FieldReference.of(m_g). */
void est_magnetometer_set_reference(EstMagnetometerState *state, const double m_g[3]);

/*
 * MagnetometerSupervisor.measurement: the field measurement of mag (uT, body
 * axes) over dt (s), with the mean x of the estimate, the bias-corrected rate
 * (rad/s), the unit direction of this step's filtered specific force
 * (body axes; NULL without one) and gravity_variance (rad^2 per axis), what
 * the vehicle's acceleration turns that direction by. Returns true and fills *out
 * (EST_FIELD_DIRECTION, or EST_HEADING with mag_heading_only) when there is
 * one, false when None (*out untouched then); *status gets the bits either way.
 */
bool est_magnetometer_measurement(const EstSupervisionParams *params,
                                  EstMagnetometerState *state, const double mag[3], double dt,
                                  const double x[6], const double rate[3],
                                  const double *gravity, double gravity_variance,
                                  EstMeasurement *out, int *status);

/* MagnetometerSupervisor.gate: the chi-square gate on the magnetometer's NIS. */
EstDecision est_magnetometer_gate(const EstSupervisionParams *params,
                                  EstMagnetometerState *state, double nis, double dt);

/* ---- rest.py: RestDetector ---- */

/* RestDetector.__init__: RestState(). */
void est_rest_init(EstRestState *state);

/*
 * RestDetector.measurement: the zero-rate measurement of gyro (rad/s) over dt
 * (s) with the mean x of the estimate; acc (m/s^2) NULL when unusable. Returns
 * true and fills *out (EST_ZERO_RATE) at rest, false when None (*out
 * untouched then); *status gets the bits either way.
 */
bool est_rest_measurement(const EstSupervisionParams *params, EstRestState *state,
                          const double gyro[3], const double *acc, double dt, const double x[6],
                          EstMeasurement *out, int *status);

/* ---- recovery.py: LostTrack ---- */

/* LostTrack.__init__: RecoveryState(). */
void est_recovery_init(EstRecoveryState *state);

/*
 * LostTrack.lost: whether to re-align now. acc / mag (m/s^2, uT) NULL when
 * unusable; field_norm (uT) the reference's norm; dt (s).
 */
bool est_recovery_lost(const EstSupervisionParams *params, EstRecoveryState *state,
                       const double *acc, const double *mag, bool acc_disagrees,
                       bool mag_disagrees, double field_norm, double dt);

/* LostTrack.plausible: both norms close enough to g and field_norm to align from. */
bool est_recovery_plausible(const EstSupervisionParams *params, const double acc[3],
                            const double mag[3], double field_norm);

#endif
