"""Reaction wheels: friction coast-down closed form, limits, Pinocchio tree cross-check, conservation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from smm_dynamics.actuators.reaction_wheels import ReactionWheelArray
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.sim import simulate_dynamics

RPM = 2 * np.pi / 60


def _pyramid(beta: float = np.deg2rad(54.0)) -> np.ndarray:
    """Four spin axes at ``beta`` from +z, azimuths 0, 90, 180, 270 deg, (3, 4)."""
    az = np.arange(4) * np.pi / 2
    return np.vstack([np.sin(beta) * np.cos(az), np.sin(beta) * np.sin(az), np.full(4, np.cos(beta))])


def _coast_ideal(t: np.ndarray, inertia: float, b: float, c: float, w0: float) -> np.ndarray:
    """Unpowered rotor with exact viscous + Coulomb friction: decays, then stops at t*."""
    if b == 0.0:
        return np.maximum(w0 - c * t / inertia, 0.0)
    return np.maximum((w0 + c / b) * np.exp(-b * t / inertia) - c / b, 0.0)


def _stop_time(inertia: float, b: float, c: float, w0: float) -> float:
    return inertia * w0 / c if b == 0.0 else inertia / b * np.log(1.0 + b * w0 / c)


def test_unpowered_wheels_coast_down_as_the_closed_form() -> None:
    inertia = np.array([0.042, 0.042, 0.02])
    b = np.array([2e-4, 0.0, 5e-4])
    c = np.array([4e-3, 4e-3, 0.0])
    eps = 1e-2
    rw = ReactionWheelArray(np.eye(3), inertia, 0.2, 500.0, b, c, stiction_band=eps)
    w0 = np.array([2500 * RPM, 50.0, 100.0])

    def rhs(t: float, w: np.ndarray) -> np.ndarray:
        return rw.speed_dot(np.zeros(3), w, np.zeros(3))

    events = [lambda t, w, i=i: w[i] - eps for i in range(2)]
    sol = solve_ivp(rhs, (0.0, 700.0), w0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True, events=events)
    assert sol.status == 0
    for i in range(2):
        t_star = _stop_time(inertia[i], b[i], c[i], w0[i])
        t_eps = sol.t_events[i][0]  # the rotor enters the stiction band
        # outside the band the regularised law is exact: the closed form holds to solver accuracy
        ts = np.linspace(0.0, t_eps, 9)
        np.testing.assert_allclose(sol.sol(ts)[i], _coast_ideal(ts, inertia[i], b[i], c[i], w0[i]), atol=1e-8 * w0[i])
        # it reaches eps as predicted, at most I eps / c before the ideal stop time
        early = inertia[i] * eps / c[i] if b[i] == 0 else inertia[i] / b[i] * np.log(1 + b[i] * eps / c[i])
        assert t_eps == pytest.approx(t_star - early, abs=1e-6)
        assert 0.0 < t_star - t_eps <= inertia[i] * eps / c[i] + 1e-9
        # inside the band: exponential with time constant I / (b + c / eps), never past zero
        tau = inertia[i] / (b[i] + c[i] / eps)
        later = t_eps + np.array([0.0, 0.5, 2.0, 10.0]) * tau
        np.testing.assert_allclose(sol.sol(later)[i], eps * np.exp(-(later - t_eps) / tau), atol=1e-10)
        assert abs(sol.sol(t_star)[i]) <= eps  # speed error at the ideal stop time below the band width
        assert np.all(sol.sol(np.linspace(t_eps, 700.0, 200))[i] >= -1e-9)  # no reversal (solver noise only)
    # pure viscous rotor: exponential, no stop
    ts = np.linspace(0.0, 700.0, 11)
    np.testing.assert_allclose(sol.sol(ts)[2], w0[2] * np.exp(-b[2] * ts / inertia[2]), rtol=1e-9)
    # friction opposes the spin: the mirrored run is the mirror image
    neg = solve_ivp(rhs, (0.0, 200.0), -w0, method="DOP853", rtol=1e-12, atol=1e-12)
    pos = solve_ivp(rhs, (0.0, 200.0), w0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=neg.t)
    np.testing.assert_allclose(neg.y, -pos.y, atol=1e-9)


def test_friction_law_outside_and_inside_the_band() -> None:
    rw = ReactionWheelArray(np.eye(3), 0.05, 0.1, 400.0, [1e-4, 0, 2e-4], [3e-3, 3e-3, 0], stiction_band=0.02)
    w = np.array([5.0, -7.0, 3.0])
    np.testing.assert_allclose(rw.friction_torque(w), [-(1e-4 * 5 + 3e-3), 3e-3, -6e-4], rtol=1e-15)
    np.testing.assert_allclose(rw.friction_torque(-w), -rw.friction_torque(w), rtol=1e-15)
    assert np.all(rw.friction_torque(np.zeros(3)) == 0.0)
    # linear inside the band, continuous at its edge
    np.testing.assert_allclose(rw.friction_torque([0.01, 0.01, 0.01]), [-(1e-6 + 1.5e-3), -1.5e-3, -2e-6], rtol=1e-12)
    edge = rw.friction_torque(np.full(3, 0.02))
    np.testing.assert_allclose(rw.friction_torque(np.full(3, 0.02 * (1 + 1e-9))), edge, rtol=1e-8)
    assert rw.band_time_constant == pytest.approx(min(0.05 / (1e-4 + 3e-3 / 0.02), 0.05 / 3e-3 * 0.02), rel=1e-12)


def test_motor_torque_and_speed_limits() -> None:
    rw = ReactionWheelArray(np.eye(3), 0.05, 0.1, 300.0, 1e-4, 2e-3)
    w = np.array([100.0, 300.0, -300.0])
    u = rw.motor_torque([0.5, 0.05, -0.5], w)
    # clipped below the limit; at +max an accelerating torque only holds the speed against friction
    np.testing.assert_allclose(u, [0.1, 1e-4 * 300 + 2e-3, -(1e-4 * 300 + 2e-3)], rtol=1e-14)
    np.testing.assert_allclose(rw.speed_dot([0.5, 0.05, -0.5], w, np.zeros(3))[1:], 0.0, atol=1e-15)
    # torques that slow a wheel at its limit pass (clipped to the torque limit)
    np.testing.assert_allclose(rw.motor_torque([0.0, -0.3, 0.3], w), [0.0, -0.1, 0.1], rtol=1e-15)
    # spin-up at full torque: I w' = u - b w - c until w = w_max, then held there
    inertia, b, c, umax, wmax, w0 = 0.05, 1e-4, 2e-3, 0.1, 300.0, 1.0
    w_inf = (umax - c) / b
    t_max = inertia / b * np.log((w_inf - w0) / (w_inf - wmax))
    one = ReactionWheelArray(np.array([[0.0], [0.0], [1.0]]), inertia, umax, wmax, b, c)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return one.speed_dot([1.0], x, np.zeros(3))

    hit = lambda t, x: x[0] - (wmax - 1e-3)  # noqa: E731
    sol = solve_ivp(rhs, (0.0, 2 * t_max), [w0], method="DOP853", rtol=1e-12, atol=1e-12, events=hit, max_step=0.5)
    t_hit = inertia / b * np.log((w_inf - w0) / (w_inf - wmax + 1e-3))
    assert sol.t_events[0][0] == pytest.approx(t_hit, rel=1e-9)
    assert sol.y[0, -1] == pytest.approx(wmax, abs=1e-6)  # no further acceleration past max_speed


def _tree_and_rigid_base(rw: ReactionWheelArray, r: np.ndarray, m_w: float, i_t: float) -> tuple[pin.Model, pin.Model]:
    """A free-flyer base carrying the rotors on revolute joints, and the same base as one rigid body
    whose inertia holds the rotors' mass and transverse inertia but not their spin-axis inertia."""
    base = pin.Inertia(80.0, np.array([0.02, -0.01, 0.03]), np.diag([8.0, 9.0, 11.0]) + 0.4 * np.ones((3, 3)))
    tree, rigid = pin.Model(), pin.Model()
    jt = tree.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    tree.appendBodyToJoint(jt, base, pin.SE3.Identity())
    total = base
    for i in range(rw.n):
        a = rw.axes[:, i]
        trans = i_t * (np.eye(3) - np.outer(a, a))
        place = pin.SE3(np.eye(3), r[i])
        ji = tree.addJoint(jt, pin.JointModelRevoluteUnaligned(a), place, f"wheel{i}")
        tree.appendBodyToJoint(
            ji, pin.Inertia(m_w, np.zeros(3), trans + rw.inertia[i] * np.outer(a, a)), pin.SE3.Identity()
        )
        total = total + place.act(pin.Inertia(m_w, np.zeros(3), trans))
    jr = rigid.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    rigid.appendBodyToJoint(jr, total, pin.SE3.Identity())
    tree.gravity = rigid.gravity = pin.Motion.Zero()  # in orbit: no external force
    return tree, rigid


