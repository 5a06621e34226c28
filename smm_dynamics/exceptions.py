"""Exceptions of smm_dynamics.

Every error the toolkit raises on purpose is a subclass of :class:`SMMError`.
Each subclass carries, as attributes, the data that describes what went wrong
(the link, the joint, the offending value), so callers can react to it
programmatically, and formats a message that names it.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "AmbiguousEndEffector",
    "BatchTooLarge",
    "CorruptFile",
    "DataMismatch",
    "ImplausibleValue",
    "InputError",
    "InvalidCluster",
    "InvalidInertia",
    "InvalidMass",
    "InvalidModel",
    "InvalidParameter",
    "InvalidTree",
    "MalformedURDF",
    "ModelTooLarge",
    "NoActuatedJoint",
    "NonFiniteValue",
    "NotASpaceManipulator",
    "OutputError",
    "ResourceLimit",
    "SMMError",
    "ShapeError",
    "SingularConfiguration",
    "StrictModeViolation",
    "UnknownFrame",
    "UnknownJoint",
    "UnknownModel",
    "UnknownScenario",
    "UnsafeMeshPath",
    "ViewerConnectionError",
    "ViewerError",
    "ViewerInputError",
    "WorkerError",
]


class SMMError(Exception):
    """Root of every exception raised deliberately by smm_dynamics."""


# --------------------------------------------------------------------------- input


class InputError(SMMError, ValueError):
    """A function argument is malformed (wrong shape, type or range)."""


class ShapeError(InputError):
    """An array argument has the wrong shape.

    Attributes:
        name: Name of the argument.
        expected: Human-readable description of the expected shape.
        got: The shape that was passed.
    """

    def __init__(self, name: str, expected: str, got: tuple[int, ...]) -> None:
        self.name = name
        self.expected = expected
        self.got = tuple(got)
        super().__init__(f"argument {name!r} must have shape {expected}, got {self.got}")


class InvalidParameter(InputError):
    """A scalar or option argument is outside its admissible set.

    Attributes:
        name: Name of the parameter.
        value: The value that was passed.
        reason: Why it is rejected.
    """

    def __init__(self, name: str, value: Any, reason: str) -> None:
        self.name = name
        self.value = value
        self.reason = reason
        super().__init__(f"invalid {name}={value!r}: {reason}")


class SingularConfiguration(SMMError):
    """A matrix that must be inverted is singular at this configuration.

    Attributes:
        q: The configuration (Pinocchio layout) at which it happened.
        sigma_min: Smallest singular value of the offending matrix.
        what: Which matrix.
    """

    def __init__(self, q: np.ndarray | None, sigma_min: float, what: str = "matrix") -> None:
        self.q = None if q is None else np.array(q, dtype=float)
        self.sigma_min = float(sigma_min)
        self.what = what
        super().__init__(f"{what} is singular (sigma_min = {self.sigma_min:.3e}) at q = {self.q}")


# --------------------------------------------------------------------------- models


class InvalidModel(SMMError):
    """A robot description is not a valid SMM model."""


class MalformedURDF(InvalidModel):
    """The URDF text cannot be parsed, or breaks a rule of the format.

    Attributes:
        source: Path or name of the URDF.
        reason: What is wrong.
    """

    def __init__(self, source: str, reason: str) -> None:
        self.source = str(source)
        self.reason = reason
        super().__init__(f"malformed URDF {self.source}: {reason}")


class StrictModeViolation(MalformedURDF):
    """With ``strict=True``: the URDF deviates from urdfdom's rules.

    Attributes:
        items: The joints or links that deviate, with what was wrong.
    """

    def __init__(self, source: str, items: Sequence[str]) -> None:
        self.items = list(items)
        super().__init__(source, "strict mode: " + "; ".join(self.items))


class InvalidTree(InvalidModel):
    """The kinematic graph is not a single tree (cycle, several roots, dangling joint).

    Attributes:
        source: Path or name of the URDF.
        reason: What is wrong with the tree.
    """

    def __init__(self, source: str, reason: str) -> None:
        self.source = str(source)
        self.reason = reason
        super().__init__(f"invalid kinematic tree in {self.source}: {reason}")


class InvalidMass(InvalidModel):
    """A link has a non-positive or non-finite mass.

    Attributes:
        link: Name of the link.
        mass: The mass found [kg].
    """

    def __init__(self, link: str, mass: float) -> None:
        self.link = link
        self.mass = mass
        super().__init__(f"link {link!r} has invalid mass {mass!r} kg (must be finite and > 0)")


class InvalidInertia(InvalidModel):
    """A link's rotational inertia is not physically realisable.

    Attributes:
        link: Name of the link.
        eigenvalues: Principal moments of inertia found [kg m^2].
        reason: Which condition fails (positive definiteness or triangle inequality).
    """

    def __init__(self, link: str, eigenvalues: Sequence[float], reason: str) -> None:
        self.link = link
        self.eigenvalues = np.asarray(eigenvalues, dtype=float)
        self.reason = reason
        super().__init__(f"link {link!r} has invalid inertia (principal moments {self.eigenvalues.tolist()}): {reason}")


class NonFiniteValue(InvalidModel):
    """A number in the description is NaN or infinite.

    Attributes:
        where: Element and attribute holding the value.
        value: The raw text or number.
    """

    def __init__(self, where: str, value: Any) -> None:
        self.where = where
        self.value = value
        super().__init__(f"non-finite or non-numeric value {value!r} in {where}")


class _UnknownName(KeyError):
    """Mixin: a name that does not exist, the names that do (``.available``) and the close ones (``.suggestions``)."""

    what = "name"

    def __init__(self, name: str, available: Sequence[str]) -> None:
        self.available = list(available)
        #: Up to three available names close to ``name`` (difflib ratio >= 0.5), best first.
        self.suggestions = (
            difflib.get_close_matches(name, self.available, n=3, cutoff=0.5) if isinstance(name, str) else []
        )
        hint = f" (did you mean {' or '.join(map(repr, self.suggestions))}?)" if self.suggestions else ""
        super().__init__(f"unknown {self.what} {name!r}{hint}; available: {', '.join(self.available)}")

    def __str__(self) -> str:  # KeyError would quote the message otherwise
        return str(self.args[0])


class UnknownFrame(_UnknownName, InvalidModel):
    """A frame name does not exist in the model.

    Attributes:
        frame: Name asked for.
        available: Names that exist.
    """

    what = "frame"

    def __init__(self, frame: str, available: Sequence[str]) -> None:
        self.frame = frame
        super().__init__(frame, available)


class UnknownJoint(_UnknownName, InputError):
    """A joint name does not exist in the model.

    Attributes:
        joint: Name asked for.
        available: Names that exist.
    """

    what = "joint"

    def __init__(self, joint: str, available: Sequence[str]) -> None:
        self.joint = joint
        super().__init__(joint, available)


class NoActuatedJoint(InvalidModel):
    """The model has no arm joint with a degree of freedom.

    Attributes:
        source: Path or name of the model.
    """

    def __init__(self, source: str) -> None:
        self.source = str(source)
        super().__init__(f"model {self.source} has no actuated (non-fixed) arm joint")


class UnknownModel(_UnknownName, SMMError):
    """A bundled model or example-robot-data robot of that name does not exist.

    Attributes:
        name: Name asked for.
        available: Names that exist.
    """

    what = "model"

    def __init__(self, name: str, available: Sequence[str]) -> None:
        self.name = name
        super().__init__(name, available)


class UnknownScenario(_UnknownName, SMMError):
    """A scenario of that name does not exist.

    Attributes:
        name: Name asked for.
        available: Names that exist.
    """

    what = "scenario"

    def __init__(self, name: str, available: Sequence[str]) -> None:
        self.name = name
        super().__init__(name, available)


class InvalidCluster(SMMError):
    """A CMG cluster description is inconsistent.

    Attributes:
        reason: What is wrong.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(f"invalid CMG cluster: {reason}")


