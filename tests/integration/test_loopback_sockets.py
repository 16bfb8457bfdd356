"""Loopback by default on the wire: a running twin (model + controller, the shipped Fast
DDS profile via the harness) binds every socket to 127.0.0.1, and lockstep works with it.

Without the profile, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST alone leaves UDP sockets on
0.0.0.0 and on the LAN address (rmw_fastrtps 8.4 adds a transport on every interface)."""

from __future__ import annotations

import ipaddress
import os
import socket
import struct

import pytest

pytest.importorskip("rclpy")

import ros_harness as rh  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402


def bound_addresses(pid: int) -> list[tuple[str, str, int]]:
    """(protocol, local address, port) of every inet socket the process holds, from its
    fd table (socket inodes) and /proc/<pid>/net/{udp,udp6,tcp,tcp6}."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table in ("udp", "udp6", "tcp", "tcp6"):
        with open(f"/proc/{pid}/net/{table}") as f:
            next(f)
            for line in f:
                parts = line.split()
                if parts[9] not in inodes:
                    continue
                addr, port = parts[1].split(":")
                if table.endswith("6"):
                    raw = bytes.fromhex(addr)
                    raw = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                    ip = socket.inet_ntop(socket.AF_INET6, raw)
                else:
                    ip = socket.inet_ntoa(struct.pack("<I", int(addr, 16)))
                out.append((table, ip, int(port, 16)))
    return out


def test_a_running_twin_binds_only_loopback_and_lockstep_works(tmp_path):
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"].endswith("config/dds/fastdds_loopback.xml")
    probe = rh.Probe(dom)
    diags = probe.record(DiagnosticArray, "/diagnostics", keep=rh.diagnostic_values)
    machine = str(rh.MACHINE)
    model = rh.NodeProcess("amb_model.model_node", {"machine": machine, "dt": 1e-4,
                                                    "status_period": 0.05}, tmp_path, env)
    ctrl = rh.NodeProcess("amb_controller.controller_node", {"machine": machine, "dt": 1e-4},
                          tmp_path, env)
    try:
        def report():
            for d in reversed(diags):
                if "amb_model: twin" in d:
                    return d["amb_model: twin"]
            return None

        probe.spin_until(lambda: report() is not None and int(report()["steps"]) > 300, 120,
                         "300 lockstep samples", watch=(model, ctrl))
        assert int(report()["missing"]) == 0 and report()["stale"] == "False"
        seen = {}
        for proc in (model, ctrl):
            addrs = bound_addresses(proc.pid)
            seen[proc.name] = addrs
            udp = [a for a in addrs if a[0].startswith("udp")]
            assert len(udp) >= 3, addrs  # discovery, user data, sending
            for _, ip, _ in addrs:
                assert ipaddress.ip_address(ip).is_loopback, (proc.name, addrs)
        print("bound:", seen)
    finally:
        codes = [model.stop(), ctrl.stop()]
        probe.close()
    assert codes == [0, 0]
