"""Bad or hostile model input: named errors, limits checked before the work, bounds (issue 10, model side)."""

from __future__ import annotations

import os
import re
import time
import warnings

import numpy as np
import pytest

import smm_dynamics as smm
from smm_dynamics.exceptions import (
    ImplausibleValue,
    InvalidModel,
    InvalidParameter,
    MalformedURDF,
    ModelTooLarge,
    NonFiniteValue,
    SMMError,
)
from smm_dynamics.model import load_string
from smm_dynamics.model.bounds import MAX_CLUSTER_N, data_bytes_estimate

BASE = '<link name="b"><inertial><mass value="10"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link>'


def doc(
    origin='xyz="0 0 0"',
    mass="1",
    inertia='ixx="0.1" iyy="0.1" izz="0.1"',
    limit='lower="-1" upper="1"',
    axis="0 0 1",
    extra="",
):
    return (
        f'<robot name="t">{BASE}<joint name="j" type="revolute"><parent link="b"/><child link="c"/>'
        f'<origin {origin}/><axis xyz="{axis}"/><limit {limit} effort="1" velocity="1"/></joint>'
        f'<link name="c"><inertial><mass value="{mass}"/><inertia {inertia}/></inertial>{extra}</link></robot>'
    )


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"origin": 'xyz="0 \u0661 0"'}, NonFiniteValue, "\u0661"),  # Arabic-Indic one
        ({"mass": "\uff11"}, NonFiniteValue, "mass"),  # full-width one
        ({"mass": "1\u2003"}, NonFiniteValue, "mass"),  # em space is not XML white space
        ({"origin": 'xyz="0\u00a00 0"'}, MalformedURDF, "expected 3 numbers"),  # no-break space
        ({"origin": 'xyz="1_0 0 0"'}, NonFiniteValue, "1_0"),
        ({"origin": 'xyz="0x10 0 0"'}, NonFiniteValue, "0x10"),
        ({"mass": "1" + "0" * 400}, NonFiniteValue, "mass"),  # 400 digits: inf as a double
        ({"mass": "1e-320"}, ImplausibleValue, "at least 1e-12 kg"),
        ({"mass": "1e10"}, ImplausibleValue, "1e\\+09 kg"),
        ({"origin": 'xyz="1e200 0 0"'}, ImplausibleValue, "origin xyz"),
        ({"origin": 'rpy="0 0 1e200"'}, ImplausibleValue, "origin rpy"),
        ({"inertia": 'ixx="1e300" iyy="1e300" izz="1e300"'}, ImplausibleValue, "ixx"),
        ({"limit": 'lower="-1e300" upper="1"'}, ImplausibleValue, "limit lower"),
    ],
)
def test_numbers_are_ascii_strtod_literals_within_bounds(kwargs, error, match):
    with pytest.raises(error, match=match):
        load_string(doc(**kwargs), ee_frame="c")


def test_huge_axis_components_are_normalized_without_overflow():
    robot = load_string(doc(axis="1e300 1e300 0"), ee_frame="c")
    np.testing.assert_allclose(robot.model.joints[2].extract().axis, [2**-0.5, 2**-0.5, 0], atol=1e-15)


def test_deep_xml_is_named_or_loads():
    """5,000 nested elements in a <visual>: no RecursionError (ASCII is kept as read; non-ASCII is re-serialized)."""
    deep = "<visual>" + "<a>" * 5000 + "</a>" * 5000 + "</visual>"
    robot = load_string(doc(extra=deep), ee_frame="c")
    assert robot.n_arm == 1
    with pytest.raises(MalformedURDF, match="nested too deeply"):
        load_string(doc(extra=deep.replace("<visual>", "<visual><!-- \u00e9 -->")), ee_frame="c")


def test_tag_count_checked_before_parsing():
    text = doc(extra="<a/>" * 600_000)
    t0 = time.perf_counter()
    with pytest.raises(ModelTooLarge, match="tags") as info:
        load_string(text, ee_frame="c")
    assert time.perf_counter() - t0 < 0.5
    assert info.value.estimate > info.value.limit


