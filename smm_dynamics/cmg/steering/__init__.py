"""Gimbal steering laws: one module per law, all behind :class:`SteeringLaw`.

``law.command(cluster, gamma, tau_ref, t) -> gamma_dot_c`` and ``law.reset()``. ``tau_ref`` is the
gyroscopic moment acting on the array (``J gamma_dot``), base axes [N m]; see
:mod:`smm_dynamics.cmg.steering.base`.
"""

from smm_dynamics.cmg.steering.base import SteeringLaw

__all__ = [
    "SteeringLaw",
]
