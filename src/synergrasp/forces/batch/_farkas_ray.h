/* The Farkas ray of a single solve, proved early: included by _ipm.c after its Cone and
 * Cholesky routines, before solve_one (which calls ray_try when given a RayCtx: solve_single's,
 * holding the dense G, on the dense and on the structured rows alike).
 *
 * Why.  On an infeasible GFO the infeasible-start method's dual iterate z is a dual-feasible
 * point (G^T z = -c + the dual residual, O(1)) plus a growing multiple of a Farkas ray, so the
 * ratio it proves, -h^T z / ||G^T z|| (farkas_radius), grows only as h^T z does: 15-26
 * iterations to 1e8 on the not-force-closure grasps of benchmarks/bench_solve_growth.py at
 * c = 20.  The ray itself is visible much earlier: a few contacts' duals grow geometrically,
 * the others stay O(1).  ray_try builds a candidate w from z that is exactly in the cone and
 * has G^T w = 0 to rounding, so that its radius is ~1e14 as soon as the support is clear:
 *
 *   1. w = z on the rows before m0 (the epigraph block, whose head is t's dual, must be 0 in
 *      a ray: G^T w's t entry), 0 after;
 *   2. a friction cone's head row that is a positive multiple of an orthant row (f_n and
 *      f_n - f_min) takes RAY_SHIFT of that row's dual (G^T w unchanged): the cone dual the
 *      method keeps on its boundary becomes interior by the orthant dual's size;
 *   3. blocks below RAY_SUPPORT times the largest entry are set to 0 (0 is in every cone);
 *   4. the residual r = G^T w is removed by the least change in the barrier's metric at w:
 *      delta = -Hi G (G^T Hi G)^-1 r over the blocks kept, Hi the inverse Hessian of the
 *      cone's log barrier at w (orthant w_j^2; a second-order cone w w^T - det(w)/2 J, J =
 *      diag(1, -1, ..)), so that delta^T Hi^-1 delta = r^T (G^T Hi G)^-1 r: a change within
 *      the Dikin ellipsoid of w, inside the cone, as soon as r is small against w's growth (a
 *      cone dual near its boundary moves mostly along itself).  G^T Hi G is formed per cone
 *      block (ray_columns: n columns per contact, the paired orthant row on the cone's head);
 *      where the change takes blocks out of the cone, those blocks are set to 0 too and 4 is
 *      repeated from 3's w, up to RAY_ROUNDS times (ray_drop: an active set; the blocks that
 *      leave are those whose dual is not yet the ray's);
 *   5. the candidate is accepted only by farkas_radius, the test applied to the method's own
 *      ray (z in the cone, h^T z < 0, -h^T z / ||G^T z|| >= 1 / tol), and returned in z
 *      scaled to h^T z = -1, as that ray is.  The heuristics of 1-4 only pick the candidate:
 *      a wrong pick fails the test and the method goes on.
 *
 * Tried when -h^T z exceeds RAY_FROM max(1, |c^T x|) and has grown RAY_EVERY times since the
 * last try: per projection an O(nx^2 n_cols) product (gram_tiles) and an nx Cholesky, one try
 * per infeasible solve mostly, none on a feasible one near its optimum (h^T z near -c^T x
 * there).  Measured on the not-force-closure growth grasps (iterations, this test / one
 * projection per try / without the test): c = 20 6, 7, 5, 6, 5 / 8, 7, 6, 10, 7 / 17, 18 (a
 * zero pivot), 16, 26, 15; c = 25 5-7 / 8-14 / 15-20; c = 30 6-9 / 8-13 / 15-20.  Earlier
 * tuning with one projection per try: RAY_SUPPORT 3e-4 against 1e-3, c = 20 #5 10 against 16
 * iterations; RAY_EVERY 2 against 4: c = 20 #5 10 against 19.  With the rounds, 24 grasps per
 * c = 6..30 (595 iterations, 93 tries on the infeasible programs; 3e-4: 593, 95, and 266
 * projections against 192): RAY_SUPPORT 3e-3; 1e-2 stops c = 20 #4 at 16 instead of 5;
 * RAY_FROM 5 or 7 560 or 575 iterations but 253 or 211 projections and a try on a feasible
 * program (c = 20 3% faster, c = 10 10% slower): 10 kept.  A weight per block by its size
 * instead of the barrier metric (a cone near its boundary kept on its own ray) decided c = 20
 * #5 and the c = 25 grasps at 15-26 iterations. */
