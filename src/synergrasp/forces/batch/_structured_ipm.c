/* The compiled interior-point method of _ipm.c on the block-arrow program of one ||f||_2
 * force optimisation in the stiffness model's coordinates (synergrasp.forces.batch.
 * structured_ipm documents the program, its coordinates and where it is used).
 *
 * The method is _ipm.c's solve_one, line for line: the same initial point, residuals,
 * convergence and Farkas tests, Nesterov-Todd scaling, predictor-corrector with sigma =
 * (1 - alpha_aff)^3, step rule (0.99 of the largest step), iterative refinement schedule and
 * statuses; the cone algebra is _ipm.c's own functions (included below).  Only the linear
 * algebra differs: the program's variables are x = (z, t), the joint coordinates z of the force
 * map and the epigraph variable t, and its rows are
 *     G_i x = alpha_i (F z)_ref_i  (0 <= ref_i < c),   alpha_i t  (ref_i = c),   0  (ref_i < 0)
 * with  F z = P z + Q (Nw z):  P (c, nz) block-diagonal by finger group (group g: the force
 * rows fs_g..fs_(g+1) and the columns gz_g..gz_(g+1), the dense block P_g), Q = K G^T (c, 6)
 * and Nw = -(G Q)^-1 G P (6, nz) (the object twist w that balances the forces, G F z = 0).
 * Products with G and G^T cost O(c) instead of O(c e_s).  The normal equations
 * (G^T W^-2 G) dx = r are solved through the equivalent KKT system in (z, w, t):
 *     [ H_X  C^T ] [dX]   [(r_z, 0, r_t)]        H_X = M^T D M (+ d_t on t) + U S U^T,
 *     [ C    0   ] [ l] = [      0      ]        C = [G P, G Q, 0]  (6 equalities),
 * M = [P, Q]; D the scaling of the force components, block-diagonal by contact (the contact
 * cones, the f_min rows and the identity part of the epigraph cone's W^-2); U S U^T the rank-2
 * part of the epigraph cone's W^-2 (the one cone across contacts), carried by two extra
 * unknowns sigma with the equation U^T dX - S^-1 sigma = 0.  The finger blocks z_g are
 * eliminated (Cholesky of P_g^T D_g P_g, a few joints each), leaving a 15 x 15 tip system in
 * (w, t, l, sigma), solved by LU with partial pivoting: O(c) per iteration.  A pivot that is
 * not positive (finger block) or zero (tip) is ZERO_PIVOT, for the dense method behind. */
#include "_ipm.c" /* the method's cone algebra, statuses and constants; its module is unused */

/* Refinement steps of the corrector before the last iterations (residuals and gap not yet
 * within REFINE_NEAR of their tolerances), where _ipm.c refines none: there the eliminated
 * KKT solve is less accurate than the dense Cholesky once the iterate diverges (an
 * infeasible program), and G^T z, which the Farkas test needs to ~1e-8 of h^T z, drifts.
 * Three steps restore the dense method's detection on the benchmark grasps; refining only
 * where the dual diverges (-h^T z > 10 max(1, |c^T x|)) found 17 instead of 18 of their
 * Farkas rays and 16 instead of 17 optima (structured_ipm.py). */
#ifndef FAR_REFINE
#define FAR_REFINE 3
#endif
/* A refinement step stops the refinement where the Newton system's residual is within
 * REFINE_STOP of its right-hand side (relative, 2-norm over (x, z, s)): its correction would be
 * at the rounding level of the eliminated solve, and another step only adds rounding.  Measured
 * on the benchmark grasps (8 unloaded per c = 6..30, 8 unloaded and 8 loaded per c = 12..30):
 * 107 of 128 decided against 108 with every step taken, 15-25% less time per solve at
 * c = 15..30 (docs/performance.md). */
#ifndef REFINE_STOP
#define REFINE_STOP 1e-13
#endif

#define TIP 15 /* w (6), t, the 6 multipliers of G f = 0, sigma (2) */
#define T_T 6
#define T_L 7
#define T_S 13

typedef struct {
    int c, nz, ng, nblk, cross;
    const int64_t *ref, *bstart, *gfs, *gz;
    const double *alpha, *P, *Q, *Cz, *Cw, *Nw;
    int nbmax;  /* largest contact block */
    int *slot;  /* (m,) each row's root-row slot (a cone: its first) */
    int *roff;  /* (nblk + 1,) each block's root rows */
    double *RR; /* (roots, nbmax) the root rows */
    double *Z;  /* (largest group's roots, largest n_g + 6) */
    double *yv; /* (nz,) */
    int *blk;   /* (c,) the contact block of each force row */
    int *poff;  /* (ng,) offsets of P_g */
    int *loff;  /* (ng,) offsets of the Cholesky factors */
    double *Lg; /* finger factors R11 (upper, row-major) */
    double *Y;  /* (nz, TIP): V_g = R11^-T B_g */
    double *T;  /* (TIP, TIP) tip, LU in place */
    int piv[TIP];
    double dt, pt, qt;
    double *pf, *qf, *f, *gf; /* (c,) each: sigma's vectors, F z, G^T sums */
} SR;

/* F z (c,) into S->f, for x = (z, t). */
static void sr_force(SR *S, const double *z) {
    double w[6] = {0, 0, 0, 0, 0, 0};
    for (int a = 0; a < 6; a++) {
        const double *nw = S->Nw + (size_t)a * S->nz;
        double t = 0.0;
        for (int j = 0; j < S->nz; j++) t += nw[j] * z[j];
        w[a] = t;
    }
    for (int r = 0; r < S->c; r++) {
        const double *q = S->Q + (size_t)r * 6;
        double t = 0.0;
        for (int a = 0; a < 6; a++) t += q[a] * w[a];
        S->f[r] = t;
    }
    for (int g = 0; g < S->ng; g++) {
        int f0 = (int)S->gfs[g], f1 = (int)S->gfs[g + 1], z0 = (int)S->gz[g];
        int n = (int)S->gz[g + 1] - z0;
        const double *Pg = S->P + S->poff[g];
        for (int r = f0; r < f1; r++) {
            const double *p = Pg + (size_t)(r - f0) * n;
            double t = 0.0;
            for (int j = 0; j < n; j++) t += p[j] * z[z0 + j];
            S->f[r] += t;
        }
    }
}

/* out = b + alpha G v (b NULL: 0). */
static void sr_gemv(SR *S, const double *v, const double *b, double alpha, double *out, int m) {
    sr_force(S, v);
    for (int i = 0; i < m; i++) {
        int64_t r = S->ref[i];
        double g = r < 0 ? 0.0 : S->alpha[i] * (r < S->c ? S->f[r] : v[S->nz]);
        out[i] = (b == NULL ? 0.0 : b[i]) + alpha * g;
    }
}

