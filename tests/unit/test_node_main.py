"""The executor the nodes spin with (amb_model.node_main.make_executor): single-threaded
by default, the events executor on request, and the failure mode it has that the nodes
avoid. Its ``spin()``
does not return after a callback raised; the nodes only call ``spin_once``, from which
the exception surfaces at once, so a broken callback ends the node (exit 1, its trace in
the log) instead of hanging it."""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy")

from amb_model.node_main import make_executor  # noqa: E402


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=1)  # no traffic: the node has no topics
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_the_default_is_single_threaded_and_events_is_available(monkeypatch, context):
    from rclpy.executors import SingleThreadedExecutor

    monkeypatch.delenv("AMB_EXECUTOR", raising=False)
    assert isinstance(make_executor(context=context), SingleThreadedExecutor)
    monkeypatch.setenv("AMB_EXECUTOR", "events")
    # rclpy.experimental.EventsExecutor is a factory; the class is in its C++ module
    assert type(make_executor(context=context)).__name__ == "EventsExecutor"
    monkeypatch.setenv("AMB_EXECUTOR", "fast")
    with pytest.raises(ValueError, match="AMB_EXECUTOR"):
        make_executor()


@pytest.mark.parametrize("kind", ["events", "single"])
def test_a_callback_that_raises_surfaces_from_spin_once_at_once(kind, context):
    node = rclpy.create_node("raiser", context=context)
    calls = []

    def boom() -> None:
        calls.append(time.monotonic())
        raise ValueError("boom in a callback")

    node.create_timer(0.02, boom)
    ex = make_executor(kind, context)
    ex.add_node(node)
    t0 = time.monotonic()
    with pytest.raises(ValueError, match="boom in a callback"):
        while time.monotonic() - t0 < 5.0:
            ex.spin_once(timeout_sec=0.1)
    assert len(calls) == 1  # the first failure ends the loop, nothing runs after it
    node.destroy_node()


def test_a_sigint_that_lands_in_the_error_handling_is_still_a_clean_stop(monkeypatch):
    """Seen in `make demo` (1 run in 20): at the end of a run rclpy's handler shut the
    context down, the model's loop raised, and the Python SIGINT handler then raised
    KeyboardInterrupt inside ``rclpy.ok()`` in the error branch: exit -2. The node must
    still close, destroy itself and return normally."""
    import signal

    from amb_model import node_main

    monkeypatch.setenv("ROS_DOMAIN_ID", "1")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    old_handler = signal.getsignal(signal.SIGINT)
    closed = []

    def factory():
        node = rclpy.create_node("sigint_race")

        def run(executor) -> None:
            raise RuntimeError("context is not valid")  # what the shut-down spin raises

        node.run = run
        node.close = lambda: closed.append(True)
        return node

    real_ok = rclpy.ok
    calls = []

    def ok_interrupted(*a, **k) -> bool:
        calls.append(1)
        if len(calls) == 1:
            raise KeyboardInterrupt  # the Python handler firing inside rclpy.ok()
        return real_ok(*a, **k)

    monkeypatch.setattr(rclpy, "ok", ok_interrupted)
    try:
        try:
            node_main.run_node(factory)  # returns: no KeyboardInterrupt, no RuntimeError
        except KeyboardInterrupt:  # (caught here: it would stop the whole pytest session)
            pytest.fail("KeyboardInterrupt escaped run_node: the node would exit -2")
    finally:
        signal.signal(signal.SIGINT, old_handler)
        node_main._stopping.clear()
    assert closed == [True] and calls
    assert not real_ok()  # the context was shut down


class _Context:
    """ok() is True for the first ``n`` calls (rclpy's signal thread still busy)."""

    def __init__(self, n: float) -> None:
        self.n, self.calls = n, 0

    def ok(self) -> bool:
        self.calls += 1
        return self.calls <= self.n


