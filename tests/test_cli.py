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


def test_bench_maps_quick_states_the_map_ratios(tmp_path, capsys):
    """smm bench --maps: the map goals' numbers, and ratios that are the ratios of the stated times and rates."""
    out = tmp_path / "bench.json"
    args = ["bench", "--model", "titus_rr", "--repeat", "1", "--batch", "0", "--maps", "quick", "--out", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "titus_rr 57,600 configurations, 1 worker" in text and "2 workers / 1" in text
    m = json.loads(out.read_text())["maps"]
    rr, ur = m["titus_rr"], m["ur5_on_satellite"]
    assert rr["n_configurations"] == 240 * 240 and ur["n_samples"] == 20_000 and m["quick"] is True
    assert rr["ratio_2_workers_over_1"] == pytest.approx(
        rr["configurations_per_second_2_workers"] / rr["configurations_per_second_1_worker"]
    )
    assert ur["ratio_fd_over_analytic"] == pytest.approx(ur["seconds_1_worker_fd_refinement"] / ur["seconds_1_worker"])
    assert ur["same_map_on_2_workers"] is True and 0 < ur["pdw_fraction"] < 1
    assert m["goals"]["titus_rr_configurations_per_second_1_worker"] == 600_000
    with pytest.raises(SystemExit) as exc:  # argparse's usage error
        main(["bench", "--maps", "huge"])
    assert exc.value.code == 2 and "invalid choice: 'huge'" in capsys.readouterr().err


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


@pytest.mark.parametrize(
    "cmd",
    [
        ["scenario", "titus1998-cmg-step", "--set", "duration=0.05"],
        ["sweep", "titus1998-cmg-step", "--param", "K1=0.1,0.2", "--metric", "min_det_D", "--set", "duration=0.05"],
    ],
)
def test_folder_outputs_refuse_files_nodes_and_missing_parents_before_any_work(tmp_path, capsys, cmd):
    import os
    import stat

    (tmp_path / "file").write_text("keep")
    os.mkfifo(tmp_path / "fifo")
    for target, reason in [
        (tmp_path / "file", "a file is in the way; a folder is expected"),
        (tmp_path / "fifo", "it is a FIFO"),
        ("/dev/null", "it is a device node"),
        (tmp_path / "missing" / "out", f"the folder {tmp_path / 'missing'} does not exist"),
    ]:
        assert main([*cmd, "--out", str(target)]) == 2
        err = capsys.readouterr().err
        assert err == f"smm {cmd[0]}: error: cannot write {target}: {reason}" + err[err.index(reason) + len(reason) :]
        assert err.count("\n") == 1
    assert (tmp_path / "file").read_text() == "keep" and stat.S_ISFIFO(os.lstat(tmp_path / "fifo").st_mode)
    assert not (tmp_path / "missing").exists()
    assert main([*cmd, "--out", str(tmp_path / "out")]) == 0  # the final folder is created
    assert (tmp_path / "out").is_dir()


def test_file_outputs_of_bench_and_view_refuse_nodes_and_missing_folders(tmp_path, capsys):
    import os

    os.mkfifo(tmp_path / "fifo")
    for cmd in (["bench", "--model", "titus_rr", "--out"], ["view", "titus_rr", "--html"]):
        for target, reason in [
            (str(tmp_path / "fifo"), "FIFO"),
            ("/dev/null", "device"),
            (str(tmp_path), "directory"),
            (str(tmp_path / "nonexistent" / "x.out"), "does not exist"),
        ]:
            assert main([*cmd, target]) == 2, (cmd, target)
            err = capsys.readouterr().err
            assert err.startswith(f"smm {cmd[0]}: error: cannot write {target}") and reason in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fifo"]  # no folder created, no file left


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("duration=1e308", "inf steps of dt = 0.001 s, more than MAX_STEPS = 1,000,000"),
        ("duration=2000", "2e+06 steps of dt = 0.001 s, more than MAX_STEPS = 1,000,000"),
        ("dt=1e-300", "steps of dt = 1e-300 s, more than MAX_STEPS"),
        ("dt=-0.001", "invalid dt=-0.001: valk2018-fig4-dsea: must be > 0 s"),
        ("duration=0", "invalid duration=0: valk2018-fig4-dsea: must be > 0 s"),
        ("duration=NaN", "expected a finite number"),
        ("duration=Infinity", "expected a finite number"),
        ("duration=" + "9" * 400, "expected a finite number"),
        ('duration="5"', "expected a finite number"),
        ("duration=true", "expected a finite number"),
        ("duration=[" + "[" * 5000, "value nested too deeply"),
        ("no_such=1", "not a parameter of valk2018-fig4-dsea"),
    ],
)
def test_scenario_overrides_out_of_bounds_are_named_errors_before_any_work(capsys, item, message):
    import time

    t0 = time.monotonic()
    assert main(["scenario", "valk2018-fig4-dsea", "--set", item]) == 2
    err = capsys.readouterr().err
    assert err.startswith("smm scenario: error: invalid ") and message in err and err.count("\n") == 1, err
    assert time.monotonic() - t0 < 2.0  # refused before the run (the default run takes longer)


def test_scenario_step_bound_admits_the_longest_default_and_record_every_is_checked():
    from smm_dynamics import scenarios
    from smm_dynamics.exceptions import InvalidParameter

    steps = [p["duration"] / p["dt"] for p in map(scenarios.parameters, scenarios.names())]
    assert max(steps) == pytest.approx(40_000) and scenarios.MAX_STEPS == 25 * max(steps)
    with pytest.raises(InvalidParameter, match="record_every"):
        scenarios.run("titus1998-cmg-step", record_every=0)
    with pytest.raises(InvalidParameter, match="record_every"):
        scenarios.run("titus1998-cmg-step", record_every=2.5)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--repeat", "0"], "invalid repeat=0: must be an integer in [1, 1,000]"),
        (["--repeat", "1001"], "invalid repeat=1001: must be an integer in [1, 1,000]"),
        (["--batch", "-1"], "invalid batch=-1: must be an integer in [0, 100,000]"),
        (["--batch", "100001"], "invalid batch=100001: must be an integer in [0, 100,000]"),
        (["--threads", "0"], "invalid threads=0"),
        (["--repeat", "\u0663"], "argument --repeat: not an integer (ASCII digits)"),
        (["--batch", "1_0"], "argument --batch: not an integer (ASCII digits)"),
    ],
)
def test_bench_numbers_out_of_range_are_named_errors(capsys, args, message):
    code = main(["bench", "--model", "titus_rr", *args]) if "ASCII" not in message else None
    if code is None:  # argparse usage error, exit status 2
        with pytest.raises(SystemExit) as exc:
            main(["bench", "--model", "titus_rr", *args])
        code = exc.value.code
    assert code == 2 and message in capsys.readouterr().err


def test_sweep_grid_bounds(capsys):
    base = ["sweep", "titus1998-cmg-step", "--metric", "min_det_D"]
    assert main([*base, "--param", "K1=0:1:10001"]) == 2
    assert "COUNT must be in [1, 10,000]" in capsys.readouterr().err
    assert main([*base, "--param", "K1=0:1:0"]) == 2
    assert "COUNT must be in [1, 10,000]" in capsys.readouterr().err
    assert main([*base, "--param", "K1=0:1:200", "--param", "K2=0:1:51"]) == 2
    assert "10,200 grid points, more than MAX_POINTS = 10,000" in capsys.readouterr().err
    assert main([*base, "--param", "K1=\u0661,2"]) == 2
    assert "ASCII" in capsys.readouterr().err
