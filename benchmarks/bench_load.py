"""Loading time: ``smm.load`` vs Pinocchio's own URDF parser on the same file, in the same run.

Usage: ``python benchmarks/bench_load.py [--quick] [--repeat R] [--out FILE]``.

For every URDF of the installed example-robot-data that both load (an ambiguous
default end effector is given as its first candidate), time

* ``ours``: ``smm.load(path, ee_frame=...)`` (read, safe XML parse, validation,
  model build, merged-body and mass-matrix checks);
* ``pinocchio``: ``pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())`` (urdfdom + model build),

with :func:`smm_dynamics.bench.time_call` (warm-up; the two interleaved, median over
repeats), and
report the ratio per robot and its median and maximum over robots. Results go to
``--out`` as JSON (default ``benchmarks/results_load.json``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import warnings
from pathlib import Path
from typing import Any

import pinocchio as pin

import smm_dynamics as smm
from smm_dynamics._io import write_json
from smm_dynamics.bench import machine_info, time_call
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
        ours, ref = [], []
        for _ in range(repeat):
            ours.append(time_call(lambda p=path, e=ee: smm.load(p, ee_frame=e), repeat=1, warmup=1)["median_us"])
            ref.append(
                time_call(lambda p=str(path): pin.buildModelFromUrdf(p, pin.JointModelFreeFlyer()), repeat=1, warmup=1)[
                    "median_us"
                ]
            )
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="every sixth URDF, 3 repeats")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results_load.json"))
    args = ap.parse_args()
    res = bench(3 if args.quick else args.repeat, args.quick)
    write_json(args.out, res)
    print(json.dumps(res["summary"], indent=2))


if __name__ == "__main__":
    main()
