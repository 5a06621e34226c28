"""``smm.load``: bundled models and URDF files into a :class:`SpaceManipulator`."""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import InvalidModel, MalformedURDF, NoActuatedJoint, UnknownFrame, UnknownModel
from smm_dynamics.model.build import ROOT_JOINT_NAME, build_model
from smm_dynamics.model.resources import bundled_dir
from smm_dynamics.model.sidecar import SIDECAR_SUFFIX, read_sidecar, sidecar_path
from smm_dynamics.model.space_manipulator import ArmJoint, SpaceManipulator
from smm_dynamics.model.urdf import URDFTree, parse_urdf

__all__ = ["assemble", "load", "load_string", "names"]


def names() -> list[str]:
    """Names of the bundled models, sorted."""
    return sorted(p.name[: -len(SIDECAR_SUFFIX)] for p in bundled_dir().glob(f"*{SIDECAR_SUFFIX}"))


def load(
    source: str | os.PathLike[str],
    *,
    root: str | None = None,
    ee_frame: str | None = None,
    strict: bool = False,
    keep_off_chain_joints: bool | None = None,
) -> SpaceManipulator:
    """Load a satellite-mounted manipulator.

    Args:
        source: A bundled model name (see :func:`names`) or a path to a URDF file.
            A sidecar ``NAME.smm.toml`` next to ``NAME.urdf`` is read if present.
        root: ``"free-flyer"`` or ``"planar"``; ``None`` takes the sidecar's
            choice, else the type of a ``floating``/``planar`` joint between a massless
            world link and the base (that joint and link are then dropped), else free-flyer.
        ee_frame: End-effector frame (a link or joint name); ``None`` takes the
            sidecar's, else the unique deepest leaf link.
        strict: If True, deviations from urdfdom's rules raise instead of warning.
        keep_off_chain_joints: Keep movable joints that are not on the chain from
            the base to the end effector (e.g. gripper fingers) as arm joints.
            Default (``None``): the sidecar's choice, else False: they are locked
            at 0 (or the nearest limit).

    Returns:
        The model description.

    Raises:
        UnknownModel: ``source`` is neither a bundled name nor an existing file.
        InvalidModel: An invalid model, as one of ``MalformedURDF``, ``InvalidTree``, ``InvalidMass``,
            ``InvalidInertia``, ``NonFiniteValue``, ``UnknownFrame``, ``NoActuatedJoint`` or
            ``StrictModeViolation``: see :mod:`smm_dynamics.model.urdf`.
    """
    text = os.fspath(source)
    bundled = text in names()
    if bundled:
        side_file = bundled_dir() / f"{text}{SIDECAR_SUFFIX}"
        sidecar = read_sidecar(side_file)
        if "mount" in sidecar:
            from smm_dynamics.model.mount import mount_from_sidecar

            if root not in (None, "free-flyer"):
                raise InvalidModel(f"bundled model {text!r} is a mounted arm with a free-flyer root, not {root!r}")
            return mount_from_sidecar(
                text, sidecar, ee_frame=ee_frame, strict=strict, keep_off_chain_joints=keep_off_chain_joints
            )
        path = bundled_dir() / f"{text}.urdf"
    else:
        path = Path(text)
        if not path.is_file():
            raise UnknownModel(text, [*names(), "(or a path to an existing URDF file)"])
        side = sidecar_path(path)
        sidecar = read_sidecar(side) if side.is_file() else {}
    tree = parse_urdf(_read(path), source=str(path), strict=strict)
    meta = sidecar.get("model", {})
    return assemble(
        tree,
        name=meta.get("name", text if bundled else tree.name),
        root=root or meta.get("root"),
        ee_frame=ee_frame or meta.get("ee_frame"),
        keep_off_chain_joints=bool(
            meta.get("keep_off_chain_joints", False) if keep_off_chain_joints is None else keep_off_chain_joints
        ),
        base_link=meta.get("base_link"),
        cmg_spec=sidecar.get("cmg"),
        metadata=sidecar,
        source=str(path),
    )


