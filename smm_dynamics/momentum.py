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
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = ["Momentum", "com", "ee_pose", "ee_position", "free_floating_velocity", "momentum"]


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


def _base_momentum(robot: Any, q: np.ndarray, h: Momentum, c: np.ndarray) -> np.ndarray:
    """Requested momentum as the spatial momentum at the base frame, base axes: the base rows of ``M v``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,).
        h: Linear momentum (world axes) and angular momentum about the system CoM
            (world axes), each (3,).
        c: System centre of mass in world [m], (3,).

    Returns:
        ``[P_B (3), L_B (3)]`` (spatial) or ``[P_Bx, P_By, L_Bz]`` (planar), where
        ``L_B = L_c + (c - o_B) x P`` is taken about the base frame origin ``o_B``.
    """
    R = robot.base_rotation(q)
    o = np.zeros(3)
    o[: 2 if robot.planar else 3] = q[: 2 if robot.planar else 3]
    P = np.asarray(h.linear, dtype=float)
    L = np.asarray(h.angular, dtype=float) + np.cross(c - o, P)
    hb = np.concatenate([R.T @ P, R.T @ L])
    return hb[[0, 1, 5]] if robot.planar else hb


def free_floating_velocity(
    robot: Any,
    q: Any,
    theta_dot: Any,
    *,
    momentum: Momentum | None = None,
    data: pin.Data | None = None,
) -> np.ndarray:
    """Full velocity of a free-floating SMM from its joint rates and its (conserved) momentum.

    Solves the base rows of ``M v = h_B`` for the base velocity, where ``h_B`` is
    the total spatial momentum at the base frame (zero by default: seed 002
    Eqs. 113-120; a non-zero momentum is the case seed 002 leaves as future work).

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), Pinocchio layout, (nq,) or (N, nq).
        theta_dot: Arm joint rates [rad/s or m/s], (n_arm,) or (N, n_arm).
        momentum: Requested momentum (default zero): ``linear`` in world axes
            [kg m/s] and ``angular`` about the system centre of mass in world axes
            [N m s], each (3,) or (N, 3). For planar models only the in-plane
            components ``linear x, y`` and ``angular z`` can be imposed; non-zero
            other components are ignored with a warning.
        data: Optional work buffer.

    Returns:
        ``v``, (nv,) or (N, nv): ``[v_B, omega_B (base axes), theta_dot]`` (planar
        ``[vx_B, vy_B, phi_dot, theta_dot]``) with ``v[n_base_v:] == theta_dot``.

    Raises:
        ShapeError, InvalidParameter: Bad shapes or non-finite values.
    """
    batch = is_batch(robot, q)
    Q = np.atleast_2d(np.asarray(q, dtype=float))
    if Q.ndim != 2 or Q.shape[1] != robot.model.nq:
        raise ShapeError("q", f"({robot.model.nq},) or (N, {robot.model.nq})", np.shape(q))
    N = Q.shape[0]
    Q = np.stack([check_q(robot, qi) for qi in Q]) if N else Q
    n, nb = robot.n_arm, robot.n_base_v
    TH = np.asarray(theta_dot, dtype=float)
    if TH.shape == (n,):
        TH = np.broadcast_to(TH, (N, n))
    if TH.shape != (N, n):
        raise ShapeError("theta_dot", f"({n},)" + (f" or ({N}, {n})" if batch else ""), np.shape(theta_dot))
    if not np.isfinite(TH).all():
        raise InvalidParameter("theta_dot", TH.tolist(), "must be finite")
    H = None
    if momentum is not None:
        try:
            lin = np.broadcast_to(np.asarray(momentum.linear, dtype=float), (N, 3))
            ang = np.broadcast_to(np.asarray(momentum.angular, dtype=float), (N, 3))
        except (ValueError, AttributeError) as exc:
            got = np.shape(getattr(momentum, "linear", momentum))
            raise ShapeError("momentum", f"Momentum with linear, angular of shape (3,) or ({N}, 3)", got) from exc
        if not (np.isfinite(lin).all() and np.isfinite(ang).all()):
            raise InvalidParameter("momentum", momentum, "must be finite")
        if robot.planar and (np.abs(lin[:, 2]).max(initial=0) > 0 or np.abs(ang[:, :2]).max(initial=0) > 0):
            import warnings

            warnings.warn(
                "free_floating_velocity: planar model, the components linear z and angular x, y of "
                "the requested momentum cannot be imposed and are ignored",
                stacklevel=2,
            )
        H = np.empty((N, nb))
    data = data if data is not None else robot.create_data()
    model = robot.model
    Mbb = np.empty((N, nb, nb))
    Mbm = np.empty((N, nb, n))
    for i in range(N):
        M = pin.crba(model, data, Q[i])
        Mbb[i] = M[:nb, :nb]
        Mbm[i] = M[:nb, nb:]
        if H is not None:
            c = pin.centerOfMass(model, data, Q[i], False)
            H[i] = _base_momentum(robot, Q[i], Momentum(lin[i], ang[i]), c)
    rhs = -np.einsum("nij,nj->ni", Mbm, TH)
    if H is not None:
        rhs += H
    vb = np.linalg.solve(Mbb, rhs[..., None])[..., 0]
    V = np.concatenate([vb, TH], axis=1)
    return V if batch else V[0]
