"""Visualisation: matplotlib figures of results (``plots_*``) and meshcat scenes (the rest).

The meshcat API (meshcat is imported in this package only, when first used):

* ``scene(robot)``: draw an SMM (:mod:`~smm_dynamics.viz.scenegraph`);
* ``play(scene, result)``: animate a :class:`~smm_dynamics.result.Result` in it
  (:mod:`~smm_dynamics.viz.playback`);
* ``overlay_map(scene, workspace_map)``: PDW / PIW around the system CoM (:mod:`~smm_dynamics.viz.overlay`);
* ``save_animation(result, path)``: a self-contained animated HTML page, no server needed.

See ``docs/viewer.md``. ``plots_cmg`` imports matplotlib (Agg backend) only when a figure is drawn.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["overlay_map", "play", "save_animation", "scene"]

_LAZY = {
    "scene": "smm_dynamics.viz.scenegraph",
    "play": "smm_dynamics.viz.playback",
    "save_animation": "smm_dynamics.viz.playback",
    "overlay_map": "smm_dynamics.viz.overlay",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'smm_dynamics.viz' has no attribute {name!r}")
