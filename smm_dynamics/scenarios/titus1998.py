"""Titus 1998, Chapters 5-6: the basic SMM controller and its variants, and the CMG-actuated SMM.

Maneuvers on ``titus_rr`` (Table 1). The document gives the maneuvers only as figures (points A,
B, D of Figs. 19, 23, 27, not printed in the text); the geometry here is chosen from what the text
says of them, and the gains are those of Tables 4-6:

* start A: arm ``theta = (60 deg, 90 deg)``, base at rest at the origin, end-effector at
  ``(0.134, 1.366)`` m;
* Maneuver One (position step, Fig. 19): A to B, "a straight line distance of about 0.7 meters",
  and (Sec. 5.3.2) "all three controllers initially commanded positive joint velocities, which
  induced a negative base rotation in the free-floating SMM", the simple BAC "demanded a positive
  base rotation". At A the first commands are linear in the step direction ``u``; the five sign
  conditions (GJM, BAC and RBTC joint rates > 0, free-floating base rate < 0, BAC base rate > 0)
  hold for directions between 215.5 and 225.0 deg from the x axis (``tests``: ``MANEUVER1_ARC``);
  B is A + 0.7 m at the middle of that arc, 220 deg: ``(-0.402, 0.916)``. Gains: GJM
  ``K1 = 0.75, K2 = 50``, reaction compensation ``0.75 / 50``, standard Jacobian ``2.0 / 50``
  (Table 4), BAC and RBTC ``0.6 / 100`` (Table 6);
* Maneuver Two (Fig. 23): a half circle ("Semi-Circular Trajectory", Table 5) from A traversed at
  constant rate in 10 s (position ramp). Radius from the text: "each controller guides the
  end-effector to a point about 0.13 meters away from the desired final point at t = 10 seconds";
  with the Fig. 17 outer loop (no ``r_dot_d``) a ramp of speed ``u`` leaves a lag ``u / K1``, so
  ``u = 0.13 * 0.75`` m/s for the GJM (``K1 = 0.75``) and ``R = 10 u / pi = 0.310`` m. Direction:
  the critical point "in the middle of the maneuver where the arm is folded back on itself
  (joint two near 180 deg)" where "the base velocity caus[es] the end-effector to move in nearly
  the opposite direction to what is required": over the centre directions (3 deg grid) and both
  senses, ``theta_2`` at t = 5 s of the GJM run is largest (2.27 rad) for the centre straight to
  the +x side of A, counter-clockwise, where the base-induced end-effector velocity is at 157 deg
  (cosine -0.93) to the required one: centre ``(0.444, 1.366)`` m, end ``(0.755, 1.366)`` m. The arm
  does not fold fully on our model (``theta_2`` peaks at 2.44 rad, 140 deg, at 7 s; a larger
  fold needs an end-effector nearer the shoulder than a 0.31 m half circle from A reaches);
* Maneuver Three (Fig. 27, position step): A to D = ``(-0.4, 1.9)`` m; the free-floating path
  crosses a dynamic singularity (the GJM with a pseudoinverse demands joint rates beyond any
  bound; with the SR inverse of App. D.1 the end-effector is trapped, Fig. 28); BAC/RBTC
  ``K1 = 0.5, K2 = 200`` (Table 6), FF ``0.75 / 50``; ``maneuver3-bac-ramp``: the BAC with a ramp
  input (footnote 11, Figs. 30-31), A to D at constant speed in ``ramp_time = 10`` s (the
  response time "in the neighborhood of ten seconds" the Table 6 gains were tuned to);
  ``maneuver3-bidirectional``: the App. D.2 plan (Nakamura and Mukherjee's bidirectional
  approach) tracked by the free-floating GJM (:mod:`smm_dynamics.scenarios.titus1998_bidirectional`).

Readings the text leaves open, as parameters (``smm scenario NAME --set KEY=VALUE``):

* ``velocity_feedforward`` (default ``false``): Eq. 187 adds ``r_dot_d``; Fig. 17 and Eq. 208
  ("from Figure 17, ``r_dot_c = -K1 e1``") do not, and the text says Fig. 17 "is the form of the
  basic controller that was used in the examples". Only the ramp (Maneuver Two) sees the
  difference: without it the end-effector lags ``|r_dot_d| / K1`` behind the reference.
* ``normaliser_domain`` (default ``"collision-free"``): the domain of the Eq. 249 maximum
  (:mod:`smm_dynamics.scenarios.titus1998_rbtc`): 25.35 over the collision-free configurations,
  50.37 over the whole torus (at the folded arm).
* ``c_avg`` (default ``false``): ``true`` runs the linearised law of Eq. 197 with ``C_avg`` the
  mean of ``C~`` over the Eq. 200 run of the same maneuver ("the center value of ``C~`` for a
  typical task").

CMG scenarios on ``titus_elbow`` (Table 10, orthogonal triad Eq. 271, ``h_r = 15.71``): the step
``r_i = (1.414, 0, 1.0)`` to ``r_f = (1.0, 0, 1.5)`` m (Sec. 6.2, Figs. 45-48) with the basic
controller at ``K1 = 0.12``, the CSA controller at ``K1 = 0.24`` (Figs. 50-52), and the large step
to ``r_f = (1.5, 0, -1.0)`` of Sec. 6.3.2 with CSA and SSA at ``K1 = 0.2`` (Figs. 53-56): there the
arm must stretch out (the target is 2.5 m from the shoulder, 2 m reach, so the base has to pitch),
CSA meets a dynamic singularity (``c`` of Eq. 280 falls below 0.01 and the joint rates exceed
``rate_limit`` at 5.9 s) while SSA lowers ``k1`` (to 0.49) and arrives. These runs use
``dt = 4 ms``: with ``K2 = 1000`` the outstretched arm's inner-loop pole (``K2 / lambda_min(M~)``,
about 475 1/s) is beyond RK4's stability limit at 10 ms.
The gimbals start at the zero-momentum state ``gamma = (-pi/4, -pi/4, -pi/4)``.
Titus 1998 does not print ``K2`` for Chapter 6;
``K2 = 1000`` is ours (the inner loop must be fast, Sec. 5.1.5): with it the basic controller
meets a CMG singularity for ``K1`` between 0.14 and 0.18 and for step sizes between 0.65 and
0.81 m, close to the document's 0.12 and 0.81 m.

A run stops early when a joint rate exceeds ``rate_limit`` (rad/s) or the CMG measure
``d = |det D|`` falls below ``d_stop``; ``metrics["stop_reason"]`` says why.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics.control import RMRC, Arc, Ramp, RMRCSettings, Step, rate_layout, reduced_terms
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.model import load
from smm_dynamics.momentum import momentum
from smm_dynamics.result import Result
from smm_dynamics.scenarios.titus1998_cmg import CMG_BASE, LARGE, rate_stop, run_cmg
from smm_dynamics.scenarios.titus1998_rbtc import normaliser
from smm_dynamics.sim import RunOptions, closed_loop, integral_norm, path_metric, settling_time, simulate_dynamics

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["CMG_BASE", "RMRC_BASE", "run_cmg", "run_rmrc", "scenarios"]


#: Parameters shared by the Chapter 5 scenarios (``titus_rr``).
RMRC_BASE: dict[str, Any] = {
    "model": "titus_rr",
    "arm0": [math.pi / 3, math.pi / 2],  # start A [rad]
    "mode": "free-floating",
    "inverse": "pinv",
    "damping": 0.01,  # SR inverse k (App. D.1)
    "feedforward": False,  # Eq. 200 (the document's simulations); True: Eq. 195
    "velocity_feedforward": False,  # Fig. 17 / Eq. 208; True: Eq. 187 with r_dot_d
    "normaliser_domain": "collision-free",  # Eq. 249: or "torus"
    "c_avg": False,  # True: Eq. 197 with C_avg from the Eq. 200 run
    "K1": 0.75,
    "K2": 50.0,
    "path": "step",  # "step", "ramp" or "arc"
    "target": [-0.402, 0.916],  # step target [m], world axes
    "ramp_time": 10.0,  # [s], path "ramp"
    "arc_center": [0.444, 1.366],  # [m]: A + (0.310, 0), module docstring
    "arc_sweep": math.pi,  # [rad], positive: counter-clockwise
    "arc_time": 10.0,  # [s]
    "duration": 12.0,
    "dt": 0.01,
    "record_every": 5,
    "rate_limit": 20.0,  # [rad/s]: stop when a joint or base rate exceeds it
}

_MANEUVERS: dict[str, dict[str, Any]] = {
    "maneuver1": {"path": "step", "target": [-0.402, 0.916], "duration": 12.0},
    "maneuver2": {"path": "arc", "duration": 15.0},
    "maneuver3": {"path": "step", "target": [-0.4, 1.9], "duration": 12.0},
}
_GAINS: dict[tuple[str, str], tuple[float, float]] = {
    ("maneuver1", "ff"): (0.75, 50.0),
    ("maneuver1", "ff-cavg"): (0.75, 50.0),
    ("maneuver1", "rc"): (0.75, 50.0),
    ("maneuver1", "std"): (2.0, 50.0),
    ("maneuver1", "bac"): (0.6, 100.0),
    ("maneuver1", "rbtc"): (0.6, 100.0),
    ("maneuver2", "ff"): (0.75, 50.0),
    ("maneuver2", "rc"): (0.75, 50.0),
    ("maneuver2", "std"): (2.0, 50.0),
    ("maneuver2", "bac"): (1.0, 200.0),
    ("maneuver2", "rbtc"): (1.0, 200.0),
    ("maneuver3", "ff"): (0.75, 50.0),
    ("maneuver3", "ff-sr"): (0.75, 50.0),
    ("maneuver3", "bac"): (0.5, 200.0),
    ("maneuver3", "bac-ramp"): (0.5, 200.0),
    ("maneuver3", "rbtc"): (0.5, 200.0),
}
#: variant: (mode, inverse, extra parameters, description)
_MODES: dict[str, tuple[str, str, dict[str, Any], str]] = {
    "ff": ("free-floating", "pinv", {}, "free-floating GJM"),
    "ff-cavg": ("free-floating", "pinv", {"c_avg": True}, "free-floating GJM, linearised law Eq. 197"),
    "ff-sr": ("free-floating", "sr", {}, "free-floating GJM, SR inverse"),
    "rc": ("reaction", "pinv", {}, "free-floating, standard Jacobian with base-motion feedback"),
    "std": ("standard", "pinv", {}, "free-floating, standard (fixed-base) Jacobian"),
    "bac": ("bac", "pinv", {}, "simple BAC"),
    "bac-ramp": ("bac", "pinv", {"path": "ramp", "duration": 20.0}, "simple BAC, ramp input (footnote 11)"),
    "rbtc": ("rbtc", "pinv", {}, "RBTC"),
}


def _reference(p: dict[str, Any], start: np.ndarray) -> tuple[Any, Any]:
    """Reference and the distance of a point to the geometric path (for the path metric)."""
    if p["path"] in ("step", "ramp"):
        b = np.asarray(p["target"], dtype=float)
        if b.shape != start.shape:
            raise InvalidParameter("target", p["target"], f"needs {start.size} coordinates")

        def dist(r: np.ndarray) -> np.ndarray:
            ab = b - start
            s = np.clip(((r - start) @ ab) / (ab @ ab), 0.0, 1.0)
            return np.linalg.norm(r - (start + s[:, None] * ab), axis=1)

        if p["path"] == "ramp":
            return Ramp(start, b, float(p["ramp_time"])), dist
        return Step(b), dist
    if p["path"] == "arc":
        c = np.asarray(p["arc_center"], dtype=float)
        radius = float(np.linalg.norm(start - c))
        a0 = math.atan2(start[1] - c[1], start[0] - c[0])
        ref = Arc(c, radius, a0, a0 + float(p["arc_sweep"]), float(p["arc_time"]))
        return ref, lambda r: np.abs(np.linalg.norm(r - c, axis=1) - radius)
    raise InvalidParameter("path", p["path"], "expected 'step', 'ramp' or 'arc'")


def _c_avg(robot: SpaceManipulator, params: dict[str, Any], name: str) -> np.ndarray:
    """``C_avg`` of Eq. 197: the mean of ``C~(q, v)`` (:func:`reduced_terms`) over the Eq. 200 run [N m s]."""
    base = run_rmrc({**params, "c_avg": False}, name)
    ctl_n1, _ = rate_layout(robot, params["mode"])
    data = robot.create_data()
    n2 = robot.model.nv - ctl_n1
    cols = np.eye(n2)
    mats = [
        np.column_stack([reduced_terms(robot, data, q, v, ctl_n1, cols[i])[1] for i in range(n2)])
        for q, v in zip(base.q, base.v, strict=True)
    ]
    return np.mean(mats, axis=0)


def run_rmrc(params: dict[str, Any], name: str) -> Result:
    """Run a Chapter 5 maneuver.

    Returns:
        A :class:`Result` with arrays ``r``, ``r_d`` (end-effector and reference, world axes [m]),
        ``base_angle`` (base rotation [rad]), ``rates`` (the actual ``s``),
        ``rates_c``, ``tau`` (arm efforts [N m]), ``base_torque`` (base axes [N m]),
        ``sigma_min`` (of the inverted Jacobian; ``J2_hat`` for RBTC) and ``angular_momentum``
        (world axes [N m s]); metrics of Eqs. 228-230 (:mod:`smm_dynamics.sim.metrics`), the path
        metric measured from the geometric path (segment or circle).
    """
    robot = load(params["model"])
    q0 = robot.configuration(arm=params["arm0"])
    start = RMRC(robot, Step(np.zeros(2 if robot.planar else 3))).position(q0)
    ref, dist = _reference(params, start)
    final = np.asarray(ref(float(params["duration"]))[0])
    return simulate_rmrc(params, name, ref, dist, final)


def simulate_rmrc(params: dict[str, Any], name: str, ref: Any, dist: Any, final: np.ndarray) -> Result:
    """Run the basic SMM controller of ``params`` on ``ref`` from ``params["arm0"]`` (base at the origin, at rest).

    Args:
        params: Scenario parameters (:data:`RMRC_BASE` keys).
        name: ``Result.name``.
        ref: ``ref(t) -> (r_d, r_dot_d)``, world axes [m, m/s].
        dist: ``dist(r (T, 2 or 3)) -> (T,)``: distance to the geometric path [m].
        final: The target the final error is measured to [m].

    Returns:
        The :class:`Result` of :func:`run_rmrc`.
    """
    robot = load(params["model"])
    q0 = robot.configuration(arm=params["arm0"])
    v0 = np.zeros(robot.model.nv)
    start = RMRC(robot, Step(np.zeros(2 if robot.planar else 3))).position(q0)
    norm = normaliser(robot, params["normaliser_domain"]) if params["mode"] == "rbtc" else None
    settings = RMRCSettings(
        mode=params["mode"],
        K1=params["K1"],
        K2=params["K2"],
        inverse=params["inverse"],
        damping=params["damping"],
        feedforward=params["feedforward"],
        normaliser=norm,
        velocity_feedforward=params["velocity_feedforward"],
        c_avg=_c_avg(robot, params, name) if params["c_avg"] else None,
    )
    ctl = RMRC(robot, ref, settings)
    nb = robot.n_base_v

    def observe(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, _u: None = None) -> dict[str, Any]:
        c = ctl.command(t, q, v, x)
        w = np.zeros(6) if c.base_wrench is None else c.base_wrench
        return {
            "r": c.info["r"],
            "r_d": c.info["r_d"],
            "rates_c": c.info["rates_c"],
            "k": c.info.get("k", float("nan")),
            "tau": c.tau[nb:],
            "base_torque": w[3:],
            "sigma_min": c.info["sigma_min"],
            "angular_momentum": momentum(robot, q, v).angular,
        }

    tr = simulate_dynamics(
        robot.model,
        closed_loop(robot, ctl),
        q0,
        v0,
        duration=params["duration"],
        dt=params["dt"],
        options=RunOptions(
            record_every=params["record_every"], observe=observe, stop=rate_stop(float(params["rate_limit"]), ctl.n1)
        ),
    )
    o = tr.outputs
    err = np.linalg.norm(o["r"] - o["r_d"], axis=1)
    tau_all = np.concatenate([o["tau"], o["base_torque"]], axis=1)
    metrics = {
        "stop_reason": tr.stop_reason,
        "t_end_s": float(tr.t[-1]),
        "final_error_m": float(np.linalg.norm(o["r"][-1] - final)),
        "settling_time_s": settling_time(tr.t, err, 0.02 * float(np.linalg.norm(final - start))),
        "torque_metric_N_m_s": integral_norm(tr.t, tau_all),
        "base_torque_metric_N_m_s": integral_norm(tr.t, o["base_torque"]),
        "tracking_metric_m_s": path_metric(tr.t, o["r_d"], o["r"]),
        "path_metric_m_s": integral_norm(tr.t, dist(o["r"])),
        "max_path_deviation_m": float(dist(o["r"]).max()),
        "peak_rate_command": float(np.abs(o["rates_c"]).max()),
        "min_sigma": float(o["sigma_min"].min()),
        "max_angular_momentum_N_m_s": float(np.abs(o["angular_momentum"]).max()),
        "error_at_ramp_end_m": _error_at(
            tr.t, o["r"], final, float(params["arc_time" if params["path"] == "arc" else "ramp_time"])
        ),
        "mean_k": float(np.nanmean(o["k"])) if params["mode"] == "rbtc" else None,
        "final_base_angle_rad": _base_angle(robot, tr.q[-1]),
        "max_elbow_angle_rad": float(np.abs(tr.q[:, -1]).max()),
        "t_max_elbow_angle_s": float(tr.t[int(np.argmax(np.abs(tr.q[:, -1])))]),
        "reaches_target": bool(tr.stop_reason is None and float(np.linalg.norm(o["r"][-1] - final)) < 0.01),
    }
    return tr.to_result(name=name, kind="titus_rmrc", metrics=metrics, parameters=params)


def _base_angle(robot: SpaceManipulator, q: np.ndarray) -> float | None:
    """Planar base angle ``phi`` [rad] of ``q`` (``None`` for a spatial model)."""
    return float(math.atan2(q[3], q[2])) if robot.planar else None


def _error_at(t: np.ndarray, r: np.ndarray, final: np.ndarray, when: float) -> float | None:
    """Distance of ``r`` to ``final`` at the sample nearest ``when`` [s] (``None`` past the run's end)."""
    if when > t[-1]:
        return None
    return float(np.linalg.norm(r[int(np.argmin(np.abs(t - when)))] - final))


def scenarios() -> list[Any]:
    """The registry entries of this paper."""
    from smm_dynamics.scenarios import Scenario

    out = []
    for (man, var), (K1, K2) in _GAINS.items():
        mode, inverse, extra, label = _MODES[var]
        d = {**RMRC_BASE, **_MANEUVERS[man], "mode": mode, "inverse": inverse, "K1": K1, "K2": K2, **extra}
        out.append(
            Scenario(
                name=f"titus1998-{man}-{var}",
                description=f"titus_rr {man.replace('maneuver', 'Maneuver ')}, {label} controller",
                source="Titus 1998, Ch. 5, Figs. 19-40, Tables 4-9",
                defaults=d,
                runner=run_rmrc,
            )
        )
    from smm_dynamics.scenarios.titus1998_bidirectional import BIDIRECTIONAL, run_bidirectional

    out.append(
        Scenario(
            name="titus1998-maneuver3-bidirectional",
            description="titus_rr Maneuver Three: App. D.2 bidirectional plan tracked by the free-floating GJM",
            source="Titus 1998, App. D.2, Eqs. 340-360, Figs. 28, 30-31",
            defaults={**RMRC_BASE, **_MANEUVERS["maneuver3"], "K1": 0.75, "K2": 50.0, **BIDIRECTIONAL},
            runner=run_bidirectional,
        )
    )
    cmg = {
        "cmg-step": ({"law": "basic", "K1": 0.12}, "basic controller, position step (Figs. 45-48)"),
        "cmg-csa": ({"law": "csa", "K1": 0.24}, "CSA controller (Eq. 279), K1 = 0.24 (Figs. 50-52)"),
        "cmg-csa-large": (
            {**LARGE, "law": "csa"},
            "CSA controller on the large step through the PDW, K1 = 0.2: dynamic singularity (Figs. 53-54)",
        ),
        "cmg-rbtc": ({"law": "rbtc", "K1": 0.12}, "RBTC (Eq. 237) driving the CMGs, position step (Sec. 6.3.1)"),
        "cmg-ssa": (
            {**LARGE, "law": "ssa"},
            "SSA controller (Eqs. 280-285) on the large step, K1 = 0.2 (Figs. 55-56)",
        ),
    }
    for key, (extra, text) in cmg.items():
        out.append(
            Scenario(
                name=f"titus1998-{key}",
                description=f"titus_elbow with CMG triad: {text}",
                source="Titus 1998, Ch. 6, Table 10, Eqs. 250-285",
                defaults={**CMG_BASE, **extra},
                runner=run_cmg,
                nullable=frozenset({"step_size"}),
            )
        )
    return out
