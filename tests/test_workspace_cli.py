"""The ``smm map`` command (``smm_dynamics/workspace_cli.py``): outputs, interruption, limit parsing."""

from __future__ import annotations

import argparse
import json
import math

import pytest

from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.workspace import WorkspaceMap

PI = math.pi


def _parse(argv):
    from smm_dynamics.workspace_cli import add_map_parser

    p = argparse.ArgumentParser()
    add_map_parser(p.add_subparsers(dest="command"))
    return p.parse_args(argv)


def test_cli_map_writes_reloadable_outputs(tmp_path, capsys):
    from smm_dynamics.workspace_cli import run_map

    out = tmp_path / "rr"
    args = _parse(
        [
            "map",
            "titus_rr",
            "--resolution",
            "64",
            "--workers",
            "1",
            "--out",
            str(out),
            "--json",
            "--limit",
            "joint1=-pi/2:pi/2",
        ]
    )
    assert run_map(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert sorted(p.name for p in out.iterdir()) == ["joint_space.png", "map.npz", "summary.json", "workspace.png"]
    assert json.loads((out / "summary.json").read_text())["pdw"] == summary["pdw"]
    back = WorkspaceMap.load(out / "map.npz")
    assert [list(b) for b in back.pdw] == summary["pdw"] and len(back.pdw) == 2
    assert back.lower[0] == pytest.approx(-PI / 2) and back.upper[0] == pytest.approx(PI / 2)
    # human summary
    assert (
        run_map(
            _parse(
                ["map", "titus_rp", "--resolution", "32", "--workers", "1", "--out", str(tmp_path / "rp"), "--no-plots"]
            )
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "PDW fraction" in text and "reachable" in text


def test_cli_interrupt_writes_nothing(tmp_path, monkeypatch):
    import smm_dynamics.workspace as ws
    from smm_dynamics.workspace_cli import run_map

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(ws, "workspace_map", boom)
    out = tmp_path / "never"
    assert run_map(_parse(["map", "titus_rr", "--out", str(out)])) == 130
    assert not out.exists()


def test_cli_interrupt_while_writing_leaves_nothing(tmp_path, monkeypatch):
    """Outputs are staged and moved in only when all exist: an interruption in the figures writes nothing."""
    from smm_dynamics.workspace_cli import run_map

    def boom(self, path):
        raise KeyboardInterrupt

    monkeypatch.setattr(WorkspaceMap, "plot", boom)
    out = tmp_path / "never"
    assert run_map(_parse(["map", "titus_rr", "--resolution", "16", "--workers", "1", "--out", str(out)])) == 130
    assert not out.exists() and list(tmp_path.iterdir()) == []  # no staging folder left either


def test_cli_limit_parsing():
    from smm_dynamics.workspace_cli import parse_limit

    assert parse_limit("joint1=-pi/2:pi/2") == ("joint1", (-PI / 2, PI / 2))
    assert parse_limit("j=0.5:3*pi/4") == ("j", (0.5, 3 * PI / 4))
    for bad in ("joint1", "joint1=1", "joint1=a:b", "j=__import__('os'):1"):
        with pytest.raises(InvalidParameter):
            parse_limit(bad)
