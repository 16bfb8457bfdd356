"""Faults of the running twin: a controller crash and restart, bad parameters and a bad
machine file (real processes, loopback, own ROS_DOMAIN_ID)."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

import ros_harness as rh  # noqa: E402
import yaml  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

ERROR = 2
TWIN = "amb_model: twin"


def _latest(diags, name):
    for d in reversed(diags):
        if name in d:
            return d[name]
    return None


def test_with_on_missing_current_zero_a_controller_crash_drops_the_rotor_counted_and_a_restart_relevitates(tmp_path):  # noqa: E501
    """The explicit policy: zero current on a missing answer. Outcome: every such step in
    unanswered_steps, ERROR while the controller is silent, both bearings touch down (held
    at the clearance, finite), a new controller lifts the rotor back to zone A."""
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    probe = rh.Probe(dom)
    diags = probe.record(DiagnosticArray, "/diagnostics", keep=rh.diagnostic_values)
    model = rh.NodeProcess("amb_model.model_node",
                           {"machine": str(rh.MACHINE), "dt": 1e-4, "current_timeout": 0.2,
                            "status_period": 0.05, "on_missing_current": "zero"}, tmp_path, env)
    ctrl_params = {"machine": str(rh.MACHINE), "dt": 1e-4}
    ctrl = rh.NodeProcess("amb_controller.controller_node", ctrl_params, tmp_path, env,
                          name="controller1")
    ctrl2 = None
    try:
        def steps():
            c = _latest(diags, TWIN)
            return int(c["steps"]) if c else 0

        probe.spin_until(lambda: steps() > 1500, 60, "levitation", watch=(model, ctrl))
        assert _latest(diags, TWIN)["unanswered_steps"] == "0"
        assert _latest(diags, "amb_model: bearing A")["touchdown"] == "False"

        ctrl.kill()
        n_before = len(diags)

        def dropped():
            new = diags[n_before:]
            silent = any(d.get(TWIN, {}).get("stale") == "True" for d in new)
            # gravity drops the rotor onto both auxiliary bearings
            down = all(any(d.get(f"amb_model: bearing {b}", {}).get("touchdown") == "True"
                           for d in new) for b in "AB")
            return silent and down

        probe.spin_until(dropped, 30, "silent controller and touchdown", watch=(model,))
        cur = _latest(diags, TWIN)
        assert cur["level"] >= 1 and int(cur["unanswered_steps"]) > 0
        assert int(cur["missing"]) == int(cur["unanswered_steps"])
        bearing = _latest(diags, "amb_model: bearing A")
        assert bearing["level"] == ERROR and int(bearing["touchdown_samples"]) > 0
        assert model.alive()

        # the new controller starts disabled (answering zero current) until the probe has
        # heard it say where the rotor is: started enabled, it can lift the rotor before
        # the probe has matched its /diagnostics writer, and that status is never recorded
        ctrl2 = rh.NodeProcess("amb_controller.controller_node",
                               {**ctrl_params, "enabled": False}, tmp_path, env,
                               name="controller2")
        n_restart = len(diags)

        def down_and_said_so():
            return any(c["level"] == ERROR and "beyond its clearance" in c["message"]
                       for c in (d["amb_controller"] for d in diags[n_restart:]
                                 if "amb_controller" in d))

        probe.spin_until(down_and_said_so, 60, "the new controller's ERROR: the rotor is "
                         "down", watch=(model, ctrl2))
        reply = probe.call(SetBool, "/amb_controller/enable", SetBool.Request(data=True))
        assert reply.success and reply.message == "levitating", reply

        def relevitated():
            new = [d for d in diags[n_restart:] if "amb_model: bearing A" in d]
            if len(new) < 3:
                return False
            last = new[-1]
            return (last[TWIN]["stale"] == "False"
                    and all(last[f"amb_model: bearing {b}"]["zone"] == "A"
                            and last[f"amb_model: bearing {b}"]["touchdown"] == "False"
                            for b in "AB"))

        # the new controller first works through the samples queued while it started (a
        # loaded host takes minutes): the wait is long, the outcome asserted exactly
        probe.spin_until(relevitated, 240, "re-levitation", watch=(model, ctrl2))
        last = _latest(diags, "amb_model: bearing A")
        print(f"outcome: after restart bearing A {last['message']}; twin "
              f"{_latest(diags, TWIN)['message']}")
    except (TimeoutError, RuntimeError) as exc:
        raise AssertionError(f"{exc}\nlast diagnostics {diags[-3:]}\n--- model\n"
                             f"{model.output()}") from None
    finally:
        codes = [model.stop(), ctrl.stop()] + ([ctrl2.stop()] if ctrl2 else [])
        probe.close()
    assert codes[0] == 0 and codes[-1] == 0, model.output()


def test_bad_parameters_and_a_bad_machine_file_are_refused_with_the_reason_and_nodes_stay_up(tmp_path):  # noqa: E501
    bad = yaml.safe_load(rh.MACHINE.read_text())
    bad["magnetic_bearings"][0]["sensor"]["tau"] = -1e-5
    bad_file = tmp_path / "bad_machine.yaml"
    bad_file.write_text(yaml.safe_dump(bad))
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    probe = rh.Probe(dom)
    diags = probe.record(DiagnosticArray, "/diagnostics", keep=rh.diagnostic_values)
    ctrl = rh.NodeProcess("amb_controller.controller_node",
                          {"machine": str(bad_file), "dt": 1e-4, "status_period": 0.1},
                          tmp_path, env)
    model = rh.NodeProcess("amb_model.model_node",
                           {"machine": str(rh.MACHINE), "mode": "bogus", "status_period": 0.1},
                           tmp_path, env)
    try:
        probe.spin_until(lambda: _latest(diags, "amb_controller") and
                         _latest(diags, "amb_model: twin"), 30, "diagnostics",
                         watch=(ctrl, model))
        c = _latest(diags, "amb_controller")
        assert c["level"] == ERROR
        assert "magnetic_bearings[0].sensor.tau: must be >= 0" in c["message"], c
        assert "mode: expected one of ('lockstep', 'realtime'), got 'bogus'" in \
            _latest(diags, "amb_model: twin")["message"]

        # machine, mode and dt are read-only: fixed at start, refused at runtime with the
        # reason (a node that refused its start configuration stays up and says why)
        for name, value, why in (("machine", str(rh.MACHINE), "read-only"),
                                 ("gain_scale", -1.0, "gain_scale"),
                                 ("dt", 0.0, "read-only"),
                                 ("method", "euler", "method: expected one of"),
                                 ("machine", str(bad_file), "read-only")):
            r = probe.set_parameters("amb_controller", **{name: value})[0]
            assert not r.successful and why in r.reason, (name, r.reason)
        reply = probe.call(SetBool, "/amb_controller/enable", SetBool.Request(data=False))
        assert not reply.success and "not configured" in reply.message
        assert "sensor.tau" in reply.message

        r = probe.set_parameters("amb_model", mode="realtime", dt=1e-3)[0]
        assert not r.successful and "read-only" in r.reason, r.reason
        r = probe.set_parameters("amb_model", input_delay_steps=-1)[0]
        assert not r.successful and "input_delay_steps" in r.reason, r.reason
        r = probe.set_parameters("amb_model", machine=str(bad_file))[0]
        assert not r.successful and "read-only" in r.reason, r.reason
        assert ctrl.alive() and model.alive()
        print("refused:", r.reason)
    finally:
        codes = model.stop(), ctrl.stop()
        probe.close()
    assert codes == (0, 0), (model.output(), ctrl.output())
