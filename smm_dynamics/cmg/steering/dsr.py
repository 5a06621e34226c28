"""Directional singularity-robust (DSR) torque control allocation, Berry et al. 2016, Eqs. 9-27.

For arrays of ``N`` CMGs (typically with parallel gimbal axes, Berry et al. 2016). On top of the cost terms
and motor bounds of :class:`~smm_dynamics.cmg.steering.allocation.AllocationLaw` (Eqs. 9-19):

- a gimbal-rate damping penalty that grows near the reference-aligned saturation singularity
  (Eq. 21, through its analytic inverse ``w_sat# = delta_sat^k_sat2 / k_sat1``, Eqs. 26-27),
- a deterministic escape from unsaturated aligned singularities (Eqs. 22-24).

The static-weight (SW) comparison law of Berry et al. 2016, Sec. V-A is
:class:`~smm_dynamics.cmg.steering.static_weight.StaticWeight` (re-exported here).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from smm_dynamics._checks import numbers, positive_fields
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.measures import delta_sat, delta_uns
from smm_dynamics.cmg.steering.allocation import AllocationLaw, AllocationParameters, GimbalInertia
from smm_dynamics.cmg.steering.base import Steering, SteeringState
from smm_dynamics.cmg.steering.static_weight import StaticWeight
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = ["DSR", "DSRParameters", "GimbalInertia", "StaticWeight"]


@dataclass(frozen=True)
class DSRParameters(AllocationParameters):
    """Parameters of :class:`DSR`: those of :class:`AllocationParameters` and the DSR terms (Table I defaults).

    Attributes:
        k_sat1: Saturation damping gain ``k_sat,1`` [s/rad] of Eq. 21, > 0.
        k_sat2: Saturation damping exponent ``k_sat,2`` of Eq. 21, > 0.
        alpha: Escape directions ``alpha_i`` in ``{-1, 0, 1}`` of Eq. 22, one per gimbal ``(N,)``.
        k_uns_tau: Escape-rate gain ``k_uns,tau`` of Eq. 23 [rad/(N m s)] (Table I prints s/rad), >= 0.
        k_uns_delta: Sensitivity ``k_uns,delta`` of the escape weight to ``delta_uns`` (Eq. 24), >= 0.
        k_uns_gamma: Sensitivity ``k_uns,gamma`` to the gimbal rates [(s/rad)^2] (Eq. 24), >= 0.
        k_o: Regularisation ``k_O`` of the orthogonality index (Eq. 6) [N^2 m^2], >= 0.

    Raises:
        InvalidParameter: A field outside its range, or ``alpha`` not a sequence of -1, 0 and 1.
    """

    k_sat1: float = 1.0
    k_sat2: float = 2.0
    alpha: Sequence[float] = (-1.0, 1.0)
    k_uns_tau: float = 5.0
    k_uns_delta: float = 1e4
    k_uns_gamma: float = 0.0
    k_o: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        positive_fields(self, k_sat1=False, k_sat2=False, k_uns_tau=True, k_uns_delta=True, k_uns_gamma=True, k_o=True)
        a = numbers("alpha", self.alpha)
        if a.ndim != 1 or not np.all(np.isin(a, (-1.0, 0.0, 1.0))):
            raise InvalidParameter("alpha", np.ravel(a).tolist(), "must be a sequence of -1, 0 or 1")
        object.__setattr__(self, "alpha", tuple(a.tolist()))


class DSR(AllocationLaw):
    """Directional singularity-robust control allocation (Berry et al. 2016, Eqs. 9-27).

    Args:
        inertia: Gimbal-assembly inertias (Berry et al. 2016, Table I).
        params: :class:`DSRParameters` (default: Table I values).

    ``step``/``command`` read the measured gimbal rates, body rate and body acceleration from their
    ``state`` argument (zero if absent) because the predicted moment and motor torques depend on them.
    """

    name = "dsr"
    params_type = DSRParameters
    params: DSRParameters

    def __init__(self, inertia: GimbalInertia, params: DSRParameters | None = None) -> None:
        super().__init__(inertia, params)
        self._alpha = np.array(self.params.alpha)

    def step(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> Steering:
        """Reference gimbal rates ``gamma_dot_ref`` and diagnostics (Eq. 26 with Eq. 19).

        Args:
            cluster: The cluster (rotor momenta ``h_i = J_Ws Omega_i``).
            gamma: Gimbal angles [rad], shape ``(N,)``.
            tau_ref: Parasitic-compensated moment reference ``M_ref - d`` on the array [N m], body
                axes, shape ``(3,)``.
            t: Time [s] (unused: the law is static).
            state: ``state.gamma_dot`` (measured gimbal rates [rad/s], ``(N,)``), ``state.omega``
                (body angular velocity w.r.t. inertial, body axes [rad/s], ``(3,)``) and
                ``state.omega_dot`` (body angular acceleration [rad/s^2], ``(3,)``); each zero if
                absent (the predicted moment and motor torques depend on them).

        Returns:
            :class:`Steering` with ``rates`` [rad/s] ``(N,)`` and ``diagnostics``: predicted motor
            torques ``u`` [N m] and (linearised, Eq. 16) powers ``p`` [W], ``(N,)``; ``active``
            (0 free, -1 lower, +1 upper bound per gimbal); ``power_bound_relaxed`` (gimbals whose
            power bound was unreachable); ``delta_sat``, ``delta_uns``, ``w_uns``, ``w_sat_inv``;
            ``unconstrained`` (Eq. 26 before the bounds).
        """
        g, tau, _, gd, tm = self._prepare(cluster, gamma, tau_ref, t, state)
        n = cluster.n
        p = self.params
        if self._alpha.shape != (n,):
            raise ShapeError("alpha", f"({n},)", self._alpha.shape)
        Q, r = self._normal_equations(tm, p.w_M * np.eye(3))
        d_sat = float(delta_sat(cluster, g, tau, k_o=p.k_o))
        d_uns = float(delta_uns(cluster, g, tau, k_o=p.k_o))
        # Eq. (23)-(24): escape rates and their weight.
        gd_uns = self._alpha * p.k_uns_tau * float(np.linalg.norm(tau))
        w_uns = math.exp(-(p.k_uns_delta * d_uns + p.k_uns_gamma * float(gd @ gd)))
        # Eq. (27): Lambda = w# (w# (E^T W E + W_uns) + I)^-1 with w# = delta_sat^k2 / k1.
        w_sharp = d_sat**p.k_sat2 / p.k_sat1
        M0 = Q + w_uns * np.eye(n)
        Lam_s = np.linalg.inv(w_sharp * M0 + np.eye(n))  # Lambda / w#
        x_star = w_sharp * (Lam_s @ (r + w_uns * gd_uns))  # Eq. (26)
        lo, hi, relaxed = self._bounds(tm)
        # Eq. (19) with Lambda in place of (E^T W E)^-1; the scale of Lambda cancels.
        x, active = self._constrained(x_star, Lam_s, w_sharp * M0 + np.eye(n), lo, hi)
        return self._result(
            tm,
            x,
            active,
            x_star,
            power_bound_relaxed=relaxed,
            delta_sat=d_sat,
            delta_uns=d_uns,
            w_uns=w_uns,
            w_sat_inv=w_sharp,
        )
