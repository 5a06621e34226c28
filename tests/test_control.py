"""Controllers of Titus 1998, Ch. 5-6: inner-loop Lyapunov function, momentum, CMG conservation, scale factors."""

from __future__ import annotations

import math

import numpy as np
import pytest

import smm_dynamics as smm
from smm_dynamics.control import (
    RMRC,
    Arc,
    CMGController,
    CMGSettings,
    ConstantRates,
    Ramp,
    RMRCSettings,
    Step,
    cluster_singularity,
    reduced_terms,
    scale_factors,
    shaped,
    total_angular_momentum,
)
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.sim import RunOptions, closed_loop, simulate_dynamics


@pytest.fixture(scope="module")
def rr():
    return smm.load("titus_rr")


@pytest.fixture(scope="module")
def elbow():
    return smm.load("titus_elbow")


def test_reduced_terms_match_reduced_dynamics(rr, elbow):
    """M~ = S^T M S and C~ s = S^T C S s equal the toolkit's reduced dynamics (App. B.2)."""
    for robot in (rr, elbow):
        rng = np.random.default_rng(0)
        q = robot.configuration(arm=rng.uniform(-2, 2, robot.n_arm))
        th = rng.normal(size=robot.n_arm)
        v = smm.free_floating_velocity(robot, q, th)
        Mt, ct = reduced_terms(robot, robot.create_data(), q, v, robot.n_base_v, th)
        ref = smm.reduced_dynamics(robot, q, th)
        np.testing.assert_allclose(Mt, ref.M_tilde, atol=1e-10)
        np.testing.assert_allclose(ct, ref.c_tilde, atol=1e-10)
        # attitude-controlled: base translation eliminated
        k = 1 if robot.planar else 3
        rates = rng.normal(size=k + robot.n_arm)
        from smm_dynamics.jacobians import attitude_controlled_reduced_dynamics
        from smm_dynamics.jacobians.reduced import _attitude_controlled_velocity

        v = _attitude_controlled_velocity(robot, q[None], rates[None])[0]
        Mt, ct = reduced_terms(robot, robot.create_data(), q, v, robot.n_base_v - k, rates)
        ref = attitude_controlled_reduced_dynamics(robot, q, rates)
        np.testing.assert_allclose(Mt, ref.M_tilde, atol=1e-9)
        np.testing.assert_allclose(ct, ref.c_tilde, atol=1e-9)


@pytest.mark.parametrize(
    ("mode", "rates_c"), [("free-floating", [0.3, -0.2]), ("bac", [0.1, 0.3, -0.2]), ("free-floating", [0.0, 0.0])]
)
def test_inner_loop_lyapunov_eq196(rr, mode, rates_c):
    """Constant command, Eq. 195: V = e2^T M~ e2 decreases monotonically, V_dot = -2 e2^T K2 e2 exactly."""
    K2 = 50.0
    q0 = rr.configuration(arm=[0.5, 1.2])
    th0 = [0.4, -0.6]
    v0 = smm.free_floating_velocity(rr, q0, th0)  # moving, zero momentum
    ctl = ConstantRates(rr, rates_c, K2, mode=mode, feedforward=True)

    f = closed_loop(rr, ctl)

    def f_aug(t, q, v, x):  # the extra state integrates e2^T e2 with the same RK4
        e = v[ctl.n1 :] - ctl.rates_c
        return f(t, q, v, x)[0], np.array([e @ e])

    tr = simulate_dynamics(
        rr.model, f_aug, q0, v0, x0=[0.0], duration=2.0, dt=0.002,
        options=RunOptions(observe=lambda t, q, v, x, _u: {"V": ctl.lyapunov(q, v)}),
    )  # fmt: skip
    V = tr.outputs["V"]
    assert V[0] > 0.1
    assert np.all(np.diff(V) < 1e-12)  # monotone
    # V(t) - V(0) = -2 K2 int e2^T e2 dt (Eq. 196 with M~_dot - 2 C~ skew)
    np.testing.assert_allclose(V - V[0], -2 * K2 * tr.x[:, 0], atol=1e-8 * V[0])
    # exponential bound: V(T) <= V(0) exp(-2 K2 T / lambda_max(M~))
    lam = max(
        np.linalg.eigvalsh(reduced_terms(rr, rr.create_data(), q, v, ctl.n1)[0]).max()
        for q, v in zip(tr.q, tr.v, strict=True)
    )
    assert V[-1] <= V[0] * math.exp(-2 * K2 * tr.t[-1] / lam) * 1.001
    assert V[-1] < 0.2 * V[0]  # the rates approach the command (the BAC base is slow: 0.13)


