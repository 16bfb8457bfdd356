"""The realtime deadline loop (amb_model.realtime) on a fake clock, alone and driving the
twin's protocol, the twin and the controller bank exactly as the model node does: absolute
deadlines (no drift however late each wake-up), every overrun counted and caught up, a
stall beyond the catch-up bound counted as lost ticks, and the current held at each tick
the newest answer that arrived before its deadline, one sample late (the computation
delay), against an offline loop written from that rule."""

from __future__ import annotations

import heapq
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from amb_analysis.sampled_loop import SampledLoop, discrete_eigenvalues
from amb_analysis.simulate import make_pair, simulate
from amb_model.lockstep import ModelProtocol
from amb_model.machine import Machine
from amb_model.realtime import (
    DeadlineLoop,
    computation_delay,
    percentiles_us,
    realtime_budget,
    sleep_lateness,
    step_times,
)
from amb_model.twin import Twin

REPO = Path(__file__).resolve().parents[2]
RIG = Machine.from_yaml(REPO / "tests" / "integration" / "twin_machine.yaml")  # stable at DT
DT = 1e-4
DT_NS = 100_000


class World:
    """Fake monotonic time [ns] and a queue of messages with arrival times. ``sleep(t)``
    lets t plus the oversleep pass (delivering nothing); ``spin(t)`` delivers the next
    arrival within t (and moves the clock to it), ``spin(0)`` what is due or lets 1 µs
    pass. ``stall_at``: wake-up number -> extra ns (a stalled host)."""

    def __init__(self, oversleep=lambda: 0) -> None:
        self.t = 10**12
        self.queue: list[tuple[int, int, object]] = []
        self.n = 0
        self.oversleep = oversleep
        self.stall_at: dict[int, int] = {}  # wake-up number -> extra ns (a VM stall)
        self.wakeups = 0

    def clock(self) -> int:
        return self.t

    def send(self, at: int, handler) -> None:
        self.n += 1
        heapq.heappush(self.queue, (at, self.n, handler))

    def sleep(self, seconds: float) -> None:
        """A sleep: time passes (plus the oversleep), nothing is delivered."""
        self.wakeups += 1
        self.t += round(seconds * 1e9) + self.oversleep()
        self.t += self.stall_at.pop(self.wakeups, 0)

    def spin(self, timeout: float) -> None:
        self.wakeups += 1
        end = self.t + round(timeout * 1e9)
        if self.queue and self.queue[0][0] <= end:
            at, _, handler = heapq.heappop(self.queue)
            self.t = max(self.t, at)
            handler()
        else:
            self.t = end + (self.oversleep() if timeout > 0 else 1000)
        self.t += self.stall_at.pop(self.wakeups, 0)


def loop_alone(world: World, **kw) -> tuple[DeadlineLoop, list[int]]:
    ticks: list[int] = []
    loop = DeadlineLoop(DT, ticks.append, world.spin, clock=world.clock, sleep=world.sleep,
                        **kw)
    loop.start()
    return loop, ticks


def test_deadlines_are_absolute_so_oversleeping_never_drifts():
    rng = np.random.default_rng(1)
    world = World(oversleep=lambda: int(rng.integers(0, 250_000)))  # up to 2.5 dt late
    loop, ticks = loop_alone(world, busy=5e-5)
    while loop.stats.ticks < 5000:
        if loop.run_once() == "tick":  # at every tick, not only at the end
            assert 0.0 <= loop.drift_ticks() < 1.0
    st = loop.stats
    assert sum(ticks) == st.ticks + st.skipped  # every sample stepped exactly once
    assert st.overruns == sum(n > 1 for n in ticks) > 0  # each overrun counted
    assert st.skipped == sum(n - 1 for n in ticks) and st.lost_ticks == 0
    late = np.array(st.lateness_ns)
    assert (late >= 0).all() and (late < 3 * DT_NS).all()


def test_a_prompt_loop_ticks_once_per_deadline_within_the_poll_step():
    world = World()
    loop, ticks = loop_alone(world)
    while loop.stats.ticks < 1000:
        loop.run_once()
    assert ticks == [1] * 1000 and loop.stats.overruns == 0
    assert max(loop.stats.lateness_ns) <= 1000  # the 1 µs poll step of the fake world
    assert percentiles_us(loop.stats.lateness_ns)["max"] <= 1.0


