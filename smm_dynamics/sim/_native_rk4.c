/*
 * Compiled vector arithmetic of the engine's RK4 step (private; optional C extension).
 *
 * smm_dynamics.sim._native_rk4: the element-wise NumPy expressions of smm_dynamics/sim/engine.py
 * (rk4_step, the reference), in NumPy's order of operations, on float64 buffers read through the
 * buffer protocol (no NumPy headers):
 *
 *   stage(y0, h, k, out) -> bool       out = y0 + h * k; True iff every entry of out is finite
 *   combine(y0, k1, k2, k3, k4, c, out) out = y0 + c * (k1 + 2 k2 + 2 k3 + k4), summed left to right
 *
 * (y0 + h k is the state of the next RK4 stage, whose finiteness the engine tests; c = dt / 6.)
 * All buffers are 1-D, C-contiguous float64 of one length (checked on every call, ValueError naming
 * the argument, before anything is written). Plain IEEE double arithmetic (built with
 * -ffp-contract=off: no fused multiply-add), so the results equal NumPy's bit for bit
 * (tests/test_engine.py::test_native_rk4_equals_numpy).
 */
#include "../_native_buffers.h"
#include <math.h>

/* Export obj as the next buffer of s: a 1-D C-contiguous float64 array of length n (n < 0: any). */
static int get(Bufs *s, PyObject *obj, const char *name, Py_ssize_t n, int writable)
{
    if (export_f64(s, obj, "_native_rk4", name, 1, writable) < 0)
        return -1;
    const Py_buffer *b = &s->b[s->held - 1];
    if (n >= 0 && b->shape[0] != n) {
        PyErr_Format(PyExc_ValueError, "_native_rk4: %s has length %zd, expected %zd", name, b->shape[0], n);
        return -1;
    }
    return 0;
}

static PyObject *stage(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 4)
        return PyErr_Format(PyExc_TypeError, "_native_rk4.stage takes 4 arguments (%zd given)", nargs);
    const double h = PyFloat_AsDouble(args[1]);
    if (h == -1.0 && PyErr_Occurred())
        return NULL;
    Bufs s = {.held = 0};
    if (get(&s, args[0], "y0", -1, 0) < 0)
        return release(&s), NULL;
    const Py_ssize_t n = s.b[0].shape[0];
    if (get(&s, args[2], "k", n, 0) < 0 || get(&s, args[3], "out", n, 1) < 0)
        return release(&s), NULL;
    const double *y0 = s.b[0].buf, *k = s.b[1].buf;
    double *out = s.b[2].buf;
    int finite = 1;
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = y0[i] + h * k[i];
        finite &= isfinite(out[i]) != 0;
    }
    release(&s);
    return PyBool_FromLong(finite);
}

static PyObject *combine(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *names[6] = {"y0", "k1", "k2", "k3", "k4", "out"};
    if (nargs != 7)
        return PyErr_Format(PyExc_TypeError, "_native_rk4.combine takes 7 arguments (%zd given)", nargs);
    const double c = PyFloat_AsDouble(args[5]);
    if (c == -1.0 && PyErr_Occurred())
        return NULL;
    Bufs s = {.held = 0};
    if (get(&s, args[0], names[0], -1, 0) < 0)
        return release(&s), NULL;
    const Py_ssize_t n = s.b[0].shape[0];
    for (int j = 1; j < 5; j++)
        if (get(&s, args[j], names[j], n, 0) < 0)
            return release(&s), NULL;
    if (get(&s, args[6], names[5], n, 1) < 0)
        return release(&s), NULL;
    const double *y0 = s.b[0].buf, *k1 = s.b[1].buf, *k2 = s.b[2].buf, *k3 = s.b[3].buf, *k4 = s.b[4].buf;
    double *out = s.b[5].buf;
    for (Py_ssize_t i = 0; i < n; i++) {
        double t = k1[i] + 2.0 * k2[i];
        t = t + 2.0 * k3[i];
        t = t + k4[i];
        out[i] = y0[i] + c * t;
    }
    release(&s);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"stage", (PyCFunction)(void (*)(void))stage, METH_FASTCALL,
     "stage(y0, h, k, out) -> bool: out = y0 + h k; True iff out is finite."},
    {"combine", (PyCFunction)(void (*)(void))combine, METH_FASTCALL,
     "combine(y0, k1, k2, k3, k4, c, out): out = y0 + c (k1 + 2 k2 + 2 k3 + k4)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_native_rk4",
                                    "Compiled vector arithmetic of the engine's RK4 step (private).", -1, methods};

PyMODINIT_FUNC PyInit__native_rk4(void) { return PyModule_Create(&module); }
