"""Singularity-robust (SR) inverse steering of Nakamura and Hanafusa (Titus 1998, App. D.1).

``gamma_dot_c = (1/mu) F^T (F F^T + k I)^-1 tau_ref``, i.e. ``V S* U^T tau / mu`` with
``S*_j = sigma_j / (sigma_j^2 + k)`` (Titus 1998, Eqs. 329-330; ``z_j = sigma_j^2 / (sigma_j^2 + k)`` in
Valk et al. 2018, Eq. 23). Every singular direction is damped; ``||gamma_dot_c|| <= ||tau|| / (2 mu sqrt(k))``.

Damping schedule: Titus 1998 uses a constant scale factor ``k = 0.01``
(``manipulability_threshold=None``, default). With ``manipulability_threshold = w0`` the original
Nakamura-Hanafusa schedule is used instead: ``k = damping (1 - w / w0)^2`` for ``w < w0`` and 0
otherwise, ``w = sqrt(det(F F^T))`` (then the law is exact away from singularities). ``k`` is
dimensionless because the law works on the normalised ``F = J / mu``: in physical units it is
``J^T (J J^T + k mu^2 I)^-1``.
"""

from __future__ import annotations

import math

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

__all__ = ["SingularityRobust"]


class SingularityRobust(SteeringLaw):
    """SR-inverse steering law (stateless).

    Args:
        damping: Scale factor ``k`` (or ``k0`` of the schedule), dimensionless, > 0; Titus 1998
            App. D.1 uses 0.01.
        manipulability_threshold: ``w0`` of the Nakamura-Hanafusa schedule, or None for constant
            damping.
    """

    name = "singularity_robust"

    def __init__(self, damping: float = 0.01, manipulability_threshold: float | None = None) -> None:
        self.damping = positive("damping", damping)
        self.manipulability_threshold = (
            None if manipulability_threshold is None else positive("manipulability_threshold", manipulability_threshold)
        )

    def damping_at(self, F: np.ndarray) -> float:
        """The damping ``k`` used for the normalised Jacobian ``F`` (shape ``(m, n)``)."""
        if self.manipulability_threshold is None:
            return self.damping
        w = math.sqrt(max(float(np.linalg.det(F @ F.T)), 0.0))
        w0 = self.manipulability_threshold
        return self.damping * (1.0 - w / w0) ** 2 if w < w0 else 0.0

    def command(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> np.ndarray:
        """Commanded gimbal rates [rad/s], shape ``(n,)``; see :meth:`SteeringLaw.command` (``state`` unused)."""
        g, tau, _ = validate_command_inputs(cluster, gamma, tau_ref, t, state)
        F, tau_m, mu = normalized_problem(cluster, g, tau)
        M = F @ F.T
        k = self.damping_at(F)
        if k > 0.0:
            M.flat[:: M.shape[0] + 1] += k
        y, det = solve_small(M, tau_m)
        if det == 0.0 or not np.all(np.isfinite(y)):  # only reachable with the schedule, w >= w0
            y = np.linalg.lstsq(M, tau_m, rcond=None)[0]
        return (F.T @ y) / mu
