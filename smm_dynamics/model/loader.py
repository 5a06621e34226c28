"""``smm.load``: bundled models and URDF files into a :class:`SpaceManipulator`."""

from __future__ import annotations

import os
import stat
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from smm_dynamics._checks import _brief
from smm_dynamics.exceptions import (
    AmbiguousEndEffector,
    InvalidModel,
    InvalidParameter,
    MalformedURDF,
    NoActuatedJoint,
    UnknownFrame,
    UnknownModel,
)
from smm_dynamics.model.bounds import check_data_size
from smm_dynamics.model.build import ROOT_JOINT_NAME, build_model, check_body_inertias
from smm_dynamics.model.resources import bundled_dir
from smm_dynamics.model.sidecar import SIDECAR_SUFFIX, read_sidecar, sidecar_path
from smm_dynamics.model.space_manipulator import ArmJoint, SpaceManipulator
from smm_dynamics.model.urdf import URDFTree, parse_urdf
from smm_dynamics.model.xml_safe import MAX_URDF_BYTES

__all__ = ["assemble", "ee_candidates", "load", "load_string", "names", "read_urdf_bytes"]


def names() -> list[str]:
    """Names of the bundled models, sorted."""
    return list(_names(bundled_dir()))


@lru_cache(maxsize=4)
def _names(folder: Path) -> tuple[str, ...]:
    return tuple(sorted(p.name[: -len(SIDECAR_SUFFIX)] for p in folder.glob(f"*{SIDECAR_SUFFIX}")))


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
    _check_load_args(source, root, ee_frame, strict, keep_off_chain_joints)
    text = os.fspath(source)
    bundled = text in _names(bundled_dir())
    if bundled:
        side_file = bundled_dir() / f"{text}{SIDECAR_SUFFIX}"
        sidecar = read_sidecar(side_file)
        if "mount" in sidecar:
            from smm_dynamics.model.mount import mount_from_sidecar

            ignored = sorted({"root", "base_link"} & set(sidecar.get("model", {})))
            if ignored:
                raise InvalidModel(
                    f"sidecar {side_file}: [model] {', '.join(ignored)} would be ignored by a [mount] model"
                )

            if root not in (None, "free-flyer"):
                raise InvalidModel(f"bundled model {text!r} is a mounted arm with a free-flyer root, not {root!r}")
            return mount_from_sidecar(
                text, sidecar, ee_frame=ee_frame, strict=strict, keep_off_chain_joints=keep_off_chain_joints
            )
        path = str(bundled_dir() / f"{text}.urdf")
    else:
        path = _normalised(text)  # str(Path(text)), the source named in messages and on the robot
        if not _is_file(text):
            if os.path.exists(text):  # a folder, device or FIFO: say so instead of "unknown model"
                raise InvalidParameter("source", text, "exists but is not a regular file (a URDF file is needed)")
            raise UnknownModel(text, [*names(), "(or a path to an existing URDF file)"])
        side = _sidecar_text(path)
        sidecar = read_sidecar(Path(side)) if _is_file(side) else {}
        if "mount" in sidecar:
            raise InvalidModel(
                f"sidecar {side}: a [mount] table describes a bundled mounted model without URDF;"
                f" next to {os.path.basename(path)} it would be ignored (use smm.mount_arm)"
            )
    tree = parse_urdf(_read_file(path), source=path, strict=strict)
    meta = sidecar.get("model", {})
    keep = meta.get("keep_off_chain_joints", False) if keep_off_chain_joints is None else keep_off_chain_joints
    how = Assembly(
        name=meta.get("name", text if bundled else tree.name),
        root=root or meta.get("root"),
        ee_frames=(ee_frame or meta.get("ee_frame"),),
        keep_off_chain_joints=bool(keep),
        base_link=meta.get("base_link"),
        cmg_spec=sidecar.get("cmg"),
        metadata=sidecar,
        source=path,
    )
    return assemble(tree, how)


