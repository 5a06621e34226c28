"""Safe URDF parsing and validation into a plain kinematic-tree description.

The parser reads URDF text with the standard library's expat-based
ElementTree after refusing any document type declaration, so entity expansion
("billion laughs") and external entities can never be triggered: a URDF has no
use for a DTD. Only the URDF text itself is read here; mesh files named by
``<mesh filename=...>`` are opened later, by the viewer, and only those.

Validation follows urdfdom's rules. Deviations that are *unambiguous* are
accepted with a warning naming every element concerned (``strict=False``), or
rejected (``strict=True``):

* a ``revolute`` or ``prismatic`` joint without ``<limit>``, or whose
  ``<limit>`` has neither ``lower`` nor ``upper``: loaded as an unlimited joint;
* a ``<limit>`` without ``effort`` or ``velocity``: those default to 0 (unknown).

Everything else that is wrong raises a specific :class:`~smm_dynamics.exceptions.SMMError`.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from smm_dynamics.exceptions import (
    ImplausibleValue,
    InvalidInertia,
    InvalidMass,
    InvalidParameter,
    InvalidTree,
    MalformedURDF,
    NonFiniteValue,
    StrictModeViolation,
)
from smm_dynamics.model.bounds import MAX_EFFORT, MAX_INERTIA, MAX_LIMIT, MAX_MASS, MIN_MASS, check_magnitude
from smm_dynamics.model.xml_safe import (
    _FINITE,
    MAX_URDF_BYTES,
    _float,
    _floats,
    _origin,
    _plain_float,
    _plain_floats,
    _single,
    parse_xml,
    rpy_to_matrix,
)

__all__ = [
    "MAX_URDF_BYTES",
    "InertialSpec",
    "JointSpec",
    "LinkSpec",
    "URDFDeviationWarning",
    "URDFTree",
    "check_mass_properties",
    "parse_urdf",
    "rpy_to_matrix",
]


_MOVABLE = ("revolute", "continuous", "prismatic")
_KNOWN_TYPES = (*_MOVABLE, "fixed", "floating", "planar")
#: Most joints accepted in one URDF (model building time grows fast beyond; robots have tens).
MAX_JOINTS = 2000
#: Relative tolerance of the inertia checks (rounded table values sit on the bound).
INERTIA_RTOL = 1e-6
#: Absolute floor of the inertia checks per kg of mass [m^2]: a point mass at 1 micrometre.
INERTIA_FLOOR_M2 = 1e-12


class URDFDeviationWarning(UserWarning):
    """A URDF deviates from urdfdom's rules in an unambiguous way and was loaded anyway."""


