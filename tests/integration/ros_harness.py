"""Start the twin's node processes and talk to them from a test, on loopback only.

Every run gets its own ``ROS_DOMAIN_ID`` (from the test process id and a counter, in
1..101), the loopback Fast DDS profile of ``config/dds`` (every socket on 127.0.0.1, see
:mod:`amb_model.dds_loopback`) and a temporary ``HOME``. Nodes run as ``python -m
pkg.module --ros-args --params-file ...`` through the bring-up's own supervisor
(:mod:`amb_bringup.supervisor`); their output is captured to a file for the failure
message; they are stopped with SIGINT, then SIGKILL after a timeout.
Waiting is on discovery and on data, never on fixed sleeps.
"""

from __future__ import annotations

import itertools
import os
import signal
import time
from pathlib import Path

import yaml

from amb_model.dds_loopback import PROFILE_VARIABLES, loopback_env

REPO = Path(__file__).resolve().parents[2]
PKG_DIRS = [str(REPO / "ros2_ws" / "src" / p) for p in ("amb_model", "amb_controller",
                                                        "amb_analysis", "amb_bringup")]
MACHINE = Path(__file__).with_name("twin_machine.yaml")

_counter = itertools.count()


def new_domain_id() -> int:
    """A ROS_DOMAIN_ID in 1..101 unlikely to be shared with a parallel test run."""
    return 1 + (os.getpid() * 7 + next(_counter)) % 101


# Fast DDS's shared-memory transport leaves segments in /dev/shm when a participant is
# killed (the crash test does that on purpose), and a later participant can then lose
# data silently. The tests talk over UDP on loopback only, the pytest process included.
TRANSPORT = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}


