"""Numpy per-link Generalized Jacobian Matrix: Titus 1998, Eqs. 102, 110, 118-121.

This is the baseline of ``benchmarks/bench_gjm.py`` and an oracle of the tests: the
GJM written the way a researcher transcribes it from the dissertation, with a
plain forward-kinematics loop and sums over links, using no Pinocchio algorithm
(only the model's *parameters* are read: joint placements, joint axes, link
inertias, end-effector frame placement).

Notation (Titus 1998, Sections 3.2, 3.6, 4.1):

* ``F_I`` inertial frame, ``F_0`` base frame, ``F_i`` frame of body ``i``.
* ``R`` = ``R_I^0``: base-to-inertial rotation. ``R_0^i``: body-``i``-to-base
  rotation. Reading taken for the garbled transposes of Eq. 118-119
  (``R_0^{iT} I_i R_0^i`` in the extracted text, ``R_0^i I_i R_0^{iT}`` in
  Eq. 110): the inertia of body ``i`` about its centre of mass in ``F_0``
  components is ``R_0^i I_i R_0^{iT}`` with ``I_i`` in ``F_i`` components; both
  printed forms denote that tensor.
* ``r_0^i``: centre of mass of body ``i`` relative to the *base centre of
  mass*, ``F_0`` components (Fig. 3). ``J_pi``, ``J_ai``: Jacobians of the
  velocity of that point and of the angular velocity of body ``i`` relative to
  the base, in ``F_0`` (Eq. 52).
* Eq. 102: ``P_omega = -R sum m_i r_0^ix``, ``P_theta = R sum m_i J_pi``.
* Eq. 110: ``H_v = (sum m_i r_0^ix) R^T``, ``H_omega = I_0 + sum(R_0^i I_i R_0^iT -
  m_i r_0^ix r_0^ix)``, ``H_theta = sum(R_0^i I_i R_0^iT J_ai + m_i r_0^ix J_pi)``.
* Eqs. 118-119: ``H~_omega = H_omega - H_v P_omega / m_T``,
  ``H~_theta = H_theta - H_v P_theta / m_T``.
* Eq. 121: ``J~ = J_v (P_omega H~_omega^-1 H~_theta - P_theta) / m_T -
  J_omega H~_omega^-1 H~_theta + J_theta`` with, for the end-effector position
  (Eq. 11), ``J_v = U``, ``J_omega = -R r_0^ex`` and ``J_theta = R J_pe``; for the
  angular rows ``J_v = 0``, ``J_omega = R``, ``J_theta = R J_ae``.

Planar models (planar root joint) are treated as spatial systems moving in the
plane, and the rows ``x, y`` (and ``wz``) are kept: for bodies whose centres of
mass lie in the plane and whose inertia is diagonal in the plane axes the
out-of-plane momentum vanishes identically, so the spatial GJM restricted to
those rows equals the planar one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["NumpyGJM", "skew"]


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``a^x`` with ``a^x b = a x b``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    K = skew(axis)
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


@dataclass
class _Joint:
    parent: int  # index into the joint list, -1 for the base
    R_place: np.ndarray  # placement in the parent body frame
    p_place: np.ndarray
    axis: np.ndarray  # unit axis in the joint's own frame
    prismatic: bool
    mass: float
    com: np.ndarray  # centre of mass in the body frame
    inertia: np.ndarray  # about the centre of mass, body axes


class NumpyGJM:
    """Per-link GJM of one SMM, built from its Pinocchio model parameters.

    Args:
        robot: A SpaceManipulator with a serial or tree arm of 1-DOF revolute or
            prismatic joints.
    """

    def __init__(self, robot: Any) -> None:
        model = robot.model
        self.planar = bool(robot.planar)
        self.n_base_q = robot.n_base_q
        base = model.inertias[1]
        self.m0 = float(base.mass)
        self.c0 = np.array(base.lever, dtype=float)  # base CoM in base frame
        self.I0 = np.array(base.inertia, dtype=float)  # about the base CoM, base axes
        self.joints: list[_Joint] = []
        index = {}
        for jid in range(2, model.njoints):
            jm = model.joints[jid]
            name = jm.shortname()
            if name.startswith("JointModelR") and len(name) == 12:
                axis, prism = np.eye(3)["XYZ".index(name[-1])], False
            elif name.startswith("JointModelP") and len(name) == 12:
                axis, prism = np.eye(3)["XYZ".index(name[-1])], True
            elif name == "JointModelRevoluteUnaligned":
                axis, prism = np.array(jm.extract().axis, dtype=float), False
            elif name == "JointModelPrismaticUnaligned":
                axis, prism = np.array(jm.extract().axis, dtype=float), True
            else:
                raise ValueError(f"joint {model.names[jid]!r} of type {name} is not supported")
            pl = model.jointPlacements[jid]
            inert = model.inertias[jid]
            parent = model.parents[jid]
            index[jid] = len(self.joints)
            self.joints.append(
                _Joint(
                    parent=-1 if parent == 1 else index[parent],
                    R_place=np.array(pl.rotation),
                    p_place=np.array(pl.translation),
                    axis=axis / np.linalg.norm(axis),
                    prismatic=prism,
                    mass=float(inert.mass),
                    com=np.array(inert.lever, dtype=float),
                    inertia=np.array(inert.inertia, dtype=float),
                )
            )
        frame = model.frames[robot.ee_frame_id]
        self.ee_parent = -1 if frame.parentJoint == 1 else index[frame.parentJoint]
        self.ee_R = np.array(frame.placement.rotation)
        self.ee_p = np.array(frame.placement.translation)
        self.mT = self.m0 + sum(j.mass for j in self.joints)
        self.n = len(self.joints)

    # ------------------------------------------------------------------ kinematics
    def base_rotation(self, q: np.ndarray) -> np.ndarray:
        """``R_I^0`` from the root coordinates of ``q``."""
        if self.planar:
            c, s = q[2], q[3]
            return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        x, y, z, w = q[3:7]
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )

    def _forward(self, theta: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
        """Body rotations ``R_0^i``, joint origins and joint axes, all in ``F_0``."""
        Rs, ps, zs = [], [], []
        for i, j in enumerate(self.joints):
            if j.parent < 0:
                Rp, pp = np.eye(3), np.zeros(3)
            else:
                Rp, pp = Rs[j.parent], ps[j.parent]
            R = Rp @ j.R_place
            p = pp + Rp @ j.p_place
            z = R @ j.axis
            if j.prismatic:
                p = p + z * theta[i]
            else:
                R = R @ _rot(j.axis, theta[i])
            Rs.append(R)
            ps.append(p)
            zs.append(z)
        return Rs, ps, zs

    def _ancestors(self, i: int) -> list[int]:
        out = []
        while i >= 0:
            out.append(i)
            i = self.joints[i].parent
        return out

    def _point_jacobians(self, i: int, point: np.ndarray, ps, zs) -> tuple[np.ndarray, np.ndarray]:
        """``J_p`` and ``J_a`` (F_0) of a point fixed in body ``i`` (Eq. 52)."""
        Jp = np.zeros((3, self.n))
        Ja = np.zeros((3, self.n))
        for k in self._ancestors(i):
            if self.joints[k].prismatic:
                Jp[:, k] = zs[k]
            else:
                Jp[:, k] = np.cross(zs[k], point - ps[k])
                Ja[:, k] = zs[k]
        return Jp, Ja

    # ------------------------------------------------------------------ the GJM
    def gjm(self, q: np.ndarray, task: str = "position") -> np.ndarray:
        """GJM of Eq. 121 at configuration ``q`` (Pinocchio layout, (nq,)).

        Returns:
            Shape (m, n): rows x, y, z (position) or x, y, z, wx, wy, wz (pose),
            world axes; planar models keep x, y (and wz).
        """
        q = np.asarray(q, dtype=float)
        R = self.base_rotation(q)
        theta = q[self.n_base_q :]
        Rs, ps, zs = self._forward(theta)
        n = self.n
        sum_mr_x = np.zeros((3, 3))  # sum m_i r_0^ix
        sum_mJp = np.zeros((3, n))  # sum m_i J_pi
        H_omega = self.I0.copy()
        H_theta = np.zeros((3, n))
        for i, j in enumerate(self.joints):
            com_0 = ps[i] + Rs[i] @ j.com  # body-i CoM in F_0, from the base frame origin
            r = com_0 - self.c0  # r_0^i: from the base CoM
            rx = skew(r)
            Jp, Ja = self._point_jacobians(i, com_0, ps, zs)
            I_i0 = Rs[i] @ j.inertia @ Rs[i].T  # R_0^i I_i R_0^iT
            sum_mr_x += j.mass * rx
            sum_mJp += j.mass * Jp
            H_omega += I_i0 - j.mass * rx @ rx
            H_theta += I_i0 @ Ja + j.mass * rx @ Jp
        P_omega = -R @ sum_mr_x  # Eq. 102
        P_theta = R @ sum_mJp
        H_v = sum_mr_x @ R.T  # Eq. 110
        Ht_omega = H_omega - H_v @ P_omega / self.mT  # Eq. 118
        Ht_theta = H_theta - H_v @ P_theta / self.mT  # Eq. 119
        W = np.linalg.solve(Ht_omega, Ht_theta)  # H~_omega^-1 H~_theta (Eq. 120)
        # end-effector point and Jacobians relative to the base (Eq. 11)
        if self.ee_parent < 0:
            pe = self.ee_p
            Jpe, Jae = np.zeros((3, n)), np.zeros((3, n))
        else:
            k = self.ee_parent
            pe = ps[k] + Rs[k] @ self.ee_p
            Jpe, Jae = self._point_jacobians(k, pe, ps, zs)
        r_e = pe - self.c0
        J_omega = -R @ skew(r_e)
        self._last = (R, P_omega, P_theta, J_omega, Jpe, Jae)  # for attitude_controlled
        lin = (P_omega @ W - P_theta) / self.mT - J_omega @ W + R @ Jpe  # Eq. 121
        ang = -R @ W + R @ Jae  # angular rows: J_v = 0, J_omega = R, J_theta = R J_ae
        if self.planar:
            return lin[:2] if task == "position" else np.vstack([lin[:2], ang[2:3]])
        return lin if task == "position" else np.vstack([lin, ang])

    def attitude_controlled(self, q: np.ndarray, task: str = "position") -> np.ndarray:
        """Eq. 141: ``[J_omega - J_v P_v^-1 P_omega, J_theta - J_v P_v^-1 P_theta]`` with ``P_v = m_T U``.

        Returns:
            Shape (m, k + n), columns ``[omega (F_0 components), theta_dot]``; planar
            models keep the ``omega_z`` column (``k = 1``).
        """
        self.gjm(q, task)
        R, P_omega, P_theta, J_omega, Jpe, Jae = self._last
        lin = np.hstack([J_omega - P_omega / self.mT, R @ Jpe - P_theta / self.mT])  # Eq. 141, J_v = U
        ang = np.hstack([R, R @ Jae])  # angular rows: J_v = 0
        if self.planar:
            cols = [2, *range(3, 3 + self.n)]
            return lin[:2, cols] if task == "position" else np.vstack([lin[:2, cols], ang[2:3, cols]])
        return lin if task == "position" else np.vstack([lin, ang])

    def gjm_batch(self, Q: np.ndarray, task: str = "position") -> np.ndarray:
        """Loop of :meth:`gjm` over configurations (N, nq); returns (N, m, n)."""
        return np.stack([self.gjm(q, task) for q in Q])
