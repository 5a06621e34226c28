"""Viewer security: the meshcat server listens on 127.0.0.1 only and ends with ``smm view``; ZMQ
requests time out with a named error; mesh files are read only from the allowed folders."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import smm_dynamics as smm
from smm_dynamics.cli import main
from smm_dynamics.exceptions import UnsafeMeshPath, ViewerConnectionError
from smm_dynamics.viz import mesh_paths, meshcat_view, server

REPO = Path(__file__).resolve().parents[1]


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as in /proc/net/tcp*) in state LISTEN on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                addr, p = local.rsplit(":", 1)
                if state == "0A" and int(p, 16) == port:
                    found.append(addr)
    return found


def _ports(srv: server.Server) -> tuple[int, int]:
    return int(srv.zmq_url.rsplit(":", 1)[1]), int(srv.web_url.split(":")[2].split("/")[0])


@pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="needs Linux /proc/net")
def test_server_listens_on_loopback_only_and_stops():
    srv = server.start_server()
    try:
        for port in _ports(srv):
            addrs = _listening(port)
            assert addrs == ["0100007F"], f"port {port} listens on {addrs} (0100007F is 127.0.0.1)"
        vis = server.connect(server=srv)
        assert vis.url().startswith("http://127.0.0.1:")
    finally:
        srv.stop()
    assert srv.process.returncode is not None
    assert all(_listening(p) == [] for p in _ports(srv))


def test_unanswered_zmq_request_times_out():
    t0 = time.monotonic()
    with pytest.raises(ViewerConnectionError, match="no reply") as exc:
        server.connect("tcp://127.0.0.1:1", timeout=0.5)
    assert exc.value.timeout == 0.5 and time.monotonic() - t0 < 3.0
    with pytest.raises(ViewerConnectionError, match="bad ZMQ address"):
        server.connect("not-a-url", timeout=0.5)


def test_cli_view_unreachable_server_is_a_named_error(capsys):
    t0 = time.monotonic()
    assert main(["view", "titus_rr", "--zmq-url", "tcp://127.0.0.1:1", "--timeout", "0.5"]) == 2
    assert "no reply" in capsys.readouterr().err and time.monotonic() - t0 < 5.0


def _children(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as f:
        return [int(x) for x in f.read().split()]


def _alive(pids: list[int]) -> list[int]:
    return [k for k in pids if os.path.exists(f"/proc/{k}") and "zombie" not in open(f"/proc/{k}/status").read()]


@contextlib.contextmanager
def _live_view():
    """``smm view titus_rr`` in live mode, once it serves: ``(process, web port, its children)``; all ended after."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [sys.executable, "-m", "smm_dynamics.cli", "view", "titus_rr"], stdout=subprocess.PIPE, text=True, env=env
    )
    kids: list[int] = []
    try:
        lines = []
        while not any("serving" in x for x in lines):
            line = proc.stdout.readline()
            assert line, f"smm view ended early: {lines}"
            lines.append(line)
        web_port = int(next(x for x in lines if "http://127.0.0.1:" in x).rsplit(":", 1)[1].split("/")[0])
        kids = _children(proc.pid)
        assert kids and _listening(web_port) == ["0100007F"]
        yield proc, web_port, kids
    finally:
        proc.kill() if proc.poll() is None else None
        proc.stdout.close()
        for k in _alive(kids):  # a failed check must not leave the server behind
            with contextlib.suppress(ProcessLookupError):
                os.kill(k, signal.SIGKILL)


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs Linux /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_ends_smm_view_and_its_server(sig):
    with _live_view() as (proc, web_port, kids):
        proc.send_signal(sig)
        assert proc.wait(timeout=10) == 0
        deadline = time.monotonic() + 3.0  # the server was signalled by smm view; on a loaded machine it may
        while (_alive(kids) or _listening(web_port)) and time.monotonic() < deadline:  # take a moment to exit
            time.sleep(0.05)
        assert _alive(kids) == [] and _listening(web_port) == []


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs Linux /proc")
def test_server_ends_itself_when_smm_view_is_killed():
    """docs/viewer.md: a server whose parent dies, even by SIGKILL (no cleanup runs), ends within a second."""
    with _live_view() as (proc, web_port, kids):
        proc.kill()  # SIGKILL: smm view cannot stop its server
        proc.wait(timeout=10)
        deadline = time.monotonic() + 5.0
        while _alive(kids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _alive(kids) == [] and _listening(web_port) == []


# ------------------------------------------------------------------ mesh paths

_STL = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
_STL += b"endloop\nendfacet\nendsolid t\n"


def _urdf_with_mesh(folder: Path, filename: str) -> Path:
    text = (REPO / "urdf" / "titus_rr.urdf").read_text()
    mesh = f'<geometry><mesh filename="{filename}"/></geometry>'
    text = text.replace('<geometry><box size="1.0 0.05 0.05"/></geometry>', mesh, 1)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "arm.urdf"
    path.write_text(text)
    return path


@pytest.fixture
def tree(tmp_path):
    """``tmp/secret.stl`` outside ``tmp/robot/`` (the URDF's folder), ``tmp/robot/meshes/ok.stl`` inside."""
    (tmp_path / "secret.stl").write_bytes(_STL.replace(b"solid t", b"solid SECRET"))
    (tmp_path / "robot" / "meshes").mkdir(parents=True)
    (tmp_path / "robot" / "meshes" / "ok.stl").write_bytes(_STL)
    return tmp_path


@pytest.mark.parametrize(
    ("uri", "reason"),
    [
        ("{tmp}/secret.stl", "absolute paths"),
        ("../secret.stl", "outside the allowed folder"),
        ("meshes/../../secret.stl", "outside the allowed folder"),
        ("file://{tmp}/secret.stl", "URIs other than package://"),
        ("http://example.com/x.stl", "URIs other than package://"),
        ("package://../../secret.stl", "plain folder name"),
        ("package://nowhere/x.stl", "not mapped"),
        ("meshes/link.stl", "outside the allowed folder"),  # a symlink to ../../secret.stl
    ],
)
def test_meshes_outside_the_urdf_folder_are_refused(tree, uri, reason):
    (tree / "robot" / "meshes" / "link.stl").symlink_to(tree / "secret.stl")
    robot = smm.load(_urdf_with_mesh(tree / "robot", uri.format(tmp=tree)))
    with pytest.raises(UnsafeMeshPath, match=reason):
        meshcat_view.visual_model(robot)


def test_allowed_meshes_load_and_the_override_reads_anywhere(tree):
    robot = smm.load(_urdf_with_mesh(tree / "robot", "meshes/ok.stl"))
    geom = meshcat_view.visual_model(robot)
    assert [Path(g.meshPath) for g in geom.geometryObjects if g.meshPath.endswith(".stl")] == [
        tree / "robot" / "meshes" / "ok.stl"
    ]
    outside = smm.load(_urdf_with_mesh(tree / "other", "../secret.stl"))
    with pytest.raises(UnsafeMeshPath):
        meshcat_view.visual_model(outside)
    for policy in (mesh_paths.MeshPolicy(mesh_dirs=(tree,)), mesh_paths.MeshPolicy(allow_any=True)):
        geom = meshcat_view.visual_model(outside, policy)
        assert any(g.meshPath == str(tree / "secret.stl") for g in geom.geometryObjects)
    pkg = smm.load(_urdf_with_mesh(tree / "other", "package://robot/meshes/ok.stl"))
    geom = meshcat_view.visual_model(pkg, mesh_paths.MeshPolicy(packages={"robot": tree / "robot"}))
    assert any(g.meshPath == str(tree / "robot" / "meshes" / "ok.stl") for g in geom.geometryObjects)


@pytest.mark.parametrize("ref", ["/etc/hostname", "../../secret.png", "file:///etc/hostname"])
def test_dae_textures_outside_are_refused(tree, ref):
    dae = tree / "robot" / "meshes" / "m.dae"
    dae.write_text(
        '<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">'
        f'<library_images><image id="i"><init_from>{ref}</init_from></image></library_images></COLLADA>'
    )
    robot = smm.load(_urdf_with_mesh(tree / "robot", "meshes/m.dae"))
    with pytest.raises(UnsafeMeshPath, match="init_from"):
        meshcat_view.visual_model(robot)


def test_refused_mesh_is_a_cli_error_and_nothing_is_written(tree, capsys):
    path = _urdf_with_mesh(tree / "robot", "../secret.stl")
    out = tree / "page.html"
    assert main(["view", str(path), "--html", str(out)]) == 2
    assert "refused" in capsys.readouterr().err and not out.exists()
    assert main(["view", str(path), "--html", str(out), "--mesh-dir", str(tree)]) == 0
    assert out.read_text().startswith("<!DOCTYPE html>")


def test_html_is_never_written_over_a_fifo_or_folder(tmp_path, capsys):
    import stat

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for target in (fifo, tmp_path):
        assert main(["view", "titus_rr", "--html", str(target)]) == 2
        assert "not a regular file" in capsys.readouterr().err
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    from smm_dynamics.exceptions import OutputError
    from smm_dynamics.result import Result
    from smm_dynamics.viz import playback

    with pytest.raises(OutputError):
        playback.save_animation(Result([0.0], {}, parameters={"model": "titus_rr"}), fifo)


def test_oversized_mesh_is_refused_before_reading(tree):
    big = tree / "robot" / "meshes" / "big.stl"
    with open(big, "wb") as f:
        f.truncate(mesh_paths.MAX_MESH_BYTES + 1)  # sparse: no disk used
    robot = smm.load(_urdf_with_mesh(tree / "robot", "meshes/big.stl"))
    with pytest.raises(UnsafeMeshPath, match="bytes, over"):
        meshcat_view.visual_model(robot)


def test_a_description_without_urdf_text_is_a_named_error():
    import dataclasses

    from smm_dynamics.exceptions import ViewerInputError
    from smm_dynamics.viz import scene

    bare = dataclasses.replace(smm.load("titus_rr"), urdf="")  # e.g. built by hand from a pin.Model
    with pytest.raises(ViewerInputError, match=r"'titus_rr'.*URDF text cannot be drawn"):
        scene(bare)
