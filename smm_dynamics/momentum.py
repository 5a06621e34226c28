"""System momenta, centre of mass and end-effector pose.

Angular momentum is taken about the *system* centre of mass, in world axes;
for zero linear momentum it equals the angular momentum about any point
(Titus 1998, Eq. 106 with p = 0).
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics import _checks
from smm_dynamics._checks import (
    _TOL2,
    _real_array,
    as_shaped,
    check_q,
    check_q_base,
    check_stack,
    finite_result,
    is_batch,
    real_finite,
    stack,
)
from smm_dynamics._work import buffer, thread_data, work
from smm_dynamics.exceptions import InvalidParameter, ShapeError, SingularConfiguration
from smm_dynamics.model.space_manipulator import SpaceManipulator, as_robot

__all__ = ["Momentum", "base_rotations", "com", "ee_pose", "ee_position", "free_floating_velocity", "momentum"]


_new_tuple = tuple.__new__
_F64 = np.dtype(np.float64)
_ND = np.ndarray
_CCM = pin.computeCentroidalMomentum  # one global look-up on the single-call path


class Momentum(NamedTuple):
    """Linear and angular momentum of the whole system.

    Attributes:
        linear: Linear momentum in world axes [kg m/s], shape (3,) (or (N, 3)).
        angular: Angular momentum about the system centre of mass, world axes
            [N m s], shape (3,) (or (N, 3)).
    """

    linear: np.ndarray
    angular: np.ndarray


def momentum(robot: SpaceManipulator, q: npt.ArrayLike, v: npt.ArrayLike, *, data: pin.Data | None = None) -> Momentum:
    """Linear and angular (about the system CoM) momentum, world axes.

    Args:
        robot: The SpaceManipulator.
        q: Configuration (nq,) or (N, nq).
        v: Velocity (nv,) or (N, nv).
        data: Optional work buffer.

    Returns:
        :class:`Momentum` with arrays (3,) or (N, 3).
    """
    nc = _checks.native  # the compiled checks, or None: the pure checks
    if nc is not None:  # the whole call in one C call; None for anything the path below must convert or refuse
        out = nc.call_halves(_CCM, Momentum, robot, data, q, v)
        if out is not None:
            return out
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.momentum")
    if type(q) is not _ND or q.ndim != 1:
        if is_batch(robot, q):
            return stack(robot, momentum, q, [(v, robot.nv, "v")], data=data)
    if nc is None or not nc.state_ok(q, robot.nq, robot.planar, _TOL2, robot.nv, v):
        q = check_q_base(robot, q)  # arm coordinates: through the result test (every body's momentum reads them)
        if type(v) is not _ND or v.dtype is not _F64 or v.shape != (robot.nv,):
            v = as_shaped(v, robot.nv, "v")
    if nc is None:
        d = thread_data(robot) if data is None else buffer(robot, data)
    else:  # the thread's buffer, or data= once checked, through the C cache of this thread's Work
        d = nc.buffer(robot, data, work, buffer)
    h = _CCM(robot.model, d, q, v).vector  # a fresh Force's (6,), kept alive by h
    if nc is not None:  # the result test and Momentum(h[:3], h[3:]) in one C call; None if h is not finite
        out = nc.finite_halves(h, Momentum)
        if out is not None:
            return out
    if not math.isfinite(sum(h.tolist())):  # NaN or inf iff an entry is (or on overflow: the exact test)
        finite_result(h, q=q, v=v)
    return _new_tuple(Momentum, (h[:3], h[3:]))  # Momentum(...) without its Python-level __new__


def com(robot: SpaceManipulator, q: npt.ArrayLike, *, data: pin.Data | None = None) -> np.ndarray:
    """System centre of mass in world [m], shape (3,) or (N, 3)."""
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.com")
    if is_batch(robot, q):
        return stack(robot, com, q, data=data)
    q = check_q(robot, q)  # exact: a test of the result would cost more than the sum over q it saves
    return pin.centerOfMass(robot.model, thread_data(robot) if data is None else buffer(robot, data), q, False)


def ee_pose(robot: SpaceManipulator, q: npt.ArrayLike, *, data: pin.Data | None = None) -> pin.SE3 | np.ndarray:
    """Pose of the end-effector frame in world.

    Returns:
        A ``pin.SE3`` for one configuration; for a batch (N, nq), the homogeneous
        matrices, shape (N, 4, 4).
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.ee_pose")
    if is_batch(robot, q):
        return stack(robot, lambda r, qi, data: ee_pose(r, qi, data=data).homogeneous, q, data=data)
    q = check_q(robot, q)  # exact: the pose does not read the coordinates of another arm
    data = thread_data(robot) if data is None else buffer(robot, data)
    fid = robot.ee_frame_id
    pin.forwardKinematics(robot.model, data, q)
    return pin.updateFramePlacement(robot.model, data, fid).copy()