def test_a_stall_is_caught_up_and_one_beyond_the_bound_is_lost_and_counted():
    world = World()
    loop, ticks = loop_alone(world, max_catch_up=50)
    while loop.stats.ticks < 10:
        loop.run_once()
    world.t += 7 * DT_NS + DT_NS // 2  # a stall of 7.5 periods: 7 deadlines passed
    loop.run_once()
    assert ticks[-1] == 7 and loop.stats.overruns == 1 and loop.stats.skipped == 6
    assert 0.0 <= loop.drift_ticks() < 1.0
    world.t += 200 * DT_NS  # 200 deadlines, beyond max_catch_up: re-anchored
    loop.run_once()
    assert ticks[-1] == 1 and loop.stats.lost_ticks == 199
    assert 199.0 <= loop.drift_ticks() < 200.0  # the lag is exactly the lost ticks
    while loop.stats.ticks < 40:
        if loop.run_once() == "tick":
            assert ticks[-1] == 1 and 199.0 <= loop.drift_ticks() < 200.0


def test_bad_periods_and_modes_are_refused():
    with pytest.raises(ValueError, match="dt"):
        DeadlineLoop(0.0, print, print)
    with pytest.raises(ValueError, match="mode"):
        computation_delay("fast")
    assert computation_delay("lockstep") == 0 and computation_delay("realtime") == 1


# ---------------------------------------------------------------- the node's realtime path

def realtime_run(machine: Machine, latency_ns, n_ticks: int, stall: dict | None = None):
    """The model node's realtime path on the fake world: protocol, twin with the
    computation delay, deadline loop; the controller bank answers each published sample
    after ``latency_ns(k)``. Returns the published (stamp, y), the answers (k, u, arrival)
    and the loop."""
    world = World()
    if stall:
        world.stall_at.update(stall)
    twin, bank = make_pair(machine, DT, input_delay_steps=computation_delay("realtime"),
                           initial_offset=complex(0.0, -1e-4))
    proto = ModelProtocol(twin.names, DT, mode="realtime", current_timeout=1.0,
                          clock=lambda: world.t * 1e-9)
    published, answers = [], []

    def publish(sent: bool = True) -> None:
        y = twin.measure().copy()
        k = proto.k
        published.append((k, y))
        u = bank.step(y).copy()
        at = world.t + latency_ns(k)
        answers.append((k, u, at))
        world.send(at, lambda: proto.on_currents(k * DT_NS, twin.names, u))
        if sent:
            proto.realtime_sent()

    def tick(n: int) -> None:
        for _ in range(n):
            twin.step(proto.realtime_take())
        publish()

    loop = DeadlineLoop(DT, tick, world.spin, clock=world.clock, sleep=world.sleep)
    assert proto.realtime_start(True) == "publish"  # the handshake, as the node does it
    publish(sent=False)
    while proto.realtime_start(True) != "start":
        world.spin(1e-3)
    loop.start()
    while loop.stats.ticks < n_ticks:
        loop.run_once()
    return published, answers, loop, proto, twin


def test_prompt_answers_give_the_offline_loop_with_one_sample_of_delay_bit_for_bit():
    published, answers, loop, proto, _ = realtime_run(RIG, lambda k: 40_000, 2000)
    ref = simulate(RIG, DT, len(published) - 1, input_delay_steps=1,
                   initial_offset=complex(0.0, -1e-4))
    assert [k for k, _ in published] == list(range(len(published)))
    np.testing.assert_array_equal(np.array([y for _, y in published]), ref.positions)
    assert proto.missing == proto.late == proto.skipped == 0
    # every sample out was answered; the handshake's answer (sample 0) is not a round trip
    # of the realtime loop, and the last sample's answer is not in yet
    assert loop.stats.overruns == 0 and len(proto.round_trips) == len(published) - 2


