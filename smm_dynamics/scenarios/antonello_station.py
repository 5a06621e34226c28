"""Antonello, Valverde and Tsiotras (2019), Sec. VII: the thrusters' limit cycle around the desired pose.

Antonello et al. write that the station-keeping accuracy depends "on the dead-zone and hysteresis
characteristic of the on-off Schmitt trigger" and that the valve delays and the hysteresis result
"in a limit cycle around the desired satellite pose". This scenario makes that cycle appear on the
coupled SMM: the ``antonello2019_smm`` arm is held at its start configuration by computed torque
(Eq. 47, so the spacecraft and arm move as one rigid body) and the base attitude is held by three
channels of :class:`~smm_dynamics.actuators.SchmittTrigger`, one per principal axis ``p_i`` of the
composite inertia ``J`` (about the centre of mass, base axes), on the switching function
``s_i = p_i . (2 q + lead omega)`` (``q`` the vector part of the attitude error quaternion, Eq. 62,
so ``2 q`` is the small-angle error [rad]; ``omega`` the base rate, base axes). Channel ``i`` fires
the force-free couple ``-+U_i p_i`` of the twelve-jet layout (found once by the LP of Eqs. 36-39
and scaled to the jet thrust), so each principal axis is the rigid axis ``J_i theta'' = -U_i y`` of
:func:`~smm_dynamics.actuators.rigid_axis_limit_cycle` (``alpha_i = U_i / J_i``; the gyroscopic
coupling ``omega x J omega`` is second order in the mrad/s rates) and the linear momentum stays
constant.

Readings (the paper prints no trigger parameters; stated, not fitted): thresholds 10 / 8 mrad and
lead 1 s as in the trigger's verification case (``docs/actuators.md``), 5 N per jet (Table 2),
valve delays 0.1 s (0.2 s would violate the cycle's ``theta_1 > 0`` on the fastest axis), engine
and trigger at 5 ms. The cluster is switched off (``SMMPlant(robot, cluster=False)``): the
lemniscate runs' 2500 rpm wheels store 25.9 N m s along the base ``z`` axis, which would couple the
axes gyroscopically (nutation) instead of giving one cycle per axis. Metrics: per axis, half the
peak-to-peak excursion (amplitude), its centre (offset) and the period of the last ``cycles``
cycles against the closed form.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from smm_dynamics.actuators.schmitt_trigger import SchmittTrigger, rigid_axis_limit_cycle
from smm_dynamics.actuators.thrusters import allocate, antonello_thrusters
from smm_dynamics.control.computed_torque import Actuation, coordinated_control, quaternion_error, quaternion_multiply
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.result import Result
from smm_dynamics.sim.engine import RunOptions, run
from smm_dynamics.sim.plants.smm import SMMInput, SMMPlant

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["STATION", "composite_inertia", "couples", "run_station_keeping", "scenario"]

#: Parameters of ``antonello2019-station-keeping`` (readings in the module docstring).
STATION: dict[str, Any] = {
    "duration": 40.0,  # [s]
    "dt": 0.005,  # integration step = trigger sampling period [s]
    "jet_thrust": 5.0,  # thrust of an open valve [N] (Table 2)
    "lead": 1.0,  # tau of s = 2 q + tau omega [s]
    "on_threshold": 0.010,  # e_on [rad]
    "off_threshold": 0.008,  # e_off [rad]
    "on_delay": 0.1,  # valve opening delay [s]
    "off_delay": 0.1,  # valve closing delay [s]
    "initial_attitude": [0.0, 0.0, 0.0],  # start attitude error along the principal axes [rad]
    "initial_rate": [0.004, 0.003, 0.003],  # start base rate along the principal axes [rad/s]
    "theta0": [0.0, math.pi / 6, -math.pi / 3, 0.0, 0.0, 0.0],  # held arm configuration [rad]
    "base_position": [0.5, 0.5, 0.5],  # [m]
    "arm_bandwidth": 4.0,  # K_p = omega^2, K_d = 2 omega of the arm hold [rad/s]
    "cycles": 2,  # cycles measured at the end of the run
}


def couples(thrust: float, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Jet thrusts of the force-free couples about given axes, scaled so the largest jet gives ``thrust``.

    Args:
        thrust: Thrust of an open valve of the twelve-jet layout (:func:`antonello_thrusters`) [N], > 0.
        axes: Unit axes ``p_i`` as columns, base axes, (3, 3).

    Returns:
        ``(plus (3, m), minus (3, m), torque (3,))``: row ``i`` of ``plus`` / ``minus`` the thrusts
        [N] of the couple ``+U_i p_i`` / ``-U_i p_i`` (LP of Antonello et al., Eqs. 36-39 at 1 N m,
        scaled by the same factor for both signs), and ``U_i`` [N m].
    """
    thrusters = antonello_thrusters(max_thrust=100.0)  # bounds that do not bind at 1 N m
    plus, minus, U = [], [], []
    for i in range(3):
        w = np.concatenate([np.zeros(3), axes[:, i]])
        sp = allocate(thrusters, w, on_infeasible="raise").sigma
        sm = allocate(thrusters, -w, on_infeasible="raise").sigma
        k = thrust / max(float(sp.max()), float(sm.max()))
        plus.append(k * sp)
        minus.append(k * sm)
        U.append(k)
    return np.array(plus), np.array(minus), np.array(U)


