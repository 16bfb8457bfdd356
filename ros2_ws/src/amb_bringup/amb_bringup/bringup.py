"""Bring-up: ``python -m amb_bringup.bringup MACHINE.yaml [options]``.

Starts the model, the controller (and optionally the orbit viewer, the analysis node and
the rosbag2 recorder) as processes with their parameter files from ``config/nodes/`` and
the given machine, waits until the model sees the controller (discovery), forwards
Ctrl-C to them (SIGINT) and stops them cleanly (SIGKILL only after a timeout). The model
is told how many recorders (viewer, bag) to wait for (``recorders``, and
``min_subscribers`` = the controller and the recorders), so a lockstep run is recorded
from its first sample. Keeps DDS on this host.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from . import supervisor


def wait_for_discovery(timeout: float, nodes=()) -> bool:
    """True once /amb/sensors has a publisher and a subscriber (model and controller) and
    /amb/currents a publisher. False on timeout, or as soon as one of ``nodes`` exited."""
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
            if supervisor.first_exited(nodes) is not None:
                return False
            time.sleep(0.05)  # polling the graph, not waiting for a guess
        return False
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def node_overrides(name: str, a: argparse.Namespace, machine: str, recorders: int) -> dict:
    """The ``-p`` overrides of node ``name`` from the command line."""
    if name == "viewer":
        return {}
    if name == "bag":
        return {"output": str(a.bag.resolve())}
    over = {"machine": machine}
    if name in ("model", "controller") and a.dt is not None:
        over["dt"] = a.dt
    if name == "model":
        over["recorders"] = recorders
        if recorders:  # start once the controller and every recorder read the samples
            over["min_subscribers"] = 1 + recorders
        if a.mode is not None:
            over["mode"] = a.mode
        if a.max_steps is not None:
            over["max_steps"] = a.max_steps
    return over


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m amb_bringup.bringup",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("machine", type=Path)
    ap.add_argument("--config", type=Path, default=Path("config/nodes"),
                    help="directory of the node parameter files")
    ap.add_argument("--mode", choices=("lockstep", "realtime"))
    ap.add_argument("--dt", type=float)
    ap.add_argument("--max-steps", type=int,
                    help="model: stop stepping after this many samples (0 = run on)")
    ap.add_argument("--viewer", action="store_true", help="also start the orbit viewer")
    ap.add_argument("--analysis", action="store_true", help="also start the analysis node")
    ap.add_argument("--bag", type=Path,
                    help="also record every twin topic to this new MCAP rosbag2 directory")
    ap.add_argument("--timeout", type=float, default=30.0, help="discovery timeout [s]")
    a = ap.parse_args(argv)
    if a.bag is not None and a.bag.exists():
        ap.error(f"--bag: {a.bag} exists already (a bag is never overwritten)")
    from amb_model.dds_loopback import use_loopback

    use_loopback()  # the loopback Fast DDS profile, for our own participant too
    machine = str(a.machine.resolve())
    recorders = (["viewer"] if a.viewer else []) + (["bag"] if a.bag else [])
    # recorders first: a lockstep model waits for their acks, the controller answers
    wanted = recorders + ["controller", "model"] + (["analysis"] if a.analysis else [])
    procs: list[supervisor.NodeProcess] = []

    def stop(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # even when started in background
    code = 0
    try:
        for name in wanted:
            procs.append(supervisor.start_node(name, a.config,
                                               node_overrides(name, a, machine, len(recorders))))
            print(f"bringup: started {name} (pid {procs[-1].pid})", flush=True)
        if wait_for_discovery(a.timeout, procs):
            print("bringup: model and controller see each other; Ctrl-C stops", flush=True)
        else:
            print("bringup: discovery timed out" if supervisor.first_exited(procs) is None else
                  "bringup: a node exited before discovery", file=sys.stderr, flush=True)
            code = 1
        while code == 0:
            dead = supervisor.first_exited(procs)
            if dead is not None:
                print(f"bringup: {dead.name} exited with {dead.returncode}", file=sys.stderr)
                code = dead.returncode or 1
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        codes = supervisor.stop_nodes(procs, say=lambda t: print(f"bringup: {t}",
                                                                 file=sys.stderr))
        for name, rc in codes.items():
            if rc not in (0, None) and code == 0 and rc != -signal.SIGINT:
                print(f"bringup: {name} stopped with exit code {rc}", file=sys.stderr)
        print("bringup: stopped", flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
