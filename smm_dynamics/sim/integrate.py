"""Thin wrappers of the engine (:mod:`smm_dynamics.sim.engine`) for dynamics given as a function.

State: Pinocchio's ``q`` (nq,) and ``v`` (nv,) of ``robot.model`` plus optional extra states ``x``
(nx,) in a vector space, e.g. CMG gimbal angles [rad]. The dynamics is a callable
``f(t, q, v, x) -> (a (nv,), x_dot (nx,))``, wrapped as a :class:`FunctionPlant` and integrated by
the one RK4 driver :func:`smm_dynamics.sim.engine.run` (RKMK on the configuration manifold, see
there). :func:`closed_loop` builds ``f`` from a robot and a controller evaluated at every stage
(a continuous-time controller; a sampled one is the engine's ``controller`` argument).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import ShapeError, SingularConfiguration
from smm_dynamics.sim import engine
from smm_dynamics.sim.engine import Trajectory

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["Dynamics", "FunctionPlant", "Trajectory", "closed_loop", "rk4_step", "simulate_dynamics"]

#: ``f(t, q, v, x) -> (a, x_dot)``: acceleration (nv,) and extra-state rate (nx,).
Dynamics = Callable[[float, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
#: ``observe(t, q, v, x) -> {name: array}``: quantities recorded at every sample.
Observer = Callable[[float, np.ndarray, np.ndarray, np.ndarray], Mapping[str, Any]]
#: ``stop(t, q, v, x) -> reason or None``: end the run early (e.g. a singularity).
StopRule = Callable[[float, np.ndarray, np.ndarray, np.ndarray], str | None]


class FunctionPlant:
    """A :class:`~smm_dynamics.sim.engine.Plant` from ``f(t, q, v, x) -> (a, x_dot)`` (the input is ignored).

    Args:
        model: Pinocchio model of ``q`` and ``v``.
        f: The dynamics.
        nx: Number of extra states.
    """

    def __init__(self, model: pin.Model, f: Dynamics, nx: int) -> None:
        self.model = model
        self.f = f
        self.nx = nx

    def rhs(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: Any) -> tuple[np.ndarray, np.ndarray]:
        """``f(t, q, v, x)`` as float arrays ``(a (nv,), x_dot (nx,))``."""
        a, xd = self.f(t, q, v, x)
        xd = np.asarray(xd, dtype=float)
        if xd.size != self.nx:
            raise ShapeError("f(t, q, v, x) x_dot", f"({self.nx},)", xd.shape)
        return np.asarray(a, dtype=float), xd.reshape(self.nx)

    def post_step(self, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """No normalisation (``q`` stays on its manifold by construction)."""
        return q, v, x


def rk4_step(
    model: pin.Model, f: Dynamics, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One RK4 step of ``(q, v, x)`` on the configuration manifold (:func:`smm_dynamics.sim.engine.rk4_step`).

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
    x = np.asarray(x, dtype=float)
    return engine.rk4_step(FunctionPlant(model, f, x.size), t, q, v, x, None, dt)


def simulate_dynamics(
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
    """Integrate ``f`` with the engine's fixed-step RK4 from ``t = 0`` to ``duration``.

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
    nx = 0 if x0 is None else int(np.size(x0))
    obs = None if observe is None else (lambda t, q, v, x, _u: observe(t, q, v, x))
    return engine.run(
        FunctionPlant(model, f, nx),
        q0,
        v0,
        x0,
        duration=duration,
        dt=dt,
        record_every=record_every,
        observe=obs,
        stop=stop,
        stop_on=stop_on,
    )


def closed_loop(robot: SpaceManipulator, controller: Any) -> Dynamics:
    """Dynamics of an SMM driven by a controller evaluated at every stage, for :func:`simulate_dynamics`.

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
