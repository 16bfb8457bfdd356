"""Recorders of the twin lose nothing: the rosbag2 recorder's bag equals the offline
simulation sample for sample, and a stalled orbit viewer holds the lockstep model back
(recorder-ack protocol) instead of losing samples. Real processes, loopback, own domain."""

from __future__ import annotations

import json
import signal
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("rosbags")

import ros_harness as rh  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from amb_analysis.simulate import simulate  # noqa: E402
from amb_bringup.bag_file import read_bag  # noqa: E402
from amb_model.machine import Machine  # noqa: E402

DT = 1e-4
DT_NS = 100_000
# lockstep waits this long [s wall] for an answer before the model steps without it: far
# longer than any stall of a loaded machine, so the loop is the offline one
PATIENCE = 30.0
# longest stall of the viewer [s]: below Fast DDS's participant lease (20 s), past which
# the model's writer drops the stopped reader and a volatile writer never resends what
# it missed (measured: 1103 samples lost after a ~25 s stall, KEEP_ALL notwithstanding)
STALL_MAX = 12.0


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _acks(probe):
    return probe.record(Header, "/amb/recorder_ack", keep=lambda m: (m.frame_id, _ns(m.stamp)))


def _newest_ack(acks, name: str) -> int:
    return max((ns for n, ns in acks if n == name), default=-1)


def _fail(exc, *procs):
    return AssertionError(f"{exc}\n" + "\n".join(f"--- {p.name}\n{p.output()}"
                                                 for p in procs if p))


def test_bag_recorder_bag_equals_the_offline_simulation_sample_for_sample(tmp_path):
    n = 600
    opts = dict(initial_offset=[1.0e-4, -0.5e-4], initial_speed=0.0, speed=800.0,
                acceleration=4000.0)
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    probe = rh.Probe(dom)
    acks = _acks(probe)
    bag_dir = tmp_path / "bag"
    account = tmp_path / "bag_recorder.json"
    bag = rh.NodeProcess("amb_bringup.bag_recorder",
                         {"output": str(bag_dir), "summary_path": str(account)}, tmp_path, env)
    ctrl = rh.NodeProcess("amb_controller.controller_node",
                          {"machine": str(rh.MACHINE), "dt": DT}, tmp_path, env)
    model = None
    try:
        probe.spin_until(lambda: probe.node.count_subscribers("/amb/sensors") >= 2
                         and probe.node.count_subscribers("/amb/currents") >= 1, 30,
                         "bag recorder and controller", watch=(bag, ctrl))
        model = rh.NodeProcess("amb_model.model_node",
                               {"machine": str(rh.MACHINE), "mode": "lockstep", "dt": DT,
                                "max_steps": n, "min_subscribers": 2, "recorders": 1,
                                "current_timeout": PATIENCE, **opts},
                               tmp_path, env)
        probe.spin_until(lambda: _newest_ack(acks, "bag_recorder") >= (n - 1) * DT_NS, 90,
                         f"the bag recorder's ack of sample {n - 1}", watch=(model, bag, ctrl))
    except (TimeoutError, RuntimeError) as exc:
        raise _fail(exc, model, ctrl, bag) from None
    finally:  # the recorder first: it drains while the writers can still repeat a loss
        codes = [bag.stop()] + [p.stop() for p in (model, ctrl) if p]
        probe.close()
    assert codes == [0, 0, 0], (model.output(), ctrl.output(), bag.output())

    got = read_bag(bag_dir)
    assert {"/amb/sensors", "/amb/currents", "/clock", "/diagnostics", "/amb/speed",
            "/amb/recorder_ack"} <= set(got), set(got)
    ks = [round(_ns(m.header.stamp) / DT_NS) for _, m in got["/amb/sensors"]]
    assert ks == list(range(n)), "every sample once, in order (the handshake repeats dropped)"
    # /clock goes out while it has a reader (the bag): the sample times, in order (a
    # republished handshake sample repeats its time), to the last sample
    clock = [_ns(m.clock) for _, m in got["/clock"]]
    times = sorted(set(clock))
    assert clock == sorted(clock) and all(c % DT_NS == 0 for c in times), clock[:20]
    assert times[-1] == (n - 1) * DT_NS and len(times) >= n // 2, (len(times), times[-1])
    first = {}
    for _, m in got["/amb/currents"]:  # the controller answers each handshake repeat again
        first.setdefault(round(_ns(m.header.stamp) / DT_NS), np.asarray(m.effort))
    assert sorted(first) == list(range(n)), "every answer in the bag"
    y = np.array([m.position for _, m in got["/amb/sensors"]])
    u = np.array([first[k] for k in range(n)])
    assert [list(m.name) for _, m in got["/amb/sensors"][:1]] == [["A.x", "A.y", "B.x", "B.y"]]

    sim = simulate(Machine.from_yaml(rh.MACHINE), DT, n,
                   initial_offset=complex(*opts["initial_offset"]), speed=0.0,
                   target_speed=800.0, acceleration=4000.0)
    dy = np.abs(y - sim.positions[:n]).max()
    du = np.abs(u - sim.currents[:n]).max()
    print(f"bag vs offline over {n} samples: max |dy| = {dy:.3e} m (signal "
          f"{np.abs(y).max():.2e} m), max |du| = {du:.3e} A (signal {np.abs(u).max():.2e} A)")
    assert dy <= 1e-12 * np.abs(y).max()
    assert du <= 1e-12 * np.abs(u).max()

    acc = json.loads(account.read_text())
    assert (acc["recorder"], acc["stored"], acc["missing"], acc["first_ns"]) == \
        ("bag_recorder", n, 0, 0), acc
    assert "bag closed" in bag.output()


