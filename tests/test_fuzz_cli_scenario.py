"""Fuzzing ``smm scenario``, ``smm bench``, ``smm sweep`` and ``smm info`` arguments.

The only outcomes allowed are success (whose output is checked against what was asked), a
named error (exit 2 with the one line ``smm CMD: error: ...``) or an argparse usage error:
no traceback, no hang, no silent-wrong result. The tally is printed (``pytest -s``) and
kept in ``docs/scenarios.md``.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import tempfile
import time
from collections import Counter
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from smm_dynamics.cli import main

BAD_NUMBERS = [
    "0", "-1", "1e308", "-1e309", "NaN", "Infinity", "-Infinity", "9" * 400, "1e-300", '"0.1"', "true",
    "null", "[0.1]", "{}", "[" * 3000, "\u0663", "\uff13", "1_0", "", "x y", "0x10",
]  # fmt: skip
SCENARIOS = ["valk2018-fig4-dsea", "titus1998-cmg-step", "berry2016-fall-sw", "antonello2019-lemniscate-rw"]
BAD_INTS = ["0", "-1", "1.5", "x", "\u0661", "1_0", "9" * 400, "", "1e3"]
HANG_S = 20.0  # an accepted run here takes well under 3 s


def _mostly(good, bad: list[str]):
    """A valid value five times in six, else one of ``bad``."""
    return st.one_of(good, good, good, good, good, st.sampled_from(bad))


def _out(draw, kind: str) -> list[str]:
    """``--out`` onto a new path, or (one time in two) onto something that must be refused."""
    good = "new.json" if kind == "file" else "newdir"
    target = draw(st.sampled_from([good, good, "missing/x", "existing_dir", "existing_file", "fifo", "/dev/null", ""]))
    return ["--out", target]


@st.composite
def scenario_args(draw) -> list[str]:
    name = draw(_mostly(st.sampled_from(SCENARIOS), ["no-such-scenario", "", "../x"]))
    args = ["scenario", name, "--set", "duration=" + draw(_mostly(st.sampled_from(["0.02", "0.05"]), BAD_NUMBERS))]
    for _ in range(draw(st.integers(0, 2))):
        key = draw(st.sampled_from(["dt", "record_every", "k_p", "no_such_key", "", "duration"]))
        value = draw(_mostly(st.sampled_from(["0.001", "0.002", "1"]), BAD_NUMBERS))
        args += ["--set", f"{key}={value}"]
    if draw(st.integers(0, 5)) == 0:
        args += _out(draw, "folder")
    return args + (["--json"] if draw(st.booleans()) else [])


@st.composite
def bench_args(draw) -> list[str]:
    args = ["bench", "--model", draw(_mostly(st.just("titus_rr"), ["no_such_model", ""]))]
    args += ["--repeat", draw(_mostly(st.sampled_from(["1", "2"]), [*BAD_INTS, "1001"]))]
    args += ["--batch", draw(_mostly(st.sampled_from(["0", "20"]), [*BAD_INTS[1:], "100001"]))]
    thread = _mostly(st.sampled_from(["1", "2"]), [*BAD_INTS, "257"])
    args += ["--threads", *draw(st.lists(thread, min_size=1, max_size=2))]
    if draw(st.booleans()):
        args += _out(draw, "file")
    return args + (["--json"] if draw(st.booleans()) else [])


@st.composite
def sweep_args(draw) -> list[str]:
    bad_axes = ["K1=1:2:0", "K1=1:2:100000", "K1", "=1", "no_such=1,2", "K1=nan,1", "K1=\u0661,2", "K1=1e999,1",
                "K1=1:2", "K1=1_0,2", "K1=" + "9" * 400 + ",1"]  # fmt: skip
    args = ["sweep", draw(_mostly(st.just("titus1998-cmg-step"), ["no-such-scenario"]))]
    args += ["--param", draw(_mostly(st.sampled_from(["K1=0.1:0.2:2", "K1=0.1,0.15"]), bad_axes))]
    args += ["--metric", draw(_mostly(st.sampled_from(["min_det_D", "cmg_singular"]), ["no_such_metric", ""]))]
    args += ["--set", "duration=" + draw(_mostly(st.just("0.05"), BAD_NUMBERS))]
    if draw(st.booleans()):
        args += ["--threshold", draw(_mostly(st.just("0.5"), ["nan", "inf", "x", "\u0663", "1_0"]))]
    args += ["--workers", draw(_mostly(st.just("1"), ["0", "-2", "1.5", "\u0661", "x"]))]
    if draw(st.integers(0, 3)) == 0:
        args += _out(draw, "folder")
    return args + (["--json"] if draw(st.booleans()) else [])


@st.composite
def info_args(draw) -> list[str]:
    model = draw(_mostly(st.sampled_from(["titus_rr", "titus_rrr", "ur5_on_satellite"]), ["no_such", "", "/dev/null",
                 "/nonexistent.urdf", "existing_dir", "existing_file", "fifo"]))  # fmt: skip
    return ["info", model] + (["--json"] if draw(st.booleans()) else [])


def _setup(root: Path) -> None:
    (root / "existing_dir").mkdir()
    (root / "existing_file").write_text("<robot")
    os.mkfifo(root / "fifo")


def _accepted_is_right(args: list[str], stdout: str, root: Path) -> bool:
    """What a successful run printed and wrote agrees with what was asked."""
    doc = json.loads(stdout) if "--json" in args else None
    out = root / args[args.index("--out") + 1] if "--out" in args else None
    if args[0] == "scenario":
        sets = [a.partition("=") for a in args if "=" in a]
        want = float(json.loads([v for k, _, v in sets if k == "duration"][-1]))
        if out is not None:
            meta = json.loads((out / "metrics.json").read_text())
            return meta["parameters"]["duration"] == want and meta["duration_s"] <= want + 1e-9
        return doc is None or isinstance(doc, dict)
    if args[0] == "bench":
        if out is not None and not json.loads(out.read_text())["results"]:
            return False
        return doc is None or set(doc["results"]) >= {"mass_matrix", "forward_dynamics"}
    if args[0] == "sweep":
        if out is not None and not (out / "sweep.csv").is_file():
            return False
        axis = args[args.index("--param") + 1].partition("=")[2]
        n = int(axis.split(":")[2]) if ":" in axis else len(axis.split(","))
        return doc is None or len(doc["rows"]) == n
    return doc is None or (doc["nq"] >= doc["nv"] and doc["n_arm"] == len(doc["arm_joints"]))


def _outcome(args: list[str]) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _setup(root)
        argv = [str(root / a) if a in ("existing_dir", "existing_file", "fifo", "missing/x") else a for a in args]
        if "--out" in argv and argv[argv.index("--out") + 1] in ("new.json", "newdir"):
            argv[argv.index("--out") + 1] = str(root / argv[argv.index("--out") + 1])
        stdout, stderr = io.StringIO(), io.StringIO()
        t0 = time.monotonic()
        try:
            with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
                code = main(argv)
        except SystemExit as exc:  # argparse
            code = "usage" if exc.code == 2 and "usage:" in stderr.getvalue() else f"exit {exc.code}"
        except Exception as exc:  # a raw exception is what this test counts
            return f"crash: {type(exc).__name__}: {exc}"[:300]
        if time.monotonic() - t0 > HANG_S:
            return "hang"
        err = stderr.getvalue()
        if code == "usage":
            return "usage error"
        if code == 2:
            lines = err.strip().splitlines()
            one_line = len(lines) == 1 and lines[0].startswith(f"smm {args[0]}: error: ")
            return "named error" if one_line else f"crash: unnamed error {err[:200]!r}"
        if code != 0 or "Traceback" in err:
            return f"crash: exit {code} {err[:200]!r}"
        out_args = [str(root / a) if a in ("new.json", "newdir") else a for a in args]
        return "accepted" if _accepted_is_right(out_args, stdout.getvalue(), root) else "silent-wrong"


def test_scenario_bench_sweep_info_arguments_fuzz():
    tally: Counter[str] = Counter()
    per_command: Counter[tuple[str, str]] = Counter()
    failures: list[tuple[list[str], str]] = []

    @settings(max_examples=400, deadline=None, derandomize=True, database=None)
    @given(args=st.one_of(scenario_args(), bench_args(), sweep_args(), info_args()))
    def one(args):
        outcome = _outcome(args)
        kind = outcome.split(":")[0]
        tally["tried"] += 1
        per_command[(args[0], kind if kind != "crash" else "crash")] += 1
        tally[kind if kind in ("named error", "usage error", "accepted", "hang", "silent-wrong") else "crash"] += 1
        if kind in ("crash", "hang", "silent-wrong"):
            failures.append((args, outcome))

    t0 = time.monotonic()
    one()
    counts = {k: tally[k] for k in ("tried", "named error", "usage error", "accepted", "crash", "hang", "silent-wrong")}
    print(f"\nsmm scenario/bench/sweep/info fuzz ({time.monotonic() - t0:.1f} s): {counts}")
    print("per command:", dict(sorted(per_command.items())))
    assert not failures, failures[:5]
    assert counts["accepted"] > 10 and counts["named error"] > 20  # the strategies reach both sides
    assert math.isclose(sum(counts.values()) - counts["tried"], counts["tried"])
