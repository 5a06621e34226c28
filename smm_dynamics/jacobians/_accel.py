"""The compiled kernels of the algebra the momentum-constrained Jacobians do after Pinocchio (private).

The kernels are the optional C extension :mod:`smm_dynamics.jacobians._native_gjm`
(``_native_gjm.c``, built by ``setup.py`` with ``optional=True``). When it is built,
they are the default; :func:`kernels` returns None, and the pure NumPy closed forms of
:mod:`._core` (the reference) run, when the extension is not built (a machine without a
C compiler installs and runs the pure path) or when the environment variable
``SMM_PURE`` is ``1``, ``true``, ``yes`` or ``on`` (any case; read at import, and again by
:func:`reset`).

* the same 3x3 adjugate-over-determinant inverse as :func:`._inverse.inverse_one`, with
  the same acceptance test (``det^2 > 1e-28 prod |r_i|^2`` and no overflow); a
  configuration that fails it is declined (``gjm`` returns False, ``gjm_stack`` the
  index of the first one) and handed to the pure path, which takes the scaled inverse or
  raises the named error, so no check is lost;
* ``J* = (J_m - (J_w - L_w) W) - L_m`` with ``W = A_ww^-1 A_wm`` and ``L = (S A_v,rest) / m_T``
  (Titus 1998, Eqs. 115, 120-121), and the attitude-controlled ``J_rest - L`` (Eq. 141),
  element by element. They equal the NumPy results to rounding: the sums of
  ``W`` and ``(J_w - L_w) W`` have three terms, added in another order than BLAS may
  use (``tests/test_jacobians.py`` checks 1e-12 relative on several robots).

Calls: ``gjm(A, J, meta, out[, i]) -> bool``, ``attitude(A, J, meta, out[, i]) -> True``,
``gjm_stack(A, J, meta, out) -> int`` (first declined index, -1 if none) and
``attitude_stack(A, J, meta, out) -> -1``, each writing into the caller's ``out``
(``np.empty``; (m, n_arm) for the GJM, (m, k + n_arm) for the attitude-controlled
Jacobian, with a leading N axis on a stack; with the index ``i``, one configuration
into ``out[i]`` of a stack, the batch loop of :func:`._batch.fused`). Inputs are C-contiguous float64 arrays
(checked through the buffer protocol, ``ValueError`` otherwise: a programming error,
never reached from the public functions): single calls pass Pinocchio's arrays as
returned, the 6-row centroidal map ``A`` (rows ``P``, ``L_G``, world axes; planar models
read rows 0, 1, 5) and the stacked 6-row ``LOCAL_WORLD_ALIGNED`` frame Jacobians; stacks
pass the same arrays with a leading N axis, or the arrays :func:`._core.generalized_from`
receives (already cut to the task). One float64 array ``meta`` says which rows to read
(:func:`._frames.kernel_plan`, :func:`._frames.selected_plan`): for output row ``r`` the
row of ``J`` and the row of ``A`` (linear momentum) it subtracts, or -1 for an angular
row (the selector ``S`` of :func:`._frames.linear_selector`); every index is checked
against the shapes in C before any read.
"""

from __future__ import annotations

from types import ModuleType

from smm_dynamics._native import extension, pure_forced

__all__ = ["backend", "disabled", "kernels", "native", "reset"]


def disabled() -> bool:
    """True if ``SMM_PURE`` is ``1``, ``true``, ``yes`` or ``on`` (any case): the pure NumPy path is forced."""
    return pure_forced()


def _load() -> ModuleType | None:
    """The extension, or None if it is not built (the pure path runs) or ``SMM_PURE`` forces the pure path."""
    return None if disabled() else extension("smm_dynamics.jacobians._native_gjm")


#: The C kernels, or None: read once, at import (and again by :func:`reset`); one global look-up on the hot paths.
native: ModuleType | None = _load()


def kernels() -> ModuleType | None:
    """The C kernels (:mod:`._native_gjm`), or None if the extension is not built or ``SMM_PURE`` forces the pure path.

    Returns:
        The extension module, with ``gjm``, ``gjm_stack``, ``attitude`` and
        ``attitude_stack`` (see the module docstring), ``meta`` from
        :func:`._frames.kernel_plan` or :func:`._frames.selected_plan`; or None.
    """
    return native


def backend() -> str:
    """``"C"`` if :func:`kernels` returns the extension, else ``"NumPy"`` (benchmark records)."""
    return "NumPy" if native is None else "C"


def reset() -> None:
    """Read ``SMM_PURE`` again and load or drop the kernels accordingly (tests)."""
    global native
    native = _load()
