"""The :class:`WorkspaceMap` record: samples, singular set, workspace intervals; save, load, plot."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smm_dynamics.exceptions import CorruptFile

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

    @property
    def metrics(self) -> dict[str, Any]:
        """The scalar results, JSON-ready, as ``Result.metrics`` holds a run's.

        Keys: ``n_samples``, ``n_singular``, ``max_singular_sigma`` (None without
        singular configurations), ``pdw_fraction`` [-], and the interval lists
        ``reachable``, ``pdw``, ``piw`` (``[r_min, r_max]`` pairs [m] from the system CoM).
        """
        return {
            "n_samples": int(np.size(self.sigma_min)),
            "n_singular": len(self.singular),
            "max_singular_sigma": float(np.max(self.singular_sigma)) if len(self.singular_sigma) else None,
            "reachable": [list(i) for i in self.reachable],
            "pdw": [list(i) for i in self.pdw],
            "piw": [list(i) for i in self.piw],
            "pdw_fraction": float(self.pdw_fraction),
        }

    def summary(self) -> str:
        """A few human-readable lines, as ``Result.summary``: model, mode, sampling, then each metric."""
        lines = [f"{self.model} ({self.mode}): {self.kind}, {np.size(self.sigma_min)} samples"]
        for key, value in self.metrics.items():
            lines.append(f"  {key}: {_fmt(value)}")
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        """The JSON document ``summary.json`` and the archive's ``meta`` entry hold: metadata and :attr:`metrics`."""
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
            **self.metrics,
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

        meta = self.to_json()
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
    def load(cls, path: str | os.PathLike[str], *, memory_budget: float | None = None) -> WorkspaceMap:
        """Read a map written by :meth:`save`, checking every entry.

        Args:
            path: The ``.npz`` archive (a regular file).
            memory_budget: Most bytes the decompressed arrays may take; default
                as for :func:`~smm_dynamics.workspace_map` (``$SMM_MEMORY_BUDGET``
                or half the available memory). Checked before decompressing.

        Raises:
            CorruptFile: (an ``InvalidParameter``) The file is not a saved
                WorkspaceMap: not a regular file or ``.npz`` archive, truncated,
                pickled (object) arrays, too large for the budget, or entries
                missing or of the wrong type, dtype or shape (named).
        """
        from smm_dynamics.workspace.archive import read_npz
        from smm_dynamics.workspace.sampling import memory_budget as budget_of

        z = read_npz(path, budget_of(memory_budget))
        return cls(**_fields(z, str(path)))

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


def _fields(z: dict[str, np.ndarray], path: str) -> dict[str, Any]:
    """Constructor arguments of :class:`WorkspaceMap` from the arrays of a saved map, validated."""
    meta = _meta(z, path)
    n = len(meta["joints"])
    grid = meta["sampling"] == "grid"

    def arr(key: str, kind: str, shape: tuple[int | None, ...]) -> np.ndarray:
        if key not in z:
            raise CorruptFile(path, f"no {key!r} entry")
        a = z[key]
        ok = (
            a.dtype.kind in kind
            and a.ndim == len(shape)
            and all(w is None or w == d for w, d in zip(shape, a.shape, strict=False))
        )
        if not ok:
            want = "x".join("N" if w is None else str(w) for w in shape) or "scalar"
            raise CorruptFile(path, f"entry {key!r} has dtype {a.dtype} and shape {a.shape}; expected {kind!r} {want}")
        if a.dtype.kind == "f" and key not in ("sigma_min", "radius") and not np.isfinite(a).all():
            raise CorruptFile(path, f"entry {key!r} holds non-finite values")
        return a

    axes = [arr(f"axis{i}", "f", (None,)) for i in range(n)] if grid else []
    sob = arr("sobol_samples", "f", (None, n)) if not grid else None
    shape = tuple(len(ax) for ax in axes) if grid else (sob.shape[0],)
    sing = arr("singular", "f", (None, n))
    K = sing.shape[0]
    return {
        "model": meta["model"],
        "mode": meta["mode"],
        "planar": meta["planar"],
        "joint_names": [j["name"] for j in meta["joints"]],
        "joint_types": [j["type"] for j in meta["joints"]],
        "lower": arr("lower", "f", (n,)),
        "upper": arr("upper", "f", (n,)),
        "periodic": arr("periodic", "b", (n,)),
        "kind": meta["sampling"],
        "axes": axes,
        "sobol_samples": sob,
        "sigma_min": arr("sigma_min", "f", shape),
        "radius": arr("radius", "f", shape),
        "singular": sing,
        "singular_sigma": arr("singular_sigma", "f", (K,)),
        "singular_radius": arr("singular_radius", "f", (K,)),
        "singular_component": arr("singular_component", "iu", (K,)),
        "reachable": meta["reachable"],
        "pdw": meta["pdw"],
        "piw": meta["piw"],
        "pdw_fraction": meta["pdw_fraction"],
        "band_configurations": arr("band_configurations", "f", (None, 2, n)),
        "info": meta["info"],
    }


