"""Batch machinery shared by the Jacobian, task-priority and reduced-dynamics modules (private).

The per-configuration Pinocchio loops that stack their results (``collect``:
mass-matrix rows; ``collect_centroidal``: centroidal momentum map and end-effector
Jacobians) and the chunked single/batch dispatcher. Argument checks live in
:mod:`._args`, frames and task rows in :mod:`._frames`, the small inverses in
:mod:`._inverse` (re-exported here).

Batch path: Pinocchio is called per configuration. With the C kernels of :mod:`._accel`
(the default when the extension is built) each configuration's two fresh arrays go straight
to the kernel, which writes its row of the result (:func:`fused`); on the pure path the
results are written into preallocated stacks and the NumPy closed forms run once per chunk
on the stack (leading N axis). Single path (:func:`single`): the C kernel, or the same
closed forms on 2-D arrays (a handful of NumPy calls, no Python loops), with this thread's
work buffer (:mod:`smm_dynamics._work`).
"""

from __future__ import annotations

from array import array
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics import _checks
from smm_dynamics._checks import check_batch_size, check_q, check_stack, is_batch
from smm_dynamics._work import buffer, work
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.jacobians import _accel
from smm_dynamics.jacobians._accel import kernels
from smm_dynamics.jacobians._frames import (
    PLANAR_ROWS,
    TASKS,
    Frames,
    frame_ids,
    layout,
    linear_selector,
    stacked_rows,
    task_layout,
    task_rows,
)
from smm_dynamics.jacobians._inverse import inverse_one, inverse_small, solve_batched

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator


_F64 = np.dtype(np.float64)  # the canonical float64 dtype: the compiled loop takes exactly it

__all__ = [
    "CHUNK",
    "TASKS",
    "chunked",
    "chunked_with_positions",
    "collect",
    "collect_centroidal",
    "finish",
    "frame_ids",
    "fused",
    "inverse_one",
    "inverse_small",
    "linear_selector",
    "select_rows",
    "single",
    "solve_batched",
    "stacked_rows",
    "task_layout",
    "task_rows",
]


def collect(
    robot: SpaceManipulator, Q: np.ndarray, *, data: pin.Data | None = None, n_rows: int | None = None
) -> np.ndarray:
    """Run ``pin.crba`` per configuration and stack the first rows of the mass matrix.

    Args:
        robot: The SpaceManipulator.
        Q: Checked configurations, shape (N, nq).
        data: Optional work buffer.
        n_rows: How many rows to keep; default ``n_base_v`` (the base rows: the
            spatial momentum map at the base frame, base axes); ``nv`` for the full matrix.

    Returns:
        Shape (N, n_rows, nv).

    Raises:
        BatchTooLarge: The stack would exceed the memory budget.
    """
    model = robot.model
    data = buffer(robot, data)
    nb = robot.n_base_v if n_rows is None else int(n_rows)
    check_batch_size("mass-matrix rows", Q.shape[0], 8 * nb * model.nv)
    crba = pin.crba
    Ms = np.empty((Q.shape[0], nb, model.nv))
    for i in range(Q.shape[0]):
        Ms[i] = crba(model, data, Q[i])[:nb]
    return Ms


