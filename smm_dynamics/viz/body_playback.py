"""Playback of CMG-only runs, which have no manipulator: a rigid body turning with its cluster.

Two scenario families record an attitude and gimbal angles but no ``q``:

* ``kind == "cmg_satellite"`` (Valk et al. 2018, Sec. VI): a satellite with the four-CMG pyramid
  ``Cluster.pyramid(4, skew, h = J_Wh Omega_0)``; attitude ``attitude_mrp (T, 3)`` (MRPs of the body
  w.r.t. inertial, :func:`~smm_dynamics.cmg.attitude.mrp_to_matrix`), arrows ``h_i = J_Wh Omega_i``
  from ``wheel_speed (T, 4)``. The body is drawn as a 1.2 m cube (its inertia
  ``diag(214, 201, 500) kg m^2`` is not that of any box, so no size follows from it).
* ``kind == "cmg_fall"`` (Berry et al. 2016, Sec. V-A): a person pivoting at the feet with two
  parallel CMGs ``Cluster.parallel(n, h = J_Ws Omega, axis = z)``; attitude ``theta (T, 3)``, Euler
  3-2-3 angles of ``C_NB = Rz(t1) Ry(t2) Rz(t3)``. The body is a 0.4 x 0.25 x ``2 h_H`` box standing
  on the origin, the cluster drawn at its centre of mass (height ``h_H``).

The sizes and cluster points are drawing only; the frames of the animation and the arrows follow
the recorded series exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from smm_dynamics.cmg.attitude import mrp_to_matrix
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.exceptions import ViewerInputError
from smm_dynamics.result import Result
from smm_dynamics.viz.cluster_view import ROOT, ClusterView, material, pose

__all__ = ["KINDS", "BodyRun", "body_run", "draw_body"]

#: Result kinds this module plays.
KINDS = ("cmg_satellite", "cmg_fall")


@dataclass(frozen=True, eq=False)
class BodyRun:
    """A CMG-only run as a rigid body with a cluster.

    Attributes:
        cmg: How the cluster is drawn (its point in body axes).
        attitude: ``C_NB`` (body axes to world) per sample, (T, 3, 3).
        gamma: Gimbal angles [rad], (T, n).
        wheel_speed: Wheel speeds [rad/s], (T, n), or None (constant ``h``).
        box: Body box size [m], (3,).
        box_centre: Box centre in body axes [m], (3,).
    """

    cmg: ClusterView
    attitude: np.ndarray
    gamma: np.ndarray
    wheel_speed: np.ndarray | None
    box: np.ndarray
    box_centre: np.ndarray

    def poses(self, k: int) -> dict[str, np.ndarray]:
        """World poses of every node at sample ``k``."""
        base = pin.SE3(self.attitude[k], np.zeros(3))
        out = {f"{ROOT}/body": pose(self.attitude[k], self.attitude[k] @ self.box_centre)}
        out[f"{ROOT}/frames/base"] = base.homogeneous
        w = None if self.wheel_speed is None else self.wheel_speed[k]
        return out | self.cmg.poses(base, self.gamma[k], w)

    def points(self) -> np.ndarray:
        """Corners of the body's box over every attitude it takes [m], world, (8 T', 3)."""
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * self.box / 2
        step = max(1, len(self.attitude) // 50)
        return np.vstack([(R @ (corners + self.box_centre).T).T for R in self.attitude[::step]])


def _array(result: Result, key: str, width: int) -> np.ndarray:
    if key not in result:
        raise ViewerInputError(f"Result {result.name!r}", f"kind {result.kind!r} needs the array {key!r}")
    a = np.asarray(result[key], dtype=float)
    if a.ndim != 2 or a.shape[1] != width or not np.all(np.isfinite(a)):
        raise ViewerInputError(
            f"Result {result.name!r}", f"{key!r} must be finite of shape (T, {width}), got {a.shape}"
        )
    return a


def body_run(result: Result) -> BodyRun:
    """The rigid body and cluster of a ``cmg_satellite`` or ``cmg_fall`` result.

    Raises:
        ViewerInputError: Another kind, or a missing or malformed array or parameter.
    """
    try:
        if result.kind == "cmg_satellite":
            p = result.parameters["scenario"]
            J, h0 = float(p["J_Wh"]), float(p["J_Wh"]) * float(p["wheel_speed"])
            cluster = Cluster.pyramid(4, float(p["skew"]), h=h0)
            att = np.array([mrp_to_matrix(r) for r in _array(result, "attitude_mrp", 3)])
            wheel = _array(result, "wheel_speed", 4) if "wheel_speed" in result else None
            box, centre, reach, inertia = np.full(3, 1.2), np.zeros(3), 0.6, np.full(4, J)
        elif result.kind == "cmg_fall":
            p = result.parameters
            n, hh = int(p["n"]), float(p["h_H"])
            cluster = Cluster.parallel(n, h=float(p["J_Ws"]) * float(p["rotor_speed"]), axis=(0.0, 0.0, 1.0))
            att = Rotation.from_euler("ZYZ", _array(result, "theta", 3)).as_matrix()
            box, centre, reach, wheel, inertia = np.array([0.4, 0.25, 2 * hh]), np.array([0, 0, hh]), 0.25, None, None
        else:
            raise ViewerInputError(f"Result {result.name!r}", f"kind {result.kind!r} is not a CMG-only run {KINDS}")
    except (KeyError, TypeError, ValueError) as exc:
        raise ViewerInputError(
            f"Result {result.name!r}", f"parameters incomplete for kind {result.kind!r}: {exc}"
        ) from None
    gamma = _array(result, "gamma", cluster.n)
    h_max = float(np.max(np.abs(wheel) @ inertia)) if wheel is not None else float(np.sum(cluster.h))
    view = ClusterView.build(cluster, reach, 0.8 * float(np.max(box)), h_max, inertia)
    view = ClusterView(cluster, centre, view.offsets, view.rotor, view.radius, view.h_scale, inertia)
    return BodyRun(view, att, gamma, wheel, box, centre)


def draw_body(vis: meshcat.Visualizer, run: BodyRun) -> None:
    """Create the body box (translucent), its frame and the cluster in ``vis``."""
    vis[ROOT].delete()
    vis[f"{ROOT}/body"].set_object(mg.Box(run.box.tolist()), material(0xD4AF37, 0.45))
    vis[f"{ROOT}/frames/base"].set_object(mg.triad(0.6 * float(np.max(run.box))))
    run.cmg.draw(vis)
