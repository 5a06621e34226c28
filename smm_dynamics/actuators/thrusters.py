"""Thrusters on the satellite base: mapping matrix, LP firing allocation, pulse-width modulation.

Antonello, Valverde and Tsiotras (Antonello et al.), Sec. V.A and VII. All vectors are in **base axes**;
positions are measured from the **base frame origin** (the base centre of mass for the bundled
models, the point ``{C, B}`` of Eq. 33), so that the wrench ``H sigma`` can be passed directly as
``base_wrench`` to :func:`smm_dynamics.forward_dynamics`.

* Mapping (Eqs. 32-34): thruster ``i`` at ``r_i`` [m] pushing the base along the unit vector
  ``d_i`` with thrust ``sigma_i >= 0`` [N] gives the wrench ``[d_i; r_i x d_i] sigma_i``;
  ``H = [H_f; H_t]`` is ``(6, m)``.
* Allocation (Eqs. 36-39): ``min c^T sigma`` subject to ``H_rows sigma = w_rows``,
  ``sigma_min <= sigma <= sigma_max``, solved by :func:`scipy.optimize.linprog` (HiGHS). With
  ``c = 1`` this is the minimum total thrust, which is the minimum fuel for equal specific impulse;
  ``c_i = 1 / (g0 Isp_i)`` gives the propellant mass flow [kg/s]. ``rows`` selects the enforced
  wrench components (Antonello et al., Sec. VI: ``H_f sigma = f`` with ``H_t sigma = 0`` when the wheels do
  the attitude; pass ``rows=range(6)`` with a zero torque for that).
* PWM (Sec. VII, Table 2): over each period ``T`` a thruster is either off or fully on
  (``sigma_max``) for ``t_on``; the ideal ``t_on = T sigma / sigma_max`` is rounded to the timer
  resolution, on-times shorter than the minimum pulse are dropped, and (optionally) the impulse
  that was not delivered is carried over to the next period (error feedback), so the delivered
  impulse tracks the commanded one to within one minimum impulse bit ``sigma_max t_min``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog

from smm_dynamics._checks import _real_array, real_scalar
from smm_dynamics.exceptions import InvalidParameter, ShapeError, SMMError

__all__ = [
    "Allocation",
    "AllocationInfeasible",
    "PulseWidthModulator",
    "ThrusterSet",
    "allocate",
    "antonello_thrusters",
    "pwm_on_times",
    "thruster_mapping",
]


class AllocationInfeasible(SMMError):
    """No thrust vector within the bounds produces the commanded wrench.

    Attributes:
        wrench: The commanded wrench ``[f, t]`` [N, N m], base axes, (6,).
        residual: Smallest achievable L1 error on the enforced rows (``nan`` if not computed).
        status: The LP solver's status message.
    """

    def __init__(self, wrench: np.ndarray, residual: float, status: str) -> None:
        self.wrench = np.array(wrench, dtype=float)
        self.residual = float(residual)
        self.status = status
        super().__init__(
            f"thrust allocation infeasible for wrench {self.wrench.tolist()} "
            f"(smallest L1 error {self.residual:.3g}): {status}"
        )


def _array(name: str, x: npt.ArrayLike, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """``x`` as a new finite float array (of ``shape`` if given); named errors for anything else."""
    a = _real_array(x, name)  # also ragged, deep, 10**400, text
    if shape is not None and a.shape != shape:
        raise ShapeError(name, str(shape), a.shape)
    if not np.all(np.isfinite(a)):
        raise InvalidParameter(name, x, "must be finite")
    return a


def thruster_mapping(positions: npt.ArrayLike, directions: npt.ArrayLike) -> np.ndarray:
    """Mapping matrix ``H = [H_f; H_t]`` of Antonello et al., Eq. 34.

    Args:
        positions: Thruster positions ``r_i`` from the base frame origin, base axes [m], (m, 3).
        directions: Unit directions ``d_i`` of the force each thruster applies to the base, base
            axes, (m, 3). (A nozzle pointing along ``-d_i`` pushes the base along ``d_i``.)

    Returns:
        ``H``, (6, m): column ``i`` is ``[d_i; r_i x d_i]`` (force [N] and torque about the base
        frame origin [N m] per newton of thrust).

    Raises:
        ShapeError, InvalidParameter: bad shapes, non-finite values, non-unit directions.
    """
    r = _array("positions", positions)
    d = _array("directions", directions)
    if r.ndim != 2 or r.shape[1] != 3:
        raise ShapeError("positions", "(m, 3)", r.shape)
    if d.shape != r.shape:
        raise ShapeError("directions", f"{r.shape}", d.shape)
    norms = np.linalg.norm(d, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-9):
        bad = int(np.argmax(np.abs(norms - 1.0)))
        raise InvalidParameter("directions", d[bad].tolist(), f"row {bad} is not a unit vector")
    return np.vstack([d.T, np.cross(r, d).T])


@dataclass(frozen=True, eq=False)
class ThrusterSet:
    """A set of ``m`` fixed on/off thrusters on the base.

    Attributes:
        positions: ``r_i`` [m], base axes, from the base frame origin, (m, 3).
        directions: Unit force directions on the base ``d_i``, base axes, (m, 3).
        max_thrust: ``sigma_max`` [N], (m,).
        min_thrust: ``sigma_min`` [N], (m,), ``0 <= sigma_min <= sigma_max``.
        cost: Per-newton cost ``c_i`` of the LP objective (1: total thrust), (m,), ``> 0``.
    """

    positions: np.ndarray
    directions: np.ndarray
    max_thrust: np.ndarray
    min_thrust: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cost: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        H = thruster_mapping(self.positions, self.directions)
        m = H.shape[1]
        smax = _array("max_thrust", np.broadcast_to(np.asarray(self.max_thrust, dtype=float), (m,)))
        smin_in = np.zeros(m) if np.size(self.min_thrust) == 0 else self.min_thrust
        smin = _array("min_thrust", np.broadcast_to(np.asarray(smin_in, dtype=float), (m,)))
        cost_in = np.ones(m) if np.size(self.cost) == 0 else self.cost
        cost = _array("cost", np.broadcast_to(np.asarray(cost_in, dtype=float), (m,)))
        if np.any(smin < 0) or np.any(smax < smin) or np.any(smax <= 0):
            raise InvalidParameter("max_thrust", smax.tolist(), "need 0 <= min_thrust <= max_thrust, max_thrust > 0")
        if np.any(cost <= 0):
            raise InvalidParameter("cost", cost.tolist(), "must be > 0")
        for name, value in (
            ("positions", np.array(self.positions, dtype=float)),
            ("directions", np.array(self.directions, dtype=float)),
            ("max_thrust", smax.copy()),
            ("min_thrust", smin.copy()),
            ("cost", cost.copy()),
            ("_H", H),
        ):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n(self) -> int:
        """Number of thrusters ``m``."""
        return int(self.positions.shape[0])

    @property
    def mapping(self) -> np.ndarray:
        """``H`` (6, m), see :func:`thruster_mapping` (read-only)."""
        return self._H  # type: ignore[attr-defined]

    def wrench(self, sigma: npt.ArrayLike) -> np.ndarray:
        """Wrench ``[f, t]`` on the base of thrusts ``sigma`` [N], (m,) -> [N, N m], base axes, (6,)."""
        return self.mapping @ _array("sigma", sigma, (self.n,))


def antonello_thrusters(
    size: float = 0.8, offset: float = 0.3, max_thrust: float = 5.0, min_thrust: float = 0.0
) -> ThrusterSet:
    """The twelve-jet, fully actuated layout of Antonello et al. (Sec. VII, Table 2: 5 N).

    The paper shows its layout only in Fig. 4(a); this is our reading of "a fully actuated thruster
    configuration such that it is always possible to generate a reaction force and torque along
    any direction" with twelve jets on a cube of edge ``size``: for each base axis ``k`` four jets
    push along ``+e_k`` and ``-e_k``, sitting on the face opposite to their push, offset by
    ``+-offset`` along the next axis ``j = k + 1 (mod 3)``. Each quadruple acts only on the pair
    ``(f_k, t_l)`` with ``e_l = e_j x e_k`` and positively spans that plane, so the twelve columns
    positively span R^6 (any wrench is reachable with non-negative thrusts).

    Args:
        size: Cube edge [m] (Table 1: 0.8 m).
        offset: Lever arm of the jets from the face centre [m], ``0 < offset <= size / 2``.
        max_thrust: ``sigma_max`` [N] (Table 2: 5 N).
        min_thrust: ``sigma_min`` [N].
    """
    size, offset = real_scalar(size, "size"), real_scalar(offset, "offset")
    max_thrust, min_thrust = real_scalar(max_thrust, "max_thrust"), real_scalar(min_thrust, "min_thrust")
    if not 0.0 < offset <= size / 2:
        raise InvalidParameter("offset", offset, f"must be in (0, size/2 = {size / 2}]")
    eye = np.eye(3)
    pos, dirs = [], []
    for k in range(3):
        j = (k + 1) % 3
        for sign in (1.0, -1.0):
            d = sign * eye[k]
            for side in (1.0, -1.0):
                pos.append(-d * size / 2 + side * offset * eye[j])
                dirs.append(d)
    return ThrusterSet(np.array(pos), np.array(dirs), np.full(12, max_thrust), np.full(12, min_thrust))


@dataclass(frozen=True, eq=False)
class Allocation:
    """Result of :func:`allocate`.

    Attributes:
        sigma: Thrusts [N], (m,), within the bounds.
        wrench: Achieved wrench ``H sigma`` [N, N m], base axes, (6,).
        error: Achieved minus commanded wrench on the enforced rows (zero elsewhere), (6,).
        exact: True when the enforced rows are met (to the solver tolerance).
        cost: Objective value ``c^T sigma``.
    """

    sigma: np.ndarray
    wrench: np.ndarray
    error: np.ndarray
    exact: bool
    cost: float


def allocate(
    thrusters: ThrusterSet,
    wrench: npt.ArrayLike,
    *,
    rows: Sequence[int] | None = None,
    on_infeasible: str = "least-error",
    tol: float = 1e-7,
) -> Allocation:
    """Firing allocation by linear programming, Antonello et al., Eqs. 36-39.

    ``min c^T sigma`` s.t. ``H[rows] sigma = wrench[rows]``, ``sigma_min <= sigma <= sigma_max``.
    If that is infeasible (saturation) and ``on_infeasible == "least-error"``, a second LP first
    minimises the L1 error ``sum |H[rows] sigma - wrench[rows]|`` and then, at that error, the cost
    (lexicographic), so the wrench is met as closely as the bounds allow.

    Args:
        thrusters: The :class:`ThrusterSet`.
        wrench: Commanded wrench ``[f, t]`` on the base [N, N m], base axes, about the base frame
            origin, (6,).
        rows: Wrench components to enforce (default all six).
        on_infeasible: ``"least-error"`` or ``"raise"``.
        tol: Absolute tolerance [N or N m] for :attr:`Allocation.exact`.

    Returns:
        The :class:`Allocation`.

    Raises:
        AllocationInfeasible: infeasible and ``on_infeasible == "raise"``.
        InvalidParameter, ShapeError: bad arguments.
    """
    w = _array("wrench", wrench, (6,))
    idx = np.arange(6) if rows is None else np.unique(_real_array(rows, "rows"))
    if idx.size == 0 or idx.min() < 0 or idx.max() > 5 or np.any(idx != np.round(idx)):
        raise InvalidParameter("rows", rows, "must be indices in 0..5")
    idx = idx.astype(int)
    tol = real_scalar(tol, "tol")
    if on_infeasible not in ("least-error", "raise"):
        raise InvalidParameter("on_infeasible", on_infeasible, "must be 'least-error' or 'raise'")
    H = thrusters.mapping
    A, b = H[idx], w[idx]
    bounds = list(zip(thrusters.min_thrust.tolist(), thrusters.max_thrust.tolist(), strict=True))
    res = linprog(thrusters.cost, A_eq=A, b_eq=b, bounds=bounds, method="highs")
    if res.status == 0:
        sigma = np.clip(res.x, thrusters.min_thrust, thrusters.max_thrust)
    else:
        sigma = _least_error(thrusters, A, b, bounds)
        if on_infeasible == "raise":
            err = float(np.abs(A @ sigma - b).sum())
            raise AllocationInfeasible(w, err, res.message)
    achieved = H @ sigma
    error = np.zeros(6)
    error[idx] = achieved[idx] - b
    return Allocation(sigma, achieved, error, bool(np.all(np.abs(error) <= tol)), float(thrusters.cost @ sigma))


def _least_error(thrusters: ThrusterSet, A: np.ndarray, b: np.ndarray, bounds: list[tuple[float, float]]) -> np.ndarray:
    """Lexicographic LP: minimum L1 wrench error, then minimum cost at that error."""
    m, k = thrusters.n, A.shape[0]
    # variables [sigma (m), e_plus (k), e_minus (k)]: A sigma - e_plus + e_minus = b
    A_eq = np.hstack([A, -np.eye(k), np.eye(k)])
    bnds = bounds + [(0.0, None)] * (2 * k)
    c1 = np.concatenate([np.zeros(m), np.ones(2 * k)])
    r1 = linprog(c1, A_eq=A_eq, b_eq=b, bounds=bnds, method="highs")
    if r1.status != 0:  # pragma: no cover - always feasible (slacks are free)
        raise AllocationInfeasible(np.zeros(6), float("nan"), r1.message)
    c2 = np.concatenate([thrusters.cost, np.zeros(2 * k)])
    slack = 1e-9 * max(1.0, r1.fun)
    r2 = linprog(c2, A_ub=c1[None, :], b_ub=[r1.fun + slack], A_eq=A_eq, b_eq=b, bounds=bnds, method="highs")
    x = r2.x if r2.status == 0 else r1.x
    return np.clip(x[:m], thrusters.min_thrust, thrusters.max_thrust)


def pwm_on_times(
    sigma: npt.ArrayLike, max_thrust: npt.ArrayLike, period: float, min_pulse: float = 0.0, resolution: float = 0.0
) -> np.ndarray:
    """On-times of one PWM period for continuous thrust commands (no memory).

    ``t_ideal = period * sigma / sigma_max`` (clipped to ``[0, period]``), rounded to the nearest
    multiple of ``resolution`` (if > 0); on-times below ``min_pulse`` become 0.

    Args:
        sigma: Commanded mean thrusts [N], (m,).
        max_thrust: ``sigma_max`` [N], scalar or (m,).
        period: PWM period ``T`` [s] (Table 2: 0.05 s).
        min_pulse: Minimum on-time [s] (Table 2: 0.015 s).
        resolution: Timer resolution [s] (Table 2: 0.005 s); 0: continuous.

    Returns:
        On-times [s], (m,), in ``[0, period]``.
    """
    s = _array("sigma", sigma)
    smax = _array("max_thrust", max_thrust)
    if smax.shape not in ((), s.shape):
        raise ShapeError("max_thrust", f"() or {s.shape} (one per thruster)", smax.shape)
    smax = np.broadcast_to(smax, s.shape)
    period, min_pulse = real_scalar(period, "period"), real_scalar(min_pulse, "min_pulse")
    resolution = real_scalar(resolution, "resolution")
    if not period > 0 or min_pulse < 0 or resolution < 0 or min_pulse > period or resolution > period:
        raise InvalidParameter("period", period, "need period > 0 and 0 <= min_pulse, resolution <= period")
    t = np.clip(period * s / smax, 0.0, period)
    if resolution > 0:
        t = np.minimum(np.round(t / resolution) * resolution, period)
    return np.where(t + 1e-12 < min_pulse, 0.0, t)


class PulseWidthModulator:
    """PWM of continuous thrust commands with impulse error feedback (Antonello et al., Sec. VII).

    Call :meth:`update` once per period with the commanded mean thrusts; thruster ``i`` is then on
    (at ``sigma_max``) during ``[t0, t0 + t_on_i)`` of the period starting at ``t0``
    (:meth:`thrust`). With ``error_feedback`` the impulse not delivered in a period (because of
    rounding or the minimum pulse) is added to the next command, so the accumulated impulse error
    stays within one minimum impulse bit ``sigma_max * max(min_pulse, resolution / 2)``.

    Args:
        max_thrust: ``sigma_max`` [N], (m,).
        period: PWM period [s].
        min_pulse: Minimum on-time [s].
        resolution: Timer resolution [s].
        error_feedback: Carry the undelivered impulse over to the next period.
    """

    def __init__(
        self,
        max_thrust: npt.ArrayLike,
        period: float = 0.05,
        min_pulse: float = 0.015,
        resolution: float = 0.005,
        *,
        error_feedback: bool = True,
    ) -> None:
        self.max_thrust = _array("max_thrust", max_thrust)
        if self.max_thrust.ndim != 1 or np.any(self.max_thrust <= 0):
            raise InvalidParameter("max_thrust", max_thrust, "must be a positive (m,) array")
        pwm_on_times(np.zeros_like(self.max_thrust), self.max_thrust, period, min_pulse, resolution)  # checks
        self.period = float(period)
        self.min_pulse = float(min_pulse)
        self.resolution = float(resolution)
        self.error_feedback = bool(error_feedback)
        self.reset()

    def reset(self) -> None:
        """Forget the carried impulse and the current period."""
        self.carry = np.zeros_like(self.max_thrust)  # undelivered impulse [N s]
        self.on_times = np.zeros_like(self.max_thrust)
        self.t0 = 0.0

    @property
    def impulse_bit(self) -> np.ndarray:
        """Largest per-period impulse error ``sigma_max * max(min_pulse, resolution / 2)`` [N s], (m,)."""
        return self.max_thrust * max(self.min_pulse, self.resolution / 2)

    def update(self, sigma: npt.ArrayLike, t0: float) -> np.ndarray:
        """Start a period at ``t0`` [s] for commanded mean thrusts ``sigma`` [N], (m,).

        Returns:
            The on-times of this period [s], (m,).
        """
        s = _array("sigma", sigma, self.max_thrust.shape)
        want = s * self.period + (self.carry if self.error_feedback else 0.0)  # impulse [N s]
        on = pwm_on_times(want / self.period, self.max_thrust, self.period, self.min_pulse, self.resolution)
        # the carry is bounded by one period of full thrust (no wind-up under saturation)
        cap = self.max_thrust * self.period
        self.carry = np.clip(want - on * self.max_thrust, -cap, cap)
        self.on_times = on
        self.t0 = real_scalar(t0, "t0")
        return on

    def thrust(self, t: float) -> np.ndarray:
        """Instantaneous thrusts [N], (m,), at time ``t`` within the current period."""
        return np.where(real_scalar(t, "t") - self.t0 < self.on_times - 1e-12, self.max_thrust, 0.0)
