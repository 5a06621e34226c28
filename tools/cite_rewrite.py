"""Rewrite internal "seed NNN" references into author-year citations.

The project's sources were once referred to by internal numbers ("seed 000" to "seed 003"). Readers
cannot resolve those, so this script rewrites them, in place, into the citations of
``docs/references.md``:

=====  ======================  ===========================
 No.   citation                possessive
=====  ======================  ===========================
 000   Valk et al. 2018        Valk et al.'s (2018)
 001   Berry et al. 2016       Berry et al.'s (2016)
 002   Titus 1998              Titus's (1998)
 003   Antonello et al.        Antonello et al.'s
=====  ======================  ===========================

Phrasings handled (case-insensitive on "seed"): ``seed 002``, ``seed-002``, ``seed 002's``,
``(seed 002 Eq. 187)`` -> ``(Titus 1998, Eq. 187)``, ``Titus 1998 (seed 002)`` -> ``Titus 1998``,
``(seed 002, Titus 1998, Sec. 4)`` -> ``(Titus 1998, Sec. 4)``, and the bare ``the seed``,
``the seed's`` and ``seed Eq. 12`` in a file whose document is known (from :data:`FILE_DOCUMENT`,
its name, or the number it mentions most). Code identifiers (``seed003_thrusters``,
``layout="seed"``) and random-number seeds are left alone: only whole words are matched, and the
bare forms only with "the" or a following equation/section/table/figure reference.

The script is idempotent (its output contains no "seed NNN"), so it can be re-run after merges.
It prints every rewritten file and, with ``--check``, exits 1 if anything would change.

Usage::

    python tools/cite_rewrite.py [--check] [ROOT]
"""

from __future__ import annotations

import argparse
import re
import sys
from collections import Counter
from pathlib import Path

#: Internal number -> (citation, possessive, surname of the first author).
DOCUMENTS: dict[str, tuple[str, str, str]] = {
    "000": ("Valk et al. 2018", "Valk et al.'s (2018)", "Valk"),
    "001": ("Berry et al. 2016", "Berry et al.'s (2016)", "Berry"),
    "002": ("Titus 1998", "Titus's (1998)", "Titus"),
    "003": ("Antonello et al.", "Antonello et al.'s", "Antonello"),
}

#: Document of the bare "the seed" in files where the name and the counts do not decide it.
FILE_DOCUMENT: dict[str, str] = {
    "smm_dynamics/control/__init__.py": "002",
    "smm_dynamics/control/computed_torque.py": "003",
    "docs/control.md": "002",
    "docs/actuators.md": "003",
    "tests/test_computed_torque.py": "003",
    "tests/test_antonello.py": "003",
    "tests/test_cmg_steering.py": "000",
    "README.md": "002",
    "docs/conventions.md": "002",
    "smm_dynamics/conventions.py": "002",
    "tests/test_conventions.py": "002",
}

#: File-name fragments that identify a document.
NAME_DOCUMENT: dict[str, str] = {
    "valk2018": "000",
    "berry2016": "001",
    "titus": "002",
    "antonello": "003",
    "thrusters": "003",
    "computed_torque": "003",
}

#: Files never rewritten (this script and its test mention the old phrasings on purpose).
SKIP = {"tools/cite_rewrite.py", "tests/test_cite_rewrite.py"}

TARGETS = ("smm_dynamics", "docs", "tests", "benchmarks", "examples", "README.md")
SUFFIXES = {".py", ".md", ".txt", ".toml", ".cff"}

_NUM = r"[Ss]eed[ -](00[0-3])"
_REF = r"(?:Eqs?|Secs?|Sections?|Tables?|Figs?|App|Appendix|Ch|Chapters?|Algorithms?)\b\.?"


def _cite(num: str) -> str:
    return DOCUMENTS[num][0]


def _poss(num: str) -> str:
    return DOCUMENTS[num][1]


def _redundant(text: str) -> str:
    """Drop a number that repeats the author just named (``Titus 1998 (seed 002)``)."""

    def drop(m: re.Match[str]) -> str:
        named, num, tail = m.group(1), m.group(2), m.group(3)
        if DOCUMENTS[num][2] not in named:
            return m.group(0)
        return named + ("" if tail == ")" else " (")

    text = re.sub(rf"(\b(?:Titus|Valk|Berry|Antonello)\b[^\n()]{{0,40}}?)[ \t]*\({_NUM}(\)|,[ \t]*)", drop, text)
    # "Seed 003: Antonello, Valverde, ..." -> "Antonello, Valverde, ..."
    return re.sub(
        rf"{_NUM}:[ \t]+(?=(\w+))",
        lambda m: "" if m.group(2) == DOCUMENTS[m.group(1)][2] else m.group(0),
        text,
    )


def _self_named(text: str) -> str:
    """``seed 002 (Titus 1998, Eq. 5)`` -> ``Titus 1998 (Eq. 5)``; ``seed 002 (Titus 1998)`` -> ``Titus 1998``."""

    def drop(m: re.Match[str]) -> str:
        num, inner, tail = m.group(1), m.group(2), m.group(3)
        if DOCUMENTS[num][2] not in inner or not re.search(r"et al\.|\b\d{4}\b", inner):
            return m.group(0)
        return _cite(num) + ("" if tail == ")" else " (")

    return re.sub(rf"\b{_NUM}[ \t]*\(([^(),\n]*)(\)|,[ \t]*)", drop, text)


#: Verbs that follow a rewritten "the seed" (singular) and must agree with "et al." (plural).
_PLURAL = {"does": "do", "has": "have", "is": "are", "was": "were"}


