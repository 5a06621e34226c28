"""RK4 on the configuration manifold: conservation, order, base wrenches, records and metrics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.sim import RunOptions, integral_norm, path_metric, rk4_step, settling_time, simulate_dynamics

EMPTY = np.zeros(0)


@pytest.fixture(scope="module")
def elbow():
    return smm.load("titus_elbow")


@pytest.fixture(scope="module")
def rr():
    return smm.load("titus_rr")


def _initial(robot, seed=1):
    rng = np.random.default_rng(seed)
    arm = rng.uniform(-1.0, 1.0, robot.n_arm)
    if robot.planar:
        q0 = robot.configuration(base_position=[0.3, -0.2], base_orientation=0.7, arm=arm)
    else:
        R = pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)
        q0 = robot.configuration(base_position=[0.3, -0.2, 0.1], base_orientation=R, arm=arm)
    v0 = 0.5 * rng.normal(size=robot.model.nv)
    return q0, v0


def _free(robot, tau_arm=None):
    tau = np.zeros(robot.model.nv)
    if tau_arm is not None:
        tau[robot.n_base_v :] = tau_arm
    data = robot.create_data()
    return lambda t, q, v, x: (smm.forward_dynamics(robot, q, v, tau, data=data), EMPTY)


@pytest.mark.parametrize("name", ["titus_rr", "titus_elbow"])
def test_free_floating_conserves_momentum_and_energy(name, rr, elbow):
    robot = rr if name == "titus_rr" else elbow
    q0, v0 = _initial(robot)
    tr = simulate_dynamics(robot.model, _free(robot), q0, v0, duration=2.0, dt=0.005)
    m0, m1 = smm.momentum(robot, q0, v0), smm.momentum(robot, tr.q[-1], tr.v[-1])
    E0, E1 = smm.kinetic_energy(robot, q0, v0), smm.kinetic_energy(robot, tr.q[-1], tr.v[-1])
    # measured: titus_rr 4e-10 / 8e-11 / 7e-11, titus_elbow 2e-11 / 2.5e-11 / 5e-12
    assert np.abs(m1.linear - m0.linear).max() < 2e-9
    assert np.abs(m1.angular - m0.angular).max() < 5e-10
    assert abs(E1 - E0) < 1e-9 * max(1.0, E0)
    # the state is not trivial: the arm moved, the base turned
    assert np.abs(tr.q[-1] - q0).max() > 0.1
    # the quaternion stays unit (the configuration never leaves its manifold)
    if not robot.planar:
        assert abs(np.linalg.norm(tr.q[-1][3:7]) - 1.0) < 1e-14


def test_internal_torques_conserve_momentum(elbow):
    q0, v0 = _initial(elbow, seed=2)
    tr = simulate_dynamics(elbow.model, _free(elbow, [3.0, -2.0, 1.0]), q0, v0, duration=1.0, dt=0.005)
    m0, m1 = smm.momentum(elbow, q0, v0), smm.momentum(elbow, tr.q[-1], tr.v[-1])
    assert np.abs(m1.linear - m0.linear).max() < 1e-9
    assert np.abs(m1.angular - m0.angular).max() < 1e-9
    # the torques did work: energy changed
    assert abs(smm.kinetic_energy(elbow, tr.q[-1], tr.v[-1]) - smm.kinetic_energy(elbow, q0, v0)) > 0.1


@pytest.mark.parametrize("name", ["titus_rr", "titus_elbow"])
def test_fourth_order(name, rr, elbow):
    robot = rr if name == "titus_rr" else elbow
    q0, v0 = _initial(robot)
    f = _free(robot)
    ref = simulate_dynamics(robot.model, f, q0, v0, duration=1.0, dt=0.0025)
    errs = []
    for dt in (0.04, 0.02, 0.01):
        tr = simulate_dynamics(robot.model, f, q0, v0, duration=1.0, dt=dt)
        dq = pin.difference(robot.model, ref.q[-1], tr.q[-1])
        errs.append(np.linalg.norm(np.concatenate([dq, tr.v[-1] - ref.v[-1]])))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    # halving the step divides the error by 2^4 = 16 (measured 16.0 and 16.0)
    assert all(14.0 < r < 18.5 for r in ratios), ratios


def test_base_couple_changes_angular_momentum_by_its_integral(elbow):
    """A couple fixed in world axes, applied in base axes: Delta L = tau_W T, Delta P = 0."""
    q0, v0 = _initial(elbow, seed=3)
    tau_W = np.array([0.4, -0.3, 0.8])
    data = elbow.create_data()
    zero = np.zeros(elbow.model.nv)

    def f(t, q, v, x):
        w = np.concatenate([np.zeros(3), elbow.base_rotation(q).T @ tau_W])
        return smm.forward_dynamics(elbow, q, v, zero, w, data=data), EMPTY

    T = 1.5
    m0 = smm.momentum(elbow, q0, v0)
    errors = []
    for dt in (0.005, 0.0025):
        tr = simulate_dynamics(elbow.model, f, q0, v0, duration=T, dt=dt)
        m1 = smm.momentum(elbow, tr.q[-1], tr.v[-1])
        errors.append(max(np.abs(m1.angular - m0.angular - tau_W * T).max(), np.abs(m1.linear - m0.linear).max()))
    # the torque in base axes depends on the attitude, so this is integration error (measured
    # 1.3e-6 and 8.1e-8): it vanishes at fourth order
    assert errors[1] < 2e-7
    assert errors[0] / errors[1] > 10.0


def test_base_force_changes_momentum_by_its_integral(elbow):
    """A force fixed in world axes at the base origin: Delta P = f T, dL_c/dt = (o_B - c) x f."""
    q0, v0 = _initial(elbow, seed=4)
    f_W = np.array([2.0, -1.0, 0.5])
    data = elbow.create_data()
    zero = np.zeros(elbow.model.nv)

    def f(t, q, v, x):
        w = np.concatenate([elbow.base_rotation(q).T @ f_W, np.zeros(3)])
        return smm.forward_dynamics(elbow, q, v, zero, w, data=data), EMPTY

    def observe(t, q, v, x, _u):
        return {"moment": np.cross(q[:3] - smm.com(elbow, q), f_W)}

    T = 1.0
    tr = simulate_dynamics(elbow.model, f, q0, v0, duration=T, dt=0.002, options=RunOptions(observe=observe))
    m0, m1 = smm.momentum(elbow, q0, v0), smm.momentum(elbow, tr.q[-1], tr.v[-1])
    np.testing.assert_allclose(m1.linear - m0.linear, f_W * T, atol=1e-9)
    moment = tr.outputs["moment"]
    dt = np.diff(tr.t)[:, None]
    integral = np.sum(0.5 * (moment[1:] + moment[:-1]) * dt, axis=0)  # trapezoid, O(dt^2)
    assert np.abs(integral).max() > 0.05  # the moment is not negligible
    np.testing.assert_allclose(m1.angular - m0.angular, integral, atol=1e-6)


def test_extra_states_integrate_exactly(rr):
    """x_dot = cos(t): x(T) = sin(T) to RK4 accuracy; q, v of a body at rest stay put."""
    q0 = rr.neutral()
    zero = np.zeros(rr.model.nv)
    tr = simulate_dynamics(
        rr.model, lambda t, q, v, x: (zero, np.array([np.cos(t)])), q0, zero, x0=[0.0], duration=2.0, dt=0.01
    )
    assert abs(tr.x[-1, 0] - np.sin(2.0)) < 1e-10
    np.testing.assert_allclose(tr.q[-1], q0, atol=0)


def test_records_and_stop_rule(rr):
    q0, v0 = _initial(rr)
    f = _free(rr)
    tr = simulate_dynamics(rr.model, f, q0, v0, duration=1.0, dt=0.01, options=RunOptions(record_every=10))
    assert tr.t.shape == (11,) and tr.q.shape == (11, rr.model.nq) and tr.x.shape == (11, 0)
    np.testing.assert_allclose(tr.t, np.linspace(0.0, 1.0, 11), atol=1e-12)
    tr = simulate_dynamics(
        rr.model, f, q0, v0, duration=1.0, dt=0.01,
        options=RunOptions(stop=lambda t, q, v, x: "late" if t >= 0.3 else None),
    )  # fmt: skip
    assert tr.stop_reason == "late" and abs(tr.t[-1] - 0.3) < 1e-12
    res = tr.to_result(name="run", metrics={"a": 1.0})
    assert res.q.shape == tr.q.shape and res.metrics["stop_reason"] == "late"


def test_failures_end_the_run(rr):
    q0 = rr.neutral()
    zero = np.zeros(rr.model.nv)

    def singular(t, q, v, x):
        if t > 0.05:
            np.linalg.solve(np.zeros((2, 2)), np.ones(2))
        return zero, EMPTY

    tr = simulate_dynamics(rr.model, singular, q0, zero, duration=1.0, dt=0.01)
    assert tr.stop_reason.startswith("LinAlgError") and tr.t[-1] < 0.1
    assert np.all(np.isfinite(tr.q))


def test_bad_arguments(rr):
    q0, v0 = rr.neutral(), np.zeros(rr.model.nv)
    f = _free(rr)
    with pytest.raises(InvalidParameter):
        simulate_dynamics(rr.model, f, q0, v0, duration=1.0, dt=0.0)
    with pytest.raises(InvalidParameter):
        simulate_dynamics(rr.model, f, q0, v0, duration=-1.0, dt=0.1)
    with pytest.raises(InvalidParameter):
        simulate_dynamics(rr.model, f, q0, v0, duration=1.0, dt=0.1, options=RunOptions(record_every=0))
    with pytest.raises(ShapeError):
        simulate_dynamics(rr.model, f, q0[:-1], v0, duration=1.0, dt=0.1)
    with pytest.raises(InvalidParameter):
        simulate_dynamics(rr.model, f, q0, np.full(rr.model.nv, np.nan), duration=1.0, dt=0.1)


def test_rk4_step_single(rr):
    """A free body at constant velocity: one step is exact (u_dot = v, exp map)."""
    q0 = rr.neutral()
    v = np.array([0.3, -0.1, 0.5, 0.0, 0.0])
    zero = np.zeros(rr.model.nv)
    q1, v1, _ = rk4_step(rr.model, lambda t, q, vv, x: (zero, EMPTY), 0.0, q0, v, EMPTY, 0.2)
    np.testing.assert_allclose(q1, pin.integrate(rr.model, q0, 0.2 * v), atol=1e-15)
    np.testing.assert_allclose(v1, v)


def test_metrics():
    t = np.linspace(0.0, 2.0, 2001)
    y = np.stack([np.cos(t), np.sin(t)], axis=1)  # unit norm
    assert abs(integral_norm(t, y) - 2.0) < 1e-12
    assert abs(path_metric(t, y, 0.5 * y) - 1.0) < 1e-12
    err = np.exp(-t)
    assert abs(settling_time(t, err, np.exp(-1.0)) - 1.0) < 2e-3
    assert settling_time(t, np.ones_like(t), 0.5) == float("inf")
    with pytest.raises(InvalidParameter):
        settling_time(t, err, 0.0)
    with pytest.raises(ShapeError):
        integral_norm(t, y[:-1])
