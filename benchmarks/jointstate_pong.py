"""The bare half of the JointState ping-pong of benchmarks/twin_speed.py: answers every
JointState on /bench/ping with one on /bench/pong carrying the same stamp, the way the
controller node answers a sample (same message type, QoS and executor), and nothing else.
Run by twin_speed.py as a process: ``python benchmarks/jointstate_pong.py [events|waitset]``
(``waitset``: the ping is waited for on its own wait set, :mod:`amb_model.subscription_wait`,
as the controller node waits for samples, with the executor spun every 0.1 s)."""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("bench_pong")
    qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    out = JointState(name=["A.x", "A.y", "B.x", "B.y"], effort=[0.0] * 4)
    pub = node.create_publisher(JointState, "/bench/pong", qos)

    def answer(msg: JointState) -> None:
        out.header.stamp = msg.header.stamp
        out.effort = [-v for v in msg.position]
        pub.publish(out)

    sub = node.create_subscription(JointState, "/bench/ping", answer, qos)
    fast = None
    if "waitset" in sys.argv[1:]:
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
