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
    if (!(isfinite(hz) && isfinite(nrm))) return 0.0; /* an inf entry: no proof */
    return nrm > 0.0 ? -hz / nrm : INFINITY;
}

/* Doubles of workspace ray_try needs. */
static size_t ray_doubles(int m, int nx) {
    return (size_t)m + (size_t)4 * m * rows_ld(nx) + (size_t)3 * nx * nx + (size_t)3 * nx +
           (size_t)m + nx;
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
                   int dry) {
    const int l = K->l, nsoc = K->nsoc;
    const int ld = rows_ld(nx); /* A and T's row stride, zero beyond nx (gram_tiles) */
    double *y = w, *A = w + m, *T = A + (size_t)2 * m * ld, *H = T + (size_t)2 * m * ld;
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
    /* 3, 4: the blocks kept and M = sum_b G_b^T Hb^-1 G_b as columns a_c, weights t_c = wt a_c
     * (orthant: y_j^2 G_j; cone: g g^T with g = G_b^T y_b, then -+ det / 2 on its rows) */
    int nc = 0;
#define RAY_COL(src, wt)                                                  \
    do {                                                                  \
        double *a_ = A + (size_t)nc * ld, *t_ = T + (size_t)nc * ld;      \
        memcpy(a_, (src), sizeof(double) * nx);                           \
        for (int k_ = 0; k_ < nx; k_++) t_[k_] = (wt) * a_[k_];           \
        for (int k_ = nx; k_ < ld; k_++) a_[k_] = 0.0, t_[k_] = 0.0;      \
        nc++;                                                             \
    } while (0)
    for (int j = 0; j < l; j++) {
        if (j < m0 && y[j] >= RAY_SUPPORT * big) RAY_COL(G + (size_t)j * nx, y[j] * y[j]);
        else y[j] = 0.0;
    }
    a = l;
    for (int b = 0; b < nsoc; b++) {
        int n = (int)K->q[b];
        double tt = 0.0;
        for (int i = a + 1; i < a + n; i++) tt += y[i] * y[i];
        double det = y[a] * y[a] - tt;
        if (a + n > m0 || !(y[a] >= RAY_SUPPORT * big) || !(det > 0.0)) {
            for (int i = a; i < a + n; i++) y[i] = 0.0;
        } else {
            for (int k = 0; k < nx; k++) gz[k] = 0.0;
            for (int i = a; i < a + n; i++)
                for (int k = 0; k < nx; k++) gz[k] += G[(size_t)i * nx + k] * y[i];
            RAY_COL(gz, 1.0);
            for (int i = a; i < a + n; i++) RAY_COL(G + (size_t)i * nx, (i == a ? -0.5 : 0.5) * det);
        }
        a += n;
    }
#undef RAY_COL
    if (nc == 0) return 0;
    for (int k = 0; k < nx; k++) r[k] = 0.0;
    for (int i = 0; i < m0; i++)
        if (y[i] != 0.0)
            for (int k = 0; k < nx; k++) r[k] += G[(size_t)i * nx + k] * y[i];
    memset(H, 0, sizeof(double) * nx * nx);
    gram_tiles(A, T, H, nc, nx, ld, nx); /* the lower triangle of M (all cholesky reads) */
    double tr = 0.0;
    for (int i = 0; i < nx; i++) tr += H[i * nx + i];
    if (!(tr > 0.0)) return 0;
    for (int i = 0; i < nx; i++) H[i * nx + i] += 1e-14 * tr;
    for (int i = 0; i < nx * nx; i++) L[i] = 0.0, U[i] = 0.0;
    if (!cholesky(H, L, U, dinv, nx)) return 0;
    chol_solve(L, U, dinv, r, lam, nx);
    /* delta_b = -Hb^-1 G_b lam: orthant -y_j^2 (G_j lam); cone -(y_b (y_b^T u) - det/2 J u),
     * u = G_b lam */
    for (int j = 0; j < l; j++) {
        if (y[j] == 0.0) continue;
        double u = 0.0;
        for (int k = 0; k < nx; k++) u += G[(size_t)j * nx + k] * lam[k];
        y[j] -= y[j] * y[j] * u;
    }
    a = l;
    for (int b = 0; b < nsoc; b++) {
        int n = (int)K->q[b];
        if (y[a] != 0.0) {
            double tt = 0.0, yu = 0.0;
            for (int i = a + 1; i < a + n; i++) tt += y[i] * y[i];
            double det = y[a] * y[a] - tt;
            for (int i = a; i < a + n; i++) { /* u_i into gz (n <= m) then the update */
                double u = 0.0;
                for (int k = 0; k < nx; k++) u += G[(size_t)i * nx + k] * lam[k];
                gz[i - a] = u;
                yu += y[i] * u;
            }
            for (int i = a; i < a + n; i++)
                y[i] -= y[i] * yu - 0.5 * det * (i == a ? 1.0 : -1.0) * gz[i - a];
        }
        a += n;
    }
    /* scaled to h^T y = -1 first, so that the vector tested is the one returned */
    double hz = 0.0;
    for (int i = 0; i < m; i++) hz += h[i] * y[i];
    if (!(hz < 0.0)) return 0;
    for (int i = 0; i < m; i++) y[i] /= -hz;
    double radius = farkas_radius(G, h, y, K, m, nx, gz);
    if (!(radius * tol >= 1.0) || dry) return 0;
    memcpy(z, y, sizeof(double) * (size_t)m);
    return 1;
}

#endif
