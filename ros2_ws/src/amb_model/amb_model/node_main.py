"""The process lifecycle every node of the twin shares (ROS side, not core).

``rclpy.init``, one SingleThreadedExecutor (ROS_NOTES: the multi-threaded one stalls
here), spin with ``spin_once`` (or the node's own ``run(executor)`` loop, as the lockstep
model has), then a clean shutdown on Ctrl-C / SIGINT: ``close()`` if the node has one,
``destroy_node()``, ``rclpy.try_shutdown()``.
"""

from __future__ import annotations

import faulthandler
import signal
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> None:
    """Build the node with ``factory`` and spin it until shutdown.

    SIGUSR1 dumps every thread's stack to stderr (the node's log): supervisors send it to
    a node that does not stop on SIGINT before they kill it, so a hang leaves its trace.
    """
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        run = getattr(node, "run", None)
        if run is not None:
            run(executor)
        else:
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():  # a callback caught mid-shutdown by SIGINT is not an error
            raise
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
