"""The Titus 1998 scenarios (Titus 1998, Ch. 5-6): tracking bounds from the gains, Fig. 28, Tables 7-9, Figs. 45-52."""

from __future__ import annotations

import math

import numpy as np
import pytest

import smm_dynamics as smm
import smm_dynamics.scenarios as scenarios
from smm_dynamics.control import RMRC, RMRCSettings, Step, rate_layout, reduced_terms
from smm_dynamics.exceptions import InvalidParameter, ShapeError

MANEUVERS = {
    "maneuver1": ("ff", "rc", "std", "bac", "rbtc"),
    "maneuver2": ("ff", "rc", "std", "bac", "rbtc"),
    "maneuver3": ("ff", "ff-sr", "bac", "bac-ramp", "rbtc"),
}


@pytest.fixture(scope="module")
def runs():
    """Every Chapter 5 scenario once with its defaults (about 15 s)."""
    return {f"{m}-{v}": scenarios.run(f"titus1998-{m}-{v}") for m, vs in MANEUVERS.items() for v in vs}


@pytest.fixture(scope="module")
def rr():
    return smm.load("titus_rr")


def test_registered():
    names = [n for n in scenarios.names() if n.startswith("titus1998-")]
    assert len(names) == 22
    assert "titus1998-cmg-step" in names and "titus1998-maneuver3-ff-sr" in names
    p = scenarios.parameters("titus1998-maneuver1-bac")
    assert (p["K1"], p["K2"]) == (0.6, 100.0)  # Table 6
    assert (
        scenarios.parameters("titus1998-maneuver1-ff")["K1"],
        scenarios.parameters("titus1998-maneuver1-ff")["K2"],
    ) == (
        0.75,
        50.0,
    )  # Table 4
    assert scenarios.parameters("titus1998-cmg-step")["K1"] == 0.12


def _inner_pole(robot, res):
    """p2 = K2 / lambda_max(M~) over the run: the slowest inner-loop rate [1/s]."""
    n1, _ = rate_layout(robot, res.parameters["mode"])
    data = robot.create_data()
    lam = max(
        np.linalg.eigvalsh(reduced_terms(robot, data, q, v, n1)[0]).max()
        for q, v in zip(res.q[::4], res.v[::4], strict=True)
    )
    return res.parameters["K2"] / lam


def _bound(e0, K1, p2, t):
    """Two-pole model of Sec. 5.1.5: outer pole K1, inner pole p2; |e(t)| <= e0 p2/(p2-K1) exp(-K1 t).

    The step response of e_dot = -s, s_dot = p2 (K1 e - s) is bounded by its slow mode with that
    amplitude; a factor 2 covers the nonlinear coupling the linear model leaves out.
    """
    assert p2 > K1
    return 2.0 * e0 * p2 / (p2 - K1) * math.exp(-K1 * t)


@pytest.mark.parametrize("key", ["maneuver1-ff", "maneuver1-bac", "maneuver1-rbtc", "maneuver3-bac", "maneuver3-rbtc"])
def test_step_maneuvers_track_within_gain_bound(runs, rr, key):
    res = runs[key]
    p = res.parameters
    assert res.metrics["stop_reason"] is None
    e0 = float(np.linalg.norm(res.r[0] - res.r_d[0]))
    assert 0.69 < e0 < 0.8  # "about 0.7 meters"
    p2 = _inner_pole(rr, res)
    bound = _bound(e0, p["K1"], p2, res.t[-1])
    assert res.metrics["final_error_m"] < bound, (res.metrics["final_error_m"], bound)
    assert res.metrics["final_error_m"] < 3e-3  # measured 4e-5 ... 2.8e-3


