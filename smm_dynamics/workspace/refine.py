"""Locating the singular set precisely: root finding, Newton on minors, band-edge polishing (private).

The map's samples only bracket the singular set; this module turns brackets
into configurations with ``sigma_min < 1e-9``:

* **square Jacobians** (as many arm coordinates as task rows, e.g. the GJM of a
  planar 2-DOF or spatial 3-DOF arm): ``det J`` changes sign across the
  singular surface, so every grid edge whose end samples have opposite signs
  holds a root, found by a vectorised Illinois (regula falsi) iteration on
  ``det J`` along the edge;
* **wide Jacobians** (redundant arms, attitude-controlled mode): the singular
  set ``rank J < m`` has codimension ``c = k - m + 1`` (``k`` columns) and
  ``sigma_min`` only touches zero there. Seeds are local minima of
  ``sigma_min`` within ``c``-dimensional grid slices (or the lowest Sobol
  samples), refined by Gauss-Newton on the ``c`` bordered ``m x m`` minors that
  vanish exactly on the set (the ``(m-1) x (m-1)`` block with the largest
  determinant is bordered by each remaining column).

Band edges (extremes of the end-effector radius over a connected piece of the
singular set) are polished with SLSQP under the same minor constraints.
"""

from __future__ import annotations

import itertools
import warnings
from typing import Any

import numpy as np

from smm_dynamics.workspace.kinematics import evaluate, sigma_min

__all__ = ["SIGMA_TOL", "edge_roots", "minors", "newton", "polish_extreme", "slice_minima"]

#: A configuration is singular when the smallest singular value of its Jacobian is below this.
SIGMA_TOL = 1e-9
_FD = 1e-7


