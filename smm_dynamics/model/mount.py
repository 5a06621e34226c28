"""``smm.mount_arm`` and ``smm.mount_arms``: put one or several fixed-base arms on a box-shaped satellite base."""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics._checks import _brief, numbers, positive, vec3
from smm_dynamics.exceptions import AmbiguousEndEffector, InvalidModel, InvalidParameter, MalformedURDF, ShapeError
from smm_dynamics.model.bounds import MAX_ANGLE, MAX_INERTIA, MAX_LENGTH, MAX_MASS
from smm_dynamics.model.loader import Assembly, assemble, ee_candidates, read_urdf_bytes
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

__all__ = [
    "BASE_LINK",
    "MOUNT_JOINT",
    "ArmMount",
    "SatelliteBase",
    "box_inertia",
    "mount_arm",
    "mount_arms",
    "mount_from_sidecar",
]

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


def _base_inertia(value: npt.ArrayLike, mass: float) -> np.ndarray:
    inertia = numbers("base_inertia", value)
    if inertia.shape == (3,):
        inertia = np.diag(inertia)
    if inertia.shape != (3, 3):
        raise ShapeError("base_inertia", "(3,) or (3, 3)", inertia.shape)
    if not np.all(np.isfinite(inertia)) or np.abs(inertia).max() > MAX_INERTIA:
        raise InvalidParameter("base_inertia", inertia.tolist(), f"must be finite and within +-{MAX_INERTIA:g} kg m^2")
    if np.abs(inertia - inertia.T).max() > 1e-12 * max(np.abs(inertia).max(), 1.0):
        raise InvalidParameter("base_inertia", inertia.tolist(), "must be symmetric")
    check_mass_properties(BASE_LINK, mass, inertia)
    return inertia


def _fixed_subtree_com(parts: Sequence[tuple[URDFTree, pin.SE3]], base_mass: float) -> np.ndarray:
    """CoM, in box axes, of the box (mass ``base_mass`` at its centre) and the arm links fixed to it.

    ``parts`` holds each arm's tree and the pose of its root link in box axes; from
    each root only ``fixed`` joints are followed.
    """
    total, moment = base_mass, np.zeros(3)
    stack = [(tree, tree.root, M) for tree, M in parts]
    while stack:
        tree, ln, M = stack.pop()
        spec = tree.links[ln].inertial
        if spec is not None:
            total += spec.mass
            moment += spec.mass * M.act(np.asarray(spec.com, dtype=float))
        for jn in tree.child_joints[ln]:
            js = tree.joints[jn]
            if js.type == "fixed":
                stack.append((tree, js.child, M * pin.SE3(js.rotation, js.translation)))
    return moment / total


def _fmt(v: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in v)


@dataclass(frozen=True)
class SatelliteBase:
    """The box-shaped satellite base of :func:`mount_arms`.

    Attributes:
        mass: Base mass [kg], > 0.
        size: Box edges [m]: a scalar (cube) or ``(a, b, c)``.
        inertia: Base inertia about the box centre, box axes [kg m^2], (3,) diagonal
            or (3, 3); None: a uniform box of ``size``.
    """

    mass: float
    size: float | Sequence[float] = 1.0
    inertia: Any = None


@dataclass(frozen=True)
class ArmMount:
    """One arm of :func:`mount_arms` and where it sits on the base.

    Attributes:
        arm: example-robot-data robot name (``"ur5"``, ...) or a URDF path.
        position: Arm root-link origin relative to the box centre, box axes [m], shape (3,).
        rpy: Arm root-link orientation in box axes, URDF roll-pitch-yaw [rad], shape (3,).
        ee_frame: End-effector frame in the arm's own names (before the prefix); None:
            the robot's known tool frame, else the leaf of its longest chain.
        prefix: Prepended to every link, joint and material name of this arm
            (needed when two arms share names, e.g. two UR5s).
    """

    arm: str
    position: Sequence[float] = (0.0, 0.0, 0.5)
    rpy: Sequence[float] = (0.0, 0.0, 0.0)
    ee_frame: str | None = None
    prefix: str = ""


def _base_params(base: SatelliteBase) -> tuple[float, np.ndarray, np.ndarray]:
    """Checked base mass [kg], edges (3,) [m] and inertia about the box centre (3, 3) [kg m^2]."""
    mass = positive("base_mass", base.mass, bound=MAX_MASS, unit="kg")
    if np.ndim(base.size) == 0:
        size = np.full(3, positive("base_size", base.size, bound=MAX_LENGTH, unit="m"))
    else:
        size = vec3("base_size", base.size, bound=MAX_LENGTH)
        if np.any(size <= 0):
            raise InvalidParameter("base_size", size.tolist(), "edges must be > 0 m")
    inertia = box_inertia(mass, size) if base.inertia is None else _base_inertia(base.inertia, mass)
    return mass, size, inertia


