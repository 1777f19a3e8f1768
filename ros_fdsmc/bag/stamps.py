"""Bag stamps read straight from CDR bytes (no deserialisation, no rclpy).

A *stamp function* maps a message's raw CDR bytes to its bag stamp in nanoseconds, or ``None``
(then the recorder uses the receive time). The policies of ``docs/bags.md`` (*Recorder*):

``header``
    The leading ``builtin_interfaces/Time``: ``header.stamp`` of Header-led types
    (``sensor_msgs/JointState``) and ``clock`` of ``rosgraph_msgs/Clock``; CDR bytes 4–12.
``data0``
    ``data[0]`` of a ``std_msgs/Float64MultiArray``, in seconds.
``index:H_NS``
    ``round(data[0]) * H_NS``: ``data[0]`` is the sample index ``k`` (the graph's torques and
    diagnostics), ``H_NS`` the control period in integer nanoseconds.
``receive``
    ``None``: the node clock at reception.
``auto``
    ``header`` for types that start with a Header or a Time, ``receive`` otherwise.

The ``data[0]`` layout is parsed in one place, :func:`data0_offset`.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from typing import Any

from ros_fdsmc.errors import ParameterError

#: A function mapping a message's raw CDR bytes to its bag stamp in ns, or None.
StampFunction = Callable[[bytes], int | None]

_LE_TIME = struct.Struct("<iI").unpack_from
_BE_TIME = struct.Struct(">iI").unpack_from
_U32 = {"<": struct.Struct("<I").unpack_from, ">": struct.Struct(">I").unpack_from}
_F64 = {"<": struct.Struct("<d").unpack_from, ">": struct.Struct(">d").unpack_from}
_LE_F64 = _F64["<"]


def stamp_from_header(raw: bytes) -> int | None:
    """Stamp of a message that starts with a ``builtin_interfaces/Time``, ns.

    That is ``header.stamp`` of Header-led types and ``clock`` of ``rosgraph_msgs/Clock``:
    ``int32 sec`` and ``uint32 nanosec`` at bytes 4–12 of the CDR buffer.
    """
    if len(raw) < 12:
        return None
    sec, nsec = (_LE_TIME if raw[1] & 1 else _BE_TIME)(raw, 4)
    stamp = sec * 1_000_000_000 + nsec
    return stamp if stamp >= 0 else None


def data0_offset(raw: bytes) -> tuple[str, int] | None:
    """Byte order (``'<'`` or ``'>'``) and byte offset of ``data[0]`` in a CDR
    ``std_msgs/Float64MultiArray``; None if the array is empty or the buffer too short.

    CDR (offsets after the 4-byte encapsulation header, whose byte 1 bit 0 is the byte
    order): ``uint32 ndim``; per dim ``string label`` (uint32 length incl. NUL, bytes, pad to
    4) and ``uint32 size, stride``; ``uint32 data_offset``; ``uint32 n``; pad to 8; doubles.
    """
    if len(raw) < 8:
        return None
    e = "<" if raw[1] & 1 else ">"
    u32 = _U32[e]
    try:
        (ndim,) = u32(raw, 4)
        pos = 4
        for _ in range(ndim):
            pos = (pos + 3) & ~3
            (strlen,) = u32(raw, 4 + pos)
            pos = ((pos + 4 + strlen + 3) & ~3) + 8  # label, then size and stride
        pos = ((pos + 3) & ~3) + 4  # data_offset
        (n,) = u32(raw, 4 + pos)
    except struct.error:
        return None
    offset = 4 + ((pos + 4 + 7) & ~7)
    return (e, offset) if n > 0 and len(raw) >= offset + 8 else None


def data0(raw: bytes) -> float | None:
    """``data[0]`` of a CDR ``std_msgs/Float64MultiArray`` (either byte order), or None."""
    where = data0_offset(raw)
    return None if where is None else _F64[where[0]](raw, where[1])[0]


def stamp_from_data0(raw: bytes) -> int | None:
    """``data[0]`` (seconds) of a CDR ``std_msgs/Float64MultiArray``, as ns; None if empty."""
    value = data0(raw)
    if value is None or not math.isfinite(value) or value < 0:
        return None
    return round(value * 1e9)


def stamp_from_index(h_ns: int) -> StampFunction:
    """Stamp ``round(data[0]) * h_ns`` of a Float64MultiArray whose ``data[0]`` is a sample index.

    A topic's messages share one layout, so the function remembers the bytes in front of
    ``data[0]`` of the last little-endian message it parsed: a message that starts with the
    same bytes has ``data[0]`` at the same offset (one ``bytes.startswith`` and one
    ``unpack_from``); any other message is parsed by :func:`data0_offset`.
    """
    isfinite = math.isfinite
    cache: list[Any] = [b"\xff", 0]  # prefix (never matches a CDR header), offset

    def stamp(raw: bytes) -> int | None:
        if raw.startswith(cache[0]):
            k = _LE_F64(raw, cache[1])[0]
        else:
            where = data0_offset(raw)
            if where is None:
                return None
            e, offset = where
            if e == "<":
                cache[0], cache[1] = bytes(raw[:offset]), offset
            k = _F64[e](raw, offset)[0]
        if not isfinite(k) or k < 0:
            return None
        return round(k) * h_ns

    return stamp


STAMP_POLICIES: dict[str, StampFunction | None] = {
    "header": stamp_from_header,
    "data0": stamp_from_data0,
    "receive": None,
}


def auto_stamp_function(msgtype: str) -> StampFunction | None:
    """The ``auto`` policy: :func:`stamp_from_header` if ``msgtype`` starts with a Header/Time."""
    from ros_fdsmc.bag.writer import jazzy_typestore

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
    """Parse ``['/topic=policy', ...]`` into stamp functions (None = receive time).

    Raises
    ------
    ParameterError
        A malformed entry (naming it and the allowed policies).
    """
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
