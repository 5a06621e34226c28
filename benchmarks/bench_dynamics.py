"""Dynamics and GJM hot paths vs bare Pinocchio (the same benchmark as ``smm bench``), optionally before/after.

Usage::

    python benchmarks/bench_dynamics.py [--model NAME] [--repeat R] [--batch N] [--out FILE]
    python benchmarks/bench_dynamics.py --before SRC [--rounds K] ...

Without ``--before``: :func:`smm_dynamics.bench.bench_dynamics` (interleaved rounds,
ratios against the bare Pinocchio calls of the same process), table printed, JSON written.

With ``--before SRC`` (a source tree of an earlier version of the package, e.g. from
``git worktree add /tmp/before <commit>``): ``K`` rounds, each running one short worker
process on ``SRC`` and one on this tree, alternately, so both versions are timed in the
same run under the same machine load. Everything runs on one thread and is timed on the
thread's CPU clock (``time.thread_time``). The workers use only the public API (``smm.load``,
``smm.mass_matrix``, ... with and without ``data=``) and time the bare Pinocchio calls
next to them; the table gives, per call, the medians over rounds of the µs and of the
ratio to bare Pinocchio, before and after.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve()
ROOT = HERE.parents[1]


def _worker(model: str, repeat: int, batch: int) -> dict[str, Any]:
    """One measurement with whatever ``smm_dynamics`` is importable: µs per call and per configuration."""
    import numpy as np
    import pinocchio as pin

    import smm_dynamics as smm

    robot = smm.load(model)
    rng = np.random.default_rng(0)
    m, d, fid, lwa = robot.model, robot.create_data(), robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED

    def state() -> tuple[Any, Any, Any]:
        quat = rng.normal(size=4)
        q = robot.configuration(rng.normal(size=3), quat / np.linalg.norm(quat), rng.uniform(-1, 1, robot.n_arm))
        return q, rng.normal(size=robot.nv), rng.normal(size=robot.nv)

    q, v, tau = state()
    S = [state() for _ in range(max(batch, 1))]  # --batch 0: single calls only (one state for the unused closures)
    Q, V, T = (np.stack(x) for x in zip(*S, strict=True))
    pool = pin.ModelPool(m, 1)
    out = np.empty((batch, robot.nv))

    def gjm_bare() -> None:
        pin.computeCentroidalMap(m, d, q)
        pin.getFrameJacobian(m, d, fid, lwa)

    def gjm_loop() -> None:
        for qi in Q:
            pin.computeCentroidalMap(m, d, qi)
            pin.getFrameJacobian(m, d, fid, lwa)

    def crba_loop() -> None:
        for qi in Q:
            pin.crba(m, d, qi)

    single = {
        "mass_matrix": (
            lambda: pin.crba(m, d, q),
            lambda: smm.mass_matrix(robot, q, data=d),
            lambda: smm.mass_matrix(robot, q),
        ),
        "forward_dynamics": (
            lambda: pin.aba(m, d, q, v, tau),
            lambda: smm.forward_dynamics(robot, q, v, tau, data=d),
            lambda: smm.forward_dynamics(robot, q, v, tau),
        ),
        "inverse_dynamics": (
            lambda: pin.rnea(m, d, q, v, tau),
            lambda: smm.inverse_dynamics(robot, q, v, tau, data=d),
            lambda: smm.inverse_dynamics(robot, q, v, tau),
        ),
        "momentum": (
            lambda: pin.computeCentroidalMomentum(m, d, q, v),
            lambda: smm.momentum(robot, q, v, data=d),
            lambda: smm.momentum(robot, q, v),
        ),
        "generalized_jacobian": (
            gjm_bare,
            lambda: smm.generalized_jacobian(robot, q, data=d),
            lambda: smm.generalized_jacobian(robot, q),
        ),
    }
    batches = {
        "forward_dynamics": (
            lambda: pin.abaInParallel(1, pool, Q.T, V.T, T.T, out.T),
            lambda: smm.forward_dynamics(robot, Q, V, T),
        ),
        "inverse_dynamics": (
            lambda: pin.rneaInParallel(1, pool, Q.T, V.T, T.T, out.T),
            lambda: smm.inverse_dynamics(robot, Q, V, T),
        ),
        "mass_matrix": (crba_loop, lambda: smm.mass_matrix(robot, Q)),
        "generalized_jacobian": (gjm_loop, lambda: smm.generalized_jacobian(robot, Q)),
    }
    checks = getattr(importlib.import_module("smm_dynamics._checks"), "native", None)  # absent in older trees
    res: dict[str, Any] = {"checks": "pure" if checks is None else "native", "single": {}, "batch": {}}
    for name, fns in single.items():
        for f in fns:
            f()
        samples = [[], [], []]
        for _ in range(repeat):
            for k, f in enumerate(fns):
                t0 = time.thread_time()  # CPU time: on a loaded machine, waiting for a core is not cost
                for _ in range(2000):
                    f()
                samples[k].append((time.thread_time() - t0) / 2000 * 1e6)
        res["single"][name] = [statistics.median(s) for s in samples]
    for name, fns in batches.items() if batch else ():
        for f in fns:
            f()
        samples = [[], []]
        for _ in range(max(1, repeat // 3)):
            for k, f in enumerate(fns):
                t0 = time.thread_time()  # one thread: the kernels and loops run in this thread
                f()
                samples[k].append((time.thread_time() - t0) / batch * 1e6)
        res["batch"][name] = [statistics.median(s) for s in samples]
    return res


def _run_worker(src: Path, model: str, repeat: int, batch: int) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, str(HERE), "--worker", "--model", model, "--repeat", str(repeat), "--batch", str(batch)]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, timeout=1800)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def compare(before: Path, model: str, rounds: int, repeat: int, batch: int) -> dict[str, Any]:
    """Alternate worker runs on the ``before`` tree and on this tree; medians over rounds."""
    runs: dict[str, list[dict[str, Any]]] = {"before": [], "after": []}
    load_start = list(os.getloadavg())
    for _ in range(rounds):
        runs["before"].append(_run_worker(before, model, repeat, batch))
        runs["after"].append(_run_worker(ROOT, model, repeat, batch))
    table: dict[str, Any] = {"checks": {tag: sorted({r.get("checks", "pure") for r in rs}) for tag, rs in runs.items()}}
    table.update(single={}, batch={})
    for name in runs["after"][0]["single"]:
        row = {}
        for tag, rs in runs.items():
            bare = statistics.median(r["single"][name][0] for r in rs)
            row[tag] = {
                "bare_us": bare,
                "with_data_us": statistics.median(r["single"][name][1] for r in rs),
                "without_data_us": statistics.median(r["single"][name][2] for r in rs),
                "ratio_with_data": statistics.median(r["single"][name][1] / r["single"][name][0] for r in rs),
                "ratio_without_data": statistics.median(r["single"][name][2] / r["single"][name][0] for r in rs),
            }
        table["single"][name] = row
    for name in runs["after"][0]["batch"]:
        table["batch"][name] = {
            tag: {
                "floor_us_per_config": statistics.median(r["batch"][name][0] for r in rs),
                "toolkit_us_per_config": statistics.median(r["batch"][name][1] for r in rs),
                "ratio": statistics.median(r["batch"][name][1] / r["batch"][name][0] for r in rs),
            }
            for tag, rs in runs.items()
        }
    loads = {"load_start": load_start, "load_end": list(os.getloadavg())}
    return {"model": model, "rounds": rounds, "repeat": repeat, "batch_n": batch, "table": table, "runs": runs, **loads}


def _print_compare(res: dict[str, Any]) -> None:
    from smm_dynamics.bench import machine_info

    m = machine_info()
    load = " -> ".join(", ".join(f"{x:.2f}" for x in res[k]) for k in ("load_start", "load_end"))
    print(f"{res['model']}, {m['processor']}, {m['cpu_count']} CPUs, load average (1, 5, 15 min) {load}")
    checks = res["table"]["checks"]
    print(f"checks: before {'/'.join(checks['before'])}, after {'/'.join(checks['after'])}")
    print("single calls: ratio to bare Pinocchio (median over rounds), before -> after")
    for name, row in res["table"]["single"].items():
        b, a = row["before"], row["after"]
        print(
            f"  {name:<22s} bare {a['bare_us']:6.2f} us | data= {b['ratio_with_data']:6.2f}x -> "
            f"{a['ratio_with_data']:5.2f}x | no data {b['ratio_without_data']:6.2f}x -> {a['ratio_without_data']:5.2f}x"
        )
    print(f"batches (N = {res['batch_n']}, 1 thread): ratio to the floor, before -> after")
    for name, row in res["table"]["batch"].items():
        b, a = row["before"], row["after"]
        print(
            f"  {name:<22s} floor {a['floor_us_per_config']:6.3f} us/config | {b['ratio']:5.2f}x -> {a['ratio']:5.2f}x"
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", default="ur5_on_satellite")
    p.add_argument("--repeat", type=int, default=15)
    p.add_argument("--batch", type=int, default=10_000)
    p.add_argument("--out", default=None)
    p.add_argument("--before", type=Path, default=None, help="source tree of the version to compare against")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        print(json.dumps(_worker(args.model, args.repeat, args.batch)))
        return
    sys.path.insert(0, str(ROOT))  # this tree's package, also when another copy is installed
    from smm_dynamics._io import write_json
    from smm_dynamics.bench import bench_dynamics, format_table, machine_info

    if args.before is not None:
        res = compare(args.before, args.model, args.rounds, args.repeat, args.batch)
        res["machine"] = machine_info()
        write_json(args.out or "benchmarks/results_dynamics_compare.json", res)
        _print_compare(res)
        return
    res = bench_dynamics(args.model, repeat=args.repeat, batch=args.batch)
    write_json(args.out or "benchmarks/results_dynamics.json", res)
    print(format_table(res))


if __name__ == "__main__":
    main()