def _prefixed(root_el: ET.Element, prefix: str) -> None:
    """Prepend ``prefix`` to every link, joint and material name of a ``<robot>`` element, in place."""
    if not prefix:
        return
    for el in root_el.iter():
        if el.tag in ("link", "joint", "material") and el.get("name") is not None:
            el.set("name", prefix + el.get("name"))
        elif el.tag in ("parent", "child") and el.get("link") is not None:
            el.set("link", prefix + el.get("link"))
        elif el.tag == "mimic" and el.get("joint") is not None:
            el.set("joint", prefix + el.get("joint"))


def _read_arm(spec: ArmMount, strict: bool) -> tuple[ET.Element, URDFTree, str, str]:
    """The arm's ``<robot>`` element (meshes resolved, names prefixed), its tree, a label and its end effector."""
    arm_text = os.fspath(spec.arm)
    if Path(arm_text).is_file():
        path, default_ee, label = Path(arm_text), None, Path(arm_text).stem
    else:
        path, default_ee = erd_robot(arm_text)
        label = arm_text
    data = read_urdf_bytes(path)
    parse_urdf(data, source=str(path), strict=strict)  # validates and warns once about deviations
    root_el = parse_xml(data, str(path))
    for mesh in root_el.iter("mesh"):
        fn = mesh.get("filename")
        if fn:
            mesh.set("filename", resolve_package_uri(fn, near=path.parent))
    _prefixed(root_el, spec.prefix)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", URDFDeviationWarning)  # already reported
        tree = parse_urdf(_serialize(root_el, str(path)), source=str(path), strict=strict)
    ee = spec.ee_frame or default_ee
    if ee is None:
        best = ee_candidates(tree)
        if len(best) != 1:
            raise AmbiguousEndEffector(str(path), best)
        return root_el, tree, label, best[0]
    return root_el, tree, label, spec.prefix + ee


def _as_arm(spec: ArmMount | Mapping[str, Any], i: int, n: int, label: str | None = None) -> ArmMount:
    """Arm ``i`` of ``n`` as a checked :class:`ArmMount`; errors name ``label`` (default ``arms[i]``)."""
    label = f"arms[{i}]" if label is None else label
    if isinstance(spec, Mapping):
        unknown = sorted(set(spec) - {"arm", "position", "rpy", "ee_frame", "prefix"})
        if unknown or "arm" not in spec:
            raise InvalidParameter(label, dict(spec), "needs 'arm'; allowed keys: arm, position, rpy, ee_frame, prefix")
        spec = ArmMount(**spec)
    if not isinstance(spec, ArmMount) or not isinstance(spec.arm, (str, os.PathLike)):
        raise InvalidParameter(label, spec, "must be an ArmMount or a mapping with an 'arm' name or path")
    if not isinstance(spec.prefix, str) or (spec.ee_frame is not None and not isinstance(spec.ee_frame, str)):
        raise InvalidParameter(label, spec, "prefix must be a string and ee_frame a string or None")
    if n > 1 and not spec.prefix:
        spec = ArmMount(spec.arm, spec.position, spec.rpy, spec.ee_frame, f"arm{i}_")
    return spec


