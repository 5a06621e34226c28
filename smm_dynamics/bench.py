"""Benchmark harness: timing helpers and the dynamics benchmark behind ``smm bench``.

Timings use ``time.perf_counter`` with a warm-up, and report the median and
the minimum over repeats, in microseconds per call. Every benchmark reports a
ratio against a baseline timed in the same process (never asserted in tests).

:func:`bench_dynamics` times, on one model, each toolkit call next to the bare
Pinocchio calls it makes (preallocated ``pin.Data``), in *interleaved rounds*:
every round times all variants of a case back to back, so a change of machine
load during the run affects them alike; the reported value is the median over
rounds. Single calls: bare, toolkit with ``data=``, toolkit without. Batches
(N configurations): the toolkit's stacked call against Pinocchio's parallel
kernel (``abaInParallel`` / ``rneaInParallel``, same threads) or, where
Pinocchio has none, the bare loop of its calls. Every record states which argument
checks ran (:func:`check_path`): ``"native"`` (the compiled fast test of
``smm_dynamics/_native_checks.c``) or ``"pure"`` (not built, or ``SMM_PURE=1``).
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics.exceptions import InvalidParameter

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["GOALS", "bench_dynamics", "check_path", "format_table", "machine_info", "time_call"]

#: Goal ratios of the performance issue (toolkit over the bare Pinocchio calls; batches over the kernel).
GOALS = {
    "mass_matrix": 2.0,
    "forward_dynamics": 1.4,
    "inverse_dynamics": 1.8,
    "momentum": 1.8,
    "generalized_jacobian": 2.5,
    "batch_forward_dynamics": 1.2,
    "batch_inverse_dynamics": 1.2,
    "batch_mass_matrix": 1.2,
    "batch_generalized_jacobian": 1.5,
}


def time_call(
    fn: Callable[[], Any], *, repeat: int = 7, number: int | None = None, warmup: int = 3
) -> dict[str, float]:
    """Time ``fn()``.

    Args:
        fn: Zero-argument callable.
        repeat: Number of timed repeats.
        number: Calls per repeat; default: enough for about 20 ms per repeat.
        warmup: Untimed calls first.

    Returns:
        ``{"median_us", "min_us", "number", "repeat"}``: µs per call.
    """
    for _ in range(warmup):
        fn()
    if number is None:
        t0 = time.perf_counter()
        fn()
        one = max(time.perf_counter() - t0, 1e-7)
        number = max(1, int(0.02 / one))
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number * 1e6)
    return {
        "median_us": statistics.median(samples),
        "min_us": min(samples),
        "number": number,
        "repeat": repeat,
    }


def machine_info() -> dict[str, Any]:
    """Python, numpy, Pinocchio versions and the processor, for benchmark records."""
    import pinocchio as pin

    try:
        load = list(os.getloadavg())
    except OSError:  # not available on this platform
        load = None
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "machine": platform.machine(),
        "processor": platform.processor() or _cpu_model(),
        "cpu_count": os.cpu_count(),
        "load_average": load,
    }


def check_path() -> str:
    """Which argument checks this process runs: ``"native"`` (compiled fast test) or ``"pure"`` (Python only)."""
    from smm_dynamics import _checks

    return "pure" if _checks.native is None else "native"


def _cpu_model() -> str:
    """The processor name from ``/proc/cpuinfo`` (Linux), or ``""``."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def _state(robot: SpaceManipulator, rng: np.random.Generator, n: int | None = None) -> tuple[np.ndarray, ...]:
    """Random configuration(s) (non-identity base pose, arm in [-1, 1]), velocity and effort."""
    if n is not None:
        parts = [_state(robot, rng) for _ in range(n)]
        return tuple(np.stack(p) for p in zip(*parts, strict=True))
    quat = rng.normal(size=4)
    q = robot.configuration(
        rng.normal(size=2 if robot.planar else 3),
        0.3 if robot.planar else quat / np.linalg.norm(quat),
        rng.uniform(-1, 1, robot.n_arm),
    )
    return q, rng.normal(size=robot.nv), rng.normal(size=robot.nv)