#ifndef SG_FARKAS_RAY_H
#define SG_FARKAS_RAY_H

#ifndef RAY_SHIFT
#define RAY_SHIFT 0.5
#endif
#ifndef RAY_SUPPORT
#define RAY_SUPPORT 3e-3
#endif
#ifndef RAY_FROM
#define RAY_FROM 10.0
#endif
#ifndef RAY_EVERY
#define RAY_EVERY 2.0
#endif
/* Projections after the first per try (step 4's active set).  On the 76 programs of 24 growth
 * grasps per c = 6..30 without an optimum, iterations (tries, projections) with 0..5 and 8:
 * 729 (194, 194), 634 (126, 211), 601 (99, 196), 595 (93, 192), 595, 595, 593 (92, 196). */
#ifndef RAY_ROUNDS
#define RAY_ROUNDS 3
#endif

/* What the tries made since the last farkas_ray_stats(reset): how many, how each ended (a
 * ray proved, accepted or refused dry; no block kept; a zero pivot; h^T w >= 0; w out of the
 * cone; a radius below 1 / tol), the projections (ray_project) and the columns of M summed
 * over them.  For the benchmark's profile (benchmarks/solve_profile.py); counted with relaxed
 * atomic adds (GCC, Clang), since solves on several threads may count at once. */
enum { RAY_PROVED, RAY_EMPTY, RAY_PIVOT, RAY_HZ, RAY_CONE, RAY_SHORT, RAY_OUTCOMES };
static long ray_tries = 0, ray_projections = 0, ray_cols = 0, ray_outcome[RAY_OUTCOMES];
#if defined(__GNUC__)
#define RAY_COUNT(x, n) __atomic_fetch_add(&(x), (long)(n), __ATOMIC_RELAXED)
#define RAY_TAKE(x, reset)                                  \
    ((reset) ? __atomic_exchange_n(&(x), 0L, __ATOMIC_RELAXED) \
             : __atomic_load_n(&(x), __ATOMIC_RELAXED))
#else
#define RAY_COUNT(x, n) ((x) += (n))
#define RAY_TAKE(x, reset) ray_take_plain(&(x), (reset))
static long ray_take_plain(long *x, int reset) {
    long v = *x;
    if (reset) *x = 0;
    return v;
}
#endif

/* The infeasibility radius that z proves for G x + s = h, s in K (ipm.py:
 * infeasibility_radius, the same formula): -h^T z / ||G^T z|| where z lies in K (self-dual) and
 * h^T z < 0 (inf where G^T z = 0), else 0.  gz (2 nx,) scratch (G^T z, then zeros). */
static double farkas_radius(const double *G, const double *h, const double *z, const Cone *K,
                            int m, int nx, double *gz) {
    double hz = 0.0;
    for (int i = 0; i < m; i++) hz += h[i] * z[i];
    int in = 1;
    for (int i = 0; i < K->l; i++)
        if (!(z[i] >= 0.0)) in = 0;
    int a = K->l;
    for (int k = 0; k < K->nsoc; k++) {
        int n = (int)K->q[k];
        double t = 0.0;
        for (int i = a + 1; i < a + n; i++) t += z[i] * z[i];
        if (!(z[a] >= sqrt(t))) in = 0;
        a += n;
    }
    if (!(in && hz < 0.0)) return 0.0;
    double *zero = gz + nx;
    for (int j = 0; j < nx; j++) zero[j] = 0.0;
    gemv_t(G, z, zero, 1.0, gz, m, nx); /* each sum in row order, as z's own test */
    double n2 = 0.0;
    for (int j = 0; j < nx; j++) n2 += gz[j] * gz[j];
    double nrm = sqrt(n2);
    if (!(isfinite(hz) && isfinite(nrm))) return 0.0; /* an inf entry: no proof */
    return nrm > 0.0 ? -hz / nrm : INFINITY;
}

