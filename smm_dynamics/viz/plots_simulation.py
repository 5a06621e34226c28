"""Figures of generic engine runs (kinds ``simulation`` and ``smm_control``).

:func:`smm_dynamics.sim.simulate` returns a result of kind ``simulation`` and
:meth:`smm_dynamics.sim.engine.Trajectory.to_result` one of kind ``smm_control`` unless told
otherwise; both hold the Pinocchio configuration ``q (T, nq)``, velocity ``v (T, nv)`` and the
plant's vector states ``x (T, nx)``. ``Result.plot`` reaches :func:`plot_simulation` through
:mod:`smm_dynamics.viz.figures`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from smm_dynamics import _io
from smm_dynamics.exceptions import InvalidParameter

if TYPE_CHECKING:
    from smm_dynamics.result import Result

__all__ = ["plot_simulation"]

_PANELS = (
    ("q", "configuration q\n[m, quaternion, rad]"),
    ("v", "velocity v\n[m/s, rad/s]"),
    ("x", "plant states x"),
)


def plot_simulation(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """``states.png``: one panel per non-empty state array (``q``, ``v``, ``x``) against time [s].

    Args:
        result: A run with at least one of the arrays ``q``, ``v``, ``x`` of shape ``(T, n)``, ``n > 0``.
        directory: Destination folder (created if missing).

    Returns:
        The one path written.

    Raises:
        InvalidParameter: the result holds none of ``q``, ``v``, ``x`` (or only empty ones).
    """
    panels = [(key, label) for key, label in _PANELS if key in result and np.size(result[key]) > 0]
    if not panels:
        raise InvalidParameter("result", result.name or result.kind, "has no non-empty q, v or x array to draw")
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.4 * len(panels) + 0.6), sharex=True, squeeze=False)
    for ax, (key, label) in zip(axes[:, 0], panels, strict=True):
        ax.plot(result.t, np.asarray(result[key]).reshape(result.t.shape[0], -1), lw=1.0)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(result.name or result.kind)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    path = _io.save_figure(fig, Path(directory) / "states.png", dpi=110)
    plt.close(fig)
    return [path]
