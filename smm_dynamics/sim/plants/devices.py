"""Momentum-exchange devices on the base of an SMM: gimbals and wheels as seen by the multibody.

Model (all vectors in base axes; ``g_i`` gimbal axis, ``s_i(gamma_i)`` spin axis,
``t_i = g_i x s_i`` torque axis, ``ds_i/dgamma_i = t_i``):

* the gimbal frames and wheels are rigid bodies whose mass and *locked* inertia (at a nominal
  gimbal angle) are part of the base body of the Pinocchio model;
* their motion relative to the base carries the relative angular momentum (no linear momentum: the
  rotors are balanced)::

      h = sum_i I_cg,i gamma_dot_i g_i + sum_i h_w,i s_i(gamma_i),   h_w,i = I_ws,i Omega_i

  (a constant-speed :class:`~smm_dynamics.cmg.Cluster` has ``I_cg = 0`` and ``h_w = h``, Titus
  1998 Eq. 263); this is ``cluster.device_momentum(gamma, gamma_dot, wheel_speed)``;
* the Lagrangian is ``L = 1/2 v^T M(q) v + omega . h + 1/2 sum_i (I_cg gamma_dot_i^2 + I_ws
  Omega_i^2)`` (the cross terms of the gimbal-frame and wheel kinetic energies with the base rate
  ``omega``; the wheel's absolute spin is ``Omega_i + s_i . omega``). Its base rows give the couple
  on the base (the Euler-Poincare term of ``omega . h``)::

      tau_dev = -(dh/dt|_B + omega x h)
      dh/dt|_B = sum_i [I_cg gamma_ddot_i g_i + I_ws Omega_dot_i s_i + h_w,i gamma_dot_i t_i]

  which contains the gimbal-acceleration reaction and the gyroscopic terms for any device motion
  (commanded or idle), so ``L_SMM + R_B h`` is conserved without external wrench; the device rows
  give the motor torques (:meth:`DeviceModel.motor_torques`) whose power balances the kinetic
  energy.

Neglected (written down with its size): the change of the locked inertia with the gimbal angles,
``(I_cs - I_ct)`` per gimbal (0.057 kg m^2 for the Antonello cluster, 0.4 % of the 13 kg m^2 base),
and the gimbal frames' and wheels' offsets from the base centre of mass beyond their locked mass.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType

import numpy as np

from smm_dynamics._native import kernel
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.vscmg import VSCMGCluster
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = ["DeviceModel", "WheelTorque"]

#: ``wheel_torque(speed (n,)) -> torque (n,)`` [rad/s -> N m]: extra torque on the wheels (friction).
WheelTorque = Callable[[np.ndarray], np.ndarray]


def native_kernel() -> ModuleType | None:
    """The compiled couple and VSCMG control matrices (:mod:`._native_devices`), or None (not built, or ``SMM_PURE``).

    Read when a :class:`DeviceModel` is made, and by the lemniscate controller of
    :mod:`smm_dynamics.scenarios.antonello` (Eqs. 51-53). The kernel repeats
    :meth:`DeviceModel.couple`'s and ``VSCMGCluster._control_matrices``' arithmetic operation for
    operation (no fused multiply-add), so both give the same bits.
    """
    return kernel("smm_dynamics.sim.plants._native_devices")


class DeviceModel:
    """Gimbal and wheel states of a cluster and their coupling to the base.

    State layout ``x = [gamma (n), gamma_dot (n), Omega (n)]`` for a
    :class:`~smm_dynamics.cmg.vscmg.VSCMGCluster`; ``[gamma (n), gamma_dot (n)]`` for a
    constant-speed :class:`~smm_dynamics.cmg.Cluster` (rotor momenta fixed at ``cluster.h``).

    Args:
        cluster: The cluster (axes in base axes).
        wheel_torque: Optional ``(speed (n,)) -> torque (n,)`` [N m] on the wheels beyond the
            commanded acceleration (friction); VSCMG only.

    Raises:
        InvalidParameter: ``wheel_torque`` with a constant-speed cluster.
        ShapeError: ``wheel_torque`` does not return ``(n,)``.
    """

    def __init__(self, cluster: Cluster, wheel_torque: WheelTorque | None = None) -> None:
        n = cluster.n
        self.n = n
        self.G = np.array(cluster.gimbal_axes)
        self.H0 = np.array(cluster.spin_axes0)
        self.F0 = np.array(cluster.torque_axes0)
        self.variable_speed = isinstance(cluster, VSCMGCluster)
        if self.variable_speed:
            self.Icg = np.array(cluster.assembly_inertia[2])
            self.Iws = np.array(cluster.wheel_spin_inertia)
        else:
            self.Icg = np.zeros(n)
            self.Iws = np.zeros(n)
        self.h = np.array(cluster.h)
        self.nx = 3 * n if self.variable_speed else 2 * n
        if wheel_torque is not None:  # checked once: a callable (n,) -> (n,) on a variable-speed cluster
            if not self.variable_speed:
                raise InvalidParameter("wheel_torque", "given", "a constant-speed Cluster has no wheel states")
            shape = np.shape(wheel_torque(np.zeros(n)))
            if shape != (n,):
                raise ShapeError("wheel_torque(speed)", f"({n},)", shape)
        self.wheel_torque = wheel_torque
        self._cols = [
            (tuple(self.G[:, i].tolist()), tuple(self.H0[:, i].tolist()), tuple(self.F0[:, i].tolist()),
             float(self.Icg[i]), float(self.Iws[i]), float(self.h[i]))
            for i in range(n)
        ]  # fmt: skip
        # the same constants for the C kernel, one row per device: [g (3), a (3), b (3), I_cg, I_ws, h]
        self._consts = np.array([[*g, *a, *b, icg, iws, hf] for g, a, b, icg, iws, hf in self._cols]).reshape(n, 12)
        self._kernel = native_kernel()

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(gamma, gamma_dot, h_w)``: angles [rad], rates [rad/s], rotor momenta [N m s], each (n,)."""
        n = self.n
        hw = self.Iws * x[2 * n : 3 * n] if self.variable_speed else self.h
        return x[:n], x[n : 2 * n], hw

    def axes(self, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Spin and torque axes ``(S, T)``, base axes, each (3, n)."""
        c, s = np.cos(gamma), np.sin(gamma)
        return self.H0 * c + self.F0 * s, self.F0 * c - self.H0 * s

    def wheel_acceleration(self, x: np.ndarray, commanded: np.ndarray) -> np.ndarray:
        """``Omega_dot = commanded + wheel_torque(Omega) / I_ws`` [rad/s^2], (n,) (zeros at constant speed)."""
        if not self.variable_speed:
            return np.zeros(self.n)
        if self.wheel_torque is None:
            return commanded
        n = self.n
        return commanded + np.asarray(self.wheel_torque(x[2 * n : 3 * n]), dtype=float) / self.Iws

    def momentum(self, x: np.ndarray) -> np.ndarray:
        """Relative momentum ``h`` of gimbals and wheels [N m s], base axes, (3,)."""
        g, gd, hw = self.split(x)
        S, _ = self.axes(g)
        return self.G @ (self.Icg * gd) + S @ hw

    def couple(
        self, x: np.ndarray, omega: np.ndarray, gamma_ddot: np.ndarray, omega_dot_w: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Couple on the base ``-(dh/dt|_B + omega x h)`` [N m] and ``x_dot``.

        Evaluated at every RK4 stage, on plain floats (for n = 4 about a third faster than the
        same sums with small numpy arrays; :meth:`momentum` is the array form of ``h``).

        Args:
            x: Device states.
            omega: Base angular velocity w.r.t. inertial, base axes [rad/s], (3,).
            gamma_ddot: Gimbal accelerations [rad/s^2], (n,).
            omega_dot_w: Wheel accelerations relative to the gimbals [rad/s^2], (n,).

        Returns:
            ``(couple (3,), x_dot (nx,))``.
        """
        n, vs = self.n, self.variable_speed
        xl, gl = x.tolist(), gamma_ddot.tolist()
        ol = omega_dot_w.tolist() if vs else None
        w0, w1, w2 = omega.tolist()
        h0 = h1 = h2 = d0 = d1 = d2 = 0.0
        for i, (g, a, b, icg, iws, hfix) in enumerate(self._cols):
            c, s = math.cos(xl[i]), math.sin(xl[i])
            hw = iws * xl[2 * n + i] if vs else hfix
            s0, s1, s2 = a[0] * c + b[0] * s, a[1] * c + b[1] * s, a[2] * c + b[2] * s  # spin axis
            t0, t1, t2 = b[0] * c - a[0] * s, b[1] * c - a[1] * s, b[2] * c - a[2] * s  # torque axis
            kg, kd, hg = icg * xl[n + i], icg * gl[i], hw * xl[n + i]
            hs = iws * ol[i] if vs else 0.0
            h0 += g[0] * kg + s0 * hw
            h1 += g[1] * kg + s1 * hw
            h2 += g[2] * kg + s2 * hw
            d0 += g[0] * kd + s0 * hs + t0 * hg
            d1 += g[1] * kd + s1 * hs + t1 * hg
            d2 += g[2] * kd + s2 * hs + t2 * hg
        couple = np.array([-(d0 + w1 * h2 - w2 * h1), -(d1 + w2 * h0 - w0 * h2), -(d2 + w0 * h1 - w1 * h0)])
        xd = np.concatenate([x[n : 2 * n], gamma_ddot, omega_dot_w] if vs else [x[n : 2 * n], gamma_ddot])
        return couple, xd

    def add_couple(
        self, x: np.ndarray, v: np.ndarray, gamma_ddot: np.ndarray, omega_dot_w: np.ndarray, wrench: np.ndarray
    ) -> np.ndarray:
        """Add the couple of :meth:`couple` to ``wrench[3:]`` in place and return ``x_dot``.

        The C kernel when it is built (:func:`native_kernel`), else :meth:`couple` (the reference;
        also for arguments the kernel does not take, e.g. non-contiguous arrays): same bits.

        Args:
            x: Device states (nx,).
            v: The velocity (>= 6,), base rate ``omega = v[3:6]`` [rad/s] in base axes.
            gamma_ddot: Gimbal accelerations [rad/s^2], (n,).
            omega_dot_w: Wheel accelerations relative to the gimbals [rad/s^2], (n,) (read at variable speed).
            wrench: Base wrench ``[f, t]`` [N, N m], (6,), float64; its torque rows are incremented.

        Returns:
            ``x_dot`` (nx,).
        """
        k = self._kernel
        if k is not None:
            xd = np.empty(self.nx)
            try:
                k.couple(self._consts, x, v, gamma_ddot, omega_dot_w, wrench, xd, self.variable_speed)
                return xd
            except ValueError:  # a buffer the kernel does not take (checked before any write): the reference
                pass
        c, xd = self.couple(x, v[3:6], gamma_ddot, omega_dot_w)
        wrench[3:] += c
        return xd

    def motor_torques(
        self, x: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray, gamma_ddot: np.ndarray, omega_dot_w: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Gimbal and wheel motor torques [N m], each (n,): the device rows of the Lagrangian.

        ``u_g = I_cg (gamma_ddot + g . omega_dot) - h_w (t . omega)``,
        ``u_w = I_ws (Omega_dot + s . omega_dot + gamma_dot (t . omega))`` (zeros at constant speed).
        """
        g, gd, hw = self.split(x)
        S, T = self.axes(g)
        tw = T.T @ omega
        u_g = self.Icg * (gamma_ddot + self.G.T @ omega_dot) - hw * tw
        u_w = self.Iws * (omega_dot_w + S.T @ omega_dot + gd * tw)
        return u_g, u_w

    def kinetic_energy(self, x: np.ndarray, omega: np.ndarray) -> float:
        """``omega . h + 1/2 sum (I_cg gamma_dot^2 + I_ws Omega^2)`` [J] (the devices' share)."""
        n = self.n
        _, gd, _ = self.split(x)
        e = float(omega @ self.momentum(x)) + 0.5 * float(self.Icg @ gd**2)
        if self.variable_speed:
            e += 0.5 * float(self.Iws @ x[2 * n : 3 * n] ** 2)
        return e
