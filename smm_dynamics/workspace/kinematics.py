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
* for derivatives, the time variations of ``A`` and ``J`` along unit arm rates
  (:mod:`smm_dynamics.jacobians.derivatives`), and
  ``d rho / d theta = J_theta - A_v,theta / m_T`` (base held).

The singular values of these Jacobians and ``|rho|`` do not depend on the base
pose (Titus 1998, Eq. 125), so the identity base pose loses nothing. Only the
linear algebra on the stacks (smallest singular value, determinant) is done
here, with NumPy. The robot (a :class:`~smm_dynamics.model.SpaceManipulator`,
whose ``pin.Model`` pickles exactly) is what worker processes and Dask workers
receive.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from smm_dynamics.jacobians import attitude_controlled_jacobian
from smm_dynamics.jacobians._args import check_configurations
from smm_dynamics.jacobians._batch import CHUNK, collect_centroidal
from smm_dynamics.jacobians._core import generalized_from
from smm_dynamics.jacobians.derivatives import gjm_and_derivative, stack_derivatives

__all__ = [
    "base_dim",
    "configurations",
    "ee_offsets",
    "evaluate",
    "linearise",
    "offsets_from_attitude_columns",
    "sigma_min",
    "signed_det",
    "task_dim",
]


def task_dim(robot: Any) -> int:
    """Rows of the position Jacobian: 2 planar (x, y), 3 spatial."""
    return 2 if robot.planar else 3


def base_dim(robot: Any) -> int:
    """Columns of base angular velocity in the attitude-controlled Jacobian: 1 planar, 3 spatial."""
    return 1 if robot.planar else 3


def configurations(robot: Any, theta: np.ndarray) -> np.ndarray:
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


