"""Thin wrappers of the engine (:mod:`smm_dynamics.sim.engine`) for dynamics given as a function.

State: Pinocchio's ``q`` (nq,) and ``v`` (nv,) of ``robot.model`` plus optional extra states ``x``
(nx,) in a vector space, e.g. CMG gimbal angles [rad]. The dynamics is a callable
``f(t, q, v, x) -> (a (nv,), x_dot (nx,))``, wrapped as a :class:`FunctionPlant` and integrated by
the one RK4 driver :func:`smm_dynamics.sim.engine.run` (RKMK on the configuration manifold, see
there). :func:`closed_loop` builds ``f`` from a robot and a controller evaluated at every stage
(a continuous-time controller; a sampled one is the engine's ``controller`` argument).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.sim import engine
from smm_dynamics.sim.engine import Trajectory

_DEFAULT = engine.RunOptions()

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["Dynamics", "FunctionPlant", "Trajectory", "closed_loop", "rk4_step", "simulate_dynamics"]

#: ``f(t, q, v, x) -> (a, x_dot)``: acceleration (nv,) and extra-state rate (nx,).
Dynamics = Callable[[float, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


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
    q0: npt.ArrayLike,
    v0: npt.ArrayLike,
    *,
    duration: float,
    dt: float,
    x0: npt.ArrayLike | None = None,
    options: engine.RunOptions = _DEFAULT,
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
        options: :class:`~smm_dynamics.sim.engine.RunOptions`: ``record_every``, ``observe`` (called
            as ``observe(t, q, v, x, None)`` at every kept sample: there is no input), ``stop``,
            ``stop_on`` (by default a singular matrix or a diverging step ends the run with the last
            good state and the error as :attr:`Trajectory.stop_reason`). ``u0`` must stay ``None``:
            ``f`` takes no input.

    Returns:
        The :class:`Trajectory`.

    Raises:
        ShapeError: ``q0``, ``v0`` of the wrong length.
        InvalidParameter: non-positive ``duration`` or ``dt``, non-finite states, or ``options.u0`` set.
    """
    if isinstance(options, engine.RunOptions) and options.u0 is not None:
        raise InvalidParameter("options.u0", type(options.u0).__name__, "simulate_dynamics has no input (f ignores it)")
    nx = 0 if x0 is None else int(np.size(x0))
    return engine.run(FunctionPlant(model, f, nx), q0, v0, x0, duration=duration, dt=dt, options=options)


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
