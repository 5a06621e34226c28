/*
 * Optional compiled fast path of the argument checks of smm_dynamics/_checks.py (private).
 *
 * Each function answers, in one call, the question the pure-Python fast path answers: "is this
 * argument exactly what the call accepts without conversion?". It returns True or False and never
 * raises for a bad argument: on False the caller runs the pure-Python checks (the reference),
 * which convert what they accept and raise the named SMMError with its message for what they
 * refuse. True is returned only for inputs the pure path accepts unchanged, so the two paths
 * accept the same inputs and raise the same errors (tests/test_native_checks.py).
 *
 * True requires: an object of type numpy.ndarray exactly (no subclass), whose dtype is the
 * canonical float64 dtype object (as the pure test `x.dtype is _F64`), exported through the
 * buffer protocol as C-contiguous with format "d" (native float64), of the stated ndim and
 * shape, every entry finite. For a configuration, also the unit base attitude: with n2 the
 * squared norm of the quaternion q[3:7] (free-flyer root) or of the cos/sin pair q[2:4] (planar
 * root), summed left to right as the Python code does, |n2 - 1| <= tol2. Built with
 * -ffp-contract=off (setup.py): no fused multiply-add, so n2 is the same double as in Python.
 *
 * Two helpers of the same single-call paths: finite_halves (momentum's result test and its
 * Momentum(h[:3], h[3:]) in one call) and buffer (the decisions of smm_dynamics._work.buffer, with
 * this thread's Work found in a one-entry cache of the thread's state dict).
 *
 * Only the Python C API and the buffer protocol: no build dependency on the NumPy headers.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <string.h>

#if PY_VERSION_HEX >= 0x030D0000
/* PyWeakref_GetObject is deprecated from 3.13: the same borrowed-reference reading through PyWeakref_GetRef */
static PyObject *
weak_target(PyObject *ref)
{
    PyObject *obj = NULL;
    if (PyWeakref_GetRef(ref, &obj) < 0) {
        PyErr_Clear();
    }
    if (obj == NULL) {
        return Py_None;
    }
    Py_DECREF(obj); /* still alive: the Work is held by the thread's works dict, the robot by the caller */
    return obj;
}
#else
#define weak_target PyWeakref_GetObject
#endif

static PyTypeObject *ndarray_type; /* numpy.ndarray */
static PyObject *float64_dtype;    /* numpy.dtype("float64") */
static PyObject *dtype_name;       /* interned "dtype" */

/* 1 if x is an ndarray (exact type) with the canonical float64 dtype, else 0 (no exception set). */
static int
is_f64_ndarray(PyObject *x)
{
    if (Py_TYPE(x) != ndarray_type) {
        return 0;
    }
    PyObject *dt = PyObject_GetAttr(x, dtype_name);
    if (dt == NULL) {
        PyErr_Clear();
        return 0;
    }
    int same = dt == float64_dtype;
    Py_DECREF(dt);
    return same;
}

/* 1 if every one of the n doubles at p is finite. */
static int
all_finite(const double *p, Py_ssize_t n)
{
    for (Py_ssize_t i = 0; i < n; i++) {
        if (!isfinite(p[i])) {
            return 0;
        }
    }
    return 1;
}

/*
 * 1 if x is a C-contiguous float64 ndarray of shape (n,), all finite, and (att_len > 0) the squared
 * norm of x[att_off:att_off + att_len] is within tol2 of 1; 0 otherwise (no exception set).
 */