/* out = b + alpha G^T v = b + alpha (F^T gf, gt), gf, gt the rows' sums; out must not alias. */
static void sr_gemv_t(SR *S, const double *v, const double *b, double alpha, double *out,
                      int m) {
    int c = S->c, nz = S->nz;
    double gt = 0.0, qg[6] = {0, 0, 0, 0, 0, 0};
    for (int r = 0; r < c; r++) S->gf[r] = 0.0;
    for (int i = 0; i < m; i++) {
        int64_t r = S->ref[i];
        if (r < 0) continue;
        if (r < c) S->gf[r] += S->alpha[i] * v[i];
        else gt += S->alpha[i] * v[i];
    }
    for (int r = 0; r < c; r++) {
        const double *q = S->Q + (size_t)r * 6;
        for (int a = 0; a < 6; a++) qg[a] += q[a] * S->gf[r];
    }
    for (int j = 0; j < nz; j++) out[j] = 0.0;
    for (int g = 0; g < S->ng; g++) {
        int f0 = (int)S->gfs[g], f1 = (int)S->gfs[g + 1], z0 = (int)S->gz[g];
        int n = (int)S->gz[g + 1] - z0;
        const double *Pg = S->P + S->poff[g];
        for (int r = f0; r < f1; r++) {
            const double *p = Pg + (size_t)(r - f0) * n;
            double gr = S->gf[r];
            for (int j = 0; j < n; j++) out[z0 + j] += p[j] * gr;
        }
    }
    for (int a = 0; a < 6; a++) {
        const double *nw = S->Nw + (size_t)a * nz;
        for (int j = 0; j < nz; j++) out[j] += nw[j] * qg[a];
    }
    out[nz] = gt;
    for (int j = 0; j <= nz; j++) out[j] = b[j] + alpha * out[j];
}

/* W^-2 of a cone with W = eta (2 v v^T - J), v^T J v = 1, in its eigenvectors:
 * W^-2 = (I + m1 p1 p1^T + m2 p2 p2^T) / eta^2,  p1,2 = (1, +-v_1 / |v_1|) / sqrt 2,
 * m1 = a^-4 - 1, m2 = a^4 - 1, a = v_0 + |v_1| >= 1 (W's eigenvalues there are eta a^2 and
 * eta / a^2): the cross cone's rank-2 part, diagonal (no cancellation between terms of order
 * a^4, large near the cone's boundary).  m1 = m2 = 0 where v_1 = 0 (W = eta I).  Returns
 * r = |v_1| and m1, m2 (p1, p2 are formed by the caller). */
static void soc_eig(const double *v, int n, double *r_out, double *m1, double *m2) {
    double r2 = 0.0;
    for (int i = 1; i < n; i++) r2 += v[i] * v[i];
    double r = sqrt(r2);
    *r_out = r;
    *m1 = *m2 = 0.0;
    if (!(r > 0.0)) return;
    double a = v[0] + r, a2 = a * a, a4 = a2 * a2;
    *m1 = 1.0 / a4 - 1.0;
    *m2 = a4 - 1.0;
}

/* Form and factor the KKT system at the scaling (d, wbar, eta) (identity: W = I); 0 at a zero
 * pivot.  Every force row's scaling enters as the rows of a square root, as the dense method
 * forms W^-1 G (never W^-2): for each contact block the rows alpha_i / d_i e_ref (orthant),
 * W_k^-1 diag(alpha) (its cone k) and sqrt(e2) alpha e_ref (the identity part of the cross
 * cone's W^-2 = (I + m1 p1 p1^T + m2 p2 p2^T) / eta^2, whose rank-2 part is sigma).  A group's
 * rows times [P_g, Q_g] are reduced by Householder QR: R11 (n_g, n_g), R12 (n_g, 6) and the
 * rest Y2, whose Y2^T Y2 is the group's share of the tip's w block with z_g eliminated —
 * computed without the difference of large terms Q^T D Q - R12^T R12 (a finger whose joints
 * span its contacts' forces has Y2 empty: exactly no share). */
