"""Benchmark of the workspace map's hot loop: configurations per second.

Cases (``--quick`` shrinks them for a smoke run):

* ``titus_rr`` on its 720 x 720 grid (518,400 configurations);
* ``ur5_on_satellite`` on 10^6 scrambled Sobol samples.

For each case and for 1 and 2 worker processes it times

* ``evaluation``: the chunked, vectorised evaluation of sigma_min of the GJM
  and the end-effector radius over all samples (what scales with the map size);
* ``full map``: the whole ``workspace_map`` call (evaluation plus singular-set
  location, band polishing, process start-up),

The evaluation runs on the toolkit's batched ``generalized_jacobian`` (Pinocchio
centroidal map and frame Jacobian) plus ``pin.centerOfMass`` for the radius.
Baselines in the same process, on a subset, in configurations per second:

* ``per_configuration_loop``: the straightforward loop a researcher would
  write, ``generalized_jacobian(robot, q)`` per configuration followed by
  ``numpy.linalg.svd``;
* ``numpy_rederivation``: the vectorised NumPy re-derivation of the GJM
  (``tests/workspace_oracle.py``, the map's evaluator before it moved onto
  Pinocchio) with the same sigma_min, one worker. Timings use ``time.perf_counter``
after a warm-up; ``median`` and ``min`` over the repeats. Results go to
``--out`` (JSON, written atomically).

Run: ``.venv/bin/python benchmarks/bench_workspace.py [--quick] [--out FILE]``
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from typing import Any

import numpy as np


def _timeit(fn: Any, repeat: int) -> dict[str, float]:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return {"median_s": statistics.median(times), "min_s": min(times), "repeat": repeat}


def _baseline(robot: Any, theta: np.ndarray) -> float:
    """Configurations per second of the per-configuration loop (GJM + SVD)."""
    from smm_dynamics.jacobians import generalized_jacobian

    data = robot.create_data()
    qs = [robot.configuration(arm=t) for t in theta]
    generalized_jacobian(robot, qs[0], data=data)  # warm-up
    t = time.perf_counter()
    for q in qs:
        np.linalg.svd(generalized_jacobian(robot, q, data=data), compute_uv=False)[-1]
    return len(qs) / (time.perf_counter() - t)


def _numpy_rederivation(robot: Any, theta: np.ndarray, repeat: int) -> float:
    """Configurations per second of the hand-derived vectorised NumPy GJM (tests/workspace_oracle.py)."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "tests"))
    import workspace_oracle

    from smm_dynamics.workspace.kinematics import sigma_min

    chain = workspace_oracle.chain_from_robot(robot)

    def run() -> None:
        for a in range(0, len(theta), 4096):
            J, rho = workspace_oracle.evaluate(chain, theta[a : a + 4096])
            sigma_min(J), np.sqrt(np.einsum("ni,ni->n", rho, rho))

    run()
    return len(theta) / _timeit(run, repeat)["median_s"]


def bench_case(name: str, *, resolution: int | None, samples: int | None, repeat: int, n_base: int) -> dict[str, Any]:
    """Time one model: evaluation and full map for 1 and 2 workers, and the per-configuration baseline."""
    import smm_dynamics as smm
    from smm_dynamics.workspace import workspace_map
    from smm_dynamics.workspace.parallel import evaluate_samples
    from smm_dynamics.workspace.sampling import make_design, points, resolve_limits

    robot = smm.load(name)
    lo, hi = resolve_limits(robot, None)
    design = make_design(robot, lo, hi, resolution or 2, samples)
    pts = points(design, 0, design.size) if design.kind == "sobol" else None
    n = design.size
    out: dict[str, Any] = {"model": name, "design": design.kind, "n_configurations": n, "runs": {}}
    from smm_dynamics.workspace.kinematics import evaluate

    evaluate(robot, points(design, 0, 4096) if pts is None else pts[:4096])  # warm-up
    evaluate_samples(robot, design, "free-floating", pts=pts, workers=2)  # warm-up, starts the fork server
    kw = {"resolution": resolution} if resolution else {"samples": samples}
    for w in (1, 2):
        ev = _timeit(lambda w=w: evaluate_samples(robot, design, "free-floating", pts=pts, workers=w), repeat)
        t = time.perf_counter()
        m = workspace_map(robot, workers=w, progress=False, **kw)
        full = time.perf_counter() - t
        out["runs"][f"workers={w}"] = {
            "evaluation": ev,
            "evaluation_configurations_per_second": n / ev["median_s"],
            "evaluation_configurations_per_second_best": n / ev["min_s"],
            "full_map_s": full,
            "full_map_configurations_per_second": n / full,
            "pdw": m.pdw,
            "pdw_fraction": m.pdw_fraction,
            "n_singular": len(m.singular),
        }
        print(
            f"{name:18s} workers={w}: evaluation {n / ev['median_s']:12,.0f} conf/s (median of {repeat}), "
            f"full map {full:6.2f} s = {n / full:12,.0f} conf/s",
            file=sys.stderr,
        )
    th = points(design, 0, n_base) if pts is None else pts[:n_base]
    if design.kind == "grid":  # spread the subset over the whole grid
        th = points(design, 0, n)[np.linspace(0, n - 1, n_base).astype(int)]
    base = _baseline(robot, th)
    out["baseline_per_configuration_loop"] = {"configurations_per_second": base, "n_timed": n_base}
    th_np = points(design, 0, min(n, 1 << 17)) if pts is None else pts[: 1 << 17]
    numpy_rate = _numpy_rederivation(robot, th_np, repeat)
    out["baseline_numpy_rederivation_1_worker"] = {"configurations_per_second": numpy_rate, "n_timed": len(th_np)}
    best = out["runs"]["workers=2"]["evaluation_configurations_per_second"]
    out["speedup_vs_loop_2_workers"] = best / base
    print(
        f"{name:18s} per-configuration loop (GJM + SVD): {base:12,.0f} conf/s; speed-up {best / base:.0f}x",
        file=sys.stderr,
    )
    print(f"{name:18s} NumPy re-derivation, 1 worker: {numpy_rate:12,.0f} conf/s", file=sys.stderr)
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns 0."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="small cases (titus_rr 240 x 240, ur5 10^5 samples)")
    p.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results_workspace.json"))
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args(argv)
    from smm_dynamics._io import write_json

    rr_res = 240 if args.quick else 720
    ur_n = 10**5 if args.quick else 10**6
    results = {
        "benchmark": "workspace map hot loop",
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()},
        "quick": args.quick,
        "goal": ">= 100,000 configurations per second for titus_rr",
        "cases": [
            bench_case("titus_rr", resolution=rr_res, samples=None, repeat=args.repeat, n_base=2000),
            bench_case("ur5_on_satellite", resolution=None, samples=ur_n, repeat=max(1, args.repeat - 1), n_base=1000),
        ],
    }
    write_json(args.out, results)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
