"""Models: URDF loading and validation, sidecar metadata, arm mounting, the bundled-model registry."""

from smm_dynamics.model.loader import load, load_string, names
from smm_dynamics.model.mount import mount_arm
from smm_dynamics.model.space_manipulator import ArmJoint, SpaceManipulator
from smm_dynamics.model.urdf import URDFDeviationWarning, parse_urdf

__all__ = [
    "ArmJoint",
    "SpaceManipulator",
    "URDFDeviationWarning",
    "load",
    "load_string",
    "mount_arm",
    "names",
    "parse_urdf",
]