def test_file_size_checked_before_reading(tmp_path):
    big = tmp_path / "big.urdf"
    with open(big, "wb") as fh:
        fh.truncate(2**30)  # sparse: 1 GiB of zeros
    t0 = time.perf_counter()
    with pytest.raises(MalformedURDF, match="1073741824 bytes, larger than"):
        smm.load(big)
    assert time.perf_counter() - t0 < 0.5


def test_fifo_is_not_read(tmp_path):
    from smm_dynamics.model.loader import read_urdf_bytes

    fifo = tmp_path / "robot.urdf"
    os.mkfifo(fifo)
    with pytest.raises(MalformedURDF, match="not a regular file"):
        read_urdf_bytes(fifo)  # no writer: a blocking open would hang here
    for not_a_file in (fifo, tmp_path):  # was UnknownModel "unknown model" with the bundled names
        with pytest.raises(InvalidParameter, match="exists but is not a regular file"):
            smm.load(not_a_file)


def _chain(n: int) -> str:
    links = "".join(
        f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link>'
        for i in range(n + 1)
    )
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/><axis xyz="0 0 1"/>'
        f'<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for i in range(n)
    )
    return f'<robot name="chain">{links}{joints}</robot>'


def test_pin_data_memory_estimated_before_building(monkeypatch):
    t0 = time.perf_counter()
    with pytest.raises(ModelTooLarge, match=r"pin\.Data for nv = 506") as info:
        load_string(_chain(500), ee_frame="l500")
    assert time.perf_counter() - t0 < 2.0  # createData would take minutes and 8 GB
    assert info.value.estimate == pytest.approx(data_bytes_estimate(506)) and info.value.estimate > 8e9
    monkeypatch.setenv("SMM_DYNAMICS_MAX_DATA_BYTES", "1e6")
    with pytest.raises(ModelTooLarge, match="SMM_DYNAMICS_MAX_DATA_BYTES"):
        load_string(_chain(20), ee_frame="l20")
    monkeypatch.setenv("SMM_DYNAMICS_MAX_DATA_BYTES", "lots")
    with pytest.raises(InvalidParameter, match="SMM_DYNAMICS_MAX_DATA_BYTES"):
        load_string(_chain(2), ee_frame="l2")


def test_data_estimate_is_cubic():
    # measured on chains (nv = 56, 106, 206): 15, 82, 561 MB of pin.Data
    for nv, mb in ((56, 15), (106, 82), (206, 561)):
        assert 0.7 < data_bytes_estimate(nv) / (mb * 2**20) < 1.3


@pytest.mark.parametrize(
    "source", [5, None, b"titus_rr", 3.5, ["titus_rr"]], ids=["int", "None", "bytes", "float", "list"]
)
def test_load_argument_types(source):
    with pytest.raises(InvalidParameter, match="source"):
        smm.load(source)


def test_load_keyword_types():
    with pytest.raises(InvalidParameter, match="strict"):
        smm.load("titus_rr", strict="yes")
    with pytest.raises(InvalidParameter, match="keep_off_chain_joints"):
        smm.load("titus_rr", keep_off_chain_joints="no")
    with pytest.raises(InvalidParameter, match="ee_frame"):
        smm.load("titus_rr", ee_frame=3)
    with pytest.raises(InvalidParameter, match="text"):
        load_string(5)
    for name in (5, ""):  # was reported as a bad 'source'
        with pytest.raises(InvalidParameter, match="invalid name="):
            load_string(doc(), name=name)
    with pytest.raises(MalformedURDF, match="UTF-8"):
        load_string(doc().replace("<robot", "<robot a='\ud800'"))


# --------------------------------------------------------------------------- sidecars


def _with_sidecar(tmp_path, side: str | bytes):
    (tmp_path / "x.urdf").write_text(doc())
    path = tmp_path / "x.smm.toml"
    if isinstance(side, bytes):
        path.write_bytes(side)
    else:
        path.write_text(side)
    return tmp_path / "x.urdf"


