"""Joint-space sampling designs of the workspace map: full grids and scrambled Sobol sets (private).

A :class:`Design` is a small, picklable description of the sample set; any
contiguous block of samples ``[start, stop)`` is generated from it on demand
(:func:`points`), so workers receive only the description and indices, and the
samples are identical whatever the chunking.

* Up to three arm coordinates: a full grid with ``resolution`` points per
  axis. A revolute joint whose range spans a full turn or more (unlimited
  continuous joints, or e.g. UR5's +-2 pi) is sampled periodically over
  ``[lo, lo + 2 pi)`` (the map is 2 pi-periodic in it); other coordinates over
  ``[lo, hi]`` including both ends.
* More coordinates: ``resolution ** 3`` (or ``samples``) points of a scrambled
  Sobol sequence (``scipy.stats.qmc.Sobol``, fixed seed) scaled to the box.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics._checks import memory_budget as _checks_budget
from smm_dynamics.exceptions import InvalidParameter, NoActuatedJoint, ResourceLimit, UnknownJoint

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["BUDGET_ENV", "Design", "make_design", "memory_budget", "points", "resolve_limits"]

TWO_PI = 2.0 * math.pi
#: Default span assigned to an unlimited revolute joint: one full turn starting here [rad].
UNLIMITED_LO = -math.pi
#: Seed of the scrambled Sobol sequence (fixed: maps are reproducible).
SOBOL_SEED = 20260613
#: Grids are used up to this many arm coordinates.
MAX_GRID_DIM = 3
#: Bytes kept per sample (sigma, rho, det, plus the sample itself for Sobol designs), for the memory check.
_BYTES_PER_SAMPLE = 8 * 4


@dataclass(frozen=True)
class Design:
    """A joint-space sample set.

    Attributes:
        kind: ``"grid"`` or ``"sobol"``.
        lower: Lower end of each coordinate's sampled range [rad or m], (n,).
        upper: Upper end [rad or m], (n,) (for a periodic axis ``lower + 2 pi``, excluded).
        periodic: Whether each axis wraps around (full-turn revolute), (n,).
        shape: Grid shape (points per axis); for Sobol ``(n_samples,)``.
    """

    kind: str
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    periodic: tuple[bool, ...]
    shape: tuple[int, ...]

    @property
    def n(self) -> int:
        """Number of arm coordinates."""
        return len(self.lower)

    @property
    def size(self) -> int:
        """Total number of samples."""
        return int(np.prod(self.shape, dtype=np.int64))

    def axes(self) -> list[np.ndarray]:
        """Grid axes (each (resolution,)); only for grid designs."""
        out = []
        for lo, hi, per, k in zip(self.lower, self.upper, self.periodic, self.shape, strict=True):
            out.append(lo + (hi - lo) * np.arange(k) / k if per else np.linspace(lo, hi, k))
        return out

    def spacing(self) -> np.ndarray:
        """Grid step per axis [rad or m], (n,); for Sobol the mean spacing ``extent / N^(1/n)``."""
        lo, hi = np.array(self.lower), np.array(self.upper)
        if self.kind == "sobol":
            return (hi - lo) / self.size ** (1.0 / self.n)
        k = np.array(self.shape, dtype=float)
        return np.where(self.periodic, (hi - lo) / k, (hi - lo) / np.maximum(k - 1, 1))


def resolve_limits(
    robot: SpaceManipulator, joint_limits: Mapping[str, Any] | None, columns: tuple[int, ...] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Effective sampled range of every mapped arm coordinate.

    Args:
        robot: The SpaceManipulator.
        joint_limits: ``{joint_name: (lower, upper)}`` [rad or m], or None. Each
            must be finite, ``lower < upper`` and within the model's own limits.
        columns: Indices into ``robot.arm_joints`` of the mapped joints (one arm of
            several); None: every arm joint.

    Returns:
        ``(lower, upper)``, each (n,) for the n mapped joints: user limits where given, else the
        model's; an unlimited revolute joint gets ``[-pi, pi)``.

    Raises:
        NoActuatedJoint: The model has no arm joint.
        UnknownJoint: A limit names a joint that is not a mapped arm joint.
        InvalidParameter: Malformed, inverted, non-finite or out-of-range limits,
            or a prismatic joint without finite limits.
    """
    joints = list(robot.arm_joints) if columns is None else [robot.arm_joints[i] for i in columns]
    if not joints or robot.n_arm == 0:
        raise NoActuatedJoint(robot.name)
    names = [j.name for j in joints]
    user = dict(joint_limits or {})
    if not isinstance(joint_limits, Mapping | type(None)):
        raise InvalidParameter("joint_limits", joint_limits, "must be a mapping {joint name: (lower, upper)}")
    for name in user:
        if name not in names:
            raise UnknownJoint(str(name), names)
    lo = np.empty(len(joints))
    hi = np.empty(len(joints))
    for k, j in enumerate(joints):
        mlo, mhi = float(j.lower), float(j.upper)
        if j.name in user:
            try:
                a, b = (float(v) for v in user[j.name])
            except (TypeError, ValueError):
                raise InvalidParameter(
                    f"joint_limits[{j.name!r}]", user[j.name], "must be a pair (lower, upper)"
                ) from None
            if not (math.isfinite(a) and math.isfinite(b)):
                raise InvalidParameter(f"joint_limits[{j.name!r}]", (a, b), "limits must be finite")
            if not a < b:
                raise InvalidParameter(f"joint_limits[{j.name!r}]", (a, b), "lower limit must be below the upper limit")
            if a < mlo - 1e-12 or b > mhi + 1e-12:
                raise InvalidParameter(
                    f"joint_limits[{j.name!r}]", (a, b), f"outside the model's limits [{mlo:.6g}, {mhi:.6g}]"
                )
            lo[k], hi[k] = a, b
            continue
        if j.type == "prismatic" and not (math.isfinite(mlo) and math.isfinite(mhi)):
            raise InvalidParameter(
                f"joint_limits[{j.name!r}]", (mlo, mhi), "a prismatic joint needs finite limits; pass joint_limits"
            )
        if not (math.isfinite(mlo) and math.isfinite(mhi)):
            mlo, mhi = UNLIMITED_LO, UNLIMITED_LO + TWO_PI
        lo[k], hi[k] = mlo, mhi
    return lo, hi


