"""Schmitt trigger with on/off delays: the on/off valve logic of a thruster pair (Antonello et al., Sec. VII).

A discrete element with its own state, sampled at the controller period ``T`` and held in
between (zero-order hold). Channel ``i`` drives a pair of opposing jets (``+`` and ``-``) from a
signed input ``s_i`` (e.g. a switching function ``theta + tau omega`` [rad] or a commanded torque
[N m]; the thresholds carry its unit):

* **Hysteresis.** The request ``r_i`` in ``{-1, 0, +1}`` turns ``+1`` when ``s_i > e_on`` and drops
  back to 0 only when ``s_i < e_off`` (``0 <= e_off <= e_on``); the same mirrored for ``-1``. With
  ``e_off = e_on`` it is a relay with dead zone ``|s| <= e_on``.
* **Delays.** Each jet is a valve that opens ``on_delay`` [s] after it is requested open and
  closes ``off_delay`` [s] after it is requested closed (a transport delay of each switching
  event). A request issued before a pending event of the same valve has happened and due no
  later than it supersedes it (a pulse shorter than the delay difference is swallowed, as in a
  real valve driver).
* **Output** ``y_i = v_plus - v_minus`` in ``{-1, 0, +1}``: the sign of the torque (or force) the
  pair applies; the caller scales it by the jets' thrust and lever arm.

Antonello et al. (Sec. VII) attribute the limit cycle of their thruster-controlled base to this
element: "the time delay needed to switch the jets on and off and the hysteresis in the Schmitt
trigger results in a limit cycle". ``docs/actuators.md`` derives the amplitude and period of that
cycle for a rigid axis and the tests compare them with simulation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from smm_dynamics._checks import as_vector, real_finite, real_scalar
from smm_dynamics.exceptions import InvalidParameter

__all__ = ["LimitCycle", "SchmittTrigger", "rigid_axis_limit_cycle"]


class SchmittTrigger:
    """Ternary Schmitt trigger with hysteresis and valve on/off delays, ``n`` channels.

    Call :meth:`update` once per controller period with the input signals; :meth:`output` gives
    the valve state at any later time (before the next update), so a simulation holds
    ``output(t_k)`` over its step ``[t_k, t_k + dt)``.

    Args:
        on_threshold: ``e_on`` per channel, > 0, scalar or (n,) [unit of the input].
        off_threshold: ``e_off`` per channel, ``0 <= e_off <= e_on``, scalar or (n,).
        on_delay: Valve opening delay [s], >= 0.
        off_delay: Valve closing delay [s], >= 0.
        period: Controller (sampling) period ``T`` [s], > 0; :meth:`update` times must be at
            least one period apart.
        n: Number of channels (needed only when both thresholds are scalars).

    Raises:
        InvalidParameter: non-finite or out-of-range thresholds, delays or period.
    """

    def __init__(
        self,
        on_threshold: Any,
        off_threshold: Any,
        *,
        on_delay: float = 0.0,
        off_delay: float = 0.0,
        period: float,
        n: int | None = None,
    ) -> None:
        self.on_threshold, self.off_threshold = _thresholds(on_threshold, off_threshold, n)
        self.on_delay = _scalar("on_delay", on_delay, "must be >= 0 [s]", lambda x: x >= 0)
        self.off_delay = _scalar("off_delay", off_delay, "must be >= 0 [s]", lambda x: x >= 0)
        self.period = _scalar("period", period, "must be > 0 [s]", lambda x: x > 0)
        self.reset()

    @property
    def n(self) -> int:
        """Number of channels."""
        return int(self.on_threshold.size)

    def reset(self) -> None:
        """All valves closed, no request, no pending event, no sample taken yet."""
        self.request = np.zeros(self.n, dtype=int)  # r_i in {-1, 0, 1}
        self._valve = np.zeros((2, self.n), dtype=bool)  # rows: the + and the - jet of each channel
        self._pending: list[list[list[tuple[float, bool]]]] = [[[] for _ in range(self.n)] for _ in range(2)]
        self._last: float | None = None

    def update(self, signal: npt.ArrayLike, t: float) -> np.ndarray:
        """Sample the inputs at time ``t`` [s]: new requests, valve events scheduled after their delays.

        Args:
            signal: Input signals ``s`` (n,), in the unit of the thresholds.
            t: Sampling time [s], at least one :attr:`period` after the previous one.

        Returns:
            :meth:`output` at ``t`` (events due at ``t``, e.g. with zero delay, included), (n,).

        Raises:
            ShapeError, InvalidParameter: bad signal, or ``t`` less than one period after the last sample.
        """
        s = as_vector(signal, self.n, "signal")
        t = _time(t)
        if self._last is not None and not t >= self._last + self.period * (1 - 1e-9):
            raise InvalidParameter(
                "t", t, f"samples must be >= one period ({self.period} s) apart; last at {self._last}"
            )
        self._apply(t)
        r = self.request
        up = np.where(r == 1, s >= self.off_threshold, s > self.on_threshold)
        down = np.where(r == -1, s <= -self.off_threshold, s < -self.on_threshold)
        self.request = np.where(up, 1, np.where(down, -1, 0))
        for side, value in ((0, 1), (1, -1)):
            for i in range(self.n):
                self._schedule(side, i, bool(self.request[i] == value), t)
        self._last = t
        return self.output(t)

    def output(self, t: float) -> np.ndarray:
        """Valve output ``v_plus - v_minus`` in ``{-1, 0, 1}`` at time ``t`` >= the last sample, (n,).

        Raises:
            InvalidParameter: ``t`` before the last sample (its events are already committed).
        """
        t = _time(t)
        if self._last is not None and t < self._last - self._tol:
            raise InvalidParameter("t", t, f"must not precede the last sample at {self._last} s")
        v = self._valve.copy()
        for side in range(2):
            for i in range(self.n):
                for when, state in self._pending[side][i]:
                    if when <= t + self._tol:
                        v[side, i] = state
        return v[0].astype(float) - v[1].astype(float)

    @property
    def _tol(self) -> float:
        return 1e-9 * self.period

    def _apply(self, t: float) -> None:
        """Commit the events due by ``t`` to the valve states."""
        for side in range(2):
            for i in range(self.n):
                queue = self._pending[side][i]
                while queue and queue[0][0] <= t + self._tol:
                    self._valve[side, i] = queue.pop(0)[1]

    def _schedule(self, side: int, i: int, want: bool, t: float) -> None:
        """Request valve ``(side, i)`` open (``want``) or closed at ``t``; it switches after its delay."""
        queue = self._pending[side][i]
        due = t + (self.on_delay if want else self.off_delay)
        final = queue[-1][1] if queue else bool(self._valve[side, i])
        if final == want:
            return
        while queue and queue[-1][0] >= due - self._tol:  # superseded by the new request
            queue.pop()
        final = queue[-1][1] if queue else bool(self._valve[side, i])
        if final != want:
            queue.append((due, want))


@dataclass(frozen=True)
class LimitCycle:
    """Symmetric limit cycle of a rigid axis under a delayed Schmitt trigger (see :func:`rigid_axis_limit_cycle`).

    Attributes:
        rate: ``omega_1``, the rate at which a firing starts (and minus the rate at which it ends) [rad/s].
        switch_attitude: ``theta_1``, the attitude at which firings start and end [rad].
        amplitude: ``A = theta_1 + omega_1^2 / (2 alpha)``, the largest ``|theta|`` [rad].
        period: ``P = 4 omega_1 / alpha + 4 theta_1 / omega_1`` [s] (two firings, one each way).
        pulse: Duration of each firing ``2 omega_1 / alpha`` [s].
    """

    rate: float
    switch_attitude: float
    amplitude: float
    period: float
    pulse: float


def rigid_axis_limit_cycle(
    acceleration: float, lead: float, on_threshold: float, off_threshold: float, on_delay: float, off_delay: float
) -> LimitCycle | None:
    """Closed-form limit cycle of ``theta'' = -alpha y`` with ``y`` the trigger output on ``s = theta + lead theta'``.

    Derived in ``docs/actuators.md`` ("Limit cycle of the delayed trigger"): with ``h = e_on - e_off``,
    ``omega_1 = (h + alpha d_off (tau - d_off / 2)) / (2 tau - d_on - d_off)`` and
    ``theta_1 = e_on - omega_1 (tau - d_on)``. Continuous time (the sampling period is neglected).

    Args:
        acceleration: ``alpha`` = torque / inertia of one firing [rad/s^2], > 0.
        lead: ``tau`` of the switching function [s], > 0.
        on_threshold: ``e_on`` [rad], > 0.
        off_threshold: ``e_off`` [rad], in ``[0, e_on]``.
        on_delay: Valve opening delay ``d_on`` [s], >= 0.
        off_delay: Valve closing delay ``d_off`` [s], >= 0.

    Returns:
        The :class:`LimitCycle`, or ``None`` when ``h = 0`` and ``d_off = 0``: then there is no
        cycle (the state slides along ``s = +-e_on`` to rest inside the dead zone).

    Raises:
        InvalidParameter: bad values, or parameters outside the cycle's assumptions (the lead must
            exceed the mean delay, ``theta_1 > 0``, each firing outlasts the closing delay and each
            coast the opening delay).
    """
    pos, nonneg = (lambda x: x > 0), (lambda x: x >= 0)
    a = _scalar("acceleration", acceleration, "must be > 0 [rad/s^2]", pos)
    tau = _scalar("lead", lead, "must be > 0 [s]", pos)
    e_on = _scalar("on_threshold", on_threshold, "must be > 0 [rad]", pos)
    e_off = _scalar("off_threshold", off_threshold, f"must be in [0, on_threshold = {e_on}]", lambda x: 0 <= x <= e_on)
    d_on = _scalar("on_delay", on_delay, "must be >= 0 [s]", nonneg)
    d_off = _scalar("off_delay", off_delay, "must be >= 0 [s]", nonneg)
    if not 2 * tau > d_on + d_off:
        raise InvalidParameter("lead", tau, f"must exceed the mean delay {(d_on + d_off) / 2} s for a bounded cycle")
    w1 = (e_on - e_off + a * d_off * (tau - d_off / 2)) / (2 * tau - d_on - d_off)
    if w1 == 0:
        return None
    th1 = e_on - w1 * (tau - d_on)
    pulse = 2 * w1 / a
    if not (th1 > 0 and pulse >= d_off and 2 * th1 / w1 >= d_on):
        raise InvalidParameter("lead", tau, f"cycle assumptions fail (theta_1 = {th1:.3g} rad, pulse {pulse:.3g} s)")
    return LimitCycle(w1, th1, th1 + w1**2 / (2 * a), 4 * w1 / a + 4 * th1 / w1, pulse)


def _time(t: Any) -> float:
    """A sampling or output time [s] as a finite float (a plain finite float passes untouched)."""
    if type(t) is float and math.isfinite(t):
        return t
    return _scalar("t", t, "must be a finite time [s]", math.isfinite)


def _scalar(name: str, x: Any, reason: str, ok: Callable[[float], bool]) -> float:
    value = real_scalar(x, name)
    if not ok(value):
        raise InvalidParameter(name, x, reason)
    return value


def _thresholds(on: Any, off: Any, n: int | None) -> tuple[np.ndarray, np.ndarray]:
    """``e_on``, ``e_off`` as (n,) arrays with ``0 < e_on``, ``0 <= e_off <= e_on``."""
    e_on, e_off = np.atleast_1d(real_finite(on, "on_threshold")), np.atleast_1d(real_finite(off, "off_threshold"))
    size = n if n is not None else max(e_on.size, e_off.size)
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise InvalidParameter("n", n, "must be an integer >= 1")
    for name, value, arr in (("on_threshold", on, e_on), ("off_threshold", off, e_off)):
        if arr.ndim != 1 or arr.size not in (1, size):
            raise InvalidParameter(name, value, f"must be a scalar or ({size},)")
    e_on, e_off = np.broadcast_to(e_on, (size,)).copy(), np.broadcast_to(e_off, (size,)).copy()
    if np.any(e_on <= 0):
        raise InvalidParameter("on_threshold", e_on.tolist(), "must be > 0")
    if np.any(e_off < 0) or np.any(e_off > e_on):
        raise InvalidParameter("off_threshold", e_off.tolist(), "need 0 <= off_threshold <= on_threshold")
    return e_on, e_off
