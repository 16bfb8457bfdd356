"""The bare half of the JointState ping-pong of benchmarks/twin_speed.py: answers every
JointState on /bench/ping with one on /bench/pong carrying the same stamp, the way the
controller node answers a sample (same message type, QoS and executor), and nothing else.
Run by twin_speed.py as a process: ``python benchmarks/jointstate_pong.py [events]``."""

from __future__ import annotations

import sys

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

    node.create_subscription(JointState, "/bench/ping", answer, qos)
    if "events" in sys.argv[1:]:
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    else:
        executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
