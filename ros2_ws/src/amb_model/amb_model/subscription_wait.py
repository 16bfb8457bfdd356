"""Wait on one subscription without an executor: the twin's hot path (node side: rclpy).

An rclpy executor's ``spin_once`` rebuilds its wait set from every entity of the node
(the parameter services, the other subscriptions, timers) on each call: measured here,
365 µs (p50) for rclpy's SingleThreadedExecutor and 76 µs for the events executor on an
idle machine, and 0.4-0.8 ms with the twin's two processes running. At 1 kHz that is most
of the period. A wait set holding only the one subscription on the control path (and the
SIGINT guard condition), with its messages taken directly, costs a few µs to poll, and
``rcl_wait`` sleeps without the GIL until a message arrives.

:class:`SubscriptionWait` is that wait. The subscription stays an ordinary one of its node,
so the node's executor, spun now and then for services and parameters, may take a message
from it too: the node handles a message the same way whichever took it, on the one thread
(each message is taken once, by one of them).
"""

from __future__ import annotations

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.subscription import Subscription

__all__ = ["SubscriptionWait"]


class SubscriptionWait:
    """Wait for the messages of one subscription.

    :meth:`take_all` returns what has arrived, oldest first (no waiting); :meth:`wait`
    sleeps up to ``timeout`` [s] for the first message (or SIGINT), then takes all that
    are in; :meth:`wait_one` sleeps the same way and takes one. :meth:`close` releases the
    wait set (not the subscription, which belongs to its node)."""

    def __init__(self, subscription: Subscription, context) -> None:
        self.sub = subscription
        self._wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, context.handle)
        self._sigint = SignalHandlerGuardCondition(context=context)

    def take_one(self):
        """The oldest message that has arrived, or None."""
        sub = self.sub
        with sub.handle:
            info = sub.handle.take_message(sub.msg_type, sub.raw)
        return None if info is None else info[0]

    def take_all(self) -> list:
        """Every message that has arrived, oldest first; [] when none."""
        out = []
        while (msg := self.take_one()) is not None:
            out.append(msg)
        return out

    def _sleep(self, timeout: float) -> None:
        """``rcl_wait`` on the subscription and SIGINT for up to ``timeout`` [s]; it returns
        at once when a message is already in."""
        ws = self._wait_set
        ws.clear_entities()
        with self.sub.handle, self._sigint.handle:
            ws.add_subscription(self.sub.handle)
            ws.add_guard_condition(self._sigint.handle)
            ws.wait(round(timeout * 1e9))

    def wait(self, timeout: float) -> list:
        """Sleep up to ``timeout`` [s] (0: do not sleep) until a message arrives or SIGINT
        comes, then :meth:`take_all`."""
        out = self.take_all()
        if out or timeout <= 0:
            return out
        self._sleep(timeout)
        return self.take_all()

    def wait_one(self, timeout: float):
        """The oldest message, after sleeping up to ``timeout`` [s] (0: do not sleep) for one
        to arrive; None if none came (or SIGINT). The hot path's wait: no take before the
        sleep (the wait set is ready at once when a message is in) and none after the one
        message (the others, if any, are taken by the next call, which does not sleep):
        each empty take costs 5-15 µs here, on the path from an arrival to the answer."""
        if timeout > 0:
            self._sleep(timeout)
        return self.take_one()

    def close(self) -> None:
        """Release the wait set, then its guard condition (the container before what it
        holds). After a SIGINT, call it only once rclpy's signal thread is done
        (:func:`amb_model.node_main.settle_sigint`, which :func:`~amb_model.node_main.run_node`
        does): that thread triggers the guard condition destroyed here."""
        self._wait_set.clear_entities()
        self._wait_set.destroy_when_not_in_use()
        self._sigint.destroy()
