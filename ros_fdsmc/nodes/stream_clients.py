"""rclpy clients of the recorder and player benchmarks: a sample stream, its windowed
publisher and a subscriber of ``ros-fdsmc play``.

:func:`time_stream_publish` times one windowed publish of a stream into a running recorder;
:func:`client_during` runs a :class:`PlayClient` while a started process (``ros-fdsmc
play``) runs. Both own their rclpy context (a fresh one on the given domain). The benchmark
figures built on them are :mod:`ros_fdsmc.bench.recording_speed`; ``tests/nodes`` use the
same pieces.
"""

from __future__ import annotations

import subprocess
import time
from collections.abc import Callable, Sequence
from typing import Any

#: Control period of the sample streams, ns.
H_NS = 1_000_000
#: Topics of the sample stream and their types.
STREAM_TOPICS = (
    ("/js", "sensor_msgs/msg/JointState"),
    ("/torque", "std_msgs/msg/Float64MultiArray"),
    ("/clock", "rosgraph_msgs/msg/Clock"),
)
#: Messages the benchmark publisher keeps in flight at most.
WINDOW = 300


def sample_stream(n: int, h_ns: int = H_NS) -> list[tuple[str, int, bytes]]:
    """``n`` samples of the three stream topics as ``(topic, stamp_ns, raw_cdr)``.

    Sample ``k`` (stamp ``k h_ns``) gives a JointState with ``header.stamp = k h_ns``, a
    Float64MultiArray ``[k, tau1, tau2]`` and a Clock ``k h_ns``, serialised by rclpy.
    """
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    out: list[tuple[str, int, bytes]] = []
    for k in range(n):
        t = k * h_ns
        sec, nsec = divmod(t, 1_000_000_000)
        js = JointState(name=["joint1", "joint2"], position=[0.1 * k, -0.2],
                        velocity=[0.3, 0.4], effort=[1.0, 2.0 + k])
        js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
        tau = Float64MultiArray(data=[float(k), 0.5 * k, -0.25])
        tau.layout.dim = [MultiArrayDimension(label="k,tau1,tau2", size=3, stride=3)]
        clk = Clock()
        clk.clock.sec, clk.clock.nanosec = sec, nsec
        out.append(("/js", t, serialize_message(js)))
        out.append(("/torque", t, serialize_message(tau)))
        out.append(("/clock", t, serialize_message(clk)))
    return out


