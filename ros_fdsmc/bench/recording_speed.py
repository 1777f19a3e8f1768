"""Speed of the recorder node and of ``ros-fdsmc play`` (ROS 2 graph on loopback).

``record_msgs_per_s``: a publisher in this process sends a stream of JointState,
Float64MultiArray and Clock messages (one of each per sample, :data:`N_SAMPLES` samples) as
fast as it can while keeping at most ``WINDOW`` messages ahead of what ``/recorder/progress``
says is written; the recorder runs as a subprocess (``python -m ros_fdsmc.nodes.recorder``).
Figure: messages written / wall seconds from the first publish to the last progress, only if
none was lost (else 0).

``play_msgs_per_s`` and ``play_rtf``: ``ros-fdsmc play`` of a 20 s graph bag (made once per
bench run) into :class:`~ros_fdsmc.nodes.stream_clients.PlayClient`, a plain rclpy client
subscribed to two topics only (KEEP_ALL): at ``--rate 0``, messages per second of
publishing, only if the client got every message of its topics; at ``--rate 1``, bag seconds
per second of publishing, only if the client's ``/clock`` kept wall time to 1 %. Timeouts
scale with the bag's length.

``graph_rtf_recording``: the run of ``graph_rtf`` (``ros_fdsmc.bench.graph``: 10 s
sync-nominal, same controller, timed by the clock node) with the recorder taking part
(``GraphOptions.bag``): the launcher fails the run unless the bag holds every published
message. Target: >= 3. ``graph_rtf_recording_in_container``: the same
with ``--recorder-in-container`` (the recorder on the ``all`` container's executor).

The rclpy side (the sample stream, :class:`~ros_fdsmc.nodes.stream_clients.StreamPublisher`,
:class:`~ros_fdsmc.nodes.stream_clients.PlayClient`) is :mod:`ros_fdsmc.nodes.stream_clients`;
:func:`start_recorder` and :func:`bench_env` are also what ``tests/nodes`` use.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from statistics import median
from typing import Any

from ros_fdsmc.nodes.stream_clients import H_NS, STREAM_TOPICS, sample_stream
from ros_fdsmc.protocol.dds_profile import dds_defaults

#: Recorder parameters that stamp the stream as documented (``index`` policy for /torque).
STREAM_STAMP_POLICY = (f"/torque=index:{H_NS}",)
#: Samples of the ``record_msgs_per_s`` stream: 30,000 messages, ~0.6 s of sustained writing
#: (a 6,000-message stream took ~0.1 s and scattered by ±25 % with the machine's noise).
N_SAMPLES = 10_000


def bench_env(domain_id: int) -> dict[str, str]:
    """Environment of a child process: loopback discovery, the given domain, the project's
    Fast DDS profile (:func:`~ros_fdsmc.protocol.dds_profile.dds_defaults`)."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    return dict(dds_defaults(env))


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


def _domain():
    """A held lock of a free ROS domain id (:func:`ros_fdsmc.launch.allocate_domain`)."""
    from ros_fdsmc.launch import allocate_domain

    return allocate_domain()


def _record_once(tmp: Path, k: int, stream: list[tuple[str, int, bytes]]) -> float:
    from ros_fdsmc.bag.reader import info
    from ros_fdsmc.nodes.stream_clients import time_stream_publish

    dds_defaults()  # this process's participant too: before its first rclpy.init
    lock = _domain()
    dom = lock.domain_id
    bag = tmp / f"rec{k}"
    proc = start_recorder(bag, dom)
    try:
        elapsed = time_stream_publish(dom, stream)
    finally:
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


def play_into_client(bag: Path, rate: float, topics: dict[str, str], depth: int = 0,
                     extra: Sequence[str] = ()) -> tuple[Any, subprocess.CompletedProcess]:
    """Play ``bag`` (defaults but ``--rate``) into a
    :class:`~ros_fdsmc.nodes.stream_clients.PlayClient` on a fresh domain; the timeout scales
    with the bag's length and message count."""
    from ros_fdsmc.bag.reader import info
    from ros_fdsmc.nodes.stream_clients import client_during

    summary = info(bag)
    bag_s = summary.duration_s or 0.0
    timeout = 30.0 + bag_s * 3.0 / max(rate, 1.0) + summary.message_count / 2000
    dds_defaults()
    lock = _domain()
    try:
        def start() -> subprocess.Popen:
            return subprocess.Popen([sys.executable, "-m", "ros_fdsmc", "play", str(bag),
                                     "--rate", repr(float(rate)), "--quiet", *extra],
                                    env=bench_env(lock.domain_id), stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)

        return client_during(lock.domain_id, topics, depth, start, timeout)
    finally:
        lock.release()


FIGURES = {
    "record_msgs_per_s": record_msgs_per_s,
    "play_msgs_per_s": play_msgs_per_s,
    "play_rtf": play_rtf,
    "graph_rtf_recording": graph_rtf_recording,
    "graph_rtf_recording_in_container": graph_rtf_recording_in_container,
}
