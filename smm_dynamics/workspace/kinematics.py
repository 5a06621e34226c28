"""The workspace map's Jacobians, radii and their derivatives, from Pinocchio (private).

Every evaluation of the map (the sample sweep, root finding, Newton, tracing,
band polishing) goes through :func:`evaluate` or, where derivatives are needed,
:func:`linearise`, which stack the arm samples into Pinocchio configurations
(base at the world origin, identity attitude) and use

* the centroidal momentum map ``A`` (``pin.computeCentroidalMap``) and the
  end-effector frame Jacobian ``J`` (``pin.getFrameJacobian``) of one kinematic
  pass, assembled into the GJM (Titus 1998, Eq. 121, both momenta zero; by
  ``jacobians._core.generalized_from``) or the attitude-controlled Jacobian
  (Eq. 141: linear momentum zero, columns ``[omega_B, theta_dot]``);
* for the end-effector offset from the system centre of mass,
  ``rho = p_ee - c`` (world axes), the base-rate block
  ``B = J_w - A_vw / m_T``, which equals ``-[rho]x`` at identity base attitude
  (a base rotation about the fixed CoM moves the end effector by
  ``omega x rho``): no position is read per configuration
  (:func:`ee_offsets`, ``pin.centerOfMass`` and ``pin.updateFramePlacement``,
  is kept as the reference);
* for derivatives, the time variations of ``A`` along unit arm rates and the
  closed-form partials of ``J`` (:func:`smm_dynamics.jacobians.derivatives.arm_rate_derivatives`), and
  ``d rho / d theta = J_theta - A_v,theta / m_T`` (base held).

The singular values of these Jacobians and ``|rho|`` do not depend on the base
pose (Titus 1998, Eq. 125), so the identity base pose loses nothing. Only the
linear algebra on the stacks (smallest singular value, determinant) is done
here, with NumPy. The robot (a :class:`~smm_dynamics.model.SpaceManipulator`,
whose ``pin.Model`` pickles exactly) is what worker processes and Dask workers
receive.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics._checks import check_stack
from smm_dynamics._work import buffer
from smm_dynamics.jacobians import attitude_controlled_jacobian, generalized_jacobian
from smm_dynamics.jacobians._batch import CHUNK, collect_centroidal
from smm_dynamics.jacobians._core import generalized_from
from smm_dynamics.jacobians._frames import Frames
from smm_dynamics.jacobians.derivatives import arm_rate_derivatives, gjm_and_derivative
from smm_dynamics.model.space_manipulator import frame_id
from smm_dynamics.workspace.arms import ArmSelection
from smm_dynamics.workspace.measure import MODES, check_mode

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "FD_JACOBIAN_STEP",
    "Spec",
    "as_spec",
    "base_dim",
    "configurations",
    "ee_offsets",
    "evaluate",
    "jacobian_for_mode",
    "linearise",
    "offsets_from_attitude_columns",
    "signed_det",
    "task_dim",
]


#: Central-difference step [rad or m] of the Jacobian derivative for the tasks Pinocchio's time
#: variations are not assembled for here (``task="pose"``, an ``ee_frame`` given without an arm).
FD_JACOBIAN_STEP = 1e-6


@dataclass(frozen=True)
class Spec:
    """Which Jacobian's rank loss is sought: the mode, the task rows and the end-effector frame(s).

    Attributes:
        mode: One of :data:`~smm_dynamics.workspace.measure.MODES`.
        task: ``"position"`` (2 rows planar, 3 spatial) or ``"pose"``.
        ee_frame: Frame name or names (stacked rows), None for the robot's end effector.
        arm: The mapped arm of a multi-arm SMM (its joints the coordinates, the others
            held; :mod:`~smm_dynamics.workspace.arms`), None: every arm joint.
    """

    mode: str = "free-floating"
    task: str = "position"
    ee_frame: Frames = None
    arm: ArmSelection | None = None

    @property
    def analytic(self) -> bool:
        """Position rows of the robot's end effector: Pinocchio's centroidal map and its time variations."""
        return self.task == "position" and self.ee_frame is None and self.arm is None


def as_spec(mode: str | Spec) -> Spec:
    """A :class:`Spec` from a mode name (position task, the robot's end effector) or a Spec.

    Raises:
        InvalidParameter: An unknown mode.
    """
    spec = mode if isinstance(mode, Spec) else Spec(mode)
    check_mode(spec.mode, MODES)
    return spec


def jacobian_for_mode(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    *,
    mode: str = "free-floating",
    task: str = "position",
    ee_frame: Frames = None,
    data: pin.Data | None = None,
) -> np.ndarray:
    """The arm Jacobian whose rank loss is a dynamic singularity in ``mode``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), shape (nq,) or (N, nq).
        mode: ``"free-floating"``: the GJM (Titus 1998, Eq. 122), (m, n_arm).
            ``"attitude-controlled"``: the whole attitude-controlled Jacobian
            ``[omega_B, theta_dot]`` (Titus 1998, Eqs. 141-142, 166), (m, k + n_arm): the
            base attitude is a controlled input, as in Sec. 4.6.2, whose rank loss
            happens at isolated arm configurations (for titus_rr all three
            "generalized link" vectors collinear: four points, p. 4.6.2).
            ``"attitude-held"``: its arm columns only, (m, n_arm): joint rates with
            the base attitude held fixed (``omega_B = 0``); for a two-link arm its
            singular set is the lines ``theta_2 = const`` of Eq. 182.
        task: ``"position"`` or ``"pose"``.
        ee_frame: End-effector frame name, or a sequence of names (stacked rows; see
            :func:`~smm_dynamics.jacobians.generalized_jacobian`); default ``robot.ee_frame``.
        data: Optional work buffer.

    Returns:
        Shape (m, n_arm) or (N, m, n_arm) (``k + n_arm`` columns when attitude-controlled).

    Raises:
        InvalidParameter: ``mode`` is not one of :data:`~smm_dynamics.workspace.measure.MODES`.
    """
    check_mode(mode, MODES)
    if mode == "free-floating":
        return generalized_jacobian(robot, q, task=task, ee_frame=ee_frame, data=data)
    J = attitude_controlled_jacobian(robot, q, task=task, ee_frame=ee_frame, data=data)
    return J if mode == "attitude-controlled" else J[..., base_dim(robot) :]


def task_dim(robot: SpaceManipulator) -> int:
    """Rows of the position Jacobian: 2 planar (x, y), 3 spatial."""
    return 2 if robot.planar else 3


def base_dim(robot: SpaceManipulator) -> int:
    """Columns of base angular velocity in the attitude-controlled Jacobian: 1 planar, 3 spatial."""
    return 1 if robot.planar else 3


def configurations(robot: SpaceManipulator, theta: np.ndarray) -> np.ndarray:
    """Pinocchio configurations with the base at the world origin, identity attitude.

    Args:
        robot: The SpaceManipulator.
        theta: Arm joint positions [rad or m], shape (N, n_arm).

    Returns:
        ``q`` stack, shape (N, nq).
    """
    theta = np.asarray(theta, dtype=float)
    Q = np.empty((theta.shape[0], robot.model.nq))
    Q[:, : robot.n_base_q] = pin.neutral(robot.model)[: robot.n_base_q]
    Q[:, robot.n_base_q :] = theta
    return Q


def ee_offsets(
    robot: SpaceManipulator, Q: np.ndarray, data: pin.Data | None = None, frame: int | None = None
) -> np.ndarray:
    """End-effector frame origin relative to the system centre of mass, world axes [m].

    Args:
        robot: The SpaceManipulator.
        Q: Configurations, shape (N, nq).
        data: Optional Pinocchio work buffer.
        frame: Pinocchio frame index of the end effector; None: ``robot.ee_frame_id``.

    Returns:
        ``rho = p_ee - c``, shape (N, 3) (z = 0 for planar models).
    """
    model = robot.model
    data = buffer(robot, data)
    fid = robot.ee_frame_id if frame is None else frame
    com, ufp = pin.centerOfMass, pin.updateFramePlacement
    out: list[np.ndarray] = []
    push = out.append
    for q in Q:
        push(com(model, data, q, False))  # forward kinematics (positions) and the system CoM
        push(ufp(model, data, fid).translation)
    if not out:
        return np.zeros((0, 3))
    P = np.array(out).reshape(Q.shape[0], 2, 3)
    return P[:, 1] - P[:, 0]


def offsets_from_attitude_columns(robot: SpaceManipulator, J: np.ndarray) -> np.ndarray:
    """``rho`` read off the base-rate columns of attitude-controlled Jacobians at identity base attitude.

    With the system CoM fixed (zero linear momentum), a base angular velocity
    ``omega`` (base axes = world axes here) moves the end effector by
    ``omega x rho``: the first ``k`` columns of ``J`` are ``-[rho]x`` (spatial,
    3 x 3) or ``z x rho = (-rho_y, rho_x)`` (planar), Titus 1998, Eq. 141.

    Args:
        robot: The SpaceManipulator.
        J: Attitude-controlled position Jacobians at identity base attitude, (N, m, k + n_arm).

    Returns:
        ``rho`` [m], world axes, (N, 3).
    """
    rho = np.zeros((J.shape[0], 3))
    if robot.planar:
        rho[:, 0], rho[:, 1] = J[:, 1, 0], -J[:, 0, 0]
    else:
        rho[:, 0], rho[:, 1], rho[:, 2] = J[:, 1, 2], J[:, 2, 0], J[:, 0, 1]
    return rho


def _free_floating_block(robot: SpaceManipulator, Q: np.ndarray, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
    """GJM and ``rho`` of one block of checked configurations at identity base attitude (private)."""
    A, J6 = collect_centroidal(robot, Q, data=data)
    J = J6[:, : task_dim(robot)]  # position rows x, y(, z): contiguous
    k = base_dim(robot)
    nl, nb = robot.n_base_v - k, robot.n_base_v
    # the base-rate block B = J_w - A_vw / m_T (linear rows) is -[rho]x at identity base attitude (Eq. 141)
    B = J[:, :, nl:nb] - A[:, :nl, nl:nb] / robot.total_mass
    # position rows of one frame: the selector S is the identity (generalized_from ignores it)
    return generalized_from(robot, A, J, None, Q, False), offsets_from_attitude_columns(robot, B)


def evaluate(
    robot: SpaceManipulator, theta: np.ndarray, mode: str | Spec = "free-floating"
) -> tuple[np.ndarray, np.ndarray]:
    """Momentum-constrained position Jacobian and end-effector offset from the system CoM.

    Args:
        robot: The SpaceManipulator.
        theta: Arm joint positions [rad or m], shape (N, n_arm).
        mode: ``"free-floating"`` (GJM, both momenta zero),
            ``"attitude-controlled"`` (linear momentum zero, base angular velocity an input),
            ``"attitude-held"`` (its arm columns), or a :class:`Spec` (other tasks and
            frames: :func:`jacobian_for_mode`, and ``rho`` by :func:`ee_offsets`).

    Returns:
        ``(J, rho)``: ``J`` of shape (N, m, n_arm) (free-floating) or
        (N, m, k + n_arm) (attitude-controlled, columns ``[omega_B, theta_dot]``),
        end-effector velocity in world axes [m/s per rad/s or per m/s],
        ``m = 2`` planar (rows x, y) or 3; ``rho`` the end-effector position
        relative to the system CoM [m], world axes, shape (N, 3), read off the
        base-rate columns of the same Jacobians (no second kinematic pass).
    """
    spec = as_spec(mode)
    if spec.arm is not None:
        return _arm_block(robot, theta, spec)
    Q = configurations(robot, theta)
    data = buffer(robot, None)  # this thread's work buffer (smm_dynamics._work)
    if not spec.analytic:
        J = jacobian_for_mode(robot, Q, mode=spec.mode, task=spec.task, ee_frame=spec.ee_frame, data=data)
        fid = frame_id(robot.model, spec.ee_frame) if isinstance(spec.ee_frame, str) else None
        return J, ee_offsets(robot, Q, data, fid)
    if spec.mode != "free-floating":  # the base-rate columns hold rho: no second kinematic pass
        J = attitude_controlled_jacobian(robot, Q, data=data)
        k = base_dim(robot) if spec.mode == "attitude-held" else 0
        return J[:, :, k:], offsets_from_attitude_columns(robot, J)
    Q, _ = check_stack(robot, Q)
    if Q.shape[0] <= CHUNK:
        return _free_floating_block(robot, Q, data)
    parts = [_free_floating_block(robot, Q[s : s + CHUNK], data) for s in range(0, Q.shape[0], CHUNK)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _arm_block(robot: SpaceManipulator, theta: np.ndarray, spec: Spec) -> tuple[np.ndarray, np.ndarray]:
    """:func:`evaluate` for one arm of a multi-arm SMM, the other arms held (``spec.arm`` set).

    The other arms' rates are zero, so the Jacobian is the mapped arm's columns
    (after any base-rate columns) of the full-system one for ``spec.arm.ee_frame``.
    """
    arm = spec.arm
    Q = configurations(robot, arm.expand(theta))
    data = buffer(robot, None)  # this thread's work buffer (smm_dynamics._work)
    J = jacobian_for_mode(robot, Q, mode=spec.mode, task=spec.task, ee_frame=arm.ee_frame, data=data)
    k = base_dim(robot) if spec.mode == "attitude-controlled" else 0
    rho = ee_offsets(robot, Q, data, frame_id(robot.model, arm.ee_frame))
    return J[..., arm.jacobian_columns(k)], rho


def linearise(
    robot: SpaceManipulator, theta: np.ndarray, mode: str | Spec = "free-floating"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Jacobians and end-effector offsets with their analytic derivatives in the mapped arm coordinates.

    The derivatives are the time variations of Pinocchio's centroidal map along
    each unit rate of a mapped arm joint (base held at the origin, identity
    attitude, other arms held) and the frame Jacobian's partials in closed form
    (:func:`~smm_dynamics.jacobians.derivatives.arm_rate_derivatives`), combined by
    :func:`smm_dynamics.jacobians.derivatives.gjm_and_derivative`. For one arm
    of several (``Spec.arm``) the full-system derivatives are taken for that
    arm's end effector and the mapped arm's columns kept, as :func:`evaluate`
    keeps its Jacobian's: the held arms' rates are zero, so their columns never
    enter, and differentiating in a mapped coordinate commutes with selecting columns.

    Args:
        robot: The SpaceManipulator.
        theta: Mapped arm joint positions (N, n) [rad or m].
        mode: A mode name or :class:`Spec`, as :func:`evaluate`; a Spec with
            pose rows or an ``ee_frame`` but no ``arm`` is differentiated by
            central differences (step :data:`FD_JACOBIAN_STEP`, error ~1e-12 relative).

    Returns:
        ``(J, dJ, rho, drho)``: ``J`` as :func:`evaluate` (N, m, kc); ``dJ``
        (N, m, kc, n) with ``dJ[..., l] = dJ/dtheta_l``; ``rho`` (N, 3) [m];
        ``drho`` (N, 3, n) [m per rad or m per m], world axes.
    """
    spec = as_spec(mode)
    theta = np.asarray(theta, dtype=float)
    if not (spec.analytic or (spec.task == "position" and spec.arm is not None)):
        return _central_differences(robot, theta, spec)
    arm = spec.arm
    Q = configurations(robot, theta if arm is None else arm.expand(theta))
    N, n = theta.shape
    cols = np.arange(n) if arm is None else np.array(arm.columns)  # mapped columns of the arm joints
    fid = None if arm is None else frame_id(robot.model, arm.ee_frame)
    A, J, dA, dJ = arm_rate_derivatives(robot, Q, cols, fid)
    k = base_dim(robot)
    nl, nb, mT = robot.n_base_v - k, robot.n_base_v, robot.total_mass
    drho = np.zeros((N, 3, n))
    # base held: d rho / d theta = J_ee,theta - J_com,theta (A's linear rows are m_T J_com)
    drho[:, :nl] = J[:, :nl, nb + cols] - A[:, :nl, nb + cols] / mT
    if spec.mode != "free-floating":
        Jc = J[:, :, nl:].copy()
        Jc[:, :nl] -= A[:, :nl, nl:] / mT
        dJc = dJ[:, :, :, nl:].copy()
        dJc[:, :, :nl] -= dA[:, :, :nl, nl:] / mT
        keep = list(range(0 if spec.mode == "attitude-controlled" else k, k)) + [k + c for c in cols]
        return Jc[:, :, keep], np.moveaxis(dJc, 1, -1)[:, :, keep], offsets_from_attitude_columns(robot, Jc), drho
    G, dG, B, _ = gjm_and_derivative(robot, A, J, dA, dJ, Q)
    return G[..., cols], np.moveaxis(dG, 1, -1)[:, :, cols], offsets_from_attitude_columns(robot, B), drho


def _central_differences(
    robot: SpaceManipulator, theta: np.ndarray, spec: Spec
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`linearise` for any :class:`Spec`, by central differences of :func:`evaluate` (one batched pass)."""
    N, n = theta.shape
    h = FD_JACOBIAN_STEP
    E = np.eye(n) * h
    X = np.concatenate([theta[:, None, :], theta[:, None, :] + E, theta[:, None, :] - E], axis=1)
    J, rho = evaluate(robot, X.reshape(-1, n), spec)
    J, rho = J.reshape(N, 2 * n + 1, *J.shape[1:]), rho.reshape(N, 2 * n + 1, 3)
    dJ = np.moveaxis((J[:, 1 : n + 1] - J[:, n + 1 :]) / (2 * h), 1, -1)
    drho = np.moveaxis((rho[:, 1 : n + 1] - rho[:, n + 1 :]) / (2 * h), 1, -1)
    return J[:, 0], dJ, rho[:, 0], drho


def signed_det(J: np.ndarray) -> np.ndarray | None:
    """Determinant of each square matrix of a stack (N, m, m), or None when not square."""
    if J.shape[1] != J.shape[2]:
        return None
    if J.shape[1] == 2:
        return J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    return np.linalg.det(J)
