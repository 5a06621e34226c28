"""Control-moment-gyro clusters: geometry, singularity measures and steering laws.

``tau_ref`` everywhere is the gyroscopic moment acting on the array, ``J(gamma) gamma_dot`` in base
axes [N m] (``tau`` of Valk et al. 2018, Eqs. 13-15); the torque on the spacecraft is its opposite.
"""

from smm_dynamics.cmg.cluster import CLUSTER_TYPES, Cluster

__all__ = [
    "CLUSTER_TYPES",
    "Cluster",
]
