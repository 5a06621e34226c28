"""Axes of the standard SGCMG arrays and the value checks shared by the cluster classes.

All vectors are in base axes. The three geometries return ``(G, H0, params)``: unit gimbal axes and
unit zero-angle spin axes as columns, each of shape ``(3, n)``, and the parameters that describe
the geometry (what :meth:`Cluster.to_spec` writes back to a sidecar).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from smm_dynamics._checks import numbers
from smm_dynamics.exceptions import InvalidCluster, InvalidParameter

__all__ = [
    "CLUSTER_TYPES",
    "GEOMETRY_KEYS",
    "UNIT_TOL",
    "as_float_array",
    "orthogonal_triad_geometry",
    "parallel_geometry",
    "pyramid_geometry",
    "unit_orthogonal_to",
]

#: Tolerance on unit norms and orthogonality of axes.
UNIT_TOL = 1e-6

#: The geometry kinds and the sidecar keys that describe each (besides ``type``, ``h``, ...).
GEOMETRY_KEYS: dict[str, frozenset[str]] = {
    "pyramid": frozenset({"n", "skew"}),
    "orthogonal_triad": frozenset(),
    "parallel": frozenset({"n", "axis"}),
    "custom": frozenset({"gimbal_axes", "spin_axes0"}),
}

#: Values accepted by the ``type`` key of the ``[cmg]`` sidecar table (and :attr:`Cluster.kind`).
CLUSTER_TYPES = tuple(GEOMETRY_KEYS)


def unit_orthogonal_to(axis: np.ndarray) -> np.ndarray:
    """A deterministic unit vector orthogonal to the unit vector ``axis``.

    The base x axis projected onto the plane normal to ``axis``; the base y axis instead when
    ``axis`` is (nearly) along x.
    """
    for ref in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        v = ref - axis * float(axis @ ref)
        nv = float(np.linalg.norm(v))
        if nv > 1e-3:
            return v / nv
    raise AssertionError("unreachable: x and y cannot both be parallel to a unit vector")


def as_float_array(value: Any, key: str) -> np.ndarray:
    """``value`` as a float array (any shape) with finite entries, for cluster declarations.

    The reading is :func:`smm_dynamics._checks.numbers` (strings and booleans are not numbers); a
    declaration's error is an :class:`InvalidCluster` naming the key.

    Raises:
        InvalidCluster: not numeric, or a NaN or infinite entry; the message names ``key``.
    """
    try:
        arr = numbers(key, value)
    except InvalidParameter as exc:
        raise InvalidCluster(f"key {key!r}: not numeric ({exc.reason}: {exc.value})") from None
    if not np.all(np.isfinite(arr)):
        raise InvalidCluster(f"key {key!r}: non-finite value {value!r}")
    return arr


def pyramid_geometry(n: int, skew: float) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Gimbal and zero-angle spin axes of the Valk et al. 2018 pyramid (Eqs. 54-55), ``(3, n)`` each.

    Args:
        n: Number of gimbals, integer ``>= 3``.
        skew: Skew angle between each gimbal axis and base z [rad], in ``(0, pi/2]``.

    Returns:
        ``(G, H0, params)`` with ``params = {"n": n, "skew": skew}``.

    Raises:
        InvalidCluster: ``n`` or ``skew`` out of range (the message names the key).
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 3:
        raise InvalidCluster(f"key 'n': a pyramid needs an integer n >= 3, got {n!r}")
    skew = float(as_float_array(skew, "skew"))
    if not 0.0 < skew <= math.pi / 2:
        raise InvalidCluster(f"key 'skew': must be in (0, pi/2] rad, got {skew!r}")
    n = int(n)
    a = 2.0 * np.pi * np.arange(n) / n
    ca, sa = np.cos(a), np.sin(a)
    # Exact zeros/ones at multiples of pi/2 so that n = 4 reproduces Eqs. 54-55 bit for bit.
    ca[np.abs(ca) < 1e-15] = 0.0
    sa[np.abs(sa) < 1e-15] = 0.0
    sb, cb = math.sin(skew), math.cos(skew)
    G = np.vstack([sb * ca, sb * sa, np.full(n, cb)])
    H0 = np.vstack([-sa, ca, np.zeros(n)])
    return G, H0, {"n": n, "skew": skew}


def orthogonal_triad_geometry() -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Gimbal axes ``(z, x, y)`` and zero-angle spin axes ``(x, y, z)`` of Titus 1998, Eq. 271."""
    G = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    return G, np.eye(3), {}


def parallel_geometry(n: int, axis: Any) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """``n`` gimbals on a common axis, every zero-angle spin axis along ``e1`` (see :meth:`Cluster.parallel`).

    Args:
        n: Number of gimbals, integer ``>= 1``.
        axis: Common gimbal axis, base axes, shape ``(3,)``; a non-unit vector is normalised with
            a warning.

    Returns:
        ``(G, H0, params)`` with ``params = {"n": n, "axis": unit axis}``.

    Raises:
        InvalidCluster: ``n`` not a positive integer, or ``axis`` not a non-zero finite 3-vector.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidCluster(f"key 'n': a parallel array needs an integer n >= 1, got {n!r}")
    n = int(n)
    a = as_float_array(axis, "axis")
    norm = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
    if norm < 1e-12:
        raise InvalidCluster(f"key 'axis': expected a non-zero 3-vector, got {a.tolist()}")
    if abs(norm - 1.0) > UNIT_TOL:
        warnings.warn(f"Cluster key 'axis': {a.tolist()} has norm {norm:.9g}; normalised to unit length", stacklevel=3)
    a = a / norm
    e1 = unit_orthogonal_to(a)
    return np.tile(a[:, None], (1, n)), np.tile(e1[:, None], (1, n)), {"n": n, "axis": a}
