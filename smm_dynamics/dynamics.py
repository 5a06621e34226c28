"""Floating-base dynamics of an SMM on Pinocchio's algorithms (CRBA, RNEA, ABA), zero gravity.

All functions take Pinocchio vectors of ``robot.model`` (see
:mod:`smm_dynamics.model.space_manipulator`): ``q`` (nq,), ``v``, ``a``, ``tau`` (nv,).
The equations of motion are ``M(q) a + c(q, v) = tau + J_B(q)^T w_B`` where
``w_B`` is an optional external wrench on the base. Each function also accepts
stacks ``q`` (N, nq) with ``v``/``a``/``tau`` (N, nv) (or (nv,), broadcast) and
returns a leading N axis.

Work buffers: each thread keeps one ``pin.Data`` per robot (:mod:`smm_dynamics._work`),
so calls without ``data=`` cost no allocation; ``data=robot.create_data()`` is
still accepted for explicit control and is checked (once) to belong to the
robot's model. Results are always fresh arrays (Pinocchio 4 returns copies).

Argument checks: every argument is checked on every call, and a bad one raises a named
error. On single calls the checks that cost most are folded into one test of the result:
the base pose and attitude of ``q`` (:func:`~smm_dynamics._checks.check_q_base`), the shapes
and dtypes of ``v``, ``tau``, ``a`` are checked first; the finiteness of the arm coordinates,
``v``, ``tau`` and ``a`` is that of Pinocchio's result (ABA and RNEA carry every input into
the root joint's rows, and from there into every row; ``tests/test_dynamics.py`` puts NaN,
inf and -inf at each entry of each argument on every bundled model), and only when the
result is not finite are the inputs tested one by one, so the error names the argument
(``q`` first) exactly as the separate checks did. ``mass_matrix`` keeps the exact check of
``q``; the base wrench is checked exactly (a planar root never reads ``fz, tau_x, tau_y``).
Where the optional extension ``smm_dynamics._native_checks`` is built (and ``SMM_PURE`` is not
set), one C call (``state_ok``) first tests ``q`` (every entry finite, unit attitude), ``v`` and
``tau`` / ``a`` (float64 arrays of the right shape, finite), and one (``finite``) the result: True
only for what the pure checks accept unchanged, False runs the pure checks above, which convert or
raise as before (:data:`smm_dynamics._checks.native`; ``tests/test_native_checks.py``). The same
module finds the buffer (``buffer``: the thread's own, or a ``data=`` already checked for the
robot in this thread) through a one-entry cache of this thread's ``Work``.

Batches: ``forward_dynamics``, ``inverse_dynamics`` and ``nonlinear_effects`` run
Pinocchio's parallel kernels (``pin.abaInParallel``, ``pin.rneaInParallel`` on a
``pin.ModelPool``) with ``threads=`` threads; Pinocchio 4.1 has no parallel CRBA,
so a ``mass_matrix`` batch loops ``pin.crba`` into one preallocated array. Single
calls pass the base wrench to Pinocchio as ``fext`` on the base body; the parallel
kernels take no ``fext``, so batches add it as the generalized force ``J_B^T w_B`` on
the root joint (its motion subspace is the identity in base axes; planar: rows
``fx, fy, tau_z``), equal to the ``fext`` route to 1e-12 (tested).
Every batch is checked against the memory budget before any work
(:func:`set_memory_budget`, ``SMM_MEMORY_BUDGET``; default 4 GiB).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics import _checks
from smm_dynamics._checks import (
    _TOL2,
    as_shaped,
    as_vector,
    blame_inputs,
    check_q,
    check_q_base,
    check_stack,
    finite_result,
    finite_rows,
    is_batch,
    memory_budget,
    set_memory_budget,
    stack,
    stack_rows,
)
from smm_dynamics._work import buffer, thread_data, work
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.model.space_manipulator import SpaceManipulator, as_robot

__all__ = [
    "MAX_THREADS",
    "base_wrench_forces",
    "forward_dynamics",
    "inverse_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "memory_budget",
    "nonlinear_effects",
    "set_memory_budget",
]

#: Largest ``threads=`` accepted by the batch kernels.
MAX_THREADS = 256

_ND = np.ndarray
_F64 = np.dtype(np.float64)
_isfinite = math.isfinite  # fast result test: sum(out.tolist()) is finite (finite_result's exact test otherwise)
_ONE = 1  # the default of threads=: identity test, the exact check runs for any other value
#: The single-call Pinocchio functions (one global look-up each on the compiled whole-call path).
_CRBA, _ABA_ONE, _RNEA_ONE = pin.crba, pin.aba, pin.rnea


def base_wrench_forces(robot: SpaceManipulator, base_wrench: npt.ArrayLike) -> pin.StdVec_Force:
    """Pinocchio ``fext`` vector holding a wrench on the base.

    Args:
        robot: The SpaceManipulator.
        base_wrench: ``[force (3), torque (3)]`` on the base, in base axes, about
            the base frame origin [N, N m], shape (6,). For planar models only
            ``fx, fy, tau_z`` do work; the other components are carried by the
            planar constraint.

    Returns:
        ``fext`` of length ``model.njoints``, in joint-local frames.
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm_dynamics.dynamics.base_wrench_forces")
    w = as_vector(base_wrench, 6, "base_wrench")
    fext = pin.StdVec_Force()
    fext.extend(pin.Force.Zero() for _ in range(robot.model.njoints))
    # the base body frame coincides with the root joint frame (placement identity)
    fext[1] = pin.Force(w[:3], w[3:])
    return fext


