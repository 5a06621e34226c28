"""Directional singularity-robust (DSR) torque control allocation, seed 001 Eqs. 9-27.

For arrays of ``N`` CMGs (typically with parallel gimbal axes, seed 001). The law chooses the
reference gimbal rates ``gamma_dot_ref`` that minimise a weighted sum of squared moment-tracking
error, gimbal motor torques and (linearised) gimbal motor powers (Eq. 11), with

- the gimbal servo ``gamma_ddot = k_gd (gamma_dot_ref - gamma_dot)`` (Eq. 9) built into the
  prediction of the moment ``M = A gamma_dot_ref + B k_gd (gamma_dot_ref - gamma_dot) + d``
  (Eq. 10),
- a gimbal-rate damping penalty that grows near the reference-aligned saturation singularity
  (Eq. 21, through its analytic inverse ``w_sat# = delta_sat^k_sat2 / k_sat1``, Eqs. 26-27),
- a deterministic escape from unsaturated aligned singularities (Eqs. 22-24),
- hard bounds ``|u_i| <= u_max`` and ``|p_i| <= p_max`` enforced by enumerating the 3^N active sets
  of the KKT conditions (Eq. 19).

The static-weight (SW) comparison law of seed 001 Sec. V-A (Eq. 18, with the moment-error
weight modulated as in Wie's method, Eq. 20) is :class:`StaticWeight`.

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
  ``M_ref - d`` of seed 001 Sec. III-A, so ``f_M = tau_ref + B k_gd gamma_dot`` (Eq. 13).
- Table I gives ``omega_eps = 100 Hz`` for Wie's modulation; we use ``2 pi 100 rad/s``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.measures import delta_sat, delta_uns
from smm_dynamics.cmg.steering.base import SteeringLaw, check_positive, validate_command_inputs
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = ["DSR", "GimbalInertia", "StaticWeight"]


class GimbalInertia:
    """Inertias of one gimbal assembly (identical for all gimbals), seed 001 Eq. 2.

    Args:
        J_Ws: Flywheel inertia about the spin axis [kg m^2].
        J_Ts: Assembly (gimbal + flywheel) inertia about the spin axis [kg m^2].
        J_Tt: Assembly inertia about the transverse (torque) axis [kg m^2].
        J_Tg: Assembly inertia about the gimbal axis [kg m^2].
    """

    __slots__ = ("J_Tg", "J_Ts", "J_Tt", "J_Ws")

    def __init__(self, J_Ws: float, J_Ts: float, J_Tt: float, J_Tg: float) -> None:
        self.J_Ws = check_positive("J_Ws", J_Ws)
        self.J_Ts = check_positive("J_Ts", J_Ts)
        self.J_Tt = check_positive("J_Tt", J_Tt)
        self.J_Tg = check_positive("J_Tg", J_Tg)

    def __repr__(self) -> str:
        return f"GimbalInertia(J_Ws={self.J_Ws}, J_Ts={self.J_Ts}, J_Tt={self.J_Tt}, J_Tg={self.J_Tg})"


def _vec(name: str, x: Any, n: int) -> np.ndarray:
    a = np.zeros(n) if x is None else np.asarray(x, dtype=float)
    if a.shape != (n,):
        raise ShapeError(name, f"({n},)", a.shape)
    if not np.all(np.isfinite(a)):
        raise InvalidParameter(name, a.tolist(), "must be finite")
    return a


class _AllocationBase(SteeringLaw):
    """Shared cost terms of seed 001 Eqs. 10-17 and the constrained solution of Eq. 19."""

    def __init__(
        self,
        inertia: GimbalInertia,
        *,
        k_gimbal: float,
        w_M: float,
        w_u: float,
        w_p: float,
        u_max: float,
        p_max: float,
    ) -> None:
        if not isinstance(inertia, GimbalInertia):
            raise InvalidParameter("inertia", type(inertia).__name__, "must be a GimbalInertia")
        self.inertia = inertia
        self.k_gimbal = check_positive("k_gimbal", k_gimbal)
        self.w_M = check_positive("w_M", w_M, allow_zero=True)
        self.w_u = check_positive("w_u", w_u, allow_zero=True)
        self.w_p = check_positive("w_p", w_p, allow_zero=True)
        self.u_max = check_positive("u_max", u_max)
        self.p_max = check_positive("p_max", p_max)
        #: Diagnostics of the last call: predicted torques ``u`` and powers ``p`` (linearised,
        #: Eq. 16), the active set, and the singularity measures used.
        self.last: dict[str, Any] = {}

    def reset(self) -> None:
        """Forget the diagnostics of the last call."""
        self.last = {}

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
        k = self.k_gimbal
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
        Q = E_M.T @ W_M @ E_M + np.diag(self.w_u * tm["E_u"] ** 2 + self.w_p * tm["E_p"] ** 2)
        r = E_M.T @ W_M @ f_M + self.w_u * tm["E_u"] * tm["f_u"] + self.w_p * tm["E_p"] * tm["f_p"]
        return Q, r

    def _bounds(self, tm: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Per-gimbal interval of ``gamma_dot_ref`` allowed by the torque and power bounds."""
        E_u, f_u, E_p, f_p = tm["E_u"], tm["f_u"], tm["E_p"], tm["f_p"]
        lo = (f_u - self.u_max) / E_u
        hi = (f_u + self.u_max) / E_u
        with np.errstate(divide="ignore", invalid="ignore"):
            a = (f_p - self.p_max) / E_p
            b = (f_p + self.p_max) / E_p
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
        return lo2, hi2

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


