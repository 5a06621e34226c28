"""Named, reproducible literature scenarios.

``names()`` lists them; ``run(name, **overrides)`` runs one and returns a
:class:`~smm_dynamics.result.Result`. Every scenario's parameters live in one dict in its
paper's module (``valk2018.py``, ``berry2016.py``); ``parameters(name)`` returns a copy, and
``run`` accepts exactly those keys as overrides.

Before any work ``run`` checks, for every scenario, that ``duration`` and ``dt`` are finite
and > 0 and that the run takes at most :data:`MAX_STEPS` steps of ``dt`` (and that
``record_every`` is an integer >= 1); ranges particular to a family (e.g. ``dt`` dividing the
control period) are checked by its runner.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from smm_dynamics.exceptions import InvalidParameter, UnknownScenario
from smm_dynamics.result import Result

__all__ = ["MAX_STEPS", "Result", "Scenario", "describe", "names", "parameters", "run"]

#: Most integration steps ``duration / dt`` of one run: 25 times the longest default
#: (40 s at 1 ms, Valk et al. 2018, Fig. 7); a step records a few hundred bytes, so the
#: cap also bounds the memory of the recorded arrays (below about 1 GiB).
MAX_STEPS = 1_000_000


@dataclass(frozen=True)
class Scenario:
    """A registered scenario.

    Attributes:
        name: Registry name, e.g. ``"valk2018-fig5-dsea"``.
        description: One line: what it reproduces.
        source: Source document and section/figure.
        defaults: The scenario's parameters (the only accepted override keys).
        runner: ``runner(params, name) -> Result``.
        nullable: Parameters that also accept ``None`` (e.g. ``M_ref``: station keeping).
    """

    name: str
    description: str
    source: str
    defaults: dict[str, Any]
    runner: Callable[[dict[str, Any], str], Result]
    nullable: frozenset[str] = frozenset()


def _registry() -> dict[str, Scenario]:
    from smm_dynamics.scenarios import antonello, berry2016, titus1998, valk2018

    out: dict[str, Scenario] = {}
    for mod in (valk2018, berry2016, antonello, titus1998):
        for sc in mod.scenarios():
            out[sc.name] = sc
    return out


def names() -> list[str]:
    """Names of all registered scenarios, sorted."""
    return sorted(_registry())


def _get(name: str) -> Scenario:
    reg = _registry()
    if name not in reg:
        raise UnknownScenario(name, sorted(reg))
    return reg[name]


def describe(name: str) -> str:
    """One-line description and source of a scenario.

    Raises:
        UnknownScenario: no scenario of that name.
    """
    sc = _get(name)
    return f"{sc.name}: {sc.description} ({sc.source})"


def parameters(name: str) -> dict[str, Any]:
    """A deep copy of the default parameters of a scenario.

    Raises:
        UnknownScenario: no scenario of that name.
    """
    return copy.deepcopy(_get(name).defaults)


def run(name: str, **overrides: Any) -> Result:
    """Run a scenario.

    Args:
        name: One of :func:`names`.
        **overrides: Replacements for entries of :func:`parameters` (same keys).

    Returns:
        The run's :class:`Result` (arrays, metrics, ``plot``, ``save``, ``summary``).

    Raises:
        UnknownScenario: no scenario of that name.
        InvalidParameter: an override key the scenario does not have, a value of another
            kind than its default, ``duration`` or ``dt`` not > 0, ``record_every`` < 1, or
            ``duration / dt`` above :data:`MAX_STEPS` (nothing is run).
    """
    sc = _get(name)
    params = copy.deepcopy(sc.defaults)
    for key, value in overrides.items():
        if not isinstance(key, str) or key not in params:
            raise InvalidParameter(str(key), value, f"not a parameter of {name}; known: {', '.join(sorted(params))}")
        _check_override(sc, key, value, params[key])
        params[key] = value
    _check_time_grid(name, params)
    return sc.runner(params, name)


def _check_time_grid(name: str, params: Mapping[str, Any]) -> None:
    """Refuse a non-positive ``duration``/``dt``/``record_every`` or more than :data:`MAX_STEPS` steps.

    Raises:
        InvalidParameter: naming the key, the value and the scenario.
    """
    for key in ("duration", "dt"):
        if key in params and not float(params[key]) > 0:
            raise InvalidParameter(key, params[key], f"{name}: must be > 0 s")
    if "record_every" in params and not int(params["record_every"]) >= 1:
        raise InvalidParameter("record_every", params["record_every"], f"{name}: must be an integer >= 1")
    if "duration" in params and "dt" in params:
        steps = float(params["duration"]) / float(params["dt"])  # inf for 1e308 / 1e-3: refused too
        if not steps <= MAX_STEPS:
            raise InvalidParameter(
                "duration",
                params["duration"],
                f"{name}: {steps:.3g} steps of dt = {params['dt']} s, more than MAX_STEPS = {MAX_STEPS:,}",
            )


def _is_real(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def _is_finite(x: Any) -> bool:
    """``x`` is a real number that converts to a finite float (a 400-digit integer does not)."""
    try:
        return _is_real(x) and math.isfinite(float(x))
    except OverflowError:
        return False


def _check_override(sc: Scenario, key: str, value: Any, default: Any) -> None:
    """Reject an override whose kind differs from the default's (the runner checks shapes and ranges).

    Raises:
        InvalidParameter: naming the scenario, the key and what was expected.
    """
    if value is None:
        if default is None or key in sc.nullable:
            return
        raise InvalidParameter(key, value, f"{sc.name}: this parameter cannot be None")
    if default is None:
        return
    if isinstance(default, bool):
        ok, what = isinstance(value, (bool, np.bool_)), "a bool"
    elif isinstance(default, int):
        ok, what = _is_finite(value) and float(value) == int(value), "an integer"
    elif isinstance(default, float):
        ok, what = _is_finite(value), "a finite number"
    elif isinstance(default, str):
        ok, what = isinstance(value, str), "a string"
    elif isinstance(default, Mapping):
        ok, what = isinstance(value, Mapping), "a table (dict) of parameters"
    elif isinstance(default, (list, tuple)):
        what = "a list of finite numbers"
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            ok = False
        else:
            ok = not isinstance(value, (str, bytes)) and arr.ndim >= 1 and bool(np.all(np.isfinite(arr)))
    else:  # pragma: no cover - every default in the registry is one of the kinds above
        return
    if not ok:
        raise InvalidParameter(key, value, f"{sc.name}: expected {what} like the default {default!r}")
