"""The figure writer of every :class:`~smm_dynamics.result.Result` kind, chosen by ``result.kind``.

:data:`FIGURES` is a plain table ``kind -> "module:function"``; the module is imported by name
only when a figure of its kind is drawn, so neither :mod:`smm_dynamics.result` (at the bottom of
the package) nor the scenario modules import any plotting code, and matplotlib is imported only
by the writer that runs. One module per figure family:

- :mod:`smm_dynamics.viz.plots_cmg`: ``cmg_satellite`` (Valk et al. 2018, Figs. 4-7) and
  ``cmg_fall`` (Berry et al. 2016, Fig. 5);
- :mod:`smm_dynamics.viz.plots_titus`: ``titus_rmrc`` (Titus 1998, Ch. 5) and ``titus_cmg``
  (Titus 1998, Ch. 6);
- :mod:`smm_dynamics.viz.plots_antonello`: ``antonello2019`` (Antonello et al. 2019, Figs. 5, 7, 9);
- :mod:`smm_dynamics.viz.plots_antonello_station`: ``antonello2019_station`` (the trigger's limit cycle);
- :mod:`smm_dynamics.viz.plots_simulation`: ``simulation`` and ``smm_control``, the generic runs
  of :func:`smm_dynamics.sim.simulate` and :meth:`smm_dynamics.sim.engine.Trajectory.to_result`.

A writer is ``writer(result, directory) -> list[Path]``: it writes PNG files into ``directory``
(created if missing) atomically through :func:`smm_dynamics._io.save_figure` and returns their
paths. A new family is one module under ``viz/`` and one line here.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from smm_dynamics.exceptions import InvalidParameter

if TYPE_CHECKING:
    from smm_dynamics.result import Result

__all__ = ["ARRAYS", "FIGURES", "UnknownFigureKind", "kinds", "plot", "writer"]

#: Figure writer of each ``Result.kind``, as ``"module:function"`` (imported when first used).
FIGURES: dict[str, str] = {
    "antonello2019": "smm_dynamics.viz.plots_antonello:plot_run",
    "antonello2019_station": "smm_dynamics.viz.plots_antonello_station:plot_station",
    "cmg_fall": "smm_dynamics.viz.plots_cmg:plot_fall",
    "cmg_satellite": "smm_dynamics.viz.plots_cmg:plot_satellite",
    "simulation": "smm_dynamics.viz.plots_simulation:plot_simulation",
    "smm_control": "smm_dynamics.viz.plots_simulation:plot_simulation",
    "titus_cmg": "smm_dynamics.viz.plots_titus:plot_cmg",
    "titus_rmrc": "smm_dynamics.viz.plots_titus:plot_rmrc",
}

#: Arrays each writer reads (beyond ``t``); :func:`plot` checks them before drawing anything.
ARRAYS: dict[str, tuple[str, ...]] = {
    "antonello2019": (
        "q", "tau_arm", "base_attitude_error", "base_position_error", "ee_position", "ee_desired", "thrust",
        "gamma", "gamma_dot", "gamma_dot_c", "wheel_speed", "wheel_torque", "gimbal_torque", "ee_velocity",
        "ee_velocity_desired", "joint_error",
    ),
    "antonello2019_station": ("attitude_error", "trigger", "thrust"),
    "cmg_fall": ("M", "M_ref", "theta", "gamma", "gamma_dot", "gamma_dot_c", "u", "p"),
    "cmg_satellite": ("M_int", "M_ref", "gamma", "gamma_dot", "gamma_dot_c", "attitude_mrp", "omega"),
    "simulation": (),
    "smm_control": (),
    "titus_cmg": ("d", "r", "r_d", "k1", "k2", "c"),
    "titus_rmrc": ("r", "r_d", "tau", "base_torque"),
}  # fmt: skip

Writer = Callable[["Result", "str | os.PathLike[str]"], list[Path]]


class UnknownFigureKind(InvalidParameter):
    """A result whose ``kind`` has no figure writer in :data:`FIGURES`.

    Attributes:
        kind: The kind asked for.
        available: The kinds that have figures, sorted.
    """

    def __init__(self, kind: str, available: list[str]) -> None:
        self.kind = kind
        self.available = available
        what = "has no kind" if not kind else "has no figure writer"
        super().__init__("result.kind", kind, f"{what}; known kinds: {', '.join(available)}")


def kinds() -> list[str]:
    """The result kinds that have figures, sorted."""
    return sorted(FIGURES)


def writer(kind: str) -> Writer:
    """The figure writer of results of ``kind`` (its module is imported here).

    Args:
        kind: A ``Result.kind``, one of :func:`kinds`.

    Returns:
        ``writer(result, directory) -> list[Path]``.

    Raises:
        UnknownFigureKind: ``kind`` is not in :data:`FIGURES`.
    """
    target = FIGURES.get(kind)
    if target is None:
        raise UnknownFigureKind(kind, kinds())
    module, function = target.split(":")
    return getattr(importlib.import_module(module), function)


def plot(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """Write the PNG figures of ``result`` into ``directory`` with the writer of its kind.

    Args:
        result: A run; ``result.kind`` selects the writer.
        directory: Destination folder (created if missing).

    Returns:
        The paths written.

    Raises:
        UnknownFigureKind: ``result.kind`` has no figure writer (the message lists the known kinds).
        InvalidParameter: the result has no samples, or lacks an array its writer reads
            (:data:`ARRAYS`); nothing is written then.
    """
    draw = writer(result.kind)
    where = result.name or result.kind
    if result.t.shape[0] == 0:
        raise InvalidParameter("result", where, "has no samples to draw")
    missing = [key for key in ARRAYS.get(result.kind, ()) if key not in result]
    if missing:
        raise InvalidParameter(
            "result", where, f"a {result.kind!r} result needs the arrays {', '.join(missing)}; it has {result.names}"
        )
    return list(draw(result, Path(directory)))