class DSR(_AllocationBase):
    """Directional singularity-robust control allocation (seed 001 Eqs. 9-27).

    Args:
        inertia: Gimbal-assembly inertias (seed 001 Table I).
        k_gimbal: Gimbal-rate servo gain ``k_gd`` of Eq. 9 [1/s].
        w_M: Moment-error weight [1/(N m)] (Table I units).
        w_u: Motor-torque weight [1/(N m)].
        w_p: Motor-power weight [1/W].
        u_max: Gimbal motor torque bound [N m].
        p_max: Gimbal motor power bound [W].
        k_sat1: Saturation damping gain ``k_sat,1`` [s/rad] of Eq. 21.
        k_sat2: Saturation damping exponent ``k_sat,2`` of Eq. 21.
        alpha: Escape directions ``alpha_i`` in ``{-1, 0, 1}`` of Eq. 22, shape ``(N,)``.
        k_uns_tau: Escape-rate gain ``k_uns,tau`` of Eq. 23 [rad/(N m s)] (Table I prints s/rad).
        k_uns_delta: Sensitivity ``k_uns,delta`` of the escape weight to ``delta_uns`` (Eq. 24).
        k_uns_gamma: Sensitivity ``k_uns,gamma`` to the gimbal rates [(s/rad)^2] (Eq. 24).
        k_o: Regularisation ``k_O`` of the orthogonality index (Eq. 6) [N^2 m^2].

    ``command`` also takes the measured gimbal rates, body rate and body acceleration (keyword
    arguments; zero if omitted) because the predicted moment and motor torques depend on them.
    """

    name = "dsr"

    def __init__(
        self,
        inertia: GimbalInertia,
        *,
        k_gimbal: float = 500.0,
        w_M: float = 100.0,
        w_u: float = 10.0,
        w_p: float = 1.0,
        u_max: float = 10.0,
        p_max: float = 80.0,
        k_sat1: float = 1.0,
        k_sat2: float = 2.0,
        alpha: Sequence[float] = (-1.0, 1.0),
        k_uns_tau: float = 5.0,
        k_uns_delta: float = 1e4,
        k_uns_gamma: float = 0.0,
        k_o: float = 0.0,
    ) -> None:
        super().__init__(inertia, k_gimbal=k_gimbal, w_M=w_M, w_u=w_u, w_p=w_p, u_max=u_max, p_max=p_max)
        self.k_sat1 = check_positive("k_sat1", k_sat1)
        self.k_sat2 = check_positive("k_sat2", k_sat2)
        a = np.asarray(alpha, dtype=float)
        if a.ndim != 1 or not np.all(np.isin(a, (-1.0, 0.0, 1.0))):
            raise InvalidParameter("alpha", list(np.ravel(a)), "must be a sequence of -1, 0 or 1")
        self.alpha = a
        self.k_uns_tau = check_positive("k_uns_tau", k_uns_tau, allow_zero=True)
        self.k_uns_delta = check_positive("k_uns_delta", k_uns_delta, allow_zero=True)
        self.k_uns_gamma = check_positive("k_uns_gamma", k_uns_gamma, allow_zero=True)
        self.k_o = check_positive("k_o", k_o, allow_zero=True)

    def command(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        *,
        gamma_dot: np.ndarray | None = None,
        omega: np.ndarray | None = None,
        omega_dot: np.ndarray | None = None,
    ) -> np.ndarray:
        """Reference gimbal rates ``gamma_dot_ref`` [rad/s], shape ``(N,)`` (Eq. 26 with Eq. 19).

        Args:
            cluster: The cluster (rotor momenta ``h_i = J_Ws Omega_i``).
            gamma: Gimbal angles [rad], shape ``(N,)``.
            tau_ref: Parasitic-compensated moment reference ``M_ref - d`` on the array [N m], body
                axes, shape ``(3,)``.
            t: Time [s] (unused: the law is static).
            gamma_dot: Measured gimbal rates [rad/s], shape ``(N,)``.
            omega: Body angular velocity w.r.t. inertial, body axes [rad/s], shape ``(3,)``.
            omega_dot: Body angular acceleration, body axes [rad/s^2], shape ``(3,)``.
        """
        g, tau, _ = validate_command_inputs(cluster, gamma, tau_ref, t)
        n = cluster.n
        if self.alpha.shape != (n,):
            raise ShapeError("alpha", f"({n},)", self.alpha.shape)
        gd = _vec("gamma_dot", gamma_dot, n)
        w = _vec("omega", omega, 3)
        wd = _vec("omega_dot", omega_dot, 3)
        tm = self._terms(cluster, g, tau, gd, w, wd)
        Q, r = self._normal_equations(tm, self.w_M * np.eye(3))
        d_sat = float(delta_sat(cluster, g, tau, k_o=self.k_o))
        d_uns = float(delta_uns(cluster, g, tau, k_o=self.k_o))
        # Eq. (23)-(24): escape rates and their weight.
        gd_uns = self.alpha * self.k_uns_tau * float(np.linalg.norm(tau))
        w_uns = math.exp(-(self.k_uns_delta * d_uns + self.k_uns_gamma * float(gd @ gd)))
        # Eq. (27): Lambda = w# (w# (E^T W E + W_uns) + I)^-1 with w# = delta_sat^k2 / k1.
        w_sharp = d_sat**self.k_sat2 / self.k_sat1
        M0 = Q + w_uns * np.eye(n)
        Lam_s = np.linalg.inv(w_sharp * M0 + np.eye(n))  # Lambda / w#
        x_star = w_sharp * (Lam_s @ (r + w_uns * gd_uns))  # Eq. (26)
        lo, hi = self._bounds(tm)
        # Eq. (19) with Lambda in place of (E^T W E)^-1; the scale of Lambda cancels.
        x, active = self._constrained(x_star, Lam_s, w_sharp * M0 + np.eye(n), lo, hi)
        self.last = {
            "u": tm["E_u"] * x - tm["f_u"],
            "p": tm["E_p"] * x - tm["f_p"],
            "active": active,
            "delta_sat": d_sat,
            "delta_uns": d_uns,
            "w_uns": w_uns,
            "w_sat_inv": w_sharp,
            "unconstrained": x_star,
        }
        return x


