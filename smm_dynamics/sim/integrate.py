"""Fixed-step RK4 on the configuration manifold (Runge-Kutta-Munthe-Kaas with Pinocchio's exp map).

State: Pinocchio's ``q`` (nq,) and ``v`` (nv,) of ``robot.model`` plus optional extra states ``x``
(nx,) in a vector space, e.g. CMG gimbal angles [rad]. The dynamics is a callable
``f(t, q, v, x) -> (a (nv,), x_dot (nx,))``.

The configuration is never integrated in coordinates (a quaternion or a planar ``(cos, sin)``
pair would leave its manifold). Over one step the configuration is written
``q(t) = integrate(q_n, u(t))`` with ``u`` in the tangent space at ``q_n``; then
``v = dIntegrate_dv(q_n, u) u_dot``, so ``u_dot = dIntegrate_dv(q_n, u)^-1 v``, and the classical
RK4 tableau is applied to ``(u, v, x)``, which all live in vector spaces. This is RKMK with the
exact inverse of the differential of the exponential (Pinocchio's ``dIntegrate``), so the method
keeps fourth order on the non-abelian base group (a plain sum of body velocities would be
second order only); ``q_{n+1} = integrate(q_n, u_{n+1})`` stays exactly on the manifold.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import InvalidParameter, ShapeError, SingularConfiguration
from smm_dynamics.result import Result

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["Dynamics", "Trajectory", "closed_loop", "rk4_step", "simulate"]

#: ``f(t, q, v, x) -> (a, x_dot)``: acceleration (nv,) and extra-state rate (nx,).
Dynamics = Callable[[float, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
#: ``observe(t, q, v, x) -> {name: array}``: quantities recorded at every sample.
Observer = Callable[[float, np.ndarray, np.ndarray, np.ndarray], Mapping[str, Any]]
#: ``stop(t, q, v, x) -> reason or None``: end the run early (e.g. a singularity).
StopRule = Callable[[float, np.ndarray, np.ndarray, np.ndarray], str | None]


def rk4_step(
    model: pin.Model, f: Dynamics, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One RK4 step of ``(q, v, x)`` on the configuration manifold.

    Args:
        model: Pinocchio model of ``q`` and ``v``.
        f: The dynamics ``f(t, q, v, x) -> (a, x_dot)``.
        t: Time at the start of the step [s].
        q: Configuration (nq,).
        v: Velocity (nv,), Pinocchio's layout (base twist in base axes first).
        x: Extra states (nx,), possibly empty.
        dt: Step [s], > 0.

    Returns:
        ``(q, v, x)`` at ``t + dt``.

    Raises:
        FloatingPointError: a stage state is non-finite (the step diverged).
    """
    ARG1 = pin.ArgumentPosition.ARG1

    def stage(u: np.ndarray, vs: np.ndarray, xs: np.ndarray, ts: float) -> tuple[np.ndarray, ...]:
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(vs)) and np.all(np.isfinite(xs))):
            raise FloatingPointError(f"RK4 stage at t = {ts:.6g} s has a non-finite state (the step diverged)")
        qs = pin.integrate(model, q, u)
        a, xd = f(ts, qs, vs, xs)
        if np.any(u):
            u_dot = np.linalg.solve(pin.dIntegrate(model, q, u, ARG1), vs)
        else:
            u_dot = vs
        return u_dot, np.asarray(a, dtype=float), np.asarray(xd, dtype=float).reshape(x.shape)

    u0 = np.zeros(model.nv)
    k1 = stage(u0, v, x, t)
    h2 = 0.5 * dt
    k2 = stage(h2 * k1[0], v + h2 * k1[1], x + h2 * k1[2], t + h2)
    k3 = stage(h2 * k2[0], v + h2 * k2[1], x + h2 * k2[2], t + h2)
    k4 = stage(dt * k3[0], v + dt * k3[1], x + dt * k3[2], t + dt)
    w = dt / 6.0
    u = w * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
    v_new = v + w * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    x_new = x + w * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
    return pin.integrate(model, q, u), v_new, x_new