def ee_position(robot: SpaceManipulator, q: npt.ArrayLike, *, data: pin.Data | None = None) -> np.ndarray:
    """End-effector frame origin in world [m], shape (3,) or (N, 3)."""
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm_dynamics.momentum.ee_position")
    if is_batch(robot, q):
        return stack(robot, ee_position, q, data=data)
    return ee_pose(robot, q, data=data).translation.copy()


def base_rotations(robot: SpaceManipulator, Q: np.ndarray) -> np.ndarray:
    """Base-to-world rotation matrices of a stack of configurations (N, nq), vectorised: (N, 3, 3)."""
    N = Q.shape[0]
    R = np.zeros((N, 3, 3))
    if robot.planar:
        c, s_ = Q[:, 2], Q[:, 3]
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s_, s_, c, 1.0
        return R
    x, y, z, w = Q[:, 3], Q[:, 4], Q[:, 5], Q[:, 6]
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - z * w)
    R[:, 0, 2] = 2 * (x * z + y * w)
    R[:, 1, 0] = 2 * (x * y + z * w)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - x * w)
    R[:, 2, 0] = 2 * (x * z - y * w)
    R[:, 2, 1] = 2 * (y * z + x * w)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def _base_momenta(
    robot: SpaceManipulator, Q: np.ndarray, lin: np.ndarray, ang: np.ndarray, c: np.ndarray
) -> np.ndarray:
    """Requested momenta as spatial momenta at the base frame, base axes: the base rows of ``M v``.

    Args:
        robot: The SpaceManipulator.
        Q: Configurations (N, nq).
        lin: Linear momenta, world axes, (N, 3).
        ang: Angular momenta about the system CoM, world axes, (N, 3).
        c: System centres of mass in world [m], (N, 3).

    Returns:
        ``[P_B (3), L_B (3)]`` (spatial) or ``[P_Bx, P_By, L_Bz]`` (planar), shape (N, nb), where
        ``L_B = L_c + (c - o_B) x P`` is taken about the base frame origin ``o_B``.
    """
    R = base_rotations(robot, Q)
    o = np.zeros_like(c)
    k = 2 if robot.planar else 3
    o[:, :k] = Q[:, :k]
    L = ang + np.cross(c - o, lin)
    RT = np.swapaxes(R, 1, 2)
    hb = np.concatenate([(RT @ lin[:, :, None])[:, :, 0], (RT @ L[:, :, None])[:, :, 0]], axis=1)
    return hb[:, [0, 1, 5]] if robot.planar else hb


def _theta_dots(robot: SpaceManipulator, theta_dot: npt.ArrayLike, Q: np.ndarray, batch: bool) -> np.ndarray:
    """Joint rates (n_arm,) or (N, n_arm) as a finite (N, n_arm) array for the N configurations ``Q``."""
    TH = _real_array(theta_dot, "theta_dot")
    N, n = Q.shape[0], robot.n_arm
    if TH.shape == (n,):
        TH = np.broadcast_to(TH, (N, n))
    if TH.shape != (N, n):
        want = f"({n},) or ({N}, {n}) to go with q of shape {Q.shape}" if batch else f"({n},)"
        raise ShapeError("theta_dot", want, np.shape(theta_dot))
    if not np.isfinite(TH).all():
        bad = int(np.argwhere(~np.isfinite(TH).all(axis=1))[0, 0])
        raise InvalidParameter(f"theta_dot[{bad}]" if batch else "theta_dot", TH[bad].tolist(), "must be finite")
    return TH


