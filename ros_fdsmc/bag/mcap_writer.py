"""The MCAP storage plugin behind :class:`~ros_fdsmc.bag.writer.BagWriter`: CRCs, bounded chunks.

:class:`McapStorageWriter` is rosbags' MCAP storage writer (its record layout, which Jazzy's
``ros2 bag``, rosbags and the mcap readers all open, and its fast per-message path) with two
additions:

- every CRC the MCAP specification defines is filled in with ``zlib.crc32`` (as the mcap
  package computes them): each chunk's ``uncompressed_crc``, DataEnd's ``data_section_crc``
  (magic up to the DataEnd record) and the footer's ``summary_crc`` (summary start up to the
  footer's CRC field). rosbags writes 0 ("not computed") in all three. rosbags' records are
  spooled into memory while a chunk or the summary is written, the CRC field is set there and
  the bytes go to the file in one write; a running CRC of everything written gives the data
  section's;
- a chunk is closed once its records reach ``chunk_size`` bytes or its stamps span
  ``chunk_span_ns``, and the file is flushed after each chunk, so a closed chunk is in the
  operating system's hands and survives a SIGKILL of the recorder (see ``docs/bags.md``).

:meth:`McapStorageWriter.message_writer` is the recorder's per-message path: the same bytes as
rosbags' ``write`` (one Message record: opcode 0x05, length, channel id, sequence 0, log and
publish time, data) packed with one :class:`struct.Struct`, about a third of its cost
(``tests/bag/test_writer.py`` compares the files byte for byte).
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from rosbags.interfaces import Connection
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.storage_mcap import McapWriter

from ros_fdsmc.bag.diskspace import CLOSE_MARGIN, SpaceReserve, free_bytes
from ros_fdsmc.bag.metadata import with_ros_distro

#: Offset of ``uncompressed_crc`` in a Chunk record: opcode u8, length u64, start and end
#: time u64, uncompressed size u64 (MCAP specification).
_CHUNK_CRC_AT = 1 + 8 + 8 + 8 + 8
#: Length of the Footer record: opcode, length, summary_start, summary_offset_start, crc.
_FOOTER_LEN = 1 + 8 + 8 + 8 + 4
_MAGIC_LEN = 8
#: Head of a Message record: opcode, record length, channel id, sequence, log and publish time.
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
#: Record length of a Message without its data: channel id, sequence, two times.
_MESSAGE_FIXED = 2 + 4 + 8 + 8
#: rosbags closes a chunk past this many bytes whatever ``chunk_size`` says.
_ROSBAGS_CHUNK_LIMIT = 2**20


class _CrcFile:
    """The bag's file with a running CRC-32 of every byte written (the data section's)."""

    def __init__(self, f: BinaryIO, crc: int, pos: int) -> None:
        self._f = f
        self.crc = crc
        self.pos = pos

    def write(self, data: bytes | memoryview) -> int:
        self.crc = zlib.crc32(data, self.crc)
        self.pos += len(data)
        return self._f.write(data)

    def tell(self) -> int:
        return self.pos

    def flush(self) -> None:
        self._f.flush()

    def close(self) -> None:
        self._f.close()


class _Spool(io.BytesIO):
    """Memory buffer standing in for the file: ``tell()`` is the file offset it will land at,
    so the offsets rosbags writes into its index records stay right; ``close()`` keeps it."""

    def __init__(self, base: int) -> None:
        super().__init__()
        self.base = base

    def tell(self) -> int:
        return self.base + super().tell()

    def close(self) -> None:
        """Keep the buffer: the caller writes it to the file."""


def _set_u32(buf: bytearray | memoryview, at: int, value: int) -> None:
    struct.pack_into("<I", buf, at, value)


class McapStorageWriter(McapWriter):
    """rosbags' MCAP storage writer with CRCs and a bounded, flushed chunk.

    Parameters
    ----------
    path : Path
        Bag directory (created by rosbags); the file is ``<path>/<path.name>.mcap``.
    compression : rosbags CompressionMode
        ``STORAGE`` compresses every chunk with zstd.
    chunk_size : int
        A chunk is closed once its uncompressed records reach this many bytes (rosbags also
        closes it past 1 MiB).
    chunk_span_ns : int
        A chunk is closed once its message stamps span this many nanoseconds.
    """

    def __init__(
        self, path: Path, compression: CompressionMode, *, chunk_size: int, chunk_span_ns: int
    ) -> None:
        super().__init__(path, compression)  # writes the magic and the header record
        self.chunk_size = chunk_size
        self.chunk_span_ns = chunk_span_ns
        self.flushed_messages = 0
        self._chunk_messages = 0
        #: True once the device was full: the last chunk went into the released reserve, the
        #: bag must be closed now (BagWriter raises DiskFullError).
        self.full = False
        self._reserve = SpaceReserve(path, min(2 * max(chunk_size, 64 * 1024), 2**21)
                                     + CLOSE_MARGIN)
        self.bio.flush()
        head = self.path.read_bytes()
        self._file = _CrcFile(self.bio, zlib.crc32(head), len(head))
        self.bio = self._file  # type: ignore[assignment]

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Write one message through rosbags' own record building (what its ``Writer.write``
        calls; :class:`~ros_fdsmc.bag.writer.BagWriter` uses :meth:`message_writer`, and the
        tests compare the two); close the chunk when it is large or long enough."""
        self._chunk_messages += 1
        super().write(connection, timestamp, data)  # closes the chunk itself past 1 MiB
        if self.chunk.msgs and self._chunk_full(self.chunk.bio.tell()):
            self.close_chunk()

    def _chunk_full(self, size: int) -> bool:
        """The pending chunk, ``size`` bytes so far, is to be written out."""
        chunk = self.chunk
        return (size >= self.chunk_size
                or chunk.message_end_time - chunk.message_start_time >= self.chunk_span_ns)

    def message_writer(self, channel_id: int) -> Callable[[int, bytes], None]:
        """``write(timestamp, data)`` of one channel: what :meth:`write` does, faster.

        The caller guarantees what rosbags' writer would check: a registered channel, an
        integer timestamp in [0, 2**63) ns and ``data`` as bytes.
        """
        pack = _MESSAGE_HEAD.pack
        stats = self.channel_stats

        def write(timestamp: int, data: bytes) -> None:
            if timestamp < self.message_start_time:
                self.message_start_time = timestamp
            if timestamp > self.message_end_time:
                self.message_end_time = timestamp
            stats[channel_id] += 1
            chunk = self.chunk
            if timestamp < chunk.message_start_time:
                chunk.message_start_time = timestamp
            if timestamp > chunk.message_end_time:
                chunk.message_end_time = timestamp
            bio = chunk.bio
            chunk.msgs[channel_id].append((timestamp, bio.tell()))
            bio.write(pack(0x05, _MESSAGE_FIXED + len(data), channel_id, 0, timestamp, timestamp))
            bio.write(data)
            self._chunk_messages += 1
            size = bio.tell()
            if size > _ROSBAGS_CHUNK_LIMIT or self._chunk_full(size):  # rosbags' bound, ours
                self.close_chunk()

        return write

    def close_chunk(self) -> None:
        """Write the pending chunk (with its CRC) and its message index, then flush."""
        crc = zlib.crc32(self.chunk.bio.getbuffer())
        spool = _Spool(self._file.tell())
        self.bio = spool  # type: ignore[assignment]
        try:
            super().close_chunk()
        finally:
            self.bio = self._file  # type: ignore[assignment]
        with spool.getbuffer() as buf:  # no copy: set the CRC in place, write it out
            _set_u32(buf, _CHUNK_CRC_AT, crc)
            if self._reserve.size and free_bytes(self.path) < len(buf) + CLOSE_MARGIN:
                self._reserve.release()  # room for this chunk and the summary, then close
                self.full = True
            self._file.write(buf)
        self._file.flush()
        self.flushed_messages += self._chunk_messages
        self._chunk_messages = 0

    def flush(self) -> None:
        """Close the pending chunk if it holds messages."""
        if self.chunk.msgs:
            self.close_chunk()

    def close(self, version: int, metadata: str) -> None:
        """Write the last chunk, the metadata record, DataEnd, summary and footer, with CRCs."""
        if self.chunk.bio.tell():
            self.close_chunk()
        base = self._file.tell()
        spool = _Spool(base)
        self.bio = spool  # type: ignore[assignment]
        # spools the rest (its close() keeps the buffer); the record says ros_distro: jazzy
        super().close(version, with_ros_distro(metadata))
        buf = bytearray(spool.getbuffer())
        # the spool starts with rosbags' rosbag2 Metadata record, then DataEnd (op, len, crc)
        (meta_len,) = struct.unpack_from("<Q", buf, 1)
        data_end = 1 + 8 + meta_len
        _set_u32(buf, data_end + 9, zlib.crc32(buf[:data_end], self._file.crc))
        footer = len(buf) - _MAGIC_LEN - _FOOTER_LEN
        (summary_start,) = struct.unpack_from("<Q", buf, footer + 9)
        begin = summary_start - base if summary_start else footer
        crc_end = len(buf) - _MAGIC_LEN - 4
        _set_u32(buf, crc_end, zlib.crc32(buf[begin:crc_end]))
        self._file.write(buf)
        self._file.close()
        self._reserve.release()

    def abort(self) -> None:
        """Close the file without summary and footer."""
        self._file.close()
        self._reserve.release()
