"""A hostile publisher for the flood tests: once ``/clock`` passes ``--after`` s it floods
``/slave/tau_cmd`` with ``--malformed`` length-2 arrays and ``--forged`` well-formed commands
of future samples (``[k_clock + --ahead + i, 1e3, -1e3]``), then waits until all are
acknowledged and exits 0.

Run as ``python tests/nodes/flood_injector.py --after 3 --malformed 2000 --forged 500`` on
the run's domain (``ROS_DOMAIN_ID``), DDS on loopback.
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--after", type=float, default=3.0)
    ap.add_argument("--malformed", type=int, default=2000)
    ap.add_argument("--forged", type=int, default=500)
    ap.add_argument("--ahead", type=int, default=300)
    ap.add_argument("--topic", default="/slave/tau_cmd")
    ap.add_argument("--timeout", type=float, default=120.0)
    a = ap.parse_args()
    rclpy.init()
    node = Node("flood")
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(Float64MultiArray, a.topic, qos)
    now = [-1.0]
    node.create_subscription(Clock, "/clock", lambda m: now.__setitem__(
        0, m.clock.sec + m.clock.nanosec * 1e-9), QoSProfile(depth=10))
    deadline = time.monotonic() + a.timeout
    while now[0] < a.after:
        if time.monotonic() > deadline:
            print("flood: /clock never reached the start time", file=sys.stderr)
            return 1
        rclpy.spin_once(node, timeout_sec=0.01)
    k = round(now[0] * 1000)
    for i in range(max(a.malformed, a.forged)):
        if i < a.malformed:
            pub.publish(Float64MultiArray(data=[float(k + i), 1.0]))
        if i < a.forged:
            pub.publish(Float64MultiArray(data=[float(k + a.ahead + i), 1e3, -1e3]))
    print(f"flood: {a.malformed} malformed and {a.forged} forged messages on {a.topic} from "
          f"t = {now[0]:.3f} s", file=sys.stderr)
    pub.wait_for_all_acked(Duration(seconds=10))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