def check_threads(threads: Any) -> int:
    """``threads`` as an int in ``[1, MAX_THREADS]``.

    Raises:
        InvalidParameter: Not an integer (bools are not), or out of range.
    """
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or not 1 <= threads <= MAX_THREADS:
        raise InvalidParameter("threads", threads, f"must be an integer in [1, {MAX_THREADS}]")
    return int(threads)


def _wrench_tau(robot: SpaceManipulator, w: np.ndarray) -> np.ndarray:
    """Generalized force ``J_B^T w_B`` of base wrenches (..., 6): (..., nv), non-zero on the root rows only."""
    out = np.zeros((*w.shape[:-1], robot.nv))
    if robot.planar:
        out[..., :3] = w[..., [0, 1, 5]]
    else:
        out[..., :6] = w
    return out


def _fext(robot: SpaceManipulator, w: np.ndarray) -> pin.StdVec_Force:
    """This thread's ``fext`` for ``robot`` with the base wrench ``w`` (6,) on the base body (others zero).

    Same content as :func:`base_wrench_forces`, without building the vector on every call.
    """
    scratch = work(robot).scratch
    fext = scratch.get("fext")
    if fext is None:
        fext = scratch["fext"] = pin.StdVec_Force()
        fext.extend(pin.Force.Zero() for _ in range(robot.model.njoints))
    fext[1] = pin.Force(w[:3], w[3:])  # the base body frame is the root joint frame
    return fext


def _pool(robot: SpaceManipulator, threads: int) -> pin.ModelPool:
    """This thread's ``pin.ModelPool`` for ``robot`` with at least ``threads`` model/data pairs."""
    w = work(robot)
    if w.pool is None:
        w.pool = pin.ModelPool(robot.model, threads)
    elif w.pool.size() < threads:
        w.pool.resize(threads)
    return w.pool


@dataclass(frozen=True)
class _Kernel:
    """One of Pinocchio's parallel kernels as a batch of the toolkit uses it.

    Attributes:
        run: ``pin.abaInParallel`` or ``pin.rneaInParallel``.
        name: The toolkit function (for error messages and the memory budget).
        third: Name of the third per-configuration argument (``"tau"``, ``"a"``), or None
            for zero accelerations (nonlinear effects).
        wrench_sign: +1 if the base wrench adds to the input (ABA), -1 if it is subtracted
            from the output (RNEA).
        single: The single-configuration call (``pin.aba``, ``pin.rnea``), or None.
    """

    run: Callable[..., None]
    name: str
    third: str | None
    wrench_sign: float
    single: Callable[..., np.ndarray] | None = None


