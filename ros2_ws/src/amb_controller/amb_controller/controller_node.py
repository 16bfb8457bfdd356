"""ROS 2 node of the AMB controller: adapts :class:`amb_controller.channel.ControllerBank`.

Subscribes ``/amb/sensors`` (JointState, position = measured displacement [m]) and answers
every sample on ``/amb/currents`` (JointState, effort = control current [A], header = the
sample answered). ``~/enable`` (std_srvs/SetBool) levitates or drops. Parameters:
``machine`` (the controller, amplifier and sensor-gain sections are read from it), ``dt``
(loop period the laws are discretised at [s]), ``method`` (tustin | zoh), ``gain_scale``
(live), ``enabled``, ``watchdog_timeout`` [s]: no sensor sample for that long resets the
laws, sends zero current once and reports ERROR on ``/diagnostics`` until samples return.
A bad value is refused with its reason and the node keeps what it had.
"""

from __future__ import annotations

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from amb_model.machine import Machine
from amb_model.node_main import run_node
from amb_model.node_parameters import Limit, declare, refusal
from amb_model.twin import controller_settings

from .channel import ControllerBank, watchdog_expired
from .discrete import METHODS

PARAMETERS = {
    "machine": ("", "machine description file (YAML, API.md)"),
    "dt": (1e-4, "loop period the laws are discretised at [s] (the model's dt)"),
    "method": ("tustin", "discretisation of controller + amplifier: tustin or zoh"),
    "gain_scale": (1.0, "factor on every law's output (live)"),
    "enabled": (True, "levitate at start"),
    "watchdog_timeout": (0.5, "no sensor data for this long gives zero current [s]"),
    "status_period": (0.2, "wall period of /diagnostics [s]"),
}
LIVE = {"gain_scale", "enabled", "watchdog_timeout", "status_period"}
# ranges and read-only flags (amb_model.node_parameters): the machine and dt are fixed for
# the node's life (dt must stay equal to the model's); a gain_scale above 10 is a typo
LIMITS = {
    "machine": Limit(read_only=True),
    "dt": Limit(1e-6, 0.1, read_only=True),
    "method": Limit(choices=METHODS),
    "gain_scale": Limit(0.0, 10.0),
    "watchdog_timeout": Limit(1e-3, 60.0),
    "status_period": Limit(0.01, 60.0),
}


