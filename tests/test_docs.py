"""Every Python snippet of README.md and docs/ runs; the documentation site builds with no warning."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
SNIPPETS = {
    p.relative_to(ROOT).as_posix(): re.findall(r"^```python\n(.*?)^```", p.read_text(), re.S | re.M) for p in PAGES
}
WITH_CODE = [name for name, blocks in SNIPPETS.items() if blocks]


def test_the_pages_have_snippets() -> None:
    # the regular expression finds the blocks: README, and the guide pages with examples
    assert {"README.md", "docs/models.md", "docs/actuators.md", "docs/cmg.md"} <= set(WITH_CODE)
    assert sum(len(b) for b in SNIPPETS.values()) >= 11  # the 10 of README and the guide, and the home page


@pytest.mark.parametrize("page", WITH_CODE)
def test_page_snippets_run(page: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The blocks of one page run in order in one namespace (a reader's session), in a scratch folder."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict[str, object] = {"__name__": "__snippet__"}
    for i, code in enumerate(SNIPPETS[page]):
        exec(compile(code, f"{page}[{i}]", "exec"), namespace)


def test_api_pages_match_the_package() -> None:
    spec = importlib.util.spec_from_file_location("gen_api_pages", ROOT / "tools" / "gen_api_pages.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    pages = gen.pages()
    assert "::: smm_dynamics.dynamics" in pages["dynamics.md"]
    assert "::: smm_dynamics.cmg.steering.dsea" in pages["cmg.md"]
    assert not any("._" in line for text in pages.values() for line in text.splitlines() if line.startswith(":::"))
    assert gen.main(["--check"]) == 0, "docs/api/ is stale: run python tools/gen_api_pages.py"
    nav = (ROOT / "mkdocs.yml").read_text()
    assert all(f"api/{name}" in nav for name in pages)


def test_gallery_pages_show_every_scenario() -> None:
    from smm_dynamics import scenarios

    gallery = ROOT / "docs" / "gallery"
    text = "".join(p.read_text() for p in gallery.glob("*.md"))
    for name in scenarios.names():
        assert f"## `{name}`" in text, f"{name} missing from the gallery: run docs/gallery/make_gallery.py"
    for link in re.findall(r"!\[[^\]]*\]\((img/[^)]+)\)", text):
        assert (gallery / link).is_file(), link


@pytest.mark.skipif(importlib.util.find_spec("mkdocs") is None, reason="mkdocs not installed (pip install -e .[docs])")
def test_site_builds_strict(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    warnings = [line for line in out.stderr.splitlines() if "WARNING" in line]
    assert out.returncode == 0 and not warnings, out.stderr[-3000:]
    html = (tmp_path / "site" / "api" / "dynamics" / "index.html").read_text()
    assert "mass_matrix" in html and "forward_dynamics" in html  # rendered from the docstrings
    assert ":mod:" not in html and ":func:" not in html  # Sphinx roles rendered as code (tools/mkdocs_hooks.py)


def test_gallery_script_writes_a_family(tmp_path: Path) -> None:
    """make_gallery.py on one family: a page naming each scenario, palette PNGs it links, an index."""
    from PIL import Image

    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "docs" / "gallery" / "make_gallery.py"),
            "--family",
            "berry2016",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=240,
        env={**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)},
    )
    assert out.returncode == 0, out.stderr[-3000:]
    page = (tmp_path / "berry2016.md").read_text()
    assert "## `berry2016-fall-dsr`" in page and "## `berry2016-fall-sw`" in page
    links = re.findall(r"!\[[^\]]*\]\((img/[^)]+)\)", page)
    assert len(links) == 8  # four figures per run
    for link in links:
        with Image.open(tmp_path / link) as im:
            assert im.format == "PNG" and im.mode == "P" and im.size[0] > 300
    assert "(berry2016.md)" in (tmp_path / "index.md").read_text()
    assert not [p for p in (tmp_path / "img").iterdir() if p.name.startswith(".")]  # no temporary folders left


def test_every_author_the_code_names_is_in_the_references() -> None:
    refs = (ROOT / "docs" / "references.md").read_text()
    for doc in ("Titus 1998.", "Valk et al. 2018.", "Berry et al. 2016.", "Antonello et al."):
        assert f"**{doc}**" in refs
    code = "".join(p.read_text() for p in (ROOT / "smm_dynamics").rglob("*.py"))
    authors = ["Featherstone", "Umetani", "Nakamura", "Hanafusa", "Papadopoulos", "Dubowsky", "Wie", "Ford"]
    authors += ["Chiaverini", "Maciejewski", "Schaub", "Junkins", "Vadali", "Yoshikawa", "Sobol", "SPART"]
    authors += ["Bedrossian", "Margulies", "Whitney", "Pinocchio"]
    named = [a for a in authors if re.search(rf"\b{a}\b", code)]
    assert len(named) >= 10
    missing = [a for a in named if not re.search(rf"\b{a}\b", refs)]
    assert not missing, f"named in the code but not in docs/references.md: {missing}"
