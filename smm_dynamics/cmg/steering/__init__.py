"""Gimbal steering laws: one module per law, all behind :class:`SteeringLaw`.

``law.command(cluster, gamma, tau_ref, t, state=None) -> gamma_dot_c``, ``law.step(...) ->
Steering(rates, wheel_acceleration, diagnostics)`` and ``law.reset()``. ``tau_ref`` is the
gyroscopic moment acting on the array (``J gamma_dot``), base axes [N m]; ``state`` an optional
:class:`SteeringState` of measured rates; see :mod:`smm_dynamics.cmg.steering.base`.
"""

from smm_dynamics.cmg.steering.allocation import AllocationParameters, GimbalInertia
from smm_dynamics.cmg.steering.base import Steering, SteeringLaw, SteeringState, SteppedLaw
from smm_dynamics.cmg.steering.dsea import DSEA, DSEAParameters
from smm_dynamics.cmg.steering.dsr import DSR, DSRParameters
from smm_dynamics.cmg.steering.gsr import GeneralizedSingularityRobust
from smm_dynamics.cmg.steering.pseudoinverse import Pseudoinverse
from smm_dynamics.cmg.steering.sda import SingularDirectionAvoidance
from smm_dynamics.cmg.steering.singularity_robust import SingularityRobust
from smm_dynamics.cmg.steering.static_weight import StaticWeight, StaticWeightParameters
from smm_dynamics.cmg.steering.weighted_vscmg import WeightedVSCMG

__all__ = [
    "DSEA",
    "DSR",
    "AllocationParameters",
    "DSEAParameters",
    "DSRParameters",
    "GeneralizedSingularityRobust",
    "GimbalInertia",
    "Pseudoinverse",
    "SingularDirectionAvoidance",
    "SingularityRobust",
    "StaticWeight",
    "StaticWeightParameters",
    "Steering",
    "SteeringLaw",
    "SteeringState",
    "SteppedLaw",
    "WeightedVSCMG",
]
