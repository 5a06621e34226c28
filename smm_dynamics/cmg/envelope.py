"""Momentum envelope and singular surfaces of an SGCMG cluster, sampled.

At a singular configuration every torque axis ``t_i`` is orthogonal to the singular direction
``u`` (Valk et al. 2018, Sec. II.D), so each spin axis lies in the plane of ``g_i`` and ``u``, at its largest
or smallest projection on ``u``:

    s_i = eps_i * (g_i x u) x g_i / ||g_i x u||,   eps_i in {-1, +1},

(the vector ``(g_i x u) x g_i = u - (g_i^T u) g_i`` is the projection ``b_i`` of ``u`` on the gimbal
plane, Valk et al. 2018, Eq. 28). The singular momentum is ``H(u, eps) = sum_i h_i s_i``. Sweeping ``u``
over the unit sphere (the unit circle of the output plane for a parallel array) with a fixed sign
pattern ``eps`` traces one singular surface. The pattern with all ``eps_i = +1`` gives the momentum
envelope (external singularities: every rotor maximally projected on ``u``; all ``-1`` is the same
surface seen from ``-u``); mixed patterns give internal singular surfaces (Valk et al. 2018, Sec. III.A,
Berry et al. 2016, Sec. III.A). Directions with ``g_i`` parallel to ``u`` leave ``s_i`` undefined and are
reported as NaN.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = [
    "SingularSurface",
    "classify_singularity",
    "momentum_envelope",
    "sample_directions",
    "singular_configuration",
    "singular_surfaces",
]


def sample_directions(cluster: Cluster, count: int) -> np.ndarray:
    """Nearly uniform unit directions in the output space of ``cluster``, base axes.

    A Fibonacci lattice on the sphere (``m = 3``) or equally spaced angles on the output circle
    (``m = 2``).

    Args:
        cluster: The cluster (its output space decides sphere or circle).
        count: Number of directions, >= 1.

    Returns:
        Shape ``(count, 3)``.
    """
    if int(count) != count or count < 1:
        raise InvalidParameter("count", count, "must be a positive integer")
    k = np.arange(int(count)) + 0.5
    if cluster.m == 2:
        a = 2.0 * np.pi * k / count
        B = cluster.output_basis
        return np.cos(a)[:, None] * B[:, 0] + np.sin(a)[:, None] * B[:, 1]
    z = 1.0 - 2.0 * k / count
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _check_eps(cluster: Cluster, epsilon: npt.ArrayLike) -> np.ndarray:
    eps = np.asarray(epsilon, dtype=float)
    if eps.shape != (cluster.n,):
        raise ShapeError("epsilon", f"({cluster.n},)", eps.shape)
    if not np.all(np.abs(eps) == 1.0):
        raise InvalidParameter("epsilon", eps.tolist(), "entries must be -1 or +1")
    return eps


def _check_dirs(directions: npt.ArrayLike) -> tuple[np.ndarray, bool]:
    u = np.asarray(directions, dtype=float)
    single = u.ndim == 1
    u = np.atleast_2d(u)
    if u.ndim != 2 or u.shape[1] != 3:
        raise ShapeError("directions", "(3,) or (K, 3)", np.asarray(directions).shape)
    norm = np.linalg.norm(u, axis=1)
    if not np.all(np.isfinite(u)) or np.any(norm == 0):
        bad = int(np.flatnonzero(~np.isfinite(norm) | (norm == 0))[0])
        raise InvalidParameter("directions", u[bad].tolist(), f"row {bad} must be finite and non-zero")
    return u / norm[:, None], single


def singular_configuration(
    cluster: Cluster, direction: np.ndarray, epsilon: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Singular gimbal angles and momentum for singular direction(s) ``u`` and signs ``eps``.

    Args:
        cluster: The cluster.
        direction: Singular direction(s) ``u``, base axes, shape ``(3,)`` or ``(K, 3)``; normalised.
        epsilon: Sign pattern, ``(n,)`` of +/-1.

    Returns:
        ``(gamma, momentum)``: gimbal angles [rad] in ``(-pi, pi]`` shape ``(n,)`` or ``(K, n)``,
        and cluster momentum [N m s] shape ``(3,)`` or ``(K, 3)``; NaN where some ``g_i || u``.
    """
    eps = _check_eps(cluster, epsilon)
    u, single = _check_dirs(direction)
    G = cluster.gimbal_axes  # (3, n)
    gu = u @ G  # (K, n)
    b = u[:, :, None] - G[None, :, :] * gu[:, None, :]  # (K, 3, n) projection of u on gimbal planes
    bn = np.linalg.norm(b, axis=1)  # (K, n)
    ok = bn > 1e-9
    with np.errstate(invalid="ignore", divide="ignore"):
        S = np.where(ok[:, None, :], eps * b / np.where(ok, bn, 1.0)[:, None, :], np.nan)
    gamma = np.arctan2(np.einsum("kin,in->kn", S, cluster.torque_axes0), np.einsum("kin,in->kn", S, cluster.spin_axes0))
    H = S @ cluster.h
    if single:
        return gamma[0], H[0]
    return gamma, H


