"""Antonello, Valverde and Tsiotras (2019), Sec. VII: lemniscate tracking with base actuation modes.

Model ``antonello2019_smm`` (Tables 1-3; readings in ``docs/actuators.md``). The end effector
tracks, with a constant orientation, the curve as printed (``curve="circle"``):
``x = r (1 + cos(zeta t + th)) + x0, y = r sin(zeta t + th) + y0, z = z0``, a circle of radius ``r``
that Antonello et al. call a lemniscate, or (``curve="lemniscate"``) the lemniscate of Gerono with
``y = r sin(zeta t + th) cos(zeta t + th) + y0`` (:func:`lemniscate`). The joint reference
``theta_d`` is inverse kinematics (Eq. 45) for the actual base pose at every control step
(``ik="online"``, :func:`online_reference`), or for the nominal base pose on a 20 ms grid
differentiated by a cubic spline (``ik="offline"``); the arm runs the computed-torque law (Eq. 47) on
the coupled floating-base model (:mod:`smm_dynamics.control.computed_torque`). The VSCMG weights of
Eq. 59 default to the squared Table 2 limits (:func:`vscmg_weights`).

Base modes (Sec. VI): ``uncontrolled``; ``vscmg``, ``cmg``, ``rw`` (attitude by the VSCMG cluster,
weighted pseudoinverse Eqs. 57-60, Table 2 limits, base free to translate); ``thrusters``
(attitude and station keeping by the twelve jets, LP allocation Eqs. 36-39, PWM 50 ms / 15 ms /
5 ms); ``vscmg-thrusters`` (wheels for the attitude, jets for the force with ``H_t sigma = 0``).

Integration: the engine (:func:`smm_dynamics.sim.engine.run`, RKMK) at 5 ms (the PWM resolution)
on the coupled plant :class:`~smm_dynamics.sim.plants.SMMPlant`: the cluster's couple on the base
is evaluated at every RK4 stage in every mode (the wheels spin at 2500 rpm even when idle), gimbal
and wheel states are integrated with the multibody. The controller (:class:`_Lemniscate`) is
sampled every step with a zero-order hold; the arm torques use the wrench the actuators apply at
the sample, so with the offline reference the joint error obeys Eq. 48 up to the hold (online,
``theta_d`` moves with the base and the end-effector error is ``J_m e`` to first order).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline
from scipy.linalg.lapack import dgesv

from smm_dynamics.actuators.reaction_wheels import ReactionWheelArray
from smm_dynamics.actuators.thrusters import PulseWidthModulator, antonello_thrusters
from smm_dynamics.actuators.warm_start import WarmAllocator
from smm_dynamics.cmg.steering.weighted_vscmg import WeightedVSCMG
from smm_dynamics.cmg.vscmg import VSCMGCluster
from smm_dynamics.control.computed_torque import (
    Actuation,
    BaseController,
    _base_inertia,
    _coordinated,
    _error_vector,
    actuated_rows,
    solve_square,
)
from smm_dynamics.exceptions import InvalidParameter, SMMError
from smm_dynamics.result import Result
from smm_dynamics.sim.engine import RunOptions, run
from smm_dynamics.sim.plants.devices import native_kernel
from smm_dynamics.sim.plants.smm import SMMInput, SMMPlant

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "BASE",
    "CURVES",
    "IK_MODES",
    "MODES",
    "inverse_kinematics",
    "lemniscate",
    "online_reference",
    "run_antonello",
    "scenarios",
    "vscmg_weights",
    "wheel_array",
]

MODES = ("uncontrolled", "vscmg", "cmg", "rw", "thrusters", "vscmg-thrusters")

#: Parameters shared by the Antonello et al. 2019 scenarios (Sec. VII, Table 2).
BASE: dict[str, Any] = {
    "mode": "thrusters",
    "duration": 4 * math.pi,  # one loop at zeta = 0.5 rad/s [s]
    "r": 0.25,  # [m]
    "zeta": 0.5,  # [rad/s]
    "theta_in": 0.1,  # [rad]
    "origin": [1.25, 0.5, 2.25],  # P_0/F [m]
    "theta0": [0.0, math.pi / 6, -math.pi / 3, 0.0, 0.0, 0.0],  # IK seed (and start if not on curve)
    "start_on_curve": True,  # start at the IK solution of the first curve point
    "base_position": [0.5, 0.5, 0.5],  # [m]
    "arm_bandwidth": 4.0,  # omega of K_p = omega^2, K_d = 2 omega [rad/s]
    "k_attitude": 50.0,  # K21 [N m]: k/2 = I omega_n^2, omega_n = 1.4 rad/s for I = 13 kg m^2
    "k_rate": 30.0,  # K22 [N m s]: damping ratio 0.8 for I = 13 kg m^2
    "k_position": 240.0,  # K11 [N/m]: m omega_n^2, omega_n = 1.41 rad/s for m = 120 kg
    "k_velocity": 340.0,  # K12 [N s/m]: 2 m omega_n (critical damping)
    "max_thrust": 5.0,  # [N]
    "pwm_period": 0.05,  # [s]
    "pwm_min_pulse": 0.015,  # [s]
    "pwm_resolution": 0.005,  # [s]
    "dt": 0.005,  # integration and control step [s]
    "alpha": None,  # VSCMG weights (Eq. 59); None: max_gimbal_rate^2 (see vscmg_weights)
    "beta": None,  # None: max_wheel_acceleration^2
    "ik": "online",  # joint reference: IK for the actual base pose every step, or "offline" (nominal base)
    "curve": "circle",  # the curve as printed; "lemniscate": the figure-eight of Gerono
    "max_gimbal_rate": math.radians(25.0),  # [rad/s]
    "max_wheel_speed": 4000 * math.pi / 30,  # [rad/s]
    "max_wheel_acceleration": 700 * math.pi / 30,  # [rad/s^2]
    "wheel_viscous": 0.0,  # bearing friction b [N m s/rad] (not printed by Antonello et al.: zero)
    "wheel_coulomb": 0.0,  # Coulomb friction c [N m] (not printed: zero)
    "wheel_stiction_band": 0.01,  # regularisation eps of the Coulomb sign [rad/s]
}


CURVES = ("circle", "lemniscate")
IK_MODES = ("online", "offline")


def lemniscate(t: np.ndarray, p: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Desired end-effector position, velocity, acceleration (world) [m, m/s, m/s^2], each (T, 3).

    With ``phi = zeta t + theta_in`` and ``P_0 = (x0, y0, z0)`` (``p["origin"]``):

    - ``p["curve"] == "circle"`` (as printed in Antonello et al., Sec. VII):
      ``x = r (1 + cos phi) + x0, y = r sin phi + y0, z = z0``;
    - ``"lemniscate"``, the lemniscate of Gerono with the same ``x`` and the same bounding width:
      ``x = r (1 + cos phi) + x0, y = r sin phi cos phi + y0, z = z0`` (a figure-eight, double
      point at ``(x0 + r, y0)``, ``(x - x0 - r)^4 = r^2 ((x - x0 - r)^2 - (y - y0)^2)``).

    Args:
        t: Times [s], (T,).
        p: Scenario parameters (``r``, ``zeta``, ``theta_in``, ``origin``, ``curve``).
    """
    t = np.asarray(t, dtype=float)
    r, z, th = float(p["r"]), float(p["zeta"]), float(p["theta_in"])
    o = np.asarray(p["origin"], dtype=float)
    ph = z * t + th
    c, s, zero = np.cos(ph), np.sin(ph), np.zeros_like(ph)
    if p.get("curve", "circle") == "lemniscate":  # y = (r / 2) sin 2 phi
        s2, c2 = np.sin(2 * ph), np.cos(2 * ph)
        y, yd, ydd = 0.5 * r * s2, r * z * c2, -2 * r * z * z * s2
    else:
        y, yd, ydd = r * s, r * z * c, -r * z * z * s
    pos = np.column_stack([r * (1 + c), y, zero]) + o
    vel = np.column_stack([-r * z * s, yd, zero])
    acc = np.column_stack([-r * z * z * c, ydd, zero])
    return pos, vel, acc


