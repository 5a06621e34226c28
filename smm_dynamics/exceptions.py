"""Exceptions of smm_dynamics.

Every error the toolkit raises on purpose is a subclass of :class:`SMMError`.
Each subclass carries, as attributes, the data that describes what went wrong
(the link, the joint, the offending value), so callers can react to it
programmatically, and formats a message that names it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "CorruptFile",
    "InputError",
    "InvalidCluster",
    "InvalidInertia",
    "InvalidMass",
    "InvalidModel",
    "InvalidParameter",
    "InvalidTree",
    "MalformedURDF",
    "NoActuatedJoint",
    "NonFiniteValue",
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
    """Mixin: a name that does not exist, with the names that do (``.available``)."""

    what = "name"

    def __init__(self, name: str, available: Sequence[str]) -> None:
        self.available = list(available)
        super().__init__(f"unknown {self.what} {name!r}; available: {', '.join(self.available)}")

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
