"""Floating-base dynamics of an SMM on Pinocchio's algorithms (CRBA, RNEA, ABA), zero gravity.

All functions take Pinocchio vectors of ``robot.model`` (see
:mod:`smm_dynamics.model.space_manipulator`): ``q`` (nq,), ``v``, ``a``, ``tau`` (nv,).
The equations of motion are ``M(q) a + c(q, v) = tau + J_B(q)^T w_B`` where
``w_B`` is an optional external wrench on the base. Each function also accepts
stacks ``q`` (N, nq) with ``v``/``a``/``tau`` (N, nv) and returns a leading N axis.

Pass ``data=robot.create_data()`` to reuse a work buffer in loops (creating one
costs about 20 µs); results are always fresh arrays.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from smm_dynamics._checks import as_shaped, as_vector, check_q, finite_result, is_batch, stack

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "base_wrench_forces",
    "forward_dynamics",
    "inverse_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "nonlinear_effects",
]


def base_wrench_forces(robot: SpaceManipulator, base_wrench: Any) -> pin.StdVec_Force:
    """Pinocchio ``fext`` vector holding a wrench on the base.

    Args:
        robot: The SpaceManipulator.
        base_wrench: ``[force (3), torque (3)]`` on the base, in base axes, about
            the base frame origin [N, N m], shape (6,). For planar models only
            ``fx, fy, tau_z`` do work; the other components are carried by the
            planar constraint.

    Returns:
        ``fext`` of length ``model.njoints``, in joint-local frames.
    """
    w = as_vector(base_wrench, 6, "base_wrench")
    fext = pin.StdVec_Force()
    fext.extend(pin.Force.Zero() for _ in range(robot.model.njoints))
    # the base body frame coincides with the root joint frame (placement identity)
    fext[1] = pin.Force(w[:3], w[3:])
    return fext


def _with_wrench(
    algorithm: Any,
    robot: SpaceManipulator,
    data: pin.Data | None,
    q: np.ndarray,
    v: np.ndarray,
    x: np.ndarray,
    wrench: Any,
) -> np.ndarray:
    """``algorithm(model, data, q, v, x[, fext])`` (ABA or RNEA) with the optional base wrench, result copied."""
    data = data if data is not None else robot.create_data()
    if wrench is None:
        return algorithm(robot.model, data, q, v, x).copy()
    return algorithm(robot.model, data, q, v, x, base_wrench_forces(robot, wrench)).copy()


def mass_matrix(robot: SpaceManipulator, q: Any, *, data: pin.Data | None = None) -> np.ndarray:
    """Joint-space mass matrix ``M(q)``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,) or (N, nq).
        data: Optional work buffer from ``robot.create_data()``.

    Returns:
        ``M``, symmetric positive definite, shape (nv, nv) or (N, nv, nv), in
        Pinocchio's velocity layout (base linear and angular velocity in base axes first).
    """
    if is_batch(robot, q):
        return stack(robot, mass_matrix, q)
    q = check_q(robot, q)
    data = data if data is not None else robot.create_data()
    return pin.crba(robot.model, data, q).copy()


def nonlinear_effects(robot: SpaceManipulator, q: Any, v: Any, *, data: pin.Data | None = None) -> np.ndarray:
    """Coriolis and centrifugal generalized forces ``c(q, v)`` (gravity is zero).

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,) or (N, nq).
        v: Velocity (nv,) or (N, nv).
        data: Optional work buffer.

    Returns:
        ``c``, shape (nv,) or (N, nv).
    """
    if is_batch(robot, q):
        return stack(robot, nonlinear_effects, q, [(v, robot._nv, "v")])
    q = check_q(robot, q)
    v = as_shaped(v, robot._nv, "v")
    data = data if data is not None else robot.create_data()
    return finite_result(pin.nonLinearEffects(robot.model, data, q, v).copy(), v=v)


def forward_dynamics(
    robot: SpaceManipulator, q: Any, v: Any, tau: Any, base_wrench: Any = None, *, data: pin.Data | None = None
) -> np.ndarray:
    """Acceleration from efforts (ABA): solves ``M a + c = tau + J_B^T w_B``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,) or (N, nq).
        v: Velocity (nv,) or (N, nv).
        tau: Generalized efforts (nv,) or (N, nv): base rows are a generalized
            force on the root joint (base axes), arm rows joint torques/forces [N m or N].
        base_wrench: Optional external wrench ``[force, torque]`` on the base, in
            base axes about the base frame origin, (6,) or (N, 6).
        data: Optional work buffer.

    Returns:
        ``a``, shape (nv,) or (N, nv).
    """
    nv = robot._nv
    if is_batch(robot, q):
        return stack(robot, forward_dynamics, q, [(v, nv, "v"), (tau, nv, "tau"), (base_wrench, 6, "base_wrench")])
    q = check_q(robot, q)
    v = as_shaped(v, nv, "v")
    tau = as_shaped(tau, nv, "tau")
    return finite_result(_with_wrench(pin.aba, robot, data, q, v, tau, base_wrench), v=v, tau=tau)


def inverse_dynamics(
    robot: SpaceManipulator, q: Any, v: Any, a: Any, base_wrench: Any = None, *, data: pin.Data | None = None
) -> np.ndarray:
    """Efforts from acceleration (RNEA): ``tau = M a + c - J_B^T w_B``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,) or (N, nq).
        v: Velocity (nv,) or (N, nv).
        a: Acceleration (nv,) or (N, nv).
        base_wrench: Optional external wrench on the base (see :func:`forward_dynamics`).
        data: Optional work buffer.

    Returns:
        ``tau``, shape (nv,) or (N, nv). For a free-floating SMM (no base
        actuation) the base rows must vanish for ``a`` to be feasible.
    """
    nv = robot._nv
    if is_batch(robot, q):
        return stack(robot, inverse_dynamics, q, [(v, nv, "v"), (a, nv, "a"), (base_wrench, 6, "base_wrench")])
    q = check_q(robot, q)
    v = as_shaped(v, nv, "v")
    a = as_shaped(a, nv, "a")
    return finite_result(_with_wrench(pin.rnea, robot, data, q, v, a, base_wrench), v=v, a=a)


def kinetic_energy(robot: SpaceManipulator, q: Any, v: Any, *, data: pin.Data | None = None) -> float | np.ndarray:
    """Kinetic energy ``1/2 v^T M v`` [J]: a float, or shape (N,) for a batch."""
    if is_batch(robot, q):
        return stack(robot, kinetic_energy, q, [(v, robot._nv, "v")])
    q = check_q(robot, q)
    v = as_vector(v, robot._nv, "v")
    data = data if data is not None else robot.create_data()
    return float(pin.computeKineticEnergy(robot.model, data, q, v))
