"""Checks of the analysis arguments, so a bad call says what is wrong in its own words."""

from __future__ import annotations

import math

import numpy as np


def sweep(name: str, values, positive: bool = False, ascending: bool = False) -> np.ndarray:
    """A non-empty 1-D array of finite numbers (``positive``: all > 0; ``ascending``)."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name}: expected a non-empty 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: every value must be finite")
    if positive and np.any(arr <= 0):
        raise ValueError(f"{name}: every value must be > 0")
    if ascending and np.any(np.diff(arr) < 0):
        raise ValueError(f"{name}: must be in ascending order")
    return arr


def value(name: str, x) -> float:
    """A finite number."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {x!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {v}")
    return v


def count(name: str, x, minimum: int = 0) -> int:
    """An integer >= ``minimum`` (bools and fractions refused)."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < minimum:
        raise ValueError(f"{name}: expected an integer >= {minimum}, got {x!r}")
    return int(x)
