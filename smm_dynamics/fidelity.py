"""Fidelity table: each quantitative claim of Titus 1998, Ch. 5-6 / App. D and Antonello et al. vs the scenarios.

``python -m smm_dynamics.fidelity docs/fidelity.md`` runs the scenarios the claims need (about a
minute on two processes), measures each claim and writes the Markdown table; ``tests/test_fidelity.py``
regenerates it and checks that the committed file is identical, so the table cannot go stale.

Status of a claim:

* ``match``: the measured number is within the stated tolerance of the document's (``rel``: a
  fraction of the document's number; ``abs``: an absolute difference; ``below``/``above``: the
  document gives a bound; ``holds``: a yes/no statement the run confirms);
* ``mismatch``: measured, outside the tolerance; the ``reason`` column says why, as far as known;
* ``not reproduced``: the toolkit has no run for it; the reason says why.

Tolerance policy: integral metrics (Tables 4-9) within 20 % (the maneuver geometry is not printed,
so ours is a reconstruction, module docstring of :mod:`smm_dynamics.scenarios.titus1998`);
distances and thresholds within 10-20 % as given per row; model parameters exactly (1e-9).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from smm_dynamics.exceptions import InvalidParameter

__all__ = ["CLAIMS", "RUNS", "Claim", "generate", "measure_all", "status"]

Metrics = dict[str, dict[str, Any]]

#: Runs the claims read: key -> (scenario, overrides).
RUNS: dict[str, tuple[str, dict[str, Any]]] = {
    **{f"m{i}-{v}": (f"titus1998-maneuver{i}-{v}", {}) for i in (1, 2) for v in ("ff", "rc", "std", "bac", "rbtc")},
    **{f"m3-{v}": (f"titus1998-maneuver3-{v}", {}) for v in ("ff", "ff-sr", "bac", "bac-ramp", "rbtc")},
    "m3-bidir": ("titus1998-maneuver3-bidirectional", {}),
    "m1-rbtc-torus": ("titus1998-maneuver1-rbtc", {"normaliser_domain": "torus"}),
    "m2-ff-vff": ("titus1998-maneuver2-ff", {"velocity_feedforward": True}),
    **{f"cmg-K1-{k}": ("titus1998-cmg-step", {"K1": k, "duration": 4.0}) for k in (0.12, 0.14, 0.16)},
    **{f"cmg-step-{s}": ("titus1998-cmg-step", {"step_size": s, "duration": 4.0}) for s in (0.73, 0.81)},
    "cmg-basic-0.24": ("titus1998-cmg-step", {"K1": 0.24, "duration": 4.0}),
    "cmg-csa": ("titus1998-cmg-csa", {"duration": 4.0}),
    "cmg-csa-large": ("titus1998-cmg-csa-large", {"duration": 7.0}),
    "cmg-ssa": ("titus1998-cmg-ssa", {"duration": 11.0}),
    "cmg-rbtc": ("titus1998-cmg-rbtc", {"duration": 4.0}),
    "a-uncontrolled": ("antonello2019-lemniscate-uncontrolled", {}),
    "a-vscmg": ("antonello2019-lemniscate-vscmg", {}),
    "a-cmg": ("antonello2019-lemniscate-cmg", {}),
    "a-thrusters": ("antonello2019-lemniscate-thrusters", {}),
}


@dataclass(frozen=True)
class Claim:
    """One quantitative statement of a source document.

    Attributes:
        where: Location (table, figure, section), e.g. ``"Titus 1998, Table 4"``.
        what: The claim in a few words.
        document: The document's number as printed, with its unit.
        value: The number compared with (``None`` for ``holds`` claims).
        measure: ``measure(metrics) -> number | bool | None`` from the runs' metrics (``None``:
            not reproduced).
        kind: ``"rel"``, ``"abs"``, ``"below"``, ``"above"`` or ``"holds"`` (module docstring).
        tol: Tolerance for ``rel`` (fraction) and ``abs`` (same unit as ``value``).
        unit: Unit of ``value`` and of the measured number.
        reason: Why ours differs (shown unless the status is ``match``), or a note on the match.
    """

    where: str
    what: str
    document: str
    value: float | None
    measure: Callable[[Metrics], Any]
    kind: str = "rel"
    tol: float = 0.2
    unit: str = ""
    reason: str = ""


def _m(run: str, key: str) -> Callable[[Metrics], Any]:
    return lambda M: M[run].get(key)


def _ratio(a: str, b: str, key: str) -> Callable[[Metrics], float]:
    return lambda M: M[a][key] / M[b][key]


def _sr_example(M: Metrics) -> bool:
    """App. D.1 Eqs. 331-339: the SR inverse of J = [[0, 0], [2, 1]] maps r_dot = (1, 0) to zero."""
    from smm_dynamics.jacobians import sr_inverse

    J = np.array([[0.0, 0.0], [2.0, 1.0]])
    return bool(np.allclose(sr_inverse(J, 0.01) @ [1.0, 0.0], 0.0) and abs(np.linalg.svd(J)[1][0] - 2.236) < 1e-3)


_GEOM = "the maneuver geometry is not printed (ours is derived from the text: see the scenario docstring)"
_INT = f"integral metric; {_GEOM}"
_K2 = "depends on the unprinted K2 (1000 here): min abs(det D) at K1 = 0.14 is 0.244 at K2 = 200, 0.016 at 2000"


T4, T5, T7, T8, T9 = (f"Titus 1998, Table {n}" for n in (4, 5, 7, 8, 9))


def _maneuver1_free() -> list[Claim]:
    """Table 4 and the Sec. 5.2 text on Maneuver One (free-floating variants)."""
    return [
        Claim(
            T4,
            "M1 GJM torque integral",
            "17.14 N m s",
            17.14,
            _m("m1-ff", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T4,
            "M1 GJM path-error integral",
            "0.0602 m s",
            0.0602,
            _m("m1-ff", "path_metric_m_s"),
            unit="m s",
            reason=_INT,
        ),
        Claim(
            T4,
            "M1 reaction-compensation torque",
            "16.79 N m s",
            16.79,
            _m("m1-rc", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T4,
            "M1 reaction-compensation path error",
            "0.1147 m s",
            0.1147,
            _m("m1-rc", "path_metric_m_s"),
            unit="m s",
            reason=_INT,
        ),
        Claim(
            T4,
            "M1 standard-Jacobian torque (K1 = 2)",
            "18.26 N m s",
            18.26,
            _m("m1-std", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T4,
            "M1 standard-Jacobian path error",
            "0.2574 m s",
            0.2574,
            _m("m1-std", "path_metric_m_s"),
            unit="m s",
            reason=_INT,
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            "M1 GJM max path error",
            "< 0.02 m",
            0.02,
            _m("m1-ff", "max_path_deviation_m"),
            "below",
            unit="m",
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            "M1 reaction-compensation max path error",
            "about 0.06 m",
            0.06,
            _m("m1-rc", "max_path_deviation_m"),
            unit="m",
            reason=_GEOM,
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            "M1 standard-Jacobian max path error",
            "up to 0.2 m",
            0.2,
            _m("m1-std", "max_path_deviation_m"),
            unit="m",
            reason=_GEOM,
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            "M1 path error RC / GJM",
            "2 (twice as well)",
            2.0,
            _ratio("m1-rc", "m1-ff", "path_metric_m_s"),
            reason=_GEOM,
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            "M1 path error standard / GJM",
            "4 (four times)",
            4.0,
            _ratio("m1-std", "m1-ff", "path_metric_m_s"),
            reason=_GEOM,
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            "M1 settling time, GJM",
            "about 7 s",
            7.0,
            _m("m1-ff", "settling_time_s"),
            "abs",
            1.5,
            "s",
            (
                "2 % band of the 0.7 m step; the linear outer loop alone would take ln(50)/0.75 = 5.2 s, the "
                "inner-loop lag (K2 = 50) makes the response second order and faster after the start"
            ),
        ),
    ]


def _maneuver2_free() -> list[Claim]:
    """Table 5 and the Sec. 5.2 text on Maneuver Two."""
    return [
        Claim(
            T5,
            "M2 GJM torque integral",
            "29.36 N m s",
            29.36,
            _m("m2-ff", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T5,
            "M2 GJM path-error integral",
            "0.1537 m s",
            0.1537,
            _m("m2-ff", "path_metric_m_s"),
            unit="m s",
            reason=f"{_INT}; ours is the distance to the circle",
        ),
        Claim(
            T5,
            "M2 reaction-compensation torque",
            "27.64 N m s",
            27.64,
            _m("m2-rc", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T5,
            "M2 reaction-compensation path error",
            "0.1577 m s",
            0.1577,
            _m("m2-rc", "path_metric_m_s"),
            unit="m s",
            reason=_INT,
        ),
        Claim(
            T5,
            "M2 standard-Jacobian torque (K1 = 2)",
            "17.55 N m s",
            17.55,
            _m("m2-std", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T5,
            "M2 standard-Jacobian path error",
            "0.5282 m s",
            0.5282,
            _m("m2-std", "path_metric_m_s"),
            unit="m s",
            reason=_INT,
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            (
                "M2 distance to the end point at t = 10 s (GJM; our radius is derived from it, so this "
                "checks the lag reading)"
            ),
            "about 0.13 m",
            0.13,
            _m("m2-ff", "error_at_ramp_end_m"),
            unit="m",
            reason="the lag (speed / K1) of Fig. 17 is along the arc; the chord to the end point is a little shorter",
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            "M2 lag appears only without the Eq. 187 feedforward",
            "0.13 m (no r_dot_d)",
            0.02,
            _m("m2-ff-vff", "error_at_ramp_end_m"),
            "below",
            unit="m",
            reason="with r_dot_d (Eq. 187 as printed) the lag at 10 s is 0.006 m: the document's runs used Fig. 17",
        ),
        Claim(
            "Titus 1998, Sec. 5.2, Fig. 25",
            "M2 mid-maneuver critical point: arm folded, joint two near 180 deg",
            "near 3.14 rad",
            3.14,
            _m("m2-ff", "max_elbow_angle_rad"),
            "abs",
            0.35,
            "rad",
            (
                "the 0.31 m half circle from A (radius from the 0.13 m lag) brings the end-effector no nearer "
                "the shoulder: joint two peaks at 2.44 rad (140 deg) at 7 s"
            ),
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            "M2 GJM path error (largest deviation from the circle)",
            "about 0.02 m",
            0.02,
            _m("m2-ff", "max_path_deviation_m"),
            "abs",
            0.01,
            "m",
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            "M2 reaction-compensation deviation at the critical mid-point",
            "about 0.04 m",
            0.04,
            _m("m2-rc", "max_path_deviation_m"),
            "abs",
            0.01,
            "m",
            (
                "on our arc the arm folds to 130 deg at the mid-point only (not near 180), so the base-motion "
                "conflict there is milder and RC stays as close as the GJM"
            ),
        ),
        Claim(
            "Titus 1998, Sec. 5.2",
            "M2 standard-Jacobian deviations",
            "0.05-0.1 m",
            0.075,
            _m("m2-std", "max_path_deviation_m"),
            "abs",
            0.025,
            "m",
        ),
    ]


def _base_control_1_2() -> list[Claim]:
    """Tables 7-8 and the Sec. 5.3.2 text (BAC and RBTC, Maneuvers One and Two)."""
    return [
        Claim(
            T7,
            "M1 RBTC total torque",
            "15.30 N m s",
            15.30,
            _m("m1-rbtc", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T7,
            "M1 RBTC base torque",
            "5.475 N m s",
            5.475,
            _m("m1-rbtc", "base_torque_metric_N_m_s"),
            unit="N m s",
            reason=f"{_INT}; k of Eq. 249 (normaliser over collision-free configurations) averages 0.59",
        ),
        Claim(
            T7, "M1 RBTC path error", "0.0513 m s", 0.0513, _m("m1-rbtc", "path_metric_m_s"), unit="m s", reason=_INT
        ),
        Claim(
            T7,
            "M1 BAC total torque",
            "22.98 N m s",
            22.98,
            _m("m1-bac", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T7,
            "M1 BAC base torque",
            "19.56 N m s",
            19.56,
            _m("m1-bac", "base_torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(T7, "M1 BAC path error", "0.1194 m s", 0.1194, _m("m1-bac", "path_metric_m_s"), unit="m s", reason=_INT),
        Claim(
            "Titus 1998, Sec. 5.3.2",
            "M1 RBTC / BAC base torque",
            "< 1/3 (0.28)",
            0.28,
            _ratio("m1-rbtc", "m1-bac", "base_torque_metric_N_m_s"),
            unit="",
            reason=(
                "RBTC's k depends on the Eq. 249 normaliser's domain: 0.46 collision-free, higher with "
                "the torus maximum (50.37, folded arm)"
            ),
        ),
        Claim(
            "Titus 1998, Sec. 5.3.2",
            "M1 RBTC / BAC base torque, torus normaliser",
            "0.28",
            0.28,
            _ratio("m1-rbtc-torus", "m1-bac", "base_torque_metric_N_m_s"),
            reason=(
                "the torus maximum sits on the folded arm (a cusp of sigma_min), so k stays small and "
                "RBTC acts like BAC"
            ),
        ),
        Claim(
            "Titus 1998, Sec. 5.3.2",
            "M1 BAC path error / GJM",
            "about 2",
            2.0,
            _ratio("m1-bac", "m1-ff", "path_metric_m_s"),
            reason=_GEOM,
        ),
        Claim(
            T8,
            "M2 RBTC total torque",
            "22.72 N m s",
            22.72,
            _m("m2-rbtc", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T8,
            "M2 RBTC base torque",
            "12.06 N m s",
            12.06,
            _m("m2-rbtc", "base_torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T8, "M2 RBTC path error", "0.1126 m s", 0.1126, _m("m2-rbtc", "path_metric_m_s"), unit="m s", reason=_INT
        ),
        Claim(
            T8,
            "M2 BAC total torque",
            "25.14 N m s",
            25.14,
            _m("m2-bac", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T8,
            "M2 BAC base torque",
            "22.57 N m s",
            22.57,
            _m("m2-bac", "base_torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(T8, "M2 BAC path error", "0.1254 m s", 0.1254, _m("m2-bac", "path_metric_m_s"), unit="m s", reason=_INT),
        Claim(
            T8,
            "M2 RBTC / BAC base torque",
            "0.53",
            12.06 / 22.57,
            _ratio("m2-rbtc", "m2-bac", "base_torque_metric_N_m_s"),
        ),
    ]


def _maneuver3() -> list[Claim]:
    """Table 9, Figs. 28-31 and App. D."""
    return [
        Claim(
            T9,
            "M3 RBTC total torque",
            "29.30 N m s",
            29.30,
            _m("m3-rbtc", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T9,
            "M3 RBTC base torque",
            "12.07 N m s",
            12.07,
            _m("m3-rbtc", "base_torque_metric_N_m_s"),
            unit="N m s",
            reason=f"{_INT}; our D is near the inner dynamic singularity band, k averages 0.09",
        ),
        Claim(
            T9, "M3 RBTC path error", "0.0759 m s", 0.0759, _m("m3-rbtc", "path_metric_m_s"), unit="m s", reason=_INT
        ),
        Claim(
            T9,
            "M3 BAC total torque",
            "32.56 N m s",
            32.56,
            _m("m3-bac", "torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(
            T9,
            "M3 BAC base torque",
            "28.30 N m s",
            28.30,
            _m("m3-bac", "base_torque_metric_N_m_s"),
            unit="N m s",
            reason=_INT,
        ),
        Claim(T9, "M3 BAC path error", "0.1433 m s", 0.1433, _m("m3-bac", "path_metric_m_s"), unit="m s", reason=_INT),
        Claim(
            "Titus 1998, Sec. 5.3.2",
            "M3 RBTC / BAC base torque",
            "< 1/2 (0.43)",
            0.43,
            _ratio("m3-rbtc", "m3-bac", "base_torque_metric_N_m_s"),
            reason=(
                "near the dynamic singularity k of Eq. 249 is small (mean 0.09), so RBTC uses the base "
                "almost as BAC does"
            ),
        ),
        Claim(
            "Titus 1998, Fig. 28",
            "M3 GJM + pseudoinverse: joint rates unbounded",
            "rates -> infinity",
            None,
            lambda M: str(M["m3-ff"]["stop_reason"]).startswith("rate"),
            "holds",
        ),
        Claim(
            "Titus 1998, Fig. 28",
            "M3 GJM + SR inverse: trapped, never reaches D",
            "trapped",
            None,
            lambda M: M["m3-ff-sr"]["final_error_m"] > 0.1 and M["m3-ff-sr"]["min_sigma"] < 1e-3,
            "holds",
        ),
        Claim(
            "Titus 1998, Fig. 30",
            "M3 simple BAC tracks the line to D",
            "tracks",
            None,
            lambda M: M["m3-bac"]["reaches_target"],
            "holds",
        ),
        Claim(
            "Titus 1998, Figs. 30-31",
            "M3 BAC ramp: straight path, low torque",
            "(figures)",
            None,
            lambda M: M["m3-bac-ramp"]["reaches_target"] and M["m3-bac-ramp"]["max_path_deviation_m"] < 0.02,
            "holds",
        ),
        *_bidirectional(),
        Claim(
            "Titus 1998, App. D.1, Eqs. 331-339",
            "SR inverse stops the arm in the singular direction",
            "theta_dot = 0",
            None,
            _sr_example,
            "holds",
        ),
    ]


def _fallback_gap(M: Metrics) -> float:
    """App. D.2 fallback end state: distance of D to the reachable set at the GJM run's final base angle [m]."""
    from smm_dynamics.scenarios import parameters
    from smm_dynamics.scenarios.titus1998_bidirectional import reach_at, start_com

    p = parameters("titus1998-maneuver3-bidirectional")
    robot, com = start_com(p)
    return reach_at(robot, M["m3-ff"]["final_base_angle_rad"], com, np.asarray(p["target"], dtype=float))


