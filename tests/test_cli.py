"""The ``smm`` command line: info and bench."""

from __future__ import annotations

import json

import numpy as np
import pytest

from smm_dynamics.cli import main


def test_info_json(capsys):
    assert main(["info", "titus_elbow", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["root_joint"] == "free-flyer" and d["n_arm"] == 3 and d["nq"] == 10
    assert [j["name"] for j in d["arm_joints"]] == ["joint1", "joint2", "joint3"]
    assert d["arm_joints"][0]["type"] == "revolute" and d["arm_joints"][0]["lower"] is None
    assert d["total_mass"] == pytest.approx(1000 + 15.71 + 2 * 31.42)
    np.testing.assert_allclose(np.diag(d["base_inertia_about_com"]), [166.67] * 3)
    assert d["ee_frame"] == "ee"
    assert d["cmg"]["type"] == "orthogonal_triad"


def test_info_human(capsys):
    assert main(["info", "titus_rp"]) == 0
    out = capsys.readouterr().out
    assert "planar" in out and "prismatic" in out and "[0, 2]" in out and "140 kg" in out
    assert "[-inf, inf]" in out  # the continuous joint 1


def test_info_unknown_model_is_a_clear_error(capsys):
    assert main(["info", "no_such_model"]) == 2
    err = capsys.readouterr().err
    assert "unknown model 'no_such_model'" in err and "titus_rr" in err


def test_bench_writes_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--model", "titus_rr", "--repeat", "2", "--batch", "50", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    assert set(d["results"]) == {
        "mass_matrix",
        "forward_dynamics",
        "inverse_dynamics",
        "momentum",
        "generalized_jacobian",
    }
    for r in d["batch"].values():
        assert r["ratio"] == pytest.approx(
            r["toolkit_us_per_config"]["median_us"] / r["floor_us_per_config"]["median_us"]
        )
    assert {(r["case"], r["threads"]) for r in d["batch"].values()} >= {("forward_dynamics", 2), ("mass_matrix", 1)}
    assert main(["bench", "--repeat", "0"]) == 2 and "repeat" in capsys.readouterr().err
    for r in d["results"].values():
        assert r["overhead_ratio"] == pytest.approx(
            r["toolkit_with_data"]["median_us"] / r["bare_pinocchio"]["median_us"]
        )
        assert r["bare_pinocchio"]["min_us"] <= r["bare_pinocchio"]["median_us"]
    assert not list(tmp_path.glob(".*.tmp"))  # atomic write left no temporary file


def test_scenario_overrides_from_the_command_line(tmp_path, capsys):
    assert main(["scenario", "valk2018-fig4-dsea", "--set", "duration=0.5", "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert isinstance(metrics, dict) and metrics
    assert main(["scenario", "valk2018-fig4-dsea", "--set", "no_such_parameter=1"]) == 2
    assert "no_such_parameter" in capsys.readouterr().err
    assert main(["scenario", "valk2018-fig4-dsea", "--set", "duration"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err
