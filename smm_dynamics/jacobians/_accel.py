"""Optional numba kernels for the algebra the momentum-constrained Jacobians do after Pinocchio (private).

The pure NumPy closed forms of :mod:`._core` are the reference and the default. The
accelerator is opt-in: when the environment variable ``SMM_NUMBA`` is ``1``, ``true``,
``yes`` or ``on`` (any case) and numba imports, :func:`kernels` returns compiled versions
of the same formulas. It is opt-in because its first use costs every process about 0.6 s
on an idle core and 2-5 s on a loaded one (importing numba, loading the cached kernels;
details below) against about 8 µs saved per single call: it pays off beyond roughly
10^5 single calls in one process, not for a command line run, a sweep worker or a
short script.

* the same 3x3 adjugate-over-determinant inverse as :func:`._inverse.inverse_one`, with
  the same acceptance test (``det^2 > 1e-28 prod |r_i|^2`` and no overflow); a
  configuration that fails it is handed back to the pure path, which takes the
  scaled inverse or raises the named error, so no check is lost;
* ``J* = (J_m - (J_w - L_w) W) - L_m`` with ``W = A_ww^-1 A_wm`` and ``L = (S A_v,rest) / m_T``
  (Titus 1998, Eqs. 115, 120-121), and the attitude-controlled ``J_rest - L`` (Eq. 141),
  element by element. They equal the NumPy results to rounding: the sums of
  ``W`` and ``(J_w - L_w) W`` have three terms, added in another order than BLAS may
  use (``tests/test_jacobians.py`` checks 1e-12 relative on several robots).

Inputs: single calls pass Pinocchio's arrays as returned, the 6-row centroidal
map ``A`` (rows ``P``, ``L_G``, world axes; planar models read rows 0, 1, 5) and
the stacked 6-row ``LOCAL_WORLD_ALIGNED`` frame Jacobians; stacks pass the arrays
:func:`._core.generalized_from` receives (already cut to the task). One float64
array ``meta`` says which rows to read (:func:`._frames.kernel_plan`,
:func:`._frames.selected_plan`): for output row ``r`` the row of ``J`` and the
row of ``A`` (linear momentum) it subtracts, or -1 for an angular row (the
selector ``S`` of :func:`._frames.linear_selector`).

Compilation: ``cache=True`` (numba's on-disk cache next to
:mod:`._accel_kernels`, or its user-wide cache directory); :func:`kernels` calls each
kernel once (:func:`_warm_up`), so compilation or cache loading happens there, once
per process: importing numba and loading the cached kernels took 2-5 s on the
loaded 2-core test machine, a compilation with an empty cache about 5 s more
(``docs/jacobians.md``). If numba is missing, disabled or fails to compile,
:func:`kernels` returns None (with one ``RuntimeWarning`` if it is installed but
broken) and the pure path runs.
"""

from __future__ import annotations

import os
import threading
import warnings
from types import ModuleType, SimpleNamespace
from typing import Any

__all__ = ["disabled", "kernels", "reset"]

_UNSET = object()
_state: Any = _UNSET
_lock = threading.Lock()


#: Values of ``SMM_NUMBA`` that switch the accelerator on (lower-cased); anything else leaves it off.
_ON = frozenset({"1", "true", "yes", "on"})


def disabled() -> bool:
    """True unless ``SMM_NUMBA`` is ``1``, ``true``, ``yes`` or ``on`` (any case): the accelerator is opt-in."""
    return os.environ.get("SMM_NUMBA", "").strip().lower() not in _ON


def kernels() -> SimpleNamespace | None:
    """The compiled kernels (built once per process), or None if numba is unavailable or disabled.

    Returns:
        Namespace with ``gjm(A, J, meta) -> out`` (shape (0, 0) if declined),
        ``attitude(A, J, meta) -> out`` and the stacked ``gjm_stack(A, J, meta) ->
        (out, first_bad)`` (leading N axis; ``first_bad = -1`` if every configuration
        passed), ``meta`` from :func:`._frames.kernel_plan` or :func:`._frames.selected_plan`;
        or None.
    """
    global _state
    state = _state
    if state is _UNSET:
        with _lock:
            if _state is _UNSET:
                _state = None if disabled() else _build()
            state = _state
    return state


def reset() -> None:
    """Forget the kernels so that the next :func:`kernels` call re-reads ``SMM_NUMBA`` (tests)."""
    global _state
    with _lock:
        _state = _UNSET


def _build() -> SimpleNamespace | None:
    """Import numba and the kernels; None on any failure (the pure path is always there)."""
    try:
        from smm_dynamics.jacobians import _accel_kernels as k

        _warm_up(k)  # compile (or load from the cache) now: a cache or compiler error surfaces here
        return SimpleNamespace(gjm=k.gjm, gjm_stack=k.gjm_stack, attitude=k.attitude)
    except ImportError:  # numba (or llvmlite) not installed: the optional accelerator is simply absent
        return None
    except Exception as exc:  # a broken numba / llvmlite install: say so once, then the pure path runs (tested)
        msg = f"numba kernels of smm_dynamics.jacobians unavailable ({exc!r}); using the NumPy path"
        warnings.warn(msg, RuntimeWarning, stacklevel=3)
        return None


def _warm_up(k: ModuleType) -> None:
    """Call every kernel once on a unit locked inertia, with the array types the Jacobians pass.

    Every caller passes C-contiguous float64 arrays (Pinocchio's results; stacks made
    contiguous first), so each kernel has one compiled signature.
    """
    import numpy as np

    A = np.zeros((6, 7))
    A[3:, 3:6] = np.eye(3)
    J = np.zeros((6, 7))
    meta = np.array([1.0, 0.0, 3.0, 0.0, 1.0, 2.0, 0.0, 1.0, 2.0])
    k.gjm(A, J, meta)
    k.attitude(A, J, meta)
    k.gjm_stack(np.stack([A, A]), np.stack([J, J]), meta)
