"""``verify()``: check every CRC of a bag's MCAP files and its message counts.

For each MCAP file, every record is streamed (the ``mcap`` package's
:class:`~mcap.stream_reader.StreamReader`, CRC checks of its own off so that the first bad
chunk can be named) and

- every chunk's records are decompressed and their CRC-32 (``zlib.crc32``, as in the MCAP
  specification) compared with the chunk's ``uncompressed_crc``;
- the CRC-32 of the data section (magic up to the DataEnd record) with DataEnd's
  ``data_section_crc``, and that of the summary (summary start up to the footer's CRC field)
  with the footer's ``summary_crc``;
- the messages counted per channel with the summary's Statistics record, and per topic with
  ``metadata.yaml``'s ``topics_with_message_count`` and ``message_count``;
- in a bag of the node graph (a run configuration with ``protocol_version``), the graph's own
  invariants (:mod:`ros_fdsmc.bag.protocol_check`: one message per index per stream, indices
  contiguous, stamps ``k h``, applied torques equal to the commands they name).

A CRC of 0 means "not computed" (MCAP specification): bags written without CRCs (rosbags, or
this project before CRCs) verify as ``crcs='absent'``, with their counts still checked.
"""

from __future__ import annotations

import dataclasses
import io
import zlib
from collections import Counter
from pathlib import Path
from typing import Any

from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Statistics
from mcap.stream_reader import StreamReader, breakup_chunk

from ros_fdsmc.bag.metadata import Bag, open_bag
from ros_fdsmc.bag.scan import STREAM_ERRORS, WholeReads, chunk_fault
from ros_fdsmc.errors import BagError

_FOOTER_CRC_OFFSET = 1 + 8 + 8 + 8  # opcode, length, summary_start, summary_offset_start


@dataclasses.dataclass(frozen=True)
class VerifyReport:
    """What :func:`verify` found.

    Attributes
    ----------
    path : str
        The bag.
    ok : bool
        No CRC mismatch, no corrupt or missing record, every count consistent, and (graph
        bags) no violation of the protocol.
    crcs : str
        ``present`` (every chunk, data section and summary has a CRC), ``absent`` or
        ``partial``.
    chunks, chunks_checked : int
        Chunks found, and chunks whose CRC was checked (non-zero CRC).
    message_count : int
        Messages counted in intact chunks, all files.
    first_corrupt_chunk : str or None
        E.g. ``'r.mcap chunk #3 at byte 41250'``, ``None`` if every chunk is intact.
    problems : list of str
        One line per problem, in file order.
    """

    path: str
    ok: bool
    crcs: str
    chunks: int
    chunks_checked: int
    message_count: int
    first_corrupt_chunk: str | None
    problems: list[str]

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-serialisable dict."""
        return dataclasses.asdict(self)


@dataclasses.dataclass
class _FileCheck:
    """State of checking one MCAP file."""

    name: str
    buf: bytes
    chunks: int = 0
    checked: int = 0
    crc_flags: list[bool] = dataclasses.field(default_factory=list)
    counts: Counter = dataclasses.field(default_factory=Counter)
    topics: dict[int, str] = dataclasses.field(default_factory=dict)
    statistics: Statistics | None = None
    footer_seen: bool = False
    first_corrupt: str | None = None
    problems: list[str] = dataclasses.field(default_factory=list)


def _check_chunk(fc: _FileCheck, chunk: Chunk, start: int) -> None:
    """Check one chunk's CRC and count its messages (only if it is intact)."""
    where = f"{fc.name} chunk #{fc.chunks} at byte {start}"
    fc.chunks += 1
    fc.crc_flags.append(chunk.uncompressed_crc != 0)
    fc.checked += chunk.uncompressed_crc != 0
    reason = chunk_fault(chunk)
    try:
        records = [] if reason else list(breakup_chunk(chunk))
    except STREAM_ERRORS as exc:
        reason, records = f"{type(exc).__name__}: {exc}", []
    if reason:
        fc.problems.append(f"{where} is corrupt ({reason})")
        fc.first_corrupt = fc.first_corrupt or where
        return
    for rec in records:
        if isinstance(rec, Message):
            fc.counts[rec.channel_id] += 1
        elif isinstance(rec, Channel):
            fc.topics[rec.id] = rec.topic


def _check_section_crc(fc: _FileCheck, what: str, stored: int, start: int, end: int) -> None:
    fc.crc_flags.append(stored != 0)
    if stored and zlib.crc32(fc.buf[start:end]) != stored:
        fc.problems.append(f"{fc.name}: {what} CRC mismatch (bytes {start}..{end})")


def _check_file(path: Path) -> _FileCheck:
    """Stream one MCAP file, checking CRCs; counts go to ``counts`` per channel id."""
    fc = _FileCheck(path.name, path.read_bytes())
    src = WholeReads(io.BytesIO(fc.buf))
    reader = StreamReader(src, emit_chunks=True, record_size_limit=len(fc.buf))
    start = 8  # after the magic
    try:
        for rec in reader.records:
            if isinstance(rec, Chunk):
                _check_chunk(fc, rec, start)
            elif isinstance(rec, Channel):
                fc.topics.setdefault(rec.id, rec.topic)
            elif isinstance(rec, DataEnd):
                _check_section_crc(fc, "data section", rec.data_section_crc, 0, start)
            elif isinstance(rec, Statistics):
                fc.statistics = rec
            elif isinstance(rec, Footer):
                fc.footer_seen = True
                begin = rec.summary_start or start
                crc_end = start + _FOOTER_CRC_OFFSET
                _check_section_crc(fc, "summary", rec.summary_crc, begin, crc_end)
            start = src.pos
    except STREAM_ERRORS as exc:
        fc.problems.append(f"{fc.name}: corrupt record at byte {start} ({exc})")
    if not fc.footer_seen and not any("corrupt record" in p for p in fc.problems):
        fc.problems.append(f"{fc.name}: cut at byte {len(fc.buf)}, no summary/footer")
    if fc.statistics is not None:
        _check_statistics(fc, fc.statistics)
    return fc


