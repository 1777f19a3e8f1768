"""Executors, the stop flag and the ``main()`` every node module shares.

The hot path is subscription callbacks only; ``rclpy.experimental.EventsExecutor`` runs a
callback in ≈ 12 µs against ≈ 70 µs for the ``SingleThreadedExecutor`` on this machine, so it is
the default, with ``-p executor:=single`` as the fallback. The graph's nodes spin with
:func:`run_node`; the recorder and the player, which run until a signal, with a
:class:`StopFlag` and :func:`spin_until_stopped`.
"""

from __future__ import annotations

import signal
import sys
import time
from typing import TYPE_CHECKING, Any

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from ros_fdsmc.protocol.dds_profile import dds_defaults

if TYPE_CHECKING:
    from ros_fdsmc.nodes.graph_node import GraphNode

#: Exit status of a node refused at start-up (invalid parameter).
EXIT_PARAMETER = 2
#: Exit status of a node stopped before its part of the run was complete.
EXIT_INTERRUPTED = 130


def make_executor(kind: str = "events", context: Context | None = None):
    """``events`` -> ``EventsExecutor`` (a ``SingleThreadedExecutor`` if it cannot be built);
    ``single`` -> ``SingleThreadedExecutor``."""
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except Exception:  # noqa: BLE001 - any failure to build it means: use the fallback
            pass
    return SingleThreadedExecutor(context=context)


class StopFlag:
    """Set by SIGINT/SIGTERM (see :meth:`install`); polled by :func:`spin_until_stopped`."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __bool__(self) -> bool:
        return self.signum is not None

    def set(self, signum: int = 0, _frame: Any = None) -> None:
        """Request the spin to return (signal handler signature)."""
        self.signum = signum

    def install(self) -> StopFlag:
        """Make SIGINT and SIGTERM set this flag; returns ``self``."""
        signal.signal(signal.SIGINT, self.set)
        signal.signal(signal.SIGTERM, self.set)
        return self


def spin_until_stopped(executor: Any, stop: StopFlag, context: Any = None, period: float = 0.1):
    """Spin ``executor`` until ``stop`` is set or the context shuts down.

    ``EventsExecutor.spin()`` neither returns on a context shutdown nor lets Python signal
    handlers run while it waits. ``spin_until_future_complete`` of a future that never
    completes, in slices of ``period`` s, does both (a signal's Python handler runs at the next
    callback or slice end) and keeps the event loop in C++ within a slice: ``spin_once`` in a
    loop runs about one event per call, and its Python loop and ``ok()`` checks cost ~10 µs per
    message of a recorder at full rate.
    """
    from rclpy.task import Future

    ok = context.ok if context is not None else rclpy.ok
    never = Future()
    while not stop and ok():
        executor.spin_until_future_complete(never, timeout_sec=period)


def run_node(cls: type[GraphNode], args: list[str] | None = None) -> int:
    """Create ``cls``, spin it until its part of the run is done, finish it; return the status.

    An invalid parameter is reported as one line on stderr naming it (not also through the
    rclpy logger, which would print it a second time) and gives :data:`EXIT_PARAMETER`.
    """
    from ros_fdsmc.nodes.graph_node import PARAMETER_EXCEPTIONS

    dds_defaults()
    rclpy.init(args=args)
    node = None
    try:
        node = cls()
    except PARAMETER_EXCEPTIONS as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"invalid parameter: {msg}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return EXIT_PARAMETER
    t0, cpu0 = time.perf_counter(), time.process_time()
    executor = make_executor(node.executor_kind)
    executor.add_node(node)
    status = EXIT_INTERRUPTED
    try:
        # EventsExecutor (rclpy 7.1.6) busy-loops and ignores shutdown when this is called
        # without a timeout: spin in bounded slices instead.
        while not node.done and node.context.ok():
            executor.spin_until_future_complete(node.done_future, timeout_sec=1.0)
            if (err := getattr(node, "wall_error", None)) is not None:
                raise err  # a wall-clock tick failed (nodes/wall_scheduler.py)
        node.cpu_spin_s = time.process_time() - cpu0
        if node.done:
            node.finalize()
            status = 0
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.report()
        wall = time.perf_counter() - t0
        node.get_logger().info(f"cpu {time.process_time():.2f} s (process), "
                               f"{node.cpu_spin_s:.2f} s spinning, wall {wall:.2f} s "
                               f"(spinning), {node.n_published} messages published")
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return status
