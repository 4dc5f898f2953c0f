/* The Farkas ray of a single solve, proved early: included by _ipm.c after its Cone and
 * Cholesky routines, before solve_one (which calls ray_try when given the dense G).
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
 *      cone dual near its boundary moves mostly along itself);
 *   5. the candidate is accepted only by farkas_radius, the test applied to the method's own
 *      ray (z in the cone, h^T z < 0, -h^T z / ||G^T z|| >= 1 / tol), and returned in z
 *      scaled to h^T z = -1, as that ray is.  The heuristics of 1-4 only pick the candidate:
 *      a wrong pick fails the test and the method goes on.
 *
 * Tried when -h^T z exceeds RAY_FROM max(1, |c^T x|) and has grown RAY_EVERY times since the
 * last try: an O(nx^2 m) product (gram_tiles) and an nx Cholesky per try, a few tries per infeasible
 * solve, none on a feasible one near its optimum (h^T z near -c^T x there).  Measured on the
 * not-force-closure growth grasps (iterations, this test / without it): c = 20 8, 7, 6, 10, 7
 * / 17, 18 (a zero pivot), 16, 26, 15; c = 25 8-14 / 15-20; c = 30 8-13 / 15-20 (two zero
 * pivots).  RAY_SUPPORT 3e-4 against 1e-3: c = 20 #5 10 against 16 iterations, c = 25 and 30
 * one or two more on some (the sums over the 18 grasps within 3%); RAY_EVERY 2 against 4:
 * c = 20 #5 10 against 19.  A weight per block by its size instead of the barrier metric (a
 * cone near its boundary kept on its own ray) decided c = 20 #5 and the c = 25 grasps at
 * 15-26 iterations. */
#ifndef SG_FARKAS_RAY_H
#define SG_FARKAS_RAY_H

#ifndef RAY_SHIFT
#define RAY_SHIFT 0.5
#endif
#ifndef RAY_SUPPORT
#define RAY_SUPPORT 3e-4
#endif
#ifndef RAY_FROM
#define RAY_FROM 10.0
#endif
#ifndef RAY_EVERY
#define RAY_EVERY 2.0
#endif

/* What the tries made since the last farkas_ray_stats(reset): how many, how each ended (a
 * ray proved, accepted or refused dry; no block kept; a zero pivot; h^T w >= 0; w out of the
 * cone; a radius below 1 / tol) and the columns of M summed over the tries.  For the
 * benchmark's profile (benchmarks/solve_profile.py); plain counters, not exact when solves run
 * on several threads at once. */
enum { RAY_PROVED, RAY_EMPTY, RAY_PIVOT, RAY_HZ, RAY_CONE, RAY_SHORT, RAY_OUTCOMES };
static long ray_tries = 0, ray_cols = 0, ray_outcome[RAY_OUTCOMES];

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
    return (size_t)2 * m + (size_t)m * rows_ld(nx) + (size_t)3 * nx * nx + (size_t)5 * nx +
           (size_t)3 * nmax * nmax + nmax + m;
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

/* Try the candidate ray of z (see the top of this file) for G (m, nx) dense, h; 1 and z
 * replaced by the ray (h^T z = -1) when farkas_radius proves at least 1 / tol, else 0 and z
 * unchanged.  w: ray_doubles(m, nx, ray_nmax(K, m0)) doubles; pair (nsoc,) ints and pratio
 * (nsoc,) doubles, filled on the first call (*paired 0 -> 1).
 *
 * M = sum_b G_b^T Hb^-1 G_b is formed per cone block: Hb^-1 = y_b y_b^T - det(y_b)/2 J (n, n;
 * positive definite inside the cone), plus (y_j / ratio)^2 on its head where the paired orthant
 * row j is kept (y_j^2 G_j^T G_j, G_j = G_a / ratio), factored P = L L^T, and its n columns
 * L^T G_b (each sum_i L_ik G_(a+i)) taken into one symmetric product; an orthant row left
 * alone is the column |y_j| G_j.  Thus n columns per contact instead of the n + 2 of the
 * signed rank-one form (g = G_b^T y_b, each row with -+ det/2, the orthant row), the same M. */
