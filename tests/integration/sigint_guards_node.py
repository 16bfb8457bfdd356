"""A node that holds many SIGINT guard conditions and destroys them in ``close()``.

Run by tests/integration/test_clean_shutdown.py through :func:`amb_model.node_main.run_node`.
Its own ``run`` loop stays in Python, as the model's stepping loop does, so a SIGINT
reaches it at once (an executor blocked in ``rcl_wait`` wakes only when rclpy's signal
thread triggers the executor's guard condition, the last in the list). With ``GUARDS``
guard conditions that thread takes long enough triggering them that a ``close()`` which
does not wait for it destroys some while they are triggered."""

from __future__ import annotations

import os
import time

from rclpy.node import Node
from rclpy.signals import SignalHandlerGuardCondition

from amb_model.node_main import run_node, stopping

GUARDS = int(os.environ.get("AMB_TEST_GUARDS", "300"))


class GuardsNode(Node):
    def __init__(self) -> None:
        super().__init__("sigint_guards")
        self.sigint_guards = [SignalHandlerGuardCondition(context=self.context)
                              for _ in range(GUARDS)]
        self.get_logger().info(f"{GUARDS} guard conditions")

    def run(self, executor) -> None:
        while not stopping():
            time.sleep(0.001)

    def close(self) -> None:
        for g in self.sigint_guards:
            g.destroy()
        print("closed", flush=True)


if __name__ == "__main__":
    run_node(GuardsNode)
