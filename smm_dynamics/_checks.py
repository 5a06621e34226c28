"""Argument checks and the batch loop shared by the state functions (private)."""

from __future__ import annotations

import math
import os
import struct
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from smm_dynamics._native import extension, pure_forced
from smm_dynamics._work import buffer, work
from smm_dynamics.exceptions import BatchTooLarge, InvalidParameter, ShapeError

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "DEFAULT_MEMORY_BUDGET",
    "as_shaped",
    "as_vector",
    "blame_inputs",
    "check_batch_size",
    "check_q",
    "check_q_base",
    "check_stack",
    "finite_result",
    "finite_rows",
    "is_batch",
    "memory_budget",
    "native",
    "real_finite",
    "real_scalar",
    "row_name",
    "set_memory_budget",
    "stack",
    "stack_rows",
]

#: Tolerance on the norm of the base attitude quaternion (or cos/sin pair).
UNIT_TOL = 1e-6
#: Bound on ``|n2 - 1|`` for the squared norm ``n2`` of the attitude (norm within 1e-6 of 1).
_TOL2 = 2 * UNIT_TOL

# --------------------------------------------------------------------------- compiled fast path
# smm_dynamics/_native_checks.c (built by setup.py where a C compiler exists) answers in one call
# what the pure fast tests below answer: True only for arguments the pure checks accept unchanged;
# on False the pure checks run and convert, or raise their named error. The pure path is the reference.

#: Interface version of the extension this module calls (its ``VERSION``); another (a stale build) is not used.
NATIVE_VERSION = 2

_compiled = extension("smm_dynamics._native_checks", NATIVE_VERSION)

#: The compiled checks (``q_ok``, ``vec_ok``, ``state_ok``, ``finite``; with ``finite_halves`` for ``momentum``'s
#: result, ``buffer`` for the work buffer of the single calls, and ``call`` / ``call_halves`` for a whole
#: single call), or None for the pure path: read once, at import (``SMM_PURE`` set to 1/true/yes/on, or the
#: extension not built, gives None).
native = None if pure_forced() else _compiled


def bind_robot_type(robot_type: type) -> None:
    """Give the compiled whole-call path the one robot type it accepts (``SpaceManipulator``, at its definition).

    ``native.call(fn, robot, data, q, *vectors)`` runs ``fn(robot.model, buffer, q, *vectors)`` for a
    robot of exactly this type whose arguments pass the fast tests of :func:`check_q` and
    :func:`as_shaped` unchanged, with the buffer :func:`~smm_dynamics._work.buffer` gives, and
    returns the result if it is finite; it answers None for anything else (another type, a batch,
    an argument to convert or refuse, a non-finite result), and the caller's Python path decides.
    """
    if _compiled is not None:
        import pinocchio as pin

        _compiled.bind(robot_type, work, buffer, _TOL2, pin.computeCentroidalMomentum)


def _use_native(on: bool) -> bool:
    """Switch the compiled fast path on (if built) or off for this process; return whether it was on (tests)."""
    global native
    was = native is not None
    native = _compiled if on else None
    return was


def _all_finite(vals: list[float]) -> bool:
    """True if every value is finite: one cheap sum, exact check only if the sum is not finite."""
    total = sum(vals)  # NaN or inf iff an element is, or on overflow past 1e308
    return total - total == 0.0 or all(map(math.isfinite, vals))


_F64 = np.dtype(np.float64)
_ND = np.ndarray  # one global look-up instead of two on the single-call paths
#: Readers of the base coordinates of a C-contiguous float64 ``q``: free-flyer (7) and planar (4) roots.
_BASE7 = struct.Struct("7d").unpack_from
_BASE4 = struct.Struct("4d").unpack_from