def _fmt(value: Any) -> str:
    """A metric for :meth:`WorkspaceMap.summary`: floats to 6 significant digits, intervals as ``[a, b]``."""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in value) if value else "none"
    return str(value)


def _meta(z: dict[str, np.ndarray], path: str) -> dict[str, Any]:
    """The JSON metadata entry of a saved map, with types checked."""
    if "meta" not in z:
        raise CorruptFile(path, "not a saved WorkspaceMap (no 'meta' entry)")
    m = z["meta"]
    if m.dtype.kind != "U" or m.ndim != 0:
        raise CorruptFile(path, f"entry 'meta' has dtype {m.dtype} and shape {m.shape}; expected a JSON string")
    try:
        meta = json.loads(str(m))
    except (ValueError, RecursionError) as exc:
        raise CorruptFile(path, f"entry 'meta' is not valid JSON ({type(exc).__name__})") from None
    if not isinstance(meta, dict) or meta.get("format") != _FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise CorruptFile(path, f"unknown format {got!r}")

    def need(key: str, ok: Any, what: str) -> Any:
        v = meta.get(key)
        if not ok(v):
            raise CorruptFile(path, f"meta[{key!r}] = {str(v)[:80]!r} is not {what}")
        return v

    def intervals(v: Any) -> bool:
        return isinstance(v, list) and all(
            isinstance(i, list) and len(i) == 2 and all(_real(x) for x in i) and i[0] <= i[1] for i in v
        )

    def joint(j: Any) -> bool:
        return isinstance(j, dict) and isinstance(j.get("name"), str) and isinstance(j.get("type"), str)

    return {
        "model": need("model", lambda v: isinstance(v, str), "a string"),
        "mode": need("mode", lambda v: v in ("free-floating", "attitude-controlled"), "a known mode"),
        "planar": need("planar", lambda v: isinstance(v, bool), "true or false"),
        "joints": need("joints", lambda v: isinstance(v, list) and 0 < len(v) <= 64 and all(map(joint, v)), "joints"),
        "sampling": need("sampling", lambda v: v in ("grid", "sobol"), "'grid' or 'sobol'"),
        "reachable": [tuple(i) for i in need("reachable", intervals, "a list of intervals")],
        "pdw": [tuple(i) for i in need("pdw", intervals, "a list of intervals")],
        "piw": [tuple(i) for i in need("piw", intervals, "a list of intervals")],
        "pdw_fraction": float(need("pdw_fraction", lambda v: _real(v) and 0 <= v <= 1, "a fraction in [0, 1]")),
        "info": meta.get("info") if isinstance(meta.get("info"), dict) else {},
    }


def _real(x: Any) -> bool:
    """A finite JSON number (not a bool)."""
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
