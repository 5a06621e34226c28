"""Actuator models on the satellite base: an explicit registry, one kind per module, imported lazily.

Registered kinds (:data:`REGISTRY`, :func:`kinds`, :func:`get`):

* ``thrusters``: :mod:`~smm_dynamics.actuators.thrusters` (mapping, LP firing allocation, PWM) and
  :mod:`~smm_dynamics.actuators.schmitt_trigger` (on/off trigger with hysteresis and valve delays,
  the closed-form limit cycle of a rigid axis).
* ``reaction_wheels``: :mod:`~smm_dynamics.actuators.reaction_wheels` (torque and speed limits,
  viscous + Coulomb friction, the wheel equation, the torque on the base).

A kind's modules are imported on first use: ``actuators.ReactionWheelArray`` (or ``from
smm_dynamics.actuators import ReactionWheelArray``) imports only ``reaction_wheels``; importing the
package imports none of them (the thruster allocation pulls in ``scipy.optimize``). To add a kind,
write its module and add one :class:`ActuatorKind` to :data:`REGISTRY` naming the module and its
public names; nothing else changes. The CMG and VSCMG clusters with their gimbal servo live in
:mod:`smm_dynamics.cmg`. Equations, units and neglected effects: ``docs/actuators.md``.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from types import ModuleType

from smm_dynamics.exceptions import InputError, _UnknownName

__all__ = [
    "REGISTRY",
    "ActuatorKind",
    "Allocation",
    "AllocationInfeasible",
    "LimitCycle",
    "PulseWidthModulator",
    "ReactionWheelArray",
    "SchmittTrigger",
    "ThrusterSet",
    "UnknownActuatorKind",
    "allocate",
    "antonello_thrusters",
    "get",
    "kinds",
    "pwm_on_times",
    "rigid_axis_limit_cycle",
    "thruster_mapping",
]


class UnknownActuatorKind(_UnknownName, InputError):
    """An actuator kind that is not in :data:`REGISTRY`.

    Attributes:
        kind: Name asked for.
        available: Registered kinds.
    """

    what = "actuator kind"

    def __init__(self, kind: str, available: list[str]) -> None:
        self.kind = kind
        super().__init__(kind, available)


@dataclass(frozen=True)
class ActuatorKind:
    """One registered kind of actuator.

    Attributes:
        name: Registry key.
        summary: One line: what the models cover.
        modules: Fully qualified module name -> the public names it defines.
    """

    name: str
    summary: str
    modules: Mapping[str, tuple[str, ...]]

    def load(self) -> tuple[ModuleType, ...]:
        """Import the kind's modules (on first call) and return them in registry order."""
        return tuple(importlib.import_module(m) for m in self.modules)

    @property
    def names(self) -> tuple[str, ...]:
        """Every public name of the kind."""
        return tuple(n for names in self.modules.values() for n in names)


_P = "smm_dynamics.actuators."

#: The actuator kinds, by name (explicit: a kind is listed here or it does not exist).
REGISTRY: dict[str, ActuatorKind] = {
    "thrusters": ActuatorKind(
        "thrusters",
        "on/off jets: mapping, LP firing allocation, PWM, Schmitt trigger with valve delays",
        {
            _P + "thrusters": (
                "Allocation",
                "AllocationInfeasible",
                "PulseWidthModulator",
                "ThrusterSet",
                "allocate",
                "antonello_thrusters",
                "pwm_on_times",
                "thruster_mapping",
            ),
            _P + "schmitt_trigger": ("LimitCycle", "SchmittTrigger", "rigid_axis_limit_cycle"),
        },
    ),
    "reaction_wheels": ActuatorKind(
        "reaction_wheels",
        "fixed-axis wheels: torque and speed limits, viscous + Coulomb friction, wheel equation",
        {_P + "reaction_wheels": ("ReactionWheelArray",)},
    ),
}

_WHERE = {name: module for k in REGISTRY.values() for module, names in k.modules.items() for name in names}


def kinds() -> list[str]:
    """Names of the registered actuator kinds, in registry order."""
    return list(REGISTRY)


def get(kind: str) -> ActuatorKind:
    """The registered :class:`ActuatorKind` called ``kind``.

    Raises:
        UnknownActuatorKind: ``kind`` is not registered (the message lists the kinds that are).
    """
    try:
        return REGISTRY[kind]
    except (KeyError, TypeError):
        raise UnknownActuatorKind(str(kind), kinds()) from None


def __getattr__(name: str) -> object:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'smm_dynamics.actuators' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this hook
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
