"""µs per Generalized Jacobian Matrix: toolkit vs the numpy per-link oracle and the bare Pinocchio calls.

Usage: ``python benchmarks/bench_gjm.py [--quick] [--n N] [--repeat R] [--out FILE]``.

For each model (``titus_rr``, ``ur5_on_satellite``, ``panda_on_satellite``):

* ``single``: one configuration per call, work buffer passed (``data=``);
* ``batched``: ``generalized_jacobian(robot, Q)`` with ``Q`` of shape (N, nq), µs per configuration;

against, in the same process,

* (a) ``numpy``: ``benchmarks/gjm_numpy.py`` (Titus 1998, Eqs. 102, 110, 118-121 summed link by link),
  timed on ``min(N, 1000)`` configurations (it is linear in N) and reported per configuration;
* (b) ``bare_crba``: the loop of ``pin.crba`` + ``pin.computeFrameJacobian`` (the calls a GJM
  built from the mass matrix needs), and ``bare_used``: the loop of ``pin.computeCentroidalMap`` +
  ``pin.getFrameJacobian`` (the calls ``generalized_jacobian`` actually makes).

Timings: ``time.perf_counter``, warm-up, median and minimum over repeats (see
:func:`smm_dynamics.bench.time_call`). Ratios use the medians. Results go to ``--out`` as JSON,
with ``"numba"``: the numba version whose kernels ran (``smm_dynamics/jacobians/_accel.py``), or
None for the NumPy path (numba absent or ``SMM_NUMBA=0``). The script sets
``SMM_NUMBA=1`` (the opt-in accelerator) unless the environment sets it already.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import smm_dynamics as smm
from smm_dynamics._io import write_json
from smm_dynamics.bench import machine_info, time_call
from smm_dynamics.jacobians import generalized_jacobian

# the opt-in numba accelerator of the Jacobians (docs/jacobians.md); SMM_NUMBA=0 measures the default path
os.environ.setdefault("SMM_NUMBA", "1")

MODELS = ("titus_rr", "ur5_on_satellite", "panda_on_satellite")


def _oracle_class() -> Any:
    path = Path(__file__).resolve().parent / "gjm_numpy.py"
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


def bench_model(name: str, *, n: int, repeat: int, seed: int = 0) -> dict[str, Any]:
    """Time one model; returns µs per GJM (median, min) and the ratios."""
    robot = smm.load(name)
    model, fid, lwa = robot.model, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
    data = robot.create_data()
    rng = np.random.default_rng(seed)
    Q = _configurations(robot, n, rng)
    q = Q[0]
    oracle = _oracle_class()(robot)
    n_oracle = min(n, 1000)
    err = float(np.abs(generalized_jacobian(robot, Q[:n_oracle], data=data) - oracle.gjm_batch(Q[:n_oracle])).max())

    def bare_crba_single() -> None:
        pin.crba(model, data, q)
        pin.computeFrameJacobian(model, data, q, fid, lwa)

    def bare_used_single() -> None:
        pin.computeCentroidalMap(model, data, q)
        pin.getFrameJacobian(model, data, fid, lwa)

    def bare_crba_batch() -> None:
        for qi in Q:
            pin.crba(model, data, qi)
            pin.computeFrameJacobian(model, data, qi, fid, lwa)

    def bare_used_batch() -> None:
        for qi in Q:
            pin.computeCentroidalMap(model, data, qi)
            pin.getFrameJacobian(model, data, fid, lwa)

    Qo = Q[:n_oracle]

    single = {
        "gjm": time_call(lambda: generalized_jacobian(robot, q, data=data), repeat=repeat),
        "numpy": time_call(lambda: oracle.gjm(q), repeat=repeat),
        "bare_crba": time_call(bare_crba_single, repeat=repeat),
        "bare_used": time_call(bare_used_single, repeat=repeat),
    }
    # batched: the variants are interleaved round by round, so that a change of machine load
    # during the run affects all of them alike; per-round ratios are reported too.
    variants = {
        "gjm": (lambda: generalized_jacobian(robot, Q, data=data), n),
        "numpy": (lambda: oracle.gjm_batch(Qo), n_oracle),
        "bare_crba": (bare_crba_batch, n),
        "bare_used": (bare_used_batch, n),
    }
    for fn, _ in variants.values():
        fn()  # warm-up
    rounds: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(repeat):
        for key, (fn, count) in variants.items():
            t0 = time.perf_counter()
            fn()
            rounds[key].append((time.perf_counter() - t0) / count * 1e6)
    batched = {
        k: {"median_us": statistics.median(v), "min_us": min(v), "repeat": repeat, "rounds_us": v}
        for k, v in rounds.items()
    }
    per_round = {
        "speedup_vs_numpy": [a / g for a, g in zip(rounds["numpy"], rounds["gjm"], strict=True)],
        "ratio_vs_bare_crba": [g / b for g, b in zip(rounds["gjm"], rounds["bare_crba"], strict=True)],
        "ratio_vs_bare_used": [g / b for g, b in zip(rounds["gjm"], rounds["bare_used"], strict=True)],
    }

    def ratios(t: dict[str, dict[str, float]]) -> dict[str, float]:
        g = t["gjm"]["median_us"]
        return {
            "speedup_vs_numpy": t["numpy"]["median_us"] / g,
            "ratio_vs_bare_crba": g / t["bare_crba"]["median_us"],
            "ratio_vs_bare_used": g / t["bare_used"]["median_us"],
            "speedup_vs_numpy_min": t["numpy"]["min_us"] / t["gjm"]["min_us"],
            "ratio_vs_bare_crba_min": t["gjm"]["min_us"] / t["bare_crba"]["min_us"],
            "ratio_vs_bare_used_min": t["gjm"]["min_us"] / t["bare_used"]["min_us"],
        }

    return {
        "model": name,
        "n_arm": robot.n_arm,
        "N": n,
        "N_numpy": n_oracle,
        "max_abs_diff_vs_numpy": err,
        "single": single,
        "batched": batched,
        "ratios_single": ratios(single),
        "ratios_batched": ratios(batched),
        "ratios_batched_per_round_median": {k: statistics.median(v) for k, v in per_round.items()},
    }


def _accelerator() -> str | None:
    """The numba version if the compiled kernels ran, else None."""
    from smm_dynamics.jacobians._accel import kernels

    if kernels() is None:
        return None
    import numba

    return numba.__version__


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="N = 500 and 3 repeats")
    p.add_argument("--n", type=int, default=None, help="batch size (default 10000)")
    p.add_argument("--repeat", type=int, default=None)
    p.add_argument("--models", nargs="*", default=list(MODELS))
    p.add_argument("--out", default="benchmarks/results_gjm.json")
    args = p.parse_args()
    n = args.n or (500 if args.quick else 10_000)
    repeat = args.repeat or (3 if args.quick else 7)
    results = [bench_model(m, n=n, repeat=repeat) for m in args.models]
    accel = _accelerator()
    write_json(args.out, {"benchmark": "gjm", "machine": machine_info(), "numba": accel, "results": results})
    print(f"post-Pinocchio algebra: {'numba ' + accel if accel else 'NumPy'}")
    for r in results:
        b, s, t = r["ratios_batched"], r["ratios_single"], r["batched"]
        print(
            f"{r['model']:>20}: batched {t['gjm']['median_us']:.2f} us/GJM (numpy {t['numpy']['median_us']:.1f}, "
            f"bare crba+J {t['bare_crba']['median_us']:.2f}, bare used {t['bare_used']['median_us']:.2f}) "
            f"-> x{b['speedup_vs_numpy']:.0f} vs numpy, {b['ratio_vs_bare_crba']:.2f} / "
            f"{b['ratio_vs_bare_used']:.2f} of bare; single {r['single']['gjm']['median_us']:.1f} us "
            f"(x{s['speedup_vs_numpy']:.1f} vs numpy, {s['ratio_vs_bare_crba']:.1f} of bare crba+J)"
        )
    print(json.dumps({"out": args.out}))


if __name__ == "__main__":
    main()
