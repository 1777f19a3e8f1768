"""Open, validate, summarise and read rosbag2 bags with MCAP storage, recovering cut ones.

Every MCAP file is read with the ``mcap`` package's non-seeking :class:`~mcap.stream_reader.
StreamReader`, which needs neither the summary nor the footer; reading stops cleanly at the
first incomplete record. A bag whose recorder was killed (no ``metadata.yaml``, an MCAP file
without summary and footer) therefore yields every message of every chunk written before the
kill, and :func:`info` says so in ``warnings`` with ``recovered=True``. Anything unusable
raises one :class:`~ros_fdsmc.errors.BagError` with a one-line message.

Messages come out in stamp (log time) order; the whole selection is held in memory while it
is sorted, which suits this project's bags (tens of MB at most).
"""

from __future__ import annotations

import dataclasses
import json
import struct
import warnings
import zlib
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, BinaryIO

import yaml
import zstandard
from mcap.exceptions import McapError, RecordLengthLimitExceeded
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.store import Typestore

from ros_fdsmc.bag.writer import RUN_CONFIG_KEY, RUN_CONFIG_TOPIC, jazzy_typestore
from ros_fdsmc.errors import BagError

_MAGIC = b"\x89MCAP0\r\n"
_METADATA_KEY = "rosbag2_bagfile_information"


class BagRecoveryWarning(UserWarning):
    """Issued when messages are read from a bag that was not closed properly."""


