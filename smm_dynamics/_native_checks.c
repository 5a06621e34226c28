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
 * Helpers of the same single-call paths: finite_halves (momentum's result test and its
 * Momentum(h[:3], h[3:]) in one call), buffer (the decisions of smm_dynamics._work.buffer, with
 * this thread's Work found in a one-entry cache of the thread's state dict), and call /
 * call_halves: a whole single call (checks, buffer, the Pinocchio function, result test) in one C
 * call, which answers None wherever the Python path would have to convert or raise, so that the
 * Python path (the reference) then runs and decides.
 *
 * The Python C API, the buffer protocol, and the NumPy C API's array fields (type, dtype, shape,
 * flags, data) and views: reading them directly costs a few ns where the buffer protocol and
 * attribute look-ups cost 30-100 ns each. Whatever is not an exact ndarray with the canonical
 * float64 dtype takes the buffer-protocol test, which decides the same way.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#include <math.h>
#include <stdint.h>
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

static PyArray_Descr *float64_dtype; /* numpy.dtype("float64"), the canonical instance */

/* 1 if x is an ndarray (exact type) with the canonical float64 dtype, else 0. */
static int
is_f64_ndarray(PyObject *x)
{
    return Py_TYPE(x) == &PyArray_Type && PyArray_DESCR((PyArrayObject *)x) == float64_dtype;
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
    PyArrayObject *a = (PyArrayObject *)x;
    /* what a C-contiguous buffer request of the array gives: the "d" format follows from the dtype */
    if (PyArray_NDIM(a) != 1 || PyArray_DIM(a, 0) != n || !PyArray_IS_C_CONTIGUOUS(a) || !PyArray_ISALIGNED(a) ||
        att_off + att_len > n) {
        return 0;
    }
    const double *p = (const double *)PyArray_DATA(a);
    if (!all_finite(p, n)) {
        return 0;
    }
    if (att_len > 0) {
        double n2 = p[att_off] * p[att_off];
        for (Py_ssize_t k = 1; k < att_len; k++) {
            n2 = n2 + p[att_off + k] * p[att_off + k];
        }
        return fabs(n2 - 1.0) <= tol2; /* false for NaN (cannot happen here) and for an overflow to inf */
    }
    return 1;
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

static int finite_buffer(PyObject *x, Py_ssize_t n);

static PyObject *
finite_all(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    for (Py_ssize_t i = 0; i < nargs; i++) {
        if (!finite_buffer(args[i], -1)) {
            Py_RETURN_FALSE;
        }
    }
    Py_RETURN_TRUE;
}

PyDoc_STRVAR(finite_halves_doc,
             "finite_halves(h, cls, /) -> cls | None\n\n"
             "cls(h[:3], h[3:]) (views of h, as tuple.__new__(cls, ...) builds it; cls a subclass of tuple) if h\n"
             "exports a C-contiguous float64 buffer of shape (6,) with every entry finite; None otherwise.");


/* The 1-D view of n entries of x, stride bytes apart from byte off of its data, with base x, as NumPy's
 * slices and indexing build them (new reference; NULL on error). */
static PyObject *
view_1d(PyObject *x, npy_intp n, npy_intp stride, npy_intp off)
{
    PyArrayObject *arr = (PyArrayObject *)x;
    PyArray_Descr *descr = PyArray_DESCR(arr);
    npy_intp dims[1] = {n}, strides[1] = {stride};
    Py_INCREF(descr); /* stolen by PyArray_NewFromDescr */
    PyObject *out = PyArray_NewFromDescr(&PyArray_Type, descr, 1, dims, strides, PyArray_BYTES(arr) + off,
                                         PyArray_FLAGS(arr) & NPY_ARRAY_WRITEABLE, NULL);
    if (out == NULL) {
        return NULL;
    }
    Py_INCREF(x);
    if (PyArray_SetBaseObject((PyArrayObject *)out, x) < 0) { /* steals the reference to x */
        Py_DECREF(out);
        return NULL;
    }
    return out;
}

/* x[a:b] (new reference; NULL on error): from the fields for a 1-D ndarray x, else through x's own slicing. */
static PyObject *
view(PyObject *x, Py_ssize_t a, Py_ssize_t b)
{
    PyArrayObject *arr = (PyArrayObject *)x;
    if (Py_TYPE(x) != &PyArray_Type || PyArray_NDIM(arr) != 1 || a < 0 || b > PyArray_DIM(arr, 0) || a > b) {
        PyObject *ends[2] = {PyLong_FromSsize_t(a), PyLong_FromSsize_t(b)};
        PyObject *sl = ends[0] == NULL || ends[1] == NULL ? NULL : PySlice_New(ends[0], ends[1], NULL);
        Py_XDECREF(ends[0]);
        Py_XDECREF(ends[1]);
        PyObject *out = sl == NULL ? NULL : PyObject_GetItem(x, sl);
        Py_XDECREF(sl);
        return out;
    }
    return view_1d(x, b - a, PyArray_STRIDE(arr, 0), a * PyArray_STRIDE(arr, 0));
}

/* cls(lo, hi) as tuple.__new__(cls, (lo, hi)) builds it, stealing both references (new reference; NULL
 * on error, or if lo or hi is NULL). */
static PyObject *
pair(PyTypeObject *cls, PyObject *lo, PyObject *hi)
{
    PyObject *out = lo == NULL || hi == NULL ? NULL : cls->tp_alloc(cls, 2);
    if (out == NULL) {
        Py_XDECREF(lo);
        Py_XDECREF(hi);
        return NULL;
    }
#if PY_VERSION_HEX >= 0x030E0000
    ((PyTupleObject *)out)->ob_hash = -1; /* 3.14 caches a tuple's hash: mark it not computed, as tuple.__new__ does */
#endif
    PyTuple_SET_ITEM(out, 0, lo);
    PyTuple_SET_ITEM(out, 1, hi);
    return out;
}

static PyObject *
halves(PyObject *h, PyTypeObject *cls)
{
    PyObject *lo = view(h, 0, 3);
    return pair(cls, lo, lo == NULL ? NULL : view(h, 3, 6));
}

static PyObject *
finite_halves(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2 || !PyType_Check(args[1]) || !PyType_IsSubtype((PyTypeObject *)args[1], &PyTuple_Type)) {
        PyErr_SetString(PyExc_TypeError, "finite_halves(h, cls): cls must be a subclass of tuple");
        return NULL;
    }
    if (!finite_buffer(args[0], 6)) {
        Py_RETURN_NONE;
    }
    return halves(args[0], (PyTypeObject *)args[1]);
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

static PyObject *hg_name; /* interned "hg" */

/*
 * The buffer for (robot, data), as smm_dynamics._work.buffer decides (new reference; NULL on error).
 * With live != NULL and the buffer the thread's own (Work.data), *live is set to Work.hg (new
 * reference; NULL if it is None), the live view of that buffer's centroidal momentum.
 */
static PyObject *
resolve_buffer(PyObject *robot, PyObject *data, PyObject *work, PyObject *check, PyObject **live)
{
    PyObject *w = thread_work(robot, work);
    if (w == NULL) {
        return NULL;
    }
    PyObject *mine = PyObject_GetAttr(w, data_name);
    if (mine == NULL || data == Py_None || mine == data) {
        if (mine != NULL && live != NULL) {
            PyObject *hg = PyObject_GetAttr(w, hg_name);
            *live = hg == Py_None ? (Py_DECREF(hg), NULL) : hg;
            PyErr_Clear(); /* a Work without the view: read Force.vector instead */
        }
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
    return PyObject_Vectorcall(check, pair, 2, NULL);
}

static PyObject *
buffer(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 4) {
        PyErr_Format(PyExc_TypeError, "buffer takes 4 arguments (%zd given)", nargs);
        return NULL;
    }
    return resolve_buffer(args[0], args[1], args[2], args[3], NULL);
}

/* What bind() stored: the robot type, smm_dynamics._work.work and smm_dynamics._work.buffer, and the one
 * function whose result call_halves may read from Work.hg (pinocchio.computeCentroidalMomentum). */
static PyObject *bound_type, *bound_work, *bound_check, *bound_hg_fn;
static PyObject *nq_name, *nv_name, *planar_name, *model_name, *vector_name; /* interned */
static double unit_tol2;

PyDoc_STRVAR(bind_doc,
             "bind(robot_type, work, check, tol2, hg_fn, /) -> None\n\n"
             "Store what call() and call_halves() use: the exact robot type they accept, the two functions of\n"
             "buffer(), the attitude tolerance of q_ok, and the function (pinocchio.computeCentroidalMomentum)\n"
             "that writes data.hg, the only one whose result call_halves reads from the live view Work.hg.");

static PyObject *
bind(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 5 || !PyType_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "bind(robot_type, work, check, tol2, hg_fn)");
        return NULL;
    }
    double tol2 = PyFloat_AsDouble(args[3]);
    if (tol2 == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    Py_INCREF(args[0]);
    Py_INCREF(args[1]);
    Py_INCREF(args[2]);
    Py_XSETREF(bound_type, args[0]);
    Py_XSETREF(bound_work, args[1]);
    Py_XSETREF(bound_check, args[2]);
    Py_INCREF(args[4]);
    Py_XSETREF(bound_hg_fn, args[4]);
    unit_tol2 = tol2;
    Py_RETURN_NONE;
}

