"""The contract is enough: examples/external_controller.py (plain rclpy, written only from
docs/twin_contract.md) levitates the twin's rotor, answering every sample once."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

pytest.importorskip("rclpy")

import ros_harness as rh  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from amb_bringup import supervisor  # noqa: E402
from amb_model.machine import Machine  # noqa: E402
from amb_model.twin import Twin  # noqa: E402

EXAMPLE = rh.REPO / "examples" / "external_controller.py"
DT = 1e-4
GAINS = {"kp": 1.0e4, "ki": 1.0e5, "kd": 10.0, "max_current": 1.8}


def _example_module():
    spec = importlib.util.spec_from_file_location("external_controller", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_example_imports_nothing_of_this_project():
    text = EXAMPLE.read_text()
    for pkg in ("amb_model", "amb_controller", "amb_analysis", "amb_bringup"):
        assert pkg not in text, pkg


def test_external_controller_levitates_the_twin_and_answers_every_sample(tmp_path):
    n, offset = 3000, (0.0, -1.0e-4)
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    probe = rh.Probe(dom)
    sensors = probe.record(JointState, "/amb/sensors",
                           keep=lambda m: (rh.stamp_index(m.header.stamp, DT), list(m.position)))
    currents = probe.record(JointState, "/amb/currents",
                            keep=lambda m: (rh.stamp_index(m.header.stamp, DT), list(m.effort),
                                            list(m.name)))
    diags = probe.record(DiagnosticArray, "/diagnostics", keep=rh.diagnostic_values)
    ctrl = supervisor.launch(
        "external_controller",
        [sys.executable, str(EXAMPLE), "--ros-args"]
        + [a for k, v in GAINS.items() for a in ("-p", f"{k}:={v}")],
        log_path=tmp_path / "external_controller.log", env=env, cwd=tmp_path)
    model = None
    try:
        probe.wait_for_publisher("/amb/currents", watch=(ctrl,))
        model = rh.NodeProcess("amb_model.model_node",
                               {"machine": str(rh.MACHINE), "mode": "lockstep", "dt": DT,
                                "max_steps": n, "min_subscribers": 2,
                                "current_timeout": 30.0,  # never step without an answer
                                "initial_offset": list(offset)}, tmp_path, env)
        probe.spin_until(lambda: len({k for k, *_ in currents}) >= n
                         and any(int(d.get("amb_model: twin", {}).get("steps", 0)) >= n
                                 for d in diags[-3:]),
                         240, f"{n} answered samples and the model's final status",
                         watch=(model, ctrl))
    except (TimeoutError, RuntimeError) as exc:
        raise AssertionError(f"{exc}\n--- model\n{model.output() if model else ''}\n"
                             f"--- controller\n{ctrl.output()}") from None
    finally:
        codes = [p.stop() for p in (model, ctrl) if p]
        probe.close()
    assert codes == [0, 0], ctrl.output()

    first_y, first_u = {}, {}
    for k, y in sensors:
        first_y.setdefault(k, y)
    for k, u, names in currents:
        assert names == ["A.x", "A.y", "B.x", "B.y"], names
        if k in first_u:  # only the handshake's sample 0 may be answered again, identically
            assert k == 0 and u == first_u[k]
        first_u.setdefault(k, u)
    assert sorted(first_u) == list(range(n)) and sorted(first_y) == list(range(n))
    status = diags[-1]["amb_model: twin"]
    assert int(status["missing"]) == 0, status
    assert int(status.get("unanswered_steps", 0)) == 0, status

    y = np.array([first_y[k] for k in range(n)])
    settled = np.abs(y[n - 500:]).max()
    clearance = 2.5e-4
    print(f"external PID: start {np.abs(y[0]).max() * 1e6:.0f} um off centre, last 500 "
          f"samples within {settled * 1e6:.3f} um of the centre (clearance "
          f"{clearance * 1e6:.0f} um)")
    assert np.abs(y[0, 1] - offset[1]) < 1e-6  # it did start off centre
    assert settled < 0.02 * clearance  # levitating near the centre, gravity included

    # and it is the loop the example's law and the twin core make offline (same numbers)
    pid = _example_module().PidAxis
    twin = Twin(Machine.from_yaml(rh.MACHINE), DT, initial_offset=complex(*offset))
    axes = [pid(GAINS["kp"], GAINS["ki"], GAINS["kd"], GAINS["max_current"]) for _ in range(4)]
    ref = np.empty_like(y)
    for k in range(n):
        ref[k] = twin.measure()
        twin.step(np.array([a.step(v, DT) for a, v in zip(axes, ref[k], strict=True)]))
    err = np.abs(y - ref).max()
    print(f"twin + external controller vs the same law offline: max |dy| = {err:.2e} m")
    assert err <= 1e-9 * np.abs(y).max()  # dt from stamp differences: round-off only
