"""``info()``: what a bag holds (topics, types, counts, stamps, QoS, run configuration, CRCs).

Counts and stamps are those of the messages that can actually be read: the MCAP files are
streamed (:mod:`~ros_fdsmc.bag.scan`), not trusted from the metadata.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

from ros_fdsmc.bag.metadata import Bag, open_bag
from ros_fdsmc.bag.run_config import RUN_CONFIG_KEY, RUN_CONFIG_TOPIC, parse_run_config
from ros_fdsmc.bag.scan import Scan, scan_bag
from ros_fdsmc.bag.typestore import jazzy_typestore


@dataclasses.dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag.

    Attributes
    ----------
    name, msgtype : str
        Topic name and ROS 2 type.
    count : int
        Messages that can be read.
    serialization_format : str
        ``cdr`` for ROS 2.
    qos : list of dict
        Offered QoS profiles, policies as names (rosbag2 version-9 style).
    start_ns, end_ns : int or None
        First and last stamp of the topic, ns (``None`` without messages).
    """

    name: str
    msgtype: str
    count: int
    serialization_format: str
    qos: list[dict[str, Any]]
    start_ns: int | None
    end_ns: int | None


@dataclasses.dataclass(frozen=True)
class BagInfo:
    """Summary of a bag, as ``ros-fdsmc bag info`` prints it.

    Attributes
    ----------
    path : str
        The bag.
    files : list of str
        Its MCAP files.
    version : int or None
        rosbag2 metadata version (``None`` without ``metadata.yaml``).
    ros_distro : str or None
        ``ros_distro`` of the metadata.
    topics : list of TopicInfo
        Topics, sorted by name.
    message_count : int
        Messages that can be read, all topics.
    start_s, end_s, duration_s : float or None
        First stamp, last stamp and their difference, seconds.
    compression : str
        ``none``, or e.g. ``zstd (mcap chunks)``.
    custom_data : dict of str to str
        The metadata's ``custom_data``.
    run_config : dict or None
        The stored run configuration (``custom_data['run_config']`` or ``/run_config``).
    recovered : bool
        True if the bag was not closed properly and was read by recovery.
    warnings : list of str
        What recovery found and did.
    crcs : str
        ``present`` (every chunk, the data section and the summary carry a CRC-32),
        ``absent`` (a writer without CRCs, e.g. rosbags) or ``partial`` (some do); check
        them with :func:`ros_fdsmc.bag.verify.verify`.
    """

    path: str
    files: list[str]
    version: int | None
    ros_distro: str | None
    topics: list[TopicInfo]
    message_count: int
    start_s: float | None
    end_s: float | None
    duration_s: float | None
    compression: str
    custom_data: dict[str, str]
    run_config: dict[str, Any] | None
    recovered: bool
    warnings: list[str]
    crcs: str = "absent"

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-serialisable dict."""
        return dataclasses.asdict(self)


# -- steps of info() ------------------------------------------------------------
def _qos_names(text: str) -> list[dict[str, Any]]:
    if not text:
        return []
    try:
        return [dict(q) for q in dump_qos_v9(parse_qos(text))]  # type: ignore[arg-type]
    except (ReaderError, KeyError, TypeError, ValueError):
        return [{"unparsed": text}]


def _metadata_like(bag: Bag, scans: list[Scan], notes: list[str]) -> dict[str, Any]:
    """``metadata.yaml``, else the MCAP file's ``rosbag2`` record, else ``{}``."""
    if bag.metadata is not None:
        return bag.metadata
    stored = next((s.rosbag2_meta for s in scans if s.rosbag2_meta), None)
    if stored is None:
        return {}
    notes.append("metadata was taken from the MCAP file's rosbag2 record")
    return stored


