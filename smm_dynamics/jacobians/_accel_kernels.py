"""numba kernels of the momentum-constrained Jacobians' post-Pinocchio algebra (private; imports numba).

Imported only by :func:`smm_dynamics.jacobians._accel.kernels` (never at package import:
numba takes about 0.3 s to import). The formulas, the inputs and the fallback are
described in :mod:`smm_dynamics.jacobians._accel`; the pure NumPy closed forms of
:mod:`smm_dynamics.jacobians._core` are the reference. Module-level functions with
``cache=True``, so numba's on-disk cache serves every later process.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["attitude", "gjm", "gjm_stack"]

jit = numba.njit(cache=True, nogil=True)

# ``meta`` (float64, 3 + 2 m): ``[m_T, planar, arow, rows (m), lin (m)]`` (:func:`_frames.kernel_plan`): one
# writable float array instead of four arguments, since each argument costs the dispatcher ~0.1-0.3 µs.


@jit
def _gjm_into(A: np.ndarray, J: np.ndarray, meta: np.ndarray, out: np.ndarray) -> bool:
    """One GJM into ``out`` (m, n_arm); False if the locked inertia fails the fast-path test.

    No temporaries: the inverse is nine scalars, ``W`` is formed column by column within each row
    (rows outer, so that the divisions of ``L_w`` by ``m_T`` happen once per row).
    """
    if meta[1] != 0.0:
        return _planar_into(A, J, meta, out)
    mT, m, o = meta[0], (meta.shape[0] - 3) // 2, int(meta[2])
    a, b, c = A[o, 3], A[o, 4], A[o, 5]
    d, e, f = A[o + 1, 3], A[o + 1, 4], A[o + 1, 5]
    g, h, i = A[o + 2, 3], A[o + 2, 4], A[o + 2, 5]
    k0, k1, k2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * k0 + b * k1 + c * k2
    norms = (a * a + b * b + c * c) * (d * d + e * e + f * f) * (g * g + h * h + i * i)
    if not (det * det > 1e-28 * norms and norms < 1e300):  # the test of _inverse.inverse_one
        return False
    i00, i01, i02 = k0 / det, (c * h - b * i) / det, (b * f - c * e) / det
    i10, i11, i12 = k1 / det, (a * i - c * g) / det, (c * d - a * f) / det
    i20, i21, i22 = k2 / det, (b * g - a * h) / det, (a * e - b * d) / det
    for r in range(m):  # rows outer: the three divisions of L_w once per row, not per column
        jr, lr = int(meta[3 + r]), int(meta[3 + m + r])
        if lr >= 0:
            c0, c1, c2 = J[jr, 3] - A[lr, 3] / mT, J[jr, 4] - A[lr, 4] / mT, J[jr, 5] - A[lr, 5] / mT
        else:
            c0, c1, c2 = J[jr, 3], J[jr, 4], J[jr, 5]
        for j in range(A.shape[1] - 6):
            x0, x1, x2 = A[o, 6 + j], A[o + 1, 6 + j], A[o + 2, 6 + j]
            w0 = i00 * x0 + i01 * x1 + i02 * x2  # W = A_ww^-1 A_wm, column j
            w1 = i10 * x0 + i11 * x1 + i12 * x2
            w2 = i20 * x0 + i21 * x1 + i22 * x2
            y = J[jr, 6 + j] - (c0 * w0 + c1 * w1 + c2 * w2)
            out[r, j] = y - A[lr, 6 + j] / mT if lr >= 0 else y
    return True


@jit
def _planar_into(A: np.ndarray, J: np.ndarray, meta: np.ndarray, out: np.ndarray) -> bool:
    """Planar GJM into ``out``: rows ``P_x, P_y, L_z`` = ``A[0], A[1], A[arow]``; base columns vx, vy, phi."""
    mT, m, o = meta[0], (meta.shape[0] - 3) // 2, int(meta[2])
    a = A[o, 2]
    if not (a != 0.0 and 1e-90 < abs(a) < 1e90):  # the 1x1 case of _inverse.inverse_one, unscaled
        return False
    inv = 1.0 / a
    for r in range(m):
        jr, lr = int(meta[3 + r]), int(meta[3 + m + r])
        c = J[jr, 2] - A[lr, 2] / mT if lr >= 0 else J[jr, 2]
        for j in range(A.shape[1] - 3):
            y = J[jr, 3 + j] - c * (inv * A[o, 3 + j])
            out[r, j] = y - A[lr, 3 + j] / mT if lr >= 0 else y
    return True


@jit
def gjm(A: np.ndarray, J: np.ndarray, meta: np.ndarray) -> np.ndarray:
    """GJM of one configuration, (m, n_arm); shape (0, 0) if the locked inertia failed the fast-path test."""
    out = np.empty(((meta.shape[0] - 3) // 2, A.shape[1] - (3 if meta[1] != 0.0 else 6)))
    if _gjm_into(A, J, meta, out):
        return out
    return np.empty((0, 0))


@jit
def gjm_stack(A: np.ndarray, J: np.ndarray, meta: np.ndarray) -> tuple[np.ndarray, int]:
    """GJMs of a stack (N, m, n_arm) and the first configuration that failed the test (-1: none)."""
    N = A.shape[0]
    out = np.empty((N, (meta.shape[0] - 3) // 2, A.shape[2] - (3 if meta[1] != 0.0 else 6)))
    for i in range(N):
        if not _gjm_into(A[i], J[i], meta, out[i]):
            return out, i
    return out, -1


@jit
def _attitude_into(A: np.ndarray, J: np.ndarray, meta: np.ndarray, out: np.ndarray) -> None:
    """``J_rest - L`` of one configuration into ``out`` (m, k + n_arm)."""
    mT, m = meta[0], (meta.shape[0] - 3) // 2
    nl = 2 if meta[1] != 0.0 else 3
    for r in range(m):
        jr, lr = int(meta[3 + r]), int(meta[3 + m + r])
        for j in range(out.shape[1]):
            out[r, j] = J[jr, nl + j] - A[lr, nl + j] / mT if lr >= 0 else J[jr, nl + j]


@jit
def attitude(A: np.ndarray, J: np.ndarray, meta: np.ndarray) -> np.ndarray:
    """Attitude-controlled Jacobian of one configuration, (m, k + n_arm): ``J_rest - L`` (Eq. 141)."""
    out = np.empty(((meta.shape[0] - 3) // 2, A.shape[1] - (2 if meta[1] != 0.0 else 3)))
    _attitude_into(A, J, meta, out)
    return out
