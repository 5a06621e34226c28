"""Tests of smm_dynamics.jacobians: GJM, attitude- and base-controlled Jacobians, free-floating velocity."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, ShapeError, SMMError
from smm_dynamics.jacobians import (
    attitude_controlled_jacobian,
    base_controlled_jacobian,
    generalized_jacobian,
)

SPATIAL = ["ur5_on_satellite", "panda_on_satellite", "titus_elbow"]
PLANAR = ["titus_rr", "titus_rrr", "titus_rp", "titus_rrp"]


@pytest.fixture(scope="module")
def robots():
    return {name: smm.load(name) for name in SPATIAL + PLANAR}


def random_q(robot, rng, n=None):
    """Random configurations with non-identity base poses, (nq,) or (n, nq)."""
    if n is not None:
        return np.stack([random_q(robot, rng) for _ in range(n)])
    arm = rng.uniform(-2.5, 2.5, robot.n_arm)
    lo, hi = robot.joint_limits
    arm = np.clip(arm, np.maximum(lo, -2.5), np.minimum(hi, 2.5))
    if robot.planar:
        return robot.configuration(rng.normal(size=2), rng.uniform(-np.pi, np.pi), arm)
    quat = rng.normal(size=4)
    return robot.configuration(rng.normal(size=3), quat / np.linalg.norm(quat), arm)


def zero_momentum_velocity(robot, q, theta_dot):
    M = pin.crba(robot.model, robot.create_data(), q)
    nb = robot.n_base_v
    vb = -np.linalg.solve(M[:nb, :nb], M[:nb, nb:] @ theta_dot)
    return np.concatenate([vb, theta_dot])


def ee_velocity(robot, q, v, task):
    data = robot.create_data()
    pin.forwardKinematics(robot.model, data, q, v)
    tw = pin.getFrameVelocity(robot.model, data, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
    x = np.concatenate([tw.linear, tw.angular])
    if robot.planar:
        return x[[0, 1]] if task == "position" else x[[0, 1, 5]]
    return x[:3] if task == "position" else x


@pytest.mark.parametrize("name", SPATIAL + PLANAR)
@pytest.mark.parametrize("task", ["position", "pose"])
def test_gjm_gives_zero_momentum_ee_velocity(robots, name, task):
    robot = robots[name]
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = random_q(robot, rng)
        th = rng.normal(size=robot.n_arm)
        v = zero_momentum_velocity(robot, q, th)
        h = smm.momentum(robot, q, v)
        assert np.abs(h.linear).max() < 1e-10 and np.abs(h.angular).max() < 1e-10
        G = generalized_jacobian(robot, q, task=task)
        m = (2 if task == "position" else 3) if robot.planar else (3 if task == "position" else 6)
        assert G.shape == (m, robot.n_arm)
        np.testing.assert_allclose(G @ th, ee_velocity(robot, q, v, task), atol=1e-11)


@pytest.mark.parametrize("name", ["ur5_on_satellite", "titus_rrp", "titus_rr"])
def test_gjm_invariant_to_base_position_and_rotates_with_attitude(robots, name):
    """Eq. 125: J*(q) = blockdiag(R, R) J*_B(theta), independent of the base position."""
    robot = robots[name]
    rng = np.random.default_rng(2)
    arm = random_q(robot, rng)[robot.n_base_q :]
    q0 = robot.configuration(arm=arm)
    G0 = generalized_jacobian(robot, q0, task="pose")
    for _ in range(4):
        q = random_q(robot, rng)
        q[robot.n_base_q :] = arm
        R = robot.base_rotation(q)
        G = generalized_jacobian(robot, q, task="pose")
        if robot.planar:
            expected = G0.copy()
            expected[:2] = R[:2, :2] @ G0[:2]
        else:
            expected = np.vstack([R @ G0[:3], R @ G0[3:]])
        np.testing.assert_allclose(G, expected, atol=1e-12)
        # and pure base translation changes nothing
        q2 = q.copy()
        q2[:2] += rng.normal(size=2)
        np.testing.assert_allclose(generalized_jacobian(robot, q2, task="pose"), G, atol=1e-12)


@pytest.mark.parametrize("name", SPATIAL + PLANAR)
def test_batch_equals_single(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(3)
    Q = random_q(robot, rng, 5)
    for fn in (generalized_jacobian, attitude_controlled_jacobian, base_controlled_jacobian):
        for task in ("position", "pose"):
            B = fn(robot, Q, task=task)
            data = robot.create_data()
            S = np.stack([fn(robot, qi, task=task, data=data) for qi in Q])
            np.testing.assert_allclose(B, S, rtol=0, atol=1e-13)


def test_bad_input_raises(robots):
    robot = robots["ur5_on_satellite"]
    q = robot.neutral()
    with pytest.raises(ShapeError):
        generalized_jacobian(robot, q[:-1])
    with pytest.raises(ShapeError):
        generalized_jacobian(robot, np.zeros((2, 3, robot.nq)))
    with pytest.raises(InvalidParameter):
        generalized_jacobian(robot, q, task="orientation")
    bad = q.copy()
    bad[3:7] = [0.1, 0.0, 0.0, 0.5]
    with pytest.raises(InvalidParameter):
        generalized_jacobian(robot, bad)
    Q = np.stack([q, bad])
    with pytest.raises(SMMError):
        attitude_controlled_jacobian(robot, Q)
    nan = q.copy()
    nan[8] = np.nan
    with pytest.raises(InvalidParameter):
        base_controlled_jacobian(robot, nan)
    planar = robots["titus_rr"]
    qp = planar.neutral()
    qp[2:4] = [2.0, 0.0]
    with pytest.raises(InvalidParameter):
        generalized_jacobian(planar, qp)
