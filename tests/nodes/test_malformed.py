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
    from ros_fdsmc.nodes.in_process import scenario_overrides

    return cls(name, context=context, parameter_overrides=scenario_overrides({**PARAMS, **extra}))


def test_relay_rejects_bad_torques(context):
    """A short array, a NaN and an out-of-sequence index on master/tau_cmd are rejected and
    counted; the relay passes on only the valid command, finite, re-stamped by d = 5."""
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    from ros_fdsmc.nodes.relay import DelayRelayNode
    from ros_fdsmc.nodes.topic_qos import stream_qos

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
    from ros_fdsmc.nodes.topic_qos import stream_qos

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


def test_serialised_messages_round_trip_through_rclpy():
    """Reference: rclpy.serialization. The bytes the nodes publish (a rosbags-serialised
    template with the values packed in) deserialise with rclpy to exactly the values written,
    and the raw readers decode rclpy-serialised messages (other padding bytes: the fallback
    path) to exactly the same values. Exact: doubles are copied, never converted."""
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from ros_fdsmc.nodes import messages as m

    h_ns = 1_000_000
    x, eff = (0.1, -0.2, math.pi, 1e300), (5e-324, -6.5)
    raw = m.RawJointStateWriter(h_ns).fill(123_456_789, x, eff)
    js = deserialize_message(raw, JointState)
    assert (js.header.stamp.sec, js.header.stamp.nanosec) == (123_456, 789_000_000)
    assert list(js.name) == ["joint1", "joint2"] and js.header.frame_id == ""
    assert (*js.position, *js.velocity, *js.effort) == (*x, *eff)
    read = m.RawJointStateReader(h_ns)
    assert read(raw) == (123_456_789, (*x, *eff))
    plain = JointState(name=["joint1", "joint2"], position=list(x[:2]), velocity=list(x[2:]),
                       effort=list(eff))
    m.set_stamp(plain.header.stamp, 123_456_789 * h_ns)
    assert read(serialize_message(plain)) == (123_456_789, (*x, *eff))

    cols = ("k", "s1", "s2", "s3")
    araw = m.RawArrayWriter(cols).fill(42, (1.5, -2.5, 7.0))
    arr = deserialize_message(araw, Float64MultiArray)
    assert tuple(arr.data) == (42.0, 1.5, -2.5, 7.0)
    assert arr.layout.dim[0].label == "k,s1,s2,s3" and arr.layout.dim[0].size == 4
    assert m.RawArrayReader(cols)(araw) == (42, (1.5, -2.5, 7.0))
    assert m.RawArrayReader(cols)(serialize_message(Float64MultiArray(data=[3.0, 1.0, 2.0, 4.0]))) \
        == (3, (1.0, 2.0, 4.0))
    assert m.raw_clock_ns(m.raw_clock(12_345_000_000_123)) == 12_345_000_000_123
    assert m.raw_clock_ns(serialize_message(m.clock_msg(7_000_000_001))) == 7_000_000_001


def test_raw_readers_reject_malformed_bytes():
    """The raw readers reject exactly what check_joint_state / check_array reject, on the
    template path (a NaN, an off-grid stamp, k = 0.5) and on the fallback path (3 joints, other
    names, a short array)."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from ros_fdsmc.nodes import messages as m

    h_ns = 1_000_000
    read = m.RawJointStateReader(h_ns)
    layout = m.joint_state_layout()
    bad = [m.RawJointStateWriter(h_ns).fill(3, (0.0, math.nan, 0.0, 0.0), (0.0, 0.0)),
           layout.encode((0, 123, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
           serialize_message(JointState(name=["joint1", "joint2", "joint3"], position=[0.0] * 3,
                                        velocity=[0.0] * 3, effort=[0.0] * 3)),
           serialize_message(JointState(name=["jointA", "jointB"], position=[0.0] * 2,
                                        velocity=[0.0] * 2, effort=[0.0] * 2))]
    for raw in bad:
        with pytest.raises(m.RejectedMessage):
            read(raw)
    aread = m.RawArrayReader(m.TORQUE_COLUMNS)
    awrite = m.RawArrayWriter(m.TORQUE_COLUMNS)
    for raw in (awrite.fill(0.5, (1.0, 2.0)), awrite.fill(1, (math.inf, 2.0)),
                serialize_message(Float64MultiArray(data=[0.0, 1.0]))):
        with pytest.raises(m.RejectedMessage):
            aread(raw)
