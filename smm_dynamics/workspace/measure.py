"""The dynamic-singularity measure and base-control modes, shared by :mod:`smm_dynamics.singularity` and the maps.

One definition of each, imported by :func:`smm_dynamics.singularity.dynamic_singularity_measure`,
:func:`smm_dynamics.singularity.find_dynamic_singularities` and
:func:`smm_dynamics.workspace.workspace_map`:

* :data:`MODES`: the Jacobian whose rank loss is a dynamic singularity (Titus 1998
  Sec. 4.1 and 4.6.2); the singular-set search takes all three, the maps the
  two in which the base attitude is free to rotate about the system CoM
  (:data:`MAP_MODES`: an end-effector position then sweeps a circle or sphere);
* :func:`sigma_min`: the smallest of the ``min(m, k)`` singular values of each
  Jacobian of a stack, accurate to machine precision near zero.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from smm_dynamics.exceptions import InvalidParameter

__all__ = ["GRAM_PAIRS_FROM", "MAP_MODES", "MODES", "check_mode", "gram", "sigma_min"]

#: ``"free-floating"``: the GJM (both momenta zero), (m, n_arm); ``"attitude-controlled"``:
#: ``[omega_B, theta_dot]`` columns (linear momentum zero), (m, k + n_arm); ``"attitude-held"``:
#: its arm columns (``omega_B = 0``), (m, n_arm).
MODES = ("free-floating", "attitude-controlled", "attitude-held")
#: The modes of a workspace map (base attitude free or an input, so singular radii are circles or spheres).
MAP_MODES = MODES[:2]


def check_mode(mode: str, allowed: Sequence[str] = MODES) -> str:
    """``mode`` if it is one of ``allowed``.

    Raises:
        InvalidParameter: Otherwise, naming the argument ``mode`` and the allowed values.
    """
    if not isinstance(mode, str) or mode not in allowed:
        raise InvalidParameter("mode", mode, f"expected one of {', '.join(allowed)}")
    return mode


def sigma_min(J: np.ndarray) -> np.ndarray:
    """Smallest of the ``min(m, k)`` singular values of each matrix of a stack (N, m, k); shape (N,).

    A tall stack (m > k) is transposed first (same singular values). For m = 2
    the closed form ``sigma_min = sqrt(det(J J^T)) / sigma_max`` is used, with
    ``det(J J^T)`` summed from the squared 2 x 2 minors (Cauchy-Binet), which
    keeps it accurate to machine precision near zero; otherwise the smallest
    eigenvalue of ``J J^T`` (for m = 3 in closed form, :func:`_extreme_eigenvalues_3`;
    beyond, ``numpy.linalg.eigvalsh``), with ``numpy.linalg.svd`` for the
    near-singular matrices (``sigma_min < 1e-6 sigma_max``). Units those of ``J``.
    """
    J = np.asarray(J, dtype=float)
    if J.shape[1] > J.shape[2]:
        J = np.swapaxes(J, 1, 2)
    if J.shape[1] == 2:
        a, d = _gram_entry(J, 0, 0), _gram_entry(J, 1, 1)
        k = J.shape[2]
        det = np.zeros(J.shape[0])
        for i in range(k):
            for j in range(i + 1, k):
                det += (J[:, 0, i] * J[:, 1, j] - J[:, 0, j] * J[:, 1, i]) ** 2
        tr = a + d
        smax2 = 0.5 * (tr + np.sqrt(np.maximum(tr * tr - 4.0 * det, 0.0)))
        with np.errstate(invalid="ignore", divide="ignore"):
            s = np.sqrt(det / smax2)
        return np.where(smax2 > 0, s, 0.0)
    G = gram(J)
    if J.shape[1] == 3:
        lo, hi, delicate = _extreme_eigenvalues_3(G)
        if delicate.any():  # two nearly equal smallest eigenvalues: the closed form is ill-conditioned there
            w = np.linalg.eigvalsh(G[delicate])
            lo[delicate], hi[delicate] = w[:, 0], w[:, -1]
    else:
        w = np.linalg.eigvalsh(G)  # ascending eigenvalues of J J^T = squared singular values
        lo, hi = w[:, 0], w[:, -1]
    s = np.sqrt(np.maximum(lo, 0.0))
    # the eigenvalues resolve sigma_min only to ~1e-8 sigma_max; near-singular matrices get the SVD
    near = s < 1e-6 * np.sqrt(np.maximum(hi, 0.0))
    if near.any():
        s[near] = np.linalg.svd(J[near], compute_uv=False)[:, -1]
    return s


#: From this many matrices on, :func:`gram` contracts row pairs one at a time (fewer, longer NumPy loops).
GRAM_PAIRS_FROM = 256


def _gram_entry(J: np.ndarray, i: int, j: int) -> np.ndarray:
    """``(J J^T)[:, i, j]`` of a stack (N, m, k): ``sum_k J[:, i, k] J[:, j, k]``, (N,)."""
    return np.einsum("nk,nk->n", J[:, i], J[:, j])


def gram(J: np.ndarray) -> np.ndarray:
    """``J J^T`` of each matrix of a stack (N, m, k), shape (N, m, m).

    Bit for bit ``np.einsum("nik,njk->nij", J, J)``: each entry is the same
    contraction over the contiguous last axis (NumPy's one sum-of-products loop,
    the same order of additions; ``tests/test_workspace.py`` checks it), taken
    per row pair on large stacks (the ``m (m + 1) / 2`` distinct entries,
    four to five times faster than the one three-index contraction for
    N = 4096) and in one call on small ones, where the call overhead dominates.
    """
    N, m, _ = J.shape
    if N < GRAM_PAIRS_FROM:
        return np.einsum("nik,njk->nij", J, J)
    G = np.empty((N, m, m))
    for i in range(m):
        for j in range(i, m):
            G[:, i, j] = _gram_entry(J, i, j)
            if j != i:
                G[:, j, i] = G[:, i, j]
    return G


def _extreme_eigenvalues_3(G: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smallest and largest eigenvalue of each symmetric 3 x 3 matrix of a stack (N, 3, 3), and where to distrust them.

    The trigonometric closed form of the roots of the characteristic cubic
    (Smith 1961, "Eigenvalues of a symmetric 3 x 3 matrix", Commun. ACM 4(4)):
    with ``q = tr G / 3``, ``p^2 = |G - q I|_F^2 / 6`` and
    ``r = det((G - q I) / p) / 2 = cos(3 phi)``, the eigenvalues are
    ``q + 2 p cos(phi + 2 pi k / 3)``. Its smallest root loses digits to
    cancellation (absolute error ~1e2 eps |G|), so it is polished by one Newton
    step on ``det(G - lambda I)`` (derivative ``-tr adj(G - lambda I)``), which
    brings it to the accuracy of ``numpy.linalg.eigvalsh`` (~1e-14 absolute on
    unit-scale Jacobians; tests/test_workspace.py compares both with the SVD) at a
    third of its cost on stacks. Where the two smallest roots nearly coincide
    (``r > 1 - 1e-3``: ``phi`` is then ill-conditioned, error ~sqrt(eps) |G|, and
    Newton converges only linearly) the third output flags the matrix for ``eigvalsh``.

    Returns:
        ``(lo, hi, delicate)``: (N,), (N,) and (N,) bool.
    """
    a, b, c = G[:, 0, 0], G[:, 1, 1], G[:, 2, 2]
    d, e, f = G[:, 0, 1], G[:, 0, 2], G[:, 1, 2]
    q = (a + b + c) / 3.0
    aq, bq, cq = a - q, b - q, c - q
    p2 = (aq * aq + bq * bq + cq * cq + 2.0 * (d * d + e * e + f * f)) / 6.0
    p = np.sqrt(p2)
    det_b = aq * (bq * cq - f * f) - d * (d * cq - f * e) + e * (d * f - bq * e)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(p2 > 0, np.clip(det_b / (2.0 * p2 * p), -1.0, 1.0), 0.0)
    phi = np.arccos(r) / 3.0
    hi = q + 2.0 * p * np.cos(phi)
    lo = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    A, B, C = a - lo, b - lo, c - lo
    m1, m2, m3 = B * C - f * f, A * C - e * e, A * B - d * d
    value = A * m1 - d * (d * C - f * e) + e * (d * f - B * e)
    slope = -(m1 + m2 + m3)
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = np.where(slope < 0, lo - value / slope, lo)
    return lo, hi, ~(r <= 1.0 - 1e-3)
