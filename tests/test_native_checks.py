"""The compiled fast path of the argument checks (``smm_dynamics/_native_checks.c``) against the pure reference.

Every public function whose checks have a compiled fast test is called on the same inputs with the
compiled path on and off (``_checks._use_native``): the same inputs are accepted with bit-identical
results, the same inputs are refused with the same error class and message. The C functions are
also tested one by one against the pure decisions they stand for.
"""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import threading
import weakref
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_state

import smm_dynamics as smm
from smm_dynamics import _checks, _work
from smm_dynamics.exceptions import SMMError
from smm_dynamics.momentum import Momentum

NC = _checks._compiled
needs_native = pytest.mark.skipif(NC is None, reason="smm_dynamics._native_checks not built (pure path only)")
ROOT = Path(__file__).resolve().parents[1]
NAMES = ["ur5_on_satellite", "titus_rrp", "titus_elbow"]


@contextmanager
def checks(native: bool):
    """Run the block with the compiled checks on (if built) or off, then restore the previous state."""
    was = _checks._use_native(native)
    try:
        yield
    finally:
        _checks._use_native(was)


def _bits(x):
    """A comparable, bit-exact image of a result (arrays by dtype, shape and bytes)."""
    if isinstance(x, tuple):
        return (type(x).__name__, *(_bits(p) for p in x))
    if isinstance(x, pin.SE3):
        return _bits(x.homogeneous)
    if isinstance(x, np.ndarray):
        return (x.dtype.str, x.shape, x.tobytes())
    if isinstance(x, float):
        return ("float", x.hex())
    raise AssertionError(f"unexpected result type {type(x)}")


def outcome(fn, *args):
    """``("ok", bits)`` or ``("error", class, message)``; any exception other than an SMMError fails the test."""
    try:
        out = fn(*args)
    except SMMError as exc:
        return ("error", type(exc), str(exc))
    return ("ok", _bits(out), tuple(out is a for a in args))  # the argument itself, or a converted copy


def both(fn, *args):
    """The outcome of ``fn(*args)`` with the compiled checks and with the pure ones: asserted equal."""
    with checks(True):
        fast = outcome(fn, *args)
    with checks(False):
        ref = outcome(fn, *args)
    assert fast == ref, (getattr(fn, "__name__", fn), args)
    return ref


class Sub(np.ndarray):
    """An ndarray subclass: the pure checks convert it, so the compiled test must say False."""


def _att(robot):
    return slice(2, 4) if robot.planar else slice(3, 7)


def near_unit(robot, q):
    """``q`` with its attitude scaled so that ``|n2 - 1|`` straddles the tolerance 2e-6 on both sides."""
    att = _att(robot)
    out = []
    edge = 2e-6 * (1 + np.array([-1e-2, -1e-4, -1e-7, 0.0, 1e-7, 1e-4, 1e-2]))
    for k in np.concatenate([np.linspace(-2.4e-6, 2.4e-6, 25), edge, -edge]):
        for ulps in range(-3, 4):
            s = np.sqrt(1.0 + k)
            s = s + ulps * np.spacing(s)
            x = q.copy()
            x[att] = q[att] * s
            out.append(x)
    return out


