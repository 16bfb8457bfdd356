"""The twin demo: ``python -m amb_analysis.twin_demo [MACHINE] [--out out] [--steps N]``.

On one machine (default ``config/machines/rig_two_bearing.yaml``):

1. plan offline: the Campbell diagram gives the rigid-body critical speeds (modes whose
   whirl at rest lies below the first free-free bending frequency); the run-up goes from
   rest to 1.3 x the highest of them; the sample period is the largest of a few
   candidates for which the sampled loop (``aa.discrete_eigenvalues``) keeps at least
   half the continuous loop's least decay rate over the run-up speeds;
2. start the model (lockstep, rotor resting 40 % of the clearance low), the controller,
   the orbit viewer (``OUT/demo.rrd``) and the analysis node (``OUT/analysis``) as
   processes (:mod:`amb_analysis.bringup`), output captured in ``OUT/logs/``;
3. an in-process client node counts the samples and the peak orbit of each bearing
   (``/amb/sensors``), the worst clearance zone (``/diagnostics``), prints progress, and
   calls every analysis service while the run goes on;
4. stop every node with SIGINT, read the recording back and print the summary.

Exit 0 when everything ran; 1 when a node died (its last output lines are printed), a
step stalled, an analysis failed or the recording is short; 2 for a bad machine file;
130 on Ctrl-C. The nodes are never SIGKILLed unless they ignore SIGINT for 10 s, so the
default Fast DDS transports (shared memory on this host) are kept.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from amb_model.machine import Machine, MachineError

from . import bringup
from .__main__ import critical_speed_lines, mode_table, stability_verdict
from .campbell import Campbell, campbell
from .demo import free_free, natural_frequencies_hz
from .sampled_loop import SampledLoop

RPM = math.pi / 30.0
ANALYSES = ("campbell", "eigen_loci", "unbalance_response", "static_response", "root_locus",
            "sensitivity")
DT_CANDIDATES = (1e-4, 5e-5, 4e-5, 2.5e-5, 2e-5, 1.25e-5, 1e-5)  # s, largest first
OFFSET_SHARE = 0.4  # initial offset as a share of the smallest clearance
TOP_FACTOR = 1.3  # run-up target over the highest rigid-body critical speed
RUNUP_SHARE = 0.9  # share of the run spent accelerating; the rest dwells at the top
DEFAULT_STEPS = 50_000  # ~70 s of lockstep at the ~700 samples/s measured here
# Below the lockstep pair on two cores: the recorder, the analyses and this client.
NICE = {"viewer": 5, "analysis": 10, "client": 5}
# Fast DDS over UDP on loopback, unless set: measured here, shared memory is no faster
# for this loop (~700 samples/s either way) and one shared-memory run in three lost 325
# of 30 000 samples at the recorder (this host keeps stale segments in /dev/shm).
TRANSPORT = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}


def say(text: str = "") -> None:
    print(text, flush=True)


# ---------------------------------------------------------------------------------- plan


@dataclass
class Plan:
    machine: Machine
    path: Path
    campbell: Campbell
    bending_hz: float  # first free-free bending frequency
    rigid_modes: list[int]  # Campbell columns of the forward rigid-body modes
    rigid_critical: list[float]  # rad/s
    top: float  # rad/s
    dt: float
    dt_decay: float  # least decay rate of the sampled loop over 0..top [1/s]
    continuous_decay: float  # least decay rate of the continuous loop over 0..top
    steps: int
    acceleration: float  # rad/s^2
    offset: tuple[float, float]  # m
    clearance: dict[str, float] = field(default_factory=dict)

    settle: float = 0.0  # s, lift-off: see make_plan

    @property
    def lift_steps(self) -> int:
        """Samples of the lift-off (the first settling time); the run-up after them."""
        return min(math.ceil(self.settle / self.dt), self.steps)

    def speed_at(self, k: int) -> float:
        return min(k * self.dt * self.acceleration, self.top)


def rigid_body_modes(result: Campbell, bending_hz: float) -> list[int]:
    """Forward mechanical modes whose whirl at rest is below the first free-free bending
    frequency: the rotor moving as a rigid body on its bearings."""
    return [r["mode"] for r in result.mode_table(0)
            if r["kind"] == "forward mechanical" and 0 < r["whirl_hz"] < bending_hz]


def least_decay_sampled(machine: Machine, speeds: np.ndarray, dt: float) -> float:
    worst = math.inf
    loop = SampledLoop(machine, dt)  # built once for all speeds
    for w in speeds:
        s = loop.eigenvalues(float(w))
        s = s[np.isfinite(s)]
        worst = min(worst, float(-s.real.max()))
    return worst


def make_plan(path: Path, steps: int) -> Plan:
    machine = Machine.from_yaml(path)
    if not machine.magnetic_bearings:
        raise MachineError(f"{path}: no magnetic bearings, nothing to levitate")
    f_ff, _ = natural_frequencies_hz(free_free(machine))
    bending_hz = float(f_ff[0]) if f_ff.size else math.inf
    at_rest = campbell(machine, [0.0])
    rigid = rigid_body_modes(at_rest, bending_hz)
    if not rigid:
        raise MachineError(f"{machine.name}: no rigid-body mode below the first bending "
                           f"frequency {bending_hz:.0f} Hz")
    highest = max(at_rest.whirl[0, j] for j in rigid)  # rad/s
    # the forward whirl of a rigid mode stiffens with speed: sweep well past it
    result = campbell(machine, np.linspace(0.0, 3.0 * highest, 151))
    # every 1x crossing of a rigid mode, the well-damped ones too (they set the run-up)
    crit = [r["speed"] for r in result.crossings() if r["mode"] in rigid]
    if not crit:
        raise MachineError(f"{machine.name}: the rigid-body modes cross no 1x line up to "
                           f"{3 * highest / RPM:.0f} rpm")
    top = TOP_FACTOR * max(crit)
    speeds = np.linspace(0.0, top, 9)
    cont = float(campbell(machine, speeds).decay.min())
    dt = decay = None
    for candidate in DT_CANDIDATES:
        decay = least_decay_sampled(machine, speeds, candidate)
        if decay > 0 and decay >= 0.5 * cont:
            dt = candidate
            break
    if dt is None:
        raise MachineError(f"{machine.name}: the sampled loop is not stable enough at any "
                           f"dt in {DT_CANDIDATES} (least decay {decay:.3g} 1/s at "
                           f"{DT_CANDIDATES[-1]} s)")
    # lift-off: until every closed-loop mode at rest has decayed to 1 %, but no longer than
    # the run-up takes to half the first critical speed; the run-up peak comes after it
    acc = top / (RUNUP_SHARE * steps * dt)
    slowest = float(at_rest.decay[0].min())
    settle = min(math.log(100.0) / slowest if slowest > 0 else math.inf, 0.5 * min(crit) / acc)
    clearance = {b.name: float(b.clearance) for b in machine.magnetic_bearings}
    offset = (0.0, -OFFSET_SHARE * min(clearance.values()))  # resting low, as gravity has it
    return Plan(machine, path, result, bending_hz, rigid, crit, top, dt, decay, cont, steps,
                acc, offset, clearance, settle)


def describe_plan(p: Plan) -> list[str]:
    crit = ", ".join(f"{c / RPM:.0f}" for c in p.rigid_critical)
    t = p.steps * p.dt
    return [
        f"== twin demo: {p.machine.name} ({p.path})",
        "  rigid-body critical speeds (Campbell; modes below the first free-free bending "
        + (f"mode, {p.bending_hz:.0f} Hz" if math.isfinite(p.bending_hz)
           else "mode, none in the model") + f"): {crit} rpm",
        f"  sample period {p.dt * 1e6:g} us: sampled loop least decay {p.dt_decay:.3g} 1/s "
        f"over 0-{p.top / RPM:.0f} rpm (continuous loop {p.continuous_decay:.3g} 1/s)",
        f"  run: lockstep, {p.steps} samples = {t:.3g} s of rotor time; start "
        f"({p.offset[0] * 1e6:.0f}, {p.offset[1] * 1e6:.0f}) um "
        f"({OFFSET_SHARE:.0%} of the clearance), run-up 0 -> {p.top / RPM:.0f} rpm at "
        f"{p.acceleration:.4g} rad/s^2, then dwell",
    ]


# ---------------------------------------------------------------------------------- client


@dataclass
class Peak:
    radius: float = 0.0  # m
    sample: int = -1


class DemoClient:
    """The demo's own ROS node (own context): watches the run, calls the analyses."""

    def __init__(self, plan: Plan) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64
        from std_srvs.srv import Trigger

        self.rclpy, self.Trigger = rclpy, Trigger
        self.plan = plan
        self.dt_ns = round(plan.dt * 1e9)
        self.lift_k = plan.lift_steps
        self.context = rclpy.Context()
        # our own SIGINT/SIGTERM handlers stay: Ctrl-C stops the nodes, then this client
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("amb_twin_demo", context=self.context)
        self.executor = EventsExecutor(context=self.context)  # spin_once only
        self.executor.add_node(self.node)
        qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(JointState, "/amb/sensors", self._on_sample, qos)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)
        self.node.create_subscription(Float64, "/amb/speed", self._on_speed, 10)
        self.samples = 0
        self.last_k = -1
        self.pairs: list[tuple[str, int, int]] | None = None
        self.peaks = {"lift": {}, "run": {}}
        self.zone = {"lift": {}, "run": {}}  # bearing -> (zone, clearance use)
        self.touchdown: dict[str, int] = {}
        self.currents: dict[str, str] = {}
        self.speed = 0.0
        self._prev_sample = 0
        self.clients = {name: self.node.create_client(Trigger, f"/amb_analysis/compute_{name}")
                        for name in ANALYSES}
        self.futures: dict = {}
        self.results: dict[str, dict] = {}

    # callbacks
    def _on_sample(self, msg) -> None:
        st = msg.header.stamp
        k = round((st.sec * 1_000_000_000 + st.nanosec) / self.dt_ns)
        if k <= self.last_k:  # the start-up handshake repeats sample 0
            return
        self.last_k = k
        self.samples += 1
        if self.pairs is None:
            names = list(msg.name)
            bearings = [n[:-2] for n in names if n.endswith(".x")]
            self.pairs = [(b, names.index(f"{b}.x"), names.index(f"{b}.y")) for b in bearings
                          if f"{b}.y" in names]
        pos = msg.position
        peaks = self.peaks["lift" if k < self.lift_k else "run"]
        for b, ix, iy in self.pairs:
            r = math.hypot(pos[ix], pos[iy])
            p = peaks.get(b)
            if p is None:
                peaks[b] = p = Peak()
            if r > p.radius:
                p.radius, p.sample = r, k

    def _on_speed(self, msg) -> None:
        self.speed = msg.data

    def _on_diag(self, arr) -> None:
        values = {st.name: {kv.key: kv.value for kv in st.values} for st in arr.status}
        cur = values.get("amb_model: currents")
        if cur is None:
            return
        self.currents = cur
        phase = "lift" if self._prev_sample < self.lift_k else "run"
        self._prev_sample = int(cur.get("sample", 0))
        for name, v in values.items():
            if not name.startswith("amb_model: bearing ") or "zone" not in v:
                continue
            b = name.removeprefix("amb_model: bearing ")
            use = float(v.get("clearance_use", 0.0))
            if use >= self.zone[phase].get(b, ("A", -1.0))[1]:  # the zone grows with use
                self.zone[phase][b] = (v["zone"], use)
            self.touchdown[b] = max(self.touchdown.get(b, 0), int(v.get("touchdown_samples", 0)))

    # graph
    def spin(self, timeout: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def sensor_readers(self) -> int:
        return self.node.count_subscribers("/amb/sensors")

    def model_seen(self) -> bool:
        return self.node.count_publishers("/amb/sensors") > 0

    def services_ready(self) -> bool:
        return all(c.service_is_ready() for c in self.clients.values())

    def call_analyses(self) -> None:
        for name, client in self.clients.items():
            self.futures[name] = client.call_async(self.Trigger.Request())

    def analyses_done(self) -> bool:
        for name, fut in self.futures.items():
            if name not in self.results and fut.done():
                r = fut.result()
                try:
                    doc = json.loads(r.message)
                except (TypeError, ValueError):
                    doc = {"error": r.message}
                doc["success"] = bool(r.success)
                self.results[name] = doc
        return len(self.results) == len(ANALYSES)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


# ---------------------------------------------------------------------------------- helpers


class DemoFailure(Exception):
    """The demo cannot go on; the message says why."""

    def __init__(self, message: str, node: bringup.NodeProcess | None = None) -> None:
        super().__init__(message)
        self.node = node


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of a process [s] (Linux /proc), None if unknown."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def wait_until_idle(pid: int, timeout: float, quiet: float = 0.02, period: float = 0.2) -> bool:
    """Wait until a process uses less than ``quiet`` s of CPU over ``period`` s (the
    viewer has taken every queued sample), at most ``timeout`` s."""
    deadline = time.monotonic() + timeout
    last = cpu_seconds(pid)
    while last is not None and time.monotonic() < deadline:
        time.sleep(period)  # sampling the CPU clock of a process, not waiting for a guess
        now = cpu_seconds(pid)
        if now is None or now - last < quiet:
            return True
        last = now
    return False


def recorded_orbits(rrd: Path) -> dict[str, int]:
    """Orbit samples per bearing in a rerun recording."""
    import rerun.chunk as rc

    counts: dict[str, int] = {}
    for c in rc.RrdReader(str(rrd)).stream().to_chunks():
        path = str(c.entity_path)
        if path.startswith("/orbit/"):
            b = path.removeprefix("/orbit/")
            counts[b] = counts.get(b, 0) + int(c.num_rows)
    return counts


def _analysis_overrides(config: Path, plan: Plan, out: Path) -> dict:
    import yaml

    over = {"machine": str(plan.path.resolve()), "output_dir": str((out / "analysis").resolve())}
    try:
        p = yaml.safe_load((config / bringup.NODES["analysis"][1]).read_text())
        vmax = float(p["/**"]["ros__parameters"].get("speed_max_rpm", 0.0))
    except (OSError, KeyError, TypeError, ValueError):
        vmax = 0.0
    if vmax < 1.2 * plan.top / RPM:  # the sweep covers the run-up and more
        over["speed_max_rpm"] = float(math.ceil(1.5 * plan.top / RPM / 1000.0) * 1000.0)
    return over


# ---------------------------------------------------------------------------------- run


@dataclass
class Run:
    nodes: list[bringup.NodeProcess] = field(default_factory=list)
    client: DemoClient | None = None
    t_start: float = 0.0
    t_first: float | None = None
    t_end: float | None = None
    codes: dict[str, int] = field(default_factory=dict)
    recorded: dict[str, int] | None = None
    problems: list[str] = field(default_factory=list)


def start_nodes(plan: Plan, out: Path, config: Path, run: Run) -> None:
    machine = str(plan.path.resolve())
    logs = out / "logs"
    common = {"machine": machine, "dt": plan.dt}
    spec = {
        "analysis": _analysis_overrides(config, plan, out),
        "viewer": {"output": str((out / "demo.rrd").resolve())},
        "controller": dict(common),
        "model": {**common, "mode": "lockstep", "initial_offset": list(plan.offset),
                  "initial_speed": 0.0, "speed": plan.top, "acceleration": plan.acceleration,
                  "speed_resolution": max(1.0, plan.top / 1000.0), "max_steps": plan.steps,
                  "min_subscribers": 3},  # controller, viewer and this demo's client
    }
    for name, over in spec.items():
        run.nodes.append(bringup.start_node(name, config, over, log_dir=logs,
                                            nice=NICE.get(name, 0)))
    os.nice(NICE["client"])  # after the start: the nodes do not inherit it
    say("  started " + ", ".join(f"{n.name} (pid {n.pid})" for n in run.nodes)
        + f"; node output in {logs}/")


def supervise(plan: Plan, run: Run, discovery_timeout: float, stall_timeout: float) -> None:
    """Spin the client until every sample arrived and every analysis answered."""
    c = run.client
    t0 = run.t_start
    discovered = False
    last_check = 0.0
    last_count, last_progress = 0, time.monotonic()
    marks = [int(plan.steps * f) for f in (0.25, 0.5, 0.75)]
    while True:
        c.spin(0.05)
        now = time.monotonic()
        if c.samples and run.t_first is None:
            run.t_first = now
        if now - last_check < 0.1 and c.samples < plan.steps:
            continue
        last_check = now
        dead = bringup.first_exited(run.nodes)
        if dead is not None:
            raise DemoFailure(f"{dead.name} (pid {dead.pid}) exited with code "
                              f"{dead.returncode}", dead)
        if not c.futures and c.services_ready():
            c.call_analyses()
        if not discovered:
            if c.model_seen() and c.sensor_readers() >= 3 and c.samples:
                discovered = True
                say(f"  discovery: every node up and matched after {now - t0:.1f} s; "
                    f"lockstep running")
            elif now - t0 > discovery_timeout:
                missing = [w for w, ok in (("model", c.model_seen()),
                                           ("readers of /amb/sensors",
                                            c.sensor_readers() >= 3),
                                           ("analysis services", c.services_ready())) if not ok]
                raise DemoFailure(f"discovery timed out after {discovery_timeout:.0f} s "
                                  f"(missing: {', '.join(missing) or 'first sample'})")
            continue
        if c.samples != last_count:
            last_count, last_progress = c.samples, now
        elif now - last_progress > stall_timeout:
            raise DemoFailure(f"no new sample for {stall_timeout:.0f} s at sample {c.samples}")
        while marks and c.samples >= marks[0]:
            marks.pop(0)
            rate = c.samples / max(now - run.t_first, 1e-9)
            say(f"  progress: {c.speed / RPM:6.0f} rpm, {c.samples}/{plan.steps} samples "
                f"({rate:.0f} samples/s)")
        if c.samples >= plan.steps and run.t_end is None:
            run.t_end = now
            rate = c.samples / max(now - run.t_first, 1e-9)
            say(f"  run done: {c.samples} samples in {now - run.t_first:.1f} s "
                f"({rate:.0f} samples/s)" + ("" if c.analyses_done()
                                             else "; waiting for the analyses"))
        if c.samples >= plan.steps and c.analyses_done():
            return


def stop_all(run: Run, reported: str | None = None) -> None:
    viewer = next((n for n in run.nodes if n.name == "viewer"), None)
    if viewer is not None and viewer.alive() and run.t_end is not None:
        wait_until_idle(viewer.pid, timeout=20.0)  # let it take the last queued samples
    run.codes = bringup.stop_nodes(run.nodes, say=lambda t: say(f"  {t}"))
    say("  stopped: " + ", ".join(f"{k} exit {v}" for k, v in run.codes.items()))
    for n in run.nodes:
        if n.returncode not in (0, None) and n.name != reported:
            run.problems.append(f"{n.name} exited with code {n.returncode}")
            say(f"  --- last output of {n.name} ({n.log_path}):")
            for line in n.tail():
                say(f"  | {line}")


# ---------------------------------------------------------------------------------- summary


def _um(x: float) -> str:
    return f"{x * 1e6:.1f}"


def _table(rows: list[list[str]], header: list[str], indent: str = "    ") -> list[str]:
    cells = [header] + rows
    w = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w[i]) if i == 0 else c.rjust(w[i]) for i, c in enumerate(r))
             for r in cells]
    lines.insert(1, "  ".join("-" * x for x in w))
    return [indent + line for line in lines]