/* robot.<name> as a Py_ssize_t; -1 (no exception set) if it is missing or not an int. */
static Py_ssize_t
size_attr(PyObject *robot, PyObject *name)
{
    PyObject *x = PyObject_GetAttr(robot, name);
    Py_ssize_t n = x != NULL && PyLong_CheckExact(x) ? PyLong_AsSsize_t(x) : -1;
    Py_XDECREF(x);
    PyErr_Clear();
    return n;
}

/*
 * The fields of the last robot call() saw: a weak reference to it, its model (a strong reference:
 * compared with robot.model on every call, so a robot whose model was swapped behind the frozen
 * dataclass's back is read anew) and the nq, nv and planar read with that model. One entry:
 * another robot replaces it.
 */
static PyObject *spec_ref, *spec_model;
static Py_ssize_t spec_nq, spec_nv;
static int spec_planar;

/* 1 with spec_* describing (robot, model = robot.model); 0 (no exception set) if its fields are not
 * plain int/bool. */
static int
robot_spec(PyObject *robot, PyObject *model)
{
    if (spec_ref != NULL && spec_model == model && weak_target(spec_ref) == robot) {
        return 1;
    }
    Py_ssize_t nq = size_attr(robot, nq_name), nv = size_attr(robot, nv_name);
    PyObject *pl = PyObject_GetAttr(robot, planar_name);
    int planar = pl == Py_True ? 1 : pl == Py_False ? 0 : -1;
    Py_XDECREF(pl);
    PyErr_Clear();
    PyObject *ref = nq < 0 || nv < 0 || planar < 0 ? NULL : PyWeakref_NewRef(robot, NULL);
    if (ref == NULL) {
        PyErr_Clear();
        return 0;
    }
    Py_INCREF(model);
    Py_XSETREF(spec_ref, ref);
    Py_XSETREF(spec_model, model);
    spec_nq = nq, spec_nv = nv, spec_planar = planar;
    return 1;
}