_ABA = _Kernel(pin.abaInParallel, "forward_dynamics", "tau", 1.0, pin.aba)
_RNEA = _Kernel(pin.rneaInParallel, "inverse_dynamics", "a", -1.0, pin.rnea)
_NLE = _Kernel(pin.rneaInParallel, "nonlinear_effects", None, 1.0)


def _parallel(
    robot: SpaceManipulator,
    kernel: _Kernel,
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    x: npt.ArrayLike,
    wrench: Any,
    threads: Any,
) -> np.ndarray:
    """``kernel.run(threads, pool, Q^T, V^T, X^T, out^T)`` on a checked batch; ``x`` unused if ``kernel.third`` is None.

    Pinocchio's parallel ABA uses its ``WORLD`` convention, the single call the
    ``LOCAL`` one: results agree to rounding (1e-14 relative, tested to 1e-12).
    """
    threads = check_threads(threads)
    nv = robot.nv
    Q, _ = check_stack(robot, q, budget=(kernel.name, 8 * (4 * nv + robot.nq)))  # V, X, wrench term, result
    N = Q.shape[0]
    V = stack_rows(v, nv, N, "v")
    X = np.zeros((N, nv)) if kernel.third is None else stack_rows(x, nv, N, kernel.third)
    W = None if wrench is None else stack_rows(wrench, 6, N, "base_wrench")
    if W is not None:  # exact: a planar root never reads fz, tau_x, tau_y (the result would not show them)
        finite_rows(W, base_wrench=W)
    if N == 0:
        return np.empty((0, nv))
    Xin = X + _wrench_tau(robot, W) if W is not None and kernel.wrench_sign > 0 else X
    out = np.empty((N, nv))
    kernel.run(threads, _pool(robot, threads), Q.T, V.T, Xin.T, out.T)  # column-major views: no copies
    if W is not None and kernel.wrench_sign < 0:
        out -= _wrench_tau(robot, W)
    inputs = {"v": V, "base_wrench": W}
    if kernel.third is not None:
        inputs[kernel.third] = X
    return finite_rows(out, **inputs)


def _pure_qvx(
    robot: SpaceManipulator, q: npt.ArrayLike, v: npt.ArrayLike, x: npt.ArrayLike, xname: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pure checks of a single call's ``q`` (nq,), ``v`` and ``x`` (nv,) (``tau`` or ``a``): the reference.

    ``q``: :func:`~smm_dynamics._checks.check_q_base` (arm coordinates through the result test);
    ``v``, ``x``: type, dtype and shape (finiteness through the result test).
    """
    q = check_q_base(robot, q)
    nv = robot.nv
    shape = (nv,)  # as_shaped's fast path inlined
    if type(v) is not _ND or v.dtype is not _F64 or v.shape != shape:
        v = as_shaped(v, nv, "v")
    if type(x) is not _ND or x.dtype is not _F64 or x.shape != shape:
        x = as_shaped(x, nv, xname)
    return q, v, x


def _dynamics(
    robot: SpaceManipulator,
    kernel: _Kernel,
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    x: npt.ArrayLike,
    base_wrench: npt.ArrayLike | None,
    data: pin.Data | None,
    threads: int,
) -> np.ndarray:
    """:func:`forward_dynamics` or :func:`inverse_dynamics` past the compiled whole call.

    ``kernel`` is ``_ABA`` (``x`` = ``tau``) or ``_RNEA`` (``x`` = ``a``): the batch through
    Pinocchio's parallel kernel, or the single call with the pure checks (the reference).
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, f"smm.{kernel.name}")
    if type(q) is not _ND or q.ndim != 1:
        if is_batch(robot, q):
            return _parallel(robot, kernel, q, v, x, base_wrench, threads)
    if threads is not _ONE:
        check_threads(threads)
    nc = _checks.native
    if nc is None or not nc.state_ok(q, robot.nq, robot.planar, _TOL2, robot.nv, v, x):
        q, v, x = _pure_qvx(robot, q, v, x, kernel.third)
    if nc is None:
        d = thread_data(robot) if data is None else buffer(robot, data)
    else:  # the thread's buffer, or data= once checked, through the C cache of this thread's Work
        d = nc.buffer(robot, data, work, buffer)
    inputs = {"q": q, "v": v, kernel.third: x}  # blamed in this order by finite_result
    if base_wrench is None:
        out = kernel.single(robot.model, d, q, v, x)
        if nc.finite(out) if nc is not None else _isfinite(sum(out.tolist())):
            return out
        return finite_result(out, **inputs)
    w = as_vector(base_wrench, 6, "base_wrench")  # exact: a planar root never reads fz, tau_x, tau_y
    out = kernel.single(robot.model, d, q, v, x, _fext(robot, w))
    return finite_result(out, **inputs, base_wrench=w)


