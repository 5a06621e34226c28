"""Analytic derivatives of the Generalized Jacobian Matrix (GJM) and of its smallest singular value.

The GJM of a free-floating SMM with zero momentum (Titus 1998, Eqs. 112-122),
assembled from the centroidal momentum map ``A`` and the end-effector frame
Jacobian ``J`` as in :func:`smm_dynamics.generalized_jacobian`,

    W  = A_ww^-1 A_wm,
    B  = J_w - [A_vw / m_T; 0],
    J* = J_m - B W - [A_vm / m_T; 0],

is differentiated by the product rule,

    dW  = A_ww^-1 (dA_wm - dA_ww W),
    dJ* = dJ_m - dB W - B dW - [dA_vm / m_T; 0],

with ``dA`` and ``dJ`` from Pinocchio: ``pin.computeCentroidalMapTimeVariation``
(``dccrba``) and ``pin.getFrameJacobianTimeVariation`` along a velocity ``v``.
Pinocchio's ``dAg`` is the matrix with ``d(A v)/dt = A a + dAg v``; its angular
rows differ from the time derivative of ``A`` itself by the motion of the
reference point (the CoM): ``dA/dt = dAg - [c_dot]x A_lin`` in the angular rows,
``c_dot = A_lin v / m_T`` (the term vanishes on ``v`` itself, since
``c_dot x m_T c_dot = 0``). The partial derivative with respect to arm joint
``i`` is the time variation along ``v = e_i`` (base at rest), so
:func:`generalized_jacobian_derivative` costs ``n`` Pinocchio passes.

Conventions as :func:`smm_dynamics.generalized_jacobian`: ``q``, ``v`` in
Pinocchio's layout of ``robot.model``; task rows in world axes at the
end-effector frame origin (``pin.LOCAL_WORLD_ALIGNED``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from smm_dynamics._checks import as_vector
from smm_dynamics.exceptions import ShapeError, SingularConfiguration
from smm_dynamics.jacobians._args import check_configurations
from smm_dynamics.jacobians._batch import task_rows

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "generalized_jacobian_derivative",
    "generalized_jacobian_dot",
    "sigma_min_derivative",
    "stack_derivatives",
]


def _com_motion_term(A: np.ndarray, V: np.ndarray, total_mass: float) -> np.ndarray:
    """``[c_dot]x A_lin`` per configuration and velocity: (K, P, 3, nv) for ``A`` (K, 6, nv), ``V`` (K, P, nv).

    ``c_dot = A_lin v / m_T`` is the CoM velocity along ``v``; subtracting the
    term from the angular rows turns Pinocchio's ``dAg`` into the time
    derivative of the centroidal map itself.
    """
    L = A[:, :3]  # (K, 3, nv): linear rows = m_T times the CoM Jacobian
    c = np.einsum("kij,kpj->kpi", L, V) / total_mass  # (K, P, 3)
    cx, cy, cz = c[..., 0, None], c[..., 1, None], c[..., 2, None]
    ax, ay, az = L[:, None, 0], L[:, None, 1], L[:, None, 2]
    return np.stack((cy * az - cz * ay, cz * ax - cx * az, cx * ay - cy * ax), axis=2)


def _planar_rows(robot: SpaceManipulator, A: np.ndarray) -> np.ndarray:
    """Rows ``x, y, wz`` of a centroidal map (or its derivative) for planar models, else unchanged."""
    return A[..., [0, 1, 5], :] if robot.planar else A


def gjm_and_derivative(
    robot: SpaceManipulator, A: np.ndarray, J: np.ndarray, dA: np.ndarray, dJ: np.ndarray, Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """GJM and its directional derivatives from ``A``, ``J`` and their derivatives (stacks, private).

    Args:
        robot: The SpaceManipulator.
        A: Centroidal maps (K, nb, nv) (planar rows ``x, y, wz``).
        J: Task rows of the frame Jacobian (K, m, nv).
        dA: Their derivatives (K, P, nb, nv).
        dJ: (K, P, m, nv).
        Q: Configurations (K, nq), for the error message.

    Returns:
        ``(G, dG, B, dB)``: GJM (K, m, n_arm), its derivatives (K, P, m, n_arm),
        the base-rate block ``B = J_w - [A_vw / m_T; 0]`` (K, m, k) (``-[rho]x``
        at identity base attitude) and its derivatives (K, P, m, k).

    Raises:
        SingularConfiguration: The locked rotational inertia ``A_ww`` is singular.
    """
    k = 1 if robot.planar else 3
    nb = robot.n_base_v
    nl, mT = nb - k, robot.total_mass
    X = A[:, nl:, nl:nb]
    det = np.linalg.det(X)
    bad = ~(np.abs(det) > 1e-14 * np.abs(X).reshape(len(X), -1).max(axis=1) ** k)
    if bad.any():
        i = int(np.argmax(bad))
        raise SingularConfiguration(Q[i], float(np.linalg.svd(X[i], compute_uv=False)[-1]), "locked inertia")
    Xi = np.linalg.inv(X)
    W = Xi @ A[:, nl:, nb:]
    dW = Xi[:, None] @ (dA[:, :, nl:, nb:] - dA[:, :, nl:, nl:nb] @ W[:, None])
    B = J[..., nl:nb].copy()
    B[:, :nl] -= A[:, :nl, nl:nb] / mT
    dB = dJ[..., nl:nb].copy()
    dB[:, :, :nl] -= dA[:, :, :nl, nl:nb] / mT
    G = J[..., nb:] - B @ W
    G[:, :nl] -= A[:, :nl, nb:] / mT
    dG = dJ[..., nb:] - dB @ W[:, None] - B[:, None] @ dW
    dG[:, :, :nl] -= dA[:, :, :nl, nb:] / mT
    return G, dG, B, dB


def stack_derivatives(
    robot: SpaceManipulator, Q: np.ndarray, V: np.ndarray, task: str = "position", data: pin.Data | None = None
) -> tuple[np.ndarray, ...]:
    """Centroidal maps, task Jacobians and their derivatives along ``V`` for a checked stack (private).

    Args:
        robot: The SpaceManipulator.
        Q: Checked configurations (K, nq).
        V: Velocities (P, nv) shared by all configurations, or (K, P, nv).
        task: ``"position"`` or ``"pose"``.
        data: Optional work buffer.

    Returns:
        ``(A, J, dA, dJ)``: (K, nb, nv), (K, m, nv), (K, P, nb, nv), (K, P, m, nv);
        ``nb`` = 3 planar (rows ``x, y, wz``) or 6; ``m`` the task rows.
    """
    rows = task_rows(robot, task)
    data = data if data is not None else robot.create_data()
    model, fid, lwa = robot.model, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
    dccrba, gfj, gfjtv = (
        pin.computeCentroidalMapTimeVariation,
        pin.getFrameJacobian,
        pin.getFrameJacobianTimeVariation,
    )
    K, nv = Q.shape[0], model.nv
    Vs = np.ascontiguousarray(np.broadcast_to(V, (K, *V.shape[-2:])))
    P = Vs.shape[1]
    A, J = np.empty((K, 6, nv)), np.empty((K, 6, nv))
    dA, dJ = np.empty((K, P, 6, nv)), np.empty((K, P, 6, nv))
    for i in range(K):
        qi, Vi, dAi, dJi = Q[i], Vs[i], dA[i], dJ[i]
        for p in range(P):
            dAi[p] = dccrba(model, data, qi, Vi[p])  # also fills data.Ag, data.J, data.dJ
            dJi[p] = gfjtv(model, data, fid, lwa)
        A[i] = data.Ag
        J[i] = gfj(model, data, fid, lwa)
    dA[:, :, 3:] -= _com_motion_term(A, Vs, robot.total_mass)
    return _planar_rows(robot, A), J[:, rows], _planar_rows(robot, dA), dJ[:, :, rows]


def _arm_directions(robot: SpaceManipulator) -> np.ndarray:
    """Unit velocities of the arm joints (n_arm, nv): base at rest."""
    V = np.zeros((robot.n_arm, robot.model.nv))
    V[np.arange(robot.n_arm), robot.n_base_v + np.arange(robot.n_arm)] = 1.0
    return V


def generalized_jacobian_derivative(
    robot: SpaceManipulator, q: Any, *, task: str = "position", data: pin.Data | None = None
) -> np.ndarray:
    """Partial derivatives of the GJM with respect to the arm joint coordinates (base pose held).

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), Pinocchio layout, (nq,) or (N, nq).
        task: ``"position"`` or ``"pose"`` (rows as :func:`smm_dynamics.generalized_jacobian`).
        data: Optional work buffer from ``robot.create_data()``.

    Returns:
        ``dJ*/dtheta``, shape (m, n_arm, n_arm) or (N, m, n_arm, n_arm); axis -1
        is the joint differentiated: ``out[..., i, j, l] = d J*[i, j] / d theta_l``
        [m/s per rad/s per rad, world axes; per m for prismatic joints].

    Raises:
        ShapeError, InvalidParameter: Bad ``q`` or unknown ``task``.
        SingularConfiguration: Singular locked inertia (never for a physical model).
    """
    Q, batch = check_configurations(robot, q)
    A, J, dA, dJ = stack_derivatives(robot, Q, _arm_directions(robot), task, data)
    _, dG, _, _ = gjm_and_derivative(robot, A, J, dA, dJ, Q)
    out = np.moveaxis(dG, 1, -1)
    return out if batch else out[0]


def generalized_jacobian_dot(
    robot: SpaceManipulator, q: Any, v: Any, *, task: str = "position", data: pin.Data | None = None
) -> np.ndarray:
    """Time derivative of the GJM along the motion ``q_dot = v`` (one configuration).

    Equals ``sum_l dJ*/dtheta_l theta_dot_l`` plus, for a rotating base, the
    rotation of the world-axes GJM (``J* = R J^(theta)``, Titus 1998 Eq. 125);
    the base translation does not change it.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,).
        v: Generalized velocity (nv,) in Pinocchio's layout (base velocity in
            base axes, then the joint rates) [m/s, rad/s].
        task: ``"position"`` or ``"pose"``.
        data: Optional work buffer.

    Returns:
        ``dJ*/dt``, shape (m, n_arm) [m/s per rad/s per s, world axes].

    Raises:
        ShapeError, InvalidParameter: Bad ``q``, ``v`` or ``task``.
    """
    Q, _ = check_configurations(robot, q)
    if Q.shape[0] != 1 or np.ndim(q) != 1:
        raise ShapeError("q", f"({robot.model.nq},)", np.shape(q))
    vv = as_vector(v, robot.model.nv, "v")
    A, J, dA, dJ = stack_derivatives(robot, Q, vv[None], task, data)
    return gjm_and_derivative(robot, A, J, dA, dJ, Q)[1][0, 0]


def sigma_min_derivative(
    robot: SpaceManipulator, q: Any, *, task: str = "position", data: pin.Data | None = None
) -> tuple[float, np.ndarray]:
    """Smallest singular value of the GJM and its gradient with respect to the arm joints.

    ``d sigma_min / d theta_l = u^T (dJ*/dtheta_l) w`` with ``u``, ``w`` the left
    and right singular vectors of ``sigma_min`` (valid where it is simple and
    nonzero; at ``sigma_min = 0`` it is the one-sided derivative along the
    singular vectors).

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,).
        task: ``"position"`` or ``"pose"``.
        data: Optional work buffer.

    Returns:
        ``(sigma_min, grad)``: [m/s per rad/s] and (n_arm,) [the same per rad or per m].

    Raises:
        ShapeError, InvalidParameter: Bad ``q`` or ``task``.
    """
    Q, batch = check_configurations(robot, q)
    if batch:
        raise ShapeError("q", f"({robot.model.nq},)", np.shape(q))
    A, J, dA, dJ = stack_derivatives(robot, Q, _arm_directions(robot), task, data)
    G, dG, _, _ = gjm_and_derivative(robot, A, J, dA, dJ, Q)
    U, s, Vt = np.linalg.svd(G[0])
    r = min(G.shape[1], G.shape[2]) - 1
    u, w = U[:, r], Vt[r]
    return float(s[r]), np.einsum("i,pij,j->p", u, dG[0], w)
