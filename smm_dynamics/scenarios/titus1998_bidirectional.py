"""Titus 1998, App. D.2 and Figs. 28, 30-31: Maneuver Three by the bidirectional approach.

The free-floating ``titus_rr`` goes from A (``theta = (60, 90) deg``, base at the origin) to the
joint-space state ``X_d`` by the plan of :mod:`smm_dynamics.control.bidirectional` (Eqs. 340-359);
the plan's end-effector path (Eq. 360) is the reference ``r_d(t)`` of the free-floating GJM
controller (Fig. 17, ``K1 = 0.75``, ``K2 = 50``: the Maneuver Three free-floating gains), simulated
by the engine like every Chapter 5 run.

The end state ``X_d`` (the document: "the end states must be chosen with care"). App. D.2 gives two
recipes: the end state of the GJM run of the same maneuver (impossible here: it fails at the
singularity), or "the base attitude at the point where the singularity was encountered and
adjusting the joint angles to match the end-effector position to the target point". With our D
= (-0.4, 1.9) m (the point is not printed) the second has no solution: at the base angle where
the GJM run stops (-0.45 rad) D lies beyond the arm's reach (:func:`reach_at`; D needs a base
angle above 0.61 rad). The reading taken (``end_state_source = "bac-ramp"``): the first recipe's
idea, the end state of a controller that performs the maneuver, here the simple BAC with the ramp
input of Fig. 30, the run the document draws next to the bidirectional path. ``"given"`` uses
``end_state`` = ``[phi, theta_1, theta_2]`` [rad] instead. The BAC acts by a pure couple, so
its centre of mass stays where A's is, as the free-floater's does (tested): ``X_d`` is a state of
the free-floating system with zero momentum.

Measured (``docs/scenarios.md``, Sec. 4): the plan meets at ``t_f = 9.7`` s and leaves the line A-D
by 1.7 m; the GJM loop does not follow it (the plan crosses a GJM singularity and moves at up to
5.5 m/s) and stops at the rate limit. ``K_hat`` is near-singular along the plan, so its path (not
its ``V(t)`` or ``t_f``) changes with ``plan_dt``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from smm_dynamics.control.bidirectional import Planner, PlannerSettings, PlanReference
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.model import load
from smm_dynamics.result import Result

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["BIDIRECTIONAL", "reach_at", "run_bidirectional", "start_com"]

#: Scenario parameters on top of ``RMRC_BASE`` (free-floating GJM, Maneuver Three).
BIDIRECTIONAL: dict[str, Any] = {
    "path": "bidirectional",
    "target": [-0.4, 1.9],  # D [m]
    "duration": 25.0,  # [s]: 2 t_f (19.4 s) and 5.6 s to settle
    "end_state_source": "bac-ramp",  # or "given"
    "end_state": [0.0, 0.0, 0.0],  # [phi, theta_1, theta_2] [rad], with "given"
    "plan_gain": 1.0,  # K = I (App. D.2)
    "plan_translation": True,  # r_0 kept in x (App. D.2)
    "plan_tol": 1e-4,
    "plan_dt": 0.01,  # [s]
    "plan_max_time": 40.0,  # [s]
}


def reach_at(robot: SpaceManipulator, phi: float, com: np.ndarray, target: np.ndarray, n: int = 73) -> float:
    """Shortest distance from ``target`` to the end-effector over the joint torus at base angle ``phi``.

    The base position follows from the centre of mass ``com`` (world axes [m]). An ``n x n`` grid
    of joint angles, then a Nelder-Mead refinement from its best point (scipy); ``0`` (to 1e-6 m)
    means the point is reachable at ``phi`` [rad].
    """
    data = robot.create_data()

    def gap(th: np.ndarray) -> float:
        q = robot.configuration(base_orientation=phi, arm=th)
        c = pin.centerOfMass(robot.model, data, q)
        q[:2] += com[:2] - c[:2]
        pin.framesForwardKinematics(robot.model, data, q)
        return float(np.linalg.norm(data.oMf[robot.ee_frame_id].translation[:2] - target))

    grid = np.linspace(-math.pi, math.pi, n)
    best = min(((gap(np.array([a, b])), a, b) for a in grid for b in grid), key=lambda e: e[0])
    res = minimize(gap, np.array(best[1:]), method="Nelder-Mead", options={"xatol": 1e-9, "fatol": 1e-9})
    return float(min(best[0], res.fun))


def start_com(params: dict[str, Any]) -> tuple[Any, np.ndarray]:
    """``(robot, centre of mass at A)``: the model and its centre of mass at the start, world axes [m], (3,)."""
    robot = load(params["model"])
    q0 = robot.configuration(arm=params["arm0"])
    return robot, pin.centerOfMass(robot.model, robot.create_data(), q0).copy()


def _end_state(params: dict[str, Any]) -> np.ndarray:
    """``X_d`` as ``[phi, theta]`` [rad] (module docstring)."""
    src = params["end_state_source"]
    if src == "given":
        return np.asarray(params["end_state"], dtype=float)
    if src != "bac-ramp":
        raise InvalidParameter("end_state_source", src, "expected 'bac-ramp' or 'given'")
    from smm_dynamics.scenarios.titus1998 import run_rmrc

    bac = run_rmrc({**params, "mode": "bac", "path": "ramp", "K1": 0.5, "K2": 200.0, "duration": 20.0}, "bac")
    q = bac.q[-1]
    return np.array([math.atan2(q[3], q[2]), *q[4:]])


def run_bidirectional(params: dict[str, Any], name: str) -> Result:
    """Plan (App. D.2) and track (Fig. 17) Maneuver Three; the :class:`Result` of ``run_rmrc`` plus the plan.

    ``r_d`` is the plan's end-effector path (Eq. 360, world axes [m]); extra array ``plan_z``
    (``[phi, theta]`` of Eq. 359 at the run's samples [rad]). Extra metrics:
    ``plan_converged``, ``plan_t_f_s``, ``plan_min_sigma_K_hat``, ``plan_V_increase`` (largest rise
    of ``V`` between samples; Eq. 355 says none), ``plan_max_path_deviation_m`` (of the plan's own
    end-effector path from the line A-D), the end state.
    """
    from smm_dynamics.scenarios.titus1998 import _reference, simulate_rmrc

    robot, com = start_com(params)
    settings = PlannerSettings(
        gain=params["plan_gain"],
        translation=params["plan_translation"],
        tol=params["plan_tol"],
        dt=params["plan_dt"],
        max_time=params["plan_max_time"],
    )
    planner = Planner(robot, com, settings)
    z_end = _end_state(params)
    plan = planner.plan(np.array([0.0, *params["arm0"]]), z_end)
    ref = PlanReference(planner, plan)
    start = ref.r[0]
    _, dist = _reference({**params, "path": "step"}, start)
    target = np.asarray(params["target"], dtype=float)
    res = simulate_rmrc({**params, "path": "step"}, name, ref, dist, target)
    plan_z = np.column_stack([np.interp(res.t, ref.t, col) for col in ref.z.T])
    res = Result(
        res.t,
        {**{k: res[k] for k in res.names}, "plan_z": plan_z},
        res.metrics,
        name=res.name,
        kind=res.kind,
        parameters={**params},
    )
    res.metrics.update(
        plan_converged=plan.converged,
        plan_stop_reason=plan.stop_reason,
        plan_t_f_s=plan.t_f,
        plan_min_sigma_K_hat=float(plan.sigma_min.min()),
        plan_V_increase=float(max(0.0, np.diff(plan.lyapunov).max())),
        plan_max_path_deviation_m=float(dist(ref.r).max()),
        plan_end_error_m=float(np.linalg.norm(ref.r[-1] - target)),
        end_state_rad=z_end.tolist(),
        error_at_ramp_end_m=None,
    )
    return res
