/* The closing of a DH hand's capsules on a primitive object, one candidate after another
 * (synergrasp.objects.closing_compiled documents the arguments and where it is used).
 *
 * Each candidate's closing is the stepping of synergrasp.objects.closing.close_hand
 * (method="steps") line for line: the closing sign from the capsules' midpoints at x +- step d,
 * the opening of a penetrating pre-shape (x <- x - step d until every driven link is clear of
 * the band, failing when a step leaves the bounds), then segments of steps x <- x + h v with
 * h = min(step, room to the nearest limit), an event where the nearest active link is within
 * the band, bisected back into it (50 halvings; the lower end if none lands in the band) where
 * the step passed through it, the touching links stopping the moving coordinates that drive
 * them, and the coordinates at a limit stopping there.  The postures are the same
 * floating-point expressions (x + h * v, 0.5 * (a + b), no fused multiply-add), so the same
 * decisions give the same postures bit for bit.  The link poses are the DH product
 * T_Pi = T_P0 A_1 ... A_i of synergrasp.model.kinematics.forward_kinematics and the distances
 * the closed forms of synergrasp.objects.distance (segment_gaps, with the cylinder's cutoff at
 * the band): both agree with the numpy paths to rounding.
 *
 * The one addition: a scan step whose every active link is proved outside the band by the
 * motion bound (LinkField.motion: a move dq of the joints moves no point of capsule s by more
 * than sum_j |dq_j| R[s, j], from the last posture whose distances are known) is not
 * evaluated: its answer (no event) is known.  Nothing is kept between calls (the one global,
 * the main thread's id, is set at import); every size and index read from the arguments is
 * checked before it is used, and the indices are read from copies.  In the main thread a
 * signal (Ctrl-C) is checked every SIGNAL_EVERY candidates: the call then raises. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../_stamp.h" /* sg_stamped: the build stamp */

#define BISECTIONS 50
#define LIMIT_TOL 1e-12
#define DEEP2 1e-24
/* stopped codes (synergrasp.objects.lockstep): not moved by d, at a limit; else a link */
#define NONE (-2)
#define LIMIT (-1)
/* statuses */
#define ST_OK 0
#define ST_PENETRATES 1
#define ST_LONG 2 /* more than max_steps steps: the caller closes it another way */

enum { SPHERE = 0, CAPSULE = 1, BOX = 2, CYLINDER = 3 };

typedef struct {
    int n, J, F, S, NF, kind;
    const double *dh, *base, *C, *q0, *tip, *reach, *size;
    const int64_t *fing, *caps;
    const uint8_t *drv, *driven;
    const int *fo;         /* (F,) first frame of each finger */
    const int *capf;       /* (S,) the finger of each capsule */
    const int *cstart;     /* (J + 1,) the nonzeros of each coupling row */
    const int *cidx;       /* their columns */
    const double *cval;    /* their values */
    const int *rstart, *ridx; /* (S + 1,) the nonzero entries of each capsule's reach, joints */
    const double *rval;       /* their values (m) */
    const double *ca, *sa; /* (J,) cos, sin of each row's alpha */
    const uint8_t *has_tip;
    double r, tol, step;
} Model;

typedef struct {
    double *q, *T, *A, *Bp; /* (J,), (NF, 12), (S, 3), (S, 3) */
    double *D, *lb, *v, *xh, *xm, *ref, *d, *dq; /* (S,) x2, (n,) x5, (J,) */
    uint8_t *moving, *active, *fneed;            /* (n,), (S,), (F,) */
    long evaluated;
} Work;

static inline double dot3(const double *u, const double *v) {
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
}
static inline double clip(double x, double lo, double hi) {
    return x < lo ? lo : (x > hi ? hi : x);
}

/* ---- forward kinematics and capsules --------------------------------------------------- */
/* The capsules' end points A, Bp (S, 3) at posture x, of the capsules with need[s] (all if
 * need is NULL): the fingers that carry one are placed (forward_kinematics' product). */
