"""Per-thread work buffers and the ``data=`` ownership check: invisible to results, never a crash."""

from __future__ import annotations

import gc
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_state

import smm_dynamics as smm
from smm_dynamics import _work
from smm_dynamics.exceptions import DataMismatch
from smm_dynamics.jacobians import task_priority

NAMES = ["ur5_on_satellite", "titus_rr", "titus_rp"]


def _calls(robot, q, v, data):
    """Every state and Jacobian function at (q, v), with the given ``data=`` (None: the thread's buffer)."""
    th = v[robot.n_base_v :]
    out = {
        "M": smm.mass_matrix(robot, q, data=data),
        "c": smm.nonlinear_effects(robot, q, v, data=data),
        "a": smm.forward_dynamics(robot, q, v, v, data=data),
        "a_w": smm.forward_dynamics(robot, q, v, v, np.arange(6.0), data=data),
        "tau": smm.inverse_dynamics(robot, q, v, v, data=data),
        "T": smm.kinetic_energy(robot, q, v, data=data),
        "h": np.concatenate(smm.momentum(robot, q, v, data=data)),
        "com": smm.com(robot, q, data=data),
        "ee": smm.ee_pose(robot, q, data=data).homogeneous,
        "gjm": smm.generalized_jacobian(robot, q, task="pose", data=data),
        "acj": smm.attitude_controlled_jacobian(robot, q, data=data),
        "bcj": smm.base_controlled_jacobian(robot, q, data=data),
        "ffv": smm.free_floating_velocity(robot, q, th, data=data),
        "red": np.concatenate([x.ravel() for x in smm.reduced_dynamics(robot, q, th, data=data)]),
        "tp": task_priority(robot, q, normaliser=1.0, data=data).J2_hat,
    }
    return out


@pytest.mark.parametrize("name", NAMES)
def test_results_equal_with_and_without_data(models, name):
    """Bit-for-bit equal results with the thread's buffer, a caller buffer, and a fresh buffer per call."""
    robot = models[name]
    rng = np.random.default_rng(3)
    mine = robot.create_data()
    for _ in range(5):
        q, v = random_state(robot, rng)
        ref = _calls(robot, q, v, robot.create_data())
        for data in (None, mine, None):  # interleaved: state left in one buffer must not leak into another
            got = _calls(robot, q, v, data)
            for key in ref:
                np.testing.assert_array_equal(got[key], ref[key], err_msg=f"{name} {key} data={data}")


def test_results_are_fresh_arrays(models):
    """No result aliases the thread's work buffer: mutating it changes nothing in later calls."""
    robot = models["ur5_on_satellite"]
    q, v = random_state(robot, np.random.default_rng(4))
    buf = _work.buffer(robot, None)
    M = smm.mass_matrix(robot, q)
    a = smm.forward_dynamics(robot, q, v, v)
    J = smm.generalized_jacobian(robot, q)
    for x in (M, a, J):
        for field in (buf.M, buf.ddq, buf.tau, buf.Ag, buf.J, buf.nle):
            assert not np.shares_memory(x, field)
    M0, a0, J0 = M.copy(), a.copy(), J.copy()
    M[:] = np.nan
    a[:] = np.nan
    J[:] = np.nan
    np.testing.assert_array_equal(smm.mass_matrix(robot, q), M0)
    np.testing.assert_array_equal(smm.forward_dynamics(robot, q, v, v), a0)
    np.testing.assert_array_equal(smm.generalized_jacobian(robot, q), J0)


def test_threads_get_their_own_buffers_and_equal_results(models):
    """Concurrent threads on one robot: each its own pin.Data, results identical to the serial ones."""
    robot = models["ur5_on_satellite"]
    rng = np.random.default_rng(5)
    states = [random_state(robot, rng) for _ in range(40)]
    serial = [_calls(robot, q, v, None) for q, v in states]
    seen: dict[int, int] = {}
    lock = threading.Lock()
    barrier = threading.Barrier(4)

    def run(k):
        barrier.wait()  # all four threads start together
        buf = _work.buffer(robot, None)
        assert _work.buffer(robot, None) is buf  # one buffer per thread and robot
        with lock:
            seen[threading.get_ident()] = id(buf)
        return [_calls(robot, q, v, None) for q, v in states[k::4]]

    with ThreadPoolExecutor(4) as ex:
        parts = list(ex.map(run, range(4)))
    assert len(set(seen.values())) == 4
    for k, part in enumerate(parts):
        for got, ref in zip(part, serial[k::4], strict=True):
            for key in ref:
                np.testing.assert_array_equal(got[key], ref[key], err_msg=key)


def test_buffer_dies_with_the_robot():
    robot = smm.load("titus_rr")
    key = id(robot)
    smm.mass_matrix(robot, robot.neutral())
    assert key in _work._tls.works
    del robot
    gc.collect()
    assert key not in _work._tls.works


