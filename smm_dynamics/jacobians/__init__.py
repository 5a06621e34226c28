"""Momentum-constrained Jacobians, task priority and reduced dynamics (Titus 1998, Secs. 4, 5.3.2, App. B).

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
from smm_dynamics.jacobians.derivatives import (
    generalized_jacobian_derivative,
    generalized_jacobian_dot,
    sigma_min_derivative,
)
from smm_dynamics.jacobians.reduced import (
    ReducedDynamics,
    attitude_controlled_reduced_dynamics,
    reduced_dynamics,
)
from smm_dynamics.jacobians.task_priority import (
    TaskPriority,
    TaskPriorityRates,
    sr_inverse,
    task_priority,
    task_priority_normaliser,
    task_priority_rates,
)
from smm_dynamics.momentum import free_floating_velocity

__all__ = [
    "TASKS",
    "ReducedDynamics",
    "TaskPriority",
    "TaskPriorityRates",
    "attitude_controlled_jacobian",
    "attitude_controlled_reduced_dynamics",
    "base_controlled_jacobian",
    "free_floating_velocity",
    "generalized_jacobian",
    "generalized_jacobian_derivative",
    "generalized_jacobian_dot",
    "reduced_dynamics",
    "sigma_min_derivative",
    "sr_inverse",
    "task_priority",
    "task_priority_normaliser",
    "task_priority_rates",
    "task_rows",
]
