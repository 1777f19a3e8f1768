"""A slave controller node written from docs/protocol.md alone (no ros_fdsmc import).

The slave's own PD on theta_d(t) = A sin(w t): tau = K_p (theta_d - theta) + K_d (dtheta_d -
dtheta), the arithmetic of the built-in ``pd`` controller, so a run with this node equals
``ros-fdsmc simulate --controller pd`` bit for bit. Run it beside the graph without its
controller, on the same ROS domain (README, "Try your own controller")::

    python launch_scripts/external_pd_controller.py --ros-args -p duration:=2.0
"""

import math
import sys

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension


class ExternalPD(Node):
    """Commands ``[k, tau1, tau2]`` on /slave/tau_cmd for k = 0..n, one per state pair k."""

    def __init__(self) -> None:
        super().__init__("controller")  # the name the graph waits for
        p = {n: self.declare_parameter(n, v).value for n, v in (
            ("duration", 20.0), ("control_period", 0.001), ("K_p", 4.0), ("K_d", 4.0),
            ("reference_amplitude", math.pi / 4), ("reference_omega", 0.5 * math.pi),
            ("qos_depth", 103), ("controller_name", "external_pd"))}  # depth: protocol.md
        self.p, self.h = p, p["control_period"]
        self.h_ns, self.n = round(self.h * 1e9), round(p["duration"] / self.h)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=p["qos_depth"],
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.inbox = {"master": {}, "slave": {}}
        self.expect = {"master": 0, "slave": 0}
        self.k, self.done = 0, False
        self.pub = self.create_publisher(Float64MultiArray, "/slave/tau_cmd", qos)
        for robot in self.inbox:
            self.create_subscription(JointState, f"/{robot}/joint_states",
                                     lambda m, r=robot: self.on_state(r, m), qos)
        self.msg = Float64MultiArray()
        self.msg.layout.dim = [MultiArrayDimension(label="k,tau1,tau2", size=3, stride=3)]

    def on_state(self, robot: str, msg: JointState) -> None:
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        k, off_grid = divmod(ns, self.h_ns)
        x = (*msg.position, *msg.velocity)  # (theta1, theta2, dtheta1, dtheta2)
        if off_grid or k != self.expect[robot] or len(x) != 4 or not all(map(math.isfinite, x)):
            self.get_logger().warning(f"rejected {robot} sample {k} (expected "
                                      f"{self.expect[robot]})", throttle_duration_sec=1.0)
            return  # and keep waiting for the expected one (docs/protocol.md)
        self.expect[robot] += 1
        self.inbox[robot][k] = x
        while self.k in self.inbox["master"] and self.k in self.inbox["slave"] and not self.done:
            k = self.k
            self.inbox["master"].pop(k)
            self.msg.data = [float(k), *self.law(k * self.h, self.inbox["slave"].pop(k))]
            self.pub.publish(self.msg)
            self.k += 1
            self.done = k == self.n  # the last command is that of sample n

    def law(self, t: float, x: tuple) -> tuple[float, float]:
        """PD on the slave's own state x = (theta1, theta2, dtheta1, dtheta2)."""
        A, w, kp, kd = (self.p[n] for n in ("reference_amplitude", "reference_omega",
                                            "K_p", "K_d"))
        qd, dqd = A * math.sin(w * t), A * w * math.cos(w * t)
        return kp * (qd - x[0]) + kd * (dqd - x[2]), kp * (qd - x[1]) + kd * (dqd - x[3])


def main() -> int:
    rclpy.init()
    node, executor = ExternalPD(), SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not node.done:
            executor.spin_once(timeout_sec=0.5)
        if node.done:  # wait until the relay and the recorder have every command
            node.pub.wait_for_all_acked(Duration(seconds=10.0))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0 if node.done else 130  # 130: interrupted before command n


if __name__ == "__main__":
    sys.exit(main())