static void capsules(const Model *M, Work *W, const double *x, const uint8_t *need) {
    for (int j = 0; j < M->J; j++) {
        double acc = 0.0;
        for (int k = M->cstart[j]; k < M->cstart[j + 1]; k++) acc += M->cval[k] * x[M->cidx[k]];
        W->q[j] = acc + M->q0[j];
    }
    for (int f = 0; f < M->F; f++) W->fneed[f] = need == NULL;
    if (need != NULL)
        for (int s = 0; s < M->S; s++)
            if (need[s]) W->fneed[M->capf[s]] = 1;
    for (int f = 0; f < M->F; f++) {
        if (!W->fneed[f]) continue;
        int first = (int)M->fing[3 * f], m = (int)M->fing[3 * f + 1];
        int modified = (int)M->fing[3 * f + 2];
        double *T = W->T + 12 * M->fo[f];
        const double *b = M->base + 16 * f;
        for (int i = 0; i < 12; i++) T[i] = b[i]; /* rows 0..2 of T_P0 */
        for (int i = 0; i < m; i++) {
            int jj = first + i;
            const double *row = M->dh + 4 * jj;
            double a = row[1], d = row[3], th = row[2] + W->q[jj];
            double ct = cos(th), st = sin(th), ca = M->ca[jj], sa = M->sa[jj];
            double A[12];
            if (!modified) { /* Rot_z(th) Trans_z(d) Trans_x(a) Rot_x(alpha) */
                A[0] = ct, A[1] = -st * ca, A[2] = st * sa, A[3] = a * ct;
                A[4] = st, A[5] = ct * ca, A[6] = -ct * sa, A[7] = a * st;
                A[8] = 0.0, A[9] = sa, A[10] = ca, A[11] = d;
            } else { /* Rot_x(alpha) Trans_x(a) Rot_z(th) Trans_z(d) */
                A[0] = ct, A[1] = -st, A[2] = 0.0, A[3] = a;
                A[4] = st * ca, A[5] = ct * ca, A[6] = -sa, A[7] = -sa * d;
                A[8] = st * sa, A[9] = ct * sa, A[10] = ca, A[11] = ca * d;
            }
            const double *P = T + 12 * i;
            double *N = T + 12 * (i + 1);
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 4; c++) {
                    double s = P[4 * r] * A[c] + P[4 * r + 1] * A[4 + c] + P[4 * r + 2] * A[8 + c];
                    N[4 * r + c] = c == 3 ? s + P[4 * r + 3] : s;
                }
        }
    }
    for (int s = 0; s < M->S; s++) {
        if (need != NULL && !need[s]) continue;
        const double *Ts = W->T + 12 * M->caps[2 * s], *Te = W->T + 12 * M->caps[2 * s + 1];
        double *a = W->A + 3 * s, *e = W->Bp + 3 * s;
        for (int r = 0; r < 3; r++) {
            a[r] = Ts[4 * r + 3];
            e[r] = Te[4 * r + 3];
        }
        if (M->has_tip[s]) {
            const double *t = M->tip + 3 * s;
            for (int r = 0; r < 3; r++)
                e[r] = e[r] + (Te[4 * r] * t[0] + Te[4 * r + 1] * t[1] + Te[4 * r + 2] * t[2]);
        }
    }
}

/* ---- closed-form distances (synergrasp.objects.distance) ------------------------------- */
static void closest_segments(const double *a1, const double *b1, const double *a2,
                             const double *b2, double *q1, double *q2) {
    double d1[3], d2[3], r0[3];
    for (int i = 0; i < 3; i++) d1[i] = b1[i] - a1[i], d2[i] = b2[i] - a2[i], r0[i] = a1[i] - a2[i];
    double A = dot3(d1, d1), E = dot3(d2, d2), F = dot3(d2, r0), C = dot3(d1, r0);
    double B = dot3(d1, d2), den = A * E - B * B;
    double s = den <= 1e-14 * A * E ? 0.0 : clip((B * F - C * E) / den, 0.0, 1.0);
    double t = (B * s + F) / E;
    if (t < 0) s = clip(-C / A, 0.0, 1.0);
    else if (t > 1) s = clip((B - C) / A, 0.0, 1.0);
    t = clip(t, 0.0, 1.0);
    for (int i = 0; i < 3; i++) q1[i] = a1[i] + s * d1[i], q2[i] = a2[i] + t * d2[i];
}

/* Capsule a b, radius r, against the capsule of radius r2 around O's z from -H to H; *t2 the
 * parameter (0..1) of the nearest point on that axis, *far whether the distance between the
 * two axes exceeds r2. */
static double capsule_gap(const double *a, const double *b, double r, const double *X,
                          double r2, double H, double *t2, int *far) {
    double ax[3], a2[3], b2[3], q1[3], q2[3], w[3], d2[3];
    for (int i = 0; i < 3; i++) {
        ax[i] = X[4 * i + 2] * H;
        a2[i] = X[4 * i + 3] - ax[i], b2[i] = X[4 * i + 3] + ax[i];
    }
    closest_segments(a, b, a2, b2, q1, q2);
    for (int i = 0; i < 3; i++) w[i] = q2[i] - q1[i], d2[i] = b2[i] - a2[i];
    double dist = sqrt(dot3(w, w)), E = dot3(d2, d2);
    if (t2 != NULL) {
        double v[3] = {q2[0] - a2[0], q2[1] - a2[1], q2[2] - a2[2]};
        *t2 = E > 0 ? dot3(v, d2) / E : 0.0;
        *far = dist > r2;
    }
    return dist - r - r2;
}

static void in_frame(const double *X, const double *p, double *o) { /* R^T (p - pos) */
    double w[3] = {p[0] - X[3], p[1] - X[7], p[2] - X[11]};
    for (int j = 0; j < 3; j++) o[j] = X[j] * w[0] + X[4 + j] * w[1] + X[8 + j] * w[2];
}

