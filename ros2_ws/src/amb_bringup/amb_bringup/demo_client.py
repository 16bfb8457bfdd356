"""The twin demo's own ROS node (own context): watches the run, calls the analyses.

It is a recorder of the recorder-ack protocol (name ``twin_demo``): it needs every sample
for the peak-orbit table, so the model waits for it as for the orbit viewer. It keeps

- the peak orbit radius of each bearing, for the lift-off and the run-up;
- from ``/diagnostics``: the model's counts (late, missing, ``unanswered_steps``), any
  fault it reported (latched), the worst clearance zone and touchdown samples;
- from ``/amb/recorder_ack``: the newest stamp each recorder acknowledged;
- the answers of the analysis node's services.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from amb_analysis.recorder_ack import ACK_QOS, ACK_TOPIC, SENSOR_QOS, RecorderAck
from amb_analysis.run_plan import Plan
from amb_analysis.sample_ledger import stamp_ns
from amb_model.lockstep import TWIN_STATUS

ANALYSES = ("campbell", "eigen_loci", "unbalance_response", "static_response", "root_locus",
            "sensitivity")
NAME = "twin_demo"  # this client's recorder name
MODEL_STATUS = TWIN_STATUS  # the model's loop status


@dataclass
class Peak:
    radius: float = 0.0  # m
    sample: int = -1


class DemoClient:
    """Counts and peaks of a planned run, fed by the topics; :meth:`spin` drives it."""

    def __init__(self, plan: Plan) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64, Header
        from std_srvs.srv import Trigger

        self.rclpy, self.Trigger = rclpy, Trigger
        self.plan = plan
        self.dt_ns = round(plan.dt * 1e9)
        self.lift_k = plan.lift_steps
        self.context = rclpy.Context()
        # our own SIGINT/SIGTERM handlers stay: Ctrl-C stops the nodes, then this client
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("amb_twin_demo", context=self.context)
        self.executor = EventsExecutor(context=self.context)  # spin_once only
        self.executor.add_node(self.node)
        self.recorder = RecorderAck(self.node, NAME)
        self.node.create_subscription(JointState, "/amb/sensors", self._on_sample, SENSOR_QOS)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)
        self.node.create_subscription(Float64, "/amb/speed", self._on_speed, 10)
        self.node.create_subscription(Header, ACK_TOPIC, self._on_ack, ACK_QOS)
        self.pairs: list[tuple[str, int, int]] | None = None
        self.peaks: dict[str, dict[str, Peak]] = {"lift": {}, "run": {}}
        self.zone: dict[str, dict[str, tuple[str, float]]] = {"lift": {}, "run": {}}
        self.touchdown: dict[str, int] = {}
        self.currents: dict[str, str] = {}  # the model's latest "currents" status values
        self.faults: list[str] = []  # every distinct fault the model reported
        self.unanswered = 0  # most steps taken without their answer the model reported
        self.acks: dict[str, int] = {}  # recorder -> newest acknowledged stamp [ns]
        self.speed = 0.0
        self._prev_sample = 0
        self.clients = {name: self.node.create_client(Trigger, f"/amb_analysis/compute_{name}")
                        for name in ANALYSES}
        self.futures: dict = {}
        self.results: dict[str, dict] = {}

    # ------------------------------------------------------------------ samples

    @property
    def samples(self) -> int:
        """Distinct samples this client received."""
        return self.recorder.ledger.stored

    @property
    def newest(self) -> int:
        """Index of the newest sample received (-1 before the first)."""
        ns = self.recorder.ledger.newest_ns
        return -1 if ns is None else round(ns / self.dt_ns)

    def _on_sample(self, msg) -> None:
        if not self.recorder.offer(msg.header.stamp):  # the handshake repeats sample 0
            return
        k = self.newest
        if self.pairs is None:
            names = list(msg.name)
            bearings = [n[:-2] for n in names if n.endswith(".x")]
            self.pairs = [(b, names.index(f"{b}.x"), names.index(f"{b}.y")) for b in bearings
                          if f"{b}.y" in names]
        pos = msg.position
        peaks = self.peaks["lift" if k < self.lift_k else "run"]
        for b, ix, iy in self.pairs:
            r = math.hypot(pos[ix], pos[iy])
            p = peaks.get(b)
            if p is None:
                peaks[b] = p = Peak()
            if r > p.radius:
                p.radius, p.sample = r, k
        self.recorder.stored()

    def _on_speed(self, msg) -> None:
        self.speed = msg.data

    def _on_ack(self, msg) -> None:
        ns = stamp_ns(msg.stamp.sec, msg.stamp.nanosec)
        self.acks[msg.frame_id] = max(ns, self.acks.get(msg.frame_id, -1))

    def _on_diag(self, arr) -> None:
        values = {st.name: {kv.key: kv.value for kv in st.values} | {"_message": st.message}
                  for st in arr.status}
        for name, v in values.items():  # any model status that says fault
            if not name.startswith("amb_model"):
                continue
            fault = v.get("fault", "")
            if fault or v.get("state") == "fault":
                text = f"{name}: {fault or v['_message']}"
                if text not in self.faults:
                    self.faults.append(text)
        cur = values.get(MODEL_STATUS)
        if cur is None:  # the loop's status under another name: the one counting steps
            cur = next((v for n, v in values.items() if n.startswith("amb_model")
                        and "steps" in v), None)
        if cur is None:
            return
        self.currents = cur
        try:
            self.unanswered = max(self.unanswered, int(cur.get("unanswered_steps", 0)))
        except ValueError:
            pass
        phase = "lift" if self._prev_sample < self.lift_k else "run"
        try:
            self._prev_sample = int(cur.get("sample", 0))
        except ValueError:
            pass
        for name, v in values.items():
            if not name.startswith("amb_model: bearing ") or "zone" not in v:
                continue
            b = name.removeprefix("amb_model: bearing ")
            use = float(v.get("clearance_use", 0.0))
            if use >= self.zone[phase].get(b, ("A", -1.0))[1]:  # the zone grows with use
                self.zone[phase][b] = (v["zone"], use)
            self.touchdown[b] = max(self.touchdown.get(b, 0), int(v.get("touchdown_samples", 0)))

    def step_policy_counts(self) -> tuple[str, int]:
        """("unanswered_steps" | "missing", count): the model's count of steps taken
        without their answer (``missing`` from a model that does not report the former)."""
        if "unanswered_steps" in self.currents:
            return "unanswered_steps", self.unanswered
        try:
            return "missing", int(self.currents.get("missing", 0))
        except ValueError:
            return "missing", 0

    # ------------------------------------------------------------------ graph

    def spin(self, timeout: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def sensor_readers(self) -> int:
        return self.node.count_subscribers("/amb/sensors")

    def model_seen(self) -> bool:
        return self.node.count_publishers("/amb/sensors") > 0

    def acked_through(self, names, k: int) -> list[str]:
        """The recorders of ``names`` that have not acknowledged sample ``k`` yet."""
        return [n for n in names if self.acks.get(n, -1) < k * self.dt_ns]

    def services_ready(self) -> bool:
        return all(c.service_is_ready() for c in self.clients.values())

    def call_analyses(self) -> None:
        for name, client in self.clients.items():
            self.futures[name] = client.call_async(self.Trigger.Request())

    def analyses_done(self) -> bool:
        for name, fut in self.futures.items():
            if name not in self.results and fut.done():
                r = fut.result()
                try:
                    doc = json.loads(r.message)
                except (TypeError, ValueError):
                    doc = {"error": r.message}
                doc["success"] = bool(r.success)
                self.results[name] = doc
        return len(self.results) == len(ANALYSES)

    def close(self) -> None:
        self.recorder.close()
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
