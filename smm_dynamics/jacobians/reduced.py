"""Reduced equations of motion in the actuated coordinates (Titus 1998, Appendix B.2, Eqs. 297-305).

Partition Pinocchio's ``M a + c = tau`` into unactuated coordinates ``q1``
(generalized force zero) and actuated ones ``q2``. Eliminating ``a1`` with the
top rows (Eq. 299) and ``v1`` with the momentum constraint (Eq. 302) gives

    M~ a2 + c~ = tau2,   M~ = M22 - M21 M11^-1 M12         (Eq. 304)
                          c~ = c2 - M21 M11^-1 c1           (Eq. 305 times q2_dot)

where ``c = c(q, v)`` (Pinocchio's ``nonLinearEffects``) is evaluated at the full
velocity ``v`` on the momentum manifold. Eq. 305's matrix form
``C~ = C22 - M21 M11^-1 C12 - (C21 - M21 M11^-1 C11) M11^-1 M12`` times ``q2_dot`` is
exactly this vector, because ``C q_dot = c`` and ``q1_dot = -M11^-1 M12 q2_dot``.
The elimination of ``a1`` needs only ``tau1 = 0``, so the same formula holds for a
non-zero conserved momentum once ``v`` is the velocity with that momentum.

* Free-floating: ``q1`` = the whole base (``n_base_v`` coordinates), ``q2`` = the
  arm joints; momentum zero by default (:func:`smm_dynamics.momentum.free_floating_velocity`).
* Attitude-controlled: ``q1`` = the base translation (3 spatial, 2 planar),
  ``q2 = [omega_B, theta]`` (base angular velocity in base axes, then the joints),
  with zero linear momentum; ``tau2`` = ``[base torque (base axes), joint efforts]``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics._checks import check_stack
from smm_dynamics._work import buffer
from smm_dynamics.jacobians._args import check_rates
from smm_dynamics.jacobians._batch import collect
from smm_dynamics.jacobians._inverse import solve_batched
from smm_dynamics.model.space_manipulator import SpaceManipulator, as_robot
from smm_dynamics.momentum import Momentum, free_floating_velocity

__all__ = ["ReducedDynamics", "attitude_controlled_reduced_dynamics", "reduced_dynamics"]


class ReducedDynamics(NamedTuple):
    """Reduced equations of motion ``M_tilde a2 + c_tilde = tau2``.

    Attributes:
        M_tilde: Symmetric positive definite, ``(n2, n2)`` or ``(N, n2, n2)``.
        c_tilde: Velocity-dependent generalized forces, ``(n2,)`` or ``(N, n2)``
            [N m or N].
    """

    M_tilde: np.ndarray
    c_tilde: np.ndarray


def _reduce(
    robot: SpaceManipulator, Q: np.ndarray, V: np.ndarray, n1: int, data: pin.Data | None
) -> tuple[np.ndarray, ...]:
    """Eqs. 304-305 for stacks: the first ``n1`` velocity coordinates are unactuated (zero force).

    Args:
        robot: The SpaceManipulator.
        Q: Checked configurations (N, nq).
        V: Full velocities on the momentum manifold (N, nv).
        n1: Number of unactuated coordinates.
        data: Optional work buffer.

    Returns:
        ``(M_tilde (N, n2, n2), c_tilde (N, n2))`` with ``n2 = nv - n1``.
    """
    model = robot.model
    data = buffer(robot, data)
    M = collect(robot, Q, data=data, n_rows=model.nv)
    c = np.empty((Q.shape[0], model.nv))
    for i in range(Q.shape[0]):  # assign at once: Pinocchio may return a view of its work buffer
        c[i] = pin.nonLinearEffects(model, data, Q[i], V[i])
    M11, M12, M21, M22 = M[:, :n1, :n1], M[:, :n1, n1:], M[:, n1:, :n1], M[:, n1:, n1:]
    rhs = np.concatenate([M12, c[:, :n1, None]], axis=2)
    X = solve_batched(M11, rhs, Q, "unactuated block of the mass matrix")
    Mt = M22 - M21 @ X[:, :, :-1]
    Mt = 0.5 * (Mt + np.swapaxes(Mt, 1, 2))
    ct = c[:, n1:] - (M21 @ X[:, :, -1:])[:, :, 0]
    return Mt, ct


def reduced_dynamics(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    theta_dot: npt.ArrayLike,
    *,
    momentum: Momentum | None = None,
    data: pin.Data | None = None,
) -> ReducedDynamics:
    """Free-floating equations of motion in the arm coordinates (Titus 1998, Eqs. 297-305).

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), (nq,) or (N, nq).
        theta_dot: Arm joint rates [rad/s or m/s], (n_arm,) or (N, n_arm).
        momentum: Conserved system momentum (default zero), see
            :func:`smm_dynamics.momentum.free_floating_velocity`.
        data: Optional work buffer.

    Returns:
        :class:`ReducedDynamics` ``(M_tilde (n_arm, n_arm), c_tilde (n_arm,))``
        (leading N axis for a batch) with ``M_tilde theta_ddot + c_tilde = tau``
        for joint efforts ``tau`` [N m or N] and no force or torque on the base;
        ``M_tilde`` [kg m^2, kg m or kg], symmetric positive definite.

    Raises:
        ShapeError: Bad shapes, or a ``theta_dot`` stack whose size differs from ``q``'s.
        InvalidParameter: Non-finite values or a non-unit base attitude (the row
            of a stack is named).
        SingularConfiguration: The base block of the mass matrix is singular
            (impossible for a validated model).
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.reduced_dynamics")
    Q, batch = check_stack(robot, q)
    TH = check_rates(theta_dot, robot.n_arm, Q.shape[0], batch, "theta_dot")
    V = free_floating_velocity(robot, Q, TH, momentum=momentum, data=data)
    Mt, ct = _reduce(robot, Q, V, robot.n_base_v, data)
    return ReducedDynamics(Mt, ct) if batch else ReducedDynamics(Mt[0], ct[0])


