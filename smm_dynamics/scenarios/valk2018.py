"""Valk, Berry and Vallery (2018), Sec. VI: pyramid satellite scenarios of Figs. 4-7.

Every scenario is the rigid satellite of :mod:`smm_dynamics.cmg.satellite` (full equations of
motion, Eqs. 6-10; servo Eqs. 56-58; RK4 at 1 ms; steering at 100 Hz) with the four-CMG pyramid of
Eqs. 54-55 and the parameters of Tables 2-3, with two corrections the published figures need:

- body inertia ``J_B = diag(214, 201, 500)`` kg m^2 (Table 2 prints 50 for z),
- massless gimbal frames, ``J_T = J_W = diag(0.01, 0.01, 0.02)`` kg m^2.

o-DSR (Eqs. 60-63) uses ``W = (1e-3, 0.1, 0.1, 0.1)`` for Fig. 5 and ``W_i = 1`` elsewhere.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from smm_dynamics._checks import finite_array
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.satellite import InitialState, SatelliteParameters, SimulationOptions, StationKeeping, simulate
from smm_dynamics.cmg.steering.base import SteeringLaw
from smm_dynamics.cmg.steering.dsea import DSEA, DSEAParameters
from smm_dynamics.cmg.steering.gsr import GeneralizedSingularityRobust
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.result import Result

__all__ = ["BASE", "build_law", "metrics", "run_valk", "scenarios"]

#: Parameters shared by all Valk 2018 scenarios (Tables 2-3 with the two corrections).
BASE: dict[str, Any] = {
    "duration": 6.0,
    "M_ref": [10.0, 0.0, 0.0],  # constant M_int,ref [N m], body axes; None -> station keeping
    "k_p": 7.0,  # Eq. (64) [1/s^2] (used when M_ref is None)
    "k_v": 3.0,  # Eq. (64) [1/s]
    "external_moment": [0.0, 0.0, 0.0],  # [N m], body axes
    "gamma0": [0.0, 0.0, 0.0, 0.0],  # [rad]
    "law": "dsea",
    "law_parameters": {},
    "skew": math.acos(0.6),  # beta [rad]
    "body_inertia": [214.0, 201.0, 500.0],  # J_B diagonal [kg m^2] (Table 2 prints 50 for z)
    "J_T": [0.01, 0.01, 0.02],  # J_Tf, J_Tg, J_Th [kg m^2] (massless gimbal frames)
    "J_Wh": 0.02,  # [kg m^2]
    "wheel_speed": 500.0,  # Omega_c [rad/s]
    "k_gimbal": 40.0,  # [1/s]
    "k_wheel": 1e-5,  # [1/s]
    "dt": 1e-3,  # RK4 step [s]
    "control_period": 0.01,  # steering at 100 Hz [s]
    "escape_tracking_threshold": 0.05,  # RA singularity: delta_track below this ...
    "escape_potential_threshold": 0.05,  # ... while delta_pot above this (escape is possible)
}

#: Table 3 DSEA parameters.
DSEA_TABLE3: dict[str, Any] = {
    "sigma_acp": 0.75,
    "sigma_min": 0.25,
    "eta": 10.0,
    "d0": 3.0,
    "tau_min": 0.001,
    "tau_max": 10.0,
    "zeta": 0.5,
}

#: Table 3 o-DSR parameters (weights W_i set per scenario).
ODSR_TABLE3: dict[str, Any] = {
    "lambda1": 0.01,
    "lambda2": 10.0,
    "phi0": math.pi / 2,
    "phases": [0.0, math.pi / 2, math.pi],
    "epsilon0": 0.01,
    "weights": [1.0, 1.0, 1.0, 1.0],
}

_FIGS: dict[str, dict[str, Any]] = {
    "fig4": {"duration": 5.0, "M_ref": [7.07, 7.07, 0.0]},
    "fig5": {"duration": 6.0, "M_ref": [10.0, 0.0, 0.0]},
    "fig6": {
        "duration": 10.0,
        "M_ref": [-10.0, 0.0, 0.0],
        "gamma0": [-math.pi / 2, math.pi, math.pi / 2, 0.0],
    },
    "fig7": {"duration": 40.0, "M_ref": None, "external_moment": [0.5, 0.0, 0.0]},
}

_DESCRIPTIONS = {
    "fig4": "pyramid from zero momentum, M_int,ref = [7.07, 7.07, 0] N m: unaligned vs aligned singularities",
    "fig5": "pyramid from zero momentum, M_int,ref = [10, 0, 0] N m: escape of the internal RA singularity",
    "fig6": "pyramid from the x saturation singularity, M_int,ref = [-10, 0, 0] N m: escape and avoidance",
    "fig7": "station keeping (Eq. 64, k_p = 7, k_v = 3) against M_ext = [0.5, 0, 0] N m",
}


def build_law(name: str, parameters: dict[str, Any]) -> SteeringLaw:
    """The steering law of a scenario: ``"dsea"`` (Table 3) or ``"odsr"`` (Table 3, Eqs. 60-63).

    Args:
        name: ``"dsea"`` or ``"odsr"``.
        parameters: Overrides of the Table 3 values (constructor keyword arguments).

    Raises:
        InvalidParameter: unknown law or parameter.
    """
    if name == "dsea":
        base = dict(DSEA_TABLE3)
        cls: Any = DSEA
    elif name == "odsr":
        base = dict(ODSR_TABLE3)
        cls = GeneralizedSingularityRobust
    else:
        raise InvalidParameter("law", name, "must be 'dsea' or 'odsr'")
    for key in parameters:
        if key not in base:
            raise InvalidParameter("law_parameters", key, f"not a parameter of {name}: {', '.join(base)}")
    base.update(parameters)
    return DSEA(DSEAParameters(**base)) if cls is DSEA else cls(**base)


def _episodes(t: np.ndarray, mask: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges ``[i0, i1)`` of the runs of True in ``mask``."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def metrics(result: Result, p: dict[str, Any]) -> dict[str, Any]:
    """Scenario metrics of a Valk 2018 run.

    - ``ra_singularities``: episodes with ``tracking_index < escape_tracking_threshold`` while
      ``total_gimbal_potential > escape_potential_threshold`` (a reference-aligned singularity that
      can be escaped, Valk et al. 2018, Sec. III); each with entry/exit time, ``escape_time_s`` and the lowest
      tracking index. An episode still open at the end has ``escaped = False``.
    - ``peak_gimbal_rate_rad_s``: ``max |gamma_dot_i|``; ``peak_commanded_rate_rad_s`` likewise.
    - ``moment_error_integral_Nms``: ``int |M_int - M_ref| dt``.
    - ``peak_attitude_error_deg``: ``max 4 atan |rho|`` (the principal angle).
    - ``unaligned_singularities``: episodes with ``manipulability < 0.1`` while
      ``tracking_index > 0.5`` (singular, but the reference can still be tracked; Fig. 4).
    - ``time_saturation_s``: first time the total gimbal potential drops below 0.01 (saturated).
    - ``post_saturation_rate_reversals``: sign reversals of the commanded gimbal rates after
      saturation (rates below 1e-3 rad/s ignored), summed over gimbals: oscillation indicator.
    - ``post_saturation_moment_rms_Nm``: RMS of ``|M_int - mean|`` after saturation + 0.5 s.
    """
    t = result.t
    tr = result["tracking_index"]
    pot = result["total_gimbal_potential"]
    mask = (tr < p["escape_tracking_threshold"]) & (pot > p["escape_potential_threshold"])
    episodes = []
    for i0, i1 in _episodes(t, mask):
        escaped = i1 < t.shape[0]
        t_exit = float(t[i1]) if escaped else float(t[-1])
        episodes.append(
            {
                "t_enter_s": float(t[i0]),
                "t_exit_s": t_exit,
                "escape_time_s": t_exit - float(t[i0]),
                "min_tracking_index": float(tr[i0:i1].min()),
                "escaped": bool(escaped),
            }
        )
    err = np.linalg.norm(result["M_int"] - result["M_ref"], axis=1)
    man = result["manipulability"]
    unaligned = [
        {
            "t_enter_s": float(t[i0]),
            "t_exit_s": float(t[min(i1, t.shape[0] - 1)]),
            "min_manipulability": float(man[i0:i1].min()),
        }
        for i0, i1 in _episodes(t, (man < 0.1) & (tr > 0.5))
    ]
    sat = np.flatnonzero(pot < 1e-2)
    t_sat = float(t[sat[0]]) if sat.size else float("nan")
    rev = 0
    mom_rms = float("nan")
    if sat.size:
        gdc = result["gamma_dot_c"][sat[0] :: round(p["control_period"] / p["dt"])]
        for i in range(gdc.shape[1]):
            s = np.sign(gdc[:, i][np.abs(gdc[:, i]) > 1e-3])
            rev += int(np.count_nonzero(np.diff(s)))
        late = t >= t_sat + 0.5
        if np.count_nonzero(late) > 1:
            mi = result["M_int"][late]
            mom_rms = float(np.sqrt(np.mean(np.sum((mi - mi.mean(axis=0)) ** 2, axis=1))))
    angle = 4.0 * np.arctan(np.linalg.norm(result["attitude_mrp"], axis=1))
    return {
        "ra_singularities": episodes,
        "unaligned_singularities": unaligned,
        "peak_gimbal_rate_rad_s": float(np.max(np.abs(result["gamma_dot"]))),
        "peak_commanded_rate_rad_s": float(np.max(np.abs(result["gamma_dot_c"]))),
        "moment_error_integral_Nms": float(np.trapezoid(err, t)),
        "peak_attitude_error_deg": float(np.degrees(angle.max())),
        "time_saturation_s": t_sat,
        "post_saturation_rate_reversals": rev,
        "post_saturation_moment_rms_Nm": mom_rms,
    }


def run_valk(p: dict[str, Any], name: str = "") -> Result:
    """Run one Valk 2018 scenario from its parameter dict (see :data:`BASE`)."""
    jt = [float(v) for v in p["J_T"]]
    params = SatelliteParameters(
        body_inertia=np.diag(np.asarray(p["body_inertia"], dtype=float))
        if np.ndim(p["body_inertia"]) == 1
        else np.asarray(p["body_inertia"], dtype=float),
        J_Tf=jt[0],
        J_Tg=jt[1],
        J_Th=jt[2],
        J_Wh=float(p["J_Wh"]),
        wheel_speed=float(p["wheel_speed"]),
        k_gimbal=float(p["k_gimbal"]),
        k_wheel=float(p["k_wheel"]),
    )
    cluster = Cluster.pyramid(4, float(p["skew"]), h=params.rotor_momentum)
    law = build_law(str(p["law"]), dict(p["law_parameters"]))
    reference: Any
    if p["M_ref"] is None:
        reference = StationKeeping(k_p=float(p["k_p"]), k_v=float(p["k_v"]))
    else:
        reference = finite_array("M_ref", p["M_ref"], (3,))
    result = simulate(
        cluster,
        law,
        reference,
        duration=float(p["duration"]),
        params=params,
        initial=InitialState(gamma0=np.asarray(p["gamma0"], dtype=float)),
        options=SimulationOptions(
            dt=float(p["dt"]),
            control_period=float(p["control_period"]),
            external_moment=np.asarray(p["external_moment"], dtype=float),
            name=name,
        ),
    )
    result.metrics.update(metrics(result, p))
    result.parameters.update({"scenario": dict(p)})
    return result


def scenarios() -> list[Any]:
    """The registry entries of this paper."""
    from smm_dynamics.scenarios import Scenario

    out = []
    for fig, extra in _FIGS.items():
        laws = ("dsea",) if fig == "fig4" else ("dsea", "odsr")
        for law in laws:
            d = {**BASE, **extra, "law": law}
            if law == "odsr":
                w = [1e-3, 0.1, 0.1, 0.1] if fig == "fig5" else [1.0, 1.0, 1.0, 1.0]
                d["law_parameters"] = {"weights": w}
            out.append(
                Scenario(
                    name=f"valk2018-{fig}-{law}",
                    description=f"{_DESCRIPTIONS[fig]}; {'DSEA' if law == 'dsea' else 'o-DSR'} steering",
                    source=f"Valk et al. 2018 (Valk et al. 2018) Sec. VI, Fig. {fig[3:]}, Tables 2-3",
                    defaults=d,
                    runner=run_valk,
                    nullable=frozenset({"M_ref"}),
                )
            )
    return out
