"""Stopping the twin's processes (amb_bringup.supervisor.stop_nodes): the recorders are
stopped first and the others only once the recorders have exited, so the writers are
still there while the recorders drain (a reliable sample lost on the way is repeated by
its writer, and everything after it waits for that). Plain processes, no ROS."""

from __future__ import annotations

import json
import sys
import time

from amb_bringup import supervisor

_NODE = """
import json, signal, sys, time
name, drain, path = sys.argv[1], float(sys.argv[2]), sys.argv[3]
def stop(*_):
    t = time.monotonic()
    time.sleep(drain)  # a recorder drains what is on its way
    with open(path, "a") as fh:
        fh.write(json.dumps({"name": name, "sigint": t, "exit": time.monotonic()}) + "\\n")
    sys.exit(0)
signal.signal(signal.SIGINT, stop)
with open(path, "a") as fh:
    fh.write(json.dumps({"name": name, "up": True}) + "\\n")
while True:
    time.sleep(0.01)
"""


def test_the_recorders_are_stopped_and_gone_before_the_writers_are_told(tmp_path):
    log = tmp_path / "events.jsonl"
    names = ["viewer", "bag", "controller", "model"]
    nodes = [supervisor.launch(n, [sys.executable, "-c", _NODE, n,
                                   "0.4" if n in supervisor.RECORDERS else "0", str(log)])
             for n in names]
    try:
        while not log.exists() or log.read_text().count('"up"') < len(names):
            assert all(n.alive() for n in nodes)
            time.sleep(0.02)
        codes = supervisor.stop_nodes(nodes, timeout=20.0)
    finally:
        for n in nodes:
            n.kill()
    assert codes == dict.fromkeys(names, 0)
    ev = {e["name"]: e for e in map(json.loads, log.read_text().splitlines()) if "exit" in e}
    recorders_gone = max(ev[n]["exit"] for n in ("viewer", "bag"))
    writers_told = min(ev[n]["sigint"] for n in ("controller", "model"))
    assert writers_told > recorders_gone, ev
    # without recorders it is one wave, as before
    assert supervisor.stop_nodes([], timeout=1.0) == {}
