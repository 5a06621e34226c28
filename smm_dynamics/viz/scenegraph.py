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
* ``cmg/*``: rotor ``i`` of ``robot.cmg`` is a disc whose axis is the spin axis
  ``s_i(gamma_i)`` (:meth:`Cluster.spin_axes`), on a rod along the gimbal axis ``g_i``, with a
  momentum arrow ``h_i s_i`` and the total ``h = sum h_i s_i`` from the cluster centre. The model
  treats the cluster as a pure moment source at ``Cluster.position`` (base origin if None), so the
  rotor offsets from that point (``0.6 * base size`` along ``g_i``, spread sideways when gimbal
  axes repeat) are for drawing only. Arrows are ``Scene.h_scale`` metres per N m s.
* ``thrusters/*``: each jet of a :class:`ThrusterSet` as a nozzle cone at ``r_i`` opening
  against its push ``d_i``, and a plume of length ``plume * sigma_i / sigma_max`` (0 when off).

Every node's pose is a world-frame 4x4 matrix from :meth:`Scene.poses` (scale in its columns:
cylinder arrows are unit-height and scaled along their axis), so a still frame and every frame
of an animation come from the same function.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from smm_dynamics._checks import check_q
from smm_dynamics.actuators.thrusters import ThrusterSet
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.geometry import unit_orthogonal_to
from smm_dynamics.model.space_manipulator import SpaceManipulator
from smm_dynamics.viz.mesh_paths import MeshPolicy
from smm_dynamics.viz.meshcat_view import visual_model

__all__ = ["ROOT", "Scene", "frame_towards", "scene"]

#: meshcat path of everything the toolkit draws.
ROOT = "smm"
_TINY = 1e-4  # scale of a zero-length arrow or plume (three.js needs a non-singular matrix)
_COLORS = {"base": 0xD4AF37, "arm": 0x6F8FAF, "stick": 0x4A7BB7, "rotor": 0x2E8B57, "gimbal": 0x333333}
_TRIADS = {"base": 0.9, "ee": 0.45, "com": 0.5}  # axis lengths per base radius
_COLORS |= {"h": 0xFF8C00, "h_total": 0xC71585, "nozzle": 0x555555, "plume": 0xFF4500, "com": 0xFFD700}


def frame_towards(y: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose second column is the unit vector along ``y`` (three.js cylinders are along Y)."""
    n = float(np.linalg.norm(y))
    yy = np.array([0.0, 0.0, 1.0]) if n == 0.0 else np.asarray(y, dtype=float) / n
    x = unit_orthogonal_to(yy)
    return np.column_stack([x, yy, np.cross(x, yy)])


def _pose(R: np.ndarray, p: np.ndarray, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R * np.asarray(scale)
    T[:3, 3] = p
    return T


@dataclass
class Scene:
    """A drawn SMM scene and how to pose it.

    Attributes:
        robot: The SpaceManipulator drawn.
        vis: The ``meshcat.Visualizer`` (root path) it is drawn in.
        geom: Its visual ``pin.GeometryModel``.
        cluster: The CMG/VSCMG cluster drawn (``robot.cmg``) or None.
        thrusters: The thrusters drawn or None.
        radius: Stick radius [m].
        size: Characteristic size of the system [m] (base radius plus arm reach).
        h_scale: Arrow length per unit momentum [m / (N m s)].
        plume: Plume length at full thrust [m].
        rotor_offsets: Rotor centres in base axes from the cluster point [m], (n, 3).
        sticks: ``(path, joint id, placement in the joint frame, length)`` of each stick.
    """

    robot: SpaceManipulator
    vis: meshcat.Visualizer
    geom: pin.GeometryModel
    cluster: Cluster | None
    thrusters: ThrusterSet | None
    radius: float
    size: float
    h_scale: float
    plume: float
    rotor_offsets: np.ndarray
    sticks: list[tuple[str, int, pin.SE3, float]] = field(default_factory=list)
    data: pin.Data = field(init=False, repr=False)
    gdata: pin.GeometryData = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.data = self.robot.create_data()
        self.gdata = self.geom.createData()

    # ------------------------------------------------------------------ poses

    def rotor_momenta(self, wheel_speed: np.ndarray | None = None) -> np.ndarray:
        """Rotor momentum magnitudes ``h_i`` [N m s], (n,): ``I_ws Omega_i`` for a VSCMG with speeds given."""
        assert self.cluster is not None
        if wheel_speed is not None and hasattr(self.cluster, "wheel_spin_inertia"):
            return np.asarray(self.cluster.wheel_spin_inertia) * np.asarray(wheel_speed, dtype=float)
        return np.asarray(self.cluster.h, dtype=float)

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
        pin.framesForwardKinematics(model, data, check_q(self.robot, q))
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
        if self.cluster is not None:
            out |= self._cluster_poses(base, gamma, wheel_speed)
        if self.thrusters is not None:
            out |= self._thruster_poses(base, thrust)
        return out

    def cluster_point(self) -> np.ndarray:
        """Where the cluster is drawn, base frame [m], (3,)."""
        assert self.cluster is not None
        return np.zeros(3) if self.cluster.position is None else np.asarray(self.cluster.position, dtype=float)

    def _cluster_poses(
        self, base: pin.SE3, gamma: np.ndarray | None, wheel_speed: np.ndarray | None
    ) -> dict[str, np.ndarray]:
        c = self.cluster
        assert c is not None
        g = np.zeros(c.n) if gamma is None else c.check_angles(gamma)
        R, S, G, Tq = base.rotation, c.spin_axes(g), c.gimbal_axes, c.torque_axes(g)
        h = self.rotor_momenta(wheel_speed)
        centre = base.act(self.cluster_point())
        out: dict[str, np.ndarray] = {}
        for i in range(c.n):
            p = centre + R @ self.rotor_offsets[i]
            rot = R @ np.column_stack([G[:, i], S[:, i], Tq[:, i]])  # Y along the spin axis
            out[f"{ROOT}/cmg/rotor_{i}"] = _pose(rot, p)
            out[f"{ROOT}/cmg/gimbal_{i}"] = _pose(R @ frame_towards(G[:, i]), p)
            out |= self._arrow(f"cmg/h_{i}", p, R @ S[:, i] * h[i] * self.h_scale)
        out |= self._arrow("cmg/h_total", centre, R @ (S @ h) * self.h_scale)
        return out

    def _arrow(self, name: str, start: np.ndarray, vec: np.ndarray) -> dict[str, np.ndarray]:
        """Shaft (unit cylinder scaled to ``|vec|``) and head of an arrow from ``start`` along ``vec``."""
        n = float(np.linalg.norm(vec))
        R = frame_towards(vec)
        head = 2.5 * self.radius
        shaft = max(n - head, _TINY)
        head_scale = (1.0, 1.0, 1.0) if n else (_TINY,) * 3
        return {
            f"{ROOT}/{name}": _pose(R, start + R[:, 1] * shaft / 2, (1.0, shaft, 1.0)),
            f"{ROOT}/{name}_head": _pose(R, start + R[:, 1] * (shaft + head / 2), head_scale),
        }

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
            length = max(self.plume * float(sigma[i]) / float(T.max_thrust[i]), _TINY)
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


def _rotor_offsets(cluster: Cluster, d: float, r: float) -> np.ndarray:
    off = d * cluster.gimbal_axes.T
    gaps = np.linalg.norm(off[:, None, :] - off[None, :, :], axis=2) + np.eye(cluster.n) * 1e9
    if cluster.n > 1 and gaps.min() < 2.5 * r:  # repeated gimbal axes (parallel cluster): spread them
        side = unit_orthogonal_to(cluster.gimbal_axes[:, 0])
        off = off + np.outer(np.arange(cluster.n) - (cluster.n - 1) / 2, 2.5 * r * side)
    return off


def _material(color: int, opacity: float = 1.0) -> mg.MeshLambertMaterial:
    return mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)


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
            v[path].set_object(mg.Sphere(1.6 * r), _material(_COLORS["gimbal"]))
        else:
            v[path].set_object(mg.Cylinder(length, r), _material(_COLORS["stick"]))
    for name, scale in _TRIADS.items():
        v[f"{ROOT}/frames/{name}"].set_object(mg.triad(scale * sc.base_radius))
    v[f"{ROOT}/frames/com/dot"].set_object(mg.Sphere(1.5 * r), _material(_COLORS["com"]))


def _draw_cluster(sc: Scene) -> None:
    v, r = sc.vis, sc.radius
    rotor = 0.15 * sc.base_radius
    assert sc.cluster is not None
    for i in range(sc.cluster.n):
        v[f"{ROOT}/cmg/rotor_{i}"].set_object(mg.Cylinder(0.25 * rotor, rotor), _material(_COLORS["rotor"]))
        v[f"{ROOT}/cmg/gimbal_{i}"].set_object(mg.Cylinder(2.6 * rotor, 0.4 * r), _material(_COLORS["gimbal"]))
    for name in [f"h_{i}" for i in range(sc.cluster.n)] + ["h_total"]:
        color = _COLORS["h_total" if name == "h_total" else "h"]
        v[f"{ROOT}/cmg/{name}"].set_object(mg.Cylinder(1.0, 0.8 * r), _material(color))
        cone = mg.Cylinder(2.5 * r, radiusTop=0.0, radiusBottom=2 * r)
        v[f"{ROOT}/cmg/{name}_head"].set_object(cone, _material(color))


def _draw_thrusters(sc: Scene) -> None:
    v, r = sc.vis, sc.radius
    assert sc.thrusters is not None
    for i in range(sc.thrusters.n):
        v[f"{ROOT}/thrusters/nozzle_{i}"].set_object(
            mg.Cylinder(3 * r, radiusTop=2 * r, radiusBottom=0.8 * r), _material(_COLORS["nozzle"])
        )
        v[f"{ROOT}/thrusters/plume_{i}"].set_object(
            mg.Cylinder(1.0, radiusTop=0.0, radiusBottom=2 * r), _material(_COLORS["plume"], 0.8)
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
    d = 1.15 * radius / np.tan(np.radians(37.5))
    direction = np.array([0.35, -0.45, 1.0]) if planar else np.array([1.0, -0.8, 0.55])
    eye = direction / np.linalg.norm(direction) * d
    vis[ROOT].set_transform(_pose(np.eye(3), -centre))
    vis["/Grid"].set_transform(_pose(np.eye(3), np.array([0.0, 0.0, lo[2] - centre[2] - 0.05 * radius])))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [eye[0], eye[2], -eye[1]])  # three.js Y up
    return centre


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
    if vis is None:
        from smm_dynamics.viz.recording import recording_visualizer

        vis = recording_visualizer()
    geom = visual_model(robot, policy)
    size = _reach(robot)
    cluster = robot.cmg if isinstance(robot.cmg, Cluster) else None
    base_r = max((o.geometry.aabb_radius for o in geom.geometryObjects if o.parentJoint == 1), default=0.3 * size)
    size = max(size, base_r)
    radius = 0.015 * size
    hmax = h_max if h_max else (float(np.sum(cluster.h)) if cluster is not None else 1.0)
    offsets = np.zeros((0, 3)) if cluster is None else _rotor_offsets(cluster, 0.6 * base_r / np.sqrt(3), radius)
    sc = Scene(robot, vis, geom, cluster, thrusters, radius, size, 0.8 * size / max(hmax, 1e-12), 0.6 * base_r, offsets)
    sc.sticks = _sticks(robot, geom)
    vis[ROOT].delete()
    _draw_robot(sc)
    _draw_markers(sc)
    if cluster is not None:
        _draw_cluster(sc)
    if thrusters is not None:
        _draw_thrusters(sc)
    q0 = robot.neutral() if q is None else q
    sc.show(q0)
    frame_camera(vis, sc.points(q0), planar=robot.planar)
    return sc
