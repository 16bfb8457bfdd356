"""Node processes: start them, watch them, stop them (no ROS import; used by bringup, the
twin demo and the integration tests).

Each node runs as ``python -m pkg.module --ros-args [--params-file F] [-p k:=v ...]`` in
its own session, output to a log file (or this terminal). Stopping is SIGINT (the node's
clean shutdown), then, after a timeout, SIGUSR1 (the node dumps its stacks into its log)
and SIGKILL. DDS discovery stays on this host unless the environment says otherwise.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import yaml

# name: (module, parameter file in the config directory)
NODES = {
    "model": ("amb_model.model_node", "model.yaml"),
    "controller": ("amb_controller.controller_node", "controller.yaml"),
    "viewer": ("amb_analysis.orbit_viewer", "orbit_viewer.yaml"),
    "analysis": ("amb_analysis.analysis_node", "analysis.yaml"),
    "bag": ("amb_bringup.bag_recorder", "bag_recorder.yaml"),
}
PACKAGES = ("amb_model", "amb_controller", "amb_analysis", "amb_bringup")


def param_value(value) -> str:
    """A ``-p name:=value`` value as YAML (``2e-05`` alone would not read as a float)."""
    if isinstance(value, str):
        return value
    text = yaml.safe_dump(value, default_flow_style=True).strip()
    return text[:-3].strip() if text.endswith("...") else text


def command(module: str, params_file: Path | None = None,
            overrides: Mapping | None = None) -> list[str]:
    """The command line of a node: this interpreter, ``-m module`` and its ROS arguments."""
    cmd = [sys.executable, "-m", module, "--ros-args"]
    if params_file is not None and Path(params_file).exists():
        cmd += ["--params-file", str(params_file)]
    for k, v in (overrides or {}).items():
        cmd += ["-p", f"{k}:={param_value(v)}"]
    return cmd


def _child_setup(nice: int):
    def setup() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)  # the node installs rclpy's handler
        if nice:
            os.nice(nice)
    return setup


def package_path_env(env: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment for a node process: this one's (or ``env``), with the packages'
    source (or install) directories on ``PYTHONPATH`` so ``python -m pkg.node`` finds them
    from any working directory, and DDS discovery kept on this host unless set."""
    import importlib

    from amb_model.dds_loopback import loopback_env

    env = dict(os.environ if env is None else env)
    dirs = [str(Path(importlib.import_module(p).__file__).resolve().parent.parent)
            for p in PACKAGES]
    inherited = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(dirs + inherited))
    env = loopback_env(env)  # the loopback Fast DDS profile unless the user chose one
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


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

    def output(self) -> str:
        """Everything captured so far ("" if not captured)."""
        if self.log_path is None:
            return ""
        if self._log is not None and not self._log.closed:
            self._log.flush()
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def tail(self, n: int = 15) -> list[str]:
        """The last ``n`` lines of the captured output (empty if not captured)."""
        return list(deque(self.output().splitlines(), maxlen=n))

    def close_log(self) -> None:
        if self._log is not None and not self._log.closed:
            self._log.close()

    def signal(self, sig: int) -> None:
        """Send ``sig`` if the process is still running."""
        if self.alive():
            self.proc.send_signal(sig)

    def kill(self) -> None:
        """Crash it: SIGKILL, no goodbye to the other participants."""
        if self.alive():
            self.proc.kill()
            self.proc.wait(timeout=10)

    def finish(self, deadline: float, say=None) -> int | None:
        """Wait until monotonic ``deadline`` for the exit; past it SIGUSR1 (stacks into the
        log), then SIGKILL. Closes the log; returns the exit code."""
        try:
            self.proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            if say is not None:
                say(f"{self.name} did not stop, killing pid {self.pid} (its stacks are in "
                    f"its log)")
            self.proc.send_signal(signal.SIGUSR1)  # faulthandler: dump the stacks first
            try:
                self.proc.wait(timeout=0.5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.close_log()
        return self.returncode

    def stop(self, timeout: float = 10.0, say=None) -> int | None:
        """SIGINT, wait up to ``timeout`` s, then SIGUSR1 and SIGKILL; the exit code."""
        self.signal(signal.SIGINT)
        return self.finish(time.monotonic() + timeout, say)


def launch(name: str, cmd: list[str], *, log_path: Path | None = None,
           env: Mapping[str, str] | None = None, cwd: Path | None = None,
           nice: int = 0) -> NodeProcess:
    """Start ``cmd`` as node ``name`` in its own session (the terminal's Ctrl-C reaches it
    through us, after the others are told). Output to ``log_path`` if given, else to this
    process's stdout/stderr. ``nice`` > 0 lowers its CPU priority."""
    log = None
    if log_path is not None:
        log_path.parent.mkdir(parents=True, exist_ok=True)
        log = log_path.open("wb")
    proc = subprocess.Popen(cmd, start_new_session=True, preexec_fn=_child_setup(nice),
                            stdout=log, stderr=subprocess.STDOUT if log else None,
                            env=package_path_env(env), cwd=None if cwd is None else str(cwd))
    return NodeProcess(name, proc, log_path, log)


def start_node(name: str, config: Path, overrides: Mapping, *, module: str | None = None,
               log_dir: Path | None = None, env: Mapping[str, str] | None = None,
               nice: int = 0) -> NodeProcess:
    """Start node ``name`` of :data:`NODES` with its parameter file from ``config`` (if it
    exists) and ``overrides`` (``-p``); output to ``log_dir/<name>.log`` if given."""
    mod, file = NODES[name]
    cmd = command(module or mod, config / file, overrides)
    log_path = None if log_dir is None else log_dir / f"{name}.log"
    return launch(name, cmd, log_path=log_path, env=env, nice=nice)


def first_exited(nodes: Iterable[NodeProcess]) -> NodeProcess | None:
    """The first node (in order) whose process has exited, or None."""
    return next((n for n in nodes if not n.alive()), None)


RECORDERS = ("viewer", "bag")  # nodes that drain what is on its way when stopped


def stop_nodes(nodes: Iterable[NodeProcess], timeout: float = 10.0,
               say=None, first: Iterable[str] = RECORDERS) -> dict[str, int | None]:
    """Stop the live nodes one at a time, the ones named in ``first`` (the recorders)
    first, then the others in their order: SIGINT, then up to ``timeout`` s for it to
    exit (past that, SIGUSR1 and SIGKILL), then the next. Returns the exit code per node
    name. Interrupted while it waits (a second Ctrl-C), it still sends the nodes not yet
    told their SIGINT before it lets the interruption through.

    The recorders go first so that the writers are still there while they drain: a
    reliable sample lost on the way is repeated by its writer (within seconds), and
    everything after it waits for that; a writer stopped at the same moment never
    repeats it. One at a time, because Fast DDS 2.14 can livelock a participant's
    teardown when another participant leaves at the same moment (``destroy_node`` spins
    in ``set_listener`` while a discovery thread waits on a lock; gdb): the node then
    ends by its teardown watchdog with exit 1 (:func:`amb_model.node_main.teardown`),
    seen once in a CI run of the demo."""
    say = say or (lambda text: print(text, file=sys.stderr, flush=True))
    nodes = list(nodes)
    first = set(first)
    order = [n for n in nodes if n.name in first] + [n for n in nodes if n.name not in first]
    codes = {}
    told = 0
    try:
        for n in order:
            n.signal(signal.SIGINT)
            told += 1
            codes[n.name] = n.finish(time.monotonic() + timeout, say)
    finally:
        for n in order[told:]:  # interrupted: the rest are still told
            n.signal(signal.SIGINT)
    return {n.name: codes[n.name] for n in nodes}
