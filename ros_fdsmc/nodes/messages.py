"""Wire formats of the node graph: building and checking the messages the nodes exchange.

Every message carries the index ``k`` of the control sample it belongs to, so that a node can
check that the lockstep stream is complete and in order:

* ``sensor_msgs/JointState`` (``/<robot>/joint_states``): ``header.stamp`` = ``t_k = k h`` in
  integer nanoseconds (``k * h_ns``, exact), ``name = [joint1, joint2]``, ``position`` (rad),
  ``velocity`` (rad/s), ``effort`` = torque applied over ``[t_{k-1}, t_k)`` (N*m).
* ``std_msgs/Float64MultiArray`` (torques, diagnostics): ``data = [k, v1, v2, ...]``; the sample
  index is the first element (a float, exact for ``k < 2**53``), and ``layout.dim[0]`` has
  ``label`` = the comma-separated column names (``"k,tau1,tau2"``), ``size = stride`` = the
  length.

The ``check_*`` functions return the decoded values or raise :class:`RejectedMessage` with a
short reason; nodes count and log rejections and never pass a rejected value on.

The hot path works on serialised messages (``raw=True`` subscriptions, ``publish(bytes)``): the
rosidl conversion between CDR and Python message objects is most of a message's cost in rclpy.
:class:`FixedLayout` serialises a template once with rosbags' CDR serializer, finds where the
values sit by serialising sentinels, and then writes and reads only those values
(``struct``). Anything that does not match the template byte for byte outside the value slots
(another length, other names, other padding) goes through ``rclpy.serialization`` and the
ordinary checks, so a message is accepted or rejected exactly as before.
"""

from __future__ import annotations

import importlib
import math
import struct
from collections.abc import Callable
from functools import cache
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

# re-exported: the protocol (rclpy-free) defines them
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.protocol.lockstep import RejectedMessage, period_ns  # noqa: F401
from ros_fdsmc.protocol.topology import APPLIED_COLUMNS, TORQUE_COLUMNS  # noqa: F401

JOINT_NAMES = ["joint1", "joint2"]
_NS = 1_000_000_000
_isfinite = math.isfinite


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


def _deserialize(raw: bytes, cls: Any) -> Any:
    """``deserialize_message`` that turns malformed CDR (garbage, truncated) into a rejection."""
    try:
        return deserialize_message(raw, cls)
    except Exception as exc:  # rclpy raises RMWError / RuntimeError / ValueError
        raise RejectedMessage(f"malformed {cls.__name__} CDR ({len(raw)} bytes): "
                              f"{str(exc).splitlines()[0][:80] if str(exc) else exc!r}") from None


def set_stamp(stamp: Time, ns: int) -> None:
    """Write ``ns`` (integer nanoseconds) into a ``builtin_interfaces/Time``."""
    stamp.sec, stamp.nanosec = divmod(ns, _NS)


def stamp_index(stamp: Time, h_ns: int) -> int:
    """Sample index ``k`` of a stamp ``k * h_ns``; raises :class:`RejectedMessage` off the grid."""
    k, r = divmod(stamp.sec * _NS + stamp.nanosec, h_ns)
    if r or k < 0:
        raise RejectedMessage(f"stamp {stamp.sec}.{stamp.nanosec:09d} is not on the {h_ns} ns grid")
    return k


def check_joint_state(msg: JointState, h_ns: int) -> tuple[int, tuple[float, ...]]:
    """Decode a ``JointState`` into ``(k, (theta1, theta2, dtheta1, dtheta2, e1, e2))``.

    Raises :class:`RejectedMessage` unless it has exactly 2 joints named ``joint1, joint2``,
    2 positions, velocities and efforts, all finite, and a stamp on the grid.
    """
    p, v, e = msg.position, msg.velocity, msg.effort
    if len(p) != 2 or len(v) != 2 or len(e) != 2:
        raise RejectedMessage(f"JointState needs 2 joints (got position {len(p)}, velocity "
                              f"{len(v)}, effort {len(e)})")
    if list(msg.name) != JOINT_NAMES:
        raise RejectedMessage(f"JointState names {list(msg.name)} are not {JOINT_NAMES}")
    sample = (p[0], p[1], v[0], v[1], e[0], e[1])
    for value in sample:
        if not _isfinite(value):
            raise RejectedMessage("JointState has a non-finite value")
    return stamp_index(msg.header.stamp, h_ns), sample


