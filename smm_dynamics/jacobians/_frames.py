"""End-effector frames and task rows of the Jacobians (private).

Every Jacobian takes ``ee_frame=`` (default: the model's end effector
``robot.ee_frame``), a frame name or a sequence of names; several names stack the
task rows frame by frame (the multi-task form). Ids, row indices and the
linear-row selector are cached per robot and thread (:mod:`smm_dynamics._work`).
"""

from __future__ import annotations

from array import array
from collections.abc import Sequence
from typing import Any

import numpy as np

from smm_dynamics._work import work
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.model.space_manipulator import SpaceManipulator, as_robot, frame_id

__all__ = [
    "PLANAR_ROWS",
    "TASKS",
    "Frames",
    "Layout",
    "frame_ids",
    "kernel_plan",
    "layout",
    "linear_selector",
    "plan_array",
    "selected_plan",
    "stacked_rows",
    "task_layout",
    "task_rows",
]

#: ``ee_frame=`` argument: None (the model's end effector), a frame name, or a sequence of names.
Frames = str | Sequence[str] | None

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
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.jacobians.task_rows")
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


#: Rows ``P_x, P_y, L_z`` of the 6-row centroidal map kept for a planar root.
PLANAR_ROWS = [0, 1, 5]


#: ``layout(...)``: frame ids, stacked rows, ``E``, kernel plan, output shapes by kernel name.
Layout = tuple[tuple[int, ...], Any, np.ndarray, array, dict[str, tuple[int, int]]]


def layout(robot: SpaceManipulator, task: str, ee_frame: Frames) -> Layout:
    """``(frame ids, stacked rows, E, plan, shapes)`` of a task and ``ee_frame``; one cache look-up for a name or None.

    ``plan`` is :func:`kernel_plan` (the same rows and selector for the compiled kernels);
    ``shapes`` the output shape of one configuration by kernel name: ``"gjm"`` (m, n_arm),
    ``"attitude"`` (m, k + n_arm) (k = 3; planar 1).

    Raises:
        InvalidParameter: Unknown task or bad ``ee_frame``.
        UnknownFrame: A frame name the model does not have.
    """
    if ee_frame is None or type(ee_frame) is str:
        scratch = work(robot).scratch
        key = (task, ee_frame)
        out = scratch.get(key)
        if out is None:
            out = scratch[key] = _layout(robot, task, ee_frame)
        return out
    return _layout(robot, task, ee_frame)


def _layout(robot: SpaceManipulator, task: str, ee_frame: Frames) -> Layout:
    fids = frame_ids(robot, ee_frame)
    rows, E = task_layout(robot, task, len(fids))
    nl = robot.n_base_v - (1 if robot.planar else 3)
    shapes = {"gjm": (E.shape[0], robot.nv - robot.n_base_v), "attitude": (E.shape[0], robot.nv - nl)}
    return fids, rows, E, kernel_plan(robot, task, len(fids)), shapes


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


def kernel_plan(robot: SpaceManipulator, task: str, n_frames: int) -> array:
    """``meta`` of the C kernels (:mod:`._accel`) for Pinocchio's arrays as returned, float64 (:func:`plan_array`).

    ``[m_T, planar, arow, rows (m), lin (m)]``: output row ``r`` is row ``rows[r]`` of the
    stacked 6-row frame Jacobians; ``lin[r]`` is the row of the 6-row centroidal map
    (linear momentum, world axes) that the selector ``S`` of :func:`linear_selector` picks
    for it, or -1 for an angular row; ``arow`` is the first angular-momentum row of the map
    (3; planar 5, ``L_z``). Indices are small integers, exact in float64. Cached per
    thread; private (one array argument is cheaper to pass to the kernels than four).

    Raises:
        InvalidParameter: Unknown task.
    """
    scratch = work(robot).scratch
    key = ("plan", task, n_frames)
    out = scratch.get(key)
    if out is None:
        rows = task_rows(robot, task)
        nl = robot.n_base_v - (1 if robot.planar else 3)
        idx = [6 * f + r for f in range(n_frames) for r in rows]
        lin = [r if r < nl else -1 for _ in range(n_frames) for r in rows]
        out = scratch[key] = plan_array(robot, 5 if robot.planar else 3, idx, lin)
    return out


def selected_plan(robot: SpaceManipulator, S: np.ndarray | None, m: int) -> array:
    """:func:`kernel_plan` for arrays already cut to the task: ``A`` (nb rows, planar ``x, y, wz``), ``J`` (m rows).

    ``S`` is the selector of :func:`linear_selector`, or None for the position rows of
    one frame (``S = U``, ``m = nl``).
    """
    nl = robot.n_base_v - (1 if robot.planar else 3)
    if S is None:
        lin = list(range(nl))
    else:
        lin = [int(np.argmax(row)) if row.any() else -1 for row in np.asarray(S)]
    return plan_array(robot, nl, list(range(m)), lin)


def plan_array(robot: SpaceManipulator, arow: int, rows: list[int], lin: list[int]) -> array:
    """``[m_T, planar, arow, rows, lin]`` as one ``array.array("d")`` (see :func:`kernel_plan`).

    A standard-library float64 array rather than an ``np.ndarray``: the C kernels read it
    through the buffer protocol, and its export costs about 40 ns less per call.
    """
    return array("d", [robot.total_mass, float(robot.planar), float(arow), *rows, *lin])


def stacked_rows(robot: SpaceManipulator, task: str, n_frames: int) -> slice | list[int]:
    """Rows of ``n_frames`` stacked 6-row Jacobians that make up ``task`` (a slice when contiguous)."""
    rows = task_rows(robot, task)
    if n_frames == 1 and rows == list(range(rows[0], rows[-1] + 1)):
        return slice(rows[0], rows[-1] + 1)
    return [6 * f + r for f in range(n_frames) for r in rows]
