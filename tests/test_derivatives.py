"""Analytic GJM derivatives (smm.jacobians.derivatives) against central finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_state

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.jacobians import generalized_jacobian_derivative, generalized_jacobian_dot, sigma_min_derivative

H = 1e-6


def _fd_along(robot, q, v, task):
    """Central difference of the GJM along q_dot = v (Pinocchio's integrate on the manifold)."""
    qp = pin.integrate(robot.model, q, H * v)
    qm = pin.integrate(robot.model, q, -H * v)
    Jp = smm.generalized_jacobian(robot, qp, task=task)
    Jm = smm.generalized_jacobian(robot, qm, task=task)
    return (Jp - Jm) / (2 * H)


def _arm_unit(robot, l):
    v = np.zeros(robot.nv)
    v[robot.n_base_v + l] = 1.0
    return v


@pytest.mark.parametrize("task", ["position", "pose"])
def test_derivative_matches_finite_differences_on_every_model(models, task):
    rng = np.random.default_rng(11)
    for name, robot in models.items():
        if robot.n_arm == 0:
            continue
        q, _ = random_state(robot, rng)
        D = generalized_jacobian_derivative(robot, q, task=task)
        m = len(smm.jacobians.task_rows(robot, task))
        assert D.shape == (m, robot.n_arm, robot.n_arm), name
        fd = np.stack([_fd_along(robot, q, _arm_unit(robot, l), task) for l in range(robot.n_arm)], axis=-1)
        scale = max(1.0, float(np.abs(fd).max()))
        assert np.abs(D - fd).max() < 1e-7 * scale, (name, np.abs(D - fd).max())


def test_dot_along_a_general_motion_including_base_rotation(models):
    rng = np.random.default_rng(12)
    for name, robot in models.items():
        if robot.n_arm == 0:
            continue
        q, v = random_state(robot, rng)
        Jd = generalized_jacobian_dot(robot, q, v)
        fd = _fd_along(robot, q, v, "position")
        assert np.abs(Jd - fd).max() < 1e-7 * max(1.0, float(np.abs(fd).max())), name


def test_dot_with_base_at_rest_is_the_derivative_contracted_with_the_rates(models):
    robot = models["ur5_on_satellite"]
    rng = np.random.default_rng(13)
    q, _ = random_state(robot, rng)
    rates = rng.normal(size=robot.n_arm)
    v = np.zeros(robot.nv)
    v[robot.n_base_v :] = rates
    D = generalized_jacobian_derivative(robot, q)
    assert np.allclose(generalized_jacobian_dot(robot, q, v), D @ rates, atol=1e-13, rtol=0)


def test_batch_equals_single_configurations(models):
    robot = models["titus_elbow"]
    rng = np.random.default_rng(14)
    Q = np.stack([random_state(robot, rng)[0] for _ in range(5)])
    D = generalized_jacobian_derivative(robot, Q)
    assert D.shape == (5, 3, 3, 3)
    for i in range(5):
        assert np.array_equal(D[i], generalized_jacobian_derivative(robot, Q[i]))


def test_sigma_min_gradient_matches_finite_differences(models):
    rng = np.random.default_rng(15)
    for name in ("titus_rr", "titus_rrr", "titus_elbow", "ur5_on_satellite"):
        robot = models[name]
        q, _ = random_state(robot, rng)
        s, g = sigma_min_derivative(robot, q)
        J = smm.generalized_jacobian(robot, q)
        assert s == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1], abs=1e-14)
        fd = np.empty(robot.n_arm)
        for l in range(robot.n_arm):
            v = _arm_unit(robot, l)
            sp = np.linalg.svd(smm.generalized_jacobian(robot, pin.integrate(robot.model, q, H * v)), compute_uv=False)
            sm = np.linalg.svd(smm.generalized_jacobian(robot, pin.integrate(robot.model, q, -H * v)), compute_uv=False)
            fd[l] = (sp[-1] - sm[-1]) / (2 * H)
        assert np.abs(g - fd).max() < 1e-7, (name, g, fd)


def test_bad_arguments_are_named_errors(models):
    robot = models["titus_rr"]
    q = robot.neutral()
    with pytest.raises(ShapeError):
        generalized_jacobian_derivative(robot, q[:-1])
    with pytest.raises(ShapeError):
        generalized_jacobian_dot(robot, q, np.zeros(robot.nv + 1))
    with pytest.raises(ShapeError):
        generalized_jacobian_dot(robot, np.stack([q, q]), np.zeros(robot.nv))
    with pytest.raises(InvalidParameter):
        generalized_jacobian_dot(robot, q, np.full(robot.nv, np.nan))
    with pytest.raises(InvalidParameter):
        generalized_jacobian_derivative(robot, q, task="orientation")
    with pytest.raises(ShapeError):
        sigma_min_derivative(robot, np.stack([q, q]))


