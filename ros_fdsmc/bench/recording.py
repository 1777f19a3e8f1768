"""Speed of the recorder node and of ``ros-fdsmc play`` (ROS 2 graph on loopback).

``record_msgs_per_s``: a publisher in this process sends a stream of JointState,
Float64MultiArray and Clock messages (one of each per sample) as fast as it can while keeping
at most ``WINDOW`` messages ahead of what ``/recorder/progress`` says is written; the recorder
runs as a subprocess (``python -m ros_fdsmc.nodes.recorder``). Figure: messages written / wall
seconds from the first publish to the last progress, only if none was lost (else 0).

``play_msgs_per_s``: ``ros-fdsmc play --rate 0`` of such a bag into a recorder subprocess;
figure: messages / wall seconds between the first and the last message the recorder reports
on ``/recorder/progress`` (end to end: player, DDS and recorder; start-up excluded). A run that
loses messages times out instead of giving a figure.

``graph_rtf_recording``: the run of ``graph_rtf`` (``ros_fdsmc.bench.graph``: 10 s
sync-nominal, same controller, timed by the clock node) with the recorder taking part
(``GraphOptions.bag``): the launcher fails the run unless the bag holds every published
message. Target: at least 0.7 x ``graph_rtf``.

The helpers :func:`sample_stream`, :class:`StreamPublisher` and :func:`start_recorder` are
also what ``tests/nodes`` use.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from statistics import median
from typing import Any

#: Control period of the sample streams, ns.
H_NS = 1_000_000
#: Topics of the sample stream and their types.
STREAM_TOPICS = (
    ("/js", "sensor_msgs/msg/JointState"),
    ("/torque", "std_msgs/msg/Float64MultiArray"),
    ("/clock", "rosgraph_msgs/msg/Clock"),
)
#: Recorder parameters that stamp the stream as documented (``index`` policy for /torque).
STREAM_STAMP_POLICY = (f"/torque=index:{H_NS}",)
#: Messages the benchmark publisher keeps in flight at most.
WINDOW = 300
N_SAMPLES = 2000


def bench_env(domain_id: int) -> dict[str, str]:
    """Environment of a child process: loopback discovery, the given domain."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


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


def recorder_command(bag: Path, extra: Sequence[str] = ()) -> list[str]:
    """Command line of a recorder subprocess recording :data:`STREAM_TOPICS` into ``bag``."""
    topics = "[" + ",".join(f"'{n}:{t}'" for n, t in STREAM_TOPICS) + "]"
    policy = "[" + ",".join(f"'{p}'" for p in STREAM_STAMP_POLICY) + "]"
    return [sys.executable, "-m", "ros_fdsmc.nodes.recorder", "--ros-args",
            "-p", f"bag:={bag}", "-p", f"topics:={topics}", "-p", f"stamp_policy:={policy}",
            "-p", "use_sim_time:=true", *extra]


