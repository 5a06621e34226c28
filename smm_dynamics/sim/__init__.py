"""Simulation: one engine (fixed-step RK4 on the configuration manifold with a ZOH controller), plants, metrics.

* :mod:`smm_dynamics.sim.engine`: the :class:`~smm_dynamics.sim.engine.Plant` protocol and the one
  driver :func:`~smm_dynamics.sim.engine.run`;
* :mod:`smm_dynamics.sim.plants`: the coupled SMM plant (multibody + CMG/VSCMG/wheel cluster + base
  wrench) and the rigid SGCMG satellite;
* :mod:`smm_dynamics.sim.reference`: adaptive ``solve_ivp`` reference runs of the same plants;
* :func:`~smm_dynamics.sim.engine.simulate` ``(plant, x0, *, duration, dt, controller=None,
  control_period=None)`` runs any plant from its stacked initial state ``[q, v, x]`` and returns a
  :class:`~smm_dynamics.result.Result`;
* :class:`~smm_dynamics.sim.engine.RunOptions` groups what a run records and when it stops
  (``u0``, ``record_every``, ``observe``, ``stop``, ``stop_on``, ``control_at_end``);
* ``simulate_dynamics(model, f, q0, v0, duration=..., dt=...)`` integrates any dynamics
  ``f(t, q, v, x) -> (a, x_dot)`` through the engine; :func:`closed_loop` builds ``f`` from a robot
  and a controller of :mod:`smm_dynamics.control`;
* :mod:`smm_dynamics.sim.metrics`: the integral metrics of Titus 1998, Eqs. 228-230.
"""

from smm_dynamics.sim.engine import Plant, RunOptions, run, simulate
from smm_dynamics.sim.integrate import Dynamics, Trajectory, closed_loop, rk4_step, simulate_dynamics
from smm_dynamics.sim.metrics import integral_norm, path_metric, settling_time, torque_metric

__all__ = [
    "Dynamics",
    "Plant",
    "RunOptions",
    "Trajectory",
    "closed_loop",
    "integral_norm",
    "path_metric",
    "rk4_step",
    "run",
    "settling_time",
    "simulate",
    "simulate_dynamics",
    "torque_metric",
]
