"""Honest start-up and the fault of a runaway, on real processes: the controller refuses a
law whose sampled loop is unstable (unless allow_unstable), dt from the machine file,
a dt mismatch between the nodes is an ERROR, a divergent loop is a FAULT that stops the
samples and ~/reset recovers, and the README's recipe with the shipped parameter files
levitates the rig exactly as the offline loop does."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")

import campaign as cb  # noqa: E402
import ros_harness as rh  # noqa: E402
import yaml  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from amb_analysis.simulate import simulate  # noqa: E402
from amb_analysis.startup_check import loop_verdict  # noqa: E402
from amb_model.machine import Machine  # noqa: E402

RIG = rh.REPO / "config" / "machines" / "rig_two_bearing.yaml"


def test_controller_refuses_an_unstable_law_naming_dt_mode_and_largest_stable_dt(tmp_path):
    v = loop_verdict(Machine.from_yaml(RIG), 1e-4)
    b = cb.Bench(tmp_path)
    refused = b.controller(name="refused", machine=str(RIG), dt=1e-4)
    try:
        b.wait(lambda: b.latest(cb.CTRL) is not None, 60, "the controller's status")
        st = b.latest(cb.CTRL)
        assert st["level"] == cb.ERROR and st["state"] == "refused"
        for part in ("not running: refused: sampled loop UNSTABLE at dt 0.0001 s",
                     f"{v.mode_hz:.1f} Hz mode, growth rate {v.growth:.4g} 1/s",
                     f"largest stable dt found {v.largest_stable_dt:.3g} s",
                     "set allow_unstable:=true"):
            assert part in st["message"], (part, st["message"])
        assert "sampled loop UNSTABLE at dt 0.0001 s" in refused.output()  # and in the log
        # dt is fixed for the node's life (read-only): a new dt means a new start
        r = b.probe.set_parameters("amb_controller", dt=2e-5)[0]
        assert not r.successful and "read-only parameter: dt" in r.reason, r.reason
        assert refused.stop() == 0
        b.nodes.remove(refused)
        n0 = len(b.diags)
        b.controller(name="stable", machine=str(RIG), dt=2e-5)
        b.wait(lambda: b.latest(cb.CTRL, n0) is not None, 60, "the restarted controller")
        again = b.latest(cb.CTRL, n0)
        assert again["level"] == cb.OK and again["state"] == "waiting", again
        assert again["dt"] == "2e-05"
    finally:
        b.close()
    print(f"outcome: refused with '{st['message']}'")


def test_allow_unstable_runs_the_law_with_a_warning(tmp_path):
    b = cb.Bench(tmp_path)
    b.controller(machine=str(RIG), dt=1e-4, allow_unstable=True)
    try:
        b.wait(lambda: b.latest(cb.CTRL) is not None, 60, "the controller's status")
        st = b.latest(cb.CTRL)
        assert st["level"] == cb.WARN and st["state"] == "waiting"
        assert "allow_unstable: sampled loop UNSTABLE at dt 0.0001 s" in st["message"]
    finally:
        b.close()


def test_dt_zero_takes_the_machine_files_twin_dt_and_without_one_both_nodes_refuse(tmp_path):
    d = yaml.safe_load(rh.MACHINE.read_text())
    del d["twin"]
    plain = tmp_path / "no_twin_dt.yaml"
    plain.write_text(yaml.safe_dump(d))
    b = cb.Bench(tmp_path)
    b.controller(name="c_rig", machine=str(RIG), dt=0.0)
    b.model(name="m_plain", dt=0.0, machine=str(plain))
    try:
        b.wait(lambda: b.latest(cb.CTRL) is not None and b.latest(cb.TWIN) is not None, 60,
               "both statuses")
        assert b.latest(cb.CTRL)["dt"] == "2e-05"
        t = b.latest(cb.TWIN)
        assert t["level"] == cb.ERROR and t["state"] == "idle"
        assert "dt: 0 means the machine file's twin.dt, which" in t["message"]
        assert "does not give" in t["message"]
        r = b.probe.set_parameters("amb_controller", machine=str(plain))[0]
        assert not r.successful and "read-only parameter: machine" in r.reason, r.reason
    finally:
        b.close()
    b = cb.Bench(tmp_path)
    b.controller(name="c_plain", machine=str(plain), dt=0.0)
    try:
        b.wait(lambda: b.latest(cb.CTRL) is not None, 60, "the controller's status")
        c = b.latest(cb.CTRL)
        assert c["level"] == cb.ERROR and c["state"] == "refused", c
        assert "dt: 0 means the machine file's twin.dt, which" in c["message"]
    finally:
        b.close()


def test_a_dt_mismatch_between_model_and_controller_is_an_error(tmp_path):
    b = cb.Bench(tmp_path)
    b.model()  # 1e-4 s
    b.controller(dt=2e-4)
    try:
        spacing = "dt mismatch: samples spaced 0.0001 s, this controller runs at dt 0.0002 s"
        declared = ("dt mismatch: the model reports dt 0.0001 s on /diagnostics, this "
                    "controller runs at dt 0.0002 s")
        for text in (spacing, declared):  # from the stamps, and from the model's status
            b.wait(lambda text=text: any(s["level"] == cb.ERROR and text in s["message"]
                                         for s in b.statuses(cb.CTRL)), 60, text)
        st = next(s for s in b.statuses(cb.CTRL) if spacing in s["message"])
    finally:
        b.close()
    assert not b.bad
    print(f"outcome: {st['message']}")


def test_a_runaway_is_a_fault_that_stops_the_samples_and_reset_recovers(tmp_path):
    """The test rig without clearances at dt 2 ms (its sampled loop grows at ~180 1/s),
    the controller told allow_unstable. Outcome: the model warns at start with the
    verdict, then FAULT (ERROR naming the runaway and the verdict), no sample after it,
    nothing non-finite anywhere; ~/reset clears the fault and samples flow again."""
    d = yaml.safe_load(rh.MACHINE.read_text())
    for bearing in d["magnetic_bearings"]:
        del bearing["clearance"]
    machine = tmp_path / "no_clearance.yaml"
    machine.write_text(yaml.safe_dump(d))
    b = cb.Bench(tmp_path, dt=2e-3)
    # the runaway takes a few samples: the model waits for two readers of its samples (the
    # controller and this probe), so the probe records from sample 0
    model = b.model(machine=str(machine), initial_offset=[0.0, -1e-4], min_subscribers=2)
    b.controller(machine=str(machine), allow_unstable=True)
    try:
        b.wait(lambda: (b.latest(cb.TWIN) or {}).get("state") == "fault", 60, "the fault")
        early = b.statuses(cb.TWIN)[0]
        assert early["level"] >= cb.WARN and "sampled loop UNSTABLE at dt 0.002 s" in \
            early["message"]
        st = b.latest(cb.TWIN)
        assert st["level"] == cb.ERROR
        assert "fault: runaway: bearing" in st["message"]
        assert "beyond the runaway bound 0.00025 m (no clearance given)" in st["message"]
        assert "(sampled loop UNSTABLE at dt 0.002 s" in st["message"]
        bearing = b.latest("amb_model: bearing A")
        assert bearing["level"] == cb.ERROR and bearing["message"].startswith("fault (last")
        k_fault = int(st["fault"].split("at sample ")[1].split()[0])
        n_fault = len(b.diags)
        b.wait(lambda: len(b.statuses(cb.TWIN, n_fault)) >= 5, 30, "statuses in fault")
        assert max(b.sample_indices()) < k_fault  # the runaway state never went out
        reply = b.probe.call(Trigger, "/amb_model/reset", Trigger.Request())
        assert reply.success and "cleared fault: runaway" in reply.message
        b.wait(lambda: max(b.sample_indices()) > k_fault, 30, "samples after the reset")
    finally:
        codes = b.close()
    assert not b.bad, b.bad[:5]
    assert codes["model"] == 0, model.output()
    assert "FAULT: runaway" in model.output()
    print(f"outcome: WARN at start, FAULT at sample {k_fault}: {st['message'][:160]}...; "
          f"reset: {reply.message}")


def test_the_readme_recipe_with_the_shipped_parameter_files_levitates_the_rig_exactly(tmp_path):  # noqa: E501
    """config/nodes/model.yaml and controller.yaml as shipped (dt 0: the rig's twin.dt,
    20 us), run from the repository root; only max_steps (to end) and min_subscribers
    (so the probe is matched before the first sample) added. Outcome: the controller
    accepts its law (stable at 2e-05 s), the first 3000 samples equal the offline loop to
    round-off, no fault, 0 unanswered, the rotor lifted from 100 um to zone A."""
    n = 3000
    b = cb.Bench(tmp_path, dt=2e-5)
    cfg = rh.REPO / "config" / "nodes"
    ctrl = rh.NodeProcess("amb_controller.controller_node", {}, tmp_path, b.env,
                          name="controller", params_file=cfg / "controller.yaml", cwd=rh.REPO)
    b.nodes.append(ctrl)
    try:
        b.probe.wait_for_publisher("/amb/currents", watch=(ctrl,))
        model = rh.NodeProcess("amb_model.model_node", {"max_steps": n, "min_subscribers": 2},
                               tmp_path, b.env, name="model", params_file=cfg / "model.yaml",
                               cwd=rh.REPO)
        b.nodes.append(model)
        b.wait(lambda: len(b.sample_indices()) >= n
               and len({k for k, _ in b.currents}) >= n
               and (b.latest(cb.TWIN) or {}).get("state") == "done", 300, f"{n} samples")
        twin = b.latest(cb.TWIN)
        st = [s for s in b.statuses(cb.CTRL) if s["state"] == "running"][-1]
    finally:
        codes = b.close()
    assert codes == {"model": 0, "controller": 0}, (model.output(), ctrl.output())
    b.assert_lossless()
    assert not b.bad
    assert twin["unanswered_steps"] == "0" and twin["fault"] == "" and twin["dt"] == "2e-05"
    assert twin["loop_stable"] == "True" and "stable at dt 2e-05 s" in ctrl.output()
    assert st["level"] == cb.OK and st["message"] == "levitating", st
    seen = {}
    for k, y in b.sensors:
        seen.setdefault(k // b.dt_ns, y)
    y = np.array([seen[k] for k in range(n)])
    sim = simulate(Machine.from_yaml(RIG), 2e-5, n, initial_offset=-1e-4j)
    dy = np.abs(y - sim.positions[:n]).max()
    assert dy <= 1e-12 * np.abs(y).max(), dy
    assert np.abs(y[-1]).max() < 0.3 * 2.5e-4  # zone A of the 250 um clearance
    print(f"outcome: README recipe, {n} samples at 20 us equal the offline loop "
          f"(max |dy| {dy:.1e} m); |y| {np.abs(y[0]).max() * 1e6:.0f} -> "
          f"{np.abs(y[-1]).max() * 1e6:.1f} um; controller '{st['message']}'")
