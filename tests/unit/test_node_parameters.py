"""Bounded node parameters: every numeric parameter of every node has a range in its
descriptor, read-only ones are marked, and the checks give a reason naming the parameter.
(The running nodes are exercised in tests/integration/test_hostile_parameters.py.)"""

from __future__ import annotations

import pytest
from rcl_interfaces.msg import ParameterDescriptor

from amb_analysis import analysis_node, orbit_viewer
from amb_bringup import bag_recorder
from amb_controller import controller_node
from amb_model import model_node
from amb_model.node_parameters import Limit, check_value, refusal

NODES = {"model": model_node, "controller": controller_node, "analysis": analysis_node,
         "orbit_viewer": orbit_viewer, "bag_recorder": bag_recorder}


@pytest.mark.parametrize("name", NODES)
def test_every_numeric_parameter_has_a_range_and_the_fixed_ones_are_read_only(name):
    mod = NODES[name]
    for pname, (default, _text, *_) in mod.PARAMETERS.items():
        limit = mod.LIMITS.get(pname)
        numeric = isinstance(default, (int, float, list)) and not isinstance(default, bool)
        if numeric:
            assert limit is not None and limit.lo is not None and limit.hi is not None, pname
        assert check_value(pname, default, default, limit) is None, (pname, default)
    fixed = {"machine", "output_dir", "dt", "mode"} & set(mod.PARAMETERS)
    assert all(mod.LIMITS[p].read_only for p in fixed), fixed


def test_descriptors_carry_the_range_for_ros_tools():
    d = Limit(0, 1000, integer=True).descriptor("whole samples")
    assert isinstance(d, ParameterDescriptor) and d.dynamic_typing
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (0, 1000)
    f = Limit(1e-6, 0.1, read_only=True).descriptor("period [s]")
    assert f.read_only and (f.floating_point_range[0].from_value,
                            f.floating_point_range[0].to_value) == (1e-6, 0.1)
    assert "read-only" in f.description and "1e-06 <= value <= 0.1" == f.additional_constraints
    c = Limit(choices=("tustin", "zoh")).descriptor("method")
    assert "one of: tustin, zoh" in c.description


@pytest.mark.parametrize(("node", "name", "value", "reason"), [
    ("model", "input_delay_steps", 10**9, "input_delay_steps: 1000000000 is outside 0 .. 1000"),
    ("model", "input_delay_steps", 1e9, "input_delay_steps: must be an integer, got the float"),
    ("model", "input_delay_steps", 2.5, "input_delay_steps: must be an integer, got the float 2.5"),
    ("model", "input_delay_steps", True, "input_delay_steps: must be an integer, got bool"),
    ("model", "speed", 1e12, "speed: 1000000000000.0 is outside -100000 .. 100000"),
    ("model", "speed", float("nan"), "speed: must be finite"),
    ("model", "speed", "fast", "speed: must be a number, got str"),
    ("model", "initial_offset", [0.0], "initial_offset: must have 2 entries, got 1"),
    ("model", "initial_offset", [0.0, 5.0], "initial_offset[1]: 5.0 is outside -0.1 .. 0.1"),
    ("model", "mode", "turbo", "mode: expected one of ('lockstep', 'realtime')"),
    ("controller", "gain_scale", 1e6, "gain_scale: 1000000.0 is outside 0 .. 10"),
    ("controller", "gain_scale", -1.0, "gain_scale: -1.0 is outside 0 .. 10"),
    ("controller", "status_period", 0.0, "status_period: 0.0 is outside 0.01 .. 60"),
    ("controller", "enabled", 1, "enabled: must be true or false, got 1"),
    ("analysis", "n_speeds", 10**8, "n_speeds: 100000000 is outside 2 .. 10000"),
    ("analysis", "nodes", [1, 2.5], "nodes[1]: must be an integer, got the float 2.5"),
])
def test_out_of_range_and_mistyped_values_are_refused_with_a_reason(node, name, value, reason):
    mod = NODES[node]
    current = {n: entry[0] for n, entry in mod.PARAMETERS.items()}
    got = refusal({**current, name: value}, mod.PARAMETERS, mod.LIMITS)
    assert got is not None and got.startswith(reason), got


def test_ints_are_taken_for_float_parameters_and_read_only_ones_are_refused_on_set():
    mod = model_node
    current = {n: entry[0] for n, entry in mod.PARAMETERS.items()}
    assert refusal({**current, "speed": 500}, mod.PARAMETERS, mod.LIMITS) is None

    class Changed:  # an rclpy Parameter as the set callback sees it
        def __init__(self, name):
            self.name = name

    for name in ("machine", "mode", "dt"):
        got = refusal(current, mod.PARAMETERS, mod.LIMITS, [Changed(name)])
        assert got == f"{name}: read-only (set it at start, with --ros-args -p)"