@dataclass(frozen=True)
class InertialSpec:
    """Mass properties of a link, as written in its ``<inertial>`` element.

    Attributes:
        mass: Mass [kg].
        com: Centre of mass in link axes, from the link frame origin [m], shape (3,).
        inertia: Rotational inertia about the centre of mass, in *link* axes
            (the ``<origin rpy>`` of the inertial already applied) [kg m^2], shape (3, 3).
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class LinkSpec:
    """A URDF link.

    Attributes:
        name: Link name.
        inertial: Mass properties, or ``None`` for a massless link.
    """

    name: str
    inertial: InertialSpec | None


@dataclass(frozen=True)
class JointSpec:
    """A URDF joint.

    Attributes:
        name: Joint name.
        type: One of ``revolute``, ``continuous``, ``prismatic``, ``fixed``,
            ``floating``, ``planar``.
        parent: Parent link name.
        child: Child link name.
        rotation: Rotation of the joint frame in parent-link axes, shape (3, 3).
        translation: Joint frame origin in parent-link axes [m], shape (3,).
        axis: Unit joint axis in joint axes, shape (3,).
        lower: Lower position limit [rad or m]; ``-inf`` if unlimited.
        upper: Upper position limit [rad or m]; ``inf`` if unlimited.
        effort: Effort limit [N m or N]; 0 if not given.
        velocity: Velocity limit [rad/s or m/s]; 0 if not given.
        mimic: Name of the joint this one mimics, if any.
    """

    name: str
    type: str
    parent: str
    child: str
    rotation: np.ndarray
    translation: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    effort: float
    velocity: float
    mimic: str | None = None

    @property
    def movable(self) -> bool:
        """True for joints with a degree of freedom (revolute, continuous, prismatic)."""
        return self.type in _MOVABLE


@dataclass
class URDFTree:
    """A validated kinematic tree.

    Attributes:
        name: Robot name.
        links: Links by name, in document order.
        joints: Joints by name, in document order.
        root: Name of the root link.
        child_joints: For each link, the names of the joints whose parent it is.
        parent_joint: For each non-root link, the name of the joint whose child it is.
        source: Path or label of the URDF, for messages.
        deviations: Human-readable list of accepted deviations from urdfdom's rules.
        xml: The URDF text.
    """

    name: str
    links: dict[str, LinkSpec]
    joints: dict[str, JointSpec]
    root: str
    child_joints: dict[str, list[str]]
    parent_joint: dict[str, str]
    source: str
    deviations: list[str] = field(default_factory=list)
    xml: str = ""

    def path_to(self, link: str) -> list[str]:
        """Joint names from the root link to ``link``, root first."""
        path = []
        while link != self.root:
            j = self.parent_joint[link]
            path.append(j)
            link = self.joints[j].parent
        return path[::-1]

    def subtree_links(self, link: str) -> list[str]:
        """``link`` and every link below it, depth first."""
        out, stack = [], [link]
        while stack:
            ln = stack.pop()
            out.append(ln)
            stack.extend(self.joints[j].child for j in reversed(self.child_joints[ln]))
        return out


# --------------------------------------------------------------------------- number parsing


_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _mass(mass_el: ET.Element, where: str) -> float:
    """The ``<mass value>`` [kg], within the bounds of :mod:`smm_dynamics.model.bounds`."""
    text = mass_el.get("value")
    mass = _plain_float(text, MAX_MASS)
    if mass is None or 0.0 < abs(mass) < MIN_MASS:  # the checked path says what is wrong
        mass = check_magnitude(
            _float(text, f"{where} <mass value>"), MAX_MASS, f"{where} <mass value>", "kg", min_nonzero=MIN_MASS
        )
    return mass


def _inertia_values(in_el: ET.Element, where: str) -> list[float]:
    """``ixx, ixy, ixz, iyy, iyz, izz`` [kg m^2] of an ``<inertia>`` element (0 when absent)."""
    texts = [in_el.get(k) for k in _INERTIA_KEYS]
    vals = [_plain_float(t, MAX_INERTIA) for t in texts]
    if None in vals:  # an absent or not plain number: the checked path
        vals = [_float(t, f"{where} <inertia {k}>", 0.0) for k, t in zip(_INERTIA_KEYS, texts, strict=True)]
        for k, x in zip(_INERTIA_KEYS, vals, strict=True):
            check_magnitude(x, MAX_INERTIA, f"{where} <inertia {k}>", "kg m^2")
    return vals


def _parse_inertial(link: str, elem: ET.Element | None) -> InertialSpec | None:
    if elem is None:
        return None
    where = f"link {link!r}"
    in_where = f"{where} <inertial>"
    kids = _by_tag(elem)
    R, com = _origin(_one(kids, "origin", in_where), in_where)
    mass_el = _one(kids, "mass", in_where)
    if mass_el is None:
        raise MalformedURDF("", f"{where}: <inertial> without <mass>")
    mass = _mass(mass_el, where)
    in_el = _one(kids, "inertia", in_where)
    if in_el is None:
        raise MalformedURDF("", f"{where}: <inertial> without <inertia>")
    xx, xy, xz, yy, yz, zz = _inertia_values(in_el, where)
    I_in = np.array((xx, xy, xz, xy, yy, yz, xz, yz, zz)).reshape(3, 3)
    inertia = I_in if R[0, 0] == R[1, 1] == R[2, 2] == 1.0 else R @ I_in @ R.T  # identity: the common case
    if mass < 0.0:
        raise InvalidMass(link, mass)
    if mass == 0.0 and not inertia.any():
        return None
    # the full checks apply to each moving body after fixed links are merged (check_body_inertias)
    return InertialSpec(mass=mass, com=com, inertia=inertia)


def check_mass_properties(link: str, mass: float, inertia: np.ndarray, note: str = "") -> None:
    """Reject non-physical mass properties of a body: mass [kg], inertia about the CoM (3, 3) [kg m^2].

    A body of mass 0 with zero inertia is massless (accepted). With mass > 0 the
    principal moments must be >= 0 (a thin rod or a point mass has zero moments)
    and satisfy the triangle inequality, both to the relative tolerance
    :data:`INERTIA_RTOL` of the largest moment plus ``mass * INERTIA_FLOOR_M2``.

    Args:
        link: Name of the link (the moving link of a merged body), for the message.
        mass: Mass [kg].
        inertia: Rotational inertia about the centre of mass [kg m^2], shape (3, 3).
        note: Extra text for the message (e.g. the fixed links merged into the body).

    Raises:
        InvalidMass: Inertia given with mass <= 0, or a mass above 1e15 kg.
        InvalidInertia: A negative principal moment, or one larger than the sum of the other two.
    """
    try:
        eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    except np.linalg.LinAlgError:
        raise InvalidInertia(link, [np.nan] * 3, "eigenvalues cannot be computed (overflow)" + note) from None
    if not np.all(np.isfinite(eig)) or not math.isfinite(mass * 1.0) or mass > 1e15:
        raise InvalidMass(link, mass) if mass > 1e15 else InvalidInertia(link, eig, "not finite" + note)
    if mass == 0.0 and not np.any(inertia):
        return
    if mass <= 0.0:
        raise InvalidMass(link, mass)
    # tolerance: INERTIA_RTOL of the largest moment, plus the inertia of the mass at 1 micrometre
    # (the rounding of merged bodies whose moments are all zero, e.g. point masses: +-1e-20 kg m^2)
    scale = float(np.max(np.abs(eig))) + mass * INERTIA_FLOOR_M2 / INERTIA_RTOL
    if np.min(eig) < -INERTIA_RTOL * scale:
        raise InvalidInertia(link, eig, "not positive definite (a principal moment is negative)" + note)
    s = float(np.sum(eig))
    for e in eig:
        if e > s - e + INERTIA_RTOL * scale:
            raise InvalidInertia(
                link,
                eig,
                "violates the triangle inequality (a principal moment exceeds the sum of the other two)" + note,
            )


def _limits(
    lim: ET.Element | None, jtype: str, where: str, source: str, deviations: list[str]
) -> tuple[float, float, float, float]:
    """Limits of a movable joint: ``lower, upper`` [rad or m] (``-inf, inf`` when absent), ``effort``, ``velocity``.

    Effort [N m or N] and velocity [rad/s or m/s] are 0 (unknown) when absent.
    """
    lower, upper, effort, velocity = -math.inf, math.inf, 0.0, 0.0
    if jtype in ("revolute", "prismatic"):
        if lim is None:
            deviations.append(f"{where} ({jtype}) has no <limit>: treated as unlimited")
        elif lim.get("lower") is None and lim.get("upper") is None:
            deviations.append(f"{where} ({jtype}) <limit> has no lower/upper: treated as unlimited")
        else:
            lower, upper = _plain_float(lim.get("lower"), MAX_LIMIT), _plain_float(lim.get("upper"), MAX_LIMIT)
            if lower is None or upper is None:  # absent or not plain: the checked path
                lower = _float(lim.get("lower"), f"{where} <limit lower>", 0.0)
                upper = _float(lim.get("upper"), f"{where} <limit upper>", 0.0)
                for key, x in (("lower", lower), ("upper", upper)):
                    check_magnitude(x, MAX_LIMIT, f"{where} <limit {key}>", "rad or m")
            if lower > upper:
                raise MalformedURDF(source, f"{where} has lower limit {lower} > upper limit {upper}")
    if lim is not None:
        e_text, v_text = lim.get("effort"), lim.get("velocity")
        for key, text in (("effort", e_text), ("velocity", v_text)):
            if text is None:
                deviations.append(f"{where} <limit> has no {key}: taken as 0 (unknown)")
        effort, velocity = _plain_float(e_text, MAX_EFFORT), _plain_float(v_text, MAX_EFFORT)
        if effort is None or velocity is None:  # absent or not plain: the checked path
            effort = _float(e_text, f"{where} <limit effort>", 0.0)
            velocity = _float(v_text, f"{where} <limit velocity>", 0.0)
            check_magnitude(effort, MAX_EFFORT, f"{where} <limit effort>", "N m or N")
            check_magnitude(velocity, MAX_EFFORT, f"{where} <limit velocity>", "rad/s or m/s")
        if effort < 0 or velocity < 0:
            raise MalformedURDF(source, f"{where} has a negative effort or velocity limit ({effort}, {velocity})")
    return lower, upper, effort, velocity


def _axis(axis_el: ET.Element | None, where: str) -> list[float] | np.ndarray:
    """The ``<axis xyz>`` of a joint, 3 numbers; ``(1, 0, 0)`` when absent."""
    text = None if axis_el is None else axis_el.get("xyz")
    vals = _plain_floats(text, 3, _FINITE)
    return _floats(text, 3, f"{where} <axis xyz>", (1.0, 0.0, 0.0)) if vals is None else vals


def _unit_axis(axis: list[float] | np.ndarray, where: str, source: str) -> np.ndarray:
    """``axis`` (3 numbers) scaled to unit length, shape (3,); a (near) zero axis is refused."""
    vals = [float(v) for v in axis]
    mags = [abs(v) for v in vals]
    big = max(mags)
    if big < 1e-12:
        raise MalformedURDF(source, f"{where} has a zero <axis>")
    if big == 1.0 and mags.count(0.0) == 2:  # +-e_i, the common case: already unit
        return np.array(vals)
    unit = np.array(vals) / big  # scaled first: no overflow for huge components
    return unit / float(np.linalg.norm(unit))


_Children = tuple[dict[str, ET.Element], dict[str, int] | None]


def _by_tag(elem: ET.Element) -> _Children:
    """An element's children in one pass: the first child of each tag, and the count of each repeated tag (or None)."""
    first: dict[str, ET.Element] = {}
    counts: dict[str, int] | None = None
    for kid in elem:
        tag = kid.tag
        if tag in first:
            if counts is None:
                counts = {}
            counts[tag] = counts.get(tag, 1) + 1
        else:
            first[tag] = kid
    return first, counts