def mount_arms(
    base: SatelliteBase | Mapping[str, Any],
    arms: Sequence[ArmMount | Mapping[str, Any]],
    *,
    name: str | None = None,
    keep_off_chain_joints: bool = False,
    strict: bool = False,
    cmg_spec: Mapping[str, Any] | None = None,
) -> SpaceManipulator:
    """Mount one or more fixed-base arms on a box-shaped satellite base with a free-flyer root.

    The base body is the box plus every arm link rigidly fixed to it (each arm's
    root link); the base frame is put at the CoM of that body, axes along the box
    edges (``metadata["mount"]["base_frame_offset"]`` is the box centre's offset).
    Arm ``i`` (its names prefixed, by default ``arm{i}_`` when there are several
    arms) hangs off the fixed joint ``{prefix}satellite_mount``. ``robot.ee_frames``
    lists the end effectors in arm order; ``robot.ee_frame`` is the first.

    Args:
        base: A :class:`SatelliteBase`, or a mapping with its fields (``mass``, ``size``, ``inertia``).
        arms: One :class:`ArmMount` (or mapping of its fields) per arm, at least one.
        name: Model name; default ``"<arm>_on_<mass>kg_satellite"``, the arm names joined by
            ``"_"`` (e.g. ``"ur5_ur5_on_800kg_satellite"``), distinct from the bundled models' names.
        keep_off_chain_joints: Keep joints off the base-to-end-effector chains (fingers) as arm joints.
        strict: Reject deviations from urdfdom's rules in the arm URDFs.
        cmg_spec: Optional ``[cmg]`` table declaring a CMG cluster on the base.

    Returns:
        The mounted SMM.

    Raises:
        InvalidParameter: Non-positive mass or size, non-finite values, bad arm specs, clashing names.
        ShapeError: Wrong vector shapes.
        UnknownModel: Unknown example-robot-data robot (the message suggests close names: "franka" -> "panda").
        AmbiguousEndEffector: An arm without ``ee_frame`` whose longest chains tie.
    """
    base = _as_base(base)
    if isinstance(arms, (str, bytes, Mapping, ArmMount)) or not isinstance(arms, Sequence) or not arms:
        raise InvalidParameter("arms", arms, "must be a non-empty list of arm specs")
    specs = [_as_arm(a, i, len(arms)) for i, a in enumerate(arms)]
    return _mount(base, specs, name=name, keep=keep_off_chain_joints, strict=strict, cmg_spec=cmg_spec, single=False)


def _as_base(base: SatelliteBase | Mapping[str, Any] | float) -> SatelliteBase:
    """``base`` as a :class:`SatelliteBase`: as is, from a mapping of its fields, or a number (mass of a 1 m cube)."""
    if isinstance(base, Mapping):
        unknown = sorted(set(base) - {"mass", "size", "inertia"})
        if unknown or "mass" not in base:
            raise InvalidParameter("base", dict(base), "needs 'mass'; allowed keys: mass, size, inertia")
        return SatelliteBase(**base)
    if isinstance(base, (int, float, np.integer, np.floating)) and not isinstance(base, (bool, np.bool_)):
        return SatelliteBase(float(base))
    if not isinstance(base, SatelliteBase):
        raise InvalidParameter("base", base, "must be a SatelliteBase, a mapping of its fields or a base mass [kg]")
    return base


