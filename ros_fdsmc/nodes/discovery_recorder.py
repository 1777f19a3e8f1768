"""Record any running ROS 2 graph: the node behind ``ros-fdsmc record``.

:class:`DiscoveryRecorder` is the graph's :class:`~ros_fdsmc.nodes.recorder.Recorder` (raw CDR
bytes into a rosbag2 MCAP bag through :class:`~ros_fdsmc.bag.writer.BagWriter`) in discovery
mode, for graphs the launcher did not start:

- topics: every discovered topic (``--all``; new ones are added as they appear, every
  ``discovery_period`` s), or only the named ones (subscribed as soon as a publisher of them
  is seen, whatever its type);
- QoS: the subscription follows the publishers (reliable if all are, transient local if all
  are), KEEP_ALL; the bag stores the publishers' offered profiles;
- stamps: ``auto`` (``header.stamp`` / ``clock`` of types that start with a Header or a Time,
  the receive time otherwise, :mod:`ros_fdsmc.bag.stamps`);
- no acknowledgement topic (nothing throttles on it);
- counts per topic: *received* (callbacks), *written* (in the bag) and *lost* (the DDS
  ``message_lost`` event, which Fast DDS raises for samples a reader never got).
  :meth:`DiscoveryRecorder.lost_any` is what makes ``ros-fdsmc record`` exit 1.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from rclpy.event_handler import SubscriptionEventCallbacks

from ros_fdsmc.nodes.recorder import Recorder
from ros_fdsmc.protocol.recorder_params import DEFAULT_EXCLUDE

#: Node name of ``ros-fdsmc record`` (hidden: a leading underscore).
NODE_NAME = "_fdsmc_record"


class DiscoveryRecorder(Recorder):
    """A discovering recorder with received / written / lost counts per topic.

    Parameters
    ----------
    bag : str
        Bag directory to create.
    topics : iterable of str, optional
        Record only these topic names (``None``: every topic but :data:`DEFAULT_EXCLUDE`).
    force : bool
        Overwrite an existing bag.
    compression : {'', 'zstd'}
        MCAP chunk compression.
    discovery_period : float
        Wall seconds between two scans of the graph for new topics.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context=``, ...).
    """

    def __init__(self, bag: str, topics: Iterable[str] | None = None, *, force: bool = False,
                 compression: str = "", discovery_period: float = 0.2, **kwargs: Any) -> None:
        from rclpy.parameter import Parameter

        self.include = set(topics) if topics else None
        #: Per topic: messages delivered to the callback.
        self.received: dict[str, int] = {}
        #: Per topic: messages DDS reported lost (``message_lost`` events, total count).
        self.lost: dict[str, int] = {}
        overrides = [Parameter("bag", value=bag), Parameter("force", value=bool(force)),
                     Parameter("compression", value=compression),
                     Parameter("ack_topic", value=""),
                     Parameter("discovery_period", value=float(discovery_period)),
                     Parameter("exclude", value=list(DEFAULT_EXCLUDE))]
        super().__init__(NODE_NAME, parameter_overrides=overrides, **kwargs)

    def create_subscription(self, msg_type: Any, topic: str, callback: Callable, qos: Any,
                            **kwargs: Any) -> Any:
        """Count what arrives and what DDS reports lost, then the recorder's callback."""
        self.received.setdefault(topic, 0)
        self.lost.setdefault(topic, 0)

        def counted(raw: Any) -> None:
            self.received[topic] += 1
            callback(raw)

        def on_lost(info: Any) -> None:
            self.lost[topic] = int(info.total_count)

        kwargs.setdefault("event_callbacks", SubscriptionEventCallbacks(message_lost=on_lost))
        return super().create_subscription(msg_type, topic, counted, qos, **kwargs)

    def _discover(self) -> None:
        """The recorder's scan, restricted to :attr:`include` when topics were named."""
        if self.include is not None:
            self._exclude |= {name for name, _ in self.get_topic_names_and_types()
                              if name not in self.include}
        super()._discover()

    def missing(self) -> list[str]:
        """Named topics that no publisher has offered yet."""
        return sorted(self.include - set(self._subs)) if self.include else []

    def report(self) -> list[str]:
        """One line per topic: ``TOPIC received R written W lost L``."""
        return [f"{name}: received {self.received.get(name, 0)} written {self.counts[name]}"
                f" lost {self.lost.get(name, 0)}" for name in self.counts]

    def lost_any(self) -> bool:
        """Whether a message was lost on some topic (DDS-reported, or received not written)."""
        return any(self.lost.get(n, 0) > 0 or self.received.get(n, 0) != c
                   for n, c in self.counts.items())


def record_session(bag: str, topics: list[str] | None, *, force: bool, compression: Any,
                   duration: float | None,
                   started: Callable[[DiscoveryRecorder], None] = lambda node: None,
                   ) -> DiscoveryRecorder:
    """Run a :class:`DiscoveryRecorder` in its own rclpy session until SIGINT/SIGTERM, a full
    device or ``duration`` s (``None``: no limit); returns the closed recorder.

    ``started(node)`` is called once the node exists (and the signal handlers are in place);
    the process's handlers of SIGINT/SIGTERM are restored at the end. ``node.error`` tells a
    failed run (the bag is closed either way).
    """
    import signal
    import time

    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future

    from ros_fdsmc.nodes.spin import StopFlag, make_executor

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag()
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = executor = None
    try:
        node = DiscoveryRecorder(bag, topics, force=force, compression=compression)
        node.stop_flag = stop  # set when the device is full (the bag is then closed)
        stop.install()
        started(node)
        executor = make_executor("events")
        executor.add_node(node)
        end = None if duration is None else time.monotonic() + duration
        never = Future()  # slices of event handling in C++ (see spin_until_stopped)
        while not stop and rclpy.ok() and (end is None or time.monotonic() < end):
            left = 0.1 if end is None else min(0.1, max(end - time.monotonic(), 0.0))
            executor.spin_until_future_complete(never, timeout_sec=left)
        if node.error is None:
            node.publish_progress()
    finally:
        if executor is not None:  # off the node first, as run_node does (no event in flight
            executor.shutdown()   # holds an entity that destroy_node then waits for)
        if node is not None:
            node.destroy_node()  # closes the bag
        rclpy.try_shutdown()
        for sig, handler in saved.items():
            signal.signal(sig, handler)
    return node