def check_array(msg: Float64MultiArray, width: int) -> tuple[int, tuple[float, ...]]:
    """Decode ``[k, v1..v_width]`` into ``(k, values)``.

    Raises :class:`RejectedMessage` on a wrong length, a non-finite value or a ``k`` that is not
    a whole number >= 0.
    """
    d = msg.data
    if len(d) != width + 1:
        raise RejectedMessage(f"Float64MultiArray needs {width + 1} elements [k, ...] "
                              f"(got {len(d)})")
    values = tuple(d[1:])
    for value in values:
        if not _isfinite(value):
            raise RejectedMessage("Float64MultiArray has a non-finite value")
    kf = d[0]
    if not _isfinite(kf) or kf < 0 or kf != int(kf):
        raise RejectedMessage(f"sample index {kf!r} is not a whole number >= 0")
    return int(kf), values


def clock_msg(ns: int) -> Clock:
    """A ``rosgraph_msgs/Clock`` at ``ns`` nanoseconds."""
    c = Clock()
    set_stamp(c.clock, ns)
    return c


def clock_ns(msg: Clock) -> int:
    """Nanoseconds of a ``Clock`` message."""
    return msg.clock.sec * _NS + msg.clock.nanosec


# -- serialised messages ------------------------------------------------------------------------

#: Sentinels that locate the value slots in a serialised template (distinct bit patterns).
_INT_SENTINELS = (0x3A5B7C1D, 0x2B4C6D0E)
_FLOAT_SENTINEL = 1.2345678901234567e-77


class FixedLayout:
    """A message of fixed serialised layout whose only variable parts are a few value slots.

    Parameters
    ----------
    typename : str
        ROS 2 type name, e.g. ``"sensor_msgs/msg/JointState"``.
    build : callable
        ``build(typestore, values) -> message`` (a rosbags message) for the slot values.
    formats : str
        ``struct`` format character of each slot, in the order ``build`` takes them and the
        order they appear in the serialised message (``i``, ``I``, ``d``).

    Notes
    -----
    The template is serialised by rosbags (``serialize_cdr``, little-endian, zero padding);
    each slot's offset is found by serialising distinct sentinels, and the result is checked
    against rosbags for a second set of values. :meth:`encode` copies the template and packs
    the values into it; :meth:`decode` returns the values of a message that equals the
    template outside the slots, else ``None`` (the caller then deserialises it with rclpy).
    """

    def __init__(self, typename: str, build: Callable[[Any, tuple], Any], formats: str) -> None:
        from rosbags.typesys import Stores, get_typestore

        ts = get_typestore(Stores.ROS2_JAZZY)

        def ser(values: tuple) -> bytes:
            return bytes(ts.serialize_cdr(build(ts, values), typename))

        sentinels = []
        for i, f in enumerate(formats):
            sentinels.append(_INT_SENTINELS[i % 2] + i if f in "iI" else _FLOAT_SENTINEL * (i + 1))
        tmpl = ser(tuple(sentinels))
        offsets = []
        for f, v in zip(formats, sentinels, strict=True):
            pat = struct.pack("<" + f, v)
            off = tmpl.find(pat)
            if off < 0 or tmpl.find(pat, off + 1) >= 0:
                raise RuntimeError(f"{typename}: cannot locate a value slot in the template")
            offsets.append(off)
        if offsets != sorted(offsets):
            raise RuntimeError(f"{typename}: value slots out of order")
        fmt, mask, pos = "<", bytearray(b"\xff" * len(tmpl)), 0
        for f, off in zip(formats, offsets, strict=True):
            fmt += (f"{off - pos}x" if off > pos else "") + f
            size = struct.calcsize("<" + f)
            mask[off:off + size] = bytes(size)
            pos = off + size
        fmt += f"{len(tmpl) - pos}x" if len(tmpl) > pos else ""
        self.typename, self.size, self.template = typename, len(tmpl), tmpl
        self._unpack = struct.Struct(fmt).unpack
        self._mask = int.from_bytes(mask, "little")
        self._fixed = int.from_bytes(tmpl, "little") & self._mask
        # pack_into per run of adjacent slots
        groups: list[tuple[Callable[..., None], int, slice]] = []
        start = 0
        for i in range(1, len(formats) + 1):
            end_prev = offsets[i - 1] + struct.calcsize("<" + formats[i - 1])
            if i == len(formats) or offsets[i] != end_prev:
                st = struct.Struct("<" + formats[start:i])
                groups.append((st.pack_into, offsets[start], slice(start, i)))
                start = i
        self._groups = tuple(groups)
        check = tuple(int(v) // 3 if f in "iI" else v * -3.0 for f, v in zip(formats, sentinels,
                                                                          strict=True))
        if self.encode(check) != ser(check) or self.decode(ser(check)) != check:
            raise RuntimeError(f"{typename}: template encoding differs from rosbags' CDR")

    def encode(self, values: tuple) -> bytes:
        """The serialised message with ``values`` in its slots."""
        buf = bytearray(self.template)
        for pack_into, off, sl in self._groups:
            pack_into(buf, off, *values[sl])
        return bytes(buf)

    def decode(self, raw: bytes) -> tuple | None:
        """The slot values of ``raw``, or ``None`` if it does not have the template's layout."""
        if len(raw) != self.size or int.from_bytes(raw, "little") & self._mask != self._fixed:
            return None
        return self._unpack(raw)