def _normalised(text: str) -> str:
    """``str(Path(text))``: ``text`` itself unless pathlib would rewrite it (``//``, a ``.`` part, a final ``/``)."""
    if text and "//" not in text and not text.endswith("/") and "." not in text.split("/"):
        return text
    return str(Path(text))


def _is_file(path: str | os.PathLike[str]) -> bool:
    """``Path(path).is_file()`` with one ``os.stat`` (pathlib's wrapper costs several times the system call)."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except (OSError, ValueError):  # missing, unreadable, a NUL byte in the name: not a file, as is_file says
        return False


def _sidecar_text(path: str) -> str:
    """``str(sidecar_path(Path(path)))`` for a normalised path string, without building two Paths."""
    if os.sep != "/" or os.altsep:  # other separators: pathlib's rules
        return str(sidecar_path(Path(path)))
    head, sep, name = path.rpartition("/")
    i = name.rfind(".")
    stem = name[:i] if 0 < i < len(name) - 1 else name  # pathlib's stem: the name without its last suffix
    return f"{head}{sep}{stem}{SIDECAR_SUFFIX}"


def _check_load_args(
    source: object, root: object, ee_frame: object, strict: object, keep_off_chain_joints: object
) -> None:
    """Type checks of :func:`load`'s arguments (a wrong type is a named error, not a TypeError)."""
    if not isinstance(source, (str, os.PathLike)) or isinstance(os.fspath(source), bytes):
        raise InvalidParameter("source", _brief(source), "must be a bundled model name or a path (str or os.PathLike)")
    for name, value in (("root", root), ("ee_frame", ee_frame)):
        if value is not None and not isinstance(value, str):
            raise InvalidParameter(name, value, "must be a string or None")
    if not isinstance(strict, bool):
        raise InvalidParameter("strict", strict, "must be True or False")
    if keep_off_chain_joints is not None and not isinstance(keep_off_chain_joints, bool):
        raise InvalidParameter("keep_off_chain_joints", keep_off_chain_joints, "must be True, False or None")


def read_urdf_bytes(path: Path) -> bytes:
    """The bytes of a URDF file, its size checked before anything is read.

    Raises:
        MalformedURDF: Not a regular file, larger than ``MAX_URDF_BYTES``, or unreadable.
    """
    return _read_file(str(path))


def _read_file(path: str) -> bytes:
    """:func:`read_urdf_bytes` of a path string (messages name ``path`` as given)."""
    try:
        # O_NONBLOCK: opening a FIFO does not wait for a writer; it is then refused as not regular
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        try:
            data = _read_regular(fd, path)
        finally:
            os.close(fd)
    except OSError as exc:
        raise MalformedURDF(path, f"cannot read: {exc.strerror or exc}") from None
    if len(data) > MAX_URDF_BYTES:
        raise MalformedURDF(path, f"file is larger than the {MAX_URDF_BYTES} bytes accepted")
    return data


def _read_regular(fd: int, source: str) -> bytes:
    """The bytes of an open regular file, at most ``MAX_URDF_BYTES + 1`` (a file may grow while read)."""
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        raise MalformedURDF(source, "not a regular file")
    if st.st_size > MAX_URDF_BYTES:
        raise MalformedURDF(source, f"file is {st.st_size} bytes, larger than the {MAX_URDF_BYTES} accepted")
    chunks, total = [], 0
    # the whole file and EOF in two reads; files whose size is not known in advance (0) in 64 kB pieces. A read
    # allocates the size it asks for: 64 kB for a 2 kB file cost 3x the rest of the read
    piece = st.st_size + 1 if st.st_size else 65536
    while total <= MAX_URDF_BYTES:
        chunk = os.read(fd, min(piece, MAX_URDF_BYTES + 1 - total))
        if not chunk:
            break
        chunks.append(chunk)
        total += len(chunk)
    return chunks[0] if len(chunks) == 1 else b"".join(chunks)


