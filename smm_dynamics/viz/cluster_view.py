"""Drawing of a CMG / VSCMG cluster: rotor discs, gimbal rods, momentum arrows ``h_i`` and total ``h``.

Rotor ``i`` is a disc whose axis is the spin axis ``s_i(gamma_i)`` (:meth:`Cluster.spin_axes`) on a
rod along the gimbal axis ``g_i``, with an arrow ``h_i s_i`` from its centre; the total
``h = sum_i h_i s_i`` starts at the cluster point. ``h_i`` is ``Cluster.h``, or
``I_ws,i Omega_i`` when wheel speeds are given and the wheels' spin inertias are known (a VSCMG,
or a run that records its wheel speeds). The model treats the cluster as a pure moment source at
``Cluster.position`` (the base origin if None), so the rotor offsets from that point are for
drawing only. All poses are world-frame 4x4 matrices (scale in the columns) of meshcat nodes
``smm/cmg/*``.
"""

from __future__ import annotations

from dataclasses import dataclass

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.geometry import unit_orthogonal_to

__all__ = ["ClusterView", "arrow", "frame_towards", "material", "pose"]

#: meshcat path of everything the toolkit draws.
ROOT = "smm"
TINY = 1e-4  # scale of a zero-length arrow or plume (three.js needs a non-singular matrix)
_ROTOR, _GIMBAL, _H, _H_TOTAL = 0x2E8B57, 0x333333, 0xFF8C00, 0xC71585


