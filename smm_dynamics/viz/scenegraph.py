"""The meshcat scene of an SMM: bodies, frames, CMG/VSCMG cluster, thrusters, camera.

:func:`scene` draws, under the meshcat path ``smm/``:

* ``robot/visuals/*``: the URDF visuals (Pinocchio's ``MeshcatVisualizer`` loads them; meshes
  are read only where :mod:`smm_dynamics.viz.mesh_paths` allows). The base is drawn translucent
  so that the cluster and frames inside it stay visible.
* ``sticks/*``: for every moving arm body without a visual (``antonello2019_smm``), a cylinder
  from its joint origin to each child joint origin (and to the end-effector frame), radius
  ``Scene.radius``, plus a sphere at the joint; taken from ``model.jointPlacements``.
* ``frames/{base,ee,com}``: triads at the base frame, the end-effector frame and the system
  centre of mass (``pin.centerOfMass``, world axes).
* ``cmg/*``: the CMG/VSCMG cluster of ``robot.cmg`` (:mod:`smm_dynamics.viz.cluster_view`): rotor
  discs, gimbal rods, momentum arrows ``h_i s_i`` and the total ``h``, arrows ``0.8 x size`` long
  for ``h_max``.
* ``thrusters/*``: each jet of a :class:`ThrusterSet` as a nozzle cone at ``r_i`` opening
  against its push ``d_i``, and a plume of length ``plume * sigma_i / sigma_max`` (0 when off).

Every node's pose is a world-frame 4x4 matrix from :meth:`Scene.poses` (scale in its columns:
cylinder arrows are unit-height and scaled along their axis), so a still frame and every frame
of an animation come from the same function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from smm_dynamics._checks import check_q
from smm_dynamics.actuators.thrusters import ThrusterSet
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.model.space_manipulator import SpaceManipulator, as_robot
from smm_dynamics.viz.cluster_view import ROOT, TINY, ClusterView, frame_towards, material
from smm_dynamics.viz.cluster_view import pose as _pose
from smm_dynamics.viz.mesh_paths import MeshPolicy
from smm_dynamics.viz.meshcat_view import visual_model

__all__ = ["ROOT", "Scene", "frame_towards", "scene"]

_COLORS = {"stick": 0x4A7BB7, "joint": 0x333333, "nozzle": 0x555555, "plume": 0xFF4500, "com": 0xFFD700}
_TRIADS = {"base": 0.9, "ee": 0.45, "com": 0.5}  # axis lengths per base radius


@dataclass
class Scene:
    """A drawn SMM scene and how to pose it.

    Attributes:
        robot: The SpaceManipulator drawn.
        vis: The ``meshcat.Visualizer`` (root path) it is drawn in.
        geom: Its visual ``pin.GeometryModel``.
        cmg: How the CMG/VSCMG cluster (``robot.cmg``) is drawn, or None.
        thrusters: The thrusters drawn or None.
        radius: Stick radius [m].
        size: Characteristic size of the system [m] (base radius plus arm reach).
        plume: Plume length at full thrust [m].
        sticks: ``(path, joint id, placement in the joint frame, length)`` of each stick.
    """

    robot: SpaceManipulator
    vis: meshcat.Visualizer
    geom: pin.GeometryModel
    cmg: ClusterView | None
    thrusters: ThrusterSet | None
    radius: float
    size: float
    plume: float
    sticks: list[tuple[str, int, pin.SE3, float]] = field(default_factory=list)
    data: pin.Data = field(init=False, repr=False)
    gdata: pin.GeometryData = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.data = self.robot.create_data()
        self.gdata = self.geom.createData()

    # ------------------------------------------------------------------ poses

    @property
    def cluster(self) -> Cluster | None:
        """The cluster drawn, or None."""
        return None if self.cmg is None else self.cmg.cluster

    def poses(
        self,
        q: np.ndarray,
        gamma: np.ndarray | None = None,
        wheel_speed: np.ndarray | None = None,
        thrust: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """World pose (4, 4) of every node, meshcat path relative to ``vis`` -> matrix (scale in columns).

        Args:
            q: Configuration (nq,), Pinocchio layout.
            gamma: Gimbal angles [rad], (n,); default zeros.
            wheel_speed: VSCMG wheel speeds [rad/s], (n,); default: the nominal ``h``.
            thrust: Thrusts [N], (m,); default zeros.
        """
        model, data = self.robot.model, self.data
        q = check_q(self.robot, q)
        pin.framesForwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, self.geom, self.gdata)
        out: dict[str, np.ndarray] = {}
        for obj, M in zip(self.geom.geometryObjects, self.gdata.oMg, strict=True):
            out[f"{ROOT}/robot/visuals/{obj.name}"] = M.homogeneous @ np.diag([*obj.meshScale, 1.0])
        for path, jid, local, _ in self.sticks:
            out[path] = (data.oMi[jid] * local).homogeneous
        base = data.oMf[self.robot.base_frame_id]
        out[f"{ROOT}/frames/base"] = base.homogeneous
        out[f"{ROOT}/frames/ee"] = data.oMf[self.robot.ee_frame_id].homogeneous
        out[f"{ROOT}/frames/com"] = _pose(np.eye(3), pin.centerOfMass(model, data, q))
        if self.cmg is not None:
            out |= self.cmg.poses(base, gamma, wheel_speed)
        if self.thrusters is not None:
            out |= self._thruster_poses(base, thrust)
        return out

    def _thruster_poses(self, base: pin.SE3, thrust: np.ndarray | None) -> dict[str, np.ndarray]:
        T = self.thrusters
        assert T is not None
        sigma = np.zeros(T.n) if thrust is None else np.asarray(thrust, dtype=float).reshape(T.n)
        out: dict[str, np.ndarray] = {}
        nozzle = 3.0 * self.radius
        for i in range(T.n):
            R = base.rotation @ frame_towards(-T.directions[i])  # Y along the exhaust
            p = base.act(T.positions[i])
            out[f"{ROOT}/thrusters/nozzle_{i}"] = _pose(R, p + R[:, 1] * nozzle / 2)
            length = max(self.plume * float(sigma[i]) / float(T.max_thrust[i]), TINY)
            out[f"{ROOT}/thrusters/plume_{i}"] = _pose(R, p + R[:, 1] * (nozzle + length / 2), (1.0, length, 1.0))
        return out

    # ------------------------------------------------------------------ drawing

    def show(
        self,
        q: np.ndarray,
        gamma: np.ndarray | None = None,
        wheel_speed: np.ndarray | None = None,
        thrust: np.ndarray | None = None,
    ) -> None:
        """Set every node to its pose at this state (see :meth:`poses`)."""
        for path, T in self.poses(q, gamma, wheel_speed, thrust).items():
            self.vis[path].set_transform(T)

    def points(self, q: np.ndarray) -> np.ndarray:
        """Points the camera must see at ``q``: joint origins, frames, base extent [m], world, (k, 3)."""
        pin.framesForwardKinematics(self.robot.model, self.data, check_q(self.robot, q))
        ee = self.data.oMf[self.robot.ee_frame_id]
        pts = [M.translation for M in self.data.oMi[1:]] + [
            ee.act(_TRIADS["ee"] * self.base_radius * e) for e in np.eye(3)
        ]
        base = self.data.oMf[self.robot.base_frame_id]
        pts += [base.act(s * self.base_radius * e) for s in (-1, 1) for e in np.eye(3)]
        return np.array(pts)

    @property
    def base_radius(self) -> float:
        """Radius of the base's visuals about the base origin [m]."""
        r = [o.geometry.aabb_radius for o in self.geom.geometryObjects if o.parentJoint == 1]
        return float(max(r, default=0.25 * self.size))


