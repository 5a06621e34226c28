"""Singular direction avoidance (SDA) steering of Ford and Hall (Valk et al. 2018, Eqs. 23, 38-40).

``gamma_dot_c = (1/mu) F^T (F F^T + alpha u_m u_m^T)^-1 tau_ref``: only the component along the
smallest singular direction ``u_m`` is damped (``z_j = 1`` for ``j < m``, ``z_m = sigma_m^2 /
(sigma_m^2 + alpha)``), so the tracking error lies along ``u_m`` alone.

Damping: by default the smooth schedule of Valk et al. 2018, Eq. 40, ``alpha = sigma_min^2 exp(eta
(sigma_min^2 - sigma_m^2))`` (Table 3: ``sigma_min = 0.25``, ``eta = 10``), which makes SDA exactly
the DSEA law with zero secondary rates (Valk et al. 2018, Sec. IV.B). Reading taken: Eq. 40 is applied as
printed at every ``sigma_m`` (it is tiny, not zero, far from singularities: ``alpha ~ 4e-7`` at
``sigma_m = 1.15``). ``damping=lambda`` replaces the schedule by a constant ``alpha = lambda``.
"""

from __future__ import annotations

import math

import numpy as np

from smm_dynamics._checks import positive
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.steering.base import (
    Steering,
    SteeringState,
    SteppedLaw,
    diagnostics,
    normalized_problem,
    validate_command_inputs,
)

__all__ = ["SingularDirectionAvoidance", "filtered_pseudoinverse", "sda_core", "sda_damping"]


def sda_damping(sigma_m: float, sigma_min: float, eta: float) -> float:
    """Damping ``alpha`` of Valk et al. 2018, Eq. 40 for the smallest singular value ``sigma_m`` of ``F``."""
    s2 = sigma_min * sigma_min
    return s2 * math.exp(eta * (s2 - sigma_m * sigma_m))


def sda_core(
    F: np.ndarray, alpha: float | None, sigma_min: float, eta: float
) -> tuple[np.ndarray, np.ndarray, list[float], float]:
    """Eigen-decomposition of ``F F^T`` and the inverse of Eq. 39's filtered matrix.

    Args:
        F: Normalised Jacobian, shape ``(m, n)``.
        alpha: Constant damping, or None for the schedule of Eq. 40.
        sigma_min: Eq. 40 threshold.
        eta: Eq. 40 steepness.

    Returns:
        ``(Minv, V, w, alpha)``: ``Minv = (F F^T + alpha u_m u_m^T)^-1`` shape ``(m, m)``; ``V`` the
        left singular vectors of ``F`` in *ascending* order of singular value (``V[:, 0] = u_m``);
        ``w`` the squared singular values, ascending, as floats; and the damping used.
    """
    wv, V = np.linalg.eigh(F @ F.T)  # ascending eigenvalues of F F^T = sigma^2
    w = [x if x > 0.0 else 0.0 for x in wv.tolist()]
    a = sda_damping(math.sqrt(w[0]), sigma_min, eta) if alpha is None else alpha
    d = [w[0] + a, *w[1:]]
    # (F F^T + a u_m u_m^T)^-1 = U diag(1 / (sigma^2 + a e_m)) U^T. sigma_j > 0 for j < m on the
    # cluster types Valk et al. 2018 consider (rank F >= m - 1, Valk et al. 2018, Sec. II.E); outside them (a
    # custom array whose rank drops by two) the other vanishing directions get the same damping
    # instead of an infinite gain.
    for j in range(1, len(d)):
        if d[j] < 1e-12:
            d[j] += a
    Minv = (V / np.array(d)) @ V.T
    return Minv, V, w, a


def filtered_pseudoinverse(
    F: np.ndarray, alpha: float | None, sigma_min: float, eta: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Filtered right pseudoinverse ``F° = F^T (F F^T + alpha u_m u_m^T)^-1`` (Valk et al. 2018, Eq. 39).

    Args:
        F: Normalised Jacobian, shape ``(m, n)``.
        alpha: Constant damping, or None for the schedule of Eq. 40.
        sigma_min: Eq. 40 threshold.
        eta: Eq. 40 steepness.

    Returns:
        ``(F_filtered (n, m), U (m, m), sigma (m,), alpha)`` with ``U`` the left singular vectors
        and ``sigma`` the singular values of ``F`` in descending order (``U[:, -1] = u_m``).
    """
    Minv, V, w, a = sda_core(F, alpha, sigma_min, eta)
    return F.T @ Minv, V[:, ::-1], np.sqrt(np.array(w[::-1])), a


class SingularDirectionAvoidance(SteppedLaw):
    """SDA steering law (stateless).

    Args:
        sigma_min: Singular value below which damping grows (Eq. 40), dimensionless, > 0.
        eta: Steepness of the Eq. 40 schedule, > 0.
        damping: Constant ``alpha`` >= 0 instead of the schedule (None: use Eq. 40).
    """

    name = "sda"

    def __init__(self, sigma_min: float = 0.25, eta: float = 10.0, damping: float | None = None) -> None:
        self.sigma_min = positive("sigma_min", sigma_min)
        self.eta = positive("eta", eta)
        self.damping = None if damping is None else positive("damping", damping, allow_zero=True)

    def step(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> Steering:
        """Rates and damping of one call; arguments as :meth:`SteeringLaw.command` (``state`` unused).

        Returns:
            :class:`Steering` with ``rates`` [rad/s] ``(n,)`` and ``diagnostics["alpha"]``, the
            damping used (Eq. 40, or the constant ``damping``).
        """
        g, tau, _ = validate_command_inputs(cluster, gamma, tau_ref, t, state)
        F, tau_m, mu = normalized_problem(cluster, g, tau)
        Minv, _, _, a = sda_core(F, self.damping, self.sigma_min, self.eta)
        return Steering((F.T @ (Minv @ tau_m)) / mu, None, diagnostics(alpha=a))