def _topics(scans: list[Scan]) -> tuple[list[TopicInfo], tuple[int, bytes] | None]:
    """Topics merged over the files (sorted by name) and the latest ``/run_config`` payload."""
    per_topic: dict[str, dict[str, Any]] = {}
    run_config_raw: tuple[int, bytes] | None = None
    for scan in scans:
        for cid, ch in scan.channels.items():
            entry = per_topic.setdefault(
                ch.topic,
                {
                    "msgtype": scan.msgtype(cid),
                    "count": 0,
                    "fmt": ch.message_encoding,
                    "qos": _qos_names(ch.metadata.get("offered_qos_profiles", "")),
                    "first": None,
                    "last": None,
                },
            )
            entry["count"] += scan.counts.get(cid, 0)
            if cid in scan.first:
                f0, l0 = scan.first[cid], scan.last[cid]
                entry["first"] = f0 if entry["first"] is None else min(entry["first"], f0)
                entry["last"] = l0 if entry["last"] is None else max(entry["last"], l0)
        for cid, t, data in scan.messages:
            if scan.topic(cid) == RUN_CONFIG_TOPIC and (
                run_config_raw is None or t >= run_config_raw[0]
            ):
                run_config_raw = (t, data)
    topics = [
        TopicInfo(
            name=name,
            msgtype=e["msgtype"],
            count=e["count"],
            serialization_format=e["fmt"],
            qos=e["qos"],
            start_ns=e["first"],
            end_ns=e["last"],
        )
        for name, e in sorted(per_topic.items())
    ]
    return topics, run_config_raw


def _run_config(
    custom: dict[str, str], raw: tuple[int, bytes] | None, notes: list[str]
) -> dict[str, Any] | None:
    """The run configuration from ``custom_data``, else from the ``/run_config`` message."""
    run_config = None
    if RUN_CONFIG_KEY in custom:
        run_config = parse_run_config(custom[RUN_CONFIG_KEY])
        if run_config is None:
            notes.append("custom_data['run_config'] is neither JSON nor a YAML mapping")
    if run_config is None and raw is not None:
        try:
            store = jazzy_typestore()
            msg = store.deserialize_cdr(raw[1], "std_msgs/msg/String")
            run_config = parse_run_config(msg.data)
        except Exception as exc:  # noqa: BLE001 - any decoding failure is reported, not raised
            notes.append(f"the {RUN_CONFIG_TOPIC} message cannot be decoded ({exc})")
    return run_config


def _compression(scans: list[Scan]) -> str:
    """``none`` or the chunk compressions, e.g. ``zstd (mcap chunks)``."""
    found = set().union(*(s.compressions for s in scans))
    if found <= {""}:
        return "none"
    return ", ".join(sorted(c for c in found if c)) + " (mcap chunks)"


def crc_state(scans: list[Scan]) -> str:
    """``present``, ``absent`` or ``partial``: do chunks, data section and summary carry CRCs?

    A cut file (no DataEnd, no footer) counts its chunks only.
    """
    flags = []
    for s in scans:
        flags += [True] * s.chunks_with_crc + [False] * (s.chunks - s.chunks_with_crc)
        flags += [crc != 0 for crc in (s.data_crc, s.summary_crc) if crc is not None]
    if flags and all(flags):
        return "present"
    return "partial" if any(flags) else "absent"


def info(path: str | Path | Bag) -> BagInfo:
    """Summarise a bag: topics, types, counts, stamps, QoS, custom data and run configuration.

    Counts and stamps are those of the messages that can actually be read (the MCAP files are
    streamed, not trusted from the metadata). A bag that was not closed properly is read by
    recovery (``recovered=True``, explained in ``warnings``).

    Raises
    ------
    BagError
        See :func:`~ros_fdsmc.bag.metadata.open_bag`; also an MCAP file cut before any
        complete chunk.
    """
    bag = open_bag(path)
    scans, notes, recovered = scan_bag(bag, keep={RUN_CONFIG_TOPIC})
    meta_like = _metadata_like(bag, scans, notes)
    topics, run_config_raw = _topics(scans)
    firsts = [t.start_ns for t in topics if t.start_ns is not None]
    lasts = [t.end_ns for t in topics if t.end_ns is not None]
    custom = meta_like.get("custom_data") or {}
    custom = {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}
    run_config = _run_config(custom, run_config_raw, notes)
    version = meta_like.get("version")
    return BagInfo(
        path=str(bag.path),
        files=[str(f) for f in bag.files],
        version=version if isinstance(version, int) else None,
        ros_distro=meta_like.get("ros_distro"),
        topics=topics,
        message_count=sum(t.count for t in topics),
        start_s=min(firsts) * 1e-9 if firsts else None,
        end_s=max(lasts) * 1e-9 if lasts else None,
        duration_s=(max(lasts) - min(firsts)) * 1e-9 if firsts else None,
        compression=_compression(scans),
        custom_data=custom,
        run_config=run_config,
        recovered=recovered,
        warnings=notes,
        crcs=crc_state(scans),
    )
