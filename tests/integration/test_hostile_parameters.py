"""Bounded parameters on running nodes: out-of-range values are refused with a reason,
read-only ones cannot change, the ranges are visible to any ROS tool (describe), and an
accepted change is applied (the controller's status period reaches its timer)."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

import ros_harness as rh  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rcl_interfaces.srv import DescribeParameters  # noqa: E402


def test_running_nodes_refuse_hostile_values_and_apply_accepted_ones(tmp_path):
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    probe = rh.Probe(dom)
    diags = probe.record(DiagnosticArray, "/diagnostics", keep=rh.diagnostic_values)
    machine = str(rh.MACHINE)
    model = rh.NodeProcess("amb_model.model_node", {"machine": machine, "dt": 1e-4,
                                                    "status_period": 0.05}, tmp_path, env)
    ctrl = rh.NodeProcess("amb_controller.controller_node", {"machine": machine, "dt": 1e-4},
                          tmp_path, env)
    try:
        def status(name):
            for d in reversed(diags):
                if name in d:
                    return d[name]
            return None

        probe.spin_until(lambda: status("amb_controller") is not None
                         and status("amb_model: twin") is not None, 60,
                         "both nodes reporting", watch=(model, ctrl))

        # (rclpy's own range check answers first when the type matches the descriptor;
        # ours catches the rest: other types, arrays, read-only in words)
        refused = [
            (("amb_model", "input_delay_steps", 10**9), ("input_delay_steps", "1000000000")),
            (("amb_model", "input_delay_steps", 1e9), ("input_delay_steps", "integer")),
            (("amb_model", "speed", 1e12), ("speed", "1000000000000")),
            (("amb_model", "dt", 2e-4), ("read-only", "dt")),
            (("amb_model", "machine", "/dev/zero"), ("read-only", "machine")),
            (("amb_model", "mode", "realtime"), ("read-only", "mode")),
            (("amb_controller", "gain_scale", 1e6), ("gain_scale", "1000000")),
            (("amb_controller", "dt", 2e-4), ("read-only", "dt")),
            (("amb_controller", "status_period", "often"), ("status_period: must be a number",)),
            (("amb_controller", "watchdog_timeout", 0.0), ("watchdog_timeout",)),
        ]
        for (node, name, value), words in refused:
            [result] = probe.set_parameters(node, **{name: value})
            assert not result.successful, (node, name, value)
            assert all(w in result.reason for w in words), (node, name, result.reason)

        # ranges travel in the descriptors
        req = DescribeParameters.Request(names=["input_delay_steps", "speed", "dt"])
        desc = {d.name: d for d in probe.call(DescribeParameters,
                                              "/amb_model/describe_parameters", req).descriptors}
        assert desc["input_delay_steps"].integer_range[0].to_value == 1000
        assert desc["speed"].floating_point_range[0].to_value == 1e5
        assert desc["dt"].read_only

        # an accepted status_period reaches the controller's timer
        assert float(status("amb_controller")["status_period"]) == pytest.approx(0.2)
        [ok] = probe.set_parameters("amb_controller", status_period=0.05)
        assert ok.successful, ok.reason
        n = len(diags)
        probe.spin_until(lambda: any(float(d.get("amb_controller", {}).get(
            "status_period", 0)) == pytest.approx(0.05) for d in diags[n:]), 20,
            "the new status period in the controller's report", watch=(ctrl,))
        # and the loop still runs at the unchanged, accepted configuration
        steps = int(status("amb_model: twin")["steps"])
        probe.spin_until(lambda: int(status("amb_model: twin")["steps"]) > steps + 200, 30,
                         "lockstep going on", watch=(model, ctrl))
        assert status("amb_controller")["level"] == 0
    finally:
        codes = [model.stop(), ctrl.stop()]
        probe.close()
    assert codes == [0, 0], model.output()[-2000:] + ctrl.output()[-2000:]
