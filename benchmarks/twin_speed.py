"""Twin speed: lockstep steps per wall second against the topic round-trip limit measured
in the same run, core step compute times, realtime mode at 1 kHz (rate and jitter).

Prints numbers, asserts nothing. Targets: lockstep >= half of 1 / round trip; model and
controller step compute time each < 20 us. Run: .venv/bin/python benchmarks/twin_speed.py
"""

from __future__ import annotations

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

MACHINE = (REPO / "config/machines/rig_two_bearing.yaml")
if not MACHINE.exists():
    MACHINE = rh.MACHINE


def pct(x, qs=(50, 90, 99, 99.9)):
    return "  ".join(f"p{q:g} {np.percentile(x, q):8.1f}" for q in qs)


def core_times(machine_path: Path, dt: float = 1e-4, n: int = 20000) -> None:
    from amb_analysis.simulate import make_pair
    from amb_model.machine import Machine

    m = Machine.from_yaml(machine_path)
    for law in ("linear", "nonlinear"):
        twin, bank = make_pair(m, dt, actuator_law=law, initial_offset=1e-4 + 0j,
                               input_delay_steps=1)
        tm, tc = np.empty(n), np.empty(n)
        pc = time.perf_counter
        for k in range(n):
            t0 = pc()
            y = twin.measure()
            t1 = pc()
            u = bank.step(y)
            t2 = pc()
            twin.step(u)
            t3 = pc()
            tm[k] = (t1 - t0) + (t3 - t2)
            tc[k] = t2 - t1
        print(f"core step [us], {law} actuator, {twin.plant.sensed.n_states} plant states, "
              f"{bank.n_axes} axes:")
        print(f"  model  (measure + step): {pct(tm[100:] * 1e6)}")
        print(f"  control (bank.step):     {pct(tc[100:] * 1e6)}")


def main() -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    print(f"machine: {MACHINE.relative_to(REPO)}")
    core_times(MACHINE)
    tmp = Path(tempfile.mkdtemp(prefix="twin_speed_"))
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp, dom)
    probe = rh.Probe(dom, "bench")
    from amb_model.machine import Machine

    names = Machine.from_yaml(MACHINE).axis_names
    dt = 1e-4

    # 1) round trip through the controller node: probe -> /amb/sensors -> controller -> back
    ctrl = rh.NodeProcess("amb_controller.controller_node",
                          {"machine": str(MACHINE), "dt": dt, "watchdog_timeout": 5.0},
                          tmp, env, name="ctrl_rt")
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = probe.node.create_publisher(JointState, "/amb/sensors", qos)
    got = []
    sub = probe.node.create_subscription(JointState, "/amb/currents",
                                         lambda m: got.append(m.header.stamp.nanosec), qos)
    probe.spin_until(lambda: pub.get_subscription_count() > 0
                     and probe.node.count_publishers("/amb/currents") > 0, 30, "controller")
    msg = JointState(name=names, position=[0.0] * len(names))
    rts = []
    for k in range(1, 1501):
        msg.header.stamp.nanosec = k
        t0 = time.perf_counter()
        pub.publish(msg)
        while not got or got[-1] != k:
            probe.executor.spin_once(timeout_sec=0.5)
            if time.perf_counter() - t0 > 2:
                break
        rts.append(time.perf_counter() - t0)
    rts = np.array(rts[100:]) * 1e6
    ctrl.stop()
    probe.node.destroy_subscription(sub)
    probe.node.destroy_publisher(pub)
    rt_med = float(np.median(rts))
    print(f"topic round trip probe -> controller node -> probe [us]: {pct(rts)}")

    # 2) lockstep: model + controller, rate from the model's own step counter
    diags = probe.record(DiagnosticArray, "/diagnostics", keep=lambda a: (time.monotonic(),
                                                                          rh.diagnostic_values(a)))
    n_steps = 20000
    ctrl = rh.NodeProcess("amb_controller.controller_node", {"machine": str(MACHINE), "dt": dt},
                          tmp, env, name="ctrl_ls")
    model = rh.NodeProcess("amb_model.model_node",
                           {"machine": str(MACHINE), "dt": dt, "max_steps": n_steps,
                            "initial_offset": [1e-4, 0.0]}, tmp, env, name="model_ls")

    def steps():
        s = [(t, int(d["amb_model: twin"]["steps"])) for t, d in diags
             if "amb_model: twin" in d]
        return s

    probe.spin_until(lambda: any(n >= n_steps for _, n in steps()), 300, "lockstep run",
                     watch=(model, ctrl))
    s = [x for x in steps() if 0 < x[1] < n_steps]
    (t0, n0), (t1, n1) = s[0], s[-1]
    rate = (n1 - n0) / (t1 - t0)
    late = [d["amb_model: twin"] for _, d in diags if "amb_model: twin" in d][-1]
    model.stop()
    ctrl.stop()
    print(f"lockstep: {rate:8.0f} steps per wall s ({n1 - n0} steps), late {late['late']}, "
          f"missing {late['missing']}")
    print(f"  round-trip limit 1/median rt = {1e6 / rt_med:8.0f} /s; lockstep / limit = "
          f"{rate * rt_med / 1e6:.2f} (target >= 0.5); real-time factor at dt {dt} s = "
          f"{rate * dt:.3f}")

    # 3) realtime at 1 kHz: arrival times of the samples at the probe, model's late counts
    diags.clear()
    arrivals = probe.record(JointState, "/amb/sensors", keep=lambda m: time.perf_counter())
    ctrl = rh.NodeProcess("amb_controller.controller_node",
                          {"machine": str(MACHINE), "dt": 1e-3}, tmp, env, name="ctrl_rt1k")
    model = rh.NodeProcess("amb_model.model_node",
                           {"machine": str(MACHINE), "dt": 1e-3, "mode": "realtime"},
                           tmp, env, name="model_rt1k")
    probe.spin_until(lambda: len(arrivals) > 200, 60, "realtime samples", watch=(model, ctrl))
    arrivals.clear()
    t_start = time.perf_counter()
    probe.spin_until(lambda: time.perf_counter() - t_start > 5.0, 10, "5 s of realtime")
    a = np.array(arrivals)
    periods = np.diff(a) * 1e6
    cur = [d["amb_model: twin"] for _, d in diags if "amb_model: twin" in d]
    model.stop()
    ctrl.stop()
    probe.close()
    print(f"realtime 1 kHz: achieved {len(a) / (a[-1] - a[0]):7.1f} samples/s over "
          f"{a[-1] - a[0]:.1f} s")
    print(f"  sample period at the probe [us]: {pct(periods)}  max {periods.max():.0f}")
    print(f"  |period - 1000 us| [us]: {pct(np.abs(periods - 1000))}")
    if cur:
        print(f"  model: late {cur[-1]['late']}, missing {cur[-1]['missing']}, "
              f"steps {cur[-1]['steps']}")


if __name__ == "__main__":
    main()
