"""Fault campaign on real processes (loopback, own domain): crashes, stalls, start order,
a second model, hostile messages on every input topic, bad runtime parameters. Each test
states its outcome; the bench records every twin topic and fails on any non-finite
number. Printed lines ("outcome: ...") are the measured counts."""

from __future__ import annotations

import json
import math

import pytest

pytest.importorskip("rclpy")

import campaign as cb  # noqa: E402
import ros_harness as rh  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

AXES = ["A.x", "A.y", "B.x", "B.y"]


def _running(bench: cb.Bench, more: int, since_steps: int = 0):
    """``more`` steps past ``since_steps``, and the probe has recorded samples and answers
    of the nodes: it records a writer only once it has matched it, and discovery can
    outlast hundreds of lockstep steps on a loaded machine."""
    return lambda: (bench.steps() >= since_steps + more and bool(bench.samples)
                    and bool(bench.answers))


def test_controller_sigkill_lockstep_waits_with_an_error_and_a_restart_resumes_losing_nothing(tmp_path):  # noqa: E501
    """Outcome: the model never steps without an answer; ERROR "waiting for currents since
    sample k" while the controller is dead, the sample number frozen; a new controller
    answers the republished sample and the run goes on; no sample lost, 0 unanswered."""
    b = cb.Bench(tmp_path)
    model = b.model()
    c1 = b.controller(name="controller1")
    try:
        b.wait(_running(b, 300), what="300 lockstep steps")
        c1.kill()
        b.nodes.remove(c1)
        n0 = len(b.diags)
        b.wait(lambda: (b.latest(cb.TWIN, n0) or {}).get("state") == "waiting_for_currents",
               30, "waiting_for_currents")
        n1 = len(b.diags)
        b.wait(lambda: len(b.statuses(cb.TWIN, n1)) >= 5, 30, "five statuses while waiting")
        frozen = b.statuses(cb.TWIN, n1)
        assert len({s["sample"] for s in frozen}) == 1, [s["sample"] for s in frozen]
        assert all(s["level"] == cb.ERROR and s["message"].startswith(
            f"waiting for currents since sample {frozen[0]['sample']}") for s in frozen), \
            [(s["level"], s["message"]) for s in frozen]
        k_wait = int(frozen[0]["sample"])
        i_restart = len(b.currents)
        b.controller(name="controller2")
        b.wait(lambda: b.steps() >= k_wait + 300, what="300 steps after the restart")
        # the probe records the new controller only once it has matched it, and discovery
        # can outlast 300 steps on a loaded machine (a CI run recorded no answer at all)
        b.wait(lambda: len(b.currents) > i_restart, what="an answer of the new controller "
               "recorded by the probe")
        last = b.latest(cb.TWIN)
        assert last["unanswered_steps"] == "0" and int(last["missing"]) == 1
    finally:
        codes = b.close()
    # SIGKILL takes the answers still in flight with it, and on a loaded host the probe can
    # lag the loop by a hundred samples: what must hold is that the first controller's
    # answers on the recording have no hole (only a tail can be lost), nor the second's
    top = max(k // b.dt_ns for k, _ in b.currents[:i_restart])
    assert top >= 100, f"only {top} answers of the first controller recorded"
    n = b.assert_lossless(answered=((0, top + 1), (b.first_answer_after(i_restart), 10**9)))
    assert not b.bad, b.bad[:5]
    assert codes["model"] == 0, model.output()
    print(f"outcome: waited at sample {k_wait} ({len(frozen)} ERROR statuses, sample frozen), "
          f"{n} samples, 0 lost, missing {last['missing']}, unanswered 0; {b.summary(model)}")


def test_model_sigkill_and_restart_while_the_controller_runs(tmp_path):
    """Outcome: the controller's watchdog trips (ERROR, zero current), it accepts the new
    model's stamps from 0 and levitates again (OK); the new model's run loses nothing."""
    b = cb.Bench(tmp_path)
    b.controller()
    m1 = b.model(name="model1")
    try:
        b.wait(_running(b, 300), what="300 steps of the first model")
        c0 = len(b.currents)  # the first answers may be zero (rotor centred), not these
        m1.kill()
        b.nodes.remove(m1)
        n0 = len(b.diags)
        b.wait(lambda: any(s["level"] == cb.ERROR and "watchdog" in s["message"]
                           for s in b.statuses(cb.CTRL, n0)), 30, "the controller's watchdog")
        # the zero currents went out once, stamped as the last answer (a model ignores it as
        # a repeat, a recorder keeps the first), and the trip is counted
        b.wait(lambda: any(not any(v) for _, v in b.currents[c0:]), 30, "the zero currents")
        i = next(j for j in range(c0, len(b.currents)) if not any(b.currents[j][1]))
        assert b.currents[i][0] == b.currents[i - 1][0] and any(b.currents[i - 1][1])
        assert b.latest(cb.CTRL)["watchdog_trips"] == "1"
        s0 = len(b.sensors)
        # the probe too must be matched before sample 0, or the recording may start later
        m2 = b.model(name="model2", min_subscribers=2)
        n1 = len(b.diags)
        b.wait(lambda: (b.latest(cb.TWIN, n1) or {}).get("state") == "running"
               and b.steps() >= 300, what="300 steps of the second model")
        b.wait(lambda: (b.latest(cb.CTRL, len(b.diags) - 1) or {}).get("message") ==
               "levitating", 30, "controller OK again")
    finally:
        codes = b.close()
    n = b.assert_lossless(since=s0, answered=((0, 0),))  # the answers of both runs mix
    assert b.sample_indices(s0)[0] == 0  # the new model starts at stamp 0, accepted
    assert not b.bad, b.bad[:5]
    assert codes["model2"] == 0
    print(f"outcome: watchdog ERROR, then levitating; second model {n} samples, 0 lost; "
          f"{b.summary(m2)}")


@pytest.mark.parametrize("who", ["controller", "model"])
def test_sigstop_sigcont_for_one_second_loses_nothing(tmp_path, who):
    """Outcome (controller stopped): the model waits (ERROR waiting_for_currents) and goes
    on when it answers. (model stopped): the controller's watchdog trips (ERROR); the
    model resumes where it was. Either way no sample lost and 0 unanswered steps."""
    b = cb.Bench(tmp_path)
    model = b.model()
    ctrl = b.controller()
    try:
        b.wait(_running(b, 300), what="300 steps")
        n0 = len(b.diags)
        target = ctrl if who == "controller" else model
        target.pause()
        try:
            b.spin_for(1.0)
        finally:
            target.resume()
        k = b.steps()
        b.wait(_running(b, 300, k), what="300 steps after the stall")
        seen = b.statuses(cb.TWIN if who == "controller" else cb.CTRL, n0)
        if who == "controller":
            assert any(s["state"] == "waiting_for_currents" and s["level"] == cb.ERROR
                       for s in seen)
        else:
            # the trip is counted and logged, whatever statuses the probe happened to see (a
            # CI run saw no ERROR status among them; this says whether it tripped at all)
            trips = int(b.latest(cb.CTRL)["watchdog_trips"])
            why = (f"watchdog_trips {trips}; statuses since the stall: "
                   f"{[(s['level'], s['message']) for s in seen]}\n{ctrl.output()[-2000:]}")
            assert trips >= 1 and "watchdog: no sensor data" in ctrl.output(), why
            if not any("watchdog" in s["message"] and s["level"] == cb.ERROR for s in seen):
                print(f"note: the watchdog tripped but no ERROR status reached the probe: {why}")
        last = b.latest(cb.TWIN)
        assert last["unanswered_steps"] == "0"
    finally:
        codes = b.close()
    n = b.assert_lossless()
    assert not b.bad, b.bad[:5]
    assert codes["model"] == 0 and codes["controller"] == 0
    print(f"outcome ({who} stopped 1 s): {n} samples, 0 lost, late {last['late']}, missing "
          f"{last['missing']}, repeats {last['repeats']}, unanswered 0")


def test_model_started_before_the_controller_waits_for_discovery_then_runs(tmp_path):
    """Outcome: WARN "waiting for discovery" (published at the status rate, nothing
    stepped) until the controller is there, then a lossless run. The other order
    (controller first) is what every lockstep test does."""
    b = cb.Bench(tmp_path)
    b.model()
    try:
        b.wait(lambda: len([s for s in b.statuses(cb.TWIN)
                            if s["state"] == "waiting_for_discovery"]) >= 3, 30,
               "three statuses waiting for discovery")
        early = [s for s in b.statuses(cb.TWIN) if s["state"] == "waiting_for_discovery"]
        assert all(s["level"] == cb.WARN and s["steps"] == "0" for s in early)
        assert not b.sensors  # nothing published before discovery
        b.controller()
        b.wait(_running(b, 300), what="300 steps")
    finally:
        codes = b.close()
    n = b.assert_lossless()
    assert b.sample_indices()[0] == 0 and not b.bad
    assert codes["model"] == 0
    print(f"outcome: {len(early)} WARN statuses waiting for discovery, then {n} samples, 0 lost")


def test_two_models_on_one_domain_is_an_error_on_both_models_and_the_controller(tmp_path):
    b = cb.Bench(tmp_path)
    b.controller()
    b.model(name="model1")
    b.nodes.append(rh.NodeProcess(
        "amb_model.model_node", {"machine": str(rh.MACHINE), "dt": 1e-4, "status_period": 0.05},
        tmp_path, b.env, name="model2", ros_args=("-r", "__node:=amb_model2")))
    try:
        def reported():
            nodes = {s.get("node") for s in b.statuses(cb.TWIN) if s["level"] == cb.ERROR
                     and "2 publishers on /amb/sensors (/amb_model, /amb_model2)" in s["message"]}
            ctrl = any(s["level"] == cb.ERROR and "2 publishers on /amb/sensors" in s["message"]
                       for s in b.statuses(cb.CTRL))
            return nodes == {"/amb_model", "/amb_model2"} and ctrl

        b.wait(reported, 60, "ERROR on both models and the controller")
    finally:
        codes = b.close()
    assert not b.bad, b.bad[:5]
    assert all(c == 0 for c in codes.values()), (codes, b.nodes[-1].output()[-3000:])
    print("outcome: ERROR '2 publishers on /amb/sensors (/amb_model, /amb_model2)' from both "
          "models and the controller")


def test_hostile_messages_on_every_input_topic_are_rejected_by_reason_and_lose_nothing(tmp_path):  # noqa: E501
    """NaN, inf, wrong length, unknown names, a stale stamp, bytes that are no JointState,
    then a 10 kHz flood (10 000 messages) on /amb/currents, /amb/sensors and
    /amb/speed_command while the loop runs.
    Outcome: every message counted under its reason on /diagnostics, nothing non-finite
    on any topic, no sample lost, 0 unanswered steps."""
    b = cb.Bench(tmp_path)
    model = b.model()
    b.controller()
    qos = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)
    node = b.probe.node
    pubs = {t: node.create_publisher(JointState, t, qos) for t in ("/amb/currents",
                                                                   "/amb/sensors")}
    speed = node.create_publisher(Float64, "/amb/speed_command", qos)
    flood = 10000

    def msg(stamp_ns: int, values, names=()):
        m = JointState(name=list(names), position=list(values), effort=list(values))
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        return m

    try:
        b.wait(_running(b, 300), what="300 steps")
        targets = {"/amb/currents": ("amb_model",), "/amb/sensors": ("amb_controller",)}
        b.wait(lambda: all(b.probe.reaches(p, t, targets[t]) for t, p in pubs.items())
               and b.probe.reaches(speed, "/amb/speed_command", ("amb_model",)), 30,
               "the injectors matched the model and the controller")
        b.wait(lambda: b.sample_indices(), 30, "samples recorded")
        now_k = b.samples[-1][1]
        for pub in pubs.values():
            now = now_k
            for m in (msg(now, [math.nan, 0, 0, 0]), msg(now, [math.inf, 0, 0, 0]),
                      msg(now, [0, 0, 0]), msg(now, [0, 0, 0, 0], ["a", "b", "c", "d"]),
                      msg(0, [1e-5, 0, 0, 0])):  # stale: the very first sample's stamp
                pub.publish(m)
            # bytes that are no JointState (the nodes take serialized messages; a typed
            # reader's middleware drops these without a word)
            pub.publish(b"\x00\x01\x00\x00" + b"\xff" * 40)
        for v in (math.nan, math.inf):
            speed.publish(Float64(data=v))

        def counts(name, key):
            s = b.latest(name)
            return int(s.get(key, -1)) if s else -1

        b.wait(lambda: counts(cb.TWIN, "rejected_non_finite") == 2
               and counts(cb.TWIN, "rejected_wrong_length") == 1
               and counts(cb.TWIN, "rejected_unknown_names") == 1
               and counts(cb.TWIN, "speed_command_rejected") == 2
               and counts(cb.CTRL, "rejected_non_finite") == 2
               and counts(cb.CTRL, "rejected_wrong_length") == 1
               and counts(cb.CTRL, "rejected_unknown_names") == 1
               and counts(cb.CTRL, "rejected_stale_stamp") == 1
               and counts(cb.TWIN, "rejected_malformed") == 1
               and counts(cb.CTRL, "rejected_malformed") == 1, 30, "single rejections")
        late_before = counts(cb.TWIN, "late")
        assert late_before >= 1  # the stale answer to sample 0
        # the flood: future stamps on /amb/currents, stale ones on /amb/sensors, speeds
        far = 10**15
        t0 = rh.time.monotonic()
        for i in range(flood):
            pubs["/amb/currents"].publish(msg(far + i * 100_000, [0.1, 0, 0, 0]))
            pubs["/amb/sensors"].publish(msg(0, [1e-5, 0, 0, 0]))
            speed.publish(Float64(data=float(i % 50)))
            if i % 200 == 0:
                b.probe.executor.spin_once(timeout_sec=0.0)
        speed.publish(Float64(data=0.0))
        rate = flood / (rh.time.monotonic() - t0)
        # each reader (KEEP_LAST 10 000) may drop part of a flood it cannot keep up with
        # (an idle machine: the model counted all 10 000, the controller ~9 300); what
        # arrived is counted under its reason
        b.wait(lambda: counts(cb.TWIN, "rejected_wrong_stamp") > 0, 120,
               "the flood counted by the model")
        k = b.steps()
        b.wait(_running(b, 300, k), what="300 steps after the flood")
        twin, ctrl = b.latest(cb.TWIN), b.latest(cb.CTRL)
        assert twin["unanswered_steps"] == "0" and twin["fault"] == ""
    finally:
        codes = b.close()
    # the probe injects 30 000 messages on the topics it also records: its recording of the
    # controller's answers is not reliable here (CI runs lost 15-20 answers before and
    # during the flood), so the samples are checked on the recording and the answers by
    # the model itself (unanswered_steps 0, asserted above: no step without its answer)
    n = b.assert_lossless(answered=((0, 0),))
    # the probe records its own injections too: exactly those 4 non-finite messages, no
    # node ever sent one (an echo would carry the same stamp and add entries)
    injected = sorted((t, now_k, [v, 0.0, 0.0, 0.0]) for t in ("currents", "sensors")
                      for v in (math.nan, math.inf))
    assert len(b.bad) == 4 and sorted(map(repr, b.bad)) == sorted(map(repr, injected)), b.bad
    assert codes["model"] == 0, model.output()
    assert int(ctrl["rejected_stale_stamp"]) >= 1
    ctrl_log = b.nodes[1].output()
    print(f"outcome: flood at {rate:.0f} msg/s per topic; model rejected {twin['rejected']} "
          f"(non_finite {twin['rejected_non_finite']}, wrong_length "
          f"{twin['rejected_wrong_length']}, unknown_names {twin['rejected_unknown_names']}, "
          f"malformed {twin['rejected_malformed']}, "
          f"wrong_stamp {twin['rejected_wrong_stamp']}), late {twin['late']}, speed commands "
          f"rejected {twin['speed_command_rejected']}; controller rejected {ctrl['rejected']} "
          f"(stale_stamp {ctrl['rejected_stale_stamp']} of {flood + 1} sent), watchdog trips "
          f"{ctrl_log.count('watchdog:')}; {n} samples, 0 lost, unanswered 0")


