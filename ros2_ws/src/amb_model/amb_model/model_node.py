"""ROS 2 node of the twin: adapts :class:`amb_model.twin.Twin` to topics, parameters and a
service. The physics is in the core; this module only moves numbers in and out.

Topics: publishes ``/amb/sensors`` (JointState, position = measured displacement [m]),
``/amb/speed`` (Float64, rad/s), ``/diagnostics``, ``/clock`` (lockstep); subscribes
``/amb/currents`` (JointState, effort = control current [A], stamp = sample answered)
and ``/amb/speed_command`` (Float64, rad/s). Service ``~/reset`` (std_srvs/Trigger).

lockstep: publish sample k (stamp k dt, and /clock), spin until the currents stamped k
arrive (others are ignored and counted late), step, publish k+1: never sleeps. If the
answer does not come within ``current_timeout`` [s, wall] the sample is counted missing
and the step is taken with zero control current; while the controller stays silent the
model then waits at most ``dt`` per sample (it runs on at about real time) until
answers come back. Stamps keep counting through ``~/reset`` (the physics restarts).

realtime: a wall timer at ``dt`` steps with the latest currents (zero-order hold);
currents not answering the previous sample are counted late, none for
``current_timeout`` gives zero current and counts missing.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from .machine import Machine
from .node_main import run_node
from .node_parameters import Limit, declare, refusal
from .twin import ACTUATOR_LAWS, Twin

MODES = ("lockstep", "realtime")

# name: (default, description)
PARAMETERS = {
    "machine": ("", "machine description file (YAML, API.md)"),
    "mode": ("lockstep", "lockstep (the model is the clock) or realtime (wall timer)"),
    "dt": (1e-4, "sample period [s]"),
    "initial_offset": ([0.0, 0.0], "rigid start offset of the whole rotor [x, y] in m"),
    "speed": (0.0, "spin speed target [rad/s]; the run starts from initial_speed"),
    "initial_speed": (0.0, "spin speed at the start and after ~/reset [rad/s]"),
    "acceleration": (0.0, "run-up rate [rad/s^2], 0 = jump to the target"),
    "speed_resolution": (1.0, "rebuild the exact step each time the speed moved this much [rad/s]"),
    "actuator_law": ("linear", "linear (eq. 7) or nonlinear (eq. 6 with amplifier limits)"),
    "input_delay_steps": (0, "whole samples between a sensor sample and its current"),
    "sensor_noise": (0.0, "measurement noise [m rms] per axis"),
    "noise_seed": (0, "seed of the sensor noise generator"),
    "current_timeout": (0.2, "wall time to wait for the answer to a sample [s]"),
    "min_subscribers": (1, "lockstep starts once /amb/sensors has this many subscribers"),
    "max_steps": (0, "stop stepping after this many samples (0 = run on)"),
    "status_period": (0.1, "wall period of /diagnostics and /amb/speed [s]"),
}
LIVE = {"speed"}  # changed without rebuilding the twin

SPEED_MAX = 1e5  # rad/s (955 000 rpm: above the fastest AMB spindles, ~500 000 rpm)
# ranges and read-only flags, shown in each descriptor and checked on every set
# (amb_model.node_parameters); machine, mode and dt are fixed for the node's life (the
# controller's dt must stay equal to the model's)
LIMITS = {
    "machine": Limit(read_only=True),
    "mode": Limit(choices=MODES, read_only=True),
    "dt": Limit(1e-6, 0.1, read_only=True),
    "initial_offset": Limit(-0.1, 0.1, length=2),
    "speed": Limit(-SPEED_MAX, SPEED_MAX),
    "initial_speed": Limit(-SPEED_MAX, SPEED_MAX),
    "acceleration": Limit(0.0, 1e6),
    "speed_resolution": Limit(1e-3, 1e4),
    "actuator_law": Limit(choices=ACTUATOR_LAWS),
    "input_delay_steps": Limit(0, 1000, integer=True),
    "sensor_noise": Limit(0.0, 1e-3),
    "noise_seed": Limit(0, 2**31 - 1, integer=True),
    "current_timeout": Limit(1e-3, 60.0),
    "min_subscribers": Limit(0, 100, integer=True),
    "max_steps": Limit(0, 10**12, integer=True),
    "status_period": Limit(0.01, 60.0),
}


def _stamp(ns: int, out: Time) -> Time:
    out.sec, out.nanosec = divmod(ns, 1_000_000_000)
    return out


def build_twin(p: dict) -> tuple[Machine, Twin]:
    """Validate the parameters and build the twin; ValueError names the bad parameter."""
    reason = refusal(p, PARAMETERS, LIMITS)
    if reason:
        raise ValueError(reason)
    if p["mode"] not in MODES:
        raise ValueError(f"mode: expected one of {MODES}, got {p['mode']!r}")
    if p["actuator_law"] not in ACTUATOR_LAWS:
        raise ValueError(
            f"actuator_law: expected one of {ACTUATOR_LAWS}, got {p['actuator_law']!r}")
    for key in ("dt", "current_timeout", "status_period"):
        v = p[key]
        if (isinstance(v, bool) or not isinstance(v, (int, float))
                or not (math.isfinite(v) and v > 0)):
            raise ValueError(f"{key}: must be a number > 0 [s], got {v!r}")
    for key in ("input_delay_steps", "min_subscribers", "max_steps", "noise_seed"):
        v = p[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ValueError(f"{key}: must be an integer >= 0, got {v!r}")
    off = list(p["initial_offset"]) if not isinstance(p["initial_offset"], (int, float)) \
        else [p["initial_offset"], 0.0]
    if len(off) != 2 or not all(math.isfinite(float(v)) for v in off):
        raise ValueError(f"initial_offset: expected [x, y] in m, got {p['initial_offset']!r}")
    if not p["machine"]:
        raise ValueError("machine: no machine file given (parameter 'machine')")
    machine = Machine.from_yaml(p["machine"])  # MachineError is a ValueError
    nums = {}
    for key in ("speed", "initial_speed", "acceleration", "sensor_noise", "speed_resolution"):
        v = p[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"{key}: must be a number, got {v!r}")
        nums[key] = float(v)
    twin = Twin(machine, float(p["dt"]), speed=nums["initial_speed"], target_speed=nums["speed"],
                acceleration=nums["acceleration"], actuator_law=p["actuator_law"],
                input_delay_steps=p["input_delay_steps"], sensor_noise=nums["sensor_noise"],
                seed=p["noise_seed"], initial_offset=complex(float(off[0]), float(off[1])),
                speed_resolution=nums["speed_resolution"])
    return machine, twin


class ModelNode(Node):
    def __init__(self) -> None:
        super().__init__("amb_model")
        self.p, problems = declare(self, PARAMETERS, LIMITS)
        self.twin: Twin | None = None
        self.error = ""
        # deep enough that a slow recorder of a lockstep run loses nothing (reliable)
        qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = self.create_publisher(JointState, "/amb/sensors", qos)
        self._clock_pub = self.create_publisher(Clock, "/clock", 10)
        self._speed_pub = self.create_publisher(Float64, "/amb/speed", 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._currents_sub = self.create_subscription(JointState, "/amb/currents",
                                                      self._on_currents, qos)
        self.create_subscription(Float64, "/amb/speed_command", self._on_speed_command, 10)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self._timer = None
        self._status_timer = None
        self._t_status = time.monotonic()
        if problems:
            self.twin, self.error = None, problems[0]
            self.get_logger().error(f"refused: {problems[0]}; idle until a valid "
                                    "configuration is set")
        else:
            self._configure(self.p)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    # ------------------------------------------------------------------ configuration

    def _configure(self, p: dict) -> None:
        try:
            machine, twin = build_twin(p)
        except ValueError as exc:
            self.twin, self.error = None, str(exc)
            self.get_logger().error(f"refused: {exc}; idle until a valid configuration is set")
            return
        self._install(p, machine, twin)

    def _install(self, p: dict, machine: Machine, twin: Twin) -> None:
        self.p, self.machine, self.twin, self.error = dict(p), machine, twin, ""
        names = twin.names
        self._names = names
        self._n = len(names)
        self._msg = JointState(name=names)
        self._clock_msg = Clock()
        self._u = np.zeros(self._n)  # answer to the current sample
        self._zero = np.zeros(self._n)
        self._dt_ns = round(float(p["dt"]) * 1e9)
        self._sample = getattr(self, "_sample", 0)  # stamps keep counting
        self._expect = (-1, -1)
        self._got = False
        self._last_answer = None  # wall time of the last matched/received answer
        self._stale = False
        self._late = self._missing = 0
        self._steps = 0
        self._started = False
        self._t_status = time.monotonic()
        self._steps_at_status = 0
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if p["mode"] == "realtime":
            self._timer = self.create_timer(float(p["dt"]), self._realtime_tick)
        self.create_timer_status()
        self.get_logger().info(
            f"machine {machine.name!r}, {p['mode']}, dt {p['dt']} s, axes {names}, "
            f"{p['actuator_law']} actuator, delay {p['input_delay_steps']}")

    def create_timer_status(self) -> None:
        """The realtime status timer at the current status_period (re-made when it
        changed: an accepted change is applied). Lockstep checks the period per step."""
        period = float(self.p["status_period"])
        timer = self._status_timer
        if timer is not None and (self.p["mode"] != "realtime"
                                  or timer.timer_period_ns != round(period * 1e9)):
            self.destroy_timer(timer)
            self._status_timer = timer = None
        if timer is None and self.p["mode"] == "realtime":
            self._status_timer = self.create_timer(period, self._publish_status)

    def _on_set_parameters(self, params) -> SetParametersResult:
        new = dict(self.p)
        for prm in params:
            if prm.name in PARAMETERS:
                new[prm.name] = prm.value
        reason = refusal(new, PARAMETERS, LIMITS, params)
        if reason:
            self.get_logger().warn(f"parameters refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        if all(prm.name in LIVE for prm in params) and self.twin is not None:
            try:
                self.twin.set_target_speed(new["speed"])
            except (TypeError, ValueError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            self.p = new
            return SetParametersResult(successful=True)
        try:
            machine, twin = build_twin(new)
        except (TypeError, ValueError) as exc:
            self.get_logger().warn(f"parameters refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self._install(new, machine, twin)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ callbacks

    def _on_currents(self, msg: JointState) -> None:
        st = msg.header.stamp
        if (st.sec, st.nanosec) != self._expect:
            if self.p["mode"] == "realtime":  # zero-order hold; counted late at the tick
                self._take(msg)
            else:  # lockstep: a controller is answering again, wait for it from now on
                self._late += 1
                self._heard = True
            return
        self._take(msg)
        self._got = True

    def _take(self, msg: JointState) -> None:
        if len(msg.effort) != self._n:
            return
        if list(msg.name) not in ([], self._names):
            order = {n: i for i, n in enumerate(msg.name)}
            if set(order) != set(self._names):
                return
            self._u[:] = [msg.effort[order[n]] for n in self._names]
        else:
            self._u[:] = msg.effort
        self._last_answer = time.monotonic()

    def _on_speed_command(self, msg: Float64) -> None:
        if self.twin is None:
            return
        if not (math.isfinite(msg.data) and abs(msg.data) <= SPEED_MAX):
            self.get_logger().warn(f"speed command refused: {msg.data!r} rad/s is outside "
                                   f"+-{SPEED_MAX:g}", throttle_duration_sec=5.0)
            return
        self.twin.set_target_speed(msg.data)

    def _on_reset(self, request, response):
        if self.twin is None:
            response.success, response.message = False, f"not configured: {self.error}"
            return response
        self.twin.reset()
        self._steps = 0
        self._late = self._missing = 0
        response.success, response.message = True, f"reset at sample {self._sample}"
        return response

    # ------------------------------------------------------------------ stepping

    def _publish_sample(self) -> None:
        y = self.twin.measure()
        ns = self._sample * self._dt_ns
        msg = self._msg
        _stamp(ns, msg.header.stamp)
        msg.position = y.tolist()
        self._expect = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        self._got = False
        self._pub.publish(msg)
        if self.p["mode"] == "lockstep":
            _stamp(ns, self._clock_msg.clock)
            self._clock_pub.publish(self._clock_msg)

    def _advance(self, u: np.ndarray) -> None:
        self.twin.step(u)
        self._sample += 1
        self._steps += 1

    def _done(self) -> bool:
        return self.p["max_steps"] > 0 and self._steps >= self.p["max_steps"]

    def lockstep_step(self, executor) -> None:
        """One lockstep sample: publish k, wait for its answer, step."""
        twin = self.twin
        self._heard = False
        self._publish_sample()
        wait = min(self.p["current_timeout"], self.p["dt"]) if self._stale else \
            self.p["current_timeout"]
        deadline = time.monotonic() + wait
        while not self._got:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            executor.spin_once(timeout_sec=remaining)
            if self.twin is not twin:  # reconfigured meanwhile
                return
        if self._got:
            self._stale = False
            self._advance(self._u)
        else:
            self._missing += 1
            self._stale = not self._heard  # silent: pace at dt until it answers again
            self._advance(self._zero)
        now = time.monotonic()
        if now - self._t_status >= self.p["status_period"]:
            self._publish_status()

    def _lockstep_ready(self) -> bool:
        return (self._pub.get_subscription_count() >= self.p["min_subscribers"]
                and self._currents_sub.get_publisher_count() > 0)

    def _handshake(self, executor, wait: float = 0.1) -> bool:
        """Start of lockstep: (re)publish the first sample until it is answered.

        Discovery is not symmetric: our reader may match the controller's writer before
        that writer matches our reader, and a volatile answer sent before then is lost.
        The controller answers a repeated stamp again without stepping its law, so the
        repeats leave the loop exactly as if the first sample had been sent once.
        """
        self._publish_sample()
        deadline = time.monotonic() + wait
        while not self._got and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=max(deadline - time.monotonic(), 0.0))
        if not self._got:
            return False
        self._stale = False
        self._advance(self._u)
        return True

    def run(self, executor) -> None:
        """The node's loop: lockstep stepping or spinning for the realtime timer."""
        while rclpy.ok():
            twin, p = self.twin, self.p
            if twin is None or p["mode"] != "lockstep" or self._done():
                executor.spin_once(timeout_sec=0.05)
                if twin is None or p["mode"] == "lockstep":
                    self._maybe_status()
                continue
            if not self._started:
                if not self._lockstep_ready():
                    executor.spin_once(timeout_sec=0.01)
                    self._maybe_status()
                    continue
                self._started = self._handshake(executor)
                continue
            self.lockstep_step(executor)

    def _maybe_status(self) -> None:
        period = self.p["status_period"] if self.twin is not None else 0.5
        if time.monotonic() - self._t_status >= period:
            self._publish_status()

    def _realtime_tick(self) -> None:
        if self.twin is None or self._done():
            return
        now = time.monotonic()
        if self._expect != (-1, -1):  # a sample is out: step over it
            if self._last_answer is None or now - self._last_answer > self.p["current_timeout"]:
                self._missing += 1
                self._stale = True
                u = self._zero
            else:
                if not self._got:
                    self._late += 1
                self._stale = False
                u = self._u
            self._advance(u)
        self._publish_sample()

    # ------------------------------------------------------------------ status

    def _publish_status(self) -> None:
        now = time.monotonic()
        span = max(now - self._t_status, 1e-9)
        self._t_status = now
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        if self.twin is None:
            arr.status = [DiagnosticStatus(level=DiagnosticStatus.ERROR, name="amb_model: twin",
                                           message=f"not running: {self.error}",
                                           hardware_id="amb_model")]
            self._diag_pub.publish(arr)
            return
        rep = self.twin.report()
        hw = self.machine.name
        out = []
        for b in rep["bearings"]:
            level = (DiagnosticStatus.ERROR if b["touchdown"] or b["zone"] == "D" else
                     DiagnosticStatus.WARN if b["zone"] == "C" else DiagnosticStatus.OK)
            text = (f"touchdown, clearance use {b['clearance_use']:.2f}" if b["touchdown"] else
                    f"zone {b['zone']}, clearance use {b['clearance_use']:.3f}")
            out.append(DiagnosticStatus(level=level, name=f"amb_model: bearing {b['bearing']}",
                                        message=text, hardware_id=hw,
                                        values=[KeyValue(key=k, value=str(v))
                                                for k, v in b.items()]))
        steps = self._steps - self._steps_at_status
        self._steps_at_status = self._steps
        level = (DiagnosticStatus.ERROR if self._stale else
                 DiagnosticStatus.WARN if self._late or self._missing else DiagnosticStatus.OK)
        text = ("stale: no currents from the controller" if self._stale else
                f"late {self._late}, missing {self._missing}")
        values = {"late": self._late, "missing": self._missing, "stale": self._stale,
                  "sample": self._sample, "steps": self._steps, "t": rep["t"],
                  "speed": rep["speed"], "steps_per_s": steps / span, "mode": self.p["mode"]}
        out.append(DiagnosticStatus(level=level, name="amb_model: currents", message=text,
                                    hardware_id=hw,
                                    values=[KeyValue(key=k, value=str(v))
                                            for k, v in values.items()]))
        arr.status = out
        self._diag_pub.publish(arr)
        self._speed_pub.publish(Float64(data=float(rep["speed"])))

    def summary(self) -> str:
        return json.dumps({"late": self._late, "missing": self._missing, "steps": self._steps})


def main(args=None) -> None:
    run_node(ModelNode, args)


if __name__ == "__main__":
    main()
