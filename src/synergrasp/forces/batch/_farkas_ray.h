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
 *   3. blocks below `support` times the largest entry are set to 0 (0 is in every cone);
 *   4. the residual r = G^T w is removed by the least change in the blocks kept, each block's
 *      entries weighted by its size (a cone still on its boundary, head - |tail| below
 *      `boundary` head, moves only along its own ray (1, tail / |tail|)), so that every
 *      block changes by about ||r|| / (its size) relative: delta = -D A^T (A D A^T)^-1 r;
 *   5. the candidate is accepted only by farkas_radius, the test applied to the method's own
 *      ray (z in the cone, h^T z < 0, -h^T z / ||G^T z|| >= 1 / tol), and returned in z
 *      scaled to h^T z = -1, as that ray is.  The heuristics of 1-4 only pick the candidate:
 *      a wrong pick fails the test and the method goes on.
 *
 * A try builds two candidates, (support, boundary) = RAY_SUPPORT[v], RAY_BOUNDARY[v]: which
 * one proves the ray first differs from grasp to grasp (measured on the growth grasps at
 * c = 20..30: either alone decides some 2-9 iterations later than the pair).  Tried when -h^T z
 * exceeds RAY_FROM max(1, |c^T x|) and has grown RAY_EVERY times since the last try: an
 * O(nx^2 m) product and an nx Cholesky per candidate, a few tries per infeasible solve, none
 * on a feasible one near its optimum (h^T z near -c^T x there).  RAY_FROM 10, RAY_EVERY 4
 * against 100, 10: 1-2 iterations fewer on most infeasible growth grasps (c = 20: 8, 8, 7, 9
 * -> 6, 7, 7, 8; c = 25 #0 17 -> 7). */
#ifndef SG_FARKAS_RAY_H
#define SG_FARKAS_RAY_H

#ifndef RAY_SHIFT
#define RAY_SHIFT 0.5
#endif
/* the two candidates of a try: (support, boundary) (1e-3, 1e-2), then (1e-2, 1e-3) */
static const double RAY_SUPPORT[2] = {1e-3, 1e-2};
static const double RAY_BOUNDARY[2] = {1e-2, 1e-3};
#ifndef RAY_FROM
#define RAY_FROM 10.0
#endif
#ifndef RAY_EVERY
#define RAY_EVERY 4.0
#endif

/* The infeasibility radius that z proves for G x + s = h, s in K (ipm.py:
 * infeasibility_radius, the same formula): -h^T z / ||G^T z|| where z lies in K (self-dual) and
 * h^T z < 0 (inf where G^T z = 0), else 0.  gz (nx,) scratch. */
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
    for (int j = 0; j < nx; j++) gz[j] = 0.0;
    for (int i = 0; i < m; i++) {
        const double *g = G + (size_t)i * nx;
        double zi = z[i];
        for (int j = 0; j < nx; j++) gz[j] += g[j] * zi;
    }
    double n2 = 0.0;
    for (int j = 0; j < nx; j++) n2 += gz[j] * gz[j];
    double nrm = sqrt(n2);
    return nrm > 0.0 ? -hz / nrm : INFINITY;
}

