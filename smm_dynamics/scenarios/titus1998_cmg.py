"""Titus 1998, Chapter 6 scenarios: the SMM with a CMG cluster (basic, CSA, SSA and RBTC rate laws).

The runner :func:`run_cmg` and the parameters :data:`CMG_BASE` of the ``titus1998-cmg-*`` scenarios
(registered by :mod:`smm_dynamics.scenarios.titus1998`, whose docstring gives the choices).

RBTC driving the CMG cluster (Sec. 6.3.1): why the reduced-base-torque law does not suit CMGs.

The Chapter 5 RBTC (Eqs. 236-238, ``k`` of Eq. 249) with the base couple produced by the CMG cluster
of ``titus_elbow`` instead of thrusters: ``s_c = q_dot_1 + k q_dot_2``,
``k = sigma_min(J2_hat) / max sigma_min(J2_hat)``. The text: RBTC "tends to lower base torque for
maneuvers in an integral sense, [but] does not generally lower peak base torque requirements. In
fact, the peak torque requirement is frequently higher than that demanded by the basic controller",
and CMG singularities follow the peak, so "RBTC is not a reliable means of avoiding CMG
singularities".

Normaliser: the maximum over the joint box of the model (revolute joints over one period,
:func:`smm_dynamics.jacobians.task_priority_normaliser`); the collision-free domain of the planar
case (:mod:`smm_dynamics.scenarios.titus1998_rbtc`) has no counterpart for the spatial elbow arm here.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from smm_dynamics.control import Step
from smm_dynamics.control.cmg_smm import CMGController, CMGSettings, cluster_singularity, total_angular_momentum
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.jacobians import task_priority, task_priority_normaliser, task_priority_rates
from smm_dynamics.model import load
from smm_dynamics.model.space_manipulator import SpaceManipulator
from smm_dynamics.result import Result
from smm_dynamics.sim import RunOptions, closed_loop, settling_time, simulate_dynamics
from smm_dynamics.sim.metrics import integral_norm

__all__ = ["CMG_BASE", "LARGE", "RBTCCMGController", "rate_stop", "run_cmg"]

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
    "step_size": None,  # [m]: None, or move r_f along (r_f - r_i) to this distance from r_i (Fig. 47)
    "duration": 30.0,
    "dt": 0.01,
    "record_every": 5,
    "d_stop": 1e-3,  # stop when |det D| (unit rotors) falls below it
    "rate_limit": 20.0,
}


#: The large step of Sec. 6.3.2 (to ``(1.5, 0, -1.0)``), 4 ms steps (see the module docstring).
LARGE: dict[str, Any] = {"K1": 0.2, "target": [1.5, 0.0, -1.0], "duration": 40.0, "dt": 0.004, "record_every": 5}


def rate_stop(limit: float, n1: int) -> Any:
    """Stop condition: a joint (or actuated base) rate above ``limit`` [rad/s]."""

    def stop(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> str | None:
        peak = float(np.abs(v[n1:]).max())
        return f"rate {peak:.3g} rad/s above rate_limit at t = {t:.3g} s" if peak > limit else None

    return stop


class RBTCCMGController(CMGController):
    """:class:`~smm_dynamics.control.cmg_smm.CMGController` whose rate law is the RBTC of Eq. 237.

    Args:
        robot: A spatial SpaceManipulator with a three-CMG cluster (``titus_elbow``).
        reference: ``reference(t) -> (r_d, r_dot_d)``, world axes (3,) [m], [m/s].
        settings: ``K1``, ``K2``, ``feedforward`` of the :class:`CMGSettings`; its ``law`` must be
            ``"basic"`` (its ``k1 = 1, k2 = 0`` are replaced by ``k1 = 1, k2 = k``).
        normaliser: ``max sigma_min(J2_hat)`` of Eq. 249; default computed once.

    Raises:
        InvalidParameter: ``settings.law`` is not ``"basic"``, or as :class:`CMGController`.
    """

    def __init__(
        self,
        robot: SpaceManipulator,
        reference: Any,
        settings: CMGSettings | None = None,
        *,
        normaliser: float | None = None,
    ) -> None:
        st = CMGSettings() if settings is None else settings
        if isinstance(st, CMGSettings) and st.law != "basic":
            raise InvalidParameter("law", st.law, "the RBTC rate law replaces the basic law only")
        super().__init__(robot, reference, st)
        self.normaliser = task_priority_normaliser(robot) if normaliser is None else float(normaliser)

    def rates_command(self, t: float, q: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """``s_c = q_dot_1 + k q_dot_2`` (Eq. 237) and the record (``r``, ``r_d``, ``d``, ``c``, ``k1``, ``k2 = k``)."""
        r_d, r_dot_d = self.reference(t)
        pin.framesForwardKinematics(self.robot.model, self.data, q)
        r = self.data.oMf[self.robot.ee_frame_id].translation.copy()
        r_dot_c = r_dot_d + self.K1 * (r_d - r)
        tp = task_priority(self.robot, q, normaliser=self.normaliser, data=self.data)
        rates = task_priority_rates(tp, r_dot_c)
        info = {"r": r, "r_d": np.asarray(r_d, dtype=float), "d": cluster_singularity(self.cluster, gamma)}
        info.update(c=float("nan"), k1=1.0, k2=float(tp.k))
        return rates.q_dot, info


def _cmg_target(robot: SpaceManipulator, q0: np.ndarray, params: dict[str, Any]) -> np.ndarray:
    """``r_f``, or with ``step_size`` the point at that distance from ``r_i`` towards ``r_f`` [m]."""
    target = np.asarray(params["target"], dtype=float)
    size = params["step_size"]
    if size is None:
        return target
    if isinstance(size, bool) or not isinstance(size, (int, float)) or not (math.isfinite(size) and size > 0):
        raise InvalidParameter("step_size", size, "must be a finite number > 0 [m] or null")
    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, q0)
    ri = data.oMf[robot.ee_frame_id].translation.copy()
    u = target - ri
    return ri + float(size) * u / np.linalg.norm(u)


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
    target = _cmg_target(robot, q0, params)
    rbtc = params["law"] == "rbtc"
    settings = CMGSettings(
        law="basic" if rbtc else params["law"],
        K1=params["K1"],
        K2=params["K2"],
        a=params["a"],
        eps=params["eps"],
        feedforward=params["feedforward"],
    )
    ctl = RBTCCMGController(robot, Step(target), settings) if rbtc else CMGController(robot, Step(target), settings)
    d_stop, limit = float(params["d_stop"]), float(params["rate_limit"])

    def stop(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> str | None:
        d = cluster_singularity(robot.cmg, x)
        if d < d_stop:
            return f"CMG singularity: |det D| = {d:.2e} at t = {t:.3g} s"
        return rate_stop(limit, ctl.n1)(t, q, v, x)

    def observe(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, _u: None = None) -> dict[str, Any]:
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

    tr = simulate_dynamics(
        robot.model,
        closed_loop(robot, ctl),
        q0,
        v0,
        x0=g0,
        duration=params["duration"],
        dt=params["dt"],
        options=RunOptions(record_every=params["record_every"], observe=observe, stop=stop),
    )
    o = tr.outputs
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
        "peak_base_torque_N_m": float(np.linalg.norm(o["base_torque"], axis=1).max()),
        "base_torque_metric_N_m_s": integral_norm(tr.t, o["base_torque"]),
        "cmg_singular": bool(tr.stop_reason is not None and tr.stop_reason.startswith("CMG singularity")),
        "reaches_target": bool(tr.stop_reason is None and float(err[-1]) < 0.02 * float(err[0])),
    }
    return tr.to_result(name=name, kind="titus_cmg", metrics=metrics, parameters=params, x_name="gamma")
