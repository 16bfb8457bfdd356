"""ROS 2 node of the AMB controller: adapts :class:`amb_controller.channel.ControllerBank`.

Subscribes ``/amb/sensors`` (JointState, position = measured displacement [m]) and answers
every sample on ``/amb/currents`` (JointState, effort = control current [A], header = the
sample answered). ``~/enable`` (std_srvs/SetBool) levitates or drops. Parameters:
``machine`` (the controller, amplifier, sensor-gain and clearance sections are read from
it), ``dt`` (loop period the laws are discretised at [s]; 0 = the machine file's
``twin.dt``), ``method`` (tustin | zoh), ``gain_scale`` (live), ``enabled``,
``watchdog_timeout`` [s]: no sensor sample for that long resets the laws, sends zero
current once (stamped as the last answer, which a model ignores as a repeat) and reports
ERROR on ``/diagnostics`` until samples return (``watchdog_trips`` counts the trips);
``allow_unstable``: run a law whose sampled loop at dt is unstable (refused otherwise).
A bad value is refused with its reason and the node keeps what it had.

Every sample is sorted by :class:`amb_model.lockstep.SampleGate`: malformed, non-finite
or stale samples never reach the laws and get no answer (counted by reason); a repeated
stamp gets the same answer again; the spacing of the stamps is checked against dt.
The laws clamp their output to the bearing's ``max_current``.
"""

from __future__ import annotations

import math
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from amb_model.diagnostics_cdr import Status, encode_diagnostic_array
from amb_model.joint_state_cdr import JointStateFrame
from amb_model.lockstep import TWIN_STATUS, SampleGate
from amb_model.loop_publishers import LoopPublishers
from amb_model.machine import Machine
from amb_model.node_main import run_node
from amb_model.node_parameters import Limit, declare, refusal, usage
from amb_model.plausibility import log_plausibility
from amb_model.raw_joint_state import read_joint_state
from amb_model.subscription_wait import SubscriptionWait
from amb_model.twin import controller_laws, controller_settings, runaway_bounds

from .channel import ControllerBank, watchdog_expired
from .discrete import METHODS

OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs levels, sent as bytes([level])

