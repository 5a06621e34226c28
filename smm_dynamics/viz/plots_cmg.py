"""Paper-style figures of CMG scenario results (matplotlib, Agg backend, imported lazily).

One writer per kind (``Result.plot`` reaches them through :mod:`smm_dynamics.viz.figures`);
``plot_result(result, directory)`` dispatches between the two on ``result.kind``:

- ``"cmg_satellite"`` (Valk et al. 2018, Figs. 4-7): internal moment vs reference; gimbal angles; gimbal
  rates with the commanded rates; singularity measures (manipulability, tracking index, gimbal
  potential); attitude error and body rate.
- ``"cmg_fall"`` (Berry et al. 2016, Fig. 5): moments in person axes; lean angle; gimbal angles and rates;
  motor torques and powers with their bounds; ``delta_sat`` and ``delta_uns``.

Every file is written atomically through :func:`smm_dynamics._io.save_figure`.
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

__all__ = ["PLOTS", "plot_fall", "plot_result", "plot_satellite"]


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - matplotlib is a declared dependency
        raise ImportError("plots need matplotlib: pip install matplotlib") from exc
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.tight_layout()
    out = _io.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return out


def _title(result: Result) -> str:
    return result.name or result.kind


def _plot_gimbals(plt: Any, result: Result, d: Path, command_label: str) -> Path:
    """``gimbals.png``: gimbal angles [deg] over gimbal rates [rad/s] with the commanded rates dotted."""
    t = result.t
    n = result["gamma"].shape[1]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.4), sharex=True)
    for i in range(n):
        c = f"C{i}"
        a1.plot(t, np.degrees(result["gamma"][:, i]), color=c, label=f"$\\gamma_{i + 1}$")
        a2.plot(t, result["gamma_dot"][:, i], color=c, label=f"$\\dot\\gamma_{i + 1}$")
        a2.plot(t, result["gamma_dot_c"][:, i], color=c, ls=":", lw=0.9)
    a1.set_ylabel("gimbal angle [deg]")
    a2.set_ylabel("gimbal rate [rad/s]")
    a2.set_xlabel("t [s]")
    a1.set_title(f"{_title(result)}: gimbals (dotted: {command_label})")
    for a in (a1, a2):
        a.legend(loc="best", fontsize=8, ncol=n)
        a.grid(alpha=0.3)
    return _save(plt, fig, d / "gimbals.png")


def _plot_measures(plt: Any, result: Result, d: Path, items: tuple[tuple[str, str], ...]) -> Path:
    """``measures.png``: the dimensionless singularity measures ``items`` (array key, label) on [0, 1]."""
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for key, lbl in items:
        if key in result:
            ax.plot(result.t, result[key], label=lbl)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("t [s]")
    ax.set_title(f"{_title(result)}: singularity measures")
    if ax.get_legend_handles_labels()[0]:  # a result may hold none of them (the axes stay empty)
        ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(plt, fig, d / "measures.png")


def plot_satellite(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """Figures of a ``cmg_satellite`` run (Valk et al. 2018, Figs. 4-7) as PNG files in ``directory``.

    ``moments.png`` (internal moment [N m] vs reference, body axes), ``gimbals.png`` (angles [deg],
    rates [rad/s]), ``measures.png`` (manipulability, tracking index, gimbal potential) and
    ``attitude.png`` (MRP principal angle [deg], body rate [deg/s]).

    Returns:
        The four paths written.
    """
    plt = _pyplot()
    d = Path(directory)
    t = result.t
    out: list[Path] = []
    axes_lbl = ("x", "y", "z")
    colors = ("C0", "C1", "C2", "C3")

    fig, ax = plt.subplots(figsize=(7, 3.6))
    for i in range(3):
        ax.plot(t, result["M_int"][:, i], color=colors[i], label=f"$M_{{int,{axes_lbl[i]}}}$")
        ax.plot(t, result["M_ref"][:, i], color=colors[i], ls="--", lw=0.9)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("moment [N m]")
    ax.set_title(f"{_title(result)}: internal moment (dashed: reference)")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    out.append(_save(plt, fig, d / "moments.png"))

    out.append(_plot_gimbals(plt, result, d, "commanded rates"))

    measures = (
        ("manipulability", "$\\delta_{man}$"),
        ("tracking_index", "$\\delta_{track}$"),
        ("total_gimbal_potential", "$\\delta_{pot}$"),
    )
    out.append(_plot_measures(plt, result, d, measures))

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.4), sharex=True)
    angle = np.degrees(4.0 * np.arctan(np.linalg.norm(result["attitude_mrp"], axis=1)))
    a1.plot(t, angle, color="k")
    a1.set_ylabel("$|\\rho|$ principal angle [deg]")
    a1.set_title(f"{_title(result)}: attitude")
    for i in range(3):
        a2.plot(t, np.degrees(result["omega"][:, i]), label=f"$\\omega_{axes_lbl[i]}$")
    a2.set_ylabel("body rate [deg/s]")
    a2.set_xlabel("t [s]")
    a2.legend(loc="best", fontsize=8)
    for a in (a1, a2):
        a.grid(alpha=0.3)
    out.append(_save(plt, fig, d / "attitude.png"))
    return out


def plot_fall(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """Figures of a ``cmg_fall`` run (Berry et al. 2016, Fig. 5) as PNG files in ``directory``.

    ``moments.png`` (moments on the array [N m], person axes, and the lean angle [deg]),
    ``gimbals.png``, ``motors.png`` (motor torques [N m] and powers [W] with their bounds) and
    ``measures.png`` (``delta_sat``, ``delta_uns``).

    Returns:
        The four paths written.
    """
    plt = _pyplot()
    d = Path(directory)
    t = result.t
    out: list[Path] = []
    lbl = ("u", "v", "w")

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.4), sharex=True)
    for i in range(3):
        a1.plot(t, result["M"][:, i], color=f"C{i}", label=f"$M_{lbl[i]}$")
        a1.plot(t, result["M_ref"][:, i], color=f"C{i}", ls="--", lw=0.9)
    a1.set_ylabel("moment on array [N m]")
    a1.set_title(f"{_title(result)}: moments (dashed: reference)")
    a1.legend(loc="best", fontsize=8)
    a2.plot(t, np.degrees(result["theta"][:, 1]), color="k", label="$\\theta_2$ (lean)")
    a2.set_ylabel("Euler 3-2-3 $\\theta_2$ [deg]")
    a2.set_xlabel("t [s]")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    out.append(_save(plt, fig, d / "moments.png"))

    out.append(_plot_gimbals(plt, result, d, "reference rates"))

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.4), sharex=True)
    u_max = float(result.metrics.get("u_max_Nm", np.nan))
    p_max = float(result.metrics.get("p_max_W", np.nan))
    for i in range(result["u"].shape[1]):
        a1.plot(t, result["u"][:, i], color=f"C{i}", label=f"$u_{i + 1}$")
        a2.plot(t, result["p"][:, i], color=f"C{i}", label=f"$p_{i + 1}$")
    for a, lim in ((a1, u_max), (a2, p_max)):
        if np.isfinite(lim):
            a.axhline(lim, color="k", ls="--", lw=0.8)
            a.axhline(-lim, color="k", ls="--", lw=0.8)
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=8)
    a1.set_ylabel("motor torque [N m]")
    a2.set_ylabel("motor power [W]")
    a2.set_xlabel("t [s]")
    a1.set_title(f"{_title(result)}: gimbal motors (dashed: bounds)")
    out.append(_save(plt, fig, d / "motors.png"))

    out.append(_plot_measures(plt, result, d, (("delta_sat", "$\\delta_{sat}$"), ("delta_uns", "$\\delta_{uns}$"))))
    return out


#: The writer of each CMG result kind.
PLOTS = {"cmg_satellite": plot_satellite, "cmg_fall": plot_fall}


def plot_result(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """Write the figures of a CMG scenario result as PNG files.

    Args:
        result: A result of kind ``"cmg_satellite"`` or ``"cmg_fall"``.
        directory: Destination folder (created if missing).

    Returns:
        The paths written.

    Raises:
        InvalidParameter: the result's kind has no plotter.
    """
    if result.kind not in PLOTS:
        raise InvalidParameter("result.kind", result.kind, f"no CMG plots for it; known: {', '.join(PLOTS)}")
    return PLOTS[result.kind](result, directory)
