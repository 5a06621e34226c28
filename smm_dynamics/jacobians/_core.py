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
  zero momentum is ``M_bb v_b + M_bm theta_dot = 0``. This is Titus 1998's
  Eq. 112-118 (``H_b`` = base block, ``H_bm`` = coupling block) written in
  Pinocchio's coordinates; the GJM is the coordinate-free object and does not
  depend on that choice (Eq. 119-122):

      J* = J_m - J_b M_bb^{-1} M_bm .

Implementation: from the centroidal momentum map (``pin.computeCentroidalMap``),
see :func:`generalized_jacobian`; batch machinery in :mod:`._batch`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics._checks import check_stack
from smm_dynamics._work import buffer
from smm_dynamics.jacobians._accel import kernels
from smm_dynamics.jacobians._batch import CHUNK, chunked, chunked_with_positions, finish, single
from smm_dynamics.jacobians._frames import TASKS, Frames, frame_ids, selected_plan, stacked_rows, task_rows
from smm_dynamics.jacobians._inverse import inverse_one, inverse_small
from smm_dynamics.model.space_manipulator import SpaceManipulator, as_robot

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


def generalized_jacobian(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    *,
    task: str = "position",
    ee_frame: Frames = None,
    data: pin.Data | None = None,
) -> np.ndarray:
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
        ee_frame: End-effector frame: a frame name of ``robot.model`` (default:
            the model's end effector ``robot.ee_frame``), or a sequence of names
            for the multi-task form: the task rows of each frame, stacked in order
            (m = rows per frame x number of frames).
        data: Optional work buffer from ``robot.create_data()``.

    Returns:
        ``J*``, shape (m, n_arm) or (N, m, n_arm): end-effector velocity (world
        axes, at the end-effector frame origin) per arm joint rate [m/s per rad/s
        or m/s per m/s; angular rows rad/s per rad/s or rad/s per m/s].

    Raises:
        ShapeError, InvalidParameter: Bad ``q`` (shape, non-finite, non-unit
            attitude; the row of a stack is named), unknown ``task``, bad ``ee_frame``.
        UnknownFrame: ``ee_frame`` names a frame the model does not have.
        DataMismatch: ``data`` belongs to another model.
        SingularConfiguration: The locked rotational inertia about the system
            centre of mass is singular (never for a physically valid model).
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.generalized_jacobian")
    if type(q) is np.ndarray and q.ndim == 1:  # one configuration: straight to the single path
        return single(robot, q, task, data, generalized_from, ee_frame, "gjm")
    return chunked(robot, q, task, data, generalized_from, ee_frame, "gjm")


def generalized_jacobian_with_offsets(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    *,
    task: str = "position",
    ee_frame: str | None = None,
    data: pin.Data | None = None,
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
        ee_frame: One end-effector frame name (default ``robot.ee_frame``).
        data: Optional work buffer.

    Returns:
        ``(J*, rho)``: ``J*`` of shape (N, m, n_arm) as :func:`generalized_jacobian`;
        ``rho = p_ee - c`` [m], world axes, shape (N, 3) (z = 0 for planar models).

    Raises:
        As :func:`generalized_jacobian`.
    """
    Q, _ = check_stack(robot, q)
    J, c, p = chunked_with_positions(robot, Q, task, data, generalized_from, ee_frame)
    return J, p - c


def generalized_from(
    robot: SpaceManipulator, A: np.ndarray, J: np.ndarray, S: np.ndarray, Q: np.ndarray, single: bool
) -> np.ndarray:
    """GJM from the centroidal map rows ``A``, the stacked task rows ``J`` and the selector ``S`` (2-D or 3-D).

    Centroidal map ``A``: ``[P; L_G] = A v`` (world axes). Two exact identities of a
    rigid base translation make the elimination a closed form:

    * ``L_G`` does not depend on the base linear velocity (``A``'s angular rows vanish
      on ``v_B``), so zero momentum gives ``omega_B = -W theta_dot`` with
      ``W = A_ww^-1 A_wm`` (Eq. 120), then ``v_B = -A_vv^-1 (A_vm - A_vw W) theta_dot`` (Eq. 115);
    * ``A_vv = m_T R`` and ``J_v = [R; 0]`` (the end effector translates with the base),
      so ``J_v A_vv^-1 = S / m_T`` (``U / m_T`` on the linear rows): the ``1/m_T`` terms of Eq. 121.

    With ``L = (S A_v,rest) / m_T``: ``J* = J_m - (J_w - L_w) W - L_m``: six NumPy
    operations on the whole (stacked) arrays and a closed-form 3x3 (planar 1x1) inverse.
    On a stack, the C kernel of :mod:`._accel` computes the same formulas in one pass
    when the extension is built (equal to rounding); the NumPy code is the reference and
    handles what the kernel declines.
    """
    what = "locked inertia about the system CoM"
    mT = robot.total_mass
    if single:  # 2-D slices (cheaper than ellipsis indexing on one configuration)
        nl, nb = (2, 3) if robot.planar else (3, 6)
        L = (A[:nl, nl:] if J.shape[0] == nl else S @ A[:nl, nl:]) / mT  # position of one frame: S = U
        W = inverse_one(A[nl:, nl:nb], Q, what) @ A[nl:, nb:]
        out = J[:, nb:] - (J[:, nl:nb] - L[:, : nb - nl]) @ W
        out -= L[:, nb - nl :]
        return out
    k = 1 if robot.planar else 3
    nb = robot.n_base_v
    nl = nb - k
    K = kernels()
    if K is not None:  # the compiled closed form; a declined configuration is named or scaled below
        plan = selected_plan(robot, None if J.shape[1] == nl else S, J.shape[1])
        out = np.empty((J.shape[0], J.shape[1], J.shape[2] - nb))
        if K.gjm_stack(np.ascontiguousarray(A), np.ascontiguousarray(J), plan, out) < 0:  # C-contiguous float64
            return out
    L = (A[:, :nl, nl:] if J.shape[1] == nl else S @ A[:, :nl, nl:]) / mT  # position of one frame: S = U
    W = inverse_small(A[:, nl:, nl:nb], Q, what) @ A[:, nl:, nb:]
    out = J[:, :, nb:] - (J[:, :, nl:nb] - L[:, :, :k]) @ W
    out -= L[:, :, k:]
    return out


def attitude_controlled_jacobian(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    *,
    task: str = "position",
    ee_frame: Frames = None,
    data: pin.Data | None = None,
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
        ee_frame: Frame name or sequence of names (see :func:`generalized_jacobian`).
        data: Optional work buffer.

    Returns:
        Shape (m, k + n_arm) or (N, m, k + n_arm) with columns
        ``[omega_B, theta_dot]``: base angular velocity in base axes [rad/s]
        (``k = 3``; planar ``k = 1``: ``phi_dot``), then the arm joint rates;
        entries [m/s per rad/s, m/s per m/s; rad/s per rad/s in the angular rows].

    Raises:
        ShapeError, InvalidParameter, UnknownFrame, DataMismatch: As :func:`generalized_jacobian`.
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.attitude_controlled_jacobian")
    if type(q) is np.ndarray and q.ndim == 1:
        return single(robot, q, task, data, attitude_controlled_from, ee_frame, "attitude")
    return chunked(robot, q, task, data, attitude_controlled_from, ee_frame, "attitude")


def attitude_controlled_from(
    robot: SpaceManipulator, A: np.ndarray, J: np.ndarray, S: np.ndarray, Q: np.ndarray, single: bool
) -> np.ndarray:
    """Attitude-controlled Jacobian ``J_rest - (S A_v,rest) / m_T`` (Eq. 141 with ``P_v = m_T U``), 2-D or 3-D.

    On a stack the C kernel of :mod:`._accel` (when built) computes the same divisions and
    subtractions (equal bit for bit: ``S`` only copies rows).
    """
    nl = robot.n_base_v - (1 if robot.planar else 3)  # linear base coordinates: 3 spatial, 2 planar
    K = None if single else kernels()
    if K is not None:
        plan = selected_plan(robot, None if J.shape[1] == nl else S, J.shape[1])
        out = np.empty((J.shape[0], J.shape[1], J.shape[2] - nl))
        K.attitude_stack(np.ascontiguousarray(A), np.ascontiguousarray(J), plan, out)  # C-contiguous float64
        return out
    if J.shape[-2] == nl:  # position of one frame: S = U
        return J[..., nl:] - A[..., :nl, nl:] / robot.total_mass
    return J[..., nl:] - (S @ A[..., :nl, nl:]) / robot.total_mass


def base_controlled_jacobian(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    *,
    task: str = "position",
    ee_frame: Frames = None,
    data: pin.Data | None = None,
) -> np.ndarray:
    """End-effector Jacobian without momentum constraint (fully controlled base, Titus 1998, Eq. 134).

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), shape (nq,) or (N, nq).
        task: ``"position"`` or ``"pose"`` (see :func:`generalized_jacobian`).
        ee_frame: Frame name or sequence of names (see :func:`generalized_jacobian`).
        data: Optional work buffer.

    Returns:
        ``[J_b, J_m]``, shape (m, nv) or (N, m, nv): maps Pinocchio's full ``v``
        (base velocity in base axes, then joint rates) to the end-effector
        velocity in world axes at the end-effector frame origin.

    Raises:
        ShapeError, InvalidParameter, UnknownFrame, DataMismatch: As :func:`generalized_jacobian`.
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.base_controlled_jacobian")
    fids = frame_ids(robot, ee_frame)
    rows = stacked_rows(robot, task, len(fids))
    Q, batch = check_stack(robot, q)
    model = robot.model
    data = buffer(robot, data)
    cfj, gfj, lwa = pin.computeFrameJacobian, pin.getFrameJacobian, pin.LOCAL_WORLD_ALIGNED
    out = []
    for qi in Q:
        if len(fids) == 1:
            out.append(cfj(model, data, qi, fids[0], lwa)[rows])
        else:
            pin.computeJointJacobians(model, data, qi)
            pin.updateFramePlacements(model, data)
            out.append(np.concatenate([gfj(model, data, f, lwa) for f in fids])[rows])
    if not out:
        return np.empty((0, len(task_rows(robot, task)) * len(fids), model.nv))
    return finish(np.stack(out), batch)
