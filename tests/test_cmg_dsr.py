"""DSR control allocation (Berry et al. 2016, Eqs. 9-27) and the static-weight comparison law; the fall
scenario of Sec. V-A."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

import smm_dynamics.scenarios as scenarios
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.measures import delta_sat, delta_uns
from smm_dynamics.cmg.steering.base import SteeringState
from smm_dynamics.cmg.steering.dsr import DSR, DSRParameters, GimbalInertia, StaticWeight
from smm_dynamics.cmg.steering.static_weight import StaticWeightParameters
from smm_dynamics.exceptions import InvalidParameter, ShapeError

INERTIA = GimbalInertia(J_Ws=3.6e-3, J_Ts=3.6e-3, J_Tt=1.8e-3, J_Tg=1.8e-3)
CLUSTER = Cluster.parallel(2, h=3.6e-3 * 1650.0, axis=(0.0, 0.0, 1.0))
OMEGA_ROTOR = 1650.0
HUGE = 1e9


def _terms(gamma, tau, gd, w, wd, k=500.0, I=INERTIA, cluster=CLUSTER):
    """Independent transcription of Berry et al. 2016, Eqs. 2, 13, 14, 17 (per gimbal loops)."""
    n = cluster.n
    E_M = np.zeros((3, n))
    B = np.zeros((3, n))
    f_u = np.zeros(n)
    for i in range(n):
        g = cluster.gimbal_axes[:, i]
        s = cluster.spin_axes0[:, i] * math.cos(gamma[i]) + cluster.torque_axes0[:, i] * math.sin(gamma[i])
        tt = np.cross(g, s)
        ws, wt = s @ w, tt @ w
        a = s * (I.J_Ts - I.J_Tt + I.J_Tg) * wt + tt * ((I.J_Ts - I.J_Tt - I.J_Tg) * ws + I.J_Ws * OMEGA_ROTOR)
        B[:, i] = I.J_Tg * g
        E_M[:, i] = a + k * B[:, i]
        f_u[i] = I.J_Tg * (k * gd[i] - g @ wd) + ((I.J_Ts - I.J_Tt) * ws + I.J_Ws * OMEGA_ROTOR) * wt
    f_M = tau + k * B @ gd
    E_u = I.J_Tg * k * np.ones(n)
    E_p = 2 * E_u * gd - f_u
    f_p = E_u * gd**2
    return E_M, f_M, E_u, f_u, E_p, f_p


def _random_state(rng):
    gamma = rng.uniform(-np.pi, np.pi, 2)
    tau = np.array([*rng.normal(scale=30.0, size=2), 0.0])
    gd = rng.normal(scale=3.0, size=2)
    w = rng.normal(scale=0.5, size=3)
    wd = rng.normal(scale=2.0, size=3)
    return gamma, tau, gd, w, wd


def test_dsr_unconstrained_equals_weighted_least_squares_of_eq25():
    """Eqs. 26-27 (the Lambda form) equal the weighted least squares of the stacked Eq. 25."""
    rng = np.random.default_rng(5)
    law = DSR(INERTIA, DSRParameters(u_max=HUGE, p_max=HUGE, k_uns_delta=2.0, k_uns_gamma=0.01, k_sat1=0.3, k_sat2=1.5))
    for _ in range(20):
        gamma, tau, gd, w, wd = _random_state(rng)
        x, _, diag = law.step(CLUSTER, gamma, tau, 0.0, SteeringState(gd, w, wd))
        E_M, f_M, E_u, f_u, E_p, f_p = _terms(gamma, tau, gd, w, wd)
        d_sat = delta_sat(CLUSTER, gamma, tau)
        d_uns = delta_uns(CLUSTER, gamma, tau)
        w_sat = 0.3 * d_sat**-1.5
        w_uns = math.exp(-(2.0 * d_uns + 0.01 * gd @ gd))
        gd_uns = np.array([-1.0, 1.0]) * 5.0 * np.linalg.norm(tau)
        E = np.vstack([E_M, np.diag(E_u), np.diag(E_p), np.eye(2), np.eye(2)])
        f = np.concatenate([f_M, f_u, f_p, np.zeros(2), gd_uns])
        W = np.concatenate([np.full(3, 100.0), np.full(2, 10.0), np.full(2, 1.0), np.full(2, w_sat), np.full(2, w_uns)])
        sw = np.sqrt(W)
        expected = np.linalg.lstsq(sw[:, None] * E, sw * f, rcond=None)[0]
        np.testing.assert_allclose(x, expected, rtol=1e-9, atol=1e-9)
        # Its predicted torques are u = E_u x - f_u (Eq. 14) and powers E_p x - f_p (Eq. 16).
        np.testing.assert_allclose(diag["u"], E_u * x - f_u, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(diag["p"], E_p * x - f_p, rtol=1e-12, atol=1e-12)
        assert np.array_equal(law.command(CLUSTER, gamma, tau, 0.0, SteeringState(gd, w, wd)), x)


def _box(E_u, f_u, E_p, f_p, u_max, p_max):
    lo = np.maximum((f_u - u_max) / E_u, np.where(E_p > 0, (f_p - p_max) / E_p, (f_p + p_max) / E_p))
    hi = np.minimum((f_u + u_max) / E_u, np.where(E_p > 0, (f_p + p_max) / E_p, (f_p - p_max) / E_p))
    return lo, hi


@pytest.mark.parametrize("law_cls", [DSR, StaticWeight])
def test_motor_bounds_give_the_box_constrained_optimum(law_cls):
    """The 3^N KKT enumeration of Eq. 19 equals a numerical box-constrained minimisation."""
    rng = np.random.default_rng(17)
    u_max, p_max = 1.0, 5.0
    params = DSRParameters if law_cls is DSR else StaticWeightParameters
    law = law_cls(INERTIA, params(u_max=u_max, p_max=p_max))
    free = law_cls(INERTIA, params(u_max=HUGE, p_max=HUGE))
    active_seen = 0
    for _ in range(25):
        gamma, tau, gd, w, wd = _random_state(rng)
        x, _, diag = law.step(CLUSTER, gamma, tau, 0.013, SteeringState(gd, w, wd))
        x_free = free.command(CLUSTER, gamma, tau, 0.013, SteeringState(gd, w, wd))
        _, _, E_u, f_u, E_p, f_p = _terms(gamma, tau, gd, w, wd)
        lo, hi = _box(E_u, f_u, E_p, f_p, u_max, p_max)
        if np.any(lo > hi):
            continue  # bounds incompatible at this random state; covered by the clipping rule
        assert np.all(np.abs(diag["u"]) <= u_max * (1 + 1e-9))
        assert np.all(np.abs(diag["p"]) <= p_max * (1 + 1e-9))
        # The cost is (x - x_free)^T M (x - x_free): M = Q (+ (w_sat + W_uns) I for DSR).
        Q = _cost_matrix(law_cls, gamma, tau, gd, w, wd)
        res = minimize(
            lambda y, Q=Q, c=x_free: (y - c) @ Q @ (y - c),
            np.clip(x_free, lo, hi),
            jac=lambda y, Q=Q, c=x_free: 2 * Q @ (y - c),
            bounds=list(zip(lo, hi, strict=True)),
            method="L-BFGS-B",
            options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 1000},
        )
        np.testing.assert_allclose(x, res.x, rtol=1e-5, atol=1e-6 * (1 + np.abs(res.x).max()))
        active_seen += int(np.any(np.abs(x - x_free) > 1e-9))
    assert active_seen >= 5


def _cost_matrix(law_cls, gamma, tau, gd, w, wd):
    E_M, _, E_u, _, E_p, _ = _terms(gamma, tau, gd, w, wd)
    if law_cls is DSR:
        W_M = 100.0 * np.eye(3)
    else:
        d_uns = delta_uns(CLUSTER, gamma, tau)
        eps0 = math.exp(-1e4 * d_uns)
        e1, e2, e3 = eps0 * np.sin(2 * math.pi * 100.0 * 0.013 + np.array([1, 2, 3]) * 2 * math.pi / 3)
        W_M = 100.0 * np.linalg.inv(np.array([[1, e3, e2], [e3, 1, e1], [e2, e1, 1]]))
    Q = E_M.T @ W_M @ E_M + np.diag(10.0 * E_u**2 + 1.0 * E_p**2)
    if law_cls is DSR:
        d_sat = delta_sat(CLUSTER, gamma, tau)
        d_uns = delta_uns(CLUSTER, gamma, tau)
        Q = Q + (d_sat**-2.0 + math.exp(-1e4 * d_uns)) * np.eye(2)
    return Q


def test_dsr_damps_gimbals_at_the_saturation_singularity():
    """delta_sat = 0 (both rotors along tau_ref): w_sat -> infinity, the reference rates vanish."""
    law = DSR(INERTIA)
    gamma = np.array([np.pi / 2, np.pi / 2])  # spin axes along +y = tau direction
    x, _, diag = law.step(CLUSTER, gamma, np.array([0.0, 100.0, 0.0]), 0.0)
    assert diag["delta_sat"] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(x, 0.0, atol=1e-12)


def test_dsr_escapes_anti_saturation_in_the_alpha_directions():
    """At the anti-saturation singularity (rotors along -tau_ref) the escape term of Eqs. 22-24
    drives the gimbals apart in the directions alpha = (-1, 1); a static law without perturbation
    cannot separate them."""
    gamma = np.array([-np.pi / 2, -np.pi / 2])
    tau = np.array([0.0, 50.0, 0.0])
    law = DSR(INERTIA)
    x, _, diag = law.step(CLUSTER, gamma, tau, 0.0)
    assert diag["delta_uns"] == pytest.approx(0.0, abs=1e-12)
    assert diag["w_uns"] == pytest.approx(1.0)
    assert x[0] < -0.1 and x[1] > 0.1
    sw = StaticWeight(INERTIA, StaticWeightParameters(eps_scale=1e300))  # eps0 = 0: Eq. 18 alone
    y = sw.command(CLUSTER, gamma, tau, 0.0)
    assert y[0] == pytest.approx(y[1], abs=1e-12)


def test_invalid_parameters():
    with pytest.raises(InvalidParameter, match="alpha"):
        DSRParameters(alpha=(0.5, 1.0))
    with pytest.raises(InvalidParameter, match="u_max"):
        DSRParameters(u_max=0.0)
    with pytest.raises(InvalidParameter, match="eps_max"):
        StaticWeightParameters(eps_max=-1.0)
    with pytest.raises(ShapeError, match="phases"):
        StaticWeightParameters(phases=(0.0, 1.0))
    with pytest.raises(InvalidParameter, match="params"):
        DSR(INERTIA, StaticWeightParameters())  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter):
        GimbalInertia(0.0, 1.0, 1.0, 1.0)
    with pytest.raises(InvalidParameter):
        DSR("not an inertia")  # type: ignore[arg-type]
    g, tau = np.zeros(2), np.array([1.0, 0.0, 0.0])
    with pytest.raises(ShapeError):  # 3 gimbal rates for a 2-gimbal cluster, named as state.gamma_dot
        DSR(INERTIA).command(CLUSTER, g, tau, 0.0, SteeringState(gamma_dot=np.ones(3)))
    with pytest.raises(InvalidParameter):  # the old keyword form is gone: state must be a SteeringState
        StaticWeight(INERTIA).step(CLUSTER, g, tau, 0.0, {"gamma_dot": np.zeros(2)})
    # zeros are the documented defaults of the absent fields
    assert np.array_equal(
        DSR(INERTIA).command(CLUSTER, g, tau, 0.0, SteeringState(omega=np.zeros(3))),
        DSR(INERTIA).command(CLUSTER, g, tau, 0.0, SteeringState(np.zeros(2), np.zeros(3), np.zeros(3))),
    )


# --------------------------------------------------------------------------- fall scenario


@pytest.fixture(scope="module")
def falls():
    return {law: scenarios.run(f"berry2016-fall-{law}") for law in ("dsr", "sw")}


def test_dsr_respects_motor_torque_and_power_limits_in_the_fall(falls):
    r = falls["dsr"]
    m = r.metrics
    u_max, p_max = m["u_max_Nm"], m["p_max_W"]
    # The law's own (sampled) predictions meet the bounds exactly ...
    assert np.abs(r["u_pred"]).max() <= u_max * (1 + 1e-9)
    assert np.abs(r["p_pred"]).max() <= p_max * (1 + 1e-9)
    # ... and so does the simulated plant between samples (Eq. 3, p = gamma_dot u).
    assert np.abs(r["u"]).max() <= u_max
    assert np.abs(r["p"]).max() <= p_max
    # The power bound is actually reached (the test is not vacuous).
    assert np.abs(r["p_pred"]).max() > 0.95 * p_max


def test_dsr_escapes_faster_than_static_weight(falls):
    """Berry et al. 2016, Sec. V-C: about 80 % shorter escape delay than Wie's method."""
    d_dsr = falls["dsr"].metrics["escape_delay_s"]
    d_sw = falls["sw"].metrics["escape_delay_s"]
    assert d_dsr < 0.5 * d_sw
    assert falls["dsr"].metrics["moment_error_integral_Nms"] < falls["sw"].metrics["moment_error_integral_Nms"]


