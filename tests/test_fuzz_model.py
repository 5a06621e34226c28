"""Fuzzing the model layer: URDF text and sidecars (issue 10).

Hypothesis mutates a valid branched URDF (attribute values from a list of hostile
literals and random text, deleted, duplicated and renamed elements, joint types,
deep nesting, DTDs, truncation, random bytes) and generates sidecar TOML (random
tables, keys and values of every TOML type, raw bytes). Every outcome is
classified:

* ``named error``: an :class:`~smm_dynamics.exceptions.SMMError`;
* ``accepted``: the model loads and passes the soundness checks below;
* ``crash``: any other exception;
* ``hang``: an input that takes more than :data:`TIME_LIMIT` seconds;
* ``silent-wrong``: accepted, but the mass matrix is not finite, symmetric and positive
  definite, differs from the one built column by column from RNEA, the kinetic
  energy is not ``v^T M v / 2``, the zero-momentum free-floating motion has momentum,
  or (intact documents that Pinocchio's own parser also accepts) the mass matrix,
  nonlinear effects, centroidal momentum or a frame pose differs from Pinocchio's
  parse by more than 1e-12 relative (a number read differently, e.g. ``\u0661``).

The tally is printed; crash, hang and silent-wrong must be zero. ``derandomize=True``
keeps the examples the same from run to run.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
import traceback
import warnings
import xml.etree.ElementTree as ET
from collections import Counter

import numpy as np
import pinocchio as pin
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import smm_dynamics as smm
from smm_dynamics.exceptions import SMMError
from smm_dynamics.model import load_string
from smm_dynamics.model.mount import mount_from_sidecar
from smm_dynamics.model.sidecar import read_sidecar

TIME_LIMIT = 2.0
TALLY: dict[str, Counter] = {"urdf": Counter(), "sidecar": Counter()}
FIRST: dict[str, list[str]] = {"urdf": [], "sidecar": []}

_I = '<inertia ixx="0.2" iyy="0.3" izz="0.4" ixy="0.01" ixz="0" iyz="0"/>'
TEMPLATE = f"""<robot name="fuzz">
<link name="b"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="50"/>{_I}</inertial>
  <visual><geometry><mesh filename="package://x/m.stl"/></geometry></visual></link>
<joint name="j1" type="revolute"><parent link="b"/><child link="l1"/><origin xyz="0 0 0.5" rpy="0 0.1 0"/>
  <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="2"/></joint>
<link name="l1"><inertial><mass value="3"/>{_I}</inertial></link>
<joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/>
  <axis xyz="1 0 0"/><limit lower="0" upper="0.5" effort="10" velocity="2"/></joint>
<link name="l2"><inertial><mass value="2"/>{_I}</inertial></link>
<joint name="j3" type="continuous"><parent link="b"/><child link="l3"/><origin xyz="0 0.4 0" rpy="1 0 0"/>
  <axis xyz="0 1 1"/><mimic joint="j1" multiplier="1"/></joint>
