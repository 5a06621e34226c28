"""Interface shared by every gimbal steering law, and the input checks they use.

The contract, one for every law in this package::

    gamma_dot_c = law.command(cluster, gamma, tau_ref, t, state=None)   # (n,) [rad/s]
    out = law.step(cluster, gamma, tau_ref, t, state=None)              # Steering NamedTuple
    law.reset()                                                         # before a new run

- ``command`` returns the commanded gimbal rates only; it equals ``step(...).rates`` exactly.
- ``step`` returns a :class:`Steering`: the rates, the commanded wheel accelerations (VSCMG laws;
  None otherwise) and a read-only mapping of the law's diagnostics for this call (DSEA: secondary
  rates, escape directions, damping; SDA: damping; DSR / static weight: predicted motor torques and
  powers, active set, singularity measures). Laws keep no ``last_*`` output attributes.
- ``state`` is the measured state a law may need beyond the gimbal angles, a frozen
  :class:`SteeringState` (gimbal rates, base rate and acceleration, wheel speeds). Every law accepts
  it; laws that do not use a field ignore it, laws that do use one take the documented default
  (zeros, or the cluster's nominal wheel speeds) when it is None.
- Stateful laws (DSEA's chattering memory) update their memory in ``step``/``command``: call one of
  them once per control sample.

Sign convention (one for all laws): ``tau_ref`` is the gyroscopic moment acting *on the array*,
the rate of change of the cluster momentum relative to the base, base axes [N m] -- ``tau`` of
Valk et al. 2018, Eqs. 13-15 (``tau_ref = M_int,ref - M_d``). A law that tracks exactly returns
``gamma_dot_c`` with ``cluster.jacobian(gamma) @ gamma_dot_c == tau_ref``; the spacecraft then
feels ``-tau_ref`` (plus ``-omega x h``, see :meth:`Cluster.wrench_on_base`).

Laws work in the normalised output space of Valk et al. 2018: ``F = B^T J / mu`` with ``mu`` the mean
rotor momentum (:attr:`Cluster.h_nominal`) and ``B`` the output basis (identity for ``m = 3``, the
plane normal to the common gimbal axis for parallel arrays), so that the dimensionless thresholds
of the papers (singular values of ``F``) apply unchanged. For identical rotors ``F`` is exactly the
matrix of unit torque axes.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from smm_dynamics._checks import finite_array, numbers
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = [
    "Steering",
    "SteeringLaw",
    "SteeringState",
    "SteppedLaw",
    "diagnostics",
    "normalized_problem",
    "solve_small",
    "state_vector",
    "validate_command_inputs",
]

_NO_DIAGNOSTICS: Mapping[str, Any] = MappingProxyType({})


@dataclass(frozen=True, eq=False)
class SteeringState:
    """Measured state a steering law may use beyond the gimbal angles (every field optional).

    Args:
        gamma_dot: Measured gimbal rates [rad/s], shape ``(n,)``.
        omega: Base angular velocity w.r.t. inertial, base axes [rad/s], shape ``(3,)``.
        omega_dot: Base angular acceleration, base axes [rad/s^2], shape ``(3,)``.
        wheel_speed: Rotor (wheel) speeds [rad/s], shape ``(n,)`` (VSCMG laws).

    Raises:
        ShapeError: ``omega`` or ``omega_dot`` not ``(3,)``, or a rate vector not 1-D.
        InvalidParameter: a non-numeric or non-finite entry.

    The ``(n,)`` fields are checked against the cluster by the law that reads them
    (:func:`state_vector`).
    """

    gamma_dot: np.ndarray | None = None
    omega: np.ndarray | None = None
    omega_dot: np.ndarray | None = None
    wheel_speed: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("gamma_dot", "omega", "omega_dot", "wheel_speed"):
            v = getattr(self, name)
            if v is None:
                continue
            if name.startswith("omega"):
                object.__setattr__(self, name, finite_array(name, v, (3,)))
                continue
            a = numbers(name, v)
            if a.ndim != 1:
                raise ShapeError(name, "(n,)", a.shape)
            object.__setattr__(self, name, finite_array(name, a, a.shape))


def state_vector(state: SteeringState | None, name: str, size: int) -> np.ndarray | None:
    """Field ``name`` of ``state`` checked to have shape ``(size,)``; None when absent.

    Raises:
        InvalidParameter: ``state`` is neither None nor a :class:`SteeringState`.
        ShapeError: the field has another shape.
    """
    if state is None:
        return None
    if not isinstance(state, SteeringState):
        raise InvalidParameter("state", type(state).__name__, "must be a SteeringState or None")
    v = getattr(state, name)
    if v is not None and v.shape != (size,):
        raise ShapeError(f"state.{name}", f"({size},)", v.shape)
    return v


class Steering(NamedTuple):
    """Everything one call of a steering law produces (:meth:`SteeringLaw.step`).

    Attributes:
        rates: Commanded gimbal rates ``gamma_dot_c`` [rad/s], shape ``(n,)``.
        wheel_acceleration: Commanded wheel accelerations [rad/s^2], shape ``(n,)`` (VSCMG laws),
            None for laws that leave the rotor speeds alone.
        diagnostics: Read-only law-specific values of this call (keys documented by each law).
    """

    rates: np.ndarray
    wheel_acceleration: np.ndarray | None = None
    diagnostics: Mapping[str, Any] = _NO_DIAGNOSTICS


def diagnostics(**values: Any) -> Mapping[str, Any]:
    """A read-only diagnostics mapping for :class:`Steering`."""
    return MappingProxyType(values)


def validate_command_inputs(
    cluster: Cluster, gamma: npt.ArrayLike, tau_ref: npt.ArrayLike, t: float, state: SteeringState | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """Check the arguments of :meth:`SteeringLaw.command`.

    Args:
        cluster: A :class:`~smm_dynamics.cmg.cluster.Cluster`.
        gamma: Gimbal angles [rad], shape ``(n,)``.
        tau_ref: Moment reference on the array [N m], base axes, shape ``(3,)``.
        t: Time [s], finite scalar.
        state: None or a :class:`SteeringState` (its fields are checked by the law reading them).

    Returns:
        ``(gamma, tau_ref, t)`` as float arrays / float.

    Raises:
        InvalidParameter: ``cluster`` is not a Cluster, ``state`` not a SteeringState, or a
            non-finite value.
        ShapeError: wrong shapes.
    """
    if state is not None and not isinstance(state, SteeringState):
        raise InvalidParameter("state", type(state).__name__, "must be a SteeringState or None")
    if not isinstance(cluster, Cluster):
        raise InvalidParameter("cluster", type(cluster).__name__, "must be a smm_dynamics.cmg.Cluster")
    g = np.asarray(gamma, dtype=float)
    if g.shape != (cluster.n,):
        raise ShapeError("gamma", f"({cluster.n},)", g.shape)
    tau = np.asarray(tau_ref, dtype=float)
    if tau.shape != (3,):
        raise ShapeError("tau_ref", "(3,)", tau.shape)
    try:
        tf = float(t)
    except (TypeError, ValueError) as exc:
        raise InvalidParameter("t", t, "must be a real number of seconds") from exc
    # A sum is finite only if every entry is: a cheap first test for this hot path; the exact test
    # runs only when the sum is not finite (an entry is, or huge finite entries overflowed).
    if not math.isfinite(tf):
        raise InvalidParameter("t", t, "must be finite")
    if not math.isfinite(g.sum()) and not np.all(np.isfinite(g)):
        raise InvalidParameter("gamma", g, "must be finite")
    if not math.isfinite(tau.sum()) and not np.all(np.isfinite(tau)):
        raise InvalidParameter("tau_ref", tau, "must be finite")
    return g, tau, tf


def normalized_problem(
    cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """Normalised Jacobian and reference in the output space (no input checks).

    Args:
        cluster: The cluster.
        gamma: Gimbal angles [rad], shape ``(n,)``, already validated.
        tau_ref: Reference on the array [N m], base axes, shape ``(3,)``.

    Returns:
        ``(F, tau, mu)``: ``F = B^T J / mu`` shape ``(m, n)``, ``tau = B^T tau_ref`` shape
        ``(m,)`` [N m], and ``mu`` [N m s]. Then ``gamma_dot = x`` tracks ``tau`` iff
        ``mu F x = tau``.
    """
    mu = cluster.h_nominal
    c = np.cos(gamma)
    s = np.sin(gamma)
    F = cluster.torque_axes0 * c
    F -= cluster.spin_axes0 * s
    if not cluster.uniform_h:
        F *= cluster.h / mu
    if cluster.m == 3:
        return F, tau_ref, mu
    B = cluster.output_basis
    return B.T @ F, B.T @ tau_ref, mu


def solve_small(M: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """Solve ``M x = b`` for a 2x2 or 3x3 matrix by Cramer's rule (no LAPACK call overhead).

    Args:
        M: Matrix, shape ``(m, m)`` with ``m`` in ``{2, 3}`` (other sizes use LAPACK).
        b: Right-hand side, shape ``(m,)``.

    Returns:
        ``(x, det)``: the solution (NaN/inf when ``det == 0``) and ``det(M)``.
    """
    m = M.shape[0]
    if m == 3:
        a, b_, c, d, e, f, g, h, i = M.ravel().tolist()
        r0, r1, r2 = b.tolist()
        A0 = e * i - f * h
        A1 = f * g - d * i
        A2 = d * h - e * g
        det = a * A0 + b_ * A1 + c * A2
        if det == 0.0:
            return np.full(3, np.nan), 0.0
        inv = 1.0 / det
        x0 = (A0 * r0 + (c * h - b_ * i) * r1 + (b_ * f - c * e) * r2) * inv
        x1 = (A1 * r0 + (a * i - c * g) * r1 + (c * d - a * f) * r2) * inv
        x2 = (A2 * r0 + (b_ * g - a * h) * r1 + (a * e - b_ * d) * r2) * inv
        return np.array([x0, x1, x2]), det
    if m == 2:
        a, b_, c, d = M.ravel().tolist()
        r0, r1 = b.tolist()
        det = a * d - b_ * c
        if det == 0.0:
            return np.full(2, np.nan), 0.0
        inv = 1.0 / det
        return np.array([(d * r0 - b_ * r1) * inv, (a * r1 - c * r0) * inv]), det
    det = float(np.linalg.det(M))
    if det == 0.0:
        return np.full(m, np.nan), 0.0
    return np.linalg.solve(M, b), det


class SteeringLaw(abc.ABC):
    """A gimbal steering law: ``command(cluster, gamma, tau_ref, t, state=None) -> gamma_dot_c``.

    Subclasses implement :meth:`command`; laws with extra outputs derive from :class:`SteppedLaw`
    and implement :meth:`step` instead. Stateful laws (DSEA) override :meth:`reset`.
    """

    #: Short identifier used in benchmarks and scenario metrics.
    name: str = "steering"

    @abc.abstractmethod
    def command(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> np.ndarray:
        """Commanded gimbal rates.

        Args:
            cluster: The CMG cluster.
            gamma: Current gimbal angles [rad], shape ``(n,)``.
            tau_ref: Gyroscopic moment reference on the array [N m], base axes, shape ``(3,)``
                (see the module docstring for the sign convention).
            t: Time [s] (used by time-varying laws such as o-DSR, and by stateful ones).
            state: Measured state beyond ``gamma`` (ignored by laws that do not need it).

        Returns:
            Commanded gimbal rates ``gamma_dot_c`` [rad/s], shape ``(n,)``.
        """

    def step(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> Steering:
        """Rates and the law's extra outputs of one call; arguments as :meth:`command`.

        Returns:
            :class:`Steering` (the default: the rates of :meth:`command`, no extras).
        """
        return Steering(self.command(cluster, gamma, tau_ref, t, state))

    def reset(self) -> None:  # noqa: B027 - deliberately a no-op for stateless laws
        """Forget any internal state (no-op for stateless laws)."""

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in vars(self).items() if not k.startswith("_"))
        return f"{type(self).__name__}({params})"


class SteppedLaw(SteeringLaw):
    """A law whose one call has extra outputs: it implements :meth:`step`; ``command`` is ``step(...).rates``.

    DSEA, SDA, the weighted VSCMG law and the allocation laws (DSR, static weight) are of this kind.
    """

    @abc.abstractmethod
    def step(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> Steering:
        """Rates and the law's extra outputs of one call; arguments as :meth:`SteeringLaw.command`."""

    def command(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> np.ndarray:
        """Commanded gimbal rates [rad/s], shape ``(n,)``: ``step(...).rates``."""
        return self.step(cluster, gamma, tau_ref, t, state).rates
