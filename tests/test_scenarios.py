"""Scenario registry, Result persistence and plots, and the qualitative claims of Valk et al. 2018, Sec. VI
in our runs of the Valk 2018 scenarios."""

from __future__ import annotations

import json

import numpy as np
import pytest

import smm_dynamics.scenarios as scenarios
from smm_dynamics.exceptions import InvalidParameter, ShapeError, SMMError, UnknownScenario
from smm_dynamics.result import Result

EXPECTED = [
    "berry2016-fall-dsr",
    "berry2016-fall-sw",
    "valk2018-fig4-dsea",
    "valk2018-fig5-dsea",
    "valk2018-fig5-odsr",
    "valk2018-fig6-dsea",
    "valk2018-fig6-odsr",
    "valk2018-fig7-dsea",
    "valk2018-fig7-odsr",
]


@pytest.fixture(scope="module")
def runs():
    """Each Valk 2018 scenario once (about 8 s in total)."""
    return {name: scenarios.run(name) for name in EXPECTED if name.startswith("valk2018")}


# --------------------------------------------------------------------------- registry


def test_names_and_parameters():
    names = scenarios.names()
    assert names == sorted(names) and set(EXPECTED) <= set(names)  # other papers register theirs too
    p = scenarios.parameters("valk2018-fig5-odsr")
    assert p["law"] == "odsr"
    assert p["law_parameters"] == {"weights": [1e-3, 0.1, 0.1, 0.1]}
    assert scenarios.parameters("valk2018-fig6-odsr")["law_parameters"] == {"weights": [1.0, 1.0, 1.0, 1.0]}
    assert p["body_inertia"] == [214.0, 201.0, 500.0]  # Table 2 prints 50 for z
    assert p["J_T"] == [0.01, 0.01, 0.02]  # massless gimbal frames: J_T = J_W
    fig7 = scenarios.parameters("valk2018-fig7-dsea")
    assert fig7["M_ref"] is None and fig7["external_moment"] == [0.5, 0.0, 0.0]
    assert (fig7["k_p"], fig7["k_v"], fig7["duration"]) == (7.0, 3.0, 40.0)
    assert scenarios.parameters("valk2018-fig6-dsea")["gamma0"] == pytest.approx([-np.pi / 2, np.pi, np.pi / 2, 0.0])
    b = scenarios.parameters("berry2016-fall-dsr")
    assert (b["n"], b["rotor_speed"], b["u_max"], b["p_max"], b["k_gimbal"]) == (2, 1650.0, 10.0, 80.0, 500.0)
    # parameters() is a copy
    p["duration"] = -1.0
    assert scenarios.parameters("valk2018-fig5-odsr")["duration"] == 6.0
    assert "Fig. 5" in scenarios.describe("valk2018-fig5-dsea")


def test_unknown_name_and_override():
    with pytest.raises(UnknownScenario) as exc:
        scenarios.run("valk2018-fig9")
    assert "valk2018-fig5-dsea" in exc.value.available
    with pytest.raises(InvalidParameter) as exc2:
        scenarios.run("valk2018-fig5-dsea", durration=1.0)
    assert exc2.value.name == "durration"
    with pytest.raises(InvalidParameter):
        scenarios.run("valk2018-fig5-dsea", law="magic", duration=0.05)


