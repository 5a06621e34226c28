"""Singularity measures of SGCMG clusters (Valk et al. 2018, Sec. III; Berry et al. 2016, Sec. III.B).

Every function takes ``(cluster, gamma, tau_ref=None, ...)``: gimbal angles ``gamma`` [rad] of shape
``(n,)`` or a batch ``(N, n)``, and, where the measure depends on the task, the moment reference on
the array ``tau_ref`` [N m] in base axes, shape ``(3,)`` or ``(N, 3)`` (the steering sign convention:
``tau_ref`` is ``J gamma_dot``, see :mod:`smm_dynamics.cmg.cluster`). Batches return arrays with a
leading ``N`` axis.

Two Jacobians appear, as in the papers:

* Valk et al. 2018 work with ``F``, the matrix of unit torque axes (``J = mu F``). Here
  ``F = B^T J / mu`` with ``mu`` the mean rotor momentum and ``B`` the output basis (identity, or the
  plane of a parallel array), so the dimensionless thresholds ``sigma_acp``, ``sigma_min`` apply;
* Berry et al. 2016 work with the gyroscopic Jacobian ``A`` [N m s/rad]. At zero body rate its columns are
  ``a_i = J_Ws Omega_i g_t,i`` (Berry et al. 2016, Eq. 2), i.e. ``A = B^T J``; this is what is used.

Valk et al. 2018 measures live in :mod:`.valk2018`, Berry et al. 2016 measures in :mod:`.berry2016`; this package
re-exports both.
"""

from smm_dynamics.cmg.measures.berry2016 import delta_sat, delta_sda, delta_sr, delta_uns, orthogonality_index
from smm_dynamics.cmg.measures.valk2018 import (
    ReferenceAlignedSingularity,
    escape_potential,
    gimbal_potential,
    manipulability,
    nearest_reference_aligned_singularity,
    total_gimbal_potential,
    tracking_index,
    tracking_weights,
)

__all__ = [
    "ReferenceAlignedSingularity",
    "delta_sat",
    "delta_sda",
    "delta_sr",
    "delta_uns",
    "escape_potential",
    "gimbal_potential",
    "manipulability",
    "nearest_reference_aligned_singularity",
    "orthogonality_index",
    "total_gimbal_potential",
    "tracking_index",
    "tracking_weights",
]
