"""Static-weight torque control allocation with Wie's weight modulation (Berry et al. 2016, Eqs. 12, 18-20).

The comparison law of Berry et al. 2016, Sec. V-A, on the cost terms and motor bounds of
:class:`~smm_dynamics.cmg.steering.allocation.AllocationLaw`. Table I gives ``omega_eps = 100 Hz``
for Wie's modulation; we use ``2 pi 100 rad/s``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from smm_dynamics._checks import finite_array, positive_fields
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.measures import delta_uns
from smm_dynamics.cmg.steering.allocation import AllocationLaw, AllocationParameters, GimbalInertia
from smm_dynamics.cmg.steering.base import Steering, SteeringState

__all__ = ["StaticWeight", "StaticWeightParameters"]


@dataclass(frozen=True)
class StaticWeightParameters(AllocationParameters):
    """Parameters of :class:`StaticWeight`: those of :class:`AllocationParameters` and Wie's modulation.

    Attributes:
        omega_eps: Modulation frequency [rad/s], >= 0 (Table I: 100 Hz, read as ``2 pi 100 rad/s``).
        phases: ``phi_1..3`` [rad], shape ``(3,)``.
        eps_scale: ``eps0 = eps_max exp(-eps_scale delta_uns)``, >= 0.
        eps_max: Amplitude of the modulation at the singularity (paper: 1), >= 0.
        k_o: Regularisation of the orthogonality index [N^2 m^2], >= 0.

    Raises:
        InvalidParameter: A field outside its range. ShapeError: ``phases`` not of shape (3,).
    """

    omega_eps: float = 2.0 * math.pi * 100.0
    phases: Sequence[float] = (2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0, 2.0 * math.pi)
    eps_scale: float = 1e4
    eps_max: float = 1.0
    k_o: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        positive_fields(self, omega_eps=True, eps_scale=True, eps_max=True, k_o=True)
        object.__setattr__(self, "phases", tuple(finite_array("phases", self.phases, (3,)).tolist()))


class StaticWeight(AllocationLaw):
    """Static-weight allocation with Wie's moment-weight modulation (Berry et al. 2016, Eqs. 12, 18, 20).

    The comparison law of Berry et al. 2016, Sec. V-A: Eq. (18) with
    ``W_M = w_M [[1, e3, e2], [e3, 1, e1], [e2, e1, 1]]^-1``, ``e_i = eps0 sin(omega_eps t + phi_i)``,
    ``phi_i = i 2 pi / 3`` and ``eps0 = exp(-eps_scale delta_uns)`` (perturbation only near
    unsaturated aligned singularities), and the same motor bounds (Eq. 19).

    With ``eps0`` up to 1 (the paper's choice) the bracket of Eq. (20) is indefinite when the
    three ``e_i`` approach +-1 together (``det = 1 + 2 e1 e2 e3 - sum e_i^2``); then Eq. (18) is
    applied as written (its stationary point) and the bounded candidate of Eq. (19) with the least
    value of that (indefinite) cost is taken. In the fall scenario this happens at 3 of 300
    samples, all in the first 10 ms. With the three-phase ``e_i``, ``eps_max < 0.7`` keeps ``W_M``
    positive definite.

    Args:
        inertia: Gimbal-assembly inertias.
        params: :class:`StaticWeightParameters` (default: Table I values).
    """

    name = "sw"
    params_type = StaticWeightParameters
    params: StaticWeightParameters

    def __init__(self, inertia: GimbalInertia, params: StaticWeightParameters | None = None) -> None:
        super().__init__(inertia, params)
        self._phases = np.array(self.params.phases)

    def step(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> Steering:
        """Reference gimbal rates [rad/s] ``(N,)`` and diagnostics; arguments as :meth:`DSR.step`.

        Returns:
            :class:`Steering`; ``diagnostics`` as :meth:`DSR.step` with ``delta_uns`` and ``eps0``
            (modulation amplitude) in place of the DSR measures.
        """
        g, tau, tf, _, tm = self._prepare(cluster, gamma, tau_ref, t, state)
        p = self.params
        d_uns = float(delta_uns(cluster, g, tau, k_o=p.k_o))
        eps0 = p.eps_max * math.exp(-p.eps_scale * d_uns)
        e1, e2, e3 = eps0 * np.sin(p.omega_eps * tf + self._phases)
        W_M = p.w_M * np.linalg.inv(np.array([[1.0, e3, e2], [e3, 1.0, e1], [e2, e1, 1.0]]))
        Q, r = self._normal_equations(tm, W_M)
        Q_inv = np.linalg.inv(Q)
        x_star = Q_inv @ r  # Eq. (18)
        lo, hi, relaxed = self._bounds(tm)
        x, active = self._constrained(x_star, Q_inv, Q, lo, hi)
        return self._result(tm, x, active, x_star, power_bound_relaxed=relaxed, delta_uns=d_uns, eps0=eps0)
