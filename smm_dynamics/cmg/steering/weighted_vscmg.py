"""Weighted-pseudoinverse steering of a VSCMG cluster, Antonello et al., Eqs. 51-60 (RW, CMG, VSCMG modes).

With ``x = [gamma_dot; Omega_dot]`` and ``G = [C D]`` from :meth:`VSCMGCluster.control_matrices`
(Eqs. 51-53), the cluster's torque on the spacecraft is ``tau_wh = -G x - tau_gy`` (Eq. 54).
Antonello et al. solve ``x = -G^+ (tau_c + tau_gy)`` (Eq. 57) with the weighted pseudoinverse
``G^+ = W G^T (G W G^T)^-1`` (Eq. 58), ``W = diag(alpha 1_n, beta 1_n)`` (Eq. 59); ``alpha = 0``
is RW mode and ``beta = 0`` CMG mode (Eq. 60).

Sign convention (common to all laws): ``tau_ref`` is the moment acting on the array, here
``G x = -(tau_wh + tau_gy)``; at zero body rate it is the rate of change of the device momentum
``d/dt (A_s I_ws Omega)``, which reduces to ``J gamma_dot`` in CMG mode. So ``x = G^+ tau_ref``,
and Antonello et al.'s ``tau_c`` corresponds to ``tau_ref = -tau_c - tau_gy``
(:meth:`VSCMGCluster.reference_from_base_torque`).
"""

from __future__ import annotations

import numpy as np

from smm_dynamics._checks import finite_array, positive
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.steering.base import (
    Steering,
    SteeringState,
    SteppedLaw,
    solve_small,
    state_vector,
    validate_command_inputs,
)
from smm_dynamics.cmg.vscmg import VSCMGCluster
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = ["MODES", "WeightedVSCMG"]

#: Operating modes: name -> (alpha, beta) of Eq. 60 (``"vscmg"`` uses the given weights).
MODES = {"rw": (0.0, 1.0), "cmg": (1.0, 0.0), "vscmg": None}


class WeightedVSCMG(SteppedLaw):
    """Weighted pseudoinverse VSCMG steering (stateless).

    Args:
        mode: ``"vscmg"`` (weights ``alpha``, ``beta``), ``"cmg"`` (``W_CMG``) or ``"rw"``
            (``W_RW``), Eq. 60.
        alpha: Gimbal-rate weight (VSCMG mode), >= 0.
        beta: Wheel-acceleration weight (VSCMG mode), >= 0; ``alpha + beta > 0``.
        damping: Optional Tikhonov term ``delta`` added to ``G W G^T`` [(N m s)^2] (0: Eq. 58
            exactly).
    """

    name = "weighted_vscmg"

    def __init__(self, mode: str = "vscmg", alpha: float = 1.0, beta: float = 1.0, damping: float = 0.0) -> None:
        if mode not in MODES:
            raise InvalidParameter("mode", mode, f"must be one of {', '.join(MODES)}")
        self.mode = mode
        a = positive("alpha", alpha, allow_zero=True)
        b = positive("beta", beta, allow_zero=True)
        if mode == "vscmg" and a + b == 0.0:
            raise InvalidParameter("alpha", alpha, "alpha and beta cannot both be zero")
        self.alpha, self.beta = (a, b) if MODES[mode] is None else MODES[mode]
        self.damping = positive("damping", damping, allow_zero=True)

    def step(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> Steering:
        """Gimbal rates and wheel accelerations, ``x = G^+ tau_ref`` (Eqs. 57-58).

        Args:
            cluster: A :class:`~smm_dynamics.cmg.vscmg.VSCMGCluster`.
            gamma: Gimbal angles [rad], ``(n,)``.
            tau_ref: Moment reference on the array [N m], base axes, ``(3,)``.
            t: Time [s] (unused).
            state: ``state.wheel_speed`` [rad/s] ``(n,)`` (default the nominal speeds) and
                ``state.omega``, the base angular velocity w.r.t. inertial, base axes [rad/s]
                ``(3,)`` (default 0); other fields unused.

        Returns:
            :class:`Steering` with ``rates`` (``gamma_dot_c`` [rad/s], ``(n,)``) and
            ``wheel_acceleration`` (``Omega_dot_c`` [rad/s^2], ``(n,)``).
        """
        g, tau, _ = validate_command_inputs(cluster, gamma, tau_ref, t, state)
        if not isinstance(cluster, VSCMGCluster):
            raise InvalidParameter("cluster", type(cluster).__name__, "WeightedVSCMG needs a VSCMGCluster")
        n = cluster.n
        Om = state_vector(state, "wheel_speed", n)
        w = state_vector(state, "omega", 3)
        C, D, _ = cluster.control_matrices(g, cluster.wheel_speed if Om is None else Om, w)
        return self.solve(C, D, tau)

    def solve(self, C: np.ndarray, D: np.ndarray, tau_ref: np.ndarray) -> Steering:
        """``x = W G^T (G W G^T)^-1 tau_ref`` for given ``G = [C D]`` (Eqs. 58-59).

        The step of :meth:`step` after :meth:`VSCMGCluster.control_matrices`, for a caller that
        already has ``(C, D)`` (it needs ``tau_gy`` too), so the matrices are computed once.

        Args:
            C: Gimbal columns of ``G`` [N m s], base axes, ``(3, n)``.
            D: Wheel columns of ``G``, ``A_s I_ws`` [kg m^2], base axes, ``(3, n)``.
            tau_ref: Moment reference on the array [N m], base axes, ``(3,)``, finite.

        Returns:
            :class:`Steering` as :meth:`step`.

        Raises:
            InvalidParameter: ``tau_ref`` is not a finite (3,) vector.
            ShapeError: ``C`` and ``D`` are not both ``(3, n)``.
        """
        tau = finite_array("tau_ref", tau_ref, (3,))
        if C.shape != D.shape or C.shape[0] != 3:
            raise ShapeError("C", f"(3, n) and equal to D.shape {D.shape}", C.shape)
        return Steering(*self._solve(C, D, tau))

    def _solve(self, C: np.ndarray, D: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(gamma_dot_c (n,), Omega_dot_c (n,))`` of :meth:`solve` on checked arguments."""
        aC = self.alpha * C
        bD = self.beta * D
        M = C @ aC.T + D @ bD.T  # G W G^T
        if self.damping:
            M.flat[::4] += self.damping
        y, det = solve_small(M, tau)
        if det == 0.0:
            y = np.linalg.lstsq(M, tau, rcond=None)[0]
        return aC.T @ y, bD.T @ y
