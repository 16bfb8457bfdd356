"""Reading a serialized JointState taken from a ``raw=True`` subscription (node side:
rclpy). The twin's own layout is read in place (:class:`amb_model.joint_state_cdr.
JointStateFrame`, a few µs); any other message (another writer's names or padding, a
test's typed message, big-endian data) goes through rclpy's deserializer, so every valid
JointState is read as a typed subscription would read it."""

from __future__ import annotations

from collections.abc import Sequence

from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from .joint_state_cdr import JointStateFrame
from .lockstep import stamp_ns

__all__ = ["read_joint_state"]


def read_joint_state(cdr: bytes, frame: JointStateFrame
                     ) -> tuple[int, Sequence[str], Sequence[float]] | None:
    """``(stamp [ns], names, values of frame.field)`` of the message, or None when the
    bytes are not a JointState at all (malformed). ``names`` is empty when the message is
    ``frame``'s own layout: its names are then exactly ``frame.names``. A stamp whose
    ``nanosec`` is 1e9 or more is no ROS time (and could name no sample): malformed."""
    got = frame.unpack(cdr)
    if got is not None:
        return got[0], (), got[1]
    try:
        msg = deserialize_message(cdr, JointState)
    except Exception:  # rclpy raises RMWError (a RuntimeError) for bytes it cannot read
        return None
    st = msg.header.stamp
    if st.nanosec >= 1_000_000_000:
        return None
    return stamp_ns(st.sec, st.nanosec), msg.name, getattr(msg, frame.field)