static void to_P(const double *X, const double *p, double *o) { /* R p + pos */
    for (int i = 0; i < 3; i++)
        o[i] = (X[4 * i] * p[0] + X[4 * i + 1] * p[1] + X[4 * i + 2] * p[2]) + X[4 * i + 3];
}

/* _finish: the distance of the two closest points in P, -r where the axis is inside. */
static double finish(const double *X, const double *p, const double *q, double r, int deep) {
    double pp[3], qp[3], w[3];
    to_P(X, p, pp);
    to_P(X, q, qp);
    for (int i = 0; i < 3; i++) w[i] = qp[i] - pp[i];
    return deep ? -r : sqrt(dot3(w, w)) - r - 0.0;
}

static double box_sq(const double *pa, const double *u, double t, const double *h) {
    double f = 0.0;
    for (int i = 0; i < 3; i++) {
        double p = pa[i] + t * u[i], e = p - clip(p, -h[i], h[i]);
        f += e * e;
    }
    return f;
}

static double box_gap(const double *a, const double *b, double r, const double *X,
                      const double *h, double cutoff) {
    double pa[3], pb[3], u[3], T[8], cand[15];
    in_frame(X, a, pa);
    in_frame(X, b, pb);
    double sep = -INFINITY; /* the segment's separation from the box along O's axes */
    for (int i = 0; i < 3; i++) {
        double lo = pa[i] < pb[i] ? pa[i] : pb[i], hi = pa[i] < pb[i] ? pb[i] : pa[i];
        double si = lo - h[i] > -h[i] - hi ? lo - h[i] : -h[i] - hi;
        sep = si > sep ? si : sep;
    }
    if (sep - r > cutoff) return sep - r; /* a lower bound above the band */
    for (int i = 0; i < 3; i++) u[i] = pb[i] - pa[i];
    T[0] = 0.0, T[7] = 1.0;
    for (int i = 0; i < 3; i++) {
        double e0 = (-h[i] - pa[i]) / u[i], e1 = (h[i] - pa[i]) / u[i];
        T[1 + i] = isfinite(e0) ? clip(e0, 0.0, 1.0) : 0.0;
        T[4 + i] = isfinite(e1) ? clip(e1, 0.0, 1.0) : 0.0;
    }
    for (int i = 1; i < 8; i++) /* insertion sort of the 8 break points */
        for (int k = i; k > 0 && T[k] < T[k - 1]; k--) {
            double tmp = T[k];
            T[k] = T[k - 1], T[k - 1] = tmp;
        }
    for (int k = 0; k < 8; k++) cand[k] = T[k];
    for (int k = 0; k < 7; k++) { /* each piece's stationary point, clipped to the piece */
        double lo = T[k], hi = T[k + 1], mid = 0.5 * (lo + hi), uu = 0.0, lin = 0.0;
        for (int i = 0; i < 3; i++) {
            double pm = pa[i] + mid * u[i];
            if (fabs(pm) > h[i]) {
                uu += u[i] * u[i];
                lin += u[i] * (pa[i] - clip(pm, -h[i], h[i]));
            }
        }
        double ts = uu > 0 ? -lin / uu : mid;
        cand[8 + k] = clip(isfinite(ts) ? ts : mid, lo, hi);
    }
    int best = 0;
    double fb = box_sq(pa, u, cand[0], h);
    for (int k = 1; k < 15; k++) {
        double f = box_sq(pa, u, cand[k], h);
        if (f < fb) fb = f, best = k;
    }
    double p[3], q[3];
    for (int i = 0; i < 3; i++) p[i] = pa[i] + cand[best] * u[i], q[i] = clip(p[i], -h[i], h[i]);
    return finish(X, p, q, r, fb <= DEEP2);
}

static void cyl_point(const double *p, double R, double H, double *o) {
    double rho = sqrt(p[0] * p[0] + p[1] * p[1]), sc = rho > R ? R / rho : 1.0;
    o[0] = p[0] * sc, o[1] = p[1] * sc, o[2] = clip(p[2], -H, H);
}

static double cyl_sq(const double *pa, const double *u, double t, double R, double H) {
    double p[3], c[3], f = 0.0;
    for (int i = 0; i < 3; i++) p[i] = pa[i] + t * u[i];
    cyl_point(p, R, H, c);
    for (int i = 0; i < 3; i++) f += (p[i] - c[i]) * (p[i] - c[i]);
    return f;
}

