"""Rigid satellite with SGCMGs (Valk et al. 2018, Eqs. 6-11, 16, 56-59, 64): conservation, power balance,
servo response, MRP kinematics and the shadow switch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smm_dynamics.cmg.attitude import (
    mrp_derivative,
    mrp_from_quaternion,
    mrp_principal_angle,
    mrp_shadow,
    mrp_to_matrix,
    quaternion_from_mrp,
    reference_moment,
)
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.satellite import (
    InitialState,
    SatelliteParameters,
    SimulationOptions,
    StationKeeping,
    initial_body_rate,
    simulate,
    total_momentum_inertial,
)
from smm_dynamics.cmg.servo import LoopDynamics
from smm_dynamics.cmg.steering.dsea import DSEA
from smm_dynamics.exceptions import InvalidParameter, ShapeError

PARAMS = SatelliteParameters()
PYRAMID = Cluster.pyramid(4, math.acos(0.6), h=PARAMS.rotor_momentum)


class ConstantRates:
    """A 'steering law' that commands fixed gimbal rates."""

    def __init__(self, rates):
        self.rates = np.asarray(rates, dtype=float)
        self.calls = 0

    def reset(self):
        self.calls = 0

    def command(self, cluster, gamma, tau_ref, t):
        self.calls += 1
        return self.rates


def _momentum(result, params=PARAMS, cluster=PYRAMID):
    return total_momentum_inertial(
        params, cluster, result.attitude_mrp, result.omega, result.gamma, result.gamma_dot, result.wheel_speed
    )


@pytest.fixture(scope="module")
def fig5_dsea():
    """The 6 s scenario of Valk et al. 2018, Fig. 5 with DSEA (6,000 RK4 steps, 600 steering calls)."""
    return simulate(PYRAMID, DSEA(), np.array([10.0, 0.0, 0.0]), duration=6.0)


# --------------------------------------------------------------------------- conservation


def test_total_momentum_conserved_over_fig5_scenario(fig5_dsea):
    h = _momentum(fig5_dsea)
    scale = float(np.sum(PARAMS.J_Wh * fig5_dsea.wheel_speed[0]))  # |rotor momenta| = 40 N m s
    drift = np.linalg.norm(h - h[0], axis=1).max()
    assert drift / scale < 1e-9
    # Eq. (59): the run starts with zero total momentum.
    assert np.linalg.norm(h[0]) < 1e-12 * scale
    # The run exchanges a lot of momentum: the body spins up (so the check is not vacuous).
    assert np.abs(fig5_dsea.omega).max() > 0.1


def test_momentum_conserved_from_nonzero_momentum_and_saturated_start():
    g0 = np.array([-np.pi / 2, np.pi, np.pi / 2, 0.0])
    w0 = np.array([0.02, -0.03, 0.05])
    res = simulate(
        PYRAMID,
        DSEA(),
        np.array([-10.0, 3.0, 1.0]),
        duration=2.0,
        initial=InitialState(gamma0=g0, omega0=w0, rho0=[0.1, -0.2, 0.3]),
    )
    h = _momentum(res)
    assert np.linalg.norm(h[0]) > 10.0
    assert np.linalg.norm(h - h[0], axis=1).max() / np.linalg.norm(h[0]) < 1e-9


def test_external_moment_changes_momentum_by_its_integral():
    m_ext = np.array([0.5, -0.2, 0.3])  # constant in body axes
    res = simulate(
        PYRAMID,
        DSEA(),
        np.array([0.0, 4.0, 2.0]),
        duration=3.0,
        initial=InitialState(omega0=[0.05, 0.02, -0.04]),
        options=SimulationOptions(external_moment=m_ext),
    )
    h = _momentum(res)
    # Inertial-axes moment C_NB(t) M_ext, integrated with Simpson's rule on the 1 ms grid.
    m_n = np.array([mrp_to_matrix(r) @ m_ext for r in res.attitude_mrp])
    dt = res.t[1] - res.t[0]
    w = np.ones(res.t.shape[0])
    w[1:-1:2] = 4.0
    w[2:-1:2] = 2.0
    impulse = (dt / 3.0) * (w[:, None] * m_n).sum(axis=0)
    assert res.t.shape[0] % 2 == 1
    assert np.linalg.norm(impulse) > 1.0
    np.testing.assert_allclose(h[-1] - h[0], impulse, rtol=0, atol=1e-8 * np.linalg.norm(impulse))


def test_initial_body_rate_zeroes_momentum_eq59():
    g0 = np.array([-np.pi / 2, np.pi, np.pi / 2, 0.0])  # saturated along x: H = 3.2 mu x
    w0 = initial_body_rate(PARAMS, PYRAMID, g0)
    js = PARAMS.body_inertia + np.diag([0.0, 0.0, 0.0])
    F, G, H = PYRAMID.torque_axes(g0), PYRAMID.gimbal_axes, PYRAMID.spin_axes(g0)
    js = js + PARAMS.J_Tf * F @ F.T + PARAMS.J_Tg * G @ G.T + PARAMS.J_Th * H @ H.T
    np.testing.assert_allclose(js @ w0, -3.2 * PARAMS.rotor_momentum * np.array([1.0, 0.0, 0.0]), atol=1e-12)
    h = total_momentum_inertial(PARAMS, PYRAMID, np.zeros(3), w0, g0, np.zeros(4), np.full(4, 500.0))
    assert np.linalg.norm(h) < 1e-12


# --------------------------------------------------------------------------- equations of motion


def _random_setup(rng):
    """A non-pyramid cluster, a full (non-diagonal) body inertia and massive gimbal frames."""
    G = rng.normal(size=(3, 5))
    G /= np.linalg.norm(G, axis=0)
    H0 = np.cross(G.T, rng.normal(size=(5, 3))).T
    H0 /= np.linalg.norm(H0, axis=0)
    A = rng.normal(size=(3, 3))
    jb = A @ A.T + 50.0 * np.eye(3)
    params = SatelliteParameters(
        body_inertia=jb, J_Tf=0.013, J_Tg=0.011, J_Th=0.027, J_Wh=0.02, wheel_speed=400.0, k_gimbal=30.0, k_wheel=0.5
    )
    cluster = Cluster(G, H0, h=params.rotor_momentum)
    x = [*rng.normal(scale=0.3, size=3), *rng.normal(scale=0.2, size=3), *rng.uniform(-3, 3, 5)]
    x += [*rng.normal(size=5), *(400.0 + rng.normal(scale=5.0, size=5))]
    return params, cluster, [float(v) for v in x], rng.normal(size=5).tolist()


def _phi_and_energy(params, cluster, x):
    n = cluster.n
    w, g, gd, om = (np.array(x[3:6]), np.array(x[6 : 6 + n]), np.array(x[6 + n : 6 + 2 * n]), np.array(x[6 + 2 * n :]))
    F, G, H = cluster.torque_axes(g), cluster.gimbal_axes, cluster.spin_axes(g)
    js = params.body_inertia + params.J_Tf * F @ F.T + params.J_Tg * G @ G.T + params.J_Th * H @ H.T
    v = np.concatenate([w, gd, om])
    phi = np.block(
        [
            [js, params.J_Tg * G, params.J_Wh * H],
            [params.J_Tg * G.T, params.J_Tg * np.eye(n), np.zeros((n, n))],
            [params.J_Wh * H.T, np.zeros((n, n)), params.J_Wh * np.eye(n)],
        ]
    )
    return phi, 0.5 * v @ phi @ v


def test_power_balance_of_full_equations_of_motion():
    """dT/dt = M_g . gamma_dot + M_h . Omega + M_ext . omega for the kinetic energy T with mass matrix Phi (Eq. 7)."""
    rng = np.random.default_rng(11)
    for _ in range(5):
        params, cluster, x, gdc = _random_setup(rng)
        m_ext = rng.normal(size=3)
        dyn = LoopDynamics(params, cluster, m_ext)
        dx, extra = dyn.rhs(x, gdc, True)
        n = cluster.n
        eps = 1e-6
        xp = [a + eps * b for a, b in zip(x, dx, strict=True)]
        xm = [a - eps * b for a, b in zip(x, dx, strict=True)]
        dT = (_phi_and_energy(params, cluster, xp)[1] - _phi_and_energy(params, cluster, xm)[1]) / (2 * eps)
        power = np.dot(extra[3], x[6 + n : 6 + 2 * n]) + np.dot(extra[4], x[6 + 2 * n :]) + np.dot(m_ext, x[3:6])
        assert dT == pytest.approx(power, rel=1e-6, abs=1e-6)


def test_internal_moment_is_body_reaction_eq11():
    """J_S omega_dot + omega x J_S omega = M_ext - M_int (Eq. 11) on the closed-loop RHS."""
    rng = np.random.default_rng(3)
    params, cluster, x, gdc = _random_setup(rng)
    m_ext = rng.normal(size=3)
    dx, extra = LoopDynamics(params, cluster, m_ext).rhs(x, gdc, True)
    phi, _ = _phi_and_energy(params, cluster, x)
    js = phi[:3, :3]
    w, wd = np.array(x[3:6]), np.array(dx[3:6])
    np.testing.assert_allclose(js @ wd + np.cross(w, js @ w), m_ext - np.array(extra[:3]), atol=1e-10)


def test_servo_tracks_constant_command_with_time_constant_1_over_k():
    rates = np.array([0.3, -0.2, 0.1, 0.05])
    law = ConstantRates(rates)
    res = simulate(PYRAMID, law, np.zeros(3), duration=0.5)
    k = PARAMS.k_gimbal
    expected = rates[None, :] * (1.0 - np.exp(-k * res.t))[:, None]
    # Exact first-order response up to the RK4 error ((k dt)^5 / 120 per step, k dt = 0.04).
    np.testing.assert_allclose(res.gamma_dot, expected, rtol=0, atol=1e-7 * np.abs(rates).max())
    # After one time constant 1/k = 25 ms: 1 - 1/e of the command.
    i = round(1.0 / k / 1e-3)
    np.testing.assert_allclose(res.gamma_dot[i], rates * (1 - math.exp(-1.0)), atol=1e-8)
    assert law.calls == 50  # 100 Hz over 0.5 s
    assert np.all(res.wheel_speed == pytest.approx(500.0, abs=1e-9))


def test_zero_order_hold_of_the_command():
    class Ramp(ConstantRates):
        def command(self, cluster, gamma, tau_ref, t):
            self.calls += 1
            return np.full(4, t)

    res = simulate(PYRAMID, Ramp(np.zeros(4)), np.zeros(3), duration=0.05)
    # Commands change every 10 samples (100 Hz control, 1 kHz record) and hold in between.
    np.testing.assert_array_equal(res.gamma_dot_c[:10, 0], 0.0)
    np.testing.assert_allclose(res.gamma_dot_c[10:20, 0], 0.01)
    np.testing.assert_allclose(res.gamma_dot_c[40:, 0], 0.04)


def test_measures_hook_is_sampled_with_the_controller():
    calls = []

    def hook(cluster, gamma, tau_ref):
        calls.append(gamma.copy())
        return {"gamma1": float(gamma[0]), "tau_x": float(tau_ref[0])}

    res = simulate(
        PYRAMID,
        ConstantRates([0.2, 0, 0, 0]),
        np.array([3.0, 0, 0]),
        duration=0.1,
        options=SimulationOptions(measures=hook),
    )
    assert len(calls) == 10
    # Sampled at the control instants, held in between (and over the last sample).
    np.testing.assert_allclose(res["gamma1"][:-1:10], res.gamma[:-1:10, 0])
    np.testing.assert_allclose(res["gamma1"][10:20], res.gamma[10, 0])
    np.testing.assert_allclose(res["tau_x"], res.tau_ref[:, 0])


# --------------------------------------------------------------------------- attitude


def _quat_derivative(q, w):
    x, y, z, s = q
    return 0.5 * np.array(
        [
            s * w[0] - z * w[1] + y * w[2],
            z * w[0] + s * w[1] - x * w[2],
            -y * w[0] + x * w[1] + s * w[2],
            -x * w[0] - y * w[1] - z * w[2],
        ]
    )


def _quat_to_matrix(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_mrp_kinematics_match_quaternion_integration_through_shadow_switches():
    def omega(t):
        return np.array([1.5 * np.sin(0.7 * t), 2.0 + 0.5 * np.cos(1.3 * t), -1.0 + 0.3 * t])

    dt, steps = 1e-3, 6000
    rho = np.array([0.05, -0.02, 0.1])
    q = quaternion_from_mrp(rho)
    switches = 0

    def rk4(f, y, t):
        k1 = f(y, t)
        k2 = f(y + 0.5 * dt * k1, t + 0.5 * dt)
        k3 = f(y + 0.5 * dt * k2, t + 0.5 * dt)
        k4 = f(y + dt * k3, t + dt)
        return y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    for k in range(steps):
        t = k * dt
        rho = rk4(lambda r, s: mrp_derivative(r, omega(s)), rho, t)
        q = rk4(lambda p, s: _quat_derivative(p, omega(s)), q, t)
        if rho @ rho > 1.0:
            rho = mrp_shadow(rho)
            switches += 1
        assert rho @ rho <= 1.0 + 1e-15
    assert switches >= 2
    q /= np.linalg.norm(q)
    np.testing.assert_allclose(mrp_to_matrix(rho), _quat_to_matrix(q), atol=1e-9)
    np.testing.assert_allclose(mrp_from_quaternion(q), rho, atol=1e-9)


def test_mrp_conventions_and_shadow_set():
    phi = 1e-4
    rho = np.array([0.0, 0.0, math.tan(phi / 4)])
    C = mrp_to_matrix(rho)  # body -> inertial for a body rotated by +phi about z
    np.testing.assert_allclose(C @ [1.0, 0.0, 0.0], [math.cos(phi), math.sin(phi), 0.0], atol=1e-15)
    rng = np.random.default_rng(0)
    for _ in range(10):
        r = rng.normal(size=3)
        np.testing.assert_allclose(mrp_to_matrix(mrp_shadow(r)), mrp_to_matrix(r), atol=1e-12)
        assert np.linalg.norm(mrp_shadow(r)) <= 1.0 + 1e-15
        np.testing.assert_allclose(mrp_to_matrix(r) @ mrp_to_matrix(r).T, np.eye(3), atol=1e-12)
    assert mrp_principal_angle(np.array([1.0, 0.0, 0.0])) == pytest.approx(math.pi)


def test_simulator_shadow_switch_on_a_steady_spin():
    """A spin about the principal z axis of J_S with gimbals held: rho(t) is rotation z by w t."""
    w = 1.3
    res = simulate(
        PYRAMID, ConstantRates(np.zeros(4)), np.zeros(3), duration=6.0, initial=InitialState(omega0=[0.0, 0.0, w])
    )
    norms = np.linalg.norm(res.attitude_mrp, axis=1)
    assert norms.max() <= 1.0 + 1e-12
    # The angle passes 180 deg (|rho| = 1) at t = pi / w: the set switched.
    assert np.any(np.abs(np.diff(res.attitude_mrp[:, 2])) > 1.0)
    for k in (1000, 3000, 5999):
        t = res.t[k]
        Cz = np.array([[math.cos(w * t), -math.sin(w * t), 0], [math.sin(w * t), math.cos(w * t), 0], [0, 0, 1]])
        np.testing.assert_allclose(mrp_to_matrix(res.attitude_mrp[k]), Cz, atol=1e-9)


def test_reference_moment_eq64():
    J = np.diag([214.0, 201.0, 500.0])
    rho, w, m = np.array([0.01, -0.02, 0.03]), np.array([0.1, 0.2, -0.3]), np.array([0.5, 0.0, 0.0])
    np.testing.assert_allclose(reference_moment(J, rho, w, 7.0, 3.0, m), J @ (7 * rho + 3 * w) + m)


def test_station_keeping_follows_linearised_closed_loop():
    """Eq. 64 with a known disturbance: with tracking, omega_dot = -(k_p rho + k_v omega) and
    rho_dot = omega / 4 near zero, so rho'' + k_v rho' + (k_p / 4) rho = 0."""
    res = simulate(
        PYRAMID,
        DSEA(),
        StationKeeping(7.0, 3.0),
        duration=4.0,
        initial=InitialState(rho0=[0.01, 0.0, 0.0]),
        options=SimulationOptions(external_moment=[0.05, -0.05, 0.02]),
    )
    s1, s2 = np.roots([1.0, 3.0, 7.0 / 4.0])
    # rho_x(0) = 0.01, rho_x'(0) = 0 (the body starts at rest: zero momentum at zero gimbal angles)
    a = 0.01 * s2 / (s2 - s1)
    b = 0.01 - a
    for k in (1000, 2000, 4000):
        t = res.t[k]
        predicted = a * math.exp(s1 * t) + b * math.exp(s2 * t)
        assert res.attitude_mrp[k, 0] == pytest.approx(predicted, rel=0.03)
    # The feed-forward of the known disturbance keeps the other axes near zero.
    assert np.abs(res.attitude_mrp[:, 1:]).max() < 1e-4