def _one(kids: _Children, tag: str, where: str) -> ET.Element | None:
    """The one child ``tag`` among an element's children by tag (None if absent); several are ambiguous."""
    first, counts = kids
    if counts is not None and tag in counts:
        raise MalformedURDF("", f"{where} has {counts[tag]} <{tag}> elements; one is allowed")
    return first.get(tag)


def _parse_joint(elem: ET.Element, source: str, deviations: list[str]) -> JointSpec:
    name = elem.get("name")
    if not name:
        raise MalformedURDF(source, "a <joint> has no name")
    jtype = elem.get("type")
    if jtype not in _KNOWN_TYPES:
        raise MalformedURDF(source, f"joint {name!r} has unknown type {jtype!r}")
    where = f"joint {name!r}"
    kids = _by_tag(elem)  # one pass over the children instead of a search per tag
    parent_el, child_el = kids[0].get("parent"), kids[0].get("child")  # the first, as find()
    if parent_el is None or not parent_el.get("link"):
        raise MalformedURDF(source, f"{where} has no <parent link=...>")
    if child_el is None or not child_el.get("link"):
        raise MalformedURDF(source, f"{where} has no <child link=...>")
    R, p = _origin(_one(kids, "origin", where), where)
    xyz = _axis(_one(kids, "axis", where), where)
    lower, upper, effort, velocity = -math.inf, math.inf, 0.0, 0.0
    if jtype not in _MOVABLE:
        axis = np.array(xyz, dtype=float)
    else:
        axis = _unit_axis(xyz, where, source)
        lower, upper, effort, velocity = _limits(_one(kids, "limit", where), jtype, where, source, deviations)
    mimic_el = _one(kids, "mimic", where)
    mimic = None if mimic_el is None else mimic_el.get("joint")
    if mimic_el is not None and not mimic:
        raise MalformedURDF(source, f"{where} has a <mimic> without a joint attribute")
    if mimic == name:
        raise MalformedURDF(source, f"{where} mimics itself")
    return JointSpec(
        name=name,
        type=jtype,
        parent=parent_el.get("link"),
        child=child_el.get("link"),
        rotation=R,
        translation=p,
        axis=axis,
        lower=lower,
        upper=upper,
        effort=effort,
        velocity=velocity,
        mimic=mimic,
    )


