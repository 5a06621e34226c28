/*
 * Compiled post-Pinocchio algebra of the momentum-constrained Jacobians (private; optional C extension).
 *
 * smm_dynamics.jacobians._native_gjm: the same formulas as the NumPy reference path of
 * smm_dynamics/jacobians/_core.py (generalized_from, attitude_controlled_from), on the arrays
 * Pinocchio returns, written into a caller-supplied output array. Python C API only: arrays are
 * read through the buffer protocol (float64, C-contiguous, shapes checked), so no NumPy headers.
 *
 *   gjm(A, J, meta, out[, i]) -> bool       one configuration; False: declined (see below)
 *   gjm_stack(A, J, meta, out) -> int       a stack (leading N axis); first declined index, or -1
 *   attitude(A, J, meta, out[, i]) -> bool  J_rest - L of one configuration (always True)
 *   attitude_stack(A, J, meta, out) -> int  the same on a stack (always -1)
 *
 * With the index i, out is a stack (N, m, k) and the result goes to out[i] (the batch loop writes
 * each configuration straight into its row, from Pinocchio's fresh arrays, with no copy or view).
 *
 * Titus 1998, Eqs. 115, 120-121 (GJM) and Eq. 141 (attitude-controlled Jacobian):
 *   W  = A_ww^-1 A_wm           (angular-momentum rows of the centroidal map, world axes)
 *   L  = (S A_v,rest) / m_T     (the linear-momentum row S picks for each linear task row)
 *   J* = (J_m - (J_w - L_w) W) - L_m,     J_att = J_rest - L.
 *
 * meta (float64, 3 + 2 m): [m_T, planar, arow, rows (m), lin (m)] (smm_dynamics/jacobians/_frames.py,
 * kernel_plan / selected_plan): output row r reads row rows[r] of J and subtracts row lin[r] of A
 * divided by m_T (lin[r] = -1: an angular task row, nothing subtracted); the locked inertia A_ww is
 * rows arow..arow+2, columns 3..5 (planar: row arow, column 2; base columns vx, vy, phi).
 *
 * Declined configuration: the 3x3 inverse is the adjugate over the determinant, accepted only if
 * det^2 > 1e-28 prod_i |r_i|^2 (rows r_i of A_ww) and that product is below 1e300, the fast-path
 * test of smm_dynamics/jacobians/_inverse.py (inverse_one); planar: 1e-90 < |a| < 1e90. A
 * configuration that fails it (or holds NaN) is declined, and the caller runs the NumPy path,
 * which scales the inverse or raises SingularConfiguration naming the configuration: no check lost.
 *
 * Every index in meta is checked against the shapes once per call (ValueError on a bad plan), so a
 * wrong plan cannot read or write out of bounds. Arithmetic is plain IEEE double in the order of the
 * numbered formulas (built with -ffp-contract=off where the compiler takes it: no fused multiply-add),
 * so a single call and the same configuration in a stack agree bit for bit.
 */
#include "../_native_buffers.h"
#include <math.h>
#include <string.h>

/* A plan checked against the shapes: m output rows, n columns of A and J, nb eliminated base columns. */
typedef struct {
    double mT;
    int planar;
    Py_ssize_t arow, m, n, nb, rA, rJ;
    const double *rows, *lin;
} Plan;

static const char *const NAMES[4] = {"A", "J", "meta", "out"};

/* Export argument k (A, J, meta, out: exported in this order) as a C-contiguous float64 buffer of ndim
 * dimensions (out: writable). */
static int get(PyObject *o, Bufs *s, int k, int ndim)
{
    return export_f64(s, o, "_native_gjm", NAMES[k], ndim, k == 3);
}

/* True if x is an integer in [lo, hi). */
static int index_ok(double x, Py_ssize_t lo, Py_ssize_t hi)
{
    return x >= (double)lo && x < (double)hi && x == (double)(Py_ssize_t)x;
}

/*
 * Check meta against the shapes of A (rA, n), J (rJ, n) and out (mo, no) after `la` leading axes of A
 * and J and `lo` of out (0 or 1); `att`: attitude output (no = n - nl) instead of the GJM (no = n - nb).
 * Fills p; ValueError naming the mismatch otherwise.
 */