PARAMETERS = {
    "machine": ("", "machine description file (YAML, docs/machine_file.md)"),
    "dt": (0.0, "loop period the laws are discretised at [s] (the model's dt); 0 = the "
                "machine file's twin.dt"),
    "method": ("tustin", "discretisation of controller + amplifier: tustin or zoh"),
    "gain_scale": (1.0, "factor on every law's output (live)"),
    "enabled": (True, "levitate at start"),
    "watchdog_timeout": (0.5, "no sensor data for this long gives zero current [s]"),
    "status_period": (0.2, "wall period of /diagnostics [s]"),
    "allow_unstable": (False, "run a law whose sampled loop at dt is unstable"),
}
# s between executor spins while samples flow (status timer, watchdog, services,
# parameters; the samples and /diagnostics have wait sets of their own): a spin_once costs
# 0.2-1 ms here. Not longer: a spin runs one callback, and right after an answer the next
# sample is often the ready one (measured under load with 0.1 s: the parameter service
# unanswered for 20 s)
SERVICE_PERIOD = 0.02
IDLE_AFTER = 0.05  # s without a sample before the loop leaves the waiting to the executor
LIVE = {"gain_scale", "enabled", "watchdog_timeout", "status_period"}
# ranges and read-only flags (amb_model.node_parameters): the machine and dt are fixed for
# the node's life (dt must stay equal to the model's); a gain_scale above 10 is a typo
LIMITS = {
    "machine": Limit(read_only=True),
    "dt": Limit(0.0, 0.1, read_only=True),  # 0: the machine file's twin.dt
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


def law_verdict(machine: Machine, dt: float, method: str):
    """Start-up verdict of the machine's own sampled loop at ``dt`` [s], the answer in the
    same sample (no input delay), at standstill (amb_analysis, imported here only: that
    package depends on this one)."""
    from amb_analysis.startup_check import loop_verdict

    v = loop_verdict(machine, dt, 0, method, speed=0.0, search=False)
    return v if v.stable else loop_verdict(machine, dt, 0, method, speed=0.0, search=True)


def realtime_verdict(machine: Machine, dt: float, method: str):
    """The same loop as :func:`law_verdict` with the realtime model's computation delay
    (the answer to sample k acts at tick k + 1), at standstill, without the dt search."""
    from amb_analysis.startup_check import loop_verdict
    from amb_model.realtime import computation_delay

    return loop_verdict(machine, dt, computation_delay("realtime"), method, speed=0.0,
                        search=False)


def build_bank(p: dict) -> tuple[ControllerBank, Machine, object]:
    """Validate the parameters and build the laws; ValueError names the bad parameter or,
    for a law whose sampled loop is unstable at dt, the dt, the growing mode and the
    largest stable dt found. Returns the bank, the machine and the verdict
    (:class:`amb_analysis.startup_check.LoopVerdict`)."""
    check_live(p)
    v = p["dt"]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
        raise ValueError(f"dt: must be a number > 0 [s] (0 = the machine file's twin.dt), "
                         f"got {v!r}")
    if p["method"] not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {p['method']!r}")
    if not isinstance(p["allow_unstable"], bool):
        raise ValueError(f"allow_unstable: must be true or false, got {p['allow_unstable']!r}")
    if not p["machine"]:
        raise ValueError("machine: no machine file given (parameter 'machine')")
    machine = Machine.from_yaml(p["machine"])
    if not machine.magnetic_bearings:
        raise ValueError(f"machine: {p['machine']} has no magnetic bearings")
    dt = float(v) if v else machine.twin.dt
    if dt is None:
        raise ValueError(f"dt: 0 means the machine file's twin.dt, which {p['machine']} does "
                         "not give; set dt [s] or add twin: {dt: ...} to the machine file")
    bank = ControllerBank(controller_settings(machine), dt, method=p["method"],
                          gain_scale=float(p["gain_scale"]), enabled=p["enabled"],
                          laws=controller_laws(machine))
    verdict = law_verdict(machine, dt, p["method"])
    if not verdict.stable and not p["allow_unstable"]:
        raise ValueError(f"refused: {verdict.sentence()}; set allow_unstable:=true to run it "
                         "anyway")
    return bank, machine, verdict


class ControllerNode(Node):
    def __init__(self) -> None:
        super().__init__("amb_controller")
        p, problems = declare(self, PARAMETERS, LIMITS)
        self.p = p
        self.bank: ControllerBank | None = None
        self.error = ""
        self._last_sample: float | None = None
        self._tripped = False
        self.watchdog_trips = 0  # times the watchdog tripped since start
        try:
            if problems:
                raise ValueError(problems[0])
            self._install(p, *build_bank(p))
        except ValueError as exc:
            self.error = str(exc)
            self.get_logger().error(f"refused: {exc}; idle until a valid configuration is set "
                                    "(machine and dt only at start)")
        # deep enough that a slow recorder of a lockstep run loses nothing (reliable)
        qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = self.create_publisher(JointState, "/amb/currents", qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # the model's own dt (a model at a multiple of ours looks like one that skips)
        self._model_dt: float | None = None
        diags = self.create_subscription(DiagnosticArray, "/diagnostics",
                                         self._on_diagnostics, 10)
        self._diags = SubscriptionWait(diags, self.context)  # taken every SERVICE_PERIOD
        # taken serialized (amb_model.joint_state_cdr: the model's own layout is read in
        # place, anything else by rclpy's deserializer)
        self._samples = self.create_subscription(JointState, "/amb/sensors",
                                                 self._on_sample_msg, qos, raw=True)
        self._fast = SubscriptionWait(self._samples, self.context)
        self._newest_only = False  # the model runs realtime (its /diagnostics say so)
        self.superseded = 0  # realtime samples dropped unanswered for a newer one
        self._t_taken: float | None = None  # monotonic [s] of the last samples taken
        self.create_service(SetBool, "~/enable", self._on_enable)
        self._loop_publishers = LoopPublishers(self)
        self._timer = self.create_timer(self._period(), self._on_timer)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _period(self) -> float:
        """Timer period [s]: status at status_period, the watchdog checked at half its
        timeout."""
        try:
            return float(min(self.p["status_period"], self.p["watchdog_timeout"] / 2))
        except TypeError:
            return 0.1

    def _retime(self) -> None:
        """Apply a changed status_period / watchdog_timeout to the timer."""
        if self._timer.timer_period_ns != round(self._period() * 1e9):
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(self._period(), self._on_timer)

    def _install(self, p: dict, bank: ControllerBank, machine: Machine, verdict) -> None:
        self.p, self.bank, self.error = dict(p), bank, ""
        log_plausibility(machine, self.get_logger().warn)
        self._names = bank.names
        # samples in the model's layout are read in place; the answers go out serialized,
        # prebuilt (only the stamp and currents change)
        self._sample_frame = JointStateFrame(bank.names, "position")
        self._answer_frame = JointStateFrame(bank.names, "effort")
        self._answer: bytes | None = None  # the last answer sent (repeated as it was)
        self.gate = SampleGate(bank.names, bank.dt)
        self._verdict, self._stable = verdict.sentence(), verdict.stable
        nb = len(machine.magnetic_bearings)
        self._bearings = [b.name for b in machine.magnetic_bearings]
        self._clearance = np.array([b.clearance if b.clearance is not None else np.inf
                                    for b in machine.magnetic_bearings])
        self._bound = runaway_bounds(machine)
        self._limit = np.array([lim or np.inf for b in machine.magnetic_bearings
                                for lim in b.axis_max_current])
        self._peak = np.zeros(nb)  # max |y| per bearing since the last status [m]
        self._saturated = 0  # samples with a current at the limit since the last status
        self._saturated_total = 0
        self._mismatch_seen = 0
        self._answered_stamp: int | None = None
        self.get_logger().info(f"axes {bank.names}, dt {bank.dt} s, {bank.method}, "
                               f"gain_scale {bank.gain_scale}, enabled {bank.enabled}; "
                               f"{self._verdict}")
        if not verdict.stable:
            self.get_logger().warn(f"allow_unstable: running a law that diverges: "
                                   f"{self._verdict}")
        else:  # against a realtime model the answer acts one sample later
            rt = realtime_verdict(machine, bank.dt, bank.method)
            if not rt.stable:
                self.get_logger().warn(f"against a realtime model (one sample of computation "
                                       f"delay): {rt.sentence()}")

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
                self._install(new, *build_bank(new))
        except ValueError as exc:
            self.get_logger().warn(f"parameters refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self._retime()  # every accepted change is applied: the timer too
        return SetParametersResult(successful=True)

    def run(self, executor) -> None:
        """The node's loop. While samples flow they are waited for on their own wait set
        (:class:`SubscriptionWait`: a few µs per poll against a few hundred for an
        executor's ``spin_once`` here) and answered at once, one per pass in lockstep (the
        next pass takes the next without sleeping), the newest of all that are in against
        a realtime model; the executor is spun right after an answer (or after
        ``SERVICE_PERIOD`` without one) when the status and watchdog timer is due, and once
        every ``SERVICE_PERIOD`` for services and parameters, with the model's
        /diagnostics (its mode and dt) taken then too. With no sample for ``IDLE_AFTER``,
        the loop leaves the waiting to the executor, which wakes on a sample too."""
        next_service = 0.0
        while rclpy.ok():
            now = time.monotonic()
            flowing = self._t_taken is not None and now - self._t_taken < IDLE_AFTER
            if not flowing:  # idle: the executor waits on everything, samples too
                executor.spin_once(timeout_sec=IDLE_AFTER)
                next_service = time.monotonic() + SERVICE_PERIOD
                continue
            left = self._timer.time_until_next_call()  # [ns] of the node's clock
            wait = SERVICE_PERIOD if left is None else min(SERVICE_PERIOD, left * 1e-9)
            msg = self._fast.wait_one(wait)
            if msg is not None:
                self._take([msg, *self._fast.take_all()] if self._newest_only else [msg])
            # right after an answer (the most time before the next sample), or when a
            # period passed without one, or when the status and watchdog timer is due (on
            # its own clock: with use_sim_time it is not the monotonic one)
            now = time.monotonic()
            if now >= next_service or self._timer_due():
                for arr in self._diags.take_all():  # the model's mode and dt, a few µs
                    self._on_diagnostics(arr)
                executor.spin_once(timeout_sec=0.0)
                next_service = now + SERVICE_PERIOD

    def _timer_due(self) -> bool:
        """The status and watchdog timer is due (a spin runs it)."""
        left = self._timer.time_until_next_call()
        return left is not None and left <= 0

    def close(self) -> None:
        self._fast.close()
        self._diags.close()

    def _on_sample_msg(self, msg: bytes) -> None:
        """A sample taken by the executor: with whatever else has arrived behind it."""
        self._take([msg, *self._fast.take_all()])

    def _take(self, msgs: list) -> None:
        """Answer the samples taken, oldest first; against a realtime model only the
        newest of them (the model has moved on from the older ones: a backlog answered in
        order would make every answer late for good), the others counted as superseded.
        Lockstep answers each (one is out at a time; a burst of bad ones is counted)."""
        self._t_taken = time.monotonic()
        if self._newest_only and len(msgs) > 1:
            self.superseded += len(msgs) - 1
            msgs = msgs[-1:]
        for msg in msgs:
            self._on_sample(msg)

    def _on_sample(self, cdr: bytes) -> None:
        """A sample, serialized (from the raw subscription, wait set or executor)."""
        bank = self.bank
        if bank is None:
            return
        got = read_joint_state(cdr, self._sample_frame)
        fate = self.gate.reject("malformed") if got is None else self.gate.check(*got)
        if fate == "repeat":  # a repeated sample (lockstep start, a waiting model): same answer
            if self._answer is not None:
                self._pub.publish(self._answer)
            self._last_sample = time.monotonic()
            return
        if fate != "new":
            return  # refused (counted by reason): answered with nothing
        self._last_sample = time.monotonic()
        self._tripped = False
        y = self.gate.y
        u = bank.step(y)
        if not np.isfinite(u).all():  # cannot happen with finite laws; never send it
            self.gate.rejected["non_finite"] += 1
            return
        self._answered_stamp = self.gate.last
        self._answer = self._answer_frame.pack(self.gate.last, u)
        self._pub.publish(self._answer)
        # the bookkeeping after the answer is out (the model waits for it)
        np.maximum(self._peak, np.hypot(y[0::2], y[1::2]), out=self._peak)
        if (np.abs(u) >= self._limit).any():
            self._saturated += 1
            self._saturated_total += 1

    def _on_diagnostics(self, arr: DiagnosticArray) -> None:
        for st in arr.status:
            if st.name != TWIN_STATUS:
                continue
            values = {kv.key: kv.value for kv in st.values}
            try:
                v = float(values.get("dt", "nan"))
                self._model_dt = v if math.isfinite(v) and v > 0 else None
            except ValueError:
                self._model_dt = None
            realtime = values.get("mode") == "realtime"
            if realtime != self._newest_only:
                self._newest_only = realtime
                self.get_logger().info("the model runs realtime: answering the newest sample "
                                       "only" if realtime else "the model runs lockstep: "
                                       "answering every sample")
            return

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
            self.watchdog_trips += 1
            self.gate.forget()  # a new model may start from stamp 0
            # stamped as the last answer (a model has that answer and ignores this one as a
            # repeat; a recorder keeps the first): a stamp of its own would name a sample
            self._answer = self._answer_frame.pack(self._answered_stamp or 0,
                                                   self.bank.zero())
            self._pub.publish(self._answer)
            self.get_logger().error(
                f"watchdog: no sensor data for {self.p['watchdog_timeout']} s, zero current")
        self._publish_status()

    def _problems(self) -> list[tuple[int, str]]:
        """(level, sentence) of everything wrong with the signals seen since the last
        status, worst first."""
        E, W = ERROR, WARN
        out = []
        if self._tripped:
            out.append((E, f"watchdog: no sensor data for {self.p['watchdog_timeout']} s, "
                           "zero current"))
        for name, r, c, bd in zip(self._bearings, self._peak, self._clearance, self._bound,
                                  strict=True):
            if r > c:
                out.append((E, f"bearing {name} beyond its clearance: |y| {r:.3g} m > "
                               f"{c:.3g} m"))
            elif r > bd:
                out.append((E, f"bearing {name}: |y| {r:.3g} m beyond the runaway bound "
                               f"{bd:.3g} m (no clearance given)"))
        g = self.gate
        if self._model_dt is not None and not math.isclose(self._model_dt, self.bank.dt,
                                                           rel_tol=1e-9):
            out.append((E, f"dt mismatch: the model reports dt {self._model_dt:.6g} s on "
                           f"/diagnostics, this controller runs at dt {self.bank.dt:.6g} s"))
        if g.dt_mismatch > self._mismatch_seen:
            out.append((E, f"dt mismatch: samples spaced {g.mismatch_ns * 1e-9:.6g} s, this "
                           f"controller runs at dt {self.bank.dt:.6g} s ({g.dt_mismatch} "
                           "spacings differ)"))
        self._mismatch_seen = g.dt_mismatch
        out += [(E, text) for text in self._loop_publishers.problems()]
        if g.rejected_total:
            rej = ", ".join(f"{k} {v}" for k, v in g.rejected.items() if v)
            out.append((W, f"rejected {g.rejected_total} samples ({rej}), answered nothing"))
        if self._saturated:
            out.append((W, f"saturated: current at the limit in {self._saturated} samples"))
        if not self.bank.enabled:
            out.append((W, "disabled: zero control current"))
        if not self._stable:
            out.append((W, f"allow_unstable: {self._verdict}"))
        return sorted(out, key=lambda e: -e[0])

    def _publish_status(self) -> None:
        """/diagnostics, serialized (amb_model.diagnostics_cdr): it goes out right after an
        answer, and building the typed array would cost most of the time before the next
        sample at 1 kHz."""
        if self.bank is None:
            level, message, values = ERROR, f"not running: {self.error}", [("state", "refused")]
        else:
            problems = self._problems()
            if problems:
                level = problems[0][0]
                message = "; ".join(text for _, text in problems)
            elif self._last_sample is None:
                level, message = OK, "waiting for sensor data"
            else:
                level, message = OK, "levitating"
            g = self.gate
            values = [
                ("state", "watchdog" if self._tripped else "running"
                 if self._last_sample is not None else "waiting"),
                ("enabled", self.bank.enabled), ("gain_scale", self.bank.gain_scale),
                ("samples", g.samples), ("repeats", g.repeats), ("tripped", self._tripped),
                ("watchdog_trips", self.watchdog_trips),
                ("rejected", g.rejected_total),
                *((f"rejected_{k}", v) for k, v in g.rejected.items()),
                ("dt", self.bank.dt), ("dt_mismatch", g.dt_mismatch), ("gaps", g.gaps),
                ("superseded", self.superseded), ("newest_only", self._newest_only),
                ("saturated_samples", self._saturated_total),
                *((f"peak_{n}_m", float(r)) for n, r in zip(self._bearings, self._peak,
                                                             strict=True)),
                ("loop", self._verdict),
                # the periods the timer runs at (an accepted change is applied), [s]
                ("status_period", self.p["status_period"]),
                ("timer_period", self._timer.timer_period_ns * 1e-9)]
            self._peak[:] = 0.0
            self._saturated = 0
        status = Status(level, "amb_controller", message, "amb_controller", values)
        self._diag_pub.publish(encode_diagnostic_array(self.get_clock().now().nanoseconds,
                                                       [status]))


def main(args=None) -> None:
    run_node(ControllerNode, args,
             usage("amb_controller.controller_node", __doc__, PARAMETERS, LIMITS))


if __name__ == "__main__":
    main()
