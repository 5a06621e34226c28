"""The one simulation engine: a :class:`Plant` protocol and one fixed-step RK4 driver with a ZOH controller.

State layout of every plant: Pinocchio's ``q`` (nq,) and ``v`` (nv,) of ``plant.model`` (empty
when ``plant.model`` is ``None``, e.g. the rigid CMG satellite, whose attitude is in ``x``) plus
``x`` (nx,) in a vector space (gimbal angles and rates, wheel speeds, MRPs, body rates...).

* ``plant.rhs(t, q, v, x, u) -> (a (nv,), x_dot (nx,))``: the coupled dynamics with the held input
  ``u`` (any object the plant understands), evaluated at every RK4 stage;
* ``plant.post_step(q, v, x) -> (q, v, x)``: normalisation after each step (MRP shadow switch).

The controller ``controller(t, q, v, x) -> u`` runs at its own period ``control_period`` (an integer
multiple of ``dt``) and its output is held (zero-order hold) until the next control instant.

Configuration update (Runge-Kutta-Munthe-Kaas with Pinocchio's exp map): over one step
``q(t) = integrate(q_n, w(t))`` with ``w`` in the tangent space at ``q_n``; then
``v = dIntegrate_dv(q_n, w) w_dot``, so ``w_dot = dIntegrate_dv(q_n, w)^-1 v`` and the classical
RK4 tableau is applied to ``(w, v, x)``, all in vector spaces. The exact inverse of the
differential of the exponential keeps fourth order on the non-abelian base group;
``q_{n+1} = integrate(q_n, w_{n+1})`` stays exactly on the manifold. ``dIntegrate`` is solved in
full (for a free-flyer only its root block differs from the identity, and ``Jlog6(exp6(w))`` would
invert it in closed form, 8 us faster per stage): the step keeps the arithmetic of the integrator it
replaced bit for bit, because the Titus 1998 CMG runs that approach a singularity
(``titus1998-cmg-step`` at ``K1 = 0.24``) amplify a 1e-22 change into a different stop. A plant
whose tree is a free-flyer followed by one-coordinate joints may set ``closed_form_tangent = True``
(the SMM plant does) to use ``Jlog6(exp6(w))`` on the root block instead (same map to rounding).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from smm_dynamics._checks import finite_vector, positive
from smm_dynamics._native import kernel
from smm_dynamics.exceptions import InvalidParameter, ShapeError, SingularConfiguration
from smm_dynamics.result import Result

__all__ = ["Controller", "Plant", "RunOptions", "Trajectory", "check_period", "rk4_step", "run", "simulate"]


class Plant(Protocol):
    """What the engine integrates.

    Attributes:
        model: Pinocchio model of ``q`` and ``v``, or ``None`` (then ``q`` and ``v`` are empty).
        nx: Number of vector-space states ``x``.
    """

    model: pin.Model | None
    nx: int

    def rhs(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(a (nv,), x_dot (nx,))`` at time ``t`` [s] with the held input ``u``."""
        ...

    def post_step(self, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The state after a step, normalised (e.g. MRP shadow switch); may return its arguments."""
        ...


#: ``controller(t, q, v, x) -> u``: the input held over one control period.
Controller = Callable[[float, np.ndarray, np.ndarray, np.ndarray], Any]
#: ``observe(t, q, v, x, u) -> {name: array}``: quantities recorded at every kept sample.
Observer = Callable[[float, np.ndarray, np.ndarray, np.ndarray, Any], Mapping[str, Any]]
#: ``stop(t, q, v, x) -> reason or None``: end the run early (e.g. a singularity).
StopRule = Callable[[float, np.ndarray, np.ndarray, np.ndarray], str | None]

_EMPTY = np.zeros(0)
_STOP_ON = (SingularConfiguration, np.linalg.LinAlgError, FloatingPointError)


@dataclass(frozen=True)
class RunOptions:
    """What a run records and when it stops (the options of :func:`run` and :func:`simulate`).

    Attributes:
        u0: Input held throughout when there is no controller.
        control_at_end: Call the controller at the final sample too (its output is only recorded);
            ``False`` records the input of the last interval there.
        record_every: Keep every ``record_every``-th step (the first and last state are always kept), >= 1.
        observe: ``observe(t, q, v, x, u)`` at every kept sample (``u`` the input held from there);
            its arrays become :attr:`Trajectory.outputs`.
        stop: ``stop(t, q, v, x) -> reason or None`` after every step; a reason ends the run (kept
            as the last sample).
        stop_on: Exceptions raised inside a step or the controller that end the run with the last
            good state and the error as :attr:`Trajectory.stop_reason` instead of propagating.

    Raises:
        InvalidParameter: ``record_every`` not an integer >= 1, or ``stop_on`` not a tuple of
            exception classes.
    """

    u0: Any = None
    control_at_end: bool = True
    record_every: int = 1
    observe: Observer | None = None
    stop: StopRule | None = None
    stop_on: tuple[type[BaseException], ...] = _STOP_ON

    def __post_init__(self) -> None:
        """Check ``record_every`` and ``stop_on`` once."""
        k = self.record_every
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise InvalidParameter("record_every", k, "must be an integer >= 1")
        if not (isinstance(self.stop_on, tuple) and all(isinstance(e, type) and issubclass(e, BaseException)
                                                        for e in self.stop_on)):  # fmt: skip
            raise InvalidParameter("stop_on", self.stop_on, "must be a tuple of exception classes")


_DEFAULT = RunOptions()


def rk4_step(
    plant: Plant, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: Any, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One RK4 step of ``(q, v, x)`` (RKMK on the configuration manifold) with the input ``u`` held.

    Args:
        plant: The :class:`Plant`.
        t: Time at the start of the step [s].
        q: Configuration (nq,) (empty if ``plant.model`` is None).
        v: Velocity (nv,), Pinocchio's layout (base twist in base axes first).
        x: Vector-space states (nx,).
        u: The held input.
        dt: Step [s], > 0.

    Returns:
        ``(q, v, x)`` at ``t + dt``, after :meth:`Plant.post_step`.

    Raises:
        FloatingPointError: a stage state is non-finite (the step diverged).
    """
    model = plant.model
    rhs = plant.rhs
    h2 = 0.5 * dt
    if model is None:

        def check(xs: np.ndarray, ts: float) -> np.ndarray:
            if not math.isfinite(xs.sum()):
                raise FloatingPointError(f"RK4 stage at t = {ts:.6g} s has a non-finite state (the step diverged)")
            return xs

        k1 = rhs(t, q, v, x, u)[1]
        k2 = rhs(t + h2, q, v, check(x + h2 * k1, t), u)[1]
        k3 = rhs(t + h2, q, v, check(x + h2 * k2, t), u)[1]
        k4 = rhs(t + dt, q, v, check(x + dt * k3, t), u)[1]
        return plant.post_step(q, v, x + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4))
    nv = model.nv
    n2 = 2 * nv
    q0 = pin.integrate(model, q, np.zeros(nv))  # q itself, normalised as the other stages
    closed_form = getattr(plant, "closed_form_tangent", False)

    # The stages work on y = [w, v, x] and k = [w_dot, a, x_dot] in one vector (the same
    # element-wise arithmetic as three vectors, with a third of the array operations).
    def stage(y: np.ndarray, ts: float, finite: bool | None = None) -> np.ndarray:
        if not (finite_vector(y) if finite is None else finite):
            raise FloatingPointError(f"RK4 stage at t = {ts:.6g} s has a non-finite state (the step diverged)")
        w, vs, xs = y[:nv], y[nv:n2], y[n2:]
        if not any(w.tolist()):  # = not w.any() (NaN is true in both), without NumPy's reduction; k1's w is 0
            a, xd = rhs(ts, q0, vs, xs, u)
            return np.concatenate((vs, a, xd))
        a, xd = rhs(ts, pin.integrate(model, q, w), vs, xs, u)
        if closed_form:  # w_dot = v off the root block: k starts as [v, a, x_dot]
            k = np.concatenate((vs, a, xd))
            k[:6] = pin.Jlog6(pin.exp6(w[:6])) @ vs[:6]
            return k
        return np.concatenate((np.linalg.solve(pin.dIntegrate(model, q, w, _ARG1), vs), a, xd))

    y0 = np.concatenate((np.zeros(nv), v, x))
    k1 = stage(y0, t)
    kern = _RK4
    if kern is None:  # the NumPy reference
        k2 = stage(y0 + h2 * k1, t + h2)
        k3 = stage(y0 + h2 * k2, t + h2)
        k4 = stage(y0 + dt * k3, t + dt)
        y = y0 + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    else:  # the same element-wise arithmetic in C (same bits), the finite test with it
        y2, y3, y4, y = np.empty((4, y0.size))  # four contiguous rows, one allocation
        k2 = stage(y2, t + h2, finite=kern.stage(y0, h2, k1, y2))
        k3 = stage(y3, t + h2, finite=kern.stage(y0, h2, k2, y3))
        k4 = stage(y4, t + dt, finite=kern.stage(y0, dt, k3, y4))
        kern.combine(y0, k1, k2, k3, k4, dt / 6.0, y)
    return plant.post_step(pin.integrate(model, q, y[:nv]), y[nv:n2].copy(), y[n2:].copy())


