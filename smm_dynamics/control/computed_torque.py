"""Computed-torque arm control on the floating base, quaternion base attitude and station keeping.

Antonello, Valverde and Tsiotras (2019), Sec. VI. State convention: Pinocchio's ``q``, ``v``
of ``robot.model`` (free-flyer ``v = [v_B, omega_B, theta_dot]``, base axes).

**Arm (Eqs. 44-48).** Antonello et al.'s law ``tau = M (K_p e + K_d e_dot + theta_ddot_d) + C`` uses the arm
equations with the base motion treated as known (recursive Newton-Euler with the base as a moving
boundary, Eqs. 20-26). On the floating base the base acceleration is itself a result of ``tau``,
so we solve the *coupled* equations exactly: with ``theta_ddot* = theta_ddot_d + K_d e_dot + K_p e``
and the base wrench the actuators apply, the full model ``M a + c = [w_B; tau]``
(:func:`smm_dynamics.inverse_dynamics`) is solved for the base acceleration and the joint torques
(:func:`computed_torque`). The closed loop is then exactly ``e_ddot + K_d e_dot + K_p e = 0``
(Eq. 48) whatever the base does.

**Base reaction (Eqs. 25-26, 28-29).** :func:`base_reaction_wrench` is the wrench the arm exerts
on the base, ``-(f_0, t_0)`` carried to the base frame origin: the negated spatial force that
Pinocchio's RNEA transmits through the first arm joint(s).

**Base (Eqs. 61-67).** :class:`BaseController` is Antonello et al.'s feedback with arm feedforward,
``f = -K11 P_B/D - K12 v_B/D - F_0``, ``t = -K21 qbar_B/D - K22 omega_B/D - T_0``, with the quaternion
error ``q_B/D = q_D^* (x) q_B`` (Eq. 62). The feedforward ``(F_0, T_0)`` depends on the base
acceleration, which depends on the command (an algebraic loop); we close it exactly by asking the
base to move as the *isolated* rigid body under the feedback wrench ``w_fb`` (that is what the
cancellation of ``(F_0, T_0)`` means) and solving the coupled equations for the wrench
(:func:`coordinated_control`): ``w_cmd = w_fb - w_arm`` holds exactly. Then, for scalar gains,
``m p_ddot + k12 p_dot + k11 (p - p_d) = 0`` in world axes and ``I_B omega_dot + omega x I_B omega
= -k21 qbar - k22 omega``.

The base blocks are separable because the bundled models put the base frame origin at the base
centre of mass (block-diagonal base inertia); with an offset centre of mass and only one block
controlled, the controlled block follows the isolated-body law only approximately.

Blocks of the base wrench that no actuator provides (e.g. the force with wheels only) are set to
``given_wrench`` (default zero) and the base is free in those directions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from scipy.linalg.lapack import dgesv

from smm_dynamics._checks import as_shaped, check_q, finite_vector
from smm_dynamics.dynamics import inverse_dynamics
from smm_dynamics.exceptions import InvalidParameter, ShapeError, SingularConfiguration

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "Actuation",
    "BaseController",
    "ControlOutput",
    "base_reaction_wrench",
    "computed_torque",
    "coordinated_control",
    "quaternion_error",
    "quaternion_multiply",
    "solve_square",
]


def _gain(name: str, k: Any, n: int) -> np.ndarray:
    """A positive gain as a (n, n) matrix (scalar, diagonal (n,), or symmetric positive definite)."""
    K = np.asarray(k, dtype=float)
    if K.ndim == 0:
        K = np.eye(n) * float(K)
    elif K.shape == (n,):
        K = np.diag(K)
    if K.shape != (n, n):
        raise ShapeError(name, f"scalar, ({n},) or ({n}, {n})", K.shape)
    if not np.all(np.isfinite(K)) or not np.allclose(K, K.T) or np.linalg.eigvalsh(K).min() <= 0:
        raise InvalidParameter(name, k, "must be symmetric positive definite")
    return K


def solve_square(A: np.ndarray, b: np.ndarray, what: str, q: np.ndarray | None = None) -> np.ndarray:
    """``A^-1 b`` for a small square matrix by LAPACK ``dgesv`` (LU with partial pivoting).

    The routine behind ``np.linalg.solve``, called through scipy's LAPACK wrapper (about 1 us
    for 6 x 6 against 7 us for ``np.linalg.solve``'s type dispatch; the two agree to rounding:
    the lemniscate scenarios' saved arrays moved by at most 3e-13 relative). Used on the
    per-sample solves of the controllers.

    Args:
        A: Square float64 matrix ``(m, m)`` (not modified).
        b: Right-hand side ``(m,)``, in the units of ``A x``.
        what: Name of ``A`` for the error message (e.g. ``"M_BB"``).
        q: Configuration the matrix belongs to, for the error (optional).

    Returns:
        ``x`` ``(m,)`` with ``A x = b``.

    Raises:
        SingularConfiguration: ``A`` is exactly singular (a zero pivot).
    """
    _, _, x, info = dgesv(A, b)
    if info != 0:
        raise SingularConfiguration(q, 0.0, f"{what} (LAPACK dgesv info {info})")
    return x


_FEXT: dict[int, pin.StdVec_Force] = {}


def _rnea(
    robot: SpaceManipulator, data: pin.Data, q: np.ndarray, v: np.ndarray, a: np.ndarray, w: np.ndarray
) -> np.ndarray:
    """``M a + c - J_B^T w`` (RNEA) with one reused force vector per tree size (only entry 1 is set)."""
    model = robot.model
    fext = _FEXT.get(model.njoints)
    if fext is None:
        fext = _FEXT[model.njoints] = pin.StdVec_Force()
        fext.extend(pin.Force.Zero() for _ in range(model.njoints))
    fext[1].vector = w
    out = pin.rnea(model, data, q, v, a, fext).copy()
    if not finite_vector(out):
        raise InvalidParameter("q/v/theta_ddot/base_wrench", "non-finite", "inverse dynamics is not finite")
    return out


_BASE: dict[int, tuple[pin.Model, pin.Inertia, np.ndarray, np.ndarray]] = {}


def _base_inertia(robot: SpaceManipulator) -> tuple[pin.Inertia, np.ndarray, np.ndarray]:
    """The base body's spatial inertia, its 6x6 matrix and that matrix's inverse, computed once per model."""
    entry = _BASE.get(id(robot.model))
    Ib = robot.base_inertia
    if entry is None or entry[0] is not robot.model or entry[1] != Ib:  # (an edited model is recomputed)
        m = Ib.matrix()
        entry = _BASE[id(robot.model)] = (robot.model, Ib.copy(), m, np.linalg.inv(m))
    return entry[1], entry[2], entry[3]


def _gyroscopic(twist: np.ndarray, momentum: np.ndarray) -> np.ndarray:
    """``v x* (I v)``: the spatial cross product of a twist ``[v, w]`` with a momentum ``[p, L]``, (6,).

    ``[w x p, w x L + v x p]`` on floats (Pinocchio's ``Motion.cross(Force)``, without two wrappers).
    """
    v0, v1, v2, w0, w1, w2 = twist.tolist()
    p0, p1, p2, l0, l1, l2 = momentum.tolist()
    return np.array(
        [
            w1 * p2 - w2 * p1,
            w2 * p0 - w0 * p2,
            w0 * p1 - w1 * p0,
            w1 * l2 - w2 * l1 + v1 * p2 - v2 * p1,
            w2 * l0 - w0 * l2 + v2 * p0 - v0 * p2,
            w0 * l1 - w1 * l0 + v0 * p1 - v1 * p0,
        ]
    )


def _free_flyer(robot: SpaceManipulator) -> None:
    if robot.planar:
        raise InvalidParameter("robot", robot.name, "base control needs a free-flyer (spatial) root")


def base_reaction_wrench(
    robot: SpaceManipulator, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike, *, data: pin.Data | None = None
) -> np.ndarray:
    """Wrench the arm exerts on the base for the motion ``(q, v, a)`` (Antonello et al. 2019 ``-f_0, -t_0``).

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,).
        v: Velocity (nv,).
        a: Acceleration (nv,) (base spatial acceleration in base axes, joint accelerations).
        data: Optional work buffer.

    Returns:
        ``[force (3), torque (3)]`` on the base, base axes, about the base frame origin [N, N m],
        (6,). Planar models: the spatial wrench as well (only ``fx, fy, tz`` do work).
    """
    q = check_q(robot, q)
    v = as_shaped(v, robot.nv, "v")
    a = as_shaped(a, robot.nv, "a")
    model = robot.model
    data = data if data is not None else robot.create_data()
    pin.rnea(model, data, q, v, a)
    w = pin.Force.Zero()
    for j in range(2, model.njoints):
        if model.parents[j] == 1:  # a chain attached to the base
            w -= data.liMi[j].act(data.f[j])
    return w.vector.copy()


def computed_torque(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    theta_ddot: npt.ArrayLike,
    *,
    base_wrench: npt.ArrayLike | None = None,
    base_acceleration: Any = None,
    data: pin.Data | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint torques that produce the joint accelerations ``theta_ddot`` on the floating base.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,).
        v: Velocity (nv,).
        theta_ddot: Wanted joint accelerations ``theta_ddot*`` [rad/s^2], (n_arm,).
        base_wrench: Wrench the actuators apply to the base, base axes, about the base frame origin
            [N, N m], (6,); default zero (free-floating). Ignored if ``base_acceleration`` is given.
        base_acceleration: If given, the base spatial acceleration (``a[:n_base_v]``) to assume
            instead (Antonello et al.'s reading, with a measured base acceleration).
        data: Optional work buffer.

    Returns:
        ``(tau_arm (n_arm,), a (nv,))``: joint torques [N m] and the resulting acceleration.
    """
    q = check_q(robot, q)
    v = as_shaped(v, robot.nv, "v")
    th = as_shaped(theta_ddot, robot.n_arm, "theta_ddot")
    nb = robot.n_base_v
    data = data if data is not None else robot.create_data()
    a = np.zeros(robot.nv)
    a[nb:] = th
    if base_acceleration is not None:
        a[:nb] = as_shaped(base_acceleration, nb, "base_acceleration")
        tau = inverse_dynamics(robot, q, v, a, data=data)
    else:
        w = np.zeros(6) if base_wrench is None else as_shaped(base_wrench, 6, "base_wrench")
        # r = M a + c - J_B^T w at a_base = 0; then M_bb a_b = -r_b and, RNEA being linear in a,
        # tau = r + M[:, :nb] a_b (one RNEA and one CRBA)
        r = _rnea(robot, data, q, v, a, w)
        M = pin.crba(robot.model, data, q).copy()  # full symmetric matrix (as mass_matrix)
        a[:nb] = np.linalg.solve(M[:nb, :nb], -r[:nb])
        tau = r + M[:, :nb] @ a[:nb]
    return tau[nb:].copy(), a