@pytest.mark.parametrize("variant", ["ff", "bac", "rbtc"])
def test_arc_maneuver_tracks(runs, rr, variant):
    """Maneuver Two: ramp along a half circle for 10 s, then hold.

    Without the desired-velocity feedforward (Fig. 17, the default) the end-effector lags
    ``speed / K1`` behind the reference at t = 10 s (the chord of that arc); the lag then decays with K1.
    """
    res = runs[f"maneuver2-{variant}"]
    p = res.parameters
    radius = float(np.linalg.norm(res.r[0] - np.asarray(p["arc_center"])))
    speed = radius * abs(p["arc_sweep"]) / p["arc_time"]
    lag = speed / p["K1"]
    # measured 0.121 / 0.130 (GJM), 0.094 / 0.098 (BAC, RBTC): the chord is shorter than the arc
    assert 0.85 * lag < res.metrics["error_at_ramp_end_m"] < lag
    p2 = _inner_pole(rr, res)
    bound = _bound(lag, p["K1"], p2, res.t[-1] - p["arc_time"])
    assert res.metrics["final_error_m"] < bound, (res.metrics["final_error_m"], bound)
    # the path is followed to a few centimetres (Titus 1998: about 0.02-0.04 m); measured 0.013-0.023
    assert res.metrics["max_path_deviation_m"] < 0.04


def _mid_arc(rr, **overrides):
    """``(theta_2, cosine)`` at t = 5 s of the Maneuver Two GJM run: the elbow angle [rad] and the cosine
    between the base-induced end-effector velocity and the required one."""
    from smm_dynamics.jacobians import base_controlled_jacobian

    res = scenarios.run("titus1998-maneuver2-ff", record_every=1, duration=5.0, **overrides)
    p = res.parameters
    q, v = res.q[-1], res.v[-1]
    vb = base_controlled_jacobian(rr, q)[:, :3] @ v[:3]
    c = np.asarray(p["arc_center"])
    a0 = math.atan2(res.r[0][1] - c[1], res.r[0][0] - c[0])
    a = a0 + 0.5 * p["arc_sweep"]
    need = math.copysign(1.0, p["arc_sweep"]) * np.array([-math.sin(a), math.cos(a)])
    return float(q[-1]), float(vb @ need / np.linalg.norm(vb))


def test_maneuver2_geometry_satisfies_the_text(runs, rr):
    """Sec. 5.2: a half circle from A whose radius gives the 0.13 m lag at t = 10 s (u / K1 with
    K1 = 0.75), and whose mid-point is the most folded arm among the neighbouring directions and the
    other sense, with the base pushing the end-effector nearly against the required direction."""
    p = scenarios.parameters("titus1998-maneuver2-ff")
    A = np.array([0.1339746, 1.3660254])
    R = 0.13 * 0.75 * p["arc_time"] / math.pi
    assert np.linalg.norm(np.asarray(p["arc_center"]) - A) == pytest.approx(R, abs=1e-3)
    assert runs["maneuver2-ff"].metrics["error_at_ramp_end_m"] == pytest.approx(0.13, rel=0.1)  # measured 0.121
    th, cos = _mid_arc(rr)
    assert th == pytest.approx(2.267, abs=0.01) and cos < -0.9  # 130 deg, cosine -0.93
    for psi, sweep in ((math.radians(15), math.pi), (math.radians(-15), math.pi), (0.0, -math.pi)):
        c = A + R * np.array([math.cos(psi), math.sin(psi)])
        assert _mid_arc(rr, arc_center=c.tolist(), arc_sweep=sweep)[0] < th


def test_arc_with_velocity_feedforward_has_no_lag():
    """Eq. 187 as printed (with r_dot_d): the lag at t = 10 s is the inner loop's only (mm, not 0.12 m)."""
    res = scenarios.run("titus1998-maneuver2-ff", velocity_feedforward=True)
    assert res.metrics["error_at_ramp_end_m"] < 0.02  # measured 0.006 (inner-loop lag and curvature)


