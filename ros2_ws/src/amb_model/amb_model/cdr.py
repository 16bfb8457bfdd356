"""Plain CDR (XCDR1), the serialization rmw_fastrtps uses for ROS 2 messages, as far as the
twin writes it itself (pure: no ROS): :class:`CdrWriter` builds a little-endian message,
:func:`header_stamp_ns` reads the stamp of any message that starts with a
``std_msgs/Header``.

The rules: a 4-byte encapsulation header (``00 01 00 00``: little endian; ``00 00``: big
endian), then the fields in order. A string is a ``uint32`` length counting its
terminating NUL, the bytes and the NUL; a sequence is a ``uint32`` count and the elements;
every primitive is aligned to its own size, counted from the end of the encapsulation
header (an empty sequence has no element to align). The writer zeroes its padding.
"""

from __future__ import annotations

import struct

__all__ = ["ENCAPSULATION_LE", "STAMP", "CdrWriter", "header_stamp_ns"]

ENCAPSULATION_LE = b"\x00\x01\x00\x00"  # CDR, little endian, no options
STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec
_NS = 1_000_000_000
_U32 = struct.Struct("<I")


def header_stamp_ns(cdr: bytes) -> int:
    """The ``header.stamp`` [ns] of a serialized message that starts with a
    ``std_msgs/Header`` (CDR: 4-byte encapsulation, then int32 sec, uint32 nanosec)."""
    if len(cdr) < 12:
        raise ValueError(f"serialized message of {len(cdr)} bytes has no header stamp")
    order = "<" if cdr[1] & 1 else ">"  # odd representation id: little endian
    sec, nanosec = struct.unpack_from(order + "iI", cdr, 4)
    return sec * _NS + nanosec


class CdrWriter:
    """A little-endian CDR message being written; :attr:`body` holds what follows the
    encapsulation header (alignment counts from its start), :meth:`message` the whole."""

    def __init__(self) -> None:
        self.body = bytearray()

    def align(self, size: int) -> None:
        self.body += bytes(-len(self.body) % size)

    def uint32(self, v: int) -> None:
        self.align(4)
        self.body += _U32.pack(v)

    def octet(self, v: int) -> None:
        self.body.append(v)

    def string(self, s: str) -> None:
        data = s.encode("utf-8")
        if b"\x00" in data:
            raise ValueError(f"a CDR string cannot hold a NUL character: {s!r}")
        self.uint32(len(data) + 1)
        self.body += data
        self.body.append(0)

    def doubles(self, values) -> int:
        """A float64 sequence; returns the offset in :attr:`body` of its first element."""
        self.uint32(len(values))
        if len(values):
            self.align(8)
        at = len(self.body)
        self.body += struct.pack(f"<{len(values)}d", *values)
        return at

    def header(self, stamp_ns: int, frame_id: str = "") -> None:
        """A ``std_msgs/Header`` (at the start of the body: the stamp is aligned)."""
        sec, nanosec = divmod(int(stamp_ns), _NS)
        if not -2**31 <= sec < 2**31:
            raise ValueError(f"stamp {stamp_ns} ns is outside the int32 seconds of a ROS Time")
        self.align(4)
        self.body += STAMP.pack(sec, nanosec)
        self.string(frame_id)

    def message(self) -> bytes:
        return ENCAPSULATION_LE + bytes(self.body)
