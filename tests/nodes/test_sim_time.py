"""A node of the user's, started with ``use_sim_time:=true``, is on the graph's time.

References: the graph's ``/clock`` carries ``t = k h`` (lockstep, docs/protocol.md) and ends at
``t = duration``; rclpy's ``TimeSource`` sets a sim-time node's clock to the last ``/clock``
received. So every clock reading of the node is a sample instant ``k h`` (exact nanoseconds,
``h = control_period`` = 1 ms in msgs_config/params/default.yaml) and, once this node's own
``/clock`` subscription has matched, one of the stamps it received; after the graph has ended
the clock reads ``duration``. (rclpy's TimeSource has its own reader, matched by discovery
independently of the test's: it may hear a stamp or two before the test's reader does.)
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import (  # noqa: E402
    QoSDurabilityPolicy,
    QoSHistoryPolicy,
    QoSProfile,
    QoSReliabilityPolicy,
)
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

#: Long enough (≈ 5 s of wall time at RTF 3) that discovery completes even when the first
#: initial announcements are missed: the next come a Fast DDS announcement period (3 s) later.
DURATION = 15.0
#: The graph's sample period (``control_period`` in default.yaml), ns.
H_NS = 1_000_000


def test_user_node_on_sim_time_follows_the_graph_clock(domain_id):
    """A plain rclpy node with use_sim_time:=true beside a 15 s graph: its clock readings (taken
    on every slave sample it gets) are graph /clock stamps, and after the run it reads 15 s
    exactly (the graph does not wait for this node: it misses the first samples, up to about
    1 s under load, while discovery matches it)."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node("my_sim_time_node", context=context, parameter_overrides=[
        Parameter("use_sim_time", value=True)])
    stamps: set[int] = set()
    readings: list[int] = []
    qos = QoSProfile(depth=100, history=QoSHistoryPolicy.KEEP_ALL,
                     reliability=QoSReliabilityPolicy.RELIABLE,
                     durability=QoSDurabilityPolicy.VOLATILE)
    node.create_subscription(Clock, "/clock", lambda m: stamps.add(
        m.clock.sec * 10**9 + m.clock.nanosec), qos)
    node.create_subscription(JointState, "/slave/joint_states",
                             lambda _m: readings.append(node.get_clock().now().nanoseconds), qos)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        time.sleep(2.0)  # discovery before the graph starts
        out = subprocess.run([sys.executable, "-m", "ros_fdsmc", "run", "--duration",
                              str(DURATION), "--no-bag", "--quiet", "--domain-id",
                              str(domain_id)], capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        time.sleep(1.0)
        final = node.get_clock().now().nanoseconds
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        thread.join(timeout=5)
    assert final == round(DURATION * 1e9) == max(stamps)
    assert readings, "no slave sample seen"
    # each reading is the last /clock received: a sample instant k h (or 0 before the first),
    # and a stamp this node's reader got once that reader had matched
    assert all(r % H_NS == 0 and 0 <= r <= final for r in readings)
    assert {r for r in readings if r >= min(stamps)} <= stamps
    assert readings == sorted(readings)