def _single_cases(robot: SpaceManipulator, rng: np.random.Generator) -> dict[str, dict[str, Callable[[], Any]]]:
    """``{case: {"bare", "with_data", "without_data": callable}}`` for one configuration."""
    import pinocchio as pin

    import smm_dynamics as smm

    q, v, tau = _state(robot, rng)
    m, d, fid, lwa = robot.model, robot.create_data(), robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED

    def bare_gjm() -> None:
        pin.computeCentroidalMap(m, d, q)
        pin.getFrameJacobian(m, d, fid, lwa)

    return {
        "mass_matrix": {
            "bare": lambda: pin.crba(m, d, q),
            "with_data": lambda: smm.mass_matrix(robot, q, data=d),
            "without_data": lambda: smm.mass_matrix(robot, q),
        },
        "forward_dynamics": {
            "bare": lambda: pin.aba(m, d, q, v, tau),
            "with_data": lambda: smm.forward_dynamics(robot, q, v, tau, data=d),
            "without_data": lambda: smm.forward_dynamics(robot, q, v, tau),
        },
        "inverse_dynamics": {
            "bare": lambda: pin.rnea(m, d, q, v, tau),
            "with_data": lambda: smm.inverse_dynamics(robot, q, v, tau, data=d),
            "without_data": lambda: smm.inverse_dynamics(robot, q, v, tau),
        },
        "momentum": {
            "bare": lambda: pin.computeCentroidalMomentum(m, d, q, v),
            "with_data": lambda: smm.momentum(robot, q, v, data=d),
            "without_data": lambda: smm.momentum(robot, q, v),
        },
        "generalized_jacobian": {
            "bare": bare_gjm,
            "with_data": lambda: smm.generalized_jacobian(robot, q, data=d),
            "without_data": lambda: smm.generalized_jacobian(robot, q),
        },
    }


def _batch_cases(
    robot: SpaceManipulator, rng: np.random.Generator, n: int, threads: int
) -> dict[str, dict[str, Callable[[], Any]]]:
    """``{case: {"floor", "toolkit": callable}}`` for a stack of ``n`` configurations."""
    import pinocchio as pin

    import smm_dynamics as smm

    Q, V, T = _state(robot, rng, n)
    m, d, fid, lwa = robot.model, robot.create_data(), robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
    pool = pin.ModelPool(m, threads)
    out = np.empty((n, robot.nv))
    QT, VT, TT = Q.T, V.T, T.T  # the kernels read (nq, N) / (nv, N) column-major views

    def crba_loop() -> None:
        for qi in Q:
            pin.crba(m, d, qi)

    def gjm_loop() -> None:
        for qi in Q:
            pin.computeCentroidalMap(m, d, qi)
            pin.getFrameJacobian(m, d, fid, lwa)

    return {
        "forward_dynamics": {
            "floor": lambda: pin.abaInParallel(threads, pool, QT, VT, TT, out.T),
            "toolkit": lambda: smm.forward_dynamics(robot, Q, V, T, threads=threads),
        },
        "inverse_dynamics": {
            "floor": lambda: pin.rneaInParallel(threads, pool, QT, VT, TT, out.T),
            "toolkit": lambda: smm.inverse_dynamics(robot, Q, V, T, threads=threads),
        },
        "mass_matrix": {"floor": crba_loop, "toolkit": lambda: smm.mass_matrix(robot, Q)},
        "generalized_jacobian": {"floor": gjm_loop, "toolkit": lambda: smm.generalized_jacobian(robot, Q)},
    }


def _rounds(
    variants: dict[str, Callable[[], Any]], rounds: int, number: int, clock: Callable[[], float] = time.perf_counter
) -> dict[str, dict[str, float]]:
    """Median and minimum µs per call of each variant over interleaved rounds of ``number`` calls."""
    for fn in variants.values():
        fn()  # warm-up (first-use buffers, pools)
    samples: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(rounds):
        for key, fn in variants.items():
            t0 = clock()
            for _ in range(number):
                fn()
            samples[key].append((clock() - t0) / number * 1e6)
    return {k: {"median_us": statistics.median(v), "min_us": min(v), "rounds": rounds} for k, v in samples.items()}


#: Bounds of :func:`bench_dynamics` arguments: a few minutes of timing and about 50 MB of states at most.
MAX_REPEAT = 1000
MAX_BATCH = 100_000


