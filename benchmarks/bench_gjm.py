"""µs per Generalized Jacobian Matrix: toolkit vs the numpy per-link oracle and the bare Pinocchio calls.

Usage::

    python benchmarks/bench_gjm.py [--quick] [--n N] [--repeat R] [--models ...] [--out FILE]
    python benchmarks/bench_gjm.py --before SRC [--rounds K] [--models M] [--n N] [--repeat R]

For each model (``titus_rr``, ``ur5_on_satellite``, ``panda_on_satellite``):

* ``single``: one configuration per call, work buffer passed (``data=``);
* ``batched``: ``generalized_jacobian(robot, Q)`` with ``Q`` of shape (N, nq), µs per configuration;

against, in the same process,

* (a) ``numpy``: ``benchmarks/gjm_numpy.py`` (Titus 1998, Eqs. 102, 110, 118-121 summed link by link),
  timed on ``min(N, 1000)`` configurations (it is linear in N) and reported per configuration;
* (b) ``bare_crba``: the loop of ``pin.crba`` + ``pin.computeFrameJacobian`` (the calls a GJM
  built from the mass matrix needs), and ``bare_used``: the loop of ``pin.computeCentroidalMap`` +
  ``pin.getFrameJacobian`` (the calls ``generalized_jacobian`` actually makes).

Timings: the thread's CPU clock (``time.thread_time``; the time spent waiting for a core is not
the cost of the call), variants interleaved round by round so that a change of machine load
affects all of them alike; medians and minima over rounds, ratios of the medians and medians of
the per-round ratios. Results go to ``--out`` as JSON with ``"backend"``: ``"C"`` if the C kernels
ran (``smm_dynamics/jacobians/_accel.py``), ``"NumPy"`` for the pure path (not built, or
``SMM_PURE=1``).

With ``--before SRC`` (a source tree of an earlier version, e.g. ``git worktree add /tmp/before
<commit>``): ``K`` rounds, each running one short worker process per variant, alternately:
``before`` (SRC, its default path), ``before, SMM_NUMBA=1`` (SRC's opt-in numba kernels, where
it has them), ``after`` (this tree, its default path) and ``after, SMM_PURE=1`` (this tree's pure
NumPy path). Each worker times, on the thread clock in interleaved rounds, the single GJM
without and with ``data=``, the single attitude-controlled Jacobian, their two Pinocchio calls,
and the batch GJM and attitude-controlled Jacobian (N configurations) against the loop of those
calls; the table gives the medians over rounds of the ratios, and the load average.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import smm_dynamics as smm

HERE = Path(__file__).resolve()
ROOT = HERE.parents[1]
MODELS = ("titus_rr", "ur5_on_satellite", "panda_on_satellite")


def _oracle_class() -> Any:
    path = HERE.parent / "gjm_numpy.py"
    spec = importlib.util.spec_from_file_location("smm_bench_gjm_numpy", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod.NumpyGJM


def _configurations(robot: Any, n: int, rng: np.random.Generator) -> np.ndarray:
    lo, hi = robot.joint_limits
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    Q = np.empty((n, robot.nq))
    for i in range(n):
        if robot.planar:
            Q[i] = robot.configuration(rng.normal(size=2), rng.uniform(-np.pi, np.pi), rng.uniform(lo, hi))
        else:
            quat = rng.normal(size=4)
            Q[i] = robot.configuration(rng.normal(size=3), quat / np.linalg.norm(quat), rng.uniform(lo, hi))
    return Q


def interleaved(variants: dict[str, tuple[Callable[[], Any], int, int]], rounds: int) -> dict[str, list[float]]:
    """µs per item of each variant ``(fn, calls per round, items per call)``, one sample per round.

    Every round times all variants back to back on the thread's CPU clock, after one warm-up call each.
    """
    for fn, _, _ in variants.values():
        fn()
    samples: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(rounds):
        for key, (fn, calls, items) in variants.items():
            t0 = time.thread_time()
            for _ in range(calls):
                fn()
            samples[key].append((time.thread_time() - t0) / (calls * items) * 1e6)
    return samples


def _summary(samples: dict[str, list[float]], ref: str) -> dict[str, Any]:
    """Median and minimum per variant, and the median over rounds of each variant's ratio to ``ref``."""
    return {
        k: {
            "median_us": statistics.median(v),
            "min_us": min(v),
            "ratio_to_" + ref: statistics.median(a / b for a, b in zip(v, samples[ref], strict=True)),
        }
        for k, v in samples.items()
    }