@dataclass(frozen=True)
class SingularSurface:
    """One sampled singular surface.

    Attributes:
        epsilon: Sign pattern, shape ``(n,)``.
        external: True for the envelope (all signs equal), False for an internal surface.
        directions: Singular directions ``u``, base axes, shape ``(K, 3)``.
        gamma: Singular gimbal angles [rad], shape ``(K, n)``.
        momentum: Cluster momentum on the surface [N m s], base axes, shape ``(K, 3)``.
    """

    epsilon: np.ndarray
    external: bool
    directions: np.ndarray
    gamma: np.ndarray
    momentum: np.ndarray


def momentum_envelope(cluster: Cluster, count: int = 2000) -> SingularSurface:
    """The momentum envelope (external singular surface, all ``eps_i = +1``), sampled.

    Args:
        cluster: The cluster.
        count: Number of sampled directions.

    Returns:
        A :class:`SingularSurface` with ``external=True``; ``momentum[k] @ directions[k]`` is the
        largest momentum the cluster can store along ``directions[k]``.
    """
    u = sample_directions(cluster, count)
    eps = np.ones(cluster.n)
    gamma, H = singular_configuration(cluster, u, eps)
    return SingularSurface(eps, True, u, gamma, H)


def singular_surfaces(cluster: Cluster, count: int = 2000, *, include_external: bool = True) -> list[SingularSurface]:
    """All singular surfaces, one per sign pattern up to a global sign flip.

    ``eps`` and ``-eps`` give the same surface (``H(-u, -eps) = H(u, eps)``), so only patterns with
    ``eps_0 = +1`` are returned: ``2^(n-1)`` surfaces, the first being the envelope.

    Args:
        cluster: The cluster.
        count: Number of sampled directions per surface.
        include_external: Include the envelope.

    Returns:
        List of :class:`SingularSurface`.
    """
    u = sample_directions(cluster, count)
    out = []
    for tail in itertools.product((1.0, -1.0), repeat=cluster.n - 1):
        eps = np.array((1.0, *tail))
        external = bool(np.all(eps == 1.0))
        if external and not include_external:
            continue
        gamma, H = singular_configuration(cluster, u, eps)
        out.append(SingularSurface(eps, external, u, gamma, H))
    return out


def classify_singularity(cluster: Cluster, gamma: np.ndarray, *, tol: float = 1e-6) -> str:
    """Classify a configuration: ``"nonsingular"``, ``"external"`` or ``"internal"``.

    Singular when the smallest singular value of ``F = B^T J / mu`` is below ``tol``; then, with
    ``u`` the singular direction, external if every rotor momentum that can project on ``u`` at
    all has the same sign of projection (all maximally projected on ``u`` or on ``-u``), internal
    otherwise. Rotors whose gimbal axis is parallel to ``u`` (projection identically zero) do not
    count.

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], shape ``(n,)``.
        tol: Singular-value threshold (dimensionless).

    Returns:
        The class name.
    """
    g = cluster.check_angles(gamma)
    if g.ndim != 1:
        raise ShapeError("gamma", f"({cluster.n},)", g.shape)
    F = cluster.output_basis.T @ cluster.jacobian(g) / cluster.h_nominal
    U, S, _ = np.linalg.svd(F)
    if S[-1] >= tol:
        return "nonsingular"
    u = cluster.output_basis @ U[:, -1]
    proj = u @ cluster.spin_axes(g)
    proj = proj[np.abs(u @ cluster.gimbal_axes) < 1.0 - 1e-9]
    if np.all(proj > 0) or np.all(proj < 0):
        return "external"
    return "internal"