/*
 * The shared part of call() and call_halves(): with args = (robot, data, q, *vectors), checks q and
 * the vectors as state_ok(q, robot.nq, robot.planar, tol2, robot.nv, *vectors) does, finds the
 * buffer as buffer() does, and returns fn(robot.model, buffer, q, *vectors) (new reference); live
 * as in resolve_buffer (set only when the buffer is found). Returns NULL without exception (the
 * caller's None: use the Python path) where a check fails or the robot is not of the bound type;
 * NULL with the exception of buffer()'s check or of fn.
 */
static PyObject *
checked(PyObject *fn, PyObject *const *args, Py_ssize_t nargs, PyObject **live)
{
    if (bound_type == NULL || nargs < 3 || nargs > 6 || (PyObject *)Py_TYPE(args[0]) != bound_type) {
        return NULL;
    }
    PyObject *robot = args[0];
    PyObject *model = PyObject_GetAttr(robot, model_name); /* held through the calls below (Python code) */
    if (model == NULL) {
        PyErr_Clear();
        return NULL;
    }
    int ok = robot_spec(robot, model) &&
             vector_ok(args[2], spec_nq, spec_planar ? 2 : 3, spec_planar ? 2 : 4, unit_tol2);
    for (Py_ssize_t i = 3; ok && i < nargs; i++) {
        ok = vector_ok(args[i], spec_nv, 0, 0, 0.0);
    }
    if (!ok) {
        Py_DECREF(model);
        return NULL;
    }
    PyObject *d = resolve_buffer(robot, args[1], bound_work, bound_check, live);
    if (d == NULL) {
        Py_DECREF(model);
        return NULL;
    }
    PyObject *call_args[6] = {model, d};
    for (Py_ssize_t i = 2; i < nargs; i++) {
        call_args[i] = args[i];
    }
    PyObject *out = PyObject_Vectorcall(fn, call_args, (size_t)nargs, NULL);
    Py_DECREF(model);
    Py_DECREF(d);
    return out;
}

