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
:func:`generalized_jacobian_derivative` costs ``n`` Pinocchio passes. An
independent closed form from one pass (subtree rotations applied to the world
motion subspaces and composite inertias, :func:`arm_derivatives` with
``method="closed-form"``) cross-checks it to 1e-13.

Conventions as :func:`smm_dynamics.generalized_jacobian`: ``q``, ``v`` in
Pinocchio's layout of ``robot.model``; task rows in world axes at the
end-effector frame origin (``pin.LOCAL_WORLD_ALIGNED``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics._checks import as_vector, check_stack
from smm_dynamics._work import buffer, work
from smm_dynamics.exceptions import ShapeError, SingularConfiguration
from smm_dynamics.jacobians._batch import task_rows

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "arm_derivatives",
    "arm_rate_derivatives",
    "generalized_jacobian_derivative",
    "generalized_jacobian_dot",
    "gjm_and_derivative",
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
    robot: SpaceManipulator,
    Q: np.ndarray,
    V: np.ndarray,
    task: str = "position",
    data: pin.Data | None = None,
    frame: int | None = None,
) -> tuple[np.ndarray, ...]:
    """Centroidal maps, task Jacobians and their derivatives along ``V`` for a checked stack (private).

    Args:
        robot: The SpaceManipulator.
        Q: Checked configurations (K, nq).
        V: Velocities (P, nv) shared by all configurations, or (K, P, nv).
        task: ``"position"`` or ``"pose"``.
        data: A caller's work buffer: checked against the model, but the time
            variations run on a fresh one (they depend on a used buffer's history).
        frame: Pinocchio frame index of the task frame (e.g. another arm's end
            effector); None: ``robot.ee_frame_id``.

    Returns:
        ``(A, J, dA, dJ)``: (K, nb, nv), (K, m, nv), (K, P, nb, nv), (K, P, m, nv);
        ``nb`` = 3 planar (rows ``x, y, wz``) or 6; ``m`` the task rows.
    """
    rows = task_rows(robot, task)
    if data is not None:
        buffer(robot, data)  # checked like every data= (DataMismatch), but not used:
    data = robot.create_data()  # the time variations need a fresh buffer (note above _supports_columns)
    model, lwa = robot.model, pin.LOCAL_WORLD_ALIGNED
    fid = robot.ee_frame_id if frame is None else frame
    dccrba, gfj, gfjtv = (
        pin.computeCentroidalMapTimeVariation,
        pin.getFrameJacobian,
        pin.getFrameJacobianTimeVariation,
    )
    K, nv = Q.shape[0], model.nv
    Vs = np.ascontiguousarray(np.broadcast_to(V, (K, *V.shape[-2:])))
    P = Vs.shape[1]
    shared = list(Vs[0]) if V.ndim == 2 else None  # one list of directions for every configuration
    out: list[np.ndarray] = []  # per configuration: dA, dJ per direction, then A, J (6 x nv each)
    push = out.append
    for i in range(K):
        qi = Q[i]
        for v in shared if shared is not None else list(Vs[i]):
            push(dccrba(model, data, qi, v))  # a new array; also fills data.Ag, data.J, data.dJ
            push(gfjtv(model, data, fid, lwa))
        push(data.Ag.copy())  # data.Ag is a view of the work buffer
        push(gfj(model, data, fid, lwa))
    M = np.concatenate(out).reshape(K, 2 * P + 2, 6, nv) if K else np.zeros((0, 2 * P + 2, 6, nv))
    A, J = M[:, 2 * P], M[:, 2 * P + 1]
    dA, dJ = M[:, 0 : 2 * P : 2], M[:, 1 : 2 * P : 2]
    dA[:, :, 3:] -= _com_motion_term(A, Vs, robot.total_mass)
    return _planar_rows(robot, A), J[:, rows], _planar_rows(robot, dA), dJ[:, :, rows]


