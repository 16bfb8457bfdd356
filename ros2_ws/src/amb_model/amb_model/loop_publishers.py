"""Who publishes the loop's topics (node side: rclpy's graph): a second model or controller
on the domain makes the loop's samples or answers ambiguous, which both nodes report as
an ERROR on /diagnostics."""

from __future__ import annotations

import time

__all__ = ["GRAPH_PERIOD", "LOOP_TOPICS", "LoopPublishers"]

LOOP_TOPICS = ("/amb/sensors", "/amb/currents")
# s between looks at the graph: the two queries cost 0.3-0.4 ms here, a third of a
# realtime tick at 1 kHz, and the graph changes only when a node comes or goes
GRAPH_PERIOD = 1.0


class LoopPublishers:
    """The sentences "N publishers on TOPIC (who)" for each loop topic with more than one
    publisher, looked up at most once per ``period`` [s] (the answer in between is the
    last one)."""

    def __init__(self, node, period: float = GRAPH_PERIOD, clock=time.monotonic) -> None:
        self.node, self.period, self.clock = node, float(period), clock
        self._next = -float("inf")
        self._problems: list[str] = []

    def problems(self) -> list[str]:
        now = self.clock()
        if now >= self._next:
            self._next = now + self.period
            out = []
            for topic in LOOP_TOPICS:
                infos = self.node.get_publishers_info_by_topic(topic)
                if len(infos) > 1:
                    who = ", ".join(sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                                           for i in infos))
                    out.append(f"{len(infos)} publishers on {topic} ({who})")
            self._problems = out
        return list(self._problems)