/* 1 if x exports a float64 buffer, every entry finite: of shape (n,) (C-contiguous), or (n < 0) of any
 * shape, C or Fortran order. */
static int
finite_buffer(PyObject *x, Py_ssize_t n)
{
    if (is_f64_ndarray(x)) { /* the fields directly; any other layout takes the buffer request below */
        PyArrayObject *a = (PyArrayObject *)x;
        int layout = n < 0 ? PyArray_ISONESEGMENT(a) : PyArray_NDIM(a) == 1 && PyArray_DIM(a, 0) == n &&
                                                             PyArray_IS_C_CONTIGUOUS(a);
        if (layout && PyArray_ISALIGNED(a)) {
            return all_finite((const double *)PyArray_DATA(a), PyArray_SIZE(a));
        }
    }
    Py_buffer view;
    if (PyObject_GetBuffer(x, &view, (n < 0 ? PyBUF_ANY_CONTIGUOUS : PyBUF_C_CONTIGUOUS) | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        return 0;
    }
    int ok = view.itemsize == 8 && view.format != NULL && strcmp(view.format, "d") == 0 &&
             (uintptr_t)view.buf % sizeof(double) == 0 && /* unaligned: the caller's exact test decides */
             (n < 0 || (view.ndim == 1 && view.shape[0] == n)) && all_finite((const double *)view.buf, view.len / 8);
    PyBuffer_Release(&view);
    return ok;
}

PyDoc_STRVAR(call_doc,
             "call(fn, robot, data, q, *vectors) -> result | None\n\n"
             "fn(robot.model, buffer, q, *vectors) (at most three vectors) when robot is of the bound type, q and\n"
             "every vector pass state_ok(q, robot.nq, robot.planar, tol2, robot.nv, *vectors), buffer is\n"
             "buffer(robot, data, work, check), and the result exports a float64 buffer with every entry\n"
             "finite; None otherwise (the caller then runs its Python path, which checks and raises). Raises\n"
             "what check (DataMismatch) or fn raises.");

static PyObject *
call(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs < 1) {
        PyErr_SetString(PyExc_TypeError, "call(fn, robot, data, q, *vectors)");
        return NULL;
    }
    PyObject *out = checked(args[0], args + 1, nargs - 1, NULL);
    if (out == NULL) {
        if (PyErr_Occurred()) {
            return NULL;
        }
        Py_RETURN_NONE;
    }
    if (!finite_buffer(out, -1)) {
        Py_DECREF(out);
        Py_RETURN_NONE;
    }
    return out;
}

/* cls(h[:3].copy(), h[3:].copy()) of a C-contiguous float64 (6,) ndarray h (new reference; NULL on error). */
static PyObject *
copied_halves(PyObject *h, PyTypeObject *cls)
{
    npy_intp dims[1] = {3};
    PyObject *lo = PyArray_SimpleNew(1, dims, NPY_DOUBLE);
    PyObject *hi = lo == NULL ? NULL : PyArray_SimpleNew(1, dims, NPY_DOUBLE);
    if (hi != NULL) {
        const double *p = (const double *)PyArray_DATA((PyArrayObject *)h);
        memcpy(PyArray_DATA((PyArrayObject *)lo), p, 3 * sizeof(double));
        memcpy(PyArray_DATA((PyArrayObject *)hi), p + 3, 3 * sizeof(double));
    }
    return pair(cls, lo, hi);
}

PyDoc_STRVAR(call_halves_doc,
             "call_halves(fn, cls, robot, data, q, *vectors) -> cls | None\n\n"
             "As call(fn, robot, data, q, *vectors), then with h the (6,) result (result.vector, or, for fn the\n"
             "bound hg_fn and the thread's own buffer, the live view Work.hg that fn has just written):\n"
             "cls(h[:3], h[3:]) (views of result.vector, as finite_halves(h, cls); copies of the live view) if\n"
             "h is a finite float64 vector of shape (6,); None otherwise.");

