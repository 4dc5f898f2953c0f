/* The certificates of one interior-point solution of the single-solve fast path, in C99.
 *
 * synergrasp.forces.batch.single solves one force optimisation (34) as the cone program
 * min c^T x  s.t.  G x + s = h,  s in K  (K = R^l_+ x Q^q[0] x Q^q[1] x ...) and accepts the
 * iterate (x, z) only when its certificates decide it. Every quantity the certificates need is
 * read off the slack s = h - G x, the force f = f0 + E y, the dual iterate z and the dual
 * residual G^T z + c; numpy computes them with some 30 calls of about a microsecond each, this
 * function in one (see single.py, _certify_numpy, for the same computation in numpy, which the
 * tests hold this one to).
 *
 * Layout: G (m, nx), h (m,), c (nx,), x (nx,), z (m,), E (nf, ne), f0 (nf,) C-contiguous
 * doubles; q (nq,) int64; spec (10,) int64 = (l, n_free, k, tau_lo, tau_hi, csoc_lo, csoc_hi,
 * fmax_lo, fmax_hi, orth): the first n_free rows are frictionless cone rows, the next k rows
 * f_n - f_min, rows [tau_lo, tau_hi) the torque slacks (all in the orthant), cones
 * [csoc_lo, csoc_hi) the friction SOCs and [fmax_lo, fmax_hi) the f_max SOCs (indices among
 * the SOCs); orth != 0 asks for out[10]. Outputs: f (nf,) = f0 + E x[:ne], out (11,) doubles:
 *   0 cone violation   max(max friction-SOC residual ||s_1:|| - s_0, max over the
 *                      frictionless rows of -s), -inf when there is none
 *   1 normal margin    min over the f_min rows of s (+inf when k = 0)
 *   2 force excess     max f_max-SOC residual, -inf without f_max
 *   3 torque violation max over the torque rows of -s, -inf without limits
 *   4 h^T z            5 ||G^T z + c||        6 ||x||
 *   7 1.0 when z is in the (self-dual) cone K, else 0.0 (also 0.0 when any entry of s, z
 *     or x is not finite: such an iterate is never accepted)
 *   8 max |f_j|        9 ||f||
 *  10 max |(E^T E - I)_ij| when orth != 0 (how far E is from orthonormal columns), else 0
 * Every sum is accumulated in index order (as numpy's bincount does for the cone norms).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>

#include "_buffers.h"

#include "_certify_core.h"
#include "../../_stamp.h" /* sg_stamped: the build stamp */

/* gfo_certificates(G, h, c, x, z, E, f0, q, spec, s, f, out, m, nx, nf, ne) -> None. */
static PyObject *py_certificates(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    static const char fn[] = "gfo_certificates";
    if (nargs != 16) {
        PyErr_SetString(PyExc_TypeError,
                        "gfo_certificates: expected 16 arguments (G, h, c, x, z, E, f0, q, spec, "
                        "s, f, out, m, nx, nf, ne)");
        return NULL;
    }
    long m = PyLong_AsLong(args[12]), nx = PyLong_AsLong(args[13]);
    long nf = PyLong_AsLong(args[14]), ne = PyLong_AsLong(args[15]);
    if (PyErr_Occurred()) return NULL;
    if (m < 1 || nx < 1 || nf < 1 || ne < 0 || ne > nx || m > (1 << 20) || nx > (1 << 12) ||
        nf > (1 << 20)) {
        PyErr_SetString(PyExc_ValueError, "gfo_certificates: sizes out of range");
        return NULL;
    }
    Py_buffer v[12];
    for (int i = 0; i < 12; i++) v[i].obj = NULL;
    const Py_ssize_t d = sizeof(double);
    Py_ssize_t nq = 0;
    int ok = 1;
    ok = ok && get_buf(fn, args[0], &v[0], 0, d * m * nx, "G");
    ok = ok && get_buf(fn, args[1], &v[1], 0, d * m, "h");
    ok = ok && get_buf(fn, args[2], &v[2], 0, d * nx, "c");
    ok = ok && get_buf(fn, args[3], &v[3], 0, d * nx, "x");
    ok = ok && get_buf(fn, args[4], &v[4], 0, d * m, "z");
    ok = ok && get_buf(fn, args[5], &v[5], 0, d * nf * ne, "E");
    ok = ok && get_buf(fn, args[6], &v[6], 0, d * nf, "f0");
    if (ok) {
        ok = PyObject_GetBuffer(args[7], &v[7], PyBUF_C_CONTIGUOUS) == 0;
        nq = ok ? v[7].len / (Py_ssize_t)sizeof(int64_t) : 0;
    }
    ok = ok && get_buf(fn, args[8], &v[8], 0, 10 * (Py_ssize_t)sizeof(int64_t), "spec");
    ok = ok && get_buf(fn, args[9], &v[9], 1, d * m, "s");
    ok = ok && get_buf(fn, args[10], &v[10], 1, d * nf, "f");
    ok = ok && get_buf(fn, args[11], &v[11], 1, d * 11, "out");
    if (ok) {
        if (!certify_spec_ok((const int64_t *)v[8].buf, (const int64_t *)v[7].buf, (long)nq, m)) {
            PyErr_SetString(PyExc_ValueError,
                            "gfo_certificates: l + sum(q) != m, a cone < 1 or rows out of range");
            ok = 0;
        }
    }
    if (ok)
        certify((const double *)v[0].buf, (const double *)v[1].buf, (const double *)v[2].buf,
                (const double *)v[3].buf, (const double *)v[4].buf, (const double *)v[5].buf,
                (const double *)v[6].buf, (const int64_t *)v[7].buf, (const int64_t *)v[8].buf,
                m, nx, nf, ne, (long)nq, (double *)v[9].buf, (double *)v[10].buf,
                (double *)v[11].buf);
    for (int i = 0; i < 12; i++)
        if (v[i].obj != NULL) PyBuffer_Release(&v[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"gfo_certificates", (PyCFunction)(void (*)(void))py_certificates, METH_FASTCALL,
     "The certificate quantities of one fast-path solution (see "
     "synergrasp.forces.batch.single)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_certify",
    "Certificates of one interior-point solution (C99); see synergrasp.forces.batch.single.",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__certify(void) {
    return sg_stamped(PyModule_Create(&module));
}
