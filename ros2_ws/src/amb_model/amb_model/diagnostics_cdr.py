"""``diagnostic_msgs/DiagnosticArray`` as CDR bytes (pure: no ROS), for the twin's nodes to
publish their status serialized: building the typed message (a DiagnosticStatus and a
KeyValue object per value) and converting it cost the realtime model 0.5-0.7 ms per
status here, more than half a tick at 1 kHz; the bytes cost a tenth of that.

Layout (plain CDR, :mod:`amb_model.cdr`): ``header``, then ``DiagnosticStatus[] status``,
each ``byte level``, ``string name``, ``string message``, ``string hardware_id``,
``KeyValue[] values`` (``string key``, ``string value``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import NamedTuple

from .cdr import CdrWriter

__all__ = ["Status", "encode_diagnostic_array"]


class Status(NamedTuple):
    """One ``diagnostic_msgs/DiagnosticStatus``: ``level`` 0 OK, 1 WARN, 2 ERROR, 3 STALE;
    ``values`` (key, value) pairs, any value written with ``str``."""

    level: int
    name: str
    message: str
    hardware_id: str
    values: Iterable[tuple[str, object]] = ()


def encode_diagnostic_array(stamp_ns: int, statuses: Sequence[Status]) -> bytes:
    """The DiagnosticArray of ``statuses`` stamped ``stamp_ns`` [ns], as CDR bytes."""
    w = CdrWriter()
    w.header(stamp_ns)
    w.uint32(len(statuses))
    for st in statuses:
        if not 0 <= st.level <= 255:
            raise ValueError(f"level: a byte, got {st.level!r}")
        w.octet(st.level)
        w.string(st.name)
        w.string(st.message)
        w.string(st.hardware_id)
        values = list(st.values)
        w.uint32(len(values))
        for key, value in values:
            w.string(key)
            w.string(str(value))
    return w.message()
