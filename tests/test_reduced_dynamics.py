"""Tests of smm_dynamics.jacobians.reduced: Titus 1998, Appendix B.2 (Eqs. 297-305) and B.3 (passivity)."""

from __future__ import annotations

import chains
import numpy as np
import pinocchio as pin
import pytest

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, ShapeError, SMMError
from smm_dynamics.jacobians import attitude_controlled_reduced_dynamics, free_floating_velocity, reduced_dynamics
from smm_dynamics.jacobians.reduced import _attitude_controlled_velocity
from smm_dynamics.model.loader import load_string
from smm_dynamics.momentum import Momentum

BUNDLED = ["titus_rr", "titus_rrp", "titus_elbow", "ur5_on_satellite", "panda_on_satellite"]
CHAINS = ["chain3", "chain6"]  # random serial chains (revolute and prismatic joints, random axes and inertias)
NAMES = BUNDLED + CHAINS


@pytest.fixture(scope="module")
def robots():
    out = {name: smm.load(name) for name in BUNDLED}
    for name, seed, n in (("chain3", 300, 3), ("chain6", 301, 6)):
        text = chains.random_chain_urdf(np.random.default_rng(seed), n)
        out[name] = load_string(text, ee_frame="ee", name=name)
    return out


def random_q(robot, rng):
    lo, hi = robot.joint_limits
    arm = rng.uniform(np.maximum(lo, -2.5), np.minimum(hi, 2.5))
    if robot.planar:
        return robot.configuration(rng.normal(size=2), rng.uniform(-np.pi, np.pi), arm)
    quat = rng.normal(size=4)
    return robot.configuration(rng.normal(size=3), quat / np.linalg.norm(quat), arm)


