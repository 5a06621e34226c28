"""Where model files live: the bundled models (package data) and example-robot-data's share folder.

example-robot-data 6.x from PyPI ships its URDFs under
``<site-packages>/cmeel.prefix/share/example-robot-data/robots`` and has no
Python loader; :func:`erd_robots_dir` finds that folder from the installed
distribution's file list (no import of the package, no network), honouring the
``EXAMPLE_ROBOT_DATA_DIR`` environment variable first.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import warnings
from functools import lru_cache
from importlib import metadata, resources
from pathlib import Path

from smm_dynamics.exceptions import UnknownModel

__all__ = [
    "ERD_ROBOTS",
    "bundled_dir",
    "erd_robot",
    "erd_robots_dir",
    "resolve_package_uri",
]

#: Known example-robot-data arms: URDF path below ``robots/`` and default end-effector frame.
ERD_ROBOTS: dict[str, tuple[str, str]] = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
}


@lru_cache(maxsize=1)
def bundled_dir() -> Path:
    """Folder of the bundled models: package data ``smm_dynamics/model/bundled``.

    Found through :mod:`importlib.resources`, so it works for source checkouts,
    editable, wheel and ``pip install --target`` installs alike;
    ``SMM_DYNAMICS_URDF_DIR`` overrides it.

    Raises:
        UnknownModel: The folder is missing (a broken install), naming where it was looked for.
    """
    env = os.environ.get("SMM_DYNAMICS_URDF_DIR")
    if env:
        folder = Path(env)
    else:
        res = resources.files("smm_dynamics.model").joinpath("bundled")
        if not isinstance(res, Path):  # e.g. a zip import: extract once, for the life of the process
            res = _KEEP.enter_context(resources.as_file(res))
        folder = Path(res)
    if not folder.is_dir() or not any(folder.glob("*.smm.toml")):
        raise UnknownModel("(bundled models)", [f"(no bundled model files in {folder}: reinstall smm_dynamics)"])
    return folder


_KEEP = contextlib.ExitStack()


@lru_cache(maxsize=1)
def erd_robots_dir() -> Path | None:
    """The ``robots/`` folder of example-robot-data, or None if it is not installed."""
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    candidates: list[Path] = [Path(env)] if env else []
    try:
        dist = metadata.distribution("example-robot-data")
        for f in dist.files or ():
            parts = Path(str(f)).parts
            if "example-robot-data" in parts and "robots" in parts and str(f).endswith(".urdf"):
                i = parts.index("robots")
                candidates.append(Path(str(dist.locate_file(Path(*parts[: i + 1])))))
                break
    except metadata.PackageNotFoundError:
        pass
    candidates += [
        Path(sys.prefix) / "cmeel.prefix" / "share" / "example-robot-data" / "robots",
        Path(sys.prefix) / "share" / "example-robot-data" / "robots",
    ]
    for c in candidates:
        if c.is_dir():
            return c.resolve()
    return None


def erd_robot(name: str) -> tuple[Path, str | None]:
    """URDF path and default end-effector frame of an example-robot-data robot.

    Args:
        name: A key of :data:`ERD_ROBOTS`, or the stem of any URDF under ``robots/*/urdf/``.

    Raises:
        UnknownModel: No such robot, or example-robot-data is not installed.
    """
    root = erd_robots_dir()
    if root is None:
        raise UnknownModel(name, ["(example-robot-data is not installed: pip install example-robot-data)"])
    if name in ERD_ROBOTS:
        rel, ee = ERD_ROBOTS[name]
        return root / rel, ee
    if not re.fullmatch(r"[A-Za-z0-9_.+-]+", name):  # a robot name, never a glob pattern or a path
        raise UnknownModel(name, sorted({*ERD_ROBOTS, *(p.stem for p in root.glob("*/urdf/*.urdf"))}))
    hits = sorted(root.glob(f"*/urdf/{name}.urdf"))
    if hits:
        return hits[0], None
    available = sorted({*ERD_ROBOTS, *(p.stem for p in root.glob("*/urdf/*.urdf"))})
    raise UnknownModel(name, available)


_PACKAGE = re.compile(r"^package://([^/]+)/(.*)$")


def resolve_package_uri(uri: str, *, near: Path | None = None) -> str:
    """Turn a ``package://PKG/rest`` mesh URI into an absolute file path.

    Search order: ``ROS_PACKAGE_PATH`` entries, example-robot-data's share
    folder (``PKG`` = ``example-robot-data``), and the ancestors of ``near``
    (the URDF's folder) containing a ``PKG`` folder. Non-``package://`` URIs are
    returned unchanged, relative paths made absolute against ``near``.

    Returns:
        The resolved path, or ``uri`` unchanged (with a warning) if not found.
    """
    m = _PACKAGE.match(uri)
    if m is None:
        if uri.startswith("file://"):
            return uri[len("file://") :]
        if near is not None and not os.path.isabs(uri):
            return str((near / uri).resolve())
        return uri
    pkg, rest = m.groups()
    roots: list[Path] = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    erd = erd_robots_dir()
    if erd is not None:
        roots.append(erd.parent.parent)  # .../share
    if near is not None:
        roots.extend(near.resolve().parents)
    for r in roots:
        cand = r / pkg / rest
        if cand.exists():
            return str(cand)
        if r.name == pkg and (r / rest).exists():
            return str(r / rest)
    warnings.warn(f"mesh {uri!r} not found; left unresolved", stacklevel=2)
    return uri
