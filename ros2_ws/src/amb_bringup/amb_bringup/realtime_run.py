"""The realtime leg: ``python -m amb_bringup.realtime_run [MACHINE] [--seconds S] [--dt D]``.

Starts the model in realtime mode and the controller as processes, waits for the end of
the model's warm-up (its realtime clock running), lets the loop settle for a second, then
measures for ``S`` seconds of wall time, from outside, with a probe
that receives every sample (:class:`RealtimeResult`):

- the achieved rate (samples received per wall second) and the drift of the sample
  clock against the wall clock [ticks] over the window;
- the arrival intervals of the samples at the probe (p50 / p99 / max, µs);
- samples never sent (the model caught up an overrun: stamps skipped);

and, from the model's own /diagnostics, its overruns, lost ticks, tick lateness, the
fraction of ticks whose answer was not in by the deadline, and whether this dt can be
held on this machine (step time + round trip; :func:`amb_model.model_node.realtime_budget`).

Targets (printed, never asserted: realtime on a shared machine is a measurement) are
those of ``docs/twin_contract.md`` ("Realtime"). Exit 0 when the loop ran, whether it held
the targets or not and even when the model faulted (a loop whose answers miss their ticks
can run away: that is the measurement, printed as such); 1 when a node died or no sample
came; 2 for a bad machine file.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from amb_model.cdr import header_stamp_ns
from amb_model.lockstep import TWIN_STATUS
from amb_model.machine import Machine, MachineError
from amb_model.realtime import percentiles_us, sleep_lateness

from . import supervisor

MODEL_STATUS = TWIN_STATUS  # the model's loop status
STARTING = (None, "waiting_for_discovery", "handshake", "warm_up")  # before the clock runs
# What "holds real time" means here (docs/twin_contract.md, "Realtime")
TARGETS = {"rate_fraction": 0.999, "drift_ticks": 1.0, "interval_p99_over_dt_us": 300.0,
           "late_fraction": 0.001}


@dataclass
class RealtimeResult:
    """One realtime measurement. Rates per wall second; intervals in µs; ``drift_ticks``
    wall ticks minus sample ticks over the window (seen by the probe); the ``model_*``
    fields are the model's own last status."""

    machine: str
    dt: float  # s
    seconds: float  # s wall of the window
    samples: int = 0
    rate: float = 0.0  # samples per wall second
    drift_ticks: float = 0.0
    skipped: int = 0  # stamps never received within the window
    interval_p50_us: float = 0.0
    interval_p99_us: float = 0.0
    interval_max_us: float = 0.0
    model: dict = field(default_factory=dict)
    # this host without ROS, before the run: a thread sleeping to deadlines dt apart, how
    # late it woke (amb_model.realtime.sleep_lateness); over_300 a fraction
    host: dict = field(default_factory=dict)
    fault: str = ""  # the model's fault, if the loop ran away (answers too late, here)
    problems: list[str] = field(default_factory=list)

    @property
    def holds(self) -> dict[str, bool]:
        """Each target: met or not (none is met by a window without samples)."""
        dt_us = self.dt * 1e6
        late = float(self.model.get("late_fraction", 1.0))
        if self.samples < 2:
            return dict.fromkeys(("fault-free", "rate", "drift", "jitter", "late currents"),
                                 False)
        return {"fault-free": not self.fault,
                "rate": bool(self.rate >= TARGETS["rate_fraction"] / self.dt),
                "drift": bool(abs(self.drift_ticks) <= TARGETS["drift_ticks"]),
                "jitter": bool(self.interval_p99_us - dt_us
                               <= TARGETS["interval_p99_over_dt_us"]),
                "late currents": bool(late <= TARGETS["late_fraction"])}

    def lines(self) -> list[str]:
        m = self.model
        holds = self.holds
        verdict = ("held real time" if all(holds.values()) else
                   "did NOT hold real time (targets missed: "
                   + ", ".join(k for k, v in holds.items() if not v) + ")")
        out = [f"realtime {self.machine} at dt {self.dt * 1e3:g} ms ({1 / self.dt:.0f} Hz), "
               f"{self.seconds:.1f} s wall: {verdict}"]
        if self.samples >= 2:
            out += [f"  rate {self.rate:.1f} samples/s of {1 / self.dt:.0f}; drift "
                    f"{self.drift_ticks:+.2f} ticks; {self.skipped} samples never sent",
                    f"  arrival intervals p50 {self.interval_p50_us:.0f} us, p99 "
                    f"{self.interval_p99_us:.0f} us, max {self.interval_max_us:.0f} us "
                    f"(dt {self.dt * 1e6:.0f} us)"]
        else:
            out.append("  no samples in the measured window: rate, drift and jitter unknown")
        if self.host:
            h = self.host
            out.append(
                f"  this host without ROS: a thread sleeping to deadlines {self.dt * 1e3:g} ms "
                f"apart woke late by p99 {h['late_p99_us']:.0f} us, max "
                f"{h['late_max_us']:.0f} us; over 300 us {100 * h['late_over_300']:.2f} %, "
                f"over a period {100 * h.get('late_over_dt', 0.0):.2f} % of the time "
                f"({h['seconds']:g} s; the twin's cycle waits on four such wake-ups)")
        if m:
            def num(key: str, fmt: str, unit: str, scale: float = 1.0) -> str:
                try:  # a key the model did not report (no tick in its last period)
                    return format(float(m[key]) * scale, fmt) + unit
                except (KeyError, ValueError):
                    return "not reported"

            out.append(
                f"  model: overruns {m.get('overruns')}, skipped {m.get('skipped')}, lost "
                f"ticks {m.get('lost_ticks')}, tick lateness p99 "
                f"{num('lateness_p99_us', '.0f', ' us')}, late currents "
                f"{num('late_fraction', '.2f', ' %', 100)}, round trip p99 "
                f"{num('round_trip_p99_us', '.0f', ' us')}, step p99 "
                f"{num('step_p99_us', '.0f', ' us')} -> smallest dt that holds ~"
                f"{num('realtime_min_dt', '.2g', ' ms', 1e3)}")
        if self.fault:
            out.append(f"  the model FAULTED: {self.fault} - the loop was not held at this dt "
                       "here (a realtime answer that misses its tick is held over, and the "
                       "extra delay destabilised it); the numbers above are up to the fault")
        out += [f"  problem: {p}" for p in self.problems]
        return out

    def write_json(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(asdict(self) | {"holds": self.holds}, indent=2))


