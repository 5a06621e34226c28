"""``smm.mount_arm``: put a fixed-base arm on a box-shaped satellite base."""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.model.loader import assemble
from smm_dynamics.model.resources import erd_robot, resolve_package_uri
from smm_dynamics.model.space_manipulator import SpaceManipulator
from smm_dynamics.model.urdf import (
    URDFDeviationWarning,
    URDFTree,
    check_mass_properties,
    parse_urdf,
    rpy_to_matrix,
)
from smm_dynamics.model.xml_safe import parse_xml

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


def _positive(name: str, value: Any, unit: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidParameter(name, value, f"must be a number [{unit}]") from None
    if not np.isfinite(x) or x <= 0:
        raise InvalidParameter(name, value, f"must be finite and > 0 {unit}")
    return x


def _base_inertia(value: Any, mass: float) -> np.ndarray:
    try:
        inertia = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter("base_inertia", value, "must be numbers [kg m^2]") from None
    if inertia.shape == (3,):
        inertia = np.diag(inertia)
    if inertia.shape != (3, 3):
        raise ShapeError("base_inertia", "(3,) or (3, 3)", inertia.shape)
    if not np.all(np.isfinite(inertia)):
        raise InvalidParameter("base_inertia", inertia.tolist(), "must be finite")
    if np.abs(inertia - inertia.T).max() > 1e-12 * max(np.abs(inertia).max(), 1.0):
        raise InvalidParameter("base_inertia", inertia.tolist(), "must be symmetric")
    check_mass_properties(BASE_LINK, mass, inertia)
    return inertia


def _fixed_subtree_com(tree: URDFTree, link: str, placement: pin.SE3, base_mass: float) -> np.ndarray:
    """CoM, in box axes, of the box (mass ``base_mass`` at its centre) and the links fixed to ``link``.

    ``placement`` is the pose of ``link`` in box axes; only ``fixed`` joints are followed.
    """
    total, moment = base_mass, np.zeros(3)
    stack = [(link, placement)]
    while stack:
        ln, M = stack.pop()
        spec = tree.links[ln].inertial
        if spec is not None:
            total += spec.mass
            moment += spec.mass * M.act(np.asarray(spec.com, dtype=float))
        for jn in tree.child_joints[ln]:
            js = tree.joints[jn]
            if js.type == "fixed":
                stack.append((js.child, M * pin.SE3(js.rotation, js.translation)))
    return moment / total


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
        mount_position: Arm root-link origin relative to the box centre, box axes [m],
            shape (3,). Default: top-face centre of a 1 m cube. The base frame itself
            is put at the CoM of the base body (box plus the arm links fixed to it),
            which is offset from the box centre by ``metadata["mount"]["base_frame_offset"]``.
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
    mass = _positive("base_mass", base_mass, "kg")
    if np.ndim(base_size) == 0:
        size = np.full(3, _positive("base_size", base_size, "m"))
    else:
        size = _vec3("base_size", base_size)
        if np.any(size <= 0):
            raise InvalidParameter("base_size", size.tolist(), "edges must be > 0 m")
    if base_inertia is None:
        inertia = box_inertia(mass, size)
    else:
        inertia = _base_inertia(base_inertia, mass)
    pos = _vec3("mount_position", mount_position)
    rpy = _vec3("mount_rpy", mount_rpy)

    data = path.read_bytes()
    arm_tree = parse_urdf(data, source=str(path), strict=strict)  # warns once about deviations
    root_el = parse_xml(data, str(path))
    for mesh in root_el.iter("mesh"):
        fn = mesh.get("filename")
        if fn:
            mesh.set("filename", resolve_package_uri(fn, near=path.parent))
    # The base body is the box plus every arm link rigidly fixed to it (the arm's root
    # link): put the base frame at the CoM of that rigid body (the convention of every bundled model).
    c = _fixed_subtree_com(arm_tree, arm_tree.root, pin.SE3(rpy_to_matrix(rpy), pos), mass)
    base = ET.Element("link", name=BASE_LINK)
    inert = ET.SubElement(base, "inertial")
    ET.SubElement(inert, "origin", xyz=_fmt(-c), rpy="0 0 0")
    ET.SubElement(inert, "mass", value=repr(mass))
    keys = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2), "izz": (2, 2)}
    ET.SubElement(inert, "inertia", **{k: repr(float(inertia[i, j])) for k, (i, j) in keys.items()})
    vis = ET.SubElement(base, "visual")
    ET.SubElement(vis, "origin", xyz=_fmt(-c), rpy="0 0 0")
    geo = ET.SubElement(vis, "geometry")
    ET.SubElement(geo, "box", size=_fmt(size))
    joint = ET.Element("joint", name=MOUNT_JOINT, type="fixed")
    ET.SubElement(joint, "origin", xyz=_fmt(pos - c), rpy=_fmt(rpy))
    ET.SubElement(joint, "parent", link=BASE_LINK)
    ET.SubElement(joint, "child", link=arm_tree.root)
    root_el.insert(0, joint)
    root_el.insert(0, base)
    model_name = name or f"{label}_on_satellite"
    root_el.set("name", model_name)
    xml = ET.tostring(root_el, encoding="unicode")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", URDFDeviationWarning)  # already reported for the arm file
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
                "base_frame_offset": c.tolist(),
                "mount_rpy": rpy.tolist(),
            }
        },
        source=str(path),
    )


def mount_from_sidecar(
    name: str,
    sidecar: Mapping[str, Any],
    *,
    ee_frame: str | None = None,
    strict: bool = False,
    keep_off_chain_joints: bool | None = None,
) -> SpaceManipulator:
    """Build a bundled mounted model from its sidecar's ``[mount]`` table (arguments override it)."""
    m = dict(sidecar["mount"])
    model_meta = sidecar.get("model", {})
    keep = model_meta.get("keep_off_chain_joints", False) if keep_off_chain_joints is None else keep_off_chain_joints
    return mount_arm(
        m.pop("arm"),
        name=name,
        ee_frame=ee_frame or m.pop("ee_frame", None) or model_meta.get("ee_frame"),
        strict=strict,
        keep_off_chain_joints=bool(keep),
        cmg_spec=sidecar.get("cmg"),
        **{k: v for k, v in m.items() if k != "ee_frame"},
    )
