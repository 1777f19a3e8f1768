"""The bag recorder node: raw CDR bytes from the graph straight into a rosbag2 (MCAP) bag.

:class:`Recorder` subscribes with ``raw=True`` to a given list of ``(topic, type)`` — or to
every topic it discovers — and hands each serialized message to
:meth:`ros_fdsmc.bag.writer.BagWriter.write` without deserialising it.

Stamp policy (see ``docs/bags.md``, section *Recorder*, and :mod:`ros_fdsmc.bag.stamps`):
the bag stamp of a message is taken from the message itself whenever it carries one, because
that makes a repeated run give the same bag contents; the receive time on the node's clock
(sim time with ``use_sim_time``) is only the fallback. Per topic, a *stamp function* maps the
raw CDR bytes to nanoseconds or ``None`` (then the receive time is used):

``header``
    The leading ``builtin_interfaces/Time`` of the message: ``header.stamp`` of every type
    whose first field is a ``std_msgs/Header`` (``sensor_msgs/JointState``) and ``clock`` of
    ``rosgraph_msgs/Clock``. Read from CDR bytes 4–12, no deserialisation.
``data0``
    ``data[0]`` of a ``std_msgs/Float64MultiArray``, in seconds (for samples that carry their
    stamp as the first element).
``index:H_NS``
    ``round(data[0]) * H_NS`` of a ``std_msgs/Float64MultiArray`` whose first element is the
    sample index ``k`` (the graph's torques and diagnostics, ``docs/graph.md``), ``H_NS`` the
    control period in integer nanoseconds.
``receive``
    The node clock at reception (sim time when ``use_sim_time`` is true).
``auto`` (default)
    ``header`` for types that start with a Header or a Time, ``receive`` otherwise.

Back-pressure: after every ``progress_every`` messages (default 64), on a
``progress_period`` wall timer (20 ms, when something was written since) and on the flush
timer — never per message — the node publishes ``/recorder/progress``
(``std_msgs/Float64MultiArray``): ``layout.dim[i].label`` is the i-th topic, ``data[2 i]``
the newest stamp written on it (seconds, NaN before the first) and ``data[2 i + 1]`` the
number of messages written on it. A publisher can bound how far it runs ahead of the
recorder by waiting on it. In the same cadence it publishes an acknowledgement on
``ack_topic`` (default ``/recorder/ack``, ``rosgraph_msgs/Clock``, transient local): the
smallest, over the ``ack_topics`` (default: every recorded topic), of the newest stamp written,
once each of them has a message and every subscription and the acknowledgement's subscriber
are matched (start-up handshake; the first acknowledgement is the first stamp) — what the
graph's clock node takes as ``ack_topics`` (the rule is
:class:`ros_fdsmc.protocol.lockstep.AckTracker`). ``status_path`` gets the same counts as JSON (the
launcher waits on it at the end of a run).

The parameters are :class:`ros_fdsmc.protocol.recorder_params.RecorderParams`. Run it as
``python -m ros_fdsmc.nodes.recorder --ros-args -p bag:=DIR -p topics:="[...]"``.
"""

from __future__ import annotations

import math
import struct
import sys
from collections.abc import Callable, Mapping
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ros_fdsmc.bag.stamps import StampFunction, auto_stamp_function, parse_stamp_policies
from ros_fdsmc.bag.writer import BagWriter, TopicHandle, write_run_config
from ros_fdsmc.errors import DiskFullError, FdsmcError, ParameterError
from ros_fdsmc.nodes import time_guard  # noqa: F401 - guards rclpy's /clock callback
from ros_fdsmc.nodes.messages import RejectedMessage, import_message, stamp_checker
from ros_fdsmc.nodes.spin import StopFlag, make_executor, spin_until_stopped
from ros_fdsmc.nodes.topic_qos import latest_qos, qos_to_dict, subscription_qos
from ros_fdsmc.protocol.dds_profile import dds_defaults
from ros_fdsmc.protocol.lockstep import AckTracker
from ros_fdsmc.protocol.recorder_params import PROGRESS_TOPIC, RecorderParams
from ros_fdsmc.protocol.rejections import MALFORMED, OUT_OF_SEQUENCE, RejectionLog
from ros_fdsmc.protocol.status import write_status


