"""Robot simulator node: one two-link robot (Eq. 17-22), advanced by RK4 one period at a time.

Run as ``/master`` and as ``/slave`` (``-r __node:=master``). Lockstep: it publishes sample
``k`` on ``~/joint_states`` and advances ``k -> k + 1`` only when the applied torque of sample
``k`` (``~/tau_applied``, from its delay relay) is there and the graph's progress
acknowledgement ``/clock`` has reached ``t_(k + 1 - window)``. ``effort`` of sample ``k + 1`` is
the torque it was advanced with.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ros_fdsmc.core.integrator import rk4_period
from ros_fdsmc.core.wall_clock import Newest
from ros_fdsmc.nodes.graph_node import GraphNode
from ros_fdsmc.nodes.messages import (
    RawAppliedReader,
    RawJointStateWriter,
    RejectedMessage,
    raw_clock_ns,
)
from ros_fdsmc.nodes.spin import run_node
from ros_fdsmc.nodes.topic_qos import stream_qos
from ros_fdsmc.nodes.wall_ticker import WallTicker
from ros_fdsmc.protocol.lockstep import AdvanceGate, NextIndex, OutOfSequence
from ros_fdsmc.protocol.rowlog import RowLog


class RobotSimNode(GraphNode):
    """Simulator of the robot named like the node (``master`` or ``slave``)."""

    def __init__(self, name: str = "master", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        sc = self.scenario
        robot = self.get_name()
        setup = {"master": sc.master, "slave": sc.slave}.get(robot)
        if setup is None:
            from ros_fdsmc.errors import ParameterError
            raise ParameterError(f"node name {robot!r} must be master or slave (slave only in "
                                 f"sync scenarios; `scenario` = {sc.name!r})")
        self.setup = setup
        self.mirror_parameters({"preset": sc.params.get(robot, {}).get("preset", "nominal"),
                                "substeps": setup.substeps, **setup.params.as_dict()})
        self.coeffs = setup.params.coeffs
        self.x: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
        self.gate = AdvanceGate(self.n, self.window)
        self.expect = NextIndex("applied torque of sample", keep=self.depth)
        self.rows = RowLog(6)  # constant memory (protocol/rowlog.py)
        self.writer = RawJointStateWriter(self.h_ns)
        self.read_applied = RawAppliedReader()
        self.pub = self.publisher(JointState, "~/joint_states", stream_qos(self.depth))
        if self.wall:
            self.effort: tuple[float, ...] = (0.0, 0.0)
            self.newest = Newest()
            self.ticker = WallTicker(self, "robot", self.wall_tick)
            self.ticker.input(Float64MultiArray, "~/tau_applied", self.on_applied_wall)
            return
        self.subscribe(Float64MultiArray, "~/tau_applied", self.on_applied)
        self.subscribe(Clock, "/clock", self.on_clock)
        self.publish(self.pub, self.writer.fill(0, self.x, (0.0, 0.0)))  # sample 0, effort 0

    # -- wall clock ----------------------------------------------------------------------------
    def on_applied_wall(self, msg: bytes, recv_ns: int) -> None:
        """An applied command (its index ``j`` is the message's index): kept if newest."""
        try:
            j, tau = self.read_applied(msg)
        except RejectedMessage as exc:
            self.reject("~/tau_applied", exc)
            return
        self.newest.offer(j, tau, recv_ns)

    def wall_tick(self, k: int, late_ns: int) -> None:
        """Tick ``k``: publish sample ``k``, then hold the newest command over ``[t_k,
        t_(k+1))`` (none yet: zero) and integrate to sample ``k + 1``."""
        j, tau, recv = self.newest.cur  # what has arrived by the tick's start
        self.publish(self.pub, self.writer.fill(k, self.x, self.effort))
        if j < 0:
            tau = (0.0, 0.0)
        self.rows.append((*self.x, *tau))
        self.ticker.log((k, late_ns, j, recv))
        if k < self.n:
            self.x = rk4_period(self.x, tau[0], tau[1], self.coeffs, self.h,
                                self.setup.substeps, math)
            self.effort = tau

    def on_applied(self, msg: bytes) -> None:
        """Buffer the applied torque of the next sample (serialised); advance as far as possible."""
        try:
            k, tau = self.read_applied(msg)
            self.expect.take(k, tau)
        except RejectedMessage as exc:
            self.reject("~/tau_applied", exc)
            return
        self.gate.push(tau)
        self._advance()

    def on_clock(self, msg: bytes) -> None:
        """The graph's progress acknowledgement (monotone: only the newest matters).

        Rejected and counted: malformed CDR, a time off the sample grid, an acknowledgement
        older than one already received, or one of a sample this simulator has not published
        (the clock node acknowledges only samples every robot published).
        """
        gate = self.gate
        try:
            ns = raw_clock_ns(msg)
            k, r = divmod(ns, self.h_ns)
            if r:
                raise RejectedMessage(f"/clock at {ns} ns: off the {self.h_ns} ns grid")
            if k < gate.ack_k or k > gate.k:
                raise OutOfSequence(f"/clock at {ns} ns: older than sample "
                                      f"{gate.ack_k} or ahead of sample {gate.k}")
        except RejectedMessage as exc:
            self.reject("/clock", exc)
            return
        if gate.acknowledge(k):
            self._advance()

    def _advance(self) -> None:
        """Take every step the gate allows: record, integrate, publish sample ``k + 1``."""
        h, coeffs, subs, gate = self.h, self.coeffs, self.setup.substeps, self.gate
        while (step := gate.pop()) is not None:
            k, tau = step
            self.rows.append((*self.x, *tau))
            if gate.finished:  # the applied torque of the last sample, for the record
                self.mark_done()
                return
            self.x = rk4_period(self.x, tau[0], tau[1], coeffs, h, subs, math)
            self.publish(self.pub, self.writer.fill(k + 1, self.x, tau))

    def record(self) -> dict[str, np.ndarray]:
        """``rows``: (theta1, theta2, dtheta1, dtheta2, tau_app1, tau_app2) per sample (and
        the wall-clock schedule)."""
        extra = self.ticker.record() if self.wall else {}
        return {"rows": self.rows.array(), **extra}


def main(args: list[str] | None = None) -> None:
    """Run the node (``python -m ros_fdsmc.nodes.robot_sim --ros-args -r __node:=slave``)."""
    sys.exit(run_node(RobotSimNode, args))


if __name__ == "__main__":
    main()