def start_recorder(bag: Path, domain_id: int, extra: Sequence[str] = ()) -> subprocess.Popen:
    """Start a recorder subprocess (stderr to a pipe)."""
    return subprocess.Popen(recorder_command(bag, extra), env=bench_env(domain_id),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


class StreamPublisher:
    """A node publishing raw sample streams with a window bounded by ``/recorder/progress``.

    Parameters
    ----------
    context : rclpy Context
        An initialised context (its own domain).
    """

    def __init__(self, context: Any) -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSProfile
        from std_msgs.msg import Float64MultiArray

        from ros_fdsmc.nodes.messages import import_message
        from ros_fdsmc.nodes.recorder_params import PROGRESS_TOPIC

        self.node = Node("stream_publisher", context=context)
        qos = QoSProfile(depth=1000)
        self.pubs = {n: self.node.create_publisher(import_message(t), n, qos)
                     for n, t in STREAM_TOPICS}
        self.recorded = 0
        self.progress_seen = False
        self.node.create_subscription(Float64MultiArray, PROGRESS_TOPIC, self._on_progress, 10)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def _on_progress(self, msg: Any) -> None:
        self.progress_seen = True
        self.recorded = max(self.recorded, int(sum(msg.data[1::2])))

    def wait_matched(self, timeout: float = 15.0) -> None:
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

    def wait_recorded(self, n: int, timeout: float = 15.0) -> None:
        """Spin until ``/recorder/progress`` reports ``n`` messages; raises TimeoutError."""
        deadline = time.monotonic() + timeout
        while self.recorded < n:
            if time.monotonic() > deadline:
                raise TimeoutError(f"recorder reports {self.recorded} of {n} messages")
            self.executor.spin_once(timeout_sec=0.02)

    def publish(self, stream: Sequence[tuple[str, int, bytes]], window: int = WINDOW,
                timeout: float = 15.0) -> None:
        """Publish ``stream`` raw, never more than ``window`` ahead of the recorder."""
        sent0 = self.recorded
        for i, (topic, _t, raw) in enumerate(stream):
            if i - (self.recorded - sent0) >= window:
                self.wait_recorded(sent0 + i - window // 2, timeout)
            self.pubs[topic].publish(raw)

    def destroy(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def _domain():
    """A held lock of a free ROS domain id (:func:`ros_fdsmc.launch.allocate_domain`)."""
    from ros_fdsmc.launch import allocate_domain

    return allocate_domain()


def _record_once(tmp: Path, k: int, stream: list[tuple[str, int, bytes]]) -> float:
    import rclpy
    from rclpy.context import Context

    from ros_fdsmc.bag.reader import info

    lock = _domain()
    dom = lock.domain_id
    bag = tmp / f"rec{k}"
    proc = start_recorder(bag, dom)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=dom)
    pub = StreamPublisher(ctx)
    try:
        pub.wait_matched()
        t0 = time.perf_counter()
        pub.publish(stream)
        pub.wait_recorded(len(stream))
        elapsed = time.perf_counter() - t0
    finally:
        pub.destroy()
        rclpy.shutdown(context=ctx)
        proc.terminate()
        proc.wait(20)
        lock.release()
    n = info(bag).message_count
    return len(stream) / elapsed if n == len(stream) else 0.0


def record_msgs_per_s(repeats: int) -> float:
    """Messages per second the recorder subprocess writes without loss (median)."""
    stream = sample_stream(N_SAMPLES)
    with tempfile.TemporaryDirectory() as tmp:
        return median(_record_once(Path(tmp), k, stream) for k in range(repeats))


def _play_once(tmp: Path, k: int, source: Path, n: int) -> float:
    import rclpy
    from rclpy.context import Context

    lock = _domain()
    dom = lock.domain_id
    rec = start_recorder(tmp / f"play{k}", dom)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=dom)
    watcher = StreamPublisher(ctx)  # only its /recorder/progress subscription is used
    play = None
    try:
        watcher.wait_recorded(0)
        play = subprocess.Popen(
            [sys.executable, "-m", "ros_fdsmc", "play", str(source), "--rate", "0", "--quiet"],
            env=bench_env(dom), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        watcher.wait_recorded(1, timeout=30)
        t0, n0 = time.perf_counter(), watcher.recorded
        watcher.wait_recorded(n, timeout=60)
        elapsed = time.perf_counter() - t0
    finally:
        watcher.destroy()
        rclpy.shutdown(context=ctx)
        if play is not None:
            play.wait(60)
        rec.terminate()
        rec.wait(20)
        lock.release()
    return (n - n0) / elapsed


def play_msgs_per_s(repeats: int) -> float:
    """Messages per second ``ros-fdsmc play --rate 0`` publishes into a recorder (median)."""
    import rclpy
    from rclpy.context import Context

    stream = sample_stream(N_SAMPLES)
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        lock = _domain()
        dom = lock.domain_id
        source = tmp / "source"
        proc = start_recorder(source, dom)
        ctx = Context()
        rclpy.init(context=ctx, domain_id=dom)
        pub = StreamPublisher(ctx)
        try:
            pub.wait_matched()
            pub.publish(stream)
            pub.wait_recorded(len(stream))
        finally:
            pub.destroy()
            rclpy.shutdown(context=ctx)
            proc.terminate()
            proc.wait(20)
            lock.release()
        return median(_play_once(tmp, k, source, len(stream)) for k in range(repeats))


def graph_rtf_recording(repeats: int) -> float:
    """Median real-time factor of the ``graph_rtf`` run (default composition), recorded into
    a bag (target >= 3)."""
    from ros_fdsmc.bench.graph import measure

    return median(measure(bag=True)["rtf"] for _ in range(max(1, repeats)))


FIGURES = {
    "record_msgs_per_s": record_msgs_per_s,
    "play_msgs_per_s": play_msgs_per_s,
    "graph_rtf_recording": graph_rtf_recording,
}
