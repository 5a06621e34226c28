"""Figures of a :class:`~smm_dynamics.workspace.WorkspaceMap` (matplotlib, Agg backend, imported lazily).

``plot_workspace_map(wmap, directory)`` writes, atomically through
:func:`smm_dynamics._io.save_figure`:

- ``joint_space.png``: ``log10 sigma_min`` over the first two arm coordinates
  (the minimum over any further coordinates, i.e. the projection of the
  singular set) with the singular configurations found drawn over it, one
  colour per connected piece;
- ``workspace.png``: the inertial workspace about the system CoM as in seed 002
  Figs. 6, 7, 10, 11: the reachable region outlined, the PDW bands shaded,
  isolated singular circles drawn as lines (a cross-section through the CoM for
  spatial models);
- ``radial_profile.png`` (spatial models): ``sigma_min`` of the samples against
  their end-effector radius, with the PDW shells shaded.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from smm_dynamics import _io

__all__ = ["plot_workspace_map"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _label(wmap: Any, i: int) -> str:
    unit = "m" if wmap.joint_types[i] == "prismatic" else "rad"
    return f"{wmap.joint_names[i]} [{unit}]"


def _joint_space(wmap: Any, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    n = len(wmap.joint_names)
    with np.errstate(divide="ignore"):
        if wmap.kind == "grid" and n >= 2:
            s = np.asarray(wmap.sigma_min)
            proj = s.min(axis=tuple(range(2, n))) if n > 2 else s
            img = np.log10(np.maximum(proj, 1e-12))
            a0, a1 = wmap.axes[0], wmap.axes[1]
            m = ax.pcolormesh(a0, a1, img.T, shading="nearest", cmap="viridis")
            fig.colorbar(m, ax=ax, label=r"$\log_{10}\,\sigma_{min}$" + (" (min over other joints)" if n > 2 else ""))
        elif wmap.kind == "grid":
            ax.semilogy(wmap.axes[0], np.maximum(wmap.sigma_min, 1e-12), "k-")
        else:
            X = wmap.samples
            k = min(len(X), 20000)
            sel = np.linspace(0, len(X) - 1, k).astype(int)
            col = np.log10(np.maximum(np.asarray(wmap.sigma_min)[sel], 1e-12))
            m = ax.scatter(X[sel, 0], X[sel, 1] if n > 1 else col, c=col, s=2, cmap="viridis")
            fig.colorbar(m, ax=ax, label=r"$\log_{10}\,\sigma_{min}$ (Sobol samples)")
    S = np.asarray(wmap.singular)
    if len(S):
        if n >= 2:
            ax.scatter(S[:, 0], S[:, 1], c=np.asarray(wmap.singular_component), cmap="tab10", s=4, label="singular")
        else:
            ax.plot(S[:, 0], np.full(len(S), 1e-12), "r|", label="singular")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel(_label(wmap, 0))
    if n >= 2:
        ax.set_ylabel(_label(wmap, 1))
    ax.set_title(f"{wmap.model}: {wmap.mode} Jacobian, smallest singular value")
    fig.tight_layout()
    out = _io.save_figure(fig, path, dpi=120)
    plt.close(fig)
    return out


def _workspace(wmap: Any, path: Path) -> Path:
    plt = _plt()
    from matplotlib.patches import Circle, Wedge

    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    (r0, r1) = wmap.reachable[0]
    ax.add_patch(Wedge((0, 0), r1, 0, 360, width=r1 - r0, facecolor="0.92", edgecolor="k", lw=1.0, label="reachable"))
    first = True
    for a, b in wmap.pdw:
        if b > a:
            ax.add_patch(
                Wedge(
                    (0, 0),
                    b,
                    0,
                    360,
                    width=b - a,
                    facecolor="tab:red",
                    alpha=0.45,
                    edgecolor="tab:red",
                    label="PDW" if first else None,
                )
            )
            first = False
        else:
            ax.add_patch(
                Circle((0, 0), a, fill=False, edgecolor="tab:red", lw=1.2, label="singular circle" if first else None)
            )
            first = False
    ax.plot([0], [0], "k+", ms=10, label="system CoM")
    lim = 1.08 * r1
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x about the CoM [m]")
    ax.set_ylabel("y about the CoM [m]" if wmap.planar else "z about the CoM [m] (section through the CoM)")
    what = "area" if wmap.planar else "volume"
    ax.set_title(f"{wmap.model}: inertial workspace, PDW {what} fraction {wmap.pdw_fraction:.3f}")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    out = _io.save_figure(fig, path, dpi=120)
    plt.close(fig)
    return out


def _radial(wmap: Any, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    r = np.asarray(wmap.radius).ravel()
    s = np.asarray(wmap.sigma_min).ravel()
    k = min(len(r), 30000)
    sel = np.linspace(0, len(r) - 1, k).astype(int)
    ax.semilogy(r[sel], np.maximum(s[sel], 1e-12), ".", ms=1.5, color="0.3", label="samples")
    for i, (a, b) in enumerate(wmap.pdw):
        if b > a:
            ax.axvspan(a, b, color="tab:red", alpha=0.25, label="PDW" if i == 0 else None)
        else:
            ax.axvline(a, color="tab:red", lw=1.0)
    ax.axvline(wmap.reachable[0][1], color="k", lw=0.8, ls="--", label="reachable limit")
    ax.set_xlabel("end-effector distance from the system CoM [m]")
    ax.set_ylabel(r"$\sigma_{min}$")
    ax.set_title(f"{wmap.model}: radial profile")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    out = _io.save_figure(fig, path, dpi=120)
    plt.close(fig)
    return out


def plot_workspace_map(wmap: Any, directory: str | os.PathLike[str]) -> list[Path]:
    """Write the figures of ``wmap`` into ``directory`` (created if missing); returns the files written."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    out = [_joint_space(wmap, d / "joint_space.png"), _workspace(wmap, d / "workspace.png")]
    if not wmap.planar:
        out.append(_radial(wmap, d / "radial_profile.png"))
    return out
