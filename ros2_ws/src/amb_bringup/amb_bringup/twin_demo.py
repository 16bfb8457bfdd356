"""The twin demo: ``python -m amb_bringup.twin_demo [MACHINE] [--out out] [--steps N]``.

On one machine (default ``config/machines/rig_two_bearing.yaml``):

1. plan offline (:func:`amb_analysis.run_plan.make_plan`): the rigid-body critical
   speeds, a run-up from rest to 1.3 x the highest of them, and the largest sample period
   at which the sampled loop stays stable enough;
2. start the model (lockstep, rotor resting 40 % of the clearance low), the controller,
   the orbit viewer (``OUT/demo.rrd``), the analysis node (``OUT/analysis``) and, with
   ``--bag PATH``, the rosbag2 recorder, as processes (:mod:`amb_bringup.supervisor`),
   output captured in ``OUT/logs/``. The model waits for every recorder (the viewer, the
   bag recorder and this demo's client) before it starts and never runs further ahead of
   the slowest than its ``recorder_window``;
3. this demo's client (:mod:`amb_bringup.demo_client`) follows the run, prints progress
   and calls every analysis service meanwhile;
4. once every recorder has acknowledged the last sample, stop every node with SIGINT,
   read the recorders' accounts (``OUT/recording/*.json``) and the recording back, and
   print the summary (:mod:`amb_bringup.demo_summary`).

Exit 0 when everything ran and nothing was lost; 1 when a node died (its last output
lines are printed), a step stalled, an analysis failed, the model stepped a sample without
its answer or reported a fault, the rotor touched down, or a recorder lost or missed a
sample; 2 for a bad machine file; 130 on Ctrl-C. The nodes are never SIGKILLed unless
they ignore SIGINT for 10 s.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import sys
import time
from pathlib import Path

from amb_analysis.run_plan import RPM, Plan, describe_plan, make_plan
from amb_model.machine import MachineError

from . import supervisor
from .demo_client import NAME as CLIENT_NAME
from .demo_client import DemoClient
from .demo_summary import Run, read_account, summary_lines, verdict

DEFAULT_STEPS = 50_000  # ~70 s of lockstep at the ~700 samples/s measured here
# Below the lockstep pair on two cores: the recorders, the analyses and this client.
NICE = {"viewer": 5, "bag": 5, "analysis": 10, "client": 5}
# Fast DDS over UDP on loopback, unless set: measured here, shared memory is no faster
# for this loop (~700 samples/s either way) and one shared-memory run in three lost 325
# of 30 000 samples at the recorder (this host keeps stale segments in /dev/shm).
TRANSPORT = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
RECORDER_NAMES = {"viewer": "orbit_viewer", "bag": "bag_recorder"}
# s wall the model waits for an answer before it calls it missing: this loaded 2-core
# machine stalls for more than the nodes' 0.2 s default (a model that steps on after the
# timeout then runs samples without their answer, and the demo fails)
CURRENT_TIMEOUT = 5.0


def say(text: str = "") -> None:
    print(text, flush=True)


class DemoFailure(Exception):
    """The demo cannot go on; the message says why."""

    def __init__(self, message: str, node: supervisor.NodeProcess | None = None) -> None:
        super().__init__(message)
        self.node = node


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
    from amb_model.safe_yaml import load_file

    over = {"machine": str(plan.path.resolve()), "output_dir": str((out / "analysis").resolve())}
    try:
        p = load_file(config / supervisor.NODES["analysis"][1])  # bounded, regular files only
        vmax = float(p["/**"]["ros__parameters"].get("speed_max_rpm", 0.0))
    except (OSError, KeyError, TypeError, ValueError):
        vmax = 0.0
    if vmax < 1.2 * plan.top / RPM:  # the sweep covers the run-up and more
        over["speed_max_rpm"] = float(math.ceil(1.5 * plan.top / RPM / 1000.0) * 1000.0)
    return over


def account_path(out: Path, recorder: str) -> Path:
    """Where a recorder writes its account of the run."""
    return (out / "recording" / f"{recorder}.json").resolve()


def recorder_names(bag: Path | None) -> list[str]:
    """Every recorder of the run: the viewer, the bag recorder (with ``--bag``), the client."""
    return [RECORDER_NAMES["viewer"]] + ([RECORDER_NAMES["bag"]] if bag else []) \
        + [CLIENT_NAME]


def start_nodes(plan: Plan, out: Path, config: Path, run: Run, bag: Path | None) -> None:
    machine = str(plan.path.resolve())
    logs = out / "logs"
    common = {"machine": machine, "dt": plan.dt}
    recorders = recorder_names(bag)
    spec = {
        "analysis": _analysis_overrides(config, plan, out),
        "viewer": {"output": str((out / "demo.rrd").resolve()),
                   "recorder_name": RECORDER_NAMES["viewer"],
                   "summary_path": str(account_path(out, RECORDER_NAMES["viewer"]))},
    }
    if bag is not None:
        spec["bag"] = {"output": str(bag.resolve()), "recorder_name": RECORDER_NAMES["bag"],
                       "summary_path": str(account_path(out, RECORDER_NAMES["bag"]))}
    spec["controller"] = dict(common)
    # readers of /amb/sensors: the controller and every recorder
    spec["model"] = {**common, "mode": "lockstep", "initial_offset": list(plan.offset),
                     "initial_speed": 0.0, "speed": plan.top, "acceleration": plan.acceleration,
                     "speed_resolution": max(1.0, plan.top / 1000.0), "max_steps": plan.steps,
                     "min_subscribers": 1 + len(recorders), "recorders": len(recorders),
                     "current_timeout": CURRENT_TIMEOUT}
    for name, over in spec.items():
        run.nodes.append(supervisor.start_node(name, config, over, log_dir=logs,
                                               nice=NICE.get(name, 0)))
    os.nice(NICE["client"])  # after the start: the nodes do not inherit it
    say("  started " + ", ".join(f"{n.name} (pid {n.pid})" for n in run.nodes)
        + f"; node output in {logs}/")


def supervise(plan: Plan, run: Run, discovery_timeout: float, stall_timeout: float,
              readers: int) -> None:
    """Spin the client until the last sample arrived and every analysis answered."""
    c = run.client
    t0 = run.t_start
    discovered = False
    last_check = 0.0
    last_newest, last_progress = -1, time.monotonic()
    marks = [int(plan.steps * f) for f in (0.25, 0.5, 0.75)]
    last_k = plan.steps - 1
    while True:
        c.spin(0.05)
        now = time.monotonic()
        if c.samples and run.t_first is None:
            run.t_first = now
        if now - last_check < 0.1 and c.newest < last_k:
            continue
        last_check = now
        dead = supervisor.first_exited(run.nodes)
        if dead is not None:
            raise DemoFailure(f"{dead.name} (pid {dead.pid}) exited with code "
                              f"{dead.returncode}", dead)
        if not c.futures and c.services_ready():
            c.call_analyses()
        if not discovered:
            if c.model_seen() and c.sensor_readers() >= readers and c.samples:
                discovered = True
                say(f"  discovery: every node up and matched after {now - t0:.1f} s; "
                    f"lockstep running")
            elif now - t0 > discovery_timeout:
                missing = [w for w, ok in (("model", c.model_seen()),
                                           ("readers of /amb/sensors",
                                            c.sensor_readers() >= readers),
                                           ("analysis services", c.services_ready())) if not ok]
                raise DemoFailure(f"discovery timed out after {discovery_timeout:.0f} s "
                                  f"(missing: {', '.join(missing) or 'first sample'})")
            continue
        if c.newest != last_newest:
            last_newest, last_progress = c.newest, now
        elif now - last_progress > stall_timeout and c.newest < last_k:
            raise DemoFailure(f"no new sample for {stall_timeout:.0f} s at sample "
                              f"{c.newest} (model state: {c.currents.get('state', '?')})")
        while marks and c.newest >= marks[0]:
            marks.pop(0)
            rate = c.samples / max(now - run.t_first, 1e-9)
            say(f"  progress: {c.speed / RPM:6.0f} rpm, {c.newest + 1}/{plan.steps} samples "
                f"({rate:.0f} samples/s)")
        if c.newest >= last_k and run.t_end is None:
            run.t_end = now
            rate = c.samples / max(now - run.t_first, 1e-9)
            say(f"  run done: {c.newest + 1} samples in {now - run.t_first:.1f} s "
                f"({rate:.0f} samples/s)" + ("" if c.analyses_done()
                                             else "; waiting for the analyses"))
        if c.newest >= last_k and c.analyses_done():
            return


def wait_for_recorders(plan: Plan, run: Run, recorders: list[str], timeout: float) -> None:
    """Until every recorder acknowledged the last sample and the model's status counts
    every step (its final counts); a recorder that does not is a problem, not a hang."""
    c = run.client
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        behind = c.acked_through(recorders, plan.steps - 1)
        try:
            final = int(c.currents.get("steps", -1)) >= plan.steps
        except ValueError:
            final = False
        if not behind and final:
            return
        if supervisor.first_exited(run.nodes) is not None:
            break
        c.spin(0.05)
    behind = c.acked_through(recorders, plan.steps - 1)
    if behind:
        run.problems.append("no acknowledgement of the last sample from " + ", ".join(
            f"{n} (newest {round(c.acks[n] / c.dt_ns) if n in c.acks else 'none'})"
            for n in behind))
    else:
        run.problems.append("the model's final status (steps = "
                            f"{plan.steps}) did not arrive")


def stop_all(run: Run, reported: str | None = None) -> None:
    run.codes = supervisor.stop_nodes(run.nodes, say=lambda t: say(f"  {t}"))
    say("  stopped: " + ", ".join(f"{k} exit {v}" for k, v in run.codes.items()))
    for n in run.nodes:
        if n.returncode not in (0, None) and n.name != reported:
            run.problems.append(f"{n.name} exited with code {n.returncode}")
            say(f"  --- last output of {n.name} ({n.log_path}):")
            for line in n.tail():
                say(f"  | {line}")


def _fresh(path: Path, what: str) -> None:
    """Remove the previous run's output at ``path`` (a file or a bag directory)."""
    if path.is_dir():
        if not (path / "metadata.yaml").exists() and any(path.iterdir()):
            raise DemoFailure(f"{what} {path} exists and is not a bag: not removing it")
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m amb_bringup.twin_demo",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("machine", nargs="?", type=Path,
                    default=Path("config/machines/rig_two_bearing.yaml"))
    ap.add_argument("--out", type=Path, default=Path("out"), help="output directory")
    ap.add_argument("--steps", type=int, default=DEFAULT_STEPS,
                    help=f"lockstep samples of the run (default {DEFAULT_STEPS}); the run-up "
                         "always reaches the top speed")
    ap.add_argument("--bag", type=Path,
                    help="also record every twin topic to this MCAP rosbag2 directory "
                         "(replaced if it holds a previous bag)")
    ap.add_argument("--config", type=Path, default=Path("config/nodes"),
                    help="directory of the node parameter files")
    ap.add_argument("--timeout", type=float, default=60.0,
                    help="discovery timeout and longest pause between samples [s]")
    a = ap.parse_args(argv)
    if a.steps < 100:
        ap.error("--steps: need at least 100 samples")
    from amb_model.dds_loopback import use_loopback

    use_loopback()  # the loopback Fast DDS profile, for our own participant too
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
    recorders = recorder_names(a.bag)
    try:
        _fresh(rrd, "recording")
        for name in recorders:
            _fresh(account_path(a.out, name), "account")
        if a.bag is not None:
            _fresh(a.bag, "bag")
    except DemoFailure as exc:
        print(f"twin demo: {exc}", file=sys.stderr)
        return 2

    def terminate(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminate)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    run = Run(t_start=time.monotonic())
    code = 0
    reported = None
    try:
        run.client = DemoClient(plan)
        start_nodes(plan, a.out, a.config, run, a.bag)
        supervise(plan, run, a.timeout, a.timeout, readers=1 + len(recorders))
        wait_for_recorders(plan, run, recorders, a.timeout)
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
    c = run.client
    if c is not None:
        run.recorders[CLIENT_NAME] = c.recorder.summary()
        for name in recorders:
            if name != CLIENT_NAME:
                run.recorders[name] = read_account(account_path(a.out, name))
    if rrd.exists():
        try:
            run.recorded = recorded_orbits(rrd)
        except Exception as exc:  # a broken recording is reported, not raised
            run.problems.append(f"{rrd} does not read back: {exc}")
    for line in summary_lines(plan, run, a.out):
        say(line)
    if a.bag is not None and c is not None:
        say(f"  bag: {a.bag} (MCAP rosbag2; every twin topic)")
    if code == 0:
        run.problems += verdict(plan, run, rrd)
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