def ee_candidates(tree: URDFTree) -> list[str]:
    """Default end-effector candidates: the leaves of the longest chains.

    Leaves are ranked by the number of movable joints from the root, ties broken by
    the number of joints of any type (the longest chain); the best-ranked leaves are
    returned in document order (one, unless several chains are equally long).
    """
    leaves = [ln for ln, js in tree.child_joints.items() if not js]
    rank = {}
    for ln in leaves:
        path = tree.path_to(ln)
        rank[ln] = (sum(tree.joints[j].movable for j in path), len(path))
    best = max(rank.values())
    return [ln for ln in leaves if rank[ln] == best]


def _resolve_ee_link(tree: URDFTree, ee_frame: str | None, source: str = "") -> tuple[str, str]:
    """End-effector frame name and the link it is attached to."""
    if ee_frame is None:
        best = ee_candidates(tree)
        if len(best) != 1:
            raise AmbiguousEndEffector(source or tree.source, best)
        return best[0], best[0]
    if ee_frame in tree.links:
        return ee_frame, ee_frame
    if ee_frame in tree.joints:
        return ee_frame, tree.joints[ee_frame].child
    raise UnknownFrame(ee_frame, [*tree.links, *tree.joints])


def _lock_value(lower: float, upper: float) -> float:
    """0 clipped to ``[lower, upper]`` (``lower <= upper``, validated); plain floats, as ``np.clip`` gives."""
    return float(min(max(0.0, lower), upper))


@dataclass(frozen=True)
class Assembly:
    """How :func:`assemble` turns a validated tree into a model (the options of ``load`` and ``mount_arms``).

    Attributes:
        name: Model name.
        root: ``"free-flyer"``, ``"planar"`` or None (see :func:`load`).
        ee_frames: End-effector frame names, one per arm, the first being ``ee_frame``; an entry
            None is the leaf of the longest chain. Joints on the chain to any of them are arm joints.
        keep_off_chain_joints: See :func:`load`.
        base_link: If given, must equal the tree's root link.
        cmg_spec: The sidecar's ``[cmg]`` table, or None (an empty table is an error).
        metadata: Free-form metadata kept on the description.
        source: Where the model came from (for messages).
    """

    name: str
    root: str | None = "free-flyer"
    ee_frames: tuple[str | None, ...] = (None,)
    keep_off_chain_joints: bool = False
    base_link: str | None = None
    cmg_spec: Mapping[str, Any] | None = None
    metadata: Mapping[str, Any] | None = None
    source: str = ""


def assemble(tree: URDFTree, how: Assembly) -> SpaceManipulator:
    """Build the :class:`SpaceManipulator` of a validated tree (used by :func:`load` and ``mount_arms``).

    Args:
        tree: The kinematic tree; its root link is the base.
        how: Name, root, end effectors and the other options.
    """
    tree, world_joint = _strip_world_joint(tree)
    name, root, source = how.name, how.root, how.source
    if root is None:
        root = {"planar": "planar"}.get(world_joint or "", "free-flyer")
    if root not in ("free-flyer", "planar"):
        raise InvalidModel(f"{source}: unknown root {root!r}; expected 'free-flyer' or 'planar'")
    if ROOT_JOINT_NAME in tree.links or ROOT_JOINT_NAME in tree.joints:
        raise InvalidModel(
            f"{source}: the name {ROOT_JOINT_NAME!r} is reserved for the root joint; rename that element"
        )
    if how.base_link is not None and how.base_link != tree.root:
        raise InvalidModel(f"{source}: sidecar base_link {how.base_link!r} is not the URDF's root link {tree.root!r}")
    resolved = [_resolve_ee_link(tree, e, source) for e in how.ee_frames or (None,)]
    locked = _locked_joints(
        tree, {j for _, link in resolved for j in tree.path_to(link)}, how.keep_off_chain_joints, source
    )
    n_kept = sum(1 for js in tree.joints.values() if js.movable and js.name not in locked)
    check_data_size((3 if root == "planar" else 6) + n_kept, source or name)
    model = build_model(tree, root, locked=locked)
    check_body_inertias(model, source or name)
    arm = _arm_joints(model, tree)
    if not arm:
        raise NoActuatedJoint(source or name)
    if root == "planar":
        _check_planar(model, arm, source or name)
    _check_mass_matrix(model, source or name)
    # an empty [cmg] table is an error, not "no cluster"
    cmg = None if how.cmg_spec is None else _make_cluster(how.cmg_spec, source)
    return SpaceManipulator(
        name=name,
        model=model,
        planar=root == "planar",
        root=root,
        base_frame=tree.root,
        ee_frame=resolved[0][0],
        ee_frames=tuple(n for n, _ in resolved),
        arm_joints=tuple(arm),
        cmg=cmg,
        source=source,
        urdf=tree.xml,
        metadata=dict(how.metadata or {}),
    )