def check_q(robot: SpaceManipulator, q: npt.ArrayLike, name: str = "q") -> np.ndarray:
    """Return ``q`` as a float array (nq,) after checking shape, finiteness and the unit attitude.

    The attitude part (quaternion ``q[3:7]``, or ``cos/sin`` pair ``q[2:4]`` of a
    planar root) must have unit norm to ``1e-6``; it is never renormalised silently.
    Cost: about 0.5 µs for a float64 array of the right shape (one ``tolist``, one
    sum, four products; more when measured inside a call, after Pinocchio has run);
    the exact checks run only when that fast test fails. With the compiled checks
    (:data:`native`) one C call answers the fast test first (about 0.1 µs).
    """
    nc = native
    if nc is not None and nc.q_ok(q, robot.nq, robot.planar, _TOL2):
        return q
    if type(q) is not _ND or q.dtype is not _F64:
        q = _real_array(q, name)
    if q.shape != (robot.nq,):
        raise ShapeError(name, f"({robot.nq},) for model {robot.name!r}", q.shape)
    vals = q.tolist()
    if robot.planar:
        c = vals[2]
        s_ = vals[3]
        n2 = c * c + s_ * s_
    else:  # indexing, not vals[3:7] unpacked: 0.1 µs less
        x = vals[3]
        y = vals[4]
        z = vals[5]
        w = vals[6]
        n2 = x * x + y * y + z * z + w * w
    total = sum(vals)  # NaN or inf iff an element is (or on overflow past 1e308: exact check below)
    if not abs(n2 + (total - total) - 1.0) <= _TOL2:  # `not <=`: a NaN fails it
        _q_error(robot, vals, n2, name)
    return q


def check_q_base(robot: SpaceManipulator, q: npt.ArrayLike, name: str = "q") -> np.ndarray:
    """:func:`check_q` for callers whose result reads every arm coordinate: those are left to the result test.

    Checks the shape, the finiteness of the base position and the unit attitude (which
    also refuses a non-finite attitude); the arm coordinates ``q[n_base_q:]`` are *not*
    tested here. Only for the recursive algorithms whose output is non-finite whenever
    an arm coordinate is (ABA, RNEA, the centroidal momentum): there ``q_k`` enters the
    joint placement ``liMi`` of joint ``k``, whose action carries it, through general
    3x3 products (``0 * nan`` and ``0 * inf`` are NaN), into the root's quantities
    (bias force, articulated inertia, total momentum) and from there into every
    output row; the caller then tests the result with :func:`finite_result`, naming
    ``q`` first, so the error is the one :func:`check_q` raises. The base pose does not
    go through a parent's ``liMi`` (the root's placement is the world frame), hence
    its explicit test. ``tests/test_dynamics.py`` puts NaN, inf and -inf at every
    coordinate of every bundled model. Cost: about 0.2 µs less than :func:`check_q` (no
    ``tolist`` and no sum over ``q``; the base coordinates are read with ``struct``). The
    compiled :func:`check_q` test, when built, answers first (it also tests the arm coordinates:
    on a non-finite one it says False and the test below runs, as without it).
    """
    nc = native
    if nc is not None and nc.q_ok(q, robot.nq, robot.planar, _TOL2):
        return q
    if type(q) is not _ND or q.dtype is not _F64:
        q = _real_array(q, name)
    if q.shape != (robot.nq,):
        raise ShapeError(name, f"({robot.nq},) for model {robot.name!r}", q.shape)
    read = _BASE4 if robot.planar else _BASE7  # the base coordinates from the buffer: half the cost of tolist()
    try:
        base = read(q)
    except ValueError:  # not C-contiguous (a strided view): the same test on a contiguous copy
        q = np.ascontiguousarray(q)
        base = read(q)
    if robot.planar:
        x, y, c, s_ = base
        n2, p = c * c + s_ * s_, x + y
    else:
        x, y, z, qx, qy, qz, qw = base
        n2, p = qx * qx + qy * qy + qz * qz + qw * qw, x + y + z
    if not abs(n2 + (p - p) - 1.0) <= _TOL2:  # p - p is 0 unless the position is not finite (or overflows)
        _q_error(robot, q.tolist(), n2, name)
    return q


def _q_error(robot: SpaceManipulator, vals: list[float], n2: float, name: str) -> None:
    """Raise the exact error for a ``q`` that failed the fast test (returns if it was a false alarm)."""
    if not all(map(math.isfinite, vals)):
        raise InvalidParameter(name, vals, "must be finite")
    if not abs(n2 - 1.0) <= _TOL2:
        what = "cos/sin pair q[2:4]" if robot.planar else "quaternion q[3:7]"
        raise InvalidParameter(name, vals, f"base attitude {what} has norm {math.sqrt(n2):.9g}, not 1")


def _real_array(x: npt.ArrayLike, name: str) -> np.ndarray:
    """``x`` as a float64 array; InvalidParameter unless it holds real numbers (bool, int, float) in a regular shape."""
    try:
        a = np.asarray(x)
    except (TypeError, ValueError, OverflowError, RecursionError) as exc:
        raise InvalidParameter(name, _brief(x), f"not a numeric array ({_brief(exc)})") from None
    if a.dtype.kind not in "biuf":
        raise InvalidParameter(name, _brief(x), f"must be real numbers, got dtype {a.dtype}")
    return a.astype(float)