def test_closed_form_and_time_variation_derivatives_agree(models):
    """Two derivations: n Pinocchio time variations against one pass and the subtree closed forms."""
    from smm_dynamics.jacobians.derivatives import _tree_masks, arm_derivatives

    rng = np.random.default_rng(16)
    for name, robot in models.items():
        if robot.n_arm == 0 or _tree_masks(robot) is None:
            continue
        Q = np.stack([random_state(robot, rng)[0] for _ in range(6)])
        for task in ("position", "pose"):
            tv = arm_derivatives(robot, Q, task)
            cf = arm_derivatives(robot, Q, task, method="closed-form")
            for a, b in zip(tv, cf, strict=True):
                assert np.abs(a - b).max() < 1e-11 * max(1.0, float(np.abs(a).max())), name


@pytest.mark.parametrize(
    ("name", "columns", "frame"),
    [
        ("ur5_on_satellite", None, None),
        ("titus_rr", None, None),  # planar base
        ("titus_rp", None, None),  # prismatic joint
        ("titus_rrp", None, None),
        ("dual_ur5_on_satellite", range(6, 12), "right_tool0"),  # one arm of two, the other held
        ("dual_ur5_on_satellite", range(6), "left_tool0"),
    ],
)
def test_closed_form_frame_jacobian_partials_equal_pinocchio_time_variations(name, columns, frame):
    """arm_rate_derivatives (dJ from J itself) against stack_derivatives (getFrameJacobianTimeVariation)."""
    from smm_dynamics.jacobians.derivatives import arm_rate_derivatives, stack_derivatives
    from smm_dynamics.model.space_manipulator import frame_id

    robot = smm.load(name)
    cols = np.arange(robot.n_arm) if columns is None else np.array(list(columns))
    lo, hi = robot.joint_limits
    th = np.clip(np.random.default_rng(1).uniform(-2.5, 2.5, (40, robot.n_arm)), lo, hi)
    Q = np.repeat(robot.neutral()[None], len(th), axis=0)
    Q[:, robot.n_base_q :] = th
    fid = None if frame is None else frame_id(robot.model, frame)
    V = np.zeros((len(cols), robot.nv))
    V[np.arange(len(cols)), robot.n_base_v + cols] = 1.0
    ref = stack_derivatives(robot, Q, V, "position", frame=fid)
    new = arm_rate_derivatives(robot, Q, cols, fid)
    for a, b in zip(ref[:3], new[:3], strict=True):  # A, J, dA: the same Pinocchio calls
        assert np.array_equal(a, b)
    assert np.abs(ref[3]).max() > 0.1
    np.testing.assert_allclose(new[3], ref[3], rtol=0, atol=1e-13)


def test_derivatives_do_not_depend_on_the_threads_buffer_history():
    """computeCentroidalMapTimeVariation keeps state from earlier calls with a base velocity: a fresh buffer is used."""
    from smm_dynamics._work import buffer
    from smm_dynamics.jacobians.derivatives import arm_rate_derivatives
    from smm_dynamics.workspace.kinematics import configurations

    for name in ("titus_rp", "ur5_on_satellite"):
        robot = smm.load(name)
        Q = configurations(robot, np.full((3, robot.n_arm), 0.5))
        ref = generalized_jacobian_derivative(robot, Q[0]), arm_rate_derivatives(robot, Q)[2]
        shared = buffer(robot, None)
        v = np.random.default_rng(2).normal(size=robot.nv)  # base velocity included
        pin.computeAllTerms(robot.model, shared, Q[1], v)
        pin.computeCentroidalMapTimeVariation(robot.model, shared, Q[2], v)
        assert np.array_equal(generalized_jacobian_derivative(robot, Q[0]), ref[0])
        assert np.array_equal(arm_rate_derivatives(robot, Q)[2], ref[1])


def test_a_used_caller_buffer_gives_the_same_derivatives():
    """data= after smm.momentum on that buffer (computeCentroidalMomentum state): same derivative, dot and gradient."""
    robot = smm.load("ur5_on_satellite")
    q = robot.neutral()
    q[robot.n_base_q :] = 0.5
    v = np.random.default_rng(0).normal(size=robot.nv)
    ref = (generalized_jacobian_derivative(robot, q), generalized_jacobian_dot(robot, q, v))
    ref += (sigma_min_derivative(robot, q),)
    d = robot.create_data()
    smm.momentum(robot, q, v, data=d)
    assert np.array_equal(generalized_jacobian_derivative(robot, q, data=d), ref[0])
    assert np.array_equal(generalized_jacobian_dot(robot, q, v, data=d), ref[1])
    s, g = sigma_min_derivative(robot, q, data=d)
    assert s == ref[2][0] and np.array_equal(g, ref[2][1])
