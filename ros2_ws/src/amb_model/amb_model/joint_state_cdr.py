"""The twin's ``sensor_msgs/JointState`` messages as CDR bytes, built and read without
rclpy's message classes (pure: no ROS). Both nodes publish and take their hot-path
messages serialized (rclpy ``publish(bytes)``, ``raw=True`` subscriptions); readers of the
topics see ordinary JointState messages.

Why: converting a JointState between Python and C costs more than anything else a node
does per sample. Measured here in one process: a typed ``publish`` 24 µs against 10 µs for
the same message as bytes, a typed take 39 µs against 7 µs raw.

Layout (plain CDR, XCDR1, as rmw_fastrtps writes ROS 2 messages): a 4-byte encapsulation
header (``00 01 00 00``: little endian), then ``header`` (``int32 sec``, ``uint32
nanosec``, ``string frame_id``), ``string[] name``, ``float64[] position``, ``velocity``,
``effort``. A string is a ``uint32`` length counting its terminating NUL, the bytes and the
NUL; a sequence is a ``uint32`` count and the elements; every primitive is aligned to its
own size, counted from the end of the encapsulation header (an empty sequence has no
element to align); padding is zero here.

:class:`JointStateFrame` is one fixed layout (the axes' names, one vector field): the
message is prebuilt once and each sample writes only its stamp and values in place.
:meth:`JointStateFrame.unpack` reads a message of exactly that layout (what the twin's
nodes send each other) and returns None for any other, which the node then hands to
rclpy's own deserializer (a foreign writer, a test's typed message, padding bytes that are
not zero).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

__all__ = ["ENCAPSULATION_LE", "FIELDS", "JointStateFrame", "encode_joint_state",
           "header_stamp_ns"]

ENCAPSULATION_LE = b"\x00\x01\x00\x00"  # CDR, little endian, no options
FIELDS = ("position", "velocity", "effort")
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec
_NS = 1_000_000_000


def header_stamp_ns(cdr: bytes) -> int:
    """The ``header.stamp`` [ns] of a serialized message that starts with a
    ``std_msgs/Header`` (CDR: 4-byte encapsulation, then int32 sec, uint32 nanosec)."""
    if len(cdr) < 12:
        raise ValueError(f"serialized message of {len(cdr)} bytes has no header stamp")
    order = "<" if cdr[1] & 1 else ">"  # odd representation id: little endian
    sec, nanosec = struct.unpack_from(order + "iI", cdr, 4)
    return sec * _NS + nanosec


class _Cdr:
    """Little-endian CDR being written; offsets count from after the encapsulation."""

    def __init__(self) -> None:
        self.body = bytearray()

    def align(self, size: int) -> None:
        self.body += bytes(-len(self.body) % size)

    def uint32(self, v: int) -> None:
        self.align(4)
        self.body += struct.pack("<I", v)

    def string(self, s: str) -> None:
        data = s.encode("utf-8")
        if b"\x00" in data:
            raise ValueError(f"a CDR string cannot hold a NUL character: {s!r}")
        self.uint32(len(data) + 1)
        self.body += data + b"\x00"

    def doubles(self, values: Sequence[float]) -> int:
        """A float64 sequence; returns the offset of its first element (an empty sequence
        has no element and no padding)."""
        self.uint32(len(values))
        if len(values):
            self.align(8)
        at = len(self.body)
        self.body += struct.pack(f"<{len(values)}d", *values)
        return at


def _encode(stamp_ns: int, names: Sequence[str], vectors: dict[str, Sequence[float]],
            frame_id: str) -> tuple[bytes, dict[str, int]]:
    """The message's bytes and the offset [bytes, from the message start] of each field's
    first value."""
    sec, nanosec = divmod(int(stamp_ns), _NS)
    if not -2**31 <= sec < 2**31:
        raise ValueError(f"stamp {stamp_ns} ns is outside the int32 seconds of a ROS Time")
    w = _Cdr()
    w.body += _STAMP.pack(sec, nanosec)
    w.string(frame_id)
    w.uint32(len(names))
    for name in names:
        w.string(name)
    at = {f: 4 + w.doubles(vectors.get(f, ())) for f in FIELDS}
    return ENCAPSULATION_LE + bytes(w.body), at


def encode_joint_state(stamp_ns: int, names: Sequence[str] = (),
                       position: Sequence[float] = (), velocity: Sequence[float] = (),
                       effort: Sequence[float] = (), frame_id: str = "") -> bytes:
    """A ``sensor_msgs/JointState`` as CDR bytes (little endian); ``stamp_ns`` [ns]."""
    return _encode(stamp_ns, names, {"position": position, "velocity": velocity,
                                     "effort": effort}, frame_id)[0]


class JointStateFrame:
    """The JointState of one set of axes carrying one vector ``field`` (position or
    effort; the other fields empty, ``frame_id`` empty), prebuilt.

    :meth:`pack` writes a stamp [ns] and the values into the frame and returns the bytes
    to publish; :meth:`unpack` reads ``(stamp [ns], values)`` from bytes of exactly this
    layout, or returns None."""

    def __init__(self, names: Sequence[str], field: str) -> None:
        if field not in FIELDS:
            raise ValueError(f"field: expected one of {FIELDS}, got {field!r}")
        self.names, self.field, self.n = list(names), field, len(names)
        template, at = _encode(0, self.names, {field: [0.0] * self.n}, "")
        self._buf = bytearray(template)
        self._at = at[field]
        self._end = self._at + 8 * self.n
        self.size = len(template)
        # what a message of this layout has in common with the template: all but the
        # stamp (bytes 4-12) and the values
        self._head, self._middle = template[:4], template[12:self._at]
        self._tail = template[self._end:]
        self._values = np.frombuffer(self._buf, dtype="<f8", count=self.n, offset=self._at)
        self._unpack_values = struct.Struct(f"<{self.n}d").unpack_from

    def pack(self, stamp_ns: int, values) -> bytes:
        """The message with ``stamp_ns`` [ns] and ``values`` (one per axis)."""
        _STAMP.pack_into(self._buf, 4, *divmod(stamp_ns, _NS))
        self._values[:] = values
        return bytes(self._buf)

    def unpack(self, cdr: bytes) -> tuple[int, tuple[float, ...]] | None:
        """``(stamp [ns], values)`` when ``cdr`` is this layout (any stamp and values;
        bytes after the message are ignored, as every CDR reader does), else None."""
        if (len(cdr) < self.size or cdr[:4] != self._head or cdr[12:self._at] != self._middle
                or cdr[self._end:self.size] != self._tail):
            return None
        sec, nanosec = _STAMP.unpack_from(cdr, 4)
        return sec * _NS + nanosec, self._unpack_values(cdr, self._at)
