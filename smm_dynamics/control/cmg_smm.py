"""SMM with a CMG cluster as base-attitude actuator (Titus 1998, Chapter 6, Fig. 42).

Plant (Eqs. 262-266): the SMM equations of Pinocchio with the cluster's effective torque
``tau~_w = -D(gamma) gamma_dot - omega_B x h_cmg(gamma)`` (Eq. 254,
:meth:`smm_dynamics.cmg.Cluster.wrench_on_base`) applied to the base as an external couple (base
axes), and ``gamma_dot = gamma_dot_cmd`` (Eq. 266, ideal gimbal-rate servo). The rotors' mass is
part of the base body; only the rotors' spin momentum ``h_cmg`` (Eq. 263) is modelled, so
``L_SMM + R_B h_cmg`` (world axes) is conserved without external wrench.

Controller: the basic SMM controller in the attitude-controlled rates ``s = [omega_B, theta_dot]``
(Eqs. 267-269) with the inner loop ``tau~ = -K2 (s - s_c)`` (Eq. 200, optionally Eq. 195) and
the gimbal-rate command of Eq. 270, ``gamma_dot = -D^-1 (tau~_w + omega_B x h_cmg)``. The rate
command ``s_c`` from ``r_dot_c = r_dot_d + K1 (r_d - r)`` (Eq. 187) by one of:

* ``"basic"``: ``s_c = q_dot_1 = J1^# r_dot_c`` (Eq. 276), the controller of Figs. 45-48;
* ``"csa"``: ``s_c = q_dot_1 + k q_dot_2`` (Eq. 275) with ``k = 1 - (d/(d+eps))^(a/(d+eps))``
  (Eq. 279), ``d = |det D|`` (Eq. 278) of the unit-rotor Jacobian (Eq. 272, ``D / h_r``);
* ``"ssa"``: ``s_c = k1 q_dot_1 + k2 q_dot_2`` (Eq. 281) with ``c`` of Eq. 280 (product of the
  singular values of ``J2_hat``, normalised by its maximum over the joint space), the shaped
  ``c*``, ``d*`` (Eqs. 282-283), ``k2 = (1 - d*) c*`` (Eq. 285) and ``k1 = min(1, c* + d*)``.

Readings: Eq. 277 prints ``q_dot_2 = J2_hat^# J2 J1^# r_dot`` without the minus sign of Eq. 236;
``q_dot_2`` is taken as the free-floating correction ``-J2_hat^# J2 q_dot_1`` of Eq. 236 (so that
``k = 1`` gives zero SMM angular momentum, as Sec. 6.3.1 requires). Eq. 284 prints
``k1 = c* + d*``, which reaches 2 far from both singularities and would double the commanded
end-effector speed; the table it implements (Table 11) has only LOW/HIGH, so ``k1`` is capped at
1 (identical to Eq. 284 whenever ``c* + d* <= 1``, in particular in all four states of Table 11).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics._checks import positive, positive_fields
from smm_dynamics.control.rmrc import Command, Reference, base_couple, reduced_terms
from smm_dynamics.exceptions import InvalidParameter, SingularConfiguration
from smm_dynamics.jacobians import task_priority, task_priority_normaliser, task_priority_rates

if TYPE_CHECKING:
    from smm_dynamics.cmg.cluster import Cluster
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "LAWS",
    "CMGController",
    "CMGSettings",
    "cluster_singularity",
    "scale_factors",
    "shaped",
    "total_angular_momentum",
]

LAWS = ("basic", "csa", "ssa")


def shaped(m: float, a: float = 50.0, eps: float = 1e-4) -> float:
    """``(m / (m + eps))^(a / (m + eps))`` (Eqs. 279, 282-283): ~1 far from a singularity, 0 at it."""
    m = max(float(m), 0.0)
    return float((m / (m + eps)) ** (a / (m + eps)))


def scale_factors(law: str, c: float, d: float, a: float = 50.0, eps: float = 1e-4) -> tuple[float, float]:
    """``(k1, k2)`` of ``s_c = k1 q_dot_1 + k2 q_dot_2`` for a rate law.

    Args:
        law: ``"basic"`` (1, 0), ``"csa"`` (1, Eq. 279) or ``"ssa"`` (Eqs. 282-285, ``k1`` capped at 1).
        c: Dynamic-singularity measure of Eq. 280 in [0, 1] (used by SSA only).
        d: CMG-singularity measure of Eq. 278 in [0, 1].
        a: Shaping exponent constant.
        eps: Shaping offset.
    """
    if law == "basic":
        return 1.0, 0.0
    if law == "csa":
        return 1.0, 1.0 - shaped(d, a, eps)
    if law == "ssa":
        cs, ds = shaped(c, a, eps), shaped(d, a, eps)
        return min(1.0, cs + ds), (1.0 - ds) * cs
    raise InvalidParameter("law", law, f"expected one of {', '.join(LAWS)}")


def cluster_singularity(cluster: Cluster, gamma: np.ndarray) -> float:
    """``d = |det D(gamma)|`` of Eq. 278 for unit rotor momenta (Eq. 272): 1 orthogonal, 0 singular.

    Args:
        cluster: A three-CMG :class:`smm_dynamics.cmg.Cluster`.
        gamma: Gimbal angles [rad], (3,).
    """
    D = cluster.jacobian(gamma) / cluster.h[None, :]
    return float(abs(np.linalg.det(D)))


def total_angular_momentum(robot: SpaceManipulator, q: np.ndarray, v: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """SMM angular momentum about the system CoM plus the rotors' ``R_B h_cmg``, world axes [N m s], (3,)."""
    from smm_dynamics.momentum import momentum

    L = momentum(robot, q, v).angular
    return L + robot.base_rotation(q) @ robot.cmg.momentum(gamma)


