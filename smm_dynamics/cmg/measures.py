"""Singularity measures of SGCMG clusters (seed 000 Sec. III; seed 001 Sec. III.B).

Every function takes ``(cluster, gamma, tau_ref=None, ...)``: gimbal angles ``gamma`` [rad] of shape
``(n,)`` or a batch ``(N, n)``, and, where the measure depends on the task, the moment reference on
the array ``tau_ref`` [N m] in base axes, shape ``(3,)`` or ``(N, 3)`` (the steering sign convention:
``tau_ref`` is ``J gamma_dot``, see :mod:`smm_dynamics.cmg.cluster`). Batches return arrays with a
leading ``N`` axis.

Two Jacobians appear, as in the papers:

* seed 000 works with ``F``, the matrix of unit torque axes (``J = mu F``). Here
  ``F = B^T J / mu`` with ``mu`` the mean rotor momentum and ``B`` the output basis (identity, or the
  plane of a parallel array), so the dimensionless thresholds ``sigma_acp``, ``sigma_min`` apply;
* seed 001 works with the gyroscopic Jacobian ``A`` [N m s/rad]. At zero body rate its columns are
  ``a_i = J_Ws Omega_i g_t,i`` (seed 001 Eq. 2), i.e. ``A = B^T J``; this is what is used.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = [
    "ReferenceAlignedSingularity",
    "delta_sat",
    "delta_sda",
    "delta_sr",
    "delta_uns",
    "escape_potential",
    "gimbal_potential",
    "manipulability",
    "nearest_reference_aligned_singularity",
    "orthogonality_index",
    "total_gimbal_potential",
    "tracking_index",
    "tracking_weights",
]


# --------------------------------------------------------------------------- helpers


def _gamma(cluster: Cluster, gamma: Any) -> np.ndarray:
    if not isinstance(cluster, Cluster):
        raise InvalidParameter("cluster", type(cluster).__name__, "must be a smm_dynamics.cmg.Cluster")
    return cluster.check_angles(gamma)


def _tau(tau_ref: Any, gamma: np.ndarray) -> np.ndarray:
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


def _unit(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norm = np.linalg.norm(tau, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = tau / norm[..., None]
    return unit, norm


def _sdecomp(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left singular vectors ``U`` (..., m, m) and singular values (..., m) of ``F``.

    From ``eigh(F F^T)`` (cheaper than an SVD of ``F``); ascending order.
    """
    w, U = np.linalg.eigh(F @ np.swapaxes(F, -1, -2))
    return U, np.sqrt(np.maximum(w, 0.0))


# --------------------------------------------------------------------------- configuration measures


def manipulability(cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None) -> np.ndarray | float:
    """Normalised manipulability, seed 000 Eq. 22: ``(m/n)^(m/2) sqrt(det(F F^T))``.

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


def delta_sr(cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None) -> np.ndarray | float:
    """Seed 001 Eq. 4: ``sqrt(det(A A^T))`` with ``A = B^T J`` [(N m s)^m].

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Unused.

    Returns:
        Scalar or ``(N,)``.
    """
    g = _gamma(cluster, gamma)
    A = _output_jacobian(cluster, g, normalized=False)
    det = np.linalg.det(A @ np.swapaxes(A, -1, -2))
    out = np.sqrt(np.maximum(det, 0.0))
    return float(out) if g.ndim == 1 else out


def delta_sda(cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None) -> np.ndarray | float:
    """Seed 001 Eq. 5: ``sigma_min(A)^2`` with ``A = B^T J`` [(N m s)^2].

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Unused.

    Returns:
        Scalar or ``(N,)``.
    """
    g = _gamma(cluster, gamma)
    A = _output_jacobian(cluster, g, normalized=False)
    s = np.linalg.svd(A, compute_uv=False)[..., -1]
    out = s**2
    return float(out) if g.ndim == 1 else out


# --------------------------------------------------------------------------- task measures (seed 001)


def orthogonality_index(
    cluster: Cluster,
    gamma: np.ndarray,
    tau_ref: np.ndarray | None = None,
    *,
    k_o: float = 0.0,
    normalized: bool = True,
) -> np.ndarray | float:
    """Orthogonality index of Oh and Vadali, seed 001 Eq. 6.

    ``delta_O = tau^T A A^T tau / (tau^T tau + k_O)``. Reading taken: seed 001 plots it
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
    if not (np.isfinite(k_o) and k_o >= 0):
        raise InvalidParameter("k_o", k_o, "must be finite and >= 0")
    out = _orthogonality(cluster, g, tau, k_o, normalized)
    return float(out) if np.ndim(out) == 0 else out


def _orthogonality(cluster: Cluster, g: np.ndarray, tau: np.ndarray, k_o: float, normalized: bool) -> Any:
    """Eq. 6 on validated inputs; float for one configuration, ``(N,)`` for a batch."""
    A = _output_jacobian(cluster, g, normalized=False)
    tau_m = _output_vector(cluster, tau)
    scale = cluster.n * cluster.h_nominal**2 if normalized else 1.0
    if g.ndim == 1:
        At = tau_m @ A
        num = float(At @ At) / scale
        den = float(tau_m @ tau_m) + k_o
        return num / den if den > 0 else 1.0
    At = np.matmul(np.broadcast_to(tau_m, (g.shape[0], tau_m.shape[-1]))[:, None, :], A)[:, 0, :]
    num = np.sum(At * At, axis=-1) / scale
    den = np.broadcast_to(np.sum(tau_m * tau_m, axis=-1) + k_o, num.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), 1.0)


