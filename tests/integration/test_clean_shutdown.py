"""Clean shutdown, always: every node stopped by SIGINT at a random moment after it is up
exits 0, AMB_SHUTDOWN_STOPS times each (default 6; `make fuzz` runs 50).

The model and controller are stopped as running pairs (lockstep stepping, answers in
flight), in random order; the analysis node and the orbit viewer alone. Processes start
in parallel batches; a node counts as up once its /rosout publisher is discovered (and, for
the model and the controller, once it has logged its first line)."""

from __future__ import annotations

import contextlib
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

import ros_harness as rh  # noqa: E402

STOPS = int(os.environ.get("AMB_SHUTDOWN_STOPS", "6"))
BATCH = 3  # groups started together


def _group(kind: str, workdir, env) -> list[rh.NodeProcess]:
    machine = str(rh.MACHINE)
    if kind == "twin":
        return [rh.NodeProcess("amb_controller.controller_node", {"machine": machine},
                               workdir, env),
                rh.NodeProcess("amb_model.model_node", {"machine": machine,
                                                        "status_period": 0.05}, workdir, env)]
    if kind == "analysis":
        return [rh.NodeProcess("amb_analysis.analysis_node",
                               {"machine": machine, "output_dir": str(workdir / "out")},
                               workdir, env)]
    return [rh.NodeProcess("amb_analysis.orbit_viewer", {"output": str(workdir / "o.rrd")},
                           workdir, env)]


@pytest.mark.parametrize("kind", ["twin", "analysis", "orbit_viewer"])
def test_every_node_exits_0_on_sigint_every_time(tmp_path, kind):
    rng = random.Random(f"{kind}-{STOPS}")
    codes: list[tuple[str, int | None]] = []
    failures = []
    for start in range(0, STOPS, BATCH):
        groups = []
        dom = rh.new_domain_id()
        probe = rh.Probe(dom, name=f"stopper_{start}")
        try:
            for i in range(start, min(start + BATCH, STOPS)):
                wd = tmp_path / f"{i}"
                groups.append(_group(kind, wd, rh.ros_env(wd, dom)))
            procs = [p for g in groups for p in g]
            need, node = len(procs) + 1, probe.node

            logs = tuple(procs) if kind == "twin" else ()  # the twin's nodes log at start

            def up(n=node, k=need, ps=logs) -> bool:
                # discovered, and each twin node has logged (its SIGINT handler is in place
                # by then: a SIGINT during the imports is the start-up gap, not the shutdown)
                return n.count_publishers("/rosout") >= k and all(
                    "[INFO]" in p.output() for p in ps)

            probe.spin_until(up, 240, f"{len(procs)} nodes up", watch=tuple(procs))
            for g in groups:  # each group at its own random moment, while it runs
                t_stop = time.monotonic() + rng.uniform(0.0, 0.4)
                probe.spin_until(lambda t=t_stop: time.monotonic() >= t, 5.0)
                rng.shuffle(g)
                for p in g:
                    p.proc.send_signal(signal.SIGINT)
        except (TimeoutError, RuntimeError) as exc:  # not up: stop them anyway, counted
            failures.append(f"batch {start}: {exc}")
            for g in groups:
                for p in g:
                    if p.alive():
                        p.proc.send_signal(signal.SIGINT)
        finally:
            for g in groups:
                for p in g:
                    try:
                        p.proc.wait(timeout=30)
                    except subprocess.TimeoutExpired:
                        p.proc.kill()
                        p.proc.wait()
            # the probe leaves after the nodes' departures are discovered: destroying its
            # participant while they were being processed deadlocked Fast DDS 2.14 once
            # in CI (set_listener spinning on a discovery callback waiting for its lock)
            with contextlib.suppress(TimeoutError):
                probe.spin_until(lambda n=probe.node: n.get_node_names() == [n.get_name()],
                                 10.0, "the nodes gone from the graph")
            probe.close()
        for g in groups:
            for p in g:
                p._node.close_log()
                codes.append((p.name, p.proc.returncode))
                if p.proc.returncode != 0:
                    failures.append(f"{p.name} exit {p.proc.returncode}:\n"
                                    + p.log_path.read_text(errors="replace")[-1500:])
    per_node = {}
    for name, code in codes:
        per_node.setdefault(name, []).append(code)
    print({n: f"{c.count(0)} of {len(c)} exit 0" for n, c in per_node.items()})
    assert not failures, "\n".join(failures)
    assert all(len(c) == STOPS for c in per_node.values()), per_node


SIGINT_RACE_STOPS = 20


def test_a_sigint_never_meets_a_guard_condition_being_destroyed(tmp_path):
    """rclpy triggers every SIGINT guard condition from a thread of its own while the node's
    ``close()`` destroys them; run_node waits for that thread first. A node holding 300
    such conditions (tests/integration/sigint_guards_node.py) is stopped by SIGINT
    SIGINT_RACE_STOPS times: each exits 0. Measured without the wait: 6 of 40 such stops
    died (SIGSEGV or SIGABRT), so 20 clean stops would happen by chance 1 time in 26."""
    env = rh.ros_env(tmp_path, rh.new_domain_id())
    here = str(Path(__file__).parent)
    env["PYTHONPATH"] = os.pathsep.join([here, env["PYTHONPATH"]])
    failures = []
    for i in range(SIGINT_RACE_STOPS):
        log = tmp_path / f"guards_{i}.log"
        with log.open("w") as out:
            proc = subprocess.Popen([sys.executable, "-m", "sigint_guards_node"], env=env,
                                    cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT)
            try:
                deadline = time.monotonic() + 60
                while "guard conditions" not in log.read_text(errors="replace"):
                    assert proc.poll() is None, log.read_text(errors="replace")
                    assert time.monotonic() < deadline, "the node did not start in 60 s"
                    time.sleep(0.02)
                time.sleep(0.05)
                proc.send_signal(signal.SIGINT)
                code = proc.wait(timeout=30)
            finally:
                rh.reap(proc)
        text = log.read_text(errors="replace")
        if code != 0 or "closed" not in text:
            failures.append(f"stop {i}: exit {code}\n{text[-1500:]}")
    assert not failures, "\n".join(failures)
