"""A graph node's ticks on the wall clock (the ``clock_mode:=wall`` side of a node).

:class:`WallTicker` waits for the epoch on :data:`~ros_fdsmc.protocol.topology.WALL_START`,
then the process's tick thread (:mod:`ros_fdsmc.nodes.wall_scheduler`) calls the node's
tick function for every tick ``0 .. n`` as it falls due
(:class:`~ros_fdsmc.core.wall_clock.TickClock`), late ticks at once; the rows it logs are
published on ``~/schedule`` in chunks. The node is done after tick ``n``.

Inputs are **taken at the tick**, not delivered by the executor: a node's wall-clock
inputs (:meth:`WallTicker.input`) are subscriptions of a companion node
``<name>_wall_inputs`` that no executor spins; at each tick the tick thread takes every
sample that has arrived (``take_message``: the raw bytes and the middleware's receive time)
and hands it to the node's handler, then runs the tick. So the executor's thread is idle in
a run (parameters, ``/wall_start``) and never competes with the tick thread for the GIL: with
the inputs delivered by executor callbacks the hand-overs cost ≈ 1 ms of CPU per 1 ms tick on
this machine and the inputs fell seconds behind under load. rclpy's timers are not used either:
at 1 kHz the ``EventsExecutor`` skips about one call in nine here.
"""

from __future__ import annotations

import time
from array import array
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ros_fdsmc.core.wall_clock import PHASES, SCHEDULE_COLUMNS, TickClock
from ros_fdsmc.nodes.messages import clock_ns
from ros_fdsmc.nodes.topic_qos import latest_qos, stream_qos
from ros_fdsmc.nodes.wall_scheduler import scheduler
from ros_fdsmc.protocol.rowlog import RowLog
from ros_fdsmc.protocol.topology import WALL_START

if TYPE_CHECKING:
    from ros_fdsmc.nodes.graph_node import GraphNode

#: Period (s) at which the executor's thread looks whether the last tick was taken.
END_POLL_S = 0.02
#: Schedule rows per ``~/schedule`` message (50 ms of ticks at h = 1 ms).
CHUNK_ROWS = 50


class WallTicker:
    """Wall-clock ticks of ``node``.

    Parameters
    ----------
    node : GraphNode
        The node; its ``h_ns``, ``n`` and ``depth`` are used.
    kind : str
        Key of :data:`~ros_fdsmc.core.wall_clock.SCHEDULE_COLUMNS` (``robot``, ``relay``, ...).
    tick : callable
        ``tick(k, late_ns)``, called for tick ``k`` (0 .. n), in order; it logs its schedule
        row with :meth:`log`.
    """

    def __init__(self, node: GraphNode, kind: str, tick: Callable[[int, int], None]) -> None:
        self.node = node
        self.columns = ("k", "late_ns", *SCHEDULE_COLUMNS[kind])
        self.rows = RowLog(len(self.columns))
        self._chunk: list[float] = []
        self._tick = tick
        #: The tick being taken (for an error message).
        self.current = -1
        #: Set by the tick thread once tick ``n`` has run and the last rows are published.
        self.ended = False
        self._poll = None
        self.phase = PHASES.get(node.get_name(), PHASES.get(kind, 0.0))
        self.clock: TickClock | None = None
        self.pub = node.publisher(Float64MultiArray, "~/schedule", stream_qos(node.depth))
        self._inputs: list[tuple[str, Any, Callable[[bytes, int], None]]] = []
        self._taker: Any = None
        node.create_subscription(Clock, WALL_START, self._on_start, latest_qos())

    def input(self, msg_type: Any, topic: str, handler: Callable[[bytes, int], None]) -> None:
        """Take ``topic`` at each tick: ``handler(raw, recv_ns)`` for every sample arrived
        since the last tick, oldest first (``recv_ns``: the middleware's receive time, ns after
        the epoch), before the tick runs."""
        import rclpy

        node = self.node
        if self._taker is None:
            self._taker = rclpy.create_node(f"{node.get_name()}_wall_inputs", context=node.context,
                                            namespace=node.get_namespace(),
                                            use_global_arguments=False,
                                            start_parameter_services=False)
        name = node.resolve_topic_name(topic)
        sub = self._taker.create_subscription(msg_type, name, lambda _m: None,
                                              node.input_qos(), raw=True)
        node.register_input(topic, sub.topic_name)
        self._inputs.append((topic, sub, handler))

    def _take_inputs(self) -> None:
        epoch = self.epoch_ns
        for _topic, sub, handler in self._inputs:
            while True:
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, True)
                if got is None:
                    break
                raw, info = got
                handler(raw, int(info["received_timestamp"]) - epoch)

    @property
    def epoch_ns(self) -> int:
        """The run's epoch (ns since 1970); ``-1`` before the start."""
        return self.clock.epoch_ns if self.clock is not None else -1

    def now_ns(self) -> int:
        """Wall time relative to the epoch (ns)."""
        return time.time_ns() - self.epoch_ns

    def _on_start(self, msg: Clock) -> None:
        if self.clock is not None:
            return
        self.clock = TickClock(clock_ns(msg), self.node.h_ns, self.phase, self.node.n)
        # the end is handled on the executor's thread (the node's future is not thread-safe
        # and the EventsExecutor has no guard conditions): a 50 Hz poll
        self._poll = self.node.create_timer(END_POLL_S, self._check_end)
        scheduler().add(self)

    def run_one(self) -> None:
        """Take the next tick if it is due (on the scheduler's thread)."""
        c = self.clock
        now = time.time_ns()
        k = c.take_one(now)
        if k is None:
            return
        self.current = k
        late = c.start(k, now)
        self._take_inputs()
        self._tick(k, late)
        if c.finished:
            self.flush()
            self.ended = True  # after the last tick *ran* (``finished`` is set when it is due)

    def _check_end(self) -> None:
        if self.ended and not self.node.done:
            self.node.destroy_timer(self._poll)
            self.node.mark_done()

    def log(self, row: tuple[float, ...]) -> None:
        """One schedule row (``k``, ``late_ns``, then the kind's columns)."""
        self.rows.append(row)
        self._chunk.extend(row)
        if len(self._chunk) >= CHUNK_ROWS * len(self.columns):
            self.flush()

    def flush(self) -> None:
        """Publish the rows not published yet (one ``~/schedule`` message)."""
        if not self._chunk:
            return
        w = len(self.columns)
        rows = len(self._chunk) // w
        msg = Float64MultiArray(data=array("d", self._chunk))
        msg.layout.dim = [MultiArrayDimension(label="row", size=rows, stride=rows * w),
                          MultiArrayDimension(label=",".join(self.columns), size=w, stride=w)]
        self.pub.publish(msg)  # not a lockstep stream: not in n_published (an event topic)
        self._chunk = []

    def record(self) -> dict:
        """``schedule`` rows and the tick statistics, for the node's ``.npz``."""
        import numpy as np

        c = self.clock
        return {"schedule": self.rows.array(),
                "schedule_columns": np.asarray(self.columns, dtype=str),
                "epoch_ns": np.asarray(self.epoch_ns),
                "misses": np.asarray(c.misses if c is not None else 0)}