def summary_lines(plan: Plan, run: Run, out: Path) -> list[str]:
    c = run.client
    res = c.results if c else {}
    lines = ["", f"== summary: {plan.machine.name}"]
    # modes
    rows = plan.campbell.mode_table(0)
    mech = [r for r in rows if "controller" not in r["kind"]][:6]
    lines.append("  closed-loop modes at rest (lowest mechanical; rigid-body: "
                 + ", ".join(str(j) for j in plan.rigid_modes) + "):")
    lines += ["    " + t for t in mode_table(mech).splitlines()]
    # critical speeds and stability
    camp = res.get("campbell", {})
    if camp.get("success"):
        crit = camp["summary"]["critical_speeds_rpm"]
        text = ", ".join(f"{x:.0f}" for x in crit) or "none"
        lines.append(f"  critical speeds (analysis node): {text} rpm; rigid-body: "
                     + ", ".join(f"{x / RPM:.0f}" for x in plan.rigid_critical) + " rpm")
        camp_json = next((f for f in camp.get("files", []) if f.endswith(".json")), None)
        if camp_json:
            try:
                doc = json.loads(Path(camp_json).read_text())
                span = doc["speeds_rpm"]
                lines.append(f"  stability (analysis node): "
                             f"{'STABLE' if doc['stable_everywhere'] else 'UNSTABLE'} over "
                             f"{span[0]:.0f}-{span[1]:.0f} rpm, least decay "
                             f"{doc['min_decay']:.3g} 1/s")
            except (OSError, KeyError, ValueError):
                pass
    else:
        lines.append(f"  {critical_speed_lines(plan.campbell)} "
                     f"(offline; analysis node: {camp.get('error', 'no answer')})")
    lines.append(f"  stability (offline): {stability_verdict(plan.campbell)}")
    lines.append(f"  sampled loop at dt {plan.dt * 1e6:g} us: least decay "
                 f"{plan.dt_decay:.3g} 1/s over 0-{plan.top / RPM:.0f} rpm")
    rl = res.get("root_locus", {})
    if rl.get("success"):
        lim = rl["summary"]["stability_limits"]
        lines.append("  root locus at rest: loop gain factors where stability changes: "
                     + (", ".join(f"{g:.3g}" for g in lim) or "none in the range"))
    # sensitivity
    sens = res.get("sensitivity", {})
    if sens.get("success"):
        lines.append("  sensitivity (ISO 14839-3): " + "; ".join(
            f"{b} peak {v['peak']:.2f} at {v['peak_frequency_hz']:.0f} Hz, zone {v['zone']}"
            for b, v in sens["summary"].items()))
    unb = res.get("unbalance_response", {})
    if unb.get("success"):
        lines.append("  unbalance response peaks: " + "; ".join(
            f"node {p['node']} {_um(p['amplitude_m'])} um at {p['speed_rpm']:.0f} rpm"
            for p in unb["summary"]["peaks"]))
    st = res.get("static_response", {})
    if st.get("success"):
        lines.append(f"  static response: largest displacement "
                     f"{st['summary']['max_displacement_m'] * 1e6:.3f} um")
    el = res.get("eigen_loci", {})
    if el.get("success"):
        lines.append(f"  eigen loci: {el['summary']['n_modes']} closed-loop modes tracked")
    failed = [f"{n}: {d.get('error', '?')}" for n, d in res.items() if not d.get("success")]
    missing = [n for n in ANALYSES if n not in res]
    # run
    if c is not None:
        span = (run.t_end or time.monotonic()) - (run.t_first or time.monotonic())
        cur = c.currents
        lines.append(f"  run: {c.samples}/{plan.steps} samples ({c.samples * plan.dt:.3g} s "
                     f"rotor time) in {span:.1f} s wall "
                     f"({c.samples / max(span, 1e-9):.0f} samples/s); late "
                     f"{cur.get('late', '?')}, missing {cur.get('missing', '?')}")
        rows = []
        for b, cl in plan.clearance.items():
            lift = c.peaks["lift"].get(b, Peak())
            peak = c.peaks["run"].get(b, Peak())
            zl = c.zone["lift"].get(b, ("-", 0.0))[0]
            zr = c.zone["run"].get(b, ("-", 0.0))[0]
            rows.append([b, _um(cl), f"{_um(lift.radius)} ({lift.radius / cl:.0%})", zl,
                         f"{_um(peak.radius)} ({peak.radius / cl:.1%})",
                         f"{plan.speed_at(peak.sample) / RPM:.0f}" if peak.sample >= 0 else "-",
                         zr, str(c.touchdown.get(b, 0))])
        lines.append(f"  peak orbit vs clearance (lift-off: the first {plan.settle * 1e3:.0f} ms,"
                     f" up to {plan.speed_at(plan.lift_steps) / RPM:.0f} rpm; zones from "
                     f"/diagnostics):")
        lines += _table(rows, ["bearing", "clearance [um]", "lift-off peak [um]", "zone",
                               "run-up peak [um]", "at [rpm]", "zone", "touchdown"])
    # files
    rrd = out / "demo.rrd"
    if run.recorded is not None:
        lines.append(f"  orbits: {rrd} ("
                     + ", ".join(f"{b}: {n} samples" for b, n in sorted(run.recorded.items()))
                     + ")")
    n_files = sum(len(d.get("files", [])) for d in res.values())
    lines.append(f"  analyses: {len(res) - len(failed)}/{len(ANALYSES)} answered, "
                 f"{n_files} files in {out / 'analysis'}")
    for text in failed:
        lines.append(f"  analysis FAILED: {text}")
    if missing:
        lines.append(f"  analyses not answered: {', '.join(missing)}")
    return lines


