"""Figures of ``antonello2019-station-keeping`` (kind ``antonello2019_station``): the trigger's limit cycle.

``Result.plot`` reaches :func:`plot_station` through :mod:`smm_dynamics.viz.figures`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from smm_dynamics import _io
from smm_dynamics.viz.plots_antonello import _pyplot, _thruster_figure

if TYPE_CHECKING:
    from smm_dynamics.result import Result

__all__ = ["plot_station"]


def plot_station(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """``limit_cycle.png`` and ``thrusters.png`` of a station-keeping run in ``directory``.

    ``limit_cycle.png``: attitude error along each principal axis [mrad] against time with the
    closed-form amplitude (dashed), and the phase plane (error [mrad] against rate [mrad/s]);
    ``thrusters.png``: the firing sequence of the twelve jets.

    Returns:
        The paths written.
    """
    plt = _pyplot()
    d = Path(directory)
    t, th = result.t, 1e3 * result["attitude_error"]
    closed = result.metrics.get("closed_amplitude_mrad", [float("nan")] * 3)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for i in range(3):
        (line,) = ax[0].plot(t, th[:, i], label=f"principal axis {i + 1}")
        if np.isfinite(closed[i]):
            ax[0].axhline(closed[i], ls="--", lw=0.8, color=line.get_color())
            ax[0].axhline(-closed[i], ls="--", lw=0.8, color=line.get_color())
        ax[1].plot(th[:, i], np.gradient(th[:, i], t), lw=0.8)
    ax[0].set(xlabel="t [s]", ylabel="attitude error [mrad]", title=result.name)
    ax[0].legend(fontsize=8)
    ax[1].set(xlabel="attitude error [mrad]", ylabel="rate [mrad/s]")
    fig.tight_layout()
    out = [_io.save_figure(fig, d / "limit_cycle.png", dpi=110)]
    plt.close(fig)
    fig = _thruster_figure(plt, t, result["thrust"])
    fig.tight_layout()
    out.append(_io.save_figure(fig, d / "thrusters.png", dpi=110))
    plt.close(fig)
    return out