def _agree(text: str) -> str:
    """``Antonello et al. writes`` -> ``Antonello et al. write``."""

    def verb(m: re.Match[str]) -> str:
        word = m.group(2)
        if word in _PLURAL:
            return m.group(1) + _PLURAL[word]
        return m.group(1) + (word[:-1] if word.endswith("s") and not word.endswith("ss") else word)

    verbs = "uses|works|does|has|writes|mentions|shows|calls|solves|considers|plots|gives|draws|describes|leaves"
    verbs += "|runs|prints|reads|neglects|defines|states|lists|is|was"
    return re.sub(rf"(et al\.(?: \d{{4}})? )({verbs})\b", verb, text)


def _numbered(text: str) -> str:
    text = _self_named(text)
    text = re.sub(rf"\({_NUM},?[ \t]+(?=Titus|Valk|Berry|Antonello)", "(", text)
    text = re.sub(rf"\b{_NUM}(?:'s|’s) (?=\()", lambda m: _cite(m.group(1)) + " ", text)
    text = re.sub(rf"\b{_NUM}(?:'s|’s)", lambda m: _poss(m.group(1)), text)
    text = re.sub(rf"\b{_NUM}-style", lambda m: _cite(m.group(1)) + "-style", text)
    pair = rf"\b{_NUM}[ \t]+and[ \t]+(?:seed[ \t]+)?(00[0-3])\b"
    text = re.sub(pair, lambda m: f"{_cite(m.group(1))} and {_cite(m.group(2))}", text)
    text = re.sub(rf"\b{_NUM},?[ \t]+(?={_REF})", lambda m: _cite(m.group(1)) + ", ", text)
    return re.sub(rf"\b{_NUM}\b", lambda m: _cite(m.group(1)), text)


def _bare(text: str, num: str) -> str:
    text = re.sub(r"\b([Tt])he seed (papers|documents)\b", r"\1he source \2", text)
    text = re.sub(r"\bextracted seed text\b", "extracted text", text)
    text = re.sub(r"\bSeed document\b", "Source document", text)
    text = re.sub(r"\(seed: ", f"({_cite(num)}: ", text)  # (seed: "below 1 cm"), (seed: 50)
    text = re.sub(r"\b[Tt]he seed(?:'s|’s) (?=\()", _cite(num) + " ", text)
    nouns = r"layout|conventions?|notation|model|pyramid|curve|scenarios?|values|parameters|figures?|array|cluster"
    text = re.sub(rf"\b([Tt]he) seed (?=(?:{nouns})\b)", rf"\1 {_cite(num)} ", text)  # the seed layout
    text = re.sub(r"\b[Tt]he seed(?:'s|’s)(?!\w)", _poss(num), text)
    text = re.sub(rf"\b[Ss]eed,?[ \t]+(?={_REF})", _cite(num) + ", ", text)
    return re.sub(r"\b[Tt]he seed\b(?![-_'=(\w])", _cite(num), text)


def document_of(rel: str, text: str) -> str | None:
    """The document a bare "the seed" in file ``rel`` refers to, or None if undecided."""
    if rel in FILE_DOCUMENT:
        return FILE_DOCUMENT[rel]
    for key, num in NAME_DOCUMENT.items():
        if key in Path(rel).name:
            return num
    counts = Counter(re.findall(_NUM, text))
    for num, (cite, _, _) in DOCUMENTS.items():
        counts[num] += text.count(cite)
    counts = counts.most_common(2)
    if counts and (len(counts) == 1 or counts[0][1] > counts[1][1]):
        return counts[0][0]
    return None


def rewrite(text: str, rel: str = "") -> str:
    """The text with every internal number replaced by its citation."""
    num = document_of(rel, text)
    text = _numbered(_redundant(text))
    text = _agree(_bare(text, num) if num else text)
    cites = "|".join(re.escape(d[0]) for d in DOCUMENTS.values())
    return re.sub(rf"\b({cites}) (?={_REF})", r"\1, ", text)  # "Titus 1998 Ch. 5" -> "Titus 1998, Ch. 5"


def leftovers(text: str) -> list[str]:
    """Lines still mentioning a seed document (for review)."""
    pat = re.compile(r"\b[Tt]he seed\b(?![-_=(\w])|\b[Ss]eed[ -]00[0-3]")
    return [line.strip() for line in text.splitlines() if pat.search(line)]


def files(root: Path) -> list[Path]:
    """The text files under the rewrite targets of ``root``."""
    out: list[Path] = []
    for name in TARGETS:
        p = root / name
        if p.is_file():
            out.append(p)
        elif p.is_dir():
            out += sorted(f for f in p.rglob("*") if f.is_file() and f.suffix in SUFFIXES)
    return [f for f in out if f.relative_to(root).as_posix() not in SKIP and "/site/" not in f.as_posix()]


def main(argv: list[str] | None = None) -> int:
    """Rewrite in place (or check with ``--check``); return the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default=Path(__file__).resolve().parents[1], type=Path)
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 if a file would change")
    args = ap.parse_args(argv)
    changed = 0
    for path in files(args.root):
        rel = path.relative_to(args.root).as_posix()
        old = path.read_text(encoding="utf-8")
        new = rewrite(old, rel)
        for line in leftovers(new):
            print(f"{rel}: left: {line}", file=sys.stderr)
        if new != old:
            changed += 1
            print(rel)
            if not args.check:
                tmp = path.with_name(path.name + ".tmp")
                tmp.write_text(new, encoding="utf-8")
                tmp.replace(path)
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
