"""The fault campaign's test bench: model and controller processes on their own domain,
a probe that records every twin topic and checks every number it sees is finite, and the
diagnostics by status name. Used by test_twin_campaign.py and test_twin_faults.py."""

from __future__ import annotations

import math
import os
import re
import time
from pathlib import Path

import ros_harness as rh
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

ERROR, WARN, OK = 2, 1, 0
TIMEOUT_SCALE = float(os.environ.get("AMB_TEST_TIMEOUT_SCALE", "3"))
TWIN = "amb_model: twin"
CTRL = "amb_controller"
AXIS_NAME = re.compile(r"^[A-Za-z0-9_]+\.[xy]$")  # "A.x": what a controller answers with
NON_FINITE_WORD = re.compile(r"\b(nan|inf|infinity)\b", re.IGNORECASE)
# s to wait at close for answers still on their way to the recording: beyond Fast DDS's
# heartbeat period (3 s), after which a writer repeats what a reader has not acknowledged
ANSWER_DRAIN = 5.0


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _from_a_node(msg) -> bool:
    """A vector a model or controller sent (named axes), not a test's injection (the probe
    records its own publications too)."""
    return bool(msg.name) and all(AXIS_NAME.match(n) for n in msg.name)


class Bench:
    """One campaign run. ``sensors``/``currents``: (stamp ns, values) as received;
    ``diags``: one {status name: values} per DiagnosticArray; ``bad``: every non-finite
    number (or non-finite word in a diagnostic) seen on any topic."""

    def __init__(self, tmp_path: Path, dt: float = 1e-4) -> None:
        self.tmp = tmp_path
        self.dt = dt
        self.dt_ns = round(dt * 1e9)
        self.dom = rh.new_domain_id()
        self.env = rh.ros_env(tmp_path, self.dom)
        self.probe = rh.Probe(self.dom)
        self.bad: list = []
        self.sensors = self.probe.record(JointState, "/amb/sensors", keep=self._sample)
        # (index in sensors, stamp [ns]) of each of the model's samples (axis names)
        self.samples: list[tuple[int, int]] = []
        self.currents = self.probe.record(JointState, "/amb/currents", keep=self._current)
        self.answers: list[int] = []  # stamps [ns] of the controller's answers (axis names)
        self.speed = self.probe.record(Float64, "/amb/speed", keep=self._speed)
        self.diags = self.probe.record(DiagnosticArray, "/diagnostics", keep=self._diag)
        self.nodes: list[rh.NodeProcess] = []

    # ---------------------------------------------------------------- recording checks

    def _vector(self, topic, msg, values):
        vals = list(values)
        if not all(math.isfinite(v) for v in vals):
            self.bad.append((topic, ns(msg.header.stamp), vals))
        return ns(msg.header.stamp), vals

    def _sample(self, msg):
        if _from_a_node(msg):
            self.samples.append((len(self.sensors), ns(msg.header.stamp)))
        return self._vector("sensors", msg, msg.position)

    def _current(self, msg):
        if _from_a_node(msg):
            self.answers.append(ns(msg.header.stamp))
        return self._vector("currents", msg, msg.effort)

    def _speed(self, msg):
        if not math.isfinite(msg.data):
            self.bad.append(("speed", msg.data))
        return msg.data

    def _diag(self, arr):
        d = rh.diagnostic_values(arr)
        for name, values in d.items():
            for k, v in values.items():
                text = str(v)
                if NON_FINITE_WORD.search(text):
                    self.bad.append(("diagnostics", name, k, text))
        return d

    # ---------------------------------------------------------------- nodes

    def model(self, name: str = "model", **params) -> rh.NodeProcess:
        p = {"machine": str(rh.MACHINE), "mode": "lockstep", "dt": self.dt,
             "current_timeout": 0.2, "status_period": 0.05, **params}
        node = rh.NodeProcess("amb_model.model_node", p, self.tmp, self.env, name=name)
        self.nodes.append(node)
        return node

    def controller(self, name: str = "controller", **params) -> rh.NodeProcess:
        p = {"machine": str(rh.MACHINE), "dt": self.dt, "status_period": 0.05, **params}
        node = rh.NodeProcess("amb_controller.controller_node", p, self.tmp, self.env,
                              name=name)
        self.nodes.append(node)
        return node

    # ---------------------------------------------------------------- reading

    def latest(self, name: str, since: int = 0) -> dict | None:
        for d in reversed(self.diags[since:]):
            if name in d:
                return d[name]
        return None

    def statuses(self, name: str, since: int = 0) -> list[dict]:
        return [d[name] for d in self.diags[since:] if name in d]

    def steps(self) -> int:
        t = self.latest(TWIN)
        return int(t["steps"]) if t and "steps" in t else 0

    def wait(self, predicate, timeout: float = 60.0, what: str = "condition", watch=None):
        """Spin until ``predicate()``; ``timeout`` [s] is scaled by TIMEOUT_SCALE (a shared
        2-core machine can take a minute to start a node)."""
        try:
            self.probe.spin_until(predicate, timeout * TIMEOUT_SCALE, what,
                                  watch=tuple(self.nodes if watch is None else watch))
        except (TimeoutError, RuntimeError) as exc:
            raise AssertionError(f"{exc}\nlast diagnostics: {self.diags[-2:]}\n"
                                 + "\n".join(f"--- {n.name}\n{n.output()[-3000:]}"
                                             for n in self.nodes)) from None

    def spin_for(self, seconds: float) -> None:
        """Keep recording for ``seconds`` of wall time (a fault's duration, not a check)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.probe.executor.spin_once(timeout_sec=0.02)

    def sample_indices(self, since: int = 0) -> list[int]:
        """Indices of the model's samples recorded (from ``sensors[since:]`` on), sorted."""
        return sorted({k // self.dt_ns for i, k in self.samples if i >= since})

    def assert_lossless(self, since: int = 0, answered: tuple[tuple[int, int], ...] | None = None
                        ) -> int:
        """Every sample from the first seen to the last once at least, none skipped, and
        every stepped one answered on the recording in the sample ranges ``answered``
        [lo, hi) (default: all), from the first answer recorded on. A writer killed with
        SIGKILL takes its last unsent answers with it, and a new one is recorded only once
        the probe has matched it: the model's own count (unanswered_steps) covers those.
        Returns the number of samples."""
        ks = self.sample_indices(since)
        assert ks, "no samples"
        missing = sorted(set(range(ks[0], ks[-1] + 1)) - set(ks))
        assert not missing, f"samples never published: {missing[:20]} ({len(missing)})"
        unanswered = self.unanswered(since, answered)
        assert not unanswered, f"stepped without a recorded answer: {unanswered[:20]}"
        return len(ks)

    def unanswered(self, since: int = 0, answered: tuple[tuple[int, int], ...] | None = None
                   ) -> list[int]:
        """Samples recorded (but the last) whose answer is not on the recording, in the
        ranges ``answered`` [lo, hi) (default: all), from the first answer recorded on."""
        ks = self.sample_indices(since)
        if not ks:
            return []
        got = {k // self.dt_ns for k, _ in self.currents}
        # the probe records a writer only once it has matched it: answers published before
        # that (the model counts any step without one in unanswered_steps) are not checked
        first = min(self.answers, default=ks[-1] * self.dt_ns) // self.dt_ns
        out = []
        for lo, hi in answered or ((ks[0], ks[-1]),):
            lo = max(lo, ks[0], first)
            out += [k for k in ks[:-1] if lo <= k < hi and k not in got]
        return out

    def first_answer_after(self, index: int) -> int:
        """Sample index of the first answer recorded after ``currents[index]``."""
        return min(k // self.dt_ns for k, _ in self.currents[index:])

    def close(self) -> dict[str, int | None]:
        """Stop the models first (their summary is the run's), then wait, while the
        controllers live, until the recording holds the answer to every sample recorded
        (at most ANSWER_DRAIN), then stop the rest. On a loaded host the probe's socket can
        drop a datagram; its writer repeats it after its next heartbeat (seconds later),
        and a writer stopped before then takes the answer with it."""
        order = sorted(self.nodes, key=lambda n: not n.module.startswith("amb_model"))
        codes = {n.name: n.stop() for n in order if n.module.startswith("amb_model")}
        deadline = time.monotonic() + ANSWER_DRAIN
        self.spin_for(0.2)
        while self.unanswered() and time.monotonic() < deadline:
            self.spin_for(0.1)
        codes |= {n.name: n.stop() for n in order if not n.module.startswith("amb_model")}
        self.spin_for(0.5)  # what was sent before the stop still reaches the recording
        self.probe.close()
        return codes

    def summary(self, node: rh.NodeProcess) -> str:
        lines = [ln for ln in node.output().splitlines() if "amb_model summary:" in ln]
        return lines[-1] if lines else ""
