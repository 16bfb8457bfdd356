"""The twin's protocol (amb_model.lockstep) driven with a fake clock: every state, every
count, every rejection reason, the missing-current policies and the recorder flow
control, without ROS."""

from __future__ import annotations

import math

import numpy as np
import pytest

from amb_model.lockstep import ModelProtocol, SampleGate, check_vector

AXES = ["A.x", "A.y", "B.x", "B.y"]
DT = 1e-4
DT_NS = 100_000


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def proto(**kw) -> tuple[ModelProtocol, Clock]:
    clock = Clock()
    return ModelProtocol(AXES, DT, clock=clock, **kw), clock


def start(p: ModelProtocol) -> None:
    """Through the handshake with a prompt answer."""
    assert p.next_action(True) == ("publish", 0.0)
    assert p.on_currents(p.stamp, [], [0.1, 0.2, 0.3, 0.4]) == "accepted"
    assert p.next_action(True) == ("step", 0.0)
    np.testing.assert_array_equal(p.take(), [0.1, 0.2, 0.3, 0.4])
    p.clock.t += 1e-3


def test_check_vector_reasons_and_reordering():
    out = np.zeros(4)
    assert check_vector([], [1, 2, 3], AXES, out) == "wrong_length"
    assert check_vector(["A.x", "A.y", "B.x", "C.y"], [1, 2, 3, 4], AXES, out) == "unknown_names"
    assert check_vector(["A.x", "A.y"], [1, 2, 3, 4], AXES, out) == "unknown_names"
    assert check_vector([], [1, math.nan, 3, 4], AXES, out) == "non_finite"
    assert check_vector([], [1, math.inf, 3, 4], AXES, out) == "non_finite"
    assert not out.any()  # refused messages leave the output alone
    assert check_vector(["B.y", "B.x", "A.y", "A.x"], [4, 3, 2, 1], AXES, out) == ""
    np.testing.assert_array_equal(out, [1, 2, 3, 4])
    assert check_vector(AXES, [5, 6, 7, 8], AXES, out) == ""
    np.testing.assert_array_equal(out, [5, 6, 7, 8])


def test_handshake_waits_for_discovery_then_republishes_until_answered():
    p, clock = proto()
    assert p.next_action(False) == ("wait", 0.01)
    assert p.state == "waiting_for_discovery"
    assert p.next_action(True) == ("publish", 0.0) and p.state == "handshake"
    action, wait = p.next_action(True)
    assert action == "wait" and wait == pytest.approx(0.1)
    clock.t += 0.11
    assert p.next_action(True) == ("republish", 0.0)
    # a controller answering with its own clock: a stamp never published
    assert p.on_currents(123_456_789, [], [0, 0, 0, 0]) == "wrong_stamp"
    clock.t += 0.15  # past current_timeout: the handshake is an ERROR, with the count
    level, text = p.status()
    assert level == 2 and "handshake: sample 0" in text and "wrong_stamp 1" in text
    assert p.on_currents(0, [], [1, 1, 1, 1]) == "accepted"
    assert p.next_action(True) == ("step", 0.0)
    p.take()
    assert p.k == 1 and p.steps == 1
    # the answers to the republished sample 0 still coming are repeats, not late
    assert p.on_currents(0, [], [1, 1, 1, 1]) == "repeat"
    assert p.late == 0 and p.repeats == 1


def test_lockstep_never_steps_without_the_answer_by_default():
    p, clock = proto(current_timeout=0.2)
    start(p)
    assert p.next_action(True) == ("publish", 0.0) and p.state == "running"
    assert p.next_action(True)[0] == "wait"
    clock.t += 0.25
    assert p.next_action(True) == ("republish", 0.0)
    assert p.state == "waiting_for_currents" and p.missing == 1
    for _ in range(50):  # minutes of silence: no step, one missing sample
        clock.t += 0.05
        assert p.next_action(True)[0] in ("wait", "republish")
    level, text = p.status()
    assert level == 2 and text.startswith("waiting for currents since sample 1 (t = 0.0001 s)")
    assert p.values()["stale"] is True
    assert p.steps == 1 and p.missing == 1 and p.unanswered_steps == 0
    assert p.on_currents(p.stamp, [], [2, 2, 2, 2]) == "accepted"
    assert p.next_action(True) == ("step", 0.0)
    np.testing.assert_array_equal(p.take(), [2, 2, 2, 2])
    assert p.next_action(True) == ("publish", 0.0) and p.state == "running"