def _saturation_flag(cluster: Cluster, g: np.ndarray, tau: np.ndarray) -> Any:
    """``p`` of seed 001 Eqs. 7-8 on validated inputs: 1.0 where every ``h_i^T tau_ref >= 0``."""
    S = cluster.spin_axes(g)
    if g.ndim == 1:
        return 1.0 if bool(np.all(tau @ S >= 0.0)) else 0.0
    proj = np.matmul(np.broadcast_to(tau, (g.shape[0], 3))[:, None, :], S)[:, 0, :]
    return np.all(proj >= 0.0, axis=-1).astype(float)


def delta_sat(
    cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None, *, k_o: float = 0.0
) -> np.ndarray | float:
    """Proximity to the RA saturation singularity, seed 001 Eq. 7: ``1 + p (delta_O - 1)``.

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
    g = _gamma(cluster, gamma)
    tau = _tau(tau_ref, g)
    if not (np.isfinite(k_o) and k_o >= 0):
        raise InvalidParameter("k_o", k_o, "must be finite and >= 0")
    d_o = _orthogonality(cluster, g, tau, k_o, True)
    p = _saturation_flag(cluster, g, tau)
    return 1.0 + p * (d_o - 1.0)


def delta_uns(
    cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None, *, k_o: float = 0.0
) -> np.ndarray | float:
    """Proximity to unsaturated RA singularities, seed 001 Eq. 8: ``1 + (1 - p)(delta_O - 1)``.

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], ``(n,)`` or ``(N, n)``.
        tau_ref: Reference on the array [N m], base axes, ``(3,)`` or ``(N, 3)``.
        k_o: Regularisation of ``delta_O`` [N^2 m^2].

    Returns:
        In ``[0, 1]``; 0 at an internal or anti-saturation RA singularity. Scalar or ``(N,)``.
    """
    g = _gamma(cluster, gamma)
    tau = _tau(tau_ref, g)
    if not (np.isfinite(k_o) and k_o >= 0):
        raise InvalidParameter("k_o", k_o, "must be finite and >= 0")
    d_o = _orthogonality(cluster, g, tau, k_o, True)
    p = _saturation_flag(cluster, g, tau)
    return 1.0 + (1.0 - p) * (d_o - 1.0)


# --------------------------------------------------------------------------- task measures (seed 000)


def tracking_weights(sigma: np.ndarray, sigma_acp: float = 0.75, eta: float = 10.0) -> np.ndarray:
    """``1 - z_j`` of seed 000 Eqs. 25-26 for singular values ``sigma`` of ``F``.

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
    """Tracking index, seed 000 Eqs. 24-26.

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
        Scalar or ``(N,)``; NaN where ``tau_ref`` is zero (the index is undefined there, seed 000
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
        tn = math.sqrt(float(tau @ tau))
        if tn == 0.0:
            return math.nan
        r = w * (tau @ U) / tn
        return 1.0 - math.sqrt(float(r @ r))
    that, norm = _unit(tau)
    proj = np.einsum("...km,...k->...m", U, that)
    out = 1.0 - np.sqrt(np.sum((w * proj) ** 2, axis=-1))
    return np.where(np.broadcast_to(norm, out.shape) > 0, out, np.nan)


def _projections(cluster: Cluster, g: np.ndarray, tau_ref: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(h_i^T tau_hat, g_i^T tau_hat, |tau|)`` with shapes ``(..., n)``, ``(..., n)``, ``(...)``."""
    tau = _tau(tau_ref, g)
    that, norm = _unit(tau)
    hproj = np.einsum("...k,...kn->...n", that, cluster.spin_axes(g))
    gproj = that @ cluster.gimbal_axes
    return hproj, gproj, norm


def gimbal_potential(cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None) -> np.ndarray:
    """Per-gimbal potential, seed 000 Eq. 33: ``p_i = (||b_i|| - h_i^T tau_hat) / 2``.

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
    """Total gimbal potential, seed 000 Eq. 34: ``delta_pot = (1/n) sum_i p_i``.

    0 at the saturation singularity with respect to ``tau_ref``.

    Returns:
        Scalar or ``(N,)``.
    """
    out = np.mean(gimbal_potential(cluster, gamma, tau_ref), axis=-1)
    return float(out) if np.ndim(out) == 0 else out


def escape_potential(cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray | None = None) -> np.ndarray:
    """Per-gimbal escape potential, seed 000 Eq. 35: ``d_i = min(h_i^T tau_hat, 0)^2``.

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
    """The nearest reference-aligned singularity (seed 000 Eqs. 31-32), base axes.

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
    """Nearest reference-aligned singularity, seed 000 Eqs. 31-32.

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
    norm = float(np.linalg.norm(tau))
    if norm == 0.0:
        raise InvalidParameter("tau_ref", tau, "the reference-aligned singularity needs a non-zero reference")
    that = tau / norm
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