def _model_waits_for_recorders(probe) -> bool:
    """Whether the running model declares the ``recorders`` parameter (the model side of
    the recorder-ack protocol)."""
    from rcl_interfaces.srv import ListParameters

    res = probe.call(ListParameters, "/amb_model/list_parameters", ListParameters.Request())
    return "recorders" in res.result.names


def test_a_stalled_viewer_holds_the_model_back_and_loses_nothing(tmp_path):
    n, window = 5000, 1000
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    probe = rh.Probe(dom)
    acks = _acks(probe)
    published = probe.record(JointState, "/amb/sensors",
                             keep=lambda m: round(_ns(m.header.stamp) / DT_NS))
    account = tmp_path / "orbit_viewer.json"
    viewer = rh.NodeProcess("amb_analysis.orbit_viewer",
                            {"output": str(tmp_path / "orbits.rrd"),
                             "summary_path": str(account)}, tmp_path, env)
    ctrl = rh.NodeProcess("amb_controller.controller_node",
                          {"machine": str(rh.MACHINE), "dt": DT}, tmp_path, env)
    model = None
    lead = []  # samples published ahead of the viewer's ack while it was stopped
    try:
        probe.spin_until(lambda: probe.node.count_subscribers("/amb/sensors") >= 3, 30,
                         "viewer and controller", watch=(viewer, ctrl))
        model = rh.NodeProcess("amb_model.model_node",
                               {"machine": str(rh.MACHINE), "mode": "lockstep", "dt": DT,
                                "max_steps": n, "min_subscribers": 3, "recorders": 1,
                                "recorder_window": window, "current_timeout": PATIENCE,
                                "initial_offset": [1e-4, -1e-4]}, tmp_path, env)
        probe.spin_until(lambda: _newest_ack(acks, "orbit_viewer") >= 300 * DT_NS, 60,
                         "the viewer's first acks", watch=(model, viewer, ctrl))
        waits = _model_waits_for_recorders(probe)
        viewer.proc.send_signal(signal.SIGSTOP)
        try:  # the stall under test: at least 4 s, and until the model either ran clearly
            # past the window or stopped advancing (held back) for 2 s
            t_stop = t_new = time.monotonic()
            newest = -1
            while True:
                probe.executor.spin_once(timeout_sec=0.05)
                now = time.monotonic()
                if published and max(published) != newest:
                    newest, t_new = max(published), now
                    lead.append(newest - _newest_ack(acks, "orbit_viewer") // DT_NS)
                if now - t_stop >= 4.0 and (now - t_new >= 2.0 or now - t_stop > STALL_MAX
                                            or (lead and lead[-1] > window + 100)
                                            or newest >= n - 1):
                    break
        finally:
            viewer.proc.send_signal(signal.SIGCONT)
        probe.spin_until(lambda: _newest_ack(acks, "orbit_viewer") >= (n - 1) * DT_NS, 120,
                         f"the viewer's ack of sample {n - 1}", watch=(model, viewer, ctrl))
    except (TimeoutError, RuntimeError) as exc:
        raise _fail(exc, model, ctrl, viewer) from None
    finally:
        codes = [p.stop() for p in (model, ctrl, viewer) if p]
        probe.close()
    assert codes == [0, 0, 0], viewer.output()
    acc = json.loads(account.read_text())
    print(f"viewer stalled: {acc['stored']}/{n} stored, {acc['missing']} missing; "
          f"largest lead of the model over the viewer's ack while stopped: {max(lead)} "
          f"samples (window {window})")
    assert (acc["stored"], acc["missing"], acc["first_ns"], acc["newest_ns"]) == \
        (n, 0, 0, (n - 1) * DT_NS), acc
    if not waits:
        pytest.xfail("needs model-side recorder acks (H8a): this model does not wait for "
                     f"recorders and ran {max(lead)} samples ahead of the stopped viewer")
    assert max(lead) <= window + 1, f"the model ran {max(lead)} samples ahead of the viewer"
