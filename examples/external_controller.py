"""A minimal outside controller for the AMB twin, written only from docs/twin_contract.md.

Plain rclpy and the common message packages; nothing from this project is imported. One
PID law per axis, from numbers:

    i = kp * x + ki * sum(x dt) + kd * (x_k - x_{k-1}) / dt      [A], clamped to max_current

where ``x`` is the measured displacement of the axis [m]. The sign: a positive control
current pulls the rotor towards -x (the contract's force law F = -ki_act i + ks x), so
positive gains are negative feedback; levitation needs ``kp * ki_act > ks`` of every axis.

Run against the twin (model node in lockstep or realtime):

    python examples/external_controller.py --ros-args -p kp:=1.0e4 -p kd:=10.0 -p ki:=1.0e5

Every sample on /amb/sensors is answered once on /amb/currents with the sample's own
header (its stamp says which sample the currents answer) and the same axis names, in the
same order. A repeated stamp (the lockstep handshake repeats sample 0 until it is
answered) is answered again with the same currents, without stepping the law.
"""

from __future__ import annotations

import math

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

PARAMETERS = {  # name: (default, meaning)
    "kp": (1.0e4, "proportional gain [A/m]"),
    "ki": (1.0e5, "integral gain [A/(m s)]"),
    "kd": (10.0, "derivative gain [A s/m]"),
    "max_current": (1.8, "largest control current magnitude [A]"),
    "dt": (1.0e-4, "sample period [s] (the twin's; used until two stamps give it)"),
}


class PidAxis:
    """One axis' discrete PID with a clamped output and a clamped integral."""

    def __init__(self, kp: float, ki: float, kd: float, limit: float) -> None:
        self.kp, self.ki, self.kd, self.limit = kp, ki, kd, limit
        self.integral = 0.0  # m s
        self.previous: float | None = None  # m

    def step(self, x: float, dt: float) -> float:
        """Measured displacement ``x`` [m] of this sample -> control current [A]."""
        derivative = 0.0 if self.previous is None else (x - self.previous) / dt
        self.previous = x
        trial = self.integral + x * dt
        i = self.kp * x + self.ki * trial + self.kd * derivative
        if abs(i) <= self.limit:  # anti-windup: integrate only while not saturated
            self.integral = trial
        return max(-self.limit, min(self.limit, i))


class ExternalController(Node):
    def __init__(self) -> None:
        super().__init__("external_controller")
        p = {name: float(self.declare_parameter(name, default).value)
             for name, (default, _) in PARAMETERS.items()}
        for name, value in p.items():
            if not math.isfinite(value) or value < 0 or (name in ("max_current", "dt")
                                                          and value == 0):
                raise ValueError(f"{name}: must be a finite number >= 0 (> 0 for "
                                 f"max_current and dt), got {value}")
        self.p = p
        self.axes: dict[str, PidAxis] = {}
        self.answered: tuple[int, int] | None = None  # stamp of the last sample answered
        self.last_ns: int | None = None
        self.reply = JointState()
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(JointState, "/amb/currents", qos)
        self.create_subscription(JointState, "/amb/sensors", self.on_sample, qos)

    def on_sample(self, msg: JointState) -> None:
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        if stamp == self.answered:  # a repeat: the same answer again, the law not stepped
            self.pub.publish(self.reply)
            return
        x = list(msg.position)
        if len(x) != len(msg.name) or not all(math.isfinite(v) for v in x):
            self.get_logger().warn(f"sample {stamp} malformed or not finite: not answered")
            return
        ns = stamp[0] * 1_000_000_000 + stamp[1]
        dt = self.p["dt"] if self.last_ns is None or ns <= self.last_ns \
            else (ns - self.last_ns) * 1e-9
        self.last_ns = ns
        currents = []
        for name, value in zip(msg.name, x, strict=True):
            axis = self.axes.get(name)
            if axis is None:
                axis = self.axes[name] = PidAxis(self.p["kp"], self.p["ki"], self.p["kd"],
                                                 self.p["max_current"])
            currents.append(axis.step(value, dt))
        self.reply = JointState(header=msg.header, name=list(msg.name), effort=currents)
        self.answered = stamp
        self.pub.publish(self.reply)


def main() -> None:
    rclpy.init()
    node = None
    try:
        node = ExternalController()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