/* Doubles of workspace ray_try needs. */
static size_t ray_doubles(int m, int nx) {
    return (size_t)2 * m * nx + (size_t)4 * m + (size_t)4 * nx * nx + (size_t)4 * nx;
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
 * unchanged.  w: ray_doubles(m, nx) doubles; pair (nsoc,) ints and pratio (nsoc,) doubles,
 * filled on the first call (*paired 0 -> 1). */
static int ray_try(const double *G, const double *h, double *z, const Cone *K, int m, int nx,
                   int m0, double tol, double *w, int *pair, double *pratio, int *paired,
                   double support, double boundary) {
    const int l = K->l, nsoc = K->nsoc;
    double *y = w, *A = w + m, *T = A + (size_t)m * nx, *dw = T + (size_t)m * nx;
    double *vdir = dw + m, *H = vdir + 2 * m;
    double *L = H + (size_t)nx * nx, *U = L + (size_t)nx * nx, *dinv = U + (size_t)nx * nx;
    double *r = dinv + nx, *lam = r + nx, *gz = lam + nx;
    if (!*paired) {
        int a = l;
        for (int b = 0; b < nsoc; b++) {
            pair[b] = a < m0 ? ray_pair(G, l, a, b, nx, &pratio[b]) : -1;
            a += (int)K->q[b];
        }
        *paired = 1;
    }
    for (int i = 0; i < m; i++) y[i] = i < m0 ? z[i] : 0.0;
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
    if (!(big > 0.0 && isfinite(big))) return 0;
    /* 3, 4: the columns kept (a row of G, or a boundary cone's G^T (1, u)), weights dw */
    int nc = 0;
    for (int i = 0; i < m; i++) vdir[i] = 0.0, vdir[m + i] = 0.0; /* row's column, kind */
    for (int j = 0; j < l; j++) {
        if (j < m0 && y[j] >= support * big) {
            memcpy(A + (size_t)nc * nx, G + (size_t)j * nx, sizeof(double) * nx);
            dw[nc] = y[j];
            vdir[j] = nc++, vdir[m + j] = 1.0;
        } else {
            y[j] = 0.0;
        }
    }
    a = l;
    for (int b = 0; b < nsoc; b++) {
        int n = (int)K->q[b];
        double tl = 0.0;
        for (int i = a + 1; i < a + n; i++) tl += y[i] * y[i];
        tl = sqrt(tl);
        double hd = y[a];
        if (a + n > m0 || !(hd >= support * big)) {
            for (int i = a; i < a + n; i++) y[i] = 0.0;
        } else if (hd - tl < boundary * hd && tl > 0.0) { /* along its own ray */
            double *col = A + (size_t)nc * nx, sh = (1.0 - 1e-9) / tl;
            y[a] = hd;
            for (int k = 0; k < nx; k++) col[k] = G[(size_t)a * nx + k];
            for (int i = a + 1; i < a + n; i++) {
                y[i] *= sh * hd;
                for (int k = 0; k < nx; k++) col[k] += (y[i] / hd) * G[(size_t)i * nx + k];
            }
            dw[nc] = hd;
            vdir[a] = nc++, vdir[m + a] = 2.0;
        } else {
            for (int i = a; i < a + n; i++) {
                memcpy(A + (size_t)nc * nx, G + (size_t)i * nx, sizeof(double) * nx);
                dw[nc] = hd;
                vdir[i] = nc++, vdir[m + i] = 1.0;
            }
        }
        a += n;
    }
    if (nc == 0) return 0;
    for (int k = 0; k < nx; k++) r[k] = 0.0;
    for (int i = 0; i < m0; i++)
        if (y[i] != 0.0)
            for (int k = 0; k < nx; k++) r[k] += G[(size_t)i * nx + k] * y[i];
    for (int c = 0; c < nc; c++) /* T = D A */
        for (int k = 0; k < nx; k++) T[(size_t)c * nx + k] = dw[c] * A[(size_t)c * nx + k];
    memset(H, 0, sizeof(double) * nx * nx);
    gram_acc(A, T, H, nc, nx, nx); /* the lower triangle of A D A^T (all cholesky reads) */
    double tr = 0.0;
    for (int i = 0; i < nx; i++) tr += H[i * nx + i];
    for (int i = 0; i < nx; i++) H[i * nx + i] += 1e-14 * tr;
    for (int i = 0; i < nx * nx; i++) L[i] = 0.0, U[i] = 0.0;
    if (!cholesky(H, L, U, dinv, nx)) return 0;
    chol_solve(L, U, dinv, r, lam, nx);
    /* delta_c = -d_c a_c^T lam, added along each kept column's row (or ray) */
    for (int i = 0; i < m0; i++) {
        double kind = vdir[m + i];
        if (kind == 0.0) continue;
        int c = (int)vdir[i];
        const double *ac = A + (size_t)c * nx;
        double t = 0.0;
        for (int k = 0; k < nx; k++) t += ac[k] * lam[k];
        double delta = -dw[c] * t;
        if (kind == 1.0) {
            y[i] += delta;
        } else { /* a boundary cone at head row i: (1, u) times (1 + delta / head) */
            double f = 1.0 + delta / y[i];
            int n = 0, a2 = l;
            for (int b = 0; b < nsoc; b++) {
                if (a2 == i) n = (int)K->q[b];
                a2 += (int)K->q[b];
            }
            for (int k = i; k < i + n; k++) y[k] *= f;
        }
    }
    double radius = farkas_radius(G, h, y, K, m, nx, gz);
    if (!(radius * tol >= 1.0)) return 0;
    double hz = 0.0;
    for (int i = 0; i < m; i++) hz += h[i] * y[i];
    for (int i = 0; i < m; i++) z[i] = y[i] / -hz;
    return 1;
}

#endif