def bad_vectors(x):
    """Variants of a good float64 vector ``x`` (n,): non-finite entries, wrong dtypes, shapes, layouts, containers."""
    n = x.shape[0]
    out = []
    for i in range(n):
        for bad in (np.nan, np.inf, -np.inf):
            y = x.copy()
            y[i] = bad
            out.append(y)
    strided = np.repeat(x, 2)[::2]
    frozen = x.copy()
    frozen.flags.writeable = False
    meta = x.astype(np.dtype(np.float64, metadata={"unit": "m"}))
    unaligned = np.frombuffer(bytearray(8 * n + 1), dtype=np.float64, count=n, offset=1)
    unaligned[:] = x  # a float64 vector at an odd address: the pure checks take it as it is, C leaves it to them
    huge = np.full(n, 1e308)
    out += [
        x.copy(),
        strided,
        x[::-1].copy(),
        x[::-1],
        frozen,
        unaligned,
        x.view(Sub),
        meta,
        x.astype(">f8"),
        x.astype(np.float32),
        x.astype(np.float16),
        x.astype(np.complex128),
        x.astype(object),
        np.round(x).astype(np.int64),
        np.round(x).astype(np.int32),
        x > 0,
        x.astype(str),
        x.tolist(),
        tuple(x.tolist()),
        [str(t) for t in x],
        [*x.tolist()[:-1], [1.0, 2.0]],
        np.float64(1.0),
        np.array(1.0),
        x[:-1].copy(),
        np.append(x, 0.0),
        x[None, :].copy(),
        x[:, None].copy(),
        np.empty(0),
        huge,
        -huge,
        np.where(np.arange(n) % 2 == 0, 1e308, -1e308),
        None,
        "q",
        object(),
        [10**400] * n,
    ]
    return out


def q_inputs(robot, q):
    """Configurations to try: :func:`bad_vectors`, attitudes near the tolerance, far positions, zero attitude."""
    out = bad_vectors(q) + near_unit(robot, q)
    att = _att(robot)
    for base in (1e308, -1e308, 1e200):
        y = q.copy()
        y[: att.start] = base
        out.append(y)
    y = q.copy()
    y[att] = 0.0
    out.append(y)
    y = q.copy()
    y[att.stop :] = 1e308  # arm coordinates whose sum overflows
    out.append(y)
    return out


STATE_CALLS = {
    "mass_matrix": lambda r, q, v, x: smm.mass_matrix(r, q),
    "forward_dynamics": lambda r, q, v, x: smm.forward_dynamics(r, q, v, x),
    "inverse_dynamics": lambda r, q, v, x: smm.inverse_dynamics(r, q, v, x),
    "momentum": lambda r, q, v, x: smm.momentum(r, q, v),
    "nonlinear_effects": lambda r, q, v, x: smm.nonlinear_effects(r, q, v),
    "kinetic_energy": lambda r, q, v, x: smm.kinetic_energy(r, q, v),
    "com": lambda r, q, v, x: smm.com(r, q),
    "ee_pose": lambda r, q, v, x: smm.ee_pose(r, q),
    "generalized_jacobian": lambda r, q, v, x: smm.generalized_jacobian(r, q),
    "forward_dynamics+w": lambda r, q, v, x: smm.forward_dynamics(r, q, v, x, x[:6]),
}


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("call", sorted(STATE_CALLS))
def test_public_calls_agree_on_bad_configurations(models, name, call):
    robot = models[name]
    q, v = random_state(robot, np.random.default_rng(11))
    tau = np.random.default_rng(12).normal(size=robot.nv)
    fn = STATE_CALLS[call]
    kinds = set()
    for qq in q_inputs(robot, q):
        kinds.add(both(lambda qq: fn(robot, qq, v, tau), qq)[0])
    assert kinds == {"ok", "error"}


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("call", sorted(set(STATE_CALLS) - {"mass_matrix", "com", "ee_pose", "generalized_jacobian"}))
def test_public_calls_agree_on_bad_velocities_and_efforts(models, name, call):
    robot = models[name]
    q, v = random_state(robot, np.random.default_rng(13))
    tau = np.random.default_rng(14).normal(size=robot.nv)
    fn = STATE_CALLS[call]
    for bad in bad_vectors(v):
        both(lambda b: fn(robot, q, b, tau), bad)
        if call in ("forward_dynamics", "inverse_dynamics"):
            both(lambda b: fn(robot, q, v, b), bad)


@pytest.mark.parametrize("name", NAMES)
def test_check_functions_agree_and_return_the_same_object(models, name):
    """check_q, check_q_base, as_vector: same errors, bit-identical results, and the argument itself iff pure does."""
    robot = models[name]
    q, v = random_state(robot, np.random.default_rng(15))
    for qq in q_inputs(robot, q):
        both(lambda r, x: _checks.check_q(r, x), robot, qq)
        both(lambda r, x: _checks.check_q_base(r, x), robot, qq)
    for vv in bad_vectors(v):
        both(lambda n, x: _checks.as_vector(x, n, "v"), robot.nv, vv)
        both(lambda n, x: _checks.as_shaped(x, n, "v"), robot.nv, vv)