class OutputError(SMMError, OSError):
    """An output file or folder cannot be written.

    Attributes:
        path: The destination.
        reason: What the operating system said.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"cannot write {self.path}: {reason}")


# --------------------------------------------------------------------------- viewer


class ViewerError(SMMError):
    """The meshcat viewer cannot do what was asked."""


class UnsafeMeshPath(ViewerError):
    """A mesh file named by a URDF lies outside the folders the viewer may read.

    Attributes:
        uri: The ``filename`` (or ``.dae`` ``<init_from>``) as written.
        where: The URDF or ``.dae`` file that names it.
        reason: Which rule it breaks.
    """

    def __init__(self, uri: str, where: str, reason: str) -> None:
        self.uri = str(uri)
        self.where = str(where)
        self.reason = reason
        super().__init__(f"mesh {self.uri!r} in {self.where} refused: {reason} (--allow-any-mesh-path overrides)")


class ViewerConnectionError(ViewerError):
    """The meshcat server did not start or did not answer in time.

    Attributes:
        url: The ZMQ address (or the server command) that failed.
        timeout: Seconds waited.
        reason: What happened.
    """

    def __init__(self, url: str, timeout: float, reason: str) -> None:
        self.url = str(url)
        self.timeout = float(timeout)
        self.reason = reason
        super().__init__(f"meshcat server {self.url}: {reason} (waited {self.timeout:g} s)")


class ViewerInputError(ViewerError, InputError):
    """A result or map handed to the viewer lacks what is needed to draw it.

    Attributes:
        what: The object (``Result 'titus1998-cmg-step'``, ``map folder X``).
        reason: What is missing or wrong.
    """

    def __init__(self, what: str, reason: str) -> None:
        self.what = str(what)
        self.reason = reason
        super().__init__(f"cannot view {self.what}: {reason}")


# --------------------------------------------------------------------------- model layer (issues 9, 10)


class AmbiguousEndEffector(UnknownFrame):
    """No end effector was given and the model's leaves do not single one out.

    Attributes:
        candidates: The tied leaf links (deepest chains of equal length).
        source: Path or name of the model.
    """

    def __init__(self, source: str, candidates: Sequence[str]) -> None:
        self.candidates = list(candidates)
        self.source = str(source)
        super().__init__("(none given)", self.candidates)
        self.args = (
            f"{self.source}: several candidate end effectors (leaves of equally long chains); "
            f"pass ee_frame= one of: {', '.join(self.candidates)}",
        )


class ImplausibleValue(InvalidModel):
    """A finite number in a model description lies outside its physical plausibility bound.

    The bounds (``smm_dynamics.model.bounds``) keep every downstream computation finite.

    Attributes:
        where: Element and attribute (or sidecar key) holding the value.
        value: The number.
        bound: The largest accepted magnitude (or the smallest non-zero one).
        unit: Its unit.
    """

    def __init__(self, where: str, value: float, bound: float, unit: str, below: bool = False) -> None:
        self.where = where
        self.value = value
        self.bound = bound
        self.unit = unit
        rule = f"non-zero magnitudes must be at least {bound:g} {unit}" if below else f"|x| <= {bound:g} {unit}"
        super().__init__(f"implausible value {value!r} in {where}: {rule}")


class ModelTooLarge(InvalidModel):
    """A model would need more memory or elements than the accepted limit.

    Attributes:
        source: Path or name of the model.
        what: What was counted.
        estimate: The count or estimate.
        limit: The limit (overridable where documented).
    """

    def __init__(self, source: str, what: str, estimate: float, limit: float) -> None:
        self.source = str(source)
        self.what = what
        self.estimate = estimate
        self.limit = limit
        super().__init__(f"{self.source}: {what} is {estimate:.4g}, above the limit {limit:.4g}")


# --------------------------------------------------------------------------- work buffers and batch sizes


class DataMismatch(InputError):
    """A ``data=`` work buffer was not created for the robot's model (calling Pinocchio with it could crash).

    Attributes:
        model: Name of the robot's model.
        reason: Which size or joint layout differs.
    """

    def __init__(self, model: str, reason: str) -> None:
        self.model = model
        self.reason = reason
        super().__init__(f"data= does not belong to model {model!r} ({reason}); pass robot.create_data() of this robot")


class BatchTooLarge(InputError):
    """A batch would need more memory than the budget allows (checked before any work).

    Attributes:
        name: The function.
        n: Number of configurations.
        estimate: Estimated memory [bytes].
        budget: The memory budget [bytes] (``smm_dynamics.dynamics.set_memory_budget``,
            environment variable ``SMM_MEMORY_BUDGET``).
    """

    def __init__(self, name: str, n: int, estimate: int, budget: int) -> None:
        self.name = name
        self.n = n
        self.estimate = estimate
        self.budget = budget
        super().__init__(
            f"{name}: a batch of {n} configurations needs about {estimate / 2**20:.1f} MiB, over the memory "
            f"budget of {budget / 2**20:.1f} MiB (split the batch, or raise the budget with "
            "smm_dynamics.dynamics.set_memory_budget or SMM_MEMORY_BUDGET)"
        )


# --------------------------------------------------------------------------- workspace maps: workers, files, budgets


class WorkerError(SMMError):
    """A local worker process of a workspace map ended unexpectedly (killed, out of memory).

    Attributes:
        reason: What happened.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(f"workspace map worker failed: {reason}")


