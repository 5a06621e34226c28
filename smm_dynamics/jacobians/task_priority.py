"""Task-priority matrices of Reduced Base Torque Control (Titus 1998, Section 5.3.2, Eqs. 231-249).

Inputs ``q_dot = [omega_B, theta_dot]`` (Eq. 231): base angular velocity in base
axes [rad/s] (3 spatial, 1 planar) and the arm joint rates.

* ``J1`` (Eq. 233): end-effector velocity with zero linear momentum, i.e. the
  attitude-controlled Jacobian, task rows in world axes.
* ``J2`` (Eq. 235): total angular momentum with zero linear momentum, so that
  ``h = J2 q_dot``. Reading taken: Titus 1998 writes ``h`` in base-frame components;
  here ``J2`` gives it in **world axes** (the convention of
  :func:`smm_dynamics.momentum`), i.e. ``R_I^0`` times Titus's (1998) matrix. With
  zero linear momentum the angular momentum is the same about every point
  (Eq. 106). Planar models: one row, the z component. Computed as the angular rows of
  Pinocchio's centroidal momentum map at the columns ``[omega_B, theta_dot]``: those rows do
  not depend on the base linear velocity, so eliminating it (Eq. 235) changes nothing.
* ``J2_hat = J2 (U - J1^# J1)`` (Eq. 236).
* Pseudoinverses cut singular values below ``RCOND`` (1e-10) times the matrix scale
  (App. D.1: "some cutoff value must exist"): a ``J2_hat`` that vanishes up to rounding
  (no null space of ``J1`` left) gives ``q_dot_2 = 0`` instead of inverted noise.
* Eq. 236: ``q_dot_1 = J1^# r_dot``, ``q_dot_2 = -J2_hat^# J2 q_dot_1``.
* Eq. 238 as printed reads ``J1^# - k J2_hat^# J2 J1``; the derivation that
  follows (Eq. 239) uses ``J2 J1^#``, which is the reading taken:
  ``q_dot = q_dot_1 + k q_dot_2``.
* Eq. 249: ``k = sigma_min(J2_hat(theta)) / max_theta sigma_min(J2_hat(theta))``.
* The matrices do not depend on the base position (translation of the whole system). A base
  farther than :data:`FAR` (1 km) from the origin is moved to it before evaluation (exact), so that
  huge base positions (1e300 m) lose no digits and cannot overflow; nearer bases are evaluated where
  they are (their rounding, ``|p| eps <= 2.2e-13`` m, stays below the 1e-12 at which Jacobians are
  compared), which keeps every ordinary result bit for bit as before.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics._checks import check_stack
from smm_dynamics._work import buffer
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.jacobians._args import as_float, joint_box
from smm_dynamics.jacobians._batch import collect_centroidal
from smm_dynamics.jacobians._core import attitude_controlled_from
from smm_dynamics.jacobians._frames import Frames, frame_ids, task_layout
from smm_dynamics.model.space_manipulator import SpaceManipulator, as_robot

__all__ = [
    "FAR",
    "RCOND",
    "TaskPriority",
    "TaskPriorityRates",
    "sr_inverse",
    "task_priority",
    "task_priority_normaliser",
    "task_priority_rates",
]


class TaskPriority(NamedTuple):
    """Task-priority matrices at one configuration (or a stack, leading N axis).

    Attributes:
        J1: ``(m, k + n_arm)``: end-effector velocity (world axes) per ``[omega_B, theta_dot]``.
        J2: ``(a, k + n_arm)``: angular momentum (world axes, [N m s]) per
            ``[omega_B, theta_dot]``; ``a = 3`` spatial, 1 planar.
        J2_hat: ``(a, k + n_arm)``: ``J2 (U - J1^# J1)``.
        sigma_min_J2_hat: Smallest singular value of ``J2_hat``, float or (N,).
        k: Scale factor of Eq. 249 in ``[0, 1]``, float or (N,).
    """

    J1: np.ndarray
    J2: np.ndarray
    J2_hat: np.ndarray
    sigma_min_J2_hat: Any
    k: Any


class TaskPriorityRates(NamedTuple):
    """Input rates of Eqs. 236-238, each ``(k + n_arm,)`` or ``(N, k + n_arm)``.

    Attributes:
        q_dot_1: ``J1^# r_dot`` (task one).
        q_dot_2: ``-J2_hat^# J2 q_dot_1`` (task two, in the null space of ``J1``).
        q_dot: ``q_dot_1 + k q_dot_2``.
    """

    q_dot_1: np.ndarray
    q_dot_2: np.ndarray
    q_dot: np.ndarray


#: Relative cutoff of the pseudoinverses: singular values below ``RCOND`` times the scale of the
#: matrix (``J1``: its own largest singular value; ``J2_hat``: the largest of ``J2``) are treated
#: as zero (Titus 1998, App. D.1: "some cutoff value must exist"). Without it a ``J2_hat`` that is zero
#: up to rounding (no null space of ``J1`` left, e.g. a planar pose task of a 2-link arm) would be
#: inverted as noise and wreck task one.
RCOND = 1e-10


#: Base distance [m] (largest coordinate) beyond which :func:`task_priority` evaluates its matrices
#: with the base moved to the origin (exact: they do not depend on the base position).
FAR = 1e3


def _pinv(A: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """Pseudoinverse of a matrix or stack, cutoff :data:`RCOND` times ``scale`` (default sigma_max(A))."""
    U, sv, Vt = np.linalg.svd(A, full_matrices=False)
    ref = sv[..., :1] if scale is None else np.asarray(scale, dtype=float)[..., None]
    keep = sv > RCOND * ref
    inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
    return np.swapaxes(Vt, -1, -2) @ (inv[..., :, None] * np.swapaxes(U, -1, -2))


def _matrices(
    robot: SpaceManipulator, Q: np.ndarray, task: str, data: pin.Data | None, ee_frame: Frames = None
) -> tuple[np.ndarray, ...]:
    """``J1``, ``J2``, ``J2_hat`` stacked (N, ., k + n_arm), from the centroidal momentum map.

    ``J1`` is the attitude-controlled Jacobian (the same computation as
    :func:`~smm_dynamics.jacobians.attitude_controlled_jacobian`). ``J2``: the angular rows of
    the centroidal map ``A`` do not depend on the base linear velocity (``A_wv = 0``), so the
    angular momentum about the system CoM (world axes) with the linear momentum eliminated is
    ``A_w,rest [omega_B; theta_dot]``, i.e. Eq. 235 in world axes.
    """
    fids = frame_ids(robot, ee_frame)
    rows, E = task_layout(robot, task, len(fids))
    k = 1 if robot.planar else 3
    nl = robot.n_base_v - k
    Q0 = Q
    if np.abs(Q[:, :nl]).max(initial=0.0) > FAR:
        Q0 = Q.copy()
        Q0[:, :nl] = 0.0  # base at the origin: exact, see _check_finite
    A, J6 = collect_centroidal(robot, Q0, data=data, fids=fids)
    J1 = attitude_controlled_from(robot, A, J6[:, rows], E, Q0, False)
    J2 = A[:, nl:, nl:]
    if not math.isfinite(J1.sum() + J2.sum()):  # cheap test first (a finite sum means finite entries)
        _check_finite(Q, J1, J2)
    P = np.eye(J1.shape[-1]) - _pinv(J1) @ J1
    J2_hat = J2 @ P
    if not math.isfinite(J2_hat.sum()):
        _check_finite(Q, J2_hat)
    return J1, J2, J2_hat


def _check_finite(Q: np.ndarray, *mats: np.ndarray) -> None:
    """InvalidParameter naming the first configuration (row of ``Q``) whose matrices ``mats`` are not all finite.

    ``J1``, ``J2`` and ``J2_hat`` do not depend on the base position (a rigid translation of the
    whole system changes neither the end-effector velocity in world axes nor the angular momentum
    about the CoM), so :func:`_matrices` evaluates them with the base at the origin when it is
    farther than :data:`FAR`: a base 1e300 m away loses no digits and does not overflow. What is
    left non-finite comes from other coordinates (a prismatic joint extended beyond the double
    range) and is refused here, before the SVDs.
    """
    bad = ~np.logical_and.reduce([np.isfinite(M).all(axis=(1, 2)) for M in mats])
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidParameter(
            f"q[{i}]" if len(Q) > 1 else "q", Q[i].tolist(), "gives non-finite task-priority matrices (overflow)"
        )


def task_priority(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
    *,
    task: str = "position",
    normaliser: float | None = None,
    ee_frame: Frames = None,
    data: pin.Data | None = None,
) -> TaskPriority:
    """``J1``, ``J2``, ``J2_hat`` of Eqs. 233-236 and the scale factor ``k`` of Eq. 249.

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), (nq,) or (N, nq).
        task: ``"position"`` or ``"pose"`` (rows of ``J1``).
        normaliser: ``max_theta sigma_min(J2_hat)`` of Eq. 249 (a constant of the
            SMM and task). Default: computed by :func:`task_priority_normaliser`
            with its defaults (a joint-space scan, tens of milliseconds), so pass
            it in loops.
        ee_frame: End-effector frame name, or a sequence of names whose task rows
            are stacked in ``J1`` (default ``robot.ee_frame``; see
            :func:`~smm_dynamics.jacobians.generalized_jacobian`).
        data: Optional work buffer.

    Returns:
        :class:`TaskPriority`; ``k = min(1, sigma_min(J2_hat) / normaliser)``. The matrices are
        evaluated with the base at the origin when it is farther than :data:`FAR` (they do not
        depend on the base position), so any finite base position, 1e300 m included, gives the
        matrices of the base at the origin up to rounding.

    Raises:
        ShapeError, InvalidParameter: Bad ``q`` (wrong shape, non-finite, attitude not unit); a
            configuration whose matrices overflow (e.g. a prismatic joint beyond the double
            range), naming the row of a stack; a non-positive or non-finite ``normaliser``.
        UnknownFrame: ``ee_frame`` is not a frame of the model.
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.jacobians.task_priority")
    Q, batch = check_stack(robot, q)
    J1, J2, J2_hat = _matrices(robot, Q, task, data, ee_frame)
    s = np.linalg.svd(J2_hat, compute_uv=False)[:, -1]
    if normaliser is None:
        normaliser = task_priority_normaliser(robot, task=task, ee_frame=ee_frame)
    normaliser = float(normaliser)
    if not np.isfinite(normaliser) or normaliser <= 0:
        raise InvalidParameter("normaliser", normaliser, "must be finite and > 0")
    k = np.clip(s / normaliser, 0.0, 1.0)
    if batch:
        return TaskPriority(J1, J2, J2_hat, s, k)
    return TaskPriority(J1[0], J2[0], J2_hat[0], float(s[0]), float(k[0]))


