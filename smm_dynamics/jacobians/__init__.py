"""Momentum-constrained Jacobians, task priority and reduced dynamics (seed 002 Secs. 4, 5.3.2, App. B).

``smm.generalized_jacobian`` (free-floating, both momenta zero),
``smm.attitude_controlled_jacobian`` (linear momentum only),
``smm.base_controlled_jacobian`` (no constraint), ``smm.jacobians.task_priority``
and ``smm.reduced_dynamics``. Conventions: ``docs/jacobians.md``.
"""

from smm_dynamics.jacobians._core import (
    TASKS,
    attitude_controlled_jacobian,
    base_controlled_jacobian,
    generalized_jacobian,
    task_rows,
)

__all__ = [
    "TASKS",
    "attitude_controlled_jacobian",
    "base_controlled_jacobian",
    "generalized_jacobian",
    "task_rows",
]
