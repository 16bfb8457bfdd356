"""The recorder side of the twin's recorder-ack protocol (ROS adapter of
:class:`amb_analysis.sample_ledger.SampleLedger`).

A recorder subscribes ``/amb/sensors`` with :data:`SENSOR_QOS` (reliable, keep all: the
middleware never drops a sample the recorder has not taken) and publishes on
``/amb/recorder_ack`` (``std_msgs/Header``, :data:`ACK_QOS`) ``frame_id`` = its name and
``stamp`` = the newest sample it stored, every earlier one being stored too. A lockstep
model told to wait for ``recorders`` such recorders runs at most ``recorder_window``
samples ahead of the slowest ack (``docs/twin_contract.md``), so nothing is lost however
long a recorder stalls.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from .sample_ledger import ACK_PERIOD, SampleLedger, stamp_ns

ACK_TOPIC = "/amb/recorder_ack"
ACK_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
GAP_WARNINGS = 10  # log lines for gaps; the summary counts them all


class RecorderAck:
    """Dedupe, gap accounting and acks of one recorder ``name`` inside ``node``.

    Call :meth:`offer` with each sample's header stamp: True means new (store it). After
    storing, acks go out by the ledger's cadence (and from a timer for the last ones).
    :meth:`close` sends the last ack, logs the account and writes it to ``summary_path``
    (JSON) if given.
    """

    def __init__(self, node: Node, name: str, summary_path: str = "",
                 ready: Callable[[], bool] | None = None) -> None:
        if not name:
            raise ValueError("recorder name: must not be empty (it tells recorders apart)")
        self.node, self.name = node, name
        # until ready() (e.g. the recorder has matched the controller's writer of the
        # answers it also records) no sample is taken or acknowledged: the model holds
        # its handshake sample, republishing it, so nothing is lost before the match
        self.ready = ready
        self._ready = ready is None
        self.ledger = SampleLedger()
        self.summary_path = summary_path
        self._pub = node.create_publisher(Header, ACK_TOPIC, ACK_QOS)
        self._msg = Header(frame_id=name)
        self._warned = 0
        self._missing = 0
        node.create_timer(ACK_PERIOD * 5, self._on_timer)

    def offer(self, stamp) -> bool:
        """A sample's ``builtin_interfaces/Time`` stamp: True if new (the caller stores
        it, then calls :meth:`stored`)."""
        return self.offer_ns(stamp_ns(stamp.sec, stamp.nanosec))

    def offer_ns(self, stamp: int) -> bool:
        """As :meth:`offer`, for a stamp in integer nanoseconds. A repeat of the newest
        acknowledged stamp (the handshake) is acknowledged again at once. Before
        ``ready()`` nothing is taken (False)."""
        if not self._ready:
            self._ready = bool(self.ready())
            if not self._ready:
                return False
        if self.ledger.accept(stamp):
            return True
        if stamp == self.ledger.acked_ns:
            self._ack(time.monotonic())
        return False

    def stored(self) -> None:
        """The sample accepted last is stored: ack if due, report a new gap."""
        now = time.monotonic()
        if self.ledger.ack_due(now):
            self._ack(now)
        missing = self.ledger.missing
        if missing != self._missing:
            self._missing = missing
            if self._warned < GAP_WARNINGS:
                self._warned += 1
                self.node.get_logger().warn(
                    f"{self.name}: gap in /amb/sensors before stamp "
                    f"{self.ledger.newest_ns * 1e-9:.6g} s; {missing} samples missing so far")

    def _ack(self, now: float) -> None:
        ns = self.ledger.acked(now)
        self._msg.stamp.sec, self._msg.stamp.nanosec = divmod(ns, 1_000_000_000)
        self._pub.publish(self._msg)

    def _on_timer(self) -> None:
        now = time.monotonic()
        if self.ledger.heartbeat_due(now):
            self._ack(now)

    def summary(self) -> dict:
        return {"recorder": self.name, **self.ledger.summary()}

    def close(self) -> None:
        if self.ledger.pending():
            try:
                self._ack(time.monotonic())
            except Exception:  # the context may be gone at shutdown: the account stays
                pass
        self.node.get_logger().info(f"{self.name}: {self.ledger.describe()}")
        if self.summary_path:
            path = Path(self.summary_path)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(self.summary(), indent=1) + "\n")
