"""One arm of a multi-arm SMM as the workspace map's coordinates, the other arms held (private).

The arm that carries an end-effector frame is the set of arm joints on the
chain from the root to that frame (Pinocchio's ``model.supports`` of the
frame's parent joint). Its joints are the map's coordinates; every other arm
joint is held at a fixed value and moves rigidly with the base.

With the other arms' rates zero, the momentum of the whole system is the
full-system centroidal map applied to ``(v_B, theta_dot_arm, 0)``, so the
momentum-constrained Jacobian of the mapped arm is the mapped arm's columns of
the full-system GJM (or attitude-controlled Jacobian) for that frame: the
held arms enter only through the system's mass, CoM and inertia
(``docs/workspace.md``, "Several arms").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from smm_dynamics.exceptions import InvalidParameter, NoActuatedJoint, UnknownJoint

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import ArmJoint, SpaceManipulator

__all__ = ["ArmSelection", "chain_columns", "select_arm"]

#: ``held``: a mapping joint name -> position [rad or m], or a full configuration q (nq,).
Held = Mapping[str, float] | np.ndarray | None


@dataclass(frozen=True)
class ArmSelection:
    """Which arm joints a map sweeps and where the others are held.

    Attributes:
        ee_frame: End-effector frame of the mapped arm.
        columns: Indices into ``robot.arm_joints`` of the mapped joints, model order, (n,).
        held: Every arm joint's position [rad or m], (n_arm,); the mapped entries are overwritten.
    """

    ee_frame: str
    columns: tuple[int, ...]
    held: tuple[float, ...]

    def expand(self, theta: np.ndarray) -> np.ndarray:
        """Full arm positions (N, n_arm) [rad or m] from the mapped ones (N, n)."""
        theta = np.asarray(theta, dtype=float)
        full = np.repeat(np.array(self.held)[None, :], theta.shape[0], axis=0)
        full[:, list(self.columns)] = theta
        return full

    def jacobian_columns(self, k: int) -> list[int]:
        """Columns of a full-system Jacobian kept: the ``k`` leading base-rate ones (0 or 1/3), then the arm's."""
        return list(range(k)) + [k + c for c in self.columns]


def chain_columns(robot: SpaceManipulator, ee_frame: str) -> tuple[int, ...]:
    """Indices into ``robot.arm_joints`` of the joints supporting ``ee_frame`` (root to frame).

    Raises:
        UnknownFrame: ``ee_frame`` is not a frame of the model.
    """
    from smm_dynamics.model.space_manipulator import frame_id

    model = robot.model
    parent = model.frames[frame_id(model, ee_frame)].parentJoint
    support = {int(j) for j in model.supports[parent]}
    return tuple(i for i, j in enumerate(robot.arm_joints) if j.joint_id in support)


def _held_values(robot: SpaceManipulator, held: Held, mapped: set[int]) -> np.ndarray:
    """Every arm joint's held position (n_arm,) [rad or m]: neutral, then ``held`` (checked)."""
    joints: tuple[ArmJoint, ...] = robot.arm_joints
    values = robot.arm_angles(robot.neutral()).astype(float)
    if held is None:
        return values
    if not isinstance(held, Mapping):
        q = np.asarray(held, dtype=float) if not isinstance(held, str) else np.zeros(0)
        if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
            raise InvalidParameter("held", held, f"must be a mapping joint -> value or a finite q ({robot.nq},)")
        return robot.arm_angles(q).astype(float)
    names = [j.name for j in joints]
    for name, value in held.items():
        if name not in names:
            raise UnknownJoint(str(name), names)
        i = names.index(name)
        if i in mapped:
            raise InvalidParameter(f"held[{name!r}]", value, "is a coordinate of the map, not a held joint")
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise InvalidParameter(f"held[{name!r}]", value, "must be a number [rad or m]") from None
        lo, hi = joints[i].lower, joints[i].upper
        if not math.isfinite(x) or x < lo - 1e-12 or x > hi + 1e-12:
            raise InvalidParameter(f"held[{name!r}]", value, f"must be finite and within [{lo:.6g}, {hi:.6g}]")
        values[i] = x
    return values


def select_arm(robot: SpaceManipulator, ee_frame: str | None, held: Held) -> ArmSelection | None:
    """The arm a map sweeps, or None when that is every arm joint of the robot's own end effector.

    Args:
        robot: The SpaceManipulator.
        ee_frame: End-effector frame of the mapped arm; None: ``robot.ee_frame``.
        held: Positions of the other arms' joints [rad or m]: ``{joint name: value}``
            (others neutral) or a full configuration q (nq,); None: neutral.

    Returns:
        The selection, or None for the whole-arm map of ``robot.ee_frame`` (the
        single-arm case, computed as before).

    Raises:
        NoActuatedJoint: The model has no arm joint.
        InvalidParameter: ``ee_frame`` is not a string or is not moved by any arm joint;
            ``held`` is malformed, names a mapped joint, or is outside the joint's limits.
        UnknownFrame: ``ee_frame`` is not a frame of the model.
        UnknownJoint: ``held`` names a joint that is not an arm joint.
    """
    if robot.n_arm == 0 or not robot.arm_joints:
        raise NoActuatedJoint(robot.name)
    frame = robot.ee_frame if ee_frame is None else ee_frame
    if not isinstance(frame, str):
        raise InvalidParameter("ee_frame", ee_frame, "must be one frame name")
    columns = chain_columns(robot, frame)
    if not columns:
        raise InvalidParameter("ee_frame", frame, "no arm joint moves this frame")
    values = _held_values(robot, held, set(columns))
    if frame == robot.ee_frame and len(columns) == robot.n_arm:
        return None
    return ArmSelection(frame, columns, tuple(float(v) for v in values))
