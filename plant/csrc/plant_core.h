/*
 * The plant's per-sample path in C99: the compiled twin of the numpy reference.
 *
 * Every function of plant_core.c mirrors one Python function of plant/ (named in
 * its comment); the Python code is the specification and tests/test_plant_core.py
 * drives both on the same inputs. Units are SI (magnetic field in uT), frames as
 * in plant/dynamics.py: ground ENU, body x forward, y left, z up.
 *
 * The structs are plain fixed-size records: PlantParams holds the coefficients
 * the reference objects derive once from PlantConfig (read, never recomputed, so
 * both paths use the same numbers), PlantState everything that changes. Their
 * ctypes mirrors are in plant/compiled.py; field names are the keys of the
 * reference's coefficients() and get_state() dicts. The standard normal draws
 * come from the caller (numpy), so a seed gives the same samples on both paths.
 */
#ifndef PLANT_CORE_H
#define PLANT_CORE_H

#include <stdbool.h>
#include <stddef.h>

#define PLANT_STATE_SIZE 17    /* r (3), v (3), q (4), omega (3), rotor speeds (4) */
#define PLANT_OUTPUTS 24       /* a row of plant.OUTPUT_NAMES */
#define PLANT_MAX_WAYPOINTS 64 /* plant.scenarios.MAX_WAYPOINTS */
#define PLANT_GUST_DRAWS 6     /* normals per substep with disturbances */
#define PLANT_SAMPLE_DRAWS 12  /* normals per noisy sensor sample */

/* plant.rotors.RotorSet: allocation matrix M, the roll/pitch and yaw columns of M^-1. */
typedef struct {
    double kf;               /* thrust coefficient, N s^2/rad^2 */
    double inv_tau;          /* 1 / motor time constant, 1/s */
    double max_speed;        /* rad/s */
    double max_force;        /* thrust of one rotor at max_speed, N */
    double mix[4][4];        /* [T, tau_x, tau_y, tau_z] = M f */
    double roll_pitch[4][2]; /* rotor force per unit tau_x, tau_y, 1/m */
    double yaw[4];           /* rotor force per unit tau_z, 1/m */
} PlantRotors;

/* plant.dynamics.RigidBody */
typedef struct {
    double inv_mass;   /* 1/kg */
    double g;          /* m/s^2 */
    double jx, jy, jz; /* principal inertia, kg m^2 */
} PlantBody;

/* plant.control.Controller */
typedef struct {
    double mass;            /* kg */
    double inertia[3];      /* kg m^2 */
    double g;               /* m/s^2 */
    double tan_tilt;        /* tan of the tilt limit */
    double thrust_range[2]; /* vertical thrust limits, N */
    double kp, kv, ki;      /* position gains, 1/s^2, 1/s, 1/s^3 */
    double k_att[3];        /* attitude gains, 1/s^2 */
    double k_rate[3];       /* rate gains, 1/s */
    double integral_max;    /* anti-windup limit of the position integral, m s */
} PlantController;

/* plant.guidance.Waypoint */
typedef struct {
    double position[3]; /* ground ENU, m */
    double heading;     /* rad */
    double hold;        /* s */
} PlantWaypoint;

/* plant.guidance.GuidanceLimits */
typedef struct {
    double speed, accel;         /* m/s, m/s^2 */
    double yaw_rate, yaw_accel;  /* rad/s, rad/s^2 */
} PlantGuidanceLimits;

/* plant.guidance.ArrivalTolerance */
typedef struct {
    double distance, speed, heading; /* m, m/s, rad */
} PlantArrivalTolerance;

/* plant.guidance.Guidance (its constant part) */
typedef struct {
    PlantWaypoint waypoints[PLANT_MAX_WAYPOINTS];
    int count; /* waypoints used, >= 1 */
    PlantGuidanceLimits limits;
    PlantArrivalTolerance tolerance;
} PlantGuidance;

/* plant.disturbances.DisturbanceParams */
typedef struct {
    double force_std, force_time;   /* N, s */
    double torque_std, torque_time; /* N m, s */
} PlantGusts;

/* plant.sensors.SensorModel */
typedef struct {
    bool noise;
    double g;          /* m/s^2 */
    double mag_ref[3]; /* m_g, ground ENU, uT */
    double density;    /* gyro noise density, rad/s/sqrt(Hz) */
    double drift;      /* bias random-walk density, rad/s^2/sqrt(Hz) */
    double acc_std;    /* m/s^2 */
    double mag_std;    /* uT */
} PlantSensors;

typedef struct {
    PlantRotors rotors;
    PlantBody body;
    PlantController controller;
    PlantGuidance guidance;
    bool disturbances; /* false: no gusts (and no gust draws) */
    PlantGusts gusts;
    PlantSensors sensors;
} PlantParams;

/* plant.guidance.Guidance.get_state() */
typedef struct {
    int index; /* current waypoint */
    bool arrived;
    double hold_elapsed; /* s */
    double ref_pos[3], ref_vel[3], ref_acc[3]; /* ground ENU, m, m/s, m/s^2 */
    double ref_heading, ref_heading_rate, ref_heading_accel; /* rad, rad/s, rad/s^2 */
} PlantGuidanceState;

/* plant.simulator.ReferenceCore.get_state() */
typedef struct {
    double time; /* s */
    double x[PLANT_STATE_SIZE];
    PlantGuidanceState guidance;
    double integral[3];    /* controller's position-error integral, m s */
    double disturbance[6]; /* force (N, ground), torque (N m, body) */
    double bias[3];        /* true gyro bias, rad/s */
    double sample[PLANT_OUTPUTS];
} PlantState;

/* sizeof of the two records: the loader checks them against its ctypes mirrors. */
size_t plant_params_size(void);
size_t plant_state_size(void);

/*
 * Advance by h seconds in `substeps` equal substeps, then draw the sensor sample at
 * the new time into s->sample (ReferenceCore.advance). `normals` holds
 * PLANT_GUST_DRAWS per substep when p->disturbances, then PLANT_SAMPLE_DRAWS when
 * p->sensors.noise, in that order; it may be NULL when neither is on.
 */
void plant_advance(const PlantParams *p, PlantState *s, double h, int substeps,
                   const double *normals);

/*
 * `steps` calls of plant_advance with the same h and substeps, each taking its
 * normals after the previous one's; rows[k * PLANT_OUTPUTS ...] receives the sample
 * of step k (ReferenceCore.run).
 */
void plant_run(const PlantParams *p, PlantState *s, double h, int substeps, int steps,
               const double *normals, double *rows);

#endif