def test_the_held_current_is_the_newest_answer_in_before_its_deadline():
    """Every 7th answer takes 1.3 dt (misses its tick), every 11th 2.6 dt: the reference
    holds the previous current at those ticks and never applies an answer that came late."""
    def latency(k):
        return 260_000 if k % 11 == 5 else 130_000 if k % 7 == 3 else 30_000

    published, answers, loop, proto, _ = realtime_run(RIG, latency, 1500)
    arrival = {k: at for k, _, at in answers}
    values = {k: u for k, u, _ in answers}
    t0 = loop._anchor0
    ref = Twin(RIG, DT, input_delay_steps=1, initial_offset=complex(0.0, -1e-4))
    held = np.zeros(len(ref.names))
    expect = [ref.measure().copy()]
    missed = 0
    for j in range(1, len(published)):  # the tick at deadline j steps sample j-1 -> j
        if arrival[j - 1] <= t0 + j * DT_NS:
            held = values[j - 1]
        else:
            missed += 1
        ref.step(held)
        expect.append(ref.measure().copy())
    np.testing.assert_array_equal(np.array([y for _, y in published]), np.array(expect))
    assert proto.missing == missed > 100 and proto.late == missed  # each came in late
    assert proto.unanswered_steps == 0


def test_a_stall_steps_the_physics_through_and_skips_only_the_samples_out():
    published, answers, loop, proto, twin = realtime_run(RIG, lambda k: 30_000, 600,
                                                         stall={900: 4 * DT_NS + 30_000})
    ks = [k for k, _ in published]
    gaps = [b - a for a, b in zip(ks, ks[1:], strict=False) if b - a != 1]
    assert gaps == [5] and proto.skipped == 4 == loop.stats.skipped
    assert loop.stats.overruns == 1 and twin.k == ks[-1]  # the physics kept wall time
    assert 0.0 <= loop.drift_ticks() < 1.0


def test_discrete_eigenvalues_in_realtime_mode_carry_the_computation_delay():
    lock = discrete_eigenvalues(RIG, 0.0, DT, delay_steps=1)
    rt = discrete_eigenvalues(RIG, 0.0, DT, mode="realtime")
    np.testing.assert_array_equal(np.sort_complex(rt), np.sort_complex(lock))
    # one more z per bearing (complex coordinates: x + jy) than without the delay
    assert len(rt) == len(SampledLoop(RIG, DT, 0).eigenvalues(0.0)) + len(RIG.magnetic_bearings)


def test_the_budget_says_whether_dt_holds_from_step_and_round_trip_percentiles():
    steps = [20_000] * 99 + [60_000]  # ns: p99 ~ 59.6 us
    rts = [3e-4] * 100  # s
    b = realtime_budget(1e-3, steps, rts)
    p99 = float(np.percentile(np.array(steps) * 1e-3, 99))
    assert b["step_p99_us"] == pytest.approx(p99, rel=1e-12)
    assert b["realtime_min_dt"] == pytest.approx(1.25 * (p99 + 300.0) * 1e-6, rel=1e-12)
    assert b["realtime_holds"] and b["round_trip_measured"]
    assert not realtime_budget(4e-4, steps, rts)["realtime_holds"]
    alone = realtime_budget(1e-4, steps, [])  # before the controller answers: the step only
    assert not alone["round_trip_measured"] and alone["realtime_holds"]
    assert "round_trip_p99_us" not in alone  # not measured: no number made up
    # nothing measured: no verdict that it holds
    assert realtime_budget(1e-3, [], []) == {"realtime_holds": False, "realtime_min_dt": 0.0,
                                             "round_trip_measured": False}
    assert alone["realtime_min_dt"] == pytest.approx(1.25 * p99 * 1e-6, rel=1e-12)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(0, 10**10), min_size=1, max_size=300),
       st.lists(st.floats(0, 100), min_size=1, max_size=4))
def test_percentiles_are_numpys_from_one_sort(samples, qs):
    got = percentiles_us(samples, qs=tuple(qs))
    a = np.array(samples, dtype=float) * 1e-3
    for q in qs:
        assert got[f"p{q}"] == pytest.approx(float(np.percentile(a, q)), rel=1e-12, abs=1e-9)
    assert got["max"] == a.max()
    seconds = [v * 1e-9 for v in samples]  # the round trips are in s
    assert percentiles_us(seconds, qs=(50,), scale=1e6)["p50"] == pytest.approx(
        float(np.percentile(a, 50)), rel=1e-12, abs=1e-9)
    assert percentiles_us([]) == {}


