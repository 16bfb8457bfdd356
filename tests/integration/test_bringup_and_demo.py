"""The bring-up command and the twin demo, end to end as a user runs them: real processes,
loopback only, the harness's environment (own ROS_DOMAIN_ID, LOCALHOST discovery,
temporary HOME, Fast DDS over UDP)."""

from __future__ import annotations

import json
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

import ros_harness as rh  # noqa: E402

CONFIG = rh.REPO / "config" / "nodes"
ANALYSES = ("campbell", "eigen_loci", "unbalance_response", "static_response", "root_locus",
            "sensitivity")


def _lines(proc: subprocess.Popen) -> queue.Queue:
    """Every output line of ``proc`` as it comes (None at the end)."""
    q: queue.Queue = queue.Queue()

    def pump() -> None:
        for line in proc.stdout:
            q.put(line.rstrip("\n"))
        q.put(None)

    threading.Thread(target=pump, daemon=True).start()
    return q


def _alive(pid: int) -> bool:
    """True while the process exists (a zombie counts as gone: it was reaped or will be)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def test_bringup_reports_discovery_and_stops_cleanly_on_sigint(tmp_path):
    env = rh.ros_env(tmp_path, rh.new_domain_id())
    proc = subprocess.Popen(
        [sys.executable, "-m", "amb_bringup.bringup", str(rh.MACHINE), "--config", str(CONFIG),
         "--mode", "lockstep", "--max-steps", "2000", "--timeout", "30"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path)
    q = _lines(proc)
    seen: list[str] = []
    try:
        deadline = time.monotonic() + 40
        while not any("see each other" in line for line in seen):
            try:
                line = q.get(timeout=max(deadline - time.monotonic(), 0.01))
            except queue.Empty:
                raise AssertionError("no discovery report in time:\n" + "\n".join(seen)) from None
            assert line is not None, "bringup ended early:\n" + "\n".join(seen)
            seen.append(line)
        pids = {name: int(pid) for name, pid in
                re.findall(r"started (\w+) \(pid (\d+)\)", "\n".join(seen))}
        assert set(pids) == {"model", "controller"}, seen
        assert all(_alive(p) for p in pids.values()), seen
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=30)
    finally:
        rh.reap(proc)
    while (line := q.get(timeout=5)) is not None:
        seen.append(line)
    out = "\n".join(seen)
    assert code == 0, out
    assert "bringup: stopped" in out
    assert "killing" not in out, "every node stopped on SIGINT"
    left = [name for name, pid in pids.items() if _alive(pid)]
    assert not left, f"left running: {left}\n{out}"


def test_bringup_records_a_bag_and_a_viewer_account_of_every_sample_and_stops_cleanly(tmp_path):
    pytest.importorskip("rosbags")
    from std_msgs.msg import Header

    from amb_bringup.bag_file import read_bag

    n, dt = 800, 1e-4
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    probe = rh.Probe(dom)
    acks = probe.record(Header, "/amb/recorder_ack",
                        keep=lambda m: (m.frame_id, m.stamp.sec * 10**9 + m.stamp.nanosec))
    bag = tmp_path / "bag"
    proc = subprocess.Popen(
        [sys.executable, "-m", "amb_bringup.bringup", str(rh.MACHINE), "--config", str(CONFIG),
         "--mode", "lockstep", "--dt", str(dt), "--max-steps", str(n), "--viewer", "--bag",
         str(bag), "--timeout", "30"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path)
    q = _lines(proc)
    try:
        last = (n - 1) * round(dt * 1e9)
        probe.spin_until(lambda: all(max((s for f, s in acks if f == name), default=-1) >= last
                                     for name in ("orbit_viewer", "bag_recorder")),
                         90, f"both recorders' acks of sample {n - 1}")
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=30)
    finally:
        probe.close()
        rh.reap(proc)
    seen = []
    while (line := q.get(timeout=5)) is not None:
        seen.append(line)
    out = "\n".join(seen)
    assert code == 0, out
    assert {"viewer", "bag", "controller", "model"} == set(
        re.findall(r"started (\w+) \(pid \d+\)", out)), out
    assert "killing" not in out, out
    got = read_bag(bag, topics={"/amb/sensors", "/amb/currents"})
    ks = [round((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) / 1e5)
          for _, m in got["/amb/sensors"]]
    assert ks == list(range(n)), "the bag holds every sample once"
    assert {round((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) / 1e5)
            for _, m in got["/amb/currents"]} == set(range(n))


PAPER_MACHINE = rh.REPO / "config" / "machines" / "five_axis_motor.yaml"


@pytest.mark.parametrize("machine", [rh.MACHINE, PAPER_MACHINE], ids=["test_rig", "paper_motor"])
def test_twin_demo_runs_end_to_end_and_writes_the_recording_and_the_analyses(tmp_path, machine):
    rr_chunk = pytest.importorskip("rerun.chunk")
    steps = 3000
    out = tmp_path / "out"
    env = rh.ros_env(tmp_path, rh.new_domain_id())
    t0 = time.monotonic()
    r = subprocess.run(
        [sys.executable, "-m", "amb_bringup.twin_demo", str(machine), "--out", str(out),
         "--steps", str(steps), "--config", str(CONFIG), "--timeout", "30"],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=90)
    text = r.stdout + r.stderr
    print(f"twin demo, {steps} steps: {time.monotonic() - t0:.1f} s wall\n{text}")
    assert r.returncode == 0, text
    assert "twin demo: OK" in text
    for part in ("rigid-body critical speeds", "progress:", "== summary", "closed-loop modes",
                 "critical speeds (analysis node)", "stability", "sensitivity (ISO 14839-3)",
                 "peak orbit vs clearance", "recordings (each recorder's own account"):
        assert part in text, part
    for recorder in ("orbit_viewer", "twin_demo"):  # each recorder's own account: 0 lost
        assert f"{recorder}: {steps}/{steps} samples recorded, 0 lost, no gap" in text, text
        if recorder != "twin_demo":
            acc = json.loads((out / "recording" / f"{recorder}.json").read_text())
            assert (acc["stored"], acc["missing"], acc["first_ns"]) == (steps, 0, 0), acc
    started = [int(p) for p in re.findall(r"\(pid (\d+)\)", text)]
    assert len(started) == 4 and not any(_alive(p) for p in started), text
    assert "exit 0, viewer exit 0, controller exit 0, model exit 0" in text

    rrd = out / "demo.rrd"
    assert rrd.exists()
    rows: dict[str, int] = {}
    for c in rr_chunk.RrdReader(str(rrd)).stream().to_chunks():
        path = str(c.entity_path)
        if path.startswith(("/orbit/", "/displacement/")):
            rows[path] = rows.get(path, 0) + c.num_rows
    assert {p for p in rows if p.startswith("/orbit/")} == {"/orbit/A", "/orbit/B"}, rows
    assert all(n >= steps for p, n in rows.items()), rows
    assert len([p for p in rows if p.startswith("/displacement/")]) == 4, rows

    for name in ANALYSES:
        stem = name if name != "sensitivity" else "sensitivity_A_x"  # outputs.file_stem
        doc = json.loads((out / "analysis" / f"{stem}.json").read_text())
        assert doc, name
    assert (out / "analysis" / "sensitivity_B_x.json").exists()
    logs = {p.name for p in (out / "logs").iterdir()}
    assert logs == {f"{n}.log" for n in ("model", "controller", "viewer", "analysis")}
