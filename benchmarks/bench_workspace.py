"""Benchmark of the workspace map: evaluation rate, full-map time, workers, Dask, against baselines in the same run.

Cases (``--quick`` shrinks them): ``titus_rr`` on its 720 x 720 grid (518,400
configurations) and ``ur5_on_satellite`` on 10^6 scrambled Sobol samples.

Measured in this process, interleaved rounds, medians (and minima):

* ``evaluation``: the chunked evaluation of sigma_min and the radius of all
  samples on 1 and 2 workers (at least 7 interleaved rounds); the persistent pool
  (``start_pool``) is started before timing, as a long-running process would; ratio
  2 workers / 1 worker; the CPU seconds both workers and the parent spend against one
  worker (``/proc``: the cost of the parallel path, whatever the load); and the
  2-worker timeline (each chunk timed in its worker): how far apart the workers
  finish and how long they are not evaluating;
* ``pinocchio_floor``: the bare loop of the two Pinocchio calls the evaluation
  needs per configuration (``computeCentroidalMap`` + ``getFrameJacobian``) on
  one block, against the evaluation of the same block (ratio >= 1);
* ``rho_from_positions``: the previous evaluator (rho read from ``data.com`` /
  ``data.oMf`` per configuration) against the current one (rho off the
  Jacobians' base-rate columns), same block;
* ``refinement``: the full map on one worker with analytic derivatives
  against the forward-difference stencils (``refine.DERIVATIVES = "fd"``);
* ``stages``: this process's CPU clock per stage of a 1-worker full map
  (sample generation, evaluation, Newton from seeds or grid roots, tracing,
  band polishing, the rest: intervals and result assembly);
* ``dask``: the evaluation on a ``dask.distributed.LocalCluster`` of 2 worker
  processes (started before timing) against the local pool of 2;
* ``baseline_tree`` (``--baseline-ref REF``, repeatable): the full map of the same case with
  the package of each git revision ``REF`` (extracted to a temporary folder), run in
  subprocesses interleaved with one of the current tree: the before/after ratios,
  on the wall clock and on the subprocess's CPU clock (``time.process_time``; for
  one worker the whole map, without the time spent waiting for a core on a shared machine).

The machine's load average is recorded before and after (the machine may be
shared). Results go to ``--out`` (JSON, written atomically).

Run: ``.venv/bin/python benchmarks/bench_workspace.py [--quick] [--baseline-ref a126717 ...] [--out FILE]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))


def _rounds(fns: dict[str, Any], repeat: int) -> dict[str, dict[str, float]]:
    """Time each function ``repeat`` times, interleaved, after one untimed warm-up call each; median and minimum [s].

    The warm-up keeps first-use costs (a worker's first imports and per-thread buffers) out of
    the timings, as in a long-running process; on titus_rr the first 2-worker call measured within
    the run-to-run spread of the later ones (0.46-0.54 s against 0.44-0.61 s, idle machine).
    """
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t)
    return {k: {"median_s": statistics.median(v), "min_s": min(v), "repeat": repeat} for k, v in times.items()}


def _floor_and_previous(robot: Any, theta: np.ndarray, repeat: int) -> dict[str, Any]:
    """Evaluation of one block against the bare Pinocchio loop and the previous (positions) evaluator."""
    import pinocchio as pin

    from smm_dynamics.jacobians._core import generalized_jacobian_with_offsets
    from smm_dynamics.workspace.kinematics import configurations, evaluate
    from smm_dynamics.workspace.measure import sigma_min

    model, data, fid = robot.model, robot.create_data(), robot.ee_frame_id
    Q = configurations(robot, theta)

    def floor() -> None:
        out: list[np.ndarray] = []
        for q in Q:
            out.append(pin.computeCentroidalMap(model, data, q))
            out.append(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED))
        np.concatenate(out)

    def now() -> None:
        J, rho = evaluate(robot, theta)
        sigma_min(J), np.sqrt(np.einsum("ni,ni->n", rho, rho))

    def previous() -> None:
        J, rho = generalized_jacobian_with_offsets(robot, configurations(robot, theta), data=robot.create_data())
        sigma_min(J), np.sqrt(np.einsum("ni,ni->n", rho, rho))

    now()
    t = _rounds({"pinocchio_floor": floor, "now": now, "rho_from_positions": previous}, repeat)
    n = len(theta)
    return {
        "n_block": n,
        "configurations_per_second": {k: n / v["median_s"] for k, v in t.items()},
        "ratio_now_over_floor": t["now"]["median_s"] / t["pinocchio_floor"]["median_s"],
        "ratio_previous_over_now": t["rho_from_positions"]["median_s"] / t["now"]["median_s"],
    }


def _dask(robot: Any, design: Any, pts: Any, repeat: int, local_s: float) -> dict[str, Any]:
    """Evaluation on a 2-process LocalCluster (started before timing) against the local pool of 2."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - optional dependency
        return {"skipped": "dask.distributed not installed"}
    from smm_dynamics.workspace.parallel import evaluate_samples

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        with Client(cl) as client:
            evaluate_samples(robot, design, "free-floating", pts=pts, scheduler=client)  # warm-up
            t = _rounds(
                {"dask": lambda: evaluate_samples(robot, design, "free-floating", pts=pts, scheduler=client)}, repeat
            )
    return {
        "evaluation": t["dask"],
        "configurations_per_second": design.size / t["dask"]["median_s"],
        "ratio_dask_over_local_pool": t["dask"]["median_s"] / local_s,
    }


def _process_cpu(pids: list[int]) -> float | None:
    """User + system CPU seconds of processes ``pids`` so far (Linux ``/proc``), or None elsewhere."""
    try:
        tot = 0
        for pid in pids:
            with open(f"/proc/{pid}/stat") as fh:
                f = fh.read().rsplit(")", 1)[1].split()
            tot += int(f[11]) + int(f[12])  # utime, stime [clock ticks]
        return tot / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _cpu_accounting(pool: Any, run: Any, repeat: int) -> dict[str, Any]:
    """CPU seconds of ``run(1)`` (this process) against ``run(2)`` (both pool workers and this process), medians.

    Independent of how busy the machine is: the extra CPU two workers spend over one is the cost of
    the parallel path (dispatch, pickling, transfer, per-chunk set-up), the rest of a missing 2x is
    waiting for a core.
    """
    pids = list(getattr(pool, "_processes", {}) or {})
    one, two, parent = [], [], []
    for _ in range(repeat):
        c = time.process_time()
        run(1)
        one.append(time.process_time() - c)
        w0, c = _process_cpu(pids), time.process_time()
        run(2)
        parent.append(time.process_time() - c)
        w1 = _process_cpu(pids)
        if w0 is None or w1 is None:
            return {"skipped": "no /proc CPU accounting here"}
        two.append(w1 - w0 + parent[-1])
    med = statistics.median
    return {
        "cpu_1_worker_s": med(one),
        "cpu_2_workers_total_s": med(two),
        "cpu_parent_with_2_workers_s": med(parent),
        "ratio_cpu_2_workers_over_1": med(two) / med(one),
        "clock_resolution_s": 1.0 / os.sysconf("SC_CLK_TCK"),
    }


_STAGES = ("points", "evaluate_samples", "singular_from_samples", "singular_on_grid", "traced_bands", "polish_extreme")


def _timed_chunk(*args: Any) -> tuple[int, float, float]:
    """A worker's chunk evaluation with its pid and its start and end on the shared monotonic clock [s]."""
    from smm_dynamics.workspace.parallel import evaluate_chunk

    t0 = time.perf_counter()
    evaluate_chunk(*args)
    return os.getpid(), t0, time.perf_counter()


def _timeline(robot: Any, design: Any, pts: Any, repeat: int) -> dict[str, Any]:
    """How the 2 workers share the evaluation: wall time, gap between their last chunk ends, idle time.

    Per round: the gap is how long one worker waited while the other finished; the idle time is
    twice the wall time minus the time both spent evaluating. The chunks (``parallel._chunks``)
    and the pool are the evaluation's own; each chunk is timed inside its worker
    (``time.perf_counter``, the same monotonic clock in every process on Linux).
    """
    from smm_dynamics.workspace import parallel

    calls = [
        (robot, design, a, b, "free-floating", None if pts is None else pts[a:b])
        for a, b in parallel._chunks(design.size)
    ]
    rounds = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        spans = [r for _, r in parallel._on_pool(_timed_chunk, calls, 2)]
        wall = time.perf_counter() - t0
        ends = {}
        busy = 0.0
        for pid, a, b in spans:
            ends[pid] = max(ends.get(pid, 0.0), b - t0)
            busy += b - a
        rounds.append({"wall_s": wall, "end_gap_s": max(ends.values()) - min(ends.values()), "idle_s": 2 * wall - busy})
    med = statistics.median
    return {
        "chunks": len(calls),
        "wall_s_median": med(r["wall_s"] for r in rounds),
        "end_gap_s_median": med(r["end_gap_s"] for r in rounds),
        "idle_s_median": med(r["idle_s"] for r in rounds),
        "rounds": rounds,
    }


def _stages(robot: Any, kw: dict[str, Any]) -> dict[str, float]:
    """CPU seconds of each stage of a 1-worker full map (the stage functions ``core`` calls, wrapped)."""
    from smm_dynamics.workspace import core

    saved = {n: getattr(core, n) for n in _STAGES}
    cpu = dict.fromkeys(_STAGES, 0.0)

    def timed(name: str, fn: Any) -> Any:
        def call(*a: Any, **k: Any) -> Any:
            c = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                cpu[name] += time.process_time() - c

        return call

    for n, fn in saved.items():
        setattr(core, n, timed(n, fn))
    try:
        c = time.process_time()
        core.workspace_map(robot, workers=1, progress=False, **kw)
        total = time.process_time() - c
    finally:
        for n, fn in saved.items():
            setattr(core, n, fn)
    return {"total_cpu_s": total, **{f"{n}_cpu_s": v for n, v in cpu.items()}, "rest_cpu_s": total - sum(cpu.values())}


_SUBPROCESS = """
import json, sys, time
import smm_dynamics as smm
from smm_dynamics.workspace import workspace_map
kw = json.loads(sys.argv[1])
robot = smm.load(kw.pop("model"))
w = kw["workers"]
if w > 1:
    try:
        from smm_dynamics.workspace.parallel import start_pool
        start_pool(w)  # a persistent pool where the revision has one
    except ImportError:
        pass
workspace_map(robot, **dict(kw, progress=False, **({"resolution": 16} if "resolution" in kw else {"samples": 256})))
t, c = time.perf_counter(), time.process_time()
m = workspace_map(robot, progress=False, **kw)
print(json.dumps({"total_s": time.perf_counter() - t, "cpu_s": time.process_time() - c,
                  "evaluation_s": m.info["evaluation_seconds"], "n_pdw": len(m.pdw), "pdw_fraction": m.pdw_fraction}))
"""


def _full_map_subprocess(tree: str, kw: dict[str, Any]) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=tree, MPLBACKEND="Agg")
    out = subprocess.run(
        [sys.executable, "-c", _SUBPROCESS, json.dumps(kw)],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _baseline(refs: list[str], kws: list[dict[str, Any]], repeat: int) -> list[dict[str, Any]]:
    """Full maps with the package at each git revision of ``refs`` and with the current tree, in subprocesses.

    Per case and round the trees run one after the other (the revisions, then the current tree),
    so every ratio compares maps timed minutes apart at most, under the same load.
    """
    with tempfile.TemporaryDirectory(prefix="smm-baseline-") as tmp:
        trees = {}
        for ref in refs:
            trees[ref] = os.path.join(tmp, ref.replace("/", "_"))
            os.makedirs(trees[ref])
            arch = subprocess.run(["git", "-C", ROOT, "archive", ref], capture_output=True, check=True).stdout
            subprocess.run(["tar", "-x", "-C", trees[ref]], input=arch, check=True)
        trees["now"] = ROOT
        rows = []
        for kw in kws:
            runs: dict[str, list[dict[str, Any]]] = {k: [] for k in trees}
            for _ in range(repeat):
                for k, tree in trees.items():
                    runs[k].append(_full_map_subprocess(tree, kw) | {"load_average": os.getloadavg()})
            med = {k: statistics.median(r["total_s"] for r in v) for k, v in runs.items()}
            cpu = {k: statistics.median(r["cpu_s"] for r in v) for k, v in runs.items()}
            rows.append(
                {
                    "case": kw,
                    "refs": refs,
                    "runs": runs,
                    "median_total_s": med,
                    "speedup": {ref: med[ref] / med["now"] for ref in refs},
                    # this process's CPU clock: the whole map for workers=1 (not the waiting for a core)
                    "median_cpu_s": cpu,
                    "speedup_cpu": {ref: cpu[ref] / cpu["now"] for ref in refs},
                    "same_pdw": all(r["n_pdw"] == runs["now"][0]["n_pdw"] for v in runs.values() for r in v),
                }
            )
            print(
                f"baseline {kw}: "
                + ", ".join(f"{k} {med[k]:.2f} s (CPU {cpu[k]:.2f} s)" for k in trees)
                + f", load {os.getloadavg()[0]:.2f}",
                file=sys.stderr,
            )
    return rows


def bench_case(name: str, *, resolution: int | None, samples: int | None, repeat: int) -> dict[str, Any]:
    """Time one model (see the module docstring)."""
    import smm_dynamics as smm
    from smm_dynamics.workspace import refine, workspace_map
    from smm_dynamics.workspace.parallel import evaluate_samples, start_pool
    from smm_dynamics.workspace.sampling import make_design, points, resolve_limits

    robot = smm.load(name)
    lo, hi = resolve_limits(robot, None)
    design = make_design(robot, lo, hi, resolution or 2, samples)
    pts = points(design, 0, design.size) if design.kind == "sobol" else None
    n = design.size
    block = points(design, 0, 4096) if pts is None else pts[:4096]
    out: dict[str, Any] = {"model": name, "design": design.kind, "n_configurations": n}
    out["block"] = _floor_and_previous(robot, block, 3 * repeat)
    start_pool(2)  # outside the timed part
    evaluation_rounds = max(
        repeat, 7
    )  # cheap next to the full maps, and the 2-worker ratio is a ratio of two noisy times
    ev = _rounds(
        {w: lambda w=w: evaluate_samples(robot, design, "free-floating", pts=pts, workers=w) for w in (1, 2)},
        evaluation_rounds,
    )
    out["evaluation"] = {f"workers={w}": {**ev[w], "configurations_per_second": n / ev[w]["median_s"]} for w in (1, 2)}
    out["evaluation"]["ratio_2_workers_over_1"] = ev[1]["median_s"] / ev[2]["median_s"]
    out["evaluation"]["timeline_2_workers"] = _timeline(robot, design, pts, evaluation_rounds)
    out["evaluation"]["cpu_accounting"] = _cpu_accounting(
        start_pool(2), lambda w: evaluate_samples(robot, design, "free-floating", pts=pts, workers=w), repeat
    )
    kw = {"resolution": resolution} if resolution else {"samples": samples}
    full: dict[str, Any] = {}
    for w in (1, 2):
        t = time.perf_counter()
        m = workspace_map(robot, workers=w, progress=False, **kw)
        full[f"workers={w}"] = {"total_s": time.perf_counter() - t, "evaluation_s": m.info["evaluation_seconds"]}
    refine.DERIVATIVES = "fd"
    try:
        t = time.perf_counter()
        m_fd = workspace_map(robot, workers=1, progress=False, **kw)
        full["workers=1, finite-difference refinement"] = {"total_s": time.perf_counter() - t}
    finally:
        refine.DERIVATIVES = "analytic"
    full["ratio_fd_over_analytic_1_worker"] = (
        full["workers=1, finite-difference refinement"]["total_s"] / full["workers=1"]["total_s"]
    )
    full["ratio_2_workers_over_1"] = full["workers=1"]["total_s"] / full["workers=2"]["total_s"]
    full["pdw"], full["pdw_fraction"], full["pdw_fraction_fd"] = m.pdw, m.pdw_fraction, m_fd.pdw_fraction
    out["full_map"] = full
    out["stages_1_worker"] = _stages(robot, kw)
    out["dask_local_cluster"] = _dask(robot, design, pts, repeat, ev[2]["median_s"])
    brief = {k: v for k, v in out.items() if k not in ("full_map", "stages_1_worker")}
    brief["full_map_s"] = {k: v for k, v in full.items() if k.startswith(("workers", "ratio"))}
    brief["stages_cpu_s"] = {k: round(v, 3) for k, v in out["stages_1_worker"].items()}
    print(json.dumps(brief, default=str, indent=1), file=sys.stderr)
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns 0."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="small cases (titus_rr 240 x 240, ur5 10^5 samples)")
    p.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results_workspace.json"))
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument(
        "--baseline-ref",
        action="append",
        default=None,
        help="git revision to compare full-map times with (subprocesses); repeat for several",
    )
    p.add_argument("--only-baseline", action="store_true", help="only the --baseline-ref comparison")
    args = p.parse_args(argv)
    if args.repeat < 1:
        p.error("--repeat must be at least 1")
    if args.only_baseline and not args.baseline_ref:
        p.error("--only-baseline needs --baseline-ref")
    from smm_dynamics._io import write_json

    rr_res = 240 if args.quick else 720
    ur_n = 10**5 if args.quick else 10**6
    load0 = os.getloadavg()
    results: dict[str, Any] = {
        "benchmark": "workspace map",
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()},
        "load_average_before": load0,
        "quick": args.quick,
        "goals": {
            "titus_rr_720x720_configurations_per_second_1_worker": 600_000,
            "ur5_sobol_1e6_speedup_vs_before": 2.0,
            "ratio_2_workers_over_1_idle_machine": 1.7,
        },
    }
    if not args.only_baseline:
        results["cases"] = [
            bench_case("titus_rr", resolution=rr_res, samples=None, repeat=args.repeat),
            bench_case("ur5_on_satellite", resolution=None, samples=ur_n, repeat=max(1, args.repeat - 1)),
        ]
    if args.baseline_ref:
        kws = [{"model": "ur5_on_satellite", "samples": ur_n, "workers": w} for w in (1, 2)]
        kws.append({"model": "titus_rr", "resolution": rr_res, "workers": 1})
        results["baseline_tree"] = _baseline(args.baseline_ref, kws, max(1, args.repeat - 1))
    results["load_average_after"] = os.getloadavg()
    write_json(args.out, results)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
