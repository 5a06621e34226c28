"""Singularity measures on any Jacobian, and dynamic singularities of free-floating SMMs.

Titus 1998, Section 4.1: a *dynamic singularity* is a configuration where the
Generalized Jacobian Matrix loses rank; unlike kinematic singularities it
depends on the mass properties. The measure used throughout is the smallest
singular value of the (m, n) Jacobian, i.e. ``sqrt(lambda_min(J J^T))`` for a
wide (redundant) Jacobian: it vanishes exactly when the task velocity space is
not spanned.

The measure, the modes and the singular-set search are those of the workspace
maps (:mod:`smm_dynamics.workspace.measure`, :mod:`smm_dynamics.workspace.refine`,
:mod:`smm_dynamics.workspace.singular`): this module is their public front end.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics._checks import positive
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.jacobians._args import as_float, joint_box
from smm_dynamics.jacobians._frames import Frames
from smm_dynamics.workspace.kinematics import Spec, configurations, evaluate, jacobian_for_mode
from smm_dynamics.workspace.measure import MODES, check_mode, sigma_min
from smm_dynamics.workspace.refine import Search, newton
from smm_dynamics.workspace.singular import accept, canonical

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "MODES",
    "DynamicSingularities",
    "SearchSettings",
    "dynamic_singularity_measure",
    "find_dynamic_singularities",
    "jacobian_for_mode",
    "measures",
]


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
        The measures above, by name (``sigma_min`` by
        :func:`smm_dynamics.workspace.measure.sigma_min`, the measure of the workspace maps
        and :func:`dynamic_singularity_measure`).

    Raises:
        ShapeError: ``J`` is not 2-D or 3-D.
        InvalidParameter: Non-finite entries, a product of the singular values beyond the
            double range (entries near 1e308), or a non-positive normaliser.

    Huge or tiny finite entries are handled exactly: each matrix is scaled by the power of two
    nearest its largest entry before the SVD and ``J J^T`` (which would over- or underflow
    beyond entries of 1e+-154), and the measures are scaled back.
    """
    A = as_float(J, "J")
    if A.ndim not in (2, 3) or min(A.shape[-2:]) == 0:
        raise ShapeError("J", "(m, n) or (N, m, n) with m, n >= 1", A.shape)
    if not np.isfinite(A).all():
        raise InvalidParameter("J", "non-finite entries", "must be finite")
    # Entries beyond 1e+-154 would over- or underflow J J^T and the product, and beyond ~1e+-73
    # LAPACK rescales J J^T inexactly (dsyevd's rmin/rmax): outside 1e+-60 each matrix is scaled
    # exactly by a power of two near its largest entry (sigma scales linearly, the manipulability
    # by the product, the condition number not at all), so measures(2^k J) is 2^k measures(J).
    mx = np.abs(A).max(axis=(-2, -1))
    if ((mx > 1e-60) & (mx < 1e60)).all():
        s = np.linalg.svd(A, compute_uv=False)
        smin = sigma_min(A if A.ndim == 3 else A[None]).reshape(A.shape[:-2])  # the one measure (module measure)
        prod = np.prod(s, axis=-1)
    else:
        s, smin, prod = _scaled_measures(A, mx)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(smin > 0, s[..., 0] / np.where(smin > 0, smin, 1.0), np.inf)
    if not np.isfinite(prod).all():
        raise InvalidParameter(
            "J", f"largest entry {np.max(mx):.3g}", "the product of its singular values overflows double precision"
        )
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


