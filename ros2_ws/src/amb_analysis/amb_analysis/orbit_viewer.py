"""ROS 2 node: the orbit of each bearing and the displacement time series, to rerun.

Subscribes ``/amb/sensors`` (and ``/amb/speed``). Samples are buffered in numpy arrays
and sent with ``send_columns`` at ``flush_rate`` Hz (never one log call per sample):
``orbit/<bearing>`` Points2D (x, y in um) and ``displacement/<axis>`` Scalars (um), on the
timeline ``time`` (sample stamp), plus ``speed_rpm``. ``output``: a ``.rrd`` path, ``spawn``
(native viewer) or ``web`` (gRPC + web viewer; the rerun servers are local, open the
printed 127.0.0.1 address).
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import rerun as rr
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from amb_model.node_main import run_node
from amb_model.node_parameters import Limit, declare

PARAMETERS = {
    "output": ("out/orbits.rrd", ".rrd file, 'spawn' (native viewer) or 'web' (127.0.0.1)"),
    "flush_rate": (20.0, "send_columns batches per second [Hz]"),
    "web_port": (9090, "web viewer port (output: web)"),
    "grpc_port": (9876, "rerun gRPC port (output: web)"),
    "capacity": (200000, "buffered samples before a forced flush"),
}
# every parameter shapes what is built at start (sink, servers, timer, buffer): read-only
LIMITS = {
    "output": Limit(read_only=True),
    "flush_rate": Limit(0.1, 1000.0, read_only=True),
    "web_port": Limit(1024, 65535, integer=True, read_only=True),
    "grpc_port": Limit(1024, 65535, integer=True, read_only=True),
    "capacity": Limit(1, 10_000_000, integer=True, read_only=True),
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


def log_columns(rec: rr.RecordingStream, names: list[str], t: np.ndarray, v: np.ndarray) -> None:
    """One send_columns per entity for a batch of samples (``v`` in m, logged in um)."""
    times = [rr.TimeColumn("time", duration=t)]
    um = v * 1e6
    for j, name in enumerate(names):
        rec.send_columns(f"displacement/{name}", indexes=times,
                         columns=rr.Scalars.columns(scalars=um[:, j]))
    bearings = sorted({n.rsplit(".", 1)[0] for n in names}, key=lambda b: names.index(f"{b}.x"))
    for b in bearings:
        ix, iy = names.index(f"{b}.x"), names.index(f"{b}.y")
        xy = np.column_stack([um[:, ix], um[:, iy]])
        rec.send_columns(f"orbit/{b}", indexes=times,
                         columns=rr.Points2D.columns(positions=xy, radii=np.full(len(t), 0.05)))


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


class OrbitViewer(Node):
    def __init__(self) -> None:
        super().__init__("amb_orbit_viewer")
        p, problems = declare(self, PARAMETERS, LIMITS)
        if problems:  # nothing to fall back on: say why and stop (exit status 1)
            self.get_logger().error(f"refused: {problems[0]}")
            raise SystemExit(1)
        self.rec = rr.RecordingStream("amb_orbits")
        self._server: subprocess.Popen | None = None
        out = str(p["output"])
        if out == "spawn":
            self.rec.spawn()
        elif out == "web":
            # The SDK's own servers listen on every interface; the rerun CLI can bind
            # loopback, so the viewer runs as a child process and we stream to it.
            grpc, web = int(p["grpc_port"]), int(p["web_port"])
            self._server = subprocess.Popen(
                [rerun_binary(), "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc),
                 "--web-viewer-port", str(web)],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                preexec_fn=_die_with_parent)
            self.rec.connect_grpc(f"rerun+http://127.0.0.1:{grpc}/proxy")
            self.get_logger().info(f"web viewer on http://127.0.0.1:{web} (loopback only)")
        else:
            Path(out).parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(out)
        self.buffer = OrbitBuffer(p["capacity"])
        self._speeds: list[tuple[float, float]] = []
        self._t_last = 0.0
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(JointState, "/amb/sensors", self._on_sample, qos)
        self.create_subscription(Float64, "/amb/speed", self._on_speed, 10)
        self.create_timer(1.0 / float(p["flush_rate"]), self.flush)

    def _on_sample(self, msg: JointState) -> None:
        st = msg.header.stamp
        self._t_last = st.sec + st.nanosec * 1e-9
        if self.buffer.add(self._t_last, msg.name, msg.position):
            self.flush()

    def _on_speed(self, msg: Float64) -> None:
        self._speeds.append((self._t_last, msg.data * 30 / np.pi))

    def flush(self) -> None:
        if self.buffer.n:
            t, v = self.buffer.take()
            log_columns(self.rec, self.buffer.names, t, v)
        if self._speeds:
            s = np.array(self._speeds)
            self._speeds.clear()
            self.rec.send_columns("speed_rpm", indexes=[rr.TimeColumn("time", duration=s[:, 0])],
                                  columns=rr.Scalars.columns(scalars=s[:, 1]))

    def close(self) -> None:
        self.flush()
        self.rec.flush(timeout_sec=5.0)  # never hang the shutdown on a stuck sink
        self.rec.disconnect()
        if self._server is not None:  # the web viewer we started, by its own handle
            self._server.send_signal(signal.SIGINT)
            try:
                self._server.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._server.kill()


def main(args=None) -> None:
    run_node(OrbitViewer, args)


if __name__ == "__main__":
    main()