def arm_rate_derivatives(
    robot: SpaceManipulator, Q: np.ndarray, columns: Any = None, frame: int | None = None
) -> tuple[np.ndarray, ...]:
    """``(A, J, dA, dJ)`` of :func:`stack_derivatives` along unit rates of arm joints, with ``dJ`` in closed form.

    ``dA`` comes from ``pin.computeCentroidalMapTimeVariation`` (one pass per
    joint); the frame Jacobian's derivative from the Jacobian itself
    (:func:`_frame_jacobian_partials`) instead of ``n`` calls of
    ``pin.getFrameJacobianTimeVariation`` (equal to 1e-13, ``tests/test_derivatives.py``).
    Arm joints of one coordinate (what the workspace maps accept).

    Args:
        robot: The SpaceManipulator.
        Q: Checked configurations (K, nq).
        columns: Indices into ``robot.arm_joints`` of the joints differentiated (n,); None: all.
        frame: Pinocchio frame index of the task frame; None: ``robot.ee_frame_id``.

    Returns:
        ``(A, J, dA, dJ)``: (K, nb, nv), (K, 3, nv) position rows (2 planar),
        (K, n, nb, nv), (K, n, 3 or 2, nv); world axes, frame origin.
    """
    model, lwa = robot.model, pin.LOCAL_WORLD_ALIGNED
    fid = robot.ee_frame_id if frame is None else frame
    cols = np.arange(robot.n_arm) if columns is None else np.asarray(columns, dtype=int)
    V = np.zeros((len(cols), model.nv))
    V[np.arange(len(cols)), robot.n_base_v + cols] = 1.0
    data = robot.create_data()  # fresh: see the note above _supports_columns
    dccrba, gfj = pin.computeCentroidalMapTimeVariation, pin.getFrameJacobian
    K, nv, n, vs = Q.shape[0], model.nv, len(cols), list(V)
    out: list[np.ndarray] = []  # per configuration: dA per direction, then A, J (6 x nv each)
    push = out.append
    for i in range(K):
        qi = Q[i]
        for v in vs:
            push(dccrba(model, data, qi, v))
        push(data.Ag.copy())  # a view of the work buffer
        push(gfj(model, data, fid, lwa))
    M = np.concatenate(out).reshape(K, n + 2, 6, nv) if K else np.zeros((0, n + 2, 6, nv))
    A, J = M[:, n], M[:, n + 1]
    dA = M[:, :n]
    dA[:, :, 3:] -= _com_motion_term(A, np.ascontiguousarray(np.broadcast_to(V, (K, n, nv))), robot.total_mass)
    dJ = _frame_jacobian_partials(J, robot.n_base_v + cols, _supports_columns(robot, cols))
    rows = task_rows(robot, "position")  # linear rows x, y(, z)
    return _planar_rows(robot, A), J[:, rows], _planar_rows(robot, dA), dJ[:, :, rows]


# ``pin.computeCentroidalMapTimeVariation`` reads state a buffer keeps from earlier calls: after
# ``computeAllTerms``, ``computeCentroidalMomentum`` or itself with a nonzero base velocity, the
# same call on the same buffer returns a different ``dAg`` (Pinocchio 4.1; found when the
# thread's shared buffer was tried here, tests/test_derivatives.py; e.g. after
# ``smm.momentum(robot, q, v, data=d)`` the GJM derivative with ``data=d`` was off by 1e-2). The
# derivative stacks therefore use a fresh ``pin.Data`` per call (about 20 us), never the thread's
# shared one nor a caller's.


def _supports_columns(robot: SpaceManipulator, cols: np.ndarray) -> np.ndarray:
    """``out[l, c]``: arm joint ``cols[l]`` supports (or is) the joint of velocity column ``c``, (n, nv) bool.

    Cached per robot and thread (:mod:`smm_dynamics._work`): the refinement asks for it on every step.
    """
    scratch = work(robot).scratch
    key = ("supports_columns", tuple(int(c) for c in cols))
    if key not in scratch:
        scratch[key] = _supports_table(robot, cols)
    return scratch[key]


def _supports_table(robot: SpaceManipulator, cols: np.ndarray) -> np.ndarray:
    model = robot.model
    owner = np.empty(model.nv, dtype=int)
    for i in range(1, model.njoints):
        owner[model.joints[i].idx_v : model.joints[i].idx_v + model.joints[i].nv] = i
    sup = [set(model.supports[int(owner[c])]) for c in range(model.nv)]
    ids = [robot.arm_joints[int(c)].joint_id for c in cols]
    return np.array([[lj in sup[c] for c in range(model.nv)] for lj in ids], dtype=bool)


