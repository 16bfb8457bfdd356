"""The process lifecycle every node of the twin shares (ROS side, not core).

``rclpy.init``, one executor (:func:`make_executor`: the single-threaded one unless
AMB_EXECUTOR=events; the multi-threaded one stalls here), spin with ``spin_once`` (or
the node's own ``run(executor)`` loop, as the model and the controller have), then a
clean shutdown on Ctrl-C / SIGINT: ``close()`` if the node has one, ``destroy_node()``,
``rclpy.try_shutdown()``, exit status 0 (:func:`forget_handled_interrupt`). After a
SIGINT, ``close()`` waits for rclpy's signal thread to finish with it
(:func:`settle_sigint`): destroying a SIGINT guard condition while that thread triggers
it was the nodes' rare SIGSEGV at stop.

The DDS teardown is bounded (:data:`TEARDOWN_TIMEOUT`). Fast DDS 2.14 can livelock in
``destroy_node`` when other participants leave at the same moment (seen here about once in
ten runs of a model and a controller stopped together): ``DomainParticipant::set_listener``
waits, spinning, for a discovery callback that waits on a lock of its own. The main thread
is inside the C++ call with the GIL held, so no Python thread can act; faulthandler's
watchdog (a C thread) can. Past the bound it writes every thread's stack to the log and
ends the process with exit status 1. The node's own work is done by then: ``close()`` ran
before the teardown, so what is lost is only the goodbye to the other participants (they
drop it after its lease).

Why SIGINT is tracked here: rclpy's signal handler shuts the context down
asynchronously and then raises KeyboardInterrupt through Python's handler, wherever the
main thread is. Landing inside a pybind11 call, it surfaces as another exception (e.g.
``RuntimeError: Unable to convert call argument '0' ...``) while ``rclpy.ok()`` can still
be True, and the node exited 1. The handler installed here before ``rclpy.init`` (rclpy
chains to it) records the signal, so any exception after it is part of the stop; a second
SIGINT during the shutdown is absorbed instead of interrupting the clean-up.

BLAS runs on one thread in every node (:func:`amb_model.blas_threads.limit_blas_threads`)
unless ``OPENBLAS_NUM_THREADS``, ``GOTO_NUM_THREADS`` or ``OMP_NUM_THREADS`` is set.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from .blas_threads import limit_blas_threads
from .dds_loopback import use_loopback

_stopping = threading.Event()
# what OpenBLAS reads for its thread count, in its order
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def stopping() -> bool:
    """True once this process got SIGINT (its node is shutting down)."""
    return _stopping.is_set()


SIGINT_SETTLE = 2.0  # longest wait for rclpy's signal thread after a SIGINT [s]
TEARDOWN_TIMEOUT = 5.0  # longest DDS teardown (destroy_node, shutdown) before exit 1 [s]


def settle_sigint(context, timeout: float = SIGINT_SETTLE) -> bool:
    """After a SIGINT, wait until rclpy's signal thread is done with it; True if it was.

    rclpy answers SIGINT on a thread of its own: it triggers every registered SIGINT guard
    condition (each executor's, each :class:`~amb_model.subscription_wait.SubscriptionWait`'s),
    then shuts the contexts down. A guard condition destroyed while that thread walks the
    list is used after it was freed (SIGSEGV; the fault is on that thread, so faulthandler
    shows only the main thread, wherever it was). The contexts are shut down after the
    walk, so once ``context.ok()`` is False no guard condition is in use and ``close()``
    may destroy them. Without a SIGINT (the node ended by itself) there is nothing to wait
    for. ``timeout`` [s] bounds the wait should rclpy's handler not be installed. Not
    covered: a context shut down by other means before the SIGINT (``ok()`` is False at
    once, the walk may still run); no node here shuts its context down itself."""
    if not _stopping.is_set():
        return True
    deadline = time.monotonic() + timeout
    while context.ok():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.001)
    return True


def teardown(node: Node | None, executor=None) -> None:
    """The DDS teardown of a node whose work is done: ``executor.shutdown()`` (if given),
    ``node.destroy_node()``, ``rclpy.try_shutdown()``, bounded by :data:`TEARDOWN_TIMEOUT`
    (past it: every thread's stack to stderr, exit status 1; see the module docstring)."""
    faulthandler.dump_traceback_later(TEARDOWN_TIMEOUT, exit=True)
    try:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
    finally:
        try:
            rclpy.try_shutdown()
        finally:
            faulthandler.cancel_dump_traceback_later()


def _on_sigint(signum, frame) -> None:  # noqa: ANN001 - signal handler signature
    if _stopping.is_set():
        return  # already stopping: let the clean-up finish
    _stopping.set()
    raise KeyboardInterrupt


EXECUTORS = ("single", "events")


def make_executor(kind: str | None = None, context=None):
    """The executor every node spins with: ``single`` (rclpy's SingleThreadedExecutor, the
    default) or ``events`` (rclpy.experimental.EventsExecutor), from ``kind`` or the
    environment variable ``AMB_EXECUTOR``. The control path does not go through it (the
    model and the controller wait on :mod:`amb_model.subscription_wait`); a ``spin_once``
    of the events executor is cheaper (benchmarks/twin_speed.py), but one CI run saw a
    controller on it miss its watchdog during a 1 s model stall, so it is not the default. Only
    ``spin_once`` is ever used: the events executor's ``spin()`` ignores SIGINT and does
    not return after a callback raised, while from ``spin_once`` a callback's exception
    surfaces (tests/unit/test_node_main.py)."""
    kind = kind or os.environ.get("AMB_EXECUTOR", "single")
    if kind not in EXECUTORS:
        raise ValueError(f"AMB_EXECUTOR: expected one of {EXECUTORS}, got {kind!r}")
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind != "single":
        raise ValueError(f"AMB_EXECUTOR: expected one of {EXECUTORS}, got {kind!r}")
    return SingleThreadedExecutor(context=context)


def wants_help(args: list[str] | None = None) -> bool:
    """True if ``-h`` or ``--help`` comes before ``--ros-args`` in ``args`` (the command
    line without the program name; ``sys.argv[1:]`` when None)."""
    argv = sys.argv[1:] if args is None else list(args)
    own = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    return "-h" in own or "--help" in own


def run_node(factory: Callable[[], Node], args: list[str] | None = None,
             help_text: str | None = None) -> None:
    """Build the node with ``factory`` and spin it until shutdown; with ``-h``/``--help``
    on the command line print ``help_text`` instead and return (exit status 0).

    SIGUSR1 dumps every thread's stack to stderr (the node's log): supervisors send it to
    a node that does not stop on SIGINT before they kill it, so a hang leaves its trace; a
    crash (SIGSEGV, SIGABRT, ...) dumps it too.
    A SIGINT whose KeyboardInterrupt lands in the error handling below (rclpy's own
    handler shut the context down first, so the spin raised something else, and the
    Python handler ran only then) is still a stop: the clean-up has run, exit 0.
    """
    if help_text is not None and wants_help(args):
        print(help_text)
        return
    try:
        _run_node(factory, args)
    except KeyboardInterrupt:
        pass
    forget_handled_interrupt()


def forget_handled_interrupt() -> None:
    """Make a handled SIGINT end the process with status 0, as it should.

    CPython (3.11 here) notes a KeyboardInterrupt that leaves the code of an ``exec``
    of a string in a process-wide flag, and a process that then exits normally is ended
    by SIGINT (exit status -2), however the interrupt was handled. dataclasses build
    their methods with such ``exec`` calls, about 800 while a node's modules import: a
    SIGINT in the start-up landed in one about 1 time in 20 here (6 of 125 model starts;
    a CI failure of the clean shutdown test). Each ``exec`` of a string clears the flag
    before it runs, so one more, after the stop was handled, clears it."""
    exec("None")  # the flag is cleared by any exec of a string (see above)


def _run_node(factory: Callable[[], Node], args: list[str] | None) -> None:
    faulthandler.enable(all_threads=True)  # a crash (SIGSEGV, SIGABRT) leaves its trace
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    use_loopback()  # the loopback Fast DDS profile unless the user chose one
    signal.signal(signal.SIGINT, _on_sigint)  # before rclpy.init: rclpy chains to it
    if not any(v in os.environ for v in BLAS_THREAD_VARIABLES):  # a user's choice stands
        limit_blas_threads(1)
    node = None
    try:
        rclpy.init(args=args)
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        run = getattr(node, "run", None)
        if run is not None:
            run(executor)
        else:
            while rclpy.ok() and not _stopping.is_set():
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok() and not _stopping.is_set():  # an error, not a stop that raced one
            raise
    finally:
        try:
            if not settle_sigint(rclpy.get_default_context()):  # before a guard condition goes
                print(f"the context was not shut down {SIGINT_SETTLE:g} s after SIGINT; "
                      "closing anyway", file=sys.stderr, flush=True)
            if node is not None:
                close = getattr(node, "close", None)
                if close is not None:
                    close()
        finally:
            teardown(node)