def task_priority_normaliser(
    robot: SpaceManipulator,
    *,
    task: str = "position",
    samples: int = 512,
    joint_limits: tuple[Any, Any] | None = None,
    seed: int = 0,
    statistic: str = "sigma_min",
    ee_frame: Frames = None,
) -> float:
    """``max_theta sigma_min(J2_hat(theta))``, the denominator of Eq. 249 (or of Eq. 280).

    A seeded uniform scan of the arm joint space (revolute joints without limits
    over ``[-pi, pi]``), followed by a bounded local maximisation from the best
    sample (``scipy.optimize.minimize``, L-BFGS-B). ``J2_hat`` does not depend on
    the base pose up to a rotation, so the base is kept at the neutral pose.

    Args:
        robot: The SpaceManipulator.
        task: ``"position"`` or ``"pose"``.
        samples: Number of scan samples.
        joint_limits: ``(lower, upper)`` arm limits, each (n_arm,); default the model's.
        seed: Seed of the scan.
        statistic: ``"sigma_min"`` (Eq. 249) or ``"product"``: the product of the
            singular values of ``J2_hat``, the denominator of Eq. 280 (pass it as
            ``normaliser`` to :func:`smm_dynamics.singularity.measures`).
        ee_frame: End-effector frame name(s), as in :func:`task_priority`.

    Returns:
        The maximum found (a lower bound of the true maximum).
    """
    if type(robot) is not SpaceManipulator:
        robot = as_robot(robot, "smm.jacobians.task_priority_normaliser")
    from scipy.optimize import minimize

    if statistic not in ("sigma_min", "product"):
        raise InvalidParameter("statistic", statistic, "expected 'sigma_min' or 'product'")

    def stat(sv: np.ndarray) -> np.ndarray:
        return sv[..., -1] if statistic == "sigma_min" else np.prod(sv, axis=-1)

    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise InvalidParameter("samples", samples, "must be an integer >= 1")
    lo, hi = joint_box(robot, joint_limits)
    rng = np.random.default_rng(seed)
    TH = rng.uniform(lo, hi, size=(int(samples), robot.n_arm))
    Q = np.tile(robot.neutral(), (TH.shape[0], 1))
    Q[:, robot.n_base_q :] = TH
    data = buffer(robot, None)
    s = stat(np.linalg.svd(_matrices(robot, Q, task, data, ee_frame)[2], compute_uv=False))
    best = int(np.argmax(s))
    q0 = robot.neutral()

    def neg(theta: np.ndarray) -> float:
        q = q0.copy()
        q[robot.n_base_q :] = theta
        J2h = _matrices(robot, q[None], task, data, ee_frame)[2][0]
        return -float(stat(np.linalg.svd(J2h, compute_uv=False)))

    res = minimize(neg, TH[best], method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)))
    return max(float(s[best]), -float(res.fun))


