/*
 * Compiled per-stage and per-sample algebra of the momentum-exchange devices (private; optional C extension).
 *
 * smm_dynamics.sim.plants._native_devices: the arithmetic of two pure-Python references, operation
 * for operation, on float64 buffers read through the buffer protocol (no NumPy headers). All
 * vectors in base axes; s_i = a_i cos(gamma_i) + b_i sin(gamma_i), t_i = b_i cos(gamma_i) -
 * a_i sin(gamma_i) (a_i, b_i the spin and torque axes at zero gimbal angle).
 *
 * couple(consts, x, v, gdd, odw, w, xd, variable_speed) -> None: DeviceModel.couple
 * (smm_dynamics/sim/plants/devices.py), the couple of the devices on the base,
 *
 *   h     = sum_i I_cg,i gamma_dot_i g_i + h_w,i s_i
 *   dh/dt = sum_i I_cg,i gamma_ddot_i g_i + I_ws,i Omega_dot_i s_i + h_w,i gamma_dot_i t_i
 *   couple = -(dh/dt + omega x h)      [N m]
 *
 *   with h_w,i = I_ws,i Omega_i at variable speed, the fixed rotor momentum otherwise;
 *   consts (n, 12): per device [g (3), a (3), b (3), I_cg, I_ws, h_fixed];
 *   x (nx,): [gamma (n), gamma_dot (n), Omega (n) if variable_speed] [rad, rad/s, rad/s];
 *   v (>= 6,): the velocity, omega = v[3:6] [rad/s]; gdd (n,): gimbal accelerations [rad/s^2];
 *   odw (n,): wheel accelerations [rad/s^2] (read only at variable speed);
 *   w (6,), written: w[3:6] += couple (the caller passes a copy of the external wrench);
 *   xd (nx,), written: [gamma_dot, gdd, odw if variable_speed].
 *
 * control_matrices(consts, x, v, Ct, Dt, tau_gy) -> None: VSCMGCluster._control_matrices
 * (smm_dynamics/cmg/vscmg.py), Antonello et al. 2019 Eqs. 51-53,
 *
 *   C_i = t_i (I_ws Omega_i + I_cst s_i . w) + s_i I_cst t_i . w + I_cg w x g_i,  D_i = I_ws s_i,
 *   tau_gy = w x sum_i I_ws Omega_i s_i,   I_cst = I_cs - I_ct,
 *
 *   consts (n, 12): per gimbal [g (3), a (3), b (3), I_ws, I_cst, I_cg];
 *   x (3 n,): [gamma, gamma_dot, Omega]; v (>= 6,): omega = v[3:6];
 *   Ct, Dt (n, 3), written: C^T and D^T (row i = column i of C, D); tau_gy (3,), written.
 *
 * Shapes, formats and contiguity are checked on every call (ValueError naming the argument, before
 * anything is written), so no index leaves its buffer. Arithmetic is plain IEEE double in the
 * references' order (built with -ffp-contract=off: no fused multiply-add), cos and sin from the C
 * library that Python's math module calls, so the results equal the references bit for bit
 * (tests/test_engine.py::test_native_couple_equals_reference,
 * tests/test_antonello.py::test_native_control_matrices_equal_reference).
 */
#include "../../_native_buffers.h"
#include <math.h>

#define NBUF 7

/* Export obj as the next buffer of s: a C-contiguous float64 array of ndim dimensions (writable if asked). */
static int get(Bufs *s, PyObject *obj, const char *name, int ndim, int writable)
{
    return export_f64(s, obj, "_native_devices", name, ndim, writable);
}

static Py_ssize_t length(const Py_buffer *b) { return b->ndim ? b->shape[0] : 1; }