class StreamPublisher:
    """A node publishing raw sample streams with a window bounded by ``/recorder/progress``.

    It spins an ``EventsExecutor`` and waits for the recorder on a future that the progress
    callback completes: the harness costs the publishing process little more than its
    publishes, so the figure is the recorder's.

    Parameters
    ----------
    context : rclpy Context
        An initialised context (its own domain).
    """

    def __init__(self, context: Any) -> None:
        from rclpy.node import Node
        from rclpy.qos import QoSProfile
        from std_msgs.msg import Float64MultiArray

        from ros_fdsmc.nodes.messages import import_message
        from ros_fdsmc.nodes.spin import make_executor
        from ros_fdsmc.protocol.recorder_params import PROGRESS_TOPIC

        self.node = Node("stream_publisher", context=context)
        qos = QoSProfile(depth=1000)
        self.pubs = {n: self.node.create_publisher(import_message(t), n, qos)
                     for n, t in STREAM_TOPICS}
        self.recorded = 0
        self.progress_seen = False
        self._wanted: tuple[int, Any] | None = None  # (count, future) being waited for
        self.node.create_subscription(Float64MultiArray, PROGRESS_TOPIC, self._on_progress, 10)
        self.executor = make_executor("events", context)
        self.executor.add_node(self.node)

    def _on_progress(self, msg: Any) -> None:
        self.progress_seen = True
        self.recorded = max(self.recorded, int(sum(msg.data[1::2])))
        if self._wanted is not None and self.recorded >= self._wanted[0]:
            self._wanted[1].set_result(True)
            self._wanted = None

    def wait_matched(self, timeout: float = 60.0) -> None:
        """Wait until every stream publisher has a subscriber; raises TimeoutError.

        Also waits for the recorder's first ``/recorder/progress`` (its 1 Hz timer): a
        writer that has matched a reader is not enough, the reader must know the writer too,
        or a volatile reader drops the first samples.
        """
        deadline = time.monotonic() + timeout
        while not self.progress_seen or any(
            p.get_subscription_count() == 0 for p in self.pubs.values()
        ):
            if time.monotonic() > deadline:
                raise TimeoutError("the recorder did not subscribe in time")
            self.executor.spin_once(timeout_sec=0.02)

    def wait_recorded(self, n: int, timeout: float | None = None) -> None:
        """Spin until ``/recorder/progress`` reports ``n`` messages; raises TimeoutError after
        ``timeout`` s (default: 15 s plus 1 s per 2,000 messages still to come)."""
        from rclpy.task import Future

        if self.recorded >= n:
            return
        if timeout is None:
            timeout = 15.0 + max(0, n - self.recorded) / 2000
        done = Future()
        self._wanted = (n, done)
        deadline = time.monotonic() + timeout
        while not done.done() and time.monotonic() < deadline:
            self.executor.spin_until_future_complete(
                done, timeout_sec=min(1.0, max(deadline - time.monotonic(), 0.0)))
        if not done.done():
            self._wanted = None
            raise TimeoutError(f"recorder reports {self.recorded} of {n} messages")

    def publish(self, stream: Sequence[tuple[str, int, bytes]], window: int = WINDOW,
                timeout: float | None = None) -> None:
        """Publish ``stream`` raw, never more than ``window`` ahead of the recorder."""
        sent0 = self.recorded
        pubs = {name: p.publish for name, p in self.pubs.items()}
        for i, (topic, _t, raw) in enumerate(stream):
            if i - (self.recorded - sent0) >= window:
                self.wait_recorded(sent0 + i - window // 2, timeout)
            pubs[topic](raw)

    def destroy(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


class PlayClient:
    """A plain rclpy client of ``ros-fdsmc play``: subscribed to ``topics`` only, RELIABLE,
    KEEP_ALL (``depth=0``) or KEEP_LAST(``depth``); it notes each message's wall arrival and,
    for ``/clock``, the stamp (to measure the player's pace).
    """

    def __init__(self, context: Any, topics: dict[str, str], depth: int = 0) -> None:
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        from ros_fdsmc.nodes.messages import import_message
        from ros_fdsmc.nodes.spin import make_executor

        self.node = Node("play_client", context=context)
        qos = (QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1) if depth == 0
               else QoSProfile(depth=depth))
        qos.reliability = ReliabilityPolicy.RELIABLE
        self.counts = dict.fromkeys(topics, 0)
        #: ``(wall monotonic s, /clock stamp ns)`` of every ``/clock`` received.
        self.clock: list[tuple[float, int]] = []
        for name, msgtype in topics.items():
            self.node.create_subscription(import_message(msgtype), name,
                                          lambda raw, n=name: self._on(n, raw), qos, raw=True)
        self.executor = make_executor("events", context)
        self.executor.add_node(self.node)

    def _on(self, name: str, raw: bytes) -> None:
        self.counts[name] += 1
        if name == "/clock":
            from ros_fdsmc.bag.stamps import stamp_from_header

            self.clock.append((time.monotonic(), stamp_from_header(raw)))

    def spin_while(self, proc: subprocess.Popen, timeout: float) -> None:
        """Spin until ``proc`` has exited (and a little after); TimeoutError after ``timeout``."""
        deadline = time.monotonic() + timeout
        while proc.poll() is None:
            if time.monotonic() > deadline:
                proc.kill()
                raise TimeoutError(f"ros-fdsmc play did not finish within {timeout:g} s")
            self.executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def pace(self) -> float:
        """Bag seconds of ``/clock`` per wall second between the first and last received."""
        (w0, c0), (w1, c1) = self.clock[0], self.clock[-1]
        return (c1 - c0) * 1e-9 / (w1 - w0)

    def destroy(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def time_stream_publish(domain_id: int, stream: Sequence[tuple[str, int, bytes]]) -> float:
    """Wall seconds from the first publish of ``stream`` (windowed, :class:`StreamPublisher`)
    until ``/recorder/progress`` reports all of it; a fresh rclpy context on ``domain_id``."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    pub = StreamPublisher(ctx)
    try:
        pub.wait_matched()
        t0 = time.perf_counter()
        pub.publish(stream)
        pub.wait_recorded(len(stream))
        return time.perf_counter() - t0
    finally:
        pub.destroy()
        rclpy.shutdown(context=ctx)


def client_during(domain_id: int, topics: dict[str, str], depth: int,
                  start: Callable[[], subprocess.Popen],
                  timeout: float) -> tuple[PlayClient, subprocess.CompletedProcess]:
    """A :class:`PlayClient` of ``topics`` on a fresh context of ``domain_id``, spinning while
    the process ``start()`` returns runs (TimeoutError after ``timeout`` s); the client and
    the finished process."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    client = PlayClient(ctx, topics, depth)
    try:
        proc = start()
        client.spin_while(proc, timeout)
        out, err = proc.communicate()
        return client, subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    finally:
        client.destroy()
        rclpy.shutdown(context=ctx)
