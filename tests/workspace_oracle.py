"""Independent NumPy re-derivation of the momentum-constrained Jacobians: the test oracle for the workspace map.

The package evaluates the map on the toolkit's Pinocchio-based Jacobians
(``smm_dynamics/workspace/kinematics.py``); this module derives the same
matrices by hand from the model's joint placements, axes and inertias (a
plain :class:`Chain`), so that ``tests/test_workspace.py`` can cross-check the
two, and ``benchmarks/bench_workspace.py`` can time it as the vectorised-NumPy
baseline. Not part of the package.

Formulation (base frame = world, identity attitude; the singular values of the
GJM do not depend on the base pose, Titus 1998, Eq. 125). With ``c`` the system
centre of mass, ``x_i = c_i - c`` the body CoMs relative to it, ``p_e`` the
end-effector point and ``J_vi``, ``J_wi`` the fixed-base Jacobians of body ``i``
(linear velocity of its CoM, angular velocity) per arm joint rate:

* zero linear momentum pins the system CoM: ``v_c = 0``;
* zero angular momentum about ``c``: ``I_c omega + H_t theta_dot = 0`` with the
  composite inertia ``I_c = sum_i (I_i - m_i [x_i]x^2)`` and
  ``H_t = sum_i (I_i J_wi + m_i [x_i]x J_vi)``;
* end-effector velocity ``r_dot = omega x rho + (J_ve - J_c) theta_dot`` with
  ``rho = p_e - c`` and ``J_c = sum_i m_i J_vi / m_T``.

Hence ``GJM = (J_ve - J_c) - [rho]x I_c^-1 H_t`` (free-floating) and, when the base
attitude is controlled (angular momentum not conserved, linear momentum zero,
Titus 1998, Eq. 141), ``J_ac = [-[rho]x, J_ve - J_c]`` with columns
``[omega (k), theta_dot (n_arm)]``. Both equal the toolkit's
``generalized_jacobian`` / ``attitude_controlled_jacobian`` at identity base
attitude (cross-checked in ``tests/test_workspace.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Chain", "chain_from_robot", "evaluate"]


@dataclass(frozen=True)
class Chain:
    """Kinematic and inertial parameters of a serial arm on a base, as plain arrays.

    Body 0 is the base (fixed at the world origin, identity attitude); body
    ``j`` (1..n) is moved by arm joint ``j``. All vectors are in the parent
    joint frame unless stated.

    Attributes:
        planar: Planar model (task rows x, y; base rotation about z only).
        rot: Joint placement rotations relative to the parent joint frame, (n, 3, 3).
        trans: Joint placement translations [m], (n, 3).
        axis: Joint axes in the joint frame (unit), (n, 3).
        prismatic: True for prismatic joints, (n,).
        mass: Body masses [kg], (n + 1,).
        lever: Body CoMs in their joint frame [m], (n + 1, 3).
        inertia: Body rotational inertias about their CoM, joint axes [kg m^2], (n + 1, 3, 3).
        ee_joint: Index (1..n) of the body carrying the end effector.
        ee_point: End-effector point in that joint frame [m], (3,).
    """

    planar: bool
    rot: np.ndarray
    trans: np.ndarray
    axis: np.ndarray
    prismatic: np.ndarray
    mass: np.ndarray
    lever: np.ndarray
    inertia: np.ndarray
    ee_joint: int
    ee_point: np.ndarray

    @property
    def n(self) -> int:
        """Number of arm joints."""
        return int(self.axis.shape[0])

    @property
    def task_dim(self) -> int:
        """Rows of the position Jacobian: 2 planar, 3 spatial."""
        return 2 if self.planar else 3

    @property
    def base_dim(self) -> int:
        """Columns of base angular velocity in the attitude-controlled Jacobian: 1 planar, 3 spatial."""
        return 1 if self.planar else 3


_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _joint_axis(joint: Any) -> tuple[np.ndarray, bool]:
    """Unit axis (joint frame) and prismatic flag of a 1-DOF Pinocchio joint model."""
    short = joint.shortname()
    if short in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        return np.array(joint.axis, dtype=float), short.startswith("JointModelPrismatic")
    for prefix, prism in (("JointModelR", False), ("JointModelP", True)):
        tail = short[len(prefix) :]
        if short.startswith(prefix) and tail in _AXES:
            return np.array(_AXES[tail]), prism
    # Unbounded revolute joints (nq = 2) are not produced by the loader; refuse clearly.
    from smm_dynamics.exceptions import InvalidModel

    raise InvalidModel(f"workspace maps support revolute and prismatic arm joints, not {short}")


def chain_from_robot(robot: Any) -> Chain:
    """Read the serial-chain parameters of ``robot`` (a SpaceManipulator) from its Pinocchio model.

    Raises:
        InvalidModel: An arm joint is not a 1-DOF revolute/prismatic joint, or
            the arm is not a serial chain rooted at the base.
    """
    from smm_dynamics.exceptions import InvalidModel

    model = robot.model
    ids = [j.joint_id for j in robot.arm_joints]
    for k, jid in enumerate(ids):
        parent = model.parents[jid]
        if parent != (1 if k == 0 else ids[k - 1]):
            raise InvalidModel(f"workspace maps need a serial arm: joint {model.names[jid]!r} has parent {parent}")
    if model.njoints != len(ids) + 2:
        raise InvalidModel("workspace maps need every non-root joint to be an arm joint")
    rot, trans, axis, prism = [], [], [], []
    for jid in ids:
        M = model.jointPlacements[jid]
        rot.append(np.array(M.rotation))
        trans.append(np.array(M.translation))
        a, p = _joint_axis(model.joints[jid])
        axis.append(a / np.linalg.norm(a))
        prism.append(p)
    bodies = [1, *ids]
    mass = np.array([model.inertias[b].mass for b in bodies])
    lever = np.array([np.array(model.inertias[b].lever) for b in bodies])
    inertia = np.array([np.array(model.inertias[b].inertia) for b in bodies])
    frame = model.frames[robot.ee_frame_id]
    if frame.parentJoint not in ids:
        raise InvalidModel(f"end-effector frame {robot.ee_frame!r} is not on the arm")
    return Chain(
        planar=bool(robot.planar),
        rot=np.array(rot),
        trans=np.array(trans),
        axis=np.array(axis),
        prismatic=np.array(prism, dtype=bool),
        mass=mass,
        lever=lever,
        inertia=inertia,
        ee_joint=ids.index(frame.parentJoint) + 1,
        ee_point=np.array(frame.placement.translation),
    )


def _rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues rotation about a fixed unit ``axis`` (3,) by ``angle`` (N,); returns (N, 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = axis
    C = 1.0 - c
    R = np.empty((*angle.shape, 3, 3))
    R[:, 0, 0] = c + x * x * C
    R[:, 0, 1] = x * y * C - z * s
    R[:, 0, 2] = x * z * C + y * s
    R[:, 1, 0] = y * x * C + z * s
    R[:, 1, 1] = c + y * y * C
    R[:, 1, 2] = y * z * C - x * s
    R[:, 2, 0] = z * x * C - y * s
    R[:, 2, 1] = z * y * C + x * s
    R[:, 2, 2] = c + z * z * C
    return R


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays (faster than np.cross for small stacks)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (..., 3) arrays; shape (...)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _mv_const(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R @ v`` for a stack R (N, 3, 3) and one vector v (3,); (N, 3).

    Element-wise on purpose: a large BLAS GEMV here would start OpenBLAS threads,
    which keep spinning and compete with worker processes.
    """
    return R[:, :, 0] * v[0] + R[:, :, 1] * v[1] + R[:, :, 2] * v[2]


