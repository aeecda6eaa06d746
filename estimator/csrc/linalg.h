/*
 * Small dense linear algebra for the estimator's C core: matrices of at most
 * EST_LA_MAX rows and columns (the 6 x 6 covariance, 3 x 3 rotations, the
 * 6 x m gains and m x 7 right-hand sides with m <= 3).
 *
 * Every matrix is a row-major array of doubles: entry (i, j) of an r x c matrix
 * `a` is a[i * c + j]. Outputs may alias inputs (each function works in a local
 * fixed-size buffer and copies at the end). Sums run over the inner index in
 * increasing order, starting from the first product (the order of numpy's
 * element-wise code; BLAS, which numpy's `@` calls, may group and fuse
 * differently, so products agree with numpy to a few units in the last place).
 *
 * C99, libm only; no allocation and no globals.
 */
#ifndef EST_LINALG_H
#define EST_LINALG_H

#define EST_LA_MAX 7 /* largest dimension handled (6 states + one column for nu) */

/* Return codes shared by the whole core (estimator/csrc/filters.h re-exports them). */
#define EST_OK 0
#define EST_NOT_POSITIVE_DEFINITE 1 /* Cholesky met a pivot <= 0 (or NaN) */
#define EST_BAD_ARGUMENT 2          /* a size, kind, dt or count outside its range */

/* out (n x m) = a (n x k) b (k x m)                                        [numpy: a @ b] */
void est_la_mul(int n, int k, int m, const double *a, const double *b, double *out);

/* out (n x m) = a (n x k) b' with b (m x k)                              [numpy: a @ b.T] */
void est_la_mul_bt(int n, int k, int m, const double *a, const double *b, double *out);

/* out (n x m) = a' b with a (k x n), b (k x m)                           [numpy: a.T @ b] */
void est_la_mul_at(int n, int k, int m, const double *a, const double *b, double *out);

/* out (n x n) = a (n x k) p (k x k) a'                            [numpy: a @ p @ a.T] */
void est_la_sandwich(int n, int k, const double *a, const double *p, double *out);

/* out (m x n) = a' for a (n x m)                                            [numpy: a.T] */
void est_la_transpose(int n, int m, const double *a, double *out);

/* out (n) = a (n x k) v (k)                                               [numpy: a @ v] */
void est_la_mul_vec(int n, int k, const double *a, const double *v, double *out);

/* a (n x n) <- (a + a') / 2                              [estimator.base.symmetrize] */
void est_la_symmetrize(int n, double *a);

/*
 * Lower-triangular l (n x n, zeros above the diagonal) with l l' = a, from the
 * lower triangle of a (numpy.linalg.cholesky). Returns EST_OK, or
 * EST_NOT_POSITIVE_DEFINITE when a pivot is not > 0 (l is then unspecified).
 */
int est_la_cholesky(int n, const double *a, double *l);

/* x (n x m) with l x = b, l lower triangular (n x n)             [forward substitution] */
void est_la_solve_lower(int n, int m, const double *l, const double *b, double *x);

/* x (n x m) with l' x = b, l lower triangular (n x n)               [back substitution] */
void est_la_solve_lower_t(int n, int m, const double *l, const double *b, double *x);

/*
 * x (n x m) with a x = b for a symmetric positive definite a (n x n), by
 * Cholesky (only the lower triangle of a is read)        [numpy.linalg.solve(a, b)].
 * Returns EST_OK or EST_NOT_POSITIVE_DEFINITE (x untouched).
 */
int est_la_solve_spd(int n, int m, const double *a, const double *b, double *x);

/*
 * Eigen-decomposition of a symmetric a (n x n) by cyclic Jacobi rotations:
 * a = V diag(w) V', eigenvalues w ascending, eigenvectors the columns of V
 * (numpy.linalg.eigh up to the signs of the columns, and the basis within a
 * repeated eigenvalue). Returns EST_OK, or EST_NOT_POSITIVE_DEFINITE if the
 * sweeps did not converge (NaN entries).
 */
int est_la_symmetric_eigen(int n, const double *a, double *w, double *V);

#endif
