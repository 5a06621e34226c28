"""Fuzzing ``smm map`` arguments: the only outcomes are a map, a named error (exit 2) or a usage error, fast."""

from __future__ import annotations

import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smm_dynamics.cli import main

NUMBERS = [
    "1", "0", "-1", "2", "7", "1.5", "1e308", "-1e309", "nan", "inf", "9" * 400, "0x10", "1_0",
    "\u0663", "\uff13", " 3 ", "", "pi", "-pi/2", "3*pi/4", "1/0", "(" * 300 + "1" + ")" * 300,
    "2**1000", "__import__('os')", "1e-320",
]  # fmt: skip
JOINTS = ["joint1", "joint2", "joint3", "nope", "", "=", "joint1=joint1"]

_limit = st.builds(
    lambda j, a, b, sep: f"{j}={a}{sep}{b}", st.sampled_from(JOINTS), st.sampled_from(NUMBERS),
    st.sampled_from(NUMBERS), st.sampled_from([":", "::", ",", ""]),
) | st.text(max_size=40) | st.sampled_from(["joint1=-pi/2:pi/2", "joint2=-1:1"])  # fmt: skip


def _mostly(good, bad: list[str]):
    """A valid value four times in five, else one of ``bad``."""
    return st.one_of(good, good, good, good, st.sampled_from(bad))


@st.composite
def argv(draw):
    model = draw(_mostly(st.sampled_from(["titus_rr", "titus_rp", "titus_elbow"]), ["no_such_model", "", "../../x"]))
    args = ["map", model, "--resolution", draw(_mostly(st.integers(2, 24).map(str), [*NUMBERS, "1000000", "4000"]))]
    if draw(st.integers(0, 4)) == 0:
        args += ["--samples", draw(_mostly(st.integers(2, 3000).map(str), NUMBERS))]
    for lim in draw(st.lists(_limit, max_size=2)):
        args += ["--limit", lim]
    args += ["--mode", draw(_mostly(st.sampled_from(["free-floating", "attitude-controlled"]), ["bogus"]))]
    args += ["--workers", draw(_mostly(st.just("1"), ["0", "-2", "1.5", "\u0661", "x"]))]
    if draw(st.booleans()):
        args += ["--memory-budget", draw(_mostly(st.sampled_from(["0.05", "0.2"]), NUMBERS))]
    if draw(st.booleans()):
        args += ["--json"]
    return [*args, "--no-plots"]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(args=argv())
def test_map_arguments_fuzz(tmp_path, monkeypatch, capsys, args):
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "40M")  # bounds the work of accepted arguments
    out = tmp_path / "out"
    t0 = time.monotonic()
    try:
        code = main([*args, "--out", str(out)])
    except SystemExit as exc:  # argparse usage error: names the argument
        code = exc.code
    err = capsys.readouterr().err
    assert code in (0, 2), (args, code, err)
    assert "Traceback" not in err
    if code == 2:
        assert "error" in err, err  # "smm map: error: invalid ..." or argparse's "error: argument --x: ..."
    if code == 0:
        assert (out / "summary.json").is_file() and (out / "map.npz").is_file()
    assert time.monotonic() - t0 < 60, args


@pytest.mark.parametrize(
    "bad",
    [
        ["--resolution", "\u0663"],
        ["--resolution", "1e308"],
        ["--samples", "9" * 400],
        ["--workers", "0"],
        ["--memory-budget", "nan"],
        ["--memory-budget", "1e308"],
        ["--limit", "joint1=1e308:1e309"],
        ["--limit", "joint1=" + "9" * 400 + ":1"],
        ["--limit", "joint1=1_0:2"],
        ["--limit", "joint1=(" * 150 + ":1"],
        ["--resolution", "10000000"],
    ],
)
def test_bad_map_numbers_are_named_errors(tmp_path, capsys, bad):
    try:
        code = main(["map", "titus_rr", "--no-plots", "--out", str(tmp_path / "o"), *bad])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert any(word in err for word in ("invalid", "error")), err
    assert not (tmp_path / "o").exists()
