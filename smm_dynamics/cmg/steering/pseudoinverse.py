"""Moore-Penrose pseudoinverse steering: ``gamma_dot = J^+ tau_ref``.

``gamma_dot_c = (1/mu) F^T (F F^T)^-1 tau_ref`` (Valk et al. 2018, Eq. 23 with ``z_j = 1``; Berry et al. 2016
Sec. I), the minimum-norm rates that reproduce ``tau_ref`` exactly whenever ``F`` has full row rank.
At (or numerically at) a singularity ``F F^T`` cannot be inverted; the law then returns the true
Moore-Penrose solution ``V S^+ U^T tau / mu`` with singular values below ``rcond * sigma_1`` treated
as zero (least-squares, the singular component of ``tau_ref`` is dropped) -- the rates still grow
without bound as the singularity is approached, which is the point of the other laws.
"""

from __future__ import annotations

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

__all__ = ["Pseudoinverse"]


class Pseudoinverse(SteeringLaw):
    """Moore-Penrose pseudoinverse steering law (stateless).

    Args:
        rcond: Relative singular-value cutoff used only at numerical singularity (``det(F F^T)``
            below ``rcond^2`` times its scale), dimensionless, > 0.
    """

    name = "pseudoinverse"

    def __init__(self, rcond: float = 1e-10) -> None:
        self.rcond = positive("rcond", rcond)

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
        y, det = solve_small(M, tau_m)
        m = M.shape[0]
        scale = sum(M.flat[:: m + 1].tolist()) / m
        if det > (self.rcond**2) * scale**m:
            return (F.T @ y) / mu
        U, S, Vt = np.linalg.svd(F, full_matrices=False)
        keep = S > self.rcond * S[0]
        coef = np.where(keep, (U.T @ tau_m) / np.where(keep, S, 1.0), 0.0)
        return (Vt.T @ coef) / mu