def _build_joint_state(ts: Any, v: tuple) -> Any:
    import numpy as np

    t = ts.types
    return t["sensor_msgs/msg/JointState"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=v[0],
                                                                              nanosec=v[1]),
                                        frame_id=""),
        name=list(JOINT_NAMES), position=np.array(v[2:4]), velocity=np.array(v[4:6]),
        effort=np.array(v[6:8]))


def _build_clock(ts: Any, v: tuple) -> Any:
    t = ts.types
    return t["rosgraph_msgs/msg/Clock"](clock=t["builtin_interfaces/msg/Time"](sec=v[0],
                                                                              nanosec=v[1]))


@cache
def joint_state_layout() -> FixedLayout:
    """Layout of our ``JointState``: slots ``(sec, nanosec, p1, p2, v1, v2, e1, e2)``."""
    return FixedLayout("sensor_msgs/msg/JointState", _build_joint_state, "iIdddddd")


@cache
def array_layout(columns: tuple[str, ...]) -> FixedLayout:
    """Layout of our ``Float64MultiArray`` of ``columns``: one ``d`` slot per column."""
    import numpy as np

    n = len(columns)

    def build(ts: Any, v: tuple) -> Any:
        t = ts.types
        dim = t["std_msgs/msg/MultiArrayDimension"](label=",".join(columns), size=n, stride=n)
        return t["std_msgs/msg/Float64MultiArray"](
            layout=t["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0),
            data=np.array(v, dtype=float))

    return FixedLayout("std_msgs/msg/Float64MultiArray", build, "d" * n)


@cache
def clock_layout() -> FixedLayout:
    """Layout of ``rosgraph_msgs/Clock``: slots ``(sec, nanosec)``."""
    return FixedLayout("rosgraph_msgs/msg/Clock", _build_clock, "iI")


class RawJointStateWriter:
    """Serialised ``JointState`` of sample ``k`` (stamp ``k * h_ns``, state, effort)."""

    def __init__(self, h_ns: int) -> None:
        self.h_ns = h_ns
        self._encode = joint_state_layout().encode

    def fill(self, k: int, x: tuple[float, ...], effort: tuple[float, ...]) -> bytes:
        """Serialised message of sample ``k``: state ``x`` (4 floats), ``effort`` (2)."""
        sec, nsec = divmod(k * self.h_ns, _NS)
        return self._encode((sec, nsec, x[0], x[1], x[2], x[3], effort[0], effort[1]))


class RawArrayWriter:
    """Serialised ``Float64MultiArray`` ``[k, values]`` of ``columns`` (label: the columns)."""

    def __init__(self, columns: tuple[str, ...]) -> None:
        self._encode = array_layout(tuple(columns)).encode

    def fill(self, k: int, values: tuple[float, ...]) -> bytes:
        """Serialised message of sample ``k``."""
        return self._encode((float(k), *values))


class RawJointStateReader:
    """``check_joint_state`` on a serialised ``JointState`` (``raw=True`` subscriptions)."""

    def __init__(self, h_ns: int) -> None:
        self.h_ns = h_ns
        self._decode = joint_state_layout().decode

    def __call__(self, raw: bytes) -> tuple[int, tuple[float, ...]]:
        """``(k, (theta1, theta2, dtheta1, dtheta2, e1, e2))``; raises :class:`RejectedMessage`."""
        v = self._decode(raw)
        if v is None:
            return check_joint_state(_deserialize(raw, JointState), self.h_ns)
        sample = v[2:]
        for value in sample:
            if not _isfinite(value):
                raise RejectedMessage("JointState has a non-finite value")
        k, r = divmod(v[0] * _NS + v[1], self.h_ns)
        if r or k < 0:
            raise RejectedMessage(f"stamp {v[0]}.{v[1]:09d} is not on the {self.h_ns} ns grid")
        return k, sample


class RawArrayReader:
    """``check_array`` on a serialised ``Float64MultiArray`` of ``columns``."""

    def __init__(self, columns: tuple[str, ...]) -> None:
        self.width = len(columns) - 1
        self._decode = array_layout(tuple(columns)).decode

    def __call__(self, raw: bytes) -> tuple[int, tuple[float, ...]]:
        """``(k, values)``; raises :class:`RejectedMessage`."""
        out = self.fast(raw)
        if out is None:
            return check_array(_deserialize(raw, Float64MultiArray), self.width)
        return out

    def fast(self, raw: bytes) -> tuple[int, tuple[float, ...]] | None:
        """:meth:`__call__` for a message of this layout's template; ``None`` for any other
        (which :meth:`__call__` deserialises)."""
        d = self._decode(raw)
        if d is None:
            return None
        values = d[1:]
        for value in values:
            if not _isfinite(value):
                raise RejectedMessage("Float64MultiArray has a non-finite value")
        kf = d[0]
        if not _isfinite(kf) or kf < 0 or kf != int(kf):
            raise RejectedMessage(f"sample index {kf!r} is not a whole number >= 0")
        return int(kf), values


class RawAppliedReader:
    """A serialised ``tau_applied``: ``[k, tau1, tau2, j_cmd]`` (protocol 2) or ``[k, tau1,
    tau2]`` (protocol 1) -> ``(k, (tau1, tau2))``; raises :class:`RejectedMessage`."""

    def __init__(self) -> None:
        self._new = RawArrayReader(APPLIED_COLUMNS)
        self._old = RawArrayReader(TORQUE_COLUMNS)

    def __call__(self, raw: bytes) -> tuple[int, tuple[float, ...]]:
        """``(k, (tau1, tau2))`` of either layout (both templates are tried before any
        message is deserialised: protocol-1 relays, the master's, would otherwise pay a
        ``deserialize_message`` per sample)."""
        out = self._new.fast(raw)
        if out is not None:
            return out[0], out[1][:2]
        out = self._old.fast(raw)
        if out is not None:
            return out
        try:
            k, v = self._new(raw)
        except RejectedMessage as exc:
            try:
                return self._old(raw)
            except RejectedMessage:
                raise exc from None
        return k, v[:2]


def stamp_checker(kind: str, columns: tuple[str, ...], h_ns: int) -> Callable[[bytes], int]:
    """``raw -> k h_ns`` with the graph consumers' reader of a ``joint_state`` or an
    ``array`` of ``columns`` (the recorder's ``validate``); raises :class:`RejectedMessage`."""
    read = RawJointStateReader(h_ns) if kind == "joint_state" else RawArrayReader(columns)

    def check(raw: bytes) -> int:
        return read(raw)[0] * h_ns

    return check


def raw_clock(ns: int) -> bytes:
    """Serialised ``rosgraph_msgs/Clock`` at ``ns`` nanoseconds."""
    return clock_layout().encode(divmod(ns, _NS))


def raw_clock_ns(raw: bytes) -> int:
    """Nanoseconds of a serialised ``Clock``."""
    v = clock_layout().decode(raw)
    if v is None:
        return clock_ns(_deserialize(raw, Clock))
    return v[0] * _NS + v[1]
