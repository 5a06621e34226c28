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
singular set) are polished with SLSQP under the same minor constraints. Tracing
along the set (Sobol designs) is in :mod:`smm_dynamics.workspace.singular`.
:func:`smm_dynamics.singularity.find_dynamic_singularities` uses the same
:func:`newton`, so the maps and the public search share one singular-set core.
"""

from __future__ import annotations

import functools
import itertools
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from smm_dynamics.workspace.kinematics import Spec, evaluate, linearise
from smm_dynamics.workspace.measure import sigma_min

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "DERIVATIVES",
    "FD_STEP",
    "SIGMA_TOL",
    "Search",
    "Selection",
    "edge_roots",
    "fd_stencil",
    "linearised",
    "minors",
    "minors_derivative",
    "newton",
    "pivots",
    "polish_extreme",
    "slice_minima",
]

#: A configuration is singular when the smallest singular value of its Jacobian is below this.
SIGMA_TOL = 1e-9
#: Forward-difference step in joint space [rad or m] (reference path only).
FD_STEP = 1e-7
#: ``"analytic"`` (Pinocchio time variations, the default) or ``"fd"`` (forward differences, the reference).
DERIVATIVES = "analytic"

#: Pivot selection of :func:`minors`: ``(rows, cols)`` index arrays of the pivot block per matrix.
Selection = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True, eq=False)
class Search:
    """What every singular-set kernel searches: the robot, the Jacobian and the arm joint box.

    Attributes:
        robot: The SpaceManipulator (pickles exactly: worker processes and Dask receive it).
        mode: A mode of :data:`~smm_dynamics.workspace.measure.MODES`, or a
            :class:`~smm_dynamics.workspace.kinematics.Spec` (task rows, frames).
        lower: Lower arm limits (n,) [rad or m].
        upper: Upper arm limits (n,) [rad or m].
        periodic: Axes that wrap (unlimited revolute joints; not clipped), (n,) bool.
    """

    robot: SpaceManipulator
    mode: str | Spec
    lower: np.ndarray
    upper: np.ndarray
    periodic: np.ndarray

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` for clipping: the limits, infinite on periodic axes, each (n,)."""
        return np.where(self.periodic, -np.inf, self.lower), np.where(self.periodic, np.inf, self.upper)


def minors(J: np.ndarray, selection: Selection | None = None) -> tuple[np.ndarray, Selection | None]:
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
        selection = pivots(J)
    rows, cols = selection
    others = _others(cols, k)  # (K, k-m+1)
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


