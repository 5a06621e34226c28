"""The rigid satellite with single-gimbal CMGs and their gimbal-rate servo (Valk et al. 2018) as a plant.

State (no Pinocchio model): ``x = [rho (3), omega (3), gamma (n), gamma_dot (n), Omega (n)]``:
MRPs of the body w.r.t. inertial, body rate in body axes [rad/s], gimbal angles [rad] and rates
[rad/s], flywheel speeds relative to the gimbals [rad/s]. Input: the held gimbal-rate command
``gamma_dot_c`` (n,) [rad/s]. The right-hand side is :class:`smm_dynamics.cmg.servo.LoopDynamics`
(Valk et al. 2018, Eqs. 6-11 with the servo of Eqs. 16, 56-58); the post-step hook switches to the
MRP shadow set when ``|rho| > 1``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from smm_dynamics.cmg.servo import LoopDynamics

if TYPE_CHECKING:
    from smm_dynamics.cmg.cluster import Cluster
    from smm_dynamics.cmg.plant import SatelliteParameters

__all__ = ["SatellitePlant"]


class SatellitePlant:
    """Plant of :mod:`smm_dynamics.sim.engine` for the SGCMG satellite.

    Args:
        params: Satellite parameters.
        cluster: The CMG array (axes in body axes).
        external_moment: Constant external moment on the body, body axes [N m], (3,).
    """

    model = None

    def __init__(self, params: SatelliteParameters, cluster: Cluster, external_moment: np.ndarray) -> None:
        self.dynamics = LoopDynamics(params, cluster, external_moment)
        self.n = cluster.n
        self.nx = 6 + 3 * cluster.n
        self._memo: tuple[np.ndarray, list[float], np.ndarray, tuple] | None = None

    def outputs(self, x: np.ndarray, u: list[float]) -> tuple:
        """``(M_int_x, M_int_y, M_int_z, M_g (n,), M_h (n,))`` at a sample (Eq. 11, Eqs. 56-57).

        The right-hand side evaluated here is kept and reused by the next step's first stage
        (the same ``x`` and ``u`` objects), so recording costs no extra evaluation.
        """
        dx, extra = self.dynamics.rhs(x.tolist(), u, True)
        self._memo = (x, u, np.array(dx), extra)
        return extra

    def rhs(
        self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: list[float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(empty, x_dot)`` with the held command ``u = gamma_dot_c`` (a list of n floats)."""
        m = self._memo
        if m is not None and m[0] is x and m[1] is u:
            return q, m[2]
        return q, np.array(self.dynamics.rhs(x.tolist(), u)[0])

    def post_step(self, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """MRP shadow switch: ``rho -> -rho / |rho|^2`` when ``|rho| > 1``."""
        s = float(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
        if s > 1.0:
            x = x.copy()
            x[:3] /= -s
        return q, v, x
