"""Twin speed, measured side by side in one run (prints numbers, asserts nothing):

0. this host's timing floor, without ROS: how late a thread sleeping to 1 ms deadlines
   wakes, and the gaps in which a busy process does not run (the realtime twin's floor);
1. core step compute times: the model (measure + step, linear and nonlinear actuator law)
   and the controller bank, in-process;
2. a bare JointState ping-pong between two processes (``benchmarks/jointstate_pong.py``:
   the same message type and QoS as the nodes), with each side waiting in rclpy's
   single-threaded executor, in the events executor, on a wait set of the one
   subscription (``waitset``: :mod:`amb_model.subscription_wait`), and on that wait set
   with the messages taken one per wake-up and sent serialized, prebuilt (``raw``:
   :mod:`amb_model.joint_state_cdr`; what the nodes do) - the topic round-trip limit;
3. lockstep on the rig: model + controller nodes, closed-loop steps per wall second, and
   their ratio to the ``raw`` ping-pong rate of (2) (the same waiting and messages as the
   nodes); alone, and with a recorder of every sample;
4. realtime (``amb_bringup.realtime_run``) on ``examples/rig_1khz.yaml`` at 1, 2 and 5 kHz:
   achieved rate, drift, arrival-interval percentiles, late currents, overruns.

Targets (issue "Realtime that keeps time"): realtime 1 kHz for 60 s >= 999 samples per
wall second, drift <= 1 tick, arrival p99 <= dt + 300 us, late currents <= 0.1 %;
lockstep >= 2000 steps/s and >= 0.8 of the ping-pong; model step <= 20 us (nonlinear),
controller step <= 15 us.

Run: ``.venv/bin/python benchmarks/twin_speed.py [--seconds 60] [--short]``
(``--short``: 10 s at 1 kHz, 5 s at 2 and 5 kHz, 5000 lockstep steps).
"""

from __future__ import annotations

import argparse
import subprocess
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

RIG = REPO / "config/machines/rig_two_bearing.yaml"
RIG_1KHZ = REPO / "examples/rig_1khz.yaml"


def pct(x, qs=(50, 99)) -> str:
    return ", ".join(f"p{q:g} {np.percentile(x, q):.1f}" for q in qs) + f", max {np.max(x):.1f}"


def host_floor(seconds: float = 5.0, dt: float = 1e-3) -> dict[str, float]:
    """This host's own timing floor, without ROS: how late a thread sleeping to absolute
    deadlines ``dt`` [s] apart wakes (:func:`amb_bringup.realtime_run.host_floor`, the
    realtime leg's own measure), then a busy loop reading the clock for ``seconds``, and the
    gaps [us] in which the process did not run at all."""
    from amb_bringup.realtime_run import host_floor as sleep_floor

    out = sleep_floor(dt, seconds)
    pc = time.perf_counter_ns
    gaps, t_end = [], pc() + round(seconds * 1e9)
    last = pc()
    while last < t_end:
        t = pc()
        if t - last > 50_000:
            gaps.append((t - last) * 1e-3)
        last = t
    out |= {"gaps_over_200": int(np.sum(np.array(gaps) > 200)),
            "gap_max": float(max(gaps, default=0.0))}
    print(f"  sleeping to {dt * 1e3:g} ms deadlines for {seconds:g} s: woke late by p50 "
          f"{out['late_p50_us']:.0f}, p99 {out['late_p99_us']:.0f}, max "
          f"{out['late_max_us']:.0f} us; {100 * out['late_over_300']:.2f} % over 300 us, "
          f"{100 * out['late_over_dt']:.2f} % over a period")
    print(f"  busy for {seconds:g} s: {out['gaps_over_200']} gaps over 200 us without the CPU "
          f"(longest {out['gap_max']:.0f} us)")
    return out


def core_times(machine_path: Path, dt: float, n: int = 20000) -> dict[str, float]:
    """p50 [us] of the model's measure + step per law and of the controller bank step."""
    from amb_analysis.simulate import make_pair
    from amb_model.machine import Machine

    m = Machine.from_yaml(machine_path)
    out = {}
    for law in ("linear", "nonlinear"):
        twin, bank = make_pair(m, dt, actuator_law=law, initial_offset=1e-5 + 0j)
        tm, tc = np.empty(n), np.empty(n)
        pc = time.perf_counter_ns
        for k in range(n):
            t0 = pc()
            y = twin.measure()
            t1 = pc()
            u = bank.step(y)
            t2 = pc()
            twin.step(u)
            t3 = pc()
            tm[k], tc[k] = (t1 - t0) + (t3 - t2), t2 - t1
        tm, tc = tm[200:] * 1e-3, tc[200:] * 1e-3
        print(f"  model step, {law:9s} law: {pct(tm)} us "
              f"({twin.plant.sensed.n_states} plant states)")
        out[f"model_{law}"] = float(np.median(tm))
        out["controller"] = float(np.median(tc))
    print(f"  controller bank step:      {pct(tc)} us ({bank.n_axes} axes)")
    return out


