"""Which mesh files the viewer may read: the URDF's own folder, ``--mesh-dir`` folders, a package map.

A URDF (perhaps received from someone else) names mesh files that Pinocchio opens and meshcat
embeds, byte for byte, in the scene it sends to the browser and in ``--html`` pages. So before
anything is built, every ``<visual>`` mesh is resolved here and refused
(:class:`~smm_dynamics.exceptions.UnsafeMeshPath`) unless its real path (symbolic links
resolved) lies inside an *allowed root*:

* the URDF's own folder (``robot.source``'s folder);
* each ``mesh_dirs`` folder (``smm view --mesh-dir DIR``);
* for ``package://PKG/rest``: ``packages[PKG]`` (``--package PKG=DIR``), else ``DIR/PKG`` for
  a mesh dir, else the ancestor of the URDF's folder named ``PKG`` (the package holding it);
* for models built by ``smm.mount_arm``: example-robot-data's ``robots`` folder, the package map
  the mount used to make its ``package://`` URIs absolute.

Always refused: ``file://`` and other URI schemes, absolute paths in a user URDF, ``..`` that
leaves the root, a package name that is not a plain name (``package://../..``), a file that is
not a regular file or is larger than ``MAX_MESH_BYTES`` (64 MiB), and in a ``.dae`` file an
``<init_from>`` image that is absolute, a URI, or outside the roots, or a DTD/entity declaration.
``allow_any=True`` (``--allow-any-mesh-path``) turns the checks off.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from smm_dynamics.exceptions import UnsafeMeshPath, ViewerInputError
from smm_dynamics.model.resources import erd_robots_dir, resolve_package_uri
from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["MeshPolicy", "safe_visual_urdf"]

#: Largest mesh file read (and ``.dae`` file scanned for ``<init_from>``) [bytes].
MAX_MESH_BYTES = 64 * 1024 * 1024

_PACKAGE = re.compile(r"^package://([^/]*)/(.*)$", re.S)
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")
_INIT_FROM = re.compile(rb"<init_from[^>]*>(.*?)</init_from>", re.S)
_DECL = re.compile(rb"<!(DOCTYPE|ENTITY)", re.I)


@dataclass(frozen=True)
class MeshPolicy:
    """Where meshes may be read from.

    Attributes:
        mesh_dirs: Extra allowed folders (``--mesh-dir``).
        packages: ``package://`` name to folder (``--package NAME=DIR``).
        allow_any: Read any path (``--allow-any-mesh-path``): no check at all.
    """

    mesh_dirs: tuple[Path, ...] = ()
    packages: Mapping[str, Path] = field(default_factory=dict)
    allow_any: bool = False


def _inside(path: Path, root: Path) -> bool:
    try:
        path.relative_to(root)
    except ValueError:
        return False
    return True


def _real(p: Path) -> Path:
    return Path(os.path.realpath(p))


def _package_roots(pkg: str, urdf_dir: Path | None, policy: MeshPolicy) -> list[Path]:
    roots = [Path(policy.packages[pkg])] if pkg in policy.packages else []
    for d in policy.mesh_dirs:
        roots += [Path(d) / pkg] + ([Path(d)] if Path(d).name == pkg else [])
    if urdf_dir is not None:
        roots += [a for a in [urdf_dir, *urdf_dir.parents] if a.name == pkg][:1]
    return roots


def _resolve(uri: str, where: str, urdf_dir: Path | None, roots: list[Path], policy: MeshPolicy) -> tuple[Path, Path]:
    """The real path of mesh ``uri`` and the allowed root it lies in."""
    m = _PACKAGE.match(uri)
    if m is not None:
        pkg, rest = m.groups()
        if not pkg or pkg in (".", "..") or "\\" in pkg:
            raise UnsafeMeshPath(uri, where, "the package name must be a plain folder name")
        candidates = [(r / rest, r) for r in _package_roots(pkg, urdf_dir, policy)]
        if not candidates:
            raise UnsafeMeshPath(uri, where, f"package {pkg!r} is not mapped (give --package {pkg}=DIR)")
    elif _SCHEME.match(uri):
        raise UnsafeMeshPath(uri, where, "URIs other than package:// are not read")
    elif os.path.isabs(uri):
        candidates = [(Path(uri), r) for r in roots]
    else:
        bases = ([urdf_dir] if urdf_dir is not None else []) + [Path(d) for d in policy.mesh_dirs]
        candidates = [(b / uri, b) for b in bases]

    def home(real: Path, root: Path) -> Path | None:
        return next((r for r in [root, *roots] if _inside(real, _real(r))), None)

    for cand, root in candidates:
        real = _real(cand)
        found = home(real, root)
        if found is not None and real.is_file():
            return real, found
    for cand, root in candidates:
        if home(_real(cand), root) is None:
            raise UnsafeMeshPath(uri, where, f"resolves to {_real(cand)}, outside the allowed folders")
    raise UnsafeMeshPath(uri, where, "no such regular file in the allowed folders " + ", ".join(map(str, roots)))


def _check_dae(path: Path, roots: list[Path]) -> None:
    """Refuse a ``.dae`` file whose declarations or ``<init_from>`` images could read elsewhere."""
    data = path.read_bytes()
    if _DECL.search(data):
        raise UnsafeMeshPath(str(path), str(path), "DTD or entity declarations are not read")
    for raw in _INIT_FROM.findall(data):
        ref = raw.decode("utf-8", "replace").strip()
        if not ref:
            continue
        if _SCHEME.match(ref) or os.path.isabs(ref):
            raise UnsafeMeshPath(ref, str(path), "<init_from> must be a relative path")
        real = _real(path.parent / ref)
        if not any(_inside(real, _real(r)) for r in roots):
            raise UnsafeMeshPath(ref, str(path), f"<init_from> resolves to {real}, outside the allowed folders")


def _allowed_roots(robot: SpaceManipulator, policy: MeshPolicy) -> list[Path]:
    """The folders meshes of ``robot`` may come from (before ``package://`` roots), see the module doc."""
    roots = [Path(d) for d in policy.mesh_dirs] + [Path(p) for p in policy.packages.values()]
    if robot.source and os.path.isfile(robot.source):
        roots.insert(0, Path(robot.source).parent)
    if "mount" in robot.metadata:
        erd = erd_robots_dir()
        roots += [erd] if erd is not None else []
    return roots


def safe_visual_urdf(robot: SpaceManipulator, policy: MeshPolicy | None = None) -> str:
    """``robot.urdf`` with every ``<visual>`` mesh checked and made an absolute path, collisions dropped.

    Args:
        robot: The SpaceManipulator whose URDF text is shown.
        policy: The allowed folders (default: the URDF's own folder only).

    Returns:
        URDF text for ``pin.buildGeomFromUrdfString`` that names only checked files.

    Raises:
        UnsafeMeshPath: A mesh (or a ``.dae`` texture) breaks a rule of the module doc.
        ViewerInputError: ``robot.urdf`` is not URDF text (a description made without ``smm.load``).
    """
    policy = policy or MeshPolicy()
    try:
        root = ET.fromstring(robot.urdf)  # validated (no DTD, size capped) when smm.load built the model
    except ET.ParseError as exc:  # e.g. a SpaceManipulator made by hand, with urdf="" (the default)
        raise ViewerInputError(f"model {robot.name!r}", f"its URDF text cannot be drawn ({exc})") from None
    for link in root.iter("link"):
        for coll in link.findall("collision"):
            link.remove(coll)
    src = robot.source if robot.source and os.path.isfile(robot.source) else None
    urdf_dir = Path(src).parent if src else None
    roots = _allowed_roots(robot, policy)
    mounted = "mount" in robot.metadata
    for mesh in root.iter("mesh"):
        uri = mesh.get("filename", "")
        if policy.allow_any:
            mesh.set("filename", resolve_package_uri(uri, near=urdf_dir))
            continue
        if os.path.isabs(uri) and not mounted:
            raise UnsafeMeshPath(uri, robot.source or robot.name, "absolute paths are not read")
        real, where = _resolve(uri, robot.source or robot.name, urdf_dir, roots, policy)
        if real.stat().st_size > MAX_MESH_BYTES:
            raise UnsafeMeshPath(uri, robot.source or robot.name, f"{real.stat().st_size} bytes, over {MAX_MESH_BYTES}")
        if real.suffix.lower() == ".dae":
            _check_dae(real, [*roots, where])
        mesh.set("filename", str(real))
    return ET.tostring(root, encoding="unicode")
