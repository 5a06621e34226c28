"""Meshcat scenes of an SMM: show a configuration, play a trajectory, save a static HTML snapshot.

meshcat is imported in ``smm_dynamics.viz`` only (``pip install meshcat``). The viewer talks to
a meshcat server over ZeroMQ; with ``zmq_url=None`` a server bound to 127.0.0.1 is started as a
subprocess (:mod:`smm_dynamics.viz.server`) and its browser URL is printed by ``smm view``.
Mesh files are read only from the folders :mod:`smm_dynamics.viz.mesh_paths` allows.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics._checks import _real_array, check_q
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.model.space_manipulator import SpaceManipulator, as_robot
from smm_dynamics.viz.mesh_paths import MeshPolicy, safe_visual_urdf

__all__ = ["animate", "create_viewer", "save_html", "show", "visual_model"]


def _import_meshcat() -> Any:
    try:
        import meshcat
    except ImportError as exc:  # pragma: no cover - meshcat is a declared dependency
        raise ImportError("the meshcat viewer needs the 'meshcat' package: pip install meshcat") from exc
    return meshcat


def visual_model(robot: SpaceManipulator, policy: MeshPolicy | None = None) -> pin.GeometryModel:
    """Visual geometry of ``robot`` (boxes, cylinders, spheres, meshes of its URDF).

    Args:
        robot: The SpaceManipulator.
        policy: Folders meshes may be read from (default: the URDF's own folder, and
            example-robot-data for ``smm.mount_arm`` models); see :mod:`smm_dynamics.viz.mesh_paths`.

    Returns:
        A ``pin.GeometryModel`` attached to ``robot.model``'s frames.

    Raises:
        UnsafeMeshPath: A mesh lies outside the allowed folders.
    """
    robot = as_robot(robot, "visual_model")
    urdf = safe_visual_urdf(robot, policy)
    return pin.buildGeomFromUrdfString(robot.model, urdf, pin.GeometryType.VISUAL, package_dirs=[])


def create_viewer(
    robot: SpaceManipulator,
    *,
    zmq_url: str | None = None,
    viewer: Any = None,
    timeout: float = 10.0,
    policy: MeshPolicy | None = None,
) -> Any:
    """A Pinocchio ``MeshcatVisualizer`` for ``robot`` with its scene loaded.

    Args:
        robot: The SpaceManipulator.
        zmq_url: Address of a running meshcat server (``tcp://127.0.0.1:6000``);
            None starts a new server subprocess on the loopback interface.
        viewer: An existing ``meshcat.Visualizer`` to draw into (overrides ``zmq_url``).
        timeout: Seconds a ZMQ request may take before ``ViewerConnectionError``.
        policy: Folders meshes may be read from (see :func:`visual_model`).

    Returns:
        The visualizer; ``.viewer.url()`` is the page to open in a browser.
    """
    robot = as_robot(robot, "create_viewer")
    _import_meshcat()
    from pinocchio.visualize import MeshcatVisualizer

    from smm_dynamics.viz import server

    geom = visual_model(robot, policy)
    viz = MeshcatVisualizer(robot.model, geom, geom)
    vis = viewer if viewer is not None else server.connect(zmq_url, timeout=timeout)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=robot.name)
    return viz


def show(viz: Any, robot: SpaceManipulator, q: npt.ArrayLike) -> None:
    """Display configuration ``q`` (nq,) in the viewer."""
    q = check_q(as_robot(robot, "show"), q)
    viz.display(q)


def animate(
    viz: Any, robot: SpaceManipulator, t: Any, Q: npt.ArrayLike, *, speed: float = 1.0, fps: float = 30.0
) -> int:
    """Play a trajectory in real time (times ``speed``), resampled at ``fps`` frames per second.

    Args:
        viz: Visualizer from :func:`create_viewer`.
        robot: The SpaceManipulator.
        t: Sample times [s], increasing, shape (T,).
        Q: Configurations, shape (T, nq).
        speed: Playback speed factor (> 0).
        fps: Frames per second shown (> 0).

    Returns:
        The number of frames shown.
    """
    robot = as_robot(robot, "animate")
    t, Q = _real_array(t, "t"), _real_array(Q, "Q")
    if t.ndim != 1 or Q.shape != (t.size, robot.nq):
        raise ShapeError("Q", f"({t.size}, {robot.nq}) to go with t of shape {t.shape}", Q.shape)
    if t.size and np.any(np.diff(t) <= 0):
        raise InvalidParameter("t", "...", "sample times must increase")
    if speed <= 0 or fps <= 0:
        raise InvalidParameter("speed/fps", (speed, fps), "must be > 0")
    frames = frame_indices(t, fps / speed)
    start = time.perf_counter()
    for k, i in enumerate(frames):
        viz.display(Q[i])
        delay = start + k / fps - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    return len(frames)


def frame_indices(t: np.ndarray, rate: float) -> np.ndarray:
    """Indices of the samples nearest to a uniform resampling of ``t`` at ``rate`` per second of ``t``."""
    if t.size == 0:
        return np.zeros(0, dtype=int)
    grid = np.arange(t[0], t[-1] + 0.5 / rate, 1.0 / rate)
    idx = np.searchsorted(t, grid).clip(0, t.size - 1)
    prev = (idx - 1).clip(0)
    nearer_prev = np.abs(t[prev] - grid) < np.abs(t[idx] - grid)
    return np.where(nearer_prev, prev, idx)


def save_html(viz: Any, path: str | os.PathLike[str]) -> Any:
    """Write the current scene as a self-contained HTML page (atomic; never over a device or FIFO)."""
    from smm_dynamics.viz.recording import write_page

    return write_page(path, viz.viewer.static_html())