def inverse_kinematics(
    robot: SpaceManipulator,
    q: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray | None,
    *,
    tol: float = 1e-11,
    data: pin.Data | None = None,
) -> np.ndarray:
    """Newton inverse kinematics of the end-effector frame for a fixed base (Eq. 45).

    Args:
        robot: The SpaceManipulator.
        q: Start configuration (nq,); its base pose is kept.
        position: Desired end-effector position, world [m], (3,).
        rotation: Desired orientation (3, 3), world; None: position only.
        tol: Stop when the error norm is below this [m, rad].
        data: Optional work buffer of ``robot.model`` (one is created otherwise).

    Returns:
        The configuration (nq,); ``data`` then holds its placements and joint Jacobians
        (``pin.computeJointJacobians``), so ``pin.getFrameJacobian`` needs no further pass.

    Raises:
        SMMError: no convergence in 100 iterations.
    """
    model, fid = robot.model, robot.ee_frame_id
    data = robot.create_data() if data is None else data
    q = q.copy()
    arm = q[7:]  # a view: the Newton steps update q in place
    m = 3 if rotation is None else 6
    square = m == arm.size
    err = np.empty(m)
    for _ in range(100):
        pin.computeJointJacobians(model, data, q)  # one pass: placements and joint Jacobians
        M = pin.updateFramePlacement(model, data, fid)
        err[:3] = position - M.translation
        if rotation is not None:
            err[3:] = pin.log3(rotation @ M.rotation.T)
        if math.sqrt(err @ err) < tol:
            return q
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:m, 6:]
        dth = None
        if square:  # pose IK: a square Newton step, |det J| > 1e-9 from the LU (product in LAPACK's order)
            lu, _, dth, info = dgesv(J, err)
            if info != 0 or abs(math.prod(lu.diagonal().tolist())) <= 1e-9:
                dth = None
        if dth is None:
            dth = np.linalg.lstsq(J, err, rcond=None)[0]
        if max(map(abs, dth.tolist())) > 0.3:  # clip only a long step (the same bits: clip is exact)
            dth = dth.clip(-0.3, 0.3)
        arm += dth
    raise SMMError(f"inverse kinematics did not converge (error {np.linalg.norm(err):.3g})")


