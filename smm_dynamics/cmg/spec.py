"""The ``[cmg]`` table of a ``NAME.smm.toml`` sidecar: cluster declaration and its inverse.

``smm.load`` reads the table next to a URDF and builds ``robot.cmg`` with :func:`cluster_from_spec`
(through :meth:`Cluster.from_spec`); :func:`cluster_to_spec` (:meth:`Cluster.to_spec`) writes it
back. Keys (all vectors in base axes, SI units):

=================  ==========================================================================
``type``           ``"pyramid"``, ``"orthogonal_triad"``, ``"parallel"`` or ``"custom"`` (required)
``n``              pyramid (default 4, >= 3) and parallel (default 2) gimbal count
``skew``           pyramid skew angle [rad], default ``acos(0.6)``
``axis``           parallel: common gimbal axis, 3-vector, default ``[0, 0, 1]``
``gimbal_axes``    custom: list of n unit 3-vectors
``spin_axes0``     custom: list of n unit 3-vectors (spin axes at zero gimbal angle)
``h``              constant-speed rotor momentum [N m s], scalar or list of n, default 1.0
``position``       optional cluster location in the base frame [m], informational
=================  ==========================================================================

A **variable-speed** cluster (:class:`~smm_dynamics.cmg.vscmg.VSCMGCluster`, Antonello et al.) is declared
with the same geometry keys plus

=================  ==========================================================================
``wheel_speed``    nominal wheel speeds ``Omega_0`` [rad/s], > 0, scalar or list of n (required)
``wheel_inertia``  ``[I_ws, I_wt, I_wg]`` wheel inertias about spin, torque, gimbal axes
                   [kg m^2], each a scalar or list of n; ``I_ws > 0`` (required)
``gimbal_inertia`` ``[I_gs, I_gt, I_gg]`` gimbal-frame inertias [kg m^2], >= 0, default zeros
=================  ==========================================================================

and without ``h``, which is then ``I_ws * Omega_0`` (giving both would be contradictory, so it is
rejected rather than reconciled).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.geometry import (
    CLUSTER_TYPES,
    GEOMETRY_KEYS,
    as_float_array,
    orthogonal_triad_geometry,
    parallel_geometry,
    pyramid_geometry,
)
from smm_dynamics.cmg.vscmg import VSCMGCluster, VSCMGRotors
from smm_dynamics.exceptions import InvalidCluster

__all__ = ["GEOMETRY_KEYS", "VSCMG_KEYS", "cluster_from_spec", "cluster_to_spec"]

#: Keys that make the declaration a variable-speed (VSCMG) cluster.
VSCMG_KEYS = frozenset({"wheel_speed", "wheel_inertia", "gimbal_inertia"})

_COMMON_KEYS = frozenset({"type", "position"})


def _geometry(kind: str, spec: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """``(G, H0, params)`` of the declared geometry."""
    if kind == "pyramid":
        return pyramid_geometry(spec.get("n", 4), spec.get("skew", math.acos(0.6)))
    if kind == "orthogonal_triad":
        return orthogonal_triad_geometry()
    if kind == "parallel":
        return parallel_geometry(spec.get("n", 2), spec.get("axis", (0.0, 0.0, 1.0)))
    axes = []
    for key in ("gimbal_axes", "spin_axes0"):
        if key not in spec:
            raise InvalidCluster(f"key {key!r} is missing for type 'custom'")
        A = as_float_array(spec[key], key)
        if A.ndim != 2 or A.shape[1] != 3:
            raise InvalidCluster(f"key {key!r}: expected a list of n 3-vectors, got shape {A.shape}")
        axes.append(A.T)
    return axes[0], axes[1], {}


def cluster_from_spec(spec: Mapping[str, Any]) -> Cluster:
    """Build a cluster from a ``[cmg]`` sidecar table (keys in the module docstring).

    Args:
        spec: The table, as parsed from TOML.

    Returns:
        A :class:`Cluster`, or a :class:`~smm_dynamics.cmg.vscmg.VSCMGCluster` when the table has
        ``wheel_speed``/``wheel_inertia``.

    Raises:
        InvalidCluster: not a mapping, missing or unknown ``type``, a key not allowed for the type,
            a missing required key, or an invalid value; the message names the key.
    """
    if not isinstance(spec, Mapping):
        raise InvalidCluster(f"the [cmg] table must be a mapping, got {type(spec).__name__}")
    if "type" not in spec:
        raise InvalidCluster(f"key 'type' is missing; expected one of {', '.join(CLUSTER_TYPES)}")
    kind = spec["type"]
    if not isinstance(kind, str) or kind not in GEOMETRY_KEYS:
        raise InvalidCluster(f"key 'type': {kind!r} is not one of {', '.join(CLUSTER_TYPES)}")
    variable_speed = bool(VSCMG_KEYS & set(spec))
    if variable_speed and "h" in spec:
        raise InvalidCluster(
            "key 'h' is not allowed with wheel_speed/wheel_inertia: the rotor momentum of a "
            "variable-speed cluster is wheel_inertia[0] * wheel_speed"
        )
    allowed = GEOMETRY_KEYS[kind] | _COMMON_KEYS | (VSCMG_KEYS if variable_speed else {"h"})
    extra = sorted(set(spec) - allowed)
    if extra:
        raise InvalidCluster(f"key {extra[0]!r} is not allowed for type {kind!r}")
    G, H0, params = _geometry(kind, spec)
    position = spec.get("position")
    if not variable_speed:
        return Cluster(G, H0, spec.get("h", 1.0), position=position, kind=kind, _params=params)
    for key in ("wheel_speed", "wheel_inertia"):
        if key not in spec:
            raise InvalidCluster(f"key {key!r} is missing: a variable-speed cluster needs both wheel keys")
    rotors = VSCMGRotors(spec["wheel_speed"], spec["wheel_inertia"], spec.get("gimbal_inertia", (0.0, 0.0, 0.0)))
    return VSCMGCluster(
        G,
        H0,
        rotors,
        position=position,
        kind=kind,
        _params=params,
    )


def _compact(v: np.ndarray) -> float | list[float]:
    """A per-gimbal array as a scalar when all entries are equal, else a list."""
    return float(v[0]) if np.all(v == v[0]) else [float(x) for x in v]


def cluster_to_spec(cluster: Cluster) -> dict[str, Any]:
    """The ``[cmg]`` table of ``cluster`` (inverse of :func:`cluster_from_spec`).

    Values are plain Python floats, ints, strings and lists, ready for a TOML writer. Per-gimbal
    values that are all equal are written as one scalar.
    """
    kind = cluster.kind
    params = cluster.geometry_parameters
    spec: dict[str, Any] = {"type": kind}
    if kind == "pyramid":
        spec.update(n=int(params["n"]), skew=float(params["skew"]))
    elif kind == "parallel":
        spec.update(n=int(params["n"]), axis=[float(x) for x in params["axis"]])
    elif kind == "custom":
        spec.update(gimbal_axes=cluster.gimbal_axes.T.tolist(), spin_axes0=cluster.spin_axes0.T.tolist())
    if isinstance(cluster, VSCMGCluster):
        spec["wheel_speed"] = _compact(cluster.wheel_speed)
        spec["wheel_inertia"] = [_compact(v) for v in cluster.wheel_inertia]
        spec["gimbal_inertia"] = [_compact(v) for v in cluster.gimbal_inertia]
    else:
        spec["h"] = _compact(cluster.h)
    if cluster.position is not None:
        spec["position"] = cluster.position.tolist()
    return spec
