"""The Titus 1998 scenarios (Titus 1998, Ch. 5-6): tracking bounds from the gains, Fig. 28, Tables 7-9, Figs. 45-52."""

from __future__ import annotations

import math

import numpy as np
import pytest

import smm_dynamics as smm
import smm_dynamics.scenarios as scenarios
from smm_dynamics.control import rate_layout, reduced_terms

MANEUVERS = {
    "maneuver1": ("ff", "bac", "rbtc"),
    "maneuver2": ("ff", "bac", "rbtc"),
    "maneuver3": ("ff", "ff-sr", "bac", "rbtc"),
}


@pytest.fixture(scope="module")
def runs():
    """Every Chapter 5 scenario once with its defaults (about 10 s)."""
    return {f"{m}-{v}": scenarios.run(f"titus1998-{m}-{v}") for m, vs in MANEUVERS.items() for v in vs}


@pytest.fixture(scope="module")
def rr():
    return smm.load("titus_rr")


def test_registered():
    names = [n for n in scenarios.names() if n.startswith("titus1998-")]
    assert len(names) == 14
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
    assert 0.7 < e0 < 0.8  # "about 0.7 meters"
    p2 = _inner_pole(rr, res)
    bound = _bound(e0, p["K1"], p2, res.t[-1])
    assert res.metrics["final_error_m"] < bound, (res.metrics["final_error_m"], bound)
    assert res.metrics["final_error_m"] < 3e-3  # measured 4e-5 ... 2.8e-3


@pytest.mark.parametrize("variant", ["ff", "bac", "rbtc"])
def test_arc_maneuver_tracks(runs, rr, variant):
    """Maneuver Two: ramp along a half circle for 10 s, then hold; lag error V/p2 decays with K1 after."""
    res = runs[f"maneuver2-{variant}"]
    p = res.parameters
    radius = float(np.linalg.norm(res.r[0] - np.asarray(p["arc_center"])))
    speed = radius * abs(p["arc_sweep"]) / p["arc_time"]
    p2 = _inner_pole(rr, res)
    bound = _bound(speed / p2, p["K1"], p2, res.t[-1] - p["arc_time"])
    assert res.metrics["final_error_m"] < bound, (res.metrics["final_error_m"], bound)
    # the path is followed to a few centimetres (Titus 1998: about 0.02-0.04 m)
    assert res.metrics["max_path_deviation_m"] < 0.035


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
        assert rbtc < 0.9 * bac, (m, rbtc, bac)  # measured ratios 0.72, 0.80, 0.76
        assert runs[f"{m}-rbtc"].metrics["torque_metric_N_m_s"] < runs[f"{m}-bac"].metrics["torque_metric_N_m_s"]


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
    from smm_dynamics.scenarios.titus1998 import plot_result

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
