"""Every ``docs/NAME.md §N`` (or ``§N.M``) the code and the docs cite names a section that
exists, and every ``NAME.md#anchor`` link an existing heading: docs and code cannot drift
apart silently."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
#: "docs/accuracy.md §5", "accuracy.md §1.7", "hardware.md §1.7–§1.8" (the first is checked).
SECTION = re.compile(r"\b([a-z0-9_-]+)\.md\s*§\s*(\d+(?:\.\d+)?)")
ANCHOR = re.compile(r"\]\((?:docs/)?([a-z0-9_-]+)\.md#([a-z0-9_-]+)\)")


def headings(name: str) -> list[str]:
    return [line for line in (DOCS / f"{name}.md").read_text().splitlines()
            if line.startswith("#")]


def section_exists(name: str, number: str) -> bool:
    pattern = re.compile(rf"^#+\s+{re.escape(number)}[.\s]")
    return any(pattern.match(h) for h in headings(name))


def github_anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces → '-'."""
    text = heading.lstrip("#").strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def sources() -> list[Path]:
    return [*sorted((ROOT / "sunsim").rglob("*.py")), *sorted(DOCS.glob("*.md")),
            ROOT / "README.md"]


def test_every_cited_section_exists():
    missing = []
    for path in sources():
        for n, line in enumerate(path.read_text().splitlines(), 1):
            for name, number in SECTION.findall(line):
                if not (DOCS / f"{name}.md").is_file():
                    continue  # another document (SPEC.md, a paper's): not ours to check
                if not section_exists(name, number):
                    missing.append(f"{path.relative_to(ROOT)}:{n}: {name}.md §{number}")
    assert missing == []


def test_every_linked_anchor_exists():
    missing = []
    for path in [*sorted(DOCS.glob("*.md")), ROOT / "README.md"]:
        for name, anchor in ANCHOR.findall(path.read_text()):
            if not (DOCS / f"{name}.md").is_file():
                missing.append(f"{path.name}: no docs/{name}.md")
            elif anchor not in {github_anchor(h) for h in headings(name)}:
                missing.append(f"{path.name}: {name}.md#{anchor}")
    assert missing == []
