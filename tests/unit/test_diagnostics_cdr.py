"""The serialized /diagnostics of the twin's nodes (amb_model.diagnostics_cdr) against
rosbags' serializer (byte for byte) and rclpy's deserializer (what every reader of
/diagnostics runs), and the graph look-up behind the nodes' "N publishers" ERROR
(amb_model.loop_publishers): asked at most once per period."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402

from amb_bringup.bag_file import typestore  # noqa: E402
from amb_model.diagnostics_cdr import Status, encode_diagnostic_array  # noqa: E402
from amb_model.loop_publishers import LOOP_TOPICS, LoopPublishers  # noqa: E402

STORE = typestore()
NS = 1_000_000_000
text = st.text(st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)),
               max_size=12)
status_st = st.builds(Status, st.integers(0, 3), text, text, text,
                      st.lists(st.tuples(text, st.one_of(text, st.integers(),
                                                         st.floats(), st.booleans())),
                               max_size=6))


def rosbags_cdr(stamp: int, statuses) -> bytes:
    t = STORE.types
    sec, nanosec = divmod(stamp, NS)
    msg = t["diagnostic_msgs/msg/DiagnosticArray"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=nanosec), frame_id=""),
        status=[t["diagnostic_msgs/msg/DiagnosticStatus"](
            level=s.level, name=s.name, message=s.message, hardware_id=s.hardware_id,
            values=[t["diagnostic_msgs/msg/KeyValue"](key=k, value=str(v))
                    for k, v in s.values]) for s in statuses])
    return bytes(STORE.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray"))


@settings(max_examples=200, deadline=None)
@given(st.integers(0, (2**31 - 1) * NS), st.lists(status_st, max_size=4))
def test_diagnostic_array_is_byte_for_byte_rosbags_and_reads_back_in_rclpy(stamp, statuses):
    cdr = encode_diagnostic_array(stamp, statuses)
    assert cdr == rosbags_cdr(stamp, statuses)
    arr = deserialize_message(cdr, DiagnosticArray)
    assert arr.header.stamp.sec * NS + arr.header.stamp.nanosec == stamp
    assert len(arr.status) == len(statuses)
    for got, want in zip(arr.status, statuses, strict=True):
        assert (got.level, got.name, got.message, got.hardware_id) == \
            (bytes([want.level]), want.name, want.message, want.hardware_id)
        assert [(kv.key, kv.value) for kv in got.values] == \
            [(k, str(v)) for k, v in want.values]


def test_a_level_that_is_no_byte_is_refused():
    with pytest.raises(ValueError, match="level"):
        encode_diagnostic_array(0, [Status(256, "a", "", "")])


class Graph:
    """A node's graph look-up, counted; ``publishers`` topic -> [(namespace, name)]."""

    def __init__(self, publishers: dict) -> None:
        self.publishers, self.asked = publishers, 0

    def get_publishers_info_by_topic(self, topic: str):
        self.asked += 1
        return [SimpleNamespace(node_namespace=ns, node_name=n)
                for ns, n in self.publishers.get(topic, [])]


def test_loop_publishers_reports_a_second_writer_and_asks_the_graph_once_per_period():
    now = [0.0]
    g = Graph({"/amb/sensors": [("/", "amb_model")], "/amb/currents": [("/", "amb_controller")]})
    lp = LoopPublishers(g, period=1.0, clock=lambda: now[0])
    assert lp.problems() == [] and g.asked == len(LOOP_TOPICS)
    g.publishers["/amb/sensors"].append(("/", "amb_model2"))
    now[0] = 0.9
    assert lp.problems() == [] and g.asked == len(LOOP_TOPICS)  # within the period
    now[0] = 1.0
    assert lp.problems() == ["2 publishers on /amb/sensors (/amb_model, /amb_model2)"]
    assert g.asked == 2 * len(LOOP_TOPICS)
    g.publishers["/amb/sensors"].pop()
    now[0] = 2.5
    assert lp.problems() == [] and g.asked == 3 * len(LOOP_TOPICS)
