"""Realtime stepping on absolute deadlines (pure: no ROS; the model node drives it).

Tick k falls due at the deadline ``t_k = t_0 + k dt`` of one monotonic clock [ns], never
after a relative sleep, so the sample clock cannot drift from the wall clock. Between
deadlines the loop sleeps (``time.sleep``) until ``busy`` before the deadline (0.3 ms, at
most a quarter of dt), then polls the executor with ``spin(0)`` until the deadline: what
arrived meanwhile (the controller's answer) is taken then. Measured here: ``time.sleep``
overshoots by about 0.1 ms (p99 0.2 ms), an executor's ``spin_once(timeout)`` by 0.3 ms
(p99 2 ms), so the loop never sleeps in the executor.

The computation delay: a digital controller's answer to sample k cannot act before the
next tick. The realtime model therefore applies the current computed from sample k at
tick k + 1 (one sample of delay, :data:`COMPUTATION_DELAY`); the startup check and
``amb_analysis.sampled_loop.discrete_eigenvalues(..., mode="realtime")`` include it.

Overruns (the loop woke after one or more further deadlines had passed, e.g. a VM stall):
the physics does not stop when the computer does, so the missed ticks are stepped too,
back to back, with the current held (the DAC keeps its output: zero-order hold), and only
the newest sample is published (``skipped`` counts the samples never sent). The sample
clock therefore equals the wall clock to within one tick after any stall. A stall beyond
``max_catch_up`` ticks is not caught up: the clock is re-anchored at the present
deadline, the ticks lost are counted in ``lost_ticks`` and the sample clock then lags by
exactly that many ticks (``drift_ticks``).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["COMPUTATION_DELAY", "DeadlineLoop", "TickStats", "computation_delay",
           "percentiles_us", "realtime_budget", "sleep_lateness", "step_times"]

COMPUTATION_DELAY = {"lockstep": 0, "realtime": 1}  # samples between a sample and its current


def computation_delay(mode: str) -> int:
    """Samples between sample k and the tick its answer acts at: 0 in lockstep (the model
    waits for it), 1 in realtime."""
    try:
        return COMPUTATION_DELAY[mode]
    except KeyError:
        raise ValueError(f"mode: expected one of {tuple(COMPUTATION_DELAY)}, got {mode!r}") \
            from None


def percentiles_us(samples_ns, qs=(50, 99), scale: float = 1e-3) -> dict[str, float]:
    """``{"p50": ..., "p99": ..., "max": ...}`` of durations [ns] in µs (empty: {});
    ``scale`` converts the samples to µs (1e6 for seconds). The percentiles are numpy's
    (linear interpolation between order statistics), from one sort: ``np.percentile``
    costs 0.15 ms a call here, which the realtime status cannot spare."""
    a = np.array(samples_ns, dtype=float)
    n = len(a)
    if n == 0:
        return {}
    a.sort()
    a *= scale
    out = {}
    for q in qs:
        pos = q / 100 * (n - 1)
        lo = int(pos)
        hi = min(lo + 1, n - 1)
        out[f"p{q}"] = float(a[lo] + (pos - lo) * (a[hi] - a[lo]))
    out["max"] = float(a[-1])
    return out


def sleep_lateness(dt: float, n: int, *, clock: Callable[[], int] = time.perf_counter_ns,
                   sleep: Callable[[float], None] = time.sleep) -> list[int]:
    """How late [ns] a thread sleeping to ``n`` absolute deadlines ``dt`` [s] apart wakes
    (``sleep`` [s] until each deadline of ``clock`` [ns]; a deadline already past is not
    slept for, and its lateness counted as it is): this host's own timing floor, without
    ROS. A realtime twin's cycle waits on four such wake-ups (a DDS receive thread and the
    node's thread in each process), so it cannot be more punctual than this."""
    step = round(float(dt) * 1e9)
    if step < 1 or n < 0:
        raise ValueError(f"sleep_lateness: dt must be >= 1 ns and n >= 0, got {dt!r}, {n!r}")
    t0 = clock()
    out = []
    for k in range(1, n + 1):
        deadline = t0 + k * step
        wait = deadline - clock()
        if wait > 0:
            sleep(wait * 1e-9)
        out.append(clock() - deadline)
    return out


def step_times(twin, n: int = 300) -> list[int]:
    """Wall time [ns] of ``n`` steps of a copy of ``twin`` (an :class:`amb_model.twin.Twin`;
    zero current, the same actuator law): what one realtime tick costs the model here."""
    probe = copy.deepcopy(twin)
    u = np.zeros(len(twin.names))
    out = []
    for _ in range(n):
        t = time.perf_counter_ns()
        probe.step(u)
        probe.measure()
        out.append(time.perf_counter_ns() - t)
        if probe.fault:
            probe.reset()
    return out


