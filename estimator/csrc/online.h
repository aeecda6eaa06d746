/*
 * The online estimator in C99: the twin of estimator/online.py's Estimator,
 * one whole FMU doStep(t, dt) per est_estimator_step.
 *
 * The Python class is the specification; each function here names the method
 * it mirrors and repeats its phases in the same order: screen the samples
 * (supervision.h est_usable, the gyro fallback), align or re-align (TRIAD,
 * alignment.h), the accelerometer, magnetometer and zero-rate updates with
 * their gates and inflation, the lost-track check, then the prediction to
 * t + dt after the previous step's rotation correction, with the gyro's
 * rate-error variance in the process noise and the held sample's forecast
 * variance in the reported covariance (see estimator/online.py's docstring).
 *
 * One EstEstimator holds everything: the parameters (EstEstimatorParams, the
 * EstimatorParams fields the step reads, validated on the Python side by
 * EstimatorParams; est_estimator_init checks only what memory safety needs),
 * the filter (EstGaussian for the CDEKF and CDUKF; for the CDEnKF a pointer to
 * the caller's ensemble_size x 6 member array and the seeded normals of
 * normals.h, drawn in CDEnKF's order, so a seed gives the numpy ensemble), the
 * supervision states of supervision.h, and EstEstimatorState, the fields of
 * online.EstimatorState (the last output included) with the same names, so
 * ccore.to_plain / ccore.fill and estimator.records exchange them. Nothing
 * allocates; the struct may be copied (its CDEnKF members are not).
 *
 * Units and frames as the Python: gyro rad/s, specific force m/s^2, field in
 * the magnetometer's unit (uT), all body axes; dt in s; the state
 * x = [phi, theta, psi (rad, canonical), bias (rad/s)], P 6 x 6 row-major.
 * Status bits are those of supervision.h (estimator/status.py).
 *
 * Return codes (linalg.h): EST_OK; EST_BAD_ARGUMENT for a dt that is not
 * finite and > 0 or needs more than EST_MAX_SUBSTEPS substeps, which changes
 * nothing; EST_NOT_POSITIVE_DEFINITE when a filter met an innovation
 * covariance or a reset covariance that is not positive definite (where the
 * numpy code raises numpy.linalg.LinAlgError, or goes on with NaN): the step
 * stops there, part done, as the numpy one does at its exception.
 *
 * C99, libm only; no allocation and no globals.
 */
#ifndef EST_ONLINE_H
#define EST_ONLINE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "filters.h"
#include "normals.h"
#include "supervision.h"

/* EstEstimatorParams.filter: the FMU's integer filter parameter (variables.FILTER_CODES). */
#define EST_FILTER_EKF 1
#define EST_FILTER_UKF 2
#define EST_FILTER_ENKF 3

/* online.py's constants */
#define EST_SINGULARITY_MARGIN (5.0 * (3.141592653589793 / 180.0)) /* rad, math.radians(5.0) */
#define EST_SCALE_ERROR_TIME 0.5 /* s, SCALE_ERROR_TIME */
#define EST_SATURATION 0.99      /* 1, SATURATION: fraction of gyro_range */
#define EST_STATE_VERSION 5      /* STATE_VERSION of the get_state layout */

/* The EstimatorParams fields the estimator reads (estimator/params.py; units as there). */
typedef struct {
    int filter;               /* EST_FILTER_EKF, EST_FILTER_UKF or EST_FILTER_ENKF */
    EstModel model;           /* gyro_noise_density (rad/s/sqrt(Hz)), gyro_bias_drift */
    double max_substep;       /* s, longest integration substep */
    bool init_from_data;      /* align the attitude from the first usable pair */
    bool mag_ref_from_data;   /* take the field reference from the first usable pair */
    double attitude0[3];      /* rad, initial (phi, theta, psi) */
    double bias0[3];          /* rad/s, initial bias */
    double std_att0;          /* rad, initial one-sigma of each angle */
    double std_bias0;         /* rad/s, initial one-sigma of each bias component */
    int ensemble_size;        /* CDEnKF members, 2 .. EST_MAX_MEMBERS */
    uint64_t seed;            /* CDEnKF seed */
    double ukf_alpha;         /* unscented transform scaling */
    double ukf_beta;
    double ukf_kappa;
    double gyro_scale_error;  /* 1, relative gyro rate error */
    double gyro_range;        /* rad/s, gyro full scale (0: no saturation test) */
    double sensor_delay;      /* s, latency of the samples: outputs forecast over it */
    EstSupervisionParams supervision; /* the supervisors' fields */
} EstEstimatorParams;

/* online.EstimatorState, field by field. */
typedef struct {
    bool needs_alignment;
    bool needs_reference;
    bool needs_realignment;    /* a saturated gyro sample: re-align at the next usable pair */
    bool have_previous;
    double previous_gyro[3];   /* rad/s, the gyro sample of the previous step */
    double previous_dt;        /* s */
    double earlier_gyro[3];    /* rad/s, the gyro sample of the step before the previous one */
    double earlier_dt;         /* s, that step's length; 0 while there is none */
    double held_rate[3];       /* rad/s, the rate the previous step's forecast held */
    double forecast_variance;  /* rad^2, the held sample's error in the reported forecast */
    double output_x[6];        /* the last output (Estimator.output) */
    double output_P[6][6];
    double output_nis;
    int output_status;
} EstEstimatorState;