def mass_matrix(robot: SpaceManipulator, q: npt.ArrayLike, *, data: pin.Data | None = None) -> np.ndarray:
    """Joint-space mass matrix ``M(q)``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,) or (N, nq).
        data: Optional work buffer from ``robot.create_data()``.

    Returns:
        ``M``, symmetric positive definite, shape (nv, nv) or (N, nv, nv), in
        Pinocchio's velocity layout (base linear and angular velocity in base axes first).

    Raises:
        ShapeError, InvalidParameter: Bad ``q`` (a stack's row is named).
        DataMismatch: ``data`` belongs to another model.
        BatchTooLarge: The stack of matrices would exceed the memory budget.
    """
    nc = _checks.native
    if nc is not None:  # the whole call in one C call; None for anything the path below must convert or refuse
        out = nc.call(_CRBA, robot, data, q)
        if out is not None:
            return out
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.mass_matrix")
    if type(q) is not _ND or q.ndim != 1:
        if is_batch(robot, q):
            return _mass_matrix_batch(robot, q, data)
    if nc is None or not nc.q_ok(q, robot.nq, robot.planar, _TOL2):  # the compiled check_q test, when built
        q = check_q(robot, q)  # exact: M does not read the last joint's coordinate through every row
    if nc is None:
        d = thread_data(robot) if data is None else buffer(robot, data)
    else:  # the thread's buffer, or data= once checked, through the C cache of this thread's Work
        d = nc.buffer(robot, data, work, buffer)
    return pin.crba(robot.model, d, q)


def _mass_matrix_batch(robot: SpaceManipulator, q: npt.ArrayLike, data: pin.Data | None) -> np.ndarray:
    """CRBA over a checked stack into one preallocated (N, nv, nv) array (no parallel CRBA in Pinocchio 4.1)."""
    nv = robot.nv
    Q, _ = check_stack(robot, q, budget=("mass_matrix", 8 * nv * nv))
    N = Q.shape[0]
    d, model, crba = buffer(robot, data), robot.model, pin.crba
    out = np.empty((N, nv, nv))
    nc = _checks.native
    if nc is not None and type(Q) is _ND and Q.dtype is _F64 and Q.flags.c_contiguous:  # the loop below, in C
        nc.rows_into(crba, model, d, Q, out)
        return out
    for i, qi in enumerate(Q):
        out[i] = crba(model, d, qi)
    return out


