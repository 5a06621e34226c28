"""smm_dynamics: satellite-mounted manipulators on Pinocchio.

``import smm_dynamics as smm``; the state convention is Pinocchio's (see
:mod:`smm_dynamics.conventions` and ``docs/conventions.md``). Subpackages:
``smm.models``, ``smm.conventions``, ``smm.jacobians``, ``smm.singularity``,
``smm.cmg``, ``smm.actuators``, ``smm.control``, ``smm.sim``, ``smm.scenarios``;
``smm.workspace_map`` for PDW maps.
"""

from smm_dynamics import cmg, control, conventions, jacobians, scenarios, sim, singularity
from smm_dynamics.dynamics import (
    forward_dynamics,
    inverse_dynamics,
    kinetic_energy,
    mass_matrix,
    nonlinear_effects,
)
from smm_dynamics.exceptions import SMMError
from smm_dynamics.jacobians import (
    attitude_controlled_jacobian,
    base_controlled_jacobian,
    generalized_jacobian,
    reduced_dynamics,
)
from smm_dynamics.model import SpaceManipulator, load, mount_arm, mount_arms
from smm_dynamics.model import names as _model_names
from smm_dynamics.momentum import Momentum, com, ee_pose, free_floating_velocity, momentum
from smm_dynamics.singularity import dynamic_singularity_measure, find_dynamic_singularities
from smm_dynamics.workspace import WorkspaceMap, workspace_map

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    # heavy subpackages load on first use (actuators pulls in scipy.optimize)
    if name == "actuators":
        import importlib

        return importlib.import_module("smm_dynamics.actuators")
    raise AttributeError(f"module 'smm_dynamics' has no attribute {name!r}")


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
    "WorkspaceMap",
    "__version__",
    "actuators",
    "attitude_controlled_jacobian",
    "base_controlled_jacobian",
    "cmg",
    "com",
    "control",
    "conventions",
    "dynamic_singularity_measure",
    "ee_pose",
    "find_dynamic_singularities",
    "forward_dynamics",
    "free_floating_velocity",
    "generalized_jacobian",
    "inverse_dynamics",
    "jacobians",
    "kinetic_energy",
    "load",
    "mass_matrix",
    "models",
    "momentum",
    "mount_arm",
    "mount_arms",
    "nonlinear_effects",
    "reduced_dynamics",
    "scenarios",
    "sim",
    "singularity",
    "workspace_map",
]
