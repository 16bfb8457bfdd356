"""Bring-up: ``python -m amb_analysis.bringup MACHINE.yaml [options]``.

Starts the model, controller (and optionally orbit viewer and analysis) nodes as
processes with their parameter files from ``config/nodes/`` and the given machine, waits
until the model sees the controller (discovery), forwards Ctrl-C to them (SIGINT) and
stops them cleanly (SIGKILL only after a timeout). Keeps DDS on this host.

The pieces (:func:`start_node`, :func:`stop_nodes`, :func:`first_exited`,
:func:`wait_for_discovery`) are reused by :mod:`amb_analysis.twin_demo`.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import yaml

NODES = {
    "model": ("amb_model.model_node", "model.yaml"),
    "controller": ("amb_controller.controller_node", "controller.yaml"),
    "viewer": ("amb_analysis.orbit_viewer", "orbit_viewer.yaml"),
    "analysis": ("amb_analysis.analysis_node", "analysis.yaml"),
}


def param_value(value) -> str:
    """A ``-p name:=value`` value as YAML (``2e-05`` alone would not read as a float)."""
    if isinstance(value, str):
        return value
    text = yaml.safe_dump(value, default_flow_style=True).strip()
    return text[:-3].strip() if text.endswith("...") else text


def command(module: str, params_file: Path | None, overrides: dict) -> list[str]:
    cmd = [sys.executable, "-m", module, "--ros-args"]
    if params_file is not None and params_file.exists():
        cmd += ["--params-file", str(params_file)]
    for k, v in overrides.items():
        cmd += ["-p", f"{k}:={param_value(v)}"]
    return cmd


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # the node then installs rclpy's handler


def _child_setup(nice: int):
    def setup() -> None:
        _default_sigint()
        if nice:
            os.nice(nice)
    return setup


def package_path_env(env: dict[str, str] | None = None) -> dict[str, str]:
    """The environment for a node process: this one's, with the three packages' source
    (or install) directories on ``PYTHONPATH`` so ``python -m pkg.node`` finds them from
    any working directory, and DDS kept on this host: the loopback Fast DDS profile unless
    the user chose a profile (:func:`amb_model.dds_loopback.loopback_env`)."""
    import amb_analysis
    import amb_controller
    import amb_model
    from amb_model.dds_loopback import loopback_env

    env = dict(os.environ if env is None else env)
    dirs = [str(Path(m.__file__).resolve().parent.parent)
            for m in (amb_model, amb_controller, amb_analysis)]
    inherited = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(dirs + inherited))
    return loopback_env(env)


@dataclass
class NodeProcess:
    """A started node: its process and, when captured, its output file."""

    name: str
    proc: subprocess.Popen
    log_path: Path | None = None
    _log: IO[bytes] | None = field(default=None, repr=False)

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def returncode(self) -> int | None:
        return self.proc.returncode

    def alive(self) -> bool:
        return self.proc.poll() is None

    def tail(self, n: int = 15) -> list[str]:
        """The last ``n`` lines of the captured output (empty if not captured)."""
        if self.log_path is None:
            return []
        if self._log is not None and not self._log.closed:
            self._log.flush()
        try:
            with self.log_path.open(errors="replace") as f:
                return [line.rstrip("\n") for line in deque(f, maxlen=n)]
        except OSError:
            return []

    def close_log(self) -> None:
        if self._log is not None and not self._log.closed:
            self._log.close()


def start_node(name: str, config: Path, overrides: dict, *, module: str | None = None,
               log_dir: Path | None = None, env: dict[str, str] | None = None,
               nice: int = 0) -> NodeProcess:
    """Start node ``name`` of :data:`NODES` with its parameter file from ``config`` and
    ``overrides`` (``-p``). In its own session (the terminal's Ctrl-C is forwarded by us,
    after the others are told). Output goes to ``log_dir/<name>.log`` if given, else to
    this process's stdout/stderr. ``nice`` > 0 lowers its CPU priority (a recorder or
    analysis node next to a lockstep pair on few cores)."""
    mod, file = NODES[name]
    cmd = command(module or mod, config / file, overrides)
    log = None
    log_path = None
    if log_dir is not None:
        log_dir.mkdir(parents=True, exist_ok=True)
        log_path = log_dir / f"{name}.log"
        log = log_path.open("wb")
    env = package_path_env(env)
    env.setdefault("PYTHONUNBUFFERED", "1")
    proc = subprocess.Popen(cmd, start_new_session=True, preexec_fn=_child_setup(nice),
                            stdout=log, stderr=subprocess.STDOUT if log else None, env=env)
    return NodeProcess(name, proc, log_path, log)


def first_exited(nodes) -> NodeProcess | None:
    """The first node (in order) whose process has exited, or None."""
    return next((n for n in nodes if not n.alive()), None)


def stop_nodes(nodes, timeout: float = 10.0, say=None) -> dict[str, int]:
    """SIGINT to every live node (each is in its own session), wait up to ``timeout``
    for each, SIGKILL what is left. Returns the exit code per node name."""
    say = say or (lambda text: print(text, file=sys.stderr, flush=True))
    nodes = list(nodes)
    for n in nodes:
        if n.alive():
            n.proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    for n in nodes:
        try:
            n.proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            say(f"{n.name} did not stop, killing pid {n.pid} (its stacks are in its log)")
            n.proc.send_signal(signal.SIGUSR1)  # faulthandler: dump the stacks first
            time.sleep(0.5)
            n.proc.kill()
            n.proc.wait()
        n.close_log()
    return {n.name: n.returncode for n in nodes}


def wait_for_discovery(timeout: float, nodes=()) -> bool:
    """True once /amb/sensors has a publisher and a subscriber (model and controller).
    False on timeout, or as soon as one of ``nodes`` has exited."""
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
            if first_exited(nodes) is not None:
                return False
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
    ap.add_argument("--max-steps", type=int,
                    help="model: stop stepping after this many samples (0 = run on)")
    ap.add_argument("--viewer", action="store_true", help="also start the orbit viewer")
    ap.add_argument("--analysis", action="store_true", help="also start the analysis node")
    ap.add_argument("--timeout", type=float, default=30.0, help="discovery timeout [s]")
    a = ap.parse_args(argv)
    from amb_model.dds_loopback import use_loopback

    use_loopback()  # our own participant (wait_for_discovery) too
    machine = str(a.machine.resolve())
    wanted = ["controller", "model"] + (["viewer"] if a.viewer else []) + \
        (["analysis"] if a.analysis else [])
    procs: list[NodeProcess] = []

    def stop(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # even when started in background
    code = 0
    try:
        for name in wanted:
            over = {"machine": machine} if name != "viewer" else {}
            if name in ("model", "controller") and a.dt is not None:
                over["dt"] = a.dt
            if name == "model" and a.mode is not None:
                over["mode"] = a.mode
            if name == "model" and a.max_steps is not None:
                over["max_steps"] = a.max_steps
            procs.append(start_node(name, a.config, over))
            print(f"bringup: started {name} (pid {procs[-1].pid})", flush=True)
        if wait_for_discovery(a.timeout, procs):
            print("bringup: model and controller see each other; Ctrl-C stops", flush=True)
        else:
            print("bringup: discovery timed out" if first_exited(procs) is None else
                  "bringup: a node exited before discovery", file=sys.stderr, flush=True)
            code = 1
        while code == 0:
            dead = first_exited(procs)
            if dead is not None:
                print(f"bringup: {dead.name} exited with {dead.returncode}", file=sys.stderr)
                code = dead.returncode or 1
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        for name, rc in stop_nodes(procs, say=lambda t: print(f"bringup: {t}",
                                                              file=sys.stderr)).items():
            if rc not in (0, None) and code == 0 and rc != -signal.SIGINT:
                print(f"bringup: {name} stopped with exit code {rc}", file=sys.stderr)
        print("bringup: stopped", flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
