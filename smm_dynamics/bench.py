"""Benchmark harness: timing helpers and the dynamics benchmark behind ``smm bench``.

Timings use ``time.perf_counter`` with a warm-up, and report the median and
the minimum over repeats, in microseconds per call. Every benchmark reports a
ratio against a baseline timed in the same process (never asserted in tests).
"""

from __future__ import annotations

import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["bench_dynamics", "machine_info", "time_call"]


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

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "machine": platform.machine(),
        "processor": platform.processor(),
    }


def bench_dynamics(model: str = "ur5_on_satellite", *, repeat: int = 7, seed: int = 0) -> dict[str, Any]:
    """µs per call of ``mass_matrix``, ``forward_dynamics``, ``momentum`` vs the bare Pinocchio calls.

    Each toolkit call is timed with a reused work buffer (``data=``) and with
    the default fresh buffer; the ratio is toolkit (with buffer) over bare
    Pinocchio (``pin.crba`` / ``pin.aba`` / ``pin.computeCentroidalMomentum``
    on the same data, result copied).

    Args:
        model: Bundled model name.
        repeat: Timed repeats per measurement.
        seed: Seed of the random state.

    Returns:
        A JSON-ready dict.
    """
    import pinocchio as pin

    import smm_dynamics as smm

    robot = smm.load(model)
    rng = np.random.default_rng(seed)
    quat = rng.normal(size=4)
    q = robot.configuration(
        rng.normal(size=2 if robot.planar else 3),
        quat / np.linalg.norm(quat) if not robot.planar else 0.3,
        rng.uniform(-1, 1, robot.n_arm),
    )
    v = rng.normal(size=robot.nv)
    tau = rng.normal(size=robot.nv)
    m, d = robot.model, robot.create_data()
    cases = {
        "mass_matrix": (
            lambda: smm.mass_matrix(robot, q, data=d),
            lambda: smm.mass_matrix(robot, q),
            lambda: pin.crba(m, d, q).copy(),
        ),
        "forward_dynamics": (
            lambda: smm.forward_dynamics(robot, q, v, tau, data=d),
            lambda: smm.forward_dynamics(robot, q, v, tau),
            lambda: pin.aba(m, d, q, v, tau).copy(),
        ),
        "momentum": (
            lambda: smm.momentum(robot, q, v, data=d),
            lambda: smm.momentum(robot, q, v),
            lambda: pin.computeCentroidalMomentum(m, d, q, v).vector.copy(),
        ),
    }
    out: dict[str, Any] = {"model": model, "machine": machine_info(), "results": {}}
    for name, (with_data, fresh, bare) in cases.items():
        tw = time_call(with_data, repeat=repeat)
        tf = time_call(fresh, repeat=repeat)
        tb = time_call(bare, repeat=repeat)
        out["results"][name] = {
            "toolkit_with_data": tw,
            "toolkit_fresh_data": tf,
            "bare_pinocchio": tb,
            "overhead_ratio": tw["median_us"] / tb["median_us"],
            "overhead_ratio_fresh_data": tf["median_us"] / tb["median_us"],
            "goal_ratio": 1.5,
        }
    return out