def _reach(robot: SpaceManipulator) -> float:
    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, robot.neutral())
    base = data.oMf[robot.base_frame_id].translation
    pts = [M.translation for M in data.oMi[1:]] + [data.oMf[robot.ee_frame_id].translation]
    return float(max(np.linalg.norm(p - base) for p in pts))


def _sticks(robot: SpaceManipulator, geom: pin.GeometryModel) -> list[tuple[str, int, pin.SE3, float]]:
    """Cylinders (in joint frames, Y along the segment) for moving arm bodies that have no visual."""
    model = robot.model
    drawn = {o.parentJoint for o in geom.geometryObjects}
    ee = model.frames[robot.ee_frame_id]
    out = []
    for j in range(1, model.njoints):
        kids = [c for c in range(j + 1, model.njoints) if model.parents[c] == j]
        if j == 1:  # the base: a mast to each arm root that has no visual of its own
            kids = [c for c in kids if c not in drawn]
        elif j in drawn:
            continue
        ends = [model.jointPlacements[c].translation for c in kids]
        ends += [ee.placement.translation] if ee.parentJoint == j and j != 1 else []
        if j != 1:
            out.append((f"{ROOT}/sticks/{model.names[j]}_joint", j, pin.SE3.Identity(), 0.0))
        for k, e in enumerate(ends):
            length = float(np.linalg.norm(e))
            if length > 1e-9:
                out.append((f"{ROOT}/sticks/{model.names[j]}_{k}", j, pin.SE3(frame_towards(e), e / 2), length))
    return out


