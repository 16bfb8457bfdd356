"""ROS 2 node: every twin topic to an MCAP rosbag2 (``python -m amb_bringup.bag_recorder``).

Parameters: ``output`` (the bag directory; it must not exist), ``recorder_name`` (its name
in ``/amb/recorder_ack``), ``summary_path`` (JSON account written at the end, optional).
Subscribes each topic of :data:`amb_bringup.bag_file.TOPICS` raw (the serialized CDR is
stored as it came), reliable and keep-all. On ``/amb/sensors`` it is a recorder of the
recorder-ack protocol: repeated stamps (the lockstep handshake repeats sample 0) are not
stored, gaps are counted by stamp, the newest stored stamp is acknowledged.

On SIGINT or SIGTERM it stops taking new work (samples newer than the newest stored are
neither stored nor acknowledged), keeps reading until the answers (``/amb/currents``) have
caught up with the samples stored by then and no sample or answer up to them has arrived
for :data:`DRAIN_QUIET` s (at most :data:`DRAIN_MAX` s), then closes the bag (MCAP
summary and ``metadata.yaml``): a stop loses nothing that was already on its way. (A
datagram lost on the way holds back everything after it from that writer until the
writer repeats it, which can take seconds: a CI run closed a bag with the answers stuck
at sample 368 of 800 while the samples, repaired, were all in. Bring-up stops the
recorders first, so the writers are still there to repeat it.)
"""

from __future__ import annotations

import faulthandler
import signal
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header

from amb_analysis.recorder_ack import SENSOR_QOS, RecorderAck
from amb_model.cdr import header_stamp_ns
from amb_model.node_main import teardown, wants_help
from amb_model.node_parameters import Limit, declare, usage

from .bag_file import TOPICS, BagFile

PARAMETERS = {
    "output": ("out/twin_bag", "bag directory to create (MCAP rosbag2); must not exist"),
    "recorder_name": ("bag_recorder", "name in /amb/recorder_ack (unique per recorder)"),
    "summary_path": ("", "JSON account of stored samples and gaps, written at the end"),
}
MESSAGE_CLASSES = {"sensor_msgs/msg/JointState": JointState, "std_msgs/msg/Float64": Float64,
                   "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray,
                   "rosgraph_msgs/msg/Clock": Clock, "std_msgs/msg/Header": Header}
# every parameter shapes what is built at start: read-only (amb_model.node_parameters)
LIMITS = {name: Limit(read_only=True) for name in PARAMETERS}
DRAIN_QUIET = 0.3  # s without a message before the bag is closed on a stop
DRAIN_MAX = 5.0  # s at most spent draining (Fast DDS repeats a lost sample within ~3 s)


class BagRecorder(Node):
    def __init__(self) -> None:
        super().__init__("amb_bag_recorder")
        p, problems = declare(self, PARAMETERS, LIMITS)
        if problems:  # nothing to fall back on: say why and stop (exit status 1)
            self.get_logger().error(f"refused: {problems[0]}")
            raise SystemExit(1)
        self.bag = BagFile(p["output"])
        self.t_data = time.monotonic()  # the last sample or answer (up to stop_ns) heard
        self.newest_sample_ns = -1  # newest stored /amb/sensors stamp
        self.newest_answer_ns = -1  # newest /amb/currents stamp
        self.stop_ns: int | None = None  # once stopping: the newest sample kept
        self.malformed = 0
        subs = {}
        for topic, msgtype in TOPICS.items():
            cls = MESSAGE_CLASSES[msgtype]
            cb = {"/amb/sensors": self._on_sample, "/amb/currents": self._on_answer}.get(
                topic) or self._writer_for(topic)
            subs[topic] = self.create_subscription(cls, topic, cb, SENSOR_QOS, raw=True)
        # the answers too: the first sample is taken once the controller's writer matched
        answers = subs["/amb/currents"]
        self.recorder = RecorderAck(self, str(p["recorder_name"]), str(p["summary_path"]),
                                    ready=lambda: answers.get_publisher_count() > 0)
        self.get_logger().info(f"recording {len(TOPICS)} topics to {p['output']}")

    def _writer_for(self, topic: str):
        def write(data: bytes) -> None:
            self.bag.write(topic, time.time_ns(), data)
        return write

    def stopping(self) -> int:
        """Stop taking new samples (those stamped after the newest stored one); returns
        that stamp [ns], the one whose answer the drain waits for (-1: none stored)."""
        self.stop_ns = self.newest_sample_ns
        self.t_data = time.monotonic()
        return self.stop_ns

    def _counts(self, stamp: int) -> bool:
        return self.stop_ns is None or stamp <= self.stop_ns

    def _on_answer(self, data: bytes) -> None:
        try:
            stamp = header_stamp_ns(data)
        except ValueError:
            stamp = None  # stored as it came all the same
        if stamp is not None:
            self.newest_answer_ns = max(self.newest_answer_ns, stamp)
            if self._counts(stamp):
                self.t_data = time.monotonic()
        self.bag.write("/amb/currents", time.time_ns(), data)

    def answers_behind(self, sample_ns: int) -> bool:
        """True while the newest answer is older than the sample stamped ``sample_ns``
        [ns] (a twin with answers: a sample was stored and an answer was heard)."""
        return self.newest_answer_ns >= 0 and self.newest_answer_ns < sample_ns

    def _on_sample(self, data: bytes) -> None:
        try:
            stamp = header_stamp_ns(data)
        except ValueError:
            self.malformed += 1
            return
        if not self._counts(stamp):  # stopping: new work is not taken
            return
        self.t_data = time.monotonic()
        if not self.recorder.offer_ns(stamp):  # the handshake's repeats of sample 0
            return
        self.bag.write("/amb/sensors", time.time_ns(), data)
        self.newest_sample_ns = max(self.newest_sample_ns, stamp)
        self.recorder.stored()

    def close(self) -> None:
        self.bag.close()
        counts = ", ".join(f"{t} {n}" for t, n in sorted(self.bag.counts.items()))
        self.get_logger().info(f"bag closed: {counts or 'no message'}"
                               + (f"; {self.malformed} malformed samples" if self.malformed
                                  else ""))
        self.recorder.close()


def main(args=None) -> None:
    if wants_help(args):
        print(usage("amb_bringup.bag_recorder", __doc__, PARAMETERS, LIMITS))
        return
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []

    def on_signal(signum, _frame):
        stop.append(signum)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        node = BagRecorder()
    except (OSError, ValueError) as exc:  # an existing bag, a bad name: say it, exit 1
        print(f"bag_recorder: refused: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        sys.exit(1)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        t_stop = time.monotonic()  # drain what is on its way, then close
        target = node.stopping()  # the answers to the samples stored by now
        while rclpy.ok() and time.monotonic() - t_stop < DRAIN_MAX and (
                node.answers_behind(target) or time.monotonic() - node.t_data < DRAIN_QUIET):
            executor.spin_once(timeout_sec=0.05)
    finally:
        node.close()
        executor.remove_node(node)
        teardown(node, executor)  # bounded: the bag is closed by now

if __name__ == "__main__":
    main()
