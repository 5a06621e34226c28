"""Berry et al. (2016), Sec. V-A: fall prevention with two parallel CMGs.

A person falls rigidly about a fixed point under one foot: an inverted pendulum with three
rotational degrees of freedom and inertia ``J_H = diag(J_Hu, J_Hv, J_Hw)`` about the pivot (Table I),
centre of mass at height ``h_H`` on the longitudinal body axis ``w``. Body axes ``(u, v, w) =
(x, y, z)``: anterior, left, longitudinal. Two CMGs with gimbal axes along ``w`` begin in the
anti-saturation singularity (both rotor momenta along ``-v``) while the reference moment on the
array ramps at 2800 N m/s to 100 N m along ``+v`` (the person feels ``-M``, which opposes the forward
fall), until the array saturates.

Plant (Berry et al. 2016, Sec. II, device mass lumped into the person): ``J_H omega_dot + omega x J_H omega =
tau_gravity - M`` with ``M = A gamma_dot + B gamma_ddot + d`` (Eqs. 1-2), the gimbal servo
``gamma_ddot = k_gd (gamma_dot_ref - gamma_dot)`` (Eq. 9), constant rotor speeds, and the gimbal motor
torque ``u`` of Eq. (3) and power ``p = gamma_dot u`` as outputs. Attitude is integrated in MRPs (the
Euler 3-2-3 angles of the paper are singular at the upright pose) and reported as Euler 3-2-3
angles. The controller runs at 500 Hz with zero-order hold; the engine's RK4 at 0.2 ms
(:func:`smm_dynamics.sim.engine.run`) stands in for ``ode45``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from smm_dynamics._checks import finite_array
from smm_dynamics.cmg.attitude import mrp_derivative, mrp_from_quaternion, mrp_shadow, mrp_to_matrix
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.measures import delta_sat, delta_uns
from smm_dynamics.cmg.satellite import control_samples
from smm_dynamics.cmg.steering.base import SteeringState
from smm_dynamics.cmg.steering.dsr import DSR, DSRParameters, GimbalInertia, StaticWeight
from smm_dynamics.cmg.steering.static_weight import StaticWeightParameters
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.result import Result
from smm_dynamics.sim.engine import RunOptions, run

__all__ = ["DEFAULTS", "euler323_from_matrix", "run_fall", "scenarios", "simulate_fall"]

GRAVITY = 9.81

#: Berry et al. 2016, Table I (simulation column) and Sec. V-A.
DEFAULTS: dict[str, Any] = {
    "n": 2,
    "rotor_speed": 1650.0,  # Omega [rad/s]
    "theta0_deg": [0.0, 5.0, 0.0],  # Euler 3-2-3 [deg]
    "omega0": [0.0, 0.0, 0.0],
    "J_Ws": 3.60e-3,
    "J_Ts": 3.60e-3,
    "J_Tt": 1.80e-3,
    "J_Tg": 1.8e-3,
    "u_max": 10.0,
    "p_max": 80.0,
    "J_H": [69.0, 69.0, 3.15],
    "m_H": 70.0,
    "h_H": 0.85,
    "k_gimbal": 500.0,
    "w_M": 100.0,
    "w_u": 10.0,
    "w_p": 1.0,
    "k_sat1": 1.0,
    "k_sat2": 2.0,
    "alpha": [-1.0, 1.0],
    "k_uns_tau": 5.0,
    "k_uns_delta": 1e4,
    "k_uns_gamma": 0.0,
    "sw_omega_eps": 2.0 * math.pi * 100.0,  # "omega_c = 100 Hz"
    "sw_eps_scale": 1e4,  # eps0 = exp(-1e4 delta_uns)
    "ramp_rate": 2800.0,  # [N m / s]
    "moment_max": 100.0,  # [N m]
    "gamma0": [-math.pi / 2, -math.pi / 2],  # anti-saturation w.r.t. +v (spin axes along -v)
    "duration": 0.6,
    "control_rate": 500.0,
    "dt": 2e-4,
}


def euler323_from_matrix(C: np.ndarray) -> np.ndarray:
    """Euler 3-2-3 angles ``[theta1, theta2, theta3]`` [rad] of ``C_NB = Rz(t1) Ry(t2) Rz(t3)``.

    Args:
        C: Rotation matrix body -> inertial, shape ``(3, 3)``.

    Returns:
        Angles [rad], shape ``(3,)``, with ``theta2`` in ``[0, pi]``.
    """
    t2 = math.acos(max(-1.0, min(1.0, float(C[2, 2]))))
    if abs(math.sin(t2)) < 1e-12:
        return np.array([math.atan2(float(C[1, 0]), float(C[0, 0])), t2, 0.0])
    t1 = math.atan2(float(C[1, 2]), float(C[0, 2]))
    t3 = math.atan2(float(C[2, 1]), -float(C[2, 0]))
    return np.array([t1, t2, t3])


def _matrix_from_euler323(t: np.ndarray) -> np.ndarray:
    def rz(a: float) -> np.ndarray:
        return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])

    def ry(a: float) -> np.ndarray:
        return np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])

    return rz(t[0]) @ ry(t[1]) @ rz(t[2])


def _quat_from_matrix(C: np.ndarray) -> np.ndarray:
    w = math.sqrt(max(0.0, 1.0 + C[0, 0] + C[1, 1] + C[2, 2])) / 2.0
    if w > 1e-6:
        return np.array(
            [(C[2, 1] - C[1, 2]) / (4 * w), (C[0, 2] - C[2, 0]) / (4 * w), (C[1, 0] - C[0, 1]) / (4 * w), w]
        )
    # Near 180 deg (not reached here): fall back on the largest diagonal element.
    i = int(np.argmax(np.diag(C)))
    j, k = (i + 1) % 3, (i + 2) % 3
    r = math.sqrt(max(0.0, 1.0 + C[i, i] - C[j, j] - C[k, k]))
    q = np.zeros(4)
    q[i] = r / 2
    q[j] = (C[j, i] + C[i, j]) / (2 * r)
    q[k] = (C[k, i] + C[i, k]) / (2 * r)
    q[3] = (C[k, j] - C[j, k]) / (2 * r)
    return q


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` for 3-vectors (``np.cross`` is slow on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class _FallPlant:
    """Person (inverted pendulum) plus the CMG array; gamma_ddot from the servo of Eq. (9).

    A plant of :mod:`smm_dynamics.sim.engine` (no Pinocchio model): ``x = [rho, omega, gamma,
    gamma_dot]``.
    """

    model = None

    def __init__(self, p: dict[str, Any], cluster: Cluster) -> None:
        self.cluster = cluster
        J_H = finite_array("J_H", p["J_H"], (3,))
        if np.any(J_H <= 0.0):
            raise InvalidParameter("J_H", J_H.tolist(), "principal inertias must be > 0 kg m^2")
        self.J = np.diag(J_H)
        self.J_inv = np.linalg.inv(self.J)
        self.mgh = float(p["m_H"]) * GRAVITY * float(p["h_H"])
        self.k = float(p["k_gimbal"])
        self.I = GimbalInertia(p["J_Ws"], p["J_Ts"], p["J_Tt"], p["J_Tg"])
        self.Om = cluster.h / self.I.J_Ws
        self.n = cluster.n
        self.nx = 6 + 2 * cluster.n

    def forces(self, x: np.ndarray, gdr: np.ndarray) -> dict[str, np.ndarray]:
        n = self.n
        rho, w = x[0:3], x[3:6]
        g, gd = x[6 : 6 + n], x[6 + n : 6 + 2 * n]
        I = self.I
        S = self.cluster.spin_axes(g)
        T = self.cluster.torque_axes(g)
        G = self.cluster.gimbal_axes
        w_s, w_t, w_g = w @ S, w @ T, w @ G
        gdd = self.k * (gdr - gd)
        A = S * ((I.J_Ts - I.J_Tt + I.J_Tg) * w_t) + T * ((I.J_Ts - I.J_Tt - I.J_Tg) * w_s + I.J_Ws * self.Om)
        d = I.J_Ws * (T @ (self.Om * w_g) - G @ (self.Om * w_t))
        M = A @ gd + I.J_Tg * (G @ gdd) + d
        # Gravity about the pivot: r_com = h_H w_hat, gravity along -z inertial.
        up_B = mrp_to_matrix(rho)[2, :]  # inertial z in body axes (row of C_NB)
        tau_g = self.mgh * np.array([up_B[1], -up_B[0], 0.0])  # w_hat x (-up_B)
        wd = self.J_inv @ (tau_g - M - _cross(w, self.J @ w))
        u = I.J_Tg * (wd @ G + gdd) - (I.J_Ts - I.J_Tt) * w_s * w_t - I.J_Ws * self.Om * w_t  # Eq. (3)
        return {"M": M, "d": d, "wd": wd, "gdd": gdd, "u": u, "p": gd * u}

    def rhs(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: tuple) -> tuple[np.ndarray, np.ndarray]:
        """Engine plant: ``(empty, x_dot)`` with the held ``u = (gamma_dot_ref, record)``."""
        n = self.n
        f = self.forces(x, u[0])
        return q, np.concatenate([mrp_derivative(x[0:3], x[3:6]), f["wd"], x[6 + n : 6 + 2 * n], f["gdd"]])

    def post_step(self, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """MRP shadow switch (``|rho| <= 1``)."""
        x = x.copy()
        x[0:3] = mrp_shadow(x[0:3])
        return q, v, x


def simulate_fall(law: DSR | StaticWeight, p: dict[str, Any], *, name: str = "") -> Result:
    """Run the fall scenario of Berry et al. 2016, Sec. V-A with a given allocation law.

    Args:
        law: :class:`~smm_dynamics.cmg.steering.dsr.DSR` or ``StaticWeight``.
        p: Parameters (see :data:`DEFAULTS`).
        name: Name stored in the result.

    Returns:
        Result with ``theta (T, 3)`` Euler 3-2-3 [rad], ``omega (T, 3)`` [rad/s], ``gamma``,
        ``gamma_dot``, ``gamma_dot_c`` (the held ``gamma_dot_ref``), ``u`` [N m], ``p`` [W] (each
        ``(T, N)``, plant values), ``u_pred``, ``p_pred`` (the law's prediction at each sample),
        ``M``, ``M_ref``, ``tau_ref`` ``(T, 3)`` [N m], ``delta_sat``, ``delta_uns`` ``(T,)``.
    """
    n = int(p["n"])
    J_Ws = float(p["J_Ws"])
    cluster = Cluster.parallel(n, h=J_Ws * float(p["rotor_speed"]), axis=(0.0, 0.0, 1.0))
    plant = _FallPlant(p, cluster)
    dt, rate, duration = (float(p[k]) for k in ("dt", "control_rate", "duration"))
    for key, v in (("dt", dt), ("control_rate", rate), ("duration", duration)):
        if not (math.isfinite(v) and v > 0.0):
            raise InvalidParameter(key, v, "must be finite and > 0")
    Tc = 1.0 / rate
    steps = round(Tc / dt)
    if steps < 1 or abs(Tc / dt - steps) > 1e-9 * max(1.0, Tc / dt):
        raise InvalidParameter("dt", dt, f"the control period 1/control_rate = {Tc} s must be a multiple of it")
    n_control = control_samples(duration, Tc)
    C0 = _matrix_from_euler323(np.radians(finite_array("theta0_deg", p["theta0_deg"], (3,))))
    x = np.concatenate(
        [
            mrp_from_quaternion(_quat_from_matrix(C0)),
            finite_array("omega0", p["omega0"], (3,)),
            finite_array("gamma0", p["gamma0"], (n,)),
            np.zeros(n),
        ]
    )
    law.reset()
    v_hat = np.array([0.0, 1.0, 0.0])
    held = [np.zeros(n)]  # the command of the last interval (the law sees the held command's forces)

    def controller(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        m_ref = min(float(p["ramp_rate"]) * t, float(p["moment_max"])) * v_hat
        f = plant.forces(x, held[0])  # measured parasitic moment and body acceleration (held command)
        tau_ref = m_ref - f["d"]
        g = x[6 : 6 + n]
        out = law.step(cluster, g, tau_ref, t, SteeringState(x[6 + n :], x[3:6], f["wd"]))
        gdr = out.rates
        held[0] = gdr
        info = {
            "M_ref": m_ref,
            "tau_ref": tau_ref,
            "u_pred": out.diagnostics["u"],
            "p_pred": out.diagnostics["p"],
            "delta_sat": float(delta_sat(cluster, g, tau_ref)),
            "delta_uns": float(delta_uns(cluster, g, tau_ref)),
        }
        return gdr, info

    def observe(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: tuple) -> dict[str, Any]:
        gdr, info = u
        f = plant.forces(x, gdr)
        return {
            "theta": euler323_from_matrix(mrp_to_matrix(x[0:3])), "omega": x[3:6], "gamma": x[6 : 6 + n],
            "gamma_dot": x[6 + n :], "gamma_dot_c": gdr, "u": f["u"], "p": f["p"], "M": f["M"], **info,
        }  # fmt: skip

    tr = run(plant, None, None, x, duration=n_control * Tc, dt=dt, controller=controller, control_period=Tc,
             options=RunOptions(control_at_end=False, observe=observe, stop_on=()))  # fmt: skip
    rec = tr.outputs
    T = tr.t.size
    t_arr = np.arange(T) * dt
    return Result(
        t_arr,
        rec,
        _fall_metrics(t_arr, rec, p),
        name=name,
        kind="cmg_fall",
        parameters=dict(p),
    )


def _fall_metrics(t: np.ndarray, rec: dict[str, np.ndarray], p: dict[str, Any]) -> dict[str, Any]:
    """Escape delay, tracking error, motor peaks and lean angle of one fall run."""
    m_v = rec["M"][:, 1]
    ref_v = rec["M_ref"][:, 1]
    # Escape delay: first time the produced fall-axis moment reaches half the reference.
    ok = np.flatnonzero((ref_v > 0) & (m_v >= 0.5 * ref_v))
    delay = float(t[ok[0]]) if ok.size else float("nan")
    err = np.linalg.norm(rec["M"] - rec["M_ref"], axis=1)
    sat = np.flatnonzero(rec["delta_sat"] < 1e-2)
    t_sat = float(t[sat[0]]) if sat.size else float("nan")
    theta2 = np.degrees(rec["theta"][:, 1])
    return {
        "escape_delay_s": delay,
        "moment_error_integral_Nms": float(np.trapezoid(err, t)),
        "peak_motor_torque_Nm": float(np.max(np.abs(rec["u"]))),
        "peak_motor_power_W": float(np.max(np.abs(rec["p"]))),
        "peak_predicted_torque_Nm": float(np.max(np.abs(rec["u_pred"]))),
        "peak_predicted_power_W": float(np.max(np.abs(rec["p_pred"]))),
        "u_max_Nm": float(p["u_max"]),
        "p_max_W": float(p["p_max"]),
        "peak_gimbal_rate_rad_s": float(np.max(np.abs(rec["gamma_dot"]))),
        "time_saturation_s": t_sat,
        "peak_lean_deg": float(np.max(theta2)),
        "final_lean_deg": float(theta2[-1]),
    }


def run_fall(law_name: str, p: dict[str, Any], *, name: str = "") -> Result:
    """Build the DSR (``"dsr"``) or static-weight (``"sw"``) law from ``p`` and run the scenario."""
    inertia = GimbalInertia(p["J_Ws"], p["J_Ts"], p["J_Tt"], p["J_Tg"])
    common = {
        "k_gimbal": p["k_gimbal"],
        "w_M": p["w_M"],
        "w_u": p["w_u"],
        "w_p": p["w_p"],
        "u_max": p["u_max"],
        "p_max": p["p_max"],
    }
    law: DSR | StaticWeight
    if law_name == "dsr":
        dsr = DSRParameters(
            **common,
            k_sat1=p["k_sat1"],
            k_sat2=p["k_sat2"],
            alpha=p["alpha"],
            k_uns_tau=p["k_uns_tau"],
            k_uns_delta=p["k_uns_delta"],
            k_uns_gamma=p["k_uns_gamma"],
        )
        law = DSR(inertia, dsr)
    else:
        sw = StaticWeightParameters(**common, omega_eps=p["sw_omega_eps"], eps_scale=p["sw_eps_scale"])
        law = StaticWeight(inertia, sw)
    return simulate_fall(law, p, name=name)


_LAWS = {
    "dsr": "DSR allocation",
    "sw": "static-weight allocation with Wie's weight modulation (Eq. 20)",
}


def _runner(law_name: str) -> Any:
    def runner(p: dict[str, Any], name: str) -> Result:
        return run_fall(law_name, p, name=name)

    return runner


def scenarios() -> list[Any]:
    """The registry entries of this paper."""
    from smm_dynamics.scenarios import Scenario

    return [
        Scenario(
            name=f"berry2016-fall-{law}",
            description=f"fall prevention, two parallel CMGs from anti-saturation; {what}",
            source="Berry et al. 2016 (Berry et al. 2016) Sec. V-A, Table I, Fig. 5",
            defaults=dict(DEFAULTS),
            runner=_runner(law),
        )
        for law, what in _LAWS.items()
    ]
