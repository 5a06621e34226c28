"""Argument checks of the Jacobian, task-priority, reduced-dynamics and singularity functions (private).

Configurations are checked by :func:`smm_dynamics._checks.check_stack`. The checks here are
vectorised over stacks; every failure is an :class:`~smm_dynamics.exceptions.SMMError` subclass
naming the argument and, for a stack, the row (``q[3]``) or, for joint limits, the joint.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from smm_dynamics._checks import _real_array, row_name
from smm_dynamics.exceptions import InvalidParameter, ShapeError

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["as_float", "check_rates", "joint_box"]


def as_float(x: npt.ArrayLike, name: str) -> np.ndarray:
    """``x`` as a float array; InvalidParameter naming ``name`` unless it holds real numbers (bool, int, float)."""
    if type(x) is np.ndarray and x.dtype == np.float64:
        return x
    return _real_array(x, name)


def check_rates(x: npt.ArrayLike, n: int, N: int, batch: bool, name: str) -> np.ndarray:
    """Validate per-configuration vectors: (n,) single, or (N, n) / (n,) broadcast for a batch.

    Args:
        x: The vectors (e.g. joint rates [rad/s or m/s]).
        n: Their length.
        N: Number of configurations they go with.
        batch: Whether the configurations were a stack.
        name: Argument name for error messages.

    Returns:
        Array of shape (N, n).

    Raises:
        ShapeError: Wrong length, or a stack whose size differs from ``N``.
        InvalidParameter: Non-finite values (names the row of a stack).
    """
    X = as_float(x, name)
    if batch and X.shape == (n,):
        X = np.broadcast_to(X, (N, n))
    elif not batch and X.shape == (n,):
        X = X[None, :]
    if X.shape != (N, n):
        want = f"({N}, {n}) or ({n},)" if batch else f"({n},)"
        raise ShapeError(name, want, np.shape(x))
    if not np.isfinite(X).all():
        bad = int(np.argwhere(~np.isfinite(X).all(axis=1))[0, 0])
        raise InvalidParameter(row_name(name, bad, batch and np.ndim(x) == 2), X[bad].tolist(), "must be finite")
    return X


def joint_box(robot: SpaceManipulator, joint_limits: tuple[Any, Any] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Finite box of the arm joint space to sample.

    Args:
        robot: The SpaceManipulator.
        joint_limits: ``(lower, upper)``, each (n_arm,) [rad or m]; default the
            model's limits. Revolute ranges are intersected with ``[-pi, pi]``
            (one period; infinite limits become ``[-pi, pi]``).

    Returns:
        ``(lo, hi)``, each (n_arm,), finite with ``lo < hi``.

    Raises:
        ShapeError: ``joint_limits`` is not a pair of arrays of shape (n_arm,).
        InvalidParameter: Non-numeric or NaN limits, infinite limits of a prismatic
            joint, or ``lo >= hi``; the message names the joint.
    """
    n = robot.n_arm
    lo, hi = robot.joint_limits if joint_limits is None else _limit_pair(joint_limits, n)
    lo = np.array(lo, dtype=float)
    hi = np.array(hi, dtype=float)
    if joint_limits is not None and (np.isnan(lo).any() or np.isnan(hi).any()):
        i = int(np.argmax(np.isnan(lo) | np.isnan(hi)))
        name = robot.arm_joint_names[i]
        raise InvalidParameter("joint_limits", (lo.tolist(), hi.tolist()), f"NaN limit of joint {i} ({name!r})")
    for i, j in enumerate(robot.arm_joints):
        if j.type == "revolute":
            lo[i] = max(lo[i], -np.pi) if np.isfinite(lo[i]) else -np.pi
            hi[i] = min(hi[i], np.pi) if np.isfinite(hi[i]) else np.pi
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        i = int(np.argmax(~(np.isfinite(lo) & np.isfinite(hi))))
        name = robot.arm_joint_names[i]
        raise InvalidParameter(
            "joint_limits", (lo.tolist(), hi.tolist()), f"prismatic joint {i} ({name!r}) needs finite limits"
        )
    if (hi <= lo).any():
        i = int(np.argmax(hi <= lo))
        name = robot.arm_joint_names[i]
        raise InvalidParameter(
            "joint_limits", (lo.tolist(), hi.tolist()), f"need lower < upper (joint {i}, {name!r}, within [-pi, pi])"
        )
    return lo, hi


def _limit_pair(joint_limits: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` as two float arrays of shape (n,), or ShapeError / InvalidParameter."""
    want = f"a pair (lower, upper) of arrays of shape ({n},)"
    try:
        parts = list(joint_limits)
    except TypeError:
        raise ShapeError("joint_limits", want, np.shape(joint_limits)) from None
    if len(parts) != 2:
        raise ShapeError("joint_limits", want, np.shape(joint_limits) if np.ndim(joint_limits) else (len(parts),))
    lo, hi = (as_float(p, "joint_limits") for p in parts)
    if lo.shape != (n,) or hi.shape != (n,):
        raise ShapeError("joint_limits", want, (lo.shape, hi.shape))
    return lo, hi