def test_finite_result_agrees(models):
    robot = models["ur5_on_satellite"]
    q, v = random_state(robot, np.random.default_rng(16))
    outs = [np.arange(12.0), np.full(12, 1e200), np.repeat(np.arange(12.0), 2)[::2]]
    for i in range(12):
        for bad in (np.nan, np.inf, -np.inf):
            o = np.arange(12.0)
            o[i] = bad
            outs.append(o)
    for out in outs:
        for vv in (v, np.full(robot.nv, np.nan)):
            both(lambda o, x: _checks.finite_result(o, q=q, v=x), out, vv)


@needs_native
@pytest.mark.parametrize("name", NAMES)
def test_q_ok_is_true_only_where_the_pure_check_returns_its_argument(models, name):
    robot = models[name]
    q, _ = random_state(robot, np.random.default_rng(17))
    seen = set()
    with checks(False):
        for x in q_inputs(robot, q):
            fast = NC.q_ok(x, robot.nq, robot.planar, _checks._TOL2)
            assert type(fast) is bool
            seen.add(fast)
            try:
                same = _checks.check_q(robot, x) is x
            except SMMError:
                same = False
            finite = isinstance(x, np.ndarray) and x.dtype.kind == "f" and np.isfinite(x).all()
            layout = x.flags.c_contiguous and x.flags.aligned if isinstance(x, np.ndarray) else False
            assert fast == (same and finite and layout and type(x) is np.ndarray), x
    assert seen == {True, False}


@needs_native
def test_vec_ok_and_state_ok(models):
    robot = models["ur5_on_satellite"]
    q, v = random_state(robot, np.random.default_rng(18))
    n, T = robot.nv, _checks._TOL2
    assert NC.vec_ok(v, n) and NC.state_ok(q, robot.nq, False, T, n, v, v) and NC.state_ok(q, robot.nq, False, T, n)
    for bad in bad_vectors(v):
        with checks(False):
            try:
                same = _checks.as_vector(bad, n, "v") is bad
            except SMMError:
                same = False
        ok = same and type(bad) is np.ndarray and bad.flags.c_contiguous and bad.flags.aligned
        assert NC.vec_ok(bad, n) == ok
        assert NC.state_ok(q, robot.nq, False, T, n, v, bad) == ok
        assert NC.state_ok(q, robot.nq, False, T, n, bad, v) == ok
    assert not NC.state_ok(q, robot.nq, True, T, n, v)  # the planar reading of q[2:4] is not a unit pair here
    with pytest.raises(TypeError):
        NC.state_ok(q, robot.nq, False, T)
    with pytest.raises(TypeError):
        NC.q_ok(q, robot.nq, False)
    with pytest.raises(TypeError):
        NC.vec_ok(v, "12")


@needs_native
def test_finite_and_finite_halves():
    x = np.arange(1.0, 7.0)
    assert NC.finite(x) and NC.finite(x, x.reshape(2, 3), x.reshape(2, 3).T, np.empty(0)) and NC.finite()
    for i in range(6):
        for bad in (np.nan, np.inf, -np.inf):
            y = x.copy()
            y[i] = bad
            assert not NC.finite(y) and not NC.finite(x, y.reshape(3, 2, order="F"))
            assert NC.finite_halves(y, Momentum) is None
    for other in (x.astype(np.float32), x.astype(np.int64), np.repeat(x, 2)[::2], x.tolist(), None, x.astype(">f8")):
        assert not NC.finite(other)
        assert NC.finite_halves(other, Momentum) is None
    h = NC.finite_halves(x, Momentum)
    assert type(h) is Momentum and _bits(h) == _bits(Momentum(x[:3], x[3:]))
    assert np.shares_memory(h.linear, x) and np.shares_memory(h.angular, x)
    assert NC.finite_halves(np.arange(7.0), Momentum) is None
    with pytest.raises(TypeError):
        NC.finite_halves(x, list)


