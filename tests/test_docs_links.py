"""The documentation holds together: every relative link in README.md and docs/*.md resolves to
a file in the repository (and to a heading, where it names one), docs/theory.md names an
existing module for each of its numbered sections, and every "docs/theory.md section N" that
the code cites exists."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
THEORY = ROOT / "docs" / "theory.md"
SECTIONS = range(1, 9)

LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.S | re.M)
CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1", re.S)
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$", re.M)
MODULE = re.compile(r"gearcad/[A-Za-z0-9_/]+\.py")


def doc_files() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def prose(text: str) -> str:
    """The text without fenced code blocks and code spans (links there are not links)."""
    return CODE_SPAN.sub("", FENCE.sub("", text))


def links(text: str) -> list[str]:
    return LINK.findall(prose(text))


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: formatting dropped, lower case, punctuation removed,
    spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)   # a link: its text
    text = text.replace("`", "").replace("*", "").strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(text: str) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for _, title in HEADING.findall(FENCE.sub("", text)):
        base = slug(title)
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def broken_links(doc: Path, text: str) -> list[str]:
    """Every relative link of ``text`` (the contents of ``doc``) that does not resolve."""
    bad = []
    for target in links(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):   # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        if not path:                                          # an anchor in this document
            if anchor not in anchors(text):
                bad.append(f"{target}: no heading with anchor #{anchor}")
            continue
        dest = (doc.parent / path).resolve()
        if ROOT not in dest.parents and dest != ROOT:
            bad.append(f"{target}: outside the repository")
            continue
        if not dest.exists():
            bad.append(f"{target}: no such file")
            continue
        if anchor and dest.suffix == ".md":
            if anchor not in anchors(dest.read_text(encoding="utf-8")):
                bad.append(f"{target}: no heading with anchor #{anchor}")
    return bad


def theory_sections(text: str) -> dict[int, str]:
    """Numbered top-level sections ("## N. Title") of theory.md and their text."""
    parts = re.split(r"^## (\d+)\.\s", text, flags=re.M)
    out = {}
    for k in range(1, len(parts) - 1, 2):
        body = parts[k + 1]
        out[int(parts[k])] = re.split(r"^## ", body, maxsplit=1, flags=re.M)[0]
    return out


# ---------------------------------------------------------------------------------------------


def test_the_checker_sees_broken_links():
    """The checker itself: it must flag a missing file, a missing anchor and a link that leaves
    the repository, and ignore links inside code and absolute URLs."""
    doc = ROOT / "docs" / "probe.md"        # never written: only its folder matters
    text = ("# Title\n\nSee [a](theory.md), [b](missing.md), [c](#title), [d](#nowhere),\n"
            "[e](../../outside.txt), [f](https://example.org/x), `[g](missing-in-code.md)`.\n"
            "```\n[h](missing-in-fence.md)\n```\n")
    bad = broken_links(doc, text)
    assert any(b.startswith("missing.md") for b in bad)
    assert any(b.startswith("#nowhere") for b in bad)
    assert any(b.startswith("../../outside.txt") for b in bad)
    assert len(bad) == 3, bad
    assert slug("2. The flexspline tooth (tooth frame S1)") == "2-the-flexspline-tooth-tooth-frame-s1"
    assert slug("G1 consistency and derived offsets") == "g1-consistency-and-derived-offsets"


@pytest.mark.parametrize("doc", doc_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_resolves(doc):
    assert doc.is_file(), doc
    text = doc.read_text(encoding="utf-8")
    assert broken_links(doc, text) == []


def test_theory_names_a_module_for_every_section():
    text = THEORY.read_text(encoding="utf-8")
    sections = theory_sections(text)
    assert sorted(sections) == list(SECTIONS)
    for n, body in sections.items():
        modules = MODULE.findall(body)
        assert modules, f"docs/theory.md section {n} names no gearcad module"
    cited = set(MODULE.findall(text))
    missing = sorted(m for m in cited if not (ROOT / m).is_file())
    assert missing == []


def test_code_cites_only_existing_theory_sections():
    """Docstrings cite "docs/theory.md section N" (or "sections N-M"); each N must exist."""
    sections = set(theory_sections(THEORY.read_text(encoding="utf-8")))
    cite = re.compile(r"theory\.md\s+sections?\s+(\d+)(?:\s*-\s*(\d+))?")
    bad = []
    count = 0
    for path in sorted((ROOT / "gearcad").rglob("*.py")):
        for m in cite.finditer(path.read_text(encoding="utf-8")):
            lo = int(m.group(1))
            hi = int(m.group(2) or lo)
            count += 1
            bad += [f"{path.relative_to(ROOT)}: section {n}" for n in range(lo, hi + 1)
                    if n not in sections]
    assert count > 10          # the code does cite the theory
    assert bad == []
