"""Result files only where they belong: every path is resolved and must lie inside the
output directory; names built from machine data are sanitised first.

The schema already restricts bearing names to identifiers; this is the second line, for
any name from anywhere (a parameter, a future field): ``x/../../../name`` cannot leave
``output_dir``, neither can an absolute name or a symlink placed inside it.
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["OutputPathError", "inside", "safe_stem"]

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


class OutputPathError(ValueError):
    """An output path that would leave the output directory."""


def safe_stem(text: str, limit: int = 100) -> str:
    """``text`` as a file-name stem: runs of characters other than letters, digits, ``_``,
    ``.``, ``-`` become ``_``, dots never twice in a row, no leading dot or dash, at most
    ``limit`` characters."""
    stem = re.sub(r"\.{2,}", ".", _UNSAFE.sub("_", str(text))).lstrip(".-")[:limit]
    return stem or "_"


def inside(out_dir: str | Path, name: str) -> Path:
    """The resolved path of ``name`` under ``out_dir``; :class:`OutputPathError` if it
    resolves anywhere else (``..``, an absolute name, a symlink that points out)."""
    base = Path(out_dir).resolve()
    target = (base / name).resolve()
    if target == base or not target.is_relative_to(base):
        raise OutputPathError(f"output path {name!r} resolves outside output_dir {str(base)!r}")
    return target
