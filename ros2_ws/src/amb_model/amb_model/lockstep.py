"""The twin's protocol in one place, both sides, no ROS: what the model node does with the
currents and recorder acknowledgements it hears and when it publishes, steps or waits
(:class:`ModelProtocol`), and how the controller node sorts the samples it hears
(:class:`SampleGate`). The nodes only forward messages and timers here; every count on
``/diagnostics`` comes from these classes. Times are wall seconds of the ``clock`` given
(``time.monotonic`` in the nodes, a fake one in the tests); stamps are integer
nanoseconds, sample ``k`` is stamped ``k dt``.

Lockstep (the model is the clock)::

    waiting_for_discovery -> handshake -> running <-> waiting_for_currents
                                 |          |   <-> waiting_for_recorders
                                 |          +-> fault (reset) / done (max_steps)
                                 +-> waiting_for_recorders (until the recorders ack)

* Handshake: the first sample is republished every ``republish_period`` until the
  controller answered it and ``recorders`` distinct recorders acknowledged it.
* Running: publish sample k, wait for the currents stamped k, step. Answers that do not
  fit are rejected with a reason: ``wrong_length`` (not one value per axis),
  ``unknown_names`` (names neither empty nor exactly the axes), ``non_finite``,
  ``wrong_stamp`` (a stamp never published), ``malformed`` (bytes that are no JointState:
  the nodes take their messages serialized). An answer to an earlier sample is ``late``
  (ignored); a second answer to a sample that was republished is a ``repeat`` (ignored,
  not a fault).
* No answer within ``current_timeout``: the sample is counted ``missing`` and
  ``on_missing_current`` decides. ``wait`` (default): never step without the answer;
  state waiting_for_currents (an ERROR on /diagnostics), sample k republished every
  ``republish_period`` so a controller that comes back can answer it. ``zero`` / ``hold``:
  step with zero current / the last accepted answer, each such step counted in
  ``unanswered_steps``; while the controller stays silent the model then waits at most
  ``dt`` per sample (about real time) until it is heard again.
* Recorders (``recorders`` > 0): a recorder acknowledges on ``/amb/recorder_ack``
  (std_msgs/Header, frame_id = its name, stamp = its newest stored sample, all earlier
  ones stored). Before sample k is published the model waits while a required
  recorder's newest ack is more than ``recorder_window`` samples behind k (state
  waiting_for_recorders, an ERROR after ``current_timeout``). The required recorders are
  the first ``recorders`` distinct names heard.

Realtime (ticks on absolute deadlines, :class:`amb_model.realtime.DeadlineLoop`, from
the handshake on: the first sample is republished until it is answered, then the
deadlines start): the tick over sample k steps with the answer to sample k if it arrived by
the deadline; the twin's input delay line then applies it one tick later (the computation
delay, :data:`amb_model.realtime.COMPUTATION_DELAY`). An answer to any other sample is
``late``: counted and never applied. A tick without its answer is ``missing`` and holds
the last answer (zero-order hold); after ``current_timeout`` without any answer the tick
steps with zero (``wait`` and ``zero``: a realtime loop cannot wait) or the last answer
(``hold``), counted ``unanswered_steps``. Ticks caught up after an overrun (their sample
never went out) hold the current too and count ``skipped``. Realtime never waits on
recorders. Round trips (sample out to its answer accepted) are kept for the status.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["POLICIES", "REASONS", "STATES", "TWIN_STATUS", "check_vector", "ModelProtocol",
           "SampleGate", "stamp_ns"]

POLICIES = ("wait", "zero", "hold")
REASONS = ("wrong_length", "unknown_names", "non_finite", "wrong_stamp", "malformed")
STATES = ("waiting_for_discovery", "handshake", "warm_up", "running",
          "waiting_for_currents", "waiting_for_recorders", "fault", "done")
OK, WARN, ERROR = 0, 1, 2
TWIN_STATUS = "amb_model: twin"  # the model's loop status on /diagnostics


def stamp_ns(sec: int, nanosec: int) -> int:
    """A ROS stamp as integer nanoseconds."""
    return int(sec) * 1_000_000_000 + int(nanosec)


def check_vector(names: Sequence[str], values: Sequence[float], axes: list[str],
                 out: np.ndarray) -> str:
    """Check one message's per-axis vector against the axes; "" and the values written to
    ``out`` in ``axes`` order, or the reason it is refused (``wrong_length``,
    ``unknown_names``, ``non_finite``); ``out`` is then unchanged."""
    n = len(axes)
    if len(values) != n:
        return "wrong_length"
    if names and list(names) != axes:
        if len(names) != n or set(names) != set(axes):
            return "unknown_names"
        order = {a: i for i, a in enumerate(names)}
        values = [values[order[a]] for a in axes]
    # a few floats: plain Python is cheaper than numpy here (this runs every sample)
    if not all(map(math.isfinite, values)):
        return "non_finite"
    out[:] = values
    return ""


class _Refusals:
    """The messages refused, counted by reason in ``rejected`` (both sides of the loop)."""

    rejected: dict[str, int]

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def reject(self, reason: str) -> str:
        """Count a message refused before it could be read (``malformed``); returns the
        reason."""
        self.rejected[reason] += 1
        return reason


class ModelProtocol(_Refusals):
    """The model side. ``names`` the axes, ``dt`` [s] the sample period, ``mode``
    lockstep | realtime, ``on_missing_current`` wait | zero | hold, ``current_timeout``
    [s], ``recorders`` (int >= 0), ``recorder_window`` [samples], ``republish_period``
    [s], ``max_steps`` (0 = run on), ``first_sample`` the index of the first sample out
    (stamps keep counting through reconfiguration), ``warmup`` [samples] realtime only:
    answered round trips stepped one by one before the deadlines start."""

    def __init__(self, names: Sequence[str], dt: float, *, mode: str = "lockstep",
                 on_missing_current: str = "wait", current_timeout: float = 0.2,
                 recorders: int = 0, recorder_window: int = 1000,
                 republish_period: float = 0.1, max_steps: int = 0, first_sample: int = 0,
                 warmup: int = 0, clock: Callable[[], float] = time.monotonic) -> None:
        if mode not in ("lockstep", "realtime"):
            raise ValueError(f"mode: expected lockstep or realtime, got {mode!r}")
        if on_missing_current not in POLICIES:
            raise ValueError(
                f"on_missing_current: expected one of {POLICIES}, got {on_missing_current!r}")
        for key, v in (("recorders", recorders), ("recorder_window", recorder_window),
                       ("max_steps", max_steps), ("first_sample", first_sample),
                       ("warmup", warmup)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{key}: must be an integer >= 0, got {v!r}")
        if recorder_window < 1:
            raise ValueError(f"recorder_window: must be an integer >= 1, got {recorder_window}")
        for key, v in (("dt", dt), ("current_timeout", current_timeout),
                       ("republish_period", republish_period)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{key}: must be a number > 0 [s], got {v!r}")
        self.names = list(names)
        self.n = len(self.names)
        self.dt = float(dt)
        self.dt_ns = round(self.dt * 1e9)
        if self.dt_ns < 1:
            raise ValueError(f"dt: must be at least 1 ns (stamps are in ns), got {dt!r}")
        self.mode = mode
        self.policy = on_missing_current
        self.timeout = float(current_timeout)
        self.n_recorders = int(recorders)
        self.window = int(recorder_window)
        self.republish_period = float(republish_period)
        self.max_steps = int(max_steps)
        self.warmup = int(warmup)
        self.clock = clock
        self.acks: dict[str, int] = {}  # recorder name -> newest acknowledged sample index
        self.required: list[str] = []  # the first n_recorders names heard
        self.k = int(first_sample)  # index of the sample now (or next) out
        self._buf = np.zeros(self.n)
        self.reset_counts()

    # ------------------------------------------------------------------ bookkeeping

    def reset_counts(self) -> None:
        """Counts, answer and run state back to the start (the physics restarts): the
        next lockstep sample goes through the handshake again. Stamps keep counting."""
        self.state = "waiting_for_discovery"
        self.late = self.missing = self.repeats = self.unanswered_steps = 0
        self.skipped = 0  # realtime ticks caught up without their sample going out
        self.warmed = 0  # realtime: warm-up samples stepped one by one (answered each)
        self.round_trips: list[float] = []  # [s] sample out -> answer accepted (recent)
        self.rejected = dict.fromkeys(REASONS, 0)
        self.steps = 0
        self.acks_heard = 0
        self.fault_text = ""
        self.u = np.zeros(self.n)  # answer accepted for the sample out
        self.u_last = np.zeros(self.n)  # last accepted answer (hold)
        self.zero = np.zeros(self.n)
        self.out = False  # the sample k has been published
        self.answered = False
        self._fresh = False  # the answer held is the controller's (not a policy's)
        self.started = False  # handshake done
        self.republished = False  # sample k went out more than once
        self._prev_republished = -1  # the previous sample, if it was republished
        self.t_out = self.t_republish = 0.0
        self.missing_counted = False
        self.stale = False  # zero/hold: silent controller, pace at dt
        self.t_heard: float | None = None  # wall time of the last answer heard (any stamp)
        self.t_answer: float | None = None  # wall time of the last accepted answer
        self.blocked_by = ""  # recorder being waited for
        self.t_blocked = 0.0
        self.k_blocked = 0

    @property
    def stamp(self) -> int:
        """Stamp [ns] of sample k."""
        return self.k * self.dt_ns

    @property
    def done(self) -> bool:
        return self.max_steps > 0 and self.steps >= self.max_steps

    # ------------------------------------------------------------------ what arrives

    def on_currents(self, stamp: int, names: Sequence[str], values: Sequence[float]) -> str:
        """A currents message; returns its fate: ``accepted``, ``late``, ``repeat`` or the
        rejection reason (``REASONS``)."""
        why = check_vector(names, values, self.names, self._buf)
        if why:
            self.rejected[why] += 1
            return why
        d, r = divmod(stamp - self.stamp, self.dt_ns) if self.dt_ns else (0, 1)
        if stamp < 0 or r != 0 or d > 0 or not self.out and d == 0:
            self.rejected["wrong_stamp"] += 1
            return "wrong_stamp"
        now = self.clock()
        self.t_heard = now
        if d == 0:
            if self.answered:
                self.repeats += 1
                return "repeat"
            self.u[:] = self._buf
            self.answered = self._fresh = True
            self.t_answer = now
            self.stale = False
            self.round_trips.append(now - self.t_out)
            if len(self.round_trips) > 20000:
                del self.round_trips[:10000]
            return "accepted"
        if d == -1 and self._prev_republished == self.k - 1:
            self.repeats += 1
            return "repeat"
        self.late += 1  # an answer to an earlier sample: never applied
        return "late"

    def on_ack(self, name: str, stamp: int) -> str:
        """A recorder acknowledgement: ``name``, stamp [ns] of its newest stored sample.
        Returns ``accepted`` or ``wrong_stamp`` (not on the sample grid / negative) or
        ``unknown_names`` (empty name)."""
        if not name:
            return "unknown_names"
        k, r = divmod(stamp, self.dt_ns)
        if stamp < 0 or r != 0:
            return "wrong_stamp"
        self.acks_heard += 1
        if name not in self.required and len(self.required) < self.n_recorders:
            self.required.append(name)
        self.acks[name] = max(k, self.acks.get(name, -1))
        return "accepted"

    def recorder_lag(self, k: int) -> tuple[str, int]:
        """The required recorder furthest behind sample ``k`` and by how many samples;
        ("", 0) when none is required. A required recorder not yet heard lags "?"."""
        if self.n_recorders == 0:
            return "", 0
        if len(self.required) < self.n_recorders:
            return "?", k + 1
        name = min(self.required, key=lambda n: self.acks[n])
        return name, k - self.acks[name]

    # ------------------------------------------------------------------ lockstep

    def next_action(self, discovered: bool) -> tuple[str, float]:
        """What the lockstep model does now: ``("publish", 0)`` (sample k, first time),
        ``("republish", 0)``, ``("step", 0)`` (step with :meth:`take`), ``("wait", s)``
        (spin for up to s seconds), ``("idle", s)`` (fault or done)."""
        if self.state == "fault" or self.done:
            if self.state != "fault":
                self.state = "done"
            return "idle", 0.05
        now = self.clock()
        if not self.started:
            return self._handshake(now, discovered)
        if not self.out:
            name, lag = self.recorder_lag(self.k)
            if lag > self.window:
                if self.state != "waiting_for_recorders":
                    self.state, self.t_blocked, self.k_blocked = "waiting_for_recorders", now, \
                        self.k
                self.blocked_by = name
                return "wait", 0.01
            self.blocked_by = ""
            self._sent(now)
            self.state = "running"
            return "publish", 0.0
        if self.answered:
            return "step", 0.0
        waited = now - self.t_out
        if self.stale:  # zero/hold and silent: about real time until heard again
            if waited < self.dt:
                return "wait", self.dt - waited
            self.missing += 1
            self.stale = self.t_heard is None or self.t_heard < self.t_out
            return self._unanswered()
        if waited < self.timeout:
            return "wait", self.timeout - waited
        if not self.missing_counted:
            self.missing += 1
            self.missing_counted = True
        if self.policy != "wait":
            self.stale = self.t_heard is None or self.t_heard < self.t_out
            return self._unanswered()
        self.state = "waiting_for_currents"
        if now - self.t_republish >= self.republish_period:
            self.t_republish = now
            self.republished = True
            return "republish", 0.0
        return "wait", self.republish_period - (now - self.t_republish)

    def _handshake(self, now: float, discovered: bool) -> tuple[str, float]:
        if not discovered and not self.out:
            self.state = "waiting_for_discovery"
            return "wait", 0.01
        if not self.out:
            self._sent(now)
            self.state = "handshake"
            return "publish", 0.0
        name, lag = self.recorder_lag(self.k)
        if self.answered and lag <= 0:
            self.started = True
            return "step", 0.0
        if self.answered:
            self.state, self.blocked_by = "waiting_for_recorders", name
            if not self.t_blocked:
                self.t_blocked, self.k_blocked = now, self.k
        if now - self.t_republish >= self.republish_period:
            self.t_republish = now
            self.republished = True
            return "republish", 0.0
        return "wait", self.republish_period - (now - self.t_republish)

    def _sent(self, now: float) -> None:
        self.out, self.answered, self.missing_counted = True, False, False
        self.republished = False
        self.t_out = self.t_republish = now

    def _unanswered(self) -> tuple[str, float]:
        self.u[:] = self.zero if self.policy in ("wait", "zero") else self.u_last
        self.unanswered_steps += 1
        self.answered, self._fresh = True, False
        self.state = "running"
        return "step", 0.0

    def take(self) -> np.ndarray:
        """The currents to step sample k with (lockstep, after ``("step", 0)``); moves on
        to sample k + 1. The array is reused."""
        if self._fresh:
            self.u_last[:] = self.u
            self._fresh = False
        self._prev_republished = self.k if self.republished else -1
        self.k += 1
        self.steps += 1
        self.out = self.answered = False
        self.t_blocked = 0.0
        return self.u

    # ------------------------------------------------------------------ realtime

    def realtime_start(self, discovered: bool) -> str:
        """Realtime start, a handshake like lockstep's (a falling rotor before any
        controller is heard is not a test of it), then ``warmup`` samples stepped one by
        one, each with its answer: ``"wait"`` (spin: not discovered yet, or sample k out
        and not answered), ``"publish"`` (publish sample k: the first time, and again
        every ``republish_period``), ``"warm"`` (its answer is in and the warm-up is not
        over: step with :meth:`realtime_warm_take`, then publish the next sample),
        ``"start"`` (its answer is in: anchor the deadlines now; the first tick steps with
        that answer).

        Why a warm-up: the first answers of freshly started processes come late (first
        calls, caches, DDS buffers: measured here 2-3 ms for the first tens of samples),
        and a rotor on magnetic bearings leaves its clearance within tens of ms without
        current. The twin's input delay already holds the computation delay, so each
        warm-up sample is exactly the sample a punctual realtime tick would step; only the
        wall clock does not run yet. A controller silent for ``current_timeout`` during
        the warm-up ends it: ``"start"``, and the ticks count what is missing."""
        if self.state == "waiting_for_discovery" and not discovered:
            return "wait"
        now = self.clock()
        if not self.out:
            self._sent(now)
            self.state = "handshake"
            return "publish"
        if not self.answered and self.state == "warm_up" and now - self.t_out > self.timeout:
            # the controller went silent during the warm-up: the clock starts without it
            # (the ticks then count it missing and unanswered, as a realtime loop must)
            self.state = "running"
            self.round_trips.clear()
            return "start"
        if self.answered:
            if self.warmed < self.warmup:
                self.warmed += 1
                self.state = "warm_up"
                return "warm"
            self.state = "running"
            self.round_trips.clear()  # the warm-up's are not the realtime loop's
            return "start"
        if now - self.t_republish >= self.republish_period:
            self.t_republish = now
            self.republished = True
            return "publish"
        return "wait"

    def realtime_warm_take(self) -> np.ndarray:
        """A warm-up step (``realtime_start`` said ``"warm"``): the answer to sample k,
        then on to sample k + 1, still warming up."""
        u = self.realtime_take()
        self.state = "warm_up"
        return u

    def realtime_sent(self) -> None:
        """Realtime: sample k has been published."""
        self._sent(self.clock())

    def realtime_take(self) -> np.ndarray:
        """Realtime tick over sample k: the answer to sample k if it arrived, else the
        held current (counts missing / unanswered_steps / skipped), then on to sample
        k + 1. The array is reused."""
        now = self.clock()
        if not self.out:  # caught up after an overrun: the DAC holds its output
            self.skipped += 1
        elif self.answered:
            self.state = "running"
            self.u_last[:] = self.u
        elif self.t_answer is not None and now - self.t_answer <= self.timeout:
            self.missing += 1  # this sample's answer is not in: hold the last one
            self.state = "running"
            self.u[:] = self.u_last
        else:
            self.missing += 1
            self.unanswered_steps += 1
            self.state = "waiting_for_currents"
            self.u[:] = self.u_last if self.policy == "hold" else self.zero
        self.k += 1
        self.steps += 1
        self.out = self.answered = False
        return self.u

    # ------------------------------------------------------------------ fault and status

    def set_fault(self, text: str) -> None:
        """The physics failed (non-finite or runaway state): stop publishing."""
        self.state, self.fault_text = "fault", text

    def status(self) -> tuple[int, str]:
        """(level 0/1/2, message) of the protocol alone."""
        now = self.clock()
        at = f"sample {self.k} (t = {self.k * self.dt:.6g} s)"
        counts = self.count_text()
        if self.state == "fault":
            return ERROR, f"fault: {self.fault_text}; publishing stopped, ~/reset recovers"
        if self.state == "waiting_for_currents":
            return ERROR, (f"waiting for currents since {at}, {now - self.t_out:.1f} s; "
                           + counts)
        if self.state == "waiting_for_recorders":
            since = now - self.t_blocked
            text = (f"waiting for recorder {self.blocked_by} since sample {self.k_blocked} "
                    f"(t = {self.k_blocked * self.dt:.6g} s), {since:.1f} s; {counts}")
            return (ERROR if since > self.timeout else WARN), text
        if self.state == "waiting_for_discovery":
            return WARN, "waiting for discovery"
        if self.state == "handshake":
            since = now - self.t_out
            return (ERROR if since > self.timeout else WARN), \
                f"handshake: {at} out for {since:.1f} s, waiting for its answer; {counts}"
        if self.state == "warm_up":
            since = now - self.t_out
            return (ERROR if since > self.timeout else WARN), (
                f"warm-up: {self.warmed} of {self.warmup} samples stepped one by one before "
                f"the realtime clock starts, {at} out for {since:.1f} s; {counts}")
        if self.state == "done":
            level = WARN if self.unanswered_steps or self.rejected_total else OK
            return level, f"done: {self.steps} steps; {counts}"
        level = (WARN if self.late or self.missing or self.rejected_total or self.unanswered_steps
                 else OK)
        return level, f"{self.state}: {counts}"

    def count_text(self) -> str:
        rej = ", ".join(f"{k} {v}" for k, v in self.rejected.items() if v)
        return (f"late {self.late}, missing {self.missing}, unanswered_steps "
                f"{self.unanswered_steps}, rejected {self.rejected_total}"
                + (f" ({rej})" if rej else ""))

    def values(self) -> dict:
        """The keys of the diagnostic status (see docs)."""
        return {"state": self.state, "late": self.late, "missing": self.missing,
                "rejected": self.rejected_total,
                **{f"rejected_{k}": v for k, v in self.rejected.items()},
                "wrong_stamp": self.rejected["wrong_stamp"], "repeats": self.repeats,
                "unanswered_steps": self.unanswered_steps, "sample": self.k,
                "steps": self.steps, "fault": self.fault_text,
                "stale": self.state == "waiting_for_currents" or self.stale,
                "skipped": self.skipped, "warmup_samples": self.warmed,
                "on_missing_current": self.policy, "recorders": self.n_recorders,
                "recorder_lag": self.recorder_lag(self.k)[1]}


class SampleGate(_Refusals):
    """The controller side: sorts each sample heard. ``axes`` the names, ``dt`` [s] the
    controller's own period. A sample is ``new`` (step the laws), a ``repeat`` of the
    one answered last (answer it again, do not step), or refused with a reason:
    ``wrong_length``, ``unknown_names``, ``non_finite``, ``stale_stamp`` (a stamp before
    the last one answered), ``malformed`` (bytes that are no JointState). A refused
    sample is answered with nothing. After :meth:`forget` (start, watchdog) any stamp is
    new. The spacing of consecutive new stamps is checked against dt: a whole multiple of
    dt is a gap (``gaps`` counts the samples a realtime model caught up without sending
    them), any other spacing counts in ``dt_mismatch``. (A model at a whole multiple of
    dt looks like one that skips: the controller node compares the dt the model reports
    on /diagnostics.)"""

    REASONS = ("wrong_length", "unknown_names", "non_finite", "stale_stamp", "malformed")

    def __init__(self, axes: Sequence[str], dt: float) -> None:
        self.axes = list(axes)
        self.dt_ns = round(float(dt) * 1e9)
        self.y = np.zeros(len(self.axes))
        self.rejected = dict.fromkeys(self.REASONS, 0)
        self.samples = self.repeats = self.dt_mismatch = 0
        self.gaps = 0  # samples a realtime model stepped without sending (overruns)
        self.last: int | None = None
        self.spacing_ns: int | None = None  # spacing of the last two new stamps
        self.mismatch_ns: int | None = None  # the last spacing that differed from dt

    def forget(self) -> None:
        self.last = None

    def check(self, stamp: int, names: Sequence[str], values: Sequence[float]) -> str:
        """``new`` (the values are in :attr:`y`), ``repeat`` or the reason."""
        why = check_vector(names, values, self.axes, self.y)
        if why:
            self.rejected[why] += 1
            return why
        if self.last is not None:
            if stamp == self.last:
                self.repeats += 1
                return "repeat"
            if stamp < self.last:
                self.rejected["stale_stamp"] += 1
                return "stale_stamp"
            self.spacing_ns = stamp - self.last
            m, r = divmod(self.spacing_ns, self.dt_ns) if self.dt_ns else (0, 1)
            if r == 0 and m > 1:  # a realtime model caught up a stall
                self.gaps += m - 1
            elif self.spacing_ns != self.dt_ns:  # off the sample grid
                self.dt_mismatch += 1
                self.mismatch_ns = self.spacing_ns

        self.last = stamp
        self.samples += 1
        return "new"