@dataclass(frozen=True)
class CMGSettings:
    """Rate law and gains of :class:`CMGController`, checked once at construction.

    Attributes:
        law: ``"basic"``, ``"csa"`` or ``"ssa"``.
        K1: Outer-loop gain [1/s], > 0.
        K2: Inner-loop gain [N m s / rad], > 0.
        a: Shaping constant of Eqs. 279, 282-283 (Titus 1998: 50), > 0.
        eps: Shaping constant (Titus 1998: 1e-4), > 0.
        feedforward: Eq. 195 instead of Eq. 200.
        c_normaliser: ``max_theta prod sigma_i(J2_hat)`` of Eq. 280 (used by SSA, recorded for CSA),
            > 0; ``None``: computed once (about 0.5 s) for CSA and SSA when the controller is built;
            ``c`` is NaN for the basic law.

    Raises:
        InvalidParameter: unknown ``law``, a non-positive gain, constant or normaliser, a
            non-boolean ``feedforward``.
    """

    law: str = "basic"
    K1: float = 0.12
    K2: float = 500.0
    a: float = 50.0
    eps: float = 1e-4
    feedforward: bool = False
    c_normaliser: float | None = None

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise InvalidParameter("law", self.law, f"expected one of {', '.join(LAWS)}")
        positive_fields(self, K1=False, K2=False, a=False, eps=False)
        if not isinstance(self.feedforward, (bool, np.bool_)):
            raise InvalidParameter("feedforward", self.feedforward, "must be true or false")
        object.__setattr__(self, "feedforward", bool(self.feedforward))
        if self.c_normaliser is not None:
            object.__setattr__(self, "c_normaliser", positive("c_normaliser", self.c_normaliser))


