"""Write rosbag2 bags (MCAP storage) that Jazzy's ``ros2 bag`` opens.

:class:`BagWriter` wraps :class:`rosbags.rosbag2.Writer`: raw CDR bytes in, no
(de)serialisation, metadata version 8 (the version Jazzy's rosbag2 0.26 writes, with
``ros_distro`` and the QoS profiles as a YAML string). It adds what a recorder needs on top:

- refusal to overwrite an existing bag unless ``force=True`` (then the old bag is removed,
  and only if it looks like a bag);
- chunks closed and flushed to the operating system at least every ``chunk_size`` bytes or
  ``chunk_span_s`` seconds of message stamps, and on :meth:`BagWriter.flush`, so a process
  killed with SIGKILL loses at most the chunk in progress (see ``docs/bags.md``);
- CRCs of every chunk, of the data section and of the summary
  (:mod:`~ros_fdsmc.bag.mcap_writer`, the mcap package's writer).

The run configuration (:mod:`~ros_fdsmc.bag.run_config`), the QoS profiles
(:mod:`~ros_fdsmc.bag.qos`) and the typestore (:mod:`~ros_fdsmc.bag.typestore`) have their
own modules; their names stay importable from here.

Time is passed in (``stamp_ns``), never read from a clock here.
"""

from __future__ import annotations

import dataclasses
import functools
import shutil
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import Writer, WriterError
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.typesys.store import Typestore

from ros_fdsmc.bag.mcap_writer import McapStorageWriter
from ros_fdsmc.bag.metadata import stamp_ros_distro
from ros_fdsmc.bag.qos import QOS_PRESETS, normalize_qos
from ros_fdsmc.bag.run_config import (
    RUN_CONFIG_KEY,
    RUN_CONFIG_TOPIC,
    RUN_CONFIG_TYPE,
    run_config_json,
    write_run_config,
)
from ros_fdsmc.bag.typestore import jazzy_typestore
from ros_fdsmc.errors import BagError, ParameterError

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_CHUNK_SPAN_S",
    "METADATA_VERSION",
    "QOS_PRESETS",
    "RUN_CONFIG_KEY",
    "RUN_CONFIG_TOPIC",
    "RUN_CONFIG_TYPE",
    "BagWriter",
    "TopicHandle",
    "jazzy_typestore",
    "normalize_qos",
    "run_config_json",
    "write_run_config",
]

#: rosbag2 metadata version Jazzy (rosbag2 0.26.x) writes.
METADATA_VERSION: Literal[8] = 8
#: Default upper bound of a chunk's uncompressed size before it is written out, bytes.
DEFAULT_CHUNK_SIZE = 64 * 1024
#: Default upper bound of the stamp span of a chunk before it is written out, seconds.
DEFAULT_CHUNK_SPAN_S = 1.0
_BAG_FILE_SUFFIXES = (".mcap", ".mcap.zstd", ".db3", ".db3.zstd", ".yaml", ".yaml.tmp")


@dataclasses.dataclass(frozen=True)
class TopicHandle:
    """A topic added to a :class:`BagWriter`; pass it to :meth:`BagWriter.write`.

    Attributes
    ----------
    topic : str
        Topic name.
    msgtype : str
        Message type, e.g. ``sensor_msgs/msg/JointState``.
    connection : rosbags.interfaces.Connection
        The rosbags connection behind the handle.
    """

    topic: str
    msgtype: str
    connection: Connection


def _looks_like_bag(path: Path) -> bool:
    """True if ``path`` is a directory holding only rosbag2 files (or nothing; a killed
    writer's space reserve counts as one)."""
    from ros_fdsmc.bag.diskspace import RESERVE_NAME

    return all(
        child.is_file() and (child.name.endswith(_BAG_FILE_SUFFIXES)
                             or child.name == RESERVE_NAME) for child in path.iterdir()
    )


