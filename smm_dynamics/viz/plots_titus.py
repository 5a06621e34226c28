"""Figures of the Titus 1998 scenario results (kinds ``titus_rmrc`` and ``titus_cmg``).

``plot_rmrc`` draws the Chapter 5 runs (RMRC controllers on ``titus_rr``), ``plot_cmg`` the
Chapter 6 runs (``titus_elbow`` with its CMG triad); ``plot_result`` dispatches between them on
``result.kind``. ``Result.plot`` reaches them through :mod:`smm_dynamics.viz.figures`.
matplotlib (Agg) is imported when a figure is drawn; files are written atomically through
:func:`smm_dynamics._io.save_figure`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics import _io
from smm_dynamics.exceptions import InvalidParameter

if TYPE_CHECKING:
    from smm_dynamics.result import Result

__all__ = ["plot_cmg", "plot_result", "plot_rmrc"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save_all(plt: Any, figs: list[tuple[str, Any]], directory: str | os.PathLike[str]) -> list[Path]:
    out = []
    for fname, fig in figs:
        fig.tight_layout()
        out.append(_io.save_figure(fig, Path(directory) / fname, dpi=110))
        plt.close(fig)
    return out


def plot_rmrc(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """PNG figures of a ``titus_rmrc`` result (Titus 1998, Ch. 5) in ``directory``.

    ``path.png`` (end-effector path in the inertial x-y plane [m], Figs. 22, 26, 28, 32; for the
    App. D.2 run the plan's path and the line A-D, Figs. 28, 30),
    ``error.png`` (distance to the reference [m], Fig. 20), ``torque.png`` (total and base
    torque magnitude [N m], Figs. 21, 33-34).

    Returns:
        The three paths written.
    """
    plt = _pyplot()
    t = result.t
    figs: list[tuple[str, Any]] = []
    fig, ax = plt.subplots(figsize=(5, 5))
    ideal = np.vstack([result.r[:1], result.r_d])  # a step: the segment from the start to the target
    planned = "plan_z" in result  # App. D.2: the reference is the bidirectional plan's path
    ax.plot(ideal[:, 0], ideal[:, 1], "k--", label="bidirectional plan (Eq. 360)" if planned else "reference")
    if planned:
        line = np.array([result.r_d[0], result.parameters["target"]], dtype=float)
        ax.plot(line[:, 0], line[:, 1], "g:", label="line A-D (Fig. 30)")
    ax.plot(result.r[:, 0], result.r[:, 1], label="end-effector")
    ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal", title=result.name)
    ax.legend()
    figs.append(("path.png", fig))
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(t, np.linalg.norm(result.r - result.r_d, axis=1))
    ax.set(xlabel="t [s]", ylabel="|r_d - r| [m]", title=result.name)
    figs.append(("error.png", fig))
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(t, np.linalg.norm(np.concatenate([result.tau, result.base_torque], axis=1), axis=1), label="total")
    ax.plot(t, np.linalg.norm(result.base_torque, axis=1), label="base")
    ax.set(xlabel="t [s]", ylabel="torque magnitude [N m]", title=result.name)
    ax.legend()
    figs.append(("torque.png", fig))
    return _save_all(plt, figs, directory)


def plot_cmg(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """PNG figures of a ``titus_cmg`` result (Titus 1998, Ch. 6) in ``directory``.

    ``det_D.png`` (``|det D(gamma)|``, Figs. 45, 47, 51), ``end_effector.png`` (end-effector
    coordinates [m] with the reference dotted, Figs. 46, 48, 50), ``scale_factors.png`` (``k1``,
    ``k2``, ``c``).

    Returns:
        The three paths written.
    """
    plt = _pyplot()
    t = result.t
    figs: list[tuple[str, Any]] = []
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(t, result.d)
    ax.set(xlabel="t [s]", ylabel="|det D(gamma)|", ylim=(0, 1.05), title=result.name)
    figs.append(("det_D.png", fig))
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for i, axis in enumerate("xyz"):
        ax.plot(t, result.r[:, i], label=axis)
        ax.plot(t, result.r_d[:, i], "k:", lw=0.8)
    ax.set(xlabel="t [s]", ylabel="end-effector [m]", title=result.name)
    ax.legend()
    figs.append(("end_effector.png", fig))
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for key in ("k1", "k2", "c"):
        ax.plot(t, result[key], label=key)
    ax.set(xlabel="t [s]", ylabel="scale factor / measure", title=result.name)
    ax.legend()
    figs.append(("scale_factors.png", fig))
    return _save_all(plt, figs, directory)


def plot_result(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """PNG figures of a ``titus_rmrc`` or ``titus_cmg`` result (:func:`plot_rmrc`, :func:`plot_cmg`).

    Raises:
        InvalidParameter: another kind of result.
    """
    if result.kind == "titus_rmrc":
        return plot_rmrc(result, directory)
    if result.kind == "titus_cmg":
        return plot_cmg(result, directory)
    raise InvalidParameter("result.kind", result.kind, "expected 'titus_rmrc' or 'titus_cmg'")
