"""The bag recorder node: raw CDR bytes from the graph straight into a rosbag2 (MCAP) bag.

:class:`Recorder` subscribes with ``raw=True`` to a given list of ``(topic, type)`` — or to
every topic it discovers — and hands each serialized message to
:meth:`ros_fdsmc.bag.writer.BagWriter.write` without deserialising it.

Stamp policy (see ``docs/bags.md``, section *Recorder*): the bag stamp of a message is taken
from the message itself whenever it carries one, because that makes a repeated run give the
same bag contents; the receive time on the node's clock (sim time with ``use_sim_time``) is
only the fallback. Per topic, a *stamp function* maps the raw CDR bytes to nanoseconds or
``None`` (then the receive time is used):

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
graph's clock node takes as ``ack_topics``. ``status_path`` gets the same counts as JSON (the
launcher waits on it at the end of a run).

Run it as ``python -m ros_fdsmc.nodes.recorder --ros-args -p bag:=DIR -p topics:="[...]"``.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import signal
import struct
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.duration import Duration, Infinite
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ros_fdsmc.bag.writer import BagWriter, TopicHandle, jazzy_typestore, write_run_config
from ros_fdsmc.errors import FdsmcError, ParameterError
from ros_fdsmc.nodes import time_guard  # noqa: F401 - guards rclpy's /clock callback

#: Topic of the recorder's progress messages.
PROGRESS_TOPIC = "/recorder/progress"
#: Topics never recorded when discovering the graph.
DEFAULT_EXCLUDE = ("/rosout", "/parameter_events", PROGRESS_TOPIC)
#: A function mapping a message's raw CDR bytes to its bag stamp in ns, or None.
StampFunction = Callable[[bytes], int | None]

_INFINITE_NS = Infinite.nanoseconds


# -- stamp functions --------------------------------------------------------------------------
# Precompiled little-endian readers (CDR from rmw_fastrtps on x86/ARM is little-endian; a
# big-endian buffer takes the general path).
_LE_TIME = struct.Struct("<iI").unpack_from
_LE_U32 = struct.Struct("<I").unpack_from
_LE_F64 = struct.Struct("<d").unpack_from


def _endian(raw: bytes) -> str:
    """``'<'`` or ``'>'`` from the CDR encapsulation header (0x0001 little, 0x0000 big)."""
    return "<" if raw[1] & 1 else ">"


def stamp_from_header(raw: bytes) -> int | None:
    """Stamp of a message that starts with a ``builtin_interfaces/Time``, ns.

    That is ``header.stamp`` of Header-led types and ``clock`` of ``rosgraph_msgs/Clock``:
    ``int32 sec`` and ``uint32 nanosec`` at bytes 4–12 of the CDR buffer.
    """
    if len(raw) < 12:
        return None
    if raw[1] & 1:
        sec, nsec = _LE_TIME(raw, 4)
    else:
        sec, nsec = struct.unpack_from(">iI", raw, 4)
    stamp = sec * 1_000_000_000 + nsec
    return stamp if stamp >= 0 else None


def _data0_general(raw: bytes) -> float | None:
    """``data[0]`` of a CDR ``std_msgs/Float64MultiArray`` (any layout, either endianness)."""
    e = _endian(raw)
    base, pos = 4, 0

    def align(p: int, n: int) -> int:
        return (p + n - 1) // n * n

    try:
        (ndim,) = struct.unpack_from(e + "I", raw, base + pos)
        pos += 4
        for _ in range(ndim):
            pos = align(pos, 4)
            (strlen,) = struct.unpack_from(e + "I", raw, base + pos)
            pos = align(pos + 4 + strlen, 4) + 8  # label, then uint32 size and stride
        pos = align(pos, 4) + 4  # data_offset
        (n,) = struct.unpack_from(e + "I", raw, base + pos)
        if n == 0:
            return None
        pos = align(pos + 4, 8)
        (value,) = struct.unpack_from(e + "d", raw, base + pos)
    except struct.error:
        return None
    return value


def _data0(raw: bytes) -> float | None:
    """``data[0]`` of a Float64MultiArray; a direct read for the graph's one-dim layout.

    CDR (offsets after the 4-byte encapsulation header): ``uint32 ndim`` at 0, then per dim
    ``string label`` (uint32 length incl. NUL, bytes, pad to 4) and ``uint32 size, stride``;
    ``uint32 data_offset``; ``uint32 n``; pad to 8; the doubles.
    """
    try:
        if raw[1] & 1 and _LE_U32(raw, 4)[0] == 1:
            pos = 8 + ((_LE_U32(raw, 8)[0] + 3) & ~3) + 4 + 8 + 4  # label, size/stride, offset
            if _LE_U32(raw, pos)[0] == 0:
                return None
            pos = 4 + ((pos + 4 - 4 + 7) & ~7)
            return _LE_F64(raw, pos)[0]
    except struct.error:
        return None
    return _data0_general(raw)


def stamp_from_data0(raw: bytes) -> int | None:
    """``data[0]`` (seconds) of a CDR ``std_msgs/Float64MultiArray``, as ns; None if empty."""
    value = _data0(raw)
    if value is None or not math.isfinite(value) or value < 0:
        return None
    return round(value * 1e9)


def _data0_offset(raw: bytes) -> int | None:
    """Byte offset of ``data[0]`` in a little-endian Float64MultiArray buffer, or None."""
    if not raw[1] & 1:
        return None
    e, base, pos = "<", 4, 0
    try:
        (ndim,) = struct.unpack_from(e + "I", raw, base)
        pos = 4
        for _ in range(ndim):
            pos = (pos + 3) & ~3
            (strlen,) = struct.unpack_from(e + "I", raw, base + pos)
            pos = ((pos + 4 + strlen + 3) & ~3) + 8
        pos = ((pos + 3) & ~3) + 4
        (n,) = struct.unpack_from(e + "I", raw, base + pos)
    except struct.error:
        return None
    offset = base + ((pos + 4 + 7) & ~7)
    return offset if n > 0 and len(raw) >= offset + 8 else None


def stamp_from_index(h_ns: int) -> StampFunction:
    """Stamp ``round(data[0]) * h_ns`` of a Float64MultiArray whose ``data[0]`` is a sample index.

    The graph's torque and diagnostic arrays carry ``data = [k, ...]`` (``docs/graph.md``):
    their stamp is ``t_k = k h`` with the control period ``h = h_ns`` nanoseconds.

    A topic's messages share one layout, so the function remembers the bytes in front of
    ``data[0]`` of the last message it parsed: a message that starts with the same bytes has
    ``data[0]`` at the same offset (one ``bytes.startswith`` and one ``unpack_from``); any
    other message is parsed in full.
    """
    isfinite = math.isfinite
    cache: list[Any] = [b"\xff", 0]  # prefix (never matches a CDR header), offset

    def stamp(raw: bytes) -> int | None:
        if raw.startswith(cache[0]):
            k = _LE_F64(raw, cache[1])[0]
        else:
            offset = _data0_offset(raw)
            if offset is not None:
                cache[0], cache[1] = bytes(raw[:offset]), offset
                k = _LE_F64(raw, offset)[0]
            else:
                k = _data0_general(raw)
        if k is None or not isfinite(k) or k < 0:
            return None
        return round(k) * h_ns

    return stamp


STAMP_POLICIES: dict[str, StampFunction | None] = {
    "header": stamp_from_header,
    "data0": stamp_from_data0,
    "receive": None,
}


def _parse_strict(entries: Sequence[str]) -> dict[str, tuple[int, bool]]:
    """``strict_stamps`` entries as ``{topic: (step_ns, exact)}``.

    ``'/topic=STEP_NS'``: stamps 0, STEP, 2 STEP, ... exactly (``exact``);
    ``'/topic=max:STEP_NS'``: 0 first, then each newer than the last by at most STEP.
    """
    out = {}
    for entry in entries:
        topic, _, step = entry.partition("=")
        exact = not step.startswith("max:")
        step = step.removeprefix("max:")
        if not topic.startswith("/") or not step.isdigit() or int(step) < 1:
            raise ParameterError(f"`strict_stamps` entry {entry!r}; allowed: '/topic=STEP_NS' "
                                 "or '/topic=max:STEP_NS' with STEP_NS a whole number >= 1")
        out[topic] = (int(step), exact)
    return out


def auto_stamp_function(msgtype: str) -> StampFunction | None:
    """The ``auto`` policy: :func:`stamp_from_header` if ``msgtype`` starts with a Header/Time."""
    fields = jazzy_typestore().fielddefs.get(msgtype)
    if not fields or not fields[1]:
        return None
    first = fields[1][0][1]  # (name, (kind, type)) -> (kind, type)
    if first[0] != 2:  # Nodetype.NAME: a nested message
        return None
    return stamp_from_header if first[1] in {
        "std_msgs/msg/Header",
        "builtin_interfaces/msg/Time",
    } else None


def parse_stamp_policies(entries: Sequence[str]) -> dict[str, StampFunction | None]:
    """Parse ``['/topic=policy', ...]`` into stamp functions (None = receive time)."""
    out: dict[str, StampFunction | None] = {}
    for entry in entries:
        topic, sep, policy = entry.partition("=")
        if sep and topic.startswith("/") and policy.startswith("index:"):
            h_ns = policy[6:]
            if not h_ns.isdigit() or int(h_ns) < 1:
                raise ParameterError(
                    f"`stamp_policy` entry {entry!r}; allowed: 'index:H_NS' with the control "
                    "period H_NS in integer nanoseconds >= 1"
                )
            out[topic] = stamp_from_index(int(h_ns))
            continue
        if not sep or not topic.startswith("/") or policy not in (*STAMP_POLICIES, "auto"):
            raise ParameterError(
                f"`stamp_policy` entry {entry!r}; allowed: '/topic=POLICY' with POLICY in "
                f"{sorted((*STAMP_POLICIES, 'auto'))} or 'index:H_NS'"
            )
        if policy != "auto":
            out[topic] = STAMP_POLICIES[policy]
    return out


# -- helpers -------------------------------------------------------------------------------
def import_message(msgtype: str) -> type:
    """Import a ROS 2 message class from its name, e.g. ``sensor_msgs/msg/JointState``."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ParameterError(f"message type {msgtype!r}; allowed: 'package/msg/Name'")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
    except (ImportError, AttributeError):
        raise ParameterError(f"message type {msgtype!r} cannot be imported") from None


