"""Computed torque on the floating base, base reaction wrench, quaternion attitude and station keeping."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

import smm_dynamics as smm
from smm_dynamics.control.computed_torque import (
    Actuation,
    BaseController,
    base_reaction_wrench,
    computed_torque,
    coordinated_control,
    quaternion_error,
    quaternion_multiply,
)
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.sim.engine import rk4_step as _engine_step
from smm_dynamics.sim.plants import SMMPlant

ROBOT = smm.load("antonello2019_smm")
PLANT = SMMPlant(ROBOT, cluster=False)  # the rigid SMM without its wheels


def rk4_step(robot, q, v, tau, wrench, dt):
    """One engine step of ``M a + c = tau + J_B^T w`` with ``tau`` and ``w`` held."""
    q, v, _ = _engine_step(PLANT, 0.0, q, v, np.zeros(0), PLANT.input(tau=tau[6:], base_wrench=wrench), dt)
    return q, v


RNG = np.random.default_rng(2019)


def _random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    q = ROBOT.configuration(base_position=rng.normal(size=3), base_orientation=quat, arm=rng.uniform(-1.5, 1.5, 6))
    return q, rng.normal(size=ROBOT.nv) * 0.3, rng.normal(size=ROBOT.nv)


def _arm_momentum_world(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Spatial momentum of the arm bodies (not the base), world axes, about the world origin, [lin, ang]."""
    model, data = ROBOT.model, ROBOT.create_data()
    pin.forwardKinematics(model, data, q, v)
    h = pin.Force.Zero()
    for j in range(2, model.njoints):
        h += data.oMi[j].act(model.inertias[j] * data.v[j])
    return h.vector.copy()


def test_base_reaction_wrench_equals_minus_arm_momentum_rate() -> None:
    """Arm wrench on the base = -(rate of the arm's momentum) (the base pushes the arm), by central FD."""
    for _ in range(3):
        q, v, a = _random_state(RNG)
        eps = 1e-4
        qp = pin.integrate(ROBOT.model, q, v * eps + a * eps**2 / 2)
        qm = pin.integrate(ROBOT.model, q, -v * eps + a * eps**2 / 2)
        # v is a body velocity of the base: the base velocity at t +- eps in its own (moving) frame
        dh = (_arm_momentum_world(qp, v + a * eps) - _arm_momentum_world(qm, v - a * eps)) / (2 * eps)
        w_B = pin.Force(base_reaction_wrench(ROBOT, q, v, a))
        data = ROBOT.create_data()
        pin.forwardKinematics(ROBOT.model, data, q)
        w_W = data.oMi[1].act(w_B).vector
        np.testing.assert_allclose(w_W, -dh, rtol=1e-5, atol=1e-5 * np.abs(dh).max())


def test_base_reaction_matches_base_body_newton_euler() -> None:
    """Antonello et al., Eqs. 25-26: base body I a + v x* I v = (actuator wrench) + (arm reaction)."""
    q, v, a = _random_state(RNG)
    w_act = smm.inverse_dynamics(ROBOT, q, v, a)[:6]  # the wrench the base needs for this motion
    Ib = ROBOT.base_inertia
    vb = pin.Motion(v[:6])
    lhs = (Ib * pin.Motion(a[:6])).vector + vb.cross(Ib * vb).vector
    np.testing.assert_allclose(lhs, w_act + base_reaction_wrench(ROBOT, q, v, a), atol=1e-9)


def test_computed_torque_produces_the_wanted_joint_accelerations() -> None:
    q, v, _ = _random_state(RNG)
    th = RNG.normal(size=6)
    w = RNG.normal(size=6)
    tau, a = computed_torque(ROBOT, q, v, th, base_wrench=w)
    a_fd = smm.forward_dynamics(ROBOT, q, v, np.concatenate([np.zeros(6), tau]), w)
    np.testing.assert_allclose(a_fd, a, atol=1e-9)
    np.testing.assert_allclose(a_fd[6:], th, atol=1e-9)
    # Antonello et al.'s reading (base acceleration measured) gives the same torques
    tau2, _ = computed_torque(ROBOT, q, v, th, base_acceleration=a[:6])
    tau_w = smm.inverse_dynamics(ROBOT, q, v, a, w)[6:]
    np.testing.assert_allclose(tau2, tau_w, atol=1e-9)


