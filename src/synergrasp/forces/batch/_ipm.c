/* The compiled interior-point method of synergrasp.forces.batch.ipm, in C99.
 *
 * Every instance of a batch is a cone program  min c^T x  s.t.  G x + s = h,  s in K,  with
 * K = R^l_+ x Q^q[0] x Q^q[1] x ... (see the Python module ipm.py for the method, its settings
 * and its statuses; this file is its implementation, built at install time by setuptools).
 *
 * Layout: G (B, m, nx), h (B, m), x (B, nx), s (B, m), z (B, m) are C-contiguous doubles;
 * q (nsoc,) int64; status (B,) int8; iters (B,) int32.  The instances are independent: a batch
 * is shared out GRAIN instances at a time over threads (pthreads), each with its own workspace,
 * so the result of an instance does not depend on the number of threads.
 *
 * Floating point: no -ffast-math and no contraction (-ffp-contract=off in setup.py), every sum
 * is accumulated in a fixed order (index order; the back substitution from the last row up),
 * so vectorised and scalar code give the same bits; a division by zero gives inf/nan, which
 * the driver detects and reports as a status (never a trap: the default IEEE environment).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../../_stamp.h"    /* sg_stamped: the build stamp */
#include "_certify_core.h" /* certify: the fast path's certificates, for solve_single */

#define CONVERGED 1
#define INACCURATE 2
#define INFEASIBLE 3
#define MAX_ITER 0
#define ZERO_PIVOT (-2)
#define NOT_INTERIOR (-3)
#define NON_FINITE (-4)
#define NO_MEMORY (-6)

/* Least trusted normalised product s^T z / sqrt(det s det z) (cone_algebra.py). */
#define MIN_NORMALISED_PRODUCT 0.5

/* Iterative refinement (ipm.py, "Why the refinement"): the round-off it corrects only stalls
 * the method near the optimum, so the corrector's Newton solve (the step taken) is refined
 * `refine` times once every residual and the gap are within REFINE_NEAR times their
 * tolerances, and CLOSE_REFINE * refine times within 100 times (the last iterations, where
 * the scaling is worst conditioned); the predictor (only its step length and second-order
 * term are used) and the early iterations are not refined. */
#define REFINE_NEAR 1e4
#define CLOSE_REFINE 3

/* A routine on one cone block, inlined into each call so that the calls with the constant
 * n = 3 (every friction cone) are compiled with their loops unrolled: the same operations in
 * the same order as the generic ones. */
#if defined(__GNUC__)
#define CONE_INLINE static inline __attribute__((always_inline))
#else
#define CONE_INLINE static inline
#endif
/* `call` (which reads the cone size as n_) with n_ = n, compiled once for the constant 3. */
#define PER_CONE(n, call)       \
    do {                        \
        if ((n) == 3) {         \
            const int n_ = 3;   \
            call;               \
        } else {                \
            const int n_ = (n); \
            call;               \
        }                       \
    } while (0)

/* Which kernels run (the ISA level): 0 for any x86-64 (SSE2), 1 with AVX2, 2 with AVX-512
 * (avx512f, dq, bw, vl): the highest the CPU has, lowered by the environment's
 * SYNERGRASP_NO_AVX512 (to 1) and SYNERGRASP_NO_AVX2 (to 0), which let the tests run every
 * level's kernels on one machine and compare their bits.  Decided once by isa_level() in
 * PyInit__ipm, under the GIL (getenv must not race a thread's putenv), and only read
 * afterwards, with the GIL released too.  Every level performs the same operations in the
 * same order (no fused multiply-add: -ffp-contract=off, and the intrinsics below multiply and
 * add apart; no reassociated sum), on wider vectors over independent entries, so the results
 * are the same bits on every level. */
#if defined(__GNUC__) && defined(__x86_64__)
#define SG_AVX2 1
#include <immintrin.h>
#define SG_AVX2_TARGET __attribute__((target("avx2")))
#if defined(__clang__) /* no prefer-vector-width target option: its vectoriser's own choice */
#define SG_AVX512_TARGET __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl")))
#else
#define SG_AVX512_TARGET \
    __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,prefer-vector-width=512")))
#endif
#endif
static int sg_isa = 0;

/* The void function NAME (PARAMS, ARGS its parameter and argument lists) compiled twice from
 * the always-inlined NAME##_impl, for any x86-64 and with AVX2, beside NAME##_avx512 written
 * apart (explicit AVX-512 code: the same element-wise operations in the same order, so the
 * same bits), chosen at run time by sg_isa. */
#ifdef SG_AVX2
#define SG_ISA_VOID_OWN512(NAME, PARAMS, ARGS)                         \
    static void NAME##_base PARAMS { NAME##_impl ARGS; }               \
    SG_AVX2_TARGET static void NAME##_avx2 PARAMS { NAME##_impl ARGS; } \
    static void NAME PARAMS {                                          \
        if (sg_isa >= 2) NAME##_avx512 ARGS;                           \
        else if (sg_isa == 1) NAME##_avx2 ARGS;                        \
        else NAME##_base ARGS;                                         \
    }
