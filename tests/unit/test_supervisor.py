"""Stopping the twin's processes (amb_bringup.supervisor.stop_nodes): the recorders are
stopped first and the others only once the recorders have exited, so the writers are
still there while the recorders drain (a reliable sample lost on the way is repeated by
its writer, and everything after it waits for that); and one node at a time (Fast DDS
can livelock a teardown when another participant leaves at the same moment). Plain
processes, no ROS."""

from __future__ import annotations

import json
import sys
import time

import pytest

from amb_bringup import supervisor

_NODE = """
import json, signal, sys, time
name, drain, path = sys.argv[1], float(sys.argv[2]), sys.argv[3]
def stop(*_):
    t = time.monotonic()
    time.sleep(drain)  # a recorder drains what is on its way; a writer tears down
    with open(path, "a") as fh:
        fh.write(json.dumps({"name": name, "sigint": t, "exit": time.monotonic()}) + "\\n")
    sys.exit(0)
signal.signal(signal.SIGINT, stop)
with open(path, "a") as fh:
    fh.write(json.dumps({"name": name, "up": True}) + "\\n")
while True:
    time.sleep(0.01)
"""


def _start(log, drains: dict[str, float]) -> list:
    nodes = [supervisor.launch(n, [sys.executable, "-c", _NODE, n, str(d), str(log)])
             for n, d in drains.items()]
    while not log.exists() or log.read_text().count('"up"') < len(nodes):
        assert all(n.alive() for n in nodes)
        time.sleep(0.02)
    return nodes


def _events(log) -> dict:
    return {e["name"]: e for e in map(json.loads, log.read_text().splitlines()) if "exit" in e}


def test_the_recorders_are_stopped_and_gone_before_the_writers_are_told(tmp_path):
    log = tmp_path / "events.jsonl"
    nodes = _start(log, {"viewer": 0.4, "bag": 0.4, "controller": 0.0, "model": 0.0})
    try:
        codes = supervisor.stop_nodes(nodes, timeout=20.0)
    finally:
        for n in nodes:
            n.kill()
    assert codes == dict.fromkeys(["viewer", "bag", "controller", "model"], 0)
    ev = _events(log)
    recorders_gone = max(ev[n]["exit"] for n in ("viewer", "bag"))
    writers_told = min(ev[n]["sigint"] for n in ("controller", "model"))
    assert writers_told > recorders_gone, ev


def test_no_two_nodes_tear_down_at_once(tmp_path):
    log = tmp_path / "events.jsonl"
    names = ["analysis", "viewer", "controller", "model"]
    nodes = _start(log, dict.fromkeys(names, 0.3))
    try:
        codes = supervisor.stop_nodes(nodes, timeout=20.0)
    finally:
        for n in nodes:
            n.kill()
    assert codes == dict.fromkeys(names, 0)
    ev = _events(log)
    told = sorted(ev.values(), key=lambda e: e["sigint"])
    assert [e["name"] for e in told] == ["viewer", "analysis", "controller", "model"]
    for before, after in zip(told, told[1:], strict=False):
        assert after["sigint"] > before["exit"], (before, after)


def test_a_recorder_that_overruns_its_wait_leaves_the_writers_their_own(tmp_path):
    """The bag takes longer than the timeout (it is killed); the model still gets a whole
    timeout to stop cleanly (with one deadline for both waves it was killed too)."""
    log = tmp_path / "events.jsonl"
    nodes = _start(log, {"bag": 30.0, "model": 0.6})
    try:
        codes = supervisor.stop_nodes(nodes, timeout=1.0, say=lambda _text: None)
    finally:
        for n in nodes:
            n.kill()
    assert codes["bag"] not in (0, None) and codes["model"] == 0, codes


def test_an_interrupted_stop_still_tells_the_writers(tmp_path):
    """A second Ctrl-C while the recorders drain: the writers get their SIGINT before the
    interruption goes on (before, they were left running in their own sessions)."""
    log = tmp_path / "events.jsonl"
    nodes = _start(log, {"bag": 30.0, "model": 0.0})

    def second_ctrl_c(_text: str) -> None:
        raise KeyboardInterrupt

    try:
        with pytest.raises(KeyboardInterrupt):
            supervisor.stop_nodes(nodes, timeout=0.5, say=second_ctrl_c)
        model = next(n for n in nodes if n.name == "model")
        model.proc.wait(timeout=10)
        assert model.returncode == 0 and "model" in _events(log)
    finally:
        for n in nodes:
            n.kill()