def _brief(x: Any) -> str:
    """A short description of a value for error messages (never its whole text)."""
    try:
        s = repr(x)
    except Exception:  # a hostile __repr__ must not replace the real error
        s = f"<{type(x).__name__}>"
    return s if len(s) <= 200 else s[:197] + "..."


def real_finite(x: npt.ArrayLike, name: str) -> np.ndarray:
    """``x`` as a new finite float64 array of any shape; InvalidParameter if it is not one.

    Covers what ``np.array(x, dtype=float)`` lets escape: ragged or deep nesting, integers past
    the float range (``10**400``), strings, objects, NaN and inf.
    """
    a = _real_array(x, name)
    if not np.isfinite(a).all():
        raise InvalidParameter(name, _brief(x), "must be finite")
    return a


def real_scalar(x: npt.ArrayLike, name: str) -> float:
    """``x`` as a finite float: one real number (a 0-d array too); InvalidParameter otherwise."""
    if isinstance(x, float) and math.isfinite(x):  # fast path; numpy's float64 is a float
        return float(x)
    a = real_finite(x, name)
    if a.shape != ():
        raise InvalidParameter(name, _brief(x), "must be a scalar (one number)")
    return float(a)


def as_vector(x: npt.ArrayLike, n: int, name: str) -> np.ndarray:
    """Return ``x`` as a finite float array of shape (n,)."""
    nc = native
    if nc is not None and nc.vec_ok(x, n):
        return x
    if type(x) is not np.ndarray or x.dtype is not _F64:
        x = _real_array(x, name)
    if x.shape != (n,):
        raise ShapeError(name, f"({n},)", x.shape)
    if not _all_finite(x.tolist()):
        raise InvalidParameter(name, x.tolist(), "must be finite")
    return x


def as_shaped(x: npt.ArrayLike, n: int, name: str) -> np.ndarray:
    """Return ``x`` as a float array of shape (n,), *without* the finiteness check.

    For arguments whose non-finite values always propagate to the result (linear
    terms such as ``v``, ``tau``): callers check the result with :func:`finite_result`,
    which names the offending argument; this halves the per-call overhead.
    """
    if type(x) is not np.ndarray or x.dtype is not _F64:
        x = _real_array(x, name)
    if x.shape != (n,):
        raise ShapeError(name, f"({n},)", x.shape)
    return x


def finite_vector(y: np.ndarray) -> bool:
    """All entries of the float vector ``y`` finite: ``y . y`` is (about 0.5 µs), else the exact test (past 1e154)."""
    return math.isfinite(y @ y) or bool(np.isfinite(y).all())


def finite_result(out: np.ndarray, **inputs: np.ndarray) -> np.ndarray:
    """Return ``out`` (a vector) if finite; otherwise raise naming the first non-finite input.

    Fast test: the sum of the entries as Python floats is finite (NaN or inf iff an entry is,
    or on overflow past 1e308, which the exact test then clears; Python floats overflow without
    NumPy's RuntimeWarning); the compiled test first when built.
    """
    nc = native
    if nc is not None and nc.finite(out):
        return out
    if math.isfinite(sum(out.tolist())) or np.isfinite(out).all():
        return out
    blame_inputs(**inputs)
    raise InvalidParameter("result", out.tolist(), "is not finite although the inputs are (overflow?)")


def blame_inputs(**inputs: np.ndarray | None) -> None:
    """Raise InvalidParameter naming the first non-finite input (in argument order); return if all are finite."""
    for name, x in inputs.items():
        if x is not None and not np.isfinite(x).all():
            raise InvalidParameter(name, x.tolist(), "must be finite")


def is_batch(robot: SpaceManipulator, q: npt.ArrayLike) -> bool:
    """True if ``q`` is a stack of configurations (N, nq); InvalidParameter if it is not an array at all."""
    if type(q) is np.ndarray:
        return q.ndim == 2
    try:
        return np.ndim(q) == 2
    except (TypeError, ValueError, OverflowError, RecursionError) as exc:
        raise InvalidParameter("q", _brief(q), f"not a numeric array ({_brief(exc)})") from None


# --------------------------------------------------------------------------- batches

