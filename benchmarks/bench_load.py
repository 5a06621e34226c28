"""Loading time: ``smm.load`` vs Pinocchio's own URDF parser on the same file, in the same run.

Usage::

    python benchmarks/bench_load.py [--quick] [--repeat R] [--out FILE]
    python benchmarks/bench_load.py --before SRC [--rounds K] [--quick] [--repeat R] [--out FILE]

For every URDF of the installed example-robot-data that both load (an ambiguous
default end effector is given as its first candidate), time

* ``ours``: ``smm.load(path, ee_frame=...)`` (read, safe XML parse, validation,
  model build, merged-body and mass-matrix checks);
* ``pinocchio``: ``pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())`` (urdfdom + model build),

on the thread's CPU clock (``time.thread_time``: on a loaded machine, waiting for a core
is not cost), the two interleaved (one batch of calls each, ``repeat`` times, after a
warm-up), medians over repeats, and report the ratio per robot and its median and
maximum over robots. Results go to ``--out`` as JSON (default ``benchmarks/results_load.json``).

With ``--before SRC`` (a source tree of an earlier version of the package, e.g. from
``git worktree add /tmp/before <commit>``): ``K`` rounds, each running one worker process
on ``SRC`` and one on this tree, alternately, so that both versions are timed in the same
run under the same machine load; per robot, the median over rounds of each version's
ratio to Pinocchio, then the median and maximum over robots, before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pinocchio as pin

import smm_dynamics as smm
from smm_dynamics._io import write_json
from smm_dynamics.bench import machine_info
from smm_dynamics.exceptions import AmbiguousEndEffector, SMMError
from smm_dynamics.model.resources import erd_robots_dir


def _ee(path: Path) -> str | None:
    """The end effector to pass (None if the default is unique); raises SMMError if we refuse the file."""
    try:
        smm.load(path)
        return None
    except AmbiguousEndEffector as exc:
        smm.load(path, ee_frame=exc.candidates[0])
        return exc.candidates[0]


HERE = Path(__file__).resolve()
ROOT = HERE.parents[1]


def _cpu_us(fn: Callable[[], object], number: int) -> float:
    """Thread CPU time of one call of ``fn`` [us], averaged over ``number`` calls."""
    t0 = time.thread_time()
    for _ in range(number):
        fn()
    return (time.thread_time() - t0) / number * 1e6


def bench(repeat: int, quick: bool) -> dict[str, Any]:
    warnings.simplefilter("ignore")
    root = erd_robots_dir()
    paths = sorted(root.rglob("*.urdf")) if root is not None else []
    if quick:
        paths = paths[::6]
    rows = {}
    for path in paths:
        try:
            pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
            ee = _ee(path)
        except (SMMError, ValueError, RuntimeError):  # refused by one of the two: nothing to compare
            continue

        # interleaved repeats, so that the load of a shared machine hits both alike
        def ours_fn(p: Path = path, e: str | None = ee) -> object:
            return smm.load(p, ee_frame=e)

        def ref_fn(p: str = str(path)) -> object:
            return pin.buildModelFromUrdf(p, pin.JointModelFreeFlyer())

        ours_fn(), ref_fn()  # warm-up
        number = max(1, int(0.01 / max(_cpu_us(ours_fn, 1) * 1e-6, 1e-7)))  # about 10 ms per batch
        ours, ref = [], []
        for _ in range(repeat):
            ours.append(_cpu_us(ours_fn, number))
            ref.append(_cpu_us(ref_fn, number))
        model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        rows[f"{path.parent.parent.name}/{path.name}"] = {
            "njoints": int(model.njoints),
            "nframes": int(model.nframes),
            "ours_us": statistics.median(ours),
            "pinocchio_us": statistics.median(ref),
            "ratio": statistics.median(ours) / statistics.median(ref),
        }
    ratios = [r["ratio"] for r in rows.values()]
    big = [r["ratio"] for r in rows.values() if r["njoints"] > 30]
    return {
        "machine": machine_info(),
        "repeat": repeat,
        "robots": rows,
        "summary": {
            "n_robots": len(rows),
            "median_ratio": statistics.median(ratios) if ratios else None,
            "max_ratio": max(ratios) if ratios else None,
            "median_ratio_over_30_joints": statistics.median(big) if big else None,
            "worst": max(rows, key=lambda k: rows[k]["ratio"]) if rows else None,
        },
    }


def _run_worker(src: Path, repeat: int, quick: bool) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, str(HERE), "--worker", "--repeat", str(repeat), *(["--quick"] if quick else [])]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, timeout=3600)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def compare(before: Path, rounds: int, repeat: int, quick: bool) -> dict[str, Any]:
    """Alternate worker runs on the ``before`` tree and on this tree; per robot, medians over rounds."""
    runs: dict[str, list[dict[str, Any]]] = {"before": [], "after": []}
    for _ in range(rounds):
        runs["before"].append(_run_worker(before, repeat, quick))
        runs["after"].append(_run_worker(ROOT, repeat, quick))
    common = set.intersection(*(set(r["robots"]) for rs in runs.values() for r in rs))
    table: dict[str, Any] = {}
    for name in sorted(common):
        table[name] = {
            tag: {
                key: statistics.median(r["robots"][name][key] for r in rs)
                for key in ("ours_us", "pinocchio_us", "ratio")
            }
            for tag, rs in runs.items()
        }
    summary = {
        tag: {
            "n_robots": len(table),
            "median_ratio": statistics.median(row[tag]["ratio"] for row in table.values()),
            "max_ratio": max(row[tag]["ratio"] for row in table.values()),
            "worst": max(table, key=lambda k, t=tag: table[k][t]["ratio"]),
        }
        for tag in runs
    }
    return {"machine": machine_info(), "rounds": rounds, "repeat": repeat, "summary": summary, "robots": table}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="every sixth URDF, 3 repeats")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--before", type=Path, default=None, help="source tree of the version to compare against")
    ap.add_argument("--rounds", type=int, default=3, help="with --before: worker runs per version")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", default=str(HERE.parent / "results_load.json"))
    args = ap.parse_args()
    repeat = 3 if args.quick else args.repeat
    if args.worker:
        print(json.dumps(bench(repeat, args.quick)))
        return
    if args.before is not None:
        res = compare(args.before, args.rounds, repeat, args.quick)
        write_json(args.out, res)
        print(f"load average {os.getloadavg()[0]:.2f} (1 min) at the end")
        print(json.dumps(res["summary"], indent=2))
        return
    res = bench(repeat, args.quick)
    write_json(args.out, res)
    print(json.dumps(res["summary"], indent=2))


if __name__ == "__main__":
    main()
