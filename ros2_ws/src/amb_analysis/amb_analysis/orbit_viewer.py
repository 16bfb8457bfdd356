"""ROS 2 node: the orbit of each bearing, displacements, currents and speed, to rerun.

Subscribes ``/amb/sensors``, ``/amb/currents`` and ``/amb/speed``. Samples are buffered in
numpy arrays and sent with ``send_columns`` (never one log call per sample); entities and
the layout (a blueprint sent with the recording) are those of
:mod:`amb_analysis.orbit_layout`. ``output``: a ``.rrd`` path, ``spawn`` (native viewer) or
``web`` (gRPC + web viewer; the rerun servers are local, open the printed 127.0.0.1 URL,
which opens the live stream). A live output is sent at ``flush_rate`` Hz; a file gets
batches of ``batch_time`` seconds of samples (or whatever arrived within ``max_delay``
seconds), so a recording is a few large chunks that a viewer loads quickly. With
``machine`` set, each orbit view shows its bearing's clearance circle at a fixed scale.
It is a recorder of the twin's recorder-ack protocol (:mod:`amb_analysis.recorder_ack`):
``/amb/sensors`` is read reliable with keep-all history, repeated stamps (the lockstep
handshake repeats sample 0) are dropped, gaps are counted by stamp and logged, the newest
stored stamp is acknowledged on ``/amb/recorder_ack`` as ``recorder_name``, and the account
goes to the log and to ``summary_path`` (JSON) at shutdown.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import rerun as rr
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from amb_model.machine import Machine
from amb_model.node_main import run_node
from amb_model.node_parameters import Limit, declare, usage
from amb_model.subscription_wait import SubscriptionWait

from .orbit_layout import (
    OrbitTraces,
    bearings_of,
    log_currents,
    log_samples,
    log_speed,
    log_static,
    orbit_blueprint,
    web_viewer_url,
)
from .recorder_ack import SENSOR_QOS, RecorderAck

BACKLOG_TAKE = 1000  # messages an executor callback takes behind its own, at most

PARAMETERS = {
    "output": ("out/orbits.rrd", ".rrd file, 'spawn' (native viewer) or 'web' (127.0.0.1)"),
    "flush_rate": (20.0, "send_columns batches per second [Hz]"),
    "web_port": (9090, "web viewer port (output: web)"),
    "grpc_port": (9876, "rerun gRPC port (output: web)"),
    "capacity": (200000, "buffered samples before a forced flush"),
    "recorder_name": ("orbit_viewer", "name in /amb/recorder_ack (unique per recorder)"),
    "summary_path": ("", "JSON account of stored samples and gaps, written at shutdown"),
    "machine": ("", "machine file (YAML, docs/machine_file.md): clearance circles and scale"),
    "batch_time": (0.1, "samples per .rrd batch [s of sample time]"),
    "max_delay": (20.0, "longest wait before a .rrd batch is written anyway [s]"),
    "orbit_rotations": (5.0, "rotations of samples in each orbit trace [-]"),
    "orbit_range_um": (300.0, "orbit view half-width without a machine file [um]"),
}
# every parameter shapes what is built at start (sink, servers, timer, buffer): read-only
LIMITS = {
    "output": Limit(read_only=True),
    "flush_rate": Limit(0.1, 1000.0, read_only=True),
    "web_port": Limit(1024, 65535, integer=True, read_only=True),
    "grpc_port": Limit(1024, 65535, integer=True, read_only=True),
    "capacity": Limit(1, 10_000_000, integer=True, read_only=True),
    "recorder_name": Limit(read_only=True),
    "summary_path": Limit(read_only=True),
    "machine": Limit(read_only=True),
    "batch_time": Limit(1e-3, 60.0, read_only=True),
    "max_delay": Limit(0.1, 600.0, read_only=True),
    "orbit_rotations": Limit(0.1, 1000.0, read_only=True),
    "orbit_range_um": Limit(1e-3, 1e6, read_only=True),
}


class OrbitBuffer:
    """Samples of every axis since the last flush (plain numpy, no ROS)."""

    def __init__(self, capacity: int) -> None:
        self.capacity = int(capacity)
        self.names: list[str] | None = None
        self.n = 0

    def add(self, t: float, names, values) -> bool:
        if self.names is None:
            self.names = list(names)
            self.t = np.empty(self.capacity)
            self.v = np.empty((self.capacity, len(self.names)))
        if len(values) != len(self.names):
            return False
        self.t[self.n] = t
        self.v[self.n] = values
        self.n += 1
        return self.n >= self.capacity

    def take(self) -> tuple[np.ndarray, np.ndarray]:
        t, v = self.t[:self.n].copy(), self.v[:self.n].copy()
        self.n = 0
        return t, v


def log_columns(rec: rr.RecordingStream, names: list[str], t: np.ndarray, v: np.ndarray,
                traces: OrbitTraces | None = None) -> None:
    """One send_columns per entity for a batch of samples (``v`` in m, logged in um)."""
    log_samples(rec, names, t, v, traces)


def _die_with_parent() -> None:
    """In the child: SIGTERM when the viewer process ends, however it ends (Linux
    prctl PR_SET_PDEATHSIG), so a crash or a Ctrl-C during start-up leaves no server."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass  # not Linux: close() still stops the server on a clean shutdown