@pytest.mark.parametrize(
    ("name", "overrides", "key", "exc"),
    [
        ("valk2018-fig5-dsea", {"duration": "6"}, "duration", InvalidParameter),
        ("valk2018-fig5-dsea", {"duration": float("nan")}, "duration", InvalidParameter),
        ("valk2018-fig5-dsea", {"duration": True}, "duration", InvalidParameter),
        ("valk2018-fig5-dsea", {"gamma0": "zero"}, "gamma0", InvalidParameter),
        ("valk2018-fig5-dsea", {"gamma0": [0.0, float("inf"), 0.0, 0.0]}, "gamma0", InvalidParameter),
        ("valk2018-fig5-dsea", {"gamma0": [0.0, 0.0, 0.0], "duration": 0.05}, "gamma0", ShapeError),
        ("valk2018-fig5-dsea", {"law_parameters": 3}, "law_parameters", InvalidParameter),
        ("valk2018-fig5-dsea", {"law_parameters": {"d0": -1.0}, "duration": 0.05}, "d0", InvalidParameter),
        ("valk2018-fig5-dsea", {"dt": None}, "dt", InvalidParameter),
        ("valk2018-fig7-dsea", {"M_ref": [1.0, 2.0], "duration": 0.05}, "M_ref", ShapeError),
        ("valk2018-fig7-dsea", {"M_ref": "big", "duration": 0.05}, "M_ref", InvalidParameter),
        ("valk2018-fig5-dsea", {"dt": 3e-3, "duration": 0.05}, "control_period", InvalidParameter),
        ("berry2016-fall-dsr", {"n": 2.5}, "n", InvalidParameter),
        ("berry2016-fall-dsr", {"J_H": [69.0, 69.0], "duration": 0.01}, "J_H", ShapeError),
        ("berry2016-fall-dsr", {"gamma0": [0.0, 0.0, 0.0], "duration": 0.01}, "gamma0", ShapeError),
        ("berry2016-fall-sw", {"dt": 3e-4, "duration": 0.01}, "dt", InvalidParameter),
        ("berry2016-fall-sw", {"duration": -1.0}, "duration", InvalidParameter),
    ],
)
def test_bad_overrides_raise_errors_that_name_the_parameter(name, overrides, key, exc):
    with pytest.raises(exc) as info:
        scenarios.run(name, **overrides)
    assert info.value.name == key
    assert isinstance(info.value, SMMError)


def test_nullable_reference_switches_to_station_keeping():
    r = scenarios.run("valk2018-fig5-dsea", M_ref=None, duration=0.05)
    # Eq. 64 at rest with no disturbance asks for zero moment
    np.testing.assert_allclose(r.M_ref[0], 0.0, atol=1e-12)


def test_override_and_result_roundtrip_and_plots(tmp_path):
    r = scenarios.run("valk2018-fig5-dsea", duration=0.5)
    assert r.t[-1] == pytest.approx(0.5)
    assert r.gamma.shape == (501, 4) and r["gamma"] is r.gamma
    for key in ("gamma_dot", "gamma_dot_c"):
        assert r[key].shape == (501, 4)
    for key in ("omega", "M_int", "M_ref", "attitude_mrp"):
        assert r[key].shape == (501, 3)
    assert r.manipulability.shape == (501,)
    np.testing.assert_allclose(r.M_ref, np.tile([10.0, 0.0, 0.0], (501, 1)))
    with pytest.raises(AttributeError):
        _ = r.not_an_array
    paths = r.save(tmp_path / "out")
    assert sorted(p.name for p in paths) == ["arrays.npz", "metrics.json"]
    doc = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert doc["name"] == "valk2018-fig5-dsea"
    assert doc["metrics"]["peak_gimbal_rate_rad_s"] == pytest.approx(r.metrics["peak_gimbal_rate_rad_s"])
    back = Result.load(tmp_path / "out")
    np.testing.assert_array_equal(back.gamma, r.gamma)
    np.testing.assert_array_equal(back.t, r.t)
    assert back.metrics["moment_error_integral_Nms"] == pytest.approx(r.metrics["moment_error_integral_Nms"])
    pngs = r.plot(tmp_path / "png")
    assert len(pngs) == 4
    for p in pngs:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    s = r.summary()
    assert s.splitlines()[0].startswith("valk2018-fig5-dsea") and "peak_gimbal_rate_rad_s" in s
    fall = scenarios.run("berry2016-fall-dsr", duration=0.02)
    assert len(fall.plot(tmp_path / "fall")) == 4


def test_result_checks_shapes():
    t = np.linspace(0.0, 1.0, 5)
    r = Result(t, {"a": np.zeros((5, 2))}, {"x": 1.5}, name="demo")
    assert "a" in r and "t" in r and "b" not in r
    assert r.names == ["a"] and r["t"] is r.t
    assert r.summary().splitlines() == ["demo: 1 s, 5 samples", "  x: 1.5"]
    with pytest.raises(ShapeError):
        Result(t, {"a": np.zeros((4, 2))})
    with pytest.raises(InvalidParameter):
        Result(t, {"t": t})
    with pytest.raises(KeyError):
        _ = r["b"]
    with pytest.raises(InvalidParameter, match=r"t\[2\]"):
        Result(np.array([0.0, 0.1, 0.3, 0.2]), {})
    with pytest.raises(InvalidParameter, match="finite"):
        Result(np.array([0.0, np.nan]), {})
    with pytest.raises(ShapeError):
        Result(np.zeros((2, 2)), {})


