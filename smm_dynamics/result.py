"""The record of a simulation or scenario run: time series, metrics, plots and persistence.

It sits at the bottom of the package (it imports only numpy, ``_io`` and ``exceptions``) so that
every simulator (``cmg/``, ``sim/``) can return one; ``smm.scenarios.Result`` re-exports it. The
figures live at the top, in :mod:`smm_dynamics.viz.figures`, which :meth:`Result.plot` imports
only when it draws.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from smm_dynamics import _io
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = ["Result"]

_ARRAYS_FILE = "arrays.npz"
_METRICS_FILE = "metrics.json"


class Result:
    """Time series and metrics of a simulation or scenario run.

    Arrays are read by attribute (``result.gamma``) or by key (``result["gamma"]``); every array's
    first axis is time and has the length of :attr:`t`.

    Args:
        t: Sample times [s], shape ``(T,)``, non-decreasing.
        arrays: Named arrays, each with leading dimension ``T``.
        metrics: Scalar or small JSON-serialisable metrics of the run.
        name: Scenario (or run) name.
        kind: Figure family, e.g. ``"cmg_satellite"`` or ``"cmg_fall"``; selects the writer of
            :meth:`plot` (:data:`smm_dynamics.viz.figures.FIGURES`).
        parameters: The parameters the run used (JSON-serialisable), for the record.

    Raises:
        ShapeError: ``t`` not 1-D, or an array's leading dimension differs from ``len(t)``.
        InvalidParameter: ``t`` not finite or decreasing somewhere, or an array named ``"t"``.
    """

    def __init__(
        self,
        t: np.ndarray,
        arrays: Mapping[str, np.ndarray],
        metrics: Mapping[str, Any] | None = None,
        *,
        name: str = "",
        kind: str = "",
        parameters: Mapping[str, Any] | None = None,
    ) -> None:
        tt = np.asarray(t, dtype=float)
        if tt.ndim != 1:
            raise ShapeError("t", "(T,)", tt.shape)
        if not np.all(np.isfinite(tt)):
            bad = int(np.flatnonzero(~np.isfinite(tt))[0])
            raise InvalidParameter("t", f"t[{bad}] = {tt[bad]}", "must be finite")
        if tt.size > 1 and np.any(np.diff(tt) < 0.0):
            k = int(np.flatnonzero(np.diff(tt) < 0.0)[0])
            raise InvalidParameter("t", f"t[{k}] = {tt[k]} > t[{k + 1}] = {tt[k + 1]}", "must be non-decreasing")
        data: dict[str, np.ndarray] = {}
        for key, value in arrays.items():
            if key == "t":
                raise InvalidParameter("arrays", key, "'t' is passed separately")
            a = np.asarray(value)
            if a.ndim == 0 or a.shape[0] != tt.shape[0]:
                raise ShapeError(key, f"({tt.shape[0]}, ...)", a.shape)
            data[key] = a
        object.__setattr__(self, "t", tt)
        object.__setattr__(self, "_arrays", data)
        object.__setattr__(self, "metrics", dict(metrics or {}))
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "kind", str(kind))
        object.__setattr__(self, "parameters", dict(parameters or {}))

    # ------------------------------------------------------------------ access

    t: np.ndarray
    metrics: dict[str, Any]
    name: str
    kind: str
    parameters: dict[str, Any]

    @property
    def names(self) -> list[str]:
        """Names of the stored arrays (without ``t``), in insertion order."""
        return list(self._arrays)

    def __getattr__(self, key: str) -> np.ndarray:
        arrays = self.__dict__.get("_arrays", {})
        if key in arrays:
            return arrays[key]
        raise AttributeError(f"Result has no array {key!r}; available: {', '.join(arrays)}")

    def __getitem__(self, key: str) -> np.ndarray:
        if key == "t":
            return self.t
        try:
            return self._arrays[key]
        except KeyError:
            raise KeyError(f"Result has no array {key!r}; available: t, {', '.join(self._arrays)}") from None

    def __contains__(self, key: object) -> bool:
        return key == "t" or key in self._arrays

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(self._arrays))

    def __repr__(self) -> str:
        return f"Result(name={self.name!r}, T={self.t.shape[0]}, arrays={self.names})"

    # ------------------------------------------------------------------ output

    def summary(self) -> str:
        """A few human-readable lines: name, duration, samples and the scalar metrics."""
        lines = [f"{self.name or 'run'}: {self.t[-1] - self.t[0]:.3g} s, {self.t.shape[0]} samples"]
        for key, value in self.metrics.items():
            lines.append(f"  {key}: {_fmt(value)}")
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        """The metrics document written to ``metrics.json`` (name, kind, parameters, metrics)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "duration_s": float(self.t[-1] - self.t[0]) if self.t.size else 0.0,
            "samples": int(self.t.shape[0]),
            "parameters": _io.to_jsonable(self.parameters),
            "metrics": _io.to_jsonable(self.metrics),
        }

    def save(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Write ``arrays.npz`` (``t`` and every array) and ``metrics.json`` atomically.

        Args:
            directory: Destination folder; created if missing, but only if its parent exists.

        Returns:
            The two paths written.

        Raises:
            OutputError: Naming the path: a file is in the way of ``directory``, its
                parent is missing, a destination is not a regular file, or writing fails.
        """
        d = _io.make_folder(directory)
        p1 = _io.write_npz(d / _ARRAYS_FILE, {"t": self.t, **self._arrays})
        p2 = _io.write_json(d / _METRICS_FILE, self.to_json())
        return [p1, p2]

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> Result:
        """Read a result written by :meth:`save`.

        Args:
            directory: Folder holding ``arrays.npz`` and ``metrics.json``.
        """
        d = Path(directory)
        with np.load(d / _ARRAYS_FILE) as npz:
            arrays = {k: npz[k] for k in npz.files}
        doc = json.loads((d / _METRICS_FILE).read_text(encoding="utf-8"))
        t = arrays.pop("t")
        return cls(
            t,
            arrays,
            doc.get("metrics", {}),
            name=doc.get("name", ""),
            kind=doc.get("kind", ""),
            parameters=doc.get("parameters", {}),
        )

    def plot(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Write the paper-style PNG figures of this run into ``directory``.

        The figure writer is chosen by :attr:`kind` in :mod:`smm_dynamics.viz.figures` (imported
        here, when a figure is drawn, so that this module depends on nothing above it).

        Args:
            directory: Destination folder (created if missing).

        Returns:
            Paths of the PNG files written.

        Raises:
            UnknownFigureKind: no figure writer for :attr:`kind` (the message lists the known kinds).
            InvalidParameter: no samples, or an array the writer reads is missing (nothing written).
            OutputError: ``directory`` cannot be created or written.
        """
        from smm_dynamics.viz.figures import plot

        return plot(self, directory)


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list) and value and isinstance(value[0], dict):
        return "; ".join(", ".join(f"{k}={_fmt(v)}" for k, v in item.items()) for item in value)
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)