def rerun_binary() -> str:
    """The viewer binary the rerun-sdk wheel ships (not the venv's ``rerun`` script, a
    Python wrapper that does not pass signals on to the binary it starts)."""
    import rerun_cli

    return os.path.join(os.path.dirname(rerun_cli.__file__), "rerun")


def viewer_env() -> dict[str, str]:
    """Environment of the viewer child: analytics off (rerun skips them on CI)."""
    env = dict(os.environ)
    env["CI"] = env.get("CI", "true") or "true"
    env.pop("FORCE_RERUN_ANALYTICS", None)
    return env


class OrbitViewer(Node):
    def __init__(self) -> None:
        super().__init__("amb_orbit_viewer")
        p, problems = declare(self, PARAMETERS, LIMITS)
        if problems:  # nothing to fall back on: say why and stop (exit status 1)
            self.get_logger().error(f"refused: {problems[0]}")
            raise SystemExit(1)
        self.rec = rr.RecordingStream("amb_orbits")
        self._server: subprocess.Popen | None = None
        self._clearance_um: dict[str, float] = {}
        self._bearings: list[str] = []
        self._range_um = float(p["orbit_range_um"])
        if str(p["machine"]):
            m = Machine.from_yaml(str(p["machine"]))
            self._bearings = [b.name for b in m.magnetic_bearings]
            self._clearance_um = {b.name: b.clearance * 1e6 for b in m.magnetic_bearings
                                  if b.clearance is not None}
        blueprint = orbit_blueprint(self._bearings, self._clearance_um, self._range_um) \
            if self._bearings else None
        out = str(p["output"])
        self._live = out in ("spawn", "web")
        if out == "spawn":
            self.rec.spawn(default_blueprint=blueprint)
        elif out == "web":
            # The SDK's own servers listen on every interface; the rerun CLI can bind
            # loopback, so the viewer runs as a child process and we stream to it.
            grpc, web = int(p["grpc_port"]), int(p["web_port"])
            self._server = subprocess.Popen(
                [rerun_binary(), "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc),
                 "--web-viewer-port", str(web)],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                preexec_fn=_die_with_parent, env=viewer_env())
            self.rec.connect_grpc(f"rerun+http://127.0.0.1:{grpc}/proxy",
                                  default_blueprint=blueprint)
            self.get_logger().info(f"web viewer (loopback only), open {web_viewer_url(web, grpc)}")
        else:
            Path(out).parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(out, default_blueprint=blueprint)
        self._batch_time, self._max_delay = float(p["batch_time"]), float(p["max_delay"])
        self._last_send = time.monotonic()
        self.buffer = OrbitBuffer(p["capacity"])
        self.currents = OrbitBuffer(p["capacity"])
        self.traces = OrbitTraces(rotations=float(p["orbit_rotations"]))
        self._static_done = False
        self._speeds: list[tuple[float, float]] = []
        self._t_last = 0.0
        self.recorder = RecorderAck(self, str(p["recorder_name"]), str(p["summary_path"]))
        # each executor callback takes the backlog behind its message too (up to
        # BACKLOG_TAKE): a spin costs 0.2-1 ms here, a take 40 µs, and with one message per
        # spin the viewer fell behind the lockstep, the currents starved while samples were
        # queued (the executor serves the first ready subscription)
        self._backlogs: dict[str, SubscriptionWait] = {}
        for topic, handle in (("/amb/sensors", self._on_sample),
                              ("/amb/currents", self._on_current)):
            sub = self.create_subscription(JointState, topic, self._take_with(topic, handle),
                                           SENSOR_QOS)
            self._backlogs[topic] = SubscriptionWait(sub, self.context)
        self.create_subscription(Float64, "/amb/speed", self._on_speed, 10)
        self.create_timer(1.0 / float(p["flush_rate"]), self._on_timer)

    def _take_with(self, topic: str, handle):
        """The executor callback of ``topic``: ``handle`` its message, then the messages
        queued behind it, oldest first, at most BACKLOG_TAKE."""
        def callback(msg: JointState) -> None:
            handle(msg)
            backlog = self._backlogs[topic]
            for _ in range(BACKLOG_TAKE):
                more = backlog.take_one()
                if more is None:
                    return
                handle(more)
        return callback

    def _on_sample(self, msg: JointState) -> None:
        st = msg.header.stamp
        if self.buffer.names is not None and len(msg.position) != len(self.buffer.names):
            return  # malformed: not stored, so it shows as a gap
        if not self.recorder.offer(st):  # a repeat (the handshake's sample 0)
            return
        self._t_last = st.sec + st.nanosec * 1e-9
        full = self.buffer.add(self._t_last, msg.name, msg.position)
        self.recorder.stored()
        if full:
            self.flush()

    def _on_current(self, msg: JointState) -> None:
        st = msg.header.stamp
        if self.currents.add(st.sec + st.nanosec * 1e-9, msg.name, msg.effort):
            self.flush()

    def _on_speed(self, msg: Float64) -> None:
        self._speeds.append((self._t_last, msg.data * 30 / np.pi))

    def _on_timer(self) -> None:
        """Live outputs: send what arrived. A file: send once a batch is full or late."""
        if self._live or time.monotonic() - self._last_send >= self._max_delay:
            self.flush()
        elif self.buffer.n and self.buffer.t[self.buffer.n - 1] - self.buffer.t[0] \
                >= self._batch_time:
            self.flush()

    def _first_batch(self, names: list[str]) -> None:
        if not self._bearings:  # no machine file: the layout from the first message
            self._bearings = bearings_of(names)
            self.rec.send_blueprint(orbit_blueprint(self._bearings, self._clearance_um,
                                                    self._range_um), make_active=True)
        log_static(self.rec, names, self._clearance_um)
        self._static_done = True

    def flush(self) -> None:
        self._last_send = time.monotonic()
        if self.buffer.n:
            if not self._static_done:
                self._first_batch(self.buffer.names)
            t, v = self.buffer.take()
            if self._speeds:
                self.traces.speed = self._speeds[-1][1] * np.pi / 30
            log_columns(self.rec, self.buffer.names, t, v, self.traces)
        if self.currents.n:
            t, i = self.currents.take()
            log_currents(self.rec, self.currents.names, t, i)
        if self._speeds:
            s = np.array(self._speeds)
            self._speeds.clear()
            log_speed(self.rec, s[:, 0], s[:, 1])

    def close(self) -> None:
        for backlog in getattr(self, "_backlogs", {}).values():
            backlog.close()
        self.flush()
        self.recorder.close()
        self.rec.flush(timeout_sec=5.0)  # never hang the shutdown on a stuck sink
        self.rec.disconnect()
        if self._server is not None:  # the web viewer we started, by its own handle
            self._server.send_signal(signal.SIGINT)
            try:
                self._server.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._server.kill()


def main(args=None) -> None:
    run_node(OrbitViewer, args, usage("amb_analysis.orbit_viewer", __doc__, PARAMETERS, LIMITS))


if __name__ == "__main__":
    main()