def test_inner_loop_eq200_braking_is_power_balance(rr):
    """Eq. 200 with s_c = 0: V = 2 T_kin and V_dot = -2 K2 |theta_dot|^2 (no feedforward needed)."""
    K2 = 20.0
    q0 = rr.configuration(arm=[0.5, 1.2])
    v0 = smm.free_floating_velocity(rr, q0, [0.5, -0.8])
    ctl = ConstantRates(rr, [0.0, 0.0], K2, feedforward=False)

    f = closed_loop(rr, ctl)

    def observe(t, q, v, x, _u):
        return {"V": ctl.lyapunov(q, v), "E": smm.kinetic_energy(rr, q, v)}

    tr = simulate_dynamics(
        rr.model,
        lambda t, q, v, x: (f(t, q, v, x)[0], np.array([v[3:] @ v[3:]])),
        q0,
        v0,
        x0=[0.0],
        duration=1.0,
        dt=0.002,
        options=RunOptions(observe=observe),
    )
    o = tr.outputs
    np.testing.assert_allclose(o["V"], 2 * o["E"], rtol=1e-9)
    np.testing.assert_allclose(o["V"] - o["V"][0], -2 * K2 * tr.x[:, 0], atol=1e-8 * o["V"][0])
    assert o["V"][-1] < 1e-4 * o["V"][0]


def test_free_floating_controller_keeps_momentum_zero(rr):
    q0 = rr.configuration(arm=[math.pi / 3, math.pi / 2])
    ctl = RMRC(rr, Step([0.8, 1.1]), RMRCSettings(mode="free-floating", K1=0.75, K2=50.0))
    drift = []
    for dt in (0.01, 0.005):
        tr = simulate_dynamics(
            rr.model,
            closed_loop(rr, ctl),
            q0,
            np.zeros(rr.model.nv),
            duration=3.0,
            dt=dt,
            options=RunOptions(
                observe=lambda t, q, v, x, _u: dict(zip(("P", "L"), smm.momentum(rr, q, v), strict=True))
            ),
        )
        drift.append(max(np.abs(tr.outputs["P"]).max(), np.abs(tr.outputs["L"]).max()))
    # zero up to the RK4 error of the initial transient (measured 1.2e-5 at 10 ms), 4th order in dt
    assert drift[0] < 5e-5
    assert drift[1] < drift[0] / 8
    # the base moved: the constraint is not satisfied trivially
    assert abs(tr.v[:, 2]).max() > 0.05
    assert np.linalg.norm(ctl.position(tr.q[-1]) - [0.8, 1.1]) < 0.15


def test_bac_and_rbtc_commands_realise_r_dot_c(rr):
    """Both variants produce rates that the attitude-controlled Jacobian maps onto r_dot_c exactly."""
    q = rr.configuration(arm=[0.7, 1.4])
    J1 = smm.attitude_controlled_jacobian(rr, q)
    for mode in ("bac", "rbtc"):
        ctl = RMRC(rr, Step([0.5, 1.5]), RMRCSettings(mode=mode, K1=0.6, K2=100.0))
        s_c, info = ctl.rates_command(0.0, q)
        np.testing.assert_allclose(J1 @ s_c, info["r_dot_c"], atol=1e-12)
    # RBTC with k = 1 away from singularities: the free-floating (zero angular momentum) solution
    tp = smm.jacobians.task_priority(rr, q, normaliser=1e-9)
    assert tp.k == 1.0
    ctl = RMRC(rr, Step([0.5, 1.5]), RMRCSettings(mode="rbtc", normaliser=1e-9))
    s_c, _ = ctl.rates_command(0.0, q)
    assert abs(tp.J2 @ s_c).max() < 1e-10


def test_bac_couple_is_external_torque_only(rr):
    q = rr.configuration(arm=[0.7, 1.4])
    ctl = RMRC(rr, Step([0.5, 1.5]), RMRCSettings(mode="bac", K1=0.6, K2=100.0))
    cmd = ctl.command(0.0, q, np.zeros(rr.model.nv), np.zeros(0))
    assert np.all(cmd.tau[: rr.n_base_v] == 0.0)
    assert np.all(cmd.base_wrench[:5] == 0.0) and cmd.base_wrench[5] != 0.0
    s_c = cmd.info["rates_c"]
    np.testing.assert_allclose(cmd.base_wrench[5], 100.0 * s_c[0])
    np.testing.assert_allclose(cmd.tau[3:], 100.0 * s_c[1:])


