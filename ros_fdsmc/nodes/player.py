"""Replay a bag into the graph: raw CDR bytes republished, ``/clock`` driven by the stamps.

:class:`Player` loads the selected messages of a bag (:func:`ros_fdsmc.bag.reader.read_raw`),
creates one publisher per topic on the QoS the bag recorded, and :meth:`Player.play` publishes
the serialized bytes as they are (``Publisher.publish(bytes)``), in stamp order:

- pacing: message ``k`` leaves at wall time ``t0 + (stamp_k - stamp_first) / rate``, ``t0``
  one monotonic start time (no sleep per message: a message already due is published at
  once, so a slow publish never accumulates drift); wall time is used for pacing only.
  ``rate=0`` publishes as fast as possible;
- ``/clock``: unless the bag's own ``/clock`` is played, a ``rosgraph_msgs/Clock`` holding the
  stamp is published before the first message of every new stamp;
- no loss: :meth:`Player.wait_for_graph` (the default of ``ros-fdsmc play``) waits until
  the subscribers that exist in the graph are matched, :meth:`Player.wait_for_subscribers`
  (``--wait-subscribers N``) for N matched subscriptions on every topic;
  publishers are KEEP_ALL and RELIABLE (unless the bag recorded best effort), and
  :meth:`Player.play` ends by waiting until every subscriber has acknowledged everything
  (``wait_for_all_acked``). Per-batch acknowledgement waits (``ack_every``, off by default)
  cost about 0.3 s each with Fast DDS's heartbeat timing. A subscriber whose own KEEP_LAST
  queue is shorter than its backlog can still drop messages; the recorder subscribes KEEP_ALL.

QoS: reliability and durability are those of the first offered profile the bag recorded for
the topic (reliable and volatile if none); the history is KEEP_ALL.
"""

from __future__ import annotations

import sys
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from ros_fdsmc.bag.reader import BagRecoveryWarning, info, read_raw
from ros_fdsmc.errors import GraphError, ParameterError
from ros_fdsmc.nodes.messages import import_message

CLOCK_TOPIC = "/clock"
#: Seconds the subscriber counts must stay unchanged before playing starts (discovery of a
#: process's subscriptions arrives within a few ms of each other on loopback).
SETTLE_S = 0.3


def _qos_for(profiles: list[dict[str, Any]], window: int) -> QoSProfile:
    first = profiles[0] if profiles and "unparsed" not in profiles[0] else {}
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=max(int(first.get("depth", 0)), window))
    qos.reliability = (
        ReliabilityPolicy.BEST_EFFORT
        if first.get("reliability") == "best_effort"
        else ReliabilityPolicy.RELIABLE
    )
    qos.durability = (
        DurabilityPolicy.TRANSIENT_LOCAL
        if first.get("durability") == "transient_local"
        else DurabilityPolicy.VOLATILE
    )
    return qos