static double cylinder_gap(const double *a, const double *b, double r, const double *X,
                           double R, double H, double cutoff) {
    double t2;
    int far;
    double bound = capsule_gap(a, b, r, X, R, H, &t2, &far); /* the capsule around the axis */
    if (bound > cutoff) return bound; /* contains the cylinder: a lower bound */
    /* the capsule's nearest point on its cylindrical part, the link's axis outside: that point
     * is on the cylinder too, and the distances are the same (to rounding) */
    if (t2 > 1e-9 && t2 < 1 - 1e-9) {
        if (far) return bound;
        /* else the link's axis passes within R of an inner point of the cylinder's axis, at
         * right angles to it: that point of the link's axis is in the solid (deep) */
        return -r;
    }
    double pa[3], pb[3], u[3], p[3], c[3];
    in_frame(X, a, pa);
    in_frame(X, b, pb);
    for (int i = 0; i < 3; i++) u[i] = pb[i] - pa[i];
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < BISECTIONS; it++) { /* the convex distance's derivative's sign */
        double m = 0.5 * (lo + hi), w[3];
        for (int i = 0; i < 3; i++) p[i] = pa[i] + m * u[i];
        cyl_point(p, R, H, c);
        for (int i = 0; i < 3; i++) w[i] = p[i] - c[i];
        if (dot3(w, u) > 0) hi = m;
        else lo = m;
    }
    double cand[3] = {0.0, 0.5 * (lo + hi), 1.0}, fb = cyl_sq(pa, u, cand[0], R, H);
    int best = 0;
    for (int k = 1; k < 3; k++) {
        double f = cyl_sq(pa, u, cand[k], R, H);
        if (f < fb) fb = f, best = k;
    }
    for (int i = 0; i < 3; i++) p[i] = pa[i] + cand[best] * u[i];
    cyl_point(p, R, H, c);
    return finish(X, p, c, r, fb <= DEEP2);
}

static double gap(const Model *M, const double *a, const double *b, const double *X) {
    const double *s = M->size;
    switch (M->kind) {
    case SPHERE: {
        double u[3], ca[3], w[3];
        for (int i = 0; i < 3; i++) u[i] = b[i] - a[i], ca[i] = X[4 * i + 3] - a[i];
        double t = clip(dot3(ca, u) / dot3(u, u), 0.0, 1.0);
        for (int i = 0; i < 3; i++) w[i] = X[4 * i + 3] - (a[i] + t * u[i]);
        return sqrt(dot3(w, w)) - M->r - s[0];
    }
    case CAPSULE: return capsule_gap(a, b, M->r, X, s[0], s[1], NULL, NULL);
    case BOX: return box_gap(a, b, M->r, X, s, M->tol);
    default: return cylinder_gap(a, b, M->r, X, s[0], s[1], M->tol);
    }
}

/* The distances D (S,) at posture x against the object at pose X: every link's, or with
 * `active` the active links' alone and their class (the stepping's test of their nearest):
 * ABOVE (all > tol), BAND, BELOW (one < -tol: the others are then not computed). */
enum { ABOVE, BAND, BELOW };
static int distances(const Model *M, Work *W, const double *x, const double *X, double *D,
                     const uint8_t *active) {
    capsules(M, W, x, active);
    W->evaluated++;
    double g = INFINITY;
    for (int s = 0; s < M->S; s++) {
        if (active != NULL && !active[s]) continue;
        D[s] = gap(M, W->A + 3 * s, W->Bp + 3 * s, X);
        if (active != NULL && D[s] < -M->tol) return BELOW;
        if (D[s] < g) g = D[s];
    }
    return g <= M->tol ? BAND : ABOVE;
}

/* The motion bound proves every active link outside the band at posture xn. */
static int cleared(const Model *M, Work *W, const double *xn) {
    for (int j = 0; j < M->J; j++) {
        double acc = 0.0;
        for (int k = M->cstart[j]; k < M->cstart[j + 1]; k++)
            acc += M->cval[k] * (xn[M->cidx[k]] - W->ref[M->cidx[k]]);
        W->dq[j] = fabs(acc);
    }
    for (int s = 0; s < M->S; s++) {
        if (!W->active[s]) continue;
        double mv = 0.0;
        for (int k = M->rstart[s]; k < M->rstart[s + 1]; k++) mv += W->dq[M->ridx[k]] * M->rval[k];
        if (!(W->lb[s] - (mv * (1.0 + 1e-9) + 1e-12) > M->tol)) return 0;
    }
    return 1;
}

/* ---- one candidate's closing ----------------------------------------------------------- */
typedef struct {
    double *x, *x_open;
    int64_t *stopped, *touch, *sign, *count, *status;
} Out;

/* The stepping's stop_touching: the links of D in the band not touched before touch now, in
 * link order, each stopping the moving coordinates that drive it.  With `active` only the
 * active links are read: every other untouched link is still where it was when it became
 * inactive, outside the band (closing_compiled documents why). */
static void touch_links(const Model *M, Work *W, const double *D, Out *o, int64_t *events,
                        const uint8_t *active) {
    int n = M->n, any = 0;
    for (int s = 0; s < M->S; s++) {
        if ((active != NULL && !active[s]) || !(D[s] <= M->tol) || o->touch[s] >= 0) continue;
        o->touch[s] = *events;
        any = 1;
        for (int j = 0; j < n; j++)
            if (M->drv[(size_t)n * s + j] && W->moving[j]) o->stopped[j] = s, W->moving[j] = 0;
    }
    *events += any;
}