def test_references():
    r, rd = Ramp([0.0, 0.0], [1.0, 2.0], 2.0)(1.0)
    np.testing.assert_allclose(r, [0.5, 1.0])
    np.testing.assert_allclose(rd, [0.5, 1.0])
    np.testing.assert_allclose(Ramp([0.0, 0.0], [1.0, 2.0], 2.0)(3.0)[1], [0.0, 0.0])
    arc = Arc([0.0, 0.0], 2.0, 0.0, math.pi, 10.0)
    r, rd = arc(5.0)
    np.testing.assert_allclose(r, [0.0, 2.0], atol=1e-15)
    np.testing.assert_allclose(rd, [-2.0 * math.pi / 10.0, 0.0], atol=1e-15)
    # r_dot_d is the derivative of r_d
    h = 1e-6
    np.testing.assert_allclose((arc(3.0 + h)[0] - arc(3.0 - h)[0]) / (2 * h), arc(3.0)[1], atol=1e-8)
    with pytest.raises(ShapeError):
        Step([1.0])
    with pytest.raises(InvalidParameter):
        Ramp([0, 0], [1, 1], 0.0)


def test_bad_controller_arguments(rr, elbow):
    with pytest.raises(InvalidParameter):
        RMRCSettings(mode="thrusters")
    with pytest.raises(InvalidParameter):
        RMRCSettings(K1=-1.0)
    with pytest.raises(InvalidParameter):
        RMRCSettings(inverse="qr")
    with pytest.raises(InvalidParameter):
        CMGController(rr, Step([0.5, 1.5]))
    with pytest.raises(InvalidParameter):
        CMGSettings(law="gsr")


