/*
 * Small dense linear algebra (linalg.h): products, Cholesky, triangular and
 * SPD solves, all on row-major arrays of at most EST_LA_MAX x EST_LA_MAX.
 */
#include "linalg.h"

#include <math.h>
#include <string.h>

#define CELLS (EST_LA_MAX * EST_LA_MAX)

/*
 * t (n x m) = sum over r < k of a(i, r) b(r, j), with a(i, r) at a[i * ai + r * ar]
 * and b(r, j) at b[j * bj + r * br]: the one product loop of est_la_mul, _bt and _at.
 * A macro so that the sizes the filters use most (6 x 6 covariances, 3 x 3
 * rotations) expand with constant bounds the compiler unrolls; the sums and their
 * order are those of the general case, so every size rounds the same.
 */
#define PRODUCT(n, k, m, ai, ar, bj, br)                                   \
    for (i = 0; i < (n); i++) {                                            \
        for (j = 0; j < (m); j++) {                                        \
            double s = a[i * (ai)] * b[j * (bj)];                          \
            for (r = 1; r < (k); r++) {                                    \
                s += a[i * (ai) + r * (ar)] * b[j * (bj) + r * (br)];      \
            }                                                              \
            t[i * (m) + j] = s;                                            \
        }                                                                  \
    }

void est_la_mul(int n, int k, int m, const double *a, const double *b, double *out)
{
    double t[CELLS];
    int i, j, r;
    if (n == 6 && k == 6 && m == 6) {
        PRODUCT(6, 6, 6, 6, 1, 1, 6)
    } else if (n == 3 && k == 3 && m == 3) {
        PRODUCT(3, 3, 3, 3, 1, 1, 3)
    } else {
        PRODUCT(n, k, m, k, 1, 1, m)
    }
    memcpy(out, t, sizeof(double) * (size_t)(n * m));
}

void est_la_mul_bt(int n, int k, int m, const double *a, const double *b, double *out)
{
    double t[CELLS];
    int i, j, r;
    if (n == 6 && k == 6 && m == 6) {
        PRODUCT(6, 6, 6, 6, 1, 6, 1)
    } else if (n == 3 && k == 3 && m == 3) {
        PRODUCT(3, 3, 3, 3, 1, 3, 1)
    } else {
        PRODUCT(n, k, m, k, 1, k, 1)
    }
    memcpy(out, t, sizeof(double) * (size_t)(n * m));
}

void est_la_mul_at(int n, int k, int m, const double *a, const double *b, double *out)
{
    double t[CELLS];
    int i, j, r;
    PRODUCT(n, k, m, 1, n, 1, m)
    memcpy(out, t, sizeof(double) * (size_t)(n * m));
}

void est_la_sandwich(int n, int k, const double *a, const double *p, double *out)
{
    double t[CELLS];
    est_la_mul(n, k, k, a, p, t);
    est_la_mul_bt(n, k, n, t, a, out);
}

void est_la_transpose(int n, int m, const double *a, double *out)
{
    double t[CELLS];
    int i, j;
    for (i = 0; i < n; i++) {
        for (j = 0; j < m; j++) {
            t[j * n + i] = a[i * m + j];
        }
    }
    memcpy(out, t, sizeof(double) * (size_t)(n * m));
}

void est_la_mul_vec(int n, int k, const double *a, const double *v, double *out)
{
    double t[EST_LA_MAX];
    int i, r;
    for (i = 0; i < n; i++) {
        double s = a[i * k] * v[0];
        for (r = 1; r < k; r++) {
            s += a[i * k + r] * v[r];
        }
        t[i] = s;
    }
    memcpy(out, t, sizeof(double) * (size_t)n);
}

void est_la_symmetrize(int n, double *a)
{
    int i, j;
    for (i = 0; i < n; i++) {
        for (j = i + 1; j < n; j++) {
            double s = 0.5 * (a[i * n + j] + a[j * n + i]);
            a[i * n + j] = s;
            a[j * n + i] = s;
        }
    }
}

int est_la_cholesky(int n, const double *a, double *l)
{
    double t[CELLS];
    int i, j, r;
    for (j = 0; j < n; j++) {
        double d = a[j * n + j];
        for (r = 0; r < j; r++) {
            d -= t[j * n + r] * t[j * n + r];
        }
        if (!(d > 0.0)) {
            return EST_NOT_POSITIVE_DEFINITE;
        }
        d = sqrt(d);
        t[j * n + j] = d;
        for (i = j + 1; i < n; i++) {
            double s = a[i * n + j];
            for (r = 0; r < j; r++) {
                s -= t[i * n + r] * t[j * n + r];
            }
            t[i * n + j] = s / d;
        }
        for (i = 0; i < j; i++) {
            t[i * n + j] = 0.0;
        }
    }
    memcpy(l, t, sizeof(double) * (size_t)(n * n));
    return EST_OK;
}

