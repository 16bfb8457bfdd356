"""The twin's serialized JointState (amb_model.joint_state_cdr) against two independent
CDR implementations: rosbags' serializer (byte for byte: both zero their padding) and
rclpy's own deserializer (what every typed reader of the topics runs). And the node side
(amb_model.raw_joint_state): the twin's layout read in place, any other JointState read
as rclpy reads it, bytes that are no JointState refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("rclpy")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from amb_bringup.bag_file import typestore  # noqa: E402
from amb_model.cdr import header_stamp_ns  # noqa: E402
from amb_model.joint_state_cdr import FIELDS, JointStateFrame, encode_joint_state  # noqa: E402
from amb_model.lockstep import ModelProtocol, SampleGate  # noqa: E402
from amb_model.raw_joint_state import read_joint_state  # noqa: E402

AXES = ["A.x", "A.y", "B.x", "B.y"]
STORE = typestore()
NS = 1_000_000_000

names_st = st.lists(st.text(st.characters(blacklist_characters="\x00",
                                          blacklist_categories=("Cs",)), max_size=7),
                    max_size=6)
vector_st = st.lists(st.floats(allow_nan=False, width=64), max_size=7)
stamp_st = st.integers(0, (2**31 - 1) * NS + NS - 1)


def rosbags_cdr(stamp: int, names, position=(), velocity=(), effort=(), frame_id="") -> bytes:
    t = STORE.types
    sec, nanosec = divmod(stamp, NS)
    msg = t["sensor_msgs/msg/JointState"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=nanosec), frame_id=frame_id),
        name=list(names), position=np.array(position, dtype=float),
        velocity=np.array(velocity, dtype=float), effort=np.array(effort, dtype=float))
    return bytes(STORE.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


@settings(max_examples=300, deadline=None)
@given(stamp=stamp_st, names=names_st, position=vector_st, velocity=vector_st,
       effort=vector_st, frame_id=st.text(st.characters(blacklist_characters="\x00",
                                                        blacklist_categories=("Cs",)),
                                          max_size=9))
def test_encoding_is_byte_for_byte_rosbags_and_reads_back_in_rclpy(stamp, names, position,
                                                                   velocity, effort,
                                                                   frame_id):
    cdr = encode_joint_state(stamp, names, position, velocity, effort, frame_id)
    # every length and alignment case of the layout: strings of 0-7 bytes (+ NUL), odd
    # and even name counts, empty and full sequences
    assert cdr == rosbags_cdr(stamp, names, position, velocity, effort, frame_id)
    msg = deserialize_message(cdr, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(stamp, NS)
    assert msg.header.frame_id == frame_id and list(msg.name) == names
    for field, values in zip(FIELDS, (position, velocity, effort), strict=True):
        assert list(getattr(msg, field)) == values  # exact: the doubles are copied
    assert header_stamp_ns(cdr) == stamp


@settings(max_examples=200, deadline=None)
@given(names=names_st, field=st.sampled_from(["position", "effort"]), stamp=stamp_st,
       data=st.data())
def test_a_frame_packs_what_rclpy_reads_and_unpacks_only_its_own_layout(names, field, stamp,
                                                                       data):
    frame = JointStateFrame(names, field)
    values = data.draw(st.lists(st.floats(width=64), min_size=len(names),
                                max_size=len(names)))
    cdr = frame.pack(stamp, values)
    assert len(cdr) == frame.size
    msg = deserialize_message(cdr, JointState)
    assert list(msg.name) == names and msg.header.frame_id == ""
    assert msg.header.stamp.sec * NS + msg.header.stamp.nanosec == stamp
    for f in FIELDS:
        got = list(getattr(msg, f))
        want = values if f == field else []
        assert len(got) == len(want)
        assert all(a == b or math.isnan(a) and math.isnan(b)
                   for a, b in zip(got, want, strict=True))
    back = frame.unpack(cdr)
    assert back is not None and back[0] == stamp
    assert all(a == b or math.isnan(a) and math.isnan(b)
               for a, b in zip(back[1], values, strict=True))
    # bytes after the message are not part of it (rclpy's own serializer leaves some)
    assert frame.unpack(cdr + b"\x00" * 8) == back or math.isnan(sum(values))
    # anything that differs outside the stamp and the values is another layout
    other = data.draw(st.sampled_from(["name", "field", "frame_id", "extra", "short",
                                       "encapsulation"]))
    if other == "name":
        cdr2 = encode_joint_state(stamp, [*names, "C.x"], **{field: [*values, 0.0]})
    elif other == "field":
        cdr2 = encode_joint_state(stamp, names, **{"velocity": values})
    elif other == "frame_id":
        cdr2 = encode_joint_state(stamp, names, frame_id="m", **{field: values})
    elif other == "extra":
        cdr2 = encode_joint_state(stamp, names, velocity=[1.0], **{field: values})
    elif other == "short":
        cdr2 = cdr[:-1]
    else:
        cdr2 = b"\x00\x00" + cdr[2:]  # big endian: the same bytes mean something else
    if other == "field" and not names:
        assert frame.unpack(cdr2) is not None  # no values: no field to tell them apart
    else:
        assert frame.unpack(cdr2) is None


def test_frame_refuses_an_unknown_field_and_a_nul_in_a_name():
    with pytest.raises(ValueError, match="field"):
        JointStateFrame(AXES, "torque")
    with pytest.raises(ValueError, match="NUL"):
        encode_joint_state(0, ["A\x00x"])


def test_read_joint_state_in_place_through_rclpy_or_refused():
    frame = JointStateFrame(AXES, "effort")
    # the twin's own layout: read in place, names implied (empty)
    assert read_joint_state(frame.pack(5 * NS + 7, [1.0, 2.0, 3.0, 4.0]), frame) == \
        (5 * NS + 7, (), (1.0, 2.0, 3.0, 4.0))
    # a typed message from rclpy (its padding and trailing bytes are not zeroed): as a
    # typed subscription reads it, names included
    typed = JointState(name=list(reversed(AXES)), effort=[4.0, 3.0, 2.0, 1.0])
    typed.header.stamp.sec, typed.header.stamp.nanosec = 3, 9
    stamp, names, values = read_joint_state(serialize_message(typed), frame)
    assert (stamp, list(names), list(values)) == (3 * NS + 9, list(reversed(AXES)),
                                                  [4.0, 3.0, 2.0, 1.0])
    # another field carries the values: the effort the frame reads is empty
    stamp, names, values = read_joint_state(
        encode_joint_state(NS, AXES, position=[1.0, 2.0, 3.0, 4.0]), frame)
    assert (stamp, list(names), list(values)) == (NS, AXES, [])
    for junk in (b"", b"\x00\x01\x00\x00", b"\x00\x01\x00\x00" + b"\xff" * 40):
        assert read_joint_state(junk, frame) is None
    # a nanosec of 1e9 or more is no ROS time (its stamp could not be sent back): refused,
    # in the frame's own layout and in any other
    own = bytearray(frame.pack(0, [0.0] * 4))
    own[4:12] = (2**31 - 1).to_bytes(4, "little") + (4 * NS).to_bytes(4, "little")
    assert frame.unpack(bytes(own)) is None and read_joint_state(bytes(own), frame) is None
    typed.header.stamp.nanosec = 2 * NS
    assert read_joint_state(serialize_message(typed), frame) is None


def test_malformed_is_a_counted_reason_on_both_sides():
    p = ModelProtocol(AXES, 1e-3)
    assert p.reject("malformed") == "malformed"
    assert p.rejected["malformed"] == 1 and p.rejected_total == 1
    assert p.values()["rejected_malformed"] == 1
    g = SampleGate(AXES, 1e-3)
    assert g.reject("malformed") == "malformed"
    assert g.rejected["malformed"] == 1 and g.rejected_total == 1
