"""ROS 2 node of the twin: adapts :class:`amb_model.twin.Twin` to topics, parameters and a
service. The physics is in the core; this module only moves numbers in and out.

Topics: publishes ``/amb/sensors`` (JointState, position = measured displacement [m]),
``/amb/speed`` (Float64, rad/s), ``/diagnostics``, ``/clock`` (lockstep, while it has a
reader); subscribes
``/amb/currents`` (JointState, effort = control current [A], stamp = sample answered)
and ``/amb/speed_command`` (Float64, rad/s). Service ``~/reset`` (std_srvs/Trigger).

Also subscribes ``/amb/recorder_ack`` (std_msgs/Header: frame_id = recorder name,
stamp = its newest stored sample; reliable, depth 100).

The protocol (handshake, lockstep waiting, ``on_missing_current``, validation of every
currents message, recorder flow control, realtime zero-order hold, every count) is
:class:`amb_model.lockstep.ModelProtocol`; this node forwards messages and the clock to
it and does what it answers. Stamps keep counting through ``~/reset`` (the physics
restarts, the handshake is done again).

Fault: a non-finite or runaway state (:attr:`amb_model.twin.Twin.fault`) stops the
publishing of samples (no made-up state goes out); /diagnostics keeps reporting the
fault as ERROR until ``~/reset``. At start the sampled loop of the machine's own
controller at this dt and input delay is checked (``amb_analysis.startup_check``);
an unstable verdict is a WARN (another controller may be connected).
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header
from std_srvs.srv import Trigger

from .diagnostics_cdr import Status, encode_diagnostic_array
from .joint_state_cdr import JointStateFrame
from .lockstep import POLICIES, TWIN_STATUS, ModelProtocol, stamp_ns
from .loop_publishers import LoopPublishers
from .machine import Machine
from .node_main import run_node
from .node_parameters import Limit, declare, refusal, usage
from .plausibility import log_plausibility
from .raw_joint_state import read_joint_state
from .realtime import DeadlineLoop, computation_delay, percentiles_us, realtime_budget, step_times
from .subscription_wait import SubscriptionWait
from .twin import ACTUATOR_LAWS, Twin

MODES = ("lockstep", "realtime")
# s between executor spins (services, parameters, speed commands; the answers and the
# recorder acks have wait sets of their own), in both modes: a spin_once costs 0.2-1 ms
# here. Not longer: a spin runs one callback, and right after a step the answer is often
# the ready one (measured under load with 0.1 s: a parameter service unanswered for 20 s)
SERVICE_PERIOD = 0.02
OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs levels
BUDGET_WINDOW = 1000  # the newest step times and round trips the realtime budget counts

# name: (default, description)
PARAMETERS = {
    "machine": ("", "machine description file (YAML, docs/machine_file.md)"),
    "mode": ("lockstep", "lockstep (the model is the clock) or realtime (absolute "
                         "deadlines on the monotonic clock, one sample of computation delay)"),
    "dt": (0.0, "sample period [s]; 0 = the machine file's twin.dt"),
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
    "on_missing_current": ("wait", "no answer within current_timeout: wait (lockstep: never "
                           "step without it), zero or hold (step on, counted)"),
    "recorders": (0, "lockstep: wait for this many recorders' acks on /amb/recorder_ack"),
    "recorder_window": (1000, "lockstep: samples a recorder may lag behind before the model "
                        "waits"),
    "min_subscribers": (1, "lockstep starts once /amb/sensors has this many subscribers"),
    "max_steps": (0, "stop stepping after this many samples (0 = run on)"),
    "status_period": (0.1, "wall period of /diagnostics and /amb/speed [s]"),
    "realtime_warmup": (0.5, "realtime: rotor time [s] stepped one answered sample at a time "
                        "before the deadlines start"),
}
LIVE = {"speed"}  # changed without rebuilding the twin

SPEED_MAX = 1e5  # rad/s (955 000 rpm: above the fastest AMB spindles, ~500 000 rpm)
# ranges and read-only flags, shown in each descriptor and checked on every set
# (amb_model.node_parameters); machine, mode and dt are fixed for the node's life (the
# controller's dt must stay equal to the model's)
LIMITS = {
    "machine": Limit(read_only=True),
    "mode": Limit(choices=MODES, read_only=True),
    "dt": Limit(0.0, 0.1, read_only=True),  # 0: the machine file's twin.dt
    "initial_offset": Limit(-0.1, 0.1, length=2),
    "speed": Limit(-SPEED_MAX, SPEED_MAX),
    "initial_speed": Limit(-SPEED_MAX, SPEED_MAX),
    "acceleration": Limit(0.0, 1e6),
    "speed_resolution": Limit(1e-3, 1e4),
    "actuator_law": Limit(choices=ACTUATOR_LAWS),
    "input_delay_steps": Limit(0, 1000, integer=True),
    "sensor_noise": Limit(0.0, 1e-3),
    "noise_seed": Limit(0, 2**31 - 1, integer=True),
    "current_timeout": Limit(1e-3, 3600.0),
    "on_missing_current": Limit(choices=POLICIES),
    "recorders": Limit(0, 16, integer=True),
    "recorder_window": Limit(1, 5000, integer=True),  # below the sensors writer depth
    "min_subscribers": Limit(0, 100, integer=True),
    "max_steps": Limit(0, 10**12, integer=True),
    "status_period": Limit(0.01, 60.0),
    "realtime_warmup": Limit(0.0, 60.0),
}


def _us(value: float | None) -> str:
    """A duration [µs] for a log line, or "not measured"."""
    return "not measured" if value is None else f"{value:.0f} us"


def _stamp(ns: int, out: Time) -> Time:
    out.sec, out.nanosec = divmod(ns, 1_000_000_000)
    return out


def sample_period(dt: float, machine: Machine, path: str) -> float:
    """The node's ``dt`` [s], or the machine file's ``twin.dt`` when it is 0."""
    if dt:
        return float(dt)
    if machine.twin.dt is None:
        raise ValueError(f"dt: 0 means the machine file's twin.dt, which {path} does not "
                         "give; set dt [s] or add twin: {dt: ...} to the machine file")
    return float(machine.twin.dt)


def startup_verdict(machine: Machine, dt: float, delay_steps: int, speeds: list[float],
                    search: bool = True) -> tuple[bool, str]:
    """(stable at every speed, sentence) of the machine's own sampled loop at ``dt`` [s]
    (amb_analysis, imported here only: that package depends on this one)."""
    from amb_analysis.startup_check import loop_verdict

    sentences, stable = [], True
    for w in dict.fromkeys(speeds):
        v = loop_verdict(machine, dt, delay_steps, speed=w, search=False)
        if not v.stable and search:
            v = loop_verdict(machine, dt, delay_steps, speed=w, search=True)
        stable &= v.stable
        sentences.append(v.sentence())
    return stable, "; ".join(sentences)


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
    if p["on_missing_current"] not in POLICIES:
        raise ValueError(f"on_missing_current: expected one of {POLICIES}, got "
                         f"{p['on_missing_current']!r}")
    for key in ("current_timeout", "status_period"):
        v = p[key]
        if (isinstance(v, bool) or not isinstance(v, (int, float))
                or not (math.isfinite(v) and v > 0)):
            raise ValueError(f"{key}: must be a number > 0 [s], got {v!r}")
    v = p["dt"]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
        raise ValueError(f"dt: must be a number > 0 [s] (0 = the machine file's twin.dt), "
                         f"got {v!r}")
    for key in ("input_delay_steps", "min_subscribers", "max_steps", "noise_seed", "recorders",
                "recorder_window"):
        v = p[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ValueError(f"{key}: must be an integer >= 0, got {v!r}")
    if p["recorder_window"] < 1:
        raise ValueError(f"recorder_window: must be an integer >= 1, got {p['recorder_window']}")
    off = list(p["initial_offset"]) if not isinstance(p["initial_offset"], (int, float)) \
        else [p["initial_offset"], 0.0]
    if len(off) != 2 or not all(math.isfinite(float(v)) for v in off):
        raise ValueError(f"initial_offset: expected [x, y] in m, got {p['initial_offset']!r}")
    if not p["machine"]:
        raise ValueError("machine: no machine file given (parameter 'machine')")
    machine = Machine.from_yaml(p["machine"])  # MachineError is a ValueError
    dt = sample_period(p["dt"], machine, p["machine"])
    nums = {}
    for key in ("speed", "initial_speed", "acceleration", "sensor_noise", "speed_resolution"):
        v = p[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"{key}: must be a number, got {v!r}")
        nums[key] = float(v)
    twin = Twin(machine, dt, speed=nums["initial_speed"], target_speed=nums["speed"],
                acceleration=nums["acceleration"], actuator_law=p["actuator_law"],
                input_delay_steps=p["input_delay_steps"] + computation_delay(p["mode"]),
                sensor_noise=nums["sensor_noise"],
                seed=p["noise_seed"], initial_offset=complex(float(off[0]), float(off[1])),
                speed_resolution=nums["speed_resolution"])
    return machine, twin


class ModelNode(Node):
    def __init__(self) -> None:
        super().__init__("amb_model")
        self.p, problems = declare(self, PARAMETERS, LIMITS)
        self.twin: Twin | None = None
        self.proto: ModelProtocol | None = None
        self.error = ""
        self._next_sample = 0  # stamps keep counting through reconfiguration
        # deep enough that a slow recorder of a lockstep run loses nothing (reliable); the
        # recorder window (recorder_window) must stay below it
        qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = self.create_publisher(JointState, "/amb/sensors", qos)
        self._clock_pub = self.create_publisher(Clock, "/clock", 10)
        self._clock_heard = False  # /clock has a subscriber (looked at every SERVICE_PERIOD)
        self._speed_pub = self.create_publisher(Float64, "/amb/speed", 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # realtime needs the newest answer only: a backlog taken one per tick would keep
        # every answer late for good (mode is read-only, so this holds for the node's life)
        answers = (QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
                   if self.p.get("mode") == "realtime" else qos)
        # taken serialized (amb_model.joint_state_cdr: the twin's own layout is read in
        # place, anything else by rclpy's deserializer)
        self._currents_sub = self.create_subscription(JointState, "/amb/currents",
                                                      self._on_currents, answers, raw=True)
        # the realtime loop waits for answers on their own wait set, not in the executor
        self._answers = SubscriptionWait(self._currents_sub, self.context)
        self._next_service = 0.0
        acks = self.create_subscription(
            Header, "/amb/recorder_ack", self._on_ack,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        # taken by the lockstep loop: each pass when recorders are waited for, else every
        # SERVICE_PERIOD
        self._acks = SubscriptionWait(acks, self.context)
        self.create_subscription(Float64, "/amb/speed_command", self._on_speed_command, 10)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self._loop: DeadlineLoop | None = None
        self._executor = None
        self._step_ns: list[int] = []
        self._speed_rejected = 0
        self._loop_publishers = LoopPublishers(self)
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
            self.twin, self.proto, self.error = None, None, str(exc)
            self.get_logger().error(f"refused: {exc}; idle until a valid configuration is set")
            return
        self._install(p, machine, twin)

    def _install(self, p: dict, machine: Machine, twin: Twin) -> None:
        if self.proto is not None:
            self._next_sample = self.proto.k + (1 if self.proto.out else 0)
        self.p, self.machine, self.twin, self.error = dict(p), machine, twin, ""
        log_plausibility(machine, self.get_logger().warn)
        names = twin.names
        self._names = names
        # the samples go out serialized, prebuilt (only the stamp and positions change);
        # answers in the same layout are read in place
        self._sample_frame = JointStateFrame(names, "position")
        self._answer_frame = JointStateFrame(names, "effort")
        self._clock_msg = Clock()
        self.proto = ModelProtocol(
            names, twin.dt, mode=p["mode"], on_missing_current=p["on_missing_current"],
            current_timeout=float(p["current_timeout"]), recorders=p["recorders"],
            recorder_window=p["recorder_window"],
            republish_period=min(0.1, float(p["current_timeout"])), max_steps=p["max_steps"],
            warmup=round(float(p["realtime_warmup"]) / twin.dt) if p["mode"] == "realtime"
            else 0,
            first_sample=self._next_sample)
        self._t_status = time.monotonic()
        self._steps_at_status = 0
        self._fault_logged = False
        self._loop = None
        if p["mode"] == "realtime":
            self._loop = self._deadline_loop(twin.dt)
            self._step_ns = step_times(twin)
        delay = (f"delay {p['input_delay_steps']} + 1 computation (realtime)"
                 if p["mode"] == "realtime" else f"delay {p['input_delay_steps']}")
        self.get_logger().info(
            f"machine {machine.name!r}, {p['mode']}, dt {twin.dt} s, axes {names}, "
            f"{p['actuator_law']} actuator, {delay}, on missing "
            f"current: {p['on_missing_current']}, recorders {p['recorders']}")
        if p["mode"] == "realtime":
            b = realtime_budget(twin.dt, self._step_ns, [])
            self.get_logger().info(
                f"realtime: a step takes {_us(b.get('step_p99_us'))} (p99) of the "
                f"{twin.dt * 1e6:.0f} us period; the round trip is measured once the "
                "controller answers")
        try:
            self._stable, self._verdict = startup_verdict(
                machine, twin.dt, twin.delay, [twin.speed, twin.target_speed])
        except (ValueError, np.linalg.LinAlgError) as exc:
            self._stable, self._verdict = False, f"sampled loop not checked: {exc}"
        log = self.get_logger().info if self._stable else self.get_logger().warn
        log(("" if self._stable else "the machine's own controller would diverge: ")
            + self._verdict)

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

    def _on_currents(self, cdr: bytes) -> None:
        """An answer, serialized (from the raw subscription, executor or wait set)."""
        if self.proto is None:
            return
        got = read_joint_state(cdr, self._answer_frame)
        if got is None:
            self.proto.reject("malformed")
        else:
            self.proto.on_currents(*got)

    def _on_ack(self, msg: Header) -> None:
        if self.proto is not None:
            self.proto.on_ack(msg.frame_id, stamp_ns(msg.stamp.sec, msg.stamp.nanosec))

    def _on_speed_command(self, msg: Float64) -> None:
        if self.twin is not None and math.isfinite(msg.data) and abs(msg.data) <= SPEED_MAX:
            self.twin.set_target_speed(msg.data)
        else:
            self._speed_rejected += 1
            self.get_logger().warn(f"speed command refused: {msg.data!r} rad/s (finite, within "
                                   f"+-{SPEED_MAX:g}, once configured)",
                                   throttle_duration_sec=5.0)

    def _on_reset(self, request, response):
        if self.twin is None:
            response.success, response.message = False, f"not configured: {self.error}"
            return response
        was = self.proto.fault_text
        self.twin.reset()
        self.proto.k += 1 if self.proto.out else 0  # a new state never reuses a stamp
        self.proto.reset_counts()
        if self._loop is not None:  # realtime: the deadlines start again at the handshake
            self._loop = self._deadline_loop(self.twin.dt)
        self._fault_logged = False
        response.success = True
        response.message = f"reset at sample {self.proto.k}" + (
            f" (cleared fault: {was})" if was else "")
        self.get_logger().info(response.message)
        return response

    # ------------------------------------------------------------------ stepping

    def _publish_sample(self) -> bool:
        """Publish sample k of the protocol; False (and a fault) if it is not finite."""
        y = self.twin.measure()
        if not np.isfinite(y).all():
            self._fault(f"non-finite measurement at sample {self.proto.k}")
            return False
        ns = self.proto.stamp
        self._pub.publish(self._sample_frame.pack(ns, y))
        if self._clock_heard and self.p["mode"] == "lockstep":  # a publish costs 20-100 us
            _stamp(ns, self._clock_msg.clock)
            self._clock_pub.publish(self._clock_msg)
        return True

    def _step(self, u: np.ndarray) -> None:
        self.twin.step(u)
        if self.twin.fault:
            self._fault(self.twin.fault)

    def _fault(self, text: str) -> None:
        if not self._stable:
            text += f" ({self._verdict})"
        self.proto.set_fault(text)
        if not self._fault_logged:
            self._fault_logged = True
            self.get_logger().error(f"FAULT: {text}; publishing stopped until ~/reset")

    def _lockstep_ready(self) -> bool:
        """The start condition (asked until the start): enough readers of the samples and a
        writer of the currents; /clock's readers are looked at too, for the first sample."""
        self._clock_heard = self._clock_pub.get_subscription_count() > 0
        return (self._pub.get_subscription_count() >= self.p["min_subscribers"]
                and self._currents_sub.get_publisher_count() > 0)

    def _deadline_loop(self, dt: float) -> DeadlineLoop:
        """The realtime loop: between deadlines it sleeps on the answers' own wait set
        (woken, and the answer taken, the moment it arrives) and polls it just before the
        deadline; the executor is not on this path (:meth:`_service`)."""
        return DeadlineLoop(dt, self._realtime_tick, self._poll_answers,
                            sleep=self._wait_answers)

    def _wait_answers(self, timeout: float) -> None:
        """Sleep up to ``timeout`` [s] for an answer and take one (the next call takes the
        next one, without sleeping)."""
        msg = self._answers.wait_one(timeout)
        if msg is not None:
            self._on_currents(msg)

    def _poll_answers(self, _timeout: float = 0.0) -> None:
        """Take an answer that has arrived (the deadline loop's poll: no waiting; realtime
        keeps only the newest answer, depth 1)."""
        self._wait_answers(0.0)

    def _service(self) -> None:
        """Realtime, right after a tick (the most time before the next deadline):
        /diagnostics when due, and one executor spin (services, parameters, speed
        commands) every SERVICE_PERIOD. A spin costs 0.2-1 ms here: at a dt below that, a
        tick with a spin misses its next deadline (an overrun, counted)."""
        self._maybe_status()
        self._spin_now_and_then()

    def _take_acks(self) -> None:
        for msg in self._acks.take_all():
            self._on_ack(msg)

    def _spin_now_and_then(self) -> None:
        """One executor spin when SERVICE_PERIOD has passed since the last, and in lockstep
        the recorder acks taken then (realtime never waits on recorders: there the
        executor takes them, and the slot after a tick stays as short as it can)."""
        now = time.monotonic()
        if now >= self._next_service:
            if self._loop is None:
                self._take_acks()
            self._executor.spin_once(timeout_sec=0.0)
            self._clock_heard = self._clock_pub.get_subscription_count() > 0
            self._next_service = now + SERVICE_PERIOD

    def run(self, executor) -> None:
        """The node's loop: lockstep as the protocol says, or the realtime deadline loop;
        /diagnostics at status_period in every state."""
        self._executor = executor
        while rclpy.ok():
            proto = self.proto
            if proto is not None and self._loop is not None:
                self._realtime_slice()
                continue
            if proto is None or self.p["mode"] != "lockstep":
                self._maybe_status()
                executor.spin_once(timeout_sec=0.05)
                continue
            self._lockstep_pass(executor, proto)  # with /diagnostics when due

    def _lockstep_pass(self, executor, proto: ModelProtocol) -> None:
        """One pass of the lockstep loop, one sample when the answers come: the protocol's
        actions follow one another (step with the answer, publish the next sample), then
        the housekeeping is done while the controller computes its answer (the recorder
        acks that have arrived, each pass when recorders are waited for, /diagnostics when
        due, an executor spin every SERVICE_PERIOD for services, parameters and speed
        commands), then the wait for the answer on its own wait set (taking one answer per
        pass, the next without sleeping: a model stepping without waiting,
        ``on_missing_current`` zero or hold with a silent controller, still hears a
        controller that comes back), or a spin when the protocol waits for something else
        (fault, done, the handshake, the recorders).
        The start condition (:meth:`_lockstep_ready`) is asked only before the start."""
        action, wait = "idle", 0.0
        for _ in range(3):  # at most step, publish, and what comes next
            action, wait = proto.next_action(proto.started or self._lockstep_ready())
            if action == "step":
                self._step(proto.take())
                continue
            if action in ("publish", "republish"):
                if self._publish_sample():
                    continue
                if action == "publish":
                    proto.out = False
                return
            break
        if proto.n_recorders:  # the flow control needs them now (else: with the spin)
            self._take_acks()
        self._maybe_status()
        self._spin_now_and_then()
        if action == "wait" and proto.started and proto.out:
            if not proto.answered:  # (the spin may have taken the answer: step it next)
                self._wait_answers(max(0.0, min(wait, float(self.p["status_period"]),
                                                self._next_service - time.monotonic())))
        elif action != "step":
            executor.spin_once(timeout_sec=min(wait, float(self.p["status_period"])))

    def _maybe_status(self) -> None:
        period = self.p["status_period"] if self.twin is not None else 0.5
        if not isinstance(period, (int, float)) or not period > 0:
            period = 0.5
        if time.monotonic() - self._t_status >= period:
            self._publish_status()

    def _realtime_slice(self) -> None:
        """One slice of the realtime loop: the handshake (publish the first sample until
        it is answered, :meth:`ModelProtocol.realtime_start`) and the warm-up (samples
        stepped one by one as their answers come), then the :class:`DeadlineLoop` anchored
        at the last answer (wait on the answers until just before each deadline, tick at
        it); in fault / done, spin."""
        proto, loop = self.proto, self._loop
        if proto.state == "fault" or proto.done:
            self._maybe_status()
            self._executor.spin_once(timeout_sec=0.05)
            return
        if not loop.started:
            self._maybe_status()
            action = proto.realtime_start(self._lockstep_ready())
            if action == "start":
                loop.start()
                return
            if action == "warm":
                self._step(proto.realtime_warm_take())
                if proto.state != "fault" and self._publish_sample():
                    proto.realtime_sent()
            elif action == "publish":
                self._publish_sample()
            self._spin_now_and_then()  # services and parameters during a long warm-up too
            self._wait_answers(0.005)
            return
        if loop.run_once() == "tick":
            self._service()

    def _realtime_tick(self, n: int) -> None:
        """Tick over the sample out and ``n - 1`` caught-up ticks, then publish the newest
        sample (DeadlineLoop's overrun policy)."""
        proto = self.proto
        for _ in range(n):
            if proto.state == "fault" or proto.done:
                return
            t = time.perf_counter_ns()
            self._step(proto.realtime_take())
            self._step_ns.append(time.perf_counter_ns() - t)  # the budget uses the run's
        if len(self._step_ns) > 4000:
            del self._step_ns[:2000]
        if proto.state != "fault" and self._publish_sample():
            proto.realtime_sent()

    # ------------------------------------------------------------------ status

    def _publish_status(self) -> None:
        now = time.monotonic()
        span = max(now - self._t_status, 1e-9)
        self._t_status = now
        stamp = self.get_clock().now().nanoseconds
        if self.twin is None:
            self._diag_pub.publish(encode_diagnostic_array(stamp, [Status(
                ERROR, TWIN_STATUS, f"not running: {self.error}", "amb_model",
                [("state", "idle"), ("fault", "")])]))
            return
        rep = self.twin.report()
        hw = self.machine.name
        out = []
        for b in rep["bearings"]:
            if "zone" in b:
                level = (ERROR if b["touchdown"] or b["zone"] == "D" else
                         WARN if b["zone"] == "C" else OK)
                text = (f"touchdown, clearance use {b['clearance_use']:.2f}" if b["touchdown"]
                        else f"zone {b['zone']}, clearance use {b['clearance_use']:.3f}")
            else:
                level = OK
                text = (f"no clearance given; peak displacement {b['displacement_m']:.3g} m, "
                        f"runaway bound {b['runaway_bound_m']:.3g} m")
            if self.proto.state == "fault":
                level = ERROR
                text = f"fault (last finite state: {text})"
            out.append(Status(level, f"amb_model: bearing {b['bearing']}", text, hw,
                              b.items()))
        proto = self.proto
        steps = proto.steps - self._steps_at_status
        self._steps_at_status = proto.steps
        level, text = proto.status()
        extra = "; ".join(self._loop_publishers.problems())
        if extra:
            level, text = ERROR, f"{extra}; {text}"
        if not self._stable:
            level = max(level, WARN)
            text += f"; {self._verdict}"
        values = {**proto.values(), "t": rep["t"], "speed": rep["speed"],
                  "steps_per_s": steps / span, "mode": self.p["mode"], "dt": self.twin.dt,
                  "speed_command_rejected": self._speed_rejected,
                  "loop_stable": self._stable, "loop": self._verdict, "publishers": extra,
                  "node": self.get_fully_qualified_name(), **self._realtime_values()}
        if self._loop is not None and self._loop.started:
            level, text = self._realtime_status(level, text, values)
        out.append(Status(level, TWIN_STATUS, text, hw, values.items()))
        # serialized (amb_model.diagnostics_cdr): a typed array costs 0.5-0.7 ms here
        self._diag_pub.publish(encode_diagnostic_array(stamp, out))
        self._speed_pub.publish(Float64(data=float(rep["speed"])))

    def _realtime_values(self) -> dict:
        """Realtime figures of the last status period: ticks, overruns, skipped and lost
        ticks, drift [ticks], tick lateness (p50/p99/max [us]), late-answer fraction, and
        whether dt can be held here (:func:`realtime_budget`)."""
        loop = self._loop
        if loop is None or not loop.started:
            return {}
        st = loop.stats
        late = percentiles_us(st.take_lateness())
        proto = self.proto
        ticks = max(proto.steps - proto.skipped - proto.warmed, 1)  # realtime ticks only
        budget = realtime_budget(self.twin.dt, self._step_ns[-BUDGET_WINDOW:],
                                 proto.round_trips[-BUDGET_WINDOW:])
        # no tick in the period (a fault, the end): no lateness keys rather than made-up 0s
        lateness = {f"lateness_{k}_us": v for k, v in late.items()}
        return {"ticks": st.ticks, "overruns": st.overruns, "lost_ticks": st.lost_ticks,
                "drift_ticks": round(loop.drift_ticks(), 3), **lateness,
                "late_fraction": proto.missing / ticks,
                "computation_delay": computation_delay("realtime"), **budget}

    def _realtime_status(self, level: int, text: str, v: dict) -> tuple[int, str]:
        """Add the realtime verdict to the status: WARN when dt cannot be held here
        (measured round trip) or ticks were lost."""
        p99 = v.get("lateness_p99_us")
        rt = (f"realtime: overruns {v['overruns']}, skipped {self.proto.skipped}, lost "
              f"{v['lost_ticks']}, drift {v['drift_ticks']:.2f} ticks, lateness p99 "
              + ("n/a (no tick this period)" if p99 is None else f"{p99:.0f} us")
              + f", late answers {100 * v['late_fraction']:.2f} %")
        if v["round_trip_measured"] and not v["realtime_holds"]:
            level = max(level, WARN)
            rt += (f"; dt {self.twin.dt:g} s cannot be held here (step p99 "
                   f"{_us(v.get('step_p99_us'))} + round trip p99 "
                   f"{v['round_trip_p99_us']:.0f} us; smallest dt that holds "
                   f"~{v['realtime_min_dt']:.2g} s)")
        if v["lost_ticks"]:
            level = max(level, WARN)
        return level, f"{text}; {rt}"

    def summary(self) -> str:
        """The run's counts as JSON (printed at stop)."""
        if self.proto is None:
            return json.dumps({"state": "idle", "error": self.error})
        v = self.proto.values()
        keys = ("state", "late", "missing", "rejected", "wrong_stamp", "unanswered_steps",
                "repeats", "skipped", "sample", "steps", "fault")
        return json.dumps({k: v[k] for k in keys} | {"rejected_by_reason": self.proto.rejected})

    def close(self) -> None:
        self._answers.close()
        self._acks.close()
        print(f"amb_model summary: {self.summary()}", flush=True)


def main(args=None) -> None:
    run_node(ModelNode, args, usage("amb_model.model_node", __doc__, PARAMETERS, LIMITS))


if __name__ == "__main__":
    main()
