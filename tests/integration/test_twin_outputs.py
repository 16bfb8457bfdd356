"""The orbit viewer's rerun recording reads back with the logged orbits; the analysis node
writes its results under output_dir and names them in a JSON summary."""

from __future__ import annotations

import json
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

import ros_harness as rh  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402


def test_orbit_recording_reads_back_with_every_sample_of_each_bearing(tmp_path):
    rr_chunk = pytest.importorskip("rerun.chunk")
    n = 600
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    probe = rh.Probe(dom)
    sensors = probe.record(JointState, "/amb/sensors",
                           keep=lambda m: (rh.stamp_of(m.header.stamp), list(m.position)))
    acks = probe.record(Header, "/amb/recorder_ack",
                        keep=lambda m: (m.frame_id, rh.stamp_of(m.stamp)))
    rrd = tmp_path / "out" / "orbits.rrd"
    viewer = rh.NodeProcess("amb_analysis.orbit_viewer", {"output": str(rrd)}, tmp_path, env)
    ctrl = rh.NodeProcess("amb_controller.controller_node", {"machine": str(rh.MACHINE)},
                          tmp_path, env)
    model = None
    try:
        probe.spin_until(lambda: probe.node.count_subscribers("/amb/sensors") >= 2, 30,
                         "viewer and controller", watch=(viewer, ctrl))
        model = rh.NodeProcess("amb_model.model_node",
                               {"machine": str(rh.MACHINE), "max_steps": n, "min_subscribers": 3,
                                "initial_offset": [1e-4, -1e-4]}, tmp_path, env)
        probe.spin_until(lambda: len(sensors) >= n, 60, "samples", watch=(model, viewer))
        # the viewer may still be taking samples when the last one reaches us: stop it only
        # once it has acknowledged (stored) the newest one (a CI run stopped it 20 behind)
        last = sensors[-1][0]
        probe.spin_until(lambda: any(a == ("orbit_viewer", last) for a in acks), 60,
                         "the viewer's ack of the last sample", watch=(viewer,))
    finally:
        codes = [p.stop() for p in (model, viewer, ctrl) if p]
        probe.close()
    assert codes[1] == 0, viewer.output()
    y = np.array([v for _, v in sensors]) * 1e6
    chunks = list(rr_chunk.RrdReader(str(rrd)).stream().to_chunks())
    found = {}
    for c in chunks:
        path = str(c.entity_path)
        if path.startswith("/orbit/"):
            tbl = c.to_record_batch().to_pydict()
            col = next(k for k in tbl if "Points2D:positions" in k or k.endswith(":positions"))
            found.setdefault(path, []).extend(p[0] for p in tbl[col])
    assert set(found) == {"/orbit/A", "/orbit/B"}, list(found)
    a = np.array(found["/orbit/A"])
    assert a.shape == (n, 2)
    np.testing.assert_allclose(a, y[:, 0:2], rtol=1e-6, atol=1e-6)  # float32 in the file


def test_analysis_services_write_under_output_dir_and_answer_a_json_summary(tmp_path):
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    out = tmp_path / "results"
    node = rh.NodeProcess("amb_analysis.analysis_node",
                          {"machine": str(rh.MACHINE), "output_dir": str(out), "n_speeds": 5,
                           "speed_max_rpm": 10000.0, "n_gains": 5, "n_frequencies": 50,
                           "operating_range_rpm": [7000.0, 12000.0]},
                          tmp_path, env)
    probe = rh.Probe(dom)
    try:
        for name in ("campbell", "unbalance_response", "static_response", "root_locus",
                     "eigen_loci", "sensitivity", "report"):
            r = probe.call(Trigger, f"/amb_analysis/compute_{name}", Trigger.Request(), 120)
            assert r.success, r.message
            doc = json.loads(r.message)
            if name == "report":  # the rig passes its design audit on 7000-12000 rpm
                assert doc["summary"]["stable"] is True
                assert set(doc["summary"]["verdicts"].values()) == {"PASS"}, doc
            assert doc["files"] and all(str(out) in f for f in doc["files"])
            assert all((out / f.split("/")[-1]).exists() for f in doc["files"])
            # the library's file names, the same as the command line's
            assert {Path(f).stem for f in doc["files"]} <= {
                "campbell", "unbalance_response", "static_response", "root_locus",
                "eigen_loci", "sensitivity_A_x", "sensitivity_B_x", "report"}, doc["files"]
        assert node.alive()
    finally:
        code = node.stop()
        probe.close()
    assert code == 0, node.output()


def _listening(port: int) -> set[str]:
    """Local addresses listening on ``port`` (IPv4), from /proc/net/tcp."""
    found = set()
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        addr, p = local.split(":")
        if state == "0A" and int(p, 16) == port:
            found.add(".".join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0)))
    return found


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_orbit_viewer_web_mode_serves_on_loopback_only_and_stops_its_server(tmp_path):
    grpc, web = _free_port(), _free_port()
    env = rh.ros_env(tmp_path, rh.new_domain_id())
    viewer = rh.NodeProcess("amb_analysis.orbit_viewer",
                            {"output": "web", "grpc_port": grpc, "web_port": web}, tmp_path, env)
    try:
        deadline = time.monotonic() + 30
        while not (_listening(grpc) and _listening(web)):
            assert viewer.alive(), viewer.output()
            assert time.monotonic() < deadline, f"no rerun server: {viewer.output()}"
            time.sleep(0.1)  # polling the socket table, not guessing a delay
        assert _listening(grpc) == {"127.0.0.1"} and _listening(web) == {"127.0.0.1"}
    finally:
        code = viewer.stop()
    assert code == 0, viewer.output()
    deadline = time.monotonic() + 10
    while _listening(grpc) or _listening(web):
        assert time.monotonic() < deadline, (
            "the viewer's rerun server outlived it: "
            + "\n".join(line for line in subprocess.run(
                ["ps", "-eo", "pid,ppid,args"], capture_output=True, text=True
            ).stdout.splitlines() if "rerun" in line))
        time.sleep(0.1)
