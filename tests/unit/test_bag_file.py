"""The MCAP rosbag2 writer of the bag recorder: what goes in comes back, stamps parse."""

import numpy as np
import pytest

pytest.importorskip("rosbags")

from amb_bringup.bag_file import TOPICS, BagFile, read_bag, typestore  # noqa: E402
from amb_model.cdr import header_stamp_ns  # noqa: E402


def _joint_state(store, sec, nanosec, names, pos, eff=()):
    t = store.types
    return t["sensor_msgs/msg/JointState"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=nanosec), frame_id=""),
        name=list(names), position=np.array(pos, dtype=float), velocity=np.array([]),
        effort=np.array(eff, dtype=float))


def test_header_stamp_of_serialized_messages_little_and_big_endian():
    store = typestore()
    msg = _joint_state(store, 3, 20_000, ["A.x"], [1e-5])
    le = bytes(store.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    be = bytes(store.serialize_cdr(msg, "sensor_msgs/msg/JointState", little_endian=False))
    assert header_stamp_ns(le) == header_stamp_ns(be) == 3_000_020_000
    with pytest.raises(ValueError):
        header_stamp_ns(b"\x00\x01\x00\x00")


def test_bag_round_trip_every_topic_declared_and_messages_back_in_order(tmp_path):
    store = typestore()
    path = tmp_path / "bag"
    bag = BagFile(path)
    sent = []
    for k in range(50):
        m = _joint_state(store, 0, k * 20_000, ["A.x", "A.y"], [k * 1e-6, -k * 1e-6])
        bag.write("/amb/sensors", 1_000 + k, bytes(store.serialize_cdr(
            m, "sensor_msgs/msg/JointState")))
        sent.append(m.position.copy())
    f = store.types["std_msgs/msg/Float64"](data=12.5)
    bag.write("/amb/speed", 5_000, bytes(store.serialize_cdr(f, "std_msgs/msg/Float64")))
    bag.close()
    assert (path / "metadata.yaml").exists()
    assert list(path.glob("*.mcap"))
    got = read_bag(path)
    assert [m.header.stamp.nanosec for _, m in got["/amb/sensors"]] == [k * 20_000
                                                                        for k in range(50)]
    np.testing.assert_array_equal(np.array([m.position for _, m in got["/amb/sensors"]]),
                                  np.array(sent))
    assert [t for t, _ in got["/amb/sensors"]] == [1_000 + k for k in range(50)]
    assert got["/amb/speed"][0][1].data == 12.5
    from rosbags.rosbag2 import Reader
    with Reader(path) as r:
        assert {c.topic: c.msgtype for c in r.connections} == TOPICS


def test_an_existing_bag_is_never_overwritten(tmp_path):
    (tmp_path / "bag").mkdir()
    with pytest.raises(FileExistsError, match="never overwritten"):
        BagFile(tmp_path / "bag")
