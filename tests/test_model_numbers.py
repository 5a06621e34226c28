"""The fast number path of the URDF reader refuses exactly what the checked (regex) path refuses.

``_plain_float`` / ``_plain_floats`` (character-set check, ``float()``, bound check) return
a value or None; on None the reader takes the checked path, which raises. The reference
below is the checked path as it was before the fast path existed: a literal regex per
number (C ``strtod`` decimal forms only), ``float()``, finiteness, then the bound.
"""

from __future__ import annotations

import math
import random
import re
import sys

import numpy as np
import pytest

from smm_dynamics.exceptions import ImplausibleValue, MalformedURDF, NonFiniteValue
from smm_dynamics.model.bounds import MAX_LENGTH
from smm_dynamics.model.loader import load_string
from smm_dynamics.model.xml_safe import _float, _floats, _plain_float, _plain_floats

_LITERAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_XML_SPACE = " \t\n\r"


def _reference(text: str, n: int | None, bound: float = math.inf) -> list[float] | None:
    """The old checked path: the numbers, or None where it raised."""
    parts = [p for p in re.split(r"[ \t\n\r]+", text) if p] if n is not None else [text.strip(_XML_SPACE)]
    if n is not None and len(parts) != n:
        return None
    out = []
    for p in parts:
        if not _LITERAL.fullmatch(p):
            return None
        v = float(p)
        if not math.isfinite(v) or abs(v) > bound:
            return None
        out.append(v)
    return out


FORMS = [
    "1",
    "-1.5",
    "+.5",
    "5.",
    "0",
    "-0",
    "1e3",
    "1E+03",
    "2.5e-7",
    "007",
    "1e308",
    "1.7976931348623157e308",
    " 1 ",
    "\t1\n",
    "\r\n-2\t",  # XML white space around
    "1_0",
    "1__0",
    "_1",
    "1e1_0",  # Python-only underscores
    "nan",
    "NaN",
    "-nan",
    "inf",
    "+inf",
    "-Infinity",
    "infinity",
    "iNf",  # non-finite names
    "1e999",
    "-1e400",  # overflow to infinity
    "0x1p3",
    "0x10",
    "1j",
    "1e",
    ".",
    "",
    " ",
    "e5",
    "--1",
    "+-1",
    "1.2.3",
    "1 2",
    "1,5",
    "1e+",
    ".e1",
    "\u0661",
    "\uff11",
    "1\u0660",  # Arabic-Indic and full-width digits
    "\x0b1",
    "1\x0c",
    "\x1c1",
    "1\x1f",
    "\u20031",
    "1\u00a0",
    "\u3000",  # non-XML white space
]


@pytest.mark.parametrize("text", FORMS)
def test_plain_float_refuses_exactly_what_the_checked_path_refuses(text):
    ref = _reference(text, None)
    fast = _plain_float(text)
    assert (fast is None) == (ref is None), text
    if ref is not None:
        assert fast == ref[0] and math.copysign(1.0, fast) == math.copysign(1.0, ref[0])
        assert _float(text, "w") == ref[0]
    else:
        with pytest.raises(NonFiniteValue):
            _float(text, "w")


@pytest.mark.parametrize("text", FORMS)
def test_plain_floats_refuses_exactly_what_the_checked_path_refuses(text):
    for vec in (f"{text} 0 0", f"0 {text} 0", f"0\t0\n{text}", text):
        ref = _reference(vec, 3)
        fast = _plain_floats(vec, 3, sys.float_info.max)
        assert (fast is None) == (ref is None), vec
        if ref is not None:
            assert fast == ref
            np.testing.assert_array_equal(_floats(vec, 3, "w"), ref)
        else:
            with pytest.raises((NonFiniteValue, MalformedURDF)):
                _floats(vec, 3, "w")


def test_random_strings_agree_with_the_checked_path():
    rng = random.Random(20261215)
    alphabet = "0123456789+-.eE \t\n_naifx\x0b\u0661"
    for _ in range(20000):
        text = "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 7)))
        ref1, fast1 = _reference(text, None), _plain_float(text)
        assert (fast1 is None) == (ref1 is None) and (ref1 is None or fast1 == ref1[0]), repr(text)
        ref3, fast3 = _reference(text, 3), _plain_floats(text, 3, sys.float_info.max)
        assert (fast3 is None) == (ref3 is None) and (ref3 is None or fast3 == ref3), repr(text)


@pytest.mark.parametrize("value", [MAX_LENGTH, -MAX_LENGTH, 0.0])
def test_bound_is_inclusive_on_both_paths(value):
    text = f"{value!r} 0 0"
    assert _plain_floats(text, 3, MAX_LENGTH) == [value, 0.0, 0.0]
    assert _floats(text, 3, "w", None, MAX_LENGTH, "m")[0] == value


@pytest.mark.parametrize("value", ["10000.000001", "-1e5", "1e308"])
def test_out_of_bound_goes_to_the_checked_path_which_names_it(value):
    text = f"0 {value} 0"
    assert _plain_floats(text, 3, MAX_LENGTH) is None
    with pytest.raises(ImplausibleValue, match="m"):
        _floats(text, 3, "w", None, MAX_LENGTH, "m")


_URDF = """<robot name="r">
  <link name="base"><inertial><mass value="{mass}"/>
    <inertia ixx="{i}" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="l1"><inertial><origin xyz="{xyz}" rpy="0 0 0"/><mass value="1"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="{rpy}"/><axis xyz="{axis}"/>
    <limit lower="{lower}" upper="1" effort="{effort}" velocity="1"/></joint>
</robot>"""
_GOOD = {"mass": "2", "i": "1", "xyz": "0 0 0.05", "rpy": "0 0 0", "axis": "0 0 1", "lower": "-1", "effort": "3"}


@pytest.mark.parametrize("field", sorted(_GOOD))
@pytest.mark.parametrize("bad", ["1_0", "nan", "inf", "1e999", "\u0661", "0x10", "1e"])
def test_a_bad_number_in_any_field_is_refused_with_its_place(field, bad):
    fields = dict(_GOOD)
    fields[field] = bad if field not in ("xyz", "rpy", "axis") else f"0 {bad} 1"
    with pytest.raises((NonFiniteValue, MalformedURDF)) as err:
        load_string(_URDF.format(**fields))
    assert repr(bad) in str(err.value) or bad in str(err.value)


def test_good_numbers_load_to_the_values_written():
    robot = load_string(_URDF.format(**{**_GOOD, "xyz": "0 0 .05", "rpy": "0 0 +0.5", "lower": "-1.", "i": "1E0"}))
    m = robot.model
    assert m.lowerPositionLimit[-1] == -1.0 and m.effortLimit[-1] == 3.0
    np.testing.assert_allclose(m.jointPlacements[2].translation, [0.0, 0.0, 0.1], rtol=0, atol=0)
    c, s = math.cos(0.5), math.sin(0.5)
    np.testing.assert_allclose(m.jointPlacements[2].rotation, [[c, -s, 0], [s, c, 0], [0, 0, 1]], rtol=0, atol=1e-16)
    np.testing.assert_allclose(m.inertias[2].lever, [0.0, 0.0, 0.05], rtol=0, atol=0)