def test_maneuver1_geometry_satisfies_the_text(rr):
    """Sec. 5.3.2: at A all three controllers command positive joint rates, the free-floating base
    turns negative and the simple BAC commands a positive base rate; B lies in the middle of the arc
    of step directions where all five signs hold (215.5-225.0 deg), 0.7 m from A.
    """
    from smm_dynamics.momentum import free_floating_velocity

    p = scenarios.parameters("titus1998-maneuver1-ff")
    q0 = rr.configuration(arm=p["arm0"])
    A = RMRC(rr, Step([0.0, 0.0])).position(q0)

    def signs(direction_deg):
        u = np.array([math.cos(math.radians(direction_deg)), math.sin(math.radians(direction_deg))])
        s = {
            m: RMRC(rr, Step(A + 0.7 * u), RMRCSettings(mode=m)).rates_command(0.0, q0)[0]
            for m in ("free-floating", "bac", "rbtc")
        }
        base = free_floating_velocity(rr, q0, s["free-floating"])[2]
        return [
            s["free-floating"].min() > 0,
            s["bac"][1:].min() > 0,
            s["rbtc"][1:].min() > 0,
            base < 0,
            s["bac"][0] > 0,
        ]

    B = np.asarray(p["target"])
    assert np.linalg.norm(B - A) == pytest.approx(0.7, abs=1e-3)
    assert math.degrees(math.atan2(*(B - A)[::-1])) % 360 == pytest.approx(220.0, abs=0.1)
    assert all(signs(220.0)) and all(signs(216.0)) and all(signs(224.5))
    assert not all(signs(214.5)) and not all(signs(226.0))


def test_free_floating_momentum_stays_zero(runs):
    for key in ("maneuver1-ff", "maneuver2-ff", "maneuver3-ff-sr"):
        assert runs[key].metrics["max_angular_momentum_N_m_s"] < 5e-5  # measured <= 1.2e-5
        assert runs[key].metrics["base_torque_metric_N_m_s"] == 0.0
    # BAC changes the angular momentum by its base torque
    assert runs["maneuver1-bac"].metrics["max_angular_momentum_N_m_s"] > 5.0


def test_maneuver3_pinv_blows_up_sr_stays_bounded(runs):
    """Fig. 28: GJM + pseudoinverse demands unbounded rates; the SR inverse bounds them but is trapped."""
    pinv, sr = runs["maneuver3-ff"], runs["maneuver3-ff-sr"]
    assert pinv.metrics["stop_reason"].startswith("rate")  # above rate_limit = 20 rad/s
    assert pinv.metrics["t_end_s"] < 2.0
    assert np.abs(pinv.v[-1][3:]).max() > 20.0
    assert pinv.metrics["min_sigma"] < 0.1
    assert sr.metrics["stop_reason"] is None and sr.t[-1] == 12.0
    assert sr.metrics["peak_rate_command"] < 2.0  # measured 1.48 rad/s
    assert np.abs(sr.v[:, 3:]).max() < 2.0
    assert sr.metrics["min_sigma"] < 1e-3  # it sits on the dynamic singularity
    assert sr.metrics["final_error_m"] > 0.3  # trapped (measured 0.41 m)
    # with base attitude control the same step succeeds (Fig. 30)
    for key in ("maneuver3-bac", "maneuver3-rbtc"):
        assert runs[key].metrics["final_error_m"] < 3e-3


def test_rbtc_uses_less_base_torque_than_bac(runs):
    """Tables 7-9: RBTC's base-torque integral is below the simple BAC's in every maneuver."""
    for m in ("maneuver1", "maneuver2", "maneuver3"):
        rbtc = runs[f"{m}-rbtc"].metrics["base_torque_metric_N_m_s"]
        bac = runs[f"{m}-bac"].metrics["base_torque_metric_N_m_s"]
        assert rbtc < 0.9 * bac, (m, rbtc, bac)  # measured ratios 0.46, 0.56, 0.78
    # total torque: RBTC below BAC on One and Two; on Three 6 % above (the document: "a slight edge to RBTC")
    tot = {
        m: [runs[f"{m}-{v}"].metrics["torque_metric_N_m_s"] for v in ("rbtc", "bac")]
        for m in ("maneuver1", "maneuver2", "maneuver3")
    }
    assert tot["maneuver1"][0] < tot["maneuver1"][1] and tot["maneuver2"][0] < tot["maneuver2"][1]
    assert tot["maneuver3"][0] == pytest.approx(tot["maneuver3"][1], rel=0.1)