def _requested(robot: SpaceManipulator, momentum: Momentum, N: int) -> tuple[np.ndarray, np.ndarray]:
    """Linear and angular momenta of a requested :class:`Momentum`, each finite (N, 3), world axes."""
    want = f"Momentum with linear, angular of shape (3,) or ({N}, 3)"
    parts = []
    for field in ("linear", "angular"):
        if not hasattr(momentum, field):  # e.g. a plain (linear, angular) tuple
            raise ShapeError("momentum", want, np.shape(real_finite(momentum, "momentum")))
        x = real_finite(getattr(momentum, field), f"momentum.{field}")  # 10**400, text, NaN: named
        if x.shape not in ((3,), (N, 3)):
            raise ShapeError(f"momentum.{field}", f"(3,) or ({N}, 3)", x.shape)
        parts.append(np.broadcast_to(x, (N, 3)))
    lin, ang = parts
    if robot.planar and (np.abs(lin[:, 2]).max(initial=0) > 0 or np.abs(ang[:, :2]).max(initial=0) > 0):
        warnings.warn(
            "free_floating_velocity: planar model, the components linear z and angular x, y of "
            "the requested momentum cannot be imposed and are ignored",
            stacklevel=3,
        )
    return lin, ang


def free_floating_velocity(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    theta_dot: npt.ArrayLike,
    *,
    momentum: Momentum | None = None,
    data: pin.Data | None = None,
) -> np.ndarray:
    """Full velocity of a free-floating SMM from its joint rates and its (conserved) momentum.

    Solves the base rows of ``M v = h_B`` for the base velocity, where ``h_B`` is
    the total spatial momentum at the base frame (zero by default: Titus 1998,
    Eqs. 113-120; a non-zero momentum is the case Titus 1998 leaves as future work).

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), Pinocchio layout, (nq,) or (N, nq).
        theta_dot: Arm joint rates [rad/s or m/s], (n_arm,) or (N, n_arm).
        momentum: Requested momentum (default zero): ``linear`` in world axes
            [kg m/s] and ``angular`` about the system centre of mass in world axes
            [N m s], each (3,) or (N, 3). For planar models only the in-plane
            components ``linear x, y`` and ``angular z`` can be imposed; non-zero
            other components are ignored with a warning.
        data: Optional work buffer.

    Returns:
        ``v``, (nv,) or (N, nv): ``[v_B, omega_B (base axes), theta_dot]`` (planar
        ``[vx_B, vy_B, phi_dot, theta_dot]``) with ``v[n_base_v:] == theta_dot``.

    Raises:
        ShapeError: Bad shapes, or ``theta_dot`` / momenta stacks whose size
            differs from that of ``q``.
        InvalidParameter: Non-finite values or a non-unit base attitude.
        SingularConfiguration: The base block of the mass matrix is singular
            (impossible for a validated model).
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.free_floating_velocity")
    nv = robot.nv
    Q, batch = check_stack(robot, q, budget=("free_floating_velocity", 8 * (robot.n_base_v * nv + 2 * nv + 6)))
    N = Q.shape[0]
    nb = robot.n_base_v
    TH = _theta_dots(robot, theta_dot, Q, batch)
    if momentum is not None:
        lin, ang = _requested(robot, momentum, N)
    data = buffer(robot, data)
    model = robot.model
    Mb = np.empty((N, nb, model.nv))
    C = np.empty((N, 3)) if momentum is not None else None
    for i in range(N):
        Mb[i] = pin.crba(model, data, Q[i])[:nb]
        if C is not None:
            C[i] = pin.centerOfMass(model, data, Q[i], False)
    Mbb, Mbm = Mb[:, :, :nb], Mb[:, :, nb:]
    rhs = -(Mbm @ TH[:, :, None])[:, :, 0]
    if C is not None:
        rhs += _base_momenta(robot, Q, lin, ang, C)
    try:
        vb = np.linalg.solve(Mbb, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        vb = np.full_like(rhs, np.nan)
    if not np.isfinite(vb).all():  # never for a valid model: M_bb is the locked inertia of the system
        s = np.linalg.svd(Mbb, compute_uv=False)[:, -1]
        i = int(np.argmin(s))
        raise SingularConfiguration(Q[i], float(s[i]), "base block of the mass matrix (locked system inertia)")
    V = np.concatenate([vb, TH], axis=1)
    return V if batch else V[0]