# --------------------------------------------------------------------------- inputs


def test_invalid_inputs():
    with pytest.raises(InvalidParameter):
        SimulationOptions(control_period=0.0105)
    with pytest.raises(InvalidParameter):
        simulate(PYRAMID, DSEA(), np.zeros(3), duration=-1.0)
    with pytest.raises(ShapeError):
        simulate(PYRAMID, DSEA(), np.zeros(3), duration=1.0, initial=InitialState(gamma0=[0.0, 0.0]))
    with pytest.raises(ShapeError):
        simulate(PYRAMID, DSEA(), np.zeros(2), duration=1.0)
    with pytest.raises(ShapeError):
        simulate(PYRAMID, DSEA(), lambda t, rho, omega: np.zeros(2), duration=0.05)
    with pytest.raises(InvalidParameter):
        simulate(PYRAMID, ConstantRates(np.zeros(3)), np.zeros(3), duration=0.05)
    with pytest.raises(InvalidParameter):
        SatelliteParameters(J_Tg=0.0)
    with pytest.raises(InvalidParameter):
        SatelliteParameters(body_inertia=np.diag([1.0, -1.0, 1.0]))
    with pytest.warns(UserWarning, match="rotor momentum"):
        simulate(Cluster.pyramid(4, h=1.0), ConstantRates(np.zeros(4)), np.zeros(3), duration=0.02)