# -- structures ------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Bag:
    """A validated bag on disk, before its MCAP files are scanned.

    Attributes
    ----------
    path : Path
        Bag directory (or the MCAP file itself when opened bare).
    files : tuple of Path
        MCAP files, in the order of ``metadata.yaml``'s ``relative_file_paths``.
    metadata : dict or None
        The ``rosbag2_bagfile_information`` mapping, ``None`` if ``metadata.yaml`` is absent.
    warnings : tuple of str
        Problems found while opening (e.g. a missing ``metadata.yaml``).
    """

    path: Path
    files: tuple[Path, ...]
    metadata: dict[str, Any] | None
    warnings: tuple[str, ...] = ()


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

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-serialisable dict."""
        return dataclasses.asdict(self)


# -- opening ---------------------------------------------------------------------------------
def _load_metadata(metapath: Path) -> dict[str, Any]:
    try:
        text = metapath.read_text(encoding="utf-8")
        doc = yaml.safe_load(text)
    except (OSError, UnicodeDecodeError) as exc:
        raise BagError(f"cannot read {metapath}: {exc}") from None
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BagError(f"{metapath} is corrupt (not valid YAML: {first})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get(_METADATA_KEY), dict):
        raise BagError(f"{metapath} is not rosbag2 metadata (no '{_METADATA_KEY}' mapping)")
    meta = doc[_METADATA_KEY]
    version = meta.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise BagError(f"{metapath} is not rosbag2 metadata (bad 'version': {version!r})")
    storage = meta.get("storage_identifier")
    if storage != "mcap":
        raise BagError(
            f"{metapath}: storage {storage!r} is not supported; ros_fdsmc reads MCAP bags "
            "(convert with `ros2 bag convert` or rosbags)"
        )
    files = meta.get("relative_file_paths")
    if not isinstance(files, list) or not files or not all(isinstance(f, str) for f in files):
        raise BagError(f"{metapath} is not rosbag2 metadata (bad 'relative_file_paths')")
    mode = str(meta.get("compression_mode") or "").lower()
    if mode not in ("", "none"):
        raise BagError(
            f"{metapath}: compression mode {mode!r} is not supported by ros_fdsmc (MCAP chunk "
            "compression is); read it with `ros2 bag` or rosbags' AnyReader"
        )
    topics = meta.get("topics_with_message_count", []) or []
    if not isinstance(topics, list):
        raise BagError(f"{metapath} is not rosbag2 metadata (bad 'topics_with_message_count')")
    return meta


def _check_magic(path: Path) -> None:
    try:
        with path.open("rb") as f:
            head = f.read(len(_MAGIC))
    except OSError as exc:
        raise BagError(f"cannot read {path}: {exc}") from None
    if len(head) < len(_MAGIC):
        raise BagError(f"{path} is truncated to {len(head)} bytes; nothing to recover")
    if head != _MAGIC:
        raise BagError(f"{path} is not an MCAP file (bad magic bytes)")


def open_bag(path: str | Path | Bag) -> Bag:
    """Validate a bag's layout and metadata; returns a :class:`Bag`.

    Parameters
    ----------
    path : str or Path
        A rosbag2 bag directory, or one MCAP file.

    Raises
    ------
    BagError
        The path is missing, is neither a directory nor an ``.mcap`` file, has no
        ``metadata.yaml`` and no ``.mcap`` file, has a corrupt or non-rosbag2
        ``metadata.yaml``, lacks an MCAP file it lists, or holds a file that is not MCAP.
    """
    if isinstance(path, Bag):
        return path
    path = Path(path)
    if not path.exists():
        raise BagError(f"bag {path} does not exist")
    notes: list[str] = []
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagError(f"{path} is neither a bag directory nor an .mcap file")
        metapath = path.parent / "metadata.yaml"
        meta = None
        if metapath.is_file():
            candidate = _load_metadata(metapath)
            if path.name in candidate["relative_file_paths"]:
                return open_bag(path.parent)
        _check_magic(path)
        return Bag(path, (path,), meta, ())
    if not path.is_dir():
        raise BagError(f"{path} is neither a bag directory nor an .mcap file")
    metapath = path / "metadata.yaml"
    if metapath.is_file():
        meta = _load_metadata(metapath)
        files = tuple(path / name for name in meta["relative_file_paths"])
        for file in files:
            if not file.is_file():
                listed = ", ".join(meta["relative_file_paths"])
                raise BagError(f"{file} is missing (metadata.yaml lists {listed})")
            if file.suffix != ".mcap":
                raise BagError(f"{file}: only uncompressed-file .mcap storage is supported")
    else:
        meta = None
        files = tuple(sorted(path.glob("*.mcap")))
        if not files:
            raise BagError(f"{path} is not a rosbag2 bag: no metadata.yaml and no .mcap file")
        notes.append(
            "metadata.yaml is missing: the bag was not closed properly (recorder killed?)"
        )
    for file in files:
        _check_magic(file)
    return Bag(path, files, meta, tuple(notes))


# -- scanning --------------------------------------------------------------------------------
class _WholeReads:
    """File wrapper whose ``read(n)`` returns exactly ``n`` bytes or ``b''``.

    The mcap stream reader raises ``EndOfFile`` on an empty read only; a short read at a cut
    would otherwise become a short record. This makes any cut an ``EndOfFile``.
    """

    def __init__(self, f: BinaryIO) -> None:
        self._f = f
        self.pos = 0
        self.cut = False

    def read(self, n: int = -1) -> bytes:
        data = self._f.read(n)
        if n >= 0 and len(data) < n:
            self.cut = True
            return b""
        self.pos += len(data)
        return data


@dataclasses.dataclass
class _Scan:
    """What streaming one MCAP file found."""

    path: Path
    schemas: dict[int, Schema] = dataclasses.field(default_factory=dict)
    channels: dict[int, Channel] = dataclasses.field(default_factory=dict)
    counts: dict[int, int] = dataclasses.field(default_factory=dict)
    first: dict[int, int] = dataclasses.field(default_factory=dict)
    last: dict[int, int] = dataclasses.field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = dataclasses.field(default_factory=list)
    rosbag2_meta: dict[str, Any] | None = None
    compressions: set[str] = dataclasses.field(default_factory=set)
    complete: bool = False
    problem: str | None = None
    size: int = 0
    good_bytes: int = 0

    def topic(self, channel_id: int) -> str:
        return self.channels[channel_id].topic

    def msgtype(self, channel_id: int) -> str:
        ch = self.channels[channel_id]
        schema = self.schemas.get(ch.schema_id)
        return schema.name if schema is not None else ""


_STREAM_ERRORS = (
    McapError,
    struct.error,
    ValueError,
    KeyError,
    EOFError,
    zstandard.ZstdError,
    zlib.error,
    MemoryError,
    UnicodeDecodeError,
)


def _take(scan: _Scan, rec: Any, keep: set[str] | None, keep_ids: set[int]) -> None:
    """Account for one MCAP record in ``scan``."""
    if isinstance(rec, Message):
        cid = rec.channel_id
        if cid not in scan.channels:
            return  # message of a channel never declared: unusable
        scan.counts[cid] += 1
        t = rec.log_time
        scan.first[cid] = min(scan.first.get(cid, t), t)
        scan.last[cid] = max(scan.last.get(cid, t), t)
        if cid in keep_ids:
            scan.messages.append((cid, t, rec.data))
    elif isinstance(rec, Channel):
        scan.channels[rec.id] = rec
        scan.counts.setdefault(rec.id, 0)
        if keep is None or rec.topic in keep:
            keep_ids.add(rec.id)
    elif isinstance(rec, Schema):
        scan.schemas[rec.id] = rec
    elif isinstance(rec, Metadata) and rec.name == "rosbag2":
        try:
            doc = yaml.safe_load(rec.metadata.get("serialized_metadata", ""))
        except yaml.YAMLError:
            doc = None
        scan.rosbag2_meta = doc if isinstance(doc, dict) else None
    elif isinstance(rec, Footer):
        scan.complete = True


def _scan(path: Path, keep: set[str] | None) -> _Scan:
    """Stream one MCAP file; keep the payloads of topics in ``keep`` (all if ``None``)."""
    scan = _Scan(path, size=path.stat().st_size)
    keep_ids: set[int] = set()
    with path.open("rb") as f:
        src = _WholeReads(f)
        reader = StreamReader(src, emit_chunks=True, record_size_limit=scan.size)
        try:
            for top in reader.records:
                if isinstance(top, Chunk):
                    scan.compressions.add(top.compression)
                    records: Iterable[Any] = breakup_chunk(top)
                else:
                    records = (top,)
                for rec in records:
                    _take(scan, rec, keep, keep_ids)
                scan.good_bytes = src.pos
        except RecordLengthLimitExceeded:
            src.cut = True  # a record longer than the whole file: it runs past the cut
        except _STREAM_ERRORS as exc:
            if not src.cut:
                scan.problem = f"corrupt record after byte {scan.good_bytes} ({exc})"
    if not scan.complete and scan.problem is None:
        scan.problem = (
            f"cut at byte {scan.size}, last complete record ends at byte {scan.good_bytes}, "
            "no summary/footer"
        )
    return scan


def _scan_bag(bag: Bag, keep: set[str] | None) -> tuple[list[_Scan], list[str], bool]:
    scans = [_scan(file, keep) for file in bag.files]
    notes = list(bag.warnings)
    recovered = bag.metadata is None and bag.path.is_dir()
    for scan in scans:
        if scan.complete:
            continue
        recovered = True
        n = sum(scan.counts.values())
        if not scan.channels:
            raise BagError(
                f"{scan.path} is truncated before its first complete chunk ({scan.problem}); "
                "no message can be recovered"
            )
        notes.append(
            f"{scan.path.name} was not closed properly ({scan.problem}); "
            f"{n} complete message{'' if n == 1 else 's'} recovered"
        )
    if bag.metadata is not None:
        listed = bag.metadata.get("message_count")
        found = sum(sum(s.counts.values()) for s in scans)
        if isinstance(listed, int) and listed != found:
            notes.append(f"metadata.yaml lists {listed} messages but {found} could be read")
    return scans, notes, recovered


# -- info ------------------------------------------------------------------------------------
def _qos_names(text: str) -> list[dict[str, Any]]:
    if not text:
        return []
    try:
        return [dict(q) for q in dump_qos_v9(parse_qos(text))]  # type: ignore[arg-type]
    except (ReaderError, KeyError, TypeError, ValueError):
        return [{"unparsed": text}]


def _parse_config(text: str) -> dict[str, Any] | None:
    try:
        doc = json.loads(text)
    except ValueError:
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError:
            return None
    return doc if isinstance(doc, dict) else None


def info(path: str | Path | Bag) -> BagInfo:
    """Summarise a bag: topics, types, counts, stamps, QoS, custom data and run configuration.

    Counts and stamps are those of the messages that can actually be read (the MCAP files are
    streamed, not trusted from the metadata). A bag that was not closed properly is read by
    recovery (``recovered=True``, explained in ``warnings``).

    Raises
    ------
    BagError
        See :func:`open_bag`; also an MCAP file cut before any complete chunk.
    """
    bag = open_bag(path)
    scans, notes, recovered = _scan_bag(bag, keep={RUN_CONFIG_TOPIC})
    meta = bag.metadata
    if meta is None:
        stored = next((s.rosbag2_meta for s in scans if s.rosbag2_meta), None)
        if stored is not None:
            meta_like: dict[str, Any] = stored
            notes.append("metadata was taken from the MCAP file's rosbag2 record")
        else:
            meta_like = {}
    else:
        meta_like = meta

    per_topic: dict[str, dict[str, Any]] = {}
    run_config_raw: tuple[int, bytes] | None = None
    compression: set[str] = set()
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
        compression |= scan.compressions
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
    firsts = [t.start_ns for t in topics if t.start_ns is not None]
    lasts = [t.end_ns for t in topics if t.end_ns is not None]
    start = min(firsts) * 1e-9 if firsts else None
    end = max(lasts) * 1e-9 if lasts else None
    duration = (max(lasts) - min(firsts)) * 1e-9 if firsts else None

    custom = meta_like.get("custom_data") or {}
    custom = {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}
    run_config = None
    if RUN_CONFIG_KEY in custom:
        run_config = _parse_config(custom[RUN_CONFIG_KEY])
        if run_config is None:
            notes.append("custom_data['run_config'] is neither JSON nor a YAML mapping")
    if run_config is None and run_config_raw is not None:
        try:
            store = jazzy_typestore()
            msg = store.deserialize_cdr(run_config_raw[1], "std_msgs/msg/String")
            run_config = _parse_config(msg.data)
        except Exception as exc:  # noqa: BLE001 - any decoding failure is reported, not raised
            notes.append(f"the {RUN_CONFIG_TOPIC} message cannot be decoded ({exc})")
    comp = "none" if compression <= {""} else ", ".join(sorted(c for c in compression if c))
    if comp != "none":
        comp += " (mcap chunks)"
    version = meta_like.get("version")
    return BagInfo(
        path=str(bag.path),
        files=[str(f) for f in bag.files],
        version=version if isinstance(version, int) else None,
        ros_distro=meta_like.get("ros_distro"),
        topics=topics,
        message_count=sum(t.count for t in topics),
        start_s=start,
        end_s=end,
        duration_s=duration,
        compression=comp,
        custom_data=custom,
        run_config=run_config,
        recovered=recovered,
        warnings=notes,
    )


# -- reading ---------------------------------------------------------------------------------
def _check_topics(scans: list[_Scan], topics: Iterable[str] | None) -> set[str] | None:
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
    bag: Bag, topics: Iterable[str] | None
) -> tuple[list[_Scan], list[tuple[int, int, int, int]]]:
    """Scan ``bag`` keeping the payloads of ``topics``; return scans and sorted rows."""
    scans, notes, recovered = _scan_bag(bag, keep=None)
    wanted = _check_topics(scans, topics)
    if recovered:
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
        finally:
            reader.close()

    return rows()


def read_raw(
    path: str | Path | Bag, topics: Iterable[str] | None = None
) -> Iterator[tuple[str, str, int, bytes]]:
    """Yield ``(topic, msgtype, stamp_ns, raw_cdr_bytes)`` in stamp order.

    Parameters
    ----------
    path : str, Path or Bag
        The bag.
    topics : iterable of str, optional
        Only these topics (default: all).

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
    fast = _indexed_rows(bag, topics)
    if fast is not None:
        yield from fast
        return
    scans, rows = _read(bag, topics)
    for _t, i, j, cid in rows:
        scan = scans[i]
        _cid, t, data = scan.messages[j]
        yield scan.topic(cid), scan.msgtype(cid), t, data


