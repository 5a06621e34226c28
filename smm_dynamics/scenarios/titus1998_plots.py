"""Figures of the Titus 1998 scenario results (kinds ``titus_rmrc`` and ``titus_cmg``).

matplotlib (Agg) is imported when a figure is drawn; files are written atomically through
:func:`smm_dynamics._io.save_figure`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.result import Result

__all__ = ["plot_result"]


def plot_result(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """PNG figures of a ``titus_rmrc`` or ``titus_cmg`` result, written atomically through ``_io``.

    ``titus_rmrc``: ``path.png`` (end-effector path in the plane, Figs. 22, 26, 28, 32),
    ``error.png`` (distance to the reference, Fig. 20), ``torque.png`` (Figs. 21, 33-34).
    ``titus_cmg``: ``det_D.png`` (Figs. 45, 47, 51), ``end_effector.png`` (Figs. 46, 48, 50),
    ``scale_factors.png`` (``k1``, ``k2``, ``c``).

    Raises:
        InvalidParameter: another kind of result.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from smm_dynamics import _io

    d = Path(directory)
    t = result.t
    figs: list[tuple[str, Any]] = []
    if result.kind == "titus_rmrc":
        fig, ax = plt.subplots(figsize=(5, 5))
        ideal = np.vstack([result.r[:1], result.r_d])  # a step: the segment from the start to the target
        ax.plot(ideal[:, 0], ideal[:, 1], "k--", label="reference")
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
    elif result.kind == "titus_cmg":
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
    else:
        raise InvalidParameter("result.kind", result.kind, "expected 'titus_rmrc' or 'titus_cmg'")
    out = []
    for fname, fig in figs:
        fig.tight_layout()
        out.append(_io.save_figure(fig, d / fname, dpi=110))
        plt.close(fig)
    return out
