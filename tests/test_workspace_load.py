"""``WorkspaceMap.load`` on corrupt, hostile and oversized files: a named error (CorruptFile), never a raw one."""

from __future__ import annotations

import io
import json
import os
import tracemalloc
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smm_dynamics.exceptions import CorruptFile, InvalidParameter, ResourceLimit
from smm_dynamics.workspace import WorkspaceMap, workspace_map


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    path = tmp_path_factory.mktemp("map") / "map.npz"
    workspace_map("titus_rr", resolution=12, workers=1, progress=False).save(path)
    return path


def _members(path) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _write(path, arrays, **kw):
    np.savez(path, **arrays, **kw)
    return path


def test_round_trip_still_loads(saved):
    m = WorkspaceMap.load(saved)
    assert m.model == "titus_rr" and m.sigma_min.shape == (12, 12) and len(m.pdw) >= 1


def test_truncated_archive(saved, tmp_path):
    data = saved.read_bytes()
    for cut in (0, 10, len(data) // 2, len(data) - 30):
        bad = tmp_path / f"cut{cut}.npz"
        bad.write_bytes(data[:cut])
        with pytest.raises(CorruptFile):
            WorkspaceMap.load(bad)


def test_truncated_member(saved, tmp_path):
    """A member whose data stop early (header intact) is named."""
    arrays = _members(saved)
    buf = io.BytesIO()
    np.lib.format.write_array(buf, arrays["sigma_min"])
    bad = tmp_path / "short.npz"
    with zipfile.ZipFile(bad, "w") as zf:
        for k, v in arrays.items():
            if k != "sigma_min":
                b = io.BytesIO()
                np.lib.format.write_array(b, v)
                zf.writestr(f"{k}.npy", b.getvalue())
        zf.writestr("sigma_min.npy", buf.getvalue()[:-40])
    with pytest.raises(CorruptFile, match=r"sigma_min.*truncated"):
        WorkspaceMap.load(bad)


@pytest.mark.parametrize("missing", ["meta", "sigma_min", "singular", "axis1", "band_configurations"])
def test_missing_entries(saved, tmp_path, missing):
    arrays = _members(saved)
    del arrays[missing]
    with pytest.raises(CorruptFile, match=missing if missing != "meta" else "no 'meta'"):
        WorkspaceMap.load(_write(tmp_path / "m.npz", arrays))


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("sigma_min", np.zeros((12, 11))),  # wrong shape
        ("sigma_min", np.zeros((12, 12), dtype=np.complex128)),  # wrong dtype
        ("singular", np.zeros((3, 5))),  # wrong width
        ("singular_component", np.zeros(0)),  # float where integers belong / wrong length
        ("periodic", np.array([1.5, 2.0])),
        ("lower", np.array([np.nan, 0.0])),  # non-finite
        ("meta", np.array(b"not json")),  # bytes, not a string
        ("meta", np.array("[" * 5000 + "]" * 5000)),  # deep JSON
        ("meta", np.array("{}")),
        ("meta", np.array("3")),
    ],
)
def test_wrong_types_and_shapes(saved, tmp_path, key, value):
    arrays = _members(saved)
    arrays[key] = value
    with pytest.raises(CorruptFile):
        WorkspaceMap.load(_write(tmp_path / "m.npz", arrays))


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mode", "thrusters"),
        ("planar", "yes"),
        ("joints", [{"name": 3}]),
        ("pdw", [[1.0]]),
        ("pdw", [[2.0, 1.0]]),
        ("reachable", [["0", 1]]),
        ("pdw_fraction", 1e308),
        ("pdw_fraction", True),
        ("sampling", "random"),
    ],
)
def test_wrong_metadata_values(saved, tmp_path, field, value):
    arrays = _members(saved)
    meta = json.loads(str(arrays["meta"]))
    meta[field] = value
    arrays["meta"] = np.array(json.dumps(meta))
    with pytest.raises(CorruptFile, match=field if field != "joints" else "joints"):
        WorkspaceMap.load(_write(tmp_path / "m.npz", arrays))


def test_pickled_object_arrays_are_not_read(saved, tmp_path):
    arrays = _members(saved)
    arrays["singular"] = np.array([{"x": 1}, None], dtype=object)
    buf = io.BytesIO()
    np.lib.format.write_array(buf, arrays["singular"], allow_pickle=True)
    bad = tmp_path / "p.npz"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("singular.npy", buf.getvalue())
    with pytest.raises(CorruptFile, match="object"):
        WorkspaceMap.load(bad)


@pytest.mark.parametrize("content", [b"", b"hello", b"\x89PNG\r\n\x1a\n" + b"\0" * 64, b"PK\x03\x04" + b"\xff" * 100])
def test_not_an_npz(tmp_path, content):
    bad = tmp_path / "x.npz"
    bad.write_bytes(content)
    with pytest.raises(CorruptFile):
        WorkspaceMap.load(bad)


def test_non_regular_and_missing_paths(tmp_path):
    fifo = tmp_path / "fifo.npz"
    os.mkfifo(fifo)
    for p in (fifo, tmp_path, tmp_path / "missing.npz", os.devnull):
        with pytest.raises(CorruptFile):
            WorkspaceMap.load(p)  # a FIFO must not block


def test_zip_bomb_refused_before_decompressing(tmp_path):
    """A 64 MiB member (compressing to ~64 KiB) under a 1 MiB budget: refused with the header's size, no allocation."""
    bomb = tmp_path / "bomb.npz"
    np.savez_compressed(bomb, meta=np.array("{}"), sigma_min=np.zeros(1 << 23))
    assert bomb.stat().st_size < 200_000
    tracemalloc.start()
    with pytest.raises(CorruptFile, match="budget"):
        WorkspaceMap.load(bomb, memory_budget=1 << 20)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 4 << 20


def test_header_claiming_a_huge_array_is_refused(tmp_path):
    """An .npy header that declares 10^12 doubles over a few bytes of data."""
    hdr = io.BytesIO()
    np.lib.format.write_array_header_1_0(hdr, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)})
    bad = tmp_path / "liar.npz"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("sigma_min.npy", hdr.getvalue() + b"\0" * 64)
    with pytest.raises(CorruptFile, match="budget"):
        WorkspaceMap.load(bad)


def test_memory_budget_of_maps(monkeypatch):
    with pytest.raises(ResourceLimit, match="budget") as ei:
        workspace_map("titus_rr", resolution=4000, memory_budget=64 << 20)
    assert ei.value.need > ei.value.budget == 64 << 20
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "40M")
    with pytest.raises(ResourceLimit):
        workspace_map("titus_rr", resolution=2000)
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "lots")
    with pytest.raises(InvalidParameter, match="SMM_MEMORY_BUDGET"):
        workspace_map("titus_rr", resolution=8)
    monkeypatch.delenv("SMM_MEMORY_BUDGET")
    for bad in (0, -1.0, float("nan"), float("inf"), "1G", True):
        with pytest.raises(InvalidParameter):
            workspace_map("titus_rr", resolution=8, memory_budget=bad)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzz_byte_flips(saved, tmp_path, data):
    """Random byte changes and truncations: the file loads or raises CorruptFile, nothing else."""
    raw = bytearray(saved.read_bytes())
    for _ in range(data.draw(st.integers(1, 8))):
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] = data.draw(st.integers(0, 255))
    raw = raw[: data.draw(st.integers(1, len(raw)))]
    bad = tmp_path / "fuzz.npz"
    bad.write_bytes(bytes(raw))
    try:
        WorkspaceMap.load(bad)
    except CorruptFile:
        pass