static int sr_factor(SR *S, const Cone *K, const double *d, const double *wbar, const double *eta,
                     int identity) {
    int c = S->c, nbm = S->nbmax;
    memset(S->RR, 0, sizeof(double) * (size_t)S->roff[S->nblk] * nbm);
    memset(S->pf, 0, sizeof(double) * c);
    memset(S->qf, 0, sizeof(double) * c);
    memset(S->T, 0, sizeof(double) * TIP * TIP);
    S->dt = S->pt = S->qt = 0.0;
    const double *al = S->alpha;
    for (int i = 0; i < K->l; i++) {
        int64_t r = S->ref[i];
        if (r < 0) continue;
        double w = identity ? al[i] : al[i] / d[i];
        if (r < c) S->RR[(size_t)S->slot[i] * nbm + (r - S->bstart[S->blk[r]])] = w;
        else S->dt += w * w;
    }
    int a0 = K->l;
    double st00 = 1.0, st11 = 1.0; /* -S^-1 (identity, or a term that vanishes: 1) */
    for (int k = 0; k < K->nsoc; k++) {
        int n = (int)K->q[k];
        const double *v = wbar + a0;
        double e2 = identity ? 1.0 : 1.0 / (eta[k] * eta[k]);
        if (k == S->cross) {
            double rv = 0.0, m1 = 0.0, m2 = 0.0, se = sqrt(e2), hh = sqrt(0.5);
            if (!identity) soc_eig(v, n, &rv, &m1, &m2);
            for (int j = 0; j < n; j++) {
                int64_t r = S->ref[a0 + j];
                if (r < 0) continue;
                double aj = al[a0 + j], p1 = j == 0 ? hh : (rv > 0.0 ? hh * v[j] / rv : 0.0);
                double p2 = j == 0 ? hh : -p1;
                double uj = m1 != 0.0 ? aj * p1 : 0.0, vj = m2 != 0.0 ? aj * p2 : 0.0;
                if (r < c) {
                    S->RR[(size_t)S->slot[a0 + j] * nbm + (r - S->bstart[S->blk[r]])] = se * aj;
                    S->pf[r] += uj;
                    S->qf[r] += vj;
                } else {
                    S->dt += aj * aj * e2;
                    S->pt += uj;
                    S->qt += vj;
                }
            }
            if (m1 != 0.0) st00 = -1.0 / (m1 * e2);
            if (m2 != 0.0) st11 = -1.0 / (m2 * e2);
            a0 += n;
            continue;
        }
        /* rows of W^-1 diag(alpha) E: (W^-1)_jl = (2 u_j u_l - J_jl) / eta, u = J v */
        double ie = identity ? 1.0 : 1.0 / eta[k];
        int s0 = S->slot[a0];
        for (int j = 0; j < n; j++) {
            double uj = j == 0 ? v[0] : -v[j];
            double *row = S->RR + (size_t)(s0 + j) * nbm;
            for (int l = 0; l < n; l++) {
                int64_t r = S->ref[a0 + l];
                if (r < 0) continue;
                double wjl;
                if (identity) wjl = j == l ? 1.0 : 0.0;
                else {
                    double ul = l == 0 ? v[0] : -v[l];
                    wjl = (2.0 * uj * ul - (j == l ? (j == 0 ? 1.0 : -1.0) : 0.0)) * ie;
                }
                row[r - S->bstart[S->blk[r]]] += wjl * al[a0 + l];
            }
        }
        a0 += n;
    }
    double *T = S->T;
    for (int g = 0; g < S->ng; g++) {
        int f0 = (int)S->gfs[g], f1 = (int)S->gfs[g + 1], z0 = (int)S->gz[g];
        int n = (int)S->gz[g + 1] - z0, w9 = n + 6;
        int b0 = S->blk[f0 < c ? f0 : c - 1], b1 = f1 < c ? S->blk[f1] : S->nblk;
        if (f1 == f0) continue;
        int nr = f1 - f0;
        const double *Pg = S->P + S->poff[g];
        double *Z = S->Z;
        /* Z = L_b^T [P_b, Q_b] per contact block b (nr, n + 6), D_b = L_b L_b^T the Gram of the
         * block's root rows (the block's share of G^T W^-2 G, formed as the dense method forms
         * (W^-1 G)^T (W^-1 G)): n_b rows per block instead of its root rows' count */
        for (int b = b0; b < b1; b++) {
            int fb = (int)S->bstart[b], nb = (int)S->bstart[b + 1] - fb;
            double Lb[64];
            if (nb > 8) return 0;
            for (int i = 0; i < nb * nb; i++) Lb[i] = 0.0;
            for (int sI = S->roff[b]; sI < S->roff[b + 1]; sI++) {
                const double *rr = S->RR + (size_t)sI * nbm;
                for (int i = 0; i < nb; i++)
                    for (int j = 0; j <= i; j++) Lb[i * nb + j] += rr[i] * rr[j];
            }
            for (int j = 0; j < nb; j++) { /* Cholesky, lower, in place */
                double t = Lb[j * nb + j];
                for (int k2 = 0; k2 < j; k2++) t -= Lb[j * nb + k2] * Lb[j * nb + k2];
                if (!(t > 0.0)) return 0;
                double piv = sqrt(t), rp = 1.0 / piv;
                Lb[j * nb + j] = piv;
                for (int i = j + 1; i < nb; i++) {
                    double u = Lb[i * nb + j];
                    for (int k2 = 0; k2 < j; k2++) u -= Lb[i * nb + k2] * Lb[j * nb + k2];
                    Lb[i * nb + j] = u * rp;
                }
            }
            for (int tr = 0; tr < nb; tr++) { /* row tr of L_b^T: L_b[s][tr], s >= tr */
                double *zr = Z + (size_t)(fb + tr - f0) * w9;
                for (int j = 0; j < w9; j++) zr[j] = 0.0;
                for (int t = tr; t < nb; t++) {
                    double x = Lb[t * nb + tr];
                    const double *pp = Pg + (size_t)(fb + t - f0) * n, *q = S->Q + (size_t)(fb + t) * 6;
                    for (int j = 0; j < n; j++) zr[j] += x * pp[j];
                    for (int a = 0; a < 6; a++) zr[n + a] += x * q[a];
                }
            }
        }
        /* Householder QR of Z's first n columns, applied to all */
        for (int j = 0; j < n; j++) {
            double nrm = 0.0;
            for (int i = j; i < nr; i++) nrm += Z[(size_t)i * w9 + j] * Z[(size_t)i * w9 + j];
            nrm = sqrt(nrm);
            if (!(nrm > 0.0 && nrm < INFINITY)) return 0;
            double x0 = Z[(size_t)j * w9 + j], alpha = x0 > 0.0 ? -nrm : nrm;
            double v0 = x0 - alpha, vnorm2 = v0 * v0;
            for (int i = j + 1; i < nr; i++) vnorm2 += Z[(size_t)i * w9 + j] * Z[(size_t)i * w9 + j];
            Z[(size_t)j * w9 + j] = v0; /* the reflector v in column j, rows j.. */
            if (vnorm2 > 0.0) {
                double beta = 2.0 / vnorm2;
                for (int k2 = j + 1; k2 < w9; k2++) {
                    double t = 0.0;
                    for (int i = j; i < nr; i++) t += Z[(size_t)i * w9 + j] * Z[(size_t)i * w9 + k2];
                    t *= beta;
                    for (int i = j; i < nr; i++) Z[(size_t)i * w9 + k2] -= t * Z[(size_t)i * w9 + j];
                }
            }
            Z[(size_t)j * w9 + j] = alpha;
        }
        int top = n < nr ? n : nr;
        /* the tip's w block: Y2^T Y2 (rows n.. of the 6 Q columns) */
        for (int i = top; i < nr; i++) {
            const double *y = Z + (size_t)i * w9 + n;
            for (int a = 0; a < 6; a++)
                for (int b = 0; b < 6; b++) T[a * TIP + b] += y[a] * y[b];
        }
        for (int r = f0; r < f1; r++) { /* Q_g^T (p, q) */
            const double *q = S->Q + (size_t)r * 6;
            for (int a = 0; a < 6; a++) {
                T[a * TIP + T_S] += q[a] * S->pf[r];
                T[a * TIP + T_S + 1] += q[a] * S->qf[r];
            }
        }
        if (n == 0) continue;
        if (nr < n) return 0;
        double *R = S->Lg + S->loff[g], *V = S->Y + (size_t)z0 * TIP;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) R[i * n + j] = j >= i ? Z[(size_t)i * w9 + j] : 0.0;
        /* V = R11^-T B_g: w columns R12, t 0, l R11^-T Cz_g^T, sigma R11^-T P_g^T (p, q) */
        double Bc[64 * 9];
        for (int i = 0; i < n; i++) {
            double bp = 0.0, bq = 0.0;
            for (int r = f0; r < f1; r++) {
                double pr = Pg[(size_t)(r - f0) * n + i];
                bp += pr * S->pf[r];
                bq += pr * S->qf[r];
            }
            for (int a = 0; a < 6; a++) Bc[i * 8 + a] = S->Cz[(size_t)a * S->nz + z0 + i];
            Bc[i * 8 + 6] = bp;
            Bc[i * 8 + 7] = bq;
        }
        for (int i = 0; i < n; i++) {
            double rii = R[i * n + i];
            if (!(rii != 0.0)) return 0;
            double *vi = V + (size_t)i * TIP;
            for (int a = 0; a < 6; a++) vi[a] = Z[(size_t)i * w9 + n + a];
            vi[T_T] = 0.0;
            for (int a = 0; a < 8; a++) {
                double t = Bc[i * 8 + a];
                for (int k2 = 0; k2 < i; k2++) t -= R[k2 * n + i] * V[(size_t)k2 * TIP + T_L + a];
                vi[T_L + a] = t / rii;
            }
        }
        for (int i = 0; i < n; i++) { /* T -= V^T V, upper triangle, but the w block (Y2^T Y2) */
            const double *vi = V + (size_t)i * TIP;
            for (int a = 0; a < TIP; a++) {
                double va = vi[a];
                if (va == 0.0) continue;
                for (int b = (a < 6 ? 6 : a); b < TIP; b++) T[a * TIP + b] -= va * vi[b];
            }
        }
    }
    /* the lower triangle below the w block: V^T V is symmetric and each entry is summed in the
     * same order on either side, so the mirror is the full product's, bit for bit */
    for (int a = 6; a < TIP; a++)
        for (int b = 0; b < a; b++) T[a * TIP + b] = T[b * TIP + a];
    T[T_T * TIP + T_T] += S->dt;
    T[T_T * TIP + T_S] += S->pt;
    T[T_T * TIP + T_S + 1] += S->qt;
    for (int a = 0; a < 6; a++) { /* the equalities G Q w (C_w) and the symmetric entries */
        for (int b = 0; b < 6; b++) {
            T[a * TIP + T_L + b] += S->Cw[b * 6 + a];
            T[(T_L + b) * TIP + a] += S->Cw[b * 6 + a];
        }
        T[(T_S)*TIP + a] = T[a * TIP + T_S];
        T[(T_S + 1) * TIP + a] = T[a * TIP + T_S + 1];
    }
    T[T_S * TIP + T_T] = T[T_T * TIP + T_S];
    T[(T_S + 1) * TIP + T_T] = T[T_T * TIP + T_S + 1];
    T[T_S * TIP + T_S] += st00;
    T[(T_S + 1) * TIP + T_S + 1] += st11;
    /* LU with partial pivoting, in place */
    for (int j = 0; j < TIP; j++) {
        int p = j;
        double best = fabs(T[j * TIP + j]);
        for (int i = j + 1; i < TIP; i++)
            if (fabs(T[i * TIP + j]) > best) best = fabs(T[i * TIP + j]), p = i;
        if (!(best > 0.0 && best < INFINITY)) return 0;
        S->piv[j] = p;
        if (p != j)
            for (int k = 0; k < TIP; k++) {
                double t = T[j * TIP + k];
                T[j * TIP + k] = T[p * TIP + k];
                T[p * TIP + k] = t;
            }
        double rp = 1.0 / T[j * TIP + j];
        for (int i = j + 1; i < TIP; i++) {
            double l = T[i * TIP + j] * rp;
            T[i * TIP + j] = l;
            if (l == 0.0) continue;
            for (int k = j + 1; k < TIP; k++) T[i * TIP + k] -= l * T[j * TIP + k];
        }
    }
    return 1;
}

