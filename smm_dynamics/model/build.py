"""Build a floating-base Pinocchio model from a validated :class:`~smm_dynamics.model.urdf.URDFTree`.

We build the ``pin.Model`` ourselves, with Pinocchio's own ``addJoint``,
``appendBodyToJoint`` and ``addFrame``, instead of going through urdfdom:
this keeps the accepted-deviation rules of :mod:`smm_dynamics.model.urdf` in
one place and gives every arm joint exactly one configuration coordinate:

* ``revolute`` and ``continuous`` joints become 1-DOF revolute joints
  (``JointModelRX/RY/RZ`` for axis-aligned axes, ``JointModelRevoluteUnaligned``
  otherwise); a continuous or unlimited joint gets limits ``(-inf, inf)``.
  (Pinocchio's URDF parser would make continuous joints 2-coordinate
  ``cos/sin`` joints; we do not.)
* ``prismatic`` joints become ``JointModelPX/PY/PZ`` or ``JointModelPrismaticUnaligned``.
* ``fixed`` joints are merged: the child's inertia is appended to the moving
  parent body, and ``FIXED_JOINT`` and ``BODY`` frames keep every link addressable.
* locked joints (off the base-to-end-effector chain, see :func:`build_model`)
  are treated as fixed at a given position.

Frames: every link has a ``BODY`` frame of its name, every joint a ``JOINT``
(movable) or ``FIXED_JOINT`` frame of its name. The root joint is called
``root_joint`` and the root link's body frame coincides with it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import InvalidModel, MalformedURDF
from smm_dynamics.model.urdf import INERTIA_FLOOR_M2, INERTIA_RTOL, JointSpec, URDFTree, check_mass_properties

__all__ = [
    "ROOT_JOINT_NAME",
    "body_links",
    "build_model",
    "check_body_inertias",
    "check_depth_first",
    "root_joint_model",
]

ROOT_JOINT_NAME = "root_joint"
_AXES = {0: "X", 1: "Y", 2: "Z"}


def root_joint_model(root: str) -> pin.JointModel:
    """Pinocchio joint model of a root type: ``"free-flyer"`` or ``"planar"``."""
    if root == "free-flyer":
        return pin.JointModelFreeFlyer()
    if root == "planar":
        return pin.JointModelPlanar()
    raise InvalidModel(f"unknown root joint type {root!r}; expected 'free-flyer' or 'planar'")


# one instance per aligned joint type: Pinocchio copies the joint model it is given
_ALIGNED = {(kind, i): getattr(pin, f"JointModel{kind}{_AXES[i]}")() for kind in ("R", "P") for i in range(3)}


def _joint_model(js: JointSpec) -> pin.JointModel:
    axis = np.asarray(js.axis, dtype=float).tolist()
    kind = "R" if js.type in ("revolute", "continuous") else "P" if js.type == "prismatic" else None
    if kind is None:
        raise MalformedURDF("", f"joint {js.name!r} of type {js.type!r} is not supported in an arm")
    for i, a in enumerate(axis):  # the first axis-aligned component decides
        if abs(abs(a) - 1.0) < 1e-12:
            if a > 0:
                return _ALIGNED[kind, i]
            break
    unaligned = pin.JointModelRevoluteUnaligned if kind == "R" else pin.JointModelPrismaticUnaligned
    return unaligned(np.asarray(js.axis, dtype=float))


_ZERO_INERTIA = pin.Inertia.Zero()


def _inertia(tree: URDFTree, link: str) -> pin.Inertia:
    """Spatial inertia of one link in its frame, unchecked.

    A single link may be unphysical alone; only the merged body it belongs to is
    checked (:func:`check_body_inertias`).
    """
    spec = tree.links[link].inertial
    if spec is None:
        return _ZERO_INERTIA  # copied by appendBodyToJoint
    m, c, I_c = float(spec.mass), np.asarray(spec.com, dtype=float), np.asarray(spec.inertia, dtype=float)
    try:
        return pin.Inertia(m, c, I_c)  # the constructor refuses a non-positive 3-D inertia
    except RuntimeError:
        Y = pin.Inertia.Zero()  # the setters do not check
        Y.mass, Y.lever, Y.inertia = m, c, 0.5 * (I_c + I_c.T)
        return Y


def build_model(
    tree: URDFTree,
    root: str,
    *,
    locked: Mapping[str, float] | None = None,
) -> pin.Model:
    """Build the Pinocchio model of an SMM, zero gravity.

    Joints are added in depth-first pre-order (a joint's whole subtree before its
    next sibling), so every ``model.subtrees[i]`` is the contiguous index range
    Pinocchio's CRBA and its other recursive algorithms assume; this is checked.

    Args:
        tree: Validated kinematic tree; its root link is the satellite base.
        root: ``"free-flyer"`` or ``"planar"``: the joint between world and base.
        locked: Movable joints to treat as fixed, with their locked position
            [rad or m]. Joints of type ``floating`` or ``planar`` below the root
            are rejected unless locked.

    Returns:
        The model; joint 1 is ``root_joint``, arm joints follow in depth-first
        document order.

    Raises:
        MalformedURDF: A ``floating`` or ``planar`` joint below the root that is not locked.
        InvalidModel: The joint numbering is not depth first (an internal error).
    """
    locked = dict(locked or {})
    model = pin.Model()
    model.name = tree.name
    model.gravity = pin.Motion.Zero()
    jid = model.addJoint(0, root_joint_model(root), pin.SE3.Identity(), ROOT_JOINT_NAME)
    root_frame = model.addFrame(pin.Frame(ROOT_JOINT_NAME, jid, 0, pin.SE3.Identity(), pin.FrameType.JOINT))
    model.appendBodyToJoint(jid, _inertia(tree, tree.root), pin.SE3.Identity())
    body_frame = model.addBodyFrame(tree.root, jid, pin.SE3.Identity(), root_frame)

    # depth-first pre-order over joints: (joint, parent joint id, parent link placement in it or None for the
    # identity, parent link frame)
    stack = [(j, jid, None, body_frame) for j in reversed(tree.child_joints[tree.root])]
    identity = pin.SE3.Identity()  # Pinocchio copies every placement it is given
    while stack:
        jname, parent_jid, link_in_joint, link_frame = stack.pop()
        js = tree.joints[jname]
        placement = pin.SE3(js.rotation, js.translation)
        if link_in_joint is not None:
            placement = link_in_joint * placement
        if js.movable and jname not in locked:
            limits = np.array([js.effort, js.velocity, js.lower, js.upper])
            new_jid = model.addJoint(
                parent_jid, _joint_model(js), placement, jname, limits[0:1], limits[1:2], limits[2:3], limits[3:4]
            )
            jframe = model.addJointFrame(new_jid, link_frame)  # JOINT frame of its name, identity placement
            model.appendBodyToJoint(new_jid, _inertia(tree, js.child), identity)
            cframe = model.addBodyFrame(js.child, new_jid, identity, jframe)
            child = (new_jid, None, cframe)
        else:
            if js.type in ("floating", "planar") and jname not in locked:
                raise MalformedURDF(tree.source, f"joint {jname!r} of type {js.type!r} is not supported in an arm")
            if jname in locked and locked[jname] != 0.0:  # at 0 the joint motion is the identity
                placement = placement * _locked_motion(js, locked[jname])
            fframe = model.addFrame(pin.Frame(jname, parent_jid, link_frame, placement, pin.FrameType.FIXED_JOINT))
            model.appendBodyToJoint(parent_jid, _inertia(tree, js.child), placement)
            cframe = model.addBodyFrame(js.child, parent_jid, placement, fframe)
            child = (parent_jid, placement, cframe)
        stack.extend((j, *child) for j in reversed(tree.child_joints[js.child]))
    check_depth_first(model)
    return model


def check_depth_first(model: pin.Model) -> None:
    """Check that every joint's subtree is a contiguous index range starting at the joint.

    That holds exactly when the numbering is a depth-first pre-order: the parent of
    each joint ``i`` is joint ``i - 1`` or one of its ancestors (the joints on
    the path to ``i - 1`` that are still open). This is checked in one pass over
    ``model.parents``.

    Raises:
        InvalidModel: A subtree is not contiguous (the CRBA would be wrong).
    """
    parents = model.parents  # indexing the bound vector: list() of it costs more for small models
    open_path = [0]  # the path from the universe to joint i - 1
    for i in range(1, model.njoints):
        while open_path and open_path[-1] != parents[i]:
            open_path.pop()
        if not open_path:
            bad = next(j for j in range(1, model.njoints) if _subtree_broken(model, j))
            raise InvalidModel(
                f"internal error: joint {model.names[bad]!r} has a non-contiguous subtree {list(model.subtrees[bad])}; "
                "joints must be added depth first"
            )
        open_path.append(i)


def _subtree_broken(model: pin.Model, i: int) -> bool:
    sub = model.subtrees[i]  # increasing joint ids
    return sub[0] != i or sub[-1] - i + 1 != len(sub)


def body_links(model: pin.Model) -> dict[int, list[str]]:
    """Links of each moving body: joint id -> link names, the moving link first, then the merged fixed ones."""
    out: dict[int, list[str]] = {}
    for f in model.frames:
        if f.type == pin.FrameType.BODY:
            out.setdefault(int(f.parentJoint), []).append(f.name)
    return out


#: Bound on the error of LAPACK's eigenvalues of a symmetric 3 x 3 matrix, relative to its
#: Frobenius norm, with room to spare (backward stable: a few machine epsilons).
_EIG_RTOL = 1e-13
_EPS = 2.0**-52


def _proven_pd(a: float, b: float, c: float, d: float, e: float, f: float) -> bool:
    """True if ``[[a, b, c], [b, d, e], [c, e, f]]`` is positive definite, proven despite rounding.

    Sylvester's criterion, each leading minor required to exceed a bound on its rounding error.
    """
    if not a > 0.0:
        return False
    ad, bb = a * d, b * b
    if not ad - bb > 8.0 * _EPS * (abs(ad) + bb):
        return False
    df, ee, bf, ce, be, cd = d * f, e * e, b * f, c * e, b * e, c * d
    det = a * (df - ee) - b * (bf - ce) + c * (be - cd)
    err = abs(a) * (abs(df) + ee) + abs(b) * (abs(bf) + abs(ce)) + abs(c) * (abs(be) + abs(cd))
    return det > 16.0 * _EPS * err


def _plainly_physical(mass: float, inertia: list[list[float]]) -> bool:
    """True if a body passes the checks of :func:`check_body_inertias`, proven without eigenvalues.

    A sufficient condition only (False means: decide with the eigenvalues). With
    ``F`` the Frobenius norm of the inertia ``I``, ``s`` its trace and ``tol`` the
    smallest tolerance the eigenvalue rule can use (``INERTIA_RTOL * F / sqrt(3)`` plus
    the mass floor), the rule ``min eig >= -tol``, ``2 max eig <= s + tol`` holds if
    ``I + (tol - m) E`` and ``(s / 2 + tol / 2 - 3 m) E - I`` are positive definite,
    where ``m = 2 _EIG_RTOL F`` covers the rounding of the eigenvalue solver.

    Args:
        mass: Mass [kg].
        inertia: Rotational inertia about the centre of mass, symmetric [kg m^2], nested lists (3, 3).
    """
    (xx, xy, xz), (_, yy, yz), (_, _, zz) = inertia
    if mass == 0.0:
        return not (xx or xy or xz or yy or yz or zz)  # massless
    if not 0.0 < mass <= 1e15:
        return False
    F = math.sqrt(xx * xx + yy * yy + zz * zz + 2.0 * (xy * xy + xz * xz + yz * yz))
    if not F <= 1e150:  # also NaN
        return False
    margin = 2.0 * _EIG_RTOL * F
    tol = (INERTIA_RTOL * F * (1.0 / math.sqrt(3.0) - 1e-12) + mass * INERTIA_FLOOR_M2) * (1.0 - 1e-12)
    lo = tol - margin  # I + lo E positive definite: min eig > -lo
    if not _proven_pd(xx + lo, xy, xz, yy + lo, yz, zz + lo):
        return False
    hi = 0.5 * (xx + yy + zz) + 0.5 * tol - 3.0 * margin  # hi E - I positive definite: max eig < hi
    return _proven_pd(hi - xx, -xy, -xz, hi - yy, -yz, hi - zz)


def check_body_inertias(model: pin.Model, source: str) -> None:
    """Check the mass properties of every moving body, after fixed links are merged into it.

    Single links on fixed joints (sensor frames with zero inertia, 1e-6 kg dummy
    roots, camera links whose own inertia breaks the triangle inequality) are
    not checked alone: only the rigid body they are part of must be physical.

    Args:
        model: A model from :func:`build_model`.
        source: Path or label of the URDF, for the message.

    Raises:
        InvalidMass: A body with inertia but mass <= 0.
        InvalidInertia: A body with a negative principal moment or breaking the triangle inequality.
    """
    n = model.njoints - 1
    inertias = model.inertias  # indexing the bound vector: list() of it costs more for small models
    bodies = [inertias[j] for j in range(1, n + 1)]
    if all(_plainly_physical(Y.mass, Y.inertia.tolist()) for Y in bodies):
        return
    masses = np.array([Y.mass for Y in bodies])
    I = np.array([Y.inertia for Y in bodies]).reshape(n, 3, 3)
    with np.errstate(all="ignore"):
        eig = (
            np.linalg.eigvalsh(0.5 * (I + np.swapaxes(I, 1, 2))) if np.all(np.isfinite(I)) else np.full((n, 3), np.nan)
        )
        tol = INERTIA_RTOL * np.abs(eig).max(axis=1) + masses * INERTIA_FLOOR_M2
        massless = (masses == 0.0) & ~I.reshape(n, 9).any(axis=1)
        ok = massless | (
            (masses > 0.0)
            & (masses <= 1e15)
            & (eig.min(axis=1) >= -tol)
            & (2.0 * eig.max(axis=1) <= eig.sum(axis=1) + tol)
        )
    if ok.all():
        return
    links = body_links(model)
    for jid in (int(i) + 1 for i in np.flatnonzero(~ok)):  # the full check names what is wrong
        Y = model.inertias[jid]
        names = links.get(jid, [model.names[jid]])
        note = f" (in {source}; body of joint {model.names[jid]!r}"
        note += f", with the fixed links {', '.join(names[1:])} merged into it)" if len(names) > 1 else ")"
        check_mass_properties(names[0], float(Y.mass), np.asarray(Y.inertia), note)


def _locked_motion(js: JointSpec, value: float) -> pin.SE3:
    """Placement of the child of joint ``js`` held at position ``value`` [rad or m], in joint axes."""
    if js.type in ("revolute", "continuous"):
        return pin.SE3(pin.AngleAxis(float(value), np.asarray(js.axis, dtype=float)).matrix(), np.zeros(3))
    if js.type == "prismatic":
        return pin.SE3(np.eye(3), float(value) * np.asarray(js.axis, dtype=float))
    return pin.SE3.Identity()
