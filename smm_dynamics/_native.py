"""The optional C extensions: the one switch that turns them off and the one way to import them (private).

Four small extensions, built by ``setup.py`` with ``optional=True`` where a C compiler exists
(``pip install`` or ``python setup.py build_ext --inplace``), make the same decisions and compute
the same numbers as the pure-Python/NumPy code they shadow (bit for bit, except the GJM: equal to
rounding, see :mod:`smm_dynamics.jacobians._accel`), which stays the reference:

* ``smm_dynamics._native_checks``: the argument checks of the single calls (:mod:`._checks`);
* ``smm_dynamics.jacobians._native_gjm``: the momentum-constrained Jacobians' algebra after
  Pinocchio (:mod:`smm_dynamics.jacobians._accel`);
* ``smm_dynamics.sim._native_rk4``: the RK4 step's vector arithmetic (:mod:`smm_dynamics.sim.engine`);
* ``smm_dynamics.sim.plants._native_devices``: the devices' couple on the base
  (:mod:`smm_dynamics.sim.plants.devices`) and the VSCMG control matrices of Antonello et al.
  2019, Eqs. 51-53 (the lemniscate controller of :mod:`smm_dynamics.scenarios.antonello`).

A machine without a compiler installs the package without them and runs the pure paths. The
environment variable ``SMM_PURE`` set to ``1``, ``true``, ``yes`` or ``on`` (any case) forces the
pure paths everywhere (``_checks`` reads it at import; the others when they first need their extension).
"""

from __future__ import annotations

import importlib
import os
import warnings
from types import ModuleType

__all__ = ["PURE_VALUES", "extension", "kernel", "pure_forced"]

#: Values of ``SMM_PURE`` (stripped, lower-cased) that force the pure paths; anything else leaves the build to decide.
PURE_VALUES = frozenset({"1", "true", "yes", "on"})


def pure_forced() -> bool:
    """True if ``SMM_PURE`` is ``1``, ``true``, ``yes`` or ``on`` (any case): the pure paths are forced."""
    return os.environ.get("SMM_PURE", "").strip().lower() in PURE_VALUES


def extension(name: str, version: int | None = None) -> ModuleType | None:
    """Import the extension module ``name``, whatever ``SMM_PURE`` says (callers combine it with :func:`pure_forced`).

    Args:
        name: Dotted module name, e.g. ``"smm_dynamics.sim._native_rk4"``.
        version: Interface version the caller expects in the module's ``VERSION``, or None
            (not checked).

    Returns:
        The module, or None if it is not built (the pure path runs) or is a stale build whose
        ``VERSION`` differs from ``version`` (with one ``RuntimeWarning`` saying how to rebuild).
    """
    try:
        module = importlib.import_module(name)
    except ImportError:  # built without a compiler (or a source tree without build_ext)
        return None
    if version is not None and getattr(module, "VERSION", None) != version:
        warnings.warn(
            f"{name} ({module.__file__}) is a stale build (interface version {getattr(module, 'VERSION', None)}, "
            f"not {version}): using the pure path; rebuild it with `pip install -e .` or "
            "`python setup.py build_ext --inplace`",
            RuntimeWarning,
            stacklevel=2,
        )
        return None
    return module


def kernel(name: str) -> ModuleType | None:
    """The extension ``name`` for a caller that has no use for it when ``SMM_PURE`` forces the pure paths.

    Returns:
        None if :func:`pure_forced`, else :func:`extension` ``(name)`` (None if not built).
    """
    return None if pure_forced() else extension(name)