class CorruptFile(InvalidParameter):
    """A file that should hold saved toolkit data cannot be read as such.

    Attributes:
        path: The file.
        reason: What is wrong (missing entry, wrong type or shape, too large, not an archive).
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = str(path)
        super().__init__("path", self.path, reason)


class ResourceLimit(InvalidParameter):
    """A request would need more memory than the budget allows (checked before any work).

    Attributes:
        name: The parameter that sets the size (e.g. ``"samples"``).
        value: Its value.
        need: The estimated need [bytes].
        budget: The budget [bytes].
    """

    def __init__(self, name: str, value: Any, need: float, budget: float, hint: str = "") -> None:
        self.need, self.budget = float(need), float(budget)
        reason = f"needs about {need / 2**30:.3g} GiB of memory, more than the budget of {budget / 2**30:.3g} GiB"
        super().__init__(name, value, reason + (f" ({hint})" if hint else ""))


class NotASpaceManipulator(InputError):
    """A function that takes a robot got something else (often ``robot.model``, a ``pin.Model``).

    Attributes:
        where: The function (or argument) that wanted the robot.
        got: Type name of what was passed.
    """

    def __init__(self, where: str, got: Any) -> None:
        self.where = where
        self.got = f"{type(got).__module__}.{type(got).__qualname__}"
        hint = " (pass the robot itself, not robot.model)" if type(got).__name__ == "Model" else ""
        super().__init__(
            f"{where}: expected a SpaceManipulator, got {self.got}{hint}; get one with "
            "smm.load(NAME or URDF path), smm.mount_arm(...) or smm.mount_arms(...)"
        )
