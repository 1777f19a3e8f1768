"""Reading a bag's messages in stamp order, raw or deserialised, recovering cut bags.

A properly closed bag is read through its MCAP index (rosbags' reader); a bag that was not
closed properly is streamed (:mod:`~ros_fdsmc.bag.scan`), which yields every message of every
chunk written before the recorder died and warns with :class:`BagRecoveryWarning`. Anything
unusable raises one :class:`~ros_fdsmc.errors.BagError` with a one-line message.

Messages come out in stamp (log time) order; the whole selection is held in memory while it
is sorted, which suits this project's bags (tens of MB at most).

Opening (:mod:`~ros_fdsmc.bag.metadata`), :func:`info` (:mod:`~ros_fdsmc.bag.info`) and the
scan live in their own modules; their names stay importable from here.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from rosbags.typesys.store import Typestore

from ros_fdsmc.bag.info import BagInfo, TopicInfo, info
from ros_fdsmc.bag.metadata import Bag, open_bag
from ros_fdsmc.bag.scan import BagRecoveryWarning, Scan, scan_bag
from ros_fdsmc.bag.typestore import jazzy_typestore, typestore_for
from ros_fdsmc.errors import BagError

__all__ = [
    "Bag",
    "BagInfo",
    "BagRecoveryWarning",
    "TopicInfo",
    "info",
    "open_bag",
    "read_messages",
    "read_raw",
]


def _check_topics(scans: list[Scan], topics: Iterable[str] | None) -> set[str] | None:
    return _wanted({ch.topic for s in scans for ch in s.channels.values()}, topics)


def _wanted(available: set[str], topics: Iterable[str] | None) -> set[str] | None:
    """``topics`` as a set (None = all), or BagError naming the unknown ones."""
    if topics is None:
        return None
    if isinstance(topics, str):
        topics = [topics]
    wanted = set(topics)
    missing = sorted(wanted - available)
    if missing:
        raise BagError(
            f"topic {', '.join(missing)} is not in the bag; available: "
            f"{', '.join(sorted(available)) or 'none'}"
        )
    return wanted


def _read(
    bag: Bag, topics: Iterable[str] | None, skip_corrupt: bool = False
) -> tuple[list[Scan], list[tuple[int, int, int, int]]]:
    """Scan ``bag`` keeping the payloads of ``topics``; return scans and sorted rows."""
    scans, notes, recovered = scan_bag(bag, keep=None, skip_corrupt=skip_corrupt)
    wanted = _check_topics(scans, topics)
    if recovered and not skip_corrupt:
        warnings.warn("; ".join(notes), BagRecoveryWarning, stacklevel=3)
    rows: list[tuple[int, int, int, int]] = []  # (stamp, file, position, channel)
    for i, scan in enumerate(scans):
        rows.extend(
            (t, i, j, cid)
            for j, (cid, t, _d) in enumerate(scan.messages)
            if wanted is None or scan.topic(cid) in wanted
        )
    rows.sort()
    return scans, rows


def _indexed_rows(bag: Bag, topics: Iterable[str] | None, known_types=None):
    """Messages of a properly closed bag through its MCAP index (rosbags' reader): no full
    record scan. ``None`` when the bag was not closed properly or the index is unusable; then
    the callers fall back to the streaming scan (which also recovers truncated files)."""
    if bag.metadata is None:
        return None
    from rosbags.rosbag2 import Reader

    try:
        reader = Reader(bag.path)
        reader.open()
    except Exception:  # noqa: BLE001 - any failure: let the scanning path decide
        return None
    wanted = _wanted({c.topic for c in reader.connections}, topics)
    conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
    if known_types is not None and any(c.msgtype not in known_types for c in conns):
        reader.close()  # a type only the bag defines: the scanning path registers it
        return None

    def rows():
        try:
            for conn, stamp, raw in reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, stamp, raw
        except Exception as exc:  # noqa: BLE001 - a chunk CRC mismatch, or zstd failing on it
            raise BagError(
                f"{bag.path} is corrupt ({type(exc).__name__}: {exc}); "
                "`ros-fdsmc bag info --verify` names the chunk"
            ) from None
        finally:
            reader.close()

    return rows()


def read_raw(
    path: str | Path | Bag, topics: Iterable[str] | None = None, skip_corrupt: bool = False
) -> Iterator[tuple[str, str, int, bytes]]:
    """Yield ``(topic, msgtype, stamp_ns, raw_cdr_bytes)`` in stamp order.

    Parameters
    ----------
    path : str, Path or Bag
        The bag.
    topics : iterable of str, optional
        Only these topics (default: all).
    skip_corrupt : bool
        Stream the chunks and skip those failing their CRC, ignoring the summary (what
        ``--allow-corrupt`` reads; :func:`check_intact` says what is skipped).

    Raises
    ------
    BagError
        See :func:`open_bag`; a requested topic that is not in the bag (the message lists
        the available ones). Raised by the first ``next()``.

    Warns
    -----
    BagRecoveryWarning
        The bag was not closed properly; the recovered messages are yielded.
    """
    bag = open_bag(path)
    fast = None if skip_corrupt else _indexed_rows(bag, topics)
    if fast is not None:
        yield from fast
        return
    scans, rows = _read(bag, topics, skip_corrupt)
    for _t, i, j, cid in rows:
        scan = scans[i]
        _cid, t, data = scan.messages[j]
        yield scan.topic(cid), scan.msgtype(cid), t, data


def read_messages(
    path: str | Path | Bag, topics: Iterable[str] | None = None, skip_corrupt: bool = False
) -> Iterator[tuple[str, str, int, Any]]:
    """Yield ``(topic, msgtype, stamp_ns, message)`` in stamp order, deserialised.

    Messages are deserialised with rosbags' Jazzy typestore; types it lacks are registered
    from the definitions stored in the bag. Same errors, warning and ``skip_corrupt`` as
    :func:`read_raw`.
    """
    bag = open_bag(path)
    store = jazzy_typestore()
    fast = None if skip_corrupt else _indexed_rows(bag, topics, known_types=store.fielddefs)
    if fast is not None:
        for topic, msgtype, stamp, raw in fast:
            yield topic, msgtype, stamp, _deserialize(store, raw, msgtype, topic, stamp)
        return
    scans, rows = _read(bag, topics, skip_corrupt)
    bag_types = {
        s.schemas[ch.schema_id].name: s.schemas[ch.schema_id].data
        for s in scans
        for ch in s.channels.values()
        if ch.schema_id in s.schemas
    }
    store = typestore_for(bag_types)
    for _t, i, j, cid in rows:
        scan = scans[i]
        _cid, stamp, raw = scan.messages[j]
        topic, msgtype = scan.topic(cid), scan.msgtype(cid)
        yield topic, msgtype, stamp, _deserialize(store, raw, msgtype, topic, stamp)


def _deserialize(store: Typestore, raw: bytes, msgtype: str, topic: str, stamp: int) -> Any:
    try:
        return store.deserialize_cdr(raw, msgtype)
    except Exception as exc:  # noqa: BLE001 - any decoding failure becomes one BagError
        raise BagError(
            f"cannot deserialize a {msgtype} message of {topic} at {stamp} ns: {exc}"
        ) from None
