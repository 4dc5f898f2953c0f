/* The build stamp of a compiled module: the SHA-256 of the sources it was built from, so that a
 * test can tell a binary left over from an earlier build (the extensions are optional: a C
 * file that fails to compile leaves the previous in-place binary in a developer's tree without
 * a word) from one built from the tree's sources.  setup.py defines SG_SOURCE_SHA (hex) and
 * SG_SOURCES (the hashed files, ';'-separated, relative to the project root); a module built
 * some other way reports "" for both. */
#ifndef SG_STAMP_H
#define SG_STAMP_H
#include <Python.h>
#ifndef SG_SOURCE_SHA
#define SG_SOURCE_SHA ""
#endif
#ifndef SG_SOURCES
#define SG_SOURCES ""
#endif
/* mod with SOURCE_SHA and SOURCES added (a module's PyInit returns sg_stamped(mod)); NULL,
 * mod released, if mod is NULL or adding fails. */
static inline PyObject *sg_stamped(PyObject *mod) {
    if (mod != NULL && (PyModule_AddStringConstant(mod, "SOURCE_SHA", SG_SOURCE_SHA) < 0 ||
                        PyModule_AddStringConstant(mod, "SOURCES", SG_SOURCES) < 0)) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
#endif
