"""Argument checks and the batch loop shared by the state functions (private)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = ["as_shaped", "as_vector", "check_q", "finite_result", "is_batch", "stack"]

#: Tolerance on the norm of the base attitude quaternion (or cos/sin pair).
UNIT_TOL = 1e-6


def _all_finite(vals: list[float]) -> bool:
    """True if every value is finite: one cheap sum, exact check only if the sum is not finite."""
    total = sum(vals)  # NaN or inf iff an element is, or on overflow past 1e308
    return total - total == 0.0 or all(map(math.isfinite, vals))


_F64 = np.dtype(np.float64)


def check_q(robot: Any, q: Any, name: str = "q") -> np.ndarray:
    """Return ``q`` as a float array (nq,) after checking shape, finiteness and the unit attitude.

    The attitude part (quaternion ``q[3:7]``, or ``cos/sin`` pair ``q[2:4]`` of a
    planar root) must have unit norm to ``1e-6``; it is never renormalised silently.
    """
    if type(q) is not np.ndarray or q.dtype is not _F64:
        q = _real_array(q, name)
    if q.shape != (robot._nq,):
        raise ShapeError(name, f"({robot._nq},) for model {robot.name!r}", q.shape)
    vals = q.tolist()
    if not _all_finite(vals):
        raise InvalidParameter(name, vals, "must be finite")
    if robot.planar:
        c, s_ = vals[2], vals[3]
        n2 = c * c + s_ * s_
    else:
        x, y, z, w = vals[3:7]
        n2 = x * x + y * y + z * z + w * w
    if abs(n2 - 1.0) > 2 * UNIT_TOL:
        what = "cos/sin pair q[2:4]" if robot.planar else "quaternion q[3:7]"
        raise InvalidParameter(name, vals, f"base attitude {what} has norm {math.sqrt(n2):.9g}, not 1")
    return q


def _real_array(x: Any, name: str) -> np.ndarray:
    try:
        a = np.asarray(x)
    except (TypeError, ValueError) as exc:
        raise InvalidParameter(name, x, f"not a numeric array ({exc})") from None
    if a.dtype.kind not in "biuf":
        raise InvalidParameter(name, x, f"must be real numbers, got dtype {a.dtype}")
    return a.astype(float)


def as_vector(x: Any, n: int, name: str) -> np.ndarray:
    """Return ``x`` as a finite float array of shape (n,)."""
    if type(x) is not np.ndarray or x.dtype != np.float64:
        x = _real_array(x, name)
    if x.shape != (n,):
        raise ShapeError(name, f"({n},)", x.shape)
    if not _all_finite(x.tolist()):
        raise InvalidParameter(name, x.tolist(), "must be finite")
    return x


def as_shaped(x: Any, n: int, name: str) -> np.ndarray:
    """Return ``x`` as a float array of shape (n,), *without* the finiteness check.

    For arguments whose non-finite values always propagate to the result (linear
    terms such as ``v``, ``tau``): callers check the result with :func:`finite_result`,
    which names the offending argument; this halves the per-call overhead.
    """
    if type(x) is not np.ndarray or x.dtype is not _F64:
        x = _real_array(x, name)
    if x.shape != (n,):
        raise ShapeError(name, f"({n},)", x.shape)
    return x


def finite_result(out: np.ndarray, **inputs: np.ndarray) -> np.ndarray:
    """Return ``out`` if finite; otherwise raise naming the first non-finite input."""
    if _all_finite(out.ravel().tolist()):
        return out
    for name, x in inputs.items():
        if x is not None and not np.isfinite(x).all():
            raise InvalidParameter(name, x.tolist(), "must be finite")
    raise InvalidParameter("result", out.tolist(), "is not finite although the inputs are (overflow?)")


def is_batch(robot: Any, q: Any) -> bool:
    """True if ``q`` is a stack of configurations (N, nq)."""
    if type(q) is np.ndarray:
        return q.ndim == 2
    return np.ndim(q) == 2


def stack(
    robot: Any,
    fn: Callable[..., Any],
    q: Any,
    others: Sequence[tuple[Any, int, str]] = (),
    **kwargs: Any,
) -> Any:
    """Apply ``fn(robot, q_i, *others_i, data=data, **kwargs)`` over a batch and stack the results.

    Args:
        robot: The SpaceManipulator.
        fn: Single-configuration function.
        q: Configurations, shape (N, nq).
        others: ``(array, width, name)`` per extra per-configuration argument of
            shape (N, width) (or None, passed through).
        **kwargs: Passed to ``fn``.

    Returns:
        Stacked results (arrays get a leading N axis; tuples are stacked element-wise).
    """
    Q = np.asarray(q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != robot.model.nq:
        raise ShapeError("q", f"(N, {robot.model.nq})", Q.shape)
    N = Q.shape[0]
    arrays = []
    for x, width, name in others:
        if x is None:
            arrays.append(None)
            continue
        X = np.asarray(x, dtype=float)
        if X.shape == (width,):
            X = np.broadcast_to(X, (N, width))
        if X.shape != (N, width):
            raise ShapeError(name, f"({N}, {width}) to go with q of shape {Q.shape}", X.shape)
        arrays.append(X)
    data = robot.create_data()
    out = [fn(robot, Q[i], *(None if X is None else X[i] for X in arrays), data=data, **kwargs) for i in range(N)]
    if N == 0:  # evaluate once at the neutral configuration for the result's type and shapes
        zeros = (None if X is None else np.zeros(width) for X, (_, width, _) in zip(arrays, others, strict=True))
        probe = fn(robot, robot.neutral(), *zeros, data=data, **kwargs)
        if isinstance(probe, tuple):
            return type(probe)(*(np.empty((0, *np.shape(p))) for p in probe))
        return np.empty((0, *np.shape(probe)))
    if isinstance(out[0], tuple):
        return type(out[0])(*(np.stack(parts) for parts in zip(*out, strict=True)))
    return np.stack(out)