static PyObject *
call_halves(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs < 2 || !PyType_Check(args[1]) || !PyType_IsSubtype((PyTypeObject *)args[1], &PyTuple_Type)) {
        PyErr_SetString(PyExc_TypeError, "call_halves(fn, cls, robot, data, q, *vectors): cls a subclass of tuple");
        return NULL;
    }
    PyObject *live = NULL; /* only for the function known to write data.hg */
    PyObject *r = checked(args[0], args + 2, nargs - 2, args[0] == bound_hg_fn ? &live : NULL);
    if (r == NULL) {
        Py_XDECREF(live);
        if (PyErr_Occurred()) {
            return NULL;
        }
        Py_RETURN_NONE;
    }
    if (live != NULL) { /* fn wrote the thread buffer's hg: copy its halves (no Force.vector conversion) */
        Py_DECREF(r);
        PyObject *res = is_f64_ndarray(live) && finite_buffer(live, 6) ? copied_halves(live, (PyTypeObject *)args[1])
                                                                        : (Py_INCREF(Py_None), Py_None);
        Py_DECREF(live);
        return res;
    }
    PyObject *h = PyObject_GetAttr(r, vector_name);
    Py_DECREF(r);
    if (h == NULL) {
        return NULL;
    }
    PyObject *out = finite_buffer(h, 6) ? halves(h, (PyTypeObject *)args[1]) : (Py_INCREF(Py_None), Py_None);
    Py_DECREF(h);
    return out;
}

/* Copy the result r into row i of out, in C order: 0, or -1 with ValueError naming row i if r is not a
 * contiguous float64 buffer of out[i]'s shape (out = result would cast or broadcast; this copies only
 * what needs neither); steals the reference to r. */
static int
store_row(PyObject *r, PyArrayObject *out, npy_intp i)
{
    Py_buffer b;
    int nd = PyArray_NDIM(out) - 1;
    int ok = PyObject_GetBuffer(r, &b, PyBUF_ANY_CONTIGUOUS | PyBUF_FORMAT | PyBUF_ND) == 0;
    if (ok) {
        ok = b.itemsize == 8 && b.format != NULL && strcmp(b.format, "d") == 0 && b.ndim == nd;
        for (int k = 0; ok && k < nd; k++) {
            ok = b.shape[k] == PyArray_DIM(out, k + 1);
        }
        npy_intp per_row = nd == 0 ? 1 : PyArray_MultiplyList(PyArray_DIMS(out) + 1, nd);
        Py_ssize_t row = (Py_ssize_t)(PyArray_ITEMSIZE(out) * per_row);
        ok = ok && b.len == row && PyBuffer_ToContiguous(PyArray_BYTES(out) + i * row, &b, b.len, 'C') == 0;
        PyBuffer_Release(&b);
    }
    Py_DECREF(r);
    if (!ok) {
        PyErr_Clear(); /* not a buffer, or a failed copy: the ValueError says so */
        PyErr_Format(PyExc_ValueError, "rows_into: the result of row %zd is not a float64 array of out[i]'s shape",
                     (Py_ssize_t)i);
        return -1;
    }
    return 0;
}

/* 1 if out is a writable C-contiguous float64 ndarray with n rows. */
static int
rows_out(PyObject *out, npy_intp n)
{
    PyArrayObject *o = (PyArrayObject *)out;
    return is_f64_ndarray(out) && PyArray_NDIM(o) >= 1 && PyArray_IS_C_CONTIGUOUS(o) && PyArray_ISWRITEABLE(o) &&
           PyArray_DIM(o, 0) == n;
}

PyDoc_STRVAR(rows_into_doc,
             "rows_into(fn, model, data, Q, out, then=None, then_args=(), then_out=None, /) -> None\n\n"
             "For every row of Q, in order: out[i] = fn(model, data, Q[i]), then (with then) then_out[i] =\n"
             "then(model, data, *then_args). Q a C-contiguous float64 ndarray (N, nq); out and then_out writable\n"
             "C-contiguous float64 ndarrays with N rows; each result must export a contiguous float64 buffer of\n"
             "out[i]'s shape (copied in C order, as out[i] = result does). Q[i] is a row view, as iteration over Q\n"
             "gives. Raises ValueError for arguments of another layout or a result of another shape or dtype (which\n"
             "out[i] = result would cast or broadcast), and what\n"
             "the functions raise (rows before it are written).");