def _check_statistics(fc: _FileCheck, stats: Statistics) -> None:
    if stats.message_count != sum(fc.counts.values()) and fc.first_corrupt is None:
        fc.problems.append(
            f"{fc.name}: summary lists {stats.message_count} messages, "
            f"{sum(fc.counts.values())} found in the chunks"
        )
    for cid, n in sorted(stats.channel_message_counts.items()):
        if fc.counts.get(cid, 0) != n and fc.first_corrupt is None:
            fc.problems.append(
                f"{fc.name}: summary lists {n} messages on {fc.topics.get(cid, cid)}, "
                f"{fc.counts.get(cid, 0)} found"
            )


def _check_metadata(bag: Bag, per_topic: Counter, problems: list[str]) -> None:
    """Compare the counted messages with ``metadata.yaml``'s counts."""
    if bag.metadata is None:
        return
    listed = bag.metadata.get("message_count")
    if isinstance(listed, int) and listed != sum(per_topic.values()):
        problems.append(
            f"metadata.yaml lists {listed} messages, {sum(per_topic.values())} found"
        )
    for entry in bag.metadata.get("topics_with_message_count") or []:
        try:
            name, n = entry["topic_metadata"]["name"], int(entry["message_count"])
        except (KeyError, TypeError, ValueError):
            problems.append(f"metadata.yaml has a malformed topic entry {entry!r}")
            continue
        if per_topic.get(name, 0) != n:
            problems.append(
                f"metadata.yaml lists {n} messages on {name}, {per_topic.get(name, 0)} found"
            )


def _check_protocol(bag: Bag) -> list[str]:
    """:func:`~ros_fdsmc.bag.protocol_check.protocol_problems` of a graph bag."""
    import warnings

    from ros_fdsmc.bag.info import info
    from ros_fdsmc.bag.protocol_check import protocol_problems

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a recovered bag: said by bag info already
        summary = info(bag)
        return protocol_problems(bag, summary.run_config, [t.name for t in summary.topics])


def verify(path: str | Path | Bag) -> VerifyReport:
    """Check every CRC (chunks, data section, summary) and the message counts of a bag.

    Parameters
    ----------
    path : str, Path or Bag
        The bag (directory or one MCAP file).

    Returns
    -------
    VerifyReport
        ``ok`` is false on any mismatch; ``first_corrupt_chunk`` names the first bad chunk.

    Raises
    ------
    BagError
        The bag cannot be opened (see :func:`~ros_fdsmc.bag.metadata.open_bag`).
    """
    bag = open_bag(path)
    checks = [_check_file(file) for file in bag.files]
    per_topic: Counter = Counter()
    for fc in checks:
        for cid, n in fc.counts.items():
            per_topic[fc.topics.get(cid, str(cid))] += n
    problems = [p for fc in checks for p in fc.problems]
    if not any(fc.first_corrupt for fc in checks):
        _check_metadata(bag, per_topic, problems)
        if not problems:  # the data is sound: does it keep the graph's protocol?
            problems += _check_protocol(bag)
    flags = [f for fc in checks for f in fc.crc_flags]
    crcs = "present" if flags and all(flags) else ("partial" if any(flags) else "absent")
    return VerifyReport(
        path=str(bag.path),
        ok=not problems,
        crcs=crcs,
        chunks=sum(fc.chunks for fc in checks),
        chunks_checked=sum(fc.checked for fc in checks),
        message_count=sum(per_topic.values()),
        first_corrupt_chunk=next((fc.first_corrupt for fc in checks if fc.first_corrupt), None),
        problems=problems,
    )


def _is_corruption(problem: str) -> bool:
    """A problem of :func:`verify` that means damaged bytes (not a cut
    file or a count, which the reader recovers or reports itself)."""
    return "CRC mismatch" in problem or " is corrupt" in problem or "corrupt record" in problem


def check_intact(path: str | Path | Bag, allow_corrupt: bool = False) -> list[str]:
    """Refuse a bag whose bytes fail their CRCs (:func:`verify`).

    Parameters
    ----------
    path : str, Path or Bag
        The bag.
    allow_corrupt : bool
        Go on anyway: read with ``skip_corrupt=True`` (corrupt chunks skipped, the summary
        ignored).

    Returns
    -------
    list of str
        What will be skipped (one line each), empty for an intact bag.

    Raises
    ------
    BagError
        A corrupt chunk, data section or summary and not ``allow_corrupt``: one line naming
        the first.
    """
    report = verify(path)
    bad = [p for p in report.problems if _is_corruption(p)]
    if not bad:
        return []
    if not allow_corrupt:
        more = f" (and {len(bad) - 1} more problem{'s' * (len(bad) > 2)})" if len(bad) > 1 else ""
        raise BagError(f"bag {report.path} fails its CRC check: {bad[0]}{more}; refusing "
                       "corrupt data (`ros-fdsmc bag info --verify` lists every problem; "
                       "--allow-corrupt reads the intact chunks only)")
    chunks = [p for p in bad if " chunk #" in p]
    out = [f"skipped {p.replace(' is corrupt (', ' (corrupt: ')}" for p in chunks]
    if any("summary CRC" in p for p in bad):
        out.append(f"skipped the summary of {report.path} (index, statistics; corrupt): "
                   "messages read by streaming the chunks")
    if not out:
        out.append(f"{bad[0]}: read the chunks that pass their CRC only")
    out.append(f"{report.message_count} messages in intact chunks are read")
    return out