void est_la_solve_lower(int n, int m, const double *l, const double *b, double *x)
{
    double t[CELLS];
    int i, j, r;
    for (j = 0; j < m; j++) {
        for (i = 0; i < n; i++) {
            double s = b[i * m + j];
            for (r = 0; r < i; r++) {
                s -= l[i * n + r] * t[r * m + j];
            }
            t[i * m + j] = s / l[i * n + i];
        }
    }
    memcpy(x, t, sizeof(double) * (size_t)(n * m));
}

void est_la_solve_lower_t(int n, int m, const double *l, const double *b, double *x)
{
    double t[CELLS];
    int i, j, r;
    for (j = 0; j < m; j++) {
        for (i = n - 1; i >= 0; i--) {
            double s = b[i * m + j];
            for (r = i + 1; r < n; r++) {
                s -= l[r * n + i] * t[r * m + j];
            }
            t[i * m + j] = s / l[i * n + i];
        }
    }
    memcpy(x, t, sizeof(double) * (size_t)(n * m));
}

int est_la_solve_spd(int n, int m, const double *a, const double *b, double *x)
{
    double l[CELLS], z[CELLS];
    if (est_la_cholesky(n, a, l) != EST_OK) {
        return EST_NOT_POSITIVE_DEFINITE;
    }
    est_la_solve_lower(n, m, l, b, z);
    est_la_solve_lower_t(n, m, l, z, x);
    return EST_OK;
}

/* One cyclic Jacobi rotation in the (p, q) plane: a <- J' a J, v <- v J, a_pq -> 0
 * (Golub & Van Loan, sym.schur2). */
static void jacobi_rotate(int n, double *a, double *v, int p, int q)
{
    double apq = a[p * n + q], tau, t, c, s;
    int k;
    tau = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
    t = (tau >= 0.0 ? 1.0 : -1.0) / (fabs(tau) + sqrt(1.0 + tau * tau));
    c = 1.0 / sqrt(1.0 + t * t);
    s = t * c;
    for (k = 0; k < n; k++) {
        double akp = a[k * n + p], akq = a[k * n + q];
        a[k * n + p] = c * akp - s * akq;
        a[k * n + q] = s * akp + c * akq;
    }
    for (k = 0; k < n; k++) {
        double apk = a[p * n + k], aqk = a[q * n + k];
        a[p * n + k] = c * apk - s * aqk;
        a[q * n + k] = s * apk + c * aqk;
    }
    for (k = 0; k < n; k++) {
        double vkp = v[k * n + p], vkq = v[k * n + q];
        v[k * n + p] = c * vkp - s * vkq;
        v[k * n + q] = s * vkp + c * vkq;
    }
    a[p * n + q] = 0.0;
    a[q * n + p] = 0.0;
}

int est_la_symmetric_eigen(int n, const double *a, double *w, double *V)
{
    double t[CELLS], v[CELLS], values[EST_LA_MAX];
    int order[EST_LA_MAX], i, j, p, q, sweep;
    memcpy(t, a, sizeof(double) * (size_t)(n * n));
    for (i = 0; i < n * n; i++) {
        v[i] = i % (n + 1) == 0 ? 1.0 : 0.0;
    }
    for (sweep = 0; sweep < 100; sweep++) {
        double off = 0.0, diagonal = 0.0;
        for (p = 0; p < n; p++) {
            diagonal += t[p * n + p] * t[p * n + p];
            for (q = p + 1; q < n; q++) {
                off += t[p * n + q] * t[p * n + q];
            }
        }
        if (!(off > 1e-36 * diagonal)) { /* converged (relative 1e-18), or NaN */
            break;
        }
        for (p = 0; p < n; p++) {
            for (q = p + 1; q < n; q++) {
                if (t[p * n + q] != 0.0) {
                    jacobi_rotate(n, t, v, p, q);
                }
            }
        }
    }
    for (i = 0; i < n; i++) {
        values[i] = t[i * n + i];
        order[i] = i;
        if (!(values[i] == values[i])) {
            return EST_NOT_POSITIVE_DEFINITE; /* NaN */
        }
    }
    for (i = 1; i < n; i++) { /* insertion sort, ascending */
        int k = order[i];
        for (j = i; j > 0 && values[order[j - 1]] > values[k]; j--) {
            order[j] = order[j - 1];
        }
        order[j] = k;
    }
    for (j = 0; j < n; j++) {
        w[j] = values[order[j]];
        for (i = 0; i < n; i++) {
            V[i * n + j] = v[i * n + order[j]];
        }
    }
    return sweep < 100 ? EST_OK : EST_NOT_POSITIVE_DEFINITE;
}