class Player(Node):
    """Republish the messages of a bag.

    Parameters
    ----------
    bag : str or Path
        The bag to play.
    rate : float
        Playback speed relative to the recorded sim time; 0 = as fast as possible.
    topics : sequence of str, optional
        Only these topics (default: every topic except ``/run_config``).
    start_offset : float
        Skip the first ``start_offset`` seconds of the bag (from its first stamp), s.
    window : int
        Messages published between two waits for acknowledgement (>= 1).
    skip_corrupt : bool
        Read only the chunks that pass their CRC (``play --allow-corrupt``).
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context=`` ...).

    Raises
    ------
    BagError
        Not a bag, corrupt or truncated beyond recovery, or a topic in ``topics`` it lacks.
    ParameterError
        ``rate < 0``, ``start_offset < 0`` or ``window < 1``.
    """

    def __init__(
        self,
        bag: str | Path,
        *,
        rate: float = 1.0,
        topics: Sequence[str] | None = None,
        start_offset: float = 0.0,
        window: int = 100,
        node_name: str = "player",
        skip_corrupt: bool = False,
        **kwargs: Any,
    ) -> None:
        if not rate >= 0:
            raise ParameterError(f"`rate` = {rate!r}; allowed: >= 0 (0 = as fast as possible)")
        if not start_offset >= 0:
            raise ParameterError(f"`start_offset` = {start_offset!r} s; allowed: >= 0")
        if not (isinstance(window, int) and window >= 1):
            raise ParameterError(f"`window` = {window!r}; allowed: integer >= 1")
        summary = info(bag)
        self.warnings = list(summary.warnings)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BagRecoveryWarning)
            rows = list(read_raw(bag, topics, skip_corrupt=skip_corrupt))
        if topics is None:
            rows = [r for r in rows if r[0] != "/run_config"]
        if rows and start_offset > 0:
            first = rows[0][2]
            rows = [r for r in rows if r[2] >= first + round(start_offset * 1e9)]
        super().__init__(node_name, **kwargs)
        self.rate = float(rate)
        self.window = window
        #: Messages between two waits for acknowledgement (0: only at the end).
        self.ack_every = 0
        #: ``(topic, stamp_ns, raw)`` in stamp order.
        self.messages: list[tuple[str, int, bytes]] = [(t, s, raw) for t, _m, s, raw in rows]
        types = {t: m for t, m, _s, _r in rows}
        qos = {t.name: t.qos for t in summary.topics}
        self.publishers_by_topic: dict[str, Any] = {}
        for topic, msgtype in sorted(types.items()):
            self.publishers_by_topic[topic] = self.create_publisher(
                import_message(msgtype), topic, _qos_for(qos.get(topic, []), window)
            )
        self._clock_pub = None
        if CLOCK_TOPIC not in types:
            self._clock_pub = self.create_publisher(
                Clock, CLOCK_TOPIC, QoSProfile(depth=max(window, 10))
            )
        self.published = 0
        #: Wall seconds :meth:`play` took, first publish to last acknowledgement.
        self.elapsed = 0.0
        #: Wall seconds from the first to the last publish, and the bag seconds they span.
        self.publish_s = self.bag_s = 0.0

    def wait_for_subscribers(self, count: int, timeout: float) -> None:
        """Wait until every topic has ``count`` matched subscriptions (wall ``timeout`` s).

        Raises
        ------
        GraphError
            Some topic has fewer subscribers when the timeout expires.
        """
        deadline = time.monotonic() + timeout
        while True:
            short = [t for t, p in self.publishers_by_topic.items()
                     if p.get_subscription_count() < count]
            if not short:
                return
            if time.monotonic() > deadline:
                raise GraphError(
                    f"no {count} subscriber(s) within {timeout:g} s on {', '.join(short)}"
                )
            time.sleep(0.01)

    def _match_state(self) -> tuple[tuple[int, int], ...]:
        """Per topic, (subscriptions the graph knows of, subscriptions matched to us)."""
        return tuple((self.count_subscribers(t), p.get_subscription_count())
                     for t, p in self.publishers_by_topic.items())

    def wait_for_graph(self, timeout: float, settle: float = SETTLE_S) -> list[str]:
        """Wait until the subscribers that exist in the graph (at least one, on any of the
        bag's topics) are all matched, and the counts have not changed for ``settle`` s.

        Returns the topics whose subscribers never matched (e.g. an incompatible QoS) when
        ``timeout`` expires with at least one matched subscriber; raises
        :class:`GraphError` when there is no subscriber at all by then.
        """
        start = time.monotonic()
        deadline = start + timeout
        state, since = self._match_state(), start
        while True:
            now = time.monotonic()
            anyone = any(m > 0 for _, m in state)
            settled = now - since >= settle
            if anyone and settled and all(m >= g for g, m in state):
                return []
            if now > deadline:
                if not anyone:
                    raise GraphError(f"no subscriber within {timeout:g} s on any of "
                                     f"{', '.join(self.publishers_by_topic)}")
                return [t for (g, m), t in zip(state, self.publishers_by_topic, strict=True)
                        if m < g]
            time.sleep(0.01)  # discovery polling under a deadline
            new = self._match_state()
            if new != state:
                state, since = new, time.monotonic()

    def _wait_acked(self) -> None:
        for pub in self.publishers_by_topic.values():
            if not pub.wait_for_all_acked(Duration(seconds=30)):
                raise GraphError(f"subscribers of {pub.topic_name} did not acknowledge in 30 s")

    def play(
        self,
        stop: Callable[[], bool] = lambda: False,
        progress: Callable[[int, int, float], None] | None = None,
    ) -> int:
        """Publish every loaded message; returns how many were published.

        Parameters
        ----------
        stop : callable
            Polled between messages; playing ends when it returns true.
        progress : callable, optional
            Called about once per wall second with (published, total, bag time in s).
        """
        if not self.messages:
            return 0
        pubs = self.publishers_by_topic
        clock_msg = Clock()
        stamp0 = self.messages[0][1]
        wall0 = time.monotonic()
        next_report = wall0 + 1.0
        last_clock = -1
        since_ack = 0
        n = 0
        now = wall0
        for topic, stamp, raw in self.messages:
            if self.rate > 0:
                due = wall0 + (stamp - stamp0) * 1e-9 / self.rate
                if due > now:  # ahead of schedule: sleep up to the next due time
                    now = time.monotonic()
                    while due > now and not stop():
                        time.sleep(min(due - now, 0.05))
                        now = time.monotonic()
            if self._clock_pub is not None and stamp != last_clock:
                clock_msg.clock.sec, clock_msg.clock.nanosec = divmod(stamp, 1_000_000_000)
                self._clock_pub.publish(clock_msg)
                last_clock = stamp
            pubs[topic].publish(raw)
            n += 1
            since_ack += 1
            if self.ack_every and since_ack >= self.ack_every:
                self._wait_acked()
                since_ack = 0
            if n % 256 == 0:
                if stop():
                    break
                now = time.monotonic()
                if progress is not None and now >= next_report:
                    progress(n, len(self.messages), (stamp - stamp0) * 1e-9)
                    next_report = now + 1.0
        self.publish_s = time.monotonic() - wall0
        self.bag_s = (self.messages[n - 1][1] - stamp0) * 1e-9 if n else 0.0
        self._wait_acked()
        self.published = n
        self.elapsed = time.monotonic() - wall0
        return n