class CMGController:
    """Basic / CSA / SSA controller of an SMM whose base attitude is actuated by its CMG cluster.

    Args:
        robot: A spatial SpaceManipulator with a three-CMG ``robot.cmg`` (e.g. ``titus_elbow``).
        reference: ``reference(t) -> (r_d, r_dot_d)``, world axes (3,) [m], [m/s].
        settings: :class:`CMGSettings` (default: the basic law, ``K1 = 0.12``, ``K2 = 500``).

    The extra state ``x`` of the simulation is ``gamma`` (3,) [rad].

    Raises:
        InvalidParameter: a planar model or one without a three-CMG cluster; ``settings`` not a
            :class:`CMGSettings`.
    """

    def __init__(self, robot: SpaceManipulator, reference: Reference, settings: CMGSettings | None = None) -> None:
        if robot.planar or robot.cmg is None or robot.cmg.n != 3:
            raise InvalidParameter("robot", robot.name, "needs a spatial model with a three-CMG cluster")
        st = CMGSettings() if settings is None else settings
        if not isinstance(st, CMGSettings):
            raise InvalidParameter("settings", type(st).__name__, "expected a CMGSettings")
        self.robot = robot
        self.cluster = robot.cmg
        self.reference = reference
        self.settings = st
        self.law = st.law
        self.K1, self.K2, self.a, self.eps = st.K1, st.K2, st.a, st.eps
        self.feedforward = st.feedforward
        c_normaliser = st.c_normaliser
        if st.law in ("csa", "ssa") and c_normaliser is None:
            c_normaliser = task_priority_normaliser(robot, statistic="product")
        self.c_normaliser = c_normaliser
        self.data = robot.create_data()
        self.n1 = robot.n_base_v - 3

    def rates_command(self, t: float, q: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """``s_c = k1 q_dot_1 + k2 q_dot_2`` and the record (``r``, ``r_d``, ``d``, ``c``, ``k1``, ``k2``)."""
        import pinocchio as pin

        r_d, r_dot_d = self.reference(t)
        pin.framesForwardKinematics(self.robot.model, self.data, q)
        r = self.data.oMf[self.robot.ee_frame_id].translation.copy()
        r_dot_c = r_dot_d + self.K1 * (r_d - r)
        tp = task_priority(self.robot, q, normaliser=1.0, data=self.data)
        rates = task_priority_rates(tp, r_dot_c, k=0.0)
        d = cluster_singularity(self.cluster, gamma)
        info: dict[str, Any] = {"r": r, "r_d": np.asarray(r_d, dtype=float), "d": d}
        sv = np.linalg.svd(tp.J2_hat, compute_uv=False)
        c = float(np.prod(sv) / self.c_normaliser) if self.c_normaliser else float("nan")
        info["c"] = c
        k1, k2 = scale_factors(self.law, c, d, self.a, self.eps)
        info.update(k1=k1, k2=k2)
        return k1 * rates.q_dot_1 + k2 * rates.q_dot_2, info

    def command(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> Command:
        """Joint torques, the cluster's couple on the base and the gimbal rates (``x_dot``).

        Raises:
            SingularConfiguration: ``D(gamma)`` is singular (Eq. 270 has no solution).
        """
        gamma = x
        s_c, info = self.rates_command(t, q, gamma)
        tau2 = -self.K2 * (v[self.n1 :] - s_c)
        if self.feedforward:
            tau2 = tau2 + reduced_terms(self.robot, self.data, q, v, self.n1, s_c)[1]
        omega = v[3:6]
        D = self.cluster.jacobian(gamma)
        rhs = tau2[:3] + np.cross(omega, self.cluster.momentum(gamma))
        try:
            gamma_dot = -np.linalg.solve(D, rhs)
        except np.linalg.LinAlgError:
            raise SingularConfiguration(q, 0.0, "CMG Jacobian D(gamma)") from None
        torque = self.cluster.wrench_on_base(gamma, gamma_dot, omega)
        tau = np.zeros(self.robot.model.nv)
        tau[self.robot.n_base_v :] = tau2[3:]
        info.update(rates_c=s_c, base_torque=torque)
        return Command(tau, base_couple(self.robot, torque), gamma_dot, info)