@pytest.mark.parametrize("name", NAMES)
def test_reduced_mass_matrix_spd_and_energy(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(21)
    for _ in range(3):
        q = random_q(robot, rng)
        th = rng.normal(size=robot.n_arm)
        Mt, ct = reduced_dynamics(robot, q, th)
        assert Mt.shape == (robot.n_arm, robot.n_arm) and ct.shape == (robot.n_arm,)
        np.testing.assert_array_equal(Mt, Mt.T)
        assert np.linalg.eigvalsh(Mt).min() > 0
        # Eq. 308: 1/2 th' M~ th = full kinetic energy of the free-floating motion
        v = free_floating_velocity(robot, q, th)
        assert 0.5 * th @ Mt @ th == pytest.approx(smm.kinetic_energy(robot, q, v), rel=1e-12)
        # M~ is the Schur complement (Eq. 304): never larger than the fixed-base arm inertia
        M = smm.mass_matrix(robot, q)
        nb = robot.n_base_v
        assert np.linalg.eigvalsh(M[nb:, nb:] - Mt).min() > -1e-10


@pytest.mark.parametrize("name", NAMES)
def test_reduced_dynamics_reproduce_forward_dynamics(robots, name):
    """Eq. 303: M~ th_dd + c~ = tau for the accelerations of the full model with no base wrench."""
    robot = robots[name]
    rng = np.random.default_rng(22)
    for mom in (None, Momentum(rng.normal(size=3), rng.normal(size=3))):
        q = random_q(robot, rng)
        th = rng.normal(size=robot.n_arm)
        if mom is not None and robot.planar:
            mom = Momentum(np.array([*mom.linear[:2], 0.0]), np.array([0.0, 0.0, mom.angular[2]]))
        Mt, ct = reduced_dynamics(robot, q, th, momentum=mom)
        v = free_floating_velocity(robot, q, th, momentum=mom)
        tau = np.zeros(robot.nv)
        tau[robot.n_base_v :] = rng.normal(size=robot.n_arm) * 3
        a = smm.forward_dynamics(robot, q, v, tau)
        np.testing.assert_allclose(Mt @ a[robot.n_base_v :] + ct, tau[robot.n_base_v :], atol=1e-10)


@pytest.mark.parametrize("name", ["titus_rr", "ur5_on_satellite"])
def test_eq_305_matrix_form_equals_c_tilde(robots, name):
    """Eq. 305 with Pinocchio's Coriolis matrix C(q, v): C~ th_dot equals c~."""
    robot = robots[name]
    rng = np.random.default_rng(23)
    q = random_q(robot, rng)
    th = rng.normal(size=robot.n_arm)
    v = free_floating_velocity(robot, q, th)
    data = robot.create_data()
    M = pin.crba(robot.model, data, q)
    C = pin.computeCoriolisMatrix(robot.model, data, q, v).copy()
    n1 = robot.n_base_v
    M11, M12, M21, M22 = M[:n1, :n1], M[:n1, n1:], M[n1:, :n1], M[n1:, n1:]
    C11, C12, C21, C22 = C[:n1, :n1], C[:n1, n1:], C[n1:, :n1], C[n1:, n1:]
    iM11 = np.linalg.inv(M11)
    Ct = C22 - M21 @ iM11 @ C12 - (C21 - M21 @ iM11 @ C11) @ iM11 @ M12
    Mt, ct = reduced_dynamics(robot, q, th)
    np.testing.assert_allclose(Mt, M22 - M21 @ iM11 @ M12, atol=1e-10)
    np.testing.assert_allclose(Ct @ th, ct, atol=1e-10)


def _mtilde_rate(robot, q, v, fn, *args, h=1e-6):
    """d M~/dt along the motion with velocity v, by central differences on the configuration manifold."""
    qp = pin.integrate(robot.model, q, v * h)
    qm = pin.integrate(robot.model, q, -v * h)
    return (fn(robot, qp, *args).M_tilde - fn(robot, qm, *args).M_tilde) / (2 * h)


@pytest.mark.parametrize("name", NAMES)
def test_passivity_appendix_b3(robots, name):
    """Eq. 323: th' (dM~/dt - 2 C~) th = 0, i.e. th' dM~/dt th = 2 th' c~."""
    robot = robots[name]
    rng = np.random.default_rng(24)
    for _ in range(3):
        q = random_q(robot, rng)
        th = rng.normal(size=robot.n_arm)
        v = free_floating_velocity(robot, q, th)
        _, ct = reduced_dynamics(robot, q, th)
        rhs = 2 * th @ ct
        assert abs(rhs) > 1e-3  # non-trivial
        # central differences: the mismatch is the O(h^2) truncation error, shrinking 100x per 10x in h
        err = [abs(th @ _mtilde_rate(robot, q, v, reduced_dynamics, th, h=h) @ th - rhs) for h in (1e-3, 1e-4)]
        assert err[1] < 1e-6 * abs(rhs)
        assert err[1] < 0.012 * err[0] or err[0] < 1e-9 * abs(rhs)


@pytest.mark.parametrize("name", ["titus_rr", "titus_elbow", "ur5_on_satellite"])
def test_attitude_controlled_reduction(robots, name):
    """Base translation eliminated by zero linear momentum; q2 = [omega_B, theta]."""
    robot = robots[name]
    rng = np.random.default_rng(25)
    k = 1 if robot.planar else 3
    nl = robot.n_base_v - k
    for _ in range(2):
        q = random_q(robot, rng)
        rates = rng.normal(size=k + robot.n_arm)
        Mt, ct = attitude_controlled_reduced_dynamics(robot, q, rates)
        assert Mt.shape == (k + robot.n_arm,) * 2
        assert np.linalg.eigvalsh(Mt).min() > 0
        v = _attitude_controlled_velocity(robot, q[None], rates[None])[0]
        h = smm.momentum(robot, q, v)
        np.testing.assert_allclose(h.linear, 0.0, atol=1e-10)
        assert 0.5 * rates @ Mt @ rates == pytest.approx(smm.kinetic_energy(robot, q, v), rel=1e-12)
        # base torque and joint efforts -> accelerations of the full model
        tau = np.zeros(robot.nv)
        tau[nl:] = rng.normal(size=k + robot.n_arm) * 3
        a = smm.forward_dynamics(robot, q, v, tau)
        np.testing.assert_allclose(Mt @ a[nl:] + ct, tau[nl:], atol=1e-10)
        # passivity for the attitude-controlled reduction as well
        rhs = 2 * rates @ ct
        err = [
            abs(rates @ _mtilde_rate(robot, q, v, attitude_controlled_reduced_dynamics, rates, h=h) @ rates - rhs)
            for h in (1e-3, 1e-4)
        ]
        assert err[1] < 1e-6 * abs(rhs) and (err[1] < 0.012 * err[0] or err[0] < 1e-9 * abs(rhs))


def test_batch_equals_single(robots):
    rng = np.random.default_rng(26)
    for name in ("titus_rrp", "ur5_on_satellite"):
        robot = robots[name]
        Q = np.stack([random_q(robot, rng) for _ in range(4)])
        TH = rng.normal(size=(4, robot.n_arm))
        Mt, ct = reduced_dynamics(robot, Q, TH)
        for i in range(4):
            Ms, cs = reduced_dynamics(robot, Q[i], TH[i])
            np.testing.assert_allclose(Mt[i], Ms, atol=1e-13)
            np.testing.assert_allclose(ct[i], cs, atol=1e-13)
        k = 1 if robot.planar else 3
        R = rng.normal(size=(4, k + robot.n_arm))
        Mt, ct = attitude_controlled_reduced_dynamics(robot, Q, R)
        for i in range(4):
            Ms, cs = attitude_controlled_reduced_dynamics(robot, Q[i], R[i])
            np.testing.assert_allclose(Mt[i], Ms, atol=1e-13)
            np.testing.assert_allclose(ct[i], cs, atol=1e-13)


def test_bad_input(robots):
    robot = robots["titus_rr"]
    q = robot.neutral()
    with pytest.raises(ShapeError):
        reduced_dynamics(robot, q, [1.0])
    with pytest.raises(ShapeError):
        attitude_controlled_reduced_dynamics(robot, q, [1.0, 2.0])
    with pytest.raises(InvalidParameter):
        reduced_dynamics(robot, q, [1.0, np.nan])
    bad = q.copy()
    bad[2] = 0.5
    with pytest.raises(InvalidParameter):
        reduced_dynamics(robot, bad, [1.0, 2.0])
    # stacks: batch size mismatch and non-finite rows are named
    Q = np.tile(q, (3, 1))
    with pytest.raises(ShapeError, match=r"theta_dot.*\(3, 2\) or \(2,\)"):
        reduced_dynamics(robot, Q, np.zeros((2, 2)))
    with pytest.raises(ShapeError, match="rates"):
        attitude_controlled_reduced_dynamics(robot, Q, np.zeros((4, 3)))
    with pytest.raises(InvalidParameter, match=r"theta_dot\[2\]"):
        reduced_dynamics(robot, Q, [[0.0, 0.0], [0.0, 0.0], [np.inf, 0.0]])
    with pytest.raises(InvalidParameter, match=r"q\[1\]"):
        reduced_dynamics(robot, np.stack([q, bad]), [1.0, 2.0])
    with pytest.raises(SMMError):
        reduced_dynamics(robot, q, [1.0, 2.0], momentum=Momentum(np.zeros(3), np.full(3, np.nan)))
