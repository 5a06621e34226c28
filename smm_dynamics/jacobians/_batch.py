"""Batch machinery shared by the Jacobian, task-priority and reduced-dynamics modules (private).

Task rows, the per-configuration Pinocchio loops that
stack their results (``collect``: mass-matrix rows; ``collect_centroidal``:
centroidal momentum map and end-effector Jacobian), closed-form inverses of
stacks of small matrices, and the chunked single/batch dispatcher. Argument
checks live in :mod:`._args`.

Batch path: Pinocchio is called per configuration and its results are stacked;
all linear algebra then runs once on the stack (leading N axis). Single path: the
same closed forms on 2-D arrays (a handful of NumPy calls, no Python loops), with
this thread's work buffer (:mod:`smm_dynamics._work`).

End-effector frames: every Jacobian takes ``ee_frame=`` (default: the model's
end effector ``robot.ee_frame``), a frame name or a sequence of names; several
names stack the task rows frame by frame (the multi-task form).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from smm_dynamics._checks import check_batch_size, check_q, check_stack, is_batch
from smm_dynamics._work import buffer, work
from smm_dynamics.exceptions import InvalidParameter, NonFiniteValue, SingularConfiguration
from smm_dynamics.model.space_manipulator import frame_id

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

#: ``ee_frame=`` argument: None (the model's end effector), a frame name, or a sequence of names.
Frames = str | Sequence[str] | None

__all__ = [
    "CHUNK",
    "TASKS",
    "chunked",
    "chunked_with_positions",
    "collect",
    "collect_centroidal",
    "finish",
    "frame_ids",
    "inverse_one",
    "inverse_small",
    "linear_selector",
    "select_rows",
    "solve_batched",
    "stacked_rows",
    "task_layout",
    "task_rows",
]

#: Supported task names.
TASKS = ("position", "pose")

_ROWS = {
    (False, "position"): (0, 1, 2),
    (False, "pose"): (0, 1, 2, 3, 4, 5),
    (True, "position"): (0, 1),
    (True, "pose"): (0, 1, 5),
}


def task_rows(robot: SpaceManipulator, task: str) -> list[int]:
    """Rows of the 6-row ``LOCAL_WORLD_ALIGNED`` frame Jacobian that make up ``task``.

    Args:
        robot: The SpaceManipulator.
        task: ``"position"`` or ``"pose"``.

    Returns:
        Row indices (3 or 6 spatial; 2 or 3 planar).

    Raises:
        InvalidParameter: Unknown task.
    """
    key = (bool(robot.planar), task)
    if key not in _ROWS:
        raise InvalidParameter("task", task, f"expected one of {TASKS}")
    return list(_ROWS[key])


def frame_ids(robot: SpaceManipulator, ee_frame: Frames) -> tuple[int, ...]:
    """Pinocchio frame ids of ``ee_frame`` (None: ``robot.ee_frame``; a name; or a non-empty sequence of names).

    Any frame of the model is accepted (a link wins over a joint of the same name);
    ids are cached per robot and thread.

    Raises:
        InvalidParameter: Neither a name nor a non-empty sequence of names.
        UnknownFrame: A name the model does not have (the message lists the frames).
    """
    if ee_frame is None:
        return (robot.ee_frame_id,)
    names = (ee_frame,) if isinstance(ee_frame, str) else ee_frame
    if not isinstance(names, (list, tuple)) or not names or not all(isinstance(n, str) for n in names):
        raise InvalidParameter("ee_frame", ee_frame, "expected a frame name or a non-empty list of frame names")
    cache = work(robot).frames
    out = []
    for name in names:
        fid = cache.get(name)
        if fid is None:
            fid = cache[name] = frame_id(robot.model, name)
        out.append(fid)
    return tuple(out)


_PLANAR_ROWS = [0, 1, 5]


def _layout(robot: SpaceManipulator, task: str, ee_frame: Frames) -> tuple[tuple[int, ...], Any, np.ndarray]:
    """``(frame ids, stacked rows, E)`` of a task and ``ee_frame``; one cache look-up for a name or None."""
    if ee_frame is None or type(ee_frame) is str:
        scratch = work(robot).scratch
        key = (task, ee_frame)
        out = scratch.get(key)
        if out is None:
            fids = frame_ids(robot, ee_frame)
            out = scratch[key] = (fids, *task_layout(robot, task, len(fids)))
        return out
    fids = frame_ids(robot, ee_frame)
    return (fids, *task_layout(robot, task, len(fids)))


def task_layout(robot: SpaceManipulator, task: str, n_frames: int) -> tuple[slice | list[int], np.ndarray]:
    """:func:`stacked_rows` and :func:`linear_selector` of ``task`` for ``n_frames`` frames, cached per thread.

    Raises:
        InvalidParameter: Unknown task.
    """
    scratch = work(robot).scratch
    key = (task, n_frames)
    out = scratch.get(key)
    if out is None:
        out = scratch[key] = (stacked_rows(robot, task, n_frames), linear_selector(robot, task, n_frames))
    return out


def linear_selector(robot: SpaceManipulator, task: str, n_frames: int) -> np.ndarray:
    """``S`` (m, nl) of zeros and ones: ``(S @ A[:nl]) / m_T`` is the base-translation term ``J_v A_vv^-1 A_v``.

    ``A_vv = m_T R`` and the end effector translates with the base (``J_v = [R; 0]``
    per frame), so ``J_v A_vv^-1 = [U / m_T; 0]``: ``S`` picks the linear-momentum row
    for the linear rows of every frame block and nothing for the angular rows
    (read-only array). ``S @ A`` only copies rows (adding exact zeros), so the result
    rounds as ``A / m_T`` itself.
    """
    rows = task_rows(robot, task)
    nl = robot.n_base_v - (1 if robot.planar else 3)
    block = np.zeros((len(rows), nl))
    block[:nl, :nl] = np.eye(nl)
    S = np.tile(block, (n_frames, 1))
    S.flags.writeable = False
    return S


def stacked_rows(robot: SpaceManipulator, task: str, n_frames: int) -> slice | list[int]:
    """Rows of ``n_frames`` stacked 6-row Jacobians that make up ``task`` (a slice when contiguous)."""
    rows = task_rows(robot, task)
    if n_frames == 1 and rows == list(range(rows[0], rows[-1] + 1)):
        return slice(rows[0], rows[-1] + 1)
    return [6 * f + r for f in range(n_frames) for r in rows]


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
    out: list[np.ndarray] = []
    push = out.append
    if with_positions:
        CP = np.empty((N, 2, 3))
        _collect_with_positions(robot, Q, data, fids[0], out, CP)
    elif F == 1:
        fid = fids[0]
        for qi in Q:
            push(ccm(model, data, qi))
            push(gfj(model, data, fid, lwa))
    else:
        for qi in Q:
            push(ccm(model, data, qi))
            out.extend(gfj(model, data, f, lwa) for f in fids)
    if not out:
        A, J = np.empty((0, 3 if robot.planar else 6, nv)), np.empty((0, 6 * F, nv))
    else:
        AJ = np.concatenate(out).reshape(N, 1 + F, 6, nv)  # one copy for the whole stack
        A, J = AJ[:, 0], AJ[:, 1:].reshape(N, 6 * F, nv)
        if robot.planar:
            A = A[:, [0, 1, 5]]
    if with_positions:
        return A, J, CP[:, 0], CP[:, 1]
    return A, J


def _collect_with_positions(
    robot: SpaceManipulator, Q: np.ndarray, data: pin.Data, fid: int, out: list[np.ndarray], CP: np.ndarray
) -> None:
    """The loop of :func:`collect_centroidal` that also records the CoM and the frame origin into ``CP`` (N, 2, 3)."""
    model, ccm, gfj, lwa, push = (
        robot.model,
        pin.computeCentroidalMap,
        pin.getFrameJacobian,
        pin.LOCAL_WORLD_ALIGNED,
        out.append,
    )
    com, p_ee = _live_views(data, fid)
    if com is not None:  # eigenpy views onto data's own storage: 3 floats copied per configuration
        for i, qi in enumerate(Q):
            push(ccm(model, data, qi))
            push(gfj(model, data, fid, lwa))
            CP[i, 0] = com
            CP[i, 1] = p_ee
    else:  # the bindings returned copies: read the fields per configuration
        for i, qi in enumerate(Q):
            push(ccm(model, data, qi))
            push(gfj(model, data, fid, lwa))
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


#: Magnitudes within which the closed-form 3x3 inverse cannot overflow or underflow (cube < 1e300).
_SAFE = (1e-90, 1e90)


def inverse_one(A: np.ndarray, q: np.ndarray, what: str) -> np.ndarray:
    """Closed-form inverse of one 1x1, 2x2 or 3x3 matrix, in Python floats.

    3x3 fast path: adjugate over determinant, accepted when ``det^2 > 1e-28`` times the
    product of the squared row norms (Hadamard's bound ``|det| <= prod |r_i|``: a
    relative test, independent of the scale). Anything else (smaller matrices, a failed
    test, overflow or underflow of the products) goes to :func:`_inverse_scaled`.

    Raises:
        SingularConfiguration: Singular to working precision.
        NonFiniteValue: The matrix holds an infinity or NaN (overflow of the model quantities).
    """
    if A.shape[0] == 3:
        (a, b, c), (d, e, f), (g, h, i) = A.tolist()
        c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * c0 + b * c1 + c * c2
        rows = (a * a + b * b + c * c) * (d * d + e * e + f * f) * (g * g + h * h + i * i)
        if det * det > 1e-28 * rows and rows < _HUGE:
            adj = (c0, c * h - b * i, b * f - c * e, c1, a * i - c * g, c * d - a * f, c2, b * g - a * h, a * e - b * d)
            return np.fromiter([x / det for x in adj], float, 9).reshape(3, 3)
    return _inverse_scaled(A, q, what)


_HUGE = 1e300


def _inverse_scaled(A: np.ndarray, q: np.ndarray, what: str) -> np.ndarray:
    """Adjugate inverse of a 1x1, 2x2 or 3x3 matrix scaled to a largest entry of 1 when outside [1e-90, 1e90]."""
    k = A.shape[0]
    x = A.ravel().tolist()
    if not all(map(math.isfinite, x)):
        raise NonFiniteValue(what, x)
    mx = max(map(abs, x))
    scale = 1.0
    if not _SAFE[0] < mx < _SAFE[1]:
        if mx == 0.0:
            raise SingularConfiguration(q, 0.0, what)
        scale, x = mx, [v / mx for v in x]
        mx = 1.0
    if k == 1:
        det, adj = x[0], [1.0]
    elif k == 2:
        a, b, c, d = x
        det, adj = a * d - b * c, [d, -b, -c, a]
    else:
        a, b, c, d, e, f, g, h, i = x
        adj = [e * i - f * h, c * h - b * i, b * f - c * e, f * g - d * i, a * i - c * g, c * d - a * f,
               d * h - e * g, b * g - a * h, a * e - b * d]  # fmt: skip
        det = a * adj[0] + b * adj[3] + c * adj[6]
    if not abs(det) > 1e-14 * mx**k:
        raise SingularConfiguration(q, float(np.linalg.svd(A / scale, compute_uv=False)[-1] * scale), what)
    if scale == 1.0:
        return np.array(adj).reshape(k, k) / det
    return np.array(adj).reshape(k, k) / (det * scale)


def inverse_small(A: np.ndarray, Q: np.ndarray, what: str) -> np.ndarray:
    """Closed-form inverse of a stack of 1x1, 2x2 or 3x3 matrices (adjugate over determinant).

    Each matrix is scaled by its largest entry first, so no product can overflow.

    Raises:
        SingularConfiguration: A matrix is singular to working precision; names the
            first such configuration of ``Q``.
        NonFiniteValue: A matrix holds an infinity or NaN.
    """
    k = A.shape[-1]
    if A.shape[0] == 1 and k <= 3:  # one configuration: plain floats beat ufuncs on 1-arrays
        return inverse_one(A[0], Q[0], what)[None]
    if k > 3:
        return solve_batched(A, np.broadcast_to(np.eye(k), A.shape), Q, what)
    scale = np.abs(A).reshape(A.shape[0], -1).max(axis=1)
    if not np.isfinite(scale).all():
        i = int(np.argmax(~np.isfinite(scale)))
        raise NonFiniteValue(f"{what} (configuration {i})", float(scale[i]))
    if ((scale > _SAFE[0]) & (scale < _SAFE[1])).all():  # no product can overflow or underflow
        adj, det = _adjugate(A)
        bad = ~(np.abs(det) > 1e-14 * scale**k)
        out_scale = None
    else:  # scale every matrix to a largest entry of 1 first
        scale = np.where(scale > 0, scale, 1.0)
        A = A / scale[:, None, None]
        adj, det = _adjugate(A)
        bad = ~(np.abs(det) > 1e-14)
        out_scale = scale
    if bad.any():
        i = int(np.argmax(bad))
        s_i = 1.0 if out_scale is None else float(out_scale[i])
        raise SingularConfiguration(Q[i], float(np.linalg.svd(A[i], compute_uv=False)[-1] * s_i), what)
    if out_scale is None:
        return adj / det[:, None, None]
    return adj / (det * out_scale)[:, None, None]


def _adjugate(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Adjugates and determinants of a stack (N, k, k), k = 1, 2, 3."""
    k = A.shape[-1]
    if k == 1:
        return np.ones_like(A), A[:, 0, 0]
    if k == 2:
        a, b, c, d = A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1]
        return np.stack([np.stack([d, -b], -1), np.stack([-c, a], -1)], -2), a * d - b * c
    a, b, c = A[:, 0, 0], A[:, 0, 1], A[:, 0, 2]
    d, e, f = A[:, 1, 0], A[:, 1, 1], A[:, 1, 2]
    g, h, i = A[:, 2, 0], A[:, 2, 1], A[:, 2, 2]
    adj = np.empty_like(A)
    adj[:, 0, 0] = e * i - f * h
    adj[:, 0, 1] = c * h - b * i
    adj[:, 0, 2] = b * f - c * e
    adj[:, 1, 0] = f * g - d * i
    adj[:, 1, 1] = a * i - c * g
    adj[:, 1, 2] = c * d - a * f
    adj[:, 2, 0] = d * h - e * g
    adj[:, 2, 1] = b * g - a * h
    adj[:, 2, 2] = a * e - b * d
    return adj, a * adj[:, 0, 0] + b * adj[:, 1, 0] + c * adj[:, 2, 0]


