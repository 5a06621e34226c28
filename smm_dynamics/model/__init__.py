"""Models: URDF loading and validation, sidecar metadata, arm mounting, the bundled-model registry."""

from smm_dynamics.model.loader import load, load_string, names
from smm_dynamics.model.mount import ArmMount, SatelliteBase, mount_arm, mount_arms
from smm_dynamics.model.space_manipulator import ArmJoint, SpaceManipulator
from smm_dynamics.model.urdf import URDFDeviationWarning, parse_urdf

__all__ = [
    "ArmJoint",
    "ArmMount",
    "SatelliteBase",
    "SpaceManipulator",
    "URDFDeviationWarning",
    "load",
    "load_string",
    "mount_arm",
    "mount_arms",
    "names",
    "parse_urdf",
]