def _bidirectional() -> list[Claim]:
    """App. D.2 and Figs. 28, 30-31: the bidirectional approach on Maneuver Three."""
    D2 = "Titus 1998, App. D.2"
    return [
        Claim(
            f"{D2}, Eqs. 355-358",
            "the two halves meet (norm of dx at most 1e-4) with V never rising",
            "converges",
            None,
            lambda M: M["m3-bidir"]["plan_converged"] and M["m3-bidir"]["plan_V_increase"] == 0.0,
            "holds",
        ),
        Claim(
            "Titus 1998, Figs. 28, 30",
            "the bidirectional path reaches D (plan end within 1 cm)",
            "reaches D",
            None,
            lambda M: M["m3-bidir"]["plan_end_error_m"] < 0.01,
            "holds",
        ),
        Claim(
            "Titus 1998, Figs. 28, 30",
            "it does not follow the line A-D (plan deviation above 0.1 m)",
            "off the line",
            0.1,
            _m("m3-bidir", "plan_max_path_deviation_m"),
            "above",
            unit="m",
        ),
        Claim(
            D2,
            "end state from the base attitude at the singularity: D reachable (gap to the reach)",
            "solvable (0 m)",
            0.01,
            _fallback_gap,
            "below",
            unit="m",
            reason=(
                "our D (not printed) is out of reach at the base angle where the GJM run stops; the end "
                "state is the simple BAC ramp run's instead (scenarios/titus1998_bidirectional.py)"
            ),
        ),
        Claim(
            D2,
            "the free-floating GJM controller tracks the plan to D",
            "performed well",
            None,
            lambda M: M["m3-bidir"]["reaches_target"],
            "holds",
            reason=(
                "with K = I the plan swings the arm through the folded configuration (theta_2 near pi) at "
                "up to 5.5 m/s of end-effector speed, with K_hat near-singular on the way (smallest singular value "
                "2.5e-7); the Fig. 17 loop (K1 = 0.75, K2 = 50) falls behind, its GJM sigma_min drops to 0.016, "
                "and it stops at the rate limit at 21.3 s"
            ),
        ),
        Claim(
            "Titus 1998, Fig. 31",
            "BAC (ramp) total torque / bidirectional run's",
            "< 1 (significantly lower)",
            1.0,
            _ratio("m3-bac-ramp", "m3-bidir", "torque_metric_N_m_s"),
            "below",
        ),
    ]


