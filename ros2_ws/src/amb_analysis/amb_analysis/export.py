"""Writing results as CSV tables and JSON documents (complex numbers split into re/im)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np


def _plain(value: Any) -> Any:
    """JSON-able copy: arrays to lists, complex to {"re", "im"}."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (complex, np.complexfloating)):
        return {"re": float(value.real), "im": float(value.imag)}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    return value


def write_json(path: str | Path, document: dict[str, Any]) -> Path:
    """Write ``document`` as indented JSON; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_plain(document), indent=2) + "\n")
    return path


def write_csv(path: str | Path, header: list[str], columns: list[np.ndarray]) -> Path:
    """Write equal-length columns under ``header``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = np.column_stack([np.asarray(c, dtype=float) for c in columns])
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows.tolist())
    return path


def complex_columns(name: str, values: np.ndarray) -> tuple[list[str], list[np.ndarray]]:
    """Header and columns for complex data (n, k): name_j_re, name_j_im per column."""
    values = np.atleast_2d(np.asarray(values))
    header, cols = [], []
    for j in range(values.shape[1]):
        header += [f"{name}_{j}_re", f"{name}_{j}_im"]
        cols += [values[:, j].real, values[:, j].imag]
    return header, cols