#else
#define SG_ISA_VOID_OWN512(NAME, PARAMS, ARGS) \
    static void NAME PARAMS { NAME##_impl ARGS; }
#endif

/* The void function NAME: NAME##_avx512 where sg_isa allows it and WIDE holds (the program
 * large enough for it to pay), else NAME##_base (both written apart, the same operations). */
#ifdef SG_AVX2
#define SG_AVX512_OR_BASE(NAME, PARAMS, ARGS, WIDE)     \
    static void NAME PARAMS {                           \
        if (sg_isa >= 2 && (WIDE)) NAME##_avx512 ARGS;  \
        else NAME##_base ARGS;                          \
    }
#else
#define SG_AVX512_OR_BASE(NAME, PARAMS, ARGS, WIDE) \
    static void NAME PARAMS { NAME##_base ARGS; }
#endif
/* The AVX-512 kernels run on programs from these sizes: below them (the power grasp's 6
 * contacts, e_s = 8) they measured slower, and the core's clock under 512-bit arithmetic
 * slowed the rest of the solve too (perf: unchanged scalar kernels 5-15% more samples). */
#define SG_CONES_512_FROM 12 /* second-order cones (max_step, apply_w, scaling) */

/* Python's min/max semantics (the first argument unless the second compares less/greater). */
static inline double mn(double a, double b) { return b < a ? b : a; }
static inline double mx(double a, double b) { return b > a ? b : a; }

/* ------------------------------------------------------------------ dense kernels ---- */

/* Lower-triangular L with L L^T = H (n, n; the lower triangle is read), also U = L^T (both
 * row-major, so that each triangular solve below runs along contiguous rows) and the
 * reciprocal pivots dinv = 1 / diag(L); 0 at a pivot <= 0 or NaN.  Right-looking: after
 * column j is scaled, the trailing lower triangle takes the rank-one update - l_j l_j^T,
 * whose inner loop runs along a row of L and a row of U (contiguous, vectorises).  Each
 * entry still receives H_ik - L_i0 L_k0 - L_i1 L_k1 - ... in column order, the sums of the
 * left-looking (dot-product) form; a column is scaled by the reciprocal pivot (one division
 * per column instead of one per entry). */
/* Column j of cholesky: its pivot (0 if <= 0 or NaN) and the column scaled into L and U. */
static inline int chol_column(double *L, double *U, double *dinv, int n, int j) {
    double t = L[j * n + j];
    if (!(t > 0.0)) return 0;
    double p = sqrt(t), r = 1.0 / p;
    L[j * n + j] = p;
    U[j * n + j] = p;
    dinv[j] = r;
    double *col = U + j * n;
    for (int i = j + 1; i < n; i++) {
        double v = L[i * n + j] * r;
        L[i * n + j] = v;
        col[i] = v;
    }
    return 1;
}

/* The trailing update of cholesky's pass over columns j, j + 1 on row `row` of L (columns
 * k0 .. k1, rows c0, c1 of U those columns of L): each entry (L_ik - l0 c0_k) - l1 c1_k. */
CONE_INLINE void chol_update2(double *row, const double *c0, const double *c1, double l0,
                              double l1, int k0, int k1) {
    for (int k = k0; k <= k1; k++) {
        double v = row[k] - l0 * c0[k];
        row[k] = v - l1 * c1[k];
    }
}

#ifdef SG_AVX2
/* chol_update2 eight entries at a time in AVX-512 registers, the last vector masked (its
 * store only: a masked store's data reaches the next pass's loads later than a plain one's),
 * the same operations per entry: the same bits. */
SG_AVX512_TARGET CONE_INLINE void chol_update2_512(double *row, const double *c0,
                                                   const double *c1, double l0, double l1,
                                                   int k0, int k1) {
    __m512d a = _mm512_set1_pd(l0), b = _mm512_set1_pd(l1);
    int k = k0;
    for (; k + 8 <= k1 + 1; k += 8) {
        __m512d v = _mm512_sub_pd(_mm512_loadu_pd(row + k),
                                  _mm512_mul_pd(a, _mm512_loadu_pd(c0 + k)));
        _mm512_storeu_pd(row + k, _mm512_sub_pd(v, _mm512_mul_pd(b, _mm512_loadu_pd(c1 + k))));
    }
    if (k <= k1) {
        __mmask8 mk = (__mmask8)((1u << (k1 - k + 1)) - 1u);
        __m512d v = _mm512_sub_pd(_mm512_maskz_loadu_pd(mk, row + k),
                                  _mm512_mul_pd(a, _mm512_maskz_loadu_pd(mk, c0 + k)));
        v = _mm512_sub_pd(v, _mm512_mul_pd(b, _mm512_maskz_loadu_pd(mk, c1 + k)));
        _mm512_mask_storeu_pd(row + k, mk, v);
    }
}
#endif

/* cholesky with the two-column update UPDATE (chol_update2 or chol_update2_512), compiled
 * with ATTR.  Two columns per pass over the trailing triangle: column j scaled, its update
 * of column j + 1 alone, column j + 1 scaled, then each trailing entry receives
 * (L_ik - L_ij L_kj) - L_i,j+1 L_k,j+1: the two rank-one updates' operations in their order,
 * the trailing rows loaded and stored once instead of twice. */
#define DEFINE_CHOLESKY(NAME, ATTR, UPDATE)                                                   \
    ATTR static int NAME(const double *H, double *L, double *U, double *dinv, int n) {        \
        for (int i = 0; i < n; i++)                                                           \
            for (int k = 0; k <= i; k++) L[i * n + k] = H[i * n + k];                         \
        int j = 0;                                                                            \
        for (; j + 2 <= n; j += 2) {                                                          \
            if (!chol_column(L, U, dinv, n, j)) return 0;                                     \
            const double *c0 = U + j * n, *c1 = U + (j + 1) * n;                              \
            for (int i = j + 1; i < n; i++) L[i * n + j + 1] -= c0[i] * c0[j + 1];            \
            if (!chol_column(L, U, dinv, n, j + 1)) return 0;                                 \
            for (int i = j + 2; i < n; i++) UPDATE(L + i * n, c0, c1, c0[i], c1[i], j + 2, i); \
        }                                                                                     \
        /* an odd n leaves its last column, which updates nothing */                         \
        return j < n ? chol_column(L, U, dinv, n, j) : 1;                                     \
    }
DEFINE_CHOLESKY(cholesky_base, , chol_update2)
#ifdef SG_AVX2
DEFINE_CHOLESKY(cholesky_avx512, SG_AVX512_TARGET, chol_update2_512)
#endif

/* AVX-512 from n = CHOL_512_FROM (n = 27: 1.19 -> 1.07 us, n = 40: 3.0 -> 2.5 us; slower
 * below about 24: n = 9 0.15 -> 0.20 us, the rows too short for its vectors) or scalar; AVX2
 * measured no faster than SSE2.  Either gives the same bits. */
#define CHOL_512_FROM 24
static int cholesky(const double *H, double *L, double *U, double *dinv, int n) {
#ifdef SG_AVX2
    if (sg_isa >= 2 && n >= CHOL_512_FROM) return cholesky_avx512(H, L, U, dinv, n);
#endif
    return cholesky_base(H, L, U, dinv, n);
}

/* x = (L L^T)^-1 b by forward and back substitution, both column-oriented (axpy along a row
 * of U for the forward pass, along a row of L for the backward pass; L, U, dinv from
 * cholesky; x may not alias b).  Forward: each x_i receives b_i - L_i0 x_0 - L_i1 x_1 - ...
 * in column order; backward: x_k receives y_k - L_{n-1,k} x_{n-1} - ... from the last row
 * up. */
static void chol_solve(const double *L, const double *U, const double *dinv, const double *b,
                       double *x, int n) {
    for (int i = 0; i < n; i++) x[i] = b[i];
    int j = 0;
    /* four columns per pass (then two, then one): x_j, x_j+1 (its update by x_j, scaled), ...
     * in registers, then every later x_i receives (((x_i - L_ij x_j) - L_i,j+1 x_j+1) - ...):
     * the column passes' operations in their order, x loaded and stored once instead of four
     * times (e_s = 26: 0.30 -> 0.16 us; compiled for AVX2 or AVX-512 no faster, the loops
     * being short) */
    for (; j + 4 <= n; j += 4) {
        const double *c0 = U + j * n, *c1 = c0 + n, *c2 = c1 + n, *c3 = c2 + n;
        double x0 = x[j] * dinv[j];
        double x1 = (x[j + 1] - c0[j + 1] * x0) * dinv[j + 1];
        double x2 = ((x[j + 2] - c0[j + 2] * x0) - c1[j + 2] * x1) * dinv[j + 2];
        double x3 = (((x[j + 3] - c0[j + 3] * x0) - c1[j + 3] * x1) - c2[j + 3] * x2) * dinv[j + 3];
        x[j] = x0;
        x[j + 1] = x1;
        x[j + 2] = x2;
        x[j + 3] = x3;
        for (int i = j + 4; i < n; i++)
            x[i] = (((x[i] - c0[i] * x0) - c1[i] * x1) - c2[i] * x2) - c3[i] * x3;
    }
    for (; j + 2 <= n; j += 2) {
        const double *c0 = U + j * n, *c1 = c0 + n;
        double x0 = x[j] * dinv[j];
        double x1 = (x[j + 1] - c0[j + 1] * x0) * dinv[j + 1];
        x[j] = x0;
        x[j + 1] = x1;
        for (int i = j + 2; i < n; i++) x[i] = (x[i] - c0[i] * x0) - c1[i] * x1;
    }
    for (; j < n; j++) {
        double xj = x[j] * dinv[j];
        x[j] = xj;
        const double *col = U + j * n;
        for (int i = j + 1; i < n; i++) x[i] -= col[i] * xj;
    }
    int i = n - 1;
    for (; i >= 3; i -= 4) { /* the same, four rows per pass from the last up, then two, one */
        const double *r0 = L + i * n, *r1 = r0 - n, *r2 = r1 - n, *r3 = r2 - n;
        double x0 = x[i] * dinv[i];
        double x1 = (x[i - 1] - r0[i - 1] * x0) * dinv[i - 1];
        double x2 = ((x[i - 2] - r0[i - 2] * x0) - r1[i - 2] * x1) * dinv[i - 2];
        double x3 = (((x[i - 3] - r0[i - 3] * x0) - r1[i - 3] * x1) - r2[i - 3] * x2) * dinv[i - 3];
        x[i] = x0;
        x[i - 1] = x1;
        x[i - 2] = x2;
        x[i - 3] = x3;
        for (int k = 0; k < i - 3; k++)
            x[k] = (((x[k] - r0[k] * x0) - r1[k] * x1) - r2[k] * x2) - r3[k] * x3;
    }
    for (; i >= 1; i -= 2) {
        const double *r0 = L + i * n, *r1 = r0 - n;
        double x0 = x[i] * dinv[i];
        double x1 = (x[i - 1] - r0[i - 1] * x0) * dinv[i - 1];
        x[i] = x0;
        x[i - 1] = x1;
        for (int k = 0; k < i - 1; k++) x[k] = (x[k] - r0[k] * x0) - r1[k] * x1;
    }
    for (; i >= 0; i--) {
        double xi = x[i] * dinv[i];
        x[i] = xi;
        const double *row = L + i * n;
        for (int k = 0; k < i; k++) x[k] -= row[k] * xi;
    }
}

/* out = b + alpha A^T v, A (m, n); out must not alias b or v.  Accumulated row by row (each
 * sum in row order, as a column-by-column loop would; the row loop vectorises), four rows per
 * pass over out (((out_j + a0_j v0) + a1_j v1) + a2_j v2) + a3_j v3: the same sums in the
 * same order, out loaded and stored once per four rows.  (A product G v is gemv below.) */
static void gemv_t(const double *A, const double *v, const double *b, double alpha, double *out,
                   int m, int n) {
    for (int j = 0; j < n; j++) out[j] = 0.0;
    int i = 0;
    for (; i + 4 <= m; i += 4) {
        const double *a0 = A + (size_t)i * n, *a1 = a0 + n, *a2 = a1 + n, *a3 = a2 + n;
        double v0 = v[i], v1 = v[i + 1], v2 = v[i + 2], v3 = v[i + 3];
        for (int j = 0; j < n; j++) {
            double t = out[j] + a0[j] * v0;
            t += a1[j] * v1;
            t += a2[j] * v2;
            out[j] = t + a3[j] * v3;
        }
    }
    for (; i < m; i++) {
        const double *a = A + (size_t)i * n;
        double vi = v[i];
        for (int j = 0; j < n; j++) out[j] += a[j] * vi;
    }
    for (int j = 0; j < n; j++) out[j] = b[j] + alpha * out[j];
}

/* out = b + alpha A v, A (m, n), by row dot products, each summed in column order: the sums
 * of gemv_t on A^T, bit for bit, without forming A^T; four rows' sums at a time, independent
 * chains in one loop (each still in column order).  out must not alias b or v. */
static void gemv(const double *A, const double *v, const double *b, double alpha, double *out,
                 int m, int n) {
    int i = 0;
    for (; i + 4 <= m; i += 4) {
        double t[4];
        rows4_dot(A + (size_t)i * n, n, v, n, t);
        for (int r = 0; r < 4; r++) out[i + r] = b[i + r] + alpha * t[r];
    }
    for (; i < m; i++) {
        const double *a = A + (size_t)i * n;
        double t = 0.0;
        for (int j = 0; j < n; j++) t += a[j] * v[j];
        out[i] = b[i] + alpha * t;
    }
}

/* The register tile of gram_tiles: GRAM_TI rows by GRAM_TJ columns of H. */
#define GRAM_TI 4
#define GRAM_TJ 8  /* the widest tile of gram_tile */
#define GRAM_LD 16 /* ld's multiple: the widest tile of gram_tile_512 (two vectors) */

/* One tile of gram_tiles: rows i0 .. i0 + ti - 1 by columns j0 .. j0 + tj - 1 of H (ti, tj
 * constants after inlining, so that acc stays in registers). */
CONE_INLINE void gram_tile(const double *A, const double *T, double *H, int r, int n, int ld,
                           int nh, int i0, int j0, const int ti, const int tj) {
    double acc[GRAM_TI][GRAM_TJ];
    for (int a = 0; a < ti; a++)
        for (int b = 0; b < tj; b++) {
            int i = i0 + a, j = j0 + b;
            acc[a][b] = i < n && j <= i ? H[i * nh + j] : 0.0;
        }
    for (int p = 0; p < r; p++) {
        const double *ap = A + (size_t)p * ld + i0, *tp = T + (size_t)p * ld + j0;
        for (int a = 0; a < ti; a++) {
            double av = ap[a];
            for (int b = 0; b < tj; b++) acc[a][b] += av * tp[b];
        }
    }
    for (int a = 0; a < ti; a++)
        for (int b = 0; b < tj; b++) {
            int i = i0 + a, j = j0 + b;
            if (i < n && j <= i) H[i * nh + j] = acc[a][b];
        }
}

/* H += the lower triangle of A^T T, A and T (m, n) with row stride ld >= n, H (n, n) with row
 * stride nh, by rank-one updates row by row: each entry summed in row order, the inner loop
 * vectorises; four rows per pass over H, as in gemv_t.  gram (T = A) uses it (the structured
 * rows' B^T (C B) is gram_tiles, the same sums). */
static void gram_acc_ld(const double *A, const double *T, double *H, int m, int n, int ld,
                        int nh) {
    int r = 0;
    for (; r + 4 <= m; r += 4) {
        const double *a0 = A + (size_t)r * ld, *a1 = a0 + ld, *a2 = a1 + ld, *a3 = a2 + ld;
        const double *t0 = T + (size_t)r * ld, *t1 = t0 + ld, *t2 = t1 + ld, *t3 = t2 + ld;
        for (int i = 0; i < n; i++) {
            double b0 = a0[i], b1 = a1[i], b2 = a2[i], b3 = a3[i];
            double *hi = H + i * nh;
            for (int j = 0; j <= i; j++) {
                double t = hi[j] + b0 * t0[j];
                t += b1 * t1[j];
                t += b2 * t2[j];
                hi[j] = t + b3 * t3[j];
            }
        }
    }
    for (; r < m; r++) {
        const double *a = A + (size_t)r * ld, *t = T + (size_t)r * ld;
        for (int i = 0; i < n; i++) {
            double ai = a[i];
            double *hi = H + i * nh;
            for (int j = 0; j <= i; j++) hi[j] += ai * t[j];
        }
    }
}

static void gram_acc(const double *A, const double *T, double *H, int m, int n, int nh) {
    gram_acc_ld(A, T, H, m, n, n, nh);
}

/* The lower triangle of H = A^T A, A (m, n) (all cholesky reads), whose first r0 rows are zero
 * in the last column: those rows' products with it (+-0, added to H's +0) are skipped, the
 * same sums bit for bit. */
static void gram(const double *A, double *H, int m, int n, int r0) {
    memset(H, 0, sizeof(double) * n * n);
    gram_acc_ld(A, A, H, r0, n - 1, n, n);
    gram_acc(A + (size_t)r0 * n, A + (size_t)r0 * n, H, m - r0, n, n);
}

/* ------------------------------------------------------------------ cone algebra ----- */

typedef struct {
    int l, nsoc;
    const int64_t *q;
} Cone;

static inline double soc_det(const double *u, int a, int n) {
    double d = u[a] * u[a];
    for (int i = a + 1; i < a + n; i++) d -= u[i] * u[i];
    return d;
}

/* u += (1 + alpha) e if u is not interior (alpha = most negative eigenvalue). */
static void shift_into_cone(double *u, const Cone *K) {
    double alpha = -1e300;
    for (int i = 0; i < K->l; i++) alpha = mx(alpha, -u[i]);
    int a = K->l;
    for (int k = 0; k < K->nsoc; k++) {
        int n = (int)K->q[k];
        double nrm = 0.0;
        for (int i = a + 1; i < a + n; i++) nrm += u[i] * u[i];
        alpha = mx(alpha, sqrt(nrm) - u[a]);
        a += n;
    }
    if (alpha >= -1e-8) {
        for (int i = 0; i < K->l; i++) u[i] += 1.0 + alpha;
        a = K->l;
        for (int k = 0; k < K->nsoc; k++) {
            u[a] += 1.0 + alpha;
            a += (int)K->q[k];
        }
    }
}

/* Smallest positive root of |u + t du|_J = 0 for one cone block (u interior); 1e300 if none. */
CONE_INLINE double soc_step(const double *u, const double *du, int n) {
    double qa = du[0] * du[0], qb = u[0] * du[0], qc = u[0] * u[0];
    for (int i = 1; i < n; i++) {
        qa -= du[i] * du[i];
        qb -= u[i] * du[i];
        qc -= u[i] * u[i];
    }
    qb *= 2.0;
    /* no positive root where every coefficient is >= 0 and qc > 0: what the roots below give
     * then (1e300), without their square root and divisions */
    if (qa >= 0.0 && qb >= 0.0 && qc > 0.0) return 1e300;
    /* smallest positive root of qa t^2 + qb t + qc (qc > 0) */
    double r = 1e300;
    if (qa == 0.0) {
        if (qb < 0.0) r = -qc / qb;
    } else {
        double disc = qb * qb - 4.0 * qa * qc;
        if (disc >= 0.0) {
            double sq = sqrt(disc);
            double qq = qb >= 0.0 ? -0.5 * (qb + sq) : -0.5 * (qb - sq);
            if (qq != 0.0) {
                double r1 = qq / qa, r2 = qc / qq;
                if (r1 > 0.0) r = mn(r, r1);
                if (r2 > 0.0) r = mn(r, r2);
            }
        }
    }
    return r;
}

/* max_step's orthant rows (from amax = 1e300), in order: the test uses the running amax. */
CONE_INLINE double max_step_orthant(const double *u, const double *du, int l) {
    double amax = 1e300;
    for (int i = 0; i < l; i++)
        if (du[i] < 0.0 && -u[i] > amax * du[i]) amax = mn(amax, -u[i] / du[i]); /* divide rarely */
    return amax;
}

static double max_step_base(const double *u, const double *du, const Cone *K) {
    double amax = max_step_orthant(u, du, K->l);
    int a = K->l;
    for (int k = 0; k < K->nsoc; k++) {
        int n = (int)K->q[k];
        double r;
        PER_CONE(n, r = soc_step(u + a, du + a, n_));
        amax = mn(amax, r);
        a += n;
    }
    return amax;
}

/* out = W v (or W^-1 v); W = eta (2 w w^T - J), W^-1 = (2 J w w^T J - J) / eta. */
CONE_INLINE void apply_w_soc(const double *v, const double *wb, double eta, double *out, int n,
                             int inverse) {
    if (inverse) {
        double t = wb[0] * v[0];
        for (int i = 1; i < n; i++) t -= wb[i] * v[i];
        double e = 1.0 / eta;
        out[0] = e * (2.0 * wb[0] * t - v[0]);
        for (int i = 1; i < n; i++) out[i] = e * (-2.0 * wb[i] * t + v[i]);
    } else {
        double t = 0.0;
        for (int i = 0; i < n; i++) t += wb[i] * v[i];
        out[0] = eta * (2.0 * wb[0] * t - v[0]);
        for (int i = 1; i < n; i++) out[i] = eta * (2.0 * wb[i] * t + v[i]);
    }
}

/* apply_w's orthant rows, and one cone block of n rows at a (eta its cone's). */
CONE_INLINE void apply_w_orthant(const double *v, int l, const double *d, double *out,
                                 int inverse) {
    if (inverse)
        for (int i = 0; i < l; i++) out[i] = v[i] / d[i];
    else
        for (int i = 0; i < l; i++) out[i] = v[i] * d[i];
}
CONE_INLINE void apply_w_block(const double *v, const double *wbar, double eta, double *out,
                               int n, int inverse) {
    if (inverse)
        PER_CONE(n, apply_w_soc(v, wbar, eta, out, n_, 1));
    else
        PER_CONE(n, apply_w_soc(v, wbar, eta, out, n_, 0));
}

static void apply_w_base(const double *v, const Cone *K, const double *d, const double *wbar,
                         const double *eta, double *out, int inverse) {
    apply_w_orthant(v, K->l, d, out, inverse);
    int a = K->l;
    for (int k = 0; k < K->nsoc; k++) {
        int n = (int)K->q[k];
        apply_w_block(v + a, wbar + a, eta[k], out + a, n, inverse);
        a += n;
    }
}

#ifdef SG_AVX2
/* Eight (k <= 8) consecutive three-row cones at p (3k doubles) as the vectors of their rows'
 * first, second and third entries (lane i: cone i; lanes k.. zero), and back. */
SG_AVX512_TARGET CONE_INLINE void cones3_load(const double *p, int k, __m512d *c) {
    int t = 3 * k;
    __mmask8 m0 = (__mmask8)(t >= 8 ? 0xffu : (1u << t) - 1u);
    __mmask8 m1 = (__mmask8)(t >= 16 ? 0xffu : t > 8 ? (1u << (t - 8)) - 1u : 0u);
    __mmask8 m2 = (__mmask8)(t >= 24 ? 0xffu : t > 16 ? (1u << (t - 16)) - 1u : 0u);
    __m512d v0 = _mm512_maskz_loadu_pd(m0, p), v1 = _mm512_maskz_loadu_pd(m1, m1 ? p + 8 : p);
    __m512d v2 = _mm512_maskz_loadu_pd(m2, m2 ? p + 16 : p);
    c[0] = _mm512_permutex2var_pd(
        _mm512_permutex2var_pd(v0, _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 0, 0), v1),
        _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 10, 13), v2);
    c[1] = _mm512_permutex2var_pd(
        _mm512_permutex2var_pd(v0, _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0), v1),
        _mm512_setr_epi64(0, 1, 2, 3, 4, 8, 11, 14), v2);
    c[2] = _mm512_permutex2var_pd(
        _mm512_permutex2var_pd(v0, _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0), v1),
        _mm512_setr_epi64(0, 1, 2, 3, 4, 9, 12, 15), v2);
}

SG_AVX512_TARGET CONE_INLINE void cones3_store(double *p, int k, const __m512d *c) {
    int t = 3 * k;
    __mmask8 m0 = (__mmask8)(t >= 8 ? 0xffu : (1u << t) - 1u);
    __mmask8 m1 = (__mmask8)(t >= 16 ? 0xffu : t > 8 ? (1u << (t - 8)) - 1u : 0u);
    __mmask8 m2 = (__mmask8)(t >= 24 ? 0xffu : t > 16 ? (1u << (t - 16)) - 1u : 0u);
    __m512d o0 = _mm512_permutex2var_pd(
        _mm512_permutex2var_pd(c[0], _mm512_setr_epi64(0, 8, 0, 1, 9, 0, 2, 10), c[1]),
        _mm512_setr_epi64(0, 1, 8, 3, 4, 9, 6, 7), c[2]);
    __m512d o1 = _mm512_permutex2var_pd(
        _mm512_permutex2var_pd(c[0], _mm512_setr_epi64(0, 3, 11, 0, 4, 12, 0, 5), c[1]),
        _mm512_setr_epi64(10, 1, 2, 11, 4, 5, 12, 7), c[2]);
    __m512d o2 = _mm512_permutex2var_pd(
        _mm512_permutex2var_pd(c[0], _mm512_setr_epi64(13, 0, 6, 14, 0, 7, 15, 0), c[1]),
        _mm512_setr_epi64(0, 13, 2, 3, 14, 5, 6, 15), c[2]);
    _mm512_mask_storeu_pd(p, m0, o0);
    if (m1) _mm512_mask_storeu_pd(p + 8, m1, o1);
    if (m2) _mm512_mask_storeu_pd(p + 16, m2, o2);
}

/* The cones of K from cone k on that are three-row cones, at most 8. */
static inline int cones3_run(const Cone *K, int k) {
    int run = 0;
    while (run < 8 && k + run < K->nsoc && K->q[k + run] == 3) run++;
    return run;
}

/* soc_step (n = 3) of eight cones, a lane each: the same operations and the same choices (as
 * masks), so the same root bit for bit. */
SG_AVX512_TARGET CONE_INLINE __m512d soc_step3_512(const __m512d *u, const __m512d *du) {
    const __m512d zero = _mm512_setzero_pd(), big = _mm512_set1_pd(1e300);
    __m512d qa = _mm512_mul_pd(du[0], du[0]), qb = _mm512_mul_pd(u[0], du[0]);
    __m512d qc = _mm512_mul_pd(u[0], u[0]);
    for (int i = 1; i < 3; i++) {
        qa = _mm512_sub_pd(qa, _mm512_mul_pd(du[i], du[i]));
        qb = _mm512_sub_pd(qb, _mm512_mul_pd(u[i], du[i]));
        qc = _mm512_sub_pd(qc, _mm512_mul_pd(u[i], u[i]));
    }
    qb = _mm512_mul_pd(qb, _mm512_set1_pd(2.0));
    __mmask8 early = _mm512_cmp_pd_mask(qa, zero, _CMP_GE_OQ) &
                     _mm512_cmp_pd_mask(qb, zero, _CMP_GE_OQ) &
                     _mm512_cmp_pd_mask(qc, zero, _CMP_GT_OQ);
    __mmask8 lin = _mm512_cmp_pd_mask(qa, zero, _CMP_EQ_OQ);
    __m512d negqc = _mm512_castsi512_pd(_mm512_xor_si512( /* -qc: its sign flipped */
        _mm512_castpd_si512(qc), _mm512_set1_epi64((long long)0x8000000000000000ULL)));
    __m512d r_lin = _mm512_mask_blend_pd(_mm512_cmp_pd_mask(qb, zero, _CMP_LT_OQ), big,
                                         _mm512_div_pd(negqc, qb));
    __m512d disc = _mm512_sub_pd(_mm512_mul_pd(qb, qb),
                                 _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(4.0), qa), qc));
    __mmask8 dpos = _mm512_cmp_pd_mask(disc, zero, _CMP_GE_OQ);
    __m512d sq = _mm512_sqrt_pd(disc), half = _mm512_set1_pd(-0.5);
    __m512d qq = _mm512_mask_blend_pd(_mm512_cmp_pd_mask(qb, zero, _CMP_GE_OQ),
                                      _mm512_mul_pd(half, _mm512_sub_pd(qb, sq)),
                                      _mm512_mul_pd(half, _mm512_add_pd(qb, sq)));
    __mmask8 qnz = _mm512_cmp_pd_mask(qq, zero, _CMP_NEQ_UQ);
    __m512d r1 = _mm512_div_pd(qq, qa), r2 = _mm512_div_pd(qc, qq), r = big;
    r = _mm512_mask_blend_pd(_mm512_cmp_pd_mask(r1, zero, _CMP_GT_OQ) &
                                 _mm512_cmp_pd_mask(r1, r, _CMP_LT_OQ),
                             r, r1);
    r = _mm512_mask_blend_pd(_mm512_cmp_pd_mask(r2, zero, _CMP_GT_OQ) &
                                 _mm512_cmp_pd_mask(r2, r, _CMP_LT_OQ),
                             r, r2);
    r = _mm512_mask_blend_pd((__mmask8)(dpos & qnz), big, r);
    r = _mm512_mask_blend_pd(lin, r, r_lin);
    return _mm512_mask_blend_pd(early, r, big);
}