def _titus5() -> list[Claim]:
    """Chapter 5 and App. D."""
    return [*_maneuver1_free(), *_maneuver2_free(), *_base_control_1_2(), *_maneuver3()]


def _titus6() -> list[Claim]:
    S = "Titus 1998, Sec. 6.2"
    return [
        Claim(
            S,
            "Fig. 45: K1 above which the basic law meets a CMG singularity (bracket midpoint)",
            "just above 0.12",
            0.12,
            lambda M: _threshold(M, ["cmg-K1-0.12", "cmg-K1-0.14", "cmg-K1-0.16"], [0.12, 0.14, 0.16]),
            "abs",
            0.01,
            "1/s",
            f"threshold between 0.14 and 0.16 here; {_K2}",
        ),
        Claim(
            S,
            "Fig. 47: step size above which it does (K1 = 0.12, bracket midpoint)",
            "just above 0.81 m",
            0.81,
            lambda M: _threshold(M, ["cmg-step-0.73", "cmg-step-0.81"], [0.73, 0.81]),
            "abs",
            0.02,
            "m",
            f"threshold between 0.73 and 0.81 m here (0.81 m already saturates); {_K2}",
        ),
        Claim(
            "Titus 1998, Sec. 6.3.1",
            "basic law at K1 = 0.14 meets a CMG singularity",
            "singular",
            None,
            lambda M: M["cmg-K1-0.14"]["cmg_singular"],
            "holds",
            reason=_K2,
        ),
        Claim(
            "Titus 1998, Sec. 6.3.1",
            "basic law at K1 = 0.24 saturates the cluster, CSA does not",
            "(Figs. 50-51)",
            None,
            lambda M: M["cmg-basic-0.24"]["cmg_singular"] and not M["cmg-csa"]["cmg_singular"],
            "holds",
        ),
        Claim(
            "Titus 1998, Sec. 6.3.1",
            "RBTC on CMGs: peak base torque not lower than the basic law's",
            "not lower",
            1.0,
            _ratio("cmg-rbtc", "cmg-K1-0.12", "peak_base_torque_N_m"),
            "rel",
            0.2,
            "",
            (
                "with K2 = 1000 the inner loop follows the rate command closely and RBTC's "
                "near-free-floating rates need a 4.5x smaller couple; the document's spike (Fig. 34) "
                "comes from the inner-loop lag"
            ),
        ),
        Claim(
            "Titus 1998, Sec. 6.3.2",
            "CSA on the large step: dynamic singularity for K1 > 0.185, at about t = 15 s",
            "15 s",
            15.0,
            _m("cmg-csa-large", "t_end_s"),
            "abs",
            3.0,
            "s",
            (
                "at K1 = 0.2 the joint rates explode at 5.9 s here (c -> 0.006); the threshold gain was "
                "not swept (40 s runs at 4 ms)"
            ),
        ),
        Claim(
            "Titus 1998, Sec. 6.3.2",
            "SSA passes the dynamic singularity with k1 lowered",
            "(Figs. 55-56)",
            None,
            lambda M: (
                M["cmg-ssa"]["stop_reason"] is None and M["cmg-ssa"]["min_c"] < 1e-3 and M["cmg-ssa"]["min_k1"] < 0.6
            ),
            "holds",
        ),
        Claim(
            "Titus 1998, Table 10",
            "titus_elbow total mass",
            "1078.55 kg",
            1078.55,
            lambda M: _mass("titus_elbow"),
            "abs",
            1e-9,
            "kg",
        ),
    ]


