/*
 * Seeded standard normals (normals.h), as estimator/normals.py draws them.
 */
#include "normals.h"

#include <math.h>

#define TWO_PI (2.0 * 3.141592653589793) /* normals._TWO_PI = 2.0 * np.pi */
#define TWO_TO_MINUS_53 (1.0 / 9007199254740992.0)

size_t est_normals_size(void) { return sizeof(EstNormals); }

/* splitmix64: z = seed + (counter + 1) gamma, then the finaliser (unsigned: modulo 2^64). */
uint64_t est_splitmix64(uint64_t seed, uint64_t counter)
{
    uint64_t z = seed + (counter + 1u) * EST_NORMALS_GAMMA;
    z = (z ^ (z >> 30)) * EST_NORMALS_M1;
    z = (z ^ (z >> 27)) * EST_NORMALS_M2;
    return z ^ (z >> 31);
}

/* uniforms: (bits >> 11 as float64 + 0.5) * 2^-53, exact (53 bits). */
double est_uniform(uint64_t seed, uint64_t index)
{
    return ((double)(est_splitmix64(seed, index) >> 11) + 0.5) * TWO_TO_MINUS_53;
}

void est_normals_init(EstNormals *normals, uint64_t seed)
{
    normals->seed = seed;
    normals->drawn = 0;
}

/* Normals.draw: np.sqrt(-2.0 * np.log(u[0::2])) * np.cos(_TWO_PI * u[1::2]) of normal j. */
double est_normals_next(EstNormals *normals)
{
    uint64_t first = 2u * normals->drawn;
    double u = est_uniform(normals->seed, first);
    double v = est_uniform(normals->seed, first + 1u);
    normals->drawn += 1u;
    return sqrt(-2.0 * log(u)) * cos(TWO_PI * v);
}

void est_normals_draw(EstNormals *normals, size_t count, double *out)
{
    size_t i;
    for (i = 0; i < count; i++) {
        out[i] = est_normals_next(normals);
    }
}