@pytest.mark.parametrize("policy, expect", [("zero", [0, 0, 0, 0]),
                                            ("hold", [0.1, 0.2, 0.3, 0.4])])
def test_zero_and_hold_step_on_and_count_every_unanswered_step(policy, expect):
    p, clock = proto(current_timeout=0.2, on_missing_current=policy)
    start(p)
    assert p.next_action(True) == ("publish", 0.0)
    clock.t += 0.25
    assert p.next_action(True) == ("step", 0.0)
    np.testing.assert_array_equal(p.take(), expect)
    assert p.unanswered_steps == 1 and p.missing == 1
    # silent controller: about real time (dt per sample), each step counted
    for n in range(2, 6):
        assert p.next_action(True) == ("publish", 0.0)
        action, wait = p.next_action(True)
        assert action == "wait" and wait == pytest.approx(DT)
        clock.t += 1.01 * DT
        assert p.next_action(True) == ("step", 0.0)
        np.testing.assert_array_equal(p.take(), expect)
        assert p.unanswered_steps == n == p.missing
    # heard again: the full timeout again and normal steps
    assert p.next_action(True) == ("publish", 0.0)
    assert p.on_currents(p.stamp, [], [1, 1, 1, 1]) == "accepted"
    assert p.next_action(True) == ("step", 0.0)
    np.testing.assert_array_equal(p.take(), [1, 1, 1, 1])
    assert p.status()[0] == 1 and "unanswered_steps 5" in p.status()[1]


def test_every_bad_answer_is_rejected_with_its_reason_and_never_stepped():
    p, clock = proto()
    start(p)
    p.next_action(True)
    s = p.stamp
    assert p.on_currents(s, [], [math.nan, 0, 0, 0]) == "non_finite"
    assert p.on_currents(s, [], [1e300, -math.inf, 0, 0]) == "non_finite"
    assert p.on_currents(s, [], [0, 0, 0]) == "wrong_length"
    assert p.on_currents(s, ["a", "b", "c", "d"], [0, 0, 0, 0]) == "unknown_names"
    assert p.on_currents(s + DT_NS, [], [0, 0, 0, 0]) == "wrong_stamp"  # never published
    assert p.on_currents(s + 1, [], [0, 0, 0, 0]) == "wrong_stamp"  # off the grid
    assert p.on_currents(-DT_NS, [], [0, 0, 0, 0]) == "wrong_stamp"
    assert p.on_currents(0, [], [0, 0, 0, 0]) == "late"  # sample 0, not republished
    assert p.next_action(True)[0] == "wait"  # none of it counts as the answer
    assert p.rejected == {"wrong_length": 1, "unknown_names": 1, "non_finite": 2,
                          "wrong_stamp": 3, "malformed": 0}
    v = p.values()
    assert (v["rejected"], v["wrong_stamp"], v["late"]) == (7, 3, 1)
    assert "rejected 7 (wrong_length 1, unknown_names 1, non_finite 2, wrong_stamp 3)" \
        in p.status()[1]
    assert p.on_currents(s, AXES[::-1], [4, 3, 2, 1]) == "accepted"
    assert p.next_action(True) == ("step", 0.0)
    np.testing.assert_array_equal(p.take(), [1, 2, 3, 4])


def test_recorders_gate_the_start_and_the_window():
    p, clock = proto(recorders=2, recorder_window=3, current_timeout=0.2)
    assert p.next_action(True) == ("publish", 0.0)
    assert p.on_currents(0, [], [0, 0, 0, 0]) == "accepted"
    assert p.next_action(True)[0] in ("wait", "republish")
    assert p.state == "waiting_for_recorders"
    assert p.on_ack("bag", 0) == "accepted"
    assert p.next_action(True)[0] in ("wait", "republish")  # one of two
    assert p.on_ack("", 0) == "unknown_names" and p.on_ack("viewer", 5) == "wrong_stamp"
    assert p.on_ack("viewer", 0) == "accepted"
    assert p.next_action(True) == ("step", 0.0)
    p.take()
    for k in range(1, 4):  # the window lets 3 samples run ahead of the slowest ack
        assert p.next_action(True) == ("publish", 0.0), k
        p.on_currents(p.stamp, [], [0, 0, 0, 0])
        assert p.next_action(True) == ("step", 0.0)
        p.take()
    p.on_ack("bag", 3 * DT_NS)
    assert p.k == 4 and p.next_action(True) == ("wait", 0.01)  # viewer at 0, 4 behind
    assert p.state == "waiting_for_recorders" and p.blocked_by == "viewer"
    assert p.status()[0] == 1
    clock.t += 0.3
    level, text = p.status()
    assert level == 2 and text.startswith("waiting for recorder viewer since sample 4")
    p.on_ack("third", 0)  # not required: ignored by the gate
    p.on_ack("viewer", 1 * DT_NS)
    assert p.next_action(True) == ("publish", 0.0) and p.state == "running"
    assert p.values()["recorder_lag"] == 3


