"""Streaming MCAP files record by record, recovering the complete chunks of cut files.

Every MCAP file is read with the ``mcap`` package's non-seeking :class:`~mcap.stream_reader.
StreamReader`, which needs neither the summary nor the footer; reading stops cleanly at the
first incomplete record. A bag whose recorder was killed (no ``metadata.yaml``, an MCAP file
without summary and footer) therefore yields every message of every chunk written before the
kill. :func:`scan_bag` says so in its notes and its ``recovered`` flag.
"""

from __future__ import annotations

import dataclasses
import struct
import zlib
from collections.abc import Iterable
from pathlib import Path
from typing import Any, BinaryIO

import yaml
import zstandard
from mcap.exceptions import McapError, RecordLengthLimitExceeded
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from ros_fdsmc.bag.metadata import Bag
from ros_fdsmc.errors import BagError


class BagRecoveryWarning(UserWarning):
    """Issued when messages are read from a bag that was not closed properly."""


class WholeReads:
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
class Scan:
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
    chunks: int = 0
    chunks_with_crc: int = 0
    data_crc: int | None = None
    summary_crc: int | None = None
    skipped: list[str] = dataclasses.field(default_factory=list)

    def topic(self, channel_id: int) -> str:
        return self.channels[channel_id].topic

    def msgtype(self, channel_id: int) -> str:
        ch = self.channels[channel_id]
        schema = self.schemas.get(ch.schema_id)
        return schema.name if schema is not None else ""


STREAM_ERRORS = (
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


def _take(scan: Scan, rec: Any, keep: set[str] | None, keep_ids: set[int]) -> None:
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
    elif isinstance(rec, DataEnd):
        scan.data_crc = rec.data_section_crc
    elif isinstance(rec, Footer):
        scan.summary_crc = rec.summary_crc
        scan.complete = True


def uncompressed(chunk: Chunk) -> bytes:
    """The records of ``chunk``, decompressed (``""`` or ``zstd``)."""
    if chunk.compression == "zstd":
        return zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size
        )
    if chunk.compression == "":
        return chunk.data
    raise ValueError(f"compression {chunk.compression!r} is not supported")


def chunk_fault(chunk: Chunk) -> str | None:
    """Why ``chunk`` is corrupt (size, CRC-32 of its records, decompression), or None.

    The check of ``bag info --verify`` (:mod:`ros_fdsmc.bag.verify`) and of reading with
    ``skip_corrupt``. A CRC of 0 means "not computed" and is not checked.
    """
    try:
        data = uncompressed(chunk)
    except STREAM_ERRORS as exc:
        return f"{type(exc).__name__}: {exc}"
    if len(data) != chunk.uncompressed_size:
        return f"{len(data)} bytes instead of {chunk.uncompressed_size}"
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        return "CRC mismatch"
    return None


def scan_file(path: Path, keep: set[str] | None, skip_corrupt: bool = False) -> Scan:
    """Stream one MCAP file; keep the payloads of topics in ``keep`` (all if ``None``).

    ``skip_corrupt``: chunks that fail their CRC are skipped (named in ``Scan.skipped``); of
    the summary section only the schemas and channels the data section did not declare are
    taken (a skipped chunk may have held them), nothing else (its index and statistics may be
    the corrupt bytes; every message is in the data section).
    """
    scan = Scan(path, size=path.stat().st_size)
    keep_ids: set[int] = set()
    with path.open("rb") as f:
        src = WholeReads(f)
        reader = StreamReader(src, emit_chunks=True, record_size_limit=scan.size)
        start = 8  # after the magic
        in_summary, orphans = False, []
        try:
            for top in reader.records:
                if isinstance(top, Chunk):
                    scan.compressions.add(top.compression)
                    scan.chunks += 1
                    scan.chunks_with_crc += top.uncompressed_crc != 0
                    fault = chunk_fault(top) if skip_corrupt else None
                    if fault:
                        scan.skipped.append(f"{path.name} chunk #{scan.chunks - 1} at byte "
                                            f"{start} ({fault})")
                        records: Iterable[Any] = ()
                    else:
                        records = breakup_chunk(top)
                elif skip_corrupt and (in_summary or isinstance(top, DataEnd)):
                    in_summary = True  # only declarations the data section lacks, and the end
                    known = scan.schemas if isinstance(top, Schema) else scan.channels
                    fresh = isinstance(top, Schema | Channel) and top.id not in known
                    records = (top,) if fresh or isinstance(top, Footer) else ()
                else:
                    records = (top,)
                for rec in records:
                    if (skip_corrupt and isinstance(rec, Message)
                            and rec.channel_id not in scan.channels):
                        orphans.append(rec)  # its channel may be declared in the summary
                        continue
                    _take(scan, rec, keep, keep_ids)
                scan.good_bytes = start = src.pos
        except RecordLengthLimitExceeded:
            src.cut = True  # a record longer than the whole file: it runs past the cut
        except STREAM_ERRORS as exc:
            if not src.cut:
                scan.problem = f"corrupt record after byte {scan.good_bytes} ({exc})"
    for rec in orphans:  # messages whose channel only the summary declared
        _take(scan, rec, keep, keep_ids)
    if not scan.complete and scan.problem is None:
        scan.problem = (
            f"cut at byte {scan.size}, last complete record ends at byte {scan.good_bytes}, "
            "no summary/footer"
        )
    return scan


def scan_bag(bag: Bag, keep: set[str] | None,
             skip_corrupt: bool = False) -> tuple[list[Scan], list[str], bool]:
    """Scan every file of ``bag`` (:func:`scan_file`); notes on what was recovered."""
    scans = [scan_file(file, keep, skip_corrupt) for file in bag.files]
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
    if bag.metadata is not None and not skip_corrupt:
        listed = bag.metadata.get("message_count")
        found = sum(sum(s.counts.values()) for s in scans)
        if isinstance(listed, int) and listed != found:
            notes.append(f"metadata.yaml lists {listed} messages but {found} could be read")
    return scans, notes, recovered