/* max_step with the runs of three-row cones eight at a time (soc_step3_512).  Every root is
 * the scalar one's, and the minimum of them (mn, which keeps its first argument against a
 * NaN) does not depend on their order: none is NaN or -0 where it is taken (the roots taken
 * are > 0, the linear one -qc / qb >= +0, qc being a difference of squares), so the same bits
 * as max_step. */
SG_AVX512_TARGET static double max_step_avx512(const double *u, const double *du,
                                               const Cone *K) {
    double amax = max_step_orthant(u, du, K->l);
    __m512d acc = _mm512_set1_pd(1e300);
    int a = K->l;
    for (int k = 0; k < K->nsoc;) {
        int run = cones3_run(K, k);
        if (run >= 2) {
            __m512d uu[3], dd[3];
            cones3_load(u + a, run, uu);
            cones3_load(du + a, run, dd);
            __m512d r = soc_step3_512(uu, dd);
            __mmask8 lt = _mm512_mask_cmp_pd_mask((__mmask8)((1u << run) - 1u), r, acc,
                                                   _CMP_LT_OQ);
            acc = _mm512_mask_blend_pd(lt, acc, r);
            k += run;
            a += 3 * run;
            continue;
        }
        int n = (int)K->q[k];
        double r;
        PER_CONE(n, r = soc_step(u + a, du + a, n_));
        amax = mn(amax, r);
        a += n;
        k++;
    }
    double lanes[8];
    _mm512_storeu_pd(lanes, acc);
    for (int i = 0; i < 8; i++) amax = mn(amax, lanes[i]);
    return amax;
}

/* apply_w with the runs of three-row cones eight at a time: apply_w_soc's operations on each
 * lane, in its order (the sum from 0.0 where it starts there), so the same bits. */
SG_AVX512_TARGET static void apply_w_avx512(const double *v, const Cone *K, const double *d,
                                            const double *wbar, const double *eta, double *out,
                                            int inverse) {
    apply_w_orthant(v, K->l, d, out, inverse);
    int a = K->l;
    const __m512d two = _mm512_set1_pd(2.0), mtwo = _mm512_set1_pd(-2.0);
    for (int k = 0; k < K->nsoc;) {
        int run = cones3_run(K, k);
        if (run >= 2) {
            __m512d vv[3], w[3], o[3], t;
            cones3_load(v + a, run, vv);
            cones3_load(wbar + a, run, w);
            __m512d e = _mm512_maskz_loadu_pd((__mmask8)((1u << run) - 1u), eta + k);
            if (inverse) {
                t = _mm512_mul_pd(w[0], vv[0]);
                t = _mm512_sub_pd(t, _mm512_mul_pd(w[1], vv[1]));
                t = _mm512_sub_pd(t, _mm512_mul_pd(w[2], vv[2]));
                e = _mm512_div_pd(_mm512_set1_pd(1.0), e);
                o[0] = _mm512_mul_pd(e, _mm512_sub_pd(_mm512_mul_pd(_mm512_mul_pd(two, w[0]), t), vv[0]));
                for (int i = 1; i < 3; i++)
                    o[i] = _mm512_mul_pd(e, _mm512_add_pd(_mm512_mul_pd(_mm512_mul_pd(mtwo, w[i]), t), vv[i]));
            } else {
                t = _mm512_add_pd(_mm512_setzero_pd(), _mm512_mul_pd(w[0], vv[0]));
                t = _mm512_add_pd(t, _mm512_mul_pd(w[1], vv[1]));
                t = _mm512_add_pd(t, _mm512_mul_pd(w[2], vv[2]));
                o[0] = _mm512_mul_pd(e, _mm512_sub_pd(_mm512_mul_pd(_mm512_mul_pd(two, w[0]), t), vv[0]));
                for (int i = 1; i < 3; i++)
                    o[i] = _mm512_mul_pd(e, _mm512_add_pd(_mm512_mul_pd(_mm512_mul_pd(two, w[i]), t), vv[i]));
            }
            cones3_store(out + a, run, o);
            k += run;
            a += 3 * run;
            continue;
        }
        int n = (int)K->q[k];
        apply_w_block(v + a, wbar + a, eta[k], out + a, n, inverse);
        a += n;
        k++;
    }
}
#endif

/* max_step and apply_w: AVX-512 (the runs of three-row cones eight at a time) or scalar. */
/* Largest alpha with u + alpha du in the cone (u interior); 1e300 if none. */
static double max_step(const double *u, const double *du, const Cone *K) {
#ifdef SG_AVX2
    if (sg_isa >= 2 && K->nsoc >= SG_CONES_512_FROM) return max_step_avx512(u, du, K);
#endif
    return max_step_base(u, du, K);
}

SG_AVX512_OR_BASE(apply_w,
                  (const double *v, const Cone *K, const double *d, const double *wbar,
                   const double *eta, double *out, int inverse),
                  (v, K, d, wbar, eta, out, inverse), K->nsoc >= SG_CONES_512_FROM)

/* Gs = W^-1 G, G (m, n), cone block by cone block on whole rows (W is block diagonal): the
 * operations of apply_w(inverse) on every column, in the same order; t (n,) scratch. */
static void scale_rows(const double *G, const Cone *K, const double *d, const double *wbar,
                       const double *eta, double *Gs, double *t, int n) {
    for (int r = 0; r < K->l; r++)
        for (int j = 0; j < n; j++) Gs[(size_t)r * n + j] = G[(size_t)r * n + j] / d[r];
    int a = K->l;
    for (int k = 0; k < K->nsoc; k++) {
        int q = (int)K->q[k];
        const double *g0 = G + (size_t)a * n;
        double *s0 = Gs + (size_t)a * n;
        for (int j = 0; j < n; j++) t[j] = wbar[a] * g0[j];
        for (int i = a + 1; i < a + q; i++) {
            const double *gi = G + (size_t)i * n;
            for (int j = 0; j < n; j++) t[j] -= wbar[i] * gi[j];
        }
        double e = 1.0 / eta[k];
        for (int j = 0; j < n; j++) s0[j] = e * (2.0 * wbar[a] * t[j] - g0[j]);
        for (int i = a + 1; i < a + q; i++) {
            const double *gi = G + (size_t)i * n;
            double *si = Gs + (size_t)i * n;
            for (int j = 0; j < n; j++) si[j] = e * (-2.0 * wbar[i] * t[j] + gi[j]);
        }
        a += q;
    }
}

/* The NT scaling of one cone block (see scaling); 0 if not interior. */
CONE_INLINE int scaling_soc(const double *s, const double *z, double *wb, double *eta, int n) {
    double dets = soc_det(s, 0, n), detz = soc_det(z, 0, n);
    if (!(dets > 0.0 && detz > 0.0 && s[0] > 0.0 && z[0] > 0.0)) return 0;
    double ns = sqrt(dets), nz = sqrt(detz);
    double dot = 0.0;
    for (int i = 0; i < n; i++) dot += s[i] * z[i];
    double v = dot / (ns * nz); /* >= 1 in exact arithmetic */
    if (!(v >= MIN_NORMALISED_PRODUCT && v < INFINITY)) return 0;
    double gamma = sqrt(0.5 * (1.0 + v));
    *eta = sqrt(ns / nz);
    wb[0] = (s[0] / ns + z[0] / nz) / (2.0 * gamma);
    for (int i = 1; i < n; i++) wb[i] = (s[i] / ns - z[i] / nz) / (2.0 * gamma);
    /* P(w)^(1/2) = 2 v v^T - J, v = (w + e) / sqrt(2 (w_0 + 1)); store v. */
    double sc = 1.0 / sqrt(2.0 * (wb[0] + 1.0));
    wb[0] = (wb[0] + 1.0) * sc;
    for (int i = 1; i < n; i++) wb[i] *= sc;
    return 1;
}

/* Nesterov-Todd scaling (W z = W^-1 s = lam); 0 if s or z is not (numerically) interior.
 * Stored as d (l,: W = diag(d) on the orthant) and, per cone, eta and
 * v (in wbar) with W = eta (2 v v^T - J), v^T J v = 1. */
/* scaling's orthant rows; 0 if one is not interior. */
CONE_INLINE int scaling_orthant(const double *s, const double *z, int l, double *d,
                                double *lam) {
    for (int i = 0; i < l; i++) {
        if (!(s[i] > 0.0 && z[i] > 0.0)) return 0;
        d[i] = sqrt(s[i] / z[i]);
        lam[i] = sqrt(s[i] * z[i]);
        if (!(d[i] > 0.0 && lam[i] > 0.0 && d[i] < INFINITY)) return 0; /* under/overflow */
    }
    return 1;
}

static int scaling_base(const double *s, const double *z, const Cone *K, double *d,
                        double *wbar, double *eta, double *lam) {
    if (!scaling_orthant(s, z, K->l, d, lam)) return 0;
    int a = K->l;
    for (int k = 0; k < K->nsoc; k++) {
        int n = (int)K->q[k], ok;
        PER_CONE(n, ok = scaling_soc(s + a, z + a, wbar + a, eta + k, n_));
        if (!ok) return 0;
        a += n;
    }
    apply_w(z, K, d, wbar, eta, lam, 0);
    return 1;
}

#ifdef SG_AVX2
/* scaling with AVX-512 on the runs of three-row cones, eight cones a vector: scaling_soc's
 * operations on each lane in its order (the same bits), 0 where any lane is not interior (as
 * the scalar loop's first failing cone: the caller then reads none of d, wbar, eta, lam). */
SG_AVX512_TARGET static int scaling_avx512(const double *s, const double *z, const Cone *K,
                                           double *d, double *wbar, double *eta, double *lam) {
    if (!scaling_orthant(s, z, K->l, d, lam)) return 0;
    const __m512d zero = _mm512_setzero_pd(), one = _mm512_set1_pd(1.0);
    const __m512d two = _mm512_set1_pd(2.0), half = _mm512_set1_pd(0.5);
    int a = K->l;
    for (int k = 0; k < K->nsoc;) {
        int run = cones3_run(K, k);
        if (run >= 2) {
            __mmask8 live = (__mmask8)((1u << run) - 1u);
            __m512d sv[3], zv[3], wb[3];
            cones3_load(s + a, run, sv);
            cones3_load(z + a, run, zv);
            __m512d dets = _mm512_mul_pd(sv[0], sv[0]), detz = _mm512_mul_pd(zv[0], zv[0]);
            __m512d dot = _mm512_add_pd(zero, _mm512_mul_pd(sv[0], zv[0]));
            for (int i = 1; i < 3; i++) {
                dets = _mm512_sub_pd(dets, _mm512_mul_pd(sv[i], sv[i]));
                detz = _mm512_sub_pd(detz, _mm512_mul_pd(zv[i], zv[i]));
                dot = _mm512_add_pd(dot, _mm512_mul_pd(sv[i], zv[i]));
            }
            __mmask8 ok = _mm512_cmp_pd_mask(dets, zero, _CMP_GT_OQ) &
                          _mm512_cmp_pd_mask(detz, zero, _CMP_GT_OQ) &
                          _mm512_cmp_pd_mask(sv[0], zero, _CMP_GT_OQ) &
                          _mm512_cmp_pd_mask(zv[0], zero, _CMP_GT_OQ);
            __m512d ns = _mm512_sqrt_pd(dets), nz = _mm512_sqrt_pd(detz);
            __m512d v = _mm512_div_pd(dot, _mm512_mul_pd(ns, nz));
            ok &= _mm512_cmp_pd_mask(v, _mm512_set1_pd(MIN_NORMALISED_PRODUCT), _CMP_GE_OQ) &
                  _mm512_cmp_pd_mask(v, _mm512_set1_pd(INFINITY), _CMP_LT_OQ);
            if ((__mmask8)(ok & live) != live) return 0;
            __m512d g2 = _mm512_mul_pd(two, _mm512_sqrt_pd(_mm512_mul_pd(half, _mm512_add_pd(one, v))));
            _mm512_mask_storeu_pd(eta + k, live, _mm512_sqrt_pd(_mm512_div_pd(ns, nz)));
            wb[0] = _mm512_div_pd(_mm512_add_pd(_mm512_div_pd(sv[0], ns), _mm512_div_pd(zv[0], nz)), g2);
            for (int i = 1; i < 3; i++)
                wb[i] = _mm512_div_pd(_mm512_sub_pd(_mm512_div_pd(sv[i], ns), _mm512_div_pd(zv[i], nz)), g2);
            __m512d sc = _mm512_div_pd(one, _mm512_sqrt_pd(_mm512_mul_pd(two, _mm512_add_pd(wb[0], one))));
            wb[0] = _mm512_mul_pd(_mm512_add_pd(wb[0], one), sc);
            for (int i = 1; i < 3; i++) wb[i] = _mm512_mul_pd(wb[i], sc);
            cones3_store(wbar + a, run, wb);
            k += run;
            a += 3 * run;
            continue;
        }
        int n = (int)K->q[k], ok;
        PER_CONE(n, ok = scaling_soc(s + a, z + a, wbar + a, eta + k, n_));
        if (!ok) return 0;
        a += n;
        k++;
    }
    apply_w(z, K, d, wbar, eta, lam, 0);
    return 1;
}
#endif

static int scaling(const double *s, const double *z, const Cone *K, double *d, double *wbar,
                   double *eta, double *lam) {
#ifdef SG_AVX2
    if (sg_isa >= 2 && K->nsoc >= SG_CONES_512_FROM) return scaling_avx512(s, z, K, d, wbar, eta, lam);
#endif
    return scaling_base(s, z, K, d, wbar, eta, lam);
}

CONE_INLINE void jordan_soc(const double *u, const double *v, double *out, int n) {
    double t = 0.0;
    for (int i = 0; i < n; i++) t += u[i] * v[i];
    double u0 = u[0], v0 = v[0];
    out[0] = t;
    for (int i = 1; i < n; i++) out[i] = u0 * v[i] + v0 * u[i];
}

/* Jordan product out = u o v. */
static void jordan(const double *u, const double *v, const Cone *K, double *out) {
    for (int i = 0; i < K->l; i++) out[i] = u[i] * v[i];
    int a = K->l;
    for (int k = 0; k < K->nsoc; k++) {
        int n = (int)K->q[k];
        PER_CONE(n, jordan_soc(u + a, v + a, out + a, n_));
        a += n;
    }
}

CONE_INLINE void jordan_div_soc(const double *lam, const double *v, double *out, int n) {
    double det = soc_det(lam, 0, n);
    double t = lam[0] * v[0];
    for (int i = 1; i < n; i++) t -= lam[i] * v[i];
    double x0 = t / det;
    out[0] = x0;
    for (int i = 1; i < n; i++) out[i] = (v[i] - x0 * lam[i]) / lam[0];
}

/* out = lam \ v, the solution of lam o out = v. */
static void jordan_div(const double *lam, const double *v, const Cone *K, double *out) {
    for (int i = 0; i < K->l; i++) out[i] = v[i] / lam[i];
    int a = K->l;
    for (int k = 0; k < K->nsoc; k++) {
        int n = (int)K->q[k];
        PER_CONE(n, jordan_div_soc(lam + a, v + a, out + a, n_));
        a += n;
    }
}