def _check(p: dict[str, Any]) -> None:
    for key in ("duration", "dt", "jet_thrust", "lead", "on_threshold", "arm_bandwidth"):
        x = p[key]
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x <= 0:
            raise InvalidParameter(key, x, "must be a finite number > 0")
    for key in ("off_threshold", "on_delay", "off_delay"):
        x = p[key]
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0:
            raise InvalidParameter(key, x, "must be a finite number >= 0")
    if not 0 < p["dt"] <= 0.01:
        raise InvalidParameter("dt", p["dt"], "must be in (0, 0.01] s")
    for key, n in (("initial_attitude", 3), ("initial_rate", 3), ("theta0", 6), ("base_position", 3)):
        a = np.asarray(p[key], dtype=float)
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise InvalidParameter(key, p[key], f"must be {n} finite numbers")
    c = p["cycles"]
    if isinstance(c, bool) or not isinstance(c, int) or c < 1:
        raise InvalidParameter("cycles", c, "must be an integer >= 1")


class _Hold:
    """Sampled controller: trigger on ``2 q + lead omega`` per axis, jets' couples, arm held by computed torque."""

    def __init__(self, robot: SpaceManipulator, q0: np.ndarray, p: dict[str, Any]) -> None:
        self.robot, self.q_d, self.th0 = robot, q0[3:7].copy(), q0[7:].copy()
        self.lead = float(p["lead"])
        self.trigger = SchmittTrigger(
            float(p["on_threshold"]), float(p["off_threshold"]), on_delay=float(p["on_delay"]),
            off_delay=float(p["off_delay"]), period=float(p["dt"]), n=3,
        )  # fmt: skip
        self.thrusters = antonello_thrusters(max_thrust=float(p["jet_thrust"]))
        self.inertia, self.axes = np.linalg.eigh(composite_inertia(robot, q0))  # principal J_i, p_i (base axes)
        self.plus, self.minus, self.torque = couples(float(p["jet_thrust"]), self.axes)
        w = float(p["arm_bandwidth"])
        self.kp, self.kd = w * w, 2 * w
        self.data = robot.create_data()

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> SMMInput:
        e = quaternion_error(q[3:7], self.q_d)
        s = self.axes.T @ (2 * e[:3] + self.lead * v[3:6])  # along the principal axes
        y = self.trigger.update(s, t)  # y_i = +1: torque -U_i e_i (the axis obeys J theta'' = -U y)
        sigma = np.clip(y, 0, None) @ self.minus + np.clip(-y, 0, None) @ self.plus
        wrench = self.thrusters.wrench(sigma)
        th_star = self.kp * (self.th0 - q[7:]) - self.kd * v[6:]
        act = Actuation(given_wrench=wrench)
        out = coordinated_control(self.robot, q, v, th_star, None, actuation=act, data=self.data)
        info = {"switching": s, "trigger": y, "thrust": sigma, "base_wrench": wrench}
        return SMMInput(out.tau_arm, np.zeros(0), np.zeros(0), wrench, info)


def composite_inertia(robot: SpaceManipulator, q: np.ndarray) -> np.ndarray:
    """Rotational inertia of the whole SMM about its centre of mass, base axes [kg m^2], (3, 3) (arm locked)."""
    data = robot.create_data()
    pin.ccrba(robot.model, data, q, np.zeros(robot.nv))
    R = robot.base_rotation(q)
    return R.T @ data.Ig.inertia @ R


