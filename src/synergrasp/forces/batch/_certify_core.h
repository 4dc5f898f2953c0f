/* The certificate quantities of one fast-path iterate (see _certify.c for the layout and the
 * outputs): shared by _certify.c (gfo_certificates) and _ipm.c (solve_single, which assembles,
 * solves and certifies in one call).  Included, not linked: the two extensions are separate
 * modules. */
#ifndef SG_CERTIFY_CORE_H
#define SG_CERTIFY_CORE_H

#include <math.h>
#include <stdint.h>

/* Columns of G^T z summed together in certify (a stack block; any size gives the same sums). */
#define CERTIFY_COLS 16

/* t[r] = sum_j A[r * ld + j] v[j] for the four rows r = 0..3 of A, each sum in column order
 * (four independent chains: the same sums as one row at a time, bit for bit).  The four-row
 * products of certify and of _ipm.c's gemv and solve_single. */
#if defined(__GNUC__)
static inline __attribute__((always_inline))
#else
static inline
#endif
void rows4_dot(const double *A, long ld, const double *v, long n, double t[4]) {
    const double *a0 = A, *a1 = a0 + ld, *a2 = a1 + ld, *a3 = a2 + ld;
    double t0 = 0.0, t1 = 0.0, t2 = 0.0, t3 = 0.0;
    for (long j = 0; j < n; j++) {
        double vj = v[j];
        t0 += a0[j] * vj;
        t1 += a1[j] * vj;
        t2 += a2[j] * vj;
        t3 += a3[j] * vj;
    }
    t[0] = t0, t[1] = t1, t[2] = t2, t[3] = t3;
}

/* The kernels' level of the including module (_ipm.c sets it at import: 2 with AVX-512);
 * 0 (the default, _certify.c's) runs the scalar sums only. */
static int certify_isa = 0;

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define CERTIFY_AVX512 __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl")))

/* Rows a0 .. a0 + 3 (those below ne; the others 0) by nv vectors of eight columns from b0 of
 * E^T E, E (nf, ne), into acc (4, 32): each entry 0.0 + E_0a E_0b + E_1a E_1b + ... in row
 * order, a multiplication then an addition (certify's sums, bit for bit). */
CERTIFY_AVX512 static inline __attribute__((always_inline)) void orth_tile_512(
    const double *E, long nf, long ne, long a0, long b0, double *acc, const int nv) {
    __m512d t[4][4];
    __mmask8 mk[4];
    for (int v = 0; v < nv; v++) {
        long cnt = ne - b0 - 8 * v;
        mk[v] = (__mmask8)(cnt >= 8 ? 0xffu : cnt <= 0 ? 0u : (1u << cnt) - 1u);
        for (int r = 0; r < 4; r++) t[r][v] = _mm512_setzero_pd();
    }
    for (long i = 0; i < nf; i++) {
        const double *ei = E + i * ne;
        __m512d eb[4];
        for (int v = 0; v < nv; v++) eb[v] = _mm512_maskz_loadu_pd(mk[v], ei + b0 + 8 * v);
        for (int r = 0; r < 4; r++) {
            __m512d ea = _mm512_set1_pd(a0 + r < ne ? ei[a0 + r] : 0.0);
            for (int v = 0; v < nv; v++) t[r][v] = _mm512_add_pd(t[r][v], _mm512_mul_pd(ea, eb[v]));
        }
    }
    for (int r = 0; r < 4; r++)
        for (int v = 0; v < nv; v++) _mm512_storeu_pd(acc + r * 32 + 8 * v, t[r][v]);
}

/* max |E^T E - I| over the upper triangle with AVX-512 tiles (4 rows by 32 columns): certify's
 * entries bit for bit, and their maximum, which does not depend on the order while none is
 * NaN; 0 (certify then runs its scalar loop, whose last NaN is the one kept) where one is. */