def _frame_jacobian_partials(J: np.ndarray, vcols: np.ndarray, after: np.ndarray) -> np.ndarray:
    """Partial derivatives of the linear rows of frame Jacobians (``LOCAL_WORLD_ALIGNED``), from J itself.

    Column ``j`` of the Jacobian of a frame at ``p`` is ``(v_j + w_j x p, w_j)``
    for the world motion ``(v_j, w_j)`` of joint ``j``. Turning a one-coordinate
    joint ``l`` (motion ``(v_l, w_l)``) moves its subtree rigidly: for ``j`` in
    that subtree ``d(v_j, w_j) = (w_l x v_j + v_l x w_j, w_l x w_j)``, and the
    frame moves by ``dp = J_lin,l``; with the Jacobi identity the linear part
    reduces to ``w_l x J_lin,j``. For any other ``j`` only ``p`` moves:
    ``w_j x J_lin,l``. Columns of joints not supporting the frame are zero and stay zero.

    Args:
        J: Frame Jacobians (K, 6, nv), rows linear then angular, world axes.
        vcols: Velocity columns of the joints differentiated (n,).
        after: ``after[l, c]``: joint ``l`` supports column ``c``'s joint, (n, nv).

    Returns:
        ``d J_lin / d q_l`` (K, n, 3, nv).
    """
    lin, ang = J[:, None, :3, :], J[:, None, 3:, :]  # (K, 1, 3, nv)
    wl = np.swapaxes(J[:, 3:, vcols], 1, 2)[..., None]  # (K, n, 3, 1)
    vl = np.swapaxes(J[:, :3, vcols], 1, 2)[..., None]
    # inside l's subtree w_l x J_lin,j; elsewhere w_j x J_lin,l = -(J_lin,l x w_j): one cross product of blends
    inside = after[None, :, None, :]
    x = np.where(inside, wl, vl)
    y = np.where(inside, lin, ang)
    sign = np.where(after, 1.0, -1.0)[None, :, None, :]
    return sign * _cross3(x, y)


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` along axis 2 (length 3) of broadcastable (K, n, 3, c) stacks."""
    a0, a1, a2 = a[:, :, 0], a[:, :, 1], a[:, :, 2]
    b0, b1, b2 = b[:, :, 0], b[:, :, 1], b[:, :, 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=2)


def _cross(a: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``a x B[..., :, c]`` for every column: ``a`` (..., 3), ``B`` (..., 3, m) -> (..., 3, m)."""
    ax, ay, az = a[..., 0, None], a[..., 1, None], a[..., 2, None]
    bx, by, bz = B[..., 0, :], B[..., 1, :], B[..., 2, :]
    return np.stack((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx), axis=-2)


def _crm(m: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Spatial motion cross product ``m x M`` (Pinocchio order: linear, angular): (..., 6) x (..., 6, c)."""
    v, w = m[..., :3], m[..., 3:]
    return np.concatenate((_cross(w, M[..., :3, :]) + _cross(v, M[..., 3:, :]), _cross(w, M[..., 3:, :])), axis=-2)


def _crf(m: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Spatial force cross product ``m x* F`` (linear, angular): (..., 6) x (..., 6, c)."""
    v, w = m[..., :3], m[..., 3:]
    return np.concatenate((_cross(w, F[..., :3, :]), _cross(w, F[..., 3:, :]) + _cross(v, F[..., :3, :])), axis=-2)


def _tree_masks(robot: SpaceManipulator) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]] | None:
    """Ancestry of the velocity columns relative to each arm joint, or None unless every arm joint has one dof.

    Returns:
        ``(anc, strict, ee, joints)``: ``anc[l, j]`` arm joint ``l`` supports column
        ``j``'s joint (or is it); ``strict[l, j]`` column ``j``'s joint strictly
        supports arm joint ``l``; ``ee[j]`` column ``j``'s joint supports the
        end-effector frame; ``joints`` the arm joint ids.
    """
    model = robot.model
    joints = [j.joint_id for j in robot.arm_joints]
    if any(model.joints[j].nv != 1 or model.joints[j].nq != 1 for j in joints):
        return None
    col = np.empty(model.nv, dtype=int)
    for i in range(1, model.njoints):
        col[model.joints[i].idx_v : model.joints[i].idx_v + model.joints[i].nv] = i
    sup = [set(model.supports[i]) for i in range(model.njoints)]
    anc = np.array([[lj in sup[col[c]] for c in range(model.nv)] for lj in joints])
    strict = np.array([[col[c] in sup[lj] and col[c] != lj for c in range(model.nv)] for lj in joints])
    ee_joint = model.frames[robot.ee_frame_id].parentJoint
    ee = np.array([col[c] in sup[ee_joint] for c in range(model.nv)])
    return anc, strict, ee, joints


def _arm_derivatives(
    robot: SpaceManipulator, Q: np.ndarray, data: pin.Data, masks: tuple[np.ndarray, ...]
) -> tuple[np.ndarray, ...]:
    """``A``, ``J`` (6 rows each) and their partial derivatives in the arm joints, from one kinematic pass.

    Closed forms on the world-frame motion subspaces ``S_j`` (``data.J``) and
    composite inertias ``Ic`` (``data.oYcrb``) that ``pin.computeCentroidalMap``
    leaves in ``data``. With ``A_O[:, j] = Ic_j S_j`` the momentum map about the
    world origin, turning arm joint ``l`` moves its subtree rigidly, so
    ``dA_O[:, j]/dq_l = S_l x* A_O[:, j]`` if ``l`` supports ``j``,
    ``S_l x* (Ic_l S_j) - Ic_l (S_l x S_j)`` if ``j`` strictly supports ``l``,
    else 0; ``dS_j/dq_l = S_l x S_j`` if ``l`` supports ``j``. The CoM-frame map
    ``A = [P; L_O - c x P]`` and the end-effector Jacobian
    ``[S_lin - p x S_ang; S_ang]`` follow by the product rule with
    ``dc/dq_l = P_l / m_T`` and ``dp/dq_l = J_lin,l``.
    """
    anc, strict, ee, joints = masks
    model, fid, lwa, mT = robot.model, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED, robot.total_mass
    K, nv, n = Q.shape[0], model.nv, len(joints)
    A, J, S = np.empty((K, 6, nv)), np.empty((K, 6, nv)), np.empty((K, 6, nv))
    Ic, c, p = np.empty((K, n, 6, 6)), np.empty((K, 3)), np.empty((K, 3))
    ccm, gfj, ycrb = pin.computeCentroidalMap, pin.getFrameJacobian, data.oYcrb
    for i in range(K):
        A[i] = ccm(model, data, Q[i])
        J[i] = gfj(model, data, fid, lwa)
        S[i] = data.J
        c[i] = data.com[0]
        p[i] = data.oMf[fid].translation
        for a, lj in enumerate(joints):
            Ic[i, a] = ycrb[lj].matrix()
    cols = [model.joints[lj].idx_v for lj in joints]
    Sl = np.moveaxis(S[:, :, cols], 2, 1)  # (K, n, 6)
    P = A[:, :3]
    AO = np.concatenate((P, A[:, 3:] + _cross(c, P)), axis=1)  # momentum map about the world origin
    IS = Ic @ S[:, None]  # (K, n, 6, nv)
    dAO = np.where(anc[None, :, None, :], _crf(Sl, np.broadcast_to(AO[:, None], IS.shape)), 0.0)
    dAO += np.where(strict[None, :, None, :], _crf(Sl, IS) - Ic @ _crm(Sl, np.broadcast_to(S[:, None], IS.shape)), 0.0)
    dc = np.moveaxis(P[:, :, cols], 2, 1) / mT  # (K, n, 3)
    dA = np.concatenate((dAO[:, :, :3], dAO[:, :, 3:] - _cross(dc, P[:, None]) - _cross(c[:, None], dAO[:, :, :3])), 2)
    dS = np.where(anc[None, :, None, :], _crm(Sl, np.broadcast_to(S[:, None], IS.shape)), 0.0)
    dp = np.moveaxis(J[:, :3, cols], 2, 1)  # (K, n, 3): end-effector velocity per unit arm rate
    lin = dS[:, :, :3] - _cross(p[:, None], dS[:, :, 3:]) - _cross(dp, S[:, None, 3:])
    dJ = np.where(ee[None, None, None, :], np.concatenate((lin, dS[:, :, 3:]), axis=2), 0.0)
    return A, J, dA, dJ


def arm_derivatives(
    robot: SpaceManipulator,
    Q: np.ndarray,
    task: str = "position",
    data: pin.Data | None = None,
    method: str = "time-variation",
) -> tuple[np.ndarray, ...]:
    """``(A, J, dA, dJ)`` as :func:`stack_derivatives` along the unit arm rates (base held), for a checked stack.

    ``method="time-variation"`` (default): ``n`` passes of
    ``pin.computeCentroidalMapTimeVariation`` per configuration.
    ``"closed-form"``: one kinematic pass and the closed forms of
    :func:`_arm_derivatives` (arm joints of one coordinate; otherwise the
    default is used). Both agree to 1e-13 (tests); the closed form's NumPy
    algebra on (K, n, 6, nv) stacks costs more than the ``n`` passes it saves
    (2-4 times the default for ``ur5_on_satellite``), so it serves as the
    independent cross-check.
    """
    masks = _tree_masks(robot) if method == "closed-form" else None
    if masks is None:
        return stack_derivatives(robot, Q, _arm_directions(robot), task, data)
    rows = task_rows(robot, task)
    A, J, dA, dJ = _arm_derivatives(robot, Q, data if data is not None else robot.create_data(), masks)
    return _planar_rows(robot, A), J[:, rows], _planar_rows(robot, dA), dJ[:, :, rows]


def _arm_directions(robot: SpaceManipulator) -> np.ndarray:
    """Unit velocities of the arm joints (n_arm, nv): base at rest."""
    V = np.zeros((robot.n_arm, robot.model.nv))
    V[np.arange(robot.n_arm), robot.n_base_v + np.arange(robot.n_arm)] = 1.0
    return V


def generalized_jacobian_derivative(
    robot: SpaceManipulator, q: npt.ArrayLike, *, task: str = "position", data: pin.Data | None = None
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
    Q, batch = check_stack(robot, q)
    A, J, dA, dJ = arm_derivatives(robot, Q, task, data)
    _, dG, _, _ = gjm_and_derivative(robot, A, J, dA, dJ, Q)
    out = np.moveaxis(dG, 1, -1)
    return out if batch else out[0]


def generalized_jacobian_dot(
    robot: SpaceManipulator, q: npt.ArrayLike, v: npt.ArrayLike, *, task: str = "position", data: pin.Data | None = None
) -> np.ndarray:
    """Time derivative of the GJM along the motion ``q_dot = v`` (one configuration).

    Equals ``sum_l dJ*/dtheta_l theta_dot_l`` plus, for a rotating base, the
    rotation of the world-axes GJM (``J* = R J^(theta)``, Titus 1998, Eq. 125);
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
    Q, _ = check_stack(robot, q)
    if Q.shape[0] != 1 or np.ndim(q) != 1:
        raise ShapeError("q", f"({robot.model.nq},)", np.shape(q))
    vv = as_vector(v, robot.model.nv, "v")
    A, J, dA, dJ = stack_derivatives(robot, Q, vv[None], task, data)
    return gjm_and_derivative(robot, A, J, dA, dJ, Q)[1][0, 0]


def sigma_min_derivative(
    robot: SpaceManipulator, q: npt.ArrayLike, *, task: str = "position", data: pin.Data | None = None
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
    Q, batch = check_stack(robot, q)
    if batch:
        raise ShapeError("q", f"({robot.model.nq},)", np.shape(q))
    A, J, dA, dJ = arm_derivatives(robot, Q, task, data)
    G, dG, _, _ = gjm_and_derivative(robot, A, J, dA, dJ, Q)
    U, s, Vt = np.linalg.svd(G[0])
    r = min(G.shape[1], G.shape[2]) - 1
    u, w = U[:, r], Vt[r]
    return float(s[r]), np.einsum("i,pij,j->p", u, dG[0], w)
