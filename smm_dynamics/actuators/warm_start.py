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
optimal allocation with the same cost as a fresh solve: nothing is approximated.

A new active set: the stored basis is still dual feasible for the new ``b`` (the reduced costs do
not depend on ``b``), so a few pivots of the bounded dual simplex method reach the new optimum
(Dantzig-Wolfe; e.g. Koberstein 2005, Alg. 2): the most violated basic bound leaves, at that
bound; the entering jet is the one of least ``|r_j| / |alpha_rj|`` among those that move the
leaving one towards its bound (the dual ratio test keeps every reduced cost's sign). The result is
accepted only if the final dual is nondegenerate (every jet off the basis has ``|r_j| >``
:data:`_DUAL_TOL`, with the sign of its bound): then the optimum is *unique*, so it is the vertex
a fresh solve returns (to rounding). A violated row that no jet can move towards its bound is a
certificate that no thrusts within the bounds meet the wrench (saturation): then it goes straight
to :func:`~smm_dynamics.actuators.thrusters.allocate`'s least-error LP, keeping the basis (still
dual feasible). Otherwise (a degenerate dual, a singular basis, more than :data:`_MAX_PIVOTS`
pivots, no basis yet) it calls ``linprog`` as ``allocate`` does (and, if that LP is infeasible,
``allocate``'s least-error LP on the same matrices, without repeating the failed solve) and keeps
that solve's dual. When the optimum is not unique the two may pick different
optimal vertices (equal total thrust).

Inside the PWM of the lemniscate scenarios the thrusts from a basis and from HiGHS differ only at
rounding level (1e-16 N) and the PWM's on-times are whole multiples of its 5 ms resolution, so the
applied thrust and every saved array are unchanged (bit for bit) by the warm start.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog

from smm_dynamics._checks import _real_array
from smm_dynamics.actuators.thrusters import Allocation, ThrusterSet, _array, _least_error
from smm_dynamics.exceptions import InvalidParameter

__all__ = ["WarmAllocator"]

#: Reduced costs within this of zero count as zero [cost units per N].
_DUAL_TOL = 1e-9
#: Dual simplex pivots tried before the LP solver is called (the lemniscate runs need at most 3).
_MAX_PIVOTS = 12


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
        sigma = None
        ts = self.thrusters
        if self._basis is not None:
            sigma = self._from_basis(b)
            if sigma is None:
                found = self._pivot(b)
                if found is False:  # a certificate that no thrusts meet b: allocate's least-error LP
                    return self._allocation(w, _least_error(ts, self._A, b, self._bounds))
                sigma = self._from_basis(b) if found else None
        if sigma is not None:
            self.warm += 1
            return self._allocation(w, sigma)
        res = linprog(ts.cost, A_eq=self._A, b_eq=b, bounds=self._bounds, method="highs")  # as allocate
        if res.status != 0:  # saturated: allocate's least-error LP (a stored basis stays dual feasible)
            return self._allocation(w, _least_error(ts, self._A, b, self._bounds))
        self._remember(np.asarray(res.eqlin.marginals, dtype=float))
        return self._allocation(w, np.clip(res.x, ts.min_thrust, ts.max_thrust))

    def _allocation(self, w: np.ndarray, sigma: np.ndarray) -> Allocation:
        """The :class:`Allocation` of ``sigma`` for ``w``: the same fields as :func:`allocate` computes."""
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

    def _pivot(self, b: np.ndarray) -> bool | None:
        """Dual simplex pivots from the stored basis to the optimum for ``b``.

        Returns:
            True: the optimum is unique and its basis is now stored (:meth:`_from_basis` gives it);
            False: a row of the tableau that no jet can move towards its violated bound, a
            certificate that no thrusts within the bounds meet ``b`` (saturation; the basis is
            kept: it stays dual feasible); None: undecided (a degenerate dual, a singular basis,
            or :data:`_MAX_PIVOTS` pivots), the caller solves the LP.
        """
        ts, A = self.thrusters, self._A
        lo, hi = ts.min_thrust, ts.max_thrust
        free, fixed, inv, _ = self._basis  # type: ignore[misc]
        basic = free.tolist()
        at_hi = fixed == hi  # nonbasic jets at their upper bound (basic entries unused)
        for _ in range(_MAX_PIVOTS):
            xn = np.where(at_hi, hi, lo)
            xn[basic] = 0.0
            xb = inv @ (b - A @ xn)
            viol = np.maximum(lo[basic] - xb, xb - hi[basic])
            r = int(np.argmax(viol))
            y = inv.T @ ts.cost[basic]
            red = ts.cost - A.T @ y
            if viol[r] <= 1e-12:  # primal feasible: optimal; unique if the dual is nondegenerate
                off = np.ones(red.size, dtype=bool)
                off[basic] = False
                if not np.all(np.where(at_hi, -red, red)[off] > _DUAL_TOL):
                    return None
                self._remember(y)  # its free set is `basic`: every other reduced cost exceeds _DUAL_TOL (just tested)
                return True if self._basis is not None else None
            below = xb[r] < lo[basic[r]]
            alpha = inv[r] @ A  # row r of B^-1 A
            # entering jets: those whose move from their bound pushes basic r towards the violated bound
            ok = (
                np.where(at_hi, alpha > 1e-12, alpha < -1e-12)
                if below
                else np.where(at_hi, alpha < -1e-12, alpha > 1e-12)
            )
            ok[basic] = False
            if not ok.any():
                return False  # no entering jet: the wrench is beyond the jets (saturated)
            ratio = np.where(ok, np.abs(red) / np.where(ok, np.abs(alpha), 1.0), np.inf)
            j = int(np.argmin(ratio))
            leaving = basic[r]
            at_hi[leaving] = not below
            basic[r] = j
            try:
                inv = np.linalg.inv(A[:, basic])
            except np.linalg.LinAlgError:
                return None
        return None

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