@pytest.mark.parametrize(
    ("make", "name", "exc"),
    [
        (lambda: simulate(PYRAMID, DSEA(), np.zeros(3), duration="1 s"), "duration", InvalidParameter),
        (lambda: SimulationOptions(dt=float("nan")), "dt", InvalidParameter),
        (lambda: SimulationOptions(control_period=-0.01), "control_period", InvalidParameter),
        (lambda: SimulationOptions(dt="1e-3"), "dt", InvalidParameter),  # a string is not a number
        (lambda: InitialState(omega0=[0.0, float("nan"), 0.0]), "omega0", InvalidParameter),
        (lambda: InitialState(rho0=[0.0, 0.0]), "rho0", ShapeError),
        (lambda: InitialState(gamma0=np.zeros((2, 2))), "gamma0", ShapeError),
        (lambda: SimulationOptions(external_moment="none"), "external_moment", InvalidParameter),
        (lambda: SimulationOptions(measures=3), "measures", InvalidParameter),
        (lambda: SimulationOptions(with_measures="no"), "with_measures", InvalidParameter),
        (
            lambda: simulate(PYRAMID, DSEA(), np.zeros(3), duration=0.05, options={"dt": 1e-3}),
            "options",
            InvalidParameter,
        ),
        (lambda: simulate(PYRAMID, DSEA(), np.zeros(3), duration=0.05, initial=[0.0]), "initial", InvalidParameter),
    ],
)
def test_simulator_errors_name_the_argument(make, name, exc):
    with pytest.raises(exc) as info:
        make()
    assert info.value.name == name


def test_momentum_and_attitude_helpers_check_their_inputs():
    z4, z3 = np.zeros(4), np.zeros(3)
    with pytest.raises(ShapeError) as info:
        total_momentum_inertial(PARAMS, PYRAMID, np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((4, 4)), z4, z4)
    assert info.value.name == "gamma"
    with pytest.raises(InvalidParameter) as info2:
        total_momentum_inertial(PARAMS, PYRAMID, z3, [np.inf, 0, 0], z4, z4, z4)
    assert info2.value.name == "omega"
    with pytest.raises(ShapeError):
        initial_body_rate(PARAMS, PYRAMID, z4, wheel_speed=[500.0, 500.0])
    with pytest.raises(InvalidParameter):
        mrp_derivative([np.nan, 0.0, 0.0], z3)
    with pytest.raises(InvalidParameter):
        mrp_to_matrix([0.0, np.inf, 0.0])


def test_duration_off_the_control_grid_is_announced():
    with pytest.warns(UserWarning, match=r"simulating 6 periods = 0.06 s"):
        r = simulate(PYRAMID, ConstantRates(np.zeros(4)), np.zeros(3), duration=0.055)
    assert r.t[-1] == pytest.approx(0.06) and r.t.shape == (61,)