#: Default memory budget of one batch call [bytes] (4 GiB); override with
#: :func:`set_memory_budget` or the environment variable ``SMM_MEMORY_BUDGET`` (bytes).
DEFAULT_MEMORY_BUDGET = 4 * 2**30

_budget: list[int | None] = [None]


def set_memory_budget(nbytes: int | None) -> None:
    """Set the memory budget of one batch call [bytes]; None restores the default (or ``SMM_MEMORY_BUDGET``).

    Raises:
        InvalidParameter: Not an integer >= 1.
    """
    if nbytes is not None and (isinstance(nbytes, bool) or not isinstance(nbytes, (int, np.integer)) or nbytes < 1):
        raise InvalidParameter("nbytes", nbytes, "must be an integer number of bytes >= 1, or None")
    _budget[0] = None if nbytes is None else int(nbytes)


def _parse_size(text: str, name: str) -> int:
    """Bytes from ``text``: ASCII digits, optionally with a binary suffix (``512M``, ``4G``)."""
    scale = {"K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}.get(text[-1:].upper(), 1)
    digits = text[:-1] if scale > 1 else text
    if not (digits.isascii() and digits.isdigit() and int(digits) >= 1):
        raise InvalidParameter(name, text, "must be a positive integer number of bytes, optionally with K/M/G/T")
    return int(digits) * scale


def memory_budget(budget: float | None = None, *, default: int = DEFAULT_MEMORY_BUDGET) -> int:
    """The memory budget of one call [bytes]: the one reader of ``SMM_MEMORY_BUDGET``.

    Order: ``budget`` if given, else :func:`set_memory_budget`'s value, else ``$SMM_MEMORY_BUDGET``
    (bytes, or a number with a binary suffix: ``512M``, ``4G``), else ``default`` (batches: 4 GiB;
    workspace maps pass half the memory available).

    Raises:
        InvalidParameter: ``budget`` or ``SMM_MEMORY_BUDGET`` is not a positive finite size.
    """
    if budget is not None:
        if isinstance(budget, bool) or not isinstance(budget, int | float | np.integer | np.floating):
            raise InvalidParameter("memory_budget", budget, "must be a positive, finite number of bytes")
        if not (math.isfinite(budget) and budget >= 1):
            raise InvalidParameter("memory_budget", budget, "must be a positive, finite number of bytes")
        return int(budget)
    if _budget[0] is not None:
        return _budget[0]
    env = os.environ.get("SMM_MEMORY_BUDGET")
    return int(default) if env is None else _parse_size(env, "SMM_MEMORY_BUDGET")


def check_batch_size(name: str, n: int, bytes_per_item: int) -> None:
    """Refuse, before any work, a batch of ``n`` items needing ``bytes_per_item`` each beyond the budget.

    Raises:
        BatchTooLarge: ``n * bytes_per_item`` exceeds :func:`memory_budget`.
    """
    estimate = int(n) * int(bytes_per_item)
    budget = memory_budget()
    if estimate > budget:
        raise BatchTooLarge(name, int(n), estimate, budget)


def check_stack(
    robot: SpaceManipulator, q: npt.ArrayLike, name: str = "q", *, budget: tuple[str, int] | None = None
) -> tuple[np.ndarray, bool]:
    """Validate one configuration (nq,) or a stack (N, nq), vectorised.

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s).
        name: Argument name for error messages.
        budget: ``(function name, bytes per configuration)``: the memory budget is
            checked right after the shape, before any other work.

    Returns:
        ``(Q, batch)``: ``Q`` of shape (N, nq) (N = 1 for a single configuration),
        and whether the input was a stack.

    Raises:
        BatchTooLarge: Over the memory budget (with ``budget``).
        ShapeError: Wrong shape (ragged nesting is an InvalidParameter).
        InvalidParameter: Non-numeric or non-finite values, or a base attitude
            (quaternion or cos/sin pair) whose norm differs from 1 by more than
            1e-6; a stack's row is named (``q[3]``).
    """
    Q = q if type(q) is np.ndarray and q.dtype is _F64 else _real_array(q, name)
    nq = robot.nq
    batch = Q.ndim == 2
    if Q.shape[-1:] != (nq,) or not 1 <= Q.ndim <= 2:
        raise ShapeError(name, f"({nq},) or (N, {nq}) for model {robot.name!r}", Q.shape)
    if Q.ndim == 1:
        Q = Q[None, :]
    if budget is not None:
        check_batch_size(budget[0], Q.shape[0], budget[1])
    if not np.isfinite(Q).all():
        bad = int(np.argwhere(~np.isfinite(Q).all(axis=1))[0, 0])
        raise InvalidParameter(row_name(name, bad, batch), Q[bad].tolist(), "must be finite")
    att = Q[:, 2:4] if robot.planar else Q[:, 3:7]
    n2 = np.einsum("ij,ij->i", att, att)
    off = np.abs(n2 - 1.0) > 2 * UNIT_TOL
    if off.any():
        bad = int(np.argmax(off))
        what = "cos/sin pair q[2:4]" if robot.planar else "quaternion q[3:7]"
        raise InvalidParameter(
            row_name(name, bad, batch), Q[bad].tolist(), f"base attitude {what} has norm {np.sqrt(n2[bad]):.9g}, not 1"
        )
    return Q, batch


def row_name(name: str, i: int, batch: bool) -> str:
    """Argument name for an error, with the row of a stack: ``q[3]``."""
    return f"{name}[{i}]" if batch else name


def stack_rows(x: npt.ArrayLike, width: int, N: int, name: str) -> np.ndarray:
    """Per-configuration vectors of a batch: (N, width), or (width,) broadcast; float64, finiteness not checked.

    Raises:
        ShapeError: Any other shape. InvalidParameter: not real numbers.
    """
    X = x if type(x) is np.ndarray and x.dtype is _F64 else _real_array(x, name)
    if X.shape == (width,):
        return np.broadcast_to(X, (N, width))
    if X.shape != (N, width):
        raise ShapeError(name, f"({N}, {width}) or ({width},) to go with q of {N} configurations", X.shape)
    return X


def finite_rows(out: np.ndarray, **inputs: np.ndarray | None) -> np.ndarray:
    """Return the stacked result ``out`` (N, ...) if finite; otherwise raise naming the input and its row."""
    if np.isfinite(out).all():
        return out
    for name, X in inputs.items():
        if X is not None and not np.isfinite(X).all():
            bad = int(np.argwhere(~np.isfinite(X).reshape(X.shape[0], -1).all(axis=1))[0, 0])
            raise InvalidParameter(f"{name}[{bad}]", X[bad].tolist(), "must be finite")
    bad = int(np.argwhere(~np.isfinite(out).reshape(out.shape[0], -1).all(axis=1))[0, 0])
    raise InvalidParameter(f"result[{bad}]", out[bad].tolist(), "is not finite although the inputs are (overflow?)")


def stack(
    robot: SpaceManipulator,
    fn: Callable[..., Any],
    q: npt.ArrayLike,
    others: Sequence[tuple[Any, int, str]] = (),
    data: Any = None,
    **kwargs: Any,
) -> Any:
    """Apply ``fn(robot, q_i, *others_i, data=data, **kwargs)`` over a batch and stack the results.

    Args:
        robot: The SpaceManipulator.
        fn: Single-configuration function.
        q: Configurations, shape (N, nq).
        others: ``(array, width, name)`` per extra per-configuration argument of
            shape (N, width) or (width,) (or None, passed through).
        data: The caller's work buffer (checked to belong to the robot), or None for the thread's.
        **kwargs: Passed to ``fn``.

    Returns:
        Stacked results (arrays get a leading N axis; tuples are stacked element-wise).

    Raises:
        BatchTooLarge: The stacked results would exceed the memory budget
            (estimated from the first result, before the others are computed).
    """
    Q, _ = check_stack(robot, q, budget=(getattr(fn, "__name__", "batch"), 8 * robot.nq))
    N = Q.shape[0]
    arrays = [None if x is None else stack_rows(x, width, N, name) for x, width, name in others]
    data = buffer(robot, data)
    if N == 0:  # evaluate once at the neutral configuration for the result's type and shapes
        zeros = (None if X is None else np.zeros(width) for X, (_, width, _) in zip(arrays, others, strict=True))
        probe = fn(robot, robot.neutral(), *zeros, data=data, **kwargs)
        if isinstance(probe, tuple):
            return type(probe)(*(np.empty((0, *np.shape(p))) for p in probe))
        return np.empty((0, *np.shape(probe)))
    first = fn(robot, Q[0], *(None if X is None else X[0] for X in arrays), data=data, **kwargs)
    parts = first if isinstance(first, tuple) else (first,)
    check_batch_size(getattr(fn, "__name__", "batch"), N, 2 * sum(np.asarray(p).nbytes for p in parts))
    out = [first]
    out += [fn(robot, Q[i], *(None if X is None else X[i] for X in arrays), data=data, **kwargs) for i in range(1, N)]
    if isinstance(first, tuple):
        return type(first)(*(np.stack(parts) for parts in zip(*out, strict=True)))
    return np.stack(out)


# --------------------------------------------------------------------------- parameter validators
# The one family of validators for scalar and small-vector parameters (options, gains, geometry):
# each returns the checked value as float / float array or raises InvalidParameter (ShapeError for
# a wrong shape) naming the argument. Strings and booleans are never read as numbers.


def numbers(name: str, value: Any) -> np.ndarray:
    """``value`` as a float64 array; InvalidParameter for strings, booleans, objects or ragged nesting."""
    if type(value) is np.ndarray and value.dtype is _F64:
        return value
    if isinstance(value, (bool, np.bool_, np.ndarray)) and np.asarray(value).dtype.kind == "b":
        raise InvalidParameter(name, _brief(value), "must be numbers (not strings or booleans)")
    if type(value) in (list, tuple) and _has_bool(value):
        raise InvalidParameter(name, _brief(value), "must be numbers (not strings or booleans)")
    return _real_array(value, name)


def _has_bool(value: Sequence[Any]) -> bool:
    """True if a (nested) list or tuple holds a bool (numpy would silently read it as 0 or 1)."""
    for x in value:
        t = type(x)
        if t is float or t is int:
            continue
        if t is bool or t is np.bool_ or (t in (list, tuple) and _has_bool(x)):
            return True
    return False


def finite_array(name: str, value: npt.ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float64 array of exactly ``shape`` with finite entries (a float64 array is not copied).

    Raises:
        ShapeError: Another shape (the message names ``name``).
        InvalidParameter: Not numbers (strings, booleans, ragged nesting), or a NaN or infinite entry.
    """
    a = numbers(name, value)
    if a.shape != shape:
        raise ShapeError(name, str(shape), a.shape)
    if not np.isfinite(a).all():  # exact (a.sum() is no cheaper, and warns on overflow)
        raise InvalidParameter(name, a.tolist(), "must be finite")
    return a


def vec3(name: str, value: npt.ArrayLike, *, bound: float | None = None, unit: str = "m") -> np.ndarray:
    """``value`` as a finite float64 3-vector, each component within ``+-bound`` [``unit``] if given.

    Raises:
        ShapeError: Not of shape (3,).
        InvalidParameter: Not numbers, a non-finite entry, or a component beyond ``bound``.
    """
    v = finite_array(name, value, (3,))
    if bound is not None and np.abs(v).max() > bound:
        raise InvalidParameter(name, v.tolist(), f"components must be within +-{bound:g} {unit}")
    return v


def positive(name: str, value: Any, *, allow_zero: bool = False, bound: float | None = None, unit: str = "") -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``), at most ``bound`` [``unit``] if given.

    Raises:
        InvalidParameter: Not one number (strings and booleans are not numbers), not finite,
            below the lower limit or above ``bound``.
    """
    if type(value) is float:
        v = value
    elif type(value) is int and -(2**53) <= value <= 2**53:  # exactly a float
        v = float(value)
    else:
        a = numbers(name, value)
        if a.shape != ():
            raise InvalidParameter(name, _brief(value), "must be a number" + (f" [{unit}]" if unit else ""))
        v = float(a)
    low = ">= 0" if allow_zero else "> 0"
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero) or (bound is not None and v > bound):
        limits = f"finite, {low} and <= {bound:g}" if bound is not None else f"finite and {low}"
        raise InvalidParameter(name, value, f"must be {limits}" + (f" {unit}" if unit else ""))
    return v


__all__ += ["finite_array", "numbers", "positive", "vec3"]


def positive_fields(obj: Any, **allow_zero: bool) -> None:
    """Check, in ``__post_init__`` of a frozen dataclass, each named field with :func:`positive`.

    ``allow_zero[name]`` says whether the field may be 0; each field is replaced by its float value.

    Raises:
        InvalidParameter: A field that is not a finite number > 0 (>= 0), named by the field.
    """
    for name, zero in allow_zero.items():
        object.__setattr__(obj, name, positive(name, getattr(obj, name), allow_zero=zero))


__all__ += ["positive_fields"]