def test_dsr_avoids_gimbal_overshoot_at_saturation(falls):
    """Berry et al. 2016, Sec. V-C: the DSR damping arrests the gimbals at the saturation singularity,
    while the static-weight law swings through it."""
    late_dsr = falls["dsr"].t > falls["dsr"].metrics["time_saturation_s"] + 0.05
    late_sw = falls["sw"].t > falls["sw"].metrics["time_saturation_s"] + 0.05
    assert np.abs(falls["dsr"]["gamma_dot"][late_dsr]).max() < 0.2
    assert np.abs(falls["sw"]["gamma_dot"][late_sw]).max() > 5.0
    # The person is pushed back: the lean angle decreases from 5 deg.
    assert falls["dsr"].metrics["final_lean_deg"] < 5.0


@pytest.mark.parametrize("law_cls", [DSR, StaticWeight])
def test_unreachable_power_bound_is_reported_and_the_torque_bound_kept(law_cls):
    """A body rate of 3 rad/s along gimbal 1's torque axis asks that gimbal motor for a gyroscopic
    torque ``J_Ws Omega w_t ~ 17.8 N m`` (Eq. 3): within ``|u| <= 10 N m`` its rate must then exceed
    ``(17.8 - 10) / (k J_Tg)``, where the power ``|f_u x|`` is above 80 W. The law keeps the torque
    bound and names the gimbal in the diagnostics of ``step``."""
    law = law_cls(INERTIA)
    g = np.array([0.3, 2.0])
    omega = 3.0 * CLUSTER.torque_axes(g)[:, 0]
    x, _, diag = law.step(CLUSTER, g, np.array([20.0, 5.0, 0.0]), 0.0, SteeringState(omega=omega))
    assert diag["power_bound_relaxed"] == (0,)
    assert np.all(np.abs(diag["u"]) <= law.params.u_max * (1 + 1e-9))
    assert abs(diag["p"][1]) <= law.params.p_max * (1 + 1e-9)  # gimbal 2 meets both bounds
    assert np.all(np.isfinite(x))
    # a normal state relaxes nothing
    assert law.step(CLUSTER, g, np.array([20.0, 5.0, 0.0]), 0.0).diagnostics["power_bound_relaxed"] == ()


def test_fall_duration_off_the_control_grid_warns():
    with pytest.warns(UserWarning, match="not a multiple of the control period"):
        r = scenarios.run("berry2016-fall-dsr", duration=0.0105)
    assert r.t[-1] == pytest.approx(0.012)
