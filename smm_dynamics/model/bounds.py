"""Physical plausibility bounds and resource limits of model descriptions.

Every number read from a URDF or a sidecar is finite (see :mod:`.xml_safe`) and,
in addition, within the bounds below, which are far outside any real spacecraft
or robot yet keep every downstream computation finite: a mass matrix entry is at
most about ``n_bodies * MAX_MASS * (n_bodies * MAX_LENGTH)^2``, about 1e24 for
2,000 bodies, and products of such entries with velocities stay far below the
double range (1.8e308).

Resource limits are checked before the work they bound: the file size before
reading, the element count before parsing, the memory of ``pin.Data`` (estimated
from ``nv``) before the model is built.
"""

from __future__ import annotations

import math
import os

from smm_dynamics.exceptions import ImplausibleValue, InvalidParameter, ModelTooLarge

__all__ = [
    "MAX_ANGLE",
    "MAX_CLUSTER_N",
    "MAX_DATA_BYTES",
    "MAX_EFFORT",
    "MAX_INERTIA",
    "MAX_LENGTH",
    "MAX_LIMIT",
    "MAX_MASS",
    "MAX_SIDECAR_BYTES",
    "MAX_XML_TAGS",
    "MIN_MASS",
    "check_data_size",
    "check_magnitude",
    "data_bytes_estimate",
]

#: Largest mass of one link or base [kg] (a 1,000,000-tonne structure).
MAX_MASS = 1e9
#: Smallest non-zero mass [kg] (example-robot-data's smallest is 1e-9 kg); 0 means massless.
MIN_MASS = 1e-12
#: Largest coordinate of an origin, centre of mass, box edge or mount position [m].
MAX_LENGTH = 1e4
#: Largest moment or product of inertia [kg m^2] (``MAX_MASS * MAX_LENGTH**2``, times 10).
MAX_INERTIA = 1e17
#: Largest roll, pitch or yaw angle [rad].
MAX_ANGLE = 1e6
#: Largest joint position limit [rad or m] (example-robot-data writes 1e16 for "unlimited").
MAX_LIMIT = 1e16
#: Largest effort [N m or N] and velocity [rad/s or m/s] limit.
MAX_EFFORT = 1e16
#: Largest number of gimbals in a sidecar ``[cmg]`` cluster.
MAX_CLUSTER_N = 64
#: Largest sidecar file [bytes].
MAX_SIDECAR_BYTES = 1024 * 1024
#: Most ``<`` characters (tags, comments) in a URDF: 2,000 joints need about 100,000.
MAX_XML_TAGS = 500_000
#: Default memory budget of one ``pin.Data`` [bytes]; ``SMM_DYNAMICS_MAX_DATA_BYTES`` overrides it.
MAX_DATA_BYTES = 1024**3


def check_magnitude(value: float, bound: float, where: str, unit: str, *, min_nonzero: float = 0.0) -> float:
    """Return ``value`` if ``|value| <= bound`` (and, if non-zero, ``>= min_nonzero``).

    Raises:
        ImplausibleValue: Outside the bounds.
    """
    a = abs(value)
    if a > bound:
        raise ImplausibleValue(where, value, bound, unit)
    if 0.0 < a < min_nonzero:
        raise ImplausibleValue(where, value, min_nonzero, unit, below=True)
    return value


def data_bytes_estimate(nv: int) -> float:
    """Estimated memory of ``pin.Data`` for a model with ``nv`` velocity coordinates [bytes].

    Pinocchio 3/4 ``Data`` holds several ``nv x nv x nv`` derivative tensors: measured on
    chains (nv = 56, 106, 206: 15, 82, 561 MB) it grows as ``8 * (8.5 nv^3 + 150 nv^2)``
    bytes, within 20 %.
    """
    return 8.0 * (8.5 * nv**3 + 150.0 * nv**2)


def _data_budget() -> float:
    """The ``pin.Data`` memory budget [bytes]: ``SMM_DYNAMICS_MAX_DATA_BYTES`` or :data:`MAX_DATA_BYTES`."""
    env = os.environ.get("SMM_DYNAMICS_MAX_DATA_BYTES")
    if env is None:
        return float(MAX_DATA_BYTES)
    try:
        value = float(env)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise InvalidParameter("SMM_DYNAMICS_MAX_DATA_BYTES", env, "must be a positive number of bytes")
    return value


def check_data_size(nv: int, source: str) -> None:
    """Refuse a model whose ``pin.Data`` would exceed the memory budget, before building it.

    Raises:
        ModelTooLarge: The estimate exceeds the budget (``SMM_DYNAMICS_MAX_DATA_BYTES`` or :data:`MAX_DATA_BYTES`).
    """
    estimate, budget = data_bytes_estimate(nv), _data_budget()
    if estimate > budget:
        raise ModelTooLarge(
            source,
            f"the estimated memory of pin.Data for nv = {nv} (bytes; set SMM_DYNAMICS_MAX_DATA_BYTES to allow more)",
            estimate,
            budget,
        )
