"""Generalised singularity-robust steering with off-diagonal dithering: o-DSR of Wie.

Valk et al. 2018, Eqs. 60-63 (o-DSR; "GSR" in Berry et al. 2016, Sec. I):

    gamma_dot_c = (1/mu) Q^-1 F^T (F Q^-1 F^T + P^-1)^-1 tau_ref
    P^-1 = lambda [[1, e3, e2], [e3, 1, e1], [e2, e1, 1]]
    Q^-1 = lambda (1 1^T) + diag(W - lambda)      (W_i on the diagonal, lambda off it)
    lambda = lambda1 exp(-lambda2 det(F F^T)),   e_i = e0 sin(phi0 t + phi_i)

Defaults are Valk et al. 2018, Table 3 (``lambda1 = 0.01``, ``lambda2 = 10``, ``phi0 = pi/2`` rad/s,
``phi = (0, pi/2, pi)``, ``e0 = 0.01``) with ``W_i = 1``; Fig. 5 uses ``W = (1e-3, 0.1, 0.1, 0.1)``.
Readings taken: ``F`` is the normalised Jacobian, so ``det(F F^T)`` is dimensionless; ``Q^-1`` is
``n x n`` with every off-diagonal entry ``lambda`` for any ``n`` (Eq. 61 prints n = 4); for a planar
(``m = 2``) array ``P^-1 = lambda [[1, e1], [e1, 1]]``. ``Q^-1`` need not be positive definite
(``W_1 = 1e-3 < lambda`` is allowed), so a general solve is used.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from smm_dynamics._checks import positive
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.steering.base import (
    SteeringLaw,
    SteeringState,
    normalized_problem,
    solve_small,
    validate_command_inputs,
)
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = ["GeneralizedSingularityRobust"]


class GeneralizedSingularityRobust(SteeringLaw):
    """o-DSR / GSR steering law (stateless; time-varying through ``t``).

    Args:
        weights: ``W_i`` (diagonal of ``Q^-1``), scalar or ``(n,)``, finite, >= 0.
        lambda1: Damping scale ``lambda1`` >= 0 (Eq. 62).
        lambda2: Damping decay ``lambda2`` >= 0 (Eq. 62).
        epsilon0: Dither amplitude ``e0`` >= 0 (Eq. 63).
        phi0: Dither frequency [rad/s] (Eq. 63).
        phases: ``(phi_1, phi_2, phi_3)`` [rad] (Eq. 63).
    """

    name = "odsr"

    def __init__(
        self,
        weights: float | Sequence[float] | np.ndarray = 1.0,
        lambda1: float = 0.01,
        lambda2: float = 10.0,
        epsilon0: float = 0.01,
        phi0: float = math.pi / 2,
        phases: Sequence[float] = (0.0, math.pi / 2, math.pi),
    ) -> None:
        w = np.asarray(weights, dtype=float)
        if w.ndim > 1 or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise InvalidParameter("weights", weights, "must be a finite scalar or (n,) vector, >= 0")
        self.weights = w
        self.lambda1 = positive("lambda1", lambda1, allow_zero=True)
        self.lambda2 = positive("lambda2", lambda2, allow_zero=True)
        self.epsilon0 = positive("epsilon0", epsilon0, allow_zero=True)
        p0 = float(phi0)
        if not math.isfinite(p0):
            raise InvalidParameter("phi0", phi0, "must be finite")
        self.phi0 = p0
        ph = np.asarray(phases, dtype=float)
        if ph.shape != (3,) or not np.all(np.isfinite(ph)):
            raise ShapeError("phases", "(3,) finite", ph.shape)
        self.phases = ph
        self._phases = ph.tolist()
        self._wcache: tuple[int, np.ndarray] | None = None

    def _weights(self, n: int) -> np.ndarray:
        if self._wcache is not None and self._wcache[0] == n:
            return self._wcache[1]
        w = self.weights
        if w.ndim == 0:
            w = np.full(n, float(w))
        elif w.shape != (n,):
            raise ShapeError("weights", f"() or ({n},)", w.shape)
        self._wcache = (n, w)
        return w

    def matrices(self, F: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, float]:
        """``(P^-1 (m, m), Q^-1 (n, n), lambda)`` of Eqs. 61-63 for normalised ``F`` at time ``t``."""
        m, n = F.shape
        lam = self.lambda1 * math.exp(-self.lambda2 * float(np.linalg.det(F @ F.T)))
        e1, e2, e3 = (self.epsilon0 * math.sin(self.phi0 * t + p) for p in self._phases)
        if m == 3:
            Pinv = lam * np.array([[1.0, e3, e2], [e3, 1.0, e1], [e2, e1, 1.0]])
        else:
            Pinv = lam * np.array([[1.0, e1], [e1, 1.0]])
        Qinv = np.full((n, n), lam)
        Qinv.flat[:: n + 1] = self._weights(n)
        return Pinv, Qinv, lam

    def command(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> np.ndarray:
        """Commanded gimbal rates [rad/s], shape ``(n,)``; see :meth:`SteeringLaw.command` (``state`` unused)."""
        g, tau, tf = validate_command_inputs(cluster, gamma, tau_ref, t, state)
        F, tau_m, mu = normalized_problem(cluster, g, tau)
        Pinv, Qinv, _ = self.matrices(F, tf)
        QF = Qinv @ F.T  # (n, m)
        y, det = solve_small(F @ QF + Pinv, tau_m)
        if det == 0.0:
            y = np.linalg.lstsq(F @ QF + Pinv, tau_m, rcond=None)[0]
        return (QF @ y) / mu
