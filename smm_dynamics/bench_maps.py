"""The workspace-map benchmark behind ``smm bench --maps``: the map goals as ratios measured in one run.

Two cases, each against baselines timed in the same process:

* ``titus_rr`` on its 720 x 720 grid (``quick``: 240 x 240): the chunked evaluation of
  ``sigma_min`` and the radius on 1 worker (configurations per second, against the goal of
  600,000) and on 2 workers of the persistent pool (started before timing, as in a long-running
  process; ratio against 1 worker, goal 1.7 on an idle machine), interleaved rounds with the
  machine's own ratio (the same NumPy work split over 1 and 2 pool workers, no data moved: what
  two processes can give at that moment, below 2 when the host shares its cores); and the
  bare Pinocchio loop of the two calls the evaluation makes per configuration
  (``computeCentroidalMap`` + ``getFrameJacobian``) on one block of 4096 configurations;
* ``ur5_on_satellite`` on 10^6 scrambled Sobol samples (``quick``: 2 x 10^4): the whole map on
  1 worker with the analytic derivatives of the refinement against the same map with the
  forward-difference stencils it used before (``refine.DERIVATIVES = "fd"``), and on 2 workers.
  The comparison with an earlier version of the package (the issue's "2x faster than today")
  needs that version's source tree: ``benchmarks/bench_workspace.py --baseline-ref REV``.

Wall clock (``time.perf_counter``): the 2-worker times include the other process. Medians over
rounds; the machine's load average is recorded before and after.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from smm_dynamics.bench import machine_info

__all__ = ["MAP_GOALS", "bench_maps", "format_maps_table"]

#: Goals of the performance issue for the maps.
MAP_GOALS = {
    "titus_rr_configurations_per_second_1_worker": 600_000,
    "ratio_2_workers_over_1": 1.7,
    "ur5_sobol_1e6_speedup_vs_an_earlier_tree": 2.0,  # benchmarks/bench_workspace.py --baseline-ref REV
}


def _medians(fns: dict[str, Callable[[], Any]], rounds: int, warmup: bool = True) -> dict[str, float]:
    """Median wall seconds of each function over interleaved rounds, after one untimed call each (``warmup``)."""
    for fn in fns.values() if warmup else ():
        fn()
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def _spin(n: int) -> None:
    """``n`` rounds of small-matrix NumPy work, the shape of the map's evaluation (4096 3 x 3 products)."""
    a = np.linspace(-1.0, 1.0, 4096 * 9).reshape(4096, 3, 3)
    for _ in range(n):
        b = a @ a
        np.sqrt(np.einsum("nij,nij->n", b, b))