def _locked_joints(tree: URDFTree, chain: set[str], keep: bool, source: str) -> dict[str, float]:
    """Movable joints off the end-effector chains and their lock values (none if ``keep``); warns about mimics."""
    locked: dict[str, float] = {}
    mimics = []
    for js in tree.joints.values():
        if not js.movable:
            continue
        if js.name not in chain and not keep:
            locked[js.name] = _lock_value(js.lower, js.upper)
        elif js.mimic is not None:
            mimics.append(js.name)
    if mimics:
        warnings.warn(
            f"{source}: mimic joints {', '.join(mimics)} are kept as independent joints",
            UserWarning,
            stacklevel=4,
        )
    return locked


def _arm_joints(model: pin.Model, tree: URDFTree) -> list[ArmJoint]:
    """The arm joints of a built model, in model order."""
    arm = []
    names, idx_qs, idx_vs = model.names, model.idx_qs, model.idx_vs  # each read once (model.names copies)
    for jid in range(2, model.njoints):
        js = tree.joints[names[jid]]
        arm.append(
            ArmJoint(
                name=js.name,
                type="prismatic" if js.type == "prismatic" else "revolute",
                joint_id=jid,
                idx_q=idx_qs[jid],
                idx_v=idx_vs[jid],
                lower=js.lower,
                upper=js.upper,
            )
        )
    return arm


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


#: Smallest ``U D U^T`` pivot of the mass matrix, relative to the largest, accepted without numpy's Cholesky.
_PIVOT_RTOL = 1e-9


def _check_mass_matrix(model: pin.Model, source: str) -> None:
    """Reject models whose mass matrix is singular (a degree of freedom that moves no inertia).

    Fast path: Pinocchio's sparse ``M = U D U^T`` factorisation of the CRBA matrix, in the same
    buffer (about 1 us, numpy's Cholesky with its wrappers about 5 us). ``M`` is positive definite
    exactly when every pivot ``D_i`` is positive, in any elimination order, and the factorisation is
    backward stable, as numpy's Cholesky is: either success shows ``M`` is within rounding of a
    positive definite matrix. The two orders can disagree only on matrices within rounding of
    singular; to keep the previous decisions there, the fast path accepts only when the smallest
    pivot exceeds ``_PIVOT_RTOL`` of the largest, and anything else is decided by numpy's Cholesky
    of ``M``, as before, and named through the eigenvectors of its null space.
    """
    data = pin.Data(model)  # the constructor: model.createData() costs several times more
    M = pin.crba(model, data, pin.neutral(model))
    pin.cholesky.decompose(model, data)
    D = data.D
    if D.min() > _PIVOT_RTOL * D.max():  # False for NaN too
        return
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
    data = pin.Data(model)  # the same buffer as model.createData(), cheaper to build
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
    if name is not None and (not isinstance(name, str) or not name):
        raise InvalidParameter("name", _brief(name), "must be a non-empty string or None")
    _check_load_args(name or "<string>", root, ee_frame, strict, keep_off_chain_joints)
    tree = parse_urdf(text, source=name or "<string>", strict=strict)
    how = Assembly(name or tree.name, root, (ee_frame,), keep_off_chain_joints, source=name or "<string>")
    return assemble(tree, how)
