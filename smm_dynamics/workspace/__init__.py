"""Workspace maps of satellite-mounted manipulators: reachable workspace, PDW and PIW (Titus 1998, Sec. 4).

``smm.workspace_map(robot, ...)`` returns a :class:`WorkspaceMap`; see
``docs/workspace.md``. Submodules: ``core`` (the map), ``options`` (:class:`MapOptions`), ``measure`` (the one
``sigma_min`` and ``MODES``, shared with :mod:`smm_dynamics.singularity`), ``kinematics``
(the toolkit's Pinocchio-based Jacobians and radii on stacks of arm samples), ``sampling`` (grids, Sobol),
``singular`` (singular set and radius intervals), ``refine`` (numerical kernels:
root finding, Newton, polishing, tracing), ``intervals`` (sets of radii), ``parallel``
(chunks on processes or Dask), ``result`` (the record).
"""

from smm_dynamics.workspace.core import MAP_MODES, MODES, workspace_map
from smm_dynamics.workspace.options import MapOptions
from smm_dynamics.workspace.result import WorkspaceMap

__all__ = ["MAP_MODES", "MODES", "MapOptions", "WorkspaceMap", "workspace_map"]