#: Environment variable overriding the default memory budget of a map [bytes, or with a K/M/G/T suffix (binary)].
BUDGET_ENV = "SMM_MEMORY_BUDGET"
#: Bytes of work arrays besides the per-sample ones (Jacobian stacks of ``parallel.BLOCK`` samples, refinement) [B].
_WORK_BYTES = 1 << 25


def _available_memory() -> int:
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8 << 30


def memory_budget(budget: float | None = None) -> float:
    """The memory a map's sample arrays may take [bytes].

    ``budget`` if given (> 0), else ``$SMM_MEMORY_BUDGET`` (bytes, or a number
    with a binary suffix: ``512M``, ``4G``), else half the memory available now.
    The one reader of the variable is :func:`smm_dynamics._checks.memory_budget`.

    Raises:
        InvalidParameter: A budget (argument or variable) that is not a positive finite size.
    """
    return float(_checks_budget(budget, default=_available_memory() // 2))


def make_design(
    robot: SpaceManipulator,
    lower: np.ndarray,
    upper: np.ndarray,
    resolution: int,
    samples: int | None = None,
    budget: float | None = None,
    columns: tuple[int, ...] | None = None,
) -> Design:
    """The sample design for the given ranges.

    Args:
        robot: The SpaceManipulator (for joint types).
        lower: Lower ends [rad or m], (n_arm,).
        upper: Upper ends [rad or m], (n_arm,).
        resolution: Points per axis (grid), >= 2; for more than three
            coordinates the Sobol set has ``resolution ** 3`` points unless ``samples`` is given.
        samples: Number of Sobol samples (forces a Sobol design), or None.
        budget: Memory the sample arrays may take [bytes]; see :func:`memory_budget`.
        columns: Indices into ``robot.arm_joints`` of the mapped joints; None: every arm joint.

    Raises:
        InvalidParameter: ``resolution`` < 2 or not an integer, ``samples`` < 2
            or not an integer.
        ResourceLimit: The sample arrays would exceed the memory budget.
    """
    if isinstance(resolution, bool) or not isinstance(resolution, int | np.integer):
        raise InvalidParameter("resolution", resolution, "must be an integer >= 2")
    if resolution < 2:
        raise InvalidParameter("resolution", resolution, "must be at least 2 points per axis")
    n = len(lower)
    joints = robot.arm_joints if columns is None else [robot.arm_joints[i] for i in columns]
    periodic = tuple(
        bool(j.type == "revolute" and (hi - lo) >= TWO_PI - 1e-9)
        for j, lo, hi in zip(joints, lower, upper, strict=True)
    )
    up = tuple(float(lo + TWO_PI) if per else float(hi) for lo, hi, per in zip(lower, upper, periodic, strict=True))
    if samples is None and n <= MAX_GRID_DIM:
        kind, shape = "grid", (int(resolution),) * n
        total = int(resolution) ** n
    else:
        if samples is not None and (
            isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 2
        ):
            raise InvalidParameter("samples", samples, "must be an integer >= 2")
        total = int(samples) if samples is not None else int(resolution) ** MAX_GRID_DIM
        kind, shape = "sobol", (total,)
    need = total * (_BYTES_PER_SAMPLE + (8 * n if kind == "sobol" else 0)) + _WORK_BYTES
    limit = memory_budget(budget)
    if need > limit or total > 2**40:
        what = "resolution" if samples is None else "samples"
        raise ResourceLimit(
            what,
            samples if samples is not None else resolution,
            need,
            limit,
            f"{total:.3g} samples; raise it with memory_budget= / --memory-budget / ${BUDGET_ENV}",
        )
    return Design(kind, tuple(float(v) for v in lower), up, periodic, shape)


def points(design: Design, start: int, stop: int) -> np.ndarray:
    """Samples ``start..stop-1`` of the design, shape (stop - start, n) [rad or m].

    Grid samples are in C order of :meth:`Design.axes` (last axis fastest).
    """
    lo, hi = np.array(design.lower), np.array(design.upper)
    if design.kind == "grid":
        axes = design.axes()
        idx = np.unravel_index(np.arange(start, stop, dtype=np.int64), design.shape)
        return np.stack([ax[i] for ax, i in zip(axes, idx, strict=True)], axis=1)
    from scipy.stats import qmc

    eng = qmc.Sobol(d=design.n, scramble=True, seed=SOBOL_SEED)
    if start:
        eng.fast_forward(start)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # balance warning for non-power-of-2 counts
        u = eng.random(stop - start)
    u *= hi - lo  # in place: the same rounding as lo + (hi - lo) * u, without two more (N, n) arrays
    u += lo
    return u
