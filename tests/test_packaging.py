"""Packaging metadata: runtime dependencies are what the package uses, one version everywhere, LICENSE."""

from __future__ import annotations

import ast
import importlib.util
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from packaging.requirements import Requirement

import smm_dynamics

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SOURCES = sorted((ROOT / "smm_dynamics").rglob("*.py"))


def _imported_modules() -> set[str]:
    """Top-level names of every module the package imports (anywhere, lazily included)."""
    out: set[str] = set()
    for path in SOURCES:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                out |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                out.add(node.module.split(".")[0])
            elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "import_module" and node.args:
                arg = node.args[0]
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                    out.add(arg.value.split(".")[0])
    return out


def _modules_of(dist: str, candidates: set[str]) -> set[str]:
    """Which of the ``candidates`` (top-level import names) distribution ``dist`` provides.

    By the distribution's top-level metadata, or else by whether the module's file is one of the
    distribution's installed files (cmeel wheels such as ``pin`` install under a prefix that
    ``packages_distributions`` does not map).
    """
    mapped = {mod for mod, dists in metadata.packages_distributions().items() if dist.lower() in map(str.lower, dists)}
    files = {Path(str(metadata.distribution(dist).locate_file(f))).resolve() for f in metadata.files(dist) or []}
    owned = set()
    for mod in candidates - mapped:
        spec = importlib.util.find_spec(mod)
        if spec is not None and spec.origin and Path(spec.origin).resolve() in files:
            owned.add(mod)
    return (mapped & candidates) | owned


RUNTIME = [Requirement(r) for r in PYPROJECT["project"]["dependencies"]]


@pytest.mark.parametrize("req", RUNTIME, ids=[r.name for r in RUNTIME])
def test_every_runtime_dependency_is_used_by_the_package(req: Requirement) -> None:
    if req.marker is not None and not req.marker.evaluate():
        pytest.skip(f"{req.name} is not needed on this Python ({req.marker})")
    provided = _modules_of(req.name, _imported_modules())
    if provided:
        return
    # data-only distributions (example-robot-data ships URDFs, no module): looked up by name at run time
    text = "".join(p.read_text() for p in SOURCES)
    assert f'metadata.distribution("{req.name}")' in text, (
        f"runtime dependency {req.name} is neither imported nor looked up by the package"
    )


def test_test_only_packages_are_not_runtime_dependencies() -> None:
    runtime = {r.name.lower() for r in RUNTIME}
    assert "yourdfpy" not in runtime and "pytest" not in runtime
    assert "yourdfpy" not in _imported_modules()  # only the tests use it
    dev = {Requirement(r).name.lower() for r in PYPROJECT["project"]["optional-dependencies"]["dev"]}
    docs = {Requirement(r).name.lower() for r in PYPROJECT["project"]["optional-dependencies"]["docs"]}
    assert {"yourdfpy", "pytest", "ruff"} <= dev and docs <= dev  # make test has everything the suite runs


def test_one_version_everywhere() -> None:
    version = PYPROJECT["project"]["version"]
    assert smm_dynamics.__version__ == version
    cff = (ROOT / "CITATION.cff").read_text()
    assert re.search(rf"^version: {re.escape(version)}$", cff, re.M)
    assert f"## [{version}]" in (ROOT / "CHANGELOG.md").read_text()
    out = subprocess.run(
        [sys.executable, "-c", "from smm_dynamics.cli import main; main(['--version'])"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert out.returncode == 0 and out.stdout.strip() == f"smm {version}"


def test_license_file_matches_the_declared_license() -> None:
    assert PYPROJECT["project"]["license"] == {"text": "BSD-3-Clause"}
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("BSD 3-Clause License") and "smm_dynamics developers" in text and "2026" in text
    assert "license: BSD-3-Clause" in (ROOT / "CITATION.cff").read_text()


def test_citation_file_is_valid_cff() -> None:
    yaml = pytest.importorskip("yaml")  # PyYAML comes with the docs extra
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert cff["title"] and cff["message"] and cff["authors"] == [{"name": "smm_dynamics developers"}]
    assert str(cff["version"]) == PYPROJECT["project"]["version"]
    dois = {r.get("doi") for r in cff["references"]}
    assert {"10.2514/1.G003132", "10.1109/TMECH.2016.2603601"} <= dois  # as the documents print them
    assert {r["authors"][0]["family-names"] for r in cff["references"]} == {"Titus", "Valk", "Berry", "Antonello"}
