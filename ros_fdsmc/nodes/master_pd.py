"""Master PD node: the master's own PD on the reference (Fig. 1b), one command per sample.

Subscribes ``master/joint_states``; for sample ``k`` publishes
``u_m[k] = pd_torque(t_k, x_m[k])`` on ``master/tau_cmd`` (through the master's relay).
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ros_fdsmc.core.trajectory import pd_torque
from ros_fdsmc.core.wall_clock import ZERO_SAMPLE, Newest
from ros_fdsmc.nodes.graph_node import GraphNode
from ros_fdsmc.nodes.messages import (
    TORQUE_COLUMNS,
    RawArrayWriter,
    RawJointStateReader,
    RejectedMessage,
)
from ros_fdsmc.nodes.spin import run_node
from ros_fdsmc.nodes.topic_qos import stream_qos
from ros_fdsmc.nodes.wall_ticker import WallTicker
from ros_fdsmc.protocol.lockstep import NextIndex
from ros_fdsmc.protocol.rowlog import RowLog


class MasterPDNode(GraphNode):
    """``u_m = K_p (theta_d - theta_m) + K_d (dtheta_d - dtheta_m)`` per sample (N*m)."""

    def __init__(self, name: str = "master_pd", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        sc = self.scenario
        self.ref, self.gains = sc.reference, sc.master_pd
        self.mirror_parameters({"K_p": self.gains.K_p, "K_d": self.gains.K_d})
        self.expect = NextIndex(keep=self.depth)
        self.cmds = RowLog(2)  # constant memory (protocol/rowlog.py)
        self.writer = RawArrayWriter(TORQUE_COLUMNS)
        self.read_state = RawJointStateReader(self.h_ns)
        self.pub = self.publisher(Float64MultiArray, "master/tau_cmd", stream_qos(self.depth))
        if self.wall:
            self.newest = Newest()
            self.ticker = WallTicker(self, "master_pd", self.wall_tick)
            self.ticker.input(JointState, "master/joint_states", self.on_state_wall)
            return
        self.subscribe(JointState, "master/joint_states", self.on_state)

    def on_state_wall(self, msg: bytes, recv_ns: int) -> None:
        """A master sample: kept if it is the newest."""
        try:
            k, x = self.read_state(msg)
        except RejectedMessage as exc:
            self.reject("master/joint_states", exc)
            return
        self.newest.offer(k, x, recv_ns)

    def wall_tick(self, i: int, late_ns: int) -> None:
        """Tick ``i``: the command ``u_m[i] = pd_torque(t_i, x)`` on the newest sample ``x``
        (none yet: the initial state, zero)."""
        km, x, recv = self.newest.cur
        u = pd_torque(i * self.h, x if km >= 0 else ZERO_SAMPLE, self.ref, self.gains)
        self.cmds.append(u)
        self.publish(self.pub, self.writer.fill(i, u))
        self.ticker.log((i, late_ns, km, recv))

    def on_state(self, msg: bytes) -> None:
        """Command of the sample the (serialised) state belongs to."""
        try:
            k, x = self.read_state(msg)
            self.expect.take(k, x)
        except RejectedMessage as exc:
            self.reject("master/joint_states", exc)
            return
        if self.done:
            return
        u = pd_torque(k * self.h, x, self.ref, self.gains)
        self.cmds.append(u)
        self.publish(self.pub, self.writer.fill(k, u))
        if k == self.n:
            self.mark_done()

    def record(self) -> dict[str, np.ndarray]:
        """``tau_cmd``: the master's command per sample (N*m) (and the wall-clock schedule)."""
        extra = self.ticker.record() if self.wall else {}
        return {"tau_cmd": self.cmds.array(), **extra}


def main(args: list[str] | None = None) -> None:
    """Run the node (``python -m ros_fdsmc.nodes.master_pd``)."""
    sys.exit(run_node(MasterPDNode, args))


if __name__ == "__main__":
    main()
