"""End-effector Jacobian split and the momentum-constrained Jacobians (Titus 1998, Sections 4.1, 4.6).

Conventions (``docs/jacobians.md``):

* ``q``, ``v`` are Pinocchio's vectors of ``robot.model``. Free-flyer
  ``v = [v_B (3), omega_B (3), theta_dot]`` (base axes); planar
  ``v = [vx_B, vy_B, phi_dot, theta_dot]``.
* Task velocities are in world axes at the end-effector frame origin
  (``pin.LOCAL_WORLD_ALIGNED``). ``task="position"``: linear velocity, rows
  ``x, y, z`` (``x, y`` planar). ``task="pose"``: linear over angular velocity,
  rows ``x, y, z, wx, wy, wz`` (``x, y, phi`` planar).
* In Pinocchio's layout the first ``n_base_v`` rows of ``M v`` are the total
  spatial momentum of the system expressed at the base frame (base axes), so
  zero momentum is ``M_bb v_b + M_bm theta_dot = 0``. This is Titus's (1998)
  Eq. 112-118 (``H_b`` = base block, ``H_bm`` = coupling block) written in
  Pinocchio's coordinates; the GJM is the coordinate-free object and does not
  depend on that choice (Eq. 119-122):

      J* = J_m - J_b M_bb^{-1} M_bm .

Implementation: from the centroidal momentum map (``pin.computeCentroidalMap``),
see :func:`generalized_jacobian`; batch machinery in :mod:`._batch`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from smm_dynamics.jacobians._args import check_configurations
from smm_dynamics.jacobians._batch import (
    CHUNK,
    TASKS,
    chunked,
    chunked_with_positions,
    finish,
    inverse_one,
    inverse_small,
    task_rows,
)

__all__ = [
    "CHUNK",
    "TASKS",
    "attitude_controlled_from",
    "attitude_controlled_jacobian",
    "base_controlled_jacobian",
    "generalized_from",
    "generalized_jacobian",
    "task_rows",
]


def generalized_jacobian(robot: Any, q: Any, *, task: str = "position", data: pin.Data | None = None) -> np.ndarray:
    """Generalized Jacobian Matrix (GJM) of a free-floating SMM with zero momentum.

    Titus 1998, Eqs. 112-122: the base velocity is eliminated by conservation of the
    total linear and angular momentum (both zero), ``v_b = -M_bb^{-1} M_bm theta_dot``,
    so that ``x_dot = J* theta_dot`` with ``J* = J_m - J_b M_bb^{-1} M_bm``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), Pinocchio layout, shape (nq,) or (N, nq).
        task: ``"position"`` (linear velocity of the end-effector frame origin,
            world axes, [m/s]) or ``"pose"`` (linear over angular velocity, world
            axes, [m/s, rad/s]); planar models keep rows ``x, y`` (and ``phi``).
        data: Optional work buffer from ``robot.create_data()``.

    Returns:
        ``J*``, shape (m, n_arm) or (N, m, n_arm): end-effector velocity (world
        axes, at the end-effector frame origin) per arm joint rate [m/s per rad/s
        or m/s per m/s; angular rows rad/s per rad/s or rad/s per m/s].

    Raises:
        ShapeError, InvalidParameter: Bad ``q`` (shape, non-finite, non-unit
            attitude; the row of a stack is named) or unknown ``task``.
        SingularConfiguration: The locked rotational inertia about the system
            centre of mass is singular (never for a physically valid model).
    """
    return chunked(robot, q, task, data, generalized_from)


def generalized_jacobian_with_offsets(
    robot: Any, q: Any, *, task: str = "position", data: pin.Data | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """GJM of a stack together with the end-effector offset from the system CoM, from one Pinocchio pass (private).

    Same GJM as :func:`generalized_jacobian` (same checks, same chunks); ``rho``
    comes from the system CoM (``data.com[0]``) and the end-effector placement
    (``data.oMf``) that ``pin.computeCentroidalMap`` and ``pin.getFrameJacobian``
    leave in ``data``, instead of a second ``pin.centerOfMass`` /
    ``pin.updateFramePlacement`` pass.

    Args:
        robot: The SpaceManipulator.
        q: Configurations, shape (N, nq) (a single (nq,) is taken as N = 1).
        task: ``"position"`` or ``"pose"``.
        data: Optional work buffer.

    Returns:
        ``(J*, rho)``: ``J*`` of shape (N, m, n_arm) as :func:`generalized_jacobian`;
        ``rho = p_ee - c`` [m], world axes, shape (N, 3) (z = 0 for planar models).

    Raises:
        As :func:`generalized_jacobian`.
    """
    Q, _ = check_configurations(robot, q)
    J, c, p = chunked_with_positions(robot, Q, task, data, generalized_from)
    return J, p - c


def generalized_from(robot: Any, A: np.ndarray, J: np.ndarray, Q: np.ndarray, single: bool) -> np.ndarray:
    """GJM from the centroidal map rows ``A`` and task Jacobian ``J`` (2-D single, 3-D stacked)."""
    k = 1 if robot.planar else 3
    nl = robot.n_base_v - k
    nb = robot.n_base_v
    # Centroidal map A: [P; L_G] = A v (world axes). Two exact identities of a rigid base
    # translation make the elimination cheap:
    # * L_G does not depend on the base linear velocity (A's angular rows vanish on v_B), so
    #   zero momentum gives omega_B = -W theta_dot with W = A_ww^-1 A_wm (Eq. 120), then
    #   v_B = -A_vv^-1 (A_vm - A_vw W) theta_dot (Eq. 115);
    # * A_vv = m_T R and J_v = [R; 0] (the end effector translates with the base), so
    #   J_v A_vv^-1 = [U / m_T; 0]: the 1/m_T J_v (P_omega ... - P_theta) terms of Eq. 121.
    what = "locked inertia about the system CoM"
    A_ww = A[..., nl:, nl:nb]
    inv = inverse_one(A_ww, Q, what) if single else inverse_small(A_ww, Q, what)
    W = inv @ A[..., nl:, nb:]
    mT = robot.total_mass
    B = J[..., nl:nb].copy()
    B[..., :nl, :] -= A[..., :nl, nl:nb] / mT
    out = J[..., nb:] - B @ W
    out[..., :nl, :] -= A[..., :nl, nb:] / mT
    return out


def attitude_controlled_jacobian(
    robot: Any, q: Any, *, task: str = "position", data: pin.Data | None = None
) -> np.ndarray:
    """Jacobian of an SMM whose base attitude is actuated and whose linear momentum is zero.

    Titus 1998, Section 4.6.2 (Eqs. 139-142; ``J1`` of Eq. 233): no external force
    acts on the system, so the linear momentum (zero) eliminates the base
    translation, ``v_B = -(1/m) M_lin,rest [omega_B; theta_dot]``, while the base
    angular velocity stays an input (actuated by CMGs or reaction wheels).

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), shape (nq,) or (N, nq).
        task: ``"position"`` or ``"pose"`` (see :func:`generalized_jacobian`).
        data: Optional work buffer.

    Returns:
        Shape (m, k + n_arm) or (N, m, k + n_arm) with columns
        ``[omega_B, theta_dot]``: base angular velocity in base axes [rad/s]
        (``k = 3``; planar ``k = 1``: ``phi_dot``), then the arm joint rates;
        entries [m/s per rad/s, m/s per m/s; rad/s per rad/s in the angular rows].

    Raises:
        ShapeError, InvalidParameter: Bad ``q`` (shape, non-finite, non-unit
            attitude; the row of a stack is named) or unknown ``task``.
    """
    return chunked(robot, q, task, data, attitude_controlled_from)


def attitude_controlled_from(robot: Any, A: np.ndarray, J: np.ndarray, Q: np.ndarray, single: bool) -> np.ndarray:
    """Attitude-controlled Jacobian from ``A`` and ``J`` (2-D single, 3-D stacked)."""
    k = 1 if robot.planar else 3
    nl = robot.n_base_v - k  # linear base coordinates: 3 spatial, 2 planar
    # zero linear momentum: v_B = -A_vv^-1 A_v,rest [omega_B; theta_dot] and J_v A_vv^-1 = [U / m_T; 0]
    # (see generalized_from): Eq. 141 with P_v = m_T U.
    out = J[..., nl:].copy()
    out[..., :nl, :] -= A[..., :nl, nl:] / robot.total_mass
    return out


def base_controlled_jacobian(robot: Any, q: Any, *, task: str = "position", data: pin.Data | None = None) -> np.ndarray:
    """End-effector Jacobian without momentum constraint (fully controlled base, Titus 1998, Eq. 134).

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), shape (nq,) or (N, nq).
        task: ``"position"`` or ``"pose"`` (see :func:`generalized_jacobian`).
        data: Optional work buffer.

    Returns:
        ``[J_b, J_m]``, shape (m, nv) or (N, m, nv): maps Pinocchio's full ``v``
        (base velocity in base axes, then joint rates) to the end-effector
        velocity in world axes at the end-effector frame origin.

    Raises:
        ShapeError, InvalidParameter: Bad ``q`` or unknown ``task``.
    """
    rows = task_rows(robot, task)
    Q, batch = check_configurations(robot, q)
    model = robot.model
    data = data if data is not None else robot.create_data()
    fid = robot.ee_frame_id
    out = np.empty((Q.shape[0], len(rows), model.nv))
    for i in range(Q.shape[0]):
        out[i] = pin.computeFrameJacobian(model, data, Q[i], fid, pin.LOCAL_WORLD_ALIGNED)[rows]
    return finish(out, batch)