def collect_centroidal(
    robot: SpaceManipulator,
    Q: np.ndarray,
    *,
    data: pin.Data | None = None,
    with_positions: bool = False,
    fids: tuple[int, ...] | None = None,
) -> tuple[np.ndarray, ...]:
    """Centroidal momentum map and 6-row end-effector Jacobians, stacked, from one kinematic pass each.

    ``pin.computeCentroidalMap`` fills the joint Jacobians ``data.J`` on its way,
    so ``pin.getFrameJacobian`` reads each end-effector Jacobian without another
    forward pass. The same two calls also leave the system CoM in
    ``data.com[0]`` (``computeCentroidalMap``) and the end-effector placement in
    ``data.oMf[fid]`` (``getFrameJacobian``), equal to ``pin.centerOfMass`` and
    ``pin.updateFramePlacement`` to rounding (tests/test_jacobians.py), so
    ``with_positions=True`` returns them from the same pass.

    Args:
        robot: The SpaceManipulator.
        Q: Checked configurations, shape (N, nq).
        data: Optional work buffer.
        with_positions: Also return the system CoM and the end-effector frame origin
            (one frame only).
        fids: Frame ids (default: the model's end effector); several stack their rows.

    Returns:
        ``(A, J)``: ``A`` (N, nb, nv) maps ``v`` to ``[linear momentum, angular
        momentum about the system CoM]``, world axes (planar: rows ``x, y, wz``);
        ``J`` (N, 6 F, nv) the ``LOCAL_WORLD_ALIGNED`` Jacobians of the F frames, stacked.
        ``with_positions``: ``(A, J, c, p)`` with ``c`` the system CoM and ``p``
        the end-effector frame origin, world frame [m], each (N, 3).
    """
    model = robot.model
    data = buffer(robot, data)
    N, nv = Q.shape[0], model.nv
    fids = (robot.ee_frame_id,) if fids is None else fids
    F = len(fids)
    check_batch_size("Jacobian stack", N, 8 * (6 + 6 * F) * nv * 3)  # A, J, and the algebra's temporaries
    ccm = pin.computeCentroidalMap
    gfj = pin.getFrameJacobian
    lwa = pin.LOCAL_WORLD_ALIGNED
    A = np.empty((N, 6, nv))  # Pinocchio's results are written into the stacks (no list of N arrays)
    J = np.empty((N, 6 * F, nv))
    if with_positions:
        CP = np.empty((N, 2, 3))
        _collect_with_positions(robot, Q, data, fids[0], A, J, CP)
    elif F == 1:
        fid = fids[0]
        nc = _checks.native
        if nc is not None and type(Q) is np.ndarray and Q.dtype is _F64 and Q.flags.c_contiguous:
            nc.rows_into(ccm, model, data, Q, A, gfj, (fid, lwa), J)  # the loop below, in C
        else:
            for i, qi in enumerate(Q):
                A[i] = ccm(model, data, qi)
                J[i] = gfj(model, data, fid, lwa)
    else:
        for i, qi in enumerate(Q):
            A[i] = ccm(model, data, qi)
            Ji = J[i]
            for k, f in enumerate(fids):
                Ji[6 * k : 6 * k + 6] = gfj(model, data, f, lwa)
    if robot.planar:
        A = A[:, PLANAR_ROWS]
    if with_positions:
        return A, J, CP[:, 0], CP[:, 1]
    return A, J


def _collect_with_positions(
    robot: SpaceManipulator, Q: np.ndarray, data: pin.Data, fid: int, A: np.ndarray, J: np.ndarray, CP: np.ndarray
) -> None:
    """The loop of :func:`collect_centroidal` that also records the CoM and the frame origin into ``CP`` (N, 2, 3)."""
    model, ccm, gfj, lwa = robot.model, pin.computeCentroidalMap, pin.getFrameJacobian, pin.LOCAL_WORLD_ALIGNED
    com, p_ee = _live_views(data, fid)
    if com is not None:  # eigenpy views onto data's own storage: 3 floats copied per configuration
        for i, qi in enumerate(Q):
            A[i] = ccm(model, data, qi)
            J[i] = gfj(model, data, fid, lwa)
            CP[i, 0] = com
            CP[i, 1] = p_ee
    else:  # the bindings returned copies: read the fields per configuration
        for i, qi in enumerate(Q):
            A[i] = ccm(model, data, qi)
            J[i] = gfj(model, data, fid, lwa)
            CP[i, 0] = data.com[0]
            CP[i, 1] = data.oMf[fid].translation