def bench_model(name: str, *, n: int, repeat: int, seed: int = 0) -> dict[str, Any]:
    """Time one model; returns µs per GJM (median, min) and the ratios to the oracle and the bare calls."""
    robot = smm.load(name)
    model, fid, lwa = robot.model, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
    gjm = smm.generalized_jacobian
    data = robot.create_data()
    Q = _configurations(robot, n, np.random.default_rng(seed))
    q = Q[0]
    oracle = _oracle_class()(robot)
    n_oracle = min(n, 1000)
    Qo = Q[:n_oracle]
    err = float(np.abs(gjm(robot, Qo, data=data) - oracle.gjm_batch(Qo)).max())

    def bare_crba() -> None:
        pin.crba(model, data, q)
        pin.computeFrameJacobian(model, data, q, fid, lwa)

    def bare_used() -> None:
        pin.computeCentroidalMap(model, data, q)
        pin.getFrameJacobian(model, data, fid, lwa)

    def loop_crba() -> None:
        for qi in Q:
            pin.crba(model, data, qi)
            pin.computeFrameJacobian(model, data, qi, fid, lwa)

    def loop_used() -> None:
        for qi in Q:
            pin.computeCentroidalMap(model, data, qi)
            pin.getFrameJacobian(model, data, fid, lwa)

    single = interleaved(
        {
            "gjm": (lambda: gjm(robot, q, data=data), 2000, 1),
            "numpy": (lambda: oracle.gjm(q), 20, 1),
            "bare_crba": (bare_crba, 2000, 1),
            "bare_used": (bare_used, 2000, 1),
        },
        repeat,
    )
    batched = interleaved(
        {
            "gjm": (lambda: gjm(robot, Q, data=data), 1, n),
            "numpy": (lambda: oracle.gjm_batch(Qo), 1, n_oracle),
            "bare_crba": (loop_crba, 1, n),
            "bare_used": (loop_used, 1, n),
        },
        repeat,
    )

    def ratios(t: dict[str, list[float]]) -> dict[str, float]:
        g = statistics.median(t["gjm"])
        return {
            "speedup_vs_numpy": statistics.median(t["numpy"]) / g,
            "ratio_vs_bare_crba": g / statistics.median(t["bare_crba"]),
            "ratio_vs_bare_used": g / statistics.median(t["bare_used"]),
        }

    return {
        "model": name,
        "n_arm": robot.n_arm,
        "N": n,
        "N_numpy": n_oracle,
        "max_abs_diff_vs_numpy": err,
        "single": _summary(single, "bare_used"),
        "batched": _summary(batched, "bare_used"),
        "ratios_single": ratios(single),
        "ratios_batched": ratios(batched),
    }


def backend() -> str:
    """``"C"``, ``"numba"`` (an earlier tree's opt-in kernels) or ``"NumPy"``: what the Jacobians ran."""
    from smm_dynamics.jacobians import _accel

    if hasattr(_accel, "backend"):
        return _accel.backend()
    return "NumPy" if _accel.kernels() is None else "numba"  # trees before the C kernels


def _worker(name: str, n: int, repeat: int) -> dict[str, Any]:
    """Single and batch GJM / attitude-controlled Jacobian against their Pinocchio calls (public API only)."""
    robot = smm.load(name)
    model, fid, lwa = robot.model, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
    data = robot.create_data()
    Q = _configurations(robot, n, np.random.default_rng(0))
    q = Q[0]
    gjm, att = smm.generalized_jacobian, smm.attitude_controlled_jacobian

    def floor() -> None:
        pin.computeCentroidalMap(model, data, q)
        pin.getFrameJacobian(model, data, fid, lwa)

    def loop() -> None:
        for qi in Q:
            pin.computeCentroidalMap(model, data, qi)
            pin.getFrameJacobian(model, data, fid, lwa)

    single = interleaved(
        {
            "floor": (floor, 2000, 1),
            "gjm": (lambda: gjm(robot, q), 2000, 1),
            "gjm_data": (lambda: gjm(robot, q, data=data), 2000, 1),
            "attitude": (lambda: att(robot, q), 2000, 1),
        },
        repeat,
    )
    batch = interleaved(
        {"floor": (loop, 1, n), "gjm": (lambda: gjm(robot, Q), 1, n), "attitude": (lambda: att(robot, Q), 1, n)},
        max(3, repeat // 2),
    )
    return {"backend": backend(), "single": _summary(single, "floor"), "batch": _summary(batch, "floor")}


#: ``--before`` variants: (label, tree (None: this one), environment overrides).
VARIANTS = (
    ("before", "before", {"SMM_NUMBA": None, "SMM_PURE": None}),
    ("before, SMM_NUMBA=1", "before", {"SMM_NUMBA": "1", "SMM_PURE": None}),
    ("after", None, {"SMM_NUMBA": None, "SMM_PURE": None}),
    ("after, SMM_PURE=1", None, {"SMM_NUMBA": None, "SMM_PURE": "1"}),
)


def _run_worker(src: Path, env_over: dict[str, str | None], name: str, n: int, repeat: int) -> dict[str, Any]:
    env = {k: v for k, v in os.environ.items() if k not in env_over}
    env.update({k: v for k, v in env_over.items() if v is not None}, PYTHONPATH=str(src))
    cmd = [sys.executable, str(HERE), "--worker", "--models", name, "--n", str(n), "--repeat", str(repeat)]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, timeout=1800)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def compare(before: Path, name: str, rounds: int, n: int, repeat: int) -> dict[str, Any]:
    """Alternate the workers of :data:`VARIANTS`; medians over rounds of each worker's ratios."""
    runs: dict[str, list[dict[str, Any]]] = {label: [] for label, _, _ in VARIANTS}
    loads = [os.getloadavg()[0]]
    for _ in range(rounds):
        for label, tree, env in VARIANTS:
            runs[label].append(_run_worker(before if tree else ROOT, env, name, n, repeat))
        loads.append(os.getloadavg()[0])
    table = {}
    for label, rs in runs.items():
        row = {"backend": sorted({r["backend"] for r in rs})}
        for part in ("single", "batch"):
            for key in rs[0][part]:
                row[f"{part}_{key}_us"] = statistics.median(r[part][key]["median_us"] for r in rs)
                if key != "floor":
                    row[f"{part}_{key}_ratio"] = statistics.median(r[part][key]["ratio_to_floor"] for r in rs)
        table[label] = row
    return {"model": name, "rounds": rounds, "N": n, "repeat": repeat, "load_1min": loads, "table": table, "runs": runs}


