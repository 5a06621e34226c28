"""Locating the singular set of a workspace map and the radius intervals it covers (private).

Grids: roots of ``det J`` on grid edges (square Jacobians) or Gauss-Newton from
slice minima (wide Jacobians); the configurations found are linked into
connected pieces (neighbours within two grid steps). Sobol designs: Gauss-Newton
from the lowest samples, then radius intervals traced along the set. See
:mod:`smm_dynamics.workspace.refine` for the numerical kernels.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from smm_dynamics.workspace import intervals as iv
from smm_dynamics.workspace.kinematics import evaluate
from smm_dynamics.workspace.measure import sigma_min
from smm_dynamics.workspace.parallel import Execution, Progress, run_calls
from smm_dynamics.workspace.refine import SIGMA_TOL, Search, edge_roots, linearised, newton, slice_minima
from smm_dynamics.workspace.sampling import TWO_PI, Design

__all__ = [
    "accept",
    "canonical",
    "components",
    "lowest",
    "singular_from_samples",
    "singular_on_grid",
    "trace_batch",
    "trace_radius",
    "traced_bands",
]

#: Seeds traced along the singular set per round (Sobol designs).
TRACE_SEEDS = 48
#: Seeds per refinement task (fixed: results do not depend on the worker count).
SEED_CHUNK = 1250
#: Traces (a seed and a direction) per tracing task: both directions of a round's 48 seeds make two tasks.
TRACE_CHUNK = 48
#: Corrector of the tracing continuation: chord Newton (one derivative per step).
CORRECTOR = {"iterations": 8, "chord": True}
#: Most seeds refined by Newton (the lowest-sigma ones are kept).
MAX_SEEDS = 40000
#: In this process, no progress output.
_HERE = Execution()


def traced_bands(
    search: Search,
    sing: np.ndarray,
    s_rad: np.ndarray,
    run: Execution = _HERE,
    per_round: int = TRACE_SEEDS,
    rounds: int = 3,
) -> tuple[list[tuple[float, float]], list[tuple[np.ndarray, np.ndarray]]]:
    """Radius intervals traced along the singular set from seeds spread over the radii found.

    Sparse samples of a high-dimensional singular set do not reveal its
    connectivity, so instead of linking pieces each interval is a verified path
    on the set (:func:`trace_radius`): an inner
    estimate. Configurations not covered after ``rounds`` rounds count as circles.

    Args:
        search: Robot, Jacobian and joint box.
        sing: Singular configurations (K, n) [rad or m].
        s_rad: Their radii (K,) [m].
        run: Where the tracing tasks run.
        per_round: Seeds traced (both directions) per round.
        rounds: Rounds of seeding from the radii not yet covered.

    Returns:
        ``(bands, configurations)``: radius intervals [m] and, for each, the
        configurations at its inner and outer end.
    """
    bands: list[tuple[float, float]] = []
    cfg: list[tuple[np.ndarray, np.ndarray]] = []
    covered = np.zeros(len(sing), dtype=bool)
    for rnd in range(rounds):
        idx = np.flatnonzero(~covered)
        if not len(idx):
            break
        idx = idx[np.argsort(s_rad[idx], kind="stable")]
        pick = np.unique(idx[np.linspace(0, len(idx) - 1, min(per_round, len(idx))).astype(int)])
        # both directions of every seed in one list of traces, cut into fixed tasks
        seeds = np.concatenate((pick, pick))
        signs = np.concatenate((np.ones(len(pick)), -np.ones(len(pick))))
        calls = [
            (search, sing[seeds[a : a + TRACE_CHUNK]], signs[a : a + TRACE_CHUNK])
            for a in range(0, len(seeds), TRACE_CHUNK)
        ]
        bar = Progress(len(calls), label=f"tracing, round {rnd + 1}", enabled=run.progress)
        res = run_calls(
            trace_radius, calls, workers=run.workers, scheduler=run.scheduler, progress=bar, batch=trace_batch
        )
        end_th = np.concatenate([r[0] for r in res])
        end_r = np.concatenate([r[1] for r in res])
        up_th, dn_th = end_th[: len(pick)], end_th[len(pick) :]
        up_r, dn_r = end_r[: len(pick)], end_r[len(pick) :]
        for j in range(len(pick)):
            bands.append((float(dn_r[j]), float(up_r[j])))
            cfg.append((dn_th[j], up_th[j]))
        merged = iv.union(bands, gap=1e-9)
        covered = iv.locate(merged, s_rad, 1e-9) >= 0
    for i in np.flatnonzero(~covered):
        bands.append((float(s_rad[i]), float(s_rad[i])))
        cfg.append((sing[i], sing[i]))
    return bands, cfg


def trace_batch(calls: list[tuple[Search, np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
    """``[trace_radius(*c) for c in calls]`` as one :func:`trace_radius` over all their seeds (one search).

    Every trace is advanced by row-wise operations only (its own step length,
    acceptance and stopping), so a trace ends at the same configuration whatever
    other traces share its batch (``tests/test_workspace.py`` checks it bit for
    bit); one batch takes one Pinocchio and NumPy pass per step instead of one
    per task, which is what the steps of a few dozen traces cost.

    Args:
        calls: ``(search, seeds (P_i, n), signs (P_i,))`` per task, the same ``search`` in all.

    Returns:
        ``(theta_end (P_i, n), radius_end (P_i,))`` per task.
    """
    search = calls[0][0]
    th = np.concatenate([c[1] for c in calls])
    sg = np.concatenate([np.broadcast_to(np.asarray(c[2], dtype=float), (len(c[1]),)) for c in calls])
    end_th, end_r = trace_radius(search, th, sg)
    cut = np.cumsum([len(c[1]) for c in calls])[:-1]
    return list(zip(np.split(end_th, cut), np.split(end_r, cut), strict=True))


def _step_threshold(sig: np.ndarray, periodic: np.ndarray) -> float:
    """Largest change of ``sig`` between grid neighbours (a Lipschitz bound times the step)."""
    out = 0.0
    for a in range(sig.ndim):
        if sig.shape[a] < 2:
            continue
        d = np.abs(np.diff(sig, axis=a))
        out = max(out, float(d.max()))
        if periodic[a]:
            out = max(out, float(np.abs(np.take(sig, 0, axis=a) - np.take(sig, -1, axis=a)).max()))
    return out


def singular_on_grid(
    search: Search, design: Design, sig: np.ndarray, det: np.ndarray, codim: int
) -> tuple[np.ndarray, int]:
    """Singular configurations from a grid map (roots on edges, or Newton from slice minima).

    Args:
        search: Robot, Jacobian and joint box.
        design: The grid design.
        sig: sigma_min on the grid (grid shape).
        det: det J on the grid (NaN unless square).
        codim: Codimension of the singular set (columns - rows + 1).

    Returns:
        ``(configurations (K, n) with sigma_min < 1e-9, number of seeds)``.
    """
    robot, mode, periodic = search.robot, search.mode, search.periodic
    axes = design.axes()
    h = design.spacing()
    n = sig.ndim
    found = []
    seeds = 0
    if codim == 1:
        for a in range(n):
            if periodic[a]:
                nxt = np.roll(det, -1, axis=a)
                base = det
            else:
                sl_a = [slice(None)] * n
                sl_b = [slice(None)] * n
                sl_a[a], sl_b[a] = slice(0, -1), slice(1, None)
                base, nxt = det[tuple(sl_a)], det[tuple(sl_b)]
            idx = np.argwhere(base * nxt < 0)
            if not len(idx):
                continue
            th_a = np.stack([axes[i][idx[:, i]] for i in range(n)], axis=1)
            th_b = th_a.copy()
            th_b[:, a] += h[a]
            f_a, f_b = base[tuple(idx.T)], nxt[tuple(idx.T)]
            seeds += len(idx)
            found.append(edge_roots(robot, mode, th_a, th_b, f_a, f_b))
        zero = np.argwhere(det == 0)
        if len(zero):
            found.append(np.stack([axes[i][zero[:, i]] for i in range(n)], axis=1))
        th = np.concatenate(found) if found else np.zeros((0, n))
        if len(th):
            J, _ = evaluate(robot, th, mode)
            bad = ~(sigma_min(J) < SIGMA_TOL)
            if bad.any():
                th[bad], _ = newton(search, th[bad])
        return accept(search, th), seeds
    if codim <= 0:  # k < m: the Jacobian never has full row rank; nothing to locate
        return np.zeros((0, n)), 0
    c = min(codim, n)
    thr = math.sqrt(c) * _step_threshold(sig, periodic)

    for slice_axes in itertools.combinations(range(n), c):
        mask = slice_minima(sig, tuple(bool(p) for p in periodic), slice_axes, thr)
        idx = np.argwhere(mask)
        if len(idx) > MAX_SEEDS:
            idx = idx[np.argsort(sig[tuple(idx.T)], kind="stable")[:MAX_SEEDS]]
        if not len(idx):
            continue
        seeds += len(idx)
        th0 = np.stack([axes[i][idx[:, i]] for i in range(n)], axis=1)
        frozen = np.zeros_like(th0, dtype=bool)
        frozen[:, [i for i in range(n) if i not in slice_axes]] = True
        th, _ = newton(search, th0, frozen=frozen)
        found.append(th)
        if c == n:
            break
    th = np.concatenate(found) if found else np.zeros((0, n))
    return accept(search, th), seeds


def singular_from_samples(
    search: Search, pts: np.ndarray, sig: np.ndarray, run: Execution = _HERE
) -> tuple[np.ndarray, int]:
    """Singular configurations from a Sobol map: Gauss-Newton from the lowest-sigma 0.5 % of the samples.

    Args:
        search: Robot, Jacobian and joint box.
        pts: The Sobol samples (N, n) [rad or m].
        sig: sigma_min at each (N,).
        run: Where the Newton tasks run.

    Returns:
        ``(configurations (K, n) with sigma_min < 1e-9, number of seeds)``.
    """
    K = int(min(max(64, len(sig) // 200), 5000, len(sig)))
    idx = lowest(sig, K)
    calls = [(search, pts[idx[a : a + SEED_CHUNK]]) for a in range(0, K, SEED_CHUNK)]
    bar = Progress(len(calls), label="Newton from seeds", enabled=run.progress)
    res = run_calls(newton, calls, workers=run.workers, scheduler=run.scheduler, progress=bar)
    return accept(search, np.concatenate([r[0] for r in res])), K


def lowest(values: np.ndarray, k: int) -> np.ndarray:
    """``np.argsort(values, kind="stable")[:k]`` without sorting all of ``values`` (N,): the ``k`` smallest.

    A partition finds the ``k``-th smallest value ``v``; only the entries ``<= v``
    (in index order) are sorted, stably, so ties keep index order and the
    result is the same index array as the full stable sort (NaN, sorted last by
    NumPy, falls back to it).
    """
    values = np.asarray(values)
    if k >= len(values) or k < 1 or np.isnan(values).any():
        return np.argsort(values, kind="stable")[: max(k, 0)]
    v = np.partition(values, k - 1)[k - 1]
    cand = np.flatnonzero(values <= v)
    return cand[np.argsort(values[cand], kind="stable")][:k]


def accept(search: Search, th: np.ndarray, tol: float = SIGMA_TOL) -> np.ndarray:
    """Keep the configurations (K, n) with ``sigma_min < tol`` (default 1e-9), finite and inside the joint box."""
    if not len(th):
        return th
    J, _ = evaluate(search.robot, th, search.mode)
    ok = sigma_min(J) < tol
    lo, hi = search.lower, search.upper
    inside = np.all(search.periodic | ((th >= lo - 1e-12) & (th <= hi + 1e-12)), axis=1)
    return th[ok & inside & np.all(np.isfinite(th), axis=1)]


def canonical(th: np.ndarray, lo: np.ndarray, periodic: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Wrap periodic coordinates into ``[lo, lo + 2 pi)`` and drop duplicates (rounded to ``tol``, rad or m)."""
    if not len(th):
        return th.reshape(0, len(lo))
    th = th.copy()
    w = np.mod(th[:, periodic] - lo[periodic], TWO_PI)
    w[w > TWO_PI - 1e-9] = 0.0  # just below lo + 2 pi is lo
    th[:, periodic] = lo[periodic] + w
    key = np.round(th / tol).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    return th[np.sort(first)]