def test_settings_are_checked_once_at_construction(rr):
    """Every field of RMRCSettings / CMGSettings is checked when the frozen settings are built; the
    controller reads the checked values and refuses anything that is not a settings object."""
    import dataclasses

    for bad in (
        {"K2": 0.0},
        {"K1": float("nan")},
        {"damping": -0.1},
        {"damping": True},
        {"feedforward": "yes"},
        {"normaliser": 0.0},
        {"c_avg": np.eye(3), "feedforward": True},
        {"c_avg": [[1.0, float("inf")], [0.0, 1.0]]},
    ):
        with pytest.raises(InvalidParameter):
            RMRCSettings(**bad)
    with pytest.raises(ShapeError):
        RMRCSettings(c_avg=np.ones((2, 3)))
    with pytest.raises(ShapeError):  # the size against the robot: free-floating titus_rr has 2 rates
        RMRC(rr, Step([0.5, 1.5]), RMRCSettings(c_avg=np.eye(3)))
    for bad in ({"a": 0.0}, {"eps": -1.0}, {"K2": "big"}, {"c_normaliser": -1.0}, {"feedforward": 1}):
        with pytest.raises(InvalidParameter):
            CMGSettings(**bad)
    with pytest.raises(InvalidParameter, match="RMRCSettings"):
        RMRC(rr, Step([0.5, 1.5]), {"K1": 1.0})
    st = RMRCSettings(mode="bac", K1=1, K2=200)
    assert isinstance(st.K1, float) and (st.K1, st.K2) == (1.0, 200.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.K1 = 2.0  # type: ignore[misc]
    ctl = RMRC(rr, Step([0.5, 1.5]), st)
    assert (ctl.mode, ctl.K1, ctl.K2, ctl.kb) == ("bac", 1.0, 200.0, 1)


# --------------------------------------------------------------------------- CMG (Ch. 6)


def test_shaping_eq279():
    """k(d) of Eq. 279 with a = 50, eps = 1e-4 (Fig. 49): ~0 for a healthy cluster, ~1 near singular."""
    k = [1.0 - shaped(d) for d in (1.0, 0.5, 0.1, 0.05, 0.01, 0.0)]
    assert k[0] < 0.006 and k[1] < 0.021
    assert abs(k[2] - (1 - (0.1 / 0.1001) ** (50 / 0.1001))) < 1e-12
    assert 0.35 < k[2] < 0.45 and 0.8 < k[3] < 0.9 and k[4] > 0.99 and k[5] == 1.0
    assert np.all(np.diff(k[:5]) > 0)  # increasing (k(0.01) = 1 - e^-49)


def test_ssa_table11():
    """Table 11: (dyn, cmg) near/far -> k1, k2 LOW/HIGH."""
    near, far = 1e-4, 0.9
    states = {
        ("near", "near"): (near, near),
        ("near", "far"): (near, far),
        ("far", "near"): (far, near),
        ("far", "far"): (far, far),
    }
    expect = {
        ("near", "near"): ("LOW", "LOW"),
        ("near", "far"): ("HIGH", "LOW"),
        ("far", "near"): ("HIGH", "HIGH"),
        ("far", "far"): ("HIGH", "LOW"),
    }
    for key, (c, d) in states.items():
        k1, k2 = scale_factors("ssa", c, d)
        level = (
            "HIGH" if k1 > 0.9 else "LOW" if k1 < 0.1 else "MID",
            "HIGH" if k2 > 0.9 else "LOW" if k2 < 0.1 else "MID",
        )
        assert level == expect[key], (key, k1, k2)
    assert scale_factors("basic", 0.0, 0.0) == (1.0, 0.0)
    assert scale_factors("csa", 1.0, 1.0)[1] < 0.006


def test_cluster_measure(elbow):
    assert abs(cluster_singularity(elbow.cmg, np.full(3, -math.pi / 4)) - math.sqrt(0.5)) < 1e-12
    assert cluster_singularity(elbow.cmg, np.array([math.pi / 2, 0.0, 0.3])) < 1e-15  # Titus 1998, Sec. 6.2


def test_cmg_smm_conserves_total_angular_momentum(elbow):
    """No external wrench: L_SMM + R_B h_cmg is constant while the SMM's own momentum changes a lot."""
    q0 = elbow.configuration(arm=[0.0, -math.pi / 4, math.pi / 2])
    g0 = np.full(3, -math.pi / 4)
    ctl = CMGController(elbow, Step([1.0, 0.0, 1.5]), CMGSettings(law="basic", K1=0.12, K2=1000.0))

    def observe(t, q, v, x, _u):
        cmd = ctl.command(t, q, v, x)
        return {
            "H": total_angular_momentum(elbow, q, v, x),
            "L": smm.momentum(elbow, q, v).angular,
            "P": smm.momentum(elbow, q, v).linear,
            "applied": cmd.info["base_torque"],
            "commanded": -1000.0 * (v[3:6] - cmd.info["rates_c"][:3]),
        }

    tr = simulate_dynamics(
        elbow.model,
        closed_loop(elbow, ctl),
        q0,
        np.zeros(elbow.model.nv),
        x0=g0,
        duration=3.0,
        dt=0.01,
        options=RunOptions(observe=observe),
    )
    o = tr.outputs
    assert np.abs(o["L"]).max() > 5.0  # the SMM (base + arm) took up momentum from the rotors
    assert np.abs(o["H"] - o["H"][0]).max() < 1e-5  # measured 3e-6
    assert np.abs(o["P"]).max() < 2e-5  # a couple: no linear momentum (measured 5e-6, first step)
    # Eq. 270 realises the inner loop's effective torque (Eq. 254) exactly
    np.testing.assert_allclose(o["applied"], o["commanded"], atol=1e-8)
    assert tr.x.shape == (301, 3)


def test_cmg_feedforward_and_laws_conserve_momentum(elbow):
    """Eq. 195 inside the CMG loop and the CSA law: total momentum still conserved, step progressing."""
    q0 = elbow.configuration(arm=[0.0, -math.pi / 4, math.pi / 2])
    g0 = np.full(3, -math.pi / 4)
    target = np.array([1.0, 0.0, 1.5])
    for law in ("basic", "csa"):
        ctl = CMGController(elbow, Step(target), CMGSettings(law=law, K1=0.12, K2=1000.0, feedforward=True))
        tr = simulate_dynamics(
            elbow.model,
            closed_loop(elbow, ctl),
            q0,
            np.zeros(elbow.model.nv),
            x0=g0,
            duration=2.0,
            dt=0.01,
            options=RunOptions(
                record_every=10,
                observe=lambda t, q, v, x, _u, ctl=ctl: {
                    "H": total_angular_momentum(elbow, q, v, x),
                    "r": ctl.rates_command(t, q, x)[1]["r"],
                },
            ),
        )
        H = tr.outputs["H"]
        assert tr.stop_reason is None
        assert np.abs(H - H[0]).max() < 3e-5  # measured 1.0e-5 (RK4 error of the initial transient)
        err = np.linalg.norm(tr.outputs["r"] - target, axis=1)
        assert err[-1] < 0.85 * err[0]  # e^(-0.12 * 2) = 0.79 for the ideal outer loop


# ---------------------------------------------------------------- App. D.2: bidirectional planner


@pytest.fixture(scope="module")
def planner_rr():
    import pinocchio as pin

    from smm_dynamics.control.bidirectional import Planner, PlannerSettings

    robot = smm.load("titus_rr")
    com = pin.centerOfMass(robot.model, robot.create_data(), robot.configuration(arm=[1.0, 1.5])).copy()
    return {tr: Planner(robot, com, PlannerSettings(translation=tr)) for tr in (True, False)}


def test_bidirectional_G_is_the_zero_momentum_velocity(planner_rr):
    """Eq. 345: G theta_dot is the free-floating state velocity (momentum relations), and r_0 from the
    fixed centre of mass moves as the linear-momentum relation says (central differences, 1e-6)."""
    from smm_dynamics.momentum import free_floating_velocity

    p = planner_rr[True]
    z, th_dot = np.array([0.3, 1.0, 1.5]), np.array([0.4, -0.7])
    q = p.configuration(z)
    v = free_floating_velocity(p.robot, q, th_dot)
    R = p.robot.base_rotation(q)[:2, :2]
    np.testing.assert_allclose(p.G(z) @ th_dot, np.concatenate([R @ v[:2], [v[2]], th_dot]), atol=1e-12)
    z_dot, h = np.concatenate([[v[2]], th_dot]), 1e-6
    fd = (p.state(z + h * z_dot) - p.state(z - h * z_dot)) / (2 * h)
    np.testing.assert_allclose(fd, p.G(z) @ th_dot, atol=1e-7)
    assert planner_rr[False].G(z).shape == (3, 2)


@pytest.mark.parametrize("translation", [True, False])
def test_bidirectional_plan_meets_in_the_middle(planner_rr, translation):
    """Eqs. 355-359: V never rises, the halves meet within tol, the trajectory runs X_0 -> X_d, and
    every plan step keeps the angular momentum zero (base angle rate = V_ang theta_dot, to RK4 order)."""
    from smm_dynamics.momentum import momentum

    p = planner_rr[translation]
    a, b = np.array([0.0, 1.0, 1.5]), np.array([0.3, 0.6, 1.2])
    plan = p.plan(a, b)
    assert plan.converged and plan.stop_reason.startswith("converged")
    assert np.all(np.diff(plan.lyapunov) <= 1e-12)
    # Eq. 355 with K = I: V_dot = -|P dx|^2 >= -2 V (P the projection on range K_hat), so
    # V >= V0 exp(-2 t); without translation K_hat (3 x 4) has full row rank, P = I and V = V0 exp(-2 t)
    V0, tol = plan.lyapunov[0], p.settings.tol
    decay = V0 * np.exp(-2.0 * plan.t)
    if translation:
        assert np.all(plan.lyapunov >= decay * (1 - 1e-6))
    else:
        np.testing.assert_allclose(plan.lyapunov, decay, rtol=1e-5)
        assert plan.t_f == pytest.approx(0.5 * math.log(2 * V0 / tol**2), abs=p.settings.dt)
    assert plan.lyapunov[0] == pytest.approx(p.lyapunov(a, b), rel=1e-12)
    assert np.linalg.norm(p.state(plan.z1[-1]) - p.state(plan.z2[-1])) <= 1e-4
    t, z = plan.trajectory()
    assert t[0] == 0.0 and t[-1] == pytest.approx(2 * plan.t_f) and np.all(np.diff(t) > 0)
    np.testing.assert_array_equal(z[0], a)
    np.testing.assert_array_equal(z[-1], b)
    i, h = 3, plan.t[4] - plan.t[3]  # the plan's velocity by central differences at a sample
    q_m, q, q_p = (p.configuration(plan.z1[k]) for k in (i - 1, i, i + 1))
    R = p.robot.base_rotation(q)[:2, :2]
    v = np.concatenate([R.T @ (q_p[:2] - q_m[:2]), (plan.z1[i + 1] - plan.z1[i - 1])]) / (2 * h)
    m = momentum(p.robot, q, v)
    scale = np.abs(v).max() * p.robot.total_mass
    assert abs(m.angular[2]) < 1e-3 * scale and np.abs(m.linear[:2]).max() < 1e-3 * scale


def test_bidirectional_settings_are_checked(planner_rr):
    from smm_dynamics.control.bidirectional import Planner, PlannerSettings

    for bad in ({"gain": 0.0}, {"tol": float("nan")}, {"dt": -1.0}, {"max_time": True}, {"translation": 1}):
        with pytest.raises(InvalidParameter):
            PlannerSettings(**bad)
    with pytest.raises(InvalidParameter, match="planar"):
        Planner(smm.load("titus_elbow"), np.zeros(3))
    with pytest.raises(ShapeError):
        planner_rr[True].plan([0.0, 1.0], [0.0, 1.0, 1.0])
    with pytest.raises(InvalidParameter):
        planner_rr[True].plan([0.0, 1.0, float("inf")], [0.0, 1.0, 1.0])