def nonlinear_effects(
    robot: SpaceManipulator, q: npt.ArrayLike, v: npt.ArrayLike, *, data: pin.Data | None = None, threads: int = 1
) -> np.ndarray:
    """Coriolis and centrifugal generalized forces ``c(q, v)`` (gravity is zero).

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,) or (N, nq).
        v: Velocity (nv,) or (N, nv).
        data: Optional work buffer.
        threads: Threads of the batch kernel (``pin.rneaInParallel`` with ``a = 0``).

    Returns:
        ``c``, shape (nv,) or (N, nv).
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.nonlinear_effects")
    if type(q) is not _ND or q.ndim != 1:
        if is_batch(robot, q):
            return _parallel(robot, _NLE, q, v, None, None, threads)
    if threads is not _ONE:
        check_threads(threads)
    q = check_q_base(robot, q)  # arm coordinates: through the result test (RNEA reads them into the root row)
    v = as_shaped(v, robot.nv, "v")
    out = pin.nonLinearEffects(robot.model, thread_data(robot) if data is None else buffer(robot, data), q, v)
    return out if _isfinite(sum(out.tolist())) else finite_result(out, q=q, v=v)


def forward_dynamics(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    tau: npt.ArrayLike,
    base_wrench: npt.ArrayLike | None = None,
    *,
    data: pin.Data | None = None,
    threads: int = 1,
) -> np.ndarray:
    """Acceleration from efforts (ABA): solves ``M a + c = tau + J_B^T w_B``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,) or (N, nq).
        v: Velocity (nv,) or (N, nv).
        tau: Generalized efforts (nv,) or (N, nv): base rows are a generalized
            force on the root joint (base axes), arm rows joint torques/forces [N m or N].
        base_wrench: Optional external wrench ``[force, torque]`` on the base, in
            base axes about the base frame origin, (6,) or (N, 6).
        data: Optional work buffer.
        threads: Threads of the batch kernel (``pin.abaInParallel``); ignored for one configuration.

    Returns:
        ``a``, shape (nv,) or (N, nv).

    Raises:
        ShapeError, InvalidParameter: Bad shapes or non-finite values (a stack's row is named),
            bad ``threads``.
        DataMismatch: ``data`` belongs to another model.
        BatchTooLarge: The batch would exceed the memory budget.
    """
    nc = _checks.native
    if nc is not None and base_wrench is None and threads is _ONE:  # the whole call in one C call, or None
        out = nc.call(_ABA_ONE, robot, data, q, v, tau)
        if out is not None:
            return out
    return _dynamics(robot, _ABA, q, v, tau, base_wrench, data, threads)


def inverse_dynamics(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    a: npt.ArrayLike,
    base_wrench: npt.ArrayLike | None = None,
    *,
    data: pin.Data | None = None,
    threads: int = 1,
) -> np.ndarray:
    """Efforts from acceleration (RNEA): ``tau = M a + c - J_B^T w_B``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,) or (N, nq).
        v: Velocity (nv,) or (N, nv).
        a: Acceleration (nv,) or (N, nv).
        base_wrench: Optional external wrench on the base (see :func:`forward_dynamics`).
        data: Optional work buffer.
        threads: Threads of the batch kernel (``pin.rneaInParallel``); ignored for one configuration.

    Returns:
        ``tau``, shape (nv,) or (N, nv). For a free-floating SMM (no base
        actuation) the base rows must vanish for ``a`` to be feasible.

    Raises:
        As :func:`forward_dynamics`.
    """
    nc = _checks.native
    if nc is not None and base_wrench is None and threads is _ONE:  # the whole call in one C call, or None
        out = nc.call(_RNEA_ONE, robot, data, q, v, a)
        if out is not None:
            return out
    return _dynamics(robot, _RNEA, q, v, a, base_wrench, data, threads)


def kinetic_energy(
    robot: SpaceManipulator, q: npt.ArrayLike, v: npt.ArrayLike, *, data: pin.Data | None = None
) -> float | np.ndarray:
    """Kinetic energy ``1/2 v^T M v`` [J]: a float, or shape (N,) for a batch."""
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.kinetic_energy")
    if is_batch(robot, q):
        return stack(robot, kinetic_energy, q, [(v, robot.nv, "v")], data=data)
    q = check_q_base(robot, q)  # arm coordinates and v: through the energy (every body's velocity reads them)
    v = as_shaped(v, robot.nv, "v")
    d = thread_data(robot) if data is None else buffer(robot, data)
    energy = float(pin.computeKineticEnergy(robot.model, d, q, v))
    if not math.isfinite(energy):  # a non-finite input, or finite v past ~1e150 overflowing v^T M v: never inf
        blame_inputs(q=q, v=v)
        raise InvalidParameter("result", energy, "kinetic energy is not finite although v is (overflow)")
    return energy