static void close_one(const Model *M, Work *W, const double *X, const double *centre,
                      const double *x0, const double *d0, const double *lo, const double *hi,
                      int sign_in, int skip, long max_steps, Out *o) {
    int n = M->n, S = M->S;
    double *x = o->x, *d = W->d, *D = W->D;
    long base_eval = W->evaluated;
    memmove(x, x0, sizeof(double) * n); /* x0 may be x itself */
    for (int j = 0; j < n; j++) o->stopped[j] = NONE;
    for (int s = 0; s < S; s++) o->touch[s] = -1;
    int sg = sign_in;
    long extra = 1; /* the final posture's distances (computed by the caller) */
    if (sg == 0) {  /* the sign whose driven capsules' midpoints are nearer the centre */
        double tot[2] = {0.0, 0.0};
        for (int k = 0; k < 2; k++) {
            double hs = k == 0 ? M->step : -M->step;
            for (int j = 0; j < n; j++) W->xh[j] = x[j] + hs * d0[j];
            capsules(M, W, W->xh, NULL);
            for (int s = 0; s < S; s++) {
                if (!M->driven[s]) continue;
                double w[3];
                for (int i = 0; i < 3; i++)
                    w[i] = (W->A[3 * s + i] + W->Bp[3 * s + i]) / 2 - centre[i];
                tot[k] += sqrt(dot3(w, w));
            }
        }
        sg = tot[0] <= tot[1] ? 1 : -1;
        extra += 2;
    }
    *o->sign = sg;
    for (int j = 0; j < n; j++) d[j] = sg * d0[j], W->moving[j] = d[j] != 0;
    distances(M, W, x, X, D, NULL);
    long steps = 0; /* the opening's and the segments' steps together, at most max_steps */
    for (;;) { /* open a penetrating pre-shape */
        int clear = 1;
        for (int s = 0; s < S; s++)
            if (M->driven[s] && !(D[s] > M->tol)) clear = 0;
        if (clear) break;
        if (++steps > max_steps) { /* bounds far apart for the step: the caller opens it */
            *o->status = ST_LONG;
            return;
        }
        int out = 0;
        for (int j = 0; j < n; j++) {
            double xn = x[j] - M->step * d[j];
            if (xn < lo[j] - LIMIT_TOL || xn > hi[j] + LIMIT_TOL) out = 1;
        }
        if (out) {
            *o->status = ST_PENETRATES;
            *o->count = extra + (W->evaluated - base_eval);
            return;
        }
        for (int j = 0; j < n; j++) x[j] = x[j] - M->step * d[j];
        distances(M, W, x, X, D, NULL);
    }
    memcpy(o->x_open, x, sizeof(double) * n);
    int64_t events = 0;
    touch_links(M, W, D, o, &events, NULL);
    memcpy(W->ref, x, sizeof(double) * n);
    memcpy(W->lb, D, sizeof(double) * S);
    int changed = 1; /* moving changed since the active links were found */
    for (;;) {
        int any = 0;
        for (int j = 0; j < n; j++) any |= W->moving[j];
        if (!any) break;
        if (++steps > max_steps) {
            *o->status = ST_LONG;
            return;
        }
        double room = INFINITY;
        for (int j = 0; j < n; j++) {
            double v = W->moving[j] ? d[j] : 0.0, rj = INFINITY;
            W->v[j] = v;
            if (v > 0) rj = (hi[j] - x[j]) / fabs(v);
            else if (v < 0) rj = (x[j] - lo[j]) / fabs(v);
            if (rj < room) room = rj;
        }
        double h = room < M->step ? room : M->step;
        if (changed) { /* the links a moving coordinate drives */
            for (int s = 0; s < S; s++) {
                int act = 0;
                for (int j = 0; j < n && !act; j++) act = M->drv[(size_t)n * s + j] && W->moving[j];
                W->active[s] = (uint8_t)act;
            }
            changed = 0;
        }
        for (int j = 0; j < n; j++) W->xh[j] = x[j] + h * W->v[j];
        if (skip && cleared(M, W, W->xh)) { /* no active link can be in the band */
            memcpy(x, W->xh, sizeof(double) * n);
        } else {
            int cls = distances(M, W, W->xh, X, D, W->active);
            if (cls == BELOW) { /* passed through the band: bisect back into it */
                double a = 0.0, b = h;
                int found = 0;
                for (int it = 0; it < BISECTIONS && !found; it++) {
                    double m = 0.5 * (a + b);
                    for (int j = 0; j < n; j++) W->xm[j] = x[j] + m * W->v[j];
                    int cm = distances(M, W, W->xm, X, D, W->active);
                    if (cm == ABOVE) a = m;
                    else if (cm == BELOW) b = m;
                    else h = m, found = 1;
                }
                if (!found) { /* the lower end: its distances again (the same posture) */
                    h = b;
                    for (int j = 0; j < n; j++) W->xm[j] = x[j] + h * W->v[j];
                    distances(M, W, W->xm, X, D, NULL);
                }
                for (int j = 0; j < n; j++) x[j] = x[j] + h * W->v[j];
            } else {
                memcpy(x, W->xh, sizeof(double) * n);
            }
            if (cls != ABOVE) touch_links(M, W, D, o, &events, W->active), changed = 1;
            memcpy(W->ref, x, sizeof(double) * n);
            memcpy(W->lb, D, sizeof(double) * S);
        }
        for (int j = 0; j < n; j++) {
            double v = W->v[j];
            if (W->moving[j] && ((v > 0 && x[j] >= hi[j] - LIMIT_TOL) ||
                                 (v < 0 && x[j] <= lo[j] + LIMIT_TOL)))
                o->stopped[j] = LIMIT, W->moving[j] = 0, changed = 1;
        }
    }
    *o->status = ST_OK;
    *o->count = extra + (W->evaluated - base_eval);
}

