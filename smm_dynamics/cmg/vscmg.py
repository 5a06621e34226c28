"""Variable-speed CMG (VSCMG) clusters: Antonello et al. 2019 Eqs. 40-43 and 51-53.

A :class:`VSCMGCluster` is a :class:`~smm_dynamics.cmg.cluster.Cluster` (same gimbal geometry;
its constant-speed momentum ``h = I_ws Omega_0`` uses the nominal wheel speeds) plus the wheel and
gimbal inertias, so that the wheel speeds ``Omega`` become state. Notation of Antonello et al. 2019 (all vectors
in base axes, ``[x]^d`` the diagonal matrix of ``x``):

* ``A_s``, ``A_t``, ``A_g``: spin, torque and gimbal unit axes, ``(3, n)``
  (:meth:`Cluster.spin_axes`, :meth:`Cluster.torque_axes`, :attr:`Cluster.gimbal_axes`);
* ``I_ws``: wheel spin inertia; ``I_c* = I_g* + I_w*`` gimbal-plus-wheel inertias about the spin
  (s), torque (t) and gimbal (g) axes, diagonal ``(n, n)``; ``I_cst = I_cs - I_ct``.

Equation of motion of the satellite with the cluster (Eq. 40)::

    (A_t [gd]^d I_cst A_s^T + A_s [gd]^d I_cst A_t^T) w + J w_dot + A_g I_cg gdd
      + A_t I_ws [Omega]^d gd + A_s I_ws Omega_dot
      + w x (J w + A_g I_cg gd + A_s I_ws Omega) = M_ext,
    J = I_B + A_s I_cs A_s^T + A_t I_ct A_t^T + A_g I_cg A_g^T                       (41)

It is exactly ``d/dt|_B H + w x H = M_ext`` for the body-frame momentum
``H = J w + A_g I_cg gd + A_s I_ws Omega`` (the first term is ``J_dot w``); CMG mode (Eq. 42) is
``Omega_dot = 0`` and RW mode (Eq. 43) ``gd = gdd = 0``.

Torque of the wheels on the satellite, neglecting the gimbal acceleration term as Antonello et al. 2019 do
(Eqs. 51-53)::

    tau_wh = -C gd - D Omega_dot - tau_gy
    C = A_t I_cst [A_s^T w]^d + A_s I_cst [A_t^T w]^d + A_t I_ws [Omega]^d + [w x] A_g I_cg
    D = A_s I_ws,   tau_gy = w x A_s I_ws Omega
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from smm_dynamics._checks import finite_array
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.geometry import as_float_array
from smm_dynamics.exceptions import InvalidCluster, InvalidParameter

__all__ = ["DeviceMotion", "VSCMGCluster", "VSCMGRotors"]

_Vec = float | Sequence[float] | np.ndarray


def _per_wheel(value: _Vec, n: int, key: str, *, positive: bool) -> np.ndarray:
    """``value`` (scalar or ``(n,)``) as a read-only finite ``(n,)`` array, > 0 (``positive``) or >= 0."""
    v = as_float_array(value, key).copy()
    if v.ndim == 0:
        v = np.full(n, float(v))
    if v.shape != (n,):
        raise InvalidCluster(f"key {key!r}: expected a scalar or shape ({n},), got {v.shape}")
    if np.any(v <= 0) if positive else np.any(v < 0):
        raise InvalidCluster(f"key {key!r}: must be finite and {'> 0' if positive else '>= 0'}, got {v.tolist()}")
    v.setflags(write=False)
    return v


@dataclass(frozen=True, eq=False)
class VSCMGRotors:
    """Wheel speeds and inertias of a :class:`VSCMGCluster` (each a scalar or one value per gimbal).

    Attributes:
        wheel_speed: Nominal wheel speeds ``Omega_0`` [rad/s], > 0, scalar or ``(n,)``; sets the
            constant-speed momentum ``h = I_ws Omega_0`` of the underlying :class:`Cluster`.
        wheel_inertia: ``(I_ws, I_wt, I_wg)`` wheel inertias about spin, torque and gimbal axes
            [kg m^2], each a scalar or ``(n,)``; ``I_ws > 0``.
        gimbal_inertia: ``(I_gs, I_gt, I_gg)`` gimbal-frame inertias [kg m^2], each >= 0.

    Raises:
        InvalidCluster: ``wheel_inertia`` or ``gimbal_inertia`` not a (spin, torque, gimbal) triple;
            the values themselves are checked against the cluster's ``n`` by :class:`VSCMGCluster`.
    """

    wheel_speed: _Vec
    wheel_inertia: tuple[_Vec, _Vec, _Vec]
    gimbal_inertia: tuple[_Vec, _Vec, _Vec] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for key in ("wheel_inertia", "gimbal_inertia"):
            triple = getattr(self, key)
            if isinstance(triple, (str, bytes, Mapping)) or not hasattr(triple, "__len__") or len(triple) != 3:
                raise InvalidCluster(f"key {key!r}: expected a (spin, torque, gimbal) triple, got {triple!r}")


@dataclass(frozen=True, eq=False)
class DeviceMotion:
    """Gimbal and wheel motion of a VSCMG cluster at one instant (for :meth:`VSCMGCluster.angular_acceleration`).

    Attributes:
        gamma: Gimbal angles [rad], ``(n,)``.
        gamma_dot: Gimbal rates [rad/s], ``(n,)``.
        wheel_speed: Wheel speeds relative to the gimbals [rad/s], ``(n,)``.
        gamma_ddot: Gimbal accelerations [rad/s^2], ``(n,)``; None: zeros.
        wheel_acceleration: Wheel accelerations [rad/s^2], ``(n,)``; None: zeros (CMG mode, Eq. 42).

    Shapes and finiteness are checked against the cluster by the method reading the motion.
    """

    gamma: np.ndarray | Sequence[float]
    gamma_dot: np.ndarray | Sequence[float]
    wheel_speed: np.ndarray | Sequence[float]
    gamma_ddot: np.ndarray | Sequence[float] | None = None
    wheel_acceleration: np.ndarray | Sequence[float] | None = None


def _skew(w: np.ndarray) -> np.ndarray:
    """``[w x]``, the cross-product matrix of a 3-vector (cheaper than ``np.cross`` per call)."""
    w0, w1, w2 = w.tolist()
    return np.array([[0.0, -w2, w1], [w2, 0.0, -w0], [-w1, w0, 0.0]])


class VSCMGCluster(Cluster):
    """A cluster of ``n`` variable-speed single-gimbal CMGs.

    Args:
        gimbal_axes: Unit gimbal axes, base axes, ``(3, n)``.
        spin_axes0: Unit spin axes at zero gimbal angle, base axes, ``(3, n)``.
        rotors: Wheel speeds and wheel and gimbal inertias (:class:`VSCMGRotors`).
        position: Optional cluster location in the base frame [m], informational.
        kind: Name of the geometry (``"pyramid"``, ``"parallel"``, ... or ``"custom"``), as for
            :class:`Cluster`; :meth:`from_cluster` keeps that of the source cluster.

    Raises:
        InvalidCluster: invalid axes (as :class:`Cluster`), inertias or speeds; the message names
            the key (``wheel_speed``, ``wheel_inertia[spin]``, ...).
    """

    __slots__ = ("_Icg", "_Ics", "_Ict", "_Iws", "_Omega0", "_cols", "_gimbal_inertia", "_wheel_inertia")

    def __init__(
        self,
        gimbal_axes: np.ndarray,
        spin_axes0: np.ndarray,
        rotors: VSCMGRotors,
        *,
        position: Sequence[float] | np.ndarray | None = None,
        kind: str = "custom",
        _params: Mapping[str, Any] | None = None,
    ) -> None:
        if not isinstance(rotors, VSCMGRotors):
            raise InvalidCluster(f"rotors: expected a VSCMGRotors, got {type(rotors).__name__}")
        n = np.asarray(gimbal_axes).shape[-1] if np.ndim(gimbal_axes) == 2 else 0
        wheel_inertia, gimbal_inertia = rotors.wheel_inertia, rotors.gimbal_inertia
        Iws = _per_wheel(wheel_inertia[0], n, "wheel_inertia[spin]", positive=True)
        Iwt = _per_wheel(wheel_inertia[1], n, "wheel_inertia[torque]", positive=False)
        Iwg = _per_wheel(wheel_inertia[2], n, "wheel_inertia[gimbal]", positive=False)
        Igs, Igt, Igg = (
            _per_wheel(v, n, f"gimbal_inertia[{k}]", positive=False)
            for v, k in zip(gimbal_inertia, ("spin", "torque", "gimbal"), strict=True)
        )
        Omega0 = _per_wheel(rotors.wheel_speed, n, "wheel_speed", positive=True)
        super().__init__(gimbal_axes, spin_axes0, Iws * Omega0, position=position, kind=kind, _params=_params)
        self._wheel_inertia = (Iws, Iwt, Iwg)
        self._gimbal_inertia = (Igs, Igt, Igg)
        self._Iws = Iws
        self._Ics = Igs + Iws
        self._Ict = Igt + Iwt
        self._Icg = Igg + Iwg
        self._Omega0 = Omega0
        for a in (self._Ics, self._Ict, self._Icg):
            a.setflags(write=False)
        G, H0, F0 = self.gimbal_axes, self.spin_axes0, self.torque_axes0
        self._cols = tuple(
            (tuple(G[:, i].tolist()), tuple(H0[:, i].tolist()), tuple(F0[:, i].tolist()),
             float(Iws[i]), float(self._Ics[i] - self._Ict[i]), float(self._Icg[i]))
            for i in range(self.n)
        )  # fmt: skip

    @classmethod
    def from_cluster(cls, cluster: Cluster, rotors: VSCMGRotors) -> VSCMGCluster:
        """A VSCMG cluster with the gimbal geometry of ``cluster`` and the given rotors (its ``h`` is replaced)."""
        return cls(
            cluster.gimbal_axes,
            cluster.spin_axes0,
            rotors,
            position=cluster.position,
            kind=cluster.kind,
            _params=cluster.geometry_parameters,
        )

    # ------------------------------------------------------------------ properties

    @property
    def wheel_spin_inertia(self) -> np.ndarray:
        """``I_ws`` [kg m^2], ``(n,)``."""
        return self._Iws

    @property
    def assembly_inertia(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(I_cs, I_ct, I_cg)`` gimbal-plus-wheel inertias [kg m^2], each ``(n,)``."""
        return self._Ics, self._Ict, self._Icg

    @property
    def wheel_inertia(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(I_ws, I_wt, I_wg)`` wheel inertias about spin, torque, gimbal axes [kg m^2], each ``(n,)``."""
        return self._wheel_inertia

    @property
    def gimbal_inertia(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(I_gs, I_gt, I_gg)`` gimbal-frame inertias [kg m^2], each ``(n,)``."""
        return self._gimbal_inertia

    @property
    def wheel_speed(self) -> np.ndarray:
        """Nominal wheel speeds ``Omega_0`` [rad/s], ``(n,)``."""
        return self._Omega0

    def _same_extra(self, other: Cluster) -> bool:
        return isinstance(other, VSCMGCluster) and all(
            np.array_equal(a, b)
            for a, b in zip(
                (self._Omega0, *self._wheel_inertia, *self._gimbal_inertia),
                (other._Omega0, *other._wheel_inertia, *other._gimbal_inertia),
                strict=True,
            )
        )

    def __repr__(self) -> str:
        return f"VSCMGCluster(n={self.n}, I_ws={self._Iws.tolist()}, Omega0={self._Omega0.tolist()})"

    # ------------------------------------------------------------------ model

    def _axes(self, gamma: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        g = finite_array("gamma", gamma, (self.n,))
        c, s = np.cos(g), np.sin(g)
        As = self.spin_axes0 * c + self.torque_axes0 * s
        At = self.torque_axes0 * c - self.spin_axes0 * s
        return As, At, self.gimbal_axes

    def inertia(self, gamma: np.ndarray) -> np.ndarray:
        """Cluster contribution to the spacecraft inertia, Eq. 41 without ``I_B`` [kg m^2], (3, 3).

        Args:
            gamma: Gimbal angles [rad], ``(n,)``.
        """
        As, At, Ag = self._axes(gamma)
        return (As * self._Ics) @ As.T + (At * self._Ict) @ At.T + (Ag * self._Icg) @ Ag.T

    def device_momentum(self, gamma: np.ndarray, gamma_dot: np.ndarray, wheel_speed: np.ndarray) -> np.ndarray:
        """Momentum of gimbals and wheels relative to the base, ``A_g I_cg gd + A_s I_ws Omega``.

        Args:
            gamma: Gimbal angles [rad], ``(n,)``.
            gamma_dot: Gimbal rates [rad/s], ``(n,)``.
            wheel_speed: Wheel speeds relative to the gimbals [rad/s], ``(n,)``.

        Returns:
            [N m s], base axes, ``(3,)``.
        """
        As, _, Ag = self._axes(gamma)
        gd = finite_array("gamma_dot", gamma_dot, (self.n,))
        Om = finite_array("wheel_speed", wheel_speed, (self.n,))
        return Ag @ (self._Icg * gd) + As @ (self._Iws * Om)

    def total_momentum(
        self,
        body_inertia: np.ndarray,
        gamma: np.ndarray,
        gamma_dot: np.ndarray,
        wheel_speed: np.ndarray,
        omega_B: np.ndarray,
    ) -> np.ndarray:
        """Angular momentum of spacecraft plus cluster, ``J w + A_g I_cg gd + A_s I_ws Omega``.

        Args:
            body_inertia: ``I_B`` [kg m^2], ``(3, 3)``, base axes, about the system centre of mass.
            gamma: Gimbal angles [rad], ``(n,)``.
            gamma_dot: Gimbal rates [rad/s], ``(n,)``.
            wheel_speed: Wheel speeds [rad/s], ``(n,)``.
            omega_B: Base angular velocity w.r.t. inertial, base axes [rad/s], ``(3,)``.

        Returns:
            [N m s], base axes, ``(3,)``.
        """
        IB = finite_array("body_inertia", body_inertia, (3, 3))
        w = finite_array("omega_B", omega_B, (3,))
        return (IB + self.inertia(gamma)) @ w + self.device_momentum(gamma, gamma_dot, wheel_speed)

    def control_matrices(
        self, gamma: np.ndarray, wheel_speed: np.ndarray, omega_B: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(C, D, tau_gy)`` of Antonello et al. 2019 Eqs. 51-53.

        Args:
            gamma: Gimbal angles [rad], ``(n,)``.
            wheel_speed: Wheel speeds [rad/s], ``(n,)``.
            omega_B: Base angular velocity w.r.t. inertial, base axes [rad/s], ``(3,)``; default 0.

        Returns:
            ``C`` [N m s], ``(3, n)``; ``D = A_s I_ws`` [kg m^2], ``(3, n)``; ``tau_gy`` [N m],
            ``(3,)``.
        """
        n = self.n
        g = finite_array("gamma", gamma, (n,)).tolist()
        Om = finite_array("wheel_speed", wheel_speed, (n,)).tolist()
        w = [0.0, 0.0, 0.0] if omega_B is None else finite_array("omega_B", omega_B, (3,)).tolist()
        return self._control_matrices(g, Om, w)

    def _native_constants(self) -> np.ndarray:
        """The constants of :meth:`_control_matrices` for the C kernel, (n, 12).

        One row per gimbal: ``[g (3), a (3), b (3), I_ws, I_cs - I_ct, I_cg]`` (gimbal, spin and
        torque axes at zero angle in base axes, inertias [kg m^2]), the layout of
        ``smm_dynamics.sim.plants._native_devices.control_matrices``.
        """
        return np.array([[*G, *A, *B, iws, icst, icg] for G, A, B, iws, icst, icg in self._cols]).reshape(self.n, 12)

    def _control_matrices(
        self, g: list[float], Om: list[float], w: list[float]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`control_matrices` on checked values: ``g``, ``Om`` (n floats each), ``w`` (3 floats)."""
        w0, w1, w2 = w
        # Per wheel on plain floats (about 3x faster than the same products of (3, n) arrays):
        # C_i = t_i (I_ws Omega_i + I_cst s_i.w) + s_i I_cst t_i.w + I_cg w x g_i, D_i = I_ws s_i.
        C, D = [], []
        h0 = h1 = h2 = 0.0
        for i, (G, A, B, iws, icst, icg) in enumerate(self._cols):
            co, si = math.cos(g[i]), math.sin(g[i])
            s0, s1, s2 = A[0] * co + B[0] * si, A[1] * co + B[1] * si, A[2] * co + B[2] * si
            t0, t1, t2 = B[0] * co - A[0] * si, B[1] * co - A[1] * si, B[2] * co - A[2] * si
            hw = iws * Om[i]
            ka = hw + icst * (w0 * s0 + w1 * s1 + w2 * s2)
            kb = icst * (w0 * t0 + w1 * t1 + w2 * t2)
            C.append(
                (
                    t0 * ka + s0 * kb + icg * (w1 * G[2] - w2 * G[1]),
                    t1 * ka + s1 * kb + icg * (w2 * G[0] - w0 * G[2]),
                    t2 * ka + s2 * kb + icg * (w0 * G[1] - w1 * G[0]),
                )
            )
            D.append((s0 * iws, s1 * iws, s2 * iws))
            h0, h1, h2 = h0 + s0 * hw, h1 + s1 * hw, h2 + s2 * hw
        tau_gy = np.array([w1 * h2 - w2 * h1, w2 * h0 - w0 * h2, w0 * h1 - w1 * h0])  # w x A_s I_ws Omega
        return np.array(C).T, np.array(D).T, tau_gy

    def torque_on_base(
        self,
        gamma: np.ndarray,
        gamma_dot: np.ndarray,
        wheel_speed: np.ndarray,
        wheel_acceleration: np.ndarray,
        omega_B: np.ndarray | None = None,
    ) -> np.ndarray:
        """Torque of the cluster on the spacecraft, Antonello et al. 2019 Eq. 52: ``-C gd - D Omega_dot - tau_gy``.

        Neglects the gimbal-acceleration term ``A_g I_cg gdd`` (as Antonello et al. 2019 do).

        Args:
            gamma: Gimbal angles [rad], ``(n,)``.
            gamma_dot: Gimbal rates [rad/s], ``(n,)``.
            wheel_speed: Wheel speeds [rad/s], ``(n,)``.
            wheel_acceleration: Wheel accelerations [rad/s^2], ``(n,)``.
            omega_B: Base angular velocity, base axes [rad/s], ``(3,)``; default 0.

        Returns:
            [N m], base axes, ``(3,)``.
        """
        C, D, tau_gy = self.control_matrices(gamma, wheel_speed, omega_B)
        gd = finite_array("gamma_dot", gamma_dot, (self.n,))
        Od = finite_array("wheel_acceleration", wheel_acceleration, (self.n,))
        return -C @ gd - D @ Od - tau_gy

    def reference_from_base_torque(  # type: ignore[override]
        self,
        gamma: np.ndarray,
        torque_on_base: np.ndarray,
        omega_B: np.ndarray,
        wheel_speed: np.ndarray | None = None,
    ) -> np.ndarray:
        """Steering reference ``tau_ref = -torque_on_base - tau_gy`` (so that ``G x = tau_ref``).

        The VSCMG analogue of :meth:`Cluster.reference_from_base_torque` (Antonello et al. 2019 Eq. 57 reads
        ``x = -G^+ (tau_c + tau_gy) = G^+ tau_ref``).

        Args:
            gamma: Gimbal angles [rad], ``(n,)``.
            torque_on_base: Desired torque on the spacecraft ``tau_c`` [N m], base axes, ``(3,)``.
            omega_B: Base angular velocity, base axes [rad/s], ``(3,)``.
            wheel_speed: Wheel speeds [rad/s], ``(n,)``; default the nominal speeds.
        """
        Om = self._Omega0 if wheel_speed is None else wheel_speed
        _, _, tau_gy = self.control_matrices(gamma, Om, omega_B)
        return -finite_array("torque_on_base", torque_on_base, (3,)) - tau_gy

    def angular_acceleration(
        self,
        body_inertia: np.ndarray,
        motion: DeviceMotion,
        omega_B: np.ndarray,
        external_moment: np.ndarray | None = None,
    ) -> np.ndarray:
        """Spacecraft angular acceleration from Eq. 40 (Eqs. 42-43 are its special cases).

        Args:
            body_inertia: ``I_B`` [kg m^2], ``(3, 3)``, base axes.
            motion: Gimbal angles, rates and accelerations and wheel speeds and accelerations,
                each ``(n,)`` (:class:`DeviceMotion`).
            omega_B: Base angular velocity w.r.t. inertial, base axes [rad/s], ``(3,)``.
            external_moment: ``M_ext`` on the whole spacecraft [N m], base axes, ``(3,)``.

        Returns:
            ``w_dot`` [rad/s^2], base axes, ``(3,)``.
        """
        if not isinstance(motion, DeviceMotion):
            raise InvalidParameter("motion", type(motion).__name__, "must be a DeviceMotion")
        n, mo = self.n, motion
        IB = finite_array("body_inertia", body_inertia, (3, 3))
        As, At, Ag = self._axes(mo.gamma)
        gd = finite_array("gamma_dot", mo.gamma_dot, (n,))
        gdd = np.zeros(n) if mo.gamma_ddot is None else finite_array("gamma_ddot", mo.gamma_ddot, (n,))
        Om = finite_array("wheel_speed", mo.wheel_speed, (n,))
        Od = (
            np.zeros(n)
            if mo.wheel_acceleration is None
            else finite_array("wheel_acceleration", mo.wheel_acceleration, (n,))
        )
        w = finite_array("omega_B", omega_B, (3,))
        M = np.zeros(3) if external_moment is None else finite_array("external_moment", external_moment, (3,))
        J = IB + (As * self._Ics) @ As.T + (At * self._Ict) @ At.T + (Ag * self._Icg) @ Ag.T
        k = gd * (self._Ics - self._Ict)
        Jdot_w = At @ (k * (As.T @ w)) + As @ (k * (At.T @ w))
        H = J @ w + Ag @ (self._Icg * gd) + As @ (self._Iws * Om)
        rhs = M - Jdot_w - Ag @ (self._Icg * gdd) - At @ (self._Iws * Om * gd) - As @ (self._Iws * Od) - _skew(w) @ H
        return np.linalg.solve(J, rhs)
