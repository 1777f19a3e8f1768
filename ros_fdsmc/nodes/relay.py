"""Delay relay node: the dead time ``L = d h`` of one robot as a re-stamping FIFO.

``relay_master`` / ``relay_slave`` (parameter ``robot`` defaults to the name without
``relay_``). The command of sample ``k`` (``<robot>/tau_cmd``) is published as the applied torque
of sample ``k + d`` (``<robot>/tau_applied``); at start-up the relay pre-publishes ``d`` zero
samples ``0 .. d - 1`` (the history ``tau = 0`` for ``t < 0``). This is exactly
:class:`ros_fdsmc.core.delay.DelayLine` (``push(u[k])`` returns ``u[k - d]``, zero before) with
the output shifted ``d`` samples ahead, and those ``d`` samples are the simulator's lookahead.
``d = 0`` (``at-actuator`` placement of the slave) passes each command straight through.

Uncertain delay (the slave's ``delay_model`` other than a lossless ``fixed``, docs/semantics.md):
the relay applies the scenario's :class:`~ros_fdsmc.core.delay_model.DelayModel` through
:class:`~ros_fdsmc.core.delay_model.NewestArrival`, the object the reference uses: it
pre-publishes ``initial()`` (samples ``0 .. d_min - 1``) and publishes what ``push(k, tau)``
decides (sample ``k + d_min``), one applied torque per command, so the lockstep holds.

The slave's applied messages are ``[k, tau1, tau2, j]`` (protocol 2): ``j`` is the index of
the command applied at sample ``k`` (``-1``: none yet, the zero history), so a bag tells the
realised delays (``k - j`` at the sample a command first appears) and the losses (commands
never applied). The master's keep ``[k, tau1, tau2]`` (its delay is fixed: ``j = k - d``).
"""

from __future__ import annotations

import heapq
import sys
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from std_msgs.msg import Float64MultiArray

from ros_fdsmc.core.delay_model import NewestArrival
from ros_fdsmc.nodes.graph_node import GraphNode
from ros_fdsmc.nodes.messages import (
    APPLIED_COLUMNS,
    TORQUE_COLUMNS,
    RawArrayReader,
    RawArrayWriter,
    RejectedMessage,
)
from ros_fdsmc.nodes.spin import run_node
from ros_fdsmc.nodes.topic_qos import stream_qos
from ros_fdsmc.nodes.wall_ticker import WallTicker
from ros_fdsmc.protocol.lockstep import NextIndex, relay_lookahead, relay_target


