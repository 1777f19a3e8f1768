"""Speed of the recorder node and of ``ros-fdsmc play`` (ROS 2 graph on loopback).

``record_msgs_per_s``: a publisher in this process sends a stream of JointState,
Float64MultiArray and Clock messages (one of each per sample, :data:`N_SAMPLES` samples) as
fast as it can while keeping at most ``WINDOW`` messages ahead of what ``/recorder/progress``
says is written; the recorder runs as a subprocess (``python -m ros_fdsmc.nodes.recorder``).
Figure: messages written / wall seconds from the first publish to the last progress, only if
none was lost (else 0).

``play_msgs_per_s`` and ``play_rtf``: ``ros-fdsmc play`` of a 20 s graph bag (made once per
bench run) into :class:`PlayClient`, a plain rclpy client subscribed to two topics only
(KEEP_ALL): at ``--rate 0``, messages per second of publishing, only if the client got every
message of its topics; at ``--rate 1``, bag seconds per second of publishing, only if the
client's ``/clock`` kept wall time to 1 %. Timeouts scale with the bag's length.

``graph_rtf_recording``: the run of ``graph_rtf`` (``ros_fdsmc.bench.graph``: 10 s
sync-nominal, same controller, timed by the clock node) with the recorder taking part
(``GraphOptions.bag``): the launcher fails the run unless the bag holds every published
message. Target: >= 3. ``graph_rtf_recording_in_container``: the same
with ``--recorder-in-container`` (the recorder on the ``all`` container's executor).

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
from functools import lru_cache
from pathlib import Path
from statistics import median
from typing import Any

from ros_fdsmc.nodes.dds_profile import dds_defaults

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
#: Samples of the ``record_msgs_per_s`` stream: 30,000 messages, ~0.6 s of sustained writing
#: (a 6,000-message stream took ~0.1 s and scattered by ±25 % with the machine's noise).
N_SAMPLES = 10_000


def bench_env(domain_id: int) -> dict[str, str]:
    """Environment of a child process: loopback discovery, the given domain, the project's
    Fast DDS profile (:func:`~ros_fdsmc.nodes.dds_profile.dds_defaults`)."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    return dict(dds_defaults(env))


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
        from ros_fdsmc.nodes.recorder_params import PROGRESS_TOPIC
        from ros_fdsmc.nodes.spin import make_executor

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


def _domain():
    """A held lock of a free ROS domain id (:func:`ros_fdsmc.launch.allocate_domain`)."""
    from ros_fdsmc.launch import allocate_domain

    return allocate_domain()


def _record_once(tmp: Path, k: int, stream: list[tuple[str, int, bytes]]) -> float:
    import rclpy
    from rclpy.context import Context

    from ros_fdsmc.bag.reader import info

    dds_defaults()  # this process's participant too: before its first rclpy.init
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


#: Simulated seconds of the graph bag that ``play_rtf`` and ``play_msgs_per_s`` play.
PLAY_BAG_S = 20.0
#: The two topics the play client subscribes to (a viewer of one robot and the sim time).
PLAY_TOPICS = {"/slave/joint_states": "sensor_msgs/msg/JointState",
               "/clock": "rosgraph_msgs/msg/Clock"}


@lru_cache(maxsize=1)
def graph_bag() -> Path:
    """A :data:`PLAY_BAG_S` s graph bag (default composition, FDSMC), made once per bench."""
    from ros_fdsmc.bench.graph import _controller
    from ros_fdsmc.launch import GraphOptions, run_graph

    path = Path(tempfile.mkdtemp(prefix="ros_fdsmc_playbag_")) / "bag"
    run_graph(GraphOptions(scenario="sync-nominal", controller=_controller(),
                           duration=PLAY_BAG_S, bag=str(path)))
    return path


