"""Singularity measures of Berry et al. 2016 (Sec. III.B, Eqs. 4-8).

They use the gyroscopic Jacobian ``A`` [N m s/rad]: at zero body rate its columns are
``a_i = J_Ws Omega_i g_t,i`` (Berry et al. 2016, Eq. 2), i.e. ``A = B^T J`` with ``B`` the output basis of the
cluster. Signatures and batch rules: see :mod:`smm_dynamics.cmg.measures`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.measures._common import _gamma, _k_o, _output_jacobian, _output_vector, _scaled, _tau
from smm_dynamics.exceptions import InvalidParameter

__all__ = ["delta_sat", "delta_sda", "delta_sr", "delta_uns", "orthogonality_index"]


def delta_sr(cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None) -> np.ndarray | float:
    """Berry et al. 2016, Eq. 4: ``sqrt(det(A A^T))`` with ``A = B^T J`` [(N m s)^m].

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Unused.

    Returns:
        Scalar or ``(N,)``.
    """
    g = _gamma(cluster, gamma)
    F = _output_jacobian(cluster, g, normalized=True)  # A / mu: A A^T would overflow for mu beyond ~1e100
    det = np.linalg.det(F @ np.swapaxes(F, -1, -2))
    out = _rescale(np.sqrt(np.maximum(det, 0.0)), cluster.h_nominal, cluster.m, "delta_sr")
    return float(out) if g.ndim == 1 else out


def _rescale(x: Any, mu: float, power: int, what: str) -> Any:
    """``x mu^power``, a measure computed on ``F = A / mu`` brought back to units of ``A``.

    Raises:
        InvalidParameter: The product is beyond the double range (``mu`` of the cluster huge).
    """
    try:
        f = mu**power  # a Python float: OverflowError past 1e308
    except OverflowError:
        f = math.inf
    out = x * f if f < math.inf else np.where(x == 0, 0.0, math.inf)
    if not (math.isfinite(out) if np.ndim(out) == 0 else np.isfinite(out).all()):
        raise InvalidParameter("cluster", f"h_nominal {mu:.3g} N m s", f"{what} overflows double precision")
    return out


def delta_sda(cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None) -> np.ndarray | float:
    """Berry et al. 2016, Eq. 5: ``sigma_min(A)^2`` with ``A = B^T J`` [(N m s)^2].

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Unused.

    Returns:
        Scalar or ``(N,)``.
    """
    g = _gamma(cluster, gamma)
    F = _output_jacobian(cluster, g, normalized=True)
    s = np.linalg.svd(F, compute_uv=False)[..., -1]
    out = _rescale(s**2, cluster.h_nominal, 2, "delta_sda")
    return float(out) if g.ndim == 1 else out


def orthogonality_index(
    cluster: Cluster,
    gamma: np.ndarray,
    tau_ref: np.ndarray | None = None,
    *,
    k_o: float = 0.0,
    normalized: bool = True,
) -> np.ndarray | float:
    """Orthogonality index of Oh and Vadali, Berry et al. 2016, Eq. 6.

    ``delta_O = tau^T A A^T tau / (tau^T tau + k_O)``. Reading taken: Berry et al. 2016 plot it
    *normalised* and feeds it into ``delta_sat = 1 + p (delta_O - 1)``, which only makes sense on
    ``[0, 1]``; with ``normalized=True`` (default) ``A A^T`` is divided by ``n mu^2``, its largest
    possible value along any unit direction (each ``(a_i^T tau_hat)^2 <= h_i^2``), so that
    ``delta_O`` is 1 when every torque axis is aligned with ``tau_ref`` and 0 when ``tau_ref`` lies
    along a singular direction. ``normalized=False`` returns Eq. 6 verbatim [(N m s)^2].

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Reference moment on the array [N m], base axes, ``(3,)`` or ``(N, 3)``.
        k_o: Regularisation ``k_O`` >= 0 [N^2 m^2].
        normalized: Divide by ``n mu^2`` (see above).

    Returns:
        Scalar or ``(N,)``. Where ``tau^T tau + k_O == 0`` (no reference) the value is 1: no
        direction is requested, so none is blocked.
    """
    g = _gamma(cluster, gamma)
    tau = _tau(tau_ref, g)
    out = _orthogonality(cluster, g, tau, _k_o(k_o), normalized)
    return float(out) if np.ndim(out) == 0 else out


def _orthogonality(cluster: Cluster, g: np.ndarray, tau: np.ndarray, k_o: float, normalized: bool) -> Any:
    """Eq. 6 on validated inputs; float for one configuration, ``(N,)`` for a batch."""
    A = _output_jacobian(cluster, g, normalized=True)  # A / mu; mu^2 restored below unless normalised
    tau, e = _scaled(tau)  # num and den are quadratic in tau: scaled by 2^-e (exact), k_o by 2^-2e
    tau_m = _output_vector(cluster, tau)
    if e is not None:
        with np.errstate(over="ignore", under="ignore"):
            k_o = np.ldexp(k_o, -2 * e)
    if g.ndim == 1:
        At = tau_m @ A
        num = float(At @ At) / cluster.n
        den = float(tau_m @ tau_m) + float(k_o)
        out = num / den if den > 0 else 1.0
    else:
        At = np.matmul(np.broadcast_to(tau_m, (g.shape[0], tau_m.shape[-1]))[:, None, :], A)[:, 0, :]
        num = np.sum(At * At, axis=-1) / cluster.n
        den = np.broadcast_to(np.sum(tau_m * tau_m, axis=-1) + k_o, num.shape)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = np.where(den > 0, num / np.where(den > 0, den, 1.0), 1.0)
    return out if normalized else _rescale(out * cluster.n, cluster.h_nominal, 2, "orthogonality_index")


def _saturation_flag(cluster: Cluster, g: np.ndarray, tau: np.ndarray) -> Any:
    """``p`` of Berry et al. 2016, Eqs. 7-8 on validated inputs: 1.0 where every ``h_i^T tau_ref >= 0``."""
    S = cluster.spin_axes(g)
    if g.ndim == 1:
        return 1.0 if bool(np.all(tau @ S >= 0.0)) else 0.0
    proj = np.matmul(np.broadcast_to(tau, (g.shape[0], 3))[:, None, :], S)[:, 0, :]
    return np.all(proj >= 0.0, axis=-1).astype(float)


def _saturation_parts(cluster: Cluster, gamma: npt.ArrayLike, tau_ref: npt.ArrayLike, k_o: float) -> tuple[Any, Any]:
    """``(delta_O, p)`` of Berry et al. 2016, Eqs. 6-8 (normalised ``delta_O``), after checking the inputs."""
    g = _gamma(cluster, gamma)
    tau = _tau(tau_ref, g)
    return _orthogonality(cluster, g, tau, _k_o(k_o), True), _saturation_flag(cluster, g, tau)


def delta_sat(
    cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None, *, k_o: float = 0.0
) -> np.ndarray | float:
    """Proximity to the RA saturation singularity, Berry et al. 2016, Eq. 7: ``1 + p (delta_O - 1)``.

    ``p = 1`` when all rotor momenta have a non-negative projection on ``tau_ref`` (the gimbals are
    on the saturated side), else 0; ``delta_O`` is :func:`orthogonality_index` (normalised).

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Reference on the array [N m], base axes, ``(3,)`` or ``(N, 3)``.
        k_o: Regularisation of ``delta_O`` [N^2 m^2].

    Returns:
        In ``[0, 1]``; 0 at the saturation singularity. Scalar or ``(N,)``.
    """
    d_o, p = _saturation_parts(cluster, gamma, tau_ref, k_o)
    return 1.0 + p * (d_o - 1.0)


def delta_uns(
    cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None, *, k_o: float = 0.0
) -> np.ndarray | float:
    """Proximity to unsaturated RA singularities, Berry et al. 2016, Eq. 8: ``1 + (1 - p)(delta_O - 1)``.

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Reference on the array [N m], base axes, ``(3,)`` or ``(N, 3)``.
        k_o: Regularisation of ``delta_O`` [N^2 m^2].

    Returns:
        In ``[0, 1]``; 0 at an internal or anti-saturation RA singularity. Scalar or ``(N,)``.
    """
    d_o, p = _saturation_parts(cluster, gamma, tau_ref, k_o)
    return 1.0 + (1.0 - p) * (d_o - 1.0)