def frame_towards(y: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose second column is the unit vector along ``y`` (three.js cylinders are along Y)."""
    n = float(np.linalg.norm(y))
    yy = np.array([0.0, 0.0, 1.0]) if n == 0.0 else np.asarray(y, dtype=float) / n
    x = unit_orthogonal_to(yy)
    return np.column_stack([x, yy, np.cross(x, yy)])


def pose(R: np.ndarray, p: np.ndarray, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    """4x4 matrix ``[R diag(scale), p; 0, 1]``."""
    T = np.eye(4)
    T[:3, :3] = R * np.asarray(scale)
    T[:3, 3] = p
    return T


def material(color: int, opacity: float = 1.0) -> mg.MeshLambertMaterial:
    """A lit material of ``color`` (0xRRGGBB), transparent below opacity 1."""
    return mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)


def arrow(name: str, start: np.ndarray, vec: np.ndarray, radius: float) -> dict[str, np.ndarray]:
    """Poses of an arrow from ``start`` along ``vec`` [m, world]: unit-height shaft scaled, cone head ``2.5 radius``."""
    n = float(np.linalg.norm(vec))
    R = frame_towards(vec)
    head = 2.5 * radius
    shaft = max(n - head, TINY)
    head_scale = (1.0, 1.0, 1.0) if n else (TINY,) * 3
    return {
        f"{ROOT}/{name}": pose(R, start + R[:, 1] * shaft / 2, (1.0, shaft, 1.0)),
        f"{ROOT}/{name}_head": pose(R, start + R[:, 1] * (shaft + head / 2), head_scale),
    }


def _draw_arrow(vis: meshcat.Visualizer, name: str, radius: float, color: int) -> None:
    """Create the shaft and head objects of arrow ``name`` (see :func:`arrow`)."""
    vis[f"{ROOT}/{name}"].set_object(mg.Cylinder(1.0, 0.8 * radius), material(color))
    vis[f"{ROOT}/{name}_head"].set_object(
        mg.Cylinder(2.5 * radius, radiusTop=0.0, radiusBottom=2 * radius), material(color)
    )


@dataclass(frozen=True, eq=False)
class ClusterView:
    """How a cluster is drawn.

    Attributes:
        cluster: The cluster.
        point: Cluster point in the base frame [m], (3,).
        offsets: Rotor centres from the point, base axes [m], (n, 3).
        rotor: Rotor disc radius [m].
        radius: Rod and arrow radius [m].
        h_scale: Arrow length per unit momentum [m / (N m s)].
        wheel_inertia: Spin inertias ``I_ws`` [kg m^2], (n,), for arrows from wheel speeds, or None.
    """

    cluster: Cluster
    point: np.ndarray
    offsets: np.ndarray
    rotor: float
    radius: float
    h_scale: float
    wheel_inertia: np.ndarray | None = None

    @classmethod
    def build(
        cls, cluster: Cluster, reach: float, length: float, h_max: float, wheel_inertia: np.ndarray | None = None
    ) -> ClusterView:
        """Rotors ``0.35 reach`` from the point along their gimbal axes (spread when axes repeat).

        Args:
            cluster: The cluster.
            reach: Half-size of the body carrying it [m].
            length: Length of an arrow of momentum ``h_max`` [m].
            h_max: Momentum drawn ``length`` long [N m s], > 0.
            wheel_inertia: Spin inertias (default: a VSCMG's ``wheel_spin_inertia``).
        """
        radius = 0.02 * reach
        rotor = 0.15 * reach
        off = 0.35 * reach * cluster.gimbal_axes.T
        gaps = np.linalg.norm(off[:, None, :] - off[None, :, :], axis=2) + np.eye(cluster.n) * 1e9
        if cluster.n > 1 and gaps.min() < 2.5 * rotor:  # repeated gimbal axes (parallel cluster)
            side = unit_orthogonal_to(cluster.gimbal_axes[:, 0])
            off = off + np.outer(np.arange(cluster.n) - (cluster.n - 1) / 2, 2.5 * rotor * side)
        point = np.zeros(3) if cluster.position is None else np.asarray(cluster.position, dtype=float)
        if wheel_inertia is None and hasattr(cluster, "wheel_spin_inertia"):
            wheel_inertia = np.asarray(cluster.wheel_spin_inertia, dtype=float)
        return cls(cluster, point, off, rotor, radius, length / max(h_max, 1e-12), wheel_inertia)

    def momenta(self, wheel_speed: np.ndarray | None = None) -> np.ndarray:
        """Rotor momentum magnitudes ``h_i`` [N m s], (n,)."""
        if wheel_speed is not None and self.wheel_inertia is not None:
            return self.wheel_inertia * np.asarray(wheel_speed, dtype=float)
        return np.asarray(self.cluster.h, dtype=float)

    def draw(self, vis: meshcat.Visualizer) -> None:
        """Create the cluster's objects in ``vis``."""
        for i in range(self.cluster.n):
            vis[f"{ROOT}/cmg/rotor_{i}"].set_object(mg.Cylinder(0.25 * self.rotor, self.rotor), material(_ROTOR))
            vis[f"{ROOT}/cmg/gimbal_{i}"].set_object(
                mg.Cylinder(2.6 * self.rotor, 0.4 * self.radius), material(_GIMBAL)
            )
            _draw_arrow(vis, f"cmg/h_{i}", self.radius, _H)
        _draw_arrow(vis, "cmg/h_total", self.radius, _H_TOTAL)

    def poses(
        self, base: pin.SE3, gamma: np.ndarray | None = None, wheel_speed: np.ndarray | None = None
    ) -> dict[str, np.ndarray]:
        """World poses of the cluster's nodes for the base pose ``base`` and gimbal angles ``gamma`` [rad], (n,)."""
        c = self.cluster
        g = np.zeros(c.n) if gamma is None else c.check_angles(gamma)
        R, S, G, Tq = base.rotation, c.spin_axes(g), c.gimbal_axes, c.torque_axes(g)
        h = self.momenta(wheel_speed)
        centre = base.act(self.point)
        out: dict[str, np.ndarray] = {}
        for i in range(c.n):
            p = centre + R @ self.offsets[i]
            out[f"{ROOT}/cmg/rotor_{i}"] = pose(R @ np.column_stack([G[:, i], S[:, i], Tq[:, i]]), p)  # Y = spin
            out[f"{ROOT}/cmg/gimbal_{i}"] = pose(R @ frame_towards(G[:, i]), p)
            out |= arrow(f"cmg/h_{i}", p, R @ S[:, i] * h[i] * self.h_scale, self.radius)
        out |= arrow("cmg/h_total", centre, R @ (S @ h) * self.h_scale, self.radius)
        return out
