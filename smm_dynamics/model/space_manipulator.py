"""The :class:`SpaceManipulator` description: an immutable view of an SMM model.

State convention (see ``docs/conventions.md``): ``q``, ``v``, ``a``, ``tau`` are
exactly Pinocchio's vectors of :attr:`SpaceManipulator.model`.

* Free-flyer root: ``q = [x, y, z, qx, qy, qz, qw, theta...]`` (base frame origin
  in world [m], unit quaternion of the base attitude), ``v = [v_B (3), omega_B (3),
  theta_dot...]``: linear velocity of the base frame origin and angular velocity
  of the base, both in base axes.
* Planar root: ``q = [x, y, cos(phi), sin(phi), theta...]``,
  ``v = [vx_B, vy_B, phi_dot, theta_dot...]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from smm_dynamics._checks import _real_array, bind_robot_type, finite_array, numbers
from smm_dynamics.exceptions import InvalidParameter, NotASpaceManipulator, ShapeError, UnknownFrame

__all__ = ["ArmJoint", "SpaceManipulator", "as_robot"]


@dataclass(frozen=True)
class ArmJoint:
    """One arm joint of the model.

    Attributes:
        name: Joint name.
        type: ``"revolute"`` or ``"prismatic"``.
        joint_id: Pinocchio joint index.
        idx_q: Index of its coordinate in ``q``.
        idx_v: Index of its coordinate in ``v``.
        lower: Lower limit [rad or m], ``-inf`` if unlimited.
        upper: Upper limit [rad or m], ``inf`` if unlimited.
    """

    name: str
    type: str
    joint_id: int
    idx_q: int
    idx_v: int
    lower: float
    upper: float


@dataclass(frozen=True, eq=False)
class SpaceManipulator:
    """A satellite-mounted manipulator: Pinocchio model plus the indices and frames of space robotics.

    Instances are immutable descriptions; scratch buffers (``pin.Data``) come
    from :meth:`create_data` and are passed to functions that need them.

    Attributes:
        name: Model name.
        model: The Pinocchio model, root joint first, zero gravity.
        planar: True for a planar root joint (motion in the world x-y plane).
        root: ``"free-flyer"`` or ``"planar"``.
        base_frame: Name of the base body frame (the root link).
        ee_frame: Name of the end-effector frame (the first of :attr:`ee_frames`).
        arm_joints: The arm joints in model order.
        cmg: The CMG cluster on the base (a ``smm_dynamics.cmg.Cluster``), or None.
        source: Path or label the model came from.
        urdf: The URDF text the model was built from (for viewers).
        metadata: Sidecar metadata (free-form, read-only by convention).
        ee_frames: Every end-effector frame (one per arm of a multi-arm model),
            ``ee_frame`` first (it is moved or added there); default ``(ee_frame,)``.
        nq: Size of ``q`` (``model.nq``), a plain ``int`` set at construction.
        nv: Size of ``v`` (``model.nv``), a plain ``int`` set at construction.
    """

    name: str
    model: pin.Model
    planar: bool
    root: str
    base_frame: str
    ee_frame: str
    arm_joints: tuple[ArmJoint, ...]
    cmg: Any = None
    source: str = ""
    urdf: str = field(default="", repr=False)
    metadata: dict[str, Any] = field(default_factory=dict, repr=False)
    ee_frames: tuple[str, ...] = ()
    nq: int = field(init=False, repr=False, default=0)
    nv: int = field(init=False, repr=False, default=0)
    _total_mass: float = field(init=False, repr=False, default=0.0)
    _ee_frame_id: int = field(init=False, repr=False, default=-1)
    _base_frame_id: int = field(init=False, repr=False, default=-1)
    _ee_frame_ids: tuple[int, ...] = field(init=False, repr=False, default=())

    def __post_init__(self) -> None:
        # plain-int copies of the model sizes (fields, not properties): the argument checks read them on every call
        object.__setattr__(self, "nq", int(self.model.nq))
        object.__setattr__(self, "nv", int(self.model.nv))
        object.__setattr__(self, "_total_mass", _total_mass(self.model))
        ee_id = frame_id(self.model, self.ee_frame)
        object.__setattr__(self, "_ee_frame_id", ee_id)
        # ee_frame always comes first (e.g. after dataclasses.replace(robot, ee_frame=...)), the others keep their order
        frames = (self.ee_frame, *(f for f in self.ee_frames if f != self.ee_frame))
        if len(set(frames)) != len(frames):
            raise InvalidParameter("ee_frames", tuple(self.ee_frames), "must be distinct frame names")
        object.__setattr__(self, "ee_frames", frames)
        object.__setattr__(self, "_ee_frame_ids", (ee_id, *(frame_id(self.model, f) for f in frames[1:])))
        object.__setattr__(self, "_base_frame_id", frame_id(self.model, self.base_frame))

    # ------------------------------------------------------------------ sizes and indices
    @property
    def n_base_q(self) -> int:
        """Number of base coordinates in ``q`` (7 free-flyer, 4 planar)."""
        return 4 if self.planar else 7

    @property
    def n_base_v(self) -> int:
        """Number of base coordinates in ``v`` (6 free-flyer, 3 planar)."""
        return 3 if self.planar else 6

    @property
    def n_arm(self) -> int:
        """Number of arm velocity coordinates."""
        return self.model.nv - self.n_base_v

    @property
    def arm_joint_names(self) -> list[str]:
        """Names of the arm joints, in model order."""
        return [j.name for j in self.arm_joints]

    @property
    def ee_frame_id(self) -> int:
        """Pinocchio frame index of the end effector."""
        return self._ee_frame_id

    @property
    def ee_frame_ids(self) -> tuple[int, ...]:
        """Pinocchio frame indices of :attr:`ee_frames`."""
        return self._ee_frame_ids

    @property
    def base_frame_id(self) -> int:
        """Pinocchio frame index of the base."""
        return self._base_frame_id

    @property
    def total_mass(self) -> float:
        """Total mass of the system [kg]."""
        return self._total_mass

    @property
    def base_inertia(self) -> pin.Inertia:
        """Spatial inertia of the base body (with merged fixed children), in base axes at the base frame origin."""
        return self.model.inertias[1]

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper limits of the arm coordinates [rad or m], each shape (n_arm,)."""
        lo = np.array([j.lower for j in self.arm_joints])
        hi = np.array([j.upper for j in self.arm_joints])
        return lo, hi

    # ------------------------------------------------------------------ buffers and states
    def create_data(self) -> pin.Data:
        """A fresh Pinocchio work buffer for :attr:`model`.

        Built as ``pin.Data(model)``: the same buffer as ``model.createData()``, about 2x
        cheaper to build in Pinocchio 4.1.
        """
        return pin.Data(self.model)

    def neutral(self) -> np.ndarray:
        """Neutral configuration, shape (nq,).

        The base is at the world origin with identity attitude; each arm joint is
        at 0, or at the nearest limit when 0 lies outside its limits.
        """
        q = pin.neutral(self.model)
        lo, hi = self.joint_limits
        q[self.n_base_q :] = np.clip(q[self.n_base_q :], lo, hi)
        return q

    def configuration(
        self,
        base_position: Sequence[float] | np.ndarray | None = None,
        base_orientation: Sequence[float] | np.ndarray | float | None = None,
        arm: Sequence[float] | np.ndarray | None = None,
    ) -> np.ndarray:
        """Assemble a configuration vector ``q``.

        Args:
            base_position: Base frame origin in world [m]: shape (3,) spatial, (2,) planar.
                Default: origin.
            base_orientation: Base attitude. Spatial: a unit quaternion ``[qx, qy, qz, qw]``
                or a rotation matrix (3, 3), base-to-world. Planar: the angle ``phi`` [rad].
                Default: identity.
            arm: Arm joint positions [rad or m], shape (n_arm,). Default: zeros.

        Returns:
            ``q``, shape (nq,).

        Raises:
            ShapeError: An argument has the wrong shape.
            InvalidParameter: A quaternion that is not of unit norm (to 1e-6), a
                matrix that is not a rotation, or non-finite values.
        """
        q = self.neutral()
        if base_position is not None:
            want = 2 if self.planar else 3
            q[:want] = finite_array("base_position", base_position, (want,))
        if base_orientation is not None:
            if self.planar:
                phi = numbers("base_orientation", base_orientation)
                if phi.shape != ():
                    raise ShapeError("base_orientation", "() (an angle) for a planar model", phi.shape)
                phi = finite_array("base_orientation", phi, ())
                q[2:4] = np.cos(phi), np.sin(phi)
            else:
                q[3:7] = _quaternion(base_orientation)
        if arm is not None:
            q[self.n_base_q :] = finite_array("arm", arm, (self.n_arm,))
        return q

    def arm_angles(self, q: np.ndarray) -> np.ndarray:
        """Arm joint positions [rad or m] of ``q`` (nq,) or (N, nq); returns (n_arm,) or (N, n_arm)."""
        q = _real_array(q, "q")
        if q.ndim not in (1, 2) or q.shape[-1] != self.nq:
            raise ShapeError("q", f"(..., {self.nq})", q.shape)
        return q[..., self.n_base_q :].copy()

    def base_rotation(self, q: np.ndarray) -> np.ndarray:
        """Rotation matrix base-to-world of configuration ``q`` (nq,), shape (3, 3)."""
        if self.planar:
            c, s = q[2], q[3]
            return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return pin.Quaternion(np.asarray(q[3:7], dtype=float)).toRotationMatrix()

    def __repr__(self) -> str:
        return (
            f"SpaceManipulator(name={self.name!r}, root={self.root!r}, n_arm={self.n_arm}, "
            f"ee_frame={self.ee_frame!r}, total_mass={self.total_mass:.4g} kg)"
        )