def test_bad_runtime_parameters_of_the_new_settings_are_refused_and_nothing_changes(tmp_path):
    b = cb.Bench(tmp_path)
    b.model()
    b.controller()
    try:
        b.wait(_running(b, 200), what="200 steps")
        for name, value, why in (
                ("on_missing_current", "skip", "on_missing_current: expected one of"),
                # ranges live in the descriptors: rclpy refuses them before the node sees them
                ("recorders", -1, "Parameter recorders out of range. Min: 0, Max: 16"),
                ("recorder_window", 0, "Parameter recorder_window out of range. Min: 1"),
                ("dt", -1e-4, "read-only parameter: dt")):
            r = b.probe.set_parameters("amb_model", **{name: value})[0]
            assert not r.successful and why in r.reason, (name, r.reason)
        for name, value, why in (
                ("allow_unstable", "yes", "allow_unstable: must be true or false"),
                ("gain_scale", 11.0, "Parameter gain_scale out of range Min: 0.0, Max: 10.0"),
                ("dt", -1e-4, "read-only parameter: dt")):
            r = b.probe.set_parameters("amb_controller", **{name: value})[0]
            assert not r.successful and why in r.reason, (name, r.reason)
        k = b.steps()
        b.wait(_running(b, 200, k), what="200 more steps")  # the same run goes on
        t = b.latest(cb.TWIN)
        assert t["on_missing_current"] == "wait" and t["recorders"] == "0" and t["dt"] == "0.0001"
        assert b.latest(cb.CTRL)["dt"] == "0.0001"
    finally:
        codes = b.close()
    n = b.assert_lossless()
    assert not b.bad and all(c == 0 for c in codes.values())
    print(f"outcome: 7 bad values refused with their reason, the run went on ({n} samples, "
          "0 lost)")