@dataclass(frozen=True)
class Trajectory:
    """Sampled states of a simulation.

    Attributes:
        t: Sample times [s], (T,).
        q: Configurations, Pinocchio layout, (T, nq).
        v: Velocities, Pinocchio layout, (T, nv).
        x: Extra states, (T, nx) (nx may be 0).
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


def _positive(name: str, value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InvalidParameter(name, value, "must be a number") from None
    if not np.isfinite(out) or out <= 0:
        raise InvalidParameter(name, value, "must be finite and > 0")
    return out


def simulate(
    model: pin.Model,
    f: Dynamics,
    q0: Any,
    v0: Any,
    *,
    duration: float,
    dt: float,
    x0: Any = None,
    record_every: int = 1,
    observe: Observer | None = None,
    stop: StopRule | None = None,
    stop_on: tuple[type[BaseException], ...] = (SingularConfiguration, np.linalg.LinAlgError, FloatingPointError),
) -> Trajectory:
    """Integrate ``f`` with fixed-step RK4 (:func:`rk4_step`) from ``t = 0`` to ``duration``.

    Args:
        model: Pinocchio model (``robot.model``).
        f: Dynamics ``f(t, q, v, x) -> (a (nv,), x_dot (nx,))``.
        q0: Initial configuration (nq,).
        v0: Initial velocity (nv,).
        duration: Simulated time [s], > 0; the number of steps is ``round(duration / dt)``.
        dt: Step [s], > 0.
        x0: Initial extra states (nx,), default none.
        record_every: Keep every ``record_every``-th step (the first and last state are always kept).
        observe: Called at every kept sample; its arrays become :attr:`Trajectory.outputs`.
        stop: Called after every step; a non-``None`` reason ends the run (kept as the last sample).
        stop_on: Exceptions raised inside a step (a singular matrix in the controller or a
            diverging step) that end the run with the last good state and the error as
            :attr:`Trajectory.stop_reason` instead of propagating.

    Returns:
        The :class:`Trajectory`.

    Raises:
        ShapeError: ``q0``, ``v0`` of the wrong length.
        InvalidParameter: non-positive ``duration``, ``dt`` or ``record_every``, or non-finite states.
    """
    T = _positive("duration", duration)
    h = _positive("dt", dt)
    if isinstance(record_every, bool) or not isinstance(record_every, (int, np.integer)) or record_every < 1:
        raise InvalidParameter("record_every", record_every, "must be an integer >= 1")
    q = np.array(q0, dtype=float).reshape(-1)
    v = np.array(v0, dtype=float).reshape(-1)
    x = np.zeros(0) if x0 is None else np.array(x0, dtype=float).reshape(-1)
    if q.shape != (model.nq,):
        raise ShapeError("q0", f"({model.nq},)", q.shape)
    if v.shape != (model.nv,):
        raise ShapeError("v0", f"({model.nv},)", v.shape)
    for name, arr in (("q0", q), ("v0", v), ("x0", x)):
        if not np.all(np.isfinite(arr)):
            raise InvalidParameter(name, arr.tolist(), "must be finite")
    n = max(1, round(T / h))
    ts, qs, vs, xs = [0.0], [q], [v], [x]
    obs: dict[str, list[np.ndarray]] = {}

    def keep(sample: Mapping[str, Any] | None) -> None:
        for key, val in (sample or {}).items():
            obs.setdefault(key, []).append(np.asarray(val, dtype=float))

    def record(tk: float, qk: np.ndarray, vk: np.ndarray, xk: np.ndarray) -> None:
        keep(None if observe is None else observe(tk, qk, vk, xk))

    record(0.0, q, v, x)
    reason: str | None = None
    for i in range(1, n + 1):
        tk = i * h
        try:
            q_new, v_new, x_new = rk4_step(model, f, (i - 1) * h, q, v, x, h)
        except stop_on as exc:
            q_new = v_new = x_new = np.full(1, np.nan)
            failure = f"{type(exc).__name__} at t = {tk - h:.6g} s: {exc}"
        else:
            failure = None
        if failure is not None or not (
            np.all(np.isfinite(q_new)) and np.all(np.isfinite(v_new)) and np.all(np.isfinite(x_new))
        ):
            reason = failure or f"non-finite state at t = {tk:.6g} s (last finite state kept)"
            if ts[-1] != (i - 1) * h:
                try:  # the observer may fail at the state where the controller failed
                    sample = None if observe is None else observe((i - 1) * h, q, v, x)
                except stop_on:
                    break
                ts.append((i - 1) * h)
                qs.append(q)
                vs.append(v)
                xs.append(x)
                keep(sample)
            break
        q, v, x = q_new, v_new, x_new
        if stop is not None:
            reason = stop(tk, q, v, x)
        if i % record_every == 0 or i == n or reason is not None:
            ts.append(tk)
            qs.append(q)
            vs.append(v)
            xs.append(x)
            record(tk, q, v, x)
        if reason is not None:
            break
    outputs = {k: np.array(vals) for k, vals in obs.items()}
    return Trajectory(np.array(ts), np.array(qs), np.array(vs), np.array(xs).reshape(len(ts), -1), outputs, reason)


def closed_loop(robot: SpaceManipulator, controller: Any) -> Dynamics:
    """Dynamics of an SMM driven by a controller, for :func:`simulate`.

    Args:
        robot: The SpaceManipulator.
        controller: Any object with ``command(t, q, v, x)`` returning an object with ``tau``
            (nv,) generalized efforts (Pinocchio layout; base rows are a generalized force on the
            root joint, zero for the controllers of :mod:`smm_dynamics.control`), ``base_wrench``
            (6,) or ``None``: ``[force, torque]`` on the base in base axes about the base frame
            origin [N, N m], and ``x_dot`` (nx,) the extra-state rates.

    Returns:
        ``f(t, q, v, x) -> (a, x_dot)`` through :func:`smm_dynamics.forward_dynamics` (ABA).
    """
    from smm_dynamics.dynamics import forward_dynamics

    data = robot.create_data()

    def f(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cmd = controller.command(t, q, v, x)
        a = forward_dynamics(robot, q, v, cmd.tau, cmd.base_wrench, data=data)
        return a, cmd.x_dot

    return f