def _draw_robot(sc: Scene) -> None:
    from pinocchio.visualize import MeshcatVisualizer

    viz = MeshcatVisualizer(sc.robot.model, None, sc.geom)
    viz.initViewer(viewer=sc.vis)
    viz.viewerRootNodeName = f"{ROOT}/robot"
    viz.viewerVisualGroupName = f"{ROOT}/robot/visuals"
    for obj in sc.geom.geometryObjects:
        base = obj.parentJoint == 1
        mesh = obj.meshPath.lower().endswith((".dae", ".stl", ".obj"))
        color = [0.83, 0.69, 0.22, 0.45] if base else None if mesh else [0.44, 0.56, 0.69, 1.0]
        viz.loadViewerGeometryObject(obj, pin.GeometryType.VISUAL, color)


def _draw_markers(sc: Scene) -> None:
    v, r = sc.vis, sc.radius
    for path, _, _, length in sc.sticks:
        if length == 0.0:
            v[path].set_object(mg.Sphere(1.6 * r), material(_COLORS["joint"]))
        else:
            v[path].set_object(mg.Cylinder(length, r), material(_COLORS["stick"]))
    for name, scale in _TRIADS.items():
        v[f"{ROOT}/frames/{name}"].set_object(mg.triad(scale * sc.base_radius))
    v[f"{ROOT}/frames/com/dot"].set_object(mg.Sphere(1.5 * r), material(_COLORS["com"]))


def _draw_thrusters(sc: Scene) -> None:
    v, r = sc.vis, sc.radius
    assert sc.thrusters is not None
    for i in range(sc.thrusters.n):
        v[f"{ROOT}/thrusters/nozzle_{i}"].set_object(
            mg.Cylinder(3 * r, radiusTop=2 * r, radiusBottom=0.8 * r), material(_COLORS["nozzle"])
        )
        v[f"{ROOT}/thrusters/plume_{i}"].set_object(
            mg.Cylinder(1.0, radiusTop=0.0, radiusBottom=2 * r), material(_COLORS["plume"], 0.8)
        )


