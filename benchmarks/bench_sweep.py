"""Wall time of ``smm sweep`` on one and two local processes against a plain loop of ``scenarios.run``.

Timed in the same run, on the Fig. 45 grid (``titus1998-cmg-step``, ``K1 = 0.10 ... 0.16``, 4 runs
of 4 s simulated time):

- ``baseline_loop``: ``[scenarios.run(name, K1=k, duration=4.0).metrics[m] for k in grid]``, what a
  user would write without the sweep;
- ``sweep_workers_1``: :func:`smm_dynamics.sweep.sweep` in this process (adds the table and the
  transitions);
- ``sweep_workers_2``: the same on two processes (includes starting them).

The tables of the three are compared (``identical``). Ratios are against the baseline.

Usage: ``python benchmarks/bench_sweep.py [--out FILE] [--points N]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from smm_dynamics._io import write_json
from smm_dynamics.bench import machine_info
from smm_dynamics.scenarios import run
from smm_dynamics.sweep import Axis, sweep

NAME, METRIC = "titus1998-cmg-step", "min_det_D"


def main() -> None:
    """Time the three ways and write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="benchmarks/results_sweep.json")
    ap.add_argument("--points", type=int, default=4)
    args = ap.parse_args()
    grid = tuple(float(k) for k in np.linspace(0.10, 0.16, args.points))
    t0 = time.perf_counter()
    base = [run(NAME, K1=k, duration=4.0).metrics[METRIC] for k in grid]
    t_base = time.perf_counter() - t0
    out = {"machine": machine_info(), "grid": list(grid), "baseline_loop_s": t_base}
    same = True
    for w in (1, 2):
        t0 = time.perf_counter()
        res = sweep(NAME, [Axis("K1", grid)], [METRIC], fixed={"duration": 4.0}, workers=w)
        dt = time.perf_counter() - t0
        out[f"sweep_workers_{w}_s"] = dt
        out[f"sweep_workers_{w}_ratio"] = dt / t_base
        same = same and [r[METRIC] for r in res.rows] == base
    out["identical"] = same
    write_json(args.out, out)
    print({k: v for k, v in out.items() if k != "machine"})


if __name__ == "__main__":
    main()