def _positive(p: dict, key: str) -> float:
    v = p[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
        raise ValueError(f"{key}: must be a number > 0 [s], got {v!r}")
    return float(v)


def check_live(p: dict) -> None:
    reason = refusal(p, PARAMETERS, LIMITS)
    if reason:
        raise ValueError(reason)
    g = p["gain_scale"]
    if isinstance(g, bool) or not isinstance(g, (int, float)) or not (math.isfinite(g) and g >= 0):
        raise ValueError(f"gain_scale: must be a finite number >= 0, got {g!r}")
    if not isinstance(p["enabled"], bool):
        raise ValueError(f"enabled: must be true or false, got {p['enabled']!r}")
    _positive(p, "watchdog_timeout")
    _positive(p, "status_period")


def build_bank(p: dict) -> ControllerBank:
    """Validate the parameters and build the laws; ValueError names the bad parameter."""
    check_live(p)
    dt = _positive(p, "dt")
    if p["method"] not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {p['method']!r}")
    if not p["machine"]:
        raise ValueError("machine: no machine file given (parameter 'machine')")
    machine = Machine.from_yaml(p["machine"])
    if not machine.magnetic_bearings:
        raise ValueError(f"machine: {p['machine']} has no magnetic bearings")
    return ControllerBank(controller_settings(machine), dt, method=p["method"],
                          gain_scale=float(p["gain_scale"]), enabled=p["enabled"])


class ControllerNode(Node):
    def __init__(self) -> None:
        super().__init__("amb_controller")
        p, problems = declare(self, PARAMETERS, LIMITS)
        self.p = p
        self.bank: ControllerBank | None = None
        self.error = ""
        try:
            if problems:
                raise ValueError(problems[0])
            self._install(p, build_bank(p))
        except ValueError as exc:
            self.error = str(exc)
            self.get_logger().error(f"refused: {exc}; idle until a valid configuration is set")
        # deep enough that a slow recorder of a lockstep run loses nothing (reliable)
        qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = self.create_publisher(JointState, "/amb/currents", qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(JointState, "/amb/sensors", self._on_sample, qos)
        self.create_service(SetBool, "~/enable", self._on_enable)
        self._last_sample: float | None = None
        self._answered: tuple[int, int] | None = None  # stamp of the last sample answered
        self._tripped = False
        self._samples = 0
        self._timer = self.create_timer(self._period(), self._on_timer)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _period(self) -> float:
        """Timer period [s]: status at status_period, the watchdog checked at half its
        timeout."""
        return float(min(self.p["status_period"], self.p["watchdog_timeout"] / 2))

    def _retime(self) -> None:
        """Apply a changed status_period / watchdog_timeout to the timer."""
        if self._timer.timer_period_ns != round(self._period() * 1e9):
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(self._period(), self._on_timer)

    def _install(self, p: dict, bank: ControllerBank) -> None:
        self.p, self.bank, self.error = dict(p), bank, ""
        self._names = bank.names
        self._msg = JointState(name=bank.names)
        self._y = np.zeros(bank.n_axes)
        self.get_logger().info(f"axes {bank.names}, dt {bank.dt} s, {bank.method}, "
                               f"gain_scale {bank.gain_scale}, enabled {bank.enabled}")

    def _on_set_parameters(self, params) -> SetParametersResult:
        new = dict(self.p)
        for prm in params:
            if prm.name in PARAMETERS:
                new[prm.name] = prm.value
        try:
            reason = refusal(new, PARAMETERS, LIMITS, params)
            if reason:
                raise ValueError(reason)
            if self.bank is not None and all(prm.name in LIVE for prm in params):
                check_live(new)
                self.bank.gain_scale = float(new["gain_scale"])
                self.bank.enable(new["enabled"])
                self.p = new
            else:
                self._install(new, build_bank(new))
        except ValueError as exc:
            self.get_logger().warn(f"parameters refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self._retime()  # every accepted change is applied: the timer too
        return SetParametersResult(successful=True)

    def _on_sample(self, msg: JointState) -> None:
        bank = self.bank
        if bank is None or len(msg.position) != bank.n_axes:
            return
        self._last_sample = time.monotonic()
        self._tripped = False
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        if stamp == self._answered:  # a repeated sample (lockstep start): same answer again
            self._pub.publish(self._msg)
            return
        self._samples += 1
        if list(msg.name) in ([], self._names):
            self._y[:] = msg.position
        else:
            order = {n: i for i, n in enumerate(msg.name)}
            if set(order) != set(self._names):
                return
            self._y[:] = [msg.position[order[n]] for n in self._names]
        u = bank.step(self._y)
        out = self._msg
        out.header = msg.header
        out.effort = u.tolist()
        self._answered = stamp
        self._pub.publish(out)

    def _on_enable(self, request, response):
        if self.bank is None:
            response.success, response.message = False, f"not configured: {self.error}"
            return response
        self.bank.enable(request.data)
        self.p["enabled"] = bool(request.data)
        response.success = True
        response.message = "levitating" if request.data else "dropped: zero control current"
        return response

    def _on_timer(self) -> None:
        now = time.monotonic()
        if self.bank is not None and self._last_sample is not None and not self._tripped \
                and watchdog_expired(self._last_sample, now, self.p["watchdog_timeout"]):
            self._tripped = True
            out = self._msg
            out.effort = self.bank.zero().tolist()
            self._pub.publish(out)
            self.get_logger().error(
                f"watchdog: no sensor data for {self.p['watchdog_timeout']} s, zero current")
        self._publish_status()

    def _publish_status(self) -> None:
        st = DiagnosticStatus(name="amb_controller", hardware_id="amb_controller")
        if self.bank is None:
            st.level, st.message = DiagnosticStatus.ERROR, f"not running: {self.error}"
        elif self._tripped:
            st.level = DiagnosticStatus.ERROR
            st.message = (f"watchdog: no sensor data for {self.p['watchdog_timeout']} s, "
                          "zero current")
        elif not self.bank.enabled:
            st.level, st.message = DiagnosticStatus.WARN, "disabled: zero control current"
        elif self._last_sample is None:
            st.level, st.message = DiagnosticStatus.OK, "waiting for sensor data"
        else:
            st.level, st.message = DiagnosticStatus.OK, "levitating"
        if self.bank is not None:
            st.values = [KeyValue(key=k, value=str(v)) for k, v in (
                ("enabled", self.bank.enabled), ("gain_scale", self.bank.gain_scale),
                ("samples", self._samples), ("tripped", self._tripped),
                # the periods the timer runs at (an accepted change is applied), [s]
                ("status_period", self.p["status_period"]),
                ("timer_period", self._timer.timer_period_ns * 1e-9))]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)


def main(args=None) -> None:
    run_node(ControllerNode, args)


if __name__ == "__main__":
    main()
