"""The SMM plant: Pinocchio's multibody with its CMG / VSCMG / wheel cluster and base wrench, coupled.

State: Pinocchio's ``q`` (nq,), ``v`` (nv,) of ``robot.model`` and the device states ``x`` of
:class:`~smm_dynamics.sim.plants.devices.DeviceModel` (``[gamma, gamma_dot, Omega]``; empty
without cluster). Input: an :class:`SMMInput` held over a control period (arm torques, gimbal and
wheel accelerations, the base wrench of thrusters or other external actuators).

Right-hand side at every RK4 stage: the cluster's couple on the base from the *current*
``omega_B, gamma, gamma_dot, Omega`` and the commanded accelerations,
``tau_dev = -(dh/dt|_B + omega_B x h)`` (gimbal-acceleration reaction and gyroscopic terms, whether
or not the cluster is commanded: idle spinning wheels stay coupled), plus the held base wrench,
then ABA (``pin.aba`` with one reused ``pin.Data`` and force vector) for ``a``. Equations in
``docs/control.md`` (section "The SMM plant").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.sim.plants.devices import DeviceModel, WheelTorque

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["SMMInput", "SMMPlant"]


@dataclass(frozen=True)
class SMMInput:
    """Input of :class:`SMMPlant`, held over one control period.

    Attributes:
        tau: Arm joint efforts [N m or N], (n_arm,).
        gimbal_acceleration: Gimbal accelerations ``gamma_ddot`` [rad/s^2], (n,) or empty.
        wheel_acceleration: Commanded wheel accelerations relative to the gimbals [rad/s^2], (n,)
            or empty (ignored at constant speed).
        base_wrench: External wrench on the base (thrusters) ``[f, t]``, base axes, about the base
            frame origin [N, N m], (6,).
        info: Controller quantities to record (not used by the plant).
    """

    tau: np.ndarray
    gimbal_acceleration: np.ndarray
    wheel_acceleration: np.ndarray
    base_wrench: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)


class SMMPlant:
    """A free-flyer SMM with its cluster (``robot.cmg`` by default) and an external base wrench.

    Args:
        robot: A free-flyer SpaceManipulator.
        cluster: The cluster on the base, default ``robot.cmg``; ``False`` for none.
        wheel_torque: Optional ``(speed (n,)) -> torque (n,)`` [N m] on the wheels (friction).

    Raises:
        InvalidParameter: a planar robot.
    """

    def __init__(self, robot: SpaceManipulator, cluster: Any = None, wheel_torque: WheelTorque | None = None) -> None:
        if robot.planar:
            raise InvalidParameter("robot", robot.name, "the SMM plant needs a free-flyer (spatial) root")
        self.robot = robot
        self.model = robot.model
        self.data = robot.create_data()
        # free-flyer root, one-coordinate joints after it: the engine may invert dIntegrate in closed form
        m = robot.model
        self.closed_form_tangent = m.joints[1].shortname() == "JointModelFreeFlyer" and all(
            m.joints[j].nq == m.joints[j].nv for j in range(2, m.njoints)
        )
        c = robot.cmg if cluster is None else (None if cluster is False else cluster)
        self.devices = None if c is None else DeviceModel(c, wheel_torque)
        self.n = 0 if c is None else c.n
        self.nx = 0 if self.devices is None else self.devices.nx
        self.n_arm = robot.n_arm
        self._tau = np.zeros(robot.nv)
        self._fext = pin.StdVec_Force()
        self._fext.extend(pin.Force.Zero() for _ in range(robot.model.njoints))
        self._f_base = self._fext[1]  # a reference into the vector, updated in place
        self._last: SMMInput | None = None

    def input(
        self,
        tau: Any = None,
        gimbal_acceleration: Any = None,
        wheel_acceleration: Any = None,
        base_wrench: Any = None,
        info: dict[str, Any] | None = None,
    ) -> SMMInput:
        """A checked :class:`SMMInput` (defaults zero).

        Raises:
            ShapeError: a component of the wrong length.
            InvalidParameter: a non-finite component.
        """

        def vec(name: str, value: Any, n: int) -> np.ndarray:
            if value is None:
                return np.zeros(n)
            arr = np.asarray(value, dtype=float).reshape(-1)
            if arr.shape != (n,):
                raise ShapeError(name, f"({n},)", arr.shape)
            if not np.all(np.isfinite(arr)):
                raise InvalidParameter(name, arr.tolist(), "must be finite")
            return arr

        return SMMInput(
            vec("tau", tau, self.n_arm),
            vec("gimbal_acceleration", gimbal_acceleration, self.n),
            vec("wheel_acceleration", wheel_acceleration, self.n),
            vec("base_wrench", base_wrench, 6),
            dict(info or {}),
        )

    def base_wrench(self, v: np.ndarray, x: np.ndarray, u: SMMInput) -> tuple[np.ndarray, np.ndarray]:
        """Total wrench on the base (devices + external), base axes, about the base origin (6,), and ``x_dot``."""
        return self.wrench(v, x, u.gimbal_acceleration, u.wheel_acceleration, u.base_wrench)

    def wrench(
        self, v: np.ndarray, x: np.ndarray, gimbal_acceleration: np.ndarray, wheel_acceleration: np.ndarray,
        external: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """:meth:`base_wrench` from the components of an input (no :class:`SMMInput` built).

        Args:
            v: Velocity (nv,), base twist in base axes first.
            x: Device states (nx,).
            gimbal_acceleration: ``gamma_ddot`` [rad/s^2], (n,).
            wheel_acceleration: Commanded wheel accelerations [rad/s^2], (n,).
            external: External base wrench ``[f, t]`` [N, N m], base axes, about the base origin, (6,).

        Returns:
            ``(wrench (6,), x_dot (nx,))`` as :meth:`base_wrench`.
        """
        w = external.copy()
        if self.devices is None:
            return w, x[:0]
        od = self.devices.wheel_acceleration(x, wheel_acceleration)
        return w, self.devices.add_couple(x, v, gimbal_acceleration, od, w)

    def rhs(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: SMMInput) -> tuple[np.ndarray, np.ndarray]:
        """``(a (nv,), x_dot (nx,))``: ABA with the devices' couple and the external base wrench."""
        d = self.devices
        if d is None:
            w, xd = u.base_wrench, x[:0]
        else:  # = self.wrench(...) inlined: this runs at every RK4 stage
            od = u.wheel_acceleration if d.wheel_torque is None else d.wheel_acceleration(x, u.wheel_acceleration)
            w = u.base_wrench.copy()
            xd = d.add_couple(x, v, u.gimbal_acceleration, od, w)
        self._f_base.vector = w
        if u is not self._last:  # the input is held over the stages of a step
            self._tau[6:] = u.tau
            self._last = u
        return pin.aba(self.model, self.data, q, v, self._tau, self._fext).copy(), xd

    def post_step(self, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """No normalisation (the engine keeps ``q`` on its manifold)."""
        return q, v, x

    # ------------------------------------------------------------------ physics of a state

    def total_momentum(self, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(p, L)``: linear momentum and angular momentum about the system CoM, world axes [N s, N m s].

        ``L = L_SMM + R_B h`` (Pinocchio's centroidal momentum plus the devices' relative momentum).
        """
        hg = pin.computeCentroidalMomentum(self.model, self.data, q, v)
        L = hg.angular.copy()
        if self.devices is not None:
            L += pin.Quaternion(q[3:7]).toRotationMatrix() @ self.devices.momentum(x)
        return hg.linear.copy(), L

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> float:
        """``1/2 v^T M v`` plus the devices' share (:meth:`DeviceModel.kinetic_energy`) [J]."""
        e = float(pin.computeKineticEnergy(self.model, self.data, q, v))
        return e if self.devices is None else e + self.devices.kinetic_energy(x, v[3:6])

    def internal_power(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: SMMInput) -> float:
        """Power of the arm, gimbal and wheel motor torques and the external base wrench [W]."""
        a, _ = self.rhs(t, q, v, x, u)
        p = float(u.tau @ v[6:]) + float(u.base_wrench @ v[:6])
        if self.devices is not None:
            od = self.devices.wheel_acceleration(x, u.wheel_acceleration)
            ug, uw = self.devices.motor_torques(x, v[3:6], a[3:6], u.gimbal_acceleration, od)
            n = self.n
            p += float(ug @ x[n : 2 * n])
            if self.devices.variable_speed:
                p += float(uw @ x[2 * n : 3 * n])
        return p
