"""Adaptive reference runs of an engine plant: scipy ``solve_ivp`` on the same right-hand side.

For checking the fixed-step driver (:func:`smm_dynamics.sim.engine.run`) and for reference runs.
The input is held over each control period exactly as in the engine; each period (or each
``chart_period`` without a controller) is one ``solve_ivp`` call in local coordinates of the
configuration manifold around its initial point: ``q(t) = integrate(q_k, w(t))``,
``w_dot = dIntegrate_dv(q_k, w)^-1 v``, with ``(w, v, x)`` in a vector space; at the end
``q_{k+1} = integrate(q_k, w)`` and the plant's post-step hook applies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from smm_dynamics._checks import positive
from smm_dynamics.exceptions import InvalidParameter, SMMError
from smm_dynamics.sim.engine import Controller, Plant, Trajectory, _initial

__all__ = ["Tolerance", "reference_run"]


def _interval(
    plant: Plant, span: tuple[float, float], state: tuple[np.ndarray, np.ndarray, np.ndarray], u: Any, tol: Tolerance
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q, v, x)`` at ``t1`` from ``state = (q, v, x)`` at ``t0``, ``span = (t0, t1)`` [s], ``u`` held (one chart)."""
    (t0, t1), (q, v, x) = span, state
    model = plant.model
    nv = 0 if model is None else model.nv
    nx = plant.nx

    def f(t: float, y: np.ndarray) -> np.ndarray:
        w, vs, xs = y[:nv], y[nv : 2 * nv], y[2 * nv :]
        if model is None:
            return plant.rhs(t, q, v, xs, u)[1]
        a, xd = plant.rhs(t, pin.integrate(model, q, w), vs, xs, u)
        wd = np.linalg.solve(pin.dIntegrate(model, q, w, pin.ArgumentPosition.ARG1), vs)
        return np.concatenate([wd, a, xd])

    y0 = np.concatenate([np.zeros(nv), v, x])
    sol = solve_ivp(f, span, y0, method="DOP853", rtol=tol.rtol, atol=tol.atol)
    if not sol.success:
        raise SMMError(f"reference integration failed on [{t0:.6g}, {t1:.6g}] s: {sol.message}")
    y = sol.y[:, -1]
    q1 = q if model is None else pin.integrate(model, q, y[:nv])
    return plant.post_step(q1, y[nv : 2 * nv], y[2 * nv : 2 * nv + nx])


@dataclass(frozen=True)
class Tolerance:
    """Accuracy of :func:`reference_run`.

    Attributes:
        rtol: Relative tolerance of ``solve_ivp``, > 0.
        atol: Absolute tolerance of ``solve_ivp``, > 0 (in the units of each state).
        chart_period: Length of one chart (one ``solve_ivp`` call) without a controller [s], > 0.

    Raises:
        InvalidParameter: a value that is not finite and > 0.
    """

    rtol: float = 1e-11
    atol: float = 1e-12
    chart_period: float = 0.1

    def __post_init__(self) -> None:
        """Check the three values once."""
        for name in ("rtol", "atol", "chart_period"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))


_TOL = Tolerance()


def reference_run(
    plant: Plant,
    q0: Any = None,
    v0: Any = None,
    x0: Any = None,
    *,
    duration: float,
    controller: Controller | None = None,
    control_period: float | None = None,
    u0: Any = None,
    tolerance: Tolerance = _TOL,
) -> Trajectory:
    """Integrate ``plant`` adaptively (DOP853) with the controller sampled as in the engine.

    Args:
        plant: The plant.
        q0: Initial configuration (nq,) (``None`` for a plant without model).
        v0: Initial velocity (nv,).
        x0: Initial vector-space states (nx,).
        duration: Simulated time [s], a multiple of ``control_period`` (or of ``tolerance.chart_period``).
        controller: ``controller(t, q, v, x) -> u`` at every control instant; ``None`` holds ``u0``.
        control_period: Controller period [s] (required with a controller).
        u0: Input without controller.
        tolerance: :class:`Tolerance` (``rtol``, ``atol``, ``chart_period``).

    Returns:
        A :class:`~smm_dynamics.sim.engine.Trajectory` sampled at the control instants (or every
        ``chart_period``).

    Raises:
        InvalidParameter: non-positive periods, a duration that is not a multiple of the period, or
            ``tolerance`` not a :class:`Tolerance`.
        SMMError: ``solve_ivp`` failed.
    """
    if not isinstance(tolerance, Tolerance):
        raise InvalidParameter("tolerance", type(tolerance).__name__, "must be a Tolerance")
    chart_period = tolerance.chart_period
    T = positive("duration", duration)
    period = positive("control_period" if controller is not None else "chart_period",
                      control_period if controller is not None else chart_period)  # fmt: skip
    n = round(T / period)
    if n < 1 or abs(T / period - n) > 1e-9 * max(1.0, T / period):
        raise InvalidParameter("duration", duration, f"must be a positive multiple of the period {period} s")
    q, v, x = _initial(plant, q0, v0, x0)
    ts, qs, vs, xs = [0.0], [q], [v], [x]
    for k in range(n):
        u = u0 if controller is None else controller(k * period, q, v, x)
        q, v, x = _interval(plant, (k * period, (k + 1) * period), (q, v, x), u, tolerance)
        ts.append((k + 1) * period)
        qs.append(q)
        vs.append(v)
        xs.append(x)
    m = len(ts)
    return Trajectory(
        np.array(ts), np.array(qs).reshape(m, -1), np.array(vs).reshape(m, -1), np.array(xs).reshape(m, -1)
    )