def test_realtime_holds_counts_late_and_missing_and_never_waits():
    p, clock = proto(mode="realtime", current_timeout=0.2, recorders=3)
    assert p.state == "waiting_for_discovery" and p.realtime_start(False) == "wait"
    assert p.realtime_start(True) == "publish" and p.state == "handshake"  # sample 0 out
    assert p.realtime_start(False) == "wait"  # out, unanswered: no recorder is waited for
    clock.t += 0.15  # past republish_period (0.1 s)
    assert p.realtime_start(True) == "publish" and p.republished  # again, until answered
    assert p.on_currents(0, [], [1, 1, 1, 1]) == "accepted"
    assert p.realtime_start(True) == "start" and p.state == "running"
    np.testing.assert_array_equal(p.realtime_take(), [1, 1, 1, 1])
    p.realtime_sent()  # sample 1 out; the answer to 0 again arrives: late, never applied
    assert p.on_currents(0, [], [2, 2, 2, 2]) == "late"
    np.testing.assert_array_equal(p.realtime_take(), [1, 1, 1, 1])  # zero-order hold
    assert p.late == 1 and p.missing == 1 and p.unanswered_steps == 0
    # the handshake's answer came 0.15 s after sample 0: not a round trip of the loop
    assert p.round_trips == []
    p.realtime_sent()
    clock.t += 4e-4
    assert p.on_currents(p.stamp, [], [5, 5, 5, 5]) == "accepted"  # in time: counted
    assert p.round_trips == [pytest.approx(4e-4)]
    np.testing.assert_array_equal(p.realtime_take(), [5, 5, 5, 5])
    p.realtime_sent()
    clock.t += 0.1
    np.testing.assert_array_equal(p.realtime_take(), [5, 5, 5, 5])  # within the timeout: hold
    p.realtime_sent()
    clock.t += 0.3
    np.testing.assert_array_equal(p.realtime_take(), [0, 0, 0, 0])  # wait acts as zero
    assert p.missing == 3 and p.unanswered_steps == 1 and p.state == "waiting_for_currents"
    # a tick caught up after an overrun (no sample out) holds and counts skipped
    np.testing.assert_array_equal(p.realtime_take(), [0, 0, 0, 0])
    assert p.skipped == 1 and p.missing == 3 and p.k == 6
    h, clock = proto(mode="realtime", on_missing_current="hold")
    assert h.realtime_start(True) == "publish"
    h.on_currents(0, [], [3, 3, 3, 3])
    assert h.realtime_start(True) == "start"
    h.realtime_take()
    h.realtime_sent()
    clock.t += 1.0
    np.testing.assert_array_equal(h.realtime_take(), [3, 3, 3, 3])


def test_realtime_warm_up_steps_each_answered_sample_before_the_clock_starts():
    """``warmup`` samples go one by one, each stepped with its own answer (none late or
    missing however slow), and only then does realtime_start say "start"; a silent
    controller during the warm-up is an ERROR after current_timeout."""
    p, clock = proto(mode="realtime", warmup=3, current_timeout=0.2)
    assert p.realtime_start(True) == "publish"
    for k in range(3):
        assert p.realtime_start(True) == "wait"  # sample k out, not answered yet
        clock.t += 0.05  # a slow first answer: no deadline runs yet
        assert p.on_currents(p.stamp, [], [k, k, k, k]) == "accepted"
        assert p.realtime_start(True) == "warm" and p.state == "warm_up"
        np.testing.assert_array_equal(p.realtime_warm_take(), [k, k, k, k])
        assert p.state == "warm_up" and p.k == k + 1
        p.realtime_sent()
    assert p.warmed == 3 and p.values()["warmup_samples"] == 3
    assert p.late == p.missing == p.unanswered_steps == 0 and p.steps == 3
    level, text = p.status()
    assert level == 1 and text.startswith("warm-up: 3 of 3 samples")
    clock.t += 0.3  # sample 3 out and silent for longer than current_timeout
    level, text = p.status()
    assert level == 2 and "sample 3 (t = 0.0003 s) out for 0.3 s" in text
    assert p.on_currents(p.stamp, [], [9, 9, 9, 9]) == "accepted"
    assert p.realtime_start(True) == "start" and p.state == "running"
    # a controller that goes silent during the warm-up: after current_timeout the clock
    # starts without it, and the ticks count the answers missing, then unanswered
    q, clock = proto(mode="realtime", warmup=100, current_timeout=0.2)
    assert q.realtime_start(True) == "publish"
    q.on_currents(0, [], [1, 1, 1, 1])
    assert q.realtime_start(True) == "warm"
    q.realtime_warm_take()
    q.realtime_sent()
    clock.t += 0.1
    assert q.realtime_start(True) == "wait" and q.state == "warm_up"  # not yet
    clock.t += 0.15
    assert q.realtime_start(True) == "start" and q.state == "running"
    np.testing.assert_array_equal(q.realtime_take(), [0, 0, 0, 0])
    assert q.missing == 1 and q.unanswered_steps == 1 and q.state == "waiting_for_currents"
    with pytest.raises(ValueError, match="warmup"):
        proto(mode="realtime", warmup=-1)