def test_lockstep_waits_for_its_recorders_and_realtime_does_not(tmp_path):
    """recorders: 1, recorder_window: 50; the test acks as recorder "probe_rec"
    (/amb/recorder_ack, std_msgs/Header, reliable depth 100). Outcome: no step before the
    ack of the handshake sample (WARN, then ERROR "waiting for recorder ..." after
    current_timeout), then the model runs exactly 50 samples ahead of the newest ack and
    waits; each ack lets it go on; nothing lost."""
    from rclpy.qos import QoSProfile as Q
    from std_msgs.msg import Header

    b = cb.Bench(tmp_path)
    b.controller()
    model = b.model(recorders=1, recorder_window=50)
    ack = b.probe.node.create_publisher(Header, "/amb/recorder_ack",
                                        Q(depth=100, reliability=ReliabilityPolicy.RELIABLE))

    def send(k: int) -> None:
        h = Header(frame_id="probe_rec")
        h.stamp.sec, h.stamp.nanosec = divmod(k * b.dt_ns, 1_000_000_000)
        ack.publish(h)

    try:
        b.wait(lambda: any(s["level"] == cb.ERROR and s["message"].startswith(
            "waiting for recorder ? since sample 0") for s in b.statuses(cb.TWIN)), 60,
            "ERROR waiting for the recorder")
        # the handshake sample is republished until acked: a late-matched probe gets it too
        b.wait(lambda: b.sample_indices() == [0], 30, "the handshake sample recorded")
        assert b.steps() == 0
        b.wait(lambda: b.probe.reaches(ack, "/amb/recorder_ack", ("amb_model",)), 30,
               "the ack matched the model")
        send(0)
        b.wait(lambda: max(b.sample_indices()) == 50 and b.latest(cb.TWIN)["state"] ==
               "waiting_for_recorders", 30, "50 samples ahead of the ack")
        n0 = len(b.diags)
        b.wait(lambda: len(b.statuses(cb.TWIN, n0)) >= 3, 30, "statuses while waiting")
        assert max(b.sample_indices()) == 50  # held there
        assert b.latest(cb.TWIN)["message"].startswith("waiting for recorder probe_rec")
        for k in (40, 100, 400):
            send(k)
            b.wait(lambda k=k: max(b.sample_indices()) == k + 50, 30, f"window after ack {k}")
    finally:
        codes = b.close()
    n = b.assert_lossless()
    assert not b.bad and codes["model"] == 0, model.output()
    print(f"outcome: waited for the recorder's first ack, then ran 50 samples ahead of each "
          f"ack; {n} samples, 0 lost")


