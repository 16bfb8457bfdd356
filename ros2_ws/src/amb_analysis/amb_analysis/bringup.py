"""Bring-up: ``python -m amb_analysis.bringup MACHINE.yaml [options]``.

Starts the model, controller (and optionally orbit viewer and analysis) nodes as
processes with their parameter files from ``config/nodes/`` and the given machine, waits
until the model sees the controller (discovery), forwards Ctrl-C to them (SIGINT) and
stops them cleanly (SIGKILL only after a timeout). Keeps DDS on this host.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

NODES = {
    "model": ("amb_model.model_node", "model.yaml"),
    "controller": ("amb_controller.controller_node", "controller.yaml"),
    "viewer": ("amb_analysis.orbit_viewer", "orbit_viewer.yaml"),
    "analysis": ("amb_analysis.analysis_node", "analysis.yaml"),
}


def command(module: str, params_file: Path | None, overrides: dict) -> list[str]:
    cmd = [sys.executable, "-m", module, "--ros-args"]
    if params_file is not None and params_file.exists():
        cmd += ["--params-file", str(params_file)]
    for k, v in overrides.items():
        cmd += ["-p", f"{k}:={v}"]
    return cmd


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # the node then installs rclpy's handler


def wait_for_discovery(timeout: float) -> bool:
    """True once /amb/sensors has a publisher and a subscriber (model and controller)."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("amb_bringup", context=ctx)
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if node.count_publishers("/amb/sensors") and node.count_subscribers("/amb/sensors") \
                    and node.count_publishers("/amb/currents"):
                return True
            time.sleep(0.05)  # polling the graph, not waiting for a guess
        return False
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("machine", type=Path)
    ap.add_argument("--config", type=Path, default=Path("config/nodes"),
                    help="directory of the node parameter files")
    ap.add_argument("--mode", choices=("lockstep", "realtime"))
    ap.add_argument("--dt", type=float)
    ap.add_argument("--viewer", action="store_true", help="also start the orbit viewer")
    ap.add_argument("--analysis", action="store_true", help="also start the analysis node")
    ap.add_argument("--timeout", type=float, default=30.0, help="discovery timeout [s]")
    a = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    machine = str(a.machine.resolve())
    extra = {k: v for k, v in (("mode", a.mode), ("dt", a.dt)) if v is not None}
    wanted = ["controller", "model"] + (["viewer"] if a.viewer else []) + \
        (["analysis"] if a.analysis else [])
    procs: dict[str, subprocess.Popen] = {}
    for name in wanted:
        module, file = NODES[name]
        over = {"machine": machine} if name != "viewer" else {}
        if name in ("model", "controller") and "dt" in extra:
            over["dt"] = extra["dt"]
        if name == "model" and "mode" in extra:
            over["mode"] = extra["mode"]
        procs[name] = subprocess.Popen(command(module, a.config / file, over),
                                       start_new_session=True, preexec_fn=_default_sigint)
        print(f"bringup: started {name} (pid {procs[name].pid})", flush=True)

    def stop(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # even when started in background
    code = 0
    try:
        if wait_for_discovery(a.timeout):
            print("bringup: model and controller see each other; Ctrl-C stops", flush=True)
        else:
            print("bringup: discovery timed out", file=sys.stderr, flush=True)
            code = 1
        while code == 0:
            for name, p in procs.items():
                if p.poll() is not None:
                    print(f"bringup: {name} exited with {p.returncode}", file=sys.stderr)
                    code = p.returncode or 1
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        for p in procs.values():  # each node is in its own session: forward the Ctrl-C
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for name, p in procs.items():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                print(f"bringup: {name} did not stop, killing pid {p.pid}", file=sys.stderr)
                p.kill()
                p.wait()
        print("bringup: stopped", flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