static PyObject *couple(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *names[NBUF] = {"consts", "x", "v", "gdd", "odw", "w", "xd"};
    static const int dims[NBUF] = {2, 1, 1, 1, 1, 1, 1};
    if (nargs != NBUF + 1)
        return PyErr_Format(PyExc_TypeError, "_native_devices.couple takes %d arguments (%zd given)", NBUF + 1, nargs);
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
                     "_native_devices: shapes consts (%zd, %zd), x (%zd,), v (%zd,), gdd (%zd,), odw (%zd,), w (%zd,), "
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

static PyObject *control_matrices(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char *names[6] = {"consts", "x", "v", "Ct", "Dt", "tau_gy"};
    static const int dims[6] = {2, 1, 1, 2, 2, 1};
    if (nargs != 6)
        return PyErr_Format(PyExc_TypeError, "_native_devices.control_matrices takes 6 arguments (%zd given)", nargs);
    Bufs s = {.held = 0};
    for (int k = 0; k < 6; k++)
        if (get(&s, args[k], names[k], dims[k], k >= 3) < 0)
            return release(&s), NULL;
    const Py_ssize_t n = s.b[0].shape[0];
    if (s.b[0].shape[1] != 12 || length(&s.b[1]) != 3 * n || length(&s.b[2]) < 6 || s.b[3].shape[0] != n ||
        s.b[3].shape[1] != 3 || s.b[4].shape[0] != n || s.b[4].shape[1] != 3 || length(&s.b[5]) != 3) {
        PyErr_Format(PyExc_ValueError,
                     "_native_devices: shapes consts (%zd, %zd), x (%zd,), v (%zd,), Ct (%zd, %zd), Dt (%zd, %zd), "
                     "tau_gy (%zd,) do not fit n = %zd gimbals",
                     n, s.b[0].shape[1], length(&s.b[1]), length(&s.b[2]), s.b[3].shape[0], s.b[3].shape[1],
                     s.b[4].shape[0], s.b[4].shape[1], length(&s.b[5]), n);
        return release(&s), NULL;
    }
    const double *K = s.b[0].buf, *x = s.b[1].buf, *v = s.b[2].buf;
    double *Ct = s.b[3].buf, *Dt = s.b[4].buf, *tg = s.b[5].buf;
    const double w0 = v[3], w1 = v[4], w2 = v[5];
    double h0 = 0.0, h1 = 0.0, h2 = 0.0;
    for (Py_ssize_t i = 0; i < n; i++) {
        const double *G = K + 12 * i, *A = G + 3, *B = G + 6;
        const double iws = G[9], icst = G[10], icg = G[11];
        const double co = cos(x[i]), si = sin(x[i]);
        const double s0 = A[0] * co + B[0] * si, s1 = A[1] * co + B[1] * si, s2 = A[2] * co + B[2] * si;
        const double t0 = B[0] * co - A[0] * si, t1 = B[1] * co - A[1] * si, t2 = B[2] * co - A[2] * si;
        const double hw = iws * x[2 * n + i];
        const double ka = hw + icst * (w0 * s0 + w1 * s1 + w2 * s2);
        const double kb = icst * (w0 * t0 + w1 * t1 + w2 * t2);
        Ct[3 * i] = t0 * ka + s0 * kb + icg * (w1 * G[2] - w2 * G[1]);
        Ct[3 * i + 1] = t1 * ka + s1 * kb + icg * (w2 * G[0] - w0 * G[2]);
        Ct[3 * i + 2] = t2 * ka + s2 * kb + icg * (w0 * G[1] - w1 * G[0]);
        Dt[3 * i] = s0 * iws;
        Dt[3 * i + 1] = s1 * iws;
        Dt[3 * i + 2] = s2 * iws;
        h0 = h0 + s0 * hw;
        h1 = h1 + s1 * hw;
        h2 = h2 + s2 * hw;
    }
    tg[0] = w1 * h2 - w2 * h1;
    tg[1] = w2 * h0 - w0 * h2;
    tg[2] = w0 * h1 - w1 * h0;
    release(&s);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"control_matrices", (PyCFunction)(void (*)(void))control_matrices, METH_FASTCALL,
     "control_matrices(consts, x, v, Ct, Dt, tau_gy): C^T, D^T and tau_gy of Antonello et al. 2019 Eqs. 51-53."},
    {"couple", (PyCFunction)(void (*)(void))couple, METH_FASTCALL,
     "couple(consts, x, v, gdd, odw, w, xd, variable_speed): w[3:6] += the devices' couple, xd = x_dot."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_native_devices",
                                    "Compiled algebra of the momentum-exchange devices (private).", -1, methods};

PyMODINIT_FUNC PyInit__native_devices(void) { return PyModule_Create(&module); }
