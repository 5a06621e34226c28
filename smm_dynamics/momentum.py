"""System momenta, centre of mass and end-effector pose.

Angular momentum is taken about the *system* centre of mass, in world axes;
for zero linear momentum it equals the angular momentum about any point
(seed 002 Eq. 106 with p = 0).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from smm_dynamics._checks import as_vector, check_q, is_batch, stack

__all__ = ["Momentum", "com", "ee_pose", "ee_position", "momentum"]


class Momentum(NamedTuple):
    """Linear and angular momentum of the whole system.

    Attributes:
        linear: Linear momentum in world axes [kg m/s], shape (3,) (or (N, 3)).
        angular: Angular momentum about the system centre of mass, world axes
            [N m s], shape (3,) (or (N, 3)).
    """

    linear: np.ndarray
    angular: np.ndarray


def momentum(robot: Any, q: Any, v: Any, *, data: pin.Data | None = None) -> Momentum:
    """Linear and angular (about the system CoM) momentum, world axes.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,) or (N, nq).
        v: Velocity (nv,) or (N, nv).
        data: Optional work buffer.

    Returns:
        :class:`Momentum` with arrays (3,) or (N, 3).
    """
    if is_batch(robot, q):
        return stack(robot, momentum, q, [(v, robot.model.nv, "v")])
    q = check_q(robot, q)
    v = as_vector(v, robot.model.nv, "v")
    data = data if data is not None else robot.create_data()
    h = pin.computeCentroidalMomentum(robot.model, data, q, v).vector
    return Momentum(h[:3], h[3:])


def com(robot: Any, q: Any, *, data: pin.Data | None = None) -> np.ndarray:
    """System centre of mass in world [m], shape (3,) or (N, 3)."""
    if is_batch(robot, q):
        return stack(robot, com, q)
    q = check_q(robot, q)
    data = data if data is not None else robot.create_data()
    return pin.centerOfMass(robot.model, data, q, False).copy()


def ee_pose(robot: Any, q: Any, *, data: pin.Data | None = None) -> pin.SE3 | np.ndarray:
    """Pose of the end-effector frame in world.

    Returns:
        A ``pin.SE3`` for one configuration; for a batch (N, nq), the homogeneous
        matrices, shape (N, 4, 4).
    """
    if is_batch(robot, q):
        return stack(robot, lambda r, qi, data: ee_pose(r, qi, data=data).homogeneous, q)
    q = check_q(robot, q)
    data = data if data is not None else robot.create_data()
    fid = robot.ee_frame_id
    pin.forwardKinematics(robot.model, data, q)
    return pin.updateFramePlacement(robot.model, data, fid).copy()


def ee_position(robot: Any, q: Any, *, data: pin.Data | None = None) -> np.ndarray:
    """End-effector frame origin in world [m], shape (3,) or (N, 3)."""
    if is_batch(robot, q):
        return stack(robot, ee_position, q)
    return ee_pose(robot, q, data=data).translation.copy()