def test_after_a_sigint_close_waits_until_the_context_is_shut_down(monkeypatch):
    from amb_model import node_main

    monkeypatch.setattr(node_main, "_stopping", node_main.threading.Event())
    ctx = _Context(5)
    assert node_main.settle_sigint(ctx) and ctx.calls == 0  # no SIGINT: nothing to wait for
    node_main._stopping.set()
    assert node_main.settle_sigint(ctx) and ctx.calls == 6  # polled until ok() went False
    stuck = _Context(float("inf"))
    assert node_main.settle_sigint(stuck, timeout=0.05) is False and stuck.calls > 1  # bounded


_TEARDOWN_SCRIPT = """
import ctypes, sys, time
import rclpy
from amb_model import node_main

node_main.TEARDOWN_TIMEOUT = 1.0

def factory():
    node = rclpy.create_node("teardown_bound")
    node.run = lambda executor: None  # the node's work ends at once
    if sys.argv[1] == "stuck":
        # libc sleep through PyDLL: blocked in C with the GIL held, as in Fast DDS's livelock
        node.destroy_node = lambda: ctypes.PyDLL(None).sleep(30)
    return node

node_main.run_node(factory)
print("run_node returned", flush=True)
time.sleep(2.0)  # past the bound: a watchdog left armed would end the process here
"""


@pytest.mark.parametrize("teardown", ["stuck", "clean"])
def test_a_dds_teardown_that_hangs_ends_the_process_at_the_bound(tmp_path, teardown):
    """Fast DDS 2.14 can livelock in destroy_node when peers leave at the same moment,
    holding the GIL (seen here in a model stopped with its controller, gdb: the main
    thread spinning in DomainParticipant::set_listener). The teardown is bounded: exit 1
    with the stacks in the log within the bound, instead of a hang until SIGKILL; a clean
    teardown disarms the bound and exits 0."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    src = Path(__file__).resolve().parents[2] / "ros2_ws" / "src"
    env = {**os.environ, "HOME": str(tmp_path), "ROS_DOMAIN_ID": "94",
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "PYTHONPATH": os.pathsep.join(str(p) for p in sorted(src.iterdir()) if p.is_dir())}
    t0 = time.monotonic()
    run = subprocess.run([sys.executable, "-c", _TEARDOWN_SCRIPT, teardown], env=env,
                         cwd=tmp_path, capture_output=True, text=True, timeout=60)
    took = time.monotonic() - t0
    if teardown == "stuck":
        assert run.returncode == 1, run.stderr
        assert "Timeout (0:00:01)!" in run.stderr and "teardown" in run.stderr
        assert "run_node returned" not in run.stdout
        assert took < 25  # the bound ended it, not the 30 s sleep
    else:
        assert run.returncode == 0, run.stderr
        assert "run_node returned" in run.stdout and "Timeout" not in run.stderr


_INTERRUPT_SCRIPT = """
import sys
import rclpy
from amb_model import node_main

def factory():
    # a SIGINT that lands in code run by exec of a string (dataclasses build their methods
    # so while modules import): the KeyboardInterrupt leaves that code, run_node handles it
    exec("raise KeyboardInterrupt")

if sys.argv[1] == "unhandled-flag":
    node_main.forget_handled_interrupt = lambda: None  # what run_node did before
node_main.run_node(factory)
print("run_node returned", flush=True)
"""


@pytest.mark.parametrize("variant", ["node", "unhandled-flag"])
def test_a_sigint_handled_during_the_start_ends_the_process_with_0(tmp_path, variant):
    """CPython ends a process by SIGINT (exit -2) after a KeyboardInterrupt passed out of
    an exec of a string, handled or not; seen in CI as a model exiting -2 when stopped in
    its start-up. run_node clears that flag after the stop was handled: exit 0 (and -2
    without it, which shows the test reaches the flag)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    src = Path(__file__).resolve().parents[2] / "ros2_ws" / "src"
    env = {**os.environ, "HOME": str(tmp_path), "ROS_DOMAIN_ID": "95",
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "PYTHONPATH": os.pathsep.join(str(p) for p in sorted(src.iterdir()) if p.is_dir())}
    run = subprocess.run([sys.executable, "-c", _INTERRUPT_SCRIPT, variant], env=env,
                         cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert "run_node returned" in run.stdout, run.stderr
    assert run.returncode == (0 if variant == "node" else -2), (run.returncode, run.stderr)