/* x = (G^T W^-2 G)^-1 r by the factored KKT system: y_g = R11^-T r_g, the tip
 * T tip = (0, r_t, 0, 0) - sum V_g^T y_g, then z_g = R11^-1 (y_g - V_g tip). */
static void sr_solve(SR *S, const double *r, double *x) {
    int nz = S->nz;
    double tip[TIP];
    for (int a = 0; a < TIP; a++) tip[a] = 0.0;
    tip[T_T] = r[nz];
    double *yv = S->yv;
    for (int g = 0; g < S->ng; g++) {
        int z0 = (int)S->gz[g], n = (int)S->gz[g + 1] - z0;
        const double *R = S->Lg + S->loff[g], *V = S->Y + (size_t)z0 * TIP;
        for (int i = 0; i < n; i++) {
            double t = r[z0 + i];
            for (int k = 0; k < i; k++) t -= R[k * n + i] * yv[z0 + k];
            yv[z0 + i] = t / R[i * n + i];
        }
        for (int i = 0; i < n; i++) {
            const double *vi = V + (size_t)i * TIP;
            double yi = yv[z0 + i];
            for (int a = 0; a < TIP; a++) tip[a] -= vi[a] * yi;
        }
    }
    for (int j = 0; j < TIP; j++) { /* P, then L U */
        int p = S->piv[j];
        if (p != j) {
            double t = tip[j];
            tip[j] = tip[p];
            tip[p] = t;
        }
    }
    const double *T = S->T;
    for (int i = 0; i < TIP; i++)
        for (int k = 0; k < i; k++) tip[i] -= T[i * TIP + k] * tip[k];
    for (int i = TIP - 1; i >= 0; i--) {
        double t = tip[i];
        for (int k = i + 1; k < TIP; k++) t -= T[i * TIP + k] * tip[k];
        tip[i] = t / T[i * TIP + i];
    }
    for (int g = 0; g < S->ng; g++) {
        int z0 = (int)S->gz[g], n = (int)S->gz[g + 1] - z0;
        const double *R = S->Lg + S->loff[g], *V = S->Y + (size_t)z0 * TIP;
        for (int i = n - 1; i >= 0; i--) {
            const double *vi = V + (size_t)i * TIP;
            double t = yv[z0 + i];
            for (int a = 0; a < TIP; a++) t -= vi[a] * tip[a];
            for (int k = i + 1; k < n; k++) t -= R[i * n + k] * x[z0 + k];
            x[z0 + i] = t / R[i * n + i];
        }
    }
    x[nz] = tip[T_T];
}

/* The pieces of the method that touch G, as _ipm.c's newton / refine_once / newton_refined
 * (the structured-rows branch: W^-1 G never formed) with SR for Rows and sr_solve for the
 * Cholesky solve. */
typedef struct {
    int m, nx;
    Cone K;
    SR *R;
    const double *d, *wbar, *eta;
} SSys;

static void s_newton(const SSys *S, const double *bx, const double *bz, const double *ds_t,
                     double *dx, double *ds, double *dz, double *dzs, double *dss, double *tmp,
                     double *rhs) {
    int m = S->m;
    apply_w(bz, &S->K, S->d, S->wbar, S->eta, tmp, 1);
    for (int i = 0; i < m; i++) tmp[i] = ds_t[i] - tmp[i]; /* u */
    apply_w(tmp, &S->K, S->d, S->wbar, S->eta, dss, 1);
    sr_gemv_t(S->R, dss, bx, -1.0, rhs, m); /* bx - G^T W^-1 u */
    sr_solve(S->R, rhs, dx);
    sr_gemv(S->R, dx, NULL, 1.0, dz, m);
    apply_w(dz, &S->K, S->d, S->wbar, S->eta, ds, 1);
    for (int i = 0; i < m; i++) dzs[i] = tmp[i] + ds[i]; /* u + W^-1 G dx */
    for (int i = 0; i < m; i++) dss[i] = ds_t[i] - dzs[i];
    apply_w(dzs, &S->K, S->d, S->wbar, S->eta, dz, 1);
    apply_w(dss, &S->K, S->d, S->wbar, S->eta, ds, 0);
}

/* One refinement step; 0 (nothing changed) where the residual is within REFINE_STOP of the
 * right-hand side's norm `bn` (the step's correction would be at the rounding level). */
static int s_refine_once(const SSys *S, const double *bx, const double *bz, const double *ds_t,
                         double *dx, double *ds, double *dz, double *dzs, double *dss,
                         double *wx, double *wm, double bn) {
    int m = S->m, nx = S->nx;
    double *tmp = wm + 6 * m;
    double *rx = wx, *rz = wm, *rs = wm + m;
    sr_gemv_t(S->R, dz, bx, -1.0, rx, m);
    sr_gemv(S->R, dx, bz, -1.0, rz, m);
    for (int i = 0; i < m; i++) rz[i] -= ds[i];
    apply_w(dz, &S->K, S->d, S->wbar, S->eta, wm + 2 * m, 0);
    apply_w(ds, &S->K, S->d, S->wbar, S->eta, wm + 3 * m, 1);
    for (int i = 0; i < m; i++) rs[i] = ds_t[i] - wm[2 * m + i] - wm[3 * m + i];
    if (REFINE_STOP > 0.0) {
        double rn = 0.0;
        for (int i = 0; i < nx; i++) rn += rx[i] * rx[i];
        for (int i = 0; i < m; i++) rn += rz[i] * rz[i] + rs[i] * rs[i];
        if (sqrt(rn) <= REFINE_STOP * bn) return 0;
    }
    double *ex = wx, *es = wm + 2 * m, *ez = wm + 3 * m, *ezs = wm + 4 * m, *ess = wm + 5 * m;
    s_newton(S, rx, rz, rs, ex, es, ez, ezs, ess, tmp, wx + nx);
    for (int i = 0; i < nx; i++) dx[i] += ex[i];
    for (int i = 0; i < m; i++) {
        ds[i] += es[i];
        dz[i] += ez[i];
        dzs[i] += ezs[i];
        dss[i] += ess[i];
    }
    return 1;
}