# --------------------------------------------------------------------------- document


def parse_urdf(text: str | bytes, *, source: str = "<string>", strict: bool = False) -> URDFTree:
    """Parse and validate URDF text into a :class:`URDFTree`.

    Args:
        text: The URDF document.
        source: Path or label used in messages.
        strict: If True, deviations from urdfdom's rules raise
            :class:`~smm_dynamics.exceptions.StrictModeViolation`; otherwise
            they are accepted with one :class:`URDFDeviationWarning` naming them all.

    Returns:
        The validated tree.

    Raises:
        MalformedURDF: XML errors, missing elements, DTDs, bad limits.
        NonFiniteValue: A NaN, infinite or non-numeric number.
        InvalidMass: A link with inertia but non-positive mass.
        InvalidInertia: An inertia that is not positive definite or breaks the triangle inequality.
        InvalidTree: Dangling joint references, several parents, several roots or a cycle.
        ImplausibleValue: A number outside its bound (:mod:`smm_dynamics.model.bounds`).
        ModelTooLarge: Too many tags.
        InvalidParameter: ``text`` is neither str nor bytes.
    """
    if isinstance(text, str):
        try:
            data = text.encode("utf-8")
        except UnicodeEncodeError as exc:  # lone surrogates
            raise MalformedURDF(source, f"cannot encode the text as UTF-8: {exc.reason}") from None
    elif isinstance(text, (bytes, bytearray, memoryview)):
        data = bytes(text)
    else:
        raise InvalidParameter("text", type(text).__name__, "URDF text must be str or bytes")
    root_el = parse_xml(data, source)
    try:
        return _build_tree(root_el, source, strict, data)
    except (MalformedURDF, NonFiniteValue, InvalidMass, InvalidInertia, ImplausibleValue) as exc:
        if isinstance(exc, MalformedURDF) and not exc.source:
            raise MalformedURDF(source, exc.reason) from None
        raise


