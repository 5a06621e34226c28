"""Sidecar metadata ``NAME.smm.toml`` next to a URDF (or alone, for mounted arms).

Schema (every table and key optional unless stated)::

    [model]
    root = "planar"            # or "free-flyer" (default)
    base_link = "base"         # must be the URDF's root link, if given
    ee_frame = "ee"            # end-effector frame (a link or joint name)
    keep_off_chain_joints = false
    description = "..."
    reference = "Titus 1998, Table 1"

    [mount]                    # a bundled model made by smm.mount_arm (no URDF)
    arm = "ur5"                # example-robot-data robot name or URDF path
    base_mass = 500.0          # [kg]
    base_size = 1.0            # [m], edge of a cube or [a, b, c]
    base_inertia = [[...]]     # [kg m^2], optional: default a uniform box
    mount_position = [0, 0, 0.5]
    mount_rpy = [0, 0, 0]
    ee_frame = "tool0"

    [[mount.arms]]             # several arms (smm.mount_arms), instead of arm/mount_position/...
    arm = "ur5"
    prefix = "left_"           # prepended to the arm's link and joint names
    mount_position = [0, 0.3, 0.5]
    mount_rpy = [0, 0, 0]
    ee_frame = "tool0"         # in the arm's own names

    [cmg]                      # CMG cluster on the base; see smm_dynamics.cmg.Cluster.from_spec
    type = "orthogonal_triad"
    h = 15.71
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from smm_dynamics.exceptions import InvalidModel

__all__ = ["SIDECAR_SUFFIX", "read_sidecar", "sidecar_path"]

SIDECAR_SUFFIX = ".smm.toml"
_KEYS = {
    "model": {"root", "base_link", "ee_frame", "keep_off_chain_joints", "description", "reference", "name"},
    "mount": {"arm", "arms", "base_mass", "base_size", "base_inertia", "mount_position", "mount_rpy", "ee_frame"},
    "cmg": None,  # validated by the cluster itself
}


_TYPES = [
    ("model", "root", (str,)),
    ("model", "base_link", (str,)),
    ("model", "ee_frame", (str,)),
    ("model", "keep_off_chain_joints", (bool,)),
    ("model", "description", (str,)),
    ("model", "reference", (str,)),
    ("model", "name", (str,)),
    ("mount", "arm", (str,)),
    ("mount", "base_mass", (int, float)),
    ("mount", "base_size", (int, float, list)),
    ("mount", "base_inertia", (list,)),
    ("mount", "mount_position", (list,)),
    ("mount", "mount_rpy", (list,)),
    ("mount", "ee_frame", (str,)),
    ("mount", "arms", (list,)),
]
#: Keys of one ``[[mount.arms]]`` table and their types.
_ARM_TYPES = {
    "arm": (str,),
    "prefix": (str,),
    "mount_position": (list,),
    "mount_rpy": (list,),
    "ee_frame": (str,),
}


def sidecar_path(urdf_path: Path) -> Path:
    """Path of the sidecar of ``urdf_path`` (``robot.urdf`` -> ``robot.smm.toml``)."""
    return urdf_path.with_name(urdf_path.stem + SIDECAR_SUFFIX)


def read_sidecar(path: Path) -> dict[str, Any]:
    """Read and check a sidecar file.

    Args:
        path: The ``.smm.toml`` file.

    Returns:
        Its tables as nested dicts (``model``, ``mount``, ``cmg``).

    Raises:
        InvalidModel: TOML syntax error, unknown table or key, or a wrong root type.
    """
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InvalidModel(f"sidecar {path}: TOML error: {exc}") from None
    for table, value in data.items():
        if table not in _KEYS:
            raise InvalidModel(f"sidecar {path}: unknown table [{table}]; expected one of {sorted(_KEYS)}")
        if not isinstance(value, dict):
            raise InvalidModel(f"sidecar {path}: [{table}] must be a table")
        allowed = _KEYS[table]
        if allowed is not None:
            unknown = sorted(set(value) - allowed)
            if unknown:
                raise InvalidModel(f"sidecar {path}: unknown key(s) {unknown} in [{table}]; allowed: {sorted(allowed)}")
    for table, key, kinds in _TYPES:
        value = data.get(table, {}).get(key)
        if value is not None and not isinstance(value, kinds):
            want = " or ".join(k.__name__ for k in kinds)
            raise InvalidModel(f"sidecar {path}: [{table}] {key} = {value!r} must be {want}")
    _check_arms(path, data.get("mount", {}).get("arms"))
    root = data.get("model", {}).get("root")
    if root is not None and root not in ("free-flyer", "planar"):
        raise InvalidModel(f"sidecar {path}: [model] root = {root!r}; expected 'free-flyer' or 'planar'")
    return data


def _check_arms(path: Path, arms: list[Any] | None) -> None:
    """Check the ``[[mount.arms]]`` tables: known keys of the right types, ``arm`` present."""
    if arms is None:
        return
    if not arms:
        raise InvalidModel(f"sidecar {path}: [mount] arms is empty")
    for i, arm in enumerate(arms):
        if not isinstance(arm, dict):
            raise InvalidModel(f"sidecar {path}: [mount] arms[{i}] must be a table")
        unknown = sorted(set(arm) - set(_ARM_TYPES))
        if unknown:
            raise InvalidModel(
                f"sidecar {path}: unknown key(s) {unknown} in [[mount.arms]] {i}; allowed: {sorted(_ARM_TYPES)}"
            )
        if "arm" not in arm:
            raise InvalidModel(f"sidecar {path}: [[mount.arms]] {i} has no arm")
        for key, kinds in _ARM_TYPES.items():
            if key in arm and not isinstance(arm[key], kinds):
                want = " or ".join(k.__name__ for k in kinds)
                raise InvalidModel(f"sidecar {path}: [[mount.arms]] {i} {key} = {arm[key]!r} must be {want}")