static PyObject *
rows_into(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    PyObject *then = nargs > 5 ? args[5] : Py_None;
    PyObject *then_args = nargs > 6 ? args[6] : NULL;
    PyObject *then_out = nargs > 7 ? args[7] : Py_None;
    if (nargs < 5 || nargs > 8 || !is_f64_ndarray(args[3]) ||
        (then != Py_None && (then_args == NULL || !PyTuple_Check(then_args) || PyTuple_GET_SIZE(then_args) > 4))) {
        PyErr_SetString(PyExc_ValueError, "rows_into(fn, model, data, Q, out[, then, then_args, then_out])");
        return NULL;
    }
    PyArrayObject *Q = (PyArrayObject *)args[3];
    npy_intp n = PyArray_NDIM(Q) == 2 ? PyArray_DIM(Q, 0) : -1;
    if (n < 0 || !PyArray_IS_C_CONTIGUOUS(Q) || !rows_out(args[4], n) || (then != Py_None && !rows_out(then_out, n))) {
        PyErr_SetString(PyExc_ValueError, "rows_into: Q (N, nq) and the outputs (N, ...) C-contiguous, writable");
        return NULL;
    }
    PyObject *targs[6] = {args[1], args[2]};
    Py_ssize_t nt = 2 + (then == Py_None ? 0 : PyTuple_GET_SIZE(then_args));
    for (Py_ssize_t k = 2; k < nt; k++) {
        targs[k] = PyTuple_GET_ITEM(then_args, k - 2);
    }
    for (npy_intp i = 0; i < n; i++) {
        PyObject *qi = view_1d(args[3], PyArray_DIM(Q, 1), PyArray_STRIDE(Q, 1), i * PyArray_STRIDE(Q, 0)); /* Q[i] */
        if (qi == NULL) {
            return NULL;
        }
        PyObject *call_args[3] = {args[1], args[2], qi};
        PyObject *r = PyObject_Vectorcall(args[0], call_args, 3, NULL);
        Py_DECREF(qi);
        if (r == NULL || store_row(r, (PyArrayObject *)args[4], i) < 0) {
            return NULL;
        }
        if (then != Py_None) {
            r = PyObject_Vectorcall(then, targs, (size_t)nt, NULL);
            if (r == NULL || store_row(r, (PyArrayObject *)then_out, i) < 0) {
                return NULL;
            }
        }
    }
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"bind", (PyCFunction)(void (*)(void))bind, METH_FASTCALL, bind_doc},
    {"buffer", (PyCFunction)(void (*)(void))buffer, METH_FASTCALL, buffer_doc},
    {"call", (PyCFunction)(void (*)(void))call, METH_FASTCALL, call_doc},
    {"call_halves", (PyCFunction)(void (*)(void))call_halves, METH_FASTCALL, call_halves_doc},
    {"finite_halves", (PyCFunction)(void (*)(void))finite_halves, METH_FASTCALL, finite_halves_doc},
    {"q_ok", (PyCFunction)(void (*)(void))q_ok, METH_FASTCALL, q_ok_doc},
    {"vec_ok", (PyCFunction)(void (*)(void))vec_ok, METH_FASTCALL, vec_ok_doc},
    {"state_ok", (PyCFunction)(void (*)(void))state_ok, METH_FASTCALL, state_ok_doc},
    {"rows_into", (PyCFunction)(void (*)(void))rows_into, METH_FASTCALL, rows_into_doc},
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
    import_array(); /* the NumPy C API (returns NULL with ImportError if numpy cannot be imported) */
    float64_dtype = PyArray_DescrFromType(NPY_DOUBLE);
    if (float64_dtype == NULL) {
        return NULL;
    }
    cache_key = PyUnicode_InternFromString("smm_dynamics._native_checks.work");
    robot_ref_name = PyUnicode_InternFromString("robot_ref");
    data_name = PyUnicode_InternFromString("data");
    known_name = PyUnicode_InternFromString("known");
    nq_name = PyUnicode_InternFromString("nq");
    nv_name = PyUnicode_InternFromString("nv");
    planar_name = PyUnicode_InternFromString("planar");
    model_name = PyUnicode_InternFromString("model");
    vector_name = PyUnicode_InternFromString("vector");
    hg_name = PyUnicode_InternFromString("hg");
    if (cache_key == NULL || robot_ref_name == NULL || data_name == NULL || known_name == NULL || nq_name == NULL ||
        nv_name == NULL || planar_name == NULL || model_name == NULL || vector_name == NULL || hg_name == NULL) {
        return NULL;
    }
    PyObject *module = PyModule_Create(&moduledef); /* the references above live as long as the process */
    /* the interface version _checks.py expects (NATIVE_VERSION there): a stale build is not used */
    if (module != NULL && PyModule_AddIntConstant(module, "VERSION", 2) < 0) {
        Py_DECREF(module);
        return NULL;
    }
    return module;
}