def _read(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise MalformedURDF(str(path), f"cannot read: {exc}") from None


def _resolve_ee_link(tree: URDFTree, ee_frame: str | None) -> tuple[str, str]:
    """End-effector frame name and the link it is attached to."""
    if ee_frame is None:
        leaves = [ln for ln, js in tree.child_joints.items() if not js]
        depth = {ln: sum(tree.joints[j].movable for j in tree.path_to(ln)) for ln in leaves}
        best = max(depth.values())
        deepest = [ln for ln in leaves if depth[ln] == best]
        if len(deepest) != 1:
            raise UnknownFrame(
                "(none given)",
                [f"several candidate end effectors, pass ee_frame= one of: {', '.join(deepest)}"],
            )
        return deepest[0], deepest[0]
    if ee_frame in tree.links:
        return ee_frame, ee_frame
    if ee_frame in tree.joints:
        return ee_frame, tree.joints[ee_frame].child
    raise UnknownFrame(ee_frame, [*tree.links, *tree.joints])


def _lock_value(lower: float, upper: float) -> float:
    return float(np.clip(0.0, lower, upper))


def assemble(
    tree: URDFTree,
    *,
    name: str,
    root: str | None = "free-flyer",
    ee_frame: str | None = None,
    keep_off_chain_joints: bool = False,
    base_link: str | None = None,
    cmg_spec: Mapping[str, Any] | None = None,
    metadata: Mapping[str, Any] | None = None,
    source: str = "",
) -> SpaceManipulator:
    """Build the :class:`SpaceManipulator` of a validated tree (used by :func:`load` and ``mount_arm``).

    Args:
        tree: The kinematic tree; its root link is the base.
        name: Model name.
        root: ``"free-flyer"``, ``"planar"`` or None (see :func:`load`).
        ee_frame: End-effector frame name, or None for the unique deepest leaf.
        keep_off_chain_joints: See :func:`load`.
        base_link: If given, must equal the tree's root link.
        cmg_spec: The sidecar's ``[cmg]`` table, or None.
        metadata: Free-form metadata kept on the description.
        source: Where the model came from.
    """
    tree, world_joint = _strip_world_joint(tree)
    if root is None:
        root = {"planar": "planar"}.get(world_joint or "", "free-flyer")
    if root not in ("free-flyer", "planar"):
        raise InvalidModel(f"{source}: unknown root {root!r}; expected 'free-flyer' or 'planar'")
    clash = [n for n in (*tree.links, *tree.joints) if n == ROOT_JOINT_NAME]
    if clash:
        raise InvalidModel(
            f"{source}: the name {ROOT_JOINT_NAME!r} is reserved for the root joint; rename that element"
        )
    if base_link is not None and base_link != tree.root:
        raise InvalidModel(f"{source}: sidecar base_link {base_link!r} is not the URDF's root link {tree.root!r}")
    ee_name, ee_link = _resolve_ee_link(tree, ee_frame)
    chain = set(tree.path_to(ee_link))
    locked: dict[str, float] = {}
    mimics = []
    for js in tree.joints.values():
        if not js.movable:
            continue
        if js.name not in chain and not keep_off_chain_joints:
            locked[js.name] = _lock_value(js.lower, js.upper)
        elif js.mimic is not None:
            mimics.append(js.name)
    if mimics:
        warnings.warn(
            f"{source}: mimic joints {', '.join(mimics)} are kept as independent joints",
            UserWarning,
            stacklevel=3,
        )
    model = build_model(tree, root, locked=locked)
    arm = []
    for jid in range(2, model.njoints):
        jname = model.names[jid]
        js = tree.joints[jname]
        arm.append(
            ArmJoint(
                name=jname,
                type="prismatic" if js.type == "prismatic" else "revolute",
                joint_id=jid,
                idx_q=model.joints[jid].idx_q,
                idx_v=model.joints[jid].idx_v,
                lower=js.lower,
                upper=js.upper,
            )
        )
    if not arm:
        raise NoActuatedJoint(source or name)
    if root == "planar":
        _check_planar(model, arm, source or name)
    _check_mass_matrix(model, source or name)
    cmg = _make_cluster(cmg_spec, source) if cmg_spec else None
    return SpaceManipulator(
        name=name,
        model=model,
        planar=root == "planar",
        root=root,
        base_frame=tree.root,
        ee_frame=ee_name,
        arm_joints=tuple(arm),
        cmg=cmg,
        source=source,
        urdf=tree.xml,
        metadata=dict(metadata or {}),
    )


def _strip_world_joint(tree: URDFTree) -> tuple[URDFTree, str | None]:
    """Drop a massless world link joined to the base by a ``floating`` or ``planar`` joint.

    Many URDFs of mobile robots start ``world --floating--> base``; the SMM's root
    joint plays that role. Returns the tree rooted at the base and the joint type
    (or the tree unchanged and None).
    """
    kids = tree.child_joints[tree.root]
    if tree.links[tree.root].inertial is not None or len(kids) != 1:
        return tree, None
    js = tree.joints[kids[0]]
    if js.type not in ("floating", "planar"):
        return tree, None
    links = {n: lk for n, lk in tree.links.items() if n != tree.root}
    joints = {n: j for n, j in tree.joints.items() if n != js.name}
    child_joints = {n: list(c) for n, c in tree.child_joints.items() if n != tree.root}
    parent_joint = {n: j for n, j in tree.parent_joint.items() if n != js.child}
    new = URDFTree(
        name=tree.name,
        links=links,
        joints=joints,
        root=js.child,
        child_joints=child_joints,
        parent_joint=parent_joint,
        source=tree.source,
        deviations=list(tree.deviations),
        xml=tree.xml,
    )
    return new, js.type


def _check_mass_matrix(model: pin.Model, source: str) -> None:
    """Reject models whose mass matrix is singular (a degree of freedom that moves no inertia)."""
    data = model.createData()
    M = pin.crba(model, data, pin.neutral(model))
    try:
        np.linalg.cholesky(M)
        return
    except np.linalg.LinAlgError:
        pass
    w, V = np.linalg.eigh(M)
    null = np.abs(V[:, 0])
    names = []
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        if null[j.idx_v : j.idx_v + j.nv].max() > 1e-6:
            names.append(model.names[jid])
    raise InvalidModel(
        f"{source}: the mass matrix is singular at the neutral configuration (smallest eigenvalue {w[0]:.3g}):"
        f" the motion of {', '.join(names)} moves no mass; give the bodies it carries mass and inertia"
    )


def _check_planar(model: pin.Model, arm: list[ArmJoint], source: str) -> None:
    """Every arm joint must move in the base x-y plane at the neutral configuration."""
    data = model.createData()
    J = pin.computeJointJacobians(model, data, pin.neutral(model))
    bad = []
    for j in arm:
        col = J[:, j.idx_v]
        axis = col[3:] if j.type == "revolute" else col[:3] / max(np.linalg.norm(col[:3]), 1e-300)
        z = abs(axis[2])
        if j.type == "revolute" and abs(z - 1.0) > 1e-9:
            bad.append(f"{j.name} (revolute axis {np.round(axis, 6).tolist()} is not along z)")
        if j.type == "prismatic" and z > 1e-9:
            bad.append(f"{j.name} (prismatic axis {np.round(axis, 6).tolist()} leaves the x-y plane)")
    if bad:
        raise InvalidModel(f"{source}: a planar model needs joints in the x-y plane; offending: {'; '.join(bad)}")
    off = []
    z0 = data.oMi[1].act(model.inertias[1].lever)[2]
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        if inertia.mass == 0.0:
            continue
        R = data.oMi[jid].rotation
        I_w = R @ inertia.inertia @ R.T
        dz = data.oMi[jid].act(inertia.lever)[2] - z0
        if abs(I_w[0, 2]) + abs(I_w[1, 2]) > 1e-9 * max(np.abs(I_w).max(), 1e-300) or abs(dz) > 1e-9:
            off.append(model.names[jid])
    if off:
        warnings.warn(
            f"{source}: planar model with mass out of the x-y plane (CoM height or Ixz/Iyz) in the bodies of"
            f" {', '.join(off)}: planar dynamics are exact, but the x and y components of the angular momentum"
            " are then not zero",
            UserWarning,
            stacklevel=4,
        )


def _make_cluster(spec: Mapping[str, Any], source: str) -> Any:
    """The CMG cluster declared by a sidecar ``[cmg]`` table (errors name the model file)."""
    from smm_dynamics.cmg import Cluster
    from smm_dynamics.exceptions import InvalidCluster

    try:
        return Cluster.from_spec(dict(spec))
    except InvalidCluster as exc:
        raise InvalidCluster(f"sidecar of {source}: [cmg] table: {exc.reason}") from exc


def load_string(
    text: str | bytes,
    *,
    root: str = "free-flyer",
    ee_frame: str | None = None,
    strict: bool = False,
    keep_off_chain_joints: bool = False,
    name: str | None = None,
) -> SpaceManipulator:
    """Load an SMM from URDF text (no sidecar). Arguments as for :func:`load`."""
    tree = parse_urdf(text, source=name or "<string>", strict=strict)
    return assemble(
        tree,
        name=name or tree.name,
        root=root,
        ee_frame=ee_frame,
        keep_off_chain_joints=keep_off_chain_joints,
        source=name or "<string>",
    )