/* ------------------------------------------------------------------ structured rows -- */

/* A program whose rows repeat a few directions (the single solve of forces.batch.single: the
 * power grasp's 38-62 rows are multiples of its 18 rows of E_s or unit vectors).  Every row of
 * G is a multiple of a row of a dense B (r, nb), nb <= nx (its columns nb.. zero), or of a unit
 * vector, or zero:
 *     G_i = alpha_i B[ref_i]        0 <= ref_i < r
 *     G_i = alpha_i e_(ref_i - r)   r <= ref_i < r + nx
 *     G_i = 0                       ref_i < 0.
 * B's rows are partitioned into contiguous groups (gstart (ng + 1,), gstart[0] = 0,
 * gstart[ng] = r), and the nonzero rows of every cone block (each orthant row a block of its
 * own) are all unit rows or all rows of one group (rows_setup checks it).  Then the normal
 * matrix G^T W^-2 G needs neither W^-1 G nor a product over all m rows:
 *     unit blocks:   H[u_j, u_k] += alpha_j alpha_k (W^-2)_jk
 *     group blocks:  C_g[p_j, p_k] += alpha_j alpha_k (W^-2)_jk,  then  H += B_g^T C_g B_g
 * with W^-2 = diag(1 / d^2) on the orthant and, on a cone with W = eta (2 v v^T - J),
 * W^-2 = (I + 4 (v^T v) u u^T - 2 u v^T - 2 v u^T) / eta^2, u = J v (W^-1 = (2 u u^T - J) / eta
 * squared, J u = v, J^2 = I).  Products with G go through B x (r rows instead of m).  The
 * Newton solve uses W^-1 on vectors (Gs^T u = G^T (W^-1 u), Gs dx = W^-1 (G dx)).  The same
 * method as the dense path; the sums are grouped differently, so the iterates agree with it to
 * rounding, not bit for bit (tests/test_ipm_rows.py). */
typedef struct {
    const double *B, *alpha;
    const int64_t *ref;
    int r, nb, ng;
    const int64_t *gstart;
    int *rgroup; /* (r,) the group of each row of B */
    int *bgroup; /* (l + nsoc,) the group of each cone block, -1 unit rows, -2 no nonzero row */
    int *coff;   /* (ng,) offset of each group's C_g in C */
    double *C;   /* (sum n_g^2,) */
    double *T;   /* (r, ld): blockdiag(C_g) B, zero beyond column nb */
    double *Bp;  /* (r, ld): B, zero beyond column nb (gram_tiles reads whole tiles) */
    double *Bt;  /* (nb, r): B^T, for B v as axpys along its rows (rows_gemv) */
    int ld;      /* nb rounded up to a multiple of GRAM_LD (rows_ld) */
    double *bx;  /* (r,) */
    double *pu;  /* (3, m): a unit block's alpha u, alpha v, alpha (rows_normal) */
    int *ucol;   /* (m,): their columns */
} Rows;

/* nb rounded up to a whole number of tiles (GRAM_LD is a multiple of GRAM_TJ and GRAM_TI). */
static int rows_ld(int nb) { return (nb + GRAM_LD - 1) / GRAM_LD * GRAM_LD; }

/* Doubles / ints of workspace the structured rows need beyond work_size. */
/* The largest group of rows (a contact's rows: 3 or 4 in practice): with at most 2^20 rows
 * the groups' C_g (n_g, n_g) sum to at most 2^30 doubles, so their int offsets (coff) and the
 * indices into one C_g cannot overflow. */
#define ROWS_GROUP_MAX 1024

static size_t rows_doubles(const int64_t *gstart, int ng, int nb, int r, int m) {
    size_t c = 0;
    for (int g = 0; g < ng; g++) {
        size_t n = (size_t)(gstart[g + 1] - gstart[g]);
        c += n * n;
    }
    return c + 2 * (size_t)r * rows_ld(nb) + (size_t)r * nb + (size_t)r + 3 * (size_t)m;
}

/* Fill R's derived arrays (workspace w: rows_doubles doubles, iw: r + l + nsoc + ng + m ints);
 * 0 when a cone block mixes unit rows with rows of B or rows of two groups. */
static int rows_setup(Rows *R, const Cone *K, int m, double *w, int *iw) {
    int r = R->r, nblk = K->l + K->nsoc;
    R->rgroup = iw;
    R->bgroup = iw + r;
    R->coff = iw + r + nblk;
    int off = 0;
    for (int g = 0; g < R->ng; g++) {
        int n = (int)(R->gstart[g + 1] - R->gstart[g]);
        for (int a = (int)R->gstart[g]; a < (int)R->gstart[g + 1]; a++) R->rgroup[a] = g;
        R->coff[g] = off;
        off += n * n;
    }
    R->ld = rows_ld(R->nb);
    R->C = w;
    R->T = w + off;
    R->Bp = R->T + (size_t)r * R->ld;
    R->Bt = R->Bp + (size_t)r * R->ld;
    R->bx = R->Bt + (size_t)r * R->nb;
    R->pu = R->bx + r;
    memset(R->T, 0, sizeof(double) * 2 * (size_t)r * R->ld); /* the padding stays zero */
    for (int a = 0; a < r; a++) {
        memcpy(R->Bp + (size_t)a * R->ld, R->B + (size_t)a * R->nb, sizeof(double) * R->nb);
        for (int j = 0; j < R->nb; j++) R->Bt[(size_t)j * r + a] = R->B[(size_t)a * R->nb + j];
    }
    R->ucol = R->coff + R->ng;
    int row = 0;
    for (int b = 0; b < nblk; b++) {
        int n = b < K->l ? 1 : (int)K->q[b - K->l], kind = -2;
        for (int i = row; i < row + n; i++) {
            int64_t ref = R->ref[i];
            if (ref < 0) continue;
            int ki = ref < r ? R->rgroup[ref] : -1;
            if (kind == -2) kind = ki;
            else if (kind != ki) return 0;
        }
        R->bgroup[b] = kind;
        row += n;
    }
    return row == m;
}

/* out = b + alpha G v (b NULL: 0). */
CONE_INLINE void rows_gemv_impl(const Rows *R, const double *v, const double *b, double alpha,
                                double *out, int m) {
    int r = R->r, nb = R->nb, j = 0;
    double *bx = R->bx;
    /* bx = B v along the rows of B^T, four columns of B per pass: each entry summed in column
     * order from 0, as a row's dot product (the same bits), vectorised over the rows */
    for (int a = 0; a < r; a++) bx[a] = 0.0;
    for (; j + 4 <= nb; j += 4) {
        const double *c0 = R->Bt + (size_t)j * r, *c1 = c0 + r, *c2 = c1 + r, *c3 = c2 + r;
        double v0 = v[j], v1 = v[j + 1], v2 = v[j + 2], v3 = v[j + 3];
        for (int a = 0; a < r; a++) {
            double t = bx[a] + c0[a] * v0;
            t += c1[a] * v1;
            t += c2[a] * v2;
            bx[a] = t + c3[a] * v3;
        }
    }
    for (; j < nb; j++) {
        const double *cj = R->Bt + (size_t)j * r;
        double vj = v[j];
        for (int a = 0; a < r; a++) bx[a] += cj[a] * vj;
    }
    for (int i = 0; i < m; i++) {
        int64_t ref = R->ref[i];
        double g = ref < 0 ? 0.0 : R->alpha[i] * (ref < r ? R->bx[ref] : v[ref - r]);
        out[i] = (b == NULL ? 0.0 : b[i]) + alpha * g;
    }
}
#ifdef SG_AVX2
/* The first lanes (cnt of 8) of a mask. */
static inline __mmask8 lanes8(int cnt) {
    return (__mmask8)(cnt >= 8 ? 0xffu : cnt <= 0 ? 0u : (1u << cnt) - 1u);
}

/* rows_gemv with AVX-512: B v for 64 rows at a time in registers over all nb columns (each
 * entry 0.0 + B_a0 v_0 + B_a1 v_1 + ... in column order, as rows_gemv_impl), then G's rows
 * gathered eight at a time (a zero row 0.0, as rows_gemv_impl): the same bits. */
SG_AVX512_TARGET static void rows_gemv_avx512(const Rows *R, const double *v, const double *b,
                                              double alpha, double *out, int m) {
    int r = R->r, nb = R->nb;
    double *bx = R->bx;
    for (int a0 = 0; a0 < r; a0 += 64) {
        __m512d acc[8];
        __mmask8 mk[8];
        for (int u = 0; u < 8; u++) {
            acc[u] = _mm512_setzero_pd();
            mk[u] = lanes8(r - a0 - 8 * u);
        }
        for (int j = 0; j < nb; j++) {
            const double *cj = R->Bt + (size_t)j * r + a0;
            __m512d vj = _mm512_set1_pd(v[j]);
            for (int u = 0; u < 8; u++)
                if (mk[u])
                    acc[u] = _mm512_add_pd(
                        acc[u], _mm512_mul_pd(_mm512_maskz_loadu_pd(mk[u], cj + 8 * u), vj));
        }
        for (int u = 0; u < 8; u++)
            if (mk[u]) _mm512_mask_storeu_pd(bx + a0 + 8 * u, mk[u], acc[u]);
    }
    const __m512i rr = _mm512_set1_epi64(r);
    const __m512d al = _mm512_set1_pd(alpha), zero = _mm512_setzero_pd();
    for (int i = 0; i < m; i += 8) {
        __mmask8 mk = lanes8(m - i);
        __m512i ref = _mm512_maskz_loadu_epi64(mk, R->ref + i);
        __mmask8 live = _mm512_mask_cmp_epi64_mask(mk, ref, _mm512_setzero_si512(), _MM_CMPINT_NLT);
        __mmask8 inb = _mm512_mask_cmp_epi64_mask(live, ref, rr, _MM_CMPINT_LT);
        __m512d val = _mm512_mask_i64gather_pd(zero, inb, ref, bx, 8);
        val = _mm512_mask_i64gather_pd(val, (__mmask8)(live & ~inb), _mm512_sub_epi64(ref, rr), v,
                                       8);
        __m512d g = _mm512_mask_mul_pd(zero, live, _mm512_maskz_loadu_pd(mk, R->alpha + i), val);
        __m512d bb = b == NULL ? zero : _mm512_maskz_loadu_pd(mk, b + i);
        _mm512_mask_storeu_pd(out + i, mk, _mm512_add_pd(bb, _mm512_mul_pd(al, g)));
    }
}
#endif
SG_ISA_VOID_OWN512(rows_gemv,
                   (const Rows *R, const double *v, const double *b, double alpha, double *out,
                    int m),
                   (R, v, b, alpha, out, m))

/* rows_gemv_t's first part: out = the unit rows' alpha_i v_i (in row order), and in R->bx
 * (returned) the weight of each row of B, the same sums. */
CONE_INLINE double *rows_weights(const Rows *R, const double *v, double *out, int m, int nx) {
    int r = R->r;
    double *wr = R->bx;
    for (int a = 0; a < r; a++) wr[a] = 0.0;
    for (int j = 0; j < nx; j++) out[j] = 0.0;
    for (int i = 0; i < m; i++) {
        int64_t ref = R->ref[i];
        if (ref < 0) continue;
        if (ref < r) wr[ref] += R->alpha[i] * v[i];
        else out[ref - r] += R->alpha[i] * v[i];
    }
    return wr;
}

/* out = b + alpha G^T v; out must not alias b or v. */
CONE_INLINE void rows_gemv_t_impl(const Rows *R, const double *v, const double *b,
                                  double alpha, double *out, int m, int nx) {
    int r = R->r, nb = R->nb;
    double *wr = rows_weights(R, v, out, m, nx);
    int a = 0;
    for (; a + 4 <= r; a += 4) { /* four rows per pass over out, each sum in row order */
        const double *b0 = R->B + (size_t)a * nb, *b1 = b0 + nb, *b2 = b1 + nb, *b3 = b2 + nb;
        double w0 = wr[a], w1 = wr[a + 1], w2 = wr[a + 2], w3 = wr[a + 3];
        for (int j = 0; j < nb; j++) {
            double t = out[j] + b0[j] * w0;
            t += b1[j] * w1;
            t += b2[j] * w2;
            out[j] = t + b3[j] * w3;
        }
    }
    for (; a < r; a++) {
        const double *ba = R->B + (size_t)a * nb;
        double wa = wr[a];
        for (int j = 0; j < nb; j++) out[j] += ba[j] * wa;
    }
    for (int j = 0; j < nx; j++) out[j] = b[j] + alpha * out[j];
}
#ifdef SG_AVX2
/* rows_gemv_t with AVX-512: the unit rows and B's row weights as rows_gemv_t_impl, then
 * out += B^T w for 32 columns at a time in registers over all r rows (each entry's sum in row
 * order, a multiplication then an addition), the columns beyond nb untouched: the same bits. */
SG_AVX512_TARGET static void rows_gemv_t_avx512(const Rows *R, const double *v, const double *b,
                                                double alpha, double *out, int m, int nx) {
    int r = R->r, nb = R->nb, ld = R->ld;
    double *wr = rows_weights(R, v, out, m, nx);
    for (int j0 = 0; j0 < nb; j0 += 32) {
        __m512d acc[4];
        __mmask8 mk[4];
        for (int u = 0; u < 4; u++) {
            mk[u] = lanes8(nb - j0 - 8 * u);
            acc[u] = _mm512_maskz_loadu_pd(mk[u], out + j0 + 8 * u);
        }
        for (int a = 0; a < r; a++) {
            const double *ba = R->Bp + (size_t)a * ld + j0; /* zero beyond nb, ld >= j0 + 32 */
            __m512d wa = _mm512_set1_pd(wr[a]);
            for (int u = 0; u < 4; u++)
                if (mk[u])
                    acc[u] = _mm512_add_pd(acc[u], _mm512_mul_pd(_mm512_loadu_pd(ba + 8 * u), wa));
        }
        for (int u = 0; u < 4; u++)
            if (mk[u]) _mm512_mask_storeu_pd(out + j0 + 8 * u, mk[u], acc[u]);
    }
    for (int j = 0; j < nx; j++) out[j] = b[j] + alpha * out[j];
}
#endif
SG_ISA_VOID_OWN512(rows_gemv_t,
                   (const Rows *R, const double *v, const double *b, double alpha, double *out,
                    int m, int nx),
                   (R, v, b, alpha, out, m, nx))

/* w (the entry of W^-2 between rows i and k of one block) times alpha_i alpha_k into H or C_g:
 * the pair (i, k), i != k, stands for both (i, k) and (k, i). */
static inline void rows_add(const Rows *R, double *H, int nx, int64_t ri, int64_t rk, double w,
                            int diag) {
    int r = R->r;
    if (ri >= r) { /* unit rows (the block's kind: all or none) */
        int a = (int)(ri - r), b = (int)(rk - r);
        if (a == b) H[a * nx + a] += diag ? w : 2.0 * w;
        else if (a > b) H[a * nx + b] += w;
        else H[b * nx + a] += w;
        return;
    }
    int g = R->rgroup[ri], g0 = (int)R->gstart[g], n = (int)(R->gstart[g + 1] - g0);
    double *Cg = R->C + R->coff[g];
    int a = (int)ri - g0, b = (int)rk - g0;
    Cg[a * n + b] += w;
    if (!diag) Cg[b * n + a] += w;
}

/* T = C B for one group (C (n, n), B (n, nb) with row stride ldb, T with row stride ldt):
 * each entry summed over q in order, in registers (inlined; unrolled for the constant n = 3
 * of a contact's three rows). */
CONE_INLINE void rows_block(const double *C, const double *B, double *T, int nb, int ldb,
                            int ldt, int n) {
    for (int p = 0; p < n; p++) {
        const double *cp = C + p * n;
        double *tp = T + (size_t)p * ldt;
        for (int j = 0; j < nb; j++) {
            double t = cp[0] * B[j];
            for (int q = 1; q < n; q++) t += cp[q] * B[(size_t)q * ldb + j];
            tp[j] = t;
        }
    }
}

/* H += the lower triangle of A^T T, A and T (r, n) with row stride ld (a multiple of GRAM_LD,
 * zero beyond column n), H (n, n) with row stride nh: the sums of gram_acc_ld bit for bit
 * (each entry H_ij + A_0i T_0j + A_1i T_1j + ... in row order), GRAM_TI x tj entries at a time
 * in registers over all r rows, so that H is loaded and stored once instead of once per four
 * rows; a tile's entries above the diagonal (or beyond n) are computed and dropped.  Compiled
 * twice: tj = 4 for any x86-64 (SSE2) and, where the compiler can target it, tj = 8 with AVX2
 * (the same operations on wider vectors: no fused multiply-add, no reordering, so the same
 * bits); with AVX-512 gram_tiles_avx512 below (16 columns in masked registers); chosen at run
 * time by gram_tiles. */