def sr_inverse(J: Any, damping: float = 0.01) -> np.ndarray:
    """Singularity-robust inverse ``J* = V Sigma* U^T``, ``Sigma*_i = sigma_i / (sigma_i^2 + k)`` (Titus 1998, D.1).

    Args:
        J: Matrix (m, n) or stack (N, m, n).
        damping: ``k >= 0`` of Eq. 330 (Titus 1998 uses 0.01); ``k = 0`` gives the
            pseudoinverse for full-rank ``J``.

    Returns:
        ``J*``, shape (n, m) or (N, n, m); computed as ``1 / (sigma_i + k / sigma_i)``, which
        neither overflows for huge ``sigma_i`` nor differs from ``sigma_i / (sigma_i^2 + k)``.

    Raises:
        ShapeError: ``J`` not 2-D or 3-D. InvalidParameter: negative or non-finite ``damping``,
            non-finite ``J``, or an inverse beyond the double range (``sigma_i`` below ~1e-308).
    """
    if not np.isfinite(damping) or damping < 0:
        raise InvalidParameter("damping", damping, "must be finite and >= 0")
    A = as_float(J, "J")
    if A.ndim not in (2, 3) or min(A.shape[-2:]) == 0:
        raise ShapeError("J", "(m, n) or (N, m, n) with m, n >= 1", A.shape)
    if not np.isfinite(A).all():
        raise InvalidParameter("J", "non-finite entries", "must be finite")
    U, sv, Vt = np.linalg.svd(A, full_matrices=False)
    inv = np.where(sv > 0, 1.0 / (sv + damping / np.where(sv > 0, sv, 1.0)), 0.0)  # sigma^2 may overflow: not formed
    out = np.swapaxes(Vt, -1, -2) @ (inv[..., :, None] * np.swapaxes(U, -1, -2))
    if not math.isfinite(out.sum()) and not np.isfinite(out).all():
        raise InvalidParameter("J", f"smallest singular value {sv.min():.3g}", "its inverse overflows double precision")
    return out


