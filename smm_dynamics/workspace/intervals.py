"""Sets of radii as sorted lists of closed intervals ``(r_min, r_max)`` [m] (private).

The reachable workspace, the PDW and the PIW of a free-floating SMM are
rotationally symmetric about the system centre of mass, so each is a union of
annuli (planar) or spherical shells (spatial) and is described exactly by the
intervals of end-effector distance ``r`` from the CoM it covers.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

__all__ = ["Interval", "fraction", "intersect", "locate", "measure", "subtract", "union"]

Interval = tuple[float, float]


def union(intervals: Iterable[Sequence[float]], gap: float = 0.0) -> list[Interval]:
    """Merge intervals that overlap or are closer than ``gap`` [m]; sorted, disjoint."""
    items = sorted((float(a), float(b)) for a, b in intervals)
    out: list[list[float]] = []
    for a, b in items:
        if b < a:
            a, b = b, a
        if out and a <= out[-1][1] + gap:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


def locate(intervals: Sequence[Interval], r: np.ndarray, tol: float) -> np.ndarray:
    """Index of the first interval ``(a, b)`` of a sorted, disjoint set with ``a - tol <= r <= b + tol``, or -1.

    Args:
        intervals: Sorted, disjoint intervals (as :func:`union` returns) [m].
        r: Radii (N,) [m].
        tol: Widening of every interval at both ends [m].

    Returns:
        (N,) int: the same index a scan of the list in order finds (the widened
        intervals may overlap; the first whose widened end reaches ``r`` decides).
    """
    r = np.asarray(r, dtype=float)
    if not len(intervals):
        return np.full(r.shape, -1, dtype=int)
    lo = np.array([a for a, _ in intervals]) - tol
    hi = np.array([b for _, b in intervals]) + tol
    i = np.searchsorted(hi, r, side="left")  # first interval whose widened end is >= r
    j = np.minimum(i, len(hi) - 1)
    return np.where((i < len(hi)) & (lo[j] <= r), j, -1)


def intersect(a: Sequence[Interval], b: Sequence[Interval]) -> list[Interval]:
    """Intersection of two interval sets."""
    out = []
    for a0, a1 in a:
        for b0, b1 in b:
            lo, hi = max(a0, b0), min(a1, b1)
            if lo <= hi:
                out.append((lo, hi))
    return union(out)


def subtract(a: Sequence[Interval], b: Sequence[Interval]) -> list[Interval]:
    """``a`` minus ``b``; intervals of ``b`` of zero width (circles, spheres) remove nothing of positive measure.

    The result keeps its closure: ``[0, 3] - [1, 2] = [(0, 1), (2, 3)]``.
    """
    out = []
    for a0, a1 in a:
        pieces = [(a0, a1)]
        for b0, b1 in b:
            if b1 <= b0:
                continue
            nxt = []
            for p0, p1 in pieces:
                if b1 <= p0 or b0 >= p1:
                    nxt.append((p0, p1))
                    continue
                if b0 > p0:
                    nxt.append((p0, b0))
                if b1 < p1:
                    nxt.append((b1, p1))
            pieces = nxt
        out.extend(pieces)
    return union(out)


def measure(intervals: Sequence[Interval], dim: int) -> float:
    """Area (``dim = 2``, [m^2]) or volume (``dim = 3``, [m^3]) of the annuli/shells about the CoM."""
    import math

    k = math.pi if dim == 2 else 4.0 * math.pi / 3.0
    return float(sum(k * (b**dim - a**dim) for a, b in intervals))


def fraction(part: Sequence[Interval], whole: Sequence[Interval], dim: int) -> float:
    """Area or volume fraction of ``part`` (intersected with ``whole``) in ``whole``; 0 if ``whole`` is empty."""
    w = measure(whole, dim)
    if w <= 0:
        return 0.0
    return min(measure(intersect(part, whole), dim) / w, 1.0)