def dds_env(env: dict[str, str]) -> dict[str, str]:
    """``env`` with the shipped loopback profile, whatever the caller's environment held
    (the profile's only transport is UDPv4 on 127.0.0.1: no shared memory either)."""
    env = {k: v for k, v in env.items()
           if k not in (*PROFILE_VARIABLES, "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    return loopback_env(env) | TRANSPORT


os.environ.update(dds_env(dict(os.environ)))  # the test's own participants (probes) too


def ros_env(home: Path, domain_id: int) -> dict[str, str]:
    env = dds_env(dict(os.environ))
    inherited = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join(PKG_DIRS + inherited)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["HOME"] = str(home)
    env["RERUN_ANALYTICS"] = "0"
    env["PYTHONUNBUFFERED"] = "1"
    return env


class NodeProcess:
    """One node in its own process, parameters from a generated params file (started and
    stopped by :mod:`amb_bringup.supervisor`, as bring-up does)."""

    def __init__(self, module: str, params: dict, workdir: Path, env: dict[str, str],
                 name: str | None = None, params_file: Path | None = None,
                 cwd: Path | None = None, ros_args: tuple[str, ...] = ()) -> None:
        """``params`` go to a generated file; ``params_file`` (a shipped one) instead, with
        ``params`` then as ``-p`` overrides; ``cwd`` the working directory (workdir);
        ``ros_args`` more ``--ros-args`` (``-r __node:=other_name``)."""
        from amb_bringup import supervisor

        self.module = module
        self.name = name or module.rsplit(".", 1)[-1]
        workdir.mkdir(parents=True, exist_ok=True)
        overrides: dict = {}
        if params_file is None:
            self.params_file = workdir / f"{self.name}.params.yaml"
            self.params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
        else:
            self.params_file = params_file
            overrides = dict(params)
        self.log_path = workdir / f"{self.name}.log"
        cmd = supervisor.command(module, self.params_file, overrides) + list(ros_args)
        self._node = supervisor.launch(self.name, cmd, log_path=self.log_path, env=env,
                                       cwd=cwd or workdir)
        self.proc = self._node.proc

    def pause(self) -> None:
        """SIGSTOP: the process freezes (a stalled node, not a dead one)."""
        self.proc.send_signal(signal.SIGSTOP)

    def resume(self) -> None:
        self.proc.send_signal(signal.SIGCONT)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self._node.alive()

    def output(self) -> str:
        return self._node.output()

    def kill(self) -> None:
        """Crash it: SIGKILL, no goodbye to the other participants."""
        self._node.kill()

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGINT, wait, then SIGKILL; returns the exit code."""
        return self._node.stop(timeout)


def reap(proc) -> None:
    """A ``subprocess.Popen`` the test started, still running after its stop: SIGKILL it
    and wait (call from ``finally``)."""
    if proc.poll() is None:
        proc.kill()
        proc.wait()


class Probe:
    """The test's own ROS node (own context, same domain): record topics, call services."""

    def __init__(self, domain_id: int, name: str = "probe") -> None:
        os.environ.update(dds_env(dict(os.environ)))
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.messages: dict[str, list] = {}
        self.subscriptions: dict = {}

    def record(self, msg_type, topic: str, depth: int = 100000, keep=None):
        """Keep every message of ``topic`` (``keep(msg)`` to transform it) in a list."""
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        box = self.messages.setdefault(topic, [])
        qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.subscriptions[topic] = self.node.create_subscription(
            msg_type, topic, (lambda m: box.append(keep(m))) if keep else box.append, qos)
        return box

    def wait_for_publisher(self, topic: str, timeout: float = 30.0, watch=()) -> None:
        """Until the recording of ``topic`` has matched a publisher: a lockstep run can end
        before a late-discovered publisher's first message would reach us."""
        sub = self.subscriptions[topic]
        self.spin_until(lambda: sub.get_publisher_count() > 0, timeout,
                        f"a publisher of {topic}", watch=watch)

    def reaches(self, publisher, topic: str, nodes: tuple[str, ...]) -> bool:
        """True once ``publisher`` (ours, on ``topic``) has matched every subscriber the
        graph lists for ``topic`` and those include each of ``nodes`` (node names). A
        subscription of this probe on the same topic matches first, so a bare
        ``get_subscription_count() > 0`` can pass before the node we mean to reach
        matched (CI: the controller never saw injected messages)."""
        subs = self.node.get_subscriptions_info_by_topic(topic)
        names = {i.node_name for i in subs}
        return set(nodes) <= names and publisher.get_subscription_count() >= len(subs)

    def spin_until(self, predicate, timeout: float, what: str = "condition",
                   watch: tuple[NodeProcess, ...] = ()) -> None:
        """Spin until ``predicate()``; fails early if a watched process has exited."""
        deadline = time.monotonic() + timeout
        while not predicate():
            for proc in watch:
                if not proc.alive():
                    raise RuntimeError(f"{proc.name} exited with {proc.proc.returncode} while "
                                       f"waiting for {what}")
            if time.monotonic() > deadline:
                raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.02)

    def call(self, srv_type, name: str, request, timeout: float = 20.0):
        client = self.node.create_client(srv_type, name)
        deadline = time.monotonic() + timeout
        while not client.wait_for_service(timeout_sec=0.1):
            self.executor.spin_once(timeout_sec=0.0)
            if time.monotonic() > deadline:
                raise TimeoutError(f"service {name} not available after {timeout} s")
        future = client.call_async(request)
        self.spin_until(future.done, max(deadline - time.monotonic(), 1.0), f"reply of {name}")
        self.node.destroy_client(client)
        return future.result()

    def set_parameters(self, node_name: str, **values):
        """SetParameters on a remote node; returns the list of SetParametersResult."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                for k, v in values.items()])
        return self.call(SetParameters, f"/{node_name}/set_parameters", req).results

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def diagnostic_values(arr) -> dict[str, dict]:
    """DiagnosticArray -> {status name: {"level", "message", key: value, ...}}."""
    out = {}
    for st in arr.status:
        d = {"level": int.from_bytes(st.level, "little") if isinstance(st.level, bytes)
             else int(st.level), "message": st.message}
        d.update({kv.key: kv.value for kv in st.values})
        out[st.name] = d
    return out


def stamp_of(stamp) -> int:
    """A ``builtin_interfaces/Time`` in integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def stamp_index(stamp, dt: float) -> int:
    return round((stamp.sec + stamp.nanosec * 1e-9) / dt)
