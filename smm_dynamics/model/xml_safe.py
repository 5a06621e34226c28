"""Safe XML reading for URDF text: no DTDs or entities, strict numbers, single elements.

The standard library's expat parser is used twice: first with handlers that
refuse any ``<!DOCTYPE`` or entity declaration (in any encoding, before anything
is expanded), then through ElementTree for the tree itself. Numbers must be
decimal literals as C's ``strtod`` reads them (no Python-only ``1_0``, no NaN or
infinity).
"""

from __future__ import annotations

import math
import re
import sys
import xml.etree.ElementTree as ET
from xml.parsers import expat as pyexpat

import numpy as np

from smm_dynamics.exceptions import MalformedURDF, ModelTooLarge, NonFiniteValue
from smm_dynamics.model.bounds import MAX_ANGLE, MAX_LENGTH, MAX_XML_TAGS, check_magnitude

__all__ = ["MAX_URDF_BYTES", "parse_xml", "rpy_to_matrix"]

#: Largest URDF text accepted [bytes]; a robot description is far smaller.
MAX_URDF_BYTES = 64 * 1024 * 1024


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw angles, ``Rz(yaw) Ry(pitch) Rx(roll)``.

    Args:
        rpy: Roll, pitch, yaw [rad], shape (3,).

    Returns:
        Rotation matrix, shape (3, 3).
    """
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        (
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            -sp,
            cp * sr,
            cp * cr,
        )
    ).reshape(3, 3)


# a decimal floating-point literal as C's strtod reads it, ASCII digits only (no Python-only "1_0",
# no "nan"/"inf", no Arabic-Indic or full-width digits, which Python's float() would accept)
_LITERAL = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_NUMBER = re.compile(_LITERAL)
_SPACE = "[ \t\n\r]+"  # XML white space
_SPLIT = re.compile(_SPACE)


def _number(text: str, where: str) -> float:
    if not _NUMBER.fullmatch(text):
        raise NonFiniteValue(where, text)
    val = float(text)
    if not math.isfinite(val):
        raise NonFiniteValue(where, text)
    return val


# Fast path. Over these characters Python's float() reads exactly the _LITERAL grammar (its other forms
# need "_", letters other than e/E, or non-ASCII), and XML white space is all the white space left.
_PLAIN = "0123456789+-.eE \t\n\r"
_FINITE = sys.float_info.max


def _plain_floats(text: str | None, n: int, bound: float) -> list[float] | None:
    """``n`` numbers of ``text`` if each is a plain literal within ``+-bound``, else None.

    None (absent, another character, a wrong count, a malformed literal, a value
    out of bounds or not finite) sends the caller to :func:`_floats`, which says what is wrong.
    ``bound`` must be finite (``_FINITE``, the largest float, for no bound).
    """
    if text is None or text.strip(_PLAIN):
        return None
    parts = text.split()
    if len(parts) != n:
        return None
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        return None
    for v in vals:
        if not -bound <= v <= bound:  # NaN fails too
            return None
    return vals


def _plain_float(text: str | None, bound: float = _FINITE) -> float | None:
    """One number of ``text`` if it is a plain literal within ``+-bound``, else None (see :func:`_plain_floats`).

    ``bound`` must be finite (the default is the largest float): infinity is not a number here.
    """
    if text is None or text.strip(_PLAIN):
        return None
    try:
        v = float(text)  # strips XML white space; refuses "1 2"
    except ValueError:
        return None
    return v if -bound <= v <= bound else None


def _floats(
    text: str | None,
    n: int,
    where: str,
    default: tuple[float, ...] | None = None,
    bound: float = math.inf,
    unit: str = "",
) -> np.ndarray:
    """``n`` numbers of an attribute, each within ``+-bound`` (``ImplausibleValue`` outside)."""
    if text is None:
        if default is None:
            raise MalformedURDF("", f"missing attribute in {where}")
        return np.array(default, dtype=float)
    vals = _plain_floats(text, n, min(bound, _FINITE))
    if vals is None:
        parts = [p for p in _SPLIT.split(text) if p]  # XML white space only (no Unicode spaces)
        if len(parts) != n:
            raise MalformedURDF("", f"{where}: expected {n} numbers, got {text!r}")
        vals = [_number(p, where) for p in parts]
        big = max(map(abs, vals))
        if big > bound:
            check_magnitude(big, bound, where, unit)
    return np.array(vals)


def _float(text: str | None, where: str, default: float | None = None) -> float:
    if text is None:
        if default is None:
            raise MalformedURDF("", f"missing attribute {where}")
        return default
    val = _plain_float(text)
    return _number(text.strip(" \t\n\r"), where) if val is None else val


def _single(elem: ET.Element, tag: str, where: str) -> ET.Element | None:
    """The one child ``tag`` of ``elem`` (None if absent); several are ambiguous."""
    found = elem.findall(tag)
    if len(found) > 1:
        raise MalformedURDF("", f"{where} has {len(found)} <{tag}> elements; one is allowed")
    return found[0] if found else None


_EYE3 = np.eye(3)


def _origin(elem: ET.Element | None, where: str) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (3, 3) and translation (3,) [m] of an ``<origin>`` element (identity if None)."""
    if elem is None:
        return _EYE3.copy(), np.zeros(3)
    xyz_text, rpy_text = elem.get("xyz"), elem.get("rpy")
    xyz = [0.0, 0.0, 0.0] if xyz_text is None else _plain_floats(xyz_text, 3, MAX_LENGTH)
    if xyz is None:
        xyz = _floats(xyz_text, 3, f"{where} <origin xyz>", None, MAX_LENGTH, "m")
    if rpy_text is None:
        return _EYE3.copy(), np.array(xyz, dtype=float)
    rpy = _plain_floats(rpy_text, 3, MAX_ANGLE)
    if rpy is None:
        rpy = _floats(rpy_text, 3, f"{where} <origin rpy>", None, MAX_ANGLE, "rad")
    R = rpy_to_matrix(rpy) if any(rpy) else _EYE3.copy()
    return R, np.array(xyz, dtype=float)