def online_reference(
    robot: SpaceManipulator,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    base_acceleration: np.ndarray,
    seed: np.ndarray,
    target: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint reference relative to the actual base pose and twist (Eq. 45 read online).

    ``theta_d`` is the pose IK of ``(x_d, R_d)`` with the base where it is (``q[:7]``), Newton from
    ``seed``; with ``J = [J_B J_m]`` the end-effector frame Jacobian (world-aligned, 6 x nv),
    ``theta_d' = J_m^-1 (xi_d' - J_B v_B)`` and
    ``theta_d'' = J_m^-1 (xi_d'' - a_0 - J_B a_B)``, ``a_0`` the end effector's classical
    acceleration at ``(v_B, theta_d')`` with zero ``v'``. The desired orientation is constant
    (zero angular rate and acceleration).

    Args:
        robot: The SpaceManipulator.
        data: Work buffer of ``robot.model``.
        q: Actual configuration (nq,).
        v: Actual velocity (nv,), base block in base axes.
        base_acceleration: Estimate of the base's spatial acceleration, base axes (6,) [m/s^2, rad/s^2].
        seed: Joint angles to start the Newton iteration from [rad], (n_arm,).
        target: ``(x_d, xdot_d, xddot_d, R_d)``: position, velocity, acceleration (world) [m, m/s,
            m/s^2], (3,) each, and orientation (3, 3).

    Returns:
        ``(theta_d, theta_dot_d, theta_ddot_d)`` [rad, rad/s, rad/s^2], (n_arm,) each.
    """
    x_d, xd_d, xdd_d, R_d = target
    z = np.zeros(3)
    xi = (np.concatenate([xd_d, z]), np.concatenate([xdd_d, z]))
    return _online_reference(robot, data, q, v, base_acceleration, seed, (x_d, xi[0], xi[1], R_d))


def _online_reference(
    robot: SpaceManipulator,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    base_acceleration: np.ndarray,
    seed: np.ndarray,
    target: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`online_reference` with the target's rates as end-effector twists ``(x_d, xi_d', xi_d'', R_d)``.

    ``xi_d' = [xdot_d, 0]`` and ``xi_d'' = [xddot_d, 0]`` (world-aligned, (6,) each: constant
    orientation), tabulated once per run by the controller.
    """
    x_d, xi_d, xi_dd, R_d = target
    qd = q.copy()
    qd[7:] = seed
    qd = inverse_kinematics(robot, qd, x_d, R_d, tol=1e-10, data=data)
    model, fid = robot.model, robot.ee_frame_id
    J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)  # at qd, left in data by the IK
    Jb, Jm = J[:, :6], J[:, 6:]
    thd = solve_square(Jm, xi_d - Jb @ v[:6], "J_m", qd)
    vd = np.concatenate([v[:6], thd])
    pin.forwardKinematics(model, data, qd, vd, np.zeros(robot.nv))
    a0 = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
    thdd = solve_square(Jm, xi_dd - a0 - Jb @ base_acceleration, "J_m", qd)
    return qd[7:], thd, thdd


