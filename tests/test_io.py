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


def test_only_the_final_folder_is_created(tmp_path):
    p = _io.write_text(tmp_path / "new" / "a.txt", "x")  # one level: the folder the file goes into
    assert p.read_text() == "x"
    with pytest.raises(OutputError, match="does not exist"):
        _io.write_text(tmp_path / "missing" / "deeper" / "a.txt", "x")
    assert not (tmp_path / "missing").exists()  # nothing created on the way
    assert _io.make_folder(tmp_path / "run1") == tmp_path / "run1" and (tmp_path / "run1").is_dir()
    assert _io.make_folder(tmp_path / "run1").is_dir()  # an existing folder is fine
    with pytest.raises(OutputError, match="does not exist"):
        _io.make_folder(tmp_path / "a" / "b")
    assert not (tmp_path / "a").exists()


def test_file_and_folder_checks_name_what_is_in_the_way(tmp_path):
    (tmp_path / "f").write_text("keep")
    os.mkfifo(tmp_path / "fifo")
    os.symlink(tmp_path / "nowhere", tmp_path / "dangling")
    with pytest.raises(OutputError, match="a folder is expected") as exc:
        _io.check_folder_path(tmp_path / "f")
    assert exc.value.path == str(tmp_path / "f")
    with pytest.raises(OutputError, match="FIFO"):
        _io.check_folder_path(tmp_path / "fifo")
    with pytest.raises(OutputError, match="device node"):
        _io.check_folder_path("/dev/null")
    with pytest.raises(OutputError, match="dangling"):
        _io.check_folder_path(tmp_path / "dangling")
    with pytest.raises(OutputError, match="FIFO"):
        _io.check_file_path(tmp_path / "fifo")
    with pytest.raises(OutputError, match="directory"):
        _io.check_file_path(tmp_path)
    with pytest.raises(OutputError, match="does not exist"):
        _io.check_file_path(tmp_path / "new" / "x.html")  # a file option: its folder must exist
    with pytest.raises(OutputError, match=r"[Nn]ot a (folder|directory)"):
        _io.check_file_path(tmp_path / "f" / "x.html")
    with pytest.raises(OutputError, match="non-empty"):
        _io.check_file_path("")
    assert _io.check_file_path(tmp_path / "f") == tmp_path / "f"  # a regular file may be replaced
    assert stat.S_ISFIFO(os.lstat(tmp_path / "fifo").st_mode) and (tmp_path / "f").read_text() == "keep"


def test_result_save_refuses_a_file_and_turns_a_full_disk_into_an_output_error(tmp_path, monkeypatch):
    import errno

    from smm_dynamics.result import Result

    r = Result(np.linspace(0.0, 1.0, 3), {"x": np.ones((3, 2))}, {"m": 1.0}, name="t", kind="k", parameters={})
    (tmp_path / "file").write_text("keep")
    with pytest.raises(OutputError, match="a folder is expected"):
        r.save(tmp_path / "file")
    with pytest.raises(OutputError, match="does not exist"):
        r.save(tmp_path / "no" / "such")
    saved = r.save(tmp_path / "run")
    before = [p.read_bytes() for p in saved]

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(_io.os, "fsync", full)
    with pytest.raises(OutputError, match="No space left") as exc:
        r.save(tmp_path / "run")
    assert exc.value.path == str(tmp_path / "run" / "arrays.npz")
    monkeypatch.undo()
    assert [p.read_bytes() for p in saved] == before  # the previous run is intact, no temporaries left
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["arrays.npz", "metrics.json"]
    np.testing.assert_array_equal(Result.load(tmp_path / "run")["x"], np.ones((3, 2)))
