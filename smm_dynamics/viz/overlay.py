"""Workspace overlay: a saved :class:`~smm_dynamics.workspace.WorkspaceMap` drawn around the system CoM.

A map's sets are unions of annuli (planar models, in the x-y plane of motion) or spherical shells
(spatial models) about the system centre of mass, given as radius intervals ``(r_min, r_max)`` [m]
(Titus 1998, Sec. 4.1). :func:`overlay_map` draws, centred on the CoM of the configuration shown:

* planar: flat rings (triangle meshes) at the CoM's height, PDW bands red, PIW grey; a PDW
  interval of zero width (a circle of isolated singular configurations) as a ring
  ``0.005 r_max`` wide;
* spatial: point clouds filling each shell uniformly in volume (about ``points`` in all, fixed
  seed), PDW red, PIW grey.
"""

from __future__ import annotations

import os
from pathlib import Path

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from smm_dynamics._checks import check_q
from smm_dynamics.exceptions import InvalidParameter, ViewerInputError
from smm_dynamics.viz.scenegraph import ROOT, Scene
from smm_dynamics.workspace.result import WorkspaceMap

__all__ = ["PDW_COLOR", "PIW_COLOR", "load_map", "overlay_map", "singular_configuration"]

#: Colours of the Path Dependent (red) and Path Independent (grey) Workspace.
PDW_COLOR = 0xE00000
PIW_COLOR = 0x9A9A9A
#: Most points of the spatial point clouds (each point is 12 bytes in the page).
MAX_POINTS = 2_000_000


def load_map(path: str | os.PathLike[str]) -> WorkspaceMap:
    """A map saved by ``smm map --out DIR`` (``DIR/map.npz``) or ``WorkspaceMap.save(FILE)``."""
    p = Path(path)
    f = p / "map.npz" if p.is_dir() else p
    if not f.is_file():
        raise ViewerInputError(f"map {p}", "no map.npz there (write one with `smm map MODEL --out DIR`)")
    return WorkspaceMap.load(f)


def singular_configuration(wmap: WorkspaceMap, index: int) -> np.ndarray:
    """Arm coordinates of singular configuration ``index`` of the map [rad or m], (n,)."""
    k = len(wmap.singular)
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
        raise ViewerInputError(f"map of {wmap.model}", f"singular index {index!r} is not an integer")
    if not -k <= index < k:
        raise ViewerInputError(f"map of {wmap.model}", f"singular index {index} out of range ({k} configurations)")
    return np.asarray(wmap.singular[index], dtype=float)


def _annulus(r0: float, r1: float, segments: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (2S, 3) and triangles (2S, 3) of a flat ring in the x-y plane."""
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a), np.zeros(segments)])
    verts = np.vstack([r0 * ring, r1 * ring])
    i = np.arange(segments)
    j = (i + 1) % segments
    faces = np.vstack([np.column_stack([i, j, i + segments]), np.column_stack([j, j + segments, i + segments])])
    return verts, faces


def _shell_points(r0: float, r1: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points uniform in volume in the shell ``r0 <= |x| <= r1`` (3, n)."""
    d = rng.normal(size=(3, n))
    d /= np.linalg.norm(d, axis=0)
    r = np.cbrt(rng.uniform(r0**3, r1**3, size=n))
    return d * r


def _sets(wmap: WorkspaceMap) -> list[tuple[str, float, float, int]]:
    r_max = max((b for _, b in wmap.reachable), default=1.0)
    w = 0.005 * r_max
    out = []
    for k, (a, b) in enumerate(wmap.pdw):
        if b - a < w:  # a circle or sphere of isolated singular configurations: a thin band
            c = (a + b) / 2
            a, b = max(c - w / 2, 0.0), c + w / 2
        out.append((f"pdw_{k}", a, b, PDW_COLOR))
    out += [(f"piw_{k}", a, b, PIW_COLOR) for k, (a, b) in enumerate(wmap.piw) if b > a]
    return out


def overlay_map(sc: Scene, wmap: WorkspaceMap, q: np.ndarray | None = None, *, points: int = 20000) -> np.ndarray:
    """Draw ``wmap`` around the system CoM of ``sc.robot`` at ``q`` (default neutral).

    Args:
        sc: The scene (its robot must be the map's model).
        wmap: The map.
        q: Configuration whose CoM centres the overlay (nq,).
        points: Total points of the spatial point clouds.

    Returns:
        The centre used (system CoM), world [m], (3,).

    Raises:
        ViewerInputError: The map was computed for another model.
        ShapeError, InvalidParameter: A bad ``q`` or ``points``.
    """
    if wmap.model != sc.robot.name:
        raise ViewerInputError(f"map of {wmap.model!r}", f"the scene shows {sc.robot.name!r}")
    q0 = sc.robot.neutral() if q is None else check_q(sc.robot, q)
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or not 0 < points <= MAX_POINTS:
        raise InvalidParameter("points", points, f"must be an integer in [1, {MAX_POINTS}]")
    centre = pin.centerOfMass(sc.robot.model, sc.robot.create_data(), q0)
    rng = np.random.default_rng(0)
    sets = _sets(wmap)
    total = sum(b**3 - a**3 for _, a, b, _ in sets) or 1.0
    for name, a, b, color in sets:
        node = sc.vis[f"{ROOT}/workspace/{name}"]
        opacity = 0.55 if color == PDW_COLOR else 0.3
        if wmap.planar:
            verts, faces = _annulus(a, b)
            material = mg.MeshBasicMaterial(color=color, opacity=opacity, transparent=True, side=2)
            node.set_object(mg.TriangularMeshGeometry(verts, faces), material)
        else:
            n = max(200, int(points * (b**3 - a**3) / total))
            pts = _shell_points(a, b, n, rng).astype(np.float32)
            node.set_object(mg.Points(mg.PointsGeometry(pts), mg.PointsMaterial(size=0.01 * b, color=color)))
        T = np.eye(4)
        T[:3, 3] = centre
        node.set_transform(T)
    return centre