def _reference(
    robot: SpaceManipulator, q0: np.ndarray, p: dict[str, Any]
) -> tuple[CubicSpline | None, np.ndarray, np.ndarray]:
    """Cubic spline of the offline ``theta_d(t)`` (nominal base), the start configuration, the EE orientation.

    With ``p["ik"] == "online"`` the spline is not needed (``None``): only the first curve point is solved.
    """
    grid = np.arange(0.0, float(p["duration"]) + 0.04 + 1e-9, 0.02)
    if p["ik"] == "online":
        grid = grid[:1]
    pos, _, _ = lemniscate(grid, p)
    q = inverse_kinematics(robot, q0, pos[0], None)  # from Antonello et al.'s theta0: same elbow branch
    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, q)
    R0 = data.oMf[robot.ee_frame_id].rotation.copy()
    thetas = []
    for x in pos:
        q = inverse_kinematics(robot, q, x, R0)
        thetas.append(q[7:].copy())
    spline = CubicSpline(grid, np.array(thetas), axis=0) if grid.size > 1 else None
    start = q0.copy()
    if p["start_on_curve"]:
        start[7:] = thetas[0]
    return spline, start, R0


def wheel_array(cluster: VSCMGCluster, p: dict[str, Any]) -> ReactionWheelArray:
    """The cluster's rotors as a :class:`~smm_dynamics.actuators.ReactionWheelArray` with the scenario's limits.

    Spin axes at zero gimbal angle (base axes), spin inertia ``I_ws`` of the cluster, motor torque
    limit ``I_ws Omega_dot_max`` and speed limit ``Omega_max`` (Table 2), bearing friction
    ``wheel_viscous``, ``wheel_coulomb``, ``wheel_stiction_band`` (zero friction by default:
    Antonello et al. print none). The plant takes its friction (relative to the gimbal, so valid at
    any gimbal angle); the steering takes its motor limits.
    """
    Iws = np.asarray(cluster.wheel_spin_inertia, dtype=float)
    return ReactionWheelArray(
        np.asarray(cluster.spin_axes0, dtype=float), Iws, Iws * float(p["max_wheel_acceleration"]),
        float(p["max_wheel_speed"]), viscous=float(p["wheel_viscous"]), coulomb=float(p["wheel_coulomb"]),
        stiction_band=float(p["wheel_stiction_band"]),
    )  # fmt: skip


def vscmg_weights(p: dict[str, Any]) -> tuple[float, float]:
    """The weights ``(alpha, beta)`` of Eq. 59: given, or the squared Table 2 limits.

    ``W = diag(alpha 1, beta 1)`` in Eq. 58 gives the ``x`` of least ``x^T W^-1 x``; with
    ``alpha = gamma_dot_max^2`` and ``beta = Omega_dot_max^2`` that is the least sum of squares of
    each command as a fraction of its own limit (the dimensionless, unit-free choice), so gimbals
    and wheels share the torque in proportion to their authority (``h gamma_dot_max`` against
    ``I_ws Omega_dot_max``). ``alpha = beta = 1`` weighs rad/s against rad/s^2 and leaves the
    wheels about ``(I_ws / h)^2 = 1.5e-5`` of the work.
    """
    alpha = p["max_gimbal_rate"] ** 2 if p["alpha"] is None else float(p["alpha"])
    beta = p["max_wheel_acceleration"] ** 2 if p["beta"] is None else float(p["beta"])
    return float(alpha), float(beta)


_POSITIVE = ("r", "arm_bandwidth", "k_attitude", "k_rate", "k_position", "k_velocity", "max_thrust", "duration",
             "pwm_period", "pwm_min_pulse", "pwm_resolution", "max_gimbal_rate", "max_wheel_speed",
             "max_wheel_acceleration")  # fmt: skip


