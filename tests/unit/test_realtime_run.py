"""The realtime leg's arithmetic (amb_bringup.realtime_run): rate, drift, samples never
sent and interval percentiles from arrival times, and the verdict of each target; a
window without samples meets none and prints no number it does not have."""

from __future__ import annotations

import numpy as np
import pytest

from amb_bringup.realtime_run import RealtimeResult, analyse

DT = 1e-3
NS = 1_000_000


def test_analyse_reads_rate_drift_gaps_and_intervals_from_the_arrivals():
    # 1001 samples on time except: sample 500 never sent, one arrival 0.4 ms late
    ks = [k for k in range(1001) if k != 500]
    t = {k: 10**12 + k * NS for k in ks}
    t[700] += 400_000
    got = analyse([(t[k], k * NS) for k in ks], DT)
    assert got["samples"] == 1000 and got["skipped"] == 1
    assert got["seconds"] == pytest.approx(1.0, abs=1e-12)
    assert got["rate"] == pytest.approx(999.0, rel=1e-12)
    assert got["drift_ticks"] == pytest.approx(0.0, abs=1e-9)
    iv = np.diff([t[k] for k in ks]) * 1e-3
    assert got["interval_p99_us"] == pytest.approx(np.percentile(iv, 99))
    assert got["interval_max_us"] == pytest.approx(2000.0)  # the gap of the unsent sample


def test_the_verdict_of_each_target_and_of_an_empty_window():
    good = RealtimeResult("rig", DT, 10.0, samples=10000, rate=999.5, drift_ticks=0.3,
                          interval_p99_us=1250.0, model={"late_fraction": "0.0005"})
    assert all(good.holds.values())
    late = RealtimeResult("rig", DT, 10.0, samples=10000, rate=999.5, drift_ticks=0.3,
                          interval_p99_us=1350.0, model={"late_fraction": "0.002"})
    assert late.holds == {"fault-free": True, "rate": True, "drift": True, "jitter": False,
                          "late currents": False}
    empty = RealtimeResult("rig", DT, 10.0, fault="runaway: bearing A")
    assert not any(empty.holds.values())
    text = "\n".join(empty.lines())
    assert "no samples in the measured window" in text and "drift +0.00" not in text
    assert "the model FAULTED: runaway: bearing A" in text
    assert "did NOT hold real time (targets missed: fault-free, rate, drift, jitter, late " \
        "currents)" in text


def test_the_hosts_own_floor_is_printed_with_the_run():
    res = RealtimeResult("rig", DT, 10.0, samples=10000, rate=999.5, interval_p99_us=1250.0,
                         host={"seconds": 3.0, "late_p50_us": 80.0, "late_p99_us": 112.0,
                               "late_max_us": 3819.0, "late_over_300": 0.0026,
                               "late_over_dt": 0.0008})
    line = next(x for x in res.lines() if "without ROS" in x)
    assert "p99 112 us, max 3819 us; over 300 us 0.26 %, over a period 0.08 %" in line
    assert "1 ms apart" in line
    assert not any("without ROS" in x for x in RealtimeResult("rig", DT, 10.0).lines())
