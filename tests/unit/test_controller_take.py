"""How the controller node takes a batch of samples (amb_controller.controller_node
ControllerNode._take): each in order against a lockstep model, only the newest against a
realtime one (the others counted as superseded), on the node's own code with a stand-in
for the rest of the node."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

from amb_controller.controller_node import ControllerNode  # noqa: E402


class Node:
    """What _take touches: the mode flag, the count, the per-sample handler."""

    def __init__(self, newest_only: bool) -> None:
        self._newest_only = newest_only
        self.superseded = 0
        self._t_taken = None
        self.answered: list[int] = []

    def _on_sample(self, msg: int) -> None:
        self.answered.append(msg)


@pytest.mark.parametrize("newest_only, answered, superseded",
                         [(False, [1, 2, 3], 0), (True, [3], 2)])
def test_a_batch_is_answered_in_order_or_newest_only(newest_only, answered, superseded):
    node = Node(newest_only)
    ControllerNode._take(node, [1, 2, 3])
    assert node.answered == answered and node.superseded == superseded
    assert node._t_taken is not None  # the loop knows samples flow
    ControllerNode._take(node, [4])  # a single sample is always answered
    assert node.answered == [*answered, 4] and node.superseded == superseded