bind_robot_type(SpaceManipulator)  # the type the compiled whole-call path of the single calls accepts


def as_robot(obj: object, where: str) -> SpaceManipulator:
    """``obj`` if it is a :class:`SpaceManipulator` (or a subclass), else a named error.

    Entry points call it only when the cheap test ``type(robot) is not SpaceManipulator``
    fails, so the check costs one identity test (about 20 ns) on the normal path.

    Args:
        obj: What was passed as the robot.
        where: The function name, for the message.

    Raises:
        NotASpaceManipulator: ``obj`` is anything else (a ``pin.Model``, a name string, None);
            the message says how to get a robot (``smm.load``).
    """
    if isinstance(obj, SpaceManipulator):
        return obj
    raise NotASpaceManipulator(where, obj)


def frame_id(model: pin.Model, name: str) -> int:
    """Index of frame ``name``; a link (``BODY`` frame) wins over a joint of the same name.

    Raises:
        UnknownFrame: No frame of that name.
    """
    if model.existFrame(name, pin.FrameType.BODY):  # fast path: a link
        return int(model.getFrameId(name, pin.FrameType.BODY))
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if not ids:
        raise UnknownFrame(name, [f.name for f in model.frames])
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or ids)[0]


def _total_mass(model: pin.Model) -> float:
    """Sum of the masses of ``model.inertias`` [kg], universe (index 0) included, added in index order.

    Pinocchio's ``computeTotalMass`` makes the same additions over joints ``1..n``, from 0.0, in one
    call; it is used when the universe is massless (every model ``smm.load`` builds), else a plain loop.
    """
    inertias = model.inertias  # indexed in place: iterating a Pinocchio vector copies it
    if inertias[0].mass == 0.0:
        return float(pin.computeTotalMass(model))
    return float(sum(inertias[i].mass for i in range(model.njoints)))


def _quaternion(orientation: npt.ArrayLike) -> np.ndarray:
    o = numbers("base_orientation", orientation)
    o = finite_array("base_orientation", o, o.shape)  # the shape is checked below: (4,) or (3, 3)
    if o.shape == (4,):
        n = float(np.linalg.norm(o))
        if abs(n - 1.0) > 1e-6:
            raise InvalidParameter("base_orientation", o.tolist(), f"quaternion norm is {n:.9g}, not 1")
        return o
    if o.shape == (3, 3):
        if np.abs(o.T @ o - np.eye(3)).max() > 1e-6 or np.linalg.det(o) < 0:
            raise InvalidParameter("base_orientation", o.tolist(), "not a rotation matrix")
        return pin.Quaternion(o).normalized().coeffs().copy()
    raise ShapeError("base_orientation", "(4,) quaternion [qx, qy, qz, qw] or (3, 3) rotation", o.shape)