def quaternion_multiply(p: npt.ArrayLike, q: npt.ArrayLike) -> np.ndarray:
    """Hamilton product ``p (x) q`` of quaternions in Pinocchio's order ``[x, y, z, w]``, (4,)."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    p0, p1, p2, pw = p.tolist()
    q0, q1, q2, qw = q.tolist()
    return np.array(
        [
            pw * q0 + qw * p0 + p1 * q2 - p2 * q1,
            pw * q1 + qw * p1 + p2 * q0 - p0 * q2,
            pw * q2 + qw * p2 + p0 * q1 - p1 * q0,
            pw * qw - p0 * q0 - p1 * q1 - p2 * q2,
        ]
    )


def quaternion_error(q_base: Any, q_desired: npt.ArrayLike) -> np.ndarray:
    """Attitude error ``q_B/D = q_D^* (x) q_B`` (Antonello et al. 2019 Eq. 62), ``[x, y, z, w]`` with ``w >= 0``.

    Args:
        q_base: Base attitude (base-to-world), ``[qx, qy, qz, qw]``.
        q_desired: Desired attitude, same convention.

    Returns:
        The error quaternion (4,); its vector part is ``sin(phi/2) n`` of the rotation from the
        desired to the actual base frame (axis ``n`` in either frame), sign fixed to the short way.
    """
    qd = np.asarray(q_desired, dtype=float)
    e = quaternion_multiply(np.concatenate([-qd[:3], qd[3:]]), q_base)
    return e if e[3] >= 0 else -e


def _error_vector(q: np.ndarray, q_desired: np.ndarray) -> np.ndarray:
    """Vector part of :func:`quaternion_error` ``(q[3:7], q_desired)``, (3,): the same products on floats."""
    _, _, _, q0, q1, q2, qw = q[:7].tolist()
    d0, d1, d2, pw = q_desired.tolist()
    p0, p1, p2 = -d0, -d1, -d2
    e = [
        pw * q0 + qw * p0 + p1 * q2 - p2 * q1,
        pw * q1 + qw * p1 + p2 * q0 - p0 * q2,
        pw * q2 + qw * p2 + p0 * q1 - p1 * q0,
    ]
    if not pw * qw - p0 * q0 - p1 * q1 - p2 * q2 >= 0:  # quaternion_error's sign flip (also on NaN)
        e = [-e[0], -e[1], -e[2]]
    return np.array(e)


@dataclass(frozen=True)
class BaseController:
    """Antonello et al. 2019 base feedback (Eqs. 61, 64-67): quaternion attitude law and station keeping.

    Gains are scalars, diagonals (3,) or SPD (3, 3) matrices, validated once at construction.

    Attributes:
        k_attitude: ``K21`` (``K1`` in Eq. 61) [N m].
        k_rate: ``K22`` (``K2``) [N m s].
        k_position: ``K11`` [N/m]; with ``k_velocity`` None or 0 disables station keeping.
        k_velocity: ``K12`` [N s/m].
        orientation: Desired attitude ``q_D`` ``[qx, qy, qz, qw]`` (base-to-world).
        position: Desired base frame origin ``P_D`` in world [m], (3,).
    """

    k_attitude: Any = 1.0
    k_rate: Any = 1.0
    k_position: Any = None
    k_velocity: Any = None
    orientation: Any = (0.0, 0.0, 0.0, 1.0)
    position: Any = (0.0, 0.0, 0.0)
    _K: tuple[np.ndarray, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Validate the gains and targets once (:class:`InvalidParameter`, :class:`ShapeError`)."""
        # the stiffness gains stored negated (-K1, -K11): (-K) @ e = -(K @ e) exactly, one negation less per sample
        K = [-_gain("k_attitude", self.k_attitude, 3), _gain("k_rate", self.k_rate, 3)]
        if self.station_keeping:
            K += [-_gain("k_position", self.k_position, 3), _gain("k_velocity", self.k_velocity, 3)]
        qd = as_shaped(self.orientation, 4, "orientation")
        K += [qd, as_shaped(self.position, 3, "position")]
        if not (np.all(np.isfinite(K[-1])) and np.all(np.isfinite(qd))):
            raise InvalidParameter("orientation/position", (self.orientation, self.position), "must be finite")
        object.__setattr__(self, "_K", tuple(K))

    @property
    def station_keeping(self) -> bool:
        """True if the position gains are set."""
        return self.k_position is not None and self.k_velocity is not None

    def feedback(self, robot: SpaceManipulator, q: npt.ArrayLike, v: npt.ArrayLike) -> np.ndarray:
        """Feedback wrench without the arm feedforward, base axes, about the base origin, (6,).

        ``[-K11 R^T (p - p_d) - K12 v_B ; -K21 qbar_B/D - K22 omega_B]`` (desired velocities zero:
        station keeping and a stationary attitude reference, as in Antonello et al. 2019 Sec. VII); the force
        part is zero without station keeping.
        """
        _free_flyer(robot)
        return self._wrench(robot, check_q(robot, q), as_shaped(v, robot.nv, "v"))

    def _wrench(self, robot: SpaceManipulator, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:meth:`feedback` on checked arguments."""
        K = self._K
        t = K[0] @ _error_vector(q, K[-2]) - K[1] @ v[3:6]  # K[0] = -K1
        f = np.zeros(3)
        if self.station_keeping:
            R = robot.base_rotation(q)
            f = K[2] @ (R.T @ (q[:3] - K[-1])) - K[3] @ v[:3]  # K[2] = -K11
        return np.concatenate([f, t])


@dataclass(frozen=True)
class ControlOutput:
    """Result of :func:`coordinated_control`.

    Attributes:
        tau_arm: Joint torques [N m], (n_arm,).
        base_wrench: Wrench the base actuators must apply, base axes, about the base origin, (6,).
        feedback: The feedback part ``w_fb`` (6,) (zero in uncontrolled blocks).
        arm_reaction: The arm's wrench on the base ``(F_0, T_0)`` at the resulting motion, (6,).
        acceleration: The resulting ``a`` (nv,).
        mass_matrix: ``M(q)`` (nv, nv) if it was computed (some base block free), else None.
    """

    tau_arm: np.ndarray
    base_wrench: np.ndarray
    feedback: np.ndarray
    arm_reaction: np.ndarray
    acceleration: np.ndarray
    mass_matrix: np.ndarray | None = None

    def retarget(
        self, robot: SpaceManipulator, q: np.ndarray, wrench: npt.ArrayLike, data: pin.Data | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``computed_torque(robot, q, v, theta_ddot, base_wrench=wrench)`` at the same state, by linearity.

        ``M a + c = [w; tau]`` is linear in ``(a, w, tau)``: with the joint accelerations kept,
        ``a_B' = a_B + M_BB^-1 (w' - w)`` and ``tau' = tau + M_AB (a_B' - a_B)``.

        Args:
            robot: The SpaceManipulator of the call that made this output.
            q: Its configuration (nq,) (used only if the mass matrix was not kept).
            wrench: The base wrench actually applied, base axes, about the base origin (6,).
            data: Optional work buffer.

        Returns:
            ``(tau_arm (n_arm,), a (nv,))``, as :func:`computed_torque`.
        """
        w = as_shaped(wrench, 6, "wrench")
        M = self.mass_matrix
        if M is None:
            M = pin.crba(robot.model, data if data is not None else robot.create_data(), check_q(robot, q))
        da = solve_square(M[:6, :6], w - self.base_wrench, "M_BB", q)
        a = self.acceleration.copy()
        a[:6] += da
        return self.tau_arm + M[6:, :6] @ da, a


@dataclass(frozen=True)
class Actuation:
    """Which blocks of the base wrench the actuators provide (:func:`coordinated_control`).

    Attributes:
        force: Actuate the base force; ``None``: exactly when the controller keeps station
            (``controller.station_keeping``).
        torque: Actuate the base torque.
        given_wrench: Wrench on the blocks no actuator provides [N, N m], base axes, about the base
            origin, (6,) (only those blocks are used); ``None``: zero.

    Raises:
        ShapeError, InvalidParameter: ``given_wrench`` not 6 finite numbers.
    """

    force: bool | None = None
    torque: bool = True
    given_wrench: Any = None

    def __post_init__(self) -> None:
        """Check ``given_wrench`` once (stored as a read-only (6,) array)."""
        if self.given_wrench is not None:
            w = as_shaped(self.given_wrench, 6, "given_wrench").copy()
            if not np.all(np.isfinite(w)):
                raise InvalidParameter("given_wrench", w.tolist(), "must be finite")
            w.setflags(write=False)
            object.__setattr__(self, "given_wrench", w)


_ACTUATION = Actuation()


def coordinated_control(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    theta_ddot: npt.ArrayLike,
    controller: BaseController | None,
    *,
    actuation: Actuation = _ACTUATION,
    data: pin.Data | None = None,
) -> ControlOutput:
    """Computed torque for the arm plus the Antonello et al. 2019 base law with exact arm feedforward.

    In the controlled blocks the base moves as the isolated rigid base body under the feedback
    wrench ``w_fb`` of ``controller``; the other blocks carry ``actuation.given_wrench`` (e.g. zero
    force with wheels only, Sec. VI "Momentum exchange devices"). The joints get ``theta_ddot``.

    Args:
        robot: A free-flyer SpaceManipulator.
        q: Configuration (nq,).
        v: Velocity (nv,).
        theta_ddot: Wanted joint accelerations [rad/s^2], (n_arm,).
        controller: The :class:`BaseController`; None: free-floating (nothing controlled).
        actuation: :class:`Actuation`: the actuated blocks (force, torque) and the wrench on the
            others; default: torque actuated, force exactly with station keeping, zero elsewhere.
        data: Optional work buffer.

    Returns:
        The :class:`ControlOutput`; ``base_wrench = feedback - arm_reaction`` on controlled blocks.

    Raises:
        InvalidParameter: ``actuation`` not an :class:`Actuation`; bad states (as
            :func:`computed_torque`).
    """
    if not isinstance(actuation, Actuation):
        raise InvalidParameter("actuation", type(actuation).__name__, "must be an Actuation")
    _free_flyer(robot)
    q = check_q(robot, q)
    v = as_shaped(v, robot.nv, "v")
    th = as_shaped(theta_ddot, robot.n_arm, "theta_ddot")
    data = data if data is not None else robot.create_data()
    rows = actuated_rows(controller, actuation)
    _, Ib_mat, Ib_inv = _base_inertia(robot)
    return _coordinated(robot, q, v, th, controller, rows, actuation.given_wrench, data, (Ib_mat, Ib_inv))


def actuated_rows(controller: BaseController | None, actuation: Actuation = _ACTUATION) -> tuple[slice, slice]:
    """``(controlled, free)``: the rows of the base wrench the actuators provide and the others, as slices.

    The force block is rows ``0:3`` and the torque block ``3:6``, so both sets are contiguous
    (either may be empty). Without controller nothing is controlled; the force block is controlled
    when ``actuation.force`` says so (``None``: exactly with station keeping).
    """
    if controller is None:
        return _ROWS[False, False]
    force = controller.station_keeping if actuation.force is None else bool(actuation.force)
    return _ROWS[force, bool(actuation.torque)]


#: (controlled rows, free rows) of the base wrench for (force controlled?, torque controlled?).
_ROWS = {
    (False, False): (slice(0, 0), slice(0, 6)),
    (True, False): (slice(0, 3), slice(3, 6)),
    (False, True): (slice(3, 6), slice(0, 3)),
    (True, True): (slice(0, 6), slice(6, 6)),
}


def _coordinated(
    robot: SpaceManipulator,
    q: np.ndarray,
    v: np.ndarray,
    th: np.ndarray,
    controller: BaseController | None,
    rows: tuple[slice, slice],
    given: np.ndarray | None,
    data: pin.Data,
    inertia: tuple[np.ndarray, np.ndarray],
) -> ControlOutput:
    """:func:`coordinated_control` on checked arguments.

    Args:
        robot: A free-flyer SpaceManipulator.
        q: Configuration (nq,), checked (:func:`check_q`).
        v: Velocity (nv,), float64.
        th: Wanted joint accelerations [rad/s^2], (n_arm,), float64.
        controller: The :class:`BaseController` or None.
        rows: ``(controlled, free)`` row slices of the base wrench (:func:`actuated_rows`).
        given: Wrench on the free rows [N, N m], base axes, about the base origin (6,), or None (zero).
        data: Work buffer of ``robot.model``.
        inertia: The base body's spatial inertia matrix (6, 6) and its inverse (:func:`_base_inertia`).

    Returns:
        The :class:`ControlOutput` (controlled rows of ``w_fb`` and ``a_B`` kept, the others zero).
    """
    cs, fs = rows
    Ib_mat, Ib_inv = inertia
    w_fb = np.zeros(6)
    if controller is not None and cs.stop > cs.start:
        w_fb[cs] = controller._wrench(robot, q, v)[cs]
    # controlled blocks: isolated rigid base, I a + v x* I v = w_fb
    gyro = _gyroscopic(v[:6], Ib_mat @ v[:6])
    a_rigid = Ib_inv @ (w_fb - gyro)
    a = np.zeros(robot.nv)
    a[6:] = th
    a[cs] = a_rigid[cs]
    f_ext = np.zeros(6)
    if given is not None:
        f_ext[fs] = given[fs]
    tau = _rnea(robot, data, q, v, a, f_ext)
    M = None
    if fs.stop > fs.start:  # RNEA is linear in a: tau = r + M[:, free] a_free with M_ff a_free = -r_f
        M = pin.crba(robot.model, data, q).copy()  # full symmetric matrix (as mass_matrix)
        a[fs] = solve_square(M[fs, fs], -tau[fs], "M of the free base block", q)
        tau = tau + np.asfortranarray(M[:, fs]) @ a[fs]  # the layout M[:, index array] had: same BLAS path
    wrench = f_ext.copy()
    wrench[cs] = tau[cs]
    # base body: I_B a_B + v x* I_B v = tau_B + f_ext + (the arm's wrench), as base_reaction_wrench
    reaction = Ib_mat @ a[:6] + gyro - tau[:6] - f_ext
    return ControlOutput(tau[6:].copy(), wrench, w_fb, reaction, a, M)
