"""Velocity layouts of the literature and Pinocchio's.

Pinocchio (the toolkit's one convention), free-flyer:
``v = [v_B (3), omega_B (3), theta_dot (n)]``: linear velocity of the base
frame origin and angular velocity of the base, **both in base axes**.
Planar: ``v = [vx_B, vy_B, phi_dot, theta_dot]`` (base axes).

Titus 1998 (Eqs. 95-111), free-flyer:
``u = [v_0 (3), omega_0 (3), theta_dot]``: velocity of the *base centre of
mass* in **inertial** axes, base angular velocity in base axes.
Planar: ``u = [x_dot, y_dot, phi_dot, theta_dot]`` with ``(x, y)`` the base
CoM in inertial axes (Appendix C).

SPART, free-flyer: ``u = [omega_B (3), v_I (3), theta_dot]``: base angular
velocity in base axes first, then the linear velocity of the *base centre of
mass* in **inertial** axes (SPART's ``u0``; its ``r0`` is the base-link CoM).
Planar analogue: ``[phi_dot, x_dot, y_dot, theta_dot]`` of the base CoM.

Each layout is a linear map ``u = T(q) v``; mass matrices transform as
``M_u = T^{-T} M T^{-1}`` (kinetic energy is invariant) and accelerations as
``u_dot = T a + T_dot v``. See ``docs/conventions.md`` for a worked example.
Every converter also takes stacks: ``q`` (N, nq) with the other arrays (N, ...).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from smm_dynamics._checks import as_vector, check_q
from smm_dynamics.exceptions import InvalidParameter, ShapeError

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "LAYOUTS",
    "from_layout_acceleration",
    "from_layout_velocity",
    "layout_mass_matrix",
    "pinocchio_mass_matrix",
    "to_layout_acceleration",
    "to_layout_velocity",
    "transform",
]

#: Names of the supported layouts.
LAYOUTS = ("seed", "spart")


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _base_com(robot: SpaceManipulator) -> np.ndarray:
    """Base body centre of mass in base axes [m], shape (3,)."""
    return np.asarray(robot.base_inertia.lever, dtype=float)


def transform(
    robot: SpaceManipulator, q: npt.ArrayLike, layout: str, v: npt.ArrayLike | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """The map ``u = T(q) v`` of a layout, and ``T_dot v`` if ``v`` is given.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,).
        layout: ``"seed"`` or ``"spart"``.
        v: Optional Pinocchio velocity (nv,), for the acceleration term.

    Returns:
        ``T`` (nv, nv) and ``T_dot v`` (nv,) or None.
    """
    if layout not in LAYOUTS:
        raise InvalidParameter("layout", layout, f"expected one of {LAYOUTS}")
    q = check_q(robot, q)
    nv = robot.model.nv
    R = robot.base_rotation(q)
    T = np.eye(nv)
    Tdv = None if v is None else np.zeros(nv)
    if v is not None:
        v = as_vector(v, nv, "v")
    c = _base_com(robot)  # both layouts describe the base CoM (SPART: r0, u0 of the base link CoM)
    if robot.planar:
        R2 = R[:2, :2]
        S = np.array([[0.0, -1.0], [1.0, 0.0]])
        lin = np.zeros((2, 3))
        lin[:, :2] = R2
        lin[:, 2] = R2 @ np.array([-c[1], c[0]])  # phi_dot z x c
        rows = [0, 1] if layout == "seed" else [1, 2]
        T[:] = 0.0
        T[rows, :3] = lin
        T[2 if layout == "seed" else 0, 2] = 1.0
        T[3:, 3:] = np.eye(nv - 3)
        if v is not None:
            phid = v[2]
            vc = v[:2] + phid * np.array([-c[1], c[0]])
            Tdv[rows] = phid * (R2 @ S @ vc)
        return T, Tdv
    lin = np.hstack([R, -R @ _skew(c)])  # v_point_I = R (v_B + omega x c)
    T[:] = 0.0
    T[6:, 6:] = np.eye(nv - 6)
    if layout == "seed":
        T[0:3, 0:6] = lin
        T[3:6, 3:6] = np.eye(3)
        lin_rows = slice(0, 3)
    else:
        T[0:3, 3:6] = np.eye(3)
        T[3:6, 0:6] = lin
        lin_rows = slice(3, 6)
    if v is not None:
        w = v[3:6]
        Tdv[lin_rows] = R @ _skew(w) @ (v[:3] + np.cross(w, c))
    return T, Tdv


def _batched(fn: Callable[..., np.ndarray]) -> Callable[..., np.ndarray]:
    """Let ``fn(robot, q, *arrays, layout)`` take stacks: ``q`` (N, nq) and arrays with a leading N axis."""

    @functools.wraps(fn)
    def wrapper(robot: SpaceManipulator, q: npt.ArrayLike, *args: Any, **kwargs: Any) -> np.ndarray:
        if np.ndim(q) != 2:
            return fn(robot, q, *args, **kwargs)
        Q = np.asarray(q, dtype=float)
        arrays = [a for a in args if not isinstance(a, str)]
        options = [a for a in args if isinstance(a, str)]
        stacks = [np.asarray(a, dtype=float) for a in arrays]
        for a in stacks:
            if a.shape[:1] != Q.shape[:1]:
                raise ShapeError("arrays", f"({Q.shape[0]}, ...) to go with q of shape {Q.shape}", a.shape)
        if Q.shape[0] == 0:  # one evaluation at the neutral configuration gives the result's shape
            probe = fn(robot, robot.neutral(), *(np.zeros(a.shape[1:]) for a in stacks), *options, **kwargs)
            return np.empty((0, *probe.shape))
        return np.stack([fn(robot, Q[k], *(a[k] for a in stacks), *options, **kwargs) for k in range(Q.shape[0])])

    return wrapper


@_batched
def to_layout_velocity(robot: SpaceManipulator, q: npt.ArrayLike, v: npt.ArrayLike, layout: str = "seed") -> np.ndarray:
    """Pinocchio velocity ``v`` (nv,) to the layout's ``u`` (nv,)."""
    T, _ = transform(robot, q, layout)
    return T @ as_vector(v, robot.model.nv, "v")