def task_priority_rates(
    tp: TaskPriority, r_dot: npt.ArrayLike, k: npt.ArrayLike | None = None, *, damping: float | None = None
) -> TaskPriorityRates:
    """Inputs of Eqs. 236-238 for a commanded end-effector velocity.

    Args:
        tp: Matrices from :func:`task_priority` (single or stacked).
        r_dot: Commanded end-effector velocity, world axes, (m,) or (N, m).
        k: Scale factor in ``[0, 1]``; default ``tp.k`` (Eq. 249).
        damping: If given, ``J2_hat`` is inverted with the singularity-robust
            inverse of App. D.1 (:func:`sr_inverse`) instead of the pseudoinverse;
            ``J1`` always uses the pseudoinverse (it has no dynamic singularities).
            Pseudoinverses drop singular values below :data:`RCOND` times the
            scale (``sigma_max(J1)``; ``sigma_max(J2)`` for ``J2_hat``), so a
            ``J2_hat`` that vanishes up to rounding gives ``q_dot_2 = 0``.

    Returns:
        :class:`TaskPriorityRates`.

    Raises:
        ShapeError: ``r_dot`` does not match ``tp.J1``.
        InvalidParameter: Non-finite matrices in ``tp`` or ``r_dot``, ``k`` outside ``[0, 1]``,
            bad ``damping``, or rates that overflow (huge ``r_dot`` or a nearly singular matrix
            of tiny scale).
    """
    J1, J2, J2h = as_float(tp.J1, "tp.J1"), as_float(tp.J2, "tp.J2"), as_float(tp.J2_hat, "tp.J2_hat")
    if not (J1.ndim == J2.ndim == J2h.ndim and 2 <= J1.ndim <= 3 and math.isfinite(J1.sum() + J2.sum() + J2h.sum())):
        for name, M in (("tp.J1", J1), ("tp.J2", J2), ("tp.J2_hat", J2h)):  # the exact test, naming the matrix
            if M.ndim not in (2, 3) or M.ndim != J1.ndim or not np.isfinite(M).all():
                raise InvalidParameter(name, f"shape {M.shape}", "must be a finite (m, n) matrix or (N, m, n) stack")
    r = as_float(r_dot, "r_dot")
    if r.shape[-1:] != J1.shape[-2:-1] or r.ndim != J1.ndim - 1:
        raise ShapeError("r_dot", f"{J1.shape[:-1]}", r.shape)
    if not np.isfinite(r).all():
        raise InvalidParameter("r_dot", r.tolist(), "must be finite")
    kk = np.asarray(tp.k if k is None else k, dtype=float)
    if not np.isfinite(kk).all() or (kk < 0).any() or (kk > 1).any():
        raise InvalidParameter("k", kk.tolist(), "must lie in [0, 1]")
    qd1 = (_pinv(J1) @ r[..., None])[..., 0]
    if damping is None:
        J2h_inv = _pinv(J2h, np.linalg.svd(J2, compute_uv=False)[..., 0])
    else:
        J2h_inv = sr_inverse(J2h, damping)
    qd2 = -(J2h_inv @ (J2 @ qd1[..., None]))[..., 0]
    qd = qd1 + kk[..., None] * qd2 if kk.ndim else qd1 + float(kk) * qd2
    if not math.isfinite(qd1.sum() + qd2.sum() + qd.sum()) and not all(np.isfinite(x).all() for x in (qd1, qd2, qd)):
        raise InvalidParameter(
            "r_dot",
            r.tolist(),
            "gives input rates beyond the double range (r_dot too large for tp, or tp of scale below ~1e-300)",
        )
    return TaskPriorityRates(qd1, qd2, qd)