def test_maneuver1_path_ordering(runs):
    """Table 7: GJM and RBTC track the straight line better than the simple BAC."""
    path = {v: runs[f"maneuver1-{v}"].metrics["path_metric_m_s"] for v in ("ff", "bac", "rbtc")}
    assert path["ff"] < path["bac"] and path["rbtc"] < path["bac"], path


def test_result_persistence(runs, tmp_path):
    res = runs["maneuver1-ff"]
    res.save(tmp_path)
    back = type(res).load(tmp_path)
    np.testing.assert_array_equal(back.r, res.r)
    assert back.metrics["final_error_m"] == pytest.approx(res.metrics["final_error_m"])


# --------------------------------------------------------------------------- Chapter 6


@pytest.fixture(scope="module")
def cmg_gain_sweep():
    return {K1: scenarios.run("titus1998-cmg-step", K1=K1, duration=4.0) for K1 in (0.06, 0.12, 0.18)}


@pytest.fixture(scope="module")
def cmg_step_sweep():
    ri = np.array([1.414, 0.0, 1.0])
    u = np.array([-0.414, 0.0, 0.5]) / math.hypot(0.414, 0.5)
    return {
        s: scenarios.run("titus1998-cmg-step", target=(ri + s * u).tolist(), duration=4.0) for s in (0.5, 0.65, 0.81)
    }


def test_cmg_larger_gain_drives_det_D_to_zero(cmg_gain_sweep):
    """Figs. 45-46: the minimum of |det D| falls with K1; above the threshold the cluster goes singular."""
    d = [cmg_gain_sweep[K1].metrics["min_det_D"] for K1 in (0.06, 0.12, 0.18)]
    assert d[0] > d[1] > d[2]  # measured 0.61, 0.19, < 1e-3
    assert d[1] > 0.1
    assert cmg_gain_sweep[0.12].metrics["stop_reason"] is None
    assert cmg_gain_sweep[0.18].metrics["stop_reason"].startswith("CMG singularity")
    # the peak demand comes early in the step (Titus 1998: "initially demands high angular acceleration")
    assert cmg_gain_sweep[0.12].metrics["t_min_det_D_s"] < 2.0
    for res in cmg_gain_sweep.values():
        assert res.metrics["total_momentum_drift_N_m_s"] < 1e-4


def test_cmg_larger_step_drives_det_D_to_zero(cmg_step_sweep):
    """Figs. 47-48: at K1 = 0.12 a step of 0.81 m saturates the cluster, smaller steps do not."""
    d = [cmg_step_sweep[s].metrics["min_det_D"] for s in (0.5, 0.65, 0.81)]
    assert d[0] > d[1] > d[2]
    assert abs(cmg_step_sweep[0.65].metrics["step_size_m"] - 0.65) < 1e-3
    assert cmg_step_sweep[0.81].metrics["stop_reason"].startswith("CMG singularity")
    assert cmg_step_sweep[0.65].metrics["stop_reason"] is None