def _typestore_for(bag_types: Mapping[str, bytes]) -> Typestore:
    store = jazzy_typestore()
    missing = {name: data for name, data in bag_types.items() if name not in store.fielddefs}
    if missing:
        from rosbags.typesys import Stores, get_typestore

        store = get_typestore(Stores.EMPTY)
        store.register(jazzy_typestore().fielddefs)
        for name, data in missing.items():
            try:
                store.register(get_types_from_msg(data.decode(), name))
            except Exception as exc:  # noqa: BLE001 - report any parse failure as BagError
                raise BagError(f"cannot register message type {name} from the bag: {exc}") from None
    return store


def read_messages(
    path: str | Path | Bag, topics: Iterable[str] | None = None
) -> Iterator[tuple[str, str, int, Any]]:
    """Yield ``(topic, msgtype, stamp_ns, message)`` in stamp order, deserialised.

    Messages are deserialised with rosbags' Jazzy typestore; types it lacks are registered
    from the definitions stored in the bag. Same errors and warning as :func:`read_raw`.
    """
    bag = open_bag(path)
    store = jazzy_typestore()
    fast = _indexed_rows(bag, topics, known_types=store.fielddefs)
    if fast is not None:
        for topic, msgtype, stamp, raw in fast:
            yield topic, msgtype, stamp, _deserialize(store, raw, msgtype, topic, stamp)
        return
    scans, rows = _read(bag, topics)
    bag_types = {
        s.schemas[ch.schema_id].name: s.schemas[ch.schema_id].data
        for s in scans
        for ch in s.channels.values()
        if ch.schema_id in s.schemas
    }
    store = _typestore_for(bag_types)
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
