"""Control-moment-gyro clusters: geometry, singularity measures and steering laws.

``tau_ref`` everywhere is the gyroscopic moment acting on the array, ``J(gamma) gamma_dot`` in base
axes [N m] (``tau`` of Valk et al. 2018, Eqs. 13-15); the torque on the spacecraft is its opposite
(:meth:`Cluster.wrench_on_base`).

Modules: ``geometry`` (axes of the standard arrays), ``cluster`` (:class:`Cluster`), ``spec`` (the
``[cmg]`` sidecar table, VSCMG included), ``vscmg`` (:class:`VSCMGCluster`), ``envelope``,
``measures`` (Valk et al. 2018 and Berry et al. 2016 measures), ``steering`` (one law per module), ``attitude``,
``plant``, ``servo`` and ``satellite`` (the rigid-satellite simulator). See ``docs/cmg.md``.
"""

from smm_dynamics.cmg import steering
from smm_dynamics.cmg.cluster import CLUSTER_TYPES, Cluster
from smm_dynamics.cmg.envelope import (
    SingularSurface,
    classify_singularity,
    momentum_envelope,
    singular_configuration,
    singular_surfaces,
)
from smm_dynamics.cmg.measures import (
    ReferenceAlignedSingularity,
    delta_sat,
    delta_sda,
    delta_sr,
    delta_uns,
    escape_potential,
    gimbal_potential,
    manipulability,
    nearest_reference_aligned_singularity,
    orthogonality_index,
    total_gimbal_potential,
    tracking_index,
)
from smm_dynamics.cmg.vscmg import DeviceMotion, VSCMGCluster, VSCMGRotors

__all__ = [
    "CLUSTER_TYPES",
    "Cluster",
    "DeviceMotion",
    "ReferenceAlignedSingularity",
    "SingularSurface",
    "VSCMGCluster",
    "VSCMGRotors",
    "classify_singularity",
    "delta_sat",
    "delta_sda",
    "delta_sr",
    "delta_uns",
    "escape_potential",
    "gimbal_potential",
    "manipulability",
    "momentum_envelope",
    "nearest_reference_aligned_singularity",
    "orthogonality_index",
    "singular_configuration",
    "singular_surfaces",
    "steering",
    "total_gimbal_potential",
    "tracking_index",
]
