"""Integral metrics of a maneuver (Titus 1998, Section 5.2, Eqs. 228-230).

* time metric (Eq. 228): here the settling time, the first time after which the end-effector
  error stays below a tolerance;
* torque metric (Eq. 229): ``int ||tau|| dt`` [N m s];
* path metric (Eq. 230): ``int ||r_d(t) - r(t)|| dt`` [m s].

Integrals use the trapezoidal rule on the recorded samples.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = ["integral_norm", "path_metric", "settling_time", "torque_metric"]


def _series(t: npt.ArrayLike, y: npt.ArrayLike, name: str) -> tuple[np.ndarray, np.ndarray]:
    tt = np.asarray(t, dtype=float)
    yy = np.asarray(y, dtype=float)
    if tt.ndim != 1 or yy.shape[:1] != tt.shape:
        raise ShapeError(name, f"({tt.shape[0] if tt.ndim == 1 else 'T'}, ...)", yy.shape)
    if yy.ndim == 1:
        yy = yy[:, None]
    return tt, yy.reshape(tt.shape[0], -1)


def integral_norm(t: npt.ArrayLike, y: npt.ArrayLike) -> float:
    """``int ||y(t)|| dt`` (trapezoidal rule).

    Args:
        t: Sample times [s], (T,).
        y: Samples, (T,) or (T, m); the Euclidean norm is taken over the trailing axes.

    Returns:
        The integral, in the unit of ``y`` times seconds.
    """
    tt, yy = _series(t, y, "y")
    n = np.linalg.norm(yy, axis=1)
    return float(np.sum(0.5 * (n[1:] + n[:-1]) * np.diff(tt))) if tt.size > 1 else 0.0


def torque_metric(t: npt.ArrayLike, tau: npt.ArrayLike) -> float:
    """Eq. 229: ``int ||tau|| dt`` [N m s]; ``tau`` (T, m): the actuated efforts (joints and base torque)."""
    return integral_norm(t, tau)


def path_metric(t: npt.ArrayLike, r_desired: npt.ArrayLike, r: npt.ArrayLike) -> float:
    """Eq. 230: ``int ||r_d(t) - r(t)|| dt`` [m s]; both (T, m), world axes [m]."""
    _, rd = _series(t, r_desired, "r_desired")
    _, rr = _series(t, r, "r")
    if rd.shape != rr.shape:
        raise ShapeError("r", str(rd.shape), rr.shape)
    return integral_norm(t, rd - rr)


def settling_time(t: npt.ArrayLike, error: npt.ArrayLike, tolerance: float) -> float:
    """First time after which ``||error||`` stays below ``tolerance`` [s]; ``inf`` if it never settles.

    Args:
        t: Sample times [s], (T,).
        error: Error samples, (T,) or (T, m) [m].
        tolerance: Threshold, > 0, in the unit of ``error``.
    """
    if not np.isfinite(tolerance) or tolerance <= 0:
        raise InvalidParameter("tolerance", tolerance, "must be finite and > 0")
    tt, ee = _series(t, error, "error")
    n = np.linalg.norm(ee, axis=1)
    above = np.flatnonzero(n >= tolerance)
    if above.size == 0:
        return float(tt[0])
    if above[-1] == tt.size - 1:
        return float("inf")
    return float(tt[above[-1] + 1])
