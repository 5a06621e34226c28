"""Bundled models are package data found through importlib.resources, in every kind of install (issue 9)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import smm_dynamics as smm
from smm_dynamics.model.resources import bundled_dir

ROOT = Path(__file__).resolve().parents[1]
_NETWORK = ("Could not find a version", "NewConnectionError", "Temporary failure in name resolution", "No matching")


def test_bundled_dir_is_package_data():
    folder = bundled_dir()
    assert folder == Path(smm.__file__).parent / "model" / "bundled"
    names = sorted(p.name[: -len(".smm.toml")] for p in folder.glob("*.smm.toml"))
    assert names == smm.models.names() and "dual_ur5_on_satellite" in names
    for n in names:  # every bundled URDF has its sidecar
        urdf = folder / f"{n}.urdf"
        assert urdf.is_file() or "[mount]" in (folder / f"{n}.smm.toml").read_text()


def test_pip_install_target_finds_bundled_models(tmp_path):
    """A real ``pip install --no-deps --target DIR``: every bundled model loads from DIR, outside the source tree."""
    src = tmp_path / "src"
    src.mkdir()
    for f in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / f, src / f)
    shutil.copytree(ROOT / "smm_dynamics", src / "smm_dynamics", ignore=shutil.ignore_patterns("__pycache__"))
    target = tmp_path / "target"
    pip = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(src)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    if pip.returncode != 0 and any(k in pip.stderr + pip.stdout for k in _NETWORK):
        pytest.skip("pip cannot fetch the build backend (no network)")
    assert pip.returncode == 0, pip.stderr[-2000:]
    code = (
        "import json, smm_dynamics as smm\n"
        "print(json.dumps({'file': smm.__file__, 'names': smm.models.names(),"
        " 'n_arm': {n: smm.load(n).n_arm for n in smm.models.names()}}))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "SMM_DYNAMICS_URDF_DIR")}
    env["PYTHONPATH"] = str(target)
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120
    )
    assert run.returncode == 0, run.stderr[-2000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert Path(out["file"]).is_relative_to(target)
    assert out["names"] == smm.models.names()
    assert out["n_arm"]["dual_ur5_on_satellite"] == 12 and out["n_arm"]["titus_rr"] == 2