@needs_native
@pytest.mark.parametrize("name", NAMES)
def test_whole_call_answers_only_what_the_python_path_returns_unchanged(models, name):
    """call / call_halves: Pinocchio's result (bit for bit) for good arguments, None for all the others."""
    robot = models[name]
    q, v = random_state(robot, np.random.default_rng(21))
    tau = np.random.default_rng(22).normal(size=robot.nv)
    CCM = pin.computeCentroidalMomentum
    d = _work.thread_data(robot)
    h = NC.call_halves(CCM, Momentum, robot, None, q, v)  # the thread's buffer: copies of the live view Work.hg
    assert type(h) is Momentum and not np.shares_memory(h.linear, h.angular)
    assert all(p.flags.owndata and p.flags.writeable and p.shape == (3,) for p in h)
    mine = robot.create_data()
    hm = NC.call_halves(CCM, Momentum, robot, mine, q, v)  # a caller's buffer: views of Force.vector
    assert hm is not None or _work.work(robot).known.get(id(mine)) is None  # first use: checked, then remembered
    hm = NC.call_halves(CCM, Momentum, robot, mine, q, v)
    assert np.shares_memory(hm.linear, hm.angular.base) and _bits(hm) == _bits(h)
    h_before = _bits(h)
    NC.call_halves(CCM, Momentum, robot, None, q, 2.0 * v)  # the next call writes the same buffer
    assert _bits(h) == h_before  # results never depend on the work buffer
    with checks(False):
        assert _bits(h) == _bits(smm.momentum(robot, q, v))
        a = NC.call(pin.aba, robot, None, q, v, tau)
        assert _bits(a) == _bits(smm.forward_dynamics(robot, q, v, tau)) == _bits(pin.aba(robot.model, d, q, v, tau))
        assert _bits(NC.call(pin.crba, robot, None, q)) == _bits(pin.crba(robot.model, d, q))
        for qq in q_inputs(robot, q):
            try:
                same = _checks.check_q(robot, qq) is qq
            except SMMError:
                same = False
            fine = same and type(qq) is np.ndarray and qq.flags.c_contiguous and qq.flags.aligned
            ref = outcome(smm.momentum, robot, qq, v)  # "error" also for finite arguments whose result overflows
            res = NC.call_halves(CCM, Momentum, robot, None, qq, v)
            assert (res is not None) == (fine and ref[0] == "ok")
            assert res is None or _bits(res) == ref[1]
        for bad in bad_vectors(v):
            try:
                same = _checks.as_vector(bad, robot.nv, "v") is bad
            except SMMError:
                same = False
            fine = same and type(bad) is np.ndarray and bad.flags.c_contiguous and bad.flags.aligned
            ok = outcome(smm.momentum, robot, q, bad)[0] == "ok", outcome(smm.inverse_dynamics, robot, q, v, bad)
            assert (NC.call_halves(CCM, Momentum, robot, None, q, bad) is not None) == (fine and ok[0])
            res = NC.call(pin.rnea, robot, None, q, v, bad)
            assert (res is not None) == (fine and ok[1][0] == "ok") and (res is None or _bits(res) == ok[1][1])
    huge = np.full(robot.nv, 1e307)  # finite arguments whose result overflows: the Python path raises
    assert NC.call_halves(CCM, Momentum, robot, None, q, huge) is None
    assert NC.call(pin.rnea, robot, None, q, huge, v) is None
    assert NC.call_halves(CCM, Momentum, "robot", None, q, v) is None  # not the bound type
    assert NC.call_halves(CCM, Momentum, robot, None, np.stack([q, q]), np.stack([v, v])) is None  # a batch
    assert NC.call(lambda m, dd, qq: [1.0], robot, None, q) is None  # not a float64 buffer
    with pytest.raises(SMMError):  # data= of another model: the Python buffer's DataMismatch
        NC.call_halves(CCM, Momentum, robot, models["panda_on_satellite"].create_data(), q, v)
    with pytest.raises(TypeError):
        NC.call_halves(CCM, list, robot, None, q, v)


