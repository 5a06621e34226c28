"""smm_dynamics.sweep and ``smm sweep``: grid, thresholds, parallel identity, files; Titus 1998, Figs. 45 and 47, K2."""

from __future__ import annotations

import csv
import json

import pytest

from smm_dynamics.cli import main
from smm_dynamics.exceptions import InvalidParameter, UnknownScenario
from smm_dynamics.sweep import Axis, parse_axis, sweep

FAST = "titus1998-maneuver1-ff"  # about 0.1 s per short run


def test_parse_axis():
    a = parse_axis("K1=0.10:0.20:21")
    assert a.name == "K1" and len(a.values) == 21
    assert a.values[0] == 0.10 and a.values[-1] == 0.20 and a.values[10] == pytest.approx(0.15, abs=1e-15)
    assert parse_axis("K2=200,1000").values == (200.0, 1000.0)
    for bad in ("K1", "K1=", "=1,2", "K1=a:b:3", "K1=0:1", "K1=0:1:0", "K1=1,nan", "K1=0:1:2.5"):
        with pytest.raises(InvalidParameter):
            parse_axis(bad)


def test_threshold_crossing_is_interpolated_exactly():
    """``t_end_s`` equals ``duration`` (a run that does not stop), so the crossing of 0.25 s is at 0.25."""
    res = sweep(FAST, [parse_axis("duration=0.1:0.4:4")], ["t_end_s", "reaches_target"], threshold=0.25)
    assert [r["t_end_s"] for r in res.rows] == pytest.approx([0.1, 0.2, 0.3, 0.4])
    (t,) = [t for t in res.transitions if t.metric == "t_end_s"]
    assert t.between == pytest.approx((0.2, 0.3)) and t.estimate == pytest.approx(0.25, abs=1e-12)
    assert not any(r["reaches_target"] for r in res.rows)  # 0.4 s is too short for a 0.7 m step
    assert "between duration = 0.2 and 0.3" in t.describe()


def test_boolean_flip_and_two_axes(tmp_path):
    """reaches_target flips with duration, on every K1 line; files and grid shape follow the axes."""
    res = sweep(FAST, [parse_axis("K1=0.75,1.5"), parse_axis("duration=2,8")], ["reaches_target"])
    assert res.grid("reaches_target").shape == (2, 2)
    flips = [t for t in res.transitions if t.axis == "duration"]
    assert {t.at["K1"] for t in flips} == {0.75, 1.5}
    assert all(t.before is False and t.after is True for t in flips)
    paths = res.save(tmp_path)
    assert sorted(p.name for p in paths) == ["sweep.csv", "sweep.json", "sweep_reaches_target.png"]
    rows = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    assert [(float(r["K1"]), float(r["duration"]), r["reaches_target"]) for r in rows] == [
        (0.75, 2.0, "False"),
        (0.75, 8.0, "True"),
        (1.5, 2.0, "False"),
        (1.5, 8.0, "True"),
    ]
    assert json.loads((tmp_path / "sweep.json").read_text())["axes"] == {"K1": [0.75, 1.5], "duration": [2.0, 8.0]}


def test_identical_for_any_worker_count():
    from dask.distributed import Client, LocalCluster

    axes = [Axis("K1", (0.5, 0.75, 1.0))]
    kw = dict(fixed={"duration": 1.0}, threshold=0.3)
    one = sweep(FAST, axes, ["final_error_m"], workers=1, **kw)
    two = sweep(FAST, axes, ["final_error_m"], workers=2, **kw)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        with Client(cl) as client:
            dsk = sweep(FAST, axes, ["final_error_m"], scheduler=client, **kw)
    assert one.rows == two.rows == dsk.rows
    assert one.transitions == two.transitions == dsk.transitions