def native_kernel() -> ModuleType | None:
    """The compiled RK4 vector arithmetic (:mod:`._native_rk4`), or None if not built or ``SMM_PURE`` is set.

    Read once, when this module is imported (:data:`_RK4`). The kernel repeats the NumPy
    expressions of :func:`rk4_step` element by element in NumPy's order, so both give the same bits.
    """
    return kernel("smm_dynamics.sim._native_rk4")


_ARG1 = pin.ArgumentPosition.ARG1
_RK4 = native_kernel()


@dataclass(frozen=True)
class Trajectory:
    """Sampled states of a simulation.

    Attributes:
        t: Sample times [s], (T,).
        q: Configurations, Pinocchio layout, (T, nq) (nq may be 0).
        v: Velocities, Pinocchio layout, (T, nv).
        x: Vector-space states, (T, nx) (nx may be 0).
        outputs: Observed quantities, each (T, ...).
        stop_reason: Why the run ended early, or ``None`` if it reached the duration.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    x: np.ndarray
    outputs: dict[str, np.ndarray] = field(default_factory=dict)
    stop_reason: str | None = None

    def to_result(
        self,
        *,
        name: str = "",
        kind: str = "smm_control",
        metrics: Mapping[str, Any] | None = None,
        parameters: Mapping[str, Any] | None = None,
        x_name: str = "x",
    ) -> Result:
        """The trajectory as a :class:`~smm_dynamics.result.Result` (arrays ``q``, ``v``, ``x_name``, outputs)."""
        arrays: dict[str, np.ndarray] = {"q": self.q, "v": self.v}
        if self.x.shape[1]:
            arrays[x_name] = self.x
        arrays.update(self.outputs)
        m = dict(metrics or {})
        m.setdefault("stop_reason", self.stop_reason)
        return Result(self.t, arrays, m, name=name, kind=kind, parameters=parameters)


def check_period(control_period: float, dt: float) -> int:
    """Steps per control period; :class:`InvalidParameter` unless ``control_period`` is a multiple of ``dt``."""
    ratio = positive("control_period", control_period) / dt
    m = round(ratio)
    if m < 1 or abs(ratio - m) > 1e-9 * max(1.0, ratio):
        raise InvalidParameter("control_period", control_period, f"must be a positive multiple of dt = {dt}")
    return m


def _initial(plant: Plant, q0: Any, v0: Any, x0: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    model = plant.model
    nq, nv = (0, 0) if model is None else (model.nq, model.nv)
    q = _EMPTY if q0 is None and nq == 0 else np.array(q0, dtype=float).reshape(-1)
    v = _EMPTY if v0 is None and nv == 0 else np.array(v0, dtype=float).reshape(-1)
    x = np.zeros(0) if x0 is None else np.array(x0, dtype=float).reshape(-1)
    for name, arr, n in (("q0", q, nq), ("v0", v, nv), ("x0", x, plant.nx)):
        if arr.shape != (n,):
            raise ShapeError(name, f"({n},)", arr.shape)
        if not np.all(np.isfinite(arr)):
            raise InvalidParameter(name, arr.tolist(), "must be finite")
    return q, v, x


def _check_rhs(plant: Plant, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: Any) -> None:
    """One evaluation at the initial state: the plant's outputs must have the state's shapes."""
    out = plant.rhs(0.0, q, v, x, u)
    if not (isinstance(out, tuple) and len(out) == 2):
        raise ShapeError("plant.rhs(t, q, v, x, u)", "a pair (a, x_dot)", type(out).__name__)
    for name, arr, n in (("a", out[0], v.size), ("x_dot", out[1], x.size)):
        shape = np.shape(arr)
        if shape != (n,):
            raise ShapeError(f"plant.rhs(...) {name}", f"({n},)", shape)


class _Recorder:
    """Kept samples and observed outputs.

    Observed values are appended as they come and stacked as float arrays once, at the end
    (``np.array(values, dtype=float)``: the values an element-wise ``np.asarray(value, float)``
    per sample would give, without a conversion per value and sample).
    """

    def __init__(self, observe: Observer | None) -> None:
        self.observe = observe
        self.t: list[float] = []
        self.q: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.x: list[np.ndarray] = []
        self.obs: dict[str, list[Any]] = {}

    def keep(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: Any) -> None:
        sample = None if self.observe is None else self.observe(t, q, v, x, u)
        self.t.append(t)
        self.q.append(q)
        self.v.append(v)
        self.x.append(x)
        if sample:
            obs = self.obs
            for key, val in sample.items():
                vals = obs.get(key)
                if vals is None:
                    vals = obs[key] = []
                vals.append(val)

    def trajectory(self, reason: str | None) -> Trajectory:
        n = len(self.t)
        outputs = {k: np.array(vals, dtype=float) for k, vals in self.obs.items()}
        return Trajectory(
            np.array(self.t),
            np.array(self.q).reshape(n, -1),
            np.array(self.v).reshape(n, -1),
            np.array(self.x).reshape(n, -1),
            outputs,
            reason,
        )


def run(
    plant: Plant,
    q0: Any = None,
    v0: Any = None,
    x0: Any = None,
    *,
    duration: float,
    dt: float,
    controller: Controller | None = None,
    control_period: float | None = None,
    options: RunOptions = _DEFAULT,
) -> Trajectory:
    """Integrate a plant with fixed-step RK4 (:func:`rk4_step`) from ``t = 0`` to ``duration``.

    Args:
        plant: The :class:`Plant`.
        q0: Initial configuration (nq,) (``None`` for a plant without model).
        v0: Initial velocity (nv,).
        x0: Initial vector-space states (nx,), default none.
        duration: Simulated time [s], > 0; the number of steps is ``round(duration / dt)``.
        dt: Step [s], > 0.
        controller: ``controller(t, q, v, x) -> u`` called at every control instant ``k *
            control_period`` (including the last sample, whose output is recorded, not applied,
            unless ``options.control_at_end`` is False); ``None`` holds ``options.u0`` throughout.
        control_period: Controller period [s], a multiple of ``dt``; default ``dt``.
        options: Recording and stopping (:class:`RunOptions`: ``u0``, ``control_at_end``,
            ``record_every``, ``observe``, ``stop``, ``stop_on``).

    Returns:
        The :class:`Trajectory`.

    Raises:
        ShapeError: initial states of the wrong length.
        InvalidParameter: non-positive ``duration`` or ``dt``, a control period that is not a
            multiple of ``dt``, non-finite initial states, or ``options`` not a :class:`RunOptions`.
    """
    if not isinstance(options, RunOptions):
        raise InvalidParameter("options", type(options).__name__, "must be a RunOptions")
    u0, control_at_end, record_every = options.u0, options.control_at_end, options.record_every
    observe, stop, stop_on = options.observe, options.stop, options.stop_on
    T = positive("duration", duration)
    h = positive("dt", dt)
    per = 1 if control_period is None else check_period(control_period, h)
    q, v, x = _initial(plant, q0, v0, x0)
    n = max(1, round(T / h))
    rec = _Recorder(observe)
    u = u0 if controller is None else controller(0.0, q, v, x)
    try:
        _check_rhs(plant, q, v, x, u)
    except stop_on:  # the first step meets it again and ends the run with the reason
        pass
    rec.keep(0.0, q, v, x, u)
    reason: str | None = None
    for i in range(1, n + 1):
        tk = i * h
        try:
            q_new, v_new, x_new = rk4_step(plant, (i - 1) * h, q, v, x, u, h)
            finite = finite_vector(q_new) and finite_vector(v_new) and finite_vector(x_new)
            if finite and controller is not None and i % per == 0 and (control_at_end or i < n):
                u_new = controller(tk, q_new, v_new, x_new)
            else:
                u_new = u
        except stop_on as exc:
            reason = f"{type(exc).__name__} at t = {tk - h:.6g} s: {exc}"
            finite = False
        if not finite:
            reason = reason or f"non-finite state at t = {tk:.6g} s (last finite state kept)"
            if rec.t[-1] != (i - 1) * h:
                try:  # the observer may fail at the state where the controller failed
                    rec.keep((i - 1) * h, q, v, x, u)
                except stop_on:
                    pass
            break
        q, v, x, u = q_new, v_new, x_new, u_new
        if stop is not None:
            reason = stop(tk, q, v, x)
        if i % record_every == 0 or i == n or reason is not None:
            rec.keep(tk, q, v, x, u)
        if reason is not None:
            break
    return rec.trajectory(reason)


def simulate(
    plant: Plant,
    x0: Any,
    *,
    duration: float,
    dt: float,
    controller: Controller | None = None,
    control_period: float | None = None,
    name: str = "",
    kind: str = "simulation",
    options: RunOptions = _DEFAULT,
) -> Result:
    """Run ``plant`` from one stacked initial state and return the run as a :class:`Result`.

    The public front end of :func:`run` (same driver, same arguments): ``x0`` is the plant's
    whole initial state ``[q0 (nq), v0 (nv), x (nx)]`` stacked in that order (``nq = nv = 0``
    for a plant without Pinocchio model), so any plant is started the same way.

    Args:
        plant: The :class:`Plant`.
        x0: Stacked initial state, (nq + nv + nx,).
        duration: Simulated time [s], > 0.
        dt: RK4 step [s], > 0.
        controller: ``controller(t, q, v, x) -> u`` sampled every ``control_period`` and held (ZOH).
        control_period: Controller period [s], a multiple of ``dt``; default ``dt``.
        name: ``Result.name``.
        kind: ``Result.kind`` (selects the figures of :meth:`Result.plot`).
        options: :class:`RunOptions` of :func:`run` (``u0``, ``record_every``, ``observe``, ``stop``,
            ``stop_on``, ``control_at_end``).

    Returns:
        A :class:`Result` with arrays ``q (T, nq)``, ``v (T, nv)``, ``x (T, nx)`` (if ``nx > 0``) and
        the observed outputs; ``metrics["stop_reason"]``.

    Raises:
        ShapeError: ``x0`` is not a vector of length nq + nv + nx.
        InvalidParameter: As :func:`run`.
    """
    nq, nv = (0, 0) if plant.model is None else (plant.model.nq, plant.model.nv)
    n = nq + nv + int(plant.nx)
    try:
        y = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter("x0", type(x0).__name__, f"must be a numeric vector [q, v, x] of length {n}") from None
    if y.shape != (n,):
        raise ShapeError("x0", f"({n},) = [q ({nq}), v ({nv}), x ({plant.nx})]", y.shape)
    tr = run(
        plant,
        y[:nq] if nq else None,
        y[nq : nq + nv] if nv else None,
        y[nq + nv :],
        duration=duration,
        dt=dt,
        controller=controller,
        control_period=control_period,
        options=options,
    )
    return tr.to_result(name=name, kind=kind)
