"""Directional singularity escape and avoidance (DSEA) steering, Valk et al. 2018, Secs. IV-V.

Primary task with SDA-type filtering and a secondary task projected through the filtered null space
(Eq. 38, Chiaverini's task priority)::

    gamma_dot_c = (1/mu) F° tau_ref + (I - F° F) gamma_dot_s                          (38)
    F° = F^T (F F^T + alpha u_m u_m^T)^-1,  alpha = sigma_min^2 exp(eta (sigma_min^2 - sigma_m^2))
                                                                                   (39, 40)

The tracking error is ``e = alpha / (sigma_m^2 + alpha) (u_m^T tau_ref - mu sigma_m v_m^T
gamma_dot_s) u_m`` (Eq. 41): along ``u_m`` only.

Secondary rates (Sec. V, Algorithm 1). With ``h_i`` the unit spin axes and the anti-saturated set
``I = {i : h_i^T tau_ref < 0}`` (Eq. 51)::

    |gamma_dot_s,i| = d0 ||tau/tau_max||^zeta / (||tau||^3 + tau_min^3)
                      * min(h_i^T tau, 0)^2 * sqrt(sum_j (1 - z_j)^2 (u_j^T tau)^2)      (46)
    RA|gamma_dot_s,i| = d0 ||tau/tau_max||^zeta ||tau|| / (||tau||^3 + tau_min^3)
                        * (tau^T tau - (g_i^T tau)^2)          for i in I, else 0        (47)
    RA f_i = -(g_i x tau_hat) / ||g_i x tau_hat||              for i in I                (31)
    theta~ = argmin_theta || mu sum_{i in I} theta_i RA f_i RA|gamma_dot_s,i| ||,
             theta_i in {-1, +1} on I, 0 elsewhere                                  (52, 53)
    gamma_dot_s = theta* o |gamma_dot_s|                                                 (45)

with ``z_j`` from Eqs. 25-26 (``sigma_acp``, ``eta``). Algorithm 1 returns zero secondary rates
when ``I`` is empty or ``||tau_ref|| < tau_min``.

Chattering prevention, Algorithm 2 (the printed listing is garbled; reconstructed from the text of
Sec. V.D): with ``Delta = ||RA tau_s(theta~)|| - ||RA tau_s(theta*_{k-1})||`` (both evaluated at the
current state), keep ``theta*_k = theta*_{k-1}`` if ``I_k = I_{k-1}`` and ``|Delta| < tau_min``;
otherwise take ``theta~`` if ``||gamma_dot_s(theta~) - gamma_dot_s,k-1|| <
||gamma_dot_s(theta~) + gamma_dot_s,k-1||`` (strict) and ``-theta~`` if not. Readings taken, all
consistent with the MATLAB implementation the authors released with Valk et al. 2018 (its footnote a):
whenever Algorithm 1 returns zero rates the memory is cleared (previous ``theta*`` and rates set to
zero, so ``I_{k-1}`` is empty and a later escape makes a fresh choice); on that fresh choice the
previous rates are zero, the two norms tie and the strict comparison selects ``-theta~``; the
enumeration visits ``theta`` in lexicographic order ``(+1, ..., +1), (+1, ..., -1), ...`` and keeps
the first strict minimiser, so only the ``2^(k-1)`` patterns with a leading +1 need to be evaluated
(``theta`` and ``-theta`` give the same norm, Sec. V.D).

The law is stateful: call :meth:`DSEA.command` (or :meth:`DSEA.step`) once per control sample
(Valk et al. 2018 run it at 100 Hz) and :meth:`DSEA.reset` before a new run.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from smm_dynamics._checks import positive_fields
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.steering.base import (
    Steering,
    SteeringState,
    SteppedLaw,
    diagnostics,
    normalized_problem,
    validate_command_inputs,
)
from smm_dynamics.cmg.steering.sda import sda_core
from smm_dynamics.exceptions import InvalidParameter

__all__ = ["DSEA", "DSEAParameters"]

_SIGN_CACHE: dict[int, tuple[tuple[float, ...], ...]] = {}


def _sign_patterns(k: int) -> tuple[tuple[float, ...], ...]:
    """All ``theta`` in ``{-1, 1}^k`` with ``theta_0 = +1``, lexicographic (``+1`` first)."""
    pats = _SIGN_CACHE.get(k)
    if pats is None:
        pats = tuple((1.0, *tail) for tail in itertools.product((1.0, -1.0), repeat=k - 1))
        _SIGN_CACHE[k] = pats
    return pats


@dataclass(frozen=True)
class DSEAParameters:
    """Parameters of :class:`DSEA`; defaults are Valk et al. 2018, Table 3.

    Attributes:
        sigma_acp: Acceptable singular value of the tracking index (Eqs. 25-26), > 0.
        sigma_min: Damping threshold of Eq. 40, > 0.
        eta: Steepness of Eqs. 26 and 40, > 0.
        d0: Largest secondary-task rate [rad/s], >= 0 (0 turns DSEA into SDA).
        tau_min: Negligible moment [N m], > 0.
        tau_max: Largest moment the array is asked for [N m], > 0.
        zeta: Sensitivity of the secondary rates to ``||tau_ref||``, >= 0.
        prevent_chattering: Apply Algorithm 2 (True) or use ``theta~`` directly (False).

    Raises:
        InvalidParameter: A field outside its range, or ``prevent_chattering`` not a bool.
    """

    sigma_acp: float = 0.75
    sigma_min: float = 0.25
    eta: float = 10.0
    d0: float = 3.0
    tau_min: float = 1e-3
    tau_max: float = 10.0
    zeta: float = 0.5
    prevent_chattering: bool = True

    def __post_init__(self) -> None:
        positive_fields(self, sigma_acp=False, sigma_min=False, eta=False, d0=True, tau_min=False, tau_max=False)
        positive_fields(self, zeta=True)
        if not isinstance(self.prevent_chattering, (bool, np.bool_)):
            raise InvalidParameter("prevent_chattering", self.prevent_chattering, "must be True or False")
        object.__setattr__(self, "prevent_chattering", bool(self.prevent_chattering))


class DSEA(SteppedLaw):
    """DSEA steering law with Algorithms 1 and 2 (stateful).

    Args:
        params: :class:`DSEAParameters` (default: Valk et al. 2018, Table 3); kept as ``self.params``.
    """

    name = "dsea"

    def __init__(self, params: DSEAParameters | None = None) -> None:
        params = DSEAParameters() if params is None else params
        if not isinstance(params, DSEAParameters):
            raise InvalidParameter("params", type(params).__name__, "must be a DSEAParameters")
        self.params = params
        self.reset()

    def reset(self) -> None:
        """Clear the chattering memory (Algorithm 2)."""
        self._prev_set: list[int] | None = None
        self._prev_theta: list[float] | None = None
        self._prev_rates: list[float] | None = None

    # ------------------------------------------------------------------ Algorithm 1

    def _secondary_rates(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_m: np.ndarray,
        V: np.ndarray,
        w: list[float],
        mu: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Secondary rates ``gamma_dot_s`` [rad/s] and escape directions ``theta*``, each ``(n,)``."""
        # Per-gimbal work is done on Python floats: for n <= ~8 this is several times faster
        # than chains of tiny numpy operations.
        n, prm = cluster.n, self.params
        tau3 = tau_m if cluster.m == 3 else cluster.output_basis @ tau_m
        t0, t1, t2 = tau3.tolist()
        tn = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        if tn < prm.tau_min or prm.d0 == 0.0:
            return self._no_escape(n)
        H = cluster.spin_axes0 * np.cos(gamma)
        H += cluster.torque_axes0 * np.sin(gamma)
        hp = (tau3 @ H).tolist()  # h_i^T tau [N m]
        idx = [i for i in range(n) if hp[i] < 0.0]  # Eq. 51
        if not idx:
            return self._no_escape(n)
        scale = prm.d0 * (tn / prm.tau_max) ** prm.zeta / (tn**3 + prm.tau_min**3)
        # Eq. 46: sqrt(sum_j (1 - z_j)^2 (u_j^T tau)^2) = ||tau|| (1 - delta_track), with
        # 1 - z_j = kappa_j / (sigma_j^2 + kappa_j) (Eqs. 25-26; measures.tracking_weights)
        a2 = prm.sigma_acp * prm.sigma_acp
        r2 = 0.0
        for wj, pj in zip(w, (tau_m @ V).tolist(), strict=True):
            kappa = a2 * math.exp(prm.eta * (a2 - wj))
            r2 += (kappa / (wj + kappa) * pj) ** 2
        resid = math.sqrt(r2)
        mag = [0.0] * n
        cols = []  # columns mu RA f_i RA|gamma_dot_s,i| of Eq. 53
        G = cluster.gimbal_axes.T.tolist()
        for i in idx:
            mag[i] = scale * hp[i] * hp[i] * resid
            g0, g1, g2 = G[i]
            gp = g0 * t0 + g1 * t1 + g2 * t2
            ra_mag = scale * tn * (tn * tn - gp * gp)  # Eq. 47
            c0, c1, c2 = g1 * t2 - g2 * t1, g2 * t0 - g0 * t2, g0 * t1 - g1 * t0  # g_i x tau
            cn = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            if cn <= 1e-12 * tn:  # RA f_i undefined only when g_i || tau, where ra_mag ~ 0
                cols.append((0.0, 0.0, 0.0))
                continue
            k = -mu * ra_mag / cn  # Eq. 31 with the anti-saturated sign
            cols.append((k * c0, k * c1, k * c2))
        best, best_norm = None, math.inf
        for pat in _sign_patterns(len(idx)):
            x = y = z = 0.0
            for p, v in zip(pat, cols, strict=True):
                x += p * v[0]
                y += p * v[1]
                z += p * v[2]
            nrm = math.sqrt(x * x + y * y + z * z)
            if nrm < best_norm:
                best, best_norm = pat, nrm
        theta_t = [0.0] * n
        for i, p in zip(idx, best, strict=True):
            theta_t[i] = p
        theta = self._prevent_chattering(idx, theta_t, best_norm, cols, mag)
        rates = [th * mg for th, mg in zip(theta, mag, strict=True)]
        self._prev_set = idx
        self._prev_theta = theta
        self._prev_rates = rates
        return np.array(rates), np.array(theta)

    def _no_escape(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        self._prev_set = None
        self._prev_theta = None
        self._prev_rates = None
        return np.zeros(n), np.zeros(n)

    # ------------------------------------------------------------------ Algorithm 2

    def _prevent_chattering(
        self,
        idx: list[int],
        theta_t: list[float],
        norm_t: float,
        V: list[tuple[float, float, float]],
        mag: list[float],
    ) -> list[float]:
        if not self.params.prevent_chattering:
            return theta_t
        prev_theta = self._prev_theta
        if (
            self._prev_set is not None
            and idx == self._prev_set
            and prev_theta is not None
            and len(prev_theta) == len(theta_t)
        ):
            x = y = z = 0.0
            for i, v in zip(idx, V, strict=True):
                p = prev_theta[i]
                x += p * v[0]
                y += p * v[1]
                z += p * v[2]
            delta = norm_t - math.sqrt(x * x + y * y + z * z)
            if abs(delta) < self.params.tau_min:
                return prev_theta
        prev_rates = self._prev_rates
        if prev_rates is None or len(prev_rates) != len(theta_t):  # none yet, or another cluster
            prev_rates = [0.0] * len(theta_t)
        dm = dp = 0.0
        for th, mg, pr in zip(theta_t, mag, prev_rates, strict=True):
            c = th * mg
            dm += (c - pr) ** 2
            dp += (c + pr) ** 2
        if dm < dp:
            return theta_t
        return [-th for th in theta_t]

    # ------------------------------------------------------------------ law

    def step(
        self,
        cluster: Cluster,
        gamma: np.ndarray,
        tau_ref: np.ndarray,
        t: float,
        state: SteeringState | None = None,
    ) -> Steering:
        """Rates and secondary task of one call; arguments as :meth:`SteeringLaw.command` (``state`` unused).

        Updates the chattering memory (call once per control sample).

        Returns:
            :class:`Steering` with ``rates`` [rad/s] ``(n,)`` (Eq. 38) and ``diagnostics``
            ``secondary_rates`` (``gamma_dot_s`` [rad/s], ``(n,)``), ``theta`` (``theta*``,
            ``(n,)``, 0 outside the anti-saturated set) and ``alpha`` (Eq. 40 damping).
        """
        g, tau, _ = validate_command_inputs(cluster, gamma, tau_ref, t, state)
        F, tau_m, mu = normalized_problem(cluster, g, tau)
        Minv, V, w, alpha = sda_core(F, None, self.params.sigma_min, self.params.eta)  # Eqs. 39-40
        try:
            gs, theta = self._secondary_rates(cluster, g, tau_m, V, w, mu)
        except OverflowError:  # Python-float arithmetic of the escape term past 1e308
            gs = np.full(cluster.n, np.inf)
        with np.errstate(over="ignore", invalid="ignore"):
            out = F.T @ (Minv @ tau_m) / mu
            if gs.any():
                out += gs - F.T @ (Minv @ (F @ gs))  # Eq. 38
        if not np.isfinite(out).all():
            raise InvalidParameter("tau_ref", tau.tolist(), "gives DSEA rates beyond the double range (overflow)")
        return Steering(out, None, diagnostics(secondary_rates=gs, theta=theta, alpha=alpha))