static int
vector_ok(PyObject *x, Py_ssize_t n, Py_ssize_t att_off, Py_ssize_t att_len, double tol2)
{
    if (!is_f64_ndarray(x)) {
        return 0;
    }
    Py_buffer view;
    if (PyObject_GetBuffer(x, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        return 0;
    }
    const double *p = (const double *)view.buf;
    int ok = view.ndim == 1 && view.shape[0] == n && view.itemsize == 8 && view.format != NULL &&
             strcmp(view.format, "d") == 0 && att_off + att_len <= n && all_finite(p, n);
    if (ok && att_len > 0) {
        double n2 = p[att_off] * p[att_off];
        for (Py_ssize_t k = 1; k < att_len; k++) {
            n2 = n2 + p[att_off + k] * p[att_off + k];
        }
        ok = fabs(n2 - 1.0) <= tol2; /* false for NaN (cannot happen here) and for an overflow to inf */
    }
    PyBuffer_Release(&view);
    return ok;
}

/* Parse (q, nq, planar, tol2) at args[0:4]: -1 with an exception for wrong argument types. */
static int
q_args(PyObject *const *args, Py_ssize_t *nq, Py_ssize_t *off, Py_ssize_t *len, double *tol2)
{
    *nq = PyLong_AsSsize_t(args[1]);
    if (*nq == -1 && PyErr_Occurred()) {
        return -1;
    }
    int planar = PyObject_IsTrue(args[2]);
    if (planar < 0) {
        return -1;
    }
    *off = planar ? 2 : 3;
    *len = planar ? 2 : 4;
    *tol2 = PyFloat_AsDouble(args[3]);
    if (*tol2 == -1.0 && PyErr_Occurred()) {
        return -1;
    }
    return 0;
}

PyDoc_STRVAR(q_ok_doc,
             "q_ok(q, nq, planar, tol2, /) -> bool\n\n"
             "True if q is a C-contiguous float64 ndarray of shape (nq,), every entry finite, whose base attitude\n"
             "(quaternion q[3:7], or cos/sin pair q[2:4] if planar) has squared norm n2 with |n2 - 1| <= tol2.");

static PyObject *
q_ok(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Py_ssize_t nq, off, len;
    double tol2;
    if (nargs != 4) {
        PyErr_Format(PyExc_TypeError, "q_ok takes 4 arguments (%zd given)", nargs);
        return NULL;
    }
    if (q_args(args, &nq, &off, &len, &tol2) < 0) {
        return NULL;
    }
    return PyBool_FromLong(vector_ok(args[0], nq, off, len, tol2));
}

PyDoc_STRVAR(vec_ok_doc,
             "vec_ok(x, n, /) -> bool\n\n"
             "True if x is a C-contiguous float64 ndarray of shape (n,) with every entry finite.");

static PyObject *
vec_ok(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2) {
        PyErr_Format(PyExc_TypeError, "vec_ok takes 2 arguments (%zd given)", nargs);
        return NULL;
    }
    Py_ssize_t n = PyLong_AsSsize_t(args[1]);
    if (n == -1 && PyErr_Occurred()) {
        return NULL;
    }
    return PyBool_FromLong(vector_ok(args[0], n, 0, 0, 0.0));
}

PyDoc_STRVAR(state_ok_doc,
             "state_ok(q, nq, planar, tol2, n, *vectors) -> bool\n\n"
             "q_ok(q, nq, planar, tol2) and vec_ok(x, n) for every x of vectors, in one call.");

static PyObject *
state_ok(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Py_ssize_t nq, off, len;
    double tol2;
    if (nargs < 5) {
        PyErr_Format(PyExc_TypeError, "state_ok takes at least 5 arguments (%zd given)", nargs);
        return NULL;
    }
    if (q_args(args, &nq, &off, &len, &tol2) < 0) {
        return NULL;
    }
    Py_ssize_t n = PyLong_AsSsize_t(args[4]);
    if (n == -1 && PyErr_Occurred()) {
        return NULL;
    }
    if (!vector_ok(args[0], nq, off, len, tol2)) {
        Py_RETURN_FALSE;
    }
    for (Py_ssize_t i = 5; i < nargs; i++) {
        if (!vector_ok(args[i], n, 0, 0, 0.0)) {
            Py_RETURN_FALSE;
        }
    }
    Py_RETURN_TRUE;
}

PyDoc_STRVAR(finite_doc,
             "finite(*arrays) -> bool\n\n"
             "True if every argument exports a contiguous (C or Fortran order) float64 buffer of any shape with\n"
             "every entry finite; False otherwise (also for any other object: the caller then tests it exactly).");

static PyObject *
finite_all(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    for (Py_ssize_t i = 0; i < nargs; i++) {
        Py_buffer view;
        if (PyObject_GetBuffer(args[i], &view, PyBUF_ANY_CONTIGUOUS | PyBUF_FORMAT) != 0) {
            PyErr_Clear();
            Py_RETURN_FALSE;
        }
        int ok = view.itemsize == 8 && view.format != NULL && strcmp(view.format, "d") == 0 &&
                 all_finite((const double *)view.buf, view.len / 8);
        PyBuffer_Release(&view);
        if (!ok) {
            Py_RETURN_FALSE;
        }
    }
    Py_RETURN_TRUE;
}