# --------------------------------------------------------------------------- Valk et al. 2018, Sec. VI claims


def test_fig4_unaligned_singularity_is_passed_while_tracking(runs):
    """Fig. 4: a singularity near t = 1.6 s with delta_track ~ 1 (reference tracked, no escape
    needed), then the saturation singularity beyond t = 3 s."""
    r = runs["valk2018-fig4-dsea"]
    m = r.metrics
    assert m["ra_singularities"] == []
    (ep,) = m["unaligned_singularities"]
    assert 1.4 < ep["t_enter_s"] < 1.8 and ep["min_manipulability"] < 0.01
    k = (r.t > ep["t_enter_s"]) & (r.t < ep["t_exit_s"])
    assert r.tracking_index[k].min() > 0.95
    err = np.linalg.norm(r.M_int[k] - r.M_ref[k], axis=1)
    assert err.max() < 0.05 * np.linalg.norm([7.07, 7.07, 0.0])
    assert 3.0 < m["time_saturation_s"] < 3.6


def test_fig5_dsea_escapes_with_lower_peak_rate_and_no_oscillation(runs):
    dsea, odsr = runs["valk2018-fig5-dsea"], runs["valk2018-fig5-odsr"]
    (ep,) = dsea.metrics["ra_singularities"]
    assert ep["escaped"] and 0.8 < ep["t_enter_s"] < 1.1 and ep["escape_time_s"] < 1.0
    assert odsr.metrics["ra_singularities"] and all(e["escaped"] for e in odsr.metrics["ra_singularities"])
    assert dsea.metrics["peak_gimbal_rate_rad_s"] < 0.6 * odsr.metrics["peak_gimbal_rate_rad_s"]
    # o-DSR: gimbals 2 and 4 reverse early (Valk et al. 2018: "suddenly reverse at t = 0.4 s").
    early = odsr.t < 0.8
    for i in (1, 3):
        assert np.ptp(np.sign(odsr.gamma_dot_c[early & (np.abs(odsr.gamma_dot_c[:, i]) > 0.05), i])) == 2
    # DSEA after saturation: the rates die out without reversals (no sustained oscillation).
    t_sat = dsea.metrics["time_saturation_s"]
    assert 3.5 < t_sat < 4.2
    assert dsea.metrics["post_saturation_rate_reversals"] <= 4
    late = dsea.t > t_sat + 1.0
    assert np.abs(dsea.gamma_dot[late]).max() < 0.05
    assert np.abs(np.diff(dsea.gamma_dot_c[late][::10], axis=0)).max() < 1e-3
    # o-DSR keeps perturbing the gimbals in the saturation singularity (Valk et al. 2018, Sec. VI-F).
    assert odsr.metrics["post_saturation_rate_reversals"] > 2 * dsea.metrics["post_saturation_rate_reversals"]


def test_fig6_escape_from_saturation_and_avoidance(runs):
    dsea, odsr = runs["valk2018-fig6-dsea"], runs["valk2018-fig6-odsr"]
    d_eps, o_eps = dsea.metrics["ra_singularities"], odsr.metrics["ra_singularities"]
    # Both start in the reference-aligned singularity; DSEA leaves it sooner.
    assert d_eps[0]["t_enter_s"] == 0.0 and o_eps[0]["t_enter_s"] == 0.0
    assert d_eps[0]["escape_time_s"] < 0.6 * o_eps[0]["escape_time_s"]
    # DSEA avoids the internal RA singularity that o-DSR runs into near t = 4.3 s.
    assert len(d_eps) == 1
    assert any(3.8 < e["t_enter_s"] < 4.6 for e in o_eps[1:])
    # o-DSR oscillates while settling in the final saturation singularity; DSEA does not.
    assert odsr.metrics["post_saturation_rate_reversals"] > 5 * max(1, dsea.metrics["post_saturation_rate_reversals"])
    assert dsea.metrics["peak_gimbal_rate_rad_s"] < odsr.metrics["peak_gimbal_rate_rad_s"]