def _random_state(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    quat = rng.normal(size=4)
    q = np.concatenate([rng.normal(size=3), quat / np.linalg.norm(quat)])
    v = np.concatenate([rng.normal(size=3), rng.normal(scale=0.3, size=3)])
    return q, v


def test_array_on_a_rigid_base_equals_the_pinocchio_tree_with_rotor_joints() -> None:
    rng = np.random.default_rng(8)
    rw = ReactionWheelArray(_pyramid(), [0.042, 0.05, 0.03, 0.04], 0.2, 4000 * RPM, 1e-4, 3e-3)
    r = 0.4 * rw.axes.T + rng.normal(scale=0.05, size=(4, 3))
    tree, rigid = _tree_and_rigid_base(rw, r, 3.0, 0.024)
    dt, dr = tree.createData(), rigid.createData()
    for trial in range(5):
        q, v = _random_state(rng, 4)
        speed = rng.uniform(-300, 300, 4)
        if trial == 0:
            speed[1] = 4000 * RPM  # at the limit: the hold branch
        cmd = rng.uniform(-0.3, 0.3, 4)  # partly beyond the torque limit
        qt = np.concatenate([q, rng.uniform(-3, 3, 4)])
        tau_tree = np.concatenate([np.zeros(6), rw.axial_torque(cmd, speed)])
        a_tree = pin.aba(tree, dt, qt, np.concatenate([v, speed]), tau_tree)
        tau_base = np.concatenate([np.zeros(3), rw.base_torque(cmd, speed, v[3:])])
        a_base = pin.aba(rigid, dr, q, v, tau_base)
        np.testing.assert_allclose(a_base, a_tree[:6], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(rw.speed_dot(cmd, speed, a_base[3:]), a_tree[6:], rtol=1e-10, atol=1e-10)


def _run_base_with_wheels(rw: ReactionWheelArray, offset: np.ndarray, dts: tuple[float, ...]) -> list[tuple]:
    """Rigid base + wheels under sinusoidal motor commands (+ ``offset``), project RK4; per step:
    the trajectory, the total momentum ``[p; h]`` (world axes, about the CoM) and energy minus the
    work of the internal (motor + friction) torques, at every sample."""
    rng = np.random.default_rng(2)
    _, rigid = _tree_and_rigid_base(rw, 0.4 * rw.axes.T, 3.0, 0.024)
    data = rigid.createData()
    phase = rng.uniform(0, 2 * np.pi, 4)

    def f(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        speed, cmd = x[:4], 0.08 * np.sin(0.7 * t + phase) + offset
        tau = np.concatenate([np.zeros(3), rw.base_torque(cmd, speed, v[3:])])
        a = pin.aba(rigid, data, q, v, tau)
        return a, np.append(rw.speed_dot(cmd, speed, a[3:]), speed @ rw.axial_torque(cmd, speed))

    def totals(q: np.ndarray, v: np.ndarray, x: np.ndarray) -> np.ndarray:
        hg = pin.computeCentroidalMomentum(rigid, data, q, v)
        R = pin.Quaternion(q[3:7]).toRotationMatrix()
        spin = 0.5 * rw.inertia @ (rw.axes.T @ v[3:] + x[:4]) ** 2
        energy = pin.computeKineticEnergy(rigid, data, q, v) + spin - x[4]
        return np.concatenate([hg.linear, hg.angular + R @ rw.momentum(x[:4], v[3:]), [energy]])

    q0, v0 = _random_state(rng, 4)
    x0 = np.array([2500 * RPM, 0.3, -1500 * RPM, 2590 * RPM, 0.0])
    out = []
    for dt in dts:
        traj = simulate_dynamics(rigid, f, q0, v0, x0=x0, duration=20.0, dt=dt)
        tot = np.array([totals(q, v, x) for q, v, x in zip(traj.q, traj.v, traj.x, strict=True)])
        out.append((traj, np.abs(tot[:, :6] - tot[0, :6]).max(), np.abs(tot[:, 6] - tot[0, 6]).max(), tot[0, 6]))
    return out


def test_momentum_conserved_and_energy_balance_under_motor_torques_and_friction() -> None:
    rw = ReactionWheelArray(_pyramid(), 0.042, 0.1, 4000 * RPM, 5e-5, 4e-3, stiction_band=0.05)
    (_, h_c, e_c, _), (fine, h_f, e_f, energy) = _run_base_with_wheels(rw, np.zeros(4), (0.02, 0.01))
    stored = np.linalg.norm(rw.relative_momentum(fine.x[0, :4]))  # about 19 N m s
    assert fine.x[:, 1].min() < -1.0 and fine.x[:, 1].max() > 1.0  # wheel 2 goes through the stiction band
    assert h_f <= 1e-10 * stored
    # d/dt (kinetic energy) = sum Omega_i (u_i + f_i), the power of the internal torques
    assert e_f <= 1e-12 * energy
    # fourth order: halving the step divides the errors by about 16
    assert h_c / h_f > 10 and e_c / e_f > 10


def test_wheel_held_at_its_speed_limit_keeps_momentum() -> None:
    rw = ReactionWheelArray(_pyramid(), 0.042, 0.05, 2600 * RPM, 5e-5, 4e-3, stiction_band=0.05)
    ((traj, h_err, _, _),) = _run_base_with_wheels(rw, np.array([0.0, 0.0, 0.0, 0.09]), (0.01,))
    w = traj.x[:, 3]
    above = w >= 2600 * RPM
    both = above[1:] & above[:-1]
    assert both.sum() > 100  # wheel 4 runs into its limit and is held there
    # while held the net spin-axis torque is zero: the absolute spin rate a . omega_B + Omega is constant
    # (in the steps whose RK4 stages all sit above the limit: 86 % of those starting and ending above it)
    spin = np.einsum("i,ti->t", rw.axes[:, 3], traj.v[:, 3:6]) + w
    const = np.abs(np.diff(spin)[both]) <= 1e-9 * spin.max()
    assert const.mean() > 0.8
    # it moves past the limit only by the base's own rotation about the spin axis
    assert w.max() - 2600 * RPM <= np.ptp(np.einsum("i,ti->t", rw.axes[:, 3], traj.v[:, 3:6]))
    # the switching of the hold is internal: momentum is still conserved
    assert h_err <= 1e-10 * np.linalg.norm(rw.relative_momentum(traj.x[0, :4]))


def test_bad_parameters_raise_named_errors() -> None:
    ok = dict(axes=np.eye(3), inertia=0.05, max_torque=0.1, max_speed=300.0)
    with pytest.raises(ShapeError):
        ReactionWheelArray(**{**ok, "axes": np.eye(3)[:2]})
    with pytest.raises(InvalidParameter, match="column 1"):
        ReactionWheelArray(**{**ok, "axes": np.diag([1.0, 2.0, 1.0])})
    with pytest.raises(ShapeError):
        ReactionWheelArray(**{**ok, "inertia": [0.05, 0.05]})
    with pytest.raises(InvalidParameter, match="inertia"):
        ReactionWheelArray(**{**ok, "inertia": [0.05, 0.0, 0.05]})
    with pytest.raises(InvalidParameter, match="coulomb"):
        ReactionWheelArray(**ok, coulomb=-1e-3)
    with pytest.raises(InvalidParameter, match="finite"):
        ReactionWheelArray(**{**ok, "max_speed": np.inf})
    with pytest.raises(InvalidParameter, match="stiction_band"):
        ReactionWheelArray(**ok, stiction_band=0.0)
    rw = ReactionWheelArray(**ok)
    with pytest.raises(ShapeError):
        rw.speed_dot(np.zeros(2), np.zeros(3), np.zeros(3))
    with pytest.raises(InvalidParameter):
        rw.friction_torque([np.nan, 0.0, 0.0])
    assert not rw.inertia.flags.writeable


def test_hostile_parameters_and_overflowing_inputs_raise_named_errors() -> None:
    ok = dict(axes=np.eye(3), inertia=0.05, max_torque=0.1, max_speed=300.0)
    bad = {
        "inertia": [10**400, "0.05", None, 1e-320, 1e18],  # past float, text, object, implausibly small or large
        "max_speed": [1e308],
        "axes": [[[1, 0], [0]], "x"],
        "stiction_band": [[1e-2, 1e-2], 1e-13],
    }
    for name, values in bad.items():
        for value in values:
            with pytest.raises(InvalidParameter, match=name):
                ReactionWheelArray(**{**ok, name: value})
    lo = ReactionWheelArray(**{**ok, "inertia": 1e-12, "max_torque": 1e-12, "max_speed": 1e-12})  # the bounds pass
    assert lo.inertia[0] == 1e-12 and lo.max_speed[0] == 1e-12
    rw = ReactionWheelArray(**ok, viscous=1e16)
    w = np.array([1e300, 0.0, 0.0])  # finite, but b w overflows: an error, never inf
    for call in (
        lambda: rw.friction_torque(w),
        lambda: rw.speed_dot(np.zeros(3), w, np.zeros(3)),
        lambda: rw.base_torque(np.zeros(3), w, np.zeros(3)),
    ):
        with pytest.raises(InvalidParameter, match="result"), np.errstate(over="ignore", invalid="ignore"):
            call()
    np.testing.assert_array_equal(rw.friction_torque([1.0, 0.0, 0.0]), [-1e16, 0.0, 0.0])