def _antonello() -> list[Claim]:
    A = "Antonello et al."
    return [
        Claim(
            f"{A}, Tables 1, 3",
            "satellite + arm mass",
            "120 + 27.24 kg",
            147.24,
            lambda M: _mass("antonello2019_smm"),
            "abs",
            1e-9,
            "kg",
        ),
        Claim(
            f"{A}, Sec. VII, Fig. 7",
            "base CoM drift with VSCMGs only",
            "+-40 cm",
            0.40,
            _m("a-vscmg", "base_position_error_max_m"),
            "rel",
            0.5,
            "m",
            (
                "not reachable with Tables 1-3: the arm is 27 of 147 kg, so 0.40 m of base motion needs "
                "0.40 x 147 / 27 = 2.2 m of arm-CoM excursion; the lemniscate (a 0.25 m radius circle) "
                "moves it by well under 0.5 m"
            ),
        ),
        Claim(
            f"{A}, Sec. VII, Fig. 9",
            "base CoM error with thrusters",
            "< +-1 cm",
            0.01,
            _m("a-thrusters", "base_position_error_max_m"),
            "below",
            unit="m",
        ),
        Claim(
            f"{A}, Sec. VII, Fig. 8",
            "excellent end-effector tracking with VSCMGs",
            "(figure)",
            0.005,
            _m("a-vscmg", "ee_error_max_after_transient_m"),
            "below",
            unit="m",
            reason=(
                "joint reference by inverse kinematics for the actual base pose at every step (Eq. 45 "
                "online, the default); solved offline for the nominal base pose (ik=offline) the error "
                "equals the base drift, 13 mm"
            ),
        ),
        Claim(
            f"{A}, Sec. VII, Fig. 5",
            "uncontrolled base lacks tracking accuracy (EE error / thrusters' > 5)",
            "(figure)",
            5.0,
            _ratio("a-uncontrolled", "a-thrusters", "ee_error_max_after_transient_m"),
            "above",
            reason=(
                "with the reference solved for the actual base pose (the reading of Fig. 8) the arm "
                "compensates the free base (0.9 mm, the base turning 11.7 deg); the offline reading gives "
                "173 mm as in Fig. 5 but then the VSCMG error is the 13 mm base drift: no one reading of "
                "Eq. 45 gives both figures"
            ),
        ),
        Claim(
            f"{A}, Sec. V-VI",
            "VSCMG mode differs from CMG mode: wheel speeds change (> 1 rpm)",
            "(modes)",
            1.0,
            _m("a-vscmg", "wheel_speed_change_max_rpm"),
            "above",
            unit="rpm",
            reason=(
                "weights alpha = (25 deg/s)^2, beta = (700 rpm/s)^2 of Eq. 59 (commands normalised by their "
                "Table 2 limits; the wheels give 40 % of the torque); alpha = beta = 1 changes the wheel "
                "speeds by < 0.01 rpm, numerically the CMG mode"
            ),
        ),
        Claim(
            f"{A}, Sec. VII",
            "wheel idle speed",
            "2500 rpm",
            2500.0,
            lambda M: float(M["a-cmg"]["wheel_speed_range_rad_s"][0]) * 60 / (2 * np.pi),
            "abs",
            1e-6,
            "rpm",
        ),
        Claim(
            f"{A}, Table 2",
            "max gimbal rate (reached in the VSCMG run)",
            "25 deg/s",
            25.0,
            lambda M: float(np.degrees(M["a-vscmg"]["peak_gimbal_rate_rad_s"])),
            "abs",
            1e-6,
            "deg/s",
        ),
    ]


