"""Reaction wheels on the base: speed and torque limits, viscous and Coulomb bearing friction.

``n`` symmetric rotors spin about fixed unit axes ``a_i`` (the columns of ``A``, base axes) at
``Omega_i`` [rad/s] relative to the base. Rotor ``i`` has spin-axis inertia ``I_i`` [kg m^2]; its
transverse inertia and mass are part of the base's rigid body. All vectors are in **base axes**.

Wheel equation (spin-axis component of the rotor's angular momentum balance; the gyroscopic terms
of a symmetric rotor have no spin-axis component)::

    I_i (Omega_dot_i + a_i . omega_dot_B) = u_i + f_i(Omega_i)

with ``u_i`` the motor torque (:meth:`ReactionWheelArray.motor_torque`) and ``f_i`` the bearing
friction (:meth:`ReactionWheelArray.friction_torque`), both acting on the rotor from the base.

Base side: with the rotors' spin-axis inertia ``A diag(I) A^T`` *removed* from the base's rigid
body, the array acts on that body as the explicit torque (no ``omega_dot_B`` in it)::

    t_B = -A (u + f) - omega_B x h_w,        h_w = A diag(I) (A^T omega_B + Omega)

(:meth:`~ReactionWheelArray.base_torque`, :meth:`~ReactionWheelArray.momentum`); with the rotors
locked into the base's inertia instead, the momentum to add is ``A diag(I) Omega``
(:meth:`~ReactionWheelArray.relative_momentum`).

Coulomb friction is regularised: ``f_i = -b_i Omega_i - c_i sat(Omega_i / eps)``, linear inside the
band ``|Omega| < eps`` (``stiction_band``). Outside the band it is the exact viscous + Coulomb law;
inside, an unpowered rotor decays exponentially with time constant ``I / (b + c / eps)`` instead of
stopping, and a held motor torque ``|u| < c`` makes it creep at ``u eps / c`` instead of sticking:
the speed error is below ``eps`` and the stop time is early by ``(I/b) ln(1 + b eps / c) <= I eps / c``.
The band makes the wheel equation stiff: explicit RK4 needs ``dt < 2.78 I / (b + c / eps)``
(:attr:`~ReactionWheelArray.band_time_constant`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from smm_dynamics._checks import as_vector, finite_array, finite_result, numbers, real_finite
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.model.bounds import MAX_EFFORT, MAX_INERTIA

__all__ = ["ReactionWheelArray"]

#: Tolerance on the norm of a spin axis.
_UNIT_TOL = 1e-9
#: Plausibility bounds (lower bound for the > 0 parameters, upper bound for all), the model's
#: (:mod:`smm_dynamics.model.bounds`): a 1e-320 kg m^2 rotor or a 1e308 N m limit would turn
#: ``(u + f) / I`` and the friction products into inf with finite inputs.
_BOUNDS = {
    "inertia": (1e-12, MAX_INERTIA),  # [kg m^2]
    "max_torque": (1e-12, MAX_EFFORT),  # [N m]
    "max_speed": (1e-12, MAX_EFFORT),  # [rad/s]
    "viscous": (0.0, MAX_EFFORT),  # [N m s/rad]
    "coulomb": (0.0, MAX_EFFORT),  # [N m]
    "stiction_band": (1e-12, MAX_EFFORT),  # [rad/s]
}


@dataclass(frozen=True, eq=False)
class ReactionWheelArray:
    """``n`` reaction wheels with torque and speed limits and bearing friction.

    Scalars are broadcast to ``(n,)``. Every array is validated once here and stored read-only.

    Attributes:
        axes: Unit spin axes ``a_i`` as columns, base axes, (3, n).
        inertia: Spin-axis inertia ``I_i`` of each rotor [kg m^2], (n,), > 0.
        max_torque: Motor torque limit ``u_max`` [N m], (n,), > 0.
        max_speed: Speed limit ``Omega_max`` relative to the base [rad/s], (n,), > 0.
        viscous: Viscous friction coefficient ``b_i`` [N m s/rad], (n,), >= 0.
        coulomb: Coulomb friction torque ``c_i`` [N m], (n,), >= 0.
        stiction_band: Regularisation half-width ``eps`` of the Coulomb sign [rad/s], > 0.

    Raises:
        ShapeError: ``axes`` is not (3, n) or a parameter is not (n,) or scalar.
        InvalidParameter: non-finite values, non-unit axes, or a parameter out of its range
            (``_BOUNDS``: ``inertia`` in [1e-12, 1e17] kg m^2, limits and friction at most 1e16).

    Every method checks its inputs (ShapeError, InvalidParameter naming the argument) and its
    result: a non-finite result from finite inputs (speeds near the float range) is an
    InvalidParameter on ``result``, never an inf returned.
    """

    axes: np.ndarray
    inertia: np.ndarray
    max_torque: np.ndarray
    max_speed: np.ndarray
    viscous: np.ndarray | float = 0.0
    coulomb: np.ndarray | float = 0.0
    stiction_band: float = 1e-2

    def __post_init__(self) -> None:
        A = real_finite(self.axes, "axes")
        if A.ndim != 2 or A.shape[0] != 3 or A.shape[1] == 0:
            raise ShapeError("axes", "(3, n) with n >= 1", A.shape)
        norms = np.linalg.norm(A, axis=0)
        if np.any(np.abs(norms - 1.0) > _UNIT_TOL):
            bad = int(np.argmax(np.abs(norms - 1.0)))
            raise InvalidParameter("axes", A[:, bad].tolist(), f"column {bad} has norm {norms[bad]:.12g}, not 1")
        n = A.shape[1]
        arrays = {"axes": A}
        for name in ("inertia", "max_torque", "max_speed"):
            arrays[name] = _per_wheel(name, getattr(self, name), n, positive=True)
        for name in ("viscous", "coulomb"):
            arrays[name] = _per_wheel(name, getattr(self, name), n, positive=False)
        eps_a = real_finite(self.stiction_band, "stiction_band")
        lo, hi = _BOUNDS["stiction_band"]
        if eps_a.shape != () or not lo <= float(eps_a) <= hi:
            raise InvalidParameter("stiction_band", self.stiction_band, f"must be one number in [{lo:g}, {hi:g}] rad/s")
        eps = float(eps_a)
        for name, value in arrays.items():
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "stiction_band", eps)

    @property
    def n(self) -> int:
        """Number of wheels."""
        return int(self.axes.shape[1])

    @property
    def band_time_constant(self) -> float:
        """Smallest ``I / (b + c / eps)`` [s]: the fastest (stiff) mode inside the stiction band."""
        return float(np.min(self.inertia / (self.viscous + self.coulomb / self.stiction_band)))

    def spin_inertia(self) -> np.ndarray:
        """``A diag(I) A^T`` [kg m^2], base axes, (3, 3): the rotors' spin-axis inertia on the base."""
        return (self.axes * self.inertia) @ self.axes.T

    def friction_torque(self, speed: npt.ArrayLike) -> np.ndarray:
        """Bearing friction on each rotor ``-b Omega - c sat(Omega / eps)`` [N m], (n,).

        Args:
            speed: Rotor speeds ``Omega`` relative to the base [rad/s], (n,).

        Returns:
            Friction torques about the spin axes [N m], (n,); each opposes its rotor's spin
            relative to the base (zero at zero speed, linear inside the stiction band).
        """
        w = as_vector(speed, self.n, "speed")
        return finite_result(self._friction(w), speed=w)

    def motor_torque(self, command: npt.ArrayLike, speed: npt.ArrayLike) -> np.ndarray:
        """Motor torque delivered for a commanded one [N m], (n,).

        The command is clipped to ``+-max_torque``. At or past the speed limit
        (``|Omega| >= Omega_max``) a torque that would speed the rotor up further is cut to the value
        that balances the friction (net spin-axis torque zero); torques that slow it pass.

        Args:
            command: Commanded motor torques [N m], (n,).
            speed: Rotor speeds relative to the base [rad/s], (n,).

        Returns:
            Motor torques on the rotors about their spin axes [N m], (n,).
        """
        w, u = as_vector(speed, self.n, "speed"), as_vector(command, self.n, "command")
        return finite_result(self._motor(u, w, self._friction(w)), speed=w, command=u)

    def axial_torque(self, command: npt.ArrayLike, speed: npt.ArrayLike) -> np.ndarray:
        """Net spin-axis torque on each rotor ``u + f`` [N m], (n,): motor (limited) plus friction.

        Args:
            command: Commanded motor torques [N m], (n,).
            speed: Rotor speeds relative to the base [rad/s], (n,).
        """
        w, u = as_vector(speed, self.n, "speed"), as_vector(command, self.n, "command")
        f = self._friction(w)
        return finite_result(self._motor(u, w, f) + f, speed=w, command=u)

    def speed_dot(self, command: Any, speed: Any, omega_dot_B: npt.ArrayLike) -> np.ndarray:
        """Wheel equation ``Omega_dot = (u + f) / I - A^T omega_dot_B`` [rad/s^2], (n,).

        Args:
            command: Commanded motor torques [N m], (n,).
            speed: Rotor speeds relative to the base [rad/s], (n,).
            omega_dot_B: Angular acceleration of the base w.r.t. the inertial frame, base axes
                [rad/s^2], (3,).

        Returns:
            Rates of the rotor speeds relative to the base [rad/s^2], (n,).
        """
        wd = as_vector(omega_dot_B, 3, "omega_dot_B")
        return finite_result(self.axial_torque(command, speed) / self.inertia - self.axes.T @ wd, omega_dot_B=wd)

    def momentum(self, speed: npt.ArrayLike, omega_B: npt.ArrayLike) -> np.ndarray:
        """Spin-axis angular momentum of the rotors ``A diag(I) (A^T omega_B + Omega)`` [N m s], (3,).

        The rotors' absolute spin momentum, base axes; it completes the momentum of a base whose
        rigid-body inertia excludes :meth:`spin_inertia` (the convention of :meth:`base_torque`).

        Args:
            speed: Rotor speeds relative to the base [rad/s], (n,).
            omega_B: Angular velocity of the base w.r.t. the inertial frame, base axes [rad/s], (3,).
        """
        w = as_vector(speed, self.n, "speed")
        om = as_vector(omega_B, 3, "omega_B")
        return finite_result(self.axes @ (self.inertia * (self.axes.T @ om + w)), speed=w, omega_B=om)

    def relative_momentum(self, speed: npt.ArrayLike) -> np.ndarray:
        """``A diag(I) Omega`` [N m s], base axes, (3,): the momentum relative to the base.

        It completes the momentum of a base whose rigid-body inertia includes the locked rotors.

        Args:
            speed: Rotor speeds relative to the base [rad/s], (n,).
        """
        w = as_vector(speed, self.n, "speed")
        return finite_result(self.axes @ (self.inertia * w), speed=w)

    def base_torque(self, command: npt.ArrayLike, speed: npt.ArrayLike, omega_B: npt.ArrayLike) -> np.ndarray:
        """Torque of the array on the base body ``-A (u + f) - omega_B x h_w`` [N m], base axes, (3,).

        For a base whose rigid-body inertia excludes :meth:`spin_inertia`: the motor and friction
        reactions plus the gyroscopic torque of the rotors' momentum :meth:`momentum`. It does not
        depend on ``omega_dot_B``, so it can be passed as the base torque of
        :func:`smm_dynamics.forward_dynamics`, and :meth:`speed_dot` then uses the resulting
        ``omega_dot_B``.

        Args:
            command: Commanded motor torques [N m], (n,).
            speed: Rotor speeds relative to the base [rad/s], (n,).
            omega_B: Angular velocity of the base w.r.t. the inertial frame, base axes [rad/s], (3,).
        """
        w = as_vector(speed, self.n, "speed")
        om = as_vector(omega_B, 3, "omega_B")
        f = self._friction(w)
        axial = self._motor(as_vector(command, self.n, "command"), w, f) + f
        h = self.axes @ (self.inertia * (self.axes.T @ om + w))
        return finite_result(-self.axes @ axial - np.cross(om, h), speed=w, omega_B=om)

    def _friction(self, w: np.ndarray) -> np.ndarray:
        return -self.viscous * w - self.coulomb * np.clip(w / self.stiction_band, -1.0, 1.0)

    def _motor(self, u: np.ndarray, w: np.ndarray, friction: np.ndarray) -> np.ndarray:
        u = np.clip(u, -self.max_torque, self.max_torque)
        hold = -friction  # the motor torque with zero net spin-axis torque
        u = np.where(w >= self.max_speed, np.minimum(u, hold), u)
        return np.where(w <= -self.max_speed, np.maximum(u, hold), u)


def _per_wheel(name: str, x: npt.ArrayLike, n: int, *, positive: bool) -> np.ndarray:
    """``x`` (scalar or (n,)) as a finite (n,) array, > 0 (``positive``) or >= 0, at most its bound.

    The shape and finiteness checks are :func:`~smm_dynamics._checks.finite_array`'s; this helper
    stays for what no shared validator does: broadcasting a scalar to every wheel and the per-wheel
    sign and plausibility bounds of ``_BOUNDS`` (messages name the wheel parameter).
    """
    a = numbers(name, x)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ShapeError(name, f"({n},) or a scalar (one per wheel)", a.shape)
    a = finite_array(name, a, (n,))
    if positive and np.any(a <= 0):
        raise InvalidParameter(name, a.tolist(), "must be > 0 for every wheel")
    if not positive and np.any(a < 0):
        raise InvalidParameter(name, a.tolist(), "must be >= 0 for every wheel")
    lo, hi = _BOUNDS[name]
    if np.any(a > hi) or (positive and np.any(a < lo)):
        raise InvalidParameter(name, a.tolist(), f"must lie in [{lo:g}, {hi:g}] (plausibility bound)")
    return a.copy()