/* online.Estimator */
typedef struct {
    EstEstimatorParams params;
    EstUKFWeights weights;     /* CDUKF: the unscented transform's constants */
    EstGaussian gaussian;      /* CDEKF, CDUKF: mean and covariance */
    double *X;                 /* CDEnKF: the caller's ensemble_size x 6 members (else NULL) */
    EstNormals normals;        /* CDEnKF: its seeded normals */
    EstAccelerometerState accelerometer;
    EstMagnetometerState magnetometer;
    EstRestState rest;
    EstRecoveryState recovery;
    EstEstimatorState state;
    long fallbacks;            /* sigma.psd_sqrt fallbacks so far (CDUKF points, CDEnKF resets) */
} EstEstimator;

/* sizeof of the records: the loader checks them against its ctypes mirrors. */
size_t est_estimator_params_size(void);
size_t est_estimator_state_size(void);
size_t est_estimator_size(void);
size_t est_estimator_io_size(void); /* bytes of est_estimator_step_io's buffer */

/*
 * Estimator.__init__: copies *params (and the CDUKF weights of its alpha, beta,
 * kappa), keeps X (the CDEnKF's ensemble_size x 6 members, NULL for the other
 * filters), then est_estimator_reset. EST_BAD_ARGUMENT for an unknown filter, a
 * max_substep not finite and > 0, or a CDEnKF without members or with an
 * ensemble size outside 2 .. EST_MAX_MEMBERS.
 */
int est_estimator_init(EstEstimator *estimator, const EstEstimatorParams *params, double *X);

/* Estimator.reset: the state right after construction (the CDEnKF redraws from its seed). */
int est_estimator_reset(EstEstimator *estimator);

/*
 * Estimator.initialize: the samples at the start time (acc m/s^2, mag uT;
 * *_valid false: not there); aligns from them when asked and usable. The
 * estimate at the start time is then in estimator->state.output_*.
 */
int est_estimator_initialize(EstEstimator *estimator, const double acc[3], const double mag[3],
                             bool acc_valid, bool mag_valid);

/*
 * Estimator.step: the samples at t (gyro rad/s, acc m/s^2, mag uT, body axes;
 * *_valid false skips that sensor), then the propagation over dt (s) to t + dt,
 * whose estimate is then in estimator->state.output_*. EST_BAD_ARGUMENT,
 * nothing changed, unless dt is finite, > 0 and at most EST_MAX_SUBSTEPS
 * substeps of max_substep.
 */
int est_estimator_step(EstEstimator *estimator, const double gyro[3], const double acc[3],
                       const double mag[3], double dt, bool acc_valid, bool mag_valid);

/*
 * Estimator.run (the loop of batch.run_batch): initialize with the samples at
 * time[0], then est_estimator_step over each interval time[i + 1] - time[i]
 * with the samples at time[i]. Row i of x (n x 6), P (n x 36), nis and status
 * is the output at time[i]. Samples are n x 3 row-major. Returns the first
 * failing step's code, *rows the number of rows written.
 */
int est_estimator_run(EstEstimator *estimator, int n, const double *time, const double *gyro,
                      const double *acc, const double *mag, const bool *acc_valid,
                      const bool *mag_valid, double *x, double *P, double *nis, int *status,
                      int *rows);

/*
 * Output.values(): the 14 outputs of the last operation in OUTPUT_NAMES order: x,
 * the one-sigma sqrt(P_ii) of the output covariance, nis, status (as a double).
 */
void est_estimator_output_values(const EstEstimator *estimator, double values[14]);

/*
 * The FMU's doStep on one buffer of doubles (Estimator.step_io): the FMU's
 * inputs and outputs at their value references (estimator/variables.py IO_NAMES),
 * then dt. io[0..8] gyro, acc, mag; io[EST_IO_ACC_VALID], io[EST_IO_MAG_VALID]
 * (nonzero: valid); io[EST_IO_DT] dt (s). est_estimator_step on them, then, when it
 * succeeded, est_estimator_output_values into io[11..24]. Returns its code.
 */
#define EST_IO_ACC_VALID 9
#define EST_IO_MAG_VALID 10
#define EST_IO_OUTPUTS 11
#define EST_IO_DT 25
#define EST_IO_SIZE 26
int est_estimator_step_io(EstEstimator *estimator, double io[EST_IO_SIZE]);

/* The filter's mean (AttitudeFilter.mean), without the forecast variance of the output. */
int est_estimator_mean(const EstEstimator *estimator, double x[6]);

/* The filter's covariance (AttitudeFilter.covariance), 6 x 6. */
int est_estimator_covariance(const EstEstimator *estimator, double P[36]);

/* Estimator.saturated: a component of the gyro sample u (rad/s) at 99 % of gyro_range. */
bool est_estimator_saturated(const EstEstimator *estimator, const double u[3]);

/* Estimator.rate_error_variance (rad^2 per axis) of a step dt (s) with the sample u. */
double est_estimator_rate_error_variance(const EstEstimator *estimator, const double u[3],
                                         double dt, bool saturated);

/* Estimator.interpolation_variance (rad^2 per axis) the previous step's interpolation
 * leaves, with the new sample u held over dt (s). */
double est_estimator_interpolation_variance(const EstEstimator *estimator, const double u[3],
                                            double dt);

/* Estimator.forecast_variance (rad^2 per axis) of a step dt (s) with the sample u. */
double est_estimator_forecast_variance(const EstEstimator *estimator, const double u[3],
                                       double dt);

#endif