static int plan(const Bufs *s, int la, int lo, int att, Plan *p)
{
    const Py_buffer *A = &s->b[0], *J = &s->b[1], *M = &s->b[2], *O = &s->b[3];
    const double *meta = (const double *)M->buf;
    Py_ssize_t L = M->shape[0];
    if (L < 3 || (L - 3) % 2 != 0)
        return PyErr_Format(PyExc_ValueError, "_native_gjm: meta has length %zd, expected 3 + 2 m", L), -1;
    if (la && (J->shape[0] != A->shape[0] || O->shape[0] != A->shape[0]))
        return PyErr_Format(PyExc_ValueError, "_native_gjm: stacks of %zd (A), %zd (J), %zd (out) configurations",
                            A->shape[0], J->shape[0], O->shape[0]), -1;
    p->mT = meta[0];
    p->planar = meta[1] != 0.0;
    p->m = (L - 3) / 2;
    p->rA = A->shape[la];
    p->rJ = J->shape[la];
    p->n = A->shape[la + 1];
    p->nb = p->planar ? 3 : 6;
    p->rows = meta + 3;
    p->lin = meta + 3 + p->m;
    Py_ssize_t nl = p->planar ? 2 : 3, no = p->n - (att ? nl : p->nb);
    if (!(p->mT > 0.0 && p->mT < HUGE_VAL))
        return PyErr_SetString(PyExc_ValueError, "_native_gjm: total mass meta[0] must be > 0 and finite"), -1;
    if (J->shape[la + 1] != p->n || p->n < p->nb || O->shape[lo] != p->m || O->shape[lo + 1] != no)
        return PyErr_Format(PyExc_ValueError, "_native_gjm: shapes A (%zd, %zd), J (%zd, %zd), out (%zd, %zd) "
                            "do not fit a plan of %zd rows (%s)", p->rA, p->n, p->rJ, J->shape[la + 1],
                            O->shape[lo], O->shape[lo + 1], p->m, p->planar ? "planar" : "spatial"), -1;
    if (!index_ok(meta[2], 0, p->rA - (p->planar ? 0 : 2)))
        return PyErr_Format(PyExc_ValueError, "_native_gjm: angular row meta[2] outside the %zd rows of A", p->rA), -1;
    p->arow = (Py_ssize_t)meta[2];
    for (Py_ssize_t r = 0; r < p->m; r++) {
        if (!index_ok(p->rows[r], 0, p->rJ) || !index_ok(p->lin[r], -1, p->rA))
            return PyErr_Format(PyExc_ValueError, "_native_gjm: task row %zd of meta (J row, A row) outside "
                                "J (%zd rows) or A (%zd rows)", r, p->rJ, p->rA), -1;
    }
    return 0;
}

/* Planar GJM of one configuration: rows P_x, P_y, L_z; 1x1 locked inertia A[arow, 2]. 0: declined. */
static int planar_one(const Plan *p, const double *A, const double *J, double *out)
{
    Py_ssize_t n = p->n, k = n - 3, m = p->m;
    const double *Aw = A + p->arow * n, mT = p->mT;
    double a = Aw[2];
    if (!(a != 0.0 && 1e-90 < fabs(a) && fabs(a) < 1e90)) /* the 1x1 case of _inverse.inverse_one */
        return 0;
    double inv = 1.0 / a;
    for (Py_ssize_t r = 0; r < m; r++) {
        const double *Jr = J + (Py_ssize_t)p->rows[r] * n;
        Py_ssize_t lr = (Py_ssize_t)p->lin[r];
        const double *Al = lr >= 0 ? A + lr * n : NULL;
        double c = Al ? Jr[2] - Al[2] / mT : Jr[2];
        double *o = out + r * k;
        for (Py_ssize_t j = 0; j < k; j++) {
            double y = Jr[3 + j] - c * (inv * Aw[3 + j]);
            o[j] = Al ? y - Al[3 + j] / mT : y;
        }
    }
    return 1;
}

