"""Atomic output: complete files or nothing, ordinary permissions."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest

from smm_dynamics import _io
from smm_dynamics.exceptions import OutputError


def test_write_json_npz_and_permissions(tmp_path):
    p = _io.write_json(tmp_path / "sub" / "a.json", {"x": np.arange(3), "y": np.float64(2.5)})
    assert json.loads(p.read_text()) == {"x": [0, 1, 2], "y": 2.5}
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask
    z = _io.write_npz(tmp_path / "b.npz", {"a": np.eye(2)})
    np.testing.assert_array_equal(np.load(z)["a"], np.eye(2))


def test_interrupted_write_leaves_old_file_and_no_temporary(tmp_path):
    dest = tmp_path / "out.txt"
    _io.write_text(dest, "old")

    def writer(fh):
        fh.write(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _io.atomic_write(dest, writer)
    assert dest.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_output_under_a_file_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="cannot write"):
        _io.write_text(blocker / "out.json", "{}")
    with pytest.raises(OutputError, match="directory"):
        _io.write_text(tmp_path, "{}")


def test_json_is_strict_and_converts_numpy_paths_and_non_finite(tmp_path):
    obj = {"a": np.array([1.0, np.inf]), "b": np.float32(np.nan), 3: tmp_path, "c": (np.int64(2), -np.inf)}
    p = _io.write_json(tmp_path / "x.json", obj)
    assert json.loads(p.read_text()) == {"a": [1.0, None], "b": None, "3": str(tmp_path), "c": [2, None]}
    assert "NaN" not in p.read_text() and "Infinity" not in p.read_text()
