"""Every Markdown file and ``docs/...`` path named in the code and the docs exists in the
repository (the repository explains itself; nothing points at files it lacks)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SOURCES = [*ROOT.glob("*.md"), *ROOT.glob("docs/**/*.md"), *ROOT.glob("config/**/*.yaml"),
           *ROOT.glob("ros2_ws/src/*/*/*.py"), *ROOT.glob("tests/**/*.py"),
           *ROOT.glob("tests/**/*.md"), *ROOT.glob("tools/*.py"), *ROOT.glob("benchmarks/*.py"),
           ROOT / "Makefile"]
MD = re.compile(r"(?<![\w/.-])((?:[\w.-]+/)*[\w.-]+\.md)\b")
DOCS = re.compile(r"(?<![\w/.-])(docs/[\w./-]*[\w-])")
# Owned by other branches of this round (twin nodes): their pointers are replaced there.
PENDING: set[str] = set()  # files whose references are known stale (none)


def _resolves(ref: str, source: Path) -> bool:
    """A path from the repository root or the citing file's folder; a bare file name may
    also name a file anywhere in the repository (``calibration.md`` in docs/paper)."""
    for base in (ROOT, source.parent):
        if (base / ref).exists():
            return True
    if "/" not in ref:
        return any(p.name == ref for p in ROOT.glob(f"[!.]*/**/{ref}")
                   if "build" not in p.parts and "install" not in p.parts)
    return False


def test_every_markdown_and_docs_reference_resolves():
    missing = []
    for src in SOURCES:
        rel = str(src.relative_to(ROOT))
        if rel in PENDING or not src.is_file() or src == Path(__file__).resolve():
            continue
        text = src.read_text(errors="replace")
        for ref in set(MD.findall(text)) | set(DOCS.findall(text)):
            if not _resolves(ref.rstrip("."), src):
                missing.append(f"{rel}: {ref}")
    assert not missing, "\n".join(sorted(missing))


def test_the_checker_finds_a_missing_file(tmp_path):
    src = tmp_path / "x.py"
    src.write_text("see API.md and docs/nothing_here.md")
    refs = set(MD.findall(src.read_text())) | set(DOCS.findall(src.read_text()))
    assert {"API.md", "docs/nothing_here.md"} <= refs
    assert not any(_resolves(r, src) for r in refs)