/* GJM of one configuration into out (m, n - 6): adjugate inverse, W column by column. 0: declined. */
static int gjm_one(const Plan *p, const double *A, const double *J, double *out)
{
    if (p->planar)
        return planar_one(p, A, J, out);
    Py_ssize_t n = p->n, k = n - 6, m = p->m;
    const double *R0 = A + p->arow * n, *R1 = R0 + n, *R2 = R1 + n, mT = p->mT;
    double a = R0[3], b = R0[4], c = R0[5];
    double d = R1[3], e = R1[4], f = R1[5];
    double g = R2[3], h = R2[4], i = R2[5];
    double k0 = e * i - f * h, k1 = f * g - d * i, k2 = d * h - e * g;
    double det = a * k0 + b * k1 + c * k2;
    double norms = (a * a + b * b + c * c) * (d * d + e * e + f * f) * (g * g + h * h + i * i);
    if (!(det * det > 1e-28 * norms && norms < 1e300)) /* the test of _inverse.inverse_one */
        return 0;
    double i00 = k0 / det, i01 = (c * h - b * i) / det, i02 = (b * f - c * e) / det;
    double i10 = k1 / det, i11 = (a * i - c * g) / det, i12 = (c * d - a * f) / det;
    double i20 = k2 / det, i21 = (b * g - a * h) / det, i22 = (a * e - b * d) / det;
    for (Py_ssize_t r = 0; r < m; r++) { /* rows outer: the divisions of L_w once per row */
        const double *Jr = J + (Py_ssize_t)p->rows[r] * n;
        Py_ssize_t lr = (Py_ssize_t)p->lin[r];
        const double *Al = lr >= 0 ? A + lr * n : NULL;
        double c0, c1, c2;
        if (Al) {
            c0 = Jr[3] - Al[3] / mT;
            c1 = Jr[4] - Al[4] / mT;
            c2 = Jr[5] - Al[5] / mT;
        } else {
            c0 = Jr[3];
            c1 = Jr[4];
            c2 = Jr[5];
        }
        double *o = out + r * k;
        for (Py_ssize_t j = 0; j < k; j++) {
            double x0 = R0[6 + j], x1 = R1[6 + j], x2 = R2[6 + j];
            double w0 = i00 * x0 + i01 * x1 + i02 * x2; /* W = A_ww^-1 A_wm, column j */
            double w1 = i10 * x0 + i11 * x1 + i12 * x2;
            double w2 = i20 * x0 + i21 * x1 + i22 * x2;
            double y = Jr[6 + j] - (c0 * w0 + c1 * w1 + c2 * w2);
            o[j] = Al ? y - Al[6 + j] / mT : y;
        }
    }
    return 1;
}

/* J_rest - L of one configuration into out (m, n - nl). */
static void attitude_one(const Plan *p, const double *A, const double *J, double *out)
{
    Py_ssize_t n = p->n, nl = p->planar ? 2 : 3, k = n - nl, m = p->m;
    const double mT = p->mT;
    for (Py_ssize_t r = 0; r < m; r++) {
        const double *Jr = J + (Py_ssize_t)p->rows[r] * n + nl;
        Py_ssize_t lr = (Py_ssize_t)p->lin[r];
        double *o = out + r * k;
        if (lr >= 0) {
            const double *Al = A + lr * n + nl;
            for (Py_ssize_t j = 0; j < k; j++)
                o[j] = Jr[j] - Al[j] / mT;
        } else {
            memcpy(o, Jr, (size_t)k * sizeof(double));
        }
    }
}

/* Parse (A, J, meta, out), export the buffers with `la` leading axes of A and J, `lo` of out (0 or 1),
 * and check the plan. */
static int setup(PyObject *const *args, int la, int lo, int att, Bufs *s, Plan *p)
{
    s->held = 0;
    if (get(args[0], s, 0, 2 + la) < 0 || get(args[1], s, 1, 2 + la) < 0 || get(args[2], s, 2, 1) < 0 ||
        get(args[3], s, 3, 2 + lo) < 0 || plan(s, la, lo, att, p) < 0) {
        release(s);
        return -1;
    }
    return 0;
}

/* One configuration: (A, J, meta, out) into out (2-D), or (A, J, meta, out, i) into out[i] (3-D).
 * Sets *dst to the output block; -1 on error (buffers released). */
