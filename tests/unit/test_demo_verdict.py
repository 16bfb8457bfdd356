"""The twin demo tells the truth: what makes a run fail, from the recorders' accounts and
the model's diagnostics (pure parts of amb_bringup; no ROS started)."""

from pathlib import Path
from types import SimpleNamespace

import pytest

from amb_analysis.sample_ledger import SampleLedger
from amb_bringup.demo_client import DemoClient
from amb_bringup.demo_summary import Run, recording_line, recording_problems, verdict

PLAN = SimpleNamespace(steps=1000, dt=2e-5, clearance={"A": 2.5e-4, "B": 2.5e-4})
DT_NS = 20_000


def account(ks):
    led = SampleLedger()
    for k in ks:
        led.accept(k * DT_NS)
    return {"recorder": "r", **led.summary()}


def client(currents=None, faults=(), results=None):
    c = DemoClient.__new__(DemoClient)  # the bookkeeping only, no ROS node
    c.currents = dict(currents or {"missing": "0", "late": "0"})
    c.unanswered = int(c.currents.get("unanswered_steps", 0))
    c.faults = list(faults)
    c.results = results if results is not None else {"campbell": {"success": True}}
    c.touchdown = {"A": 0, "B": 0}
    return c


def run_with(c, recorders, recorded=None):
    return Run(client=c, recorders=recorders,
               recorded={"A": 1000, "B": 1000} if recorded is None else recorded)


def test_a_complete_run_has_nothing_to_say():
    acc = account([0, 0, 0] + list(range(1, 1000)))  # the handshake repeats sample 0
    assert recording_problems("orbit_viewer", acc, PLAN) == []
    assert recording_line("orbit_viewer", acc, PLAN) == \
        "orbit_viewer: 1000/1000 samples recorded, 0 lost, no gap"
    assert verdict(PLAN, run_with(client(), {"orbit_viewer": acc}), Path("x.rrd")) == []


def test_a_gap_a_late_start_and_a_missing_account_are_each_a_failure():
    gap = account([k for k in range(1000) if not 400 <= k < 413])
    assert recording_problems("v", gap, PLAN) == [
        "v lost 13 samples in 1 gaps (the first 13 after sample 399)",
        "v recorded 987 samples, expected 1000"]
    assert "13 lost in 1 gaps (the first: 13 after sample 399)" in recording_line("v", gap,
                                                                                 PLAN)
    late = account(range(5, 1000))
    assert recording_problems("v", late, PLAN) == ["v missed the first 5 samples",
                                                   "v recorded 995 samples, expected 1000"]
    assert recording_problems("v", None, PLAN) == ["v wrote no account of its recording"]
    problems = verdict(PLAN, run_with(client(), {"v": gap, "w": None}), Path("x.rrd"))
    assert len(problems) == 3


@pytest.mark.parametrize("currents, key, count", [
    ({"missing": "3"}, "missing", 3),  # a model without unanswered_steps: missing steps
    ({"missing": "7", "unanswered_steps": "0"}, "unanswered_steps", 0),  # waited, not stepped
    ({"missing": "7", "unanswered_steps": "4"}, "unanswered_steps", 4),
])
def test_steps_without_their_answer_fail_the_run(currents, key, count):
    c = client(currents)
    assert c.step_policy_counts() == (key, count)
    problems = verdict(PLAN, run_with(c, {"v": account(range(1000))}), Path("x.rrd"))
    assert problems == ([f"the model stepped {count} samples without their answer ({key})"]
                        if count else [])


def test_a_touchdown_fails_the_run():
    c = client()
    c.touchdown = {"A": 292, "B": 0}
    assert verdict(PLAN, run_with(c, {"v": account(range(1000))}), Path("x.rrd")) == [
        "the rotor touched the auxiliary bearing (A: 292 samples)"]


def test_a_fault_a_failed_analysis_and_a_short_rrd_fail_the_run():
    c = client(faults=["amb_model: twin: state non-finite"],
               results={"campbell": {"success": False}})
    problems = verdict(PLAN, run_with(c, {}, recorded={"A": 1000, "B": 10}), Path("x.rrd"))
    assert problems[0] == "an analysis failed"
    assert problems[1] == "the model reported a fault: amb_model: twin: state non-finite"
    assert problems[2].startswith("the recording x.rrd has")
    assert verdict(PLAN, Run(client=client(), recorded=None), Path("x.rrd")) == \
        ["no recording at x.rrd"]


def _status(name, message="", **values):
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    return DiagnosticStatus(name=name, message=message,
                            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


def test_the_client_latches_faults_and_the_largest_unanswered_count_from_diagnostics():
    pytest.importorskip("diagnostic_msgs")
    from diagnostic_msgs.msg import DiagnosticArray

    c = client()
    c.lift_k, c._prev_sample = 100, 0
    c.zone, c.touchdown = {"lift": {}, "run": {}}, {}
    ok = _status("amb_model: twin", "running", state="running", sample=5, steps=5,
                 missing=0, unanswered_steps=2, fault="")
    bearing = _status("amb_model: bearing A", "zone B", zone="B", clearance_use=0.3,
                      touchdown_samples=0)
    c._on_diag(DiagnosticArray(status=[ok, bearing]))
    assert c.faults == [] and c.unanswered == 2 and c.zone["lift"]["A"] == ("B", 0.3)
    bad = _status("amb_model: twin", "FAULT: state not finite", state="fault",
                  sample=9, steps=9, missing=0, unanswered_steps=0, fault="")
    c._on_diag(DiagnosticArray(status=[bad]))
    c._on_diag(DiagnosticArray(status=[bad]))  # latched once
    named = _status("amb_model: twin", "x", fault="rotor beyond the clearance")
    c._on_diag(DiagnosticArray(status=[named]))
    assert c.faults == ["amb_model: twin: FAULT: state not finite",
                        "amb_model: twin: rotor beyond the clearance"]
    assert c.unanswered == 2  # the largest count seen stays
