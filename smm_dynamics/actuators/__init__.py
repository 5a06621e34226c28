"""Actuators on the satellite base: thrusters (mapping, LP allocation, PWM).

See :mod:`smm_dynamics.actuators.thrusters` and ``docs/actuators.md``. Momentum-exchange devices
(CMG, VSCMG, reaction wheels) live in :mod:`smm_dynamics.cmg`.
"""

from smm_dynamics.actuators.thrusters import (
    Allocation,
    AllocationInfeasible,
    PulseWidthModulator,
    ThrusterSet,
    allocate,
    pwm_on_times,
    seed003_thrusters,
    thruster_mapping,
)

__all__ = [
    "Allocation",
    "AllocationInfeasible",
    "PulseWidthModulator",
    "ThrusterSet",
    "allocate",
    "pwm_on_times",
    "seed003_thrusters",
    "thruster_mapping",
]
