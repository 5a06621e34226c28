/*
 * Compiled couple of the momentum-exchange devices on the base (private; optional C extension).
 *
 * smm_dynamics.sim.plants._native_couple: the arithmetic of DeviceModel.couple
 * (smm_dynamics/sim/plants/devices.py, the pure-Python reference), operation for operation, on
 * float64 buffers read through the buffer protocol (no NumPy headers). All vectors in base axes:
 *
 *   h     = sum_i I_cg,i gamma_dot_i g_i + h_w,i s_i(gamma_i)
 *   dh/dt = sum_i I_cg,i gamma_ddot_i g_i + I_ws,i Omega_dot_i s_i + h_w,i gamma_dot_i t_i
 *   couple = -(dh/dt + omega x h)      [N m]
 *
 * with s_i = a_i cos(gamma_i) + b_i sin(gamma_i), t_i = b_i cos(gamma_i) - a_i sin(gamma_i)
 * (a_i, b_i the spin and torque axes at zero gimbal angle), h_w,i = I_ws,i Omega_i for a
 * variable-speed cluster and the fixed rotor momentum otherwise.
 *
 *   couple(consts, x, v, gdd, odw, w, xd, variable_speed) -> None
 *
 *   consts (n, 12): per device [g (3), a (3), b (3), I_cg, I_ws, h_fixed]
 *   x (nx,): [gamma (n), gamma_dot (n), Omega (n) if variable_speed]  [rad, rad/s, rad/s]
 *   v (>= 6,): the velocity; omega = v[3:6] [rad/s] (base rate, base axes)
 *   gdd (n,): gimbal accelerations [rad/s^2]; odw (n,): wheel accelerations [rad/s^2] (read
 *       only if variable_speed)
 *   w (6,), written: w[3:6] += couple (the caller passes a copy of the external wrench)
 *   xd (nx,), written: [gamma_dot, gdd, odw if variable_speed]
 *
 * Shapes, formats and contiguity are checked on every call (ValueError naming the argument), so
 * no index leaves its buffer. Arithmetic is plain IEEE double in the reference's order (built
 * with -ffp-contract=off: no fused multiply-add), cos and sin from the C library that Python's
 * math module calls, so the result equals the reference bit for bit
 * (tests/test_engine.py::test_native_couple_equals_reference).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#define NBUF 7

typedef struct {
    Py_buffer b[NBUF];
    int held;
} Bufs;

static void release(Bufs *s)
{
    for (int k = 0; k < s->held; k++)
        PyBuffer_Release(&s->b[k]);
    s->held = 0;
}

/* Export obj as a C-contiguous float64 buffer of ndim dimensions (writable if asked). */
static int get(Bufs *s, PyObject *obj, const char *name, int ndim, int writable)
{
    Py_buffer *b = &s->b[s->held];
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, b, flags) < 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "_native_couple: %s must be a C-contiguous%s float64 array, got %.80s",
                     name, writable ? " writable" : "", Py_TYPE(obj)->tp_name);
        return -1;
    }
    s->held++;
    if (b->itemsize != 8 || b->format == NULL || b->format[0] != 'd' || b->format[1] != '\0' || b->ndim != ndim) {
        PyErr_Format(PyExc_ValueError, "_native_couple: %s must be a %d-D float64 array, got %d-D of format '%s'",
                     name, ndim, b->ndim, b->format ? b->format : "?");
        return -1;
    }
    return 0;
}

static Py_ssize_t length(const Py_buffer *b) { return b->ndim ? b->shape[0] : 1; }

static PyObject *couple(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *names[NBUF] = {"consts", "x", "v", "gdd", "odw", "w", "xd"};
    static const int dims[NBUF] = {2, 1, 1, 1, 1, 1, 1};
    if (nargs != NBUF + 1)
        return PyErr_Format(PyExc_TypeError, "_native_couple.couple takes %d arguments (%zd given)", NBUF + 1, nargs);
    int vs = PyObject_IsTrue(args[NBUF]);
    if (vs < 0)
        return NULL;
    Bufs s = {.held = 0};
    for (int k = 0; k < NBUF; k++)
        if (get(&s, args[k], names[k], dims[k], k >= 5) < 0)
            return release(&s), NULL;
    const Py_ssize_t n = s.b[0].shape[0], nx = vs ? 3 * n : 2 * n;
    if (s.b[0].shape[1] != 12 || length(&s.b[1]) != nx || length(&s.b[2]) < 6 || length(&s.b[3]) != n ||
        (vs && length(&s.b[4]) != n) || length(&s.b[5]) != 6 || length(&s.b[6]) != nx) {
        PyErr_Format(PyExc_ValueError,
                     "_native_couple: shapes consts (%zd, %zd), x (%zd,), v (%zd,), gdd (%zd,), odw (%zd,), w (%zd,), "
                     "xd (%zd,) do not fit n = %zd devices (%s speed)",
                     n, s.b[0].shape[1], length(&s.b[1]), length(&s.b[2]), length(&s.b[3]), length(&s.b[4]),
                     length(&s.b[5]), length(&s.b[6]), n, vs ? "variable" : "constant");
        return release(&s), NULL;
    }
    const double *C = s.b[0].buf, *x = s.b[1].buf, *v = s.b[2].buf, *gl = s.b[3].buf, *ol = s.b[4].buf;
    double *w = s.b[5].buf, *xd = s.b[6].buf;
    const double w0 = v[3], w1 = v[4], w2 = v[5];
    double h0 = 0.0, h1 = 0.0, h2 = 0.0, d0 = 0.0, d1 = 0.0, d2 = 0.0;
    for (Py_ssize_t i = 0; i < n; i++) {
        const double *g = C + 12 * i, *a = g + 3, *b = g + 6;
        const double icg = g[9], iws = g[10], hfix = g[11];
        const double c = cos(x[i]), sn = sin(x[i]);
        const double hw = vs ? iws * x[2 * n + i] : hfix;
        const double s0 = a[0] * c + b[0] * sn, s1 = a[1] * c + b[1] * sn, s2 = a[2] * c + b[2] * sn;
        const double t0 = b[0] * c - a[0] * sn, t1 = b[1] * c - a[1] * sn, t2 = b[2] * c - a[2] * sn;
        const double kg = icg * x[n + i], kd = icg * gl[i], hg = hw * x[n + i];
        const double hs = vs ? iws * ol[i] : 0.0;
        h0 += g[0] * kg + s0 * hw;
        h1 += g[1] * kg + s1 * hw;
        h2 += g[2] * kg + s2 * hw;
        d0 += g[0] * kd + s0 * hs + t0 * hg;
        d1 += g[1] * kd + s1 * hs + t1 * hg;
        d2 += g[2] * kd + s2 * hs + t2 * hg;
    }
    const double c0 = -(d0 + w1 * h2 - w2 * h1), c1 = -(d1 + w2 * h0 - w0 * h2), c2 = -(d2 + w0 * h1 - w1 * h0);
    w[3] += c0;
    w[4] += c1;
    w[5] += c2;
    for (Py_ssize_t i = 0; i < n; i++) {
        xd[i] = x[n + i];
        xd[n + i] = gl[i];
        if (vs)
            xd[2 * n + i] = ol[i];
    }
    release(&s);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"couple", (PyCFunction)(void (*)(void))couple, METH_FASTCALL,
     "couple(consts, x, v, gdd, odw, w, xd, variable_speed): w[3:6] += the devices' couple, xd = x_dot."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_native_couple",
                                    "Compiled couple of the momentum-exchange devices (private).", -1, methods};

PyMODINIT_FUNC PyInit__native_couple(void) { return PyModule_Create(&module); }