def run_station_keeping(p: dict[str, Any], name: str = "") -> Result:
    """Run ``antonello2019-station-keeping`` from its parameter dict (see :data:`STATION`)."""
    from smm_dynamics.model.loader import load

    _check(p)
    robot = load("antonello2019_smm")
    q_ref = robot.configuration(base_position=p["base_position"], arm=p["theta0"])
    plant = SMMPlant(robot, cluster=False)
    ctrl = _Hold(robot, q_ref, p)
    q0 = q_ref.copy()
    rv = ctrl.axes @ np.asarray(p["initial_attitude"], dtype=float)  # rotation vector, base axes
    q0[3:7] = quaternion_multiply(q_ref[3:7], pin.Quaternion(pin.exp3(rv)).coeffs())
    data = robot.create_data()

    def observe(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: SMMInput) -> dict[str, Any]:
        e = quaternion_error(q[3:7], q_ref[3:7])
        pin.centerOfMass(robot.model, data, q, v)
        h = pin.computeCentroidalMomentum(robot.model, data, q, v)
        return {**u.info, "attitude_error": ctrl.axes.T @ (2 * e[:3]), "omega": v[3:6], "com": data.com[0].copy(),
                "com_velocity": data.vcom[0].copy(), "linear_momentum": h.linear.copy(),
                "joint_error": q[7:] - q_ref[7:]}  # fmt: skip

    v0 = np.zeros(robot.nv)
    v0[3:6] = ctrl.axes @ np.asarray(p["initial_rate"], dtype=float)
    tr = run(plant, q0, v0, None, duration=float(p["duration"]), dt=float(p["dt"]),
             controller=ctrl, options=RunOptions(observe=observe, stop_on=()))  # fmt: skip
    result = Result(tr.t, {"q": tr.q, "v": tr.v, **tr.outputs}, name=name, kind="antonello2019_station",
                    parameters={"scenario": dict(p)})  # fmt: skip
    alpha = ctrl.torque / ctrl.inertia
    result.metrics.update(_metrics(result, alpha, p))
    return result


def _metrics(r: Result, alpha: np.ndarray, p: dict[str, Any]) -> dict[str, Any]:
    """Per-axis limit cycle of the last ``p["cycles"]`` cycles against the closed form."""
    t, y, th = r.t, r["trigger"], r["attitude_error"]
    out: dict[str, Any] = {"alpha_rad_s2": alpha.tolist(), "amplitude_mrad": [], "offset_mrad": [], "period_s": [],
                           "closed_amplitude_mrad": [], "closed_period_s": [], "firings_last_10s": []}  # fmt: skip
    k = int(p["cycles"])
    for i in range(3):
        onset = t[1:][(y[1:, i] > 0) & (y[:-1, i] <= 0)]  # the negative-torque jets open
        late = t >= t[-1] - 10.0
        out["firings_last_10s"].append(int(np.count_nonzero(np.abs(np.diff(y[late, i])) > 0)))
        if onset.size > k:
            w = t >= onset[-k - 1]
            out["period_s"].append(float(np.mean(np.diff(onset[-k - 1 :]))))
            hi, lo = float(th[w, i].max()), float(th[w, i].min())
            out["amplitude_mrad"].append(500 * (hi - lo))  # half the peak-to-peak excursion
            out["offset_mrad"].append(500 * (hi + lo))  # centre of the cycle (0: symmetric)
        else:
            out["period_s"].append(float("nan"))
            out["amplitude_mrad"].append(1e3 * float(np.abs(th[late, i]).max()))
            out["offset_mrad"].append(float("nan"))
        try:
            args = [float(p[k]) for k in ("lead", "on_threshold", "off_threshold", "on_delay", "off_delay")]
            c = rigid_axis_limit_cycle(float(alpha[i]), *args)
        except InvalidParameter:
            c = None
        out["closed_amplitude_mrad"].append(float("nan") if c is None else 1e3 * c.amplitude)
        out["closed_period_s"].append(float("nan") if c is None else c.period)
    com, P = r["com"], r["linear_momentum"]
    out["linear_momentum_drift_Ns"] = float(np.linalg.norm(P - P[0], axis=1).max())
    # the CoM moves uniformly with the initial momentum (force-free couples)
    out["com_deviation_m"] = float(np.linalg.norm(com - com[0] - np.outer(t, r["com_velocity"][0]), axis=1).max())
    out["joint_error_max_rad"] = float(np.abs(r["joint_error"]).max())
    out["total_impulse_Ns"] = float(r["thrust"][:-1].sum() * (t[1] - t[0]))
    return out


def scenario() -> Any:
    """The registry entry ``antonello2019-station-keeping``."""
    from smm_dynamics.scenarios import Scenario

    return Scenario(
        name="antonello2019-station-keeping",
        description="attitude held by jets through a delayed Schmitt trigger: the limit cycle of Sec. VII",
        source="Antonello, Valverde and Tsiotras (2019), Sec. VII (limit cycle of the on-off Schmitt trigger)",
        defaults=dict(STATION),
        runner=run_station_keeping,
    )
