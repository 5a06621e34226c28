"""Titus 1998, Chapters 5-6: the basic SMM controller and its variants, and the CMG-actuated SMM.

Maneuvers on ``titus_rr`` (Table 1). Titus 1998 gives the maneuvers only as figures (points A, B, D
of Figs. 19, 23, 27), so the geometry is ours, chosen to show what the text describes; the gains
are those of Tables 4-6:

* start A: arm ``theta = (60 deg, 90 deg)``, base at rest at the origin, end-effector at
  ``(0.134, 1.366)`` m;
* Maneuver One (position step, Fig. 19): A to B = ``(0.8, 1.1)`` m, 0.72 m (the text: "about
  0.7 meters"), clear of dynamic singularities; FF ``K1 = 0.75, K2 = 50`` (Table 4), BAC and
  RBTC ``K1 = 0.6, K2 = 100`` (Table 6);
* Maneuver Two (Fig. 23): a half circle traversed at constant rate in 10 s (position ramp),
  centre ``(0.5, 0.9)`` m through A, clockwise, ending with the arm folded (``theta_2`` near
  2.3-2.7 rad); FF ``0.75 / 50``, BAC/RBTC ``1.0 / 200``;
* Maneuver Three (Fig. 27, position step): A to D = ``(-0.4, 1.9)`` m; the free-floating path
  crosses a dynamic singularity (the GJM with a pseudoinverse demands joint rates beyond any
  bound; with the SR inverse of App. D.1 the end-effector is trapped, Fig. 28); BAC/RBTC
  ``K1 = 0.5, K2 = 200`` (Table 6), FF ``0.75 / 50``.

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
0.81 m, close to Titus's (1998) 0.12 and 0.81 m.

A run stops early when a joint rate exceeds ``rate_limit`` (rad/s) or the CMG measure
``d = |det D|`` falls below ``d_stop``; ``metrics["stop_reason"]`` says why.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from smm_dynamics.control import RMRC, Arc, Step
from smm_dynamics.control.cmg_smm import CMGController, cluster_singularity, total_angular_momentum
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.model import load
from smm_dynamics.momentum import momentum
from smm_dynamics.result import Result, register_plotter
from smm_dynamics.scenarios.titus1998_plots import plot_result
from smm_dynamics.sim import closed_loop, integral_norm, path_metric, settling_time, simulate

__all__ = ["CMG_BASE", "RMRC_BASE", "plot_result", "run_cmg", "run_rmrc", "scenarios"]


#: Parameters shared by the Chapter 5 scenarios (``titus_rr``).
RMRC_BASE: dict[str, Any] = {
    "model": "titus_rr",
    "arm0": [math.pi / 3, math.pi / 2],  # start A [rad]
    "mode": "free-floating",
    "inverse": "pinv",
    "damping": 0.01,  # SR inverse k (App. D.1)
    "feedforward": False,  # Eq. 200 (Titus's (1998) simulations); True: Eq. 195
    "K1": 0.75,
    "K2": 50.0,
    "path": "step",  # "step" or "arc"
    "target": [0.8, 1.1],  # step target [m], world axes
    "arc_center": [0.5, 0.9],  # [m]
    "arc_sweep": -math.pi,  # [rad], negative: clockwise
    "arc_time": 10.0,  # [s]
    "duration": 12.0,
    "dt": 0.01,
    "record_every": 5,
    "rate_limit": 20.0,  # [rad/s]: stop when a joint or base rate exceeds it
}

_MANEUVERS: dict[str, dict[str, Any]] = {
    "maneuver1": {"path": "step", "target": [0.8, 1.1], "duration": 12.0},
    "maneuver2": {"path": "arc", "duration": 15.0},
    "maneuver3": {"path": "step", "target": [-0.4, 1.9], "duration": 12.0},
}
_GAINS: dict[tuple[str, str], tuple[float, float]] = {
    ("maneuver1", "ff"): (0.75, 50.0),
    ("maneuver1", "bac"): (0.6, 100.0),
    ("maneuver1", "rbtc"): (0.6, 100.0),
    ("maneuver2", "ff"): (0.75, 50.0),
    ("maneuver2", "bac"): (1.0, 200.0),
    ("maneuver2", "rbtc"): (1.0, 200.0),
    ("maneuver3", "ff"): (0.75, 50.0),
    ("maneuver3", "ff-sr"): (0.75, 50.0),
    ("maneuver3", "bac"): (0.5, 200.0),
    ("maneuver3", "rbtc"): (0.5, 200.0),
}
_MODES = {
    "ff": ("free-floating", "pinv"),
    "ff-sr": ("free-floating", "sr"),
    "bac": ("bac", "pinv"),
    "rbtc": ("rbtc", "pinv"),
}

#: Parameters shared by the Chapter 6 scenarios (``titus_elbow``).
CMG_BASE: dict[str, Any] = {
    "model": "titus_elbow",
    "arm0": [0.0, -math.pi / 4, math.pi / 2],  # end-effector at r_i = (1.414, 0, 1.0)
    "gamma0": [-math.pi / 4, -math.pi / 4, -math.pi / 4],  # zero cluster momentum
    "law": "basic",
    "K1": 0.12,
    "K2": 1000.0,
    "a": 50.0,  # Eq. 279
    "eps": 1e-4,
    "feedforward": False,
    "target": [1.0, 0.0, 1.5],  # r_f [m]
    "duration": 30.0,
    "dt": 0.01,
    "record_every": 5,
    "d_stop": 1e-3,  # stop when |det D| (unit rotors) falls below it
    "rate_limit": 20.0,
}


#: The large step of Sec. 6.3.2 (to ``(1.5, 0, -1.0)``), 4 ms steps (see the module docstring).
_LARGE: dict[str, Any] = {"K1": 0.2, "target": [1.5, 0.0, -1.0], "duration": 40.0, "dt": 0.004, "record_every": 5}


def _reference(p: dict[str, Any], start: np.ndarray) -> tuple[Any, Any]:
    """Reference and the distance of a point to the geometric path (for the path metric)."""
    if p["path"] == "step":
        b = np.asarray(p["target"], dtype=float)
        if b.shape != start.shape:
            raise InvalidParameter("target", p["target"], f"needs {start.size} coordinates")

        def dist(r: np.ndarray) -> np.ndarray:
            ab = b - start
            s = np.clip(((r - start) @ ab) / (ab @ ab), 0.0, 1.0)
            return np.linalg.norm(r - (start + s[:, None] * ab), axis=1)

        return Step(b), dist
    if p["path"] == "arc":
        c = np.asarray(p["arc_center"], dtype=float)
        radius = float(np.linalg.norm(start - c))
        a0 = math.atan2(start[1] - c[1], start[0] - c[0])
        ref = Arc(c, radius, a0, a0 + float(p["arc_sweep"]), float(p["arc_time"]))
        return ref, lambda r: np.abs(np.linalg.norm(r - c, axis=1) - radius)
    raise InvalidParameter("path", p["path"], "expected 'step' or 'arc'")


def _rate_stop(limit: float, n1: int) -> Any:
    def stop(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> str | None:
        peak = float(np.abs(v[n1:]).max())
        return f"rate {peak:.3g} rad/s above rate_limit at t = {t:.3g} s" if peak > limit else None

    return stop


def run_rmrc(params: dict[str, Any], name: str) -> Result:
    """Run a Chapter 5 maneuver.

    Returns:
        A :class:`Result` with arrays ``r``, ``r_d`` (end-effector and reference, world axes [m]),
        ``rates_c``, ``tau`` (arm efforts [N m]), ``base_torque`` (base axes [N m]),
        ``sigma_min`` (of the inverted Jacobian; ``J2_hat`` for RBTC) and ``angular_momentum``
        (world axes [N m s]); metrics of Eqs. 228-230 (:mod:`smm_dynamics.sim.metrics`), the path
        metric measured from the geometric path (segment or circle).
    """
    robot = load(params["model"])
    q0 = robot.configuration(arm=params["arm0"])
    v0 = np.zeros(robot.model.nv)
    ctl0 = RMRC(robot, Step(np.zeros(2 if robot.planar else 3)), mode="free-floating")
    start = ctl0.position(q0)
    ref, dist = _reference(params, start)
    ctl = RMRC(
        robot,
        ref,
        mode=params["mode"],
        K1=params["K1"],
        K2=params["K2"],
        inverse=params["inverse"],
        damping=params["damping"],
        feedforward=params["feedforward"],
    )
    nb = robot.n_base_v

    def observe(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> dict[str, Any]:
        c = ctl.command(t, q, v, x)
        w = np.zeros(6) if c.base_wrench is None else c.base_wrench
        return {
            "r": c.info["r"],
            "r_d": c.info["r_d"],
            "rates_c": c.info["rates_c"],
            "tau": c.tau[nb:],
            "base_torque": w[3:],
            "sigma_min": c.info["sigma_min"],
            "angular_momentum": momentum(robot, q, v).angular,
        }

    tr = simulate(
        robot.model,
        closed_loop(robot, ctl),
        q0,
        v0,
        duration=params["duration"],
        dt=params["dt"],
        record_every=params["record_every"],
        observe=observe,
        stop=_rate_stop(float(params["rate_limit"]), ctl.n1),
    )
    o = tr.outputs
    err = np.linalg.norm(o["r"] - o["r_d"], axis=1)
    tau_all = np.concatenate([o["tau"], o["base_torque"]], axis=1)
    final = np.asarray(ref(float(params["duration"]))[0])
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
    }
    return tr.to_result(name=name, kind="titus_rmrc", metrics=metrics, parameters=params)


def run_cmg(params: dict[str, Any], name: str) -> Result:
    """Run a Chapter 6 scenario.

    Returns:
        A :class:`Result` with arrays ``r``, ``r_d`` [m], ``gamma`` [rad], ``gamma_dot`` [rad/s],
        ``d`` (Eq. 278), ``c`` (Eq. 280), ``k1``, ``k2``, ``tau`` [N m], ``base_torque`` (the
        cluster's couple, base axes [N m]) and ``total_momentum`` (SMM + rotors, world axes
        [N m s]).
    """
    robot = load(params["model"])
    q0 = robot.configuration(arm=params["arm0"])
    v0 = np.zeros(robot.model.nv)
    g0 = np.asarray(params["gamma0"], dtype=float)
    ctl = CMGController(
        robot,
        Step(params["target"]),
        law=params["law"],
        K1=params["K1"],
        K2=params["K2"],
        a=params["a"],
        eps=params["eps"],
        feedforward=params["feedforward"],
    )
    d_stop, limit = float(params["d_stop"]), float(params["rate_limit"])

    def stop(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> str | None:
        d = cluster_singularity(robot.cmg, x)
        if d < d_stop:
            return f"CMG singularity: |det D| = {d:.2e} at t = {t:.3g} s"
        return _rate_stop(limit, ctl.n1)(t, q, v, x)

    def observe(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> dict[str, Any]:
        c = ctl.command(t, q, v, x)
        return {
            "r": c.info["r"],
            "r_d": c.info["r_d"],
            "d": c.info["d"],
            "c": c.info["c"],
            "k1": c.info["k1"],
            "k2": c.info["k2"],
            "gamma_dot": c.x_dot,
            "tau": c.tau[robot.n_base_v :],
            "base_torque": c.info["base_torque"],
            "total_momentum": total_angular_momentum(robot, q, v, x),
        }

    tr = simulate(
        robot.model,
        closed_loop(robot, ctl),
        q0,
        v0,
        x0=g0,
        duration=params["duration"],
        dt=params["dt"],
        record_every=params["record_every"],
        observe=observe,
        stop=stop,
    )
    o = tr.outputs
    target = np.asarray(params["target"], dtype=float)
    err = np.linalg.norm(o["r"] - target, axis=1)
    H = o["total_momentum"]
    metrics = {
        "stop_reason": tr.stop_reason,
        "t_end_s": float(tr.t[-1]),
        "step_size_m": float(err[0]),
        "final_error_m": float(err[-1]),
        "settling_time_s": settling_time(tr.t, err, 0.02 * float(err[0])),
        "min_det_D": float(o["d"].min()),
        "t_min_det_D_s": float(tr.t[int(np.argmin(o["d"]))]),
        "max_k2": float(o["k2"].max()),
        "min_k1": float(o["k1"].min()),
        "min_c": float(np.nanmin(o["c"])) if np.any(np.isfinite(o["c"])) else None,
        "total_momentum_drift_N_m_s": float(np.abs(H - H[0]).max()),
        "peak_gimbal_rate_rad_s": float(np.abs(o["gamma_dot"]).max()),
    }
    return tr.to_result(name=name, kind="titus_cmg", metrics=metrics, parameters=params, x_name="gamma")


def scenarios() -> list[Any]:
    """The registry entries of this paper."""
    from smm_dynamics.scenarios import Scenario

    out = []
    for (man, var), (K1, K2) in _GAINS.items():
        mode, inverse = _MODES[var]
        d = {**RMRC_BASE, **_MANEUVERS[man], "mode": mode, "inverse": inverse, "K1": K1, "K2": K2}
        label = {"ff": "free-floating GJM", "ff-sr": "free-floating GJM, SR inverse", "bac": "simple BAC"}
        out.append(
            Scenario(
                name=f"titus1998-{man}-{var}",
                description=f"titus_rr {man.replace('maneuver', 'Maneuver ')}, {label.get(var, 'RBTC')} controller",
                source="Titus 1998, Ch. 5, Figs. 19-40, Tables 4-9",
                defaults=d,
                runner=run_rmrc,
            )
        )
    cmg = {
        "cmg-step": ({"law": "basic", "K1": 0.12}, "basic controller, position step (Figs. 45-48)"),
        "cmg-csa": ({"law": "csa", "K1": 0.24}, "CSA controller (Eq. 279), K1 = 0.24 (Figs. 50-52)"),
        "cmg-csa-large": (
            {**_LARGE, "law": "csa"},
            "CSA controller on the large step through the PDW, K1 = 0.2: dynamic singularity (Figs. 53-54)",
        ),
        "cmg-ssa": (
            {**_LARGE, "law": "ssa"},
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
            )
        )
    return out


register_plotter("titus_rmrc", plot_result)
register_plotter("titus_cmg", plot_result)