/* The largest cone block before row m0 (ray_try's per-block scratch), at least 1. */
static int ray_nmax(const Cone *K, int m0) {
    int nmax = 1, a = K->l;
    for (int k = 0; k < K->nsoc; k++) {
        int n = (int)K->q[k];
        if (a + n <= m0 && n > nmax) nmax = n;
        a += n;
    }
    return nmax;
}

/* Doubles of workspace ray_try needs (nmax: ray_nmax). */
static size_t ray_doubles(int m, int nx, int nmax) {
    /* y, y0, zero, u (m each); A (m columns of ld: at most l + sum q columns); H, L, U
     * (nx^2); dinv, r, lam (nx); gz (2 nx); P, PL, PU (nmax^2), pd (nmax) */
    return (size_t)4 * m + (size_t)m * rows_ld(nx) + (size_t)3 * nx * nx + (size_t)5 * nx +
           (size_t)3 * nmax * nmax + nmax;
}

/* The orthant row whose G row is a positive multiple (ratio) of cone block b's head row a, or
 * -1: the same row up to rounding (|G_a - ratio G_j| <= 1e-12 max |G_a|). */
static int ray_pair(const double *G, int l, int a, int b, int nx, double *ratio) {
    const double *ga = G + (size_t)a * nx;
    double amax = 0.0;
    for (int k = 0; k < nx; k++) amax = mx(amax, fabs(ga[k]));
    if (!(amax > 0.0)) return -1;
    for (int jj = -1; jj < l; jj++) { /* row b first (the GFO's layout: contact b's f_n) */
        int j = jj < 0 ? b : jj;
        if (j >= l || (jj >= 0 && jj == b)) continue;
        const double *gj = G + (size_t)j * nx;
        double num = 0.0, den = 0.0;
        for (int k = 0; k < nx; k++) num += ga[k] * gj[k], den += gj[k] * gj[k];
        if (!(den > 0.0 && num > 0.0)) continue;
        double t = num / den, err = 0.0;
        for (int k = 0; k < nx; k++) err = mx(err, fabs(ga[k] - t * gj[k]));
        if (err <= 1e-12 * amax) {
            *ratio = t;
            return j;
        }
    }
    return -1;
}

/* Steps 3-4's columns for the candidate y (m0 rows; blocks cut to 0 in y where below
 * RAY_SUPPORT big): M = sum_b G_b^T Hb^-1 G_b formed per cone block, Hb^-1 = y_b y_b^T -
 * det(y_b)/2 J (n, n; positive definite inside the cone) plus (y_j / ratio)^2 on its head
 * where the paired orthant row j is kept (y_j^2 G_j^T G_j, G_j = G_a / ratio), factored P =
 * L L^T, its n columns L^T G_b (each sum_i L_ik G_(a+i)) into A (row stride ld, zero beyond
 * nx); an orthant row left alone is the column |y_j| G_j.  So n columns per contact instead
 * of the n + 2 of the signed rank-one form (g = G_b^T y_b, each row with -+ det/2, the
 * orthant row), the same M.  Returns the columns; own (l,) and P, PL, PU (nmax^2), pd (nmax)
 * scratch. */