class Probe:
    """Receives every sample (monotonic arrival time, stamp) and the model's status.

    The probe shares the two cores with the pair it measures, so it waits on its own
    wait sets (:class:`amb_model.subscription_wait.SubscriptionWait`, a few µs per sample
    against about 70 for an executor's ``spin_once`` here) and reads each sample's stamp
    from its serialized header; /diagnostics is taken every 50 ms."""

    DIAG_PERIOD = 0.05  # s between takes of /diagnostics

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState

        from amb_model.subscription_wait import SubscriptionWait

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("amb_realtime_probe", context=self.context)
        self.arrivals: list[tuple[int, int]] = []  # (monotonic ns, stamp ns)
        self.status: dict[str, str] = {}
        self.faults: list[str] = []
        samples = self.node.create_subscription(
            JointState, "/amb/sensors", lambda _: None,
            QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        diags = self.node.create_subscription(DiagnosticArray, "/diagnostics",
                                              lambda _: None, 50)
        self._samples = SubscriptionWait(samples, self.context)
        self._diags = SubscriptionWait(diags, self.context)

    def _on_diag(self, arr) -> None:
        for s in arr.status:
            if s.name == MODEL_STATUS:
                self.status = {kv.key: kv.value for kv in s.values}
                if self.status.get("fault"):
                    self.faults.append(self.status["fault"])

    def spin_for(self, seconds: float) -> None:
        """Record the samples as they arrive for ``seconds`` [s] of wall time."""
        now = time.monotonic()
        end, next_diag = now + seconds, now
        while now < end:
            cdr = self._samples.wait_one(min(self.DIAG_PERIOD, end - now))
            if cdr is not None:
                self.arrivals.append((time.monotonic_ns(), header_stamp_ns(cdr)))
            now = time.monotonic()
            if now >= next_diag:
                for arr in self._diags.take_all():
                    self._on_diag(arr)
                next_diag = now + self.DIAG_PERIOD

    def close(self) -> None:
        self._samples.close()
        self._diags.close()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def analyse(arrivals: list[tuple[int, int]], dt: float) -> dict:
    """Rate, drift, skipped stamps and arrival-interval percentiles of ``arrivals``
    (monotonic ns, stamp ns) in one window."""
    if len(arrivals) < 2:
        return {}
    t = np.array([a for a, _ in arrivals], dtype=np.int64)
    k = np.array([s for _, s in arrivals], dtype=np.int64) // round(dt * 1e9)
    wall = (t[-1] - t[0]) * 1e-9
    iv = np.diff(t) * 1e-3
    return {"samples": len(t), "seconds": float(wall), "rate": float((len(t) - 1) / wall),
            "drift_ticks": float(wall / dt - float(k[-1] - k[0])),
            "skipped": int(k[-1] - k[0] + 1 - len(np.unique(k))),
            "interval_p50_us": float(np.percentile(iv, 50)),
            "interval_p99_us": float(np.percentile(iv, 99)), "interval_max_us": float(iv.max())}


def host_floor(dt: float, seconds: float) -> dict:
    """This host's wake-up lateness without ROS (:func:`sleep_lateness`, ``seconds`` [s]
    of deadlines ``dt`` [s] apart): p50, p99, max [µs] and the fractions of wake-ups
    over 300 µs and over a whole period late."""
    late_ns = sleep_lateness(dt, max(1, round(seconds / dt)))
    p = percentiles_us(late_ns)
    late = np.array(late_ns, dtype=float) * 1e-3
    return {"seconds": seconds, "late_p50_us": p["p50"], "late_p99_us": p["p99"],
            "late_max_us": p["max"], "late_over_300": float(np.mean(late > 300.0)),
            "late_over_dt": float(np.mean(late > dt * 1e6))}


def measure(machine_path: Path, seconds: float, dt: float | None = None,
            config: Path = Path("config/nodes"), log_dir: Path | None = None,
            settle: float = 1.0, timeout: float = 60.0, say=print,
            host_seconds: float = 3.0) -> RealtimeResult:
    """Run the realtime pair for ``settle`` + ``seconds`` and measure the window; before
    it, ``host_seconds`` of this host's own wake-up lateness (:func:`host_floor`; 0: not
    measured)."""
    machine = Machine.from_yaml(machine_path)
    dt = float(dt or machine.twin.dt or 0.0)
    if not dt > 0:
        raise MachineError(f"{machine_path}: no twin.dt; give --dt")
    res = RealtimeResult(machine=machine.name, dt=dt, seconds=seconds)
    if host_seconds > 0:
        res.host = host_floor(dt, host_seconds)
    common = {"machine": str(Path(machine_path).resolve()), "dt": dt}
    nodes = []
    probe = Probe()
    try:
        nodes.append(supervisor.start_node(
            "model", config, {**common, "mode": "realtime", "initial_offset": [0.0, 0.0],
                              "min_subscribers": 2, "status_period": 0.5},
            log_dir=log_dir))
        nodes.append(supervisor.start_node("controller", config, dict(common), log_dir=log_dir))
        t_end = time.monotonic() + timeout
        while len(probe.arrivals) < 10:
            if time.monotonic() > t_end:
                res.problems.append(f"no samples within {timeout:.0f} s")
                return res
            dead = supervisor.first_exited(nodes)
            if dead is not None:
                res.problems.append(f"{dead.name} exited with {dead.returncode}: "
                                    + " | ".join(dead.tail(5)))
                return res
            probe.spin_for(0.1)
        # the warm-up (samples stepped one by one before the clock starts) is not realtime
        while probe.status.get("state") in STARTING and not probe.faults:
            if time.monotonic() > t_end:
                res.problems.append(f"the model still starting after {timeout:.0f} s: "
                                    f"{probe.status.get('state')}")
                return res
            probe.spin_for(0.1)
        probe.spin_for(settle)
        n0 = len(probe.arrivals)
        say(f"  measuring {seconds:g} s of realtime at {1 / dt:.0f} Hz ...")
        probe.spin_for(seconds)
        window = probe.arrivals[n0:]
        probe.spin_for(0.6)  # the status of the window's end
        for k, v in analyse(window, dt).items():
            setattr(res, k, v)
        res.model = dict(probe.status)
        if probe.faults:  # measured, not a failure of the run: the loop did not hold
            res.fault = probe.faults[0]
        dead = supervisor.first_exited(nodes)
        if dead is not None:
            res.problems.append(f"{dead.name} exited with {dead.returncode} during the run")
    finally:
        codes = supervisor.stop_nodes(nodes)
        probe.close()
    res.problems += [f"{n} exited with {c} at stop" for n, c in codes.items() if c != 0]
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m amb_bringup.realtime_run",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("machine", nargs="?", type=Path,
                    default=Path("examples/rig_1khz_sprung.yaml"))
    ap.add_argument("--seconds", type=float, default=10.0, help="measured window [s]")
    ap.add_argument("--dt", type=float, default=0.0,
                    help="sample period [s] (default: the machine file's twin.dt)")
    ap.add_argument("--out", type=Path, default=Path("out/realtime"),
                    help="directory for realtime.json and the node logs")
    ap.add_argument("--config", type=Path, default=Path("config/nodes"))
    a = ap.parse_args(argv)
    if not a.seconds > 0:
        ap.error("--seconds: must be > 0")
    from amb_model.dds_loopback import use_loopback

    use_loopback()
    os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
    try:
        res = measure(a.machine, a.seconds, a.dt or None, a.config, a.out / "logs")
    except (MachineError, OSError) as exc:
        print(f"realtime run: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    for line in res.lines():
        print(line, flush=True)
    res.write_json(a.out / "realtime.json")
    print(f"  written {a.out / 'realtime.json'}")
    if res.problems:
        print("realtime run: FAILED: " + "; ".join(res.problems))
        return 1
    held = all(res.holds.values())
    print("realtime run: OK (" + ("real time held" if held else
                                  "ran; real time NOT held on this host, as measured above")
          + ")")
    return 0


if __name__ == "__main__":
    sys.exit(main())