PyDoc_STRVAR(finite_halves_doc,
             "finite_halves(h, cls, /) -> cls | None\n\n"
             "cls(h[:3], h[3:]) (views of h, as tuple.__new__(cls, ...) builds it; cls a subclass of tuple) if h\n"
             "exports a C-contiguous float64 buffer of shape (6,) with every entry finite; None otherwise.");

static PyObject *slice_lo; /* slice(None, 3) */
static PyObject *slice_hi; /* slice(3, None) */

static PyObject *
finite_halves(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2 || !PyType_Check(args[1]) || !PyType_IsSubtype((PyTypeObject *)args[1], &PyTuple_Type)) {
        PyErr_SetString(PyExc_TypeError, "finite_halves(h, cls): cls must be a subclass of tuple");
        return NULL;
    }
    Py_buffer view;
    if (PyObject_GetBuffer(args[0], &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    int ok = view.ndim == 1 && view.shape[0] == 6 && view.itemsize == 8 && view.format != NULL &&
             strcmp(view.format, "d") == 0 && all_finite((const double *)view.buf, 6);
    PyBuffer_Release(&view);
    if (!ok) {
        Py_RETURN_NONE;
    }
    PyTypeObject *cls = (PyTypeObject *)args[1];
    PyObject *lo = PyObject_GetItem(args[0], slice_lo);
    PyObject *hi = lo == NULL ? NULL : PyObject_GetItem(args[0], slice_hi);
    PyObject *out = hi == NULL ? NULL : cls->tp_alloc(cls, 2);
    if (out == NULL) {
        Py_XDECREF(lo);
        Py_XDECREF(hi);
        return NULL;
    }
#if PY_VERSION_HEX >= 0x030E0000
    ((PyTupleObject *)out)->ob_hash = -1; /* 3.14 caches a tuple's hash: mark it not computed, as tuple.__new__ does */
#endif
    PyTuple_SET_ITEM(out, 0, lo); /* steals the references */
    PyTuple_SET_ITEM(out, 1, hi);
    return out;
}

static PyObject *cache_key;      /* interned "smm_dynamics._native_checks.work" */
static PyObject *robot_ref_name; /* interned "robot_ref" */
static PyObject *data_name;      /* interned "data" */
static PyObject *known_name;     /* interned "known" */

/* The cached Work if it belongs to robot (new reference); NULL without exception otherwise. */
static PyObject *
cached_work(PyObject *tsd, PyObject *robot)
{
    PyObject *wref = PyDict_GetItemWithError(tsd, cache_key); /* borrowed */
    if (wref == NULL || !PyWeakref_CheckRef(wref)) {
        return NULL;
    }
    PyObject *w = weak_target(wref); /* borrowed; Py_None once the Work is gone */
    if (w == Py_None) {
        return NULL;
    }
    Py_INCREF(w);
    PyObject *rref = PyObject_GetAttr(w, robot_ref_name);
    int mine = rref != NULL && PyWeakref_CheckRef(rref) && weak_target(rref) == robot;
    Py_XDECREF(rref);
    if (!mine) {
        Py_DECREF(w);
        return NULL;
    }
    return w;
}

/* This thread's Work for robot (new reference): the cached one, else work(robot), then cached; NULL on error. */
static PyObject *
thread_work(PyObject *robot, PyObject *work)
{
    PyObject *tsd = PyThreadState_GetDict(); /* borrowed */
    if (tsd == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "buffer: no thread state dict");
        return NULL;
    }
    PyObject *w = cached_work(tsd, robot);
    if (w != NULL || PyErr_Occurred()) {
        return w;
    }
    w = PyObject_CallOneArg(work, robot);
    if (w == NULL) {
        return NULL;
    }
    PyObject *wref = PyWeakref_NewRef(w, NULL);
    if (wref == NULL || PyDict_SetItem(tsd, cache_key, wref) < 0) {
        Py_XDECREF(wref);
        Py_DECREF(w);
        return NULL;
    }
    Py_DECREF(wref);
    return w;
}

PyDoc_STRVAR(buffer_doc,
             "buffer(robot, data, work, check, /) -> pin.Data\n\n"
             "smm_dynamics._work.buffer(robot, data), with this thread's Work for robot (work(robot)) found in a\n"
             "one-entry cache in the thread's state dict: a weak reference to the last Work of this thread, so the\n"
             "buffer still goes with the robot (whose Work goes with it) and with the thread. data None gives the\n"
             "thread's buffer; data that is the thread's buffer or one already checked for robot in this thread\n"
             "(Work.known[id(data)] is data) is returned as it is; any other data goes to check(robot, data)\n"
             "(the Python buffer: the full layout check, DataMismatch if it belongs to another model).");