CERTIFY_AVX512 static int orth_512(const double *E, long nf, long ne, double *orth) {
    double acc[4 * 32], o = 0.0;
    for (long a0 = 0; a0 < ne; a0 += 4)
        for (long b0 = a0; b0 < ne; b0 += 32) {
            long w = ne - b0;
            if (w > 24) orth_tile_512(E, nf, ne, a0, b0, acc, 4);
            else if (w > 16) orth_tile_512(E, nf, ne, a0, b0, acc, 3);
            else if (w > 8) orth_tile_512(E, nf, ne, a0, b0, acc, 2);
            else orth_tile_512(E, nf, ne, a0, b0, acc, 1);
            long bend = ne < b0 + 32 ? ne : b0 + 32;
            for (long a = a0; a < a0 + 4 && a < ne; a++)
                for (long b = a > b0 ? a : b0; b < bend; b++) {
                    double d = fabs(acc[(a - a0) * 32 + (b - b0)] - (a == b ? 1.0 : 0.0));
                    if (isnan(d)) return 0;
                    if (d > o) o = d;
                }
        }
    *orth = o;
    return 1;
}
#endif

/* certify's orthonormality residual by the AVX-512 tiles where certify_isa allows: 1 with
 * *orth set, 0 for the scalar loop. */
static inline int orth_wide(const double *E, long nf, long ne, double *orth) {
#if defined(__GNUC__) && defined(__x86_64__)
    if (certify_isa >= 2 && ne >= 16) return orth_512(E, nf, ne, orth); /* slower below */
#endif
    (void)E, (void)nf, (void)ne, (void)orth;
    return 0;
}