def _number(p: dict[str, Any], key: str) -> float:
    """``p[key]`` as a finite float, else :class:`InvalidParameter` naming the key."""
    try:
        x = float(p[key])
    except (TypeError, ValueError):
        raise InvalidParameter(key, p[key], "must be a number") from None
    if not math.isfinite(x):
        raise InvalidParameter(key, p[key], "must be finite")
    return x


def _check(p: dict[str, Any]) -> str:
    """Validate the scenario parameters once; returns the mode."""
    mode = str(p["mode"])
    if mode not in MODES:
        raise InvalidParameter("mode", mode, f"must be one of {', '.join(MODES)}")
    dt = _number(p, "dt")
    if not 0 < dt <= 0.01:
        raise InvalidParameter("dt", dt, "must be in (0, 0.01] s")
    for key, n in (("origin", 3), ("base_position", 3), ("theta0", 6)):
        if np.shape(p[key]) != (n,):
            raise InvalidParameter(key, p[key], f"must be a list of {n} numbers")
    for key in _POSITIVE:
        if not _number(p, key) > 0:
            raise InvalidParameter(key, p[key], "must be > 0")
    for key in ("zeta", "theta_in"):
        _number(p, key)
    for key in ("wheel_viscous", "wheel_coulomb"):
        if not _number(p, key) >= 0:
            raise InvalidParameter(key, p[key], "must be >= 0 (wheel bearing friction)")
    if not _number(p, "wheel_stiction_band") > 0:
        raise InvalidParameter("wheel_stiction_band", p["wheel_stiction_band"], "must be > 0 [rad/s]")
    for key, allowed in (("ik", IK_MODES), ("curve", CURVES)):
        if p[key] not in allowed:
            raise InvalidParameter(key, p[key], f"must be one of {', '.join(allowed)}")
    weights = [_number(p, k) for k in ("alpha", "beta") if p[k] is not None]
    if any(w < 0 for w in weights):
        raise InvalidParameter("alpha/beta", weights, "must be >= 0 (or None: the squared Table 2 limit)")
    if len(weights) == 2 and sum(weights) == 0:
        raise InvalidParameter("alpha", p["alpha"], "alpha and beta cannot both be zero")
    return mode