/* The tiles are GRAM_TI x TJ, but narrower where they would only compute entries to drop: a
 * GRAM_TI x 4 tile on the diagonal where the tile's last TJ - 4 columns lie above it, and
 * tiles of the 1 .. 3 rows left below the last whole GRAM_TI rows (the products and sums of
 * each entry kept, so the same bits; fewer products computed and dropped). */
#define DEFINE_GRAM_TILES(NAME, TJ, ATTR)                                                     \
    ATTR static void NAME(const double *A, const double *T, double *H, int r, int n, int ld,  \
                          int nh) {                                                           \
        for (int i0 = 0; i0 < n; i0 += GRAM_TI) {                                             \
            int nr = n - i0 < GRAM_TI ? n - i0 : GRAM_TI;                                     \
            for (int j0 = 0; j0 < i0 + nr; j0 += (TJ)) {                                      \
                int narrow = (TJ) > 4 && j0 + 4 >= i0 + nr; /* columns j0 + 4 .. above */     \
                if (nr == GRAM_TI && !narrow) gram_tile(A, T, H, r, n, ld, nh, i0, j0, 4, TJ); \
                else if (nr == GRAM_TI) gram_tile(A, T, H, r, n, ld, nh, i0, j0, 4, 4);       \
                else if (nr == 3 && !narrow) gram_tile(A, T, H, r, n, ld, nh, i0, j0, 3, TJ); \
                else if (nr == 3) gram_tile(A, T, H, r, n, ld, nh, i0, j0, 3, 4);             \
                else if (nr == 2 && !narrow) gram_tile(A, T, H, r, n, ld, nh, i0, j0, 2, TJ); \
                else if (nr == 2) gram_tile(A, T, H, r, n, ld, nh, i0, j0, 2, 4);             \
                else if (!narrow) gram_tile(A, T, H, r, n, ld, nh, i0, j0, 1, TJ);            \
                else gram_tile(A, T, H, r, n, ld, nh, i0, j0, 1, 4);                          \
            }                                                                                 \
        }                                                                                     \
    }

DEFINE_GRAM_TILES(gram_tiles_base, 4, )
#ifdef SG_AVX2
DEFINE_GRAM_TILES(gram_tiles_avx2, 8, SG_AVX2_TARGET)
#endif

#ifdef SG_AVX2
/* One tile of gram_tiles_avx512: rows i0 .. i0 + nr - 1 (nr <= GRAM_TI, all below n) by nv (1
 * or 2) vectors of eight columns from j0 of H, in AVX-512 registers over all r rows; the
 * entries above the diagonal masked out of the load and the store (computed and dropped).
 * Each entry H_ij + A_0i T_0j + A_1i T_1j + ... in row order, a multiplication then an
 * addition: the sums of gram_tile bit for bit.  Reads T's columns up to j0 + 8 nv, within ld
 * (a multiple of GRAM_LD). */
SG_AVX512_TARGET CONE_INLINE void gram_tile_512(const double *A, const double *T, double *H,
                                                int r, int n, int ld, int nh, int i0, int j0,
                                                const int nr, const int nv) {
    __m512d acc[GRAM_TI][2];
    __mmask8 mk[GRAM_TI][2];
    (void)n;
    for (int a = 0; a < nr; a++) {
        int i = i0 + a; /* row i keeps its columns up to i */
        for (int v = 0; v < nv; v++) {
            int cnt = i - (j0 + 8 * v) + 1;
            cnt = cnt < 0 ? 0 : cnt > 8 ? 8 : cnt;
            mk[a][v] = (__mmask8)((1u << cnt) - 1u);
            acc[a][v] = _mm512_maskz_loadu_pd(mk[a][v], H + (size_t)i * nh + (cnt ? j0 + 8 * v : 0));
        }
    }
    for (int p = 0; p < r; p++) {
        const double *ap = A + (size_t)p * ld + i0, *tp = T + (size_t)p * ld + j0;
        __m512d t0 = _mm512_loadu_pd(tp), t1 = nv > 1 ? _mm512_loadu_pd(tp + 8) : t0;
        for (int a = 0; a < nr; a++) {
            __m512d av = _mm512_set1_pd(ap[a]);
            acc[a][0] = _mm512_add_pd(acc[a][0], _mm512_mul_pd(av, t0));
            if (nv > 1) acc[a][1] = _mm512_add_pd(acc[a][1], _mm512_mul_pd(av, t1));
        }
    }
    for (int a = 0; a < nr; a++)
        for (int v = 0; v < nv; v++)
            if (mk[a][v])
                _mm512_mask_storeu_pd(H + (size_t)(i0 + a) * nh + j0 + 8 * v, mk[a][v],
                                      acc[a][v]);
}

/* gram_tiles with AVX-512: GRAM_TI rows (fewer in the last block) by 16 columns (two vectors)
 * at a time, one vector where the rows' last columns need no more. */
SG_AVX512_TARGET static void gram_tiles_avx512(const double *A, const double *T, double *H,
                                               int r, int n, int ld, int nh) {
    for (int i0 = 0; i0 < n; i0 += GRAM_TI) {
        int need = i0 + GRAM_TI < n ? i0 + GRAM_TI : n; /* columns 0 .. need - 1 */
        int nr = need - i0;
        for (int j0 = 0; j0 < need; j0 += 16) {
            int nv = need - j0 > 8 ? 2 : 1;
            if (nr == GRAM_TI && nv == 2) gram_tile_512(A, T, H, r, n, ld, nh, i0, j0, GRAM_TI, 2);
            else if (nr == GRAM_TI) gram_tile_512(A, T, H, r, n, ld, nh, i0, j0, GRAM_TI, 1);
            else if (nr == 3 && nv == 2) gram_tile_512(A, T, H, r, n, ld, nh, i0, j0, 3, 2);
            else if (nr == 3) gram_tile_512(A, T, H, r, n, ld, nh, i0, j0, 3, 1);
            else if (nr == 2 && nv == 2) gram_tile_512(A, T, H, r, n, ld, nh, i0, j0, 2, 2);
            else if (nr == 2) gram_tile_512(A, T, H, r, n, ld, nh, i0, j0, 2, 1);
            else if (nv == 2) gram_tile_512(A, T, H, r, n, ld, nh, i0, j0, 1, 2);
            else gram_tile_512(A, T, H, r, n, ld, nh, i0, j0, 1, 1);
        }
    }
}
#endif

/* The ISA level of the kernels (sg_isa): the CPU's, lowered by SYNERGRASP_NO_AVX512 and
 * SYNERGRASP_NO_AVX2 (set and not empty). */
