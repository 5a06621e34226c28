"""The scripts of examples/ run as a user runs them (a subprocess, a scratch folder) and print the right numbers."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _run(script: str, *args: str, cwd: Path, timeout: float = 240) -> str:
    env = {
        **os.environ,
        "MPLBACKEND": "Agg",
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def _number(text: str, label: str) -> float:
    m = re.search(re.escape(label) + r"\s*=?\s*:?\s*([-+0-9.eE]+)", text)
    assert m, f"{label!r} not in output:\n{text}"
    return float(m.group(1))


def test_every_example_is_tested() -> None:
    tested = set(re.findall(r'_run\("([a-z_0-9]+\.py)"', Path(__file__).read_text()))
    assert tested == {p.name for p in EXAMPLES.glob("*.py")}


def test_mount_arm_gjm(tmp_path: Path) -> None:
    out = _run("mount_arm_gjm.py", cwd=tmp_path)
    assert "GJM shape: (6, 6)" in out
    assert _number(out, "|J* theta_dot - Pinocchio twist|") < 1e-12  # GJM == Pinocchio with zero momentum
    assert _number(out, "momentum |p|") < 1e-12 and _number(out, "|L|") < 1e-12
    assert 0 < _number(out, "base speed") < 0.01  # the 500 kg base reacts, slightly
    assert 0.0 < _number(out, "|J* - J_fixed| / |J_fixed|") < 0.1  # heavy base: close to the fixed-base Jacobian


def test_map_pdw(tmp_path: Path) -> None:
    out = _run("map_pdw.py", str(tmp_path / "pdw"), cwd=tmp_path)
    bands = [
        tuple(map(float, b)) for b in re.findall(r"\[([0-9.]+), ([0-9.]+)\]", out.split("PDW bands")[1].split("\n")[0])
    ]
    assert len(bands) == 2
    assert abs(bands[1][0] - 19 / 14) < 1e-3 and abs(bands[1][1] - 29 / 14) < 1e-3  # closed form (docs/workspace.md)
    assert 0.6 < _number(out, "PDW area fraction:") < 0.7
    assert (tmp_path / "pdw" / "map.npz").stat().st_size > 0
    assert sorted(p.name for p in (tmp_path / "pdw").glob("*.png")) == ["joint_space.png", "workspace.png"]


def test_cmg_steering_comparison(tmp_path: Path) -> None:
    out = _run("cmg_steering_comparison.py", cwd=tmp_path)
    rows = {
        m[0]: tuple(map(float, m[1:]))
        for m in re.findall(r"^(valk2018-\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)$", out, re.M)
    }
    assert set(rows) == {f"valk2018-{f}-{law}" for f in ("fig5", "fig6") for law in ("dsea", "odsr")}
    for fig in ("fig5", "fig6"):
        dsea, odsr = rows[f"valk2018-{fig}-dsea"], rows[f"valk2018-{fig}-odsr"]
        assert dsea[0] < odsr[0]  # DSEA escapes sooner (Valk et al. 2018, Sec. VI)
        assert dsea[1] < odsr[1]  # with lower peak gimbal rates
        assert 0 < dsea[0] < 1.0


@pytest.mark.skipif(importlib.util.find_spec("meshcat") is None, reason="meshcat not installed")
def test_smm_vscmg_meshcat(tmp_path: Path) -> None:
    out = _run("smm_vscmg_meshcat.py", str(tmp_path / "smm"), "3.0", cwd=tmp_path)
    assert _number(out, "simulated") == pytest.approx(3.0)
    assert _number(out, "end-effector error: max") < 20.0  # mm: computed torque tracks the curve
    assert _number(out, "base attitude error max:") < 0.5  # deg: the VSCMGs hold the attitude
    assert 0.1 < _number(out, "base translation max:") < 50.0  # mm: they cannot hold the position
    assert _number(out, "thruster impulse:") == 0.0  # momentum exchange only
    html = (tmp_path / "smm" / "smm.html").read_text()
    assert "<html>" in html and len(html) > 10_000
    assert {"joints.png", "base.png", "tracking.png"} <= {p.name for p in (tmp_path / "smm").glob("*.png")}