@needs_native
@pytest.mark.parametrize("name", NAMES)
def test_rows_into_is_the_python_loop(models, name):
    """rows_into(crba, ...) writes out[i] = crba(model, d, Q[i]); mass_matrix batches agree on both paths."""
    robot = models[name]
    Q = np.stack([random_state(robot, np.random.default_rng(30 + k))[0] for k in range(7)])
    d = robot.create_data()
    ref = np.stack([pin.crba(robot.model, d, qi).copy() for qi in Q])
    out = np.full_like(ref, np.nan)
    assert NC.rows_into(pin.crba, robot.model, d, Q, out) is None
    assert out.tobytes() == ref.tobytes()
    assert both(lambda x: smm.mass_matrix(robot, x), Q)[0] == "ok"
    with checks(True):
        assert smm.mass_matrix(robot, Q).tobytes() == ref.tobytes()
        for other in (np.asfortranarray(Q), Q.astype(np.dtype(np.float64, metadata={"u": 1})), Q.view(Sub)):
            assert smm.mass_matrix(robot, other).tobytes() == ref.tobytes()  # the Python loop (or a converted Q)
    assert NC.rows_into(pin.crba, robot.model, d, Q[:0], out[:0]) is None  # no rows: nothing called
    F = np.asfortranarray(Q)
    for bad in ((F, out), (Q, out[:-1]), (Q.astype(np.float32), out), (Q, out.astype(np.float32)), (Q[0], out)):
        with pytest.raises(ValueError):
            NC.rows_into(pin.crba, robot.model, d, *bad)
    frozen = out.copy()
    frozen.flags.writeable = False
    with pytest.raises(ValueError):
        NC.rows_into(pin.crba, robot.model, d, Q, frozen)
    with pytest.raises(ValueError, match="row 0"):  # a result of another size
        NC.rows_into(lambda m, dd, q: np.zeros(3), robot.model, d, Q, out)
    with pytest.raises(ValueError, match="row 0"):  # not a float64 buffer
        NC.rows_into(lambda m, dd, q: [0.0] * robot.nv**2, robot.model, d, Q, out)
    nv = robot.nv
    for other in (np.zeros(nv * nv), np.zeros((nv * nv // 2, 2)), np.zeros((nv, nv), np.float32)):
        with pytest.raises(ValueError, match="row 0"):  # the size of out[i] in another shape or dtype
            NC.rows_into(lambda m, dd, q, o=other: o, robot.model, d, Q, out)
    NC.rows_into(lambda m, dd, q: np.asfortranarray(pin.crba(m, dd, q)), robot.model, d, Q, out)
    assert out.tobytes() == ref.tobytes()  # a Fortran-order result is copied in C order
    seen = []

    def fails_at_2(m, dd, q):
        seen.append(q.copy())
        if len(seen) == 3:
            raise RuntimeError("third row")
        return pin.crba(m, dd, q)

    with pytest.raises(RuntimeError, match="third row"):
        NC.rows_into(fails_at_2, robot.model, d, Q, out)
    assert np.array_equal(np.stack(seen), Q[:3])  # rows in order, each the row Q[i]


@needs_native
@pytest.mark.parametrize("name", NAMES)
def test_rows_into_with_a_second_call_is_the_centroidal_loop(models, name):
    """rows_into(ccm, ..., A, gfj, (fid, LWA), J): the loop of collect_centroidal, bit for bit, on both paths."""
    from smm_dynamics.jacobians._batch import collect_centroidal

    robot = models[name]
    Q = np.stack([random_state(robot, np.random.default_rng(40 + k))[0] for k in range(9)])
    m, d, fid, lwa = robot.model, robot.create_data(), robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
    A_ref = np.stack([pin.computeCentroidalMap(m, d, q).copy() for q in Q])
    J_ref = np.stack([(pin.computeCentroidalMap(m, d, q), pin.getFrameJacobian(m, d, fid, lwa))[1] for q in Q])
    A, J = np.empty_like(A_ref), np.empty_like(J_ref)
    assert NC.rows_into(pin.computeCentroidalMap, m, d, Q, A, pin.getFrameJacobian, (fid, lwa), J) is None
    assert A.tobytes() == A_ref.tobytes() and J.tobytes() == J_ref.tobytes()
    out = {}
    for native in (True, False):
        with checks(native):
            out[native] = [x.tobytes() for x in collect_centroidal(robot, Q)]
    assert out[True] == out[False]
    for bad in ((pin.getFrameJacobian, [fid, lwa], J), (pin.getFrameJacobian, (fid, lwa), J[:-1]),
                (pin.getFrameJacobian, (fid, lwa), None), (pin.getFrameJacobian, (1, 2, 3, 4, 5), J)):  # fmt: skip
        with pytest.raises(ValueError):
            NC.rows_into(pin.computeCentroidalMap, m, d, Q, A, *bad)
    with pytest.raises(ValueError, match="row 0"):  # the second result of another size
        NC.rows_into(pin.computeCentroidalMap, m, d, Q, A, lambda mm, dd, f: np.zeros(2), (fid,), J)


def test_live_momentum_view_is_the_buffers_own_hg(models):
    """Work.hg: a live view of data.hg in this Pinocchio (so the compiled momentum reads what it wrote)."""
    robot = models["ur5_on_satellite"]
    w = _work.work(robot)
    assert w.hg is not None and w.hg.shape == (6,) and not w.hg.flags.owndata
    q, v = random_state(robot, np.random.default_rng(23))
    pin.computeCentroidalMomentum(robot.model, w.data, q, v)
    assert w.hg.tobytes() == w.data.hg.vector.tobytes()
    assert _work.live_momentum_view(robot.model, robot.create_data()) is not None

    class Force:
        def __init__(self, fresh):
            self.fresh = fresh

        @property
        def vector(self):
            return np.zeros(12)[:6] if self.fresh else np.zeros(6)  # a new view each time, or an owning copy

    class Data:  # a binding that returns copies of hg: no live view
        def __init__(self, fresh):
            self.hg = Force(fresh)

    assert _work.live_momentum_view(None, Data(True)) is None and _work.live_momentum_view(None, Data(False)) is None


def test_live_momentum_view_needs_pinocchio_to_write_hg(models, monkeypatch):
    """A computeCentroidalMomentum that returns its result without writing data.hg: no live view."""
    robot = models["titus_rr"]
    real = pin.computeCentroidalMomentum
    monkeypatch.setattr(pin, "computeCentroidalMomentum", lambda m, d, q, v: pin.Force(real(m, d, q, v).vector + 1.0))
    assert _work.live_momentum_view(robot.model, robot.create_data()) is None
    monkeypatch.undo()
    assert _work.live_momentum_view(robot.model, robot.create_data()) is not None


@needs_native
def test_whole_call_follows_a_model_swapped_behind_the_frozen_dataclass(models):
    """The cached robot fields are keyed by robot.model too: a swapped model is used, never a stale or freed one."""
    import dataclasses

    base = models["ur5_on_satellite"]
    r = dataclasses.replace(base, model=pin.Model(base.model))
    q, _ = random_state(r, np.random.default_rng(25))
    before = smm.mass_matrix(r, q)
    m2 = pin.Model(base.model)
    m2.inertias[3] = pin.Inertia(50.0, np.zeros(3), np.eye(3))  # another mass in the first arm link
    object.__setattr__(r, "model", m2)
    gc.collect()
    with checks(False):
        ref = smm.mass_matrix(r, q)
    got = smm.mass_matrix(r, q)
    assert got.tobytes() == ref.tobytes() and not np.allclose(got, before)


@needs_native
def test_call_halves_reads_the_live_view_only_after_the_bound_function(models):
    """Another function (even one computing the same momentum) gets Force.vector's views, not Work.hg."""
    robot = models["ur5_on_satellite"]
    q, v = random_state(robot, np.random.default_rng(24))
    same = NC.call_halves(lambda m, d, qq, vv: pin.computeCentroidalMomentum(m, d, qq, vv), Momentum, robot, None, q, v)
    live = NC.call_halves(pin.computeCentroidalMomentum, Momentum, robot, None, q, v)
    assert np.shares_memory(same.linear, same.angular.base) and not np.shares_memory(live.linear, live.angular)
    assert _bits(same) == _bits(live)
    stale = NC.call_halves(lambda m, d, qq, vv: pin.Force(np.zeros(6)), Momentum, robot, None, q, 2 * v)
    assert _bits(stale) == _bits(Momentum(np.zeros(3), np.zeros(3)))  # what fn returned, not data.hg


@needs_native
def test_buffer_is_the_threads_own(models):
    """The C one-entry cache gives each thread its own Work's buffer, and follows a change of robot."""
    a, b = models["ur5_on_satellite"], models["titus_rr"]
    for _ in range(3):
        for r in (a, b, b, a):
            assert NC.buffer(r, None, _work.work, _work.buffer) is _work.thread_data(r)
    got = {}

    def run(k):
        got[k] = (NC.buffer(a, None, _work.work, _work.buffer), _work.thread_data(a))

    threads = [threading.Thread(target=run, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(x is y for x, y in got.values())
    assert len({id(x) for x, _ in got.values()} | {id(_work.thread_data(a))}) == 4


@needs_native
def test_buffer_makes_the_decisions_of_the_python_buffer(models):
    """nc.buffer: the thread's buffer for None, a checked data= as it is, anything else through _work.buffer."""
    a, b = models["ur5_on_satellite"], models["titus_rr"]
    calls = []

    def check(robot, data):
        calls.append(data)
        return _work.buffer(robot, data)

    assert NC.buffer(a, None, _work.work, check) is _work.thread_data(a) and not calls
    assert NC.buffer(a, _work.thread_data(a), _work.work, check) is _work.thread_data(a) and not calls
    mine = a.create_data()
    assert NC.buffer(a, mine, _work.work, check) is mine and calls == [mine]  # first use: the full check
    assert NC.buffer(b, None, _work.work, check) is _work.thread_data(b)  # another robot: cache replaced
    assert NC.buffer(a, mine, _work.work, check) is mine and calls == [mine]  # remembered: no second check
    for bad in (b.create_data(), "data", 3.0, pin.Model()):
        with pytest.raises(SMMError) as fast:
            NC.buffer(a, bad, _work.work, check)
        with pytest.raises(SMMError) as ref:
            _work.buffer(a, bad)
        assert (type(fast.value), str(fast.value)) == (type(ref.value), str(ref.value))


@pytest.mark.parametrize("call", ["mass_matrix", "forward_dynamics", "inverse_dynamics", "momentum"])
def test_data_argument_agrees(models, call):
    """data= of this robot (fresh, then remembered), of another model, or not a buffer: same outcome on both paths."""
    robot, other = models["ur5_on_satellite"], models["panda_on_satellite"]
    q, v = random_state(robot, np.random.default_rng(20))
    fn = {
        "mass_matrix": lambda d: smm.mass_matrix(robot, q, data=d),
        "forward_dynamics": lambda d: smm.forward_dynamics(robot, q, v, v, data=d),
        "inverse_dynamics": lambda d: smm.inverse_dynamics(robot, q, v, v, data=d),
        "momentum": lambda d: smm.momentum(robot, q, v, data=d),
    }[call]
    mine = robot.create_data()
    kinds = {both(fn, d)[0] for d in (None, mine, mine, robot.create_data(), other.create_data(), "data", 1.0)}
    assert kinds == {"ok", "error"}


@needs_native
def test_cached_buffer_dies_with_the_robot():
    robot = smm.load("titus_rr")
    with checks(True):
        smm.mass_matrix(robot, robot.neutral())
    w = weakref.ref(_work.work(robot))
    assert NC.buffer(robot, None, _work.work, _work.buffer) is w().data
    del robot
    gc.collect()
    assert w() is None  # the cache holds a weak reference to the Work only


def test_pure_path_without_the_module(models, monkeypatch):
    """With the extension missing (simulated), the switch cannot turn it on and every call runs the pure checks."""
    robot = models["ur5_on_satellite"]
    q, v = random_state(robot, np.random.default_rng(19))
    monkeypatch.setattr(_checks, "native", _checks.native)  # restored after _compiled at teardown
    with checks(False):
        ref = {k: _bits(f(robot, q, v, v)) for k, f in STATE_CALLS.items()}
    monkeypatch.setattr(_checks, "_compiled", None)
    with checks(True):
        assert _checks.native is None
        assert {k: _bits(f(robot, q, v, v)) for k, f in STATE_CALLS.items()} == ref
        bad = q.copy()
        bad[-1] = np.nan
        with pytest.raises(SMMError, match="invalid q="):
            smm.forward_dynamics(robot, bad, v, v)


def _python(code: str, **env: str) -> str:
    full = {k: x for k, x in os.environ.items() if k != "SMM_PURE"}
    full.update(env, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-c", code], env=full, capture_output=True, text=True, check=True, timeout=300
    ).stdout.strip()


PROBE = (
    "import numpy as np, smm_dynamics as smm\n"
    "from smm_dynamics import _checks\n"
    "r = smm.load('titus_rr')\n"
    "a = smm.forward_dynamics(r, r.neutral(), np.ones(r.nv), np.ones(r.nv))\n"
    "print(_checks.native is not None, _checks._compiled is not None, a.tobytes().hex())\n"
)
BLOCK = (
    "import sys\n"
    "class Block:\n"
    "    def find_spec(self, name, path=None, target=None):\n"
    "        if name == 'smm_dynamics._native_checks':\n"
    "            raise ModuleNotFoundError(name)\n"
    "sys.meta_path.insert(0, Block())\n"
)


STALE = (
    "import sys, types, warnings\n"
    "stale = types.ModuleType('smm_dynamics._native_checks')\n"
    "stale.__file__ = 'stale.so'\n"
    "sys.modules['smm_dynamics._native_checks'] = stale\n"
    "with warnings.catch_warnings(record=True) as caught:\n"
    "    warnings.simplefilter('always')\n"
    "    import smm_dynamics\n"
    "assert any('stale build' in str(w.message) for w in caught), caught\n"
)


def test_switch_is_read_from_the_environment_and_a_missing_module_gives_the_pure_path():
    default = _python(PROBE).split()
    assert default[:2] == ([str(NC is not None)] * 2)
    for value in ("1", "true", "YES", " on "):
        assert _python(PROBE, SMM_PURE=value).split() == ["False", str(NC is not None), default[2]]
    assert _python(PROBE, SMM_PURE="0").split() == default
    assert _python(BLOCK + PROBE).split() == ["False", "False", default[2]]
    assert _python(STALE + PROBE).split() == ["False", "False", default[2]]


def test_extension_is_built_in_ci():
    if os.environ.get("CI", "").strip().lower() != "true":
        pytest.skip("asserted only in CI (CI=true): elsewhere a machine without a compiler runs the pure path")
    from smm_dynamics import _native_checks

    assert _checks._compiled is _native_checks and _checks.native is _native_checks


@pytest.mark.parametrize("native", [True, False])
def test_bench_states_the_check_path(native):
    from smm_dynamics.bench import bench_dynamics, check_path, format_table

    with checks(native):
        res = bench_dynamics("titus_rr", repeat=1, batch=0)
        path = "native" if native and NC is not None else "pure"
        assert check_path() == res["checks"] == path
    assert f"{path} checks" in format_table(res).splitlines()[0]
