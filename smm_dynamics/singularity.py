"""Singularity measures on any Jacobian, and dynamic singularities of free-floating SMMs.

Seed 002 Section 4.1: a *dynamic singularity* is a configuration where the
Generalized Jacobian Matrix loses rank; unlike kinematic singularities it
depends on the mass properties. The measure used throughout is the smallest
singular value of the (m, n) Jacobian, i.e. ``sqrt(lambda_min(J J^T))`` for a
wide (redundant) Jacobian: it vanishes exactly when the task velocity space is
not spanned.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.jacobians._core import (
    attitude_controlled_jacobian,
    generalized_jacobian,
)

__all__ = ["MODES", "dynamic_singularity_measure", "jacobian_for_mode", "measures"]

#: Base-control modes for the dynamic-singularity measure.
MODES = ("free-floating", "attitude-controlled")


def measures(J: Any, normaliser: Any = None) -> dict[str, Any]:
    """Singularity measures of a Jacobian (or a stack of Jacobians).

    Args:
        J: Jacobian, shape (m, n) or (N, m, n); any units.
        normaliser: Optional scale of Eq. 280 (seed 002): the product of the
            singular values is divided by it, e.g. the value of that product at a
            reference configuration, or its maximum over the workspace. A float,
            or shape (N,) for a stack.

    Returns:
        dict with, each a float or shape (N,):

        * ``sigma_min``: smallest of the ``min(m, n)`` singular values (for a wide
          Jacobian: ``sqrt(lambda_min(J J^T))``, zero exactly at rank loss of the
          task space);
        * ``manipulability``: ``sqrt(det(J J^T))`` = product of the singular values
          for ``m <= n`` (Yoshikawa); for a tall Jacobian ``sqrt(det(J^T J))``;
        * ``condition``: ``sigma_max / sigma_min`` (``inf`` at a singularity);
        * ``singular_values``: all singular values, descending, shape (min(m, n),)
          or (N, min(m, n));
        * ``normalised_product`` (only with ``normaliser``): product of the
          singular values divided by ``normaliser`` (Eq. 280).

    Raises:
        ShapeError: ``J`` is not 2-D or 3-D.
        InvalidParameter: Non-finite entries, or a non-positive normaliser.
    """
    A = np.asarray(J, dtype=float)
    if A.ndim not in (2, 3) or min(A.shape[-2:]) == 0:
        raise ShapeError("J", "(m, n) or (N, m, n) with m, n >= 1", A.shape)
    if not np.isfinite(A).all():
        raise InvalidParameter("J", "non-finite entries", "must be finite")
    s = np.linalg.svd(A, compute_uv=False)
    smin = s[..., -1]
    prod = np.prod(s, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(smin > 0, s[..., 0] / np.where(smin > 0, smin, 1.0), np.inf)
    out: dict[str, Any] = {
        "sigma_min": _scalar(smin),
        "manipulability": _scalar(prod),
        "condition": _scalar(cond),
        "singular_values": s,
    }
    if normaliser is not None:
        nrm = np.asarray(normaliser, dtype=float)
        if not np.isfinite(nrm).all() or (nrm <= 0).any():
            raise InvalidParameter("normaliser", nrm.tolist(), "must be finite and > 0")
        out["normalised_product"] = _scalar(prod / nrm)
    return out


def _scalar(x: np.ndarray) -> Any:
    return float(x) if np.ndim(x) == 0 else x


def jacobian_for_mode(
    robot: Any, q: Any, *, mode: str = "free-floating", task: str = "position", data: pin.Data | None = None
) -> np.ndarray:
    """The arm Jacobian whose rank loss is a dynamic singularity in ``mode``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), shape (nq,) or (N, nq).
        mode: ``"free-floating"``: the GJM (seed 002 Eq. 122).
            ``"attitude-controlled"``: the arm columns of the attitude-controlled
            Jacobian, i.e. the map from joint rates to end-effector velocity with
            the base attitude held (``omega_B = 0``) and the linear momentum zero
            (seed 002 Eqs. 168-169, 182).
        task: ``"position"`` or ``"pose"``.
        data: Optional work buffer.

    Returns:
        Shape (m, n_arm) or (N, m, n_arm).
    """
    if mode == "free-floating":
        return generalized_jacobian(robot, q, task=task, data=data)
    if mode == "attitude-controlled":
        k = 1 if robot.planar else 3
        return attitude_controlled_jacobian(robot, q, task=task, data=data)[..., k:]
    raise InvalidParameter("mode", mode, f"expected one of {MODES}")


def dynamic_singularity_measure(
    robot: Any, q: Any, *, mode: str = "free-floating", task: str = "position", data: pin.Data | None = None
) -> float | np.ndarray:
    """Smallest singular value of the GJM (or of the attitude-controlled arm Jacobian).

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), shape (nq,) or (N, nq).
        mode: ``"free-floating"`` (default) or ``"attitude-controlled"``, see
            :func:`jacobian_for_mode`.
        task: ``"position"`` or ``"pose"``.
        data: Optional work buffer.

    Returns:
        ``sigma_min`` [m/s per rad/s for revolute arms], a float or shape (N,);
        zero exactly at a dynamic singularity.
    """
    J = jacobian_for_mode(robot, q, mode=mode, task=task, data=data)
    s = np.linalg.svd(J, compute_uv=False)[..., -1]
    return float(s) if s.ndim == 0 else s
