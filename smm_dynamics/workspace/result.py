"""The :class:`WorkspaceMap` record: samples, singular set, workspace intervals; save, load, plot."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smm_dynamics.exceptions import InvalidParameter

__all__ = ["WorkspaceMap"]

_FORMAT = "smm_dynamics.WorkspaceMap/1"


@dataclass(eq=False)
class WorkspaceMap:
    """Reachable workspace, Path Dependent (PDW) and Path Independent (PIW) Workspace of an SMM.

    All sets are rotationally symmetric about the system centre of mass (its
    position is fixed for zero linear momentum, and the base attitude is free),
    so each is given as sorted, disjoint closed intervals ``(r_min, r_max)`` of
    end-effector distance from the CoM [m]: annuli for planar models, spherical
    shells for spatial ones (Titus 1998, Sec. 4.1).

    Attributes:
        model: Model name.
        mode: ``"free-floating"`` (GJM) or ``"attitude-controlled"``.
        planar: Planar model (areas) or spatial (volumes).
        joint_names: Arm joint names, (n,).
        joint_types: ``"revolute"`` / ``"prismatic"`` per joint.
        lower: Lower end of the sampled range of each coordinate [rad or m], (n,).
        upper: Upper end [rad or m], (n,) (excluded for periodic axes).
        periodic: Whether each axis is a full turn sampled periodically, (n,).
        kind: ``"grid"`` or ``"sobol"``.
        axes: Grid axes (list of (resolution,) arrays) for grids, else empty.
        sobol_samples: The Sobol samples (N, n) for Sobol designs, else None.
        sigma_min: Smallest singular value of the Jacobian at every sample:
            grid-shaped for grids, (N,) for Sobol [m/rad or -].
        radius: End-effector distance from the system CoM at every sample [m], same shape.
        singular: Singular configurations found (K, n) [rad or m], each with
            ``sigma_min < 1e-9``.
        singular_sigma: Their sigma_min (K,).
        singular_radius: Their end-effector distance from the CoM (K,) [m].
        singular_component: Connected piece of the singular set each belongs to (K,).
        reachable: Reachable radii ``[(r_min, r_max)]`` [m].
        pdw: Path Dependent Workspace bands [m]; zero-width intervals are
            circles/spheres (isolated singular configurations).
        piw: Path Independent Workspace: ``reachable`` minus the bands of positive width [m].
        pdw_fraction: PDW area (planar) or volume (spatial) over that of the reachable set.
        band_configurations: For each PDW interval, the singular configurations at
            its inner and outer radius, (B, 2, n).
        info: Run metadata (resolution, samples, workers, timings).
    """

    model: str
    mode: str
    planar: bool
    joint_names: list[str]
    joint_types: list[str]
    lower: np.ndarray
    upper: np.ndarray
    periodic: np.ndarray
    kind: str
    axes: list[np.ndarray]
    sobol_samples: np.ndarray | None
    sigma_min: np.ndarray
    radius: np.ndarray
    singular: np.ndarray
    singular_sigma: np.ndarray
    singular_radius: np.ndarray
    singular_component: np.ndarray
    reachable: list[tuple[float, float]]
    pdw: list[tuple[float, float]]
    piw: list[tuple[float, float]]
    pdw_fraction: float
    band_configurations: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ views
    @property
    def dim(self) -> int:
        """Dimension of the inertial workspace: 2 planar, 3 spatial."""
        return 2 if self.planar else 3

    @property
    def samples(self) -> np.ndarray:
        """Joint-space samples (N, n) [rad or m], in the order of ``sigma_min.ravel()``."""
        if self.kind == "sobol":
            return np.asarray(self.sobol_samples)
        grids = np.meshgrid(*self.axes, indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1)

    @property
    def pdw_bands(self) -> list[tuple[float, float]]:
        """PDW intervals of positive width (two-dimensional regions of the planar workspace)."""
        return [(a, b) for a, b in self.pdw if b > a]

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary (what ``summary.json`` holds)."""
        return {
            "format": _FORMAT,
            "model": self.model,
            "mode": self.mode,
            "planar": self.planar,
            "joints": [
                {"name": n, "type": t, "lower": float(lo), "upper": float(hi), "periodic": bool(p)}
                for n, t, lo, hi, p in zip(
                    self.joint_names, self.joint_types, self.lower, self.upper, self.periodic, strict=True
                )
            ],
            "sampling": self.kind,
            "n_samples": int(np.size(self.sigma_min)),
            "reachable": [list(i) for i in self.reachable],
            "pdw": [list(i) for i in self.pdw],
            "piw": [list(i) for i in self.piw],
            "pdw_fraction": float(self.pdw_fraction),
            "n_singular": len(self.singular),
            "max_singular_sigma": float(np.max(self.singular_sigma)) if len(self.singular_sigma) else None,
            "band_configurations": np.asarray(self.band_configurations).tolist(),
            "info": self.info,
        }

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the map to a NumPy ``.npz`` archive atomically (reload with :meth:`load`).

        Args:
            path: Destination file, used as given (no suffix is added).

        Returns:
            The path written.
        """
        from smm_dynamics._io import write_npz

        meta = self.summary()
        arrays: dict[str, Any] = {
            "meta": np.array(json.dumps(meta)),
            "lower": self.lower,
            "upper": self.upper,
            "periodic": self.periodic,
            "sigma_min": self.sigma_min,
            "radius": self.radius,
            "singular": self.singular,
            "singular_sigma": self.singular_sigma,
            "singular_radius": self.singular_radius,
            "singular_component": self.singular_component,
            "band_configurations": self.band_configurations,
        }
        for i, ax in enumerate(self.axes):
            arrays[f"axis{i}"] = ax
        if self.sobol_samples is not None:
            arrays["sobol_samples"] = self.sobol_samples
        return write_npz(path, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> WorkspaceMap:
        """Read a map written by :meth:`save`.

        Raises:
            InvalidParameter: The file is not a saved WorkspaceMap.
        """
        with np.load(path, allow_pickle=False) as z:
            if "meta" not in z.files:
                raise InvalidParameter("path", str(path), "not a saved WorkspaceMap (no 'meta' entry)")
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != _FORMAT:
                raise InvalidParameter("path", str(path), f"unknown format {meta.get('format')!r}")
            n = len(meta["joints"])
            axes = [z[f"axis{i}"] for i in range(n)] if meta["sampling"] == "grid" else []
            sob = z["sobol_samples"] if "sobol_samples" in z.files else None

            def iv(key: str) -> list[tuple[float, float]]:
                return [(float(a), float(b)) for a, b in meta[key]]

            return cls(
                model=meta["model"],
                mode=meta["mode"],
                planar=bool(meta["planar"]),
                joint_names=[j["name"] for j in meta["joints"]],
                joint_types=[j["type"] for j in meta["joints"]],
                lower=z["lower"],
                upper=z["upper"],
                periodic=z["periodic"],
                kind=meta["sampling"],
                axes=axes,
                sobol_samples=sob,
                sigma_min=z["sigma_min"],
                radius=z["radius"],
                singular=z["singular"],
                singular_sigma=z["singular_sigma"],
                singular_radius=z["singular_radius"],
                singular_component=z["singular_component"],
                reachable=iv("reachable"),
                pdw=iv("pdw"),
                piw=iv("piw"),
                pdw_fraction=float(meta["pdw_fraction"]),
                band_configurations=z["band_configurations"],
                info=meta.get("info", {}),
            )

    def plot(self, path: str | os.PathLike[str]) -> list[Path]:
        """Write the figures (PNG, atomically) into the folder ``path``.

        Figures: ``joint_space.png`` (sigma_min over two joint coordinates with
        the singular configurations drawn over it), ``workspace.png`` (inertial
        workspace with the PDW bands shaded about the CoM, as Titus 1998, Figs. 6,
        7, 10, 11) and, for spatial models, ``radial_profile.png``.

        Returns:
            The files written.
        """
        from smm_dynamics.viz.plots_workspace import plot_workspace_map

        return plot_workspace_map(self, path)

    def __repr__(self) -> str:
        def fmt(iv: list[tuple[float, float]]) -> str:
            return "[" + ", ".join(f"({a:.4g}, {b:.4g})" for a, b in iv) + "]"

        return (
            f"WorkspaceMap(model={self.model!r}, mode={self.mode!r}, reachable={fmt(self.reachable)}, "
            f"pdw={fmt(self.pdw)}, pdw_fraction={self.pdw_fraction:.4g})"
        )