static void s_newton_refined(const SSys *S, const double *bx, const double *bz,
                             const double *ds_t, double *dx, double *ds, double *dz, double *dzs,
                             double *dss, double *wx, double *wm, int refine) {
    s_newton(S, bx, bz, ds_t, dx, ds, dz, dzs, dss, wm + 6 * S->m, wx + S->nx);
    double bn = 0.0;
    if (REFINE_STOP > 0.0 && refine > 0) {
        for (int i = 0; i < S->nx; i++) bn += bx[i] * bx[i];
        for (int i = 0; i < S->m; i++) bn += bz[i] * bz[i] + ds_t[i] * ds_t[i];
        bn = sqrt(bn);
    }
    for (int r = 0; r < refine; r++)
        if (!s_refine_once(S, bx, bz, ds_t, dx, ds, dz, dzs, dss, wx, wm, bn)) break;
}

/* _ipm.c's solve_one with the structured system (the same steps in the same order). */
static int s_solve_one(SR *R, const double *h, const double *c, const Cone *K, int m, int nx,
                       double tol_feas, double tol_gap, int max_iter, int refine, double *x,
                       double *s, double *z, int *iters, double *w) {
    int l = K->l, nsoc = K->nsoc, nu = l + nsoc;
    double *zero_m = w, *wbar = w + m, *lam = w + 2 * m;
    double *rz = w + 5 * m, *bz = w + 6 * m, *ds_t = w + 7 * m, *ds = w + 8 * m;
    double *dz = w + 9 * m, *dzs = w + 10 * m, *dss = w + 11 * m, *tmp = w + 12 * m;
    double *tmp2 = w + 13 * m, *wm = w + 14 * m; /* wm: 7 m */
    w += 21 * m;
    double *zero_n = w, *rhs = w + nx, *tmpx = w + 2 * nx, *rx = w + 3 * nx, *bx = w + 4 * nx;
    double *dx = w + 5 * nx, *wx = w + 6 * nx; /* wx: 2 nx */
    w += 9 * nx;
    double *d = w, *eta = w + l;
    memset(zero_m, 0, sizeof(double) * m);
    memset(zero_n, 0, sizeof(double) * nx);
    SSys S = {m, nx, *K, R, d, wbar, eta};
    *iters = 0;

    /* initial point: least-squares x, minimum-norm z, shifted into the cone */
    if (!sr_factor(R, K, d, wbar, eta, 1)) return ZERO_PIVOT;
    sr_gemv_t(R, h, zero_n, 1.0, rhs, m);
    sr_solve(R, rhs, x);
    sr_gemv(R, x, h, -1.0, s, m); /* h - G x */
    shift_into_cone(s, K);
    sr_solve(R, c, tmpx);
    sr_gemv(R, tmpx, zero_m, -1.0, z, m);
    shift_into_cone(z, K);

    double hh = 0.0, cc = 0.0;
    for (int r = 0; r < m; r++) hh += h[r] * h[r];
    for (int j = 0; j < nx; j++) cc += c[j] * c[j];
    double hn = mx(1.0, sqrt(hh)), cn = mx(1.0, sqrt(cc));
    for (int it = 0; it < max_iter; it++) {
        *iters = it;
        double pcost = 0.0, dcost = 0.0, gap = 0.0;
        for (int j = 0; j < nx; j++) pcost += c[j] * x[j];
        for (int r = 0; r < m; r++) {
            dcost -= h[r] * z[r];
            gap += s[r] * z[r];
        }
        for (int r = 0; r < m; r++) tmp[r] = s[r] - h[r];
        sr_gemv(R, x, tmp, 1.0, rz, m); /* G x + s - h */
        sr_gemv_t(R, z, c, 1.0, rx, m);
        double pres = 0.0, dres = 0.0;
        for (int r = 0; r < m; r++) pres += rz[r] * rz[r];
        for (int j = 0; j < nx; j++) dres += rx[j] * rx[j];
        pres = sqrt(pres) / hn;
        dres = sqrt(dres) / cn;
        if (!(isfinite(pres) && isfinite(dres) && isfinite(gap))) return NON_FINITE;
        double gtol = tol_gap * mx(1.0, mn(fabs(pcost), fabs(dcost)));
        if (pres <= tol_feas && dres <= tol_feas && gap <= gtol && fabs(pcost - dcost) <= gtol)
            return CONVERGED;
        if (dcost > 0.0) { /* the Farkas test of _ipm.c */
            double gz = 0.0;
            for (int j = 0; j < nx; j++) gz += (rx[j] - c[j]) * (rx[j] - c[j]);
            if (sqrt(gz) <= tol_feas * dcost) {
                double inv = 1.0 / dcost;
                for (int r = 0; r < m; r++) z[r] *= inv;
                return INFEASIBLE;
            }
        }
        int near = pres <= REFINE_NEAR * tol_feas && dres <= REFINE_NEAR * tol_feas &&
                   gap <= REFINE_NEAR * gtol;
        int close = pres <= 1e2 * tol_feas && dres <= 1e2 * tol_feas && gap <= 1e2 * gtol &&
                    fabs(pcost - dcost) <= 1e2 * gtol;
        if (!scaling(s, z, K, d, wbar, eta, lam)) return close ? INACCURATE : NOT_INTERIOR;
        if (!sr_factor(R, K, d, wbar, eta, 0)) return close ? INACCURATE : ZERO_PIVOT;
        for (int j = 0; j < nx; j++) bx[j] = -rx[j];
        for (int r = 0; r < m; r++) bz[r] = -rz[r];
        for (int r = 0; r < m; r++) ds_t[r] = -lam[r];
        s_newton_refined(&S, bx, bz, ds_t, dx, ds, dz, dzs, dss, wx, wm, 0);
        double a_aff = mn(mn(1.0, max_step(s, ds, K)), max_step(z, dz, K));
        double om = 1.0 - a_aff;
        double sigma = om * (om * om);
        double mu = gap / nu;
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
        int steps = close ? CLOSE_REFINE * refine : near ? refine : FAR_REFINE;
        s_newton_refined(&S, bx, bz, ds_t, dx, ds, dz, dzs, dss, wx, wm, steps);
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

/* Nw = -Cw^-1 Cz (6, nz) by LU with partial pivoting of Cw = G K G^T (6, 6; scaled columns);
 * 0 when Cw is singular (rank G < 6 is excluded before). */
static int balance_map(const double *Cw, const double *Cz, double *Nw, int nz) {
    double A[36];
    int piv[6];
    memcpy(A, Cw, sizeof(A));
    for (int j = 0; j < 6; j++) {
        int p = j;
        for (int i = j + 1; i < 6; i++)
            if (fabs(A[i * 6 + j]) > fabs(A[p * 6 + j])) p = i;
        if (!(fabs(A[p * 6 + j]) > 0.0)) return 0;
        piv[j] = p;
        if (p != j)
            for (int k = 0; k < 6; k++) {
                double t = A[j * 6 + k];
                A[j * 6 + k] = A[p * 6 + k];
                A[p * 6 + k] = t;
            }
        for (int i = j + 1; i < 6; i++) {
            double l = A[i * 6 + j] / A[j * 6 + j];
            A[i * 6 + j] = l;
            for (int k = j + 1; k < 6; k++) A[i * 6 + k] -= l * A[j * 6 + k];
        }
    }
    for (int col = 0; col < nz; col++) {
        double b[6];
        for (int i = 0; i < 6; i++) b[i] = -Cz[(size_t)i * nz + col];
        for (int j = 0; j < 6; j++) {
            double t = b[j];
            b[j] = b[piv[j]];
            b[piv[j]] = t;
        }
        for (int i = 0; i < 6; i++)
            for (int k = 0; k < i; k++) b[i] -= A[i * 6 + k] * b[k];
        for (int i = 5; i >= 0; i--) {
            for (int k = i + 1; k < 6; k++) b[i] -= A[i * 6 + k] * b[k];
            b[i] /= A[i * 6 + i];
        }
        for (int i = 0; i < 6; i++) Nw[(size_t)i * nz + col] = b[i];
    }
    return 1;
}

/* ------------------------------------------------------------------ Python binding --- */

/* 1 when the rows fit the structure: every ref <= c, every cone other than `cross` within one
 * contact block and without t, t in the cross cone only; every group a union of blocks. */
static int sr_check(const SR *S, const Cone *K, int m) {
    int c = S->c, row = 0;
    for (int b = 0; b < K->l + K->nsoc; b++) {
        int n = b < K->l ? 1 : (int)K->q[b - K->l], blk = -1;
        for (int i = row; i < row + n; i++) {
            int64_t r = S->ref[i];
            if (r > c) return 0;
            if (r < 0) continue;
            if (b - K->l == S->cross) continue;
            if (r == c) {
                if (b >= K->l) return 0; /* t in an orthant row is a diagonal entry */
                continue;
            }
            if (blk < 0) blk = S->blk[r];
            else if (blk != S->blk[r]) return 0;
        }
        row += n;
    }
    for (int g = 0; g < S->ng; g++) {
        int f0 = (int)S->gfs[g], f1 = (int)S->gfs[g + 1];
        if (f1 < f0 || (f0 < c && S->bstart[S->blk[f0]] != f0) || (f1 < c && S->bstart[S->blk[f1]] != f1))
            return 0;
    }
    return row == m && S->gfs[0] == 0 && S->gfs[S->ng] == c && S->gz[0] == 0 && S->gz[S->ng] == S->nz;
}

/* solve(ref, alpha, bstart, gfs, gz, P, Q, Cz, Cw, Nw, h, cvec, q, x, s, z, m, c, nz, l, cross,
 *       tol, max_iter, refine) -> (status, iterations): one program (see the file's comment),
 * solved on the calling thread; x (nz + 1,), s, z (m,) written. */
static PyObject *py_solve(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    static const char fn[] = "solve";
    if (nargs != 24 && nargs != 25) {
        PyErr_SetString(PyExc_TypeError,
                        "solve: expected 24 or 25 arguments (ref, alpha, bstart, gfs, gz, P, Q, Cz, "
                        "Cw, Nw, h, cvec, q, x, s, z, m, c, nz, l, cross, tol, max_iter, refine[, "
                        "f])");
        return NULL;
    }
    long m = PyLong_AsLong(args[16]), c = PyLong_AsLong(args[17]), nz = PyLong_AsLong(args[18]);
    long l = PyLong_AsLong(args[19]), cross = PyLong_AsLong(args[20]);
    double tol = PyFloat_AsDouble(args[21]);
    long max_iter = PyLong_AsLong(args[22]), refine = PyLong_AsLong(args[23]);
    if (PyErr_Occurred()) return NULL;
    if (m < 1 || c < 1 || nz < 0 || l < 0 || l > m || m > (1 << 20) || c > (1 << 16) ||
        nz > (1 << 16)) {
        PyErr_SetString(PyExc_ValueError, "solve: sizes out of range");
        return NULL;
    }
    Py_buffer v[16], fb;
    for (int i = 0; i < 16; i++) v[i].obj = NULL;
    fb.obj = NULL;
    const Py_ssize_t d = sizeof(double), i8 = sizeof(int64_t);
    long nx = nz + 1;
    int ok = 1;
    Py_ssize_t len[16];
    for (int i = 0; i < 16 && ok; i++) {
        int writable = i >= 13 || i == 9; /* Nw: computed here */
        ok = PyObject_GetBuffer(args[i], &v[i], writable ? (PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE)
                                                         : PyBUF_C_CONTIGUOUS) == 0;
        len[i] = ok ? v[i].len : 0;
    }
    long nblk = ok ? (long)(len[2] / i8) - 1 : 0, ng = ok ? (long)(len[3] / i8) - 1 : 0;
    long nq = ok ? (long)(len[12] / i8) : 0;
    if (ok) {
        const Py_ssize_t want[16] = {i8 * m, d * m, len[2], i8 * (ng + 1), i8 * (ng + 1), len[5],
                                     d * c * 6, d * 6 * nz, d * 36, d * 6 * nz, d * m, d * nx,
                                     len[12], d * nx, d * m, d * m};
        for (int i = 0; i < 16 && ok; i++)
            if (len[i] != want[i]) {
                PyErr_Format(PyExc_ValueError, "%s: argument %d has %zd bytes, expected %zd", fn, i,
                             len[i], want[i]);
                ok = 0;
            }
        if (ok && (nblk < 1 || ng < 1 || cross >= nq || cone_rows(l, (const int64_t *)v[12].buf, nq) != m)) {
            PyErr_SetString(PyExc_ValueError, "solve: blocks, groups or cones inconsistent");
            ok = 0;
        }
    }
    if (ok && nargs == 25) ok = get_buf(fn, args[24], &fb, 1, d * c, "f");
    SR S;
    memset(&S, 0, sizeof(S));
    void *mem = NULL;
    int *imem = NULL;
    if (ok) {
        S.c = (int)c, S.nz = (int)nz, S.ng = (int)ng, S.nblk = (int)nblk, S.cross = (int)cross;
        S.ref = (const int64_t *)v[0].buf, S.alpha = (const double *)v[1].buf;
        S.bstart = (const int64_t *)v[2].buf, S.gfs = (const int64_t *)v[3].buf;
        S.gz = (const int64_t *)v[4].buf, S.P = (const double *)v[5].buf;
        S.Q = (const double *)v[6].buf, S.Cz = (const double *)v[7].buf;
        S.Cw = (const double *)v[8].buf, S.Nw = (const double *)v[9].buf;
        imem = (int *)malloc(sizeof(int) * ((size_t)c + 2 * nblk + 3 * ng + 3 + m));
        ok = imem != NULL;
    }
    size_t np = 0, nl = 0, nzs = 0;
    int maxn = 0;
    if (ok) { /* the block of every row, the offsets, the sizes they need */
        S.blk = imem, S.poff = imem + c, S.loff = S.poff + ng;
        const int64_t *bs = S.bstart, *gs = S.gfs, *gz = S.gz;
        ok = bs[0] == 0 && bs[nblk] == c;
        for (long b = 0; ok && b < nblk; b++) {
            ok = bs[b + 1] > bs[b];
            for (int64_t r = bs[b]; ok && r < bs[b + 1]; r++) S.blk[r] = (int)b;
        }
        ok = ok && gs[0] == 0 && gz[0] == 0; /* the groups start at 0: none indexes below */
        for (long g = 0; ok && g < ng; g++) {
            ok = gs[g + 1] >= gs[g] && gz[g + 1] >= gz[g] && gs[g + 1] <= c && gz[g + 1] <= nz;
            int n = ok ? (int)(gz[g + 1] - gz[g]) : 0;
            S.poff[g] = (int)np;
            S.loff[g] = (int)nl;
            np += (size_t)(gs[g + 1] - gs[g]) * n;
            nl += (size_t)n * n;
            if (n > maxn) maxn = n;
        }
        ok = ok && maxn <= 64 && len[5] == (Py_ssize_t)(d * np);
        for (long i = 0; ok && i < m; i++) ok = S.ref[i] <= c;
        Cone K0 = {(int)l, (int)nq, (const int64_t *)v[12].buf};
        ok = ok && sr_check(&S, &K0, (int)m);
        /* root rows (sr_factor): one per orthant or cross-cone row, a cone's size per cone */
        S.roff = S.loff + ng, S.slot = S.roff + nblk + 1;
        int *cnt = S.slot + m; /* (nblk,) */
        for (long b = 0; ok && b < nblk; b++) {
            cnt[b] = 0;
            if (bs[b + 1] - bs[b] > S.nbmax) S.nbmax = (int)(bs[b + 1] - bs[b]);
        }
        for (int pass = 0; ok && pass < 2; pass++) {
            if (pass == 1) {
                S.roff[0] = 0;
                for (long b = 0; b < nblk; b++) S.roff[b + 1] = S.roff[b] + cnt[b], cnt[b] = S.roff[b];
            }
            int row = 0;
            for (int b = 0; b < K0.l + K0.nsoc; b++) {
                int n = b < K0.l ? 1 : (int)K0.q[b - K0.l], cone = b - K0.l;
                if (b < K0.l || cone == S.cross) {
                    for (int i = row; i < row + n; i++) {
                        S.slot[i] = 0;
                        int64_t r = S.ref[i];
                        if (r >= 0 && r < c) {
                            if (pass == 1) S.slot[i] = cnt[S.blk[r]];
                            cnt[S.blk[r]]++;
                        }
                    }
                } else {
                    int blk = -1;
                    for (int i = row; i < row + n; i++) {
                        S.slot[i] = 0;
                        if (S.ref[i] >= 0 && S.ref[i] < c && blk < 0) blk = S.blk[S.ref[i]];
                    }
                    if (blk >= 0) {
                        if (pass == 1) S.slot[row] = cnt[blk];
                        cnt[blk] += n;
                    }
                }
                row += n;
            }
        }
        for (long g = 0; ok && g < ng; g++) {
            int f0 = (int)gs[g], f1 = (int)gs[g + 1], n = (int)(gz[g + 1] - gz[g]);
            if (f1 == f0) continue;
            size_t zs = (size_t)(f1 - f0) * (n + 6);
            if (zs > nzs) nzs = zs;
        }
        if (!ok)
            PyErr_SetString(PyExc_ValueError,
                            "solve: the rows, blocks and groups do not have the structure");
    }
    if (ok) {
        size_t need = (size_t)S.roff[nblk] * S.nbmax + nzs + nl + (size_t)nz * TIP + TIP * TIP +
                      4 * (size_t)c + nz + (size_t)21 * m + (size_t)9 * nx + l + nq;
        mem = malloc(sizeof(double) * need);
        if (mem == NULL) {
            PyErr_NoMemory();
            ok = 0;
        }
    }
    int st = 0, it = 0;
    if (ok) {
        double *w = (double *)mem;
        S.RR = w, w += (size_t)S.roff[nblk] * S.nbmax;
        S.Z = w, w += nzs;
        S.Lg = w, w += nl;
        S.Y = w, w += (size_t)nz * TIP;
        S.T = w, w += TIP * TIP;
        S.pf = w, S.qf = w + c, S.f = w + 2 * c, S.gf = w + 3 * c, w += 4 * (size_t)c;
        S.yv = w, w += nz;
        Cone K = {(int)l, (int)nq, (const int64_t *)v[12].buf};
        Py_BEGIN_ALLOW_THREADS;
        if (!balance_map(S.Cw, S.Cz, (double *)v[9].buf, (int)nz)) st = ZERO_PIVOT;
        else st = s_solve_one(&S, (const double *)v[10].buf, (const double *)v[11].buf, &K, (int)m,
                         (int)nx, tol, tol, (int)max_iter, (int)refine, (double *)v[13].buf,
                         (double *)v[14].buf, (double *)v[15].buf, &it, w);
        if (fb.obj != NULL) { /* F z of the last iterate, for the caller's certificate */
            sr_force(&S, (const double *)v[13].buf);
            memcpy(fb.buf, S.f, sizeof(double) * (size_t)c);
        }
        Py_END_ALLOW_THREADS;
    }
    free(mem);
    free(imem);
    for (int i = 0; i < 16; i++)
        if (v[i].obj != NULL) PyBuffer_Release(&v[i]);
    if (fb.obj != NULL) PyBuffer_Release(&fb);
    if (!ok) return NULL;
    return Py_BuildValue("(ii)", st, it);
}

/* force_map(K, J, G, M, c, n) -> the kept columns' count w: M[:c w] (the leading c w entries,
 * row-major (c, w)) = [K J, K G^T] (c, n + 6) with K (c, c), J (c, n), G (6, c), its zero
 * columns dropped and the others scaled to unit norm: structured.force_map's M.  The products
 * skip K's zeros (K is block-diagonal by contact): O(nnz(K) (n + 6)). */
static PyObject *py_force_map(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    static const char fn[] = "force_map";
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "force_map: expected 6 arguments (K, J, G, M, c, n)");
        return NULL;
    }
    long c = PyLong_AsLong(args[4]), n = PyLong_AsLong(args[5]);
    if (PyErr_Occurred()) return NULL;
    if (c < 1 || n < 0 || c > (1 << 16) || n > (1 << 16)) {
        PyErr_SetString(PyExc_ValueError, "force_map: sizes out of range");
        return NULL;
    }
    const Py_ssize_t d = sizeof(double);
    long w = n + 6, kept = 0;
    Py_buffer v[4];
    for (int i = 0; i < 4; i++) v[i].obj = NULL;
    int ok = get_buf(fn, args[0], &v[0], 0, d * c * c, "K");
    ok = ok && get_buf(fn, args[1], &v[1], 0, d * c * n, "J");
    ok = ok && get_buf(fn, args[2], &v[2], 0, d * 6 * c, "G");
    ok = ok && get_buf(fn, args[3], &v[3], 1, d * c * w, "M");
    double *A = ok ? (double *)malloc(sizeof(double) * ((size_t)c * w + w)) : NULL;
    if (ok && A == NULL) {
        PyErr_NoMemory();
        ok = 0;
    }
    if (ok) {
        const double *K = (const double *)v[0].buf, *J = (const double *)v[1].buf;
        const double *G = (const double *)v[2].buf;
        double *M = (double *)v[3].buf, *nrm = A + (size_t)c * w;
        Py_BEGIN_ALLOW_THREADS;
        memset(A, 0, sizeof(double) * (size_t)c * w);
        for (long i = 0; i < c; i++) {
            double *ai = A + (size_t)i * w;
            for (long k = 0; k < c; k++) {
                double kk = K[(size_t)i * c + k];
                if (kk == 0.0) continue;
                const double *jk = J + (size_t)k * n;
                for (long j = 0; j < n; j++) ai[j] += kk * jk[j];
                for (int b = 0; b < 6; b++) ai[n + b] += kk * G[(size_t)b * c + k];
            }
        }
        for (long j = 0; j < w; j++) {
            double t = 0.0;
            for (long i = 0; i < c; i++) t += A[(size_t)i * w + j] * A[(size_t)i * w + j];
            nrm[j] = sqrt(t);
            if (nrm[j] > 0.0) kept++;
        }
        for (long i = 0; i < c; i++) {
            const double *ai = A + (size_t)i * w;
            double *mi = M + (size_t)i * kept;
            for (long j = 0, o = 0; j < w; j++)
                if (nrm[j] > 0.0) mi[o++] = ai[j] / nrm[j];
        }
        Py_END_ALLOW_THREADS;
    }
    free(A);
    for (int i = 0; i < 4; i++)
        if (v[i].obj != NULL) PyBuffer_Release(&v[i]);
    if (!ok) return NULL;
    return PyLong_FromLong(kept);
}