def _machine_variants(seconds: float) -> dict[str, Callable[[], Any]]:
    """The machine's own 2-process ratio: ``seconds`` [s] of :func:`_spin` on one pool worker, then on two.

    No data moves and the two halves are equal, so the ratio of the two times is what two
    processes can give on this machine at this moment (below 2 when the host's cores are shared).
    """
    from smm_dynamics.workspace.parallel import _on_pool

    t0 = time.perf_counter()
    _spin(20)
    n = 2 * max(1, round(seconds / (time.perf_counter() - t0) * 20 / 2))
    return {
        "machine_1": lambda: list(_on_pool(_spin, [(n,)], 2)),
        "machine_2": lambda: list(_on_pool(_spin, [(n // 2,), (n // 2,)], 2)),
    }


def _evaluation(resolution: int, rounds: int) -> dict[str, Any]:
    """``titus_rr``: evaluation on 1 and 2 workers and the bare Pinocchio loop on one block."""
    import pinocchio as pin

    import smm_dynamics as smm
    from smm_dynamics.workspace.kinematics import configurations
    from smm_dynamics.workspace.parallel import evaluate_samples, start_pool
    from smm_dynamics.workspace.sampling import make_design, points, resolve_limits

    robot = smm.load("titus_rr")
    design = make_design(robot, *resolve_limits(robot, None), resolution)
    model, data, fid, lwa = robot.model, robot.create_data(), robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
    Q = configurations(robot, points(design, 0, min(4096, design.size)))

    def floor() -> None:
        for q in Q:
            pin.computeCentroidalMap(model, data, q)
            pin.getFrameJacobian(model, data, fid, lwa)

    start_pool(2)  # outside the timed part
    t0 = time.perf_counter()
    evaluate_samples(robot, design, "free-floating", workers=1)
    variants = {
        "1": lambda: evaluate_samples(robot, design, "free-floating", workers=1),
        "2": lambda: evaluate_samples(robot, design, "free-floating", workers=2),
        "floor": floor,
        **_machine_variants(time.perf_counter() - t0),  # in the same rounds: the same moments of the machine
    }
    t = _medians(variants, rounds)
    n = design.size
    return {
        "n_configurations": n,
        "configurations_per_second_1_worker": n / t["1"],
        "configurations_per_second_2_workers": n / t["2"],
        "pinocchio_floor_configurations_per_second": len(Q) / t["floor"],
        "ratio_2_workers_over_1": t["1"] / t["2"],
        "machine_ratio_2_processes_over_1": t["machine_1"] / t["machine_2"],
        "parallel_efficiency": (t["1"] / t["2"]) / (t["machine_1"] / t["machine_2"]),
        "ratio_floor_rate_over_1_worker_rate": (len(Q) / t["floor"]) / (n / t["1"]),
    }


def _sobol_map(samples: int, rounds: int) -> dict[str, Any]:
    """``ur5_on_satellite``: the whole Sobol map, analytic against finite-difference refinement, 1 and 2 workers."""
    import smm_dynamics as smm
    from smm_dynamics.workspace import refine, workspace_map
    from smm_dynamics.workspace.parallel import start_pool

    robot = smm.load("ur5_on_satellite")
    maps: dict[str, Any] = {}

    def run(key: str, workers: int, derivatives: str, n: int = samples) -> Callable[[], None]:
        def call() -> None:
            saved, refine.DERIVATIVES = refine.DERIVATIVES, derivatives
            try:
                maps[key] = workspace_map(robot, samples=n, workers=workers, progress=False)
            finally:
                refine.DERIVATIVES = saved

        return call

    start_pool(2)  # outside the timed part
    for key, w, how in (("analytic", 1, "analytic"), ("fd", 1, "fd"), ("2", 2, "analytic")):
        run(key, w, how, 32768)()  # first-use costs (imports, buffers, the workers' first maps): 4 chunks
    variants = {"analytic": run("analytic", 1, "analytic"), "fd": run("fd", 1, "fd"), "2": run("2", 2, "analytic")}
    t = _medians(variants, rounds, warmup=False)
    return {
        "n_samples": samples,
        "seconds_1_worker": t["analytic"],
        "seconds_1_worker_fd_refinement": t["fd"],
        "seconds_2_workers": t["2"],
        "ratio_fd_over_analytic": t["fd"] / t["analytic"],
        "ratio_2_workers_over_1": t["analytic"] / t["2"],
        "pdw_fraction": maps["analytic"].pdw_fraction,
        "same_map_on_2_workers": bool(np.array_equal(maps["analytic"].sigma_min, maps["2"].sigma_min, equal_nan=True)),
    }


def bench_maps(*, quick: bool = False, rounds: int = 5) -> dict[str, Any]:
    """Time the map goals (see the module docstring).

    Args:
        quick: Small cases (titus_rr 240 x 240, ur5 2 x 10^4 samples): a check that it runs, not a measurement.
        rounds: Interleaved rounds of the evaluation (the whole Sobol maps get ``max(1, rounds // 3)``).

    Returns:
        A JSON-ready dict: ``titus_rr`` and ``ur5_on_satellite`` (rates [configurations/s], times [s]
        and ratios), ``goals``, ``machine`` (versions, processor, load average before) and
        ``load_average_after``.
    """
    from smm_dynamics.bench import _bounded_int

    rounds = _bounded_int("rounds", rounds, 1, 1000)
    out: dict[str, Any] = {"machine": machine_info(), "quick": bool(quick), "goals": dict(MAP_GOALS)}
    out["titus_rr"] = _evaluation(240 if quick else 720, rounds)
    out["ur5_on_satellite"] = _sobol_map(20_000 if quick else 10**6, max(1, rounds // 3))
    out["load_average_after"] = machine_info()["load_average"]
    return out


def format_maps_table(res: dict[str, Any]) -> str:
    """The table of :func:`bench_maps` results, as printed by ``smm bench --maps``."""
    rr, ur, g = res["titus_rr"], res["ur5_on_satellite"], res["goals"]
    load = res["machine"].get("load_average")
    rate, floor = rr["configurations_per_second_1_worker"], rr["pinocchio_floor_configurations_per_second"]
    goal_rate, goal_2 = g["titus_rr_configurations_per_second_1_worker"], g["ratio_2_workers_over_1"]
    lines = [
        f"maps (wall clock, medians; load {', '.join(f'{x:.2f}' for x in load) if load else 'n/a'}"
        f"{', quick sizes: not a measurement' if res.get('quick') else ''})",
        f"  titus_rr {rr['n_configurations']:,} configurations, 1 worker: {rate / 1e3:.0f}k/s (goal "
        f"{goal_rate / 1e3:.0f}k/s); Pinocchio floor {floor / 1e3:.0f}k/s "
        f"({rr['ratio_floor_rate_over_1_worker_rate']:.2f}x)",
        f"  titus_rr 2 workers / 1: {rr['ratio_2_workers_over_1']:.2f}x (goal {goal_2:.1f}x on an idle machine); "
        f"this machine's own 2 processes / 1 in the same rounds: {rr['machine_ratio_2_processes_over_1']:.2f}x",
        f"  ur5_on_satellite {ur['n_samples']:,} Sobol samples, 1 worker: {ur['seconds_1_worker']:.2f} s; "
        f"forward-difference refinement {ur['seconds_1_worker_fd_refinement']:.2f} s "
        f"({ur['ratio_fd_over_analytic']:.2f}x)",
        f"  ur5_on_satellite 2 workers / 1: {ur['ratio_2_workers_over_1']:.2f}x"
        f"{'' if ur['same_map_on_2_workers'] else '  (maps differ!)'}",
    ]
    return "\n".join(lines)
