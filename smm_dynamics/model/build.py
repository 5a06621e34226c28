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

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import InvalidModel, MalformedURDF
from smm_dynamics.model.urdf import JointSpec, URDFTree

__all__ = ["ROOT_JOINT_NAME", "build_model", "root_joint_model"]

ROOT_JOINT_NAME = "root_joint"
_AXES = {0: "X", 1: "Y", 2: "Z"}


def root_joint_model(root: str) -> pin.JointModel:
    """Pinocchio joint model of a root type: ``"free-flyer"`` or ``"planar"``."""
    if root == "free-flyer":
        return pin.JointModelFreeFlyer()
    if root == "planar":
        return pin.JointModelPlanar()
    raise InvalidModel(f"unknown root joint type {root!r}; expected 'free-flyer' or 'planar'")


def _joint_model(js: JointSpec) -> pin.JointModel:
    axis = js.axis
    aligned = [i for i in range(3) if abs(abs(axis[i]) - 1.0) < 1e-12]
    if js.type in ("revolute", "continuous"):
        if aligned and axis[aligned[0]] > 0:
            return getattr(pin, f"JointModelR{_AXES[aligned[0]]}")()
        return pin.JointModelRevoluteUnaligned(np.asarray(axis, dtype=float))
    if js.type == "prismatic":
        if aligned and axis[aligned[0]] > 0:
            return getattr(pin, f"JointModelP{_AXES[aligned[0]]}")()
        return pin.JointModelPrismaticUnaligned(np.asarray(axis, dtype=float))
    raise MalformedURDF("", f"joint {js.name!r} of type {js.type!r} is not supported in an arm")


def _inertia(tree: URDFTree, link: str) -> pin.Inertia:
    spec = tree.links[link].inertial
    if spec is None:
        return pin.Inertia.Zero()
    return pin.Inertia(spec.mass, np.asarray(spec.com, dtype=float), np.asarray(spec.inertia, dtype=float))


def build_model(
    tree: URDFTree,
    root: str,
    *,
    locked: Mapping[str, float] | None = None,
) -> pin.Model:
    """Build the Pinocchio model of an SMM, zero gravity.

    Args:
        tree: Validated kinematic tree; its root link is the satellite base.
        root: ``"free-flyer"`` or ``"planar"``: the joint between world and base.
        locked: Movable joints to treat as fixed, with their locked position
            [rad or m]. Joints of type ``floating`` or ``planar`` below the root
            are rejected unless locked.

    Returns:
        The model; joint 1 is ``root_joint``, arm joints follow in depth-first
        document order.
    """
    locked = dict(locked or {})
    model = pin.Model()
    model.name = tree.name
    model.gravity = pin.Motion.Zero()
    jid = model.addJoint(0, root_joint_model(root), pin.SE3.Identity(), ROOT_JOINT_NAME)
    root_frame = model.addFrame(pin.Frame(ROOT_JOINT_NAME, jid, 0, pin.SE3.Identity(), pin.FrameType.JOINT))
    model.appendBodyToJoint(jid, _inertia(tree, tree.root), pin.SE3.Identity())
    body_frame = model.addBodyFrame(tree.root, jid, pin.SE3.Identity(), root_frame)

    # depth-first, children in document order: (link, parent joint id, link placement in that joint, frame)
    stack = [(tree.root, jid, pin.SE3.Identity(), body_frame)]
    while stack:
        link, parent_jid, link_in_joint, link_frame = stack.pop()
        pending = []
        for jname in tree.child_joints[link]:
            js = tree.joints[jname]
            placement = link_in_joint * pin.SE3(js.rotation, js.translation)
            if js.movable and jname not in locked:
                jmodel = _joint_model(js)
                new_jid = model.addJoint(
                    parent_jid,
                    jmodel,
                    placement,
                    jname,
                    np.array([js.effort]),
                    np.array([js.velocity]),
                    np.array([js.lower]),
                    np.array([js.upper]),
                )
                jframe = model.addFrame(pin.Frame(jname, new_jid, link_frame, pin.SE3.Identity(), pin.FrameType.JOINT))
                model.appendBodyToJoint(new_jid, _inertia(tree, js.child), pin.SE3.Identity())
                cframe = model.addBodyFrame(js.child, new_jid, pin.SE3.Identity(), jframe)
                pending.append((js.child, new_jid, pin.SE3.Identity(), cframe))
            else:
                if js.type in ("floating", "planar") and jname not in locked:
                    raise MalformedURDF(tree.source, f"joint {jname!r} of type {js.type!r} is not supported in an arm")
                if jname in locked:
                    placement = placement * _locked_motion(js, locked[jname])
                fframe = model.addFrame(pin.Frame(jname, parent_jid, link_frame, placement, pin.FrameType.FIXED_JOINT))
                model.appendBodyToJoint(parent_jid, _inertia(tree, js.child), placement)
                cframe = model.addBodyFrame(js.child, parent_jid, placement, fframe)
                pending.append((js.child, parent_jid, placement, cframe))
        stack.extend(reversed(pending))
    return model


def _locked_motion(js: JointSpec, value: float) -> pin.SE3:
    """Placement of the child of joint ``js`` held at position ``value`` [rad or m], in joint axes."""
    if js.type in ("revolute", "continuous"):
        return pin.SE3(pin.AngleAxis(float(value), np.asarray(js.axis, dtype=float)).matrix(), np.zeros(3))
    if js.type == "prismatic":
        return pin.SE3(np.eye(3), float(value) * np.asarray(js.axis, dtype=float))
    return pin.SE3.Identity()