# --------------------------------------------------------------------------- elements


class _DeclarationFound(Exception):
    pass


_ASCII_COMPATIBLE = {"utf-8", "utf8", "us-ascii", "ascii", "iso-8859-1", "latin-1", "latin1"}
_DECLARED = re.compile(rb"<\?xml[^>]*?encoding[ \t\r\n]*=[ \t\r\n]*[\"']([A-Za-z0-9._-]+)")


def _plainly_without_declarations(data: bytes) -> bool:
    """True if ``data`` is in an ASCII-compatible encoding and has no ``<!DOCTYPE`` or ``<!ENTITY``.

    A DTD or entity declaration needs those bytes literally in UTF-8, ASCII or
    Latin-1; any other encoding (a UTF-16 BOM or NUL bytes at the start, another
    declared encoding) goes through the expat check.
    """
    if b"\x00" in data[:4] or data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return False
    m = _DECLARED.match(data.removeprefix(b"\xef\xbb\xbf")[:400])
    if m is not None and m.group(1).decode("ascii").lower() not in _ASCII_COMPATIBLE:
        return False
    return b"<!DOCTYPE" not in data and b"<!ENTITY" not in data


def _refuse_declarations(data: bytes, source: str) -> None:
    """Raise if the document declares a DTD or an entity, whatever its encoding.

    expat reports a ``<!DOCTYPE`` (internal or external subset) and every entity
    declaration to these handlers before any entity is expanded, in UTF-8,
    UTF-16 or any declared encoding, so nothing can be expanded or fetched.
    """
    if _plainly_without_declarations(data):
        return

    def refuse(*_: object) -> None:
        raise _DeclarationFound

    parser = pyexpat.ParserCreate()
    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    parser.UnparsedEntityDeclHandler = refuse
    parser.ExternalEntityRefHandler = refuse
    parser.SetParamEntityParsing(pyexpat.XML_PARAM_ENTITY_PARSING_NEVER)
    try:
        parser.Parse(data, True)
    except _DeclarationFound:
        raise MalformedURDF(source, "document type or entity declarations are not allowed in a URDF") from None
    except pyexpat.ExpatError:
        pass  # reported with its position by the real parse below
    except ValueError as exc:  # e.g. "multi-byte encodings are not supported"
        raise MalformedURDF(source, f"cannot decode the document: {exc}") from None


def _pi_dropped(target: str, text: str | None = None) -> None:
    """Processing-instruction factory: nothing to build, the instruction is dropped."""


def parse_xml(data: bytes, source: str) -> ET.Element:
    """Parse URDF bytes into an ElementTree root ``<robot>`` element, refusing DTDs and entities.

    Raises:
        MalformedURDF: Too large, a declaration, an XML or decoding error, or a root other than ``<robot>``.
        ModelTooLarge: More than :data:`~smm_dynamics.model.bounds.MAX_XML_TAGS` tags.
    """
    if len(data) > MAX_URDF_BYTES:
        raise MalformedURDF(source, f"file is {len(data)} bytes, larger than the {MAX_URDF_BYTES} accepted")
    tags = data.count(b"<") if len(data) > MAX_XML_TAGS else 0  # no more '<' than bytes: no scan needed
    if tags > MAX_XML_TAGS:
        raise ModelTooLarge(source, "the number of '<' (tags and comments) in the document", tags, MAX_XML_TAGS)
    _refuse_declarations(data, source)
    # comments and processing instructions are dropped (insert_comments/insert_pis are False); the factory only
    # builds the object that is then dropped, so a builtin (str of a str is itself) instead of ET.Comment saves a
    # Python call per comment (xacro output has many)
    parser = ET.XMLParser(target=ET.TreeBuilder(comment_factory=str, pi_factory=_pi_dropped))
    try:
        parser.feed(data)
        root = parser.close()
    except RecursionError:  # the C parser is iterative; kept in case of a pure-Python ElementTree
        raise MalformedURDF(source, "elements nested too deeply") from None
    except ET.ParseError as exc:
        raise MalformedURDF(source, f"XML error: {exc}") from None
    except ValueError as exc:
        raise MalformedURDF(source, f"cannot decode the document: {exc}") from None
    if root.tag != "robot":
        raise MalformedURDF(source, f"root element is <{root.tag}>, expected <robot>")
    return root