static int setup_one(PyObject *const *args, Py_ssize_t nargs, const char *fname, int att, Bufs *s, Plan *p,
                     double **dst)
{
    if (nargs != 4 && nargs != 5) {
        PyErr_Format(PyExc_TypeError, "%s(A, J, meta, out[, i]) takes 4 or 5 arguments, got %zd", fname, nargs);
        return -1;
    }
    Py_ssize_t i = 0;
    if (nargs == 5) {
        i = PyLong_AsSsize_t(args[4]);
        if (i == -1 && PyErr_Occurred())
            return -1;
    }
    if (setup(args, 0, nargs == 5, att, s, p) < 0)
        return -1;
    Py_ssize_t N = nargs == 5 ? s->b[3].shape[0] : 1;
    if (i < 0 || i >= N) {
        release(s);
        PyErr_Format(PyExc_ValueError, "_native_gjm: index %zd outside a stack of %zd", i, N);
        return -1;
    }
    *dst = (double *)s->b[3].buf + i * p->m * s->b[3].shape[nargs == 5 ? 2 : 1];
    return 0;
}

static PyObject *py_gjm(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    Bufs s;
    Plan p;
    double *out;
    if (setup_one(args, nargs, "gjm", 0, &s, &p, &out) < 0)
        return NULL;
    int ok = gjm_one(&p, s.b[0].buf, s.b[1].buf, out);
    release(&s);
    return PyBool_FromLong(ok);
}

static PyObject *py_attitude(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    Bufs s;
    Plan p;
    double *out;
    if (setup_one(args, nargs, "attitude", 1, &s, &p, &out) < 0)
        return NULL;
    attitude_one(&p, s.b[0].buf, s.b[1].buf, out);
    release(&s);
    Py_RETURN_TRUE;
}

/* The stack loop, without the GIL (the buffers are held until release). */
static PyObject *stack(PyObject *const *args, Py_ssize_t nargs, const char *fname, int att)
{
    Bufs s;
    Plan p;
    if (nargs != 4) {
        PyErr_Format(PyExc_TypeError, "%s(A, J, meta, out) takes 4 arguments, got %zd", fname, nargs);
        return NULL;
    }
    if (setup(args, 1, 1, att, &s, &p) < 0)
        return NULL;
    Py_ssize_t N = s.b[0].shape[0], bad = -1;
    Py_ssize_t sA = p.rA * p.n, sJ = p.rJ * p.n, sO = s.b[3].shape[1] * s.b[3].shape[2];
    const double *A = s.b[0].buf, *J = s.b[1].buf;
    double *out = s.b[3].buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t t = 0; t < N; t++) {
        if (att) {
            attitude_one(&p, A + t * sA, J + t * sJ, out + t * sO);
        } else if (!gjm_one(&p, A + t * sA, J + t * sJ, out + t * sO)) {
            bad = t;
            break;
        }
    }
    Py_END_ALLOW_THREADS
    release(&s);
    return PyLong_FromSsize_t(bad);
}

static PyObject *py_gjm_stack(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    return stack(args, nargs, "gjm_stack", 0);
}

static PyObject *py_attitude_stack(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    return stack(args, nargs, "attitude_stack", 1);
}

static PyMethodDef methods[] = {
    {"gjm", (PyCFunction)(void (*)(void))py_gjm, METH_FASTCALL,
     "gjm(A, J, meta, out[, i]) -> bool: GJM of one configuration into out (m, n - nb), or into out[i] of a\n"
     "stack (N, m, n - nb); False if declined."},
    {"gjm_stack", (PyCFunction)(void (*)(void))py_gjm_stack, METH_FASTCALL,
     "gjm_stack(A, J, meta, out) -> int: GJMs of a stack into out (N, m, n - nb); first declined index or -1."},
    {"attitude", (PyCFunction)(void (*)(void))py_attitude, METH_FASTCALL,
     "attitude(A, J, meta, out[, i]) -> True: J_rest - L of one configuration into out (m, n - nl), or into\n"
     "out[i] of a stack (N, m, n - nl)."},
    {"attitude_stack", (PyCFunction)(void (*)(void))py_attitude_stack, METH_FASTCALL,
     "attitude_stack(A, J, meta, out) -> -1: J_rest - L of a stack into out (N, m, n - nl)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_native_gjm",
    "Compiled post-Pinocchio algebra of the momentum-constrained Jacobians (private; see _native_gjm.c).",
    0, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__native_gjm(void)
{
    return PyModuleDef_Init(&module);
}
