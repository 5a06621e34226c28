"""Singularity measures of Valk et al. 2018 (Sec. III, Eqs. 22-35).

They use ``F``, the matrix of unit torque axes (``J = mu F``): here ``F = B^T J / mu`` with ``mu``
the mean rotor momentum and ``B`` the output basis, so the dimensionless thresholds
(``sigma_acp``, ``sigma_min``) apply. Signatures and batch rules: see
:mod:`smm_dynamics.cmg.measures`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.measures._common import _gamma, _output_jacobian, _output_vector, _scaled, _sdecomp, _tau, _unit
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = [
    "ReferenceAlignedSingularity",
    "escape_potential",
    "gimbal_potential",
    "manipulability",
    "nearest_reference_aligned_singularity",
    "total_gimbal_potential",
    "tracking_index",
    "tracking_weights",
]


def manipulability(cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None) -> np.ndarray | float:
    """Normalised manipulability, Valk et al. 2018, Eq. 22: ``(m/n)^(m/2) sqrt(det(F F^T))``.

    Equals 1 when all singular values of ``F`` are equal (``sqrt(n/m)``) and 0 at a singularity.

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Unused (accepted for a uniform signature).

    Returns:
        Dimensionless, scalar or ``(N,)``.
    """
    g = _gamma(cluster, gamma)
    F = _output_jacobian(cluster, g, normalized=True)
    m, n = cluster.m, cluster.n
    det = np.linalg.det(F @ np.swapaxes(F, -1, -2))
    out = (m / n) ** (m / 2) * np.sqrt(np.maximum(det, 0.0))
    return float(out) if g.ndim == 1 else out


def tracking_weights(sigma: np.ndarray, sigma_acp: float = 0.75, eta: float = 10.0) -> np.ndarray:
    """``1 - z_j`` of Valk et al. 2018, Eqs. 25-26 for singular values ``sigma`` of ``F``.

    ``z_j = sigma_j^2 / (sigma_j^2 + kappa_j)``, ``kappa_j = sigma_acp^2 exp(eta (sigma_acp^2 -
    sigma_j^2))``, so ``1 - z_j = kappa_j / (sigma_j^2 + kappa_j)``.

    Args:
        sigma: Singular values (any shape), dimensionless.
        sigma_acp: Singular value for tracking with acceptable rates (Table 3: 0.75).
        eta: Transition steepness (Table 3: 10).

    Returns:
        Same shape as ``sigma``, in ``(0, 1]``.
    """
    s2 = np.asarray(sigma, dtype=float) ** 2
    a2 = sigma_acp * sigma_acp
    kappa = a2 * np.exp(eta * (a2 - s2))
    return kappa / (s2 + kappa)


def tracking_index(
    cluster: Cluster,
    gamma: np.ndarray,
    tau_ref: np.ndarray | None = None,
    *,
    sigma_acp: float = 0.75,
    eta: float = 10.0,
) -> np.ndarray | float:
    """Tracking index, Valk et al. 2018, Eqs. 24-26.

    ``delta_track = 1 - sqrt(sum_j (1 - z_j)^2 (u_j^T tau_hat)^2)`` with ``u_j`` the left singular
    vectors of ``F`` and ``z_j`` from :func:`tracking_weights`. 0: the reference direction cannot be
    produced; 1: perfect tracking with acceptable rates.

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Reference on the array [N m], base axes, ``(3,)`` or ``(N, 3)``; only its
            direction matters (the component outside the output space of a parallel array is
            dropped).
        sigma_acp: See :func:`tracking_weights`.
        eta: See :func:`tracking_weights`.

    Returns:
        Scalar or ``(N,)``; NaN where ``tau_ref`` is zero (the index is undefined there, Valk et al. 2018
        Sec. III.B).
    """
    g = _gamma(cluster, gamma)
    if not (sigma_acp > 0 and math.isfinite(sigma_acp)):
        raise InvalidParameter("sigma_acp", sigma_acp, "must be finite and > 0")
    if not (eta > 0 and math.isfinite(eta)):
        raise InvalidParameter("eta", eta, "must be finite and > 0")
    tau = _output_vector(cluster, _tau(tau_ref, g))
    F = _output_jacobian(cluster, g, normalized=True)
    U, S = _sdecomp(F)
    w = tracking_weights(S, sigma_acp, eta)
    if g.ndim == 1 and tau.ndim == 1:
        tau = _scaled(tau)[0]  # exact scaling by a power of two: tau @ tau must not overflow
        tn = math.sqrt(float(tau @ tau))
        if tn == 0.0:
            return math.nan
        r = w * (tau @ U) / tn
        return 1.0 - math.sqrt(float(r @ r))
    that, norm = _unit(tau)
    proj = np.einsum("...km,...k->...m", U, that)
    out = 1.0 - np.sqrt(np.sum((w * proj) ** 2, axis=-1))
    return np.where(np.broadcast_to(norm, out.shape) > 0, out, np.nan)


def _projections(cluster: Cluster, g: np.ndarray, tau_ref: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(h_i^T tau_hat, g_i^T tau_hat, |tau|)`` with shapes ``(..., n)``, ``(..., n)``, ``(...)``."""
    tau = _tau(tau_ref, g)
    that, norm = _unit(tau)
    hproj = np.einsum("...k,...kn->...n", that, cluster.spin_axes(g))
    gproj = that @ cluster.gimbal_axes
    return hproj, gproj, norm


