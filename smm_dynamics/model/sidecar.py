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

import math
import os
import stat
import sys
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from smm_dynamics.exceptions import InvalidModel
from smm_dynamics.model.bounds import (
    MAX_ANGLE,
    MAX_CLUSTER_N,
    MAX_INERTIA,
    MAX_LENGTH,
    MAX_MASS,
    MAX_SIDECAR_BYTES,
)

__all__ = ["SIDECAR_SUFFIX", "read_sidecar", "sidecar_path"]

SIDECAR_SUFFIX = ".smm.toml"
#: Largest magnitude of a ``[cmg]`` number (momenta, inertias, speeds, angles).
MAX_CMG_VALUE = 1e12

# key -> (kind, bound): kinds "str", "name" (a non-empty str: "" would read as "the default"),
# "bool", "number", "vec3", "number|vec3", "inertia", "arms"
_SCHEMA: dict[str, dict[str, tuple[str, float]]] = {
    "model": {
        "root": ("name", 0),
        "base_link": ("name", 0),
        "ee_frame": ("name", 0),
        "keep_off_chain_joints": ("bool", 0),
        "description": ("str", 0),
        "reference": ("str", 0),
        "name": ("name", 0),
    },
    "mount": {
        "arm": ("name", 0),
        "arms": ("arms", 0),
        "base_mass": ("number", MAX_MASS),
        "base_size": ("number|vec3", MAX_LENGTH),
        "base_inertia": ("inertia", MAX_INERTIA),
        "mount_position": ("vec3", MAX_LENGTH),
        "mount_rpy": ("vec3", MAX_ANGLE),
        "ee_frame": ("name", 0),
    },
}
#: Keys of one ``[[mount.arms]]`` table.
_ARM_SCHEMA: dict[str, tuple[str, float]] = {
    "arm": ("name", 0),
    "prefix": ("str", 0),
    "mount_position": ("vec3", MAX_LENGTH),
    "mount_rpy": ("vec3", MAX_ANGLE),
    "ee_frame": ("name", 0),
}


def sidecar_path(urdf_path: Path) -> Path:
    """Path of the sidecar of ``urdf_path`` (``robot.urdf`` -> ``robot.smm.toml``)."""
    return urdf_path.with_name(urdf_path.stem + SIDECAR_SUFFIX)


def read_sidecar(path: Path) -> dict[str, Any]:
    """Read and check a sidecar file.

    Types are strict: a string or a boolean is never taken as a number; numbers are
    finite and within the bounds of :mod:`smm_dynamics.model.bounds`; unknown tables
    and keys are errors.

    Args:
        path: The ``.smm.toml`` file.

    Returns:
        Its tables as nested dicts (``model``, ``mount``, ``cmg``).

    Raises:
        InvalidModel: Too large, unreadable, not UTF-8, a TOML syntax error or nesting
            too deep, an unknown table or key, a wrong type or an implausible value.
    """
    data = _parse(path)
    for table, value in data.items():
        if table not in (*_SCHEMA, "cmg"):
            raise InvalidModel(f"sidecar {path}: unknown table [{table}]; expected one of cmg, model, mount")
        if not isinstance(value, dict):
            raise InvalidModel(f"sidecar {path}: [{table}] must be a table")
        if table == "cmg":
            _check_cmg(path, value)
        else:
            _check_table(path, f"[{table}]", value, _SCHEMA[table])
    root = data.get("model", {}).get("root")
    if root is not None and root not in ("free-flyer", "planar"):
        raise InvalidModel(f"sidecar {path}: [model] root = {root!r}; expected 'free-flyer' or 'planar'")
    mass = data.get("mount", {}).get("base_mass")
    if mass is not None and mass <= 0:
        raise InvalidModel(f"sidecar {path}: [mount] base_mass = {mass!r} must be > 0 kg")
    return data