def _remove_bag(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        if not _looks_like_bag(path):
            raise BagError(
                f"refusing to delete {path} with --force: it does not look like a rosbag2 bag "
                "(it holds files other than metadata.yaml and .mcap/.db3 files)"
            )
        shutil.rmtree(path)
    elif path.suffix == ".mcap" or path.is_symlink():
        path.unlink()
    else:
        raise BagError(f"refusing to delete {path} with --force: it is not a bag directory")


class BagWriter:
    """Write a rosbag2 bag (one MCAP file plus ``metadata.yaml``) from raw CDR bytes.

    Parameters
    ----------
    path : str or Path
        Bag directory to create; its MCAP file is ``<path>/<name>.mcap``.
    compression : {None, 'zstd'}
        ``'zstd'`` compresses each MCAP chunk with zstd (MCAP's own chunk compression, what
        ``ros2 bag record -s mcap --storage-preset-profile zstd_fast`` writes). Every MCAP
        reader decompresses it transparently; ``metadata.yaml`` then says
        ``compression_mode: ''`` as Jazzy does for storage-level compression.
    force : bool
        Remove an existing bag at ``path`` first instead of refusing.
    custom_data : dict of str to str, optional
        Stored in ``metadata.yaml``'s ``custom_data`` (and in the MCAP's ``rosbag2`` metadata
        record) when the bag is closed.
    chunk_size : int
        A chunk is written out once its uncompressed size reaches this many bytes.
    chunk_span_s : float
        A chunk is written out once its messages' stamps span this many seconds.

    Notes
    -----
    ``metadata.yaml`` and the MCAP summary/footer are written by :meth:`close` only. Until
    then the MCAP file holds every closed chunk, flushed to the operating system; a process
    killed at any point loses at most the messages of the chunk in progress (fewer than
    ``chunk_size`` bytes and ``chunk_span_s`` seconds of stamps, and none written before the
    last :meth:`flush`). :func:`ros_fdsmc.bag.reader.info` recovers the rest.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        compression: Literal["zstd"] | None = None,
        force: bool = False,
        custom_data: Mapping[str, str] | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        chunk_span_s: float = DEFAULT_CHUNK_SPAN_S,
    ) -> None:
        self.path = Path(path)
        if compression not in (None, "zstd"):
            raise ParameterError(f"`compression` = {compression!r}; allowed: None or 'zstd'")
        if not isinstance(chunk_size, int) or isinstance(chunk_size, bool) or chunk_size < 1:
            raise ParameterError(f"`chunk_size` = {chunk_size!r} bytes; allowed: integer >= 1")
        if not (isinstance(chunk_span_s, int | float) and chunk_span_s > 0):
            raise ParameterError(f"`chunk_span_s` = {chunk_span_s!r} s; allowed: > 0")
        self.compression = compression
        self.force = bool(force)
        self.chunk_size = chunk_size
        self.chunk_span_s = float(chunk_span_s)
        self.custom_data: dict[str, str] = {}
        for key, value in (custom_data or {}).items():
            self.set_custom_data(key, value)
        self._writer: Writer | None = None
        self._storage: McapStorageWriter | None = None
        self._handles: dict[str, TopicHandle] = {}
        self._fast: dict[str, Callable[[int, bytes], None]] = {}
        self._closed = False
        if self.path.exists() and not self.force:
            raise BagError(self._exists_message())

    def _exists_message(self) -> str:
        return f"{self.path} exists already; not overwriting it (use --force / force=True)"

    # -- lifecycle --------------------------------------------------------------------------
    def open(self) -> BagWriter:
        """Create the bag directory and the MCAP file; returns ``self``.

        Raises
        ------
        BagError
            The bag is open already, or ``path`` exists and ``force`` is false, or it cannot
            be created.
        """
        if self._writer is not None or self._closed:
            raise BagError(f"bag {self.path} was opened already")
        if self.path.exists() or self.path.is_symlink():
            if not self.force:
                raise BagError(self._exists_message())
            _remove_bag(self.path)
        writer = Writer(self.path, version=METADATA_VERSION, storage_plugin=StoragePlugin.MCAP)
        factory = functools.partial(
            McapStorageWriter,
            chunk_size=self.chunk_size,
            chunk_span_ns=round(self.chunk_span_s * 1e9),
        )
        writer.STORAGE_PLUGINS = {StoragePlugin.MCAP: factory}  # type: ignore[misc]
        if self.compression == "zstd":
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        try:
            writer.open()
        except (WriterError, OSError) as exc:
            raise BagError(f"cannot create bag {self.path}: {exc}") from None
        self._writer = writer
        self._storage = writer.storage  # type: ignore[assignment]
        return self

    def close(self) -> None:
        """Write the last chunk, the MCAP summary and footer, then ``metadata.yaml``."""
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        self._fast.clear()
        for key, value in self.custom_data.items():
            writer.set_custom_data(key, value)
        try:
            writer.close()
            stamp_ros_distro(self.path)
        except (WriterError, OSError) as exc:
            raise BagError(f"cannot close bag {self.path}: {exc}") from None
        finally:
            self._closed = True

    def flush(self) -> None:
        """Write out the chunk in progress now (call it from a timer to bound SIGKILL loss).

        Raises
        ------
        DiskFullError
            As :meth:`write`.
        """
        storage = self._require_open()
        storage.flush()
        if storage.full:
            self._disk_full()

    def _disk_full(self) -> None:
        """The device is full: close the bag with what was written and say so."""
        from ros_fdsmc.bag.diskspace import device_of
        from ros_fdsmc.errors import DiskFullError

        n = sum(self._writer.counts.values()) if self._writer is not None else 0
        self.close()
        raise DiskFullError(f"no space left on {device_of(self.path)}: bag {self.path} closed "
                            f"with the {n} messages written (metadata.yaml lists them)")

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        # Close properly even on an exception: a recorder that fails keeps what it recorded.
        self.close()

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`."""
        return self._writer is not None

    @property
    def flushed_messages(self) -> int:
        """Number of messages in chunks already handed to the operating system."""
        return self._storage.flushed_messages if self._storage is not None else 0

    def _require_open(self) -> McapStorageWriter:
        if self._writer is None or self._storage is None:
            raise BagError(f"bag {self.path} is not open (call open() or use `with`)")
        return self._storage

    # -- content ----------------------------------------------------------------------------
    def set_custom_data(self, key: str, value: str) -> None:
        """Set one ``custom_data`` entry of the metadata (written at :meth:`close`)."""
        if not isinstance(key, str) or not isinstance(value, str):
            raise ParameterError(
                f"`custom_data` entries must be str -> str, got {key!r}: {value!r}"
            )
        self.custom_data[key] = value

    def add_topic(
        self,
        name: str,
        msgtype: str,
        *,
        qos: Sequence[Mapping[str, Any] | Qos] | str | None = None,
        typestore: Typestore | None = None,
        msgdef: str | None = None,
        rihs01: str | None = None,
    ) -> TopicHandle:
        """Register a topic; returns the handle to write its messages with.

        Parameters
        ----------
        name : str
            Absolute topic name, e.g. ``/joint_states``.
        msgtype : str
            ROS 2 type name, e.g. ``sensor_msgs/msg/JointState``.
        qos : list of dict, str or None
            The publishers' offered QoS profiles, stored as ``offered_qos_profiles``; see
            :func:`normalize_qos`.
        typestore : rosbags Typestore, optional
            Where the message definition and type hash come from (default: Jazzy's).
        msgdef, rihs01 : str, optional
            Message definition text and RIHS01 hash, for types outside the typestore.

        Raises
        ------
        BagError
            The bag is not open, the topic exists, or the type is unknown.
        """
        self._require_open()
        assert self._writer is not None
        if not isinstance(name, str) or not name.startswith("/"):
            raise ParameterError(f"`name` = {name!r}; allowed: an absolute topic name '/...'")
        if name in self._handles:
            raise BagError(f"topic {name} was added to bag {self.path} already")
        profiles = normalize_qos(qos)
        if msgdef is None or rihs01 is None:
            typestore = typestore or jazzy_typestore()
            if msgtype not in typestore.fielddefs:
                raise BagError(
                    f"message type {msgtype!r} of topic {name} is not in the typestore; pass "
                    "typestore= or msgdef= and rihs01="
                )
        try:
            conn = self._writer.add_connection(
                name,
                msgtype,
                typestore=typestore,
                msgdef=msgdef,
                rihs01=rihs01,
                offered_qos_profiles=profiles,
            )
        except WriterError as exc:
            raise BagError(f"cannot add topic {name}: {exc}") from None
        handle = TopicHandle(name, msgtype, conn)
        self._handles[name] = handle
        return handle

    @property
    def topics(self) -> dict[str, TopicHandle]:
        """Topics added so far, by name."""
        return dict(self._handles)

    def write(self, topic: TopicHandle | str, stamp_ns: int, raw: bytes | memoryview) -> None:
        """Write one serialized message.

        Parameters
        ----------
        topic : TopicHandle or str
            Handle from :meth:`add_topic`, or the topic's name.
        stamp_ns : int
            Receive/log time of the message, nanoseconds (sim time in this project).
        raw : bytes
            The message serialized as CDR (what a ``raw=True`` subscription delivers).
        """
        self._require_open()
        if isinstance(topic, str):
            handle = self._handles.get(topic)
            if handle is None:
                raise BagError(
                    f"topic {topic} was not added to bag {self.path}; added: "
                    f"{sorted(self._handles) or 'none'}"
                )
        elif isinstance(topic, TopicHandle):
            handle = topic
        else:
            raise ParameterError(
                f"`topic` must be a TopicHandle or a topic name, got {type(topic).__name__}"
            )
        if isinstance(stamp_ns, bool) or not isinstance(stamp_ns, int) or not (
            0 <= stamp_ns < 2**63
        ):
            raise ParameterError(f"`stamp_ns` = {stamp_ns!r}; allowed: integer in [0, 2**63)")
        if not isinstance(raw, bytes | bytearray | memoryview):
            raise ParameterError(f"`raw` must be bytes, got {type(raw).__name__}")
        if handle.connection not in self._writer.connections:  # type: ignore[union-attr]
            raise BagError(f"cannot write to {handle.topic}: not a topic of bag {self.path}")
        self.writer_for(handle)(stamp_ns, bytes(raw) if not isinstance(raw, bytes) else raw)

    def writer_for(self, topic: TopicHandle) -> Callable[[int, bytes], None]:
        """``write(stamp_ns, raw)`` of one topic, for a recorder's per-message path.

        It does what :meth:`write` does (and what rosbags' ``Writer.write`` does: the message
        counts and time range of ``metadata.yaml``) without its checks: the caller passes an
        integer stamp in [0, 2**63) ns and ``bytes``, only while the bag is open.
        """
        fast = self._fast.get(topic.topic)
        if fast is not None:
            return fast
        storage, writer = self._require_open(), self._writer
        assert writer is not None
        cid = topic.connection.id
        message = storage.message_writer(cid)
        counts = writer.counts

        def fast(stamp_ns: int, raw: bytes) -> None:
            message(stamp_ns, raw)
            counts[cid] += 1
            if stamp_ns < writer.min_timestamp:
                writer.min_timestamp = stamp_ns
            if stamp_ns > writer.max_timestamp:
                writer.max_timestamp = stamp_ns
            if storage.full:
                self._disk_full()

        self._fast[topic.topic] = fast
        return fast
