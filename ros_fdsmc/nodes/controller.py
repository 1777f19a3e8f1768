"""Slave controller node: ``make_controller(scenario).step(k, t_k, master, slave)`` per sample.

Subscribes ``master/joint_states`` and ``slave/joint_states``; when both samples ``k`` are there
it publishes the command ``u_s[k]`` on ``slave/tau_cmd`` (through ``relay_slave``, depth 0 for
``at-actuator``) and, if the controller has diagnostics (e.g. the sliding surface per joint),
``[k, *diagnostics]`` on ``~/diagnostics``. Its gains can be changed while it runs
(``ros2 param set /controller lam 0.3``): :mod:`ros_fdsmc.nodes.tuning_params`.
"""

from __future__ import annotations

import sys
from collections import deque
from typing import Any

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ros_fdsmc.core.wall_clock import ZERO_SAMPLE, Newest
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.nodes.graph_node import GraphNode
from ros_fdsmc.nodes.messages import (
    TORQUE_COLUMNS,
    RawArrayWriter,
    RawJointStateReader,
    RejectedMessage,
)
from ros_fdsmc.nodes.spin import run_node
from ros_fdsmc.nodes.topic_qos import stream_qos
from ros_fdsmc.nodes.tuning_params import LiveTuning
from ros_fdsmc.nodes.wall_ticker import WallTicker
from ros_fdsmc.protocol.lockstep import NextIndex
from ros_fdsmc.protocol.rowlog import RowLog
from ros_fdsmc.sim.controllers import make_controller


class SlaveControllerNode(GraphNode):
    """The slave controller the scenario names (PD, FDSMC, ...)."""

    def __init__(self, name: str = "controller", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        if self.scenario.slave is None:
            raise ParameterError(f"`scenario` = {self.scenario.name!r} has no slave: the "
                                 "controller node runs only in sync scenarios")
        self.mirror_parameters({})
        history = self.declare_parameter("tuning_history", True, ParameterDescriptor(
            description="keep the fractional operators' input history, so that a live lam "
                        "change is exact (8 B per channel and sample); false: lam is fixed"
        )).value
        self.ctrl = make_controller(self.scenario, keep_history=bool(history))
        self.labels = tuple(self.ctrl.diagnostic_labels)
        self.inbox = {"master": deque(), "slave": deque()}
        self.expect = {r: NextIndex(keep=self.depth) for r in ("master", "slave")}
        self.k = 0
        self.cmds = RowLog(2)  # constant memory (protocol/rowlog.py)
        self.diag = RowLog(len(self.labels))
        self.writer = RawArrayWriter(TORQUE_COLUMNS)
        self.diag_writer = RawArrayWriter(("k", *self.labels)) if self.labels else None
        self.read_state = RawJointStateReader(self.h_ns)
        q = stream_qos(self.depth)
        self.pub = self.publisher(Float64MultiArray, "slave/tau_cmd", q)
        self.diag_pub = (self.publisher(Float64MultiArray, "~/diagnostics", q)
                         if self.labels else None)
        if self.wall:
            self.newest = {"master": Newest(), "slave": Newest()}
            self.ticker = WallTicker(self, "controller", self.wall_tick)
            for robot in ("master", "slave"):
                self.ticker.input(JointState, f"{robot}/joint_states",
                                  lambda msg, t, r=robot: self._receive_wall(r, msg, t))
        else:
            self.subscribe(JointState, "master/joint_states", self.on_master)
            self.subscribe(JointState, "slave/joint_states", self.on_slave)
        self.tuning = LiveTuning(self, self.ctrl)  # last: after every parameter is declared

    def _receive_wall(self, robot: str, msg: bytes, recv_ns: int) -> None:
        try:
            k, sample = self.read_state(msg)
        except RejectedMessage as exc:
            self.reject(f"{robot}/joint_states", exc)
            return
        self.newest[robot].offer(k, sample, recv_ns)

    def wall_tick(self, i: int, late_ns: int) -> None:
        """Tick ``i``: ``u_s[i] = step(i, t_i, master, slave)`` on the newest samples (none
        yet: the initial state)."""
        km, m, m_recv = self.newest["master"].cur
        ks, s, s_recv = self.newest["slave"].cur
        self._command(i, m if km >= 0 else ZERO_SAMPLE, s if ks >= 0 else ZERO_SAMPLE)
        self.ticker.log((i, late_ns, km, m_recv, ks, s_recv))

    def _command(self, k: int, master: tuple, slave: tuple) -> None:
        """Compute and publish the command (and diagnostics) of sample ``k``."""
        self.tuning.before_step(k)
        u = self.ctrl.step(k, k * self.h, master, slave)
        self.cmds.append(u)
        self.publish(self.pub, self.writer.fill(k, u))
        if self.diag_pub is not None:
            d = tuple(self.ctrl.diagnostics)
            self.diag.append(d)
            self.publish(self.diag_pub, self.diag_writer.fill(k, d))

    def on_master(self, msg: bytes) -> None:
        """A master sample (serialised)."""
        self._receive("master", msg)

    def on_slave(self, msg: bytes) -> None:
        """A slave sample (serialised)."""
        self._receive("slave", msg)

    def _receive(self, robot: str, msg: bytes) -> None:
        try:
            k, sample = self.read_state(msg)
            self.expect[robot].take(k, sample)
        except RejectedMessage as exc:
            self.reject(f"{robot}/joint_states", exc)
            return
        self.inbox[robot].append(sample)
        m, s = self.inbox["master"], self.inbox["slave"]
        while m and s and not self.done:
            k = self.k
            self._command(k, m.popleft(), s.popleft())
            self.k += 1
            if k == self.n:
                self.mark_done()

    def report(self) -> None:
        """Rejected messages and the controller's own event counters."""
        super().report()
        events = dict(getattr(self.ctrl, "events", {}))
        if events:
            self.get_logger().info(f"controller events: {events}")

    def record(self) -> dict[str, np.ndarray]:
        """``tau_cmd``, ``diagnostics``, ``diagnostic_labels``, ``events`` (JSON),
        ``param_changes`` (rows ``[k, param_id, value]``)."""
        import json
        extra = self.ticker.record() if self.wall else {}
        return {**extra, "tau_cmd": self.cmds.array(),
                "diagnostics": (self.diag.array() if self.labels
                                else np.zeros((len(self.cmds), 0))),
                "diagnostic_labels": np.asarray(self.labels, dtype=str),
                "events": np.asarray(json.dumps(dict(getattr(self.ctrl, "events", {})))),
                "param_changes": self.tuning.record()}


def main(args: list[str] | None = None) -> None:
    """Run the node (``python -m ros_fdsmc.nodes.controller``)."""
    sys.exit(run_node(SlaveControllerNode, args))


if __name__ == "__main__":
    main()