def _live_views(data: pin.Data, fid: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``data.com[0]`` and ``data.oMf[fid].translation`` as arrays that alias ``data``, or ``(None, None)``.

    eigenpy returns these fields as NumPy views onto the buffers of ``data``
    (fixed-size ``std::vector`` entries, never reallocated by the kinematic
    calls), so one read before the loop follows every later update. Two reads
    that are alive together and share an address are such views (two copies
    could not share one); otherwise the caller reads the fields per configuration.
    """
    c0, c1 = data.com[0], data.com[0]
    p0, p1 = data.oMf[fid].translation, data.oMf[fid].translation
    if c0.ctypes.data == c1.ctypes.data and p0.ctypes.data == p1.ctypes.data:
        return c0, p0
    return None, None


#: Configurations per chunk of the batch path (keeps the stacked work arrays in cache).
CHUNK = 1024

#: The two Pinocchio calls of every Jacobian (module constants: one look-up less per single call).
_CCM, _GFJ, _LWA = pin.computeCentroidalMap, pin.getFrameJacobian, pin.LOCAL_WORLD_ALIGNED

#: ``fn(robot, A, J, S, Q, single)``: a Jacobian from the centroidal map ``A``, the stacked task rows
#: ``J`` and the linear selector ``S`` (:func:`linear_selector`); 2-D arrays if ``single``, else 3-D.
JacobianFrom = Callable[..., np.ndarray]


def chunked(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    task: str,
    data: pin.Data | None,
    fn: JacobianFrom,
    ee_frame: Frames = None,
    kernel: str | None = None,
) -> np.ndarray:
    """Apply ``fn`` to one configuration (:func:`single`), or to a stack (:func:`fused`, or chunk by chunk).

    ``kernel``: name of the compiled equivalent of ``fn`` in :func:`._accel.kernels`
    (``"gjm"`` or ``"attitude"``). When the C extension is built, a stack goes through
    :func:`fused` (each configuration's result written straight into the output);
    otherwise ``fn`` runs once per chunk of :data:`CHUNK` configurations on the stacked
    Pinocchio results.
    """
    if (type(q) is np.ndarray and q.ndim == 1) or not is_batch(robot, q):
        return single(robot, q, task, data, fn, ee_frame, kernel)
    fids, rows, E, meta, shapes = layout(robot, task, ee_frame)
    Q, _ = check_stack(robot, q, budget=("Jacobian batch", 16 * E.shape[0] * robot.nv))  # result + temporaries
    if Q.shape[0] == 0:
        return np.empty((0, *shapes[kernel])) if kernel else _empty(robot, task, data, fn, ee_frame)
    K = kernels() if kernel is not None else None
    if K is not None:
        out = np.empty((Q.shape[0], *shapes[kernel]))
        for i in fused(robot, Q, buffer(robot, data), fids, meta, getattr(K, kernel), out):
            out[i] = single(robot, Q[i], task, data, fn, ee_frame, None)  # declined: scaled inverse or named error
        return out
    parts = []
    for s in range(0, Q.shape[0], CHUNK):
        Qc = Q[s : s + CHUNK]
        A, J6 = collect_centroidal(robot, Qc, data=data, fids=fids)
        parts.append(fn(robot, A, J6[:, rows], E, Qc, False))
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def fused(
    robot: SpaceManipulator,
    Q: np.ndarray,
    data: pin.Data,
    fids: tuple[int, ...],
    meta: array,
    kern: Callable[..., bool],
    out: np.ndarray,
) -> list[int]:
    """The Pinocchio loop with the C kernel ``kern`` per configuration, into ``out[i]``; the declined indices.

    ``kern(A, J, meta, out, i)`` (:mod:`._native_gjm`) reads Pinocchio's fresh 6-row arrays
    and writes row ``i`` of ``out`` (N, m, k): no stacks of ``A`` and ``J``, no copies, no
    views. ``computeCentroidalMap`` runs before ``getFrameJacobian`` (arguments are
    evaluated left to right), which reads the joint Jacobians it leaves in ``data``.

    Args:
        robot: The SpaceManipulator.
        Q: Checked configurations (N, nq).
        data: The checked work buffer.
        fids: Frame ids (their 6-row Jacobians stacked in order).
        meta: :func:`._frames.kernel_plan` of the task and frames.
        kern: ``gjm`` or ``attitude`` of :func:`._accel.kernels`.
        out: Output (N, m, k), written in place.

    Returns:
        The indices the kernel declined (their rows of ``out`` are not written).
    """
    model, ccm, gfj, lwa = robot.model, _CCM, _GFJ, _LWA
    declined = []
    if len(fids) == 1:
        fid = fids[0]
        for i, qi in enumerate(Q):
            if not kern(ccm(model, data, qi), gfj(model, data, fid, lwa), meta, out, i):
                declined.append(i)
    else:
        cat = np.concatenate
        for i, qi in enumerate(Q):
            A = ccm(model, data, qi)
            if not kern(A, cat([gfj(model, data, f, lwa) for f in fids]), meta, out, i):
                declined.append(i)
    return declined


def _empty(robot: SpaceManipulator, task: str, data: pin.Data | None, fn: JacobianFrom, ee_frame: Frames) -> np.ndarray:
    """``fn``'s result for an empty stack: shape (0, m, k) from one call on the neutral configuration."""
    return np.empty((0, *single(robot, robot.neutral(), task, data, fn, ee_frame, None).shape))


_EMPTY = np.empty


def single(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    task: str,
    data: pin.Data | None,
    fn: JacobianFrom,
    ee_frame: Frames = None,
    kernel: str | None = None,
) -> np.ndarray:
    """``fn`` (or its compiled ``kernel``) on one configuration: the two Pinocchio calls, then the closed form.

    The layout look-up, the check of ``q`` and of ``data`` and the two Pinocchio calls are
    the same as for a stack; the task and frame are checked before ``q`` (as for a stack).
    With the C kernels (:func:`._accel.kernels`) the result is written into a fresh
    ``np.empty`` array; a configuration the kernel declines goes to ``fn``.
    """
    w = work(robot)
    lay = w.scratch.get((task, ee_frame)) if ee_frame is None or type(ee_frame) is str else None
    fids, rows, E, meta, shapes = layout(robot, task, ee_frame) if lay is None else lay
    q = check_q(robot, q)
    if data is None:
        d = w.data
    elif data is w.data or w.known.get(id(data)) is data:  # buffer(robot, data) without a second work() look-up
        d = data
    else:
        d = buffer(robot, data)
    model = robot.model
    A = _CCM(model, d, q)
    if len(fids) == 1:
        J6 = _GFJ(model, d, fids[0], _LWA)
    else:
        J6 = np.concatenate([_GFJ(model, d, f, _LWA) for f in fids])
    if kernel is not None:
        K = _accel.native
        if K is not None:
            out = _EMPTY(shapes[kernel])
            if (K.gjm if kernel == "gjm" else K.attitude)(A, J6, meta, out):
                return out
    return fn(robot, A[PLANAR_ROWS] if robot.planar else A, J6[rows], E, q, True)


def chunked_with_positions(
    robot: SpaceManipulator, Q: np.ndarray, task: str, data: pin.Data | None, fn: JacobianFrom, ee_frame: Frames = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``fn`` chunk by chunk over a checked stack, with the CoM and end-effector position (one frame).

    Returns:
        ``(out, c, p)``: the stacked ``fn`` results, the system CoM and the
        end-effector frame origin [m], world frame, each (N, 3), from the same
        Pinocchio pass as ``A`` and ``J``.

    Raises:
        InvalidParameter: ``ee_frame`` names more than one frame.
    """
    fids = frame_ids(robot, ee_frame)
    if len(fids) != 1:
        raise InvalidParameter("ee_frame", ee_frame, "one frame only (the offsets are of one end effector)")
    rows, E = task_layout(robot, task, 1)
    if Q.shape[0] == 0:
        return chunked(robot, Q, task, data, fn, ee_frame), np.empty((0, 3)), np.empty((0, 3))
    parts, cs, ps = [], [], []
    for s in range(0, Q.shape[0], CHUNK):
        Qc = Q[s : s + CHUNK]
        A, J6, c, p = collect_centroidal(robot, Qc, data=data, with_positions=True, fids=fids)
        parts.append(fn(robot, A, J6[:, rows], E, Qc, False))
        cs.append(c)
        ps.append(p)
    if len(parts) == 1:
        return parts[0], cs[0], ps[0]
    return np.concatenate(parts), np.concatenate(cs), np.concatenate(ps)


def select_rows(J6: np.ndarray, rows: list[int]) -> np.ndarray:
    """Task rows of a 6-row Jacobian (6, nv) or of a stack (N, 6, nv); a view when the rows are contiguous."""
    if rows == list(range(rows[0], rows[-1] + 1)):
        return J6[..., rows[0] : rows[-1] + 1, :]
    return J6[..., rows, :]


def finish(out: np.ndarray, batch: bool) -> np.ndarray:
    """``out`` (N, ...) for a batch, ``out[0]`` for a single configuration."""
    return out if batch else out[0]