def components(th: np.ndarray, design: Design) -> np.ndarray:
    """Connected pieces: configurations within two grid steps (per axis scaled) are linked."""
    if not len(th):
        return np.zeros(0, dtype=int)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    h = design.spacing()
    lo = np.array(design.lower)
    span = np.array(design.upper) - lo
    per = np.array(design.periodic)
    x = (th - lo) / h
    box = np.where(per, span / h, 4.0 * span / h + 8.0)
    x = np.where(per, np.mod(x, box), x + 2.0)  # non-periodic: shift inside a box too large to wrap
    x = np.minimum(x, np.nextafter(box, 0))
    tree = cKDTree(x, boxsize=box)
    pairs = tree.query_pairs(r=2.0 * math.sqrt(design.n), output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(th), len(th)))
    _, labels = connected_components(g, directed=False)
    return labels.astype(int)


def trace_radius(
    search: Search,
    theta: np.ndarray,
    sign: float | np.ndarray,
    step: float = 0.1,
    max_steps: int = 80,
) -> tuple[np.ndarray, np.ndarray]:
    """Follow the singular set from each seed in the direction that increases ``sign * |rho|``.

    Projected-gradient continuation: each step moves along the projection of the
    radius gradient onto the tangent space of the singular set (null space of the
    minors' derivative), is pulled back onto the set by Gauss-Newton, and is
    kept only if it stays on the set (``sigma_min < 1e-9``), within three step
    lengths of the previous point and improves the radius; the step grows after
    a success and halves after a failure. Every radius between the starting point's and
    the end point's is therefore attained along a path of nearby verified
    singular configurations.

    Args:
        search: Robot, Jacobian and joint box.
        theta: Singular seeds (P, n).
        sign: +1 to trace outwards, -1 inwards; a scalar or one per seed (P,).
        step: Initial step [rad or m].
        max_steps: Maximum steps per seed.

    Returns:
        ``(theta_end, radius_end)``: (P, n) and (P,).
    """
    robot, mode = search.robot, search.mode
    th = np.array(theta, dtype=float)
    P = th.shape[0]
    sgn = np.broadcast_to(np.asarray(sign, dtype=float), (P,))
    lo, hi = search.bounds
    _, rho = evaluate(robot, th, mode)
    r = np.linalg.norm(rho, axis=1)
    alpha = np.full(P, float(step))
    active = np.ones(P, dtype=bool)
    tangent = _Tangents(P, th.shape[1])
    for _ in range(max_steps):
        a = np.flatnonzero(active)
        if not len(a):
            break
        ta = th[a]
        t, norm, still = tangent(search, th, sgn, a)
        cand = np.clip(ta + (alpha[a] / np.maximum(norm, 1e-300))[:, None] * t, lo, hi)
        cand, s, rc = newton(search, cand, with_offsets=True, **CORRECTOR)
        rn = np.linalg.norm(rc, axis=1)
        ok = still & (s < SIGMA_TOL) & (sgn[a] * (rn - r[a]) > 0) & (np.linalg.norm(cand - ta, axis=1) < 3 * alpha[a])
        th[a[ok]], r[a[ok]] = cand[ok], rn[ok]
        tangent.moved(a[ok])
        alpha[a] = np.where(ok, np.minimum(1.5 * alpha[a], 3 * step), 0.5 * alpha[a])
        active[a[~still | (alpha[a] < 1e-7)]] = False
    return th, r


