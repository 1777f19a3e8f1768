"""Sim-clock node: publishes ``/clock`` = the newest ``t_k`` every robot has published.

It subscribes to every robot's ``joint_states`` (and to any extra acknowledgement topics, e.g. a
recorder's, parameter ``ack_topics``, type ``rosgraph_msgs/Clock``) and publishes ``/clock`` =
``t_k`` for the largest ``k`` that all of them have reached. ``/clock`` is therefore both the
graph's sim time and its progress acknowledgement: the simulators never run more than
``window`` samples ahead of it (see ``docs/graph.md``).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ros_fdsmc.errors import ParameterError
from ros_fdsmc.nodes.graph_node import GraphNode
from ros_fdsmc.nodes.messages import (
    RawJointStateReader,
    RejectedMessage,
    clock_msg,
    raw_clock,
    raw_clock_ns,
)
from ros_fdsmc.nodes.spin import run_node
from ros_fdsmc.nodes.topic_qos import latest_qos, stream_qos
from ros_fdsmc.nodes.wall_ticker import WallTicker
from ros_fdsmc.protocol.lockstep import ClockMerger, NextIndex, OutOfSequence, validate_stride
from ros_fdsmc.protocol.status import write_status
from ros_fdsmc.protocol.topology import CLOCK, DEFAULT_CLOCK_STRIDE, WALL_START, nodes_for

#: Wall seconds between two writes of the progress file.
PROGRESS_EVERY = 0.25
#: Default ``stride`` (:data:`ros_fdsmc.protocol.topology.DEFAULT_CLOCK_STRIDE`): /clock every
#: 10 samples cuts the deliveries per step from ≈ 18 to ≈ 9 (every node subscribes to /clock
#: for sim time); it must stay <= ``window``.
DEFAULT_STRIDE = DEFAULT_CLOCK_STRIDE


class ClockNode(GraphNode):
    """``/clock`` source and progress acknowledgement of the lockstep graph."""

    def __init__(self, name: str = "clock", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.declare_parameter("ack_topics", Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description="extra rosgraph_msgs/Clock topics whose stamp /clock may not pass "
                        "(e.g. a recorder's acknowledgement)"))
        self.declare_parameter("progress_path", "", ParameterDescriptor(
            description="file to which the newest sample index is written a few times per "
                        "wall second ('' = off)"))
        self.declare_parameter("stride", DEFAULT_STRIDE, ParameterDescriptor(
            description="publish /clock every stride samples (and at the last); whole number "
                        ">= 1. Larger strides mean fewer /clock deliveries (every node "
                        "subscribes to /clock for sim time) and a coarser acknowledgement"))
        self.declare_parameter("start_margin", 1.0, ParameterDescriptor(
            description="wall clock only: seconds from the moment every graph node (and the "
                        "recorder) is discovered to tick 0, for the data topics to match"))
        self.stride = self._int_param("stride", 1)
        validate_stride(self.stride, self.window)
        self.mirror_parameters({})
        robots = ["master"] + (["slave"] if self.scenario.slave is not None else [])
        acks = list(self._param("ack_topics") or [])
        self.wall_first = self.wall_last = float("nan")
        self._progress_path = self._param("progress_path")
        self._progress_t = 0.0
        if self.wall:
            self._wall_setup(bool(acks))
            return
        self.merger = ClockMerger(self.n, self.stride, robots + acks)
        self.expect = {r: NextIndex(keep=self.depth) for r in robots}
        for r in robots:
            self.subscribe(JointState, f"{r}/joint_states",
                           lambda msg, r=r: self.on_state(r, msg))
        for topic in acks:
            self.subscribe(Clock, topic, lambda msg, t=topic: self.on_ack(t, msg))
        # every published /clock must reach the recorder: the stream is deterministic (all
        # multiples of the stride, and the last sample), at most window/stride + 1 in flight
        self.pub = self.publisher(Clock, CLOCK, stream_qos(self.depth))
        self.read_state = RawJointStateReader(self.h_ns)

    # -- wall clock ----------------------------------------------------------------------------
    def _wall_setup(self, recorded: bool) -> None:
        margin = self._param("start_margin")
        if isinstance(margin, bool) or not isinstance(margin, float | int) or not (
                0 <= margin <= 60):
            raise ParameterError(f"`start_margin` = {margin!r} must lie in [0, 60] (s)")
        self.start_margin = float(margin)
        self.recorded = recorded
        self.expected_nodes = len(nodes_for(self.scenario))
        self.pub = self.publisher(Clock, CLOCK, stream_qos(self.depth))
        self.start_pub = self.publisher(Clock, WALL_START, latest_qos())
        self.ticker = WallTicker(self, "clock", self.wall_tick)
        self._ready_timer = self.create_timer(0.05, self._check_ready)

    def _check_ready(self) -> None:
        """Every graph node subscribes to the start (and the recorder to /clock): announce the
        epoch, ``start_margin`` seconds from now."""
        if self.start_pub.get_subscription_count() < self.expected_nodes:
            return
        if self.recorded and self.count_subscribers(CLOCK) < 1:
            return
        self.destroy_timer(self._ready_timer)
        epoch = time.time_ns() + round(self.start_margin * 1e9)
        self.get_logger().info(f"wall clock: all {self.expected_nodes} nodes discovered; tick 0 "
                               f"in {self.start_margin:g} s")
        self.start_pub.publish(clock_msg(epoch))  # not a data topic: not counted

    def wall_tick(self, k: int, late_ns: int) -> None:
        """Tick ``k``: ``/clock = t_k`` every ``stride`` ticks and at the last."""
        self.ticker.log((k, late_ns))
        if k % self.stride == 0 or k == self.n:
            self._emit(k)

    def on_state(self, robot: str, msg: bytes) -> None:
        """A robot's (serialised) sample: it must be the next one of that robot."""
        try:
            k, sample = self.read_state(msg)
            self.expect[robot].take(k, sample)
        except RejectedMessage as exc:
            self.reject(f"{robot}/joint_states", exc)
            return
        self._publish(robot, k)

    def on_ack(self, topic: str, msg: bytes) -> None:
        """An extra consumer's (serialised) acknowledgement (monotone); malformed CDR or an
        acknowledgement older than the newest one is rejected and counted."""
        try:
            k = raw_clock_ns(msg) // self.h_ns
            if k < self.merger.last[topic]:
                raise OutOfSequence(f"acknowledgement of sample {k} after "
                                      f"{self.merger.last[topic]}")
        except RejectedMessage as exc:
            self.reject(topic, exc)
            return
        self._publish(topic, k)

    def _publish(self, source: str, k: int) -> None:
        """Publish what the merger says is due now that ``source`` reached ``k``."""
        if self.merger.update(source, k):
            for due in self.merger.due():
                self._emit(due)

    def _emit(self, k: int) -> None:
        self.publish(self.pub, raw_clock(k * self.h_ns))
        now = time.perf_counter()
        if self.n_published == 1:
            self.wall_first = now
        if self._progress_path and (now - self._progress_t > PROGRESS_EVERY or k >= self.n):
            self._progress_t = now
            write_status(self._progress_path, k)
        if k >= self.n:
            self.wall_last = now
            if not self.wall:  # the wall ticker marks it done after its last tick
                self.mark_done()

    def record(self) -> dict[str, np.ndarray]:
        """Wall time (s, ``perf_counter``) at which ``/clock`` reached ``t_0`` and ``t_n``."""
        extra = self.ticker.record() if self.wall else {}
        return {"wall_first": np.asarray(self.wall_first),
                "wall_last": np.asarray(self.wall_last), **extra}


def main(args: list[str] | None = None) -> None:
    """Run the node (``python -m ros_fdsmc.nodes.clock``)."""
    sys.exit(run_node(ClockNode, args))


if __name__ == "__main__":
    main()
