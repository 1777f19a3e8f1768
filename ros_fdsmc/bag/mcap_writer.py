"""The MCAP storage plugin behind :class:`~ros_fdsmc.bag.writer.BagWriter`: CRCs, bounded chunks.

:class:`McapStorageWriter` implements the storage interface of :class:`rosbags.rosbag2.Writer`
(``add_msgtype``, ``add_connection``, ``write``, ``close``, ``abort``) on the ``mcap`` package's
own :class:`mcap.writer.Writer`, so every record layout and every CRC is the mcap package's:

- each chunk carries the CRC-32 of its uncompressed records, the DataEnd record the CRC-32 of
  the whole data section and the footer the CRC-32 of the summary (``zlib.crc32``, as the mcap
  specification says); ``ros-fdsmc bag info --verify`` checks all three;
- a chunk is closed once its records reach ``chunk_size`` bytes or its stamps span
  ``chunk_span_ns``, and the file is unbuffered, so a closed chunk is in the operating system's
  hands at once and survives a SIGKILL of the recorder (see ``docs/bags.md``).

The layout is rosbags' own MCAP layout (profile ``ros2``, schemas and channels inside the
chunks and repeated in the summary, one ``rosbag2`` metadata record, log time = publish time),
which Jazzy's ``ros2 bag``, rosbags and the mcap readers all open.
"""

from __future__ import annotations

from importlib.metadata import version
from pathlib import Path
from typing import cast

from mcap.writer import CompressionType
from mcap.writer import Writer as _McapWriter
from rosbags.interfaces import Connection, ConnectionExtRosbag2, MessageDefinitionFormat
from rosbags.rosbag2.enums import CompressionMode

#: rosbags closes a chunk past 1 MiB; the same upper bound applies here.
MAX_CHUNK_SIZE = 2**20


class _Unbuffered:
    """A raw file with the three methods mcap's writer uses; every write reaches the OS.

    (mcap wraps a ``RawIOBase`` into a ``BufferedWriter``, which would hold closed chunks back.)
    """

    def __init__(self, path: Path) -> None:
        self._f = path.open("xb", buffering=0)
        self.written = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            n = self._f.write(view)
            view = view[n:]
        self.written += len(data)
        return len(data)

    def tell(self) -> int:
        return self.written

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        self._f.close()


class McapStorageWriter:
    """rosbags storage plugin writing one MCAP file with CRCs and bounded, flushed chunks.

    Parameters
    ----------
    path : Path
        Bag directory (created by rosbags); the file is ``<path>/<path.name>.mcap``.
    compression : rosbags CompressionMode
        ``STORAGE`` compresses every chunk with zstd; anything else stores them plain.
    chunk_size : int
        A chunk is closed once its uncompressed records reach this many bytes (at most 1 MiB).
    chunk_span_ns : int
        A chunk is closed once its message stamps span this many nanoseconds.
    """

    def __init__(
        self, path: Path, compression: CompressionMode, *, chunk_size: int, chunk_span_ns: int
    ) -> None:
        self.path = path / f"{path.name}.mcap"
        self.chunk_size = chunk_size
        self.chunk_span_ns = chunk_span_ns
        self.flushed_messages = 0
        self._chunk_messages = 0
        self._chunk_start = 0
        self._stream = _Unbuffered(self.path)
        # mcap closes a chunk when its size exceeds the limit: > size - 1 is >= size.
        self._mcap = _McapWriter(
            self._stream,  # type: ignore[arg-type]
            chunk_size=max(0, min(chunk_size, MAX_CHUNK_SIZE) - 1),
            compression=(
                CompressionType.ZSTD
                if compression == CompressionMode.STORAGE
                else CompressionType.NONE
            ),
            enable_crcs=True,
            enable_data_crcs=True,
        )
        self._mcap.start(profile="ros2", library=f"ros_fdsmc (mcap {version('mcap')})")
        self._schemas: dict[str, int] = {}
        self._channels: dict[int, int] = {}

    def add_msgtype(self, connection: Connection) -> None:
        """Register the schema (message definition) of ``connection``'s type."""
        msgdef = connection.msgdef
        encoding = "ros2msg" if msgdef.format == MessageDefinitionFormat.MSG else "ros2idl"
        before = self._stream.written
        self._schemas[connection.msgtype] = self._mcap.register_schema(
            connection.msgtype, encoding, msgdef.data.encode()
        )
        if self._stream.written != before:  # the chunk in progress was closed (size)
            self._chunk_closed()

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """Register a channel for ``connection`` with its offered QoS profiles (YAML)."""
        before = self._stream.written
        self._channels[connection.id] = self._mcap.register_channel(
            connection.topic,
            cast(ConnectionExtRosbag2, connection.ext).serialization_format,
            self._schemas[connection.msgtype],
            {"offered_qos_profiles": offered_qos_profiles},
        )
        if self._stream.written != before:  # the chunk in progress was closed (size)
            self._chunk_closed()

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Write one message (log time = publish time = ``timestamp``, ns)."""
        if self._chunk_messages == 0:
            self._chunk_start = self._chunk_end = timestamp
        before = self._stream.written
        self._mcap.add_message(self._channels[connection.id], timestamp, bytes(data), timestamp)
        self._chunk_messages += 1
        if self._stream.written != before:  # mcap closed the chunk (size), this message in it
            self._chunk_closed()
            return
        self._chunk_start = min(self._chunk_start, timestamp)
        self._chunk_end = max(self._chunk_end, timestamp)
        if self._chunk_end - self._chunk_start >= self.chunk_span_ns:
            self.close_chunk()

    def _chunk_closed(self) -> None:
        self.flushed_messages += self._chunk_messages
        self._chunk_messages = 0

    def close_chunk(self) -> None:
        """Write the chunk in progress and its message index (no-op without messages)."""
        if self._chunk_messages:
            self._mcap.flush()
            self._chunk_closed()

    def flush(self) -> None:
        """Close the pending chunk if it holds messages."""
        self.close_chunk()

    def close(self, version: int, metadata: str) -> None:
        """Write the last chunk, the ``rosbag2`` metadata record, the summary and the footer."""
        _ = version
        self.close_chunk()
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": metadata})
        self._mcap.finish()
        self._stream.close()

    def abort(self) -> None:
        """Close the file without summary and footer."""
        self._stream.close()
