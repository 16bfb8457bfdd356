"""Realtime soak of the twin: model + controller nodes for M minutes, memory sampled.

``.venv/bin/python benchmarks/twin_soak.py [--minutes M] [--machine F] [--dt S]``
(default 1 minute, ``examples/rig_1khz_sprung.yaml`` at its ``twin.dt``, 1 ms: a loop that
stays damped with up to 20 samples of delay, so that on a host whose round trip exceeds
the period the soak still measures the twin software rather than a rotor that ran away;
a machine without ``twin.dt`` runs at the sample period the run planning picks). Before
starting it checks that the sampled loop of the machine's own controller is stable at that
dt. It then runs the model node in
realtime mode and the controller node (own ROS domain, loopback), samples the resident
memory (VmRSS, /proc/<pid>/status) of both every few seconds and the model's
/diagnostics, and prints a table and the RSS growth of each process after the warm-up,
the samples stepped (rotor time against wall time) and the late/missing counts. Prints
numbers, asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "integration"))
for p in ("amb_model", "amb_controller", "amb_analysis", "amb_bringup"):
    sys.path.insert(0, str(REPO / "ros2_ws" / "src" / p))

import ros_harness as rh  # noqa: E402

WARMUP = 20.0  # s before the RSS reference sample (imports, first allocations)


def rss_kib(pid: int) -> int | None:
    """Resident set size of a process [KiB], None once it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def main(argv: list[str] | None = None) -> int:
    from diagnostic_msgs.msg import DiagnosticArray

    from amb_analysis.run_plan import least_decay_sampled, make_plan
    from amb_model.machine import Machine

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=1.0)
    ap.add_argument("--machine", type=Path, default=REPO / "examples/rig_1khz_sprung.yaml")
    ap.add_argument("--dt", type=float, help="sample period [s] (default: the plan's)")
    ap.add_argument("--period", type=float, default=5.0, help="RSS sampling period [s]")
    a = ap.parse_args(argv)
    a.machine = a.machine.resolve()  # the nodes run in a temporary folder of their own
    machine = Machine.from_yaml(a.machine)
    dt = a.dt or machine.twin.dt or make_plan(a.machine, 1000).dt
    decay = least_decay_sampled(machine, np.array([0.0]), dt)
    print(f"twin soak: {machine.name}, realtime at dt {dt * 1e6:g} us for {a.minutes:g} min; "
          f"sampled loop at rest: least decay {decay:.3g} 1/s "
          f"({'stable' if decay > 0 else 'UNSTABLE'})", flush=True)
    if decay <= 0:
        print("twin soak: the loop is unstable at this dt; choose another --dt")
        return 1
    tmp = Path(tempfile.mkdtemp(prefix="twin_soak_"))
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp, dom)
    probe = rh.Probe(dom, "soak_probe")
    last = {}
    worst = {}  # bearing -> (largest clearance use, zone, touchdown samples)

    def on_diag(arr):
        values = rh.diagnostic_values(arr)
        v = values.get("amb_model: twin")
        if v is not None:
            last.update(v)
        for name, b in values.items():
            if name.startswith("amb_model: bearing ") and "clearance_use" in b:
                key = name.removeprefix("amb_model: bearing ")
                use = float(b["clearance_use"])
                old = worst.get(key, (-1.0, "-", 0))
                worst[key] = (max(use, old[0]), b["zone"] if use >= old[0] else old[1],
                              max(int(b.get("touchdown_samples", 0)), old[2]))

    probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
    ctrl = rh.NodeProcess("amb_controller.controller_node",
                          {"machine": str(a.machine), "dt": dt}, tmp, env)
    model = rh.NodeProcess("amb_model.model_node",
                           {"machine": str(a.machine), "mode": "realtime", "dt": dt,
                            "initial_offset": [0.0, -5e-5]}, tmp, env)
    rows = []
    t0 = time.monotonic()
    end = t0 + a.minutes * 60.0
    next_sample = t0
    try:
        while time.monotonic() < end:
            probe.executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if now < next_sample:
                continue
            next_sample += a.period
            if not (model.alive() and ctrl.alive()):
                print("twin soak: a node exited:\n" + model.output()[-2000:]
                      + ctrl.output()[-2000:])
                break
            if now - t0 > WARMUP + 40.0 and int(last.get("steps", 0)) == 0:
                print("twin soak: the model has not stepped after "
                      f"{now - t0:.0f} s; its last status: {last.get('message', 'none')!r}\n"
                      + model.output()[-1500:] + ctrl.output()[-1500:])
                break
            rows.append((now - t0, rss_kib(model.pid), rss_kib(ctrl.pid),
                         int(last.get("steps", 0)), int(last.get("late", 0)),
                         int(last.get("missing", 0)), float(last.get("steps_per_s", 0.0))))
            t, rm, rc, steps, late, missing, rate = rows[-1]
            print(f"  t {t:6.0f} s  RSS model {rm / 1024:7.1f} MiB  controller "
                  f"{rc / 1024:7.1f} MiB  steps {steps:8d}  late {late:7d}  missing "
                  f"{missing:5d}  {rate:7.0f} steps/s", flush=True)
    finally:
        codes = model.stop(), ctrl.stop()
        probe.close()
    wall = rows[-1][0] if rows else 0.0
    ref = next((r for r in rows if r[0] >= WARMUP), rows[0] if rows else None)
    if ref is None or len(rows) < 2:
        print("twin soak: too short to say anything")
        return 1
    end_row = rows[-1]
    span_min = max((end_row[0] - ref[0]) / 60.0, 1e-9)
    for name, j in (("model", 1), ("controller", 2)):
        grow = (end_row[j] - ref[j]) / 1024
        print(f"  RSS {name}: {ref[j] / 1024:.1f} MiB at {ref[0]:.0f} s -> "
              f"{end_row[j] / 1024:.1f} MiB at {end_row[0]:.0f} s: {grow:+.2f} MiB "
              f"({grow / span_min:+.3f} MiB/min)")
    steps, late, missing = end_row[3], end_row[4], end_row[5]
    print(f"  samples stepped {steps} in {wall:.0f} s wall: rotor time {steps * dt:.1f} s "
          f"= {steps * dt / max(wall, 1e-9):.2f} x wall; late {late} "
          f"({late / max(steps, 1):.1%}), missing {missing}; exit codes model {codes[0]}, "
          f"controller {codes[1]}")
    level = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}.get(last.get("level"), "?")
    print(f"  model's last status: {level} {last.get('message', '')!r}; state "
          f"{last.get('state', '-')}, late_fraction {last.get('late_fraction', '-')}, "
          f"overruns {last.get('overruns', '-')}, lost_ticks {last.get('lost_ticks', '-')}, "
          f"drift_ticks {last.get('drift_ticks', '-')}, realtime_holds "
          f"{last.get('realtime_holds', '-')}")
    for b, (use, zone, touch) in sorted(worst.items()):
        print(f"  bearing {b}: largest clearance use {use:.3f} (zone {zone}), touchdown "
              f"samples {touch}")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    sys.exit(main())
