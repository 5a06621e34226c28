"""RBTC driving the CMG cluster (Titus 1998 Sec. 6.3.1): why the reduced-base-torque law does not suit CMGs.

The Chapter 5 RBTC (Eqs. 236-238, ``k`` of Eq. 249) with the base couple produced by the CMG cluster
of ``titus_elbow`` instead of thrusters: ``s_c = q_dot_1 + k q_dot_2``,
``k = sigma_min(J2_hat) / max sigma_min(J2_hat)``. The text: RBTC "tends to lower base torque for
maneuvers in an integral sense, [but] does not generally lower peak base torque requirements. In
fact, the peak torque requirement is frequently higher than that demanded by the basic controller",
and CMG singularities follow the peak, so "RBTC is not a reliable means of avoiding CMG
singularities".

Normaliser: the maximum over the joint box of the model (revolute joints over one period,
:func:`smm_dynamics.jacobians.task_priority_normaliser`); the collision-free domain of the planar
case (:mod:`smm_dynamics.scenarios.titus1998_rbtc`) has no counterpart for the spatial elbow arm here.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from smm_dynamics.control.cmg_smm import CMGController, cluster_singularity
from smm_dynamics.jacobians import task_priority, task_priority_normaliser, task_priority_rates
from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["RBTCCMGController"]


class RBTCCMGController(CMGController):
    """:class:`~smm_dynamics.control.cmg_smm.CMGController` whose rate law is the RBTC of Eq. 237.

    Args:
        robot: A spatial SpaceManipulator with a three-CMG cluster (``titus_elbow``).
        reference: ``reference(t) -> (r_d, r_dot_d)``, world axes (3,) [m], [m/s].
        normaliser: ``max sigma_min(J2_hat)`` of Eq. 249; default computed once.
        **kwargs: ``K1``, ``K2``, ``feedforward`` of :class:`CMGController` (``law`` is ``"basic"``:
            its ``k1 = 1, k2 = 0`` are replaced by ``k1 = 1, k2 = k``).
    """

    def __init__(self, robot: SpaceManipulator, reference: Any, *, normaliser: float | None = None, **kwargs: Any):
        super().__init__(robot, reference, law="basic", **kwargs)
        self.normaliser = task_priority_normaliser(robot) if normaliser is None else float(normaliser)

    def rates_command(self, t: float, q: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """``s_c = q_dot_1 + k q_dot_2`` (Eq. 237) and the record (``r``, ``r_d``, ``d``, ``c``, ``k1``, ``k2 = k``)."""
        r_d, r_dot_d = self.reference(t)
        pin.framesForwardKinematics(self.robot.model, self.data, q)
        r = self.data.oMf[self.robot.ee_frame_id].translation.copy()
        r_dot_c = r_dot_d + self.K1 * (r_d - r)
        tp = task_priority(self.robot, q, normaliser=self.normaliser, data=self.data)
        rates = task_priority_rates(tp, r_dot_c)
        info = {"r": r, "r_d": np.asarray(r_d, dtype=float), "d": cluster_singularity(self.cluster, gamma)}
        info.update(c=float("nan"), k1=1.0, k2=float(tp.k))
        return rates.q_dot, info
