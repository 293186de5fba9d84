"""The repository is self-contained: every citation points into it.

Scans every tracked text file (``git ls-files``; a walk of the tree without
``.git``, ``.venv`` and ``results`` where git is not available) and fails on

* a citation of a specification or design note that is not part of the
  repository (the project's own documents are ``docs/theory.md``,
  ``docs/validation.md``, ``docs/model-format.md``, ``docs/solver.md``, ...);
* an absolute path of a development machine;
* a link ``docs/<name>.md#anchor`` (or, inside ``docs/``, ``](<name>.md#anchor)``)
  to a document or heading that does not exist.

The forbidden names are assembled from pieces so that this file does not
match itself.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SKIP_DIRS = {".git", ".venv", "results", "build", "__pycache__", ".pytest_cache"}
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".ini", ".yml", ".yaml", ".sh", ".json",
                 ".rst", ""}

_SPEC = "|".join(["PHYS" + "ICS", "VALID" + "ATION", "MODEL_" + "FORMAT", "DES" + "IGN"])
FORBIDDEN = {
    "specification file": re.compile(r"\b(?:" + _SPEC + r")\.md\b"),
    "specification section": re.compile(r"\b(?:" + _SPEC + r")(?: sec\.| section| §| \d|'s| says)"),
    "research note": re.compile(r"\bresearch/[\w.-]+\.md\b"),
    "shared directory": re.compile(r"\.\./" + r"shared\b"),
    "absolute machine path": re.compile(r"(?<![\w.])/(?:" + "work|home|Users" + r")/[\w.-]"),
}


def tracked_files() -> list[Path]:
    """The repository's files: tracked by git, or a walk of the tree."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                             cwd=ROOT, capture_output=True, check=True).stdout.decode()
        files = [ROOT / f for f in out.split("\0") if f]
    except (OSError, subprocess.CalledProcessError):
        files = []
        for d, dirs, names in os.walk(ROOT):
            dirs[:] = [x for x in dirs if x not in SKIP_DIRS and not x.endswith(".egg-info")]
            files += [Path(d) / n for n in names]
    return [f for f in files if f.is_file() and (f.suffix in TEXT_SUFFIXES or f.name == "Makefile")]


def _text(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        return None


def test_scan_finds_the_sources():
    """The scan sees the package, the tests and the docs (it cannot pass by seeing nothing)."""
    names = {f.relative_to(ROOT).as_posix() for f in tracked_files()}
    for must in ("src/pipefsi/state.py", "tests/test_repository.py", "docs/theory.md",
                 "README.md", "src/pipefsi/verify/cases.py"):
        assert must in names


@pytest.mark.parametrize("text, what", [
    ("see " + "PHYS" + "ICS.md sec. 3.3", "specification file"),
    ("(" + "VALID" + "ATION sec. 2)", "specification section"),
    ("research/" + "numerics.md", "research note"),
    ("/" + "work/shared/seed", "absolute machine path"),
    ("../" + "shared/x", "shared directory"),
])
def test_patterns_catch_citations(text, what):
    """Each pattern fires on an example of what it forbids."""
    assert FORBIDDEN[what].search(text)


def test_patterns_allow_the_projects_own_words():
    """Words that merely contain the names are not citations."""
    for ok in ("VALIDATION WITH ASSUMED GEOMETRY", "DESIGN_RECORDED = 444.0",
               "docs/theory.md#field-equations", "src/pipefsi/verify/models/x.toml"):
        assert not any(p.search(ok) for p in FORBIDDEN.values()), ok


def test_no_citation_outside_the_repository():
    bad = []
    for f in tracked_files():
        text = _text(f)
        if text is None:
            continue
        for lineno, line in enumerate(text.splitlines(), 1):
            for what, pat in FORBIDDEN.items():
                if pat.search(line):
                    bad.append(f"{f.relative_to(ROOT)}:{lineno}: {what}: {line.strip()[:120]}")
    assert not bad, "citations outside the repository:\n" + "\n".join(bad)


def _slug(heading: str) -> str:
    """GitHub's anchor of a markdown heading."""
    s = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return s.replace(" ", "-")


def _anchors(md: Path) -> set[str]:
    text = md.read_text(encoding="utf-8")
    out = {_slug(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.+?)\s*$", text, re.M)}
    out |= set(re.findall(r'<a id="([\w-]+)"', text))
    return out


def test_links_into_docs_exist():
    """``docs/<name>.md#anchor`` in any file, and ``](<name>.md#anchor)`` inside docs/,
    name an existing document and heading."""
    bad = []
    cache: dict[Path, set[str]] = {}
    for f in tracked_files():
        text = _text(f)
        if text is None:
            continue
        refs = [(ROOT / "docs" / m.group(1), m.group(2))
                for m in re.finditer(r"\bdocs/([\w-]+\.md)(?:#([\w-]+))?", text)]
        if f.parent == ROOT / "docs":
            refs += [(f.parent / m.group(1), m.group(2))
                     for m in re.finditer(r"\]\(([\w-]+\.md)(?:#([\w-]+))?\)", text)]
        for doc, anchor in refs:
            if not doc.is_file():
                bad.append(f"{f.relative_to(ROOT)}: no document {doc.relative_to(ROOT)}")
                continue
            if anchor and anchor not in cache.setdefault(doc, _anchors(doc)):
                bad.append(f"{f.relative_to(ROOT)}: no heading #{anchor} in "
                           f"{doc.relative_to(ROOT)}")
    assert not bad, "\n".join(sorted(set(bad)))


def test_theory_has_the_sections_others_link_to():
    """The section headings of docs/theory.md that code and docs cite."""
    have = _anchors(ROOT / "docs" / "theory.md")
    for h in ("State vector and signs", "Field equations", "Couplings", "Point components",
              "Boundary conditions", "Damping and friction", "Numerical method", "References"):
        assert _slug(h) in have, h
