"""Closed-form inverses of small matrices and batched solves for the Jacobians (private).

Adjugate over determinant for 1x1, 2x2 and 3x3 matrices (one in Python floats, or a
stack vectorised), scaled where products could overflow; every failure is a named
error (:class:`~smm_dynamics.exceptions.SingularConfiguration` with the configuration,
:class:`~smm_dynamics.exceptions.NonFiniteValue`), never a raw ``OverflowError`` or
``LinAlgError``.
"""

from __future__ import annotations

import math

import numpy as np

from smm_dynamics.exceptions import NonFiniteValue, SingularConfiguration

__all__ = ["inverse_one", "inverse_small", "solve_batched"]


#: Magnitudes within which the closed-form 3x3 inverse cannot overflow or underflow (cube < 1e300).
_SAFE = (1e-90, 1e90)


def inverse_one(A: np.ndarray, q: np.ndarray, what: str) -> np.ndarray:
    """Closed-form inverse of one 1x1, 2x2 or 3x3 matrix, in Python floats.

    3x3 fast path: adjugate over determinant, accepted when ``det^2 > 1e-28`` times the
    product of the squared row norms (Hadamard's bound ``|det| <= prod |r_i|``: a
    relative test, independent of the scale). Anything else (smaller matrices, a failed
    test, overflow or underflow of the products) goes to :func:`_inverse_scaled`.

    Raises:
        SingularConfiguration: Singular to working precision.
        NonFiniteValue: The matrix holds an infinity or NaN (overflow of the model quantities).
    """
    if A.shape[0] == 3:
        (a, b, c), (d, e, f), (g, h, i) = A.tolist()
        c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * c0 + b * c1 + c * c2
        rows = (a * a + b * b + c * c) * (d * d + e * e + f * f) * (g * g + h * h + i * i)
        if det * det > 1e-28 * rows and rows < _HUGE:
            adj = (c0, c * h - b * i, b * f - c * e, c1, a * i - c * g, c * d - a * f, c2, b * g - a * h, a * e - b * d)
            return np.fromiter([x / det for x in adj], float, 9).reshape(3, 3)
    return _inverse_scaled(A, q, what)


_HUGE = 1e300


def _inverse_scaled(A: np.ndarray, q: np.ndarray, what: str) -> np.ndarray:
    """Adjugate inverse of a 1x1, 2x2 or 3x3 matrix scaled to a largest entry of 1 when outside [1e-90, 1e90]."""
    k = A.shape[0]
    x = A.ravel().tolist()
    if not all(map(math.isfinite, x)):
        raise NonFiniteValue(what, x)
    mx = max(map(abs, x))
    scale = 1.0
    if not _SAFE[0] < mx < _SAFE[1]:
        if mx == 0.0:
            raise SingularConfiguration(q, 0.0, what)
        scale, x = mx, [v / mx for v in x]
        mx = 1.0
    if k == 1:
        det, adj = x[0], [1.0]
    elif k == 2:
        a, b, c, d = x
        det, adj = a * d - b * c, [d, -b, -c, a]
    else:
        a, b, c, d, e, f, g, h, i = x
        adj = [e * i - f * h, c * h - b * i, b * f - c * e, f * g - d * i, a * i - c * g, c * d - a * f,
               d * h - e * g, b * g - a * h, a * e - b * d]  # fmt: skip
        det = a * adj[0] + b * adj[3] + c * adj[6]
    if not abs(det) > 1e-14 * mx**k:
        raise SingularConfiguration(q, float(np.linalg.svd(A / scale, compute_uv=False)[-1] * scale), what)
    if scale == 1.0:
        return np.array(adj).reshape(k, k) / det
    return np.array(adj).reshape(k, k) / (det * scale)


def inverse_small(A: np.ndarray, Q: np.ndarray, what: str) -> np.ndarray:
    """Closed-form inverse of a stack of 1x1, 2x2 or 3x3 matrices (adjugate over determinant).

    Each matrix is scaled by its largest entry first, so no product can overflow.

    Raises:
        SingularConfiguration: A matrix is singular to working precision; names the
            first such configuration of ``Q``.
        NonFiniteValue: A matrix holds an infinity or NaN.
    """
    k = A.shape[-1]
    if A.shape[0] == 1 and k <= 3:  # one configuration: plain floats beat ufuncs on 1-arrays
        return inverse_one(A[0], Q[0], what)[None]
    if k > 3:
        return solve_batched(A, np.broadcast_to(np.eye(k), A.shape), Q, what)
    scale = np.abs(A).reshape(A.shape[0], -1).max(axis=1)
    if not np.isfinite(scale).all():
        i = int(np.argmax(~np.isfinite(scale)))
        raise NonFiniteValue(f"{what} (configuration {i})", float(scale[i]))
    if ((scale > _SAFE[0]) & (scale < _SAFE[1])).all():  # no product can overflow or underflow
        adj, det = _adjugate(A)
        bad = ~(np.abs(det) > 1e-14 * scale**k)
        out_scale = None
    else:  # scale every matrix to a largest entry of 1 first
        scale = np.where(scale > 0, scale, 1.0)
        A = A / scale[:, None, None]
        adj, det = _adjugate(A)
        bad = ~(np.abs(det) > 1e-14)
        out_scale = scale
    if bad.any():
        i = int(np.argmax(bad))
        s_i = 1.0 if out_scale is None else float(out_scale[i])
        raise SingularConfiguration(Q[i], float(np.linalg.svd(A[i], compute_uv=False)[-1] * s_i), what)
    if out_scale is None:
        return adj / det[:, None, None]
    return adj / (det * out_scale)[:, None, None]


def _adjugate(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Adjugates and determinants of a stack (N, k, k), k = 1, 2, 3."""
    k = A.shape[-1]
    if k == 1:
        return np.ones_like(A), A[:, 0, 0]
    if k == 2:
        a, b, c, d = A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1]
        return np.stack([np.stack([d, -b], -1), np.stack([-c, a], -1)], -2), a * d - b * c
    a, b, c = A[:, 0, 0], A[:, 0, 1], A[:, 0, 2]
    d, e, f = A[:, 1, 0], A[:, 1, 1], A[:, 1, 2]
    g, h, i = A[:, 2, 0], A[:, 2, 1], A[:, 2, 2]
    adj = np.empty_like(A)
    adj[:, 0, 0] = e * i - f * h
    adj[:, 0, 1] = c * h - b * i
    adj[:, 0, 2] = b * f - c * e
    adj[:, 1, 0] = f * g - d * i
    adj[:, 1, 1] = a * i - c * g
    adj[:, 1, 2] = c * d - a * f
    adj[:, 2, 0] = d * h - e * g
    adj[:, 2, 1] = b * g - a * h
    adj[:, 2, 2] = a * e - b * d
    return adj, a * adj[:, 0, 0] + b * adj[:, 1, 0] + c * adj[:, 2, 0]


def solve_batched(A: np.ndarray, B: np.ndarray, Q: np.ndarray, what: str) -> np.ndarray:
    """Batched ``A^{-1} B`` with a SingularConfiguration naming the first bad configuration."""
    try:
        X = np.linalg.solve(A, B)
    except np.linalg.LinAlgError:
        X = None
    if X is None or not np.isfinite(X).all():
        s = np.linalg.svd(A, compute_uv=False)
        i = int(np.argmin(s[:, -1]))
        raise SingularConfiguration(Q[i], float(s[i, -1]), what)
    return X