static void certify(const double *G, const double *h, const double *c, const double *x,
                    const double *z, const double *E, const double *f0, const int64_t *q,
                    const int64_t *spec, long m, long nx, long nf, long ne, long nq, double *s,
                    double *f, double *out) {
    const long l = (long)spec[0], n_free = (long)spec[1], k = (long)spec[2];
    const long tau_lo = (long)spec[3], tau_hi = (long)spec[4];
    const long csoc_lo = (long)spec[5], csoc_hi = (long)spec[6];
    const long fmax_lo = (long)spec[7], fmax_hi = (long)spec[8];
    int finite = 1; /* a non-finite iterate is never in the cone (out[7] = 0) */
    long i4 = 0;
    for (; i4 + 4 <= m; i4 += 4) { /* four rows' sums at a time, each in column order */
        double a[4];
        rows4_dot(G + i4 * nx, nx, x, nx, a);
        for (int r = 0; r < 4; r++) s[i4 + r] = h[i4 + r] - a[r];
    }
    for (; i4 < m; i4++) {
        double acc = 0.0;
        for (long j = 0; j < nx; j++) acc += G[i4 * nx + j] * x[j];
        s[i4] = h[i4] - acc;
    }
    for (long i = 0; i < m; i++)
        if (!isfinite(s[i]) || !isfinite(z[i])) finite = 0;
    double viol = -INFINITY, margin = INFINITY, excess = -INFINITY, tau = -INFINITY;
    int in_cone = 1;
    for (long i = 0; i < l; i++)
        if (!(z[i] >= 0.0)) in_cone = 0;
    for (long i = 0; i < n_free; i++)
        if (-s[i] > viol) viol = -s[i];
    for (long i = n_free; i < n_free + k; i++)
        if (s[i] < margin) margin = s[i];
    for (long i = tau_lo; i < tau_hi; i++)
        if (-s[i] > tau) tau = -s[i];
    long r = l;
    for (long j = 0; j < nq; j++) {
        long n = (long)q[j];
        double ss = 0.0, zz = 0.0;
        for (long i = r + 1; i < r + n; i++) {
            ss += s[i] * s[i];
            zz += z[i] * z[i];
        }
        double res = sqrt(ss) - s[r];
        if (!(sqrt(zz) <= z[r])) in_cone = 0;
        if (j >= csoc_lo && j < csoc_hi && res > viol) viol = res;
        if (j >= fmax_lo && j < fmax_hi && res > excess) excess = res;
        r += n;
    }
    double hz = 0.0, rr = 0.0, xx = 0.0;
    for (long i = 0; i < m; i++) hz += h[i] * z[i];
    /* (G^T z)_j summed in row order, CERTIFY_COLS columns at a time (row by row over a block
     * of columns: independent chains instead of one strided chain per column), then + c_j */
    for (long j0 = 0; j0 < nx; j0 += CERTIFY_COLS) {
        long nb = nx - j0 < CERTIFY_COLS ? nx - j0 : CERTIFY_COLS;
        double acc[CERTIFY_COLS];
        for (long b = 0; b < nb; b++) acc[b] = 0.0;
        for (long i = 0; i < m; i++) {
            const double *gi = G + i * nx + j0;
            double zi = z[i];
            for (long b = 0; b < nb; b++) acc[b] += gi[b] * zi;
        }
        for (long b = 0; b < nb; b++) {
            long j = j0 + b;
            double a = acc[b] + c[j];
            rr += a * a;
            xx += x[j] * x[j];
            if (!isfinite(x[j])) finite = 0;
        }
    }
    double fmax = 0.0, ff = 0.0;
    long r4 = 0;
    for (; r4 + 4 <= nf; r4 += 4) { /* f = f0 + E y, four rows' sums at a time */
        double a[4];
        rows4_dot(E + r4 * ne, ne, x, ne, a);
        for (int r = 0; r < 4; r++) f[r4 + r] = f0[r4 + r] + a[r];
    }
    for (; r4 < nf; r4++) {
        double acc = 0.0;
        for (long j = 0; j < ne; j++) acc += E[r4 * ne + j] * x[j];
        f[r4] = f0[r4] + acc;
    }
    for (long i = 0; i < nf; i++) {
        double a = fabs(f[i]);
        if (a > fmax || isnan(a)) fmax = a;
        ff += f[i] * f[i];
    }
    out[0] = viol, out[1] = margin, out[2] = excess, out[3] = tau;
    out[4] = hz, out[5] = sqrt(rr), out[6] = sqrt(xx), out[7] = (in_cone && finite) ? 1.0 : 0.0;
    out[8] = fmax, out[9] = sqrt(ff);
    double orth = 0.0;
    if (spec[9] != 0 && !orth_wide(E, nf, ne, &orth))
        for (long a = 0; a < ne; a++) {
            long b = a;
            for (; b + 4 <= ne; b += 4) { /* four columns' sums at a time, each in row order */
                double acc[4] = {0.0, 0.0, 0.0, 0.0};
                for (long i = 0; i < nf; i++) {
                    double ea = E[i * ne + a];
                    const double *eb = E + i * ne + b;
                    acc[0] += ea * eb[0];
                    acc[1] += ea * eb[1];
                    acc[2] += ea * eb[2];
                    acc[3] += ea * eb[3];
                }
                for (int u = 0; u < 4; u++) {
                    double d = fabs(acc[u] - (a == b + u ? 1.0 : 0.0));
                    if (d > orth || isnan(d)) orth = d;
                }
            }
            for (; b < ne; b++) {
                double acc = 0.0;
                for (long i = 0; i < nf; i++) acc += E[i * ne + a] * E[i * ne + b];
                double d = fabs(acc - (a == b ? 1.0 : 0.0));
                if (d > orth || isnan(d)) orth = d;
            }
        }
    out[10] = orth;
}

/* Whether spec (10,) and q (nq,) describe m rows: l + sum(q) == m, every cone >= 1 row and
 * every row group of spec inside its part of the program. */
static int certify_spec_ok(const int64_t *spec, const int64_t *q, long nq, long m) {
    int64_t sum = spec[0];
    for (long j = 0; j < nq; j++) {
        if (q[j] < 1) return 0;
        sum += q[j];
    }
    int rows_ok = spec[0] >= 0 && spec[1] >= 0 && spec[2] >= 0 && spec[1] + spec[2] <= spec[0];
    rows_ok = rows_ok && spec[3] >= 0 && spec[3] <= spec[4] && spec[4] <= spec[0];
    rows_ok = rows_ok && spec[5] >= 0 && spec[5] <= spec[6] && spec[6] <= nq;
    rows_ok = rows_ok && spec[7] >= 0 && spec[7] <= spec[8] && spec[8] <= nq;
    return rows_ok && sum == m;
}

#endif
