"""Desired end-effector trajectories ``r_d(t)``, ``r_dot_d(t)`` for the RMRC outer loop (Titus 1998, Eq. 187).

Positions are of the end-effector frame origin in world axes [m]: ``(2,)`` ``x, y`` for planar
models, ``(3,)`` spatial (the rows of ``task="position"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = ["Arc", "Ramp", "Step"]


def _point(name: str, x: npt.ArrayLike) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1 or a.size not in (2, 3):
        raise ShapeError(name, "(2,) or (3,)", a.shape)
    if not np.all(np.isfinite(a)):
        raise InvalidParameter(name, a.tolist(), "must be finite")
    return a


@dataclass(frozen=True)
class Step:
    """Position step (Maneuvers One and Three, the Ch. 6 step): ``r_d = target``, ``r_dot_d = 0``.

    Attributes:
        target: Final position [m], world axes, (2,) or (3,).
    """

    target: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "target", _point("target", self.target))

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(r_d, r_dot_d)`` at time ``t`` [s]."""
        return self.target, np.zeros_like(self.target)


@dataclass(frozen=True)
class Ramp:
    """Straight line at constant speed from ``start`` to ``target`` in ``duration`` seconds, then hold.

    Attributes:
        start: Initial position [m], world axes.
        target: Final position [m], same shape.
        duration: Travel time [s], > 0.
    """

    start: np.ndarray
    target: np.ndarray
    duration: float

    def __post_init__(self) -> None:
        s, e = _point("start", self.start), _point("target", self.target)
        if s.shape != e.shape:
            raise ShapeError("target", str(s.shape), e.shape)
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise InvalidParameter("duration", self.duration, "must be finite and > 0")
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "target", e)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(r_d, r_dot_d)`` at time ``t`` [s]."""
        if t >= self.duration:
            return self.target, np.zeros_like(self.target)
        s = max(t, 0.0) / self.duration
        return self.start + s * (self.target - self.start), (self.target - self.start) / self.duration


@dataclass(frozen=True)
class Arc:
    """Circular arc in the x-y plane at constant angular rate, then hold (Maneuver Two, Titus 1998, Fig. 23).

    ``r_d(t) = center + radius [cos a(t), sin a(t)]``, ``a`` from ``angle0`` to ``angle1`` [rad]
    linearly in ``duration`` [s].

    Attributes:
        center: Arc centre [m], world axes, (2,) (planar) or (3,) (z kept constant).
        radius: [m], > 0.
        angle0: Start angle [rad] from the world x axis.
        angle1: End angle [rad].
        duration: Travel time [s], > 0.
    """

    center: np.ndarray
    radius: float
    angle0: float
    angle1: float
    duration: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point("center", self.center))
        for name in ("radius", "duration"):
            val = getattr(self, name)
            if not (math.isfinite(val) and val > 0):
                raise InvalidParameter(name, val, "must be finite and > 0")

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(r_d, r_dot_d)`` at time ``t`` [s]."""
        rate = (self.angle1 - self.angle0) / self.duration
        if t >= self.duration:
            a, rate = self.angle1, 0.0
        else:
            a = self.angle0 + rate * max(t, 0.0)
        r = self.center.copy()
        rd = np.zeros_like(r)
        r[:2] += self.radius * np.array([math.cos(a), math.sin(a)])
        rd[:2] = self.radius * rate * np.array([-math.sin(a), math.cos(a)])
        return r, rd