def gimbal_potential(cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None) -> np.ndarray:
    """Per-gimbal potential, Valk et al. 2018, Eq. 33: ``p_i = (||b_i|| - h_i^T tau_hat) / 2``.

    ``||b_i|| = sqrt(1 - (g_i^T tau_hat)^2)`` (Eq. 28) is the largest projection of rotor ``i``'s
    unit momentum on ``tau_hat``. 0: saturated towards the reference; ``||b_i||``: anti-saturated.

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Reference on the array [N m], base axes, ``(3,)`` or ``(N, 3)``.

    Returns:
        Shape ``(n,)`` or ``(N, n)``; NaN where ``tau_ref`` is zero.
    """
    g = _gamma(cluster, gamma)
    hproj, gproj, _ = _projections(cluster, g, tau_ref)
    b = np.sqrt(np.maximum(1.0 - gproj**2, 0.0))
    # ||b_i|| >= h_i^T tau_hat exactly; clip the rounding error so that p_i >= 0.
    return np.maximum(0.5 * (b - hproj), 0.0)


def total_gimbal_potential(
    cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None
) -> np.ndarray | float:
    """Total gimbal potential, Valk et al. 2018, Eq. 34: ``delta_pot = (1/n) sum_i p_i``.

    0 at the saturation singularity with respect to ``tau_ref``.

    Returns:
        Scalar or ``(N,)``.
    """
    out = np.mean(gimbal_potential(cluster, gamma, tau_ref), axis=-1)
    return float(out) if np.ndim(out) == 0 else out


def escape_potential(cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None) -> np.ndarray:
    """Per-gimbal escape potential, Valk et al. 2018, Eq. 35: ``d_i = min(h_i^T tau_hat, 0)^2``.

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Reference on the array [N m], base axes, ``(3,)`` or ``(N, 3)``.

    Returns:
        Shape ``(n,)`` or ``(N, n)``; NaN where ``tau_ref`` is zero.
    """
    g = _gamma(cluster, gamma)
    hproj, _, _ = _projections(cluster, g, tau_ref)
    return np.minimum(hproj, 0.0) ** 2


class ReferenceAlignedSingularity(NamedTuple):
    """The nearest reference-aligned singularity (Valk et al. 2018, Eqs. 31-32), base axes.

    Attributes:
        torque_axes: ``RA f_i``, shape ``(3, n)``; NaN columns where undefined
            (``h_i^T tau_ref = 0`` or ``g_i`` parallel to ``tau_ref``).
        spin_axes: ``RA h_i = RA f_i x g_i``, shape ``(3, n)``; NaN where undefined.
        gamma: Gimbal angles of that configuration [rad], shape ``(n,)``, in ``(-pi, pi]``; NaN
            where undefined.
        saturated: True for gimbals heading to the saturated state (``h_i^T tau_ref > 0``),
            False for anti-saturated ones, shape ``(n,)``.
    """

    torque_axes: np.ndarray
    spin_axes: np.ndarray
    gamma: np.ndarray
    saturated: np.ndarray


def nearest_reference_aligned_singularity(
    cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None
) -> ReferenceAlignedSingularity:
    """Nearest reference-aligned singularity, Valk et al. 2018, Eqs. 31-32.

    ``RA f_i = +/- (g_i x tau_hat) / ||g_i x tau_hat||`` (``+`` if ``h_i^T tau_ref > 0``, ``-`` if
    ``< 0``) and ``RA h_i = RA f_i x g_i``: each rotor is rotated to its fully saturated
    (``RA h_i = b_i / ||b_i||``) or fully anti-saturated (``-b_i / ||b_i||``) state, whichever is
    nearer. There every ``RA f_i`` is orthogonal to ``tau_ref`` (Eq. 30).

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], shape ``(n,)`` (no batch).
        tau_ref: Reference on the array [N m], base axes, shape ``(3,)``, non-zero.

    Returns:
        A :class:`ReferenceAlignedSingularity`.
    """
    g = _gamma(cluster, gamma)
    if g.ndim != 1:
        raise ShapeError("gamma", f"({cluster.n},)", g.shape)
    tau = _tau(tau_ref, g)
    that, norm = _unit(tau)
    if norm == 0.0:
        raise InvalidParameter("tau_ref", tau, "the reference-aligned singularity needs a non-zero reference")
    G = cluster.gimbal_axes
    hproj = that @ cluster.spin_axes(g)
    cross = np.cross(G.T, that).T
    cn = np.linalg.norm(cross, axis=0)
    sign = np.sign(hproj)
    defined = (sign != 0) & (cn > 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        Fra = np.where(defined, sign * cross / np.where(defined, cn, 1.0), np.nan)
    Hra = np.cross(Fra.T, G.T).T
    gra = np.arctan2(np.einsum("kn,kn->n", Hra, cluster.torque_axes0), np.einsum("kn,kn->n", Hra, cluster.spin_axes0))
    return ReferenceAlignedSingularity(Fra, Hra, gra, hproj > 0)
