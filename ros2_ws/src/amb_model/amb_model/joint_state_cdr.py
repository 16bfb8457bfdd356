"""The twin's ``sensor_msgs/JointState`` messages as CDR bytes, built and read without
rclpy's message classes (pure: no ROS). Both nodes publish and take their hot-path
messages serialized (rclpy ``publish(bytes)``, ``raw=True`` subscriptions); readers of the
topics see ordinary JointState messages.

Why: converting a JointState between Python and C costs more than anything else a node
does per sample. Measured here in one process: a typed ``publish`` 24 µs against 10 µs for
the same message as bytes, a typed take 39 µs against 7 µs raw.

Layout (plain CDR, :mod:`amb_model.cdr`): ``header`` (``int32 sec``, ``uint32 nanosec``,
``string frame_id``), ``string[] name``, ``float64[] position``, ``velocity``,
``effort``.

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

from .cdr import STAMP, CdrWriter

__all__ = ["FIELDS", "JointStateFrame", "encode_joint_state"]

FIELDS = ("position", "velocity", "effort")
_NS = 1_000_000_000


def _encode(stamp_ns: int, names: Sequence[str], vectors: dict[str, Sequence[float]],
            frame_id: str) -> tuple[bytes, dict[str, int]]:
    """The message's bytes and the offset [bytes, from the message start] of each field's
    first value."""
    w = CdrWriter()
    w.header(stamp_ns, frame_id)
    w.uint32(len(names))
    for name in names:
        w.string(name)
    at = {f: 4 + w.doubles(vectors.get(f, ())) for f in FIELDS}
    return w.message(), at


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
        STAMP.pack_into(self._buf, 4, *divmod(stamp_ns, _NS))
        self._values[:] = values
        return bytes(self._buf)

    def unpack(self, cdr: bytes) -> tuple[int, tuple[float, ...]] | None:
        """``(stamp [ns], values)`` when ``cdr`` is this layout (any stamp with
        ``nanosec`` below 1e9, any values; bytes after the message are ignored, as every CDR
        reader does), else None."""
        if (len(cdr) < self.size or cdr[:4] != self._head or cdr[12:self._at] != self._middle
                or cdr[self._end:self.size] != self._tail):
            return None
        sec, nanosec = STAMP.unpack_from(cdr, 4)
        if nanosec >= _NS:  # not a ROS time: for the deserializer to judge
            return None
        return sec * _NS + nanosec, self._unpack_values(cdr, self._at)
