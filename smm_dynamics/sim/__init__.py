"""Simulation: RK4 on the configuration manifold, closed loops and run metrics.

``simulate(model, f, q0, v0, duration=..., dt=...)`` integrates any dynamics
``f(t, q, v, x) -> (a, x_dot)`` (Pinocchio's ``q``, ``v`` plus extra states ``x``);
:func:`closed_loop` builds ``f`` from a robot and a controller of :mod:`smm_dynamics.control`;
:mod:`smm_dynamics.sim.metrics` holds the integral metrics of Titus 1998, Eqs. 228-230.
"""

from smm_dynamics.sim.integrate import Dynamics, Trajectory, closed_loop, rk4_step, simulate
from smm_dynamics.sim.metrics import integral_norm, path_metric, settling_time, torque_metric

__all__ = [
    "Dynamics",
    "Trajectory",
    "closed_loop",
    "integral_norm",
    "path_metric",
    "rk4_step",
    "settling_time",
    "simulate",
    "torque_metric",
]