def test_sleep_lateness_is_measured_from_absolute_deadlines():
    """A fake clock whose sleeps overshoot by 70 µs, and one that overshoots by 2.57 ms:
    every wake-up is 70 µs late, the long one 2.57 ms; the two deadlines it slept through
    are not slept for and count as late as they are (1.57 and 0.57 ms)."""
    now = [1_000_000_000]
    calls = []

    def clock() -> int:
        return now[0]

    def sleep(s: float) -> None:
        calls.append(s)
        now[0] += round(s * 1e9) + (2_570_000 if len(calls) == 3 else 70_000)

    late = sleep_lateness(1e-3, 6, clock=clock, sleep=sleep)
    assert late == [70_000, 70_000, 2_570_000, 1_570_000, 570_000, 70_000]
    assert len(calls) == 4  # deadlines 4 and 5 had passed: no sleep for them
    assert calls[0] == pytest.approx(1e-3, abs=1e-12)
    assert calls[1] == pytest.approx(1e-3 - 70e-6, abs=1e-12)  # to the deadline, not dt
    with pytest.raises(ValueError):
        sleep_lateness(0.0, 5)


def test_step_times_leave_the_twin_alone():
    twin = Twin(RIG, DT, initial_offset=complex(0.0, -1e-4))
    y0 = twin.measure().copy()
    t = step_times(twin, 50)
    assert len(t) == 50 and min(t) > 0 and twin.k == 0
    np.testing.assert_array_equal(twin.measure(), y0)


def test_the_1khz_rig_is_as_damped_as_its_file_says():
    """examples/rig_1khz.yaml claims a least damping ratio of 0.24, 0.16 and 0.14 at 1 ms
    with 1, 2 and 3 samples of delay (the realtime one, and answers that miss their tick),
    and 0.37 at 0.2 ms with 1."""
    m = Machine.from_yaml(REPO / "examples" / "rig_1khz.yaml")
    for dt, extra, zeta in ((1e-3, 0, 0.24), (1e-3, 1, 0.16), (1e-3, 2, 0.14),
                            (2e-4, 0, 0.37)):
        s = discrete_eigenvalues(m, 0.0, dt, delay_steps=extra, mode="realtime")
        s = s[np.isfinite(s)]
        assert s.real.max() < 0
        osc = s[np.abs(s.imag) > 1.0]
        assert float((-osc.real / np.abs(osc)).min()) == pytest.approx(zeta, abs=0.005)


def test_the_sprung_soak_rig_is_as_damped_as_its_file_says():
    """examples/rig_1khz_sprung.yaml claims a least damping ratio of 0.21, 0.18, 0.20,
    0.17, 0.11 and 0.06 at 1 ms with 1, 2, 3, 5, 10 and 20 samples of delay, and stability
    without control (its supports outweigh the magnets' negative stiffness): the soak
    relies on both. The rig without the supports is unstable open loop."""
    m = Machine.from_yaml(REPO / "examples" / "rig_1khz_sprung.yaml")
    for delay, zeta in ((1, 0.21), (2, 0.177), (3, 0.203), (5, 0.171), (10, 0.109),
                        (20, 0.059)):
        s = discrete_eigenvalues(m, 0.0, 1e-3, delay_steps=delay - 1, mode="realtime")
        s = s[np.isfinite(s)]
        assert s.real.max() < 0
        osc = s[np.abs(s.imag) > 1.0]
        assert float((-osc.real / np.abs(osc)).min()) == pytest.approx(zeta, abs=0.005)
    from amb_model.plant import modal_plant

    def open_loop_growth(machine: Machine) -> float:
        """Largest Re s [1/s] of the rotor with the bearings' negative stiffness (the
        modal plant holds it) and no control current."""
        return float(np.linalg.eigvals(modal_plant(machine).A(0.0)).real.max())

    assert open_loop_growth(m) < 0
    bare = Machine.from_yaml(REPO / "examples" / "rig_1khz.yaml")
    assert open_loop_growth(bare) > 0