def test_bad_input():
    with pytest.raises(UnknownScenario):
        sweep("nope", [Axis("K1", (1.0,))], ["t_end_s"])
    with pytest.raises(InvalidParameter, match="not a parameter"):
        sweep(FAST, [Axis("gain", (1.0,))], ["t_end_s"])
    with pytest.raises(InvalidParameter, match="reports"):
        sweep(FAST, [Axis("duration", (0.1,))], ["no_such_metric"])
    with pytest.raises(InvalidParameter, match="twice"):
        sweep(FAST, [Axis("K1", (1.0,))], ["t_end_s"], fixed={"K1": 2.0})
    with pytest.raises(InvalidParameter):
        sweep(FAST, [Axis("K1", (-1.0,))], ["t_end_s"])  # the run rejects the gain: not hidden in the table
    with pytest.raises(InvalidParameter):
        sweep(FAST, [], ["t_end_s"])


def test_cli(tmp_path, capsys):
    out = tmp_path / "sw"
    rc = main(
        ["sweep", FAST, "--param", "duration=0.1,0.3", "--metric", "t_end_s", "--threshold", "0.2", "--out", str(out)]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "t_end_s: 0.1 -> 0.3 between duration = 0.1 and 0.3 (estimate 0.2)" in text
    assert (out / "sweep.csv").is_file() and (out / "sweep_t_end_s.png").stat().st_size > 1000
    assert main(["sweep", FAST, "--param", "duration=0.1", "--metric", "nope"]) == 2
    assert "reports" in capsys.readouterr().err


# --------------------------------------------------------------------------- Titus 1998, Ch. 6 sweeps


@pytest.mark.parametrize(
    ("axis", "fixed", "bracket"),
    [
        # Fig. 45: K1 "slightly higher than 0.12" saturates the cluster; here between 0.14 and 0.16 (K2 = 1000)
        ("K1=0.12,0.14,0.16", {}, (0.14, 0.16)),
        # Fig. 47: steps "marginally greater than 0.81 m"; here between 0.73 and 0.81 m
        ("step_size=0.65,0.73,0.81", {}, (0.73, 0.81)),
    ],
)
def test_cmg_thresholds(axis, fixed, bracket):
    res = sweep(
        "titus1998-cmg-step",
        [parse_axis(axis)],
        ["cmg_singular", "min_det_D"],
        fixed={"duration": 4.0, **fixed},
        workers=2,
    )
    (t,) = [t for t in res.transitions if t.metric == "cmg_singular"]
    assert t.between == pytest.approx(bracket)
    d = [r["min_det_D"] for r in res.rows]
    assert d[0] > d[1] > d[2]


def test_cmg_threshold_moves_with_K2():
    """The unprinted inner gain sets the CMG load: min |det D| at K1 = 0.14 falls from 0.244 (K2 = 200)
    to 0.062 (1000) and 0.016 (2000) at 4 ms steps, so a threshold "reproduced" at one K2 is not at another."""
    res = sweep(
        "titus1998-cmg-step",
        [parse_axis("K2=200,1000,2000")],
        ["min_det_D"],
        fixed={"duration": 4.0, "K1": 0.14, "dt": 0.004},
        workers=2,
    )
    d = [r["min_det_D"] for r in res.rows]
    assert d == pytest.approx([0.244, 0.0622, 0.0162], abs=2e-3)


def test_scheduler_address(tmp_path, capsys):
    """``--scheduler tcp://...``: the CLI path through a Dask scheduler address gives the local table."""
    from dask.distributed import LocalCluster

    local = sweep(FAST, [Axis("duration", (0.1, 0.2))], ["t_end_s"])
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        args = [
            "sweep",
            FAST,
            "--param",
            "duration=0.1,0.2",
            "--metric",
            "t_end_s",
            "--scheduler",
            cl.scheduler_address,
        ]
        assert main([*args, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert rows == [dict(r) for r in local.rows]
    with pytest.raises(InvalidParameter, match="scheduler"):
        sweep(FAST, [Axis("duration", (0.1,))], ["t_end_s"], scheduler="tcp://127.0.0.1:9")
