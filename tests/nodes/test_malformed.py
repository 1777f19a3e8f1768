"""Malformed input is rejected and counted, never passed on, never a crash."""

import math
import time

import pytest
from rclpy.node import Node

pytestmark = pytest.mark.graph

PARAMS = {"scenario": "sync-nominal", "duration": 0.1}


def _spin_until(ex, cond, timeout_s=10.0):
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, "condition not reached before the deadline"
        ex.spin_once(timeout_sec=0.05)


def _graph_node(cls, name, context, **extra):
    from ros_fdsmc.nodes.local import scenario_overrides

    return cls(name, context=context, parameter_overrides=scenario_overrides({**PARAMS, **extra}))


def test_relay_rejects_bad_torques(context):
    """A short array, a NaN and an out-of-sequence index on master/tau_cmd are rejected and
    counted; the relay passes on only the valid command, finite, re-stamped by d = 5."""
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    from ros_fdsmc.nodes.qos import stream_qos
    from ros_fdsmc.nodes.relay import DelayRelayNode

    relay = _graph_node(DelayRelayNode, "relay_master", context)
    probe = Node("probe", context=context)
    got: list[tuple[float, ...]] = []
    q = stream_qos(relay.depth)
    probe.create_subscription(Float64MultiArray, "master/tau_applied",
                              lambda m: got.append(tuple(m.data)), q)
    pub = probe.create_publisher(Float64MultiArray, "master/tau_cmd", q)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(relay)
    ex.add_node(probe)
    try:
        _spin_until(ex, lambda: pub.get_subscription_count() >= 1 and len(got) >= 5)
        assert [g[0] for g in got] == [0.0, 1.0, 2.0, 3.0, 4.0]  # the zero history, d = 5
        for data in ([0.0, 1.0], [0.0, math.nan, 1.0], [7.0, 1.0, 2.0], [0.5, 1.0, 2.0]):
            pub.publish(Float64MultiArray(data=data))
        pub.publish(Float64MultiArray(data=[0.0, 1.5, -2.5]))
        _spin_until(ex, lambda: len(got) >= 6)
        assert sum(relay.rejected.values()) == 4
        assert got[5] == (5.0, 1.5, -2.5)
        assert all(math.isfinite(v) for g in got for v in g)
    finally:
        ex.shutdown()
        relay.destroy_node()
        probe.destroy_node()


def test_master_pd_rejects_bad_joint_states(context):
    """A JointState with 3 joints, one with a NaN velocity and one off the time grid are
    rejected; the valid sample 0 then gives the finite command pd_torque(0, 0) = K_d dtheta_d(0)
    = 4 (pi/4)(pi/2) = pi^2/2 per joint (reference: Fig. 1b PD law)."""
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from ros_fdsmc.nodes.master_pd import MasterPDNode
    from ros_fdsmc.nodes.qos import stream_qos

    pd = _graph_node(MasterPDNode, "master_pd", context)
    probe = Node("probe", context=context)
    got: list[tuple[float, ...]] = []
    q = stream_qos(pd.depth)
    probe.create_subscription(Float64MultiArray, "master/tau_cmd",
                              lambda m: got.append(tuple(m.data)), q)
    pub = probe.create_publisher(JointState, "master/joint_states", q)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(pd)
    ex.add_node(probe)

    def js(names, pos, vel, eff, nanosec=0):
        m = JointState(name=names, position=pos, velocity=vel, effort=eff)
        m.header.stamp.nanosec = nanosec
        return m

    try:
        _spin_until(ex, lambda: pub.get_subscription_count() >= 1)
        ok = ["joint1", "joint2"]
        pub.publish(js(["joint1", "joint2", "joint3"], [0.0] * 3, [0.0] * 3, [0.0] * 3))
        pub.publish(js(ok, [0.0, 0.0], [math.nan, 0.0], [0.0, 0.0]))
        pub.publish(js(ok, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], nanosec=123))
        pub.publish(js(ok, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]))
        _spin_until(ex, lambda: len(got) >= 1)
        assert sum(pd.rejected.values()) == 3
        assert got[0][0] == 0.0
        assert got[0][1:] == pytest.approx((math.pi**2 / 2, math.pi**2 / 2), rel=1e-12)
    finally:
        ex.shutdown()
        pd.destroy_node()
        probe.destroy_node()
