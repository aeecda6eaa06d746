/*
 * Initial alignment from one accelerometer and one magnetometer sample in C99:
 * the twin of estimator/alignment.py (TRIAD, Black 1964; Shuster & Oh 1981,
 * gravity the primary direction).
 *
 * Vectors as in model.h: samples in body axes (any unit), the field reference
 * in ground axes (ENU); angles in rad. C99, libm only; no allocation, no globals.
 */
#ifndef EST_ALIGNMENT_H
#define EST_ALIGNMENT_H

/*
 * alignment.triad: Euler angles 1-2-3 (rad, canonical) of the attitude that
 * maps e3 to the direction of acc and the unit reference n (ENU) near mag.
 */
void est_triad(const double acc[3], const double mag[3], const double n[3], double euler[3]);

/*
 * alignment.reference_from_data: the field m_g (ENU, the magnetometer's unit)
 * seen in one pair of samples: magnitude |mag|, the dip of mag below the plane
 * normal to acc, its horizontal part along +y (north).
 */
void est_reference_from_data(const double acc[3], const double mag[3], double m_g[3]);

#endif