static int ray_try(const double *G, const double *h, double *z, const Cone *K, int m, int nx,
                   int m0, double tol, double *w, int *pair, double *pratio, int *paired,
                   int dry) {
    const int l = K->l, nsoc = K->nsoc, nmax = ray_nmax(K, m0);
    const int ld = rows_ld(nx); /* A's row stride, zero beyond nx (gram_tiles) */
    double *y = w, *zero = w + m, *A = zero + m, *H = A + (size_t)m * ld;
    double *L = H + (size_t)nx * nx, *U = L + (size_t)nx * nx, *dinv = U + (size_t)nx * nx;
    double *r = dinv + nx, *lam = r + nx, *gz = lam + nx; /* gz: 2 nx */
    double *P = gz + 2 * nx, *PL = P + (size_t)nmax * nmax, *PU = PL + (size_t)nmax * nmax;
    double *pd = PU + (size_t)nmax * nmax, *u = pd + nmax; /* u: m */
    if (!*paired) {
        int a = l;
        for (int b = 0; b < nsoc; b++) {
            pair[b] = a < m0 ? ray_pair(G, l, a, b, nx, &pratio[b]) : -1;
            a += (int)K->q[b];
        }
        *paired = 1;
    }
    for (int i = 0; i < m; i++) y[i] = i < m0 ? z[i] : 0.0, zero[i] = 0.0;
    int a = l;
    for (int b = 0; b < nsoc; b++) { /* 2: the orthant dual shifted into the cone's head */
        if (pair[b] >= 0) {
            double t = RAY_SHIFT * y[pair[b]];
            y[pair[b]] -= t;
            y[a] += t / pratio[b];
        }
        a += (int)K->q[b];
    }
    double big = 0.0;
    for (int i = 0; i < m0; i++) big = mx(big, fabs(y[i]));
    ray_tries++;
    if (!(big > 0.0 && isfinite(big))) return ray_outcome[RAY_EMPTY]++, 0;
    /* 3: the blocks kept (orthant rows first: a cone block takes its pair's weight) */
    for (int j = 0; j < l; j++)
        if (!(j < m0 && y[j] >= RAY_SUPPORT * big)) y[j] = 0.0;
    for (int j = 0; j < l; j++) u[j] = 1.0; /* an orthant row's own column still to add */
    int nc = 0;
    a = l;
    for (int b = 0; b < nsoc; b++) { /* 4: the columns L^T G_b of M (above) */
        int n = (int)K->q[b];
        double det = a + n <= m0 ? soc_det(y, a, n) : 0.0;
        if (!(a + n <= m0 && y[a] >= RAY_SUPPORT * big && det > 0.0)) {
            for (int i = a; i < a + n; i++) y[i] = 0.0;
            a += n;
            continue;
        }
        for (int i = 0; i < n; i++)
            for (int k = 0; k <= i; k++)
                P[i * n + k] = y[a + i] * y[a + k] + (i == k ? (i == 0 ? -0.5 : 0.5) * det : 0.0);
        int j = pair[b];
        if (j >= 0 && y[j] != 0.0) {
            double t = y[j] / pratio[b];
            P[0] += t * t;
            u[j] = 0.0;
        }
        for (int i = 0; i < n * n; i++) PL[i] = 0.0, PU[i] = 0.0;
        if (!cholesky(P, PL, PU, pd, n)) { /* rounding at the cone's boundary: not kept */
            for (int i = a; i < a + n; i++) y[i] = 0.0;
            if (j >= 0) u[j] = 1.0;
            a += n;
            continue;
        }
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
        if (y[j] == 0.0 || u[j] == 0.0) continue;
        double *col = A + (size_t)nc++ * ld;
        const double *g = G + (size_t)j * nx;
        for (int c = 0; c < nx; c++) col[c] = y[j] * g[c]; /* y_j > 0: |y_j| G_j */
        for (int c = nx; c < ld; c++) col[c] = 0.0;
    }
    if (nc == 0) return ray_outcome[RAY_EMPTY]++, 0;
    ray_cols += nc;
    gemv_t(G, y, zero, 1.0, r, m0, nx); /* the residual G^T y (y is 0 after m0) */
    memset(H, 0, sizeof(double) * nx * nx);
    gram_tiles(A, A, H, nc, nx, ld, nx); /* the lower triangle of M (all cholesky reads) */
    double tr = 0.0;
    for (int i = 0; i < nx; i++) tr += H[i * nx + i];
    if (!(tr > 0.0)) return ray_outcome[RAY_PIVOT]++, 0;
    for (int i = 0; i < nx; i++) H[i * nx + i] += 1e-14 * tr;
    for (int i = 0; i < nx * nx; i++) L[i] = 0.0, U[i] = 0.0;
    if (!cholesky(H, L, U, dinv, nx)) return ray_outcome[RAY_PIVOT]++, 0;
    chol_solve(L, U, dinv, r, lam, nx);
    /* delta_b = -Hb^-1 G_b lam: orthant -y_j^2 (G_j lam); cone -(y_b (y_b^T u) - det/2 J u),
     * u = G_b lam (on the rows kept) */
    gemv(G, lam, zero, 1.0, u, m0, nx);
    for (int j = 0; j < l; j++)
        if (y[j] != 0.0) y[j] -= y[j] * y[j] * u[j];
    a = l;
    for (int b = 0; b < nsoc; b++) {
        int n = (int)K->q[b];
        if (y[a] != 0.0) {
            double det = soc_det(y, a, n), yu = 0.0;
            for (int i = a; i < a + n; i++) yu += y[i] * u[i];
            for (int i = a; i < a + n; i++)
                y[i] -= y[i] * yu - 0.5 * det * (i == a ? 1.0 : -1.0) * u[i];
        }
        a += n;
    }
    /* scaled to h^T y = -1 first, so that the vector tested is the one returned */
    double hz = 0.0;
    for (int i = 0; i < m; i++) hz += h[i] * y[i];
    if (!(hz < 0.0)) return ray_outcome[RAY_HZ]++, 0;
    for (int i = 0; i < m; i++) y[i] /= -hz;
    double radius = farkas_radius(G, h, y, K, m, nx, gz);
    ray_outcome[radius * tol >= 1.0 ? RAY_PROVED : radius > 0.0 ? RAY_SHORT : RAY_CONE]++;
    if (!(radius * tol >= 1.0) || dry) return 0;
    memcpy(z, y, sizeof(double) * (size_t)m);
    return 1;
}

#endif
