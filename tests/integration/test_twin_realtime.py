"""Realtime mode on real processes: the properties that do not depend on the load.

The model runs ``examples/rig_1khz.yaml`` at 1 kHz against the controller, which answers
every sample with zero current (``enabled: false``: whether a 1 kHz loop levitates
depends on how fast this host turns an answer round, which is measured, not asserted;
``make demo``'s realtime leg shows it). In the middle the model is frozen (SIGSTOP) for
0.3 s, a forced overrun. Whatever the host does, the model must keep time (its drift at
every status within one tick of the lost ticks), the stall must be caught up and counted
(the model's own counts, and the controller counts the stall's gaps, not a dt mismatch),
and nothing faults. The
held-current rule is checked on the same loop code with a fake clock in
tests/unit/test_realtime_loop.py."""

from __future__ import annotations

import json
import time

import campaign as cb
import ros_harness as rh

RIG_1KHZ = rh.REPO / "examples" / "rig_1khz.yaml"
DT = 1e-3


def test_realtime_keeps_time_counts_every_overrun_and_catches_a_stall_up(tmp_path):
    b = cb.Bench(tmp_path, dt=DT)
    # the controller and the probe read every sample from the first on
    model = b.model(machine=str(RIG_1KHZ), mode="realtime", min_subscribers=2,
                    initial_offset=[0.0, 0.0], status_period=0.2, current_timeout=2.0)
    b.controller(machine=str(RIG_1KHZ), watchdog_timeout=5.0, enabled=False)
    try:
        b.wait(lambda: len(b.sample_indices()) >= 1000, 60, "1 s of realtime samples")
        st = b.latest(cb.TWIN)
        assert st["mode"] == "realtime" and st["computation_delay"] == "1"
        assert "delay 0 + 1 computation (realtime)" in model.output()
        model.pause()
        time.sleep(0.3)
        model.resume()
        n0 = len(b.diags)
        b.wait(lambda: len(b.statuses(cb.TWIN, n0)) >= 5, 30, "statuses after the stall")
        b.wait(lambda: int(b.latest(cb.TWIN)["overruns"]) >= 1, 30, "the overrun counted")
        k = b.sample_indices()[-1]
        b.wait(lambda: b.sample_indices()[-1] >= k + 1000, 60, "1 s more of realtime")
        for s in b.statuses(cb.TWIN):
            if "drift_ticks" in s:  # at each status: within a tick, beyond the lost ones
                assert 0.0 <= float(s["drift_ticks"]) < 1.0 + int(s["lost_ticks"]), s
        last = b.latest(cb.TWIN)
        assert int(last["skipped"]) >= 250 and int(last["lost_ticks"]) == 0, last
        assert last["fault"] == "" and int(last["ticks"]) >= 1500
        # 0.5 s (realtime_warmup) stepped one answered sample at a time before the clock
        assert int(last["warmup_samples"]) == 500, last
    finally:
        codes = b.close()
    assert codes["model"] == 0 and not b.bad, model.output()[-2000:]
    summary = json.loads(b.summary(model).split("amb_model summary:", 1)[1])
    # (a realtime model never waits for a reader: a reader slower than it loses samples
    # from the writer's history, so what the probe missed is not asserted)
    assert summary["skipped"] >= int(last["skipped"]) and summary["fault"] == ""
    # the controller takes only the newest sample: it sees the skipped ones as gaps, and
    # any it was too slow to take too; never a dt mismatch
    ctrl = b.latest(cb.CTRL)
    assert int(ctrl["gaps"]) >= 250 and ctrl["dt_mismatch"] == "0", ctrl
    # it learnt the mode from the model's /diagnostics, with no new subscription (whose
    # discovery once cost the first samples their answers)
    assert ctrl["newest_only"] == "True", ctrl
    print(f"outcome: {summary['steps']} steps, {last['overruns']} overruns, "
          f"{summary['skipped']} samples skipped ({ctrl['gaps']} gaps at the controller), "
          f"drift {last['drift_ticks']} ticks, tick lateness p99 {last.get('lateness_p99_us')} us,"
          f" late answers {float(last['late_fraction']):.4f}, realtime_holds "
          f"{last['realtime_holds']} (smallest dt ~{float(last['realtime_min_dt']):.2g} s)")
