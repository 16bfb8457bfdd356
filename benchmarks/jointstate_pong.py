"""The bare half of the JointState ping-pong of benchmarks/twin_speed.py: answers every
JointState on /bench/ping with one on /bench/pong carrying the same stamp, the way the
controller node answers a sample (same message type, QoS and executor), and nothing else.
Run by twin_speed.py as a process: ``python benchmarks/jointstate_pong.py
[events|waitset|raw]`` (``waitset``: the ping is waited for on its own wait set,
:mod:`amb_model.subscription_wait`, as the controller node waits for samples, with the
executor spun every 0.1 s; ``raw``: the same wait set, one message taken per wake-up
(``SubscriptionWait.wait_one``), and the messages taken and sent serialized, prebuilt,
the way the nodes do: :mod:`amb_model.joint_state_cdr`)."""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from amb_model.joint_state_cdr import JointStateFrame


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("bench_pong")
    qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    out = JointState(name=["A.x", "A.y", "B.x", "B.y"], effort=[0.0] * 4)
    pub = node.create_publisher(JointState, "/bench/pong", qos)

    raw = "raw" in sys.argv[1:]
    ping = JointStateFrame(out.name, "position")
    pong = JointStateFrame(out.name, "effort")

    def answer(msg: JointState) -> None:
        out.header.stamp = msg.header.stamp
        out.effort = [-v for v in msg.position]
        pub.publish(out)

    def answer_raw(cdr: bytes) -> None:  # what the controller node does with a sample
        stamp, values = ping.unpack(cdr)
        pub.publish(pong.pack(stamp, [-v for v in values]))

    sub = node.create_subscription(JointState, "/bench/ping", answer_raw if raw else answer,
                                   qos, raw=raw)
    fast = None
    if "waitset" in sys.argv[1:] or raw:
        from amb_model.subscription_wait import SubscriptionWait
        fast = SubscriptionWait(sub, node.context)
    if "events" in sys.argv[1:]:
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    else:
        executor = SingleThreadedExecutor()
    executor.add_node(node)
    next_spin = 0.0
    try:
        while rclpy.ok():
            if fast is None:
                executor.spin_once(timeout_sec=0.1)
                continue
            if raw:  # one message per wake-up, as the nodes take them
                msg = fast.wait_one(0.1)
                if msg is not None:
                    answer_raw(msg)
            else:
                for msg in fast.wait(0.1):
                    answer(msg)
            if time.monotonic() >= next_spin:  # the rest of the node, now and then
                executor.spin_once(timeout_sec=0.0)
                next_spin = time.monotonic() + 0.1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