def test_data_of_another_model_is_refused_not_a_crash(models):
    """The reproducer of the hardening issue (a titus_rr buffer for titus_rrr) and its relatives."""
    R3 = models["titus_rrr"]
    q3, v3 = random_state(R3, np.random.default_rng(6))
    for other in ("titus_rr", "ur5_on_satellite", "titus_rp"):
        d = models[other].create_data()
        calls = [
            lambda d=d: smm.mass_matrix(R3, q3, data=d),
            lambda d=d: smm.forward_dynamics(R3, q3, v3, v3, data=d),
            lambda d=d: smm.inverse_dynamics(R3, q3, v3, v3, data=d),
            lambda d=d: smm.momentum(R3, q3, v3, data=d),
            lambda d=d: smm.kinetic_energy(R3, q3, v3, data=d),
            lambda d=d: smm.generalized_jacobian(R3, q3, data=d),
            lambda d=d: smm.generalized_jacobian(R3, np.stack([q3, q3]), data=d),
            lambda d=d: smm.mass_matrix(R3, np.stack([q3, q3]), data=d),
            lambda d=d: smm.momentum(R3, np.stack([q3, q3]), v3, data=d),
            lambda d=d: smm.kinetic_energy(R3, np.stack([q3, q3]), v3, data=d),
            lambda d=d: smm.com(R3, np.stack([q3, q3]), data=d),
            lambda d=d: smm.ee_pose(R3, np.stack([q3, q3]), data=d),
            lambda d=d: smm.free_floating_velocity(R3, q3, v3[3:], data=d),
            lambda d=d: smm.reduced_dynamics(R3, q3, v3[3:], data=d),
            lambda d=d: smm.base_controlled_jacobian(R3, q3, data=d),
            lambda d=d: smm.jacobians.task_priority(R3, q3, normaliser=1.0, data=d),
        ]
        for call in calls:
            with pytest.raises(DataMismatch, match="titus_rrr") as info:
                call()
            assert info.value.model == "titus_rrr" and "in data" in info.value.reason
    with pytest.raises(DataMismatch, match=r"expected a pinocchio\.Data, got dict"):
        smm.mass_matrix(R3, q3, data={})


def test_same_sizes_other_joint_types_are_refused(models):
    """titus_rr and titus_rp have the same sizes; a revolute/prismatic swap is caught by the joint types."""
    rr, rp = models["titus_rr"], models["titus_rp"]
    assert (rr.nq, rr.nv, rr.model.njoints) == (rp.nq, rp.nv, rp.model.njoints)
    with pytest.raises(DataMismatch, match=r"joint types: .*JointDataPX.* in data"):
        smm.mass_matrix(rr, rr.neutral(), data=rp.create_data())


def test_a_checked_buffer_is_checked_once(models, monkeypatch):
    robot = models["titus_rrr"]
    d = robot.create_data()
    smm.mass_matrix(robot, robot.neutral(), data=d)
    calls = []
    monkeypatch.setattr(_work, "layout", lambda data: calls.append(1) or ())
    for _ in range(3):
        smm.mass_matrix(robot, robot.neutral(), data=d)
    assert calls == []  # remembered: no second layout check
    with pytest.raises(DataMismatch):  # a new buffer is checked (the patched layout differs)
        smm.mass_matrix(robot, robot.neutral(), data=robot.create_data())
    assert calls == [1]


def test_remembered_buffers_are_bounded(models):
    robot = models["titus_rr"]
    datas = [robot.create_data() for _ in range(_work.KNOWN_MAX + 5)]
    for d in datas:
        smm.mass_matrix(robot, robot.neutral(), data=d)
    known = _work.work(robot).known
    assert len(known) == _work.KNOWN_MAX
    assert known[id(datas[-1])] is datas[-1] and id(datas[0]) not in known


def test_layout_equal_for_copies_and_fresh_buffers(models):
    robot = models["panda_on_satellite"]
    ref = _work.layout(robot.create_data())
    assert _work.layout(robot.model.createData()) == ref
    assert _work.layout(pin.Data(robot.model)) == ref


def test_parallel_kernels_from_several_threads(models):
    """Each Python thread has its own pin.ModelPool: concurrent batches equal the serial ones, bit for bit."""
    robot = models["ur5_on_satellite"]
    rng = np.random.default_rng(7)
    states = [random_state(robot, rng) for _ in range(64)]
    Q = np.stack([s[0] for s in states])
    V = np.stack([s[1] for s in states])
    ref = smm.forward_dynamics(robot, Q, V, V, threads=2)
    ref_id = smm.inverse_dynamics(robot, Q, V, V, threads=2)

    def run(_):
        return [
            (smm.forward_dynamics(robot, Q, V, V, threads=2), smm.inverse_dynamics(robot, Q, V, V)) for _ in range(5)
        ]

    with ThreadPoolExecutor(3) as ex:
        for part in ex.map(run, range(3)):
            for a, tau in part:
                np.testing.assert_array_equal(a, ref)
                np.testing.assert_array_equal(tau, ref_id)