def _scaled_measures(A: np.ndarray, mx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Singular values, ``sigma_min`` and their product of ``A`` (m, n) or (N, m, n), via ``A / 2^e`` (exact).

    ``mx``: largest absolute entry per matrix. The product is taken as the product of the mantissas
    times 2 to the sum of the exponents: no intermediate over- or underflow (inf when the product
    itself exceeds the double range).
    """
    exponent = np.frexp(np.where(mx > 0, mx, 1.0))[1]
    B = np.ldexp(A, -exponent[..., None, None])
    s_unit = np.linalg.svd(B, compute_uv=False)
    smin_unit = sigma_min(B if B.ndim == 3 else B[None]).reshape(A.shape[:-2])
    mant, expo = np.frexp(s_unit)
    with np.errstate(over="ignore", under="ignore"):
        s = np.ldexp(s_unit, exponent[..., None])
        smin = np.ldexp(smin_unit, exponent)
        prod = np.ldexp(np.prod(mant, axis=-1), expo.sum(axis=-1) + exponent * s.shape[-1])
    return s, smin, prod


def _scalar(x: np.ndarray) -> Any:
    return float(x) if np.ndim(x) == 0 else x


def dynamic_singularity_measure(
    robot: SpaceManipulator,
    q: npt.ArrayLike,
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
        mode: One of :data:`MODES` (default ``"free-floating"``), see :func:`jacobian_for_mode`.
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
    if J.ndim == 2:
        return float(sigma_min(J[None])[0])
    return sigma_min(J)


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

    def __new__(  # noqa: D102
        cls, configurations: npt.ArrayLike, directions: npt.ArrayLike, sigma_min: npt.ArrayLike
    ) -> DynamicSingularities:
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


@dataclass(frozen=True)
class SearchSettings:
    """The scan and refinement settings of :func:`find_dynamic_singularities` (checked on construction).

    Attributes:
        samples: Number of seeded uniform scan samples (>= 1).
        seed: Seed of the scan.
        candidates: Number of scan samples of smallest ``sigma_min`` refined (>= 1).
        tol: Acceptance threshold on ``sigma_min`` (> 0), units of the Jacobian.
        max_iter: Gauss-Newton steps per candidate (>= 0).
    """

    samples: int = 2000
    seed: int = 0
    candidates: int = 32
    tol: float = 1e-9
    max_iter: int = 60

    def __post_init__(self) -> None:
        for name, low in (("samples", 1), ("candidates", 1), ("max_iter", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise InvalidParameter(name, value, f"must be an integer >= {low}")
        object.__setattr__(self, "tol", positive("tol", self.tol))


def find_dynamic_singularities(
    robot: SpaceManipulator,
    settings: SearchSettings | None = None,
    *,
    joint_limits: tuple[Any, Any] | None = None,
    mode: str = "free-floating",
    task: str = "position",
    ee_frame: Frames = None,
    data: pin.Data | None = None,
) -> DynamicSingularities:
    """Scan the arm joint space for dynamic singularities and refine each to ``sigma_min < tol``.

    A front end over the singular-set core of the workspace maps
    (:func:`smm_dynamics.workspace.refine.newton`, :func:`~smm_dynamics.workspace.singular.accept`):

    1. Scan: ``settings.samples`` seeded uniform arm configurations in the joint box
       (see :func:`smm_dynamics.jacobians._args.joint_box`), base at the neutral
       pose (the singularities do not depend on the base pose, Titus 1998, Eq. 125).
    2. Refine the ``settings.candidates`` samples of smallest ``sigma_min`` by Gauss-Newton
       with minimum-norm steps on the bordered minors that vanish exactly where
       ``rank J < m`` (``det J`` for a square Jacobian; ``k - m + 1`` minors for
       a wide one, whose singular set is a manifold of that codimension), with
       Pinocchio's analytic derivatives for the position task of the robot's end
       effector and central differences otherwise; limited coordinates are
       clipped to the box, unlimited revolute ones are periodic.
    3. Keep the refined configurations with ``sigma_min < settings.tol`` inside the
       limits, wrapped into ``[-pi, pi)`` on unlimited revolute joints, without
       duplicates (rounded to 1e-6 rad or m).

    Args:
        robot: The SpaceManipulator.
        settings: Scan and refinement settings (:class:`SearchSettings`: ``samples``, ``seed``,
            ``candidates``, ``tol``, ``max_iter``); default ``SearchSettings()``. The refinement
            stops at ``sigma_min`` 1e-11; a smaller ``tol`` keeps only what reached it.
        joint_limits: ``(lower, upper)`` arm limits, each (n_arm,) [rad or m];
            default the model's.
        mode: One of :data:`MODES` (see :func:`jacobian_for_mode`).
        task: ``"position"`` or ``"pose"``.
        ee_frame: End-effector frame name(s), see :func:`jacobian_for_mode`.
        data: Not used (kept for existing calls): the core makes its own work buffers.

    Returns:
        :class:`DynamicSingularities` (K may be 0: no singularity found, e.g. a
        singularity-free design such as ``titus_rrp`` within its limits).

    Raises:
        InvalidParameter: ``settings`` not a :class:`SearchSettings` (whose construction refuses
            non-integer or too small ``samples``, ``candidates``, ``max_iter`` and a non-positive
            ``tol``); unknown ``mode`` or ``task``;
            malformed ``joint_limits`` (see :func:`~smm_dynamics.jacobians._args.joint_box`).
        ShapeError: ``joint_limits`` of the wrong shape.
        UnknownFrame: ``ee_frame`` is not a frame of the model.
    """
    del data  # the core's evaluations make their own buffers
    settings = SearchSettings() if settings is None else settings
    if not isinstance(settings, SearchSettings):
        raise InvalidParameter("settings", type(settings).__name__, "must be a SearchSettings or None")
    check_mode(mode, MODES)
    lo, hi = joint_box(robot, joint_limits)
    lim_lo, lim_hi = robot.joint_limits if joint_limits is None else joint_limits
    periodic = np.array(
        [
            j.type == "revolute" and not (np.isfinite(a) and np.isfinite(b))
            for j, a, b in zip(robot.arm_joints, lim_lo, lim_hi, strict=True)
        ]
    )
    spec = Spec(mode, task, None if ee_frame == robot.ee_frame else ee_frame)
    return _search(robot, spec, (lo, hi, periodic), settings)


def _search(
    robot: SpaceManipulator, spec: Spec, box: tuple[np.ndarray, np.ndarray, np.ndarray], settings: SearchSettings
) -> DynamicSingularities:
    """Scan, refine and accept (see :func:`find_dynamic_singularities`); ``box``: lower, upper, periodic (n,)."""
    lo, hi, periodic = box
    rng = np.random.default_rng(settings.seed)
    TH = rng.uniform(lo, hi, size=(int(settings.samples), robot.n_arm))
    J, _ = evaluate(robot, TH, spec)
    X = TH[np.argsort(sigma_min(J), kind="stable")[: int(settings.candidates)]]
    search = Search(robot, spec, lo, hi, periodic)
    X, _ = newton(search, X, iterations=int(settings.max_iter) + 1)
    X = canonical(accept(search, X, tol=settings.tol), lo, periodic, tol=1e-6)
    if not len(X):
        m = evaluate(robot, TH[:1], spec)[0].shape[1]
        return DynamicSingularities(np.zeros((0, robot.model.nq)), np.zeros((0, m)), np.zeros(0))
    U, s, _ = np.linalg.svd(evaluate(robot, X, spec)[0], full_matrices=False)
    return DynamicSingularities(configurations(robot, X), U[:, :, -1], s[:, -1])