def print_progress(published: int, total: int, bag_time: float) -> None:
    """The progress line of ``ros-fdsmc play`` (stderr)."""
    print(f"play: {published}/{total} messages, bag time {bag_time:.3f} s", file=sys.stderr)


def play_session(bag: str, *, rate: float, topics: Sequence[str] | None, start_offset: float,
                 window: int, skip_corrupt: bool, wait_subscribers: int | None,
                 wait_timeout: float, quiet: bool, prog: str = "ros-fdsmc play") -> int:
    """Play ``bag`` with a :class:`Player` in its own rclpy session; returns the exit status
    (130 after SIGINT/SIGTERM, 0 otherwise).

    ``wait_subscribers``: ``None`` waits for the graph (a warning per topic whose subscriber
    never matched), ``N > 0`` for N subscribers, 0 not at all. Warnings and the summary line
    go to stderr prefixed with ``prog``; the process's SIGINT/SIGTERM handlers are restored.
    """
    import signal

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ros_fdsmc.nodes.spin import StopFlag

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag()
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    player = None
    try:
        player = Player(bag, rate=rate, topics=topics, start_offset=start_offset,
                        window=window, skip_corrupt=skip_corrupt)
        stop.install()
        for note in player.warnings:
            print(f"{prog}: warning: {note}", file=sys.stderr)
        if wait_subscribers is None:
            for topic in player.wait_for_graph(wait_timeout):
                print(f"{prog}: warning: a subscriber of {topic} never matched "
                      "(incompatible QoS?)", file=sys.stderr)
        elif wait_subscribers:
            player.wait_for_subscribers(wait_subscribers, wait_timeout)
        n = player.play(stop=lambda: bool(stop), progress=None if quiet else print_progress)
        print(f"play: {n}/{len(player.messages)} messages published in {player.elapsed:.6f} s "
              f"({player.bag_s:.6f} bag s in {player.publish_s:.6f} s of publishing)",
              file=sys.stderr)
    finally:
        if player is not None:
            player.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in saved.items():
            signal.signal(sig, handler)
    return 130 if stop else 0
