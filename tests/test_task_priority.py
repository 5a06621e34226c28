"""Task priority (Titus 1998, Eqs. 233-249) and the SR inverse (App. D.1)."""

from __future__ import annotations

import chains
import numpy as np
import pytest
from test_jacobians import ee_velocity, random_q

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.jacobians import (
    sr_inverse,
    task_priority,
    task_priority_normaliser,
    task_priority_rates,
)
from smm_dynamics.model.loader import load_string
from smm_dynamics.singularity import SearchSettings, find_dynamic_singularities


@pytest.fixture(scope="module")
def robots():
    return {name: smm.load(name) for name in ("titus_rr", "titus_rrr", "ur5_on_satellite")}


# --------------------------------------------------------------------------- task priority


@pytest.mark.parametrize("name", ["titus_rr", "titus_rrr", "ur5_on_satellite"])
def test_task_priority_eq_236(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(18)
    nrm = task_priority_normaliser(robot, samples=128)
    Q = random_q(robot, rng, 4)
    tp = task_priority(robot, Q, normaliser=nrm)
    k = 1 if robot.planar else 3
    R_dot = rng.normal(size=(4, tp.J1.shape[1]))
    stacked = task_priority_rates(tp, R_dot)  # batch: per-configuration k of Eq. 249
    for i, q in enumerate(Q):
        single = task_priority(robot, q, normaliser=nrm)
        for a, b in zip(single[:3], (tp.J1[i], tp.J2[i], tp.J2_hat[i]), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-12)
        for a, b in zip(task_priority_rates(single, R_dot[i]), stacked, strict=True):
            np.testing.assert_allclose(a, b[i], atol=1e-12)
        assert 0.0 <= single.k <= 1.0 and single.k == pytest.approx(min(1.0, single.sigma_min_J2_hat / nrm))
        assert single.sigma_min_J2_hat > 1e-3  # away from dynamic singularities
        r_dot = rng.normal(size=single.J1.shape[0])
        rates = task_priority_rates(single, r_dot, k=1.0)
        np.testing.assert_allclose(single.J1 @ rates.q_dot, r_dot, atol=1e-10)
        np.testing.assert_allclose(single.J2 @ rates.q_dot, 0.0, atol=1e-9)
        np.testing.assert_allclose(single.J1 @ rates.q_dot_2, 0.0, atol=1e-10)  # null space of J1
        # J2 q_dot is the system angular momentum (world axes) with zero linear momentum
        qd = rng.normal(size=k + robot.n_arm)
        M = smm.mass_matrix(robot, q)
        nl = robot.n_base_v - k
        v = np.concatenate([-np.linalg.solve(M[:nl, :nl], M[:nl, nl:] @ qd), qd])
        h = smm.momentum(robot, q, v)
        np.testing.assert_allclose(h.linear, 0.0, atol=1e-10)
        np.testing.assert_allclose(single.J2 @ qd, h.angular[2:] if robot.planar else h.angular, atol=1e-10)
        np.testing.assert_allclose(single.J1 @ qd, ee_velocity(robot, q, v, "position"), atol=1e-10)


def test_scale_factor_reduces_momentum_monotonically(robots):
    """Eqs. 239-248: |h(k)|^2 = |(U - A^#A) x|^2 + (1 - k)^2 |A^#A x|^2, decreasing on [0, 1]."""
    robot = robots["ur5_on_satellite"]
    rng = np.random.default_rng(19)
    for q in random_q(robot, rng, 3):
        tp = task_priority(robot, q, normaliser=1.0)
        r_dot = rng.normal(size=3)
        ks = np.linspace(0, 1, 11)
        hs = np.array([np.linalg.norm(tp.J2 @ task_priority_rates(tp, r_dot, k=k).q_dot) for k in ks])
        assert (np.diff(hs) < 0).all()
        assert hs[-1] < 1e-9 * hs[0]
        x = tp.J2 @ np.linalg.pinv(tp.J1) @ r_dot
        np.testing.assert_allclose(hs, (1 - ks) * np.linalg.norm(x), rtol=1e-9, atol=1e-9)  # A^#A = U: full rank J2_hat
        for k in ks:
            rates = task_priority_rates(tp, r_dot, k=k)
            np.testing.assert_allclose(tp.J1 @ rates.q_dot, r_dot, atol=1e-10)  # task one unaffected


def test_scale_factor_near_dynamic_singularity(robots):
    """Planar titus_rr at a dynamic singularity: k (Eq. 249) vanishes, and |h(k)| is still non-increasing."""
    robot = robots["titus_rr"]
    nrm = task_priority_normaliser(robot, samples=256)
    q_sing = find_dynamic_singularities(robot, SearchSettings(samples=200, candidates=1)).configurations[0]
    tp = task_priority(robot, q_sing, normaliser=nrm)
    assert tp.sigma_min_J2_hat < 1e-6 and tp.k < 1e-6
    r_dot = np.array([0.3, -0.2])
    hs = [np.linalg.norm(tp.J2 @ task_priority_rates(tp, r_dot, k=k).q_dot) for k in np.linspace(0, 1, 6)]
    assert (np.diff(hs) <= 1e-9 * hs[0]).all()
    q = robot.configuration(None, None, [0.3, 1.5])
    tp = task_priority(robot, q, normaliser=nrm)
    assert 0.1 < tp.k <= 1.0
    with pytest.raises(InvalidParameter):
        task_priority_rates(tp, [1.0, 0.0], k=1.5)
    with pytest.raises(ShapeError):
        task_priority_rates(tp, [1.0, 0.0, 0.0])
    with pytest.raises(InvalidParameter, match="r_dot"):
        task_priority_rates(tp, [1.0, np.nan])


@pytest.mark.parametrize("case", ["chain4_pose", "titus_rr_pose"])
def test_scale_factor_eqs_245_248_with_rank_deficient_j2_hat(robots, case):
    """Eqs. 245-248 where J2_hat has lower rank than J2 (a pose task leaves J1 little or no null space).

    ``h(k) = (U - A^# A) x + (1 - k) A^# A x`` with ``x = J2 J1^# r_dot`` and ``A^# A`` the projector
    on the range of J2_hat: |h| decreases with k but not to zero. A random 4-joint chain with a pose
    task has a one-dimensional null space of J1 (rank(J2_hat) = 1 of 3); planar titus_rr with a pose
    task has none (J2_hat = 0 up to rounding, which must not be inverted: task one stays exact).
    """
    rng = np.random.default_rng(200)
    if case == "chain4_pose":
        robot = load_string(chains.random_chain_urdf(rng, 4), ee_frame="ee", name="chain4")
        rank = 1
    else:
        robot = robots["titus_rr"]
        rank = 0
    nrm = task_priority_normaliser(robot, task="pose", samples=32) if rank else 1.0
    for q in random_q(robot, rng, 3):
        tp = task_priority(robot, q, task="pose", normaliser=nrm)
        scale = np.linalg.svd(tp.J2, compute_uv=False)[0]
        U, sv, _ = np.linalg.svd(tp.J2_hat)
        assert (sv[:rank] > 1e-2 * scale).all() and (sv[rank:] < 1e-12 * scale).all()
        Pi = U[:, :rank] @ U[:, :rank].T  # A^# A = J2_hat J2_hat^#, with A = J2_hat^# (Eq. 244)
        r_dot = rng.normal(size=tp.J1.shape[0])
        x = tp.J2 @ np.linalg.pinv(tp.J1) @ r_dot  # Eq. 243
        if rank:
            assert np.linalg.norm(Pi @ x) > 1e-2 * np.linalg.norm(x)
            assert np.linalg.norm(x - Pi @ x) > 1e-2 * np.linalg.norm(x)
        hs = []
        for k in np.linspace(0.0, 1.0, 6):
            rates = task_priority_rates(tp, r_dot, k=k)
            h = tp.J2 @ rates.q_dot
            np.testing.assert_allclose(h, x - k * Pi @ x, rtol=0, atol=1e-9 * np.linalg.norm(x))  # Eq. 245
            expected = np.linalg.norm(x - Pi @ x) ** 2 + (1 - k) ** 2 * np.linalg.norm(Pi @ x) ** 2  # Eq. 248
            assert np.linalg.norm(h) ** 2 == pytest.approx(expected, rel=1e-9)
            np.testing.assert_allclose(tp.J1 @ rates.q_dot, r_dot, atol=1e-10)  # task one exact
            assert np.linalg.norm(rates.q_dot_2) < 1e3 * np.linalg.norm(rates.q_dot_1)  # no inverted noise
            hs.append(np.linalg.norm(h))
        if rank:
            assert (np.diff(hs) < 0).all() and hs[-1] > 1e-2 * hs[0]
        else:
            np.testing.assert_allclose(hs, hs[0], rtol=1e-12)  # nothing left to reduce the momentum with


def test_sr_inverse_appendix_d1_example():
    """Eqs. 331-339: the SR inverse of the singular two-link Jacobian maps r_dot = x to zero joint rates."""
    J = np.array([[0.0, 0.0], [2.0, 1.0]])
    Js = sr_inverse(J, 0.01)
    np.testing.assert_allclose(Js @ np.array([1.0, 0.0]), [0.0, 0.0], atol=1e-15)  # Eq. 339
    s = np.sqrt(5.0)
    np.testing.assert_allclose(Js @ np.array([0.0, 1.0]), np.array([2.0, 1.0]) / s * (s / (5.0 + 0.01)), rtol=1e-12)
    A = np.random.default_rng(40).normal(size=(3, 5))
    np.testing.assert_allclose(sr_inverse(A, 0.0), np.linalg.pinv(A), atol=1e-12)
    assert np.linalg.norm(sr_inverse(A, 0.01)) < np.linalg.norm(np.linalg.pinv(A))
    np.testing.assert_allclose(sr_inverse(np.stack([A, 2 * A]), 0.0)[1], np.linalg.pinv(2 * A), atol=1e-12)
    with pytest.raises(InvalidParameter):
        sr_inverse(A, -1.0)


def test_task_priority_sr_damping_bounds_rates_near_singularity(robots):
    robot = robots["titus_rr"]
    q = find_dynamic_singularities(robot, SearchSettings(samples=200, candidates=1)).configurations[0]
    q[robot.n_base_q + 1] += 1e-4  # just off the singular curve
    tp = task_priority(robot, q, normaliser=1.0)
    r_dot = np.array([0.3, -0.2])
    plain = task_priority_rates(tp, r_dot, k=1.0)
    damped = task_priority_rates(tp, r_dot, k=1.0, damping=0.01)
    sigma = tp.sigma_min_J2_hat  # J2_hat is 1 x 3 (planar): one singular value
    ratio = np.linalg.norm(plain.q_dot_2) / np.linalg.norm(damped.q_dot_2)
    assert ratio == pytest.approx((sigma**2 + 0.01) / sigma**2, rel=1e-9)  # Eq. 330 vs Eq. 328
    assert ratio > 10 and np.linalg.norm(plain.q_dot_2) > 1e3
    np.testing.assert_allclose(tp.J1 @ damped.q_dot, r_dot, atol=1e-9)  # task one still exact


# --------------------------------------------------------------------------- extreme finite input


@pytest.mark.parametrize("name", ["titus_rr", "ur5_on_satellite"])
def test_task_priority_ignores_the_base_position(robots, name):
    """A base beyond FAR, up to 1e300 m away (once a raw LinAlgError), gives the matrices at the origin bit for bit."""
    robot = robots[name]
    q0 = random_q(robot, np.random.default_rng(3))
    npos = robot.n_base_v - (1 if robot.planar else 3)
    q0[:npos] = 0.0
    ref = task_priority(robot, q0, normaliser=1.0)
    for x in (1e300, -1e300, 3e200, 1e155, -1e4, 1e-300):
        q = q0.copy()
        q[:npos] = x
        tp = task_priority(robot, q, normaliser=1.0)
        for a, b in zip(tp, ref, strict=True):
            assert np.array_equal(a, b)
    # the plain computation at an ordinary base position (not moved) agrees: the translation is exact
    q = q0.copy()
    q[:npos] = 1.7
    np.testing.assert_allclose(
        task_priority(robot, q, normaliser=1.0).J1[: robot.n_base_v - npos],
        smm.attitude_controlled_jacobian(robot, q)[: robot.n_base_v - npos],
        rtol=1e-12,
        atol=1e-12,
    )


def test_task_priority_refuses_an_overflowing_prismatic_joint():
    """A prismatic joint 1e155 m out overflows the momentum map: a named error naming q (was a raw LinAlgError)."""
    robot = smm.load("titus_rrp")
    q = robot.neutral()
    q[-1] = 1e155
    with pytest.raises(InvalidParameter, match=r"invalid q=.*non-finite task-priority matrices"):
        task_priority(robot, q, normaliser=1.0)
    Q = np.tile(robot.neutral(), (3, 1))
    Q[2, -1] = 1e300
    with pytest.raises(InvalidParameter, match=r"invalid q\[2\]="):
        task_priority(robot, Q, normaliser=1.0)
    q[-1] = 1e100  # large but representable: finite matrices
    assert all(np.isfinite(np.asarray(x)).all() for x in task_priority(robot, q, normaliser=1.0))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the overflows that the named errors report
def test_sr_inverse_and_rates_at_extreme_scales():
    """Huge singular values invert to 1 / sigma (sigma^2 would overflow); NaN or overflowing rates are named."""
    J = np.eye(3, 6) * 1e300
    np.testing.assert_allclose(sr_inverse(J), np.eye(6, 3) * 1e-300, rtol=1e-15)
    np.testing.assert_allclose(sr_inverse(np.eye(3, 6) * 2.0), np.eye(6, 3) * 2.0 / 4.01, rtol=1e-15)
    with pytest.raises(InvalidParameter, match="invalid J="):
        sr_inverse(np.full((3, 6), np.nan))
    with pytest.raises(InvalidParameter, match="inverse overflows"):
        sr_inverse(np.eye(3, 6) * 1e-320, damping=0.0)
    tp = smm.jacobians.TaskPriority(J, J, J, 0.0, 0.5)
    rates = task_priority_rates(tp, np.ones(3))
    np.testing.assert_allclose(rates.q_dot_1, np.r_[np.ones(3), np.zeros(3)] * 1e-300, rtol=1e-15)
    with pytest.raises(InvalidParameter, match=r"invalid tp\.J2="):
        task_priority_rates(tp._replace(J2=np.full((3, 6), np.inf)), np.ones(3))
    T = np.eye(3, 6) * 1e-320
    tiny = smm.jacobians.TaskPriority(T, T, T, 0.0, 0.5)  # its pseudoinverse, 1e320, overflows
    with pytest.raises(InvalidParameter, match=r"invalid r_dot=.*beyond the double range"):
        task_priority_rates(tiny, np.ones(3))
