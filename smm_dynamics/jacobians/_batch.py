"""Batch machinery shared by the Jacobian, task-priority and reduced-dynamics modules (private).

Task rows, the per-configuration Pinocchio loops that
stack their results (``collect``: mass-matrix rows; ``collect_centroidal``:
centroidal momentum map and end-effector Jacobian), closed-form inverses of
stacks of small matrices, and the chunked single/batch dispatcher. Argument
checks live in :mod:`._args`.

Batch path: Pinocchio is called per configuration and its results are stacked;
all linear algebra then runs once on the stack (leading N axis).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from smm_dynamics._checks import check_q
from smm_dynamics.exceptions import InvalidParameter, SingularConfiguration
from smm_dynamics.jacobians._args import check_configurations

__all__ = [
    "CHUNK",
    "TASKS",
    "chunked",
    "chunked_with_positions",
    "collect",
    "collect_centroidal",
    "finish",
    "inverse_one",
    "inverse_small",
    "select_rows",
    "solve_batched",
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


def task_rows(robot: Any, task: str) -> list[int]:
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


def collect(robot: Any, Q: np.ndarray, *, data: pin.Data | None = None, n_rows: int | None = None) -> np.ndarray:
    """Run ``pin.crba`` per configuration and stack the first rows of the mass matrix.

    Args:
        robot: The SpaceManipulator.
        Q: Checked configurations, shape (N, nq).
        data: Optional work buffer.
        n_rows: How many rows to keep; default ``n_base_v`` (the base rows: the
            spatial momentum map at the base frame, base axes); ``nv`` for the full matrix.

    Returns:
        Shape (N, n_rows, nv).
    """
    model = robot.model
    data = data if data is not None else robot.create_data()
    nb = robot.n_base_v if n_rows is None else int(n_rows)
    crba = pin.crba
    Ms = np.empty((Q.shape[0], nb, model.nv))
    for i in range(Q.shape[0]):
        Ms[i] = crba(model, data, Q[i])[:nb]
    return Ms


def collect_centroidal(
    robot: Any, Q: np.ndarray, *, data: pin.Data | None = None, with_positions: bool = False
) -> tuple[np.ndarray, ...]:
    """Centroidal momentum map and 6-row end-effector Jacobian, stacked, from one kinematic pass each.

    ``pin.computeCentroidalMap`` fills the joint Jacobians ``data.J`` on its way,
    so ``pin.getFrameJacobian`` reads the end-effector Jacobian without another
    forward pass. The same two calls also leave the system CoM in
    ``data.com[0]`` (``computeCentroidalMap``) and the end-effector placement in
    ``data.oMf[fid]`` (``getFrameJacobian``), equal to ``pin.centerOfMass`` and
    ``pin.updateFramePlacement`` to rounding (tests/test_jacobians.py), so
    ``with_positions=True`` returns them from the same pass.

    Args:
        robot: The SpaceManipulator.
        Q: Checked configurations, shape (N, nq).
        data: Optional work buffer.
        with_positions: Also return the system CoM and the end-effector frame origin.

    Returns:
        ``(A, J)``: ``A`` (N, nb, nv) maps ``v`` to ``[linear momentum, angular
        momentum about the system CoM]``, world axes (planar: rows ``x, y, wz``);
        ``J`` (N, 6, nv) the ``LOCAL_WORLD_ALIGNED`` end-effector Jacobian.
        ``with_positions``: ``(A, J, c, p)`` with ``c`` the system CoM and ``p``
        the end-effector frame origin, world frame [m], each (N, 3).
    """
    model = robot.model
    data = data if data is not None else robot.create_data()
    N, nv = Q.shape[0], model.nv
    fid = robot.ee_frame_id
    ccm = pin.computeCentroidalMap
    gfj = pin.getFrameJacobian
    lwa = pin.LOCAL_WORLD_ALIGNED
    out: list[np.ndarray] = []
    push = out.append
    if with_positions:
        CP = np.empty((N, 2, 3))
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
    else:
        for qi in Q:
            push(ccm(model, data, qi))
            push(gfj(model, data, fid, lwa))
    if not out:
        A, J = np.empty((0, 3 if robot.planar else 6, nv)), np.empty((0, 6, nv))
    else:
        AJ = np.concatenate(out).reshape(N, 2, 6, nv)  # one copy for the whole stack
        A, J = AJ[:, 0], AJ[:, 1]
        if robot.planar:
            A = A[:, [0, 1, 5]]
    if with_positions:
        return A, J, CP[:, 0], CP[:, 1]
    return A, J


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


def inverse_one(A: np.ndarray, q: np.ndarray, what: str) -> np.ndarray:
    """Adjugate inverse of one 1x1, 2x2 or 3x3 matrix, in Python floats."""
    k = A.shape[0]
    x = A.ravel().tolist()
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
    if not abs(det) > 1e-14 * max(abs(v) for v in x) ** k:
        raise SingularConfiguration(q, float(np.linalg.svd(A, compute_uv=False)[-1]), what)
    return np.array(adj).reshape(k, k) / det


def inverse_small(A: np.ndarray, Q: np.ndarray, what: str) -> np.ndarray:
    """Closed-form inverse of a stack of 1x1, 2x2 or 3x3 matrices (adjugate over determinant).

    Raises:
        SingularConfiguration: A matrix is singular to working precision; names the
            first such configuration of ``Q``.
    """
    k = A.shape[-1]
    if A.shape[0] == 1 and k <= 3:  # one configuration: plain floats beat ufuncs on 1-arrays
        return inverse_one(A[0], Q[0], what)[None]
    if k == 1:
        det = A[:, 0, 0]
        adj = np.ones_like(A)
    elif k == 2:
        a, b, c, d = A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1]
        det = a * d - b * c
        adj = np.stack([np.stack([d, -b], -1), np.stack([-c, a], -1)], -2)
    elif k == 3:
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
        det = a * adj[:, 0, 0] + b * adj[:, 1, 0] + c * adj[:, 2, 0]
    else:
        return solve_batched(A, np.broadcast_to(np.eye(k), A.shape), Q, what)
    scale = np.abs(A).reshape(A.shape[0], -1).max(axis=1) ** k
    bad = ~(np.abs(det) > 1e-14 * scale)
    if bad.any():
        i = int(np.argmax(bad))
        raise SingularConfiguration(Q[i], float(np.linalg.svd(A[i], compute_uv=False)[-1]), what)
    return adj / det[:, None, None]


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


def chunked(robot: Any, q: Any, task: str, data: pin.Data | None, fn: Callable[..., np.ndarray]) -> np.ndarray:
    """Apply ``fn(robot, A, J, Q, single)`` to one configuration, or chunk by chunk to a stack."""
    rows = task_rows(robot, task)
    if np.ndim(q) == 1:
        q = check_q(robot, q)
        data = data if data is not None else robot.create_data()
        A = pin.computeCentroidalMap(robot.model, data, q)
        J6 = pin.getFrameJacobian(robot.model, data, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
        if robot.planar:
            A = A[[0, 1, 5]]
        return fn(robot, A, select_rows(J6, rows), q, True)
    Q, _ = check_configurations(robot, q)
    if Q.shape[0] == 0:
        return np.empty((0, *chunked(robot, robot.neutral(), task, data, fn).shape))
    data = data if data is not None else robot.create_data()
    parts = []
    for s in range(0, Q.shape[0], CHUNK):
        Qc = Q[s : s + CHUNK]
        A, J6 = collect_centroidal(robot, Qc, data=data)
        parts.append(fn(robot, A, select_rows(J6, rows), Qc, False))
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def chunked_with_positions(
    robot: Any, Q: np.ndarray, task: str, data: pin.Data | None, fn: Callable[..., np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``fn(robot, A, J, Q, False)`` chunk by chunk over a checked stack, with the CoM and end-effector position.

    Returns:
        ``(out, c, p)``: the stacked ``fn`` results, the system CoM and the
        end-effector frame origin [m], world frame, each (N, 3), from the same
        Pinocchio pass as ``A`` and ``J``.
    """
    rows = task_rows(robot, task)
    data = data if data is not None else robot.create_data()
    if Q.shape[0] == 0:
        return chunked(robot, Q, task, data, fn), np.empty((0, 3)), np.empty((0, 3))
    parts, cs, ps = [], [], []
    for s in range(0, Q.shape[0], CHUNK):
        Qc = Q[s : s + CHUNK]
        A, J6, c, p = collect_centroidal(robot, Qc, data=data, with_positions=True)
        parts.append(fn(robot, A, select_rows(J6, rows), Qc, False))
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
    return out if batch else out[0]