def _print_compare(res: dict[str, Any]) -> None:
    lo, hi = min(res["load_1min"]), max(res["load_1min"])
    print(f"{res['model']}, N = {res['N']}, {res['rounds']} rounds, load average (1 min) {lo:.2f}-{hi:.2f}")
    print("ratio to the two Pinocchio calls (single) / their loop (batch), medians over rounds")
    print(f"{'variant':<22s} {'backend':<8s} {'floor':>7s} {'gjm':>6s} {'data=':>6s} {'att':>6s} | "
          f"{'floor/cfg':>9s} {'gjm':>6s} {'att':>6s}")  # fmt: skip
    for label, r in res["table"].items():
        print(
            f"{label:<22s} {','.join(r['backend']):<8s} {r['single_floor_us']:5.2f}us {r['single_gjm_ratio']:5.2f}x "
            f"{r['single_gjm_data_ratio']:5.2f}x {r['single_attitude_ratio']:5.2f}x | {r['batch_floor_us']:7.3f}us "
            f"{r['batch_gjm_ratio']:5.2f}x {r['batch_attitude_ratio']:5.2f}x"
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="N = 500 and 3 repeats")
    p.add_argument("--n", type=int, default=None, help="batch size (default 10000)")
    p.add_argument("--repeat", type=int, default=None, help="interleaved rounds per measurement (default 7)")
    p.add_argument("--models", nargs="*", default=list(MODELS))
    p.add_argument("--out", default=None)
    p.add_argument("--before", type=Path, default=None, help="source tree of the version to compare against")
    p.add_argument("--rounds", type=int, default=3, help="--before: worker rounds per variant")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    n = args.n or (500 if args.quick else 10_000)
    repeat = args.repeat or (3 if args.quick else 7)
    if args.worker:
        print(json.dumps(_worker(args.models[0], n, repeat)))
        return
    from smm_dynamics._io import write_json
    from smm_dynamics.bench import machine_info

    if args.before is not None:
        models = [compare(args.before, m, args.rounds, n, repeat) for m in args.models]
        res = {"machine": machine_info(), "models": models}
        write_json(args.out or "benchmarks/results_gjm_compare.json", res)
        for r in res["models"]:
            _print_compare(r)
        return
    results = [bench_model(m, n=n, repeat=repeat) for m in args.models]
    out = args.out or "benchmarks/results_gjm.json"
    write_json(out, {"benchmark": "gjm", "machine": machine_info(), "backend": backend(), "results": results})
    print(f"post-Pinocchio algebra: {backend()}, load average {os.getloadavg()[0]:.2f}")
    for r in results:
        b, s, t = r["ratios_batched"], r["ratios_single"], r["batched"]
        print(
            f"{r['model']:>20}: batched {t['gjm']['median_us']:.2f} us/GJM (numpy {t['numpy']['median_us']:.1f}, "
            f"bare crba+J {t['bare_crba']['median_us']:.2f}, bare used {t['bare_used']['median_us']:.2f}) "
            f"-> x{b['speedup_vs_numpy']:.0f} vs numpy, {b['ratio_vs_bare_crba']:.2f} / "
            f"{b['ratio_vs_bare_used']:.2f} of bare; single {r['single']['gjm']['median_us']:.2f} us "
            f"(x{s['speedup_vs_numpy']:.0f} vs numpy, {s['ratio_vs_bare_used']:.2f} of bare used)"
        )
    print(json.dumps({"out": out}))


if __name__ == "__main__":
    main()