class StaticWeight(_AllocationBase):
    """Static-weight allocation with Wie's moment-weight modulation (seed 001 Eqs. 12, 18, 20).

    The comparison law of seed 001 Sec. V-A: Eq. (18) with
    ``W_M = w_M [[1, e3, e2], [e3, 1, e1], [e2, e1, 1]]^-1``, ``e_i = eps0 sin(omega_eps t + phi_i)``,
    ``phi_i = i 2 pi / 3`` and ``eps0 = exp(-eps_scale delta_uns)`` (perturbation only near
    unsaturated aligned singularities), and the same motor bounds (Eq. 19).

    With ``eps0`` up to 1 (the paper's choice) the bracket of Eq. (20) is indefinite when the
    three ``e_i`` approach +-1 together (``det = 1 + 2 e1 e2 e3 - sum e_i^2``); then Eq. (18) is
    applied as written (its stationary point) and the bounded candidate of Eq. (19) with the least
    value of that (indefinite) cost is taken. In the fall scenario this happens at 3 of 300
    samples, all in the first 10 ms. With the three-phase ``e_i``, ``eps_max < 0.7`` keeps ``W_M``
    positive definite.

    Args:
        inertia: Gimbal-assembly inertias.
        k_gimbal, w_M, w_u, w_p, u_max, p_max: As for :class:`DSR`.
        omega_eps: Modulation frequency [rad/s] (Table: 100 Hz).
        phases: ``phi_1..3`` [rad].
        eps_scale: ``eps0 = eps_max exp(-eps_scale delta_uns)``.
        eps_max: Amplitude of the modulation at the singularity (paper: 1).
        k_o: Regularisation of the orthogonality index [N^2 m^2].
    """

    name = "sw"

    def __init__(
        self,
        inertia: GimbalInertia,
        *,
        k_gimbal: float = 500.0,
        w_M: float = 100.0,
        w_u: float = 10.0,
        w_p: float = 1.0,
        u_max: float = 10.0,
        p_max: float = 80.0,
        omega_eps: float = 2.0 * math.pi * 100.0,
        phases: Sequence[float] = (2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0, 2.0 * math.pi),
        eps_scale: float = 1e4,
        eps_max: float = 1.0,
        k_o: float = 0.0,
    ) -> None:
        super().__init__(inertia, k_gimbal=k_gimbal, w_M=w_M, w_u=w_u, w_p=w_p, u_max=u_max, p_max=p_max)
        self.eps_max = check_positive("eps_max", eps_max, allow_zero=True)
        self.omega_eps = check_positive("omega_eps", omega_eps, allow_zero=True)
        ph = np.asarray(phases, dtype=float)
        if ph.shape != (3,):
            raise ShapeError("phases", "(3,)", ph.shape)
        self.phases = ph
        self.eps_scale = check_positive("eps_scale", eps_scale, allow_zero=True)
        self.k_o = check_positive("k_o", k_o, allow_zero=True)

    def command(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        *,
        gamma_dot: np.ndarray | None = None,
        omega: np.ndarray | None = None,
        omega_dot: np.ndarray | None = None,
    ) -> np.ndarray:
        """Reference gimbal rates [rad/s], shape ``(N,)``; arguments as :meth:`DSR.command`."""
        g, tau, tf = validate_command_inputs(cluster, gamma, tau_ref, t)
        n = cluster.n
        gd = _vec("gamma_dot", gamma_dot, n)
        w = _vec("omega", omega, 3)
        wd = _vec("omega_dot", omega_dot, 3)
        tm = self._terms(cluster, g, tau, gd, w, wd)
        d_uns = float(delta_uns(cluster, g, tau, k_o=self.k_o))
        eps0 = self.eps_max * math.exp(-self.eps_scale * d_uns)
        e1, e2, e3 = eps0 * np.sin(self.omega_eps * tf + self.phases)
        W_M = self.w_M * np.linalg.inv(np.array([[1.0, e3, e2], [e3, 1.0, e1], [e2, e1, 1.0]]))
        Q, r = self._normal_equations(tm, W_M)
        Q_inv = np.linalg.inv(Q)
        x_star = Q_inv @ r  # Eq. (18)
        lo, hi = self._bounds(tm)
        x, active = self._constrained(x_star, Q_inv, Q, lo, hi)
        self.last = {
            "u": tm["E_u"] * x - tm["f_u"],
            "p": tm["E_p"] * x - tm["f_p"],
            "active": active,
            "delta_uns": d_uns,
            "eps0": eps0,
            "unconstrained": x_star,
        }
        return x
