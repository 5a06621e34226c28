"""smm_dynamics: satellite-mounted manipulators on Pinocchio.

``import smm_dynamics as smm``; the state convention is Pinocchio's (see
:mod:`smm_dynamics.conventions` and ``docs/conventions.md``).
"""

from smm_dynamics import conventions
from smm_dynamics.dynamics import (
    forward_dynamics,
    inverse_dynamics,
    kinetic_energy,
    mass_matrix,
    nonlinear_effects,
)
from smm_dynamics.exceptions import SMMError
from smm_dynamics.model import SpaceManipulator, load, mount_arm
from smm_dynamics.model import names as _model_names
from smm_dynamics.momentum import Momentum, com, ee_pose, momentum

__version__ = "0.1.0"


class _Models:
    """``smm.models``: the bundled-model registry."""

    @staticmethod
    def names() -> list[str]:
        """Names of the bundled models, sorted."""
        return _model_names()


models = _Models()

__all__ = [
    "Momentum",
    "SMMError",
    "SpaceManipulator",
    "__version__",
    "com",
    "conventions",
    "ee_pose",
    "forward_dynamics",
    "inverse_dynamics",
    "kinetic_energy",
    "load",
    "mass_matrix",
    "models",
    "momentum",
    "mount_arm",
    "nonlinear_effects",
]