def test_csa_avoids_the_cmg_singularity():
    """Figs. 50-52: at K1 = 0.24 the basic controller saturates the cluster; CSA shifts load to the arm."""
    basic = scenarios.run("titus1998-cmg-step", K1=0.24, duration=4.0)
    csa = scenarios.run("titus1998-cmg-csa", duration=4.0)
    assert basic.metrics["stop_reason"].startswith("CMG singularity")
    assert csa.metrics["stop_reason"] is None
    assert csa.metrics["min_det_D"] > 0.05  # measured 0.09
    assert csa.metrics["max_k2"] > 0.3  # the free-floating task was phased in
    err = np.linalg.norm(csa.r - np.asarray(csa.parameters["target"]), axis=1)
    assert err[-1] < 0.5 * err[0]  # and the end-effector keeps moving


def test_large_step_csa_meets_dynamic_singularity_ssa_passes():
    """Sec. 6.3.2, Figs. 53-56: at K1 = 0.2 CSA drives c (Eq. 280) to ~0 and the joint rates explode;
    SSA lowers k1 near the dynamic singularity and keeps going (the full 40 s run arrives, error 8e-4 m).
    """
    from smm_dynamics.control import scale_factors

    csa = scenarios.run("titus1998-cmg-csa-large", duration=7.0)
    assert csa.metrics["stop_reason"].startswith("rate")  # measured at t = 5.9 s
    assert 5.0 < csa.metrics["t_end_s"] < 7.0
    assert csa.metrics["min_c"] < 0.03  # measured 0.006 (0.013 in the 7 s run)
    ssa = scenarios.run("titus1998-cmg-ssa", duration=11.0)
    assert ssa.metrics["stop_reason"] is None
    assert ssa.metrics["min_c"] < 1e-3  # it passes the dynamic singularity ...
    assert ssa.metrics["min_k1"] < 0.6  # ... slowed down (measured k1 = 0.49)
    assert np.abs(ssa.v[:, 6:]).max() < 2.0  # with bounded joint rates
    assert ssa.metrics["total_momentum_drift_N_m_s"] < 1e-4  # measured 3e-6
    for c, d, k1, k2 in zip(ssa.c, ssa.d, ssa.k1, ssa.k2, strict=True):
        assert (k1, k2) == pytest.approx(scale_factors("ssa", c, d), abs=1e-12)
    err = np.linalg.norm(ssa.r - np.asarray(ssa.parameters["target"]), axis=1)
    assert err[-1] < 0.5 * err[0]


def test_plots(runs, cmg_gain_sweep, tmp_path):
    from smm_dynamics.exceptions import InvalidParameter
    from smm_dynamics.viz.plots_titus import plot_result

    paths = plot_result(runs["maneuver2-rbtc"], tmp_path / "m2")
    assert sorted(p.name for p in paths) == ["error.png", "path.png", "torque.png"]
    paths = plot_result(cmg_gain_sweep[0.12], tmp_path / "cmg")
    assert sorted(p.name for p in paths) == ["det_D.png", "end_effector.png", "scale_factors.png"]
    assert all(p.stat().st_size > 1000 for p in paths)
    with pytest.raises(InvalidParameter):
        plot_result(type(runs["maneuver1-ff"])(np.zeros(1), {}, kind="cmg_satellite"), tmp_path)


def test_feedforward_eq195_tracks_like_eq200(runs):
    """Eq. 195 (C~ feedforward) instead of Eq. 200: the step converges as well, momentum stays zero.

    The path is not better: Eq. 195 drops M~ theta_ddot_c (footnote 9), which is large at the start
    of a step; measured path metric 0.34 m s against 0.10 m s with Eq. 200.
    """
    ff = scenarios.run("titus1998-maneuver1-ff", feedforward=True)
    assert ff.metrics["final_error_m"] < 1e-3
    assert ff.metrics["max_angular_momentum_N_m_s"] < 5e-5
    assert ff.metrics["max_path_deviation_m"] < 0.2
    assert ff.metrics["path_metric_m_s"] > runs["maneuver1-ff"].metrics["path_metric_m_s"]


# --------------------------------------------------------------------------- Chapter 5 variants