def minors(J: np.ndarray, selection: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, Any]:
    """Bordered minors that vanish exactly where ``rank J < m``.

    Args:
        J: Stack of Jacobians (K, m, k), m <= k.
        selection: ``(rows, cols)`` of the ``(m-1) x (m-1)`` pivot block per
            matrix ((K, m-1) each), or None to choose the block of largest |det|.

    Returns:
        ``(F, selection)``: ``F`` (K, k - m + 1), each minor divided by the pivot
        block's determinant (so F is dimensionless in the pivot), and the selection used.
    """
    K, m, k = J.shape
    if m == k:
        d = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0] if m == 2 else np.linalg.det(J)
        return d[:, None], selection
    if selection is None:
        # all (m-1) x (m-1) sub-determinants at once; pick the largest per matrix
        rsets = list(itertools.combinations(range(m), m - 1))
        csets = list(itertools.combinations(range(k), m - 1))
        R = np.array(rsets)  # (nr, m-1)
        C = np.array(csets)  # (nc, m-1)
        sub = J[:, R[:, None, :, None], C[None, :, None, :]]  # (K, nr, nc, m-1, m-1)
        d = np.abs(sub[..., 0, 0] if m == 2 else sub[..., 0, 0] * sub[..., 1, 1] - sub[..., 0, 1] * sub[..., 1, 0])
        best = d.reshape(K, -1).argmax(axis=1)
        selection = (R[best // len(csets)], C[best % len(csets)])
    rows, cols = selection
    others = np.array([[c for c in range(k) if c not in set(cs)] for cs in cols.tolist()])  # (K, k-m+1)
    idx = np.arange(K)
    piv = J[idx[:, None, None], rows[:, :, None], cols[:, None, :]]
    pdet = piv[:, 0, 0] if m == 2 else np.linalg.det(piv)
    out = np.empty((K, others.shape[1]))
    for t in range(others.shape[1]):
        cc = np.concatenate((cols, others[:, t : t + 1]), axis=1)
        sub = J[idx[:, None, None], np.arange(m)[None, :, None], cc[:, None, :]]
        d = sub[:, 0, 0] * sub[:, 1, 1] - sub[:, 0, 1] * sub[:, 1, 0] if m == 2 else np.linalg.det(sub)
        out[:, t] = d
    scale = np.where(np.abs(pdet) > 0, pdet, 1.0)
    return out / scale[:, None], selection


def _F(robot: Any, mode: str, theta: np.ndarray, selection: Any) -> tuple[np.ndarray, Any]:
    J, _ = evaluate(robot, theta, mode)
    return minors(J, selection)


def newton(
    robot: Any,
    mode: str,
    theta0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    periodic: np.ndarray,
    frozen: np.ndarray | None = None,
    iterations: int = 40,
) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton (minimum-norm steps) from each seed onto the singular set, inside the joint box.

    Coordinates marked ``frozen`` (and non-periodic coordinates that reach a
    limit) are held fixed; each step solves the linearised minor equations in
    the least-squares, minimum-norm sense over the free coordinates.

    Args:
        robot: The SpaceManipulator.
        mode: Jacobian kind.
        theta0: Seeds (K, n) [rad or m].
        lower: Lower limits (n,).
        upper: Upper limits (n,).
        periodic: Periodic axes (n,) (not clipped).
        frozen: Coordinates to hold per seed (K, n) bool, or None.
        iterations: Maximum Gauss-Newton iterations.

    Returns:
        ``(theta, sigma)``: final configurations (K, n) and sigma_min there (K,).
    """
    th = np.array(theta0, dtype=float)
    K, n = th.shape
    fro = np.zeros((K, n), dtype=bool) if frozen is None else np.array(frozen, dtype=bool)
    lo = np.where(periodic, -np.inf, lower)
    hi = np.where(periodic, np.inf, upper)
    active = np.ones(K, dtype=bool)
    sel = None
    for it in range(iterations):
        if not active.any():
            break
        a = np.flatnonzero(active)
        ta = th[a]
        J, _ = evaluate(robot, ta, mode)
        s = sigma_min(J)
        done = s < 0.01 * SIGMA_TOL
        if it == iterations - 1:
            break
        F, sel_a = minors(J, None)
        # forward differences of F with the pivot selection held fixed
        D = np.empty((len(a), F.shape[1], n))
        pert = np.repeat(ta[None], n, axis=0)  # (n, Ka, n)
        for i in range(n):
            pert[i, :, i] += _FD
        Fp, _ = _F(robot, mode, pert.reshape(-1, n), tuple(np.tile(x, (n, 1)) for x in sel_a) if sel_a else None)
        Fp = Fp.reshape(n, len(a), -1)
        for i in range(n):
            D[:, :, i] = (Fp[i] - F) / _FD
        at_bound = fro[a] | (ta <= lo + 1e-13) | (ta >= hi - 1e-13)
        D[np.broadcast_to(at_bound[:, None, :], D.shape)] = 0.0
        step = np.einsum("kij,kj->ki", np.linalg.pinv(D, rcond=1e-8), F)
        # limit step length to one radian-or-metre to stay local
        norm = np.linalg.norm(step, axis=1)
        step *= np.minimum(1.0, 0.5 / np.maximum(norm, 1e-300))[:, None]
        new = np.clip(ta - step, lo, hi)
        th[a] = np.where(done[:, None], ta, new)
        active[a[done]] = False
        sel = sel_a
    del sel
    J, _ = evaluate(robot, th, mode)
    return th, sigma_min(J)


def edge_roots(
    robot: Any,
    mode: str,
    theta_a: np.ndarray,
    theta_b: np.ndarray,
    f_a: np.ndarray,
    f_b: np.ndarray,
    iterations: int = 80,
) -> np.ndarray:
    """Roots of ``det J`` on the segments ``theta_a -> theta_b`` (sign change between the ends).

    Vectorised Illinois iteration; stops when ``|det| < 1e-15`` or the bracket is
    below 1e-15 of the segment.

    Args:
        robot: The SpaceManipulator.
        mode: Jacobian kind (must give square Jacobians).
        theta_a: Segment starts (K, n).
        theta_b: Segment ends (K, n).
        f_a: ``det J`` at the starts (K,).
        f_b: ``det J`` at the ends (K,), of opposite sign.
        iterations: Maximum iterations.

    Returns:
        Roots (K, n).
    """
    a = np.zeros(len(f_a))
    b = np.ones(len(f_a))
    fa, fb = np.array(f_a, dtype=float), np.array(f_b, dtype=float)
    side = np.zeros(len(f_a), dtype=int)
    d = theta_b - theta_a
    best_t = np.where(np.abs(fa) <= np.abs(fb), 0.0, 1.0)
    best_f = np.minimum(np.abs(fa), np.abs(fb))
    for _ in range(iterations):
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.where(fb != fa, (a * fb - b * fa) / (fb - fa), 0.5 * (a + b))
        t = np.where((t > a) & (t < b), t, 0.5 * (a + b))
        J, _ = evaluate(robot, theta_a + t[:, None] * d, mode)
        ft = minors(J)[0][:, 0]
        better = np.abs(ft) < best_f
        best_t = np.where(better, t, best_t)
        best_f = np.where(better, np.abs(ft), best_f)
        if np.all((best_f < 1e-15) | (b - a < 1e-15)):
            break
        left = np.sign(ft) == np.sign(fa)
        # Illinois: halve the retained end's value when the same end is replaced twice in a row
        fb = np.where(left, np.where(side == 1, 0.5 * fb, fb), ft)
        fa = np.where(left, ft, np.where(side == -1, 0.5 * fa, fa))
        a = np.where(left, t, a)
        b = np.where(left, b, t)
        side = np.where(left, 1, -1)
    return theta_a + best_t[:, None] * d


def slice_minima(
    sigma: np.ndarray, periodic: tuple[bool, ...], slice_axes: tuple[int, ...], threshold: float
) -> np.ndarray:
    """Grid samples that are local minima of ``sigma`` within the axis-aligned slices spanned by ``slice_axes``.

    On a ``c``-dimensional slice through a singular set of codimension ``c``
    the set is (generically) isolated points, where ``sigma_min`` has a conical
    minimum; the nearest grid sample is a local minimum of the slice.

    Args:
        sigma: Smallest singular values on the grid (shape = grid shape).
        periodic: Whether each axis wraps.
        slice_axes: The axes spanning the slices (the others are held fixed).
        threshold: Only minima with ``sigma <= threshold`` are kept.

    Returns:
        Boolean mask of the grid, True at the seeds.
    """
    from scipy.ndimage import minimum_filter

    size = [3 if i in slice_axes else 1 for i in range(sigma.ndim)]
    modes = ["wrap" if p else "nearest" for p in periodic]
    return (sigma <= threshold) & (sigma <= minimum_filter(sigma, size=size, mode=modes))


def polish_extreme(
    robot: Any,
    mode: str,
    theta: np.ndarray,
    sign: float,
    lower: np.ndarray,
    upper: np.ndarray,
    periodic: np.ndarray,
    singular: bool,
) -> tuple[np.ndarray, float] | None:
    """Maximise ``sign * |rho|`` from ``theta``, on the singular set (``singular``) or over the box.

    Args:
        robot: The SpaceManipulator.
        mode: Jacobian kind.
        theta: Start (n,) (on the singular set when ``singular``).
        sign: +1 to maximise the radius, -1 to minimise it.
        lower: Lower limits (n,).
        upper: Upper limits (n,).
        periodic: Periodic axes (n,) (unbounded).
        singular: Constrain to the singular set (bordered minors = 0).

    Returns:
        ``(theta*, radius)`` if the optimum is feasible (``sigma_min < 1e-9`` when
        ``singular``) and improves on the start, else None.
    """
    from scipy.optimize import minimize

    th0 = np.asarray(theta, dtype=float)
    n = th0.size
    J0, rho0 = evaluate(robot, th0[None], mode)
    r0 = float(np.linalg.norm(rho0[0]))
    sel = minors(J0)[1] if singular else None
    cache: dict[bytes, tuple[np.ndarray, ...]] = {}

    def stencil(x: np.ndarray) -> tuple[np.ndarray, ...]:
        # objective, constraints and their forward differences from one batched evaluation
        key = x.tobytes()
        if key not in cache:
            X = np.repeat(x[None], n + 1, axis=0)
            X[1:] += _FD * np.eye(n)
            J, rho = evaluate(robot, X, mode)
            f = -sign * np.einsum("ni,ni->n", rho, rho)
            F = minors(J, tuple(np.repeat(s_, n + 1, axis=0) for s_ in sel) if sel else None)[0] if singular else None
            g = (f[1:] - f[0]) / _FD
            D = None if F is None else ((F[1:] - F[0]) / _FD).T
            cache.clear()
            cache[key] = (f[0], g, None if F is None else F[0], D)
        return cache[key]

    cons = []
    if singular:
        cons = [{"type": "eq", "fun": lambda x: stencil(x)[2], "jac": lambda x: stencil(x)[3]}]
    bounds = [(None, None) if p else (lo, hi) for lo, hi, p in zip(lower, upper, periodic, strict=True)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = minimize(
            lambda x: stencil(x)[0],
            th0,
            jac=lambda x: stencil(x)[1],
            method="SLSQP",
            bounds=bounds,
            constraints=cons,
            options={"maxiter": 200, "ftol": 1e-14},
        )
    x = np.asarray(res.x, dtype=float)
    if singular:
        x, s = newton(robot, mode, x[None], lower, upper, periodic, iterations=20)
        x = x[0]
        if not s[0] < SIGMA_TOL:
            return None
    x = np.where(periodic, x, np.clip(x, lower, upper))
    if sign < 0:
        x = _closest_to_com(robot, mode, x, lower, upper, periodic, singular)
    _, rho = evaluate(robot, x[None], mode)
    r = float(np.linalg.norm(rho[0]))
    if sign * (r - r0) <= 0:
        return None
    return x, r


def _closest_to_com(
    robot: Any, mode: str, x: np.ndarray, lower: np.ndarray, upper: np.ndarray, periodic: np.ndarray, singular: bool
) -> np.ndarray:
    """Gauss-Newton on the end-effector offset ``rho(theta) = 0`` (SLSQP on ``|rho|^2`` stalls near 0).

    ``|rho|^2`` is flat at its minimum, so SLSQP's tolerance on it leaves
    ``|rho|`` at ~1e-8 m; Gauss-Newton on the vector ``rho`` (with the bordered
    minors appended when ``singular``, so that the iterates stay on the
    singular set) converges quadratically when the minimum is 0. A step is kept
    only if it decreases ``|rho|`` (and keeps ``sigma_min < 1e-9`` when ``singular``).
    """
    n = x.size
    lo = np.where(periodic, -np.inf, lower)
    hi = np.where(periodic, np.inf, upper)
    J0, rho = evaluate(robot, x[None], mode)
    sel = minors(J0)[1] if singular else None
    best, r_best = x, float(np.linalg.norm(rho[0]))
    for _ in range(20):
        X = np.repeat(best[None], n + 1, axis=0)
        X[1:] += _FD * np.eye(n)
        J, rho = evaluate(robot, X, mode)
        G = rho
        if singular:
            F = minors(J, tuple(np.repeat(s_, n + 1, axis=0) for s_ in sel) if sel else None)[0]
            G = np.concatenate((rho, F), axis=1)
        D = ((G[1:] - G[0]) / _FD).T  # (3 [+ c], n)
        cand = np.clip(best - np.linalg.lstsq(D, G[0], rcond=None)[0], lo, hi)
        Jc, rc = evaluate(robot, cand[None], mode)
        rn = float(np.linalg.norm(rc[0]))
        if not rn < r_best or (singular and not sigma_min(Jc)[0] < SIGMA_TOL):
            break
        best, r_best = cand, rn
    return best


def trace_radius(
    robot: Any,
    mode: str,
    theta: np.ndarray,
    sign: float,
    lower: np.ndarray,
    upper: np.ndarray,
    periodic: np.ndarray,
    step: float = 0.1,
    max_steps: int = 80,
) -> tuple[np.ndarray, np.ndarray]:
    """Follow the singular set from each seed in the direction that increases ``sign * |rho|``.

    Projected-gradient continuation: each step moves along the projection of the
    radius gradient onto the tangent space of the singular set (null space of the
    minors' derivative), is pulled back onto the set by Gauss-Newton, and is
    kept only if it stays on the set (``sigma_min < 1e-9``), within three step
    lengths of the previous point and improves the radius; the step grows after
    a success and halves after a failure. Every radius between the seed's and
    the end point's is therefore attained along a robot of nearby verified
    singular configurations.

    Args:
        robot: The SpaceManipulator.
        mode: Jacobian kind.
        theta: Singular seeds (P, n).
        sign: +1 to trace outwards, -1 inwards.
        lower: Lower limits (n,).
        upper: Upper limits (n,).
        periodic: Periodic axes (n,).
        step: Initial step [rad or m].
        max_steps: Maximum steps per seed.

    Returns:
        ``(theta_end, radius_end)``: (P, n) and (P,).
    """
    th = np.array(theta, dtype=float)
    P, n = th.shape
    lo = np.where(periodic, -np.inf, lower)
    hi = np.where(periodic, np.inf, upper)
    _, rho = evaluate(robot, th, mode)
    r = np.linalg.norm(rho, axis=1)
    alpha = np.full(P, float(step))
    active = np.ones(P, dtype=bool)
    for _ in range(max_steps):
        a = np.flatnonzero(active)
        if not len(a):
            break
        ta = th[a]
        X = np.repeat(ta[:, None, :], n + 1, axis=1)
        X[:, 1:, :] += _FD * np.eye(n)
        J, rho = evaluate(robot, X.reshape(-1, n), mode)
        J = J.reshape(len(a), n + 1, *J.shape[1:])
        F0, sel = minors(J[:, 0])
        Fs, _ = minors(
            J[:, 1:].reshape(-1, *J.shape[2:]), tuple(np.repeat(s_, n, axis=0) for s_ in sel) if sel else None
        )
        D = np.swapaxes((Fs.reshape(len(a), n, -1) - F0[:, None, :]) / _FD, 1, 2)  # (Pa, c, n)
        r2 = np.einsum("ni,ni->n", rho, rho).reshape(len(a), n + 1)
        g = (r2[:, 1:] - r2[:, :1]) / _FD  # gradient of |rho|^2 (Pa, n)
        t = g - np.einsum("kij,kj->ki", np.linalg.pinv(D, rcond=1e-10), np.einsum("kij,kj->ki", D, g))
        t *= sign
        t[((ta <= lo + 1e-12) & (t < 0)) | ((ta >= hi - 1e-12) & (t > 0))] = 0.0
        norm = np.linalg.norm(t, axis=1)
        still = norm > 1e-6 * np.maximum(np.linalg.norm(g, axis=1), 1e-12)  # not yet stationary on the set
        cand = np.clip(ta + (alpha[a] / np.maximum(norm, 1e-300))[:, None] * t, lo, hi)
        cand, s = newton(robot, mode, cand, lower, upper, periodic, iterations=6)
        _, rc = evaluate(robot, cand, mode)
        rn = np.linalg.norm(rc, axis=1)
        ok = still & (s < SIGMA_TOL) & (sign * (rn - r[a]) > 0) & (np.linalg.norm(cand - ta, axis=1) < 3 * alpha[a])
        th[a[ok]], r[a[ok]] = cand[ok], rn[ok]
        alpha[a] = np.where(ok, np.minimum(1.5 * alpha[a], 3 * step), 0.5 * alpha[a])
        active[a[~still | (alpha[a] < 1e-7)]] = False
    return th, r
