"""``smm.mount_arm``: put a fixed-base arm on a box-shaped satellite base."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.model.loader import assemble
from smm_dynamics.model.resources import erd_robot, resolve_package_uri
from smm_dynamics.model.space_manipulator import SpaceManipulator
from smm_dynamics.model.urdf import _parse_xml, parse_urdf

__all__ = ["BASE_LINK", "MOUNT_JOINT", "box_inertia", "mount_arm", "mount_from_sidecar"]

#: Name of the satellite base link added by :func:`mount_arm`.
BASE_LINK = "satellite_base"
#: Name of the fixed joint between the base and the arm's root link.
MOUNT_JOINT = "satellite_mount"


def box_inertia(mass: float, size: Sequence[float]) -> np.ndarray:
    """Rotational inertia of a uniform box about its centre, in box axes.

    Args:
        mass: Mass [kg].
        size: Edge lengths ``(a, b, c)`` along x, y, z [m].

    Returns:
        ``diag(m (b^2 + c^2) / 12, m (a^2 + c^2) / 12, m (a^2 + b^2) / 12)`` [kg m^2], shape (3, 3).
    """
    a, b, c = (float(s) for s in size)
    return float(mass) / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def _vec3(name: str, value: Any) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (3,):
        raise ShapeError(name, "(3,)", v.shape)
    if not np.all(np.isfinite(v)):
        raise InvalidParameter(name, v.tolist(), "must be finite")
    return v


def _fmt(v: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in v)


def mount_arm(
    arm: str | os.PathLike[str],
    *,
    base_mass: float,
    base_inertia: Any = None,
    base_size: float | Sequence[float] = 1.0,
    mount_position: Sequence[float] = (0.0, 0.0, 0.5),
    mount_rpy: Sequence[float] = (0.0, 0.0, 0.0),
    ee_frame: str | None = None,
    name: str | None = None,
    keep_off_chain_joints: bool = False,
    strict: bool = False,
    cmg_spec: Mapping[str, Any] | None = None,
) -> SpaceManipulator:
    """Mount a fixed-base arm on a box-shaped satellite base with a free-flyer root.

    The base frame is at the centre (and centre of mass) of the box, axes along
    its edges. The arm's root link frame is placed at ``mount_position`` with
    orientation ``mount_rpy`` in base axes. Mesh URIs ``package://...`` are
    resolved to absolute paths.

    Args:
        arm: example-robot-data robot name (``"ur5"``, ``"panda"``, or any URDF stem
            under its ``robots/*/urdf/``) or a URDF path.
        base_mass: Base mass [kg], > 0.
        base_inertia: Base inertia about its centre, base axes [kg m^2], (3,) diagonal
            or (3, 3); default: uniform box of ``base_size``.
        base_size: Box edges [m]: a scalar (cube) or ``(a, b, c)``.
        mount_position: Arm root-link origin in base axes [m], shape (3,). Default:
            top-face centre of a 1 m cube.
        mount_rpy: Arm root-link orientation, URDF roll-pitch-yaw [rad], shape (3,).
        ee_frame: End-effector frame; default: the robot's known tool frame, else
            the unique deepest leaf link.
        name: Model name; default ``"<arm>_on_satellite"``.
        keep_off_chain_joints: Keep joints off the base-to-end-effector chain
            (e.g. the Panda's fingers) as arm joints instead of locking them.
        strict: Reject deviations from urdfdom's rules in the arm URDF.
        cmg_spec: Optional ``[cmg]`` table declaring a CMG cluster on the base.

    Returns:
        The mounted SMM.

    Raises:
        InvalidParameter: Non-positive mass or size, non-finite values.
        ShapeError: Wrong vector shapes.
        UnknownModel: Unknown example-robot-data robot.
    """
    arm_text = os.fspath(arm)
    if Path(arm_text).is_file():
        path, default_ee = Path(arm_text), None
        label = Path(arm_text).stem
    else:
        path, default_ee = erd_robot(arm_text)
        label = arm_text
    mass = float(base_mass)
    if not np.isfinite(mass) or mass <= 0:
        raise InvalidParameter("base_mass", base_mass, "must be finite and > 0 kg")
    size = np.full(3, float(base_size)) if np.ndim(base_size) == 0 else _vec3("base_size", base_size)
    if np.any(size <= 0) or not np.all(np.isfinite(size)):
        raise InvalidParameter("base_size", size.tolist(), "edges must be finite and > 0 m")
    if base_inertia is None:
        inertia = box_inertia(mass, size)
    else:
        inertia = np.asarray(base_inertia, dtype=float)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        if inertia.shape != (3, 3):
            raise ShapeError("base_inertia", "(3,) or (3, 3)", inertia.shape)
    pos = _vec3("mount_position", mount_position)
    rpy = _vec3("mount_rpy", mount_rpy)

    data = path.read_bytes()
    arm_tree = parse_urdf(data, source=str(path), strict=strict)
    root_el = _parse_xml(data, str(path))
    for mesh in root_el.iter("mesh"):
        fn = mesh.get("filename")
        if fn:
            mesh.set("filename", resolve_package_uri(fn, near=path.parent))
    base = ET.Element("link", name=BASE_LINK)
    inert = ET.SubElement(base, "inertial")
    ET.SubElement(inert, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inert, "mass", value=repr(mass))
    keys = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2), "izz": (2, 2)}
    ET.SubElement(inert, "inertia", **{k: repr(float(inertia[i, j])) for k, (i, j) in keys.items()})
    vis = ET.SubElement(base, "visual")
    geo = ET.SubElement(vis, "geometry")
    ET.SubElement(geo, "box", size=_fmt(size))
    joint = ET.Element("joint", name=MOUNT_JOINT, type="fixed")
    ET.SubElement(joint, "origin", xyz=_fmt(pos), rpy=_fmt(rpy))
    ET.SubElement(joint, "parent", link=BASE_LINK)
    ET.SubElement(joint, "child", link=arm_tree.root)
    root_el.insert(0, joint)
    root_el.insert(0, base)
    model_name = name or f"{label}_on_satellite"
    root_el.set("name", model_name)
    xml = ET.tostring(root_el, encoding="unicode")
    tree = parse_urdf(xml, source=f"{path} mounted on {BASE_LINK}", strict=strict)
    return assemble(
        tree,
        name=model_name,
        root="free-flyer",
        ee_frame=ee_frame or default_ee,
        keep_off_chain_joints=keep_off_chain_joints,
        cmg_spec=cmg_spec,
        metadata={
            "mount": {
                "arm": arm_text,
                "base_mass": mass,
                "base_size": size.tolist(),
                "base_inertia": inertia.tolist(),
                "mount_position": pos.tolist(),
                "mount_rpy": rpy.tolist(),
            }
        },
        source=str(path),
    )


def mount_from_sidecar(
    name: str, sidecar: Mapping[str, Any], *, ee_frame: str | None = None, strict: bool = False
) -> SpaceManipulator:
    """Build a bundled mounted model from its sidecar's ``[mount]`` table."""
    m = dict(sidecar["mount"])
    model_meta = sidecar.get("model", {})
    return mount_arm(
        m.pop("arm"),
        name=name,
        ee_frame=ee_frame or m.pop("ee_frame", None) or model_meta.get("ee_frame"),
        strict=strict,
        keep_off_chain_joints=bool(model_meta.get("keep_off_chain_joints", False)),
        cmg_spec=sidecar.get("cmg"),
        **{k: v for k, v in m.items() if k != "ee_frame"},
    )