class _Tangents:
    """Projected radius gradients of :func:`trace_radius`, computed again only for the traces that moved.

    A rejected step leaves its trace where it was, so its tangent (a function of the
    configuration alone, computed row by row) is the one already computed: it is kept
    instead of taking the derivative at the same configuration again. Rejections are
    most of the steps near the end of a trace, where the step length halves down to
    1e-7 (the ``ur5_on_satellite`` 10^6 map: 2,628 tangent rows instead of 6,995).
    """

    def __init__(self, P: int, n: int) -> None:
        self.t, self.norm = np.zeros((P, n)), np.zeros(P)
        self.still, self.stale = np.zeros(P, dtype=bool), np.ones(P, dtype=bool)

    def moved(self, rows: np.ndarray) -> None:
        """Mark the traces ``rows`` (indices) as moved: their tangent is computed at the next call."""
        self.stale[rows] = True

    def __call__(
        self, search: Search, th: np.ndarray, sgn: np.ndarray, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tangents of the traces ``a`` (indices into ``th`` (P, n) [rad or m]; signs ``sgn`` (P,)).

        Returns:
            ``(t, |t|, still)``: ``sgn`` times the gradient of ``|rho|^2`` projected onto the
            singular set's tangent space, zeroed towards a joint limit reached, (Pa, n)
            [m^2 per rad or per m]; its norm (Pa,); not yet stationary (Pa,) bool.
        """
        b = a[self.stale[a]]
        if len(b):
            lo, hi = search.bounds
            tb = th[b]
            _, D, rho, drho, _ = linearised(search.robot, search.mode, tb)  # D: (Pb, c, n)
            g = 2.0 * np.einsum("ki,kin->kn", rho, drho)  # gradient of |rho|^2 (Pb, n)
            t = g - np.einsum("kij,kj->ki", np.linalg.pinv(D, rcond=1e-10), np.einsum("kij,kj->ki", D, g))
            t *= sgn[b, None]
            t[((tb <= lo + 1e-12) & (t < 0)) | ((tb >= hi - 1e-12) & (t > 0))] = 0.0
            norm = np.linalg.norm(t, axis=1)
            self.t[b], self.norm[b] = t, norm
            self.still[b] = norm > 1e-6 * np.maximum(np.linalg.norm(g, axis=1), 1e-12)  # not yet stationary
            self.stale[b] = False
        return self.t[a], self.norm[a], self.still[a]
