"""Singularity measures on any Jacobian, and dynamic singularities of free-floating SMMs.

Titus 1998, Section 4.1: a *dynamic singularity* is a configuration where the
Generalized Jacobian Matrix loses rank; unlike kinematic singularities it
depends on the mass properties. The measure used throughout is the smallest
singular value of the (m, n) Jacobian, i.e. ``sqrt(lambda_min(J J^T))`` for a
wide (redundant) Jacobian: it vanishes exactly when the task velocity space is
not spanned.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from smm_dynamics._work import buffer
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.jacobians._args import as_float, joint_box
from smm_dynamics.jacobians._core import attitude_controlled_jacobian, generalized_jacobian
from smm_dynamics.jacobians._frames import Frames

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "MODES",
    "DynamicSingularities",
    "dynamic_singularity_measure",
    "find_dynamic_singularities",
    "jacobian_for_mode",
    "measures",
]

#: Base-control modes for the dynamic-singularity measure.
MODES = ("free-floating", "attitude-controlled", "attitude-held")


def measures(J: Any, normaliser: Any = None) -> dict[str, Any]:
    """Singularity measures of a Jacobian (or a stack of Jacobians).

    The returned dict holds, each a float or shape (N,):

    * ``sigma_min``: smallest of the ``min(m, n)`` singular values (for a wide
      Jacobian: ``sqrt(lambda_min(J J^T))``, zero exactly at rank loss of the
      task space);
    * ``manipulability``: ``sqrt(det(J J^T))`` = product of the singular values
      for ``m <= n`` (Yoshikawa); for a tall Jacobian ``sqrt(det(J^T J))``;
    * ``condition``: ``sigma_max / sigma_min`` (``inf`` at a singularity);
    * ``singular_values``: all singular values, descending, shape (min(m, n),)
      or (N, min(m, n));
    * ``normalised_product`` (only with ``normaliser``): product of the
      singular values divided by ``normaliser`` (Eq. 280).

    Args:
        J: Jacobian, shape (m, n) or (N, m, n); any units.
        normaliser: Optional scale of Eq. 280 (Titus 1998): the product of the
            singular values is divided by it, e.g. the value of that product at a
            reference configuration, or its maximum over the workspace. A float,
            or shape (N,) for a stack.

    Returns:
        The measures above, by name.

    Raises:
        ShapeError: ``J`` is not 2-D or 3-D.
        InvalidParameter: Non-finite entries, or a non-positive normaliser.
    """
    A = as_float(J, "J")
    if A.ndim not in (2, 3) or min(A.shape[-2:]) == 0:
        raise ShapeError("J", "(m, n) or (N, m, n) with m, n >= 1", A.shape)
    if not np.isfinite(A).all():
        raise InvalidParameter("J", "non-finite entries", "must be finite")
    s = np.linalg.svd(A, compute_uv=False)
    smin = s[..., -1]
    prod = np.prod(s, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(smin > 0, s[..., 0] / np.where(smin > 0, smin, 1.0), np.inf)
    out: dict[str, Any] = {
        "sigma_min": _scalar(smin),
        "manipulability": _scalar(prod),
        "condition": _scalar(cond),
        "singular_values": s,
    }
    if normaliser is not None:
        nrm = np.asarray(normaliser, dtype=float)
        if not np.isfinite(nrm).all() or (nrm <= 0).any():
            raise InvalidParameter("normaliser", nrm.tolist(), "must be finite and > 0")
        out["normalised_product"] = _scalar(prod / nrm)
    return out


def _scalar(x: np.ndarray) -> Any:
    return float(x) if np.ndim(x) == 0 else x


def jacobian_for_mode(
    robot: SpaceManipulator,
    q: Any,
    *,
    mode: str = "free-floating",
    task: str = "position",
    ee_frame: Frames = None,
    data: pin.Data | None = None,
) -> np.ndarray:
    """The arm Jacobian whose rank loss is a dynamic singularity in ``mode``.

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), shape (nq,) or (N, nq).
        mode: ``"free-floating"``: the GJM (Titus 1998, Eq. 122), (m, n_arm).
            ``"attitude-controlled"``: the whole attitude-controlled Jacobian
            ``[omega_B, theta_dot]`` (Titus 1998, Eqs. 141-142, 166), (m, k + n_arm): the
            base attitude is a controlled input, as in Sec. 4.6.2, whose rank loss
            happens at isolated arm configurations (for titus_rr all three
            "generalized link" vectors collinear: four points, p. 4.6.2).
            ``"attitude-held"``: its arm columns only, (m, n_arm): joint rates with
            the base attitude held fixed (``omega_B = 0``); for a two-link arm its
            singular set is the lines ``theta_2 = const`` of Eq. 182.
        task: ``"position"`` or ``"pose"``.
        ee_frame: End-effector frame name, or a sequence of names (stacked rows; see
            :func:`~smm_dynamics.jacobians.generalized_jacobian`); default ``robot.ee_frame``.
        data: Optional work buffer.

    Returns:
        Shape (m, n_arm) or (N, m, n_arm).
    """
    if mode == "free-floating":
        return generalized_jacobian(robot, q, task=task, ee_frame=ee_frame, data=data)
    if mode == "attitude-controlled":
        return attitude_controlled_jacobian(robot, q, task=task, ee_frame=ee_frame, data=data)
    if mode == "attitude-held":
        k = 1 if robot.planar else 3
        return attitude_controlled_jacobian(robot, q, task=task, ee_frame=ee_frame, data=data)[..., k:]
    raise InvalidParameter("mode", mode, f"expected one of {MODES}")


def dynamic_singularity_measure(
    robot: SpaceManipulator,
    q: Any,
    *,
    mode: str = "free-floating",
    task: str = "position",
    ee_frame: Frames = None,
    data: pin.Data | None = None,
) -> float | np.ndarray:
    """Smallest singular value of the GJM (or of the attitude-controlled arm Jacobian).

    Args:
        robot: The SpaceManipulator.
        q: Configuration(s), shape (nq,) or (N, nq).
        mode: ``"free-floating"`` (default) or ``"attitude-controlled"``, see
            :func:`jacobian_for_mode`.
        task: ``"position"`` or ``"pose"``.
        ee_frame: End-effector frame name(s), see :func:`jacobian_for_mode`.
        data: Optional work buffer.

    Returns:
        ``sigma_min`` [m/s per rad/s for revolute arms], a float or shape (N,);
        zero exactly at a dynamic singularity.

    Raises:
        ShapeError, InvalidParameter: Bad ``q``, unknown ``mode`` or ``task``.
        UnknownFrame: ``ee_frame`` is not a frame of the model.
    """
    J = jacobian_for_mode(robot, q, mode=mode, task=task, ee_frame=ee_frame, data=data)
    s = np.linalg.svd(J, compute_uv=False)[..., -1]
    return float(s) if s.ndim == 0 else s


class DynamicSingularities(np.ndarray):
    """Singular configurations found by :func:`find_dynamic_singularities`.

    The object *is* the ``(K, nq)`` array of configurations: base at the neutral pose (world
    origin, identity attitude), arm at the singular joint values. It also carries, for the same K rows:

    Attributes:
        configurations: ``(K, nq)`` plain ``np.ndarray`` view of the configurations.
        directions: ``(K, m)``: unit task-space direction (world axes = base axes
            at the neutral pose) in which the end effector cannot move: the left
            singular vector of the smallest singular value. Sign is arbitrary.
        sigma_min: ``(K,)``: smallest singular value at each configuration (< tol).

    Indexing returns plain arrays (the per-row attributes are not sliced along).
    """

    directions: np.ndarray
    sigma_min: np.ndarray

    def __new__(cls, configurations: Any, directions: Any, sigma_min: Any) -> DynamicSingularities:  # noqa: D102
        obj = np.asarray(configurations, dtype=float).view(cls)
        obj.directions = np.asarray(directions, dtype=float)
        obj.sigma_min = np.asarray(sigma_min, dtype=float)
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        self.directions = getattr(obj, "directions", None)
        self.sigma_min = getattr(obj, "sigma_min", None)

    def __getitem__(self, key: Any) -> Any:
        return self.view(np.ndarray)[key]

    def __reduce__(self) -> Any:
        return (DynamicSingularities, (self.configurations.copy(), self.directions, self.sigma_min))

    @property
    def configurations(self) -> np.ndarray:
        """The configurations as a plain array, shape (K, nq)."""
        return self.view(np.ndarray)


def _svd_min(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    return s[:, -1], U[:, :, -1], Vt[:, -1, :]


def find_dynamic_singularities(
    robot: SpaceManipulator,
    *,
    samples: int = 2000,
    joint_limits: tuple[Any, Any] | None = None,
    seed: int = 0,
    mode: str = "free-floating",
    task: str = "position",
    candidates: int = 32,
    tol: float = 1e-9,
    max_iter: int = 60,
    ee_frame: Frames = None,
    data: pin.Data | None = None,
) -> DynamicSingularities:
    """Scan the arm joint space for dynamic singularities and refine each to ``sigma_min < tol``.

    1. Scan: ``samples`` seeded uniform arm configurations in the joint box
       (see :func:`smm_dynamics.jacobians._args.joint_box`), base at the neutral
       pose (the singularities do not depend on the base pose, Titus 1998, Eq. 125).
    2. Refine the ``candidates`` samples of smallest ``sigma_min`` by root
       finding on the rank-deficiency equations ``J(theta)^T u = 0``,
       ``|u|^2 = 1`` (unknowns ``theta`` (n) and the task direction ``u`` (m),
       started at the left singular vector of the smallest singular value):
       Gauss-Newton with minimum-norm steps (the system is underdetermined: the
       singular set is a manifold), ``dJ/dtheta`` by central differences,
       backtracking on the residual, and ``theta`` clipped to the joint limits.
       This works unchanged for a wide (redundant) Jacobian, whose smallest
       singular value is ``sqrt(lambda_min(J J^T))``; at a root
       ``sigma_min <= |J^T u| / |u|``.
    3. Keep the refined configurations with ``sigma_min < tol`` inside the
       limits, without duplicates (1e-6 rad apart, modulo 2 pi for unlimited
       revolute joints).

    Args:
        robot: The SpaceManipulator.
        samples: Number of scan samples.
        joint_limits: ``(lower, upper)`` arm limits, each (n_arm,) [rad or m];
            default the model's.
        seed: Seed of the scan.
        mode: ``"free-floating"`` (GJM) or ``"attitude-controlled"`` (see
            :func:`jacobian_for_mode`).
        task: ``"position"`` or ``"pose"``.
        candidates: Number of scan samples to refine.
        tol: Acceptance threshold on ``sigma_min``.
        max_iter: Gauss-Newton iterations.
        ee_frame: End-effector frame name(s), see :func:`jacobian_for_mode`.
        data: Optional work buffer.

    Returns:
        :class:`DynamicSingularities` (K may be 0: no singularity found, e.g. a
        singularity-free design such as ``titus_rrp`` within its limits).

    Raises:
        InvalidParameter: Non-integer or too small ``samples``, ``candidates``,
            ``max_iter``; non-positive ``tol``; unknown ``mode`` or ``task``;
            malformed ``joint_limits`` (see :func:`~smm_dynamics.jacobians._args.joint_box`).
        ShapeError: ``joint_limits`` of the wrong shape.
    """
    for name, value, low in (("samples", samples, 1), ("candidates", candidates, 1), ("max_iter", max_iter, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise InvalidParameter(name, value, f"must be an integer >= {low}")
    if not (isinstance(tol, (int, float, np.floating)) and np.isfinite(tol) and tol > 0):
        raise InvalidParameter("tol", tol, "must be a finite number > 0")
    if mode not in MODES:
        raise InvalidParameter("mode", mode, f"expected one of {MODES}")
    lo, hi = joint_box(robot, joint_limits)
    n, nbq = robot.n_arm, robot.n_base_q
    rng = np.random.default_rng(seed)
    TH = rng.uniform(lo, hi, size=(int(samples), n))
    q0 = robot.neutral()
    data = buffer(robot, data)

    def jac(thetas: np.ndarray) -> np.ndarray:
        Q = np.tile(q0, (thetas.shape[0], 1))
        Q[:, nbq:] = thetas
        return jacobian_for_mode(robot, Q, mode=mode, task=task, ee_frame=ee_frame, data=data)

    s0 = np.linalg.svd(jac(TH), compute_uv=False)[:, -1]
    order = np.argsort(s0)[: int(candidates)]
    X = TH[order].copy()
    s, Ul, _ = _svd_min(jac(X))
    Uv = Ul.copy()  # left singular vector estimate, unknown of the root finding
    m = Uv.shape[1]
    h = 1e-6
    E = np.eye(n) * h

    def residual(Us: np.ndarray, Js: np.ndarray) -> np.ndarray:
        return np.concatenate([np.einsum("kij,ki->kj", Js, Us), 0.5 * (np.einsum("ki,ki->k", Us, Us) - 1)[:, None]], 1)

    for _ in range(int(max_iter)):
        J = jac(X)
        active = np.linalg.svd(J, compute_uv=False)[:, -1] >= 1e-3 * tol  # polish below tol
        if not active.any():
            break
        Xa, Ua, Ja = X[active], Uv[active], J[active]
        Ka = Xa.shape[0]
        stencil = np.concatenate([(Xa[:, None, :] + E[None]), (Xa[:, None, :] - E[None])], 1).reshape(-1, n)
        c = Ja.shape[-1]  # n_arm, or k + n_arm for the attitude-controlled Jacobian
        Js = jac(stencil).reshape(Ka, 2 * n, m, c)
        dJ = (Js[:, :n] - Js[:, n:]) / (2 * h)  # (Ka, n_k, m, c)
        A = np.zeros((Ka, c + 1, n + m))
        A[:, :c, :n] = np.einsum("kpij,ki->kjp", dJ, Ua)
        A[:, :c, n:] = np.swapaxes(Ja, 1, 2)
        A[:, c, n:] = Ua
        r0 = residual(Ua, Ja)
        dx = -(np.linalg.pinv(A) @ r0[:, :, None])[:, :, 0]
        f0 = np.einsum("ki,ki->k", r0, r0)
        t = np.ones(Ka)
        newX, newU = Xa.copy(), Ua.copy()
        pending = np.ones(Ka, dtype=bool)
        for _halving in range(10):
            Xt = np.clip(Xa + t[:, None] * dx[:, :n], lo, hi)
            Ut = Ua + t[:, None] * dx[:, n:]
            rt = residual(Ut, jac(Xt))
            ok = pending & (np.einsum("ki,ki->k", rt, rt) < f0)
            newX[ok], newU[ok] = Xt[ok], Ut[ok]
            pending &= ~ok
            if not pending.any():
                break
            t[pending] *= 0.5
        X[active], Uv[active] = newX, newU
    J = jac(X)
    s, u, _ = _svd_min(J)
    keep = s < tol
    X, s, u = X[keep], s[keep], u[keep]
    # duplicates, modulo 2 pi on unlimited revolute joints
    lim_lo, lim_hi = robot.joint_limits if joint_limits is None else joint_limits
    periodic = np.array(
        [
            j.type == "revolute" and not (np.isfinite(a) and np.isfinite(b))
            for j, a, b in zip(robot.arm_joints, lim_lo, lim_hi, strict=True)
        ]
    )
    Xc = X.copy()
    Xc[:, periodic] = (Xc[:, periodic] + np.pi) % (2 * np.pi) - np.pi
    chosen: list[int] = []
    for i in np.argsort(s):
        d = Xc[chosen] - Xc[i] if chosen else np.empty((0, n))
        if chosen:
            d[:, periodic] = (d[:, periodic] + np.pi) % (2 * np.pi) - np.pi
        if not chosen or np.abs(d).max(axis=1).min() > 1e-6:
            chosen.append(int(i))
    chosen.sort()
    Q = np.tile(q0, (len(chosen), 1))
    Q[:, nbq:] = X[chosen]
    return DynamicSingularities(Q, u[chosen], s[chosen])
