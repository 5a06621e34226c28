"""``smm map`` with worker processes under SIGINT/SIGTERM: no process survives, the previous output stays.

Each run is a subprocess in its own session; every process it starts (the
workers, the fork server, multiprocessing's resource tracker) inherits that
session id, so the survivors are found by scanning ``/proc`` for it.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smm_dynamics.exceptions import OutputError
from smm_dynamics.workspace import WorkspaceMap

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")

ROOT = Path(__file__).resolve().parents[1]
CMD = [sys.executable, "-c", "import sys; from smm_dynamics.cli import main; sys.exit(main())", "map"]
LONG = ["ur5_on_satellite", "--samples", "300000", "--workers", "2", "--no-plots"]


def _session(sid: int) -> list[int]:
    """Live (non-zombie) processes whose session id is ``sid``."""
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            fields = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid and fields[0] != "Z":
            out.append(int(d))
    return out


def _start(args: list[str]) -> subprocess.Popen:
    """Start ``smm map ARGS`` in a new session; stderr goes to a temporary file (``p.err()`` reads it).

    Files, not pipes: a survivor holding a pipe would block the test instead of failing it.
    """
    import tempfile

    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    err = tempfile.TemporaryFile(mode="w+")
    p = subprocess.Popen(CMD + args, env=env, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL, stderr=err)
    p.err = lambda: (err.seek(0), err.read())[1]
    return p


def _wait_gone(sid: int, timeout: float = 10.0) -> list[int]:
    t_end = time.monotonic() + timeout
    left = _session(sid)
    while left and time.monotonic() < t_end:
        time.sleep(0.05)
        left = _session(sid)
    return left


def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


@pytest.fixture()
def previous(tmp_path) -> Path:
    """A complete earlier output folder (small map)."""
    out = tmp_path / "out"
    p = _start(["titus_rr", "--resolution", "16", "--workers", "1", "--no-plots", "--out", str(out)])
    assert p.wait(60) == 0, p.err()
    assert sorted(os.listdir(out)) == ["map.npz", "summary.json"]
    return out


def _interrupt(args: list[str], sig: int, when, timeout: float = 60.0) -> tuple[int, str, list[int]]:
    """Start a run, send ``sig`` once ``when(sid)`` is true, return (exit status, stderr, survivors)."""
    p = _start(args)
    t_end = time.monotonic() + timeout
    while not when(p.pid) and p.poll() is None and time.monotonic() < t_end:
        time.sleep(0.02)
    assert p.poll() is None, "the run finished before the signal: make it longer"
    os.kill(p.pid, sig)
    try:
        code = p.wait(timeout)
    except subprocess.TimeoutExpired:  # a hang: clean up, then fail
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
        pytest.fail("smm map did not exit after the signal")
    return code, p.err(), _wait_gone(p.pid)


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_during_the_computation_ends_every_process(previous, sig, code):
    before = _digest(previous)

    def workers_running(sid):  # main, fork server, resource tracker, two workers
        return len(_session(sid)) >= 5

    status, err, left = _interrupt([*LONG, "--out", str(previous)], sig, workers_running)
    assert status == code, err
    assert left == [], f"processes survived: {left}"
    assert "interrupted" in err and "Traceback" not in err
    assert _digest(previous) == before
    assert [p for p in previous.parent.iterdir() if ".partial-" in p.name] == []


@pytest.mark.parametrize("delay", [0.0, 0.15, 0.3, 0.5, 0.8, 1.2])
def test_ctrl_c_while_the_pool_starts_does_not_hang(previous, delay):
    """SIGINT at staggered moments of start-up (imports, loading, fork server and workers starting)."""
    before = _digest(previous)
    t0 = time.monotonic()
    status, err, left = _interrupt(
        [*LONG, "--out", str(previous)], signal.SIGINT, lambda sid: time.monotonic() - t0 >= delay
    )
    # before main() installs its handlers (interpreter start-up, imports) Python dies of the SIGINT itself
    assert status in (130, -signal.SIGINT), err
    assert left == [], f"processes survived: {left}"
    assert _digest(previous) == before


def test_concurrent_runs_leave_one_complete_set(tmp_path):
    out = tmp_path / "shared"
    runs = [
        _start(["titus_rr", "--resolution", "48", "--workers", "1", "--no-plots", "--out", str(out), *lim])
        for lim in ([], ["--limit", "joint1=-pi/2:pi/2"], ["--limit", "joint2=-1:1"])
    ]
    for p in runs:
        assert p.wait(120) == 0, p.err()
    assert sorted(os.listdir(out)) == ["map.npz", "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    back = WorkspaceMap.load(out / "map.npz")
    assert [list(b) for b in back.pdw] == summary["pdw"]
    assert [float(x) for x in back.lower] == [j["lower"] for j in summary["joints"]]
    assert [p.name for p in tmp_path.iterdir()] == ["shared"]


# ------------------------------------------------------------------ in-process: write phase and bad destinations


def _args(out: Path, *extra: str):
    import argparse

    from smm_dynamics.workspace_cli import add_map_parser

    p = argparse.ArgumentParser()
    add_map_parser(p.add_subparsers(dest="command"))
    return p.parse_args(
        ["map", "titus_rr", "--resolution", "16", "--workers", "1", "--no-plots", "--out", str(out), *extra]
    )


def test_sigterm_in_the_write_phase_keeps_the_previous_output(previous, monkeypatch):
    from smm_dynamics import workspace_cli

    before = _digest(previous)

    def term(stage, out):
        raise workspace_cli._Terminated()

    monkeypatch.setattr(workspace_cli, "_commit", term)
    assert workspace_cli.run_map(_args(previous)) == 143
    assert _digest(previous) == before
    assert [p.name for p in previous.parent.iterdir()] == ["out"]


def test_stale_staging_folders_are_cleaned_live_ones_kept(previous):
    from smm_dynamics.workspace_cli import run_map

    dead = previous.parent / ".out.partial-999999999-abcd"  # no such process
    legacy = previous.parent / ".out.partial-xyz"
    live = previous.parent / f".out.partial-{os.getppid()}-efgh"  # a process that runs (the test's parent)
    for d in (dead, legacy, live):
        d.mkdir()
        (d / "map.npz").write_bytes(b"half")
    assert run_map(_args(previous)) == 0
    assert not dead.exists() and not legacy.exists() and live.exists()


@pytest.mark.parametrize("kind", ["file", "fifo", "devnull", "foreign", "symlink"])
def test_out_that_must_not_be_replaced_is_an_output_error(tmp_path, kind):
    from smm_dynamics.workspace_cli import run_map

    target = tmp_path / "target"
    if kind == "file":
        target.write_text("keep")
    elif kind == "fifo":
        os.mkfifo(target)
    elif kind == "devnull":
        target = Path(os.devnull)
    elif kind == "foreign":
        target.mkdir()
        (target / "thesis.tex").write_text("keep")
    else:
        (tmp_path / "real").mkdir()
        target.symlink_to(tmp_path / "real")
    st = os.lstat(target)
    with pytest.raises(OutputError) as ei:
        run_map(_args(target))
    assert str(target) in str(ei.value)
    assert os.lstat(target).st_mode == st.st_mode and os.lstat(target).st_ino == st.st_ino
    if kind == "file":
        assert target.read_text() == "keep"


def test_full_disk_is_an_output_error_and_keeps_the_previous_output(previous, monkeypatch):
    from smm_dynamics import _io
    from smm_dynamics.workspace_cli import run_map

    before = _digest(previous)
    real = os.fsync

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(_io.os, "fsync", full)
    with pytest.raises(OutputError, match="No space left"):
        run_map(_args(previous))
    monkeypatch.setattr(_io.os, "fsync", real)
    assert _digest(previous) == before
    assert [p.name for p in previous.parent.iterdir()] == ["out"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_parent_is_an_output_error(tmp_path):
    from smm_dynamics.workspace_cli import run_map

    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(OutputError, match="not writable"):
            run_map(_args(ro / "out"))
    finally:
        ro.chmod(0o700)


def test_replacement_without_rename_exchange(previous, monkeypatch):
    """Where renameat2(RENAME_EXCHANGE) is missing, two renames replace the folder; nothing is left over."""
    from smm_dynamics import workspace_cli

    monkeypatch.setattr(workspace_cli, "_exchange", lambda a, b: False)
    before = _digest(previous)
    assert workspace_cli.run_map(_args(previous, "--limit", "joint1=-1:1")) == 0
    after = _digest(previous)
    assert sorted(after) == ["map.npz", "summary.json"] and after != before
    assert json.loads((previous / "summary.json").read_text())["joints"][0]["lower"] == -1.0
    assert [p.name for p in previous.parent.iterdir()] == ["out"]


def test_ctrl_c_inside_a_lazy_c_extension_import_is_an_interruption(monkeypatch, capsys):
    """A SIGINT during a C extension's init (scipy's HiGHS under ``scipy.stats``) surfaces as an
    ImportError caused by the KeyboardInterrupt: ``smm map`` reports the interruption (exit 130);
    any other ImportError still propagates."""
    import argparse

    import smm_dynamics.workspace_cli as wc

    def interrupted_import(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as k:
            raise ImportError("initialization failed") from k

    monkeypatch.setattr(wc, "_run_map", interrupted_import)
    assert wc.run_map(argparse.Namespace(out="x")) == 130
    assert "interrupted" in capsys.readouterr().err

    def broken_import(args):
        raise ImportError("no such module")

    monkeypatch.setattr(wc, "_run_map", broken_import)
    with pytest.raises(ImportError, match="no such module"):
        wc.run_map(argparse.Namespace(out="x"))