static int ray_columns(const double *G, const Cone *K, int m0, int nx, int ld, double big,
                       double *y, const int *pair, const double *pratio, double *A, double *own,
                       double *P, double *PL, double *PU, double *pd) {
    const int l = K->l;
    for (int j = 0; j < l; j++) {
        if (!(j < m0 && y[j] >= RAY_SUPPORT * big)) y[j] = 0.0;
        own[j] = 1.0; /* the row's own column still to add */
    }
    int nc = 0, a = l;
    for (int b = 0; b < K->nsoc; b++) {
        int n = (int)K->q[b];
        double det = a + n <= m0 ? soc_det(y, a, n) : 0.0;
        int j = pair[b], keep = a + n <= m0 && y[a] >= RAY_SUPPORT * big && det > 0.0;
        if (keep) {
            for (int i = 0; i < n; i++)
                for (int k = 0; k <= i; k++)
                    P[i * n + k] =
                        y[a + i] * y[a + k] + (i == k ? (i == 0 ? -0.5 : 0.5) * det : 0.0);
            if (j >= 0 && y[j] != 0.0 && own[j] != 0.0) { /* on the first cone it pairs */
                double t = y[j] / pratio[b];
                P[0] += t * t;
            }
            keep = cholesky(P, PL, PU, pd, n); /* 0: rounding at the boundary, not kept */
        }
        if (!keep) {
            for (int i = a; i < a + n; i++) y[i] = 0.0;
            a += n;
            continue;
        }
        if (j >= 0 && y[j] != 0.0) own[j] = 0.0;
        for (int k = 0; k < n; k++, nc++) {
            double *col = A + (size_t)nc * ld;
            for (int c = 0; c < ld; c++) col[c] = 0.0;
            for (int i = k; i < n; i++) {
                const double *g = G + (size_t)(a + i) * nx;
                double v = PL[i * n + k];
                for (int c = 0; c < nx; c++) col[c] += v * g[c];
            }
        }
        a += n;
    }
    for (int j = 0; j < l; j++) {
        if (y[j] == 0.0 || own[j] == 0.0) continue;
        double *col = A + (size_t)nc++ * ld;
        const double *g = G + (size_t)j * nx;
        for (int c = 0; c < nx; c++) col[c] = y[j] * g[c]; /* y_j > 0: |y_j| G_j */
        for (int c = nx; c < ld; c++) col[c] = 0.0;
    }
    return nc;
}

/* Step 4's change of y (m0 rows, its nc columns in A): r = G^T y, lam = M^-1 r, y -= Hb^-1
 * G_b lam per block kept (orthant y_j^2 (G_j lam); cone y_b (y_b^T u) - det/2 J u, u = G_b
 * lam).  0 at a zero pivot of M (y then unchanged).  zero (m0,) zeros; u (m0,), H, L, U (nx^2),
 * dinv, r, lam (nx) scratch. */
static int ray_project(const double *G, const Cone *K, int m0, int nx, int ld, int nc,
                       const double *A, const double *zero, double *y, double *u, double *H,
                       double *L, double *U, double *dinv, double *r, double *lam) {
    gemv_t(G, y, zero, 1.0, r, m0, nx); /* the residual G^T y */
    memset(H, 0, sizeof(double) * nx * nx);
    gram_tiles(A, A, H, nc, nx, ld, nx); /* the lower triangle of M (all cholesky reads) */
    double tr = 0.0;
    for (int i = 0; i < nx; i++) tr += H[i * nx + i];
    if (!(tr > 0.0)) return 0;
    for (int i = 0; i < nx; i++) H[i * nx + i] += 1e-14 * tr;
    if (!cholesky(H, L, U, dinv, nx)) return 0; /* writes all L, U the solve reads */
    chol_solve(L, U, dinv, r, lam, nx);
    gemv(G, lam, zero, 1.0, u, m0, nx);
    for (int j = 0; j < K->l; j++)
        if (y[j] != 0.0) y[j] -= y[j] * y[j] * u[j];
    int a = K->l;
    for (int b = 0; b < K->nsoc && a < m0; b++) {
        int n = (int)K->q[b];
        if (y[a] != 0.0) {
            double det = soc_det(y, a, n), yu = 0.0;
            for (int i = a; i < a + n; i++) yu += y[i] * u[i];
            for (int i = a; i < a + n; i++)
                y[i] -= y[i] * yu - 0.5 * det * (i == a ? 1.0 : -1.0) * u[i];
        }
        a += n;
    }
    return 1;
}

/* Step 4's active set: the blocks that y (after ray_project, scaled to h^T y = -1) lies
 * outside the cone on, by farkas_radius's own tests on the same vector, zeroed in the
 * candidate y0 (an orthant row alone, a cone block whole); returns how many.  0 exactly when
 * farkas_radius finds y in the cone. */
static int ray_drop(const double *y, double *y0, const Cone *K, int m0) {
    int out = 0;
    for (int j = 0; j < K->l; j++)
        if (!(y[j] >= 0.0)) y0[j] = 0.0, out++;
    int a = K->l;
    for (int b = 0; b < K->nsoc && a < m0; b++) {
        int n = (int)K->q[b];
        double t = 0.0;
        for (int i = a + 1; i < a + n; i++) t += y[i] * y[i];
        if (!(y[a] >= sqrt(t))) {
            for (int i = a; i < a + n; i++) y0[i] = 0.0;
            out++;
        }
        a += n;
    }
    return out;
}

