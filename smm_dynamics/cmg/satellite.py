"""Rigid satellite with an array of single-gimbal CMGs: full equations of motion (Valk et al. 2018).

State (all body-axes quantities in the body frame B, angles in radians):

- ``rho`` (3): MRPs of B w.r.t. the inertial frame N (shadow switch at ``|rho| > 1``),
- ``omega`` (3): angular velocity of B w.r.t. N, in B axes [rad/s],
- ``gamma`` (n): gimbal angles [rad], ``gamma_dot`` (n) [rad/s],
- ``Omega`` (n): flywheel spin rates relative to their gimbal frames [rad/s].

Equations of motion (Valk et al. 2018, Eqs. 6-10, after Schaub et al.). The PDF text of Eq. (6) reads
``acc = Phi^-1 [M_ext; M_g; M_h] + [-M_omega - omega x J_S omega; M_gamma; M_Omega]``; the reading
consistent with Eq. (11) and with a direct Newton-Euler derivation (we re-derived it; see
``docs/scenarios.md``) is that *both* brackets sit inside ``Phi^-1``::

    Phi [omega_dot; gamma_ddot; Omega_dot]
        = [M_ext - M_omega - omega x (J_S omega);  M_g + M_gamma;  M_h + M_Omega]

    Phi = [[J_S,        J_Tg G,   J_Wh H ],
           [J_Tg G^T,   J_Tg I,   0      ],
           [J_Wh H^T,   0,        J_Wh I ]]

with ``J_S = J_B + J_Tf F F^T + J_Tg G G^T + J_Th H H^T`` and M_omega, M_gamma, M_Omega of
Eqs. (8)-(10). ``Phi`` is solved exactly through its Schur complement: the 3x3 system
``(J_S - J_Tg G G^T - J_Wh H H^T) omega_dot = b_w - G b_g - H b_h`` followed by back-substitution.

The motor torques come from the continuous-time gimbal-rate servo of Eqs. (56)-(58), which imposes
``gamma_ddot = k_gd (gamma_dot_c - gamma_dot)`` (Eq. 16) and ``Omega_dot = k_W (Omega_c - Omega)``.
The steering law runs at ``1 / control_period`` (100 Hz) with a zero-order hold on
``gamma_dot_c``; the state is integrated by the engine's fixed-step RK4 (1 ms,
:func:`smm_dynamics.sim.engine.run` on :class:`~smm_dynamics.sim.plants.satellite.SatellitePlant`).

The internal moment is ``M_int = M_omega + J_Tg G gamma_ddot + J_Wh H Omega_dot`` (Eq. 11): the
moment acting on the array, so the body feels ``M_ext - M_int``. The steering reference is
``tau_ref = M_int,ref - M_d`` (Eq. 15) with ``M_d = (F diag(J_Wh Omega) G^T - G diag(J_Wh Omega)
F^T) omega`` (Eq. 14 with the measured wheel momenta in place of the constant ``mu``).

The right-hand side (:class:`~smm_dynamics.cmg.servo.LoopDynamics`) is written with plain Python
floats: for n = 4 it is several times faster than small numpy operations, which matters for the
< 1 s goal of the 6 s scenario.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from smm_dynamics._checks import finite_array, numbers, positive
from smm_dynamics.cmg import measures as ms
from smm_dynamics.cmg.attitude import reference_moment
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.plant import SatelliteParameters, StationKeeping, initial_body_rate, total_momentum_inertial
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.result import Result
from smm_dynamics.sim.engine import RunOptions, check_period, run
from smm_dynamics.sim.plants.satellite import SatellitePlant

__all__ = [
    "InitialState",
    "SatelliteParameters",
    "SimulationOptions",
    "StationKeeping",
    "control_samples",
    "initial_body_rate",
    "simulate",
    "total_momentum_inertial",
]


class _LawLike(Protocol):
    """What the simulator needs from a steering law (duck-typed).

    The interface of :class:`smm_dynamics.cmg.steering.SteeringLaw`; test doubles need not
    subclass it.
    """

    def command(self, cluster: Cluster, gamma: np.ndarray, tau_ref: np.ndarray, t: float) -> np.ndarray: ...

    def reset(self) -> None: ...


Reference = np.ndarray | StationKeeping | Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def control_samples(duration: float, control_period: float) -> int:
    """Number of control periods that cover ``duration``, warning when that lengthens the run.

    Args:
        duration: Requested simulated time [s], > 0.
        control_period: Control sample period [s], > 0.

    Returns:
        ``ceil(duration / control_period)`` (up to a relative 1e-9, so 6 s / 10 ms is 600).

    Warns:
        UserWarning: ``duration`` is not a whole number of control periods; the run ends at the
            next sample, and the message says when.
    """
    n = math.ceil(duration / control_period - 1e-9)
    if n * control_period - duration > 1e-9 * max(1.0, duration):
        warnings.warn(
            f"duration {duration} s is not a multiple of the control period {control_period} s; "
            f"simulating {n} periods = {n * control_period:.12g} s",
            stacklevel=3,
        )
    return n


@dataclass(frozen=True, eq=False)
class InitialState:
    """Initial state of :func:`simulate` (gimbals start at rest, wheels at ``params.wheel_speed``).

    Attributes:
        gamma0: Initial gimbal angles [rad], shape ``(n,)`` (checked against the cluster by
            :func:`simulate`); None: zeros.
        omega0: Initial body rate w.r.t. inertial, body axes [rad/s], shape ``(3,)``; None: Eq. (59)
            (zero total momentum).
        rho0: Initial MRPs of the body w.r.t. inertial, shape ``(3,)``; None: zeros.

    Raises:
        ShapeError: ``omega0`` or ``rho0`` not of shape (3,), ``gamma0`` not 1-D.
        InvalidParameter: Not numbers, or a non-finite entry.
    """

    gamma0: Sequence[float] | np.ndarray | None = None
    omega0: Sequence[float] | np.ndarray | None = None
    rho0: Sequence[float] | np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.gamma0 is not None:
            g = numbers("gamma0", self.gamma0)
            if g.ndim != 1:
                raise ShapeError("gamma0", "(n,)", g.shape)
            object.__setattr__(self, "gamma0", finite_array("gamma0", g, g.shape))
        for name in ("omega0", "rho0"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, finite_array(name, getattr(self, name), (3,)))


@dataclass(frozen=True, eq=False)
class SimulationOptions:
    """Time grid, disturbance and recording options of :func:`simulate`.

    Attributes:
        dt: RK4 step [s], > 0; ``control_period`` must be an integer multiple of it.
        control_period: Steering-law sample period [s] (zero-order hold in between).
        external_moment: Constant external moment on the body, body axes [N m], shape ``(3,)``;
            None: zero.
        measures: Optional ``(cluster, gamma, tau_ref) -> {name: value}`` evaluated at each control
            sample and recorded (zero-order hold) as arrays.
        with_measures: Add the singularity measures of :mod:`smm_dynamics.cmg.measures` over time
            (evaluated at every sample on ``gamma(t)`` and the held ``tau_ref``):
            ``manipulability`` (Eq. 22), ``tracking_index`` (Eqs. 24-26, Table 3 defaults),
            ``total_gimbal_potential`` (Eq. 34), each ``(T,)``, and ``gimbal_potential (T, n)``
            (Eq. 33).
        name: Name stored in the result.

    Raises:
        InvalidParameter: Non-positive ``dt`` or ``control_period``, a control period that is not a
            multiple of ``dt``, a non-finite moment, a ``measures`` that is not callable, or
            ``with_measures`` / ``name`` of the wrong type.
        ShapeError: ``external_moment`` not of shape (3,).
    """

    dt: float = 1e-3
    control_period: float = 0.01
    external_moment: Sequence[float] | np.ndarray | None = None
    measures: Callable[[Cluster, np.ndarray, np.ndarray], dict[str, float]] | None = None
    with_measures: bool = True
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", positive("dt", self.dt))
        check_period(self.control_period, self.dt)
        object.__setattr__(self, "control_period", positive("control_period", self.control_period))
        if self.external_moment is not None:
            object.__setattr__(self, "external_moment", finite_array("external_moment", self.external_moment, (3,)))
        if self.measures is not None and not callable(self.measures):
            raise InvalidParameter("measures", type(self.measures).__name__, "must be a callable or None")
        if not isinstance(self.with_measures, bool):
            raise InvalidParameter("with_measures", self.with_measures, "must be True or False")
        if not isinstance(self.name, str):
            raise InvalidParameter("name", self.name, "must be a string")


def simulate(
    cluster: Cluster,
    law: _LawLike,
    reference: Reference,
    *,
    duration: float,
    params: SatelliteParameters | None = None,
    initial: InitialState | None = None,
    options: SimulationOptions | None = None,
) -> Result:
    """Simulate the satellite with the full SGCMG equations of motion under a steering law.

    Args:
        cluster: The CMG array, axes in body axes. Its rotor momentum should equal
            ``params.rotor_momentum`` (the law uses the cluster's; the plant uses ``J_Wh Omega``).
        law: Steering law with ``command(cluster, gamma, tau_ref, t) -> gamma_dot_c`` and
            ``reset()``; called every ``options.control_period`` (zero-order hold in between).
        reference: The internal reference moment ``M_int,ref``: a constant body-axes vector [N m]
            of shape ``(3,)``, a :class:`StationKeeping` (Eq. 64), or a callable
            ``(t, rho, omega) -> (3,)``.
        duration: Simulated time [s], > 0.
        params: Satellite parameters (default: Valk et al. 2018, Table 2 with the corrections).
        initial: :class:`InitialState` (default: zero angles and attitude, Eq. (59) body rate).
        options: :class:`SimulationOptions` (default: 1 ms RK4 step, 100 Hz control, no external
            moment, singularity measures recorded).

    Returns:
        A :class:`~smm_dynamics.result.Result` sampled every ``dt`` with arrays
        ``gamma, gamma_dot, gamma_dot_c, wheel_speed (T, n)``, ``omega, M_int, M_ref, tau_ref,
        attitude_mrp (T, 3)``, ``gimbal_torque, wheel_torque (T, n)`` (motor torques [N m],
        Eqs. 56-57), the measures (``with_measures``) and one ``(T,)`` array per ``measures`` key.
        Controller signals (``gamma_dot_c``, ``M_ref``, ``tau_ref``, measures) hold their value
        over each control period.

    Raises:
        InvalidParameter: Non-positive duration, or ``initial`` / ``options`` of another type.
        ShapeError: wrongly shaped vectors.
    """
    p = params if params is not None else SatelliteParameters()
    init, opt = _run_inputs(initial, options)
    n = cluster.n
    duration = positive("duration", duration)
    dt, control_period = opt.dt, opt.control_period
    steps_per_control = check_period(control_period, dt)
    if not np.allclose(cluster.h, p.rotor_momentum, rtol=1e-9):
        warnings.warn(
            f"cluster rotor momentum {cluster.h.tolist()} differs from J_Wh * Omega_c = {p.rotor_momentum}; "
            "the steering law and the plant disagree",
            stacklevel=2,
        )
    g0 = np.zeros(n) if init.gamma0 is None else finite_array("gamma0", init.gamma0, (n,))
    m_ext = np.zeros(3) if opt.external_moment is None else opt.external_moment
    r0 = np.zeros(3) if init.rho0 is None else init.rho0
    w0 = initial_body_rate(p, cluster, g0) if init.omega0 is None else init.omega0

    ref_fn = _reference_function(reference, p, m_ext)
    plant = SatellitePlant(p, cluster, m_ext)
    dyn = plant.dynamics
    n_control = control_samples(duration, control_period)
    T = n_control * steps_per_control + 1
    ctrl: list[tuple[np.ndarray, np.ndarray, dict[str, float]]] = []
    law.reset()

    def controller(t_c: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> list[float]:
        m_ref = np.asarray(ref_fn(t_c, x[0:3], x[3:6]), dtype=float)
        if m_ref.shape != (3,) or not np.all(np.isfinite(m_ref)):
            raise ShapeError("reference(t, rho, omega)", "(3,) finite", m_ref.shape)
        tau_ref = m_ref - np.array(dyn.disturbance_moment(x.tolist()))
        gamma = x[6 : 6 + n]
        gdc = np.asarray(law.command(cluster, gamma, tau_ref, t_c), dtype=float)
        if gdc.shape != (n,) or not np.all(np.isfinite(gdc)):
            raise InvalidParameter("gamma_dot_c", gdc, f"the steering law must return {n} finite rates")
        ctrl.append((gdc, np.c_[m_ref, tau_ref], {} if opt.measures is None else opt.measures(cluster, gamma, tau_ref)))
        return gdc.tolist()

    def observe(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: list[float]) -> dict[str, Any]:
        e = plant.outputs(x, u)
        return {"M_int": e[0:3], "gimbal_torque": e[3], "wheel_torque": e[4]}

    x0 = np.r_[r0, w0, g0, np.zeros(n), np.full(n, float(p.wheel_speed))]
    tr = run(plant, None, None, x0, duration=n_control * control_period, dt=dt, controller=controller,
             control_period=control_period,
             options=RunOptions(control_at_end=False, observe=observe, stop_on=()))  # fmt: skip
    # Controller signals: the command issued at each control instant, held over its period (the
    # last sample keeps the command of the last interval).
    per = np.minimum(np.arange(T) // steps_per_control, n_control - 1)
    GDC = np.array([c[0] for c in ctrl])[per]
    MREF = np.array([c[1][:, 0] for c in ctrl])[per]
    TAU = np.array([c[1][:, 1] for c in ctrl])[per]
    meas = {key: np.array([c[2][key] for c in ctrl], dtype=float)[per] for key in (ctrl[0][2] if ctrl else {})}
    X, o = tr.x, tr.outputs
    t = np.arange(T) * dt
    arrays: dict[str, np.ndarray] = {
        "gamma": X[:, 6 : 6 + n],
        "gamma_dot": X[:, 6 + n : 6 + 2 * n],
        "gamma_dot_c": GDC,
        "wheel_speed": X[:, 6 + 2 * n :],
        "omega": X[:, 3:6],
        "M_int": o["M_int"],
        "M_ref": MREF,
        "tau_ref": TAU,
        "attitude_mrp": X[:, 0:3],
        "gimbal_torque": o["gimbal_torque"],
        "wheel_torque": o["wheel_torque"],
        **meas,
    }
    if opt.with_measures:
        g_t = arrays["gamma"]
        arrays["manipulability"] = np.asarray(ms.manipulability(cluster, g_t))
        arrays["tracking_index"] = np.asarray(ms.tracking_index(cluster, g_t, TAU))
        arrays["gimbal_potential"] = np.asarray(ms.gimbal_potential(cluster, g_t, TAU))
        arrays["total_gimbal_potential"] = np.asarray(ms.total_gimbal_potential(cluster, g_t, TAU))
    return Result(
        t,
        arrays,
        name=opt.name,
        kind="cmg_satellite",
        parameters={
            "duration": float(duration),
            "dt": float(dt),
            "control_period": float(control_period),
            "gamma0": g0.tolist(),
            "omega0": w0.tolist(),
            "external_moment": m_ext.tolist(),
            "body_inertia": p.body_inertia.tolist(),
            "J_T": [p.J_Tf, p.J_Tg, p.J_Th],
            "J_Wh": p.J_Wh,
            "wheel_speed": p.wheel_speed,
            "k_gimbal": p.k_gimbal,
            "k_wheel": p.k_wheel,
        },
    )


def _run_inputs(
    initial: InitialState | None, options: SimulationOptions | None
) -> tuple[InitialState, SimulationOptions]:
    """``initial`` and ``options`` of :func:`simulate` (defaults for None); InvalidParameter for another type."""
    init = InitialState() if initial is None else initial
    opt = SimulationOptions() if options is None else options
    if not isinstance(init, InitialState):
        raise InvalidParameter("initial", type(initial).__name__, "must be an InitialState or None")
    if not isinstance(opt, SimulationOptions):
        raise InvalidParameter("options", type(options).__name__, "must be a SimulationOptions or None")
    return init, opt


def _reference_function(
    reference: Reference, p: SatelliteParameters, m_ext: np.ndarray
) -> Callable[[float, np.ndarray, np.ndarray], np.ndarray]:
    """``M_int,ref(t, rho, omega)`` [N m], body axes, of a constant vector, a station keeping or a callable."""
    if isinstance(reference, StationKeeping):
        sk = reference
        known = m_ext if sk.known_disturbance is None else finite_array("known_disturbance", sk.known_disturbance, (3,))

        def ref_fn(t: float, rho: np.ndarray, omega: np.ndarray) -> np.ndarray:
            return reference_moment(p.body_inertia, rho, omega, sk.k_p, sk.k_v, known)
    elif callable(reference):
        ref_fn = reference  # type: ignore[assignment]
    else:
        m_const = finite_array("reference", reference, (3,))

        def ref_fn(t: float, rho: np.ndarray, omega: np.ndarray) -> np.ndarray:
            return m_const

    return ref_fn