def test_fig7_station_keeping_attitude_error_ratio(runs):
    """Fig. 7: o-DSR's attitude error is more than 50 times DSEA's in the paper; we require >= 10."""
    dsea, odsr = runs["valk2018-fig7-dsea"], runs["valk2018-fig7-odsr"]
    e_d = dsea.metrics["peak_attitude_error_deg"]
    e_o = odsr.metrics["peak_attitude_error_deg"]
    assert e_o >= 10.0 * e_d
    assert e_d < 0.1
    # Both meet the slowly approached singularity; o-DSR stays in it far longer.
    (ep_d,) = dsea.metrics["ra_singularities"]
    ep_o = max(odsr.metrics["ra_singularities"], key=lambda e: e["escape_time_s"])
    assert ep_o["escape_time_s"] > 5.0 * ep_d["escape_time_s"]
    assert odsr.metrics["peak_gimbal_rate_rad_s"] > dsea.metrics["peak_gimbal_rate_rad_s"]


# --------------------------------------------------------------------------- command line


def test_cli_scenario_writes_arrays_metrics_and_plots(tmp_path, capsys):
    """``smm scenario valk2018-fig4-dsea --out DIR --json`` end to end."""
    from smm_dynamics.cli import main

    out = tmp_path / "fig4"
    assert main(["scenario", "valk2018-fig4-dsea", "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert sorted(p.name for p in out.iterdir()) == [
        "arrays.npz",
        "attitude.png",
        "gimbals.png",
        "measures.png",
        "metrics.json",
        "moments.png",
    ]
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["name"] == "valk2018-fig4-dsea" and doc["samples"] == 5001
    assert doc["duration_s"] == pytest.approx(5.0)
    assert doc["parameters"]["scenario"]["M_ref"] == [7.07, 7.07, 0.0]
    # what is printed is what is written
    assert printed == doc["metrics"]
    assert printed["ra_singularities"] == []
    (ep,) = printed["unaligned_singularities"]
    assert 1.4 < ep["t_enter_s"] < 1.8
    assert 3.0 < printed["time_saturation_s"] < 3.6
    assert 0.0 < printed["peak_gimbal_rate_rad_s"] < 3.0
    back = Result.load(out)
    assert back.gamma.shape == (5001, 4) and back.M_ref[0].tolist() == [7.07, 7.07, 0.0]
    # no temporary files are left behind by the atomic writers
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_cli_scenario_reports_an_unknown_name(capsys):
    from smm_dynamics.cli import main

    assert main(["scenario", "valk2018-fig99"]) == 2
    err = capsys.readouterr().err
    assert "valk2018-fig99" in err and "valk2018-fig5-dsea" in err


def test_total_momentum_conserved_in_the_scenarios_without_external_moment(runs):
    """Valk et al. 2018, Eqs. 6-10 conserve the inertial angular momentum: 1e-9 relative over each run."""
    from smm_dynamics.cmg import Cluster
    from smm_dynamics.cmg.plant import SatelliteParameters, total_momentum_inertial

    for name in ("valk2018-fig4-dsea", "valk2018-fig5-dsea", "valk2018-fig5-odsr", "valk2018-fig6-dsea"):
        r = runs[name]
        p = r.parameters["scenario"]
        assert p["external_moment"] == [0.0, 0.0, 0.0]
        params = SatelliteParameters(
            body_inertia=p["body_inertia"],
            J_Tf=p["J_T"][0],
            J_Tg=p["J_T"][1],
            J_Th=p["J_T"][2],
            J_Wh=p["J_Wh"],
            wheel_speed=p["wheel_speed"],
        )
        cluster = Cluster.pyramid(4, p["skew"], h=params.rotor_momentum)
        k = slice(None, None, 10)  # every 10 ms
        h = total_momentum_inertial(
            params, cluster, r.attitude_mrp[k], r.omega[k], r.gamma[k], r.gamma_dot[k], r.wheel_speed[k]
        )
        scale = 4 * params.rotor_momentum  # 40 N m s of rotor momentum exchanged with the body
        assert np.linalg.norm(h[0]) < 1e-12 * scale  # Eq. 59: zero total momentum at t0
        assert np.linalg.norm(h - h[0], axis=1).max() < 1e-9 * scale, name
        assert np.abs(r.omega).max() > 0.02  # the body does take up momentum