@_batched
def from_layout_velocity(
    robot: SpaceManipulator, q: npt.ArrayLike, u: npt.ArrayLike, layout: str = "seed"
) -> np.ndarray:
    """The layout's velocity ``u`` (nv,) to Pinocchio's ``v`` (nv,)."""
    T, _ = transform(robot, q, layout)
    return np.linalg.solve(T, as_vector(u, robot.model.nv, "u"))


@_batched
def layout_mass_matrix(robot: SpaceManipulator, q: npt.ArrayLike, M: npt.ArrayLike, layout: str = "seed") -> np.ndarray:
    """Pinocchio mass matrix ``M`` (nv, nv) to the layout's: ``T^{-T} M T^{-1}``."""
    T, _ = transform(robot, q, layout)
    Ti = np.linalg.inv(T)
    return Ti.T @ np.asarray(M, dtype=float) @ Ti


@_batched
def pinocchio_mass_matrix(
    robot: SpaceManipulator, q: npt.ArrayLike, M_u: npt.ArrayLike, layout: str = "seed"
) -> np.ndarray:
    """The layout's mass matrix (nv, nv) back to Pinocchio's: ``T^T M_u T``."""
    T, _ = transform(robot, q, layout)
    return T.T @ np.asarray(M_u, dtype=float) @ T


@_batched
def to_layout_acceleration(
    robot: SpaceManipulator, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike, layout: str = "seed"
) -> np.ndarray:
    """Pinocchio acceleration ``a`` (nv,) at velocity ``v`` to the layout's ``u_dot = T a + T_dot v``."""
    T, Tdv = transform(robot, q, layout, v)
    return T @ as_vector(a, robot.model.nv, "a") + Tdv


@_batched
def from_layout_acceleration(
    robot: SpaceManipulator, q: npt.ArrayLike, v: npt.ArrayLike, u_dot: npt.ArrayLike, layout: str = "seed"
) -> np.ndarray:
    """The layout's acceleration ``u_dot`` (nv,) to Pinocchio's ``a``, at Pinocchio velocity ``v``."""
    T, Tdv = transform(robot, q, layout, v)
    return np.linalg.solve(T, as_vector(u_dot, robot.model.nv, "u_dot") - Tdv)