# ---------------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m amb_analysis.twin_demo",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("machine", nargs="?", type=Path,
                    default=Path("config/machines/rig_two_bearing.yaml"))
    ap.add_argument("--out", type=Path, default=Path("out"), help="output directory")
    ap.add_argument("--steps", type=int, default=DEFAULT_STEPS,
                    help=f"lockstep samples of the run (default {DEFAULT_STEPS}); the run-up "
                         "always reaches the top speed")
    ap.add_argument("--config", type=Path, default=Path("config/nodes"),
                    help="directory of the node parameter files")
    ap.add_argument("--timeout", type=float, default=60.0,
                    help="discovery timeout and longest pause between samples [s]")
    a = ap.parse_args(argv)
    if a.steps < 100:
        ap.error("--steps: need at least 100 samples")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    for k, v in TRANSPORT.items():  # for this client and, inherited, for every node
        os.environ.setdefault(k, v)
    t_wall = time.monotonic()
    try:
        plan = make_plan(a.machine, a.steps)
    except (MachineError, OSError) as exc:
        print(f"twin demo: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    for line in describe_plan(plan):
        say(line)
    a.out.mkdir(parents=True, exist_ok=True)
    rrd = a.out / "demo.rrd"
    rrd.unlink(missing_ok=True)

    def terminate(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminate)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    run = Run(t_start=time.monotonic())
    code = 0
    reported = None
    try:
        run.client = DemoClient(plan)
        start_nodes(plan, a.out, a.config, run)
        supervise(plan, run, a.timeout, a.timeout)
    except DemoFailure as exc:
        code = 1
        run.problems.append(str(exc))
        say(f"twin demo: FAILED: {exc}")
        if exc.node is not None:
            reported = exc.node.name
            say(f"  --- last output of {exc.node.name} ({exc.node.log_path}):")
            for line in exc.node.tail():
                say(f"  | {line}")
    except KeyboardInterrupt:
        code = 130
        say("twin demo: interrupted")
    finally:
        stop_all(run, reported)
        if run.client is not None:
            run.client.analyses_done()  # collect the answers that came in
            run.client.close()
    if rrd.exists():
        try:
            run.recorded = recorded_orbits(rrd)
        except Exception as exc:  # a broken recording is reported, not raised
            run.problems.append(f"{rrd} does not read back: {exc}")
    for line in summary_lines(plan, run, a.out):
        say(line)
    c = run.client
    if code == 0:
        res = c.results
        if any(not d.get("success") for d in res.values()):
            run.problems.append("an analysis failed")
        if run.recorded is None:
            run.problems.append(f"no recording at {rrd}")
        elif set(run.recorded) != set(plan.clearance) or \
                min(run.recorded.values()) < plan.steps:
            run.problems.append(f"the recording has {run.recorded} orbit samples, "
                                f"expected {plan.steps} per bearing")
        if run.problems:
            code = 1
    say(f"  wall time {time.monotonic() - t_wall:.1f} s")
    if code == 0:
        say("twin demo: OK")
    elif code == 1:
        say("twin demo: FAILED: " + "; ".join(dict.fromkeys(run.problems)))
    return code


if __name__ == "__main__":
    sys.exit(main())