def _text(root_el: ET.Element, data: bytes) -> str:
    """The document as text: its bytes if ASCII (every supported encoding reads ASCII alike), else re-serialized."""
    if data.isascii():
        return data.decode("ascii")
    try:
        return ET.tostring(root_el, encoding="unicode")
    except RecursionError:
        raise MalformedURDF("", "elements nested too deeply to re-serialize the document") from None


def _parse_links(root_el: ET.Element, source: str) -> dict[str, LinkSpec]:
    """The ``<link>`` elements by name (at least one, names unique, at most ``MAX_JOINTS + 1``)."""
    links: dict[str, LinkSpec] = {}
    link_elements = root_el.findall("link")
    if len(link_elements) > MAX_JOINTS + 1:
        raise MalformedURDF(source, f"{len(link_elements)} links, more than the {MAX_JOINTS + 1} accepted")
    for el in link_elements:
        name = el.get("name")
        if not name:
            raise MalformedURDF(source, "a <link> has no name")
        if name in links:
            raise MalformedURDF(source, f"link name {name!r} is used twice")
        links[name] = LinkSpec(name=name, inertial=_parse_inertial(name, _single(el, "inertial", f"link {name!r}")))
    if not links:
        raise MalformedURDF(source, "no <link> element")
    return links


def _connect(
    links: dict[str, LinkSpec], joints: dict[str, JointSpec], source: str
) -> tuple[dict[str, list[str]], dict[str, str]]:
    """Child joints of each link (document order) and the parent joint of each child link, checked."""
    child_joints: dict[str, list[str]] = {ln: [] for ln in links}
    parent_joint: dict[str, str] = {}
    for js in joints.values():
        for role, ln in (("parent", js.parent), ("child", js.child)):
            if ln not in links:
                raise InvalidTree(source, f"joint {js.name!r} names unknown {role} link {ln!r}")
        if js.child in parent_joint:
            raise InvalidTree(
                source,
                f"link {js.child!r} is the child of two joints: {parent_joint[js.child]!r} and {js.name!r}",
            )
        if js.parent == js.child:
            raise InvalidTree(source, f"joint {js.name!r} connects link {js.parent!r} to itself")
        parent_joint[js.child] = js.name
        child_joints[js.parent].append(js.name)
    return child_joints, parent_joint


