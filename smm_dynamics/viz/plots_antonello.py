"""Figures of the Antonello et al. 2019 lemniscate runs (kind ``antonello2019``).

``Result.plot`` reaches :func:`plot_antonello` through :mod:`smm_dynamics.viz.figures`.
matplotlib (Agg) is imported when a figure is drawn; files are written atomically through
:func:`smm_dynamics._io.save_figure`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics import _io

if TYPE_CHECKING:
    from smm_dynamics.result import Result

__all__ = ["plot_antonello", "plot_run"]


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - matplotlib is a declared dependency
        raise ImportError("plots need matplotlib: pip install matplotlib") from exc
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _thruster_figure(plt: Any, t: np.ndarray, thrust: np.ndarray) -> Any:
    """The PWM firing sequence: one row per jet, filled where its force is on."""
    fig, ax = plt.subplots(figsize=(7, 4))
    on = thrust > 0
    for i in range(on.shape[1]):
        ax.fill_between(t, i, i + 0.8 * on[:, i], step="post", lw=0)
    ax.set(xlabel="t [s]", ylabel="thruster", yticks=np.arange(on.shape[1]) + 0.4)
    ax.set_yticklabels([str(i + 1) for i in range(on.shape[1])])
    return fig


def plot_antonello(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """Antonello et al. 2019-style figures (Figs. 5, 7, 9) of a run as PNG files in ``directory``.

    ``joints.png`` (joint angles [rad] and torques [N m]), ``base.png`` (attitude error [deg] and
    position error [cm], inertial axes), ``tracking.png`` (end-effector error [mm] and the desired
    vs actual path in the inertial x-y plane [m]) and, when a jet fired, ``thrusters.png`` (the
    PWM firing sequence).

    Returns:
        The paths written.
    """
    plt = _pyplot()
    d = Path(directory)
    t, out = result.t, []

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        out.append(_io.save_figure(fig, d / name, dpi=110))
        plt.close(fig)

    fig, ax = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ax[0].plot(t, result["q"][:, 7:])
    ax[0].set_ylabel("joint angle [rad]")
    ax[1].plot(t, result["tau_arm"])
    ax[1].set(xlabel="t [s]", ylabel="joint torque [N m]")
    ax[0].set_title(result.name)
    save(fig, "joints.png")
    fig, ax = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ax[0].plot(t, np.degrees(result["base_attitude_error"]))
    ax[0].set_ylabel("base attitude error [deg]")
    ax[1].plot(t, 100 * result["base_position_error"], label=["x", "y", "z"])
    ax[1].set(xlabel="t [s]", ylabel="base position error [cm]")
    ax[1].legend()
    save(fig, "base.png")
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(t, 1000 * np.linalg.norm(result["ee_position"] - result["ee_desired"], axis=1))
    ax[0].set(xlabel="t [s]", ylabel="end-effector error [mm]")
    ax[1].plot(result["ee_desired"][:, 0], result["ee_desired"][:, 1], label="desired")
    ax[1].plot(result["ee_position"][:, 0], result["ee_position"][:, 1], "--", label="actual")
    ax[1].set(xlabel="x [m]", ylabel="y [m]", aspect="equal")
    ax[1].legend()
    save(fig, "tracking.png")
    if np.any(result["thrust"]):
        save(_thruster_figure(plt, t, result["thrust"]), "thrusters.png")
    return out


def plot_run(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """Every figure of an Antonello et al. run: :func:`plot_antonello`'s and the device figures.

    The device figures (:func:`smm_dynamics.viz.plots_antonello_devices.plot_devices`) are
    ``gimbals.png`` (gimbal angles [deg] and rates [deg/s]), ``wheels.png`` (wheel speeds [rpm] and
    torques [N m]), ``velocity_error.png`` (end-effector velocity error [mm/s]) and ``path3d.png``
    (desired vs actual end-effector path in 3-D, inertial axes [m]).

    Args:
        result: A run of an ``antonello2019-lemniscate-*`` scenario (kind ``"antonello2019"``).
        directory: Output directory (created if missing).

    Returns:
        The paths written, :func:`plot_antonello`'s first.
    """
    from smm_dynamics.viz.plots_antonello_devices import plot_devices

    return plot_antonello(result, directory) + plot_devices(result, directory)
