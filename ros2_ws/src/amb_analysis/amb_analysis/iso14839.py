"""The ISO 14839 zone tables, in one place.

ISO 14839-3 (stability margin): zones of the peak of the sensitivity function |S| of a
bearing axis, magnitude not dB: A below 3 (9.5 dB), B below 4 (12 dB), C below 5
(14 dB), D above. A zone only means something for a stable loop: an unstable loop gets
the verdict ``"unstable"``, never a letter.

ISO 14839-2 (vibration): zones of the peak displacement of the rotor at a bearing as a
fraction of the minimum clearance ``Cmin`` of the auxiliary (touch-down) bearing: A below
0.3 Cmin, B below 0.4 Cmin, C below 0.5 Cmin, D above.

Each table is a tuple of ``(upper limit, letter)`` in ascending order; everything above
the last limit is zone D.
"""

from __future__ import annotations

import math

#: ISO 14839-3: (upper limit of peak |S|, zone).
SENSITIVITY_ZONES: tuple[tuple[float, str], ...] = ((3.0, "A"), (4.0, "B"), (5.0, "C"))
#: ISO 14839-2: (upper limit of displacement / Cmin, zone).
DISPLACEMENT_ZONES: tuple[tuple[float, str], ...] = ((0.3, "A"), (0.4, "B"), (0.5, "C"))
#: Verdict in place of a zone letter when the loop is unstable.
UNSTABLE = "unstable"


def _zone(value: float, table: tuple[tuple[float, str], ...]) -> str:
    if not math.isfinite(value):
        raise ValueError(f"ISO 14839 zone of a non-finite value {value!r}")
    for limit, letter in table:
        if value < limit:
            return letter
    return "D"


def sensitivity_zone(peak: float, stable: bool = True) -> str:
    """ISO 14839-3 zone letter of a sensitivity peak (magnitude, not dB); ``"unstable"``
    when the loop it came from is unstable."""
    if not stable:
        return UNSTABLE
    return _zone(peak, SENSITIVITY_ZONES)


def displacement_zone(displacement: float, clearance: float, stable: bool = True) -> str:
    """ISO 14839-2 zone of a peak displacement [m] against the auxiliary-bearing clearance
    ``Cmin`` [m]; ``"unstable"`` for an unstable loop."""
    if not stable:
        return UNSTABLE
    if not clearance > 0:
        raise ValueError(f"clearance must be > 0, got {clearance!r}")
    return _zone(displacement / clearance, DISPLACEMENT_ZONES)


def zone_edges_db() -> list[float]:
    """The ISO 14839-3 limits in dB (20 log10), ascending."""
    return [20.0 * math.log10(limit) for limit, _ in SENSITIVITY_ZONES]
