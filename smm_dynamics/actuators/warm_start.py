"""The firing LP of Antonello et al. (Eqs. 36-39) warm-started from the previous optimum, verified exactly.

A controller allocates a slowly varying wrench every PWM period; the optimal active set rarely
changes between two periods. :class:`WarmAllocator` keeps the optimal dual ``y`` (the equality
multipliers) of its last LP solve and, for a new wrench ``b``, builds the candidate from it:

* reduced costs ``r = c - A^T y`` (they do not depend on ``b``);
* jets with ``r_j > 0`` at their lower bound, ``r_j < 0`` at their upper bound, the others free;
* when exactly ``k = rows`` jets are free and their columns ``A_F`` are nonsingular,
  ``sigma_F = A_F^-1 (b - A_N sigma_N)``.

If ``sigma_F`` lies within its bounds, ``(sigma, y)`` satisfies the LP's optimality conditions
(primal feasibility, dual feasibility and complementary slackness, all checked), so ``sigma`` is an
optimal allocation with the same cost as a fresh solve: nothing is approximated. Otherwise (a new
active set, a degenerate dual, saturation) it calls :func:`~smm_dynamics.actuators.thrusters.allocate`
and keeps that solve's dual. When the optimum is not unique the two may pick different optimal
vertices (equal total thrust).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog

from smm_dynamics._checks import _real_array
from smm_dynamics.actuators.thrusters import Allocation, ThrusterSet, _array, allocate
from smm_dynamics.exceptions import InvalidParameter

__all__ = ["WarmAllocator"]

#: Reduced costs within this of zero count as zero [cost units per N].
_DUAL_TOL = 1e-9


class WarmAllocator:
    """:func:`~smm_dynamics.actuators.thrusters.allocate` with a warm start from the previous optimal dual.

    Args:
        thrusters: The :class:`~smm_dynamics.actuators.thrusters.ThrusterSet`.
        rows: Wrench components to enforce (default all six), as in ``allocate``.
        tol: Absolute tolerance [N or N m] for :attr:`Allocation.exact` and the primal check.

    Attributes:
        calls: Number of allocations.
        warm: How many of them the warm start solved (the rest went to the LP solver).

    Raises:
        InvalidParameter: bad ``rows`` or ``tol``.
    """

    def __init__(self, thrusters: ThrusterSet, rows: Sequence[int] | None = None, tol: float = 1e-7) -> None:
        idx = np.arange(6) if rows is None else np.unique(_real_array(rows, "rows"))
        if idx.size == 0 or idx.min() < 0 or idx.max() > 5 or np.any(idx != np.round(idx)):
            raise InvalidParameter("rows", rows, "must be indices in 0..5")
        if not (isinstance(tol, (int, float)) and np.isfinite(tol) and tol > 0):
            raise InvalidParameter("tol", tol, "must be a finite number > 0")
        self.thrusters, self.rows, self.tol = thrusters, idx.astype(int), float(tol)
        self._A = thrusters.mapping[self.rows]
        self._bounds = list(zip(thrusters.min_thrust.tolist(), thrusters.max_thrust.tolist(), strict=True))
        self._basis: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self.calls = self.warm = 0

    def __call__(self, wrench: npt.ArrayLike) -> Allocation:
        """The optimal :class:`Allocation` for ``wrench`` [N, N m], base axes, (6,) (least-error if saturated)."""
        w = _array("wrench", wrench, (6,))
        b = w[self.rows]
        self.calls += 1
        sigma = None if self._basis is None else self._from_basis(b)
        if sigma is not None:
            self.warm += 1
            return self._allocation(w, sigma)
        ts = self.thrusters
        res = linprog(ts.cost, A_eq=self._A, b_eq=b, bounds=self._bounds, method="highs")  # as allocate
        if res.status != 0:  # saturated: allocate's least-error LP
            self._basis = None
            return allocate(ts, w, rows=self.rows.tolist(), tol=self.tol)
        self._remember(np.asarray(res.eqlin.marginals, dtype=float))
        return self._allocation(w, np.clip(res.x, ts.min_thrust, ts.max_thrust))

    def _allocation(self, w: np.ndarray, sigma: np.ndarray) -> Allocation:
        achieved = self.thrusters.mapping @ sigma
        error = np.zeros(6)
        error[self.rows] = achieved[self.rows] - w[self.rows]
        exact = bool(np.all(np.abs(error) <= self.tol))
        return Allocation(sigma, achieved, error, exact, float(self.thrusters.cost @ sigma))

    def _remember(self, y: np.ndarray) -> None:
        """The active set of the optimal dual ``y`` (HiGHS's equality marginals), if it is unique."""
        ts = self.thrusters
        r = ts.cost - self._A.T @ y
        free = np.flatnonzero(np.abs(r) <= _DUAL_TOL)
        self._basis = None
        if free.size != self.rows.size:
            return  # degenerate dual: no unique candidate
        fixed = np.where(r > 0, ts.min_thrust, ts.max_thrust)
        fixed[free] = 0.0
        try:
            inv = np.linalg.inv(self._A[:, free])
        except np.linalg.LinAlgError:
            return
        self._basis = (free, fixed, inv, self._A @ fixed)

    def _from_basis(self, b: np.ndarray) -> np.ndarray | None:
        """The candidate of the stored active set, if it is primal feasible (then it is optimal)."""
        free, fixed, inv, offset = self._basis  # type: ignore[misc]
        sf = inv @ (b - offset)
        ts = self.thrusters
        lo, hi = ts.min_thrust[free], ts.max_thrust[free]
        if np.any(sf < lo - 1e-12) or np.any(sf > hi + 1e-12):
            return None
        sigma = fixed.copy()
        sigma[free] = np.clip(sf, lo, hi)
        if np.abs(self._A @ sigma - b).max() > self.tol:
            return None
        return sigma
