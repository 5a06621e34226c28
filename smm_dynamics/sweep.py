"""Parameter sweeps over a registered scenario (``smm sweep``).

A sweep runs one scenario (:mod:`smm_dynamics.scenarios`) on the Cartesian grid of one or more
parameter axes, collects named scalar metrics of each run, writes the table (CSV and JSON) and a
figure, and reports where a metric changes across a threshold along each axis: a boolean metric
(e.g. ``reaches_target``) where it flips, a numeric one where it crosses ``threshold`` (linear
interpolation between the two grid values).

Axis syntax (``--param``): ``NAME=START:STOP:COUNT`` (``COUNT`` values, both ends included) or
``NAME=V1,V2,...``. Grid points run on local processes or on a Dask cluster through
:func:`smm_dynamics.workspace.parallel.run_calls` (results in grid order, independent of the
number of workers). A grid point whose run raises an :class:`~smm_dynamics.exceptions.SMMError`
is kept in the table with its metrics empty and the error message in ``error``.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smm_dynamics._io import make_folder, save_figure, to_jsonable, write_json, write_text
from smm_dynamics.exceptions import InvalidParameter, SMMError

__all__ = ["Axis", "SweepResult", "Transition", "parse_axis", "run_point", "sweep"]

#: Most grid points of one sweep (each is a scenario run).
MAX_POINTS = 10_000


@dataclass(frozen=True)
class Axis:
    """One swept parameter.

    Attributes:
        name: Scenario parameter (a key of ``scenarios.parameters(name)``).
        values: Grid values, in sweep order.
    """

    name: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class Transition:
    """Where a metric changes along one axis, the other axes fixed.

    Attributes:
        metric: Metric name.
        axis: Axis along which the change happens.
        at: Fixed values of the other axes.
        between: The two neighbouring grid values ``(a, b)`` bracketing the change.
        estimate: Crossing by linear interpolation (numeric metrics) or the midpoint (booleans).
        before: Metric value at ``a``.
        after: Metric value at ``b``.
    """

    metric: str
    axis: str
    at: dict[str, float]
    between: tuple[float, float]
    estimate: float
    before: Any
    after: Any

    def describe(self) -> str:
        """One line, e.g. ``reaches_target: True -> False between K1 = 0.14 and 0.15 (K2 = 1000)``."""
        others = ", ".join(f"{k} = {v:g}" for k, v in self.at.items())
        a, b = self.between
        text = f"{self.metric}: {self.before!r} -> {self.after!r} between {self.axis} = {a:g} and {b:g}"
        text += f" (estimate {self.estimate:.4g})"
        return text + (f" at {others}" if others else "")


@dataclass(frozen=True)
class SweepResult:
    """Table of a sweep.

    Attributes:
        scenario: Scenario name.
        axes: The swept axes.
        metrics: Metric names collected.
        rows: One dict per grid point (grid order, last axis fastest): the axis values, the
            metrics and ``error`` (``None`` or the message of the run's SMMError).
        fixed: Overrides applied to every run.
        threshold: Threshold of numeric metrics, or ``None``.
        transitions: Where the metrics change (see :class:`Transition`).
    """

    scenario: str
    axes: tuple[Axis, ...]
    metrics: tuple[str, ...]
    rows: tuple[dict[str, Any], ...]
    fixed: dict[str, Any] = field(default_factory=dict)
    threshold: float | None = None
    transitions: tuple[Transition, ...] = ()

    def grid(self, metric: str) -> np.ndarray:
        """Values of ``metric`` on the grid, shape ``(len(axis) for axis in axes)``, NaN where missing."""
        vals = [_as_float(r[metric]) for r in self.rows]
        return np.array(vals, dtype=float).reshape([len(a.values) for a in self.axes])

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict of the whole sweep."""
        return to_jsonable(
            {
                "scenario": self.scenario,
                "axes": {a.name: list(a.values) for a in self.axes},
                "metrics": list(self.metrics),
                "fixed": self.fixed,
                "threshold": self.threshold,
                "rows": list(self.rows),
                "transitions": [t.__dict__ | {"text": t.describe()} for t in self.transitions],
            }
        )

    def to_csv(self) -> str:
        """The table as CSV text (header: axes, metrics, ``error``)."""
        buf = io.StringIO()
        cols = [a.name for a in self.axes] + list(self.metrics) + ["error"]
        w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
        w.writeheader()
        for r in self.rows:
            w.writerow({c: "" if r.get(c) is None else r[c] for c in cols})
        return buf.getvalue()

    def save(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Write ``sweep.csv``, ``sweep.json`` and ``sweep_<metric>.png`` (atomic, regular files).

        Args:
            directory: Destination folder; created if missing, but only if its parent exists.

        Raises:
            OutputError: Naming the path: a file is in the way of ``directory``, its
                parent is missing, a destination is not a regular file, or writing fails.
        """
        d = make_folder(directory)
        out = [write_text(d / "sweep.csv", self.to_csv()), write_json(d / "sweep.json", self.to_json())]
        return out + [self._plot(m, d / f"sweep_{m}.png") for m in self.metrics]

    def _plot(self, metric: str, path: Path) -> Path:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.0, 4.0))
        g = self.grid(metric)
        a0 = self.axes[0]
        if len(self.axes) == 1:
            ax.plot(a0.values, g, "o-")
            ax.set_xlabel(a0.name)
            ax.set_ylabel(metric)
        else:
            a1 = self.axes[1]
            flat = g.reshape(len(a0.values), len(a1.values), -1)[:, :, 0]
            im = ax.pcolormesh(a1.values, a0.values, flat, shading="nearest")
            fig.colorbar(im, ax=ax, label=metric)
            ax.set_xlabel(a1.name)
            ax.set_ylabel(a0.name)
        if self.threshold is not None and len(self.axes) == 1:
            ax.axhline(self.threshold, color="k", lw=0.8, ls="--")
        for t in self.transitions:
            if t.metric == metric and len(self.axes) == 1:
                ax.axvline(t.estimate, color="r", lw=0.8)
        ax.set_title(f"{self.scenario}: {metric}")
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        try:
            return save_figure(fig, path, dpi=110)
        finally:
            plt.close(fig)

    def summary(self) -> str:
        """Human summary: size of the grid, failures and the transitions."""
        n_err = sum(r["error"] is not None for r in self.rows)
        lines = [
            f"sweep of {self.scenario}: {len(self.rows)} runs over "
            + " x ".join(f"{a.name} ({len(a.values)})" for a in self.axes)
            + (f", {n_err} failed" if n_err else "")
        ]
        lines += [t.describe() for t in self.transitions] or ["no transition of " + ", ".join(self.metrics)]
        return "\n".join(lines)


def parse_axis(spec: str) -> Axis:
    """Parse ``NAME=START:STOP:COUNT`` or ``NAME=V1,V2,...`` into an :class:`Axis`.

    Raises:
        InvalidParameter: malformed text, non-finite numbers, ``COUNT`` < 1.
    """
    name, sep, rest = spec.partition("=")
    name = name.strip()
    if not sep or not name or not rest:
        raise InvalidParameter("--param", spec, "expected NAME=START:STOP:COUNT or NAME=V1,V2,...")
    if not rest.isascii() or "_" in rest or len(rest) > 10_000:
        raise InvalidParameter("--param", spec, "numbers in ASCII as C's strtod reads them (no digit separators)")
    try:
        if ":" in rest:
            parts = rest.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        else:
            values = tuple(float(x) for x in rest.split(","))
    except ValueError:
        raise InvalidParameter("--param", spec, "numbers expected: NAME=START:STOP:COUNT or NAME=V1,V2,...") from None
    if ":" in rest:
        if not 1 <= count <= MAX_POINTS:
            raise InvalidParameter("--param", spec, f"COUNT must be in [1, {MAX_POINTS:,}] (sweep.MAX_POINTS)")
        values = tuple(float(x) for x in np.linspace(start, stop, count))
    if not all(math.isfinite(v) for v in values):
        raise InvalidParameter("--param", spec, "values must be finite")
    return Axis(name, values)


def run_point(scenario: str, overrides: dict[str, Any], metrics: tuple[str, ...]) -> dict[str, Any]:
    """Run one grid point; the metrics (scalars) and ``error`` (``None`` or the SMMError message).

    Raises:
        InvalidParameter: a metric the scenario does not report, or a metric that is not a scalar.
    """
    from smm_dynamics import scenarios

    try:
        res = scenarios.run(scenario, **overrides)
    except InvalidParameter:
        raise
    except SMMError as exc:
        return {m: None for m in metrics} | {"error": f"{type(exc).__name__}: {exc}"}
    out: dict[str, Any] = {"error": None}
    for m in metrics:
        if m not in res.metrics:
            raise InvalidParameter("metric", m, f"{scenario} reports: {', '.join(sorted(res.metrics))}")
        v = res.metrics[m]
        if not (v is None or isinstance(v, (bool, int, float, np.bool_, np.integer, np.floating))):
            raise InvalidParameter("metric", m, f"not a scalar (got {type(v).__name__})")
        out[m] = v.item() if isinstance(v, np.generic) else v
    return out


def sweep(
    scenario: str,
    axes: list[Axis],
    metrics: list[str],
    *,
    fixed: dict[str, Any] | None = None,
    threshold: float | None = None,
    workers: int | None = 1,
    scheduler: Any = None,
) -> SweepResult:
    """Run ``scenario`` on the grid of ``axes`` and collect ``metrics``.

    Args:
        scenario: A registered scenario name.
        axes: Swept parameters (each a number-valued parameter of the scenario).
        metrics: Names in the runs' ``metrics`` (scalars).
        fixed: Further overrides for every run.
        threshold: Numeric metrics: report where they cross it; booleans flip by themselves.
        workers: Local processes (1: in this process; None: all cores).
        scheduler: Dask scheduler address or ``dask.distributed.Client``; overrides ``workers``.

    Returns:
        The :class:`SweepResult`.

    Raises:
        UnknownScenario: no such scenario.
        InvalidParameter: no axes or metrics, an axis that is not a parameter or repeats, an axis
            also in ``fixed``, a non-finite threshold, an unknown metric, more than
            :data:`MAX_POINTS` grid points.
    """
    from smm_dynamics import scenarios

    known = scenarios.parameters(scenario)
    fixed = dict(fixed or {})
    if not axes:
        raise InvalidParameter("axes", [], "give at least one --param NAME=...")
    if not metrics:
        raise InvalidParameter("metric", [], "give at least one --metric NAME")
    names = [a.name for a in axes]
    for a in axes:
        if a.name not in known:
            raise InvalidParameter(
                "--param", a.name, f"not a parameter of {scenario}; known: {', '.join(sorted(known))}"
            )
        if names.count(a.name) > 1 or a.name in fixed:
            raise InvalidParameter("--param", a.name, "given twice")
    if threshold is not None and not math.isfinite(threshold):
        raise InvalidParameter("threshold", threshold, "must be finite")
    n = math.prod(len(a.values) for a in axes)
    if n > MAX_POINTS:
        raise InvalidParameter("--param", names, f"{n:,} grid points, more than MAX_POINTS = {MAX_POINTS:,}")
    points = list(itertools.product(*(a.values for a in axes)))
    calls = [(scenario, fixed | dict(zip(names, p, strict=True)), tuple(metrics)) for p in points]
    from smm_dynamics.workspace.parallel import run_calls

    results = run_calls(run_point, calls, workers=workers, scheduler=scheduler)
    rows = tuple(dict(zip(names, p, strict=True)) | r for p, r in zip(points, results, strict=True))
    trans = tuple(t for m in metrics for t in _transitions(axes, rows, m, threshold))
    return SweepResult(scenario, tuple(axes), tuple(metrics), rows, fixed, threshold, trans)


def _as_float(v: Any) -> float:
    return float("nan") if v is None else float(v)


def _transitions(
    axes: list[Axis], rows: tuple[dict[str, Any], ...], metric: str, threshold: float | None
) -> list[Transition]:
    """Changes of ``metric`` between neighbours along each axis (booleans: flips; numbers: crossings)."""
    shape = [len(a.values) for a in axes]
    vals = np.empty(len(rows), dtype=object)
    vals[:] = [r[metric] for r in rows]
    grid = vals.reshape(shape)
    out = []
    for k, ax in enumerate(axes):
        for idx in np.ndindex(*[s for i, s in enumerate(shape) if i != k]):
            line = [grid[(*idx[:k], j, *idx[k:])] for j in range(shape[k])]
            at = {a.name: a.values[i] for a, i in zip([a for i, a in enumerate(axes) if i != k], idx, strict=True)}
            out += _line_changes(metric, ax, at, line, threshold)
    return out


def _line_changes(
    metric: str, ax: Axis, at: dict[str, float], line: list[Any], threshold: float | None
) -> list[Transition]:
    out = []
    for j in range(len(line) - 1):
        a, b = line[j], line[j + 1]
        x0, x1 = ax.values[j], ax.values[j + 1]
        if a is None or b is None:
            continue
        if isinstance(a, (bool, np.bool_)) or isinstance(b, (bool, np.bool_)):
            if bool(a) != bool(b):
                out.append(Transition(metric, ax.name, at, (x0, x1), 0.5 * (x0 + x1), a, b))
        elif threshold is not None and (float(a) - threshold) * (float(b) - threshold) < 0:
            s = (threshold - float(a)) / (float(b) - float(a))
            out.append(Transition(metric, ax.name, at, (x0, x1), x0 + s * (x1 - x0), a, b))
    return out