def test_momentum_constrained_jacobian_tracks_better(runs):
    """Table 4 / Sec. 5.2: path error GJM < reaction compensation < standard Jacobian on Maneuver One
    (the document: "twice as well ... four times better"; measured 2.8x and 3.3x), max deviations
    below 0.02 m (GJM), about 0.04 m (RC, document 0.06) and 0.1 m (standard, document 0.2).
    """
    path = {v: runs[f"maneuver1-{v}"].metrics["path_metric_m_s"] for v in ("ff", "rc", "std")}
    assert path["ff"] < path["rc"] < path["std"]
    assert 2.0 < path["rc"] / path["ff"] < 4.0 and path["std"] / path["ff"] > 3.0
    dev = {v: runs[f"maneuver1-{v}"].metrics["max_path_deviation_m"] for v in ("ff", "rc", "std")}
    assert dev["ff"] < 0.02 < dev["rc"] < 0.06 < dev["std"]
    for v in ("rc", "std"):  # free-floating: the momentum stays zero, the step is reached
        assert runs[f"maneuver1-{v}"].metrics["max_angular_momentum_N_m_s"] < 5e-5
        assert runs[f"maneuver1-{v}"].metrics["reaches_target"]


def test_reaction_compensation_removes_the_base_induced_velocity(rr):
    """Fig. 18: r_dot_c(reaction) = r_dot_c(standard) - J_b v_B for the same state."""
    from smm_dynamics.jacobians import base_controlled_jacobian

    q = rr.configuration(arm=[0.9, 1.4])
    v = np.array([0.02, -0.01, 0.05, 0.3, -0.2])
    std = RMRC(rr, Step([0.2, 1.0]), RMRCSettings(mode="standard"))
    rc = RMRC(rr, Step([0.2, 1.0]), RMRCSettings(mode="reaction"))
    J = base_controlled_jacobian(rr, q)
    s_std, _ = std.rates_command(0.0, q)
    s_rc, _ = rc.rates_command(0.0, q, v)
    np.testing.assert_allclose(J[:, 3:] @ (s_std - s_rc), J[:, :3] @ v[:3], atol=1e-12)
    with pytest.raises(InvalidParameter):
        rc.rates_command(0.0, q)


def test_rbtc_normaliser_domains(rr):
    """Eq. 249: the torus maximum sits on the folded arm (50.37, theta_2 = pi); over the
    collision-free configurations it is 25.35 (outstretched arm), and the folded arm collides."""
    from smm_dynamics.scenarios.titus1998_rbtc import collision_free, normaliser

    assert normaliser(rr, "torus") == pytest.approx(50.37, abs=0.01)
    assert normaliser(rr, "collision-free") == pytest.approx(25.35, abs=0.01)
    assert not collision_free(rr, np.array([0.0, math.pi]))  # link 2 on link 1, tip on the shoulder
    assert not collision_free(rr, np.array([2.0, 0.3]))  # link 1 inside the base
    assert collision_free(rr, np.array([math.pi / 3, math.pi / 2]))  # start A
    with pytest.raises(InvalidParameter):
        normaliser(rr, "reachable")


def test_rbtc_base_torque_ratio_by_normaliser_domain(runs):
    """Tables 7-9: RBTC/BAC base-torque ratio. Collision-free normaliser (default): 0.46 / 0.56 /
    0.78 (document 0.28 / 0.53 / 0.43); torus normaliser: k halves and RBTC moves towards BAC."""
    ratio = {
        m: runs[f"{m}-rbtc"].metrics["base_torque_metric_N_m_s"] / runs[f"{m}-bac"].metrics["base_torque_metric_N_m_s"]
        for m in ("maneuver1", "maneuver2", "maneuver3")
    }
    assert ratio["maneuver1"] < 0.5 and ratio["maneuver2"] < 0.6 and ratio["maneuver3"] < 0.85, ratio
    torus = scenarios.run("titus1998-maneuver1-rbtc", normaliser_domain="torus")
    assert torus.metrics["mean_k"] == pytest.approx(runs["maneuver1-rbtc"].metrics["mean_k"] * 25.35 / 50.37, rel=0.15)
    assert torus.metrics["base_torque_metric_N_m_s"] > runs["maneuver1-rbtc"].metrics["base_torque_metric_N_m_s"]