def ee_offsets(robot: Any, Q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
    """End-effector frame origin relative to the system centre of mass, world axes [m].

    Args:
        robot: The SpaceManipulator.
        Q: Configurations, shape (N, nq).
        data: Optional Pinocchio work buffer.

    Returns:
        ``rho = p_ee - c``, shape (N, 3) (z = 0 for planar models).
    """
    model = robot.model
    data = data if data is not None else robot.create_data()
    fid = robot.ee_frame_id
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


def offsets_from_attitude_columns(robot: Any, J: np.ndarray) -> np.ndarray:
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


def _free_floating_block(robot: Any, Q: np.ndarray, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
    """GJM and ``rho`` of one block of checked configurations at identity base attitude (private)."""
    A, J6 = collect_centroidal(robot, Q, data=data)
    J = J6[:, : task_dim(robot)]  # position rows x, y(, z): contiguous
    k = base_dim(robot)
    nl, nb = robot.n_base_v - k, robot.n_base_v
    # the base-rate block B = J_w - A_vw / m_T (linear rows) is -[rho]x at identity base attitude (Eq. 141)
    B = J[:, :, nl:nb] - A[:, :nl, nl:nb] / robot.total_mass
    # position rows of one frame: the selector S is the identity (generalized_from ignores it)
    return generalized_from(robot, A, J, None, Q, False), offsets_from_attitude_columns(robot, B)


def evaluate(robot: Any, theta: np.ndarray, mode: str = "free-floating") -> tuple[np.ndarray, np.ndarray]:
    """Momentum-constrained position Jacobian and end-effector offset from the system CoM.

    Args:
        robot: The SpaceManipulator.
        theta: Arm joint positions [rad or m], shape (N, n_arm).
        mode: ``"free-floating"`` (GJM, both momenta zero) or
            ``"attitude-controlled"`` (linear momentum zero, base angular velocity an input).

    Returns:
        ``(J, rho)``: ``J`` of shape (N, m, n_arm) (free-floating) or
        (N, m, k + n_arm) (attitude-controlled, columns ``[omega_B, theta_dot]``),
        end-effector velocity in world axes [m/s per rad/s or per m/s],
        ``m = 2`` planar (rows x, y) or 3; ``rho`` the end-effector position
        relative to the system CoM [m], world axes, shape (N, 3), read off the
        base-rate columns of the same Jacobians (no second kinematic pass).
    """
    Q = configurations(robot, theta)
    data = robot.create_data()
    if mode == "attitude-controlled":  # the base-rate columns hold rho: no second kinematic pass
        J = attitude_controlled_jacobian(robot, Q, data=data)
        return J, offsets_from_attitude_columns(robot, J)
    Q, _ = check_configurations(robot, Q)
    if Q.shape[0] <= CHUNK:
        return _free_floating_block(robot, Q, data)
    parts = [_free_floating_block(robot, Q[s : s + CHUNK], data) for s in range(0, Q.shape[0], CHUNK)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def linearise(
    robot: Any, theta: np.ndarray, mode: str = "free-floating"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Jacobians and end-effector offsets with their analytic derivatives in the arm coordinates.

    The derivatives are the time variations of Pinocchio's centroidal map and
    frame Jacobian along each unit arm rate (base held at the origin, identity
    attitude), combined by :func:`smm_dynamics.jacobians.derivatives.gjm_and_derivative`.

    Args:
        robot: The SpaceManipulator.
        theta: Arm joint positions (N, n) [rad or m].
        mode: ``"free-floating"`` or ``"attitude-controlled"``.

    Returns:
        ``(J, dJ, rho, drho)``: ``J`` as :func:`evaluate` (N, m, kc); ``dJ``
        (N, m, kc, n) with ``dJ[..., l] = dJ/dtheta_l``; ``rho`` (N, 3) [m];
        ``drho`` (N, 3, n) [m per rad or m per m], world axes.
    """
    Q = configurations(robot, theta)
    N, n = theta.shape
    V = np.zeros((n, robot.model.nv))
    V[np.arange(n), robot.n_base_v + np.arange(n)] = 1.0
    A, J, dA, dJ = stack_derivatives(robot, Q, V, "position")
    k = base_dim(robot)
    nl, nb, mT = robot.n_base_v - k, robot.n_base_v, robot.total_mass
    drho = np.zeros((N, 3, n))
    # base held: d rho / d theta = J_ee,theta - J_com,theta (A's linear rows are m_T J_com)
    drho[:, :nl] = J[:, :nl, nb:] - A[:, :nl, nb:] / mT
    if mode == "attitude-controlled":
        Jc = J[:, :, nl:].copy()
        Jc[:, :nl] -= A[:, :nl, nl:] / mT
        dJc = dJ[:, :, :, nl:].copy()
        dJc[:, :, :nl] -= dA[:, :, :nl, nl:] / mT
        return Jc, np.moveaxis(dJc, 1, -1), offsets_from_attitude_columns(robot, Jc), drho
    G, dG, B, _ = gjm_and_derivative(robot, A, J, dA, dJ, Q)
    return G, np.moveaxis(dG, 1, -1), offsets_from_attitude_columns(robot, B), drho


def sigma_min(J: np.ndarray) -> np.ndarray:
    """Smallest singular value of each matrix of a stack (N, m, k), m <= k; shape (N,).

    For m = 2 the closed form ``sigma_min = sqrt(det(J J^T)) / sigma_max`` is used,
    with ``det(J J^T)`` summed from the squared 2 x 2 minors (Cauchy-Binet), which
    keeps it accurate to machine precision near zero; otherwise the smallest
    eigenvalue of ``J J^T`` (``numpy.linalg.eigvalsh``), with ``numpy.linalg.svd``
    for the near-singular matrices (``sigma_min < 1e-6 sigma_max``).
    """
    G = np.einsum("nik,njk->nij", J, J)
    if J.shape[1] == 2:
        a, d = G[:, 0, 0], G[:, 1, 1]
        k = J.shape[2]
        det = np.zeros(J.shape[0])
        for i in range(k):
            for j in range(i + 1, k):
                det += (J[:, 0, i] * J[:, 1, j] - J[:, 0, j] * J[:, 1, i]) ** 2
        tr = a + d
        smax2 = 0.5 * (tr + np.sqrt(np.maximum(tr * tr - 4.0 * det, 0.0)))
        with np.errstate(invalid="ignore", divide="ignore"):
            s = np.sqrt(det / smax2)
        return np.where(smax2 > 0, s, 0.0)
    w = np.linalg.eigvalsh(G)  # ascending eigenvalues of J J^T = squared singular values
    s = np.sqrt(np.maximum(w[:, 0], 0.0))
    # eigvalsh resolves sigma_min only to ~1e-8 sigma_max; near-singular matrices get the SVD
    near = s < 1e-6 * np.sqrt(np.maximum(w[:, -1], 0.0))
    if near.any():
        s[near] = np.linalg.svd(J[near], compute_uv=False)[:, -1]
    return s


def signed_det(J: np.ndarray) -> np.ndarray | None:
    """Determinant of each square matrix of a stack (N, m, m), or None when not square."""
    if J.shape[1] != J.shape[2]:
        return None
    if J.shape[1] == 2:
        return J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    return np.linalg.det(J)