@functools.lru_cache(maxsize=32)
def _blocks(m: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Row sets (nr, m-1) and column sets (nc, m-1) of every (m-1) x (m-1) block of an m x k matrix."""
    R = np.array(list(itertools.combinations(range(m), m - 1)), dtype=int).reshape(-1, m - 1)
    C = np.array(list(itertools.combinations(range(k), m - 1)), dtype=int).reshape(-1, m - 1)
    return R, C


def pivots(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pivot selection of :func:`minors`: the (m-1) x (m-1) block of largest |det| of each J (K, m, k), m < k.

    Returns:
        ``(rows, cols)``, each (K, m-1) int.
    """
    K, m, k = J.shape
    R, C = _blocks(m, k)
    sub = J[:, R[:, None, :, None], C[None, :, None, :]]  # (K, nr, nc, m-1, m-1)
    if m == 2:
        d = np.abs(sub[..., 0, 0])
    elif m == 3:
        d = np.abs(sub[..., 0, 0] * sub[..., 1, 1] - sub[..., 0, 1] * sub[..., 1, 0])
    else:  # pose tasks, stacked frames
        d = np.abs(np.linalg.det(sub))
    best = d.reshape(K, -1).argmax(axis=1)
    return R[best // len(C)], C[best % len(C)]


def _others(cols: np.ndarray, k: int) -> np.ndarray:
    """The columns of ``range(k)`` not in each row of ``cols`` (K, p), ascending, (K, k - p)."""
    keep = np.ones((cols.shape[0], k), dtype=bool)
    keep[np.arange(cols.shape[0])[:, None], cols] = False
    return np.nonzero(keep)[1].reshape(cols.shape[0], k - cols.shape[1])


def _cofactors(S: np.ndarray) -> np.ndarray:
    """Cofactor matrices of a stack of square matrices (K, p, p): ``d det S = sum C * dS``.

    Closed forms up to 3 x 3; beyond, from the SVD ``S = U diag(s) V^T``:
    ``C = det(U) det(V) U diag(prod_{j != i} s_j) V^T``, defined also where ``S`` is singular.
    """
    p = S.shape[-1]
    if p == 1:
        return np.ones_like(S)
    if p > 3:
        U, s, Vt = np.linalg.svd(S)
        others = np.stack([np.prod(np.delete(s, i, axis=1), axis=1) for i in range(p)], axis=1)
        sign = np.linalg.det(U) * np.linalg.det(Vt)
        return sign[:, None, None] * np.einsum("kij,kj,kjl->kil", U, others, Vt)
    if p == 2:
        C = np.empty_like(S)
        C[:, 0, 0], C[:, 0, 1], C[:, 1, 0], C[:, 1, 1] = S[:, 1, 1], -S[:, 1, 0], -S[:, 0, 1], S[:, 0, 0]
        return C
    a, b, c = S[:, 0, 0], S[:, 0, 1], S[:, 0, 2]
    d, e, f = S[:, 1, 0], S[:, 1, 1], S[:, 1, 2]
    g, h, i = S[:, 2, 0], S[:, 2, 1], S[:, 2, 2]
    C = np.empty_like(S)
    C[:, 0, 0], C[:, 0, 1], C[:, 0, 2] = e * i - f * h, f * g - d * i, d * h - e * g
    C[:, 1, 0], C[:, 1, 1], C[:, 1, 2] = c * h - b * i, a * i - c * g, b * g - a * h
    C[:, 2, 0], C[:, 2, 1], C[:, 2, 2] = b * f - c * e, c * d - a * f, a * e - b * d
    return C


def _det_and_gradient(S: np.ndarray, dS: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``det S`` (K,) and its derivatives ``sum_ij C_ij dS_ij`` (K, n) for S (K, p, p), dS (K, p, p, n)."""
    C = _cofactors(S)
    p = S.shape[-1]
    det = np.einsum("kj,kj->k", S[:, 0], C[:, 0]) if p > 1 else S[:, 0, 0]
    return det, np.einsum("kij,kijn->kn", C, dS)


def minors_derivative(J: np.ndarray, dJ: np.ndarray, selection: Selection | None) -> tuple[np.ndarray, np.ndarray]:
    """The bordered minors of :func:`minors` and their exact derivatives.

    Args:
        J: Jacobians (K, m, k), m <= k.
        dJ: Their derivatives (K, m, k, n), ``dJ[..., l] = dJ/dtheta_l``.
        selection: Pivot selection of :func:`minors` (None for square ``J``).

    Returns:
        ``(F, D)``: minors (K, c) as :func:`minors` and ``dF/dtheta`` (K, c, n).
    """
    K, m, k = J.shape
    if m == k:
        d, dd = _det_and_gradient(J, dJ)
        return d[:, None], dd[:, None, :]
    rows, cols = selection
    others = _others(cols, k)
    c, n = others.shape[1], dJ.shape[-1]
    idx = np.arange(K)
    pr, pc = idx[:, None, None], rows[:, :, None]
    pdet, dpdet = _det_and_gradient(J[pr, pc, cols[:, None, :]], dJ[pr, pc, cols[:, None, :]])
    scale = np.where(np.abs(pdet) > 0, pdet, 1.0)
    # the c bordered blocks (K, c, m, m): the pivot columns and one other column each
    cc = np.concatenate((np.broadcast_to(cols[:, None, :], (K, c, m - 1)), others[:, :, None]), axis=2)
    at = (idx[:, None, None, None], np.arange(m)[None, None, :, None], cc[:, :, None, :])
    S, dS = J[at], dJ[at]
    if K > 1:  # one pass over all K c blocks
        d, dd = _det_and_gradient(S.reshape(K * c, m, m), dS.reshape(K * c, m, m, n))
    else:  # one block per pass, as before: the c blocks of one matrix in one pass differed in the last bit
        parts = [_det_and_gradient(np.ascontiguousarray(S[:, t]), np.ascontiguousarray(dS[:, t])) for t in range(c)]
        d, dd = np.stack([p[0] for p in parts], axis=1), np.stack([p[1] for p in parts], axis=1)
    F = d.reshape(K, c) / scale[:, None]
    D = (dd.reshape(K, c, n) - F[:, :, None] * dpdet[:, None, :]) / scale[:, None, None]
    return F, D


def linearised(
    robot: SpaceManipulator,
    mode: str | Spec,
    theta: np.ndarray,
    singular: bool = True,
    selection: Selection | None = None,
) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]:
    """Minors, end-effector offsets and their derivatives at each configuration (one batched pass).

    Analytic (:func:`~smm_dynamics.workspace.kinematics.linearise`, Pinocchio's
    time variations) unless :data:`DERIVATIVES` is ``"fd"``, the forward-difference
    reference (:func:`fd_stencil`).

    Args:
        robot: The SpaceManipulator.
        mode: Jacobian kind.
        theta: Configurations (K, n) [rad or m].
        singular: Also return the bordered minors and their derivative.
        selection: Pivot selection of :func:`minors` ((K, m-1) arrays), or None to choose it at ``theta``.

    Returns:
        ``(F, D, rho, drho, J)``: minors (K, c) and ``dF/dtheta`` (K, c, n) (None
        unless ``singular``), ``rho`` (K, 3) [m] and ``d rho / d theta`` (K, 3, n),
        and the Jacobians (K, m, kc).
    """
    if DERIVATIVES == "fd":
        return fd_stencil(robot, mode, theta, singular, selection)
    J, dJ, rho, drho = linearise(robot, theta, mode)
    if not singular:
        return None, None, rho, drho, J
    if selection is None:
        selection = pivots(J) if J.shape[1] < J.shape[2] else None
    F, D = minors_derivative(J, dJ, selection)
    return F, D, rho, drho, J


def fd_stencil(
    robot: SpaceManipulator,
    mode: str | Spec,
    theta: np.ndarray,
    singular: bool = True,
    selection: Selection | None = None,
) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`linearised` by forward differences (step :data:`FD_STEP`): the reference for the analytic path.

    One batched evaluation at each configuration and its ``n`` neighbours, with
    the pivot selection held fixed across the stencil. Same returns as :func:`linearised`.
    """
    K, n = theta.shape
    X = np.repeat(theta[:, None, :], n + 1, axis=1)
    X[:, 1:, :] += FD_STEP * np.eye(n)
    J, rho = evaluate(robot, X.reshape(-1, n), mode)
    rho = rho.reshape(K, n + 1, 3)
    drho = np.swapaxes((rho[:, 1:] - rho[:, :1]) / FD_STEP, 1, 2)
    J = J.reshape(K, n + 1, *J.shape[1:])
    if not singular:
        return None, None, rho[:, 0], drho, J[:, 0]
    if selection is None:
        selection = minors(J[:, 0])[1]
    rep = tuple(np.repeat(s_, n + 1, axis=0) for s_ in selection) if selection else None
    F = minors(J.reshape(-1, *J.shape[2:]), rep)[0].reshape(K, n + 1, -1)
    return F[:, 0], np.swapaxes((F[:, 1:] - F[:, :1]) / FD_STEP, 1, 2), rho[:, 0], drho, J[:, 0]


def newton(
    search: Search,
    theta0: np.ndarray,
    frozen: np.ndarray | None = None,
    iterations: int = 40,
    with_offsets: bool = False,
    chord: bool = False,
) -> tuple[np.ndarray, ...]:
    """Gauss-Newton (minimum-norm steps) from each seed onto the singular set, inside the joint box.

    Coordinates marked ``frozen`` (and non-periodic coordinates that reach a
    limit) are held fixed; each step solves the linearised minor equations in
    the least-squares, minimum-norm sense over the free coordinates.

    Args:
        search: Robot, Jacobian and joint box (periodic axes are not clipped).
        theta0: Seeds (K, n) [rad or m].
        frozen: Coordinates to hold per seed (K, n) bool, or None.
        iterations: Maximum Gauss-Newton iterations.
        with_offsets: Also return the end-effector offsets there.
        chord: Keep the first iterate's derivative (and pivots) for all steps
            (chord method: one Pinocchio pass per step instead of ``n + 1``;
            linear instead of quadratic convergence; for the corrector of a
            continuation, which starts close to the set).

    Returns:
        ``(theta, sigma)``: final configurations (K, n) and sigma_min there (K,);
        with ``with_offsets`` also ``rho`` (K, 3) [m].
    """
    robot, mode = search.robot, search.mode
    th = np.array(theta0, dtype=float)
    K, n = th.shape
    fro = np.zeros((K, n), dtype=bool) if frozen is None else np.array(frozen, dtype=bool)
    lo, hi = search.bounds
    active = np.ones(K, dtype=bool)
    P = sel = None  # chord: pseudo-inverse of the first iterate's derivative, and its pivots
    for it in range(iterations):
        if not active.any():
            break
        a = np.flatnonzero(active)
        ta = th[a]
        if it == iterations - 1:
            break
        if P is None:
            F, D, _, _, J = linearised(robot, mode, ta)  # minors and their derivatives, pivots chosen at ta
            at_bound = fro[a] | (ta <= lo + 1e-13) | (ta >= hi - 1e-13)
            D[np.broadcast_to(at_bound[:, None, :], D.shape)] = 0.0
            Pa = np.linalg.pinv(D, rcond=1e-8)
            if chord:
                P, sel = Pa, (pivots(J) if J.shape[1] < J.shape[2] else None)  # the selection of minors(J)
        else:  # chord step: new minors with the pivots and derivative of the first iterate
            J, _ = evaluate(robot, ta, mode)
            F = minors(J, None if sel is None else (sel[0][a], sel[1][a]))[0]
            Pa = P[a]
        done = sigma_min(J) < 0.01 * SIGMA_TOL
        step = np.einsum("kij,kj->ki", Pa, F)
        # limit step length to one radian-or-metre to stay local
        norm = np.linalg.norm(step, axis=1)
        step *= np.minimum(1.0, 0.5 / np.maximum(norm, 1e-300))[:, None]
        new = np.clip(ta - step, lo, hi)
        th[a] = np.where(done[:, None], ta, new)
        active[a[done]] = False
    J, rho = evaluate(robot, th, mode)
    if with_offsets:
        return th, sigma_min(J), rho
    return th, sigma_min(J)


def edge_roots(
    robot: SpaceManipulator,
    mode: str | Spec,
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


def polish_extreme(search: Search, theta: np.ndarray, sign: float, singular: bool) -> tuple[np.ndarray, float] | None:
    """Maximise ``sign * |rho|`` from ``theta``, on the singular set (``singular``) or over the box.

    Args:
        search: Robot, Jacobian and joint box (periodic axes unbounded).
        theta: Start (n,) (on the singular set when ``singular``).
        sign: +1 to maximise the radius, -1 to minimise it.
        singular: Constrain to the singular set (bordered minors = 0).

    Returns:
        ``(theta*, radius)`` if the optimum is feasible (``sigma_min < 1e-9`` when
        ``singular``) and improves on the start, else None.
    """
    from scipy.optimize import minimize

    robot, mode, lower, upper, periodic = search.robot, search.mode, search.lower, search.upper, search.periodic
    th0 = np.asarray(theta, dtype=float)
    J0, rho0 = evaluate(robot, th0[None], mode)
    r0 = float(np.linalg.norm(rho0[0]))
    sel = minors(J0)[1] if singular else None
    cache: dict[bytes, tuple[np.ndarray, ...]] = {}

    def stencil(x: np.ndarray) -> tuple[np.ndarray, ...]:
        # objective, constraints and their derivatives from one batched evaluation
        key = x.tobytes()
        if key not in cache:
            F, D, rho, drho, _ = linearised(robot, mode, x[None], singular, sel)
            f = -sign * float(rho[0] @ rho[0])
            g = -sign * 2.0 * (rho[0] @ drho[0])  # gradient of -sign |rho|^2 (n,)
            cache.clear()
            cache[key] = (f, g, None if F is None else F[0], None if D is None else D[0])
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
        x, s = newton(search, x[None], iterations=20)
        x = x[0]
        if not s[0] < SIGMA_TOL:
            return None
    x = np.where(periodic, x, np.clip(x, lower, upper))
    if sign < 0:
        x = _closest_to_com(search, x, singular)
    _, rho = evaluate(robot, x[None], mode)
    r = float(np.linalg.norm(rho[0]))
    if sign * (r - r0) <= 0:
        return None
    return x, r


def _closest_to_com(search: Search, x: np.ndarray, singular: bool) -> np.ndarray:
    """Gauss-Newton on the end-effector offset ``rho(theta) = 0`` (SLSQP on ``|rho|^2`` stalls near 0).

    ``|rho|^2`` is flat at its minimum, so SLSQP's tolerance on it leaves
    ``|rho|`` at ~1e-8 m; Gauss-Newton on the vector ``rho`` (with the bordered
    minors appended when ``singular``, so that the iterates stay on the
    singular set) converges quadratically when the minimum is 0. A step is kept
    only if it decreases ``|rho|`` (and keeps ``sigma_min < 1e-9`` when ``singular``).
    """
    robot, mode = search.robot, search.mode
    lo, hi = search.bounds
    J0, rho = evaluate(robot, x[None], mode)
    sel = minors(J0)[1] if singular else None
    best, r_best = x, float(np.linalg.norm(rho[0]))
    for _ in range(20):
        F, D, rho, drho, _ = linearised(robot, mode, best[None], singular, sel)
        G, DG = rho[0], drho[0]  # rho (3,) and d rho / d theta (3, n)
        if singular:
            G, DG = np.concatenate((G, F[0])), np.concatenate((DG, D[0]))
        cand = np.clip(best - np.linalg.lstsq(DG, G, rcond=None)[0], lo, hi)
        Jc, rc = evaluate(robot, cand[None], mode)
        rn = float(np.linalg.norm(rc[0]))
        if not rn < r_best or (singular and not sigma_min(Jc)[0] < SIGMA_TOL):
            break
        best, r_best = cand, rn
    return best