<link name="l3"><inertial><mass value="1"/>{_I}</inertial></link>
<joint name="f" type="fixed"><parent link="l3"/><child link="s"/><origin xyz="0 0 0.1"/></joint>
<link name="s"><inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"""

NASTY = [
    "",
    " ",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "1e309",
    "-1e308",
    "1e-320",
    "1e-9",
    "0",
    "-0",
    "-1",
    "1e9",
    "1e10",
    "\u0661",
    "\uff11",
    "0x10",
    "1_0",
    "1 2",
    "1 2 3",
    "1 2 3 4",
    "1\u00a02 3",
    " 1 2 3 ",
    "1e200 0 0",
    "1" + "0" * 400,
    "0.5 0.5 0.5",
    "-1 -1 -1",
    "1e16",
    "3.0",
    ".5",
    "5.",
    "+1",
    "--1",
    "1e",
    "e1",
    "revolute",
    "fixed",
    "b",
    "l1",
    "j1",
    "\ud800",
    "\x00",
    "<",
    "&amp;",
    "package://../../etc/passwd",
    "-1e-14",
    "1e-14",
    "1e-300",
    "2",
    "0.001",
]
ATTRS = [
    "xyz",
    "rpy",
    "value",
    "ixx",
    "iyy",
    "izz",
    "ixy",
    "lower",
    "upper",
    "effort",
    "velocity",
    "link",
    "name",
    "type",
    "joint",
    "filename",
    "multiplier",
]
TYPES = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical", "", "REVOLUTE"]

_value = st.one_of(st.sampled_from(NASTY), st.text(max_size=12), st.floats().map(repr), st.integers().map(str))
_op = st.sampled_from(["attr", "attr", "attr", "delete", "duplicate", "rename", "jtype", "nest"])
_mutation = st.tuples(_op, st.integers(0, 10**6), st.sampled_from(ATTRS), _value, st.integers(1, 3000))
_tail = st.sampled_from(["none", "none", "none", "truncate", "dtd", "bytes", "bom16"])


def _sound(robot: smm.SpaceManipulator, rng: np.random.Generator) -> str:
    """Empty if the accepted model is physically consistent, else what is wrong."""
    model, data = robot.model, robot.create_data()
    for q in (robot.neutral(), pin.randomConfiguration(model, -np.ones(robot.nq), np.ones(robot.nq))):
        M = smm.mass_matrix(robot, q)
        scale = np.abs(M).max()
        if not np.all(np.isfinite(M)) or np.abs(M - M.T).max() > 1e-12 * scale:
            return "mass matrix not finite or not symmetric"
        if np.linalg.eigvalsh(M).min() <= -1e-9 * scale:
            return "mass matrix not positive definite"
        bias = pin.rnea(model, data, q, np.zeros(robot.nv), np.zeros(robot.nv)).copy()
        cols = np.column_stack([pin.rnea(model, data, q, np.zeros(robot.nv), e) - bias for e in np.eye(robot.nv)])
        if np.abs(cols - M).max() > 1e-9 * scale:
            return "mass matrix differs from RNEA"
        v = rng.normal(size=robot.nv)
        if not math.isclose(smm.kinetic_energy(robot, q, v), 0.5 * v @ M @ v, rel_tol=1e-9, abs_tol=1e-12 * scale):
            return "kinetic energy is not v^T M v / 2"
        p = smm.momentum(robot, q, smm.free_floating_velocity(robot, q, v[robot.n_base_v :]))
        ref = robot.total_mass * (1.0 + np.abs(v).max()) * max(1.0, np.abs(q[:3]).max())
        if max(np.abs(p.linear).max(), np.abs(p.angular).max()) > 1e-8 * ref:
            return "zero-momentum motion has momentum"
    return ""


def _differs_from_pinocchio(robot: smm.SpaceManipulator, text: str, rng: np.random.Generator) -> str:
    """Empty if Pinocchio's own parser refuses ``text`` or agrees with our model (as in the conformance suite)."""
    from test_conformance import _compare

    try:
        ref = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    except Exception:  # Pinocchio refuses what we accepted (e.g. a deviation we allow): nothing to compare
        return ""
    ref.gravity = pin.Motion.Zero()
    if any(not ref.existJointName(n) for n in robot.model.names[2:]) or robot.model.names[1] != "root_joint":
        return ""  # different tree (e.g. a world joint we stripped): not comparable joint by joint
    TALLY["urdf"]["compared with Pinocchio"] += 1
    bad = _compare(robot, ref, rng)
    return "; ".join(f"differs from Pinocchio's parse: {b}" for b in bad)


def _classify(kind: str, fn, label: str, reference: str | None = None) -> None:
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            robot = fn()
            wrong = _sound(robot, rng) or (_differs_from_pinocchio(robot, reference, rng) if reference else "")
            outcome = "silent-wrong" if wrong else "accepted"
            detail = wrong
        except SMMError:
            outcome, detail = "named error", ""
        except Exception:  # a crash is what we count
            outcome, detail = "crash", traceback.format_exc(limit=3)
    if time.perf_counter() - t0 > TIME_LIMIT:
        outcome, detail = "hang", f"{time.perf_counter() - t0:.1f} s"
    TALLY[kind]["tried"] += 1
    TALLY[kind][outcome] += 1
    if outcome in ("crash", "hang", "silent-wrong") and len(FIRST[kind]) < 5:
        FIRST[kind].append(f"{outcome}: {detail}\n  input: {label[:400]!r}")