def _bounded_int(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
        raise InvalidParameter(name, value, f"must be an integer in [{low}, {high:,}]")
    return int(value)


def bench_dynamics(
    model: str = "ur5_on_satellite",
    *,
    repeat: int = 15,
    seed: int = 0,
    batch: int = 10_000,
    threads: tuple[int, ...] = (1, 2),
    cpu_time: bool = True,
) -> dict[str, Any]:
    """Single-call and batch timings of the state functions and the GJM against bare Pinocchio.

    Args:
        model: Bundled model name.
        repeat: Interleaved rounds (the median over rounds is reported).
        seed: Seed of the random states.
        batch: Configurations per batch call (0: skip the batches).
        threads: Thread counts of the batch kernels.
        cpu_time: Time single calls with the thread's CPU clock (``time.thread_time``)
            instead of the wall clock: on a loaded machine the time a process waits for a
            core is not the cost of the call. Batches on one thread likewise; batches on
            several threads use the wall clock.

    Returns:
        A JSON-ready dict: ``results`` (single calls; per case ``bare_pinocchio``,
        ``toolkit_with_data``, ``toolkit_fresh_data`` as ``{"median_us", "min_us"}``,
        ``overhead_ratio`` (with ``data=``), ``overhead_ratio_fresh_data``,
        ``added_us_fresh_data`` and ``goal_ratio``), ``checks`` (:func:`check_path`), ``batch`` (per case and thread
        count: µs per configuration of ``floor`` and ``toolkit``, ``ratio``,
        ``goal_ratio``), and ``machine`` (versions, processor, load average).

    Raises:
        InvalidParameter: ``repeat`` not in [1, :data:`MAX_REPEAT`], ``batch`` not in
            [0, :data:`MAX_BATCH`], or bad ``threads``.
    """
    import smm_dynamics as smm
    from smm_dynamics.dynamics import check_threads

    repeat = _bounded_int("repeat", repeat, 1, MAX_REPEAT)
    batch = _bounded_int("batch", batch, 0, MAX_BATCH)
    threads = tuple(check_threads(t) for t in threads)
    robot = smm.load(model)
    rng = np.random.default_rng(seed)
    out: dict[str, Any] = {
        "model": model,
        "machine": machine_info(),
        "clock": "thread CPU time" if cpu_time else "wall",
        "checks": check_path(),
        "results": {},
        "batch": {},
    }
    clock = time.thread_time if cpu_time else time.perf_counter
    for name, variants in _single_cases(robot, rng).items():
        t = _rounds(variants, repeat, 2000, clock)
        tb, tw, tf = t["bare"], t["with_data"], t["without_data"]
        out["results"][name] = {
            "bare_pinocchio": tb,
            "toolkit_with_data": tw,
            "toolkit_fresh_data": tf,
            "overhead_ratio": tw["median_us"] / tb["median_us"],
            "overhead_ratio_fresh_data": tf["median_us"] / tb["median_us"],
            "added_us_fresh_data": tf["median_us"] - tb["median_us"],
            "goal_ratio": GOALS[name],
        }
    for k in threads if batch else ():
        for name, variants in _batch_cases(robot, rng, batch, k).items():
            if k > 1 and name in ("mass_matrix", "generalized_jacobian"):
                continue  # no parallel Pinocchio kernel: single-threaded loops only
            # one thread: both variants run in this thread, so its CPU clock applies; more: wall clock
            t = _rounds(variants, max(3, repeat // 3), 1, clock if k == 1 else time.perf_counter)
            per = {key: {s: x / batch for s, x in v.items() if s != "rounds"} for key, v in t.items()}
            out["batch"][f"{name}@{k}"] = {
                "case": name,
                "threads": k,
                "n": batch,
                "floor_us_per_config": per["floor"],
                "toolkit_us_per_config": per["toolkit"],
                "ratio": per["toolkit"]["median_us"] / per["floor"]["median_us"],
                "goal_ratio": GOALS[f"batch_{name}"],
            }
    return out


def format_table(res: dict[str, Any]) -> str:
    """The ratio table of :func:`bench_dynamics` results, as printed by ``smm bench``."""
    m = res["machine"]
    load = m.get("load_average")
    lines = [
        f"{res['model']}: µs per call (median of interleaved rounds, {res.get('clock', 'wall')} clock, "
        f"{res.get('checks', 'pure')} checks); {m.get('processor', '')}, "
        f"{m.get('cpu_count')} CPUs, load {', '.join(f'{x:.2f}' for x in load) if load else 'n/a'}",
        f"  {'call':<22s} {'bare pin':>9s} {'data=':>9s} {'no data':>9s} {'ratio':>7s} {'no data':>8s} "
        f"{'added':>7s} {'goal':>6s}",
    ]
    for name, r in res["results"].items():
        lines.append(
            f"  {name:<22s} {r['bare_pinocchio']['median_us']:9.2f} {r['toolkit_with_data']['median_us']:9.2f} "
            f"{r['toolkit_fresh_data']['median_us']:9.2f} {r['overhead_ratio']:6.2f}x "
            f"{r['overhead_ratio_fresh_data']:7.2f}x {r['added_us_fresh_data']:7.2f} {r['goal_ratio']:5.1f}x"
        )
    if res.get("batch"):
        lines.append(
            f"  {'batch (µs per config)':<22s} {'threads':>7s} {'N':>7s} {'floor':>9s} {'toolkit':>9s} {'ratio':>7s}"
        )
        for r in res["batch"].values():
            lines.append(
                f"  {r['case']:<22s} {r['threads']:>7d} {r['n']:>7d} {r['floor_us_per_config']['median_us']:9.3f} "
                f"{r['toolkit_us_per_config']['median_us']:9.3f} {r['ratio']:6.2f}x  goal {r['goal_ratio']:.1f}x"
            )
    return "\n".join(lines)