def _attitude_controlled_velocity(
    robot: SpaceManipulator, Q: np.ndarray, rates: np.ndarray, data: pin.Data | None = None
) -> np.ndarray:
    """Full velocity with zero linear momentum from the attitude-controlled inputs.

    Args:
        robot: The SpaceManipulator.
        Q: Checked configurations, shape (N, nq).
        rates: ``[omega_B (base axes) [rad/s], theta_dot]``, shape (N, k + n_arm).
        data: Optional work buffer.

    Returns:
        ``v`` (N, nv): the base linear velocity (base axes) [m/s] solved from the
        linear-momentum rows of ``M v = 0`` (Titus 1998, Eq. 140 with ``p = 0``), then ``rates``.
    """
    nl = robot.n_base_v - (1 if robot.planar else 3)
    Ml = collect(robot, Q, data=data, n_rows=nl)
    vl = solve_batched(Ml[:, :, :nl], -(Ml[:, :, nl:] @ rates[:, :, None]), Q, "linear block of the mass matrix")
    return np.concatenate([vl[:, :, 0], rates], axis=1)


def attitude_controlled_reduced_dynamics(
    robot: SpaceManipulator, q: npt.ArrayLike, rates: Any, *, data: pin.Data | None = None
) -> ReducedDynamics:
    """Equations of motion with the base translation eliminated (zero linear momentum).

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), (nq,) or (N, nq).
        rates: ``[omega_B, theta_dot]``: base angular velocity in base axes [rad/s]
            (3 spatial; planar 1, ``phi_dot``) then arm joint rates; shape
            (k + n_arm,) or (N, k + n_arm).
        data: Optional work buffer.

    Returns:
        :class:`ReducedDynamics` with ``M_tilde`` (k + n_arm, k + n_arm) and
        ``c_tilde`` (k + n_arm,): ``M_tilde [omega_dot_B, theta_ddot] + c_tilde =
        [torque on the base (base axes) [N m], joint efforts]``; leading N axis
        for a batch.

    Raises:
        ShapeError, InvalidParameter, SingularConfiguration: As :func:`reduced_dynamics`.
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.jacobians.attitude_controlled_reduced_dynamics")
    Q, batch = check_stack(robot, q)
    k = 1 if robot.planar else 3
    R = check_rates(rates, k + robot.n_arm, Q.shape[0], batch, "rates")
    V = _attitude_controlled_velocity(robot, Q, np.ascontiguousarray(R), data)
    Mt, ct = _reduce(robot, Q, V, robot.n_base_v - k, data)
    return ReducedDynamics(Mt, ct) if batch else ReducedDynamics(Mt[0], ct[0])