def _threshold(M: Metrics, runs: list[str], values: list[float]) -> float | None:
    """Midpoint of the grid bracket where ``cmg_singular`` turns true (``None`` if it does not)."""
    for i in range(1, len(runs)):
        if M[runs[i]]["cmg_singular"] and not M[runs[i - 1]]["cmg_singular"]:
            return 0.5 * (values[i - 1] + values[i])
    return None


def _mass(model: str) -> float:
    from smm_dynamics.model import load

    return float(load(model).total_mass)


#: All claims, in document order.
CLAIMS: list[Claim] = [*_titus5(), *_titus6(), *_antonello()]


def status(claim: Claim, ours: Any) -> str:
    """``"match"``, ``"mismatch"`` or ``"not reproduced"`` of one measured claim."""
    if ours is None:
        return "not reproduced"
    if claim.kind == "holds":
        return "match" if bool(ours) else "mismatch"
    x, ref = float(ours), float(claim.value)  # type: ignore[arg-type]
    if claim.kind == "below":
        ok = x < ref
    elif claim.kind == "above":
        ok = x > ref
    elif claim.kind == "abs":
        ok = abs(x - ref) <= claim.tol
    else:
        ok = abs(x - ref) <= claim.tol * abs(ref)
    return "match" if ok else "mismatch"