def test_maneuver3_bac_ramp(runs):
    """Footnote 11, Figs. 30-31: with a ramp input the BAC follows the line to D with far less torque."""
    ramp, step = runs["maneuver3-bac-ramp"], runs["maneuver3-bac"]
    assert ramp.metrics["stop_reason"] is None and ramp.metrics["reaches_target"]
    assert ramp.metrics["torque_metric_N_m_s"] < 0.5 * step.metrics["torque_metric_N_m_s"]  # 9.7 vs 33.3
    assert ramp.metrics["max_path_deviation_m"] < 0.3 * step.metrics["max_path_deviation_m"]  # 0.018 vs 0.080


def test_linearised_law_eq199(rr):
    """Eq. 199: with tau = -K2 e2 + C_avg s_c and constant s_c, V_dot = -2 e2^T K2 e2 + 2 e2^T (C_avg - C~) s_c
    (the factor 2 of Eq. 194 carried through), checked by central differences along a run."""
    from smm_dynamics.control import ConstantRates
    from smm_dynamics.sim import closed_loop, simulate_dynamics

    rates = np.array([0.2, -0.3])
    C_avg = np.array([[0.5, -1.0], [2.0, 0.3]])
    ctl = ConstantRates(rr, rates, K2=5.0, feedforward=False, c_avg=C_avg)
    q0 = rr.configuration(arm=[0.8, 1.2])
    tr = simulate_dynamics(rr.model, closed_loop(rr, ctl), q0, np.zeros(rr.model.nv), duration=0.4, dt=1e-3)
    V = np.array([ctl.lyapunov(q, v) for q, v in zip(tr.q, tr.v, strict=True)])
    data = rr.create_data()
    for i in (50, 150, 300):
        q, v = tr.q[i], tr.v[i]
        e = v[3:] - rates
        Ct = reduced_terms(rr, data, q, v, 3, rates)[1]
        expected = -2 * 5.0 * e @ e + 2 * e @ (C_avg @ rates - Ct)
        fd = (V[i + 1] - V[i - 1]) / (tr.t[i + 1] - tr.t[i - 1])
        assert fd == pytest.approx(expected, rel=2e-3, abs=1e-6)
    with pytest.raises(InvalidParameter):
        ConstantRates(rr, rates, K2=5.0, feedforward=True, c_avg=C_avg)
    with pytest.raises(ShapeError):
        ConstantRates(rr, rates, K2=5.0, feedforward=False, c_avg=np.eye(3))


def test_maneuver1_c_avg_scenario(runs):
    """Eq. 197 with C_avg from the Eq. 200 run: same convergence, path within 10 % of Eq. 200."""
    res = scenarios.run("titus1998-maneuver1-ff-cavg")
    assert res.metrics["reaches_target"]
    base = runs["maneuver1-ff"].metrics["path_metric_m_s"]
    assert res.metrics["path_metric_m_s"] == pytest.approx(base, rel=0.1)  # measured 0.0531 vs 0.0514


