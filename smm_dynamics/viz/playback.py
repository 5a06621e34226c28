"""Playback of a :class:`~smm_dynamics.result.Result` in meshcat: robot motion, gimbals, plumes, traces.

:func:`play` turns the saved time series into a meshcat animation (the page's time slider and
play/pause controls): ``q`` (T, nq) moves the bodies; ``gamma`` (T, n) turns the rotors and their
momentum arrows; ``wheel_speed`` (T, n) scales the arrows of a VSCMG (``h_i = I_ws Omega_i``);
``thrust`` (T, m) scales the plumes. It also draws three polylines (world frame): the end-effector
trace computed from ``q``, the desired path (``ee_desired`` (T, 3), or ``r_d`` (T, 2|3) of the
Titus runs, padded with the trace's mean ``z`` in the plane of planar models), and the base CoM
trace. Frames are the samples nearest to a uniform grid at ``fps`` frames per second of page time
(real time times ``speed``), at most ``max_frames``; the page time axis is the run's time minus
``t[0]``, divided by ``speed``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import meshcat
import meshcat.animation as anim_mod
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from smm_dynamics.actuators.thrusters import ThrusterSet, antonello_thrusters
from smm_dynamics.exceptions import ViewerInputError
from smm_dynamics.model.space_manipulator import SpaceManipulator
from smm_dynamics.result import Result
from smm_dynamics.viz.body_playback import KINDS, body_run, draw_body
from smm_dynamics.viz.mesh_paths import MeshPolicy
from smm_dynamics.viz.meshcat_view import frame_indices
from smm_dynamics.viz.recording import check_page_path, recording_visualizer, write_page
from smm_dynamics.viz.scenegraph import ROOT, Scene, frame_camera, scene

__all__ = ["Playback", "play", "play_body", "robot_for", "save_animation", "thrusters_for"]

#: Model of the runs whose parameters do not name one, by ``Result.kind``.
_KIND_MODELS = {"antonello2019": "antonello2019_smm"}
_TRACE_COLORS = {"ee": 0xE41A1C, "desired": 0x4DAF4A, "base_com": 0xFFD700}


@dataclass(frozen=True)
class Playback:
    """What :func:`play` drew.

    Attributes:
        times: Page time of each animation frame [s], (F,).
        samples: Index into ``result.t`` of each frame, (F,).
        ee: End-effector trace, world [m], (T, 3) (None for a CMG-only run).
        desired: Desired path, world [m], (T, 3), or None.
        base_com: Base CoM trace, world [m], (T, 3) (None for a CMG-only run).
    """

    times: np.ndarray
    samples: np.ndarray
    ee: np.ndarray | None
    desired: np.ndarray | None
    base_com: np.ndarray | None


def _check_result(result: object) -> None:
    """``result`` must be a :class:`~smm_dynamics.result.Result` (``Result.load(DIR)``, ``scenarios.run(NAME)``)."""
    if not isinstance(result, Result):
        got = f"{type(result).__module__}.{type(result).__qualname__}"
        raise ViewerInputError(got, "expected a Result (smm.scenarios.run(NAME) or Result.load(DIR))")


def _label(result: Result) -> str:
    return f"Result {result.name or '(unnamed)'!r}"


def robot_for(result: Result, model: str | None = None) -> SpaceManipulator:
    """The model a result was computed on: ``model``, else ``parameters["model"]``, else by kind.

    Raises:
        ViewerInputError: No model is recorded and none is given.
    """
    import smm_dynamics as smm

    _check_result(result)
    name = model or result.parameters.get("model") or _KIND_MODELS.get(result.kind)
    if not name:
        raise ViewerInputError(_label(result), f"no model recorded (kind {result.kind!r}); pass --model NAME")
    return smm.load(str(name))


def thrusters_for(result: Result) -> ThrusterSet | None:
    """The jets of a run that fired any (the Antonello layout, with its ``max_thrust``), else None."""
    if "thrust" not in result or not np.any(result["thrust"]):
        return None
    if result.kind != "antonello2019":
        raise ViewerInputError(
            _label(result), f"thrust recorded but the thruster layout of kind {result.kind!r} is unknown"
        )
    p = result.parameters.get("scenario", {})
    return antonello_thrusters(max_thrust=float(p.get("max_thrust", 5.0)))


def _series(result: Result, key: str, width: int) -> np.ndarray | None:
    if key not in result:
        return None
    a = np.asarray(result[key], dtype=float)
    if a.ndim != 2 or a.shape[1] != width:
        raise ViewerInputError(_label(result), f"array {key!r} has shape {a.shape}, expected (T, {width})")
    if not np.all(np.isfinite(a)):
        bad = int(np.argwhere(~np.isfinite(a))[0, 0])
        raise ViewerInputError(_label(result), f"array {key!r} has non-finite values at sample {bad}")
    return a


def _configurations(result: Result, robot: SpaceManipulator) -> np.ndarray:
    if "q" not in result:
        raise ViewerInputError(
            _label(result), f"no configuration array 'q' (T, nq) to play; arrays: {', '.join(result.names) or 'none'}"
        )
    Q = _series(result, "q", robot.nq)
    assert Q is not None
    return Q


def _desired(result: Result, ee: np.ndarray) -> np.ndarray | None:
    for key in ("ee_desired", "r_d"):
        if key in result:
            d = np.asarray(result[key], dtype=float)
            if d.ndim == 2 and d.shape[1] == 2:
                d = np.column_stack([d, np.full(len(d), ee[:, 2].mean())])
            if d.ndim == 2 and d.shape[1] == 3:
                return d
    return None


def traces(sc: Scene, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """End-effector and base-CoM positions, world [m], each (T, 3), for configurations ``Q`` (T, nq)."""
    robot, data = sc.robot, sc.robot.create_data()
    lever = np.asarray(robot.base_inertia.lever)
    ee, com = np.empty((len(Q), 3)), np.empty((len(Q), 3))
    for k, q in enumerate(Q):
        pin.framesForwardKinematics(robot.model, data, q)
        ee[k] = data.oMf[robot.ee_frame_id].translation
        com[k] = data.oMf[robot.base_frame_id].act(lever)
    return ee, com


def _line(sc: Scene, name: str, pts: np.ndarray) -> None:
    geom = mg.PointsGeometry(np.ascontiguousarray(pts.T, dtype=np.float32))
    sc.vis[f"{ROOT}/traces/{name}"].set_object(mg.Line(geom, mg.LineBasicMaterial(color=_TRACE_COLORS[name])))


def _decompose(T: np.ndarray) -> tuple[list[float], list[float], list[float]]:
    """Position, quaternion ``[x, y, z, w]`` (three.js order) and per-axis scale of a scaled pose."""
    scale = np.linalg.norm(T[:3, :3], axis=0)
    quat = Rotation.from_matrix(T[:3, :3] / scale).as_quat()
    return T[:3, 3].tolist(), quat.tolist(), scale.tolist()


def _frame_grid(result: Result, fps: float, speed: float, max_frames: int) -> tuple[np.ndarray, float]:
    _check_result(result)
    numbers = [
        x for x in (fps, speed, max_frames) if not isinstance(x, bool) and isinstance(x, (int, float, np.number))
    ]
    if len(numbers) != 3 or not isinstance(max_frames, (int, np.integer)):
        raise ViewerInputError(
            _label(result), f"fps, speed must be numbers, max_frames an integer ({fps!r}, {speed!r}, {max_frames!r})"
        )
    t = result.t
    if t.size == 0:
        raise ViewerInputError(_label(result), "it has no samples")
    if not (0 < fps < math.inf and 0 < speed < math.inf) or max_frames < 2:  # NaN fails too
        raise ViewerInputError(
            _label(result), f"need finite fps > 0, speed > 0, max_frames >= 2 (got {fps}, {speed}, {max_frames})"
        )
    duration = float(t[-1] - t[0]) if t.size else 0.0
    rate = fps / speed  # frames per second of run time
    if duration * rate + 1 > max_frames:
        rate = (max_frames - 1) / duration
    return frame_indices(t, rate), rate * speed


def play(
    sc: Scene, result: Result, *, fps: float = 30.0, speed: float = 1.0, max_frames: int = 900, autoplay: bool = True
) -> Playback:
    """Animate ``result`` in the scene ``sc`` (built on the same robot) and draw its traces.

    Args:
        sc: The scene from :func:`smm_dynamics.viz.scene`.
        result: The run; needs ``q`` (T, nq); ``gamma``, ``wheel_speed``, ``thrust`` are used if present.
        fps: Animation frames per second of page time.
        speed: Page time runs ``speed`` times faster than the run.
        max_frames: Most frames stored (fps is lowered for long runs).
        autoplay: Start playing when the page opens.

    Returns:
        The :class:`Playback` (frame times and traces).

    Raises:
        ViewerInputError: ``result`` is not a Result, ``q`` missing or of the wrong width, or another
            array of the wrong shape.
    """
    _check_result(result)
    Q = _configurations(result, sc.robot)
    n = sc.cluster.n if sc.cluster is not None else 0
    gamma = _series(result, "gamma", n) if n else None
    wheel = _series(result, "wheel_speed", n) if n and sc.cmg.wheel_inertia is not None else None
    thrust = _series(result, "thrust", sc.thrusters.n) if sc.thrusters is not None else None
    idx, page_fps = _frame_grid(result, fps, speed, max_frames)
    series = (gamma, wheel, thrust)
    frames = [sc.poses(Q[i], *(None if a is None else a[i] for a in series)) for i in idx]
    ee, com = traces(sc, Q)
    desired = _desired(result, ee)
    for name, pts in (("ee", ee), ("desired", desired), ("base_com", com)):
        if pts is not None:
            _line(sc, name, pts)
    sc.show(Q[idx[0]], *(None if a is None else a[idx[0]] for a in (gamma, wheel, thrust)))
    views = [sc.points(Q[i]) for i in idx[:: max(1, len(idx) // 20)]]
    frame_camera(sc.vis, np.vstack([*views, ee, com]), planar=sc.robot.planar)
    _animate(sc.vis, frames, page_fps, autoplay)
    return Playback(np.arange(len(idx)) / page_fps, idx, ee, desired, com)


def _animate(vis: meshcat.Visualizer, frames: list[dict[str, np.ndarray]], page_fps: float, autoplay: bool) -> None:
    """Send the node poses of each frame (page time ``k / page_fps``) as one meshcat animation."""
    animation = anim_mod.Animation(default_framerate=page_fps)
    for k, poses in enumerate(frames):
        frame = animation.at_frame(vis, k)
        for path, T in poses.items():
            pos, quat, scale = _decompose(T)
            clip = frame[path]
            clip.set_property("position", "vector3", pos)
            clip.set_property("quaternion", "quaternion", quat)
            clip.set_property("scale", "vector3", scale)
    vis.set_animation(animation, play=autoplay, repetitions=1)


def play_body(
    vis: meshcat.Visualizer, result: Result, *, fps: float = 30.0, speed: float = 1.0, max_frames: int = 900
) -> Playback:
    """Draw and animate a CMG-only run (no manipulator; :mod:`smm_dynamics.viz.body_playback`) in ``vis``."""
    run = body_run(result)
    draw_body(vis, run)
    idx, page_fps = _frame_grid(result, fps, speed, max_frames)
    frames = [run.poses(i) for i in idx]
    for path, T in frames[0].items():
        vis[path].set_transform(T)
    frame_camera(vis, run.points())
    _animate(vis, frames, page_fps, True)
    return Playback(np.arange(len(idx)) / page_fps, idx, None, None, None)


def _h_max(result: Result, robot: SpaceManipulator) -> float | None:
    c = robot.cmg
    if c is None or "wheel_speed" not in result or not hasattr(c, "wheel_spin_inertia"):
        return None
    w = np.asarray(result["wheel_speed"], dtype=float)
    if w.ndim != 2 or w.size == 0:
        return None
    h = float(np.max(np.abs(w) @ np.asarray(c.wheel_spin_inertia)))
    return h if 0 < h < math.inf else None  # resting wheels: the nominal scale of scene()


def result_scene(
    result: Result,
    vis: meshcat.Visualizer | None = None,
    *,
    model: str | None = None,
    policy: MeshPolicy | None = None,
) -> Scene:
    """The scene a result is played in: its robot, its thrusters, arrows scaled to its momenta."""
    robot = robot_for(result, model)
    _configurations(result, robot)  # fail before drawing
    return scene(robot, vis, thrusters=thrusters_for(result), policy=policy, h_max=_h_max(result, robot))


def save_animation(
    result: Result,
    path: str | os.PathLike[str],
    *,
    model: str | None = None,
    policy: MeshPolicy | None = None,
    fps: float = 30.0,
    speed: float = 1.0,
    max_frames: int = 900,
) -> Path:
    """Write ``result`` as a self-contained animated HTML page (no server needed), atomically.

    Args:
        result: The run (needs ``q``).
        path: Destination ``.html`` file.
        model: Model name if the result does not record one.
        policy: Folders meshes may be read from.
        fps: Frames per second of page time.
        speed: Playback speed factor.
        max_frames: Most animation frames stored.

    Returns:
        The path written.
    """
    check_page_path(path)  # before the work
    _check_result(result)
    if "q" not in result and result.kind in KINDS and model is None:
        vis = recording_visualizer()
        play_body(vis, result, fps=fps, speed=speed, max_frames=max_frames)
        return write_page(path, vis.static_html())
    sc = result_scene(result, model=model, policy=policy)
    play(sc, result, fps=fps, speed=speed, max_frames=max_frames)
    return write_page(path, sc.vis.static_html())