/* gather(M, G, perm, zorder, gfs, gz, P, Q, Cz, Cw, c, n): the solve's inputs from the force
 * map M (c, n + 6) in a layout's order (structured_ipm._Layout): P the groups' dense blocks
 * (row-major, group by group: M[perm[r], zorder[j]], r and j the group's force rows and
 * columns), Q = M[perm, n:] (c, 6), Cz = G M[:, zorder] (6, n) summed over the groups' blocks
 * only (M's first n columns are zero outside them), Cw = G M[:, n:] (6, 6). */
static PyObject *py_gather(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    static const char fn[] = "gather";
    if (nargs != 12) {
        PyErr_SetString(PyExc_TypeError, "gather: expected 12 arguments (M, G, perm, zorder, "
                                         "gfs, gz, P, Q, Cz, Cw, c, n)");
        return NULL;
    }
    long c = PyLong_AsLong(args[10]), n = PyLong_AsLong(args[11]);
    if (PyErr_Occurred()) return NULL;
    if (c < 1 || n < 0 || c > (1 << 16) || n > (1 << 16)) {
        PyErr_SetString(PyExc_ValueError, "gather: sizes out of range");
        return NULL;
    }
    const Py_ssize_t d = sizeof(double), i8 = sizeof(int64_t);
    long w = n + 6;
    Py_buffer v[10];
    for (int i = 0; i < 10; i++) v[i].obj = NULL;
    int ok = get_buf(fn, args[0], &v[0], 0, d * c * w, "M");
    ok = ok && get_buf(fn, args[1], &v[1], 0, d * 6 * c, "G");
    ok = ok && get_buf(fn, args[2], &v[2], 0, i8 * c, "perm");
    ok = ok && get_buf(fn, args[3], &v[3], 0, i8 * n, "zorder");
    ok = ok && PyObject_GetBuffer(args[4], &v[4], PyBUF_C_CONTIGUOUS) == 0;
    long ng = ok ? (long)(v[4].len / i8) - 1 : 0;
    ok = ok && get_buf(fn, args[5], &v[5], 0, i8 * (ng + 1), "gz");
    ok = ok && PyObject_GetBuffer(args[6], &v[6], PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE) == 0;
    long nnz = ok ? (long)(v[6].len / d) : 0;
    ok = ok && get_buf(fn, args[7], &v[7], 1, d * c * 6, "Q");
    ok = ok && get_buf(fn, args[8], &v[8], 1, d * 6 * n, "Cz");
    ok = ok && get_buf(fn, args[9], &v[9], 1, d * 36, "Cw");
    const double *M = ok ? (const double *)v[0].buf : NULL;
    const double *G = ok ? (const double *)v[1].buf : NULL;
    const int64_t *perm = ok ? (const int64_t *)v[2].buf : NULL;
    const int64_t *zorder = ok ? (const int64_t *)v[3].buf : NULL;
    const int64_t *gfs = ok ? (const int64_t *)v[4].buf : NULL;
    const int64_t *gz = ok ? (const int64_t *)v[5].buf : NULL;
    if (ok) { /* the layout's indices in range, P exactly the groups' blocks */
        long tot = 0;
        ok = ng >= 1 && gfs[0] == 0 && gfs[ng] == c && gz[0] == 0 && gz[ng] == n;
        for (long g = 0; ok && g < ng; g++) {
            ok = gfs[g + 1] >= gfs[g] && gz[g + 1] >= gz[g];
            tot += (long)((gfs[g + 1] - gfs[g]) * (gz[g + 1] - gz[g]));
        }
        ok = ok && tot == nnz;
        for (long r = 0; ok && r < c; r++) ok = perm[r] >= 0 && perm[r] < c;
        for (long j = 0; ok && j < n; j++) ok = zorder[j] >= 0 && zorder[j] < n;
        if (!ok && !PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "gather: the layout does not fit M");
    }
    if (ok) {
        double *P = (double *)v[6].buf, *Q = (double *)v[7].buf, *Cz = (double *)v[8].buf;
        double *Cw = (double *)v[9].buf;
        memset(Cz, 0, sizeof(double) * 6 * (size_t)n);
        memset(Cw, 0, sizeof(double) * 36);
        long o = 0;
        for (long g = 0; g < ng; g++) {
            long z0 = (long)gz[g], nc = (long)gz[g + 1] - z0;
            for (int64_t r = gfs[g]; r < gfs[g + 1]; r++, o += nc) {
                const double *mr = M + (size_t)perm[r] * w;
                for (long j = 0; j < nc; j++) P[o + j] = mr[zorder[z0 + j]];
                memcpy(Q + (size_t)r * 6, mr + n, sizeof(double) * 6);
                for (int a = 0; a < 6; a++) {
                    double ga = G[(size_t)a * c + perm[r]];
                    if (ga == 0.0) continue;
                    double *cz = Cz + (size_t)a * n + z0;
                    for (long j = 0; j < nc; j++) cz[j] += ga * P[o + j];
                }
            }
        }
        for (long i = 0; i < c; i++) {
            const double *mq = M + (size_t)i * w + n;
            for (int a = 0; a < 6; a++) {
                double ga = G[(size_t)a * c + i];
                if (ga == 0.0) continue;
                for (int b = 0; b < 6; b++) Cw[a * 6 + b] += ga * mq[b];
            }
        }
    }
    for (int i = 0; i < 10; i++)
        if (v[i].obj != NULL) PyBuffer_Release(&v[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef s_methods[] = {
    {"solve", (PyCFunction)(void (*)(void))py_solve, METH_FASTCALL,
     "Solve one block-arrow f2 program (see synergrasp.forces.batch.structured_ipm)."},
    {"force_map", (PyCFunction)(void (*)(void))py_force_map, METH_FASTCALL,
     "The column-scaled force map [K J, K G^T] of one grasp."},
    {"gather", (PyCFunction)(void (*)(void))py_gather, METH_FASTCALL,
     "The solve's blocks of the force map in a layout's order."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef s_module = {
    PyModuleDef_HEAD_INIT, "_structured_ipm",
    "The compiled interior-point method on the block-arrow f2 program (C99); see "
    "synergrasp.forces.batch.structured_ipm.",
    -1, s_methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__structured_ipm(void) {
    (void)module; /* _ipm.c's module definition, included with its method */
    return sg_stamped(PyModule_Create(&s_module));
}