def parse_topics(entries: tuple[str, ...] | list[str]) -> list[tuple[str, str]]:
    """Parse ``['/name:pkg/msg/Type', ...]`` into ``(name, type)`` pairs."""
    out: list[tuple[str, str]] = []
    for entry in entries:
        name, sep, msgtype = entry.partition(":")
        if not sep or not name.startswith("/") or msgtype.count("/") != 2:
            raise ParameterError(
                f"`topics` entry {entry!r}; allowed: '/name:package/msg/Type'"
            )
        out.append((name, msgtype))
    return out


_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE,
                "best_effort": ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {"volatile": DurabilityPolicy.VOLATILE,
               "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}


class Recorder(Node):
    """Record topics of the graph into a bag, raw.

    Parameters (ROS)
    ----------------
    The fields of :class:`~ros_fdsmc.protocol.recorder_params.RecorderParams`: ``bag``
    (required), ``topics`` (``'/name:package/msg/Type'``; empty = discover every topic),
    ``exclude``, ``compression`` (``''`` | ``'zstd'``), ``force``, ``run_config`` (JSON, stored
    with :func:`~ros_fdsmc.bag.writer.write_run_config`), ``stamp_policy``, ``queue_depth``
    (0 = KEEP_ALL), ``reliability`` and ``durability`` of the ``topics`` subscriptions
    (discovered topics follow their publishers, as ``ros2 bag record`` does), ``ack_topic``,
    ``ack_topics``, ``progress_every``, ``progress_period``, ``flush_period``,
    ``discovery_period``, ``status_path``.

    Other parameters
    ----------------
    stamp_functions : mapping of str to callable, optional
        Per topic, a function ``raw_bytes -> stamp_ns or None`` overriding ``stamp_policy``.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context=``, ``parameter_overrides=``, ...).

    Raises
    ------
    BagError
        The bag exists (and ``force`` is false) or cannot be created.
    ParameterError
        A malformed parameter.
    """

    def __init__(self, node_name: str = "recorder", *,
                 stamp_functions: Mapping[str, StampFunction | None] | None = None,
                 **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.params = prm = RecorderParams.from_ros({
            name: self.declare_parameter(name, default, ParameterDescriptor(description=doc)).value
            for name, default, doc in RecorderParams.ros_defaults()})
        if prm.realtime_priority > 0:
            from ros_fdsmc.nodes.wall_scheduler import try_realtime
            try_realtime(prm.realtime_priority)
        self.progress_every = prm.progress_every
        self._status_path = prm.status_path
        self._exclude = set(prm.exclude)
        self._strict = prm.strict()
        self._validators = prm.validators()
        #: Messages dropped per topic by ``strict_stamps`` (garbage, stale, out of sequence).
        self.rejected: dict[str, int] = {}
        #: The same per reason, with the topic's publishers at the time.
        self.rejections = RejectionLog(lambda t: [
            f"{i.node_namespace.rstrip('/')}/{i.node_name}"
            for i in self.get_publishers_info_by_topic(t)])
        self._policies = parse_stamp_policies(prm.stamp_policy)
        self._policies.update(stamp_functions or {})
        explicit = parse_topics(prm.topics)
        config = prm.config()
        self.writer = BagWriter(prm.bag, compression=prm.compression or None,
                                force=prm.force).open()
        if config is not None:
            write_run_config(self.writer, config, stamp_ns=0)
        #: Messages written per topic.
        self.counts: dict[str, int] = {}
        #: Newest stamp written per topic, ns.
        self.newest: dict[str, int] = {}
        self._types: dict[str, str] = {}
        self._handles: dict[str, TopicHandle] = {}
        self._subs: dict[str, Any] = {}
        self._tick = [0]  # messages since the last progress
        self._written_at_progress = -1
        self._first: dict[str, int] = {}  # stamp of each topic's first message
        self._progress_pub = self.create_publisher(Float64MultiArray, PROGRESS_TOPIC,
                                                   QoSProfile(depth=10))
        self._progress_msg = Float64MultiArray()
        self._ack = AckTracker(prm.ack_topics)
        #: Why recording stopped early (the device is full), or None.
        self.error: str | None = None
        #: Set by :meth:`fail` (``main`` passes its own, so that the process exits).
        self.stop_flag: StopFlag | None = None
        # what the clock node's ``ack_topics`` subscriptions request
        self._ack_pub = (self.create_publisher(Clock, prm.ack_topic, latest_qos())
                         if prm.ack_topic else None)
        self._ack_msg = Clock()
        self._start_timers(explicit)

    def _start_timers(self, explicit: list[tuple[str, str]]) -> None:
        """Wall timers (flush, progress, discovery) and the explicit subscriptions."""
        prm, wall = self.params, RosClock(clock_type=ClockType.STEADY_TIME)
        self._flush_timer = self.create_timer(prm.flush_period, self._on_flush_timer,
                                              clock=wall)
        self._progress_timer = self.create_timer(prm.progress_period, self._on_progress_timer,
                                                 clock=wall)
        self.discovering = not explicit
        for name, msgtype in explicit:
            self._subscribe(name, msgtype, _RELIABILITY[prm.reliability],
                            _DURABILITY[prm.durability])
        if self.discovering:
            self._discovery_timer = self.create_timer(prm.discovery_period, self._discover,
                                                      clock=wall)
            self._discover()
        self.get_logger().info(
            f"recording {'discovered topics' if self.discovering else len(explicit)} "
            f"into {self.writer.path}")

    # -- subscriptions -------------------------------------------------------------------
    def _subscribe(
        self, name: str, msgtype: str, reliability: ReliabilityPolicy, durability: DurabilityPolicy
    ) -> None:
        cls = import_message(msgtype)
        if name in self._policies:
            stamp_fn = self._policies[name]
        else:
            stamp_fn = auto_stamp_function(msgtype)
        qos = subscription_qos(self.params.queue_depth, reliability, durability)
        self._types[name] = msgtype
        self.counts[name] = 0
        self.newest[name] = -1
        self._rebuild_progress_layout()
        self._subs[name] = self.create_subscription(
            cls, name, self._make_callback(name, stamp_fn), qos, raw=True
        )

    def _make_callback(self, name: str, stamp_fn: StampFunction | None) -> Callable[[bytes], None]:
        """The subscription callback of ``name``: stamp, write, count; nothing else.

        Progress and acknowledgement are published every ``progress_every`` messages (and
        from the wall timers), never per message: a publish costs more than a write.
        """
        clock = self.get_clock()
        writer = self.writer
        counts, newest, tick, first = self.counts, self.newest, self._tick, self._first
        every = self.progress_every or 2**62
        write: Callable[[int, bytes], None] | None = None  # the topic's writer_for

        step = self._strict.get(name)
        check = stamp_checker(*self._validators[name]) if name in self._validators else None
        rejected = self.rejected
        log = self.rejections.add
        ack = self._ack

        def on_message(raw: bytes) -> None:
            nonlocal write
            if check is not None:  # what the graph's consumers accept, or nothing
                try:
                    stamp = check(raw)
                except RejectedMessage:
                    stamp = None
            else:
                try:
                    stamp = stamp_fn(raw) if stamp_fn is not None else None
                except (struct.error, IndexError):  # malformed CDR: no stamp in it
                    stamp = None
            if stamp is not None and not 0 <= stamp < 2**63 or not writer.is_open:
                rejected[name] = rejected.get(name, 0) + 1  # no bag time / bag closed
                log(name, MALFORMED)
                return
            if step is not None:  # strict: only the stream's next stamp is data
                t = newest[name]
                if stamp is None:
                    bad = True
                elif t < 0:
                    bad = stamp != 0
                elif step[1] == "exact":
                    bad = stamp != t + step[0]
                elif step[1] == "max":
                    bad = not t < stamp <= t + step[0]
                else:  # "acked": newer, never beyond what this recorder acknowledged
                    bad = not t < stamp <= ack.acked
                if bad:
                    rejected[name] = rejected.get(name, 0) + 1
                    log(name, MALFORMED if stamp is None else OUT_OF_SEQUENCE)
                    return
            if stamp is None:
                stamp = max(clock.now().nanoseconds, 0)
            if write is None:  # the topic's first message
                write = writer.writer_for(self._handles.get(name) or self._add_topic(name))
                first.setdefault(name, stamp)
            try:
                write(stamp, raw)
            except DiskFullError as exc:  # written up to here, the bag closed
                self.fail(exc)
                return
            counts[name] += 1
            if stamp > newest[name]:
                newest[name] = stamp
            tick[0] += 1
            if tick[0] >= every:
                self.publish_progress()

        return on_message

    def _add_topic(self, name: str) -> TopicHandle:
        """Add ``name`` to the bag with its publishers' offered QoS (at its first message)."""
        offered = [qos_to_dict(i.qos_profile) for i in self.get_publishers_info_by_topic(name)]
        handle = self.writer.add_topic(name, self._types[name], qos=offered or None)
        self._handles[name] = handle
        return handle

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self._subs or name in self._exclude or len(types) != 1:
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            latched = all(
                i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos
            )
            try:
                self._subscribe(
                    name,
                    types[0],
                    ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                    DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
                )
            except ParameterError as exc:
                self._exclude.add(name)
                self.get_logger().warning(f"not recording {name}: {exc}")

    # -- progress and flushing -----------------------------------------------------------
    def _rebuild_progress_layout(self) -> None:
        self._progress_msg.layout.dim = [
            MultiArrayDimension(label=name, size=2, stride=2) for name in self.counts
        ]

    def publish_progress(self) -> None:
        """Publish ``/recorder/progress`` (per topic: newest stamp written, s, and count) and
        the acknowledgement; rewrite the status file."""
        self._tick[0] = 0
        self._written_at_progress = sum(self.counts.values())
        data: list[float] = []
        for name, count in self.counts.items():
            t = self.newest[name]
            data.append(t * 1e-9 if t >= 0 else math.nan)
            data.append(float(count))
        self._progress_msg.data = data
        self._progress_pub.publish(self._progress_msg)
        if self._ack_pub is not None:
            self._publish_ack()
        if self._status_path:
            self.write_status()

    def _publish_ack(self) -> None:
        ack = self._ack.next_ack(self.newest, self._first, self._all_matched)
        if ack is not None:
            self._ack_msg.clock.sec, self._ack_msg.clock.nanosec = divmod(ack, 1_000_000_000)
            self._ack_pub.publish(self._ack_msg)

    def _all_matched(self) -> bool:
        """Every subscription has met its publisher and the acknowledgement its subscriber."""
        optional = self.params.optional_topics
        return all(sub.get_publisher_count() > 0 for name, sub in self._subs.items()
                   if name not in optional) and (
            self._ack_pub.get_subscription_count() > 0)

    def write_status(self) -> None:
        """Write ``status_path`` (counts, newest stamps, acknowledged stamps, rejections)."""
        write_status(self._status_path, {"counts": self.counts, "newest_ns": self.newest,
                                         "error": self.error,
                                         "acked_ns": self._ack.acked,
                                         "rejected": self.rejected,
                                         "rejections": self.rejections.as_dict()})

    def _on_progress_timer(self) -> None:
        if self.writer.is_open and (
            self._ack.behind or sum(self.counts.values()) != self._written_at_progress
        ):
            self.publish_progress()

    def _on_flush_timer(self) -> None:
        if self.writer.is_open:
            try:
                self.writer.flush()
            except DiskFullError as exc:
                self.fail(exc)
                return
            self.publish_progress()

    def fail(self, exc: Exception) -> None:
        """Stop recording for good (the bag is closed): note the reason in the status file and
        set :attr:`stop_flag`, so that the process exits 1 with that one line."""
        if self.error is None:
            self.error = str(exc)
            self.get_logger().error(self.error)
            if self._status_path:
                self.write_status()
            if self.stop_flag is not None:
                self.stop_flag.set()

    # -- shutdown ------------------------------------------------------------------------
    def close(self) -> None:
        """Add topics that never received a message, then close the bag (idempotent)."""
        if not self.writer.is_open:
            return
        for name in self._types:
            if name not in self._handles:
                try:
                    self._add_topic(name)
                except Exception:  # noqa: BLE001 - the context may be shut down already
                    self._handles[name] = self.writer.add_topic(name, self._types[name])
        self.writer.close()
        if self.rejected:
            self.get_logger().warning(f"rejected messages: {self.rejected}")

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        try:
            self.close()
        finally:
            super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM or shutdown; the bag is closed in any case.

    Returns the exit status: 0, or 2 (one line on stderr) for a bad parameter or bag path.
    """
    dds_defaults()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag().install()
    node = None
    status = 0
    try:
        node = Recorder()
        node.stop_flag = stop
        executor = make_executor("events")
        executor.add_node(node)
        spin_until_stopped(executor, stop)
        if node.error is not None:
            print(f"recorder: error: {node.error}", file=sys.stderr)
            status = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except FdsmcError as exc:
        print(f"recorder: error: {exc}", file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            node.destroy_node()
            counts = ", ".join(f"{k}: {v}" for k, v in node.counts.items())
            print(f"recorder: closed {node.writer.path} ({counts})", file=sys.stderr)
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv))