class _Lemniscate:
    """The sampled controller of one run: arm computed torque, base law, steering, LP + PWM.

    Called by the engine every ``dt`` (zero-order hold), its ``k``-th call at ``t = k dt`` (the
    curve and the offline joint reference are tabulated on that grid); returns the :class:`SMMInput` of the step. The
    gimbal rate servo reaches the steering law's rate at the end of the step with constant
    acceleration (``gamma_ddot = (gamma_dot_c - gamma_dot) / dt``); the arm torques use the wrench
    the actuators apply at the sample (devices' couple with that acceleration, PWM thrust).

    The state comes from the engine, which has checked it finite after every step, so the
    per-sample calls go to the checked-argument cores (:func:`_coordinated`,
    ``VSCMGCluster._control_matrices``, ``WeightedVSCMG._solve``), the same arithmetic as the
    public functions without their argument checks (tests/test_antonello.py compares the two).
    """

    def __init__(
        self,
        robot: SpaceManipulator,
        plant: SMMPlant,
        ref: tuple[CubicSpline | None, np.ndarray],
        q0: np.ndarray,
        p: dict,
    ) -> None:
        mode = str(p["mode"])
        self.robot, self.plant, self.dt = robot, plant, float(p["dt"])
        grid = np.arange(round(float(p["duration"]) / self.dt) + 1) * self.dt  # the control instants
        spline, self.R0 = ref
        self.online = p["ik"] == "online"
        self.ref = None if spline is None else (spline(grid), spline(grid, 1), spline(grid, 2))
        self.curve = lemniscate(grid, p)
        zero = np.zeros((grid.size, 3))
        # end-effector twist rates [xdot_d, 0], [xddot_d, 0] (constant orientation), one row per sample
        self.twists = (np.hstack([self.curve[1], zero]), np.hstack([self.curve[2], zero]))
        self.seed, self.a_base, self.ik_data = q0[7:].copy(), np.zeros(6), robot.create_data()
        self.wheels = mode in ("vscmg", "cmg", "rw", "vscmg-thrusters")
        self.jets = mode in ("thrusters", "vscmg-thrusters")
        w_ = float(p["arm_bandwidth"])
        self.kp, self.kd = w_ * w_, 2 * w_
        self.base = None
        if mode != "uncontrolled":
            self.base = BaseController(
                float(p["k_attitude"]),
                float(p["k_rate"]),
                float(p["k_position"]) if self.jets else None,
                float(p["k_velocity"]) if self.jets else None,
                orientation=q0[3:7].copy(),
                position=q0[:3].copy(),
            )
        self.actuation = Actuation(force=self.jets, torque=self.base is not None)
        self.rows = actuated_rows(self.base, self.actuation)
        _, Ib_mat, Ib_inv = _base_inertia(robot)
        self.inertia = (Ib_mat, Ib_inv)
        self.cluster: VSCMGCluster = robot.cmg
        alpha, beta = vscmg_weights(p)
        self.law = WeightedVSCMG(mode if mode in ("cmg", "rw") else "vscmg", alpha, beta)
        self.limits = (float(p["max_gimbal_rate"]), float(p["max_wheel_acceleration"]), float(p["max_wheel_speed"]))
        self.wheels_rw = wheel_array(self.cluster, p)
        self.thrusters = antonello_thrusters(max_thrust=float(p["max_thrust"]))
        self.allocator = WarmAllocator(self.thrusters)  # the LP of Eqs. 36-39, warm-started (exact)
        self.pwm = PulseWidthModulator(
            self.thrusters.max_thrust, float(p["pwm_period"]), float(p["pwm_min_pulse"]), float(p["pwm_resolution"])
        )
        self.per_period = max(1, round(float(p["pwm_period"]) / self.dt))
        self.k = 0
        self.data = robot.create_data()
        self.n = self.cluster.n
        self.zero_tau = np.zeros(robot.n_arm)
        self.kernel = native_kernel()  # the C kernel of Eqs. 51-53 if built (same bits as the Python loop)
        self.cm_consts = self.cluster._native_constants()

    def control_matrices(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(C, D, tau_gy)`` of Eqs. 51-53 at the device state ``x`` and base rate ``v[3:6]`` (base axes).

        The C kernel when built, else ``VSCMGCluster._control_matrices``: the same bits, and the
        same memory layout (``C``, ``D`` are transposes of (n, 3) arrays), so the products that
        follow take the same BLAS path.
        """
        k, n = self.kernel, self.n
        if k is not None:  # x, v: the engine's C-contiguous float64 state vectors
            Ct, Dt, tau_gy = np.empty((n, 3)), np.empty((n, 3)), np.empty(3)
            k.control_matrices(self.cm_consts, x, v, Ct, Dt, tau_gy)
            return Ct.T, Dt.T, tau_gy
        xl = x.tolist()
        return self.cluster._control_matrices(xl[:n], xl[2 * n :], v[3:6].tolist())

    def steering(self, x: np.ndarray, v: np.ndarray, torque: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Commanded gimbal rates and wheel accelerations for a base torque (Eqs. 57-60, Table 2 limits).

        Args:
            x: Device states ``[gamma, gamma_dot, Omega]`` [rad, rad/s, rad/s], (3 n,).
            v: Velocity (nv,); the base rate ``v[3:6]`` [rad/s], base axes.
            torque: Commanded torque on the base ``tau_c`` [N m], base axes, (3,).

        Returns:
            ``(gamma_dot_c, Omega_dot_c, realised)``: the commands and the torque on the base they
            realise by Eq. 52, ``-C gamma_dot_c - D Omega_dot_c - tau_gy`` [N m].
        """
        n = self.n
        Om = x[2 * n :].tolist()
        gd_max = self.limits[0]
        C, D, tau_gy = self.control_matrices(x, v)
        tau_ref = -torque - tau_gy  # Eq. 57: G x = -(tau_c + tau_gy)
        gd, od = self.law._solve(C, D, tau_ref)  # = law.step(...) on the same (C, D), computed once
        if max(map(abs, gd.tolist())) > gd_max:
            gd = gd.clip(-gd_max, gd_max)
        if max(map(abs, od.tolist())) > self.limits[1] or max(map(abs, Om)) >= self.limits[2]:  # else no limit binds
            Iws = self.wheels_rw.inertia
            od = self.wheels_rw.motor_torque(Iws * od, x[2 * n :]) / Iws  # torque and speed limits of the motors
        # (-C) gd - D od = (-C) gd + (-D) od exactly (negation commutes with rounding)
        self.wheel_torque, self.gimbal_torque = -D @ od, -C @ gd
        return gd, od, self.gimbal_torque + self.wheel_torque - tau_gy

    def reference(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(theta_d, theta_dot_d, theta_ddot_d)`` of the current sample: online IK or the offline table."""
        k = self.k
        if not self.online:
            return self.ref[0][k], self.ref[1][k], self.ref[2][k]
        target = (self.curve[0][k], self.twists[0][k], self.twists[1][k], self.R0)
        out = _online_reference(self.robot, self.ik_data, q, v, self.a_base, self.seed, target)
        th, thd, thdd = out
        self.seed = th + self.dt * (thd + 0.5 * self.dt * thdd)  # Taylor predictor: Newton converges in one step
        return out

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> SMMInput:
        n = self.n
        th_d, thd_d, thdd_d = self.reference(q, v)
        e, ed = th_d - q[7:], thd_d - v[6:]
        th_star = thdd_d + self.kd * ed + self.kp * e
        out = _coordinated(self.robot, q, v, th_star, self.base, self.rows, None, self.data, self.inertia)
        w_cmd = out.base_wrench
        if self.wheels:
            gd_c, od, realised = self.steering(x, v, w_cmd[3:])
        else:
            gd_c = od = np.zeros(n)
            realised = self.wheel_torque = self.gimbal_torque = np.zeros(3)
        if not self.jets:
            w_jet, sigma = np.zeros(6), np.zeros(self.thrusters.n)
        else:
            if self.k % self.per_period == 0:
                w_alloc = w_cmd.copy()
                if self.wheels:
                    w_alloc[3:] = 0.0  # H_t sigma = 0: the wheels do the attitude
                self.pwm.update(self.allocator(w_alloc).sigma, t)
            sigma = self.pwm.thrust(t)
            w_jet = self.thrusters.mapping @ sigma  # = thrusters.wrench(sigma): sigma is the PWM's (m,) output
        self.k += 1
        gdd = (gd_c - x[n : 2 * n]) / self.dt
        wrench, _ = self.plant.wrench(v, x, gdd, od, w_jet)
        tau_arm, a = out.retarget(self.robot, q, wrench, self.data)  # = computed_torque(..., base_wrench=wrench)
        self.a_base = a[:6]  # the base acceleration estimate of the next online IK sample
        info = {
            "theta_d": th_d, "joint_error": e, "tau_arm": tau_arm, "base_wrench": wrench, "base_command": w_cmd,
            "arm_reaction": out.arm_reaction, "gamma_dot_c": gd_c, "wheel_acceleration": od, "thrust": sigma,
            "steering_torque": realised, "wheel_torque": self.wheel_torque, "gimbal_torque": self.gimbal_torque,
        }  # fmt: skip
        return SMMInput(tau_arm, gdd, od, w_jet, info)


def run_antonello(p: dict[str, Any], name: str = "") -> Result:
    """Run one Antonello et al. 2019 scenario from its parameter dict (see :data:`BASE`) on the coupled SMM plant."""
    from smm_dynamics.model.loader import load

    _check(p)
    robot = load("antonello2019_smm")
    q0 = robot.configuration(base_position=p["base_position"], arm=p["theta0"])
    spline, q, R0 = _reference(robot, q0, p)
    rw = wheel_array(robot.cmg, p)
    friction = rw.friction_torque if np.any(rw.viscous) or np.any(rw.coulomb) else None
    plant = SMMPlant(robot, wheel_torque=friction)
    ctrl = _Lemniscate(robot, plant, (spline, R0), q, p)
    n = plant.n
    x0 = np.concatenate([np.zeros(2 * n), robot.cmg.wheel_speed])
    data, fid = robot.create_data(), robot.ee_frame_id
    x_des, xd_des, _ = lemniscate(np.arange(round(float(p["duration"]) / float(p["dt"])) + 1) * float(p["dt"]), p)
    dt = float(p["dt"])
    q0_base = q[3:7].copy()

    def observe(t: float, qq: np.ndarray, vv: np.ndarray, x: np.ndarray, u: SMMInput) -> dict[str, Any]:
        pin.forwardKinematics(robot.model, data, qq, vv)
        ee = pin.updateFramePlacement(robot.model, data, fid)  # the end-effector frame only
        ee_vel = pin.getFrameVelocity(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
        e0, e1, e2 = _error_vector(qq, q0_base).tolist()  # = quaternion_error(qq[3:7], q[3:7])[:3]
        att = 2 * math.asin(min(1.0, math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)))
        k = round(t / dt)
        return {
            **u.info, "ee_position": ee.translation.copy(), "ee_desired": x_des[k],
            "ee_velocity": ee_vel.copy(), "ee_velocity_desired": xd_des[k],
            "base_position_error": qq[:3] - q[:3], "base_attitude_error": att,
            "gamma": x[:n], "gamma_dot": x[n : 2 * n], "wheel_speed": x[2 * n :],
        }  # fmt: skip

    tr = run(plant, q, np.zeros(robot.nv), x0, duration=float(p["duration"]), dt=float(p["dt"]),
             controller=ctrl, options=RunOptions(observe=observe, stop_on=()))  # fmt: skip
    arrays = {"q": tr.q, "v": tr.v, **tr.outputs}
    result = Result(tr.t, arrays, name=name, kind="antonello2019", parameters={"scenario": dict(p)})
    result.metrics.update(_metrics(result, float(p["arm_bandwidth"])))
    return result


def _metrics(r: Result, omega: float) -> dict[str, Any]:
    impulse = float(r["thrust"][:-1].sum() * (r.t[1] - r.t[0]))  # thrust held over each step
    ee_err = np.linalg.norm(r["ee_position"] - r["ee_desired"], axis=1)
    v_err = np.linalg.norm(r["ee_velocity"] - r["ee_velocity_desired"], axis=1)
    wheel = np.linalg.norm(r["wheel_torque"], axis=1).sum()
    total = wheel + np.linalg.norm(r["gimbal_torque"], axis=1).sum()
    share = float(wheel / total) if total > 0 else 0.0  # |D Omega_dot| / (|C gamma_dot| + |D Omega_dot|), summed
    late = r.t >= 5.0 / omega  # after the CT transient (five time constants)
    return {
        "ee_error_max_m": float(ee_err.max()),
        "ee_error_max_after_transient_m": float(ee_err[late].max()) if late.any() else float("nan"),
        "ee_error_rms_m": float(np.sqrt(np.mean(ee_err**2))),
        "joint_error_max_rad": float(np.abs(r["joint_error"]).max()),
        "joint_error_max_after_transient_rad": float(np.abs(r["joint_error"][late]).max()) if late.any() else 0.0,
        "base_position_error_max_m": float(np.linalg.norm(r["base_position_error"], axis=1).max()),
        "base_attitude_error_max_deg": float(np.degrees(r["base_attitude_error"].max())),
        "total_impulse_Ns": impulse,
        "peak_gimbal_rate_rad_s": float(np.abs(r["gamma_dot"]).max()),
        "wheel_speed_range_rad_s": [float(r["wheel_speed"].min()), float(r["wheel_speed"].max())],
        "wheel_speed_change_max_rpm": float(np.abs(r["wheel_speed"] - r["wheel_speed"][0]).max() * 30 / math.pi),
        "wheel_torque_share": share,
        "ee_velocity_error_max_after_transient_m_s": float(v_err[late].max()) if late.any() else float("nan"),
    }


def scenarios() -> list[Any]:
    """The registry entries of this paper: one per base mode, and the trigger's limit cycle.

    The last is :func:`smm_dynamics.scenarios.antonello_station.scenario`.
    """
    from smm_dynamics.scenarios import Scenario
    from smm_dynamics.scenarios.antonello_station import scenario as station_keeping

    return [
        station_keeping(),
        *(
            Scenario(
                name=f"antonello2019-lemniscate-{mode}",
                description=f"six-DOF arm on a 120 kg satellite tracks the Antonello et al. 2019 curve; base: {mode}",
                source="Antonello, Valverde and Tsiotras (2019), Sec. VII, Figs. 5-10, Tables 1-3",
                defaults={**BASE, "mode": mode},
                runner=run_antonello,
            )
            for mode in MODES
        ),
    ]