def _play_report(stderr: str) -> tuple[int, float, float]:
    """``(published, bag s, publishing s)`` from ``ros-fdsmc play``'s summary line."""
    import re

    m = re.search(r"play: (\d+)/\d+ messages published in \S+ s \((\S+) bag s in (\S+) s",
                  stderr)
    if m is None:
        raise RuntimeError(f"no summary from ros-fdsmc play: {stderr[-300:]}")
    return int(m[1]), float(m[2]), float(m[3])


def play_rtf(repeats: int) -> float:
    """``--rate 1`` of the 20 s graph bag: median bag seconds per wall second of publishing
    (target >= 0.98); a run whose client's ``/clock`` pace is off by 1 % or more fails."""
    out = []
    for _ in range(max(1, repeats)):
        client, proc = play_into_client(graph_bag(), 1.0, PLAY_TOPICS)
        if proc.returncode != 0:
            raise RuntimeError(proc.stderr[-300:])
        _n, bag_s, pub_s = _play_report(proc.stderr)
        if abs(client.pace() - 1.0) >= 0.01:
            raise RuntimeError(f"/clock pace {client.pace():.4f} of wall time")
        out.append(bag_s / pub_s)
    return median(out)


def play_msgs_per_s(repeats: int) -> float:
    """``--rate 0`` of the 20 s graph bag into a KEEP_ALL client of two topics: median
    messages published per second of publishing (target >= 30,000); a run in which the
    client misses a message fails."""
    from ros_fdsmc.bag.reader import info

    want = {t.name: t.count for t in info(graph_bag()).topics if t.name in PLAY_TOPICS}
    out = []
    for _ in range(max(1, repeats)):
        client, proc = play_into_client(graph_bag(), 0.0, PLAY_TOPICS)
        n, _bag_s, pub_s = _play_report(proc.stderr)
        if proc.returncode != 0 or client.counts != want:
            raise RuntimeError(f"client got {client.counts} of {want}: {proc.stderr[-300:]}")
        out.append(n / pub_s)
    return median(out)


def graph_rtf_recording(repeats: int) -> float:
    """Median real-time factor of the ``graph_rtf`` run (default composition), recorded into
    a bag (target >= 3)."""
    from ros_fdsmc.bench.graph import measure

    return median(measure(bag=True)["rtf"] for _ in range(max(1, repeats)))


def graph_rtf_recording_in_container(repeats: int) -> float:
    """The same with ``--recorder-in-container`` (the recorder on the ``all`` container's
    executor; needs the default composition ``all``)."""
    from ros_fdsmc.bench.graph import measure

    return median(measure("all", bag=True, recorder_in_container=True)["rtf"]
                  for _ in range(max(1, repeats)))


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


def play_into_client(bag: Path, rate: float, topics: dict[str, str], depth: int = 0,
                     extra: Sequence[str] = ()) -> tuple[PlayClient, subprocess.CompletedProcess]:
    """Play ``bag`` (defaults but ``--rate``) into a :class:`PlayClient` on a fresh domain;
    the timeout scales with the bag's length and message count."""
    import rclpy
    from rclpy.context import Context

    from ros_fdsmc.bag.reader import info

    summary = info(bag)
    bag_s = summary.duration_s or 0.0
    timeout = 30.0 + bag_s * 3.0 / max(rate, 1.0) + summary.message_count / 2000
    dds_defaults()
    lock = _domain()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=lock.domain_id)
    client = PlayClient(ctx, topics, depth)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "ros_fdsmc", "play", str(bag), "--rate",
                                 repr(float(rate)), "--quiet", *extra],
                                env=bench_env(lock.domain_id), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        client.spin_while(proc, timeout)
        out, err = proc.communicate()
        return client, subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    finally:
        client.destroy()
        rclpy.shutdown(context=ctx)
        lock.release()


FIGURES = {
    "record_msgs_per_s": record_msgs_per_s,
    "play_msgs_per_s": play_msgs_per_s,
    "play_rtf": play_rtf,
    "graph_rtf_recording": graph_rtf_recording,
    "graph_rtf_recording_in_container": graph_rtf_recording_in_container,
}
