"""Shared machinery of the Berry et al. 2016 torque control allocations (DSR and static weight).

Both laws choose the reference gimbal rates ``gamma_dot_ref`` of ``N`` CMGs that minimise a
weighted sum of squared moment-tracking error, gimbal motor torques and (linearised) gimbal motor
powers (Berry et al. 2016, Eqs. 10-17), with

- the gimbal servo ``gamma_ddot = k_gd (gamma_dot_ref - gamma_dot)`` (Eq. 9) built into the
  prediction of the moment ``M = A gamma_dot_ref + B k_gd (gamma_dot_ref - gamma_dot) + d``
  (Eq. 10),
- hard bounds ``|u_i| <= u_max`` and ``|p_i| <= p_max`` enforced by enumerating the 3^N active sets
  of the KKT conditions (Eq. 19).

Readings taken where the PDF text is ambiguous (documented in ``docs/scenarios.md``):

- Eq. (14) prints ``J_Tg (k gamma_dot_i - dot(g)_g,i^T omega_dot)``; from Eq. (3) it is
  ``J_Tg (k gamma_dot_i - g_i^T omega_dot)``: the gimbal axis (fixed in the body) times the body
  acceleration.
- The motor constraints are per gimbal: ``u_i = E_u,ii x_i - f_u,i`` and the linearised power
  ``p_i = E_p,ii x_i - f_p,i`` each depend on ``x_i = gamma_dot_ref,i`` only, so the feasible set is a
  box and, per gimbal, at most one bound is active: 3^N active sets (free, lower, upper), as the
  paper counts. Each is solved with Eq. (19); the feasible candidate of least cost is the optimum of
  the convex problem.
- ``tau_ref`` (the steering interface's reference) is the parasitic-compensated reference
  ``M_ref - d`` of Berry et al. 2016, Sec. III-A, so ``f_M = tau_ref + B k_gd gamma_dot`` (Eq. 13).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from smm_dynamics._checks import positive_fields
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.steering.base import (
    Steering,
    SteeringState,
    SteppedLaw,
    diagnostics,
    state_vector,
    validate_command_inputs,
)
from smm_dynamics.exceptions import InvalidParameter

__all__ = ["AllocationLaw", "AllocationParameters", "GimbalInertia"]


@dataclass(frozen=True)
class GimbalInertia:
    """Inertias of one gimbal assembly (identical for all gimbals), Berry et al. 2016, Eq. 2.

    Attributes:
        J_Ws: Flywheel inertia about the spin axis [kg m^2], > 0.
        J_Ts: Assembly (gimbal + flywheel) inertia about the spin axis [kg m^2], > 0.
        J_Tt: Assembly inertia about the transverse (torque) axis [kg m^2], > 0.
        J_Tg: Assembly inertia about the gimbal axis [kg m^2], > 0.

    Raises:
        InvalidParameter: An inertia that is not a finite number > 0.
    """

    J_Ws: float
    J_Ts: float
    J_Tt: float
    J_Tg: float

    def __post_init__(self) -> None:
        positive_fields(self, J_Ws=False, J_Ts=False, J_Tt=False, J_Tg=False)


def _vec(x: np.ndarray | None, n: int) -> np.ndarray:
    """``x`` (already checked), or zeros of shape ``(n,)`` when None."""
    return np.zeros(n) if x is None else x


@dataclass(frozen=True)
class AllocationParameters:
    """Servo gain, cost weights and motor bounds shared by DSR and static weight (Berry et al. 2016, Table I).

    Attributes:
        k_gimbal: Gimbal-rate servo gain ``k_gd`` of Eq. 9 [1/s], > 0.
        w_M: Moment-error weight [1/(N m)] (Table I units), >= 0.
        w_u: Motor-torque weight [1/(N m)], >= 0.
        w_p: Motor-power weight [1/W], >= 0.
        u_max: Gimbal motor torque bound [N m], > 0.
        p_max: Gimbal motor power bound [W], > 0.

    Raises:
        InvalidParameter: A field outside its range (checked once, at construction).
    """

    k_gimbal: float = 500.0
    w_M: float = 100.0
    w_u: float = 10.0
    w_p: float = 1.0
    u_max: float = 10.0
    p_max: float = 80.0

    def __post_init__(self) -> None:
        positive_fields(self, k_gimbal=False, w_M=True, w_u=True, w_p=True, u_max=False, p_max=False)


class AllocationLaw(SteppedLaw):
    """Shared cost terms of Berry et al. 2016, Eqs. 10-17 and the constrained solution of Eq. 19.

    Args:
        inertia: Gimbal-assembly inertias (Berry et al. 2016, Table I).
        params: The law's parameters (an instance of :attr:`params_type`, checked at its
            construction; None: its defaults), kept as ``self.params``.
    """

    #: The parameter dataclass of the law (a subclass sets its own).
    params_type: type[AllocationParameters] = AllocationParameters

    def __init__(self, inertia: GimbalInertia, params: AllocationParameters | None = None) -> None:
        if not isinstance(inertia, GimbalInertia):
            raise InvalidParameter("inertia", type(inertia).__name__, "must be a GimbalInertia")
        params = self.params_type() if params is None else params
        if not isinstance(params, self.params_type):
            raise InvalidParameter("params", type(params).__name__, f"must be a {self.params_type.__name__} or None")
        self.inertia = inertia
        self.params = params

    def _prepare(
        self, cluster: Cluster, gamma: npt.ArrayLike, tau_ref: npt.ArrayLike, t: Any, state: SteeringState | None
    ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, dict[str, np.ndarray]]:
        """Checked inputs of ``step`` and the cost terms: ``(gamma, tau_ref, t, gamma_dot, terms)``.

        ``state.gamma_dot``, ``state.omega``, ``state.omega_dot`` default to zeros when absent.
        """
        g, tau, tf = validate_command_inputs(cluster, gamma, tau_ref, t, state)
        n = cluster.n
        gd = _vec(state_vector(state, "gamma_dot", n), n)
        w = _vec(state_vector(state, "omega", 3), 3)
        tm = self._terms(cluster, g, tau, gd, w, _vec(state_vector(state, "omega_dot", 3), 3))
        return g, tau, tf, gd, tm

    @staticmethod
    def _result(
        tm: dict[str, np.ndarray], x: np.ndarray, active: tuple[int, ...], x_star: np.ndarray, **extra: Any
    ) -> Steering:
        """The :class:`Steering` of a call: rates ``x`` and the diagnostics of :meth:`step`."""
        return Steering(
            x,
            None,
            diagnostics(
                u=tm["E_u"] * x - tm["f_u"],
                p=tm["E_p"] * x - tm["f_p"],
                active=active,
                **extra,
                unconstrained=x_star,
            ),
        )

    # ----------------------------------------------------------------- model terms

    def _terms(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        gamma_dot: np.ndarray,
        omega: np.ndarray,
        omega_dot: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """``E_M, f_M, E_u, f_u, E_p, f_p`` of Eqs. 13-17 (3-row moment part, body axes)."""
        I = self.inertia
        k = self.params.k_gimbal
        S = cluster.spin_axes(gamma)  # g_s (spin)
        T = cluster.torque_axes(gamma)  # g_t (transverse / torque)
        G = cluster.gimbal_axes  # g_g
        Om = cluster.h / I.J_Ws  # rotor rates [rad/s]
        w_s = omega @ S
        w_t = omega @ T
        # Eq. (2): columns of A, B and the parasitic moment d.
        A = S * ((I.J_Ts - I.J_Tt + I.J_Tg) * w_t) + T * ((I.J_Ts - I.J_Tt - I.J_Tg) * w_s + I.J_Ws * Om)
        B = I.J_Tg * G
        E_M = A + k * B
        f_M = tau_ref + k * (B @ gamma_dot)
        E_u = np.full(cluster.n, I.J_Tg * k)  # diagonal of E_u
        f_u = I.J_Tg * (k * gamma_dot - omega_dot @ G) + ((I.J_Ts - I.J_Tt) * w_s + I.J_Ws * Om) * w_t
        E_p = 2.0 * E_u * gamma_dot - f_u  # diagonal of E_p, Eq. (17)
        f_p = E_u * gamma_dot**2
        return {"E_M": E_M, "f_M": f_M, "E_u": E_u, "f_u": f_u, "E_p": E_p, "f_p": f_p, "A": A}

    def _normal_equations(self, tm: dict[str, np.ndarray], W_M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``E^T W E`` and ``E^T W f`` of Eq. 18 for the stacked system of Eq. 12."""
        E_M, f_M = tm["E_M"], tm["f_M"]
        w_u, w_p = self.params.w_u, self.params.w_p
        Q = E_M.T @ W_M @ E_M + np.diag(w_u * tm["E_u"] ** 2 + w_p * tm["E_p"] ** 2)
        r = E_M.T @ W_M @ f_M + w_u * tm["E_u"] * tm["f_u"] + w_p * tm["E_p"] * tm["f_p"]
        return Q, r

    def _bounds(self, tm: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
        """Per-gimbal interval of ``gamma_dot_ref`` allowed by the torque and power bounds.

        Returns:
            ``(lo, hi, relaxed)``: the bounds, and the gimbals whose power bound cannot be met
            within the torque bound (for them the torque bound is kept and the rate is pinned to
            the point nearest the power interval; reported in the diagnostics of ``step``).
        """
        E_u, f_u, E_p, f_p = tm["E_u"], tm["f_u"], tm["E_p"], tm["f_p"]
        u_max, p_max = self.params.u_max, self.params.p_max
        lo = (f_u - u_max) / E_u
        hi = (f_u + u_max) / E_u
        with np.errstate(divide="ignore", invalid="ignore"):
            a = (f_p - p_max) / E_p
            b = (f_p + p_max) / E_p
        plo = np.where(E_p > 0, a, np.where(E_p < 0, b, -np.inf))
        phi = np.where(E_p > 0, b, np.where(E_p < 0, a, np.inf))
        # |f_p| > p_max with E_p == 0 cannot be met; the bound is then ignored (never happens for
        # f_p = E_u gamma_dot^2 >= 0 unless the gimbal already spins fast at zero predicted torque).
        lo2 = np.maximum(lo, plo)
        hi2 = np.minimum(hi, phi)
        empty = lo2 > hi2
        # Infeasible intersection (power bound unreachable within the torque bound): keep the torque
        # bound, which the motor physically enforces, and take the point nearest the power interval.
        lo2 = np.where(empty, np.clip(np.where(phi < lo, lo, hi), lo, hi), lo2)
        hi2 = np.where(empty, lo2, hi2)
        return lo2, hi2, tuple(int(i) for i in np.flatnonzero(empty))

    @staticmethod
    def _constrained(
        x_star: np.ndarray, metric_inv: np.ndarray, metric: np.ndarray, lo: np.ndarray, hi: np.ndarray
    ) -> tuple[np.ndarray, tuple[int, ...]]:
        """Minimise ``(x - x*)^T M (x - x*)`` over the box ``[lo, hi]`` by Eq. (19) over 3^N sets.

        Args:
            x_star: Unconstrained optimum, shape ``(N,)``.
            metric_inv: ``M^-1`` (the ``(E^T W E)^-1`` or ``Lambda`` of Eq. 19), ``(N, N)``.
            metric: ``M``, ``(N, N)`` (only used to rank candidates).
            lo: Lower box bounds, ``(N,)``.
            hi: Upper box bounds, ``(N,)``.

        Returns:
            ``(x, active)``: the solution and the active set (0 free, -1 lower, +1 upper).
        """
        n = x_star.shape[0]
        tol = 1e-9 * (1.0 + np.abs(lo) + np.abs(hi))
        if np.all(x_star >= lo - tol) and np.all(x_star <= hi + tol):
            return x_star, (0,) * n
        best: tuple[float, np.ndarray, tuple[int, ...]] | None = None
        for active in itertools.product((0, -1, 1), repeat=n):
            idx = [i for i in range(n) if active[i] != 0]
            if not idx:
                continue
            h = np.array([lo[i] if active[i] < 0 else hi[i] for i in idx])
            Gm = np.zeros((len(idx), n))
            Gm[np.arange(len(idx)), idx] = 1.0
            S = Gm @ metric_inv @ Gm.T
            try:
                x = x_star - metric_inv @ Gm.T @ np.linalg.solve(S, Gm @ x_star - h)
            except np.linalg.LinAlgError:
                continue
            if np.any(x < lo - tol) or np.any(x > hi + tol):
                continue
            d = x - x_star
            cost = float(d @ metric @ d)
            if best is None or cost < best[0]:
                best = (cost, x, active)
        if best is None:  # numerically no candidate: clip (the box is never empty)
            return np.clip(x_star, lo, hi), tuple(int(np.sign(v)) for v in np.clip(x_star, lo, hi) - x_star)
        return best[1], best[2]
