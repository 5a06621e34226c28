"""Interface shared by every gimbal steering law, and the input checks they use.

A steering law maps the current gimbal angles and a moment reference to commanded gimbal rates::

    gamma_dot_c = law.command(cluster, gamma, tau_ref, t)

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
from typing import Any

import numpy as np

from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = [
    "SteeringLaw",
    "check_positive",
    "normalized_problem",
    "solve_small",
    "validate_command_inputs",
]


def validate_command_inputs(cluster: Any, gamma: Any, tau_ref: Any, t: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """Check the arguments of :meth:`SteeringLaw.command`.

    Args:
        cluster: A :class:`~smm_dynamics.cmg.cluster.Cluster`.
        gamma: Gimbal angles [rad], shape ``(n,)``.
        tau_ref: Moment reference on the array [N m], base axes, shape ``(3,)``.
        t: Time [s], finite scalar.

    Returns:
        ``(gamma, tau_ref, t)`` as float arrays / float.

    Raises:
        InvalidParameter: ``cluster`` is not a Cluster, or a non-finite value.
        ShapeError: wrong shapes.
    """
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


def check_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float after checking it is finite and > 0 (or >= 0).

    Raises:
        InvalidParameter: otherwise.
    """
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidParameter(name, value, "must be a real number") from exc
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise InvalidParameter(name, value, "must be finite and " + (">= 0" if allow_zero else "> 0"))
    return v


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
    """A gimbal steering law: ``command(cluster, gamma, tau_ref, t) -> gamma_dot_c``.

    Subclasses implement :meth:`command`; stateful laws (DSEA) override :meth:`reset`.
    """

    #: Short identifier used in benchmarks and scenario metrics.
    name: str = "steering"

    @abc.abstractmethod
    def command(self, cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray, t: float) -> np.ndarray:
        """Commanded gimbal rates.

        Args:
            cluster: The CMG cluster.
            gamma: Current gimbal angles [rad], shape ``(n,)``.
            tau_ref: Gyroscopic moment reference on the array [N m], base axes, shape ``(3,)``
                (see the module docstring for the sign convention).
            t: Time [s] (used by time-varying laws such as o-DSR, and by stateful ones).

        Returns:
            Commanded gimbal rates ``gamma_dot_c`` [rad/s], shape ``(n,)``.
        """

    def reset(self) -> None:  # noqa: B027 - deliberately a no-op for stateless laws
        """Forget any internal state (no-op for stateless laws)."""

    def __repr__(self) -> str:
        params = ", ".join(
            f"{k}={v!r}" for k, v in vars(self).items() if not (k.startswith("_") or k.startswith("last_"))
        )
        return f"{type(self).__name__}({params})"
