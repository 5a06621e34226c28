"""``MapOptions``: what a workspace map samples and where it runs, in one frozen record.

:func:`~smm_dynamics.workspace.workspace_map` takes the robot, an optional
:class:`MapOptions` and keyword shorthands for its fields:

    workspace_map(robot)                                   # the defaults
    workspace_map(robot, samples=10**6, workers=2)         # = MapOptions(samples=10**6, workers=2)
    workspace_map(robot, opts, progress=False)             # = dataclasses.replace(opts, progress=False)

so the common call stays one line, while a set of options (the command line's flags,
a benchmark's case) is one value that can be built once, compared and reused.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.workspace.arms import Held

__all__ = ["DEFAULT_RESOLUTION", "MapOptions", "with_changes"]

#: Default grid resolution (points per axis).
DEFAULT_RESOLUTION = 181


@dataclass(frozen=True)
class MapOptions:
    """Options of :func:`~smm_dynamics.workspace.workspace_map` (each checked there, before any work).

    Attributes:
        resolution: Grid points per arm coordinate (models with up to three arm
            coordinates); beyond, the scrambled Sobol set has ``resolution ** 3`` samples.
        samples: Force a Sobol design with this many samples (None: as ``resolution`` says).
        mode: ``"free-floating"``: singularities of the Generalized Jacobian
            (both momenta zero); ``"attitude-controlled"``: of the
            attitude-controlled Jacobian ``[omega_B, theta_dot]`` (linear momentum
            zero), whose singular set is isolated configurations (no 2-D PDW).
        joint_limits: ``{joint name: (lower, upper)}`` [rad or m] restricting
            mapped arm joints; others keep the model's limits (unlimited revolute
            joints: a full turn; prismatic joints: their URDF limits).
        ee_frame: End effector whose arm is mapped; None: ``robot.ee_frame`` (the first).
        held: Positions of the other arms' joints [rad or m]: ``{joint name: value}``
            (the rest neutral) or a full configuration q (nq,); None: the neutral configuration.
        workers: Local worker processes; None = all cores, 1 = this process.
        scheduler: A Dask scheduler address or ``dask.distributed.Client``; the
            same chunks then run on that cluster.
        progress: Show a progress bar on stderr for runs longer than 2 s.
        memory_budget: Memory the sample arrays may take [bytes]; None:
            ``$SMM_MEMORY_BUDGET`` or half the memory available.
    """

    resolution: int = DEFAULT_RESOLUTION
    samples: int | None = None
    mode: str = "free-floating"
    joint_limits: Mapping[str, Any] | None = None
    ee_frame: str | None = None
    held: Held = None
    workers: int | None = None
    scheduler: Any = None
    progress: bool = True
    memory_budget: float | None = None


_FIELDS = tuple(f.name for f in dataclasses.fields(MapOptions))


def with_changes(options: MapOptions | None, changes: Mapping[str, Any]) -> MapOptions:
    """``options`` (default :class:`MapOptions`) with the fields named in ``changes`` replaced.

    Raises:
        InvalidParameter: ``options`` is not a MapOptions, or a key of ``changes`` names no field.
    """
    if options is None:
        options = MapOptions()
    elif not isinstance(options, MapOptions):
        raise InvalidParameter("options", options, "must be a MapOptions (or None for the defaults)")
    for key in changes:
        if key not in _FIELDS:
            raise InvalidParameter(
                key, changes[key], f"is not a workspace_map option; expected one of {', '.join(_FIELDS)}"
            )
    return dataclasses.replace(options, **changes) if changes else options