@pytest.mark.parametrize(
    ("side", "match"),
    [
        (
            '[model]\nee_frame = "c"\n[cmg]\ntype = "orthogonal_triad"\nh = "15.71"\n',
            r"\[cmg\] h = '15.71' must be a number",
        ),
        ('[model]\nee_frame = "c"\n[cmg]\ntype = "orthogonal_triad"\nh = true\n', "must be a number"),
        ('[cmg]\ntype = "pyramid"\nn = 100000000\n', rf"n = 100000000 must be an integer in \[1, {MAX_CLUSTER_N}\]"),
        ('[cmg]\ntype = "pyramid"\nn = true\n', "n = True must be an integer"),
        ('[cmg]\ntype = "custom"\ngimbal_axes = [' + "[0, 0, 1]," * 100 + "]\n", "more than 64"),
        ('[cmg]\ntype = "orthogonal_triad"\nh = 1e300\n', "within"),
        (b'[model]\nname = "\xff\xfe"\n', "not UTF-8"),
        ("a = " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
        ("[model]\nname = 1\n", "must be str"),
        ('[model]\nroot = "sideways"\n', "sideways"),
        ("[telemetry]\nrate = 1\n", r"unknown table \[telemetry\]"),
        ("[model]\nkeep_off_chain_joints = 1\n", "must be bool"),
        ('[mount]\narm = "ur5"\nbase_mass = -5\n', r"\[mount\] would be ignored|base_mass = -5 must be > 0"),
        ("[mount]\nbase_mass = 1" + "0" * 400 + "\n", "too large an integer"),
        # an empty name read as "the default" and an empty [cmg] as "no cluster": silence before
        ('[model]\nee_frame = ""\n', "ee_frame = '' must be a non-empty name"),
        ('[model]\nname = "  "\n', "name = '  ' must be a non-empty name"),
    ],
)
def test_bad_sidecars_are_named(tmp_path, side, match):
    with pytest.raises(InvalidModel, match=match):
        smm.load(_with_sidecar(tmp_path, side))


def test_empty_cmg_table_is_an_error_not_no_cluster(tmp_path):
    from smm_dynamics.exceptions import InvalidCluster

    with pytest.raises(InvalidCluster, match=r"\[cmg\] table: key 'type' is missing"):
        smm.load(_with_sidecar(tmp_path, "[cmg]\n"))


def test_mount_table_next_to_a_urdf_is_not_ignored(tmp_path):
    with pytest.raises(InvalidModel, match=r"\[mount\] table .* would be ignored"):
        smm.load(_with_sidecar(tmp_path, '[mount]\narm = "ur5"\nbase_mass = 5.0\n'))


def test_oversized_sidecar(tmp_path):
    with pytest.raises(InvalidModel, match="larger than"):
        smm.load(_with_sidecar(tmp_path, "# " + "x" * (2 * 1024 * 1024) + "\n"))


def test_bundled_style_mount_sidecars(tmp_path, monkeypatch):
    """Mounted-model sidecars (read from a bundled-model folder): missing arm, negative mass, ignored keys."""
    from smm_dynamics.model import loader, resources

    for f in (resources.bundled_dir() / "titus_rr.smm.toml", resources.bundled_dir() / "titus_rr.urdf"):
        (tmp_path / f.name).write_bytes(f.read_bytes())
    monkeypatch.setenv("SMM_DYNAMICS_URDF_DIR", str(tmp_path))
    resources.bundled_dir.cache_clear()
    try:
        cases = {
            "noarm": ("[mount]\nbase_mass = 5.0\n", "exactly one of 'arm'"),
            "neg": ('[mount]\narm = "ur5"\nbase_mass = -5\n', "base_mass = -5 must be > 0"),
            "root": ('[model]\nroot = "planar"\n[mount]\narm = "ur5"\nbase_mass = 5.0\n', "root would be ignored"),
            "twoee": (
                '[model]\nee_frame = "tool0"\n[mount]\nbase_mass = 5.0\n[[mount.arms]]\narm = "ur5"\n',
                "ee_frame would be ignored",
            ),
            "armkey": ('[mount]\nbase_mass = 5.0\n[[mount.arms]]\narm = "ur5"\ncolour = 1\n', "unknown key"),
            "strmass": ('[mount]\narm = "ur5"\nbase_mass = "5"\n', "must be a number"),
        }
        for name, (text, _) in cases.items():
            (tmp_path / f"{name}.smm.toml").write_text(text)
        for name, (_, match) in cases.items():
            with pytest.raises(InvalidModel, match=match):
                smm.load(name)
        assert "titus_rr" in loader.names()
    finally:
        resources.bundled_dir.cache_clear()


def test_every_refusal_is_an_smm_error():
    for text in ("", "<robot/>", "<robot name='t'><link name='a'/></robot>", "\x00\x01", "<?xml version='1.0'?>"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with pytest.raises(SMMError):
                load_string(text)


def test_read_urdf_bytes_reads_whole_files_and_refuses_larger_than_the_limit(tmp_path, monkeypatch):
    """Two reads for a regular file (its size, then EOF); unknown sizes (0 in /proc) in pieces; the cap holds."""
    from pathlib import Path

    from smm_dynamics.model import loader

    big = tmp_path / "big.urdf"
    big.write_bytes(bytes(range(256)) * 1000)  # 256 kB, more than one 64 kB piece
    assert loader.read_urdf_bytes(big) == big.read_bytes()
    proc = Path("/proc/self/cmdline")  # size reported as 0
    if proc.is_file():
        assert loader.read_urdf_bytes(proc) == proc.read_bytes()
    monkeypatch.setattr(loader, "MAX_URDF_BYTES", 100)
    ok, over = tmp_path / "ok.urdf", tmp_path / "over.urdf"
    ok.write_bytes(b"x" * 100)
    over.write_bytes(b"x" * 101)
    assert loader.read_urdf_bytes(ok) == b"x" * 100
    with pytest.raises(MalformedURDF, match="file is 101 bytes, larger than the 100 accepted"):
        loader.read_urdf_bytes(over)


def test_tag_count_limit_is_exact_at_the_boundary(monkeypatch):
    """The '<' count is skipped only for documents with fewer bytes than the limit (they cannot exceed it)."""
    from smm_dynamics.model import xml_safe

    text = b'<robot name="r"><link name="a"/></robot>'
    tags = text.count(b"<")
    monkeypatch.setattr(xml_safe, "MAX_XML_TAGS", tags)
    assert xml_safe.parse_xml(text, "s").tag == "robot"  # len(text) > limit: counted, at the limit
    monkeypatch.setattr(xml_safe, "MAX_XML_TAGS", tags - 1)
    with pytest.raises(ModelTooLarge, match="tags"):
        xml_safe.parse_xml(text, "s")
    monkeypatch.setattr(xml_safe, "MAX_XML_TAGS", len(text))  # not counted: cannot hold more '<' than bytes
    assert xml_safe.parse_xml(text, "s").tag == "robot"


def test_comments_and_processing_instructions_are_dropped_as_elementtree_does():
    """The parser's builtin comment factory gives the tree ``ET.fromstring`` gives, and the same XML errors."""
    import xml.etree.ElementTree as ET

    from smm_dynamics.model import xml_safe

    doc = b'<?xml version="1.0"?><!-- a --><?pi x?><robot name="r"><!-- b -->'
    doc += b'<link name="l"><?p q?></link>t<!--c--></robot>'
    assert ET.tostring(xml_safe.parse_xml(doc, "s")) == ET.tostring(ET.fromstring(doc))
    for bad in (b"<robot><a></robot>", b"<robot>&e;</robot>", b"", b"<robot", b"<robot><!-- -- --></robot>"):
        with pytest.raises(ET.ParseError) as ref:
            ET.fromstring(bad)
        with pytest.raises(MalformedURDF, match=re.escape(f"XML error: {ref.value}")):
            xml_safe.parse_xml(bad, "s")
