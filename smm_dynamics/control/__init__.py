"""Controllers of Titus 1998, Chapters 5-6.

* :class:`RMRC`: the basic SMM controller (Eq. 187 outer loop, Eq. 195/200 inner loop) in its
  free-floating (GJM), simple BAC and RBTC variants, configured by a frozen :class:`RMRCSettings`;
* :class:`CMGController`: the SMM with a CMG cluster as base actuator (Eq. 270) with the basic,
  CSA (Eq. 279) and SSA (Eqs. 280-285) rate laws, configured by a frozen :class:`CMGSettings`;
* :mod:`smm_dynamics.control.bidirectional`: the App. D.2 bidirectional planner;
* references :class:`Step`, :class:`Ramp`, :class:`Arc`; :class:`ConstantRates` (inner loop alone).

Controllers expose ``command(t, q, v, x) -> Command``; :func:`smm_dynamics.sim.closed_loop`
turns one into dynamics for :func:`smm_dynamics.sim.simulate_dynamics`. Readings of Titus 1998: ``docs/control.md``.
"""

from smm_dynamics.control.cmg_smm import (
    LAWS,
    CMGController,
    CMGSettings,
    cluster_singularity,
    scale_factors,
    shaped,
    total_angular_momentum,
)
from smm_dynamics.control.references import Arc, Ramp, Step
from smm_dynamics.control.rmrc import MODES, RMRC, Command, ConstantRates, RMRCSettings, rate_layout, reduced_terms

__all__ = [
    "LAWS",
    "MODES",
    "RMRC",
    "Arc",
    "CMGController",
    "CMGSettings",
    "Command",
    "ConstantRates",
    "RMRCSettings",
    "Ramp",
    "Step",
    "cluster_singularity",
    "rate_layout",
    "reduced_terms",
    "scale_factors",
    "shaped",
    "total_angular_momentum",
]
