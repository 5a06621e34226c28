"""Input checks and linear algebra shared by the SGCMG singularity measures (private)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__: list[str] = []


def _gamma(cluster: Cluster, gamma: npt.ArrayLike) -> np.ndarray:
    if not isinstance(cluster, Cluster):
        raise InvalidParameter("cluster", type(cluster).__name__, "must be a smm_dynamics.cmg.Cluster")
    return cluster.check_angles(gamma)


def _tau(tau_ref: npt.ArrayLike, gamma: np.ndarray) -> np.ndarray:
    if tau_ref is None:
        raise InvalidParameter("tau_ref", None, "this measure depends on the moment reference")
    tau = np.asarray(tau_ref, dtype=float)
    if tau.shape != (3,) and tau.shape != (*gamma.shape[:-1], 3):
        raise ShapeError("tau_ref", "(3,)" + ("" if gamma.ndim == 1 else f" or ({gamma.shape[0]}, 3)"), tau.shape)
    if not math.isfinite(tau.sum()) and not np.all(np.isfinite(tau)):  # cheap test first
        raise InvalidParameter("tau_ref", tau, "must be finite")
    return tau


def _output_jacobian(cluster: Cluster, gamma: np.ndarray, *, normalized: bool) -> np.ndarray:
    """``B^T J`` (or ``B^T J / mu``), shape ``(..., m, n)``."""
    J = cluster.jacobian(gamma)
    if normalized:
        J = J / cluster.h_nominal
    if cluster.m == 3:
        return J
    return cluster.output_basis.T @ J


def _output_vector(cluster: Cluster, v: np.ndarray) -> np.ndarray:
    return v if cluster.m == 3 else v @ cluster.output_basis


def _scaled(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """``(tau / 2^e, e)``, ``e`` per vector (last axis) with ``max |tau| / 2^e`` in ``[0.5, 1)``.

    Dividing by ``2^e`` is exact and keeps ``tau . tau`` from over- or underflowing (entries
    beyond 1e+-154); the measures built on ``tau_hat`` or on ratios of squares do not change.
    ``(tau, None)`` (no scaling) when every vector's largest entry is within 1e+-150.
    """
    mx = np.abs(tau).max(axis=-1)
    if tau.ndim == 1:
        if 1e-150 < mx < 1e150:
            return tau, None
    elif ((mx > 1e-150) & (mx < 1e150)).all():
        return tau, None
    e = np.frexp(np.where(mx > 0, mx, 1.0))[1]
    return np.ldexp(tau, -e[..., None]), e


def _unit(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(tau / |tau|, |tau|)`` per vector, on ``tau`` scaled by :func:`_scaled` (exact; inf beyond 1.8e308)."""
    ts, e = _scaled(tau)
    ns = np.sqrt(np.einsum("...k,...k->...", ts, ts))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        unit = ts / ns[..., None]
        norm = ns if e is None else np.ldexp(ns, e)
    return unit, norm


def _sdecomp(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left singular vectors ``U`` (..., m, m) and singular values (..., m) of ``F``.

    From ``eigh(F F^T)`` (cheaper than an SVD of ``F``); ascending order.
    """
    w, U = np.linalg.eigh(F @ np.swapaxes(F, -1, -2))
    return U, np.sqrt(np.maximum(w, 0.0))


def _k_o(k_o: float) -> float:
    """The orthogonality-index regularisation ``k_O`` [N^2 m^2], checked finite and >= 0."""
    if not (np.isfinite(k_o) and k_o >= 0):
        raise InvalidParameter("k_o", k_o, "must be finite and >= 0")
    return float(k_o)