def _run_metrics(scenario: str, overrides: dict[str, Any]) -> dict[str, Any]:
    from smm_dynamics import scenarios

    return scenarios.run(scenario, **overrides).metrics


def measure_all(workers: int = 2) -> Metrics:
    """Metrics of every run in :data:`RUNS` (parallel over ``workers`` local processes)."""
    from smm_dynamics.workspace.parallel import run_calls

    keys = list(RUNS)
    out = run_calls(_run_metrics, [RUNS[k] for k in keys], workers=workers)
    return dict(zip(keys, out, strict=True))


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    return f"{float(x):.{digits}g}"


def _tol(c: Claim) -> str:
    if c.value is None and c.kind != "holds":
        return "-"
    return {"rel": f"+-{c.tol:.0%}", "abs": f"+-{c.tol:g}", "below": "below", "above": "above", "holds": "yes/no"}[
        c.kind
    ]


def generate(metrics: Metrics) -> str:
    """The Markdown of ``docs/fidelity.md`` from the runs' metrics."""
    rows, counts = [], {"match": 0, "mismatch": 0, "not reproduced": 0}
    for i, c in enumerate(CLAIMS, 1):
        ours = c.measure(metrics)
        st = status(c, ours)
        if st != "match" and not c.reason:
            raise InvalidParameter("claim", c.what, f"status {st} needs a reason")
        counts[st] += 1
        unit = f" {c.unit}" if c.unit and ours is not None and not isinstance(ours, (bool, np.bool_)) else ""
        note = c.reason if st != "match" else ""
        digits = 7 if c.kind == "abs" and c.tol < 1e-3 else 3
        rows.append(
            f"| {i} | {c.where} | {c.what} | {c.document} | {_fmt(ours, digits)}{unit} | {_tol(c)} | {st} | {note} |"
        )
    head = [
        "# Fidelity: the claims of Titus 1998 (Ch. 5-6, App. D) and Antonello et al. against the scenarios",
        "",
        "GENERATED by `python -m smm_dynamics.fidelity docs/fidelity.md` from the scenario metrics; do not edit.",
        "`tests/test_fidelity.py` regenerates it and fails when this file differs. Status rules and the",
        "tolerance policy: `smm_dynamics/fidelity.py`. Maneuver geometry, K2 and the Eq. 249 domain:",
        "`smm_dynamics/scenarios/titus1998.py` and `docs/control.md`.",
        "",
        f"**{len(CLAIMS)} claims: {counts['match']} match, {counts['mismatch']} mismatch (each with its reason),"
        f" {counts['not reproduced']} not reproduced.**",
        "",
        "| # | where | claim | document | ours | tolerance | status | reason |",
        "|---|---|---|---|---|---|---|---|",
    ]
    return "\n".join(head + rows) + "\n"


def _main(argv: list[str] | None = None) -> int:
    """``python -m smm_dynamics.fidelity [OUT.md]``: write (or print) the table."""
    from smm_dynamics._io import write_text

    args = sys.argv[1:] if argv is None else argv
    text = generate(measure_all())
    if args:
        print(f"wrote {write_text(args[0], text)}")
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(_main())
