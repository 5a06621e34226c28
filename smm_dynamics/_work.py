"""Per-thread, per-robot work buffers, and the check that a ``data=`` buffer belongs to the robot (private).

Every state function needs a ``pin.Data``. Creating one costs about 20 µs (more
than the algorithms themselves), so each thread keeps one per robot, created on
first use and dropped with the robot (a weak reference) or the thread. The
buffers are invisible to results: Pinocchio 4 returns fresh arrays, and no
function keeps a reference into a buffer between calls (``tests/test_buffers.py``
checks equality with and without ``data=`` and across threads). With the compiled checks
(``smm_dynamics._native_checks``), the single-call paths get their buffer from its
``buffer(robot, data, work, buffer)`` (the same decisions as :func:`buffer`: a ``data=`` not yet
remembered goes to :func:`buffer` for the full check): a one-entry cache in the thread's state dict holding a weak
reference to the thread's last :class:`Work` (hence ``__weakref__`` in its slots), so it is the
same buffer, and it still goes with the robot (whose ``Work`` is then dropped) or the thread.

A ``data=`` buffer passed by the caller is checked once against the model's
layout (sizes, joint types, tree) and then remembered for that robot in that
thread, so the check costs one dictionary look-up per call afterwards. A buffer
of another model would make Pinocchio read out of bounds (a crash) or raise a
raw ``boost::bad_get``; it is refused with :class:`~smm_dynamics.exceptions.DataMismatch`.
"""

from __future__ import annotations

import threading
import weakref
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import DataMismatch

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["Work", "buffer", "layout", "live_momentum_view", "thread_data", "work"]

#: Caller buffers remembered per robot and thread (the oldest are forgotten beyond this).
KNOWN_MAX = 16

_tls = threading.local()


class Work:
    """This thread's work state for one robot.

    Attributes:
        robot_ref: Weak reference to the robot.
        data: The thread's own ``pin.Data`` for ``robot.model``.
        layout: :func:`layout` of ``data`` (the reference for caller buffers).
        known: Caller buffers already checked, by ``id``.
        frames: Frame ids by name (the Jacobians' ``ee_frame=``).
        pool: ``pin.ModelPool`` for the parallel kernels, or None until first needed.
        scratch: Small arrays reused by the Jacobians, by key.
        hg: A live (6,) view of ``data.hg`` (the centroidal momentum ``[p, L]``, world axes), read
            by the compiled ``momentum`` right after ``pin.computeCentroidalMomentum`` has written
            it; None if this Pinocchio's binding gives a copy or that function does not write
            ``data.hg`` (then ``Force.vector`` is read). Never handed out: only copies of it are.
    """

    __slots__ = ("__weakref__", "data", "frames", "hg", "known", "layout", "pool", "robot_ref", "scratch")

    def __init__(self, robot: SpaceManipulator, ref: weakref.ref) -> None:
        self.robot_ref = ref
        self.data = pin.Data(robot.model)  # = createData(), cheaper
        self.hg = live_momentum_view(robot.model, self.data)
        self.layout = layout(self.data)
        self.known: dict[int, pin.Data] = {}
        self.frames: dict[str, int] = {}
        self.pool: pin.ModelPool | None = None
        self.scratch: dict[Any, Any] = {}


def live_momentum_view(model: pin.Model, data: pin.Data) -> np.ndarray | None:
    """``data.hg.vector`` if it is a live view of ``data``'s own ``hg`` that Pinocchio writes, else None.

    Two probes: a write through the view must read back through ``data.hg``, and
    ``pin.computeCentroidalMomentum`` (at the neutral configuration, unit rates) must leave in the
    view the momentum it returns. Pinocchio 4's binding returns ``data.hg`` by internal reference,
    which ties ``data``'s lifetime to the view; the Work holds both anyway.
    """
    view = data.hg.vector
    if type(view) is not np.ndarray or view.shape != (6,) or view.dtype != np.float64 or view.flags.owndata:
        return None
    view[:] = np.arange(1.0, 7.0)
    if data.hg.vector.tolist() != [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]:
        return None
    h = pin.computeCentroidalMomentum(model, data, pin.neutral(model), np.ones(model.nv)).vector
    return view if view.tobytes() == h.tobytes() else None


def layout(data: pin.Data) -> tuple[Any, ...]:
    """Sizes, joint types and tree arrays of a ``pin.Data``: equal layouts are interchangeable."""
    return (
        len(data.oMi),
        len(data.oMf),
        data.M.shape,
        tuple(j.shortname() for j in data.joints),
        tuple(data.lastChild),
        tuple(data.nvSubtree),
        tuple(data.parents_fromRow),
    )


def work(robot: SpaceManipulator) -> Work:
    """This thread's :class:`Work` for ``robot`` (created on first use)."""
    try:
        w = _tls.works[id(robot)]
    except AttributeError:
        _tls.works = {}
    except KeyError:
        pass
    else:
        if w.robot_ref() is robot:
            return w
    return _new_work(robot)


def _new_work(robot: SpaceManipulator) -> Work:
    works: dict[int, Work] = _tls.works
    key = id(robot)

    def forget(ref: weakref.ref, works: dict[int, Work] = works, key: int = key) -> None:
        entry = works.get(key)
        if entry is not None and entry.robot_ref is ref:
            works.pop(key, None)

    w = Work(robot, weakref.ref(robot, forget))
    works[key] = w
    return w


def thread_data(robot: SpaceManipulator) -> pin.Data:
    """This thread's own ``pin.Data`` for ``robot``: :func:`buffer` with ``data=None``, one look-up on the hot path."""
    try:
        w = _tls.works[id(robot)]
        if w.robot_ref() is robot:  # not a dead robot whose id was reused
            return w.data
    except (AttributeError, KeyError):  # first use in this thread, or of this robot
        pass
    return work(robot).data


def buffer(robot: SpaceManipulator, data: pin.Data | None) -> pin.Data:
    """The ``pin.Data`` to use: ``data`` once checked against ``robot.model``, else this thread's own.

    Raises:
        DataMismatch: ``data`` is not a ``pin.Data`` of ``robot.model``'s layout.
    """
    if data is None:
        return thread_data(robot)
    w = work(robot)
    if w.known.get(id(data)) is data or data is w.data:
        return data
    return _check_new(robot, w, data)


def _check_new(robot: SpaceManipulator, w: Work, data: Any) -> pin.Data:
    if not isinstance(data, pin.Data):
        raise DataMismatch(robot.name, f"expected a pinocchio.Data, got {type(data).__name__}")
    got = layout(data)
    if got != w.layout:
        names = ("joints", "frames", "mass-matrix shape", "joint types", "subtree ends", "subtree sizes", "parents")
        i = next((k for k, (a, b) in enumerate(zip(got, w.layout, strict=False)) if a != b), 0)
        mine = _short(got[i]) if i < len(got) else "nothing"
        raise DataMismatch(robot.name, f"{names[i]}: {mine} in data, {_short(w.layout[i])} in the model")
    if len(w.known) >= KNOWN_MAX:
        w.known.pop(next(iter(w.known)))
    w.known[id(data)] = data
    return data


def _short(x: Any) -> str:
    s = str(x)
    return s if len(s) <= 80 else s[:77] + "..."