def _parse(path: Path) -> dict[str, Any]:
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # a FIFO never blocks
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise InvalidModel(f"sidecar {path}: not a regular file")
            raw = fh.read(MAX_SIDECAR_BYTES + 1)
    except OSError as exc:
        raise InvalidModel(f"sidecar {path}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_SIDECAR_BYTES:
        raise InvalidModel(f"sidecar {path}: larger than the {MAX_SIDECAR_BYTES} bytes accepted")
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise InvalidModel(f"sidecar {path}: not UTF-8 (byte {exc.start}: {exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InvalidModel(f"sidecar {path}: TOML error: {exc}") from None
    except RecursionError:
        raise InvalidModel(f"sidecar {path}: arrays or tables nested too deeply") from None


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _number(path: Path, where: str, x: Any, bound: float) -> None:
    if not _is_number(x):
        raise InvalidModel(f"sidecar {path}: {where} = {x!r} must be a number (not a {type(x).__name__})")
    if isinstance(x, int) and abs(x) > 2**63:
        raise InvalidModel(f"sidecar {path}: {where} = {x} is too large an integer")
    if not math.isfinite(x) or abs(x) > bound:
        raise InvalidModel(f"sidecar {path}: {where} = {x!r} must be finite and within +-{bound:g}")


def _vector(path: Path, where: str, x: Any, n: int, bound: float) -> None:
    if not isinstance(x, list) or len(x) != n:
        raise InvalidModel(f"sidecar {path}: {where} must be a list of {n} numbers, got {x!r}")
    for i, xi in enumerate(x):
        _number(path, f"{where}[{i}]", xi, bound)


def _check_value(path: Path, where: str, x: Any, kind: str, bound: float) -> None:
    if kind in ("str", "name", "bool"):
        want = bool if kind == "bool" else str
        if not isinstance(x, want):
            raise InvalidModel(f"sidecar {path}: {where} = {x!r} must be {want.__name__}")
        if kind == "name" and not x.strip():
            raise InvalidModel(
                f"sidecar {path}: {where} = {x!r} must be a non-empty name (omit the key for the default)"
            )
    elif kind == "number" or (kind == "number|vec3" and not isinstance(x, list)):
        _number(path, where, x, bound)
    elif kind in ("vec3", "number|vec3"):
        _vector(path, where, x, 3, bound)
    elif kind == "inertia":
        rows = x if isinstance(x, list) and len(x) == 3 and all(isinstance(r, list) for r in x) else None
        if rows is None:
            _vector(path, where, x, 3, bound)
        else:
            for i, r in enumerate(rows):
                _vector(path, f"{where}[{i}]", r, 3, bound)
    elif kind == "arms":
        if not isinstance(x, list) or not x:
            raise InvalidModel(f"sidecar {path}: {where} must be a non-empty array of tables [[mount.arms]]")
        for i, arm in enumerate(x):
            if not isinstance(arm, dict):
                raise InvalidModel(f"sidecar {path}: {where}[{i}] must be a table")
            if "arm" not in arm:
                raise InvalidModel(f"sidecar {path}: [[mount.arms]] {i} has no arm")
            _check_table(path, f"[[mount.arms]] {i}", arm, _ARM_SCHEMA)


def _check_table(path: Path, where: str, table: dict[str, Any], schema: dict[str, tuple[str, float]]) -> None:
    unknown = sorted(set(table) - set(schema))
    if unknown:
        raise InvalidModel(f"sidecar {path}: unknown key(s) {unknown} in {where}; allowed: {sorted(schema)}")
    for key, value in table.items():
        _check_value(path, f"{where} {key}", value, *schema[key])


def _check_cmg(path: Path, table: dict[str, Any]) -> None:
    """Types and sizes of the ``[cmg]`` table (its keys and meaning are checked by the cluster)."""
    for key, value in table.items():
        where = f"[cmg] {key}"
        if key == "type":
            _check_value(path, where, value, "str", 0)
        elif key == "n":
            if not isinstance(value, int) or isinstance(value, bool) or not 1 <= value <= MAX_CLUSTER_N:
                raise InvalidModel(f"sidecar {path}: {where} = {value!r} must be an integer in [1, {MAX_CLUSTER_N}]")
        elif isinstance(value, list):
            if len(value) > MAX_CLUSTER_N:
                raise InvalidModel(f"sidecar {path}: {where} has {len(value)} entries, more than {MAX_CLUSTER_N}")
            for i, item in enumerate(value):
                if isinstance(item, list):
                    if len(item) > MAX_CLUSTER_N:
                        raise InvalidModel(f"sidecar {path}: {where}[{i}] has more than {MAX_CLUSTER_N} entries")
                    for j, x in enumerate(item):
                        _number(path, f"{where}[{i}][{j}]", x, MAX_CMG_VALUE)
                else:
                    _number(path, f"{where}[{i}]", item, MAX_CMG_VALUE)
        else:
            _number(path, where, value, MAX_CMG_VALUE)