/* ---- the binding ------------------------------------------------------------------------ */
/* Get buffer `name` of `close_batch` into v: C-contiguous (writable where written), items of
 * `isz` bytes of one of the formats `fmts`, exactly `count` of them; else a ValueError. */
static int get_buf(PyObject *o, Py_buffer *v, int writable, Py_ssize_t isz, const char *fmts,
                   Py_ssize_t count, const char *name) {
    if (PyObject_GetBuffer(o, v, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        v->obj = NULL;
        return 0;
    }
    if (writable && v->readonly) {
        PyErr_Format(PyExc_ValueError, "close_batch: %s expected a writable buffer, got a "
                     "read-only one", name);
        PyBuffer_Release(v);
        v->obj = NULL;
        return 0;
    }
    const char *f = v->format ? v->format : "B";
    if (*f == '=' || *f == '<' || *f == '@') f++;
    if (v->itemsize != isz || f[0] == 0 || f[1] != 0 || strchr(fmts, f[0]) == NULL ||
        v->len != isz * count) {
        PyErr_Format(PyExc_ValueError,
                     "close_batch: %s expected %zd items of %zd bytes (format %s), got %zd "
                     "bytes of format %s",
                     name, count, isz, fmts, v->len, v->format ? v->format : "B");
        PyBuffer_Release(v);
        v->obj = NULL;
        return 0;
    }
    return 1;
}

#define NB 24
/* Candidates between two checks for a signal (Ctrl-C), in the main thread only (the only one
 * that runs Python's signal handlers; another thread would wait for the GIL for nothing). */
#define SIGNAL_EVERY 32
static unsigned long main_thread; /* threading.main_thread().ident, set at import */
static const char *NAMES[NB] = {"dh",      "fingers", "base",    "coupling", "offset", "caps",
                                "tip",     "drv",     "driven",  "reach",    "size",   "poses",
                                "centres", "X0",      "d",       "lo",       "hi",     "x",
                                "x_open",  "stopped", "touch",   "sign",     "counts", "status"};

/* the 12 scalars after the arrays, and the ranges of the integers among them (F <= J) */
static const char *SCALARS[12] = {"B",      "n",   "J",    "F",    "S",    "kind",
                                  "radius", "tol", "step", "sign", "skip", "max_steps"};
static const long long LOW[12] = {0, 1, 1, 1, 1, SPHERE, 0, 0, 0, -1, 0, 1};
static const long long HIGH[12] = {1 << 24, 4096, 4096, 4096, 4096, CYLINDER, 0, 0, 0, 1, 1, LONG_MAX};

static PyObject *py_close_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != NB + 12) {
        PyErr_SetString(PyExc_TypeError,
                        "close_batch: expected 36 arguments (24 arrays, then B, n, J, F, S, "
                        "kind, radius, tol, step, sign, skip, max_steps)");
        return NULL;
    }
    long long iv[12];
    double fv[12];
    for (int i = 0; i < 12; i++) { /* each converted and checked before the next */
        PyObject *a = args[NB + i];
        if (i >= 6 && i <= 8) {
            if (!PyFloat_Check(a) && !PyLong_Check(a)) {
                PyErr_Format(PyExc_TypeError, "close_batch: %s expected a float, got %s",
                             SCALARS[i], Py_TYPE(a)->tp_name);
                return NULL;
            }
            fv[i] = PyFloat_AsDouble(a);
            if (PyErr_Occurred()) return NULL;
            if (!(fv[i] > 0 && isfinite(fv[i]))) {
                PyErr_Format(PyExc_ValueError,
                             "close_batch: %s expected a finite number > 0, got %R", SCALARS[i], a);
                return NULL;
            }
            continue;
        }
        if (!PyLong_Check(a)) {
            PyErr_Format(PyExc_TypeError, "close_batch: %s expected an int, got %s", SCALARS[i],
                         Py_TYPE(a)->tp_name);
            return NULL;
        }
        iv[i] = PyLong_AsLongLong(a);
        if (PyErr_Occurred()) return NULL;
        long long lo = LOW[i], hi = i == 3 ? iv[2] : HIGH[i]; /* F <= J */
        if (iv[i] < lo || iv[i] > hi) {
            PyErr_Format(PyExc_ValueError, "close_batch: %s expected an int in [%lld, %lld], got "
                         "%lld", SCALARS[i], lo, hi, iv[i]);
            return NULL;
        }
    }
    Py_ssize_t B = (Py_ssize_t)iv[0], n = (Py_ssize_t)iv[1], J = (Py_ssize_t)iv[2];
    Py_ssize_t F = (Py_ssize_t)iv[3], S = (Py_ssize_t)iv[4];
    long kind = (long)iv[5], sign = (long)iv[9], skip = (long)iv[10], max_steps = (long)iv[11];
    double radius = fv[6], tol = fv[7], step = fv[8];
    const Py_ssize_t d8 = sizeof(double), i8 = sizeof(int64_t);
    const char *DF = "d", *IF = "lq", *BF = "B?";
    Py_ssize_t isz[NB] = {d8, i8, d8, d8, d8, i8, d8, 1,  1,  d8, d8, d8,
                          d8, d8, d8, d8, d8, d8, d8, i8, i8, i8, i8, i8};
    const char *fmt[NB] = {DF, IF, DF, DF, DF, IF, DF, BF, BF, DF, DF, DF,
                           DF, DF, DF, DF, DF, DF, DF, IF, IF, IF, IF, IF};
    Py_ssize_t cnt[NB] = {J * 4, F * 3, F * 16, J * n, J,     S * 2, S * 3, S * n,
                          S,     S * J, 3,      B * 16, B * 3, B * n, n,     B * n,
                          B * n, B * n, B * n,  B * n, B * S, B,     B,     B};
    Py_buffer v[NB];
    for (int i = 0; i < NB; i++) v[i].obj = NULL;
    int ok = 1;
    for (int i = 0; i < NB && ok; i++)
        ok = get_buf(args[i], &v[i], i >= 17, isz[i], fmt[i], cnt[i], NAMES[i]);
    /* the indices are read from copies, checked once: an output aliasing fingers or caps, or
     * another thread writing them while the GIL is released, cannot move a read out of bounds */
    int64_t *fing = ok ? malloc(sizeof(int64_t) * (size_t)(3 * F + 2 * S)) : NULL;
    int64_t *caps = fing != NULL ? fing + 3 * F : NULL;
    if (ok && fing == NULL) {
        PyErr_NoMemory();
        ok = 0;
    }
    if (ok) {
        memcpy(fing, v[1].buf, sizeof(int64_t) * (size_t)(3 * F));
        memcpy(caps, v[5].buf, sizeof(int64_t) * (size_t)(2 * S));
    }
    int *ibuf = NULL;
    double *dbuf = NULL;
    uint8_t *bbuf = NULL;
    Py_ssize_t NF = 0;
    for (Py_ssize_t f = 0; ok && f < F; f++) {
        int64_t first = fing[3 * f], m = fing[3 * f + 1], conv = fing[3 * f + 2];
        if (first < 0 || m < 1 || m > J || first > J - m || (conv != 0 && conv != 1)) {
            PyErr_Format(PyExc_ValueError,
                         "close_batch: finger %zd: joints %lld..+%lld or convention %lld out "
                         "of range",
                         f, (long long)first, (long long)m, (long long)conv);
            ok = 0;
        }
        if (!ok) break;
        NF += m + 1;
        if (ok && NF - (f + 1) > J) { /* the fingers hold at most J joints together */
            PyErr_SetString(PyExc_ValueError, "close_batch: the fingers have more than J joints");
            ok = 0;
        }
    }
    if (ok) {
        ibuf = malloc(sizeof(int) * (size_t)(F + S + J + 1 + J * n + S + 1 + S * J));
        dbuf = calloc((size_t)(J * n + S * J + 3 * J + 12 * NF + 8 * S + 5 * n + J),
                      sizeof(double));
        bbuf = calloc((size_t)(2 * S + n + F), 1);
        if (!ibuf || !dbuf || !bbuf) {
            PyErr_NoMemory();
            ok = 0;
        }
    }
    int *fo = ibuf, *capf = ibuf + F;
    if (ok) { /* each finger's first frame; each capsule's two frames within one finger's */
        int nf = 0;
        for (Py_ssize_t f = 0; f < F; f++) fo[f] = nf, nf += (int)fing[3 * f + 1] + 1;
        for (Py_ssize_t s = 0; ok && s < S; s++) {
            int64_t a = caps[2 * s], e = caps[2 * s + 1];
            int fa = -1;
            for (Py_ssize_t f = 0; f < F; f++)
                if (a >= fo[f] && a <= fo[f] + fing[3 * f + 1]) fa = (int)f;
            if (fa < 0 || e < fo[fa] || e > fo[fa] + fing[3 * fa + 1]) {
                PyErr_Format(PyExc_ValueError,
                             "close_batch: capsule %zd: frames %lld, %lld not of one finger",
                             s, (long long)a, (long long)e);
                ok = 0;
            }
            capf[s] = fa;
        }
    }
    if (ok) {
        Model M;
        Work W;
        const double *C = v[3].buf, *dh = v[0].buf, *tip = v[6].buf;
        int *cstart = capf + S, *cidx = cstart + J + 1;
        int *rstart = cidx + J * n, *ridx = rstart + S + 1;
        double *cval = dbuf, *rval = cval + J * n, *ca = rval + S * J, *sa = ca + J, *wk = sa + J;
        const double *reach = v[9].buf;
        int nr = 0;
        for (Py_ssize_t s = 0; s < S; s++) {
            rstart[s] = nr;
            for (Py_ssize_t j = 0; j < J; j++)
                if (reach[s * J + j] != 0.0) ridx[nr] = (int)j, rval[nr] = reach[s * J + j], nr++;
        }
        rstart[S] = nr;
        uint8_t *has_tip = bbuf;
        int nz = 0;
        for (Py_ssize_t j = 0; j < J; j++) {
            cstart[j] = nz;
            for (Py_ssize_t k = 0; k < n; k++)
                if (C[j * n + k] != 0.0) cidx[nz] = (int)k, cval[nz] = C[j * n + k], nz++;
            ca[j] = cos(dh[4 * j]), sa[j] = sin(dh[4 * j]);
        }
        cstart[J] = nz;
        for (Py_ssize_t s = 0; s < S; s++)
            has_tip[s] = tip[3 * s] != 0.0 || tip[3 * s + 1] != 0.0 || tip[3 * s + 2] != 0.0;
        M = (Model){(int)n, (int)J, (int)F, (int)S, (int)NF, (int)kind, dh, v[2].buf, C,
                    v[4].buf, tip, v[9].buf, v[10].buf, fing, caps, v[7].buf, v[8].buf, fo,
                    capf, cstart, cidx, cval, rstart, ridx, rval, ca, sa, has_tip, radius,
                    tol, step};
        W.q = wk, wk += J;
        W.T = wk, wk += 12 * NF;
        W.A = wk, wk += 3 * S;
        W.Bp = wk, wk += 3 * S;
        W.D = wk, wk += S;
        W.lb = wk, wk += S;
        W.v = wk, wk += n;
        W.xh = wk, wk += n;
        W.xm = wk, wk += n;
        W.ref = wk, wk += n;
        W.d = wk, wk += n;
        W.dq = wk, wk += J;
        W.moving = bbuf + S, W.active = bbuf + S + n, W.fneed = bbuf + 2 * S + n;
        W.evaluated = 0;
        const double *poses = v[11].buf, *centres = v[12].buf, *X0 = v[13].buf;
        const double *d0 = v[14].buf, *lo = v[15].buf, *hi = v[16].buf;
        int in_main = PyThread_get_thread_ident() == main_thread;
        Py_BEGIN_ALLOW_THREADS;
        for (Py_ssize_t b = 0; b < B; b++) {
            if (in_main && b > 0 && b % SIGNAL_EVERY == 0) { /* Ctrl-C between candidates */
                Py_BLOCK_THREADS;
                int stop = PyErr_CheckSignals() < 0;
                Py_UNBLOCK_THREADS;
                if (stop) {
                    ok = 0;
                    break;
                }
            }
            Out o = {(double *)v[17].buf + b * n, (double *)v[18].buf + b * n,
                     (int64_t *)v[19].buf + b * n, (int64_t *)v[20].buf + b * S,
                     (int64_t *)v[21].buf + b,     (int64_t *)v[22].buf + b,
                     (int64_t *)v[23].buf + b};
            memset(o.x_open, 0, sizeof(double) * (size_t)n);
            close_one(&M, &W, poses + 16 * b, centres + 3 * b, X0 + b * n, d0, lo + b * n,
                      hi + b * n, (int)sign, (int)skip, max_steps, &o);
        }
        Py_END_ALLOW_THREADS;
    }
    free(fing);
    free(ibuf);
    free(dbuf);
    free(bbuf);
    for (int i = 0; i < NB; i++)
        if (v[i].obj != NULL) PyBuffer_Release(&v[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"close_batch", (PyCFunction)(void (*)(void))py_close_batch, METH_FASTCALL,
     "Close a DH hand's capsules on a primitive object for B candidates, one after another "
     "(see synergrasp.objects.closing_compiled)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_closing",
    "The closing of a DH hand's capsules on a primitive object (C99); see "
    "synergrasp.objects.closing_compiled.",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__closing(void) {
    PyObject *th = PyImport_ImportModule("threading"), *mt = NULL, *id = NULL;
    if (th != NULL) mt = PyObject_CallMethod(th, "main_thread", NULL);
    if (mt != NULL) id = PyObject_GetAttrString(mt, "ident");
    if (id != NULL) main_thread = PyLong_AsUnsignedLong(id);
    Py_XDECREF(id);
    Py_XDECREF(mt);
    Py_XDECREF(th);
    if (PyErr_Occurred()) return NULL;
    return sg_stamped(PyModule_Create(&module));
}