class DelayRelayNode(GraphNode):
    """Dead time of the robot named by the ``robot`` parameter."""

    def __init__(self, name: str = "relay_master", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        default = self.get_name().removeprefix("relay_")
        self.declare_parameter("robot", default, ParameterDescriptor(
            description="master | slave: relays <robot>/tau_cmd to <robot>/tau_applied"))
        robot = self._param("robot")
        sc = self.scenario
        if robot == "master":
            setup, d = sc.master, sc.master.delay_steps
        elif robot == "slave" and sc.slave is not None:
            setup, d = sc.slave, self.slave_depth()
        else:
            from ros_fdsmc.errors import ParameterError
            raise ParameterError(f"`robot` = {robot!r} must be master or slave (slave only in "
                                 f"sync scenarios; `scenario` = {sc.name!r})")
        self.d = d
        self.mirror_parameters({"dead_time": setup.dead_time, "delay_steps": d})
        model = sc.slave_delay if robot == "slave" else None
        #: The newest-arrival rule of an uncertain delay (None: the fixed FIFO of depth d).
        self.rule = (None if model is None or model.is_fixed else
                     NewestArrival(*model.realize(self.n), model.d_min, self.n))
        self.expect = NextIndex("command of sample", keep=self.depth)
        #: whether the messages carry the applied command's index (the slave's)
        self.with_j = robot == "slave"
        self.writer = RawArrayWriter(APPLIED_COLUMNS if self.with_j else TORQUE_COLUMNS)
        self.read_cmd = RawArrayReader(TORQUE_COLUMNS)
        self.pub = self.publisher(Float64MultiArray, f"{robot}/tau_applied",
                                  stream_qos(self.depth))
        if self.wall:
            self._wall_setup(model)
            self.ticker.input(Float64MultiArray, f"{robot}/tau_cmd", self.on_cmd_wall)
            return
        self.subscribe(Float64MultiArray, f"{robot}/tau_cmd", self.on_cmd)
        if self.rule is not None:
            for k, tau, j in self.rule.initial():
                self._send(k, tau, j)
            return
        for k in relay_lookahead(d, self.n):  # the zero history: the simulator's lookahead
            self._send(k, (0.0, 0.0), -1)

    def on_cmd(self, msg: bytes) -> None:
        """Re-stamp the command of sample ``k`` as the applied torque of sample ``k + d`` (or
        publish the sample the newest-arrival rule decides with it, ``k + d_min``)."""
        try:
            k, tau = self.read_cmd(msg)
            self.expect.take(k, tau)
        except RejectedMessage as exc:
            self.reject(f"{self._param('robot')}/tau_cmd", exc)
            return
        if self.rule is not None:
            for target, applied, j in self.rule.push(k, tau):
                self._send(target, applied, j)
        elif (target := relay_target(k, self.d, self.n)) is not None:
            self._send(target, tau, k)
        if k == self.n:
            self.mark_done()

    # -- wall clock ----------------------------------------------------------------------------
    def _wall_setup(self, model) -> None:
        """The configured delay of each command (ns): ``d h``, or the uncertain model's draw
        for command ``j`` (a lost one is never released)."""
        self.held: list[tuple[int, int, tuple[float, ...], int]] = []  # heap (due, j, tau, recv)
        self.lost_count = self.dropped_at_end = 0
        if model is None or model.is_fixed:
            self.extra_ns = None
        else:
            delays, lost = model.realize(self.n)
            self.extra_ns, self.lost = delays * self.h_ns, lost
        self.ticker = WallTicker(self, "relay", self.wall_tick)

    def on_cmd_wall(self, msg: bytes, recv: int) -> None:
        """Hold command ``j`` until its arrival plus the configured delay."""
        try:
            j, tau = self.read_cmd(msg)
            if j > self.n:
                raise RejectedMessage(f"command index {j} beyond the run's last sample {self.n}")
        except RejectedMessage as exc:
            self.reject(f"{self._param('robot')}/tau_cmd", exc)
            return
        if self.extra_ns is None:
            extra = self.d * self.h_ns
        elif self.lost[j]:
            self.lost_count += 1
            return
        else:
            extra = int(self.extra_ns[j])
        heapq.heappush(self.held, (recv + extra, j, tau, recv))

    def wall_tick(self, k: int, late_ns: int) -> None:
        """Release every held command whose time has come (its schedule row: arrival,
        release); after the last tick the rest is dropped (the robots have stopped)."""
        now = self.ticker.now_ns()
        out = []
        while self.held and self.held[0][0] <= now:
            out.append(heapq.heappop(self.held))
        for due, j, tau, recv in out:
            self._send(j, tau, j)
            self.ticker.log((j, now - due, recv, now))
        if k == self.n:
            self.dropped_at_end = len(self.held)

    def report(self) -> None:
        """Rejections, and in the wall-clock mode the commands lost and left held at the end."""
        super().report()
        if self.wall:
            self.get_logger().info(f"wall clock: {self.lost_count} commands lost (delay model), "
                                   f"{self.dropped_at_end} still held at the end")

    def record(self) -> dict:
        """The wall-clock schedule (release rows per command)."""
        return self.ticker.record() if self.wall else {}

    def _send(self, k: int, tau: tuple[float, ...], j: int) -> None:
        """Publish the applied torque ``tau`` of sample ``k`` (command ``j``, -1 = none)."""
        values = (*tau, float(j)) if self.with_j else tau
        self.publish(self.pub, self.writer.fill(k, values))


def main(args: list[str] | None = None) -> None:
    """Run the node (``python -m ros_fdsmc.nodes.relay --ros-args -r __node:=relay_slave``)."""
    sys.exit(run_node(DelayRelayNode, args))


if __name__ == "__main__":
    main()