def parse_topics(entries: Sequence[str]) -> list[tuple[str, str]]:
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


def _duration_dict(d: Duration) -> dict[str, int]:
    ns = d.nanoseconds
    if ns >= _INFINITE_NS:  # what rosbag2 stores for an infinite duration
        return {"sec": 2147483647, "nsec": 4294967295}
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_dict(q: QoSProfile) -> dict[str, Any]:
    """A discovered QoS profile as the mapping :func:`ros_fdsmc.bag.writer.normalize_qos` takes."""
    return {
        "history": q.history.name.lower(),
        "depth": int(q.depth),
        "reliability": q.reliability.name.lower(),
        "durability": q.durability.name.lower(),
        "deadline": _duration_dict(q.deadline),
        "lifespan": _duration_dict(q.lifespan),
        "liveliness": q.liveliness.name.lower(),
        "liveliness_lease_duration": _duration_dict(q.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions),
    }


def _descr(text: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=text)


# -- the node ---------------------------------------------------------------------------------
class Recorder(Node):
    """Record topics of the graph into a bag, raw.

    Parameters (ROS)
    ----------------
    bag : str
        Bag directory to create (required).
    topics : list of str
        ``'/name:package/msg/Type'`` entries; empty (default) = discover every topic.
    exclude : list of str
        Topics not recorded when discovering (default ``/rosout``, ``/parameter_events``,
        ``/recorder/progress``).
    compression : str
        ``''`` or ``'zstd'`` (MCAP chunk compression).
    force : bool
        Overwrite an existing bag.
    run_config : str
        The run's full parameter set as JSON; stored with
        :func:`~ros_fdsmc.bag.writer.write_run_config`.
    stamp_policy : list of str
        ``'/topic=POLICY'`` entries, POLICY one of header, data0, receive, auto.
    queue_depth : int
        Subscription history: 0 (default) = KEEP_ALL, else KEEP_LAST of that depth.
    reliability : str
        ``reliable`` (default) or ``best_effort`` for the subscriptions of ``topics``
        (discovered topics follow their publishers, as ``ros2 bag record`` does).
    ack_topic : str
        ``rosgraph_msgs/Clock`` acknowledgement topic (``''`` = none).
    ack_topics : list of str
        Topics the acknowledgement covers (default: every recorded topic).
    progress_every : int
        Publish ``/recorder/progress`` after this many messages (0: on the flush timer only).
    flush_period : float
        Wall-clock seconds between :meth:`BagWriter.flush` calls.
    discovery_period : float
        Wall-clock seconds between graph scans when discovering.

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

    def __init__(
        self,
        node_name: str = "recorder",
        *,
        stamp_functions: Mapping[str, StampFunction | None] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(node_name, **kwargs)
        p = self.declare_parameter
        bag = p("bag", "", _descr("bag directory to create")).value
        topics = p("topics", [""], _descr("'/name:pkg/msg/Type' entries; [] = discover")).value
        exclude = p("exclude", list(DEFAULT_EXCLUDE), _descr("topics not discovered")).value
        compression = p("compression", "", _descr("'' or 'zstd'")).value
        force = p("force", False, _descr("overwrite an existing bag")).value
        run_config = p("run_config", "", _descr("the run's parameters, JSON")).value
        policies = p("stamp_policy", [""], _descr("'/topic=header|data0|receive|auto'")).value
        strict = p("strict_stamps", [""], _descr(
            "'/topic=STEP_NS': write only the next stamp (0, STEP, 2 STEP, ...); "
            "'/topic=max:STEP_NS': 0 first, then newer by at most STEP; drop and count the "
            "rest")).value
        depth = p("queue_depth", 0, _descr("0 = KEEP_ALL, else KEEP_LAST depth")).value
        reliability = p("reliability", "reliable", _descr("reliable | best_effort")).value
        self.progress_every = int(p("progress_every", 64, _descr("messages per progress")).value)
        progress_period = float(p("progress_period", 0.02, _descr(
            "wall s between progress/ack checks when messages were written")).value)
        durability = p("durability", "volatile", _descr("volatile | transient_local")).value
        self._status_path = p("status_path", "", _descr(
            "JSON file with counts and newest stamps, rewritten with each progress")).value
        ack_topic = p("ack_topic", "/recorder/ack", _descr("Clock ack topic, '' = none")).value
        ack_topics = p("ack_topics", [""], _descr("topics the ack covers; [] = all")).value
        flush_period = float(p("flush_period", 1.0, _descr("flush period, wall s")).value)
        discovery_period = float(p("discovery_period", 0.5, _descr("scan period, wall s")).value)

        if not bag:
            raise ParameterError("`bag` = ''; allowed: a directory path to create")
        if compression not in ("", "zstd"):
            raise ParameterError(f"`compression` = {compression!r}; allowed: '' or 'zstd'")
        if depth < 0:
            raise ParameterError(f"`queue_depth` = {depth}; allowed: integer >= 0")
        if reliability not in ("reliable", "best_effort"):
            raise ParameterError(
                f"`reliability` = {reliability!r}; allowed: 'reliable' or 'best_effort'"
            )
        if durability not in ("volatile", "transient_local"):
            raise ParameterError(
                f"`durability` = {durability!r}; allowed: 'volatile' or 'transient_local'"
            )
        if not progress_period > 0:
            raise ParameterError(f"`progress_period` = {progress_period} s; allowed: > 0")
        if self.progress_every < 0:
            raise ParameterError(f"`progress_every` = {self.progress_every}; allowed: >= 0")
        if not flush_period > 0 or not discovery_period > 0:
            raise ParameterError(
                f"`flush_period` = {flush_period}, `discovery_period` = {discovery_period} s; "
                "allowed: > 0"
            )
        self._depth = int(depth)
        self._reliability = (
            ReliabilityPolicy.RELIABLE
            if reliability == "reliable"
            else ReliabilityPolicy.BEST_EFFORT
        )
        self._exclude = set(exclude) - {""}
        self._strict = _parse_strict([x for x in strict if x])
        #: Messages dropped per topic by ``strict_stamps`` (garbage, stale, out of sequence).
        self.rejected: dict[str, int] = {}
        self._policies = parse_stamp_policies([x for x in policies if x])
        self._policies.update(stamp_functions or {})
        config = None
        if run_config:
            try:
                config = json.loads(run_config)
            except ValueError as exc:
                raise ParameterError(f"`run_config` is not valid JSON: {exc}") from None
            if not isinstance(config, dict):
                raise ParameterError("`run_config` must be a JSON object")

        self.writer = BagWriter(bag, compression=compression or None, force=force).open()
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
        self._matched = False
        self._ack_behind = False  # an acknowledgement is owed although nothing new was written
        self._first: dict[str, int] = {}  # stamp of each topic's first message
        self._progress_pub = self.create_publisher(
            Float64MultiArray, PROGRESS_TOPIC, QoSProfile(depth=10)
        )
        self._progress_msg = Float64MultiArray()
        self._ack_topics = [t for t in ack_topics if t]
        # What the clock node's ``ack_topics`` subscriptions request (reliable, newest only,
        # transient local: a late subscriber still gets the newest acknowledgement).
        ack_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._ack_pub = self.create_publisher(Clock, ack_topic, ack_qos) if ack_topic else None
        self._ack_msg = Clock()
        self._acked = -1
        wall = RosClock(clock_type=ClockType.STEADY_TIME)
        self._flush_timer = self.create_timer(flush_period, self._on_flush_timer, clock=wall)
        self._progress_timer = self.create_timer(
            progress_period, self._on_progress_timer, clock=wall
        )
        explicit = parse_topics([t for t in topics if t])
        self.discovering = not explicit
        explicit_durability = (
            DurabilityPolicy.TRANSIENT_LOCAL
            if durability == "transient_local"
            else DurabilityPolicy.VOLATILE
        )
        for name, msgtype in explicit:
            self._subscribe(name, msgtype, self._reliability, explicit_durability)
        if self.discovering:
            self._discovery_timer = self.create_timer(
                discovery_period, self._discover, clock=wall
            )
            self._discover()
        self.get_logger().info(
            f"recording {'discovered topics' if self.discovering else len(explicit)} "
            f"into {self.writer.path}"
        )

    # -- subscriptions -------------------------------------------------------------------
    def _subscribe(
        self, name: str, msgtype: str, reliability: ReliabilityPolicy, durability: DurabilityPolicy
    ) -> None:
        cls = import_message(msgtype)
        if name in self._policies:
            stamp_fn = self._policies[name]
        else:
            stamp_fn = auto_stamp_function(msgtype)
        if self._depth == 0:
            qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1)
        else:
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self._depth)
        qos.reliability = reliability
        qos.durability = durability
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
        write = self.writer.write
        counts, newest, tick, first = self.counts, self.newest, self._tick, self._first
        every = self.progress_every or 2**62
        handle: TopicHandle | None = None

        step = self._strict.get(name)
        rejected = self.rejected

        def on_message(raw: bytes) -> None:
            nonlocal handle
            try:
                stamp = stamp_fn(raw) if stamp_fn is not None else None
            except (struct.error, IndexError):  # malformed CDR: no stamp in it
                stamp = None
            if step is not None:  # strict: only the stream's next stamp is data
                t = newest[name]
                if stamp is None or (stamp != t + step[0] if t >= 0 and step[1] else
                                     not t < stamp <= t + step[0] if t >= 0 else stamp != 0):
                    rejected[name] = rejected.get(name, 0) + 1
                    return
            if stamp is None:
                stamp = max(clock.now().nanoseconds, 0)
            if handle is None:  # the topic's first message
                handle = self._handles.get(name) or self._add_topic(name)
                first.setdefault(name, stamp)
            write(handle, stamp, raw)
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
            self._write_status()

    def _publish_ack(self) -> None:
        newest = self.newest
        covered = self._ack_topics or list(self.counts)
        if not covered or any(newest.get(t, -1) < 0 for t in covered):
            return
        if not self._matched:
            # Start-up handshake: no acknowledgement (so no /clock, so no graph beyond its
            # window) before every subscription has met its publisher; a late-matched
            # TRANSIENT_LOCAL subscription then still gets every sample from the history.
            # The acknowledgement's own subscriber (the clock node) must be matched too, or
            # it would see only the newest of the acknowledgements sent before.
            if any(sub.get_publisher_count() == 0 for sub in self._subs.values()) or (
                self._ack_pub is not None and self._ack_pub.get_subscription_count() == 0
            ):
                return
            self._matched = True
            # First acknowledge where every stream began (t_0 in the graph), so that /clock
            # starts at its first sample rather than jumping in at a later one.
            # (The clock keeps only the newest acknowledgement: the next one goes out on the
            # next progress, at the latest one ``progress_period`` later.)
            self._send_ack(min(self._first.get(t, newest[t]) for t in covered))
            self._ack_behind = True
            return
        self._ack_behind = False
        self._send_ack(min(newest[t] for t in covered))

    def _send_ack(self, ack: int) -> None:
        if ack > self._acked:
            self._acked = ack
            self._ack_msg.clock.sec, self._ack_msg.clock.nanosec = divmod(ack, 1_000_000_000)
            self._ack_pub.publish(self._ack_msg)

    def _write_status(self) -> None:
        tmp = f"{self._status_path}.tmp"
        with open(tmp, "w") as fh:
            json.dump({"counts": self.counts, "newest_ns": self.newest,
                       "acked_ns": self._acked, "rejected": self.rejected}, fh)
        os.replace(tmp, self._status_path)

    def _on_progress_timer(self) -> None:
        if self.writer.is_open and (
            self._ack_behind or sum(self.counts.values()) != self._written_at_progress
        ):
            self.publish_progress()

    def _on_flush_timer(self) -> None:
        if self.writer.is_open:
            self.writer.flush()
            self.publish_progress()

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


def make_executor(context: Any = None) -> Any:
    """An :class:`rclpy.experimental.EventsExecutor`, or a SingleThreadedExecutor fallback."""
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    except Exception:  # noqa: BLE001 - any failure to build it means: use the fallback
        return SingleThreadedExecutor(context=context)


class StopFlag:
    """Set by SIGINT/SIGTERM (see :meth:`install`); polled by :func:`spin_until_stopped`."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __bool__(self) -> bool:
        return self.signum is not None

    def set(self, signum: int = 0, _frame: Any = None) -> None:
        """Request the spin to return (signal handler signature)."""
        self.signum = signum

    def install(self) -> StopFlag:
        """Make SIGINT and SIGTERM set this flag; returns ``self``."""
        signal.signal(signal.SIGINT, self.set)
        signal.signal(signal.SIGTERM, self.set)
        return self


def spin_until_stopped(executor: Any, stop: StopFlag, context: Any = None, period: float = 0.1):
    """Spin ``executor`` until ``stop`` is set or the context shuts down.

    ``EventsExecutor.spin()`` neither returns on a context shutdown nor lets Python signal
    handlers run while it waits; ``spin_once(timeout_sec=period)`` in a loop does both, and
    costs little: the events executor runs every ready event per call.
    """
    ok = context.ok if context is not None else rclpy.ok
    while not stop and ok():
        executor.spin_once(timeout_sec=period)


def main(args: list[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM or shutdown; the bag is closed in any case.

    Returns the exit status: 0, or 2 (one line on stderr) for a bad parameter or bag path.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag().install()
    node = None
    status = 0
    try:
        node = Recorder()
        executor = make_executor()
        executor.add_node(node)
        spin_until_stopped(executor, stop)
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
