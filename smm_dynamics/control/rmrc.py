"""The basic SMM controller of Titus 1998, Chapter 5 (Figs. 16-18) and its variants.

Outer loop (Eq. 187, RMRC): ``r_dot_c = r_dot_d + K1 (r_d - r)``, with ``r`` the end-effector
frame origin in world axes [m] (rows of ``task="position"``: ``x, y`` planar, ``x, y, z`` spatial).
Two readings of the outer loop: Eq. 187 as derived (``velocity_feedforward=True``, the default
here) and Fig. 17 / Eq. 208, ``r_dot_c = K1 (r_d - r)`` without the desired velocity
(``velocity_feedforward=False``): the form the text says its examples used; on a ramp it leaves a
lag ``|r_dot_d| / K1`` behind the reference.
The end-effector velocity command becomes a rate command ``s_c`` by one of the variants:

* ``"standard"`` (Sec. 5.2, the naive variation, Table 4 row 3): ``s = theta_dot``,
  ``s_c = J_m^-1 r_dot_c`` with the fixed-base manipulator Jacobian ``J_m`` (the arm columns of
  :func:`smm_dynamics.jacobians.base_controlled_jacobian`); the base motion is ignored.
* ``"reaction"`` (Sec. 5.2, reaction compensation of Spofford and Akin, Fig. 18, Table 4 row 2):
  ``s_c = J_m^-1 (r_dot_c - J_b v_B)``: the measured base velocity ``v_B`` (Pinocchio's base
  rows of ``v``) is converted to the end-effector velocity it causes, ``J_b v_B``, and removed
  from the command.

* ``"free-floating"`` (Sec. 5.2, GJM variation): ``s = theta_dot``,
  ``s_c = J*^-1 r_dot_c`` with the Generalized Jacobian; no base actuation.
* ``"bac"`` (Sec. 5.3.1, simple BAC): ``s = [omega_B, theta_dot]`` (base angular velocity in
  base axes; planar ``phi_dot``), ``s_c = J1^# r_dot_c`` with the attitude-controlled Jacobian
  (Eq. 142 = ``J1`` of Eq. 233); the base torque is applied by thrusters as an external couple.
* ``"rbtc"`` (Sec. 5.3.2): ``s_c = q_dot_1 + k q_dot_2`` of Eqs. 236-238, ``k`` of Eq. 249
  (:func:`smm_dynamics.jacobians.task_priority_rates`).

The inverse is the pseudoinverse (``inverse="pinv"``; ``numpy.linalg.pinv``, i.e. no cutoff beyond
rounding, so rates blow up near a singularity as in Fig. 28) or the SR inverse of App. D.1
(``inverse="sr"``, Eq. 330 with ``damping`` k = 0.01). For ``"rbtc"`` the SR inverse is used for
``J2_hat`` (``J1`` has no dynamic singularities).

Inner loop on the rates: ``e2 = s - s_c`` (Eq. 190) and ``tau2 = -K2 e2`` (Eq. 200), or with
``feedforward=True`` ``tau2 = -K2 e2 + C~ s_c`` (Eq. 195), or the linearised law of Eq. 197,
``tau2 = -K2 e2 + C_avg s_c`` with a constant matrix ``c_avg`` (Eq. 200 is ``C_avg = 0``). Reading of ``C~``: with the
unactuated coordinates ``v1`` eliminated by the momentum constraint, ``v = S s``,
``S = [-M11^-1 M12; U]``, the reduced equations (App. B.2) are ``M~ s_dot + S^T C(q, v) S s =
tau2`` with ``M~ = S^T M S`` and Pinocchio's Coriolis matrix ``C`` (``computeCoriolisMatrix``,
``M_dot - 2C`` skew), because ``S^T M S_dot = 0`` (the top rows of ``S^T M`` vanish). Hence
``C~ = S^T C S``, ``M~_dot - 2 C~ = S_dot^T M S - S^T M S_dot + S^T (M_dot - 2C) S`` is skew
(App. B.3) and, for a constant ``s_c``, the Lyapunov function ``V = e2^T M~ e2`` (Eq. 192) obeys
``V_dot = -2 e2^T K2 e2`` (Eq. 196) exactly. :meth:`RMRC.lyapunov` returns ``V``.
``tau2`` is ``[base torque (base axes) [N m], joint efforts]`` for ``"bac"``/``"rbtc"`` and the
joint efforts for ``"free-floating"``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics._checks import positive, positive_fields
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.jacobians import (
    attitude_controlled_jacobian,
    base_controlled_jacobian,
    generalized_jacobian,
    sr_inverse,
    task_priority,
    task_priority_normaliser,
    task_priority_rates,
)

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["FREE_MODES", "MODES", "RMRC", "Command", "ConstantRates", "RMRCSettings", "Reference", "rate_layout"]

MODES = ("free-floating", "standard", "reaction", "bac", "rbtc")

#: Variants whose rates are the arm joint rates only (the whole base is unactuated).
FREE_MODES = ("free-floating", "standard", "reaction")

#: ``reference(t) -> (r_d, r_dot_d)``, world axes [m], [m/s].
Reference = Callable[[float], tuple[np.ndarray, np.ndarray]]


@dataclass
class Command:
    """Output of a controller at one instant.

    Attributes:
        tau: Generalized efforts (nv,), Pinocchio layout; the base rows are zero (the base is
            actuated through ``base_wrench`` only).
        base_wrench: ``[force (3), torque (3)]`` on the base, base axes, about the base frame
            origin [N, N m], or ``None`` (free-floating). Planar: torque in the z slot.
        x_dot: Rates of the extra states (nx,) (CMG gimbal rates [rad/s]; empty otherwise).
        info: Quantities for the record: ``rates_c`` (the commanded ``s_c``), ``r`` and ``r_d``
            [m], ``k`` (scale factors), etc.
    """

    tau: np.ndarray
    base_wrench: np.ndarray | None
    x_dot: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)


def rate_layout(robot: SpaceManipulator, mode: str) -> tuple[int, int]:
    """``(n1, kb)``: number of eliminated velocity coordinates and of actuated base rates.

    ``"free-floating"``, ``"standard"``, ``"reaction"``: the whole base is eliminated,
    ``(n_base_v, 0)``; ``"bac"``/``"rbtc"``: the base translation, ``(n_base_v - k, k)`` with
    ``k = 3`` spatial, 1 planar.
    """
    if mode not in MODES:
        raise InvalidParameter("mode", mode, f"expected one of {', '.join(MODES)}")
    k = 1 if robot.planar else 3
    return (robot.n_base_v, 0) if mode in FREE_MODES else (robot.n_base_v - k, k)


def base_couple(robot: SpaceManipulator, torque: np.ndarray) -> np.ndarray:
    """A pure torque on the base as the 6-vector ``base_wrench`` (planar: ``torque`` (1,) about z)."""
    w = np.zeros(6)
    if robot.planar:
        w[5] = float(torque[0])
    else:
        w[3:] = torque
    return w


def reduced_terms(
    robot: SpaceManipulator, data: pin.Data, q: np.ndarray, v: np.ndarray, n1: int, s_c: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """``M~ = S^T M S`` and ``C~ s_c = S^T C(q, v) S s_c`` for the first ``n1`` coordinates eliminated.

    Args:
        robot: The SpaceManipulator.
        data: Work buffer.
        q: Configuration (nq,).
        v: Velocity (nv,) (on the momentum manifold).
        n1: Eliminated coordinates (see :func:`rate_layout`).
        s_c: Commanded rates (nv - n1,), or ``None`` to skip ``C~ s_c``.

    Returns:
        ``(M_tilde (n2, n2), C_tilde s_c (n2,) or None)``.
    """
    M = pin.crba(robot.model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    X = np.linalg.solve(M[:n1, :n1], M[:n1, n1:]) if n1 else np.zeros((0, M.shape[0]))
    Mt = M[n1:, n1:] - M[n1:, :n1] @ X
    if s_c is None:
        return 0.5 * (Mt + Mt.T), None
    C = pin.computeCoriolisMatrix(robot.model, data, q, v).copy()
    y = C @ np.concatenate([-X @ s_c, s_c])
    return 0.5 * (Mt + Mt.T), y[n1:] - X.T @ y[:n1]


class ConstantRates:
    """Inner loop alone with a constant rate command (the setting of Eqs. 192-196, ``theta_ddot_c = 0``).

    Args:
        robot: The SpaceManipulator.
        rates_c: Constant ``s_c`` (see :func:`rate_layout`), (nv - n1,).
        K2: Inner-loop gain (scalar, > 0) [N m s].
        mode: ``"free-floating"`` (``s = theta_dot``) or ``"bac"`` (``s = [omega_B, theta_dot]``).
        feedforward: Eq. 195 (``True``) or Eq. 200.
        c_avg: Constant ``C_avg`` of Eq. 197 (with ``feedforward=False``), (nv - n1, nv - n1).
    """

    def __init__(
        self,
        robot: SpaceManipulator,
        rates_c: npt.ArrayLike,
        K2: float,
        *,
        mode: str = "free-floating",
        feedforward: bool = True,
        c_avg: np.ndarray | None = None,
    ):
        self.robot = robot
        self.mode = mode
        self.n1, self.kb = rate_layout(robot, mode)
        self.rates_c = np.asarray(rates_c, dtype=float)
        self.K2 = positive("K2", K2)
        self.feedforward = bool(feedforward)
        self.c_avg = _c_avg(c_avg, robot.model.nv - self.n1, self.feedforward)
        self.data = robot.create_data()

    def command(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> Command:
        """Efforts ``tau2 = -K2 (s - s_c) [+ C~ s_c | + C_avg s_c]`` as a :class:`Command`."""
        s = v[self.n1 :]
        tau2 = -self.K2 * (s - self.rates_c)
        if self.feedforward:
            tau2 = tau2 + reduced_terms(self.robot, self.data, q, v, self.n1, self.rates_c)[1]
        elif self.c_avg is not None:
            tau2 = tau2 + self.c_avg @ self.rates_c
        return _split(self.robot, tau2, self.kb, {"rates_c": self.rates_c})

    def lyapunov(self, q: np.ndarray, v: np.ndarray) -> float:
        """``V = e2^T M~ e2`` (Eq. 192) [J-like: kg m^2 / s^2]."""
        Mt, _ = reduced_terms(self.robot, self.data, q, v, self.n1)
        e = v[self.n1 :] - self.rates_c
        return float(e @ Mt @ e)


def _split(robot: SpaceManipulator, tau2: np.ndarray, kb: int, info: dict[str, Any]) -> Command:
    tau = np.zeros(robot.model.nv)
    tau[robot.n_base_v :] = tau2[kb:]
    wrench = base_couple(robot, tau2[:kb]) if kb else None
    return Command(tau, wrench, np.zeros(0), info)


@dataclass(frozen=True)
class RMRCSettings:
    """Variant and gains of the basic SMM controller, checked once at construction.

    Attributes:
        mode: One of :data:`MODES` (module docstring).
        K1: Outer-loop gain [1/s], > 0 (scalar multiple of the identity, Sec. 5.1.5).
        K2: Inner-loop gain [N m s / rad], > 0.
        inverse: ``"pinv"`` or ``"sr"`` (App. D.1).
        damping: SR-inverse ``k`` of Eq. 330, finite and >= 0.
        feedforward: Eq. 195 instead of Eq. 200.
        velocity_feedforward: Eq. 187 with ``r_dot_d`` (``True``) or Fig. 17 / Eq. 208 without it.
        normaliser: RBTC: ``max_theta sigma_min(J2_hat)`` of Eq. 249 (> 0); ``None``: computed once
            by :func:`smm_dynamics.jacobians.task_priority_normaliser` when the controller is built.
        c_avg: Constant ``C_avg`` of Eq. 197, a finite square matrix (nv - n1, nv - n1) [N m s];
            ``None``: Eq. 200 (or Eq. 195 with ``feedforward``). Not together with ``feedforward``.
            Its size is checked against the robot by :class:`RMRC`.

    Raises:
        InvalidParameter: unknown ``mode``/``inverse``, non-positive gains or normaliser, negative
            damping, non-boolean switches, ``c_avg`` together with ``feedforward`` or not finite.
        ShapeError: ``c_avg`` not a square matrix.
    """

    mode: str = "free-floating"
    K1: float = 0.75
    K2: float = 50.0
    inverse: str = "pinv"
    damping: float = 0.01
    feedforward: bool = False
    velocity_feedforward: bool = True
    normaliser: float | None = None
    c_avg: np.ndarray | None = field(default=None, compare=False)  # an array: not part of == or hash

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InvalidParameter("mode", self.mode, f"expected one of {', '.join(MODES)}")
        if self.inverse not in ("pinv", "sr"):
            raise InvalidParameter("inverse", self.inverse, "expected 'pinv' or 'sr'")
        positive_fields(self, K1=False, K2=False, damping=True)
        for name in ("feedforward", "velocity_feedforward"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise InvalidParameter(name, getattr(self, name), "must be true or false")
            object.__setattr__(self, name, bool(getattr(self, name)))
        if self.normaliser is not None:
            object.__setattr__(self, "normaliser", positive("normaliser", self.normaliser))
        object.__setattr__(self, "c_avg", _c_avg(self.c_avg, None, self.feedforward))


class RMRC:
    """Basic SMM controller (Titus 1998, Figs. 17-18): RMRC outer loop, rate inner loop.

    Args:
        robot: The SpaceManipulator.
        reference: ``reference(t) -> (r_d, r_dot_d)`` (see :mod:`smm_dynamics.control.references`),
            world axes, (2,) planar or (3,) spatial [m], [m/s].
        settings: :class:`RMRCSettings` (default: the free-floating GJM at ``K1 = 0.75``, ``K2 = 50``).

    Raises:
        InvalidParameter: ``settings`` not an :class:`RMRCSettings`.
        ShapeError: ``settings.c_avg`` of the wrong size for ``robot`` and ``mode``.
    """

    def __init__(self, robot: SpaceManipulator, reference: Reference, settings: RMRCSettings | None = None) -> None:
        st = RMRCSettings() if settings is None else settings
        if not isinstance(st, RMRCSettings):
            raise InvalidParameter("settings", type(st).__name__, "expected an RMRCSettings")
        self.robot = robot
        self.reference = reference
        self.settings = st
        self.mode = st.mode
        self.n1, self.kb = rate_layout(robot, st.mode)
        self.K1, self.K2 = st.K1, st.K2
        self.inverse, self.damping = st.inverse, st.damping
        self.feedforward, self.velocity_feedforward = st.feedforward, st.velocity_feedforward
        self.c_avg = _c_avg(st.c_avg, robot.model.nv - self.n1, st.feedforward)
        normaliser = st.normaliser
        if st.mode == "rbtc" and normaliser is None:
            normaliser = task_priority_normaliser(robot)
        self.normaliser = normaliser
        self.data = robot.create_data()
        self._rows = slice(0, 2 if robot.planar else 3)

    def position(self, q: np.ndarray) -> np.ndarray:
        """End-effector frame origin in world axes [m], (2,) planar or (3,)."""
        pin.framesForwardKinematics(self.robot.model, self.data, q)
        return self.data.oMf[self.robot.ee_frame_id].translation[self._rows].copy()

    def _inv(self, J: np.ndarray) -> np.ndarray:
        return np.linalg.pinv(J) if self.inverse == "pinv" else sr_inverse(J, self.damping)

    def rates_command(self, t: float, q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Outer loop and inversion: ``s_c`` and the record of this instant.

        Args:
            t: Time [s].
            q: Configuration (nq,).
            v: Velocity (nv,); needed by ``"reaction"`` only (the measured base velocity).

        Returns:
            ``(s_c (nv - n1,), info)`` with ``info`` holding ``r``, ``r_d``, ``r_dot_c`` [m, m/s],
            ``sigma_min`` of the inverted Jacobian (``J2_hat`` for RBTC) and ``k`` (RBTC).

        Raises:
            InvalidParameter: ``"reaction"`` without ``v``.
        """
        r_d, r_dot_d = self.reference(t)
        r = self.position(q)
        r_dot_c = self.K1 * (np.asarray(r_d, dtype=float) - r)
        if self.velocity_feedforward:
            r_dot_c = r_dot_c + r_dot_d
        info: dict[str, Any] = {"r": r, "r_d": np.asarray(r_d, dtype=float), "r_dot_c": r_dot_c}
        if self.mode == "rbtc":
            tp = task_priority(self.robot, q, normaliser=self.normaliser, data=self.data)
            damping = self.damping if self.inverse == "sr" else None
            rates = task_priority_rates(tp, r_dot_c, damping=damping)
            info.update(sigma_min=tp.sigma_min_J2_hat, k=tp.k)
            return rates.q_dot, info
        if self.mode == "free-floating":
            J = generalized_jacobian(self.robot, q, data=self.data)
        elif self.mode == "bac":
            J = attitude_controlled_jacobian(self.robot, q, data=self.data)
        else:
            Jfull = base_controlled_jacobian(self.robot, q, data=self.data)
            J = Jfull[:, self.n1 :]
            if self.mode == "reaction":
                if v is None:
                    raise InvalidParameter("v", None, "the reaction-compensation variant needs the base velocity")
                r_dot_c = r_dot_c - Jfull[:, : self.n1] @ v[: self.n1]
        info["sigma_min"] = float(np.linalg.svd(J, compute_uv=False)[-1])
        return self._inv(J) @ r_dot_c, info

    def command(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> Command:
        """Efforts at ``(t, q, v)``: joint torques in ``tau``, base torque in ``base_wrench``."""
        s_c, info = self.rates_command(t, q, v)
        tau2 = -self.K2 * (v[self.n1 :] - s_c)
        if self.feedforward:
            tau2 = tau2 + reduced_terms(self.robot, self.data, q, v, self.n1, s_c)[1]
        elif self.c_avg is not None:
            tau2 = tau2 + self.c_avg @ s_c
        info["rates_c"] = s_c
        return _split(self.robot, tau2, self.kb, info)

    def lyapunov(self, t: float, q: np.ndarray, v: np.ndarray) -> float:
        """``V = e2^T M~ e2`` of Eq. 192 with the current command ``s_c(t, q)``."""
        s_c, _ = self.rates_command(t, q, v)
        Mt, _ = reduced_terms(self.robot, self.data, q, v, self.n1)
        e = v[self.n1 :] - s_c
        return float(e @ Mt @ e)


def _c_avg(c_avg: Any, n: int | None, feedforward: bool) -> np.ndarray | None:
    """Check the ``C_avg`` of Eq. 197: (n, n) (square if ``n`` is ``None``), finite, and not with Eq. 195."""
    if c_avg is None:
        return None
    if feedforward:
        raise InvalidParameter("c_avg", "given", "Eq. 197 (c_avg) and Eq. 195 (feedforward=True) exclude each other")
    try:
        C = np.asarray(c_avg, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter("c_avg", c_avg, "must be a real matrix") from None
    if C.ndim != 2 or C.shape[0] != C.shape[1] or (n is not None and C.shape != (n, n)):
        raise ShapeError("c_avg", "(n, n)" if n is None else f"({n}, {n})", C.shape)
    if not np.all(np.isfinite(C)):
        raise InvalidParameter("c_avg", C.tolist(), "must be finite")
    return C