def _mount(
    base: SatelliteBase,
    specs: Sequence[ArmMount],
    *,
    name: str | None,
    keep: bool,
    strict: bool,
    cmg_spec: Mapping[str, Any] | None,
    single: bool,
) -> SpaceManipulator:
    _check_options(name, keep, strict, cmg_spec)
    mass, size, inertia = _base_params(base)
    poses = [
        (vec3("mount_position", a.position, bound=MAX_LENGTH), vec3("mount_rpy", a.rpy, bound=MAX_ANGLE, unit="rad"))
        for a in specs
    ]
    read = [_read_arm(a, strict) for a in specs]
    # base frame at the CoM of the base body: box plus the arm links fixed to it (API.md)
    c = _fixed_subtree_com(
        [(tree, pin.SE3(rpy_to_matrix(r), p)) for (_, tree, _, _), (p, r) in zip(read, poses, strict=True)], mass
    )
    robot_el = ET.Element("robot")
    robot_el.append(_base_link(mass, inertia, size, c))
    _attach_arms(robot_el, read, poses, specs, c)
    labels = [label for _, _, label, _ in read]
    model_name = name or _default_name(labels, mass)
    robot_el.set("name", model_name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", URDFDeviationWarning)  # already reported for the arm files
        tree = parse_urdf(_serialize(robot_el, model_name), source=f"{model_name} (mounted)", strict=strict)
    ees = [ee for _, _, _, ee in read]
    arms_meta = [
        {
            "arm": os.fspath(a.arm),
            "prefix": a.prefix,
            "mount_position": p.tolist(),
            "mount_rpy": r.tolist(),
            "ee_frame": ee,
        }
        for a, (p, r), ee in zip(specs, poses, ees, strict=True)
    ]
    meta: dict[str, Any] = {"base_mass": mass, "base_size": size.tolist(), "base_inertia": inertia.tolist()}
    meta |= {"base_frame_offset": c.tolist()}
    meta |= {k: arms_meta[0][k] for k in ("arm", "mount_position", "mount_rpy")} if single else {"arms": arms_meta}
    source = str(read[0][1].source) if single else f"{model_name} (mounted)"
    how = Assembly(
        model_name, "free-flyer", tuple(ees), keep, cmg_spec=cmg_spec, metadata={"mount": meta}, source=source
    )
    return assemble(tree, how)


def _check_options(name: object, keep: object, strict: object, cmg_spec: object) -> None:
    """Types of the options of :func:`mount_arm` / :func:`mount_arms` (as :func:`smm.load` checks its own)."""
    if name is not None and (not isinstance(name, str) or not name):
        raise InvalidParameter("name", name, "must be a non-empty string or None")
    for opt, value in (("keep_off_chain_joints", keep), ("strict", strict)):
        if not isinstance(value, bool):  # "no" would be truthy: never guess
            raise InvalidParameter(opt, value, "must be True or False")
    if cmg_spec is not None and not isinstance(cmg_spec, Mapping):
        raise InvalidParameter("cmg_spec", _brief(cmg_spec), "must be a [cmg] table (a mapping) or None")


def _attach_arms(
    robot_el: ET.Element,
    read: Sequence[tuple[ET.Element, URDFTree, str, str]],
    poses: Sequence[tuple[np.ndarray, np.ndarray]],
    specs: Sequence[ArmMount],
    c: np.ndarray,
) -> None:
    """Append each arm and its fixed mount joint (origin relative to the base frame, ``-c`` from the box centre)."""
    seen: dict[str, int] = {BASE_LINK: -1}
    for i, ((root_el, tree, _, _), (p, r), spec) in enumerate(zip(read, poses, specs, strict=True)):
        for n in (*tree.links, *tree.joints, spec.prefix + MOUNT_JOINT):
            if seen.setdefault(n, i) != i:
                raise InvalidParameter(f"arms[{i}]", spec.arm, f"name {n!r} is also used by another arm; give a prefix")
        joint = ET.SubElement(robot_el, "joint", name=spec.prefix + MOUNT_JOINT, type="fixed")
        ET.SubElement(joint, "origin", xyz=_fmt(p - c), rpy=_fmt(r))
        ET.SubElement(joint, "parent", link=BASE_LINK)
        ET.SubElement(joint, "child", link=tree.root)
        robot_el.extend(list(root_el))


def _default_name(labels: Sequence[str], mass: float) -> str:
    """``"<arm>_on_<mass>kg_satellite"`` (arm labels joined by ``"_"``): never a bundled model's name.

    The bundled mounted models (``ur5_on_satellite``, ...) are named by their sidecars;
    a user's mount with another base must not pass for one of them.
    """
    return f"{'_'.join(labels)}_on_{mass:g}kg_satellite".replace("+", "")


def _serialize(el: ET.Element, source: str) -> str:
    try:
        return ET.tostring(el, encoding="unicode")
    except RecursionError:
        raise MalformedURDF(source, "elements nested too deeply to compose the mounted model") from None


def _base_link(mass: float, inertia: np.ndarray, size: np.ndarray, c: np.ndarray) -> ET.Element:
    """The ``<link>`` of the box: mass at the box centre, which is at ``-c`` from the base frame."""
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
    return base


def mount_arm(
    arm: str | os.PathLike[str] | ArmMount | Mapping[str, Any],
    base: SatelliteBase | Mapping[str, Any] | float,
    *,
    name: str | None = None,
    keep_off_chain_joints: bool = False,
    strict: bool = False,
    cmg_spec: Mapping[str, Any] | None = None,
) -> SpaceManipulator:
    """Mount a fixed-base arm on a box-shaped satellite base with a free-flyer root.

    The base frame is put at the CoM of the base body (box plus the arm links fixed
    to it), axes along the box edges; it is offset from the box centre by
    ``metadata["mount"]["base_frame_offset"]``. The arm's root link frame is placed at
    ``ArmMount.position`` with orientation ``ArmMount.rpy`` in box axes. Mesh URIs
    ``package://...`` are resolved to absolute paths. Several arms: :func:`mount_arms`.

    ``mount_arm("ur5", 500.0)`` mounts a UR5 on the top-face centre of a 1 m, 500 kg cube;
    ``mount_arm(ArmMount("ur5", position=(0, 0, 0.25)), SatelliteBase(200.0, size=(2, 1, 0.5)))``
    sets the rest.

    Args:
        arm: example-robot-data robot name (``"ur5"``, ``"panda"``, or any URDF stem
            under its ``robots/*/urdf/``) or a URDF path, or an :class:`ArmMount` (or a
            mapping of its fields) with the mount pose and end-effector frame. Default
            pose: top-face centre of a 1 m cube; default end effector: the robot's known
            tool frame, else the leaf of the longest chain.
        base: A :class:`SatelliteBase` (mass [kg], box edges [m], inertia about the box
            centre [kg m^2]), a mapping of its fields, or a number: the mass [kg] of a
            uniform 1 m cube.
        name: Model name; default ``"<arm>_on_<base_mass>kg_satellite"`` (e.g.
            ``"panda_on_300kg_satellite"``), distinct from the bundled ``panda_on_satellite``.
        keep_off_chain_joints: Keep joints off the base-to-end-effector chain
            (e.g. the Panda's fingers) as arm joints instead of locking them.
        strict: Reject deviations from urdfdom's rules in the arm URDF.
        cmg_spec: Optional ``[cmg]`` table declaring a CMG cluster on the base.

    Returns:
        The mounted SMM.

    Raises:
        InvalidParameter: Non-positive mass or size, non-finite values, an ``arm`` or ``base``
            of another type.
        ShapeError: Wrong vector shapes.
        UnknownModel: Unknown example-robot-data robot (the message suggests close names: "franka" -> "panda").
    """
    if isinstance(arm, (str, os.PathLike)):
        arm = ArmMount(os.fspath(arm))
    if not isinstance(arm, (ArmMount, Mapping)):
        raise InvalidParameter("arm", arm, "must be an example-robot-data robot name, a URDF path or an ArmMount")
    spec = _as_arm(arm, 0, 1, label="arm")
    return _mount(
        _as_base(base), [spec], name=name, keep=keep_off_chain_joints, strict=strict, cmg_spec=cmg_spec, single=True
    )


def _arm_from_table(a: Mapping[str, Any]) -> ArmMount:
    """An :class:`ArmMount` from one ``[[mount.arms]]`` table (keys checked by the sidecar reader)."""
    position, rpy = a.get("mount_position", (0.0, 0.0, 0.5)), a.get("mount_rpy", (0.0, 0.0, 0.0))
    return ArmMount(a["arm"], position, rpy, a.get("ee_frame"), a.get("prefix", ""))


def mount_from_sidecar(
    name: str,
    sidecar: Mapping[str, Any],
    *,
    ee_frame: str | None = None,
    strict: bool = False,
    keep_off_chain_joints: bool | None = None,
) -> SpaceManipulator:
    """Build a bundled mounted model from its sidecar's ``[mount]`` table (arguments override it).

    ``[mount]`` has either ``arm`` (one arm, the keys of :func:`mount_arm`) or an
    array of tables ``[[mount.arms]]`` (keys ``arm``, ``prefix``, ``mount_position``,
    ``mount_rpy``, ``ee_frame``) for :func:`mount_arms`.

    Raises:
        InvalidModel: ``[mount]`` has neither ``arm`` nor ``arms``, or both.
    """
    m = dict(sidecar["mount"])
    model_meta = sidecar.get("model", {})
    keep = model_meta.get("keep_off_chain_joints", False) if keep_off_chain_joints is None else keep_off_chain_joints
    if ("arm" in m) == ("arms" in m):
        raise InvalidModel(f"sidecar of {name}: [mount] needs exactly one of 'arm' (one arm) or [[mount.arms]]")
    if "arms" in m:
        clash = sorted(set(m) & {"mount_position", "mount_rpy", "ee_frame"}) + (
            ["[model] ee_frame"] if "ee_frame" in model_meta else []
        )
        if clash:
            raise InvalidModel(
                f"sidecar of {name}: {', '.join(clash)} would be ignored with [[mount.arms]]; set them per arm"
            )
        base = SatelliteBase(m.get("base_mass"), m.get("base_size", 1.0), m.get("base_inertia"))
        arms = [_arm_from_table(a) for a in m["arms"]]
        if ee_frame is not None:
            raise InvalidParameter(
                "ee_frame", ee_frame, f"{name} has several arms: set each arm's ee_frame in its sidecar"
            )
        return mount_arms(
            base, arms, name=name, keep_off_chain_joints=bool(keep), strict=strict, cmg_spec=sidecar.get("cmg")
        )
    if "base_mass" not in m:
        raise InvalidModel(f"sidecar of {name}: [mount] has no base_mass")
    if "ee_frame" in m and "ee_frame" in model_meta and m["ee_frame"] != model_meta["ee_frame"]:
        raise InvalidModel(f"sidecar of {name}: [mount] ee_frame and [model] ee_frame differ; give one")
    ee = ee_frame or m.get("ee_frame") or model_meta.get("ee_frame")
    arm = replace(_arm_from_table(m), ee_frame=ee)
    base = SatelliteBase(m["base_mass"], m.get("base_size", 1.0), m.get("base_inertia"))
    return mount_arm(arm, base, name=name, strict=strict, keep_off_chain_joints=bool(keep), cmg_spec=sidecar.get("cmg"))
