"""The twin's topics in an MCAP rosbag2 (pure Python ``rosbags``; no ROS import).

A bag written here is a rosbag2 directory (``metadata.yaml`` + one ``.mcap`` file,
metadata version 8 as ROS 2 Jazzy writes it), readable by ``ros2 bag``, Foxglove,
PlotJuggler and :func:`read_bag`. Messages are stored as the serialized CDR the middleware
delivered (a raw subscription), each with its receive time [ns since the epoch].
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from pathlib import Path

from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

# every topic of the twin and its type
TOPICS: dict[str, str] = {
    "/amb/sensors": "sensor_msgs/msg/JointState",
    "/amb/currents": "sensor_msgs/msg/JointState",
    "/amb/speed": "std_msgs/msg/Float64",
    "/amb/speed_command": "std_msgs/msg/Float64",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/amb/recorder_ack": "std_msgs/msg/Header",
}
BAG_VERSION = 8  # rosbag2 metadata version of ROS 2 Jazzy


def typestore():
    """The message definitions of ROS 2 Jazzy (Humble's where this rosbags lacks them)."""
    store = getattr(Stores, "ROS2_JAZZY", None) or Stores.ROS2_HUMBLE
    return get_typestore(store)


class BagFile:
    """An MCAP rosbag2 being written at ``path`` (a directory that must not exist yet)."""

    def __init__(self, path: Path | str, topics: Mapping[str, str] = TOPICS) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists already: a bag is never overwritten")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._store = typestore()
        self._writer = Writer(self.path, version=BAG_VERSION,
                              storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._conn = {t: self._writer.add_connection(t, m, typestore=self._store)
                      for t, m in topics.items()}
        self.counts: Counter[str] = Counter()
        self.closed = False

    def write(self, topic: str, t_ns: int, cdr: bytes) -> None:
        """One serialized message of ``topic`` received at ``t_ns``."""
        self._writer.write(self._conn[topic], int(t_ns), cdr)
        self.counts[topic] += 1

    def close(self) -> None:
        """Finish the MCAP file and write ``metadata.yaml`` (the bag is complete)."""
        if not self.closed:
            self._writer.close()
            self.closed = True


def read_bag(path: Path | str, topics=None) -> dict[str, list[tuple[int, object]]]:
    """Every message of a bag per topic, in file order: (receive time [ns], message)."""
    store = typestore()
    out: dict[str, list[tuple[int, object]]] = {}
    with Reader(Path(path)) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, t, data in reader.messages(connections=conns):
            out.setdefault(conn.topic, []).append((t, store.deserialize_cdr(data, conn.msgtype)))
    return out
