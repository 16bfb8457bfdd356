"""The orbit viewer node's recording has the layout: with ``machine`` set, the clearance
circles of the machine's bearings, the orbit traces, the control currents from
/amb/currents and the speed; the file is a few chunks per entity (batches of
``batch_time``), not one per flush timer tick. In web mode it logs the URL that opens the
live stream (checked against the browser in test_web_viewer.py)."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

import ros_harness as rh  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from amb_model.machine import Machine  # noqa: E402


def test_recording_has_traces_currents_and_clearance_circles(tmp_path):
    from rerun.chunk import RrdReader

    n = 600
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    probe = rh.Probe(dom)
    currents = probe.record(JointState, "/amb/currents", keep=lambda m: list(m.effort))
    # the viewer's recorder acks: the newest sample it has stored [ns]
    acks = probe.record(Header, "/amb/recorder_ack",
                        keep=lambda m: m.stamp.sec * 1_000_000_000 + m.stamp.nanosec)
    last = round((n - 1) * Machine.from_yaml(rh.MACHINE).twin.dt * 1e9)  # sample n - 1
    rrd = tmp_path / "out" / "orbits.rrd"
    viewer = rh.NodeProcess("amb_analysis.orbit_viewer",
                            {"output": str(rrd), "machine": str(rh.MACHINE)}, tmp_path, env)
    ctrl = rh.NodeProcess("amb_controller.controller_node", {"machine": str(rh.MACHINE)},
                          tmp_path, env)
    model = None
    try:
        probe.spin_until(lambda: probe.node.count_subscribers("/amb/sensors") >= 2, 120,
                         "viewer and controller", watch=(viewer, ctrl))
        probe.spin_until(lambda: probe.node.count_subscribers("/amb/currents") >= 2, 120,
                         "viewer on /amb/currents", watch=(viewer, ctrl))
        model = rh.NodeProcess("amb_model.model_node",
                               {"machine": str(rh.MACHINE), "max_steps": n, "min_subscribers": 2,
                                "initial_offset": [1e-4, -1e-4]}, tmp_path, env)
        probe.spin_until(lambda: len(currents) >= n, 120, "currents", watch=(model, viewer))
        # the model does not wait for this viewer (recorders 0): it is stopped only once it
        # has acknowledged the last sample (a stop drops what it has not taken yet), and
        # its answers, on the other topic, get half a second more
        probe.spin_until(lambda: bool(acks) and max(acks) >= last, 120,
                         "the viewer's ack of the last sample", watch=(model, viewer))
        end = time.monotonic() + 0.5
        probe.spin_until(lambda: time.monotonic() > end, 5, "the viewer's last answers")
    finally:
        codes = [p.stop() for p in (model, viewer, ctrl) if p]
        probe.close()
    assert codes[1] == 0, viewer.output()
    machine = Machine.from_yaml(rh.MACHINE)
    rows: dict[str, int] = {}
    chunks_of: dict[str, int] = {}
    circles = {}
    current_a_x = []
    for c in RrdReader(str(rrd)).stream().to_chunks():
        path = str(c.entity_path)
        chunks_of[path] = chunks_of.get(path, 0) + 1
        if c.is_static:
            if path.startswith("/clearance/"):
                strip = c.to_record_batch().column("LineStrips2D:strips").to_pylist()[0][0]
                circles[path.removeprefix("/clearance/")] = np.hypot(*np.array(strip).T).mean()
            continue
        rows[path] = rows.get(path, 0) + c.num_rows
        if path == "/current/A.x":
            current_a_x += [v[0] for v in c.to_record_batch().column("Scalars:scalars")
                            .to_pylist()]
    for b in machine.magnetic_bearings:
        assert circles[b.name] == pytest.approx(b.clearance * 1e6, rel=1e-6)
        assert rows[f"/orbit_trace/{b.name}"] >= 1
        assert rows[f"/orbit/{b.name}"] == n
        for axis in ("x", "y"):  # every answer (the viewer has no dedupe of its own)
            assert rows[f"/current/{b.name}.{axis}"] >= n
    sent = np.unique(np.round(np.array(currents)[:, 0], 9))
    got = np.unique(np.round(np.array(current_a_x), 9))
    assert set(sent) <= set(got)  # every value the controller sent was recorded
    # 600 samples arrive within a few timer ticks: one or two batches per entity
    assert max(n for p, n in chunks_of.items() if p.startswith("/displacement/")) <= 4, chunks_of


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_web_mode_logs_the_url_of_the_live_stream(tmp_path):
    from amb_analysis.orbit_layout import web_viewer_url

    grpc, web = _free_port(), _free_port()
    env = rh.ros_env(tmp_path, rh.new_domain_id())
    viewer = rh.NodeProcess("amb_analysis.orbit_viewer",
                            {"output": "web", "grpc_port": grpc, "web_port": web}, tmp_path, env)
    try:
        deadline = time.monotonic() + 30
        while web_viewer_url(web, grpc) not in viewer.output():
            assert viewer.alive(), viewer.output()
            assert time.monotonic() < deadline, viewer.output()
            time.sleep(0.2)
    finally:
        code = viewer.stop()
    assert code == 0, viewer.output()
