/*
 * Buffer-protocol helpers shared by the optional C extensions (included by each .c file; not a
 * module of its own): a set of exported argument buffers released together, and the export of one
 * argument as a C-contiguous float64 array of a given number of dimensions. Only the Python C API:
 * no build dependency on the NumPy headers.
 */
#ifndef SMM_NATIVE_BUFFERS_H
#define SMM_NATIVE_BUFFERS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

/* The most buffers one call of any extension exports. */
#define SMM_MAX_BUFFERS 8

/* The buffers exported by one call, in order; release() gives back the `held` first ones. */
typedef struct {
    Py_buffer b[SMM_MAX_BUFFERS];
    int held;
} Bufs;

static void release(Bufs *s)
{
    for (int k = 0; k < s->held; k++)
        PyBuffer_Release(&s->b[k]);
    s->held = 0;
}

/*
 * Export obj as the next buffer of s: C-contiguous float64 of ndim dimensions, writable if asked.
 * On failure: -1 with a ValueError "<module>: <name> must be ..." (the buffer, if exported, is held
 * by s, so release(s) gives it back); 0 otherwise.
 */
static int export_f64(Bufs *s, PyObject *obj, const char *module, const char *name, int ndim, int writable)
{
    if (s->held >= SMM_MAX_BUFFERS) {
        PyErr_Format(PyExc_ValueError, "%s: more than %d array arguments", module, SMM_MAX_BUFFERS);
        return -1;
    }
    Py_buffer *b = &s->b[s->held];
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, b, flags) < 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "%s: %s must be a C-contiguous%s float64 array, got %.80s", module, name,
                     writable ? " writable" : "", Py_TYPE(obj)->tp_name);
        return -1;
    }
    s->held++;
    if (b->itemsize != 8 || b->format == NULL || b->format[0] != 'd' || b->format[1] != '\0' || b->ndim != ndim) {
        PyErr_Format(PyExc_ValueError, "%s: %s must be a %d-D float64 array, got %d-D of format '%s'", module,
                     name, ndim, b->ndim, b->format ? b->format : "?");
        return -1;
    }
    return 0;
}

#endif