static int isa_level(void) {
#ifdef SG_AVX2
    const char *no2 = getenv("SYNERGRASP_NO_AVX2"), *no512 = getenv("SYNERGRASP_NO_AVX512");
    if (!__builtin_cpu_supports("avx2") || (no2 != NULL && no2[0] != '\0')) return 0;
    if (!(__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
          __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl")) ||
        (no512 != NULL && no512[0] != '\0'))
        return 1;
    return 2;
#else
    return 0;
#endif
}

static void gram_tiles(const double *A, const double *T, double *H, int r, int n, int ld,
                       int nh) {
#ifdef SG_AVX2
    if (sg_isa >= 2) {
        gram_tiles_avx512(A, T, H, r, n, ld, nh);
        return;
    }
    if (sg_isa == 1) {
        gram_tiles_avx2(A, T, H, r, n, ld, nh);
        return;
    }
#endif
    gram_tiles_base(A, T, H, r, n, ld, nh);
}

/* T = blockdiag(C_g) B (rows_block per group), compiled for any x86-64, with AVX2 and with
 * AVX-512 (the same operations: the same bits), chosen at run time as gram_tiles. */
#define DEFINE_ROWS_T(NAME, ATTR)                                                              \
    ATTR static void NAME(const Rows *R) {                                                     \
        int nb = R->nb;                                                                        \
        for (int g = 0; g < R->ng; g++) {                                                      \
            int g0 = (int)R->gstart[g], n = (int)(R->gstart[g + 1] - g0);                      \
            const double *Cg = R->C + R->coff[g], *Bg = R->Bp + (size_t)g0 * R->ld;            \
            PER_CONE(n, rows_block(Cg, Bg, R->T + (size_t)g0 * R->ld, nb, R->ld, R->ld, n_));  \
        }                                                                                      \
    }
DEFINE_ROWS_T(rows_T_base, )
#ifdef SG_AVX2
DEFINE_ROWS_T(rows_T_avx2, SG_AVX2_TARGET)

/* rows_T with AVX-512: per group, eight columns of B's n rows loaded once for the n rows of T,
 * the last vector masked (T's padding untouched), C's entries broadcast once per group where
 * n is the contacts' 3; each entry C_p0 B_0j + C_p1 B_1j + ... in q order, a multiplication
 * then an addition, as rows_block: the same bits. */
SG_AVX512_TARGET CONE_INLINE void rows_block_512(const double *C, const double *B, double *T,
                                                 int nb, int ld, const int n) {
    __mmask8 tail = (__mmask8)(nb % 8 ? (1u << (nb % 8)) - 1u : 0xffu);
    if (n == 3) {
        __m512d c[9], b[3];
        for (int i = 0; i < 9; i++) c[i] = _mm512_set1_pd(C[i]);
        for (int j = 0; j < nb; j += 8) {
            __mmask8 mk = j + 8 <= nb ? (__mmask8)0xff : tail;
            for (int q = 0; q < 3; q++) b[q] = _mm512_maskz_loadu_pd(mk, B + (size_t)q * ld + j);
            for (int p = 0; p < 3; p++) {
                __m512d t = _mm512_mul_pd(c[3 * p], b[0]);
                t = _mm512_add_pd(t, _mm512_mul_pd(c[3 * p + 1], b[1]));
                t = _mm512_add_pd(t, _mm512_mul_pd(c[3 * p + 2], b[2]));
                _mm512_mask_storeu_pd(T + (size_t)p * ld + j, mk, t);
            }
        }
        return;
    }
    for (int j = 0; j < nb; j += 8) {
        __mmask8 mk = j + 8 <= nb ? (__mmask8)0xff : tail;
        for (int p = 0; p < n; p++) {
            const double *cp = C + p * n;
            __m512d t = _mm512_mul_pd(_mm512_set1_pd(cp[0]), _mm512_maskz_loadu_pd(mk, B + j));
            for (int q = 1; q < n; q++)
                t = _mm512_add_pd(t, _mm512_mul_pd(_mm512_set1_pd(cp[q]),
                                                   _mm512_maskz_loadu_pd(mk, B + (size_t)q * ld + j)));
            _mm512_mask_storeu_pd(T + (size_t)p * ld + j, mk, t);
        }
    }
}

SG_AVX512_TARGET static void rows_T_avx512(const Rows *R) {
    for (int g = 0; g < R->ng; g++) {
        int g0 = (int)R->gstart[g], n = (int)(R->gstart[g + 1] - g0);
        const double *Cg = R->C + R->coff[g], *Bg = R->Bp + (size_t)g0 * R->ld;
        PER_CONE(n, rows_block_512(Cg, Bg, R->T + (size_t)g0 * R->ld, R->nb, R->ld, n_));
    }
}
#endif

static void rows_T(const Rows *R) {
#ifdef SG_AVX2
    if (sg_isa >= 2) {
        rows_T_avx512(R);
        return;
    }
    if (sg_isa == 1) {
        rows_T_avx2(R);
        return;
    }
#endif
    rows_T_base(R);
}

/* One cone block of rows_normal whose rows are rows of B's group g (W^-2's entries w times
 * alpha_i alpha_j into C_g, a pair i != j into both of its entries): rows_normal's general
 * loop with rows_add's group branch, the group's offsets read once (inlined; unrolled for the
 * contacts' n = 3), the same operations in the same order. */
CONE_INLINE void rows_group_block(const Rows *R, int g, const double *v, const double *al,
                                  const int64_t *ref, double vv4, double e2, int n) {
    int g0 = (int)R->gstart[g], gn = (int)(R->gstart[g + 1] - g0);
    double *Cg = R->C + R->coff[g];
    for (int j = 0; j < n; j++) {
        int64_t rj = ref[j];
        if (rj < 0) continue;
        double uj = j == 0 ? v[0] : -v[j], aj = al[j];
        int bj = (int)rj - g0;
        for (int i = 0; i <= j; i++) {
            int64_t ri = ref[i];
            if (ri < 0) continue;
            double ui = i == 0 ? v[0] : -v[i];
            double w = ((i == j ? 1.0 : 0.0) + vv4 * uj * ui - 2.0 * uj * v[i] - 2.0 * v[j] * ui) * e2;
            double t = aj * al[i] * w;
            int bi = (int)ri - g0;
            Cg[bj * gn + bi] += t;
            if (i != j) Cg[bi * gn + bj] += t;
        }
    }
}

/* The lower triangle of H = G^T W^-2 G (identity: G^T G) from the structured rows. */
static void rows_normal(const Rows *R, const Cone *K, const double *d, const double *wbar,
                        const double *eta, double *H, int m, int nx, int identity) {
    memset(H, 0, sizeof(double) * nx * nx);
    memset(R->C, 0, sizeof(double) * (size_t)(R->T - R->C));
    const double *al = R->alpha;
    for (int i = 0; i < K->l; i++) {
        int64_t ri = R->ref[i];
        if (ri < 0) continue;
        double w = identity ? 1.0 : 1.0 / (d[i] * d[i]);
        rows_add(R, H, nx, ri, ri, al[i] * al[i] * w, 1);
    }
    int a0 = K->l;
    for (int k = 0; k < K->nsoc; k++) {
        int n = (int)K->q[k];
        if (R->bgroup[K->l + k] == -2) {
            a0 += n;
            continue;
        }
        const double *v = wbar + a0;
        double e2 = identity ? 1.0 : 1.0 / (eta[k] * eta[k]), vv4 = 0.0;
        if (!identity) {
            for (int j = 0; j < n; j++) vv4 += v[j] * v[j];
            vv4 *= 4.0;
        }
        if (R->bgroup[K->l + k] == -1 && !identity) { /* unit rows: straight into H */
            double *pa = R->pu, *pv = R->pu + m, *pal = R->pu + 2 * m;
            int cnt = 0;
            for (int j = 0; j < n; j++) {
                int64_t rj = R->ref[a0 + j];
                if (rj < 0) continue;
                double aj = al[a0 + j];
                pa[cnt] = aj * (j == 0 ? v[0] : -v[j]);
                pv[cnt] = aj * v[j];
                pal[cnt] = aj;
                R->ucol[cnt++] = (int)(rj - R->r);
            }
            for (int j = 0; j < cnt; j++) {
                int cj = R->ucol[j];
                double pj = pa[j], vj = pv[j];
                /* w (as (vv4 pj) pa_i - (2 pj) pv_i - (2 vj) pa_i, times e2) added to its own
                 * entry (so in any order): a run of consecutive columns below cj in one
                 * vectorised pass along H's row cj (e.g. the epigraph's y rows) */
                double fa = vv4 * pj, fb = 2.0 * pj, fc = 2.0 * vj;
                for (int i = 0; i < j;) {
                    int ci = R->ucol[i];
                    if (ci < cj) { /* a run of consecutive columns below cj: one row of H */
                        int e = i + 1;
                        while (e < j && R->ucol[e] == ci + (e - i) && R->ucol[e] < cj) e++;
                        double *hr = H + cj * nx + ci; /* distinct entries */
                        for (int t = i; t < e; t++)
                            hr[t - i] += (fa * pa[t] - fb * pv[t] - fc * pa[t]) * e2;
                        i = e;
                        continue;
                    }
                    double w = (fa * pa[i] - fb * pv[i] - fc * pa[i]) * e2;
                    if (ci == cj) H[cj * nx + cj] += 2.0 * w;
                    else H[ci * nx + cj] += w;
                    i++;
                }
                H[cj * nx + cj] += (pal[j] * pal[j] + vv4 * pj * pj - 4.0 * pj * vj) * e2;
            }
            a0 += n;
            continue;
        }
        int g = R->bgroup[K->l + k];
        if (g >= 0 && !identity) { /* rows of one group: C_g's entries, as rows_add's */
            PER_CONE(n, rows_group_block(R, g, v, al + a0, R->ref + a0, vv4, e2, n_));
            a0 += n;
            continue;
        }
        for (int j = 0; j < n; j++) { /* identity (G^T G): the diagonal alpha_j^2 only */
            int64_t rj = R->ref[a0 + j];
            if (rj >= 0) rows_add(R, H, nx, rj, rj, al[a0 + j] * al[a0 + j], 1);
        }
        a0 += n;
    }
    rows_T(R);
    gram_tiles(R->Bp, R->T, H, R->r, R->nb, R->ld, nx); /* H += B^T T (symmetric, as C is) */
}

/* ------------------------------------------------------------------ the method ------- */

typedef struct {
    int m, nx;
    Cone K;
    const double *G, *Gs, *L, *U, *dinv, *d, *wbar, *eta;
    const Rows *R; /* the structured rows (G unused), or NULL: the dense G */
} Sys;

/* out = b + alpha G v and out = b + alpha G^T v, dense or structured. */
static void sys_gemv(const Sys *S, const double *v, const double *b, double alpha, double *out) {
    if (S->R != NULL) rows_gemv(S->R, v, b, alpha, out, S->m);
    else gemv(S->G, v, b, alpha, out, S->m, S->nx);
}
static void sys_gemv_t(const Sys *S, const double *v, const double *b, double alpha,
                       double *out) {
    if (S->R != NULL) rows_gemv_t(S->R, v, b, alpha, out, S->m, S->nx);
    else gemv_t(S->G, v, b, alpha, out, S->m, S->nx);
}

/* Solve G^T dz = bx, G dx + ds = bz, W dz + W^-1 ds = ds_t (Gs = W^-1 G, L = chol(Gs^T Gs));
 * also the scaled steps dzs = W dz, dss = W^-1 ds.  tmp (m,), rhs (nx,) scratch. */
static void newton(const Sys *S, const double *bx, const double *bz, const double *ds_t,
                   double *dx, double *ds, double *dz, double *dzs, double *dss, double *tmp,
                   double *rhs) {
    int m = S->m, nx = S->nx;
    apply_w(bz, &S->K, S->d, S->wbar, S->eta, tmp, 1);
    for (int i = 0; i < m; i++) tmp[i] = ds_t[i] - tmp[i]; /* u */
    if (S->R != NULL) { /* Gs = W^-1 G not formed: dss, dz and ds are scratch until set below */
        apply_w(tmp, &S->K, S->d, S->wbar, S->eta, dss, 1);
        rows_gemv_t(S->R, dss, bx, -1.0, rhs, m, nx); /* bx - G^T W^-1 u */
        chol_solve(S->L, S->U, S->dinv, rhs, dx, nx);
        rows_gemv(S->R, dx, NULL, 1.0, dz, m);
        apply_w(dz, &S->K, S->d, S->wbar, S->eta, ds, 1);
        for (int i = 0; i < m; i++) dzs[i] = tmp[i] + ds[i]; /* u + W^-1 G dx */
    } else {
        gemv_t(S->Gs, tmp, bx, -1.0, rhs, m, nx);
        chol_solve(S->L, S->U, S->dinv, rhs, dx, nx);
        gemv(S->Gs, dx, tmp, 1.0, dzs, m, nx); /* u + Gs dx */
    }
    for (int i = 0; i < m; i++) dss[i] = ds_t[i] - dzs[i];
    apply_w(dzs, &S->K, S->d, S->wbar, S->eta, dz, 1);
    apply_w(dss, &S->K, S->d, S->wbar, S->eta, ds, 0);
}

/* One step of iterative refinement: the residuals of the three equations at the step, solved
 * with the same factorisation, the correction added.  wx (2, nx), wm (7, m) scratch. */
static void refine_once(const Sys *S, const double *bx, const double *bz, const double *ds_t,
                        double *dx, double *ds, double *dz, double *dzs, double *dss, double *wx,
                        double *wm) {
    int m = S->m, nx = S->nx;
    double *tmp = wm + 6 * m;
    double *rx = wx, *rz = wm, *rs = wm + m;
    sys_gemv_t(S, dz, bx, -1.0, rx); /* bx - G^T dz */
    sys_gemv(S, dx, bz, -1.0, rz);   /* bz - G dx (- ds below) */
    for (int i = 0; i < m; i++) rz[i] -= ds[i];
    apply_w(dz, &S->K, S->d, S->wbar, S->eta, wm + 2 * m, 0);
    apply_w(ds, &S->K, S->d, S->wbar, S->eta, wm + 3 * m, 1);
    for (int i = 0; i < m; i++) rs[i] = ds_t[i] - wm[2 * m + i] - wm[3 * m + i];
    double *ex = wx, *es = wm + 2 * m, *ez = wm + 3 * m, *ezs = wm + 4 * m, *ess = wm + 5 * m;
    newton(S, rx, rz, rs, ex, es, ez, ezs, ess, tmp, wx + nx);
    for (int i = 0; i < nx; i++) dx[i] += ex[i];
    for (int i = 0; i < m; i++) {
        ds[i] += es[i];
        dz[i] += ez[i];
        dzs[i] += ezs[i];
        dss[i] += ess[i];
    }
}

static void newton_refined(const Sys *S, const double *bx, const double *bz, const double *ds_t,
                           double *dx, double *ds, double *dz, double *dzs, double *dss,
                           double *wx, double *wm, int refine) {
    newton(S, bx, bz, ds_t, dx, ds, dz, dzs, dss, wm + 6 * S->m, wx + S->nx);
    for (int r = 0; r < refine; r++) refine_once(S, bx, bz, ds_t, dx, ds, dz, dzs, dss, wx, wm);
}

static int all_finite(const double *v, int n) {
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* Rows of G (m, n) before the first cone block with a nonzero entry in the last column (the
 * epigraph's t): W^-1 G, block diagonal, keeps that column zero there. */
static int zero_last_rows(const double *G, const Cone *K, int m, int n) {
    int r = 0;
    while (r < m && G[(size_t)r * n + n - 1] == 0.0) r++;
    if (r < K->l) return r;
    int a = K->l;
    for (int k = 0; k < K->nsoc && a + (int)K->q[k] <= r; k++) a += (int)K->q[k];
    return a;
}

#include "_farkas_ray.h" /* farkas_radius, ray_try */

/* The early Farkas ray test of a single solve (ray_try): the dense G, the rows before m0 (the
 * epigraph after), workspace, and the dual objective from which the next try is made. */
static int farkas_ray_on = 1;  /* py_farkas_ray */
static int farkas_ray_dry = 0; /* py_farkas_ray_dry: the tries made, none accepted */
static int farkas_ray_rounds = RAY_ROUNDS; /* py_farkas_ray_rounds: blocks dropped, re-solved */

typedef struct {
    const double *G;
    int m0, paired, dry, rounds;
    double *w, *ratio, next;
    int *pair;
} RayCtx;

/* Doubles of workspace one instance needs. */
static size_t work_size(int m, int nx, int l, int nsoc) {
    return (size_t)3 * nx * nx + (size_t)m * nx + (size_t)21 * m + (size_t)9 * nx + l + nsoc;
}

static int solve_one(const double *G, const Rows *R, const double *h, const double *c,
                     const Cone *K, int m, int nx, double tol_feas, double tol_gap, int max_iter,
                     int refine, double *x, double *s, double *z, int *iters, double *w,
                     RayCtx *ray) {
    int l = K->l, nsoc = K->nsoc, nu = l + nsoc;
    double *H = w;
    w += nx * nx;
    double *L = w;
    w += nx * nx;
    double *U = w;
    w += nx * nx;
    double *Gs = w;
    w += (size_t)m * nx;
    double *zero_m = w, *wbar = w + m, *lam = w + 2 * m, *col = w + 3 * m; /* col: 2 m */
    double *rz = w + 5 * m, *bz = w + 6 * m, *ds_t = w + 7 * m, *ds = w + 8 * m;
    double *dz = w + 9 * m, *dzs = w + 10 * m, *dss = w + 11 * m, *tmp = w + 12 * m;
    double *tmp2 = w + 13 * m, *wm = w + 14 * m; /* wm: 7 m */
    w += 21 * m;
    double *zero_n = w, *rhs = w + nx, *tmpx = w + 2 * nx, *rx = w + 3 * nx, *bx = w + 4 * nx;
    double *dx = w + 5 * nx, *wx = w + 6 * nx; /* wx: 2 nx */
    double *dinv = w + 8 * nx;
    w += 9 * nx;
    double *d = w, *eta = w + l;
    memset(zero_m, 0, sizeof(double) * m);
    memset(zero_n, 0, sizeof(double) * nx);
    memset(L, 0, sizeof(double) * nx * nx);
    memset(U, 0, sizeof(double) * nx * nx);
    Sys S = {m, nx, *K, G, Gs, L, U, dinv, d, wbar, eta, R};
    *iters = 0;
    const int r0 = R != NULL ? 0 : zero_last_rows(G, K, m, nx);

    /* initial point: least-squares x, minimum-norm z, shifted into the cone */
    if (R != NULL) rows_normal(R, K, d, wbar, eta, H, m, nx, 1);
    else gram(G, H, m, nx, r0);
    if (!cholesky(H, L, U, dinv, nx)) return ZERO_PIVOT;
    sys_gemv_t(&S, h, zero_n, 1.0, rhs);
    chol_solve(L, U, dinv, rhs, x, nx);
    sys_gemv(&S, x, h, -1.0, s); /* h - G x */
    shift_into_cone(s, K);
    chol_solve(L, U, dinv, c, tmpx, nx);
    sys_gemv(&S, tmpx, zero_m, -1.0, z);
    shift_into_cone(z, K);

    double hh = 0.0, cc = 0.0;
    for (int r = 0; r < m; r++) hh += h[r] * h[r];
    for (int j = 0; j < nx; j++) cc += c[j] * c[j];
    double hn = mx(1.0, sqrt(hh)), cn = mx(1.0, sqrt(cc));
    for (int it = 0; it < max_iter; it++) {
        *iters = it;
        /* residuals and convergence test */
        double pcost = 0.0, dcost = 0.0, gap = 0.0;
        for (int j = 0; j < nx; j++) pcost += c[j] * x[j];
        for (int r = 0; r < m; r++) {
            dcost -= h[r] * z[r];
            gap += s[r] * z[r];
        }
        for (int r = 0; r < m; r++) tmp[r] = s[r] - h[r];
        sys_gemv(&S, x, tmp, 1.0, rz); /* G x + s - h */
        sys_gemv_t(&S, z, c, 1.0, rx);
        double pres = 0.0, dres = 0.0;
        for (int r = 0; r < m; r++) pres += rz[r] * rz[r];
        for (int j = 0; j < nx; j++) dres += rx[j] * rx[j];
        pres = sqrt(pres) / hn;
        dres = sqrt(dres) / cn;
        if (!(isfinite(pres) && isfinite(dres) && isfinite(gap))) return NON_FINITE;
        double gtol = tol_gap * mx(1.0, mn(fabs(pcost), fabs(dcost)));
        if (pres <= tol_feas && dres <= tol_feas && gap <= gtol && fabs(pcost - dcost) <= gtol)
            return CONVERGED;
        /* primal infeasibility: z (interior to K = K*) with h^T z < 0 and G^T z = rx - c
         * small against it is a Farkas ray; scaled to h^T z = -1 it proves that no x with
         * ||x|| < 1 / ||G^T z|| is feasible (z^T (h - G x) >= 0 for s in K).  Returned in z,
         * for the caller to verify (ipm.py: infeasibility_radius). */
        if (dcost > 0.0) {
            double gz = 0.0;
            for (int j = 0; j < nx; j++) gz += (rx[j] - c[j]) * (rx[j] - c[j]);
            if (sqrt(gz) <= tol_feas * dcost) {
                double inv = 1.0 / dcost;
                for (int r = 0; r < m; r++) z[r] *= inv;
                return INFEASIBLE;
            }
            /* the ray the iterate shows, before -h^T z itself reaches 1 / tol (ray_try) */
            if (ray != NULL && dcost > RAY_FROM * mx(1.0, fabs(pcost)) && dcost >= ray->next) {
                ray->next = RAY_EVERY * dcost;
                if (ray_try(ray->G, h, z, K, m, nx, ray->m0, tol_feas, ray->w, ray->pair,
                            ray->ratio, &ray->paired, ray->dry, ray->rounds))
                    return INFEASIBLE;
            }
        }
        int near = pres <= REFINE_NEAR * tol_feas && dres <= REFINE_NEAR * tol_feas &&
                   gap <= REFINE_NEAR * gtol;
        int close = pres <= 1e2 * tol_feas && dres <= 1e2 * tol_feas && gap <= 1e2 * gtol &&
                    fabs(pcost - dcost) <= 1e2 * gtol;
        /* scaling and the normal matrix */
        if (!scaling(s, z, K, d, wbar, eta, lam)) return close ? INACCURATE : NOT_INTERIOR;
        if (R != NULL) {
            rows_normal(R, K, d, wbar, eta, H, m, nx, 0);
        } else {
            scale_rows(G, K, d, wbar, eta, Gs, col, nx); /* col: nx <= m doubles (rank G = nx) */
            gram(Gs, H, m, nx, r0);
        }
        if (!cholesky(H, L, U, dinv, nx)) return close ? INACCURATE : ZERO_PIVOT;
        for (int j = 0; j < nx; j++) bx[j] = -rx[j];
        for (int r = 0; r < m; r++) bz[r] = -rz[r];
        /* predictor: ds_t = lam \ (-lam o lam) = -lam */
        for (int r = 0; r < m; r++) ds_t[r] = -lam[r];
        newton_refined(&S, bx, bz, ds_t, dx, ds, dz, dzs, dss, wx, wm, 0);
        double a_aff = mn(mn(1.0, max_step(s, ds, K)), max_step(z, dz, K));
        double om = 1.0 - a_aff;
        double sigma = om * (om * om);
        double mu = gap / nu;
        /* corrector: lam o (...) = -lam o lam - dss o dzs + sigma mu e */
        jordan(lam, lam, K, tmp);
        jordan(dss, dzs, K, tmp2);
        for (int r = 0; r < m; r++) tmp[r] = -tmp[r] - tmp2[r];
        for (int r = 0; r < l; r++) tmp[r] += sigma * mu;
        int a = l;
        for (int k = 0; k < nsoc; k++) {
            tmp[a] += sigma * mu;
            a += (int)K->q[k];
        }
        jordan_div(lam, tmp, K, ds_t);
        int steps = close ? CLOSE_REFINE * refine : near ? refine : 0;
        newton_refined(&S, bx, bz, ds_t, dx, ds, dz, dzs, dss, wx, wm, steps);
        double amax = mn(max_step(s, ds, K), max_step(z, dz, K));
        if (!(amax > 0.0 && all_finite(dx, nx) && all_finite(ds, m) && all_finite(dz, m)))
            return close ? INACCURATE : NON_FINITE;
        double alpha = mn(1.0, 0.99 * amax);
        if (close && alpha < 1e-8) return INACCURATE;
        for (int j = 0; j < nx; j++) x[j] += alpha * dx[j];
        for (int r = 0; r < m; r++) {
            s[r] += alpha * ds[r];
            z[r] += alpha * dz[r];
        }
    }
    *iters = max_iter;
    return MAX_ITER;
}

/* ------------------------------------------------------------------ the batch -------- */

typedef struct {
    const double *G, *h, *c;
    Cone K;
    int m, nx, max_iter, refine;
    double tol_feas, tol_gap;
    double *x, *s, *z;
    int8_t *status;
    int32_t *iters;
    int64_t lo, hi;
    int64_t *next; /* the shared counter of a threaded batch (NULL: solve lo..hi) */
} Slice;

/* Instances a thread takes from the shared counter at a time: the instances of a batch differ
 * in their iteration counts (a force-closure margin program takes 8, one that is not 12, a
 * GFO 10-30), so fixed slices leave one thread waiting for the other; GRAIN = 8 keeps the
 * counter's atomic add below 1e-3 of the work (an instance is 10-100 us). */
#define GRAIN 8

static void *solve_slice(void *arg) {
    Slice *A = (Slice *)arg;
    int m = A->m, nx = A->nx;
    double *w = (double *)malloc(sizeof(double) * work_size(m, nx, A->K.l, A->K.nsoc));
    for (;;) {
        int64_t lo = A->lo, hi = A->hi;
        if (A->next != NULL) {
            lo = __atomic_fetch_add(A->next, (int64_t)GRAIN, __ATOMIC_RELAXED);
            if (lo >= A->hi) break;
            if (hi > lo + GRAIN) hi = lo + GRAIN;
        }
        for (int64_t b = lo; b < hi; b++) {
            if (w == NULL) {
                A->status[b] = NO_MEMORY;
                A->iters[b] = 0;
                continue;
            }
            int it = 0;
            int st = solve_one(A->G + b * m * nx, NULL, A->h + b * m, A->c, &A->K, m, nx,
                               A->tol_feas, A->tol_gap, A->max_iter, A->refine, A->x + b * nx,
                               A->s + b * m, A->z + b * m, &it, w, NULL);
            A->status[b] = (int8_t)st;
            A->iters[b] = it;
        }
        if (A->next == NULL) break;
    }
    free(w);
    return NULL;
}

/* Solve the batch on `nthreads` threads (1: the calling thread).  The threads, the calling one
 * among them, take GRAIN instances at a time from a shared counter until none is left, so a
 * thread that could not be started only leaves its share to the others; each instance is
 * solved alone in its thread's workspace, so the result does not depend on which thread
 * solved it or on the number of threads.  The entry point of the Python function below. */
void sg_ipm_solve_batch(const double *G, const double *h, const double *c, int64_t B, int m,
                        int nx, int l, const int64_t *q, int nsoc, double tol_feas,
                        double tol_gap, int max_iter, int refine, double *x, double *s, double *z,
                        int8_t *status, int32_t *iters, int nthreads) {
    int64_t next = 0;
    Slice base = {G, h, c, {l, nsoc, q}, m, nx, max_iter, refine, tol_feas, tol_gap,
                  x, s, z, status, iters, 0, B, NULL};
    if (nthreads > B) nthreads = (int)B;
    if (nthreads <= 1) {
        solve_slice(&base);
        return;
    }
    pthread_t *th = (pthread_t *)malloc(sizeof(pthread_t) * nthreads);
    int *started = (int *)calloc(nthreads, sizeof(int));
    if (th == NULL || started == NULL) {
        free(th), free(started);
        solve_slice(&base);
        return;
    }
    base.next = &next;
    for (int t = 1; t < nthreads; t++)
        started[t] = pthread_create(&th[t], NULL, solve_slice, &base) == 0;
    solve_slice(&base);
    for (int t = 1; t < nthreads; t++)
        if (started[t]) pthread_join(th[t], NULL);
    free(th), free(started);
}

/* ------------------------------------------------------------------ Python binding --- */

#include "_buffers.h"

/* l + sum(q), or -1 when a cone has fewer than one row or more than 2^20. */
static int64_t cone_rows(long l, const int64_t *q, Py_ssize_t nq) {
    int64_t sum = l;
    for (Py_ssize_t k = 0; k < nq; k++) {
        if (q[k] < 1 || q[k] > (1 << 20)) return -1; /* no sum can wrap */
        sum += q[k];
    }
    return sum;
}

/* solve_batch(G, h, c, l, q, tol_feas, tol_gap, max_iter, refine, x, s, z, status, iters,
 *             nthreads) -> None; shapes are read from B, m, nx = x, s rows (see ipm.py). */
static PyObject *py_solve_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    static const char fn[] = "solve_batch";
    if (nargs != 18) {
        PyErr_SetString(PyExc_TypeError,
                        "solve_batch: expected 18 arguments (G, h, c, q, x, s, z, status, "
                        "iters, B, m, nx, l, tol_feas, tol_gap, max_iter, refine, nthreads)");
        return NULL;
    }
    long long B = PyLong_AsLongLong(args[9]);
    long m = PyLong_AsLong(args[10]), nx = PyLong_AsLong(args[11]), l = PyLong_AsLong(args[12]);
    double tol_feas = PyFloat_AsDouble(args[13]), tol_gap = PyFloat_AsDouble(args[14]);
    long max_iter = PyLong_AsLong(args[15]), refine = PyLong_AsLong(args[16]);
    long nthreads = PyLong_AsLong(args[17]);
    if (PyErr_Occurred()) return NULL;
    /* nx <= m: the method needs rank G = nx (and scale_rows' column scratch holds m) */
    if (B < 0 || m < 1 || nx < 1 || nx > m || l < 0 || l > m || m > (1 << 20) ||
        nx > (1 << 12)) {
        PyErr_SetString(PyExc_ValueError, "solve_batch: sizes out of range");
        return NULL;
    }
    Py_buffer v[9];
    for (int i = 0; i < 9; i++) v[i].obj = NULL;
    const Py_ssize_t d = sizeof(double);
    Py_ssize_t nq = 0;
    int ok = 1;
    ok = ok && get_buf(fn, args[0], &v[0], 0, d * B * m * nx, "G");
    ok = ok && get_buf(fn, args[1], &v[1], 0, d * B * m, "h");
    ok = ok && get_buf(fn, args[2], &v[2], 0, d * nx, "c");
    if (ok) {
        ok = PyObject_GetBuffer(args[3], &v[3], PyBUF_C_CONTIGUOUS) == 0;
        nq = ok ? v[3].len / (Py_ssize_t)sizeof(int64_t) : 0;
    }
    ok = ok && get_buf(fn, args[4], &v[4], 1, d * B * nx, "x");
    ok = ok && get_buf(fn, args[5], &v[5], 1, d * B * m, "s");
    ok = ok && get_buf(fn, args[6], &v[6], 1, d * B * m, "z");
    ok = ok && get_buf(fn, args[7], &v[7], 1, B, "status");
    ok = ok && get_buf(fn, args[8], &v[8], 1, 4 * B, "iters");
    if (ok) {
        if (cone_rows(l, (const int64_t *)v[3].buf, nq) != m) {
            PyErr_SetString(PyExc_ValueError, "solve_batch: l + sum(q) != m (or a cone < 1)");
            ok = 0;
        }
    }
    if (ok && B > 0) {
        Py_BEGIN_ALLOW_THREADS;
        sg_ipm_solve_batch((const double *)v[0].buf, (const double *)v[1].buf,
                           (const double *)v[2].buf, B, (int)m, (int)nx, (int)l,
                           (const int64_t *)v[3].buf, (int)nq, tol_feas, tol_gap, (int)max_iter,
                           (int)refine, (double *)v[4].buf, (double *)v[5].buf,
                           (double *)v[6].buf, (int8_t *)v[7].buf, (int32_t *)v[8].buf,
                           (int)nthreads);
        Py_END_ALLOW_THREADS;
    }
    for (int i = 0; i < 9; i++)
        if (v[i].obj != NULL) PyBuffer_Release(&v[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* solve_rows(B, ref, alpha, gstart, h, c, q, x, s, z, status, iters, m, nx, l, nb, tol_feas,
 *            tol_gap, max_iter, refine) -> None: one program with structured rows (see Rows;
 * B (r, nb), r = gstart[-1]; ref (m,) int64, alpha (m,), gstart (ng + 1,) int64), solved on the
 * calling thread; the outputs as solve_batch's with B = 1. */
static PyObject *py_solve_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    static const char fn[] = "solve_rows";
    if (nargs != 20) {
        PyErr_SetString(PyExc_TypeError,
                        "solve_rows: expected 20 arguments (B, ref, alpha, gstart, h, c, q, x, s, "
                        "z, status, iters, m, nx, l, nb, tol_feas, tol_gap, max_iter, refine)");
        return NULL;
    }
    long m = PyLong_AsLong(args[12]), nx = PyLong_AsLong(args[13]);
    long l = PyLong_AsLong(args[14]), nb = PyLong_AsLong(args[15]);
    double tol_feas = PyFloat_AsDouble(args[16]), tol_gap = PyFloat_AsDouble(args[17]);
    long max_iter = PyLong_AsLong(args[18]), refine = PyLong_AsLong(args[19]);
    if (PyErr_Occurred()) return NULL;
    if (m < 1 || nx < 1 || nx > m || l < 0 || l > m || nb < 0 || nb > nx || m > (1 << 20) ||
        nx > (1 << 12)) {
        PyErr_SetString(PyExc_ValueError, "solve_rows: sizes out of range");
        return NULL;
    }
    Py_buffer v[12];
    for (int i = 0; i < 12; i++) v[i].obj = NULL;
    const Py_ssize_t d = sizeof(double), i8 = sizeof(int64_t);
    Py_ssize_t nq = 0, ng = 0;
    long r = 0;
    int ok = PyObject_GetBuffer(args[3], &v[3], PyBUF_C_CONTIGUOUS) == 0;
    if (ok) {
        ng = v[3].len / i8 - 1;
        const int64_t *gs = (const int64_t *)v[3].buf;
        ok = v[3].len % i8 == 0 && ng >= 0 && gs[0] == 0;
        for (Py_ssize_t g = 0; ok && g < ng; g++)
            ok = gs[g + 1] >= gs[g] && gs[g + 1] - gs[g] <= ROWS_GROUP_MAX;
        r = ok ? (long)gs[ng] : 0;
        ok = ok && r <= (1 << 20);
        if (!ok)
            PyErr_SetString(PyExc_ValueError,
                            "solve_rows: gstart not 0 <= ... increasing by at most 1024 rows");
    }
    ok = ok && get_buf(fn, args[0], &v[0], 0, d * r * nb, "B");
    ok = ok && get_buf(fn, args[1], &v[1], 0, i8 * m, "ref");
    ok = ok && get_buf(fn, args[2], &v[2], 0, d * m, "alpha");
    ok = ok && get_buf(fn, args[4], &v[4], 0, d * m, "h");
    ok = ok && get_buf(fn, args[5], &v[5], 0, d * nx, "c");
    if (ok) {
        ok = PyObject_GetBuffer(args[6], &v[6], PyBUF_C_CONTIGUOUS) == 0;
        nq = ok ? v[6].len / i8 : 0;
    }
    ok = ok && get_buf(fn, args[7], &v[7], 1, d * nx, "x");
    ok = ok && get_buf(fn, args[8], &v[8], 1, d * m, "s");
    ok = ok && get_buf(fn, args[9], &v[9], 1, d * m, "z");
    ok = ok && get_buf(fn, args[10], &v[10], 1, 1, "status");
    ok = ok && get_buf(fn, args[11], &v[11], 1, 4, "iters");
    if (ok) {
        const int64_t *ref = (const int64_t *)v[1].buf;
        int64_t sum = cone_rows(l, (const int64_t *)v[6].buf, nq);
        for (long i = 0; i < m; i++)
            if (ref[i] >= r + nx) sum = -1;
        if (sum != m) {
            PyErr_SetString(PyExc_ValueError,
                            "solve_rows: l + sum(q) != m, a cone < 1 or ref >= r + nx");
            ok = 0;
        }
    }
    double *w = NULL;
    int *iw = NULL;
    Rows R;
    Cone K = {(int)l, (int)nq, ok ? (const int64_t *)v[6].buf : NULL};
    if (ok) {
        R.B = (const double *)v[0].buf;
        R.alpha = (const double *)v[2].buf;
        R.ref = (const int64_t *)v[1].buf;
        R.r = (int)r, R.nb = (int)nb, R.ng = (int)ng;
        R.gstart = (const int64_t *)v[3].buf;
        w = (double *)malloc(sizeof(double) * (work_size((int)m, (int)nx, (int)l, (int)nq) +
                                               rows_doubles(R.gstart, (int)ng, (int)nb, (int)r,
                                                            (int)m)));
        iw = (int *)malloc(sizeof(int) * ((size_t)r + l + nq + ng + m + 1));
        if (w == NULL || iw == NULL) {
            PyErr_NoMemory();
            ok = 0;
        }
    }
    if (ok && !rows_setup(&R, &K, (int)m, w + work_size((int)m, (int)nx, (int)l, (int)nq), iw)) {
        PyErr_SetString(PyExc_ValueError,
                        "solve_rows: a cone block mixes unit rows and rows of B, or two groups");
        ok = 0;
    }
    if (ok) {
        int it = 0, st;
        Py_BEGIN_ALLOW_THREADS;
        st = solve_one(NULL, &R, (const double *)v[4].buf, (const double *)v[5].buf, &K, (int)m,
                       (int)nx, tol_feas, tol_gap, (int)max_iter, (int)refine, (double *)v[7].buf,
                       (double *)v[8].buf, (double *)v[9].buf, &it, w, NULL);
        Py_END_ALLOW_THREADS;
        *(int8_t *)v[10].buf = (int8_t)st;
        *(int32_t *)v[11].buf = it;
    }
    free(w);
    free(iw);
    for (int i = 0; i < 12; i++)
        if (v[i].obj != NULL) PyBuffer_Release(&v[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

/* solve_single(E, f0, lim_ptr, lim_idx, lim_val, G_fixed, c, q, spec, x, z, f, out, h_tail, m,
 *              nx, l, m0, nf, f_min, f_max, tol, max_iter, refine, owner[, ref, alpha, gstart])
 *     -> (status, iterations, largest contact force norm, infeasibility radius): the single
 * solve's program of a fixed-row pattern (forces.batch.single_program: G = G_fixed with
 * -(M E) in its first m0 rows and ne = nx - 1 columns, h = M_lim (f0, f_min, f_max) followed
 * by h_tail (m - m0,), the reduced f2 epigraph's (rho, E^T f0) or nothing) assembled, solved
 * on the calling thread and certified (certify, as gfo_certificates) in one call: x (nx,),
 * z (m,), f (nf,), out (11,) written; owner (nf,) int64 the contact of each component of f that
 * is a force (-1: none, e.g. a soft finger's moment), whose norms ||f_i|| (each sum of squares
 * in component order) give the largest returned (the f_max check of the relaxation).
 * M_lim = [M, f_min column, f_max column] (m0, nf + 2) comes as its nonzeros (CSR: lim_ptr
 * (m0 + 1,) int64, lim_idx (nnz,) int64 increasing within a row, lim_val (nnz,)): a row of M
 * has one or two nonzeros, so the dense form's O(m0 nf) scan per call was the assembly's
 * largest term at 20 contacts and more.
 * With three more arguments (ref, alpha, gstart: the program's rows as multiples of rows of
 * E or of unit vectors, as solve_rows' with B = E, gstart[-1] = nf) the method runs on those
 * structured rows (the normal matrix per contact group) instead of the dense G, which is still
 * assembled for the certificates.  Returns (status, iterations, largest contact force norm,
 * infeasibility radius): the radius z proves (farkas_radius) where the status is INFEASIBLE,
 * else 0. */
static PyObject *py_solve_single(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    static const char fn[] = "solve_single";
    if (nargs != 25 && nargs != 28) {
        PyErr_SetString(PyExc_TypeError,
                        "solve_single: expected 25 or 28 arguments (E, f0, lim_ptr, lim_idx, "
                        "lim_val, G_fixed, c, q, spec, x, z, f, out, h_tail, m, nx, l, m0, nf, "
                        "f_min, f_max, tol, max_iter, refine, owner[, ref, alpha, gstart])");
        return NULL;
    }
    long m = PyLong_AsLong(args[14]), nx = PyLong_AsLong(args[15]), l = PyLong_AsLong(args[16]);
    long m0 = PyLong_AsLong(args[17]), nf = PyLong_AsLong(args[18]);
    double f_min = PyFloat_AsDouble(args[19]), f_max = PyFloat_AsDouble(args[20]);
    double tol = PyFloat_AsDouble(args[21]);
    long max_iter = PyLong_AsLong(args[22]), refine = PyLong_AsLong(args[23]);
    if (PyErr_Occurred()) return NULL;
    long ne = nx - 1;
    if (m < 1 || nx < 2 || nx > m || nf < 1 || l < 0 || l > m || m0 < 1 || m > (1 << 20) ||
        nx > (1 << 12) || nf > (1 << 20) || !(m == m0 || m == m0 + ne + 1)) {
        PyErr_SetString(PyExc_ValueError, "solve_single: sizes out of range");
        return NULL;
    }
    Py_buffer v[18];
    for (int i = 0; i < 18; i++) v[i].obj = NULL;
    const Py_ssize_t d = sizeof(double), i8 = sizeof(int64_t);
    Py_ssize_t nq = 0, ng = 0;
    const int rows = nargs == 28;
    int ok = get_buf(fn, args[0], &v[0], 0, d * nf * ne, "E");
    ok = ok && get_buf(fn, args[1], &v[1], 0, d * nf, "f0");
    /* M_lim = [M, the f_min and f_max columns of h] (m0, nf + 2) by its nonzeros, row by row
     * in increasing columns (CSR): lim_ptr (m0 + 1,), lim_idx and lim_val (nnz,) */
    ok = ok && get_buf(fn, args[2], &v[2], 0, i8 * (m0 + 1), "lim_ptr");
    Py_ssize_t nnz = 0;
    if (ok) {
        const int64_t *pt = (const int64_t *)v[2].buf;
        ok = pt[0] == 0;
        for (long i = 0; ok && i < m0; i++) ok = pt[i + 1] >= pt[i] && pt[i + 1] - pt[i] <= nf + 2;
        if (!ok)
            PyErr_SetString(PyExc_ValueError,
                            "solve_single: lim_ptr not from 0 increasing by at most nf + 2");
        nnz = ok ? (Py_ssize_t)pt[m0] : 0;
    }
    ok = ok && get_buf(fn, args[3], &v[3], 0, i8 * nnz, "lim_idx");
    ok = ok && get_buf(fn, args[4], &v[17], 0, d * nnz, "lim_val");
    if (ok) {
        const int64_t *pt = (const int64_t *)v[2].buf, *ix = (const int64_t *)v[3].buf;
        for (long i = 0; ok && i < m0; i++)
            for (int64_t p = pt[i]; ok && p < pt[i + 1]; p++)
                ok = ix[p] >= (p > pt[i] ? ix[p - 1] + 1 : 0) && ix[p] < nf + 2;
        if (!ok)
            PyErr_SetString(PyExc_ValueError,
                            "solve_single: lim_idx not increasing in 0 .. nf + 1 within a row");
    }
    ok = ok && get_buf(fn, args[5], &v[4], 0, d * m * nx, "G_fixed");
    ok = ok && get_buf(fn, args[6], &v[5], 0, d * nx, "c");
    if (ok) {
        ok = PyObject_GetBuffer(args[7], &v[6], PyBUF_C_CONTIGUOUS) == 0;
        nq = ok ? v[6].len / (Py_ssize_t)sizeof(int64_t) : 0;
    }
    ok = ok && get_buf(fn, args[8], &v[7], 0, 10 * (Py_ssize_t)sizeof(int64_t), "spec");
    ok = ok && get_buf(fn, args[9], &v[8], 1, d * nx, "x");
    ok = ok && get_buf(fn, args[10], &v[9], 1, d * m, "z");
    ok = ok && get_buf(fn, args[11], &v[10], 1, d * nf, "f");
    ok = ok && get_buf(fn, args[12], &v[11], 1, d * 11, "out");
    ok = ok && get_buf(fn, args[13], &v[12], 0, d * (m - m0), "h_tail");
    ok = ok && get_buf(fn, args[24], &v[13], 0, (Py_ssize_t)sizeof(int64_t) * nf, "owner");
    long nk = 0; /* contacts: 1 + the largest owner */
    if (ok) {
        const int64_t *ow = (const int64_t *)v[13].buf;
        for (long i = 0; i < nf && ok; i++) {
            if (ow[i] < -1 || ow[i] >= nf) ok = 0;
            else if (ow[i] + 1 > nk) nk = (long)ow[i] + 1;
        }
        if (!ok) PyErr_SetString(PyExc_ValueError, "solve_single: owner not in -1 .. nf - 1");
    }
    if (ok && rows) { /* the structured rows: every index checked before it is used */
        ok = get_buf(fn, args[25], &v[14], 0, i8 * m, "ref");
        ok = ok && get_buf(fn, args[26], &v[15], 0, d * m, "alpha");
        ok = ok && PyObject_GetBuffer(args[27], &v[16], PyBUF_C_CONTIGUOUS) == 0;
        if (ok) {
            const int64_t *gs = (const int64_t *)v[16].buf, *ref = (const int64_t *)v[14].buf;
            ng = v[16].len / i8 - 1;
            ok = v[16].len % i8 == 0 && ng >= 1 && gs[0] == 0 && gs[ng] == nf;
            for (Py_ssize_t g = 0; ok && g < ng; g++)
                ok = gs[g + 1] >= gs[g] && gs[g + 1] - gs[g] <= ROWS_GROUP_MAX;
            for (long i = 0; ok && i < m; i++) ok = ref[i] < nf + nx;
            if (!ok)
                PyErr_SetString(PyExc_ValueError,
                                "solve_single: gstart not 0 <= ... <= nf increasing from 0 to nf "
                                "by at most 1024 rows, or ref >= nf + nx");
        }
    }
    const int64_t *q = ok ? (const int64_t *)v[6].buf : NULL;
    const int64_t *spec = ok ? (const int64_t *)v[7].buf : NULL;
    if (ok && (cone_rows(l, q, nq) != m || spec[0] != l || !certify_spec_ok(spec, q, (long)nq, m))) {
        PyErr_SetString(PyExc_ValueError,
                        "solve_single: l + sum(q) != m, a cone < 1 or spec's rows out of range");
        ok = 0;
    }
    double *buf = NULL, fnorm = 0.0, radius = 0.0;
    int *iw = NULL;
    int st = 0, it = 0;
    Rows R;
    /* extra: the contacts' norms (nk,), then farkas_radius's scratch (2 nx,) */
    size_t work = work_size((int)m, (int)nx, (int)l, (int)nq), extra = (size_t)nk + 2 * (size_t)nx;
    /* the early ray test's workspace and its pairs (ray_try), after the rows' */
    size_t ray_d = 0, ray_w = 0;
    int *ray_pairs = NULL;
    if (ok) {
        Cone K = {(int)l, (int)nq, q};
        ray_d = ray_doubles((int)m, (int)nx, ray_nmax(&K, (int)m0));
        ray_w = ray_d + (size_t)nq;
    }
    size_t rd = 0; /* the structured rows' workspace (rows_doubles), after work + extra */
    if (ok) {
        if (rows) {
            R.B = (const double *)v[0].buf;
            R.alpha = (const double *)v[15].buf;
            R.ref = (const int64_t *)v[14].buf;
            R.r = (int)nf, R.nb = (int)ne, R.ng = (int)ng;
            R.gstart = (const int64_t *)v[16].buf;
            rd = rows_doubles(R.gstart, (int)ng, (int)ne, (int)nf, (int)m);
            iw = (int *)malloc(sizeof(int) * ((size_t)nf + l + nq + ng + m + 1));
        }
        size_t need = (size_t)m * nx + 2 * (size_t)m + work + extra + rd + ray_w;
        buf = (double *)malloc(sizeof(double) * need);
        ray_pairs = (int *)malloc(sizeof(int) * ((size_t)nq + 1));
        if (buf == NULL || ray_pairs == NULL || (rows && iw == NULL)) {
            PyErr_NoMemory();
            ok = 0;
        }
    }
    if (ok && rows) {
        Cone K = {(int)l, (int)nq, q};
        double *rw = buf + (size_t)m * nx + 2 * (size_t)m + work + extra;
        if (!rows_setup(&R, &K, (int)m, rw, iw)) {
            PyErr_SetString(PyExc_ValueError, "solve_single: a cone block mixes unit rows and "
                                              "rows of E, or two groups");
            ok = 0;
        }
    }
    if (ok) {
        const double *E = (const double *)v[0].buf, *f0 = (const double *)v[1].buf;
        const int64_t *lp = (const int64_t *)v[2].buf, *li = (const int64_t *)v[3].buf;
        const double *lv = (const double *)v[17].buf;
        double *G = buf, *h = buf + (size_t)m * nx, *s = h + m, *w = s + m;
        Cone K = {(int)l, (int)nq, q};
        /* the ray test's switches read under the GIL (py_farkas_ray* set them under it) */
        const int ray_on = farkas_ray_on, ray_dry = farkas_ray_dry;
        const int ray_rounds = farkas_ray_rounds;
        Py_BEGIN_ALLOW_THREADS;
        memcpy(G, v[4].buf, sizeof(double) * m * nx);
        /* G's first m0 rows -(M E) over M's nonzeros, and h = M_lim (f0, f_min, f_max) with
         * each row's sum in column order from 0: the sums over the dense rows bit for bit (a
         * zero entry's product +-0 leaves a sum unchanged, f0 and the limits being finite) */
        /* the caller's arrays are read again here without the GIL: each index bounded at its
         * use as well, so that a buffer another thread rewrote after the checks cannot lead
         * outside E, f0 or the nonzeros (the plan's own arrays are read-only) */
        for (long i = 0; i < m0; i++) {
            double *gi = G + i * nx, t = 0.0;
            int64_t p0 = lp[i] < 0 ? 0 : lp[i], p1 = lp[i + 1] > nnz ? nnz : lp[i + 1];
            for (int64_t p = p0; p < p1; p++) {
                long k = (long)li[p];
                double a = lv[p];
                if (k < 0 || k > nf + 1) continue;
                if (k < nf) {
                    const double *ek = E + k * ne;
                    double na = -a; /* -M: negation is exact */
                    for (long j = 0; j < ne; j++) gi[j] += na * ek[j];
                    t += a * f0[k];
                } else {
                    t += a * (k == nf ? f_min : f_max);
                }
            }
            h[i] = t;
        }
        memcpy(h + m0, v[12].buf, sizeof(double) * (m - m0)); /* (rho, E^T f0) */
        double *ray_buf = w + work + extra + rd;
        RayCtx ray = {G, (int)m0, 0, ray_dry, ray_rounds, ray_buf, ray_buf + ray_d, 0.0,
                      ray_pairs};
        st = solve_one(rows ? NULL : G, rows ? &R : NULL, h, (const double *)v[5].buf, &K,
                       (int)m, (int)nx, tol, tol, (int)max_iter, (int)refine, (double *)v[8].buf,
                       s, (double *)v[9].buf, &it, w, ray_on ? &ray : NULL);
        certify(G, h, (const double *)v[5].buf, (const double *)v[8].buf,
                (const double *)v[9].buf, E, f0, q, spec, m, nx, nf, ne, (long)nq, s,
                (double *)v[10].buf, (double *)v[11].buf);
        double *acc = w + work; /* (nk,), then (2 nx,) for the radius */
        if (st == INFEASIBLE)
            radius = farkas_radius(G, h, (const double *)v[9].buf, &K, (int)m, (int)nx, acc + nk);
        const int64_t *ow = (const int64_t *)v[13].buf;
        const double *fv = (const double *)v[10].buf;
        for (long i = 0; i < nk; i++) acc[i] = 0.0;
        for (long i = 0; i < nf; i++)
            if (ow[i] >= 0 && ow[i] < nk) acc[ow[i]] += fv[i] * fv[i]; /* bounded at use */
        for (long i = 0; i < nk; i++) { /* a NaN propagates (the caller's test then fails) */
            double r = sqrt(acc[i]);
            if (r > fnorm || isnan(r)) fnorm = r;
        }
        Py_END_ALLOW_THREADS;
    }
    free(buf);
    free(iw);
    free(ray_pairs);
    for (int i = 0; i < 18; i++)
        if (v[i].obj != NULL) PyBuffer_Release(&v[i]);
    if (!ok) return NULL;
    return Py_BuildValue("(iidd)", st, it, fnorm, radius);
}

/* Set *flag to arg's truth, return the previous setting (py_farkas_ray, py_farkas_ray_dry). */
static PyObject *swap_flag(int *flag, PyObject *arg) {
    int on = PyObject_IsTrue(arg);
    if (on < 0) return NULL;
    int was = *flag;
    *flag = on;
    return PyBool_FromLong(was);
}
/* farkas_ray(on) -> the previous setting: whether solve_single tries the early ray test
 * (ray_try; on by default); for benchmarks' same-run A/B and the tests' comparison. */
static PyObject *py_farkas_ray(PyObject *self, PyObject *arg) {
    (void)self;
    return swap_flag(&farkas_ray_on, arg);
}

/* farkas_ray_dry(on) -> the previous setting: whether the early ray test's tries are made but
 * never accepted (the tests' check that a failed try changes no bit of a solve). */
static PyObject *py_farkas_ray_dry(PyObject *self, PyObject *arg) {
    (void)self;
    return swap_flag(&farkas_ray_dry, arg);
}

/* farkas_ray_rounds(n) -> the previous setting: how many times a try drops the blocks its
 * projection took out of the cone and projects again (ray_try; RAY_ROUNDS by default, 0: one
 * projection per try); for benchmarks' same-run A/B and the tests. */
static PyObject *py_farkas_ray_rounds(PyObject *self, PyObject *arg) {
    (void)self;
    long n = PyLong_AsLong(arg);
    if (n == -1 && PyErr_Occurred()) return NULL;
    if (n < 0 || n > 64) {
        PyErr_SetString(PyExc_ValueError, "farkas_ray_rounds: expected 0 .. 64");
        return NULL;
    }
    int was = farkas_ray_rounds;
    farkas_ray_rounds = (int)n;
    return PyLong_FromLong(was);
}

/* farkas_ray_stats(reset) -> (tries, proved, no block kept, zero pivot, h^T w >= 0, out of
 * the cone, radius short, projections, columns): the early ray test's tries since the last
 * reset (_farkas_ray.h: ray_tries, ray_outcome, ray_projections, ray_cols), then zeroed if
 * reset is true. */
static PyObject *py_farkas_ray_stats(PyObject *self, PyObject *arg) {
    (void)self;
    int reset = PyObject_IsTrue(arg);
    if (reset < 0) return NULL;
    long o[RAY_OUTCOMES];
    for (int k = 0; k < RAY_OUTCOMES; k++) o[k] = RAY_TAKE(ray_outcome[k], reset);
    long tries = RAY_TAKE(ray_tries, reset), proj = RAY_TAKE(ray_projections, reset);
    long cols = RAY_TAKE(ray_cols, reset);
    return Py_BuildValue("(lllllllll)", tries, o[RAY_PROVED], o[RAY_EMPTY], o[RAY_PIVOT],
                         o[RAY_HZ], o[RAY_CONE], o[RAY_SHORT], proj, cols);
}

static PyMethodDef methods[] = {
    {"farkas_ray_rounds", (PyCFunction)py_farkas_ray_rounds, METH_O,
     "Set how many times a try drops the blocks out of the cone and projects again."},
    {"farkas_ray_stats", (PyCFunction)py_farkas_ray_stats, METH_O,
     "The early Farkas ray test's tries by outcome since the last reset (then reset if true)."},
    {"farkas_ray_dry", (PyCFunction)py_farkas_ray_dry, METH_O,
     "Set whether the early Farkas ray test's tries are never accepted; returns the previous."},
    {"farkas_ray", (PyCFunction)py_farkas_ray, METH_O,
     "Set whether solve_single tries the early Farkas ray test; returns the previous setting."},
    {"solve_batch", (PyCFunction)(void (*)(void))py_solve_batch, METH_FASTCALL,
     "Solve a batch of cone programs in place (see synergrasp.forces.batch.ipm)."},
    {"solve_rows", (PyCFunction)(void (*)(void))py_solve_rows, METH_FASTCALL,
     "Solve one cone program with structured rows in place (see synergrasp.forces.batch.ipm)."},
    {"solve_single", (PyCFunction)(void (*)(void))py_solve_single, METH_FASTCALL,
     "Assemble, solve and certify the single solve's program (see forces.batch.single)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ipm",
    "The compiled interior-point method (C99); see synergrasp.forces.batch.ipm.", -1, methods,
    NULL, NULL, NULL, NULL,
};

/* SOLVE_SINGLE_VERSION: 2 since solve_single takes the force components' contacts (owner) and
 * returns the largest contact force norm, 3 since it takes the structured rows (optional) and
 * returns the infeasibility radius, 4 since it takes M_lim by its nonzeros (lim_ptr, lim_idx,
 * lim_val) instead of neg_M and M_lim dense; a caller finding an older build (no attribute: 1) does not
 * call it (forces.batch.single: the program assembled, solved, certified apart). */
PyMODINIT_FUNC PyInit__ipm(void) {
    sg_isa = isa_level();
    certify_isa = sg_isa; /* _certify_core.h's orthonormality residual (from 16 columns) */
    PyObject *mod = PyModule_Create(&module);
    if (mod != NULL && (PyModule_AddIntConstant(mod, "SOLVE_SINGLE_VERSION", 4) < 0 ||
                        PyModule_AddIntConstant(mod, "AVX2", sg_isa >= 1) < 0 ||
                        PyModule_AddIntConstant(mod, "AVX512", sg_isa >= 2) < 0 ||
                        PyModule_AddIntConstant(mod, "ISA", sg_isa) < 0)) {
        Py_DECREF(mod);
        return NULL;
    }
    return sg_stamped(mod);
}