def _check_mimics(joints: dict[str, JointSpec], source: str) -> None:
    """Every ``<mimic>`` names an existing joint and the mimic chains have no cycle."""
    for js in joints.values():
        if js.mimic is not None and js.mimic not in joints:
            raise MalformedURDF(source, f"joint {js.name!r} mimics unknown joint {js.mimic!r}")
        seen, j = [js.name], js.mimic
        while j is not None:
            if j in seen:
                raise MalformedURDF(source, f"mimic cycle: {' -> '.join([*seen, j])}")
            seen.append(j)
            j = joints[j].mimic


def _build_tree(root_el: ET.Element, source: str, strict: bool, data: bytes) -> URDFTree:
    deviations: list[str] = []
    joint_elements = root_el.findall("joint")
    if len(joint_elements) > MAX_JOINTS:
        raise MalformedURDF(source, f"{len(joint_elements)} joints, more than the {MAX_JOINTS} accepted")
    links = _parse_links(root_el, source)
    joints: dict[str, JointSpec] = {}
    for el in joint_elements:
        js = _parse_joint(el, source, deviations)
        if js.name in joints:
            raise MalformedURDF(source, f"joint name {js.name!r} is used twice")
        joints[js.name] = js
    child_joints, parent_joint = _connect(links, joints, source)
    roots = [ln for ln in links if ln not in parent_joint]
    if not roots:
        raise InvalidTree(source, "every link has a parent: the joints form a cycle")
    if len(roots) > 1:
        raise InvalidTree(source, f"the links do not form one tree; several roots: {', '.join(roots)}")
    tree = URDFTree(
        name=root_el.get("name", "robot"),
        links=links,
        joints=joints,
        root=roots[0],
        child_joints=child_joints,
        parent_joint=parent_joint,
        source=source,
        deviations=deviations,
        xml=_text(root_el, data),
    )
    reached = set(tree.subtree_links(tree.root))
    if len(reached) != len(links):
        lost = [ln for ln in links if ln not in reached]
        raise InvalidTree(source, f"links {', '.join(lost)} are not connected to root {tree.root!r} (cycle)")
    _check_mimics(joints, source)
    if deviations:
        if strict:
            raise StrictModeViolation(source, deviations)
        warnings.warn(
            f"{source}: loaded despite deviations from urdfdom's rules: " + "; ".join(deviations),
            URDFDeviationWarning,
            stacklevel=3,
        )
    return tree
