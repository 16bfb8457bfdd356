"""The twin's hot path without an executor (amb_model.subscription_wait), and the one
BLAS thread of the node processes (amb_model.blas_threads)."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy")

import ros_harness as rh  # noqa: E402  (the loopback profile into this process's env)

from amb_model.subscription_wait import SubscriptionWait  # noqa: E402


@pytest.fixture
def node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=rh.new_domain_id())
    n = rclpy.create_node("wait_test", context=ctx)
    yield n
    n.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _matched(node, topic: str, callback):
    """A JointState publisher and a SubscriptionWait on ``topic`` (the subscription's
    executor callback ``callback``), once they have matched."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(JointState, topic, qos)
    sub = node.create_subscription(JointState, topic, callback, qos)
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() < 1:
        assert time.monotonic() < deadline, "no discovery"
        time.sleep(0.01)
    return pub, SubscriptionWait(sub, node.context)


def test_wait_takes_every_message_in_order_and_sleeps_only_while_none_is_in(node):
    from sensor_msgs.msg import JointState

    by_executor = []
    pub, fast = _matched(node, "/wait_test", by_executor.append)
    deadline = time.monotonic() + 30
    t = time.monotonic()
    assert fast.wait(0.2) == []  # nothing sent: it sleeps the whole timeout
    assert 0.15 < time.monotonic() - t < 2.0
    assert fast.take_all() == [] and fast.wait(0.0) == []
    for k in range(5):
        pub.publish(JointState(position=[float(k)]))
    got = []
    while len(got) < 5:
        assert time.monotonic() < deadline, f"only {got} arrived"
        got += [m.position[0] for m in fast.wait(1.0)]
    assert got == [0.0, 1.0, 2.0, 3.0, 4.0]  # all of them, oldest first, none twice
    # mixed, as the nodes run: the executor, spun now and then, takes one message through
    # the callback, the wait set the others; each message once, in order
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    order = []
    for k in range(5, 11):
        pub.publish(JointState(position=[float(k)]))
    while len(order) < 6:
        assert time.monotonic() < deadline, f"only {order} arrived"
        n0 = len(by_executor)
        executor.spin_once(timeout_sec=1.0)
        order += [m.position[0] for m in by_executor[n0:]]
        order += [m.position[0] for m in fast.wait(0.0)]
    assert order == [5.0, 6.0, 7.0, 8.0, 9.0, 10.0] and len(by_executor) >= 1
    executor.shutdown()
    fast.close()


def test_wait_one_takes_one_message_per_call_and_sleeps_only_while_none_is_in(node):
    """The hot path's wait: one message per call, oldest first; a call finding one in
    returns it at once (the wait set is ready), a call finding none sleeps its timeout."""
    from sensor_msgs.msg import JointState

    pub, fast = _matched(node, "/wait_one_test", lambda _: None)
    deadline = time.monotonic() + 30
    t = time.monotonic()
    assert fast.wait_one(0.2) is None  # nothing sent: the whole timeout
    assert 0.15 < time.monotonic() - t < 2.0
    assert fast.wait_one(0.0) is None and fast.take_one() is None
    for k in range(3):
        pub.publish(JointState(position=[float(k)]))
    first = fast.wait_one(5.0)
    assert first is not None and first.position[0] == 0.0
    got = [first.position[0]]
    while len(got) < 3:  # the others arrive and are taken one per call, in order
        assert time.monotonic() < deadline, f"only {got} arrived"
        msg = fast.wait_one(1.0)
        if msg is not None:
            got.append(msg.position[0])
    assert got == [0.0, 1.0, 2.0]
    # three waiting: each call, with a long timeout, returns at once with the next (one
    # left behind by the take before makes the wait set ready)
    for k in range(3, 6):
        pub.publish(JointState(position=[float(k)]))
    time.sleep(0.3)  # delivered by now (loopback)
    for k in range(3, 6):
        t = time.monotonic()
        msg = fast.wait_one(10.0)
        assert msg is not None and msg.position[0] == float(k)
        assert time.monotonic() - t < 1.0
    assert fast.wait_one(0.0) is None
    fast.close()


def test_node_processes_run_blas_on_one_thread():
    """limit_blas_threads sets both bundled OpenBLAS copies (numpy's and scipy's) at run
    time: to 2, read back 2, then to 1, read back 1 (in a fresh interpreter without
    OPENBLAS_NUM_THREADS, as a node started by ros2 run has)."""
    code = ("from amb_model.blas_threads import limit_blas_threads as f; "
            "a = f(2); b = f(1); print(sorted(a.values()), sorted(b.values()), len(a))")
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120, check=True).stdout.split("]")
    assert out[0].strip(" [") == "2, 2" and out[1].strip(" [") == "1, 1", out


def test_the_offline_simulation_runs_on_one_blas_thread_and_restores_the_count():
    """blas_threads(1) inside, the process's own count (2 here) again after."""
    code = ("from amb_model.blas_threads import blas_threads, limit_blas_threads as f, "
            "_thread_counts as c; f(2); before = sorted(c().values())\n"
            "with blas_threads(1):\n    inside = sorted(c().values())\n"
            "print(before, inside, sorted(c().values()))")
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120, check=True).stdout.strip()
    assert out == "[2, 2] [1, 1] [2, 2]", out