def test_rbtc_driving_cmgs_lowers_the_peak_here():
    """Sec. 6.3.1 says RBTC does not lower the peak base torque (often raises it), so it cannot avoid CMG
    singularities. Here (K2 = 1000, K1 = 0.12) RBTC's peak couple is 4.5x lower than the basic law's and
    the cluster stays far from singular: a mismatch, listed in docs/fidelity.md."""
    basic = scenarios.run("titus1998-cmg-step", duration=4.0)
    rbtc = scenarios.run("titus1998-cmg-rbtc", duration=4.0)
    assert rbtc.metrics["stop_reason"] is None
    assert rbtc.metrics["peak_base_torque_N_m"] < 0.3 * basic.metrics["peak_base_torque_N_m"]  # 9.3 vs 41.6 N m
    assert rbtc.metrics["min_det_D"] > 3 * basic.metrics["min_det_D"]  # 0.67 vs 0.19
    assert 0.0 < rbtc.k2.min() and rbtc.k2.max() <= 1.0  # k of Eq. 249 recorded as k2
    assert rbtc.metrics["total_momentum_drift_N_m_s"] < 1e-3  # measured 4e-4 (basic: 9e-6)


def test_collision_model_rejects_other_models():
    from smm_dynamics.scenarios.titus1998_rbtc import collision_free

    with pytest.raises(InvalidParameter, match="planar two-link"):
        collision_free(smm.load("titus_elbow"), np.zeros(3))


@pytest.fixture(scope="module")
def bidirectional():
    return scenarios.run("titus1998-maneuver3-bidirectional")


def test_bidirectional_plan_reaches_D_off_the_line(bidirectional, rr):
    """App. D.2, Figs. 28/30: the plan converges, starts at A, ends at D (end state of the BAC ramp run),
    and leaves the straight line; the tracking run conserves momentum until the GJM loop fails."""
    m = bidirectional.metrics
    assert m["plan_converged"] and m["plan_V_increase"] == 0.0
    assert m["plan_t_f_s"] < 15.0  # measured 9.7 s
    np.testing.assert_allclose(bidirectional["r_d"][0], [0.1339746, 1.3660254], atol=1e-6)  # A
    assert m["plan_end_error_m"] < 0.01  # measured 1.5 mm (the BAC ramp run's final error)
    assert m["plan_max_path_deviation_m"] > 0.5  # measured 1.73 m: "does not satisfy the path following"
    assert m["end_state_rad"][0] > 0.61  # D is reachable only with such a base angle
    assert m["base_torque_metric_N_m_s"] == 0.0
    L = np.abs(bidirectional["angular_momentum"][bidirectional.t <= 20.0]).max()
    assert L < 1e-3  # RK4 truncation at 10 ms (measured 2.5e-4 N m s); no external torque acts
    # the Fig. 17 loop loses the plan: the plan crosses a GJM singularity and runs at K = I speed
    assert not m["reaches_target"] and m["stop_reason"].startswith("rate")


def test_bidirectional_fallback_end_state_has_no_solution(runs, rr):
    """App. D.2 fallback (base attitude at the singularity): our D is out of reach there, in reach above 0.61 rad."""
    from smm_dynamics.scenarios.titus1998_bidirectional import reach_at, start_com

    p = scenarios.parameters("titus1998-maneuver3-bidirectional")
    robot, com = start_com(p)
    phi_stop = runs["maneuver3-ff"].metrics["final_base_angle_rad"]
    assert phi_stop == pytest.approx(-0.453, abs=0.01)
    D = np.asarray(p["target"])
    assert reach_at(robot, phi_stop, com, D) > 0.3  # measured 0.334 m
    assert reach_at(robot, 0.62, com, D) < 1e-6


def test_bidirectional_bac_end_state_keeps_the_centre_of_mass(runs, rr):
    """The BAC acts by a pure couple: its final state has the centre of mass of A (so X_d is a free-floating state)."""
    import pinocchio as pin

    d = rr.create_data()
    r = runs["maneuver3-bac-ramp"]
    c0 = pin.centerOfMass(rr.model, d, r.q[0]).copy()
    np.testing.assert_allclose(pin.centerOfMass(rr.model, d, r.q[-1]), c0, atol=1e-9)


def test_bidirectional_bad_end_state_source():
    with pytest.raises(InvalidParameter, match="end_state_source"):
        scenarios.run("titus1998-maneuver3-bidirectional", end_state_source="gjm")