static PyObject *
buffer(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 4) {
        PyErr_Format(PyExc_TypeError, "buffer takes 4 arguments (%zd given)", nargs);
        return NULL;
    }
    PyObject *robot = args[0], *data = args[1];
    PyObject *w = thread_work(robot, args[2]);
    if (w == NULL) {
        return NULL;
    }
    PyObject *mine = PyObject_GetAttr(w, data_name);
    if (mine == NULL || data == Py_None || mine == data) {
        Py_DECREF(w);
        return mine;
    }
    Py_DECREF(mine);
    PyObject *known = PyObject_GetAttr(w, known_name);
    Py_DECREF(w);
    if (known == NULL) {
        return NULL;
    }
    PyObject *key = PyLong_FromVoidPtr(data); /* id(data) */
    PyObject *seen = key == NULL || !PyDict_Check(known) ? NULL : PyDict_GetItemWithError(known, key); /* borrowed */
    int ok = seen == data;
    Py_XDECREF(key);
    Py_DECREF(known);
    if (PyErr_Occurred()) {
        return NULL;
    }
    if (ok) {
        Py_INCREF(data);
        return data;
    }
    PyObject *pair[2] = {robot, data};
    return PyObject_Vectorcall(args[3], pair, 2, NULL);
}

static PyMethodDef methods[] = {
    {"buffer", (PyCFunction)(void (*)(void))buffer, METH_FASTCALL, buffer_doc},
    {"finite_halves", (PyCFunction)(void (*)(void))finite_halves, METH_FASTCALL, finite_halves_doc},
    {"q_ok", (PyCFunction)(void (*)(void))q_ok, METH_FASTCALL, q_ok_doc},
    {"vec_ok", (PyCFunction)(void (*)(void))vec_ok, METH_FASTCALL, vec_ok_doc},
    {"state_ok", (PyCFunction)(void (*)(void))state_ok, METH_FASTCALL, state_ok_doc},
    {"finite", (PyCFunction)(void (*)(void))finite_all, METH_FASTCALL, finite_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef moduledef = {
    PyModuleDef_HEAD_INIT,
    "smm_dynamics._native_checks",
    "Compiled fast path of the argument checks (private; the pure-Python checks are the reference).",
    -1,
    methods,
};

PyMODINIT_FUNC
PyInit__native_checks(void)
{
    PyObject *np = PyImport_ImportModule("numpy");
    if (np == NULL) {
        return NULL;
    }
    ndarray_type = (PyTypeObject *)PyObject_GetAttrString(np, "ndarray");
    PyObject *dtype = PyObject_GetAttrString(np, "dtype");
    float64_dtype = dtype == NULL ? NULL : PyObject_CallFunction(dtype, "s", "float64");
    Py_XDECREF(dtype);
    Py_DECREF(np);
    dtype_name = PyUnicode_InternFromString("dtype");
    cache_key = PyUnicode_InternFromString("smm_dynamics._native_checks.work");
    robot_ref_name = PyUnicode_InternFromString("robot_ref");
    data_name = PyUnicode_InternFromString("data");
    known_name = PyUnicode_InternFromString("known");
    if (cache_key == NULL || robot_ref_name == NULL || data_name == NULL || known_name == NULL) {
        return NULL;
    }
    PyObject *three = PyLong_FromLong(3);
    slice_lo = three == NULL ? NULL : PySlice_New(NULL, three, NULL);
    slice_hi = three == NULL ? NULL : PySlice_New(three, NULL, NULL);
    Py_XDECREF(three);
    if (slice_lo == NULL || slice_hi == NULL) {
        return NULL;
    }
    if (ndarray_type == NULL || float64_dtype == NULL || dtype_name == NULL || !PyType_Check(ndarray_type)) {
        if (!PyErr_Occurred()) {
            PyErr_SetString(PyExc_ImportError, "numpy.ndarray is not a type");
        }
        return NULL;
    }
    PyObject *module = PyModule_Create(&moduledef); /* the references above live as long as the process */
    /* the interface version _checks.py expects (NATIVE_VERSION there): a stale build is not used */
    if (module != NULL && PyModule_AddIntConstant(module, "VERSION", 1) < 0) {
        Py_DECREF(module);
        return NULL;
    }
    return module;
}
