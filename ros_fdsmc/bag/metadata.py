"""Opening a bag: its layout, ``metadata.yaml`` validated, every MCAP file's magic checked.

:func:`open_bag` returns a :class:`Bag` (the files to scan, the metadata mapping or ``None``)
or raises one :class:`~ros_fdsmc.errors.BagError` with a one-line message.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import yaml

from ros_fdsmc.errors import BagError

MAGIC = b"\x89MCAP0\r\n"
METADATA_KEY = "rosbag2_bagfile_information"
#: ``ros_distro`` of the bags this project writes (rosbag2 of Jazzy reads them as its own).
ROS_DISTRO = "jazzy"
#: The line rosbags' writer puts in both metadata copies (``metadata.yaml``, the MCAP record).
_ROSBAGS_DISTRO = re.compile(r"^(\s*)ros_distro: rosbags$", re.MULTILINE)


def with_ros_distro(text: str) -> str:
    """rosbag2 metadata YAML ``text`` with ``ros_distro: jazzy`` for rosbags' placeholder."""
    return _ROSBAGS_DISTRO.sub(rf"\g<1>ros_distro: {ROS_DISTRO}", text)


def stamp_ros_distro(bag_dir: str | Path) -> None:
    """Rewrite ``bag_dir/metadata.yaml`` with :func:`with_ros_distro` (atomically)."""
    path = Path(bag_dir) / "metadata.yaml"
    text = path.read_text(encoding="utf-8")
    fixed = with_ros_distro(text)
    if fixed != text:
        tmp = path.with_suffix(".yaml.tmp")
        tmp.write_text(fixed, encoding="utf-8")
        tmp.replace(path)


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


def _load_metadata(metapath: Path) -> dict[str, Any]:
    try:
        text = metapath.read_text(encoding="utf-8")
        doc = yaml.safe_load(text)
    except (OSError, UnicodeDecodeError) as exc:
        raise BagError(f"cannot read {metapath}: {exc}") from None
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BagError(f"{metapath} is corrupt (not valid YAML: {first})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get(METADATA_KEY), dict):
        raise BagError(f"{metapath} is not rosbag2 metadata (no '{METADATA_KEY}' mapping)")
    meta = doc[METADATA_KEY]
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


def check_magic(path: Path) -> None:
    try:
        with path.open("rb") as f:
            head = f.read(len(MAGIC))
    except OSError as exc:
        raise BagError(f"cannot read {path}: {exc}") from None
    if len(head) < len(MAGIC):
        raise BagError(f"{path} is truncated to {len(head)} bytes; nothing to recover")
    if head != MAGIC:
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
        check_magic(path)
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
        check_magic(file)
    return Bag(path, files, meta, tuple(notes))
