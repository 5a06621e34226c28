"""tools/cite_rewrite.py: internal document numbers become author-year citations, idempotently."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("cite_rewrite", ROOT / "tools" / "cite_rewrite.py")
cite = importlib.util.module_from_spec(_spec)
sys.modules["cite_rewrite"] = cite
_spec.loader.exec_module(cite)

CASES = [
    ("the GJM (seed 002 Eq. 122)", "the GJM (Titus 1998, Eq. 122)"),
    ("(seed 002, Sec. 4.1 and Eq. 125)", "(Titus 1998, Sec. 4.1 and Eq. 125)"),
    ("measures of seed 000 and seed 001", "measures of Valk et al. 2018 and Berry et al. 2016"),
    ("This is seed 002's matrix", "This is Titus's (1998) matrix"),
    ("Seed 003's Eq. 49", "Antonello et al.'s Eq. 49"),
    ("of the seed-000 pyramid", "of the Valk et al. 2018 pyramid"),
    ('"""Titus 1998 (seed 002), Chapters 5-6', '"""Titus 1998, Chapters 5-6'),
    ("Valk 2018 (seed 000, Sec. VI)", "Valk 2018 (Sec. VI)"),
    ("(seed 002, Titus 1998, Sections 4.1-4.6)", "(Titus 1998, Sections 4.1-4.6)"),
    ('source="seed 001 (Berry et al. 2016) Sec. V-A"', 'source="Berry et al. 2016, Sec. V-A"'),
    ("Seed 003: Antonello, Valverde, Tsiotras", "Antonello, Valverde, Tsiotras"),
    ("as seed 003 does", "as Antonello et al. do"),
    ("but seed 001 plots it", "but Berry et al. 2016 plot it"),
    ("seed 001 measures", "Berry et al. 2016 measures"),
]


@pytest.mark.parametrize(("old", "new"), CASES)
def test_numbered_phrasings(old: str, new: str) -> None:
    assert cite.rewrite(old) == new
    assert cite.rewrite(new) == new  # idempotent


def test_bare_phrasings_take_the_file_document() -> None:
    text = "See seed 002 Eq. 5. The seed's simulations; not printed in the seed; seed Sec. 4."
    out = cite.rewrite(text, "docs/x.md")
    assert out == "See Titus 1998, Eq. 5. Titus's (1998) simulations; not printed in Titus 1998; Titus 1998, Sec. 4."
    assert cite.rewrite("The seed mentions a trigger", "docs/actuators.md") == "Antonello et al. mention a trigger"
    assert cite.rewrite("In the seed layout", "docs/conventions.md") == "In the Titus 1998 layout"
    # after a first pass the citations themselves decide the file's document
    assert cite.rewrite("Titus 1998, Eq. 279 (seed: 50)", "smm_dynamics/x.py") == "Titus 1998, Eq. 279 (Titus 1998: 50)"


def test_identifiers_and_random_seeds_are_left_alone() -> None:
    text = 'T = seed003_thrusters()\nlayout="seed"\nrng = np.random.default_rng(seed)\nEvery seed of the scan.\n'
    assert cite.rewrite(text, "smm_dynamics/x.py") == text
    # no document known: a bare "the seed's" (a trace seed here) is not touched
    assert cite.rewrite("between the seed's and the target", "smm_dynamics/workspace/singular.py").endswith("target")
    assert "the seed's" in cite.rewrite("between the seed's and the target", "smm_dynamics/workspace/singular.py")


def test_repository_has_no_internal_numbers(capsys: pytest.CaptureFixture[str]) -> None:
    assert cite.main(["--check", str(ROOT)]) == 0, capsys.readouterr().out