def frame_camera(vis: meshcat.Visualizer, points: np.ndarray, *, planar: bool = False) -> np.ndarray:
    """Frame meshcat's default camera on ``points`` (k, 3) [m, world]; returns the centre used (3,).

    meshcat's orbit camera always looks at the origin, so the drawing (node ``smm``) is shifted by
    ``-centre`` (the centre of the points' bounding box) and the grid put just below it; the camera
    sits on a diagonal far enough for the bounding sphere to fit meshcat's 75 deg field of view
    (steeply above for planar models, whose motion is in the x-y plane).
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-3)
    d = 1.05 * radius / np.sin(np.radians(37.5))  # the bounding sphere fits the half field of view
    direction = np.array([0.35, -0.45, 1.0]) if planar else np.array([1.0, -0.8, 0.55])
    eye = direction / np.linalg.norm(direction) * d
    vis[ROOT].set_transform(_pose(np.eye(3), -centre))
    vis["/Grid"].set_transform(_pose(np.eye(3), np.array([0.0, 0.0, lo[2] - centre[2] - 0.05 * radius])))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [eye[0], eye[2], -eye[1]])  # three.js Y up
    return centre


def _check_scene_args(thrusters: object, policy: object, h_max: object) -> None:
    """Types of :func:`scene`'s options (a wrong one is a named error, not an AttributeError while drawing)."""
    if thrusters is not None and not isinstance(thrusters, ThrusterSet):
        raise InvalidParameter("thrusters", thrusters, "must be a ThrusterSet or None")
    if policy is not None and not isinstance(policy, MeshPolicy):
        raise InvalidParameter("policy", policy, "must be a MeshPolicy or None")
    ok = isinstance(h_max, (int, float, np.number)) and not isinstance(h_max, bool) and 0 < h_max < math.inf
    if h_max is not None and not ok:
        raise InvalidParameter("h_max", h_max, "must be a finite momentum > 0 [N m s] or None")


def scene(
    robot: SpaceManipulator,
    vis: meshcat.Visualizer | None = None,
    *,
    q: np.ndarray | None = None,
    thrusters: ThrusterSet | None = None,
    policy: MeshPolicy | None = None,
    h_max: float | None = None,
) -> Scene:
    """Draw ``robot`` (bodies, frames, cluster, thrusters) into ``vis`` and frame the camera on it.

    Args:
        robot: The SpaceManipulator.
        vis: The meshcat visualizer; default an in-process recording one
            (:func:`smm_dynamics.viz.recording.recording_visualizer`, for HTML pages).
        q: Configuration shown first (nq,); default ``robot.neutral()``.
        thrusters: Jets on the base to draw, or None.
        policy: Folders meshes may be read from (:class:`MeshPolicy`).
        h_max: Largest total momentum to be shown [N m s], for the arrow scale (default: the
            nominal ``|sum h_i|`` bound ``sum h_i``).

    Returns:
        The :class:`Scene`; ``scene.vis`` is the visualizer.
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.viz.scene")
    _check_scene_args(thrusters, policy, h_max)
    if vis is None:
        from smm_dynamics.viz.recording import recording_visualizer

        vis = recording_visualizer()
    geom = visual_model(robot, policy)
    size = _reach(robot)
    cluster = robot.cmg if isinstance(robot.cmg, Cluster) else None
    base_r = max((o.geometry.aabb_radius for o in geom.geometryObjects if o.parentJoint == 1), default=0.3 * size)
    size = max(size, base_r)
    radius = 0.015 * size
    cmg = None
    if cluster is not None:
        cmg = ClusterView.build(cluster, base_r, 0.8 * size, h_max or float(np.sum(cluster.h)))
    sc = Scene(robot, vis, geom, cmg, thrusters, radius, size, 0.6 * base_r)
    sc.sticks = _sticks(robot, geom)
    vis[ROOT].delete()
    _draw_robot(sc)
    _draw_markers(sc)
    if cmg is not None:
        cmg.draw(vis)
    if thrusters is not None:
        _draw_thrusters(sc)
    q0 = robot.neutral() if q is None else q
    sc.show(q0)
    frame_camera(vis, sc.points(q0), planar=robot.planar)
    return sc