def test_realtime_mode_runs_on_the_wall_clock_with_the_same_checks(tmp_path):
    """Realtime at 1 ms (the 1 kHz rig, the controller answering zero current: see
    test_twin_realtime.py) with a recorder required: it does not wait for the recorder,
    the samples flow, the status is published, nothing non-finite; killing the controller
    gives ERROR waiting_for_currents and counted unanswered steps (zero current)."""
    rig = str(rh.REPO / "examples" / "rig_1khz.yaml")
    b = cb.Bench(tmp_path, dt=1e-3)
    model = b.model(machine=rig, mode="realtime", recorders=1)
    ctrl = b.controller(machine=rig, enabled=False)
    try:
        b.wait(lambda: b.steps() >= 300, 60, "300 realtime steps")
        assert b.latest(cb.TWIN)["mode"] == "realtime" and b.latest(cb.TWIN)["fault"] == ""
        ctrl.kill()
        b.nodes.remove(ctrl)
        b.wait(lambda: (b.latest(cb.TWIN) or {}).get("state") == "waiting_for_currents"
               and b.latest(cb.TWIN)["level"] == cb.ERROR, 30, "waiting_for_currents")
        k = b.steps()
        b.wait(lambda: int(b.latest(cb.TWIN)["unanswered_steps"]) > 100
               and b.steps() > k + 100, 30, "realtime steps on without answers, counted")
        t = b.latest(cb.TWIN)
    finally:
        codes = b.close()
    # realtime never waits for a reader (a slow one may miss samples): the model's count
    summary = json.loads(b.summary(model).split("amb_model summary:", 1)[1])
    assert summary["unanswered_steps"] >= int(t["unanswered_steps"]) > 100
    assert not b.bad and codes["model"] == 0, model.output()
    print(f"outcome: realtime {t['steps']} steps, late {t['late']}, missing {t['missing']}, "
          f"unanswered {t['unanswered_steps']} after the controller died")