def test_fault_stops_and_reset_restarts_the_handshake_with_the_stamps_counting():
    p, clock = proto(max_steps=0)
    start(p)
    p.set_fault("runaway: bearing A")
    assert p.next_action(True) == ("idle", 0.05)
    level, text = p.status()
    assert level == 2 and "fault: runaway: bearing A" in text and "~/reset" in text
    assert p.values()["fault"] == "runaway: bearing A"
    p.reset_counts()
    assert p.k == 1 and p.state == "waiting_for_discovery" and p.values()["fault"] == ""
    assert p.next_action(True) == ("publish", 0.0) and p.state == "handshake"


def test_done_after_max_steps():
    p, clock = proto(max_steps=1)
    start(p)
    assert p.next_action(True) == ("idle", 0.05) and p.state == "done"
    assert p.status() == (0, "done: 1 steps; late 0, missing 0, unanswered_steps 0, rejected 0")


def test_bad_settings_are_refused_with_their_name():
    for kw, why in ((dict(on_missing_current="skip"), "on_missing_current"),
                    (dict(recorders=-1), "recorders"), (dict(recorder_window=0), "recorder_window"),
                    (dict(current_timeout=0.0), "current_timeout"), (dict(mode="x"), "mode")):
        with pytest.raises(ValueError, match=why):
            proto(**kw)


def test_sample_gate_sorts_samples_and_checks_their_spacing():
    g = SampleGate(AXES, DT)
    assert g.check(5 * DT_NS, [], [1, 2, 3, 4]) == "new"
    np.testing.assert_array_equal(g.y, [1, 2, 3, 4])
    assert g.check(5 * DT_NS, [], [9, 9, 9, 9]) == "repeat"
    np.testing.assert_array_equal(g.y, [9, 9, 9, 9])  # a repeat is answered, not stepped
    assert g.check(6 * DT_NS, [], [math.nan, 0, 0, 0]) == "non_finite"
    assert g.check(6 * DT_NS, [], [0, 0]) == "wrong_length"
    assert g.check(6 * DT_NS, list("abcd"), [0, 0, 0, 0]) == "unknown_names"
    assert g.check(4 * DT_NS, [], [0, 0, 0, 0]) == "stale_stamp"
    assert g.check(6 * DT_NS, [], [0, 0, 0, 0]) == "new" and g.dt_mismatch == 0
    assert g.check(11 * DT_NS, [], [0, 0, 0, 0]) == "new"  # a gap: 4 samples caught up
    assert g.check(12 * DT_NS, [], [0, 0, 0, 0]) == "new"
    assert g.dt_mismatch == 0 and g.gaps == 4
    assert g.check(17 * DT_NS, [], [0, 0, 0, 0]) == "new"  # gaps in a row: still gaps
    assert g.dt_mismatch == 0 and g.gaps == 8
    assert g.check(18 * DT_NS + 1, [], [0, 0, 0, 0]) == "new"  # off the sample grid
    assert g.dt_mismatch == 1 and g.mismatch_ns == DT_NS + 1
    assert g.rejected == {"wrong_length": 1, "unknown_names": 1, "non_finite": 1,
                          "stale_stamp": 1, "malformed": 0}
    g.forget()  # watchdog: a restarted model starts at 0
    assert g.check(0, [], [0, 0, 0, 0]) == "new" and g.samples == 7