def ping_pong(env: dict, tmp: Path, probe, n: int, executor: str) -> float:
    """Round trips per second of a bare JointState ping-pong with a pong process."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    cmd = [sys.executable, str(REPO / "benchmarks" / "jointstate_pong.py")]
    pong = subprocess.Popen(cmd + ([executor] if executor != "single" else []), env=env,
                            cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        pub = probe.node.create_publisher(JointState, "/bench/ping", qos)
        from amb_model.cdr import header_stamp_ns
        from amb_model.joint_state_cdr import JointStateFrame

        raw = executor == "raw"  # serialized, prebuilt messages, as the nodes send them
        stamp = header_stamp_ns if raw else (lambda m: m.header.stamp.nanosec)
        got: list[int] = []
        sub = probe.node.create_subscription(
            JointState, "/bench/pong", lambda m: got.append(stamp(m)), qos, raw=raw)
        probe.spin_until(lambda: pub.get_subscription_count() > 0
                         and sub.get_publisher_count() > 0, 60, "the pong process")
        fast = None
        if executor in ("waitset", "raw"):
            from amb_model.subscription_wait import SubscriptionWait
            fast = SubscriptionWait(sub, probe.node.context)
        names = ["A.x", "A.y", "B.x", "B.y"]
        msg = JointState(name=names, position=[1e-5, 0.0, 0.0, 0.0])
        frame = JointStateFrame(names, "position")
        t_start = 0.0
        for k in range(1, n + 1):
            if k == 200:
                t_start = time.perf_counter()
            if raw:
                pub.publish(frame.pack(k, msg.position))
            else:
                msg.header.stamp.nanosec = k
                pub.publish(msg)
            while not got or got[-1] != k:
                if fast is None:
                    probe.executor.spin_once(timeout_sec=1.0)
                elif raw:  # one per wake-up, as the nodes take them
                    m = fast.wait_one(1.0)
                    if m is not None:
                        got.append(stamp(m))
                else:
                    got += [stamp(m) for m in fast.wait(1.0)]
        rate = (n - 199) / (time.perf_counter() - t_start)
        if fast is not None:
            fast.close()
        probe.node.destroy_subscription(sub)
        probe.node.destroy_publisher(pub)
        return rate
    finally:
        pong.send_signal(2)
        pong.wait(10)


def lockstep_rate(env: dict, tmp: Path, probe, n_steps: int, recorder: bool
                  ) -> tuple[float, dict]:
    """Closed-loop lockstep steps per wall second on the rig: the model and controller
    alone (``recorder`` False: the rate from the model's own step count on /diagnostics,
    the probe reads nothing else), or with the probe recording every sample serialized, as
    the bag recorder does (the rate from the arrival times)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    arrivals: list[float] = []
    counts: list[tuple[float, int]] = []  # (arrival [s], model steps) while running
    finished = []  # the model's status said done (max_steps reached)

    def on_diag(arr) -> None:
        twin = rh.diagnostic_values(arr).get("amb_model: twin")
        if twin and twin.get("state") == "running":
            counts.append((time.perf_counter(), int(twin["steps"])))
        elif twin and twin.get("state") == "done":
            finished.append(True)

    subs = [probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)]
    if recorder:
        subs.append(probe.node.create_subscription(
            JointState, "/amb/sensors", lambda _: arrivals.append(time.perf_counter()),
            QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE), raw=True))
    ctrl = rh.NodeProcess("amb_controller.controller_node", {"machine": str(RIG)}, tmp, env,
                          name="ctrl_ls")
    model = rh.NodeProcess("amb_model.model_node",
                           {"machine": str(RIG), "max_steps": n_steps,
                            "min_subscribers": 2 if recorder else 1,
                            "initial_offset": [0.0, -1e-4], "current_timeout": 5.0},
                           tmp, env, name="model_ls")

    def done() -> bool:
        return len(arrivals) >= n_steps if recorder else bool(finished)

    try:
        probe.spin_until(done, 600, "the lockstep run", watch=(model, ctrl))
    finally:
        codes = {"model": model.stop(), "controller": ctrl.stop()}
        for sub in subs:
            probe.node.destroy_subscription(sub)
    if recorder:
        a = np.array(arrivals[200:n_steps])
        return (len(a) - 1) / (a[-1] - a[0]), codes
    # the statuses while it ran (after the first 200 steps), at least two of them
    run = [(t, k) for t, k in counts if k >= 200]
    if len(run) < 2:
        raise RuntimeError(f"the lockstep run of {n_steps} steps gave {len(run)} status "
                           "messages while running: too short to measure")
    (t0, k0), (t1, k1) = run[0], run[-1]
    return (k1 - k0) / (t1 - t0), codes


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="realtime window at 1 kHz [s]")
    ap.add_argument("--short", action="store_true", help="a quick pass (see the docstring)")
    ap.add_argument("--skip-realtime", action="store_true")
    a = ap.parse_args(argv)
    secs_1k = 10.0 if a.short else a.seconds
    secs_hi = 5.0 if a.short else 20.0
    n_lock = 5000 if a.short else 20000

    from amb_bringup import realtime_run

    load = Path("/proc/loadavg").read_text().split()[0]
    print(f"twin speed ({time.strftime('%Y-%m-%d %H:%M')}, load average {load})")
    print("0. this host's timing floor (no ROS):")
    floor = host_floor(3.0 if a.short else 10.0)
    print("1. core steps (rig_two_bearing at 2e-5 s):")
    core = core_times(RIG, 2e-5)
    tmp = Path(tempfile.mkdtemp(prefix="twin_speed_"))
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp, dom)
    probe = rh.Probe(dom, "bench")
    try:
        print("2. bare JointState ping-pong between two processes:")
        pp = {}
        for ex in ("single", "events", "waitset", "raw"):
            pp[ex] = ping_pong(env, tmp, probe, 3000, ex)
            how = {"single": "single-threaded executor on both sides",
                   "events": "events executor on the pong side",
                   "waitset": "a wait set on both sides",
                   "raw": "a wait set on both sides, serialized prebuilt messages (as the "
                          "nodes)"}[ex]
            print(f"  {how}: {pp[ex]:.0f} round trips/s")
        print("3. lockstep, rig_two_bearing, model + controller nodes:")
        rate, codes = lockstep_rate(env, tmp, probe, n_lock, recorder=False)
        print(f"  alone: {rate:.0f} closed-loop steps/s ({n_lock} steps; exit codes {codes}); "
              f"ratio to the serialized wait-set ping-pong {rate / pp['raw']:.2f} "
              f"(target >= 0.8; >= 2000 steps/s)")
        rate_rec, codes = lockstep_rate(env, tmp, probe, n_lock, recorder=True)
        print(f"  with a recorder of every sample: {rate_rec:.0f} closed-loop steps/s "
              f"(exit codes {codes})")
    finally:
        probe.close()
    results = []
    if not a.skip_realtime:
        print("4. realtime on examples/rig_1khz.yaml:")
        for dt, secs in ((1e-3, secs_1k), (5e-4, secs_hi), (2e-4, secs_hi)):
            r = realtime_run.measure(RIG_1KHZ, secs, dt, REPO / "config" / "nodes",
                                     tmp / f"rt_{round(1 / dt)}", say=lambda s: None)
            results.append(r)
            for line in r.lines():
                print(f"  {line}")
    print("summary:")
    print(f"  host: a 1 kHz sleep wakes > 300 us late {100 * floor['late_over_300']:.2f} % of "
          f"the time, a period late {100 * floor['late_over_dt']:.2f} % (p99 "
          f"{floor['late_p99_us']:.0f} us); the realtime late-current target is 0.1 %")
    print(f"  model step p50 linear {core['model_linear']:.1f} us, nonlinear "
          f"{core['model_nonlinear']:.1f} us (target <= 20); controller "
          f"{core['controller']:.1f} us (target <= 15)")
    print(f"  lockstep {rate:.0f} steps/s = {rate / pp['raw']:.2f} x the serialized wait-set "
          f"ping-pong {pp['raw']:.0f}/s ({rate / pp['waitset']:.2f} x the typed one "
          f"{pp['waitset']:.0f}/s; single executor {pp['single']:.0f}/s, events executor "
          f"{pp['events']:.0f}/s); with a recorder {rate_rec:.0f} steps/s")
    for r in results:
        if r.samples < 2:
            print(f"  realtime {1 / r.dt:.0f} Hz: no samples in the window"
                  + (f" (model fault: {r.fault})" if r.fault else ""))
            continue
        print(f"  realtime {1 / r.dt:.0f} Hz: {r.rate:.1f}/s, drift {r.drift_ticks:+.2f}, "
              f"p99 interval {r.interval_p99_us:.0f} us, late "
              f"{100 * float(r.model.get('late_fraction', 'nan')):.2f} %, overruns "
              f"{r.model.get('overruns')}; holds: {r.holds}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