def realtime_budget(dt: float, step_ns: list[int], round_trip_s: list[float]) -> dict:
    """Whether ``dt`` [s] can be held here: a tick costs a step, and the controller's
    answer must be back before the next deadline. The smallest dt that holds is taken as
    1.25 (p99 step + p99 round trip); without a measured round trip only the step counts
    (``round_trip_measured`` False)."""
    st = percentiles_us(step_ns)
    rt = percentiles_us(round_trip_s, scale=1e6)
    need_us = st.get("p99", 0.0) + rt.get("p99", 0.0)
    min_dt = 1.25 * need_us * 1e-6
    out = {"realtime_holds": bool(st) and min_dt <= dt, "realtime_min_dt": min_dt,
           "round_trip_measured": bool(rt)}
    # only what was measured: no made-up number for what was not
    if st:
        out["step_p99_us"] = st["p99"]
    if rt:
        out["round_trip_p50_us"], out["round_trip_p99_us"] = rt["p50"], rt["p99"]
    return out


@dataclass
class TickStats:
    """Counts of the deadline loop. ``ticks``: deadlines served; ``overruns``: wake-ups
    that found more than one deadline past; ``skipped``: ticks stepped without their
    sample going out (caught up); ``lost_ticks``: ticks neither stepped nor sent (a stall
    beyond ``max_catch_up``); ``lateness_ns``: per wake-up, how long after its deadline
    the tick ran (the last ``window`` of them)."""

    ticks: int = 0
    overruns: int = 0
    skipped: int = 0
    lost_ticks: int = 0
    window: int = 20000

    def __post_init__(self) -> None:
        self.lateness_ns: list[int] = []

    def record(self, late_ns: int) -> None:
        self.lateness_ns.append(late_ns)
        if len(self.lateness_ns) > self.window:
            del self.lateness_ns[: len(self.lateness_ns) - self.window]

    def take_lateness(self) -> list[int]:
        """The lateness samples since the last call (and forget them)."""
        out, self.lateness_ns = self.lateness_ns, []
        return out


class DeadlineLoop:
    """The realtime loop of one model. ``dt`` [s]; ``tick(n)`` steps n samples and
    publishes the newest (n > 1 after an overrun); ``spin(0)`` processes what has
    arrived; ``clock`` monotonic [ns]; ``sleep(s)``; ``busy`` [s] before a deadline is
    polled instead of slept (at most dt / 4); ``max_catch_up`` [ticks] (0: 1 s worth);
    ``max_sleep`` [s] the longest single sleep.

    :meth:`start` anchors tick 0 at now (the caller has just published sample 0);
    :meth:`run_once` then does one slice of the loop and returns what it did."""

    def __init__(self, dt: float, tick: Callable[[int], None],
                 spin: Callable[[float], None], *,
                 clock: Callable[[], int] = time.monotonic_ns, busy: float = 3e-4,
                 max_catch_up: int = 0, sleep: Callable[[float], None] = time.sleep,
                 max_sleep: float = 0.01) -> None:
        self.dt_ns = round(float(dt) * 1e9)
        if self.dt_ns < 1:
            raise ValueError(f"dt: must be at least 1 ns, got {dt!r}")
        self.tick, self.spin, self.clock, self.sleep = tick, spin, clock, sleep
        self.max_sleep_ns = round(max_sleep * 1e9)  # the caller's status stays timely
        # polling costs a core: never more than a quarter of the period
        self.busy_ns = max(0, min(round(busy * 1e9), self.dt_ns // 4))
        self.max_catch_up = int(max_catch_up) or max(1, round(1e9 / self.dt_ns))
        self.stats = TickStats()
        self.t0: int | None = None
        self.t_last = 0  # monotonic [ns] of the last tick
        self.k = 0  # ticks accounted for since the anchor (stepped or lost)
        self._anchor0: int | None = None  # the first anchor (drift is measured from it)

    def start(self, now: int | None = None) -> None:
        self.t0 = self.clock() if now is None else now
        self._anchor0 = self.t0 if self._anchor0 is None else self._anchor0
        self.t_last = self.t0
        self.k = 0

    @property
    def started(self) -> bool:
        return self.t0 is not None

    def next_deadline(self) -> int:
        """Monotonic time [ns] of the next tick."""
        return self.t0 + (self.k + 1) * self.dt_ns

    def drift_ticks(self, now: int | None = None) -> float:
        """Wall-clock ticks from the first start to ``now`` (default: the last tick) minus
        the samples stepped: within [0, 1) at each tick while the loop keeps time; each
        lost tick adds one."""
        now = self.t_last if now is None else now
        stepped = self.stats.ticks + self.stats.skipped
        return (now - self._anchor0) / self.dt_ns - stepped

    def run_once(self) -> str:
        """``"sleep"`` (before the busy window, at most ``max_sleep``), ``"poll"``
        (``spin(0)`` inside it) or ``"tick"`` (stepped the ticks due)."""
        now = self.clock()
        wait = self.next_deadline() - now
        if wait > self.busy_ns:
            self.sleep(min(wait - self.busy_ns, self.max_sleep_ns) * 1e-9)
            return "sleep"
        if wait > 0:
            self.spin(0.0)
            return "poll"
        due = (now - self.t0) // self.dt_ns - self.k  # >= 1
        self.stats.record(now - self.next_deadline())
        if due > self.max_catch_up:  # too long a stall: re-anchor at the present deadline
            lost = due - 1
            self.stats.lost_ticks += lost
            self.t0 += lost * self.dt_ns
            due = 1
        if due > 1:
            self.stats.overruns += 1
            self.stats.skipped += due - 1
        self.stats.ticks += 1
        self.k += due
        self.t_last = now
        self.tick(int(due))
        return "tick"
