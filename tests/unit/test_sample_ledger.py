"""The recorders' bookkeeping: repeats dropped, gaps counted by stamp, ack cadence."""

import pytest

from amb_analysis.sample_ledger import SampleLedger, stamp_ns

DT = 20_000  # ns


def feed(ledger, ks, dt=DT):
    return [ledger.accept(k * dt) for k in ks]


def test_handshake_repeats_of_sample_zero_are_dropped_and_counted():
    led = SampleLedger()
    assert feed(led, [0, 0, 0, 1, 2, 2, 3]) == [True, False, False, True, True, False, True]
    assert (led.stored, led.repeats, led.missing, led.gaps) == (4, 3, 0, 0)
    assert led.first_gap() is None
    assert led.dt_ns == DT  # read off the stream


def test_gaps_are_counted_by_stamp_with_the_first_one_named():
    led = SampleLedger()
    ks = [0, 1, 2, 5, 6, 7, 8, 20, 21, 23]  # missing 3,4 | 9..19 | 22
    feed(led, ks)
    assert led.stored == len(ks)
    assert led.missing == 2 + 11 + 1
    assert led.gaps == 3
    assert led.first_gap() == (2 * DT, 2)
    s = led.summary()
    assert s["missing"] == 14 and s["first_gap"] == {"after_ns": 2 * DT, "missing": 2}
    assert s["first_ns"] == 0 and s["newest_ns"] == 23 * DT


def test_a_gap_before_the_first_single_step_is_still_counted_exactly():
    # the first spacing seen is a jump of 3 dt; dt is only known later: the count is exact
    led = SampleLedger()
    feed(led, [0, 3, 4, 5])
    assert led.dt_ns == DT and led.missing == 2 and led.first_gap() == (0, 2)


def test_given_sample_period_counts_a_stream_of_only_jumps():
    led = SampleLedger(dt_ns=DT)
    feed(led, [0, 2, 4])
    assert led.missing == 2 and led.gaps == 2


def test_ack_cadence_first_at_once_then_by_count_or_time():
    led = SampleLedger(ack_period=0.01, ack_every=200)
    led.accept(0)
    assert led.ack_due(now=100.0)  # the first sample: at once
    led.acked(100.0)
    assert not led.ack_due(now=100.0)  # nothing new
    for k in range(1, 200):
        led.accept(k * DT)
        assert not led.ack_due(now=100.001), k  # < 200 samples and < 10 ms
    led.accept(200 * DT)
    assert led.ack_due(now=100.001)  # the 200th sample since the last ack
    assert led.acked(100.001) == 200 * DT
    led.accept(201 * DT)
    assert not led.ack_due(now=100.005)
    assert led.ack_due(now=100.0111)  # 10 ms passed
    assert led.pending()
    led.acked(100.0111)
    assert not led.pending()


def test_repeats_do_not_move_the_ack():
    led = SampleLedger()
    led.accept(0)
    led.acked(0.0)
    led.accept(0)
    assert not led.pending() and not led.ack_due(1.0)


def test_describe_and_bad_arguments():
    led = SampleLedger()
    assert led.describe() == "no sample stored"
    feed(led, [0, 1, 4])
    text = led.describe()
    assert "2 samples missing in 1 gaps" in text and "3 samples stored" in text
    with pytest.raises(ValueError):
        SampleLedger(dt_ns=0)
    with pytest.raises(ValueError):
        SampleLedger().acked(0.0)
    assert stamp_ns(2, 5) == 2_000_000_005


def test_a_restarted_model_is_a_new_run_not_a_repeat():
    led = SampleLedger()
    feed(led, [0, 0, 1, 2, 3])
    led.acked(1.0)
    assert feed(led, [0, 0, 1]) == [True, False, True]  # stamps from 0 again: a new run
    assert led.restarts == 1 and led.stored == 6 and led.missing == 0
    assert led.ack_due(1.0001)  # the new run's first sample is acknowledged at once
    assert led.summary()["restarts"] == 1 and "1 model restarts" in led.describe()


def test_heartbeat_repeats_the_newest_ack_while_nothing_new_comes():
    led = SampleLedger(heartbeat=0.5)
    assert not led.heartbeat_due(0.0)  # nothing stored
    led.accept(0)
    assert led.heartbeat_due(0.0)  # pending
    led.acked(10.0)
    assert not led.heartbeat_due(10.4)
    assert led.heartbeat_due(10.5)
