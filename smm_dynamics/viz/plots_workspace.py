"""Figures of a :class:`~smm_dynamics.workspace.WorkspaceMap` (matplotlib, Agg backend, imported lazily).

``plot_workspace_map(wmap, directory)`` writes, atomically through
:func:`smm_dynamics._io.save_figure`:

- ``joint_space.png``: ``log10 sigma_min`` over two arm coordinates,
  minimised over the others (the projection of the singular set; Sobol
  samples: the minimum per cell of a binning), for the pair whose projection
  varies most, periodic axes closed over the full turn, with the singular
  configurations found drawn over it, one colour and radius range per
  connected piece;
- ``workspace.png``: the inertial workspace about the system CoM as in Titus 1998
  Figs. 6, 7, 10, 11: the reachable region outlined, the PDW bands shaded,
  isolated singular circles drawn as lines (a cross-section through the CoM for
  spatial models);
- ``radial_profile.png`` (spatial models): ``sigma_min`` of the samples against
  their end-effector radius, with the PDW shells shaded.
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics import _io

if TYPE_CHECKING:
    from smm_dynamics.workspace.result import WorkspaceMap

__all__ = ["plot_workspace_map"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(plt: Any, fig: Any, path: Path) -> Path:
    """Lay out, write atomically (120 dpi) and close ``fig``; returns ``path``."""
    fig.tight_layout()
    out = _io.save_figure(fig, path, dpi=120)
    plt.close(fig)
    return out


def _label(wmap: WorkspaceMap, i: int) -> str:
    unit = "m" if wmap.joint_types[i] == "prismatic" else "rad"
    return f"{wmap.joint_names[i]} [{unit}]"


def _projection(wmap: WorkspaceMap, pair: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``log10 sigma_min`` over the coordinates ``pair``, minimised over the others: the projected map.

    Grids: the minimum over the other grid axes; a periodic axis holds
    ``[lo, lo + 2 pi)``, so its first line is repeated at ``lo + 2 pi`` and the
    image spans the whole turn. Sobol designs: the minimum over the samples in
    each cell of a square binning of ``pair`` (about eight samples per cell,
    8 to 120 cells per axis; empty cells are NaN).

    Returns:
        ``(x, y, image)``: cell centres along ``pair[0]`` (nx,) and ``pair[1]``
        (ny,) [rad or m], and the image (nx, ny).
    """
    i, j = pair
    if wmap.kind == "grid":
        s = np.asarray(wmap.sigma_min)
        others = tuple(k for k in range(s.ndim) if k not in pair)
        proj = s.min(axis=others) if others else s
        x, y = np.asarray(wmap.axes[i]), np.asarray(wmap.axes[j])
        if wmap.periodic[i]:
            proj, x = np.concatenate((proj, proj[:1]), axis=0), np.append(x, wmap.upper[i])
        if wmap.periodic[j]:
            proj, y = np.concatenate((proj, proj[:, :1]), axis=1), np.append(y, wmap.upper[j])
    else:
        X, sig = np.asarray(wmap.samples), np.asarray(wmap.sigma_min)
        bins = int(np.clip(np.sqrt(len(sig) / 8.0), 8, 120))
        lo, hi = np.asarray(wmap.lower)[[i, j]], np.asarray(wmap.upper)[[i, j]]
        cell = np.clip(((X[:, [i, j]] - lo) / (hi - lo) * bins).astype(int), 0, bins - 1)
        proj = np.full((bins, bins), np.inf)
        np.minimum.at(proj, (cell[:, 0], cell[:, 1]), sig)
        proj[np.isinf(proj)] = np.nan
        x, y = (
            lo[0] + (np.arange(bins) + 0.5) * (hi[0] - lo[0]) / bins,
            lo[1] + (np.arange(bins) + 0.5) * (hi[1] - lo[1]) / bins,
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        return x, y, np.log10(np.maximum(proj, 1e-12))


def _pair(wmap: WorkspaceMap) -> tuple[int, int]:
    """The two coordinates to show: the pair whose projected map is least dark (largest median of log10 sigma_min).

    Minimising over a coordinate that sweeps the end effector through the
    singular set from everywhere (e.g. an elbow) darkens the whole projection;
    the pair that keeps the singular set thin (curves, not area) wins.
    """
    n = len(wmap.joint_names)
    if n <= 2:
        return (0, 1)
    best, score = (0, 1), -np.inf
    for pair in itertools.combinations(range(n), 2):
        img = _projection(wmap, pair)[2]
        med = float(np.median(img[np.isfinite(img)])) if np.isfinite(img).any() else -np.inf
        if med > score:
            best, score = pair, med
    return best


def _singular_pieces(ax: Any, wmap: WorkspaceMap, pair: tuple[int, int]) -> None:
    """Scatter the singular configurations over ``pair``, one colour and legend entry per connected piece."""
    S = np.asarray(wmap.singular)
    comp = np.asarray(wmap.singular_component)
    r = np.asarray(wmap.singular_radius)
    labels = np.unique(comp)
    colours = ["tab:red", "tab:orange", "white", "tab:pink", "tab:cyan", "tab:olive", "tab:brown", "tab:gray"]
    for k, c in enumerate(labels):
        sel = comp == c
        label = None
        if len(labels) <= len(colours):
            label = f"singular, r = {r[sel].min():.3f}-{r[sel].max():.3f} m" if sel.sum() > 1 else "singular"
        ax.scatter(S[sel, pair[0]], S[sel, pair[1]], s=3, color=colours[k % len(colours)], label=label, lw=0)
    if len(labels) > len(colours):
        ax.scatter([], [], s=3, color="tab:red", label=f"singular ({len(labels)} pieces)")


def _joint_space(wmap: WorkspaceMap, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.6, 5.2))
    n = len(wmap.joint_names)
    pair = _pair(wmap)
    if n >= 2:
        x, y, img = _projection(wmap, pair)
        fin = img[np.isfinite(img)]
        vmin = float(np.percentile(fin, 2.0)) if fin.size else -12.0  # contrast where most samples are
        m = ax.pcolormesh(x, y, img.T, shading="nearest", cmap="viridis", vmin=vmin)
        ax.set_xlim(wmap.lower[pair[0]], wmap.upper[pair[0]])
        ax.set_ylim(wmap.lower[pair[1]], wmap.upper[pair[1]])
        what = "Sobol, min per cell" if wmap.kind == "sobol" else ""
        rest = [wmap.joint_names[k] for k in range(n) if k not in pair]
        others = ", ".join(rest) if len(rest) <= 1 else f"the other {len(rest)} joints"
        extra = "; ".join(t for t in (what, f"min over {others}" if others else "") if t)
        fig.colorbar(m, ax=ax, label=r"$\log_{10}\,\sigma_{min}$" + (f" ({extra})" if extra else ""), extend="min")
    elif wmap.kind == "grid":
        ax.semilogy(wmap.axes[0], np.maximum(wmap.sigma_min, 1e-12), "k-")
    else:
        ax.semilogy(np.asarray(wmap.samples)[:, 0], np.maximum(wmap.sigma_min, 1e-12), "k.", ms=1)
    if len(wmap.singular):
        if n >= 2:
            _singular_pieces(ax, wmap, pair)
        else:
            ax.plot(np.asarray(wmap.singular)[:, 0], np.full(len(wmap.singular), 1e-12), "r|", label="singular")
        ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_xlabel(_label(wmap, pair[0]))
    if n >= 2:
        ax.set_ylabel(_label(wmap, pair[1]))
    ax.set_title(f"{wmap.model}: {wmap.mode} Jacobian, smallest singular value", fontsize=10)
    return _save(plt, fig, path)


def _workspace(wmap: WorkspaceMap, path: Path) -> Path:
    plt = _plt()
    from matplotlib.patches import Circle, Wedge

    fig, ax = plt.subplots(figsize=(6.0, 6.5))
    (r0, r1) = wmap.reachable[0]
    ax.add_patch(
        Wedge(
            (0, 0),
            r1,
            0,
            360,
            width=r1 - r0,
            facecolor="0.92",
            edgecolor="k",
            lw=1.0,
            label="reachable (PIW where not shaded)",
        )
    )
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
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=4, fontsize=8, frameon=False)  # off the disk
    return _save(plt, fig, path)


def _radial(wmap: WorkspaceMap, path: Path) -> Path:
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
    return _save(plt, fig, path)


def plot_workspace_map(wmap: WorkspaceMap, directory: str | os.PathLike[str]) -> list[Path]:
    """Write the figures of ``wmap`` into ``directory`` (created if missing); returns the files written."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    out = [_joint_space(wmap, d / "joint_space.png"), _workspace(wmap, d / "workspace.png")]
    if not wmap.planar:
        out.append(_radial(wmap, d / "radial_profile.png"))
    return out