def _mutate(mutations, tail: str) -> str | bytes:
    root = ET.fromstring(TEMPLATE)
    for op, k, attr, value, depth in mutations:
        elems = list(root.iter())
        el = elems[k % len(elems)]
        parents = {c: p for p in root.iter() for c in p}
        if op == "attr":
            el.set(attr, value)
        elif op == "delete" and el is not root:
            parents[el].remove(el)
        elif op == "duplicate" and el is not root:
            parents[el].append(copy.deepcopy(el))
        elif op == "rename":
            el.set("name", ["b", "l1", "l2", "j1", "j2", "root_joint", value][k % 7])
        elif op == "jtype" and el.tag == "joint":
            el.set("type", TYPES[k % len(TYPES)])
        elif op == "nest":  # expanded after serialization (ElementTree's writer is recursive)
            ET.SubElement(el, "nest", depth=str(depth))
    text = ET.tostring(root, encoding="unicode")
    for d in {m[4] for m in mutations if m[0] == "nest"}:
        text = text.replace(f'<nest depth="{d}" />', "<a>" * d + "</a>" * d)
    if tail == "truncate":
        return text[: len(text) // 2]
    if tail == "dtd":
        return '<!DOCTYPE robot [<!ENTITY e "x">]>' + text
    if tail == "bytes":
        b = bytearray(text.encode("utf-8", "surrogatepass"))
        b[len(b) // 3] = 0xFF
        return bytes(b)
    if tail == "bom16":
        return text.encode("utf-16", "surrogatepass")
    return text


#: Examples per target; ``SMM_FUZZ_EXAMPLES`` raises it for a longer run (the documented tally uses 400).
EXAMPLES = int(os.environ.get("SMM_FUZZ_EXAMPLES", "400"))
_FUZZ = settings(
    max_examples=EXAMPLES, deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck)
)


@_FUZZ
@given(
    st.lists(_mutation, min_size=1, max_size=4), _tail, st.sampled_from([None, "l2", "l3", "s", "j1"]), st.booleans()
)
def _fuzz_urdf(mutations, tail, ee, keep):
    doc = _mutate(mutations, tail)
    # Pinocchio's parser as a second oracle on intact documents (its XML reader is not made for hostile nesting)
    plain = isinstance(doc, str) and tail == "none" and not any(m[0] == "nest" for m in mutations)
    _classify(
        "urdf", lambda: load_string(doc, ee_frame=ee, keep_off_chain_joints=keep), str(doc), doc if plain else None
    )


# --------------------------------------------------------------------------- sidecars

KEYS = {
    "model": ["root", "base_link", "ee_frame", "keep_off_chain_joints", "description", "name", "colour"],
    "mount": ["arm", "base_mass", "base_size", "base_inertia", "mount_position", "mount_rpy", "ee_frame", "x"],
    "cmg": ["type", "n", "h", "skew", "axis", "gimbal_axes", "spin_axes0", "wheel_speed", "wheel_inertia", "q"],
    "telemetry": ["rate"],
}
_scalar = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(),
    st.booleans(),
    st.text(max_size=8),
    st.sampled_from(
        ["15.71", "pyramid", "orthogonal_triad", "parallel", "custom", "free-flyer", "planar", "c", "b", "ur5", "l2"]
    ),
)
_toml_value = st.one_of(_scalar, st.lists(st.one_of(_scalar, st.lists(_scalar, max_size=4)), max_size=5))


def _toml(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf") if math.isinf(x) else repr(x)
    if isinstance(x, str):
        return json.dumps(x)
    return "[" + ", ".join(_toml(v) for v in x) + "]"


_table = st.sampled_from(list(KEYS)).flatmap(
    lambda t: st.tuples(st.just(t), st.dictionaries(st.sampled_from(KEYS[t]), _toml_value, max_size=5))
)


@_FUZZ
@given(st.one_of(st.lists(_table, max_size=3), st.binary(max_size=120)), st.data())
def _fuzz_sidecar(tables, data):
    import tempfile
    from pathlib import Path

    if isinstance(tables, bytes):
        text: str | bytes = tables
    else:
        text = "".join(
            f"[{t}]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in kv.items()) for t, kv in dict(tables).items()
        )
        if data.draw(st.booleans()):  # a valid mount, so that mount_from_sidecar is reached
            text = '[mount]\narm = "ur5"\nbase_mass = 500.0\n' + text.replace("[mount]\n", "[x]\n")
    with tempfile.TemporaryDirectory() as tmp:
        urdf, side = Path(tmp) / "r.urdf", Path(tmp) / "r.smm.toml"
        urdf.write_text(TEMPLATE)
        side.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))

        def run():
            table = read_sidecar(side)
            if "mount" in table:
                return mount_from_sidecar("fuzz", table)
            return smm.load(urdf, ee_frame=None if "model" in table else "l2")

        _classify("sidecar", run, str(text))


def _report(kind: str) -> None:
    t = TALLY[kind]
    print(
        f"\nfuzz {kind}: tried {t['tried']}, named error {t['named error']}, accepted {t['accepted']}, "
        f"crash {t['crash']}, hang {t['hang']}, silent-wrong {t['silent-wrong']}"
    )
    for line in FIRST[kind]:
        print("  " + line)
    assert t["tried"] > 0
    assert t["crash"] == t["hang"] == t["silent-wrong"] == 0, FIRST[kind]


def test_fuzz_urdf_text():
    TALLY["urdf"].clear()
    _fuzz_urdf()
    _report("urdf")
    assert TALLY["urdf"]["accepted"] > 20  # the mutations leave many documents valid: the checks ran
    print(f"  of the accepted, {TALLY['urdf']['compared with Pinocchio']} also parsed by Pinocchio and equal to it")
    assert TALLY["urdf"]["compared with Pinocchio"] > 20


def test_fuzz_sidecars():
    TALLY["sidecar"].clear()
    _fuzz_sidecar()
    _report("sidecar")