/* Try the candidate ray of z (see the top of this file) for G (m, nx) dense, h; 1 and z
 * replaced by the ray (h^T z = -1) when farkas_radius proves at least 1 / tol, else 0 and z
 * unchanged.  w: ray_doubles(m, nx, ray_nmax(K, m0)) doubles; pair (nsoc,) ints and pratio
 * (nsoc,) doubles, filled on the first call (*paired 0 -> 1); at most rounds + 1 projections
 * (each after ray_drop has dropped the blocks the previous one left the cone on). */
static int ray_try(const double *G, const double *h, double *z, const Cone *K, int m, int nx,
                   int m0, double tol, double *w, int *pair, double *pratio, int *paired,
                   int dry, int rounds) {
    const int l = K->l, nsoc = K->nsoc, nmax = ray_nmax(K, m0);
    const int ld = rows_ld(nx); /* A's row stride, zero beyond nx (gram_tiles) */
    double *y = w, *y0 = w + m, *zero = y0 + m, *u = zero + m, *A = u + m;
    double *H = A + (size_t)m * ld, *L = H + (size_t)nx * nx, *U = L + (size_t)nx * nx;
    double *dinv = U + (size_t)nx * nx, *r = dinv + nx, *lam = r + nx, *gz = lam + nx;
    double *P = gz + 2 * nx, *PL = P + (size_t)nmax * nmax, *PU = PL + (size_t)nmax * nmax;
    double *pd = PU + (size_t)nmax * nmax;
    if (!*paired) {
        int a = l;
        for (int b = 0; b < nsoc; b++) {
            pair[b] = a < m0 ? ray_pair(G, l, a, b, nx, &pratio[b]) : -1;
            a += (int)K->q[b];
        }
        *paired = 1;
    }
    for (int i = 0; i < m; i++) y0[i] = i < m0 ? z[i] : 0.0, zero[i] = 0.0;
    int a = l;
    for (int b = 0; b < nsoc; b++) { /* 2: the orthant dual shifted into the cone's head */
        if (pair[b] >= 0) {
            double t = RAY_SHIFT * y0[pair[b]];
            y0[pair[b]] -= t;
            y0[a] += t / pratio[b];
        }
        a += (int)K->q[b];
    }
    double big = 0.0;
    for (int i = 0; i < m0; i++) big = mx(big, fabs(y0[i]));
    RAY_COUNT(ray_tries, 1);
    if (!(big > 0.0 && isfinite(big))) return RAY_COUNT(ray_outcome[RAY_EMPTY], 1), 0;
    for (int round = 0;; round++) { /* 3, 4, then the blocks out of the cone dropped */
        memcpy(y, y0, sizeof(double) * (size_t)m);
        int nc = ray_columns(G, K, m0, nx, ld, big, y, pair, pratio, A, u, P, PL, PU, pd);
        if (nc == 0) return RAY_COUNT(ray_outcome[RAY_EMPTY], 1), 0;
        RAY_COUNT(ray_cols, nc), RAY_COUNT(ray_projections, 1);
        if (!ray_project(G, K, m0, nx, ld, nc, A, zero, y, u, H, L, U, dinv, r, lam))
            return RAY_COUNT(ray_outcome[RAY_PIVOT], 1), 0;
        /* 5: scaled to h^T y = -1 first, so that the vector tested is the one returned */
        double hz = 0.0;
        for (int i = 0; i < m; i++) hz += h[i] * y[i];
        if (!(hz < 0.0)) return RAY_COUNT(ray_outcome[RAY_HZ], 1), 0;
        for (int i = 0; i < m; i++) y[i] /= -hz;
        if (round >= rounds || ray_drop(y, y0, K, m0) == 0) break;
    }
    double radius = farkas_radius(G, h, y, K, m, nx, gz);
    RAY_COUNT(ray_outcome[radius * tol >= 1.0 ? RAY_PROVED : radius > 0.0 ? RAY_SHORT : RAY_CONE],
              1);
    if (!(radius * tol >= 1.0) || dry) return 0;
    memcpy(z, y, sizeof(double) * (size_t)m);
    return 1;
}

#endif