def _simulate_ct(omega: np.ndarray, duration: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """Free-floating CT tracking of theta_d(t) = th0 + 0.2 sin(t); returns t, e, e0/ed0, momenta."""
    kp, kd = omega**2, 2 * omega
    quat = np.array([0.1, 0.2, 0.3, 0.927])
    q = ROBOT.configuration(base_position=[0.3, -0.2, 0.1], base_orientation=quat / np.linalg.norm(quat))
    th0 = np.array([0.2, 0.6, -1.0, 0.3, 0.4, -0.2])
    q[7:] = th0 + 0.05  # initial error -0.05 rad on every joint
    v = np.zeros(ROBOT.nv)
    ts, es, moms = [], [], []
    for k in range(round(duration / dt) + 1):
        t = k * dt
        thd, thd_dot, thd_ddot = th0 + 0.2 * np.sin(t), 0.2 * np.cos(t) * np.ones(6), -0.2 * np.sin(t) * np.ones(6)
        e, ed = thd - q[7:], thd_dot - v[6:]
        ts.append(t)
        es.append(e)
        moms.append(smm.momentum(ROBOT, q, v))
        tau, _ = computed_torque(ROBOT, q, v, thd_ddot + kd * ed + kp * e)
        q, v = rk4_step(ROBOT, q, v, np.concatenate([np.zeros(6), tau]), np.zeros(6), dt)
    return np.array(ts), np.array(es), np.array([-0.05, 0.2]), moms


def test_free_floating_computed_torque_error_decays_at_the_gain_rate() -> None:
    """Eq. 48 with K_p = omega^2, K_d = 2 omega: e(t) = (e0 + (ed0 + omega e0) t) exp(-omega t)."""
    omega = np.array([3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
    t, e, (e0, ed0), moms = _simulate_ct(omega, 1.5, 1e-3)
    exact = (e0 + (ed0 + omega * e0) * t[:, None]) * np.exp(-omega * t[:, None])
    # hold of the torque over 1 ms: deviation O(dt) relative to the initial error
    assert np.abs(e - exact).max() < 2e-3 * 0.2
    # decay rate: fit (A + B t) exp(-lambda t) per joint (A, B by linear least squares for each
    # lambda, lambda on a 0.01 1/s grid over [0.5, 20] 1/s, then refined); it recovers omega
    for i in range(6):

        def residual(lam: float, i: int = i) -> float:
            basis = np.column_stack([np.ones_like(t), t]) * np.exp(-lam * t)[:, None]
            coef = np.linalg.lstsq(basis, e[:, i], rcond=None)[0]
            return float(np.sum((basis @ coef - e[:, i]) ** 2))

        grid = np.arange(0.5, 20.0, 0.01)
        g = grid[np.argmin([residual(x) for x in grid])]
        lam = minimize_scalar(residual, bounds=(g - 0.01, g + 0.01), method="bounded").x
        assert lam == pytest.approx(omega[i], rel=0.01)
    # free floating: the momentum of the whole system is conserved (zero base wrench)
    lin = np.array([m.linear for m in moms])
    ang = np.array([m.angular for m in moms])
    assert np.abs(lin - lin[0]).max() < 1e-9 and np.abs(ang - ang[0]).max() < 1e-6


def test_quaternion_product_and_error_match_rotation_matrices() -> None:
    for _ in range(5):
        a, b = RNG.normal(size=4), RNG.normal(size=4)
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        Ra, Rb = pin.Quaternion(a).toRotationMatrix(), pin.Quaternion(b).toRotationMatrix()
        np.testing.assert_allclose(pin.Quaternion(quaternion_multiply(a, b)).toRotationMatrix(), Ra @ Rb, atol=1e-12)
        qe = quaternion_error(b, a)  # q_B = b, q_D = a
        assert qe[3] >= 0
        np.testing.assert_allclose(pin.Quaternion(qe).toRotationMatrix(), Ra.T @ Rb, atol=1e-12)
        angle = np.linalg.norm(pin.log3(Ra.T @ Rb))
        assert 2 * np.arcsin(np.linalg.norm(qe[:3])) == pytest.approx(angle, abs=1e-9)


def test_attitude_and_station_keeping_follow_the_isolated_base_laws() -> None:
    """Arm held at rest; base starts 30 deg about x and 5 cm off: compare with the scalar laws."""
    k1, k2, k11, k12 = 40.0, 25.0, 200.0, 300.0
    q = ROBOT.configuration(base_position=[0.05, 0.0, 0.0], arm=[0.2, 0.6, -1.0, 0.3, 0.4, -0.2])
    phi0 = np.radians(30.0)
    q[3:7] = [np.sin(phi0 / 2), 0.0, 0.0, np.cos(phi0 / 2)]
    ctrl = BaseController(k1, k2, k11, k12, orientation=(0, 0, 0, 1), position=(0, 0, 0))
    th_ref = q[7:].copy()
    v = np.zeros(ROBOT.nv)
    dt, T = 2e-3, 6.0
    ts, phis, xs = [], [], []
    for k in range(round(T / dt) + 1):
        ts.append(k * dt)
        phis.append(2 * np.arctan2(q[3], q[6]))
        xs.append(q[0])
        th_star = 100.0 * (th_ref - q[7:]) - 20.0 * v[6:]
        out = coordinated_control(ROBOT, q, v, th_star, ctrl)
        # feedforward identity: the command is the feedback minus the arm's reaction
        np.testing.assert_allclose(out.base_wrench, out.feedback - out.arm_reaction, atol=1e-8)
        q, v = rk4_step(ROBOT, q, v, np.concatenate([np.zeros(6), out.tau_arm]), out.base_wrench, dt)
    ts, phis, xs = np.array(ts), np.array(phis), np.array(xs)
    Ixx = ROBOT.base_inertia.inertia[0, 0]
    m = ROBOT.base_inertia.mass
    # rotation about a principal axis: I phi'' = -k1 sin(phi / 2) - k2 phi'
    ref = solve_ivp(
        lambda _t, y: [y[1], (-k1 * np.sin(y[0] / 2) - k2 * y[1]) / Ixx], (0, T), [phi0, 0.0],
        t_eval=ts, rtol=1e-10, atol=1e-12,
    )  # fmt: skip
    # the control is held over each 2 ms step: deviation 3.0e-4 rad measured (below 2e-4 at 1 ms)
    np.testing.assert_allclose(phis, ref.y[0], atol=4e-4)
    assert abs(phis[-1]) < 0.02 * phi0
    # station keeping: m x'' + k12 x' + k11 x = 0 in world axes
    lam = np.roots([m, k12, k11])
    c = np.linalg.solve(np.array([[1, 1], lam]), [0.05, 0.0])
    x_exact = np.real(c[0] * np.exp(lam[0] * ts) + c[1] * np.exp(lam[1] * ts))
    np.testing.assert_allclose(xs, x_exact, atol=5e-5)  # 2.5e-5 m measured (hold over 2 ms)


def test_bad_gains_and_planar_models_raise() -> None:
    q = ROBOT.neutral()
    with pytest.raises(InvalidParameter):
        BaseController(-1.0, 1.0).feedback(ROBOT, q, np.zeros(ROBOT.nv))
    planar = smm.load("titus_rr")
    with pytest.raises(InvalidParameter):
        BaseController().feedback(planar, planar.neutral(), np.zeros(planar.nv))


@pytest.mark.parametrize("force", [False, True])
def test_retarget_equals_computed_torque_for_another_wrench(force: bool) -> None:
    """ControlOutput.retarget (linearity of M a + c = [w; tau]) against a fresh computed_torque."""
    rng = np.random.default_rng(5)
    q, v, _ = _random_state(rng)
    th = rng.normal(size=6)
    ctrl = BaseController(2.0, 3.0, 4.0 if force else None, 5.0 if force else None)
    out = coordinated_control(ROBOT, q, v, th, ctrl, actuation=Actuation(force=force))
    w = rng.normal(size=6)
    tau, a = out.retarget(ROBOT, q, w)
    tau_ref, a_ref = computed_torque(ROBOT, q, v, th, base_wrench=w)
    np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a, a_ref, rtol=1e-9, atol=1e-9)
