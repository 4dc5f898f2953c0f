/* The buffer arguments of the compiled bindings (_ipm.c: solve_batch, solve_rows, solve_single;
 * _certify.c: gfo_certificates): each must be C-contiguous (and writable where written) and hold
 * exactly the bytes its shape needs, else the call fails with a ValueError naming the function
 * and the argument.  Included after Python.h, not linked: the two extensions are separate
 * modules. */
#ifndef SG_BUFFERS_H
#define SG_BUFFERS_H

/* Get buffer `name` of binding `fn` into v; 0 (an exception set, v->obj NULL) on failure. */
static int get_buf(const char *fn, PyObject *o, Py_buffer *v, int writable, Py_ssize_t nbytes,
                   const char *name) {
    if (PyObject_GetBuffer(o, v, writable ? (PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE)
                                          : PyBUF_C_CONTIGUOUS) < 0)
        return 0;
    if (v->len != nbytes) {
        PyErr_Format(PyExc_ValueError, "%s: %s has %zd bytes, expected %zd", fn, name, v->len,
                     nbytes);
        PyBuffer_Release(v);
        v->obj = NULL;
        return 0;
    }
    return 1;
}

#endif