def _mm_const(R: np.ndarray, C: np.ndarray) -> np.ndarray:
    """``R @ C`` for a stack R (N, 3, 3) and one matrix C (3, 3); (N, 3, 3).

    Stacked ``matmul`` works matrix by matrix (3 x 3 products never start BLAS threads).
    """
    return R @ C


def _mv(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``A @ v`` for stacks A (N, 3, 3), v (N, 3); (N, 3)."""
    return A[:, :, 0] * v[:, 0, None] + A[:, :, 1] * v[:, 1, None] + A[:, :, 2] * v[:, 2, None]


def _mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` for stacks A, B (N, 3, 3); (N, 3, 3)."""
    return A @ B


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise outer product of (N, 3) arrays; (N, 3, 3)."""
    return a[:, :, None] * b[:, None, :]


_EYE = np.eye(3)


def evaluate(chain: Chain, theta: np.ndarray, mode: str = "free-floating") -> tuple[np.ndarray, np.ndarray]:
    """Momentum-constrained position Jacobian and end-effector offset from the system CoM.

    Args:
        chain: Parameters from :func:`chain_from_robot`.
        theta: Arm joint positions [rad or m], shape (N, n).
        mode: ``"free-floating"`` (GJM, both momenta zero) or
            ``"attitude-controlled"`` (linear momentum zero, base angular velocity an input).

    Returns:
        ``(J, rho)``: ``J`` of shape (N, m, n) (free-floating) or (N, m, k + n)
        (attitude-controlled, columns ``[omega, theta_dot]``), world axes at
        identity base attitude, ``m = 2`` planar (rows x, y) or 3; ``rho`` the
        end-effector position relative to the system CoM [m], shape (N, 3)
        (its norm is invariant under the base pose).
    """
    theta = np.asarray(theta, dtype=float)
    N, n = theta.shape
    nb = n + 1
    mass = chain.mass
    mT = float(mass.sum())
    # --- forward kinematics: joint frames (body 0 = base at the origin, identity attitude)
    Rw = [np.broadcast_to(_EYE, (N, 3, 3))]
    pw = [np.zeros((N, 3))]
    zw = []
    for j in range(n):
        Rp = Rw[j]
        origin = pw[j] + (_mv_const(Rp, chain.trans[j]) if j else chain.trans[j])
        Rj = _mm_const(Rp, chain.rot[j]) if j else np.broadcast_to(chain.rot[j], (N, 3, 3))
        z = _mv_const(Rj, chain.axis[j]) if j else np.broadcast_to(chain.rot[j] @ chain.axis[j], (N, 3))
        zw.append(z)
        if chain.prismatic[j]:
            Rw.append(Rj)
            pw.append(origin + z * theta[:, j, None])
        else:
            Rw.append(_mm(np.ascontiguousarray(Rj), _rotation(chain.axis[j], theta[:, j])))
            pw.append(origin)
    cw = [pw[b] + _mv_const(np.ascontiguousarray(Rw[b]), chain.lever[b]) for b in range(nb)]
    pe = pw[chain.ee_joint] + _mv_const(Rw[chain.ee_joint], chain.ee_point)
    c = sum(mass[b] * cw[b] for b in range(nb)) / mT
    rho = pe - c
    x = [cw[b] - c for b in range(nb)]
    # --- subtree sums (reverse cumulative over bodies b..n), about the system CoM
    #     K_b = sum_{i>=b} (I_i + m_i (|x_i|^2 1 - x_i x_i^T)), S1_b = sum m_i x_i, S1c_b = sum m_i c_i
    K = [None] * (nb + 1)
    S1 = [None] * (nb + 1)
    K[nb] = np.zeros((N, 3, 3))
    S1[nb] = np.zeros((N, 3))
    for b in range(nb - 1, -1, -1):
        R = np.ascontiguousarray(Rw[b])
        Iw = _mm(_mm_const(R, chain.inertia[b]), np.swapaxes(R, 1, 2))
        xb = x[b]
        K[b] = K[b + 1] + Iw + mass[b] * (_dot(xb, xb)[:, None, None] * _EYE - _outer(xb, xb))
        S1[b] = S1[b + 1] + mass[b] * xb
    Ic = K[0]
    mcum = np.cumsum(mass[::-1])[::-1]
    Jrel = np.empty((N, 3, n))  # (J_ve - J_c): end-effector velocity relative to the CoM, fixed base
    Ht = np.empty((N, 3, n))
    for j in range(n):
        b = j + 1
        z = zw[j]
        on_ee = chain.ee_joint >= b
        if chain.prismatic[j]:
            Jrel[:, :, j] = z * ((1.0 if on_ee else 0.0) - mcum[b] / mT)
            Ht[:, :, j] = _cross(S1[b], z)  # sum_i m_i x_i x z
        else:
            pj = pw[b]
            # J_c column: z x sum_i m_i (c_i - p_j) / m_T = z x (S1_b + m_b' (c - p_j)) / m_T
            e = c - pj
            jc = _cross(z, S1[b] + mcum[b] * e) / mT
            Jrel[:, :, j] = (_cross(z, pe - pj) if on_ee else 0.0) - jc
            # H_t column: sum_i (I_i z + m_i x_i x (z x (x_i + e))) = K_b z + z (S1_b . e) - e (S1_b . z)
            Ht[:, :, j] = _mv(K[b], z) + z * _dot(S1[b], e)[:, None] - e * _dot(S1[b], z)[:, None]
    if chain.planar:
        perp = np.stack((-rho[:, 1], rho[:, 0]), axis=-1)[:, :, None]  # z x rho, (N, 2, 1)
        if mode == "attitude-controlled":
            return np.concatenate((perp, Jrel[:, :2]), axis=2), rho
        w = -Ht[:, 2] / Ic[:, 2, 2, None]  # base angular rate per joint rate (N, n)
        return Jrel[:, :2] + perp * w[:, None, :], rho
    Rx = np.zeros((N, 3, 3))  # omega x rho = -[rho]x omega
    Rx[:, 0, 1], Rx[:, 0, 2] = -rho[:, 2], rho[:, 1]
    Rx[:, 1, 0], Rx[:, 1, 2] = rho[:, 2], -rho[:, 0]
    Rx[:, 2, 0], Rx[:, 2, 1] = -rho[:, 1], rho[:, 0]
    if mode == "attitude-controlled":
        return np.concatenate((-Rx, Jrel), axis=2), rho
    W = -np.linalg.solve(Ic, Ht)  # base angular velocity per joint rate (N, 3, n)
    return Jrel - Rx @ W, rho