def solve_batched(A: np.ndarray, B: np.ndarray, Q: np.ndarray, what: str) -> np.ndarray:
    """Batched ``A^{-1} B`` with a SingularConfiguration naming the first bad configuration."""
    try:
        X = np.linalg.solve(A, B)
    except np.linalg.LinAlgError:
        X = None
    if X is None or not np.isfinite(X).all():
        s = np.linalg.svd(A, compute_uv=False)
        i = int(np.argmin(s[:, -1]))
        raise SingularConfiguration(Q[i], float(s[i, -1]), what)
    return X


#: Configurations per chunk of the batch path (keeps the stacked work arrays in cache).
CHUNK = 1024

#: ``fn(robot, A, J, S, Q, single)``: a Jacobian from the centroidal map ``A``, the stacked task rows
#: ``J`` and the linear selector ``S`` (:func:`linear_selector`); 2-D arrays if ``single``, else 3-D.
JacobianFrom = Callable[..., np.ndarray]


def chunked(
    robot: SpaceManipulator, q: Any, task: str, data: pin.Data | None, fn: JacobianFrom, ee_frame: Frames = None
) -> np.ndarray:
    """Apply ``fn`` to one configuration, or chunk by chunk to a stack."""
    fids, rows, E = _layout(robot, task, ee_frame)
    if (type(q) is np.ndarray and q.ndim == 1) or not is_batch(robot, q):
        q = check_q(robot, q)
        d = work(robot).data if data is None else buffer(robot, data)
        model = robot.model
        A = pin.computeCentroidalMap(model, d, q)
        if len(fids) == 1:
            J = pin.getFrameJacobian(model, d, fids[0], pin.LOCAL_WORLD_ALIGNED)[rows]
        else:
            J = np.concatenate([pin.getFrameJacobian(model, d, f, pin.LOCAL_WORLD_ALIGNED) for f in fids])[rows]
        if robot.planar:
            A = A[_PLANAR_ROWS]
        return fn(robot, A, J, E, q, True)
    Q, _ = check_stack(robot, q, budget=("Jacobian batch", 16 * E.shape[0] * robot._nv))  # result + temporaries
    if Q.shape[0] == 0:
        return np.empty((0, *chunked(robot, robot.neutral(), task, data, fn, ee_frame).shape))
    parts = []
    for s in range(0, Q.shape[0], CHUNK):
        Qc = Q[s : s + CHUNK]
        A, J6 = collect_centroidal(robot, Qc, data=data, fids=fids)
        parts.append(fn(robot, A, J6[:, rows], E, Qc, False))
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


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
