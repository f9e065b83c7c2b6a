"""The project's conventions are cited from its own document, docs/conventions.md.

Catches a help text, docstring, comment or document that cites a conventions
document a user does not have, and a reference to a section of
docs/conventions.md that does not exist.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("modboat_verify", "docs", "proofs", "geometry", "tests", "benchmarks", "README.md", "pyproject.toml")
FOREIGN = re.compile(r"\b" + "SP" + r"EC\b")  # spelt in two halves so this file does not match itself
SECTION_REF = re.compile(r"conventions(?:\.md)?\]?(?:\([^)]*\))? §(\d+)")


def _text_files():
    for name in SOURCES:
        path = ROOT / name
        files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
        for f in files:
            if f.suffix in {".py", ".md", ".txt", ".toml", ".json"}:
                yield f


def test_no_reference_to_a_document_users_do_not_have():
    hits = []
    for f in _text_files():
        for i, line in enumerate(f.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if FOREIGN.search(line):
                hits.append(f"{f.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not hits, "cite docs/conventions.md instead:\n" + "\n".join(hits)


def test_every_section_reference_exists():
    doc = (ROOT / "docs" / "conventions.md").read_text(encoding="utf-8")
    sections = {int(m) for m in re.findall(r"^## (\d+)\. ", doc, flags=re.M)}
    assert sections == set(range(1, len(sections) + 1)) and len(sections) >= 6
    missing = []
    for f in _text_files():
        for i, line in enumerate(f.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            for n in SECTION_REF.findall(line):
                if int(n) not in sections:
                    missing.append(f"{f.relative_to(ROOT)}:{i}: §{n}")
    assert not missing, "\n".join(missing)


def test_conventions_name_what_users_meet():
    doc = (ROOT / "docs" / "conventions.md").read_text(encoding="utf-8")
    for word in ("vertical", "horizontal", "diagonal-right", "diagonal-left", "synchronized",
                 "independent", "psi = phi - pi/2", "`#`", "--margin-mm", "r_max"):
        assert word in doc, word
